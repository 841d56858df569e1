// SPDX-License-Identifier: MIT
// Tests of the shared-memory ingest: producer library (lib/producer.c) against havd's consumer.
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <poll.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <grp.h>
#include <time.h>
#include <unistd.h>

#include <criterion/criterion.h>

#include "support/alloc_count.h"
#include "support/check.h"
#include <havtune/ids.h>
#include <havtune/producer.h>
#include "ingest.h"

struct server {
	char dir[64];
	char path[128];
	int lfd;
	pthread_t th;
	hav_ingest_stream s;
	int rc;
	char err[256];
	int refuse; /* answer with this status instead */
};

static void *server_main(void *arg)
{
	struct server *sv = arg;
	struct pollfd p = {.fd = sv->lfd, .events = POLLIN};
	int conn;

	poll(&p, 1, 3000);
	conn = accept4(sv->lfd, NULL, NULL, SOCK_CLOEXEC);
	if (conn < 0) {
		sv->rc = -errno;
		return NULL;
	}
	/* attach never waits: poll for the hello as havd's main loop does */
	p = (struct pollfd){.fd = conn, .events = POLLIN};
	poll(&p, 1, 3000);
	sv->rc = hav_ingest_attach(conn, &sv->s, sv->err, sizeof sv->err);
	if (sv->rc == 0 && sv->refuse)
		sv->rc = sv->refuse;
	if (sv->rc == 0)
		hav_ingest_doorbell(&sv->s, 100);
	hav_ingest_reply(conn, sv->rc, 0, sv->rc ? sv->err : "attached", sv->rc ? -1 : sv->s.doorbell);
	if (sv->rc < 0) {
		if (sv->s.map)
			hav_ingest_close(&sv->s);
		else
			close(conn);
	}
	return NULL;
}

static void server_start(struct server *sv)
{
	memset(sv, 0, sizeof *sv);
	snprintf(sv->dir, sizeof sv->dir, "/tmp/havshm.XXXXXX");
	cr_assert(mkdtemp(sv->dir));
	snprintf(sv->path, sizeof sv->path, "%s/producer.sock", sv->dir);
	sv->lfd = hav_ingest_listen(sv->path, 0660, sv->err, sizeof sv->err);
	cr_assert(sv->lfd >= 0, "%s", sv->err);
	pthread_create(&sv->th, NULL, server_main, sv);
}

static void server_stop(struct server *sv)
{
	if (sv->s.map)
		hav_ingest_close(&sv->s);
	close(sv->lfd);
	unlink(sv->path);
	rmdir(sv->dir);
}

static hav_producer *attach(struct server *sv, const char *dev, uint32_t cap, unsigned present)
{
	hav_producer_config c;
	char err[256];
	hav_producer *p;

	hav_producer_config_default(&c, dev, 10000.0);
	c.socket_path = sv->path;
	c.capacity = cap;
	c.present = present;
	c.range = 500.0;
	p = hav_producer_attach(&c, err, sizeof err);
	pthread_join(sv->th, NULL);
	if (!p)
		cr_log_info("attach: %s", err);
	return p;
}

static void frames_fill(float *f, size_t n, float base)
{
	for (size_t k = 0; k < n; k++)
		for (size_t c = 0; c < 6; c++)
			f[6 * k + c] = base + (float)k + 0.125f * (float)c;
}

Test(shm, roundtrip_values_and_geometry)
{
	struct server sv;
	float in[600], out[600];
	hav_producer *p;

	server_start(&sv);
	p = attach(&sv, "dev-A", 256, 0x3f);
	cr_assert(p);
	cr_assert_eq(sv.rc, 0, "%s", sv.err);
	cr_assert_str_eq(sv.s.g.device_id, "dev-A");
	HAV_CHECK_DELTA(sv.s.g.fs_hz, 10000.0, 0);
	HAV_CHECK_DELTA(sv.s.g.range, 500.0, 0);
	cr_assert_eq(sv.s.g.capacity, 256u);
	frames_fill(in, 100, 1.0f);
	cr_assert_eq(hav_producer_write(p, in, NULL, 100, 0), 100);
	cr_assert_eq(hav_ingest_pending(&sv.s), 100u);
	cr_assert_eq(hav_ingest_read(&sv.s, out, 100), 100);
	cr_assert_eq(memcmp(in, out, sizeof(float) * 600), 0);
	cr_assert_eq(hav_producer_pending(p), 0u);
	cr_assert_eq(hav_ingest_read(&sv.s, out, 100), 0);
	cr_assert_eq(hav_producer_drain(p, 1.0), 0);
	cr_assert_eq(hav_ingest_check(&sv.s), 0);
	cr_assert_eq(hav_producer_detach(p), 0);
	usleep(10000);
	cr_assert_eq(hav_ingest_check(&sv.s), 1, "goodbye seen as a clean detach");
	server_stop(&sv);
}

Test(shm, full_ring_drops_and_counts_never_blocks)
{
	struct server sv;
	static float in[6 * 1000], out[6 * 1000];
	hav_producer *p;

	server_start(&sv);
	p = attach(&sv, "dev-B", 256, 0x3f);
	cr_assert(p);
	frames_fill(in, 1000, 0.0f);
	cr_assert_eq(hav_producer_write(p, in, NULL, 1000, 0), 256);
	cr_assert_eq(hav_producer_dropped(p), 744u);
	cr_assert_eq(hav_ingest_dropped(&sv.s), 744u);
	cr_assert_eq(hav_producer_write(p, in, NULL, 10, 0), 0);
	cr_assert_eq(hav_ingest_read(&sv.s, out, 1000), 256);
	cr_assert_eq(hav_producer_write(p, in, NULL, 10, 0), 10);
	cr_assert_eq(hav_ingest_read(&sv.s, out, 1000), 10);
	/* Indices run past the capacity many times. */
	for (int r = 0; r < 50; r++) {
		cr_assert_eq(hav_producer_write(p, in, NULL, 200, 0), 200);
		cr_assert_eq(hav_ingest_read(&sv.s, out, 1000), 200);
		cr_assert_eq(out[6 * 199], in[6 * 199]);
	}
	hav_producer_detach(p);
	server_stop(&sv);
}

