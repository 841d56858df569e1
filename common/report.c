// SPDX-License-Identifier: MIT
// The exposure assessment report (report.h): a small page layout (headings, lines, tables)
// over cairo's PDF and SVG surfaces.
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <unistd.h>

#include <cairo-pdf.h>
#include <cairo-svg.h>
#include <cairo.h>

#include "cli.h"
#include "day.h"
#include "exposure.h"
#include "partial.h"
#include "report.h"
#include "validity.h"

#define FONT "DejaVu Sans"
#define PAGE_W 595.28   /* A4, pt */
#define PAGE_H 841.89
#define MARGIN 40.0
#define BODY 8.0        /* body text size, pt */
#define LINE (BODY * 1.45)
#define INK 0x1a1a1a
#define GREY 0x666666
#define RULE 0xbbbbbb
#define RED 0xb00020
#define AMBER 0x9a5b00
#define GREEN 0x1b6e20

/* columns of a table's struct col array */
#define NCOLS(c) (sizeof (c) / sizeof *(c))

/* --- the page: a cursor that breaks to a new page (PDF) or grows (SVG) --- */

struct page {
	cairo_t *cr;
	int paged;             /* 1: A4 pages (PDF); 0: one page (SVG, and the measuring pass) */
	double y;              /* the cursor, pt from the top of the page */
	double bottom;         /* the largest y drawn (the SVG page's height) */
	int number;
	const hav_report_info *info;
	const hav_records_day *day;
};

static void rgb(cairo_t *cr, unsigned c)
{
	cairo_set_source_rgb(cr, ((c >> 16) & 0xff) / 255.0, ((c >> 8) & 0xff) / 255.0,
			     (c & 0xff) / 255.0);
}

