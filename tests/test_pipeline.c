// SPDX-License-Identifier: MIT
// Tests of dsp/pipeline: the validate -> Wh -> exposure chain end to end, in spans.
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <criterion/criterion.h>

#include "support/alloc_count.h"
#include "support/check.h"
#include "drill.h"
#include "pipeline.h"
#include "support/signals.h"
#include <havtune/shm_abi.h>

/* the drill on the body, 0.3 of it on the handle */
static float *drill_frames(double fs, size_t n, uint64_t seed)
{
	return hav_test_drill_frames(fs, n, seed, 0.3, 1.0);
}

static hav_pipeline *make(double fs, unsigned present, double range)
{
	hav_pipeline_config c;
	hav_pipeline_config_default(&c, fs);
	c.present = present;
	c.range = range;
	hav_pipeline *p = hav_pipeline_create(&c);
	cr_assert_not_null(p);
	return p;
}

/* a drill at a fixed f_op without cycle jitter on the body, handle_gain of it on the handle */
static float *unjittered_frames(double fs, size_t n, double f_op, double handle_gain)
{
	hav_drill_profile dp;
	hav_drill_profile_default(&dp, fs, 12);
	dp.f_op_hz = f_op;
	dp.jitter = 0;
	return hav_test_profile_frames(&dp, n, handle_gain, 1.0);
}

/* a pipeline of every channel that tracks f_op (and draws the spectrum when asked) */
static hav_pipeline *make_tracking(double fs, int spectrum)
{
	hav_pipeline_config c;
	hav_pipeline_config_default(&c, fs);
	c.spectrum = spectrum;
	c.track = 1;
	hav_pipeline *p = hav_pipeline_create(&c);
	cr_assert_not_null(p);
	return p;
}

Test(pipeline, check_value_through_the_chain)
{
	const double fs = 10000;
	const size_t n = 200000;
	float *fr = calloc(n * HAV_CH_COUNT, sizeof *fr);
	for (size_t i = 0; i < n; i++)
		fr[i * HAV_CH_COUNT + 2] = (float)(10 * sqrt(2.0) * sin(500.0 * (double)i / fs));
	hav_pipeline *p = make(fs, HAV_MASK_HANDLE, 100);
	static hav_pipeline_block b[200];
	cr_assert_eq(hav_pipeline_execute(p, fr, n, b, 200), 200u);
	hav_exposure_result r;
	hav_exposure_get(hav_pipeline_exposure(p), &r);
	HAV_CHECK_REL(r.ahw[2], 2.020, 0.005);
	HAV_CHECK_DELTA(r.ahw[0], 0.0, 0.0);
	HAV_CHECK_REL(r.included_s, 20.0, 1e-12);
	HAV_CHECK_REL(b[199].t_end_s, 20.0, 1e-12);
	HAV_CHECK_REL(b[150].span_ahw[2], 2.020, 0.005);
	cr_assert_eq(b[150].index, 150u);
	cr_assert_eq(hav_pipeline_flags_seen(p), 0u);
	hav_pipeline_destroy(p);
	free(fr);
}

Test(pipeline, block_size_invariant)
{
	const double fs = 7161.458;
	const size_t n = 60000;
	float *fr = drill_frames(fs, n, 2);
	hav_pipeline *a = make(fs, 0x3f, 0), *b = make(fs, 0x3f, 0);
	hav_pipeline_block blk[16];
	hav_pipeline_execute(a, fr, n, NULL, 0);
	hav_pipeline_flush(a, blk);
	srand(3);
	for (size_t i = 0, k; i < n; i += k) {
		k = i == 0 ? 251 : 1 + (size_t)rand() % 1500;
		if (k > n - i)
			k = n - i;
		hav_pipeline_execute(b, fr + i * HAV_CH_COUNT, k, blk, 16);
	}
	hav_pipeline_flush(b, blk);
	hav_exposure_result ra, rb;
	hav_exposure_get(hav_pipeline_exposure(a), &ra);
	hav_exposure_get(hav_pipeline_exposure(b), &rb);
	cr_assert_eq(memcmp(&ra, &rb, sizeof ra), 0, "chunked feeding changed the result");
	cr_assert_gt(ra.ahv, 1.0, "the drill signal weighs in");
	hav_pipeline_destroy(a);
	hav_pipeline_destroy(b);
	free(fr);
}

