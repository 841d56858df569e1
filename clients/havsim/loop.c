// SPDX-License-Identifier: MIT
// havsim run and score: the drill, the twin and a tuner in closed loop.
#include "havsim.h"

/* ---- run and score: the drill, the twin and a tuner in closed loop ---------------------- */

const char *const sim_tuner_name[TUNER_N] = { "off", "passive", "stiff", "adaptive",
						 "oracle", "planned", "planned-wh" };
/*
 * A tuner for `havsim run`: called once per 10 ms block before the twin runs it, with the
 * previous block's twin outputs (sensed accelerations, as a controller would see them) and
 * the drill's true smoothed f_op (for an oracle); returns the pressure command, Pa, or NAN
 * to keep the last one. The nominal twin parameters (what a controller may know) are in the
 * scenario; the twin itself runs on the perturbed "true" set.
 */
typedef struct run_tuner {
	void *ctx;
	double (*step)(void *ctx, const hav_twin_out *prev, size_t nprev, double fs_hz,
		       double t_s, double f_true_hz);
} run_tuner;


static double drift_at(const struct truth *tr, double t_s)
{
	return tr->drift > 0.0 ? 1.0 + tr->drift * sin(2.0 * M_PI * t_s / tr->drift_period_s) : 1.0;
}

/* Stiffness of the true plant at f for an effective pressure, N/m (what the twin uses). */
static double true_k(const struct truth *tr, double pa, double ks, double f)
{
	return hav_plant_stiffness_at(&tr->tp.plant, f) * hav_actuator_ratio(&tr->tp.actuator, pa) *
	       ks;
}

/* |T(f)| of the true plant at stiffness k, with the twin's own damping evaluation at its port
 * velocity amplitude v2 (so the actual and the reference are computed alike) */
static double true_t_k(const struct truth *tr, double k, double f, double v2)
{
	hav_plant_coeffs c = { tr->m.meq1, tr->m.meq3, k, 0.0, 0.0 };
	if (hav_plant_damping_given(&tr->tp.plant)) {
		c.c1 = tr->tp.plant.c1;
		c.c3 = tr->tp.plant.c3;
	} else {
		hav_plant_damping d;
		if (hav_plant_damping_at(&tr->tp.plant, k, f, v2, &d) != 0)
			return NAN;
		c.c1 = d.c1;
		c.c3 = d.c3;
	}
	return cabs(hav_plant_transmissibility(&c, f));
}

double sim_true_t(const struct truth *tr, double pa, double ks, double f, double v2)
{
	return true_t_k(tr, true_k(tr, pa, ks, f), f, v2);
}

/* |T(f)| of the true plant at a stiffness ratio r of the actuator's tuning branch */
struct oracle_q {
	const struct truth *tr;
	double f, ks, v2;
};

static double oracle_t_at(const void *ctx, double r)
{
	const struct oracle_q *q = ctx;
	return true_t_k(q->tr, hav_plant_stiffness_at(&q->tr->tp.plant, q->f) * r * q->ks, q->f,
			q->v2);
}

/* The tuning-branch pressure (0..knee) with the least |T(f)| of the true plant (at the
 * twin's port velocity v2): hav_plant_minimise over the stiffness ratio (the minimum is
 * broad: 24 grid cells). */
double sim_oracle_pressure(const struct truth *tr, double f, double ks, double v2)
{
	const hav_actuator_params *a = &tr->tp.actuator;
	struct oracle_q q = { tr, f, ks, v2 };
	double t, r = 1.0;
	if (hav_plant_minimise(oracle_t_at, &q, a->soft_ratio, 1.0, 24, &t, &r) != 0)
		r = 1.0;
	return hav_actuator_pressure_for_ratio(a, r);
}

/* A perfect supervisor: it knows the true plant and f_op, so it switches the absorber on
 * exactly when the tuned state transmits less than the stiff one at f_op (with 0.5 dB of
 * hysteresis); the nominal tuner has to keep a margin instead (on_ratio 1.15 f_MT).
 * *on carries the hysteresis. Returns the pressure to hold. The damping is evaluated at
 * v2 (the twin's port velocity amplitude). */
