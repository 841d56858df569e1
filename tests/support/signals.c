// SPDX-License-Identifier: MIT
// Test signals: six-channel frames of the S215-like drill (dsp/drill.h defaults).
#include <stdlib.h>

#include "drill.h"
#include "frame.h"
#include "signals.h"

float *hav_test_drill_frames(double fs_hz, size_t n, uint64_t seed, double handle_gain,
			     double body_gain)
{
	hav_drill_profile p;
	hav_drill_profile_default(&p, fs_hz, seed);
	return hav_test_profile_frames(&p, n, handle_gain, body_gain);
}

float *hav_test_profile_frames(const hav_drill_profile *p, size_t n, double handle_gain,
			       double body_gain)
{
	hav_drill *d = hav_drill_create(p);
	double *acc = malloc(3 * n * sizeof *acc);
	float *fr = calloc(n * HAV_CH_COUNT, sizeof *fr);
	if (!d || !acc || !fr)
		abort();
	hav_drill_execute(d, acc, NULL, NULL, n);
	for (size_t i = 0; i < n; i++)
		for (size_t a = 0; a < 3; a++) {
			fr[i * HAV_CH_COUNT + a] = (float)(handle_gain * acc[3 * i + a]);
			fr[i * HAV_CH_COUNT + 3 + a] = (float)(body_gain * acc[3 * i + a]);
		}
	hav_drill_destroy(d);
	free(acc);
	return fr;
}
