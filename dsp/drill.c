// SPDX-License-Identifier: MIT
// Seeded, deterministic percussive rock-drill excitation (PHYSICS.md §4): implementation.
#include "drill.h"
#include "rng.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define RING_SLOTS 32
#define TWO_PI 6.283185307179586476925286766559

/* A structural mode rung by an impact. Its displacement x[n] = Im z[n], z[n] = (r e^(i theta))^n,
 * starts at rest and decays to rest; the acceleration is the second difference of x, so it
 * carries the impact's velocity jump and has no content at 0 Hz (it rises as f^2 below the
 * mode): the drill body does not drift. */
typedef struct ring_mode {
	double re, im;   /* complex state z[n] */
	double x_prev;   /* x[n-1] */
	double cr, ci;   /* per-sample rotation times decay */
	double g[3];     /* per-axis gain: acceleration amplitude / (2 (1 - cos theta)), m/s² */
	long left;       /* samples until negligible */
} ring_mode;

typedef struct engine_out {
	double phi;   /* jittered phase, cycles */
	double fi;    /* f_inst, Hz */
	double fp;    /* profile frequency, Hz */
} engine_out;

struct hav_drill {
	hav_drill_profile p;
	uint64_t s[4];          /* xoshiro256** state: ringing, noise, phases */
	uint64_t sc[4];         /* xoshiro256** state: cycle schedule */
	double spare, spare_c;  /* Box-Muller spare normals */
	int have_spare, have_spare_c;
	double wa, wb;          /* wander phases */
	/* cycle engine, running B - 1 frames ahead of the output */
	size_t B;               /* half-length of the triangular kernel, frames, >= 1 */
	uint64_t m;             /* frames made by the engine */
	double phi, mult;       /* jittered phase; current cycle's rate multiplier */
	long cycle;             /* floor(phi) of the current cycle */
	engine_out *eo;         /* ring of the last B engine frames */
	double *b1;             /* ring of the last B first-stage box means */
	double s1, s2;          /* running sums of the two box stages */
	/* output stage */
	uint64_t n;             /* frames generated */
	long last_impact;       /* cycle of the previous impact */
	uint64_t impacts;
	double dc_val, dc_decay;
	int dc_armed;
	double hc[3][HAV_DRILL_MAX_HARM], hs[3][HAV_DRILL_MAX_HARM]; /* cos/sin of harmonic phases */
	int n_harm;             /* highest nonzero harmonic */
	ring_mode ring[RING_SLOTS];
	int ring_next;
	double ring_decay;      /* exp(-1 / (tau fs)) */
	long ring_life;
};

/* uniform in (0, 1) */
static double uni(hav_drill *d) { return hav_rng_uniform(d->s); }

static double gauss_s(uint64_t st[4], double *spare, int *have)
{
	return hav_rng_gauss(st, spare, have);
}

static double gauss(hav_drill *d) { return gauss_s(d->s, &d->spare, &d->have_spare); }

void hav_drill_profile_default(hav_drill_profile *p, double fs_hz, uint64_t seed)
{
	static const double h[] = {50, 16, 8, 5, 3, 2, 1.5, 1};
	if (!p)
		return;
	memset(p, 0, sizeof *p);
	p->fs_hz = fs_hz;
	p->seed = seed;
	p->f_op_hz = 33.0; /* thesis §2.3: S215 and S25 at about 33 Hz */
	p->collar_ratio = 0.7;
	p->collar_end_s = 0.5;
	p->wander_period_s = 20.0;
	p->jitter = 0.02;
	p->smooth_s = 0.18;
	for (size_t i = 0; i < sizeof h / sizeof h[0]; i++)
		p->harm_amp[i] = h[i]; /* thesis fig. 2.6: ~50 m/s² at the fundamental in Z */
	p->axis_gain[0] = 0.4;
	p->axis_gain[1] = 0.3;
	p->axis_gain[2] = 1.0;
	p->ring_modes = 3;
	p->ring_amp = 450.0; /* thesis §2.3: much more energy at the higher frequencies */
	p->ring_f_lo_hz = 600.0;
	p->ring_f_hi_hz = fs_hz > 6667.0 ? 3000.0 : 0.45 * fs_hz;
	if (p->ring_f_hi_hz < p->ring_f_lo_hz)
		p->ring_f_lo_hz = 0.5 * p->ring_f_hi_hz;
	p->ring_tau_s = 0.0015;
	p->amp_jitter = 0.2;
	p->noise_rms = 0.5;
	p->dc_t_s = -1.0;
	p->dc_amp = 0.0;
	p->dc_tau_s = 0.5;
}

