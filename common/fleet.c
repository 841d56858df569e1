// SPDX-License-Identifier: MIT
// havfleet's join of partial exposures into people's days and alerts (fleet.h).
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <havtune/ids.h>
#include <havtune/shm_abi.h>

#include "day.h"
#include "exposure.h"
#include "fleet.h"
#include "partial.h"

#define KEY_MAX 192

struct part {
	hav_fleet_partial p;
	char key[KEY_MAX];
	int op;    /* index in f->ops, -1 when unassigned */
	int dev;   /* index in f->devs */
};
struct oper {
	char key[KEY_MAX];
	char id[64], day[32];
	int parts[HAV_FLEET_TOOLS];
	unsigned n;
	int queued;
};
struct dev {
	char key[KEY_MAX];
	char id[64], day[32];
	int parts[HAV_FLEET_HOLDERS];
	unsigned n;
	int64_t calib_time_s;      /* the newest calibration check seen for the day (0: none) */
	double calib_deviation_pct;
};
struct alert {
	hav_fleet_alert a;
	int queued;
};
/* Open addressing over indices into one of the arrays (slot = index + 1, 0 empty). */
struct map {
	int *slot;
	size_t cap;
};

struct hav_fleet {
	hav_fleet_config c;
	struct part *parts;
	size_t n_parts, cap_parts;
	struct oper *ops;
	size_t n_ops, cap_ops;
	struct dev *devs;
	size_t n_devs, cap_devs;
	struct alert *alerts;
	size_t n_alerts, cap_alerts;
	struct map m_parts, m_ops, m_devs, m_alerts;
	int *op_queue;             /* people's days to publish */
	size_t n_op_queue, cap_op_queue;
	int *al_queue;             /* alerts to publish */
	size_t n_al_queue, cap_al_queue;
	char newest_day[32];       /* the latest day seen */
};

enum { M_PART, M_OP, M_DEV, M_ALERT };

static const char *key_at(const hav_fleet *f, int which, int i)
{
	switch (which) {
	case M_PART: return f->parts[i].key;
	case M_OP: return f->ops[i].key;
	case M_DEV: return f->devs[i].key;
	default: return f->alerts[i].a.alert_id;
	}
}

static uint64_t hash_str(const char *s)
{
	uint64_t h = 1469598103934665603ull; /* FNV-1a */
	for (; *s; s++)
		h = (h ^ (unsigned char)*s) * 1099511628211ull;
	return h;
}

/* Slot of key: where it is (*found 1) or where it would go. */
static size_t map_slot(const hav_fleet *f, const struct map *m, int which, const char *key,
		       int *found)
{
	size_t i = (size_t)hash_str(key) & (m->cap - 1);
	for (;; i = (i + 1) & (m->cap - 1)) {
		if (!m->slot[i]) {
			*found = 0;
			return i;
		}
		if (!strcmp(key_at(f, which, m->slot[i] - 1), key)) {
			*found = 1;
			return i;
		}
	}
}

static int map_find(const hav_fleet *f, const struct map *m, int which, const char *key)
{
	int found;
	size_t i;

	if (!m->cap)
		return -1;
	i = map_slot(f, m, which, key, &found);
	return found ? m->slot[i] - 1 : -1;
}

/* Insert index idx (its key is already in the array); keeps the load under one half. */
static int map_insert(hav_fleet *f, struct map *m, int which, int idx, size_t count)
{
	int found;

	if ((count + 1) * 2 > m->cap) {
		size_t cap = m->cap ? m->cap * 2 : 64;
		int *old = m->slot;
		size_t oldcap = m->cap;
		m->slot = calloc(cap, sizeof *m->slot);
		if (!m->slot) {
			m->slot = old;
			return -ENOMEM;
		}
		m->cap = cap;
		for (size_t i = 0; i < oldcap; i++)
			if (old[i])
				m->slot[map_slot(f, m, which, key_at(f, which, old[i] - 1), &found)] =
					old[i];
		free(old);
	}
	m->slot[map_slot(f, m, which, key_at(f, which, idx), &found)] = idx + 1;
	return 0;
}

/* Room for one more element of size sz in *arr. */
static int grow(void **arr, size_t *cap, size_t n, size_t sz)
{
	void *p;
	size_t c;

	if (n < *cap)
		return 0;
	c = *cap ? *cap * 2 : 64;
	p = realloc(*arr, c * sz);
	if (!p)
		return -ENOMEM;
	*arr = p;
	*cap = c;
	return 0;
}

