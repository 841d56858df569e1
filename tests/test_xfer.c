// SPDX-License-Identifier: MIT
// Tests of the body->handle transmissibility estimator (issue 3) on known linear systems.
#include <complex.h>
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <criterion/criterion.h>

#include "support/alloc_count.h"
#include "support/check.h"
#include "drill.h"
#include "tracker.h"
#include "xfer.h"

#define FS 10000.0
#define HOP 250 /* frequency updates every 25 ms, as the tracker gives them */

/* The known linear system: T(s) = (a3 s^2 + c3 s + k) / (a1 s^2 + c1 s + k), digitised by the
 * bilinear transform pre-warped at f_w; its exact response is evaluated from the coefficients. */
typedef struct sys {
	double b[3], a[3];
} sys;

static sys design(double k, double c3, double m3, double c1, double m1, double f_w)
{
	double w = 2.0 * M_PI * f_w, K = w / tan(w / (2.0 * FS));
	sys s;
	double n[3] = {m3 * K * K + c3 * K + k, 2.0 * (k - m3 * K * K), m3 * K * K - c3 * K + k};
	double d[3] = {m1 * K * K + c1 * K + k, 2.0 * (k - m1 * K * K), m1 * K * K - c1 * K + k};
	for (int i = 0; i < 3; i++) {
		s.b[i] = n[i] / d[0];
		s.a[i] = d[i] / d[0];
	}
	return s;
}

/* PHYSICS.md §3 absorber: k 128 kN/m, C3 202, C1 195 N s/m (thesis §4.5-4.7), Meq3 and Meq1 set
 * for f_I = 33 Hz and f_MT = 22 Hz: |T(f_I)| ~ 0.26, phase -90 degrees at f_I. */
static sys absorber(void)
{
	double k = 128e3, wi = 2.0 * M_PI * 33.0, wm = 2.0 * M_PI * 22.0;
	return design(k, 202.0, k / (wi * wi), 195.0, k / (wm * wm), 33.0);
}

/* Base-excited SDOF, f_n 22 Hz, zeta 0.2: T = (c s + k) / (m s^2 + c s + k). */
static sys sdof(void)
{
	double m = 1.0, wn = 2.0 * M_PI * 22.0;
	return design(m * wn * wn, 2.0 * 0.2 * m * wn, 0.0, 2.0 * 0.2 * m * wn, m, 30.0);
}

static double complex response(const sys *s, double f)
{
	double complex z = cexp(-I * 2.0 * M_PI * f / FS);
	return (s->b[0] + s->b[1] * z + s->b[2] * z * z) / (s->a[0] + s->a[1] * z + s->a[2] * z * z);
}

static uint64_t lcg(uint64_t *st)
{
	*st = *st * 6364136223846793005ull + 1442695040888963407ull;
	return *st >> 11;
}

static double gauss(uint64_t *st)
{
	double u = ((double)lcg(st) + 0.5) * 0x1.0p-53, v = ((double)lcg(st) + 0.5) * 0x1.0p-53;
	return sqrt(-2.0 * log(u)) * cos(2.0 * M_PI * v);
}

/* Body = working axis of the drill; handle = T(body) + white noise of noise_rms. */
typedef struct data {
	size_t n;
	float *body, *handle;
} data;

static data make_data(const hav_drill_profile *p, const sys *s, double noise_rms, double dur)
{
	data d;
	d.n = (size_t)(dur * FS);
	d.body = malloc(d.n * sizeof *d.body);
	d.handle = malloc(d.n * sizeof *d.handle);
	double *acc = malloc(3 * d.n * sizeof *acc);
	cr_assert(d.body && d.handle && acc);
	hav_drill *g = hav_drill_create(p);
	cr_assert_not_null(g);
	hav_drill_execute(g, acc, NULL, NULL, d.n);
	double x1 = 0, x2 = 0, y1 = 0, y2 = 0;
	uint64_t st = p->seed ^ 0xabcdef;
	for (size_t i = 0; i < d.n; i++) {
		double x = acc[3 * i + HAV_DRILL_WORKING_AXIS];
		double y = s->b[0] * x + s->b[1] * x1 + s->b[2] * x2 - s->a[1] * y1 - s->a[2] * y2;
		x2 = x1;
		x1 = x;
		y2 = y1;
		y1 = y;
		d.body[i] = (float)x;
		d.handle[i] = (float)(y + noise_rms * gauss(&st));
	}
	hav_drill_destroy(g);
	free(acc);
	return d;
}

