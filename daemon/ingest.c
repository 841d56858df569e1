// SPDX-License-Identifier: MIT
// havd side of the shared-memory ingest (see ingest.h and havtune/shm_abi.h).
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>

#include <havtune/ids.h>

#include "frame.h"
#include "ingest.h"

_Static_assert((int)HAV_SHM_SLOTS == (int)HAV_CH_COUNT && (int)HAV_SHM_SLOT_BODY_Z == (int)HAV_CH_BODY_Z &&
	       HAV_SHM_PRESENT_HANDLE == HAV_MASK_HANDLE && HAV_SHM_PRESENT_BODY == HAV_MASK_BODY,
	       "the ABI's slots are the pipeline's channels");
_Static_assert(HAV_SHM_T_AHEAD_MAX_NS == UINT64_C(60000000000), "the fault name says 60 s");

const char *hav_ingest_fault_name(enum hav_ingest_fault f)
{
	switch (f) {
	case HAV_INGEST_OK: return "none";
	case HAV_INGEST_BAD_INDEX: return "write index out of bounds";
	case HAV_INGEST_BAD_SEQ: return "frame sequence number is not its index";
	case HAV_INGEST_BAD_TIME:
		return "frame t_ns is before the previous frame's (time went backwards)";
	case HAV_INGEST_FUTURE_TIME:
		return "frame t_ns is more than 60 s ahead of CLOCK_MONOTONIC (not that clock?)";
	}
	return "unknown";
}

int hav_ingest_listen(const char *path, unsigned mode, char *err, size_t errlen)
{
	struct sockaddr_un sa;
	int fd, e;

	if (strlen(path) >= sizeof sa.sun_path) {
		snprintf(err, errlen, "%s: socket path too long", path);
		return -ENAMETOOLONG;
	}
	fd = socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
	if (fd < 0)
		goto fail;
	memset(&sa, 0, sizeof sa);
	sa.sun_family = AF_UNIX;
	memcpy(sa.sun_path, path, strlen(path) + 1);
	/* unchecked: a socket left by an earlier run, or ENOENT; bind says what else is wrong */
	unlink(path);
	if (bind(fd, (struct sockaddr *)&sa, sizeof sa) < 0)
		goto fail_fd;
	if (chmod(path, (mode_t)mode) < 0)
		goto fail_unlink;
	/* a burst of producers (64 at a start-up) waits in the backlog, not in connect() */
	if (listen(fd, 128) < 0)
		goto fail_unlink;
	return fd;

fail_unlink:
	/* unwinding: the first failure is the one reported; these cannot add to it */
	e = errno;
	unlink(path);
	errno = e;
fail_fd:
	e = errno;
	close(fd);
	errno = e;
fail:
	snprintf(err, errlen, "%s: %s", path, strerror(errno));
	return -errno;
}

static int geom_check(const hav_shm_header *h, size_t size, char *err, size_t errlen)
{
	char why[160];

	if (h->magic != HAV_SHM_MAGIC) {
		snprintf(err, errlen, "header: bad magic");
		return -EINVAL;
	}
	if (h->version != HAV_SHM_VERSION) {
		snprintf(err, errlen, "header: version %u is not %u", h->version, HAV_SHM_VERSION);
		return -EINVAL;
	}
	if ((h->header_size != sizeof(hav_shm_header) && h->header_size != HAV_SHM_HEADER_SIZE_V1) ||
	    h->frame_size != sizeof(hav_shm_frame) || h->ring_offset != HAV_SHM_RING_OFFSET) {
		snprintf(err, errlen, "header: sizes or offsets do not match this ABI");
		return -EINVAL;
	}
	if (!memchr(h->device_id, 0, sizeof h->device_id)) {
		snprintf(err, errlen, "header: device_id is not NUL-terminated");
		return -EINVAL;
	}
	if (!memchr(h->operator_id, 0, sizeof h->operator_id) ||
	    (h->operator_id[0] && !hav_operator_id_valid(h->operator_id))) {
		char esc[HAV_DEVICE_ID_ESCAPED_SIZE];
		/* a length, not an error: this size holds the escape of any ABI field */
		(void)hav_device_id_escape(esc, sizeof esc, h->operator_id, sizeof h->operator_id);
		snprintf(err, errlen, "header: operator_id \"%s\" is not " HAV_OPERATOR_ID_RULE, esc);
		return -EINVAL;
	}
	if (hav_shm_stream_check(h->device_id, h->fs_hz, h->range, h->present, h->capacity, why,
				 sizeof why) < 0) {
		snprintf(err, errlen, "header: %s", why);
		return -EINVAL;
	}
	if (hav_shm_calib_check(h->calib_time_s, h->calib_deviation_pct, (int64_t)time(NULL), why,
				sizeof why) < 0) {
		snprintf(err, errlen, "header: %s", why);
		return -EINVAL;
	}
	/* a first-version header has no instrument: hav_ingest_attach left it zero (unknown) */
	if (h->header_size == sizeof(hav_shm_header) &&
	    hav_shm_instrument_check(h->sensor_model, sizeof h->sensor_model, h->sensitivity_mv,
				     h->mounting, why, sizeof why) < 0) {
		snprintf(err, errlen, "header: %s", why);
		return -EINVAL;
	}
	if (h->total_size != HAV_SHM_RING_OFFSET + (uint64_t)h->capacity * sizeof(hav_shm_frame) ||
	    h->total_size > size) {
		snprintf(err, errlen, "header: total_size %llu does not fit the memfd (%zu bytes)",
			 (unsigned long long)h->total_size, size);
		return -EINVAL;
	}
	return 0;
}