Test(shm, nonfinite_out_of_range_fault_and_absent)
{
	struct server sv;
	float in[6 * 4], out[6 * 4];
	hav_producer *p;

	server_start(&sv);
	p = attach(&sv, "dev-C", 256, 0x07);
	cr_assert(p);
	frames_fill(in, 4, 1.0f);
	in[0] = NAN;
	in[6 + 1] = INFINITY;
	in[12 + 2] = 2e6f;
	cr_assert_eq(hav_producer_write(p, in, NULL, 3, 0), 3);
	cr_assert_eq(hav_producer_write(p, in + 18, NULL, 1, HAV_SHM_FRAME_FAULT), 1);
	cr_assert_eq(hav_ingest_read(&sv.s, out, 4), 4);
	cr_assert(isnan(out[0]) && isnan(out[7]) && isnan(out[14]));
	cr_assert(isnan(out[18]) && isnan(out[19]) && isnan(out[20]), "fault frame is NaN");
	cr_assert_eq(out[1], in[1]);
	cr_assert_eq(out[3], 0.0f, "absent slot reads 0");
	cr_assert_eq(sv.s.nonfinite, 6u);
	/* three frames with one bad sample each and one FAULT frame of three channels: four bad
	 * frames (the status's bad_frames), not six */
	cr_assert_eq(sv.s.bad_frames, 4u);
	hav_producer_detach(p);
	server_stop(&sv);
}

Test(shm, wild_write_index_is_a_fault)
{
	struct server sv;
	float out[6 * 16];
	hav_producer *p;
	hav_shm_prod *pr;

	server_start(&sv);
	p = attach(&sv, "dev-D", 256, 0x3f);
	cr_assert(p);
	pr = (hav_shm_prod *)((char *)hav_producer_shm(p, NULL) + HAV_SHM_PROD_OFFSET);
	atomic_store(&pr->write_idx, UINT64_C(1) << 60);
	cr_assert_eq(hav_ingest_pending(&sv.s), 0u);
	cr_assert_eq(hav_ingest_read(&sv.s, out, 16), -EPROTO);
	cr_assert_eq(sv.s.fault, HAV_INGEST_BAD_INDEX);
	hav_producer_detach(p);
	server_stop(&sv);
}

Test(shm, bad_sequence_is_a_fault_after_the_good_frames)
{
	struct server sv;
	float in[6 * 8], out[6 * 8];
	hav_producer *p;
	hav_shm_frame *ring;

	server_start(&sv);
	p = attach(&sv, "dev-E", 256, 0x3f);
	cr_assert(p);
	frames_fill(in, 8, 0.0f);
	cr_assert_eq(hav_producer_write(p, in, NULL, 8, 0), 8);
	ring = (hav_shm_frame *)((char *)hav_producer_shm(p, NULL) + HAV_SHM_RING_OFFSET);
	ring[5].seq = 999;
	cr_assert_eq(hav_ingest_read(&sv.s, out, 8), -EPROTO);
	cr_assert_eq(sv.s.fault, HAV_INGEST_BAD_SEQ);
	cr_assert_eq(sv.s.fault_at, 5u);
	cr_assert_eq(sv.s.frames, 5u, "frames before the bad one were taken");
	hav_producer_detach(p);
	server_stop(&sv);
}

Test(shm, doorbell_rings_at_span_ends_only)
{
	struct server sv;
	float in[6 * 250], out[6 * 250];
	hav_producer *p;
	uint64_t v = 0;

	server_start(&sv);
	p = attach(&sv, "dev-J", 1024, 0x3f);
	cr_assert(p);
	cr_assert(sv.s.doorbell >= 0);
	frames_fill(in, 250, 0.0f);
	cr_assert_eq(hav_producer_write(p, in, NULL, 99, 0), 99);
	cr_assert_eq(read(sv.s.doorbell, &v, sizeof v), -1, "no span complete yet");
	cr_assert_eq(hav_producer_write(p, in, NULL, 1, 0), 1);
	cr_assert_eq(read(sv.s.doorbell, &v, sizeof v), (ssize_t)sizeof v);
	cr_assert_eq(v, 1u);
	cr_assert_eq(hav_ingest_read(&sv.s, out, 250), 100);
	cr_assert_eq(hav_producer_write(p, in, NULL, 250, 0), 250); /* crosses 200 (and 300) */
	cr_assert_eq(read(sv.s.doorbell, &v, sizeof v), (ssize_t)sizeof v);
	cr_assert_eq(hav_ingest_read(&sv.s, out, 250), 250);
	cr_assert_eq(read(sv.s.doorbell, &v, sizeof v), -1);
	hav_producer_detach(p);
	server_stop(&sv);
}

Test(shm, read_allocates_nothing)
{
	struct server sv;
	static float in[6 * 200], out[6 * 200];
	hav_producer *p;
	long a0;

	server_start(&sv);
	p = attach(&sv, "dev-F", 256, 0x3f);
	cr_assert(p);
	frames_fill(in, 200, 0.0f);
	a0 = hav_test_alloc_count();
	for (int r = 0; r < 100; r++) {
		hav_producer_write(p, in, NULL, 200, 0);
		hav_ingest_read(&sv.s, out, 200);
	}
	cr_assert_eq(hav_test_alloc_count(), a0, "write/read must not allocate");
	hav_producer_detach(p);
	server_stop(&sv);
}

Test(shm, crash_without_goodbye_is_detected)
{
	struct server sv;
	hav_producer *p;
	pid_t child;
	int st;

	server_start(&sv);
	child = fork();
	if (child == 0) {
		hav_producer_config c;
		char err[256];
		hav_producer_config_default(&c, "dev-G", 10000.0);
		c.socket_path = sv.path;
		p = hav_producer_attach(&c, err, sizeof err);
		_exit(p ? 0 : 1); /* no detach: a crash */
	}
	pthread_join(sv.th, NULL);
	waitpid(child, &st, 0);
	cr_assert_eq(sv.rc, 0, "%s", sv.err);
	cr_assert_eq(hav_ingest_check(&sv.s), -EPIPE);
	server_stop(&sv);
}

Test(shm, daemon_gone_is_seen_by_the_producer)
{
	struct server sv;
	float in[6] = {0};
	hav_producer *p;

	server_start(&sv);
	p = attach(&sv, "dev-H", 256, 0x3f);
	cr_assert(p);
	cr_assert_eq(hav_producer_alive(p), 1);
	hav_ingest_close(&sv.s);
	cr_assert_eq(hav_producer_alive(p), 0);
	cr_assert_eq(hav_producer_write(p, in, NULL, 1, 0), -EPIPE);
	hav_producer_detach(p);
	server_stop(&sv);
}

