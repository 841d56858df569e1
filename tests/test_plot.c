// SPDX-License-Identifier: MIT
// Tests of common/plot: both pages as PNG and SVG, checked as images; bad arguments.
#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cairo/cairo.h>
#include <criterion/criterion.h>

#include "plot.h"

/* Outputs go to a fresh temporary folder; HAV_PLOT_KEEP=DIR keeps them in DIR to look at. */
static char dir[256];

static void setup(void)
{
	const char *keep = getenv("HAV_PLOT_KEEP");

	if (keep && *keep) {
		snprintf(dir, sizeof dir, "%s", keep);
		return;
	}
	snprintf(dir, sizeof dir, "/tmp/hav-plot.XXXXXX");
	cr_assert_not_null(mkdtemp(dir));
}

static void teardown(void)
{
	char cmd[300];
	const char *keep = getenv("HAV_PLOT_KEEP");

	if (keep && *keep)
		return;
	snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
	cr_assert_eq(system(cmd), 0);
}

static const char *out(const char *name)
{
	static char p[2][320];
	static int k;

	k ^= 1;
	snprintf(p[k], sizeof p[k], "%s/%s", dir, name);
	return p[k];
}

/* ---- sample data: a drill recording and an absorber sweep ------------------------------- */

#define NB 24
#define NA 600
#define NT 1200
#define NS 200
#define NR 600

static double fc[NB], unw[NB], wtd[NB], ta[NA], ahv[NA], tt[NT], fop[NT], fs[NS], mag[NS],
	phase[NS], tr[NR], pr[NR], rfop[NR], rfi[NR];
static int valid[NT], mode[NR];
static const char *const modes[] = {"off", "passive", "adaptive", "manual"};

static void make_data(void)
{
	for (int i = 0; i < NB; i++) {
		double f = pow(10.0, (i + 8) / 10.0), wh = 1.0 / sqrt(1.0 + pow(f / 16.0, 2.0));
		fc[i] = f;
		/* percussion at 40 Hz and harmonics over a rising broadband floor */
		unw[i] = 0.6 * sqrt(f) + 18.0 * exp(-pow(log2(f / 40.0) * 3.0, 2.0)) +
			 9.0 * exp(-pow(log2(f / 80.0) * 3.0, 2.0));
		wtd[i] = unw[i] * wh;
	}
	for (int i = 0; i < NA; i++) {
		int on = (i / 60) % 2 == 0;
		ta[i] = i;
		ahv[i] = on ? 8.0 + 1.5 * sin(i * 0.3) : 0.3;
	}
	for (int i = 0; i < NT; i++) {
		int on = (i / 120) % 2 == 0;
		tt[i] = 0.5 * i;
		valid[i] = on && i % 37 != 5;
		fop[i] = on ? 40.0 + 2.0 * sin(i * 0.01) : (i % 3 ? NAN : 12.0 + i % 7);
	}
	for (int i = 0; i < NS; i++) {
		double f = 5.0 * pow(20.0, i / (NS - 1.0)), fi = 48.0, fm = 30.0;
		double nr = 1 - pow(f / fi, 2), ni = 0.08 * f / fi;
		double dr = 1 - pow(f / fm, 2), di = 0.3 * f / fm;
		fs[i] = f;
		mag[i] = sqrt((nr * nr + ni * ni) / (dr * dr + di * di));
		phase[i] = (atan2(ni, nr) - atan2(di, dr)) * 180.0 / M_PI;
	}
	for (int i = 0; i < NR; i++) {
		tr[i] = 0.1 * i;
		mode[i] = i < 100 ? 0 : i < 250 ? 1 : 2;
		rfop[i] = 40.0 + (i > 300 ? 5.0 : 0.0);
		rfi[i] = i < 100 ? 35.0 : i < 250 ? 40.0 : 40.0 + 5.0 * (1 - exp(-(i - 300.0) / 40.0)) * (i > 300);
		pr[i] = mode[i] == 0 ? 0.0 : 150e3 + (rfi[i] - 40.0) * 20e3;
	}
}

