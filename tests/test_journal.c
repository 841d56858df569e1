// SPDX-License-Identifier: MIT
// Tests of the dose journal (restore, torn and corrupt tails, day rollover, CRC, resynchronising
// recovery, implausible records, a full table, failed appends, a state directory that cannot
// be written, non-regular files) and of the tuner state files beside it (round trip, torn,
// corrupt, other version/device/absorber, non-regular files).
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <pthread.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>

#include <criterion/criterion.h>

#include "support/check.h"
#include "support/crc32ref.h"
#include "support/diskstall.h"
#include "support/rmtree.h"
#include "crc32.h"
#include "journal.h"
#include "tunerstate.h"
#include "tuner.h"
#include "twin.h"

#define REC_SIZE sizeof(hav_journal_rec)

static char dir[64];
static int32_t today; /* the journal forgets the doses of days before yesterday */

static void setup(void)
{
	snprintf(dir, sizeof dir, "/tmp/havjournal.XXXXXX");
	cr_assert(mkdtemp(dir));
	today = hav_journal_day((int64_t)time(NULL), 0);
}

static void teardown(void)
{
	hav_test_rmtree(dir);
}

static hav_exposure_state state_of(double v)
{
	hav_exposure_state s;
	memset(&s, 0, sizeof s);
	for (int i = 0; i < 3; i++)
		s.sum_sq[i] = v * (i + 1);
	s.n_included = (uint64_t)(v * 1000);
	return s;
}

static off_t journal_size(void)
{
	char p[128];
	struct stat st;
	snprintf(p, sizeof p, "%s/dose.journal", dir);
	return stat(p, &st) == 0 ? st.st_size : -1;
}

TestSuite(journal, .init = setup, .fini = teardown);


Test(journal, crc32_check_value)
{
	cr_assert_eq(hav_crc32("123456789", 9), 0xcbf43926u);
	cr_assert_eq(hav_crc32("", 0), 0u);
}

/* the bitwise definition against the library's, on every length and alignment up to a few
 * table steps and on a record-sized and a large buffer */
Test(journal, crc32_matches_the_bitwise_definition)
{
	enum { N = 1 << 20 };
	unsigned char *b = malloc(N);
	cr_assert_not_null(b);
	uint64_t x = 0x9e3779b97f4a7c15u;
	for (size_t i = 0; i < N; i++) {
		x ^= x << 13;
		x ^= x >> 7;
		x ^= x << 17;
		b[i] = (unsigned char)x;
	}
	for (size_t off = 0; off < 8; off++)
		for (size_t n = 0; n <= 80; n++)
			cr_assert_eq(hav_crc32(b + off, n), hav_test_crc32_ref(b + off, n),
				     "off %zu n %zu", off, n);
	cr_assert_eq(hav_crc32(b, 4096), hav_test_crc32_ref(b, 4096));
	cr_assert_eq(hav_crc32(b, N), hav_test_crc32_ref(b, N));
	free(b);
}

Test(journal, restore_after_reopen_latest_wins)
{
	char err[256];
	hav_exposure_state s = state_of(1.0), got;
	hav_journal *j = hav_journal_open(dir, err, sizeof err);

	cr_assert(j, "%s", err);
	cr_assert_eq(hav_journal_lookup(j, "a", today, &got), -ENOENT);
	cr_assert_eq(hav_journal_put(j, "a", today, &s, 0.0), 0);
	cr_assert_eq(hav_journal_flush(j), 0);
	s = state_of(2.0);
	hav_journal_put(j, "a", today, &s, 0.0);
	s = state_of(5.0);
	hav_journal_put(j, "b", today, &s, 0.0);
	cr_assert_eq(hav_journal_flush(j), 0);
	/* no close: a kill -9 after the flush */
	hav_journal *k = hav_journal_open(dir, err, sizeof err);
	cr_assert(k, "%s", err);
	cr_assert_eq(hav_journal_dropped_bytes(k), 0u);
	cr_assert_eq(hav_journal_lookup(k, "a", today, &got), 0);
	HAV_CHECK_DELTA(got.sum_sq[1], 4.0, 0);
	cr_assert_eq(hav_journal_lookup(k, "b", today, &got), 0);
	cr_assert_eq(got.n_included, 5000u);
	cr_assert_eq(hav_journal_lookup(k, "a", today - 1, &got), -ENOENT, "another day");
	hav_journal_close(k);
	hav_journal_close(j);
}

Test(journal, torn_tail_is_dropped_with_the_previous_record_kept)
{
	char err[256], p[128];
	hav_exposure_state s = state_of(1.0), got;
	hav_journal *j = hav_journal_open(dir, err, sizeof err);
	off_t full;

	hav_journal_put(j, "a", today, &s, 0.0);
	hav_journal_flush(j);
	s = state_of(3.0);
	hav_journal_put(j, "a", today, &s, 0.0);
	hav_journal_flush(j);
	hav_journal_close(j);
	full = journal_size();
	snprintf(p, sizeof p, "%s/dose.journal", dir);
	/* two records; append a half record as a torn write would */
	int fd = open(p, O_WRONLY | O_APPEND);
	char half[50];
	memset(half, 0x48, sizeof half);
	cr_assert_eq(write(fd, half, sizeof half), (ssize_t)sizeof half);
	close(fd);
	j = hav_journal_open(dir, err, sizeof err);
	cr_assert(j);
	cr_assert_eq(hav_journal_dropped_bytes(j), 50u);
	cr_assert_eq(hav_journal_lookup(j, "a", today, &got), 0);
	HAV_CHECK_DELTA(got.sum_sq[0], 3.0, 0);
	hav_journal_close(j);
	cr_assert_eq(journal_size(), full / 2, "compacted to one record, the tail gone");
}

Test(journal, corrupt_record_is_never_trusted)
{
	char err[256], p[128];
	hav_exposure_state s = state_of(1.0), got;
	hav_journal *j = hav_journal_open(dir, err, sizeof err);
	off_t one;

	hav_journal_put(j, "a", today, &s, 0.0);
	hav_journal_close(j);
	one = journal_size();
	j = hav_journal_open(dir, err, sizeof err);
	s = state_of(9.0);
	hav_journal_put(j, "a", today, &s, 0.0);
	hav_journal_flush(j); /* second record appended */
	cr_assert_eq(journal_size(), 2 * one);
	snprintf(p, sizeof p, "%s/dose.journal", dir);
	int fd = open(p, O_WRONLY);
	char x = 0x5a;
	cr_assert_eq(pwrite(fd, &x, 1, one + 100), 1);
	close(fd);
	hav_journal *k = hav_journal_open(dir, err, sizeof err);
	cr_assert_eq(hav_journal_dropped_bytes(k), (uint64_t)one);
	cr_assert_eq(hav_journal_lookup(k, "a", today, &got), 0);
	HAV_CHECK_DELTA(got.sum_sq[0], 1.0, 0, "the corrupt newer record was dropped");
	hav_journal_close(k);
	hav_journal_close(j);
}

Test(journal, day_of_rollover)
{
	/* 2026-03-10 12:00 UTC; in UTC a rollover at 13:00 puts it on the previous day */
	setenv("TZ", "UTC", 1);
	cr_assert_eq(hav_journal_day(1773144000, 0), 20260310);
	cr_assert_eq(hav_journal_day(1773144000, 13 * 60), 20260309);
	cr_assert_eq(hav_journal_day(1773144000 - 12 * 3600, 0), 20260310, "midnight is today");
	cr_assert_eq(hav_journal_day(1773144000 - 12 * 3600 - 1, 0), 20260309);
}

