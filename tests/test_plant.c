// SPDX-License-Identifier: MIT
// Tests of the absorber plant model against the thesis's figures and closed forms.
#include <complex.h>
#include <errno.h>
#include <math.h>
#include <string.h>

#include <criterion/criterion.h>

#include "support/check.h"
#include "plant.h"

static hav_plant_params design(void)
{
	hav_plant_params p;
	hav_plant_params_default(&p);
	p.c1 = 195.0; /* thesis section 4.6 */
	p.c3 = 202.0;
	return p;
}

/* Independent closed forms (thesis eq. 4.13, 4.7), written out here, not taken from plant.c. */
static void closed(const hav_plant_params *p, double *meq1, double *meq3)
{
	double a = M_PI * p->port_diameter * p->port_diameter / 4.0;
	double b = M_PI * p->housing_diameter * p->housing_diameter / 4.0;
	double m2 = p->density * a * p->port_length;
	double m1 = p->handle_mass + p->hand_mass;
	*meq1 = m1 + ((b - a) / a) * ((b - a) / a) * m2;
	*meq3 = (b * (b - a) / (a * a)) * m2;
}

Test(plant, port_fluid_masses_thesis_5_2)
{
	/* thesis section 5.2, water mixture 1043 kg/m^3, L = 30 mm; the thesis prints 3 figures
	 * (2.4575 g is printed 2.45), so 0.5 % */
	const double dp[3] = { 0.010, 0.0125, 0.020 }, g[3] = { 2.45, 3.84, 9.83 };
	for (int i = 0; i < 3; i++) {
		hav_plant_params p = design();
		p.density = 1043.0;
		p.port_diameter = dp[i];
		hav_plant_masses m;
		cr_assert_eq(hav_plant_masses_get(&p, &m), 0);
		HAV_CHECK_REL(m.m2 * 1e3, g[i], 0.005);
	}
}

Test(plant, area_ratios_thesis_5_5)
{
	const double dp[3] = { 0.010, 0.0125, 0.020 }, r[3] = { 81.0, 51.84, 20.25 };
	for (int i = 0; i < 3; i++) {
		hav_plant_params p = design();
		p.port_diameter = dp[i];
		hav_plant_masses m;
		cr_assert_eq(hav_plant_masses_get(&p, &m), 0);
		HAV_CHECK_REL(m.area_ratio, r[i], 1e-12);
	}
}

Test(plant, design_thesis_4_7)
{
	/* Dp 20 mm, D1 90 mm, L 30 mm, water, k 128 kN/m, Ceq1 195, Ceq3 202 N*s/m, m1 = 3 kg:
	 * "isolation frequency of about 30 Hz, and a MT frequency of 22 Hz. Minimum transmissibility
	 * is about 30 %" (read off fig. 4.24, so +-0.5 Hz and +-0.05) */
	hav_plant_params p = design();
	hav_plant_coeffs c;
	cr_assert_eq(hav_plant_coeffs_at(&p, 1.0, 30.0, 0.0, &c), 0);
	HAV_CHECK_DELTA(hav_plant_f_i(&c), 30.0, 0.5);
	HAV_CHECK_DELTA(hav_plant_f_mt(&c), 22.0, 0.5);
	double tmin, ft;
	cr_assert_eq(hav_plant_t_min(&c, 5.0, 200.0, &tmin, &ft), 0);
	HAV_CHECK_DELTA(tmin, 0.30, 0.05);
	cr_assert(ft > hav_plant_f_i(&c) && ft < 1.1 * hav_plant_f_i(&c), "f(Tmin) = %g", ft);
	cr_assert(hav_plant_f_mt(&c) < hav_plant_f_i(&c)); /* section 3.4c */
}

