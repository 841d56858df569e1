// SPDX-License-Identifier: MIT
// Dose journal (see journal.h).
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <havtune/ids.h>
#include <havtune/shm_abi.h>

#include "crc32.h"
#include "journal.h"
#include "log.h"
#include "statefile.h"

_Static_assert(sizeof(hav_journal_rec) == 232, "the record layout is the file format");

#define REC             sizeof(hav_journal_rec)
#define JOURNAL_COMPACT (4u << 20)     /* compact when the file passes this, bytes */
#define JOURNAL_BATCH   16             /* records per write(2) */
#define JOURNAL_CHUNK   (256u * 1024u) /* bytes the recovery reads at a time */
#define JOURNAL_RETRY_NS ((uint64_t)HAV_JOURNAL_RETRY_S * UINT64_C(1000000000))
/* Most samples one dose day can count: HAV_JOURNAL_DAY_S at the highest accepted rate. */
#define JOURNAL_MAX_SAMPLES ((uint64_t)(HAV_JOURNAL_DAY_S * HAV_SHM_FS_MAX))
/* the weighted acceleration bound (exposure.h) is 4 x the ABI's largest sample */
_Static_assert((long)HAV_AW_MAX == 4L * (long)HAV_SHM_ABS_MAX, "HAV_AW_MAX follows the ABI");

enum { ALERT_FULL, ALERT_WRITE, ALERT_DIR, ALERT_DAMAGED, ALERT_COUNT };

struct entry {
	char device_id[64];
	int32_t day;
	hav_exposure_state st;
	double fs_hz; /* the rate of st's counts, Hz (0: not known) */
	int dirty;    /* changed since it was last written */
	int pending;  /* written by the flush under way, not synced yet: the slot is not reused */
	uint64_t gen; /* the journal's change count at its last change (unique to it) */
	int put;      /* put since open: newer than any record a later read of the file finds */
};

/* Two locks: `lock` guards the table (entries, seq, gen, the conditions, refused, writable) and
 * is never held across a system call that waits for the disk, so a put, a lookup or the
 * health wait only for memory; `io` serialises the flushes and owns the file (fd, size and the
 * retry and error state): a flush takes io, then lock briefly to copy the records it writes and
 * again to mark them written. Order: io before lock. */
struct hav_journal {
	pthread_mutex_t lock;
	pthread_mutex_t io;
	uint64_t gen;        /* changes so far (lock) */
	int writable;        /* fd >= 0, for the health (lock) */
	char dir[272];
	char path[300];
	int fd;              /* append descriptor; -1 while no journal file is in use */
	int backed;          /* 0: a recovered image (hav_journal_recover_*): never written */
	int loaded;          /* the file has been read (or there was none) */
	uint64_t seq;
	uint64_t size;       /* bytes of the file known good */
	size_t n, cap;
	struct entry *e;
	hav_exposure *scratch; /* hav_exposure_load's checks on recovered states */
	hav_journal_scan scan;
	uint32_t alerts;
	char why[ALERT_COUNT][128];
	uint64_t refused;    /* puts refused since the last flush */
	uint64_t retry_ns;   /* CLOCK_MONOTONIC of the next attempt to open or compact */
	int open_err;        /* errno keeping the journal file closed, 0 when it is open */
	int append_err;      /* errno of the failing appends, 0 when they work */
	int compact_err;     /* errno of the failing compaction, 0 when it works */
};

/* ---- small helpers ------------------------------------------------------------------- */

static uint64_t mono_ns(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (uint64_t)ts.tv_sec * UINT64_C(1000000000) + (uint64_t)ts.tv_nsec;
}

__attribute__((format(printf, 4, 5)))
static void cat(char *buf, size_t n, size_t *off, const char *fmt, ...)
{
	va_list ap;
	int k;

	if (*off >= n)
		return;
	va_start(ap, fmt);
	k = vsnprintf(buf + *off, n - *off, fmt, ap);
	va_end(ap);
	*off = k < 0 ? n : *off + (size_t)k;
	if (*off > n)
		*off = n;
}

__attribute__((format(printf, 3, 4)))
static int say(char *buf, size_t n, const char *fmt, ...)
{
	va_list ap;

	if (buf && n) {
		va_start(ap, fmt);
		vsnprintf(buf, n, fmt, ap);
		va_end(ap);
	}
	return -ERANGE;
}

int32_t hav_journal_day(int64_t t_s, int rollover_min)
{
	time_t t = (time_t)(t_s - (int64_t)rollover_min * 60);
	struct tm tm;

	localtime_r(&t, &tm);
	return (int32_t)((tm.tm_year + 1900) * 10000 + (tm.tm_mon + 1) * 100 + tm.tm_mday);
}

