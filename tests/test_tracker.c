// SPDX-License-Identifier: MIT
// Tests of the operating-frequency tracker (issue 3 targets, PHYSICS.md §5) on seeded drill signals.
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <criterion/criterion.h>

#include "support/alloc_count.h"
#include "support/check.h"
#include "drill.h"
#include "tracker.h"

#define FS 10000.0

/* Working-axis signal of a drill profile: z as float, f_smooth (the scoring truth) as double. */
typedef struct sig {
	size_t n;
	float *z;
	double *fsm;
} sig;

static sig make_signal(const hav_drill_profile *p, double dur_s)
{
	sig s;
	s.n = (size_t)(dur_s * p->fs_hz);
	s.z = malloc(s.n * sizeof *s.z);
	s.fsm = malloc(s.n * sizeof *s.fsm);
	double *acc = malloc(3 * s.n * sizeof *acc);
	cr_assert(s.z && s.fsm && acc);
	hav_drill *d = hav_drill_create(p);
	cr_assert_not_null(d);
	hav_drill_execute(d, acc, NULL, s.fsm, s.n);
	for (size_t i = 0; i < s.n; i++)
		s.z[i] = (float)acc[3 * i + HAV_DRILL_WORKING_AXIS];
	hav_drill_destroy(d);
	free(acc);
	return s;
}

static void free_signal(sig *s)
{
	free(s->z);
	free(s->fsm);
}

/* SNR as in the issue: power of the harmonic series (sum A_h^2 / 2) over the power of white
 * sensor noise; the broadband impact ringing is there on top, counted as neither. */
static void set_snr(hav_drill_profile *p, double snr_db)
{
	double ps = 0.0;
	for (int h = 0; h < HAV_DRILL_MAX_HARM; h++)
		ps += 0.5 * p->harm_amp[h] * p->harm_amp[h];
	p->noise_rms = sqrt(ps / pow(10.0, snr_db / 10.0));
}

static hav_tracker *make_tracker(double hop_s)
{
	hav_tracker_config c;
	hav_tracker_config_default(&c, FS);
	if (hop_s > 0.0)
		c.hop_s = hop_s;
	hav_tracker *t = hav_tracker_create(&c);
	cr_assert_not_null(t);
	return t;
}

typedef struct score {
	size_t updates, valid, octave;
	double rms, max_err;
} score;

/* Score valid updates with t_center >= t0 against the smoothed truth at the window centre. */
static score run_score(const sig *s, double hop_s, double t0)
{
	hav_tracker *t = make_tracker(hop_s);
	size_t cap = s->n / hav_tracker_hop(t) + 2;
	hav_tracker_estimate *e = malloc(cap * sizeof *e);
	cr_assert_not_null(e);
	size_t m = hav_tracker_execute(t, s->z, s->n, e, cap);
	score r = {0, 0, 0, 0.0, 0.0};
	double se = 0.0;
	size_t ns = 0;
	for (size_t i = 0; i < m; i++) {
		if (e[i].t_center_s < t0)
			continue;
		r.updates++;
		if (!e[i].valid)
			continue;
		r.valid++;
		double truth = s->fsm[(size_t)llround(e[i].t_center_s * FS)];
		double err = e[i].f_hz - truth;
		if (fabs(err) > 0.2 * truth) { /* any octave / sub-harmonic confusion */
			r.octave++;
			continue;
		}
		se += err * err;
		ns++;
		if (fabs(err) > r.max_err)
			r.max_err = fabs(err);
	}
	r.rms = ns ? sqrt(se / (double)ns) : NAN;
	free(e);
	hav_tracker_destroy(t);
	return r;
}

