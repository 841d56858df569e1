// SPDX-License-Identifier: MIT
// Tests of dsp/exposure: a_hw/a_hv accumulation, precision over a shift, running r.m.s.,
// A(8) and its partial-exposure sum, points, times to EAV/ELV, Annex C Dy, save/load.
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <criterion/criterion.h>

#include "support/alloc_count.h"
#include "support/check.h"
#include "exposure.h"

Test(exposure, sine_rms_per_axis_and_vector_sum)
{
	const double fs = 10000;
	const size_t n = 100000; /* 10 s: whole cycles of 50, 80, 125 Hz */
	float *aw = malloc(3 * n * sizeof *aw);
	for (size_t i = 0; i < n; i++) {
		double t = (double)i / fs;
		aw[3 * i] = (float)(1.0 * sin(2 * M_PI * 50 * t));
		aw[3 * i + 1] = (float)(2.0 * sin(2 * M_PI * 80 * t));
		aw[3 * i + 2] = (float)(4.0 * sin(2 * M_PI * 125 * t));
	}
	hav_exposure *e = hav_exposure_create(fs);
	double sq[3];
	hav_exposure_execute(e, aw, n, 1, sq);
	hav_exposure_result r;
	hav_exposure_get(e, &r);
	/* float samples: relative error ~1e-7; 1e-6 states it */
	HAV_CHECK_REL(r.ahw[0], 1.0 / sqrt(2), 1e-6);
	HAV_CHECK_REL(r.ahw[1], 2.0 / sqrt(2), 1e-6);
	HAV_CHECK_REL(r.ahw[2], 4.0 / sqrt(2), 1e-6);
	HAV_CHECK_REL(r.ahv, sqrt((1 + 4 + 16) / 2.0), 1e-6);
	HAV_CHECK_REL(r.included_s, 10.0, 1e-12);
	HAV_CHECK_DELTA(r.excluded_s, 0.0, 0.0);
	HAV_CHECK_REL(r.energy, (1 + 4 + 16) / 2.0 * 10.0, 1e-6);
	HAV_CHECK_REL(sq[2], 16.0 / 2 * (double)n, 1e-6);
	/* running 1 s r.m.s. has converged to the steady value after 10 tau */
	HAV_CHECK_REL(r.run_ahv, r.ahv, 1e-3);
	cr_assert(r.run_ahv_max >= r.run_ahv * 0.999 && r.run_ahv_max <= r.ahv * 1.01);
	free(aw);
	hav_exposure_destroy(e);
}

Test(exposure, eight_hour_shift_at_50_kHz_loses_no_precision)
{
	/* 8 h x 50 kHz = 1.44e9 frames of a repeating pattern whose squares are not dyadic (they
	 * round in every add). The exact total is period sum x repeats, computed in long double;
	 * a float accumulator fails this by orders of magnitude. */
	const size_t P = 4096;
	const uint64_t repeats = 8ull * 3600 * 50000 / P; /* 351562 full periods */
	float *aw = malloc(3 * P * sizeof *aw);
	long double period = 0;
	for (size_t i = 0; i < P; i++) {
		float v = (float)(0.1 + 7.3 * sin(0.37 * (double)i) * sin(0.011 * (double)i));
		aw[3 * i] = v;
		aw[3 * i + 1] = v * 0.5f;
		aw[3 * i + 2] = -v;
		period += (long double)v * v;
	}
	hav_exposure *e = hav_exposure_create(50000);
	for (uint64_t r = 0; r < repeats; r++)
		hav_exposure_execute(e, aw, P, 1, NULL);
	hav_exposure_result res;
	hav_exposure_get(e, &res);
	long double want = sqrtl(period / (long double)P);
	HAV_CHECK_REL(res.ahw[0], (double)want, 1e-13, "8-h a_hw lost precision");
	HAV_CHECK_REL(res.ahw[2], (double)want, 1e-13);
	HAV_CHECK_REL(res.included_s, (double)(repeats * P) / 50000.0, 1e-15);
	free(aw);
	hav_exposure_destroy(e);
}

