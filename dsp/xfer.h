// SPDX-License-Identifier: MIT
// Body->handle transmissibility at f_op and its harmonics: lock-in H1 estimator with coherence.
#ifndef HAV_XFER_H
#define HAV_XFER_H

#include <stddef.h>
#include <stdint.h>

/*
 * Method. Both signals are demodulated by the same oscillator at h f_op (the phase is
 * accumulated sample by sample from the frequency given by hav_xfer_set_frequency, so it
 * follows a moving f_op continuously), low-passed by the same four one-pole sections, and the
 * baseband phasors B_h (body) and Y_h (handle) feed exponentially averaged auto- and
 * cross-spectra: S_bb = <|B|^2>, S_yy = <|Y|^2>, S_yb = <Y B*>. Then
 *     H1 = S_yb / S_bb,   gamma^2 = |S_yb|^2 / (S_bb S_yy)
 * (Bendat & Piersol H1: unbiased by noise on the handle). H1 uses averages of time constant
 * tau_s (fast); gamma^2 uses a second set of time constant coh_tau_s, because the coherence of
 * an average over n_d independent looks is biased upwards by about 1/n_d and the baseband
 * decorrelates only every ~0.1 s (5 Hz low-pass): 1 s keeps unrelated signals near 0.15.
 * The estimate refers to about hav_xfer_delay_s() before the newest sample (group delay of
 * the low-pass plus the averaging time constant). Because both channels see the same
 * demodulation and the same low-pass, an error of f_op only attenuates both phasors equally:
 * H1 stays T(f) at the frequency actually present, without bias, as long as T is smooth over
 * the low-pass bandwidth. A jump of f_op larger than `retune` (relative to the frequency at
 * which the averages started) restarts the filters and the averages, so data from before a
 * step does not linger; the result is valid again `settle_s` later.
 * Phase convention: handle relative to body, degrees in (-180, 180]; for the absorber of
 * PHYSICS.md §3 the phase at f_I is -90 degrees and the tuning error is e = cos(phase) (§5).
 */

/** Most harmonics of f_op analysed. */
#define HAV_XFER_MAX_HARM 8

/** Settings; start from hav_xfer_config_default. */
typedef struct hav_xfer_config {
	double fs_hz;     /**< sample rate, Hz, 500..1e6 */
	size_t stride;    /**< floats between consecutive samples of each input, >= 1 */
	int n_harm;       /**< harmonics analysed (1 = f_op only), 1..HAV_XFER_MAX_HARM */
	double lp_hz;     /**< demodulation low-pass corner (4 one-pole sections), Hz, 0.2..50;
	                       well below f_op so harmonic h +- 1 is rejected (5 Hz: -56 dB at 25 Hz) */
	double tau_s;     /**< time constant of the averages behind H1, s, 0.01..100 */
	double coh_tau_s; /**< time constant of the averages behind gamma^2, s, tau_s..100 */
	double retune;    /**< relative f_op jump that restarts filters and averages, 0.005..1 */
	double settle_s;  /**< time after a (re)start before the result can be valid, s, 0..10 */
	double coh_min;   /**< valid requires gamma^2 >= coh_min, 0..1 */
} hav_xfer_config;

/**
 * Defaults: 3 harmonics, lp 5 Hz, tau 0.1 s, coh_tau 1 s, retune 5 %, settle 0.2 s,
 * coh_min 0.5, stride 1.
 */
void hav_xfer_config_default(hav_xfer_config *c, double fs_hz);

/** The estimate at one harmonic. */
typedef struct hav_xfer_point {
	double f_hz;      /**< analysis frequency h f_op, Hz (NaN when no f_op is set) */
	double re, im;    /**< H1, dimensionless (handle / body) */
	double mag;       /**< |H1| */
	double phase_deg; /**< arg H1, degrees, (-180, 180] */
	double coh;       /**< coherence gamma^2, 0..1 */
	double body_amp;  /**< body amplitude at this harmonic (peak, through the low-pass), m/s² */
	int valid;        /**< f_op set, settled, finite, body present and gamma^2 >= coh_min */
} hav_xfer_point;

typedef struct hav_xfer hav_xfer;

/**
 * Create (allocates; not real-time).
 * @return the estimator at rest (no frequency set), or NULL with errno = EINVAL or ENOMEM
 */
hav_xfer *hav_xfer_create(const hav_xfer_config *c);
/** Back to rest: no frequency, averages cleared. */
void hav_xfer_reset(hav_xfer *x);
/**
 * Set the operating frequency used from the next sample on (e.g. every tracker update).
 * A non-finite or non-positive value (tracker invalid) freezes the averages and marks the
 * results invalid until a frequency is set again.
 * @param f_hz  operating frequency, Hz, > 0 and n_harm f_hz < fs/2; otherwise treated as none
 */
void hav_xfer_set_frequency(hav_xfer *x, double f_hz);
/**
 * Feed n samples of both signals; block-size invariant for a fixed frequency sequence;
 * real-time safe (no allocation).
 * @param body    sample i at body[i * stride], m/s²: the excitation (drill body)
 * @param handle  sample i at handle[i * stride], m/s²: the response (handle); a pair with a
 *                non-finite value is taken as zero in both (hav_xfer_bad_samples counts them)
 * @param n       samples, any
 */
void hav_xfer_execute(hav_xfer *x, const float *body, const float *handle, size_t n);
/**
 * The estimate at harmonic h.
 * @param h  1..n_harm (1 = f_op)
 * @return 0, or -EINVAL (bad argument)
 */
int hav_xfer_get(const hav_xfer *x, int h, hav_xfer_point *out);
/** Time the estimate refers to, before the newest sample: 4 / (2 pi lp_hz) + tau_s, s. */
double hav_xfer_delay_s(const hav_xfer *x);
/** Samples since the last (re)start of the averages. */
uint64_t hav_xfer_age(const hav_xfer *x);
/** Non-finite sample pairs met since create/reset. */
uint64_t hav_xfer_bad_samples(const hav_xfer *x);
/** Free (NULL-safe). */
void hav_xfer_destroy(hav_xfer *x);

#endif
