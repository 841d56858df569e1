// SPDX-License-Identifier: MIT
// Tests of the dose journal: restore, torn and corrupt tails, day rollover, CRC.
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <criterion/criterion.h>

#include "support/check.h"
#include "journal.h"

static char dir[64];

static void setup(void)
{
	snprintf(dir, sizeof dir, "/tmp/havjournal.XXXXXX");
	cr_assert(mkdtemp(dir));
}

static void teardown(void)
{
	char p[128];
	snprintf(p, sizeof p, "%s/dose.journal", dir);
	unlink(p);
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
	cr_assert_eq(hav_journal_crc32("123456789", 9), 0xcbf43926u);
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
