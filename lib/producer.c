// SPDX-License-Identifier: MIT
// Producer side of the havd shared-memory ingest (see hav_producer.h, hav_shm_abi.h).
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>

#include <havtune/ids.h>
#include <havtune/producer.h>

struct hav_producer {
	int sock;
	void *map;
	size_t size;
	hav_shm_header *hdr;
	hav_shm_prod *prod;
	hav_shm_cons *cons;
	hav_shm_frame *ring;
	uint32_t mask;
	uint64_t widx;        /* private copy of write_idx */
	uint64_t last_check_ns;
	int gone;
	int doorbell;         /* eventfd from havd, or -1 */
};

static uint64_t now_ns(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (uint64_t)ts.tv_sec * UINT64_C(1000000000) + (uint64_t)ts.tv_nsec;
}

const char *hav_producer_default_socket(char *buf, size_t len)
{
	const char *dir = getenv("HAV_RUNTIME_DIR");

	if (!dir || !*dir)
		dir = "/run/havd";
	snprintf(buf, len, "%s/%s", dir, HAV_SHM_SOCKET_NAME);
	return buf;
}

void hav_producer_config_default(hav_producer_config *c, const char *device_id, double fs_hz)
{
	memset(c, 0, sizeof *c);
	c->device_id = device_id;
	c->fs_hz = fs_hz;
	c->present = 0x3fu;
	for (int i = 0; i < HAV_SHM_SLOTS; i++)
		c->channel_map[i] = i;
	c->timeout_s = 2.0;
}

static uint32_t default_capacity(double fs_hz)
{
	uint32_t cap = HAV_SHM_CAP_MIN;

	while (cap < HAV_SHM_CAP_MAX && (double)cap < 2.0 * fs_hz)
		cap <<= 1;
	return cap;
}

static int check_config(const hav_producer_config *c, char *err, size_t errlen)
{
	uint32_t cap = c->capacity ? c->capacity : default_capacity(c->fs_hz);

	if (!(c->timeout_s > 0.0 && c->timeout_s <= 3600.0)) {
		snprintf(err, errlen, "timeout_s: %g is out of range (expected 0 to 3600)", c->timeout_s);
		return -EINVAL;
	}
	return hav_shm_stream_check(c->device_id, c->fs_hz, c->range, c->present, cap, err, errlen);
}


static int connect_daemon(const char *path, double timeout_s, char *err, size_t errlen)
{
	struct sockaddr_un sa;
	struct timeval tv;
	int fd;

	if (strlen(path) >= sizeof sa.sun_path) {
		snprintf(err, errlen, "socket: path \"%s\" is too long", path);
		return -EINVAL;
	}
	fd = socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0);
	if (fd < 0) {
		snprintf(err, errlen, "socket: %s", strerror(errno));
		return -errno;
	}
	memset(&sa, 0, sizeof sa);
	sa.sun_family = AF_UNIX;
	memcpy(sa.sun_path, path, strlen(path) + 1);
	tv.tv_sec = (time_t)timeout_s;
	tv.tv_usec = (suseconds_t)((timeout_s - (double)tv.tv_sec) * 1e6);
	if (!tv.tv_sec && !tv.tv_usec)
		tv.tv_usec = 1; /* a zero timeval is no timeout at all, not the shortest one */
	/* Before connect(2): an AF_UNIX connect to a listener whose backlog is full (a havd that
	 * stopped accepting) waits for as long as SO_SNDTIMEO allows, forever without it, and
	 * then fails with EAGAIN; a non-blocking connect would not help, it fails at once. The
	 * receive timeout bounds the wait for havd's answer to the hello. */
	if (setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv) < 0 ||
	    setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv) < 0) {
		int e = errno;
		snprintf(err, errlen, "%s: socket timeout of %g s: %s", path, timeout_s,
			 strerror(e));
		close(fd); /* unchecked: a socket that never connected */
		return -e;
	}
	if (connect(fd, (struct sockaddr *)&sa, sizeof sa) < 0) {
		int e = errno;
		if (e == EAGAIN)
			snprintf(err, errlen, "%s: connect timed out after %g s (havd accepts no "
				 "connection: its backlog is full)", path, timeout_s);
		else
			snprintf(err, errlen, "%s: %s (is havd running?)", path, strerror(e));
		close(fd); /* unchecked: as above */
		return e == EAGAIN ? -ETIMEDOUT : -e;
	}
	return fd;
}

