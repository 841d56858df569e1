// SPDX-License-Identifier: MIT
// Tests of a person's day read back from the record store (hav_records_days, _day_load) and of
// the assessment report drawn from it (common/report): the PDF's text, read by pdftotext, is the
// database's values; the SVG is one page; hostile text in an edited store does not end it.
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <criterion/criterion.h>
#include <sqlite3.h>

#include "day.h"
#include "exposure.h"
#include "partial.h"
#include "records.h"
#include "report.h"
#include "validity.h"

static char dir[] = "/tmp/havreport.XXXXXX";
/* HAV_REPORT_KEEP=1: the files are left for a look */
static char err[800];

static void setup(void)
{
	cr_assert(mkdtemp(dir));
}

static void teardown(void)
{
	char cmd[64];
	if (getenv("HAV_REPORT_KEEP")) {
		fprintf(stderr, "report test files kept in %s\n", dir);
		return;
	}
	snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
	cr_assert_eq(system(cmd), 0);
}

TestSuite(report, .init = setup, .fini = teardown);

static const char *at(const char *name)
{
	static char p[4][256];
	static int k;
	k = (k + 1) % 4;
	snprintf(p[k], sizeof p[k], "%s/%s", dir, name);
	return p[k];
}

static hav_records_partial part(const char *dev, const char *op, const char *day, double ahv,
				double t)
{
	hav_records_partial p;
	memset(&p, 0, sizeof p);
	snprintf(p.device_id, sizeof p.device_id, "%s", dev);
	snprintf(p.operator_id, sizeof p.operator_id, "%s", op);
	snprintf(p.day, sizeof p.day, "%s", day);
	snprintf(p.daemon_id, sizeof p.daemon_id, "gw-%s", dev);
	snprintf(p.trigger, sizeof p.trigger, "fop");
	p.ahw[0] = ahv * 0.6;
	p.ahw[1] = ahv * 0.48;
	p.ahw[2] = ahv * sqrt(1 - 0.36 - 0.2304);
	p.ahv = ahv;
	p.trigger_s = t;
	p.a8 = hav_a8(ahv, t);
	p.points = hav_points(p.a8);
	p.excluded_s = 12.0;
	p.idle_s = 600;
	p.flags_seen = 1u << 2;  /* clipping */
	p.n_flags = 6;
	p.flag_s[2] = 12.0;
	p.declared_ahv = 8.0;
	p.declared_a8 = hav_a8(8.0, t);
	p.calib_time_s = 1765951200;  /* 2025-12-17T06:00:00Z */
	p.calib_deviation_pct = -1.25;
	snprintf(p.tool_model, sizeof p.tool_model, "RH 572E");
	snprintf(p.sensor_model, sizeof p.sensor_model, "356A02");
	p.sensitivity_mv[0] = 1.04;
	p.sensitivity_mv[1] = 1.021;
	p.sensitivity_mv[2] = 0.987;
	snprintf(p.mounting, sizeof p.mounting, "adaptor");
	/* the trigger time (and the excluded 12 s): 10 min stiff at the start, the rest tracked */
	p.n_modes = HAV_PMODE_COUNT;
	p.mode_s[HAV_PMODE_SWITCHED_OFF] = 600;
	p.mode_s[HAV_PMODE_TRACKING] = t - 600 + 12;
	return p;
}

/* A store with op-1's day 2026-12-17 (two tools), 2026-12-18 (one), op-2's day (one). */
static hav_records *store(const char *name)
{
	hav_records *r = hav_records_open(at(name), HAV_RECORDS_CREATE, err, sizeof err);
	hav_records_partial ps[] = {
		part("drill-a", "op-1", "2026-12-17", 7.2, 5400),
		part("breaker-b", "op-1", "2026-12-17", 11.5, 1800),
		part("drill-a", "op-1", "2026-12-18", 6.1, 3600),
		part("drill-a", "op-2", "2026-12-17", 3.0, 900),
	};

	cr_assert_not_null(r, "%s", err);
	ps[1].declared_ahv = NAN;
	ps[1].declared_a8 = NAN;
	ps[1].calib_time_s = 0;
	ps[1].calib_deviation_pct = NAN;
	/* breaker-b: nothing known of the tool's model, the sensor or the modes */
	ps[1].tool_model[0] = ps[1].sensor_model[0] = ps[1].mounting[0] = 0;
	for (int k = 0; k < 3; k++)
		ps[1].sensitivity_mv[k] = NAN;
	ps[1].n_modes = 0;
	/* op-1's second day: 100 s of the trigger time without a mode (an older havd's share) */
	ps[2].mode_s[HAV_PMODE_TRACKING] -= 100;
	for (size_t i = 0; i < sizeof ps / sizeof *ps; i++)
		cr_assert_eq(hav_records_put(r, &ps[i]), 0);
	cr_assert_eq(hav_records_flush(r, NULL, err, sizeof err), 0, "%s", err);
	return r;
}