/* Whether gid g is among the peer's supplementary groups: 1, 0, or -errno (-ENOPROTOOPT:
 * the kernel has no SO_PEERGROUPS). Allocates when the peer has more than 64 groups. */
static int peer_in_group(int conn, gid_t g)
{
	gid_t small[64], *gs = small;
	socklen_t len = sizeof small;
	int r = 0;

	if (getsockopt(conn, SOL_SOCKET, SO_PEERGROUPS, gs, &len) < 0) {
		if (errno != ERANGE)
			return -errno;
		/* len now holds the size needed */
		if (!(gs = malloc(len ? len : 1)))
			return -ENOMEM;
		if (getsockopt(conn, SOL_SOCKET, SO_PEERGROUPS, gs, &len) < 0) {
			r = -errno;
			free(gs);
			return r;
		}
	}
	for (size_t i = 0; i < len / sizeof(gid_t) && !r; i++)
		r = gs[i] == g;
	if (gs != small)
		free(gs);
	return r;
}

int hav_ingest_peer_check(int conn, hav_ingest_peer *peer, char *err, size_t errlen)
{
	struct ucred cred;
	socklen_t cl = sizeof cred;
	int r;

	memset(peer, 0, sizeof *peer);
	if (getsockopt(conn, SOL_SOCKET, SO_PEERCRED, &cred, &cl) < 0) {
		r = -errno;
		snprintf(err, errlen, "SO_PEERCRED: %s", strerror(errno));
		return r;
	}
	peer->pid = cred.pid;
	peer->uid = cred.uid;
	peer->gid = cred.gid;
	/* The socket is 0660 (havd's user and group may connect); anyone else a wider socket_mode
	 * lets in is refused here. A producer's user is in the group as its primary group or as
	 * a supplementary one (systemd's User= with SupplementaryGroups=havd, usermod -aG). */
	if (cred.uid == 0 || cred.uid == geteuid())
		return 0;
	if (cred.gid == getegid()) {
		peer->via_group = 1;
		return 0;
	}
	r = peer_in_group(conn, getegid());
	if (r == 1) {
		peer->via_group = 1;
		return 0;
	}
	snprintf(err, errlen, "pid %d uid %u gid %u may not produce (not root, not havd's user, "
			      "not in group %u%s)", (int)cred.pid, (unsigned)cred.uid,
		 (unsigned)cred.gid, (unsigned)getegid(),
		 r == -ENOPROTOOPT ? "; this kernel has no SO_PEERGROUPS: only primary groups "
				     "are seen" : r < 0 ? "; its supplementary groups are unknown" : "");
	return -EACCES;
}