void hav_fleet_config_default(hav_fleet_config *c)
{
	c->approach_fraction = 0.8;
	c->excluded_fraction = 0.1;
	c->overload_fraction = 0.05;
	c->min_trigger_s = 60;
	c->keep_days = 2;
	c->max_partials = 100000;
	c->calibration_tolerance_pct = 5;
	c->calibration_max_age_h = 0;
}

static int config_ok(const hav_fleet_config *c)
{
	return c->approach_fraction >= 0.1 && c->approach_fraction <= 0.99 &&
	       c->excluded_fraction >= 0 && c->excluded_fraction <= 1 &&
	       c->overload_fraction >= 0 && c->overload_fraction <= 1 &&
	       c->min_trigger_s >= 0 && isfinite(c->min_trigger_s) &&
	       c->keep_days >= 1 && c->keep_days <= 31 &&
	       c->max_partials >= 1 && c->max_partials <= 10000000 &&
	       c->calibration_tolerance_pct >= 0.1 && c->calibration_tolerance_pct <= 100 &&
	       c->calibration_max_age_h >= 0 && c->calibration_max_age_h <= 8784;
}

hav_fleet *hav_fleet_create(const hav_fleet_config *c)
{
	hav_fleet *f;

	if (!c || !config_ok(c)) {
		errno = EINVAL;
		return NULL;
	}
	f = calloc(1, sizeof *f);
	if (!f) {
		errno = ENOMEM;
		return NULL;
	}
	f->c = *c;
	return f;
}

static void clear_all(hav_fleet *f)
{
	free(f->parts);
	free(f->ops);
	free(f->devs);
	free(f->alerts);
	free(f->m_parts.slot);
	free(f->m_ops.slot);
	free(f->m_devs.slot);
	free(f->m_alerts.slot);
	free(f->op_queue);
	free(f->al_queue);
}

void hav_fleet_destroy(hav_fleet *f)
{
	if (!f)
		return;
	clear_all(f);
	free(f);
}

/* --- validation --- */

/* "a\x1fb" / "a\x1fb\x1fc" into key (each part < 64 bytes: the ids' and day's bounds). */
static void make_key(char key[KEY_MAX], const char *a, const char *b, const char *c)
{
	size_t na = strnlen(a, 63), nb = strnlen(b, 63), nc = c ? strnlen(c, 63) : 0;
	char *k = key;

	memcpy(k, a, na);
	k += na;
	*k++ = '\x1f';
	memcpy(k, b, nb);
	k += nb;
	if (c) {
		*k++ = '\x1f';
		memcpy(k, c, nc);
		k += nc;
	}
	*k = 0;
}

static int nonneg(double v)
{
	return isfinite(v) && v >= 0;
}

static int partial_ok(const hav_fleet_partial *p)
{
	time_t t;

	if (!hav_device_id_valid(p->device_id) ||
	    (strcmp(p->operator_id, HAV_OPERATOR_UNASSIGNED) && !hav_operator_id_valid(p->operator_id)))
		return 0;
	if (hav_day_parse(p->day, &t) < 0)
		return 0;
	/* its A(8) and points as its a_hv and time give them: a forged A(8) lowered a dose */
	return hav_exposure_consistent(p->ahv, p->trigger_s, p->a8, p->points) &&
	       nonneg(p->excluded_s) && nonneg(p->overload_s) && nonneg(p->run_ahv) &&
	       p->run_ahv <= HAV_EXPOSURE_AHV_MAX && p->excluded_s <= 86400 * 1.05 &&
	       p->overload_s <= p->excluded_s * (1 + 1e-9) + 1e-9 &&
	       (p->active == 0 || p->active == 1) && p->calib_time_s >= 0 &&
	       p->calib_time_s <= (int64_t)UINT32_MAX &&
	       (p->calib_time_s == 0 || (isfinite(p->calib_deviation_pct) &&
					 p->calib_deviation_pct >= HAV_SHM_CALIB_DEV_MIN &&
					 p->calib_deviation_pct <= HAV_SHM_CALIB_DEV_MAX));
}

/* --- queues --- */