Test(journal, bad_arguments)
{
	char err[256];
	hav_exposure_state s = state_of(1.0);
	hav_journal *j = hav_journal_open(dir, err, sizeof err);
	char longid[100];

	memset(longid, 'a', sizeof longid - 1);
	longid[sizeof longid - 1] = 0;
	cr_assert_eq(hav_journal_put(j, "", 1, &s, 0.0), -EINVAL);
	cr_assert_eq(hav_journal_put(j, longid, 1, &s, 0.0), -EINVAL);
	cr_assert_eq(hav_journal_put(j, "a", 1, NULL, 0.0), -EINVAL);
	cr_assert_eq(hav_journal_lookup(NULL, "a", 1, &s), -EINVAL);
	cr_assert_eq(hav_journal_flush(NULL), -EINVAL);
	cr_assert_eq(hav_journal_put(j, "a\nb", 1, &s, 0.0), -EINVAL, "not a device id");
	cr_assert_eq(hav_journal_restore(j, "a", 1, 0.0, &s, NULL, 0), -EINVAL);
	cr_assert_eq(hav_journal_restore(j, "a", 1, NAN, &s, NULL, 0), -EINVAL);
	cr_assert_null(hav_journal_open(NULL, err, sizeof err));
	cr_assert_null(hav_journal_recover_buf(NULL, 5, 0, NULL));
	cr_assert_null(hav_journal_recover_file(NULL, 0, NULL, err, sizeof err));
	cr_assert_eq(hav_journal_implausible(NULL, 0, err, sizeof err), -EINVAL);
	cr_assert_eq(hav_journal_scan_line(NULL, "x", err, sizeof err), 0);
	cr_assert_eq(hav_journal_scan_line(NULL, "x", NULL, 0), -EINVAL);
	hav_journal_health h;
	hav_journal_health_get(NULL, &h);
	cr_assert_eq(h.alerts, 0u);
	hav_journal_health_get(j, NULL);
	cr_assert_eq(hav_journal_close(NULL), 0);
	hav_journal_close(j);
}

/* ---- tuner state files ----------------------------------------------------------------- */

static hav_tuner *make_tuner(double stiffness)
{
	hav_twin_params tp;
	hav_tuner_params p;
	hav_twin_params_default(&tp, 10000.0);
	tp.plant.stiffness = stiffness;
	hav_tuner_params_default(&p, &tp.plant, &tp.actuator);
	hav_tuner *t = hav_tuner_create(&p);
	cr_assert(t);
	return t;
}

static void tstate_file(const char *dev, char *path, size_t n)
{
	cr_assert_eq(hav_tstate_path(dir, dev, path, n), 0);
}

static long file_size(const char *path)
{
	struct stat st;
	return stat(path, &st) == 0 ? (long)st.st_size : -1;
}

static void patch(const char *path, long off, const void *b, size_t n)
{
	int fd = open(path, O_WRONLY);
	cr_assert(fd >= 0);
	cr_assert_eq(pwrite(fd, b, n, off), (ssize_t)n);
	close(fd);
}

static size_t slurp(const char *path, unsigned char *b, size_t cap)
{
	int fd = open(path, O_RDONLY);
	cr_assert(fd >= 0);
	ssize_t n = read(fd, b, cap);
	close(fd);
	cr_assert(n >= 0);
	return (size_t)n;
}

static void put32(unsigned char *b, uint32_t v)
{
	for (int i = 0; i < 4; i++)
		b[i] = (unsigned char)(v >> (8 * i));
}

Test(journal, tuner_state_round_trip_atomic)
{
	unsigned char blob[HAV_TUNER_STATE_SIZE], got[HAV_TSTATE_MAX_BLOB];
	char err[512], path[256], tmp[300];
	size_t len = 0;
	hav_tuner *t = make_tuner(210e3);

	cr_assert_eq(hav_tstate_read(dir, "dev-1", got, sizeof got, &len, err, sizeof err), -ENOENT);
	cr_assert_eq(hav_tuner_state_save(t, blob, sizeof blob), (int)HAV_TUNER_STATE_SIZE);
	cr_assert_eq(hav_tstate_write(dir, "dev-1", blob, sizeof blob, err, sizeof err), 0, "%s", err);
	tstate_file("dev-1", path, sizeof path);
	cr_assert_eq(file_size(path), (long)(HAV_TSTATE_HEADER + HAV_TUNER_STATE_SIZE + 4));
	snprintf(tmp, sizeof tmp, "%s/.tuner-dev-1.state.tmp", dir);
	cr_assert_eq(file_size(tmp), -1, "no temporary file is left behind");
	cr_assert_eq(hav_tstate_read(dir, "dev-1", got, sizeof got, &len, err, sizeof err), 0, "%s",
		     err);
	cr_assert_eq(len, HAV_TUNER_STATE_SIZE);
	cr_assert_eq(memcmp(got, blob, len), 0);
	cr_assert_eq(hav_tuner_state_load(t, got, len), 0);
	/* a second write replaces the file whole */
	blob[100] ^= 1;
	cr_assert_eq(hav_tstate_write(dir, "dev-1", blob, 100, err, sizeof err), 0);
	cr_assert_eq(hav_tstate_read(dir, "dev-1", got, sizeof got, &len, err, sizeof err), 0);
	cr_assert_eq(len, 100u);
	hav_tuner_destroy(t);
}

Test(journal, tuner_state_torn_corrupt_foreign_are_refused)
{
	unsigned char blob[HAV_TUNER_STATE_SIZE], got[HAV_TSTATE_MAX_BLOB], raw[1024];
	char err[512], path[256], other[256];
	size_t len = 0;
	hav_tuner *t = make_tuner(210e3);

	hav_tuner_state_save(t, blob, sizeof blob);
	tstate_file("dev-1", path, sizeof path);
	/* torn: every truncation of the file is refused */
	for (long cut = 0; cut < (long)(HAV_TSTATE_HEADER + HAV_TUNER_STATE_SIZE + 4); cut += 37) {
		cr_assert_eq(hav_tstate_write(dir, "dev-1", blob, sizeof blob, err, sizeof err), 0);
		cr_assert_eq(truncate(path, cut), 0);
		cr_assert_eq(hav_tstate_read(dir, "dev-1", got, sizeof got, &len, err, sizeof err),
			     -EINVAL, "cut at %ld", cut);
		cr_assert(strstr(err, "torn"), "cut at %ld: %s", cut, err);
	}
	/* a flipped bit anywhere past the magic and version: CRC (or length) mismatch */
	for (long off = 12; off < (long)(HAV_TSTATE_HEADER + HAV_TUNER_STATE_SIZE + 4); off += 29) {
		cr_assert_eq(hav_tstate_write(dir, "dev-1", blob, sizeof blob, err, sizeof err), 0);
		size_t n = slurp(path, raw, sizeof raw);
		raw[off] ^= 0x10;
		patch(path, 0, raw, n);
		int rc = hav_tstate_read(dir, "dev-1", got, sizeof got, &len, err, sizeof err);
		cr_assert(rc == -EINVAL && (strstr(err, "CRC") || strstr(err, "torn") ||
					    strstr(err, "belongs")), "flip at %ld: %d %s", off, rc, err);
	}
	/* bad magic */
	cr_assert_eq(hav_tstate_write(dir, "dev-1", blob, sizeof blob, err, sizeof err), 0);
	patch(path, 0, "XXXX", 4);
	cr_assert_eq(hav_tstate_read(dir, "dev-1", got, sizeof got, &len, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "magic"), "%s", err);
	/* another file version, even with a valid CRC */
	cr_assert_eq(hav_tstate_write(dir, "dev-1", blob, sizeof blob, err, sizeof err), 0);
	size_t n = slurp(path, raw, sizeof raw);
	put32(raw + 8, HAV_TSTATE_VERSION + 1);
	put32(raw + n - 4, hav_crc32(raw, n - 4));
	patch(path, 0, raw, n);
	cr_assert_eq(hav_tstate_read(dir, "dev-1", got, sizeof got, &len, err, sizeof err),
		     -EPROTONOSUPPORT);
	cr_assert(strstr(err, "version 2"), "%s", err);
	/* another device's file under this device's name */
	cr_assert_eq(hav_tstate_write(dir, "dev-2", blob, sizeof blob, err, sizeof err), 0);
	tstate_file("dev-2", other, sizeof other);
	cr_assert_eq(rename(other, path), 0);
	cr_assert_eq(hav_tstate_read(dir, "dev-1", got, sizeof got, &len, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "belongs to device \"dev-2\""), "%s", err);
	/* a foreign id that is not one is not shown: a newline in it would forge a log line
	 * (found by tests/fuzz/fuzz_tunerstate) */
	cr_assert_eq(hav_tstate_write(dir, "dev-1", blob, sizeof blob, err, sizeof err), 0);
	n = slurp(path, raw, sizeof raw);
	memcpy(raw + 16, "dev\nhavd: forged\r", 18);
	put32(raw + n - 4, hav_crc32(raw, n - 4));
	patch(path, 0, raw, n);
	cr_assert_eq(hav_tstate_read(dir, "dev-1", got, sizeof got, &len, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "belongs to device \"(not a valid id)\""), "%s", err);
	cr_assert(!strchr(err, '\n') && !strchr(err, '\r'), "%s", err);
	/* no room */
	cr_assert_eq(hav_tstate_write(dir, "dev-1", blob, sizeof blob, err, sizeof err), 0);
	cr_assert_eq(hav_tstate_read(dir, "dev-1", got, 16, &len, err, sizeof err), -EFBIG);
	hav_tuner_destroy(t);
}

