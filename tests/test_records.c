// SPDX-License-Identifier: MIT
// Tests of common/records: the schema and its migrations, rows as state (not events), people's
// days by ISO 5349-1 eq. 3, amendments of sealed days, two stores alike, the seal chain and
// what an adversary does to it (a value changed, a row deleted, seals reordered, a record of
// another site's key), hostile files, a full database.
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <criterion/criterion.h>
#include <openssl/evp.h>
#include <openssl/pem.h>
#include <sqlite3.h>

#include "exposure.h"
#include "records.h"

static char dir[] = "/tmp/havrec.XXXXXX";
static char err[800];

static void setup(void)
{
	cr_assert(mkdtemp(dir));
}

static void teardown(void)
{
	char cmd[64];
	snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
	cr_assert_eq(system(cmd), 0);
}

TestSuite(records, .init = setup, .fini = teardown);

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
	snprintf(p.daemon_id, sizeof p.daemon_id, "gw-1");
	snprintf(p.trigger, sizeof p.trigger, "level");
	p.ahw[0] = ahv * 0.6;
	p.ahw[1] = ahv * 0.48;
	p.ahw[2] = ahv * sqrt(1 - 0.36 - 0.2304);
	p.ahv = ahv;
	p.trigger_s = t;
	p.a8 = hav_a8(ahv, t);
	p.points = hav_points(p.a8);
	p.excluded_s = 1.5;
	p.idle_s = 30;
	p.flags_seen = 2;
	p.n_flags = 2;
	p.flag_s[1] = 1.5;
	p.declared_ahv = 5.0;
	p.declared_a8 = hav_a8(5.0, t);
	p.calib_time_s = 1766000000;
	p.calib_deviation_pct = 1.25;
	return p;
}

static hav_records *open_new(const char *name)
{
	hav_records *r = hav_records_open(at(name), HAV_RECORDS_CREATE, err, sizeof err);
	cr_assert_not_null(r, "%s", err);
	return r;
}

static void put_flush(hav_records *r, const hav_records_partial *p, size_t *written)
{
	cr_assert_eq(hav_records_put(r, p), 0);
	cr_assert_eq(hav_records_flush(r, written, err, sizeof err), 0, "%s", err);
}

/* One integer from SQL on the file (another connection, as an auditor's tool would). */
static long long q(const char *name, const char *sql)
{
	sqlite3 *db;
	sqlite3_stmt *st;
	long long v = -1;

	cr_assert_eq(sqlite3_open(at(name), &db), SQLITE_OK);
	cr_assert_eq(sqlite3_prepare_v2(db, sql, -1, &st, NULL), SQLITE_OK, "%s", sqlite3_errmsg(db));
	if (sqlite3_step(st) == SQLITE_ROW)
		v = sqlite3_column_int64(st, 0);
	sqlite3_finalize(st);
	sqlite3_close(db);
	return v;
}

static void sql(const char *name, const char *s)
{
	sqlite3 *db;
	char *e = NULL;

	cr_assert_eq(sqlite3_open(at(name), &db), SQLITE_OK);
	cr_assert_eq(sqlite3_exec(db, s, NULL, NULL, &e), SQLITE_OK, "%s: %s", s, e ? e : "");
	sqlite3_close(db);
}

/* Every row of both tables but the rowid, as text (what two stores must agree on). */
static char *dump(const char *name)
{
	sqlite3 *db;
	sqlite3_stmt *st;
	static const char *const qs[] = {
		"SELECT day, operator_id, device_id, amendment, daemon_id, trigger, quote(ahw_x), "
		"quote(ahw_y), quote(ahw_z), quote(ahv), quote(trigger_s), quote(a8), quote(points), "
		"quote(excluded_s), quote(idle_s), flags_seen, hex(flag_s), quote(declared_ahv), "
		"quote(declared_a8), quote(ratio), calib_time_s, quote(calib_deviation_pct), "
		"quote(seal_seq), hex(seal), hex(sig) FROM device_day ORDER BY day, operator_id, "
		"device_id, amendment",
		"SELECT day, operator_id, amendment, quote(a8), quote(points), status, tools, "
		"quote(seal_seq), hex(seal), hex(sig) FROM operator_day ORDER BY day, operator_id, "
		"amendment"};
	size_t cap = 1 << 16, len = 0;
	char *out = calloc(1, cap);

	cr_assert_eq(sqlite3_open(at(name), &db), SQLITE_OK);
	for (int k = 0; k < 2; k++) {
		cr_assert_eq(sqlite3_prepare_v2(db, qs[k], -1, &st, NULL), SQLITE_OK);
		while (sqlite3_step(st) == SQLITE_ROW)
			for (int i = 0; i < sqlite3_column_count(st); i++) {
				const char *t = (const char *)sqlite3_column_text(st, i);
				len += (size_t)snprintf(out + len, cap - len, "%s|", t ? t : "NULL");
				cr_assert_lt(len, cap);
			}
		sqlite3_finalize(st);
	}
	sqlite3_close(db);
	return out;
}

/* --- schema and migrations --- */

Test(records, migrates_an_empty_file)
{
	int fd = open(at("empty.db"), O_CREAT | O_WRONLY, 0600);
	cr_assert_geq(fd, 0);
	close(fd);
	hav_records *r = hav_records_open(at("empty.db"), 0, err, sizeof err);
	cr_assert_not_null(r, "%s", err);
	cr_assert_eq(hav_records_version(r), HAV_RECORDS_SCHEMA);
	hav_records_close(r);
	cr_assert_eq(q("empty.db", "PRAGMA user_version"), HAV_RECORDS_SCHEMA);
	cr_assert_eq(q("empty.db", "SELECT max(version) FROM schema"), HAV_RECORDS_SCHEMA);
	cr_assert_eq(q("empty.db", "SELECT count(*) FROM schema WHERE migrated LIKE '20__-__-__T%Z'"),
		     HAV_RECORDS_SCHEMA, "one row per migration, 0 -> 1 -> ... ");
	/* opened again: nothing migrated twice */
	r = hav_records_open(at("empty.db"), 0, err, sizeof err);
	cr_assert_not_null(r, "%s", err);
	hav_records_close(r);
	cr_assert_eq(q("empty.db", "SELECT count(*) FROM schema"), HAV_RECORDS_SCHEMA);
}

Test(records, refuses_a_newer_schema_and_other_files)
{
	hav_records *r = open_new("new.db");
	hav_records_close(r);
	sql("new.db", "PRAGMA user_version = 7");
	errno = 0;
	cr_assert_null(hav_records_open(at("new.db"), 0, err, sizeof err));
	cr_assert_eq(errno, EPROTO);
	cr_assert(strstr(err, at("new.db")) && strstr(err, "schema version 7 is newer"), "%s", err);
	cr_assert_null(strchr(err, '\n'));

	sql("other.db", "CREATE TABLE t (x)");
	cr_assert_null(hav_records_open(at("other.db"), 0, err, sizeof err));
	cr_assert_eq(errno, EINVAL);
	cr_assert(strstr(err, "not a havfleet store"), "%s", err);

	FILE *f = fopen(at("junk.db"), "w");
	for (int i = 0; i < 4096; i++)
		fputc("not sqlite "[i % 11], f);
	fclose(f);
	cr_assert_null(hav_records_open(at("junk.db"), 0, err, sizeof err));
	cr_assert_eq(errno, EINVAL);
	cr_assert(strstr(err, at("junk.db")) && strstr(err, "not a havfleet store"), "%s", err);

	cr_assert_null(hav_records_open(at("none.db"), 0, err, sizeof err));
	cr_assert_eq(errno, ENOENT);

	/* a store whose table is a view (here a query that never ends), or that holds a
	 * trigger: refused at open, read only too (an auditor's verify never runs it) */
	r = open_new("view.db");
	hav_records_close(r);
	sql("view.db", "ALTER TABLE operator_day RENAME TO od;"
		       "CREATE VIEW operator_day AS WITH RECURSIVE c(x) AS (SELECT 1 UNION ALL "
		       "SELECT x + 1 FROM c) SELECT * FROM od, c");
	cr_assert_null(hav_records_open(at("view.db"), HAV_RECORDS_READONLY, err, sizeof err));
	cr_assert_eq(errno, EINVAL);
	cr_assert(strstr(err, "not a havfleet store") && strstr(err, "views or triggers"), "%s", err);
	r = open_new("trig.db");
	hav_records_close(r);
	sql("trig.db", "CREATE TRIGGER t AFTER INSERT ON device_day BEGIN DELETE FROM device_day; END");
	cr_assert_null(hav_records_open(at("trig.db"), 0, err, sizeof err));
	cr_assert(strstr(err, "views or triggers"), "%s", err);

	/* the right tables and version, other columns: refused at open (exit 2 in havfleet),
	 * not an SQL error in the middle of a verify, a history or a report */
	sql("cols.db", "CREATE TABLE schema (version, migrated); INSERT INTO schema VALUES (4, 'x');"
	    "CREATE TABLE device_day (x); CREATE TABLE operator_day (y); CREATE TABLE checkpoint "
	    "(z); CREATE TABLE closed_day (w); PRAGMA user_version = 4");
	for (int ro = 0; ro < 2; ro++) {
		errno = 0;
		cr_assert_null(hav_records_open(at("cols.db"), ro ? HAV_RECORDS_READONLY : 0, err,
						sizeof err));
		cr_assert_eq(errno, EINVAL);
		cr_assert(strstr(err, "not a havfleet store (device_day: no such column"), "%s", err);
	}
	r = open_new("cols2.db");
	hav_records_close(r);
	sql("cols2.db", "ALTER TABLE closed_day DROP COLUMN to_day");
	cr_assert_null(hav_records_open(at("cols2.db"), HAV_RECORDS_READONLY, err, sizeof err));
	cr_assert(strstr(err, "(closed_day: no such column: to_day)"), "%s", err);

	/* an empty file read (verify, history, report): not a store that is merely empty; opened
	 * to write it becomes one */
	fclose(fopen(at("zero.db"), "w"));
	errno = 0;
	cr_assert_null(hav_records_open(at("zero.db"), HAV_RECORDS_READONLY, err, sizeof err));
	cr_assert_eq(errno, EINVAL);
	cr_assert(strstr(err, "zero.db: not a havfleet store (an empty file"), "%s", err);
	r = hav_records_open(at("zero.db"), 0, err, sizeof err);
	cr_assert_not_null(r, "%s", err);
	cr_assert_eq(hav_records_was_empty(r), 1, "said: a store truncated is made anew");
	hav_records_close(r);
	r = hav_records_open(at("zero.db"), 0, err, sizeof err);
	cr_assert_not_null(r, "%s", err);
	cr_assert_eq(hav_records_was_empty(r), 0, "a store now");
	hav_records_close(r);
	r = hav_records_open(at("fresh.db"), HAV_RECORDS_CREATE, err, sizeof err);
	cr_assert_not_null(r, "%s", err);
	cr_assert_eq(hav_records_was_empty(r), 0, "a file made is not one found empty");
	hav_records_close(r);
}

Test(records, refuses_links_and_fifos)
{
	hav_records *r = open_new("real.db");
	hav_records_close(r);
	cr_assert_eq(symlink(at("real.db"), at("link.db")), 0);
	cr_assert_null(hav_records_open(at("link.db"), 0, err, sizeof err));
	cr_assert_eq(errno, EINVAL);
	cr_assert(strstr(err, "a symbolic link, not a regular file"), "%s", err);
	cr_assert_eq(mkfifo(at("fifo.db"), 0600), 0);
	cr_assert_null(hav_records_open(at("fifo.db"), HAV_RECORDS_CREATE, err, sizeof err));
	cr_assert(strstr(err, "a FIFO, not a regular file"), "%s", err);
	/* a planted -wal companion */
	cr_assert_eq(mkfifo(at("real.db-wal"), 0600), 0);
	cr_assert_null(hav_records_open(at("real.db"), 0, err, sizeof err));
	cr_assert(strstr(err, "real.db-wal: a FIFO"), "%s", err);
}

/* --- rows --- */

Test(records, state_not_events)
{
	hav_records *r = open_new("s.db");
	hav_records_partial p = part("drill-a", "op-1", "2026-12-17", 4.0, 3600);
	size_t n;

	put_flush(r, &p, &n);
	cr_assert_eq(n, 2); /* the device row and the person's day */
	put_flush(r, &p, &n);
	cr_assert_eq(n, 0, "the same partial again wrote %zu rows", n);
	p.trigger_s = 7200;
	p.a8 = hav_a8(4.0, 7200);
	p.points = hav_points(p.a8);
	put_flush(r, &p, &n);
	cr_assert_eq(n, 2);
	hav_records_close(r);
	cr_assert_eq(q("s.db", "SELECT count(*) FROM device_day"), 1);
	cr_assert_eq(q("s.db", "SELECT count(*) FROM operator_day"), 1);
	cr_assert_eq(q("s.db", "SELECT trigger_s FROM device_day"), 7200);
}