static void queue_op(hav_fleet *f, int op)
{
	if (f->ops[op].queued)
		return;
	if (grow((void **)&f->op_queue, &f->cap_op_queue, f->n_op_queue, sizeof(int)) < 0)
		return; /* out of memory: the day is published with its next change */
	f->op_queue[f->n_op_queue++] = op;
	f->ops[op].queued = 1;
}

static void queue_alert(hav_fleet *f, int al)
{
	if (f->alerts[al].queued)
		return;
	if (grow((void **)&f->al_queue, &f->cap_al_queue, f->n_al_queue, sizeof(int)) < 0)
		return; /* out of memory: the alert goes out with its next change */
	f->al_queue[f->n_al_queue++] = al;
	f->alerts[al].queued = 1;
}

/* --- alerts --- */

static int alert_find(const hav_fleet *f, const char *id)
{
	return map_find(f, &f->m_alerts, M_ALERT, id);
}

/* A new alert, raised; -1 when there is no memory for it. */
static int alert_new(hav_fleet *f, const hav_fleet_alert *a)
{
	int i;

	if (grow((void **)&f->alerts, &f->cap_alerts, f->n_alerts, sizeof *f->alerts) < 0)
		return -1;
	i = (int)f->n_alerts;
	f->alerts[i].a = *a;
	f->alerts[i].queued = 0;
	if (map_insert(f, &f->m_alerts, M_ALERT, i, f->n_alerts) < 0)
		return -1;
	f->n_alerts++;
	return i;
}

static void alert_fill(hav_fleet_alert *a, const char *kind, const char *severity,
		       const char *op, const char *dev, const char *day, double value,
		       double threshold, uint64_t ts)
{
	memset(a, 0, sizeof *a);
	snprintf(a->alert_id, sizeof a->alert_id, "%s/%s/%s", kind, op[0] ? op : dev, day);
	snprintf(a->kind, sizeof a->kind, "%s", kind);
	snprintf(a->severity, sizeof a->severity, "%s", severity);
	snprintf(a->operator_id, sizeof a->operator_id, "%s", op);
	snprintf(a->device_id, sizeof a->device_id, "%s", dev);
	snprintf(a->day, sizeof a->day, "%s", day);
	a->value = value;
	a->threshold = threshold;
	a->state = HAV_ALERT_RAISED;
	a->raised_ns = a->changed_ns = ts;
}

/* A person's A(8) has reached a threshold: raised once per person and day, never cleared. */
static void threshold_alert(hav_fleet *f, const struct oper *o, const char *kind,
			    const char *severity, double a8, double threshold, uint64_t ts)
{
	hav_fleet_alert a;
	int i;

	if (!(a8 >= threshold))
		return;
	alert_fill(&a, kind, severity, o->id, "", o->day, a8, threshold, ts);
	if (alert_find(f, a.alert_id) >= 0)
		return;
	snprintf(a.message, sizeof a.message, "%s: A(8) %.3f m/s^2 reached %s %.3f m/s^2 on %s",
		 o->id, a8, !strcmp(kind, "approaching_eav") ? "the approach level" :
		 !strcmp(kind, "eav") ? "the EAV" : "the ELV", threshold, o->day);
	i = alert_new(f, &a);
	if (i >= 0)
		queue_alert(f, i);
}

/* A condition alert (device problems, faults): raised while it holds, cleared when it stops. */
static void condition_alert(hav_fleet *f, const char *kind, const char *severity,
			    const char *dev, const char *day, int on, double value,
			    double threshold, const char *what, uint64_t ts)
{
	hav_fleet_alert a;
	int i;

	alert_fill(&a, kind, severity, "", dev, day, value, threshold, ts);
	i = alert_find(f, a.alert_id);
	if (on && i < 0) {
		snprintf(a.message, sizeof a.message, "%s: %s on %s", dev, what, day);
		i = alert_new(f, &a);
		if (i >= 0)
			queue_alert(f, i);
	} else if (on && f->alerts[i].a.state == HAV_ALERT_CLEARED) {
		hav_fleet_alert *e = &f->alerts[i].a;
		e->state = HAV_ALERT_RAISED;
		e->raised_ns = e->changed_ns = ts;
		e->value = value;
		e->ack_by[0] = 0;
		snprintf(e->message, sizeof e->message, "%s: %s on %s", dev, what, day);
		queue_alert(f, i);
	} else if (!on && i >= 0 && f->alerts[i].a.state != HAV_ALERT_CLEARED) {
		f->alerts[i].a.state = HAV_ALERT_CLEARED;
		f->alerts[i].a.changed_ns = ts;
		f->alerts[i].a.value = value;
		queue_alert(f, i);
	}
}

