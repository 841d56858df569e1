// SPDX-License-Identifier: MIT
// Operating-frequency tracker (PHYSICS.md §5): implementation.
#include "tracker.h"

#include <errno.h>
#include <fftw3.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "spectrum.h"

#define FLOOR_IN 3             /* the floor of bin k is read from bins k +- 3 .. k +- 10, */
#define FLOOR_OUT 10           /* outside the Hann main lobe (+-2 bins) of a line at k */
#define FLOOR_GEO 0.883        /* E[sqrt(X Y)] / sqrt(E[X] E[Y]) for the two side statistics
                                  (2nd smallest of 8 exponential bins each; Monte Carlo) */
#define LEAK_DB (-30.0)        /* a sub-multiple peak must be within 30 dB of the strongest
                                  harmonic: Hann sidelobes 2.7 bins away are below -36 dB */
#define SIDE_DB (-45.0)        /* any significant harmonic must be within 45 dB of the
                                  strongest: Hann sidelobes 5.4 bins (the nearest a harmonic
                                  position gets to another line for f0 >= 25 Hz at 256 ms,
                                  with the +-1 bin search) from a line are below -54 dB, so
                                  in a clean signal leakage is not taken for a line */

struct hav_tracker {
	hav_tracker_config c;
	size_t L, hop, nb, kmax;
	double df, thr, leak, side;
	float *ring;
	size_t wpos;
	uint64_t total;         /* samples seen */
	double *win;
	double *in;             /* fftw_malloc, L */
	fftw_complex *out;      /* fftw_malloc, nb */
	fftw_plan plan;
	double *P, *fl;         /* power (kmax + 11 bins) and local floor (kmax + 2) */
	double f_prev;          /* last valid estimate, NaN: none */
	double pend_f;
	int pend_n;
	uint64_t index;
	hav_tracker_estimate last;
};

void hav_tracker_config_default(hav_tracker_config *c, double fs_hz)
{
	if (!c)
		return;
	memset(c, 0, sizeof *c);
	c->fs_hz = fs_hz;
	c->stride = 1;
	c->window_s = 0.256;
	c->hop_s = 0.025;
	c->f_min_hz = 20.0;
	c->f_max_hz = 70.0;
	c->n_harm = 6;
	c->snr_min_db = 12.0;
	c->gate = 0.15;
	c->confirm = 3;
	c->wisdom_path = NULL;
}

static size_t fft_friendly(size_t n)
{
	for (; n > 2; n--) {
		size_t m = n;
		if (m & 1)
			continue;
		while (m % 2 == 0)
			m /= 2;
		while (m % 3 == 0)
			m /= 3;
		while (m % 5 == 0)
			m /= 5;
		if (m == 1)
			return n;
	}
	return n;
}

static int fin(double v, double lo, double hi) { return isfinite(v) && v >= lo && v <= hi; }

hav_tracker *hav_tracker_create(const hav_tracker_config *c)
{
	if (!c || !fin(c->fs_hz, 500.0, 1e6) || c->stride < 1 || !fin(c->window_s, 0.05, 2.0) ||
	    c->n_harm < 2 || c->n_harm > 16 || !fin(c->snr_min_db, 3.0, 60.0) ||
	    !fin(c->gate, 0.01, 1.0) || c->confirm < 1 || c->confirm > 20 ||
	    !fin(c->hop_s, 1.0 / c->fs_hz, c->window_s) ||
	    !fin(c->f_min_hz, 3.0 / c->window_s, c->fs_hz) ||
	    !fin(c->f_max_hz, c->f_min_hz, c->fs_hz / (2.0 * (c->n_harm + 1)))) {
		errno = EINVAL;
		return NULL;
	}
	hav_tracker *t = calloc(1, sizeof *t);
	if (!t)
		goto nomem;
	t->c = *c;
	t->c.wisdom_path = NULL;
	t->L = fft_friendly((size_t)floor(c->window_s * c->fs_hz));
	t->hop = (size_t)lround(c->hop_s * c->fs_hz);
	if (t->hop < 1)
		t->hop = 1;
	t->nb = t->L / 2 + 1;
	t->df = c->fs_hz / (double)t->L;
	t->kmax = (size_t)ceil((c->n_harm * c->f_max_hz) / t->df) + 3;
	if (t->kmax + FLOOR_OUT + 1 > t->nb) {
		free(t);
		errno = EINVAL;
		return NULL;
	}
	t->thr = pow(10.0, c->snr_min_db / 10.0);
	t->leak = pow(10.0, LEAK_DB / 10.0);
	t->side = pow(10.0, SIDE_DB / 10.0);
	t->ring = calloc(t->L, sizeof *t->ring);
	t->win = malloc(t->L * sizeof *t->win);
	t->P = calloc(t->kmax + FLOOR_OUT + 1, sizeof *t->P);
	t->fl = calloc(t->kmax + 2, sizeof *t->fl);
	if (!t->ring || !t->win || !t->P || !t->fl)
		goto fail;
	t->in = fftw_malloc(t->L * sizeof *t->in);
	t->out = fftw_malloc(t->nb * sizeof *t->out);
	if (!t->in || !t->out)
		goto fail;
	t->plan = fftw_plan_dft_r2c_1d((int)t->L, t->in, t->out,
				       hav_spectrum_fftw_flags(c->wisdom_path));
	if (!t->plan)
		goto fail;
	/* wisdom is a cache: failing to save it only costs the next start its planning time */
	(void)hav_spectrum_fftw_save(c->wisdom_path);
	/* periodic Hann: the form for which the Jacobsen correction below is exact */
	for (size_t i = 0; i < t->L; i++)
		t->win[i] = 0.5 - 0.5 * cos(2.0 * M_PI * (double)i / (double)t->L);
	hav_tracker_reset(t);
	return t;
fail:
	hav_tracker_destroy(t);
nomem:
	errno = ENOMEM;
	return NULL;
}