static hav_plot_replay replay(void)
{
	make_data();
	return (hav_plot_replay){.title = "drill.wav", .fc_hz = fc, .unweighted = unw,
				 .weighted = wtd, .n_bands = NB, .t_s = ta, .ahv = ahv,
				 .n_ahv = NA, .exposure_time_s = 2.5 * 3600, .track_t_s = tt,
				 .f_op_hz = fop, .valid = valid, .n_track = NT};
}

static hav_plot_sweep sweep(int run)
{
	make_data();
	hav_plot_sweep s = {.title = "absorber sweep", .f_hz = fs, .mag = mag, .phase_deg = phase,
			    .n = NS, .f_i_hz = 48.0, .f_mt_hz = 30.0};
	if (run) {
		s.run_t_s = tr;
		s.pressure_pa = pr;
		s.mode = mode;
		s.mode_names = modes;
		s.n_modes = 4;
		s.run_f_op_hz = rfop;
		s.run_f_i_hz = rfi;
		s.n_run = NR;
	}
	return s;
}

/* ---- image checks ------------------------------------------------------------------------ */

struct png {
	cairo_surface_t *s;
	int w, h, stride;
	const unsigned char *d;
};

static struct png png_load(const char *path)
{
	struct png p;

	p.s = cairo_image_surface_create_from_png(path);
	cr_assert_eq(cairo_surface_status(p.s), CAIRO_STATUS_SUCCESS, "%s: %s", path,
		     cairo_status_to_string(cairo_surface_status(p.s)));
	cairo_surface_flush(p.s);
	p.w = cairo_image_surface_get_width(p.s);
	p.h = cairo_image_surface_get_height(p.s);
	p.stride = cairo_image_surface_get_stride(p.s);
	p.d = cairo_image_surface_get_data(p.s);
	return p;
}

static unsigned px(const struct png *p, int x, int y)
{
	uint32_t v;

	memcpy(&v, p->d + (size_t)y * (size_t)p->stride + 4 * (size_t)x, 4);
	return v & 0xffffff;
}

static int near(unsigned a, unsigned b, int tol)
{
	for (int s = 0; s < 24; s += 8)
		if (abs((int)((a >> s) & 0xff) - (int)((b >> s) & 0xff)) > tol)
			return 0;
	return 1;
}

/* Fraction of pixels in rows y0..y1-1 that are not white. */
static double ink(const struct png *p, int y0, int y1)
{
	long n = 0;

	for (int y = y0; y < y1; y++)
		for (int x = 0; x < p->w; x++)
			n += px(p, x, y) != 0xffffff;
	return (double)n / ((double)p->w * (y1 - y0));
}

/* Pixels within tol of colour c in rows y0..y1-1, and their x extent. */
static long count_color(const struct png *p, unsigned c, int tol, int y0, int y1, int *xmin,
			int *xmax)
{
	long n = 0;

	*xmin = p->w;
	*xmax = -1;
	for (int y = y0; y < y1; y++)
		for (int x = 0; x < p->w; x++)
			if (near(px(p, x, y), c, tol)) {
				n++;
				*xmin = x < *xmin ? x : *xmin;
				*xmax = x > *xmax ? x : *xmax;
			}
	return n;
}

static char *slurp(const char *path)
{
	FILE *f = fopen(path, "rb");
	long n;
	char *s;

	cr_assert_not_null(f, "%s", path);
	fseek(f, 0, SEEK_END);
	n = ftell(f);
	rewind(f);
	s = malloc((size_t)n + 1);
	cr_assert_eq(fread(s, 1, (size_t)n, f), (size_t)n);
	s[n] = 0;
	fclose(f);
	return s;
}