Test(journal, tuner_blob_other_version_or_absorber_is_ignored)
{
	unsigned char blob[HAV_TUNER_STATE_SIZE], got[HAV_TSTATE_MAX_BLOB];
	char err[512];
	size_t len = 0;
	hav_tuner *t = make_tuner(210e3), *other = make_tuner(300e3);

	/* the file is intact, the blob inside is of another tuner version (its CRC made right) */
	hav_tuner_state_save(t, blob, sizeof blob);
	put32(blob + 8, HAV_TUNER_STATE_VERSION + 1);
	put32(blob + HAV_TUNER_STATE_SIZE - 4, hav_crc32(blob, HAV_TUNER_STATE_SIZE - 4));
	cr_assert_eq(hav_tstate_write(dir, "dev-1", blob, sizeof blob, err, sizeof err), 0);
	cr_assert_eq(hav_tstate_read(dir, "dev-1", got, sizeof got, &len, err, sizeof err), 0);
	cr_assert_eq(hav_tuner_state_load(t, got, len), -EPROTONOSUPPORT);
	/* made for another nominal absorber */
	hav_tuner_state_save(other, blob, sizeof blob);
	cr_assert_eq(hav_tstate_write(dir, "dev-1", blob, sizeof blob, err, sizeof err), 0);
	cr_assert_eq(hav_tstate_read(dir, "dev-1", got, sizeof got, &len, err, sizeof err), 0);
	cr_assert_eq(hav_tuner_state_load(t, got, len), -ESTALE);
	/* a blob of the wrong length is never handed to the tuner as valid */
	cr_assert_eq(hav_tstate_write(dir, "dev-1", blob, 100, err, sizeof err), 0);
	cr_assert_eq(hav_tstate_read(dir, "dev-1", got, sizeof got, &len, err, sizeof err), 0);
	cr_assert_eq(hav_tuner_state_load(t, got, len), -EINVAL);
	hav_tuner_destroy(t);
	hav_tuner_destroy(other);
}

Test(journal, tuner_state_bad_arguments)
{
	unsigned char blob[8] = {1}, got[64];
	char err[256], path[64];
	size_t len;

	cr_assert_eq(hav_tstate_write(NULL, "d", blob, 8, err, sizeof err), -EINVAL);
	cr_assert_eq(hav_tstate_write(dir, "a/b", blob, 8, err, sizeof err), -EINVAL);
	cr_assert_eq(hav_tstate_write(dir, "", blob, 8, err, sizeof err), -EINVAL);
	cr_assert_eq(hav_tstate_write(dir, "d", NULL, 8, err, sizeof err), -EINVAL);
	cr_assert_eq(hav_tstate_write(dir, "d", blob, 0, err, sizeof err), -EINVAL);
	cr_assert_eq(hav_tstate_write(dir, "d", blob, HAV_TSTATE_MAX_BLOB + 1, NULL, 0), -EINVAL);
	cr_assert_eq(hav_tstate_write("/nonexistent/dir", "d", blob, 8, err, sizeof err), -ENOENT);
	cr_assert(strstr(err, "/nonexistent/dir/.tuner-d.state.tmp"), "%s", err);
	cr_assert_eq(hav_tstate_read(dir, "d", NULL, 8, &len, err, sizeof err), -EINVAL);
	cr_assert_eq(hav_tstate_read(dir, "d", got, sizeof got, NULL, err, sizeof err), -EINVAL);
	cr_assert_eq(hav_tstate_read(dir, "..", got, sizeof got, &len, NULL, 0), -ENOENT);
	cr_assert_eq(hav_tstate_path(dir, "d", path, 8), -ENAMETOOLONG);
	cr_assert_eq(hav_tstate_path(dir, "d", NULL, 8), -EINVAL);
}

/* ---- #12: resynchronising recovery, plausibility, table, failed appends, degraded dir,
 * non-regular files ------------------------------------------------------------------------ */

static hav_journal_rec rec_of(const char *id, int32_t day, const hav_exposure_state *st,
			      uint64_t seq)
{
	hav_journal_rec r;

	memset(&r, 0, sizeof r);
	r.magic = HAV_JOURNAL_MAGIC;
	r.version = HAV_JOURNAL_VERSION;
	r.seq = seq;
	r.wall_s = (int64_t)time(NULL);
	r.day = day;
	r.state_size = sizeof r.st;
	snprintf(r.device_id, sizeof r.device_id, "%s", id);
	r.st = *st;
	r.crc = hav_crc32(&r, offsetof(hav_journal_rec, crc));
	return r;
}

static void write_file(const char *name, const void *p, size_t n)
{
	char path[128];
	int fd;

	snprintf(path, sizeof path, "%s/%s", dir, name);
	fd = open(path, O_WRONLY | O_CREAT | O_TRUNC, 0640);
	cr_assert_geq(fd, 0);
	cr_assert_eq(write(fd, p, n), (ssize_t)n);
	close(fd);
}

/* 320 records of 13 devices, round robin; device k's last record has n_included 1000 * (k+1) */
#define RS_RECS 320
#define RS_DEVS 13
static hav_journal_rec rs[RS_RECS];

static void resync_journal(void)
{
	for (int i = 0; i < RS_RECS; i++) {
		int k = i % RS_DEVS, last = i + RS_DEVS >= RS_RECS;
		char id[16];
		hav_exposure_state s = state_of(last ? (double)(k + 1) : 0.5);
		snprintf(id, sizeof id, "dev-%d", k);
		rs[i] = rec_of(id, today, &s, (uint64_t)i + 1);
	}
}

static void expect_all_devices(hav_journal *j)
{
	hav_exposure_state got;

	for (int k = 0; k < RS_DEVS; k++) {
		char id[16];
		snprintf(id, sizeof id, "dev-%d", k);
		cr_assert_eq(hav_journal_lookup(j, id, today, &got), 0, "%s lost", id);
		cr_expect_eq(got.n_included, 1000u * (uint64_t)(k + 1), "%s: not its latest", id);
	}
}

Test(journal, one_flipped_byte_costs_one_record_not_the_file)
{
	char err[600], path[128];
	hav_journal_scan sc;
	struct stat st;

	resync_journal();
	((unsigned char *)&rs[0])[40] ^= 0x20; /* in the first record's device id */
	write_file("dose.journal", rs, sizeof rs);
	hav_journal *j = hav_journal_open(dir, err, sizeof err);
	cr_assert(j, "%s", err);
	hav_journal_scan_get(j, &sc);
	cr_expect_eq(sc.records, RS_RECS - 1u);
	cr_expect_eq(sc.regions, 1u);
	cr_expect_eq(sc.damaged_bytes, (uint64_t)REC_SIZE);
	cr_expect_eq(sc.region_off[0], 0u);
	cr_expect_eq(sc.devices, (size_t)RS_DEVS);
	expect_all_devices(j);
	hav_journal_health h;
	hav_journal_health_get(j, &h);
	cr_expect(h.alerts & HAV_JOURNAL_ALERT_DAMAGED, "damage is raised for the status");
	hav_journal_close(j);
	snprintf(path, sizeof path, "%s/dose.journal.damaged", dir);
	cr_assert_eq(stat(path, &st), 0, "the file as read is kept");
	cr_expect_eq(st.st_size, (off_t)sizeof rs);
	cr_expect_eq(journal_size(), (off_t)(RS_DEVS * REC_SIZE), "compacted to one per device");
}