Test(report, a_day_reads_back_bit_for_bit)
{
	hav_records *r = store("a.db");
	hav_records_day *d = calloc(1, sizeof *d);
	hav_records_partial a = part("drill-a", "op-1", "2026-12-17", 7.2, 5400),
			    b = part("breaker-b", "op-1", "2026-12-17", 11.5, 1800);

	cr_assert_eq(hav_records_day_load(r, "op-1", "2026-12-17", d, err, sizeof err), 1, "%s",
		     err);
	cr_assert_eq(d->n_tools, 2);
	/* device order: breaker-b, drill-a */
	cr_assert_str_eq(d->tools[0].p.device_id, "breaker-b");
	cr_assert_str_eq(d->tools[1].p.device_id, "drill-a");
	for (int i = 0; i < 3; i++)
		cr_assert_eq(d->tools[1].p.ahw[i], a.ahw[i]);
	cr_assert_eq(d->tools[1].p.a8, a.a8);
	cr_assert_eq(d->tools[0].p.a8, b.a8);
	cr_assert_eq(d->tools[1].p.trigger_s, 5400);
	cr_assert_str_eq(d->tools[1].p.trigger, "fop");
	cr_assert_str_eq(d->tools[1].p.daemon_id, "gw-drill-a");
	cr_assert_eq(d->tools[1].p.flags_seen, 1u << 2);
	cr_assert_eq(d->tools[1].p.n_flags, 6);
	cr_assert_eq(d->tools[1].p.flag_s[2], 12.0);
	cr_assert_eq(d->tools[1].p.declared_ahv, 8.0);
	cr_assert(isnan(d->tools[0].p.declared_ahv), "a NULL declared value reads back as NaN");
	cr_assert_eq(d->tools[1].p.calib_time_s, 1765951200);
	cr_assert_eq(d->tools[1].p.calib_deviation_pct, -1.25);
	cr_assert(isnan(d->tools[0].p.calib_deviation_pct));
	/* the person's day: eq. 3 over the two tools, as stored */
	cr_assert_float_eq(d->a8, sqrt(a.a8 * a.a8 + b.a8 * b.a8), 1e-12);
	cr_assert_str_eq(d->status, "above_eav");
	cr_assert_eq(d->seal.seq, 0);
	cr_assert_eq(d->tools[0].seal.seq, 0);
	cr_assert_eq(d->n_amended, 0);
	/* no such day, or a bad id */
	cr_assert_eq(hav_records_day_load(r, "op-3", "2026-12-17", d, err, sizeof err), 0);
	cr_assert_eq(hav_records_day_load(r, "op 1", "2026-12-17", d, err, sizeof err), -EINVAL);
	cr_assert_eq(hav_records_day_load(r, "op-1", "2026-02-30", d, err, sizeof err), -EINVAL);
	free(d);
	hav_records_close(r);
}