static double oracle_decide(const struct truth *tr, double f, double ks, double v2, int *on,
			    double *t_floor)
{
	if (!(f > 1.0)) {
		*on = 0;
		return tr->tp.actuator.off;
	}
	double p = sim_oracle_pressure(tr, f, ks, v2);
	double t_on = true_t_k(tr, true_k(tr, p, ks, f), f, v2);
	double t_off = true_t_k(tr, true_k(tr, tr->tp.actuator.off, ks, f), f, v2);
	if (t_floor) /* the least |T(f)| any pressure gives (quasi-static) */
		*t_floor = fmin(t_on, t_off);
	*on = t_on < t_off * (*on ? 1.0 : 0.944);
	return *on ? p : tr->tp.actuator.off;
}

static double tuner_hold(void *ctx, const hav_twin_out *prev, size_t nprev, double fs_hz,
			 double t_s, double f_true_hz)
{
	(void)prev;
	(void)nprev;
	(void)fs_hz;
	(void)t_s;
	(void)f_true_hz;
	return *(const double *)ctx;
}

struct oracle {
	const struct truth *tr;
	const hav_twin *twin;
	int on;
};

/* The oracle knows the true plant, the drift and f_op: it commands the pressure with the true
 * plant's least |T(f_op)| (or the stiff state where that transmits less); like the adaptive
 * tuner it steps the command and leaves the pneumatic lag alone. */
static double tuner_oracle(void *ctx, const hav_twin_out *prev, size_t nprev, double fs_hz,
			   double t_s, double f_true_hz)
{
	(void)prev;
	(void)nprev;
	(void)fs_hz;
	struct oracle *o = ctx;
	const hav_actuator_params *a = &o->tr->tp.actuator;
	hav_twin_state st;
	hav_twin_state_get(o->twin, &st);
	double p = oracle_decide(o->tr, f_true_hz, drift_at(o->tr, t_s), st.v2_amp, &o->on,
				   NULL);
	return o->on ? fmin(fmax(p, a->p_min), a->knee) : p;
}

/* The lag-aware oracle: the commands planned for the run (plan.c), block by block. */
static double tuner_planned(void *ctx, const hav_twin_out *prev, size_t nprev, double fs_hz,
			    double t_s, double f_true_hz)
{
	(void)prev;
	(void)nprev;
	(void)fs_hz;
	(void)f_true_hz;
	const struct sim_plan *pl = ctx;
	double i = floor(t_s / BLOCK_S + 0.5);
	return pl && i >= 0.0 && i < (double)pl->n ? pl->cmd[(size_t)i] : NAN;
}

/* The adaptive tuner in closed loop: the real tracker and transmissibility estimator fed from
 * the twin's sensed body and handle working axes, then dsp/tuner, once per block; or, with
 * --tuner-span, as havd runs it: the twin's six channels through havd's pipeline and the
 * tuner once per completed span (dsp/pipeline.h hav_pipeline_tuner_input). */
struct adaptive {
	hav_tracker *tr;
	hav_xfer *x;
	hav_pipeline *pl;         /* --tuner-span: havd's cadence (then no tr, x) */
	hav_pipeline_block pb[2]; /* the spans one block completes (spans >= a block: <= 1) */
	int spans;                /* spans the tuner has run on */
	double t_center, delay;   /* hav_pipeline_tuner_input's state, the estimator's delay */
	hav_tuner *tu;
	const hav_twin *twin;
	float *frames;
	size_t cap;
	int axis;
	uint64_t fed;
	double t_prev;
	hav_tuner_setpoint sp;
	double coh, tmag; /* last coherence and |T|, for the trace */
};

/* havd's cadence: the block through the pipeline, the tuner on each span it completes, the
 * pressure its sensor reads at the block's end (havd: the chunk's); the last set-point holds
 * between spans, and before the first the twin keeps its own command (havd commands its twin
 * only from a span) */
