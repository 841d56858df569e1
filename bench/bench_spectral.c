// SPDX-License-Identifier: MIT
// Benchmark: spectral stage (bands + tracker + transmissibility) on 6-channel 10 kHz input.
#include <fftw3.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "drill.h"
#include "spectrum.h"
#include "tracker.h"
#include "xfer.h"

#define FS 10000.0
#define SECONDS 30.0
#define BLOCK 1000   /* 100 ms spans, as the pipeline processes them */
#define TARGET 0.02  /* fraction of one core at the real-time rate (issue 3) */
#define BAD 0.04     /* exit non-zero above this */

static double now(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int main(void)
{
	size_t n = (size_t)(FS * SECONDS);
	float *fr = malloc(6 * n * sizeof *fr);
	double *body = malloc(3 * n * sizeof *body);
	hav_drill_profile dp;
	hav_drill_profile_default(&dp, FS, 1);
	dp.wander = 0.1;
	hav_drill *d = hav_drill_create(&dp);
	if (!fr || !body || !d) {
		fprintf(stderr, "bench_spectral: setup failed\n");
		return 1;
	}
	hav_drill_execute(d, body, NULL, NULL, n);
	/* handle = body through a base-excited SDOF (22 Hz, zeta 0.2) per axis */
	double w = 2.0 * M_PI * 22.0, K = 2.0 * FS, c = 2.0 * 0.2 * w, k = w * w;
	double a0 = K * K + c * K + k, b0 = (c * K + k) / a0, b1 = 2.0 * k / a0,
	       b2 = (k - c * K) / a0, a1 = (2.0 * k - 2.0 * K * K) / a0, a2 = (K * K - c * K + k) / a0;
	for (int ax = 0; ax < 3; ax++) {
		double x1 = 0, x2 = 0, y1 = 0, y2 = 0;
		for (size_t i = 0; i < n; i++) {
			double x = body[3 * i + (size_t)ax];
			double y = b0 * x + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2;
			x2 = x1;
			x1 = x;
			y2 = y1;
			y1 = y;
			fr[6 * i + (size_t)ax] = (float)y;
			fr[6 * i + 3 + (size_t)ax] = (float)x;
		}
	}

	hav_spectrum_config sc;
	hav_spectrum_config_default(&sc, FS, 3);
	sc.stride = 6;
	hav_spectrum *sh = hav_spectrum_create(&sc), *sb = hav_spectrum_create(&sc);
	hav_tracker_config tc;
	hav_tracker_config_default(&tc, FS);
	tc.stride = 6;
	hav_tracker *tr = hav_tracker_create(&tc);
	hav_xfer_config xc;
	hav_xfer_config_default(&xc, FS);
	xc.stride = 6;
	hav_xfer *xf = hav_xfer_create(&xc);
	/* baseline: a plain FFTW r2c of the same data, 4096-point blocks, every channel */
	const int nb = 4096;
	double *bin = fftw_malloc((size_t)nb * sizeof *bin);
	fftw_complex *bout = fftw_malloc((size_t)(nb / 2 + 1) * sizeof *bout);
	fftw_plan bp = fftw_plan_dft_r2c_1d(nb, bin, bout, FFTW_ESTIMATE);
	if (!sh || !sb || !tr || !xf || !bin || !bout || !bp) {
		fprintf(stderr, "bench_spectral: create failed\n");
		return 1;
	}
	double best = INFINITY, best_base = INFINITY, sink = 0.0, worst_span = 0.0;
	size_t valid = 0, updates = 0;
	for (int rep = 0; rep < 3; rep++) {
		hav_spectrum_reset(sh);
		hav_spectrum_reset(sb);
		hav_tracker_reset(tr);
		hav_xfer_reset(xf);
		valid = updates = 0;
		double u[64], wt[64];
		double t0 = now();
		for (size_t i = 0; i + BLOCK <= n; i += BLOCK) {
			const float *f = fr + 6 * i;
			double ts = now();
			hav_spectrum_execute(sh, f, BLOCK);
			hav_spectrum_execute(sb, f + 3, BLOCK);
			hav_tracker_estimate e[8];
			size_t m = hav_tracker_execute(tr, f + 5, BLOCK, e, 8);
			/* a real pipeline would split the span at each update; once per span here */
			if (m) {
				hav_xfer_set_frequency(xf, e[m - 1].valid ? e[m - 1].f_hz : NAN);
				updates += m;
				valid += (size_t)e[m - 1].valid;
			}
			hav_xfer_execute(xf, f + 5, f + 2, BLOCK);
			if ((i / BLOCK) % 10 == 9) { /* publish bands and H once a second */
				hav_spectrum_bands(sh, HAV_SPECTRUM_VECTOR, u, wt);
				hav_spectrum_bands(sb, HAV_SPECTRUM_VECTOR, u, wt);
				hav_xfer_point pt;
				hav_xfer_get(xf, 1, &pt);
				sink += u[10] + pt.mag;
			}
			if (rep == 2)
				worst_span = fmax(worst_span, now() - ts);
		}
		double t1 = now();
		for (int ch = 0; ch < 6; ch++)
			for (size_t i = 0; i + (size_t)nb <= n; i += (size_t)nb) {
				for (int j = 0; j < nb; j++)
					bin[j] = fr[6 * (i + (size_t)j) + (size_t)ch];
				fftw_execute(bp);
				sink += bout[1][0];
			}
		double t2 = now();
		best = fmin(best, t1 - t0);
		best_base = fmin(best_base, t2 - t1);
	}
	double frac = best / SECONDS;
	printf("spectral stage (2 x 3-ch Welch bands nfft %zu, tracker, xfer 3 harmonics) on "
	       "6 ch x %.0f Hz:\n", sc.nfft, FS);
	printf("  %.3f ms per s of input = %.3f %% of one core at the real-time rate "
	       "(target < %.0f %%)\n", 1e3 * frac, 100.0 * frac, 100.0 * TARGET);
	printf("  baseline (plain FFTW r2c, 4096-point blocks, same 6 channels): %.3f ms per s; "
	       "stage / baseline = %.2f\n", 1e3 * best_base / SECONDS, best / best_base);
	printf("  worst 100 ms span: %.3f ms (a 32768-point segment of both spectra lands in it)\n",
	       1e3 * worst_span);
	printf("  tracker: %zu updates, %zu of the last-per-span valid (checksum %.3g)\n", updates,
	       valid, sink);
	fftw_destroy_plan(bp);
	fftw_free(bin);
	fftw_free(bout);
	hav_spectrum_destroy(sh);
	hav_spectrum_destroy(sb);
	hav_tracker_destroy(tr);
	hav_xfer_destroy(xf);
	hav_drill_destroy(d);
	free(fr);
	free(body);
	if (frac > BAD) {
		printf("bench_spectral: %.2f %% of a core, badly above the %.0f %% target\n",
		       100.0 * frac, 100.0 * TARGET);
		return 1;
	}
	return 0;
}
