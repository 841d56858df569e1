// SPDX-License-Identifier: MIT
// Tests of the percussive drill excitation generator (PHYSICS.md §4, thesis §2.3).
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <criterion/criterion.h>

#include "support/alloc_count.h"
#include "support/check.h"
#include "drill.h"
#include "spectrum.h"

#define FS 10000.0

typedef struct run {
	size_t n;
	double *acc, *fi, *fs;
} run;

static run generate(const hav_drill_profile *p, double dur)
{
	run r;
	r.n = (size_t)(dur * p->fs_hz);
	r.acc = malloc(3 * r.n * sizeof *r.acc);
	r.fi = malloc(r.n * sizeof *r.fi);
	r.fs = malloc(r.n * sizeof *r.fs);
	cr_assert(r.acc && r.fi && r.fs);
	hav_drill *d = hav_drill_create(p);
	cr_assert_not_null(d);
	hav_drill_execute(d, r.acc, r.fi, r.fs, r.n);
	hav_drill_destroy(d);
	return r;
}

static void run_free(run *r)
{
	free(r->acc);
	free(r->fi);
	free(r->fs);
}

Test(drill, bad_arguments)
{
	hav_drill_profile p, b;
	errno = 0;
	cr_assert_null(hav_drill_create(NULL));
	cr_assert_eq(errno, EINVAL);
	hav_drill_profile_default(&p, FS, 1);
	b = p;
	b.fs_hz = 50.0;
	errno = 0;
	cr_assert_null(hav_drill_create(&b));
	cr_assert_eq(errno, EINVAL);
	b = p;
	b.f_op_hz = 0.0;
	cr_assert_null(hav_drill_create(&b));
	b = p;
	b.jitter = 0.5;
	cr_assert_null(hav_drill_create(&b));
	b = p;
	b.n_steps = HAV_DRILL_MAX_STEPS + 1;
	cr_assert_null(hav_drill_create(&b));
	b = p;
	b.n_steps = 1;
	b.steps[0] = (hav_drill_step){1.0, 10.0};
	cr_assert_null(hav_drill_create(&b));
	b = p;
	b.ring_f_hi_hz = 0.49 * FS;
	cr_assert_null(hav_drill_create(&b));
	b = p;
	b.harm_amp[3] = NAN;
	cr_assert_null(hav_drill_create(&b));
	b = p;
	b.ring_modes = 5;
	cr_assert_null(hav_drill_create(&b));
	b = p;
	b.collar_s = 1.0;
	b.collar_ratio = 0.0;
	cr_assert_null(hav_drill_create(&b));
	b = p;
	b.smooth_s = 3.0;
	cr_assert_null(hav_drill_create(&b));
	b = p;
	b.wander = 0.5;
	cr_assert_null(hav_drill_create(&b));
	hav_drill_destroy(NULL);
	cr_assert(isnan(hav_drill_profile_f(NULL, 1.0)));
	cr_assert(isnan(hav_drill_time(NULL)));
	cr_assert_null(hav_drill_get_profile(NULL));
	hav_drill_profile_default(NULL, FS, 1); /* no crash */
	hav_drill *d = hav_drill_create(&p);
	cr_assert_not_null(d);
	hav_drill_execute(d, NULL, NULL, NULL, 10); /* ignored */
	HAV_CHECK_DELTA(hav_drill_time(d), 0.0, 0.0);
	hav_drill_destroy(d);
}