/* The hello and its memfd, without waiting: the message, or -EAGAIN, -EPROTO. */
static int recv_hello(int conn, hav_shm_hello *h, int *memfd)
{
	union { char buf[CMSG_SPACE(2 * sizeof(int))]; struct cmsghdr align; } u;
	struct iovec iov = {.iov_base = h, .iov_len = sizeof *h};
	struct msghdr m = {.msg_iov = &iov, .msg_iovlen = 1, .msg_control = u.buf,
			   .msg_controllen = sizeof u.buf};
	struct cmsghdr *cm;
	ssize_t r;

	*memfd = -1;
	memset(u.buf, 0, sizeof u.buf);
	do
		r = recvmsg(conn, &m, MSG_CMSG_CLOEXEC | MSG_DONTWAIT);
	while (r < 0 && errno == EINTR);
	if (r < 0)
		return errno == EAGAIN || errno == EWOULDBLOCK ? -EAGAIN : -EPROTO;
	for (cm = CMSG_FIRSTHDR(&m); cm; cm = CMSG_NXTHDR(&m, cm)) {
		if (cm->cmsg_level == SOL_SOCKET && cm->cmsg_type == SCM_RIGHTS) {
			size_t nfd = (cm->cmsg_len - CMSG_LEN(0)) / sizeof(int);
			int fds[2] = {-1, -1};
			memcpy(fds, CMSG_DATA(cm), (nfd > 2 ? 2 : nfd) * sizeof(int));
			/* fds not kept are closed: the close of a received fd loses nothing */
			if (*memfd < 0)
				*memfd = fds[0];
			else if (fds[0] >= 0)
				close(fds[0]);
			if (nfd > 1 && fds[1] >= 0)
				close(fds[1]);
		}
	}
	if (r != (ssize_t)sizeof *h || (m.msg_flags & (MSG_TRUNC | MSG_CTRUNC)) ||
	    h->magic != (uint32_t)HAV_SHM_MAGIC || h->type != HAV_SHM_MSG_HELLO)
		return -EPROTO;
	return 0;
}