Test(records, a_persons_day_is_eq_3_and_unassigned_is_nobodys)
{
	hav_records *r = open_new("o.db");
	hav_records_partial a = part("drill-a", "op-1", "2026-12-17", 4.0, 7200);
	hav_records_partial b = part("drill-b", "op-1", "2026-12-17", 6.0, 3600);
	hav_records_partial u = part("drill-b", "unassigned", "2026-12-17", 5.0, 600);
	sqlite3 *db;
	sqlite3_stmt *st;

	cr_assert_eq(hav_records_put(r, &a), 0);
	cr_assert_eq(hav_records_put(r, &b), 0);
	cr_assert_eq(hav_records_put(r, &u), 0);
	cr_assert_eq(hav_records_flush(r, NULL, err, sizeof err), 0, "%s", err);
	hav_records_close(r);
	cr_assert_eq(q("o.db", "SELECT count(*) FROM device_day"), 3);
	cr_assert_eq(q("o.db", "SELECT count(*) FROM operator_day"), 1);
	cr_assert_eq(q("o.db", "SELECT count(*) FROM operator_day WHERE operator_id = 'unassigned'"), 0);
	cr_assert_eq(sqlite3_open(at("o.db"), &db), SQLITE_OK);
	cr_assert_eq(sqlite3_prepare_v2(db, "SELECT a8, points, status, tools FROM operator_day",
					-1, &st, NULL), SQLITE_OK);
	cr_assert_eq(sqlite3_step(st), SQLITE_ROW);
	/* 4 m/s^2 for 2 h and 6 m/s^2 for 1 h: A(8) = sqrt(4^2 2/8 + 6^2 1/8) */
	double want = sqrt(16.0 * 2 / 8 + 36.0 / 8);
	cr_assert_float_eq(sqlite3_column_double(st, 0), want, 1e-12 * want);
	cr_assert_float_eq(sqlite3_column_double(st, 1), 100 * want * want / 6.25, 1e-9);
	cr_assert_str_eq((const char *)sqlite3_column_text(st, 2), "above_eav");
	cr_assert_eq(sqlite3_column_int(st, 3), 2);
	sqlite3_finalize(st);
	/* measured over declared: A_i(8) / declared A(8) = 4 / 5 */
	cr_assert_eq(sqlite3_prepare_v2(db, "SELECT ratio, declared_ahv FROM device_day WHERE "
					"device_id = 'drill-a'", -1, &st, NULL), SQLITE_OK);
	cr_assert_eq(sqlite3_step(st), SQLITE_ROW);
	cr_assert_float_eq(sqlite3_column_double(st, 0), 0.8, 1e-12);
	sqlite3_finalize(st);
	sqlite3_close(db);
}

Test(records, refuses_implausible_partials)
{
	hav_records *r = open_new("bad.db");
	hav_records_partial p = part("drill-a", "op-1", "2026-12-17", 4.0, 3600);
	hav_records_partial b = p;

	snprintf(b.operator_id, sizeof b.operator_id, "a b");
	cr_assert_eq(hav_records_put(r, &b), -EINVAL);
	b = p;
	snprintf(b.day, sizeof b.day, "2026-02-30");
	cr_assert_eq(hav_records_put(r, &b), -EINVAL);
	b = p;
	b.a8 = NAN;
	cr_assert_eq(hav_records_put(r, &b), -EINVAL);
	b = p;
	b.n_flags = 17;
	cr_assert_eq(hav_records_put(r, &b), -EINVAL);
	b = p;
	snprintf(b.trigger, sizeof b.trigger, "L\x1b[2J");
	cr_assert_eq(hav_records_put(r, &b), -EINVAL);
	/* figures that do not agree with one another: an A(8) against its a_hv and time (an
	 * audit lowered a sealed day's so), points against the A(8), a_hv against its axes,
	 * and values beyond a sensor's */
	b = p;
	b.a8 = 0.1;
	cr_assert_eq(hav_records_put(r, &b), -EINVAL);
	b = p;
	b.points = hav_points(b.a8) * 2;
	cr_assert_eq(hav_records_put(r, &b), -EINVAL);
	b = p;
	b.ahw[2] *= 0.5;
	cr_assert_eq(hav_records_put(r, &b), -EINVAL);
	b = part("drill-a", "op-1", "2026-12-17", 1e200, 100);
	cr_assert_eq(hav_records_put(r, &b), -EINVAL);
	cr_assert_eq(hav_records_pending(r), 0);
	hav_records_close(r);
}

/* --- sealing, amendments, two stores --- */

static void feed(hav_records *r)
{
	for (int k = 1; k <= 4; k++) {
		hav_records_partial a = part("drill-a", "op-1", "2026-12-17", 4.0, 900.0 * k);
		hav_records_partial b = part("drill-b", "op-2", "2026-12-17", 3.0, 600.0 * k);
		cr_assert_eq(hav_records_put(r, &a), 0);
		cr_assert_eq(hav_records_put(r, &b), 0);
		cr_assert_eq(hav_records_flush(r, NULL, err, sizeof err), 0, "%s", err);
	}
	hav_records_partial c = part("drill-a", "op-1", "2026-12-18", 5.0, 1800);
	hav_records_partial u = part("drill-c", "unassigned", "2026-12-18", 2.0, 60);
	put_flush(r, &c, NULL);
	put_flush(r, &u, NULL);
}

static void keygen(const char *priv, const char *pub)
{
	EVP_PKEY *k = NULL;
	EVP_PKEY_CTX *c = EVP_PKEY_CTX_new_id(EVP_PKEY_ED25519, NULL);
	FILE *f;

	cr_assert(c && EVP_PKEY_keygen_init(c) > 0 && EVP_PKEY_keygen(c, &k) > 0);
	f = fopen(at(priv), "w");
	cr_assert(f && PEM_write_PrivateKey(f, k, NULL, NULL, 0, NULL, NULL));
	fclose(f);
	f = fopen(at(pub), "w");
	cr_assert(f && PEM_write_PUBKEY(f, k));
	fclose(f);
	EVP_PKEY_free(k);
	EVP_PKEY_CTX_free(c);
}

static void verify_good(const char *name, const char *pub, size_t rows)
{
	hav_records *r = hav_records_open(at(name), 0, err, sizeof err);
	hav_records_verdict v;
	cr_assert_not_null(r, "%s", err);
	cr_assert_eq(hav_records_verify(r, pub ? at(pub) : NULL, &v, err, sizeof err), 0,
		     "%s %s", v.bad, err);
	cr_assert_eq(v.rows, rows);
	cr_assert_eq(v.signed_rows, pub ? rows : 0);
	hav_records_close(r);
}

/* verify says 1 and names the record */
static void verify_bad(const char *name, const char *pub, const char *want1, const char *want2)
{
	hav_records *r = hav_records_open(at(name), 0, err, sizeof err);
	hav_records_verdict v;
	cr_assert_not_null(r, "%s", err);
	cr_assert_eq(hav_records_verify(r, pub ? at(pub) : NULL, &v, err, sizeof err), 1,
		     "tampering not detected (%s)", err);
	cr_assert(strstr(v.bad, want1) && strstr(v.bad, want2), "\"%s\" lacks \"%s\", \"%s\"",
		  v.bad, want1, want2);
	cr_assert_null(strchr(v.bad, '\n'));
	hav_records_close(r);
}

static void sealed_store(const char *name, const char *priv)
{
	hav_records *r = open_new(name);
	size_t n;
	feed(r);
	if (priv)
		cr_assert_eq(hav_records_set_key(r, at(priv), err, sizeof err), 0, "%s", err);
	cr_assert_eq(hav_records_seal(r, "2026-12-17", NULL, &n, err, sizeof err), 0, "%s", err);
	cr_assert_eq(n, 4); /* two device rows, two people's days */
	cr_assert_eq(hav_records_seal(r, NULL, "2026-12-19", &n, err, sizeof err), 0, "%s", err);
	cr_assert_eq(n, 3); /* op-1's tool and day, the unassigned tool */
	hav_records_close(r);
}

Test(records, two_stores_fed_alike_are_alike)
{
	sealed_store("one.db", NULL);
	sealed_store("two.db", NULL);
	char *a = dump("one.db"), *b = dump("two.db");
	cr_assert_str_eq(a, b);
	cr_assert(strstr(a, "|7|"), "no seal 7 in %s", a);
	free(a);
	free(b);
	verify_good("one.db", NULL, 7);
}

Test(records, the_seal_is_sha256_of_the_previous_and_the_canonical_row)
{
	uint8_t buf[2048], prev[32] = {0}, h[32];
	unsigned hl;
	sealed_store("c.db", NULL);
	hav_records *r = hav_records_open(at("c.db"), 0, err, sizeof err);
	cr_assert_not_null(r);
	/* seal 1 is the first row of 2026-12-17 in (table, operator, device) order */
	long n = hav_records_canonical(r, "device_day", 1, buf, sizeof buf);
	cr_assert_gt(n, 0);
	/* T, 4-byte big-endian length, "device_day"; I, seal number 1 big-endian; T day ... */
	cr_assert_eq(memcmp(buf, "T\0\0\0\x0a" "device_day" "I\0\0\0\0\0\0\0\x01" "T\0\0\0\x0a"
			    "2026-12-17", 39), 0);
	cr_assert_eq(hav_records_canonical(r, "nope", 1, buf, sizeof buf), -EINVAL);
	cr_assert_eq(hav_records_canonical(r, "device_day", 99, buf, sizeof buf), -ENOENT);
	hav_records_close(r);
	EVP_Digest(prev, 0, h, &hl, EVP_sha256(), NULL);
	EVP_MD_CTX *c = EVP_MD_CTX_new();
	EVP_DigestInit_ex(c, EVP_sha256(), NULL);
	EVP_DigestUpdate(c, prev, 32);
	EVP_DigestUpdate(c, buf, (size_t)n);
	EVP_DigestFinal_ex(c, h, &hl);
	EVP_MD_CTX_free(c);
	char hex[65], query[160];
	for (int i = 0; i < 32; i++)
		snprintf(hex + 2 * i, 3, "%02X", h[i]);
	snprintf(query, sizeof query, "SELECT count(*) FROM device_day WHERE seal_seq = 1 AND "
		 "hex(seal) = '%s'", hex);
	cr_assert_eq(q("c.db", query), 1);
}

Test(records, a_late_partial_is_an_amendment)
{
	sealed_store("l.db", NULL);
	hav_records *r = hav_records_open(at("l.db"), 0, err, sizeof err);
	cr_assert_not_null(r);
	/* the same final partial again (a restarted havfleet): nothing */
	hav_records_partial same = part("drill-a", "op-1", "2026-12-17", 4.0, 3600);
	size_t n;
	put_flush(r, &same, &n);
	cr_assert_eq(n, 0);
	/* more of it, late: an amendment of the tool and of the person's day */
	hav_records_partial late = part("drill-a", "op-1", "2026-12-17", 4.0, 4000);
	put_flush(r, &late, &n);
	cr_assert_eq(n, 2);
	put_flush(r, &late, &n);
	cr_assert_eq(n, 0);
	late = part("drill-a", "op-1", "2026-12-17", 4.0, 4100);
	put_flush(r, &late, &n);
	cr_assert_eq(n, 2, "the unsealed amendment is updated, not amended again");
	hav_records_close(r);
	cr_assert_eq(q("l.db", "SELECT count(*) FROM device_day WHERE device_id = 'drill-a' AND "
		       "day = '2026-12-17'"), 2);
	cr_assert_eq(q("l.db", "SELECT trigger_s FROM device_day WHERE device_id = 'drill-a' AND "
		       "day = '2026-12-17' AND amendment = 0"), 3600);
	cr_assert_eq(q("l.db", "SELECT count(*) FROM operator_day WHERE operator_id = 'op-1' AND "
		       "day = '2026-12-17' AND amendment = 1 AND seal_seq IS NULL"), 1);
	verify_good("l.db", NULL, 7);
	r = hav_records_open(at("l.db"), 0, err, sizeof err);
	cr_assert_eq(hav_records_seal(r, "2026-12-17", NULL, &n, err, sizeof err), 0);
	cr_assert_eq(n, 2);
	hav_records_close(r);
	verify_good("l.db", NULL, 9);
}

