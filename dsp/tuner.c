// SPDX-License-Identifier: MIT
// Adaptive isolation-frequency tuner: supervisor, learned f_I(P) map, phase trim, set-point.
#include "crc32.h"
#include "tuner.h"
#include "tuner_supervisor.h"

#include <complex.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* frequency grid of the nominal port-flow damping (the share of Ceq1/Ceq3 that is not beta k/w) */
#define DAMP_GRID 32
#define STATE_MAGIC "HAVTUNER"
/* a map node may move at most this far (log-frequency) from its nominal value: +-50 % */
#define MAP_SPAN 0.405465108108164

struct hav_tuner {
	hav_tuner_params p;
	double meq1, meq3, mt_over_i; /* kg, kg, f_MT/f_I = sqrt(Meq3/Meq1) */
	double beta;                  /* structural loss factor of the model (0: damping given) */
	double p_top;                 /* highest map node, Pa */
	int j_knee;                   /* last node at or below the nominal knee */
	double node_p[HAV_TUNER_MAP_NODES];
	double nom_l[HAV_TUNER_MAP_NODES]; /* ln f_nom at the nodes */
	double map_l[HAV_TUNER_MAP_NODES]; /* learned ln f_I */
	double damp_lf0, damp_dlf;         /* ln f of the first grid point, step */
	double c1f[DAMP_GRID], c3f[DAMP_GRID];
	double r_off;                      /* nominal stiffness ratio of the switch-off state */
	/* the stiff state's measured ln f_I less the nominal one at the same frequency, averaged
	 * (NAN: not measured yet); the time the effective pressure has been stiff */
	double ts_dev, stiff_time;
	double fp[4];                      /* fingerprint of the nominal set */
	/* supervisor */
	hav_tuner_sup_state sup;
	int override_mode;
	double override_p;
	double t_s;
	double valid_time, invalid_time; /* s f_op has been valid, invalid */
	double p_cmd, p_eff;
	/* valve activity: a slew under way; the switch-on descent under way (1; 2: landing, see
	 * descend) */
	int slewing, descending;
	double desc_to; /* the descent's target, Pa (the last finite feed-forward) */
	/* the last block the tuned command moved, s, and the direction it moved in (-1, 0, 1) */
	double moved_t;
	int moved_dir;
	/* frequency */
	double f_last, age_prev, since_est;
	double lvl, slope, innov, fast_left; /* alpha-beta filter of f_op */
	int have_f;
	/* trim, learning */
	double trim, coh_s, last_e;
	double fscale; /* port-flow damping measured at f_op / the nominal model's (1 until measured) */
	uint64_t calls, learned, rejected, switch_ons, actuator_faults;
	/* actuator watch: the commands through the nominal lag, the time the measured pressure
	 * has been off it, the latched fault */
	double p_fast, p_slow, act_dev_time, act_since_reading;
	int act_dev, act_dev_reads, act_latched;
	/* effective pressure and f_op history */
	double h_t[HAV_TUNER_HISTORY], h_p[HAV_TUNER_HISTORY], h_f[HAV_TUNER_HISTORY];
	unsigned h_n, h_head;
};

static double clampd(double x, double lo, double hi)
{
	return x < lo ? lo : x > hi ? hi : x;
}

static int fin(double x) { return isfinite(x); }

void hav_tuner_params_default(hav_tuner_params *p, const hav_plant_params *plant,
			      const hav_actuator_params *actuator)
{
	if (!p)
		return;
	memset(p, 0, sizeof *p);
	if (plant)
		p->plant = *plant;
	else
		hav_plant_params_default(&p->plant);
	if (actuator)
		p->actuator = *actuator;
	else
		hav_actuator_params_default(&p->actuator);
	p->excitation_x3_m = 0.5e-3;
	p->f_min_hz = 15.0;
	p->f_max_hz = 120.0;
	p->p_safe_pa = p->actuator.off;
	p->on_ratio = 1.15;
	p->off_ratio = 1.1;
	p->keep_ratio = 1.05;
	p->keep_t = 0.95;
	p->on_confirm_s = 0.2;
	p->grace_s = 0.15;
	p->idle_s = 1.0;
	p->coh_min = 0.8;
	p->coh_hyst = 0.05;
	p->trim_gain = 0.15;
	p->trim_max = 0.1;
	p->trim_band = 0.01;
	p->detune = 0.0;
	p->learn_gain = 0.05;
	p->damp_tau_s = 3.0;
	p->learn_global = 0.3;
	p->learn_width_pa = 0.15 * p->actuator.knee;
	p->learn_steady = 0.03;
	p->predict_max_s = 0.35;
	p->slope_max_hz_s = 6.0;
	p->rate_pa_s = 5000.0;
	p->deadband_pa = 2.0;
	p->deadband_lf = 0.015;
	p->deadband_hold_s = 1.0;
	p->deadband_far = 1.75;
	p->band_slow_hz = 0.15;
	p->band_fast_hz = 0.6;
	p->maneuver = 0.025;
	p->maneuver_hold_s = 1.0;
	p->step_reset = 0.04;
	p->fault_clear_s = 1.0;
	p->act_fault_pa = 100.0;
	p->act_fault_rel = 0.1;
	p->act_fault_s = 1.0;
}

static int bad(char *err, size_t errlen, const char *msg)
{
	if (err && errlen)
		snprintf(err, errlen, "%s", msg);
	return -EINVAL;
}

