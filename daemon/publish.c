// SPDX-License-Identifier: MIT
// havd publisher thread (see publish.h).
#include <errno.h>
#include <math.h>
#include <poll.h>
#include <sched.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "ddssec.h"
#include "command.h"
#include "actuator.h"
#include "log.h"
#include "partial.h"
#include "publish.h"
#include "roles.h"
#include "sessions.h"
#include "state.h"
#include "store.h"
#include "havtune/ids.h"
#include "havtune/topics.h"
#include "tunerstate.h"

#ifndef HAV_VERSION
#define HAV_VERSION "0.1.0"
#endif

#define HAV_PUB_DEVICES 128

struct pub_dev {
	char id[64];
	char mode[16];
	double pressure_pa;
	uint64_t last_slow_ns;
	int dirty;
	int is_sim;
	double ahv, a8, f_op_hz, f_i_hz, f_op_true_hz;
	hav_state_values sv;   /* what the latest-state block holds for it */
	int sv_refused;        /* the block had no entry for it (logged once) */
	int has_bands;
	double t_mag, t_phase, t_coh;
	/* the tuner's set-point (has_tuner) */
	int has_tuner;
	double confidence, sp_f_op_hz, last_pub_pa;
	char last_pub_mode[16];
	uint64_t tracked_gen;  /* slot generation whose first TRACKING was logged */
	/* its learned state: the latest blob and the one last handed to the store thread */
	unsigned char tpend[HAV_TUNER_STATE_SIZE], tposted[HAV_TUNER_STATE_SIZE];
	int tpend_ok, tposted_ok;
	uint64_t t_saved_ns;
	int tpost_err;         /* the store refused its state (logged once) */
};

struct hav_publisher {
	hav_engine *e;
	hav_journal *j;
	hav_status_in *in;
	hav_config cfg;
	dds_entity_t pp;
	dds_entity_t topic[HAV_T_COUNT];
	dds_entity_t wr[HAV_T_COUNT];
	dds_entity_t cmd_rd;
	hav_state *state;
	hav_sessions *sess;        /* who holds each device, partials per (device, operator, day) */
	hav_store *store;          /* the disk's writer: journal, sessions.state, tuner states */
	pthread_t th;
	_Atomic int stop;
	_Atomic int ready;
	_Atomic uint64_t consumed;
	uint64_t t_start_ns;
	int32_t today;
	uint32_t alerts_sent;  /* state_alerts of the last status published */
	/* the actuators' command range, Pa: [0] stream devices, [1] the simulation */
	double p_lo[2], p_hi[2];
	size_t ndev;
	struct pub_dev dev[HAV_PUB_DEVICES];
};

static uint64_t pub_mono(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (uint64_t)ts.tv_sec * UINT64_C(1000000000) + (uint64_t)ts.tv_nsec;
}

/* The device entry of id, or NULL. */
static const struct pub_dev *pub_dev_find(const hav_publisher *p, const char *id)
{
	for (size_t i = 0; i < p->ndev; i++)
		if (!strcmp(p->dev[i].id, id))
			return &p->dev[i];
	return NULL;
}

/* The device entry of id, made when it is new (NULL: the table is full). */
static struct pub_dev *pub_dev_get(hav_publisher *p, const char *id)
{
	const struct pub_dev *known = pub_dev_find(p, id);

	if (known)
		return &p->dev[known - p->dev];
	if (p->ndev == HAV_PUB_DEVICES)
		return NULL;
	struct pub_dev *d = &p->dev[p->ndev++];
	memset(d, 0, sizeof *d);
	snprintf(d->id, sizeof d->id, "%s", id);
	d->f_op_hz = NAN;
	d->f_i_hz = NAN;
	d->f_op_true_hz = NAN;
	d->sv.target_f_i_hz = NAN;
	d->sv.f_op_hz = NAN;
	d->t_mag = d->t_phase = d->t_coh = NAN;
	d->sp_f_op_hz = NAN;
	d->last_pub_pa = NAN;
	snprintf(d->mode, sizeof d->mode, "%s", p->cfg.mode);
	d->pressure_pa = p->cfg.pressure_pa;
	d->dirty = 1;
	return d;
}