static void free_data(data *d)
{
	free(d->body);
	free(d->handle);
}

static hav_xfer *make_xfer(void)
{
	hav_xfer_config c;
	hav_xfer_config_default(&c, FS);
	hav_xfer *x = hav_xfer_create(&c);
	cr_assert_not_null(x);
	return x;
}

typedef struct errs {
	size_t n;
	double mag_max, ph_max, mag_rms, ph_rms, mag_mean, ph_mean, coh_min;
} errs;

static void accumulate(errs *e, double mag_err, double ph_err, double coh)
{
	e->n++;
	e->mag_max = fmax(e->mag_max, fabs(mag_err));
	e->ph_max = fmax(e->ph_max, fabs(ph_err));
	e->mag_rms += mag_err * mag_err;
	e->ph_rms += ph_err * ph_err;
	e->mag_mean += mag_err;
	e->ph_mean += ph_err;
	e->coh_min = fmin(e->coh_min, coh);
}

static void finish(errs *e)
{
	double n = e->n ? (double)e->n : NAN;
	e->mag_rms = sqrt(e->mag_rms / n);
	e->ph_rms = sqrt(e->ph_rms / n);
	e->mag_mean /= n;
	e->ph_mean /= n;
}

static double wrap180(double d)
{
	while (d > 180.0)
		d -= 360.0;
	while (d <= -180.0)
		d += 360.0;
	return d;
}

/* Feed f_op from the profile every HOP samples; score harmonic h after t0 where gamma^2 >= 0.9
 * against the exact response at h f_op at the time the estimate refers to. */
static errs run_profile(const hav_drill_profile *p, const sys *s, const data *d, int h, double t0)
{
	hav_xfer *x = make_xfer();
	errs e = {0, 0, 0, 0, 0, 0, 0, 1.0};
	for (size_t i = 0; i + HOP <= d->n; i += HOP) {
		double f = hav_drill_profile_f(p, (double)i / FS);
		hav_xfer_set_frequency(x, f);
		hav_xfer_execute(x, d->body + i, d->handle + i, HOP);
		if ((double)(i + HOP) / FS < t0)
			continue;
		hav_xfer_point pt;
		cr_assert_eq(hav_xfer_get(x, h, &pt), 0);
		if (!pt.valid || pt.coh < 0.9)
			continue;
		/* the estimate refers to hav_xfer_delay_s() before the newest sample */
		double fr = hav_drill_profile_f(p, (double)(i + HOP) / FS - hav_xfer_delay_s(x));
		double complex T = response(s, h * fr);
		accumulate(&e, pt.mag / cabs(T) - 1.0, wrap180(pt.phase_deg - carg(T) * 180.0 / M_PI),
			   pt.coh);
	}
	finish(&e);
	hav_xfer_destroy(x);
	return e;
}

