// SPDX-License-Identifier: MIT
// Signal validity per span: implausible (non-finite or beyond HAV_VALIDITY_ABS_MAX), overload,
// clipping, underload, DC shift (ISO 5349-2 §6).
//
// DC shift (PHYSICS.md §2): a piezo accelerometer hit by percussive shocks can jump to a
// baseline offset that decays over seconds. Two signs of it, both on the unweighted signal:
// (1) the baseline (10 ms means, low-passed, tau 0.3 s) leaves +-1.5 g, which no orientation
// change can do (gravity moves any one axis by at most 1 g from zero); (2) the energy below
// 5 Hz (sub-block means band-passed 0.3-5 Hz) exceeds both 1 g r.m.s. and twice the broadband
// vibration r.m.s. A 1 g orientation step meets neither: its baseline stays within 1 g and its
// band-passed step response peaks below 1 g r.m.s.
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "validity.h"

#define MAX_CH        8
#define G             9.80665
#define DC_LIMIT      (1.5 * G)   /* baseline no orientation change reaches, m/s^2 */
#define LF_FLOOR      (1.0 * G)   /* LF r.m.s. floor for the energy criterion, m/s^2 */
#define LF_RATIO      2.0         /* "far above" the broadband vibration */
#define SUB_HZ        100.0       /* sub-block rate of the DC analysis */
#define PRIME_S       0.1         /* data the DC baseline starts from, s (3 cycles at 33 Hz) */
#define UNDER_DB      80.0        /* underload: AC peak this far below full scale */
#define CLIP_FRACTION 0.99        /* a plateau at the channel's extreme: the rail */
#define CLIP_QUANTA   16.0        /* ... and this many quantisation steps up */
#define GUARD_S       0.2         /* Wh settles (Hh at 6.3 Hz, Q 0.71: 1 % in ~0.17 s) */

static const char *const flag_names[HAV_FLAG_COUNT] = {
	"nonfinite", "overload", "clipping", "underload", "dc_shift", "settling",
};

const char *hav_validity_flag_name(int bit)
{
	return bit >= 0 && bit < HAV_FLAG_COUNT ? flag_names[bit] : "?";
}

struct chan {
	float last;           /* last finite value */
	float peak;           /* max |x| so far */
	float run_val;        /* value of the current plateau */
	long run_len;
	double sub_sum;       /* current 10 ms sub-block */
	long sub_n;
	double base;          /* baseline (LP of sub-block means) */
	double lp5a, lp5b;    /* 2-pole LP at 5 Hz of sub-block means */
	double lp03;          /* 1-pole LP at 0.3 Hz */
	double lf_ms;         /* mean square of the 0.3-5 Hz band */
	double ac_ms;         /* mean square of the broadband vibration, per span */
	double prime_sum, prime_sum2; /* the data before the baseline starts (PRIME_S) */
	long prime_n;
	int primed;           /* baseline started */
	int judged;           /* DC shift judged from the span after that on */
	unsigned flags;       /* the last span's faults of this channel (0 when not active) */
};

struct hav_validity {
	double fs;
	int nch;
	double range;
	long sub_len;
	long prime_len;       /* PRIME_S of samples */
	long clip_run, clip_long;
	long guard_len, guard_left;
	double a_base, a_lp5, a_lp03, a_lf, a_ac_per_s;
	struct chan ch[MAX_CH];
};

hav_validity *hav_validity_create(double fs_hz, int nch, double range)
{
	hav_validity *v;
	double sub_fs;

	if (!isfinite(fs_hz) || fs_hz < 200 || nch < 1 || nch > MAX_CH || !isfinite(range) ||
	    range < 0) {
		errno = EINVAL;
		return NULL;
	}
	v = calloc(1, sizeof *v);
	if (!v) {
		errno = ENOMEM;
		return NULL;
	}
	v->fs = fs_hz;
	v->nch = nch;
	v->range = range;
	v->sub_len = lround(fs_hz / SUB_HZ);
	v->prime_len = lround(fs_hz * PRIME_S);
	sub_fs = fs_hz / (double)v->sub_len;
	/* Plateaus: 3 equal samples (0.3 ms above 10 kHz) suffice where the data are fine-grained
	 * (float), since a continuous signal never repeats exactly; coarse (integer) data must
	 * stay 0.5 ms on one value, since a 33 Hz crest 4000 counts tall holds one 16-bit value
	 * for about 2/(w T sqrt(A/q)) = 3 samples at 10 kHz. */
	v->clip_run = lround(fmax(3.0, 3e-4 * fs_hz));
	v->clip_long = lround(fmax(5.0, 5e-4 * fs_hz));
	v->guard_len = lround(GUARD_S * fs_hz);
	v->a_base = -expm1(-1.0 / (0.3 * sub_fs));
	v->a_lp5 = -expm1(-2 * M_PI * 5.0 / sub_fs);
	v->a_lp03 = -expm1(-2 * M_PI * 0.3 / sub_fs);
	v->a_lf = -expm1(-1.0 / (0.5 * sub_fs));
	v->a_ac_per_s = 1.0 / 0.5; /* span-wise averaging, tau 0.5 s */
	hav_validity_reset(v);
	return v;
}