hav_publisher *hav_publisher_create(hav_engine *e, hav_journal *j, hav_status_in *in,
				    const hav_config *c, char *err, size_t errlen)
{
	hav_publisher *p = calloc(1, sizeof *p);
	dds_qos_t *q;
	unsigned pub, sub;
	int t;

	if (!p) {
		snprintf(err, errlen, "out of memory");
		return NULL;
	}
	p->e = e;
	p->j = j;
	p->in = in;
	p->cfg = *c;
	p->pp = hav_dds_participant(c->dds_domain);
	if (p->pp < 0) {
		snprintf(err, errlen, "DDS participant (domain %d, CYCLONEDDS_URI=%s): %s",
			 c->dds_domain, getenv("CYCLONEDDS_URI") ? getenv("CYCLONEDDS_URI") : "",
			 dds_strretcode(p->pp));
		goto fail;
	}
	/* havd's writers and readers are its role's row of dds/secure/roles, the grants its
	 * permissions hold: a topic is published only once it is added there. */
	if (hav_role_topics("havd", HAV_ROLE_PUBLISH, &pub) < 0 ||
	    hav_role_topics("havd", HAV_ROLE_SUBSCRIBE, &sub) < 0 ||
	    sub != (1u << HAV_T_COMMAND) || (pub & sub)) {
		snprintf(err, errlen, "dds/secure/roles: the havd row must subscribe to command only "
			 "and publish what it does not read");
		goto fail_pp;
	}
	for (t = 0; t < HAV_T_COUNT; t++) {
		if (!((pub | sub) & (1u << t)))
			continue;
		p->topic[t] = hav_topic_create(p->pp, (enum hav_topic)t, c->topic_prefix);
		if (p->topic[t] < 0) {
			snprintf(err, errlen, "DDS topic %s%s: %s", c->topic_prefix,
				 hav_topic_name((enum hav_topic)t), dds_strretcode(p->topic[t]));
			goto fail_pp;
		}
		q = hav_topic_qos((enum hav_topic)t);
		if (t == HAV_T_COMMAND)
			p->cmd_rd = dds_create_reader(p->pp, p->topic[t], q, NULL);
		else
			p->wr[t] = dds_create_writer(p->pp, p->topic[t], q, NULL);
		dds_delete_qos(q);
		if ((t == HAV_T_COMMAND ? p->cmd_rd : p->wr[t]) < 0) {
			snprintf(err, errlen, "DDS endpoint %s: %s", hav_topic_name((enum hav_topic)t),
				 dds_strretcode(t == HAV_T_COMMAND ? p->cmd_rd : p->wr[t]));
			goto fail_pp;
		}
	}
	p->t_start_ns = pub_mono();
	hav_actuator_params ap;
	hav_actuator_params_default(&ap);
	for (int k = 0; k < 2; k++) {
		p->p_lo[k] = ap.p_min;
		p->p_hi[k] = ap.p_max;
	}
	p->today = hav_journal_day((int64_t)time(NULL), c->rollover_min);
	p->state = hav_state_open(c->runtime_dir, err, errlen);
	if (!p->state)
		hav_warn("latest-state block: %s (local readers get nothing)", err);
	p->sess = hav_sessions_open(c->state_dir, err, errlen);
	if (!p->sess) {
		snprintf(err, errlen, "operator sessions: out of memory");
		hav_state_close(p->state);
		goto fail_pp;
	}
	if (*err)
		hav_warn("operator sessions: %s", err);
	/* a restart on another day: yesterday's partials are not today's */
	if (hav_sessions_prune(p->sess, p->today))
		hav_notice("operator sessions: partials of earlier days dropped");
	return p;

fail_pp:
	dds_delete(p->pp); /* unchecked: unwinding; the participant's error adds nothing */
fail:
	free(p);
	return NULL;
}

int hav_publisher_set_limits(hav_publisher *p, int sim, double p_min_pa, double p_max_pa)
{
	if (!p || (sim != 0 && sim != 1) || !(p_min_pa >= 0.0) || !(p_max_pa > p_min_pa) ||
	    !isfinite(p_max_pa))
		return -EINVAL;
	p->p_lo[sim] = p_min_pa;
	p->p_hi[sim] = p_max_pa;
	return 0;
}

/* A pressure within the device's actuator (#12.2: a device without a tuner has nobody else
 * to clamp it); NaN is the lowest, the safe side of a valve. */
static double pub_dev_clamp(const hav_publisher *p, const struct pub_dev *d, double pa)
{
	int k = d->is_sim ? 1 : 0;

	if (!(pa >= p->p_lo[k]))
		return p->p_lo[k];
	return pa > p->p_hi[k] ? p->p_hi[k] : pa;
}

static void pub_day_string(int32_t day, char *buf, size_t n)
{
	snprintf(buf, n, "%04d-%02d-%02d", (int)(day / 10000), (int)(day / 100 % 100),
		 (int)(day % 100));
}

static void pub_exposure(hav_publisher *p, const hav_result *r)
{
	havtune_Exposure x;
	const hav_exposure_result *ex = &r->b.exposure;
	double a8 = hav_a8_from_energy(ex->energy);

	memset(&x, 0, sizeof x);
	memcpy(x.device_id, r->device_id, sizeof x.device_id);
	x.ahw.x = ex->ahw[0];
	x.ahw.y = ex->ahw[1];
	x.ahw.z = ex->ahw[2];
	x.ahv = ex->ahv;
	x.run_ahv = ex->run_ahv;
	x.span_ahv = r->b.span_ahv;
	x.a8 = a8;
	x.points = hav_points(a8);
	x.time_to_eav_s = hav_time_to_limit(ex->ahv, HAV_EAV);
	x.time_to_elv_s = hav_time_to_limit(ex->ahv, HAV_ELV);
	x.exposure_time_s = ex->included_s;
	x.excluded_s = ex->excluded_s;
	x.flags = r->b.flags;
	x.flags_seen = r->flags_seen;
	x.span_index = r->b.index;
	x.sample_t_ns = r->t_last_ns;
	pub_day_string(p->today, x.day, sizeof x.day);
	x.calibration_time_s = r->calib_time_s;
	x.calibration_deviation_pct = r->calib_deviation_pct;
	dds_return_t wrc = dds_write(p->wr[HAV_T_EXPOSURE], &x);
	if (wrc < 0)
		hav_warn("exposure of %s: %s", r->device_id, dds_strretcode(wrc));
}

/* A device's values into the latest-state block; a block with no entry left is said once. */
static void pub_state_put(hav_publisher *p, struct pub_dev *d)
{
	int rc;

	if (!p->state)
		return;
	rc = hav_state_update(p->state, &d->sv);
	if (rc < 0 && !d->sv_refused)
		hav_warn("%s: not in the latest-state block: %s", d->id, strerror(-rc));
	d->sv_refused = rc < 0;
}

/* What a Partial sample's sequences point into (the caller's). */
struct pub_partial_seqs {
	double flag_s[HAV_FLAG_COUNT];
	double mode_s[HAV_PMODE_COUNT];
};

/* A sequence of n doubles over buf, held by the caller. */
static void pub_seq(dds_sequence_double *q, double *buf, uint32_t n)
{
	q->_buffer = buf;
	q->_length = n;
	q->_maximum = n;
	q->_release = false;
}

/* A sensitivity as published: NaN when the producer gave none (0). */
static double pub_sensitivity(float mv)
{
	return mv > 0 ? (double)mv : NAN;
}

/* A session's key and values as a Partial sample (its sequences point into the caller's q). */
static void pub_partial_sample(const hav_publisher *p, const hav_session *ss, havtune_Partial *x,
			       struct pub_partial_seqs *q)
{
	hav_partial_result pr;
	double declared;

