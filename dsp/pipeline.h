// SPDX-License-Identifier: MIT
// The measurement pipeline shared by havd and havreplay: validate -> Wh -> exposure (-> spectrum,
// tracker, transmissibility as they land), processed in fixed spans, real-time safe.
#ifndef HAV_PIPELINE_H
#define HAV_PIPELINE_H

#include <stddef.h>
#include <stdint.h>

#include "exposure.h"
#include "frame.h"
#include "validity.h"

/** Settings of a pipeline; start from hav_pipeline_config_default. */
typedef struct hav_pipeline_config {
	double fs_hz;      /**< sample rate, Hz, >= HAV_WH_FS_MIN (1 kHz) */
	double range;      /**< declared sensor full scale, m/s^2; 0 = unknown */
	unsigned present;  /**< mask of present channels (bit = enum hav_channel), nonzero */
	double span_s;     /**< processing block (validity granularity, publish rate), s, 0.01..1 */
} hav_pipeline_config;

/** Defaults: span 0.1 s, all six channels, range unknown. */
void hav_pipeline_config_default(hav_pipeline_config *c, double fs_hz);

/** What one processed span yields (a cumulative snapshot plus the span's own facts). */
typedef struct hav_pipeline_block {
	uint64_t index;            /**< span number since create/reset */
	double t_end_s;            /**< stream time at the end of the span, s */
	double span_s;             /**< its duration, s */
	unsigned flags;            /**< validity flags of the span (enum hav_validity_flag) */
	double span_ahw[3];        /**< weighted r.m.s. of the span per axis, m/s^2 */
	double span_ahv;           /**< weighted vector r.m.s. of the span, m/s^2 */
	hav_exposure_result exposure; /**< cumulative over the stream */
} hav_pipeline_block;

typedef struct hav_pipeline hav_pipeline;

/** Design every stage (allocates); NULL + errno EINVAL (bad config) or ENOMEM. */
hav_pipeline *hav_pipeline_create(const hav_pipeline_config *c);
/** The configuration in force. */
const hav_pipeline_config *hav_pipeline_config_get(const hav_pipeline *p);
/** 1 when the Wh weighting runs band limited (fs below 5 kHz). */
int hav_pipeline_band_limited(const hav_pipeline *p);
/** Back to rest: filters, validity and the accumulated exposure. */
void hav_pipeline_reset(hav_pipeline *p);
/**
 * Feed n frames (HAV_CH_COUNT floats each, m/s^2; absent channels ignored); real-time safe
 * (no allocation, no I/O, no locks). Every completed span writes one block to out.
 * @param out      room for max_out blocks; spans beyond it are still processed, not reported
 * @return blocks written
 */
size_t hav_pipeline_execute(hav_pipeline *p, const float *frames, size_t n,
			    hav_pipeline_block *out, size_t max_out);
/** Process the partial span left at the end of a stream; 1 block written, or 0 if none. */
size_t hav_pipeline_flush(hav_pipeline *p, hav_pipeline_block *out);
/** The exposure accumulator (to save and restore the dose). */
hav_exposure *hav_pipeline_exposure(hav_pipeline *p);
/** Time each validity flag was raised so far, s, indexed by flag bit. */
void hav_pipeline_flag_seconds(const hav_pipeline *p, double secs[HAV_FLAG_COUNT]);
/** Union of all flags raised so far. */
unsigned hav_pipeline_flags_seen(const hav_pipeline *p);
/** Free (NULL-safe). */
void hav_pipeline_destroy(hav_pipeline *p);

#endif
