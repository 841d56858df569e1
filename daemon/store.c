// SPDX-License-Identifier: MIT
// havd's store thread (see store.h).
#include <errno.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <havtune/ids.h>

#include "log.h"
#include "sessions.h"
#include "store.h"
#include "tunerstate.h"

/* entries of tuner states at once: each is freed for another device once its state is
 * written, so only the devices whose state waits or fails hold one */
#define STORE_TUNERS_MAX 4096

struct store_tuner {
	char id[64];
	unsigned char blob[HAV_TSTATE_MAX_BLOB];
	size_t len;
	int queued;       /* a state waits to be written */
	int writing;      /* the store thread is writing it (the entry is not reused) */
	int failed;       /* its latest write failed (logged when it started) */
	uint64_t due_ns;  /* a failed one: not tried again before */
	uint64_t failed_ns; /* when its latest write failed */
	double retry_s;
	char why[128];    /* the latest failure's text, for the status */
};

struct hav_store {
	hav_journal *j;
	char state_dir[256];
	pthread_t th;
	pthread_mutex_t lock;
	pthread_cond_t cv;
	int stop, kicked;
	/* sessions.state: the newest image not yet written */
	char sess_path[512];
	void *sess_img;
	size_t sess_len;
	int sess_rc; /* the latest write's result (a change is logged) */
	struct store_tuner *tu;
	size_t ntu, cap;
	unsigned char wbuf[HAV_TSTATE_MAX_BLOB]; /* the state being written, the thread's own */
};

static uint64_t store_mono(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (uint64_t)ts.tv_sec * UINT64_C(1000000000) + (uint64_t)ts.tv_nsec;
}

/* a tuner state to write in this round: queued; a failing one only at a kick after its retry
 * time, or at the stop */
static int store_tuner_due(const struct store_tuner *t, uint64_t now, int kicked, int stop)
{
	return t->queued && (!t->failed || stop || (kicked && now >= t->due_ns));
}

/* a state to write without waiting for a kick */
static int store_tuner_work(const hav_store *st)
{
	for (size_t i = 0; i < st->ntu; i++)
		if (store_tuner_due(&st->tu[i], 0, 0, 0))
			return 1;
	return 0;
}

/* The sessions image, with the lock held; written without it. */
static void store_sessions(hav_store *st)
{
	void *img = st->sess_img;
	size_t len = st->sess_len;
	char path[sizeof st->sess_path];

	if (!img)
		return;
	st->sess_img = NULL;
	memcpy(path, st->sess_path, sizeof path);
	pthread_mutex_unlock(&st->lock);
	int rc = hav_sessions_write(path, img, len);
	/* logged before the lock is taken again: a slow log is no wait of the publisher's */
	if (rc < 0 && rc != st->sess_rc)
		hav_err("operator sessions: %s: %s (kept in memory, retried at each flush)", path,
			strerror(-rc));
	else if (rc == 0 && st->sess_rc < 0)
		hav_notice("operator sessions: %s written again", path);
	pthread_mutex_lock(&st->lock);
	st->sess_rc = rc;
	if (rc < 0 && !st->sess_img) {
		st->sess_img = img; /* the next kick tries again, unless a newer image comes */
		st->sess_len = len;
	} else {
		free(img);
	}
}