int hav_tuner_params_check(const hav_tuner_params *p, char *err, size_t errlen)
{
	char why[160];
	if (!p)
		return bad(err, errlen, "params: NULL");
	if (hav_plant_params_check(&p->plant, why, sizeof why) != 0) {
		char m[200];
		snprintf(m, sizeof m, "plant: %s", why);
		return bad(err, errlen, m);
	}
	if (!(hav_plant_stiffness(&p->plant) > 0.0))
		return bad(err, errlen, "plant: no positive stiffness");
	if (hav_actuator_params_check(&p->actuator, why, sizeof why) != 0) {
		char m[200];
		snprintf(m, sizeof m, "actuator: %s", why);
		return bad(err, errlen, m);
	}
	const hav_actuator_params *a = &p->actuator;
	struct {
		const char *name;
		double v, lo, hi;
	} r[] = {
		{ "excitation_x3_m", p->excitation_x3_m, 0.0, 0.01 },
		{ "f_min_hz", p->f_min_hz, 1e-3, 1e4 },
		{ "f_max_hz", p->f_max_hz, p->f_min_hz * (1.0 + 1e-9), 1e4 },
		{ "p_safe_pa", p->p_safe_pa, a->p_min, a->p_max },
		{ "on_ratio", p->on_ratio, 1.0, 3.0 },
		{ "off_ratio", p->off_ratio, 1.0, p->on_ratio },
		{ "keep_ratio", p->keep_ratio, 1.0, p->off_ratio },
		{ "keep_t", p->keep_t, 0.0, 1.0 },
		{ "on_confirm_s", p->on_confirm_s, 0.0, 5.0 },
		{ "grace_s", p->grace_s, 0.0, 5.0 },
		{ "idle_s", p->idle_s, p->grace_s, 60.0 },
		{ "coh_min", p->coh_min, 0.0, 1.0 },
		{ "coh_hyst", p->coh_hyst, 0.0, 0.2 },
		{ "trim_gain", p->trim_gain, 0.0, 1.0 },
		{ "trim_max", p->trim_max, 0.0, 0.3 },
		{ "trim_band", p->trim_band, 0.0, 1.0 },
		{ "learn_gain", p->learn_gain, 0.0, 1.0 },
		{ "damp_tau_s", p->damp_tau_s, 0.01, 600.0 },
		{ "learn_global", p->learn_global, 0.0, 1.0 },
		{ "learn_width_pa", p->learn_width_pa, 1e-6, 1e6 },
		{ "learn_steady", p->learn_steady, 0.0, 0.2 },
		{ "predict_max_s", p->predict_max_s, 0.0, 1.0 },
		{ "slope_max_hz_s", p->slope_max_hz_s, 0.0, 1e3 },
		{ "rate_pa_s", p->rate_pa_s, 1e-6, 1e9 },
		{ "deadband_pa", p->deadband_pa, 0.0, 1e4 },
		{ "deadband_lf", p->deadband_lf, 0.0, 0.2 },
		{ "deadband_hold_s", p->deadband_hold_s, 0.0, 10.0 },
		{ "deadband_far", p->deadband_far, 1.0, 100.0 },
		{ "band_slow_hz", p->band_slow_hz, 1e-3, 10.0 },
		{ "band_fast_hz", p->band_fast_hz, p->band_slow_hz, 10.0 },
		{ "maneuver", p->maneuver, 0.0, 0.5 },
		{ "maneuver_hold_s", p->maneuver_hold_s, 0.0, 10.0 },
		{ "step_reset", p->step_reset, 0.0, 1.0 },
		{ "fault_clear_s", p->fault_clear_s, 0.0, 60.0 },
		{ "act_fault_pa", p->act_fault_pa, 0.0, 1e6 },
		{ "act_fault_rel", p->act_fault_rel, 0.0, 10.0 },
		{ "act_fault_s", p->act_fault_s, 0.01, 60.0 },
	};
	if (!(p->detune == 0.0 || (p->detune >= 0.8 && p->detune <= 1.1))) {
		char m[200];
		snprintf(m, sizeof m, "detune: %g is neither 0 (auto) nor in 0.8..1.1", p->detune);
		return bad(err, errlen, m);
	}
	for (size_t i = 0; i < sizeof r / sizeof r[0]; i++)
		if (!(r[i].v >= r[i].lo && r[i].v <= r[i].hi)) {
			char m[200];
			snprintf(m, sizeof m, "%s: %g is outside %g..%g", r[i].name, r[i].v, r[i].lo,
				 r[i].hi);
			return bad(err, errlen, m);
		}
	return 0;
}

/* nominal undamped f_I at an actuator pressure (frequency-dependent k as a fixed point) */
static double f_nom(const hav_tuner_params *p, double pa)
{
	return hav_plant_f_i_model(&p->plant, hav_actuator_ratio(&p->actuator, pa));
}

static void nominal_map(hav_tuner *t)
{
	memcpy(t->map_l, t->nom_l, sizeof t->map_l);
	t->fscale = 1.0;
	t->trim = 0.0;
	t->learned = 0;
}

hav_tuner *hav_tuner_create(const hav_tuner_params *p)
{
	char why[200];
	if (hav_tuner_params_check(p, why, sizeof why) != 0) {
		fprintf(stderr, "hav_tuner_create: %s\n", why);
		errno = EINVAL;
		return NULL;
	}
	hav_tuner *t = calloc(1, sizeof *t);
	if (!t) {
		errno = ENOMEM;
		return NULL;
	}
	t->p = *p;
	hav_plant_masses m;
	hav_plant_masses_get(&p->plant, &m);
	t->meq1 = m.meq1;
	t->meq3 = m.meq3;
	t->mt_over_i = sqrt(m.meq3 / m.meq1);
	t->beta = hav_plant_damping_given(&p->plant) ? 0.0 : p->plant.beta;
	const hav_actuator_params *a = &p->actuator;
	t->p_top = fmin(a->p_max, fmax(a->p_min + 1.0, 1.5 * a->knee));
	t->j_knee = 0;
	for (int j = 0; j < HAV_TUNER_MAP_NODES; j++) {
		t->node_p[j] = a->p_min + (t->p_top - a->p_min) * j / (HAV_TUNER_MAP_NODES - 1);
		if (t->node_p[j] <= a->knee * (1.0 + 1e-9))
			t->j_knee = j;
		double f = f_nom(p, t->node_p[j]);
		if (!(f > 0.0) || !fin(f)) {
			fprintf(stderr, "hav_tuner_create: nominal f_I not finite at %g Pa\n",
				t->node_p[j]);
			free(t);
			errno = EINVAL;
			return NULL;
		}
		t->nom_l[j] = log(f);
	}
	/* port-flow damping (thesis appendix J) on a log grid over the f_op range, each at the
	 * stiffness that tunes it: the structural part beta k / w is carried by K = k (1 + i beta) */
	t->damp_lf0 = log(p->f_min_hz);
	t->damp_dlf = (log(p->f_max_hz) - t->damp_lf0) / (DAMP_GRID - 1);
	double k0 = hav_plant_stiffness(&p->plant);
	for (int i = 0; i < DAMP_GRID; i++) {
		double f = exp(t->damp_lf0 + t->damp_dlf * i), w = 2.0 * M_PI * f;
		double k = m.meq3 * w * w;
		hav_plant_coeffs c;
		double ratio = k / hav_plant_stiffness_at(&p->plant, f);
		if (hav_plant_coeffs_at(&p->plant, ratio, f, p->excitation_x3_m, &c) != 0) {
			t->c1f[i] = t->c3f[i] = 0.0;
			continue;
		}
		double cs = t->beta * c.k / w;
		t->c1f[i] = fmax(0.0, c.c1 - cs);
		t->c3f[i] = fmax(0.0, c.c3 - cs);
	}
	t->r_off = hav_actuator_ratio(a, a->off);
	t->fp[0] = m.meq3;
	t->fp[1] = k0;
	t->fp[2] = a->knee;
	t->fp[3] = a->soft_ratio;
	nominal_map(t);
	hav_tuner_reset(t);
	return t;
}

