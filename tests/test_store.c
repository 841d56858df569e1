// SPDX-License-Identifier: MIT
// Tests of havd's store thread (daemon/store.h): what is handed to it reaches the disk (the
// journal, sessions.state, tuner states); handing things over never waits for a disk that is
// stalled; a tuner state that cannot be written is raised, retried and cleared; a stop writes
// what was handed over last.
#include <errno.h>
#include <fcntl.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <criterion/criterion.h>

#include "support/diskstall.h"
#include "support/rmtree.h"
#include "journal.h"
#include "sessions.h"
#include "store.h"
#include "tunerstate.h"

static char dir[64];
static int32_t today;

static void setup(void)
{
	snprintf(dir, sizeof dir, "/tmp/havstore.XXXXXX");
	cr_assert(mkdtemp(dir));
	today = hav_journal_day((int64_t)time(NULL), 0);
}

static void teardown(void)
{
	hav_test_rmtree(dir);
}

TestSuite(store, .init = setup, .fini = teardown);

/* unlink, counted for the names that end in count_suffix: hav_statefile_create unlinks the
 * temporary name first, so this counts the store's attempts at one file */
static pthread_mutex_t count_mx = PTHREAD_MUTEX_INITIALIZER;
static char count_suffix[64];
static int count_n;

int unlink(const char *path)
{
	size_t n = strlen(path), k;
	pthread_mutex_lock(&count_mx);
	k = strlen(count_suffix);
	if (k && n >= k && !strcmp(path + n - k, count_suffix))
		count_n++;
	pthread_mutex_unlock(&count_mx);
	return unlinkat(AT_FDCWD, path, 0);
}

static int counted(void)
{
	pthread_mutex_lock(&count_mx);
	int n = count_n;
	pthread_mutex_unlock(&count_mx);
	return n;
}

static void count_calls(const char *suffix)
{
	pthread_mutex_lock(&count_mx);
	snprintf(count_suffix, sizeof count_suffix, "%s", suffix);
	count_n = 0;
	pthread_mutex_unlock(&count_mx);
}

static hav_exposure_state dose(double v)
{
	hav_exposure_state s;
	memset(&s, 0, sizeof s);
	for (int i = 0; i < 3; i++)
		s.sum_sq[i] = v * (i + 1);
	s.n_included = (uint64_t)(v * 1000);
	return s;
}

static int exists(const char *name)
{
	char p[160];
	snprintf(p, sizeof p, "%s/%s", dir, name);
	return access(p, F_OK) == 0;
}

/* The store's work lands: the journal flushed at a kick, the sessions image, a tuner state. A
 * real journal and a real sessions table in one state directory, read back after the stop. */
