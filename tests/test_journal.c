// SPDX-License-Identifier: MIT
// Tests of the dose journal (restore, torn and corrupt tails, day rollover, CRC) and of the
// tuner state files beside it (round trip, torn, corrupt, other version/device/absorber).
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <criterion/criterion.h>

#include "support/check.h"
#include "crc32.h"
#include "journal.h"
#include "tunerstate.h"
#include "tuner.h"
#include "twin.h"

static char dir[64];

static void setup(void)
{
	snprintf(dir, sizeof dir, "/tmp/havjournal.XXXXXX");
	cr_assert(mkdtemp(dir));
}

static void teardown(void)
{
	char p[384];
	DIR *dd = opendir(dir);
	struct dirent *de;

	while (dd && (de = readdir(dd)))
		if (strcmp(de->d_name, ".") && strcmp(de->d_name, "..")) {
			snprintf(p, sizeof p, "%s/%s", dir, de->d_name);
			unlink(p);
		}
	if (dd)
		closedir(dd);
	rmdir(dir);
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
}

Test(journal, restore_after_reopen_latest_wins)
{
	char err[256];
	hav_exposure_state s = state_of(1.0), got;
	hav_journal *j = hav_journal_open(dir, err, sizeof err);

	cr_assert(j, "%s", err);
	cr_assert_eq(hav_journal_lookup(j, "a", 20260101, &got), -ENOENT);
	cr_assert_eq(hav_journal_put(j, "a", 20260101, &s), 0);
	cr_assert_eq(hav_journal_flush(j), 0);
	s = state_of(2.0);
	hav_journal_put(j, "a", 20260101, &s);
	s = state_of(5.0);
	hav_journal_put(j, "b", 20260101, &s);
	cr_assert_eq(hav_journal_flush(j), 0);
	/* no close: a kill -9 after the flush */
	hav_journal *k = hav_journal_open(dir, err, sizeof err);
	cr_assert(k, "%s", err);
	cr_assert_eq(hav_journal_dropped_bytes(k), 0u);
	cr_assert_eq(hav_journal_lookup(k, "a", 20260101, &got), 0);
	HAV_CHECK_DELTA(got.sum_sq[1], 4.0, 0);
	cr_assert_eq(hav_journal_lookup(k, "b", 20260101, &got), 0);
	cr_assert_eq(got.n_included, 5000u);
	cr_assert_eq(hav_journal_lookup(k, "a", 20260102, &got), -ENOENT, "another day");
	hav_journal_close(k);
	hav_journal_close(j);
}

Test(journal, torn_tail_is_dropped_with_the_previous_record_kept)
{
	char err[256], p[128];
	hav_exposure_state s = state_of(1.0), got;
	hav_journal *j = hav_journal_open(dir, err, sizeof err);
	off_t full;

	hav_journal_put(j, "a", 20260101, &s);
	hav_journal_flush(j);
	s = state_of(3.0);
	hav_journal_put(j, "a", 20260101, &s);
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
	cr_assert_eq(hav_journal_lookup(j, "a", 20260101, &got), 0);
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

	hav_journal_put(j, "a", 20260101, &s);
	hav_journal_close(j);
	one = journal_size();
	j = hav_journal_open(dir, err, sizeof err);
	s = state_of(9.0);
	hav_journal_put(j, "a", 20260101, &s);
	hav_journal_flush(j); /* second record appended */
	cr_assert_eq(journal_size(), 2 * one);
	snprintf(p, sizeof p, "%s/dose.journal", dir);
	int fd = open(p, O_WRONLY);
	char x = 0x5a;
	cr_assert_eq(pwrite(fd, &x, 1, one + 100), 1);
	close(fd);
	hav_journal *k = hav_journal_open(dir, err, sizeof err);
	cr_assert_eq(hav_journal_dropped_bytes(k), (uint64_t)one);
	cr_assert_eq(hav_journal_lookup(k, "a", 20260101, &got), 0);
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
	cr_assert_eq(hav_journal_put(j, "", 1, &s), -EINVAL);
	cr_assert_eq(hav_journal_put(j, longid, 1, &s), -EINVAL);
	cr_assert_eq(hav_journal_put(j, "a", 1, NULL), -EINVAL);
	cr_assert_eq(hav_journal_lookup(NULL, "a", 1, &s), -EINVAL);
	cr_assert_eq(hav_journal_flush(NULL), -EINVAL);
	cr_assert_null(hav_journal_open("/nonexistent/dir", err, sizeof err));
	hav_journal_close(NULL);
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
	/* the foreign id of a file is quoted escaped: a newline in it would forge a log line
	 * (found by tests/fuzz/fuzz_tunerstate) */
	cr_assert_eq(hav_tstate_write(dir, "dev-1", blob, sizeof blob, err, sizeof err), 0);
	n = slurp(path, raw, sizeof raw);
	memcpy(raw + 16, "dev\nhavd: forged\r", 18);
	put32(raw + n - 4, hav_crc32(raw, n - 4));
	patch(path, 0, raw, n);
	cr_assert_eq(hav_tstate_read(dir, "dev-1", got, sizeof got, &len, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "belongs to device \"dev\\x0ahavd: forged\\x0d\""), "%s", err);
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
