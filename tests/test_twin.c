// SPDX-License-Identifier: MIT
// Tests of the time-domain twin: sine response vs T(w), invariance, passivity, actuator, sensor.
#include <complex.h>
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <criterion/criterion.h>

#include "drill.h"
#include "support/alloc_count.h"
#include "support/check.h"
#include "twin.h"

static hav_twin_params given(double fs)
{
	hav_twin_params p;
	hav_twin_params_default(&p, fs);
	p.plant.c1 = 195.0; /* thesis section 4.6 */
	p.plant.c3 = 202.0;
	return p;
}

/* Drive axis `ax` with amp*sin(2 pi f t) for `settle` s, then fit the complex response of
 * output channel `ch` (-1: fluid pressure, -2: port velocity) over `fit` s. */
static double complex sine_response(hav_twin *t, int ax, int ch, double f, double amp,
				    double fs, double settle, double fit)
{
	size_t ncyc = (size_t)ceil(fit * f);
	size_t nfit = (size_t)llround((double)ncyc * fs / f);
	size_t nset = (size_t)(settle * fs), n = nset + nfit;
	double *b = calloc(3 * n, sizeof *b);
	hav_twin_out *o = malloc(n * sizeof *o);
	cr_assert(b && o);
	for (size_t i = 0; i < n; i++)
		b[3 * i + (size_t)ax] = amp * sin(2 * M_PI * f * (double)i / fs);
	hav_twin_execute(t, b, o, n);
	/* least squares on cos/sin over the fit span (not necessarily whole cycles at fs/f) */
	double scc = 0, sss = 0, ssc = 0, yc = 0, ys = 0;
	for (size_t i = nset; i < n; i++) {
		double ph = 2 * M_PI * f * (double)i / fs, c = cos(ph), s = sin(ph);
		double y = ch >= 0 ? o[i].accel_true[ch]
			   : ch == -1 ? o[i].pressure_pa : o[i].port_velocity;
		scc += c * c;
		sss += s * s;
		ssc += s * c;
		yc += y * c;
		ys += y * s;
	}
	double det = scc * sss - ssc * ssc;
	double ac = (yc * sss - ys * ssc) / det, as = (ys * scc - yc * ssc) / det;
	free(b);
	free(o);
	/* y = as sin + ac cos = Im{(as + i ac) e^{i ph}} */
	return (as + I * ac) / amp;
}

Test(twin, sine_matches_t_within_1pct_1deg)
{
	/* PHYSICS.md / issue: steady-state |T| within 1 %, angle within 1 deg over 5-500 Hz */
	const double fss[2] = { 10000.0, 5000.0 };
	for (int q = 0; q < 2; q++) {
		hav_twin_params p = given(fss[q]);
		hav_twin *t = hav_twin_create(&p);
		cr_assert_not_null(t);
		hav_plant_coeffs c;
		cr_assert_eq(hav_plant_coeffs_at(&p.plant, 1.0, 30.0, 0.0, &c), 0);
		double worst_mag = 0.0, worst_deg = 0.0;
		for (double f = 5.0; f <= 501.0; f *= 1.25) {
			hav_twin_reset(t);
			double complex y = sine_response(t, 2, HAV_CH_Z, f, 10.0, fss[q], 1.5, 0.4);
			double complex tt = hav_plant_transmissibility(&c, f);
			worst_mag = fmax(worst_mag, fabs(cabs(y) / cabs(tt) - 1.0));
			worst_deg = fmax(worst_deg, fabs(carg(y / tt)) * 180.0 / M_PI);
		}
		cr_log_info("fs %g: worst |T| error %.5f %%, phase %.5f deg", fss[q],
			    100 * worst_mag, worst_deg);
		cr_assert(worst_mag < 0.01 && worst_deg < 1.0, "fs %g: worst %.4f %% %.4f deg",
			  fss[q], 100 * worst_mag, worst_deg);
		/* the exact discretisation does far better than the requirement */
		cr_assert(worst_mag < 1e-3 && worst_deg < 0.05, "fs %g: %.5f %% %.5f deg", fss[q],
			  100 * worst_mag, worst_deg);
		hav_twin_destroy(t);
	}
}

