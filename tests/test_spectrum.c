// SPDX-License-Identifier: MIT
// Tests of the Welch PSD and one-third-octave bands (issue 3 targets; IEC 61260-1; ISO 8041-1 Wh).
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <criterion/criterion.h>

#include "support/alloc_count.h"
#include "support/check.h"
#include "spectrum.h"
#include "wh_filter.h"

#define FS 10000.0

static uint64_t lcg(uint64_t *s)
{
	*s = *s * 6364136223846793005ull + 1442695040888963407ull;
	return *s >> 11;
}

static double gauss(uint64_t *s)
{
	double u = ((double)lcg(s) + 0.5) * 0x1.0p-53, v = ((double)lcg(s) + 0.5) * 0x1.0p-53;
	return sqrt(-2.0 * log(u)) * cos(2.0 * M_PI * v);
}

/* RBJ-cookbook Butterworth-Q biquads (test-side band limiting of the noise). */
typedef struct bq {
	double b0, b1, b2, a1, a2, x1, x2, y1, y2;
} bq;

static bq biquad(double f, int highpass)
{
	double w = 2.0 * M_PI * f / FS, al = sin(w) / (2.0 * M_SQRT1_2), c = cos(w), a0 = 1.0 + al;
	bq q;
	memset(&q, 0, sizeof q);
	q.b1 = (highpass ? -(1.0 + c) : (1.0 - c)) / a0;
	q.b0 = q.b2 = (highpass ? (1.0 + c) : (1.0 - c)) / 2.0 / a0;
	q.a1 = -2.0 * c / a0;
	q.a2 = (1.0 - al) / a0;
	return q;
}

static double bq_run(bq *q, double x)
{
	double y = q->b0 * x + q->b1 * q->x1 + q->b2 * q->x2 - q->a1 * q->y1 - q->a2 * q->y2;
	q->x2 = q->x1;
	q->x1 = x;
	q->y2 = q->y1;
	q->y1 = y;
	return y;
}

static hav_spectrum *make(int channels, size_t nfft)
{
	hav_spectrum_config c;
	hav_spectrum_config_default(&c, FS, channels);
	if (nfft)
		c.nfft = nfft;
	hav_spectrum *s = hav_spectrum_create(&c);
	cr_assert_not_null(s);
	return s;
}

Test(spectrum, bad_arguments)
{
	hav_spectrum_config c, b;
	errno = 0;
	cr_assert_null(hav_spectrum_create(NULL));
	cr_assert_eq(errno, EINVAL);
	hav_spectrum_config_default(&c, FS, 3);
	b = c;
	b.fs_hz = 10.0;
	errno = 0;
	cr_assert_null(hav_spectrum_create(&b));
	cr_assert_eq(errno, EINVAL);
	b = c;
	b.channels = 0;
	cr_assert_null(hav_spectrum_create(&b));
	b = c;
	b.channels = HAV_SPECTRUM_MAX_CH + 1;
	b.stride = 16;
	cr_assert_null(hav_spectrum_create(&b));
	b = c;
	b.stride = 2;
	cr_assert_null(hav_spectrum_create(&b));
	b = c;
	b.nfft = 1001;
	cr_assert_null(hav_spectrum_create(&b));
	b = c;
	b.nfft = 32;
	cr_assert_null(hav_spectrum_create(&b));
	b = c;
	b.avg_tau_s = -1.0;
	cr_assert_null(hav_spectrum_create(&b));
	b = c;
	b.band_lo_hz = 7.0; /* not a nominal centre */
	cr_assert_null(hav_spectrum_create(&b));
	b = c;
	b.fs_hz = 2000.0; /* 1250 Hz band above Nyquist */
	b.nfft = 4096;
	cr_assert_null(hav_spectrum_create(&b));
	hav_spectrum_config lo;
	hav_spectrum_config_default(&lo, 2000.0, 1); /* defaults fit any rate: bands up to 800 Hz */
	hav_spectrum *sl = hav_spectrum_create(&lo);
	cr_assert_not_null(sl);
	double top;
	cr_assert_eq(hav_spectrum_band(sl, hav_spectrum_band_count(sl) - 1, NULL, &top, NULL, NULL), 0);
	HAV_CHECK_DELTA(top, 800.0, 0.0);
	hav_spectrum_destroy(sl);
	b = c;
	b.band_hi_hz = 5.0; /* below band_lo */
	cr_assert_null(hav_spectrum_create(&b));
	hav_spectrum_destroy(NULL);
	hav_spectrum *s = hav_spectrum_create(&c);
	cr_assert_not_null(s);
	double v[64];
	cr_assert_eq(hav_spectrum_bands(s, 0, v, v), -EAGAIN); /* no segment yet */
	cr_assert_eq(hav_spectrum_psd(s, 0, v), -EAGAIN);
	cr_assert_eq(hav_spectrum_bands(s, 3, v, v), -EINVAL);
	cr_assert_eq(hav_spectrum_bands(s, -2, v, v), -EINVAL);
	cr_assert_eq(hav_spectrum_bands(NULL, 0, v, v), -EINVAL);
	cr_assert_eq(hav_spectrum_psd(s, 0, NULL), -EINVAL);
	cr_assert_eq(hav_spectrum_band(s, 99, v, v, v, v), -EINVAL);
	cr_assert_null(hav_spectrum_band_label(s, 99));
	hav_spectrum_execute(s, NULL, 10);
	hav_spectrum_destroy(s);
}