void hav_tracker_reset(hav_tracker *t)
{
	if (!t)
		return;
	memset(t->ring, 0, t->L * sizeof *t->ring);
	t->wpos = 0;
	t->total = 0;
	t->f_prev = NAN;
	t->pend_f = NAN;
	t->pend_n = 0;
	t->index = 0;
	memset(&t->last, 0, sizeof t->last);
	t->last.f_hz = NAN;
	t->last.snr_db = -INFINITY;
}

/* Order statistic of bins j0..j1 scaled to a mean: rank 2 from six bins up, else the minimum;
 * E[X_(r)] = mean * sum_{i<r} 1/(n - i) for exponential bins. 0 when the range is empty. */
static double side_floor(const double *P, size_t j0, size_t j1)
{
	if (j1 < j0)
		return 0.0;
	double m1 = INFINITY, m2 = INFINITY;
	size_t n = j1 - j0 + 1;
	for (size_t j = j0; j <= j1; j++) {
		if (P[j] < m1) {
			m2 = m1;
			m1 = P[j];
		} else if (P[j] < m2) {
			m2 = P[j];
		}
	}
	if (n >= 6)
		return m2 / (1.0 / (double)n + 1.0 / (double)(n - 1));
	return m1 * (double)n;
}

/* Local noise floor (mean power) per bin: the geometric mean of a low order statistic on each
 * side of the main lobe, so a sloping (e.g. red) noise floor is met at its level at k, and
 * neighbouring harmonics 6 bins away do not lift it. */
static void local_floor(hav_tracker *t)
{
	for (size_t k = 1; k <= t->kmax; k++) {
		double l = k > FLOOR_IN + 1 ? side_floor(t->P, k > FLOOR_OUT + 1 ? k - FLOOR_OUT : 2,
							 k - FLOOR_IN)
					    : 0.0;
		double r = side_floor(t->P, k + FLOOR_IN, k + FLOOR_OUT);
		double f = l > 0.0 ? sqrt(l * r) / FLOOR_GEO : r;
		t->fl[k] = f > 1e-300 ? f : 1e-300;
	}
}

/* The stronger of the two bins bracketing frequency f_hz (2..kmax-1); 0 if out of range. A
 * candidate within a quarter bin of a line at every harmonic (the search grid guarantees it)
 * brackets the line's peak bin; a wrong candidate only reaches its main-lobe skirt. */
static size_t peak_near(const hav_tracker *t, double f_hz)
{
	double pos = f_hz / t->df;
	if (!(pos >= 2.0) || pos + 2.0 > (double)t->kmax)
		return 0;
	size_t k = (size_t)pos;
	return t->P[k + 1] > t->P[k] ? k + 1 : k;
}

/* Power SNR over the local floor above the significance level, and not mere leakage of the
 * strongest harmonic p_ref of the candidate. */
static int significant(const hav_tracker *t, size_t k, double p_ref)
{
	return k && t->P[k] >= t->thr * t->fl[k] && t->P[k] >= t->side * p_ref;
}

/* A real spectral line at k: significant, a local maximum, and not Hann leakage of a line
 * far stronger (p_ref: strongest harmonic of the candidate). */
static int is_line(const hav_tracker *t, size_t k, double p_ref)
{
	return significant(t, k, p_ref) && t->P[k] >= t->P[k - 1] && t->P[k] >= t->P[k + 1] &&
	       t->P[k] >= t->leak * p_ref;
}

