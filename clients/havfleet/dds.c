// SPDX-License-Identifier: MIT
// havfleet on DDS: read partials, set-points, commands and alerts; publish people's days and
// alerts. Every sample read is checked (common/fleet.c refuses what is not plausible).
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

#include <systemd/sd-daemon.h>

#include <havtune/havtune.h>
#include <havtune/ids.h>
#include <havtune/topics.h>

#include "day.h"
#include "ddssec.h"
#include "exposure.h"
#include "havfleet.h"

#define BATCH 256
#define COALESCE_MS 10
#define STORE_INTERVAL_S 1.0

struct fleet_dds {
	dds_entity_t pp, ws;
	dds_entity_t rd_partial, rd_setpoint, rd_command, rd_alert;
	dds_entity_t wr_operator, wr_alert;
	dds_instance_handle_t own_alert_writer;
	hav_fleet *f;
	unsigned long refused, full;  /* samples refused as implausible; partials with no room */
	unsigned long future;         /* partials of a day after tomorrow, refused */
	unsigned long stale;          /* partials below the one held, refused */
	hav_records *rec;             /* the record store, or NULL */
	int rec_failing;              /* its writes fail now (logged once per episode) */
	unsigned long rec_refused;
	size_t rec_closed;            /* partials of closed days the store refused, logged */
	size_t rec_lower;             /* partials below the stored row it refused, logged */
	char newest_day[32];          /* the latest day of a partial stored */
	char sealed_before[32];       /* days before this one are sealed by this run */
	char pruned_before[32];       /* and pruned (retention) */
	const fleet_opts *o;
	char store[600];              /* the store's path (retention's export names) */
	int keep_days;
	double store_t;               /* monotonic time of the last store write */
};

void fleet_log(const char *fmt, ...)
{
	va_list ap;

	fputs("havfleet: ", stderr);
	va_start(ap, fmt);
	vfprintf(stderr, fmt, ap);
	va_end(ap);
	fputc('\n', stderr);
}

/* A bounded DDS string copied as a C string (never trusting its terminator). */
static void copy_str(char *dst, size_t cap, const char *src, size_t src_cap)
{
	size_t n = strnlen(src, src_cap < cap ? src_cap : cap - 1);
	memcpy(dst, src, n);
	dst[n] = 0;
}
#define COPY(dst, src) copy_str((dst), sizeof(dst), (src), sizeof(src))

static void to_partial(const havtune_Partial *s, uint64_t ts, hav_fleet_partial *p)
{
	memset(p, 0, sizeof *p);
	COPY(p->device_id, s->device_id);
	COPY(p->operator_id, s->operator_id);
	COPY(p->day, s->day);
	p->ahv = s->ahv;
	p->trigger_s = s->trigger_time_s;
	p->a8 = s->a8;
	p->points = s->points;
	p->excluded_s = s->excluded_s;
	/* flag bit 1 is the overload flag (dsp/validity.h HAV_FLAG_OVERLOAD) */
	p->overload_s = s->flag_s._length > 1 && s->flag_s._buffer ? s->flag_s._buffer[1] : 0;
	p->run_ahv = s->run_ahv;
	p->active = s->active ? 1 : 0;
	p->ts_ns = ts;
	/* a sample of an older havd has neither: zero, no check (appendable types) */
	p->calib_time_s = s->calibration_time_s;
	p->calib_deviation_pct = s->calibration_time_s ? s->calibration_deviation_pct : 0;
}

/* A sample's sequence into dst, at most max entries: the entries copied. */
static unsigned copy_seq(double *dst, unsigned max, const dds_sequence_double *q)
{
	unsigned n = q->_buffer ? (q->_length < max ? q->_length : max) : 0;

	if (n)
		memcpy(dst, q->_buffer, n * sizeof *dst);
	return n;
}

