// SPDX-License-Identifier: MIT
// Welch PSD on FFTW and one-third-octave band r.m.s. (IEC 61260-1 base 10), unweighted and Wh.
#ifndef HAV_SPECTRUM_H
#define HAV_SPECTRUM_H

#include <stddef.h>
#include <stdint.h>

/** Most channels one spectrum object analyses. */
#define HAV_SPECTRUM_MAX_CH 8
/** Channel index that selects the vector sum (energy sum over all channels). */
#define HAV_SPECTRUM_VECTOR (-1)
/** Band numbers x of the IEC 61260-1 base-10 series, fm = 1000 * 10^((x - 30)/10) Hz. */
#define HAV_SPECTRUM_BAND_X_MIN 0  /* 1 Hz */
#define HAV_SPECTRUM_BAND_X_MAX 43 /* 20 kHz */

/** Settings; start from hav_spectrum_config_default. */
typedef struct hav_spectrum_config {
	double fs_hz;      /**< sample rate, Hz, 100..1e6 */
	int channels;      /**< channels analysed, 1..HAV_SPECTRUM_MAX_CH (vector sum over all) */
	size_t stride;     /**< floats from one frame to the next in the input, >= channels */
	size_t nfft;       /**< Welch segment length, samples, even, 64..2^22 (resolution fs/nfft) */
	double avg_tau_s;  /**< 0: linear average of every segment since reset; > 0: exponential
	                        average with this time constant, s */
	double band_lo_hz; /**< nominal centre of the lowest band, Hz, 1..20000 (a nominal or exact
	                        mid-band frequency, within 2.3 %) */
	double band_hi_hz; /**< nominal centre of the highest band, Hz, band_lo_hz..20000; its
	                        upper edge must lie below fs/2 */
	const char *wisdom_path; /**< FFTW wisdom file: loaded, planned with FFTW_MEASURE, saved;
	                              NULL: FFTW_ESTIMATE. The string need not outlive create. */
} hav_spectrum_config;

/**
 * Defaults: segment of about 3.3 s rounded to a power of two (32768 at 10 kHz: 0.31 Hz bins,
 * enough to keep a tone at 6.3 Hz inside its band), linear average, bands 6.3..1250 Hz
 * (PHYSICS.md §1: the Wh band; below fs = 2.8 kHz up to the highest band under fs/2),
 * stride = channels, no wisdom.
 * @param c         config to fill (not NULL)
 * @param fs_hz     sample rate, Hz
 * @param channels  number of channels
 */
void hav_spectrum_config_default(hav_spectrum_config *c, double fs_hz, int channels);

/**
 * FFTW planner flags for a wisdom path: with a path, imports the wisdom file if it exists and
 * returns FFTW_MEASURE; without, FFTW_ESTIMATE. Call only from the planning thread.
 */
unsigned hav_spectrum_fftw_flags(const char *wisdom_path);
/** Save the accumulated FFTW wisdom to wisdom_path (no-op on NULL). 0 or -errno. */
int hav_spectrum_fftw_save(const char *wisdom_path);

typedef struct hav_spectrum hav_spectrum;

/**
 * Plan the FFT and lay out the bands (allocates; not real-time). The FFTW planner is not
 * thread-safe: create (and destroy) spectrum and tracker objects from one thread at a time.
 * @return the object at rest, or NULL with errno = EINVAL (bad config) or ENOMEM
 */
hav_spectrum *hav_spectrum_create(const hav_spectrum_config *c);
/** Forget every sample and every average. */
void hav_spectrum_reset(hav_spectrum *s);
/**
 * Feed n frames; a Welch segment (Hann, 50 % overlap) is transformed every nfft/2 frames.
 * Block-size invariant, real-time safe: only fftw_execute, no allocation.
 * @param in  frames: channel c of frame i at in[i * stride + c], m/s²; a segment holding a
 *            non-finite sample is dropped (counted by hav_spectrum_skipped)
 * @param n   frames, any
 */
void hav_spectrum_execute(hav_spectrum *s, const float *in, size_t n);
/** Segments averaged so far. */
uint64_t hav_spectrum_segments(const hav_spectrum *s);
/** Segments dropped for non-finite samples so far. */
uint64_t hav_spectrum_skipped(const hav_spectrum *s);
/** Number of PSD bins, nfft/2 + 1 (bin k at k * df). */
size_t hav_spectrum_bins(const hav_spectrum *s);
/** Bin spacing fs/nfft, Hz. */
double hav_spectrum_df(const hav_spectrum *s);
/**
 * Averaged one-sided PSD, (m/s²)²/Hz: sum over bins times df is the mean square.
 * @param ch   channel 0..channels-1, or HAV_SPECTRUM_VECTOR for the sum over channels
 * @param out  room for hav_spectrum_bins() values
 * @return bins written, -EINVAL (bad argument) or -EAGAIN (no segment yet)
 */
int hav_spectrum_psd(const hav_spectrum *s, int ch, double *out);
/** Number of one-third-octave bands configured. */
size_t hav_spectrum_band_count(const hav_spectrum *s);
/**
 * Band i (0 = lowest): exact mid-band frequency, nominal centre (IEC 61260-1 Annex E) and
 * edges fm * 10^(-+1/20), Hz; any pointer may be NULL. 0 or -EINVAL.
 */
int hav_spectrum_band(const hav_spectrum *s, size_t i, double *fm_hz, double *nominal_hz,
		      double *f_lo_hz, double *f_hi_hz);
/** Nominal label of band i ("6.3", "12.5", "1k"...), or NULL when i is out of range. */
const char *hav_spectrum_band_label(const hav_spectrum *s, size_t i);
/**
 * Band r.m.s. from the averaged PSD, m/s² (fractional bins shared at the edges).
 * @param ch          channel 0..channels-1, or HAV_SPECTRUM_VECTOR (root of summed energy)
 * @param unweighted  room for band_count values, or NULL
 * @param weighted    room for band_count values (|Wh| of the analog ISO 8041-1 definition
 *                    applied per bin), or NULL
 * @return bands written, -EINVAL or -EAGAIN (no segment yet)
 */
int hav_spectrum_bands(const hav_spectrum *s, int ch, double *unweighted, double *weighted);
/** Free (NULL-safe). */
void hav_spectrum_destroy(hav_spectrum *s);

#endif