Test(tracker, bad_arguments)
{
	hav_tracker_config c;
	errno = 0;
	cr_assert_null(hav_tracker_create(NULL));
	cr_assert_eq(errno, EINVAL);
	hav_tracker_config_default(&c, FS);
	hav_tracker_config b = c;
	b.fs_hz = 100.0;
	errno = 0;
	cr_assert_null(hav_tracker_create(&b));
	cr_assert_eq(errno, EINVAL);
	b = c;
	b.window_s = NAN;
	cr_assert_null(hav_tracker_create(&b));
	b = c;
	b.hop_s = 0.5; /* longer than the window */
	cr_assert_null(hav_tracker_create(&b));
	b = c;
	b.n_harm = 1;
	cr_assert_null(hav_tracker_create(&b));
	b = c;
	b.f_min_hz = 5.0; /* below three bins of a 256 ms window */
	cr_assert_null(hav_tracker_create(&b));
	b = c;
	b.f_max_hz = 1000.0; /* harmonics beyond Nyquist */
	cr_assert_null(hav_tracker_create(&b));
	b = c;
	b.stride = 0;
	cr_assert_null(hav_tracker_create(&b));
	b = c;
	b.confirm = 0;
	cr_assert_null(hav_tracker_create(&b));
	b = c;
	b.gate = 2.0;
	cr_assert_null(hav_tracker_create(&b));
	hav_tracker_destroy(NULL);
	hav_tracker_estimate e;
	cr_assert_eq(hav_tracker_last(NULL, &e), -EINVAL);
	hav_tracker *t = hav_tracker_create(&c);
	cr_assert_not_null(t);
	cr_assert_eq(hav_tracker_last(t, NULL), -EINVAL);
	cr_assert_eq(hav_tracker_last(t, &e), 0);
	cr_assert_eq(e.valid, 0);
	cr_assert(isnan(e.f_hz));
	cr_assert_eq(hav_tracker_execute(t, NULL, 10, NULL, 0), 0);
	hav_tracker_destroy(t);
}

/* Issue 3: RMS <= 0.05 Hz against the smoothed truth with 2 % jitter, 20 dB SNR, 256 ms. */
Test(tracker, accuracy_with_jitter)
{
	const double f0s[] = {25.0, 33.0, 41.0, 47.0, 53.0, 60.0};
	for (size_t i = 0; i < sizeof f0s / sizeof f0s[0]; i++) {
		hav_drill_profile p;
		hav_drill_profile_default(&p, FS, 100 + i);
		p.f_op_hz = f0s[i];
		p.jitter = 0.02;
		set_snr(&p, 20.0);
		sig s = make_signal(&p, 12.0);
		score r = run_score(&s, 0.0, 0.5);
		cr_log_info("f0 %.0f Hz jitter 2%%: rms %.4f Hz max %.4f Hz valid %zu/%zu", f0s[i],
			    r.rms, r.max_err, r.valid, r.updates);
		cr_expect_eq(r.octave, 0, "f0 %g: %zu octave errors", f0s[i], r.octave);
		cr_expect_geq(r.valid, r.updates * 99 / 100, "f0 %g: %zu of %zu valid", f0s[i],
			      r.valid, r.updates);
		HAV_CHECK_DELTA(r.rms, 0.0, 0.05, "(RMS error, Hz, jitter 2 %%)");
		free_signal(&s);
	}
}

/* Issue 3: <= 0.02 Hz without jitter. */
Test(tracker, accuracy_without_jitter)
{
	const double f0s[] = {25.0, 29.5, 37.0, 44.0, 52.5, 60.0};
	for (size_t i = 0; i < sizeof f0s / sizeof f0s[0]; i++) {
		hav_drill_profile p;
		hav_drill_profile_default(&p, FS, 200 + i);
		p.f_op_hz = f0s[i];
		p.jitter = 0.0;
		set_snr(&p, 20.0);
		sig s = make_signal(&p, 10.0);
		score r = run_score(&s, 0.0, 0.5);
		cr_log_info("f0 %.1f Hz no jitter: rms %.4f Hz max %.4f Hz", f0s[i], r.rms, r.max_err);
		cr_expect_eq(r.octave, 0);
		cr_expect_eq(r.valid, r.updates);
		HAV_CHECK_DELTA(r.rms, 0.0, 0.02, "(RMS error, Hz, no jitter)");
		free_signal(&s);
	}
}

/* Issue 3: no octave error in >= 10^4 windows with the 2nd harmonic twice the fundamental,
 * nor with the fundamental missing (the fundamental is still reported). A fresh tracker per
 * f0 (eight fresh locks), 10 ms hops so 10^4 windows need only 100 s of signal. */