Test(pipeline, execute_allocates_nothing)
{
	const size_t n = 50000;
	float *fr = drill_frames(10000, n, 4);
	fr[777 * HAV_CH_COUNT] = NAN;
	hav_pipeline *p = make(10000, 0x3f, 1000);
	hav_pipeline_block blk[64];
	long before = hav_test_alloc_count();
	hav_pipeline_execute(p, fr, n - 37, blk, 64);
	hav_pipeline_flush(p, blk);
	hav_pipeline_reset(p);
	cr_assert_eq(hav_test_alloc_count(), before);
	hav_pipeline_destroy(p);
	free(fr);
}

Test(pipeline, invalid_spans_are_excluded_and_timed)
{
	const double fs = 10000;
	const size_t n = 100000;
	float *fr = drill_frames(fs, n, 5), *clean = malloc(n * HAV_CH_COUNT * sizeof *clean);
	memcpy(clean, fr, n * HAV_CH_COUNT * sizeof *clean);
	fr[45678 * HAV_CH_COUNT + 1] = NAN;         /* span 45 */
	hav_pipeline *p = make(fs, 0x3f, 0), *q = make(fs, 0x3f, 0);
	hav_pipeline_execute(p, fr, n, NULL, 0);
	hav_pipeline_execute(q, clean, n, NULL, 0);
	hav_exposure_result r, rc;
	hav_exposure_get(hav_pipeline_exposure(p), &r);
	hav_exposure_get(hav_pipeline_exposure(q), &rc);
	double secs[HAV_FLAG_COUNT];
	hav_pipeline_flag_seconds(p, secs);
	HAV_CHECK_REL(secs[0], 0.1, 1e-9, "non-finite span");
	HAV_CHECK_REL(secs[5], 0.2, 1e-9, "settling after it");
	HAV_CHECK_REL(r.excluded_s, 0.3, 1e-9);
	HAV_CHECK_REL(r.included_s, 9.7, 1e-9);
	cr_assert_eq(hav_pipeline_flags_seen(p), HAV_FLAG_NONFINITE | HAV_FLAG_GUARD);
	/* the dose of the other 9.7 s is the clean run's, within the drill's span-to-span spread */
	for (int a = 0; a < 3; a++)
		HAV_CHECK_REL(r.ahw[a], rc.ahw[a], 0.02);
	hav_pipeline_destroy(p);
	hav_pipeline_destroy(q);
	free(fr);
	free(clean);
}

/* Issue 12, defect 10: one plausibility rule for every source. A 2e6 m/s^2 sample was data
 * offline (dc_shift, settling, a slightly different a_hv) and NaN to havd (whose ingest turns
 * |a| > HAV_SHM_ABS_MAX into NaN); 3e38 gave a_hv 1.1e38. Now the pipeline itself treats a
 * sample beyond HAV_VALIDITY_ABS_MAX exactly as a NaN: the same flags, bit for bit the same
 * dose, with the tracker and the body channels on. */
struct plaus_run {
	unsigned flags[100];
	hav_exposure_result ex;
	double f_op;
};

static void plaus_run(const float *src, size_t n, float bad, int track, struct plaus_run *o)
{
	static const size_t at[] = { 23456 * HAV_CH_COUNT + 0, 23457 * HAV_CH_COUNT + 0,
				     55555 * HAV_CH_COUNT + 5, 70001 * HAV_CH_COUNT + 1 };
	float *fr = malloc(n * HAV_CH_COUNT * sizeof *fr);
	memcpy(fr, src, n * HAV_CH_COUNT * sizeof *fr);
	for (size_t i = 0; i < sizeof at / sizeof at[0]; i++)
		fr[at[i]] = i % 2 ? -bad : bad;
	hav_pipeline_config c;
	hav_pipeline_config_default(&c, 10000);
	c.track = track;
	hav_pipeline *p = hav_pipeline_create(&c);
	cr_assert_not_null(p);
	static hav_pipeline_block b[100];
	cr_assert_eq(hav_pipeline_execute(p, fr, n, b, 100), 100u);
	for (int k = 0; k < 100; k++)
		o->flags[k] = b[k].flags;
	o->f_op = b[99].f_op_hz;
	hav_exposure_get(hav_pipeline_exposure(p), &o->ex);
	hav_pipeline_destroy(p);
	free(fr);
}