void hav_validity_reset(hav_validity *v)
{
	if (!v)
		return;
	memset(v->ch, 0, sizeof v->ch);
	v->guard_left = 0;
}

static void sub_block_done(hav_validity *v, struct chan *c)
{
	double m = c->sub_sum / (double)c->sub_n;
	c->base += v->a_base * (m - c->base);
	c->lp5a += v->a_lp5 * (m - c->lp5a);
	c->lp5b += v->a_lp5 * (c->lp5a - c->lp5b);
	c->lp03 += v->a_lp03 * (m - c->lp03);
	double band = c->lp5b - c->lp03;
	c->lf_ms += v->a_lf * (band * band - c->lf_ms);
	c->sub_sum = 0;
	c->sub_n = 0;
}

/* What one span says about one channel. */
struct stats {
	double sum, sum2;
	float lo, hi, amax;
	float plat, plat_long;    /* largest |x| held for clip_run / clip_long samples or more */
	unsigned f;
};

/* Generic path: one channel of any frame layout. Two passes: compares only (sanitise
 * non-finite samples, plateaus), then arithmetic in 10 ms sub-blocks with four independent
 * accumulators so that no add or min/max chain limits it. */
static void scan_channel(hav_validity *v, struct chan *c, float *col, size_t st, size_t n,
			 struct stats *o)
{
	float last = c->last, run_val = c->run_val, plat = 0, plat_long = 0;
	float lo = INFINITY, hi = -INFINITY, amax = 0;
	long run_len = c->run_len;
	const long clip_run = v->clip_run, clip_long = v->clip_long;
	double sum = 0, sum2 = 0;

	o->f = 0;
	for (size_t i = 0; i < n; i++) {
		float x = col[i * st];
		if (!(fabsf(x) <= HAV_VALIDITY_ABS_MAX)) {
			o->f |= HAV_FLAG_NONFINITE;
			col[i * st] = x = last;
		}
		last = x;
		if (x == run_val) {
			if (++run_len >= clip_run && fabsf(x) > plat)
				plat = fabsf(x);
			if (run_len >= clip_long && fabsf(x) > plat_long)
				plat_long = fabsf(x);
		} else {
			run_val = x;
			run_len = 1;
		}
	}
	c->last = last;
	c->run_val = run_val;
	c->run_len = run_len;
	for (size_t i = 0; i < n;) {
		size_t m = (size_t)(v->sub_len - c->sub_n);
		double s4[4] = { 0, 0, 0, 0 }, q4[4] = { 0, 0, 0, 0 }, ssum;
		float lo4[4] = { lo, lo, lo, lo }, hi4[4] = { hi, hi, hi, hi };
		float am4[4] = { amax, amax, amax, amax };
		if (m > n - i)
			m = n - i;
		size_t e = i + m, j;
		for (; i + 4 <= e; i += 4)
			for (j = 0; j < 4; j++) {
				float x = col[(i + j) * st], ax = fabsf(x);
				s4[j] += x;
				q4[j] += (double)x * x;
				lo4[j] = x < lo4[j] ? x : lo4[j];
				hi4[j] = x > hi4[j] ? x : hi4[j];
				am4[j] = ax > am4[j] ? ax : am4[j];
			}
		for (; i < e; i++) {
			float x = col[i * st], ax = fabsf(x);
			s4[0] += x;
			q4[0] += (double)x * x;
			lo4[0] = x < lo4[0] ? x : lo4[0];
			hi4[0] = x > hi4[0] ? x : hi4[0];
			am4[0] = ax > am4[0] ? ax : am4[0];
		}
		ssum = (s4[0] + s4[1]) + (s4[2] + s4[3]);
		sum2 += (q4[0] + q4[1]) + (q4[2] + q4[3]);
		for (j = 0; j < 4; j++) {
			lo = lo4[j] < lo ? lo4[j] : lo;
			hi = hi4[j] > hi ? hi4[j] : hi;
			amax = am4[j] > amax ? am4[j] : amax;
		}
		sum += ssum;
		c->sub_sum += ssum;
		c->sub_n += (long)m;
		if (c->sub_n == v->sub_len)
			sub_block_done(v, c);
	}
	o->sum = sum;
	o->sum2 = sum2;
	o->lo = lo;
	o->hi = hi;
	o->amax = amax;
	o->plat = plat;
	o->plat_long = plat_long;
}