	hav_partial_get(&ss->p, &pr);
	memset(x, 0, sizeof *x);
	snprintf(x->device_id, sizeof x->device_id, "%s", ss->device_id);
	snprintf(x->operator_id, sizeof x->operator_id, "%s", ss->operator_id);
	pub_day_string(ss->day, x->day, sizeof x->day);
	snprintf(x->daemon_id, sizeof x->daemon_id, "%s", p->cfg.device_id);
	x->ahw.x = pr.ahw[0];
	x->ahw.y = pr.ahw[1];
	x->ahw.z = pr.ahw[2];
	x->ahv = pr.ahv;
	x->trigger_time_s = pr.trigger_s;
	snprintf(x->trigger, sizeof x->trigger, "%s", hav_trigger_name((enum hav_trigger)p->cfg.trigger));
	x->a8 = pr.a8;
	x->points = pr.points;
	x->excluded_s = pr.excluded_s;
	x->idle_s = ss->p.idle_s;
	x->flags_seen = ss->p.flags_seen;
	memcpy(q->flag_s, ss->p.flag_s, sizeof q->flag_s);
	pub_seq(&x->flag_s, q->flag_s, HAV_FLAG_COUNT);
	memcpy(q->mode_s, ss->p.mode_s, sizeof q->mode_s);
	pub_seq(&x->mode_s, q->mode_s, HAV_PMODE_COUNT);
	x->run_ahv = ss->active ? ss->run_ahv : 0.0;
	x->active = ss->active != 0;
	if (hav_config_declared(p->cfg.declared, ss->device_id, &declared, NULL, 0) == 1) {
		x->declared_ahv = declared;
		x->declared_a8 = hav_a8(declared, pr.trigger_s);
	} else {
		x->declared_ahv = NAN;
		x->declared_a8 = NAN;
	}
	/* the instrument chain of the stream that measured it, its calibration check included
	 * (kept with the partial: a restarted havd publishes it before the tool streams again);
	 * the tool's model from the configuration */
	const hav_session_instr *c = &ss->instr;
	x->calibration_time_s = c->calib_time_s;
	x->calibration_deviation_pct = c->calib_time_s ? c->calib_deviation_pct : NAN;
	snprintf(x->sensor_model, sizeof x->sensor_model, "%s", c->sensor_model);
	x->sensitivity_mv.x = pub_sensitivity(c->sensitivity_mv[0]);
	x->sensitivity_mv.y = pub_sensitivity(c->sensitivity_mv[1]);
	x->sensitivity_mv.z = pub_sensitivity(c->sensitivity_mv[2]);
	const char *mount = hav_shm_mounting_name(c->mounting);
	snprintf(x->mounting, sizeof x->mounting, "%s", mount ? mount : "unknown");
	if (hav_config_model(p->cfg.models, ss->device_id, x->tool_model, NULL, 0) != 1)
		x->tool_model[0] = 0;
}

/* Save the sessions; a failure is logged when it starts and when it ends, not every flush
 * (the table stays in memory and the next flush tries again). */
/* The flush interval's writing, on the store thread: the journal's flush, and the sessions
 * snapshot when it changed (its image made here, in memory). */
static void pub_store_kick(hav_publisher *p)
{
	void *img = NULL;
	size_t len = 0;

	/* unchecked: -ENOMEM leaves the table changed, for the next kick */
	(void)hav_sessions_image(p->sess, &img, &len);
	hav_store_kick(p->store, hav_sessions_path(p->sess), img, len);
}

/* Changed partials, each at most once a second (the dose's own pace is the exposure topic). */
static void pub_partials(hav_publisher *p, uint64_t now, int force)
{
	havtune_Partial x;
	struct pub_partial_seqs q;

	for (size_t i = 0; i < hav_sessions_count(p->sess); i++) {
		hav_session *ss = hav_sessions_at(p->sess, i);
		if (!ss->dirty || (!force && now - ss->t_pub_ns < UINT64_C(1000000000)))
			continue;
		pub_partial_sample(p, ss, &x, &q);
		dds_return_t wrc = dds_write(p->wr[HAV_T_PARTIAL], &x);
		if (wrc < 0) {
			hav_warn("partial of %s/%s: %s", ss->device_id, ss->operator_id,
				 dds_strretcode(wrc));
			continue;
		}
		ss->dirty = 0;
		ss->t_pub_ns = now;
	}
}

/* At the day's rollover: the last of yesterday's partials out, their instances unregistered
 * (a subscriber keeps the last sample; a late joiner no longer gets it), then forgotten. */
static void pub_rollover_partials(hav_publisher *p)
{
	havtune_Partial x;
	struct pub_partial_seqs q;

	pub_partials(p, pub_mono(), 1);
	for (size_t i = 0; i < hav_sessions_count(p->sess); i++) {
		hav_session *ss = hav_sessions_at(p->sess, i);
		if (ss->day == p->today)
			continue;
		pub_partial_sample(p, ss, &x, &q);
		dds_return_t rc = dds_unregister_instance(p->wr[HAV_T_PARTIAL], &x);
		if (rc < 0 && rc != DDS_RETCODE_PRECONDITION_NOT_MET)
			hav_warn("partial of %s/%s: unregister: %s", ss->device_id,
				 ss->operator_id, dds_strretcode(rc));
	}
	int n = hav_sessions_prune(p->sess, p->today);
	if (n)
		hav_notice("day rollover: %d partial exposure%s of the day before closed", n,
			   n == 1 ? "" : "s");
}

