// SPDX-License-Identifier: MIT
// libFuzzer harness: a producer's hello and its ring as havd's ingest receives them
// (daemon/ingest.c). The hello check is not a pure function: hav_ingest_attach reads the
// hello and the memfd from a connection, checks credentials and seals, maps the memfd and
// checks the header copied out of it. So the harness is a producer on a socketpair: it builds
// the memfd (header, producer and consumer lines, ring frames) and the hello from the input,
// sends them, attaches, and reads the ring until it is empty or the stream faults.
//
// Input: byte 0 = mode bits, then a hav_shm_hello, then the memfd's content.
//   bit 0  send no memfd            bit 1  leave the memfd unsealed
//   bit 2  fix the header's magic, version, sizes and offsets to the ABI (so that the
//          mutations reach the stream rules and the ring), and the hello's magic and type
//   bit 3  fix the hello's size to the memfd's
//   bit 4  number the ring frames (seq = index) and set write_idx to the frames given
//   bit 5  with bit 2: a first-version header (header_size HAV_SHM_HEADER_SIZE_V1), whose
//          memory after byte 200 (the instrument's place) havd must not take
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>

#include "fuzz.h"
#include "ingest.h"

#define FZ_MAX_CAP 4096u /* ring frames the harness maps at most (200 kB) */

/* The memfd a producer would share: size from the header's capacity when it is sane. */
static int fz_memfd(const uint8_t *d, size_t n, unsigned mode, size_t *size)
{
	hav_shm_header h;
	uint8_t *buf;
	size_t sz = HAV_SHM_RING_OFFSET + (size_t)HAV_SHM_CAP_MIN * sizeof(hav_shm_frame);
	int fd;

	memset(&h, 0, sizeof h);
	memcpy(&h, d, n < sizeof h ? n : sizeof h);
	if (h.capacity >= HAV_SHM_CAP_MIN && h.capacity <= FZ_MAX_CAP)
		sz = HAV_SHM_RING_OFFSET + (size_t)h.capacity * sizeof(hav_shm_frame);
	if (!(buf = calloc(1, sz)))
		return -1;
	memcpy(buf, d, n < sz ? n : sz);
	if (mode & 4) {
		memcpy(&h, buf, sizeof h);
		h.magic = HAV_SHM_MAGIC;
		h.version = HAV_SHM_VERSION;
		h.header_size = mode & 32 ? HAV_SHM_HEADER_SIZE_V1 : sizeof(hav_shm_header);
		h.frame_size = sizeof(hav_shm_frame);
		h.ring_offset = HAV_SHM_RING_OFFSET;
		h.total_size = sz;
		if ((sz - HAV_SHM_RING_OFFSET) / sizeof(hav_shm_frame) != h.capacity)
			h.capacity = (uint32_t)((sz - HAV_SHM_RING_OFFSET) / sizeof(hav_shm_frame));
		memcpy(buf, &h, sizeof h);
	}
	if (mode & 16) {
		size_t given = n > HAV_SHM_RING_OFFSET ? (n - HAV_SHM_RING_OFFSET) /
							     sizeof(hav_shm_frame) : 0;
		size_t cap = (sz - HAV_SHM_RING_OFFSET) / sizeof(hav_shm_frame);
		uint64_t w = given < cap ? given : cap;
		for (uint64_t i = 0; i < w; i++)
			memcpy(buf + HAV_SHM_RING_OFFSET + i * sizeof(hav_shm_frame) +
				       offsetof(hav_shm_frame, seq), &i, sizeof i);
		memcpy(buf + HAV_SHM_PROD_OFFSET, &w, sizeof w);
	}
	fd = memfd_create("fuzz-ring", MFD_CLOEXEC | MFD_ALLOW_SEALING);
	if (fd >= 0 && (write(fd, buf, sz) != (ssize_t)sz ||
			(!(mode & 2) && fcntl(fd, F_ADD_SEALS, F_SEAL_SHRINK | F_SEAL_GROW |
							      F_SEAL_SEAL) < 0))) {
		close(fd);
		fd = -1;
	}
	free(buf);
	*size = sz;
	return fd;
}