/* The store's copy of a sample: every field of the partial but its live ones. */
static void to_record(const havtune_Partial *s, hav_records_partial *r)
{
	memset(r, 0, sizeof *r);
	COPY(r->device_id, s->device_id);
	COPY(r->operator_id, s->operator_id);
	COPY(r->day, s->day);
	COPY(r->daemon_id, s->daemon_id);
	COPY(r->trigger, s->trigger);
	r->ahw[0] = s->ahw.x;
	r->ahw[1] = s->ahw.y;
	r->ahw[2] = s->ahw.z;
	r->ahv = s->ahv;
	r->trigger_s = s->trigger_time_s;
	r->a8 = s->a8;
	r->points = s->points;
	r->excluded_s = s->excluded_s;
	r->idle_s = s->idle_s;
	r->flags_seen = s->flags_seen;
	r->n_flags = copy_seq(r->flag_s, HAV_RECORDS_FLAGS, &s->flag_s);
	r->declared_ahv = s->declared_ahv;
	r->declared_a8 = s->declared_a8;
	r->calib_time_s = s->calibration_time_s;
	r->calib_deviation_pct = s->calibration_time_s ? s->calibration_deviation_pct : NAN;
	/* a sample of an older havd has none of these ("", 0, no modes): hav_records_put keeps
	 * what breaks their rules, 0 among it, as not recorded */
	COPY(r->tool_model, s->tool_model);
	COPY(r->sensor_model, s->sensor_model);
	r->sensitivity_mv[0] = s->sensitivity_mv.x;
	r->sensitivity_mv[1] = s->sensitivity_mv.y;
	r->sensitivity_mv[2] = s->sensitivity_mv.z;
	COPY(r->mounting, s->mounting);
	r->n_modes = copy_seq(r->mode_s, HAV_RECORDS_MODES, &s->mode_s);
}

static void to_alert(const havtune_Alert *s, hav_fleet_alert *a)
{
	memset(a, 0, sizeof *a);
	COPY(a->alert_id, s->alert_id);
	COPY(a->kind, s->kind);
	COPY(a->severity, s->severity);
	a->state = hav_alert_state_from_name(s->state);
	COPY(a->operator_id, s->operator_id);
	COPY(a->device_id, s->device_id);
	COPY(a->day, s->day);
	a->value = s->value;
	a->threshold = s->threshold;
	COPY(a->message, s->message);
	a->raised_ns = s->raised_ns;
	a->changed_ns = s->changed_ns;
	COPY(a->ack_by, s->ack_by);
}

static void from_alert(const hav_fleet_alert *a, havtune_Alert *s)
{
	memset(s, 0, sizeof *s);
	COPY(s->alert_id, a->alert_id);
	COPY(s->kind, a->kind);
	COPY(s->severity, a->severity);
	snprintf(s->state, sizeof s->state, "%s", hav_alert_state_name(a->state));
	COPY(s->operator_id, a->operator_id);
	COPY(s->device_id, a->device_id);
	COPY(s->day, a->day);
	s->value = a->value;
	s->threshold = a->threshold;
	COPY(s->message, a->message);
	s->raised_ns = a->raised_ns;
	s->changed_ns = a->changed_ns;
	COPY(s->ack_by, a->ack_by);
}

static const char *status_name(int s)
{
	return hav_exposure_status_name((enum hav_exposure_status)s);
}

/* Publish what the join has marked: people's days, then alerts. */
static int flush(struct fleet_dds *d)
{
	hav_fleet_operator o;
	hav_fleet_alert a;
	havtune_Alert sa;
	static havtune_ToolShare tools[HAV_FLEET_TOOLS];
	int rc;

	while (hav_fleet_next_operator(d->f, &o)) {
		havtune_Operator s;
		memset(&s, 0, sizeof s);
		COPY(s.operator_id, o.operator_id);
		COPY(s.day, o.day);
		s.a8 = o.a8;
		s.points = o.points;
		snprintf(s.status, sizeof s.status, "%s", status_name(o.status));
		s.time_to_eav_s = o.time_to_eav_s;
		s.time_to_elv_s = o.time_to_elv_s;
		for (unsigned i = 0; i < o.n_tools; i++) {
			COPY(tools[i].device_id, o.tools[i].device_id);
			tools[i].ahv = o.tools[i].ahv;
			tools[i].trigger_time_s = o.tools[i].trigger_s;
			tools[i].a8 = o.tools[i].a8;
			tools[i].points = o.tools[i].points;
		}
		s.tools._length = s.tools._maximum = o.n_tools;
		s.tools._buffer = tools;
		s.tools._release = false;
		if ((rc = dds_write(d->wr_operator, &s)) < 0) {
			fleet_log("write operator %s: %s", o.operator_id, dds_strretcode(rc));
			return -1;
		}
	}
	while (hav_fleet_next_alert(d->f, &a)) {
		from_alert(&a, &sa);
		if ((rc = dds_write(d->wr_alert, &sa)) < 0) {
			fleet_log("write alert %s: %s", a.alert_id, dds_strretcode(rc));
			return -1;
		}
		fleet_log("alert %s %s: %s", a.alert_id, hav_alert_state_name(a.state),
			  a.state == HAV_ALERT_ACKNOWLEDGED ? a.ack_by : a.message);
	}
	return 0;
}