/* Well-formed XML: balanced tags, proper nesting, quoted attributes, a single root. */
static int xml_ok(const char *s)
{
	char stack[64][32];
	int depth = 0, roots = 0;

	while ((s = strchr(s, '<'))) {
		if (!strncmp(s, "<?", 2) || !strncmp(s, "<!--", 4) || !strncmp(s, "<!", 2)) {
			const char *e = strstr(s, !strncmp(s, "<!--", 4) ? "-->" : ">");
			if (!e)
				return 0;
			s = e + 1;
			continue;
		}
		int close = s[1] == '/';
		const char *n = s + 1 + close;
		size_t len = strcspn(n, " \t\r\n/>");
		if (!len || len >= 32)
			return 0;
		const char *e = n + len;
		char q = 0;
		for (; *e && (q || *e != '>'); e++)
			if (*e == '"' || *e == '\'')
				q = q == *e ? 0 : q ? q : *e;
		if (!*e)
			return 0;
		int empty = e[-1] == '/';
		if (close) {
			if (!depth || strlen(stack[depth - 1]) != len ||
			    strncmp(stack[depth - 1], n, len))
				return 0;
			depth--;
		} else if (!empty) {
			if (depth == 64)
				return 0;
			if (!depth)
				roots++;
			memcpy(stack[depth], n, len);
			stack[depth++][len] = 0;
		}
		s = e + 1;
	}
	return depth == 0 && roots == 1;
}

static int count(const char *s, const char *what)
{
	int n = 0;

	while ((s = strstr(s, what))) {
		n++;
		s += strlen(what);
	}
	return n;
}

static int text_runs(const char *s);

/* ---- the replay page ----------------------------------------------------------------------- */

TestSuite(plot, .init = setup, .fini = teardown);

Test(plot, replay_png)
{
	hav_plot_replay r = replay();
	char err[256] = "";
	int xmin, xmax;

	cr_assert_eq(hav_plot_replay_page(out("replay.png"), &r, err, sizeof err), 0, "%s", err);
	struct png p = png_load(out("replay.png"));
	/* 1000 px wide; height 60 + 330 px per unit of panel weight (1.1 + 1 + 0.85) */
	cr_assert_eq(p.w, 1000);
	cr_assert_eq(p.h, 60 + (int)(330.0 * 2.95));
	int h3 = p.h / 3;
	/* every panel carries ink: grid, labels, data; a blank or solid panel fails */
	for (int k = 0; k < 3; k++) {
		double f = ink(&p, k * h3, (k + 1) * h3);
		cr_assert(f > 0.03 && f < 0.45, "panel %d ink %.3f", k, f);
	}
	/* weighted bars (red, exact fill colour) in the top panel across most of the width */
	long n = count_color(&p, 0xd62728, 0, 0, h3, &xmin, &xmax);
	cr_assert_gt(n, 2000, "weighted bar pixels %ld", n);
	cr_assert(xmin < 200 && xmax > 800, "weighted bars span %d..%d", xmin, xmax);
	cr_assert_eq(count_color(&p, 0xd62728, 0, h3 + 40, p.h, &xmin, &xmax), 0);
	/* the unweighted bars beside them */
	cr_assert_gt(count_color(&p, 0x7f9fbf, 0, 0, h3, &xmin, &xmax), 2000);
	/* the cumulative a_hv (green) in the middle panel only */
	cr_assert_gt(count_color(&p, 0x2ca02c, 40, h3, 2 * h3, &xmin, &xmax), 300);
	cr_assert(xmax - xmin > 700, "cumulative a_hv spans %d..%d", xmin, xmax);
	cr_assert_eq(count_color(&p, 0x2ca02c, 40, 0, h3 - 20, &xmin, &xmax), 0);
	/* EAV (orange) and ELV (dark red) lines across the middle panel */
	cr_assert_gt(count_color(&p, 0xe08000, 10, h3, 2 * h3, &xmin, &xmax), 400);
	cr_assert(xmax - xmin > 800);
	cr_assert_gt(count_color(&p, 0xc00000, 10, h3, 2 * h3, &xmin, &xmax), 400);
	/* f_op dots (purple) in the bottom panel */
	cr_assert_gt(count_color(&p, 0x9467bd, 30, 2 * h3, p.h, &xmin, &xmax), 500);
	cairo_surface_destroy(p.s);
}

