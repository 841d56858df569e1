// SPDX-License-Identifier: MIT
// Tests of the adaptive isolation-frequency tuner (issue 5): supervisor, learning, limits, blob.
#include <complex.h>
#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <criterion/criterion.h>

#include "actuator.h"
#include "support/alloc_count.h"
#include "support/check.h"
#include "support/crc32ref.h"
#include "plant.h"
#include "tuner.h"
#include "tuner_supervisor.h"

#define DT 0.01    /* one call per 10 ms block, as havsim and havd call it */
#define AMP 0.5e-3 /* base displacement amplitude for the modelled damping, m */

/* The nominal plant of these tests: the thesis design with k = 210 kN/m (f_I 38 -> 29 Hz on
 * the softening branch of the default actuator; least_t_detune uses the scenarios' 168 kN/m). */
static void nominal(hav_plant_params *pl, hav_actuator_params *ac)
{
	hav_plant_params_default(pl);
	pl->stiffness = 210e3;
	hav_actuator_params_default(ac);
}

/* A tuner on the nominal plant with detune = 1, the valve-wear dead band band_lf (log
 * frequency) and its hold hold_s (s) */
static hav_tuner *make_band(double band_lf, double hold_s)
{
	hav_plant_params pl;
	hav_actuator_params ac;
	nominal(&pl, &ac);
	hav_tuner_params p;
	hav_tuner_params_default(&p, &pl, &ac);
	p.detune = 1.0;
	p.deadband_lf = band_lf;
	p.deadband_hold_s = hold_s;
	hav_tuner *t = hav_tuner_create(&p);
	cr_assert_not_null(t);
	return t;
}

/* The mechanism tests pin detune = 1 (the undamped f_I on f_op, which the plant model gives
 * in closed form); least_t_detune tests the default, the least |T(f_op)|. They pin
 * deadband_lf = 0 too, so that their tolerances (0.5 % in f_I) measure the learning, not the
 * valve-wear dead band (up to 1.5 % by design); valve_dead_band tests the default band,
 * valve_hold its hold. */
static hav_tuner *make(void)
{
	return make_band(0.0, 1.0);
}

/* A "true" plant the tuner is not told: stiffness, knee and softening depth scaled. The
 * effective pressure follows the command with the true lag; T is the plant's own at f. */
typedef struct truth {
	hav_plant_params pl;
	hav_actuator_params ac;
	double p_eff;
	double amp; /* base displacement amplitude of its modelled damping, m */
} truth;

static void truth_init(truth *tr, double k_scale, double knee_scale, double soft_scale)
{
	nominal(&tr->pl, &tr->ac);
	tr->pl.stiffness *= k_scale;
	tr->ac.knee *= knee_scale;
	tr->ac.soft_ratio = fmin(1.0, tr->ac.soft_ratio * soft_scale);
	tr->p_eff = tr->ac.off;
	tr->amp = AMP;
}

/* make() and a nominal truth starting stiff; *ac (may be NULL) the nominal actuator */
static hav_tuner *make_with_truth(truth *tr, hav_actuator_params *ac)
{
	truth_init(tr, 1.0, 1.0, 1.0);
	if (ac)
		*ac = tr->ac;
	return make();
}

static int mode_on(int mode)
{
	return mode == HAV_TUNER_TRACKING || mode == HAV_TUNER_HOLD;
}

static double complex truth_t(const truth *tr, double f)
{
	hav_plant_coeffs c;
	hav_plant_coeffs_at(&tr->pl, hav_actuator_ratio(&tr->ac, tr->p_eff), f, tr->amp, &c);
	return hav_plant_transmissibility(&c, f);
}

/* true undamped f_I at a pressure, Hz */
static double truth_fi(const truth *tr, double pa)
{
	return hav_plant_f_i_model(&tr->pl, hav_actuator_ratio(&tr->ac, pa));
}

/* one closed-loop block: the tuner sees f, T at the present effective pressure (delay 0) and
 * coherence coh; then the actuator moves */
static void step(hav_tuner *t, truth *tr, double f, double coh, hav_tuner_setpoint *sp)
{
	double complex tt = truth_t(tr, f);
	hav_tuner_input in = {
		.dt_s = DT, .f_op_hz = f, .f_valid = 1, .f_age_s = 0.0, .t_f_hz = f,
		.t_re = creal(tt), .t_im = cimag(tt), .t_coh = coh, .t_valid = 1,
		.t_delay_s = 0.0, .pressure_pa = tr->p_eff, .faults = 0,
	};
	cr_assert_eq(hav_tuner_execute(t, &in, sp), 0);
	tr->p_eff += (sp->pressure_pa - tr->p_eff) * -expm1(-DT / tr->ac.tau);
}

static void run(hav_tuner *t, truth *tr, double f, double coh, double seconds,
		hav_tuner_setpoint *sp)
{
	for (int i = 0; i < (int)lround(seconds / DT); i++)
		step(t, tr, f, coh, sp);
}

static hav_tuner_input invalid_input(void)
{
	hav_tuner_input in = { .dt_s = DT, .f_op_hz = NAN, .pressure_pa = NAN };
	return in;
}

Test(tuner, bad_arguments)
{
	hav_plant_params pl;
	hav_actuator_params ac;
	nominal(&pl, &ac);
	hav_tuner_params p;
	hav_tuner_params_default(&p, &pl, &ac);
	char err[200];
	cr_assert_eq(hav_tuner_params_check(NULL, err, sizeof err), -EINVAL);
	cr_assert_eq(hav_tuner_params_check(&p, err, sizeof err), 0, "%s", err);
	struct {
		double *field, value;
		const char *name;
	} bad[] = {
		{ &p.on_ratio, 0.9, "on_ratio" },       { &p.off_ratio, 1.5, "off_ratio" },
		{ &p.coh_min, 1.5, "coh_min" },         { &p.trim_gain, NAN, "trim_gain" },
		{ &p.rate_pa_s, 0.0, "rate_pa_s" },     { &p.p_safe_pa, 1e9, "p_safe_pa" },
		{ &p.f_max_hz, 10.0, "f_max_hz" },      { &p.learn_gain, -0.1, "learn_gain" },
		{ &p.band_fast_hz, 0.01, "band_fast_hz" }, { &p.deadband_lf, 0.3, "deadband_lf" },
		{ &p.deadband_lf, -0.01, "deadband_lf" }, { &p.deadband_hold_s, -1.0, "deadband_hold_s" },
		{ &p.deadband_far, 0.5, "deadband_far" },
	};
	for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
		hav_tuner_params q = p;
		*(double *)((char *)&q + ((char *)bad[i].field - (char *)&p)) = bad[i].value;
		cr_assert_eq(hav_tuner_params_check(&q, err, sizeof err), -EINVAL, "%s", bad[i].name);
		cr_assert(strstr(err, bad[i].name), "reason \"%s\" names %s", err, bad[i].name);
		errno = 0;
		cr_assert_null(hav_tuner_create(&q));
		cr_assert_eq(errno, EINVAL);
	}
	hav_tuner_params q = p;
	q.plant.port_diameter = -1.0;
	cr_assert_eq(hav_tuner_params_check(&q, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "plant"));
	q = p;
	q.actuator.knee = -1.0;
	cr_assert_eq(hav_tuner_params_check(&q, err, sizeof err), -EINVAL);
	cr_assert_null(hav_tuner_create(NULL));

	hav_tuner *t = hav_tuner_create(&p);
	cr_assert_not_null(t);
	hav_tuner_setpoint sp;
	cr_assert_eq(hav_tuner_execute(NULL, NULL, &sp), -EINVAL);
	cr_assert_eq(hav_tuner_execute(t, NULL, NULL), -EINVAL);
	cr_assert_eq(hav_tuner_execute(t, NULL, &sp), 0); /* NULL input = all invalid */
	cr_assert_eq(sp.mode, HAV_TUNER_IDLE);
	cr_assert_eq(hav_tuner_override(NULL, 0, 0.0), -EINVAL);
	cr_assert_eq(hav_tuner_override(t, 7, 0.0), -EINVAL);
	cr_assert_eq(hav_tuner_override(t, HAV_TUNER_OVERRIDE_PRESSURE, NAN), -EINVAL);
	cr_assert(isnan(hav_tuner_map_f_i(NULL, 0.0)));
	cr_assert(isnan(hav_tuner_pressure_for(t, -1.0)));
	cr_assert(isnan(hav_tuner_pressure_for(NULL, 30.0)));
	hav_tuner_stats st;
	cr_assert_eq(hav_tuner_stats_get(NULL, &st), -EINVAL);
	cr_assert_eq(hav_tuner_stats_get(t, NULL), -EINVAL);
	unsigned char blob[HAV_TUNER_STATE_SIZE];
	cr_assert_eq(hav_tuner_state_save(NULL, blob, sizeof blob), -EINVAL);
	cr_assert_eq(hav_tuner_state_save(t, NULL, sizeof blob), -EINVAL);
	cr_assert_eq(hav_tuner_state_save(t, blob, sizeof blob - 1), -ENOSPC);
	cr_assert_eq(hav_tuner_state_load(NULL, blob, sizeof blob), -EINVAL);
	cr_assert_eq(hav_tuner_state_load(t, NULL, sizeof blob), -EINVAL);
	cr_assert_str_eq(hav_tuner_mode_name(HAV_TUNER_TRACKING), "tracking");
	cr_assert_str_eq(hav_tuner_mode_name(99), "?");
	hav_tuner_reset(NULL);
	hav_tuner_forget(NULL);
	hav_tuner_destroy(NULL);
	hav_tuner_destroy(t);
}