static double score(const hav_tracker *t, double f)
{
	double s = 0.0;
	for (int h = 1; h <= t->c.n_harm; h++) {
		size_t k = peak_near(t, h * f);
		if (!k)
			break;
		double v = sqrt(t->P[k]) - sqrt(2.0 * t->fl[k]);
		if (v > 0.0)
			s += v;
	}
	return s;
}

static double strongest(const hav_tracker *t, double f)
{
	double p = 0.0;
	for (int h = 1; h <= t->c.n_harm; h++) {
		size_t k = peak_near(t, h * f);
		if (k && t->P[k] > p)
			p = t->P[k];
	}
	return p;
}

/* Octave-error correction of the harmonic-sum winner f. */
static double octave_fix(const hav_tracker *t, double f)
{
	for (int iter = 0; iter < 4; iter++) {
		double pref = strongest(t, f);
		int changed = 0;
		for (int m = 2; m <= 3 && !changed; m++) {
			if (m * f > t->c.f_max_hz * 1.02)
				continue;
			int non = 0, mult = 0;
			for (int h = 1; h <= t->c.n_harm; h++) {
				size_t k = peak_near(t, h * f);
				if (!k)
					break;
				if (h % m)
					non += is_line(t, k, pref);
				else
					mult += is_line(t, k, pref);
			}
			if (non == 0 && mult > 0) {
				f *= m;
				changed = 1;
			}
		}
		if (!changed && f / 2.0 >= t->c.f_min_hz * 0.98) {
			int half = 0;
			for (int j = 1; 2 * j - 1 <= t->c.n_harm; j++) {
				long kc = lround((2 * j - 1) * 0.5 * f / t->df);
				if (kc < 2 || (size_t)kc + 1 > t->kmax)
					break;
				half += is_line(t, (size_t)kc, pref);
			}
			if (half >= 2) {
				f /= 2.0;
				changed = 1;
			}
		}
		if (!changed)
			break;
	}
	return f;
}

/* Weighted mean of the Hann-Jacobsen interpolated harmonics of f; 0 when none. */
static double refine(const hav_tracker *t, double f, int *nsig, double *snr_max)
{
	double sw = 0.0, swf = 0.0, pref = strongest(t, f);
	*nsig = 0;
	*snr_max = 0.0;
	for (int h = 1; h <= t->c.n_harm; h++) {
		size_t k = peak_near(t, h * f);
		if (!k)
			break;
		if (!significant(t, k, pref))
			continue;
		double snr = t->P[k] / t->fl[k];
		(*nsig)++;
		if (snr > *snr_max)
			*snr_max = snr;
		if (t->P[k] < t->P[k - 1] || t->P[k] < t->P[k + 1])
			continue;
		const double *xm = t->out[k - 1], *x0 = t->out[k], *xp = t->out[k + 1];
		/* PHYSICS.md §5: delta = -2 Re{(X[k+1] - X[k-1]) / (2X[k] - X[k-1] - X[k+1])} */
		double nr = xp[0] - xm[0], ni = xp[1] - xm[1];
		double dr = 2.0 * x0[0] - xm[0] - xp[0], di = 2.0 * x0[1] - xm[1] - xp[1];
		double den = dr * dr + di * di;
		if (!(den > 0.0))
			continue;
		double delta = -2.0 * (nr * dr + ni * di) / den;
		if (!(fabs(delta) <= 0.75))
			continue;
		double fh = ((double)k + delta) * t->df / h;
		double w = (double)(h * h) * snr;
		sw += w;
		swf += w * fh;
	}
	return sw > 0.0 ? swf / sw : 0.0;
}