static double tuner_spans(struct adaptive *ad, const hav_twin_out *prev, size_t nprev)
{
	if (!prev || !nprev)
		return ad->spans ? ad->sp.pressure_pa : NAN;
	size_t n = nprev < ad->cap ? nprev : ad->cap;
	for (size_t i = 0; i < n; i++)
		memcpy(ad->frames + HAV_CH_COUNT * i, prev[i].accel, sizeof prev[i].accel);
	size_t nb = hav_pipeline_execute(ad->pl, ad->frames, n, ad->pb,
					 sizeof ad->pb / sizeof *ad->pb);
	hav_twin_state st;
	hav_twin_state_get(ad->twin, &st);
	for (size_t k = 0; k < nb; k++) {
		hav_tuner_input in;
		hav_pipeline_tuner_input(&ad->pb[k], &ad->t_center, ad->delay, st.pressure_pa, &in);
		hav_tuner_execute(ad->tu, &in, &ad->sp);
		if (ad->sp.restart_estimate)
			hav_pipeline_restart_xfer(ad->pl);
		ad->coh = ad->pb[k].xfer.coh;
		ad->tmag = ad->pb[k].xfer.valid ? ad->pb[k].xfer.mag : NAN;
		ad->spans++;
	}
	return ad->spans ? ad->sp.pressure_pa : NAN;
}

static double tuner_adaptive(void *ctx, const hav_twin_out *prev, size_t nprev, double fs_hz,
			     double t_s, double f_true_hz)
{
	(void)f_true_hz;
	struct adaptive *ad = ctx;
	if (ad->pl)
		return tuner_spans(ad, prev, nprev);
	if (prev && nprev) {
		size_t n = nprev < ad->cap ? nprev : ad->cap;
		for (size_t i = 0; i < n; i++)
			memcpy(ad->frames + HAV_CH_COUNT * i, prev[i].accel, sizeof prev[i].accel);
		hav_tracker_execute(ad->tr, ad->frames + HAV_CH_BODY_X + ad->axis, n, NULL, 0);
		hav_tracker_estimate e;
		hav_tracker_last(ad->tr, &e);
		hav_xfer_set_frequency(ad->x, e.valid ? e.f_hz : NAN);
		hav_xfer_execute(ad->x, ad->frames + HAV_CH_BODY_X + ad->axis,
				 ad->frames + HAV_CH_X + ad->axis, n);
		ad->fed += n;
	}
	hav_tracker_estimate e;
	hav_tracker_last(ad->tr, &e);
	hav_xfer_point pt;
	hav_xfer_get(ad->x, 1, &pt);
	hav_twin_state st;
	hav_twin_state_get(ad->twin, &st);
	hav_tuner_input in = {
		.dt_s = t_s > ad->t_prev ? t_s - ad->t_prev : BLOCK_S,
		.f_op_hz = e.f_hz,
		.f_valid = e.valid,
		.f_age_s = (double)ad->fed / fs_hz - e.t_center_s,
		.t_f_hz = pt.f_hz,
		.t_re = pt.re,
		.t_im = pt.im,
		.t_coh = pt.coh,
		.t_valid = pt.valid,
		.t_delay_s = hav_xfer_delay_s(ad->x),
		.pressure_pa = st.pressure_pa, /* the actuator's pressure sensor */
		.faults = 0,
	};
	ad->t_prev = t_s;
	hav_tuner_execute(ad->tu, &in, &ad->sp);
	if (ad->sp.restart_estimate)
		hav_xfer_reset(ad->x); /* its frequency is set again with the next block */
	ad->coh = pt.coh;
	ad->tmag = pt.valid ? hypot(pt.re, pt.im) : NAN;
	return ad->sp.pressure_pa;
}

static void adaptive_free(struct adaptive *ad)
{
	hav_tuner_destroy(ad->tu);
	hav_pipeline_destroy(ad->pl);
	hav_xfer_destroy(ad->x);
	hav_tracker_destroy(ad->tr);
	free(ad->frames);
}