/* The nominal map is f_I(P) of the nominal plant and actuator; its inverse on the softening
 * branch is the feed-forward. Tolerance: linear interpolation between 24 nodes of a curve
 * with bounded curvature, 0.1 % in f_I, ~3 Pa in P. */
Test(tuner, nominal_map_and_feed_forward)
{
	hav_tuner *t = make();
	hav_plant_params pl;
	hav_actuator_params ac;
	nominal(&pl, &ac);
	for (double pa = 0.0; pa <= ac.knee; pa += 17.0)
		HAV_CHECK_REL(hav_tuner_map_f_i(t, pa),
			      hav_plant_f_i_model(&pl, hav_actuator_ratio(&ac, pa)), 1e-3, "P %g", pa);
	hav_plant_masses m;
	hav_plant_masses_get(&pl, &m);
	for (double f = 29.5; f <= 37.5; f += 0.5) {
		double w = 2.0 * M_PI * f;
		double want = hav_actuator_pressure_for_ratio(&ac, m.meq3 * w * w / pl.stiffness);
		HAV_CHECK_DELTA(hav_tuner_pressure_for(t, f), want, 3.0, "f %g", f);
	}
	/* outside the branch: clamped to its ends, never the rising branch beyond the knee */
	HAV_CHECK_DELTA(hav_tuner_pressure_for(t, 45.0), 0.0, 1e-9);
	double p_lo = hav_tuner_pressure_for(t, 20.0);
	cr_assert(p_lo >= 0.9 * ac.knee && p_lo <= 1.1 * ac.knee, "%g", p_lo);
	hav_tuner_destroy(t);
}

/* IDLE -> SWITCHED_OFF (collaring below 1.15 f_MT) -> the descent to the feed-forward ->
 * TRACKING -> off again below 1.1 f_MT -> dropout -> IDLE; FAULT and its clearing. */
Test(tuner, supervisor)
{
	hav_actuator_params ac;
	truth tr;
	hav_tuner *t = make_with_truth(&tr, &ac);
	hav_tuner_setpoint sp;
	hav_tuner_input in = invalid_input();
	hav_tuner_execute(t, &in, &sp);
	cr_assert_eq(sp.mode, HAV_TUNER_IDLE);
	cr_assert_eq(sp.pressure_pa, ac.off, "stiff while stopped");
	cr_assert(isnan(sp.target_f_i_hz) && sp.confidence == 0.0);

	/* collaring at 23 Hz: the lowest f_I is ~29 Hz, f_MT there ~22 Hz, 23 < 1.15 x 22 */
	run(t, &tr, 23.0, 0.95, 3.0, &sp);
	cr_assert_eq(sp.mode, HAV_TUNER_SWITCHED_OFF);
	cr_assert_eq(sp.pressure_pa, ac.off);

	/* drilling at 33 Hz: on after on_confirm_s, straight down to the feed-forward pressure
	 * (the descent: p_min first, tuner/switch_on_descent) */
	double ff = hav_tuner_pressure_for(t, 33.0);
	int on_at = -1;
	for (int i = 0; i < 100 && on_at < 0; i++) {
		step(t, &tr, 33.0, 0.95, &sp);
		if (mode_on(sp.mode))
			on_at = i;
	}
	cr_assert(on_at >= 18 && on_at <= 22, "switched on after %d blocks (0.2 s)", on_at);
	cr_assert_eq(sp.pressure_pa, ac.p_min, "the descent starts at the lowest command");
	run(t, &tr, 33.0, 0.95, 0.8, &sp);
	HAV_CHECK_DELTA(sp.pressure_pa, ff, 2.0, "landed on the feed-forward");
	run(t, &tr, 33.0, 0.95, 0.2, &sp);
	cr_assert_eq(sp.mode, HAV_TUNER_TRACKING);
	cr_assert(sp.confidence > 0.0 && sp.confidence <= 1.0);
	HAV_CHECK_REL(sp.target_f_i_hz, 33.0, 0.03);
	HAV_CHECK_DELTA(sp.f_op_hz, 33.0, 1e-9);

	/* hysteresis (f_MT at the branch end ~22.1 Hz): 22.5 Hz (below keep_ratio 1.05 f_MT
	 * even while the measured |T| shows the tuned state working) switches off; 24.5 Hz
	 * (< on_ratio 1.15 f_MT) does not switch on again */
	run(t, &tr, 22.5, 0.95, 0.3, &sp);
	cr_assert_eq(sp.mode, HAV_TUNER_SWITCHED_OFF);
	run(t, &tr, 24.5, 0.95, 1.0, &sp);
	cr_assert_eq(sp.mode, HAV_TUNER_SWITCHED_OFF);

	/* back on, then a tracker dropout: held for grace_s, then off, then IDLE */
	run(t, &tr, 33.0, 0.95, 1.0, &sp);
	cr_assert_eq(sp.mode, HAV_TUNER_TRACKING);
	double held = sp.pressure_pa;
	in = invalid_input();
	hav_tuner_execute(t, &in, &sp);
	cr_assert_eq(sp.pressure_pa, held, "held through a short dropout");
	for (int i = 0; i < 20; i++)
		hav_tuner_execute(t, &in, &sp);
	cr_assert_eq(sp.mode, HAV_TUNER_SWITCHED_OFF);
	cr_assert_eq(sp.pressure_pa, ac.off);
	for (int i = 0; i < 100; i++)
		hav_tuner_execute(t, &in, &sp);
	cr_assert_eq(sp.mode, HAV_TUNER_IDLE);

	/* FAULT: safe pressure at once, kept until the flags have been clear for 1 s */
	run(t, &tr, 33.0, 0.95, 1.0, &sp);
	in = invalid_input();
	in.f_op_hz = 33.0;
	in.f_valid = 1;
	in.faults = HAV_TUNER_FAULT_SENSOR;
	hav_tuner_execute(t, &in, &sp);
	cr_assert_eq(sp.mode, HAV_TUNER_FAULT);
	cr_assert_eq(sp.pressure_pa, ac.off, "p_safe_pa defaults to the switch-off state");
	in.faults = 0;
	for (int i = 0; i < 90; i++) {
		hav_tuner_execute(t, &in, &sp);
		cr_assert_eq(sp.mode, HAV_TUNER_FAULT, "block %d", i);
	}
	for (int i = 0; i < 20; i++)
		hav_tuner_execute(t, &in, &sp);
	cr_assert_neq(sp.mode, HAV_TUNER_FAULT);
	hav_tuner_destroy(t);
}

/* The switch-on descent: from the stiff state the command is p_min while the effective
 * pressure is far above the feed-forward, then one landing command between the two, then the
 * feed-forward; the effective pressure (true lag = nominal) lands on it without undershoot and
 * sooner than a plain step to it would come within 5 %. */
Test(tuner, switch_on_descent)
{
	hav_actuator_params ac;
	truth tr;
	hav_tuner *t = make_with_truth(&tr, &ac);
	hav_tuner_setpoint sp;
	double ff = hav_tuner_pressure_for(t, 33.0);
	int on = 0, n_min = 0, n_land = 0, landed_at = -1;
	double p_low = INFINITY;
	for (int i = 0; i < 150; i++) {
		step(t, &tr, 33.0, 0.95, &sp);
		if (!mode_on(sp.mode))
			continue;
		if (!on)
			on = i;
		if (sp.pressure_pa == ac.p_min) {
			cr_assert_eq(n_land, 0, "p_min only before the landing");
			n_min++;
		} else if (fabs(sp.pressure_pa - ff) > 2.0) {
			cr_assert(sp.pressure_pa > ac.p_min && sp.pressure_pa < ff, "landing %g Pa",
				  sp.pressure_pa);
			n_land++;
		}
		p_low = fmin(p_low, tr.p_eff);
		if (landed_at < 0 && fabs(tr.p_eff - ff) <= 0.01 * ff)
			landed_at = i - on;
	}
	cr_assert(on > 0);
	cr_assert(n_min >= 20, "%d blocks at p_min (40 kPa down to ~300 Pa through 0.1 s)", n_min);
	cr_assert_eq(n_land, 1, "%d landing commands", n_land);
	cr_assert(p_low >= 0.99 * ff, "undershoot to %g Pa (feed-forward %g Pa)", p_low, ff);
	/* a step to ff comes within 5 % when (off - ff) e^(-t/tau) = 0.05 ff */
	double step_s = ac.tau * log((ac.off - ff) / (0.05 * ff));
	cr_assert(landed_at >= 0 && landed_at * DT < step_s, "landed within 1 %% after %d blocks, "
		  "a step within 5 %% after %.2f s", landed_at, step_s);
	hav_tuner_destroy(t);
}

/* The stiff prior: before the map has learned, the switch-on compares f_op with the map's
 * f_MT shifted by learn_global x the stiff state's measured log-frequency deviation. At an
 * f_op 1 % above the nominal switch-on line a plant measured stiff as nominal switches on; one
 * whose rubber is 30 % stiffer (stiff f_I +14 %, the line +3.9 %) stays off; and it still
 * switches on where f_op clears the shifted line. */
static int prior_case(double k_scale, double f, double seconds)
{
	hav_tuner *t = make();
	truth tr;
	truth_init(&tr, k_scale, 1.0, 1.0);
	hav_tuner_setpoint sp;
	int on = 0;
	for (int i = 0; i < (int)lround(seconds / DT) && !on; i++) {
		step(t, &tr, f, 0.95, &sp);
		on = mode_on(sp.mode);
	}
	hav_tuner_destroy(t);
	return on;
}