Test(records, signed_and_verified_with_the_sites_key)
{
	keygen("site.pem", "site.pub");
	keygen("other.pem", "other.pub");
	sealed_store("k.db", "site.pem");
	verify_good("k.db", "site.pub", 7);
	verify_good("k.db", NULL, 7);
	verify_bad("k.db", "other.pub", "device_day day 2026-12-17 operator op-1 device drill-a "
		   "amendment 0 (seal 1)", "signature is not by the site's key");
	/* a private key where the public one belongs, a link as the key: refused */
	hav_records *r = hav_records_open(at("k.db"), 0, err, sizeof err);
	hav_records_verdict v;
	cr_assert_eq(symlink(at("site.pem"), at("link.pem")), 0);
	cr_assert_eq(hav_records_set_key(r, at("link.pem"), err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "symbolic link"), "%s", err);
	cr_assert_eq(hav_records_set_key(r, at("site.pub"), err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "not a PEM private"), "%s", err);
	cr_assert_eq(hav_records_verify(r, at("nope.pub"), &v, err, sizeof err), -EINVAL);
	hav_records_close(r);
}

Test(records, an_altered_value_is_named)
{
	sealed_store("t1.db", NULL);
	sql("t1.db", "UPDATE device_day SET a8 = a8 * 0.5 WHERE operator_id = 'op-2'");
	verify_bad("t1.db", NULL, "device_day day 2026-12-17 operator op-2 device drill-b "
		   "amendment 0 (seal 2)", "does not match");
}

Test(records, a_value_retyped_is_named)
{
	sealed_store("t2.db", NULL);
	/* the same number written as text: the column's integer affinity stores the integer, so
	 * the encoding (by storage class) is unchanged and this is no false alarm */
	sql("t2.db", "UPDATE operator_day SET tools = '1' WHERE operator_id = 'op-1' AND "
	    "day = '2026-12-18'");
	verify_good("t2.db", NULL, 7); /* integer affinity: the same value, the same encoding */
	sql("t2.db", "UPDATE operator_day SET status = 'below_eav ' WHERE operator_id = 'op-1' AND "
	    "day = '2026-12-18'");
	verify_bad("t2.db", NULL, "operator_day day 2026-12-18 operator op-1 amendment 0 (seal 7)",
		   "does not match");
}

Test(records, a_deleted_row_is_named)
{
	sealed_store("t3.db", NULL);
	sql("t3.db", "DELETE FROM operator_day WHERE seal_seq = 3");
	verify_bad("t3.db", NULL, "(seal 4)", "a sealed record before it is missing");
}

Test(records, reordered_seals_are_named)
{
	sealed_store("t4.db", NULL);
	sql("t4.db", "UPDATE device_day SET seal_seq = -1 WHERE seal_seq = 1;"
	    "UPDATE device_day SET seal_seq = 1 WHERE seal_seq = 2;"
	    "UPDATE device_day SET seal_seq = 2 WHERE seal_seq = -1");
	verify_bad("t4.db", NULL, "operator op-2 device drill-b amendment 0 (seal 1)",
		   "does not match");
	/* rowids swapped: the records keep their seals, nothing is lost or altered */
	sealed_store("t5.db", NULL);
	sql("t5.db", "UPDATE device_day SET id = 1000 WHERE id = 1; UPDATE device_day SET id = 1 "
	    "WHERE id = 2; UPDATE device_day SET id = 2 WHERE id = 1000");
	verify_good("t5.db", NULL, 7);
	/* but contents swapped between two rows are not */
	sql("t5.db", "UPDATE device_day SET operator_id = 'x' WHERE seal_seq = 1;"
	    "UPDATE device_day SET operator_id = 'op-1' WHERE seal_seq = 2;"
	    "UPDATE device_day SET operator_id = 'op-2' WHERE seal_seq = 1");
	verify_bad("t5.db", NULL, "(seal 1)", "does not match");
}

Test(records, a_record_of_another_site_is_named)
{
	keygen("site.pem", "site.pub");
	keygen("other.pem", "other.pub");
	sealed_store("ours.db", "site.pem");
	sealed_store("theirs.db", "other.pem");
	/* their sealed drill-b record in place of ours: the same measurements, so the same seal
	 * (the chain holds), but signed by their key */
	char s[512];
	snprintf(s, sizeof s, "ATTACH '%s' AS o; UPDATE device_day SET (seal, sig) = "
		 "(SELECT seal, sig FROM o.device_day WHERE seal_seq = 2) WHERE seal_seq = 2",
		 at("theirs.db"));
	sql("ours.db", s);
	verify_good("ours.db", NULL, 7);
	verify_bad("ours.db", "site.pub", "operator op-2 device drill-b amendment 0 (seal 2)",
		   "signature is not by the site's key");
	/* the whole of their store under our key: the first record is named */
	verify_bad("theirs.db", "site.pub", "(seal 1)", "signature is not by the site's key");
}

Test(records, edited_bytes_never_crash)
{
	sealed_store("b.db", NULL);
	struct stat st;
	cr_assert_eq(stat(at("b.db"), &st), 0);
	/* every page but the header overwritten in turn: refused or reported, never a crash */
	for (off_t off = 100; off < st.st_size; off += 1024) {
		char cmd[600];
		snprintf(cmd, sizeof cmd, "cp %s %s", at("b.db"), at("x.db"));
		cr_assert_eq(system(cmd), 0);
		int fd = open(at("x.db"), O_WRONLY);
		char junk[64];
		memset(junk, 0x5a, sizeof junk);
		cr_assert_eq(pwrite(fd, junk, sizeof junk, off), (ssize_t)sizeof junk);
		close(fd);
		hav_records *r = hav_records_open(at("x.db"), 0, err, sizeof err);
		if (!r) {
			cr_assert(strstr(err, at("x.db")), "%s", err);
			continue;
		}
		hav_records_verdict v;
		int rc = hav_records_verify(r, NULL, &v, err, sizeof err);
		cr_assert(rc == 0 || rc == 1, "verify %d at offset %lld", rc, (long long)off);
		if (rc == 0)
			cr_assert_eq(v.rows, 7, "offset %lld: %zu rows verified", (long long)off, v.rows);
		hav_records_close(r);
		unlink(at("x.db-wal"));
		unlink(at("x.db-shm"));
	}
}

Test(records, a_full_database_keeps_the_batch)
{
	hav_records *r = open_new("full.db");
	char dev[32];
	int rc = 0;

	cr_assert_gt(hav_records_max_pages(r, 8), 0);
	for (int i = 0; i < 400; i++) {
		snprintf(dev, sizeof dev, "drill-%03d", i);
		hav_records_partial p = part(dev, "op-1", "2026-12-17", 3.0, 100 + i);
		cr_assert_eq(hav_records_put(r, &p), 0);
	}
	rc = hav_records_flush(r, NULL, err, sizeof err);
	cr_assert_eq(rc, -ENOSPC, "%d %s", rc, err);
	cr_assert(strstr(err, "full") && strstr(err, "400 partials kept"), "%s", err);
	cr_assert_eq(hav_records_pending(r), 400);
	cr_assert_eq(q("full.db", "SELECT count(*) FROM device_day"), 0);
	cr_assert_gt(hav_records_max_pages(r, 100000), 8);
	cr_assert_eq(hav_records_flush(r, NULL, err, sizeof err), 0, "%s", err);
	cr_assert_eq(hav_records_pending(r), 0);
	hav_records_close(r);
	cr_assert_eq(q("full.db", "SELECT count(*) FROM device_day"), 400);
	verify_good("full.db", NULL, 0);
}

Test(records, a_long_outage_keeps_the_latest_of_each_key)
{
	hav_records *r = open_new("long.db");
	hav_records_partial p[3] = {part("drill-a", "op-1", "2026-12-17", 3.0, 0),
				    part("drill-b", "op-1", "2026-12-17", 4.0, 0),
				    part("drill-a", "unassigned", "2026-12-17", 2.0, 0)};

	/* far more partials than the buffer holds, none written (an outage): each key's trigger
	 * time grows */
	for (int i = 0; i < 60000; i++) {
		hav_records_partial *x = &p[i % 3];
		x->trigger_s = i + 1;
		x->a8 = hav_a8(x->ahv, x->trigger_s);
		x->points = hav_points(x->a8);
		cr_assert_eq(hav_records_put(r, x), 0, "put %d", i);
	}
	cr_assert_lt(hav_records_pending(r), 50000);
	cr_assert_eq(hav_records_flush(r, NULL, err, sizeof err), 0, "%s", err);
	hav_records_close(r);
	cr_assert_eq(q("long.db", "SELECT count(*) FROM device_day"), 3);
	/* the last state of each: 59998, 59999, 60000 */
	cr_assert_eq(q("long.db", "SELECT sum(trigger_s) FROM device_day"), 59998 + 59999 + 60000);
}

/* --- schemas 1 and 2 migrated, retention --- */

/* Version 1 as it shipped (frozen here: a migration test needs the old file, not today's). */
static const char v1_schema[] =
	"CREATE TABLE schema (version INTEGER NOT NULL, migrated TEXT NOT NULL);"
	"CREATE TABLE device_day (id INTEGER PRIMARY KEY, day TEXT NOT NULL, operator_id TEXT NOT "
	"NULL, device_id TEXT NOT NULL, amendment INTEGER NOT NULL, daemon_id TEXT NOT NULL, "
	"trigger TEXT NOT NULL, ahw_x REAL, ahw_y REAL, ahw_z REAL, ahv REAL, trigger_s REAL, a8 "
	"REAL, points REAL, excluded_s REAL, idle_s REAL, flags_seen INTEGER, flag_s BLOB, "
	"declared_ahv REAL, declared_a8 REAL, ratio REAL, calib_time_s INTEGER, calib_deviation_pct "
	"REAL, seal_seq INTEGER UNIQUE, seal BLOB, sig BLOB, UNIQUE (day, operator_id, device_id, "
	"amendment));"
	"CREATE TABLE operator_day (id INTEGER PRIMARY KEY, day TEXT NOT NULL, operator_id TEXT NOT "
	"NULL, amendment INTEGER NOT NULL, a8 REAL, points REAL, status TEXT NOT NULL, tools "
	"INTEGER NOT NULL, seal_seq INTEGER UNIQUE, seal BLOB, sig BLOB, UNIQUE (day, operator_id, "
	"amendment));"
	"CREATE INDEX device_day_device ON device_day (device_id, day);"
	"INSERT INTO schema VALUES (1, '2026-12-20T10:00:00Z'); PRAGMA user_version = 1;";

/* Version 2 as it shipped: version 1 and the checkpoint of retention. */
static const char v2_schema[] =
	"CREATE TABLE checkpoint (seal_seq INTEGER NOT NULL UNIQUE, seal BLOB NOT NULL, sig BLOB, "
	"export TEXT NOT NULL, made TEXT NOT NULL);"
	"INSERT INTO schema VALUES (2, '2026-12-21T10:00:00Z'); PRAGMA user_version = 2;";

/* The columns a store of version 1 or 2 has (what its rows are copied by). */
#define OLD_DEV "id, day, operator_id, device_id, amendment, daemon_id, trigger, ahw_x, ahw_y, " \
	"ahw_z, ahv, trigger_s, a8, points, excluded_s, idle_s, flags_seen, flag_s, declared_ahv, " \
	"declared_a8, ratio, calib_time_s, calib_deviation_pct, seal_seq, seal, sig"
#define OLD_OP "id, day, operator_id, amendment, a8, points, status, tools, seal_seq, seal, sig"

/* A sealed store as version 1 or 2 left it: a file made by that version's own DDL, holding the
 * rows sealed_store makes, each sealed with encoding 1 (what the code of those versions sealed:
 * this program seals a row of encoding 1 alike, and the Python verifier of docs/records.md
 * checks them on its own), and one live row. */
static void old_store(const char *name, int version)
{
	char tmp[64], s[1024];
	hav_records *r;
	size_t n;

	snprintf(tmp, sizeof tmp, "%s.new", name);
	r = open_new(tmp);
	feed(r);
	hav_records_close(r);
	sql(tmp, "UPDATE device_day SET encoding = 1, tool_model = NULL, sensor_model = NULL, "
	    "sensitivity_x = NULL, sensitivity_y = NULL, sensitivity_z = NULL, mounting = NULL, "
	    "mode_s = NULL");
	r = hav_records_open(at(tmp), 0, err, sizeof err);
	cr_assert_not_null(r, "%s", err);
	cr_assert_eq(hav_records_seal(r, "2026-12-17", NULL, &n, err, sizeof err), 0, "%s", err);
	cr_assert_eq(hav_records_seal(r, NULL, "2026-12-19", &n, err, sizeof err), 0, "%s", err);
	hav_records_partial live = part("drill-d", "op-2", "2026-12-19", 3.0, 600);
	put_flush(r, &live, NULL);
	hav_records_close(r);
	sql(tmp, "UPDATE device_day SET encoding = 1, sensitivity_x = NULL, sensitivity_y = NULL, "
	    "sensitivity_z = NULL WHERE seal_seq IS NULL");
	sql(name, v1_schema);
	if (version >= 2)
		sql(name, v2_schema);
	snprintf(s, sizeof s, "ATTACH '%s' AS t; INSERT INTO device_day (" OLD_DEV ") SELECT "
		 OLD_DEV " FROM t.device_day; INSERT INTO operator_day (" OLD_OP ") SELECT " OLD_OP
		 " FROM t.operator_day", at(tmp));
	sql(name, s);
	cr_assert_eq(q(name, "PRAGMA user_version"), version);
	cr_assert_eq(q(name, "SELECT count(*) FROM device_day WHERE seal_seq IS NOT NULL") +
		     q(name, "SELECT count(*) FROM operator_day WHERE seal_seq IS NOT NULL"), 7);
}