int hav_ingest_attach(int conn, hav_ingest_stream *s, char *err, size_t errlen)
{
	hav_ingest_peer peer;
	hav_shm_hello h;
	hav_shm_header copy;
	struct stat st;
	int memfd = -1, seals, e;
	void *map;

	memset(s, 0, sizeof *s);
	s->sock = -1;
	s->doorbell = -1;
	/* The hello first, the credentials then: a refusal closes the connection, and closing a
	 * Unix socket with a message still queued resets the peer (ECONNRESET), which would then
	 * never read the reply that says why. */
	e = recv_hello(conn, &h, &memfd);
	if (e == -EAGAIN)
		return e;
	if (e == 0 && (e = hav_ingest_peer_check(conn, &peer, err, errlen)) < 0)
		goto fail_fd;
	if (e < 0) {
		hav_ingest_peer_check(conn, &peer, err, errlen); /* the pid for the message */
		snprintf(err, errlen, "pid %d: bad hello", (int)peer.pid);
		goto fail_fd;
	}
	if (h.version != HAV_SHM_VERSION) {
		snprintf(err, errlen, "pid %d: ABI version %u is not %u", (int)peer.pid, h.version,
			 HAV_SHM_VERSION);
		e = -EPROTO;
		goto fail_fd;
	}
	if (memfd < 0) {
		snprintf(err, errlen, "pid %d: hello without a memfd", (int)peer.pid);
		e = -EPROTO;
		goto fail_fd;
	}
	seals = fcntl(memfd, F_GET_SEALS);
	if (seals < 0 || (seals & (F_SEAL_SHRINK | F_SEAL_GROW | F_SEAL_SEAL)) !=
				 (F_SEAL_SHRINK | F_SEAL_GROW | F_SEAL_SEAL)) {
		snprintf(err, errlen, "pid %d: memfd is not sealed against shrink/grow/seal",
			 (int)peer.pid);
		e = -EINVAL;
		goto fail_fd;
	}
	if (fstat(memfd, &st) < 0 || st.st_size < (off_t)HAV_SHM_RING_OFFSET ||
	    (uint64_t)st.st_size != h.size || st.st_size > (off_t)(HAV_SHM_RING_OFFSET +
					      (size_t)HAV_SHM_CAP_MAX * sizeof(hav_shm_frame))) {
		snprintf(err, errlen, "pid %d: memfd size does not match the hello", (int)peer.pid);
		e = -EINVAL;
		goto fail_fd;
	}
	map = mmap(NULL, (size_t)st.st_size, PROT_READ | PROT_WRITE, MAP_SHARED, memfd, 0);
	if (map == MAP_FAILED) {
		e = -errno;
		snprintf(err, errlen, "pid %d: mmap: %s", (int)peer.pid, strerror(errno));
		goto fail_fd;
	}
	close(memfd); /* unchecked: the mapping holds the memory; the fd adds nothing */
	/* Copy first, then validate the copy: the producer may rewrite the header at any time.
	 * Only the bytes its header_size claims: a first-version producer's memory after them
	 * is not a header (the instrument stays unknown, whatever lies there). */
	memset(&copy, 0, sizeof copy);
	memcpy(&copy, map, HAV_SHM_HEADER_SIZE_V1);
	if (copy.header_size == sizeof copy)
		memcpy((char *)&copy + HAV_SHM_HEADER_SIZE_V1, (const char *)map +
		       HAV_SHM_HEADER_SIZE_V1, sizeof copy - HAV_SHM_HEADER_SIZE_V1);
	if ((e = geom_check(&copy, (size_t)st.st_size, err, errlen)) < 0)
		goto fail_map;
	memcpy(s->g.device_id, copy.device_id, sizeof s->g.device_id);
	memcpy(s->g.operator_id, copy.operator_id, sizeof s->g.operator_id);
	s->g.calib_time_s = copy.calib_time_s;
	s->g.calib_deviation_pct = copy.calib_time_s ? (double)copy.calib_deviation_pct : NAN;
	memcpy(s->g.sensor_model, copy.sensor_model, sizeof s->g.sensor_model);
	memcpy(s->g.sensitivity_mv, copy.sensitivity_mv, sizeof s->g.sensitivity_mv);
	s->g.mounting = copy.mounting;
	s->g.fs_hz = copy.fs_hz;
	s->g.range = copy.range;
	s->g.present = copy.present;
	memcpy(s->g.channel_map, copy.channel_map, sizeof s->g.channel_map);
	s->g.capacity = copy.capacity;
	s->g.pid = peer.pid;
	s->g.uid = peer.uid;
	s->g.gid = peer.gid;
	s->map = map;
	s->size = (size_t)st.st_size;
	s->prod = (hav_shm_prod *)((char *)map + HAV_SHM_PROD_OFFSET);
	s->cons = (hav_shm_cons *)((char *)map + HAV_SHM_CONS_OFFSET);
	s->ring = (const hav_shm_frame *)((const char *)map + HAV_SHM_RING_OFFSET);
	s->mask = copy.capacity - 1;
	/* Start where the producer is now: frames written before the attach was accepted count. */
	s->ridx = atomic_load_explicit(&s->prod->write_idx, memory_order_acquire);
	if (s->ridx > (uint64_t)copy.capacity) {
		snprintf(err, errlen, "pid %d: write index %llu before attach", (int)peer.pid,
			 (unsigned long long)s->ridx);
		e = -EINVAL;
		goto fail_map;
	}
	s->ridx = 0;
	atomic_store_explicit(&s->cons->read_idx, 0, memory_order_release);
	atomic_store_explicit(&s->cons->state, HAV_SHM_CONS_ATTACHED, memory_order_release);
	s->sock = conn;
	return 0;

fail_map:
	munmap(map, (size_t)st.st_size); /* unchecked: our own mapping; fails only on EINVAL */
	/* refused: nothing of the mapping left in s, which a hav_ingest_close would unmap again
	 * (found by tests/fuzz/fuzz_ingest) */
	memset(s, 0, sizeof *s);
	s->sock = -1;
	s->doorbell = -1;
	return e;
fail_fd:
	if (memfd >= 0)
		close(memfd); /* unchecked: refused already; a memfd's close loses nothing */
	return e;
}

void hav_ingest_lobby_init(hav_ingest_lobby *l)
{
	memset(l, 0, sizeof *l);
}

int hav_ingest_lobby_add(hav_ingest_lobby *l, int fd, const hav_ingest_peer *peer,
			 uint64_t now_ns, hav_ingest_waiting *evicted)
{
	int ev = 0;

	if (l->n == HAV_INGEST_WAIT_MAX) {
		*evicted = l->w[0];
		hav_ingest_lobby_remove(l, 0);
		ev = 1;
	}
	l->w[l->n++] = (hav_ingest_waiting){.fd = fd, .since_ns = now_ns, .peer = *peer};
	return ev;
}