Test(report, sealed_and_amended_days_say_so)
{
	hav_records *r = store("b.db");
	hav_records_day *d = calloc(1, sizeof *d);
	hav_records_partial late = part("drill-a", "op-1", "2026-12-17", 7.2, 6000);

	cr_assert_eq(hav_records_seal(r, "2026-12-17", NULL, NULL, err, sizeof err), 0, "%s", err);
	cr_assert_eq(hav_records_day_load(r, "op-1", "2026-12-17", d, err, sizeof err), 1);
	/* sealed in order: the day's device rows (by operator, device), then the person's days */
	cr_assert_eq(d->tools[0].seal.seq, 1);
	cr_assert_eq(d->tools[1].seal.seq, 2);
	cr_assert_eq(d->seal.seq, 4);
	cr_assert_eq(d->seal.is_signed, 0);
	cr_assert_neq(d->seal.seal[0] | d->seal.seal[1] | d->seal.seal[31], 0);
	/* a late partial: the tool's amendment 1 and the day's amendment 1, the latest shown */
	cr_assert_eq(hav_records_put(r, &late), 0);
	cr_assert_eq(hav_records_flush(r, NULL, err, sizeof err), 0, "%s", err);
	cr_assert_eq(hav_records_day_load(r, "op-1", "2026-12-17", d, err, sizeof err), 1);
	cr_assert_eq(d->n_amended, 2);
	cr_assert_eq(d->tools[1].amendment, 1);
	cr_assert_eq(d->tools[1].seal.seq, 0, "the amendment is live until sealed");
	cr_assert_eq(d->tools[1].p.trigger_s, 6000);
	cr_assert_eq(d->tools[0].amendment, 0);
	cr_assert_eq(d->amendment, 1);
	free(d);
	hav_records_close(r);
}

Test(report, days_of_a_person_in_a_range)
{
	hav_records *r = store("c.db");
	char days[4][32];

	cr_assert_eq(hav_records_days(r, "op-1", NULL, NULL, days, 4, err, sizeof err), 2);
	cr_assert_str_eq(days[0], "2026-12-17");
	cr_assert_str_eq(days[1], "2026-12-18");
	cr_assert_eq(hav_records_days(r, "op-1", "2026-12-18", "2026-12-31", days, 4, err,
				      sizeof err), 1);
	cr_assert_str_eq(days[0], "2026-12-18");
	cr_assert_eq(hav_records_days(r, "op-1", NULL, NULL, days, 1, err, sizeof err), 2,
		     "the count, when more than fit");
	cr_assert_eq(hav_records_days(r, "op-9", NULL, NULL, days, 4, err, sizeof err), 0);
	hav_records_close(r);
}

/* The text of a PDF by pdftotext (poppler), whitespace as it lays out. */
static char *pdf_text(const char *pdf)
{
	char cmd[600], *buf = calloc(1, 1 << 20);
	FILE *p;
	size_t n;

	snprintf(cmd, sizeof cmd, "pdftotext -layout '%s' -", pdf);
	cr_assert_not_null(p = popen(cmd, "r"));
	n = fread(buf, 1, (1 << 20) - 1, p);
	cr_assert_eq(pclose(p), 0, "pdftotext failed on %s", pdf);
	buf[n] = 0;
	return buf;
}

static void has(const char *text, const char *what)
{
	cr_assert_not_null(strstr(text, what), "the report lacks \"%s\"", what);
}

static void has_num(const char *text, double v, int decimals)
{
	char s[64];
	snprintf(s, sizeof s, "%.*f", decimals, v);
	has(text, s);
}