Test(plot, replay_svg)
{
	hav_plot_replay r = replay();
	char err[256] = "";

	cr_assert_eq(hav_plot_replay_page(out("replay.SVG"), &r, err, sizeof err), 0, "%s", err);
	char *s = slurp(out("replay.SVG"));
	cr_assert(xml_ok(s), "SVG is not well-formed XML");
	cr_assert(strstr(s, "<svg") && strstr(s, "width=\"1000px\""), "%.300s", s);
	/* cairo draws text as glyph runs (<g> of <use>), one per label; bars as one path each */
	int paths = count(s, "<path"), uses = count(s, "<use");
	cr_assert_geq(paths, 2 * NB, "%d paths for %d bars", paths, 2 * NB);
	cr_assert_lt(paths, 2 * NB + NT + 400, "%d paths", paths);
	/* the labels: titles, ticks, legend and the EAV/ELV texts: a few hundred glyphs */
	cr_assert(uses > 300 && uses < 5000, "%d glyphs", uses);
	free(s);
}

Test(plot, replay_panels_optional)
{
	hav_plot_replay r = replay();
	char err[256] = "";

	r.n_ahv = 0;
	r.n_track = 0;
	cr_assert_eq(hav_plot_replay_page(out("bands.png"), &r, err, sizeof err), 0, "%s", err);
	struct png p = png_load(out("bands.png"));
	cr_assert_eq(p.h, 60 + (int)(330.0 * 1.1));
	cairo_surface_destroy(p.s);
}

/* ---- the sweep page ------------------------------------------------------------------------ */

Test(plot, sweep_png)
{
	hav_plot_sweep s = sweep(0);
	char err[256] = "";
	int xmin, xmax, x2min, x2max;

	cr_assert_eq(hav_plot_sweep_page(out("sweep.png"), &s, err, sizeof err), 0, "%s", err);
	struct png p = png_load(out("sweep.png"));
	cr_assert_eq(p.w, 1000);
	cr_assert_eq(p.h, 60 + (int)(330.0 * 2.1));
	int mid = 30 + (int)((p.h - 42) * 1.2 / 2.1);
	double f = ink(&p, 0, p.h);
	cr_assert(f > 0.03 && f < 0.4, "ink %.3f", f);
	/* |T| (blue) spans the top panel; phase (purple) the bottom one */
	cr_assert_gt(count_color(&p, 0x1f77b4, 40, 0, mid, &xmin, &xmax), 800);
	cr_assert(xmax - xmin > 800, "|T| spans %d..%d", xmin, xmax);
	cr_assert_eq(count_color(&p, 0x1f77b4, 40, mid + 10, p.h, &xmin, &xmax), 0);
	cr_assert_gt(count_color(&p, 0x9467bd, 40, mid, p.h, &xmin, &xmax), 800);
	/* f_I (green) right of f_MT (red), both dashed verticals in both panels: on a log axis
	 * from 5 to 100 Hz, 48 Hz sits at 75 % and 30 Hz at 60 % of the plot width */
	cr_assert_gt(count_color(&p, 0x2ca02c, 10, 0, mid, &xmin, &xmax), 150);
	cr_assert_gt(count_color(&p, 0xd62728, 10, 0, mid, &x2min, &x2max), 150);
	cr_assert_gt(xmin, x2max, "f_I at %d..%d, f_MT at %d..%d", xmin, xmax, x2min, x2max);
	double fx = 78 + 0.755 * (1000 - 102), fxm = 78 + 0.598 * (1000 - 102);
	cr_assert(fabs(xmin - fx) < 4, "f_I line at %d, expected %.0f", xmin, fx);
	cr_assert(fabs(x2min - fxm) < 4, "f_MT line at %d, expected %.0f", x2min, fxm);
	cairo_surface_destroy(p.s);
}