Test(tuner, stiff_prior)
{
	truth tr;
	hav_tuner *t = make_with_truth(&tr, NULL);
	hav_plant_masses m;
	hav_plant_masses_get(&tr.pl, &m);
	hav_tuner_params p;
	hav_tuner_params_default(&p, &tr.pl, &tr.ac);
	/* the nominal line at a low f_op: the target f_I lies below the branch, so the state
	 * tuned to it is the branch's end whatever f_op (p_now does not move with f) */
	double f_mt = hav_tuner_map_f_i(t, hav_tuner_pressure_for(t, 24.0)) * sqrt(m.meq3 / m.meq1);
	double line = p.on_ratio * f_mt;
	cr_assert(hav_tuner_pressure_for(t, line * 1.06) == hav_tuner_pressure_for(t, 24.0),
		  "the branch's end over the whole range of this test");
	hav_tuner_destroy(t);
	cr_assert(!prior_case(1.0, line * 0.99, 2.0), "nominal: 1 %% below the line, off");
	cr_assert(prior_case(1.0, line * 1.01, 2.0), "nominal: 1 %% above the line, on");
	cr_assert(!prior_case(1.3, line * 1.01, 3.0), "stiffer: 1 %% above the nominal line, off");
	cr_assert(prior_case(1.3, line * 1.05, 2.0), "stiffer: 5 %% above, clear of the shifted line");
}

/* ---- the supervisor on its own (hav_tuner_supervise): each transition, both sides of each
 * threshold. The thresholds are the defaults (on_ratio 1.15, off_ratio 1.1, keep_ratio 1.05,
 * keep_t 0.95, on_confirm_s 0.2, grace_s 0.15, idle_s 1, coh_min 0.8, coh_hyst 0.05,
 * fault_clear_s 1); "just below" is the next double below the threshold as the supervisor
 * computes it, so each pair pins the comparison (< or >=) itself. */

#define SUP_FMT 20.0 /* f_MT of the inputs, Hz */

static hav_tuner_params sup_params(void)
{
	hav_plant_params pl;
	hav_actuator_params ac;
	nominal(&pl, &ac);
	hav_tuner_params p;
	hav_tuner_params_default(&p, &pl, &ac);
	return p;
}

/* a state in `mode`, all timers 0 */
static hav_tuner_sup_state sup_state(int mode)
{
	hav_tuner_sup_state s;
	hav_tuner_sup_init(&s);
	s.mode = mode;
	return s;
}

/* a running drill well above the switch-on line, a coherent |T| that shows nothing */
static hav_tuner_sup_input sup_input(double f_sw)
{
	hav_tuner_sup_input in = {
		.dt_s = DT, .fault = 0, .override_mode = HAV_TUNER_OVERRIDE_NONE, .f_valid = 1,
		.valid_time_s = 10.0, .invalid_time_s = 0.0, .f_sw_hz = f_sw, .f_mt_hz = SUP_FMT,
		.t_valid = 1, .t_coh = 0.95, .t_mag = 1.2,
	};
	return in;
}

static double below(double x) { return nextafter(x, -INFINITY); }

Test(tuner, sup_bad_arguments)
{
	hav_tuner_params p = sup_params();
	hav_tuner_sup_state s = sup_state(HAV_TUNER_IDLE);
	hav_tuner_sup_input in = sup_input(40.0);
	cr_assert_eq(hav_tuner_supervise(NULL, &s, &in), -EINVAL);
	cr_assert_eq(hav_tuner_supervise(&p, NULL, &in), -EINVAL);
	cr_assert_eq(hav_tuner_supervise(&p, &s, NULL), -EINVAL);
	hav_tuner_sup_init(NULL);
	hav_tuner_sup_init(&s);
	cr_assert(s.mode == HAV_TUNER_IDLE && s.settle_pending == 0 && s.on_time == 0.0 &&
		  s.coh_ok_time == 0.0 && s.fault_clear_time == 0.0 && s.proven == 0.0);
}

Test(tuner, sup_fault)
{
	hav_tuner_params p = sup_params();
	hav_tuner_sup_input in = sup_input(40.0);
	/* any mode -> FAULT at once, the clear time restarts; FAULT wins over an override */
	int from[] = { HAV_TUNER_IDLE, HAV_TUNER_SWITCHED_OFF, HAV_TUNER_TRACKING, HAV_TUNER_HOLD,
		       HAV_TUNER_MANUAL, HAV_TUNER_FAULT };
	for (size_t i = 0; i < sizeof from / sizeof from[0]; i++) {
		hav_tuner_sup_state s = sup_state(from[i]);
		s.fault_clear_time = 0.5;
		s.settle_pending = 1;
		s.proven = 1.0;
		in.fault = 1;
		in.override_mode = HAV_TUNER_OVERRIDE_PRESSURE;
		cr_assert_eq(hav_tuner_supervise(&p, &s, &in), HAV_TUNER_FAULT, "from %d", from[i]);
		cr_assert_eq(s.mode, HAV_TUNER_FAULT);
		cr_assert_eq(s.fault_clear_time, 0.0);
		cr_assert(s.settle_pending == 0 && s.proven == 0.0, "off: no settling, nothing proven");
	}
	/* fault_clear_s: kept while the flags have been clear less than 1 s, left at 1 s */
	in = sup_input(40.0);
	hav_tuner_sup_state s = sup_state(HAV_TUNER_FAULT);
	in.dt_s = 0.25;
	s.fault_clear_time = below(p.fault_clear_s - 0.25);
	cr_assert_eq(hav_tuner_supervise(&p, &s, &in), HAV_TUNER_FAULT);
	cr_assert(s.fault_clear_time < p.fault_clear_s);
	s = sup_state(HAV_TUNER_FAULT);
	s.fault_clear_time = p.fault_clear_s - 0.25;
	/* FAULT -> SWITCHED_OFF, and the same block goes on as from SWITCHED_OFF: f_op far above
	 * the line but not valid long enough (on_time starts) */
	in.valid_time_s = 0.0;
	cr_assert_eq(hav_tuner_supervise(&p, &s, &in), HAV_TUNER_SWITCHED_OFF);
	cr_assert_eq(s.on_time, 0.25);
	/* FAULT -> MANUAL when an override is pending as the fault clears */
	s = sup_state(HAV_TUNER_FAULT);
	s.fault_clear_time = p.fault_clear_s;
	in.override_mode = HAV_TUNER_OVERRIDE_PRESSURE;
	cr_assert_eq(hav_tuner_supervise(&p, &s, &in), HAV_TUNER_MANUAL);
}

Test(tuner, sup_override)
{
	hav_tuner_params p = sup_params();
	int from[] = { HAV_TUNER_IDLE, HAV_TUNER_SWITCHED_OFF, HAV_TUNER_TRACKING, HAV_TUNER_HOLD,
		       HAV_TUNER_MANUAL };
	for (size_t i = 0; i < sizeof from / sizeof from[0]; i++) {
		hav_tuner_sup_input in = sup_input(40.0);
		hav_tuner_sup_state s = sup_state(from[i]);
		in.override_mode = HAV_TUNER_OVERRIDE_PRESSURE;
		cr_assert_eq(hav_tuner_supervise(&p, &s, &in), HAV_TUNER_MANUAL, "from %d", from[i]);
		s = sup_state(from[i]);
		s.on_time = 0.19;
		in.override_mode = HAV_TUNER_OVERRIDE_OFF;
		cr_assert_eq(hav_tuner_supervise(&p, &s, &in), HAV_TUNER_SWITCHED_OFF, "from %d",
			     from[i]);
		cr_assert_eq(s.on_time, 0.0, "forced off restarts the switch-on confirmation");
	}
	/* MANUAL, override released: an invalid f_op switches off at once (no grace) ... */
	hav_tuner_sup_input in = sup_input(40.0);
	in.f_valid = 0;
	in.valid_time_s = 0.0;
	in.invalid_time_s = DT;
	hav_tuner_sup_state s = sup_state(HAV_TUNER_MANUAL);
	cr_assert_eq(hav_tuner_supervise(&p, &s, &in), HAV_TUNER_SWITCHED_OFF);
	/* ... or IDLE after idle_s; a valid one starts the switch-on confirmation */
	s = sup_state(HAV_TUNER_MANUAL);
	in.invalid_time_s = p.idle_s;
	cr_assert_eq(hav_tuner_supervise(&p, &s, &in), HAV_TUNER_IDLE);
	s = sup_state(HAV_TUNER_MANUAL);
	in = sup_input(40.0);
	cr_assert_eq(hav_tuner_supervise(&p, &s, &in), HAV_TUNER_SWITCHED_OFF);
	cr_assert_eq(s.on_time, DT);
}

