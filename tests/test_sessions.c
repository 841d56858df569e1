// SPDX-License-Identifier: MIT
// Operator sessions: who holds a device, partials per (device, operator, day), the state file
// and what a hostile one gets.
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <criterion/criterion.h>

#include "crc32.h"
#include "sessions.h"

static char dir[64];

static void mkdir_tmp(void)
{
	snprintf(dir, sizeof dir, "/tmp/hav_sess_XXXXXX");
	cr_assert(mkdtemp(dir));
}

static void rm_tmp(void)
{
	char cmd[128];
	snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
	cr_assert_eq(system(cmd), 0);
}

TestSuite(sessions, .init = mkdir_tmp, .fini = rm_tmp);

static const double ahw[3] = {1.0, 2.0, 2.0}; /* a_hv 3 m/s^2 */

static hav_session *find(hav_sessions *s, const char *dev, const char *op)
{
	for (size_t i = 0; i < hav_sessions_count(s); i++) {
		hav_session *e = hav_sessions_at(s, i);
		if (!strcmp(e->device_id, dev) && !strcmp(e->operator_id, op))
			return e;
	}
	return NULL;
}

/* Command over producer over nobody, and release gives the producer's back. */
Test(sessions, holder_precedence)
{
	hav_sessions *s = hav_sessions_open(NULL, NULL, 0);
	cr_assert_str_eq(hav_sessions_holder(s, "d1", NULL), "unassigned");
	cr_assert_str_eq(hav_sessions_holder(s, "d1", ""), "unassigned");
	cr_assert_str_eq(hav_sessions_holder(s, "d1", "alice"), "alice");
	cr_assert_eq(hav_sessions_assign(s, "d1", "bob", NULL, 0), 0);
	cr_assert_str_eq(hav_sessions_holder(s, "d1", "alice"), "bob");
	cr_assert_str_eq(hav_sessions_holder(s, "d2", "alice"), "alice");
	cr_assert_eq(hav_sessions_release(s, "d1"), 0);
	cr_assert_str_eq(hav_sessions_holder(s, "d1", "alice"), "alice");
	cr_assert_eq(hav_sessions_release(s, "d1"), -ENOENT);
	/* a producer naming the reserved id or a bad one holds nothing */
	cr_assert_str_eq(hav_sessions_holder(s, "d1", "unassigned"), "unassigned");
	cr_assert_str_eq(hav_sessions_holder(s, "d1", "a b"), "unassigned");
	cr_assert_eq(hav_sessions_assign(s, "d1", "unassigned", NULL, 0), -EINVAL);
	cr_assert_eq(hav_sessions_assign(s, "d1", "x\ny", NULL, 0), -EINVAL);
	cr_assert_eq(hav_sessions_assign(s, "*", "bob", NULL, 0), -EINVAL);
	/* a full table: the oldest assignment of a device never measured gives way (a flood
	 * of made-up devices must not lock the tools out), one with a session never */
	cr_assert_not_null(hav_sessions_add(s, "t0", NULL, 20261224, ahw, 1.0, 1, 0, 0, 0.0, NULL));
	cr_assert_eq(hav_sessions_assign(s, "t0", "bob", NULL, 0), 0);
	for (int i = 1; i < HAV_SESSIONS_HOLDERS; i++) {
		char d[16];
		snprintf(d, sizeof d, "t%d", i);
		cr_assert_eq(hav_sessions_assign(s, d, "bob", NULL, 0), 0);
	}
	char gone[64];
	cr_assert_eq(hav_sessions_assign(s, "one-more", "bob", gone, sizeof gone), 0);
	cr_assert_str_eq(gone, "t1", "the oldest never measured: not t0, which streamed");
	cr_assert_str_eq(hav_sessions_holder(s, "t0", NULL), "bob");
	cr_assert_str_eq(hav_sessions_holder(s, "t1", NULL), "unassigned");
	cr_assert_str_eq(hav_sessions_holder(s, "one-more", NULL), "bob");
	cr_assert_eq(hav_sessions_release(s, "t5"), 0);
	cr_assert_eq(hav_sessions_assign(s, "t5", "carol", gone, sizeof gone), 0);
	cr_assert_str_eq(gone, "", "room after a release: nothing dropped");
	cr_assert_eq(hav_sessions_assign(s, "again", "bob", gone, sizeof gone), 0);
	cr_assert_str_eq(gone, "t2", "the order kept across a release");
	hav_sessions_close(s);
	/* every device measured: refused */
	s = hav_sessions_open(NULL, NULL, 0);
	for (int i = 0; i < HAV_SESSIONS_HOLDERS; i++) {
		char d[16];
		snprintf(d, sizeof d, "m%d", i);
		cr_assert_not_null(hav_sessions_add(s, d, NULL, 20261224, ahw, 1.0, 1, 0, 0, 0.0, NULL));
		cr_assert_eq(hav_sessions_assign(s, d, "bob", NULL, 0), 0);
	}
	cr_assert_eq(hav_sessions_assign(s, "one-more", "bob", gone, sizeof gone), -ENOSPC);
	hav_sessions_close(s);
}