Test(exposure, excluded_spans_count_time_not_dose)
{
	float aw[300];
	for (int i = 0; i < 300; i++)
		aw[i] = 3.0f;
	hav_exposure *e = hav_exposure_create(1000);
	hav_exposure_execute(e, aw, 100, 1, NULL);
	double sq[3];
	for (int i = 0; i < 300; i++)
		aw[i] = 1000.0f;
	hav_exposure_execute(e, aw, 50, 0, sq);
	HAV_CHECK_REL(sq[0], 1e6 * 50, 1e-12, "span sums are reported for excluded spans too");
	hav_exposure_result r;
	hav_exposure_get(e, &r);
	HAV_CHECK_REL(r.ahw[1], 3.0, 1e-12);
	HAV_CHECK_REL(r.included_s, 0.1, 1e-12);
	HAV_CHECK_REL(r.excluded_s, 0.05, 1e-12);
	hav_exposure_destroy(e);
}

Test(exposure, running_rms_rises_with_tau_1s)
{
	const double fs = 10000;
	const size_t n = 10000; /* 1 s of a constant 2 m/s^2 on x after silence */
	float *aw = calloc(3 * n, sizeof *aw);
	for (size_t i = 0; i < n; i++)
		aw[3 * i] = 2.0f;
	hav_exposure *e = hav_exposure_create(fs);
	hav_exposure_execute(e, aw, n, 1, NULL);
	hav_exposure_result r;
	hav_exposure_get(e, &r);
	/* exponential mean square after one tau: 4 (1 - 1/e); the 32-sample sub-block lags by
	 * at most 3.2 ms of 1 s: 0.5 % */
	HAV_CHECK_REL(r.run_ahv, sqrt(4 * (1 - exp(-1.0))), 0.005);
	HAV_CHECK_REL(r.run_ahv_max, r.run_ahv, 1e-9);
	memset(aw, 0, 3 * n * sizeof *aw);
	hav_exposure_execute(e, aw, n, 1, NULL);
	hav_exposure_get(e, &r);
	cr_assert(r.run_ahv < r.run_ahv_max * 0.7, "running value decays, maximum is held");
	free(aw);
	hav_exposure_destroy(e);
}

Test(exposure, block_size_invariant)
{
	const size_t n = 30011;
	float *aw = malloc(3 * n * sizeof *aw);
	srand(4);
	for (size_t i = 0; i < 3 * n; i++)
		aw[i] = (float)(rand() / (double)RAND_MAX * 20 - 10);
	hav_exposure *a = hav_exposure_create(5000), *b = hav_exposure_create(5000);
	hav_exposure_execute(a, aw, n, 1, NULL);
	for (size_t i = 0, k; i < n; i += k) {
		k = i == 0 ? 251 : 1 + (size_t)rand() % 999;
		if (k > n - i)
			k = n - i;
		hav_exposure_execute(b, aw + 3 * i, k, 1, NULL);
	}
	hav_exposure_result ra, rb;
	hav_exposure_get(a, &ra);
	hav_exposure_get(b, &rb);
	for (int x = 0; x < 3; x++)
		HAV_CHECK_REL(rb.ahw[x], ra.ahw[x], 1e-13);
	HAV_CHECK_REL(rb.run_ahv, ra.run_ahv, 1e-12);
	HAV_CHECK_REL(rb.run_ahv_max, ra.run_ahv_max, 1e-12);
	free(aw);
	hav_exposure_destroy(a);
	hav_exposure_destroy(b);
}

Test(exposure, execute_allocates_nothing)
{
	float aw[3000] = { 1 };
	hav_exposure *e = hav_exposure_create(1000);
	long before = hav_test_alloc_count();
	for (int i = 0; i < 100; i++)
		hav_exposure_execute(e, aw, 1000, i & 1, NULL);
	cr_assert_eq(hav_test_alloc_count(), before);
	hav_exposure_destroy(e);
}