Test(tuner, sup_switch_on)
{
	hav_tuner_params p = sup_params();
	double line = p.on_ratio * SUP_FMT;
	/* on_ratio: just below the line the confirmation restarts (IDLE -> SWITCHED_OFF) */
	hav_tuner_sup_input in = sup_input(below(line));
	hav_tuner_sup_state s = sup_state(HAV_TUNER_IDLE);
	s.on_time = 0.19;
	cr_assert_eq(hav_tuner_supervise(&p, &s, &in), HAV_TUNER_SWITCHED_OFF);
	cr_assert_eq(s.on_time, 0.0);
	/* on the line it counts */
	in = sup_input(line);
	s = sup_state(HAV_TUNER_SWITCHED_OFF);
	cr_assert_eq(hav_tuner_supervise(&p, &s, &in), HAV_TUNER_SWITCHED_OFF);
	cr_assert_eq(s.on_time, DT);
	/* on_confirm_s: 0.19 s of it is not enough, 0.2 s is: SWITCHED_OFF or IDLE -> HOLD
	 * (the coherence has not been good for 0.1 s yet), settling pending */
	in.dt_s = 0.04;
	s = sup_state(HAV_TUNER_SWITCHED_OFF);
	s.on_time = 0.15;
	cr_assert_eq(hav_tuner_supervise(&p, &s, &in), HAV_TUNER_SWITCHED_OFF);
	cr_assert(s.on_time < p.on_confirm_s && s.settle_pending == 0);
	int from[] = { HAV_TUNER_SWITCHED_OFF, HAV_TUNER_IDLE };
	for (size_t i = 0; i < 2; i++) {
		s = sup_state(from[i]);
		s.on_time = p.on_confirm_s;
		cr_assert_eq(hav_tuner_supervise(&p, &s, &in), HAV_TUNER_HOLD, "from %d", from[i]);
		cr_assert_eq(s.settle_pending, 1);
		cr_assert_eq(s.coh_ok_time, in.dt_s);
	}
	/* ... and f_op must have been valid as long: 0.2 s yes, just below no */
	s = sup_state(HAV_TUNER_SWITCHED_OFF);
	s.on_time = p.on_confirm_s;
	in.valid_time_s = below(p.on_confirm_s);
	cr_assert_eq(hav_tuner_supervise(&p, &s, &in), HAV_TUNER_SWITCHED_OFF);
	s = sup_state(HAV_TUNER_SWITCHED_OFF);
	s.on_time = p.on_confirm_s;
	in.valid_time_s = p.on_confirm_s;
	cr_assert_eq(hav_tuner_supervise(&p, &s, &in), HAV_TUNER_HOLD);
	/* straight to TRACKING when the coherence has already been good for 0.1 s */
	s = sup_state(HAV_TUNER_SWITCHED_OFF);
	s.on_time = p.on_confirm_s;
	s.coh_ok_time = 0.1;
	cr_assert_eq(hav_tuner_supervise(&p, &s, &in), HAV_TUNER_TRACKING);
	/* no f_MT (NaN): never on */
	in = sup_input(40.0);
	in.f_mt_hz = NAN;
	s = sup_state(HAV_TUNER_SWITCHED_OFF);
	s.on_time = 10.0;
	cr_assert_eq(hav_tuner_supervise(&p, &s, &in), HAV_TUNER_SWITCHED_OFF);
}

Test(tuner, sup_coherence)
{
	hav_tuner_params p = sup_params();
	double resume = p.coh_min + p.coh_hyst;
	/* TRACKING -> HOLD below coh_min, or on an invalid estimate; kept at coh_min */
	hav_tuner_sup_input in = sup_input(40.0);
	hav_tuner_sup_state s = sup_state(HAV_TUNER_TRACKING);
	in.t_coh = below(p.coh_min);
	cr_assert_eq(hav_tuner_supervise(&p, &s, &in), HAV_TUNER_HOLD);
	s = sup_state(HAV_TUNER_TRACKING);
	in.t_coh = p.coh_min;
	cr_assert_eq(hav_tuner_supervise(&p, &s, &in), HAV_TUNER_TRACKING);
	cr_assert_eq(s.coh_ok_time, 0.0, "below coh_min + coh_hyst: not counted");
	s = sup_state(HAV_TUNER_TRACKING);
	in.t_coh = 0.99;
	in.t_valid = 0;
	cr_assert_eq(hav_tuner_supervise(&p, &s, &in), HAV_TUNER_HOLD);
	/* HOLD -> TRACKING: gamma^2 >= coh_min + coh_hyst for 0.1 s (the hysteresis) */
	in = sup_input(40.0);
	in.dt_s = 0.04;
	in.t_coh = resume;
	s = sup_state(HAV_TUNER_HOLD);
	s.coh_ok_time = 0.05;
	cr_assert_eq(hav_tuner_supervise(&p, &s, &in), HAV_TUNER_HOLD);
	cr_assert(s.coh_ok_time < 0.1);
	s = sup_state(HAV_TUNER_HOLD);
	s.coh_ok_time = 0.06;
	cr_assert_eq(hav_tuner_supervise(&p, &s, &in), HAV_TUNER_TRACKING);
	/* just below coh_min + coh_hyst the time restarts (HOLD, though coherent enough to
	 * stay in TRACKING) */
	in.t_coh = below(resume);
	s = sup_state(HAV_TUNER_HOLD);
	s.coh_ok_time = 0.5;
	cr_assert_eq(hav_tuner_supervise(&p, &s, &in), HAV_TUNER_HOLD);
	cr_assert_eq(s.coh_ok_time, 0.0);
}

Test(tuner, sup_switch_off)
{
	hav_tuner_params p = sup_params();
	double off = p.off_ratio * SUP_FMT, keep = p.keep_ratio * SUP_FMT;
	int from[] = { HAV_TUNER_TRACKING, HAV_TUNER_HOLD };
	for (size_t i = 0; i < 2; i++) {
		/* off_ratio (|T| shows nothing): kept on the line, off just below it */
		hav_tuner_sup_input in = sup_input(off);
		hav_tuner_sup_state s = sup_state(from[i]);
		cr_assert_eq(hav_tuner_supervise(&p, &s, &in), from[i], "from %d", from[i]);
		in.f_sw_hz = below(off);
		s = sup_state(from[i]);
		s.on_time = 1.0;
		s.settle_pending = 1;
		cr_assert_eq(hav_tuner_supervise(&p, &s, &in), HAV_TUNER_SWITCHED_OFF);
		cr_assert(s.on_time == 0.0 && s.settle_pending == 0);
	}
	/* keep_t: a settled coherent |T| just below keep_t proves the tuned state: kept down to
	 * keep_ratio f_MT; |T| = keep_t does not */
	hav_tuner_sup_input in = sup_input(below(off));
	in.t_mag = below(p.keep_t);
	hav_tuner_sup_state s = sup_state(HAV_TUNER_TRACKING);
	cr_assert_eq(hav_tuner_supervise(&p, &s, &in), HAV_TUNER_TRACKING);
	cr_assert_eq(s.proven, 1.0 - DT, "proven for 1 s, counting down");
	in.t_mag = p.keep_t;
	s = sup_state(HAV_TUNER_TRACKING);
	cr_assert_eq(hav_tuner_supervise(&p, &s, &in), HAV_TUNER_SWITCHED_OFF);
	/* keep_ratio: proven, kept on the line, off just below it */
	in = sup_input(keep);
	in.t_mag = 0.5;
	s = sup_state(HAV_TUNER_TRACKING);
	cr_assert_eq(hav_tuner_supervise(&p, &s, &in), HAV_TUNER_TRACKING);
	in.f_sw_hz = below(keep);
	s = sup_state(HAV_TUNER_TRACKING);
	cr_assert_eq(hav_tuner_supervise(&p, &s, &in), HAV_TUNER_SWITCHED_OFF);
	cr_assert_eq(s.proven, 0.0, "off: nothing proven");
	/* not while the switch-on transient settles, nor from an incoherent estimate ... */
	in = sup_input(below(off));
	in.t_mag = 0.5;
	s = sup_state(HAV_TUNER_TRACKING);
	s.settle_pending = 1;
	cr_assert_eq(hav_tuner_supervise(&p, &s, &in), HAV_TUNER_SWITCHED_OFF);
	in.t_coh = below(p.coh_min);
	s = sup_state(HAV_TUNER_HOLD);
	cr_assert_eq(hav_tuner_supervise(&p, &s, &in), HAV_TUNER_SWITCHED_OFF);
	/* ... but a proof holds while it lasts (HOLD: gamma^2 low), and only that long */
	s = sup_state(HAV_TUNER_TRACKING);
	s.proven = DT;
	cr_assert_eq(hav_tuner_supervise(&p, &s, &in), HAV_TUNER_HOLD);
	cr_assert(s.proven <= 0.0);
	cr_assert_eq(hav_tuner_supervise(&p, &s, &in), HAV_TUNER_SWITCHED_OFF);
	/* a coherent |T| >= keep_t withdraws the proof at once */
	in = sup_input(below(off));
	s = sup_state(HAV_TUNER_TRACKING);
	s.proven = 0.9;
	cr_assert_eq(hav_tuner_supervise(&p, &s, &in), HAV_TUNER_SWITCHED_OFF);
}