/* havd's ingest turns |a| > HAV_SHM_ABS_MAX into NaN before the pipeline: the two bounds
 * must be one, or a stream and its recording would be judged apart again. */
Test(pipeline, the_abi_bound_is_the_pipeline_bound)
{
	cr_assert_eq(HAV_SHM_ABS_MAX, HAV_VALIDITY_ABS_MAX);
}

Test(pipeline, implausible_samples_are_nonfinite_like_nan)
{
	const size_t n = 100000;
	float *fr = drill_frames(10000, n, 9);
	for (int track = 0; track < 2; track++) {
		struct plaus_run nan_r, big, huge, edge;
		plaus_run(fr, n, NAN, track, &nan_r);
		plaus_run(fr, n, 2e6f, track, &big);
		plaus_run(fr, n, 3e38f, track, &huge);
		plaus_run(fr, n, HAV_VALIDITY_ABS_MAX, track, &edge);
		cr_assert_eq(nan_r.flags[23], HAV_FLAG_NONFINITE);
		cr_assert_eq(nan_r.flags[24], HAV_FLAG_GUARD);
		cr_assert_eq(nan_r.flags[70], HAV_FLAG_NONFINITE);
		cr_assert_eq(nan_r.flags[55], 0u, "a body channel is not in the dose");
		for (int k = 0; k < 100; k++) {
			cr_assert_eq(big.flags[k], nan_r.flags[k], "track %d span %d: 2e6 %#x, NaN %#x",
				     track, k, big.flags[k], nan_r.flags[k]);
			cr_assert_eq(huge.flags[k], nan_r.flags[k], "track %d span %d: 3e38 %#x, NaN "
				     "%#x", track, k, huge.flags[k], nan_r.flags[k]);
		}
		/* bit for bit: the same samples reach every stage */
		cr_assert_eq(memcmp(&big.ex, &nan_r.ex, sizeof big.ex), 0, "2e6: a_hv %.9g vs %.9g",
			     big.ex.ahv, nan_r.ex.ahv);
		cr_assert_eq(memcmp(&huge.ex, &nan_r.ex, sizeof huge.ex), 0, "3e38: a_hv %.9g vs "
			     "%.9g", huge.ex.ahv, nan_r.ex.ahv);
		cr_assert(track ? big.f_op == nan_r.f_op : isnan(big.f_op) && isnan(nan_r.f_op));
		HAV_CHECK_REL(nan_r.ex.included_s, 9.4, 1e-9, "two 0.3-s exclusions");
		cr_assert(nan_r.ex.ahv > 1 && nan_r.ex.ahv < 100, "a_hv %g", nan_r.ex.ahv);
		/* the bound itself is data (no range declared: nothing else to flag) */
		cr_assert_eq(edge.flags[23] & HAV_FLAG_NONFINITE, 0u);
		cr_assert_eq(edge.flags[70] & HAV_FLAG_NONFINITE, 0u);
	}
	free(fr);
}

Test(pipeline, absent_axes_read_zero_and_do_not_disturb_others)
{
	const size_t n = 40000;
	float *fr = drill_frames(10000, n, 6);
	hav_pipeline *all = make(10000, 0x3f, 0), *xz = make(10000, 0x05, 0);
	hav_pipeline_execute(all, fr, n, NULL, 0);
	hav_pipeline_execute(xz, fr, n, NULL, 0);
	hav_exposure_result a, b;
	hav_exposure_get(hav_pipeline_exposure(all), &a);
	hav_exposure_get(hav_pipeline_exposure(xz), &b);
	HAV_CHECK_REL(b.ahw[0], a.ahw[0], 1e-6);
	HAV_CHECK_DELTA(b.ahw[1], 0.0, 0.0);
	HAV_CHECK_REL(b.ahw[2], a.ahw[2], 1e-6);
	hav_pipeline_destroy(all);
	hav_pipeline_destroy(xz);
	free(fr);
}