Test(plant, closed_forms_half_percent)
{
	const double dps[3] = { 0.010, 0.0125, 0.020 };
	for (int t = 0; t < 2; t++)
		for (int i = 0; i < 3; i++) {
			hav_plant_params p = design();
			p.type = t ? HAV_PLANT_TYPE_B : HAV_PLANT_TYPE_A;
			p.port_diameter = dps[i];
			double meq1, meq3;
			closed(&p, &meq1, &meq3);
			if (!t) { /* type A (eq. 4.1): x2 = (R-1) x3 - R x1 -> Meq1 = m1 + R^2 m2 */
				double a = M_PI * p.port_diameter * p.port_diameter / 4.0;
				double r = (p.housing_diameter / p.port_diameter) *
					   (p.housing_diameter / p.port_diameter);
				meq1 = p.handle_mass + p.hand_mass +
				       r * r * p.density * a * p.port_length;
			}
			hav_plant_coeffs c;
			cr_assert_eq(hav_plant_coeffs_at(&p, 1.0, 30.0, 0.0, &c), 0);
			double k = p.stiffness;
			HAV_CHECK_REL(hav_plant_f_i(&c), sqrt(k / meq3) / (2 * M_PI), 0.005);
			HAV_CHECK_REL(hav_plant_f_mt(&c), sqrt(k / meq1) / (2 * M_PI), 0.005);
			for (double f = 5.0; f <= 500.0; f *= 1.37) {
				double w = 2 * M_PI * f;
				double mag = cabs((k + I * w * p.c3 - meq3 * w * w) /
						  (k + I * w * p.c1 - meq1 * w * w));
				HAV_CHECK_REL(cabs(hav_plant_transmissibility(&c, f)), mag, 0.005);
			}
		}
}

Test(plant, type_a_same_f_i_lower_f_mt)
{
	hav_plant_params a = design(), b = design();
	a.type = HAV_PLANT_TYPE_A;
	hav_plant_coeffs ca, cb;
	cr_assert_eq(hav_plant_coeffs_at(&a, 1.0, 30.0, 0.0, &ca), 0);
	cr_assert_eq(hav_plant_coeffs_at(&b, 1.0, 30.0, 0.0, &cb), 0);
	HAV_CHECK_REL(hav_plant_f_i(&ca), hav_plant_f_i(&cb), 1e-12);
	cr_assert(hav_plant_f_mt(&ca) < hav_plant_f_mt(&cb));
}

Test(plant, t_min_matches_brute_force)
{
	hav_plant_params p = design();
	hav_plant_coeffs c;
	cr_assert_eq(hav_plant_coeffs_at(&p, 1.0, 30.0, 0.0, &c), 0);
	double best = INFINITY;
	for (double f = 5.0; f <= 200.0; f += 1e-3)
		best = fmin(best, cabs(hav_plant_transmissibility(&c, f)));
	double tmin, ft;
	cr_assert_eq(hav_plant_t_min(&c, 5.0, 200.0, &tmin, &ft), 0);
	HAV_CHECK_REL(tmin, best, 1e-6);
}

Test(plant, no_fluid_sdof_thesis_5_5)
{
	/* no fluid: SDOF m 2.43 kg, k 100 kN/m, c 107 N*s/m; "MT frequency at about 30 Hz" (fig.
	 * 5.9, measured). The SDOF's peak is at 31.9 Hz: within 10 % of the thesis's reading. */
	hav_plant_coeffs c = { 2.43, 0.0, 100e3, 107.0, 107.0 };
	double fpk = 0.0, pk = 0.0;
	for (double f = 5.0; f <= 90.0; f += 1e-3) {
		double v = cabs(hav_plant_transmissibility(&c, f));
		if (v > pk) {
			pk = v;
			fpk = f;
		}
	}
	HAV_CHECK_REL(fpk, 30.0, 0.10);
	HAV_CHECK_REL(hav_plant_f_mt(&c), sqrt(100e3 / 2.43) / (2 * M_PI), 1e-12);
	cr_assert(isinf(hav_plant_f_i(&c)));
	/* beta = c w / k at MT (thesis eq. 5.6 gives 0.19-0.22) */
	double beta = 107.0 * 2 * M_PI * fpk / 100e3;
	cr_assert(beta > 0.19 && beta < 0.23, "beta = %g", beta);
}

