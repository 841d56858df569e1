// SPDX-License-Identifier: MIT
// Dose journal (see journal.h).
#include <errno.h>
#include <fcntl.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "crc32.h"
#include "journal.h"
#include "log.h"

#define HAV_JOURNAL_MAGIC   0x4a564148u /* "HAVJ" */
#define HAV_JOURNAL_VERSION 1u
#define HAV_JOURNAL_COMPACT (4u << 20)

typedef struct hav_journal_rec {
	uint32_t magic;
	uint32_t version;
	uint64_t seq;
	int64_t wall_s;
	int32_t day;
	uint32_t state_size;
	char device_id[64];
	hav_exposure_state st;
	uint32_t reserved;
	uint32_t crc; /* over every byte before it */
} hav_journal_rec;

struct hav_entry {
	char device_id[64];
	int32_t day;
	hav_exposure_state st;
	int dirty;
};

struct hav_journal {
	pthread_mutex_t lock;
	char path[300];
	char dir[256];
	int fd;
	uint64_t seq;
	uint64_t size;
	uint64_t dropped;
	size_t n;
	struct hav_entry e[HAV_JOURNAL_DEVICES];
};

int32_t hav_journal_day(int64_t t_s, int rollover_min)
{
	time_t t = (time_t)(t_s - (int64_t)rollover_min * 60);
	struct tm tm;

	localtime_r(&t, &tm);
	return (int32_t)((tm.tm_year + 1900) * 10000 + (tm.tm_mon + 1) * 100 + tm.tm_mday);
}

static struct hav_entry *hav_find(hav_journal *j, const char *id, int create)
{
	for (size_t i = 0; i < j->n; i++)
		if (!strcmp(j->e[i].device_id, id))
			return &j->e[i];
	if (!create || j->n == HAV_JOURNAL_DEVICES)
		return NULL;
	memset(&j->e[j->n], 0, sizeof j->e[j->n]);
	snprintf(j->e[j->n].device_id, sizeof j->e[j->n].device_id, "%s", id);
	return &j->e[j->n++];
}

static void hav_rec_fill(hav_journal *j, hav_journal_rec *r, const struct hav_entry *e)
{
	memset(r, 0, sizeof *r);
	r->magic = HAV_JOURNAL_MAGIC;
	r->version = HAV_JOURNAL_VERSION;
	r->seq = ++j->seq;
	r->wall_s = (int64_t)time(NULL);
	r->day = e->day;
	r->state_size = sizeof r->st;
	memcpy(r->device_id, e->device_id, sizeof r->device_id);
	r->st = e->st;
	r->crc = hav_crc32(r, offsetof(hav_journal_rec, crc));
}

static int hav_write_all(int fd, const void *p, size_t n)
{
	const char *c = p;

	while (n) {
		ssize_t w = write(fd, c, n);
		if (w < 0) {
			if (errno == EINTR)
				continue;
			return -errno;
		}
		c += w;
		n -= (size_t)w;
	}
	return 0;
}

/* Rewrite the journal as one record per device: tmp, fsync, rename, fsync the directory. */
static int hav_compact(hav_journal *j)
{
	char tmp[320];
	hav_journal_rec r;
	int fd, dfd, rc = 0;

	snprintf(tmp, sizeof tmp, "%s.tmp", j->path);
	fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0640);
	if (fd < 0)
		return -errno;
	for (size_t i = 0; i < j->n && !rc; i++) {
		hav_rec_fill(j, &r, &j->e[i]);
		rc = hav_write_all(fd, &r, sizeof r);
		j->e[i].dirty = 0;
	}
	if (!rc && fsync(fd) < 0)
		rc = -errno;
	close(fd);
	if (!rc && rename(tmp, j->path) < 0)
		rc = -errno;
	if (rc) {
		unlink(tmp);
		return rc;
	}
	dfd = open(j->dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
	if (dfd >= 0) {
		fsync(dfd);
		close(dfd);
	}
	if (j->fd >= 0)
		close(j->fd);
	j->fd = open(j->path, O_WRONLY | O_APPEND | O_CLOEXEC);
	if (j->fd < 0)
		return -errno;
	j->size = (uint64_t)j->n * sizeof r;
	return 0;
}

