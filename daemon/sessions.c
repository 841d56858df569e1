// SPDX-License-Identifier: MIT
// Operator sessions and their partial exposures (sessions.h).
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <havtune/ids.h>

#include "crc32.h"
#include "journal.h"
#include "sessions.h"
#include "statefile.h"

#define FILE_NAME "sessions.state"
#define FILE_MAGIC "HAVSES01"
#define FILE_VERSION 2u
/* Version 1's records end before the partial's mode_s (its last member, followed by the
 * record's instrument chain): read as a prefix, the modes' times zero and the chain none
 * (neither was kept then). */
#define V1_RECORD_SIZE (offsetof(struct file_rec, p) + offsetof(hav_partial, mode_s))

struct holder {
	char device_id[64];
	char operator_id[64];
};

/* On disk (host byte order: the file never leaves the host that wrote it). */
struct file_head {
	char magic[8];
	uint32_t version;
	uint32_t n_sessions;
	uint32_t n_holders;
	uint32_t record_size;
	uint32_t crc;          /* CRC-32 of everything after the header */
	uint32_t reserved;
};

struct file_rec {
	char device_id[64];
	char operator_id[64];
	int32_t day;
	uint32_t active;
	double run_ahv;
	hav_partial p;
	hav_session_instr instr;
};

struct hav_sessions {
	char path[512];        /* "" for a memory table */
	int changed;
	size_t n;
	hav_session s[HAV_SESSIONS_MAX];
	size_t nh;
	struct holder h[HAV_SESSIONS_HOLDERS];
};


static int terminated(const char *f, size_t n)
{
	return memchr(f, 0, n) != NULL;
}

/* A chain as the shm ABI's rules have it (an older file's zeros: none); a check's deviation
 * is NaN exactly when there is none. */
static int instr_ok(hav_session_instr *c)
{
	char why[8];

	if (!c->calib_time_s && c->calib_deviation_pct == 0)
		c->calib_deviation_pct = NAN; /* version 1's zeros: none */
	if (c->calib_time_s < 0 || c->calib_time_s > (int64_t)UINT32_MAX ||
	    (c->calib_time_s == 0) != isnan(c->calib_deviation_pct))
		return 0;
	/* the check's time is not compared with the clock: the file was written before now */
	return hav_shm_calib_check((uint32_t)c->calib_time_s,
				   c->calib_time_s ? (float)c->calib_deviation_pct : 0.0f,
				   INT64_MAX - HAV_SHM_CALIB_AHEAD_S, why, sizeof why) == 0 &&
	       hav_shm_instrument_check(c->sensor_model, sizeof c->sensor_model, c->sensitivity_mv,
					c->mounting, why, sizeof why) == 0;
}