Test(plant, table_4_1_fluids)
{
	/* Table 4.1: same undamped f_I and k for the four fluids, area ratios 31.64, 51.84, 73.47,
	 * 4.6: with D1 = 90 mm these are ports of 16, 12.5, 10.5 and 42 mm. */
	const char *fl[4] = { "ccl4", "water", "gasoline", "mercury" };
	const double dp[4] = { 0.016, 0.0125, 0.0105, 0.042 };
	const double ar[4] = { 31.64, 51.84, 73.47, 4.6 }, gam[4] = { 0.86, 0.85, 0.85, 0.93 };
	double fi[4], meq3[4], r[4];
	for (int i = 0; i < 4; i++) {
		hav_plant_params p = design();
		const hav_fluid *f = hav_fluid_find(fl[i]);
		cr_assert_not_null(f);
		p.density = f->density;
		p.viscosity = f->viscosity;
		p.port_diameter = dp[i];
		hav_plant_coeffs c;
		hav_plant_masses m;
		cr_assert_eq(hav_plant_coeffs_at(&p, 1.0, 30.0, 0.0, &c), 0);
		cr_assert_eq(hav_plant_masses_get(&p, &m), 0);
		HAV_CHECK_REL(m.area_ratio, ar[i], 0.005);
		fi[i] = hav_plant_f_i(&c);
		meq3[i] = m.meq3;
		r[i] = m.area_ratio;
	}
	/* "the undamped isolation frequency ... is the same": within 3 % (the thesis rounded the
	 * ports; the spread measured is 2.1 %) */
	for (int i = 1; i < 4; i++)
		HAV_CHECK_REL(fi[i], fi[1], 0.03);
	/* gamma = sqrt(Meq3/Meq1) (eq. 4.11) with Meq1 = m1 + Meq3 (R-1)/R; the thesis does not
	 * give m1 for the table: take it from the water row (3.78 kg), then the other rows must
	 * follow. Measured: ccl4 0.853, gasoline 0.849, mercury 0.912 (table 0.93; the mercury
	 * row's f_I is also the one furthest off), so 0.02. */
	double g2 = gam[1] * gam[1];
	double m1 = meq3[1] / g2 - meq3[1] * (r[1] - 1.0) / r[1];
	cr_assert(m1 > 3.0 && m1 < 4.5, "implied m1 = %g kg", m1);
	for (int i = 0; i < 4; i++) {
		double g = sqrt(meq3[i] / (m1 + meq3[i] * (r[i] - 1.0) / r[i]));
		HAV_CHECK_DELTA(g, gam[i], 0.02);
	}
}

Test(plant, latex_small_port_thesis_5_5)
{
	/* 12.5 mm port, water mixture, latex diaphragm, k 270 kN/m: "The theoretical isolation
	 * frequency was calculated to be 26 Hz" (section 5.5); 1 % */
	hav_plant_params p = design();
	p.port_diameter = 0.0125;
	p.density = 1043.0;
	p.stiffness = 270e3;
	hav_plant_coeffs c;
	cr_assert_eq(hav_plant_coeffs_at(&p, 1.0, 26.0, 0.0, &c), 0);
	HAV_CHECK_REL(hav_plant_f_i(&c), 26.0, 0.01);
	cr_assert(hav_plant_f_mt(&c) < 26.0);
}

