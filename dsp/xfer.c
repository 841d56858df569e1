// SPDX-License-Identifier: MIT
// Body->handle transmissibility at f_op and its harmonics (lock-in H1): implementation.
#include "xfer.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define NSEC 4
#define TWO_PI 6.283185307179586476925286766559

typedef struct harm {
	double lb[NSEC][2], ly[NSEC][2]; /* low-pass states (re, im) of body and handle */
	double sbb, syy, syb_re, syb_im; /* exponential averages for H1 */
	double cbb, cyy, cyb_re, cyb_im; /* slower averages for gamma^2 */
} harm;

struct hav_xfer {
	hav_xfer_config c;
	double a_lp, a_avg, a_coh; /* one-pole coefficients */
	double f;                /* current f_op, Hz; 0: none */
	double f_anchor;         /* f_op at the last (re)start */
	double ph;               /* oscillator phase, cycles in [0, 1) */
	uint64_t age;            /* samples since the last (re)start */
	uint64_t settle_n;
	uint64_t bad;            /* non-finite samples replaced by 0 */
	harm h[HAV_XFER_MAX_HARM];
};

void hav_xfer_config_default(hav_xfer_config *c, double fs_hz)
{
	if (!c)
		return;
	memset(c, 0, sizeof *c);
	c->fs_hz = fs_hz;
	c->stride = 1;
	c->n_harm = 3;
	c->lp_hz = 5.0;
	c->tau_s = 0.1;
	c->coh_tau_s = 1.0;
	c->retune = 0.05;
	c->settle_s = 0.2;
	c->coh_min = 0.5;
}

static int fin(double v, double lo, double hi) { return isfinite(v) && v >= lo && v <= hi; }

hav_xfer *hav_xfer_create(const hav_xfer_config *c)
{
	if (!c || !fin(c->fs_hz, 500.0, 1e6) || c->stride < 1 || c->n_harm < 1 ||
	    c->n_harm > HAV_XFER_MAX_HARM || !fin(c->lp_hz, 0.2, 50.0) ||
	    !fin(c->tau_s, 0.01, 100.0) || !fin(c->coh_tau_s, c->tau_s, 100.0) ||
	    !fin(c->retune, 0.005, 1.0) ||
	    !fin(c->settle_s, 0.0, 10.0) || !fin(c->coh_min, 0.0, 1.0)) {
		errno = EINVAL;
		return NULL;
	}
	hav_xfer *x = calloc(1, sizeof *x);
	if (!x) {
		errno = ENOMEM;
		return NULL;
	}
	x->c = *c;
	x->a_lp = 1.0 - exp(-TWO_PI * c->lp_hz / c->fs_hz);
	x->a_avg = 1.0 - exp(-1.0 / (c->tau_s * c->fs_hz));
	x->a_coh = 1.0 - exp(-1.0 / (c->coh_tau_s * c->fs_hz));
	x->settle_n = (uint64_t)llround(c->settle_s * c->fs_hz);
	hav_xfer_reset(x);
	return x;
}

static void restart(hav_xfer *x)
{
	memset(x->h, 0, sizeof x->h);
	x->age = 0;
	x->f_anchor = x->f;
}

void hav_xfer_reset(hav_xfer *x)
{
	if (!x)
		return;
	x->f = 0.0;
	x->ph = 0.0;
	x->bad = 0;
	restart(x);
}

void hav_xfer_set_frequency(hav_xfer *x, double f_hz)
{
	if (!x)
		return;
	if (!isfinite(f_hz) || f_hz <= 0.0 || x->c.n_harm * f_hz >= 0.5 * x->c.fs_hz) {
		x->f = 0.0;
		return;
	}
	x->f = f_hz;
	if (!(x->f_anchor > 0.0) || fabs(f_hz - x->f_anchor) > x->c.retune * x->f_anchor)
		restart(x);
}