static void update(hav_tracker *t)
{
	size_t L = t->L;
	double mean = 0.0;
	for (size_t i = 0; i < L; i++)
		mean += t->ring[i];
	mean /= (double)L;
	if (!isfinite(mean)) { /* a non-finite sample in the window: no estimate, no guess */
		hav_tracker_estimate e;
		memset(&e, 0, sizeof e);
		e.index = t->index++;
		e.t_s = (double)t->total / t->c.fs_hz;
		e.t_center_s = e.t_s - 0.5 * (double)L / t->c.fs_hz;
		e.f_hz = NAN;
		e.snr_db = -INFINITY;
		t->pend_f = NAN;
		t->pend_n = 0;
		t->last = e;
		return;
	}
	size_t j = t->wpos;
	for (size_t i = 0; i < L; i++) {
		t->in[i] = t->win[i] * ((double)t->ring[j] - mean);
		if (++j == L)
			j = 0;
	}
	fftw_execute(t->plan);
	for (size_t k = 0; k <= t->kmax + FLOOR_OUT; k++)
		t->P[k] = t->out[k][0] * t->out[k][0] + t->out[k][1] * t->out[k][1];
	local_floor(t);

	double best = 0.0, fb = 0.0, step = t->df / (2.0 * t->c.n_harm);
	for (double f = t->c.f_min_hz; f <= t->c.f_max_hz + 1e-9; f += step) {
		double s = score(t, f);
		if (s > best) {
			best = s;
			fb = f;
		}
	}
	hav_tracker_estimate e;
	memset(&e, 0, sizeof e);
	e.index = t->index++;
	e.t_s = (double)t->total / t->c.fs_hz;
	e.t_center_s = e.t_s - 0.5 * (double)L / t->c.fs_hz;
	e.f_hz = NAN;
	e.snr_db = -INFINITY;
	double fe = 0.0, snr = 0.0;
	int nsig = 0;
	int local = 0;
	if (best > 0.0 && isfinite(t->f_prev)) {
		/* continuity: stay with the family of the last valid value while it still explains
		 * at least half the harmonic sum (a window with a weak odd harmonic must not flip the
		 * lock to 2 f0) */
		double lb = 0.0, fl = 0.0, lo = t->f_prev * (1.0 - t->c.gate);
		double hi = t->f_prev * (1.0 + t->c.gate);
		lo = lo < t->c.f_min_hz ? t->c.f_min_hz : lo;
		hi = hi > t->c.f_max_hz ? t->c.f_max_hz : hi;
		for (double f = lo; f <= hi + 1e-9; f += step) {
			double s = score(t, f);
			if (s > lb) {
				lb = s;
				fl = f;
			}
		}
		if (lb >= 0.5 * best) {
			fb = fl;
			local = 1;
		}
	}
	if (best > 0.0) {
		if (!local)
			fb = octave_fix(t, fb);
		fe = refine(t, fb, &nsig, &snr);
		if (fe > 0.0) /* second pass: harmonic bins located from the interpolated value */
			fe = refine(t, fe, &nsig, &snr);
		if (snr > 0.0)
			e.snr_db = 10.0 * log10(snr);
	}
	e.n_harm = nsig;
	/* acquisition needs two significant harmonics; continuing a lock, one line 12 dB above
	 * the significance level in the family of the last value is enough (a strong harmonic
	 * lifts the floor around its weak neighbours) */
	int enough = nsig >= 2 || (local && nsig == 1 && snr >= t->thr * 15.85);
	int detected = enough && fe >= 0.95 * t->c.f_min_hz && fe <= 1.05 * t->c.f_max_hz;
	if (detected) {
		if (isfinite(t->f_prev) && fabs(fe - t->f_prev) <= t->c.gate * t->f_prev) {
			e.valid = 1;
		} else {
			/* jump or fresh lock: hold invalid until `confirm` updates agree */
			if (isfinite(t->pend_f) && fabs(fe - t->pend_f) <= t->c.gate * t->pend_f)
				t->pend_n++;
			else
				t->pend_n = 1;
			t->pend_f = fe;
			if (t->pend_n >= t->c.confirm)
				e.valid = 1;
		}
	}
	if (e.valid) {
		e.f_hz = fe;
		t->f_prev = fe;
		t->pend_f = NAN;
		t->pend_n = 0;
	} else if (!detected) {
		t->pend_f = NAN;
		t->pend_n = 0;
	}
	t->last = e;
}

size_t hav_tracker_execute(hav_tracker *t, const float *in, size_t n, hav_tracker_estimate *out,
			   size_t max_out)
{
	if (!t || !in)
		return 0;
	size_t written = 0, stride = t->c.stride;
	for (size_t i = 0; i < n; i++) {
		t->ring[t->wpos] = in[i * stride];
		if (++t->wpos == t->L)
			t->wpos = 0;
		t->total++;
		if (t->total >= t->L && (t->total - t->L) % t->hop == 0) {
			update(t);
			if (out && written < max_out)
				out[written++] = t->last;
		}
	}
	return written;
}

int hav_tracker_last(const hav_tracker *t, hav_tracker_estimate *e)
{
	if (!t || !e)
		return -EINVAL;
	*e = t->last;
	return 0;
}

size_t hav_tracker_window(const hav_tracker *t) { return t ? t->L : 0; }
size_t hav_tracker_hop(const hav_tracker *t) { return t ? t->hop : 0; }

void hav_tracker_destroy(hav_tracker *t)
{
	if (!t)
		return;
	if (t->plan)
		fftw_destroy_plan(t->plan);
	fftw_free(t->in);
	fftw_free(t->out);
	free(t->ring);
	free(t->win);
	free(t->P);
	free(t->fl);
	free(t);
}