Test(plant, ring_stiffness)
{
	/* narrow ring -> guided-clamped beam of width 2 pi rb: k = 12 D 2 pi rb / w^3 */
	double e = 1.4e6, nu = 0.48, t = 0.01, rb = 0.045, w = 2e-4;
	double d = e * t * t * t / (12.0 * (1.0 - nu * nu));
	HAV_CHECK_REL(hav_plant_ring_stiffness(rb + w, rb, t, e, nu),
		      12.0 * d * 2 * M_PI * rb / (w * w * w), 0.01);
	/* plate stiffness scales with t^3 exactly and with E/(1-nu^2) */
	double k1 = hav_plant_ring_stiffness(0.0618, rb, t, e, nu);
	HAV_CHECK_REL(hav_plant_ring_stiffness(0.0618, rb, 2 * t, e, nu), 8 * k1, 1e-9);
	HAV_CHECK_REL(hav_plant_ring_stiffness(0.0618, rb, t, 2 * e, nu), 2 * k1, 1e-9);
	/* the default ring is sized for the design's 128 kN/m (thesis section 4.6) */
	HAV_CHECK_REL(k1, 128e3, 0.02);
	cr_assert(hav_plant_ring_stiffness(0.06, rb, t, e, nu) >
		  hav_plant_ring_stiffness(0.07, rb, t, e, nu));
	cr_assert(isnan(hav_plant_ring_stiffness(0.04, 0.045, t, e, nu)));
	cr_assert(isnan(hav_plant_ring_stiffness(0.06, 0.045, 0.0, e, nu)));
	cr_assert(isnan(hav_plant_ring_stiffness(0.06, 0.045, t, e, 0.5)));
	/* modelled k = ring + diaphragm */
	hav_plant_params p = design();
	p.stiffness = 0.0;
	p.diaphragm_stiffness = 100e3;
	HAV_CHECK_REL(hav_plant_stiffness(&p), k1 + 100e3, 1e-12);
}

Test(plant, fluid_damping_laminar_and_rao)
{
	hav_plant_params p = design();
	/* laminar limit: wall shear only, c = 32 mu L / Dp^2 * a = 8 pi mu L (eq. 10.57) plus
	 * minor losses that vanish with the velocity */
	double re;
	double c0 = hav_plant_fluid_damping(&p, 1e-6, &re);
	cr_assert(re < 2100.0);
	HAV_CHECK_REL(c0, 8 * M_PI * p.viscosity * p.port_length, 1e-3);
	/* Rao (eq. 10.67): the equivalent viscous c dissipates per cycle what F = q v|v| does,
	 * pi c w X^2 = (8/3) q w^2 X^3; check the minor-loss share by numerical integration */
	double v = 2.0, w = 2 * M_PI * 30.0, x = v / w;
	double s = 1.0 - (p.port_diameter / p.housing_diameter) *
			     (p.port_diameter / p.housing_diameter);
	double a = M_PI * p.port_diameter * p.port_diameter / 4.0;
	double q = (s * s + 0.42 * s) * 0.5 * p.density * a;
	double ediss = 0.0;
	int n = 100000;
	for (int i = 0; i < n; i++) {
		double vt = v * cos(2 * M_PI * (i + 0.5) / n);
		ediss += q * fabs(vt) * vt * vt * (2 * M_PI / w) / n;
	}
	double c_minor = ediss / (M_PI * w * x * x);
	double rey;
	double c = hav_plant_fluid_damping(&p, v, &rey);
	double f_t = 0.316 * pow(rey, -0.25);
	double c_fric = 8.0 / (3.0 * M_PI) * f_t * (p.port_length / p.port_diameter) * 0.5 *
			p.density * a * v;
	HAV_CHECK_REL(c - c_fric, c_minor, 1e-4);
	/* damping grows with amplitude */
	cr_assert(hav_plant_fluid_damping(&p, 3.0, NULL) > c);
}