static int send_hello(int sock, int memfd, uint64_t size)
{
	hav_shm_hello h = {.magic = (uint32_t)HAV_SHM_MAGIC, .type = HAV_SHM_MSG_HELLO,
			   .version = HAV_SHM_VERSION, .size = size};
	union { char buf[CMSG_SPACE(sizeof(int))]; struct cmsghdr align; } u;
	struct iovec iov = {.iov_base = &h, .iov_len = sizeof h};
	struct msghdr m = {.msg_iov = &iov, .msg_iovlen = 1, .msg_control = u.buf,
			   .msg_controllen = sizeof u.buf};
	struct cmsghdr *cm;

	memset(u.buf, 0, sizeof u.buf);
	cm = CMSG_FIRSTHDR(&m);
	cm->cmsg_level = SOL_SOCKET;
	cm->cmsg_type = SCM_RIGHTS;
	cm->cmsg_len = CMSG_LEN(sizeof(int));
	memcpy(CMSG_DATA(cm), &memfd, sizeof(int));
	return sendmsg(sock, &m, MSG_NOSIGNAL) == (ssize_t)sizeof h ? 0 : -errno;
}

static ssize_t recv_reply(int sock, hav_shm_reply *rep, int *doorbell)
{
	union { char buf[CMSG_SPACE(sizeof(int))]; struct cmsghdr align; } u;
	struct iovec iov = {.iov_base = rep, .iov_len = sizeof *rep};
	struct msghdr m = {.msg_iov = &iov, .msg_iovlen = 1, .msg_control = u.buf,
			   .msg_controllen = sizeof u.buf};
	struct cmsghdr *cm;
	ssize_t r = recvmsg(sock, &m, MSG_CMSG_CLOEXEC);

	for (cm = CMSG_FIRSTHDR(&m); r >= 0 && cm; cm = CMSG_NXTHDR(&m, cm))
		if (cm->cmsg_level == SOL_SOCKET && cm->cmsg_type == SCM_RIGHTS &&
		    cm->cmsg_len >= CMSG_LEN(sizeof(int)))
			memcpy(doorbell, CMSG_DATA(cm), sizeof(int));
	return r;
}

hav_producer *hav_producer_attach(const hav_producer_config *c, char *err, size_t errlen)
{
	return hav_producer_attach_as(c, NULL, err, errlen);
}

hav_producer *hav_producer_attach_as(const hav_producer_config *c, const char *operator_id,
				     char *err, size_t errlen)
{
	return hav_producer_attach_cal(c, operator_id, NULL, err, errlen);
}

hav_producer *hav_producer_attach_cal(const hav_producer_config *c, const char *operator_id,
				      const hav_producer_calibration *cal, char *err,
				      size_t errlen)
{
	return hav_producer_attach_instr(c, operator_id, cal, NULL, err, errlen);
}

/* The instrument as the header carries it, checked by the ABI's rule (err names the field;
 * a model too long for the field fails it too). A sensitivity beyond float's range (or
 * non-finite) becomes NaN, which the rule refuses, rather than being cast. */
static int instrument_fill(const hav_producer_instrument *ins, char model[HAV_SHM_SENSOR_MODEL_MAX],
			   float sens[3], uint32_t *mounting, char *err, size_t errlen)
{
	const char *m = ins->sensor_model ? ins->sensor_model : "";
	int e;

	for (int i = 0; i < 3; i++)
		sens[i] = isfinite(ins->sensitivity_mv[i]) && fabs(ins->sensitivity_mv[i]) <= 1e30
				  ? (float)ins->sensitivity_mv[i] : NAN;
	*mounting = ins->mounting;
	if ((e = hav_shm_instrument_check(m, strlen(m) + 1, sens, *mounting, err, errlen)) < 0)
		return e;
	memcpy(model, m, strlen(m) + 1);
	return 0;
}