Test(report, the_pdf_says_what_the_store_holds)
{
	hav_records *r = store("d.db");
	hav_records_day *d = calloc(1, sizeof *d);
	char *t, seal[80], when[HAV_UTC_SIZE];

	cr_assert_eq(hav_records_seal(r, "2026-12-17", NULL, NULL, err, sizeof err), 0, "%s", err);
	cr_assert_eq(hav_report_write(r, "d.db", "op-1", "2026-12-17", "2026-12-17",
				      NULL, at("d.pdf"), err, sizeof err), 0, "%s", err);
	cr_assert_eq(hav_records_day_load(r, "op-1", "2026-12-17", d, err, sizeof err), 1);
	t = pdf_text(at("d.pdf"));
	has(t, "Hand-arm vibration exposure assessment");
	has(t, "op-1");
	has(t, "2026-12-17");
	has(t, "d.db");
	/* the day's A(8), points and verdict: the stored values, not recomputed ones */
	has_num(t, d->a8, 2);
	has_num(t, d->points, 0);
	has(t, "above the exposure action value");
	for (size_t i = 0; i < d->n_tools; i++) {
		const hav_records_partial *p = &d->tools[i].p;
		has(t, p->device_id);
		has(t, p->daemon_id);
		for (int k = 0; k < 3; k++)
			has_num(t, p->ahw[k], 2);
		has_num(t, p->ahv, 2);
		has_num(t, p->a8, 2);
		has_num(t, p->points, 0);
	}
	has(t, "1:30:00");   /* drill-a's trigger time, h:mm:ss */
	has(t, "0:30:00");
	has(t, "f_op tracked");
	/* declared beside measured, with the ratio; the tool without one says so */
	has_num(t, d->tools[1].p.declared_a8, 2);
	has_num(t, d->tools[1].p.a8 / d->tools[1].p.declared_a8, 2);
	has(t, "not configured");
	/* quality, instruments, seals */
	has(t, "clipping 0:00:12");
	has(t, "0:00:12");
	hav_utc_string(1765951200, when, sizeof when);
	has(t, when);
	has(t, "-1.25 %");
	has(t, "none on record");
	/* every column's title drawn (a table once drew one fewer than it had) */
	const char *hl = strstr(t, "estimate A_i(8)"), *eol = hl ? strchr(hl, '\n') : NULL;
	cr_assert(hl && eol, "no declared table");
	cr_assert(memmem(hl, (size_t)(eol - hl), "ratio", 5), "the ratio column has no title");
	has(t, "sensitivity x / y / z (mV per m/s\xc2\xb2)");
	has(t, "mounting");
	/* the tool's model, the sensor chain, the absorber's modes; breaker-b has none */
	has(t, "RH 572E");
	has(t, "356A02");
	has(t, "1.040 / 1.021 / 0.987");
	has(t, "adaptor");
	has(t, "switched_off 0:10:00 (11 %)");  /* of 1:30:12 */
	has(t, "tracking 1:20:12 (89 %)");
	has(t, "breaker-b: no mode on record (from an older havd)");
	cr_assert_null(strstr(t, "has no mode on record"), "every second of drill-a has a mode");
	snprintf(seal, sizeof seal, "seal %lld unsigned", (long long)d->seal.seq);
	has(t, seal);
	snprintf(seal, sizeof seal, "%02x%02x%02x%02x", d->seal.seal[0], d->seal.seal[1],
		 d->seal.seal[2], d->seal.seal[3]);
	has(t, seal);
	cr_assert_null(strstr(t, "not sealed"), "a sealed day is not called live");
	has(t, "Verified when printed: the store's chain holds (seals 1..");
	has(t, "signatures not checked (no public key given)");
	cr_assert_null(strstr(t, "does not follow"), "a consistent day is called inconsistent");
	free(t);
	free(d);
	hav_records_close(r);
}

Test(report, a_live_day_over_the_elv_says_both)
{
	hav_records *r = hav_records_open(at("e.db"), HAV_RECORDS_CREATE, err, sizeof err);
	hav_records_partial p = part("breaker-b", "op-1", "2026-12-17", 16.0, 4 * 3600);
	char *t;

	cr_assert_eq(hav_records_put(r, &p), 0);
	cr_assert_eq(hav_records_flush(r, NULL, err, sizeof err), 0, "%s", err);
	cr_assert_eq(hav_report_write(r, "e.db", "op-1", "2026-12-17", "2026-12-17", NULL, at("e.pdf"),
				      err, sizeof err), 0, "%s", err);
	t = pdf_text(at("e.pdf"));
	has(t, "ABOVE THE EXPOSURE LIMIT VALUE");
	has(t, "This day is not sealed");
	has_num(t, hav_a8(16.0, 4 * 3600), 2);
	free(t);
	hav_records_close(r);
}

Test(report, open_bounds_take_every_day_on_their_side)
{
	hav_records *r = store("o.db");
	char *t;

	cr_assert_eq(hav_report_write(r, "o.db", "op-1", "2026-12-18", NULL, NULL, at("o.pdf"), err,
				      sizeof err), 0, "%s", err);
	t = pdf_text(at("o.pdf"));
	cr_assert(strstr(t, "2026-12-18") && !strstr(t, "2026-12-17"), "from 12-18 on: %s", t);
	free(t);
	cr_assert_eq(hav_report_write(r, "o.db", "op-1", NULL, NULL, NULL, at("o2.pdf"), err,
				      sizeof err), 0, "%s", err);
	t = pdf_text(at("o2.pdf"));
	cr_assert(strstr(t, "2026-12-17") && strstr(t, "2026-12-18"), "every day");
	free(t);
	hav_records_close(r);
}

