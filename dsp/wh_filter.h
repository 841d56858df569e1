// SPDX-License-Identifier: MIT
// ISO 5349-1 / ISO 8041-1 hand-arm frequency weighting Wh: analog definition and digital filter.
#ifndef HAV_WH_FILTER_H
#define HAV_WH_FILTER_H

#include <complex.h>
#include <stddef.h>

/** Lowest sample rate accepted by hav_wh_filter_create, Hz. */
#define HAV_WH_FS_MIN 1000.0
/** Lowest sample rate at which the 0.1 dB accuracy over 6.3-1250 Hz holds, Hz. */
#define HAV_WH_FS_FULL 5000.0

/** Analog Wh = Hh*Hl*Ht (ISO 8041-1 parameters) at frequency f_hz >= 0: complex response. */
double complex hav_wh_analog(double f_hz);
/** |Wh(j2 pi f)| of the analog definition, f_hz >= 0. */
double hav_wh_analog_mag(double f_hz);

typedef struct hav_wh_filter hav_wh_filter;

/**
 * Design the digital Wh weighting (three second-order sections, double precision; poles by
 * the matched z-transform, numerators by a weighted minimax fit of |Wh|^2 at create time).
 * @param fs_hz  sample rate, Hz, >= HAV_WH_FS_MIN (below HAV_WH_FS_FULL it is band limited)
 * @return the filter at rest, or NULL with errno = EINVAL (bad fs) or ENOMEM
 */
hav_wh_filter *hav_wh_filter_create(double fs_hz);
/** 1 when fs < HAV_WH_FS_FULL: the weighting is accurate only to the band-limited figures of docs/physics.md. */
int hav_wh_filter_band_limited(const hav_wh_filter *f);
/** Sample rate the filter was designed for, Hz. */
double hav_wh_filter_fs(const hav_wh_filter *f);
/** Return to rest (zero state). */
void hav_wh_filter_reset(hav_wh_filter *f);
/**
 * Weight n samples; streaming and block-size invariant; no allocation. in == out is allowed.
 * @param in   n samples, m/s^2 (finite)
 * @param out  n weighted samples, m/s^2
 */
void hav_wh_filter_execute(hav_wh_filter *f, const float *in, float *out, size_t n);
/** As execute, in double precision. */
void hav_wh_filter_execute_d(hav_wh_filter *f, const double *in, double *out, size_t n);
/**
 * Weight three channels at once (the handle's x, y, z), interleaved in frames: the fast path
 * of the pipeline (three filters' recurrences overlap). Same result as three execute calls.
 * @param f           three filters designed for the same fs
 * @param in          n frames, channel k at in[i*in_stride + k], m/s^2
 * @param in_stride   floats per input frame, >= 3
 * @param out         n frames, weighted channel k at out[i*out_stride + k]; may equal in
 * @param out_stride  floats per output frame, >= 3
 * @return 0, or -EINVAL (NULL filter, different fs, bad stride)
 */
int hav_wh_filter_execute3(hav_wh_filter *const f[3], const float *in, size_t in_stride,
			   float *out, size_t out_stride, size_t n);
/** Complex response of the digital filter at f_hz (0 <= f_hz <= fs/2). */
double complex hav_wh_filter_response(const hav_wh_filter *f, double f_hz);
/** Coefficients of section k (0..2): b[3], a[3] with a[0] = 1. 0 or -EINVAL. */
int hav_wh_filter_section(const hav_wh_filter *f, int k, double b[3], double a[3]);
/** Free (NULL-safe). */
void hav_wh_filter_destroy(hav_wh_filter *f);

#endif