static int load(hav_sessions *s, int fd, char *warn, size_t warnlen)
{
	struct stat st;
	struct file_head h;
	const size_t max = sizeof h + HAV_SESSIONS_MAX * sizeof(struct file_rec) +
			   HAV_SESSIONS_HOLDERS * sizeof(struct holder);

	if (fstat(fd, &st) < 0 || !S_ISREG(st.st_mode)) {
		snprintf(warn, warnlen, "not a regular file");
		return -EINVAL;
	}
	if ((size_t)st.st_size < sizeof h || (size_t)st.st_size > max) {
		snprintf(warn, warnlen, "size %lld bytes is not that of a sessions file",
			 (long long)st.st_size);
		return -EINVAL;
	}
	size_t size = (size_t)st.st_size;
	char *buf = malloc(size);
	if (!buf) {
		snprintf(warn, warnlen, "out of memory");
		return -ENOMEM;
	}
	int rc = -EINVAL;
	if (pread(fd, buf, size, 0) != (ssize_t)size) {
		snprintf(warn, warnlen, "short read");
		goto out;
	}
	memcpy(&h, buf, sizeof h);
	if (memcmp(h.magic, FILE_MAGIC, sizeof h.magic) ||
	    !((h.version == FILE_VERSION && h.record_size == sizeof(struct file_rec)) ||
	      (h.version == 1 && h.record_size == V1_RECORD_SIZE))) {
		snprintf(warn, warnlen, "bad magic, version or record size");
		goto out;
	}
	const size_t rsize = h.record_size;
	if (h.n_sessions > HAV_SESSIONS_MAX || h.n_holders > HAV_SESSIONS_HOLDERS ||
	    size != sizeof h + h.n_sessions * rsize + h.n_holders * sizeof(struct holder)) {
		snprintf(warn, warnlen, "counts do not match the file's size");
		goto out;
	}
	if (hav_crc32(buf + sizeof h, size - sizeof h) != h.crc) {
		snprintf(warn, warnlen, "CRC mismatch (torn or altered)");
		goto out;
	}
	const char *q = buf + sizeof h;
	for (uint32_t i = 0; i < h.n_sessions; i++, q += rsize) {
		struct file_rec r;
		memset(&r, 0, sizeof r);
		memcpy(&r, q, rsize);
		if (!terminated(r.device_id, sizeof r.device_id) ||
		    !terminated(r.operator_id, sizeof r.operator_id) ||
		    !hav_device_id_valid(r.device_id) ||
		    !(hav_operator_id_valid(r.operator_id) || !strcmp(r.operator_id, HAV_OPERATOR_UNASSIGNED)) ||
		    !hav_journal_day_valid(r.day) || r.active > 1 || !isfinite(r.run_ahv) || r.run_ahv < 0 ||
		    hav_partial_check(&r.p, 86400.0 + 3600.0) < 0 || !instr_ok(&r.instr)) {
			snprintf(warn, warnlen, "record %u is not plausible", (unsigned)i + 1);
			goto out;
		}
		hav_session *e = &s->s[i];
		memcpy(e->device_id, r.device_id, sizeof e->device_id);
		memcpy(e->operator_id, r.operator_id, sizeof e->operator_id);
		e->day = r.day;
		e->p = r.p;
		e->run_ahv = r.run_ahv;
		e->active = (int)r.active;
		e->instr = r.instr;
		e->dirty = 1; /* published again after a restart */
	}
	for (uint32_t i = 0; i < h.n_holders; i++, q += sizeof(struct holder)) {
		struct holder hd;
		memcpy(&hd, q, sizeof hd);
		if (!terminated(hd.device_id, sizeof hd.device_id) ||
		    !terminated(hd.operator_id, sizeof hd.operator_id) ||
		    !hav_device_id_valid(hd.device_id) || !hav_operator_id_valid(hd.operator_id)) {
			snprintf(warn, warnlen, "assignment %u is not plausible", (unsigned)i + 1);
			goto out;
		}
		s->h[i] = hd;
	}
	s->n = h.n_sessions;
	s->nh = h.n_holders;
	rc = 0;
out:
	free(buf);
	if (rc < 0) {
		s->n = 0;
		s->nh = 0;
		memset(s->s, 0, sizeof s->s);
	}
	return rc;
}

hav_sessions *hav_sessions_open(const char *dir, char *warn, size_t warnlen)
{
	hav_sessions *s = calloc(1, sizeof *s);
	char why[160];

	if (warnlen)
		warn[0] = 0;
	if (!s || !dir)
		return s;
	if ((size_t)snprintf(s->path, sizeof s->path, "%s/" FILE_NAME, dir) >= sizeof s->path) {
		snprintf(warn, warnlen, "%s/" FILE_NAME ": path too long (kept in memory only)", dir);
		s->path[0] = 0;
		return s;
	}
	/* a link planted in the state directory is not read through, a FIFO not waited on
	 * (statefile.h): either is set aside like a bad file */
	int rc, fd = hav_statefile_open(s->path, O_RDONLY, why, sizeof why);
	if (fd == -ENOENT)
		return s;
	if (fd < 0 && fd != -EINVAL) {
		snprintf(warn, warnlen, "%s (starting with no sessions)", why);
		return s;
	}
	if (fd >= 0) {
		rc = load(s, fd, why, sizeof why);
		close(fd); /* unchecked: read only */
	} else {
		/* "PATH: a FIFO, not a regular file": the reason without its path */
		const char *r = strstr(why, ": ");
		memmove(why, r ? r + 2 : why, strlen(r ? r + 2 : why) + 1);
		rc = -EINVAL;
	}
	if (rc < 0) {
		char bad[520];
		snprintf(bad, sizeof bad, "%s.bad", s->path);
		int mv = rename(s->path, bad);
		snprintf(warn, warnlen, "%s: %s: %s (starting with no sessions)", s->path, why,
			 mv == 0 ? "set aside as " FILE_NAME ".bad" : "could not be set aside");
		s->changed = 1;
	}
	return s;
}

void hav_sessions_close(hav_sessions *s)
{
	free(s);
}

static struct holder *holder_find(const hav_sessions *s, const char *device_id)
{
	for (size_t i = 0; i < s->nh; i++)
		if (!strcmp(s->h[i].device_id, device_id))
			return (struct holder *)&s->h[i];
	return NULL;
}

/* The oldest assignment (the table is in the order they were made) of a device that has no
 * session here: one never measured in the days kept. -1 when there is none. */
static long holder_unmeasured(const hav_sessions *s)
{
	for (size_t i = 0; i < s->nh; i++) {
		size_t k = 0;
		while (k < s->n && strcmp(s->s[k].device_id, s->h[i].device_id))
			k++;
		if (k == s->n)
			return (long)i;
	}
	return -1;
}