static int adaptive_init(struct adaptive *ad, const hav_scenario *s, const hav_twin *twin)
{
	memset(ad, 0, sizeof *ad);
	ad->twin = twin;
	ad->axis = s->twin.working_axis;
	ad->cap = (size_t)ceil(s->fs_hz * BLOCK_S) + 1;
	ad->frames = malloc(HAV_CH_COUNT * ad->cap * sizeof *ad->frames);
	hav_tuner_params tp;
	hav_tuner_params_default(&tp, &s->twin.plant, &s->twin.actuator);
	tp.detune = sim_detune;
	if (sim_valve_band >= 0.0)
		tp.deadband_lf = sim_valve_band;
	if (sim_valve_hold >= 0.0)
		tp.deadband_hold_s = sim_valve_hold;
	ad->tu = hav_tuner_create(&tp);
	/* the set-point before the first call (as havd's before its first span) */
	ad->sp.pressure_pa = tp.actuator.off;
	ad->sp.f_op_hz = ad->sp.target_f_i_hz = NAN;
	if (sim_tuner_span > 0.0) {
		/* havd's pipeline: every channel, range unknown (the twin's sensor does not
		 * clip), tracking; the tuner's input from its spans */
		hav_pipeline_config pc;
		hav_pipeline_config_default(&pc, s->fs_hz);
		pc.span_s = sim_tuner_span;
		pc.track = 1;
		pc.working_axis = ad->axis;
		ad->pl = hav_pipeline_create(&pc);
		ad->delay = hav_pipeline_xfer_delay_s(ad->pl); /* NaN without one */
	} else {
		hav_tracker_config tc;
		hav_tracker_config_default(&tc, s->fs_hz);
		tc.stride = HAV_CH_COUNT;
		/* havd's estimator; the fundamental only (each harmonic's estimate is its own) */
		hav_xfer_config xc;
		hav_pipeline_xfer_config(&xc, s->fs_hz);
		xc.n_harm = 1;
		ad->tr = hav_tracker_create(&tc);
		ad->x = hav_xfer_create(&xc);
	}
	if (!ad->frames || !ad->tu || (sim_tuner_span > 0.0 ? !ad->pl : !ad->tr || !ad->x)) {
		adaptive_free(ad);
		return -1;
	}
	return 0;
}


/* The `off` reference, a rigid handle: the handle moves with the body (|T| = 1); its sensors
 * keep their own noise. */
static void rigid_handle(hav_twin_out *o, size_t n)
{
	for (size_t i = 0; i < n; i++)
		for (int a = 0; a < 3; a++) {
			float noise = o[i].accel[HAV_CH_X + a] - o[i].accel_true[HAV_CH_X + a];
			o[i].accel_true[HAV_CH_X + a] = o[i].accel_true[HAV_CH_BODY_X + a];
			o[i].accel[HAV_CH_X + a] = o[i].accel_true[HAV_CH_X + a] + noise;
		}
}


/*
 * Run a scenario's drill through the true twin with one tuner. `t0_s` offsets the times in
 * the records (segments of a sweep). The drift is applied to the twin's stiffness.
 */