Test(twin, pressure_and_port_velocity)
{
	/* x2'' = k3 x3'' + k1 x1'' = (k3 + k1 T) a3 (continuity, thesis eq. 4.2) and the pressure
	 * driving the port column p = (m2 x2'' + c_f x2')/a, c_f = (C3 - C1)/(R - 1) for the
	 * given pair; 1 %, 1 deg against the frequency domain */
	hav_twin_params p = given(10000.0);
	hav_twin *t = hav_twin_create(&p);
	cr_assert_not_null(t);
	hav_plant_coeffs c;
	hav_plant_masses m;
	cr_assert_eq(hav_plant_coeffs_at(&p.plant, 1.0, 30.0, 0.0, &c), 0);
	cr_assert_eq(hav_plant_masses_get(&p.plant, &m), 0);
	double cf = (p.plant.c3 - p.plant.c1) / (m.area_ratio - 1.0);
	const double fl[3] = { 10.0, 30.0, 80.0 };
	for (int i = 0; i < 3; i++) {
		double f = fl[i], w = 2 * M_PI * f;
		double complex x2dd = m.k3 + m.k1 * hav_plant_transmissibility(&c, f);
		double complex want_p = (m.m2 + cf / (I * w)) * x2dd / m.port_area;
		double complex want_v = x2dd / (I * w);
		hav_twin_reset(t);
		double complex yp = sine_response(t, 2, -1, f, 10.0, 10000.0, 1.5, 0.5);
		hav_twin_reset(t);
		double complex yv = sine_response(t, 2, -2, f, 10.0, 10000.0, 1.5, 0.5);
		HAV_CHECK_REL(cabs(yp), cabs(want_p), 0.01);
		HAV_CHECK_DELTA(carg(yp / want_p) * 180 / M_PI, 0.0, 1.0);
		HAV_CHECK_REL(cabs(yv), cabs(want_v), 0.01);
		HAV_CHECK_DELTA(carg(yv / want_v) * 180 / M_PI, 0.0, 1.0);
	}
	hav_twin_destroy(t);
}

Test(twin, mount_axes_are_sdof)
{
	hav_twin_params p = given(10000.0);
	hav_twin *t = hav_twin_create(&p);
	cr_assert_not_null(t);
	double m = p.plant.handle_mass + p.plant.hand_mass, w = 2 * M_PI * p.mount_f_hz;
	double k = m * w * w, c = 2 * p.mount_zeta * sqrt(k * m);
	const double fl[4] = { 10.0, 55.0, 60.0, 200.0 };
	for (int i = 0; i < 4; i++) {
		hav_twin_reset(t);
		double complex y = sine_response(t, 0, HAV_CH_X, fl[i], 5.0, 10000.0, 1.0, 0.3);
		double ww = 2 * M_PI * fl[i];
		double complex tt = (k + I * ww * c) / (k - m * ww * ww + I * ww * c);
		HAV_CHECK_REL(cabs(y), cabs(tt), 0.01);
		HAV_CHECK_DELTA(carg(y / tt) * 180 / M_PI, 0.0, 1.0);
	}
	hav_twin_destroy(t);
}

Test(twin, modelled_damping_consistent_with_frequency_domain)
{
	/* amplitude-dependent damping: after settling on a 30 Hz, 0.5 mm base motion, the twin's
	 * Ceq1 is the appendix-J fixed point the frequency-domain model finds (2 %), and the
	 * response is T at the twin's own coefficients (1 %, 1 deg) */
	hav_twin_params p;
	hav_twin_params_default(&p, 10000.0);
	p.excitation_hz = 30.0;
	hav_twin *t = hav_twin_create(&p);
	cr_assert_not_null(t);
	double f = 30.0, x3 = 0.5e-3, w = 2 * M_PI * f;
	double complex y = sine_response(t, 2, HAV_CH_Z, f, w * w * x3, 10000.0, 3.0, 1.0);
	hav_twin_state s;
	hav_twin_state_get(t, &s);
	hav_plant_damping d;
	cr_assert_eq(hav_plant_damping_model(&p.plant, p.plant.stiffness, f, x3, &d), 0);
	cr_log_info("twin C1 %g C3 %g v2 %g; model C1 %g C3 %g v2 %g", s.c1, s.c3, s.v2_amp, d.c1,
		    d.c3, d.v2_amp);
	HAV_CHECK_REL(s.c1, d.c1, 0.02);
	HAV_CHECK_REL(s.c3, d.c3, 0.02);
	HAV_CHECK_REL(s.v2_amp, d.v2_amp, 0.02);
	hav_plant_coeffs c = { s.meq1, s.meq3, s.k, s.c1, s.c3 };
	double complex tt = hav_plant_transmissibility(&c, f);
	HAV_CHECK_REL(cabs(y), cabs(tt), 0.01);
	HAV_CHECK_DELTA(carg(y / tt) * 180 / M_PI, 0.0, 1.0);
	hav_twin_destroy(t);
}