static void operator_compute(const hav_fleet *f, const struct oper *o, hav_fleet_operator *out);

static void evaluate_operator(hav_fleet *f, int op, uint64_t ts)
{
	hav_fleet_operator r;
	const struct oper *o = &f->ops[op];

	operator_compute(f, o, &r);
	threshold_alert(f, o, "approaching_eav", "info", r.a8, f->c.approach_fraction * HAV_EAV, ts);
	threshold_alert(f, o, "eav", "warning", r.a8, HAV_EAV, ts);
	threshold_alert(f, o, "elv", "critical", r.a8, HAV_ELV, ts);
}

/* Is the condition alert KIND/DEV/DAY raised (or acknowledged) now? */
static int condition_on(const hav_fleet *f, const char *kind, const char *dev, const char *day)
{
	char id[128];
	int i;

	snprintf(id, sizeof id, "%s/%s/%s", kind, dev, day);
	i = alert_find(f, id);
	return i >= 0 && f->alerts[i].a.state != HAV_ALERT_CLEARED;
}

/* The tool's calibration check of the day (the newest seen): failed beyond the tolerance, or
 * missing (none, or older than the maximum age at the partial's time) where one is required.
 * Each is raised while it holds and cleared by a newer, good check. */
static void evaluate_calibration(hav_fleet *f, const struct dev *d, uint64_t ts)
{
	double dev = fabs(d->calib_deviation_pct), age_h = 0, max_h = f->c.calibration_max_age_h;
	double tol = f->c.calibration_tolerance_pct;
	int have = d->calib_time_s > 0, failed, missing;
	char what[160] = "", when[HAV_UTC_SIZE] = "";

	if (have) {
		age_h = ((double)ts * 1e-9 - (double)d->calib_time_s) / 3600.0;
		if (age_h < 0)
			age_h = 0;
	}
	failed = have && dev > tol;
	missing = max_h > 0 && (!have || age_h > max_h);
	/* the messages are made only for an alert that holds (this runs on every partial) */
	if (have && (failed || missing))
		hav_utc_string(d->calib_time_s, when, sizeof when);
	if (failed)
		snprintf(what, sizeof what, "calibration check of %s failed: level %+.2f %% off "
			 "the reference (tolerance %g %%)", when, d->calib_deviation_pct, tol);
	condition_alert(f, "calibration", "warning", d->id, d->day, failed, have ? dev : 0, tol,
			what, ts);
	if (missing && have)
		snprintf(what, sizeof what, "used with a calibration check %.1f h old (%s; at most "
			 "%g h)", age_h, when, max_h);
	else if (missing)
		snprintf(what, sizeof what, "used with no calibration check on record (one is "
			 "required within %g h)", max_h);
	condition_alert(f, "calibration_missing", "warning", d->id, d->day, missing,
			have ? age_h : 0, max_h, what, ts);
}

/* Excluded and overload time of a tool's day (every holder, unassigned too) against its
 * trigger time; cleared below 80 % of the threshold so that it does not flicker. */
static void evaluate_device(hav_fleet *f, int dv, uint64_t ts)
{
	const struct dev *d = &f->devs[dv];
	double trig = 0, excl = 0, ovl = 0, total, fe, fo, te, to;
	char what[128];

	evaluate_calibration(f, d, ts);

	for (unsigned k = 0; k < d->n; k++) {
		const hav_fleet_partial *p = &f->parts[d->parts[k]].p;
		trig += p->trigger_s;
		excl += p->excluded_s;
		ovl += p->overload_s;
	}
	total = trig + excl;
	if (total < f->c.min_trigger_s || total <= 0)
		return;
	fe = excl / total;
	fo = ovl / total;
	te = f->c.excluded_fraction * (condition_on(f, "excluded_time", d->id, d->day) ? 0.8 : 1);
	to = f->c.overload_fraction * (condition_on(f, "overload", d->id, d->day) ? 0.8 : 1);
	snprintf(what, sizeof what, "%.1f %% of the trigger time excluded (invalid signal)",
		 100 * fe);
	condition_alert(f, "excluded_time", "warning", d->id, d->day, fe >= te && fe > 0, fe,
			f->c.excluded_fraction, what, ts);
	snprintf(what, sizeof what, "%.1f %% of the trigger time overloaded (sensor range)",
		 100 * fo);
	condition_alert(f, "overload", "warning", d->id, d->day, fo >= to && fo > 0, fo,
			f->c.overload_fraction, what, ts);
}