Test(journal, damage_anywhere_resynchronises_on_the_next_record)
{
	unsigned char img[sizeof rs + 3 * 100];
	size_t off = 0;
	hav_journal_scan sc;
	char line[900];

	resync_journal();
	((unsigned char *)&rs[100])[0] ^= 1;   /* magic */
	((unsigned char *)&rs[101])[200] ^= 1; /* payload: CRC */
	((unsigned char *)&rs[250])[231] ^= 1; /* the CRC itself */
	/* torn appends left in the middle (what an ENOSPC used to leave), one a magic's start */
	for (int i = 0; i < RS_RECS; i++) {
		if (i == 50 || i == 150 || i == 300) {
			memcpy(img + off, &rs[i], 100);
			off += 100;
		}
		memcpy(img + off, &rs[i], sizeof rs[i]);
		off += sizeof rs[i];
	}
	cr_assert_eq(off, sizeof img);
	hav_journal *j = hav_journal_recover_buf(img, sizeof img, (int64_t)time(NULL), &sc);
	cr_assert(j);
	cr_expect_eq(sc.records, RS_RECS - 3u);
	cr_expect_eq(sc.damaged_bytes, 3u * REC_SIZE + 300u);
	cr_expect_eq(sc.regions, 5u, "100+101 are one stretch");
	expect_all_devices(j);
	cr_assert_gt(hav_journal_scan_line(&sc, "dose.journal", line, sizeof line), 0);
	cr_expect(strstr(line, "recovered 317 records of 13 devices"), "%s", line);
	cr_expect(strstr(line, "in 5 regions"), "%s", line);
	hav_journal_close(j);
	/* the image cut anywhere: never a crash, never a device's latest value from a torn record */
	for (size_t cut = 0; cut < sizeof img; cut += 97) {
		j = hav_journal_recover_buf(img, cut, (int64_t)time(NULL), &sc);
		cr_assert(j);
		cr_assert_leq(sc.records * REC_SIZE + sc.damaged_bytes, cut);
		cr_assert_eq(sc.records * REC_SIZE + sc.damaged_bytes, (uint64_t)cut,
			     "cut %zu: every byte is a record or damage", cut);
		hav_journal_close(j);
	}
}

Test(journal, implausible_records_with_a_valid_crc_are_refused)
{
	int64_t now = (int64_t)time(NULL);
	int32_t tomorrow = hav_journal_day(now + 2 * 86400, 0);
	hav_exposure_state good = state_of(2.0), s, got;
	hav_journal_rec img[8];
	hav_journal_scan sc;
	char why[200], line[900];
	int n = 0;

	img[n++] = rec_of("ok", today, &good, 1);
	s = good;
	s.n_included = UINT64_C(1) << 63; /* the 922337203685477.6 s */
	img[n++] = rec_of("ok", today, &s, 2);
	img[n++] = rec_of("huge", today, &s, 3);
	img[n++] = rec_of("future", tomorrow, &good, 4);
	img[n++] = rec_of("notdate", 20261341, &good, 5);
	s = good;
	s.sum_sq[1] = NAN;
	img[n++] = rec_of("nan", today, &s, 6);
	s = good;
	s.sum_sq[2] = -1.0;
	img[n++] = rec_of("negative", today, &s, 7);
	s = good;
	s.sum_sq[0] = 1e300; /* 2000 samples cannot hold that much energy */
	img[n++] = rec_of("energy", today, &s, 8);

	hav_journal *j = hav_journal_recover_buf(img, sizeof img, now, &sc);
	cr_assert(j);
	cr_expect_eq(sc.implausible, 7u);
	cr_expect_eq(sc.records, 1u);
	cr_expect_eq(sc.damaged_bytes, 0u, "their CRC holds: not damage");
	cr_assert_eq(hav_journal_lookup(j, "ok", today, &got), 0);
	cr_expect_eq(got.n_included, 2000u, "the implausible later record did not replace it");
	const char *gone[] = {"huge", "future", "nan", "negative", "energy"};
	for (size_t i = 0; i < sizeof gone / sizeof *gone; i++)
		cr_expect_eq(hav_journal_lookup(j, gone[i], today, &got), -ENOENT, "%s", gone[i]);
	cr_expect_eq(hav_journal_lookup(j, "future", tomorrow, &got), -ENOENT);
	cr_assert_gt(hav_journal_scan_line(&sc, "dose.journal", line, sizeof line), 0);
	cr_expect(strstr(line, "refused 7 implausible records"), "%s", line);
	cr_expect(strstr(line, "samples counted"), "%s", line);
	hav_journal_close(j);

	/* one by one, with the reason */
	cr_assert_eq(hav_journal_implausible(&img[0], now, why, sizeof why), 0);
	cr_assert_eq(hav_journal_implausible(&img[3], now, why, sizeof why), -ERANGE);
	cr_expect(strstr(why, "in the future"), "%s", why);
	cr_assert_eq(hav_journal_implausible(&img[5], now, why, sizeof why), -ERANGE);
	cr_expect(strstr(why, "not a finite non-negative sum"), "%s", why);

	/* plausible at 100 kHz, not at the stream's rate: restore refuses, starting from zero */
	s = good;
	s.n_included = UINT64_C(20000000); /* 2e7 samples: 200 s at 100 kHz, 4e5 s at 50 Hz */
	img[0] = rec_of("slow", today, &s, 9);
	j = hav_journal_recover_buf(img, sizeof img[0], now, &sc);
	cr_assert(j);
	cr_expect_eq(hav_journal_restore(j, "slow", today, 1000.0, &got, why, sizeof why), 0);
	cr_expect_eq(hav_journal_restore(j, "slow", today, 50.0, &got, why, sizeof why), -ERANGE);
	cr_expect(strstr(why, "more than a dose day holds"), "%s", why);
	hav_journal_close(j);
}

/* The dose keeps its time and energy when the tool's next stream comes at another rate (or
 * after havd's simulation): the counts are rescaled, through a restart too; a record of
 * version 1 (no rate) is read at the stream's rate, as it always was. */