/* Spans go to the holder's partial; a change of hands makes the earlier one inactive; the
 * energy sums are exact for equal spans (ISO 5349-1 eq. 2 on the partial). */
Test(sessions, spans_follow_the_holder)
{
	hav_sessions *s = hav_sessions_open(NULL, NULL, 0);
	for (int i = 0; i < 100; i++)
		cr_assert(hav_sessions_add(s, "d1", "alice", 20261223, ahw, 0.1, 1, 0, HAV_PMODE_TRACKING, 3.0, NULL));
	cr_assert_eq(hav_sessions_assign(s, "d1", "bob", NULL, 0), 0);
	for (int i = 0; i < 50; i++)
		cr_assert(hav_sessions_add(s, "d1", "alice", 20261223, ahw, 0.1, 1, 0, HAV_PMODE_TRACKING, 3.0, NULL));
	/* an idle span and an excluded one */
	cr_assert(hav_sessions_add(s, "d1", "alice", 20261223, ahw, 0.1, 0, 0, HAV_PMODE_TRACKING, 3.0, NULL));
	cr_assert(hav_sessions_add(s, "d1", "alice", 20261223, ahw, 0.1, 1, 2u, HAV_PMODE_TRACKING, 3.0, NULL));
	hav_session *a = find(s, "d1", "alice"), *b = find(s, "d1", "bob");
	cr_assert(a && b);
	cr_assert_eq(a->active, 0);
	cr_assert_eq(b->active, 1);
	hav_partial_result ra, rb;
	hav_partial_get(&a->p, &ra);
	hav_partial_get(&b->p, &rb);
	cr_assert_float_eq(ra.trigger_s, 10.0, 1e-9);
	cr_assert_float_eq(rb.trigger_s, 5.0, 1e-9);
	cr_assert_float_eq(ra.ahv, 3.0, 1e-12);
	cr_assert_float_eq(rb.excluded_s, 0.1, 1e-12);
	cr_assert_float_eq(b->p.idle_s, 0.1, 1e-12);
	/* A_i(8) = 3 sqrt(T / 8 h) */
	cr_assert_float_eq(ra.a8, 3.0 * sqrt(10.0 / 28800.0), 1e-12);
	cr_assert_float_eq(rb.a8, 3.0 * sqrt(5.0 / 28800.0), 1e-12);
	cr_assert_eq(hav_sessions_idle(s, "d1"), 1);
	cr_assert_eq(b->active, 0);
	/* a bad span is refused and counts nowhere */
	const double bad[3] = {NAN, 0, 0};
	errno = 0;
	cr_assert_null(hav_sessions_add(s, "d1", NULL, 20261223, bad, 0.1, 1, 0, HAV_PMODE_TRACKING, 3.0, NULL));
	cr_assert_eq(errno, EINVAL);
	cr_assert_null(hav_sessions_add(s, "d1", NULL, 20261399, ahw, 0.1, 1, 0, HAV_PMODE_TRACKING, 3.0, NULL));
	cr_assert_float_eq(b->p.trigger_s, 5.0, 1e-9);
	hav_sessions_close(s);
}

/* Rollover keeps only today's; a reset drops today's of the device named. */
Test(sessions, prune_and_reset)
{
	hav_sessions *s = hav_sessions_open(NULL, NULL, 0);
	cr_assert(hav_sessions_add(s, "d1", "alice", 20261222, ahw, 1, 1, 0, HAV_PMODE_TRACKING, 3, NULL));
	cr_assert(hav_sessions_add(s, "d1", "alice", 20261223, ahw, 1, 1, 0, HAV_PMODE_TRACKING, 3, NULL));
	cr_assert(hav_sessions_add(s, "d2", "bob", 20261223, ahw, 1, 1, 0, HAV_PMODE_TRACKING, 3, NULL));
	cr_assert_eq(hav_sessions_prune(s, 20261223), 1);
	cr_assert_eq(hav_sessions_count(s), 2u);
	cr_assert_eq(hav_sessions_reset(s, "d2", 20261223), 1);
	cr_assert_eq(hav_sessions_count(s), 1u);
	cr_assert_str_eq(hav_sessions_at(s, 0)->device_id, "d1");
	hav_sessions_close(s);
}

