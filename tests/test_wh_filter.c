// SPDX-License-Identifier: MIT
// Tests of dsp/wh_filter: accuracy against the analog Wh, the ISO 8041-1 mask, the check value,
// transient (burst) response against tests/ref/wh_bursts.csv, streaming and RT properties.
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <criterion/criterion.h>

#include "support/alloc_count.h"
#include "support/check.h"
#include "wh_filter.h"

static const double full_rates[] = { 5000, 5120, 6000, 7161.458, 8000, 10000, 12800, 16384,
				     20000, 25600, 44100, 48000, 50000, 96000, 192000 };
static const double limited_rates[] = { 1000, 1024, 1500, 2000, 2560, 3000, 4000, 4999 };

/* 20 log10 |Hd/Ha| */
static double err_db(const hav_wh_filter *f, double fr)
{
	return 20 * log10(cabs(hav_wh_filter_response(f, fr)) / hav_wh_analog_mag(fr));
}

Test(wh_filter, analog_check_value)
{
	/* ISO 8041-1 reference: 79.577 Hz (500 rad/s), 10 m/s^2 reads 2.020 m/s^2 (rounded). */
	HAV_CHECK_DELTA(10 * hav_wh_analog_mag(500 / (2 * M_PI)), 2.020, 0.0005);
	/* PHYSICS.md §1: above ~16 Hz Wh ~ 15.9/f (the a-v transition); within 5 % at 100-400 Hz */
	HAV_CHECK_REL(hav_wh_analog_mag(200), 15.9 / 200, 0.05);
	/* band-limiting: 6.31 Hz and 1259 Hz carry the Q = 1/sqrt(2) corners (-3 dB) times Ht */
	cr_assert(cabs(hav_wh_analog(0)) == 0.0, "Wh is exactly 0 at DC");
}

Test(wh_filter, within_0_1_dB_for_every_full_rate)
{
	for (size_t r = 0; r < sizeof full_rates / sizeof *full_rates; r++) {
		hav_wh_filter *f = hav_wh_filter_create(full_rates[r]);
		cr_assert_not_null(f);
		cr_assert_eq(hav_wh_filter_band_limited(f), 0);
		double worst = 0;
		for (int i = 0; i < 2000; i++) {
			double fr = 6.3 * pow(1250 / 6.3, i / 1999.0);
			double e = fabs(err_db(f, fr));
			cr_assert(isfinite(e));
			worst = fmax(worst, e);
		}
		cr_assert(worst <= 0.1, "fs %g Hz: worst error %.4f dB over 6.3-1250 Hz (limit 0.1)",
			  full_rates[r], worst);
		hav_wh_filter_destroy(f);
	}
}

/* ISO 8041-1 Tables 4-5 tolerance on Wh, limits including uncertainty (PHYSICS.md §1). */
static void mask(double fr, double *lo, double *hi)
{
	const double ft1 = pow(10, 0.6), ft2 = 10, ft3 = pow(10, 2.9), ft4 = pow(10, 3.3);
	if (fr >= ft2 && fr <= ft3) {
		*lo = 0.89;
		*hi = 1.12;
	} else if ((fr >= ft1 && fr < ft2) || (fr > ft3 && fr <= ft4)) {
		*lo = 0.79;
		*hi = 1.26;
	} else {
		*lo = 0;
		*hi = 1.26;
	}
}

static void check_mask(double fs)
{
	hav_wh_filter *f = hav_wh_filter_create(fs);
	cr_assert_not_null(f);
	for (int i = 0; i < 3000; i++) {
		double fr = 0.5 * pow(0.45 * fs / 0.5, i / 2999.0), lo, hi;
		double ratio = cabs(hav_wh_filter_response(f, fr)) / hav_wh_analog_mag(fr);
		mask(fr, &lo, &hi);
		cr_assert(isfinite(ratio) && ratio >= lo && ratio <= hi,
			  "fs %g Hz: |Hd/Ha| = %.4f at %.2f Hz outside the mask [%.2f, %.2f]", fs,
			  ratio, fr, lo, hi);
	}
	hav_wh_filter_destroy(f);
}