static void octave_case(int missing)
{
	const double f0s[] = {25.0, 30.0, 35.0, 40.0, 45.0, 50.0, 55.0, 60.0};
	size_t windows = 0, valid = 0, octave = 0;
	for (size_t i = 0; i < 8; i++) {
		hav_drill_profile p;
		hav_drill_profile_default(&p, FS, 300 + 17 * (uint64_t)missing + i);
		p.f_op_hz = f0s[i];
		p.harm_amp[1] = 50.0;
		p.harm_amp[0] = missing ? 0.0 : 25.0;
		set_snr(&p, 20.0);
		sig s = make_signal(&p, 12.8);
		score r = run_score(&s, 0.010, 0.0);
		windows += r.updates;
		valid += r.valid;
		octave += r.octave;
		free_signal(&s);
	}
	cr_log_info("%s: %zu windows, %zu valid, %zu octave errors",
		    missing ? "missing fundamental" : "2nd harmonic = 2 x fundamental", windows, valid,
		    octave);
	cr_assert_geq(windows, 10000);
	cr_assert_eq(octave, 0, "%zu octave errors in %zu windows", octave, windows);
	cr_assert_geq(valid, windows * 99 / 100, "%zu of %zu windows valid", valid, windows);
}

Test(tracker, no_octave_error_strong_second_harmonic) { octave_case(0); }
Test(tracker, no_octave_error_missing_fundamental) { octave_case(1); }

/* Issue 3: >= 20 updates per second. */
Test(tracker, update_rate)
{
	hav_drill_profile p;
	hav_drill_profile_default(&p, FS, 7);
	sig s = make_signal(&p, 5.0);
	hav_tracker *t = make_tracker(0.0);
	size_t m = hav_tracker_execute(t, s.z, s.n, NULL, 0);
	cr_assert_eq(m, 0); /* max_out 0: nothing reported ... */
	hav_tracker_estimate e;
	cr_assert_eq(hav_tracker_last(t, &e), 0);
	/* ... but every update was made: index counts them */
	double rate = (double)(e.index + 1) / (5.0 - 0.256);
	cr_log_info("update rate %.1f per s", rate);
	cr_assert_geq(rate, 20.0);
	cr_assert_eq(e.valid, 1);
	hav_tracker_destroy(t);
	free_signal(&s);
}

/* Issue 3: after a 10 % step, within +-0.2 Hz in <= 0.3 s (report time, what a tuner sees). */
Test(tracker, step_settles)
{
	const double f0s[] = {25.0, 33.0, 50.0};
	for (size_t i = 0; i < 3; i++) {
		hav_drill_profile p;
		hav_drill_profile_default(&p, FS, 400 + i);
		p.f_op_hz = f0s[i];
		p.jitter = 0.0; /* the step is to a known value */
		set_snr(&p, 20.0);
		p.n_steps = 2;
		p.steps[0] = (hav_drill_step){3.0, 1.1};
		p.steps[1] = (hav_drill_step){6.0, 1.0};
		sig s = make_signal(&p, 9.0);
		hav_tracker *t = make_tracker(0.0);
		size_t cap = s.n / hav_tracker_hop(t) + 2;
		hav_tracker_estimate *e = malloc(cap * sizeof *e);
		size_t m = hav_tracker_execute(t, s.z, s.n, e, cap);
		const double ts[2] = {3.0, 6.0}, fn[2] = {1.1 * f0s[i], f0s[i]};
		for (int k = 0; k < 2; k++) {
			double settled = ts[k];
			for (size_t j = 0; j < m; j++) {
				if (e[j].t_s < ts[k] || e[j].t_s > ts[k] + 2.0)
					continue;
				if (!e[j].valid || fabs(e[j].f_hz - fn[k]) > 0.2)
					settled = e[j].t_s + 1.0 / 40.0;
			}
			cr_log_info("f0 %g: step to %.1f Hz settled in %.3f s", f0s[i], fn[k],
				    settled - ts[k]);
			cr_expect_leq(settled - ts[k], 0.3, "f0 %g, step to %g Hz: %.3f s", f0s[i],
				      fn[k], settled - ts[k]);
		}
		free(e);
		hav_tracker_destroy(t);
		free_signal(&s);
	}
}