/* What was flushed comes back exactly, assignments included; what was not flushed is lost
 * (a kill between flushes), never half-read. */
Test(sessions, restore_exactly)
{
	char warn[256];
	hav_sessions *s = hav_sessions_open(dir, warn, sizeof warn);
	cr_assert_str_eq(warn, "");
	for (int i = 0; i < 1000; i++)
		cr_assert(hav_sessions_add(s, "d1", "alice", 20261223, ahw, 0.1 + 1e-4 * i, 1,
					   i % 7 == 0 ? 1u : 0u, HAV_PMODE_TRACKING, 3.0, NULL));
	const hav_session_instr chain = {.calib_time_s = 1798000000, .calib_deviation_pct = -2.5,
					 .sensor_model = "PCB 356A45", .sensitivity_mv = {1.04f, 1.02f, 0.98f},
					 .mounting = HAV_SHM_MOUNT_ADAPTOR};
	cr_assert(hav_sessions_add(s, "d1", "alice", 20261223, ahw, 0.1, 1, 0, HAV_PMODE_HOLD, 3.0,
				   &chain));
	/* NULL: the chain stays what it was */
	cr_assert(hav_sessions_add(s, "d1", "alice", 20261223, ahw, 0.1, 1, 0, HAV_PMODE_HOLD, 3.0,
				   NULL));
	cr_assert_eq(hav_sessions_assign(s, "d9", "carol", NULL, 0), 0);
	cr_assert_eq(hav_sessions_flush(s), 0);
	hav_partial saved = find(s, "d1", "alice")->p;
	cr_assert(hav_sessions_add(s, "d1", "alice", 20261223, ahw, 5, 1, 0, HAV_PMODE_TRACKING, 3.0, NULL)); /* lost */
	hav_sessions_close(s);

	s = hav_sessions_open(dir, warn, sizeof warn);
	cr_assert_str_eq(warn, "");
	hav_session *e = find(s, "d1", "alice");
	cr_assert(e);
	cr_assert_eq(memcmp(&e->p, &saved, sizeof saved), 0, "bit-exact restore");
	cr_assert_eq(memcmp(&e->instr, &chain, sizeof chain), 0, "the instrument chain restored");
	cr_assert_eq(e->dirty, 1, "published again after a restart");
	cr_assert_str_eq(hav_sessions_holder(s, "d9", "dave"), "carol");
	hav_sessions_close(s);
}

static void write_file(const char *name, const void *p, size_t n)
{
	char path[128];
	snprintf(path, sizeof path, "%s/%s", dir, name);
	int fd = open(path, O_WRONLY | O_CREAT | O_TRUNC, 0600);
	cr_assert(fd >= 0);
	cr_assert_eq(write(fd, p, n), (ssize_t)n);
	close(fd);
}

static void read_file(char *buf, size_t *n)
{
	char path[128];
	snprintf(path, sizeof path, "%s/sessions.state", dir);
	int fd = open(path, O_RDONLY);
	cr_assert(fd >= 0);
	ssize_t r = read(fd, buf, *n);
	cr_assert(r > 0);
	*n = (size_t)r;
	close(fd);
}

static int exists(const char *name)
{
	char path[128];
	struct stat st;
	snprintf(path, sizeof path, "%s/%s", dir, name);
	return lstat(path, &st) == 0;
}

/* A file that is torn, altered (CRC), forged with a good CRC but impossible values, or not a
 * regular file is set aside with a warning and the table starts empty, never trusted. */