Test(plot, sweep_run_svg_png)
{
	hav_plot_sweep s = sweep(1);
	char err[256] = "";
	int xmin, xmax;

	cr_assert_eq(hav_plot_sweep_page(out("run.svg"), &s, err, sizeof err), 0, "%s", err);
	char *t = slurp(out("run.svg"));
	cr_assert(xml_ok(t), "SVG is not well-formed XML");
	int paths = count(t, "<path");
	cr_assert(paths > 50 && paths < 1000, "%d paths", paths);
	free(t);
	cr_assert_eq(hav_plot_sweep_page(out("run.png"), &s, err, sizeof err), 0, "%s", err);
	struct png p = png_load(out("run.png"));
	cr_assert_eq(p.h, 60 + (int)(330.0 * (1.2 + 0.9 + 0.8 + 0.55 + 0.8)));
	/* pressure steps (orange) below the sweep panels */
	cr_assert_gt(count_color(&p, 0xff7f0e, 30, p.h / 2, p.h, &xmin, &xmax), 300);
	cr_assert_eq(count_color(&p, 0xff7f0e, 30, 0, p.h / 3, &xmin, &xmax), 0);
	/* mode steps (brown) */
	cr_assert_gt(count_color(&p, 0x8c564b, 30, p.h / 2, p.h, &xmin, &xmax), 300);
	cairo_surface_destroy(p.s);
}

/* ---- the generic page and bad arguments -------------------------------------------------- */

Test(plot, generic_linear_log)
{
	double x[] = {1, 2, 3, 4}, y[] = {1, 10, 100, 1000}, yl[] = {-1, 0, 2, NAN};
	hav_plot_series s[] = {{.label = "a", .x = x, .y = y, .n = 4}};
	hav_plot_series sl[] = {{.label = "b", .x = x, .y = yl, .n = 4}};
	hav_plot_mark h[] = {{.at = 50, .label = "limit", .dashed = 1}};
	hav_plot_chart c[] = {
		{.title = "log", .yscale = HAV_PLOT_LOG, .series = s, .nseries = 1, .hlines = h,
		 .nhlines = 1},
		{.title = "linear", .series = sl, .nseries = 1, .weight = 0.5},
	};
	char err[256] = "";

	cr_assert_eq(hav_plot_page(out("g.png"), 600, 500, "generic", c, 2, err, sizeof err), 0,
		     "%s", err);
	cr_assert_eq(hav_plot_palette(0), 0x1f77b4u);
	cr_assert_eq(hav_plot_palette(6), hav_plot_palette(0));
	/* a log axis with nothing positive has nothing to draw: the panel is drawn and says
	 * so (issue 12: a plot draws what it has) */
	c[0].series = sl;
	c[0].nhlines = 0;
	double yn[] = {-1, 0, -3, NAN};
	sl[0].y = yn;
	cr_assert_eq(hav_plot_page(out("g.svg"), 600, 500, NULL, c, 1, err, sizeof err), 0, "%s",
		     err);
	char *t = slurp(out("g.svg"));
	/* title, x tick labels, the note; no y tick label on a scale the data do not have */
	cr_assert(xml_ok(t));
	int runs = text_runs(t);
	free(t);
	c[0].missing = "nothing here";
	cr_assert_eq(hav_plot_page(out("g.svg"), 600, 500, NULL, c, 1, err, sizeof err), 0);
	t = slurp(out("g.svg"));
	cr_assert_eq(text_runs(t), runs, "the note replaces the default one");
	free(t);
}

/* A steady tone: the tracker never finds an operating frequency, so every f_op is NaN. The
 * page used to fail ("panel 3: nothing to draw") and havreplay --plot exited 2; now the panel
 * is drawn with its axes and a note, and the other panels are as always. */