/* A drill-driven run with noise, DC shift and modelled damping, in chunks of `chunks` sizes. */
static void drill_run(const size_t *chunks, size_t nchunks, size_t n, hav_twin_out *out)
{
	hav_drill_profile dp;
	hav_drill_profile_default(&dp, 10000.0, 7);
	dp.noise_rms = 0.0;
	double *b = malloc(3 * n * sizeof *b);
	hav_drill *d = hav_drill_create(&dp);
	cr_assert(b && d);
	hav_drill_execute(d, b, NULL, NULL, n);
	hav_twin_params p;
	hav_twin_params_default(&p, 10000.0);
	p.sensor.noise_rms = 0.3;
	p.sensor.full_scale = 400.0;
	p.sensor.dc_threshold = 300.0;
	p.sensor.dc_step = 0.5;
	p.seed = 99;
	hav_twin *t = hav_twin_create(&p);
	cr_assert_not_null(t);
	hav_twin_set_pressure(t, 300.0);
	size_t done = 0, k = 0;
	while (done < n) {
		size_t m = chunks[k++ % nchunks];
		if (m > n - done)
			m = n - done;
		hav_twin_execute(t, b + 3 * done, out + done, m);
		done += m;
	}
	hav_twin_destroy(t);
	hav_drill_destroy(d);
	free(b);
}

Test(twin, block_size_invariant)
{
	size_t n = 30011;
	hav_twin_out *a = malloc(n * sizeof *a), *b = malloc(n * sizeof *b);
	cr_assert(a && b);
	const size_t one[1] = { 30011 }, odd[5] = { 251, 1, 17, 4096, 3 };
	drill_run(one, 1, n, a);
	drill_run(odd, 5, n, b);
	cr_assert(memcmp(a, b, n * sizeof *a) == 0, "chunked output differs");
	/* and the run did something: handle moving, sensor clipping engaged or not, finite */
	double e = 0.0;
	for (size_t i = 0; i < n; i++) {
		cr_assert(isfinite(a[i].accel[HAV_CH_Z]) && isfinite(a[i].pressure_pa));
		cr_assert(fabsf(a[i].accel[HAV_CH_Z]) <= 400.0f);
		e += (double)a[i].accel_true[HAV_CH_Z] * a[i].accel_true[HAV_CH_Z];
	}
	cr_assert(e > 0.0);
	free(a);
	free(b);
}

Test(twin, execute_allocates_nothing)
{
	hav_twin_params p;
	hav_twin_params_default(&p, 10000.0);
	p.sensor.noise_rms = 0.1;
	hav_twin *t = hav_twin_create(&p);
	cr_assert_not_null(t);
	static double b[3 * 4096];
	static hav_twin_out o[4096];
	for (size_t i = 0; i < 3 * 4096; i++)
		b[i] = 30.0 * sin(0.02 * (double)i);
	long before = hav_test_alloc_count();
	for (int r = 0; r < 10; r++) {
		hav_twin_set_pressure(t, 100.0 * r);
		hav_twin_execute(t, b, o, 4096);
	}
	cr_assert_eq(hav_test_alloc_count(), before);
	hav_twin_destroy(t);
}