Test(tuner, sup_dropout)
{
	hav_tuner_params p = sup_params();
	hav_tuner_sup_input in = sup_input(40.0);
	in.f_valid = 0;
	in.valid_time_s = 0.0;
	in.f_mt_hz = NAN;
	int from[] = { HAV_TUNER_TRACKING, HAV_TUNER_HOLD };
	for (size_t i = 0; i < 2; i++) {
		/* grace_s: held just below it (the pressure too, see the command), off at it */
		hav_tuner_sup_state s = sup_state(from[i]);
		s.on_time = 0.3;
		in.invalid_time_s = below(p.grace_s);
		cr_assert_eq(hav_tuner_supervise(&p, &s, &in), from[i], "from %d", from[i]);
		cr_assert_eq(s.on_time, 0.0);
		in.invalid_time_s = p.grace_s;
		cr_assert_eq(hav_tuner_supervise(&p, &s, &in), HAV_TUNER_SWITCHED_OFF);
		/* idle_s: SWITCHED_OFF just below it, IDLE at it */
		s = sup_state(from[i]);
		in.invalid_time_s = below(p.idle_s);
		cr_assert_eq(hav_tuner_supervise(&p, &s, &in), HAV_TUNER_SWITCHED_OFF);
		s = sup_state(from[i]);
		in.invalid_time_s = p.idle_s;
		cr_assert_eq(hav_tuner_supervise(&p, &s, &in), HAV_TUNER_IDLE);
	}
	/* SWITCHED_OFF stays so until idle_s; IDLE stays IDLE through any dropout */
	hav_tuner_sup_state s = sup_state(HAV_TUNER_SWITCHED_OFF);
	in.invalid_time_s = DT;
	cr_assert_eq(hav_tuner_supervise(&p, &s, &in), HAV_TUNER_SWITCHED_OFF);
	in.invalid_time_s = p.idle_s;
	cr_assert_eq(hav_tuner_supervise(&p, &s, &in), HAV_TUNER_IDLE);
	in.invalid_time_s = DT;
	cr_assert_eq(hav_tuner_supervise(&p, &s, &in), HAV_TUNER_IDLE);
	in.invalid_time_s = p.grace_s;
	cr_assert_eq(hav_tuner_supervise(&p, &s, &in), HAV_TUNER_IDLE);
}

/* The "+-20 % wrong nominal": true stiffness, knee and softening depth off; the tuner
 * must learn f_I(P) from what it measures and put the true f_I on f_op (0.5 %: 0.15 dB of
 * PHYSICS.md section 5's detuning cost), at several operating frequencies. */
static void learn_case(double ks, double kn, double ss)
{
	hav_tuner *t = make();
	truth tr;
	truth_init(&tr, ks, kn, ss);
	hav_tuner_setpoint sp;
	double fi_lo = truth_fi(&tr, tr.ac.knee), fi_hi = truth_fi(&tr, 0.0);
	const double fs[] = { 33.0, 31.0, 35.0, 33.0 };
	for (size_t k = 0; k < sizeof fs / sizeof fs[0]; k++) {
		double f = fs[k];
		run(t, &tr, f, 0.95, 8.0, &sp);
		cr_assert_eq(sp.mode, HAV_TUNER_TRACKING, "ks %g kn %g ss %g f %g", ks, kn, ss, f);
		double fi = truth_fi(&tr, tr.p_eff);
		if (f > fi_lo * 1.01 && f < fi_hi * 0.99) {
			HAV_CHECK_REL(fi, f, 0.005, "ks %g kn %g ss %g f %g: f_I %g", ks, kn, ss, f,
				      fi);
			/* the map learned the true f_I at the operating pressure */
			HAV_CHECK_REL(hav_tuner_map_f_i(t, tr.p_eff), fi, 0.01);
		} else if (f <= fi_lo) {
			/* unreachable below: about as soft as the true curve goes (its knee, or the
			 * flat start of the stiffening branch just beyond: the map has no
			 * measurement there to tell them apart; 1 % of f_I = 0.3 dB), never the
			 * stiff side */
			HAV_CHECK_REL(fi, fi_lo, 0.01, "f %g unreachable", f);
			cr_assert(tr.p_eff <= 1.5 * 680.0, "P %g", tr.p_eff);
		} else {
			HAV_CHECK_DELTA(tr.p_eff, 0.0, 5.0, "f %g unreachable above", f);
		}
	}
	hav_tuner_stats st;
	hav_tuner_stats_get(t, &st);
	cr_assert(st.learned > 100);
	cr_assert(fabs(st.trim) <= 0.1);
	hav_tuner_destroy(t);
}

Test(tuner, learns_from_wrong_nominal)
{
	learn_case(1.2, 1.0, 1.0);
	learn_case(0.8, 1.0, 1.0);
	learn_case(1.0, 0.8, 1.2);
	learn_case(1.1, 1.2, 0.85);
	learn_case(0.85, 1.15, 0.9);
}

/* detune: the learned loop puts the true f_I on detune x f_op instead */
Test(tuner, detune)
{
	hav_plant_params pl;
	hav_actuator_params ac;
	nominal(&pl, &ac);
	hav_tuner_params p;
	hav_tuner_params_default(&p, &pl, &ac);
	p.detune = 0.92;
	p.deadband_lf = 0.0; /* see make() */
	hav_tuner *t = hav_tuner_create(&p);
	cr_assert_not_null(t);
	truth tr;
	truth_init(&tr, 1.15, 1.0, 1.0);
	hav_tuner_setpoint sp;
	run(t, &tr, 34.0, 0.95, 8.0, &sp);
	cr_assert_eq(sp.mode, HAV_TUNER_TRACKING);
	HAV_CHECK_REL(truth_fi(&tr, tr.p_eff), 0.92 * 34.0, 0.006);
	HAV_CHECK_REL(sp.target_f_i_hz, 0.92 * 34.0, 0.01);
	p.detune = 0.5;
	cr_assert_eq(hav_tuner_params_check(&p, NULL, 0), -EINVAL);
	hav_tuner_destroy(t);
}

/* The default target, the least |T(f_op)|: on a true plant the tuner is not told (stiffness
 * +10 %, hand mass +20 %, beta 0.22, and twice the nominal amplitude, so port losses ~1.5 x
 * the nominal model's), the closed loop ends within 0.1 dB of the least |T| any pressure of
 * the true branch gives (a fine search), more than 1 dB below the undamped tuning (true
 * f_I on f_op), and it has measured the larger port damping. */
Test(tuner, least_t_detune)
{
	hav_plant_params pl;
	hav_actuator_params ac;
	nominal(&pl, &ac);
	pl.stiffness = 168e3; /* the scenarios': f_I 34 -> 26 Hz, the least |T(33 Hz)| mid-branch */
	hav_tuner_params p;
	hav_tuner_params_default(&p, &pl, &ac);
	cr_assert_eq(p.detune, 0.0, "least |T| is the default");
	/* the least-|T| mechanism, not the valve-wear band: with the band (1.5 % of f_I, up to
	 * ~0.14 dB here) the command parks on a staircase behind the slowly converging damp_scale
	 * target and an end-of-segment sample lands anywhere on it (0.10-0.11 dB at 33 Hz once
	 * the switch-on descent shifted its phase, 0.06 before); valve_dead_band tests the band */
	p.deadband_lf = 0.0;
	hav_tuner *t = hav_tuner_create(&p);
	cr_assert_not_null(t);
	truth tr;
	truth_init(&tr, 1.0, 1.0, 1.0);
	tr.pl.stiffness = 1.1 * pl.stiffness;
	tr.pl.hand_mass *= 1.2;
	tr.pl.beta = 0.22;
	tr.amp = 2.0 * AMP;
	hav_plant_masses m;
	hav_plant_masses_get(&tr.pl, &m);
	const double fs[] = { 33.0, 35.0, 37.0, 33.0 };
	for (size_t j = 0; j < 4; j++) {
		double f = fs[j];
		hav_tuner_setpoint sp;
		run(t, &tr, f, 0.95, 8.0, &sp);
		cr_assert_eq(sp.mode, HAV_TUNER_TRACKING, "f %g", f);
		double got = cabs(truth_t(&tr, f)), p_got = tr.p_eff;
		double best = INFINITY, p_fi = NAN;
		for (double pa = 0.0; pa <= tr.ac.knee; pa += 0.25) {
			tr.p_eff = pa;
			best = fmin(best, cabs(truth_t(&tr, f)));
			if (isnan(p_fi) && truth_fi(&tr, pa) <= f)
				p_fi = pa;
		}
		tr.p_eff = p_fi;
		double undamped = cabs(truth_t(&tr, f));
		tr.p_eff = p_got;
		double pen = 20.0 * log10(got / best), gain = 20.0 * log10(undamped / got);
		cr_assert(pen < 0.1, "f %g: %.3f dB above the least |T|", f, pen);
		cr_assert(gain > 1.0, "f %g: only %.2f dB below the undamped tuning", f, gain);
		cr_assert(sp.target_f_i_hz < 0.95 * f, "f %g: target f_I %g", f, sp.target_f_i_hz);
	}
	hav_tuner_stats st;
	hav_tuner_stats_get(t, &st);
	cr_assert(st.damp_scale > 1.2 && st.damp_scale < 2.5, "damp_scale %g", st.damp_scale);
	hav_tuner_destroy(t);
}

/* No limit cycle: converged on a noiseless plant, the command stops moving. */
Test(tuner, no_limit_cycle)
{
	hav_tuner *t = make();
	truth tr;
	truth_init(&tr, 1.15, 0.9, 1.0);
	hav_tuner_setpoint sp;
	run(t, &tr, 33.0, 0.95, 10.0, &sp);
	double p0 = sp.pressure_pa;
	int changes = 0;
	double prev = p0;
	for (int i = 0; i < 500; i++) {
		step(t, &tr, 33.0, 0.95, &sp);
		if (sp.pressure_pa != prev)
			changes++;
		prev = sp.pressure_pa;
	}
	cr_assert(changes <= 5, "%d command changes in 5 s at steady state", changes);
	HAV_CHECK_DELTA(sp.pressure_pa, p0, 2.0);
	hav_tuner_destroy(t);
}