Test(report, a_range_is_a_page_a_day)
{
	hav_records *r = store("f.db");
	char *t, cmd[600];
	struct stat st;

	cr_assert_eq(hav_report_write(r, "f.db", "op-1", "2026-12-01", "2026-12-31", NULL, at("f.pdf"),
				      err, sizeof err), 0, "%s", err);
	t = pdf_text(at("f.pdf"));
	has(t, "2026-12-17");
	has(t, "2026-12-18");
	cr_assert_eq(strchr(t, '\f') != NULL, 1, "pages are form-feed separated");
	cr_assert_null(strstr(t, "op-2"), "another person's day is not in the report");
	free(t);
	/* pdftoppm renders every page (the picture looked at: docs/img/report.png) */
	snprintf(cmd, sizeof cmd, "pdftoppm -r 40 -png '%s' '%s' && test -s '%s' && test -s '%s'",
		 at("f.pdf"), at("f"), at("f-1.png"), at("f-2.png"));
	cr_assert_eq(system(cmd), 0, "pdftoppm did not render two pages");
	cr_assert_eq(stat(at("f-3.png"), &st), -1, "two days, two pages");
	hav_records_close(r);
}

Test(report, svg_is_one_page_as_long_as_the_text)
{
	hav_records *r = store("g.db");
	char buf[600];
	double w = 0, h = 0;
	FILE *f;

	cr_assert_eq(hav_report_write(r, "g.db", "op-1", "2026-12-17", "2026-12-18", NULL, at("g.svg"),
				      err, sizeof err), 0, "%s", err);
	cr_assert_not_null(f = fopen(at("g.svg"), "r"));
	cr_assert_gt(fread(buf, 1, sizeof buf - 1, f), 100);
	fclose(f);
	buf[sizeof buf - 1] = 0;
	cr_assert_not_null(strstr(buf, "<svg"));
	cr_assert_eq(sscanf(strstr(buf, "width=\""), "width=\"%lfpt\" height=\"%lfpt\"", &w, &h), 2,
		     "%s", buf);
	cr_assert_float_eq(w, 595.28, 0.01);
	cr_assert_gt(h, 900, "two days on one page are longer than A4 (%.0f pt)", h);
	cr_assert_lt(h, 4000);
	hav_records_close(r);
}

Test(report, bad_requests_leave_no_file)
{
	hav_records *r = store("h.db");
	struct stat st;

	cr_assert_eq(hav_report_write(r, "h.db", "op-1", "2026-12-17", "2026-12-17",
				      NULL, at("h.png"), err, sizeof err), -EINVAL);
	cr_assert_not_null(strstr(err, "expected .pdf or .svg"), "%s", err);
	cr_assert_eq(hav_report_write(r, "h.db", "op-9", "2026-12-17", "2026-12-17",
				      NULL, at("h.pdf"), err, sizeof err), -ENOENT);
	cr_assert_not_null(strstr(err, "no day of operator op-9"), "%s", err);
	cr_assert_eq(stat(at("h.pdf"), &st), -1);
	cr_assert_lt(hav_report_write(r, "h.db", "op-1", "2026-12-17", "2026-12-17",
				      NULL, "/nonexistent-dir/h.pdf", err, sizeof err), 0);
	cr_assert_not_null(strstr(err, "/nonexistent-dir/h.pdf"), "%s", err);
	hav_records_close(r);
}