/* IEC 61260-1 base-10 series: fm = 1000 10^((x-30)/10), edges fm 10^(-+1/20), nominal names. */
Test(spectrum, band_table)
{
	hav_spectrum *s = make(1, 0);
	cr_assert_eq(hav_spectrum_band_count(s), 24); /* 6.3 ... 1250 Hz */
	const double nom[24] = {6.3, 8, 10, 12.5, 16, 20, 25, 31.5, 40, 50, 63, 80,
				100, 125, 160, 200, 250, 315, 400, 500, 630, 800, 1000, 1250};
	for (size_t i = 0; i < 24; i++) {
		double fm, n, lo, hi;
		cr_assert_eq(hav_spectrum_band(s, i, &fm, &n, &lo, &hi), 0);
		HAV_CHECK_DELTA(n, nom[i], 1e-12);
		HAV_CHECK_REL(fm, 1000.0 * pow(10.0, ((double)i + 8.0 - 30.0) / 10.0), 1e-12);
		HAV_CHECK_REL(hi / lo, pow(10.0, 0.1), 1e-12);
		HAV_CHECK_REL(sqrt(hi * lo), fm, 1e-12);
		char want[16];
		snprintf(want, sizeof want, "%g", nom[i]);
		cr_assert_str_eq(hav_spectrum_band_label(s, i), want);
	}
	hav_spectrum_destroy(s);
}

/* Issue 3: band energies sum to the time-domain r.m.s. within 1 % for broadband noise.
 * Noise: white Gaussian through 4th-order Butterworth 20 Hz high-pass and 600 Hz low-pass
 * (energy outside 5.6-1413 Hz below 0.05 %), 60 s, three channels at different levels. */