Test(journal, a_dose_restored_at_another_rate_keeps_its_time_and_energy)
{
	char err[256], why[200];
	hav_exposure_state s, got;
	memset(&s, 0, sizeof s);
	s.n_included = 120000; /* 6 s at 20 kHz */
	s.n_excluded = 20000;  /* 1 s */
	for (int a = 0; a < 3; a++) {
		s.sum_sq[a] = 4.0 * 120000 * (a + 1); /* mean squares 4, 8, 12 */
		s.run_ms[a] = 4.0;
		s.run_acc[a] = 3.0;
	}
	s.run_fill = 3;
	s.run_ahv_max = 5.0;
	hav_journal *j = hav_journal_open(dir, err, sizeof err);
	cr_assert(j, "%s", err);
	cr_assert_eq(hav_journal_put(j, "drill-a", today, &s, 20000.0), 0);
	cr_assert_eq(hav_journal_put(j, "drill-b", today, &s, 500.0), -EINVAL, "no stream's rate");
	cr_assert_eq(hav_journal_flush(j), 0);
	hav_journal_close(j);
	j = hav_journal_open(dir, err, sizeof err);
	cr_assert(j, "%s", err);
	for (int k = 0; k < 3; k++) {
		double fs = k == 0 ? 20000.0 : k == 1 ? 2000.0 : 51200.0;
		cr_assert_eq(hav_journal_restore(j, "drill-a", today, fs, &got, why, sizeof why), 0,
			     "%s", why);
		HAV_CHECK_DELTA((double)got.n_included / fs, 6.0, 1e-4);
		HAV_CHECK_DELTA((double)got.n_excluded / fs, 1.0, 1e-4);
		for (int a = 0; a < 3; a++) {
			HAV_CHECK_DELTA(got.sum_sq[a] / fs, 4.0 * 6.0 * (a + 1), 1e-9 * (a + 1));
			HAV_CHECK_DELTA(got.run_ms[a], 4.0, 0);
			HAV_CHECK_DELTA(got.run_acc[a], k ? 0.0 : 3.0, 0);
		}
		cr_assert_eq(got.run_fill, k ? 0u : 3u, "the old rate's sub-block starts anew");
		HAV_CHECK_DELTA(got.run_ahv_max, 5.0, 0);
	}
	hav_journal_close(j);

	/* a record of version 1: its counts read at the stream's rate */
	hav_journal_rec r = rec_of("old", today, &s, 1);
	r.version = 1;
	r.fs_hz = 0.0f;
	r.crc = hav_crc32(&r, offsetof(hav_journal_rec, crc));
	hav_journal_scan sc;
	j = hav_journal_recover_buf(&r, sizeof r, (int64_t)time(NULL), &sc);
	cr_assert(j);
	cr_assert_eq(sc.records, 1u);
	cr_assert_eq(hav_journal_restore(j, "old", today, 10000.0, &got, why, sizeof why), 0);
	cr_assert_eq(got.n_included, 120000u);
	hav_journal_close(j);
	/* a rate no stream has, in a record of version 2: refused as implausible */
	r = rec_of("odd", today, &s, 2);
	r.fs_hz = 1e9f;
	r.crc = hav_crc32(&r, offsetof(hav_journal_rec, crc));
	cr_assert_eq(hav_journal_implausible(&r, (int64_t)time(NULL), why, sizeof why), -ERANGE);
	cr_expect(strstr(why, "a rate of 1e+09 Hz"), "%s", why);
	/* counts that are more than a day at the record's own rate */
	r = rec_of("long", today, &s, 3);
	r.fs_hz = 1000.0f;
	r.st.n_included = 100000000; /* 1e5 s at 1 kHz */
	r.crc = hav_crc32(&r, offsetof(hav_journal_rec, crc));
	cr_assert_eq(hav_journal_implausible(&r, (int64_t)time(NULL), why, sizeof why), -ERANGE);
	cr_expect(strstr(why, "at 1000 Hz"), "%s", why);
}

/* A running mean square of 1e308 with a valid CRC (each value finite): refused, or its next
 * running value overflows and every record havd writes after it is refused at the next start,
 * the dose streamed meanwhile lost with them. */
Test(journal, a_running_state_out_of_range_is_refused)
{
	hav_exposure_state s = state_of(2.0);
	char why[200];
	for (int k = 0; k < 2; k++) {
		hav_exposure_state t = s;
		if (k)
			t.run_acc[1] = 1e308; /* the sub-block holds run_fill = 0 samples */
		else
			t.run_ms[0] = 1e308;
		hav_journal_rec r = rec_of("run", today, &t, 1);
		cr_assert_eq(hav_journal_implausible(&r, (int64_t)time(NULL), why, sizeof why),
			     -ERANGE);
		cr_expect(strstr(why, "running r.m.s. state"), "%s", why);
	}
	hav_journal_rec r = rec_of("run", today, &s, 1);
	cr_assert_eq(hav_journal_implausible(&r, (int64_t)time(NULL), why, sizeof why), 0, "%s",
		     why);
}

Test(journal, resets_of_unknown_devices_take_no_room)
{
	char err[600], id[32];
	hav_exposure_state zero, s = state_of(3.0), got;
	hav_journal_health h;

	memset(&zero, 0, sizeof zero);
	hav_journal *j = hav_journal_open(dir, err, sizeof err);
	cr_assert(j, "%s", err);
	/* the 140 resets for bogus ids, and many more */
	for (int i = 0; i < 5000; i++) {
		snprintf(id, sizeof id, "bogus-%d", i);
		cr_assert_eq(hav_journal_put(j, id, today, &zero, 0.0), 0);
	}
	hav_journal_health_get(j, &h);
	cr_expect_eq(h.devices, 0u, "no entry for a reset of an unknown device");
	cr_assert_eq(hav_journal_put(j, "real", today, &s, 0.0), 0);
	cr_assert_eq(hav_journal_flush(j), 0);
	cr_expect_eq(journal_size(), (off_t)REC_SIZE, "only the real device is written");
	hav_journal_close(j);
	j = hav_journal_open(dir, err, sizeof err);
	cr_assert(j, "%s", err);
	cr_assert_eq(hav_journal_lookup(j, "real", today, &got), 0, "its dose survived");
	cr_expect_eq(got.n_included, 3000u);
	/* a known device's reset is recorded: zeroed, not forgotten */
	cr_assert_eq(hav_journal_put(j, "real", today, &zero, 0.0), 0);
	cr_assert_eq(hav_journal_lookup(j, "real", today, &got), 0);
	cr_expect_eq(got.n_included, 0u);
	hav_journal_close(j);
}

Test(journal, a_full_table_is_reported_and_costs_no_device_already_in_it)
{
	char err[600], id[32];
	hav_exposure_state s = state_of(1.0), got;
	hav_journal_health h;

	hav_journal *j = hav_journal_open(dir, err, sizeof err);
	cr_assert(j, "%s", err);
	for (int i = 0; i < HAV_JOURNAL_DEVICES_MAX; i++) {
		snprintf(id, sizeof id, "dev-%d", i);
		cr_assert_eq(hav_journal_put(j, id, today, &s, 0.0), 0, "%s", id);
	}
	/* the log (havd's stderr) caught in a file: the refusal is one line however often it
	 * repeats, and its end one more */
	char logp[300], logb[2048] = "";
	snprintf(logp, sizeof logp, "%s/log", dir);
	int lfd = open(logp, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600), saved = dup(2);
	cr_assert(lfd >= 0 && saved >= 0);
	fflush(stderr);
	cr_assert_eq(dup2(lfd, 2), 2);
	cr_assert_eq(hav_journal_put(j, "one-too-many", today, &s, 0.0), -ENOSPC);
	cr_assert_eq(hav_journal_put(j, "two-too-many", today, &s, 0.0), -ENOSPC);
	hav_journal_health_get(j, &h);
	cr_expect(h.alerts & HAV_JOURNAL_ALERT_FULL);
	cr_expect(strstr(h.text, "table full"), "%s", h.text);
	cr_expect(strstr(h.text, "one-too-many"), "%s", h.text);
	s = state_of(7.0);
	cr_assert_eq(hav_journal_put(j, "dev-17", today, &s, 0.0), 0, "a device in the table goes on");
	cr_assert_eq(hav_journal_flush(j), 0);
	cr_assert_eq(hav_journal_flush(j), 0); /* a flush with no refusal since the last */
	fflush(stderr);
	cr_assert_eq(dup2(saved, 2), 2);
	close(saved);
	close(lfd);
	FILE *lf = fopen(logp, "re");
	cr_assert(lf);
	size_t got_n = fread(logb, 1, sizeof logb - 1, lf);
	fclose(lf);
	logb[got_n] = 0;
	static const char line[] = "dose journal: table full: 4096 devices with a dose today; "
				   "the dose of one-too-many is not journaled\n";
	const char *full = strstr(logb, line);
	cr_expect(full, "log: %s", logb);
	cr_expect(!full || !strstr(full + sizeof line - 1, "table full"), "logged more than once: %s",
		  logb);
	cr_expect(!strstr(logb, "two-too-many"), "log: %s", logb);
	cr_expect(strstr(logb, "dose journal: room again for every device's dose"), "log: %s", logb);
	hav_journal_health_get(j, &h);
	cr_expect_eq(h.alerts & HAV_JOURNAL_ALERT_FULL, 0u, "cleared when nothing is refused");
	hav_journal_close(j);
	j = hav_journal_open(dir, err, sizeof err);
	cr_assert(j, "%s", err);
	cr_assert_eq(hav_journal_lookup(j, "dev-17", today, &got), 0);
	cr_expect_eq(got.n_included, 7000u);
	cr_assert_eq(hav_journal_lookup(j, "dev-4095", today, &got), 0);
	hav_journal_close(j);
}

