// SPDX-License-Identifier: MIT
// Operating-frequency tracker: harmonic-sum search, Hann Jacobsen interpolation, continuity gate.
#ifndef HAV_TRACKER_H
#define HAV_TRACKER_H

#include <stddef.h>
#include <stdint.h>

/*
 * Method (PHYSICS.md §5). Every hop the last window of samples is mean-removed, Hann-windowed
 * (periodic) and transformed (FFTW r2c, length = window, no zero padding so the interpolation
 * below is exact for one tone). The local noise floor of bin k is the geometric mean of a
 * low order statistic of the bins k-10..k-3 and of k+3..k+10 (outside the main lobe), scaled to
 * a mean: it meets a sloping noise floor at its level and ignores harmonics 6 bins away.
 * Candidates f in [f_min, f_max] are scored by the harmonic sum
 *     S(f) = sum_h max(0, |X(h f)| - sqrt(2 floor(h f))),  h = 1..n_harm,
 * with |X(h f)| the stronger of the two bins bracketing h f, on a grid of df / (2 n_harm).
 * While locked, the best candidate within the gate of the last valid value is kept when it
 * reaches half the global best; otherwise the global winner is corrected for octave errors:
 * a candidate none of whose harmonics outside multiples of m = 2, 3 is a line is replaced by
 * m f; one whose odd half-multiples are lines is replaced by f/2 (a missing fundamental is
 * kept: 3 f, 5 f are lines).
 * Each significant, locally maximal harmonic h is interpolated with Jacobsen's estimator
 * corrected for the Hann window,
 *     delta = -2 Re{(X[k+1] - X[k-1]) / (2 X[k] - X[k-1] - X[k+1])}
 * (exact for a Hann-windowed complex tone: the Hann kernel is 1/(x(1-x^2)) and the three bins
 * give -6 delta / 12), and f_op = sum_h w_h f_h / h / sum_h w_h with w_h = h^2 SNR_h (the
 * variance of f_h/h goes as 1/(h^2 SNR_h)).
 * Validity is honest: a lock is acquired on at least two significant harmonics (power SNR
 * over the local floor >= snr_min_db, and within 45 dB of the strongest, so Hann leakage of a
 * clean line is not a line) and kept on two, or on one at snr_min_db + 12 dB in the
 * family of the last value, so a stopped drill, broadband noise or a low SNR gives valid = 0
 * and f_hz = NaN. Continuity gate: a relative jump larger than `gate` from the last valid value
 * (or a fresh lock) is reported invalid until `confirm` consecutive updates agree within the
 * gate.
 */

/** Settings; start from hav_tracker_config_default. */
typedef struct hav_tracker_config {
	double fs_hz;      /**< sample rate, Hz, 500..1e6 */
	size_t stride;     /**< floats between consecutive samples of the input, >= 1 */
	double window_s;   /**< analysis window, s, 0.05..2 (rounded down to an FFT-friendly
	                        length 2^a 3^b 5^c samples) */
	double hop_s;      /**< update interval, s, 1/fs..window_s */
	double f_min_hz;   /**< lowest fundamental searched, Hz, >= 3 / window_s (three bins) */
	double f_max_hz;   /**< highest fundamental searched, Hz, f_min..fs/(2 (n_harm + 1)) */
	int n_harm;        /**< harmonics in the search, 2..16 */
	double snr_min_db; /**< a harmonic is significant above this power SNR over the floor, dB,
	                        3..60 */
	double gate;       /**< continuity gate: largest relative change accepted at once, 0.01..1 */
	int confirm;       /**< consecutive agreeing updates to accept a jump or a fresh lock, 1..20 */
	const char *wisdom_path; /**< FFTW wisdom file (see hav_spectrum_fftw_flags), or NULL */
} hav_tracker_config;

/**
 * Defaults: window 0.256 s, hop 0.025 s (40 updates/s), search 20..70 Hz, 6 harmonics,
 * significance 12 dB, gate 15 %, confirm 3, stride 1, no wisdom.
 */
void hav_tracker_config_default(hav_tracker_config *c, double fs_hz);

/** One update of the tracker. */
typedef struct hav_tracker_estimate {
	uint64_t index;    /**< update number since create/reset */
	double t_s;        /**< stream time at the end of the window (when it was made), s */
	double t_center_s; /**< time the estimate refers to: the window centre, s */
	double f_hz;       /**< operating frequency, Hz; NaN when not valid (never a guess) */
	double snr_db;     /**< strongest harmonic's power SNR over the floor, dB (-inf: none) */
	int n_harm;        /**< significant harmonics of the chosen fundamental */
	int valid;         /**< 1 when f_hz is a confirmed detection */
} hav_tracker_estimate;

typedef struct hav_tracker hav_tracker;

/**
 * Plan the FFT (allocates; not real-time; FFTW planning: one thread at a time, see
 * hav_spectrum_create).
 * @return the tracker at rest, or NULL with errno = EINVAL (bad config) or ENOMEM
 */
hav_tracker *hav_tracker_create(const hav_tracker_config *c);
/** Forget the samples and the lock. */
void hav_tracker_reset(hav_tracker *t);
/**
 * Feed n samples; one update every hop once a full window has been seen. Block-size
 * invariant; real-time safe (only fftw_execute, no allocation).
 * @param in       sample i at in[i * stride], m/s²; typically the body working axis (a window
 *                 holding a non-finite sample gives an invalid update)
 * @param n        samples, any
 * @param out      room for max_out updates (may be NULL when max_out is 0)
 * @param max_out  updates beyond it are still made (and kept as "last"), not reported
 * @return updates written to out
 */
size_t hav_tracker_execute(hav_tracker *t, const float *in, size_t n, hav_tracker_estimate *out,
			   size_t max_out);
/** The latest update (valid = 0 and f_hz = NaN before the first). 0 or -EINVAL. */
int hav_tracker_last(const hav_tracker *t, hav_tracker_estimate *e);
/** Window length actually used, samples (= FFT length). */
size_t hav_tracker_window(const hav_tracker *t);
/** Hop actually used, samples. */
size_t hav_tracker_hop(const hav_tracker *t);
/** Free (NULL-safe). */
void hav_tracker_destroy(hav_tracker *t);

#endif