/* Wander phases come from the seed without touching the sample stream, so that
 * hav_drill_profile_f needs only the profile. */
static void wander_phases(const hav_drill_profile *p, double *a, double *b)
{
	uint64_t x = p->seed ^ 0x5eed0fd411111111ull;
	*a = TWO_PI * hav_rng_unit(hav_rng_splitmix(&x));
	*b = TWO_PI * hav_rng_unit(hav_rng_splitmix(&x));
}

static double run_ratio(const hav_drill_profile *p, double t)
{
	double r = 1.0, ts = -1.0;
	for (int i = 0; i < p->n_steps; i++)
		if (p->steps[i].t_s <= t && p->steps[i].t_s >= ts) {
			ts = p->steps[i].t_s;
			r = p->steps[i].ratio;
		}
	return r;
}

static double profile_f(const hav_drill_profile *p, double wa, double wb, double t)
{
	if ((p->stop_s > 0.0 && t >= p->stop_s) || t < p->idle_s)
		return 0.0;
	double t1 = p->idle_s + p->ramp_s, t2 = t1 + p->collar_s, ratio;
	if (t < t2 + (p->collar_s > 0.0 ? p->collar_end_s : 0.0) && p->collar_s > 0.0) {
		if (t < t2)
			ratio = p->collar_ratio;
		else
			ratio = p->collar_ratio +
				(run_ratio(p, t) - p->collar_ratio) * (t - t2) / p->collar_end_s;
	} else {
		ratio = run_ratio(p, t);
	}
	if (t < t1)
		ratio *= (t - p->idle_s) / p->ramp_s;
	double w = 0.0;
	if (p->wander > 0.0)
		w = p->wander * (0.7 * sin(TWO_PI * t / p->wander_period_s + wa) +
				 0.3 * sin(TWO_PI * 1.618034 * t / p->wander_period_s + wb));
	return p->f_op_hz * ratio * (1.0 + w);
}

double hav_drill_profile_f(const hav_drill_profile *p, double t_s)
{
	if (!p)
		return NAN;
	double wa, wb;
	wander_phases(p, &wa, &wb);
	return profile_f(p, wa, wb, t_s);
}

static int in(double v, double lo, double hi) { return isfinite(v) && v >= lo && v <= hi; }

static int profile_ok(const hav_drill_profile *p)
{
	if (!in(p->fs_hz, 200.0, 1e6) || !in(p->f_op_hz, 1.0, 500.0) || !in(p->idle_s, 0, 1e9) ||
	    !in(p->ramp_s, 0, 1e9) || !in(p->collar_s, 0, 1e9) || !in(p->collar_end_s, 0, 1e9) ||
	    !isfinite(p->stop_s) || p->n_steps < 0 || p->n_steps > HAV_DRILL_MAX_STEPS ||
	    !in(p->wander, 0, 0.3) || !in(p->jitter, 0, 0.1) || !in(p->smooth_s, 0, 2) || p->ring_modes < 0 ||
	    p->ring_modes > 4 || !in(p->ring_amp, 0, 1e7) || !in(p->amp_jitter, 0, 1) ||
	    !in(p->noise_rms, 0, 1e7) || !isfinite(p->dc_t_s) || !isfinite(p->dc_amp))
		return 0;
	if (p->collar_s > 0.0 && !in(p->collar_ratio, 0.2, 1.0))
		return 0;
	if (p->wander > 0.0 && !in(p->wander_period_s, 0.1, 1e9))
		return 0;
	for (int i = 0; i < p->n_steps; i++)
		if (!in(p->steps[i].t_s, 0, 1e9) || !in(p->steps[i].ratio, 0.2, 3.0))
			return 0;
	for (int i = 0; i < HAV_DRILL_MAX_HARM; i++)
		if (!in(p->harm_amp[i], 0, 1e7))
			return 0;
	for (int i = 0; i < 3; i++)
		if (!in(p->axis_gain[i], 0, 1e3))
			return 0;
	if (p->ring_modes > 0 &&
	    (!(p->ring_f_lo_hz > 0.0) || !in(p->ring_f_hi_hz, p->ring_f_lo_hz, 0.45 * p->fs_hz) ||
	     !in(p->ring_tau_s, 1e-5, 10.0)))
		return 0;
	if (p->dc_t_s >= 0.0 && !in(p->dc_tau_s, 1e-4, 1e6))
		return 0;
	return 1;
}