/* a device's samples of today in the journal; UINT64_MAX when it has no entry */
static uint64_t samples_of(hav_journal *j, const char *id)
{
	hav_exposure_state got;
	return hav_journal_lookup(j, id, today, &got) == 0 ? got.n_included : UINT64_MAX;
}

static void *flush_main(void *j)
{
	return (void *)(intptr_t)hav_journal_flush(j);
}

/* A flush waiting for the disk holds the file, not the table: havd's publisher puts every
 * span's dose and reads the health for the status while the flush thread syncs. If a put, a
 * lookup or the health waited for the stalled flush, this test would hang (the timeout fails
 * it); a change put meanwhile stays to be written by the next flush. */
Test(journal, a_flush_waiting_for_the_disk_blocks_no_put_lookup_or_health)
{
	/* a hang is a failure (SIGALRM), not Criterion's .timeout (boxfort leaks its request:
	 * LeakSanitizer in make asan) */
	alarm(20);
	char err[256];
	hav_exposure_state s = state_of(1.0), got;
	hav_journal_health h;
	pthread_t th;
	void *ret;

	hav_journal *j = hav_journal_open(dir, err, sizeof err);
	cr_assert(j, "%s", err);
	cr_assert_eq(hav_journal_put(j, "a", today, &s, 0.0), 0);
	cr_assert_eq(hav_journal_flush(j), 0);
	s = state_of(2.0);
	cr_assert_eq(hav_journal_put(j, "a", today, &s, 0.0), 0);
	hav_test_disk_stall(HAV_TEST_STALL_FDATASYNC);
	cr_assert_eq(pthread_create(&th, NULL, flush_main, j), 0);
	hav_test_disk_until_waiting();
	/* the flush has written a's second state and waits in fdatasync */
	s = state_of(3.0);
	cr_assert_eq(hav_journal_put(j, "a", today, &s, 0.0), 0);
	s = state_of(4.0);
	cr_assert_eq(hav_journal_put(j, "b", today, &s, 0.0), 0, "a new device meanwhile");
	cr_assert_eq(hav_journal_lookup(j, "a", today, &got), 0);
	cr_expect_eq(got.n_included, 3000u, "the latest put");
	hav_journal_health_get(j, &h);
	cr_expect(h.writable);
	cr_expect_eq(h.devices, 2u);
	cr_assert(hav_test_disk_waiting(), "all of it done while the flush still waits");
	hav_test_disk_stall(0);
	cr_assert_eq(pthread_join(th, &ret), 0);
	cr_assert_eq((intptr_t)ret, 0);
	cr_expect_eq(journal_size(), (off_t)(2 * REC_SIZE), "the stalled flush wrote a's second state");
	/* what was put during it is still to be written: the next flush does */
	cr_assert_eq(hav_journal_flush(j), 0);
	cr_expect_eq(journal_size(), (off_t)(4 * REC_SIZE));
	cr_assert_eq(hav_journal_flush(j), 0);
	cr_expect_eq(journal_size(), (off_t)(4 * REC_SIZE), "nothing left to write");
	hav_journal *k = hav_journal_open(dir, err, sizeof err);
	cr_assert(k, "%s", err);
	cr_expect_eq(samples_of(k, "a"), 3000u);
	cr_expect_eq(samples_of(k, "b"), 4000u);
	hav_journal_close(k);
	hav_journal_close(j);
}

/* The same through a compaction (the file past 4 MiB: every device rewritten, fsync, rename):
 * 2048 devices fill the table to its grown size, the compaction's fsync stalls, and meanwhile
 * a device in it changes, a new one makes the table grow (realloc), the doses are looked up and
 * the health read. The compacted file holds the doses as copied; the next flush appends the two
 * changes; a reopen finds every dose's latest value. */
Test(journal, a_compaction_waiting_for_the_disk_blocks_no_put_and_loses_no_change)
{
	alarm(30); /* a hang is a failure, as above */
	char err[256], id[32];
	hav_exposure_state s, got;
	hav_journal_health h;
	pthread_t th;
	void *ret;
	enum { N = 2048, ROUNDS = 9 };

	hav_journal *j = hav_journal_open(dir, err, sizeof err);
	cr_assert(j, "%s", err);
	/* 8 flushes of every device: 8 x 2048 records, 3.8 MB; the 9th passes 4 MiB */
	for (int r = 1; r < ROUNDS; r++) {
		for (int d = 0; d < N; d++) {
			snprintf(id, sizeof id, "d%d", d);
			s = state_of(r + d * 1e-3);
			cr_assert_eq(hav_journal_put(j, id, today, &s, 0.0), 0);
		}
		cr_assert_eq(hav_journal_flush(j), 0);
	}
	cr_assert_eq(journal_size(), (off_t)((ROUNDS - 1) * N * REC_SIZE), "no compaction yet");
	/* a flush compacts no sooner than HAV_JOURNAL_RETRY_S after the open (which compacted) */
	usleep((HAV_JOURNAL_RETRY_S * 1000 + 100) * 1000);
	for (int d = 0; d < N; d++) {
		snprintf(id, sizeof id, "d%d", d);
		s = state_of(ROUNDS + d * 1e-3);
		cr_assert_eq(hav_journal_put(j, id, today, &s, 0.0), 0);
	}
	hav_test_disk_stall(HAV_TEST_STALL_FSYNC);
	cr_assert_eq(pthread_create(&th, NULL, flush_main, j), 0);
	hav_test_disk_until_waiting(); /* appended (fdatasync), compacting: the new file's fsync */
	s = state_of(100.0);
	cr_assert_eq(hav_journal_put(j, "d5", today, &s, 0.0), 0, "a device being compacted");
	s = state_of(200.0);
	cr_assert_eq(hav_journal_put(j, "new-1", today, &s, 0.0), 0, "a new one: the table grows");
	cr_assert_eq(hav_journal_lookup(j, "d5", today, &got), 0);
	cr_expect_eq(got.n_included, 100000u);
	hav_journal_health_get(j, &h);
	cr_expect_eq(h.devices, (size_t)N + 1);
	cr_assert(hav_test_disk_waiting(), "all of it done while the compaction still waits");
	hav_test_disk_stall(0);
	cr_assert_eq(pthread_join(th, &ret), 0);
	cr_assert_eq((intptr_t)ret, 0);
	cr_expect_eq(journal_size(), (off_t)(N * REC_SIZE), "compacted: one record a device");
	cr_assert_eq(hav_journal_flush(j), 0);
	cr_expect_eq(journal_size(), (off_t)((N + 2) * REC_SIZE), "the two changes appended");
	hav_journal *k = hav_journal_open(dir, err, sizeof err);
	cr_assert(k, "%s", err);
	cr_expect_eq(hav_journal_dropped_bytes(k), 0u);
	for (int d = 0; d < N; d++) {
		snprintf(id, sizeof id, "d%d", d);
		cr_assert_eq(samples_of(k, id),
			     d == 5 ? 100000u : (uint64_t)((ROUNDS + d * 1e-3) * 1000), "%s", id);
	}
	cr_expect_eq(samples_of(k, "new-1"), 200000u);
	hav_journal_close(k);
	hav_journal_close(j);
}