Test(wh_filter, inside_iso8041_mask_below_0_45_fs)
{
	for (size_t r = 0; r < sizeof full_rates / sizeof *full_rates; r++)
		check_mask(full_rates[r]);
	for (size_t r = 0; r < sizeof limited_rates / sizeof *limited_rates; r++)
		check_mask(limited_rates[r]);
}

Test(wh_filter, band_limited_rates_run_and_say_so)
{
	/* README states the measured accuracy (worst 0.31 dB, at 2560 Hz); this pins it:
	 * <= 0.35 dB from 6.3 Hz to min(1250 Hz, 0.45 fs). Above 1250 Hz only the mask holds. */
	for (size_t r = 0; r < sizeof limited_rates / sizeof *limited_rates; r++) {
		hav_wh_filter *f = hav_wh_filter_create(limited_rates[r]);
		cr_assert_not_null(f);
		cr_assert_eq(hav_wh_filter_band_limited(f), 1);
		for (int i = 0; i < 500; i++) {
			double top = fmin(1250, 0.45 * limited_rates[r]);
			double fr = 6.3 * pow(top / 6.3, i / 499.0);
			cr_assert(fabs(err_db(f, fr)) <= 0.35, "fs %g: %.3f dB at %.1f Hz",
				  limited_rates[r], err_db(f, fr), fr);
		}
		hav_wh_filter_destroy(f);
	}
}

static double sine_rms(double fs, double fr, double rms_in, double seconds, double settle)
{
	hav_wh_filter *f = hav_wh_filter_create(fs);
	size_t n = (size_t)(seconds * fs), skip = (size_t)(settle * fs);
	float *x = malloc(n * sizeof *x);
	double acc = 0;
	for (size_t i = 0; i < n; i++)
		x[i] = (float)(rms_in * sqrt(2.0) * sin(2 * M_PI * fr * (double)i / fs));
	hav_wh_filter_execute(f, x, x, n);
	for (size_t i = skip; i < n; i++)
		acc += (double)x[i] * x[i];
	free(x);
	hav_wh_filter_destroy(f);
	return sqrt(acc / (double)(n - skip));
}

Test(wh_filter, check_value_79_577_Hz_reads_2_020)
{
	/* ISO 8041-1 reference condition; the tolerance is +-0.5 %. Whole cycles of the
	 * tone (about 10 s after 2 s of settling) make the r.m.s. window exact. */
	const double rates[] = { 5000, 7161.458, 10000, 48000 };
	for (size_t r = 0; r < 4; r++)
		HAV_CHECK_REL(sine_rms(rates[r], 500 / (2 * M_PI), 10.0, 12.0, 2.0), 2.020, 0.005,
			      "at fs %g", rates[r]);
}

/* Must match burst() in tests/ref/wh_bursts.py. */
static size_t burst(double fs, int cycles, double amp, float *x, size_t cap)
{
	double f = 500 / (2 * M_PI);
	size_t n = (size_t)floor(cycles * fs / f);
	memset(x, 0, cap * sizeof *x);
	for (size_t i = 0; i < n && i < cap; i++) {
		double ph = f * (double)i / fs + 0.5;
		x[i] = (float)(amp * (2 * (ph - floor(ph)) - 1));
	}
	return n;
}

Test(wh_filter, burst_response_within_2_percent_of_analog)
{
	FILE *ref = fopen("tests/ref/wh_bursts.csv", "r");
	char line[256];
	int rows = 0;
	cr_assert_not_null(ref, "tests/ref/wh_bursts.csv (run from the project root)");
	cr_assert_not_null(fgets(line, sizeof line, ref));
	while (fgets(line, sizeof line, ref)) {
		double fs, amp, win, want;
		int cycles;
		cr_assert_eq(sscanf(line, "%lf,%d,%lf,%lf,%lf", &fs, &cycles, &amp, &win, &want), 5);
		size_t m = (size_t)lround(win * fs);
		float *x = malloc(m * sizeof *x);
		burst(fs, cycles, amp, x, m);
		hav_wh_filter *f = hav_wh_filter_create(fs);
		hav_wh_filter_execute(f, x, x, m);
		double acc = 0;
		for (size_t i = 0; i < m; i++)
			acc += (double)x[i] * x[i];
		HAV_CHECK_REL(sqrt(acc / (double)m), want, 0.02, "fs %g, %d cycles, window %g s", fs,
			      cycles, win);
		hav_wh_filter_destroy(f);
		free(x);
		rows++;
	}
	fclose(ref);
	cr_assert_eq(rows, 40);
}

