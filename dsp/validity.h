// SPDX-License-Identifier: MIT
// Signal validity (ISO 5349-2 §6, ISO 8041-1): non-finite, overload, clipping, underload, DC shift.
#ifndef HAV_VALIDITY_H
#define HAV_VALIDITY_H

#include <stddef.h>
#include <stdint.h>

/**
 * Largest plausible |a| of a sample, m/s^2 (about 100 000 g, the top of the ranges of shock
 * accelerometers). The one rule for sample plausibility, applied by the shared pipeline to
 * every source (havd's streams, havreplay's files): a sample that is NaN, infinite or beyond
 * this bound is not data; it raises HAV_FLAG_NONFINITE and is replaced by the channel's last
 * plausible value. The shared-memory ABI's HAV_SHM_ABS_MAX is the same bound.
 */
#define HAV_VALIDITY_ABS_MAX 1.0e6f

/** Validity flags of a span (bit set). */
enum hav_validity_flag {
	HAV_FLAG_NONFINITE = 1u << 0, /**< NaN, infinity or |a| > HAV_VALIDITY_ABS_MAX in a sample */
	HAV_FLAG_OVERLOAD  = 1u << 1, /**< |a| >= declared full scale */
	HAV_FLAG_CLIPPING  = 1u << 2, /**< a plateau of identical samples at the signal's peak */
	HAV_FLAG_UNDERLOAD = 1u << 3, /**< every axis below the range's resolution (80 dB under FS) */
	HAV_FLAG_DC_SHIFT  = 1u << 4, /**< baseline offset no orientation change can explain */
	HAV_FLAG_GUARD     = 1u << 5, /**< settling of the weighting after an invalid span */
};
#define HAV_FLAG_COUNT 6
/** Name of flag bit i (0..HAV_FLAG_COUNT-1): "nonfinite", "overload", ... */
const char *hav_validity_flag_name(int bit);

typedef struct hav_validity hav_validity;

/**
 * @param fs_hz     sample rate, Hz (> 0)
 * @param nch       channels per frame, 1..8
 * @param range     declared sensor full scale, m/s^2 (> 0), or 0 when unknown (no overload or
 *                  underload check then)
 * NULL + errno EINVAL/ENOMEM.
 */
hav_validity *hav_validity_create(double fs_hz, int nch, double range);
void hav_validity_reset(hav_validity *v);
/**
 * Examine one span of raw (unweighted) frames and sanitise it in place: implausible samples
 * (non-finite or |a| > HAV_VALIDITY_ABS_MAX) are replaced by the channel's last plausible value,
 * so that downstream filters see only data.
 * @param frames   n frames of nch floats, m/s^2, modified in place
 * @param n        frames in the span (> 0)
 * @param active   per-channel mask (bit c: channel c is present), 0 = all
 * @return the span's flags (enum hav_validity_flag); HAV_FLAG_GUARD marks a span right after an
 *         invalid one, excluded while the weighting settles
 */
unsigned hav_validity_execute(hav_validity *v, float *frames, size_t n, unsigned active);
/**
 * The faults of one channel in the last span hav_validity_execute examined: its own
 * non-finite, overload, clipping and DC-shift flags, and HAV_FLAG_UNDERLOAD when the whole
 * span was underloaded; never HAV_FLAG_GUARD (the guard is the span's, after a fault of any
 * channel). 0 for a channel that was not active, out of range, or before any span.
 */
unsigned hav_validity_channel_flags(const hav_validity *v, int ch);
void hav_validity_destroy(hav_validity *v);

#endif