/* Issue 3: follows a start-up ramp 0 -> f0 in 3 s and reports invalid while stopped. */
Test(tracker, ramp_and_stopped)
{
	hav_drill_profile p;
	hav_drill_profile_default(&p, FS, 500);
	p.idle_s = 1.5;
	p.ramp_s = 3.0;
	p.stop_s = 7.0;
	set_snr(&p, 20.0);
	sig s = make_signal(&p, 9.0);
	hav_tracker *t = make_tracker(0.0);
	size_t cap = s.n / hav_tracker_hop(t) + 2;
	hav_tracker_estimate *e = malloc(cap * sizeof *e);
	size_t m = hav_tracker_execute(t, s.z, s.n, e, cap);
	size_t stopped = 0, ramp = 0, ramp_valid = 0;
	double ramp_max = 0.0;
	double half = 0.5 * (double)hav_tracker_window(t) / FS;
	for (size_t j = 0; j < m; j++) {
		double tc = e[j].t_center_s;
		double truth = s.fsm[(size_t)llround(tc * FS)];
		if (tc + half < 1.5 || tc - half > 7.0) { /* the whole window is a stopped drill */
			stopped++;
			cr_expect_eq(e[j].valid, 0, "valid (%.2f Hz) at t %.3f while stopped",
				     e[j].f_hz, e[j].t_s);
			cr_expect(isnan(e[j].f_hz));
		} else if (truth >= 22.0 && tc < 4.5) { /* ramp, above the search floor */
			ramp++;
			if (e[j].valid) {
				ramp_valid++;
				double err = fabs(e[j].f_hz - truth);
				ramp_max = err > ramp_max ? err : ramp_max;
			}
		}
	}
	cr_log_info("ramp: %zu/%zu valid, max error %.3f Hz vs truth at window centre; %zu "
		    "stopped windows", ramp_valid, ramp, ramp_max, stopped);
	cr_assert_geq(stopped, 80);
	cr_assert_geq(ramp, 20);
	cr_expect_geq(ramp_valid, ramp * 9 / 10);
	HAV_CHECK_DELTA(ramp_max, 0.0, 0.3, "(ramp tracking error)");
	free(e);
	hav_tracker_destroy(t);
	free_signal(&s);
}

static size_t count_valid(const float *x, size_t n)
{
	hav_tracker *t = make_tracker(0.0);
	size_t cap = n / hav_tracker_hop(t) + 2, v = 0;
	hav_tracker_estimate *e = malloc(cap * sizeof *e);
	size_t m = hav_tracker_execute(t, x, n, e, cap);
	for (size_t j = 0; j < m; j++)
		v += (size_t)e[j].valid;
	free(e);
	hav_tracker_destroy(t);
	return v;
}

static uint64_t lcg(uint64_t *s)
{
	*s = *s * 6364136223846793005ull + 1442695040888963407ull;
	return *s >> 11;
}

static double gauss(uint64_t *s)
{
	double u = ((double)lcg(s) + 0.5) * 0x1.0p-53, v = ((double)lcg(s) + 0.5) * 0x1.0p-53;
	return sqrt(-2.0 * log(u)) * cos(2.0 * M_PI * v);
}

/* Honest validity: broadband noise (white, and red: integrated white) gives no estimate. */
Test(tracker, broadband_noise_is_invalid)
{
	size_t n = (size_t)(20.0 * FS);
	float *x = malloc(n * sizeof *x);
	uint64_t st = 99;
	for (size_t i = 0; i < n; i++)
		x[i] = (float)(30.0 * gauss(&st));
	size_t v_white = count_valid(x, n);
	double y = 0.0;
	for (size_t i = 0; i < n; i++) { /* red: one-pole at 10 Hz on white */
		y += (1.0 - exp(-2.0 * M_PI * 10.0 / FS)) * (300.0 * gauss(&st) - y);
		x[i] = (float)y;
	}
	size_t v_red = count_valid(x, n);
	cr_log_info("valid updates: white %zu, red %zu", v_white, v_red);
	cr_expect_eq(v_white, 0);
	cr_expect_eq(v_red, 0);
	free(x);
}