/* docs/records.md's verifier (Python's standard library only) on a file: its one line. */
static const char *doc_verifier(const char *name)
{
	static char line[256];
	char cmd[1024];
	FILE *f;

	snprintf(cmd, sizeof cmd, "sed -n '/^```python$/,/^```$/p' docs/records.md | sed '1d;$d' "
		 ">%s", at("verify-chain.py"));
	cr_assert_eq(system(cmd), 0, "docs/records.md (run from the project root)");
	snprintf(cmd, sizeof cmd, "python3 %s %s 2>&1", at("verify-chain.py"), at(name));
	cr_assert_not_null(f = popen(cmd, "r"));
	if (!fgets(line, sizeof line, f))
		line[0] = 0;
	line[strcspn(line, "\n")] = 0;
	pclose(f);
	return line;
}

/* An old store (old_store) opened to write: migrated to this schema, one row in `schema` per
 * version, every row and the chain as they were, verified here and by docs/records.md. */
static void migrate_keeping(const char *name)
{
	char *before = dump(name), *after;
	hav_records *r;

	cr_assert_str_eq(doc_verifier(name), "7 rows verified");
	r = hav_records_open(at(name), 0, err, sizeof err);
	cr_assert_not_null(r, "%s", err);
	cr_assert_eq(hav_records_version(r), HAV_RECORDS_SCHEMA);
	hav_records_close(r);
	cr_assert_eq(q(name, "SELECT count(*) FROM schema"), HAV_RECORDS_SCHEMA);
	after = dump(name);
	cr_assert_str_eq(before, after, "the migration changed a row");
	free(before);
	free(after);
	verify_good(name, NULL, 7);
	cr_assert_str_eq(doc_verifier(name), "7 rows verified");
}

Test(records, migrates_a_version_1_store_keeping_its_chain)
{
	old_store("v1.db", 1);
	/* a file made by version 1's own DDL, empty */
	sql("v1-fresh.db", v1_schema);
	hav_records *r = hav_records_open(at("v1-fresh.db"), 0, err, sizeof err);
	cr_assert_not_null(r, "%s", err);
	cr_assert_eq(hav_records_version(r), HAV_RECORDS_SCHEMA);
	cr_assert_eq(hav_records_is_copy(r), 0, "opened to write: migrated in the file");
	hav_records_close(r);
	cr_assert_eq(q("v1-fresh.db", "SELECT count(*) FROM schema"), HAV_RECORDS_SCHEMA);
	/* read only (an auditor's verify of an old export): migrated in memory, the file not
	 * changed, its chain verified */
	struct stat st0, st1;
	cr_assert_eq(stat(at("v1.db"), &st0), 0);
	r = hav_records_open(at("v1.db"), HAV_RECORDS_READONLY, err, sizeof err);
	cr_assert_not_null(r, "%s", err);
	cr_assert_eq(hav_records_version(r), HAV_RECORDS_SCHEMA);
	cr_assert_eq(hav_records_is_copy(r), 1, "a snapshot in memory");
	hav_records_verdict v;
	cr_assert_eq(hav_records_verify(r, NULL, &v, err, sizeof err), 0, "%s %s", v.bad, err);
	cr_assert_eq(v.rows, 7u);
	hav_records_close(r);
	cr_assert_eq(stat(at("v1.db"), &st1), 0);
	cr_assert(st0.st_size == st1.st_size && st0.st_mtim.tv_sec == st1.st_mtim.tv_sec &&
		  st0.st_mtim.tv_nsec == st1.st_mtim.tv_nsec, "the file changed");
	cr_assert_eq(q("v1.db", "PRAGMA user_version"), 1, "the file was migrated");
	/* and an old file edited is named as such through the copy */
	old_store("v1t.db", 1);
	sql("v1t.db", "UPDATE device_day SET a8 = a8 * 0.5 WHERE seal_seq = 2");
	r = hav_records_open(at("v1t.db"), HAV_RECORDS_READONLY, err, sizeof err);
	cr_assert_not_null(r, "%s", err);
	cr_assert_eq(hav_records_verify(r, NULL, &v, err, sizeof err), 1, "%s", err);
	cr_assert(strstr(v.bad, "(seal 2)"), "%s", v.bad);
	hav_records_close(r);
	migrate_keeping("v1.db");
	cr_assert_eq(q("v1.db", "SELECT max(version) FROM schema"), HAV_RECORDS_SCHEMA);
	cr_assert_eq(q("v1.db", "SELECT count(*) FROM checkpoint"), 0);
}

static void prune_ok(const char *name, const char *before, const char *export, int64_t first,
		     int64_t last)
{
	hav_records *r = hav_records_open(at(name), 0, err, sizeof err);
	hav_records_pruned p;
	cr_assert_not_null(r, "%s", err);
	/* the tests' signed stores are signed by site.pem: pruning one needs it */
	if (access(at("site.pem"), F_OK) == 0)
		cr_assert_eq(hav_records_set_key(r, at("site.pem"), err, sizeof err), 0, "%s", err);
	cr_assert_eq(hav_records_prune(r, before, at(export), &p, err, sizeof err), 0, "%s", err);
	cr_assert_eq(p.first, first);
	cr_assert_eq(p.last, last);
	cr_assert_eq(p.rows, (size_t)(last - first + 1));
	hav_records_close(r);
}

/* the verdict of a file: its first and last seal, where it starts, its head */
static hav_records_verdict verdict_of(const char *name, const char *pub)
{
	hav_records *r = hav_records_open(at(name), HAV_RECORDS_READONLY, err, sizeof err);
	hav_records_verdict v;
	cr_assert_not_null(r, "%s", err);
	cr_assert_eq(hav_records_verify(r, pub ? at(pub) : NULL, &v, err, sizeof err), 0, "%s %s",
		     v.bad, err);
	hav_records_close(r);
	return v;
}

Test(records, pruning_moves_a_prefix_of_the_chain_and_the_files_link_up)
{
	keygen("site.pem", "site.pub");
	sealed_store("p.db", "site.pem");
	/* a late amendment of 2026-12-17, sealed after 12-18 (seal 8, 9) */
	hav_records *r = hav_records_open(at("p.db"), 0, err, sizeof err);
	hav_records_partial late = part("drill-a", "op-1", "2026-12-17", 4.0, 4000);
	size_t n;
	cr_assert_eq(hav_records_set_key(r, at("site.pem"), err, sizeof err), 0, "%s", err);
	put_flush(r, &late, &n);
	cr_assert_eq(hav_records_seal(r, "2026-12-17", NULL, &n, err, sizeof err), 0, "%s", err);
	cr_assert_eq(n, 2);
	/* nothing before 12-17: no export made */
	hav_records_pruned p;
	/* a signed store without the key: refused, nothing made */
	hav_records *nokey = hav_records_open(at("p.db"), 0, err, sizeof err);
	cr_assert_eq(hav_records_prune(nokey, "2026-12-18", at("nokey.db"), &p, err, sizeof err),
		     -EINVAL);
	cr_assert(strstr(err, "pruning needs the site's signing key"), "%s", err);
	cr_assert_eq(access(at("nokey.db"), F_OK), -1);
	hav_records_close(nokey);
	cr_assert_eq(hav_records_prune(r, "2026-12-17", at("none.db"), &p, err, sizeof err), 0);
	cr_assert_eq(p.rows, 0);
	cr_assert_eq(access(at("none.db"), F_OK), -1);
	hav_records_close(r);
	/* what the export must hold: the store's rows sealed 1..4, as they are */
	char into[400];
	snprintf(into, sizeof into, "VACUUM INTO '%s'", at("first4.db"));
	sql("p.db", into);
	sql("first4.db", "DELETE FROM device_day WHERE seal_seq IS NULL OR seal_seq > 4; "
	    "DELETE FROM operator_day WHERE seal_seq IS NULL OR seal_seq > 4");
	char *first4 = dump("first4.db");

	/* retention before 12-18: seals 1..4 (12-17) go; 12-17's amendment (8, 9) stays */
	prune_ok("p.db", "2026-12-18", "export-1.db", 1, 4);
	cr_assert_eq(q("p.db", "SELECT count(*) FROM device_day WHERE day = '2026-12-17'"), 1);
	cr_assert_eq(q("p.db", "SELECT min(seal_seq) FROM device_day"), 5);
	cr_assert_eq(q("p.db", "SELECT seal_seq FROM checkpoint"), 4);
	cr_assert_eq(q("export-1.db", "SELECT count(*) FROM device_day") +
		     q("export-1.db", "SELECT count(*) FROM operator_day"), 4);
	hav_records_verdict e1 = verdict_of("export-1.db", "site.pub"),
			    m1 = verdict_of("p.db", "site.pub");
	cr_assert_eq(e1.first, 1);
	cr_assert_eq(e1.last, 4);
	cr_assert_eq(m1.first, 5);
	cr_assert_eq(m1.last, 9);
	cr_assert_eq(m1.rows, 5);
	cr_assert_eq(memcmp(e1.head, m1.start, 32), 0, "the export's last seal is the store's start");
	/* the rows moved are the rows that were there, byte for byte */
	char *ex = dump("export-1.db");
	cr_assert_str_eq(ex, first4, "the export is not the store's first four rows");
	free(ex);
	/* an export is never written over */
	r = hav_records_open(at("p.db"), 0, err, sizeof err);
	cr_assert_eq(hav_records_set_key(r, at("site.pem"), err, sizeof err), 0, "%s", err);
	cr_assert_eq(hav_records_prune(r, "2026-12-31", at("export-1.db"), &p, err, sizeof err),
		     -EEXIST);
	cr_assert(strstr(err, "never written over"), "%s", err);
	cr_assert_eq(hav_records_prune(r, "2026-12-31", "file:x.db?mode=rwc", &p, err, sizeof err),
		     -EINVAL, "a URI");
	hav_records_close(r);
	cr_assert_eq(q("p.db", "SELECT count(*) FROM checkpoint"), 1, "a refused prune removed rows");

	/* the rest: the chain starts after seal 9, and sealing goes on from it */
	prune_ok("p.db", "2026-12-31", "export-2.db", 5, 9);
	hav_records_verdict e2 = verdict_of("export-2.db", "site.pub"), m2 = verdict_of("p.db", NULL);
	cr_assert_eq(memcmp(e2.start, e1.head, 32), 0);
	cr_assert_eq(m2.rows, 0);
	cr_assert_eq(memcmp(m2.start, e2.head, 32), 0);
	r = hav_records_open(at("p.db"), 0, err, sizeof err);
	cr_assert_eq(hav_records_set_key(r, at("site.pem"), err, sizeof err), 0, "%s", err);
	hav_records_partial next = part("drill-a", "op-1", "2026-12-31", 4.0, 600);
	put_flush(r, &next, &n);
	cr_assert_eq(hav_records_seal(r, "2026-12-31", NULL, &n, err, sizeof err), 0, "%s", err);
	hav_records_close(r);
	hav_records_verdict m3 = verdict_of("p.db", "site.pub");
	cr_assert_eq(m3.first, 10);
	cr_assert_eq(m3.last, 11);
	free(first4);
}

/* After a prune, the days whose rows it moved are closed: a late partial of one (a host back
 * from a long outage) is refused at the flush, not made a second amendment 0 of a day the export
 * holds with the person's day recomputed from that one tool; a day whose rows did not move (a
 * live one, one of no rows) is taken as ever, whatever --before said. */