Test(shm, refusal_reaches_the_producer)
{
	struct server sv;
	hav_producer *p;

	server_start(&sv);
	sv.refuse = -EBUSY;
	p = attach(&sv, "dev-I", 256, 0x3f);
	cr_assert_null(p);
	cr_assert_eq(errno, EBUSY);
	server_stop(&sv);
}

static int raw_hello(const char *path, int memfd, uint64_t size, hav_shm_reply *rep)
{
	struct sockaddr_un sa = {.sun_family = AF_UNIX};
	hav_shm_hello h = {.magic = (uint32_t)HAV_SHM_MAGIC, .type = HAV_SHM_MSG_HELLO,
			   .version = HAV_SHM_VERSION, .size = size};
	union { char buf[CMSG_SPACE(sizeof(int))]; struct cmsghdr a; } u;
	struct iovec iov = {.iov_base = &h, .iov_len = sizeof h};
	struct msghdr m = {.msg_iov = &iov, .msg_iovlen = 1};
	int fd = socket(AF_UNIX, SOCK_SEQPACKET, 0);

	snprintf(sa.sun_path, sizeof sa.sun_path, "%.100s", path);
	if (connect(fd, (struct sockaddr *)&sa, sizeof sa) < 0)
		return -errno;
	if (memfd >= 0) {
		memset(u.buf, 0, sizeof u.buf);
		m.msg_control = u.buf;
		m.msg_controllen = sizeof u.buf;
		struct cmsghdr *cm = CMSG_FIRSTHDR(&m);
		cm->cmsg_level = SOL_SOCKET;
		cm->cmsg_type = SCM_RIGHTS;
		cm->cmsg_len = CMSG_LEN(sizeof(int));
		memcpy(CMSG_DATA(cm), &memfd, sizeof(int));
	}
	sendmsg(fd, &m, 0);
	recv(fd, rep, sizeof *rep, 0);
	close(fd);
	return rep->status;
}

static int make_memfd(size_t size, int seal, uint32_t magic_ok, uint32_t cap)
{
	int fd = memfd_create("t", MFD_ALLOW_SEALING);
	hav_shm_header *h;

	cr_assert(fd >= 0);
	cr_assert_eq(ftruncate(fd, (off_t)size), 0);
	h = mmap(NULL, size, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
	h->magic = magic_ok ? HAV_SHM_MAGIC : 42;
	h->version = HAV_SHM_VERSION;
	h->header_size = sizeof *h;
	h->frame_size = sizeof(hav_shm_frame);
	h->capacity = cap;
	h->ring_offset = HAV_SHM_RING_OFFSET;
	h->total_size = HAV_SHM_RING_OFFSET + (uint64_t)cap * sizeof(hav_shm_frame);
	h->fs_hz = 10000;
	h->present = 0x3f;
	snprintf(h->device_id, sizeof h->device_id, "raw");
	munmap(h, size);
	if (seal)
		fcntl(fd, F_ADD_SEALS, F_SEAL_SHRINK | F_SEAL_GROW | F_SEAL_SEAL);
	return fd;
}

/* A raw producer's hello with memfd fd (of size bytes) to a fresh server, answered: the
 * reply's status (sv is to be stopped by the caller). */
static int hello_to_server(struct server *sv, int fd, size_t size, hav_shm_reply *rep)
{
	int rc;

	server_start(sv);
	memset(rep, 0, sizeof *rep);
	rc = raw_hello(sv->path, fd, size, rep);
	pthread_join(sv->th, NULL);
	return rc;
}

Test(shm, hostile_hellos_are_refused)
{
	size_t size = HAV_SHM_RING_OFFSET + 256 * sizeof(hav_shm_frame);
	struct { int seal, magic; uint32_t cap; size_t size; int fd; int expect; } cases[] = {
		{0, 1, 256, 0, 1, -EINVAL},    /* not sealed */
		{1, 0, 256, 0, 1, -EINVAL},    /* bad magic */
		{1, 1, 300, 0, 1, -EINVAL},    /* capacity not a power of two */
		{1, 1, 4096, 0, 1, -EINVAL},   /* ring larger than the memfd */
		{1, 1, 256, 0, 0, -EPROTO},    /* no memfd at all */
		{1, 1, 256, 1, 1, 0},          /* the good one */
	};

	for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
		struct server sv;
		hav_shm_reply rep;
		int fd = cases[i].fd ? make_memfd(size, cases[i].seal, (uint32_t)cases[i].magic,
						  cases[i].cap) : -1;
		int rc = hello_to_server(&sv, fd, size, &rep);
		cr_assert_eq(rc, cases[i].expect, "case %zu: %d (%s)", i, rc, rep.message);
		if (fd >= 0)
			close(fd);
		server_stop(&sv);
	}
}

/* A refused attach leaves nothing of the mapping in the stream: a write index beyond the ring
 * is refused after the map is made, and the stream kept pointing at the unmapped ring, which a
 * later hav_ingest_close would unmap again (found by tests/fuzz/fuzz_ingest). */
Test(shm, refused_attach_leaves_no_mapping)
{
	size_t size = HAV_SHM_RING_OFFSET + 256 * sizeof(hav_shm_frame);
	hav_shm_hello h = {.magic = (uint32_t)HAV_SHM_MAGIC, .type = HAV_SHM_MSG_HELLO,
			   .version = HAV_SHM_VERSION, .size = size};
	union { char buf[CMSG_SPACE(sizeof(int))]; struct cmsghdr a; } u;
	struct iovec iov = {.iov_base = &h, .iov_len = sizeof h};
	struct msghdr m = {.msg_iov = &iov, .msg_iovlen = 1, .msg_control = u.buf,
			   .msg_controllen = sizeof u.buf};
	uint64_t wild = 257;
	hav_ingest_stream s;
	char err[256];
	int sv[2];

	/* unsealed first, so that the write index can be set; then sealed */
	int fd = make_memfd(size, 0, 1, 256);
	cr_assert_eq(pwrite(fd, &wild, sizeof wild, HAV_SHM_PROD_OFFSET), (ssize_t)sizeof wild);
	cr_assert_eq(fcntl(fd, F_ADD_SEALS, F_SEAL_SHRINK | F_SEAL_GROW | F_SEAL_SEAL), 0);
	cr_assert_eq(socketpair(AF_UNIX, SOCK_SEQPACKET, 0, sv), 0);
	memset(u.buf, 0, sizeof u.buf);
	struct cmsghdr *cm = CMSG_FIRSTHDR(&m);
	cm->cmsg_level = SOL_SOCKET;
	cm->cmsg_type = SCM_RIGHTS;
	cm->cmsg_len = CMSG_LEN(sizeof(int));
	memcpy(CMSG_DATA(cm), &fd, sizeof(int));
	cr_assert_eq(sendmsg(sv[1], &m, 0), (ssize_t)sizeof h);
	memset(&s, 0x5a, sizeof s);
	cr_assert_eq(hav_ingest_attach(sv[0], &s, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "write index 257 before attach"), "%s", err);
	cr_assert_null(s.map);
	cr_assert_eq(s.sock, -1);
	cr_assert_eq(s.doorbell, -1);
	hav_ingest_close(&s); /* a no-op now; it unmapped the dangling ring before */
	close(sv[0]);
	close(sv[1]);
	close(fd);
}