/* Seeded and deterministic: one call = odd chunks, bit for bit; reset repeats; seeds differ. */
Test(drill, deterministic_and_block_size_invariant)
{
	hav_drill_profile p;
	hav_drill_profile_default(&p, FS, 42);
	p.wander = 0.1;
	p.idle_s = 0.2;
	p.ramp_s = 0.5;
	p.dc_t_s = 1.0;
	p.dc_amp = 5.0;
	size_t n = 30000;
	double *a = malloc(3 * n * sizeof *a), *b = malloc(3 * n * sizeof *b);
	double *fa = malloc(n * sizeof *fa), *fb = malloc(n * sizeof *fb);
	double *sa = malloc(n * sizeof *sa), *sb = malloc(n * sizeof *sb);
	hav_drill *d = hav_drill_create(&p), *e = hav_drill_create(&p);
	hav_drill_execute(d, a, fa, sa, n);
	const size_t chunks[] = {251, 1, 2, 4093, 77};
	size_t off = 0;
	long before = hav_test_alloc_count();
	for (size_t k = 0; off < n; k++) {
		size_t c = chunks[k % 5] < n - off ? chunks[k % 5] : n - off;
		hav_drill_execute(e, b + 3 * off, fb + off, sb + off, c);
		off += c;
	}
	cr_assert_eq(hav_test_alloc_count(), before, "execute allocated");
	cr_assert_eq(memcmp(a, b, 3 * n * sizeof *a), 0);
	cr_assert_eq(memcmp(fa, fb, n * sizeof *fa), 0);
	cr_assert_eq(memcmp(sa, sb, n * sizeof *sa), 0);
	HAV_CHECK_DELTA(hav_drill_time(e), (double)n / FS, 1e-12);
	hav_drill_reset(e);
	hav_drill_execute(e, b, NULL, NULL, n);
	cr_assert_eq(memcmp(a, b, 3 * n * sizeof *a), 0, "reset does not repeat");
	hav_drill_profile q = p;
	q.seed = 43;
	hav_drill *g = hav_drill_create(&q);
	hav_drill_execute(g, b, NULL, NULL, n);
	cr_assert_neq(memcmp(a, b, 3 * n * sizeof *a), 0, "seed ignored");
	hav_drill_destroy(d);
	hav_drill_destroy(e);
	hav_drill_destroy(g);
	free(a);
	free(b);
	free(fa);
	free(fb);
	free(sa);
	free(sb);
}

/* Thesis §2.3 levels: ~50 m/s² at the ~33 Hz fundamental on the working axis (z), a second
 * harmonic, and much more energy at high frequency than at the fundamental (unweighted). */
Test(drill, thesis_levels)
{
	hav_drill_profile p;
	hav_drill_profile_default(&p, FS, 3);
	p.jitter = 0.0; /* a clean line to measure */
	run r = generate(&p, 10.0);
	/* single-bin DFT over an integer number of cycles (330 cycles in 10 s) */
	double amp[3] = {0, 0, 0}, hf = 0.0;
	for (int ax = 0; ax < 3; ax++) {
		double re = 0.0, im = 0.0;
		for (size_t i = 0; i < r.n; i++) {
			double w = 2.0 * M_PI * 33.0 * (double)i / FS;
			re += r.acc[3 * i + (size_t)ax] * cos(w);
			im -= r.acc[3 * i + (size_t)ax] * sin(w);
		}
		amp[ax] = 2.0 * hypot(re, im) / (double)r.n;
	}
	cr_log_info("fundamental amplitude x %.2f y %.2f z %.2f m/s²", amp[0], amp[1], amp[2]);
	HAV_CHECK_REL(amp[2], 50.0, 0.02, "(working axis z at 33 Hz)");
	HAV_CHECK_REL(amp[0], 0.4 * 50.0, 0.05);
	cr_assert_gt(amp[2], amp[0]);
	cr_assert_gt(amp[2], amp[1]);
	/* energy above 500 Hz vs the fundamental, from the Welch PSD of z */
	hav_spectrum_config c;
	hav_spectrum_config_default(&c, FS, 1);
	c.nfft = 4096;
	hav_spectrum *s = hav_spectrum_create(&c);
	float *z = malloc(r.n * sizeof *z);
	for (size_t i = 0; i < r.n; i++)
		z[i] = (float)r.acc[3 * i + 2];
	hav_spectrum_execute(s, z, r.n);
	size_t nb = hav_spectrum_bins(s);
	double *psd = malloc(nb * sizeof *psd), df = hav_spectrum_df(s);
	hav_spectrum_psd(s, 0, psd);
	for (size_t k = (size_t)(500.0 / df); k < nb; k++)
		hf += psd[k] * df;
	double fund_ms = 0.5 * 50.0 * 50.0;
	cr_log_info("r.m.s. above 500 Hz %.1f m/s², fundamental %.1f m/s² r.m.s.", sqrt(hf),
		    sqrt(fund_ms));
	cr_assert_gt(hf, 4.0 * fund_ms, "most energy must sit far higher than f_op");
	free(psd);
	free(z);
	hav_spectrum_destroy(s);
	run_free(&r);
}