Test(records, a_late_partial_of_a_pruned_day_is_refused)
{
	hav_records *r = open_new("lp.db");
	hav_records_partial a = part("drill-a", "op-1", "2026-12-01", 4.0, 3600),
			    b = part("grinder-b", "op-1", "2026-12-01", 5.0, 3600),
			    c = part("drill-a", "op-1", "2026-12-10", 3.0, 1800),
			    d = part("drill-a", "op-2", "2026-12-03", 3.0, 1800);
	size_t n;
	char last[160];
	cr_assert_eq(hav_records_put(r, &a), 0);
	cr_assert_eq(hav_records_put(r, &b), 0);
	put_flush(r, &c, NULL);
	cr_assert_eq(hav_records_seal(r, NULL, "2026-12-20", &n, err, sizeof err), 0, "%s", err);
	put_flush(r, &d, NULL); /* 12-03: live (unsealed), it stays */
	cr_assert_eq(hav_records_closed_refused(r, last, sizeof last), 0);
	cr_assert_str_eq(last, "");
	hav_records_close(r);
	prune_ok("lp.db", "2026-12-05", "lp-export.db", 1, 3);
	cr_assert_eq(q("lp.db", "SELECT count(*) FROM closed_day"), 1);
	cr_assert_eq(q("lp.db", "SELECT count(*) FROM closed_day WHERE seal_seq = 3 AND from_day = "
		       "'2026-12-01' AND to_day = '2026-12-01'"), 1);
	cr_assert_eq(q("lp.db", "SELECT digest FROM checkpoint"), 2);
	cr_assert_eq(q("lp-export.db", "SELECT count(*) FROM checkpoint") +
		     q("lp-export.db", "SELECT count(*) FROM closed_day"), 0,
		     "the export holds the checkpoint its chain started from: none here");
	char *export_before = dump("lp-export.db");

	r = hav_records_open(at("lp.db"), 0, err, sizeof err);
	cr_assert_not_null(r, "%s", err);
	hav_records_partial late = part("drill-a", "op-1", "2026-12-01", 4.1, 3700),
			    gap = part("drill-a", "op-1", "2026-12-04", 2.0, 600),
			    live = part("drill-a", "op-2", "2026-12-03", 3.0, 2400);
	cr_assert_eq(hav_records_put(r, &late), 0, "taken: the closed days are read at the flush");
	cr_assert_eq(hav_records_put(r, &gap), 0);
	cr_assert_eq(hav_records_put(r, &live), 0);
	cr_assert_eq(hav_records_flush(r, &n, err, sizeof err), 0, "%s", err);
	cr_assert_eq(n, 4, "12-04 new (its row, its person's day), 12-03 updated (the same)");
	cr_assert_eq(hav_records_pending(r), 0, "refused partials are dropped, not retried");
	cr_assert_eq(hav_records_closed_refused(r, last, sizeof last), 1);
	cr_assert_str_eq(last, "2026-12-01/op-1/drill-a");
	hav_records_close(r);
	cr_assert_eq(q("lp.db", "SELECT count(*) FROM device_day WHERE day = '2026-12-01'"), 0);
	cr_assert_eq(q("lp.db", "SELECT count(*) FROM operator_day WHERE day = '2026-12-01'"), 0);
	cr_assert_eq(q("lp.db", "SELECT count(*) FROM device_day WHERE day = '2026-12-04'"), 1);
	cr_assert_eq(q("lp.db", "SELECT trigger_s FROM device_day WHERE day = '2026-12-03'"), 2400);
	char *export_after = dump("lp-export.db");
	cr_assert_str_eq(export_before, export_after, "the export changed");
	free(export_before);
	free(export_after);
	verify_good("lp.db", NULL, 2);

	/* a closed day an edit added: the flush obeys the file, verify names the edit */
	sql("lp.db", "INSERT INTO closed_day VALUES (999, '2026-12-07', '2026-12-07')");
	verify_bad("lp.db", NULL, "closed day 2026-12-07..2026-12-07 (seal 999)",
		   "of no checkpoint");
	sql("lp.db", "UPDATE closed_day SET seal_seq = 3, from_day = 'x' WHERE seal_seq = 999");
	verify_bad("lp.db", NULL, "closed day x..2026-12-07 (seal 3)", "not a day");
	sql("lp.db", "UPDATE closed_day SET from_day = '2026-12-06' WHERE from_day = 'x'");
	verify_bad("lp.db", NULL, "checkpoint (seal 3, the chain's start)",
		   "its closed days are not one day each");
	sql("lp.db", "DELETE FROM closed_day WHERE from_day = '2026-12-06'");
	verify_good("lp.db", NULL, 2);
}

/* With the site's key the closed days are signed with their checkpoint: a day added, removed or
 * moved is named by verify --key (it would silence the recording of a day, or reopen one). */
Test(records, the_closed_days_are_signed)
{
	keygen("site.pem", "site.pub");
	sealed_store("cs.db", "site.pem");
	prune_ok("cs.db", "2026-12-18", "cs-export.db", 1, 4);
	verify_good("cs.db", "site.pub", 3);
	cr_assert_eq(q("cs.db", "SELECT count(*) FROM closed_day WHERE from_day = '2026-12-17'"), 1);
	const char *edits[] = {
		"INSERT INTO closed_day VALUES (4, '2026-12-19', '2026-12-19')",
		"DELETE FROM closed_day",
		"UPDATE closed_day SET from_day = '2026-12-16', to_day = '2026-12-16'",
		"UPDATE checkpoint SET digest = 1",
	};
	for (size_t i = 0; i < sizeof edits / sizeof *edits; i++) {
		char copy[64], into[400];
		snprintf(copy, sizeof copy, "cs-%zu.db", i);
		snprintf(into, sizeof into, "VACUUM INTO '%s'", at(copy));
		sql("cs.db", into);
		sql(copy, edits[i]);
		verify_bad(copy, "site.pub", "checkpoint (seal 4, the chain's start)",
			   "its signature is not by the site's key");
	}
	/* the export of a later prune holds that checkpoint and its days: it verifies too */
	prune_ok("cs.db", "2026-12-31", "cs-export-2.db", 5, 7);
	verify_good("cs-export-2.db", "site.pub", 3);
	cr_assert_eq(q("cs-export-2.db", "SELECT count(*) FROM closed_day"), 1);
}

/* A store pruned under schema 3 kept no closed days: its latest checkpoint gets, unsigned, the
 * interval before the earliest day still in the store (every day it moved lies in it). */
Test(records, a_schema_3_checkpoint_gets_its_closed_days)
{
	hav_records *r = open_new("m3.db");
	hav_records_partial a = part("drill-a", "op-1", "2026-12-01", 4.0, 3600),
			    c = part("drill-a", "op-1", "2026-12-10", 3.0, 1800);
	size_t n;
	put_flush(r, &a, NULL);
	put_flush(r, &c, NULL);
	cr_assert_eq(hav_records_seal(r, NULL, "2026-12-20", &n, err, sizeof err), 0, "%s", err);
	hav_records_close(r);
	prune_ok("m3.db", "2026-12-05", "m3-export.db", 1, 2);
	/* what schema 3 left: no closed days, no digest column, version 3 */
	sql("m3.db", "DROP TABLE closed_day; ALTER TABLE checkpoint DROP COLUMN digest; DELETE FROM "
	    "schema WHERE version = 4; PRAGMA user_version = 3");
	r = hav_records_open(at("m3.db"), 0, err, sizeof err);
	cr_assert_not_null(r, "%s", err);
	cr_assert_eq(hav_records_version(r), HAV_RECORDS_SCHEMA);
	hav_records_partial late = part("drill-a", "op-1", "2026-12-01", 4.1, 3700),
			    next = part("drill-a", "op-1", "2026-12-10", 3.0, 2400);
	cr_assert_eq(hav_records_put(r, &late), 0);
	cr_assert_eq(hav_records_put(r, &next), 0);
	cr_assert_eq(hav_records_flush(r, &n, err, sizeof err), 0, "%s", err);
	cr_assert_eq(hav_records_closed_refused(r, NULL, 0), 1);
	cr_assert_eq(n, 2, "12-10, the earliest day still there, is open: an amendment");
	hav_records_close(r);
	cr_assert_eq(q("m3.db", "SELECT count(*) FROM closed_day WHERE seal_seq = 2 AND from_day = "
		       "'1970-01-01' AND to_day = '2026-12-09'"), 1);
	cr_assert_eq(q("m3.db", "SELECT digest FROM checkpoint"), 1);
	verify_good("m3.db", NULL, 2);
}

Test(records, a_forged_checkpoint_is_named)
{
	keygen("site.pem", "site.pub");
	keygen("other.pem", "other.pub");
	sealed_store("c.db", "site.pem");
	prune_ok("c.db", "2026-12-18", "c-export.db", 1, 4);
	/* the attack on a signed store without the key: rows removed from the front and a
	 * checkpoint made of the last removed row's own seal and signature */
	sealed_store("c2.db", "site.pem");
	sql("c2.db", "INSERT INTO checkpoint SELECT seal_seq, seal, sig, 'x', 'y', 1 FROM "
	    "operator_day WHERE seal_seq = 4; DELETE FROM device_day WHERE seal_seq <= 4; "
	    "DELETE FROM operator_day WHERE seal_seq <= 4");
	verify_bad("c2.db", "site.pub", "checkpoint (seal 4", "signature is not by the site's key");
	/* rows pruned from the front of a copy and a checkpoint of the pruner's own making */
	sql("c.db", "UPDATE checkpoint SET seal = zeroblob(32)");
	verify_bad("c.db", "site.pub", "checkpoint (seal 4", "signature is not by the site's key");
	/* without the key: the chain does not follow from it */
	verify_bad("c.db", NULL, "(seal 5)", "does not match");
	/* the checkpoint removed: its closed days belong to none; they too: the chain does not
	 * start at 1 */
	sql("c.db", "DELETE FROM checkpoint");
	verify_bad("c.db", NULL, "closed day 2026-12-17..2026-12-17 (seal 4)", "of no checkpoint");
	sql("c.db", "DELETE FROM closed_day");
	verify_bad("c.db", NULL, "(seal 5)", "a sealed record before it is missing");
}

/* A declared A(8) of 1e-310 (any DDS writer may send one) makes no infinite ratio, and a REAL
 * that is not finite in an edited store is JSON's null, an empty CSV field: JSON has no inf. */
Test(records, no_infinite_number_in_the_history)
{
	hav_records *r = open_new("inf.db");
	hav_records_partial p = part("drill-a", "op-1", "2026-12-17", 4.0, 3600);
	p.declared_a8 = 1e-310;
	put_flush(r, &p, NULL);
	hav_records_close(r);
	cr_assert_eq(q("inf.db", "SELECT ratio IS NULL FROM device_day"), 1);
	sql("inf.db", "UPDATE device_day SET ahv = 9e999, idle_s = -9e999");
	for (int fmt = 0; fmt < 2; fmt++) {
		char *buf = NULL;
		size_t len = 0;
		FILE *f = open_memstream(&buf, &len);
		r = hav_records_open(at("inf.db"), HAV_RECORDS_READONLY, err, sizeof err);
		cr_assert_not_null(r, "%s", err);
		cr_assert_eq(hav_records_history(r, "op-1", NULL, NULL, NULL,
						 fmt ? HAV_RECORDS_CSV : HAV_RECORDS_JSON, f, err,
						 sizeof err), 1);
		hav_records_close(r);
		fclose(f);
		cr_assert_null(strstr(buf, "inf"), "%s", buf);
		if (!fmt) {
			cr_assert(strstr(buf, "\"ahv\":null") && strstr(buf, "\"ratio\":null"), "%s",
				  buf);
			char cmd[4200];
			snprintf(cmd, sizeof cmd, "python3 -c 'import json,sys; json.loads(sys.argv[1])' "
				 "'%s'", buf);
			cr_assert_eq(system(cmd), 0, "not JSON: %s", buf);
		}
		free(buf);
	}
}

Test(records, csv_history_keeps_formulas_text)
{
	sealed_store("f.db", NULL);
	/* what an edited store may hold where ids belong, and a device id that starts with - */
	sql("f.db", "UPDATE device_day SET daemon_id = '=HYPERLINK(\"x\")' WHERE device_id = 'drill-a' "
	    "AND day = '2026-12-17'; UPDATE device_day SET daemon_id = '@SUM(A1)', trigger = "
	    "'+1' WHERE device_id = 'drill-a' AND day = '2026-12-18'; UPDATE device_day SET "
	    "device_id = '-A1', daemon_id = char(9) || 'x' WHERE device_id = 'drill-c'");
	hav_records *r = hav_records_open(at("f.db"), HAV_RECORDS_READONLY, err, sizeof err);
	char *buf = NULL;
	size_t len = 0;
	FILE *f = open_memstream(&buf, &len);
	cr_assert_not_null(r, "%s", err);
	cr_assert_eq(hav_records_history(r, "op-1", NULL, NULL, NULL, HAV_RECORDS_CSV, f, err,
					 sizeof err), 2);
	cr_assert_eq(hav_records_history(r, NULL, "-A1", NULL, NULL, HAV_RECORDS_CSV, f, err,
					 sizeof err), 1);
	fclose(f);
	cr_assert(strstr(buf, ",\"'=HYPERLINK(\"\"x\"\")\",level,"), "%s", buf);
	cr_assert(strstr(buf, ",'@SUM(A1),'+1,"), "%s", buf);
	cr_assert(strstr(buf, "\n2026-12-18,unassigned,'-A1,0,\"'?x\",level,"), "%s", buf);
	/* numbers are numbers: none led by a quote */
	cr_assert_null(strstr(buf, ",'0"), "%s", buf);
	cr_assert_null(strstr(buf, ",'1"), "%s", buf);
	free(buf);
	hav_records_close(r);
}