int sim_simulate(const hav_scenario *s, const struct truth *tr, enum tuner tuner,
		    double p_fixed, double t0_s, double score_from_s, struct sim_result *res,
		    block_hook hook, void *u)
{
	hav_twin_params tw = tr->tp;
	tw.pressure_pa = tuner == TUNER_PASSIVE ? p_fixed
			 : tuner == TUNER_OFF   ? 0.0
						: tr->tp.actuator.off;
	tw.excitation_hz = s->drill.f_op_hz;
	hav_drill *drill = hav_drill_create(&s->drill);
	hav_twin *twin = hav_twin_create(&tw);
	hav_wh_filter *wh = hav_wh_filter_create(s->fs_hz), *whb = hav_wh_filter_create(s->fs_hz);
	size_t blk = (size_t)fmax(1.0, round(s->fs_hz * BLOCK_S));
	double *acc = malloc(3 * blk * sizeof *acc), *finst = malloc(blk * sizeof *finst);
	double *fsm = malloc(blk * sizeof *fsm), *hw = malloc(blk * sizeof *hw);
	double *bw = malloc(blk * sizeof *bw);
	hav_twin_out *o = malloc(blk * sizeof *o);
	struct adaptive ad;
	int have_ad = 0, rc = -1;
	FILE *trace = NULL;
	struct oracle orc = { tr, twin, 0 };
	run_tuner tun = { &p_fixed, tuner_hold };
	if (!drill || !twin || !wh || !whb || !acc || !finst || !fsm || !hw || !bw || !o)
		goto done;
	if (tuner == TUNER_ADAPTIVE) {
		if (adaptive_init(&ad, s, twin) != 0)
			goto done;
		have_ad = 1;
		if (tr->state && tr->state->have &&
		    hav_tuner_state_load(ad.tu, tr->state->blob, sizeof tr->state->blob) < 0)
			goto done;
		tun = (run_tuner){ &ad, tuner_adaptive };
	} else if (tuner == TUNER_ORACLE) {
		tun = (run_tuner){ &orc, tuner_oracle };
	} else if (tuner == TUNER_PLANNED || tuner == TUNER_PLANNED_WH) {
		if (!tr->plan)
			goto done;
		tun = (run_tuner){ (void *)tr->plan, tuner_planned };
	}
	size_t total = (size_t)llround(s->duration_s * s->fs_hz), done = 0, nprev = 0;
	int ref_on = 0;
	/* HAVSIM_TRACE=FILE: per-block CSV of the adaptive run (t, f_true, f_used, mode, command,
	 * effective and oracle pressure, penalty, target f_I, coherence, |T|, damp_scale, Wh
	 * handle/body, the Wh handle and body sums of squares of the block, the tuner's name;
	 * with HAVSIM_TRACE_ALL also the other tuners' runs), for tuning */
	if (getenv("HAVSIM_TRACE") && (tuner == TUNER_ADAPTIVE || getenv("HAVSIM_TRACE_ALL")))
		trace = fopen(getenv("HAVSIM_TRACE"), "a");
	const hav_drill_profile *dp = &s->drill;
	double pass_from = dp->ramp_s > 0.0 || dp->collar_s > 0.0 ? dp->idle_s : INFINITY;
	double pass_to = dp->idle_s + dp->ramp_s + dp->collar_s + dp->collar_end_s;
	while (done < total) {
		size_t n = total - done < blk ? total - done : blk;
		double t = (double)done / s->fs_hz, ks = drift_at(tr, t0_s + t);
		hav_drill_execute(drill, acc, finst, fsm, n);
		/* structural damping beta k / w at the drill's current frequency (idle: f_I) */
		hav_twin_set_excitation_hz(twin, fsm[0] > 1.0 ? fsm[0] : 0.0);
		hav_twin_set_stiffness_scale(twin, ks);
		double cmd = tun.step(tun.ctx, nprev ? o : NULL, nprev, s->fs_hz, t, fsm[0]);
		if (!isnan(cmd))
			hav_twin_set_pressure(twin, cmd);
		hav_twin_execute(twin, acc, o, n);
		if (tuner == TUNER_OFF)
			rigid_handle(o, n);
		nprev = n;
		hav_twin_state st;
		hav_twin_state_get(twin, &st);
		if (hook) {
			double fi = 0.0;
			for (size_t i = 0; i < n; i++)
				fi += finst[i];
			if (hook(u, o, n, t, fsm[0], fi / (double)n, &st) != 0)
				goto done;
		}
		if (res) {
			double f = fsm[n / 2];
			int scored = t >= score_from_s;
			for (size_t i = 0; i < n; i++) {
				hw[i] = o[i].accel_true[tr->tp.working_axis];
				bw[i] = o[i].accel_true[HAV_CH_BODY_X + tr->tp.working_axis];
			}
			hav_wh_filter_execute_d(wh, hw, hw, n);
			hav_wh_filter_execute_d(whb, bw, bw, n);
			double sh = 0.0, sb = 0.0;
			for (size_t i = 0; i < n; i++) {
				sh += hw[i] * hw[i];
				sb += bw[i] * bw[i];
			}
			if (scored) {
				res->wh_ss += sh;
				res->wh_n += (double)n;
			}
			if (res->n == res->cap) {
				size_t nc = res->cap ? 2 * res->cap : 4096;
				struct blockrec *nb = realloc(res->b, nc * sizeof *nb);
				if (!nb)
					goto done;
				res->b = nb;
				res->cap = nc;
			}
			struct blockrec *r = &res->b[res->n++];
			r->t_s = t0_s + t;
			r->f_true = f;
			r->cmd = st.command_pa;
			r->scored = scored;
			r->steady = t >= 0.5 * s->duration_s;
			r->pass = t >= pass_from && t < pass_to;
			r->t0_s = t0_s;
			r->ks = ks;
			r->v2 = st.v2_amp;
			r->wh_h = sh;
			r->wh_b = sb;
			r->mode = have_ad ? ad.sp.mode : -1;
			r->f_used = have_ad ? ad.sp.f_op_hz : NAN;
			r->pen_db = r->t_db = r->floor_db = NAN;
			double pr = NAN;
			if (f > 1.0) {
				double ta = tuner == TUNER_OFF ? 1.0 : true_t_k(tr, st.k, f, st.v2_amp);
				double tfl = NAN;
				pr = oracle_decide(tr, f, ks, st.v2_amp, &ref_on, &tfl);
				r->floor_db = 20.0 * log10(tfl);
				double tref = true_t_k(tr, true_k(tr, pr, ks, f), f, st.v2_amp);
				r->t_db = 20.0 * log10(ta);
				r->pen_db = 20.0 * log10(ta / tref);
			} else {
				ref_on = 0;
			}
			if (trace) {
				hav_tuner_stats ts = { 0 };
				ts.damp_scale = NAN;
				if (have_ad)
					hav_tuner_stats_get(ad.tu, &ts);
				fprintf(trace,
					"%.2f,%.3f,%.3f,%d,%.1f,%.1f,%.1f,%.3f,%.3f,%.3f,%.3f,%.4f,%.4f,"
					"%.6g,%.6g,%s\n",
					r->t_s, f, r->f_used, r->mode, r->cmd, st.pressure_pa, pr,
					r->pen_db, have_ad ? ad.sp.target_f_i_hz : NAN,
					have_ad ? ad.coh : NAN, have_ad ? ad.tmag : NAN, ts.damp_scale,
					sb > 0.0 ? sqrt(sh / sb) : NAN, sh, sb, sim_tuner_name[tuner]);
			}
		}
		done += n;
	}
	if (res)
		hav_twin_state_get(twin, &res->last);
	if (have_ad && tr->state)
		tr->state->have = hav_tuner_state_save(ad.tu, tr->state->blob,
						       sizeof tr->state->blob) > 0;
	rc = 0;
done:
	if (trace)
		fclose(trace); /* unchecked: $HAVSIM_TRACE is a debugging aid */
	if (have_ad)
		adaptive_free(&ad);
	free(o);
	free(bw);
	free(hw);
	free(fsm);
	free(finst);
	free(acc);
	hav_wh_filter_destroy(whb);
	hav_wh_filter_destroy(wh);
	hav_twin_destroy(twin);
	hav_drill_destroy(drill);
	return rc;
}