hav_producer *hav_producer_attach_instr(const hav_producer_config *c, const char *operator_id,
					const hav_producer_calibration *cal,
					const hav_producer_instrument *ins, char *err,
					size_t errlen)
{
	char model[HAV_SHM_SENSOR_MODEL_MAX] = "";
	float sens[3] = {0.0f, 0.0f, 0.0f};
	uint32_t mounting = HAV_SHM_MOUNT_UNKNOWN;
	uint32_t cal_t = 0;
	float cal_dev = 0.0f;
	hav_producer *p = NULL;
	hav_shm_reply rep;
	char pathbuf[256];
	const char *path;
	uint32_t cap;
	size_t size;
	ssize_t r;
	int memfd = -1, e;

	if (!c || !err) {
		errno = EINVAL;
		return NULL;
	}
	if ((e = check_config(c, err, errlen)) < 0)
		goto fail;
	if (operator_id && *operator_id && !hav_operator_id_valid(operator_id)) {
		char esc[HAV_DEVICE_ID_ESCAPED_SIZE];
		/* a length, not an error: this size holds the escape of any ABI field */
		(void)hav_device_id_escape(esc, sizeof esc, operator_id, HAV_SHM_OPERATOR_MAX);
		snprintf(err, errlen, "operator_id: \"%s\" is not " HAV_OPERATOR_ID_RULE, esc);
		e = -EINVAL;
		goto fail;
	}
	if (cal && cal->time_s) {
		if (cal->time_s < 0 || cal->time_s > (int64_t)UINT32_MAX) {
			snprintf(err, errlen, "calibration time_s: %lld is out of range (expected 0 "
				 "to %u)", (long long)cal->time_s, UINT32_MAX);
			e = -EINVAL;
			goto fail;
		}
		cal_t = (uint32_t)cal->time_s;
		/* one beyond float's range (or non-finite) is refused below, never cast */
		cal_dev = isfinite(cal->deviation_pct) && fabs(cal->deviation_pct) <= 1e6
				  ? (float)cal->deviation_pct : NAN;
		if ((e = hav_shm_calib_check(cal_t, cal_dev, (int64_t)time(NULL), err, errlen)) < 0)
			goto fail;
	}
	if (ins && (e = instrument_fill(ins, model, sens, &mounting, err, errlen)) < 0)
		goto fail;
	cap = c->capacity ? c->capacity : default_capacity(c->fs_hz);
	size = HAV_SHM_RING_OFFSET + (size_t)cap * sizeof(hav_shm_frame);
	p = calloc(1, sizeof *p);
	if (!p) {
		e = -ENOMEM;
		snprintf(err, errlen, "out of memory");
		goto fail;
	}
	p->sock = -1;
	p->doorbell = -1;
	memfd = memfd_create("havd-ring", MFD_CLOEXEC | MFD_ALLOW_SEALING);
	if (memfd < 0 || ftruncate(memfd, (off_t)size) < 0) {
		e = -errno;
		snprintf(err, errlen, "memfd: %s", strerror(errno));
		goto fail_p;
	}
	p->map = mmap(NULL, size, PROT_READ | PROT_WRITE, MAP_SHARED, memfd, 0);
	if (p->map == MAP_FAILED) {
		e = -errno;
		p->map = NULL;
		snprintf(err, errlen, "mmap: %s", strerror(errno));
		goto fail_fd;
	}
	p->size = size;
	p->hdr = p->map;
	p->prod = (hav_shm_prod *)((char *)p->map + HAV_SHM_PROD_OFFSET);
	p->cons = (hav_shm_cons *)((char *)p->map + HAV_SHM_CONS_OFFSET);
	p->ring = (hav_shm_frame *)((char *)p->map + HAV_SHM_RING_OFFSET);
	p->mask = cap - 1;
	p->hdr->magic = HAV_SHM_MAGIC;
	p->hdr->version = HAV_SHM_VERSION;
	p->hdr->header_size = sizeof(hav_shm_header);
	p->hdr->frame_size = sizeof(hav_shm_frame);
	p->hdr->capacity = cap;
	p->hdr->ring_offset = HAV_SHM_RING_OFFSET;
	p->hdr->total_size = size;
	p->hdr->fs_hz = c->fs_hz;
	p->hdr->range = c->range;
	p->hdr->present = c->present;
	for (int i = 0; i < HAV_SHM_SLOTS; i++)
		p->hdr->channel_map[i] = (int8_t)((c->present >> i) & 1u ? c->channel_map[i] : -1);
	snprintf(p->hdr->device_id, sizeof p->hdr->device_id, "%s", c->device_id);
	p->hdr->producer_start_ns = now_ns();
	if (operator_id)
		snprintf(p->hdr->operator_id, sizeof p->hdr->operator_id, "%s", operator_id);
	p->hdr->calib_time_s = cal_t;
	p->hdr->calib_deviation_pct = cal_dev;
	/* the memfd starts zeroed: reserved1 stays 0 */
	memcpy(p->hdr->sensor_model, model, sizeof p->hdr->sensor_model);
	memcpy(p->hdr->sensitivity_mv, sens, sizeof p->hdr->sensitivity_mv);
	p->hdr->mounting = mounting;
	/* Sealed so that havd's mapping can never be truncated under it (SIGBUS). */
	if (fcntl(memfd, F_ADD_SEALS, F_SEAL_SHRINK | F_SEAL_GROW | F_SEAL_SEAL) < 0) {
		e = -errno;
		snprintf(err, errlen, "memfd seals: %s", strerror(errno));
		goto fail_map;
	}
	path = c->socket_path ? c->socket_path : hav_producer_default_socket(pathbuf, sizeof pathbuf);
	p->sock = connect_daemon(path, c->timeout_s, err, errlen);
	if (p->sock < 0) {
		e = p->sock;
		goto fail_map;
	}
	if ((e = send_hello(p->sock, memfd, size)) < 0) {
		snprintf(err, errlen, "%s: send: %s", path, strerror(-e));
		goto fail_sock;
	}
	r = recv_reply(p->sock, &rep, &p->doorbell);
	if (r != (ssize_t)sizeof rep || rep.magic != (uint32_t)HAV_SHM_MAGIC ||
	    rep.type != HAV_SHM_MSG_REPLY) {
		e = r < 0 && (errno == EAGAIN || errno == EWOULDBLOCK) ? -ETIMEDOUT : -EPROTO;
		snprintf(err, errlen, "%s: %s", path,
			 e == -ETIMEDOUT ? "no answer from havd" : "bad answer from havd");
		goto fail_sock;
	}
	if (rep.status < 0) {
		rep.message[sizeof rep.message - 1] = 0;
		e = rep.status;
		snprintf(err, errlen, "%s: refused: %s", path, rep.message);
		goto fail_sock;
	}
	close(memfd); /* unchecked: the mapping holds the memory; the fd adds nothing */
	p->last_check_ns = now_ns();
	return p;

	/* unwinding: e is the failure reported; these closes and munmap cannot add to it */
fail_sock:
	if (p->doorbell >= 0)
		close(p->doorbell);
	close(p->sock);
fail_map:
	munmap(p->map, size);
fail_fd:
	close(memfd);
fail_p:
	free(p);
fail:
	errno = -e;
	return NULL;
}