/* Period jitter and the truths: f_inst varies cycle to cycle with the configured r.m.s.;
 * the long-run impact rate is the profile; f_smooth is the centred triangular average. */
Test(drill, jitter_and_frequency_truths)
{
	hav_drill_profile p;
	hav_drill_profile_default(&p, FS, 5);
	p.jitter = 0.02;
	hav_drill *d = hav_drill_create(&p);
	size_t n = (size_t)(60.0 * FS);
	double *acc = malloc(3 * n * sizeof *acc), *fi = malloc(n * sizeof *fi),
	       *fs = malloc(n * sizeof *fs);
	hav_drill_execute(d, acc, fi, fs, n);
	double se = 0.0, mean = 0.0;
	for (size_t i = 0; i < n; i++) {
		se += (fi[i] / 33.0 - 1.0) * (fi[i] / 33.0 - 1.0);
		mean += fi[i];
	}
	mean /= (double)n;
	HAV_CHECK_REL(sqrt(se / (double)n), 0.02, 0.1, "(cycle jitter r.m.s.)");
	HAV_CHECK_REL(mean, 33.0, 0.002, "(mean rate = profile)");
	double impacts = (double)hav_drill_impacts(d);
	HAV_CHECK_DELTA(impacts, 33.0 * 60.0, 6.0); /* random walk: ~0.02 sqrt(1980) = 0.9 cycle */
	/* f_smooth at i is the triangle of full length 2B - 1 (B = smooth_s fs / 2) over f_inst */
	size_t B = (size_t)lround(0.5 * p.smooth_s * FS);
	for (size_t i = 20000; i < n - 20000; i += 77777) {
		double s = 0.0, w = 0.0;
		for (size_t j = i - (B - 1); j <= i + (B - 1); j++) {
			double wt = (double)B - fabs((double)j - (double)i);
			s += wt * fi[j];
			w += wt;
		}
		HAV_CHECK_DELTA(fs[i], s / w, 1e-9);
	}
	hav_drill_destroy(d);
	free(acc);
	free(fi);
	free(fs);
}