Test(pipeline, band_limited_below_5_kHz)
{
	hav_pipeline *p = make(4000, 0x3f, 0), *q = make(5000, 0x3f, 0);
	cr_assert_eq(hav_pipeline_band_limited(p), 1);
	cr_assert_eq(hav_pipeline_band_limited(q), 0);
	hav_pipeline_destroy(p);
	hav_pipeline_destroy(q);
}

Test(pipeline, bad_config)
{
	hav_pipeline_config c;
	cr_assert_null(hav_pipeline_create(NULL));
	hav_pipeline_config_default(&c, 999);
	errno = 0;
	cr_assert_null(hav_pipeline_create(&c));
	cr_assert_eq(errno, EINVAL);
	hav_pipeline_config_default(&c, 10000);
	c.present = HAV_MASK_BODY;
	cr_assert_null(hav_pipeline_create(&c), "no handle axis");
	c.present = 0x40;
	cr_assert_null(hav_pipeline_create(&c), "unknown channel bit");
	hav_pipeline_config_default(&c, 10000);
	c.span_s = 0.001;
	cr_assert_null(hav_pipeline_create(&c));
	c.span_s = 2;
	cr_assert_null(hav_pipeline_create(&c));
	hav_pipeline_config_default(&c, 10000);
	c.range = -3;
	cr_assert_null(hav_pipeline_create(&c));
	c.range = NAN;
	cr_assert_null(hav_pipeline_create(&c));
	hav_pipeline_config_default(&c, 10000);
	c.track = 1;
	c.working_axis = 3;
	errno = 0;
	cr_assert_null(hav_pipeline_create(&c), "working axis 3");
	cr_assert_eq(errno, EINVAL);
	c.working_axis = -1;
	errno = 0;
	cr_assert_null(hav_pipeline_create(&c), "working axis -1");
	cr_assert_eq(errno, EINVAL);
	hav_pipeline_destroy(NULL);
}

Test(pipeline, tracks_the_body_and_bands_carry_the_weighted_energy)
{
	/* A 41 Hz drill on the body, the handle a scaled copy: the tracker follows body z, the
	 * weighted band energies (6.3-1250 Hz) add up to the time-domain a_hv, and H1 at f_op
	 * reads the scale. */
	const double fs = 10000;
	const size_t n = 100000;
	float *fr = unjittered_frames(fs, n, 41.0, 0.4);
	hav_pipeline *p = make_tracking(fs, 1);
	cr_assert_eq(hav_pipeline_track_channel(p), HAV_CH_BODY_Z);
	static hav_pipeline_block b[100];
	cr_assert_eq(hav_pipeline_execute(p, fr, n, b, 100), 100u);
	size_t updates = 0;
	for (int k = 0; k < 100; k++)
		updates += b[k].n_track;
	cr_assert(updates >= 20 * 10 - 12, "%zu tracker updates in 10 s (>= 20/s after the first "
		  "window)", updates);
	cr_assert(b[99].f_op_valid);
	HAV_CHECK_DELTA(b[99].f_op_hz, 41.0, 0.05);
	cr_assert(b[99].xfer.valid);
	HAV_CHECK_REL(b[99].xfer.mag, 0.4, 0.02);
	HAV_CHECK_DELTA(b[99].xfer.phase_deg, 0.0, 2.0);
	size_t nb = hav_spectrum_band_count(hav_pipeline_spectrum(p));
	double u[64], w[64], e = 0;
	cr_assert(nb > 20 && nb < 64);
	cr_assert_geq(hav_spectrum_bands(hav_pipeline_spectrum(p), HAV_SPECTRUM_VECTOR, u, w), 0);
	for (size_t i = 0; i < nb; i++)
		e += w[i] * w[i];
	hav_exposure_result r;
	hav_exposure_get(hav_pipeline_exposure(p), &r);
	/* the drill's weighted energy below 5.6 Hz and above 1.4 kHz is small: 3 % states it */
	HAV_CHECK_REL(sqrt(e), r.ahv, 0.03);
	hav_pipeline_destroy(p);
	free(fr);
}