Test(twin, passive_free_decay_only_dissipates)
{
	/* Drive with a body-velocity pulse that starts and ends at rest (a3 = dv/dt of a
	 * Hann-windowed tone burst), then nothing. Once the body is at rest the absorber's
	 * energy E = 1/2 Meq1 z'^2 + 1/2 k z^2 (z = x1 - x3) may only fall: Meq1 z'' + C1 z' + k z
	 * = 0 gives dE/dt = -C1 z'^2. z' comes from the port velocity (x2' = x3' + k1 z',
	 * x3' = 0), z from the equation of motion with the handle acceleration. */
	double fs = 10000.0;
	size_t nb = 2000, n = 20000;
	hav_twin_params p = given(fs);
	hav_twin *t = hav_twin_create(&p);
	cr_assert_not_null(t);
	double *b = calloc(3 * n, sizeof *b);
	hav_twin_out *o = malloc(n * sizeof *o);
	cr_assert(b && o);
	for (size_t i = 1; i < nb; i++) {
		double tt = (double)i / fs, tb = (double)nb / fs;
		/* v(t) = sin^2(pi t/tb) sin(2 pi 40 t): zero with zero slope at both ends */
		double win = sin(M_PI * tt / tb), dwin = 2 * win * cos(M_PI * tt / tb) * M_PI / tb;
		b[3 * i + 2] = dwin * sin(2 * M_PI * 40 * tt) +
			       win * win * 2 * M_PI * 40 * cos(2 * M_PI * 40 * tt);
	}
	hav_twin_execute(t, b, o, n);
	hav_twin_state s;
	hav_twin_state_get(t, &s);
	hav_plant_masses m;
	hav_plant_masses_get(&p.plant, &m);
	double prev = INFINITY, e0 = 0.0, e = 0.0;
	for (size_t i = nb + 10; i < n; i++) {
		double zd = o[i].port_velocity / m.k1; /* body at rest (leak: < 1e-9 m/s) */
		double z = -(s.meq1 * o[i].accel_true[HAV_CH_Z] + s.c1 * zd) / s.k;
		e = 0.5 * s.meq1 * zd * zd + 0.5 * s.k * z * z;
		if (i == nb + 10)
			e0 = e;
		/* float outputs: allow rounding of ~1e-6 of the starting energy */
		cr_assert(e <= prev + 1e-6 * e0, "energy rose at sample %zu: %g -> %g", i, prev, e);
		prev = fmin(prev, e);
	}
	cr_log_info("free decay: E fell from %g J to %g J", e0, e);
	cr_assert(e0 > 0.0 && e < 1e-6 * e0, "decayed to %g of %g", e, e0);
	free(b);
	free(o);
	hav_twin_destroy(t);
}

Test(twin, actuator_moves_f_i)
{
	hav_twin_params p = given(10000.0);
	hav_twin *t = hav_twin_create(&p);
	cr_assert_not_null(t);
	hav_twin_state s0, s;
	hav_twin_state_get(t, &s0);
	static double b[3 * 1000];
	static hav_twin_out o[1000];
	hav_twin_set_pressure(t, 680.0);
	hav_twin_execute(t, b, o, 1000); /* 0.1 s = tau */
	hav_twin_state_get(t, &s);
	/* pneumatic lag: 1 - 1/e of the step after tau (to within one 2.5 ms update) */
	HAV_CHECK_DELTA(s.pressure_pa / 680.0, 1.0 - exp(-1.0), 0.02);
	for (int r = 0; r < 20; r++)
		hav_twin_execute(t, b, o, 1000);
	hav_twin_state_get(t, &s);
	HAV_CHECK_REL(s.f_i_hz, s0.f_i_hz * sqrt(p.actuator.soft_ratio), 1e-3);
	/* switch-off state: f_MT far above the unpressurised one */
	hav_twin_set_pressure(t, 40e3);
	for (int r = 0; r < 20; r++)
		hav_twin_execute(t, b, o, 1000);
	hav_twin_state_get(t, &s);
	HAV_CHECK_REL(s.f_mt_hz, s0.f_mt_hz * sqrt(p.actuator.off_ratio), 1e-3);
	HAV_CHECK_DELTA(s.command_pa, 40e3, 0.0);
	hav_twin_destroy(t);
}