Test(exposure, daily_exposure_formulas)
{
	/* ISO 5349-1 eq. 2: A(8) = a_hv sqrt(T/T0) */
	HAV_CHECK_REL(hav_a8(5.0, 8 * 3600), 5.0, 1e-15);
	HAV_CHECK_REL(hav_a8(4.0, 2 * 3600), 2.0, 1e-15);
	/* eq. 3, two operations: 3.5 m/s^2 for 2 h and 6 m/s^2 for 1.5 h */
	const double ahv[2] = { 3.5, 6.0 }, t[2] = { 7200, 5400 };
	HAV_CHECK_REL(hav_a8_combine(ahv, t, 2), sqrt((3.5 * 3.5 * 2 + 36 * 1.5) / 8), 1e-15);
	HAV_CHECK_REL(hav_a8_combine(ahv, t, 1), hav_a8(3.5, 7200), 1e-15);
	HAV_CHECK_DELTA(hav_a8_combine(ahv, t, 0), 0.0, 0.0);
	/* streaming: E = a_hv^2 T */
	HAV_CHECK_REL(hav_a8_from_energy(25.0 * 28800), 5.0, 1e-15);
	/* HSE points: 2 a_hv^2 T[h]; EAV = 100, ELV = 400 */
	HAV_CHECK_REL(hav_points(2.5), 100, 1e-15);
	HAV_CHECK_REL(hav_points(5.0), 400, 1e-15);
	HAV_CHECK_REL(hav_points(hav_a8(5.0, 4 * 3600)), 2 * 25 * 4, 1e-12);
	/* time to EAV 8 h (2.5/a_hv)^2, to ELV 8 h (5/a_hv)^2 */
	HAV_CHECK_REL(hav_time_to_limit(5.0, HAV_EAV), 2 * 3600, 1e-15);
	HAV_CHECK_REL(hav_time_to_limit(10.0, HAV_ELV), 2 * 3600, 1e-15);
	cr_assert(isinf(hav_time_to_limit(0, HAV_EAV)));
	/* Annex C: Dy = 31.8 A(8)^-1.06; at 1 m/s^2 it is 31.8 years; at 5 m/s^2, 5.77 */
	HAV_CHECK_REL(hav_dy_years(1.0), 31.8, 1e-15);
	HAV_CHECK_REL(hav_dy_years(5.0), 31.8 / pow(5.0, 1.06), 1e-15);
	HAV_CHECK_DELTA(hav_dy_years(5.0), 5.77, 0.01);
	cr_assert(isinf(hav_dy_years(0)));
	cr_assert_eq(hav_exposure_status_of(2.4), HAV_BELOW_EAV);
	cr_assert_eq(hav_exposure_status_of(2.6), HAV_ABOVE_EAV);
	cr_assert_eq(hav_exposure_status_of(5.1), HAV_ABOVE_ELV);
	cr_assert_str_eq(hav_exposure_status_name(HAV_ABOVE_ELV), "above_elv");
}

Test(exposure, save_and_load_round_trip_and_reject_garbage)
{
	float aw[600];
	for (int i = 0; i < 600; i++)
		aw[i] = (float)(i % 7) - 3.0f;
	hav_exposure *a = hav_exposure_create(2000), *b = hav_exposure_create(2000);
	hav_exposure_execute(a, aw, 200, 1, NULL);
	hav_exposure_state st;
	hav_exposure_save(a, &st);
	cr_assert_eq(hav_exposure_load(b, &st), 0);
	hav_exposure_execute(a, aw, 200, 1, NULL);
	hav_exposure_execute(b, aw, 200, 1, NULL);
	hav_exposure_result ra, rb;
	hav_exposure_get(a, &ra);
	hav_exposure_get(b, &rb);
	cr_assert_eq(memcmp(&ra, &rb, sizeof ra), 0, "restored accumulator diverged");
	hav_exposure_state bad = st;
	bad.sum_sq[1] = NAN;
	cr_assert_eq(hav_exposure_load(b, &bad), -EINVAL);
	bad = st;
	bad.sum_sq[0] = -1;
	cr_assert_eq(hav_exposure_load(b, &bad), -EINVAL);
	bad = st;
	bad.run_fill = 1000;
	cr_assert_eq(hav_exposure_load(b, &bad), -EINVAL);
	cr_assert_eq(hav_exposure_load(NULL, &st), -EINVAL);
	cr_assert_eq(hav_exposure_load(b, NULL), -EINVAL);
	hav_exposure_get(b, &rb);
	cr_assert_eq(memcmp(&ra, &rb, sizeof ra), 0, "a rejected load changed the dose");
	hav_exposure_reset(b);
	hav_exposure_get(b, &rb);
	HAV_CHECK_DELTA(rb.ahv, 0.0, 0.0);
	hav_exposure_destroy(a);
	hav_exposure_destroy(b);
}

Test(exposure, bad_arguments)
{
	const double bad[] = { 0, -5, NAN, INFINITY };
	for (int i = 0; i < 4; i++) {
		errno = 0;
		cr_assert_null(hav_exposure_create(bad[i]));
		cr_assert_eq(errno, EINVAL);
	}
	hav_exposure_destroy(NULL);
	hav_exposure_reset(NULL);
}