/* One device's tuner state, with the lock held; written (and logged) without it. */
static void store_tuner_write(hav_store *st, size_t i)
{
	unsigned char *blob = st->wbuf;
	char id[64], err[600];
	struct store_tuner *t = &st->tu[i];
	size_t len = t->len;
	int was_failed = t->failed;
	double retry_s = t->retry_s;

	memcpy(id, t->id, sizeof id);
	memcpy(blob, t->blob, len);
	t->queued = 0;
	t->writing = 1;
	pthread_mutex_unlock(&st->lock);
	int rc = hav_tstate_write(st->state_dir, id, blob, len, err, sizeof err);
	if (rc < 0 && !was_failed)
		hav_warn("tuner state of %s not saved: %s (retried every %g s)", id, err, retry_s);
	else if (rc == 0 && was_failed)
		hav_notice("tuner state of %s saved again", id);
	else if (rc == 0)
		hav_debug("tuner state of %s saved", id);
	pthread_mutex_lock(&st->lock);
	t = &st->tu[i]; /* the table may have grown meanwhile; an entry keeps its index */
	t->writing = 0;
	if (rc < 0) {
		t->failed = 1;
		if (!t->queued) {
			/* tried again when due, unless a newer state comes first (that one at the
			 * next kick) */
			t->queued = 1;
			t->len = len;
			memcpy(t->blob, blob, len);
			t->due_ns = store_mono() + (uint64_t)(t->retry_s * 1e9);
		}
		t->failed_ns = store_mono();
		char text[704];
		snprintf(text, sizeof text, "tuner state of %s not saved: %s", id, err);
		text[sizeof t->why - 1] = 0; /* the status carries the start of it */
		memcpy(t->why, text, sizeof t->why);
		return;
	}
	t->failed = 0;
}

/* One round, with the lock held (released while the disk is waited for): the tuner states
 * first (a device that attaches again reads its file), then the journal and the sessions. */
static void store_round(hav_store *st, int stop)
{
	int kicked = st->kicked;
	uint64_t now = store_mono();

	st->kicked = 0;
	for (size_t i = 0; i < st->ntu; i++)
		if (store_tuner_due(&st->tu[i], now, kicked, stop))
			store_tuner_write(st, i);
	if (kicked || stop) {
		pthread_mutex_unlock(&st->lock);
		/* unchecked: the journal logs its conditions once and raises them on the status;
		 * the dose stays in memory to be written by a later flush */
		(void)hav_journal_flush(st->j);
		pthread_mutex_lock(&st->lock);
		store_sessions(st);
	}
}

static void *store_main(void *arg)
{
	hav_store *st = arg;

	pthread_mutex_lock(&st->lock);
	for (;;) {
		while (!st->stop && !st->kicked && !store_tuner_work(st))
			pthread_cond_wait(&st->cv, &st->lock);
		int stop = st->stop;
		store_round(st, stop);
		if (stop)
			break;
	}
	pthread_mutex_unlock(&st->lock);
	return NULL;
}

hav_store *hav_store_start(hav_journal *j, const char *state_dir)
{
	hav_store *st = calloc(1, sizeof *st);
	int rc;

	if (!st) {
		errno = ENOMEM;
		return NULL;
	}
	st->j = j;
	snprintf(st->state_dir, sizeof st->state_dir, "%s", state_dir ? state_dir : "");
	/* the lock inherits the priority of who waits for it (the publisher, SCHED_FIFO, waits
	 * on the store thread's short holds); unchecked: these attributes cannot fail on Linux */
	pthread_mutexattr_t pi;
	pthread_mutexattr_init(&pi);
	pthread_mutexattr_setprotocol(&pi, PTHREAD_PRIO_INHERIT);
	pthread_mutex_init(&st->lock, &pi);
	pthread_mutexattr_destroy(&pi);
	pthread_cond_init(&st->cv, NULL);
	/* default attributes: normal priority, whatever the publisher's */
	if ((rc = pthread_create(&st->th, NULL, store_main, st)) != 0) {
		pthread_cond_destroy(&st->cv);
		pthread_mutex_destroy(&st->lock);
		free(st);
		errno = rc;
		return NULL;
	}
	return st;
}

void hav_store_kick(hav_store *st, const char *path, void *image, size_t len)
{
	if (!st) {
		free(image);
		return;
	}
	pthread_mutex_lock(&st->lock);
	if (image && path) {
		free(st->sess_img); /* an older image not yet written: the newer one replaces it */
		st->sess_img = image;
		st->sess_len = len;
		snprintf(st->sess_path, sizeof st->sess_path, "%s", path);
	} else {
		free(image);
	}
	st->kicked = 1;
	pthread_cond_signal(&st->cv);
	pthread_mutex_unlock(&st->lock);
}

