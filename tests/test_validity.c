// SPDX-License-Identifier: MIT
// Tests of dsp/validity: every flag raised when its fault is present and silent when absent.
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <criterion/criterion.h>

#include "support/alloc_count.h"
#include "support/check.h"
#include "support/signals.h"
#include "frame.h"
#include "validity.h"

#define FS    10000.0
#define SPAN  1000            /* 0.1 s */
#define G     9.80665

/* n frames: the S215-like drill on the handle x,y,z scaled by gain; body channels zero. */
static float *drill_frames(size_t n, double gain, uint64_t seed)
{
	return hav_test_drill_frames(FS, n, seed, gain, 0.0);
}

static float peak_of(const float *fr, size_t n)
{
	float pk = 0;
	for (size_t i = 0; i < n * HAV_CH_COUNT; i++)
		pk = fmaxf(pk, fabsf(fr[i]));
	return pk;
}

/* Run every span of `span` frames; flags[k] of span k. Returns the union. */
static unsigned run_spans(hav_validity *v, float *fr, size_t n, size_t span, unsigned *flags)
{
	unsigned all = 0;
	for (size_t k = 0; k * span < n; k++) {
		unsigned f = hav_validity_execute(v, fr + k * span * HAV_CH_COUNT, span,
						  HAV_MASK_HANDLE);
		if (flags)
			flags[k] = f;
		all |= f;
	}
	return all;
}

static unsigned run(hav_validity *v, float *fr, size_t n, unsigned *flags)
{
	return run_spans(v, fr, n, SPAN, flags);
}

Test(validity, clean_drill_signal_raises_nothing)
{
	size_t n = 100000;
	float *fr = drill_frames(n, 1.0, 1);
	hav_validity *v = hav_validity_create(FS, HAV_CH_COUNT, 4.0 * peak_of(fr, n));
	cr_assert_eq(run(v, fr, n, NULL), 0u);
	hav_validity_destroy(v);
	free(fr);
}

Test(validity, nonfinite_flagged_sanitised_and_guarded)
{
	size_t n = 30000;
	float *fr = drill_frames(n, 1.0, 2);
	unsigned flags[30];
	fr[12345 * HAV_CH_COUNT + 2] = NAN;
	fr[12346 * HAV_CH_COUNT + 0] = INFINITY;
	hav_validity *v = hav_validity_create(FS, HAV_CH_COUNT, 0);
	run(v, fr, n, flags);
	for (int k = 0; k < 30; k++) {
		unsigned want = k == 12 ? HAV_FLAG_NONFINITE : (k == 13 || k == 14) ? HAV_FLAG_GUARD : 0;
		cr_assert_eq(flags[k], want, "span %d: flags %#x, expected %#x", k, flags[k], want);
	}
	for (size_t i = 0; i < n * HAV_CH_COUNT; i++)
		cr_assert(isfinite(fr[i]), "sample %zu left non-finite", i);
	cr_assert_eq(fr[12345 * HAV_CH_COUNT + 2], fr[12344 * HAV_CH_COUNT + 2], "held last value");
	hav_validity_destroy(v);
	free(fr);
}

/* Each channel's own faults of the last span, on the vector path (the handle's x, y, z) and
 * the generic one (the body's): the channel that carried the NaN, no other; never the guard. */
Test(validity, channel_flags_name_the_faulty_channel)
{
	size_t n = 30000;
	float *fr = hav_test_drill_frames(FS, n, 2, 1.0, 1.0);
	fr[12345 * HAV_CH_COUNT + HAV_CH_Z] = NAN;
	fr[12345 * HAV_CH_COUNT + HAV_CH_BODY_Y] = INFINITY;
	static const unsigned masks[] = { HAV_MASK_HANDLE, HAV_MASK_BODY };
	for (int m = 0; m < 2; m++) {
		float *cp = malloc(n * HAV_CH_COUNT * sizeof *cp);
		cr_assert_not_null(cp);
		memcpy(cp, fr, n * HAV_CH_COUNT * sizeof *cp);
		hav_validity *v = hav_validity_create(FS, HAV_CH_COUNT, 0);
		cr_assert_eq(hav_validity_channel_flags(v, HAV_CH_Z), 0u, "before any span");
		int bad = m == 0 ? HAV_CH_Z : HAV_CH_BODY_Y;
		for (size_t k = 0; k < n / SPAN; k++) {
			unsigned f = hav_validity_execute(v, cp + k * SPAN * HAV_CH_COUNT, SPAN,
							  masks[m]);
			for (int c = 0; c < HAV_CH_COUNT; c++) {
				unsigned want = k == 12 && c == bad ? HAV_FLAG_NONFINITE : 0;
				cr_assert_eq(hav_validity_channel_flags(v, c), want,
					     "mask %d span %zu channel %d: %#x", m, k, c,
					     hav_validity_channel_flags(v, c));
			}
			cr_assert_eq(f, k == 12 ? HAV_FLAG_NONFINITE
				     : k == 13 || k == 14 ? HAV_FLAG_GUARD : 0u, "span %zu", k);
		}
		cr_assert_eq(hav_validity_channel_flags(v, -1), 0u);
		cr_assert_eq(hav_validity_channel_flags(v, HAV_CH_COUNT), 0u);
		hav_validity_destroy(v);
		free(cp);
	}
	cr_assert_eq(hav_validity_channel_flags(NULL, 0), 0u);
	free(fr);
}