int hav_journal_day_valid(int32_t day)
{
	static const int mdays[12] = {31, 29, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
	int y = day / 10000, m = day / 100 % 100, d = day % 100;

	if (y < 2000 || y > 9999 || m < 1 || m > 12 || d < 1 || d > mdays[m - 1])
		return 0;
	return !(m == 2 && d == 29 && !(y % 4 == 0 && (y % 100 != 0 || y % 400 == 0)));
}

/* Entries of days before this one are stale: no rollover setting makes them today. */
static int32_t oldest_day(int64_t now_s)
{
	return hav_journal_day(now_s - 2 * 86400, 0);
}

static int no_dose(const hav_exposure_state *st)
{
	return st->n_included == 0 && st->n_excluded == 0;
}


/* ---- conditions ------------------------------------------------------------------------ */

/* Set a condition with its text: 1 when it is new or its reason changed (to be logged). */
static int alert_set(hav_journal *j, int a, const char *text)
{
	uint32_t bit = 1u << a;
	char cut[sizeof j->why[0]];
	int changed;

	/* compared as stored: a text longer than the status carries is the same text cut */
	snprintf(cut, sizeof cut, "%s", text);
	changed = !(j->alerts & bit) || strcmp(j->why[a], cut);
	memcpy(j->why[a], cut, sizeof cut);
	j->alerts |= bit;
	return changed;
}

/* Clear a condition: 1 when it was set (to be logged). */
static int alert_unset(hav_journal *j, int a)
{
	uint32_t bit = 1u << a;

	if (!(j->alerts & bit))
		return 0;
	j->alerts &= ~bit;
	j->why[a][0] = 0;
	return 1;
}

static void alert_log(const hav_journal *j, int a, int log_level, const char *text)
{
	if (j->backed && a != ALERT_DAMAGED)
		hav_log(log_level, "dose journal: %s", text);
}

/* Raise a condition (logged when it starts, or when its reason changes) with its text. The
 * table's lock held: only where nothing else waits for it (the open). */
static void alert_raise(hav_journal *j, int a, int log_level, const char *text)
{
	if (alert_set(j, a, text))
		alert_log(j, a, log_level, text);
}

/* The same from the flush, which holds io but not the table's lock: the lock only for the
 * condition's state, the log line after it (a slow log is not the publisher's wait). */
static void alert_raise_io(hav_journal *j, int a, int log_level, const char *text)
{
	pthread_mutex_lock(&j->lock);
	int changed = alert_set(j, a, text);
	pthread_mutex_unlock(&j->lock);
	if (changed)
		alert_log(j, a, log_level, text);
}

static void alert_clear_io(hav_journal *j, int a, const char *text)
{
	pthread_mutex_lock(&j->lock);
	int was = alert_unset(j, a);
	pthread_mutex_unlock(&j->lock);
	if (was && j->backed)
		hav_notice("dose journal: %s", text);
}

/* ---- the table --------------------------------------------------------------------------- */

static struct entry *find(hav_journal *j, const char *id)
{
	for (size_t i = 0; i < j->n; i++)
		if (!strcmp(j->e[i].device_id, id))
			return &j->e[i];
	return NULL;
}

/* An entry for a new device that will hold `want`: a free one; else one already on disk that
 * holds nothing worth restoring (no dose, or a day before `older_than`); else the table grows
 * to its cap; else, for a dose, an entry holding a reset not yet written. */
static struct entry *claim(hav_journal *j, const char *id, int32_t older_than,
				const hav_exposure_state *want)
{
	struct entry *e = NULL;

	if (j->n == j->cap) {
		for (size_t i = 0; i < j->n && !e; i++) {
			struct entry *c = &j->e[i];
			if (!c->dirty && !c->pending && (no_dose(&c->st) || c->day < older_than))
				e = c;
		}
		if (!e && j->cap < HAV_JOURNAL_DEVICES_MAX) {
			size_t cap = 2 * j->cap > HAV_JOURNAL_DEVICES_MAX ? HAV_JOURNAL_DEVICES_MAX
									  : 2 * j->cap;
			struct entry *ne = realloc(j->e, cap * sizeof *ne);
			if (ne) {
				j->e = ne;
				j->cap = cap;
			}
		}
		/* last resort: a reset not yet written (of a device the unread file may know)
		 * gives way to a dose, which is worth more */
		for (size_t i = 0; i < j->n && !e && j->n == j->cap && !no_dose(want); i++) {
			struct entry *c = &j->e[i];
			if (!c->pending && no_dose(&c->st))
				e = c;
		}
		if (!e && j->n == j->cap)
			return NULL;
	}
	if (!e)
		e = &j->e[j->n++];
	memset(e, 0, sizeof *e);
	snprintf(e->device_id, sizeof e->device_id, "%s", id);
	return e;
}

/* Drop the entries that hold nothing to restore: no dose, or a stale day (not ones put and
 * not written yet). Returns how many stale entries with a dose went. */
static uint32_t purge(hav_journal *j, int32_t oldest)
{
	size_t k = 0;
	uint32_t stale = 0;

	for (size_t i = 0; i < j->n; i++) {
		struct entry *e = &j->e[i];
		int drop = !e->dirty && !e->pending && (no_dose(&e->st) || e->day < oldest);
		if (drop && !no_dose(&e->st))
			stale++;
		if (!drop && k != i)
			j->e[k] = *e;
		k += !drop;
	}
	j->n = k;
	return stale;
}

static size_t with_dose(const hav_journal *j)
{
	size_t n = 0;

	for (size_t i = 0; i < j->n; i++)
		n += !no_dose(&j->e[i].st);
	return n;
}

/* ---- plausibility ------------------------------------------------------------------------ */

/* The rate of a dose's counts: 0 (not known: a reset, a version-1 record) or a stream's. */
static int rate_ok(double fs_hz)
{
	return fs_hz == 0.0 || (fs_hz >= HAV_SHM_FS_MIN && fs_hz <= HAV_SHM_FS_MAX);
}

static int implausible(const hav_journal_rec *r, int64_t now_s, hav_exposure *scratch,
		       char *why, size_t n)
{
	const hav_exposure_state *st = &r->st;
	const char *id = r->device_id;
	int32_t today = hav_journal_day(now_s, 0);
	static const char axis[3] = {'x', 'y', 'z'};

	if (!memchr(id, 0, sizeof r->device_id) || !hav_device_id_valid(id))
		return say(why, n, "a device id that is not valid");
	if (!hav_journal_day_valid(r->day))
		return say(why, n, "%s: day %ld is not a calendar date from 2000 on", id,
			   (long)r->day);
	/* today's calendar date is the latest dose day any rollover setting gives */
	if (r->day > today)
		return say(why, n, "%s: day %ld is in the future (today is %ld)", id, (long)r->day,
			   (long)today);
	double fs = r->version >= 2 ? (double)r->fs_hz : 0.0;
	if (!rate_ok(fs))
		return say(why, n, "%s: a rate of %g Hz, no stream's", id, fs);
	uint64_t most = fs > 0.0 ? (uint64_t)(HAV_JOURNAL_DAY_S * fs) : JOURNAL_MAX_SAMPLES;
	if (st->n_included > most || st->n_excluded > most - st->n_included)
		return say(why, n, "%s: %llu + %llu samples counted, more than %.0f s hold at %.0f Hz",
			   id, (unsigned long long)st->n_included,
			   (unsigned long long)st->n_excluded, HAV_JOURNAL_DAY_S,
			   fs > 0.0 ? fs : HAV_SHM_FS_MAX);
	for (int a = 0; a < 3; a++) {
		double s = st->sum_sq[a], c = st->sum_sq_c[a];
		if (!(isfinite(s) && s >= 0.0 && isfinite(c) && fabs(c) <= s))
			return say(why, n, "%s: energy sum of axis %c is %g (compensation %g), not a "
				   "finite non-negative sum", id, axis[a], s, c);
		if (s > (double)st->n_included * HAV_AW_MAX * HAV_AW_MAX)
			return say(why, n, "%s: energy sum of axis %c is %g, more than %llu samples "
				   "of %g m/s^2 hold", id, axis[a], s,
				   (unsigned long long)st->n_included, HAV_AW_MAX);
	}
	/* the running r.m.s. as bounded as the energy: a mean square of 1e308 would overflow
	 * the next running value, and every record written after it would be refused */
	int run_ok = 1;
	for (int a = 0; a < 3; a++)
		run_ok &= st->run_ms[a] <= HAV_AW_MAX * HAV_AW_MAX &&
			  st->run_acc[a] <= (double)st->run_fill * HAV_AW_MAX * HAV_AW_MAX;
	if (hav_exposure_load(scratch, st) < 0 || !run_ok ||
	    !(st->run_ahv_max <= HAV_AW_MAX * sqrt(3.0)))
		return say(why, n, "%s: running r.m.s. state not finite, negative or out of range",
			   id);
	return 0;
}

int hav_journal_implausible(const hav_journal_rec *r, int64_t now_s, char *why, size_t whylen)
{
	hav_exposure *x;
	int rc;

	if (!r)
		return -EINVAL;
	x = hav_exposure_create(1000.0); /* any rate: the load's checks do not depend on it */
	if (!x)
		return -ENOMEM;
	rc = implausible(r, now_s, x, why, whylen);
	hav_exposure_destroy(x);
	return rc;
}

/* ---- recovery ------------------------------------------------------------------------------ */

struct scan {
	hav_journal *j;
	hav_journal_scan *s;
	int64_t now_s;
	int32_t oldest;
	int64_t bad_at;  /* start of the damaged stretch being crossed, -1: none */
};

/* A record is framed when its magic, version (1 or 2: the same layout, 1 without a rate),
 * size and CRC hold. */
static int framed(const unsigned char *p, hav_journal_rec *r)
{
	memcpy(r, p, REC);
	return r->magic == HAV_JOURNAL_MAGIC && (r->version == 1 || r->version == 2) &&
	       r->state_size == sizeof r->st &&
	       r->crc == hav_crc32(p, offsetof(hav_journal_rec, crc));
}

static void end_region(struct scan *c, uint64_t off)
{
	hav_journal_scan *s = c->s;

	if (c->bad_at < 0)
		return;
	uint64_t len = off - (uint64_t)c->bad_at;
	if (s->regions < HAV_JOURNAL_SCAN_LIST) {
		s->region_off[s->regions] = (uint64_t)c->bad_at;
		s->region_len[s->regions] = len;
	}
	s->regions++;
	s->damaged_bytes += len;
	c->bad_at = -1;
}

static void take(struct scan *c, const hav_journal_rec *r, uint64_t off)
{
	hav_journal *j = c->j;
	hav_journal_scan *s = c->s;
	struct entry *e;
	char why[128];

	if (implausible(r, c->now_s, j->scratch, why, sizeof why) < 0) {
		if (s->implausible < HAV_JOURNAL_SCAN_LIST)
			s->implausible_off[s->implausible] = off;
		if (s->implausible < 2)
			snprintf(s->implausible_why[s->implausible], sizeof s->implausible_why[0],
				 "%s", why);
		s->implausible++;
		return;
	}
	if (r->seq > j->seq)
		j->seq = r->seq;
	e = find(j, r->device_id);
	if (e && e->put) {
		s->records++; /* a dose put since open is newer than anything in the file */
		return;
	}
	if (!e && !(e = claim(j, r->device_id, c->oldest, &r->st))) {
		s->overflow++;
		return;
	}
	e->day = r->day;
	e->st = r->st;
	e->fs_hz = r->version >= 2 ? (double)r->fs_hz : 0.0;
	s->records++;
}

/* Scan b[0..n), at file offset base; returns the bytes consumed: all of them at eof, else
 * all but a tail shorter than a record (or the last bytes that may begin a magic). */
static size_t scan_window(struct scan *c, const unsigned char *b, size_t n, uint64_t base,
			  int eof)
{
	const uint32_t mv = HAV_JOURNAL_MAGIC;
	unsigned char magic[4];
	hav_journal_rec r;
	size_t i = 0;

	memcpy(magic, &mv, sizeof magic);
	while (n - i >= REC) {
		if (framed(b + i, &r)) {
			end_region(c, base + i);
			take(c, &r, base + i);
			i += REC;
			continue;
		}
		/* resynchronise: the next magic that starts a framed record */
		if (c->bad_at < 0)
			c->bad_at = (int64_t)(base + i);
		const unsigned char *m = memmem(b + i + 1, n - i - 1, magic, sizeof magic);
		if (!m) {
			i = n - (sizeof magic - 1);
			break;
		}
		i = (size_t)(m - b);
	}
	if (!eof)
		return i;
	if (i < n && c->bad_at < 0)
		c->bad_at = (int64_t)(base + i);
	end_region(c, base + n);
	return n;
}

static void scan_begin(struct scan *c, hav_journal *j, int64_t now_s)
{
	memset(&j->scan, 0, sizeof j->scan);
	c->j = j;
	c->s = &j->scan;
	c->now_s = now_s;
	c->oldest = oldest_day(now_s);
	c->bad_at = -1;
}

static void scan_end(struct scan *c)
{
	c->s->stale = purge(c->j, c->oldest);
	c->s->devices = with_dose(c->j);
	c->j->loaded = 1;
}

/* Read and scan a whole file. 0, or -errno of a failing read (the table then holds what was
 * read so far, the file is not loaded). */
static int load_fd(hav_journal *j, int fd, int64_t now_s)
{
	unsigned char *buf = malloc(JOURNAL_CHUNK + REC);
	struct scan c;
	uint64_t base = 0;
	size_t have = 0;
	int eof = 0;

	if (!buf)
		return -ENOMEM;
	scan_begin(&c, j, now_s);
	while (!eof) {
		ssize_t got = read(fd, buf + have, JOURNAL_CHUNK + REC - have);
		if (got < 0) {
			int rc = errno == EINVAL ? -EIO : -errno;
			if (errno == EINTR)
				continue;
			free(buf);
			return rc;
		}
		eof = got == 0;
		have += (size_t)got;
		j->scan.bytes += (uint64_t)got;
		size_t used = scan_window(&c, buf, have, base, eof);
		memmove(buf, buf + used, have - used);
		have -= used;
		base += used;
	}
	free(buf);
	scan_end(&c);
	return 0;
}

int hav_journal_scan_line(const hav_journal_scan *s, const char *path, char *buf, size_t n)
{
	size_t off = 0;

	if (!buf || !n)
		return -EINVAL;
	buf[0] = 0;
	if (!s || (!s->regions && !s->implausible && !s->overflow))
		return 0;
	cat(buf, n, &off, "%s: recovered %llu records of %zu devices", path ? path : "journal",
	    (unsigned long long)s->records, s->devices);
	if (s->regions) {
		cat(buf, n, &off, "; skipped %llu bytes of torn or corrupt data in %u region%s (",
		    (unsigned long long)s->damaged_bytes, s->regions, s->regions == 1 ? "" : "s");
		for (uint32_t i = 0; i < s->regions && i < HAV_JOURNAL_SCAN_LIST; i++)
			cat(buf, n, &off, "%s%llu at %llu", i ? ", " : "",
			    (unsigned long long)s->region_len[i], (unsigned long long)s->region_off[i]);
		cat(buf, n, &off, "%s)", s->regions > HAV_JOURNAL_SCAN_LIST ? ", ..." : "");
	}
	if (s->implausible) {
		cat(buf, n, &off, "; refused %u implausible record%s (", s->implausible,
		    s->implausible == 1 ? "" : "s");
		for (uint32_t i = 0; i < s->implausible && i < HAV_JOURNAL_SCAN_LIST; i++) {
			cat(buf, n, &off, "%sat %llu", i ? "; " : "",
			    (unsigned long long)s->implausible_off[i]);
			if (i < 2)
				cat(buf, n, &off, ": %s", s->implausible_why[i]);
		}
		cat(buf, n, &off, "%s)", s->implausible > HAV_JOURNAL_SCAN_LIST ? "; ..." : "");
	}
	if (s->overflow)
		cat(buf, n, &off, "; %u records of devices beyond the %d-device table left out",
		    s->overflow, HAV_JOURNAL_DEVICES_MAX);
	return (int)off;
}

/* ---- file ---------------------------------------------------------------------------------- */

static void fill(hav_journal_rec *r, const struct entry *e, uint64_t seq)
{
	memset(r, 0, sizeof *r);
	r->magic = HAV_JOURNAL_MAGIC;
	r->version = HAV_JOURNAL_VERSION;
	r->seq = seq;
	r->wall_s = (int64_t)time(NULL);
	r->day = e->day;
	r->state_size = sizeof r->st;
	memcpy(r->device_id, e->device_id, sizeof r->device_id);
	r->st = e->st;
	r->fs_hz = (float)e->fs_hz;
	r->crc = hav_crc32(r, offsetof(hav_journal_rec, crc));
}

/* The records a flush writes: the entries copied under the table's lock (memory only; the
 * records and their CRCs are made after it), so that the disk is waited for without it. gen[i]
 * is entry i's change count at the copy (every entry's, written or not), and every entry
 * copied is marked pending (its slot is not reused meanwhile; the entries keep their indices,
 * as only a flush, which holds io, purges). */
struct snap {
	struct entry *ent; /* the entries to write, as they were */
	uint64_t *seq;     /* their records' sequence numbers */
	hav_journal_rec *r;
	size_t nrec;
	uint64_t *gen;
	size_t nent;
};

static void snap_free(struct snap *sn)
{
	free(sn->ent);
	free(sn->seq);
	free(sn->r);
	free(sn->gen);
}

/* all: every entry with a dose of a day still kept (compaction); else the changed ones */
static int snap_take(hav_journal *j, int all, int32_t oldest, struct snap *sn)
{
	memset(sn, 0, sizeof *sn);
	pthread_mutex_lock(&j->lock);
	size_t n = j->n ? j->n : 1;
	sn->ent = malloc(n * sizeof *sn->ent);
	sn->seq = malloc(n * sizeof *sn->seq);
	sn->r = malloc(n * REC);
	sn->gen = malloc(n * sizeof *sn->gen);
	if (!sn->ent || !sn->seq || !sn->r || !sn->gen) {
		pthread_mutex_unlock(&j->lock);
		snap_free(sn);
		return -ENOMEM;
	}
	for (size_t i = 0; i < j->n; i++) {
		struct entry *e = &j->e[i];
		sn->gen[i] = e->gen;
		if (all ? no_dose(&e->st) || e->day < oldest : !e->dirty)
			continue;
		sn->ent[sn->nrec] = *e;
		sn->seq[sn->nrec++] = ++j->seq;
		e->pending = 1;
	}
	sn->nent = j->n;
	pthread_mutex_unlock(&j->lock);
	for (size_t k = 0; k < sn->nrec; k++)
		fill(&sn->r[k], &sn->ent[k], sn->seq[k]);
	return 0;
}

/* Under the table's lock, after the copy's write: when it is on disk (ok), an entry not
 * changed since the copy is written (one not copied had nothing to write: not changed, or,
 * at a compaction, nothing the new file needs); an entry changed meanwhile stays changed. */
static void snap_mark(hav_journal *j, const struct snap *sn, int ok)
{
	for (size_t i = 0; i < sn->nent; i++) {
		struct entry *e = &j->e[i];
		if (ok && e->gen == sn->gen[i])
			e->dirty = 0;
		e->pending = 0;
	}
}

static void snap_done(hav_journal *j, struct snap *sn, int ok)
{
	pthread_mutex_lock(&j->lock);
	snap_mark(j, sn, ok);
	pthread_mutex_unlock(&j->lock);
	snap_free(sn);
}

/* Rewrite the journal as one record per device with a dose: a new file (tmp, fsync, rename,
 * directory fsync) that becomes the append descriptor. io held. */
static int compact(hav_journal *j)
{
	char tmp[320];
	int32_t oldest = oldest_day((int64_t)time(NULL));
	struct snap sn;
	int fd, dfd, rc;

	if ((rc = snap_take(j, 1, oldest, &sn)) < 0)
		return rc;
	snprintf(tmp, sizeof tmp, "%s.tmp", j->path);
	fd = hav_statefile_create(tmp, O_WRONLY | O_APPEND, 0640, NULL, 0);
	if (fd == -ENOENT && mkdir(j->dir, 0750) == 0)
		fd = hav_statefile_create(tmp, O_WRONLY | O_APPEND, 0640, NULL, 0);
	if (fd < 0) {
		snap_done(j, &sn, 0);
		return fd;
	}
	rc = hav_statefile_write_all(fd, sn.r, sn.nrec * REC);
	if (!rc && fsync(fd) < 0)
		rc = -errno;
	if (!rc && rename(tmp, j->path) < 0)
		rc = -errno;
	if (rc) {
		close(fd); /* unchecked: failed already; the copy is discarded */
		/* the old journal is untouched; the partial copy goes (ENOENT is fine too) */
		(void)unlink(tmp);
		snap_done(j, &sn, 0);
		return rc;
	}
	/* unchecked: without the directory's fsync a power loss leaves the old journal or the
	 * new one, either of them complete */
	if ((dfd = open(j->dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC)) >= 0) {
		(void)fsync(dfd);
		close(dfd);
	}
	/* unchecked: the old file's records are all in the new one, synced above */
	if (j->fd >= 0)
		close(j->fd);
	j->fd = fd;
	j->size = (uint64_t)sn.nrec * REC;
	pthread_mutex_lock(&j->lock);
	j->writable = 1;
	snap_mark(j, &sn, 1);
	purge(j, oldest);
	pthread_mutex_unlock(&j->lock);
	snap_free(&sn);
	return 0;
}

/* Keep the file as read beside the compacted one, for whoever wants to know what was lost. */
static void keep_damaged(hav_journal *j, char *note, size_t n)
{
	char kept[320];

	snprintf(kept, sizeof kept, "%s.damaged", j->path);
	/* ENOENT when there is no older copy; any other failure shows in the link below */
	(void)unlink(kept);
	if (link(j->path, kept) == 0)
		snprintf(note, n, " (the file as read is kept as %s)", kept);
	else
		snprintf(note, n, " (no copy kept: %s)", strerror(errno));
}

/* Read the journal into the table (entries put since open win over the file). 0; -EINVAL when
 * the path holds no regular file; -errno when it cannot be read. */
static int load(hav_journal *j, char *err, size_t errlen)
{
	char line[900], note[400] = "";
	int64_t now = (int64_t)time(NULL);
	int fd = hav_statefile_open(j->path, O_RDONLY, err, errlen);
	int rc;

	if (fd == -ENOENT) {
		memset(&j->scan, 0, sizeof j->scan);
		j->loaded = 1;
		return 0;
	}
	if (fd < 0)
		return fd;
	rc = load_fd(j, fd, now);
	close(fd); /* unchecked: read only */
	if (rc < 0) {
		snprintf(err, errlen, "%s: %s", j->path, strerror(-rc));
		return rc;
	}
	if (hav_journal_scan_line(&j->scan, j->path, line, sizeof line) > 0) {
		keep_damaged(j, note, sizeof note);
		hav_warn("dose journal: %s%s", line, note);
		snprintf(line, sizeof line, "damaged at start: %llu bytes and %u implausible "
			 "record%s skipped: %s", (unsigned long long)j->scan.damaged_bytes,
			 j->scan.implausible, j->scan.implausible == 1 ? "" : "s", j->path);
		alert_raise(j, ALERT_DAMAGED, HAV_LOG_WARN, line);
	}
	if (j->scan.stale)
		hav_info("dose journal: %u devices' doses of days before yesterday forgotten",
			 j->scan.stale);
	return 0;
}

/* The state directory or the journal cannot be used: the dose stays in memory. io held. */
static void dir_failed(hav_journal *j, int rc, const char *what)
{
	char text[512];

	j->open_err = -rc;
	/* the condition first: the status carries the first 127 characters */
	snprintf(text, sizeof text, "dose kept in memory only, retried every %d s: %s",
		 HAV_JOURNAL_RETRY_S, what);
	alert_raise_io(j, ALERT_DIR, HAV_LOG_ERR, text);
}

static hav_journal *journal_new(int backed);
static void journal_free(hav_journal *j);

/* Read the journal that could not be read at start into a table of its own, without the
 * table's lock (it waits for the disk), then merge it under the lock: a dose put since open
 * wins over the file's, as at open. io held. */
static int reload(hav_journal *j, char *err, size_t errlen)
{
	hav_journal *img = journal_new(0);
	int rc;

	if (!img) {
		snprintf(err, errlen, "%s: %s", j->path, strerror(ENOMEM));
		return -ENOMEM;
	}
	memcpy(img->dir, j->dir, sizeof img->dir);
	memcpy(img->path, j->path, sizeof img->path);
	if ((rc = load(img, err, errlen)) < 0) {
		journal_free(img);
		return rc;
	}
	int32_t oldest = oldest_day((int64_t)time(NULL));
	uint32_t left = 0;
	char text[420], line[900], note[400] = "";
	pthread_mutex_lock(&j->lock);
	/* Everything in the table was put since open. The resets among it were kept for the
	 * devices the unread file might know: those it does not know hold nothing to write (they
	 * go, making room for its doses); the others, and every dose, are marked so that no dose
	 * of the file takes their place (claim's last resort gives a reset up to a dose) */
	for (size_t i = 0; i < j->n; i++) {
		struct entry *e = &j->e[i];
		if (no_dose(&e->st) && !find(img, e->device_id))
			e->dirty = 0;
		else
			e->pending = 1; /* no flush's copy is under way: io is held */
	}
	(void)purge(j, oldest);
	for (size_t i = 0; i < img->n; i++) {
		const struct entry *f = &img->e[i];
		struct entry *e = find(j, f->device_id);
		if (e) /* put since open: newer than the file */
			continue;
		if (!(e = claim(j, f->device_id, oldest, &f->st))) {
			left++;
			continue;
		}
		e->day = f->day;
		e->st = f->st;
		e->fs_hz = f->fs_hz;
	}
	for (size_t i = 0; i < j->n; i++)
		j->e[i].pending = 0;
	if (img->seq > j->seq)
		j->seq = img->seq;
	img->scan.overflow += left;
	j->scan = img->scan;
	j->loaded = 1;
	/* the damage was logged by the read itself (a warning with its details) */
	if (img->alerts & (1u << ALERT_DAMAGED))
		(void)alert_set(j, ALERT_DAMAGED, img->why[ALERT_DAMAGED]);
	if (left) {
		/* the doses the table has no room for are lost at the compaction: as damage */
		snprintf(text, sizeof text, "%u devices' doses of the file left out at its late "
			 "read (the %d-device table is full): %s", left, HAV_JOURNAL_DEVICES_MAX,
			 j->path);
		(void)alert_set(j, ALERT_DAMAGED, text);
		hav_journal_scan_line(&j->scan, j->path, line, sizeof line);
	}
	pthread_mutex_unlock(&j->lock);
	if (left) {
		keep_damaged(j, note, sizeof note); /* before the compaction rewrites the file */
		hav_warn("dose journal: %s%s", line, note);
	}
	journal_free(img);
	return 0;
}

/* Bring a journal that could not be opened into use: read it if that never worked, compact.
 * io held. */
static void reopen(hav_journal *j, uint64_t now)
{
	char err[400], what[460];
	size_t n;
	int rc = 0;

	j->retry_ns = now + JOURNAL_RETRY_NS;
	if (!j->loaded && (rc = reload(j, err, sizeof err)) < 0) {
		snprintf(what, sizeof what, "%s (not read)", err);
		dir_failed(j, rc, what);
		return;
	}
	if ((rc = compact(j)) < 0) {
		snprintf(what, sizeof what, "%s: %s", j->dir, strerror(-rc));
		dir_failed(j, rc, what);
		return;
	}
	j->open_err = 0;
	pthread_mutex_lock(&j->lock);
	n = j->n;
	pthread_mutex_unlock(&j->lock);
	snprintf(what, sizeof what, "%s is written again (%zu devices)", j->path, n);
	alert_clear_io(j, ALERT_DIR, what);
}

/* Undo a failed append: truncate back to the last good length. io held. */
static void append_failed(hav_journal *j, uint64_t good, int rc, size_t nrec)
{
	char text[512];
	struct stat st;

	if (ftruncate(j->fd, (off_t)good) < 0)
		/* the torn bytes stay: recovery skips them and resynchronises on the next record */
		j->size = fstat(j->fd, &st) == 0 ? (uint64_t)st.st_size : good;
	j->append_err = -rc;
	snprintf(text, sizeof text, "append failed and undone, dose kept in memory, retried at "
		 "every flush: %s: %s (%zu records; back to %llu bytes)", j->path, strerror(-rc),
		 nrec, (unsigned long long)good);
	alert_raise_io(j, ALERT_WRITE, HAV_LOG_ERR, text);
}

static void write_ok(hav_journal *j, int *err, const char *what)
{
	char text[400];

	*err = 0;
	if (j->append_err || j->compact_err)
		return;
	snprintf(text, sizeof text, "%s: %s", j->path, what);
	alert_clear_io(j, ALERT_WRITE, text);
}

/* Append a record of every changed device, fdatasync; on any failure nothing stays half
 * written and the devices stay changed. io held; the table's lock only to copy and to mark. */
static int append_dirty(hav_journal *j)
{
	uint64_t good = j->size;
	struct snap sn;
	int rc;

	if ((rc = snap_take(j, 0, 0, &sn)) < 0) {
		append_failed(j, good, rc, 0); /* nothing written: raised, retried at every flush */
		return rc;
	}
	size_t nrec = sn.nrec;
	if (!nrec) {
		snap_done(j, &sn, 0);
		return 0;
	}
	rc = hav_statefile_write_all(j->fd, sn.r, nrec * REC);
	if (!rc && fdatasync(j->fd) < 0)
		rc = -errno;
	snap_done(j, &sn, !rc);
	if (rc) {
		append_failed(j, good, rc, nrec);
		return rc;
	}
	j->size = good + (uint64_t)nrec * REC;
	if (j->append_err) {
		char what[64];
		snprintf(what, sizeof what, "appends work again (%zu records written)", nrec);
		write_ok(j, &j->append_err, what);
	}
	return 0;
}

/* ---- API ----------------------------------------------------------------------------------- */

static hav_journal *journal_new(int backed)
{
	hav_journal *j = calloc(1, sizeof *j);

	if (!j)
		return NULL;
	j->e = calloc(HAV_JOURNAL_DEVICES, sizeof *j->e);
	j->scratch = hav_exposure_create(1000.0);
	if (!j->e || !j->scratch) {
		free(j->e);
		hav_exposure_destroy(j->scratch);
		free(j);
		return NULL;
	}
	j->cap = HAV_JOURNAL_DEVICES;
	j->fd = -1;
	j->backed = backed;
	/* the table's lock inherits the priority of who waits for it (havd's publisher, SCHED_FIFO,
	 * waits on the store thread's copy); unchecked: these attributes cannot fail on Linux */
	pthread_mutexattr_t pi;
	pthread_mutexattr_init(&pi);
	pthread_mutexattr_setprotocol(&pi, PTHREAD_PRIO_INHERIT);
	pthread_mutex_init(&j->lock, &pi);
	pthread_mutexattr_destroy(&pi);
	pthread_mutex_init(&j->io, NULL);
	return j;
}

static void journal_free(hav_journal *j)
{
	/* unchecked: what the journal holds is written and synced by hav_journal_flush; the
	 * close and the destroy of an unlocked mutex cannot lose more */
	if (j->fd >= 0)
		close(j->fd);
	pthread_mutex_destroy(&j->lock);
	pthread_mutex_destroy(&j->io);
	hav_exposure_destroy(j->scratch);
	free(j->e);
	free(j);
}

hav_journal *hav_journal_open(const char *dir, char *err, size_t errlen)
{
	char what[460];
	hav_journal *j;
	int rc;

	if (!dir || !*dir) {
		snprintf(err, errlen, "no state directory");
		errno = EINVAL;
		return NULL;
	}
	if (!(j = journal_new(1))) {
		snprintf(err, errlen, "out of memory");
		errno = ENOMEM;
		return NULL;
	}
	if ((size_t)snprintf(j->dir, sizeof j->dir, "%s", dir) >= sizeof j->dir ||
	    (size_t)snprintf(j->path, sizeof j->path, "%s/dose.journal", dir) >= sizeof j->path) {
		snprintf(err, errlen, "%.200s...: state directory name too long", dir);
		journal_free(j);
		errno = ENAMETOOLONG;
		return NULL;
	}
	rc = load(j, err, errlen);
	if (rc == -EINVAL) {
		/* something planted or misplaced under the journal's name: the operator decides */
		size_t k = strlen(err);
		snprintf(err + k, errlen - k, " (refused: move it away)");
		journal_free(j);
		errno = EINVAL;
		return NULL;
	}
	j->retry_ns = mono_ns() + JOURNAL_RETRY_NS;
	if (rc < 0) {
		snprintf(what, sizeof what, "%s (not read)", err);
		dir_failed(j, rc, what);
	} else if ((rc = compact(j)) < 0) {
		snprintf(what, sizeof what, "%s: %s", j->dir, strerror(-rc));
		dir_failed(j, rc, what);
	}
	return j;
}

hav_journal *hav_journal_recover_buf(const void *buf, size_t len, int64_t now_s,
				     hav_journal_scan *scan)
{
	hav_journal *j;
	struct scan c;

	if (!buf && len) {
		errno = EINVAL;
		return NULL;
	}
	if (!(j = journal_new(0))) {
		errno = ENOMEM;
		return NULL;
	}
	scan_begin(&c, j, now_s);
	j->scan.bytes = len;
	if (len)
		scan_window(&c, buf, len, 0, 1);
	scan_end(&c);
	if (scan)
		*scan = j->scan;
	return j;
}

hav_journal *hav_journal_recover_file(const char *path, int64_t now_s, hav_journal_scan *scan,
				      char *err, size_t errlen)
{
	hav_journal *j;
	int fd, rc;

	if (!path) {
		snprintf(err, errlen, "no path");
		errno = EINVAL;
		return NULL;
	}
	fd = hav_statefile_open(path, O_RDONLY, err, errlen);
	if (fd < 0) {
		errno = -fd;
		return NULL;
	}
	/* unchecked closes: read only */
	if (!(j = journal_new(0))) {
		close(fd);
		snprintf(err, errlen, "out of memory");
		errno = ENOMEM;
		return NULL;
	}
	rc = load_fd(j, fd, now_s);
	close(fd);
	if (rc < 0) {
		snprintf(err, errlen, "%s: %s", path, strerror(-rc));
		journal_free(j);
		errno = -rc;
		return NULL;
	}
	if (scan)
		*scan = j->scan;
	return j;
}

void hav_journal_scan_get(const hav_journal *j, hav_journal_scan *out)
{
	if (!out)
		return;
	if (!j)
		memset(out, 0, sizeof *out);
	else
		*out = j->scan;
}

uint64_t hav_journal_dropped_bytes(const hav_journal *j)
{
	return j ? j->scan.damaged_bytes : 0;
}

void hav_journal_health_get(hav_journal *j, hav_journal_health *out)
{
	static const int order[ALERT_COUNT] = {ALERT_DIR, ALERT_WRITE, ALERT_FULL, ALERT_DAMAGED};

	if (!out)
		return;
	memset(out, 0, sizeof *out);
	if (!j)
		return;
	pthread_mutex_lock(&j->lock);
	out->alerts = j->alerts;
	for (int i = 0; i < ALERT_COUNT; i++)
		if (j->alerts & (1u << order[i])) {
			snprintf(out->text, sizeof out->text, "%s", j->why[order[i]]);
			break;
		}
	out->devices = j->n;
	out->writable = j->writable;
	pthread_mutex_unlock(&j->lock);
}

/* A device's dose of a day and the rate of its counts (fs_hz may be NULL). */
static int lookup(hav_journal *j, const char *device_id, int32_t day, hav_exposure_state *out,
		  double *fs_hz)
{
	struct entry *e;
	int rc = -ENOENT;

	if (!j || !device_id || !out)
		return -EINVAL;
	pthread_mutex_lock(&j->lock);
	e = find(j, device_id);
	if (e && e->day == day) {
		*out = e->st;
		if (fs_hz)
			*fs_hz = e->fs_hz;
		rc = 0;
	}
	pthread_mutex_unlock(&j->lock);
	return rc;
}

int hav_journal_lookup(hav_journal *j, const char *device_id, int32_t day,
		       hav_exposure_state *out)
{
	return lookup(j, device_id, day, out, NULL);
}

int hav_journal_restore(hav_journal *j, const char *device_id, int32_t day, double fs_hz,
			hav_exposure_state *out, char *why, size_t whylen)
{
	int rc;

	double from = 0.0;

	if (!(isfinite(fs_hz) && fs_hz > 0.0))
		return -EINVAL;
	if ((rc = lookup(j, device_id, day, out, &from)) < 0)
		return rc;
	/* the rate comes back as a float: one it cannot hold exactly (10000/3 Hz) is the same */
	if (from > 0.0 && fabs(from - fs_hz) > 1e-6 * fs_hz) {
		/* the same time and energy at the new rate: n samples of a mean square m at fs
		 * are n fs'/fs samples of it at fs' */
		double k = fs_hz / from;
		out->n_included = (uint64_t)llround((double)out->n_included * k);
		out->n_excluded = (uint64_t)llround((double)out->n_excluded * k);
		for (int a = 0; a < 3; a++) {
			out->sum_sq[a] *= k;
			out->sum_sq_c[a] *= k;
			out->run_acc[a] = 0.0; /* the sub-block is of samples at the old rate */
		}
		out->run_fill = 0;
	}
	double t = ((double)out->n_included + (double)out->n_excluded) / fs_hz;
	if (t > HAV_JOURNAL_DAY_S)
		return say(why, whylen, "%.0f s counted at %g Hz, more than a dose day holds "
			   "(%.0f s)", t, fs_hz, HAV_JOURNAL_DAY_S);
	return 0;
}

int hav_journal_put(hav_journal *j, const char *device_id, int32_t day,
		    const hav_exposure_state *st, double fs_hz)
{
	struct entry *e;
	char text[256];
	int rc = 0, full_raised = 0;

	if (!j || !hav_device_id_valid(device_id) || !st || !rate_ok(fs_hz))
		return -EINVAL;
	pthread_mutex_lock(&j->lock);
	e = find(j, device_id);
	/* nothing to record for a device without a dose: a reset of a device the journal does
	 * not know (unless the file is still to be read, where it may have one) */
	if (!e && no_dose(st) && j->loaded)
		goto out;
	if (!e && !(e = claim(j, device_id, day, st))) {
		j->refused++;
		if (!(j->alerts & (1u << ALERT_FULL))) {
			snprintf(text, sizeof text, "table full: %d devices with a dose today; the "
				 "dose of %s is not journaled", HAV_JOURNAL_DEVICES_MAX, device_id);
			full_raised = alert_set(j, ALERT_FULL, text);
		}
		rc = -ENOSPC;
		goto out;
	}
	if (e->day != day || memcmp(&e->st, st, sizeof *st) || e->fs_hz != fs_hz) {
		e->day = day;
		e->st = *st;
		e->fs_hz = fs_hz;
		e->dirty = 1;
		e->gen = ++j->gen;
	}
	e->put = 1;
out:
	pthread_mutex_unlock(&j->lock);
	if (full_raised) /* logged after the lock: the publisher's own thread, a slow log */
		alert_log(j, ALERT_FULL, HAV_LOG_ERR, text);
	return rc;
}

int hav_journal_flush(hav_journal *j)
{
	uint64_t now = mono_ns();
	int rc = 0;

	if (!j)
		return -EINVAL;
	pthread_mutex_lock(&j->io);
	if (!j->backed)
		goto out;
	if (j->fd < 0 && now >= j->retry_ns)
		reopen(j, now);
	if (j->fd < 0) {
		rc = -j->open_err;
		goto out;
	}
	rc = append_dirty(j);
	if (!rc && j->size > JOURNAL_COMPACT && now >= j->retry_ns) {
		if ((rc = compact(j)) < 0) {
			char text[512];
			j->retry_ns = now + JOURNAL_RETRY_NS;
			j->compact_err = -rc;
			snprintf(text, sizeof text, "cannot compact, appends go on, retried every "
				 "%d s: %s: %s (%llu bytes)", HAV_JOURNAL_RETRY_S, j->path,
				 strerror(-rc), (unsigned long long)j->size);
			alert_raise_io(j, ALERT_WRITE, HAV_LOG_ERR, text);
		} else if (j->compact_err) {
			write_ok(j, &j->compact_err, "compacted again");
		}
	}
	pthread_mutex_lock(&j->lock);
	int room = !j->refused && alert_unset(j, ALERT_FULL);
	j->refused = 0;
	pthread_mutex_unlock(&j->lock);
	if (room)
		hav_notice("dose journal: room again for every device's dose");
out:
	pthread_mutex_unlock(&j->io);
	return rc;
}

int hav_journal_close(hav_journal *j)
{
	int rc = 0;

	if (!j)
		return 0;
	if (j->backed) {
		pthread_mutex_lock(&j->io);
		j->retry_ns = 0; /* one more attempt at a journal that could not be opened */
		pthread_mutex_unlock(&j->io);
		rc = hav_journal_flush(j);
		if (rc < 0) {
			size_t n = 0;
			for (size_t i = 0; i < j->n; i++)
				if (j->e[i].dirty)
					n++;
			hav_err("dose journal: %s: %s: the latest dose of %zu devices is not written "
				"and is lost at this stop", j->path, strerror(-rc), n);
		}
	}
	journal_free(j);
	return rc;
}