static uint64_t mono_ms(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (uint64_t)ts.tv_sec * 1000u + (uint64_t)ts.tv_nsec / 1000000u;
}

Test(shm, attach_without_a_hello_does_not_wait)
{
	/* #12.1: the attach waited up to 1 s on a silent connection, in havd's main loop */
	hav_ingest_stream s;
	hav_ingest_peer peer;
	char err[256] = "untouched";
	int sp[2];
	uint64_t t0;

	cr_assert_eq(socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0, sp), 0);
	t0 = mono_ms();
	cr_assert_eq(hav_ingest_attach(sp[0], &s, err, sizeof err), -EAGAIN);
	cr_assert_lt(mono_ms() - t0, 100u, "attach waited %llu ms for a hello",
		     (unsigned long long)(mono_ms() - t0));
	cr_assert_str_eq(err, "untouched", "-EAGAIN says nothing");
	cr_assert_eq(s.sock, -1);
	/* our own connection: allowed as havd's own user */
	cr_assert_eq(hav_ingest_peer_check(sp[0], &peer, err, sizeof err), 0);
	cr_assert_eq(peer.pid, getpid());
	cr_assert_eq(peer.uid, geteuid());
	/* the peer hangs up without a hello: refused at once, not waited for */
	close(sp[1]);
	t0 = mono_ms();
	cr_assert_eq(hav_ingest_attach(sp[0], &s, err, sizeof err), -EPROTO);
	cr_assert_lt(mono_ms() - t0, 100u);
	cr_assert(strstr(err, "bad hello"), "%s", err);
	close(sp[0]);
	/* a bad argument: not a socket */
	cr_assert_lt(hav_ingest_peer_check(-1, &peer, err, sizeof err), 0);
}

/* In a child with uid/gid 65534 and the supplementary groups given, connect to path; the exit
 * status is 0 when the connection was made. */
static pid_t connect_as(const char *path, const gid_t *groups, size_t ngroups)
{
	pid_t pid = fork();

	if (pid == 0) {
		struct sockaddr_un sa = {.sun_family = AF_UNIX};
		int fd;
		if (setgroups(ngroups, groups) < 0 || setgid(65534) < 0 || setuid(65534) < 0)
			_exit(3);
		fd = socket(AF_UNIX, SOCK_SEQPACKET, 0);
		snprintf(sa.sun_path, sizeof sa.sun_path, "%s", path);
		if (fd < 0 || connect(fd, (struct sockaddr *)&sa, sizeof sa) < 0)
			_exit(4);
		pause(); /* until killed: the parent reads the credentials meanwhile */
		_exit(0);
	}
	return pid;
}

static int check_peer_of(int lfd, hav_ingest_peer *peer, char *err, size_t errlen)
{
	struct pollfd p = {.fd = lfd, .events = POLLIN};
	int conn, rc;

	cr_assert_eq(poll(&p, 1, 3000), 1, "the child never connected");
	conn = accept4(lfd, NULL, NULL, SOCK_CLOEXEC);
	cr_assert(conn >= 0);
	rc = hav_ingest_peer_check(conn, peer, err, errlen);
	close(conn);
	return rc;
}

Test(shm, peer_in_havds_group_as_a_supplementary_one_may_produce)
{
	/* A producer's user in havd's group through SupplementaryGroups= (not as its primary
	 * group) was refused: only SO_PEERCRED's primary gid was compared. */
	char dir[64] = "/tmp/havpeer.XXXXXX", path[128], err[256];
	gid_t mine = getegid(), other = 12345;
	hav_ingest_peer peer;
	pid_t pid;
	int lfd, st, rc;

	if (geteuid() != 0)
		cr_skip_test("needs root to connect as another user");
	cr_assert(mkdtemp(dir));
	cr_assert_eq(chmod(dir, 0755), 0);
	snprintf(path, sizeof path, "%s/producer.sock", dir);
	/* socket_mode 0666: the filesystem lets anyone in, the peer check decides */
	lfd = hav_ingest_listen(path, 0666, err, sizeof err);
	cr_assert(lfd >= 0, "%s", err);

	pid = connect_as(path, (gid_t[]){other, mine}, 2);
	rc = check_peer_of(lfd, &peer, err, sizeof err);
	kill(pid, SIGKILL);
	waitpid(pid, &st, 0);
	cr_assert_eq(rc, 0, "refused: %s", err);
	cr_expect_eq(peer.uid, 65534u);
	cr_expect_eq(peer.gid, 65534u);
	cr_expect_eq(peer.via_group, 1);

	pid = connect_as(path, (gid_t[]){other}, 1);
	rc = check_peer_of(lfd, &peer, err, sizeof err);
	kill(pid, SIGKILL);
	waitpid(pid, &st, 0);
	cr_assert_eq(rc, -EACCES, "a stranger was let in");
	cr_expect(strstr(err, "uid 65534 gid 65534 may not produce"), "%s", err);

	close(lfd);
	unlink(path);
	rmdir(dir);
}