Test(spectrum, broadband_noise_band_sum)
{
	size_t n = (size_t)(60.0 * FS);
	float *x = malloc(3 * n * sizeof *x);
	cr_assert_not_null(x);
	const double level[3] = {1.0, 3.0, 10.0};
	double ms[3] = {0, 0, 0};
	for (int ch = 0; ch < 3; ch++) {
		uint64_t st = 11 + (uint64_t)ch;
		bq f[4] = {biquad(20.0, 1), biquad(20.0, 1), biquad(600.0, 0), biquad(600.0, 0)};
		for (size_t i = 0; i < n; i++) {
			double v = level[ch] * gauss(&st);
			for (int k = 0; k < 4; k++)
				v = bq_run(&f[k], v);
			x[3 * i + (size_t)ch] = (float)v;
			ms[ch] += (double)x[3 * i + (size_t)ch] * (double)x[3 * i + (size_t)ch];
		}
		ms[ch] /= (double)n;
	}
	hav_spectrum *s = make(3, 0);
	hav_spectrum_execute(s, x, n);
	size_t nb = hav_spectrum_band_count(s);
	double u[64], w[64], ev = 0.0;
	for (int ch = 0; ch < 3; ch++) {
		cr_assert_eq(hav_spectrum_bands(s, ch, u, w), (int)nb);
		double e = 0.0;
		for (size_t i = 0; i < nb; i++)
			e += u[i] * u[i];
		cr_log_info("channel %d: band sum %.5g, time-domain %.5g (%.3f %%)", ch, sqrt(e),
			    sqrt(ms[ch]), 100.0 * (sqrt(e / ms[ch]) - 1.0));
		HAV_CHECK_REL(sqrt(e), sqrt(ms[ch]), 0.01, "(band sum of one channel)");
		ev += ms[ch];
	}
	cr_assert_eq(hav_spectrum_bands(s, HAV_SPECTRUM_VECTOR, u, w), (int)nb);
	double e = 0.0;
	for (size_t i = 0; i < nb; i++)
		e += u[i] * u[i];
	HAV_CHECK_REL(sqrt(e), sqrt(ev), 0.01, "(vector sum)");
	hav_spectrum_destroy(s);
	free(x);
}

/* PSD scaling: white noise of variance s^2 has a one-sided PSD of 2 s^2 / fs. */
Test(spectrum, psd_level_of_white_noise)
{
	size_t n = (size_t)(20.0 * FS);
	float *x = malloc(n * sizeof *x);
	uint64_t st = 5;
	for (size_t i = 0; i < n; i++)
		x[i] = (float)(2.0 * gauss(&st));
	hav_spectrum *s = make(1, 1024);
	hav_spectrum_execute(s, x, n);
	size_t nb = hav_spectrum_bins(s);
	double *p = malloc(nb * sizeof *p), m = 0.0;
	cr_assert_eq(hav_spectrum_psd(s, 0, p), (int)nb);
	for (size_t k = 1; k + 1 < nb; k++)
		m += p[k];
	m /= (double)(nb - 2);
	HAV_CHECK_REL(m, 2.0 * 4.0 / FS, 0.02); /* 390 segments x 511 bins: ~0.3 % scatter */
	HAV_CHECK_DELTA(hav_spectrum_df(s), FS / 1024.0, 1e-12);
	free(p);
	free(x);
	hav_spectrum_destroy(s);
}

/* Issue 3: a tone at a band centre lands >= 99 % in its band, and the Wh-weighted band equals
 * the unweighted one times |Wh(fm)| (analog ISO 8041-1 definition) within 0.2 dB. */
Test(spectrum, tone_at_band_centre)
{
	hav_spectrum *s = make(1, 0);
	size_t nb = hav_spectrum_band_count(s), n = (size_t)(8.0 * FS);
	float *x = malloc(n * sizeof *x);
	for (size_t b = 0; b < nb; b++) {
		double fm;
		hav_spectrum_band(s, b, &fm, NULL, NULL, NULL);
		for (size_t i = 0; i < n; i++)
			x[i] = (float)(10.0 * sin(2.0 * M_PI * fm * (double)i / FS + 0.3));
		hav_spectrum_reset(s);
		hav_spectrum_execute(s, x, n);
		double u[64], w[64], tot = 0.0;
		cr_assert_eq(hav_spectrum_bands(s, 0, u, w), (int)nb);
		for (size_t i = 0; i < nb; i++)
			tot += u[i] * u[i];
		double frac = u[b] * u[b] / 50.0; /* tone mean square 10^2 / 2 */
		double wdb = 20.0 * log10(w[b] / (u[b] * hav_wh_analog_mag(fm)));
		cr_log_info("band %s: %.4f %% in band, weighted vs |Wh| %.4f dB",
			    hav_spectrum_band_label(s, b), 100.0 * frac, wdb);
		cr_expect_geq(frac, 0.99, "band %s: %.4f of the tone in band", hav_spectrum_band_label(s, b), frac);
		cr_expect_geq(u[b] * u[b] / tot, 0.99);
		HAV_CHECK_DELTA(wdb, 0.0, 0.2, "(weighted / unweighted vs |Wh(fm)|, dB)");
	}
	free(x);
	hav_spectrum_destroy(s);
}