Test(xfer, bad_arguments)
{
	hav_xfer_config c, b;
	errno = 0;
	cr_assert_null(hav_xfer_create(NULL));
	cr_assert_eq(errno, EINVAL);
	hav_xfer_config_default(&c, FS);
	b = c;
	b.fs_hz = 10.0;
	errno = 0;
	cr_assert_null(hav_xfer_create(&b));
	cr_assert_eq(errno, EINVAL);
	b = c;
	b.n_harm = 0;
	cr_assert_null(hav_xfer_create(&b));
	b = c;
	b.n_harm = HAV_XFER_MAX_HARM + 1;
	cr_assert_null(hav_xfer_create(&b));
	b = c;
	b.lp_hz = 0.0;
	cr_assert_null(hav_xfer_create(&b));
	b = c;
	b.tau_s = NAN;
	cr_assert_null(hav_xfer_create(&b));
	b = c;
	b.coh_min = 1.5;
	cr_assert_null(hav_xfer_create(&b));
	b = c;
	b.stride = 0;
	cr_assert_null(hav_xfer_create(&b));
	b = c;
	b.retune = 0.0;
	cr_assert_null(hav_xfer_create(&b));
	hav_xfer_destroy(NULL);
	hav_xfer *x = hav_xfer_create(&c);
	hav_xfer_point pt;
	cr_assert_eq(hav_xfer_get(x, 0, &pt), -EINVAL);
	cr_assert_eq(hav_xfer_get(x, 4, &pt), -EINVAL);
	cr_assert_eq(hav_xfer_get(x, 1, NULL), -EINVAL);
	cr_assert_eq(hav_xfer_get(NULL, 1, &pt), -EINVAL);
	cr_assert_eq(hav_xfer_get(x, 1, &pt), 0);
	cr_assert_eq(pt.valid, 0); /* no frequency yet */
	cr_assert(isnan(pt.f_hz));
	hav_xfer_execute(x, NULL, NULL, 10);
	hav_xfer_destroy(x);
}

/* Issue 3: |H| within 2 % and phase within 2 degrees of the true T(f_op) when gamma^2 >= 0.9,
 * percussive excitation (impacts, harmonics, ringing, noise), no cycle jitter so T(f_op) is
 * defined; f_op 25..47 Hz on the absorber (through its notch) and on an SDOF. */
Test(xfer, accuracy_on_known_systems)
{
	const double f0s[] = {25.0, 30.0, 33.0, 36.0, 47.0};
	const sys systems[2] = {absorber(), sdof()};
	for (int si = 0; si < 2; si++)
		for (size_t i = 0; i < sizeof f0s / sizeof f0s[0]; i++) {
			hav_drill_profile p;
			hav_drill_profile_default(&p, FS, 10 + i);
			p.f_op_hz = f0s[i];
			p.jitter = 0.0;
			data d = make_data(&p, &systems[si], 1.0, 6.0);
			for (int h = 1; h <= 3; h++) {
				errs e = run_profile(&p, &systems[si], &d, h, 1.0);
				cr_log_info("%s f0 %.0f h%d: |H| max %.3f %% phase max %.3f deg, n %zu, "
					    "min coh %.3f, |T| %.3f", si ? "sdof" : "absorber", f0s[i],
					    h, 100.0 * e.mag_max, e.ph_max, e.n, e.coh_min,
					    cabs(response(&systems[si], h * f0s[i])));
				if (h == 1)
					cr_assert_geq(e.n, 150, "f0 %g: only %zu valid points", f0s[i],
						      e.n);
				if (e.n == 0)
					continue;
				if (h == 1) { /* the target */
					HAV_CHECK_DELTA(e.mag_max, 0.0, 0.02, "(|H| error at f_op)");
					HAV_CHECK_DELTA(e.ph_max, 0.0, 2.0, "(phase error at f_op, deg)");
				} else if (h == 2) { /* not an issue target: 5 % and 3 degrees */
					HAV_CHECK_DELTA(e.mag_max, 0.0, 0.05, "(|H| error, 2 f_op)");
					HAV_CHECK_DELTA(e.ph_max, 0.0, 3.0, "(phase error, 2 f_op)");
				} else { /* h3 is only logged: on the SDOF its handle line is ~1 m/s²
					  * in 1 m/s² broadband noise, so its scatter is SNR-limited */
				}
			}
			free_data(&d);
		}
}