Test(ingest_lobby, deadlines_order_and_eviction)
{
	hav_ingest_lobby l;
	hav_ingest_waiting ev;
	hav_ingest_peer peer = {.pid = 7};
	const uint64_t ms = 1000000u;

	hav_ingest_lobby_init(&l);
	cr_assert_eq(l.n, 0u);
	cr_assert_eq(hav_ingest_lobby_expired(&l, 0), -1);
	cr_assert_eq(hav_ingest_lobby_timeout_ms(&l, 0, 50), 50, "empty: the cap");
	cr_assert_eq(hav_ingest_lobby_add(&l, 100, &peer, 1000 * ms, &ev), 0);
	cr_assert_eq(hav_ingest_lobby_add(&l, 101, &peer, 1400 * ms, &ev), 0);
	/* 999.5 ms left rounds up to 1000: waking early would find nothing due */
	cr_assert_eq(hav_ingest_lobby_timeout_ms(&l, 1000 * ms + ms / 2, 5000), 1000);
	cr_assert_eq(hav_ingest_lobby_timeout_ms(&l, 1990 * ms + 1, 50), 10);
	cr_assert_eq(hav_ingest_lobby_timeout_ms(&l, 1200 * ms, 50), 50, "capped");
	cr_assert_eq(hav_ingest_lobby_expired(&l, 1999 * ms), -1);
	cr_assert_eq(hav_ingest_lobby_expired(&l, 2000 * ms), 0, "the oldest is due at 1 s");
	cr_assert_eq(hav_ingest_lobby_timeout_ms(&l, 2000 * ms, 50), 0);
	hav_ingest_lobby_remove(&l, 0);
	cr_assert_eq(l.n, 1u);
	cr_assert_eq(l.w[0].fd, 101);
	cr_assert_eq(hav_ingest_lobby_expired(&l, 2000 * ms), -1, "the second has 400 ms left");
	hav_ingest_lobby_remove(&l, 5); /* out of range: nothing */
	cr_assert_eq(l.n, 1u);
	/* full: the oldest is handed back to be refused, the newest always gets in */
	for (int i = 1; i < HAV_INGEST_WAIT_MAX; i++)
		cr_assert_eq(hav_ingest_lobby_add(&l, 200 + i, &peer, (1500 + (uint64_t)i) * ms, &ev),
			     0);
	cr_assert_eq(l.n, (unsigned)HAV_INGEST_WAIT_MAX);
	cr_assert_eq(hav_ingest_lobby_add(&l, 999, &peer, 3000 * ms, &ev), 1);
	cr_assert_eq(ev.fd, 101);
	cr_assert_eq(ev.peer.pid, 7);
	cr_assert_eq(l.n, (unsigned)HAV_INGEST_WAIT_MAX);
	cr_assert_eq(l.w[0].fd, 201);
	cr_assert_eq(l.w[l.n - 1].fd, 999);
	l.n = 0; /* the fds are made up: nothing to close */
	hav_ingest_lobby_close_all(&l);
}

Test(shm, producer_config_bad_arguments)
{
	hav_producer_config c;
	char err[256];

	cr_assert_null(hav_producer_attach(NULL, err, sizeof err));
	hav_producer_config_default(&c, "bad id!", 10000.0);
	cr_assert_null(hav_producer_attach(&c, err, sizeof err));
	cr_assert_eq(errno, EINVAL);
	cr_assert(strstr(err, "device_id"), "%s", err);
	hav_producer_config_default(&c, "ok", 10.0);
	cr_assert_null(hav_producer_attach(&c, err, sizeof err));
	cr_assert(strstr(err, "fs_hz"), "%s", err);
	hav_producer_config_default(&c, "ok", 10000.0);
	c.capacity = 1000;
	cr_assert_null(hav_producer_attach(&c, err, sizeof err));
	cr_assert(strstr(err, "capacity"), "%s", err);
	hav_producer_config_default(&c, "ok", 10000.0);
	c.present = 0x40;
	cr_assert_null(hav_producer_attach(&c, err, sizeof err));
	cr_assert(strstr(err, "present"), "%s", err);
	hav_producer_config_default(&c, "ok", 10000.0);
	c.socket_path = "/nonexistent/producer.sock";
	cr_assert_null(hav_producer_attach(&c, err, sizeof err));
	cr_assert_eq(errno, ENOENT);
	cr_assert_eq(hav_producer_write(NULL, NULL, NULL, 0, 0), -EINVAL);
	cr_assert_eq(hav_producer_detach(NULL), 0);
	cr_assert_eq(hav_producer_alive(NULL), 0);
	cr_assert(!hav_device_id_valid(""));
	cr_assert(!hav_device_id_valid("a/b"));
	cr_assert(hav_device_id_valid("drill-7.site_A"));
}

/* A havd that stopped accepting: a listener (listen(0), never accepting) whose backlog one
 * connection already fills. The attach used to block in connect(2) for as long as it was let,
 * its timeout set only once connected (found by a review). */
Test(shm, attach_to_a_full_backlog_times_out)
{
	/* a hang is a failure (SIGALRM), in seconds not at the binary's limit: not Criterion's
	 * .timeout, whose request boxfort leaks (LeakSanitizer in make asan, tests/run.sh) */
	alarm(10);
	struct sockaddr_un sa = {.sun_family = AF_UNIX};
	char dir[64] = "/tmp/havshm.XXXXXX", err[256];
	hav_producer_config c;
	hav_producer *p;
	uint64_t t0, ms;
	int lfd, filler;

	cr_assert(mkdtemp(dir));
	snprintf(sa.sun_path, sizeof sa.sun_path, "%s/producer.sock", dir);
	lfd = socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0);
	cr_assert(lfd >= 0);
	cr_assert_eq(bind(lfd, (struct sockaddr *)&sa, sizeof sa), 0, "%s", strerror(errno));
	cr_assert_eq(listen(lfd, 0), 0);
	filler = socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0);
	cr_assert(filler >= 0);
	cr_assert_eq(connect(filler, (struct sockaddr *)&sa, sizeof sa), 0, "%s", strerror(errno));
	hav_producer_config_default(&c, "full-1", 10000.0);
	c.socket_path = sa.sun_path;
	c.timeout_s = 0.3;
	t0 = mono_ms();
	p = hav_producer_attach(&c, err, sizeof err);
	ms = mono_ms() - t0;
	cr_assert_null(p, "attached to a listener that never accepts");
	cr_assert_eq(errno, ETIMEDOUT, "%s", strerror(errno));
	cr_assert(ms >= 250 && ms < 1500, "the attach took %llu ms for a timeout of 300 ms",
		  (unsigned long long)ms);
	cr_assert(strstr(err, sa.sun_path) && strstr(err, "timed out after 0.3 s"), "%s", err);
	close(filler);
	close(lfd);
	unlink(sa.sun_path);
	rmdir(dir);
}