static void hav_recover(hav_journal *j)
{
	hav_journal_rec r;
	uint64_t off = 0;
	struct stat st;
	ssize_t got;
	int fd = open(j->path, O_RDONLY | O_CLOEXEC);

	if (fd < 0)
		return;
	for (;;) {
		got = pread(fd, &r, sizeof r, (off_t)off);
		if (got == 0)
			break;
		if (got != (ssize_t)sizeof r || r.magic != HAV_JOURNAL_MAGIC ||
		    r.version != HAV_JOURNAL_VERSION || r.state_size != sizeof r.st ||
		    r.crc != hav_crc32(&r, offsetof(hav_journal_rec, crc)) ||
		    !memchr(r.device_id, 0, sizeof r.device_id) || !r.device_id[0])
			break;
		struct hav_entry *e = hav_find(j, r.device_id, 1);
		if (e) {
			e->day = r.day;
			e->st = r.st;
		}
		if (r.seq > j->seq)
			j->seq = r.seq;
		off += sizeof r;
	}
	if (fstat(fd, &st) == 0 && (uint64_t)st.st_size > off) {
		j->dropped = (uint64_t)st.st_size - off;
		hav_warn("%s: dropped %llu bytes of torn or corrupt tail at offset %llu "
			 "(%zu devices recovered)", j->path, (unsigned long long)j->dropped,
			 (unsigned long long)off, j->n);
	}
	close(fd);
}

hav_journal *hav_journal_open(const char *dir, char *err, size_t errlen)
{
	hav_journal *j = calloc(1, sizeof *j);
	int rc;

	if (!j) {
		snprintf(err, errlen, "out of memory");
		errno = ENOMEM;
		return NULL;
	}
	pthread_mutex_init(&j->lock, NULL);
	j->fd = -1;
	snprintf(j->dir, sizeof j->dir, "%s", dir);
	snprintf(j->path, sizeof j->path, "%s/dose.journal", dir);
	hav_recover(j);
	if ((rc = hav_compact(j)) < 0) {
		snprintf(err, errlen, "%s: %s", j->path, strerror(-rc));
		pthread_mutex_destroy(&j->lock);
		free(j);
		errno = -rc;
		return NULL;
	}
	return j;
}

uint64_t hav_journal_dropped_bytes(const hav_journal *j)
{
	return j ? j->dropped : 0;
}

int hav_journal_lookup(hav_journal *j, const char *device_id, int32_t day,
		       hav_exposure_state *out)
{
	struct hav_entry *e;
	int rc = -ENOENT;

	if (!j || !device_id || !out)
		return -EINVAL;
	pthread_mutex_lock(&j->lock);
	e = hav_find(j, device_id, 0);
	if (e && e->day == day) {
		*out = e->st;
		rc = 0;
	}
	pthread_mutex_unlock(&j->lock);
	return rc;
}

int hav_journal_put(hav_journal *j, const char *device_id, int32_t day,
		    const hav_exposure_state *st)
{
	struct hav_entry *e;
	int rc = 0;

	if (!j || !device_id || !*device_id || strlen(device_id) >= 64 || !st)
		return -EINVAL;
	pthread_mutex_lock(&j->lock);
	e = hav_find(j, device_id, 1);
	if (!e)
		rc = -ENOSPC;
	else if (e->day != day || memcmp(&e->st, st, sizeof *st)) {
		e->day = day;
		e->st = *st;
		e->dirty = 1;
	}
	pthread_mutex_unlock(&j->lock);
	return rc;
}

int hav_journal_flush(hav_journal *j)
{
	hav_journal_rec r[16];
	size_t k = 0;
	int rc = 0, wrote = 0;

	if (!j)
		return -EINVAL;
	pthread_mutex_lock(&j->lock);
	for (size_t i = 0; i < j->n && !rc; i++) {
		if (!j->e[i].dirty)
			continue;
		hav_rec_fill(j, &r[k++], &j->e[i]);
		j->e[i].dirty = 0;
		if (k == 16 || i + 1 == j->n) {
			rc = hav_write_all(j->fd, r, k * sizeof r[0]);
			j->size += k * sizeof r[0];
			k = 0;
			wrote = 1;
		}
	}
	if (k && !rc) {
		rc = hav_write_all(j->fd, r, k * sizeof r[0]);
		j->size += k * sizeof r[0];
		wrote = 1;
	}
	if (wrote && !rc && fdatasync(j->fd) < 0)
		rc = -errno;
	if (!rc && j->size > HAV_JOURNAL_COMPACT)
		rc = hav_compact(j);
	pthread_mutex_unlock(&j->lock);
	return rc;
}

void hav_journal_close(hav_journal *j)
{
	if (!j)
		return;
	hav_journal_flush(j);
	if (j->fd >= 0)
		close(j->fd);
	pthread_mutex_destroy(&j->lock);
	free(j);
}