/* Valve wear (issue 18): converged, f_op moves by 0.5 % (the map's f_I error 0.005 in log
 * frequency, inside the 0.015 dead band): the command stays put, where with deadband_lf = 0
 * it follows; a 5 % move is made in full, the map's f_I at the command then within the band of
 * the target (the slew, once begun, is not cut short at the band's edge). */
static int band_case(double band, double f1, double *p_end, double *fi_err)
{
	hav_tuner *t = make_band(band, 1.0);
	truth tr;
	truth_init(&tr, 1.0, 1.0, 1.0);
	hav_tuner_setpoint sp;
	run(t, &tr, 33.0, 0.95, 10.0, &sp);
	cr_assert_eq(sp.mode, HAV_TUNER_TRACKING);
	int changes = 0;
	double prev = sp.pressure_pa;
	for (int i = 0; i < 300; i++) {
		step(t, &tr, f1, 0.95, &sp);
		changes += sp.pressure_pa != prev;
		prev = sp.pressure_pa;
	}
	*p_end = sp.pressure_pa;
	*fi_err = fabs(log(hav_tuner_map_f_i(t, sp.pressure_pa) / sp.target_f_i_hz));
	hav_tuner_destroy(t);
	return changes;
}

Test(tuner, valve_dead_band)
{
	double pe, err;
	int n = band_case(0.015, 33.0 * 1.005, &pe, &err);
	cr_assert_eq(n, 0, "%d command changes for a 0.5 %% move inside the band", n);
	n = band_case(0.0, 33.0 * 1.005, &pe, &err);
	cr_assert(n > 0, "no band: the command must follow a 0.5 %% move");
	cr_assert(err < 0.005, "no band: f_I error %g", err);
	n = band_case(0.015, 33.0 * 1.05, &pe, &err);
	cr_assert(n > 0, "a 5 %% move must be followed");
	/* the target itself moves while the map learns: the band plus 0.005 of learning */
	cr_assert(err < 0.015 + 0.005, "5 %% move: f_I error %g after 3 s", err);
}

/* Moves of the valve (a move: a run of blocks whose command changes) while f_op rises 2 %/s
 * for 5 s from 33 Hz, slower than the hold lets through (deadband_far bands a second) and
 * faster than the dead band (a band in 0.75 s). *fi_err: the largest |ln(map f_I at the
 * command / target)| once moving (from 1 s). */
static int hold_case(double hold_s, double *fi_err)
{
	hav_tuner *t = make_band(0.015, hold_s);
	truth tr;
	truth_init(&tr, 1.0, 1.0, 1.0);
	hav_tuner_setpoint sp;
	run(t, &tr, 33.0, 0.95, 10.0, &sp);
	cr_assert_eq(sp.mode, HAV_TUNER_TRACKING);
	int moves = 0, moving = 0;
	double prev = sp.pressure_pa;
	*fi_err = 0.0;
	for (int i = 0; i < 500; i++) {
		step(t, &tr, 33.0 * exp(0.02 * i * DT), 0.95, &sp);
		int now = sp.pressure_pa != prev;
		moves += now && !moving;
		moving = now;
		prev = sp.pressure_pa;
		if (i >= 100)
			*fi_err = fmax(*fi_err, fabs(log(hav_tuner_map_f_i(t, sp.pressure_pa) /
							 sp.target_f_i_hz)));
	}
	hav_tuner_destroy(t);
	return moves;
}

/* deadband_hold_s: same-direction dead-band moves come at most one a second (the staircase
 * of seed 11's steady run in docs/tuner.md), the f_I error within deadband_far bands plus
 * what the map learns meanwhile; without the hold (0) they come every dead band */
Test(tuner, valve_hold)
{
	double err0, err1;
	int n0 = hold_case(0.0, &err0), n1 = hold_case(1.0, &err1);
	cr_log_info("valve_hold: %d moves in 5 s without the hold (f_I error %.4f), %d with 1 s "
		    "(%.4f)", n0, err0, n1, err1);
	cr_assert(n1 < n0, "hold: %d moves, none: %d", n1, n0);
	cr_assert(n1 <= 6, "%d moves in 5 s with a 1-s hold", n1);
	cr_assert(err1 < 1.75 * 0.015 + 0.005, "f_I error %g with the hold", err1);
}

/* gamma^2 < 0.8: map and trim frozen (HOLD), even when the estimate claims a gross detuning;
 * back to TRACKING only above 0.85 (hysteresis). */
Test(tuner, frozen_on_low_coherence)
{
	hav_tuner *t = make();
	truth tr;
	truth_init(&tr, 1.1, 1.0, 1.0);
	hav_tuner_setpoint sp;
	run(t, &tr, 33.0, 0.95, 5.0, &sp);
	cr_assert_eq(sp.mode, HAV_TUNER_TRACKING);
	unsigned char before[HAV_TUNER_STATE_SIZE], after[HAV_TUNER_STATE_SIZE];
	hav_tuner_state_save(t, before, sizeof before);
	double p_before = sp.pressure_pa;
	/* a contradicting estimate (|T| ~ 2, as far below f_I) at gamma^2 = 0.79 */
	for (int i = 0; i < 300; i++) {
		hav_tuner_input in = {
			.dt_s = DT, .f_op_hz = 33.0, .f_valid = 1, .t_f_hz = 33.0, .t_re = -1.5,
			.t_im = -1.3, .t_coh = 0.79, .t_valid = 1, .t_delay_s = 0.0,
			.pressure_pa = tr.p_eff,
		};
		hav_tuner_execute(t, &in, &sp);
		tr.p_eff += (sp.pressure_pa - tr.p_eff) * -expm1(-DT / tr.ac.tau);
		cr_assert_eq(sp.mode, HAV_TUNER_HOLD);
	}
	hav_tuner_state_save(t, after, sizeof after);
	cr_assert_eq(memcmp(before, after, sizeof before), 0, "map or trim moved in HOLD");
	HAV_CHECK_DELTA(sp.pressure_pa, p_before, 2.0, "feed-forward unchanged in HOLD");
	/* coherence toggling 0.81 / 0.79 stays in HOLD; 0.9 resumes */
	for (int i = 0; i < 100; i++) {
		step(t, &tr, 33.0, (i % 2) ? 0.81 : 0.79, &sp);
		cr_assert_eq(sp.mode, HAV_TUNER_HOLD);
	}
	run(t, &tr, 33.0, 0.9, 0.3, &sp);
	cr_assert_eq(sp.mode, HAV_TUNER_TRACKING);
	hav_tuner_destroy(t);
}

/* An unreachable f_op (below the true lowest f_I, above 1.3 f_MT): the pressure rests at the
 * end of the branch, the trim does not wind up past its bound, and a reachable f_op is
 * tracked again promptly. */
Test(tuner, anti_windup_at_limits)
{
	hav_tuner *t = make();
	truth tr;
	truth_init(&tr, 1.2, 1.0, 1.0); /* true branch f_I 41.7 -> 31.9 Hz */
	hav_tuner_setpoint sp;
	hav_tuner_params p;
	hav_tuner_params_default(&p, &tr.pl, &tr.ac);
	run(t, &tr, 30.0, 0.95, 20.0, &sp);
	cr_assert(sp.mode == HAV_TUNER_TRACKING || sp.mode == HAV_TUNER_HOLD);
	cr_assert(sp.pressure_pa >= 0.0 && sp.pressure_pa <= 1.5 * tr.ac.knee, "%g",
		  sp.pressure_pa);
	hav_tuner_stats st;
	hav_tuner_stats_get(t, &st);
	cr_assert(fabs(st.trim) <= p.trim_max + 1e-12, "trim %g", st.trim);
	/* 36 Hz is reachable: on tune within 3 s */
	run(t, &tr, 36.0, 0.95, 3.0, &sp);
	HAV_CHECK_REL(truth_fi(&tr, tr.p_eff), 36.0, 0.01);
	hav_tuner_destroy(t);
}

Test(tuner, manual_override)
{
	hav_tuner *t = make();
	truth tr;
	truth_init(&tr, 1.0, 1.0, 1.0);
	hav_tuner_setpoint sp;
	run(t, &tr, 33.0, 0.95, 2.0, &sp);
	cr_assert_eq(hav_tuner_override(t, HAV_TUNER_OVERRIDE_PRESSURE, 500.0), 0);
	step(t, &tr, 33.0, 0.95, &sp);
	cr_assert_eq(sp.mode, HAV_TUNER_MANUAL);
	cr_assert_eq(sp.pressure_pa, 500.0);
	cr_assert_eq(hav_tuner_override(t, HAV_TUNER_OVERRIDE_PRESSURE, 1e12), 0);
	step(t, &tr, 33.0, 0.95, &sp);
	cr_assert_eq(sp.pressure_pa, tr.ac.p_max, "clamped to the limit");
	cr_assert_eq(hav_tuner_override(t, HAV_TUNER_OVERRIDE_PRESSURE, -5.0), 0);
	step(t, &tr, 33.0, 0.95, &sp);
	cr_assert_eq(sp.pressure_pa, tr.ac.p_min);
	/* a fault takes precedence over manual */
	hav_tuner_input in = { .dt_s = DT, .f_op_hz = 33.0, .f_valid = 1, .pressure_pa = NAN,
			       .faults = HAV_TUNER_FAULT_ACTUATOR };
	hav_tuner_execute(t, &in, &sp);
	cr_assert_eq(sp.mode, HAV_TUNER_FAULT);
	run(t, &tr, 33.0, 0.95, 1.2, &sp);
	cr_assert_eq(sp.mode, HAV_TUNER_MANUAL);
	cr_assert_eq(hav_tuner_override(t, HAV_TUNER_OVERRIDE_OFF, 0.0), 0);
	step(t, &tr, 33.0, 0.95, &sp);
	cr_assert_eq(sp.mode, HAV_TUNER_SWITCHED_OFF);
	cr_assert_eq(sp.pressure_pa, tr.ac.off);
	cr_assert_eq(hav_tuner_override(t, HAV_TUNER_OVERRIDE_NONE, 0.0), 0);
	run(t, &tr, 33.0, 0.95, 1.0, &sp);
	cr_assert_eq(sp.mode, HAV_TUNER_TRACKING, "automatic again");
	hav_tuner_destroy(t);
}