void hav_tuner_reset(hav_tuner *t)
{
	if (!t)
		return;
	hav_tuner_sup_init(&t->sup);
	t->override_mode = HAV_TUNER_OVERRIDE_NONE;
	t->override_p = t->p.actuator.p_min;
	t->t_s = 0.0;
	t->valid_time = 0.0;
	t->invalid_time = t->p.idle_s;
	t->p_cmd = t->p_eff = fmin(t->p.actuator.off, t->p.actuator.p_max);
	t->slewing = t->descending = 0;
	t->desc_to = t->p_cmd;
	t->moved_t = -INFINITY;
	t->moved_dir = 0;
	t->f_last = t->lvl = NAN;
	t->age_prev = 0.0;
	t->slope = t->innov = t->fast_left = 0.0;
	t->since_est = 0.0;
	t->have_f = 0;
	t->coh_s = 0.0;
	t->last_e = NAN;
	t->calls = t->rejected = t->switch_ons = t->actuator_faults = 0;
	t->p_fast = t->p_slow = t->p_cmd;
	t->act_dev_time = t->act_since_reading = 0.0;
	t->act_dev = t->act_dev_reads = t->act_latched = 0;
	t->h_n = t->h_head = 0;
	t->ts_dev = NAN;
	t->stiff_time = 0.0;
}

void hav_tuner_forget(hav_tuner *t)
{
	if (t)
		nominal_map(t);
}

static double map_l_at(const hav_tuner *t, double pa)
{
	const double *x = t->node_p;
	double u = (clampd(pa, x[0], t->p_top) - x[0]) / (x[1] - x[0]);
	int j = (int)u;
	if (j >= HAV_TUNER_MAP_NODES - 1)
		return t->map_l[HAV_TUNER_MAP_NODES - 1];
	double fr = u - j;
	return t->map_l[j] + fr * (t->map_l[j + 1] - t->map_l[j]);
}

double hav_tuner_map_f_i(const hav_tuner *t, double p_pa)
{
	if (!t || !fin(p_pa))
		return NAN;
	return exp(map_l_at(t, p_pa));
}

/* inverse of the map on its falling branch [node 0, lowest node], the lowest node searched
 * only up to the nominal knee: beyond it the true curve may already be stiffening, and nodes
 * there that were never measured would look as soft as the nominal curve says and draw the
 * pressure into the stiffening branch whenever f_op is below the reachable range (the cost:
 * up to ~1 % of f_I when the true knee lies higher than the nominal one) */
static double invert(const hav_tuner *t, double lf)
{
	int jmin = 0;
	for (int j = 1; j <= t->j_knee; j++)
		if (t->map_l[j] < t->map_l[jmin])
			jmin = j;
	if (lf >= t->map_l[0])
		return t->node_p[0];
	if (lf <= t->map_l[jmin])
		return t->node_p[jmin];
	for (int j = 0; j < jmin; j++) {
		double a = t->map_l[j], b = t->map_l[j + 1];
		if (a >= lf && lf > b)
			return t->node_p[j] + (t->node_p[j + 1] - t->node_p[j]) * (a - lf) / (a - b);
	}
	return t->node_p[jmin];
}

double hav_tuner_pressure_for(const hav_tuner *t, double f_hz)
{
	if (!t || !fin(f_hz) || !(f_hz > 0.0))
		return NAN;
	return invert(t, log(f_hz));
}

static void damp_at(const hav_tuner *t, double f, double *c1f, double *c3f)
{
	double u = clampd((log(f) - t->damp_lf0) / t->damp_dlf, 0.0, DAMP_GRID - 1.0);
	int i = (int)u;
	if (i >= DAMP_GRID - 1) {
		*c1f = t->c1f[DAMP_GRID - 1];
		*c3f = t->c3f[DAMP_GRID - 1];
		return;
	}
	double fr = u - i;
	*c1f = t->c1f[i] + fr * (t->c1f[i + 1] - t->c1f[i]);
	*c3f = t->c3f[i] + fr * (t->c3f[i + 1] - t->c3f[i]);
}

/*
 * f_I that produced T at f (thesis eq. 4.12 with K = k (1 + i beta), see tuner.h), or NAN.
 * *fscale receives the port-flow damping that fits T with the nominal beta, as a multiple s
 * of the nominal model's: T (k u - Meq1 w^2 + i w s c1f) = k u - Meq3 w^2 + i w s c3f,
 * u = 1 + i beta, is linear in the real k and s (two real equations). The port losses grow
 * with the amplitude (appendix J), which the nominal model can only guess; they, not the
 * structural part, set the least-|T| detune (detune_at). NAN when not observable.
 */
static double f_i_from_t(const hav_tuner *t, double f, double complex tr, double *fscale)
{
	double w = 2.0 * M_PI * f, c1f, c3f;
	damp_at(t, f, &c1f, &c3f);
	/* k with the port damping measured so far (the nominal model's until then) */
	double complex a = -t->meq3 * w * w + I * w * t->fscale * c3f,
		       b = -t->meq1 * w * w + I * w * t->fscale * c1f;
	double complex den = tr - 1.0;
	if (!(cabs(den) > 0.05)) /* T near 1: stiff or far below f_MT, k is not observable */
		return NAN;
	double k = creal((a - tr * b) / den);
	if (!(k > 0.0) || !fin(k))
		return NAN;
	*fscale = NAN;
	double complex P = (1.0 + I * t->beta) * den, Q = I * w * (tr * c1f - c3f),
		       R = (tr * t->meq1 - t->meq3) * w * w;
	double det = creal(P) * cimag(Q) - creal(Q) * cimag(P);
	if (fabs(det) > 1e-12 * cabs(P) * cabs(Q))
		*fscale = (creal(P) * cimag(R) - cimag(P) * creal(R)) / det;
	return sqrt(k / t->meq3) / (2.0 * M_PI);
}

/* Target f_I / f at an operating frequency f: the fixed detune, or (detune 0) where |T(f)| of
 * the model is least (hav_plant_k_least_t) with the port-flow damping measured at f_op (the
 * nominal one until then), clamped to 0.6..1.1. */
static double detune_at(const hav_tuner *t, double f)
{
	if (t->p.detune > 0.0)
		return t->p.detune;
	if (!(f > 0.0) || !fin(f))
		return 1.0;
	double c1f, c3f, w = 2.0 * M_PI * f;
	damp_at(t, f, &c1f, &c3f);
	double k = hav_plant_k_least_t(t->meq1, t->meq3, t->fscale * c1f, t->fscale * c3f, t->beta,
				       f, NULL);
	return fin(k) ? clampd(sqrt(k / (t->meq3 * w * w)), 0.6, 1.1) : 1.0;
}

static void hist_push(hav_tuner *t, double p_eff, double f)
{
	t->h_head = (t->h_head + 1) % HAV_TUNER_HISTORY;
	t->h_t[t->h_head] = t->t_s;
	t->h_p[t->h_head] = p_eff;
	t->h_f[t->h_head] = f;
	if (t->h_n < HAV_TUNER_HISTORY)
		t->h_n++;
}

/* the effective pressure at t_ref, and whether the pressure and f_op were steady over
 * [t_ref - span, t_ref + span] (relative f_I and f_op change below learn_steady) */