Test(twin, sensor_model)
{
	hav_twin_params p = given(10000.0);
	p.sensor.noise_rms = 2.0;
	hav_twin *t = hav_twin_create(&p);
	cr_assert_not_null(t);
	size_t n = 100000;
	double *b = calloc(3 * n, sizeof *b);
	hav_twin_out *o = malloc(n * sizeof *o);
	cr_assert(b && o);
	hav_twin_execute(t, b, o, n);
	double s2 = 0.0;
	for (size_t i = 0; i < n; i++)
		s2 += (double)o[i].accel[HAV_CH_BODY_X] * o[i].accel[HAV_CH_BODY_X];
	HAV_CHECK_REL(sqrt(s2 / (double)n), 2.0, 0.02);
	hav_twin_destroy(t);
	/* clipping and a post-shock baseline offset */
	p = given(10000.0);
	p.sensor.full_scale = 50.0;
	p.sensor.dc_threshold = 80.0;
	p.sensor.dc_step = 1.0;
	p.sensor.dc_tau = 0.5;
	t = hav_twin_create(&p);
	cr_assert_not_null(t);
	memset(b, 0, 3 * n * sizeof *b);
	for (size_t i = 0; i < 5; i++)
		b[3 * i] = 100.0;
	hav_twin_execute(t, b, o, 2000);
	HAV_CHECK_DELTA(o[0].accel[HAV_CH_BODY_X], 50.0, 0.0);
	/* after the shock: 5 steps of 1 m/s^2 decaying with 0.5 s */
	HAV_CHECK_REL(o[1000].accel[HAV_CH_BODY_X], 5.0 * exp(-(1000.0 - 4.0) / 5000.0), 1e-3);
	hav_twin_destroy(t);
	free(b);
	free(o);
}

Test(twin, perturbation)
{
	hav_twin_params p = given(10000.0), q, r;
	cr_assert_eq(hav_twin_params_perturb(&p, 5, 0.0, &q), 0);
	cr_assert(memcmp(&p, &q, sizeof p) == 0);
	cr_assert_eq(hav_twin_params_perturb(&p, 5, 0.1, &q), 0);
	cr_assert_eq(hav_twin_params_perturb(&p, 5, 0.1, &r), 0);
	cr_assert(memcmp(&q, &r, sizeof q) == 0);
	cr_assert(q.plant.stiffness != p.plant.stiffness);
	cr_assert(fabs(q.plant.stiffness / p.plant.stiffness - 1.0) <= 0.1);
	cr_assert_eq(hav_twin_params_check(&q, NULL, 0), 0);
	cr_assert_eq(hav_twin_params_perturb(&p, 5, 0.6, &q), -EINVAL);
}

Test(twin, bad_arguments)
{
	char err[160];
	hav_twin_params p = given(800.0);
	errno = 0;
	cr_assert_null(hav_twin_create(&p));
	cr_assert_eq(errno, EINVAL);
	cr_assert_eq(hav_twin_params_check(&p, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "fs"), "%s", err);
	/* fs above the floor but too low for a very stiff mount */
	p = given(1000.0);
	p.mount_f_hz = 400.0;
	cr_assert_eq(hav_twin_params_check(&p, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "too low"), "%s", err);
	p = given(10000.0);
	p.plant.port_diameter = 0.1;
	cr_assert_null(hav_twin_create(&p));
	p = given(10000.0);
	p.working_axis = 3;
	cr_assert_eq(hav_twin_params_check(&p, err, sizeof err), -EINVAL);
	p = given(10000.0);
	p.sensor.noise_rms = -1.0;
	cr_assert_eq(hav_twin_params_check(&p, err, sizeof err), -EINVAL);
	cr_assert_null(hav_twin_create(NULL));
	hav_twin_destroy(NULL);
}

static void source_run(const size_t *chunks, size_t nchunks, size_t n, float *frames,
		       double *fop)
{
	hav_drill_profile dp;
	hav_drill_profile_default(&dp, 10000.0, 11);
	dp.noise_rms = 0.0;
	dp.wander = 0.1;
	dp.wander_period_s = 2.0;
	hav_twin_params p;
	hav_twin_params_default(&p, 10000.0);
	p.sensor.noise_rms = 0.5;
	hav_twin_source *s = hav_twin_source_create(&dp, &p);
	cr_assert_not_null(s);
	hav_twin_source_set_pressure(s, 200.0);
	size_t done = 0, k = 0;
	long before = hav_test_alloc_count();
	while (done < n) {
		size_t m = chunks[k++ % nchunks];
		if (m > n - done)
			m = n - done;
		hav_twin_source_execute(s, frames + HAV_CH_COUNT * done, fop + done, m);
		done += m;
	}
	cr_assert_eq(hav_test_alloc_count(), before, "source allocates on the hot path");
	hav_twin_state st;
	hav_twin_state_get(hav_twin_source_twin(s), &st);
	HAV_CHECK_DELTA(st.excitation_hz, fop[n - 1], 2.0);
	hav_twin_source_destroy(s);
}