Test(plot, replay_panel_with_nothing_to_draw_says_so)
{
	hav_plot_replay r = replay();
	char err[256] = "";
	int xmin, xmax;

	for (int i = 0; i < NT; i++)
		fop[i] = NAN;
	cr_assert_eq(hav_plot_replay_page(out("tone.png"), &r, err, sizeof err), 0, "%s", err);
	struct png p = png_load(out("tone.png"));
	int h3 = p.h / 3;
	/* bands and a_hv drawn as always */
	cr_assert_gt(count_color(&p, 0xd62728, 0, 0, h3, &xmin, &xmax), 2000);
	cr_assert_gt(count_color(&p, 0x2ca02c, 40, h3, 2 * h3, &xmin, &xmax), 300);
	/* the track panel: no dot, the note in its middle (its own colour), still a frame */
	cr_assert_eq(count_color(&p, 0x9467bd, 30, 2 * h3, p.h, &xmin, &xmax), 0);
	long note = count_color(&p, 0x8a5a00, 30, 2 * h3, p.h, &xmin, &xmax);
	cr_assert_gt(note, 300, "note pixels %ld", note);
	cr_assert(xmin > 150 && xmax < 850 && xmax - xmin > 300, "note spans %d..%d", xmin, xmax);
	cr_assert_eq(count_color(&p, 0x8a5a00, 30, 0, 2 * h3, &xmin, &xmax), 0);
	double f = ink(&p, 2 * h3, p.h);
	cr_assert(f > 0.01 && f < 0.3, "track panel ink %.3f", f);
	cairo_surface_destroy(p.s);
	/* one series of a drawn panel with nothing: the panel names it at its top */
	r = replay();
	for (int i = 0; i < NA; i++)
		ahv[i] = NAN;
	cr_assert_eq(hav_plot_replay_page(out("noahv.png"), &r, err, sizeof err), 0, "%s", err);
	p = png_load(out("noahv.png"));
	cr_assert_gt(count_color(&p, 0x8a5a00, 30, h3, 2 * h3, &xmin, &xmax), 100);
	cairo_surface_destroy(p.s);
}

/* Ten decades on a log axis: one labelled tick per decade up to the top (the minor ticks of
 * every decade used to exhaust the tick table half way up, leaving the top unlabelled). */
Test(plot, log_axis_labels_reach_the_top)
{
	double x[] = {1, 2, 3}, y[] = {1e-10, 1e-3, 1.0};
	hav_plot_series sr[] = {{.x = x, .y = y, .n = 3}};
	hav_plot_chart c[] = {{.yscale = HAV_PLOT_LOG, .xmin = 0, .xmax = 4, .series = sr,
			       .nseries = 1}};
	char err[256] = "";

	cr_assert_eq(hav_plot_page(out("decades.svg"), 600, 400, NULL, c, 1, err, sizeof err), 0,
		     "%s", err);
	char *t = slurp(out("decades.svg"));
	/* x: 0..4 in steps of 1 (5 labels); y: 1e-10 .. 1 (11 labels) */
	cr_assert_eq(text_runs(t), 16, "%d labels", text_runs(t));
	free(t);
}

/* Text runs in a cairo SVG: each label is a <g> whose first child is a glyph <use>. */
static int text_runs(const char *s)
{
	int n = 0;

	while ((s = strstr(s, "<g "))) {
		const char *e = strchr(s, '>');
		if (!e)
			break;
		e++;
		while (*e == ' ' || *e == '\n')
			e++;
		n += !strncmp(e, "<use", 4);
		s = e;
	}
	return n;
}