Test(store, what_is_handed_over_is_written)
{
	/* a hang is a failure (SIGALRM), not Criterion's .timeout (boxfort leaks its request:
	 * LeakSanitizer in make asan) */
	alarm(20);
	char err[256], warn[256] = "";
	unsigned char blob[40], back[64];
	size_t len = 0;
	hav_exposure_state s = dose(2.0), got;

	hav_journal *j = hav_journal_open(dir, err, sizeof err);
	cr_assert(j, "%s", err);
	hav_sessions *ss = hav_sessions_open(dir, warn, sizeof warn);
	cr_assert(ss);
	hav_store *st = hav_store_start(j, dir);
	cr_assert(st);
	cr_assert_eq(hav_journal_put(j, "d1", today, &s, 0.0), 0);
	cr_assert_eq(hav_sessions_assign(ss, "d1", "alice", NULL, 0), 0);
	void *img;
	size_t ilen;
	cr_assert_eq(hav_sessions_image(ss, &img, &ilen), 0);
	cr_assert(img, "the table changed");
	void *again;
	size_t alen;
	cr_assert_eq(hav_sessions_image(ss, &again, &alen), 0);
	cr_assert_null(again, "unchanged since the image: nothing");
	hav_store_kick(st, hav_sessions_path(ss), img, ilen);
	memset(blob, 0x5a, sizeof blob);
	cr_assert_eq(hav_store_tuner(st, "d1", blob, sizeof blob, 5.0), 0);
	cr_assert_eq(hav_store_tuner(st, "bad id!", blob, sizeof blob, 5.0), -EINVAL);
	cr_assert_eq(hav_store_tuner(st, "d1", blob, 0, 5.0), -EINVAL);
	hav_store_stop(st);
	cr_assert(exists("sessions.state"));
	cr_assert_not(exists("sessions.state.tmp"));
	cr_assert_eq(hav_tstate_read(dir, "d1", back, sizeof back, &len, err, sizeof err), 0, "%s",
		     err);
	cr_assert_eq(len, sizeof blob);
	cr_assert_eq(memcmp(back, blob, len), 0);
	hav_sessions_close(ss);
	/* no close of the journal: the store's flush alone put it on disk (a kill -9 now) */
	hav_journal *k = hav_journal_open(dir, err, sizeof err);
	cr_assert(k, "%s", err);
	cr_assert_eq(hav_journal_lookup(k, "d1", today, &got), 0);
	cr_assert_eq(got.n_included, 2000u);
	hav_journal_close(k);
	hav_journal_close(j);
	ss = hav_sessions_open(dir, warn, sizeof warn);
	cr_assert_str_eq(warn, "");
	cr_assert_str_eq(hav_sessions_holder(ss, "d1", NULL), "alice");
	hav_sessions_close(ss);
}

/* While the store waits for a stalled disk, everything the publisher does with it returns:
 * kicks, tuner states, the alert, the journal's put. If any of them waited, the test would
 * hang and the timeout would fail it. What was handed over during the stall is written. */
Test(store, handing_over_never_waits_for_a_stalled_disk)
{
	/* a hang is a failure (SIGALRM), not Criterion's .timeout (boxfort leaks its request:
	 * LeakSanitizer in make asan) */
	alarm(20);
	char err[256];
	unsigned char blob[32], back[64];
	size_t len = 0;
	hav_exposure_state s = dose(1.0), got;

	hav_journal *j = hav_journal_open(dir, err, sizeof err);
	cr_assert(j, "%s", err);
	hav_store *st = hav_store_start(j, dir);
	cr_assert(st);
	cr_assert_eq(hav_journal_put(j, "d1", today, &s, 0.0), 0);
	hav_test_disk_stall(HAV_TEST_STALL_FDATASYNC | HAV_TEST_STALL_FSYNC);
	hav_store_kick(st, NULL, NULL, 0);
	hav_test_disk_until_waiting(); /* the journal's fdatasync */
	for (int i = 0; i < 100; i++) {
		s = dose(2.0 + i);
		cr_assert_eq(hav_journal_put(j, "d2", today, &s, 0.0), 0);
		hav_store_kick(st, NULL, NULL, 0);
		memset(blob, i, sizeof blob);
		cr_assert_eq(hav_store_tuner(st, "d2", blob, sizeof blob, 5.0), 0);
		cr_assert_eq(hav_store_tuner_alert(st, NULL, 0), 0);
	}
	cr_assert(hav_test_disk_waiting(), "all of it done while the disk was stalled");
	hav_test_disk_stall(0);
	hav_store_stop(st);
	cr_assert_eq(hav_tstate_read(dir, "d2", back, sizeof back, &len, err, sizeof err), 0, "%s",
		     err);
	cr_assert_eq(back[0], 99, "the newest state handed over");
	hav_journal *k = hav_journal_open(dir, err, sizeof err);
	cr_assert(k, "%s", err);
	cr_assert_eq(hav_journal_lookup(k, "d2", today, &got), 0);
	cr_assert_eq(got.n_included, 101000u, "the latest put, written by the stop's flush");
	hav_journal_close(k);
	hav_journal_close(j);
}

/* A tuner state that cannot be written (its directory is a regular file: ENOTDIR, as root
 * too): raised with its reason, retried at the kicks after its retry time, cleared once it is
 * written. */