static int fz_send_hello(int sock, const hav_shm_hello *h, int memfd)
{
	union { char buf[CMSG_SPACE(sizeof(int))]; struct cmsghdr align; } u;
	struct iovec iov = {.iov_base = (void *)h, .iov_len = sizeof *h};
	struct msghdr m = {.msg_iov = &iov, .msg_iovlen = 1};

	if (memfd >= 0) {
		m.msg_control = u.buf;
		m.msg_controllen = sizeof u.buf;
		struct cmsghdr *cm = CMSG_FIRSTHDR(&m);
		cm->cmsg_level = SOL_SOCKET;
		cm->cmsg_type = SCM_RIGHTS;
		cm->cmsg_len = CMSG_LEN(sizeof(int));
		memcpy(CMSG_DATA(cm), &memfd, sizeof memfd);
	}
	return sendmsg(sock, &m, MSG_NOSIGNAL) == (ssize_t)sizeof *h ? 0 : -1;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	static float out[1024 * 6], pres[1024];
	hav_ingest_stream s;
	hav_shm_hello h;
	char err[256];
	size_t msize = 0;
	int sv[2], memfd = -1;

	if (size < 1 + sizeof h)
		return 0;
	unsigned mode = data[0];
	memcpy(&h, data + 1, sizeof h);
	if (socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0, sv) < 0)
		return 0;
	if (!(mode & 1))
		memfd = fz_memfd(data + 1 + sizeof h, size - 1 - sizeof h, mode, &msize);
	if (mode & 4) {
		h.magic = (uint32_t)HAV_SHM_MAGIC;
		h.type = HAV_SHM_MSG_HELLO;
	}
	if (mode & 8)
		h.size = msize;
	/* the hello is in the socket before the attach reads it: its 1-s wait never runs */
	if (fz_send_hello(sv[1], &h, memfd) < 0)
		goto out;
	err[0] = 0;
	int rc = hav_ingest_attach(sv[0], &s, err, sizeof err);
	if (rc < 0) {
		FZ_ASSERT(err[0] && memchr(err, 0, sizeof err), "refused (%d) without a reason", rc);
		FZ_ASSERT(s.map == NULL, "refused, still mapped");
		close(sv[0]);
		goto out;
	}
	FZ_ASSERT(s.mask + 1 >= HAV_SHM_CAP_MIN && ((s.mask + 1) & s.mask) == 0, "mask %#x",
		  s.mask);
	FZ_ASSERT(s.g.fs_hz >= HAV_SHM_FS_MIN && s.g.fs_hz <= HAV_SHM_FS_MAX, "fs %g", s.g.fs_hz);
	{
		/* the instrument taken is the ABI's, and none at all from a first-version header */
		const hav_shm_header *mh = s.map;
		char why[200];
		FZ_ASSERT(hav_shm_instrument_check(s.g.sensor_model, sizeof s.g.sensor_model,
						   s.g.sensitivity_mv, s.g.mounting, why,
						   sizeof why) == 0, "instrument taken: %s", why);
		if (mh->header_size == HAV_SHM_HEADER_SIZE_V1)
			FZ_ASSERT(!s.g.sensor_model[0] && !s.g.mounting && s.g.sensitivity_mv[0] == 0.0f &&
				  s.g.sensitivity_mv[1] == 0.0f && s.g.sensitivity_mv[2] == 0.0f,
				  "an instrument from a first-version header");
	}
	for (int k = 0; k < 8; k++) {
		ssize_t n = hav_ingest_read_p(&s, out, pres, 1024, 0);
		if (n <= 0)
			break;
		for (size_t i = 0; i < (size_t)n * 6; i++)
			FZ_ASSERT(isnan(out[i]) || fabsf(out[i]) <= HAV_SHM_ABS_MAX, "sample %g",
				  (double)out[i]);
		for (size_t i = 0; i < (size_t)n; i++)
			FZ_ASSERT(isnan(pres[i]) || (pres[i] >= HAV_SHM_PRESSURE_MIN &&
						     pres[i] <= HAV_SHM_PRESSURE_MAX),
				  "pressure %g", (double)pres[i]);
	}
	(void)hav_ingest_check(&s); /* the hello's peer is still open: 0; garbage is the input's */
	hav_ingest_close(&s);       /* closes sv[0] */
out:
	if (memfd >= 0)
		close(memfd);
	close(sv[1]);
	return 0;
}