void hav_ingest_lobby_remove(hav_ingest_lobby *l, unsigned i)
{
	if (i >= l->n)
		return;
	memmove(&l->w[i], &l->w[i + 1], (l->n - i - 1) * sizeof l->w[0]);
	l->n--;
}

int hav_ingest_lobby_expired(const hav_ingest_lobby *l, uint64_t now_ns)
{
	/* oldest first: only the first can be the first to expire */
	return l->n && now_ns - l->w[0].since_ns >= HAV_INGEST_HELLO_NS ? 0 : -1;
}

int hav_ingest_lobby_timeout_ms(const hav_ingest_lobby *l, uint64_t now_ns, int cap_ms)
{
	uint64_t left;

	if (!l->n)
		return cap_ms;
	if (now_ns - l->w[0].since_ns >= HAV_INGEST_HELLO_NS)
		return 0;
	left = HAV_INGEST_HELLO_NS - (now_ns - l->w[0].since_ns);
	/* rounded up: waking before the deadline would find nothing to do */
	left = (left + 999999u) / 1000000u;
	return left < (uint64_t)cap_ms ? (int)left : cap_ms;
}

void hav_ingest_lobby_close_all(hav_ingest_lobby *l)
{
	/* unchecked: sockets that never attached; their close loses nothing */
	for (unsigned i = 0; i < l->n; i++)
		close(l->w[i].fd);
	l->n = 0;
}

int hav_ingest_reply(int conn, int status, uint32_t slot, const char *msg, int doorbell)
{
	union { char buf[CMSG_SPACE(sizeof(int))]; struct cmsghdr align; } u;
	hav_shm_reply rep;
	struct iovec iov = {.iov_base = &rep, .iov_len = sizeof rep};
	struct msghdr m = {.msg_iov = &iov, .msg_iovlen = 1};

	memset(&rep, 0, sizeof rep);
	rep.magic = (uint32_t)HAV_SHM_MAGIC;
	rep.type = HAV_SHM_MSG_REPLY;
	rep.status = status;
	rep.slot = slot;
	snprintf(rep.message, sizeof rep.message, "%s", msg ? msg : "");
	if (doorbell >= 0) {
		struct cmsghdr *cm;
		memset(u.buf, 0, sizeof u.buf);
		m.msg_control = u.buf;
		m.msg_controllen = sizeof u.buf;
		cm = CMSG_FIRSTHDR(&m);
		cm->cmsg_level = SOL_SOCKET;
		cm->cmsg_type = SCM_RIGHTS;
		cm->cmsg_len = CMSG_LEN(sizeof(int));
		memcpy(CMSG_DATA(cm), &doorbell, sizeof(int));
	}
	return sendmsg(conn, &m, MSG_NOSIGNAL | MSG_DONTWAIT) == (ssize_t)sizeof rep ? 0 : -errno;
}

int hav_ingest_doorbell(hav_ingest_stream *s, uint32_t span_frames)
{
	if (!span_frames)
		return -EINVAL;
	s->doorbell = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
	if (s->doorbell < 0)
		return -errno;
	s->span_frames = span_frames;
	atomic_store_explicit(&s->cons->wake_idx, span_frames, memory_order_release);
	return 0;
}

uint64_t hav_ingest_pending(const hav_ingest_stream *s)
{
	uint64_t w = atomic_load_explicit(&s->prod->write_idx, memory_order_acquire);

	return w - s->ridx <= (uint64_t)s->mask + 1u ? w - s->ridx : 0;
}

uint64_t hav_ingest_dropped(const hav_ingest_stream *s)
{
	return atomic_load_explicit(&s->prod->dropped, memory_order_relaxed);
}

ssize_t hav_ingest_read(hav_ingest_stream *s, float *out, size_t max)
{
	return hav_ingest_read_at(s, out, max, 0);
}

ssize_t hav_ingest_read_at(hav_ingest_stream *s, float *out, size_t max, uint64_t now_ns)
{
	return hav_ingest_read_p(s, out, NULL, max, now_ns);
}

