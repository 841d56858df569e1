// SPDX-License-Identifier: MIT
// Pneumatic actuator of the absorber: air pressure above the diaphragm -> stiffness, with lag.
#include "actuator.h"
#include "rng.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

struct hav_actuator {
	hav_actuator_params p;
	double alpha; /* 1 - exp(-dt/tau) */
	double cmd;
	double pressure;
	double dt, t; /* tick, s; time since create/reset, s */
};

void hav_actuator_params_default(hav_actuator_params *p)
{
	p->p_min = 0.0;
	p->p_max = 45e3;
	p->knee = 680.0;
	p->soft_ratio = (26.0 / 34.0) * (26.0 / 34.0); /* thesis fig. 5.29: f_I 34 -> 26 Hz */
	p->off = 40e3;
	p->off_ratio = 1.18e6 / 340e3; /* thesis section 5.6 (1.18 MN/m, printed "GN/m") */
	p->shape = 8.0;
	p->tau = 0.1;
	p->stuck_s = 0.0;
}

static int fail(char *err, size_t errlen, const char *msg)
{
	if (err && errlen)
		snprintf(err, errlen, "%s", msg);
	return -EINVAL;
}

int hav_actuator_params_check(const hav_actuator_params *p, char *err, size_t errlen)
{
	if (!p)
		return fail(err, errlen, "actuator: no parameters");
	if (!(isfinite(p->p_min) && p->p_min >= 0.0))
		return fail(err, errlen, "p_min: must be >= 0 Pa");
	if (!(isfinite(p->p_max) && p->p_max > p->p_min))
		return fail(err, errlen, "p_max: must be > p_min (Pa)");
	if (!(isfinite(p->knee) && p->knee > 0.0))
		return fail(err, errlen, "knee: must be > 0 Pa");
	if (!(p->soft_ratio > 0.0 && p->soft_ratio <= 1.0))
		return fail(err, errlen, "soft_ratio: must be in (0, 1]");
	if (!(isfinite(p->off) && p->off > p->knee))
		return fail(err, errlen, "off: must be > knee (Pa)");
	if (!(isfinite(p->off_ratio) && p->off_ratio >= 1.0))
		return fail(err, errlen, "off_ratio: must be >= 1");
	if (!(isfinite(p->shape) && p->shape >= 1.0))
		return fail(err, errlen, "shape: must be >= 1");
	if (!(isfinite(p->tau) && p->tau >= 0.0))
		return fail(err, errlen, "tau: must be >= 0 s");
	if (!(isfinite(p->stuck_s) && p->stuck_s >= 0.0))
		return fail(err, errlen, "stuck: must be >= 0 s");
	return 0;
}

double hav_actuator_ratio(const hav_actuator_params *a, double p_pa)
{
	if (hav_actuator_params_check(a, NULL, 0) != 0 || isnan(p_pa))
		return NAN;
	if (p_pa <= 0.0)
		return 1.0;
	if (p_pa <= a->knee) {
		double u = p_pa / a->knee;
		return 1.0 - (1.0 - a->soft_ratio) * u * (2.0 - u);
	}
	if (p_pa >= a->off)
		return a->off_ratio;
	double v = (p_pa - a->knee) / (a->off - a->knee);
	double h = 1.0 - pow(1.0 - v, a->shape);
	return a->soft_ratio + (a->off_ratio - a->soft_ratio) * h * h;
}

double hav_actuator_pressure_for_ratio(const hav_actuator_params *a, double ratio)
{
	if (hav_actuator_params_check(a, NULL, 0) != 0 || isnan(ratio))
		return NAN;
	if (a->soft_ratio >= 1.0 || ratio >= 1.0)
		return 0.0;
	if (ratio <= a->soft_ratio)
		return a->knee;
	/* 1 - (1-s) u(2-u) = r  ->  (1-u)^2 = (r - s)/(1 - s) */
	double q = (ratio - a->soft_ratio) / (1.0 - a->soft_ratio);
	return a->knee * (1.0 - sqrt(q));
}

int hav_actuator_params_perturb(const hav_actuator_params *nominal, uint64_t seed, double amount,
				hav_actuator_params *out)
{
	if (!out || hav_actuator_params_check(nominal, NULL, 0) != 0 ||
	    !(amount >= 0.0 && amount <= 0.5))
		return -EINVAL;
	*out = *nominal;
	uint64_t s = seed ^ 0x68617674756e65ull;
	out->knee = nominal->knee * hav_rng_perturb_factor(&s, amount);
	/* perturb the f_I shift (1 - ratio), not the ratio, so the branch stays a softening */
	out->soft_ratio = 1.0 - (1.0 - nominal->soft_ratio) * hav_rng_perturb_factor(&s, amount);
	out->off_ratio = fmax(1.0, nominal->off_ratio * hav_rng_perturb_factor(&s, amount));
	out->off = fmax(out->knee * 1.5, nominal->off * hav_rng_perturb_factor(&s, amount));
	out->tau = nominal->tau * hav_rng_perturb_factor(&s, amount);
	return hav_actuator_params_check(out, NULL, 0);
}

hav_actuator *hav_actuator_create(const hav_actuator_params *a, double dt_s)
{
	if (hav_actuator_params_check(a, NULL, 0) != 0 || !(isfinite(dt_s) && dt_s > 0.0)) {
		errno = EINVAL;
		return NULL;
	}
	hav_actuator *act = calloc(1, sizeof *act);
	if (!act) {
		errno = ENOMEM;
		return NULL;
	}
	act->p = *a;
	act->alpha = a->tau > 0.0 ? -expm1(-dt_s / a->tau) : 1.0;
	act->dt = dt_s;
	hav_actuator_reset(act);
	return act;
}

void hav_actuator_reset(hav_actuator *act)
{
	act->cmd = act->p.p_min;
	act->pressure = act->p.p_min;
	act->t = 0.0;
}

static double clamp_cmd(const hav_actuator *act, double p)
{
	return fmin(act->p.p_max, fmax(act->p.p_min, p));
}

void hav_actuator_preset(hav_actuator *act, double p_pa)
{
	if (isnan(p_pa))
		return;
	act->cmd = clamp_cmd(act, p_pa);
	act->pressure = act->cmd;
}

void hav_actuator_execute(hav_actuator *act, const double *cmd_pa, double *ratio, size_t n)
{
	for (size_t i = 0; i < n; i++) {
		if (cmd_pa && !isnan(cmd_pa[i]))
			act->cmd = clamp_cmd(act, cmd_pa[i]);
		/* exact step of the first-order lag for a command held over the tick (a stuck
		 * valve, stuck_s, holds the pressure) */
		act->t += act->dt;
		if (!(act->p.stuck_s > 0.0 && act->t >= act->p.stuck_s))
			act->pressure += act->alpha * (act->cmd - act->pressure);
		if (ratio)
			ratio[i] = hav_actuator_ratio(&act->p, act->pressure);
	}
}

double hav_actuator_pressure(const hav_actuator *act) { return act->pressure; }

const hav_actuator_params *hav_actuator_params_get(const hav_actuator *act) { return &act->p; }

void hav_actuator_destroy(hav_actuator *act) { free(act); }
