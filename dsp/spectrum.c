// SPDX-License-Identifier: MIT
// Welch PSD on FFTW and one-third-octave band r.m.s. (IEC 61260-1 base 10): implementation.
#include "spectrum.h"

#include <errno.h>
#include <fftw3.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "wh_filter.h"

#define NBAND_ALL (HAV_SPECTRUM_BAND_X_MAX - HAV_SPECTRUM_BAND_X_MIN + 1)

/* IEC 61260-1:2014 Annex E, nominal mid-band frequencies of the one-third-octave series. */
static const double nominal[NBAND_ALL] = {
	1, 1.25, 1.6, 2, 2.5, 3.15, 4, 5, 6.3, 8, 10, 12.5, 16, 20, 25,
	31.5, 40, 50, 63, 80, 100, 125, 160, 200, 250, 315, 400, 500, 630, 800,
	1000, 1250, 1600, 2000, 2500, 3150, 4000, 5000, 6300, 8000, 10000, 12500, 16000, 20000};

typedef struct band {
	double fm, nom, lo, hi;
	size_t k0, k1;     /* bins k0..k1 inclusive overlap the band */
	double w0, w1;     /* overlap fraction of bin k0 and k1 (bin k covers (k -+ 1/2) df) */
	char label[16];
} band;

struct hav_spectrum {
	hav_spectrum_config c;
	size_t nfft, nbins, hop, fill;
	double df, scale, alpha;
	double *win;            /* Hann, nfft */
	float *seg;             /* channels x nfft, newest sample last */
	double *in;             /* fftw_malloc, nfft */
	fftw_complex *out;      /* fftw_malloc, nbins */
	fftw_plan plan;
	double *acc;            /* channels x nbins, sum (linear) or average (exponential) |X|^2 */
	double *wh2;            /* nbins, |Wh(f_k)|^2 */
	uint64_t segments, skipped;
	size_t nband;
	band bands[NBAND_ALL];
};

unsigned hav_spectrum_fftw_flags(const char *wisdom_path)
{
	if (!wisdom_path)
		return FFTW_ESTIMATE;
	(void)fftw_import_wisdom_from_filename(wisdom_path); /* absent on first use: fine */
	return FFTW_MEASURE;
}

int hav_spectrum_fftw_save(const char *wisdom_path)
{
	if (!wisdom_path)
		return 0;
	return fftw_export_wisdom_to_filename(wisdom_path) ? 0 : -(errno ? errno : EIO);
}

void hav_spectrum_config_default(hav_spectrum_config *c, double fs_hz, int channels)
{
	if (!c)
		return;
	memset(c, 0, sizeof *c);
	c->fs_hz = fs_hz;
	c->channels = channels;
	c->stride = channels > 0 ? (size_t)channels : 1;
	size_t n = 64;
	while (isfinite(fs_hz) && (double)n < 3.2 * fs_hz && n < ((size_t)1 << 22))
		n <<= 1;
	c->nfft = n;
	c->avg_tau_s = 0.0;
	c->band_lo_hz = 6.3;
	c->band_hi_hz = 1250.0;
	/* below ~2.8 kHz the 1250 Hz band does not fit: stop at the highest one below fs/2 */
	for (int x = 31; x > 8 && 1000.0 * pow(10.0, (x - 30) / 10.0 + 0.05) >= 0.5 * fs_hz; x--)
		c->band_hi_hz = nominal[x - 1 - HAV_SPECTRUM_BAND_X_MIN];
	c->wisdom_path = NULL;
}

static int band_x(double nominal_hz)
{
	int best = -1;
	double bd = INFINITY;
	for (int i = 0; i < NBAND_ALL; i++) {
		double d = fabs(log10(nominal[i] / nominal_hz));
		if (d < bd) {
			bd = d;
			best = i;
		}
	}
	return bd < 0.01 ? best + HAV_SPECTRUM_BAND_X_MIN : -1; /* within 2.3 %: a nominal name */
}

static void layout_band(hav_spectrum *s, band *b, int x)
{
	/* IEC 61260-1 §5.2: base-10 ratio G = 10^(3/10), fm = fr G^(x/3) with fr = 1 kHz
	 * and band number x - 30; edges fm G^(-+1/6) = fm 10^(-+1/20). */
	b->fm = 1000.0 * pow(10.0, (x - 30) / 10.0);
	b->nom = nominal[x - HAV_SPECTRUM_BAND_X_MIN];
	b->lo = b->fm * pow(10.0, -0.05);
	b->hi = b->fm * pow(10.0, 0.05);
	snprintf(b->label, sizeof b->label, "%g", b->nom);
	double kl = b->lo / s->df + 0.5, kh = b->hi / s->df + 0.5; /* bin k spans [k-1/2, k+1/2) */
	size_t k0 = (size_t)floor(kl), k1 = (size_t)floor(kh);
	if (k1 > s->nbins - 1)
		k1 = s->nbins - 1;
	b->k0 = k0;
	b->k1 = k1;
	if (k0 == k1) {
		b->w0 = b->w1 = kh - kl;
	} else {
		b->w0 = (double)(k0 + 1) - kl;
		b->w1 = kh - (double)k1;
	}
}