static void pub_slow(hav_publisher *p, struct pub_dev *d)
{
	/* whatever set it (configuration, command, tuner), within the actuator's range */
	d->pressure_pa = pub_dev_clamp(p, d, d->pressure_pa);
	/* Without a tuner the simulation's absorber follows the set-point from here (with one,
	 * the RT thread gives the twin the tuner's pressure itself). The slot is read as a
	 * seqlock and the pressure is addressed to the occupant seen (engine.h). */
	for (int i = 0; i < HAV_ENGINE_SLOTS && !d->has_tuner; i++) {
		hav_slot *sl = &p->e->slot[i];
		hav_slot_view v;
		if (hav_slot_peek(sl, &v) && v.is_sim && !v.has_tuner &&
		    v.state == HAV_SLOT_ACTIVE && !strcmp(v.device_id, d->id))
			hav_slot_command(sl, v.gen, -1, d->pressure_pa);
	}
	havtune_Setpoint sp;
	havtune_Spectrum sx;

	memset(&sp, 0, sizeof sp);
	snprintf(sp.device_id, sizeof sp.device_id, "%s", d->id);
	snprintf(sp.mode, sizeof sp.mode, "%s", d->mode);
	/* the tuner's set-point; without a tuner, the configured or manual pressure */
	sp.pressure_pa = d->pressure_pa;
	sp.target_f_i_hz = d->has_tuner ? d->f_i_hz : NAN;
	sp.f_op_hz = d->has_tuner ? d->sp_f_op_hz : d->f_op_hz;
	sp.confidence = d->has_tuner ? d->confidence : 0.0;
	d->last_pub_pa = sp.pressure_pa;
	snprintf(d->last_pub_mode, sizeof d->last_pub_mode, "%s", d->mode);
	sp.transmissibility = d->t_mag;
	sp.transmissibility_phase_deg = d->t_phase;
	sp.coherence = d->t_coh;
	dds_return_t wrc = dds_write(p->wr[HAV_T_SETPOINT], &sp);
	if (wrc < 0)
		hav_warn("set-point of %s: %s", d->id, dds_strretcode(wrc));
	snprintf(d->sv.device_id, sizeof d->sv.device_id, "%s", d->id);
	snprintf(d->sv.mode, sizeof d->sv.mode, "%s", d->mode);
	d->sv.pressure_pa = sp.pressure_pa;
	d->sv.target_f_i_hz = sp.target_f_i_hz;
	d->sv.f_op_hz = sp.f_op_hz;
	d->sv.confidence = sp.confidence;
	d->sv.t_update_ns = pub_mono();
	pub_state_put(p, d);
	/* without a spectrum stage, an empty band list once a second still carries f_op */
	if (!d->has_bands) {
		memset(&sx, 0, sizeof sx);
		snprintf(sx.device_id, sizeof sx.device_id, "%s", d->id);
		sx.f_op_hz = d->f_op_hz;
		if ((wrc = dds_write(p->wr[HAV_T_SPECTRUM], &sx)) < 0)
			hav_warn("spectrum of %s: %s", d->id, dds_strretcode(wrc));
	}
	d->dirty = 0;
}

/* The state files' conditions: the journal's, and a tuner state that cannot be saved. */
static void pub_status_state(hav_publisher *p, uint32_t *alerts, char *text, size_t n)
{
	hav_journal_health h;
	char tuner_text[128] = "";

	hav_journal_health_get(p->j, &h);
	int tuner = hav_store_tuner_alert(p->store, tuner_text, sizeof tuner_text);
	*alerts = h.alerts | (tuner ? HAV_STATUS_ALERT_TUNER : 0u);
	snprintf(text, n, "%s", h.text[0] ? h.text : tuner_text);
}

static void pub_status(hav_publisher *p)
{
	havtune_Status s;
	hav_engine *e = p->e;
	uint64_t bad = 0;

	memset(&s, 0, sizeof s);
	pthread_mutex_lock(&p->in->lock);
	snprintf(s.device_id, sizeof s.device_id, "%s", p->cfg.device_id);
	snprintf(s.source, sizeof s.source, "%s", p->in->source);
	snprintf(s.devices, sizeof s.devices, "%s", p->in->devices);
	s.producers = p->in->producers;
	s.drops = p->in->drops;
	s.rejected = p->in->rejected;
	hav_config_apply_reloadable(&p->cfg, &p->in->cfg);
	p->in->changed = 0;
	pthread_mutex_unlock(&p->in->lock);
	for (int i = 0; i < HAV_ENGINE_SLOTS; i++)
		bad += atomic_load_explicit(&e->slot[i].bad, memory_order_relaxed);
	s.drops += atomic_load_explicit(&e->res_dropped, memory_order_relaxed);
	s.bad_frames = bad;
	snprintf(s.rt_mode, sizeof s.rt_mode, "%s", e->rt_fifo ? "fifo" : "degraded");
	snprintf(s.version, sizeof s.version, "havd %s", HAV_VERSION);
	s.overruns = atomic_load_explicit(&e->overruns, memory_order_relaxed);
	s.lateness_p50_us = hav_engine_lateness_us(e, 0.5);
	s.lateness_p99_us = hav_engine_lateness_us(e, 0.99);
	s.lateness_max_us = (double)atomic_load_explicit(&e->late_max_ns, memory_order_relaxed) / 1e3;
	s.uptime_s = (double)(pub_mono() - p->t_start_ns) * 1e-9;
	pub_status_state(p, &s.state_alerts, s.state_alert, sizeof s.state_alert);
	p->alerts_sent = s.state_alerts;
	dds_return_t wrc = dds_write(p->wr[HAV_T_STATUS], &s);
	if (wrc < 0)
		hav_warn("status: %s", dds_strretcode(wrc));
}

static int pub_match(const char *pattern, const char *id)
{
	return !strcmp(pattern, "*") || !strcmp(pattern, id);
}

/* Whether the daemon knows device id: streaming or simulated now, seen since the start, or
 * with a dose journaled today. Only such a device's reset takes a journal entry (#12.4). */
static int pub_known(hav_publisher *p, const char *id)
{
	hav_exposure_state st;

	for (int i = 0; i < HAV_ENGINE_SLOTS; i++) {
		hav_slot_view v;
		if (hav_slot_peek(&p->e->slot[i], &v) && !strcmp(v.device_id, id))
			return 1;
	}
	if (pub_dev_find(p, id))
		return 1;
	return hav_journal_lookup(p->j, id, p->today, &st) == 0;
}