Test(plant, damping_model_thesis_4_6_and_5_7)
{
	/* The thesis computed Ceq1 = 195, Ceq3 = 202 N*s/m (section 4.6) and "200 Ns/m for an
	 * amplitude of 0.5 mm and 245 Ns/m for an amplitude of 0.75 mm" (section 5.7) with k =
	 * 128 kN/m; it does not say which beta or frequency. beta = 0.12 at 30 Hz reproduces all
	 * three within 3 %; the measured beta (0.19-0.22) gives ~250 N*s/m at 0.5 mm. */
	hav_plant_params p;
	hav_plant_params_default(&p);
	p.beta = 0.12;
	hav_plant_damping d5, d75;
	cr_assert_eq(hav_plant_damping_model(&p, 128e3, 30.0, 0.5e-3, &d5), 0);
	cr_assert_eq(hav_plant_damping_model(&p, 128e3, 30.0, 0.75e-3, &d75), 0);
	HAV_CHECK_REL(d5.c1, 195.0, 0.03);
	HAV_CHECK_REL(d5.c3, 202.0, 0.03);
	HAV_CHECK_REL(d5.c1, 200.0, 0.03);
	HAV_CHECK_REL(d75.c1, 245.0, 0.03);
	cr_assert(d5.reynolds > 2300.0, "turbulent in the port: Re = %g", d5.reynolds);
	/* self-consistency of the iteration: v2 = w X3 |R - (R-1) T| at the final coefficients */
	hav_plant_masses m;
	hav_plant_masses_get(&p, &m);
	hav_plant_coeffs c = { m.meq1, m.meq3, 128e3, d5.c1, d5.c3 };
	double complex t = hav_plant_transmissibility(&c, 30.0);
	HAV_CHECK_REL(d5.v2_amp, 2 * M_PI * 30.0 * 0.5e-3 * cabs(m.k3 + m.k1 * t), 1e-6);
	/* structural part is beta k / w (eq. 4.6) */
	HAV_CHECK_REL(d5.c_structural, 0.12 * 128e3 / (2 * M_PI * 30.0), 1e-12);
	/* type B mapping: C3 - C1 = (R-1) c_f */
	HAV_CHECK_REL(d5.c3 - d5.c1, (m.area_ratio - 1.0) * d5.c_fluid, 1e-9);
}

Test(plant, modelled_t_min)
{
	hav_plant_params p;
	hav_plant_params_default(&p);
	double tmin, ft;
	cr_assert_eq(hav_plant_t_min_model(&p, 1.0, 0.5e-3, 5.0, 100.0, &tmin, &ft), 0);
	cr_assert(tmin > 0.2 && tmin < 0.5, "T_min = %g", tmin);
	cr_assert(ft > 28.0 && ft < 36.0, "at %g Hz", ft);
	/* more damping at larger amplitude -> shallower notch */
	double tmin2, ft2;
	cr_assert_eq(hav_plant_t_min_model(&p, 1.0, 1.5e-3, 5.0, 100.0, &tmin2, &ft2), 0);
	cr_assert(tmin2 > tmin);
}

Test(plant, fluids)
{
	size_t n = 0;
	const hav_fluid *t = hav_fluid_table(&n);
	cr_assert(n >= 6 && t);
	HAV_CHECK_DELTA(hav_fluid_find("water-mix")->density, 1043.0, 0.0);
	HAV_CHECK_DELTA(hav_fluid_find("spirits")->density, 840.0, 0.0);
	cr_assert_null(hav_fluid_find("beer"));
	cr_assert_null(hav_fluid_find(NULL));
}