/* The working axis (the absorber's) chooses the tracked channel and the transmissibility's: a
 * drill mounted with its percussion along x (the default profile's z content on x, and back),
 * the handle 0.4, 0.6 and 0.9 of the body on x, y and z. Each working axis tracks its body
 * channel and H1 reads its own gain; without the body's working axis the tracker takes the
 * next one, and without either end of the working axis there is no transmissibility (not
 * another axis's: T across two axes is no absorber's). */
Test(pipeline, working_axis_chooses_the_channels)
{
	const double fs = 10000;
	const size_t n = 60000;
	static const float gain[3] = { 0.4f, 0.6f, 0.9f };
	float *fr = unjittered_frames(fs, n, 37.0, 1.0);
	for (size_t i = 0; i < n; i++) {
		float *f = fr + i * HAV_CH_COUNT, x = f[HAV_CH_BODY_X];
		f[HAV_CH_BODY_X] = f[HAV_CH_BODY_Z];
		f[HAV_CH_BODY_Z] = x;
		for (int a = 0; a < 3; a++)
			f[HAV_CH_X + a] = gain[a] * f[HAV_CH_BODY_X + a];
	}
	static const struct {
		int axis;
		unsigned absent; /* channels left out */
		int track_ch, xfer_ch;
	} cases[] = {
		{ 0, 0, HAV_CH_BODY_X, HAV_CH_X },
		{ 1, 0, HAV_CH_BODY_Y, HAV_CH_Y },
		{ 2, 0, HAV_CH_BODY_Z, HAV_CH_Z },
		{ 0, 1u << HAV_CH_BODY_X, HAV_CH_BODY_Y, -1 }, /* body x absent */
		{ 0, 1u << HAV_CH_X, HAV_CH_BODY_X, -1 },      /* handle x absent */
		{ 2, HAV_MASK_BODY, HAV_CH_Z, -1 },            /* no body: the handle's z */
	};
	static hav_pipeline_block b[60];
	for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
		hav_pipeline_config c;
		hav_pipeline_config_default(&c, fs);
		c.track = 1;
		c.present &= ~cases[k].absent;
		c.working_axis = cases[k].axis;
		hav_pipeline *p = hav_pipeline_create(&c);
		cr_assert_not_null(p);
		cr_assert_eq(hav_pipeline_track_channel(p), cases[k].track_ch, "case %zu", k);
		cr_assert_eq(hav_pipeline_xfer_channel(p), cases[k].xfer_ch, "case %zu", k);
		cr_assert_eq(hav_pipeline_execute(p, fr, n, b, 60), 60u);
		if (cases[k].xfer_ch >= 0) {
			cr_assert(b[59].xfer.valid, "case %zu: T valid", k);
			HAV_CHECK_REL(b[59].xfer.mag, gain[cases[k].axis], 0.02);
		} else {
			cr_assert(!b[59].xfer.valid, "case %zu: no T across two axes", k);
		}
		if (cases[k].axis == 0 && !cases[k].absent) {
			cr_assert(b[59].f_op_valid, "f_op from body x");
			HAV_CHECK_DELTA(b[59].f_op_hz, 37.0, 0.05);
		}
		hav_pipeline_destroy(p);
	}
	free(fr);
}

/* The transmissibility freezes, and the tuner sees a sensor fault, on a fault of the working
 * axis's body or handle channel only: a sensor axis broken for good (a non-finite sample in
 * every span) on another axis leaves the tuner its T and no fault (before, a fault of any
 * body channel froze T, a broken body y stopping the tuner on z, while a fault of any handle
 * channel was the tuner's fault, and one of the body's working axis not). */