/* Zero a device's journaled dose for today; a refusal (a full table) is said, not ignored. */
static void pub_journal_zero(hav_publisher *p, const char *id)
{
	hav_exposure_state zero;
	int rc;

	memset(&zero, 0, sizeof zero);
	if ((rc = hav_journal_put(p->j, id, p->today, &zero, 0.0)) < 0)
		hav_err("dose reset for %s not journaled: %s (the dose before the reset is what "
			"a restart restores)", id, rc == -ENOSPC ? "the journal's table is full"
								 : strerror(-rc));
}

static void pub_reset_device(hav_publisher *p, const char *pattern)
{
	int n = 0;

	for (int i = 0; i < HAV_ENGINE_SLOTS; i++) {
		hav_slot *sl = &p->e->slot[i];
		hav_slot_view v;
		/* the request names the occupant seen: a device that reuses the slot meanwhile
		 * keeps its dose (engine.h "Occupants and generations") */
		if (hav_slot_peek(sl, &v) && pub_match(pattern, v.device_id)) {
			hav_slot_request_reset(sl, v.gen);
			pub_journal_zero(p, v.device_id);
			n++;
		}
	}
	if (strcmp(pattern, "*")) {
		if (!n && !pub_known(p, pattern)) {
			hav_notice("dose reset for %s: no such device here (nothing to reset)",
				   pattern);
			return;
		}
		if (!n)
			pub_journal_zero(p, pattern);
	}
	hav_notice("dose reset for %s (%d active stream%s)", pattern, n, n == 1 ? "" : "s");
}

/* Hand an operator mode and pressure to the tuners of a device's active slots; returns how
 * many took it (0: no tuner there, the publisher keeps the set-point itself). */
static int pub_steer(hav_publisher *p, const char *id, int mode, double pa)
{
	int n = 0;

	for (int i = 0; i < HAV_ENGINE_SLOTS; i++) {
		hav_slot *sl = &p->e->slot[i];
		hav_slot_view v;
		if (!hav_slot_peek(sl, &v) || !v.has_tuner || strcmp(v.device_id, id))
			continue;
		hav_slot_command(sl, v.gen, mode, pa);
		n++;
	}
	return n;
}

/* The set-point's mode: the tuner's state while adaptive, else the operator's mode (a fault
 * shows whatever the mode). */
static const char *pub_sp_mode(int abs_mode, int tuner_mode)
{
	if (tuner_mode == HAV_TUNER_FAULT)
		return "fault";
	if (abs_mode == HAV_ABS_ADAPTIVE)
		return hav_tuner_mode_name(tuner_mode);
	return hav_config_mode_name(abs_mode);
}

/* Hand a device's learned tuner state to the store thread when it changed, at most every
 * save_interval_s (force: at detach and at exit); the store writes it and retries a failed
 * write itself. */
static void pub_save_tuner(hav_publisher *p, struct pub_dev *d, int force)
{
	uint64_t now = pub_mono();

	if (!d->tpend_ok || (d->tposted_ok && !memcmp(d->tpend, d->tposted, sizeof d->tpend)))
		return;
	if (!force && d->t_saved_ns &&
	    (double)(now - d->t_saved_ns) * 1e-9 < p->cfg.save_interval_s)
		return;
	d->t_saved_ns = now;
	int rc = hav_store_tuner(p->store, d->id, d->tpend, sizeof d->tpend,
				 p->cfg.save_interval_s);
	if (rc < 0) {
		if (rc != d->tpost_err)
			hav_warn("tuner state of %s not saved: %s (the store's table: retried every "
				 "%g s)", d->id, strerror(-rc), p->cfg.save_interval_s);
		d->tpost_err = rc;
		return;
	}
	d->tpost_err = 0;
	memcpy(d->tposted, d->tpend, sizeof d->tposted);
	d->tposted_ok = 1;
}

/* CMD_ASSIGN / CMD_RELEASE (passed hav_command_check): who holds a device from now. */
static void pub_take_assignment(hav_publisher *p, const havtune_Command *cmd)
{
	char dev[HAV_DEVICE_ID_ESCAPED_SIZE], op[HAV_DEVICE_ID_ESCAPED_SIZE];
	char by[HAV_DEVICE_ID_ESCAPED_SIZE];
	int rc;

	/* lengths, not errors: this size holds the escape of any ABI field */
	(void)hav_device_id_escape(dev, sizeof dev, cmd->device_id, sizeof cmd->device_id);
	(void)hav_device_id_escape(op, sizeof op, cmd->operator_id, sizeof cmd->operator_id);
	(void)hav_device_id_escape(by, sizeof by, cmd->sender, sizeof cmd->sender);
	/* the ids were checked by hav_command_check; the sessions check the operator again */
	if (cmd->kind == havtune_CMD_ASSIGN) {
		char gone[64], gone_e[HAV_DEVICE_ID_ESCAPED_SIZE];
		rc = hav_sessions_assign(p->sess, cmd->device_id, cmd->operator_id, gone,
					 sizeof gone);
		if (rc == -EINVAL)
			hav_warn("command: assign %s to \"%s\" (from \"%s\"): not "
				 HAV_OPERATOR_ID_RULE " (ignored)", dev, op, by);
		else if (rc < 0)
			hav_warn("command: assign %s to %s (from \"%s\"): %s (ignored)", dev, op, by,
				 rc == -ENOSPC ? "the table of assignments is full of measured "
						 "devices" : strerror(-rc));
		else
			hav_notice("device %s assigned to operator %s (from \"%s\")", dev, op, by);
		if (rc == 0 && gone[0]) {
			(void)hav_device_id_escape(gone_e, sizeof gone_e, gone, sizeof gone);
			hav_warn("command: the assignment of %s (never measured here) dropped to make "
				 "room for %s's", gone_e, dev);
		}
		return;
	}
	rc = hav_sessions_release(p->sess, cmd->device_id);
	if (rc < 0)
		hav_notice("command: release %s (from \"%s\"): it was not assigned", dev, by);
	else
		hav_notice("device %s released (from \"%s\"): its producer's operator, or nobody, "
			   "holds it", dev, by);
}