Test(report, hostile_text_in_an_edited_store_is_drawn_harmlessly)
{
	hav_records *r = store("i.db");
	sqlite3 *db;
	char *t;

	cr_assert_eq(hav_records_seal(r, "2026-12-17", NULL, NULL, err, sizeof err), 0, "%s", err);
	hav_records_close(r);
	/* what a person with the file may write: invalid UTF-8, control characters, a long id */
	cr_assert_eq(sqlite3_open(at("i.db"), &db), SQLITE_OK);
	cr_assert_eq(sqlite3_exec(db, "UPDATE device_day SET daemon_id = x'ff41c30a1b5b316d' || "
				  "hex(randomblob(300)), trigger = 'x' || char(0) || 'y' "
				  "WHERE device_id = 'drill-a'; "
				  "UPDATE operator_day SET status = 'bogus', a8 = 1e308 "
				  "WHERE operator_id = 'op-1'",
				  NULL, NULL, NULL), SQLITE_OK, "%s", sqlite3_errmsg(db));
	sqlite3_close(db);
	r = hav_records_open(at("i.db"), HAV_RECORDS_READONLY, err, sizeof err);
	cr_assert_not_null(r, "%s", err);
	cr_assert_eq(hav_report_write(r, "i.db", "op-1", "2026-12-17", "2026-12-17",
				      NULL, at("i.pdf"), err, sizeof err), 0, "%s", err);
	t = pdf_text(at("i.pdf"));
	has(t, "?A?");   /* 0xff and the line feed replaced, the text around kept */
	has(t, "ABOVE THE EXPOSURE LIMIT VALUE");
	/* the edit is not hidden: the status against the A(8), the chain (its rows changed) */
	has(t, "\"bogus\", does not follow from its");
	has(t, "NOT VERIFIED:");
	free(t);
	hav_records_close(r);
}

Test(report, what_is_not_recorded_is_said)
{
	hav_records *r = store("n.db");
	sqlite3 *db;
	char *t;

	hav_records_close(r);
	/* a day without an A(8); a tool with every flag raised, times stored for some only */
	cr_assert_eq(sqlite3_open(at("n.db"), &db), SQLITE_OK);
	cr_assert_eq(sqlite3_exec(db, "UPDATE operator_day SET a8 = NULL WHERE operator_id = 'op-2'; "
				  "UPDATE device_day SET flags_seen = 63 | 256, flag_s = NULL, "
				  "calib_time_s = 9000000000000000000 WHERE operator_id = 'op-2'; "
				  /* a row as sealed before schema 3 */
				  "UPDATE device_day SET encoding = 1, tool_model = NULL, "
				  "sensor_model = NULL, sensitivity_x = NULL, sensitivity_y = NULL, "
				  "sensitivity_z = NULL, mounting = NULL, mode_s = NULL "
				  "WHERE operator_id = 'op-2'",
				  NULL, NULL, NULL), SQLITE_OK, "%s",
		     sqlite3_errmsg(db));
	sqlite3_close(db);
	r = hav_records_open(at("n.db"), HAV_RECORDS_READONLY, err, sizeof err);
	cr_assert_not_null(r, "%s", err);
	cr_assert_eq(hav_report_write(r, "n.db", "op-2", "2026-12-17", "2026-12-17", NULL,
				      at("n.pdf"), err, sizeof err), 0, "%s", err);
	t = pdf_text(at("n.pdf"));
	has(t, "A(8) NOT RECORDED");
	cr_assert_null(strstr(t, "below the exposure action value"), "no verdict without an A(8)");
	/* every flag named, in full (not cut off by a table cell) */
	for (int k = 0; k < HAV_FLAG_COUNT; k++)
		has(t, hav_validity_flag_name(k));
	has(t, "bit 8 (time not recorded)");
	has(t, "7 raised");
	has(t, "(no such time)");  /* a calibration time no calendar holds */
	/* a row from before schema 3: its model, sensor chain and modes not recorded (not "not
	 * configured": nobody can tell now) */
	has(t, "drill-a: not recorded (a record from before the modes were kept)");
	cr_assert_null(strstr(t, "not configured"), "an old row's model called not configured");
	has(t, "not recorded");
	free(t);
	hav_records_close(r);
}

/* Trigger time the record gives no mode for is named, with how long it is. */
Test(report, time_without_a_mode_is_named)
{
	hav_records *r = store("m.db");
	char *t;

	cr_assert_eq(hav_report_write(r, "m.db", "op-1", "2026-12-18", "2026-12-18", NULL,
				      at("m.pdf"), err, sizeof err), 0, "%s", err);
	t = pdf_text(at("m.pdf"));
	has(t, "drill-a: 0:01:40 of the trigger time has no mode on record.");
	has(t, "switched_off 0:10:00");
	free(t);
	hav_records_close(r);
}