/* The ABI's stream rules (lib/shm.c), one place for both sides: every edge and field named. */
Test(shm, stream_check_rules)
{
	char err[160];

	cr_assert_eq(hav_shm_stream_check("d", HAV_SHM_FS_MIN, 0.0, 1u, HAV_SHM_CAP_MIN, err,
					  sizeof err), 0);
	cr_assert_eq(hav_shm_stream_check("d", HAV_SHM_FS_MAX, HAV_SHM_RANGE_MAX, 0x3fu,
					  HAV_SHM_CAP_MAX, err, sizeof err), 0);
	cr_assert_eq(hav_shm_stream_check(NULL, 1e4, 0, 1u, 1024u, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "device_id"), "%s", err);
	cr_assert_eq(hav_shm_stream_check("a b", 1e4, 0, 1u, 1024u, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "device_id"), "%s", err);
	/* the message quotes a hostile id escaped: one line, no control byte */
	cr_assert_eq(hav_shm_stream_check("a\nforged: \x1b[1m", 1e4, 0, 1u, 1024u, err, sizeof err),
		     -EINVAL);
	cr_assert(strstr(err, "\"a\\nforged: \\x1b[1m\"") && !strchr(err, '\n') &&
		  !strchr(err, 0x1b), "%s", err);
	cr_assert_eq(hav_shm_stream_check("d", 999.0, 0, 1u, 1024u, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "fs_hz"), "%s", err);
	cr_assert_eq(hav_shm_stream_check("d", NAN, 0, 1u, 1024u, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "fs_hz"), "%s", err);
	cr_assert_eq(hav_shm_stream_check("d", 1e4, -1.0, 1u, 1024u, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "range"), "%s", err);
	cr_assert_eq(hav_shm_stream_check("d", 1e4, NAN, 1u, 1024u, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "range"), "%s", err);
	cr_assert_eq(hav_shm_stream_check("d", 1e4, 0, 0u, 1024u, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "present"), "%s", err);
	cr_assert_eq(hav_shm_stream_check("d", 1e4, 0, 0x40u, 1024u, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "present"), "%s", err);
	cr_assert_eq(hav_shm_stream_check("d", 1e4, 0, 1u, 1000u, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "capacity"), "%s", err);
	cr_assert_eq(hav_shm_stream_check("d", 1e4, 0, 1u, HAV_SHM_CAP_MIN / 2, err, sizeof err),
		     -EINVAL);
	cr_assert_eq(hav_shm_stream_check("d", 1e4, 0, 1u, HAV_SHM_CAP_MAX * 2u, err, sizeof err),
		     -EINVAL);
}

/* The ABI's calibration rule (lib/shm.c), for both sides: none, the edges, each field named. */
Test(shm, calib_check_rules)
{
	char err[160];
	const int64_t now = 1797494400; /* 2026-12-17T08:00:00Z */

	cr_assert_eq(hav_shm_calib_check(0, 0.0f, now, err, sizeof err), 0);
	cr_assert_eq(hav_shm_calib_check(1, HAV_SHM_CALIB_DEV_MIN, now, err, sizeof err), 0);
	cr_assert_eq(hav_shm_calib_check((uint32_t)now, HAV_SHM_CALIB_DEV_MAX, now, err, sizeof err), 0);
	cr_assert_eq(hav_shm_calib_check((uint32_t)(now + HAV_SHM_CALIB_AHEAD_S), 1.5f, now, err,
					 sizeof err), 0);
	cr_assert_eq(hav_shm_calib_check((uint32_t)(now + HAV_SHM_CALIB_AHEAD_S + 1), 1.5f, now, err,
					 sizeof err), -EINVAL);
	cr_assert(strstr(err, "calib_time_s"), "%s", err);
	cr_assert_eq(hav_shm_calib_check(0, 3.0f, now, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "calib_deviation_pct") && strstr(err, "without a check"), "%s", err);
	cr_assert_eq(hav_shm_calib_check(5, NAN, now, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "calib_deviation_pct"), "%s", err);
	cr_assert_eq(hav_shm_calib_check(5, INFINITY, now, err, sizeof err), -EINVAL);
	cr_assert_eq(hav_shm_calib_check(5, -100.5f, now, err, sizeof err), -EINVAL);
	cr_assert_eq(hav_shm_calib_check(5, 1000.5f, now, err, sizeof err), -EINVAL);
}

/* A hostile header's calibration is refused by havd with the field named; a good one reaches
 * the stream's geometry (and none stays none: NaN deviation). */
Test(shm, hostile_calibration_in_the_header_is_refused)
{
	size_t size = HAV_SHM_RING_OFFSET + 256 * sizeof(hav_shm_frame);
	struct { uint32_t t; float dev; int expect; const char *field; } cases[] = {
		{0, 2.0f, -EINVAL, "calib_deviation_pct"},
		{(uint32_t)time(NULL) + 2 * HAV_SHM_CALIB_AHEAD_S, 2.0f, -EINVAL, "calib_time_s"},
		{1000, NAN, -EINVAL, "calib_deviation_pct"},
		{1000, -1e6f, -EINVAL, "calib_deviation_pct"},
		{1797494400u, -3.25f, 0, NULL},
		{0, 0.0f, 0, NULL},
	};

	for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
		struct server sv;
		hav_shm_reply rep;
		int fd = make_memfd(size, 1, 1, 256);
		hav_shm_header *h = mmap(NULL, size, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
		cr_assert(h != MAP_FAILED);
		h->calib_time_s = cases[i].t;
		h->calib_deviation_pct = cases[i].dev;
		munmap(h, size);
		int rc = hello_to_server(&sv, fd, size, &rep);
		cr_assert_eq(rc, cases[i].expect, "case %zu: %d (%s)", i, rc, rep.message);
		if (cases[i].field)
			cr_assert(strstr(rep.message, cases[i].field), "case %zu: %s", i, rep.message);
		else if (cases[i].t) {
			cr_assert_eq(sv.s.g.calib_time_s, (int64_t)cases[i].t);
			HAV_CHECK_REL(sv.s.g.calib_deviation_pct, -3.25, 1e-7);
		} else {
			cr_assert_eq(sv.s.g.calib_time_s, 0);
			cr_assert(isnan(sv.s.g.calib_deviation_pct));
		}
		close(fd);
		server_stop(&sv);
	}
}