/* Every command havd applies is logged with its sender: the authenticated certificate subject
 * on a secured domain, the sending participant otherwise (docs/security.md). */
static void pub_log_sender(const hav_publisher *p, const havtune_Command *cmd,
			   const dds_sample_info_t *si)
{
	const char *kind = cmd->kind == havtune_CMD_RESET_EXPOSURE ? "reset-exposure"
			   : cmd->kind == havtune_CMD_SET_MODE ? "set mode"
			   : cmd->kind == havtune_CMD_SET_PRESSURE ? "set pressure"
			   : cmd->kind == havtune_CMD_ASSIGN ? "assign"
			   : cmd->kind == havtune_CMD_RELEASE ? "release"
			   : cmd->kind == havtune_CMD_ACK_ALERT ? "ack (havfleet's)" : "of another kind";
	int id_ok = !strcmp(cmd->device_id, "*") || hav_device_id_valid(cmd->device_id);
	char who[400], said[HAV_DEVICE_ID_ESCAPED_SIZE];

	hav_dds_sender(p->cmd_rd, si->publication_handle, who, sizeof who);
	/* the sender field as well (havweb's logged-in user, havctl's $USER): information, the
	 * participant above is what DDS Security vouches for */
	(void)hav_device_id_escape(said, sizeof said, cmd->sender, sizeof cmd->sender);
	hav_notice("command %s for %s from %s%s%s%s", kind,
		   id_ok ? cmd->device_id : "(a bad device id)", who,
		   cmd->sender[0] ? ", sender \"" : "", cmd->sender[0] ? said : "",
		   cmd->sender[0] ? "\"" : "");
}

static void pub_take_commands(hav_publisher *p)
{
	havtune_Command cmd;
	void *samples[1] = {&cmd};
	dds_sample_info_t si;
	char err[400];

	while (dds_take(p->cmd_rd, samples, &si, 1, 1) > 0) {
		if (!si.valid_data)
			continue;
		/* from any participant of the domain: checked first (command.h, tests/fuzz) */
		if (hav_command_check(&cmd, err, sizeof err) < 0) {
			pub_log_sender(p, &cmd, &si);
			hav_warn("%s", err);
			continue;
		}
		pub_log_sender(p, &cmd, &si);
		switch (cmd.kind) {
		case havtune_CMD_RESET_EXPOSURE:
			pub_reset_device(p, cmd.device_id);
			break;
		case havtune_CMD_SET_MODE:
			for (size_t i = 0; i < p->ndev; i++)
				if (pub_match(cmd.device_id, p->dev[i].id)) {
					struct pub_dev *d = &p->dev[i];
					int m = hav_config_mode_parse(cmd.mode);
					/* passive: the configured fixed pressure; manual: hold the
					 * pressure in force now (bumpless) until `set pressure` */
					double pa = m == HAV_ABS_PASSIVE ? p->cfg.pressure_pa
						    : d->pressure_pa;
					if (!pub_steer(p, d->id, m, pub_dev_clamp(p, d, pa)) ||
					    !d->has_tuner)
						snprintf(d->mode, sizeof d->mode, "%s", cmd.mode);
					d->dirty = 1;
				}
			hav_notice("mode of %s set to %s", cmd.device_id, cmd.mode);
			break;
		case havtune_CMD_SET_PRESSURE:
			for (size_t i = 0; i < p->ndev; i++)
				if (pub_match(cmd.device_id, p->dev[i].id)) {
					struct pub_dev *d = &p->dev[i];
					double pa = pub_dev_clamp(p, d, cmd.pressure_pa);
					if (pa != cmd.pressure_pa)
						hav_notice("pressure of %s: %g Pa is beyond its "
							   "actuator's %g..%g Pa: %g Pa", d->id,
							   cmd.pressure_pa, p->p_lo[d->is_sim ? 1 : 0],
							   p->p_hi[d->is_sim ? 1 : 0], pa);
					if (!pub_steer(p, d->id, HAV_ABS_MANUAL, pa) || !d->has_tuner) {
						d->pressure_pa = pa;
						snprintf(d->mode, sizeof d->mode, "manual");
					}
					d->dirty = 1;
				}
			hav_notice("pressure of %s set to %g Pa (manual, within the actuator's "
				   "limits)", cmd.device_id, cmd.pressure_pa);
			break;
		case havtune_CMD_ASSIGN:
		case havtune_CMD_RELEASE:
			pub_take_assignment(p, &cmd);
			break;
		case havtune_CMD_ACK_ALERT:
			break; /* havfleet's */
		}
	}
}

static void pub_bands(hav_publisher *p, const hav_result *r)
{
	havtune_Band bands[HAV_RESULT_BANDS];
	havtune_Spectrum sx;

	memset(&sx, 0, sizeof sx);
	memcpy(sx.device_id, r->device_id, sizeof sx.device_id);
	for (uint32_t i = 0; i < r->n_bands; i++) {
		bands[i].fc_hz = r->band_fc[i];
		bands[i].unweighted = r->band_u[i];
		bands[i].weighted = r->band_w[i];
	}
	sx.bands._buffer = bands;
	sx.bands._length = r->n_bands;
	sx.bands._maximum = r->n_bands;
	sx.bands._release = false;
	sx.f_op_hz = r->f_op_hz;
	dds_return_t wrc = dds_write(p->wr[HAV_T_SPECTRUM], &sx);
	if (wrc < 0)
		hav_warn("spectrum of %s: %s", r->device_id, dds_strretcode(wrc));
}

/* A span the sessions refused: said once per device and minute, never silently. */
static void pub_sessions_warn(const char *device_id, int e)
{
	static uint64_t last_ns;
	uint64_t now = pub_mono();

	if (now - last_ns < UINT64_C(60000000000))
		return;
	last_ns = now;
	hav_warn("operator sessions: a span of %s not counted to its holder: %s", device_id,
		 e == ENOSPC ? "the table of partials is full" : strerror(e));
}