/* With 2 % cycle jitter the drill's short-time frequency wanders (random walk of the phase,
 * PHYSICS.md §4), and the estimator, averaging over about 0.5 s (low-pass and tau), sees T at
 * the frequency actually present then. Scored two ways: against T at the drill's true
 * frequency smoothed over 0.5 s at the time the estimate refers to, and against T at the
 * long-run (profile) frequency, which is all a tuner knowing only the mean rate would have.
 * "The true T(f_op)" is not unique here, so the every-point 2 % / 2 degrees is asserted
 * on the jitter-free test above; here the r.m.s. must meet it both ways and the worst point
 * against the frequency present must stay within 3 % / 2 degrees (measured: 2.0 %, 0.45 deg;
 * against the profile: worst 4.4 %, the drill's own frequency scatter). */
Test(xfer, accuracy_with_jitter)
{
	sys s = sdof();
	hav_drill_profile p;
	hav_drill_profile_default(&p, FS, 21);
	p.jitter = 0.02;
	p.smooth_s = 0.5;
	data d = make_data(&p, &s, 1.0, 20.0);
	double *fsm = malloc(d.n * sizeof *fsm), *acc = malloc(3 * d.n * sizeof *acc);
	hav_drill *g = hav_drill_create(&p);
	hav_drill_execute(g, acc, NULL, fsm, d.n); /* the same seed: the same drill */
	hav_drill_destroy(g);
	free(acc);
	hav_xfer *x = make_xfer();
	errs e = {0, 0, 0, 0, 0, 0, 0, 1.0}, ep = {0, 0, 0, 0, 0, 0, 0, 1.0};
	for (size_t i = 0; i + HOP <= d.n; i += HOP) {
		hav_xfer_set_frequency(x, p.f_op_hz);
		hav_xfer_execute(x, d.body + i, d.handle + i, HOP);
		double tn = (double)(i + HOP) / FS;
		hav_xfer_point pt;
		hav_xfer_get(x, 1, &pt);
		if (tn < 1.0 || !pt.valid || pt.coh < 0.9)
			continue;
		double fa = fsm[(size_t)llround((tn - hav_xfer_delay_s(x)) * FS)];
		double complex T = response(&s, fa), Tp = response(&s, p.f_op_hz);
		accumulate(&e, pt.mag / cabs(T) - 1.0, wrap180(pt.phase_deg - carg(T) * 180.0 / M_PI),
			   pt.coh);
		accumulate(&ep, pt.mag / cabs(Tp) - 1.0,
			   wrap180(pt.phase_deg - carg(Tp) * 180.0 / M_PI), pt.coh);
	}
	finish(&e);
	finish(&ep);
	cr_log_info("jitter 2 %%, vs T(frequency present): |H| rms %.3f %% max %.3f %%, phase rms "
		    "%.3f max %.3f deg; vs T(profile): |H| rms %.3f %% max %.3f %%, phase rms %.3f "
		    "max %.3f deg; n %zu", 100.0 * e.mag_rms, 100.0 * e.mag_max, e.ph_rms, e.ph_max,
		    100.0 * ep.mag_rms, 100.0 * ep.mag_max, ep.ph_rms, ep.ph_max, e.n);
	cr_assert_geq(e.n, 700);
	HAV_CHECK_DELTA(e.mag_rms, 0.0, 0.02);
	HAV_CHECK_DELTA(e.ph_rms, 0.0, 2.0);
	HAV_CHECK_DELTA(e.mag_max, 0.0, 0.03);
	HAV_CHECK_DELTA(e.ph_max, 0.0, 2.0);
	HAV_CHECK_DELTA(ep.mag_rms, 0.0, 0.02);
	HAV_CHECK_DELTA(ep.ph_rms, 0.0, 2.0);
	hav_xfer_destroy(x);
	free(fsm);
	free_data(&d);
}