static void take_partials(struct fleet_dds *d)
{
	void *buf[BATCH] = {0};
	dds_sample_info_t si[BATCH];
	hav_fleet_partial p;
	hav_records_partial rec;
	int n, rc;

	/* the latest day a partial may have: tomorrow by this host's clock (a day is the
	 * daemon's local day; a day ahead covers time zones and a rollover hour) */
	char latest[HAV_DAY_SIZE];
	hav_day_local(time(NULL) + 86400, latest, sizeof latest);

	while ((n = dds_take(d->rd_partial, buf, si, BATCH, BATCH)) > 0) {
		for (int i = 0; i < n; i++) {
			if (!si[i].valid_data)
				continue;
			to_partial(buf[i], (uint64_t)si[i].source_timestamp, &p);
			/* a day in the future (a wrong clock, a forged sample) would make every
			 * real day look old: the join would forget them and the store seal them */
			if (strcmp(p.day, latest) > 0) {
				if (d->future++ % 1000 == 0)
					fleet_log("partial %.63s/%.63s/%.31s refused: its day is after "
						  "tomorrow (%s) by this host's clock (%lu so far)",
						  p.device_id, p.operator_id, p.day, latest, d->future);
				continue;
			}
			rc = hav_fleet_put(d->f, &p);
			if (rc == -ESTALE && d->stale++ % 1000 == 0)
				fleet_log("ALERT partial %.63s/%.63s/%.31s refused: its trigger time "
					  "or A(8) is below the one held (%lu so far): a partial never "
					  "goes back (forged, replayed, or its havd lost its state)",
					  p.device_id, p.operator_id, p.day, d->stale);
			if (rc != -EINVAL && rc != -ESTALE && d->rec) {
				to_record(buf[i], &rec);
				if (hav_records_put(d->rec, &rec) < 0) {
					if (d->rec_refused++ % 1000 == 0)
						fleet_log("record store: partial %.63s/%.63s/%.31s not "
							  "stored (%lu so far): implausible, or too many "
							  "waiting", rec.device_id, rec.operator_id,
							  rec.day, d->rec_refused);
				} else if (strcmp(rec.day, d->newest_day) > 0) {
					snprintf(d->newest_day, sizeof d->newest_day, "%s", rec.day);
				}
			}
			switch (rc) {
			case -EINVAL:
				if (d->refused++ < 10)
					fleet_log("partial refused: implausible values");
				break;
			case -ENOSPC:
			case -ENOMEM:
				if (d->full++ % 1000 == 0)
					fleet_log("partial %.63s/%.63s/%.31s not held: no room (%lu so "
						  "far); raise [fleet] max_partials", p.device_id,
						  p.operator_id, p.day, d->full);
				break;
			default:
				break;
			}
		}
		dds_return_loan(d->rd_partial, buf, n);
	}
}

/* The local day of a source timestamp: set-points carry no day of their own. */
static void day_of(uint64_t ts, char *day, size_t cap)
{
	hav_day_local((time_t)(ts / 1000000000u), day, cap);
}

static void take_setpoints(struct fleet_dds *d)
{
	void *buf[BATCH] = {0};
	dds_sample_info_t si[BATCH];
	char dev[64], day[32];
	int n;

	while ((n = dds_take(d->rd_setpoint, buf, si, BATCH, BATCH)) > 0) {
		for (int i = 0; i < n; i++) {
			const havtune_Setpoint *s = buf[i];
			if (!si[i].valid_data)
				continue;
			COPY(dev, s->device_id);
			day_of((uint64_t)si[i].source_timestamp, day, sizeof day);
			if (hav_fleet_fault(d->f, dev, day, !strncmp(s->mode, "fault", sizeof s->mode),
					    (uint64_t)si[i].source_timestamp) < 0 && d->refused++ < 10)
				fleet_log("set-point refused: bad device id");
		}
		dds_return_loan(d->rd_setpoint, buf, n);
	}
}