static void pub_drain(hav_publisher *p)
{
	hav_result r;

	while (hav_engine_pop(p->e, &r)) {
		struct pub_dev *d;

		if (r.kind == HAV_RESULT_FINAL) {
			hav_sessions_idle(p->sess, r.device_id);
			/* a slot's tuner at detach: its state to the file now */
			if ((d = pub_dev_get(p, r.device_id)) && r.has_tuner) {
				memcpy(d->tpend, r.tstate, sizeof d->tpend);
				d->tpend_ok = 1;
				pub_save_tuner(p, d, 1);
			}
			atomic_fetch_add_explicit(&p->consumed, 1, memory_order_release);
			continue;
		}
		pub_exposure(p, &r);
		/* unchecked: -ENOSPC is the journal's to log and raise (HAV_JOURNAL_ALERT_FULL),
		 * and the id was checked at the attach (no -EINVAL) */
		hav_journal_put(p->j, r.device_id, p->today, &r.st, r.fs_hz);
		/* the absorber's mode of the span as its set-point names it (every name of
		 * pub_sp_mode is a partial mode) */
		int pmode = r.has_tuner ? hav_partial_mode_from_name(pub_sp_mode(r.abs_mode, r.sp.mode))
					: HAV_PMODE_NONE;
		hav_session_instr chain = {.calib_time_s = r.calib_time_s,
					   .calib_deviation_pct = r.calib_deviation_pct,
					   .mounting = r.mounting};
		memcpy(chain.sensor_model, r.sensor_model, sizeof chain.sensor_model);
		memcpy(chain.sensitivity_mv, r.sensitivity_mv, sizeof chain.sensitivity_mv);
		if (r.b.span_s > 0 &&
		    !hav_sessions_add(p->sess, r.device_id, r.operator_id, p->today, r.b.span_ahw,
				      r.b.span_s,
				      hav_trigger_test((enum hav_trigger)p->cfg.trigger, r.b.f_op_valid,
						       r.b.span_ahv, p->cfg.trigger_floor),
				      r.b.flags, pmode < 0 ? HAV_PMODE_NONE : (unsigned)pmode,
				      r.b.exposure.run_ahv, &chain))
			pub_sessions_warn(r.device_id, errno);
		if (r.n_bands)
			pub_bands(p, &r);
		if ((d = pub_dev_get(p, r.device_id))) {
			d->is_sim = r.is_sim ? (isfinite(r.f_op_true_hz) ? 2 : 1) : 0;
			d->f_op_hz = r.f_op_hz;
			d->f_op_true_hz = r.f_op_true_hz;
			if (r.n_bands)
				d->has_bands = 1;
			d->t_mag = r.b.xfer.valid ? r.b.xfer.mag : NAN;
			d->t_phase = r.b.xfer.valid ? r.b.xfer.phase_deg : NAN;
			d->t_coh = r.b.xfer.valid ? r.b.xfer.coh : NAN;
			d->has_tuner = (int)r.has_tuner;
			if (r.has_tuner) {
				snprintf(d->mode, sizeof d->mode, "%s",
					 pub_sp_mode(r.abs_mode, r.sp.mode));
				d->pressure_pa = r.sp.pressure_pa;
				d->f_i_hz = r.sp.target_f_i_hz;
				d->sp_f_op_hz = r.sp.f_op_hz;
				d->confidence = r.sp.confidence;
				d->sv.target_f_i_hz = r.sp.target_f_i_hz;
				d->sv.confidence = r.sp.confidence;
				if (r.sp.mode == HAV_TUNER_TRACKING && d->tracked_gen != r.gen) {
					d->tracked_gen = r.gen;
					hav_notice("%s: tuner tracking %.1f s into the stream (f_op "
						   "%.2f Hz, target f_I %.2f Hz, %.0f Pa)", d->id,
						   r.b.t_end_s, r.sp.f_op_hz, r.sp.target_f_i_hz,
						   r.sp.pressure_pa);
				}
				/* a new state or a pressure step goes out at once */
				if (strcmp(d->mode, d->last_pub_mode) ||
				    !(fabs(d->pressure_pa - d->last_pub_pa) < 10.0))
					d->dirty = 1;
				memcpy(d->tpend, r.tstate, sizeof d->tpend);
				d->tpend_ok = 1;
				pub_save_tuner(p, d, 0);
			}
			snprintf(d->sv.device_id, sizeof d->sv.device_id, "%s", d->id);
			snprintf(d->sv.mode, sizeof d->sv.mode, "%s", d->mode);
			memcpy(d->sv.ahw, r.b.exposure.ahw, sizeof d->sv.ahw);
			d->sv.ahv = r.b.exposure.ahv;
			d->sv.run_ahv = r.b.exposure.run_ahv;
			d->sv.a8 = d->a8;
			d->sv.points = hav_points(d->a8);
			d->sv.exposure_time_s = r.b.exposure.included_s;
			d->sv.flags = r.b.flags;
			d->sv.is_sim = r.is_sim;
			d->sv.pressure_pa = d->pressure_pa;
			d->sv.f_op_hz = r.f_op_hz;
			d->sv.t_update_ns = r.t_done_ns;
			pub_state_put(p, d);
			d->ahv = r.b.exposure.ahv;
			d->a8 = hav_a8_from_energy(r.b.exposure.energy);
		}
		if (d && (d->dirty ||
		    r.t_done_ns - d->last_slow_ns > UINT64_C(1000000000))) {
			d->last_slow_ns = r.t_done_ns;
			pub_slow(p, d);
		}
		atomic_fetch_add_explicit(&p->consumed, 1, memory_order_release);
	}
}

/* A state alert raised or cleared goes out at once, not at the next status interval. */
static int pub_status_state_changed(hav_publisher *p)
{
	uint32_t alerts;
	char text[128];

	pub_status_state(p, &alerts, text, sizeof text);
	return alerts != p->alerts_sent;
}