/* The producer library checks the calibration before it attaches and carries a good one. */
Test(shm, producer_carries_the_calibration)
{
	hav_producer_config c;
	hav_producer_calibration cal = {.time_s = -5, .deviation_pct = 1.0};
	struct server sv;
	char err[256];
	hav_producer *p;

	hav_producer_config_default(&c, "cal-1", 10000.0);
	c.socket_path = "/nonexistent/producer.sock"; /* refused before any connection */
	cr_assert_null(hav_producer_attach_cal(&c, NULL, &cal, err, sizeof err));
	cr_assert_eq(errno, EINVAL);
	cr_assert(strstr(err, "time_s"), "%s", err);
	cal.time_s = 1797494400;
	cal.deviation_pct = NAN;
	cr_assert_null(hav_producer_attach_cal(&c, NULL, &cal, err, sizeof err));
	cr_assert_eq(errno, EINVAL);
	cr_assert(strstr(err, "calib_deviation_pct"), "%s", err);
	cal.deviation_pct = 4.5;
	server_start(&sv);
	c.socket_path = sv.path;
	p = hav_producer_attach_cal(&c, "op-1", &cal, err, sizeof err);
	pthread_join(sv.th, NULL);
	cr_assert_not_null(p, "%s", err);
	cr_assert_eq(sv.s.g.calib_time_s, 1797494400);
	HAV_CHECK_REL(sv.s.g.calib_deviation_pct, 4.5, 1e-7);
	cr_assert_str_eq(sv.s.g.operator_id, "op-1");
	hav_producer_detach(p);
	server_stop(&sv);
}

/* The ABI's instrument rule (lib/shm.c), for both sides: unknown, the edges, hostile values,
 * each field named. */
Test(shm, instrument_check_rules)
{
	const float none[3] = {0.0f, 0.0f, 0.0f}, edges[3] = {HAV_SHM_SENSITIVITY_MIN, 10.0f,
								 HAV_SHM_SENSITIVITY_MAX};
	char model[HAV_SHM_SENSOR_MODEL_MAX], err[200];
	struct { const char *model; const char *why; } bad_models[] = {
		{" PCB", "a leading space"}, {"PCB ", "a trailing space"},
		{"PCB\n356", "a newline"}, {"PCB\x1b[1m", "an escape"}, {"PCB\"x", "a quote"},
		{"a,b", "a comma"}, {"caf\xc3\xa9", "non-ASCII"},
		{"0123456789012345678901234567890x", "32 characters"},
	};

	cr_assert_eq(hav_shm_instrument_check("", 1, none, HAV_SHM_MOUNT_UNKNOWN, err, sizeof err), 0);
	cr_assert_eq(hav_shm_instrument_check("PCB 356A45 (ICP)/x+y_z.1-2", 64, edges,
					      HAV_SHM_MOUNTINGS - 1, err, sizeof err), 0, "%s", err);
	memset(model, 'A', sizeof model);
	model[sizeof model - 1] = 0; /* 31 characters: the most */
	cr_assert_eq(hav_shm_instrument_check(model, sizeof model, none, 0, err, sizeof err), 0);
	/* unterminated within the field: refused without reading past it */
	memset(model, 'A', sizeof model);
	cr_assert_eq(hav_shm_instrument_check(model, sizeof model, none, 0, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "sensor_model") && strstr(err, "NUL"), "%s", err);
	for (size_t i = 0; i < sizeof bad_models / sizeof bad_models[0]; i++) {
		cr_assert_eq(hav_shm_instrument_check(bad_models[i].model, 40, none, 0, err,
						      sizeof err), -EINVAL, "%s", bad_models[i].why);
		/* one line, the hostile bytes escaped */
		cr_assert(strncmp(err, "sensor_model: ", 14) == 0 && !strchr(err, '\n') &&
			  !strchr(err, 0x1b) && !strchr(err, '\xc3'), "%s: %s", bad_models[i].why, err);
	}
	cr_assert(strstr(err, "is not 1 to 31 chars of"), "%s", err);
	float s[3] = {0.0f, 0.0f, 0.0f};
	const float bad_s[] = {NAN, INFINITY, -INFINITY, -1.0f, HAV_SHM_SENSITIVITY_MIN / 2,
			       HAV_SHM_SENSITIVITY_MAX * 1.01f, 1e30f};
	for (size_t i = 0; i < sizeof bad_s / sizeof bad_s[0]; i++)
		for (int ax = 0; ax < 3; ax++) {
			char want[24];
			memset(s, 0, sizeof s);
			s[ax] = bad_s[i];
			cr_assert_eq(hav_shm_instrument_check("", 1, s, 0, err, sizeof err), -EINVAL,
				     "%g on axis %d", (double)bad_s[i], ax);
			snprintf(want, sizeof want, "sensitivity_mv %c:", "xyz"[ax]);
			cr_assert(strstr(err, want), "%s", err);
		}
	cr_assert_eq(hav_shm_instrument_check("", 1, none, HAV_SHM_MOUNTINGS, err, sizeof err),
		     -EINVAL);
	cr_assert(strstr(err, "mounting: 6"), "%s", err);
	cr_assert_eq(hav_shm_instrument_check("", 1, none, 0xffffffffu, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "mounting: 4294967295"), "%s", err);
	cr_assert_eq(hav_shm_instrument_check(NULL, 1, none, 0, err, sizeof err), -EINVAL);
	cr_assert_eq(hav_shm_instrument_check("", 1, NULL, 0, err, sizeof err), -EINVAL);
}

Test(shm, mounting_names_round_trip)
{
	const char *names[] = {"unknown", "adaptor", "clamp", "stud", "adhesive", "magnet"};

	cr_assert_eq(sizeof names / sizeof names[0], (size_t)HAV_SHM_MOUNTINGS);
	for (uint32_t m = 0; m < HAV_SHM_MOUNTINGS; m++) {
		cr_assert_str_eq(hav_shm_mounting_name(m), names[m]);
		cr_assert_eq(hav_shm_mounting_from_name(names[m]), (int)m);
	}
	cr_assert_null(hav_shm_mounting_name(HAV_SHM_MOUNTINGS));
	cr_assert_null(hav_shm_mounting_name(0xffffffffu));
	cr_assert_eq(hav_shm_mounting_from_name("Stud"), -1);
	cr_assert_eq(hav_shm_mounting_from_name("stud "), -1);
	cr_assert_eq(hav_shm_mounting_from_name(""), -1);
	cr_assert_eq(hav_shm_mounting_from_name(NULL), -1);
}

/* A first-version producer (header_size 200) still attaches, its instrument unknown however
 * the memory after its header reads; a full header's instrument is checked (refused with the
 * field named) and a good one reaches the stream's geometry. */