/* Fast path of the pipeline's case: channels 0..2 (the handle's x, y, z) in the lanes of one
 * vector, one pass. Float accumulators over a 10 ms sub-block (<= 500 samples at 50 kHz) are
 * ample for thresholds this coarse; the sub-block sums are added in double. |x| is kept as
 * integer bits, whose order is the float order and puts inf and NaN above every finite value:
 * a span with an implausible sample (above HAV_VALIDITY_ABS_MAX) restores the channels' state
 * and returns -1 for the generic path, which sanitises. Returns 0 when it did the work. */
typedef float vf4 __attribute__((vector_size(16)));
typedef int vi4 __attribute__((vector_size(16)));

static vf4 vsel(vi4 m, vf4 a, vf4 b)
{
	return (vf4)((m & (vi4)a) | (~m & (vi4)b));
}

static int scan3(hav_validity *v, float *frames, size_t st, size_t n, struct stats o[3])
{
	const vi4 absmask = { 0x7fffffff, 0x7fffffff, 0x7fffffff, 0x7fffffff };
	const float lim = HAV_VALIDITY_ABS_MAX;
	int lim_bits;
	const vi4 clip = { (int)v->clip_run, (int)v->clip_run, (int)v->clip_run, 0x7fffffff };
	const vi4 clipl = { (int)v->clip_long, (int)v->clip_long, (int)v->clip_long, 0x7fffffff };
	const vi4 one = { 1, 1, 1, 1 };
	struct chan *c = v->ch;
	vf4 x;

	struct chan saved[3];
	memcpy(&lim_bits, &lim, sizeof lim_bits);
	memcpy(saved, c, sizeof saved);
	vf4 runv = { c[0].run_val, c[1].run_val, c[2].run_val, 0 };
	vi4 runl = { (int)c[0].run_len, (int)c[1].run_len, (int)c[2].run_len, 0 };
	vf4 plat = { 0, 0, 0, 0 }, platl = plat;
	vi4 am = { 0, 0, 0, 0 };
	vf4 lo = { INFINITY, INFINITY, INFINITY, INFINITY }, hi = -lo;
	double sum[3] = { 0, 0, 0 }, sum2[3] = { 0, 0, 0 };

	for (size_t i = 0; i < n;) {
		size_t m = (size_t)(v->sub_len - c[0].sub_n);
		vf4 s = { 0, 0, 0, 0 }, q = s;
		if (m > n - i)
			m = n - i;
		for (size_t e = i + m; i < e; i++) {
			memcpy(&x, frames + i * st, sizeof x);
			vi4 ai = (vi4)x & absmask;
			vf4 a = (vf4)ai;
			vi4 eq = x == runv;
			runl = (eq & (runl + one)) | (~eq & one);
			runv = x;
			plat = vsel((runl >= clip) & (a > plat), a, plat);
			platl = vsel((runl >= clipl) & (a > platl), a, platl);
			s += x;
			q += x * x;
			lo = vsel(x < lo, x, lo);
			hi = vsel(x > hi, x, hi);
			am = (vi4)vsel(ai > am, (vf4)ai, (vf4)am);
		}
		for (int k = 0; k < 3; k++) {
			sum[k] += s[k];
			sum2[k] += q[k];
			c[k].sub_sum += s[k];
			c[k].sub_n += (long)m;
			if (c[k].sub_n == v->sub_len)
				sub_block_done(v, &c[k]);
		}
	}
	if (am[0] > lim_bits || am[1] > lim_bits || am[2] > lim_bits) {
		memcpy(c, saved, sizeof saved);
		return -1;
	}
	for (int k = 0; k < 3; k++) {
		c[k].last = x[k];
		c[k].run_val = runv[k];
		c[k].run_len = runl[k];
		o[k] = (struct stats){ sum[k], sum2[k], lo[k], hi[k], ((vf4)am)[k], plat[k],
				       platl[k], 0 };
	}
	return 0;
}

/* Smallest nonzero step between consecutive samples: the quantum of integer data (tiny for
 * a float signal). Only called when a plateau candidate exists. */
static float quantum(const float *col, size_t st, size_t n)
{
	float q = INFINITY;
	for (size_t i = 1; i < n; i++) {
		float d = fabsf(col[i * st] - col[(i - 1) * st]);
		if (d > 0 && d < q)
			q = d;
	}
	return q;
}