Test(store, a_tuner_state_that_cannot_be_written_is_raised_retried_and_cleared)
{
	/* a hang is a failure (SIGALRM), not Criterion's .timeout (boxfort leaks its request:
	 * LeakSanitizer in make asan) */
	alarm(20);
	char err[256], text[128] = "", sub[96];
	unsigned char blob[16], back[64];
	size_t len = 0;

	memset(blob, 7, sizeof blob);
	/* the store's directory is a regular file for now: every write fails (ENOTDIR) */
	snprintf(sub, sizeof sub, "%s/blocker", dir);
	FILE *f = fopen(sub, "w");
	cr_assert(f);
	fclose(f);
	count_calls("/.tuner-d3.state.tmp");
	hav_store *st = hav_store_start(NULL, sub);
	cr_assert(st);
	cr_assert_eq(hav_store_tuner(st, "d3", blob, sizeof blob, 0.2), 0);
	for (int i = 0; i < 2000 && !hav_store_tuner_alert(st, NULL, 0); i++)
		usleep(5000);
	cr_assert_eq(hav_store_tuner_alert(st, text, sizeof text), 1);
	cr_expect(strstr(text, "tuner state of d3 not saved: ") && strstr(text, "blocker"), "%s",
		  text);
	/* a second of kicks every 5 ms: tried again every 0.2 s, not at every kick (at most
	 * 1 + 1/0.2 attempts whatever the pace of the kicks) nor in a loop */
	struct timespec t0, t1;
	clock_gettime(CLOCK_MONOTONIC, &t0);
	do {
		hav_store_kick(st, NULL, NULL, 0);
		usleep(5000);
		clock_gettime(CLOCK_MONOTONIC, &t1);
	} while ((double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec) < 1.0);
	int tries = counted();
	cr_expect(tries >= 2 && tries <= 7, "%d attempts in the second", tries);
	cr_expect_eq(hav_store_tuner_alert(st, NULL, 0), 1, "still failing");
	/* the way made free: a directory where the file was */
	cr_assert_eq(unlink(sub), 0);
	cr_assert_eq(mkdir(sub, 0700), 0);
	for (int i = 0; i < 2000 && hav_store_tuner_alert(st, NULL, 0); i++) {
		hav_store_kick(st, NULL, NULL, 0); /* the publisher's flush interval */
		usleep(5000);
	}
	cr_assert_eq(hav_store_tuner_alert(st, NULL, 0), 0, "cleared once written");
	hav_store_stop(st);
	cr_assert_eq(hav_tstate_read(sub, "d3", back, sizeof back, &len, err, sizeof err), 0, "%s",
		     err);
	cr_assert_eq(len, sizeof blob);
}

/* Until it is written, the newest state handed over is what a device attaching again starts
 * from (hav_store_tuner_peek): while its write waits for the disk, and a newer one handed over
 * meanwhile; once written, the file. */
Test(store, a_state_not_yet_written_is_peeked)
{
	alarm(20);
	unsigned char a[24], b[24], got[64];
	size_t len = 0;
	char err[256];

	memset(a, 0xa, sizeof a);
	memset(b, 0xb, sizeof b);
	hav_store *st = hav_store_start(NULL, dir);
	cr_assert(st);
	cr_assert_eq(hav_store_tuner_peek(st, "d4", got, sizeof got, &len), -ENOENT);
	hav_test_disk_stall(HAV_TEST_STALL_FDATASYNC | HAV_TEST_STALL_FSYNC);
	cr_assert_eq(hav_store_tuner(st, "d4", a, sizeof a, 5.0), 0);
	hav_test_disk_until_waiting(); /* its write, in fsync */
	cr_assert_eq(hav_store_tuner_peek(st, "d4", got, sizeof got, &len), 0, "being written");
	cr_assert_eq(len, sizeof a);
	cr_assert_eq(got[0], 0xa);
	cr_assert_eq(hav_store_tuner_peek(st, "d4", got, 4, &len), -ENOSPC);
	cr_assert_eq(hav_store_tuner(st, "d4", b, sizeof b, 5.0), 0);
	cr_assert_eq(hav_store_tuner_peek(st, "d4", got, sizeof got, &len), 0);
	cr_assert_eq(got[0], 0xb, "the newer one");
	hav_test_disk_stall(0);
	int i;
	for (i = 0; i < 2000 && hav_store_tuner_peek(st, "d4", got, sizeof got, &len) == 0; i++)
		usleep(5000);
	cr_assert_lt(i, 2000, "written");
	cr_assert_eq(hav_tstate_read(dir, "d4", got, sizeof got, &len, err, sizeof err), 0, "%s",
		     err);
	cr_assert_eq(got[0], 0xb);
	hav_store_stop(st);
}