Test(journal, an_append_cut_short_is_undone_and_retried)
{
	char err[600];
	hav_exposure_state s = state_of(1.0), got;
	hav_journal_health h;
	struct rlimit old, lim;

	hav_journal *j = hav_journal_open(dir, err, sizeof err);
	cr_assert(j, "%s", err);
	cr_assert_eq(hav_journal_put(j, "a", today, &s, 0.0), 0);
	cr_assert_eq(hav_journal_flush(j), 0);
	cr_assert_eq(journal_size(), (off_t)REC_SIZE);
	/* the file may grow by 100 bytes only: the next append is torn (a short write, then
	 * EFBIG), as a disk that fills in the middle of it */
	signal(SIGXFSZ, SIG_IGN);
	cr_assert_eq(getrlimit(RLIMIT_FSIZE, &old), 0);
	lim = old;
	lim.rlim_cur = REC_SIZE + 100;
	cr_assert_eq(setrlimit(RLIMIT_FSIZE, &lim), 0);
	s = state_of(2.0);
	hav_journal_put(j, "a", today, &s, 0.0);
	s = state_of(4.0);
	hav_journal_put(j, "b", today, &s, 0.0);
	cr_assert_eq(hav_journal_flush(j), -EFBIG);
	cr_expect_eq(journal_size(), (off_t)REC_SIZE, "the torn bytes are gone");
	hav_journal_health_get(j, &h);
	cr_expect(h.alerts & HAV_JOURNAL_ALERT_WRITE);
	cr_expect(strstr(h.text, "undone"), "%s", h.text);
	cr_assert_eq(hav_journal_lookup(j, "b", today, &got), 0, "the dose stays in memory");
	cr_assert_eq(hav_journal_flush(j), -EFBIG, "retried, undone again");
	cr_expect_eq(journal_size(), (off_t)REC_SIZE);
	/* space again: the next flush writes what was pending, aligned */
	cr_assert_eq(setrlimit(RLIMIT_FSIZE, &old), 0);
	s = state_of(5.0);
	hav_journal_put(j, "c", today, &s, 0.0);
	cr_assert_eq(hav_journal_flush(j), 0);
	hav_journal_health_get(j, &h);
	cr_expect_eq(h.alerts & HAV_JOURNAL_ALERT_WRITE, 0u, "cleared");
	cr_expect_eq(journal_size(), (off_t)(4 * REC_SIZE));
	/* a kill -9 now: nothing lost, nothing torn */
	hav_journal *k = hav_journal_open(dir, err, sizeof err);
	cr_assert(k, "%s", err);
	cr_expect_eq(hav_journal_dropped_bytes(k), 0u);
	cr_assert_eq(hav_journal_lookup(k, "a", today, &got), 0);
	cr_expect_eq(got.n_included, 2000u);
	cr_assert_eq(hav_journal_lookup(k, "b", today, &got), 0);
	cr_expect_eq(got.n_included, 4000u);
	cr_assert_eq(hav_journal_lookup(k, "c", today, &got), 0);
	hav_journal_close(k);
	hav_journal_close(j);
}

Test(journal, an_unwritable_state_dir_keeps_the_dose_in_memory_until_it_works)
{
	/* a hang is a failure (SIGALRM), in seconds not at the binary's limit: not Criterion's
	 * .timeout, whose request boxfort leaks (LeakSanitizer in make asan, tests/run.sh) */
	alarm(20);
	char err[600], blocker[128], sd[256];
	hav_exposure_state s = state_of(6.0), got;
	hav_journal_health h;

	/* a regular file where the state directory's parent should be: ENOTDIR for root too */
	snprintf(blocker, sizeof blocker, "%s/blocker", dir);
	write_file("blocker", "x", 1);
	/* a name long enough that the condition's text is cut for the status */
	snprintf(sd, sizeof sd, "%s/state-directory-of-havd-with-a-long-name", blocker);
	/* the log goes to a file, to count its lines */
	char logp[128];
	snprintf(logp, sizeof logp, "%s/log", dir);
	int saved = dup(2), lfd = open(logp, O_WRONLY | O_CREAT | O_TRUNC, 0640);
	cr_assert_geq(lfd, 0);
	fflush(stderr);
	dup2(lfd, 2);
	close(lfd);
	hav_journal *j = hav_journal_open(sd, err, sizeof err);
	cr_assert(j, "the journal comes up in memory: %s", err);
	hav_journal_health_get(j, &h);
	cr_expect(h.alerts & HAV_JOURNAL_ALERT_DIR);
	cr_expect_eq(h.writable, 0);
	cr_expect(strstr(h.text, "in memory only"), "%s", h.text);
	cr_assert_eq(hav_journal_put(j, "m", today, &s, 0.0), 0);
	cr_assert_lt(hav_journal_flush(j), 0);
	cr_assert_eq(hav_journal_lookup(j, "m", today, &got), 0);
	usleep((useconds_t)(HAV_JOURNAL_RETRY_S * 1000000 + 200000));
	cr_assert_lt(hav_journal_flush(j), 0, "retried, fails again");
	fflush(stderr);
	char line[512];
	int said = 0;
	FILE *lf = fopen(logp, "r");
	cr_assert(lf);
	while (fgets(line, sizeof line, lf))
		said += strstr(line, "in memory only") != NULL;
	fclose(lf);
	dup2(saved, 2);
	close(saved);
	cr_expect_eq(said, 1, "the condition is logged once, not at every retry");
	/* the directory becomes possible: the retry (every HAV_JOURNAL_RETRY_S) writes the dose */
	cr_assert_eq(unlink(blocker), 0);
	cr_assert_eq(mkdir(blocker, 0750), 0);
	int rc = -1;
	for (int i = 0; i < 40 && rc != 0; i++) {
		usleep(100000);
		rc = hav_journal_flush(j);
	}
	cr_assert_eq(rc, 0);
	hav_journal_health_get(j, &h);
	cr_expect_eq(h.alerts & HAV_JOURNAL_ALERT_DIR, 0u);
	cr_expect_eq(h.writable, 1);
	hav_journal *k = hav_journal_open(sd, err, sizeof err);
	cr_assert(k, "%s", err);
	cr_assert_eq(hav_journal_lookup(k, "m", today, &got), 0, "written once the dir worked");
	cr_expect_eq(got.n_included, 6000u);
	hav_journal_close(k);
	hav_journal_close(j);
}

static void plant(const char *kind, const char *path)
{
	char target[128];

	if (!strcmp(kind, "fifo")) {
		cr_assert_eq(mkfifo(path, 0640), 0);
	} else if (!strcmp(kind, "dir")) {
		cr_assert_eq(mkdir(path, 0750), 0);
	} else if (!strcmp(kind, "symlink")) {
		/* a link to a valid journal elsewhere: still refused, never followed */
		hav_exposure_state s = state_of(1.0);
		hav_journal_rec r = rec_of("a", today, &s, 1);
		write_file("elsewhere", &r, sizeof r);
		snprintf(target, sizeof target, "%s/elsewhere", dir);
		cr_assert_eq(symlink(target, path), 0);
	} else {
		struct sockaddr_un sa = {.sun_family = AF_UNIX};
		int fd = socket(AF_UNIX, SOCK_STREAM, 0);
		snprintf(sa.sun_path, sizeof sa.sun_path, "%s", path);
		cr_assert_eq(bind(fd, (struct sockaddr *)&sa, sizeof sa), 0);
		close(fd);
	}
}

Test(journal, anything_but_a_regular_journal_is_refused_without_blocking)
{
	/* a hang is a failure (SIGALRM), in seconds not at the binary's limit: not Criterion's
	 * .timeout, whose request boxfort leaks (LeakSanitizer in make asan, tests/run.sh) */
	alarm(10);
	static const char *kinds[] = {"fifo", "dir", "symlink", "socket"};
	static const char *words[] = {"a FIFO", "a directory", "a symbolic link", "a socket"};
	char err[600], path[128];
	hav_journal_scan sc;

	snprintf(path, sizeof path, "%s/dose.journal", dir);
	for (int i = 0; i < 4; i++) {
		plant(kinds[i], path);
		err[0] = 0;
		errno = 0;
		cr_assert_null(hav_journal_open(dir, err, sizeof err), "%s", kinds[i]);
		cr_expect_eq(errno, EINVAL, "%s", kinds[i]);
		cr_expect(strstr(err, words[i]), "%s: %s", kinds[i], err);
		cr_expect(strstr(err, "not a regular file"), "%s", err);
		cr_expect(strstr(err, path), "the line names the file: %s", err);
		cr_assert_null(hav_journal_recover_file(path, 0, &sc, err, sizeof err));
		cr_expect_eq(errno, EINVAL);
		cr_assert_eq(remove(path), 0);
	}
}