/* The span's verdict on one channel from its statistics; updates the DC-shift state.
 * Clipping: a plateau at the channel's extreme, well above the data's resolution (a slow
 * signal in 16-bit PCM repeats values at its crests; a clipped one sits on the rail). */
static unsigned judge(hav_validity *v, struct chan *c, const struct stats *o, const float *col,
		      size_t st, size_t n, int *under)
{
	unsigned f = o->f;
	double mean = o->sum / (double)n;

	if (v->range > 0 && o->amax >= v->range)
		f |= HAV_FLAG_OVERLOAD;
	if (o->amax > c->peak)
		c->peak = o->amax;
	if (o->plat > 0) {
		float q = quantum(col, st, n);
		float p = o->plat >= 1e5f * q ? o->plat : o->plat_long; /* fine vs coarse data */
		if (p > 0 && p >= CLIP_FRACTION * c->peak && p >= CLIP_QUANTA * q)
			f |= HAV_FLAG_CLIPPING;
	}
	*under = v->range > 0 &&
		 fmax(o->hi - mean, mean - o->lo) < v->range * pow(10, -UNDER_DB / 20);
	if (!c->primed) {
		/* Start the baseline at the mean of the first PRIME_S of data (the first span when
		 * it is longer): a DC-coupled sensor's gravity is not a transient, and 3 cycles at
		 * 33 Hz average the percussion out (< 6 m/s^2 left of a 50 m/s^2 fundamental); a
		 * 10-ms span's mean would not, so shorter spans are gathered until then, and the
		 * DC shift is not judged before. */
		c->prime_sum += o->sum;
		c->prime_sum2 += o->sum2;
		c->prime_n += (long)n;
		if (c->prime_n < v->prime_len)
			return f;
		double m0 = c->prime_sum / (double)c->prime_n;
		c->base = c->lp5a = c->lp5b = c->lp03 = m0;
		c->lf_ms = 0;
		c->ac_ms = fmax(c->prime_sum2 / (double)c->prime_n - m0 * m0, 0);
		c->primed = 1;
	} else {
		double a_ac = -expm1(-(double)n / v->fs * v->a_ac_per_s);
		double var = fmax(o->sum2 / (double)n - mean * mean, 0);
		c->ac_ms = c->ac_ms > 0 ? c->ac_ms + a_ac * (var - c->ac_ms) : var;
	}
	if (c->judged && (fabs(c->base) > DC_LIMIT ||
			  (c->lf_ms > LF_FLOOR * LF_FLOOR &&
			   c->lf_ms > LF_RATIO * LF_RATIO * c->ac_ms)))
		f |= HAV_FLAG_DC_SHIFT;
	c->judged = 1;
	return f;
}

unsigned hav_validity_execute(hav_validity *v, float *frames, size_t n, unsigned active)
{
	struct stats o[MAX_CH];
	unsigned flags = 0;
	int n_active = 0, n_under = 0, done3 = 0;
	const int nc = v->nch;

	if (!n)
		return 0;
	if (!active)
		active = (1u << nc) - 1;
	if ((active & ((1u << nc) - 1)) == 0x7u && nc >= 4)
		done3 = scan3(v, frames, (size_t)nc, n, o) == 0;
	for (int k = 0; k < nc; k++) {
		int under;
		v->ch[k].flags = 0;
		if (!(active & (1u << k)))
			continue;
		if (!done3)
			scan_channel(v, &v->ch[k], frames + k, (size_t)nc, n, &o[k]);
		v->ch[k].flags = judge(v, &v->ch[k], &o[k], frames + k, (size_t)nc, n, &under);
		flags |= v->ch[k].flags;
		n_active++;
		n_under += under;
	}
	/* Underload voids the span only when every axis is below resolution: a quiet axis beside
	 * loud ones adds nothing measurable to a_hv. */
	if (n_active && n_under == n_active) {
		flags |= HAV_FLAG_UNDERLOAD;
		for (int k = 0; k < nc; k++)
			if (active & (1u << k))
				v->ch[k].flags |= HAV_FLAG_UNDERLOAD;
	}
	if (flags) {
		v->guard_left = v->guard_len;
	} else if (v->guard_left > 0) {
		flags = HAV_FLAG_GUARD;
		v->guard_left -= (long)n;
	}
	return flags;
}

unsigned hav_validity_channel_flags(const hav_validity *v, int ch)
{
	return v && ch >= 0 && ch < v->nch ? v->ch[ch].flags : 0;
}

void hav_validity_destroy(hav_validity *v)
{
	free(v);
}