/* Honest validity: a drill buried 20 dB under the noise gives no estimate. */
Test(tracker, low_snr_is_invalid)
{
	hav_drill_profile p;
	hav_drill_profile_default(&p, FS, 600);
	set_snr(&p, -20.0);
	sig s = make_signal(&p, 20.0);
	size_t v = count_valid(s.z, s.n);
	cr_log_info("SNR -20 dB: %zu valid updates", v);
	cr_expect_eq(v, 0);
	free_signal(&s);
}

Test(tracker, block_size_invariant_and_allocation_free)
{
	hav_drill_profile p;
	hav_drill_profile_default(&p, FS, 700);
	p.wander = 0.1;
	p.wander_period_s = 2.0;
	sig s = make_signal(&p, 4.0);
	hav_tracker *a = make_tracker(0.0), *b = make_tracker(0.0);
	size_t cap = s.n / hav_tracker_hop(a) + 2;
	hav_tracker_estimate *ea = malloc(cap * sizeof *ea), *eb = malloc(cap * sizeof *eb);
	size_t ma = hav_tracker_execute(a, s.z, s.n, ea, cap);
	size_t mb = 0, off = 0;
	const size_t chunks[] = {251, 1, 7, 2560, 999, 13};
	long before = hav_test_alloc_count();
	for (size_t k = 0; off < s.n; k++) {
		size_t c = chunks[k % 6];
		if (c > s.n - off)
			c = s.n - off;
		mb += hav_tracker_execute(b, s.z + off, c, eb + mb, cap - mb);
		off += c;
	}
	cr_assert_eq(hav_test_alloc_count(), before, "execute allocated");
	cr_assert_eq(ma, mb);
	for (size_t i = 0; i < ma; i++) {
		cr_assert_eq(ea[i].valid, eb[i].valid);
		if (ea[i].valid)
			cr_assert_eq(ea[i].f_hz, eb[i].f_hz, "update %zu: %.9g vs %.9g", i, ea[i].f_hz,
				     eb[i].f_hz);
	}
	hav_tracker_reset(b);
	cr_assert_eq(hav_tracker_execute(b, s.z, s.n, eb, cap), ma);
	cr_assert_eq(eb[ma - 1].f_hz, ea[ma - 1].f_hz);
	free(ea);
	free(eb);
	hav_tracker_destroy(a);
	hav_tracker_destroy(b);
	free_signal(&s);
}

/* The stride lets the tracker read one channel of interleaved frames. */
Test(tracker, strided_input)
{
	hav_drill_profile p;
	hav_drill_profile_default(&p, FS, 800);
	sig s = make_signal(&p, 2.0);
	float *fr = calloc(6 * s.n, sizeof *fr);
	for (size_t i = 0; i < s.n; i++)
		fr[6 * i + 5] = s.z[i];
	hav_tracker_config c;
	hav_tracker_config_default(&c, FS);
	c.stride = 6;
	hav_tracker *t = hav_tracker_create(&c), *u = make_tracker(0.0);
	hav_tracker_execute(t, fr + 5, s.n, NULL, 0);
	hav_tracker_execute(u, s.z, s.n, NULL, 0);
	hav_tracker_estimate et, eu;
	hav_tracker_last(t, &et);
	hav_tracker_last(u, &eu);
	cr_assert_eq(et.valid, 1);
	cr_assert_eq(et.f_hz, eu.f_hz);
	hav_tracker_destroy(t);
	hav_tracker_destroy(u);
	free(fr);
	free_signal(&s);
}

/* The Hann-corrected Jacobsen interpolation is exact for clean lines: a noise-free two-harmonic
 * signal anywhere in 25..60 Hz (every sub-bin position) is located within 10 mHz (an
 * uncorrected or rectangular-window estimator is off by up to ~0.1 bin = 0.4 Hz here), and
 * Hann leakage of the clean lines is not taken for harmonics. */