void hav_xfer_execute(hav_xfer *x, const float *body, const float *handle, size_t n)
{
	if (!x || !body || !handle)
		return;
	if (!(x->f > 0.0))
		return; /* no frequency: averages frozen */
	const size_t st = x->c.stride;
	const int nh = x->c.n_harm;
	const double a = x->a_lp, g = x->a_avg, gc = x->a_coh, dph = x->f / x->c.fs_hz;
	for (size_t i = 0; i < n; i++) {
		double b = body[i * st], y = handle[i * st];
		if (!isfinite(b) || !isfinite(y)) { /* skipped, the oscillator runs on */
			b = 0.0;
			y = 0.0;
			x->bad++;
		}
		double c1 = cos(TWO_PI * x->ph), s1 = -sin(TWO_PI * x->ph); /* e^{-i theta} */
		double ch = c1, sh = s1;
		for (int k = 0; k < nh; k++) {
			harm *hm = &x->h[k];
			/* demodulate: signal x e^{-i h theta}; the factor 2 makes |B| the peak amplitude */
			double br = 2.0 * b * ch, bi = 2.0 * b * sh, yr = 2.0 * y * ch, yi = 2.0 * y * sh;
			for (int s = 0; s < NSEC; s++) {
				hm->lb[s][0] += a * (br - hm->lb[s][0]);
				hm->lb[s][1] += a * (bi - hm->lb[s][1]);
				hm->ly[s][0] += a * (yr - hm->ly[s][0]);
				hm->ly[s][1] += a * (yi - hm->ly[s][1]);
				br = hm->lb[s][0];
				bi = hm->lb[s][1];
				yr = hm->ly[s][0];
				yi = hm->ly[s][1];
			}
			double pbb = br * br + bi * bi, pyy = yr * yr + yi * yi;
			double pre = yr * br + yi * bi, pim = yi * br - yr * bi; /* Y B* */
			hm->sbb += g * (pbb - hm->sbb);
			hm->syy += g * (pyy - hm->syy);
			hm->syb_re += g * (pre - hm->syb_re);
			hm->syb_im += g * (pim - hm->syb_im);
			hm->cbb += gc * (pbb - hm->cbb);
			hm->cyy += gc * (pyy - hm->cyy);
			hm->cyb_re += gc * (pre - hm->cyb_re);
			hm->cyb_im += gc * (pim - hm->cyb_im);
			double cn = ch * c1 - sh * s1;
			sh = sh * c1 + ch * s1;
			ch = cn;
		}
		x->ph += dph;
		if (x->ph >= 1.0)
			x->ph -= floor(x->ph);
		x->age++;
	}
}

int hav_xfer_get(const hav_xfer *x, int h, hav_xfer_point *out)
{
	if (!x || !out || h < 1 || h > x->c.n_harm)
		return -EINVAL;
	const harm *hm = &x->h[h - 1];
	memset(out, 0, sizeof *out);
	out->f_hz = x->f > 0.0 ? h * x->f : NAN;
	if (hm->sbb > 0.0) {
		out->re = hm->syb_re / hm->sbb;
		out->im = hm->syb_im / hm->sbb;
	}
	out->mag = hypot(out->re, out->im);
	out->phase_deg = atan2(out->im, out->re) * (180.0 / M_PI);
	if (out->phase_deg <= -180.0)
		out->phase_deg += 360.0;
	double d = hm->cbb * hm->cyy;
	out->coh = d > 0.0 ? (hm->cyb_re * hm->cyb_re + hm->cyb_im * hm->cyb_im) / d : 0.0;
	if (out->coh > 1.0)
		out->coh = 1.0;
	/* the exponential average is unnormalised after a restart; the weight so far is
	 * 1 - (1 - g)^age (ratios above do not need it) */
	double wsum = 1.0 - pow(1.0 - x->a_avg, (double)x->age);
	out->body_amp = wsum > 0.0 && hm->sbb > 0.0 ? sqrt(hm->sbb / wsum) : 0.0;
	out->valid = x->f > 0.0 && x->age >= x->settle_n && hm->sbb > 0.0 && isfinite(out->mag) &&
		     isfinite(out->coh) && out->coh >= x->c.coh_min;
	return 0;
}

double hav_xfer_delay_s(const hav_xfer *x)
{
	return x ? NSEC / (TWO_PI * x->c.lp_hz) + x->c.tau_s : NAN;
}

uint64_t hav_xfer_age(const hav_xfer *x) { return x ? x->age : 0; }
uint64_t hav_xfer_bad_samples(const hav_xfer *x) { return x ? x->bad : 0; }

void hav_xfer_destroy(hav_xfer *x) { free(x); }