Test(sessions, hostile_files_refused)
{
	char warn[256], good[8192], bad[8192];
	size_t n = sizeof good;
	hav_sessions *s = hav_sessions_open(dir, warn, sizeof warn);
	cr_assert(hav_sessions_add(s, "d1", "alice", 20261223, ahw, 1, 1, 0, HAV_PMODE_TRACKING, 3.0, NULL));
	cr_assert_eq(hav_sessions_flush(s), 0);
	hav_sessions_close(s);
	read_file(good, &n);

	/* torn: the last record cut */
	write_file("sessions.state", good, n - 10);
	s = hav_sessions_open(dir, warn, sizeof warn);
	cr_assert(strstr(warn, "counts do not match"), "%s", warn);
	cr_assert(strstr(warn, "set aside as sessions.state.bad"), "%s", warn);
	cr_assert_eq(hav_sessions_count(s), 0u);
	cr_assert(exists("sessions.state.bad"));
	hav_sessions_close(s);

	/* one bit flipped in a value */
	memcpy(bad, good, n);
	bad[n - 20] ^= 0x10;
	write_file("sessions.state", bad, n);
	s = hav_sessions_open(dir, warn, sizeof warn);
	cr_assert(strstr(warn, "CRC mismatch"), "%s", warn);
	cr_assert_eq(hav_sessions_count(s), 0u);
	hav_sessions_close(s);

	/* a negative trigger time with its CRC recomputed: the plausibility check refuses it.
	 * The record follows the 32-byte header: ids (128), day, active (8), run_ahv (8), then
	 * the partial, whose trigger_s follows energy[3] and energy_c[3]. */
	memcpy(bad, good, n);
	double neg = -5.0;
	memcpy(bad + 32 + 128 + 8 + 8 + 6 * sizeof(double), &neg, sizeof neg);
	uint32_t crc = hav_crc32(bad + 32, n - 32);
	memcpy(bad + 8 + 4 * 4, &crc, sizeof crc);
	write_file("sessions.state", bad, n);
	s = hav_sessions_open(dir, warn, sizeof warn);
	cr_assert(strstr(warn, "record 1 is not plausible"), "%s", warn);
	cr_assert_eq(hav_sessions_count(s), 0u);
	hav_sessions_close(s);

	/* the record's instrument chain (its last bytes) forged, CRC recomputed: a sensor model
	 * that would forge a log line, a NaN sensitivity, a deviation without a check */
	uint32_t rsize;
	memcpy(&rsize, good + 20, 4);
	const size_t ci = 32 + rsize - sizeof(hav_session_instr);
	for (int k = 0; k < 3; k++) {
		memcpy(bad, good, n);
		hav_session_instr c;
		memcpy(&c, bad + ci, sizeof c);
		if (k == 0)
			snprintf(c.sensor_model, sizeof c.sensor_model, "x\nhavd: forged");
		else if (k == 1)
			c.sensitivity_mv[1] = NAN;
		else
			c.calib_deviation_pct = 3.0; /* calib_time_s 0 */
		memcpy(bad + ci, &c, sizeof c);
		crc = hav_crc32(bad + 32, n - 32);
		memcpy(bad + 8 + 4 * 4, &crc, sizeof crc);
		write_file("sessions.state", bad, n);
		s = hav_sessions_open(dir, warn, sizeof warn);
		cr_assert(strstr(warn, "record 1 is not plausible"), "chain %d: %s", k, warn);
		cr_assert_eq(hav_sessions_count(s), 0u);
		hav_sessions_close(s);
	}

	/* a FIFO planted in its place: not opened for long, refused, the daemon not hung */
	char path[128];
	snprintf(path, sizeof path, "%s/sessions.state", dir);
	unlink(path);
	cr_assert_eq(mkfifo(path, 0600), 0);
	s = hav_sessions_open(dir, warn, sizeof warn);
	cr_assert(strstr(warn, "not a regular file"), "%s", warn);
	hav_sessions_close(s);

	/* a symbolic link to another file: not followed */
	unlink(path);
	char target[128];
	snprintf(target, sizeof target, "%s/elsewhere", dir);
	write_file("elsewhere", good, n);
	cr_assert_eq(symlink(target, path), 0);
	s = hav_sessions_open(dir, warn, sizeof warn);
	cr_assert(strstr(warn, "sessions.state: a symbolic link, not a regular file"), "%s", warn);
	cr_assert_eq(hav_sessions_count(s), 0u);
	/* and a flush replaces the link, never writes through it */
	cr_assert(hav_sessions_add(s, "d2", "bob", 20261223, ahw, 1, 1, 0, HAV_PMODE_TRACKING, 3.0, NULL));
	cr_assert_eq(hav_sessions_flush(s), 0);
	struct stat st;
	cr_assert_eq(lstat(path, &st), 0);
	cr_assert(S_ISREG(st.st_mode));
	char again[8192];
	size_t m = sizeof again;
	snprintf(path, sizeof path, "%s/elsewhere", dir);
	int fd = open(path, O_RDONLY);
	cr_assert_eq(read(fd, again, m), (ssize_t)n);
	close(fd);
	cr_assert_eq(memcmp(again, good, n), 0, "the link's target is untouched");
	hav_sessions_close(s);
}

/* A version-1 file (written before the partials kept their modes' times: records 72 bytes
 * shorter, the partial's mode_s missing) is read, its partials whole and their modes zero;
 * the next flush writes version 2. A version-1 header over version-2 records is refused. */