Test(plot, svg_labels_exact)
{
	/* fixed ranges: x 0..10 step 2 and y 0..1 step 0.2 give 6 + 6 tick labels; with the
	 * page title, the panel title, two axis labels, one legend entry and one line label
	 * that is 18 labels, and the line plus the reference line are 2 of the paths */
	double x[] = {0, 5, 10}, y[] = {0.1, 0.9, 0.5};
	hav_plot_series sr[] = {{.label = "series", .x = x, .y = y, .n = 3}};
	hav_plot_mark h[] = {{.at = 0.75, .label = "limit"}};
	hav_plot_chart c[] = {{.title = "panel", .xlabel = "time, s", .ylabel = "value",
			       .xmin = 0, .xmax = 10, .ymin = 0, .ymax = 1, .series = sr,
			       .nseries = 1, .hlines = h, .nhlines = 1}};
	char err[256] = "";

	cr_assert_eq(hav_plot_page(out("labels.svg"), 600, 400, "page", c, 1, err, sizeof err), 0,
		     "%s", err);
	char *t = slurp(out("labels.svg"));
	cr_assert(xml_ok(t));
	cr_assert_eq(text_runs(t), 18, "%d labels", text_runs(t));
	/* without the legend and the line label: 16 */
	sr[0].label = NULL;
	h[0].label = NULL;
	cr_assert_eq(hav_plot_page(out("labels.svg"), 600, 400, "page", c, 1, err, sizeof err), 0);
	free(t);
	t = slurp(out("labels.svg"));
	cr_assert_eq(text_runs(t), 16, "%d labels", text_runs(t));
	free(t);
}

Test(plot, dense_series)
{
	/* 200000 points on 900 px: drawn as a per-column envelope, so a one-sample spike still
	 * shows and the SVG stays small */
	enum { N = 200000 };
	double *x = malloc(N * sizeof *x), *y = malloc(N * sizeof *y);
	char err[256] = "";
	int xmin, xmax;

	cr_assert(x && y);
	for (int i = 0; i < N; i++) {
		x[i] = i * 1e-3;
		y[i] = 1.0 + 0.1 * sin(i * 0.01);
	}
	y[N / 2] = 10.0;
	hav_plot_series s[] = {{.label = NULL, .x = x, .y = y, .n = N, .color = 0x00a000}};
	hav_plot_chart c[] = {{.series = s, .nseries = 1, .ymin = 0.0, .ymax = 10.5}};
	cr_assert_eq(hav_plot_page(out("dense.svg"), 1000, 400, NULL, c, 1, err, sizeof err), 0,
		     "%s", err);
	FILE *f = fopen(out("dense.svg"), "rb");
	cr_assert_not_null(f);
	fseek(f, 0, SEEK_END);
	long size = ftell(f);
	fclose(f);
	cr_assert_lt(size, 400000, "SVG of %ld bytes", size);
	cr_assert_eq(hav_plot_page(out("dense.png"), 1000, 400, NULL, c, 1, err, sizeof err), 0,
		     "%s", err);
	struct png p = png_load(out("dense.png"));
	/* the spike reaches the top tenth of the plot area, near the middle of the width */
	cr_assert_gt(count_color(&p, 0x00a000, 40, 10, 60, &xmin, &xmax), 5);
	cr_assert(xmin > 450 && xmax < 600, "spike at %d..%d", xmin, xmax);
	cairo_surface_destroy(p.s);
	free(x);
	free(y);
}