static int hist_at(const hav_tuner *t, double t_ref, double span, double *p_out)
{
	double lmin = INFINITY, lmax = -INFINITY, fmn = INFINITY, fmx = -INFINITY;
	double best = INFINITY;
	int seen = 0, oldest_ok = 0;
	for (unsigned i = 0; i < t->h_n; i++) {
		unsigned k = (t->h_head + HAV_TUNER_HISTORY - i) % HAV_TUNER_HISTORY;
		double dt = t->h_t[k] - t_ref;
		if (fabs(dt) < best) {
			best = fabs(dt);
			*p_out = t->h_p[k];
		}
		if (fabs(dt) <= span) {
			double l = map_l_at(t, t->h_p[k]);
			lmin = fmin(lmin, l);
			lmax = fmax(lmax, l);
			if (!fin(t->h_f[k]))
				return 0;
			fmn = fmin(fmn, t->h_f[k]);
			fmx = fmax(fmx, t->h_f[k]);
			seen++;
		}
		if (dt < -span)
			oldest_ok = 1;
	}
	if (!seen || !oldest_ok)
		return 0;
	return lmax - lmin <= t->p.learn_steady && log(fmx / fmn) <= 2.0 * t->p.learn_steady;
}

static void learn(hav_tuner *t, double pa, double lf_meas)
{
	double r = lf_meas - map_l_at(t, pa);
	/* a recursive mean while little has been learned (the first measurement replaces the
	 * nominal guess), then the forgetting gain learn_gain, which lets it follow a drift */
	double g = fmax(t->p.learn_gain, 1.0 / (1.0 + (double)t->learned / 4.0));
	double wg = t->p.learn_global, s = t->p.learn_width_pa;
	for (int j = 0; j < HAV_TUNER_MAP_NODES; j++) {
		double d = (t->node_p[j] - pa) / s;
		double w = wg + (1.0 - wg) * exp(-0.5 * d * d);
		t->map_l[j] = clampd(t->map_l[j] + g * w * r, t->nom_l[j] - MAP_SPAN,
				     t->nom_l[j] + MAP_SPAN);
	}
	t->learned++;
}

int hav_tuner_override(hav_tuner *t, int mode, double pressure_pa)
{
	if (!t || mode < HAV_TUNER_OVERRIDE_NONE || mode > HAV_TUNER_OVERRIDE_OFF)
		return -EINVAL;
	if (mode == HAV_TUNER_OVERRIDE_PRESSURE && !fin(pressure_pa))
		return -EINVAL;
	t->override_mode = mode;
	/* an operator's command acknowledges a latched actuator fault */
	t->act_latched = t->act_dev = t->act_dev_reads = 0;
	t->act_dev_time = 0.0;
	if (mode == HAV_TUNER_OVERRIDE_PRESSURE)
		t->override_p = clampd(pressure_pa, t->p.actuator.p_min, t->p.actuator.p_max);
	return 0;
}

/* ---- supervisor ---------------------------------------------------------------------- */

static int mode_is_on(int mode)
{
	return mode == HAV_TUNER_TRACKING || mode == HAV_TUNER_HOLD;
}

void hav_tuner_sup_init(hav_tuner_sup_state *s)
{
	if (!s)
		return;
	s->mode = HAV_TUNER_IDLE;
	s->settle_pending = 0;
	s->on_time = s->coh_ok_time = s->fault_clear_time = 0.0;
	s->proven = 0.0;
}

/* FAULT while a flag is set, and fault_clear_s after */
static int sup_fault(const hav_tuner_params *p, hav_tuner_sup_state *s,
		     const hav_tuner_sup_input *in, int mode)
{
	if (in->fault) {
		s->fault_clear_time = 0.0;
		return HAV_TUNER_FAULT;
	}
	if (mode == HAV_TUNER_FAULT) {
		s->fault_clear_time += in->dt_s;
		if (s->fault_clear_time >= p->fault_clear_s)
			return HAV_TUNER_SWITCHED_OFF;
	}
	return mode;
}

/* switching on and off on a valid f_op: on at on_ratio f_MT, off below off_ratio f_MT (the
 * hysteresis), or below keep_ratio f_MT while a coherent settled |T| < keep_t shows the tuned
 * state beating the stiff one (|T| > 1 below its f_MT), whatever the map's f_MT says */
static int sup_switch(const hav_tuner_params *p, hav_tuner_sup_state *s,
		      const hav_tuner_sup_input *in, int mode)
{
	if (mode_is_on(mode)) {
		if (in->t_valid && in->t_coh >= p->coh_min && !s->settle_pending)
			s->proven = in->t_mag < p->keep_t ? 1.0 : 0.0;
		double r_off = s->proven > 0.0 ? p->keep_ratio : p->off_ratio;
		if (in->f_sw_hz < r_off * in->f_mt_hz) {
			mode = HAV_TUNER_SWITCHED_OFF;
			s->on_time = 0.0;
		}
		return mode;
	}
	s->on_time = in->f_sw_hz >= p->on_ratio * in->f_mt_hz ? s->on_time + in->dt_s : 0.0;
	if (s->on_time >= p->on_confirm_s && in->valid_time_s >= p->on_confirm_s)
		return HAV_TUNER_HOLD; /* resolved to TRACKING by sup_coherence */
	return HAV_TUNER_SWITCHED_OFF;
}

/* TRACKING <-> HOLD on the coherence, with hysteresis */
static int sup_coherence(const hav_tuner_params *p, hav_tuner_sup_state *s,
			 const hav_tuner_sup_input *in, int mode)
{
	int good = in->t_valid && in->t_coh >= p->coh_min;
	s->coh_ok_time = in->t_valid && in->t_coh >= p->coh_min + p->coh_hyst
			 ? s->coh_ok_time + in->dt_s : 0.0;
	if (!good)
		return HAV_TUNER_HOLD;
	if (mode == HAV_TUNER_TRACKING || s->coh_ok_time >= 0.1)
		return HAV_TUNER_TRACKING;
	return mode;
}

/* the modes below FAULT: override, tracker dropout (grace_s, then idle_s), switching */
static int sup_automatic(const hav_tuner_params *p, hav_tuner_sup_state *s,
			 const hav_tuner_sup_input *in, int mode)
{
	if (in->override_mode == HAV_TUNER_OVERRIDE_PRESSURE)
		return HAV_TUNER_MANUAL;
	if (in->override_mode == HAV_TUNER_OVERRIDE_OFF) {
		s->on_time = 0.0;
		return HAV_TUNER_SWITCHED_OFF;
	}
	if (!in->f_valid) {
		s->on_time = 0.0;
		if (in->invalid_time_s >= p->idle_s)
			return HAV_TUNER_IDLE;
		if (in->invalid_time_s >= p->grace_s || mode == HAV_TUNER_MANUAL)
			return mode == HAV_TUNER_IDLE ? HAV_TUNER_IDLE : HAV_TUNER_SWITCHED_OFF;
		return mode; /* a short dropout holds */
	}
	mode = sup_switch(p, s, in, mode);
	return mode_is_on(mode) ? sup_coherence(p, s, in, mode) : mode;
}