Test(plant, bad_arguments)
{
	char err[128];
	hav_plant_params p = design();
	cr_assert_eq(hav_plant_params_check(&p, err, sizeof err), 0);
	cr_assert_eq(hav_plant_params_check(NULL, err, sizeof err), -EINVAL);
	p.port_diameter = 0.09;
	cr_assert_eq(hav_plant_params_check(&p, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "port_diameter"), "%s", err);
	p = design();
	p.handle_mass = -1.0;
	cr_assert_eq(hav_plant_params_check(&p, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "handle_mass"), "%s", err);
	p = design();
	p.port_length = 0.0;
	cr_assert_eq(hav_plant_params_check(&p, err, sizeof err), -EINVAL);
	p = design();
	p.density = NAN;
	cr_assert_eq(hav_plant_params_check(&p, err, sizeof err), -EINVAL);
	p = design();
	p.c3 = 0.0; /* only one of the pair */
	cr_assert_eq(hav_plant_params_check(&p, err, sizeof err), -EINVAL);
	p = design();
	p.type = 7;
	cr_assert_eq(hav_plant_params_check(&p, err, sizeof err), -EINVAL);
	p = design();
	p.stiffness = 0.0;
	p.ring_inner_radius = 0.07;
	cr_assert_eq(hav_plant_params_check(&p, err, sizeof err), -EINVAL);
	p = design();
	hav_plant_masses m;
	hav_plant_coeffs c;
	hav_plant_damping d;
	cr_assert_eq(hav_plant_masses_get(&p, NULL), -EINVAL);
	cr_assert_eq(hav_plant_coeffs_at(&p, 0.0, 30.0, 0.0, &c), -EINVAL);
	cr_assert_eq(hav_plant_coeffs_at(&p, 1.0, -1.0, 0.0, &c), -EINVAL);
	cr_assert_eq(hav_plant_damping_model(&p, 128e3, 30.0, -1.0, &d), -EINVAL);
	cr_assert_eq(hav_plant_damping_at(&p, 0.0, 30.0, 1.0, &d), -EINVAL);
	cr_assert(isnan(hav_plant_fluid_damping(&p, -1.0, NULL)));
	double tm, ft;
	hav_plant_coeffs_at(&p, 1.0, 30.0, 0.0, &c);
	cr_assert_eq(hav_plant_t_min(&c, 50.0, 10.0, &tm, &ft), -EINVAL);
	cr_assert_eq(hav_plant_t_min(NULL, 5.0, 10.0, &tm, &ft), -EINVAL);
	p.port_diameter = 0.1;
	cr_assert_eq(hav_plant_masses_get(&p, &m), -EINVAL);
	cr_assert_eq(hav_plant_t_min_model(&p, 1.0, 0.0, 5.0, 50.0, &tm, &ft), -EINVAL);
}

Test(plant, frequency_dependent_stiffness)
{
	/* thesis fig. 5.10: ~30 kN/m more over 40 Hz -> 750 N/m per Hz about 30 Hz */
	hav_plant_params p = design();
	HAV_CHECK_DELTA(hav_plant_stiffness_at(&p, 70.0), 128e3, 0.0); /* slope 0: constant */
	hav_plant_masses m;
	hav_plant_masses_get(&p, &m);
	HAV_CHECK_REL(hav_plant_f_i_model(&p, 1.0), sqrt(128e3 / m.meq3) / (2 * M_PI), 1e-12);
	HAV_CHECK_REL(hav_plant_f_mt_model(&p, 1.0), sqrt(128e3 / m.meq1) / (2 * M_PI), 1e-12);
	p.stiffness_slope = 750.0;
	p.stiffness_ref_hz = 10.0;
	HAV_CHECK_REL(hav_plant_stiffness_at(&p, 50.0), 128e3 + 30e3, 1e-12);
	HAV_CHECK_REL(hav_plant_stiffness_at(&p, -1e6), 0.2 * 128e3, 1e-12);
	double fi = hav_plant_f_i_model(&p, 1.0);
	HAV_CHECK_REL(fi, sqrt(hav_plant_stiffness_at(&p, fi) / m.meq3) / (2 * M_PI), 1e-9);
	cr_assert(fi > sqrt(128e3 / m.meq3) / (2 * M_PI));
	double fa = hav_plant_f_i_model(&p, 1.5);
	HAV_CHECK_REL(fa, sqrt(1.5 * hav_plant_stiffness_at(&p, fa) / m.meq3) / (2 * M_PI), 1e-9);
	hav_plant_coeffs c;
	cr_assert_eq(hav_plant_coeffs_at(&p, 1.0, 50.0, 0.0, &c), 0);
	HAV_CHECK_REL(c.k, 158e3, 1e-12);
	p.stiffness_slope = -1.0;
	cr_assert_eq(hav_plant_params_check(&p, NULL, 0), -EINVAL);
	p.stiffness_slope = 0.0;
	p.stiffness_ref_hz = 0.0;
	cr_assert_eq(hav_plant_params_check(&p, NULL, 0), -EINVAL);
	cr_assert(isnan(hav_plant_f_i_model(&p, 1.0)));
}

/* hav_plant_k_least_t: the closed-form root against a fine grid over k of |T(f)| with
 * K = k (1 + i beta) and fixed port damping, over beta, port damping and frequency; and the
 * least |T| lies below the undamped tuning k = Meq3 w^2 (f_I < f) by a real margin. */
