// SPDX-License-Identifier: MIT
// Plots with cairo (see plot.h): stacked line and bar panels, PNG or SVG by extension.
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include <cairo/cairo.h>
#include <cairo/cairo-svg.h>

#include "plot.h"

#define FONT "DejaVu Sans"
#define C_TEXT 0x222222u
#define C_AXIS 0x444444u
#define C_GRID 0xdededeu
#define C_MINOR 0xf0f0f0u
#define C_INVALID 0x9a9a9au
#define C_NOTE 0x8a5a00u /* what a panel lacks */
#define MAX_TICKS 64

enum fmt { FMT_PNG, FMT_SVG };

struct axis {
	double lo, hi;
	int log;
};

struct tick {
	double v;
	int major; /* labelled and gridded; minor ticks only grid (log axes) */
	char text[32];
};

static const unsigned palette[] = {0x1f77b4, 0xd62728, 0x2ca02c, 0xff7f0e, 0x9467bd, 0x8c564b};

unsigned hav_plot_palette(size_t i)
{
	return palette[i % (sizeof palette / sizeof palette[0])];
}

static int fail(char *err, size_t errlen, int rc, const char *path, const char *fmt, ...)
{
	va_list ap;
	size_t k;

	if (!err || !errlen)
		return rc;
	k = (size_t)snprintf(err, errlen, "%s: ", path ? path : "plot");
	if (k < errlen) {
		va_start(ap, fmt);
		vsnprintf(err + k, errlen - k, fmt, ap);
		va_end(ap);
	}
	return rc;
}

static void rgb(cairo_t *cr, unsigned c)
{
	cairo_set_source_rgb(cr, ((c >> 16) & 0xff) / 255.0, ((c >> 8) & 0xff) / 255.0,
			     (c & 0xff) / 255.0);
}

/* ---- text -------------------------------------------------------------------------------- */