int hav_tuner_supervise(const hav_tuner_params *p, hav_tuner_sup_state *s,
			const hav_tuner_sup_input *in)
{
	if (!p || !s || !in)
		return -EINVAL;
	int prev = s->mode;
	int mode = sup_fault(p, s, in, prev);
	if (mode != HAV_TUNER_FAULT)
		mode = sup_automatic(p, s, in, mode);
	if (mode_is_on(mode) && !mode_is_on(prev))
		s->settle_pending = 1;
	if (!mode_is_on(mode)) {
		s->settle_pending = 0;
		s->proven = 0.0;
	}
	if (s->proven > 0.0)
		s->proven -= in->dt_s;
	s->mode = mode;
	return mode;
}

/* ---- execute, phase by phase ----------------------------------------------------------- */

/* one block's inputs as the phases use them */
struct sane {
	double dt;    /* s, (0, 1] */
	int fv, tv;   /* f_op valid; T valid (and f_op valid) */
	double age;   /* age of f_op, s, 0..2 */
	double delay; /* age of T, s, 0..1 */
};

/* input sanitising: non-finite, out-of-range or contradictory counts as invalid */
static void sanitise(hav_tuner *t, const hav_tuner_input *in, struct sane *s)
{
	const hav_tuner_params *p = &t->p;
	s->dt = fin(in->dt_s) && in->dt_s > 0.0 ? fmin(in->dt_s, 1.0) : 0.01;
	s->fv = in->f_valid && fin(in->f_op_hz) && in->f_op_hz >= p->f_min_hz &&
		in->f_op_hz <= p->f_max_hz;
	s->tv = in->t_valid && s->fv && fin(in->t_re) && fin(in->t_im) && fin(in->t_coh) &&
		in->t_coh >= 0.0 && in->t_coh <= 1.0 + 1e-9 && fin(in->t_f_hz) &&
		in->t_f_hz > 0.0 && fabs(log(in->t_f_hz / in->f_op_hz)) < 0.1 &&
		fabs(in->t_re) < 1e3 && fabs(in->t_im) < 1e3;
	if ((in->f_valid && !s->fv) || (in->t_valid && !s->tv))
		t->rejected++;
	s->age = fin(in->f_age_s) ? clampd(in->f_age_s, 0.0, 2.0) : 0.0;
	s->delay = fin(in->t_delay_s) ? clampd(in->t_delay_s, 0.0, 1.0) : 0.25;
}

/* effective pressure: measured when plausible, else the nominal lag of the commands; and the
 * commands through a lag of half and of twice the nominal one (a healthy actuator's pressure
 * lies between the two) */
static void pressure_model(hav_tuner *t, const hav_tuner_input *in, double dt)
{
	const hav_actuator_params *a = &t->p.actuator;
	double lag = a->tau > 0.0 ? -expm1(-dt / a->tau) : 1.0;
	t->p_fast += (t->p_cmd - t->p_fast) * (a->tau > 0.0 ? -expm1(-2.0 * dt / a->tau) : 1.0);
	t->p_slow += (t->p_cmd - t->p_slow) * (a->tau > 0.0 ? -expm1(-0.5 * dt / a->tau) : 1.0);
	if (fin(in->pressure_pa) && in->pressure_pa >= a->p_min - 1.0 &&
	    in->pressure_pa <= a->p_max * 1.1 + 1.0)
		t->p_eff = clampd(in->pressure_pa, a->p_min, a->p_max);
	else
		t->p_eff += (t->p_cmd - t->p_eff) * lag;
}

/* actuator watch: an actuator that does not follow its commands (stuck valve, leak,
 * over-pressure): a measured pressure (any finite one, in range or not) outside what the
 * commands give through any lag from half to twice the nominal one, by more than
 * act_fault_pa / act_fault_rel, for act_fault_s; the verdict of the last reading holds
 * between readings (a sensor slower than the calls), for at most act_fault_s without one, and
 * it takes two deviating readings in a row. Latched until reset or an override command. */
static void actuator_watch(hav_tuner *t, const hav_tuner_input *in, double dt)
{
	const hav_tuner_params *p = &t->p;
	t->act_since_reading += dt;
	if (fin(in->pressure_pa)) {
		double lo = fmin(t->p_fast, t->p_slow), hi = fmax(t->p_fast, t->p_slow);
		double tol = fmax(p->act_fault_pa, p->act_fault_rel * hi);
		t->act_dev = in->pressure_pa < lo - tol || in->pressure_pa > hi + tol;
		t->act_dev_reads = t->act_dev ? t->act_dev_reads + 1 : 0;
		t->act_since_reading = 0.0;
	} else if (t->act_since_reading >= p->act_fault_s) {
		t->act_dev = 0;
		t->act_dev_reads = 0;
	}
	t->act_dev_time = t->act_dev ? t->act_dev_time + dt : 0.0;
	/* two readings at least: one taken in a healthy transient is not a verdict */
	if (t->act_dev_time >= p->act_fault_s && t->act_dev_reads >= 2 && !t->act_latched) {
		t->act_latched = 1;
		t->actuator_faults++;
	}
}

/* one fresh estimate f into the alpha-beta filter (see fop_filter) */
static void fop_update(hav_tuner *t, double f)
{
	const hav_tuner_params *p = &t->p;
	double d_t = clampd(t->since_est, 0.005, 0.2);
	double pred = fin(t->lvl) ? t->lvl + t->slope * d_t : NAN;
	double d = f - pred;
	if (!t->have_f || !fin(pred) || fabs(d) > p->step_reset * f) {
		t->lvl = f;
		t->slope = 0.0;
		t->innov = 0.0;
		t->fast_left = t->have_f ? p->maneuver_hold_s : 0.0;
	} else {
		t->innov += 0.15 * (d - t->innov);
		if (fabs(t->innov) > p->maneuver * f)
			t->fast_left = p->maneuver_hold_s;
		double w = 2.0 * M_PI * (t->fast_left > 0.0 ? p->band_fast_hz : p->band_slow_hz);
		double al = fmin(1.0, 1.4 * w * d_t), be = fmin(1.0, w * w * d_t * d_t);
		t->lvl = pred + al * d;
		t->slope = clampd(t->slope + be * d / d_t, -p->slope_max_hz_s, p->slope_max_hz_s);
	}
	t->since_est = 0.0;
}

/* operating frequency: an alpha-beta (level + slope) filter updated on every fresh estimate.
 * Its band is slow at steady state (the cycle jitter of PHYSICS.md section 4 wanders f_op
 * ~1 % with a correlation time shorter than the tracker's and the actuator's delays:
 * following it only adds pressure ripple) and fast while f_op manoeuvres (innovations
 * persistently above `maneuver`); a jump beyond `step_reset` restarts it on the new value.
 * Also the validity timers of the supervisor and the history of p_eff and f_op. */