Test(spectrum, block_size_invariant_and_allocation_free)
{
	size_t n = (size_t)(5.0 * FS);
	float *x = malloc(2 * n * sizeof *x);
	uint64_t st = 77;
	for (size_t i = 0; i < 2 * n; i++)
		x[i] = (float)gauss(&st);
	hav_spectrum *a = make(2, 2048), *b = make(2, 2048);
	hav_spectrum_execute(a, x, n);
	const size_t chunks[] = {251, 1, 3, 4096, 17, 1000};
	size_t off = 0;
	long before = hav_test_alloc_count();
	for (size_t k = 0; off < n; k++) {
		size_t c = chunks[k % 6] < n - off ? chunks[k % 6] : n - off;
		hav_spectrum_execute(b, x + 2 * off, c);
		off += c;
	}
	cr_assert_eq(hav_test_alloc_count(), before, "execute allocated");
	cr_assert_eq(hav_spectrum_segments(a), hav_spectrum_segments(b));
	cr_assert_eq(hav_spectrum_segments(a), (uint64_t)((n - 2048) / 1024 + 1));
	size_t nb = hav_spectrum_bins(a);
	double *pa = malloc(nb * sizeof *pa), *pb = malloc(nb * sizeof *pb);
	for (int ch = -1; ch < 2; ch++) {
		hav_spectrum_psd(a, ch, pa);
		hav_spectrum_psd(b, ch, pb);
		cr_assert_eq(memcmp(pa, pb, nb * sizeof *pa), 0, "channel %d differs", ch);
	}
	free(pa);
	free(pb);
	free(x);
	hav_spectrum_destroy(a);
	hav_spectrum_destroy(b);
}

/* Strided input: one channel of six-channel frames gives the same result as packed data. */
Test(spectrum, strided_input)
{
	size_t n = 20000;
	float *fr = calloc(6 * n, sizeof *fr), *z = malloc(n * sizeof *z);
	uint64_t st = 3;
	for (size_t i = 0; i < n; i++)
		fr[6 * i + 4] = z[i] = (float)gauss(&st);
	hav_spectrum_config c;
	hav_spectrum_config_default(&c, FS, 1);
	c.nfft = 1024;
	c.stride = 6;
	hav_spectrum *a = hav_spectrum_create(&c), *b = make(1, 1024);
	hav_spectrum_execute(a, fr + 4, n);
	hav_spectrum_execute(b, z, n);
	double ua[64], ub[64];
	hav_spectrum_bands(a, 0, ua, NULL);
	hav_spectrum_bands(b, 0, ub, NULL);
	for (size_t i = 0; i < hav_spectrum_band_count(a); i++)
		cr_assert_eq(ua[i], ub[i]);
	hav_spectrum_destroy(a);
	hav_spectrum_destroy(b);
	free(fr);
	free(z);
}