Test(sessions, version_1_file_is_read)
{
	char warn[256], v2[8192], v1[8192];
	size_t n = sizeof v2;
	/* version 1 ends before mode_s and the record's instrument chain */
	const size_t head = 32, tail = HAV_PMODE_COUNT * sizeof(double) + sizeof(hav_session_instr);
	const hav_session_instr chain = {.calib_time_s = 1798000000, .calib_deviation_pct = 1.5,
					 .sensor_model = "PCB 356A45", .sensitivity_mv = {1, 1, 1},
					 .mounting = HAV_SHM_MOUNT_STUD};
	hav_sessions *s = hav_sessions_open(dir, warn, sizeof warn);
	for (int i = 0; i < 100; i++)
		cr_assert(hav_sessions_add(s, "d1", "alice", 20261223, ahw, 0.1, 1, 0,
					   HAV_PMODE_TRACKING, 3.0, &chain));
	cr_assert(hav_sessions_add(s, "d2", "bob", 20261223, ahw, 2, 1, 0, HAV_PMODE_HOLD, 3.0, NULL));
	cr_assert_eq(hav_sessions_assign(s, "d9", "carol", NULL, 0), 0);
	hav_partial a = find(s, "d1", "alice")->p, b = find(s, "d2", "bob")->p;
	cr_assert_eq(hav_sessions_flush(s), 0);
	hav_sessions_close(s);
	read_file(v2, &n);
	uint32_t rsize, nrec, nhold;
	memcpy(&nrec, v2 + 12, 4);
	memcpy(&nhold, v2 + 16, 4);
	memcpy(&rsize, v2 + 20, 4);
	cr_assert_eq(nrec, 2u);
	cr_assert_eq(nhold, 1u);
	/* version 1: each record without the partial's last member, the holders as they are */
	size_t o = head;
	memcpy(v1, v2, head);
	for (uint32_t i = 0; i < nrec; i++, o += rsize - tail)
		memcpy(v1 + o, v2 + head + i * rsize, rsize - tail);
	memcpy(v1 + o, v2 + head + nrec * rsize, n - head - nrec * rsize);
	size_t n1 = o + (n - head - nrec * rsize);
	uint32_t one = 1, r1 = rsize - (uint32_t)tail, crc = hav_crc32(v1 + head, n1 - head);
	memcpy(v1 + 8, &one, 4);
	memcpy(v1 + 20, &r1, 4);
	memcpy(v1 + 24, &crc, 4);
	write_file("sessions.state", v1, n1);

	s = hav_sessions_open(dir, warn, sizeof warn);
	cr_assert_str_eq(warn, "");
	cr_assert_eq(hav_sessions_count(s), 2u);
	hav_partial ra = find(s, "d1", "alice")->p, rb = find(s, "d2", "bob")->p;
	cr_assert_eq(memcmp(&ra, &a, offsetof(hav_partial, mode_s)), 0, "the partial whole");
	cr_assert_eq(memcmp(&rb, &b, offsetof(hav_partial, mode_s)), 0);
	for (int m = 0; m < HAV_PMODE_COUNT; m++)
		cr_assert(ra.mode_s[m] == 0 && rb.mode_s[m] == 0, "no mode times in version 1");
	const hav_session_instr *ci = &find(s, "d1", "alice")->instr;
	cr_assert(ci->calib_time_s == 0 && isnan(ci->calib_deviation_pct) && !ci->sensor_model[0] &&
		  ci->mounting == 0, "no instrument chain in version 1");
	cr_assert_str_eq(hav_sessions_holder(s, "d9", NULL), "carol");
	/* a span now counts in its mode; the next snapshot is version 2 */
	cr_assert(hav_sessions_add(s, "d1", "alice", 20261223, ahw, 1, 1, 0, HAV_PMODE_HOLD, 3.0, NULL));
	cr_assert_eq(hav_sessions_flush(s), 0);
	hav_sessions_close(s);
	n = sizeof v2;
	read_file(v2, &n);
	uint32_t ver;
	memcpy(&ver, v2 + 8, 4);
	cr_assert_eq(ver, 2u);

	/* version 1 claimed over records of version 2's size: refused, set aside */
	memcpy(v2 + 8, &one, 4);
	write_file("sessions.state", v2, n);
	s = hav_sessions_open(dir, warn, sizeof warn);
	cr_assert(strstr(warn, "bad magic, version or record size"), "%s", warn);
	cr_assert_eq(hav_sessions_count(s), 0u);
	hav_sessions_close(s);
}