static void fop_filter(hav_tuner *t, double f, const struct sane *s)
{
	if (s->fv) {
		t->since_est += s->dt;
		if (!t->have_f || f != t->f_last || s->age < t->age_prev || t->since_est >= 0.1)
			fop_update(t, f);
		t->f_last = f;
		t->have_f = 1;
		t->age_prev = s->age;
		t->valid_time += s->dt;
		t->invalid_time = 0.0;
	} else {
		t->valid_time = 0.0;
		t->invalid_time += s->dt;
		if (t->invalid_time >= t->p.grace_s) {
			t->have_f = 0;
			t->lvl = NAN;
			t->slope = 0.0;
		}
	}
	if (t->fast_left > 0.0)
		t->fast_left -= s->dt;
	hist_push(t, t->p_eff, s->fv ? f : NAN);
}

/* while switched off: the stiff state's f_I from the measured T (as f_i_from_t does for the
 * tuned state) against the nominal model's at the same frequency (the rubber's stiffness
 * rises with frequency, so the stiff state measured at a low f_op is softer than at its own
 * f_I), once the effective pressure has been within 5 % of the switch-off pressure for twice
 * the estimate's span; averaged over ~0.5 s of such estimates */
static void stiff_measure(hav_tuner *t, const hav_tuner_input *in, const struct sane *s)
{
	const double off = t->p.actuator.off;
	t->stiff_time = fabs(t->p_eff - off) <= 0.05 * off ? t->stiff_time + s->dt : 0.0;
	if (mode_is_on(t->sup.mode) || !s->tv || !(in->t_coh >= t->p.coh_min) ||
	    t->stiff_time < 2.0 * s->delay)
		return;
	double fs_m;
	double fi = f_i_from_t(t, in->t_f_hz, in->t_re + I * in->t_im, &fs_m);
	double k_nom = t->r_off * hav_plant_stiffness_at(&t->p.plant, in->t_f_hz);
	if (!(fin(fi) && fi > 0.0 && k_nom > 0.0 && fin(k_nom)))
		return;
	double dev = log(2.0 * M_PI * fi) - 0.5 * log(k_nom / t->meq3);
	t->ts_dev = fin(t->ts_dev) ? t->ts_dev + -expm1(-s->dt / 0.5) * (dev - t->ts_dev) : dev;
}

/* the feed-forward of a valid f_op (all NAN without one) */
struct ff {
	double lf_target; /* ln f_I aimed at: the level predicted by the estimate's age plus the
			   * nominal pneumatic lag, detuned, trimmed */
	double p_ff;      /* its pressure */
	double p_now;     /* the pressure tuned to the present f_op (for its f_MT) */
};

static void feed_forward(const hav_tuner *t, double f, const struct sane *s, struct ff *ff)
{
	ff->lf_target = ff->p_ff = ff->p_now = NAN;
	if (!(s->fv && fin(t->lvl)))
		return;
	double h = fmin(s->age + t->p.actuator.tau, t->p.predict_max_s);
	double f_pred = clampd(t->lvl + t->slope * h, 0.85 * f, 1.15 * f);
	ff->lf_target = log(f_pred * detune_at(t, f_pred)) + t->trim;
	ff->p_ff = invert(t, ff->lf_target);
	ff->p_now = invert(t, log(f * detune_at(t, f)) + t->trim);
}

/* The switch-on decision's prior before the map has learned anything: the share
 * learn_global (the map's own share of a measurement that is applied everywhere) of the
 * stiff state's measured log-frequency deviation from the nominal curve. The same rubber
 * ring carries the stiff and the tuned state, so a stiff state stiffer than nominal says the
 * tuned one is likely stiffer too (its f_MT higher, its |T| at a low f_op worse); the rest of
 * the deviation is the actuator's stiffening branch, which the tuned state does not share.
 * 0 once the map has measurements of its own, or without a stiff measurement. */
static double stiff_prior(const hav_tuner *t)
{
	if (t->learned > 0 || !fin(t->ts_dev))
		return 0.0;
	return t->p.learn_global * t->ts_dev;
}

/* the supervisor's inputs from this block; counts the switch-ons */
static int supervise(hav_tuner *t, const hav_tuner_input *in, const struct sane *s,
		     const struct ff *ff)
{
	/* switching compares the filtered f_op level (the cycle jitter of the latest estimate
	 * would keep resetting the confirmation near the line) with f_MT of the state tuned to
	 * the present f_op; not of the predicted one, which leads a ramp */
	hav_tuner_sup_input si = {
		.dt_s = s->dt,
		.fault = (in->faults & (HAV_TUNER_FAULT_SENSOR | HAV_TUNER_FAULT_ACTUATOR)) ||
			 t->act_latched,
		.override_mode = t->override_mode,
		.f_valid = s->fv,
		.valid_time_s = t->valid_time,
		.invalid_time_s = t->invalid_time,
		.f_sw_hz = fin(t->lvl) ? t->lvl : in->f_op_hz,
		.f_mt_hz = s->fv ? exp(map_l_at(t, ff->p_now) + stiff_prior(t)) * t->mt_over_i : NAN,
		.t_valid = s->tv,
		.t_coh = in->t_coh,
		.t_mag = hypot(in->t_re, in->t_im),
	};
	int prev = t->sup.mode;
	int mode = hav_tuner_supervise(&t->p, &t->sup, &si);
	if (mode_is_on(mode) && !mode_is_on(prev))
		t->switch_ons++;
	return mode;
}

/* the phase trim: a slow integrator on e, fed only the small residual once the map has taken
 * the bulk (while |e| is large the map is still learning, and integrating it here as well
 * would only wind the trim up: it then unwinds at trim_gain, seconds of bias); anti-windup:
 * no integration into a saturated pressure */
static void trim_update(hav_tuner *t, double e, double dt)
{
	const hav_tuner_params *p = &t->p;
	double p_lo = t->node_p[0];
	double p_hi = invert(t, -INFINITY);
	int sat_hi = e > 0.0 && t->p_cmd >= p_hi - 0.5;
	int sat_lo = e < 0.0 && t->p_cmd <= p_lo + 0.5;
	if (!sat_hi && !sat_lo && fabs(e) < p->trim_band)
		t->trim = clampd(t->trim - p->trim_gain * dt * e, -p->trim_max, p->trim_max);
}