int hav_producer_alive(hav_producer *p)
{
	char b;
	ssize_t r;

	if (!p || p->gone)
		return 0;
	r = recv(p->sock, &b, 1, MSG_DONTWAIT | MSG_PEEK);
	if (r == 0 || (r < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR))
		p->gone = 1;
	return !p->gone;
}

ssize_t hav_producer_write(hav_producer *p, const float *frames, const uint64_t *t_ns, size_t n,
			   uint32_t flags)
{
	return hav_producer_write_p(p, frames, t_ns, NULL, n, flags);
}

ssize_t hav_producer_write_p(hav_producer *p, const float *frames, const uint64_t *t_ns,
			     const float *pressure_pa, size_t n, uint32_t flags)
{
	uint64_t ridx, now, free_frames;
	size_t k, take;

	if (!p || (!frames && n))
		return -EINVAL;
	now = now_ns();
	if (now - p->last_check_ns > UINT64_C(100000000)) {
		p->last_check_ns = now;
		hav_producer_alive(p);
	}
	if (p->gone)
		return -EPIPE;
	ridx = atomic_load_explicit(&p->cons->read_idx, memory_order_acquire);
	/* read_idx is havd's, but a stale or wild value must not let us overwrite unread frames. */
	free_frames = p->widx - ridx <= p->mask + 1u ? p->mask + 1u - (p->widx - ridx) : 0;
	take = n < free_frames ? n : (size_t)free_frames;
	for (k = 0; k < take; k++) {
		hav_shm_frame *f = &p->ring[(p->widx + k) & p->mask];
		f->t_ns = t_ns ? t_ns[k] : now;
		f->seq = p->widx + k;
		memcpy(f->a, frames + 6 * k, sizeof f->a);
		/* the flag says whether pressure_pa is a measurement; 0 otherwise, as an older
		 * producer leaves the field */
		if (pressure_pa && !isnan(pressure_pa[k])) {
			f->pressure_pa = pressure_pa[k];
			f->flags = flags | HAV_SHM_FRAME_PRESSURE;
		} else {
			f->pressure_pa = 0.0f;
			f->flags = flags & ~(uint32_t)HAV_SHM_FRAME_PRESSURE;
		}
	}
	p->widx += take;
	atomic_store_explicit(&p->prod->write_idx, p->widx, memory_order_release);
	if (take && p->doorbell >= 0) {
		uint64_t wake = atomic_load_explicit(&p->cons->wake_idx, memory_order_acquire);
		uint64_t one = 1;
		/* wrap-safe "old < wake <= new": a span completed in this write */
		if (wake - (p->widx - take) - 1 < (uint64_t)take &&
		    write(p->doorbell, &one, sizeof one) < 0) {
			/* unchecked: the eventfd is full only when havd has rings unread, so it
			 * is being woken anyway; and havd reads the ring every period */
		}
	}
	atomic_store_explicit(&p->prod->heartbeat_ns, now, memory_order_relaxed);
	if (take < n)
		atomic_fetch_add_explicit(&p->prod->dropped, (uint64_t)(n - take), memory_order_relaxed);
	return (ssize_t)take;
}