/* --- people's days --- */

static int tool_cmp(const void *a, const void *b)
{
	return strcmp(((const hav_fleet_tool *)a)->device_id, ((const hav_fleet_tool *)b)->device_id);
}

static void operator_compute(const hav_fleet *f, const struct oper *o, hav_fleet_operator *out)
{
	double a8sq = 0, points = 0, now_sq = 0, now;

	memset(out, 0, sizeof *out);
	snprintf(out->operator_id, sizeof out->operator_id, "%s", o->id);
	snprintf(out->day, sizeof out->day, "%s", o->day);
	for (unsigned k = 0; k < o->n; k++) {
		const hav_fleet_partial *p = &f->parts[o->parts[k]].p;
		hav_fleet_tool *t = &out->tools[k];
		snprintf(t->device_id, sizeof t->device_id, "%s", p->device_id);
		t->ahv = p->ahv;
		t->trigger_s = p->trigger_s;
		t->a8 = p->a8;
		t->points = p->points;
		a8sq += p->a8 * p->a8;  /* ISO 5349-1 eq. 3 */
		points += p->points;
		if (p->active)
			now_sq += p->run_ahv * p->run_ahv;
	}
	out->n_tools = o->n;
	qsort(out->tools, out->n_tools, sizeof *out->tools, tool_cmp);
	out->a8 = sqrt(a8sq);
	out->points = points;
	out->status = (int)hav_exposure_status_of(out->a8);
	now = sqrt(now_sq);
	out->time_to_eav_s = hav_time_to_limit_after(out->a8, now, HAV_EAV);
	out->time_to_elv_s = hav_time_to_limit_after(out->a8, now, HAV_ELV);
}

/* Index of the person's day / the tool's day of p, made if new; -1 on no memory. */
static int oper_of(hav_fleet *f, const hav_fleet_partial *p)
{
	char key[KEY_MAX];
	int i;

	make_key(key, p->operator_id, p->day, NULL);
	i = map_find(f, &f->m_ops, M_OP, key);
	if (i >= 0)
		return i;
	if (grow((void **)&f->ops, &f->cap_ops, f->n_ops, sizeof *f->ops) < 0)
		return -1;
	i = (int)f->n_ops;
	memset(&f->ops[i], 0, sizeof f->ops[i]);
	snprintf(f->ops[i].key, KEY_MAX, "%s", key);
	snprintf(f->ops[i].id, sizeof f->ops[i].id, "%s", p->operator_id);
	snprintf(f->ops[i].day, sizeof f->ops[i].day, "%s", p->day);
	if (map_insert(f, &f->m_ops, M_OP, i, f->n_ops) < 0)
		return -1;
	f->n_ops++;
	return i;
}

static int dev_of(hav_fleet *f, const char *device_id, const char *day)
{
	char key[KEY_MAX];
	int i;

	make_key(key, device_id, day, NULL);
	i = map_find(f, &f->m_devs, M_DEV, key);
	if (i >= 0)
		return i;
	if (grow((void **)&f->devs, &f->cap_devs, f->n_devs, sizeof *f->devs) < 0)
		return -1;
	i = (int)f->n_devs;
	memset(&f->devs[i], 0, sizeof f->devs[i]);
	snprintf(f->devs[i].key, KEY_MAX, "%s", key);
	snprintf(f->devs[i].id, sizeof f->devs[i].id, "%s", device_id);
	snprintf(f->devs[i].day, sizeof f->devs[i].day, "%s", day);
	if (map_insert(f, &f->m_devs, M_DEV, i, f->n_devs) < 0)
		return -1;
	f->n_devs++;
	return i;
}

static int same_partial(const hav_fleet_partial *a, const hav_fleet_partial *b)
{
	return a->ahv == b->ahv && a->trigger_s == b->trigger_s && a->a8 == b->a8 &&
	       a->points == b->points && a->excluded_s == b->excluded_s &&
	       a->overload_s == b->overload_s && a->run_ahv == b->run_ahv &&
	       a->active == b->active && a->calib_time_s == b->calib_time_s &&
	       (a->calib_time_s == 0 || a->calib_deviation_pct == b->calib_deviation_pct);
}