/* The plausibility bound (issue 12, defect 10): beyond HAV_VALIDITY_ABS_MAX a sample is
 * treated as a NaN, on the vector path (handle x,y,z) and the generic one (a body channel). */
Test(validity, beyond_the_plausibility_bound_is_nonfinite)
{
	const float above = nextafterf(HAV_VALIDITY_ABS_MAX, INFINITY);
	for (int ch = 0; ch < HAV_CH_COUNT; ch += 5) {
		size_t n = 30000;
		float *fr = drill_frames(n, 1.0, 3);
		unsigned flags[30];
		for (size_t i = 0; i < n; i++)
			fr[i * HAV_CH_COUNT + 5] = fr[i * HAV_CH_COUNT + 2];
		fr[28765 * HAV_CH_COUNT + ch] = HAV_VALIDITY_ABS_MAX;
		fr[12345 * HAV_CH_COUNT + ch] = above;
		fr[22222 * HAV_CH_COUNT + ch] = -3e38f;
		hav_validity *v = hav_validity_create(FS, HAV_CH_COUNT, 0);
		unsigned active = ch ? 0x20u : HAV_MASK_HANDLE;
		for (size_t k = 0; k < 30; k++)
			flags[k] = hav_validity_execute(v, fr + k * SPAN * HAV_CH_COUNT, SPAN, active);
		cr_assert_eq(flags[28] & HAV_FLAG_NONFINITE, 0u, "ch %d: the bound is data", ch);
		cr_assert_eq(flags[12], HAV_FLAG_NONFINITE, "ch %d: %#x", ch, flags[12]);
		cr_assert_eq(flags[22], HAV_FLAG_NONFINITE, "ch %d: %#x", ch, flags[22]);
		cr_assert_eq(fr[12345 * HAV_CH_COUNT + ch], fr[12344 * HAV_CH_COUNT + ch]);
		cr_assert_eq(fr[22222 * HAV_CH_COUNT + ch], fr[22221 * HAV_CH_COUNT + ch]);
		hav_validity_destroy(v);
		free(fr);
	}
}

Test(validity, overload_at_declared_range)
{
	size_t n = 20000;
	float *fr = drill_frames(n, 1.0, 3), pk = peak_of(fr, n);
	float *copy = malloc(n * HAV_CH_COUNT * sizeof *copy);
	memcpy(copy, fr, n * HAV_CH_COUNT * sizeof *copy);
	hav_validity *v = hav_validity_create(FS, HAV_CH_COUNT, 0.8 * pk);
	cr_assert(run(v, fr, n, NULL) & HAV_FLAG_OVERLOAD, "peak %.1f over range %.1f", pk, 0.8 * pk);
	hav_validity_destroy(v);
	v = hav_validity_create(FS, HAV_CH_COUNT, 1.25 * pk);
	cr_assert_eq(run(v, copy, n, NULL) & HAV_FLAG_OVERLOAD, 0u);
	hav_validity_destroy(v);
	free(fr);
	free(copy);
}

Test(validity, clipping_plateau_without_declared_range)
{
	size_t n = 20000;
	float *fr = drill_frames(n, 1.0, 4), pk = peak_of(fr, n), lim = 0.3f * pk;
	float *copy = malloc(n * HAV_CH_COUNT * sizeof *copy);
	memcpy(copy, fr, n * HAV_CH_COUNT * sizeof *copy);
	for (size_t i = 0; i < n * HAV_CH_COUNT; i++)
		fr[i] = fminf(fmaxf(fr[i], -lim), lim);          /* a saturated front end */
	hav_validity *v = hav_validity_create(FS, HAV_CH_COUNT, 0);
	cr_assert(run(v, fr, n, NULL) & HAV_FLAG_CLIPPING);
	hav_validity_reset(v);
	cr_assert_eq(run(v, copy, n, NULL) & HAV_FLAG_CLIPPING, 0u);
	hav_validity_destroy(v);
	free(fr);
	free(copy);
}