uint64_t hav_producer_dropped(const hav_producer *p)
{
	return p ? atomic_load_explicit(&p->prod->dropped, memory_order_relaxed) : 0;
}

uint64_t hav_producer_pending(const hav_producer *p)
{
	uint64_t r;

	if (!p)
		return 0;
	r = atomic_load_explicit(&p->cons->read_idx, memory_order_acquire);
	return p->widx - r <= p->mask + 1u ? p->widx - r : 0;
}

int hav_producer_drain(hav_producer *p, double timeout_s)
{
	uint64_t t0 = now_ns();

	if (!p || !(timeout_s >= 0.0))
		return -EINVAL;
	while (hav_producer_pending(p)) {
		if (!hav_producer_alive(p))
			return -EPIPE;
		if ((double)(now_ns() - t0) * 1e-9 > timeout_s)
			return -ETIMEDOUT;
		usleep(1000);
	}
	return 0;
}

void *hav_producer_shm(hav_producer *p, size_t *size)
{
	if (size)
		*size = p ? p->size : 0;
	return p ? p->map : NULL;
}

int hav_producer_detach(hav_producer *p)
{
	hav_shm_hello bye = {.magic = (uint32_t)HAV_SHM_MAGIC, .type = HAV_SHM_MSG_BYE,
			     .version = HAV_SHM_VERSION};
	int rc = 0;

	if (!p)
		return 0;
	if (!p->gone && send(p->sock, &bye, sizeof bye, MSG_NOSIGNAL | MSG_DONTWAIT) < 0)
		rc = -errno;
	/* unchecked: the close of a socket or an eventfd loses nothing, munmap of our own
	 * mapping fails only on EINVAL */
	close(p->sock);
	if (p->doorbell >= 0)
		close(p->doorbell);
	munmap(p->map, p->size);
	free(p);
	return rc;
}