/* measurement, learning and trim (TRACKING only: frozen in HOLD, gamma^2 < coh_min) */
static void learn_trim(hav_tuner *t, const hav_tuner_input *in, const struct sane *s, int mode)
{
	const hav_tuner_params *p = &t->p;
	t->last_e = NAN;
	if (!(mode == HAV_TUNER_TRACKING && s->tv && in->t_coh >= p->coh_min))
		return;
	double fs_m = NAN;
	double fi = f_i_from_t(t, in->t_f_hz, in->t_re + I * in->t_im, &fs_m);
	if (!(fin(fi) && fi > 0.5 * exp(t->nom_l[HAV_TUNER_MAP_NODES - 1]) &&
	      fi < 2.0 * exp(t->nom_l[0])))
		return; /* not observable, or beyond what the map may learn */
	double e = log(fi / (in->t_f_hz * detune_at(t, in->t_f_hz)));
	t->last_e = e;
	double p_then = NAN;
	/* pair the estimate with the pressure it was made at; while the pressure or f_op moved
	 * within the averaging span (the actuator's transient after a switch-on, a step)
	 * neither the map nor the trim may use it */
	int steady = hist_at(t, t->t_s - s->delay, 0.12, &p_then) &&
		     fabs(map_l_at(t, t->p_eff) - map_l_at(t, t->p_cmd)) <= p->learn_steady / 3.0;
	if (!steady)
		return;
	if (p_then <= t->p_top)
		learn(t, p_then, log(fi));
	if (fs_m >= 0.1 && fs_m <= 10.0)
		t->fscale += -expm1(-s->dt / p->damp_tau_s) * (fs_m - t->fscale);
	trim_update(t, e, s->dt);
}

/* A correction of the tuned command (TRACKING/HOLD after the switch-on), with the valve's
 * wear in mind: the command moves only when the map puts its f_I more than deadband_lf (log
 * frequency) off the target's and by deadband_pa at least; then it goes all the way to the
 * target, rate-limited (a slew, once begun, goes on until it arrives). Near the least |T| the
 * penalty is quadratic in the f_I error (1.5 %: hundredths of a dB), the wear linear in the
 * moves (bench/bench_tuner.sh prints the trade-off). A move that continues the last one's
 * direction within deadband_hold_s waits unless it is deadband_far bands off: where the map
 * learns its way along a curve whose slope it has wrong (each move lands where the map says
 * the target is, the measurement there moves the map on by a dead band), or follows a drift,
 * the valve makes one whole move a second instead of a staircase of dead-band steps; a
 * reversal is not held (holding it would only lengthen a hunt's half-period), nor a large
 * error (a step of f_op), nor anything while f_op manoeuvres (the f_op filter's fast band:
 * then the moves follow f_op, and holding them costs penalty, not wear). */
static double command_tuned(hav_tuner *t, double p_ff, double dt)
{
	const hav_tuner_params *p = &t->p;
	double d = p_ff - t->p_cmd, lim = p->rate_pa_s * dt;
	double e_lf = fabs(map_l_at(t, p_ff) - map_l_at(t, t->p_cmd));
	int dir = (d > 0.0) - (d < 0.0);

	if (!t->slewing && (fabs(d) < p->deadband_pa || e_lf < p->deadband_lf))
		return t->p_cmd;
	if (!t->slewing && dir == t->moved_dir && t->t_s - t->moved_t < p->deadband_hold_s &&
	    e_lf < p->deadband_far * p->deadband_lf && !(t->fast_left > 0.0))
		return t->p_cmd;
	t->moved_t = t->t_s;
	t->moved_dir = dir;
	t->slewing = fabs(d) > lim;
	return t->p_cmd + clampd(d, -lim, lim);
}

/* The switch-on descent: from the stiff state the effective pressure has to come down
 * through the stiffening branch, where the lag drags f_MT through f_op (section 5). The
 * quickest way down through a first-order lag is the lowest command (p_min) until one block
 * more would pass the feed-forward, then the command that lands on it in that block
 * (p' = c + (p - c) e^(-dt/tau), solved for c, with the nominal tau); then the feed-forward
 * and its corrections as usual. */
static double descend(hav_tuner *t, double p_ff, double dt)
{
	const hav_actuator_params *a = &t->p.actuator;
	double d = a->tau > 0.0 ? exp(-dt / a->tau) : 0.0;
	double c = d < 1.0 ? (p_ff - t->p_eff * d) / (1.0 - d) : p_ff;
	if (t->descending == 2 || t->p_eff <= p_ff || c >= p_ff) {
		t->descending = 0; /* landed: the feed-forward itself, no slew from the landing */
		return p_ff;
	}
	if (c > a->p_min) { /* the landing block */
		t->descending = 2;
		return c;
	}
	return a->p_min;
}

/* the command: the safe pressure in FAULT, the operator's in MANUAL, the descent to the
 * feed-forward at a switch-on, then the corrections of command_tuned; the stiff state else */
static double command(hav_tuner *t, int mode, int on_before, int fv, double p_ff, double dt)
{
	const hav_tuner_params *p = &t->p;
	double cmd;
	switch (mode) {
	case HAV_TUNER_FAULT:
		cmd = p->p_safe_pa;
		break;
	case HAV_TUNER_MANUAL:
		cmd = t->override_p;
		break;
	case HAV_TUNER_TRACKING:
	case HAV_TUNER_HOLD:
		if (!on_before)
			t->descending = fin(p_ff) && t->p_eff > p_ff;
		if (fin(p_ff))
			t->desc_to = p_ff;
		if (t->descending)
			cmd = descend(t, t->desc_to, dt); /* a dropout meanwhile: the last target */
		else if (!on_before)
			cmd = fin(p_ff) ? p_ff : t->p_cmd;
		else if (!fv || !fin(p_ff))
			cmd = t->p_cmd; /* tracker dropout: hold */
		else
			cmd = command_tuned(t, p_ff, dt);
		break;
	default:
		cmd = p->actuator.off;
		break;
	}
	if (!fin(cmd))
		cmd = p->p_safe_pa;
	cmd = clampd(cmd, p->actuator.p_min, p->actuator.p_max);
	if (!mode_is_on(mode) || !on_before)
		t->slewing = 0;
	if (!mode_is_on(mode)) {
		t->descending = 0;
		t->moved_dir = 0;
	}
	return cmd;
}

/* the set-point of the block; restart_estimate once the switch-on transient has settled */
static void setpoint_make(hav_tuner *t, int mode, double f, const struct sane *s,
			  double lf_target, hav_tuner_setpoint *out)
{
	const hav_tuner_params *p = &t->p;
	out->mode = mode;
	out->pressure_pa = t->p_cmd;
	out->f_op_hz = s->fv ? f : NAN;
	out->target_f_i_hz = mode_is_on(mode) && fin(lf_target) ? exp(lf_target) : NAN;
	out->restart_estimate = 0;
	if (t->sup.settle_pending &&
	    fabs(map_l_at(t, t->p_eff) - map_l_at(t, t->p_cmd)) <= p->learn_steady &&
	    t->p_eff <= t->p_top) {
		out->restart_estimate = 1;
		t->sup.settle_pending = 0;
	}
	double learned = 1.0 - exp(-(double)t->learned / 50.0);
	out->confidence = mode == HAV_TUNER_TRACKING ? clampd(t->coh_s, 0.0, 1.0) * learned
			  : mode == HAV_TUNER_HOLD   ? 0.5 * clampd(t->coh_s, 0.0, 1.0) * learned
						     : 0.0;
}