/* 16-bit PCM: crests of a slow signal repeat values without any clipping; a saturated one
 * sits on the rail. Both ways, on the handle's low-passed signal (the worst case). */
Test(validity, integer_pcm_crests_are_not_clipping)
{
	size_t n = 50000;
	float *fr = drill_frames(n, 1.0, 10), pk;
	for (int a = 0; a < 3; a++) {       /* a 2-pole low-pass at 60 Hz, as a handle mount */
		double y1 = 0, y2 = 0, w = 2 * M_PI * 60 / FS, r = exp(-w / sqrt(2));
		double a1 = -2 * r * cos(w / sqrt(2)), a2 = r * r, g = 1 + a1 + a2;
		for (size_t i = 0; i < n; i++) {
			double y = g * fr[i * HAV_CH_COUNT + (size_t)a] - a1 * y1 - a2 * y2;
			y2 = y1;
			y1 = y;
			fr[i * HAV_CH_COUNT + (size_t)a] = (float)y;
		}
	}
	pk = peak_of(fr, n);
	float lsb = 8.0f * pk / 32767;      /* full scale 8x the peak: ~4000 counts tall */
	float *clipped = malloc(n * HAV_CH_COUNT * sizeof *clipped);
	for (size_t i = 0; i < n * HAV_CH_COUNT; i++) {
		fr[i] = lsb * roundf(fr[i] / lsb);
		clipped[i] = fminf(fmaxf(fr[i], -0.5f * pk), 0.5f * pk);
	}
	hav_validity *v = hav_validity_create(FS, HAV_CH_COUNT, 0);
	cr_assert_eq(run(v, fr, n, NULL) & HAV_FLAG_CLIPPING, 0u, "16-bit crests taken for clipping");
	hav_validity_reset(v);
	cr_assert(run(v, clipped, n, NULL) & HAV_FLAG_CLIPPING, "16-bit rail clipping missed");
	hav_validity_destroy(v);
	free(fr);
	free(clipped);
}

Test(validity, underload_far_below_full_scale)
{
	size_t n = 20000;
	float *fr = drill_frames(n, 1e-5, 5);   /* ~1e-3 m/s^2 on a 2000 m/s^2 sensor */
	hav_validity *v = hav_validity_create(FS, HAV_CH_COUNT, 2000);
	cr_assert(run(v, fr, n, NULL) & HAV_FLAG_UNDERLOAD);
	free(fr);
	fr = drill_frames(n, 1.0, 5);
	hav_validity_reset(v);
	cr_assert_eq(run(v, fr, n, NULL) & HAV_FLAG_UNDERLOAD, 0u);
	/* one dead axis beside two loud ones adds nothing measurable: not an underload */
	free(fr);
	fr = drill_frames(n, 1.0, 5);
	for (size_t i = 0; i < n; i++)
		fr[i * HAV_CH_COUNT + 1] = 0.0f;
	hav_validity_reset(v);
	cr_assert_eq(run(v, fr, n, NULL) & HAV_FLAG_UNDERLOAD, 0u);
	hav_validity_destroy(v);
	free(fr);
}

/* A post-impact piezo baseline offset: 60 m/s^2 decaying with tau 2 s from t = 3 s on z. */
static void impact_shift(float *fr, size_t n)
{
	for (size_t i = 30000; i < n; i++)
		fr[i * HAV_CH_COUNT + 2] += (float)(60.0 * exp(-((double)i / FS - 3.0) / 2.0));
}

/* flags[k] of spans of span_s s over impact_shift: none before 3 s, dc_shift from 3.1 to 5 s */
static void expect_impact_flags(const unsigned *flags, double span_s)
{
	int n3 = (int)lround(3.0 / span_s), n31 = (int)lround(3.1 / span_s);
	int n5 = (int)lround(5.0 / span_s);
	for (int k = 0; k < n3; k++)
		cr_assert_eq(flags[k], 0u, "span %d before the shift flagged %#x", k, flags[k]);
	for (int k = n31; k < n5; k++)
		cr_assert(flags[k] & HAV_FLAG_DC_SHIFT, "span %d (%.2f s) during the shift: %#x", k,
			  k * span_s, flags[k]);
}

