// SPDX-License-Identifier: MIT
// ISO 5349-1 exposure accumulator and the daily-exposure formulas (§4-5, Annex C).
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "compsum.h"
#include "exposure.h"

#define RUN_TAU_S 1.0   /* running r.m.s. time constant (ISO 8041-1 §3.1.x "running r.m.s.") */
#define PART_LEN  4096  /* samples summed plainly before the compensated add */
#define RUN_SUB   32    /* running r.m.s. sub-block, samples */

struct hav_exposure {
	double fs;
	double decay_sub;   /* running r.m.s. decay over one sub-block, exp(-RUN_SUB/(tau fs)) */
	hav_exposure_state st;
};

hav_exposure *hav_exposure_create(double fs_hz)
{
	hav_exposure *e;

	if (!isfinite(fs_hz) || fs_hz <= 0) {
		errno = EINVAL;
		return NULL;
	}
	e = calloc(1, sizeof *e);
	if (!e) {
		errno = ENOMEM;
		return NULL;
	}
	e->fs = fs_hz;
	e->decay_sub = exp(-RUN_SUB / (RUN_TAU_S * fs_hz));
	return e;
}

void hav_exposure_reset(hav_exposure *e)
{
	if (e)
		memset(&e->st, 0, sizeof e->st);
}

/* Squares of n frames: per-axis sums into p[3]; the running r.m.s. advances once per
 * RUN_SUB samples by the exact decay of RUN_SUB steps applied to the sub-block mean square
 * (an exponential average of 3.2 ms box-car means at 10 kHz: indistinguishable at tau 1 s). */
static void squares(hav_exposure *e, const float *aw, size_t n, double p[3], int running)
{
	hav_exposure_state *st = &e->st;
	double p0 = 0, p1 = 0, p2 = 0;
	double q0 = st->run_acc[0], q1 = st->run_acc[1], q2 = st->run_acc[2];
	uint32_t fill = st->run_fill;

	for (size_t i = 0; i < n;) {
		size_t m = RUN_SUB - fill;
		double b0 = 0, b1 = 0, b2 = 0;
		if (m > n - i)
			m = n - i;
		for (size_t e_ = i + m; i < e_; i++) {
			double x = aw[3 * i], y = aw[3 * i + 1], z = aw[3 * i + 2];
			b0 += x * x;
			b1 += y * y;
			b2 += z * z;
		}
		p0 += b0;
		p1 += b1;
		p2 += b2;
		if (!running)
			continue;
		q0 += b0;
		q1 += b1;
		q2 += b2;
		fill += (uint32_t)m;
		if (fill == RUN_SUB) {
			const double d = e->decay_sub, g = (1 - d) / RUN_SUB;
			st->run_ms[0] = d * st->run_ms[0] + g * q0;
			st->run_ms[1] = d * st->run_ms[1] + g * q1;
			st->run_ms[2] = d * st->run_ms[2] + g * q2;
			double r = st->run_ms[0] + st->run_ms[1] + st->run_ms[2];
			if (r > st->run_ahv_max * st->run_ahv_max)
				st->run_ahv_max = sqrt(r);
			q0 = q1 = q2 = 0;
			fill = 0;
		}
	}
	st->run_acc[0] = q0;
	st->run_acc[1] = q1;
	st->run_acc[2] = q2;
	st->run_fill = fill;
	p[0] = p0;
	p[1] = p1;
	p[2] = p2;
}

void hav_exposure_execute(hav_exposure *e, const float *aw, size_t n, int included,
			  double span_sq[3])
{
	hav_exposure_state *st = &e->st;
	double p[3] = { 0, 0, 0 };

	if (!included) {
		st->n_excluded += n;
		if (span_sq)
			squares(e, aw, n, span_sq, 0);
		return;
	}
	st->n_included += n;
	while (n) {
		size_t k = n < PART_LEN ? n : PART_LEN;
		double q[3];
		squares(e, aw, k, q, 1);
		for (int a = 0; a < 3; a++) {
			hav_comp_add(&st->sum_sq[a], &st->sum_sq_c[a], q[a]);
			p[a] += q[a];
		}
		aw += 3 * k;
		n -= k;
	}
	if (span_sq)
		memcpy(span_sq, p, sizeof p);
}