static void take_commands(struct fleet_dds *d)
{
	void *buf[BATCH] = {0};
	dds_sample_info_t si[BATCH];
	char id[128], by[64], esc[4 * sizeof id + 1];
	int n, rc;

	while ((n = dds_take(d->rd_command, buf, si, BATCH, BATCH)) > 0) {
		for (int i = 0; i < n; i++) {
			const havtune_Command *c = buf[i];
			if (!si[i].valid_data || c->kind != havtune_CMD_ACK_ALERT)
				continue;
			COPY(id, c->alert_id);
			COPY(by, c->sender);
			rc = hav_fleet_ack(d->f, id, by, (uint64_t)si[i].source_timestamp);
			if (rc == -ENOENT || rc == -EINVAL) {
				/* escaped: an id from the wire never reaches the log raw */
				(void)hav_device_id_escape(esc, sizeof esc, id, SIZE_MAX);
				fleet_log("ack of alert \"%s\" refused: %s", esc,
					  rc == -ENOENT ? "no such alert" : "bad sender id");
			}
		}
		dds_return_loan(d->rd_command, buf, n);
	}
}

static void take_alerts(struct fleet_dds *d)
{
	void *buf[BATCH] = {0};
	dds_sample_info_t si[BATCH];
	hav_fleet_alert a;
	int n;

	while ((n = dds_take(d->rd_alert, buf, si, BATCH, BATCH)) > 0) {
		for (int i = 0; i < n; i++) {
			if (!si[i].valid_data || si[i].publication_handle == d->own_alert_writer)
				continue;
			to_alert(buf[i], &a);
			if (hav_fleet_adopt(d->f, &a) < 0 && d->refused++ < 10)
				fleet_log("alert refused: implausible values");
		}
		dds_return_loan(d->rd_alert, buf, n);
	}
}

static dds_entity_t reader(struct fleet_dds *d, const fleet_opts *o, enum hav_topic t)
{
	dds_entity_t tp = hav_topic_create(d->pp, t, o->prefix), r;
	dds_qos_t *q;

	if (tp < 0)
		return tp;
	q = hav_topic_qos(t);
	r = dds_create_reader(d->pp, tp, q, NULL);
	dds_delete_qos(q);
	return r;
}

static dds_entity_t writer(struct fleet_dds *d, const fleet_opts *o, enum hav_topic t)
{
	dds_entity_t tp = hav_topic_create(d->pp, t, o->prefix), w;
	dds_qos_t *q;

	if (tp < 0)
		return tp;
	q = hav_topic_qos(t);
	w = dds_create_writer(d->pp, tp, q, NULL);
	dds_delete_qos(q);
	return w;
}

static int open_dds(struct fleet_dds *d, const fleet_opts *o)
{
	const struct { dds_entity_t *e; enum hav_topic t; int wr; } ents[] = {
		{&d->rd_partial, HAV_T_PARTIAL, 0}, {&d->rd_setpoint, HAV_T_SETPOINT, 0},
		{&d->rd_command, HAV_T_COMMAND, 0}, {&d->rd_alert, HAV_T_ALERT, 0},
		{&d->wr_operator, HAV_T_OPERATOR, 1}, {&d->wr_alert, HAV_T_ALERT, 1},
	};

	d->pp = hav_dds_participant(o->dds_domain);
	if (d->pp < 0) {
		fleet_log("DDS participant: %s (check CYCLONEDDS_URI)", dds_strretcode(d->pp));
		return -1;
	}
	d->ws = dds_create_waitset(d->pp);
	for (size_t i = 0; i < sizeof ents / sizeof *ents; i++) {
		*ents[i].e = ents[i].wr ? writer(d, o, ents[i].t) : reader(d, o, ents[i].t);
		if (*ents[i].e < 0) {
			fleet_log("DDS %s %s%s: %s", ents[i].wr ? "writer" : "reader", o->prefix,
				  hav_topic_name(ents[i].t), dds_strretcode(*ents[i].e));
			return -1;
		}
		if (!ents[i].wr) {
			dds_entity_t rc = dds_create_readcondition(*ents[i].e, DDS_ANY_STATE);
			if (rc < 0 || dds_waitset_attach(d->ws, rc, *ents[i].e) < 0) {
				fleet_log("DDS waitset: %s", dds_strretcode(rc));
				return -1;
			}
		}
	}
	if (dds_get_instance_handle(d->wr_alert, &d->own_alert_writer) < 0)
		d->own_alert_writer = 0; /* then its own samples are adopted too: harmless, idempotent */
	return 0;
}


