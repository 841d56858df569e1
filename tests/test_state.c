// SPDX-License-Identifier: MIT
// Tests of the latest-state block: seqlock consistency under a concurrent writer, limits.
#include <errno.h>
#include <fcntl.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <criterion/criterion.h>

#include "support/check.h"
#include "state.h"

static char dir[64];

static void setup(void)
{
	snprintf(dir, sizeof dir, "/tmp/havstate.XXXXXX");
	cr_assert(mkdtemp(dir));
}

static void teardown(void)
{
	rmdir(dir);
}

TestSuite(state, .init = setup, .fini = teardown);

static _Atomic int stop_writer;

static void *writer(void *arg)
{
	hav_state *s = arg;
	hav_state_values v;

	memset(&v, 0, sizeof v);
	snprintf(v.device_id, sizeof v.device_id, "dev-0");
	for (long k = 1; !atomic_load(&stop_writer); k++) {
		v.ahv = (double)k;
		v.a8 = 2.0 * (double)k;
		v.points = 3.0 * (double)k;
		v.exposure_time_s = 4.0 * (double)k;
		hav_state_update(s, &v);
	}
	return NULL;
}

Test(state, readers_never_see_a_torn_entry)
{
	char err[256], path[128];
	hav_state *s = hav_state_open(dir, err, sizeof err);
	pthread_t th;
	hav_state_values v;
	long ok = 0, busy = 0;

	cr_assert(s, "%s", err);
	snprintf(path, sizeof path, "%s/%s", dir, HAV_STATE_FILE);
	int fd = open(path, O_RDONLY);
	cr_assert(fd >= 0);
	const hav_state_shm *m = mmap(NULL, sizeof *m, PROT_READ, MAP_SHARED, fd, 0);
	close(fd);
	cr_assert(m != MAP_FAILED);
	cr_assert_eq(m->magic, HAV_STATE_MAGIC);
	cr_assert_eq(m->entry_size, sizeof(hav_state_entry));
	cr_assert_eq(hav_state_read(m, 0, &v), -ENOENT);
	atomic_store(&stop_writer, 0);
	pthread_create(&th, NULL, writer, s);
	time_t t_end = time(NULL) + 3;
	while (ok < 100000 && time(NULL) < t_end) {
		int rc = hav_state_read(m, 0, &v);
		if (rc == -EAGAIN || rc == -ENOENT) {
			busy++;
			continue;
		}
		cr_assert_eq(rc, 0);
		cr_assert_str_eq(v.device_id, "dev-0");
		cr_assert(v.a8 == 2.0 * v.ahv && v.points == 3.0 * v.ahv &&
			  v.exposure_time_s == 4.0 * v.ahv, "torn read: %g %g %g %g", v.ahv, v.a8,
			  v.points, v.exposure_time_s);
		ok++;
	}
	atomic_store(&stop_writer, 1);
	pthread_join(th, NULL);
	cr_assert(ok > 1000, "%ld consistent reads, %ld busy", ok, busy);
	cr_assert_eq(atomic_load(&m->n_used), 1u);
	munmap((void *)m, sizeof *m);
	hav_state_close(s);
	cr_assert_neq(access(path, F_OK), 0, "removed at close");
}

Test(state, limits_and_bad_arguments)
{
	char err[256];
	hav_state *s = hav_state_open(dir, err, sizeof err);
	hav_state_values v;

	cr_assert(s, "%s", err);
	memset(&v, 0, sizeof v);
	cr_assert_eq(hav_state_update(s, &v), -EINVAL, "empty device id");
	cr_assert_eq(hav_state_update(NULL, &v), -EINVAL);
	for (int i = 0; i < HAV_STATE_DEVICES; i++) {
		snprintf(v.device_id, sizeof v.device_id, "d%d", i);
		cr_assert_eq(hav_state_update(s, &v), 0);
	}
	snprintf(v.device_id, sizeof v.device_id, "one-too-many");
	cr_assert_eq(hav_state_update(s, &v), -ENOSPC);
	snprintf(v.device_id, sizeof v.device_id, "d7");
	v.ahv = 7.0;
	cr_assert_eq(hav_state_update(s, &v), 0, "an existing device still updates");
	cr_assert_eq(hav_state_read(hav_state_map(s), 7, &v), 0);
	HAV_CHECK_DELTA(v.ahv, 7.0, 0);
	cr_assert_eq(hav_state_read(hav_state_map(s), HAV_STATE_DEVICES, &v), -EINVAL);
	cr_assert_eq(hav_state_read(NULL, 0, &v), -EINVAL);
	cr_assert_null(hav_state_open("/nonexistent/dir", err, sizeof err));
	hav_state_close(s);
	hav_state_close(NULL);
}

Test(state, a_fifo_or_link_at_the_temporary_name_is_replaced_not_opened)
{
	/* a hang is a failure (SIGALRM), in seconds not at the binary's limit: not Criterion's
	 * .timeout, whose request boxfort leaks (LeakSanitizer in make asan, tests/run.sh) */
	alarm(10);
	char err[256], tmp[128], target[128], path[128];
	hav_state *s;
	FILE *f;

	/* a FIFO at the temporary's name: an open(2) of it would block havd's start */
	snprintf(tmp, sizeof tmp, "%s/%s.tmp", dir, HAV_STATE_FILE);
	cr_assert_eq(mkfifo(tmp, 0644), 0);
	s = hav_state_open(dir, err, sizeof err);
	cr_assert(s, "%s", err);
	hav_state_close(s);
	/* a link there to another file: that file is neither truncated nor written */
	snprintf(target, sizeof target, "%s/victim", dir);
	f = fopen(target, "w");
	cr_assert(f);
	fputs("keep", f);
	fclose(f);
	unlink(tmp);
	cr_assert_eq(symlink(target, tmp), 0);
	s = hav_state_open(dir, err, sizeof err);
	cr_assert(s, "%s", err);
	struct stat st;
	cr_assert_eq(stat(target, &st), 0);
	cr_expect_eq(st.st_size, 4, "the link's target is untouched");
	snprintf(path, sizeof path, "%s/%s", dir, HAV_STATE_FILE);
	cr_assert_eq(lstat(path, &st), 0);
	cr_expect(S_ISREG(st.st_mode), "the state block is a regular file of its own");
	hav_state_close(s);
	unlink(target);
}