hav_spectrum *hav_spectrum_create(const hav_spectrum_config *c)
{
	if (!c || !isfinite(c->fs_hz) || c->fs_hz < 100.0 || c->fs_hz > 1e6 || c->channels < 1 ||
	    c->channels > HAV_SPECTRUM_MAX_CH || c->stride < (size_t)c->channels || c->nfft < 64 ||
	    c->nfft > ((size_t)1 << 22) || (c->nfft & 1) || !isfinite(c->avg_tau_s) ||
	    c->avg_tau_s < 0.0 || !isfinite(c->band_lo_hz) || !isfinite(c->band_hi_hz) ||
	    c->band_lo_hz <= 0.0 || c->band_hi_hz < c->band_lo_hz) {
		errno = EINVAL;
		return NULL;
	}
	int x0 = band_x(c->band_lo_hz), x1 = band_x(c->band_hi_hz);
	if (x0 < 0 || x1 < 0 || 1000.0 * pow(10.0, (x1 - 30) / 10.0 + 0.05) >= 0.5 * c->fs_hz) {
		errno = EINVAL;
		return NULL;
	}
	hav_spectrum *s = calloc(1, sizeof *s);
	if (!s)
		goto fail_nomem;
	s->c = *c;
	s->c.wisdom_path = NULL;
	s->nfft = c->nfft;
	s->nbins = c->nfft / 2 + 1;
	s->hop = c->nfft / 2;
	s->df = c->fs_hz / (double)c->nfft;
	size_t nch = (size_t)c->channels;
	s->win = malloc(s->nfft * sizeof *s->win);
	s->seg = calloc(nch * s->nfft, sizeof *s->seg);
	s->acc = calloc(nch * s->nbins, sizeof *s->acc);
	s->wh2 = malloc(s->nbins * sizeof *s->wh2);
	if (!s->win || !s->seg || !s->acc || !s->wh2)
		goto fail_free;
	s->in = fftw_malloc(s->nfft * sizeof *s->in);
	s->out = fftw_malloc(s->nbins * sizeof *s->out);
	if (!s->in || !s->out)
		goto fail_free;
	s->plan = fftw_plan_dft_r2c_1d((int)s->nfft, s->in, s->out,
				       hav_spectrum_fftw_flags(c->wisdom_path));
	if (!s->plan)
		goto fail_free;
	/* wisdom is a cache: failing to save it only costs the next start its planning time */
	(void)hav_spectrum_fftw_save(c->wisdom_path);
	double w2 = 0.0;
	for (size_t i = 0; i < s->nfft; i++) {
		/* periodic Hann: exact 50 % overlap-add to a constant (Welch 1967) */
		s->win[i] = 0.5 - 0.5 * cos(2.0 * M_PI * (double)i / (double)s->nfft);
		w2 += s->win[i] * s->win[i];
	}
	s->scale = 1.0 / (c->fs_hz * w2);
	s->alpha = c->avg_tau_s > 0.0 ? (double)s->hop / (c->avg_tau_s * c->fs_hz) : 0.0;
	if (s->alpha > 1.0)
		s->alpha = 1.0;
	for (size_t k = 0; k < s->nbins; k++) {
		double m = hav_wh_analog_mag((double)k * s->df);
		s->wh2[k] = m * m;
	}
	s->nband = (size_t)(x1 - x0 + 1);
	for (int x = x0; x <= x1; x++)
		layout_band(s, &s->bands[x - x0], x);
	hav_spectrum_reset(s);
	return s;

fail_free:
	hav_spectrum_destroy(s);
fail_nomem:
	errno = ENOMEM;
	return NULL;
}

void hav_spectrum_reset(hav_spectrum *s)
{
	if (!s)
		return;
	s->fill = 0;
	s->segments = 0;
	s->skipped = 0;
	memset(s->seg, 0, (size_t)s->c.channels * s->nfft * sizeof *s->seg);
	memset(s->acc, 0, (size_t)s->c.channels * s->nbins * sizeof *s->acc);
}

static void segment(hav_spectrum *s)
{
	size_t nch = (size_t)s->c.channels;
	/* one non-finite sample would poison the averages for good: drop the segment */
	for (size_t ch = 0; ch < nch; ch++) {
		const float *x = s->seg + ch * s->nfft;
		float sum = 0.0f;
		for (size_t i = 0; i < s->nfft; i++)
			sum += 0.0f * x[i];
		if (sum != 0.0f) {
			s->skipped++;
			return;
		}
	}
	s->segments++;
	double a = s->alpha;
	if (a > 0.0 && 1.0 / (double)s->segments > a)
		a = 1.0 / (double)s->segments; /* start-up: plain mean until tau is reached */
	for (size_t ch = 0; ch < nch; ch++) {
		const float *x = s->seg + ch * s->nfft;
		for (size_t i = 0; i < s->nfft; i++)
			s->in[i] = s->win[i] * (double)x[i];
		fftw_execute(s->plan);
		double *acc = s->acc + ch * s->nbins;
		for (size_t k = 0; k < s->nbins; k++) {
			double p = s->out[k][0] * s->out[k][0] + s->out[k][1] * s->out[k][1];
			if (a > 0.0)
				acc[k] += a * (p - acc[k]);
			else
				acc[k] += p;
		}
	}
}