Test(pipeline, a_fault_of_another_axis_leaves_the_transmissibility)
{
	const double fs = 10000;
	const size_t n = 40000;
	static const struct {
		int ch;    /* the channel with a NaN in every span, -1: none */
		int valid; /* T valid at the end */
	} cases[] = {
		{ -1, 1 }, { HAV_CH_BODY_Y, 1 }, { HAV_CH_BODY_X, 1 }, { HAV_CH_X, 1 },
		{ HAV_CH_BODY_Z, 0 }, { HAV_CH_Z, 0 },
	};
	static hav_pipeline_block b[40];
	for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
		float *fr = unjittered_frames(fs, n, 33.0, 0.4);
		if (cases[k].ch >= 0)
			for (size_t i = 500; i < n; i += 1000)
				fr[i * HAV_CH_COUNT + (size_t)cases[k].ch] = NAN;
		hav_pipeline *p = make_tracking(fs, 0);
		cr_assert_eq(hav_pipeline_execute(p, fr, n, b, 40), 40u);
		cr_assert(b[39].f_op_valid || cases[k].ch == HAV_CH_BODY_Z, "case %zu: f_op", k);
		cr_assert_eq(b[39].xfer.valid, cases[k].valid, "case %zu (channel %d): T valid %d",
			     k, cases[k].ch, b[39].xfer.valid);
		/* the tuner's fault: the same channels' (a NaN in every span) */
		cr_assert_eq(b[39].tuner_flags, cases[k].valid ? 0u : (unsigned)HAV_FLAG_NONFINITE,
			     "case %zu: tuner_flags %#x", k, b[39].tuner_flags);
		if (cases[k].valid)
			HAV_CHECK_REL(b[39].xfer.mag, 0.4, 0.02);
		/* a handle channel's fault is the dose's too; a body channel's is not */
		cr_assert_eq(!!(b[39].flags & HAV_FLAG_NONFINITE),
			     cases[k].ch >= 0 && cases[k].ch < HAV_CH_BODY_X,
			     "case %zu: the dose's flags %#x", k, b[39].flags);
		hav_pipeline_destroy(p);
		free(fr);
	}
}

/* A handle below the declared range's resolution on every axis (an underload: a dead or
 * unplugged handle sensor beside a running drill) carries no measurable T: the averages
 * freeze instead of reading it as perfect isolation, and the tuner sees no sensor fault
 * (an underload is not one). The same stream with the handle at its level: valid. */
Test(pipeline, an_underloaded_handle_freezes_the_transmissibility)
{
	const double fs = 10000;
	const size_t n = 40000;
	static hav_pipeline_block b[40];
	for (int quiet = 0; quiet < 2; quiet++) {
		float *fr = unjittered_frames(fs, n, 33.0, quiet ? 1e-5 : 0.4);
		float peak = 0;
		for (size_t i = 0; i < n * HAV_CH_COUNT; i++)
			peak = fmaxf(peak, fabsf(fr[i]));
		hav_pipeline_config c;
		hav_pipeline_config_default(&c, fs);
		c.track = 1;
		c.range = 2.0 * peak; /* the body well within it; 1e-5 of it 100 dB below */
		hav_pipeline *p = hav_pipeline_create(&c);
		cr_assert_not_null(p);
		cr_assert_eq(hav_pipeline_execute(p, fr, n, b, 40), 40u);
		cr_assert(b[39].f_op_valid, "quiet %d: the body tracked", quiet);
		cr_assert_eq(b[39].tuner_flags, quiet ? (unsigned)HAV_FLAG_UNDERLOAD : 0u,
			     "quiet %d: tuner_flags %#x", quiet, b[39].tuner_flags);
		cr_assert_eq(b[39].xfer.valid, !quiet, "quiet %d: T valid %d", quiet,
			     b[39].xfer.valid);
		if (!quiet)
			HAV_CHECK_REL(b[39].xfer.mag, 0.4, 0.02);
		hav_tuner_input in;
		double tc = 0;
		hav_pipeline_tuner_input(&b[39], &tc, 0.23, NAN, &in);
		cr_assert_eq(in.faults, 0u, "quiet %d: an underload is no sensor fault", quiet);
		hav_pipeline_destroy(p);
		free(fr);
	}
}