static void holder_drop(hav_sessions *s, size_t i)
{
	memmove(&s->h[i], &s->h[i + 1], (s->nh - i - 1) * sizeof s->h[0]);
	s->nh--;
}

int hav_sessions_assign(hav_sessions *s, const char *device_id, const char *operator_id,
			char *dropped, size_t droppedlen)
{
	if (dropped && droppedlen)
		dropped[0] = 0;
	if (!s || !device_id || !operator_id || !hav_device_id_valid(device_id) ||
	    !hav_operator_id_valid(operator_id))
		return -EINVAL;
	struct holder *h = holder_find(s, device_id);
	if (!h) {
		/* full: the oldest assignment of a device never measured gives way (a flood of
		 * assignments of made-up devices, from anyone on an unsecured domain, must not
		 * lock out the tools that stream), never a device with a session */
		long old = s->nh == HAV_SESSIONS_HOLDERS ? holder_unmeasured(s) : -1;
		if (s->nh == HAV_SESSIONS_HOLDERS && old < 0)
			return -ENOSPC;
		if (old >= 0) {
			if (dropped && droppedlen)
				snprintf(dropped, droppedlen, "%s", s->h[old].device_id);
			holder_drop(s, (size_t)old);
		}
		h = &s->h[s->nh++];
		snprintf(h->device_id, sizeof h->device_id, "%s", device_id);
	}
	snprintf(h->operator_id, sizeof h->operator_id, "%s", operator_id);
	s->changed = 1;
	return 0;
}

int hav_sessions_release(hav_sessions *s, const char *device_id)
{
	struct holder *h = s && device_id ? holder_find(s, device_id) : NULL;
	if (!h)
		return -ENOENT;
	holder_drop(s, (size_t)(h - s->h)); /* the rest keep their order: oldest first */
	s->changed = 1;
	return 0;
}

const char *hav_sessions_holder(const hav_sessions *s, const char *device_id,
				const char *producer_op)
{
	const struct holder *h = s && device_id ? holder_find(s, device_id) : NULL;
	if (h)
		return h->operator_id;
	if (producer_op && *producer_op && hav_operator_id_valid(producer_op))
		return producer_op;
	return HAV_OPERATOR_UNASSIGNED;
}

hav_session *hav_sessions_add(hav_sessions *s, const char *device_id, const char *producer_op,
			      int32_t day, const double span_ahw[3], double span_s, int triggered,
			      unsigned flags, unsigned mode, double run_ahv,
			      const hav_session_instr *instr)
{
	if (!s || !device_id || !hav_device_id_valid(device_id) || !hav_journal_day_valid(day)) {
		errno = EINVAL;
		return NULL;
	}
	const char *op = hav_sessions_holder(s, device_id, producer_op);
	hav_session *e = NULL;
	for (size_t i = 0; i < s->n; i++) {
		hav_session *x = &s->s[i];
		if (x->day != day || strcmp(x->device_id, device_id))
			continue;
		if (!strcmp(x->operator_id, op))
			e = x;
		else if (x->active) {
			x->active = 0; /* the tool changed hands */
			x->dirty = 1;
		}
	}
	if (!e) {
		if (s->n == HAV_SESSIONS_MAX) {
			errno = ENOSPC;
			return NULL;
		}
		e = &s->s[s->n++];
		memset(e, 0, sizeof *e);
		snprintf(e->device_id, sizeof e->device_id, "%s", device_id);
		snprintf(e->operator_id, sizeof e->operator_id, "%s", op);
		e->day = day;
		e->instr.calib_deviation_pct = NAN;
	}
	if (hav_partial_add(&e->p, span_ahw, span_s, triggered, flags, mode) < 0) {
		errno = EINVAL;
		return NULL;
	}
	e->run_ahv = isfinite(run_ahv) && run_ahv >= 0 ? run_ahv : 0.0;
	if (instr)
		e->instr = *instr;
	e->active = 1;
	e->dirty = 1;
	s->changed = 1;
	return e;
}

size_t hav_sessions_count(const hav_sessions *s)
{
	return s ? s->n : 0;
}

hav_session *hav_sessions_at(hav_sessions *s, size_t i)
{
	return s && i < s->n ? &s->s[i] : NULL;
}

int hav_sessions_idle(hav_sessions *s, const char *device_id)
{
	int k = 0;
	for (size_t i = 0; s && i < s->n; i++)
		if (s->s[i].active && !strcmp(s->s[i].device_id, device_id)) {
			s->s[i].active = 0;
			s->s[i].run_ahv = 0.0;
			s->s[i].dirty = 1;
			s->changed = 1;
			k++;
		}
	return k;
}