int sim_truth_make(const hav_scenario *s, struct truth *tr, double drift, double period)
{
	memset(tr, 0, sizeof *tr);
	if (hav_twin_params_perturb(&s->twin, s->seed, s->perturb, &tr->tp) != 0)
		return -1;
	if (hav_plant_masses_get(&tr->tp.plant, &tr->m) != 0)
		return -1;
	tr->drift = drift;
	tr->drift_period_s = period > 0.0 ? period : s->duration_s;
	return 0;
}

/* score's passive tuner: the best fixed pressure for the scenario's f_op on the true plant
 * (a passive absorber commissioned on this very tool), or [run] pressure when given. */
double sim_passive_pressure(const hav_scenario *s, const struct truth *tr)
{
	if (!isnan(s->pressure_pa))
		return s->pressure_pa;
	return sim_oracle_pressure(tr, s->drill.f_op_hz, 1.0, 0.0);
}

int sim_parse_tuner(const char *v, enum tuner *t)
{
	for (int i = 0; i < TUNER_N; i++)
		if (!strcmp(v, sim_tuner_name[i])) {
			*t = (enum tuner)i;
			return 0;
		}
	return -1;
}

int sim_load_scenario(const char *scen, const char *argv0, hav_scenario *s, char *err)
{
	char path[1024];
	if (hav_scenario_resolve(scen, argv0, path, sizeof path) != 0) {
		snprintf(err, ERRLEN, "--scenario: unknown scenario \"%s\" (no such name in "
				      "scenarios/ and no such file)", scen);
		return -EINVAL;
	}
	hav_scenario_default(s);
	return hav_scenario_load(path, s, err, ERRLEN) != 0 ? -EINVAL : 0;
}