Test(twin, source_block_size_invariant)
{
	size_t n = 20011;
	float *a = malloc(n * HAV_CH_COUNT * sizeof *a), *b = malloc(n * HAV_CH_COUNT * sizeof *b);
	double *fa = malloc(n * sizeof *fa), *fb = malloc(n * sizeof *fb);
	cr_assert(a && b && fa && fb);
	const size_t one[1] = { 20011 }, odd[4] = { 251, 7, 1000, 1 };
	source_run(one, 1, n, a, fa);
	source_run(odd, 4, n, b, fb);
	cr_assert(memcmp(a, b, n * HAV_CH_COUNT * sizeof *a) == 0);
	cr_assert(memcmp(fa, fb, n * sizeof *fa) == 0);
	HAV_CHECK_DELTA(fa[n - 1], 33.0, 4.0);
	free(a);
	free(b);
	free(fa);
	free(fb);
	hav_drill_profile dp;
	hav_drill_profile_default(&dp, 5000.0, 1);
	hav_twin_params p;
	hav_twin_params_default(&p, 10000.0);
	errno = 0;
	cr_assert_null(hav_twin_source_create(&dp, &p));
	cr_assert_eq(errno, EINVAL);
	cr_assert_null(hav_twin_source_create(NULL, &p));
	hav_twin_source_destroy(NULL);
}

/* complex amplitude of x (stride `st`) at f over n samples, by projection */
static double complex tone(const float *x, size_t st, size_t n, double f, double fs)
{
	double complex acc = 0.0;
	for (size_t i = 0; i < n; i++)
		acc += x[i * st] * cexp(-I * 2 * M_PI * f * (double)i / fs);
	return 2.0 * acc / (double)n;
}

Test(twin, drill_signal_thesis_4_7)
{
	/* thesis section 4.7 (figs. 4.28-4.29): driven by a drill signal, "the absorber attenuates
	 * more than 50 % of the drill operating frequency vibration" and "a significant amount
	 * of the vibration over the rest of the frequency spectrum". Design plant with the given
	 * damping, drill at 31 Hz without jitter (a clean line), 4 s after 1 s settling. */
	double fs = 10000.0, f = 31.0;
	size_t n0 = 10000, n = 40000;
	hav_drill_profile dp;
	hav_drill_profile_default(&dp, fs, 3);
	dp.f_op_hz = f;
	dp.jitter = 0.0;
	dp.noise_rms = 0.0;
	hav_twin_params p = given(fs);
	hav_twin_source *src = hav_twin_source_create(&dp, &p);
	cr_assert_not_null(src);
	float *fr = malloc((n0 + n) * HAV_CH_COUNT * sizeof *fr);
	cr_assert_not_null(fr);
	hav_twin_source_execute(src, fr, NULL, n0 + n);
	const float *w = fr + n0 * HAV_CH_COUNT;
	double complex h = tone(w + HAV_CH_Z, HAV_CH_COUNT, n, f, fs);
	double complex b = tone(w + HAV_CH_BODY_Z, HAV_CH_COUNT, n, f, fs);
	hav_plant_coeffs c;
	cr_assert_eq(hav_plant_coeffs_at(&p.plant, 1.0, f, 0.0, &c), 0);
	double ratio = cabs(h / b);
	cr_log_info("fundamental: body %.1f m/s^2, handle %.1f m/s^2, ratio %.3f, |T| %.3f",
		    cabs(b), cabs(h), ratio, cabs(hav_plant_transmissibility(&c, f)));
	cr_assert(ratio < 0.5, "attenuation at f_op only %.1f %%", 100 * (1 - ratio));
	/* the drill line is a pure tone here, so the ratio is T(f_op) (2 %: sensor noise and
	 * the ringing's leakage into the projection) */
	HAV_CHECK_REL(ratio, cabs(hav_plant_transmissibility(&c, f)), 0.02);
	/* broadband: r.m.s. above the fundamental's region is lower on the handle
	 * (T -> Meq3/Meq1 = 0.57 at high frequency) */
	double eh = 0.0, eb = 0.0, ph = 0.0, pb = 0.0;
	for (size_t i = 1; i < n; i++) {
		/* first difference as a crude high-pass (gain 2 sin(pi f/fs)) */
		double dh = (double)w[i * HAV_CH_COUNT + HAV_CH_Z] - ph;
		double db = (double)w[i * HAV_CH_COUNT + HAV_CH_BODY_Z] - pb;
		ph = w[i * HAV_CH_COUNT + HAV_CH_Z];
		pb = w[i * HAV_CH_COUNT + HAV_CH_BODY_Z];
		eh += dh * dh;
		eb += db * db;
	}
	cr_log_info("high-passed r.m.s. ratio handle/body %.3f", sqrt(eh / eb));
	cr_assert(sqrt(eh / eb) < 0.7);
	free(fr);
	hav_twin_source_destroy(src);
}

