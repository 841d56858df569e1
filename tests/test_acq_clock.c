// SPDX-License-Identifier: MIT
// Tests of havacq's sample clock: frame times from the sample count anchored to jittered
// device timestamps, the drift in ppm, never backwards, never too far ahead, gaps.
#include <stdint.h>
#include <stdlib.h>

#include <criterion/criterion.h>

#include "support/check.h"
#include "../clients/havacq/havacq.h"

/* a device whose crystal runs ppm slow against CLOCK_MONOTONIC, read in blocks of 480 with
 * up to 2 ms of scheduling jitter on each observation */
static void run(acq_clock *c, double fs, double ppm, double seconds, uint64_t t0,
		uint64_t *worst_err_ns)
{
	const size_t block = 480;
	uint64_t t[480];
	double ns = 1e9 / fs * (1.0 + ppm * 1e-6);
	uint64_t k = 0, prev = 0;
	unsigned seed = 7;

	*worst_err_ns = 0;
	while ((double)k < seconds * fs) {
		double truth_end = (double)t0 + ns * (double)(k + block);
		uint64_t jitter = (uint64_t)(rand_r(&seed) % 2000000);
		uint64_t now = (uint64_t)truth_end + jitter;
		acq_clock_observe(c, k + block, (uint64_t)truth_end + jitter);
		acq_clock_stamp(c, k, block, now, t);
		for (size_t i = 0; i < block; i++) {
			cr_assert_geq(t[i], prev, "time went backwards at frame %llu",
				      (unsigned long long)(k + i));
			cr_assert_leq(t[i], now + ACQ_T_LEAD_MAX_NS);
			prev = t[i];
		}
		if ((double)k > 5.0 * fs) {
			double truth = (double)t0 + ns * (double)k, e = (double)t[0] - truth;
			uint64_t ae = (uint64_t)(e < 0 ? -e : e);
			if (ae > *worst_err_ns)
				*worst_err_ns = ae;
		}
		k += block;
	}
}

Test(acq_clock, drift_estimated_in_ppm)
{
	acq_clock c;
	uint64_t worst;

	acq_clock_init(&c, 48000.0);
	run(&c, 48000.0, 80.0, 60.0, UINT64_C(1000000000000), &worst);
	/* 2 ms uniform jitter over 30 s of memory: the slope is known to well under 1 ppm */
	HAV_CHECK_DELTA(acq_clock_drift_ppm(&c), 80.0, 2.0);
	/* the line sits in the jitter's middle: within its 2 ms span of the truth */
	cr_assert_leq(worst, 2000000, "worst time error %llu ns", (unsigned long long)worst);
	acq_clock_init(&c, 6400.0);
	run(&c, 6400.0, -35.0, 60.0, UINT64_C(5000000000), &worst);
	HAV_CHECK_DELTA(acq_clock_drift_ppm(&c), -35.0, 2.0);
}

Test(acq_clock, held_within_max_ppm)
{
	acq_clock c;
	uint64_t worst;

	/* a rate 1 % wrong is a misconfiguration, not drift: the estimate is held at 1000 ppm */
	acq_clock_init(&c, 1000.0);
	run(&c, 1000.0, 10000.0, 20.0, UINT64_C(1000000000), &worst);
	HAV_CHECK_DELTA(acq_clock_drift_ppm(&c), 1000.0, 1e-6);
}

Test(acq_clock, never_backwards_over_a_gap_nor_ahead)
{
	acq_clock c;
	uint64_t t[100], last;

	acq_clock_init(&c, 1000.0);
	acq_clock_observe(&c, 100, UINT64_C(10000000000));
	acq_clock_stamp(&c, 0, 100, UINT64_C(10000000000), t);
	last = t[99];
	/* after a gap the device's clock says an earlier time (a bad stamp): held at the last */
	acq_clock_gap(&c);
	acq_clock_observe(&c, 100, UINT64_C(9000000000));
	acq_clock_stamp(&c, 0, 100, UINT64_C(10000000000), t);
	for (int i = 0; i < 100; i++)
		cr_assert_geq(t[i], last);
	cr_assert_gt(c.clamped, 0);
	/* a stamp far in the future is held ACQ_T_LEAD_MAX_NS ahead of now */
	acq_clock_gap(&c);
	acq_clock_observe(&c, 100, UINT64_C(20000000000));
	acq_clock_stamp(&c, 0, 100, UINT64_C(11000000000), t);
	for (int i = 0; i < 100; i++)
		cr_assert_leq(t[i], UINT64_C(11000000000) + ACQ_T_LEAD_MAX_NS);
	/* no observation at all: the frame after the block is now */
	acq_clock_init(&c, 1000.0);
	acq_clock_stamp(&c, 0, 100, UINT64_C(50000000000), t);
	cr_assert_eq(t[99], UINT64_C(50000000000) - 1000000);
	HAV_CHECK_DELTA((double)(t[99] - t[0]), 99e6, 1.0);
}