void hav_exposure_get(const hav_exposure *e, hav_exposure_result *out)
{
	const hav_exposure_state *st = &e->st;
	double n = (double)st->n_included, sum = 0;

	memset(out, 0, sizeof *out);
	for (int a = 0; a < 3; a++) {
		double s = st->sum_sq[a] + st->sum_sq_c[a];
		out->ahw[a] = n > 0 ? sqrt(s / n) : 0;
		sum += s;
	}
	out->ahv = sqrt(out->ahw[0] * out->ahw[0] + out->ahw[1] * out->ahw[1] +
			out->ahw[2] * out->ahw[2]);
	out->included_s = n / e->fs;
	out->excluded_s = (double)st->n_excluded / e->fs;
	out->energy = sum / e->fs;
	out->run_ahv = sqrt(st->run_ms[0] + st->run_ms[1] + st->run_ms[2]);
	out->run_ahv_max = st->run_ahv_max;
}

void hav_exposure_save(const hav_exposure *e, hav_exposure_state *out)
{
	*out = e->st;
}

int hav_exposure_load(hav_exposure *e, const hav_exposure_state *in)
{
	if (!e || !in)
		return -EINVAL;
	for (int a = 0; a < 3; a++)
		if (!isfinite(in->sum_sq[a]) || in->sum_sq[a] < 0 || !isfinite(in->sum_sq_c[a]) ||
		    !isfinite(in->run_ms[a]) || in->run_ms[a] < 0 || !isfinite(in->run_acc[a]) ||
		    in->run_acc[a] < 0)
			return -EINVAL;
	if (!isfinite(in->run_ahv_max) || in->run_ahv_max < 0 || in->run_fill >= RUN_SUB)
		return -EINVAL;
	e->st = *in;
	return 0;
}

void hav_exposure_destroy(hav_exposure *e)
{
	free(e);
}

double hav_a8(double ahv, double t_s)
{
	return ahv * sqrt(t_s / HAV_T0_S);
}

double hav_a8_combine(const double *ahv, const double *t_s, size_t n)
{
	double s = 0;
	for (size_t i = 0; i < n; i++)
		s += ahv[i] * ahv[i] * t_s[i];
	return sqrt(s / HAV_T0_S);
}

double hav_a8_from_energy(double energy)
{
	return sqrt(energy / HAV_T0_S);
}

double hav_points(double a8)
{
	return 100.0 * (a8 / HAV_EAV) * (a8 / HAV_EAV);
}

static int close_to(double v, double want)
{
	return fabs(v - want) <= 1e-6 * fabs(want) + 1e-9;
}

int hav_exposure_consistent(double ahv, double trigger_s, double a8, double points)
{
	if (!(isfinite(ahv) && ahv >= 0 && ahv <= HAV_EXPOSURE_AHV_MAX) ||
	    !(isfinite(trigger_s) && trigger_s >= 0 && trigger_s <= 86400 * 1.05) ||
	    !(isfinite(a8) && a8 >= 0) || !(isfinite(points) && points >= 0))
		return 0;
	return close_to(a8, hav_a8(ahv, trigger_s)) && close_to(points, hav_points(a8));
}

int hav_exposure_goes_back(double trigger_s, double a8, double held_trigger_s, double held_a8)
{
	return trigger_s < held_trigger_s * (1 - 1e-9) - 1e-9 || a8 < held_a8 * (1 - 1e-9) - 1e-12;
}

double hav_time_to_limit(double ahv, double limit)
{
	return ahv > 0 ? HAV_T0_S * (limit / ahv) * (limit / ahv) : INFINITY;
}

double hav_dy_years(double a8)
{
	return a8 > 0 ? 31.8 * pow(a8, -1.06) : INFINITY;
}

enum hav_exposure_status hav_exposure_status_of(double a8)
{
	return a8 > HAV_ELV ? HAV_ABOVE_ELV : a8 > HAV_EAV ? HAV_ABOVE_EAV : HAV_BELOW_EAV;
}

const char *hav_exposure_status_name(enum hav_exposure_status s)
{
	switch (s) {
	case HAV_ABOVE_ELV: return "above_elv";
	case HAV_ABOVE_EAV: return "above_eav";
	default: return "below_eav";
	}
}