/* Rate multiplier of one percussion cycle (period jitter, PHYSICS.md §4). */
static double draw_mult(hav_drill *d)
{
	double g = gauss_s(d->sc, &d->spare_c, &d->have_spare_c);
	g = g > 3.0 ? 3.0 : g < -3.0 ? -3.0 : g;
	return 1.0 + d->p.jitter * g;
}

/* One engine frame: the cycle schedule and the two box-mean stages of the f_smooth kernel. */
static void engine_step(hav_drill *d)
{
	const hav_drill_profile *p = &d->p;
	double t = (double)d->m / p->fs_hz;
	double fp = profile_f(p, d->wa, d->wb, t);
	double fi = fp * d->mult;
	size_t slot = (size_t)(d->m % d->B);
	engine_out *e = &d->eo[slot];
	d->s1 += fi - e->fi;
	double b = d->s1 / (double)d->B;
	d->s2 += b - d->b1[slot];
	d->b1[slot] = b;
	e->phi = d->phi;
	e->fi = fi;
	e->fp = fp;
	d->m++;
	d->phi += fi / p->fs_hz;
	while ((double)(d->cycle + 1) <= d->phi) {
		d->cycle++;
		d->mult = draw_mult(d);
	}
}

void hav_drill_reset(hav_drill *d)
{
	if (!d)
		return;
	uint64_t x = d->p.seed;
	for (int i = 0; i < 4; i++)
		d->s[i] = hav_rng_splitmix(&x);
	for (int i = 0; i < 4; i++)
		d->sc[i] = hav_rng_splitmix(&x);
	d->have_spare = d->have_spare_c = 0;
	d->spare = d->spare_c = 0.0;
	wander_phases(&d->p, &d->wa, &d->wb);
	d->n = 0;
	d->impacts = 0;
	d->last_impact = -1;
	d->dc_val = 0.0;
	d->dc_armed = d->p.dc_t_s >= 0.0;
	memset(d->ring, 0, sizeof d->ring);
	d->ring_next = 0;
	for (int a = 0; a < 3; a++)
		for (int h = 0; h < HAV_DRILL_MAX_HARM; h++) {
			double th = TWO_PI * uni(d);
			d->hc[a][h] = cos(th);
			d->hs[a][h] = sin(th);
		}
	memset(d->eo, 0, d->B * sizeof *d->eo);
	memset(d->b1, 0, d->B * sizeof *d->b1);
	d->s1 = d->s2 = 0.0;
	d->m = 0;
	d->phi = 0.0;
	d->cycle = 0;
	d->mult = draw_mult(d);
	for (size_t i = 0; i + 1 < d->B; i++)
		engine_step(d);
}

hav_drill *hav_drill_create(const hav_drill_profile *p)
{
	if (!p || !profile_ok(p)) {
		errno = EINVAL;
		return NULL;
	}
	hav_drill *d = calloc(1, sizeof *d);
	if (!d) {
		errno = ENOMEM;
		return NULL;
	}
	d->p = *p;
	d->B = (size_t)lround(0.5 * p->smooth_s * p->fs_hz);
	if (d->B < 1)
		d->B = 1;
	d->eo = calloc(d->B, sizeof *d->eo);
	d->b1 = calloc(d->B, sizeof *d->b1);
	if (!d->eo || !d->b1) {
		hav_drill_destroy(d);
		errno = ENOMEM;
		return NULL;
	}
	d->n_harm = 0;
	for (int h = 0; h < HAV_DRILL_MAX_HARM; h++)
		if (p->harm_amp[h] > 0.0)
			d->n_harm = h + 1;
	d->dc_decay = p->dc_t_s >= 0.0 ? exp(-1.0 / (p->dc_tau_s * p->fs_hz)) : 0.0;
	if (p->ring_modes > 0) {
		d->ring_decay = exp(-1.0 / (p->ring_tau_s * p->fs_hz));
		d->ring_life = (long)ceil(p->ring_tau_s * p->fs_hz * log(1e6));
	}
	hav_drill_reset(d);
	return d;
}