Test(tracker, sub_bin_interpolation_is_unbiased)
{
	size_t n = (size_t)(1.0 * FS);
	float *x = malloc(n * sizeof *x);
	double worst = 0.0;
	for (int k = 0; k <= 94; k++) {
		double f = 25.0 + 0.37 * k;
		for (size_t i = 0; i < n; i++) {
			double ph = 2.0 * M_PI * f * (double)i / FS;
			x[i] = (float)(50.0 * sin(ph + 0.4) + 16.0 * sin(2.0 * ph + 1.1));
		}
		hav_tracker *t = make_tracker(0.0);
		hav_tracker_execute(t, x, n, NULL, 0);
		hav_tracker_estimate e;
		hav_tracker_last(t, &e);
		cr_assert_eq(e.valid, 1, "f %.2f not detected", f);
		worst = fmax(worst, fabs(e.f_hz - f));
		hav_tracker_destroy(t);
	}
	cr_log_info("clean two-line signal, 25..59.8 Hz: worst error %.5f Hz", worst);
	HAV_CHECK_DELTA(worst, 0.0, 0.01, "(Hz)");
	free(x);
}

/* A working day in 20 s: idle, start-up ramp, collaring at 0.7 f_op, +-10 % wander, a piezo
 * DC-shift artefact (200 m/s² decaying over 0.3 s): no octave error, the accuracy target kept
 * while running above the search floor. */
Test(tracker, realistic_profile_with_dc_shift)
{
	hav_drill_profile p;
	hav_drill_profile_default(&p, FS, 77);
	p.idle_s = 1.0;
	p.ramp_s = 3.0;
	p.collar_s = 3.0;
	p.collar_ratio = 0.7;
	p.wander = 0.1;
	p.wander_period_s = 8.0;
	p.dc_t_s = 8.0;
	p.dc_amp = 200.0;
	p.dc_tau_s = 0.3;
	set_snr(&p, 20.0);
	sig s = make_signal(&p, 20.0);
	hav_tracker *t = make_tracker(0.0);
	size_t cap = s.n / hav_tracker_hop(t) + 2, running = 0, valid = 0, octave = 0;
	hav_tracker_estimate *e = malloc(cap * sizeof *e);
	size_t m = hav_tracker_execute(t, s.z, s.n, e, cap);
	double se = 0.0;
	for (size_t j = 0; j < m; j++) {
		double truth = s.fsm[(size_t)llround(e[j].t_center_s * FS)];
		if (truth < 21.0)
			continue;
		running++;
		if (!e[j].valid)
			continue;
		valid++;
		double err = e[j].f_hz - truth;
		if (fabs(err) > 0.2 * truth)
			octave++;
		else
			se += err * err;
	}
	double rms = sqrt(se / (double)(valid - octave));
	cr_log_info("realistic: %zu running windows, %zu valid, %zu octave, rms %.4f Hz", running,
		    valid, octave, rms);
	cr_assert_eq(octave, 0);
	cr_assert_geq(valid, running * 98 / 100);
	HAV_CHECK_DELTA(rms, 0.0, 0.05, "(Hz)");
	free(e);
	hav_tracker_destroy(t);
	free_signal(&s);
}

/* A non-finite sample gives invalid updates while it is in the window, then the lock returns. */
Test(tracker, non_finite_sample)
{
	hav_drill_profile p;
	hav_drill_profile_default(&p, FS, 900);
	sig s = make_signal(&p, 3.0);
	s.z[15000] = NAN;
	hav_tracker *t = make_tracker(0.0);
	size_t cap = s.n / hav_tracker_hop(t) + 2, bad_valid = 0, after_valid = 0, after = 0;
	hav_tracker_estimate *e = malloc(cap * sizeof *e);
	size_t m = hav_tracker_execute(t, s.z, s.n, e, cap);
	for (size_t j = 0; j < m; j++) {
		double t0 = e[j].t_s - 0.256;
		if (t0 <= 1.5 && e[j].t_s >= 1.5)
			bad_valid += (size_t)e[j].valid;
		if (t0 > 1.7) {
			after++;
			after_valid += (size_t)e[j].valid;
		}
	}
	cr_assert_eq(bad_valid, 0);
	cr_assert_gt(after, 20);
	cr_assert_eq(after_valid, after);
	free(e);
	hav_tracker_destroy(t);
	free_signal(&s);
}