Test(journal, anything_but_a_regular_tuner_state_is_refused_without_blocking)
{
	/* a hang is a failure (SIGALRM), in seconds not at the binary's limit: not Criterion's
	 * .timeout, whose request boxfort leaks (LeakSanitizer in make asan, tests/run.sh) */
	alarm(10);
	static const char *kinds[] = {"fifo", "dir", "symlink", "socket"};
	unsigned char blob[64] = {1, 2, 3}, got[HAV_TSTATE_MAX_BLOB];
	char err[600], path[256], tmp[300];
	size_t len;

	cr_assert_eq(hav_tstate_path(dir, "dev-1", path, sizeof path), 0);
	for (int i = 0; i < 4; i++) {
		plant(kinds[i], path);
		err[0] = 0;
		cr_assert_eq(hav_tstate_read(dir, "dev-1", got, sizeof got, &len, err, sizeof err),
			     -EINVAL, "%s", kinds[i]);
		cr_expect(strstr(err, "not a regular file"), "%s: %s", kinds[i], err);
		cr_assert_eq(remove(path), 0);
	}
	/* whatever holds the temporary's name is replaced, not opened (a FIFO would block) */
	snprintf(tmp, sizeof tmp, "%s/.tuner-dev-1.state.tmp", dir);
	cr_assert_eq(mkfifo(tmp, 0640), 0);
	cr_assert_eq(hav_tstate_write(dir, "dev-1", blob, sizeof blob, err, sizeof err), 0, "%s", err);
	cr_assert_eq(hav_tstate_read(dir, "dev-1", got, sizeof got, &len, err, sizeof err), 0, "%s",
		     err);
	cr_expect_eq(len, sizeof blob);
}

Test(journal, resets_before_the_file_is_read_give_way_to_a_dose)
{
	char err[600], sd[160], id[32];
	hav_exposure_state zero, s = state_of(2.0), got;

	/* the journal not read (a file in the state directory's path): a reset of any device
	 * is kept, since the file may hold a dose for it, and these fill the table */
	memset(&zero, 0, sizeof zero);
	write_file("blocker", "x", 1);
	snprintf(sd, sizeof sd, "%s/blocker/state", dir);
	hav_journal *j = hav_journal_open(sd, err, sizeof err);
	cr_assert(j, "%s", err);
	for (int i = 0; i < HAV_JOURNAL_DEVICES_MAX + 100; i++) {
		snprintf(id, sizeof id, "bogus-%d", i);
		(void)hav_journal_put(j, id, today, &zero, 0.0);
	}
	cr_assert_eq(hav_journal_put(j, "real", today, &s, 0.0), 0, "a dose is never refused for a reset");
	cr_assert_eq(hav_journal_lookup(j, "real", today, &got), 0);
	cr_expect_eq(got.n_included, 2000u);
	hav_journal_close(j);
}

/* A journal that cannot be read at open (here: no descriptor left, RLIMIT_NOFILE 0) is read
 * at a later flush's retry into a table of its own and merged: what was put since open wins
 * (a reset too), the file's other doses come in, and a reset of a device the file does not
 * know goes. */
static hav_journal *open_unread(char *err, size_t n)
{
	struct rlimit old, none = {0, 0};
	cr_assert_eq(getrlimit(RLIMIT_NOFILE, &old), 0);
	none.rlim_max = old.rlim_max;
	cr_assert_eq(setrlimit(RLIMIT_NOFILE, &none), 0);
	hav_journal *j = hav_journal_open(dir, err, n);
	cr_assert_eq(setrlimit(RLIMIT_NOFILE, &old), 0);
	cr_assert(j, "%s", err);
	hav_journal_health h;
	hav_journal_health_get(j, &h);
	cr_assert(h.alerts & HAV_JOURNAL_ALERT_DIR, "not read: %s", h.text);
	return j;
}

static void file_of(const char *const *ids, const double *v, int n)
{
	char err[256];
	hav_journal *j = hav_journal_open(dir, err, sizeof err);
	cr_assert(j, "%s", err);
	for (int i = 0; i < n; i++) {
		hav_exposure_state s = state_of(v[i]);
		cr_assert_eq(hav_journal_put(j, ids[i], today, &s, 0.0), 0);
	}
	cr_assert_eq(hav_journal_close(j), 0);
}

static void retry_flush(hav_journal *j)
{
	usleep((HAV_JOURNAL_RETRY_S * 1000 + 100) * 1000);
	cr_assert_eq(hav_journal_flush(j), 0);
	hav_journal_health h;
	hav_journal_health_get(j, &h);
	cr_assert_eq(h.alerts & HAV_JOURNAL_ALERT_DIR, 0u, "read and written: %s", h.text);
}

Test(journal, a_journal_read_late_is_merged_with_what_was_put_meanwhile)
{
	alarm(30);
	char err[256], id[32];
	/* x last: the merge meets y and z first, whose room must not be x's reset */
	static const char *const ids[] = {"y", "z", "x"};
	static const double v[] = {5.0, 3.0, 9.0};
	hav_exposure_state zero, s, got;

	file_of(ids, v, 3);
	hav_journal *j = open_unread(err, sizeof err);
	memset(&zero, 0, sizeof zero);
	/* the table full of resets (x's among them) before the file is read: they are kept for
	 * the devices it may know, and a dose of the file must not push x's reset out */
	cr_assert_eq(hav_journal_put(j, "x", today, &zero, 0.0), 0);
	for (int i = 0; i < HAV_JOURNAL_DEVICES_MAX - 2; i++) {
		snprintf(id, sizeof id, "bogus-%d", i);
		cr_assert_eq(hav_journal_put(j, id, today, &zero, 0.0), 0);
	}
	s = state_of(7.0);
	cr_assert_eq(hav_journal_put(j, "w", today, &s, 0.0), 0);
	retry_flush(j);
	int rc = hav_journal_lookup(j, "x", today, &got);
	cr_expect(rc == -ENOENT || (rc == 0 && got.n_included == 0),
		  "x's reset since open wins over the file's 9000 (%d, %llu)", rc,
		  (unsigned long long)got.n_included);
	cr_expect_eq(samples_of(j, "y"), 5000u, "the file's dose merged");
	cr_expect_eq(samples_of(j, "z"), 3000u);
	cr_assert_eq(hav_journal_lookup(j, "bogus-1", today, &got), -ENOENT,
		     "a reset of a device the file does not know: gone");
	hav_journal *k = hav_journal_open(dir, err, sizeof err);
	cr_assert(k, "%s", err);
	cr_expect_eq(hav_journal_lookup(k, "x", today, &got), -ENOENT, "no dose of x in the file");
	cr_expect_eq(samples_of(k, "y"), 5000u);
	cr_expect_eq(samples_of(k, "w"), 7000u);
	hav_journal_close(k);
	hav_journal_close(j);
}

/* The table full of doses put since open when the file is read late: the file's doses it has
 * no room for are lost at the compaction, so they are raised as damage, logged, and the file
 * as read is kept as dose.journal.damaged. */
Test(journal, a_late_read_beyond_the_table_is_raised_and_kept)
{
	alarm(30);
	char err[256], id[32], kept[128];
	static const char *const ids[] = {"f1", "f2"};
	static const double v[] = {4.0, 6.0};
	hav_exposure_state s;
	hav_journal_health h;
	struct stat sb;

	file_of(ids, v, 2);
	hav_journal *j = open_unread(err, sizeof err);
	for (int i = 0; i < HAV_JOURNAL_DEVICES_MAX; i++) {
		snprintf(id, sizeof id, "p-%d", i);
		s = state_of(1.0 + i * 1e-3);
		cr_assert_eq(hav_journal_put(j, id, today, &s, 0.0), 0);
	}
	retry_flush(j);
	hav_journal_health_get(j, &h);
	cr_assert(h.alerts & HAV_JOURNAL_ALERT_DAMAGED, "raised");
	cr_expect(strstr(h.text, "2 devices' doses of the file left out"), "%s", h.text);
	snprintf(kept, sizeof kept, "%s/dose.journal.damaged", dir);
	cr_assert_eq(stat(kept, &sb), 0, "the file as read is kept");
	cr_expect_eq(sb.st_size, (off_t)(2 * REC_SIZE));
	hav_journal_close(j);
}