/* Actuator watch: a valve that stops following (the measured pressure stays) is FAULT within
 * act_fault_s + a little of the command moving away, with the safe pressure, latched until
 * an override; a healthy actuator whose true lag is 0.5x or 1.5x the nominal one never trips
 * it through switch-ons, steps and a manual jump. */
static void act_run(hav_tuner *t, truth *tr, double f, double s, int stuck,
		    hav_tuner_setpoint *sp, int *faults)
{
	for (int i = 0; i < (int)lround(s / DT); i++) {
		double keep = tr->p_eff;
		step(t, tr, f, 0.95, sp);
		if (stuck)
			tr->p_eff = keep;
		*faults += sp->mode == HAV_TUNER_FAULT;
	}
}

/* one block as step(), with the pressure the sensor reports given (NaN: no reading) */
static void step_meas(hav_tuner *t, truth *tr, double f, double meas, hav_tuner_setpoint *sp)
{
	double complex tt = truth_t(tr, f);
	hav_tuner_input in = {
		.dt_s = DT, .f_op_hz = f, .f_valid = 1, .f_age_s = 0.0, .t_f_hz = f,
		.t_re = creal(tt), .t_im = cimag(tt), .t_coh = 0.95, .t_valid = 1,
		.t_delay_s = 0.0, .pressure_pa = meas, .faults = 0,
	};
	cr_assert_eq(hav_tuner_execute(t, &in, sp), 0);
	tr->p_eff += (sp->pressure_pa - tr->p_eff) * -expm1(-DT / tr->ac.tau);
}

/* a sensor slower than the calls (a reading every `every` blocks), healthy or stuck, and one
 * reading a constant over-pressure: blocks in FAULT over `s` seconds at f */
static int watch_case(double tau, int every, int stuck, double over, double s)
{
	hav_tuner *t = make();
	truth tr;
	truth_init(&tr, 1.0, 1.0, 1.0);
	tr.ac.tau = tau;
	hav_tuner_setpoint sp;
	int faults = 0, n = (int)lround(s / DT);
	double fs[] = { 33.0, 36.0, 20.0, 31.0 };
	for (int i = 0; i < n; i++) {
		double keep = tr.p_eff, f = fs[(i * 4) / n];
		double meas = i % every ? NAN : (over > 0.0 ? over : tr.p_eff);
		step_meas(t, &tr, f, meas, &sp);
		if (stuck && i > n / 8)
			tr.p_eff = keep;
		faults += sp.mode == HAV_TUNER_FAULT;
	}
	hav_tuner_destroy(t);
	return faults;
}

Test(tuner, actuator_watch_sparse_and_over_range)
{
	/* healthy, true lag 0.5x / 1.5x nominal, readings at 100 / 6.7 / 2 / 1 Hz: never */
	const int everys[] = { 1, 15, 50, 100 };
	for (int k = 0; k < 4; k++) {
		cr_assert_eq(watch_case(0.05, everys[k], 0, 0.0, 16.0), 0, "every %d", everys[k]);
		cr_assert_eq(watch_case(0.15, everys[k], 0, 0.0, 16.0), 0, "every %d", everys[k]);
	}
	/* stuck (from 2 s, through steps and a switch-off): caught at every reading rate */
	for (int k = 0; k < 4; k++)
		cr_assert(watch_case(0.1, everys[k], 1, 0.0, 16.0) > 100, "every %d", everys[k]);
	/* a reading beyond the plausible range (100 kPa, p_max 45 kPa) is a deviation too */
	cr_assert(watch_case(0.1, 1, 0, 100e3, 8.0) > 100);
}

Test(tuner, actuator_watch)
{
	const double taus[] = { 0.05, 0.15 };
	for (int k = 0; k < 2; k++) {
		hav_tuner *t = make();
		truth tr;
		truth_init(&tr, 1.1, 1.0, 1.0);
		tr.ac.tau = taus[k];
		hav_tuner_setpoint sp;
		int faults = 0;
		act_run(t, &tr, 33.0, 4.0, 0, &sp, &faults);
		act_run(t, &tr, 36.0, 3.0, 0, &sp, &faults);
		act_run(t, &tr, 20.0, 2.0, 0, &sp, &faults); /* off: 40 kPa */
		act_run(t, &tr, 31.0, 3.0, 0, &sp, &faults); /* on again */
		hav_tuner_override(t, HAV_TUNER_OVERRIDE_PRESSURE, 20e3);
		act_run(t, &tr, 31.0, 2.0, 0, &sp, &faults);
		hav_tuner_override(t, HAV_TUNER_OVERRIDE_NONE, 0.0);
		act_run(t, &tr, 33.0, 3.0, 0, &sp, &faults);
		hav_tuner_stats st;
		hav_tuner_stats_get(t, &st);
		cr_assert_eq(faults, 0, "tau %g: %d blocks in FAULT", taus[k], faults);
		cr_assert_eq(st.actuator_faults, 0);
		hav_tuner_destroy(t);
	}
	hav_tuner *t = make();
	truth tr;
	truth_init(&tr, 1.0, 1.0, 1.0);
	hav_tuner_setpoint sp;
	int faults = 0;
	act_run(t, &tr, 33.0, 4.0, 0, &sp, &faults);
	cr_assert_eq(sp.mode, HAV_TUNER_TRACKING);
	/* stuck where it is: harmless while the command stays there */
	act_run(t, &tr, 33.0, 2.0, 1, &sp, &faults);
	cr_assert_eq(faults, 0);
	/* f_op steps: the command moves, the pressure does not */
	int first = -1;
	for (int i = 0; i < 300 && first < 0; i++) {
		act_run(t, &tr, 35.6, DT, 1, &sp, &faults);
		if (sp.mode == HAV_TUNER_FAULT)
			first = i;
	}
	cr_assert(first >= 100 && first <= 150, "FAULT after %d blocks (act_fault_s 1 s)", first);
	cr_assert_eq(sp.pressure_pa, tr.ac.off, "the safe pressure");
	act_run(t, &tr, 35.6, 3.0, 1, &sp, &faults);
	cr_assert_eq(sp.mode, HAV_TUNER_FAULT, "latched");
	hav_tuner_stats st;
	hav_tuner_stats_get(t, &st);
	cr_assert_eq(st.actuator_faults, 1);
	/* repaired and acknowledged: the operator's command clears it */
	hav_tuner_override(t, HAV_TUNER_OVERRIDE_NONE, 0.0);
	act_run(t, &tr, 35.6, 3.0, 0, &sp, &faults);
	cr_assert_eq(sp.mode, HAV_TUNER_TRACKING);
	hav_tuner_destroy(t);
}

Test(tuner, state_blob)
{
	hav_tuner *t = make();
	truth tr;
	truth_init(&tr, 0.85, 1.1, 1.0);
	hav_tuner_setpoint sp;
	run(t, &tr, 33.0, 0.95, 6.0, &sp);
	run(t, &tr, 35.0, 0.95, 6.0, &sp);
	unsigned char b[HAV_TUNER_STATE_SIZE + 8];
	cr_assert_eq(hav_tuner_state_save(t, b, sizeof b), (int)HAV_TUNER_STATE_SIZE);
	hav_tuner *u = make();
	cr_assert(fabs(hav_tuner_map_f_i(u, 200.0) - hav_tuner_map_f_i(t, 200.0)) > 0.1,
		  "something was learned");
	cr_assert_eq(hav_tuner_state_load(u, b, HAV_TUNER_STATE_SIZE), 0);
	for (double pa = 0.0; pa <= 1000.0; pa += 25.0)
		cr_assert_eq(hav_tuner_map_f_i(u, pa), hav_tuner_map_f_i(t, pa), "P %g", pa);
	hav_tuner_stats st, su;
	hav_tuner_stats_get(t, &st);
	hav_tuner_stats_get(u, &su);
	cr_assert_eq(st.trim, su.trim);
	cr_assert_eq(st.learned, su.learned);
	cr_assert_eq(st.damp_scale, su.damp_scale, "the damping scale travels in the blob");
	/* the loaded tuner starts on tune: on switch-on its feed-forward already fits the truth */
	truth tr2 = tr;
	tr2.p_eff = tr2.ac.off;
	run(u, &tr2, 33.0, 0.95, 2.0, &sp);
	HAV_CHECK_REL(truth_fi(&tr2, tr2.p_eff), 33.0, 0.01);

	/* rejected, and the tuner unchanged: */
	hav_tuner *v = make();
	unsigned char ref[HAV_TUNER_STATE_SIZE], now[HAV_TUNER_STATE_SIZE], c[HAV_TUNER_STATE_SIZE];
	hav_tuner_state_save(v, ref, sizeof ref);
	cr_assert_eq(hav_tuner_state_load(v, b, HAV_TUNER_STATE_SIZE - 1), -EINVAL, "short");
	for (size_t i = 0; i < HAV_TUNER_STATE_SIZE; i += 7) { /* any flipped byte */
		memcpy(c, b, sizeof c);
		c[i] ^= 0x20;
		cr_assert_eq(hav_tuner_state_load(v, c, sizeof c), -EINVAL, "byte %zu", i);
	}
	hav_tuner_state_save(v, now, sizeof now);
	cr_assert_eq(memcmp(ref, now, sizeof ref), 0, "unchanged after rejected loads");

	/* made for another plant: -ESTALE */
	hav_plant_params pl;
	hav_actuator_params ac;
	nominal(&pl, &ac);
	pl.stiffness = 250e3;
	hav_tuner_params p;
	hav_tuner_params_default(&p, &pl, &ac);
	hav_tuner *w = hav_tuner_create(&p);
	cr_assert_eq(hav_tuner_state_load(w, b, HAV_TUNER_STATE_SIZE), -ESTALE);
	hav_tuner_forget(t);
	HAV_CHECK_REL(hav_tuner_map_f_i(t, 200.0), hav_tuner_map_f_i(v, 200.0), 1e-12);
	hav_tuner_destroy(w);
	hav_tuner_destroy(v);
	hav_tuner_destroy(u);
	hav_tuner_destroy(t);
}