/* Issue 3: settled within 0.5 s after a step of f_op, with the tracker in the loop. */
Test(xfer, settles_after_step_with_tracker)
{
	const sys systems[2] = {absorber(), sdof()};
	for (int si = 0; si < 2; si++) {
		hav_drill_profile p;
		hav_drill_profile_default(&p, FS, 31);
		p.jitter = 0.0;
		p.n_steps = 2;
		p.steps[0] = (hav_drill_step){3.0, 1.1};
		p.steps[1] = (hav_drill_step){6.0, 1.0};
		data d = make_data(&p, &systems[si], 1.0, 9.0);
		hav_tracker_config tc;
		hav_tracker_config_default(&tc, FS);
		hav_tracker *t = hav_tracker_create(&tc);
		hav_xfer *x = make_xfer();
		double worst_settle = 0.0;
		double settled[2] = {3.0, 6.0};
		for (size_t i = 0; i + HOP <= d.n; i += HOP) {
			hav_tracker_estimate est;
			if (hav_tracker_execute(t, d.body + i, HOP, &est, 1))
				hav_xfer_set_frequency(x, est.valid ? est.f_hz : NAN);
			hav_xfer_execute(x, d.body + i, d.handle + i, HOP);
			double tn = (double)(i + HOP) / FS;
			for (int k = 0; k < 2; k++) {
				double ts = 3.0 * (k + 1);
				if (tn < ts || tn > ts + 2.5)
					continue;
				hav_xfer_point pt;
				hav_xfer_get(x, 1, &pt);
				double complex T = response(&systems[si], hav_drill_profile_f(&p, tn));
				double em = fabs(pt.mag / cabs(T) - 1.0);
				double ep = fabs(wrap180(pt.phase_deg - carg(T) * 180.0 / M_PI));
				if (!pt.valid || em > 0.02 || ep > 2.0)
					settled[k] = tn;
			}
		}
		for (int k = 0; k < 2; k++) {
			double dt = settled[k] - 3.0 * (k + 1);
			cr_log_info("%s: step %d settled in %.3f s", si ? "sdof" : "absorber", k, dt);
			worst_settle = fmax(worst_settle, dt);
		}
		cr_expect_leq(worst_settle, 0.5, "%s: settled in %.3f s", si ? "sdof" : "absorber",
			      worst_settle);
		hav_tracker_destroy(t);
		hav_xfer_destroy(x);
		free_data(&d);
	}
}

/* A moving f_op (+-10 % wander, 10 s period, up to 2 Hz/s) is followed without bias: the mean
 * errors stay near zero and the r.m.s. within the 2 % / 2 degrees, scored against T at
 * the frequency of hav_xfer_delay_s() earlier (the time the estimate refers to). */
Test(xfer, follows_moving_f_op_without_bias)
{
	sys s = sdof();
	hav_drill_profile p;
	hav_drill_profile_default(&p, FS, 41);
	p.jitter = 0.0;
	p.wander = 0.10;
	p.wander_period_s = 10.0;
	data d = make_data(&p, &s, 1.0, 20.0);
	errs e = run_profile(&p, &s, &d, 1, 1.0);
	cr_log_info("moving f_op: |H| mean %.3f %% rms %.3f %%, phase mean %.3f rms %.3f deg, n %zu",
		    100.0 * e.mag_mean, 100.0 * e.mag_rms, e.ph_mean, e.ph_rms, e.n);
	cr_assert_geq(e.n, 650);
	HAV_CHECK_DELTA(e.mag_mean, 0.0, 0.005);
	HAV_CHECK_DELTA(e.ph_mean, 0.0, 0.5);
	HAV_CHECK_DELTA(e.mag_rms, 0.0, 0.02);
	HAV_CHECK_DELTA(e.ph_rms, 0.0, 2.0);
	free_data(&d);
}