static void prune(hav_fleet *f);

/* The day's calibration check of a tool: the newest any of its partials carried. */
static int calib_latch(struct dev *d, int64_t time_s, double deviation_pct)
{
	if (time_s <= d->calib_time_s)
		return 0;
	d->calib_time_s = time_s;
	d->calib_deviation_pct = deviation_pct;
	return 1;
}

/* Store p; *op and *dv receive the indices to evaluate. */
static int store(hav_fleet *f, const hav_fleet_partial *p, int *op, int *dv)
{
	char key[KEY_MAX];
	int i, o = -1, d;
	int unassigned = !strcmp(p->operator_id, HAV_OPERATOR_UNASSIGNED);

	make_key(key, p->device_id, p->operator_id, p->day);
	i = map_find(f, &f->m_parts, M_PART, key);
	if (i >= 0) {
		const hav_fleet_partial *h = &f->parts[i].p;
		/* a partial is cumulative: its trigger time and A(8) never go back. One below
		 * the held (forged, replayed, a daemon that lost its state) would erase a
		 * person's measured dose (an audit) */
		if (hav_exposure_goes_back(p->trigger_s, p->a8, h->trigger_s, h->a8))
			return -ESTALE;
		int changed = !same_partial(h, p);
		f->parts[i].p = *p;
		*op = f->parts[i].op;
		*dv = f->parts[i].dev;
		changed |= calib_latch(&f->devs[*dv], p->calib_time_s, p->calib_deviation_pct);
		return changed;
	}
	if (f->n_parts >= f->c.max_partials)
		return -ENOSPC;
	if (!unassigned) {
		o = oper_of(f, p);
		if (o < 0)
			return -ENOMEM;
		if (f->ops[o].n >= HAV_FLEET_TOOLS)
			return -ENOSPC;
	}
	d = dev_of(f, p->device_id, p->day);
	if (d < 0)
		return -ENOMEM;
	if (f->devs[d].n >= HAV_FLEET_HOLDERS)
		return -ENOSPC;
	if (grow((void **)&f->parts, &f->cap_parts, f->n_parts, sizeof *f->parts) < 0)
		return -ENOMEM;
	i = (int)f->n_parts;
	f->parts[i].p = *p;
	snprintf(f->parts[i].key, KEY_MAX, "%s", key);
	f->parts[i].op = o;
	f->parts[i].dev = d;
	if (map_insert(f, &f->m_parts, M_PART, i, f->n_parts) < 0)
		return -ENOMEM;
	f->n_parts++;
	if (o >= 0)
		f->ops[o].parts[f->ops[o].n++] = i;
	f->devs[d].parts[f->devs[d].n++] = i;
	(void)calib_latch(&f->devs[d], p->calib_time_s, p->calib_deviation_pct);
	*op = o;
	*dv = d;
	return 1;
}

int hav_fleet_put(hav_fleet *f, const hav_fleet_partial *p)
{
	int r, op, dv;

	if (!f || !p || !partial_ok(p))
		return -EINVAL;
	if (strcmp(p->day, f->newest_day) > 0) {
		snprintf(f->newest_day, sizeof f->newest_day, "%s", p->day);
		prune(f);
	}
	r = store(f, p, &op, &dv);
	if (r <= 0)
		return r;
	if (op >= 0) {
		queue_op(f, op);
		evaluate_operator(f, op, p->ts_ns);
	}
	evaluate_device(f, dv, p->ts_ns);
	return 1;
}