static void font(cairo_t *cr, double size, int bold)
{
	cairo_select_font_face(cr, FONT, CAIRO_FONT_SLANT_NORMAL,
			       bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
	cairo_set_font_size(cr, size);
}

static double width_of(cairo_t *cr, const char *s)
{
	cairo_text_extents_t e;

	cairo_text_extents(cr, s, &e);
	return e.x_advance;
}

/* s into out: valid UTF-8 without control characters (a store's text is read from a file
 * that may have been edited; cairo refuses invalid UTF-8, and would end the whole report) */
static void printable(char *out, size_t cap, const char *s)
{
	const unsigned char *u = (const unsigned char *)s;
	size_t o = 0;

	while (*u && o + 5 < cap) {
		int len = hav_utf8_char_len((const char *)u);
		if (!len || (len == 1 && (*u < 0x20 || *u == 0x7f))) {
			out[o++] = '?';
			u++;
			continue;
		}
		memcpy(out + o, u, (size_t)len);
		o += (size_t)len;
		u += len;
	}
	out[o] = 0;
}

/* Text with its baseline at y, left (ha 0), centred (0.5) or right (1) of x, cut to fit max
 * (pt, 0: no limit) with an ellipsis; UTF-8 is cut at a character boundary. */
static void text_at(struct page *pg, double x, double y, const char *s, double ha, double max,
		    double size, int bold, unsigned color)
{
	char buf[512];
	size_t n;

	font(pg->cr, size, bold);
	printable(buf, sizeof buf, s);
	n = strlen(buf);
	while (max > 0 && n > 0 && width_of(pg->cr, buf) > max) {
		do
			n--;
		while (n > 0 && ((unsigned char)buf[n] & 0xc0) == 0x80);
		snprintf(buf + n, sizeof buf - n, "\xe2\x80\xa6");
	}
	rgb(pg->cr, color);
	cairo_move_to(pg->cr, x - ha * width_of(pg->cr, buf), y);
	cairo_show_text(pg->cr, buf);
}

static void rule(struct page *pg, double y, double x0, double x1, unsigned color, double w)
{
	rgb(pg->cr, color);
	cairo_set_line_width(pg->cr, w);
	cairo_move_to(pg->cr, x0, y);
	cairo_line_to(pg->cr, x1, y);
	cairo_stroke(pg->cr);
}

static void page_head(struct page *pg)
{
	char s[200];

	snprintf(s, sizeof s, "Hand-arm vibration exposure: %s, %s", pg->day->operator_id,
		 pg->day->day);
	text_at(pg, MARGIN, MARGIN - 14, s, 0, 0, 7, 0, GREY);
	rule(pg, MARGIN - 10, MARGIN, PAGE_W - MARGIN, RULE, 0.5);
	pg->y = MARGIN + 4;
}

static void page_foot(struct page *pg)
{
	char s[300], when[HAV_UTC_SIZE];

	hav_utc_string((int64_t)pg->info->printed, when, sizeof when);
	snprintf(s, sizeof s, "havfleet report, %s, printed %s", pg->info->store, when);
	text_at(pg, MARGIN, PAGE_H - MARGIN + 18, s, 0, PAGE_W - 2 * MARGIN - 50, 6.5, 0, GREY);
	snprintf(s, sizeof s, "page %d", pg->number);
	text_at(pg, PAGE_W - MARGIN, PAGE_H - MARGIN + 18, s, 1, 0, 6.5, 0, GREY);
}

/* Room for h more pt, or a new page (paged) */
static void need(struct page *pg, double h)
{
	if (pg->paged && pg->y + h > PAGE_H - MARGIN) {
		page_foot(pg);
		cairo_show_page(pg->cr);
		pg->number++;
		page_head(pg);
	}
}

static void advance(struct page *pg, double h)
{
	pg->y += h;
	if (pg->y > pg->bottom)
		pg->bottom = pg->y;
}

static void heading(struct page *pg, const char *s)
{
	need(pg, 3 * LINE);
	advance(pg, LINE * 1.2);
	text_at(pg, MARGIN, pg->y, s, 0, 0, 10, 1, INK);
	advance(pg, 4);
	rule(pg, pg->y, MARGIN, PAGE_W - MARGIN, RULE, 0.5);
	advance(pg, LINE * 0.9);
}

static void line(struct page *pg, unsigned color, int bold, const char *fmt, ...)
	__attribute__((format(printf, 4, 5)));
static void line(struct page *pg, unsigned color, int bold, const char *fmt, ...)
{
	char s[800], clean[800];
	const char *p;
	va_list ap;

	va_start(ap, fmt);
	vsnprintf(s, sizeof s, fmt, ap);
	va_end(ap);
	printable(clean, sizeof clean, s);
	font(pg->cr, BODY, bold);
	/* wrapped at spaces to the text width; a word longer than a line is cut by text_at */
	for (p = clean; *p;) {
		char part[800];
		size_t n = strlen(p), fit = n;
		while (fit > 0) {
			snprintf(part, sizeof part, "%.*s", (int)fit, p);
			if (width_of(pg->cr, part) <= PAGE_W - 2 * MARGIN)
				break;
			while (fit > 0 && p[fit - 1] != ' ')
				fit--;
			while (fit > 0 && p[fit - 1] == ' ')
				fit--;
		}
		if (!fit) {
			/* one word wider than the line: it alone (text_at cuts it), the rest after */
			fit = strcspn(p, " ");
		}
		need(pg, LINE);
		snprintf(part, sizeof part, "%.*s", (int)fit, p);
		text_at(pg, MARGIN, pg->y, part, 0, PAGE_W - 2 * MARGIN, BODY, bold, color);
		advance(pg, LINE);
		p += fit;
		while (*p == ' ')
			p++;
	}
}

/* A table: columns with a share of the width and an alignment; cells as strings. */
struct col {
	const char *title;
	double share;          /* of the text width */
	double ha;             /* 0 left, 1 right */
};

static void table_row(struct page *pg, const struct col *c, size_t n, const char *const *cell,
		      int bold)
{
	double x = MARGIN, w = PAGE_W - 2 * MARGIN;

	need(pg, LINE);
	for (size_t i = 0; i < n; i++) {
		double cw = c[i].share * w;
		text_at(pg, c[i].ha > 0 ? x + cw - 4 : x, pg->y, cell[i], c[i].ha, cw - 6, BODY,
			bold, bold ? GREY : INK);
		x += cw;
	}
	advance(pg, LINE);
}

static void table_head(struct page *pg, const struct col *c, size_t n)
{
	const char *t[16];

	for (size_t i = 0; i < n && i < 16; i++)
		t[i] = c[i].title;
	need(pg, 3 * LINE);
	table_row(pg, c, n, t, 1);
	rule(pg, pg->y - LINE + 3, MARGIN, PAGE_W - MARGIN, RULE, 0.4);
}

/* --- values as text --- */

static const char *num(char *buf, size_t cap, double v, int decimals)
{
	if (!isfinite(v))
		snprintf(buf, cap, "\xe2\x80\x94");   /* an em dash: not recorded */
	else
		snprintf(buf, cap, "%.*f", decimals, v);
	return buf;
}

static const char *duration(char *buf, size_t cap, double s)
{
	long t;

	if (!isfinite(s) || s < 0)
		return num(buf, cap, NAN, 0);
	t = lround(s);
	snprintf(buf, cap, "%ld:%02ld:%02ld", t / 3600, t / 60 % 60, t % 60);
	return buf;
}

static const char *trigger_text(const char *t)
{
	if (!strcmp(t, "always"))
		return "all held time";
	if (!strcmp(t, "fop"))
		return "f_op tracked";
	if (!strcmp(t, "level"))
		return "level \xe2\x89\xa5 floor";
	return "not recorded";
}

static void seal_text(char *buf, size_t cap, const hav_records_sealinfo *s, int amendment)
{
	char hex[HAV_RECORDS_SEAL_HEX];

	if (!s->seq) {
		snprintf(buf, cap, "live, not sealed%s", amendment ? " (an amendment)" : "");
		return;
	}
	hav_records_seal_hex(s->seal, hex);
	snprintf(buf, cap, "seal %lld %s%s, SHA-256 %s", (long long)s->seq,
		 s->is_signed ? "signed" : "unsigned", amendment ? ", amendment" : "", hex);
}

/* --- one day --- */

static void verdict(struct page *pg, const hav_records_day *d)
{
	char a8[32], pts[32], years[32];
	int known = isfinite(d->a8) && d->a8 >= 0;
	/* the verdict from the stored A(8); the stored status beside it when they disagree (an
	 * edited store: a report says what it holds, and that it does not add up) */
	const char *want = !known ? "" : d->a8 > HAV_ELV ? "above_elv" : d->a8 > HAV_EAV
		? "above_eav" : "below_eav";
	unsigned color = !known || d->a8 > HAV_ELV ? RED : d->a8 > HAV_EAV ? AMBER : GREEN;
	const char *what = !known
		? "A(8) NOT RECORDED: no verdict can be given"
		: d->a8 > HAV_ELV
		? "ABOVE THE EXPOSURE LIMIT VALUE (5 m/s\xc2\xb2): exposure must stop (Art. 5(3))"
		: d->a8 > HAV_EAV
		? "above the exposure action value (2.5 m/s\xc2\xb2), below the limit value (5 m/s\xc2\xb2)"
		: "below the exposure action value (2.5 m/s\xc2\xb2)";
	double bar_w = PAGE_W - 2 * MARGIN, top = HAV_ELV * 1.5, x;

	heading(pg, "Daily exposure");
	need(pg, 5 * LINE);
	line(pg, color, 1, "A(8) = %s m/s\xc2\xb2    %s points    %s", num(a8, sizeof a8, d->a8, 2),
	     num(pts, sizeof pts, d->points, 0), what);
	if (strcmp(d->status, want))
		line(pg, RED, 1, "The store's status of this day, \"%s\", does not follow from its "
		     "A(8): the record is inconsistent.", d->status);
	/* a scale of A(8) with the EAV and ELV */
	if (known && d->a8 * 1.1 > top)
		top = fmin(d->a8 * 1.1, 1e6);
	rgb(pg->cr, 0xeeeeee);
	cairo_rectangle(pg->cr, MARGIN, pg->y, bar_w, 10);
	cairo_fill(pg->cr);
	if (known) {
		rgb(pg->cr, color);
		cairo_rectangle(pg->cr, MARGIN, pg->y, bar_w * fmin(d->a8, top) / top, 10);
		cairo_fill(pg->cr);
	}
	for (int i = 0; i < 2; i++) {
		double v = i ? HAV_ELV : HAV_EAV;
		x = MARGIN + bar_w * v / top;
		rgb(pg->cr, INK);
		cairo_set_line_width(pg->cr, 1);
		cairo_move_to(pg->cr, x, pg->y - 2);
		cairo_line_to(pg->cr, x, pg->y + 12);
		cairo_stroke(pg->cr);
		text_at(pg, x, pg->y + 20, i ? "ELV 5" : "EAV 2.5", 0.5, 0, 6.5, 0, INK);
	}
	advance(pg, 24 + LINE * 0.5);
	if (known && d->a8 > 0)
		line(pg, GREY, 0, "ISO 5349-1 Annex C: at this daily exposure every working day, about "
		     "10 %% of a group would show finger blanching after %s years (D_y = 31.8 "
		     "A(8)^-1.06).", num(years, sizeof years, hav_dy_years(d->a8), 1));
	line(pg, GREY, 0, "A(8) = sqrt(\xce\xa3 A_i(8)\xc2\xb2) over the tools below (ISO 5349-1 "
	     "eq. 3); A_i(8) = a_hv,i sqrt(T_i / 8 h) (eq. 2); a_hv = sqrt(a_hwx\xc2\xb2 + "
	     "a_hwy\xc2\xb2 + a_hwz\xc2\xb2) (eq. 1).");
}

static void tools(struct page *pg, const hav_records_day *d)
{
	static const struct col c[] = {
		{"tool", 0.14, 0}, {"host (havd)", 0.14, 0}, {"a_hwx", 0.07, 1}, {"a_hwy", 0.07, 1},
		{"a_hwz", 0.07, 1}, {"a_hv", 0.07, 1}, {"trigger", 0.1, 1},
		{"obtained by", 0.15, 0}, {"A_i(8)", 0.08, 1}, {"points", 0.08, 1}};
	char b[10][96];

	heading(pg, "Tools and their partial exposures (m/s\xc2\xb2, h:mm:ss)");
	table_head(pg, c, NCOLS(c));
	for (size_t i = 0; i < d->n_tools; i++) {
		const hav_records_partial *p = &d->tools[i].p;
		const char *cell[10] = {p->device_id, p->daemon_id[0] ? p->daemon_id : "\xe2\x80\x94",
			num(b[2], 96, p->ahw[0], 2), num(b[3], 96, p->ahw[1], 2),
			num(b[4], 96, p->ahw[2], 2), num(b[5], 96, p->ahv, 2),
			duration(b[6], 96, p->trigger_s), trigger_text(p->trigger),
			num(b[8], 96, p->a8, 2), num(b[9], 96, p->points, 0)};
		table_row(pg, c, NCOLS(c), cell, 0);
	}
	if (d->n_more)
		line(pg, RED, 0, "%zu more tools on record are not shown (a report shows %d).",
		     d->n_more, HAV_RECORDS_DAY_TOOLS);
	if (!d->n_tools)
		line(pg, GREY, 0, "No tool rows on record for this day.");
}

static void declared(struct page *pg, const hav_records_day *d)
{
	static const struct col c[] = {
		{"tool", 0.1, 0}, {"model", 0.19, 0}, {"declared a_hv", 0.15, 1},
		{"trigger time", 0.13, 1}, {"estimate A_i(8)", 0.16, 1},
		{"measured A_i(8)", 0.16, 1}, {"ratio", 0.11, 1}};
	char b[7][96];
	int any = 0;

	heading(pg, "The tools: model, declared emission beside the measurement");
	line(pg, GREY, 0, "What a tag-based system reports: the manufacturer's declared a_hv "
	     "over the same trigger time (A = a_hv,decl sqrt(T / 8 h)); ratio = measured / "
	     "estimate.");
	table_head(pg, c, NCOLS(c));
	for (size_t i = 0; i < d->n_tools; i++) {
		const hav_records_partial *p = &d->tools[i].p;
		double ratio = isfinite(p->declared_a8) && p->declared_a8 > 0
			? p->a8 / p->declared_a8 : NAN;
		const char *cell[7] = {p->device_id,
			p->tool_model[0] ? p->tool_model
			: d->tools[i].schema3 ? "not configured" : "not recorded",
			num(b[2], 96, p->declared_ahv, 2), duration(b[3], 96, p->trigger_s),
			num(b[4], 96, p->declared_a8, 2), num(b[5], 96, p->a8, 2),
			num(b[6], 96, ratio, 2)};
		if (!isfinite(p->declared_ahv))
			cell[2] = "not configured";
		any |= isfinite(p->declared_ahv);
		table_row(pg, c, NCOLS(c), cell, 0);
	}
	if (!any && d->n_tools)
		line(pg, GREY, 0, "No declared value is configured for these tools (havd.conf(5) "
		     "[operators] declared; the models: [operators] models).");
}

static void quality(struct page *pg, const hav_records_day *d)
{
	static const struct col c[] = {
		{"tool", 0.3, 0}, {"excluded", 0.15, 1}, {"idle", 0.15, 1},
		{"validity flags", 0.4, 1}};
	char b[4][96], flags[800];

	heading(pg, "Measurement quality");
	line(pg, GREY, 0, "Excluded: trigger time left out of the exposure because the signal was "
	     "not valid (overload, clipping, non-finite, DC shift, settling).");
	table_head(pg, c, NCOLS(c));
	for (size_t i = 0; i < d->n_tools; i++) {
		const hav_records_partial *p = &d->tools[i].p;
		unsigned n = 0;
		for (unsigned k = 0; k < 32; k++)
			n += (p->flags_seen & (1u << k)) || (k < p->n_flags && p->flag_s[k] > 0);
		snprintf(b[3], 96, n ? "%u raised (below)" : "none", n);
		const char *cell[4] = {p->device_id, duration(b[1], 96, p->excluded_s),
			duration(b[2], 96, p->idle_s), b[3]};
		table_row(pg, c, NCOLS(c), cell, 0);
	}
	/* each tool's flags in full, wrapped: every flag raised, its time where one is stored */
	for (size_t i = 0; i < d->n_tools; i++) {
		const hav_records_partial *p = &d->tools[i].p;
		size_t off = 0;
		flags[0] = 0;
		for (unsigned k = 0; k < 32 && off < sizeof flags; k++) {
			char t[32], name[24];
			int timed = k < p->n_flags && p->flag_s[k] > 0;
			if (!(p->flags_seen & (1u << k)) && !timed)
				continue;
			if (k < HAV_FLAG_COUNT)
				snprintf(name, sizeof name, "%s", hav_validity_flag_name((int)k));
			else
				snprintf(name, sizeof name, "bit %u", k);
			off += (size_t)snprintf(flags + off, sizeof flags - off, "%s%s %s",
						off ? ", " : "", name,
						timed ? duration(t, sizeof t, p->flag_s[k])
						      : "(time not recorded)");
		}
		if (flags[0])
			line(pg, INK, 0, "%s: %s", p->device_id, flags);
	}
}

/* A tool's handle sensitivities x / y / z, mV per m/s^2, or "not recorded". */
static const char *sensitivity_text(char *buf, size_t cap, const double mv[3])
{
	char x[24], y[24], z[24];

	/* NaN (unknown) and 0 (a digital sensor: none) alike */
	if (!(mv[0] > 0) && !(mv[1] > 0) && !(mv[2] > 0))
		return "not recorded";
	snprintf(buf, cap, "%s / %s / %s", num(x, sizeof x, mv[0] > 0 ? mv[0] : NAN, 3),
		 num(y, sizeof y, mv[1] > 0 ? mv[1] : NAN, 3),
		 num(z, sizeof z, mv[2] > 0 ? mv[2] : NAN, 3));
	return buf;
}

static const char *mounting_text(const char *m)
{
	return m[0] ? m : "not recorded";
}

static void instruments(struct page *pg, const hav_records_day *d)
{
	static const struct col ch[] = {
		{"tool", 0.14, 0}, {"host (havd)", 0.16, 0}, {"handle sensor", 0.22, 0},
		{"sensitivity x / y / z (mV per m/s\xc2\xb2)", 0.34, 1}, {"mounting", 0.14, 1}};
	static const struct col c[] = {
		{"tool", 0.18, 0}, {"last calibration check", 0.32, 0},
		{"deviation", 0.2, 1}, {"age at the day's end", 0.3, 1}};
	char b[5][96];
	time_t midnight;

	heading(pg, "Instruments and their calibration checks");
	table_head(pg, ch, NCOLS(ch));
	for (size_t i = 0; i < d->n_tools; i++) {
		const hav_records_partial *p = &d->tools[i].p;
		const char *cell[5] = {p->device_id, p->daemon_id[0] ? p->daemon_id : "\xe2\x80\x94",
			p->sensor_model[0] ? p->sensor_model : "not recorded",
			sensitivity_text(b[3], 96, p->sensitivity_mv), mounting_text(p->mounting)};
		table_row(pg, ch, NCOLS(ch), cell, 0);
	}
	line(pg, GREY, 0, "The sensor, its sensitivity and its mounting as the acquisition said "
	     "when the stream attached (ISO 5349-2 \xc2\xa7" "6.1).");
	advance(pg, LINE * 0.4);
	hav_day_parse(d->day, &midnight);
	table_head(pg, c, NCOLS(c));
	for (size_t i = 0; i < d->n_tools; i++) {
		const hav_records_partial *p = &d->tools[i].p;
		const char *cell[4] = {p->device_id, "none on record", num(b[2], 96, NAN, 0),
			num(b[3], 96, NAN, 0)};
		if (p->calib_time_s > 0) {
			double age_d = ((double)midnight + 86400.0 - (double)p->calib_time_s) / 86400.0;
			hav_utc_string(p->calib_time_s, b[1], 96);
			cell[1] = b[1];
			if (isfinite(p->calib_deviation_pct))
				snprintf(b[2], 96, "%+.2f %%", p->calib_deviation_pct);
			snprintf(b[3], 96, age_d < 0 ? "after the day" : "%.1f days", age_d);
			cell[3] = b[3];
		}
		table_row(pg, c, NCOLS(c), cell, 0);
	}
	line(pg, GREY, 0, "A check is the reference vibration (e.g. 10 m/s\xc2\xb2 at 159.2 Hz) "
	     "measured through the whole chain; deviation = measured / reference - 1.");
}

/* The absorber's modes over each tool's trigger time: each mode with time, its share. */
static void modes(struct page *pg, const hav_records_day *d)
{
	char text[600], t[32];

	heading(pg, "The absorber's modes during the trigger time");
	for (size_t i = 0; i < d->n_tools; i++) {
		const hav_records_partial *p = &d->tools[i].p;
		double total = 0, held = p->trigger_s + p->excluded_s;
		size_t off = 0;
		text[0] = 0;
		for (unsigned k = 0; k < p->n_modes && off < sizeof text; k++) {
			char name[24];
			if (!(p->mode_s[k] > 0))
				continue;
			total += p->mode_s[k];
			off += (size_t)snprintf(text + off, sizeof text - off, "%s%s %s (%.0f %%)",
						off ? ", " : "", hav_partial_mode_label(k, name),
						duration(t, sizeof t, p->mode_s[k]),
						held > 0 ? 100.0 * p->mode_s[k] / held : 0.0);
		}
		if (!p->n_modes || !(total > 0))
			line(pg, GREY, 0, "%s: %s", p->device_id, !(held > 0) ? "no trigger time"
			     : d->tools[i].schema3 ? "no mode on record (from an older havd)"
			     : "not recorded (a record from before the modes were kept)");
		else
			line(pg, INK, 0, "%s: %s", p->device_id, text);
		/* time the record gives no mode for (a partial carried over from an older havd) */
		if (total > 0 && held - total > 1.0)
			line(pg, AMBER, 0, "%s: %s of the trigger time has no mode on record.",
			     p->device_id, duration(t, sizeof t, held - total));
	}
	line(pg, GREY, 0, "none: no absorber tuner on the stream; off, passive, manual: the "
	     "operator's modes; idle, switched_off (held stiff), tracking, hold: the adaptive "
	     "tuner's states; fault: the actuator watch found a fault (havd(8)).");
}

static void seals(struct page *pg, const hav_records_day *d)
{
	char s[200];
	int live = !d->seal.seq;

	heading(pg, "The record and its seal");
	/* what was verified when the report was made: a seal printed is not yet a seal checked */
	line(pg, pg->info->verified ? GREEN : RED, 1, "%s", pg->info->verdict);
	for (size_t i = 0; i < d->n_tools; i++)
		live |= !d->tools[i].seal.seq;
	if (live)
		line(pg, RED, 1, "This day is not sealed (yet): its values may still change; a "
		     "sealed record is final.");
	seal_text(s, sizeof s, &d->seal, d->amendment);
	line(pg, INK, 0, "person's day (amendment %d): %s", d->amendment, s);
	for (size_t i = 0; i < d->n_tools; i++) {
		seal_text(s, sizeof s, &d->tools[i].seal, d->tools[i].amendment);
		line(pg, INK, 0, "%s (amendment %d): %s", d->tools[i].p.device_id,
		     d->tools[i].amendment, s);
	}
	if (d->n_amended)
		line(pg, AMBER, 0, "%zu late rows arrived after this day was sealed and were added as "
		     "amendments (the latest of each is shown; none replaces a sealed row).",
		     d->n_amended);
	line(pg, GREY, 0, "Verify: havfleet verify --db FILE --key site.pub checks every seal of "
	     "the store and its signatures (exit 0 when the chain holds).");
}

static void render_day(struct page *pg, const hav_records_day *d, double y0)
{
	char when[HAV_UTC_SIZE];

	pg->day = d;
	if (pg->paged || y0 <= 0) {
		page_head(pg);
	} else {
		rule(pg, y0 - LINE, MARGIN, PAGE_W - MARGIN, INK, 1);
		pg->y = y0;
	}
	text_at(pg, MARGIN, pg->y + 12, "Hand-arm vibration exposure assessment", 0, 0, 15, 1,
		INK);
	advance(pg, 12 + LINE * 1.3);
	line(pg, GREY, 0, "ISO 5349-1:2001 and ISO 5349-2:2001; Directive 2002/44/EC (EAV 2.5, "
	     "ELV 5 m/s\xc2\xb2 A(8))");
	advance(pg, LINE * 0.4);
	need(pg, LINE * 2);
	text_at(pg, MARGIN, pg->y, "Operator", 0, 0, BODY, 0, GREY);
	text_at(pg, MARGIN + 60, pg->y, d->operator_id, 0, 180, BODY + 2, 1, INK);
	text_at(pg, MARGIN + 260, pg->y, "Day", 0, 0, BODY, 0, GREY);
	text_at(pg, MARGIN + 290, pg->y, d->day, 0, 0, BODY + 2, 1, INK);
	advance(pg, LINE * 1.2);
	hav_utc_string((int64_t)pg->info->printed, when, sizeof when);
	line(pg, GREY, 0, "Record store %s, printed %s, %zu tool%s", pg->info->store, when,
	     d->n_tools, d->n_tools == 1 ? "" : "s");
	verdict(pg, d);
	tools(pg, d);
	declared(pg, d);
	quality(pg, d);
	instruments(pg, d);
	modes(pg, d);
	seals(pg, d);
}

static void render(struct page *pg, const hav_records_day *days, size_t n)
{
	pg->number = 1;
	for (size_t i = 0; i < n; i++) {
		/* PDF: each day on a page of its own; SVG: the next day below the last line */
		if (i && pg->paged) {
			page_foot(pg);
			cairo_show_page(pg->cr);
			pg->number++;
		}
		render_day(pg, &days[i], i ? pg->y + 2 * LINE : 0);
	}
	if (pg->paged)
		page_foot(pg);
}

/* --- files --- */

static const char *ext_of(const char *path)
{
	const char *dot = path ? strrchr(path, '.') : NULL;

	return dot && !strchr(dot, '/') ? dot : "";
}

int hav_report_check_path(const char *path, char *err, size_t errlen)
{
	const char *e = ext_of(path);

	if (path && *path && (!strcasecmp(e, ".pdf") || !strcasecmp(e, ".svg")))
		return 0;
	if (err && errlen)
		snprintf(err, errlen, "%s: unknown extension (expected .pdf or .svg)",
			 path && *path ? path : "report: no output file");
	return -EINVAL;
}

static cairo_status_t write_file(void *closure, const unsigned char *data, unsigned int len)
{
	return fwrite(data, 1, len, closure) == len ? CAIRO_STATUS_SUCCESS
						    : CAIRO_STATUS_WRITE_ERROR;
}

static int fail(char *err, size_t errlen, int rc, const char *path, const char *why)
{
	if (err && errlen)
		snprintf(err, errlen, "%s: %s", path, why);
	return rc;
}

int hav_report_render(const char *path, const hav_records_day *days, size_t n_days,
		      const hav_report_info *info, char *err, size_t errlen)
{
	struct page pg;
	cairo_surface_t *sf;
	cairo_status_t st;
	int pdf, rc = 0;
	double height = PAGE_H;
	FILE *fp;

	if (hav_report_check_path(path, err, errlen) < 0)
		return -EINVAL;
	if (!days || !info || !info->store || !info->verdict || !n_days ||
	    n_days > HAV_REPORT_DAYS_MAX)
		return fail(err, errlen, -EINVAL, path, "bad arguments (no day, or too many)");
	pdf = !strcasecmp(ext_of(path), ".pdf");
	if (!pdf) {
		/* one page: measure the text's height first, on a surface that draws nothing */
		cairo_surface_t *rec = cairo_recording_surface_create(CAIRO_CONTENT_COLOR, NULL);
		memset(&pg, 0, sizeof pg);
		pg.cr = cairo_create(rec);
		pg.info = info;
		render(&pg, days, n_days);
		st = cairo_status(pg.cr);
		cairo_destroy(pg.cr);
		cairo_surface_destroy(rec);
		if (st != CAIRO_STATUS_SUCCESS)
			return fail(err, errlen, -ENOMEM, path, cairo_status_to_string(st));
		height = pg.bottom + MARGIN;
	}
	if (!(fp = fopen(path, "wb")))
		return fail(err, errlen, -errno, path, strerror(errno));
	sf = pdf ? cairo_pdf_surface_create_for_stream(write_file, fp, PAGE_W, PAGE_H)
		 : cairo_svg_surface_create_for_stream(write_file, fp, PAGE_W, height);
	if (pdf) {
		char title[200];
		snprintf(title, sizeof title, "Hand-arm vibration exposure: %s, %s%s%s",
			 days[0].operator_id, days[0].day, n_days > 1 ? " to " : "",
			 n_days > 1 ? days[n_days - 1].day : "");
		cairo_pdf_surface_set_metadata(sf, CAIRO_PDF_METADATA_TITLE, title);
		cairo_pdf_surface_set_metadata(sf, CAIRO_PDF_METADATA_CREATOR, "havfleet report");
	}
	memset(&pg, 0, sizeof pg);
	pg.cr = cairo_create(sf);
	pg.paged = pdf;
	pg.info = info;
	if (!pdf) {
		rgb(pg.cr, 0xffffff);
		cairo_paint(pg.cr);
	}
	render(&pg, days, n_days);
	cairo_show_page(pg.cr);
	st = cairo_status(pg.cr);
	cairo_destroy(pg.cr);
	cairo_surface_finish(sf);
	if (st == CAIRO_STATUS_SUCCESS)
		st = cairo_surface_status(sf);
	cairo_surface_destroy(sf);
	if (fclose(fp) != 0 && st == CAIRO_STATUS_SUCCESS)
		st = CAIRO_STATUS_WRITE_ERROR;
	if (st != CAIRO_STATUS_SUCCESS) {
		rc = fail(err, errlen, st == CAIRO_STATUS_NO_MEMORY ? -ENOMEM : -EIO, path,
			  cairo_status_to_string(st));
		/* a half-written report is no report: nothing is left under its name */
		if (unlink(path) < 0 && errno != ENOENT && err && errlen)
			snprintf(err + strlen(err), errlen - strlen(err), " (and not removed)");
	}
	return rc;
}

int hav_report_write(hav_records *r, const char *store_name, const char *operator_id,
		     const char *from, const char *to, const char *pub_pem, const char *path,
		     char *err, size_t errlen)
{
	char (*list)[32] = NULL, verdict[600];
	hav_records_day *days = NULL;
	hav_report_info info = {store_name, time(NULL), NULL, 0};
	long n;
	int rc = 0;

	if (hav_report_check_path(path, err, errlen) < 0)
		return -EINVAL;
	list = calloc(HAV_REPORT_DAYS_MAX, sizeof *list);
	if (!list)
		return fail(err, errlen, -ENOMEM, path, "out of memory");
	n = hav_records_days(r, operator_id, from, to, list, HAV_REPORT_DAYS_MAX, err, errlen);
	if (n < 0) {
		rc = (int)n;
		goto out;
	}
	if (n == 0) {
		snprintf(err, errlen, "%s: no day of operator %s from %s to %s on record", store_name,
			 operator_id, from ? from : "the first", to ? to : "the last");
		rc = -ENOENT;
		goto out;
	}
	if (n > HAV_REPORT_DAYS_MAX) {
		snprintf(err, errlen, "%s: %ld days in the range; a report takes at most %d",
			 store_name, n, HAV_REPORT_DAYS_MAX);
		rc = -EINVAL;
		goto out;
	}
	if (!(days = calloc((size_t)n, sizeof *days))) {
		rc = fail(err, errlen, -ENOMEM, path, "out of memory");
		goto out;
	}
	for (long i = 0; i < n; i++) {
		rc = hav_records_day_load(r, operator_id, list[i], &days[i], err, errlen);
		if (rc <= 0) {
			if (!rc) {
				/* listed a moment ago: another writer removed it; not a report */
				snprintf(err, errlen, "%s: day %s changed while it was read", store_name,
					 list[i]);
				rc = -EIO;
			}
			goto out;
		}
	}
	{
		/* the store verified as it is read: the report says whether its seals hold */
		hav_records_verdict v;
		char verr[300];
		int vr = hav_records_verify(r, pub_pem, &v, verr, sizeof verr);
		if (vr == 0)
			snprintf(verdict, sizeof verdict, "Verified when printed: the store's chain "
				 "holds (seals %lld..%lld)%s.", (long long)v.first, (long long)v.last,
				 pub_pem ? ", every signature by the site's key"
					 : "; signatures not checked (no public key given)");
		else if (vr == 1)
			snprintf(verdict, sizeof verdict, "NOT VERIFIED: %s", v.bad);
		else
			snprintf(verdict, sizeof verdict, "NOT VERIFIED: %s", verr);
		info.verified = vr == 0;
		info.verdict = verdict;
	}
	rc = hav_report_render(path, days, (size_t)n, &info, err, errlen);
out:
	free(days);
	free(list);
	return rc;
}