static double mono_s(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

/* The day the seal's and the retention's horizons count from: the newest day stored, but not
 * past today by this host's clock. A partial may be dated tomorrow (a tool in a zone ahead),
 * and one forged so would otherwise seal and prune every day one day early. */
static void horizon_day(const struct fleet_dds *d, char *out, size_t n)
{
	char today[sizeof d->newest_day];

	hav_day_local(time(NULL), today, sizeof today);
	snprintf(out, n, "%s", strcmp(d->newest_day, today) > 0 ? today : d->newest_day);
}

/* Retention ([store] retention_days > 0): after the rollover's seal, the sealed days older
 * than that before newest (horizon_day's) move to export stores (hav_records_prune),
 * RETAIN_STEP_DAYS days at a wake-up at most, so that enabling it on a store of years does
 * not hold the join for the whole move; a failure is one ALERT line and is tried again at
 * the next day. */
#define RETAIN_STEP_DAYS 7
static void store_retain(struct fleet_dds *d, const char *newest)
{
	char target[32], oldest[32], step[32], used[700], err[900];
	const char *before;
	hav_records_pruned p;
	int rc;

	if (!d->o->retention_days)
		return;
	fleet_day_minus(newest, d->o->retention_days, target, sizeof target);
	if (!target[0] || strcmp(target, d->pruned_before) <= 0)
		return;
	if ((rc = hav_records_oldest_sealed(d->rec, oldest, err, sizeof err)) <= 0) {
		if (rc < 0)
			fleet_log("ALERT record store: the days before %s not pruned: %s", target, err);
		snprintf(d->pruned_before, sizeof d->pruned_before, "%s", target);
		return;
	}
	fleet_day_minus(oldest, -RETAIN_STEP_DAYS, step, sizeof step);
	before = step[0] && strcmp(step, target) < 0 ? step : target;
	for (;;) {
		if (fleet_store_prune(d->rec, d->o, d->store, before, NULL, &p, used, sizeof used,
				      err, sizeof err) < 0) {
			fleet_log("ALERT record store: the days before %s not pruned: %s", before,
				  err);
			snprintf(d->pruned_before, sizeof d->pruned_before, "%s", target);
			return;
		}
		/* nothing in the step (the chain goes on with a later day: the oldest day's
		 * is a late amendment): the whole way at once */
		if (p.rows || before == target)
			break;
		before = target;
	}
	if (p.rows)
		fleet_log("record store: seals %lld..%lld (%zu rows, days before %s) moved to %s",
			  (long long)p.first, (long long)p.last, p.rows, before, used);
	/* the whole way to the target: done until the next day; else on at the next wake-up */
	if (before == target || !p.rows)
		snprintf(d->pruned_before, sizeof d->pruned_before, "%s", target);
}

/* Write what the store has buffered, at most once a STORE_INTERVAL_S (each key's many
 * partials of the interval become one write; a kill -9 loses the interval, which the
 * partials' transient-local state brings back at the restart) or when forced; at a day's
 * rollover seal the days the join forgets (more than keep_days before the newest, not past
 * today: horizon_day): no partial of theirs is published any more. A
 * failing write (a full disk) is logged when it starts and when it ends; nothing is lost
 * meanwhile, the batch waits in memory. */
static void store_flush(struct fleet_dds *d, int force)
{
	char err[800], before[32];
	size_t n = 0;
	double now = mono_s();
	int rc;

	if (!d->rec || (!force && now - d->store_t < STORE_INTERVAL_S))
		return;
	d->store_t = now;
	rc = hav_records_flush(d->rec, &n, err, sizeof err);
	if (rc < 0) {
		if (!d->rec_failing)
			fleet_log("ALERT record store not written: %s", err);
		d->rec_failing = 1;
		return;
	}
	if (d->rec_failing)
		fleet_log("record store written again (%zu rows)", n);
	d->rec_failing = 0;
	char last[160];
	size_t closed = hav_records_closed_refused(d->rec, last, sizeof last);
	if (closed > d->rec_closed) {
		fleet_log("ALERT record store: %zu partial%s of closed days not stored (%zu so far, "
			  "the last %s): a prune moved those days' rows to an export",
			  closed - d->rec_closed, closed - d->rec_closed > 1 ? "s" : "",
			  closed, last);
		d->rec_closed = closed;
	}
	size_t lower = hav_records_lower_refused(d->rec, last, sizeof last);
	if (lower > d->rec_lower) {
		fleet_log("ALERT record store: %zu partial%s below the stored row not stored (%zu so "
			  "far, the last %s): a partial never goes back (forged, replayed, or its "
			  "havd lost its state)", lower - d->rec_lower, lower - d->rec_lower > 1 ?
			  "s" : "", lower, last);
		d->rec_lower = lower;
	}
	if (!d->newest_day[0])
		return;
	char newest[32];
	horizon_day(d, newest, sizeof newest);
	fleet_day_minus(newest, d->keep_days, before, sizeof before);
	if (before[0] && strcmp(before, d->sealed_before) > 0) {
		rc = hav_records_seal(d->rec, NULL, before, &n, err, sizeof err);
		if (rc < 0) {
			fleet_log("ALERT record store: days before %s not sealed: %s", before, err);
			return;
		}
		snprintf(d->sealed_before, sizeof d->sealed_before, "%s", before);
		if (n)
			fleet_log("record store: %zu rows of the days before %s sealed", n, before);
	}
	store_retain(d, newest);
}

int fleet_run(const fleet_opts *o, hav_records *rec, volatile sig_atomic_t *stop)
{
	struct fleet_dds d;
	double t_end = o->duration_s > 0 ? mono_s() + o->duration_s : INFINITY;
	int rc = 0;

	memset(&d, 0, sizeof d);
	d.rec = rec;
	d.o = o;
	fleet_store_path(o, d.store, sizeof d.store);
	d.keep_days = o->fleet.keep_days;
	d.f = hav_fleet_create(&o->fleet);
	if (!d.f) {
		fleet_log("cannot create the join: %s", strerror(errno));
		return 1;
	}
	if (open_dds(&d, o) < 0) {
		rc = 1;
		goto out;
	}
	fleet_log("joining partials on %spartial; publishing %soperator and %salert", o->prefix,
		  o->prefix, o->prefix);
	sd_notify(0, "READY=1\nSTATUS=joining partials");
	while (!*stop && mono_s() < t_end) {
		dds_attach_t trig[4];
		/* 200 ms: signals and the duration are looked at this often */
		dds_return_t nw = dds_waitset_wait(d.ws, trig, 4, DDS_MSECS(200));
		if (nw < 0)
			break;
		/* something arrived: let the burst it belongs to arrive too, so that a person's day
		 * is joined and written once for all the partials of the window (the latency this
		 * adds is within the 50-ms budget: bench/bench_fleet.sh) */
		if (nw > 0)
			dds_sleepfor(DDS_MSECS(COALESCE_MS));
		take_alerts(&d);
		take_partials(&d);
		take_setpoints(&d);
		take_commands(&d);
		if (flush(&d) < 0) {
			rc = 1;
			break;
		}
		store_flush(&d, 0);
	}
	store_flush(&d, 1);
	sd_notify(0, "STOPPING=1");
	{
		size_t np, no, na;
		hav_fleet_counts(d.f, &np, &no, &na);
		fleet_log("stopping: %zu partials, %zu people's days, %zu alerts held; %lu samples "
			  "refused", np, no, na, d.refused);
	}
out:
	if (d.pp > 0)
		dds_delete(d.pp);
	hav_fleet_destroy(d.f);
	return rc;
}
