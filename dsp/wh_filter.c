// SPDX-License-Identifier: MIT
// ISO 5349-1 Wh weighting: three magnitude-matched second-order sections in double precision.
//
// Design (PHYSICS.md §1): each analog section's poles map exactly, z = exp(sT); each
// numerator is fitted at create time so that |B|^2/|A|^2 matches the analog |H|^2. With the
// basis phi0 = cos^2(w/2), phi1 = sin^2(w/2), phi2 = 4 phi0 phi1 (Vicanek, "Matched second
// order digital filters", 2016) |B|^2 = B0 phi0 + B1 phi1 + B2 phi2 is linear in (B0, B1, B2),
// so the fit is a linear least-squares problem, made minimax by Lawson reweighting; B is then
// factored into a minimum-phase b. The high-pass keeps its exact double zero at z = 1 and
// fits a gain only; the transition section is fitted against the residual of the other two,
// so it also absorbs their errors. In-band (6-1300 Hz) points weigh 100x the rest of the
// grid (1 Hz .. 0.45 fs), which keeps the response inside the ISO 8041-1 mask out of band.
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* x86-64: AVX2 + FMA chosen at run time; every other target (arm64 on a rig's board) takes the
 * portable path, whose fma() the compiler maps to the CPU's fused multiply-add. Clang before 15
 * (Debian 12's clang 14 builds the fuzz harnesses) names a target_clones ifunc "f.ifunc", so
 * other files cannot call f: there the function is not cloned (the AVX2 kernel still is). */
#if defined(__x86_64__)
#include <immintrin.h>
#define WH_X86 1
#if defined(__clang__) && __clang_major__ < 15
#define WH_CLONES
#else
#define WH_CLONES __attribute__((target_clones("fma", "default")))
#endif
#else
#define WH_X86 0
#define WH_CLONES
#endif

#include "wh_filter.h"

/* ISO 8041-1:2017 Table 3 (Wh) */
#define WH_F1 6.309573444801933   /* 10^0.8 Hz */
#define WH_F2 1258.925411794167   /* 10^3.1 Hz */
#define WH_F3 15.915494309189533  /* 100/(2 pi) Hz */
#define WH_F4 15.915494309189533
#define WH_Q1 0.7071067811865476
#define WH_Q2 0.7071067811865476
#define WH_Q4 0.64

#define FIT_POINTS 400
#define FIT_ITERS  40
#define BAND_LO    6.0
#define BAND_HI    1300.0
#define OUT_WEIGHT 0.01

struct hav_wh_filter {
	double fs;
	double b[3][3], a[3][3];
	double s[4][2];          /* direct form I history: input, then each section's output */
	int band_limited;
};

static double complex hh(double complex s)
{
	double w1 = 2 * M_PI * WH_F1;
	return s * s / (s * s + w1 * s / WH_Q1 + w1 * w1);
}

static double complex hl(double complex s)
{
	double w2 = 2 * M_PI * WH_F2;
	return w2 * w2 / (s * s + w2 * s / WH_Q2 + w2 * w2);
}

static double complex ht(double complex s)
{
	double w3 = 2 * M_PI * WH_F3, w4 = 2 * M_PI * WH_F4;
	return (1 + s / w3) / (1 + s / (WH_Q4 * w4) + (s / w4) * (s / w4));
}

double complex hav_wh_analog(double f_hz)
{
	double complex s = I * 2 * M_PI * f_hz;
	return hh(s) * hl(s) * ht(s);
}

double hav_wh_analog_mag(double f_hz)
{
	return cabs(hav_wh_analog(f_hz));
}

/* Matched-z denominator of s^2 + (w0/Q) s + w0^2 (Q > 1/2: complex pole pair). */
static void poles(double f0, double q, double fs, double a[3])
{
	double w0 = 2 * M_PI * f0, sigma = -w0 / (2 * q), wd = w0 * sqrt(1 - 1 / (4 * q * q));
	double r = exp(sigma / fs);
	a[0] = 1;
	a[1] = -2 * r * cos(wd / fs);
	a[2] = r * r;
}

static double complex sec_resp(const double b[3], const double a[3], double w)
{
	double complex z1 = cexp(-I * w), z2 = z1 * z1;
	return (b[0] + b[1] * z1 + b[2] * z2) / (a[0] + a[1] * z1 + a[2] * z2);
}

static double a_mag2(const double a[3], double w)
{
	double complex z1 = cexp(-I * w);
	return creal((a[0] + a[1] * z1 + a[2] * z1 * z1) * conj(a[0] + a[1] * z1 + a[2] * z1 * z1));
}

/* Least squares min |M x - y| for an n x 3 matrix by Householder QR (the columns span many
 * decades at high fs, so the normal equations would lose the answer). M, y are overwritten. */
static int lsq3(double *M, double *y, int n, double x[3])
{
	for (int k = 0; k < 3; k++) {
		double norm = 0, alpha, vtv = 0;
		for (int i = k; i < n; i++)
			norm += M[i * 3 + k] * M[i * 3 + k];
		norm = sqrt(norm);
		if (norm == 0)
			return -EDOM;
		alpha = M[k * 3 + k] > 0 ? -norm : norm;
		M[k * 3 + k] -= alpha;               /* v = column - alpha e_k, stored in place */
		for (int i = k; i < n; i++)
			vtv += M[i * 3 + k] * M[i * 3 + k];
		for (int j = k + 1; j < 3; j++) {
			double d = 0;
			for (int i = k; i < n; i++)
				d += M[i * 3 + k] * M[i * 3 + j];
			d = 2 * d / vtv;
			for (int i = k; i < n; i++)
				M[i * 3 + j] -= d * M[i * 3 + k];
		}
		{
			double d = 0;
			for (int i = k; i < n; i++)
				d += M[i * 3 + k] * y[i];
			d = 2 * d / vtv;
			for (int i = k; i < n; i++)
				y[i] -= d * M[i * 3 + k];
		}
		M[k * 3 + k] = alpha;                /* R's diagonal */
	}
	for (int k = 2; k >= 0; k--) {
		double s = y[k];
		for (int j = k + 1; j < 3; j++)
			s -= M[k * 3 + j] * x[j];
		x[k] = s / M[k * 3 + k];
	}
	return 0;
}

struct fit_grid {
	int n;
	double w[FIT_POINTS];      /* rad/sample */
	double f[FIT_POINTS];      /* Hz */
	double wt[FIT_POINTS];     /* tolerance weight */
};

/* Fit B = (B0, B1, B2) so that |B|^2/|A|^2 ~ target (minimax in relative error). */
static int fit_b(const struct fit_grid *g, const double *target2, const double a[3], double B[3])
{
	double *Mw = malloc(sizeof(double) * 3 * FIT_POINTS);
	double row[FIT_POINTS][3], lw[FIT_POINTS], y[FIT_POINTS];
	int rc = 0;

	if (!Mw)
		return -ENOMEM;
	for (int i = 0; i < g->n; i++) {
		double p1 = sin(g->w[i] / 2), p0;
		p1 *= p1;
		p0 = 1 - p1;
		double tgt = target2[i] * a_mag2(a, g->w[i]);
		row[i][0] = g->wt[i] * p0 / tgt;
		row[i][1] = g->wt[i] * p1 / tgt;
		row[i][2] = g->wt[i] * 4 * p0 * p1 / tgt;
		lw[i] = 1.0 / g->n;
	}
	for (int it = 0; it < FIT_ITERS; it++) {
		double sum = 0;
		for (int i = 0; i < g->n; i++) {
			double s = sqrt(lw[i]);
			for (int k = 0; k < 3; k++)
				Mw[i * 3 + k] = row[i][k] * s;
			y[i] = g->wt[i] * s;
		}
		if ((rc = lsq3(Mw, y, g->n, B)))
			break;
		for (int i = 0; i < g->n; i++) {
			double r = row[i][0] * B[0] + row[i][1] * B[1] + row[i][2] * B[2] - g->wt[i];
			lw[i] *= fabs(r) + 1e-15;
			sum += lw[i];
		}
		for (int i = 0; i < g->n; i++)
			lw[i] /= sum;
	}
	free(Mw);
	return rc;
}

/* Spectral factor of |B|^2 = B0 phi0 + B1 phi1 + B2 phi2: among the sign choices, the b whose
 * zeros lie innermost (minimum phase, as the analog Wh is). */
static void factor_b(const double B[3], double b[3])
{
	double B0 = fmax(B[0], 0), B1 = fmax(B[1], 0), best = INFINITY;
	for (int s1 = 1; s1 >= -1; s1 -= 2) {
		double r0 = sqrt(B0), r1 = s1 * sqrt(B1), W = (r0 + r1) / 2;
		double D = fmax(W * W + B[2], 0);
		for (int s2 = 1; s2 >= -1; s2 -= 2) {
			double c[3], rmax;
			c[0] = (W + s2 * sqrt(D)) / 2;
			if (fabs(c[0]) < 1e-300)
				continue;
			c[1] = (r0 - r1) / 2;
			c[2] = -B[2] / (4 * c[0]);
			/* zeros of c0 + c1 z^-1 + c2 z^-2 */
			double disc = c[1] * c[1] - 4 * c[0] * c[2];
			if (disc >= 0) {
				double q = -0.5 * (c[1] + copysign(sqrt(disc), c[1]));
				double z1 = q / c[0], z2 = q != 0 ? c[2] / q : 0;
				rmax = fmax(fabs(z1), fabs(z2));
			} else {
				rmax = sqrt(c[2] / c[0]);
			}
			if (rmax < best) {
				best = rmax;
				memcpy(b, c, sizeof c);
			}
		}
	}
}

/* The design is a pure function of fs and its least-squares fits take milliseconds; havd
 * makes one per channel of every stream, a burst of producers dozens at once, all at the
 * same rate. The last design is kept per thread (no lock, no sharing) and copied. */
static _Thread_local struct {
	double fs;               /* 0: none yet */
	double b[3][3], a[3][3];
	int band_limited;
} wh_last;

hav_wh_filter *hav_wh_filter_create(double fs_hz)
{
	hav_wh_filter *f;
	struct fit_grid *g;
	double *t2;
	double top, num = 0, den = 0;

	if (!isfinite(fs_hz) || fs_hz < HAV_WH_FS_MIN || fs_hz > 1e7) {
		errno = EINVAL;
		return NULL;
	}
	if (wh_last.fs == fs_hz) {
		if (!(f = calloc(1, sizeof *f))) {
			errno = ENOMEM;
			return NULL;
		}
		f->fs = fs_hz;
		f->band_limited = wh_last.band_limited;
		memcpy(f->b, wh_last.b, sizeof f->b);
		memcpy(f->a, wh_last.a, sizeof f->a);
		return f;
	}
	f = calloc(1, sizeof *f);
	g = malloc(sizeof *g);
	t2 = malloc(sizeof(double) * FIT_POINTS);
	if (!f || !g || !t2)
		goto nomem;
	f->fs = fs_hz;
	f->band_limited = fs_hz < HAV_WH_FS_FULL;

	top = 0.45 * fs_hz;
	g->n = FIT_POINTS;
	for (int i = 0; i < g->n; i++) {
		g->f[i] = exp(log(1.0) + (log(top) - log(1.0)) * i / (g->n - 1));
		g->w[i] = 2 * M_PI * g->f[i] / fs_hz;
		g->wt[i] = g->f[i] >= BAND_LO && g->f[i] <= BAND_HI ? 1.0 : OUT_WEIGHT;
	}

	/* Hh: exact double zero at z = 1, gain by least squares over the band. */
	poles(WH_F1, WH_Q1, fs_hz, f->a[0]);
	for (int i = 0; i < g->n; i++) {
		if (g->wt[i] < 1)
			continue;
		double p1 = sin(g->w[i] / 2);
		double basis = 16 * p1 * p1 * p1 * p1;
		double tgt = pow(cabs(hh(I * 2 * M_PI * g->f[i])), 2) * a_mag2(f->a[0], g->w[i]);
		num += basis / tgt;
		den += (basis / tgt) * (basis / tgt);
	}
	{
		double gain = sqrt(num / den);
		f->b[0][0] = gain;
		f->b[0][1] = -2 * gain;
		f->b[0][2] = gain;
	}

	/* Hl, then Ht against the residual of Hh*Hl. */
	double B[3];
	poles(WH_F2, WH_Q2, fs_hz, f->a[1]);
	for (int i = 0; i < g->n; i++)
		t2[i] = pow(cabs(hl(I * 2 * M_PI * g->f[i])), 2);
	if (fit_b(g, t2, f->a[1], B))
		goto nomem;
	factor_b(B, f->b[1]);

	poles(WH_F4, WH_Q4, fs_hz, f->a[2]);
	for (int i = 0; i < g->n; i++) {
		double complex d = sec_resp(f->b[0], f->a[0], g->w[i]) *
				   sec_resp(f->b[1], f->a[1], g->w[i]);
		t2[i] = pow(hav_wh_analog_mag(g->f[i]), 2) / pow(cabs(d), 2);
	}
	if (fit_b(g, t2, f->a[2], B))
		goto nomem;
	factor_b(B, f->b[2]);

	wh_last.fs = fs_hz;
	wh_last.band_limited = f->band_limited;
	memcpy(wh_last.b, f->b, sizeof f->b);
	memcpy(wh_last.a, f->a, sizeof f->a);
	free(g);
	free(t2);
	return f;
nomem:
	free(f);
	free(g);
	free(t2);
	errno = ENOMEM;
	return NULL;
}

int hav_wh_filter_band_limited(const hav_wh_filter *f)
{
	return f ? f->band_limited : 0;
}

double hav_wh_filter_fs(const hav_wh_filter *f)
{
	return f ? f->fs : 0;
}

void hav_wh_filter_reset(hav_wh_filter *f)
{
	if (f)
		memset(f->s, 0, sizeof f->s);
}

/* Flush state that decayed into the denormal range (PipeWire SPA practice, per block). */
static void flush_denormals(hav_wh_filter *f)
{
	for (int k = 0; k < 4; k++)
		for (int j = 0; j < 2; j++)
			if (fabs(f->s[k][j]) < 1e-200)
				f->s[k][j] = 0;
}

/* One sample through the three sections in direct form I, H[k] = the last two values of
 * the signal entering section k (H[3]: the output). Each section is one chain of fused
 * multiply-adds: the history terms first, then b0 x, then -a1 y[n-1], so that one FMA sits
 * on the loop-carried path (4 cycles with hardware FMA, against 16 for the transposed form's
 * add-mul-sub-add) and two on the way from a section's input to its output; the sections of
 * successive samples overlap. fma() is exactly rounded wherever it runs, so the
 * scalar and vector paths agree bit for bit on every machine. In double precision direct
 * form I loses nothing that matters here. */
#define WH_SECTION(C, H, k, x, y)                                                              \
	do {                                                                                   \
		(y) = WH_FMA(-C[k][3], H[k + 1][0],                                            \
			     WH_FMA(C[k][0], (x),                                              \
				    WH_FMA(-C[k][4], H[k + 1][1],                              \
					   WH_FMA(C[k][2], H[k][1], C[k][1] * H[k][0]))));     \
		H[k][1] = H[k][0];                                                             \
		H[k][0] = (x);                                                                 \
	} while (0)
#define WH_STEP(T, C, H, x, y)                                                                 \
	do {                                                                                   \
		T y0_, y1_, y2_;                                                               \
		WH_SECTION(C, H, 0, (x), y0_);                                                 \
		WH_SECTION(C, H, 1, y0_, y1_);                                                 \
		WH_SECTION(C, H, 2, y1_, y2_);                                                 \
		H[3][1] = H[3][0];                                                             \
		H[3][0] = y2_;                                                                 \
		(y) = y2_;                                                                     \
	} while (0)

static void load_coef(const hav_wh_filter *f, double c[3][5])
{
	for (int k = 0; k < 3; k++) {
		c[k][0] = f->b[k][0];
		c[k][1] = f->b[k][1];
		c[k][2] = f->b[k][2];
		c[k][3] = f->a[k][1];
		c[k][4] = f->a[k][2];
	}
}

#define WH_FMA(a, b, c) fma((a), (b), (c))

WH_CLONES
void hav_wh_filter_execute_d(hav_wh_filter *f, const double *in, double *out, size_t n)
{
	double c[3][5], s[4][2];
	load_coef(f, c);
	memcpy(s, f->s, sizeof s);
	for (size_t i = 0; i < n; i++)
		WH_STEP(double, c, s, in[i], out[i]);
	memcpy(f->s, s, sizeof s);
	flush_denormals(f);
}

WH_CLONES
void hav_wh_filter_execute(hav_wh_filter *f, const float *in, float *out, size_t n)
{
	double c[3][5], s[4][2], y;
	load_coef(f, c);
	memcpy(s, f->s, sizeof s);
	for (size_t i = 0; i < n; i++) {
		WH_STEP(double, c, s, (double)in[i], y);
		out[i] = (float)y;
	}
	memcpy(f->s, s, sizeof s);
	flush_denormals(f);
}

/* The three handle axes in the lanes of one vector (lane 3 idle): one instruction stream
 * for three filters, with AVX2 + FMA where the CPU has them (chosen once, at run time);
 * elsewhere the same fused operations lane by lane. Both give the numbers of the scalar path
 * exactly. */
typedef double wh_v4d __attribute__((vector_size(32)));

#if WH_X86
__attribute__((target("avx2,fma")))
static void wh_loop3_fma(const double c[3][5], wh_v4d st[4][2], const float *in,
			 size_t in_stride, float *out, size_t out_stride, size_t n)
{
	__m256d h00 = _mm256_loadu_pd((const double *)&st[0][0]);
	__m256d h01 = _mm256_loadu_pd((const double *)&st[0][1]);
	__m256d h10 = _mm256_loadu_pd((const double *)&st[1][0]);
	__m256d h11 = _mm256_loadu_pd((const double *)&st[1][1]);
	__m256d h20 = _mm256_loadu_pd((const double *)&st[2][0]);
	__m256d h21 = _mm256_loadu_pd((const double *)&st[2][1]);
	__m256d h30 = _mm256_loadu_pd((const double *)&st[3][0]);
	__m256d h31 = _mm256_loadu_pd((const double *)&st[3][1]);
#define K(s, j) _mm256_set1_pd(j >= 3 ? -c[s][j] : c[s][j])
	const __m256d k00 = K(0, 0), k01 = K(0, 1), k02 = K(0, 2), k03 = K(0, 3), k04 = K(0, 4);
	const __m256d k10 = K(1, 0), k11 = K(1, 1), k12 = K(1, 2), k13 = K(1, 3), k14 = K(1, 4);
	const __m256d k20 = K(2, 0), k21 = K(2, 1), k22 = K(2, 2), k23 = K(2, 3), k24 = K(2, 4);
#undef K
/* one direct-form-I section: in -> out, history hi0/hi1 of its input, ho0/ho1 of its output */
#define SEC(in, out, ka, kb, kc, kd, ke, hi0, hi1, ho0, ho1)                                      \
	do {                                                                                   \
		__m256d u_ = _mm256_mul_pd(kb, hi0);                                           \
		u_ = _mm256_fmadd_pd(kc, hi1, u_);                                             \
		u_ = _mm256_fmadd_pd(ke, ho1, u_);                                             \
		u_ = _mm256_fmadd_pd(ka, in, u_);                                              \
		out = _mm256_fmadd_pd(kd, ho0, u_);                                            \
		hi1 = hi0;                                                                     \
		hi0 = in;                                                                      \
	} while (0)
	for (size_t i = 0; i < n; i++) {
		const float *x = in + i * in_stride;
		float *y = out + i * out_stride;
		__m256d v0 = _mm256_set_pd(0.0, x[2], x[1], x[0]), v1, v2, v3;
		SEC(v0, v1, k00, k01, k02, k03, k04, h00, h01, h10, h11);
		SEC(v1, v2, k10, k11, k12, k13, k14, h10, h11, h20, h21);
		SEC(v2, v3, k20, k21, k22, k23, k24, h20, h21, h30, h31);
		h31 = h30;
		h30 = v3;
		double r[4];
		_mm256_storeu_pd(r, v3);
		y[0] = (float)r[0];
		y[1] = (float)r[1];
		y[2] = (float)r[2];
	}
#undef SEC
	_mm256_storeu_pd((double *)&st[0][0], h00);
	_mm256_storeu_pd((double *)&st[0][1], h01);
	_mm256_storeu_pd((double *)&st[1][0], h10);
	_mm256_storeu_pd((double *)&st[1][1], h11);
	_mm256_storeu_pd((double *)&st[2][0], h20);
	_mm256_storeu_pd((double *)&st[2][1], h21);
	_mm256_storeu_pd((double *)&st[3][0], h30);
	_mm256_storeu_pd((double *)&st[3][1], h31);
}
#endif

static void wh_loop3_generic(const double c[3][5], wh_v4d st[4][2], const float *in,
			     size_t in_stride, float *out, size_t out_stride, size_t n)
{
	double h[3][4][2];
	for (int ch = 0; ch < 3; ch++)
		for (int i = 0; i < 4; i++)
			for (int j = 0; j < 2; j++)
				h[ch][i][j] = st[i][j][ch];
	for (size_t i = 0; i < n; i++)
		for (int ch = 0; ch < 3; ch++) {
			double y;
			WH_STEP(double, c, h[ch], (double)in[i * in_stride + (size_t)ch], y);
			out[i * out_stride + (size_t)ch] = (float)y;
		}
	for (int ch = 0; ch < 3; ch++)
		for (int i = 0; i < 4; i++)
			for (int j = 0; j < 2; j++)
				st[i][j][ch] = h[ch][i][j];
}

static void wh_loop3(const double c[3][5], wh_v4d st[4][2], const float *in, size_t in_stride,
		     float *out, size_t out_stride, size_t n)
{
#if WH_X86
	static int has_fma = -1;
	if (has_fma < 0) {
		__builtin_cpu_init();
		has_fma = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
	}
	if (has_fma) {
		wh_loop3_fma(c, st, in, in_stride, out, out_stride, n);
		return;
	}
#endif
	wh_loop3_generic(c, st, in, in_stride, out, out_stride, n);
}

int hav_wh_filter_execute3(hav_wh_filter *const f[3], const float *in, size_t in_stride,
			   float *out, size_t out_stride, size_t n)
{
	double c[3][5];
	wh_v4d st[4][2];

	if (!f || !f[0] || !f[1] || !f[2] || f[0]->fs != f[1]->fs || f[0]->fs != f[2]->fs ||
	    (n && (!in || !out || in_stride < 3 || out_stride < 3)))
		return -EINVAL;
	load_coef(f[0], c);
	for (int k = 0; k < 4; k++)
		for (int j = 0; j < 2; j++)
			st[k][j] = (wh_v4d){ f[0]->s[k][j], f[1]->s[k][j], f[2]->s[k][j], 0.0 };
	wh_loop3(c, st, in, in_stride, out, out_stride, n);
	for (int ch = 0; ch < 3; ch++) {
		for (int k = 0; k < 4; k++)
			for (int j = 0; j < 2; j++)
				f[ch]->s[k][j] = st[k][j][ch];
		flush_denormals(f[ch]);
	}
	return 0;
}

double complex hav_wh_filter_response(const hav_wh_filter *f, double f_hz)
{
	double w = 2 * M_PI * f_hz / f->fs;
	return sec_resp(f->b[0], f->a[0], w) * sec_resp(f->b[1], f->a[1], w) *
	       sec_resp(f->b[2], f->a[2], w);
}

int hav_wh_filter_section(const hav_wh_filter *f, int k, double b[3], double a[3])
{
	if (!f || k < 0 || k > 2 || !b || !a)
		return -EINVAL;
	memcpy(b, f->b[k], sizeof f->b[k]);
	memcpy(a, f->a[k], sizeof f->a[k]);
	return 0;
}

void hav_wh_filter_destroy(hav_wh_filter *f)
{
	free(f);
}
