// SPDX-License-Identifier: MIT
// havweb on DDS: a reader of every state topic, and the model the pages read: per device the
// latest exposure, set-point and spectrum with short trends, per (person, day) the latest
// Operator, alerts by id, and a ring of events for the pages' live updates. Every string of a
// sample is hostile: copied bounded and escaped to printable ASCII (hav_device_id_escape)
// before it is kept, so nothing raw ever reaches a page.
#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <time.h>

#include <dds/dds.h>
#include <havtune/havtune.h>
#include <havtune/ids.h>
#include <havtune/topics.h>

#include "ddssec.h"
#include "havweb.h"
#include "json.h"
#include "roles.h"

/* An escaped field of n raw bytes takes at most 4 n characters (hav_device_id_escape). */
#define ESC(n) (4 * (n) + 1)
#define EVENT_RING 256
#define EVENT_MIN_S 0.1   /* at most 10 events a second per device, person or alert */
#define TREND_STEP_S (WEB_TREND_S / WEB_TREND_POINTS)
#define MAX_DAEMONS 64
#define POLL_NS 20000000L
#define EVENT_TOOLS 8     /* tools carried in an operator event (the page fetches the rest) */

struct tpt { double t, v[3]; };

struct ring {
	struct tpt p[WEB_TREND_POINTS];
	unsigned head, n;     /* next slot; points held */
};

struct device {
	char id[ESC(64)], op[ESC(64)], mode[ESC(16)], day[ESC(32)], source[ESC(32)];
	int has_exp, has_sp, has_spec;
	double a8, points, ahv_day, run_ahv, tte, ttl, exp_s, excl_s;
	uint32_t flags, flags_seen;
	double sp_p, sp_fi, sp_fop, sp_conf, sp_t, sp_coh;
	double spec_fop;
	unsigned nbands;
	double band[WEB_BANDS][3];
	struct ring ahv, tuner;
	double last_t, ev_t;
	int pending;
};

struct daemon_st {
	char id[ESC(64)], source[ESC(32)], devices[ESC(256)];
	double t;
};

struct tool { char device[ESC(64)]; double ahv, trig, a8, points; };

struct person {
	char id[ESC(64)], day[ESC(32)], status[ESC(16)];
	double a8, points, tte, ttl;
	unsigned ntools;
	struct tool tools[WEB_TOOLS];
	double last_t, ev_t;
	int pending;
};

struct alert {
	char id[ESC(128)], kind[ESC(32)], severity[ESC(16)], state[ESC(16)], op[ESC(64)],
		device[ESC(64)], day[ESC(32)], message[ESC(256)], ack_by[ESC(64)];
	double value, threshold;
	uint64_t raised_ns, changed_ns;
	double last_t, ev_t;
	int pending;
};

struct event { uint64_t seq; char text[WEB_EVENT_MAX]; };

struct web_model {
	pthread_mutex_t mu;
	pthread_cond_t cond;
	int stopping, running;
	pthread_t th;
	dds_entity_t pp, rd[HAV_T_COUNT], wr_cmd;
	struct device *dev;
	unsigned ndev;
	struct daemon_st dmn[MAX_DAEMONS];
	unsigned ndmn;
	struct person *ops;
	unsigned nops;
	struct alert *alerts;
	unsigned nalerts;
	unsigned long full_dev, full_ops, full_alerts, big_events;
	double stale_s;                   /* a full device table reuses a slot silent this long */
	struct event *ev;
	uint64_t last_seq;
};

void web_log(const char *fmt, ...)
{
	char line[1200];
	va_list ap;
	int n;

	/* the line whole in one write: the connections' threads log at once, and three writes
	 * of stderr (unbuffered) interleaved, a line without its "havweb: " */
	n = snprintf(line, sizeof line, "havweb: ");
	va_start(ap, fmt);
	n += vsnprintf(line + n, sizeof line - (size_t)n, fmt, ap);
	va_end(ap);
	if (n > (int)sizeof line - 2)
		n = (int)sizeof line - 2;
	line[n++] = '\n';
	(void)!write(STDERR_FILENO, line, (size_t)n); /* a lost log line is nothing to act on */
}