static void recrc(unsigned char *b)
{
	uint32_t c = hav_test_crc32_ref(b, HAV_TUNER_STATE_SIZE - 4);
	for (unsigned i = 0; i < 4; i++)
		b[HAV_TUNER_STATE_SIZE - 4 + i] = (unsigned char)(c >> (8 * i));
}

Test(tuner, state_blob_forged)
{
	hav_tuner *t = make();
	unsigned char b[HAV_TUNER_STATE_SIZE], c[HAV_TUNER_STATE_SIZE];
	hav_tuner_state_save(t, b, sizeof b);
	cr_assert_eq(memcmp(b, "HAVTUNER", 8), 0);
	memcpy(c, b, sizeof c);
	c[8] = 3; /* version 3 */
	recrc(c);
	cr_assert_eq(hav_tuner_state_load(t, c, sizeof c), -EPROTONOSUPPORT);
	memcpy(c, b, sizeof c);
	c[12] = 23; /* node count */
	recrc(c);
	cr_assert_eq(hav_tuner_state_load(t, c, sizeof c), -EINVAL);
	/* a map node of NaN, then one far from nominal, then a trim beyond its bound */
	const unsigned char nan_bits[8] = { 0, 0, 0, 0, 0, 0, 0xf8, 0x7f };
	memcpy(c, b, sizeof c);
	memcpy(c + 48 + 8 * 5, nan_bits, 8);
	recrc(c);
	cr_assert_eq(hav_tuner_state_load(t, c, sizeof c), -EINVAL);
	/* a damping scale of NaN, then one outside 0.1..10 (it follows the learned counter) */
	memcpy(c, b, sizeof c);
	memcpy(c + 48 + 8 * HAV_TUNER_MAP_NODES + 8 + 4, nan_bits, 8);
	recrc(c);
	cr_assert_eq(hav_tuner_state_load(t, c, sizeof c), -EINVAL);
	double huge = 50.0;
	uint64_t hb;
	memcpy(&hb, &huge, 8);
	memcpy(c, b, sizeof c);
	for (int i = 0; i < 8; i++)
		c[48 + 8 * HAV_TUNER_MAP_NODES + 8 + 4 + i] = (unsigned char)(hb >> (8 * i));
	recrc(c);
	cr_assert_eq(hav_tuner_state_load(t, c, sizeof c), -EINVAL);
	double big = 10.0;
	memcpy(c, b, sizeof c);
	memcpy(c + 48 + 8 * 5, &big, 8); /* little-endian host (x86-64, aarch64) */
	recrc(c);
	cr_assert_eq(hav_tuner_state_load(t, c, sizeof c), -EINVAL);
	memcpy(c, b, sizeof c);
	memcpy(c + 48 + 8 * HAV_TUNER_MAP_NODES, &big, 8);
	recrc(c);
	cr_assert_eq(hav_tuner_state_load(t, c, sizeof c), -EINVAL);
	memcpy(c, b, sizeof c);
	memcpy(c, "HAVTUNEX", 8);
	recrc(c);
	cr_assert_eq(hav_tuner_state_load(t, c, sizeof c), -EINVAL);
	cr_assert_eq(hav_tuner_state_load(t, b, sizeof b), 0, "the genuine blob loads");
	hav_tuner_destroy(t);
}

/* xorshift64* for the fuzz */
static uint64_t rng_state = 0x9e3779b97f4a7c15u;
static double urand(void)
{
	rng_state ^= rng_state >> 12;
	rng_state ^= rng_state << 25;
	rng_state ^= rng_state >> 27;
	return (double)((rng_state * 0x2545f4914f6cdd1du) >> 11) / 9007199254740992.0;
}

static double garbage(double typical)
{
	switch ((int)(urand() * 10.0)) {
	case 0: return NAN;
	case 1: return urand() < 0.5 ? INFINITY : -INFINITY;
	case 2: return -typical * urand() * 10.0;
	case 3: return typical * 1e6 * urand();
	case 4: return 0.0;
	case 5: return 1e308;
	default: return typical * (0.5 + urand());
	}
}

/* Garbage, NaN and contradictory inputs (valid flags on NaN values, T at another frequency,
 * coherence > 1, fault flags at random, manual overrides at random): the command is always
 * finite and inside [p_min, p_max], the mode a known one. */
Test(tuner, fuzz_never_outside_limits)
{
	hav_tuner *t = make();
	hav_plant_params pl;
	hav_actuator_params ac;
	nominal(&pl, &ac);
	hav_tuner_setpoint sp;
	for (int i = 0; i < 200000; i++) {
		hav_tuner_input in = {
			.dt_s = garbage(DT), .f_op_hz = garbage(33.0), .f_valid = urand() < 0.7,
			.f_age_s = garbage(0.15), .t_f_hz = garbage(33.0), .t_re = garbage(0.4),
			.t_im = garbage(-0.5), .t_coh = garbage(0.9), .t_valid = urand() < 0.7,
			.t_delay_s = garbage(0.23), .pressure_pa = garbage(300.0),
			.faults = urand() < 0.02 ? (uint32_t)(urand() * 16.0) : 0u,
		};
		if (urand() < 0.001)
			hav_tuner_override(t, (int)(urand() * 3.0), garbage(300.0));
		if (urand() < 0.0005)
			hav_tuner_reset(t);
		cr_assert_eq(hav_tuner_execute(t, &in, &sp), 0);
		cr_assert(isfinite(sp.pressure_pa) && sp.pressure_pa >= ac.p_min &&
				  sp.pressure_pa <= ac.p_max,
			  "call %d: pressure %g", i, sp.pressure_pa);
		cr_assert(sp.mode >= HAV_TUNER_IDLE && sp.mode <= HAV_TUNER_MANUAL);
		cr_assert(sp.confidence >= 0.0 && sp.confidence <= 1.0);
	}
	/* the map stays bounded and invertible */
	for (double pa = 0.0; pa <= 1000.0; pa += 50.0) {
		double f = hav_tuner_map_f_i(t, pa);
		cr_assert(isfinite(f) && f > 10.0 && f < 100.0, "P %g: %g", pa, f);
	}
	double p = hav_tuner_pressure_for(t, 33.0);
	cr_assert(isfinite(p) && p >= 0.0 && p <= 1.5 * ac.knee);
	hav_tuner_destroy(t);
}

/* execute, override, stats and the blob allocate nothing (DESIGN.md real-time rules) */
/* the hot path allocates nothing, with the fixed detune of make() and with the default
 * least-|T| target (detune 0) */
static void no_allocation_case(hav_tuner *t);

Test(tuner, no_allocation)
{
	no_allocation_case(make());
	hav_plant_params pl;
	hav_actuator_params ac;
	nominal(&pl, &ac);
	hav_tuner_params p;
	hav_tuner_params_default(&p, &pl, &ac);
	hav_tuner *t = hav_tuner_create(&p);
	cr_assert_not_null(t);
	no_allocation_case(t);
}

static void no_allocation_case(hav_tuner *t)
{
	truth tr;
	truth_init(&tr, 1.1, 1.0, 1.0);
	hav_tuner_setpoint sp;
	run(t, &tr, 33.0, 0.95, 0.1, &sp);
	unsigned char b[HAV_TUNER_STATE_SIZE];
	long before = hav_test_alloc_count();
	run(t, &tr, 33.0, 0.95, 5.0, &sp);
	hav_tuner_input in = invalid_input();
	for (int i = 0; i < 300; i++)
		hav_tuner_execute(t, &in, &sp);
	hav_tuner_override(t, HAV_TUNER_OVERRIDE_PRESSURE, 100.0);
	hav_tuner_execute(t, &in, &sp);
	hav_tuner_override(t, HAV_TUNER_OVERRIDE_NONE, 0.0);
	hav_tuner_stats st;
	hav_tuner_stats_get(t, &st);
	hav_tuner_state_save(t, b, sizeof b);
	hav_tuner_state_load(t, b, sizeof b);
	hav_tuner_reset(t);
	cr_assert_eq(hav_test_alloc_count(), before, "the hot path allocated");
	hav_tuner_destroy(t);
}