static const char *holder_in_file(void)
{
	static char who[64];
	char warn[256] = "";
	hav_sessions *ss = hav_sessions_open(dir, warn, sizeof warn);
	snprintf(who, sizeof who, "%s", ss ? hav_sessions_holder(ss, "d1", NULL) : "?");
	hav_sessions_close(ss);
	return who;
}

/* A sessions image that cannot be written (a directory in the way of the temporary name) is
 * kept and written at the next kick once it can be; a newer image handed over meanwhile
 * replaces the kept one. */
Test(store, a_sessions_image_that_fails_is_kept_until_written_or_replaced)
{
	alarm(30);
	char warn[256] = "", tmp[128];
	void *img;
	size_t len;

	hav_sessions *ss = hav_sessions_open(dir, warn, sizeof warn);
	cr_assert(ss);
	snprintf(tmp, sizeof tmp, "%s.tmp", hav_sessions_path(ss));
	hav_store *st = hav_store_start(NULL, dir);
	cr_assert(st);
	count_calls("/sessions.state.tmp");
	cr_assert_eq(mkdir(tmp, 0700), 0);
	cr_assert_eq(hav_sessions_assign(ss, "d1", "alice", NULL, 0), 0);
	cr_assert_eq(hav_sessions_image(ss, &img, &len), 0);
	hav_store_kick(st, hav_sessions_path(ss), img, len);
	for (int i = 0; i < 2000 && counted() < 1; i++)
		usleep(5000);
	cr_assert_geq(counted(), 1, "tried");
	cr_assert_not(exists("sessions.state"), "not written");
	cr_assert_eq(rmdir(tmp), 0);
	hav_store_kick(st, NULL, NULL, 0); /* no new image: the kept one */
	for (int i = 0; i < 2000 && !exists("sessions.state"); i++)
		usleep(5000);
	cr_assert_str_eq(holder_in_file(), "alice");
	/* in the way again: bob's image fails, carol's replaces it, and is written */
	cr_assert_eq(mkdir(tmp, 0700), 0);
	count_calls("/sessions.state.tmp");
	cr_assert_eq(hav_sessions_assign(ss, "d1", "bob", NULL, 0), 0);
	cr_assert_eq(hav_sessions_image(ss, &img, &len), 0);
	hav_store_kick(st, hav_sessions_path(ss), img, len);
	for (int i = 0; i < 2000 && counted() < 1; i++)
		usleep(5000);
	cr_assert_eq(hav_sessions_assign(ss, "d1", "carol", NULL, 0), 0);
	cr_assert_eq(hav_sessions_image(ss, &img, &len), 0);
	hav_store_kick(st, hav_sessions_path(ss), img, len);
	cr_assert_eq(rmdir(tmp), 0);
	hav_store_kick(st, NULL, NULL, 0);
	int i;
	for (i = 0; i < 2000 && strcmp(holder_in_file(), "carol"); i++)
		usleep(5000);
	cr_assert_lt(i, 2000, "carol's image written: %s", holder_in_file());
	hav_store_stop(st);
	cr_assert_str_eq(holder_in_file(), "carol", "and not bob's after it");
	hav_sessions_close(ss);
}