/* `make run` / --live: one line per device per second. */
static void pub_live(hav_publisher *p)
{
	double up = (double)(pub_mono() - p->t_start_ns) * 1e-9;

	for (size_t i = 0; i < p->ndev; i++) {
		const struct pub_dev *d = &p->dev[i];
		printf("[%6.0f s] %-12s %-11s f_op %6.1f Hz (true %5.1f)  f_I %6.1f Hz  p %7.0f Pa  "
		       "%-8s  a_hv %6.2f m/s^2  A(8) %6.3f m/s^2\n", up, d->id,
		       d->is_sim == 2 ? "sim:twin" : d->is_sim ? "sim:builtin" : "stream",
		       d->f_op_hz, d->f_op_true_hz, d->f_i_hz, d->pressure_pa, d->mode, d->ahv, d->a8);
	}
	/* unchecked: the --live lines are for a terminal watching; one gone (SIGPIPE is
	 * ignored) must not stop the daemon */
	fflush(stdout);
}

static void *pub_main(void *arg)
{
	hav_publisher *p = arg;
	struct pollfd pfd = {.fd = p->e->wake_fd, .events = POLLIN};
	uint64_t last_flush = pub_mono(), last_status = 0, last_day = 0, last_live = 0, now, v;
	int changed;

	pub_status(p);
	atomic_store_explicit(&p->ready, 1, memory_order_release);
	while (!atomic_load_explicit(&p->stop, memory_order_acquire)) {
		poll(&pfd, 1, 20); /* unchecked: woken, timed out or failed, the pass is the same */
		if (read(p->e->wake_fd, &v, sizeof v) < 0) {
			/* unchecked: EAGAIN when the poll timed out; the ring, not the count,
			 * says what there is to drain */
		}
		pub_drain(p);
		pub_take_commands(p);
		for (size_t i = 0; i < p->ndev; i++)
			if (p->dev[i].dirty)
				pub_slow(p, &p->dev[i]);
		now = pub_mono();
		pub_partials(p, now, 0);
		if (now - last_day > UINT64_C(1000000000)) {
			int32_t d = hav_journal_day((int64_t)time(NULL), p->cfg.rollover_min);
			last_day = now;
			if (d != p->today) {
				hav_notice("day rollover %d -> %d: today's dose starts at zero",
					   (int)p->today, (int)d);
				p->today = d;
				pub_reset_device(p, "*");
				pub_rollover_partials(p);
			}
		}
		if ((double)(now - last_flush) * 1e-9 >= p->cfg.flush_interval_s) {
			last_flush = now;
			pub_store_kick(p);
		}
		if (p->cfg.live && now - last_live >= UINT64_C(1000000000)) {
			last_live = now;
			pub_live(p);
		}
		pthread_mutex_lock(&p->in->lock);
		changed = p->in->changed;
		pthread_mutex_unlock(&p->in->lock);
		changed |= pub_status_state_changed(p);
		if (changed || (double)(now - last_status) * 1e-9 >= p->cfg.status_interval_s) {
			last_status = now;
			pub_status(p);
		}
	}
	pub_drain(p);
	pub_status(p);
	pub_partials(p, pub_mono(), 1);
	for (size_t i = 0; i < p->ndev; i++)
		pub_save_tuner(p, &p->dev[i], 1);
	/* written by the store's last round (hav_publisher_stop); hav_journal_close makes the
	 * journal's last attempt and says what is lost */
	pub_store_kick(p);
	return NULL;
}

int hav_publisher_start(hav_publisher *p)
{
	pthread_attr_t attr;
	struct sched_param sp = {.sched_priority = p->cfg.rt_priority - 1};
	int rc;

	if (!(p->store = hav_store_start(p->j, p->cfg.state_dir)))
		return -errno;
	/* Just below the RT thread when permitted: a prompt hand-off to DDS keeps the
	 * sample-to-subscriber latency down; DDS calls stay off the RT thread itself. */
	/* unchecked: as in hav_engine_start (values checked by the config) */
	pthread_attr_init(&attr);
	if (sp.sched_priority > 0) {
		pthread_attr_setinheritsched(&attr, PTHREAD_EXPLICIT_SCHED);
		pthread_attr_setschedpolicy(&attr, SCHED_FIFO);
		pthread_attr_setschedparam(&attr, &sp);
	}
	rc = pthread_create(&p->th, &attr, pub_main, p);
	if (rc == EPERM) {
		pthread_attr_setinheritsched(&attr, PTHREAD_INHERIT_SCHED);
		rc = pthread_create(&p->th, &attr, pub_main, p);
	}
	pthread_attr_destroy(&attr);
	if (rc) {
		hav_store_stop(p->store);
		p->store = NULL;
	}
	return -rc;
}

int hav_publisher_ready(hav_publisher *p)
{
	return atomic_load_explicit(&p->ready, memory_order_acquire);
}

void hav_publisher_stop(hav_publisher *p)
{
	atomic_store_explicit(&p->stop, 1, memory_order_release);
	pthread_join(p->th, NULL); /* fails only for a thread never started or detached */
	/* what the publisher handed over last (the exit's tuner states and sessions image)
	 * written, the journal flushed */
	hav_store_stop(p->store);
	p->store = NULL;
}

int hav_publisher_tuner_state(hav_publisher *p, const char *device_id, void *blob, size_t cap,
			      size_t *len)
{
	return p ? hav_store_tuner_peek(p->store, device_id, blob, cap, len) : -ENOENT;
}

uint64_t hav_publisher_consumed(const hav_publisher *p)
{
	return atomic_load_explicit(&p->consumed, memory_order_acquire);
}

void hav_publisher_destroy(hav_publisher *p)
{
	if (!p)
		return;
	hav_state_close(p->state);
	hav_sessions_close(p->sess);
	/* unchecked: at the end; a failed delete leaves only what the process exit takes */
	dds_delete(p->pp);
	free(p);
}