Test(shm, header_instrument_and_the_first_version)
{
	size_t size = HAV_SHM_RING_OFFSET + 256 * sizeof(hav_shm_frame);
	struct { uint32_t hsize; const char *model; size_t mlen; float sens; uint32_t mount;
		 int expect; const char *field; } cases[] = {
		/* v1: bytes 200..255 are not its header (here: what would be refused) */
		{HAV_SHM_HEADER_SIZE_V1, "AAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAA", 32, NAN, 0xffffffffu, 0, NULL},
		{HAV_SHM_HEADER_SIZE_V1, "", 0, 0.0f, 0, 0, NULL},
		{sizeof(hav_shm_header), "AAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAA", 32, 0.0f, 0, -EINVAL,
		 "sensor_model"},
		{sizeof(hav_shm_header), "PCB\r\n", 5, 0.0f, 0, -EINVAL, "sensor_model"},
		{sizeof(hav_shm_header), "PCB", 3, NAN, 0, -EINVAL, "sensitivity_mv x"},
		{sizeof(hav_shm_header), "PCB", 3, -2.0f, 0, -EINVAL, "sensitivity_mv x"},
		{sizeof(hav_shm_header), "PCB", 3, 10.0f, HAV_SHM_MOUNTINGS, -EINVAL, "mounting"},
		{sizeof(hav_shm_header), "PCB", 3, 10.0f, 0xffffffffu, -EINVAL, "mounting"},
		{204, "", 0, 0.0f, 0, -EINVAL, "sizes"},
		{sizeof(hav_shm_header), "PCB 356A45", 10, 10.2f, HAV_SHM_MOUNT_STUD, 0, NULL},
	};

	for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
		struct server sv;
		hav_shm_reply rep;
		int fd = make_memfd(size, 1, 1, 256); /* sealed: still writable */
		hav_shm_header *h = mmap(NULL, size, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
		cr_assert(h != MAP_FAILED);
		h->header_size = cases[i].hsize;
		memcpy(h->sensor_model, cases[i].model, cases[i].mlen);
		h->sensitivity_mv[0] = cases[i].sens;
		h->mounting = cases[i].mount;
		munmap(h, size);
		int rc = hello_to_server(&sv, fd, size, &rep);
		cr_assert_eq(rc, cases[i].expect, "case %zu: %d (%s)", i, rc, rep.message);
		if (cases[i].field) {
			cr_assert(strstr(rep.message, cases[i].field), "case %zu: %s", i, rep.message);
		} else if (cases[i].hsize == HAV_SHM_HEADER_SIZE_V1) {
			cr_assert_str_eq(sv.s.g.sensor_model, "", "case %zu", i);
			for (int ax = 0; ax < 3; ax++)
				cr_assert_eq(sv.s.g.sensitivity_mv[ax], 0.0f, "case %zu", i);
			cr_assert_eq(sv.s.g.mounting, (uint32_t)HAV_SHM_MOUNT_UNKNOWN);
			cr_assert_str_eq(sv.s.g.device_id, "raw");
		} else {
			cr_assert_str_eq(sv.s.g.sensor_model, "PCB 356A45");
			cr_assert_eq(sv.s.g.sensitivity_mv[0], 10.2f);
			cr_assert_eq(sv.s.g.sensitivity_mv[1], 0.0f);
			cr_assert_eq(sv.s.g.mounting, (uint32_t)HAV_SHM_MOUNT_STUD);
		}
		close(fd);
		server_stop(&sv);
	}
}

/* The producer library checks the instrument before it connects, writes the full header and
 * carries a good instrument; attach_cal (no instrument) sends it unknown. */
Test(shm, producer_carries_the_instrument)
{
	hav_producer_config c;
	hav_producer_instrument ins = {.sensor_model = "PCB 356A45", .sensitivity_mv = {10.2, 10.4,
			     1e40}, .mounting = HAV_SHM_MOUNT_ADHESIVE};
	hav_producer_calibration cal = {.time_s = 1797494400, .deviation_pct = -1.5};
	struct server sv;
	char err[256];
	hav_producer *p;
	size_t size;

	hav_producer_config_default(&c, "ins-1", 10000.0);
	c.socket_path = "/nonexistent/producer.sock"; /* refused before any connection */
	cr_assert_null(hav_producer_attach_instr(&c, NULL, NULL, &ins, err, sizeof err));
	cr_assert_eq(errno, EINVAL);
	cr_assert(strstr(err, "sensitivity_mv z"), "%s", err);
	ins.sensitivity_mv[2] = 10.0;
	ins.sensor_model = "a model name longer than 31 chars";
	cr_assert_null(hav_producer_attach_instr(&c, NULL, NULL, &ins, err, sizeof err));
	cr_assert_eq(errno, EINVAL);
	cr_assert(strstr(err, "sensor_model"), "%s", err);
	ins.sensor_model = "PCB 356A45";
	ins.mounting = 99;
	cr_assert_null(hav_producer_attach_instr(&c, NULL, NULL, &ins, err, sizeof err));
	cr_assert(strstr(err, "mounting"), "%s", err);
	ins.mounting = HAV_SHM_MOUNT_ADHESIVE;

	server_start(&sv);
	c.socket_path = sv.path;
	p = hav_producer_attach_instr(&c, "op-1", &cal, &ins, err, sizeof err);
	pthread_join(sv.th, NULL);
	cr_assert_not_null(p, "%s", err);
	const hav_shm_header *h = hav_producer_shm(p, &size);
	cr_assert_eq(h->header_size, 256u);
	for (size_t k = 0; k < sizeof h->reserved1; k++)
		cr_assert_eq(h->reserved1[k], 0);
	cr_assert_str_eq(sv.s.g.sensor_model, "PCB 356A45");
	cr_assert_eq(sv.s.g.sensitivity_mv[0], 10.2f);
	cr_assert_eq(sv.s.g.sensitivity_mv[1], 10.4f);
	cr_assert_eq(sv.s.g.sensitivity_mv[2], 10.0f);
	cr_assert_eq(sv.s.g.mounting, (uint32_t)HAV_SHM_MOUNT_ADHESIVE);
	cr_assert_eq(sv.s.g.calib_time_s, 1797494400);
	cr_assert_str_eq(sv.s.g.operator_id, "op-1");
	hav_producer_detach(p);
	server_stop(&sv);

	server_start(&sv);
	p = hav_producer_attach_cal(&c, NULL, NULL, err, sizeof err);
	pthread_join(sv.th, NULL);
	cr_assert_not_null(p, "%s", err);
	cr_assert_str_eq(sv.s.g.sensor_model, "");
	cr_assert_eq(sv.s.g.sensitivity_mv[0], 0.0f);
	cr_assert_eq(sv.s.g.mounting, (uint32_t)HAV_SHM_MOUNT_UNKNOWN);
	hav_producer_detach(p);
	server_stop(&sv);
}