void hav_spectrum_execute(hav_spectrum *s, const float *in, size_t n)
{
	if (!s || !in)
		return;
	size_t nch = (size_t)s->c.channels, stride = s->c.stride;
	while (n > 0) {
		size_t take = s->nfft - s->fill;
		if (take > n)
			take = n;
		for (size_t ch = 0; ch < nch; ch++) {
			float *dst = s->seg + ch * s->nfft + s->fill;
			const float *src = in + ch;
			for (size_t i = 0; i < take; i++)
				dst[i] = src[i * stride];
		}
		s->fill += take;
		in += take * stride;
		n -= take;
		if (s->fill == s->nfft) {
			segment(s);
			for (size_t ch = 0; ch < nch; ch++)
				memmove(s->seg + ch * s->nfft, s->seg + ch * s->nfft + s->hop,
					(s->nfft - s->hop) * sizeof *s->seg);
			s->fill = s->nfft - s->hop;
		}
	}
}

uint64_t hav_spectrum_segments(const hav_spectrum *s) { return s ? s->segments : 0; }
uint64_t hav_spectrum_skipped(const hav_spectrum *s) { return s ? s->skipped : 0; }
size_t hav_spectrum_bins(const hav_spectrum *s) { return s ? s->nbins : 0; }
double hav_spectrum_df(const hav_spectrum *s) { return s ? s->df : NAN; }
size_t hav_spectrum_band_count(const hav_spectrum *s) { return s ? s->nband : 0; }

/* One-sided PSD of bin k from the accumulated |X|^2 of channel ch. */
static double psd_bin(const hav_spectrum *s, size_t ch, size_t k)
{
	double norm = s->alpha > 0.0 ? 1.0 : 1.0 / (double)s->segments;
	double two = (k == 0 || (k == s->nbins - 1)) ? 1.0 : 2.0;
	return two * s->scale * norm * s->acc[ch * s->nbins + k];
}

int hav_spectrum_psd(const hav_spectrum *s, int ch, double *out)
{
	if (!s || !out || ch < HAV_SPECTRUM_VECTOR || ch >= s->c.channels)
		return -EINVAL;
	if (s->segments == 0)
		return -EAGAIN;
	size_t c0 = ch < 0 ? 0 : (size_t)ch, c1 = ch < 0 ? (size_t)s->c.channels : c0 + 1;
	for (size_t k = 0; k < s->nbins; k++) {
		double v = 0.0;
		for (size_t c = c0; c < c1; c++)
			v += psd_bin(s, c, k);
		out[k] = v;
	}
	return (int)s->nbins;
}

int hav_spectrum_band(const hav_spectrum *s, size_t i, double *fm_hz, double *nominal_hz,
		      double *f_lo_hz, double *f_hi_hz)
{
	if (!s || i >= s->nband)
		return -EINVAL;
	const band *b = &s->bands[i];
	if (fm_hz)
		*fm_hz = b->fm;
	if (nominal_hz)
		*nominal_hz = b->nom;
	if (f_lo_hz)
		*f_lo_hz = b->lo;
	if (f_hi_hz)
		*f_hi_hz = b->hi;
	return 0;
}

const char *hav_spectrum_band_label(const hav_spectrum *s, size_t i)
{
	return s && i < s->nband ? s->bands[i].label : NULL;
}

int hav_spectrum_bands(const hav_spectrum *s, int ch, double *unweighted, double *weighted)
{
	if (!s || ch < HAV_SPECTRUM_VECTOR || ch >= s->c.channels)
		return -EINVAL;
	if (s->segments == 0)
		return -EAGAIN;
	size_t c0 = ch < 0 ? 0 : (size_t)ch, c1 = ch < 0 ? (size_t)s->c.channels : c0 + 1;
	for (size_t i = 0; i < s->nband; i++) {
		const band *b = &s->bands[i];
		double eu = 0.0, ew = 0.0;
		for (size_t k = b->k0; k <= b->k1 && k < s->nbins; k++) {
			double f = k == b->k0 ? b->w0 : k == b->k1 ? b->w1 : 1.0, p = 0.0;
			for (size_t c = c0; c < c1; c++)
				p += psd_bin(s, c, k);
			eu += f * p;
			ew += f * p * s->wh2[k];
		}
		if (unweighted)
			unweighted[i] = sqrt(eu * s->df);
		if (weighted)
			weighted[i] = sqrt(ew * s->df);
	}
	return (int)s->nband;
}

void hav_spectrum_destroy(hav_spectrum *s)
{
	if (!s)
		return;
	if (s->plan)
		fftw_destroy_plan(s->plan);
	fftw_free(s->in);
	fftw_free(s->out);
	free(s->win);
	free(s->seg);
	free(s->acc);
	free(s->wh2);
	free(s);
}