/* Forget the days more than keep_days before the newest: rebuild from what stays. */
static void prune(hav_fleet *f)
{
	time_t newest, t;
	hav_fleet old = *f;
	int drop = 0;

	if (hav_day_parse(f->newest_day, &newest) < 0)
		return;
	for (size_t i = 0; i < f->n_parts && !drop; i++)
		drop = hav_day_parse(f->parts[i].p.day, &t) == 0 &&
		       (double)(newest - t) > f->c.keep_days * 86400.0;
	for (size_t i = 0; i < f->n_alerts && !drop; i++)
		drop = hav_day_parse(f->alerts[i].a.day, &t) == 0 &&
		       (double)(newest - t) > f->c.keep_days * 86400.0;
	if (!drop)
		return;
	memset(f, 0, sizeof *f);
	f->c = old.c;
	snprintf(f->newest_day, sizeof f->newest_day, "%s", old.newest_day);
	for (size_t i = 0; i < old.n_alerts; i++) {
		if (hav_day_parse(old.alerts[i].a.day, &t) == 0 &&
		    (double)(newest - t) > f->c.keep_days * 86400.0)
			continue;
		if (alert_new(f, &old.alerts[i].a) < 0)
			break; /* out of memory: the alerts left are raised again if they hold */
	}
	for (size_t i = 0; i < old.n_parts; i++) {
		int op, dv;
		if (hav_day_parse(old.parts[i].p.day, &t) == 0 &&
		    (double)(newest - t) > f->c.keep_days * 86400.0)
			continue;
		if (store(f, &old.parts[i].p, &op, &dv) < 0)
			break; /* out of memory: the partials left come back with their next sample */
	}
	/* a tool's check of the day is kept, not only what its latest partials carry */
	for (size_t i = 0; i < old.n_devs; i++) {
		int d = map_find(f, &f->m_devs, M_DEV, old.devs[i].key);
		if (d >= 0)
			(void)calib_latch(&f->devs[d], old.devs[i].calib_time_s,
					  old.devs[i].calib_deviation_pct);
	}
	/* what was waiting to go out still goes out (people's days and alerts that stayed) */
	for (size_t i = 0; i < old.n_op_queue; i++) {
		int o = map_find(f, &f->m_ops, M_OP, old.ops[old.op_queue[i]].key);
		if (o >= 0)
			queue_op(f, o);
	}
	for (size_t i = 0; i < old.n_al_queue; i++) {
		int a = alert_find(f, old.alerts[old.al_queue[i]].a.alert_id);
		if (a >= 0)
			queue_alert(f, a);
	}
	clear_all(&old);
}

int hav_fleet_fault(hav_fleet *f, const char *device_id, const char *day, int fault,
		    uint64_t ts_ns)
{
	time_t t;

	if (!f || !device_id || !day || !hav_device_id_valid(device_id) ||
	    hav_day_parse(day, &t) < 0)
		return -EINVAL;
	condition_alert(f, "fault", "critical", device_id, day, fault != 0, fault ? 1 : 0, 1,
			"the absorber's actuator is in FAULT", ts_ns);
	return 0;
}

int hav_fleet_ack(hav_fleet *f, const char *alert_id, const char *by, uint64_t ts_ns)
{
	hav_fleet_alert *a;
	int i;

	if (!f || !alert_id || !by || !hav_device_id_valid(by))
		return -EINVAL;
	i = alert_find(f, alert_id);
	if (i < 0)
		return -ENOENT;
	a = &f->alerts[i].a;
	if (a->state == HAV_ALERT_RAISED ||
	    (a->state == HAV_ALERT_ACKNOWLEDGED && ts_ns < a->changed_ns)) {
		a->state = HAV_ALERT_ACKNOWLEDGED;
		a->changed_ns = ts_ns;
		snprintf(a->ack_by, sizeof a->ack_by, "%s", by);
		queue_alert(f, i);
	}
	return 0;
}

static const char *const kinds[] = {"approaching_eav", "eav", "elv", "excluded_time", "overload",
				     "calibration", "calibration_missing", "fault"};

static int alert_ok(const hav_fleet_alert *a)
{
	time_t t;
	int kind_ok = 0;

	for (size_t k = 0; k < sizeof kinds / sizeof *kinds; k++)
		kind_ok |= !strcmp(a->kind, kinds[k]);
	if (!kind_ok || a->state < 0 || a->state > HAV_ALERT_ACKNOWLEDGED ||
	    hav_day_parse(a->day, &t) < 0 || !memchr(a->alert_id, 0, sizeof a->alert_id) ||
	    !memchr(a->message, 0, sizeof a->message) || !memchr(a->ack_by, 0, sizeof a->ack_by) ||
	    !memchr(a->severity, 0, sizeof a->severity) || !isfinite(a->value) ||
	    !isfinite(a->threshold))
		return 0;
	if (a->operator_id[0] ? !hav_device_id_valid(a->operator_id) : !hav_device_id_valid(a->device_id))
		return 0;
	/* what this instance would raise itself (alert_fill): a threshold alert is a person's
	 * (never cleared, its value the A(8) that reached the threshold), the others a tool's,
	 * and the id is kind/subject/day. A forged "elv ... cleared", or an id of one kind
	 * carrying another, held ahead of a person's crossing, kept the real alert from ever
	 * being raised (an audit) and was republished as this instance's own */
	int person = !strcmp(a->kind, "approaching_eav") || !strcmp(a->kind, "eav") ||
		     !strcmp(a->kind, "elv");
	char id[sizeof a->alert_id];
	if (person != (a->operator_id[0] != 0) || (person && a->device_id[0]) ||
	    (person && (a->state == HAV_ALERT_CLEARED || !(a->value >= a->threshold) ||
			!(a->threshold > 0))))
		return 0;
	snprintf(id, sizeof id, "%s/%s/%s", a->kind, person ? a->operator_id : a->device_id,
		 a->day);
	return !strcmp(id, a->alert_id);
}