Test(plant, k_least_t_matches_grid)
{
	const double meq1 = 6.64, meq3 = 3.83;
	const double betas[] = { 0.0, 0.1, 0.2, 0.3 }, cfs[] = { 0.0, 60.0, 150.0, 300.0 };
	const double fs[] = { 25.0, 33.0, 55.0 };
	for (size_t ib = 0; ib < 4; ib++)
		for (size_t ic = 0; ic < 4; ic++)
			for (size_t jf = 0; jf < 3; jf++) {
				double beta = betas[ib], c1f = cfs[ic], c3f = 1.05 * cfs[ic];
				double f = fs[jf], w = 2.0 * M_PI * f, ki = meq3 * w * w, tm = NAN;
				double k = hav_plant_k_least_t(meq1, meq3, c1f, c3f, beta, f, &tm);
				double best = INFINITY, bk = NAN;
				for (double r = 0.36; r <= 1.44; r += 1e-5) {
					double complex kk = r * ki * (1.0 + I * beta);
					double t = cabs((kk - meq3 * w * w + I * w * c3f) /
							(kk - meq1 * w * w + I * w * c1f));
					if (t < best) {
						best = t;
						bk = r * ki;
					}
				}
				HAV_CHECK_REL(k, bk, 2e-4, "beta %g c %g f %g", beta, c1f, f);
				HAV_CHECK_DELTA(tm, best, 1e-9 + 1e-9 * best, "beta %g c %g f %g", beta,
						c1f, f);
				if (beta == 0.2 && c1f == 150.0 && f == 33.0) {
					double t_i = cabs((ki * (1.0 + 0.2 * I) - meq3 * w * w +
							   I * w * c3f) /
							  (ki * (1.0 + 0.2 * I) - meq1 * w * w +
							   I * w * c1f));
					cr_assert(sqrt(k / ki) < 0.92, "f_I/f %g", sqrt(k / ki));
					cr_assert(20.0 * log10(t_i / tm) > 1.0, "gain %g dB",
						  20.0 * log10(t_i / tm));
				}
			}
	cr_assert(isnan(hav_plant_k_least_t(0.0, meq3, 0.0, 0.0, 0.2, 33.0, NULL)));
	cr_assert(isnan(hav_plant_k_least_t(meq1, meq3, -1.0, 0.0, 0.2, 33.0, NULL)));
	cr_assert(isnan(hav_plant_k_least_t(meq1, meq3, 0.0, 0.0, 1.5, 33.0, NULL)));
	cr_assert(isnan(hav_plant_k_least_t(meq1, meq3, 0.0, 0.0, 0.2, NAN, NULL)));
}

static double parabola(const void *ctx, double x)
{
	double x0 = *(const double *)ctx;
	return 2.0 + (x - x0) * (x - x0);
}

/* the shared search: a coarse grid finds the cell, golden section the point */
Test(plant, minimise_grid_then_golden)
{
	double x0 = 0.7371, v = NAN, x = NAN;
	cr_assert_eq(hav_plant_minimise(parabola, &x0, 0.585, 1.0, 24, &v, &x), 0);
	HAV_CHECK_DELTA(x, x0, 1e-6);
	HAV_CHECK_DELTA(v, 2.0, 1e-12);
	x0 = 0.2; /* outside: the nearer end */
	cr_assert_eq(hav_plant_minimise(parabola, &x0, 0.585, 1.0, 24, &v, &x), 0);
	HAV_CHECK_DELTA(x, 0.585, 1e-6);
	cr_assert_eq(hav_plant_minimise(parabola, &x0, 1.0, 1.0, 24, &v, &x), -EINVAL);
	cr_assert_eq(hav_plant_minimise(parabola, &x0, 0.0, 1.0, 1, &v, &x), -EINVAL);
	cr_assert_eq(hav_plant_minimise(NULL, &x0, 0.0, 1.0, 24, &v, &x), -EINVAL);
}