int hav_tuner_execute(hav_tuner *t, const hav_tuner_input *in_, hav_tuner_setpoint *out)
{
	if (!t || !out)
		return -EINVAL;
	static const hav_tuner_input none = { .dt_s = 0.01, .f_op_hz = NAN, .pressure_pa = NAN };
	const hav_tuner_input *in = in_ ? in_ : &none;
	t->calls++;
	struct sane s;
	sanitise(t, in, &s);
	t->t_s += s.dt;
	pressure_model(t, in, s.dt);
	actuator_watch(t, in, s.dt);
	fop_filter(t, in->f_op_hz, &s);
	struct ff ff;
	feed_forward(t, in->f_op_hz, &s, &ff);
	if (s.tv)
		t->coh_s += (in->t_coh - t->coh_s) * -expm1(-s.dt / 0.1);
	stiff_measure(t, in, &s);
	int on_before = mode_is_on(t->sup.mode);
	int mode = supervise(t, in, &s, &ff);
	learn_trim(t, in, &s, mode);
	t->p_cmd = command(t, mode, on_before, s.fv, ff.p_ff, s.dt);
	setpoint_make(t, mode, in->f_op_hz, &s, ff.lf_target, out);
	return 0;
}

int hav_tuner_stats_get(const hav_tuner *t, hav_tuner_stats *s)
{
	if (!t || !s)
		return -EINVAL;
	s->calls = t->calls;
	s->learned = t->learned;
	s->rejected = t->rejected;
	s->switch_ons = t->switch_ons;
	s->actuator_faults = t->actuator_faults;
	s->trim = t->trim;
	s->last_error = t->last_e;
	s->p_effective_pa = t->p_eff;
	s->damp_scale = t->fscale;
	return 0;
}

const char *hav_tuner_mode_name(int mode)
{
	static const char *const n[] = { "idle", "switched_off", "tracking", "hold", "fault",
					 "manual" };
	return mode >= 0 && mode <= HAV_TUNER_MANUAL ? n[mode] : "?";
}

/* ---- state blob ----------------------------------------------------------------------- */

static void put_u32(unsigned char *b, uint32_t v)
{
	for (int i = 0; i < 4; i++)
		b[i] = (unsigned char)(v >> (8 * i));
}

static uint32_t get_u32(const unsigned char *b)
{
	uint32_t v = 0;
	for (int i = 0; i < 4; i++)
		v |= (uint32_t)b[i] << (8 * i);
	return v;
}

static void put_f64(unsigned char *b, double d)
{
	uint64_t v;
	memcpy(&v, &d, sizeof v);
	for (int i = 0; i < 8; i++)
		b[i] = (unsigned char)(v >> (8 * i));
}

static double get_f64(const unsigned char *b)
{
	uint64_t v = 0;
	for (int i = 0; i < 8; i++)
		v |= (uint64_t)b[i] << (8 * i);
	double d;
	memcpy(&d, &v, sizeof d);
	return d;
}

/* layout: 0 magic[8] | 8 version u32 | 12 nodes u32 | 16 fingerprint f64[4] | 48 map f64[24]
 * | 240 trim f64 | 248 learned u32 (saturating) | 252 crc32 of bytes 0..251 */
#define OFF_VER 8
#define OFF_NODES 12
#define OFF_FP 16
#define OFF_MAP 48
#define OFF_TRIM (OFF_MAP + 8 * HAV_TUNER_MAP_NODES)
#define OFF_LEARNED (OFF_TRIM + 8)
#define OFF_FSCALE (OFF_LEARNED + 4)
#define OFF_CRC (OFF_FSCALE + 8)

_Static_assert(OFF_CRC + 4 == HAV_TUNER_STATE_SIZE, "state blob layout");

int hav_tuner_state_save(const hav_tuner *t, void *buf, size_t len)
{
	if (!t || !buf)
		return -EINVAL;
	if (len < HAV_TUNER_STATE_SIZE)
		return -ENOSPC;
	unsigned char *b = buf;
	memset(b, 0, HAV_TUNER_STATE_SIZE);
	memcpy(b, STATE_MAGIC, 8);
	put_u32(b + OFF_VER, HAV_TUNER_STATE_VERSION);
	put_u32(b + OFF_NODES, HAV_TUNER_MAP_NODES);
	for (int i = 0; i < 4; i++)
		put_f64(b + OFF_FP + 8 * i, t->fp[i]);
	for (int j = 0; j < HAV_TUNER_MAP_NODES; j++)
		put_f64(b + OFF_MAP + 8 * j, t->map_l[j]);
	put_f64(b + OFF_TRIM, t->trim);
	put_u32(b + OFF_LEARNED, t->learned > 0xffffffffu ? 0xffffffffu : (uint32_t)t->learned);
	put_f64(b + OFF_FSCALE, t->fscale);
	put_u32(b + OFF_CRC, hav_crc32(b, OFF_CRC));
	return (int)HAV_TUNER_STATE_SIZE;
}

int hav_tuner_state_load(hav_tuner *t, const void *buf, size_t len)
{
	if (!t || !buf || len != HAV_TUNER_STATE_SIZE)
		return -EINVAL;
	const unsigned char *b = buf;
	if (memcmp(b, STATE_MAGIC, 8) != 0)
		return -EINVAL;
	if (get_u32(b + OFF_CRC) != hav_crc32(b, OFF_CRC))
		return -EINVAL;
	if (get_u32(b + OFF_VER) != HAV_TUNER_STATE_VERSION)
		return -EPROTONOSUPPORT;
	if (get_u32(b + OFF_NODES) != HAV_TUNER_MAP_NODES)
		return -EINVAL;
	for (int i = 0; i < 4; i++) {
		double v = get_f64(b + OFF_FP + 8 * i);
		if (!fin(v) || fabs(v - t->fp[i]) > 1e-9 * fmax(1.0, fabs(t->fp[i])))
			return -ESTALE;
	}
	double m[HAV_TUNER_MAP_NODES];
	for (int j = 0; j < HAV_TUNER_MAP_NODES; j++) {
		m[j] = get_f64(b + OFF_MAP + 8 * j);
		if (!fin(m[j]) || fabs(m[j] - t->nom_l[j]) > MAP_SPAN + 1e-12)
			return -EINVAL;
	}
	double trim = get_f64(b + OFF_TRIM);
	if (!fin(trim) || fabs(trim) > t->p.trim_max + 1e-12)
		return -EINVAL;
	double fscale = get_f64(b + OFF_FSCALE);
	if (!fin(fscale) || fscale < 0.1 || fscale > 10.0)
		return -EINVAL;
	memcpy(t->map_l, m, sizeof m);
	t->trim = trim;
	t->fscale = fscale;
	t->learned = get_u32(b + OFF_LEARNED);
	return 0;
}

void hav_tuner_destroy(hav_tuner *t)
{
	free(t);
}