/* --- schema 3: the tool, the instrument chain, the absorber's modes --- */

/* A partial with every schema-3 field: the tool's and the sensor's models, the sensitivities,
 * the mounting, the time per absorber mode (dsp/partial.h: tracking 90 %, hold the rest and
 * the excluded time). */
static hav_records_partial part3(const char *dev, const char *op, const char *day, double ahv,
				 double t)
{
	hav_records_partial p = part(dev, op, day, ahv, t);
	snprintf(p.tool_model, sizeof p.tool_model, "TE 3000-AVR");
	snprintf(p.sensor_model, sizeof p.sensor_model, "PCB 356A01 (x/y/z)");
	p.sensitivity_mv[0] = 1.02;
	p.sensitivity_mv[1] = 0.98;
	p.sensitivity_mv[2] = NAN;   /* unknown */
	snprintf(p.mounting, sizeof p.mounting, "adaptor");
	p.n_modes = 9;
	p.mode_s[6] = 0.9 * t;
	p.mode_s[7] = t - p.mode_s[6] + p.excluded_s;
	return p;
}

/* 12-17's drill-a (op-1, seal 1) and drill-b (op-2, seal 2) and their days (3, 4), sealed */
static void sealed_store3(const char *name)
{
	hav_records *r = open_new(name);
	hav_records_partial a = part3("drill-a", "op-1", "2026-12-17", 4.0, 3600),
			    b = part3("drill-b", "op-2", "2026-12-17", 3.0, 1800);
	size_t n;
	put_flush(r, &a, NULL);
	put_flush(r, &b, NULL);
	cr_assert_eq(hav_records_seal(r, "2026-12-17", NULL, &n, err, sizeof err), 0, "%s", err);
	cr_assert_eq(n, 4);
	hav_records_close(r);
}

/* history of one person (or device, op NULL) into a string (free it) */
static char *history(const char *name, const char *op, const char *dev, int format)
{
	hav_records *r = hav_records_open(at(name), HAV_RECORDS_READONLY, err, sizeof err);
	char *buf = NULL;
	size_t len = 0;
	FILE *f = open_memstream(&buf, &len);
	cr_assert_not_null(r, "%s", err);
	cr_assert_geq(hav_records_history(r, op, dev, NULL, NULL, format, f, err, sizeof err), 1,
		      "%s", err);
	fclose(f);
	hav_records_close(r);
	return buf;
}

static void same_double(double a, double b, const char *what)
{
	cr_assert(isnan(a) ? isnan(b) : !memcmp(&a, &b, sizeof a), "%s: %.17g, not %.17g", what,
		  b, a);
}

Test(records, migrates_a_version_2_store_and_its_old_rows_are_not_recorded)
{
	old_store("v2.db", 2);
	migrate_keeping("v2.db");
	hav_records *r;
	/* the sealed rows keep encoding 1; the live one is sealed later, with encoding 2 */
	cr_assert_eq(q("v2.db", "SELECT count(*) FROM device_day WHERE encoding = 1 AND seal_seq "
		       "IS NOT NULL"), 4);
	cr_assert_eq(q("v2.db", "SELECT count(*) FROM device_day WHERE encoding = 2 AND seal_seq "
		       "IS NULL"), 1);

	/* read back: the new fields not recorded */
	hav_records_day d;
	r = hav_records_open(at("v2.db"), HAV_RECORDS_READONLY, err, sizeof err);
	cr_assert_eq(hav_records_day_load(r, "op-1", "2026-12-17", &d, err, sizeof err), 1, "%s", err);
	hav_records_close(r);
	cr_assert_eq(d.n_tools, 1);
	const hav_records_partial *p = &d.tools[0].p;
	cr_assert_str_eq(p->tool_model, "");
	cr_assert_str_eq(p->sensor_model, "");
	cr_assert_str_eq(p->mounting, "");
	cr_assert(isnan(p->sensitivity_mv[0]) && isnan(p->sensitivity_mv[1]) &&
		  isnan(p->sensitivity_mv[2]));
	cr_assert_eq(p->n_modes, 0);
	cr_assert_eq(p->n_flags, 2);
	same_double(p->flag_s[1], 1.5, "flag_s[1]");
	same_double(p->a8, hav_a8(4.0, 3600), "a8");
	char *js = history("v2.db", "op-1", NULL, HAV_RECORDS_JSON);
	cr_assert(strstr(js, "\"tool_model\":null,\"sensor_model\":null,\"sensitivity_mv\":"
			 "[null,null,null],\"mounting\":null,\"mode_s\":null}\n"), "%s", js);
	free(js);

	/* a restart's final partial of a sealed day, with none of the new fields: no amendment;
	 * with them, an amendment (of encoding 2) */
	r = hav_records_open(at("v2.db"), 0, err, sizeof err);
	hav_records_partial same = part("drill-a", "op-1", "2026-12-17", 4.0, 3600);
	size_t n;
	for (int i = 0; i < 3; i++)
		same.sensitivity_mv[i] = NAN;
	put_flush(r, &same, &n);
	cr_assert_eq(n, 0);
	hav_records_partial more = part3("drill-a", "op-1", "2026-12-17", 4.0, 3600);
	put_flush(r, &more, &n);
	cr_assert_eq(n, 1, "the tool's row amended, the person's day the same");
	cr_assert_eq(hav_records_seal(r, "2026-12-17", NULL, &n, err, sizeof err), 0, "%s", err);
	cr_assert_eq(n, 1);
	hav_records_partial next = part3("drill-a", "op-1", "2026-12-20", 4.0, 1200);
	put_flush(r, &next, &n);
	cr_assert_eq(hav_records_seal(r, "2026-12-20", NULL, &n, err, sizeof err), 0, "%s", err);
	cr_assert_eq(n, 2);
	hav_records_close(r);
	verify_good("v2.db", NULL, 10);
	cr_assert_str_eq(doc_verifier("v2.db"), "10 rows verified");

	/* an export of a migrated store: rows of both encodings (seals 1..8: 12-17's amendment is
	 * seal 8, of encoding 2), and both files verify and link */
	prune_ok("v2.db", "2026-12-19", "v2-export.db", 1, 8);
	cr_assert_eq(q("v2-export.db", "SELECT count(*) FROM device_day WHERE encoding = 1"), 4);
	cr_assert_eq(q("v2-export.db", "SELECT count(*) FROM device_day WHERE encoding = 2"), 1);
	hav_records_verdict e = verdict_of("v2-export.db", NULL), m = verdict_of("v2.db", NULL);
	cr_assert_eq(e.rows, 8);
	cr_assert_eq(m.first, 9);
	cr_assert_eq(m.last, 10);
	cr_assert_eq(memcmp(e.head, m.start, 32), 0, "the export's last seal is the store's start");
	cr_assert_str_eq(doc_verifier("v2-export.db"), "8 rows verified");
	cr_assert_str_eq(doc_verifier("v2.db"), "2 rows verified (after seal 8)");
}

Test(records, schema_3_fields_round_trip)
{
	hav_records *r = open_new("r3.db");
	hav_records_partial p = part3("drill-a", "op-1", "2026-12-17", 4.0, 3600), c;
	size_t n;

	put_flush(r, &p, &n);
	cr_assert_eq(n, 2);
	put_flush(r, &p, &n);
	cr_assert_eq(n, 0, "the same partial again");
	/* NaN is NULL, as in the other REAL columns; the 9 mode times 72 bytes, as flag_s */
	cr_assert_eq(q("r3.db", "SELECT count(*) FROM device_day WHERE sensitivity_z IS NULL AND "
		       "sensitivity_y = 0.98 AND length(mode_s) = 72 AND typeof(mode_s) = 'blob' "
		       "AND encoding = 2"), 1);
	/* each new field is part of the row: a change of one updates the live row */
	for (int k = 0; k < 7; k++) {
		c = p;
		switch (k) {
		case 0: snprintf(c.tool_model, sizeof c.tool_model, "TE 3000-AVX"); break;
		case 1: c.sensor_model[0] = 0; break;
		case 2: c.sensitivity_mv[0] = 1.0200000000000002; break;
		case 3: c.sensitivity_mv[2] = 1.01; break;
		case 4: snprintf(c.mounting, sizeof c.mounting, "clamp"); break;
		case 5: c.mode_s[6] -= 1; break;
		default: c.n_modes = 8; break;
		}
		put_flush(r, &c, &n);
		cr_assert_eq(n, 1, "change %d: %zu rows written", k, n);
		put_flush(r, &p, &n);
		cr_assert_eq(n, 1, "change %d back", k);
	}
	cr_assert_eq(q("r3.db", "SELECT count(*) FROM device_day"), 1);
	cr_assert_eq(hav_records_seal(r, "2026-12-17", NULL, &n, err, sizeof err), 0, "%s", err);
	/* sealed: a change of a new field is an amendment, the same partial nothing */
	put_flush(r, &p, &n);
	cr_assert_eq(n, 0);
	hav_records_partial late = p;
	snprintf(late.mounting, sizeof late.mounting, "stud");
	put_flush(r, &late, &n);
	cr_assert_eq(n, 1);
	cr_assert_eq(q("r3.db", "SELECT count(*) FROM device_day WHERE amendment = 1 AND "
		       "mounting = 'stud' AND encoding = 2"), 1);
	cr_assert_eq(hav_records_seal(r, "2026-12-17", NULL, &n, err, sizeof err), 0, "%s", err);
	hav_records_close(r);
	verify_good("r3.db", NULL, 3);
	cr_assert_str_eq(doc_verifier("r3.db"), "3 rows verified");

	/* day_load: the latest amendment, every field as put, bit for bit */
	hav_records_day d;
	r = hav_records_open(at("r3.db"), HAV_RECORDS_READONLY, err, sizeof err);
	cr_assert_eq(hav_records_day_load(r, "op-1", "2026-12-17", &d, err, sizeof err), 1, "%s", err);
	hav_records_close(r);
	const hav_records_partial *g = &d.tools[0].p;
	cr_assert_eq(d.tools[0].amendment, 1);
	cr_assert_str_eq(g->tool_model, "TE 3000-AVR");
	cr_assert_str_eq(g->sensor_model, "PCB 356A01 (x/y/z)");
	cr_assert_str_eq(g->mounting, "stud");
	for (int i = 0; i < 3; i++)
		same_double(g->sensitivity_mv[i], p.sensitivity_mv[i], "sensitivity");
	cr_assert_eq(g->n_modes, 9);
	for (unsigned i = 0; i < 9; i++)
		same_double(g->mode_s[i], p.mode_s[i], "mode_s");

	/* history: the new fields after the seal, in the same order in JSON and CSV */
	char want[400], *js = history("r3.db", "op-1", NULL, HAV_RECORDS_JSON);
	snprintf(want, sizeof want, "\"tool_model\":\"TE 3000-AVR\",\"sensor_model\":\"PCB 356A01 "
		 "(x/y/z)\",\"sensitivity_mv\":[1.02,0.97999999999999998,null],\"mounting\":\"stud\","
		 "\"mode_s\":[0,0,0,0,0,0,%.17g,%.17g,0]}\n", p.mode_s[6], p.mode_s[7]);
	cr_assert(strstr(js, want), "%s\nlacks %s", js, want);
	cr_assert(strstr(js, "\"seal\":\""), "%s", js);
	free(js);
	char *csv = history("r3.db", NULL, "drill-a", HAV_RECORDS_CSV);
	static const char header[] = "day,operator_id,device_id,amendment,daemon_id,trigger,ahw_x,"
		"ahw_y,ahw_z,ahv,trigger_s,a8,points,excluded_s,idle_s,flags_seen,flag_s,declared_ahv,"
		"declared_a8,ratio,calib_time_s,calib_deviation_pct,seal_seq,seal,tool_model,"
		"sensor_model,sensitivity_mv,mounting,mode_s\n";
	cr_assert(!strncmp(csv, header, sizeof header - 1), "%s", csv);
	snprintf(want, sizeof want, ",TE 3000-AVR,PCB 356A01 (x/y/z),1.02;0.97999999999999998;,stud,"
		 "0;0;0;0;0;0;%.17g;%.17g;0\n", p.mode_s[6], p.mode_s[7]);
	cr_assert(strstr(csv, want), "%s\nlacks %s", csv, want);
	free(csv);
}