/* The timeline: idle (noise only), ramp, collaring, steps, wander, stop. */
Test(drill, timeline)
{
	hav_drill_profile p;
	hav_drill_profile_default(&p, FS, 9);
	p.jitter = 0.0;
	p.smooth_s = 0.0;
	p.idle_s = 1.0;
	p.ramp_s = 2.0;
	p.collar_s = 2.0;
	p.collar_ratio = 0.7;
	p.collar_end_s = 0.5;
	p.n_steps = 1;
	p.steps[0] = (hav_drill_step){8.0, 1.1};
	p.stop_s = 10.0;
	run r = generate(&p, 11.0);
	HAV_CHECK_DELTA(hav_drill_profile_f(&p, 0.5), 0.0, 0.0);
	HAV_CHECK_DELTA(hav_drill_profile_f(&p, 2.0), 0.5 * 0.7 * 33.0, 1e-9);
	HAV_CHECK_DELTA(hav_drill_profile_f(&p, 4.0), 0.7 * 33.0, 1e-9);
	HAV_CHECK_DELTA(hav_drill_profile_f(&p, 5.25), 0.85 * 33.0, 1e-9);
	HAV_CHECK_DELTA(hav_drill_profile_f(&p, 7.0), 33.0, 1e-9);
	HAV_CHECK_DELTA(hav_drill_profile_f(&p, 9.0), 36.3, 1e-9);
	HAV_CHECK_DELTA(hav_drill_profile_f(&p, 10.5), 0.0, 0.0);
	const double ts[] = {0.5, 2.0, 4.0, 7.0, 9.0, 10.5};
	for (size_t k = 0; k < 6; k++) {
		size_t i = (size_t)(ts[k] * FS);
		HAV_CHECK_DELTA(r.fs[i], hav_drill_profile_f(&p, ts[k]), 1e-9);
		HAV_CHECK_DELTA(r.fi[i], hav_drill_profile_f(&p, ts[k]), 1e-9);
	}
	/* idle: only sensor noise */
	double ms = 0.0;
	size_t n0 = (size_t)(0.9 * FS);
	for (size_t i = 0; i < n0; i++)
		ms += r.acc[3 * i + 2] * r.acc[3 * i + 2];
	HAV_CHECK_REL(sqrt(ms / (double)n0), p.noise_rms, 0.05, "(stopped: noise only)");
	/* after the stop and the last ringing: noise only again */
	ms = 0.0;
	for (size_t i = (size_t)(10.1 * FS); i < r.n; i++)
		ms += r.acc[3 * i + 2] * r.acc[3 * i + 2];
	HAV_CHECK_REL(sqrt(ms / (double)(r.n - (size_t)(10.1 * FS))), p.noise_rms, 0.05);
	run_free(&r);

	hav_drill_profile w;
	hav_drill_profile_default(&w, FS, 9);
	w.wander = 0.1;
	w.wander_period_s = 5.0;
	double lo = INFINITY, hi = -INFINITY;
	for (double t = 0.0; t < 60.0; t += 0.01) {
		double f = hav_drill_profile_f(&w, t);
		lo = fmin(lo, f);
		hi = fmax(hi, f);
	}
	cr_log_info("wander: %.2f .. %.2f Hz", lo, hi);
	cr_assert_geq(lo, 33.0 * 0.9 - 1e-9);
	cr_assert_leq(hi, 33.0 * 1.1 + 1e-9);
	cr_assert_lt(lo, 33.0 * 0.93);
	cr_assert_gt(hi, 33.0 * 1.07);
}

/* The impact ringing carries no DC (the body does not drift); the optional DC-shift artefact
 * adds a decaying offset after the first impact past dc_t_s. */
Test(drill, dc_content_and_dc_shift)
{
	hav_drill_profile p;
	hav_drill_profile_default(&p, FS, 13);
	p.jitter = 0.0; /* 330 whole cycles in 10 s: the periodic part has zero mean */
	run r = generate(&p, 10.0);
	double m = 0.0;
	for (size_t i = 0; i < r.n; i++)
		m += r.acc[3 * i + 2];
	m /= (double)r.n;
	cr_log_info("mean of z without artefact %.4f m/s²", m);
	HAV_CHECK_DELTA(m, 0.0, 0.01);
	run_free(&r);
	p.dc_t_s = 2.0;
	p.dc_amp = 40.0;
	p.dc_tau_s = 0.5;
	r = generate(&p, 4.0);
	double before = 0.0, after = 0.0;
	for (size_t i = (size_t)(1.5 * FS); i < (size_t)(1.95 * FS); i++)
		before += r.acc[3 * i + 2];
	for (size_t i = (size_t)(2.05 * FS); i < (size_t)(2.25 * FS); i++)
		after += r.acc[3 * i + 2];
	before /= 0.45 * FS;
	after /= 0.2 * FS;
	cr_log_info("mean before %.3f, after %.3f m/s²", before, after);
	HAV_CHECK_DELTA(before, 0.0, 1.0);
	cr_assert_gt(after, 20.0); /* 40 e^{-t/0.5} over 0.05..0.25 s */
	run_free(&r);
}