ssize_t hav_ingest_read_p(hav_ingest_stream *s, float *out, float *pressure, size_t max,
			  uint64_t now_ns)
{
	uint64_t w = atomic_load_explicit(&s->prod->write_idx, memory_order_acquire);
	uint64_t avail = w - s->ridx;
	size_t n, k;

	/* Free-running unsigned difference: backwards or beyond capacity is a broken producer. */
	if (avail > (uint64_t)s->mask + 1u) {
		s->fault = HAV_INGEST_BAD_INDEX;
		s->fault_at = s->ridx;
		return -EPROTO;
	}
	n = avail < (uint64_t)max ? (size_t)avail : max;
	for (k = 0; k < n; k++) {
		const volatile hav_shm_frame *f = &s->ring[(s->ridx + k) & s->mask];
		uint64_t seq = f->seq, t = f->t_ns;
		uint32_t flags = f->flags;
		float *o = out + 6 * k;

		if (seq != s->ridx + k) {
			s->fault = HAV_INGEST_BAD_SEQ;
			s->fault_at = s->ridx + k;
			n = k;
			break;
		}
		/* sample_t_ns is published as the span's time: a clock that runs backwards or is
		 * not CLOCK_MONOTONIC (hav_shm_abi.h) is a broken producer, not a sample value */
		if (t && (t < s->t_prev_ns ||
			  (now_ns && t > now_ns && t - now_ns > HAV_SHM_T_AHEAD_MAX_NS))) {
			s->fault = t < s->t_prev_ns ? HAV_INGEST_BAD_TIME : HAV_INGEST_FUTURE_TIME;
			s->fault_at = s->ridx + k;
			s->fault_t_ns = t;
			n = k;
			break;
		}
		if (t)
			s->t_prev_ns = t;
		uint64_t bad0 = s->nonfinite + s->bad_pressure;
		for (int c = 0; c < 6; c++) {
			float v = f->a[c];
			if (!((s->g.present >> c) & 1u)) {
				o[c] = 0.0f;
				continue;
			}
			if ((flags & HAV_SHM_FRAME_FAULT) || !(fabsf(v) <= HAV_SHM_ABS_MAX)) {
				v = NAN;
				s->nonfinite++;
			}
			o[c] = v;
		}
		/* an optional second sensor: a bad value loses the value, not the frame */
		if (flags & HAV_SHM_FRAME_PRESSURE) {
			float pa = f->pressure_pa;
			if (!(pa >= HAV_SHM_PRESSURE_MIN && pa <= HAV_SHM_PRESSURE_MAX)) {
				pa = NAN;
				s->bad_pressure++;
			}
			if (pressure)
				pressure[k] = pa;
		} else if (pressure) {
			pressure[k] = NAN;
		}
		/* one FAULT frame of three channels is one bad frame, not three */
		if (s->nonfinite + s->bad_pressure != bad0)
			s->bad_frames++;
		s->last_t_ns = t;
	}
	s->ridx += n;
	s->frames += n;
	atomic_store_explicit(&s->cons->read_idx, s->ridx, memory_order_release);
	if (s->span_frames)
		atomic_store_explicit(&s->cons->wake_idx,
				      (s->ridx / s->span_frames + 1) * s->span_frames,
				      memory_order_release);
	if (s->fault != HAV_INGEST_OK)
		return -EPROTO;
	return (ssize_t)n;
}

int hav_ingest_check(hav_ingest_stream *s)
{
	hav_shm_hello h;
	ssize_t r;

	for (;;) {
		r = recv(s->sock, &h, sizeof h, MSG_DONTWAIT);
		if (r == (ssize_t)sizeof h && h.magic == (uint32_t)HAV_SHM_MAGIC &&
		    h.type == HAV_SHM_MSG_BYE)
			return 1;
		if (r > 0)
			return -EPROTO;
		if (r == 0)
			return -EPIPE;
		if (errno == EINTR)
			continue;
		if (errno == EAGAIN || errno == EWOULDBLOCK)
			return 0;
		return -EPIPE;
	}
}

void hav_ingest_close(hav_ingest_stream *s)
{
	/* unchecked: munmap of our own mapping fails only on EINVAL, and the close of a
	 * socket or an eventfd loses nothing */
	if (s->map) {
		atomic_store_explicit(&s->cons->state, HAV_SHM_CONS_NONE, memory_order_release);
		munmap(s->map, s->size);
	}
	if (s->sock >= 0)
		close(s->sock);
	if (s->doorbell >= 0)
		close(s->doorbell);
	s->map = NULL;
	s->sock = -1;
	s->doorbell = -1;
}