Test(twin, frequency_dependent_stiffness)
{
	/* with stiffness_slope the twin uses k at the excitation frequency; its sine response is
	 * T with that k (1 %, 1 deg) */
	hav_twin_params p = given(10000.0);
	p.plant.stiffness_slope = 750.0;
	p.plant.stiffness_ref_hz = 30.0;
	p.excitation_hz = 60.0;
	hav_twin *t = hav_twin_create(&p);
	cr_assert_not_null(t);
	double complex y = sine_response(t, 2, HAV_CH_Z, 60.0, 10.0, 10000.0, 1.0, 0.5);
	hav_twin_state s;
	hav_twin_state_get(t, &s);
	HAV_CHECK_REL(s.k, 128e3 + 750.0 * 30.0, 1e-12);
	hav_plant_coeffs c;
	cr_assert_eq(hav_plant_coeffs_at(&p.plant, 1.0, 60.0, 0.0, &c), 0);
	double complex tt = hav_plant_transmissibility(&c, 60.0);
	HAV_CHECK_REL(cabs(y), cabs(tt), 0.01);
	HAV_CHECK_DELTA(carg(y / tt) * 180 / M_PI, 0.0, 1.0);
	/* without an excitation frequency it follows f_I (the fixed point) */
	hav_twin_set_excitation_hz(t, 0.0);
	hav_twin_reset(t);
	p.excitation_hz = 0.0;
	hav_twin_destroy(t);
	t = hav_twin_create(&p);
	cr_assert_not_null(t);
	hav_twin_state_get(t, &s);
	HAV_CHECK_REL(s.f_i_hz, hav_plant_f_i_model(&p.plant, 1.0), 1e-9);
	hav_twin_destroy(t);
}

Test(twin, type_a_and_bad_samples)
{
	hav_twin_params p = given(10000.0);
	p.plant.type = HAV_PLANT_TYPE_A;
	p.plant.c1 = 202.0; /* type A: C1 - C3 = R c_f >= 0 */
	p.plant.c3 = 195.0;
	hav_twin *t = hav_twin_create(&p);
	cr_assert_not_null(t);
	hav_plant_coeffs c;
	cr_assert_eq(hav_plant_coeffs_at(&p.plant, 1.0, 30.0, 0.0, &c), 0);
	const double fl[3] = { 12.0, 27.0, 90.0 };
	for (int i = 0; i < 3; i++) {
		hav_twin_reset(t);
		double complex y = sine_response(t, 2, HAV_CH_Z, fl[i], 10.0, 10000.0, 1.5, 0.4);
		double complex tt = hav_plant_transmissibility(&c, fl[i]);
		HAV_CHECK_REL(cabs(y), cabs(tt), 0.01);
		HAV_CHECK_DELTA(carg(y / tt) * 180 / M_PI, 0.0, 1.0);
	}
	/* a NaN or inf in the input does not poison the state */
	double b[3 * 100] = { 0 };
	hav_twin_out o[100];
	b[3 * 10 + 2] = NAN;
	b[3 * 11 + 0] = INFINITY;
	hav_twin_execute(t, b, o, 100);
	for (int i = 0; i < 100; i++)
		for (int ch = 0; ch < HAV_CH_COUNT; ch++)
			cr_assert(isfinite(o[i].accel[ch]) && isfinite(o[i].accel_true[ch]));
	hav_twin_destroy(t);
}