Test(records, the_encoding_2_bytes_are_the_documented_ones)
{
	hav_records *r = open_new("e2.db");
	/* docs/records.md's example */
	hav_records_partial p = part("drill-a", "op-1", "2026-12-17", 4.0, 3600);
	snprintf(p.tool_model, sizeof p.tool_model, "TE 3000-AVR");
	p.sensitivity_mv[0] = 1.02;
	p.sensitivity_mv[1] = 0.98;
	p.sensitivity_mv[2] = 1.01;
	snprintf(p.mounting, sizeof p.mounting, "adaptor");
	p.n_modes = 1;
	p.mode_s[0] = 3;
	static const uint8_t tail[] =
		"I\0\0\0\0\0\0\0\x02" "T\0\0\0\x0bTE 3000-AVR" "N"
		"D\x3f\xf0\x51\xeb\x85\x1e\xb8\x52" "D\x3f\xef\x5c\x28\xf5\xc2\x8f\x5c"
		"D\x3f\xf0\x28\xf5\xc2\x8f\x5c\x29" "T\0\0\0\x07" "adaptor"
		"B\0\0\0\x08\x40\x08\0\0\0\0\0\0";
	uint8_t v1[2048], v2[2048];
	size_t n;
	long l1, l2;

	put_flush(r, &p, NULL);
	cr_assert_eq(hav_records_seal(r, "2026-12-17", NULL, &n, err, sizeof err), 0, "%s", err);
	l2 = hav_records_canonical(r, "device_day", 1, v2, sizeof v2);
	hav_records_close(r);
	cr_assert_gt(l2, (long)sizeof tail);
	cr_assert_eq(memcmp(v2 + l2 - (long)(sizeof tail - 1), tail, sizeof tail - 1), 0,
		     "encoding 2 does not end with the documented bytes");
	/* encoding 1 of the same row is its encoding 2 up to the version */
	sql("e2.db", "UPDATE device_day SET encoding = 1, tool_model = NULL, sensitivity_x = NULL, "
	    "sensitivity_y = NULL, sensitivity_z = NULL, mounting = NULL, mode_s = NULL");
	r = hav_records_open(at("e2.db"), 0, err, sizeof err);
	l1 = hav_records_canonical(r, "device_day", 1, v1, sizeof v1);
	hav_records_close(r);
	cr_assert_eq(l1, l2 - (long)(sizeof tail - 1));
	cr_assert_eq(memcmp(v1, v2, (size_t)l1), 0);
	/* and verify says so: the downgrade broke the seal */
	verify_bad("e2.db", NULL, "(seal 1)", "does not match");
}

Test(records, schema_3_columns_are_sealed)
{
	/* each new column of a sealed row of encoding 2, changed by SQL */
	static const char *const edits[] = {
		"tool_model = 'TE 3000-AVX'", "tool_model = NULL", "sensor_model = 'PCB 356A02'",
		"sensitivity_x = 1.03", "sensitivity_y = NULL", "sensitivity_z = 1.0",
		"mounting = 'magnet'", "mode_s = substr(mode_s, 1, 64)", "mode_s = NULL",
		"encoding = 3"};
	char name[32], s[160];

	for (size_t i = 0; i < sizeof edits / sizeof *edits; i++) {
		snprintf(name, sizeof name, "c%zu.db", i);
		sealed_store3(name);
		verify_good(name, NULL, 4);
		snprintf(s, sizeof s, "UPDATE device_day SET %s WHERE seal_seq = 1", edits[i]);
		sql(name, s);
		verify_bad(name, NULL, "device_day day 2026-12-17 operator op-1 device drill-a "
			   "amendment 0 (seal 1)", i + 1 < sizeof edits / sizeof *edits
			   ? "does not match" : "encoding version is neither 1 nor 2");
		cr_assert(!strncmp(doc_verifier(name), "bad record: device_day day 2026-12-17 "
				   "operator op-1 (seal 1)", 40), "%s: %s", edits[i], doc_verifier(name));
	}
	/* a downgrade to encoding 1, its values left (not covered) or removed (the seal broken) */
	sealed_store3("d1.db");
	sql("d1.db", "UPDATE device_day SET encoding = 1 WHERE seal_seq = 2");
	verify_bad("d1.db", NULL, "operator op-2 device drill-b amendment 0 (seal 2)",
		   "values in columns its encoding 1 does not seal");
	sql("d1.db", "UPDATE device_day SET tool_model = NULL, sensor_model = NULL, sensitivity_x = "
	    "NULL, sensitivity_y = NULL, sensitivity_z = NULL, mounting = NULL, mode_s = NULL "
	    "WHERE seal_seq = 2");
	verify_bad("d1.db", NULL, "(seal 2)", "does not match");
	cr_assert(strstr(doc_verifier("d1.db"), "bad record"), "%s", doc_verifier("d1.db"));
}

Test(records, an_old_rows_new_columns_are_not_its_record)
{
	old_store("o2.db", 2);
	hav_records *r = hav_records_open(at("o2.db"), 0, err, sizeof err);
	cr_assert_not_null(r, "%s", err);
	hav_records_close(r);
	/* a sensor model given to a row sealed before the migration: its seal still holds (it
	 * does not cover the column), so verify names the row for the value itself */
	sql("o2.db", "UPDATE device_day SET sensor_model = 'PCB 356A01' WHERE seal_seq = 1");
	verify_bad("o2.db", NULL, "device_day day 2026-12-17 operator op-1 device drill-a amendment "
		   "0 (seal 1)", "values in columns its encoding 1 does not seal");
	cr_assert(strstr(doc_verifier("o2.db"), "bad record"), "%s", doc_verifier("o2.db"));
	/* and it is not read as the record */
	hav_records_day d;
	r = hav_records_open(at("o2.db"), HAV_RECORDS_READONLY, err, sizeof err);
	cr_assert_eq(hav_records_day_load(r, "op-1", "2026-12-17", &d, err, sizeof err), 1, "%s", err);
	hav_records_close(r);
	cr_assert_str_eq(d.tools[0].p.sensor_model, "");
	char *js = history("o2.db", NULL, "drill-a", HAV_RECORDS_JSON);
	cr_assert_null(strstr(js, "PCB"), "%s", js);
	free(js);
	/* an upgrade of an old row to encoding 2: its seal breaks */
	sql("o2.db", "UPDATE device_day SET sensor_model = NULL, encoding = 2 WHERE seal_seq = 1");
	verify_bad("o2.db", NULL, "(seal 1)", "does not match");
}

/* in as one put, back as the store holds it (the live row of its key) */
static hav_records_partial stored_back(hav_records *r, const hav_records_partial *in)
{
	hav_records_day *d = calloc(1, sizeof *d);
	hav_records_partial out;

	cr_assert_eq(hav_records_put(r, in), 0, "the dose is recorded whatever the chain says");
	cr_assert_eq(hav_records_flush(r, NULL, err, sizeof err), 0, "%s", err);
	cr_assert_eq(hav_records_day_load(r, in->operator_id, in->day, d, err, sizeof err), 1,
		     "%s", err);
	cr_assert_eq(d->n_tools, 1u);
	out = d->tools[0].p;
	free(d);
	return out;
}

/* The schema-3 fields describe the measurement: a hostile or unknown value in one of them is
 * kept as not recorded, and the partial's dose is recorded all the same. */
Test(records, hostile_schema_3_fields_are_kept_as_not_recorded)
{
	hav_records *r = open_new("h3.db");
	hav_records_partial p = part3("drill-a", "op-1", "2026-12-17", 4.0, 3600), b, k;
	static const char *const bad_models[] = {"TE 3000\nAVR", "TE \"3000\"", " TE", "TE ",
						 "=HYPERLINK(1)", "TE;3000", "TE\x1b[2J"};

	k = stored_back(r, &p);
	cr_assert_str_eq(k.tool_model, p.tool_model);
	cr_assert_str_eq(k.sensor_model, p.sensor_model);
	for (size_t i = 0; i < sizeof bad_models / sizeof *bad_models; i++) {
		b = p;
		snprintf(b.tool_model, sizeof b.tool_model, "%s", bad_models[i]);
		k = stored_back(r, &b);
		cr_assert_str_eq(k.tool_model, "", "tool model %zu", i);
		cr_assert_str_eq(k.sensor_model, p.sensor_model, "the other fields kept");
		cr_assert(k.a8 == p.a8, "the dose kept");
		b = p;
		snprintf(b.sensor_model, sizeof b.sensor_model, "%s", bad_models[i]);
		k = stored_back(r, &b);
		cr_assert_str_eq(k.sensor_model, "", "sensor model %zu", i);
		cr_assert_str_eq(k.tool_model, p.tool_model);
	}
	/* too long for the array (no NUL in it): not recorded; the longest that fit, kept */
	b = p;
	memset(b.tool_model, 'A', sizeof b.tool_model);
	cr_assert_str_eq(stored_back(r, &b).tool_model, "");
	b.tool_model[sizeof b.tool_model - 1] = 0;
	cr_assert_eq(strlen(stored_back(r, &b).tool_model), 63u, "63 characters");
	b = p;
	memset(b.sensor_model, 'A', sizeof b.sensor_model);
	cr_assert_str_eq(stored_back(r, &b).sensor_model, "");
	b.sensor_model[sizeof b.sensor_model - 1] = 0;
	cr_assert_eq(strlen(stored_back(r, &b).sensor_model), 31u, "31 characters");
	/* mountings: the five that say how, kept; "unknown" is none, as are names no havd has */
	static const char *const mounts[] = {"adaptor", "clamp", "stud", "adhesive", "magnet"};
	for (size_t i = 0; i < sizeof mounts / sizeof *mounts; i++) {
		b = p;
		snprintf(b.mounting, sizeof b.mounting, "%s", mounts[i]);
		cr_assert_str_eq(stored_back(r, &b).mounting, mounts[i]);
	}
	static const char *const no_mounts[] = {"", "unknown", "bogus", "Stud", "handle"};
	for (size_t i = 0; i < sizeof no_mounts / sizeof *no_mounts; i++) {
		b = p;
		snprintf(b.mounting, sizeof b.mounting, "%s", no_mounts[i]);
		cr_assert_str_eq(stored_back(r, &b).mounting, "", "%s", no_mounts[i]);
	}
	b = p;
	memset(b.mounting, 'a', sizeof b.mounting);
	cr_assert_str_eq(stored_back(r, &b).mounting, "");
	/* sensitivities: 1e-3..1e5 kept; NaN, 0 and anything else unknown */
	static const double good_s[] = {1e-3, 1e5, 10.2};
	static const double bad_s[] = {NAN, 0, -1, 1e9, 9e-4, 1.0000001e5, INFINITY, -INFINITY};
	for (size_t i = 0; i < sizeof good_s / sizeof *good_s; i++) {
		b = p;
		b.sensitivity_mv[i % 3] = good_s[i];
		cr_assert(stored_back(r, &b).sensitivity_mv[i % 3] == good_s[i], "%g", good_s[i]);
	}
	for (size_t i = 0; i < sizeof bad_s / sizeof *bad_s; i++) {
		b = p;
		b.sensitivity_mv[i % 3] = bad_s[i];
		k = stored_back(r, &b);
		cr_assert(isnan(k.sensitivity_mv[i % 3]), "sensitivity %g", bad_s[i]);
		/* the others as they were (the third is unknown in part3) */
		double o = p.sensitivity_mv[(i + 1) % 3], ko = k.sensitivity_mv[(i + 1) % 3];
		cr_assert(ko == o || (isnan(ko) && isnan(o)));
	}
	/* modes: at most 16, finite, >= 0, no more in all than the trigger and excluded time;
	 * else none recorded (not a partial set of them) */
	b = p;
	b.n_modes = 16;
	cr_assert_eq(stored_back(r, &b).n_modes, 16u);
	b.n_modes = 17;
	cr_assert_eq(stored_back(r, &b).n_modes, 0u);
	b = p;
	b.mode_s[0] = 1;  /* 1 s more than trigger_s + excluded_s */
	cr_assert_eq(stored_back(r, &b).n_modes, 0u, "a mode_s sum above the trigger time");
	b = p;
	b.mode_s[7] = 0;
	b.mode_s[0] = p.trigger_s + p.excluded_s - b.mode_s[6];  /* all of it: kept */
	k = stored_back(r, &b);
	cr_assert_eq(k.n_modes, p.n_modes);
	cr_assert(k.mode_s[0] == b.mode_s[0]);
	b = p;
	b.mode_s[1] = -1;
	cr_assert_eq(stored_back(r, &b).n_modes, 0u);
	b = p;
	b.mode_s[0] = NAN;
	cr_assert_eq(stored_back(r, &b).n_modes, 0u);
	b = p;
	memset(b.mode_s, 0, sizeof b.mode_s);  /* all zero: as none (a partial of an older havd) */
	cr_assert_eq(stored_back(r, &b).n_modes, 0u);
	hav_records_close(r);
}