int hav_store_tuner(hav_store *st, const char *device_id, const void *blob, size_t len,
		    double retry_s)
{
	struct store_tuner *t = NULL;

	if (!st || !device_id || !hav_device_id_valid(device_id) || !blob || !len ||
	    len > HAV_TSTATE_MAX_BLOB)
		return -EINVAL;
	pthread_mutex_lock(&st->lock);
	for (size_t i = 0; i < st->ntu && !t; i++)
		if (!strcmp(st->tu[i].id, device_id))
			t = &st->tu[i];
	/* else an entry whose state is written (not waiting, being written or failing) */
	for (size_t i = 0; i < st->ntu && !t; i++)
		if (!st->tu[i].queued && !st->tu[i].writing && !st->tu[i].failed) {
			t = &st->tu[i];
			memset(t, 0, sizeof *t);
			snprintf(t->id, sizeof t->id, "%s", device_id);
		}
	if (!t) {
		if (st->ntu == st->cap) {
			size_t cap = st->cap ? 2 * st->cap : 16;
			if (cap > STORE_TUNERS_MAX) {
				pthread_mutex_unlock(&st->lock);
				return -ENOSPC;
			}
			struct store_tuner *nt = realloc(st->tu, cap * sizeof *nt);
			if (!nt) {
				pthread_mutex_unlock(&st->lock);
				return -ENOMEM;
			}
			st->tu = nt;
			st->cap = cap;
		}
		t = &st->tu[st->ntu++];
		memset(t, 0, sizeof *t);
		snprintf(t->id, sizeof t->id, "%s", device_id);
	}
	memcpy(t->blob, blob, len);
	t->len = len;
	t->queued = 1;
	/* a newer state goes at once, or, while the device's writes fail, at the next kick */
	if (t->failed)
		t->due_ns = 0;
	t->retry_s = retry_s > 0.0 ? retry_s : 1.0;
	pthread_cond_signal(&st->cv);
	pthread_mutex_unlock(&st->lock);
	return 0;
}

int hav_store_tuner_peek(hav_store *st, const char *device_id, void *blob, size_t cap,
			 size_t *len)
{
	int rc = -ENOENT;

	if (!st || !device_id || !blob || !len)
		return -EINVAL;
	pthread_mutex_lock(&st->lock);
	for (size_t i = 0; i < st->ntu; i++) {
		const struct store_tuner *t = &st->tu[i];
		if ((t->queued || t->writing) && !strcmp(t->id, device_id)) {
			if (t->len > cap) {
				rc = -ENOSPC;
				break;
			}
			memcpy(blob, t->blob, t->len);
			*len = t->len;
			rc = 0;
			break;
		}
	}
	pthread_mutex_unlock(&st->lock);
	return rc;
}

int hav_store_tuner_alert(hav_store *st, char *text, size_t n)
{
	const struct store_tuner *latest = NULL;

	if (!st)
		return 0;
	pthread_mutex_lock(&st->lock);
	for (size_t i = 0; i < st->ntu; i++)
		if (st->tu[i].failed && (!latest || st->tu[i].failed_ns > latest->failed_ns))
			latest = &st->tu[i];
	if (latest && text && n)
		snprintf(text, n, "%s", latest->why);
	pthread_mutex_unlock(&st->lock);
	return latest != NULL;
}

void hav_store_stop(hav_store *st)
{
	if (!st)
		return;
	pthread_mutex_lock(&st->lock);
	st->stop = 1;
	pthread_cond_signal(&st->cv);
	pthread_mutex_unlock(&st->lock);
	pthread_join(st->th, NULL); /* fails only for a thread never started or detached */
	free(st->sess_img); /* written above, or failed even at the last attempt */
	free(st->tu);
	pthread_cond_destroy(&st->cv);
	pthread_mutex_destroy(&st->lock);
	free(st);
}