Test(validity, dc_shift_after_impact_is_flagged)
{
	size_t n = 80000;
	float *fr = drill_frames(n, 1.0, 6);
	unsigned flags[80];
	impact_shift(fr, n);
	hav_validity *v = hav_validity_create(FS, HAV_CH_COUNT, 0);
	run(v, fr, n, flags);
	expect_impact_flags(flags, 0.1);
	hav_validity_destroy(v);
	free(fr);
}

/* 10-ms spans (havd's shortest [pipeline] span_s), a drill at full amplitude from the first
 * sample: a span holds a third of a 33-Hz cycle, whose mean is no baseline; the baseline starts
 * from the first 0.1 s, so nothing is flagged, and the impact's shift still is. */
Test(validity, short_spans_from_a_running_drill)
{
	size_t n = 80000, span = 100;
	float *fr = drill_frames(n, 1.0, 6);
	static unsigned flags[800];
	hav_validity *v = hav_validity_create(FS, HAV_CH_COUNT, 0);
	unsigned all = run_spans(v, fr, n, span, flags);
	int first = -1;
	for (int k = 0; k < 800 && first < 0; k++)
		if (flags[k])
			first = k;
	cr_assert_eq(all, 0u, "flagged %#x, first in span %d (%.2f s)", all, first, first * 0.01);
	impact_shift(fr, n);
	hav_validity_reset(v);
	run_spans(v, fr, n, span, flags);
	expect_impact_flags(flags, 0.01);
	hav_validity_destroy(v);
	free(fr);
}

/* A DC-coupled sensor turned through 90 degrees: gravity moves from z to x in 0.2 s. */
static void orientation_step(float *fr, size_t n)
{
	for (size_t i = 0; i < n; i++) {
		double t = (double)i / FS, u = fmin(fmax((t - 3.0) / 0.2, 0), 1);
		fr[i * HAV_CH_COUNT + 0] += (float)(G * u);
		fr[i * HAV_CH_COUNT + 2] += (float)(G * (1 - u));
	}
}

Test(validity, one_g_orientation_change_is_not_a_dc_shift)
{
	size_t n = 80000;
	float *fr = drill_frames(n, 1.0, 7);
	orientation_step(fr, n);
	hav_validity *v = hav_validity_create(FS, HAV_CH_COUNT, 0);
	cr_assert_eq(run(v, fr, n, NULL), 0u, "a 1 g orientation change was flagged");
	free(fr);
	/* and with the drill stopped (sensor noise only), where nothing masks the step */
	fr = calloc(n * HAV_CH_COUNT, sizeof *fr);
	srand(8);
	for (size_t i = 0; i < n * 3; i++)
		fr[(i / 3) * HAV_CH_COUNT + i % 3] = (float)(rand() / (double)RAND_MAX - 0.5);
	orientation_step(fr, n);
	hav_validity_reset(v);
	cr_assert_eq(run(v, fr, n, NULL), 0u, "a 1 g orientation change (idle) was flagged");
	hav_validity_destroy(v);
	free(fr);
}

Test(validity, execute_allocates_nothing)
{
	size_t n = 20000;
	float *fr = drill_frames(n, 1.0, 9);
	fr[500] = NAN;
	hav_validity *v = hav_validity_create(FS, HAV_CH_COUNT, 100);
	long before = hav_test_alloc_count();
	run(v, fr, n, NULL);
	cr_assert_eq(hav_test_alloc_count(), before);
	hav_validity_destroy(v);
	free(fr);
}

Test(validity, flag_names_and_bad_arguments)
{
	cr_assert_str_eq(hav_validity_flag_name(0), "nonfinite");
	cr_assert_str_eq(hav_validity_flag_name(4), "dc_shift");
	cr_assert_str_eq(hav_validity_flag_name(HAV_FLAG_COUNT), "?");
	cr_assert_null(hav_validity_create(0, 3, 0));
	cr_assert_null(hav_validity_create(NAN, 3, 0));
	cr_assert_null(hav_validity_create(FS, 0, 0));
	cr_assert_null(hav_validity_create(FS, 9, 0));
	errno = 0;
	cr_assert_null(hav_validity_create(FS, 3, -1));
	cr_assert_eq(errno, EINVAL);
	cr_assert_null(hav_validity_create(FS, 3, NAN));
	hav_validity *v = hav_validity_create(FS, 3, 0);
	float x[3] = { 0 };
	cr_assert_eq(hav_validity_execute(v, x, 0, 0), 0u, "an empty span has no flags");
	hav_validity_destroy(v);
	hav_validity_destroy(NULL);
	hav_validity_reset(NULL);
}