/* Remove the sessions for which drop() says so, keeping the order of the rest. */
static int remove_if(hav_sessions *s, int (*drop)(const hav_session *, const char *, int32_t),
		     const char *pattern, int32_t today)
{
	size_t w = 0;
	int k = 0;
	for (size_t i = 0; i < s->n; i++) {
		if (drop(&s->s[i], pattern, today)) {
			k++;
			continue;
		}
		if (w != i)
			s->s[w] = s->s[i];
		w++;
	}
	s->n = w;
	if (k)
		s->changed = 1;
	return k;
}

static int old_day(const hav_session *e, const char *pattern, int32_t today)
{
	(void)pattern;
	return e->day != today;
}

static int reset_match(const hav_session *e, const char *pattern, int32_t today)
{
	return e->day == today && (!strcmp(pattern, "*") || !strcmp(pattern, e->device_id));
}

int hav_sessions_prune(hav_sessions *s, int32_t today)
{
	return s ? remove_if(s, old_day, "*", today) : 0;
}

int hav_sessions_reset(hav_sessions *s, const char *pattern, int32_t today)
{
	return s && pattern ? remove_if(s, reset_match, pattern, today) : 0;
}


int hav_sessions_image(hav_sessions *s, void **image, size_t *len)
{
	if (!image || !len)
		return -EINVAL;
	*image = NULL;
	*len = 0;
	if (!s || !s->path[0] || !s->changed)
		return 0;
	size_t body = s->n * sizeof(struct file_rec) + s->nh * sizeof(struct holder);
	char *buf = calloc(1, sizeof(struct file_head) + body);
	if (!buf)
		return -ENOMEM;
	struct file_head h = {.version = FILE_VERSION, .n_sessions = (uint32_t)s->n,
			      .n_holders = (uint32_t)s->nh, .record_size = sizeof(struct file_rec)};
	memcpy(h.magic, FILE_MAGIC, sizeof h.magic);
	char *q = buf + sizeof h;
	for (size_t i = 0; i < s->n; i++, q += sizeof(struct file_rec)) {
		struct file_rec r;
		memset(&r, 0, sizeof r);
		memcpy(r.device_id, s->s[i].device_id, sizeof r.device_id);
		memcpy(r.operator_id, s->s[i].operator_id, sizeof r.operator_id);
		r.day = s->s[i].day;
		r.active = s->s[i].active ? 1u : 0u;
		r.run_ahv = s->s[i].run_ahv;
		r.p = s->s[i].p;
		r.instr = s->s[i].instr;
		memcpy(q, &r, sizeof r);
	}
	memcpy(q, s->h, s->nh * sizeof(struct holder));
	h.crc = hav_crc32(buf + sizeof h, body);
	memcpy(buf, &h, sizeof h);
	s->changed = 0;
	*image = buf;
	*len = sizeof h + body;
	return 0;
}

const char *hav_sessions_path(const hav_sessions *s)
{
	return s && s->path[0] ? s->path : NULL;
}

int hav_sessions_write(const char *path, const void *image, size_t len)
{
	if (!path || !*path || !image || len < sizeof(struct file_head))
		return -EINVAL;
	char tmp[520];
	if ((size_t)snprintf(tmp, sizeof tmp, "%s.tmp", path) >= sizeof tmp)
		return -ENAMETOOLONG;
	/* a leftover (or something planted) is replaced, never written through */
	int fd = hav_statefile_create(tmp, O_WRONLY, 0640, NULL, 0);
	if (fd < 0)
		return fd;
	int rc = hav_statefile_write_all(fd, image, len);
	if (!rc && fsync(fd) < 0)
		rc = -errno;
	if (close(fd) < 0 && !rc)
		rc = -errno;
	if (!rc && rename(tmp, path) < 0)
		rc = -errno;
	if (rc) {
		(void)unlink(tmp); /* the previous snapshot stays in place */
		return rc;
	}
	/* the rename is durable once the directory is */
	char dir[512];
	snprintf(dir, sizeof dir, "%s", path);
	char *slash = strrchr(dir, '/');
	if (slash)
		*slash = 0;
	int dfd = open(slash ? dir : ".", O_RDONLY | O_DIRECTORY | O_CLOEXEC);
	if (dfd >= 0) {
		if (fsync(dfd) < 0)
			rc = -errno;
		close(dfd); /* unchecked: a directory opened to be synced */
	}
	return rc;
}

int hav_sessions_flush(hav_sessions *s)
{
	void *image;
	size_t len;
	int rc = hav_sessions_image(s, &image, &len);

	if (rc < 0 || !image)
		return rc;
	if ((rc = hav_sessions_write(s->path, image, len)) < 0)
		s->changed = 1; /* the next flush tries again */
	free(image);
	return rc;
}