/* Exponential averaging follows a level change with the configured time constant. */
Test(spectrum, exponential_average_follows)
{
	size_t n = (size_t)(40.0 * FS);
	float *x = malloc(n * sizeof *x);
	uint64_t st = 8;
	for (size_t i = 0; i < n; i++)
		x[i] = (float)((i < n / 2 ? 1.0 : 2.0) * gauss(&st));
	hav_spectrum_config c;
	hav_spectrum_config_default(&c, FS, 1);
	c.nfft = 2048;
	c.avg_tau_s = 1.0;
	hav_spectrum *s = hav_spectrum_create(&c), *lin = make(1, 2048);
	cr_assert_not_null(s);
	hav_spectrum_execute(s, x, n);
	hav_spectrum_execute(lin, x, n);
	double u[64], ul[64];
	hav_spectrum_bands(s, 0, u, NULL);
	hav_spectrum_bands(lin, 0, ul, NULL);
	double e = 0.0, el = 0.0;
	for (size_t i = 0; i < hav_spectrum_band_count(s); i++) {
		e += u[i] * u[i];
		el += ul[i] * ul[i];
	}
	/* white noise: the 6.3-1250 Hz bands hold (1413 - 5.6) / 5000 of the power */
	double frac = (1000.0 * pow(10.0, 0.15) - 1000.0 * pow(10.0, -2.25)) / (FS / 2.0);
	HAV_CHECK_REL(e, 4.0 * frac, 0.1, "(exponential: the new level after 20 tau)");
	HAV_CHECK_REL(el, 2.5 * frac, 0.05, "(linear: the mean of both levels)");
	hav_spectrum_destroy(s);
	hav_spectrum_destroy(lin);
	free(x);
}

/* With a wisdom path: plans with FFTW_MEASURE, saves the wisdom, reuses it; same results. */
Test(spectrum, wisdom_file)
{
	char path[] = "/tmp/hav-wisdom-XXXXXX";
	int fd = mkstemp(path);
	cr_assert_geq(fd, 0);
	close(fd);
	unlink(path);
	hav_spectrum_config c;
	hav_spectrum_config_default(&c, FS, 1);
	c.nfft = 4096;
	c.wisdom_path = path;
	hav_spectrum *a = hav_spectrum_create(&c);
	cr_assert_not_null(a);
	cr_assert_eq(access(path, R_OK), 0, "wisdom not saved");
	hav_spectrum *b = hav_spectrum_create(&c); /* loads it */
	cr_assert_not_null(b);
	hav_spectrum *e = make(1, 4096);
	size_t n = 40000;
	float *x = malloc(n * sizeof *x);
	uint64_t st = 1;
	for (size_t i = 0; i < n; i++)
		x[i] = (float)gauss(&st);
	hav_spectrum_execute(a, x, n);
	hav_spectrum_execute(b, x, n);
	hav_spectrum_execute(e, x, n);
	double ua[64], ub[64], ue[64];
	hav_spectrum_bands(a, 0, ua, NULL);
	hav_spectrum_bands(b, 0, ub, NULL);
	hav_spectrum_bands(e, 0, ue, NULL);
	for (size_t i = 0; i < hav_spectrum_band_count(a); i++) {
		HAV_CHECK_REL(ua[i], ue[i], 1e-9);
		HAV_CHECK_REL(ub[i], ue[i], 1e-9);
	}
	cr_assert_eq(hav_spectrum_fftw_save(NULL), 0);
	hav_spectrum_destroy(a);
	hav_spectrum_destroy(b);
	hav_spectrum_destroy(e);
	unlink(path);
	free(x);
}

/* A non-finite sample drops its segments instead of poisoning the averages for good. */
Test(spectrum, non_finite_segment_dropped)
{
	size_t n = 20480;
	float *x = malloc(n * sizeof *x);
	uint64_t st = 4;
	for (size_t i = 0; i < n; i++)
		x[i] = (float)gauss(&st);
	x[5000] = NAN;
	hav_spectrum *s = make(1, 2048);
	hav_spectrum_execute(s, x, n);
	cr_assert_eq(hav_spectrum_skipped(s), 2); /* 5000 lies in two 50 % overlapped segments */
	cr_assert_eq(hav_spectrum_segments(s) + hav_spectrum_skipped(s), (n - 2048) / 1024 + 1);
	double u[64];
	cr_assert_eq(hav_spectrum_bands(s, 0, u, NULL), (int)hav_spectrum_band_count(s));
	for (size_t i = 0; i < hav_spectrum_band_count(s); i++)
		cr_assert(isfinite(u[i]) && u[i] > 0.0);
	free(x);
	hav_spectrum_destroy(s);
}
