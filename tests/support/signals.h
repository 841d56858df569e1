// SPDX-License-Identifier: MIT
// Test signals: six-channel frames of the S215-like drill (dsp/drill.h defaults).
#ifndef HAV_TEST_SIGNALS_H
#define HAV_TEST_SIGNALS_H
#include <stddef.h>
#include <stdint.h>

#include "drill.h"

/**
 * n frames of HAV_CH_COUNT floats (malloc'd; free them): the drill's x,y,z times
 * handle_gain on the handle slots and times body_gain on the body slots.
 * @param fs_hz  sample rate, Hz
 * @param seed   the drill's seed
 */
float *hav_test_drill_frames(double fs_hz, size_t n, uint64_t seed, double handle_gain,
			     double body_gain);
/**
 * The same from a drill of the given profile (a wander, a frequency, no jitter, ...).
 */
float *hav_test_profile_frames(const hav_drill_profile *p, size_t n, double handle_gain,
			       double body_gain);
#endif