static double mono_s(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

/* A bounded DDS string field (its terminator never trusted) escaped into dst. */
static void esc_field(char *dst, size_t cap, const char *src, size_t src_cap)
{
	(void)hav_device_id_escape(dst, cap, src, src_cap);
}
#define ESCF(dst, src) esc_field((dst), sizeof(dst), (src), sizeof(src))

web_model *web_model_create(void)
{
	web_model *m = calloc(1, sizeof *m);

	if (!m)
		return NULL;
	m->stale_s = WEB_STALE_DEVICE_S;
	m->dev = calloc(WEB_MAX_DEVICES, sizeof *m->dev);
	m->ops = calloc(WEB_MAX_OPERATORS, sizeof *m->ops);
	m->alerts = calloc(WEB_MAX_ALERTS, sizeof *m->alerts);
	m->ev = calloc(EVENT_RING, sizeof *m->ev);
	if (!m->dev || !m->ops || !m->alerts || !m->ev) {
		web_model_destroy(m);
		return NULL;
	}
	pthread_mutex_init(&m->mu, NULL);
	pthread_condattr_t ca;
	pthread_condattr_init(&ca);
	pthread_condattr_setclock(&ca, CLOCK_MONOTONIC);
	pthread_cond_init(&m->cond, &ca);
	pthread_condattr_destroy(&ca);
	return m;
}

void web_model_destroy(web_model *m)
{
	if (!m)
		return;
	if (m->dev && m->ops && m->alerts && m->ev) {
		pthread_mutex_destroy(&m->mu);
		pthread_cond_destroy(&m->cond);
	}
	free(m->dev);
	free(m->ops);
	free(m->alerts);
	free(m->ev);
	free(m);
}

/* ---- the tables ------------------------------------------------------------------------ */

/* The device of an id; a new entry when create and there is room. */
static struct device *device_of(web_model *m, const char *raw, size_t rawcap, int create)
{
	char id[ESC(64)];

	esc_field(id, sizeof id, raw, rawcap);
	if (!*id)
		return NULL;
	for (unsigned i = 0; i < m->ndev; i++)
		if (!strcmp(m->dev[i].id, id))
			return &m->dev[i];
	if (!create)
		return NULL;
	struct device *d = NULL;
	if (m->ndev == WEB_MAX_DEVICES) {
		/* full: the device silent longest takes the new one's place, if it has been
		 * silent an hour (a table that fills on a long-running site keeps taking the
		 * tools in use) */
		unsigned old = 0;
		for (unsigned i = 1; i < m->ndev; i++)
			if (m->dev[i].last_t < m->dev[old].last_t)
				old = i;
		if (mono_s() - m->dev[old].last_t < m->stale_s) {
			if (m->full_dev++ % 1000 == 0)
				web_log("device %s not shown: the table of %d devices is full (%lu so "
					"far)", id, WEB_MAX_DEVICES, m->full_dev);
			return NULL;
		}
		web_log("device %s takes the place of %s, silent for %.0f s", id, m->dev[old].id,
			mono_s() - m->dev[old].last_t);
		d = &m->dev[old];
	} else {
		d = &m->dev[m->ndev++];
	}
	memset(d, 0, sizeof *d);
	memcpy(d->id, id, sizeof id);
	d->spec_fop = d->sp_fop = d->sp_fi = d->sp_p = d->sp_t = NAN;
	return d;
}

/* A trend point, at most one per TREND_STEP_S (a faster source is thinned, not lost: the
 * newest value replaces the point of the step). */
static void ring_put(struct ring *r, double t, double a, double b, double c)
{
	struct tpt *last = r->n ? &r->p[(r->head + WEB_TREND_POINTS - 1) % WEB_TREND_POINTS] : NULL;

	if (last && t - last->t < TREND_STEP_S) {
		last->v[0] = a, last->v[1] = b, last->v[2] = c;
		return;
	}
	r->p[r->head] = (struct tpt){t, {a, b, c}};
	r->head = (r->head + 1) % WEB_TREND_POINTS;
	if (r->n < WEB_TREND_POINTS)
		r->n++;
}

static void take_exposure(web_model *m, const havtune_Exposure *s, double now)
{
	struct device *d = device_of(m, s->device_id, sizeof s->device_id, 1);

	if (!d)
		return;
	d->has_exp = 1;
	d->a8 = s->a8;
	d->points = s->points;
	d->ahv_day = s->ahv;
	d->run_ahv = s->run_ahv;
	d->tte = s->time_to_eav_s;
	d->ttl = s->time_to_elv_s;
	d->exp_s = s->exposure_time_s;
	d->excl_s = s->excluded_s;
	d->flags = s->flags;
	d->flags_seen = s->flags_seen;
	ESCF(d->day, s->day);
	ring_put(&d->ahv, now, s->run_ahv, 0, 0);
	d->last_t = now;
	d->pending = 1;
}

static void take_setpoint(web_model *m, const havtune_Setpoint *s, double now)
{
	struct device *d = device_of(m, s->device_id, sizeof s->device_id, 1);

	if (!d)
		return;
	d->has_sp = 1;
	ESCF(d->mode, s->mode);
	d->sp_p = s->pressure_pa;
	d->sp_fi = s->target_f_i_hz;
	d->sp_fop = s->f_op_hz;
	d->sp_conf = s->confidence;
	d->sp_t = s->transmissibility;
	d->sp_coh = s->coherence;
	ring_put(&d->tuner, now, s->f_op_hz, s->target_f_i_hz, s->pressure_pa);
	d->last_t = now;
	d->pending = 1;
}

static void take_spectrum(web_model *m, const havtune_Spectrum *s, double now)
{
	struct device *d = device_of(m, s->device_id, sizeof s->device_id, 1);
	unsigned n = s->bands._buffer ? s->bands._length : 0;

	if (!d)
		return;
	d->has_spec = 1;
	d->spec_fop = s->f_op_hz;
	d->nbands = n < WEB_BANDS ? n : WEB_BANDS;
	for (unsigned i = 0; i < d->nbands; i++) {
		d->band[i][0] = s->bands._buffer[i].fc_hz;
		d->band[i][1] = s->bands._buffer[i].unweighted;
		d->band[i][2] = s->bands._buffer[i].weighted;
	}
	d->last_t = now;
	d->pending = 1;
}

/* Whether a daemon's comma-separated device list names id. */
static int lists(const char *devices, const char *id)
{
	size_t n = strlen(id);

	for (const char *p = devices; (p = strstr(p, id)); p += n)
		if ((p == devices || p[-1] == ',') && (p[n] == ',' || !p[n]))
			return 1;
	return 0;
}

static void take_status(web_model *m, const havtune_Status *s, double now)
{
	char id[ESC(64)];
	struct daemon_st *st = NULL;

	ESCF(id, s->device_id);
	for (unsigned i = 0; i < m->ndmn && !st; i++)
		if (!strcmp(m->dmn[i].id, id))
			st = &m->dmn[i];
	if (!st) {
		if (m->ndmn == MAX_DAEMONS)
			return;
		st = &m->dmn[m->ndmn++];
		memcpy(st->id, id, sizeof id);
	}
	ESCF(st->source, s->source);
	ESCF(st->devices, s->devices);
	st->t = now;
	/* where a device's stream comes from: its own daemon's source (a simulation), or a
	 * stream when a daemon lists it among the devices it processes; kept when the stream
	 * ends (the last known) */
	for (unsigned i = 0; i < m->ndev; i++) {
		struct device *d = &m->dev[i];
		const char *src = !strcmp(st->id, d->id) ? st->source
			       : lists(st->devices, d->id) ? "stream" : NULL;
		if (src && strcmp(d->source, src)) {
			snprintf(d->source, sizeof d->source, "%s", src);
			d->pending = 1;
		}
	}
}

/* Who holds a device, from its partials: the operator of the active one. A partial names
 * no new device (a tool of another site's daemon, a person's manual entry): the fleet is the
 * devices that publish their exposure. */
static void take_partial(web_model *m, const havtune_Partial *s)
{
	char op[ESC(64)];
	struct device *d;

	ESCF(op, s->operator_id);
	if (!strcmp(op, HAV_OPERATOR_UNASSIGNED))
		return;
	if (!(d = device_of(m, s->device_id, sizeof s->device_id, 0)))
		return;
	if (s->active) {
		if (strcmp(d->op, op))
			d->pending = 1;
		memcpy(d->op, op, sizeof op);
	} else if (!strcmp(d->op, op)) {
		d->op[0] = 0;
		d->pending = 1;
	}
}

static void take_operator(web_model *m, const havtune_Operator *s, double now)
{
	char id[ESC(64)], day[ESC(32)];
	struct person *p = NULL;

	ESCF(id, s->operator_id);
	ESCF(day, s->day);
	for (unsigned i = 0; i < m->nops && !p; i++)
		if (!strcmp(m->ops[i].id, id) && !strcmp(m->ops[i].day, day))
			p = &m->ops[i];
	if (!p) {
		if (m->nops == WEB_MAX_OPERATORS) {
			/* full: the oldest day's entry (of those seen longest ago) makes room for
			 * a later day's, never for the same or an older one */
			unsigned old = 0;
			for (unsigned i = 1; i < m->nops; i++) {
				int c = strcmp(m->ops[i].day, m->ops[old].day);
				if (c < 0 || (c == 0 && m->ops[i].last_t < m->ops[old].last_t))
					old = i;
			}
			if (strcmp(m->ops[old].day, day) >= 0) {
				if (m->full_ops++ % 1000 == 0)
					web_log("operator %s (%s) not shown: the table of %d people's "
						"days is full (%lu so far)", id, day,
						WEB_MAX_OPERATORS, m->full_ops);
				return;
			}
			p = &m->ops[old];
		} else {
			p = &m->ops[m->nops++];
		}
		memset(p, 0, sizeof *p);
		memcpy(p->id, id, sizeof id);
		memcpy(p->day, day, sizeof day);
	}
	ESCF(p->status, s->status);
	p->a8 = s->a8;
	p->points = s->points;
	p->tte = s->time_to_eav_s;
	p->ttl = s->time_to_elv_s;
	p->ntools = s->tools._buffer ? s->tools._length : 0;
	if (p->ntools > WEB_TOOLS)
		p->ntools = WEB_TOOLS;
	for (unsigned i = 0; i < p->ntools; i++) {
		const havtune_ToolShare *t = &s->tools._buffer[i];
		ESCF(p->tools[i].device, t->device_id);
		p->tools[i].ahv = t->ahv;
		p->tools[i].trig = t->trigger_time_s;
		p->tools[i].a8 = t->a8;
		p->tools[i].points = t->points;
	}
	p->last_t = now;
	p->pending = 1;
}

static void take_alert(web_model *m, const havtune_Alert *s, double now)
{
	char id[ESC(128)];
	struct alert *a = NULL;

	ESCF(id, s->alert_id);
	for (unsigned i = 0; i < m->nalerts && !a; i++)
		if (!strcmp(m->alerts[i].id, id))
			a = &m->alerts[i];
	if (!a) {
		char aday[ESC(32)];
		ESCF(aday, s->day);
		if (m->nalerts == WEB_MAX_ALERTS) {
			/* full: the oldest day's alert, one no longer raised first, makes room for
			 * an alert of a later day */
			unsigned old = 0;
			for (unsigned i = 1; i < m->nalerts; i++) {
				int c = strcmp(m->alerts[i].day, m->alerts[old].day);
				int ri = !strcmp(m->alerts[i].state, "raised"),
				    ro = !strcmp(m->alerts[old].state, "raised");
				if (c < 0 || (c == 0 && (ri < ro || (ri == ro &&
							m->alerts[i].last_t < m->alerts[old].last_t))))
					old = i;
			}
			if (strcmp(m->alerts[old].day, aday) >= 0) {
				if (m->full_alerts++ % 1000 == 0)
					web_log("alert %s not shown: the table of %d alerts is full "
						"(%lu so far)", id, WEB_MAX_ALERTS, m->full_alerts);
				return;
			}
			a = &m->alerts[old];
		} else {
			a = &m->alerts[m->nalerts++];
		}
		memset(a, 0, sizeof *a);
		memcpy(a->id, id, sizeof id);
	}
	ESCF(a->kind, s->kind);
	ESCF(a->severity, s->severity);
	ESCF(a->state, s->state);
	ESCF(a->op, s->operator_id);
	ESCF(a->device, s->device_id);
	ESCF(a->day, s->day);
	ESCF(a->message, s->message);
	ESCF(a->ack_by, s->ack_by);
	a->value = s->value;
	a->threshold = s->threshold;
	a->raised_ns = s->raised_ns;
	a->changed_ns = s->changed_ns;
	a->last_t = now;
	a->pending = 1;
}

/* ---- JSON ------------------------------------------------------------------------------ */

static void device_json(hav_json *j, const char *key, const struct device *d, double now)
{
	hav_json_obj(j, key);
	hav_json_str(j, "id", d->id);
	hav_json_str(j, "source", d->source);
	hav_json_str(j, "mode", d->mode);
	hav_json_str(j, "operator", d->op);
	hav_json_str(j, "day", d->day);
	if (d->has_exp) {
		hav_json_num(j, "a8", d->a8);
		hav_json_num(j, "points", d->points);
		hav_json_num(j, "ahv", d->run_ahv);
		hav_json_num(j, "ahv_day", d->ahv_day);
		hav_json_num(j, "time_to_eav_s", d->tte);
		hav_json_num(j, "time_to_elv_s", d->ttl);
		hav_json_num(j, "exposure_time_s", d->exp_s);
		hav_json_num(j, "excluded_s", d->excl_s);
	} else {
		hav_json_null(j, "a8");
		hav_json_null(j, "ahv");
	}
	hav_json_num(j, "f_op_hz", isfinite(d->spec_fop) ? d->spec_fop : d->sp_fop);
	hav_json_num(j, "target_f_i_hz", d->sp_fi);
	hav_json_num(j, "pressure_pa", d->sp_p);
	if (d->has_sp)
		hav_json_num(j, "confidence", d->sp_conf);
	else
		hav_json_null(j, "confidence");
	hav_json_num(j, "transmissibility", d->sp_t);
	if (d->has_sp)
		hav_json_num(j, "coherence", d->sp_coh);
	else
		hav_json_null(j, "coherence");
	hav_json_flags(j, "flags", d->flags);
	hav_json_flags(j, "flags_seen", d->flags_seen);
	hav_json_num(j, "age_s", now - d->last_t);
	hav_json_end(j);
}

static void person_json(hav_json *j, const char *key, const struct person *p, double now,
			unsigned max_tools)
{
	hav_json_obj(j, key);
	hav_json_str(j, "id", p->id);
	hav_json_str(j, "day", p->day);
	hav_json_num(j, "a8", p->a8);
	hav_json_num(j, "points", p->points);
	hav_json_str(j, "status", p->status);
	hav_json_num(j, "time_to_eav_s", p->tte);
	hav_json_num(j, "time_to_elv_s", p->ttl);
	hav_json_num(j, "eav", 2.5); /* 2002/44/EC art. 3: EAV and ELV, A(8) m/s^2 */
	hav_json_num(j, "elv", 5.0);
	hav_json_int(j, "tools_total", p->ntools);
	hav_json_arr(j, "tools");
	for (unsigned i = 0; i < p->ntools && i < max_tools; i++) {
		hav_json_obj(j, NULL);
		hav_json_str(j, "device", p->tools[i].device);
		hav_json_num(j, "ahv", p->tools[i].ahv);
		hav_json_num(j, "trigger_time_s", p->tools[i].trig);
		hav_json_num(j, "a8", p->tools[i].a8);
		hav_json_num(j, "points", p->tools[i].points);
		hav_json_end(j);
	}
	hav_json_end(j);
	hav_json_num(j, "age_s", now - p->last_t);
	hav_json_end(j);
}

static void alert_json(hav_json *j, const char *key, const struct alert *a, double now)
{
	hav_json_obj(j, key);
	hav_json_str(j, "id", a->id);
	hav_json_str(j, "kind", a->kind);
	hav_json_str(j, "severity", a->severity);
	hav_json_str(j, "state", a->state);
	hav_json_str(j, "operator", a->op);
	hav_json_str(j, "device", a->device);
	hav_json_str(j, "day", a->day);
	hav_json_num(j, "value", a->value);
	hav_json_num(j, "threshold", a->threshold);
	hav_json_str(j, "message", a->message);
	hav_json_int(j, "raised_ns", (long long)a->raised_ns);
	hav_json_int(j, "changed_ns", (long long)a->changed_ns);
	hav_json_str(j, "ack_by", a->ack_by);
	hav_json_num(j, "age_s", now - a->last_t);
	hav_json_end(j);
}

/* A trend as [[t, v...], ...], t in seconds before now (<= 0), oldest first. */
static void ring_json(hav_json *j, const char *key, const struct ring *r, int nv, double now)
{
	hav_json_arr(j, key);
	for (unsigned k = 0; k < r->n; k++) {
		const struct tpt *p =
			&r->p[(r->head + WEB_TREND_POINTS - r->n + k) % WEB_TREND_POINTS];
		if (now - p->t > WEB_TREND_S)
			continue;
		hav_json_arr(j, NULL);
		hav_json_num(j, NULL, p->t - now);
		for (int i = 0; i < nv; i++)
			hav_json_num(j, NULL, p->v[i]);
		hav_json_end(j);
	}
	hav_json_end(j);
}

int web_model_json(web_model *m, enum web_view v, const char *id, FILE *out)
{
	hav_json j;
	double now = mono_s();
	int rc = 0;

	hav_json_init(&j, out);
	pthread_mutex_lock(&m->mu);
	switch (v) {
	case WEB_V_DEVICES:
		hav_json_obj(&j, NULL);
		hav_json_arr(&j, "devices");
		for (unsigned i = 0; i < m->ndev; i++)
			device_json(&j, NULL, &m->dev[i], now);
		hav_json_end(&j);
		hav_json_int(&j, "not_shown", (long long)m->full_dev);
		hav_json_int(&j, "max", WEB_MAX_DEVICES);
		hav_json_end(&j);
		break;
	case WEB_V_OPERATORS:
		hav_json_obj(&j, NULL);
		hav_json_arr(&j, "operators");
		for (unsigned i = 0; i < m->nops; i++)
			person_json(&j, NULL, &m->ops[i], now, WEB_TOOLS);
		hav_json_end(&j);
		hav_json_int(&j, "not_shown", (long long)m->full_ops);
		hav_json_int(&j, "max", WEB_MAX_OPERATORS);
		hav_json_end(&j);
		break;
	case WEB_V_ALERTS:
		hav_json_obj(&j, NULL);
		hav_json_arr(&j, "alerts");
		for (unsigned i = 0; i < m->nalerts; i++)
			alert_json(&j, NULL, &m->alerts[i], now);
		hav_json_end(&j);
		hav_json_int(&j, "not_shown", (long long)m->full_alerts);
		hav_json_int(&j, "max", WEB_MAX_ALERTS);
		hav_json_end(&j);
		break;
	case WEB_V_DEVICE: {
		const struct device *d = NULL;
		/* ids are kept escaped (printable ASCII) and the API hands them out so: the
		 * query is one of them, compared, never echoed */
		for (unsigned i = 0; i < m->ndev && !d && id; i++)
			if (!strcmp(m->dev[i].id, id))
				d = &m->dev[i];
		if (!d) {
			rc = -ENOENT;
			break;
		}
		hav_json_obj(&j, NULL);
		device_json(&j, "device", d, now);
		ring_json(&j, "ahv_trend", &d->ahv, 1, now);
		ring_json(&j, "tuner_trend", &d->tuner, 3, now);
		hav_json_arr(&j, "spectrum");
		for (unsigned i = 0; i < d->nbands; i++) {
			hav_json_arr(&j, NULL);
			for (int k = 0; k < 3; k++)
				hav_json_num(&j, NULL, d->band[i][k]);
			hav_json_end(&j);
		}
		hav_json_end(&j);
		hav_json_end(&j);
		break;
	}
	}
	pthread_mutex_unlock(&m->mu);
	return rc;
}

/* ---- events ---------------------------------------------------------------------------- */

/* Write an event (the JSON of one row, built by fn) into the ring; m->mu held. */
static void event_put(web_model *m, const char *type, const void *row, double now)
{
	char *buf = NULL;
	size_t len = 0;
	FILE *f = open_memstream(&buf, &len);
	hav_json j;

	if (!f)
		return;
	hav_json_init(&j, f);
	hav_json_obj(&j, NULL);
	hav_json_str(&j, "type", type);
	if (!strcmp(type, "device"))
		device_json(&j, "device", row, now);
	else if (!strcmp(type, "operator"))
		person_json(&j, "operator", row, now, EVENT_TOOLS);
	else
		alert_json(&j, "alert", row, now);
	hav_json_end(&j);
	fclose(f);
	while (len && buf[len - 1] == '\n')
		buf[--len] = 0;
	if (len + 1 > WEB_EVENT_MAX) {
		if (m->big_events++ % 1000 == 0)
			web_log("an event of %zu bytes not sent (%lu so far)", len, m->big_events);
	} else {
		struct event *e = &m->ev[(m->last_seq + 1) % EVENT_RING];
		e->seq = ++m->last_seq;
		memcpy(e->text, buf, len + 1);
		pthread_cond_broadcast(&m->cond);
	}
	free(buf);
}

/* The rows changed since their last event, each at most every EVENT_MIN_S. */
static void events_flush(web_model *m, double now)
{
	for (unsigned i = 0; i < m->ndev; i++) {
		struct device *d = &m->dev[i];
		if (d->pending && now - d->ev_t >= EVENT_MIN_S) {
			event_put(m, "device", d, now);
			d->pending = 0, d->ev_t = now;
		}
	}
	for (unsigned i = 0; i < m->nops; i++) {
		struct person *p = &m->ops[i];
		if (p->pending && now - p->ev_t >= EVENT_MIN_S) {
			event_put(m, "operator", p, now);
			p->pending = 0, p->ev_t = now;
		}
	}
	for (unsigned i = 0; i < m->nalerts; i++) {
		struct alert *a = &m->alerts[i];
		if (a->pending && now - a->ev_t >= EVENT_MIN_S) {
			event_put(m, "alert", a, now);
			a->pending = 0, a->ev_t = now;
		}
	}
}

uint64_t web_model_event_seq(web_model *m)
{
	pthread_mutex_lock(&m->mu);
	uint64_t seq = m->last_seq;
	pthread_mutex_unlock(&m->mu);
	return seq;
}

/* CLOCK_MONOTONIC now + timeout_ms, for pthread_cond_timedwait on m->cond. */
static void deadline(struct timespec *dl, int timeout_ms)
{
	clock_gettime(CLOCK_MONOTONIC, dl);
	dl->tv_sec += timeout_ms / 1000;
	dl->tv_nsec += (long)(timeout_ms % 1000) * 1000000L;
	if (dl->tv_nsec >= 1000000000L)
		dl->tv_sec++, dl->tv_nsec -= 1000000000L;
}

int web_model_next_event(web_model *m, uint64_t *seq, char *buf, size_t n, int timeout_ms)
{
	struct timespec dl;
	int rc = 0;

	deadline(&dl, timeout_ms);
	pthread_mutex_lock(&m->mu);
	if (*seq > m->last_seq)
		*seq = m->last_seq;
	while (!m->stopping && m->last_seq <= *seq && rc == 0)
		rc = pthread_cond_timedwait(&m->cond, &m->mu, &dl);
	if (m->stopping) {
		rc = -1;
	} else if (m->last_seq > *seq) {
		uint64_t next = *seq + 1;
		if (m->last_seq - next >= EVENT_RING)
			next = m->last_seq - EVENT_RING + 1; /* a slow reader skips what is gone */
		snprintf(buf, n, "%s", m->ev[next % EVENT_RING].text);
		*seq = next;
		rc = 1;
	} else {
		rc = 0;
	}
	pthread_mutex_unlock(&m->mu);
	return rc;
}

/* ---- the DDS thread -------------------------------------------------------------------- */

/* One sample into the model; m->mu held. */
static void put_locked(web_model *m, enum hav_topic t, const void *sample, double now)
{
	switch (t) {
	case HAV_T_EXPOSURE: take_exposure(m, sample, now); break;
	case HAV_T_SETPOINT: take_setpoint(m, sample, now); break;
	case HAV_T_SPECTRUM: take_spectrum(m, sample, now); break;
	case HAV_T_STATUS: take_status(m, sample, now); break;
	case HAV_T_PARTIAL: take_partial(m, sample); break;
	case HAV_T_OPERATOR: take_operator(m, sample, now); break;
	case HAV_T_ALERT: take_alert(m, sample, now); break;
	default: break;
	}
}

void web_model_put(web_model *m, enum hav_topic t, const void *sample)
{
	double now = mono_s();

	pthread_mutex_lock(&m->mu);
	put_locked(m, t, sample, now);
	pthread_mutex_unlock(&m->mu);
}

void web_model_flush(web_model *m)
{
	pthread_mutex_lock(&m->mu);
	events_flush(m, mono_s());
	pthread_mutex_unlock(&m->mu);
}

static void take_topic(web_model *m, enum hav_topic t)
{
	void *buf[64];
	dds_sample_info_t si[64];
	int n;

	for (;;) {
		memset(buf, 0, sizeof buf);
		if ((n = dds_take(m->rd[t], buf, si, 64, 64)) <= 0)
			return;
		double now = mono_s();
		pthread_mutex_lock(&m->mu);
		for (int i = 0; i < n; i++)
			if (si[i].valid_data)
				put_locked(m, t, buf[i], now);
		pthread_mutex_unlock(&m->mu);
		dds_return_loan(m->rd[t], buf, n);
		if (n < 64)
			return;
	}
}

static const enum hav_topic read_topics[] = {HAV_T_EXPOSURE, HAV_T_SETPOINT, HAV_T_SPECTRUM,
					     HAV_T_STATUS, HAV_T_PARTIAL, HAV_T_OPERATOR,
					     HAV_T_ALERT};
#define N_READ (sizeof read_topics / sizeof *read_topics)

static void *dds_main(void *arg)
{
	web_model *m = arg;
	const struct timespec tick = {0, POLL_NS};

	for (;;) {
		pthread_mutex_lock(&m->mu);
		int stop = m->stopping;
		pthread_mutex_unlock(&m->mu);
		if (stop)
			break;
		for (size_t i = 0; i < N_READ; i++)
			take_topic(m, read_topics[i]);
		web_model_flush(m);
		nanosleep(&tick, NULL);
	}
	return NULL;
}

int web_dds_start(web_model *m, long domain, const char *prefix, char *err, size_t errlen)
{
	unsigned mask = 0;

	/* havweb reads what the web role of dds/secure/roles may read: all of the site's state */
	if (hav_role_topics("web", HAV_ROLE_SUBSCRIBE, &mask) < 0) {
		snprintf(err, errlen, "dds/secure/roles: no web row");
		return -EINVAL;
	}
	for (size_t i = 0; i < N_READ; i++)
		if (!(mask & (1u << read_topics[i]))) {
			snprintf(err, errlen, "dds/secure/roles: the web role does not read %s",
				 hav_topic_name(read_topics[i]));
			return -EINVAL;
		}
	/* and writes commands (the supervisors' actions): the web role publishes command */
	if (hav_role_topics("web", HAV_ROLE_PUBLISH, &mask) < 0 ||
	    !(mask & (1u << HAV_T_COMMAND))) {
		snprintf(err, errlen, "dds/secure/roles: the web role does not publish command");
		return -EINVAL;
	}
	m->pp = hav_dds_participant(domain);
	if (m->pp < 0) {
		snprintf(err, errlen, "DDS participant: %s", dds_strretcode(m->pp));
		return -EIO;
	}
	for (size_t i = 0; i < N_READ; i++) {
		enum hav_topic t = read_topics[i];
		dds_entity_t tp = hav_topic_create(m->pp, t, prefix);
		dds_qos_t *q;
		if (tp < 0) {
			snprintf(err, errlen, "topic %s: %s", hav_topic_name(t),
				 dds_strretcode(tp));
			goto fail;
		}
		q = hav_topic_qos(t);
		m->rd[t] = dds_create_reader(m->pp, tp, q, NULL);
		dds_delete_qos(q);
		if (m->rd[t] < 0) {
			snprintf(err, errlen, "reader %s: %s", hav_topic_name(t),
				 dds_strretcode(m->rd[t]));
			goto fail;
		}
	}
	{
		dds_entity_t tp = hav_topic_create(m->pp, HAV_T_COMMAND, prefix);
		dds_qos_t *q;
		if (tp < 0) {
			snprintf(err, errlen, "topic command: %s", dds_strretcode(tp));
			goto fail;
		}
		q = hav_topic_qos(HAV_T_COMMAND);
		m->wr_cmd = dds_create_writer(m->pp, tp, q, NULL);
		dds_delete_qos(q);
		if (m->wr_cmd < 0) {
			snprintf(err, errlen, "writer command: %s", dds_strretcode(m->wr_cmd));
			goto fail;
		}
	}
	if (pthread_create(&m->th, NULL, dds_main, m)) {
		snprintf(err, errlen, "cannot start the DDS thread");
		goto fail;
	}
	m->running = 1;
	return 0;
fail:
	dds_delete(m->pp);
	m->pp = 0;
	return -EIO;
}

void web_dds_stop(web_model *m)
{
	pthread_mutex_lock(&m->mu);
	m->stopping = 1;
	pthread_cond_broadcast(&m->cond);
	pthread_mutex_unlock(&m->mu);
	if (m->running)
		pthread_join(m->th, NULL);
	m->running = 0;
	if (m->pp > 0)
		dds_delete(m->pp);
	m->pp = 0;
	m->wr_cmd = 0;
}

int web_dds_command(web_model *m, const havtune_Command *c)
{
	dds_publication_matched_status_t ms;

	if (m->wr_cmd <= 0)
		return -EIO;
	if (dds_get_publication_matched_status(m->wr_cmd, &ms) < 0)
		return -EIO;
	if (ms.current_count == 0)
		return -ENOTCONN;
	if (dds_write(m->wr_cmd, c) < 0)
		return -EIO;
	/* a reader still matched but gone (killed: until its lease ends) never acks */
	dds_return_t rc = dds_wait_for_acks(m->wr_cmd, DDS_SECS(2));
	return rc == DDS_RETCODE_TIMEOUT ? -ETIMEDOUT : rc < 0 ? -EIO : 0;
}

int web_model_alert_wait(web_model *m, const char *id, const char *state, int timeout_ms,
			 char *ack_by, size_t n)
{
	char want[ESC(128)];
	struct timespec dl;
	int rc = 0, reached = 0;

	/* the model keeps ids escaped: compare the escape of the id asked for */
	(void)hav_device_id_escape(want, sizeof want, id, strlen(id));
	deadline(&dl, timeout_ms);
	pthread_mutex_lock(&m->mu);
	/* every alert sample ends in an event, which broadcasts the condition */
	while (!m->stopping && rc == 0) {
		for (unsigned i = 0; i < m->nalerts && !reached; i++) {
			const struct alert *a = &m->alerts[i];
			if (!strcmp(a->id, want) && !strcmp(a->state, state)) {
				reached = 1;
				if (ack_by)
					snprintf(ack_by, n, "%s", a->ack_by);
			}
		}
		if (reached)
			break;
		rc = pthread_cond_timedwait(&m->cond, &m->mu, &dl);
	}
	rc = m->stopping ? -1 : reached;
	pthread_mutex_unlock(&m->mu);
	return rc;
}

void web_model_stale_after(web_model *m, double seconds)
{
	pthread_mutex_lock(&m->mu);
	m->stale_s = seconds;
	pthread_mutex_unlock(&m->mu);
}
