// SPDX-License-Identifier: MIT
// Benchmark: the absorber twin at 10 kHz against real time and against a plain biquad pass.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "drill.h"
#include "twin.h"

#define FS 10000.0
#define SECONDS 60.0
#define TARGET 100.0 /* x real time (issue 4) */
#define BAD 50.0     /* exit non-zero below this */

static double now(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* the baseline: one direct-form-II-transposed section over the same samples */
static double biquad(const double *x, size_t n, double *sink)
{
	const double b0 = 0.2, b1 = 0.4, b2 = 0.2, a1 = -0.6, a2 = 0.2;
	double s1 = 0.0, s2 = 0.0, acc = 0.0;
	for (size_t i = 0; i < n; i++) {
		double y = b0 * x[i] + s1;
		s1 = b1 * x[i] - a1 * y + s2;
		s2 = b2 * x[i] - a2 * y;
		acc += y;
	}
	*sink = acc;
	return acc;
}

int main(void)
{
	size_t n = (size_t)(FS * SECONDS), blk = 100;
	double *body = malloc(3 * n * sizeof *body);
	hav_twin_out *out = malloc(blk * sizeof *out);
	hav_drill_profile dp;
	hav_drill_profile_default(&dp, FS, 1);
	dp.noise_rms = 0.0;
	hav_drill *d = hav_drill_create(&dp);
	hav_twin_params p;
	hav_twin_params_default(&p, FS);
	p.plant.stiffness = 210e3;
	p.sensor.noise_rms = 0.5; /* the realistic configuration: modelled damping, noise */
	p.excitation_hz = 33.0;
	hav_twin *t = hav_twin_create(&p);
	if (!body || !out || !d || !t) {
		fprintf(stderr, "bench_twin: setup failed\n");
		return 1;
	}
	hav_drill_execute(d, body, NULL, NULL, n);
	double best_twin = INFINITY, best_bq = INFINITY, sink = 0.0, chk = 0.0;
	for (int rep = 0; rep < 3; rep++) {
		hav_twin_reset(t);
		hav_twin_set_pressure(t, 250.0);
		double t0 = now();
		for (size_t i = 0; i < n; i += blk) {
			hav_twin_execute(t, body + 3 * i, out, blk);
			chk += out[blk - 1].accel[HAV_CH_Z];
		}
		double t1 = now();
		biquad(body, 3 * n, &sink);
		double t2 = now();
		best_twin = fmin(best_twin, t1 - t0);
		best_bq = fmin(best_bq, t2 - t1);
	}
	double rt = SECONDS / best_twin;
	printf("bench_twin: %.0f s of 10 kHz drill through the twin in %.3f s: %.0fx real time "
	       "(target >= %.0fx)\n", SECONDS, best_twin, rt, TARGET);
	printf("bench_twin: baseline biquad over the same %zu samples: %.4f s; twin = %.1f "
	       "biquad passes (checksum %.3g %.3g)\n", 3 * n, best_bq, best_twin / best_bq, chk,
	       sink);
	hav_twin_destroy(t);
	hav_drill_destroy(d);
	free(out);
	free(body);
	if (rt < BAD) {
		printf("bench_twin: MISSED badly (< %.0fx real time)\n", BAD);
		return 1;
	}
	if (rt < TARGET)
		printf("bench_twin: below target on this machine (>= %.0fx still passes)\n", BAD);
	return 0;
}