static double text_width(cairo_t *cr, const char *s, double size, int bold)
{
	cairo_text_extents_t e;

	cairo_select_font_face(cr, FONT, CAIRO_FONT_SLANT_NORMAL,
			       bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
	cairo_set_font_size(cr, size);
	cairo_text_extents(cr, s, &e);
	return e.x_advance;
}

/* Text anchored at (x, y): ha 0 left, 0.5 centre, 1 right; va 0 top, 0.5 middle, 1 baseline. */
static void text(cairo_t *cr, double x, double y, const char *s, double ha, double va,
		 double size, int bold, double angle, unsigned color)
{
	cairo_font_extents_t fe;
	double w = text_width(cr, s, size, bold);

	cairo_font_extents(cr, &fe);
	cairo_save(cr);
	cairo_translate(cr, x, y);
	cairo_rotate(cr, angle);
	rgb(cr, color);
	/* baseline offset: top -> ascent below y, middle -> centred on the cap height */
	cairo_move_to(cr, -ha * w, va >= 1.0 ? 0.0 : va > 0.0 ? 0.36 * fe.ascent : fe.ascent);
	cairo_show_text(cr, s);
	cairo_restore(cr);
}

/* ---- axes -------------------------------------------------------------------------------- */

static double axis_frac(const struct axis *a, double v)
{
	if (a->log)
		return (log10(v) - log10(a->lo)) / (log10(a->hi) - log10(a->lo));
	return (v - a->lo) / (a->hi - a->lo);
}

static int axis_ok(const struct axis *a, double v)
{
	return isfinite(v) && (!a->log || v > 0.0);
}

static double nice_step(double span, int target)
{
	double raw = span / target, p = pow(10.0, floor(log10(raw))), m = raw / p;

	return (m < 1.5 ? 1.0 : m < 3.0 ? 2.0 : m < 7.0 ? 5.0 : 10.0) * p;
}

/* Range from data min/max: nice rounding on linear axes, whole decades on log axes. */
static void axis_fit(struct axis *a, double mn, double mx, int with_zero)
{
	if (a->log) {
		double l0 = floor(log10(mn) + 1e-9), l1 = ceil(log10(mx) - 1e-9);
		if (l1 <= l0)
			l1 = l0 + 1.0;
		a->lo = pow(10.0, l0);
		a->hi = pow(10.0, l1);
		return;
	}
	if (with_zero && mn >= 0.0 && (mn < 0.35 * mx || mn == mx))
		mn = 0.0;
	if (mx - mn <= 1e-12 * fmax(fabs(mx), 1e-300)) {
		double d = mx != 0.0 ? 0.1 * fabs(mx) : 1.0;
		mn -= d;
		mx += d;
	}
	double st = nice_step(mx - mn, 5);
	a->lo = floor(mn / st + 1e-9) * st;
	a->hi = ceil(mx / st - 1e-9) * st;
	if (a->hi <= a->lo)
		a->hi = a->lo + st;
}

static void tick_label(char *s, size_t n, double v, double step)
{
	if (fabs(v) < 1e-12 * fmax(step, 1e-300))
		v = 0.0;
	if (fabs(v) >= 1e5 || (v != 0.0 && fabs(v) < 1e-3)) {
		snprintf(s, n, "%.2g", v);
		return;
	}
	int dec = step >= 1.0 ? 0 : (int)ceil(-log10(step) - 1e-9);
	snprintf(s, n, "%.*f", dec > 6 ? 6 : dec, v);
}

static int axis_ticks(const struct axis *a, struct tick *t)
{
	int n = 0;

	if (a->log) {
		double l0 = floor(log10(a->lo) + 1e-9), l1 = ceil(log10(a->hi) - 1e-9);
		int dense = l1 - l0 <= 2.0;
		/* past 6 decades the minor ticks would run out of room (and blur into the grid):
		 * one tick per decade, so that the labels reach the top */
		int minors = l1 - l0 <= 6.0 ? 9 : 1;
		for (double l = l0; l <= l1 && n < MAX_TICKS - 9; l += 1.0) {
			for (int m = 1; m <= minors; m++) {
				double v = (double)m * pow(10.0, l);
				if (v < a->lo * (1 - 1e-9) || v > a->hi * (1 + 1e-9))
					continue;
				t[n].v = v;
				t[n].major = m == 1 || (dense && (m == 2 || m == 5));
				t[n].text[0] = 0;
				if (t[n].major)
					snprintf(t[n].text, sizeof t[n].text, "%g", v);
				n++;
			}
		}
		return n;
	}
	double st = nice_step(a->hi - a->lo, 5);
	for (double v = ceil(a->lo / st - 1e-9) * st; v <= a->hi + 1e-9 * st && n < MAX_TICKS;
	     v += st) {
		t[n].v = v;
		t[n].major = 1;
		tick_label(t[n].text, sizeof t[n].text, v, st);
		n++;
	}
	return n;
}

/* One-third-octave nominal centre (ISO 266 R10 series) when fc is within 3 % of one. */
void hav_plot_band_label(char *s, size_t n, double fc)
{
	static const double r10[] = {1.0, 1.25, 1.6, 2.0, 2.5, 3.15, 4.0, 5.0, 6.3, 8.0, 10.0};
	double p = pow(10.0, floor(log10(fc))), m = fc / p;

	if (!(fc > 0.0) || !isfinite(fc)) {
		snprintf(s, n, "?");
		return;
	}
	for (size_t i = 0; i < sizeof r10 / sizeof r10[0]; i++)
		if (fabs(m / r10[i] - 1.0) < 0.03) {
			snprintf(s, n, "%g", r10[i] * p);
			return;
		}
	snprintf(s, n, "%.3g", fc);
}

/* ---- validation ---------------------------------------------------------------------------- */

static int check_chart(const hav_plot_chart *c, size_t k, const char *path, char *err,
		       size_t errlen)
{
	if (!c->series || !c->nseries)
		return fail(err, errlen, -EINVAL, path, "panel %zu: no series", k + 1);
	for (size_t i = 0; i < c->nseries; i++) {
		const hav_plot_series *s = &c->series[i];
		if (!s->x || !s->y || !s->n)
			return fail(err, errlen, -EINVAL, path, "panel %zu, series \"%s\": no points",
				    k + 1, s->label ? s->label : "");
		if (c->kind == HAV_PLOT_BARS && s->n != c->series[0].n)
			return fail(err, errlen, -EINVAL, path,
				    "panel %zu, series \"%s\": %zu bars, expected %zu", k + 1,
				    s->label ? s->label : "", s->n, c->series[0].n);
	}
	if ((c->nhlines && !c->hlines) || (c->nvlines && !c->vlines) || (c->nynames && !c->ynames))
		return fail(err, errlen, -EINVAL, path, "panel %zu: NULL marks or names", k + 1);
	if ((c->xmin != 0.0 || c->xmax != 0.0) &&
	    (!(c->xmax > c->xmin) || (c->xscale == HAV_PLOT_LOG && !(c->xmin > 0.0))))
		return fail(err, errlen, -EINVAL, path, "panel %zu: bad x range %g..%g", k + 1,
			    c->xmin, c->xmax);
	if ((c->ymin != 0.0 || c->ymax != 0.0) &&
	    (!(c->ymax > c->ymin) || (c->yscale == HAV_PLOT_LOG && !(c->ymin > 0.0))))
		return fail(err, errlen, -EINVAL, path, "panel %zu: bad y range %g..%g", k + 1,
			    c->ymin, c->ymax);
	return 0;
}

/* Points of series i that can be drawn on these axes. */
static size_t drawable(const hav_plot_series *s, const struct axis *ax, const struct axis *ay)
{
	size_t n = 0;
	for (size_t j = 0; j < s->n; j++)
		n += axis_ok(ax, s->x[j]) && axis_ok(ay, s->y[j]);
	return n;
}

/* Axes of a panel from its data. Returns 1 when no series has a point to draw: the axes are
 * then the data's x (or 0..1) and a plain 0..1 (1..10 log) y, for a panel that says so. */
static int chart_axes(const hav_plot_chart *c, struct axis *ax, struct axis *ay)
{
	int empty = 1;

	double xmn = INFINITY, xmx = -INFINITY, ymn = INFINITY, ymx = -INFINITY;

	ax->log = c->kind == HAV_PLOT_LINES && c->xscale == HAV_PLOT_LOG;
	ay->log = !c->ynames && c->yscale == HAV_PLOT_LOG;
	for (size_t i = 0; i < c->nseries; i++) {
		const hav_plot_series *s = &c->series[i];
		if (drawable(s, ax, ay))
			empty = 0;
		for (size_t j = 0; j < s->n; j++) {
			if (axis_ok(ax, s->x[j])) {
				xmn = fmin(xmn, s->x[j]);
				xmx = fmax(xmx, s->x[j]);
			}
			if (axis_ok(ay, s->y[j])) {
				ymn = fmin(ymn, s->y[j]);
				ymx = fmax(ymx, s->y[j]);
			}
		}
	}
	for (size_t i = 0; i < c->nhlines; i++)
		if (axis_ok(ay, c->hlines[i].at)) {
			ymn = fmin(ymn, c->hlines[i].at);
			ymx = fmax(ymx, c->hlines[i].at);
		}
	for (size_t i = 0; i < c->nvlines; i++)
		if (axis_ok(ax, c->vlines[i].at)) {
			xmn = fmin(xmn, c->vlines[i].at);
			xmx = fmax(xmx, c->vlines[i].at);
		}
	if (c->kind == HAV_PLOT_BARS) {
		ax->lo = -0.5;
		ax->hi = (double)c->series[0].n - 0.5;
	} else if (c->xmin != 0.0 || c->xmax != 0.0) {
		ax->lo = c->xmin;
		ax->hi = c->xmax;
	} else if (xmn > xmx) {
		ax->lo = ax->log ? 1.0 : 0.0;
		ax->hi = ax->log ? 10.0 : 1.0;
	} else if (ax->log) {
		ax->lo = xmn; /* a frequency axis spans the data exactly */
		ax->hi = xmx > xmn ? xmx : xmn * 10.0;
	} else {
		axis_fit(ax, xmn, xmx, 0);
		if (xmx > xmn) { /* time axes: the data's own span */
			ax->lo = xmn;
			ax->hi = xmx;
		}
	}
	if (c->ynames) {
		ay->lo = -0.5;
		ay->hi = (double)c->nynames - 0.5;
	} else if (c->ymin != 0.0 || c->ymax != 0.0) {
		ay->lo = c->ymin;
		ay->hi = c->ymax;
	} else if (empty || ymn > ymx) {
		/* nothing of the data on it: a neutral axis (reference lines alone do not make
		 * a scale worth reading) */
		ay->lo = ay->log ? 1.0 : 0.0;
		ay->hi = ay->log ? 10.0 : 1.0;
	} else {
		if (c->kind == HAV_PLOT_BARS && !ay->log)
			ymn = fmin(ymn, 0.0);
		axis_fit(ay, ymn, ymx, 1);
		if (!ay->log)
			ay->hi += 0.04 * (ay->hi - ay->lo); /* room for the top line's label */
	}
	return empty;
}

/* ---- drawing ------------------------------------------------------------------------------- */

struct frame {
	double x, y, w, h; /* plot area, px */
};

static double px_x(const struct frame *f, const struct axis *a, double v)
{
	return f->x + axis_frac(a, v) * f->w;
}

static double px_y(const struct frame *f, const struct axis *a, double v)
{
	return f->y + f->h - axis_frac(a, v) * f->h;
}

/* Dots: the valid ones in one filled path, the others in one stroked path (small SVG); a dot
 * on the same pixel as the previous one adds nothing and is skipped. */
static void draw_points(cairo_t *cr, const hav_plot_series *s, unsigned col,
			const struct frame *f, const struct axis *ax, const struct axis *ay)
{
	for (int pass = 1; pass >= 0; pass--) {
		long lx = LONG_MIN, ly = LONG_MIN;
		for (size_t j = 0; j < s->n; j++) {
			if (!axis_ok(ax, s->x[j]) || !axis_ok(ay, s->y[j]))
				continue;
			if ((!s->valid || s->valid[j] != 0) != pass)
				continue;
			double x = px_x(f, ax, s->x[j]), y = px_y(f, ay, s->y[j]);
			if (lround(x) == lx && lround(y) == ly)
				continue;
			lx = lround(x);
			ly = lround(y);
			cairo_new_sub_path(cr);
			cairo_arc(cr, x, y, pass ? 2.2 : 2.0, 0, 2 * M_PI);
		}
		if (pass) {
			rgb(cr, col);
			cairo_fill(cr);
		} else {
			rgb(cr, C_INVALID);
			cairo_set_line_width(cr, 0.8);
			cairo_stroke(cr);
		}
	}
}

struct pen {
	cairo_t *cr;
	int down, step;
	double py;
};

static void pen_to(struct pen *p, double x, double y)
{
	if (!p->down)
		cairo_move_to(p->cr, x, y);
	else if (p->step) {
		cairo_line_to(p->cr, x, p->py);
		cairo_line_to(p->cr, x, y);
	} else
		cairo_line_to(p->cr, x, y);
	p->down = 1;
	p->py = y;
}

static void draw_series(cairo_t *cr, const hav_plot_chart *c, size_t i, const struct frame *f,
			const struct axis *ax, const struct axis *ay)
{
	const hav_plot_series *s = &c->series[i];
	unsigned col = s->color ? s->color : hav_plot_palette(i);
	struct pen p = {cr, 0, s->style == HAV_PLOT_STEP, 0.0};
	/* more points than pixel columns: per column, the first, lowest, highest and last point
	 * (the drawn envelope is the same, the file stays small) */
	int decimate = s->style == HAV_PLOT_LINE && (double)s->n > 2.0 * f->w;
	long col_x = LONG_MIN;
	double fy = 0, lo = 0, hi = 0, ly = 0, cx = 0;
	size_t ilo = 0, ihi = 0;

	if (s->style == HAV_PLOT_POINTS) {
		draw_points(cr, s, col, f, ax, ay);
		return;
	}
	cairo_set_line_width(cr, s->width > 0.0 ? s->width : 1.5);
	cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
	rgb(cr, col);
	for (size_t j = 0; j < s->n; j++) {
		int gap = !axis_ok(ax, s->x[j]) || !axis_ok(ay, s->y[j]) ||
			  (s->valid && !s->valid[j]);
		double x = gap ? 0.0 : px_x(f, ax, s->x[j]), y = gap ? 0.0 : px_y(f, ay, s->y[j]);
		if (decimate && col_x != LONG_MIN && (gap || lround(floor(x)) != col_x)) {
			pen_to(&p, cx, fy);
			pen_to(&p, cx, ilo < ihi ? lo : hi);
			pen_to(&p, cx, ilo < ihi ? hi : lo);
			pen_to(&p, cx, ly);
			col_x = LONG_MIN;
		}
		if (gap) {
			p.down = 0;
			continue;
		}
		if (decimate) {
			if (col_x == LONG_MIN) {
				col_x = lround(floor(x));
				cx = x;
				fy = lo = hi = y;
				ilo = ihi = j;
			}
			if (y < lo) {
				lo = y;
				ilo = j;
			}
			if (y > hi) {
				hi = y;
				ihi = j;
			}
			ly = y;
			continue;
		}
		/* steps: a repeated value adds nothing until it changes */
		if (p.step && p.down && y == p.py && j + 1 < s->n && s->y[j + 1] == s->y[j])
			continue;
		pen_to(&p, x, y);
	}
	if (decimate && col_x != LONG_MIN) {
		pen_to(&p, cx, fy);
		pen_to(&p, cx, ilo < ihi ? lo : hi);
		pen_to(&p, cx, ilo < ihi ? hi : lo);
		pen_to(&p, cx, ly);
	}
	cairo_stroke(cr);
}

static void draw_bars(cairo_t *cr, const hav_plot_chart *c, const struct frame *f,
		      const struct axis *ay)
{
	size_t n = c->series[0].n, ns = c->nseries;
	double gw = f->w / (double)n, bw = 0.8 * gw / (double)ns;
	double base = f->y + f->h;

	for (size_t i = 0; i < ns; i++) {
		const hav_plot_series *s = &c->series[i];
		rgb(cr, s->color ? s->color : hav_plot_palette(i));
		for (size_t j = 0; j < n; j++) {
			if (!axis_ok(ay, s->y[j]))
				continue;
			double y = px_y(f, ay, fmax(s->y[j], ay->lo));
			double x = f->x + gw * (double)j + 0.1 * gw + bw * (double)i;
			if (y < f->y)
				y = f->y;
			if (base - y > 0.0) {
				cairo_rectangle(cr, x, y, bw * 0.92, base - y);
				cairo_fill(cr);
			}
		}
	}
}

/* Data drawn inside the box (px): points of line charts, bars whose top is above the box's
 * bottom edge. Used to keep labels and the legend off the data. */
static long box_hits(const hav_plot_chart *c, const struct frame *f, const struct axis *ax,
		     const struct axis *ay, double x0, double y0, double x1, double y1)
{
	long n = 0;

	if (c->kind == HAV_PLOT_BARS) {
		size_t nb = c->series[0].n;
		double gw = f->w / (double)nb;
		for (size_t j = 0; j < nb; j++) {
			double bl = f->x + gw * (double)j, br = bl + gw;
			if (br < x0 || bl > x1)
				continue;
			for (size_t i = 0; i < c->nseries; i++)
				if (axis_ok(ay, c->series[i].y[j]) &&
				    px_y(f, ay, c->series[i].y[j]) < y1 + 2.0)
					n++;
		}
		return n;
	}
	for (size_t i = 0; i < c->nseries; i++) {
		const hav_plot_series *s = &c->series[i];
		for (size_t j = 0; j < s->n; j++) {
			if (!axis_ok(ax, s->x[j]) || !axis_ok(ay, s->y[j]))
				continue;
			double x = px_x(f, ax, s->x[j]), y = px_y(f, ay, s->y[j]);
			if (x >= x0 - 2.0 && x <= x1 + 2.0 && y >= y0 - 2.0 && y <= y1 + 2.0)
				n++;
		}
	}
	return n;
}

static void draw_legend(cairo_t *cr, const hav_plot_chart *c, const struct frame *f,
			const struct axis *ax, const struct axis *ay)
{
	size_t k = 0;
	double w = 0.0, line = 17.0;

	for (size_t i = 0; i < c->nseries; i++)
		if (c->series[i].label) {
			w = fmax(w, text_width(cr, c->series[i].label, 11.5, 0));
			k++;
		}
	if (!k)
		return;
	/* the corner with the least data under it: top right, top left, bottom right, left */
	double bw = w + 38.0, bh = line * (double)k + 6.0, bx = 0.0, by = 0.0;
	long best = -1;
	for (int corner = 0; corner < 4 && best != 0; corner++) {
		double cx = corner % 2 ? f->x + 6.0 : f->x + f->w - bw - 6.0;
		double cy = corner < 2 ? f->y + 6.0 : f->y + f->h - bh - 6.0;
		long hits = box_hits(c, f, ax, ay, cx, cy, cx + bw, cy + bh);
		if (best < 0 || hits < best) {
			best = hits;
			bx = cx;
			by = cy;
		}
	}
	cairo_rectangle(cr, bx, by, bw, bh);
	cairo_set_source_rgba(cr, 1, 1, 1, 0.85);
	cairo_fill_preserve(cr);
	rgb(cr, C_GRID);
	cairo_set_line_width(cr, 1.0);
	cairo_stroke(cr);
	k = 0;
	for (size_t i = 0; i < c->nseries; i++) {
		const hav_plot_series *s = &c->series[i];
		unsigned col = s->color ? s->color : hav_plot_palette(i);
		double yy = by + 3.0 + line * ((double)k + 0.5);
		if (!s->label)
			continue;
		rgb(cr, col);
		if (c->kind == HAV_PLOT_BARS) {
			cairo_rectangle(cr, bx + 8.0, yy - 5.0, 16.0, 10.0);
			cairo_fill(cr);
		} else if (s->style == HAV_PLOT_POINTS) {
			cairo_arc(cr, bx + 16.0, yy, 3.0, 0, 2 * M_PI);
			cairo_fill(cr);
		} else {
			cairo_set_line_width(cr, 2.5);
			cairo_move_to(cr, bx + 6.0, yy);
			cairo_line_to(cr, bx + 26.0, yy);
			cairo_stroke(cr);
		}
		text(cr, bx + 32.0, yy, s->label, 0.0, 0.5, 11.5, 0, 0.0, C_TEXT);
		k++;
	}
}

/* A light box behind a label that sits on the data. */
static void halo(cairo_t *cr, double x, double y, double w)
{
	cairo_set_source_rgba(cr, 1, 1, 1, 0.8);
	cairo_rectangle(cr, x, y, w, 15.0);
	cairo_fill(cr);
}

static void draw_marks(cairo_t *cr, const hav_plot_chart *c, const struct frame *f,
		       const struct axis *ax, const struct axis *ay)
{
	static const double dash[] = {6.0, 4.0};

	cairo_set_line_width(cr, 1.4);
	for (size_t i = 0; i < c->nhlines; i++) {
		const hav_plot_mark *m = &c->hlines[i];
		unsigned col = m->color ? m->color : C_AXIS;
		if (!axis_ok(ay, m->at) || m->at < ay->lo || m->at > ay->hi)
			continue;
		double y = floor(px_y(f, ay, m->at)) + 0.5; /* on a pixel row: crisp in PNG */
		cairo_set_dash(cr, dash, m->dashed ? 2 : 0, 0);
		rgb(cr, col);
		cairo_move_to(cr, f->x, y);
		cairo_line_to(cr, f->x + f->w, y);
		cairo_stroke(cr);
		if (m->label) {
			/* at the left end, or the right one when the data cross the left box */
			double w = text_width(cr, m->label, 11.0, 1) + 4.0, lx = f->x + 4.0;
			if (box_hits(c, f, ax, ay, lx, y - 16.0, lx + w, y) &&
			    !box_hits(c, f, ax, ay, f->x + f->w - 4.0 - w, y - 16.0,
				      f->x + f->w - 4.0, y))
				lx = f->x + f->w - 4.0 - w;
			halo(cr, lx, y - 16.0, w);
			text(cr, lx + 2.0, y - 4.0, m->label, 0.0, 1.0, 11.0, 1, 0.0, col);
		}
	}
	for (size_t i = 0; i < c->nvlines; i++) {
		const hav_plot_mark *m = &c->vlines[i];
		unsigned col = m->color ? m->color : C_AXIS;
		if (c->kind == HAV_PLOT_BARS || !axis_ok(ax, m->at) || m->at < ax->lo ||
		    m->at > ax->hi)
			continue;
		double x = floor(px_x(f, ax, m->at)) + 0.5;
		cairo_set_dash(cr, dash, m->dashed ? 2 : 0, 0);
		rgb(cr, col);
		cairo_move_to(cr, x, f->y);
		cairo_line_to(cr, x, f->y + f->h);
		cairo_stroke(cr);
		if (m->label) {
			double w = text_width(cr, m->label, 11.0, 1);
			int left = x + 4.0 + w > f->x + f->w;
			/* stagger labels so that two close markers stay readable */
			double tx = left ? x - 4.0 - w : x + 4.0, ty = f->y + 4.0 + 15.0 * (double)(i % 2);
			halo(cr, tx - 2.0, ty - 1.0, w + 4.0);
			text(cr, tx, ty, m->label, 0.0, 0.0, 11.0, 1, 0.0, col);
		}
	}
	cairo_set_dash(cr, dash, 0, 0);
}

/* What a panel lacks, written in it: the whole message in the middle of an empty panel, or
 * one line at the top naming the series that have nothing to draw. */
static void draw_missing(cairo_t *cr, const hav_plot_chart *c, const struct frame *f,
			 const struct axis *ax, const struct axis *ay, int empty)
{
	char line[256] = "";
	size_t used = 0;

	if (empty) {
		char dflt[96];
		snprintf(dflt, sizeof dflt, "nothing to draw: no finite value%s",
			 ay->log || ax->log ? " > 0 on the log axis" : "");
		const char *msg = c->missing ? c->missing : dflt;
		double tw = text_width(cr, msg, 14.0, 1);
		halo(cr, f->x + f->w / 2 - tw / 2 - 6.0, f->y + f->h / 2 - 8.0, tw + 12.0);
		text(cr, f->x + f->w / 2, f->y + f->h / 2, msg, 0.5, 0.5, 14.0, 1, 0.0, C_NOTE);
		return;
	}
	for (size_t i = 0; i < c->nseries; i++) {
		const hav_plot_series *s = &c->series[i];
		if (drawable(s, ax, ay) || !s->label)
			continue;
		int k = snprintf(line + used, sizeof line - used, "%s%s", used ? ", " : "no value "
				 "to draw: ", s->label);
		if (k < 0 || (size_t)k >= sizeof line - used)
			break;
		used += (size_t)k;
	}
	if (!used)
		return;
	double tw = text_width(cr, line, 12.0, 0);
	halo(cr, f->x + f->w / 2 - tw / 2 - 4.0, f->y + 6.0, tw + 8.0);
	text(cr, f->x + f->w / 2, f->y + 7.0, line, 0.5, 0.0, 12.0, 0, 0.0, C_NOTE);
}

static void draw_chart(cairo_t *cr, const hav_plot_chart *c, double x0, double y0, double w,
		       double h, const struct axis *ax, const struct axis *ay, int empty)
{
	struct tick t[MAX_TICKS];
	struct frame f = {x0 + 78.0, y0 + (c->title ? 28.0 : 12.0), 0, 0};
	int nt;

	f.w = w - 78.0 - 24.0;
	f.h = h - (f.y - y0) - (c->xlabel ? 50.0 : 32.0);
	if (c->title)
		text(cr, f.x, y0 + 8.0, c->title, 0.0, 0.0, 14.0, 1, 0.0, C_TEXT);
	cairo_set_source_rgb(cr, 1, 1, 1);
	cairo_rectangle(cr, f.x, f.y, f.w, f.h);
	cairo_fill(cr);
	cairo_set_line_width(cr, 1.0);

	/* y grid and labels */
	if (c->ynames) {
		for (size_t i = 0; i < c->nynames; i++) {
			double y = px_y(&f, ay, (double)i);
			rgb(cr, C_GRID);
			cairo_move_to(cr, f.x, y);
			cairo_line_to(cr, f.x + f.w, y);
			cairo_stroke(cr);
			text(cr, f.x - 6.0, y, c->ynames[i] ? c->ynames[i] : "", 1.0, 0.5, 11.5, 0,
			     0.0, C_TEXT);
		}
	} else {
		nt = axis_ticks(ay, t);
		for (int i = 0; i < nt; i++) {
			double y = px_y(&f, ay, t[i].v);
			rgb(cr, t[i].major ? C_GRID : C_MINOR);
			cairo_move_to(cr, f.x, y);
			cairo_line_to(cr, f.x + f.w, y);
			cairo_stroke(cr);
			if (t[i].major && !empty) /* an empty panel's y scale means nothing */
				text(cr, f.x - 6.0, y, t[i].text, 1.0, 0.5, 11.5, 0, 0.0, C_TEXT);
		}
	}
	/* x grid and labels */
	if (c->kind == HAV_PLOT_BARS) {
		size_t n = c->series[0].n, step = 1;
		double gw = f.w / (double)n;
		while (gw * (double)step < 34.0)
			step++;
		for (size_t j = 0; j < n; j += step) {
			char s[32];
			double x = f.x + gw * ((double)j + 0.5);
			hav_plot_band_label(s, sizeof s, c->series[0].x[j]);
			rgb(cr, C_AXIS);
			cairo_move_to(cr, x, f.y + f.h);
			cairo_line_to(cr, x, f.y + f.h + 4.0);
			cairo_stroke(cr);
			text(cr, x, f.y + f.h + 7.0, s, 0.5, 0.0, 11.5, 0, 0.0, C_TEXT);
		}
	} else {
		double last = -1e9;
		nt = axis_ticks(ax, t);
		for (int i = 0; i < nt; i++) {
			double x = px_x(&f, ax, t[i].v);
			rgb(cr, t[i].major ? C_GRID : C_MINOR);
			cairo_move_to(cr, x, f.y);
			cairo_line_to(cr, x, f.y + f.h);
			cairo_stroke(cr);
			if (!t[i].major)
				continue;
			double tw = text_width(cr, t[i].text, 11.5, 0);
			if (x - tw / 2 < last + 6.0)
				continue;
			text(cr, x, f.y + f.h + 7.0, t[i].text, 0.5, 0.0, 11.5, 0, 0.0, C_TEXT);
			last = x + tw / 2;
		}
	}
	if (c->xlabel)
		text(cr, f.x + f.w / 2, f.y + f.h + 27.0, c->xlabel, 0.5, 0.0, 12.5, 0, 0.0,
		     C_TEXT);
	if (c->ylabel)
		text(cr, x0 + 8.0, f.y + f.h / 2, c->ylabel, 0.5, 0.0, 12.5, 0, -M_PI / 2,
		     C_TEXT);

	cairo_save(cr);
	cairo_rectangle(cr, f.x, f.y, f.w, f.h);
	cairo_clip(cr);
	if (!empty) {
		if (c->kind == HAV_PLOT_BARS)
			draw_bars(cr, c, &f, ay);
		else
			for (size_t i = 0; i < c->nseries; i++)
				draw_series(cr, c, i, &f, ax, ay);
		draw_marks(cr, c, &f, ax, ay);
	}
	draw_missing(cr, c, &f, ax, ay, empty);
	cairo_restore(cr);

	rgb(cr, C_AXIS);
	cairo_set_line_width(cr, 1.0);
	cairo_rectangle(cr, f.x + 0.5, f.y + 0.5, f.w - 1.0, f.h - 1.0);
	cairo_stroke(cr);
	if (!empty)
		draw_legend(cr, c, &f, ax, ay);
}

static cairo_status_t write_file(void *closure, const unsigned char *data, unsigned int len)
{
	return fwrite(data, 1, len, closure) == len ? CAIRO_STATUS_SUCCESS
						    : CAIRO_STATUS_WRITE_ERROR;
}

static int extension(const char *path, enum fmt *fmt)
{
	const char *dot = strrchr(path, '.');

	if (dot && !strcasecmp(dot, ".png"))
		*fmt = FMT_PNG;
	else if (dot && !strcasecmp(dot, ".svg"))
		*fmt = FMT_SVG;
	else
		return -EINVAL;
	return 0;
}

int hav_plot_check_path(const char *path, char *err, size_t errlen)
{
	enum fmt fmt;

	if (!path || !*path)
		return fail(err, errlen, -EINVAL, NULL, "no output file");
	if (extension(path, &fmt) < 0)
		return fail(err, errlen, -EINVAL, path, "unknown extension (expected .png or .svg)");
	return 0;
}

int hav_plot_page(const char *path, double width, double height, const char *title,
		  const hav_plot_chart *charts, size_t ncharts, char *err, size_t errlen)
{
	struct axis ax[16], ay[16];
	int empty[16];
	cairo_surface_t *sf = NULL;
	cairo_t *cr = NULL;
	enum fmt fmt;
	double wsum = 0.0, y;
	FILE *fp;
	int rc = 0;

	if (!path || !*path)
		return fail(err, errlen, -EINVAL, NULL, "no output file");
	if (extension(path, &fmt) < 0)
		return fail(err, errlen, -EINVAL, path, "unknown extension (expected .png or .svg)");
	if (!(width >= 200.0 && width <= 8000.0 && height >= 100.0 && height <= 8000.0))
		return fail(err, errlen, -EINVAL, path, "page size %gx%g px out of range "
			    "(200..8000 x 100..8000)", width, height);
	if (!charts || !ncharts || ncharts > 16)
		return fail(err, errlen, -EINVAL, path, "%zu panels (expected 1..16)",
			    charts ? ncharts : 0);
	for (size_t k = 0; k < ncharts; k++) {
		if ((rc = check_chart(&charts[k], k, path, err, errlen)) < 0)
			return rc;
		empty[k] = chart_axes(&charts[k], &ax[k], &ay[k]);
		wsum += charts[k].weight > 0.0 ? charts[k].weight : 1.0;
	}
	if (!(fp = fopen(path, "wb")))
		return fail(err, errlen, -errno, path, "%s", strerror(errno));
	if (fmt == FMT_PNG) {
		sf = cairo_image_surface_create(CAIRO_FORMAT_RGB24, (int)width, (int)height);
	} else {
		sf = cairo_svg_surface_create_for_stream(write_file, fp, width, height);
		cairo_svg_surface_set_document_unit(sf, CAIRO_SVG_UNIT_PX);
	}
	cr = cairo_create(sf);
	if (cairo_status(cr) != CAIRO_STATUS_SUCCESS) {
		rc = fail(err, errlen, -ENOMEM, path, "cairo: %s",
			  cairo_status_to_string(cairo_status(cr)));
		goto out;
	}
	cairo_set_source_rgb(cr, 1, 1, 1);
	cairo_paint(cr);
	y = 0.0;
	if (title) {
		text(cr, width / 2, 10.0, title, 0.5, 0.0, 16.0, 1, 0.0, C_TEXT);
		y = 34.0;
	}
	double avail = height - y - 8.0;
	for (size_t k = 0; k < ncharts; k++) {
		double h = avail * (charts[k].weight > 0.0 ? charts[k].weight : 1.0) / wsum;
		draw_chart(cr, &charts[k], 0.0, y, width, h, &ax[k], &ay[k], empty[k]);
		y += h;
	}
	cairo_surface_flush(sf);
	if (fmt == FMT_PNG) {
		cairo_status_t st = cairo_surface_write_to_png_stream(sf, write_file, fp);
		if (st != CAIRO_STATUS_SUCCESS)
			rc = fail(err, errlen, -EIO, path, "cannot write PNG: %s",
				  cairo_status_to_string(st));
	}
out:
	if (cr)
		cairo_destroy(cr);
	if (sf) {
		cairo_surface_finish(sf); /* SVG: writes the document */
		if (!rc && cairo_surface_status(sf) != CAIRO_STATUS_SUCCESS)
			rc = fail(err, errlen, -EIO, path, "cannot write SVG: %s",
				  cairo_status_to_string(cairo_surface_status(sf)));
		cairo_surface_destroy(sf);
	}
	if (fclose(fp) != 0 && !rc)
		rc = fail(err, errlen, -errno, path, "%s", strerror(errno));
	if (rc)
		remove(path); /* unchecked: rc is the error reported; this tidies up */
	return rc;
}

/* ---- ready-made pages ---------------------------------------------------------------------- */

static void hours(char *s, size_t n, double t_s)
{
	if (t_s >= 3600.0)
		snprintf(s, n, "%.3g h", t_s / 3600.0);
	else if (t_s >= 60.0)
		snprintf(s, n, "%.3g min", t_s / 60.0);
	else
		snprintf(s, n, "%.3g s", t_s);
}

int hav_plot_replay_page(const char *path, const hav_plot_replay *r, char *err, size_t errlen)
{
	hav_plot_chart ch[3];
	hav_plot_series bands[2], ahv[2], track[1];
	hav_plot_mark lim[2];
	char eav[96], elv[96], tt[32], no_fop[96];
	double *cum = NULL, e = 0.0, tsum = 0.0;
	size_t nc = 0;
	int rc;

	if ((rc = hav_plot_check_path(path, err, errlen)) < 0)
		return rc;
	if (!r || (!r->n_bands && !r->n_ahv && !r->n_track))
		return fail(err, errlen, -EINVAL, path, "nothing to plot (no bands, a_hv or track)");
	if ((r->n_bands && (!r->fc_hz || !r->unweighted || !r->weighted)) ||
	    (r->n_ahv && (!r->t_s || !r->ahv)) || (r->n_track && (!r->track_t_s || !r->f_op_hz)))
		return fail(err, errlen, -EINVAL, path, "NULL array with a non-zero count");
	memset(ch, 0, sizeof ch);
	memset(bands, 0, sizeof bands);
	memset(ahv, 0, sizeof ahv);
	memset(track, 0, sizeof track);
	if (r->n_bands) {
		bands[0] = (hav_plot_series){.label = "unweighted", .x = r->fc_hz,
					     .y = r->unweighted, .n = r->n_bands, .color = 0x7f9fbf};
		bands[1] = (hav_plot_series){.label = "Wh-weighted", .x = r->fc_hz,
					     .y = r->weighted, .n = r->n_bands, .color = 0xd62728};
		ch[nc++] = (hav_plot_chart){.title = "One-third-octave bands (handle, r.m.s.)",
					    .xlabel = "band centre frequency, Hz",
					    .ylabel = "acceleration, m/s² r.m.s.",
					    .kind = HAV_PLOT_BARS, .yscale = HAV_PLOT_LOG,
					    .series = bands, .nseries = 2, .weight = 1.1,
					    .missing = "no band with energy above 0"};
	}
	if (r->n_ahv) {
		/* ISO 5349-1: A(8) = a_hv sqrt(T / 8 h), so the a_hv reaching a limit in T is
		 * limit * sqrt(8 h / T) */
		double T = r->exposure_time_s > 0.0 ? r->exposure_time_s : 8.0 * 3600.0;
		if (!(cum = malloc(r->n_ahv * sizeof *cum)))
			return fail(err, errlen, -ENOMEM, path, "out of memory");
		for (size_t i = 0; i < r->n_ahv; i++) {
			double dt = i ? r->t_s[i] - r->t_s[i - 1]
				      : (r->n_ahv > 1 ? r->t_s[1] - r->t_s[0] : 1.0);
			if (isfinite(r->ahv[i]) && isfinite(dt) && dt > 0.0) {
				e += r->ahv[i] * r->ahv[i] * dt;
				tsum += dt;
			}
			cum[i] = tsum > 0.0 ? sqrt(e / tsum) : NAN;
		}
		hours(tt, sizeof tt, T);
		snprintf(eav, sizeof eav, "EAV: a_hv %.3g m/s² gives A(8) = 2.5 m/s² in %s",
			 2.5 * sqrt(28800.0 / T), tt);
		snprintf(elv, sizeof elv, "ELV: a_hv %.3g m/s² gives A(8) = 5 m/s² in %s",
			 5.0 * sqrt(28800.0 / T), tt);
		lim[0] = (hav_plot_mark){2.5 * sqrt(28800.0 / T), eav, 0xe08000, 1};
		lim[1] = (hav_plot_mark){5.0 * sqrt(28800.0 / T), elv, 0xc00000, 1};
		ahv[0] = (hav_plot_series){.label = "a_hv (running)", .x = r->t_s, .y = r->ahv,
					   .n = r->n_ahv, .color = 0x1f77b4, .width = 1.2};
		ahv[1] = (hav_plot_series){.label = "a_hv since start (energy mean)", .x = r->t_s,
					   .y = cum, .n = r->n_ahv, .color = 0x2ca02c, .width = 2.5};
		ch[nc++] = (hav_plot_chart){.title = "Vibration total value a_hv",
					    .xlabel = "time, s", .ylabel = "a_hv, m/s²",
					    .series = ahv, .nseries = 2, .hlines = lim, .nhlines = 2,
					    .weight = 1.0, .missing = "no finite a_hv"};
	}
	if (r->n_track) {
		snprintf(no_fop, sizeof no_fop, "no operating frequency detected (%zu estimate%s, "
			 "none with a frequency)", r->n_track, r->n_track == 1 ? "" : "s");
		track[0] = (hav_plot_series){.label = "f_op", .x = r->track_t_s, .y = r->f_op_hz,
					     .valid = r->valid, .n = r->n_track,
					     .color = 0x9467bd, .style = HAV_PLOT_POINTS};
		ch[nc++] = (hav_plot_chart){.title = "Operating frequency track (hollow grey: "
						     "not valid)",
					    .xlabel = "time, s", .ylabel = "f_op, Hz",
					    .series = track, .nseries = 1, .weight = 0.85,
					    .missing = no_fop};
	}
	double wsum = 0.0;
	for (size_t k = 0; k < nc; k++)
		wsum += ch[k].weight;
	rc = hav_plot_page(path, 1000.0, 60.0 + 330.0 * wsum, r->title, ch, nc, err, errlen);
	free(cum);
	return rc;
}

int hav_plot_sweep_page(const char *path, const hav_plot_sweep *s, char *err, size_t errlen)
{
	static const char *const fallback[] = {"mode"};
	hav_plot_chart ch[5];
	hav_plot_series mag[1], ph[1], pr[1], md[1], tr[2];
	hav_plot_mark vl[2], one[1] = {{1.0, "|T| = 1", 0x808080, 1}};
	char li[64], lmt[64];
	double *kpa = NULL, *mdv = NULL;
	size_t nc = 0, nv = 0;
	int rc;

	if ((rc = hav_plot_check_path(path, err, errlen)) < 0)
		return rc;
	if (!s || (!s->n && !s->n_run))
		return fail(err, errlen, -EINVAL, path, "nothing to plot (no sweep or run)");
	if ((s->n && (!s->f_hz || !s->mag)) || (s->n_run && (!s->run_t_s || !s->pressure_pa)) ||
	    (s->mode && (!s->mode_names || !s->n_modes)))
		return fail(err, errlen, -EINVAL, path, "NULL array with a non-zero count");
	if (s->mode)
		for (size_t i = 0; i < s->n_run; i++)
			if (s->mode[i] < 0 || (size_t)s->mode[i] >= s->n_modes)
				return fail(err, errlen, -EINVAL, path, "sample %zu: mode %d is not "
					    "0..%zu", i, s->mode[i], s->n_modes - 1);
	memset(ch, 0, sizeof ch);
	if (isfinite(s->f_i_hz) && s->f_i_hz > 0.0) {
		snprintf(li, sizeof li, "f_I %.3g Hz", s->f_i_hz);
		vl[nv++] = (hav_plot_mark){s->f_i_hz, li, 0x2ca02c, 1};
	}
	if (isfinite(s->f_mt_hz) && s->f_mt_hz > 0.0) {
		snprintf(lmt, sizeof lmt, "f_MT %.3g Hz", s->f_mt_hz);
		vl[nv++] = (hav_plot_mark){s->f_mt_hz, lmt, 0xd62728, 1};
	}
	if (s->n) {
		mag[0] = (hav_plot_series){.label = "|T| handle", .x = s->f_hz, .y = s->mag,
					   .n = s->n, .color = 0x1f77b4, .width = 2.0};
		ch[nc++] = (hav_plot_chart){.title = "Transmissibility magnitude",
					    .xlabel = "frequency, Hz", .ylabel = "|T|",
					    .xscale = HAV_PLOT_LOG, .yscale = HAV_PLOT_LOG,
					    .series = mag, .nseries = 1, .hlines = one, .nhlines = 1,
					    .vlines = vl, .nvlines = nv, .weight = 1.2};
		if (s->phase_deg) {
			ph[0] = (hav_plot_series){.label = "phase", .x = s->f_hz, .y = s->phase_deg,
						  .n = s->n, .color = 0x9467bd, .width = 2.0};
			ch[nc++] = (hav_plot_chart){.title = "Transmissibility phase",
						    .xlabel = "frequency, Hz",
						    .ylabel = "phase, degrees",
						    .xscale = HAV_PLOT_LOG, .series = ph, .nseries = 1,
						    .vlines = vl, .nvlines = nv, .weight = 0.9};
		}
	}
	if (s->n_run) {
		if (!(kpa = malloc(s->n_run * sizeof *kpa)) ||
		    !(mdv = malloc(s->n_run * sizeof *mdv))) {
			free(kpa);
			return fail(err, errlen, -ENOMEM, path, "out of memory");
		}
		for (size_t i = 0; i < s->n_run; i++) {
			kpa[i] = s->pressure_pa[i] / 1000.0;
			mdv[i] = s->mode ? (double)s->mode[i] : 0.0;
		}
		pr[0] = (hav_plot_series){.label = NULL, .x = s->run_t_s, .y = kpa,
					  .n = s->n_run, .color = 0xff7f0e, .width = 2.0,
					  .style = HAV_PLOT_STEP};
		ch[nc++] = (hav_plot_chart){.title = "Absorber pressure", .xlabel = "time, s",
					    .ylabel = "pressure, kPa", .series = pr, .nseries = 1,
					    .weight = 0.8};
		if (s->mode) {
			md[0] = (hav_plot_series){.x = s->run_t_s, .y = mdv, .n = s->n_run,
						  .color = 0x8c564b, .width = 2.5,
						  .style = HAV_PLOT_STEP};
			ch[nc++] = (hav_plot_chart){.title = "Mode", .xlabel = "time, s",
						    .series = md, .nseries = 1,
						    .ynames = s->mode_names ? s->mode_names : fallback,
						    .nynames = s->n_modes, .weight = 0.55};
		}
		size_t nt = 0;
		if (s->run_f_op_hz)
			tr[nt++] = (hav_plot_series){.label = "f_op", .x = s->run_t_s,
						     .y = s->run_f_op_hz, .n = s->n_run,
						     .color = 0x9467bd, .width = 1.5};
		if (s->run_f_i_hz)
			tr[nt++] = (hav_plot_series){.label = "f_I", .x = s->run_t_s,
						     .y = s->run_f_i_hz, .n = s->n_run,
						     .color = 0x2ca02c, .width = 2.0};
		if (nt)
			ch[nc++] = (hav_plot_chart){.title = "Tuning: f_I following f_op",
						    .xlabel = "time, s", .ylabel = "frequency, Hz",
						    .series = tr, .nseries = nt, .weight = 0.8};
	}
	double wsum = 0.0;
	for (size_t k = 0; k < nc; k++)
		wsum += ch[k].weight;
	rc = hav_plot_page(path, 1000.0, 60.0 + 330.0 * wsum, s->title, ch, nc, err, errlen);
	free(kpa);
	free(mdv);
	return rc;
}