Test(pipeline, restart_xfer_forgets_and_reacquires)
{
	const double fs = 10000;
	const size_t n = 40000;
	float *fr = drill_frames(fs, n, 14);
	hav_pipeline *p = make_tracking(fs, 0);
	static hav_pipeline_block b[40];
	hav_pipeline_execute(p, fr, n, b, 40);
	cr_assert(b[39].xfer.valid, "valid before the restart");
	long before = hav_test_alloc_count();
	hav_pipeline_restart_xfer(p);
	cr_assert_eq(hav_test_alloc_count(), before, "restart allocates nothing");
	hav_pipeline_execute(p, fr, 1000, b, 1);
	cr_assert(!b[0].xfer.valid, "a restarted estimate is not valid at once (settling)");
	hav_pipeline_execute(p, fr + 1000 * HAV_CH_COUNT, 10000, b, 10);
	cr_assert(b[9].xfer.valid, "valid again within 1 s");
	HAV_CHECK_REL(b[9].xfer.mag, 0.3, 0.02);
	hav_pipeline_restart_xfer(NULL);
	hav_pipeline_destroy(p);
	free(fr);
}

/* The tuner's input through a drill wandering +-10 % with a 4 s period (up to 5.2 Hz/s at
 * 33 Hz, wander-fast's): the transmissibility stays valid and reads the handle's gain. With
 * the estimator's own default (a restart on every 5 % of f_op) it was valid in 161 of the 180
 * spans scored here, with the pipeline's 178. */
Test(pipeline, transmissibility_stays_valid_through_a_fast_wander)
{
	const double fs = 10000;
	const size_t n = 200000;
	hav_drill_profile dp;
	hav_drill_profile_default(&dp, fs, 21);
	dp.f_op_hz = 33.0;
	dp.wander = 0.10;
	dp.wander_period_s = 4.0;
	float *fr = hav_test_profile_frames(&dp, n, 0.4, 1.0);
	hav_pipeline *p = make_tracking(fs, 0);
	static hav_pipeline_block b[200];
	cr_assert_eq(hav_pipeline_execute(p, fr, n, b, 200), 200u);
	int spans = 0, valid = 0;
	double worst = 0.0;
	for (int k = 20; k < 200; k++) { /* from 2 s: the tracker's first lock and settling */
		spans++;
		if (!b[k].xfer.valid)
			continue;
		valid++;
		double e = fabs(b[k].xfer.mag / 0.4 - 1.0);
		if (isnan(e) || e > worst) /* a NaN is the worst, and stays */
			worst = e;
	}
	cr_log_info("valid in %d of %d spans, worst |H| error %.4f", valid, spans, worst);
	cr_expect_geq(valid, spans * 95 / 100, "valid in %d of %d spans", valid, spans);
	cr_expect_leq(worst, 0.02, "|H| of a valid span off by %.4f", worst);
	hav_pipeline_destroy(p);
	free(fr);
}

/* The tuner's input of a span: the span's f_op, the age from the last tracker estimate (kept
 * over a span without one), the transmissibility, and a sensor fault only for the flags that
 * make samples untrustworthy (an underload is a stopped drill, the guard a settling filter). */