Test(plot, bad_arguments)
{
	hav_plot_replay r = replay();
	hav_plot_sweep s = sweep(1);
	double x[] = {1, 2}, y[] = {1, 2};
	hav_plot_series ser[] = {{.x = x, .y = y, .n = 2}};
	hav_plot_chart c[] = {{.series = ser, .nseries = 1}};
	char err[256], png[320];

	snprintf(png, sizeof png, "%s", out("bad.png"));
	remove(png);

	cr_assert_eq(hav_plot_check_path("a/b.Png", err, sizeof err), 0);
	cr_assert_eq(hav_plot_check_path("b.svg", NULL, 0), 0);
	cr_assert_eq(hav_plot_check_path("b.pdf", err, sizeof err), -EINVAL);
	cr_assert_str_eq(err, "b.pdf: unknown extension (expected .png or .svg)");
	cr_assert_eq(hav_plot_check_path("", err, sizeof err), -EINVAL);
	cr_assert_eq(hav_plot_check_path(NULL, err, sizeof err), -EINVAL);
	cr_assert_eq(hav_plot_page(NULL, 600, 400, NULL, c, 1, err, sizeof err), -EINVAL);
	cr_assert_str_eq(err, "plot: no output file");
	cr_assert_eq(hav_plot_page(out("x.pdf"), 600, 400, NULL, c, 1, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "x.pdf: unknown extension (expected .png or .svg)"), "%s", err);
	cr_assert_eq(hav_plot_page(out("noext"), 600, 400, NULL, c, 1, err, sizeof err), -EINVAL);
	cr_assert_eq(hav_plot_page(png, 600, 400, NULL, NULL, 1, err, sizeof err), -EINVAL);
	cr_assert_eq(hav_plot_page(png, 600, 400, NULL, c, 0, err, sizeof err), -EINVAL);
	cr_assert_eq(hav_plot_page(png, 10, 400, NULL, c, 1, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "bad.png: page size"), "%s", err);
	cr_assert_eq(hav_plot_page(png, NAN, 400, NULL, c, 1, err, sizeof err), -EINVAL);
	ser[0].n = 0;
	cr_assert_eq(hav_plot_page(png, 600, 400, NULL, c, 1, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "bad.png: panel 1, series \"\": no points"), "%s", err);
	ser[0].n = 2;
	ser[0].y = NULL;
	cr_assert_eq(hav_plot_page(png, 600, 400, NULL, c, 1, err, sizeof err), -EINVAL);
	ser[0].y = y;
	c[0].nhlines = 1;
	cr_assert_eq(hav_plot_page(png, 600, 400, NULL, c, 1, err, sizeof err), -EINVAL);
	c[0].nhlines = 0;
	c[0].xmin = 3;
	c[0].xmax = 1;
	cr_assert_eq(hav_plot_page(png, 600, 400, NULL, c, 1, err, sizeof err), -EINVAL);
	c[0].xmin = c[0].xmax = 0;
	cr_assert_eq(access(png, F_OK), -1, "a failed call left a file");
	/* unwritable file: -errno naming the file; NULL err is fine */
	cr_assert_eq(hav_plot_page("/nonexistent/dir/p.png", 600, 400, NULL, c, 1, err,
				   sizeof err), -ENOENT);
	cr_assert(strstr(err, "/nonexistent/dir/p.png: "), "%s", err);
	cr_assert_eq(hav_plot_page(png, 600, 400, NULL, c, 1, NULL, 0), 0);

	cr_assert_eq(hav_plot_replay_page(png, NULL, err, sizeof err), -EINVAL);
	cr_assert_eq(hav_plot_replay_page(NULL, &r, err, sizeof err), -EINVAL);
	cr_assert_eq(hav_plot_replay_page(out("r.jpg"), &r, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "r.jpg: unknown extension"), "%s", err);
	hav_plot_replay z = {0};
	cr_assert_eq(hav_plot_replay_page(png, &z, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "nothing to plot"), "%s", err);
	r.weighted = NULL;
	cr_assert_eq(hav_plot_replay_page(png, &r, err, sizeof err), -EINVAL);

	cr_assert_eq(hav_plot_sweep_page(png, NULL, err, sizeof err), -EINVAL);
	cr_assert_eq(hav_plot_sweep_page(out("s.gif"), &s, err, sizeof err), -EINVAL);
	hav_plot_sweep zs = {0};
	cr_assert_eq(hav_plot_sweep_page(png, &zs, err, sizeof err), -EINVAL);
	mode[10] = 7;
	cr_assert_eq(hav_plot_sweep_page(png, &s, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "sample 10: mode 7 is not 0..3"), "%s", err);
	mode[10] = 0;
	s.mag = NULL;
	cr_assert_eq(hav_plot_sweep_page(png, &s, err, sizeof err), -EINVAL);
}