Test(records, csv_history_keeps_the_new_text_fields_text)
{
	sealed_store3("f3.db");
	/* what an edited store may hold where a model and a mounting belong */
	sql("f3.db", "UPDATE device_day SET tool_model = '=HYPERLINK(\"x\")', sensor_model = '-2+3', "
	    "mounting = '@SUM(A1)' WHERE device_id = 'drill-a'");
	char *csv = history("f3.db", "op-1", NULL, HAV_RECORDS_CSV);
	cr_assert(strstr(csv, ",\"'=HYPERLINK(\"\"x\"\")\",'-2+3,1.02;0.97999999999999998;,"
			 "'@SUM(A1),0;"), "%s", csv);
	free(csv);
}

/* A day sealed before schema 3, and the same partial again from a havd of this version after
 * a restart: it brings "none" its own way (mounting "unknown", nine modes all zero, NaN
 * sensitivities, no models). That is the sealed row's content: no late amendment. A partial
 * that does bring a chain is one. */
Test(records, a_new_havds_none_is_no_amendment_of_an_old_sealed_day)
{
	old_store("am.db", 2);
	hav_records *r = hav_records_open(at("am.db"), 0, err, sizeof err);
	cr_assert_not_null(r, "%s", err);
	const long rows = q("am.db", "SELECT count(*) FROM device_day");
	hav_records_partial a = part("drill-a", "op-1", "2026-12-17", 4.0, 3600);
	snprintf(a.mounting, sizeof a.mounting, "unknown");
	a.n_modes = 9;
	memset(a.mode_s, 0, sizeof a.mode_s);
	for (int i = 0; i < 3; i++)
		a.sensitivity_mv[i] = NAN;
	a.tool_model[0] = a.sensor_model[0] = 0;
	put_flush(r, &a, NULL);
	cr_assert_eq(q("am.db", "SELECT count(*) FROM device_day"), rows, "an amendment of nothing");
	snprintf(a.mounting, sizeof a.mounting, "stud");
	put_flush(r, &a, NULL);
	cr_assert_eq(q("am.db", "SELECT count(*) FROM device_day WHERE day = '2026-12-17' AND "
		       "device_id = 'drill-a' AND amendment = 1 AND mounting = 'stud' AND "
		       "encoding = 2"), 1, "a chain it did not have is a late amendment");
	hav_records_close(r);
	verify_good("am.db", NULL, 7);
}

/* A partial is cumulative: one below its row (a lower trigger time, or a lower A(8) for the
 * same time) is dropped and counted, the row kept, live or sealed (an audit: a forged one
 * rewrote a live row in place, and became a sealed day's next amendment); one above is
 * written as ever. */
Test(records, a_partial_below_its_row_is_refused)
{
	hav_records *r = open_new("low.db");
	hav_records_partial p = part("drill-a", "op-1", "2026-12-17", 6.0, 14400);
	hav_records_partial low = part("drill-a", "op-1", "2026-12-17", 6.0, 600);
	hav_records_partial weak = part("drill-a", "op-1", "2026-12-17", 0.1, 14400);
	char last[160];
	size_t n;

	put_flush(r, &p, NULL);
	put_flush(r, &low, &n);
	cr_assert_eq(n, 0, "nothing written");
	put_flush(r, &weak, &n);
	cr_assert_eq(n, 0);
	cr_assert_eq(hav_records_lower_refused(r, last, sizeof last), 2);
	cr_assert_str_eq(last, "2026-12-17/op-1/drill-a");
	cr_assert_eq(q("low.db", "SELECT count(*) FROM device_day WHERE trigger_s = 14400 AND "
		       "ahv = 6"), 1, "the row kept");
	/* sealed: no amendment below it */
	cr_assert_eq(hav_records_seal(r, "2026-12-17", NULL, &n, err, sizeof err), 0, "%s", err);
	put_flush(r, &low, &n);
	cr_assert_eq(n, 0);
	cr_assert_eq(q("low.db", "SELECT count(*) FROM device_day"), 1, "no amendment");
	cr_assert_eq(hav_records_lower_refused(r, NULL, 0), 3);
	/* above it: the next amendment, as ever */
	hav_records_partial more = part("drill-a", "op-1", "2026-12-17", 6.0, 15000);
	put_flush(r, &more, &n);
	cr_assert_eq(q("low.db", "SELECT max(amendment) FROM device_day"), 1);
	hav_records_close(r);
}

/* A person's day written into the file by another hand (no key needed for a live row) is
 * sealed and signed with the rest at the next seal: the chain holds, so verify checks that
 * each person's latest day is its tools' (ISO 5349-1 eq. 3), and names the one that is not
 * (an audit: a report read A(8) 0.50 over tools of 4.24 and 1.06). */
Test(records, a_persons_day_not_made_from_its_tools_fails_verify)
{
	size_t n;

	keygen("site.pem", "site.pub");
	sealed_store("forged.db", "site.pem");
	verify_good("forged.db", "site.pub", 7);
	sql("forged.db", "INSERT INTO operator_day (day, operator_id, amendment, a8, points, "
	    "status, tools) VALUES ('2026-12-17', 'op-1', 1, 0.5, 4, 'below_eav', 1)");
	hav_records *r = hav_records_open(at("forged.db"), 0, err, sizeof err);
	cr_assert_not_null(r, "%s", err);
	cr_assert_eq(hav_records_set_key(r, at("site.pem"), err, sizeof err), 0, "%s", err);
	cr_assert_eq(hav_records_seal(r, NULL, "2026-12-19", &n, err, sizeof err), 0, "%s", err);
	cr_assert_eq(n, 1, "the forged row sealed and signed");
	hav_records_close(r);
	verify_bad("forged.db", "site.pub", "operator_day day 2026-12-17 operator op-1 amendment 1: "
		   "A(8) 0.5", "where its tools' rows give");
	/* and a tool's row added the same way: its person's day is no longer its tools' */
	sealed_store("forged2.db", "site.pem");
	sql("forged2.db", "INSERT INTO device_day (day, operator_id, device_id, amendment, "
	    "daemon_id, trigger, ahw_x, ahw_y, ahw_z, ahv, trigger_s, a8, points, excluded_s, "
	    "idle_s, flags_seen, flag_s, encoding) SELECT day, operator_id, 'drill-q', 0, daemon_id, "
	    "trigger, ahw_x, ahw_y, ahw_z, ahv, trigger_s, a8, points, excluded_s, idle_s, "
	    "flags_seen, flag_s, encoding FROM device_day WHERE device_id = 'drill-a' AND day = "
	    "'2026-12-18'");
	verify_bad("forged2.db", "site.pub", "operator_day day 2026-12-18 operator op-1",
		   ", 2 (ISO 5349-1 eq. 3)");
}

/* A checkpoint written into the file by another hand, with closed days a prune could not have
 * closed: an interval of a version-1 checkpoint beyond the migration to version 4, a day of a
 * version-2 checkpoint after the day it was made. Each silenced the recording of those days
 * (a flush refuses their partials) and verified, even with the key (an audit). */
Test(records, a_forged_closed_day_fails_verify)
{
	keygen("site.pem", "site.pub");
	sealed_store("cp.db", "site.pem");
	prune_ok("cp.db", "2026-12-18", "cp-export.db", 1, 4);
	verdict_of("cp.db", "site.pub");
	char into[400];
	snprintf(into, sizeof into, "VACUUM INTO '%s'", at("cp2.db"));
	sql("cp.db", into);
	sql("cp.db", "INSERT INTO checkpoint VALUES (1, zeroblob(32), NULL, 'x', "
	    "'2026-12-01T00:00:00Z', 1); INSERT INTO closed_day VALUES (1, '1970-01-01', "
	    "'9999-12-31')");
	verify_bad("cp.db", "site.pub", "closed day 1970-01-01..9999-12-31 (seal 1): past ",
		   ", the day after the migration to version 4: only that migration gave a "
		   "checkpoint days");
	sql("cp2.db", "INSERT INTO checkpoint VALUES (2, zeroblob(32), NULL, 'x', "
	    "'2026-12-01T00:00:00Z', 2); INSERT INTO closed_day VALUES (2, '2026-12-25', "
	    "'2026-12-25')");
	verify_bad("cp2.db", "site.pub", "closed day 2026-12-25..2026-12-25 (seal 2): after the day "
		   "its checkpoint was made (2026-12-01)", "a prune closes past days only");
	/* a day closed by an unsigned checkpoint below the start, which anyone can write, does
	 * not excuse a person's day from its tools (a review: the forged day verified) */
	snprintf(into, sizeof into, "VACUUM INTO '%s'", at("cp3.db"));
	sql("cp.db", "DELETE FROM closed_day WHERE seal_seq = 1; DELETE FROM checkpoint WHERE "
	    "seal_seq = 1");
	sql("cp.db", into);
	sql("cp3.db", "INSERT INTO checkpoint VALUES (1, zeroblob(32), NULL, 'x', "
	    "'2026-12-20T00:00:00Z', 2); INSERT INTO closed_day VALUES (1, '2026-12-18', "
	    "'2026-12-18'); INSERT INTO operator_day (day, operator_id, amendment, a8, points, "
	    "status, tools) VALUES ('2026-12-18', 'op-1', 1, 0.5, 4, 'below_eav', 1)");
	hav_records *k = hav_records_open(at("cp3.db"), 0, err, sizeof err);
	size_t sealed;
	cr_assert_not_null(k, "%s", err);
	cr_assert_eq(hav_records_set_key(k, at("site.pem"), err, sizeof err), 0, "%s", err);
	cr_assert_eq(hav_records_seal(k, NULL, "2026-12-19", &sealed, err, sizeof err), 0, "%s",
		     err);
	hav_records_close(k);
	verify_bad("cp3.db", "site.pub", "operator_day day 2026-12-18 operator op-1 amendment 1",
		   "a row not made by the store");
	/* nor does a flush honour such a day: its partials are stored */
	hav_records *r = hav_records_open(at("cp2.db"), 0, err, sizeof err);
	cr_assert_not_null(r, "%s", err);
	hav_records_partial p = part("drill-a", "op-1", "2026-12-25", 4.0, 600);
	size_t n;
	put_flush(r, &p, &n);
	cr_assert_eq(hav_records_closed_refused(r, NULL, 0), 0);
	cr_assert_eq(n, 2, "the tool's row and the person's day");
	hav_records_close(r);
}

/* A person's day whose tools a prune split (amendment 0 of one tool exported, a later
 * amendment of another sealed after a newer day left) is not checked against the rows left:
 * its tools are in the export. verify called such a store "a row not made by the store", and
 * every later prune failed on it (a review). */
Test(records, a_day_split_by_a_prune_verifies_and_retention_goes_on)
{
	hav_records *r = open_new("split.db");
	hav_records_partial a = part("drill-a", "op-1", "2026-10-01", 4.0, 3600);
	hav_records_partial b = part("drill-b", "op-1", "2026-10-01", 3.0, 1800);
	hav_records_partial c = part("drill-a", "op-1", "2026-10-02", 2.0, 600);
	hav_records_partial late = part("drill-a", "op-1", "2026-10-01", 4.0, 4000);
	hav_records_pruned p;
	size_t n;

	put_flush(r, &a, NULL);
	put_flush(r, &b, NULL);
	cr_assert_eq(hav_records_seal(r, "2026-10-01", NULL, &n, err, sizeof err), 0, "%s", err);
	put_flush(r, &c, NULL);
	cr_assert_eq(hav_records_seal(r, "2026-10-02", NULL, &n, err, sizeof err), 0, "%s", err);
	put_flush(r, &late, NULL);
	cr_assert_eq(hav_records_seal(r, "2026-10-01", NULL, &n, err, sizeof err), 0, "%s", err);
	cr_assert_eq(n, 2, "the late tool row and the person's day, sealed after 10-02");
	hav_records_close(r);
	verify_good("split.db", NULL, 7);
	prune_ok("split.db", "2026-10-02", "split-1.db", 1, 3);
	verdict_of("split.db", NULL);
	verdict_of("split-1.db", NULL);
	/* and retention goes on past it */
	r = hav_records_open(at("split.db"), 0, err, sizeof err);
	cr_assert_not_null(r, "%s", err);
	cr_assert_eq(hav_records_prune(r, "2026-10-04", at("split-2.db"), &p, err, sizeof err), 0,
		     "%s", err);
	cr_assert_eq(p.rows, 4);
	hav_records_close(r);
	verdict_of("split-2.db", NULL);
}