static void fill_noise(float *x, size_t n, unsigned seed)
{
	srand(seed);
	for (size_t i = 0; i < n; i++)
		x[i] = (float)(100.0 * (rand() / (double)RAND_MAX - 0.5));
}

Test(wh_filter, block_size_invariant)
{
	const size_t n = 50000;
	float *x = malloc(n * sizeof *x), *a = malloc(n * sizeof *a), *b = malloc(n * sizeof *b);
	fill_noise(x, n, 3);
	hav_wh_filter *f = hav_wh_filter_create(7161.458);
	hav_wh_filter_execute(f, x, a, n);
	hav_wh_filter_reset(f);
	srand(11);
	for (size_t i = 0, k; i < n; i += k) {
		k = i == 0 ? 251 : 1 + (size_t)rand() % 700;
		if (k > n - i)
			k = n - i;
		hav_wh_filter_execute(f, x + i, b + i, k);
	}
	cr_assert_eq(memcmp(a, b, n * sizeof *a), 0, "chunked output differs from one call");
	hav_wh_filter_destroy(f);
	free(x);
	free(a);
	free(b);
}

Test(wh_filter, a_repeated_rate_gives_the_same_filter)
{
	/* the design of the last rate is kept per thread and copied (havd builds six per
	 * stream, dozens at a burst): the copy must be the design, bit for bit */
	const size_t n = 20000;
	float *x = malloc(n * sizeof *x), *y[4];
	double fs[4] = {10000.0, 10000.0, 6000.0, 10000.0};
	struct timespec t0, t1;

	fill_noise(x, n, 5);
	for (int i = 0; i < 4; i++) {
		y[i] = malloc(n * sizeof *y[i]);
		clock_gettime(CLOCK_MONOTONIC, &t0);
		hav_wh_filter *f = hav_wh_filter_create(fs[i]);
		clock_gettime(CLOCK_MONOTONIC, &t1);
		cr_assert(f);
		cr_log_info("create(%g): %.3f ms", fs[i],
			    (double)(t1.tv_sec - t0.tv_sec) * 1e3 + (double)(t1.tv_nsec - t0.tv_nsec) * 1e-6);
		cr_assert_eq(hav_wh_filter_fs(f), fs[i]);
		cr_assert_eq(hav_wh_filter_band_limited(f), fs[i] < HAV_WH_FS_FULL);
		hav_wh_filter_execute(f, x, y[i], n);
		hav_wh_filter_destroy(f);
	}
	cr_assert_eq(memcmp(y[0], y[1], n * sizeof *x), 0, "the copied design differs");
	cr_assert_eq(memcmp(y[0], y[3], n * sizeof *x), 0, "a redesign after another rate differs");
	cr_assert_neq(memcmp(y[0], y[2], n * sizeof *x), 0, "6 kHz was given the 10 kHz design");
	/* a bad rate after a good one is still refused */
	cr_assert_null(hav_wh_filter_create(NAN));
	for (int i = 0; i < 4; i++)
		free(y[i]);
	free(x);
}

Test(wh_filter, execute3_equals_three_single_filters)
{
	const size_t n = 20011;
	float *in = malloc(n * 6 * sizeof *in), *out = malloc(n * 3 * sizeof *out);
	float *one = malloc(n * sizeof *one);
	hav_wh_filter *f3[3], *g = hav_wh_filter_create(10000);
	fill_noise(in, n * 6, 5);
	for (int k = 0; k < 3; k++)
		f3[k] = hav_wh_filter_create(10000);
	for (size_t i = 0, k; i < n; i += k) { /* chunked too: state round-trips through lanes */
		k = n - i < 251 ? n - i : 251;
		cr_assert_eq(hav_wh_filter_execute3(f3, in + 6 * i, 6, out + 3 * i, 3, k), 0);
	}
	for (int ch = 0; ch < 3; ch++) {
		for (size_t i = 0; i < n; i++)
			one[i] = in[6 * i + (size_t)ch];
		hav_wh_filter_reset(g);
		hav_wh_filter_execute(g, one, one, n);
		for (size_t i = 0; i < n; i++)
			cr_assert_eq(one[i], out[3 * i + (size_t)ch], "channel %d sample %zu", ch, i);
	}
	for (int k = 0; k < 3; k++)
		hav_wh_filter_destroy(f3[k]);
	hav_wh_filter_destroy(g);
	free(in);
	free(out);
	free(one);
}