Test(pipeline, tuner_input_of_a_span)
{
	static hav_pipeline_block b;
	memset(&b, 0, sizeof b);
	b.span_s = 0.1;
	b.t_end_s = 5.0;
	b.f_op_valid = 1;
	b.f_op_hz = 33.0;
	b.n_track = 2;
	b.track[0].t_center_s = 4.80;
	b.track[1].t_center_s = 4.85;
	b.xfer = (hav_xfer_point){ .f_hz = 33.0, .re = 0.3, .im = -0.2, .coh = 0.9, .valid = 1 };
	double tc = 0.0;
	hav_tuner_input in;
	hav_pipeline_tuner_input(&b, &tc, 0.23, 420.0, &in);
	HAV_CHECK_DELTA(tc, 4.85, 1e-12);
	HAV_CHECK_DELTA(in.dt_s, 0.1, 1e-12);
	HAV_CHECK_DELTA(in.f_op_hz, 33.0, 1e-12);
	cr_assert_eq(in.f_valid, 1);
	HAV_CHECK_DELTA(in.f_age_s, 0.15, 1e-12);
	cr_assert(in.t_re == 0.3 && in.t_im == -0.2 && in.t_coh == 0.9 && in.t_valid == 1 &&
		  in.t_f_hz == 33.0);
	HAV_CHECK_DELTA(in.t_delay_s, 0.23, 1e-12);
	HAV_CHECK_DELTA(in.pressure_pa, 420.0, 1e-12);
	cr_assert_eq(in.faults, 0u);
	/* the next span: no tracker update, f_op lost, underload and the guard: no fault */
	b.t_end_s = 5.1;
	b.n_track = 0;
	b.f_op_valid = 0;
	b.flags = HAV_FLAG_UNDERLOAD | HAV_FLAG_GUARD;
	b.tuner_flags = HAV_FLAG_UNDERLOAD;
	hav_pipeline_tuner_input(&b, &tc, 0.23, NAN, &in);
	HAV_CHECK_DELTA(tc, 4.85, 1e-12);
	HAV_CHECK_DELTA(in.f_age_s, 0.25, 1e-12);
	cr_assert(isnan(in.f_op_hz) && !in.f_valid && isnan(in.pressure_pa));
	cr_assert_eq(in.faults, 0u);
	const unsigned faulty[] = { HAV_FLAG_NONFINITE, HAV_FLAG_OVERLOAD, HAV_FLAG_CLIPPING,
				    HAV_FLAG_DC_SHIFT };
	for (size_t k = 0; k < sizeof faulty / sizeof *faulty; k++) {
		b.tuner_flags = faulty[k] | HAV_FLAG_UNDERLOAD;
		b.flags = 0;
		hav_pipeline_tuner_input(&b, &tc, 0.23, NAN, &in);
		cr_assert_eq(in.faults, (uint32_t)HAV_TUNER_FAULT_SENSOR, "flag 0x%x", faulty[k]);
		/* a fault of another channel is the dose's, not the tuner's */
		b.tuner_flags = 0;
		b.flags = faulty[k];
		hav_pipeline_tuner_input(&b, &tc, 0.23, NAN, &in);
		cr_assert_eq(in.faults, 0u, "flag 0x%x of another channel", faulty[k]);
	}
}

/* The estimator's delay: the one its settings give (what the tuner is told), NaN without an
 * estimator (no tracking, no body channel) or a pipeline. */
Test(pipeline, xfer_delay_of_its_estimator)
{
	hav_xfer_config xc;
	hav_pipeline_xfer_config(&xc, 10000);
	hav_xfer *x = hav_xfer_create(&xc);
	cr_assert_not_null(x);
	hav_pipeline *p = make_tracking(10000, 0);
	double d = hav_pipeline_xfer_delay_s(p);
	HAV_CHECK_DELTA(d, hav_xfer_delay_s(x), 1e-12);
	cr_assert(d > 0.2 && d < 0.26, "%.4f s (the 5 Hz low-pass and the 0.1 s averages)", d);
	hav_pipeline_destroy(p);
	hav_xfer_destroy(x);
	cr_assert(isnan(hav_pipeline_xfer_delay_s(NULL)));
	p = make(10000, (1u << HAV_CH_COUNT) - 1, 0); /* no tracking */
	cr_assert(isnan(hav_pipeline_xfer_delay_s(p)));
	hav_pipeline_destroy(p);
	hav_pipeline_config c;
	hav_pipeline_config_default(&c, 10000);
	c.track = 1;
	c.present = HAV_MASK_HANDLE; /* tracks the handle, no transmissibility */
	p = hav_pipeline_create(&c);
	cr_assert_not_null(p);
	cr_assert(isnan(hav_pipeline_xfer_delay_s(p)));
	hav_pipeline_destroy(p);
}