static void impact(hav_drill *d, double level, double t)
{
	const hav_drill_profile *p = &d->p;
	d->impacts++;
	if (d->dc_armed && t >= p->dc_t_s) {
		d->dc_armed = 0;
		d->dc_val = p->dc_amp;
	}
	for (int m = 0; m < p->ring_modes; m++) {
		ring_mode *r = &d->ring[d->ring_next];
		d->ring_next = (d->ring_next + 1) % RING_SLOTS;
		double f = p->ring_f_lo_hz + (p->ring_f_hi_hz - p->ring_f_lo_hz) * uni(d);
		double a = p->ring_amp * level * (1.0 + p->amp_jitter * gauss(d));
		double w = TWO_PI * f / p->fs_hz;
		r->cr = d->ring_decay * cos(w);
		r->ci = d->ring_decay * sin(w);
		r->re = 1.0;
		r->im = 0.0;
		r->x_prev = 0.0;
		double norm = 1.0 / (2.0 * (1.0 - cos(w)));
		for (int ax = 0; ax < 3; ax++)
			r->g[ax] = a * norm * p->axis_gain[ax] * (uni(d) < 0.5 ? -1.0 : 1.0);
		r->left = d->ring_life;
	}
}

void hav_drill_execute(hav_drill *d, double *acc, double *f_inst, double *f_smooth, size_t n)
{
	if (!d || !acc)
		return;
	const hav_drill_profile *p = &d->p;
	for (size_t i = 0; i < n; i++, d->n++) {
		engine_step(d);
		/* the output frame is the oldest in the ring: B - 1 frames behind the engine */
		const engine_out *e = &d->eo[(size_t)(d->m % d->B)];
		double t = (double)d->n / p->fs_hz;
		double fp = e->fp, phi = e->phi, fi = e->fi;
		double level = fp / p->f_op_hz;
		if (level > 1.5)
			level = 1.5;
		long k = (long)floor(phi);
		if (fp > 0.0 && k > d->last_impact) {
			d->last_impact = k;
			impact(d, level, t);
		}
		double out[3] = {0.0, 0.0, 0.0};
		if (level > 0.0 && d->n_harm > 0) {
			double x = TWO_PI * (phi - (double)k), c1 = cos(x), s1 = sin(x);
			double ch = c1, sh = s1;
			for (int h = 0; h < d->n_harm; h++) {
				double ah = p->harm_amp[h] * level;
				if (ah != 0.0)
					for (int ax = 0; ax < 3; ax++)
						out[ax] += ah * p->axis_gain[ax] *
							   (sh * d->hc[ax][h] + ch * d->hs[ax][h]);
				double cn = ch * c1 - sh * s1;
				sh = sh * c1 + ch * s1;
				ch = cn;
			}
		}
		for (int m = 0; m < RING_SLOTS; m++) {
			ring_mode *r = &d->ring[m];
			if (r->left <= 0)
				continue;
			double re = r->re * r->cr - r->im * r->ci;
			double im = r->re * r->ci + r->im * r->cr;
			double a2 = im - 2.0 * r->im + r->x_prev;
			for (int ax = 0; ax < 3; ax++)
				out[ax] += r->g[ax] * a2;
			r->x_prev = r->im;
			r->re = re;
			r->im = im;
			r->left--;
		}
		if (d->dc_val != 0.0) {
			out[HAV_DRILL_WORKING_AXIS] += d->dc_val;
			d->dc_val *= d->dc_decay;
			if (fabs(d->dc_val) < 1e-9 * (fabs(p->dc_amp) + 1e-300))
				d->dc_val = 0.0;
		}
		if (p->noise_rms > 0.0)
			for (int ax = 0; ax < 3; ax++)
				out[ax] += p->noise_rms * gauss(d);
		acc[3 * i + 0] = out[0];
		acc[3 * i + 1] = out[1];
		acc[3 * i + 2] = out[2];
		if (f_inst)
			f_inst[i] = fi;
		if (f_smooth)
			f_smooth[i] = d->s2 / (double)d->B;
	}
}

double hav_drill_time(const hav_drill *d) { return d ? (double)d->n / d->p.fs_hz : NAN; }
uint64_t hav_drill_impacts(const hav_drill *d) { return d ? d->impacts : 0; }
const hav_drill_profile *hav_drill_get_profile(const hav_drill *d) { return d ? &d->p : NULL; }
void hav_drill_destroy(hav_drill *d)
{
	if (!d)
		return;
	free(d->eo);
	free(d->b1);
	free(d);
}