/* Coherence: an unrelated handle signal gives gamma^2 near 0 and no valid result. */
Test(xfer, coherence_of_unrelated_signals)
{
	hav_drill_profile p;
	hav_drill_profile_default(&p, FS, 51);
	size_t n = (size_t)(5.0 * FS);
	double *acc = malloc(3 * n * sizeof *acc);
	float *b = malloc(n * sizeof *b), *y = malloc(n * sizeof *y);
	hav_drill *g = hav_drill_create(&p);
	hav_drill_execute(g, acc, NULL, NULL, n);
	uint64_t st = 5;
	for (size_t i = 0; i < n; i++) {
		b[i] = (float)acc[3 * i + 2];
		y[i] = (float)(30.0 * gauss(&st));
	}
	hav_xfer *x = make_xfer();
	hav_xfer_set_frequency(x, 33.0);
	hav_xfer_execute(x, b, y, n);
	hav_xfer_point pt;
	hav_xfer_get(x, 1, &pt);
	cr_log_info("unrelated: gamma^2 %.4f", pt.coh);
	cr_assert_lt(pt.coh, 0.3); /* bias ~1/n_d: ~10 independent looks in 1 s */
	cr_assert_eq(pt.valid, 0);
	/* the same body through a pure gain of 0.5: gamma^2 = 1, H = 0.5 exactly */
	for (size_t i = 0; i < n; i++)
		y[i] = 0.5f * b[i];
	hav_xfer_reset(x);
	hav_xfer_set_frequency(x, 33.0);
	hav_xfer_execute(x, b, y, n);
	hav_xfer_get(x, 1, &pt);
	HAV_CHECK_DELTA(pt.mag, 0.5, 1e-6);
	HAV_CHECK_DELTA(pt.phase_deg, 0.0, 1e-4);
	HAV_CHECK_DELTA(pt.coh, 1.0, 1e-9);
	HAV_CHECK_REL(pt.body_amp, 50.0, 0.05); /* thesis: ~50 m/s² at the fundamental */
	cr_assert_eq(pt.valid, 1);
	/* a non-finite pair is counted and taken as zero: H stays exact */
	float keep_b = b[100], keep_y = y[100];
	b[100] = NAN;
	y[100] = INFINITY;
	hav_xfer_execute(x, b, y, 1000);
	cr_assert_eq(hav_xfer_bad_samples(x), 1);
	hav_xfer_get(x, 1, &pt);
	HAV_CHECK_DELTA(pt.mag, 0.5, 1e-6);
	b[100] = keep_b;
	y[100] = keep_y;
	/* no frequency (tracker invalid): results become invalid, averages frozen */
	hav_xfer_set_frequency(x, NAN);
	hav_xfer_get(x, 1, &pt);
	cr_assert_eq(pt.valid, 0);
	uint64_t age = hav_xfer_age(x);
	hav_xfer_execute(x, b, y, 1000);
	cr_assert_eq(hav_xfer_age(x), age);
	/* back at the same frequency: continues without restart */
	hav_xfer_set_frequency(x, 33.0);
	hav_xfer_get(x, 1, &pt);
	cr_assert_eq(pt.valid, 1);
	hav_xfer_destroy(x);
	hav_drill_destroy(g);
	free(acc);
	free(b);
	free(y);
}

Test(xfer, block_size_invariant_and_allocation_free)
{
	sys s = absorber();
	hav_drill_profile p;
	hav_drill_profile_default(&p, FS, 61);
	data d = make_data(&p, &s, 1.0, 3.0);
	hav_xfer *a = make_xfer(), *b = make_xfer();
	hav_xfer_set_frequency(a, 33.0);
	hav_xfer_set_frequency(b, 33.0);
	hav_xfer_execute(a, d.body, d.handle, d.n);
	const size_t chunks[] = {251, 1, 7, 5000, 33};
	size_t off = 0;
	long before = hav_test_alloc_count();
	for (size_t k = 0; off < d.n; k++) {
		size_t c = chunks[k % 5] < d.n - off ? chunks[k % 5] : d.n - off;
		hav_xfer_execute(b, d.body + off, d.handle + off, c);
		off += c;
	}
	cr_assert_eq(hav_test_alloc_count(), before, "execute allocated");
	for (int h = 1; h <= 3; h++) {
		hav_xfer_point pa, pb;
		hav_xfer_get(a, h, &pa);
		hav_xfer_get(b, h, &pb);
		cr_assert_eq(pa.re, pb.re);
		cr_assert_eq(pa.im, pb.im);
		cr_assert_eq(pa.coh, pb.coh);
	}
	hav_xfer_destroy(a);
	hav_xfer_destroy(b);
	free_data(&d);
}