Test(wh_filter, execute_allocates_nothing)
{
	const size_t n = 100000;
	float *x = malloc(n * 3 * sizeof *x);
	double *d = malloc(n * sizeof *d);
	fill_noise(x, n * 3, 9);
	for (size_t i = 0; i < n; i++)
		d[i] = x[i];
	hav_wh_filter *f = hav_wh_filter_create(10000), *f3[3];
	for (int k = 0; k < 3; k++)
		f3[k] = hav_wh_filter_create(10000);
	long before = hav_test_alloc_count();
	hav_wh_filter_execute(f, x, x, n);
	hav_wh_filter_execute_d(f, d, d, n);
	hav_wh_filter_execute3(f3, x, 3, x, 3, n);
	hav_wh_filter_reset(f);
	cr_assert_eq(hav_test_alloc_count(), before, "execute allocated");
	cr_assert_gt(hav_test_alloc_count(), 0, "the counter is wired (create allocated)");
	hav_wh_filter_destroy(f);
	for (int k = 0; k < 3; k++)
		hav_wh_filter_destroy(f3[k]);
	free(x);
	free(d);
}

Test(wh_filter, silence_stays_finite_and_flushes)
{
	hav_wh_filter *f = hav_wh_filter_create(50000);
	float x[4096] = { 1e4f };
	for (int r = 0; r < 2000; r++) {
		hav_wh_filter_execute(f, x, x, 4096);
		memset(x, 0, sizeof x);
	}
	for (int i = 0; i < 4096; i++)
		cr_assert(x[i] == 0.0f, "decayed output should be exactly 0 after flushing");
	hav_wh_filter_destroy(f);
}

Test(wh_filter, bad_arguments)
{
	const double bad[] = { 0, -1, 999.9, NAN, INFINITY, 1e8 };
	for (size_t i = 0; i < sizeof bad / sizeof *bad; i++) {
		errno = 0;
		cr_assert_null(hav_wh_filter_create(bad[i]), "fs %g accepted", bad[i]);
		cr_assert_eq(errno, EINVAL);
	}
	hav_wh_filter *f = hav_wh_filter_create(1000);
	cr_assert_not_null(f, "1 kHz is the lowest accepted rate");
	double b[3], a[3];
	cr_assert_eq(hav_wh_filter_section(f, 3, b, a), -EINVAL);
	cr_assert_eq(hav_wh_filter_section(f, -1, b, a), -EINVAL);
	cr_assert_eq(hav_wh_filter_section(NULL, 0, b, a), -EINVAL);
	cr_assert_eq(hav_wh_filter_section(f, 0, b, a), 0);
	cr_assert(a[0] == 1.0);
	hav_wh_filter *g = hav_wh_filter_create(2000), *three[3] = { f, f, g };
	float x[9] = { 0 };
	cr_assert_eq(hav_wh_filter_execute3(three, x, 3, x, 3, 3), -EINVAL, "mixed fs accepted");
	cr_assert_eq(hav_wh_filter_execute3(NULL, x, 3, x, 3, 3), -EINVAL);
	hav_wh_filter *same[3] = { f, f, f };
	cr_assert_eq(hav_wh_filter_execute3(same, x, 2, x, 3, 3), -EINVAL, "stride < 3 accepted");
	hav_wh_filter_destroy(f);
	hav_wh_filter_destroy(g);
	hav_wh_filter_destroy(NULL);
	hav_wh_filter_reset(NULL);
}