int hav_fleet_adopt(hav_fleet *f, const hav_fleet_alert *a)
{
	hav_fleet_alert *m;
	int i, changed = 0;

	if (!f || !a || !alert_ok(a))
		return -EINVAL;
	i = alert_find(f, a->alert_id);
	if (i < 0) {
		i = alert_new(f, a);
		if (i < 0)
			return -ENOMEM;
		queue_alert(f, i);
		return 1;
	}
	m = &f->alerts[i].a;
	/* an earlier raise of the same episode: take its time, value and message */
	if (a->state != HAV_ALERT_CLEARED && m->state != HAV_ALERT_CLEARED &&
	    a->raised_ns < m->raised_ns) {
		m->raised_ns = a->raised_ns;
		m->value = a->value;
		memcpy(m->message, a->message, sizeof m->message);
		if (m->state == HAV_ALERT_RAISED)
			m->changed_ns = a->raised_ns;
		changed = 1;
	}
	if (a->state == HAV_ALERT_ACKNOWLEDGED && m->state != HAV_ALERT_CLEARED &&
	    (m->state == HAV_ALERT_RAISED || a->changed_ns < m->changed_ns ||
	     (a->changed_ns == m->changed_ns && strcmp(a->ack_by, m->ack_by) < 0))) {
		m->state = HAV_ALERT_ACKNOWLEDGED;
		m->changed_ns = a->changed_ns;
		memcpy(m->ack_by, a->ack_by, sizeof m->ack_by);
		changed = 1;
	}
	if (changed)
		queue_alert(f, i);
	return changed;
}

int hav_fleet_next_operator(hav_fleet *f, hav_fleet_operator *out)
{
	int op;

	if (!f || !f->n_op_queue)
		return 0;
	op = f->op_queue[0];
	memmove(f->op_queue, f->op_queue + 1, --f->n_op_queue * sizeof *f->op_queue);
	f->ops[op].queued = 0;
	operator_compute(f, &f->ops[op], out);
	return 1;
}

int hav_fleet_next_alert(hav_fleet *f, hav_fleet_alert *out)
{
	int al;

	if (!f || !f->n_al_queue)
		return 0;
	al = f->al_queue[0];
	memmove(f->al_queue, f->al_queue + 1, --f->n_al_queue * sizeof *f->al_queue);
	f->alerts[al].queued = 0;
	*out = f->alerts[al].a;
	return 1;
}

int hav_fleet_operator_get(const hav_fleet *f, const char *operator_id, const char *day,
			   hav_fleet_operator *out)
{
	char key[KEY_MAX];
	int i;

	if (!f || !operator_id || !day)
		return -EINVAL;
	make_key(key, operator_id, day, NULL);
	i = map_find(f, &f->m_ops, M_OP, key);
	if (i < 0)
		return -ENOENT;
	operator_compute(f, &f->ops[i], out);
	return 0;
}

void hav_fleet_counts(const hav_fleet *f, size_t *partials, size_t *operators, size_t *alerts)
{
	*partials = f ? f->n_parts : 0;
	*operators = f ? f->n_ops : 0;
	*alerts = f ? f->n_alerts : 0;
}

static const char *const state_names[] = {"raised", "cleared", "acknowledged"};

const char *hav_alert_state_name(int state)
{
	return state >= 0 && state <= HAV_ALERT_ACKNOWLEDGED ? state_names[state] : "?";
}

int hav_alert_state_from_name(const char *name)
{
	for (int i = 0; name && i <= HAV_ALERT_ACKNOWLEDGED; i++)
		if (!strcmp(name, state_names[i]))
			return i;
	return -1;
}
