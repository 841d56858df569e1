// SPDX-License-Identifier: MIT
// The measurement pipeline shared by havd and havreplay (and havsim's tuner at havd's cadence):
// validate -> Wh -> exposure (-> spectrum, tracker, transmissibility as they land), processed
// in fixed spans, real-time safe.
#ifndef HAV_PIPELINE_H
#define HAV_PIPELINE_H

#include <stddef.h>
#include <stdint.h>

#include "exposure.h"
#include "frame.h"
#include "spectrum.h"
#include "tracker.h"
#include "tuner.h"
#include "validity.h"
#include "xfer.h"

/** Most tracker updates one block reports (a 1 s span at the default 25 ms hop: 40). */
#define HAV_PIPELINE_MAX_TRACK 48

/** Settings of a pipeline; start from hav_pipeline_config_default. */
typedef struct hav_pipeline_config {
	double fs_hz;      /**< sample rate, Hz, >= HAV_WH_FS_MIN (1 kHz) */
	double range;      /**< declared sensor full scale, m/s^2; 0 = unknown */
	unsigned present;  /**< mask of present channels (bit = enum hav_channel), nonzero */
	double span_s;     /**< processing block (validity granularity, publish rate), s, 0.01..1 */
	int spectrum;      /**< 1: one-third-octave bands of the handle axes (Welch, FFTW) */
	double spectrum_tau_s; /**< 0: average over the whole stream (replay); > 0: exponential
				    with this time constant, s (a live view) */
	int track;         /**< 1: operating-frequency tracker and body->handle transmissibility */
	int working_axis;  /**< 0..2: x, y, z, the axis through the absorber (the percussion's):
			    *   the tracker follows the body's (an absent axis gives way to the
			    *   next, then to the handle's), the transmissibility is its
			    *   body->handle, none when either is absent (2) */
	const char *wisdom_path; /**< FFTW wisdom file for the planners, or NULL */
} hav_pipeline_config;

/** Defaults: span 0.1 s, all six channels, range unknown, no spectrum, no tracking, working
 * axis z. */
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
	/* with config.track: */
	double f_op_hz;            /**< latest operating frequency, Hz; NaN when not valid */
	int f_op_valid;            /**< 1 when f_op_hz is a confirmed detection */
	unsigned tuner_flags;      /**< the span's flags (enum hav_validity_flag, never the
				    *   guard) of the channels the tracker and the
				    *   transmissibility read, hav_validity_channel_flags */
	hav_xfer_point xfer;       /**< body->handle transmissibility at f_op (working axis);
				    *   its averages freeze over a span with any tuner_flags,
				    *   an underload too (a handle below the range's
				    *   resolution carries no measurable T: a dead sensor
				    *   would read as perfect isolation) */
	size_t n_track;            /**< tracker updates made during this span */
	hav_tracker_estimate track[HAV_PIPELINE_MAX_TRACK]; /**< those updates, oldest first */
} hav_pipeline_block;

typedef struct hav_pipeline hav_pipeline;

/**
 * The settings of the pipeline's transmissibility estimator, the tuner's input (havsim's
 * closed loop takes the same): the estimator's defaults, interleaved frames, and a restart
 * only on a jump of f_op over 12 %. With the estimator's own 5 % a +-10 % wander at 5 Hz/s
 * restarts the averages every ~0.3 s (valid in 161 of 180 spans of such a wander at 33 Hz,
 * against 178: tests/test_pipeline.c); the tuner pairs each estimate with a steady span of
 * f_op itself.
 * @param xc     receives the settings
 * @param fs_hz  the pipeline's sample rate, Hz
 */
void hav_pipeline_xfer_config(hav_xfer_config *xc, double fs_hz);

/** The flags of the tracker's and the transmissibility's channels (a span's tuner_flags)
 *  that are a sensor fault to the tuner: nonfinite, overload, clipping and dc_shift
 *  (underload is a stopped drill: not one). A fault of another handle channel is the
 *  dose's, not the tuner's (a handle y broken for good leaves the tuner on z running); one
 *  of another body channel is neither's. */
#define HAV_PIPELINE_TUNER_FAULT_FLAGS \
	(HAV_FLAG_NONFINITE | HAV_FLAG_OVERLOAD | HAV_FLAG_CLIPPING | HAV_FLAG_DC_SHIFT)

/**
 * The tuner's input of one span (dsp/tuner.h "Use"), as havd runs it once per span and
 * havsim's closed loop at havd's cadence: dt the span, f_op and its validity of the span's
 * end, its age from the last tracker estimate's window centre, the transmissibility at f_op,
 * the estimator's delay, the measured pressure, a sensor fault while the span's tuner_flags
 * carry HAV_PIPELINE_TUNER_FAULT_FLAGS. Real-time safe (no allocation, no I/O).
 * @param b            a span the pipeline reported (config.track)
 * @param t_center_s   in/out: stream time of the last tracker estimate (0 at the start;
 *                     a span without a tracker update keeps it)
 * @param t_delay_s    the estimator's delay (hav_pipeline_xfer_delay_s)
 * @param pressure_pa  measured effective pressure, Pa, or NaN (the tuner then models it)
 * @param in           receives the input (every field set)
 */
void hav_pipeline_tuner_input(const hav_pipeline_block *b, double *t_center_s, double t_delay_s,
			      double pressure_pa, hav_tuner_input *in);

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
/** Restart the transmissibility averages (e.g. when the absorber switches state, so that
 *  the estimate forgets the old plant); real-time safe; no-op without config.track. */
void hav_pipeline_restart_xfer(hav_pipeline *p);
/** The time its transmissibility estimate refers to before a span's end (hav_xfer_delay_s),
 *  s; NaN without one (no config.track or no body channel). */
double hav_pipeline_xfer_delay_s(const hav_pipeline *p);
/** The spectrum (config.spectrum), or NULL: read it only between execute calls. */
const hav_spectrum *hav_pipeline_spectrum(const hav_pipeline *p);
/** Slot of the channel the tracker follows (the body's working axis, else the body's next
 *  present axis, else the handle's in the same order), or -1 without a tracker. */
int hav_pipeline_track_channel(const hav_pipeline *p);
/** Handle slot of the transmissibility (the working axis's; its body slot is the same axis's),
 *  or -1 without one (no tracking, or either end of the working axis absent). */
int hav_pipeline_xfer_channel(const hav_pipeline *p);
/** The exposure accumulator (to save and restore the dose). */
hav_exposure *hav_pipeline_exposure(hav_pipeline *p);
/** Time each validity flag was raised so far, s, indexed by flag bit. */
void hav_pipeline_flag_seconds(const hav_pipeline *p, double secs[HAV_FLAG_COUNT]);
/** Union of all flags raised so far. */
unsigned hav_pipeline_flags_seen(const hav_pipeline *p);
/** Free (NULL-safe). */
void hav_pipeline_destroy(hav_pipeline *p);

#endif
