// SPDX-License-Identifier: MIT
// Liquid-inertia absorber plant: geometry -> equivalent masses, stiffness, damping, T(w).
#include "plant.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

/* Viscosities and densities at ~20 C from White, Fluid Mechanics, table A.3 (the thesis's
 * source for fluid data); water-mix and spirits densities are the thesis's measurements. */
static const hav_fluid fluids[] = {
	{ "water", 1000.0, 1.0e-3 },
	{ "water-mix", 1043.0, 1.2e-3 },
	{ "spirits", 840.0, 1.2e-3 },
	{ "ccl4", 1590.0, 9.58e-4 },
	{ "gasoline", 680.0, 2.92e-4 },
	{ "mercury", 13550.0, 1.56e-3 },
};

const hav_fluid *hav_fluid_table(size_t *n)
{
	if (n)
		*n = sizeof fluids / sizeof fluids[0];
	return fluids;
}

const hav_fluid *hav_fluid_find(const char *name)
{
	if (!name)
		return NULL;
	for (size_t i = 0; i < sizeof fluids / sizeof fluids[0]; i++)
		if (strcmp(fluids[i].name, name) == 0)
			return &fluids[i];
	return NULL;
}

void hav_plant_params_default(hav_plant_params *p)
{
	memset(p, 0, sizeof *p);
	p->type = HAV_PLANT_TYPE_B;
	p->port_diameter = 0.020;
	p->housing_diameter = 0.090;
	p->port_length = 0.030;
	p->density = 1000.0;
	p->viscosity = 1.0e-3;
	p->handle_mass = 1.689;
	p->hand_mass = 1.311;
	p->stiffness = 128e3;
	p->diaphragm_stiffness = 0.0;
	p->stiffness_slope = 0.0;
	p->stiffness_ref_hz = 30.0;
	p->ring_outer_radius = 0.0618;
	p->ring_inner_radius = 0.045;
	p->ring_thickness = 0.010;
	p->ring_modulus = 1.4e6;
	p->ring_poisson = 0.48;
	p->c1 = 0.0;
	p->c3 = 0.0;
	p->beta = 0.2;
}

static int fail(char *err, size_t errlen, const char *msg)
{
	if (err && errlen)
		snprintf(err, errlen, "%s", msg);
	return -EINVAL;
}

static int pos(double v) { return isfinite(v) && v > 0.0; }
static int nonneg(double v) { return isfinite(v) && v >= 0.0; }

int hav_plant_params_check(const hav_plant_params *p, char *err, size_t errlen)
{
	if (!p)
		return fail(err, errlen, "plant: no parameters");
	if (p->type != HAV_PLANT_TYPE_A && p->type != HAV_PLANT_TYPE_B)
		return fail(err, errlen, "type: must be A or B");
	if (!pos(p->port_diameter))
		return fail(err, errlen, "port_diameter: must be a positive length in m");
	if (!pos(p->housing_diameter))
		return fail(err, errlen, "housing_diameter: must be a positive length in m");
	if (p->port_diameter >= p->housing_diameter)
		return fail(err, errlen, "port_diameter: must be smaller than housing_diameter");
	if (!pos(p->port_length))
		return fail(err, errlen, "port_length: must be a positive length in m");
	if (!pos(p->density))
		return fail(err, errlen, "density: must be positive (kg/m^3)");
	if (!pos(p->viscosity))
		return fail(err, errlen, "viscosity: must be positive (Pa*s)");
	if (!pos(p->handle_mass))
		return fail(err, errlen, "handle_mass: must be a positive mass in kg");
	if (!nonneg(p->hand_mass))
		return fail(err, errlen, "hand_mass: must be >= 0 kg");
	if (!nonneg(p->stiffness))
		return fail(err, errlen, "stiffness: must be > 0 N/m (or 0 = modelled)");
	if (!nonneg(p->diaphragm_stiffness))
		return fail(err, errlen, "diaphragm_stiffness: must be >= 0 N/m");
	if (!nonneg(p->stiffness_slope))
		return fail(err, errlen, "stiffness_slope: must be >= 0 N/m per Hz");
	if (!pos(p->stiffness_ref_hz))
		return fail(err, errlen, "stiffness_ref_hz: must be > 0 Hz");
	if (p->stiffness == 0.0) {
		if (!pos(p->ring_inner_radius) || !pos(p->ring_outer_radius) ||
		    p->ring_inner_radius >= p->ring_outer_radius)
			return fail(err, errlen, "ring radii: need 0 < inner < outer (m)");
		if (!pos(p->ring_thickness))
			return fail(err, errlen, "ring_thickness: must be positive (m)");
		if (!pos(p->ring_modulus))
			return fail(err, errlen, "ring_modulus: must be positive (Pa)");
		if (!(p->ring_poisson >= 0.0 && p->ring_poisson < 0.5))
			return fail(err, errlen, "ring_poisson: must be in [0, 0.5)");
	}
	if (!nonneg(p->c1) || !nonneg(p->c3))
		return fail(err, errlen, "c1/c3: must be >= 0 N*s/m");
	if ((p->c1 > 0.0) != (p->c3 > 0.0))
		return fail(err, errlen, "c1/c3: give both (damping given) or neither (modelled)");
	if (!(p->beta >= 0.0 && p->beta <= 1.0))
		return fail(err, errlen, "beta: must be in [0, 1]");
	return 0;
}

int hav_plant_damping_given(const hav_plant_params *p) { return p->c1 > 0.0 && p->c3 > 0.0; }

/*
 * Thesis appendix I. With Q_r = -Q1 rb / r (eq. 10.50) in Q_r = -D d/dr[(1/r) d/dr(r dw/dr)]
 * (eq. 10.51), w = (Q1 rb r^2 / 4D)(ln r - 1) + c1 r^2/4 + c2 ln r + c3 (eq. 10.52); the
 * conditions w'(ra) = 0, w'(rb) = 0 (eq. 10.53) fix c1, c2, and k = 2 pi rb Q1 / |w(rb) - w(ra)|
 * (eq. 10.54). ln r is taken as ln(r/ra): the difference is absorbed by c1 and c3, and it keeps
 * the 2x2 system well conditioned.
 */
double hav_plant_ring_stiffness(double ra, double rb, double t, double e, double nu)
{
	if (!pos(ra) || !pos(rb) || rb >= ra || !pos(t) || !pos(e) || !(nu >= 0.0 && nu < 0.5))
		return NAN;
	double d = e * t * t * t / (12.0 * (1.0 - nu * nu));
	double k0 = rb / d; /* Q1 = 1 N/m */
	double lb = log(rb / ra);
	/* w'(r) = k0 (r/2 ln(r/ra) - r/4) + c1 r/2 + c2/r */
	double a11 = ra / 2.0, a12 = 1.0 / ra, b1 = k0 * ra / 4.0;
	double a21 = rb / 2.0, a22 = 1.0 / rb, b2 = -k0 * (rb / 2.0 * lb - rb / 4.0);
	double det = a11 * a22 - a12 * a21;
	double c1 = (b1 * a22 - a12 * b2) / det;
	double c2 = (a11 * b2 - a21 * b1) / det;
	double wb = k0 * rb * rb / 4.0 * (lb - 1.0) + c1 * rb * rb / 4.0 + c2 * lb;
	double wa = k0 * ra * ra / 4.0 * (-1.0) + c1 * ra * ra / 4.0;
	return 2.0 * M_PI * rb / fabs(wb - wa);
}

double hav_plant_stiffness(const hav_plant_params *p)
{
	if (p->stiffness > 0.0)
		return p->stiffness;
	return hav_plant_ring_stiffness(p->ring_outer_radius, p->ring_inner_radius,
					p->ring_thickness, p->ring_modulus, p->ring_poisson) +
	       p->diaphragm_stiffness;
}

/* Thesis fig. 5.10 / section 5.5: the rubber's dynamic stiffness rises with frequency
 * ("about 30 kN/m over a frequency range of 40 Hz"); linear about the reference. */
double hav_plant_stiffness_at(const hav_plant_params *p, double f_hz)
{
	double k = hav_plant_stiffness(p);
	return fmax(0.2 * k, k + p->stiffness_slope * (f_hz - p->stiffness_ref_hz));
}

static double fixed_point(const hav_plant_params *p, double k_ratio, double mass)
{
	if (!pos(k_ratio) || !pos(mass))
		return NAN;
	/* f = sqrt(k(f) r / M) / 2 pi is a contraction for any slope a real rubber has */
	double f = sqrt(hav_plant_stiffness(p) * k_ratio / mass) / (2.0 * M_PI);
	for (int i = 0; i < 100; i++) {
		double g = sqrt(hav_plant_stiffness_at(p, f) * k_ratio / mass) / (2.0 * M_PI);
		if (fabs(g - f) <= 1e-12 * f) {
			f = g;
			break;
		}
		f = g;
	}
	return f;
}

double hav_plant_f_i_model(const hav_plant_params *p, double k_ratio)
{
	hav_plant_masses m;
	if (hav_plant_masses_get(p, &m) != 0)
		return NAN;
	return fixed_point(p, k_ratio, m.meq3);
}

double hav_plant_f_mt_model(const hav_plant_params *p, double k_ratio)
{
	hav_plant_masses m;
	if (hav_plant_masses_get(p, &m) != 0)
		return NAN;
	return fixed_point(p, k_ratio, m.meq1);
}

/*
 * Equivalent masses by Lagrange (thesis appendix E/H). Continuity gives x2 = k3 x3 + k1 x1:
 *   type A (eq. 4.1):  k3 = (b-a)/a = R-1,  k1 = -b/a = -R
 *   type B (eq. 4.2):  k3 = b/a = R,        k1 = -(b-a)/a = -(R-1)
 * With E_k = 1/2 m1 x1'^2 + 1/2 m2 x2'^2 (eq. 10.36, with the square 10.37 lacks),
 * E_p = 1/2 k (x1-x3)^2 and the dissipation 1/2 c_s (x1'-x3')^2 + 1/2 c_f x2'^2:
 *   (m1 + k1^2 m2) x1'' + (c_s + k1^2 c_f) x1' + k x1
 *       = -k1 k3 m2 x3'' + (c_s - k1 k3 c_f) x3' + k x3
 * so Meq1 = m1 + k1^2 m2, Meq3 = -k1 k3 m2 = R(R-1) m2 for both types:
 *   type B: Meq1 = m1 + ((b-a)/a)^2 m2, Meq3 = (b(b-a)/a^2) m2      (thesis eq. 4.13)
 *   type A: Meq1 = m1 + (b/a)^2 m2,     Meq3 = (b(b-a)/a^2) m2
 * The isolation frequency is the same, type A's f_MT is lower (thesis section 4, fig. 4.2).
 */
int hav_plant_masses_get(const hav_plant_params *p, hav_plant_masses *m)
{
	if (!m || hav_plant_params_check(p, NULL, 0) != 0)
		return -EINVAL;
	m->port_area = M_PI * p->port_diameter * p->port_diameter / 4.0;
	m->housing_area = M_PI * p->housing_diameter * p->housing_diameter / 4.0;
	double r = m->housing_area / m->port_area;
	m->area_ratio = r;
	if (p->type == HAV_PLANT_TYPE_A) {
		m->k3 = r - 1.0;
		m->k1 = -r;
	} else {
		m->k3 = r;
		m->k1 = -(r - 1.0);
	}
	m->m1 = p->handle_mass + p->hand_mass;
	m->m2 = p->density * m->port_area * p->port_length; /* thesis eq. 5.1 */
	m->meq1 = m->m1 + m->k1 * m->k1 * m->m2;
	m->meq3 = -m->k1 * m->k3 * m->m2;
	return 0;
}

/*
 * Port losses (thesis appendix J) as forces on the fluid column, F = dP * a. The thesis
 * multiplies the friction pressure drop by the wetted wall area pi Dp L (eq. 10.58, 10.61);
 * the force the wall shear exerts on the column is dP * a (tau_w pi Dp L = dP pi Dp^2/4), which
 * is what is used here. Friction: Darcy f = 64/Re laminar (eq. 10.55-10.57), f = 0.316 Re^-1/4
 * turbulent (Blasius; eq. 10.59-10.61 with the exponent's sign restored), linear blend of the
 * damping between Re 2100 and 2300. Minor losses K_SE = (1-Dp^2/D1^2)^2 and
 * K_SC = 0.42(1-Dp^2/D1^2) (eq. 10.62-10.63); each half cycle passes one contraction and one
 * expansion, so both act on every stroke. Quadratic forces F = q x'^2 become
 * c = 8/(3 pi) q w X (Rao; eq. 10.67) with wX the velocity amplitude.
 */
double hav_plant_fluid_damping(const hav_plant_params *p, double v2_amp, double *re)
{
	if (hav_plant_params_check(p, NULL, 0) != 0 || !nonneg(v2_amp))
		return NAN;
	double dp = p->port_diameter, a = M_PI * dp * dp / 4.0;
	double rey = p->density * v2_amp * dp / p->viscosity; /* thesis eq. 10.56 */
	if (re)
		*re = rey;
	double rao = 8.0 / (3.0 * M_PI);
	double c_lam = 8.0 * M_PI * p->viscosity * p->port_length; /* 32 mu L / Dp^2 * a */
	double c_fric;
	if (rey <= 2100.0) {
		c_fric = c_lam;
	} else {
		double f_t = 0.316 * pow(rey, -0.25);
		double c_turb = rao * f_t * (p->port_length / dp) * 0.5 * p->density * a * v2_amp;
		if (rey >= 2300.0) {
			c_fric = c_turb;
		} else {
			double u = (rey - 2100.0) / 200.0;
			c_fric = (1.0 - u) * c_lam + u * c_turb;
		}
	}
	double s = 1.0 - dp * dp / (p->housing_diameter * p->housing_diameter);
	double k_minor = s * s + 0.42 * s;
	double c_minor = rao * k_minor * 0.5 * p->density * a * v2_amp; /* eq. 10.66 */
	return c_fric + c_minor;
}

int hav_plant_damping_at(const hav_plant_params *p, double k, double f_hz, double v2_amp,
			 hav_plant_damping *d)
{
	hav_plant_masses m;
	if (!d || !pos(k) || !pos(f_hz) || !nonneg(v2_amp) || hav_plant_masses_get(p, &m) != 0)
		return -EINVAL;
	double w = 2.0 * M_PI * f_hz;
	d->c_structural = p->beta * k / w; /* thesis eq. 4.6 */
	d->c_fluid = hav_plant_fluid_damping(p, v2_amp, &d->reynolds);
	d->v2_amp = v2_amp;
	d->iterations = 0;
	/* Rayleigh 1/2 c_f x2'^2 mapped through the continuity equation (see masses_get) */
	d->c1 = d->c_structural + m.k1 * m.k1 * d->c_fluid;
	d->c3 = d->c_structural - m.k1 * m.k3 * d->c_fluid;
	return 0;
}

int hav_plant_damping_model(const hav_plant_params *p, double k, double f_hz, double x3_amp,
			    hav_plant_damping *d)
{
	hav_plant_masses m;
	if (!d || !pos(k) || !pos(f_hz) || !nonneg(x3_amp) || hav_plant_masses_get(p, &m) != 0)
		return -EINVAL;
	double w = 2.0 * M_PI * f_hz;
	/* start from a rigid handle (x1 = x3): x2 = (k1 + k3) x3 */
	double v2 = w * x3_amp * fabs(m.k1 + m.k3);
	int it;
	for (it = 1; it <= 200; it++) {
		hav_plant_damping_at(p, k, f_hz, v2, d);
		hav_plant_coeffs c = { m.meq1, m.meq3, k, d->c1, d->c3 };
		double complex t = hav_plant_transmissibility(&c, f_hz);
		double v_new = w * x3_amp * cabs(m.k3 + m.k1 * t);
		/* damped fixed point: c_f grows with v2, which lowers v2 near f_I */
		double v_next = 0.5 * (v2 + v_new);
		if (fabs(v_next - v2) <= 1e-10 * (1.0 + v2)) {
			v2 = v_next;
			break;
		}
		v2 = v_next;
	}
	hav_plant_damping_at(p, k, f_hz, v2, d);
	d->iterations = it > 200 ? 200 : it;
	return 0;
}

int hav_plant_coeffs_at(const hav_plant_params *p, double k_ratio, double f_hz, double x3_amp,
			hav_plant_coeffs *c)
{
	hav_plant_masses m;
	if (!c || !pos(k_ratio) || !pos(f_hz) || hav_plant_masses_get(p, &m) != 0)
		return -EINVAL;
	double k = hav_plant_stiffness_at(p, f_hz) * k_ratio;
	if (!pos(k))
		return -EINVAL;
	c->meq1 = m.meq1;
	c->meq3 = m.meq3;
	c->k = k;
	if (hav_plant_damping_given(p)) {
		c->c1 = p->c1;
		c->c3 = p->c3;
		return 0;
	}
	hav_plant_damping d;
	int rc = hav_plant_damping_model(p, k, f_hz, x3_amp, &d);
	if (rc)
		return rc;
	c->c1 = d.c1;
	c->c3 = d.c3;
	return 0;
}

double complex hav_plant_transmissibility(const hav_plant_coeffs *c, double f_hz)
{
	double w = 2.0 * M_PI * f_hz;
	/* thesis eq. 4.7 / 10.42 */
	double complex num = c->k - c->meq3 * w * w + I * w * c->c3;
	double complex den = c->k - c->meq1 * w * w + I * w * c->c1;
	return num / den;
}

double hav_plant_f_i(const hav_plant_coeffs *c)
{
	if (!(c->meq3 > 0.0))
		return INFINITY;
	return sqrt(c->k / c->meq3) / (2.0 * M_PI);
}

double hav_plant_f_mt(const hav_plant_coeffs *c) { return sqrt(c->k / c->meq1) / (2.0 * M_PI); }

static double mag_fixed(const void *ctx, double f)
{
	return cabs(hav_plant_transmissibility((const hav_plant_coeffs *)ctx, f));
}

struct model_ctx {
	const hav_plant_params *p;
	double k_ratio, x3_amp;
};

static double mag_model(const void *ctx, double f)
{
	const struct model_ctx *m = ctx;
	hav_plant_coeffs c;
	if (hav_plant_coeffs_at(m->p, m->k_ratio, f, m->x3_amp, &c) != 0)
		return NAN;
	return cabs(hav_plant_transmissibility(&c, f));
}

int hav_plant_minimise(hav_plant_fn fn, const void *ctx, double lo, double hi, int n,
		       double *v_min, double *x_min)
{
	if (!fn || !v_min || !x_min || !isfinite(lo) || !(hi > lo) || !isfinite(hi) || n < 2)
		return -EINVAL;
	double step = (hi - lo) / n, best = INFINITY, fbest = lo;
	for (int i = 0; i <= n; i++) {
		double f = lo + step * i, v = fn(ctx, f);
		if (v < best) {
			best = v;
			fbest = f;
		}
	}
	if (!isfinite(best))
		return -EINVAL;
	/* golden section on the bracketing cells */
	double a = fmax(lo, fbest - step), b = fmin(hi, fbest + step);
	const double g = 0.5 * (sqrt(5.0) - 1.0);
	double x1 = b - g * (b - a), x2 = a + g * (b - a);
	double f1 = fn(ctx, x1), f2 = fn(ctx, x2);
	for (int i = 0; i < 80 && b - a > 1e-9 * b; i++) {
		if (f1 < f2) {
			b = x2; x2 = x1; f2 = f1;
			x1 = b - g * (b - a); f1 = fn(ctx, x1);
		} else {
			a = x1; x1 = x2; f1 = f2;
			x2 = a + g * (b - a); f2 = fn(ctx, x2);
		}
	}
	double fm = 0.5 * (a + b), vm = fn(ctx, fm);
	if (vm < best) {
		best = vm;
		fbest = fm;
	}
	*v_min = best;
	*x_min = fbest;
	return 0;
}

/* |T| over frequency: 400 grid cells (the notch is a few per cent of the range wide) */
static int minimise(hav_plant_fn fn, const void *ctx, double lo, double hi, double *t_min,
		    double *f_at)
{
	if (!pos(lo))
		return -EINVAL;
	return hav_plant_minimise(fn, ctx, lo, hi, 400, t_min, f_at);
}

int hav_plant_t_min(const hav_plant_coeffs *c, double f_lo, double f_hi, double *t_min,
		    double *f_hz)
{
	if (!c || !t_min || !f_hz)
		return -EINVAL;
	return minimise(mag_fixed, c, f_lo, f_hi, t_min, f_hz);
}

int hav_plant_t_min_model(const hav_plant_params *p, double k_ratio, double x3_amp,
			  double f_lo, double f_hi, double *t_min, double *f_hz)
{
	if (!t_min || !f_hz || hav_plant_params_check(p, NULL, 0) != 0)
		return -EINVAL;
	struct model_ctx m = { p, k_ratio, x3_amp };
	return minimise(mag_model, &m, f_lo, f_hi, t_min, f_hz);
}

double hav_plant_k_least_t(double meq1, double meq3, double c1f, double c3f, double beta,
			   double f_hz, double *t_min)
{
	if (!(meq1 > 0.0) || !(meq3 > 0.0) || !(c1f >= 0.0) || !(c3f >= 0.0) || !isfinite(meq1) ||
	    !isfinite(meq3) || !isfinite(c1f) || !isfinite(c3f) || !(beta >= 0.0 && beta <= 1.0) ||
	    !(f_hz > 0.0) || !isfinite(f_hz))
		return NAN;
	double w = 2.0 * M_PI * f_hz;
	double complex u = 1.0 + I * beta, A = -meq3 * w * w + I * w * c3f,
		       B = -meq1 * w * w + I * w * c1f;
	double uu = 1.0 + beta * beta, a = creal(conj(u) * A), b = creal(conj(u) * B);
	double A2 = creal(A * conj(A)), B2 = creal(B * conj(B));
	/* |T|^2 = N/D, N = uu k^2 + 2 a k + |A|^2, D = uu k^2 + 2 b k + |B|^2 */
	double qa = uu * (b - a), qb = uu * (B2 - A2), qc = a * B2 - b * A2;
	double k_i = meq3 * w * w, best_k = k_i, best = cabs(k_i * u + A) / cabs(k_i * u + B);
	/* the stationary points, and the ends of the range (a minimum outside it clamps to one) */
	double cand[4] = { NAN, NAN, 0.36 * k_i, 1.44 * k_i }, disc = qb * qb - 4.0 * qa * qc;
	if (qa != 0.0 && disc >= 0.0) {
		double q = -0.5 * (qb + copysign(sqrt(disc), qb));
		cand[0] = q / qa;
		cand[1] = q != 0.0 ? qc / q : NAN;
	} else if (qa == 0.0 && qb != 0.0) {
		cand[0] = -qc / qb;
	}
	for (int i = 0; i < 4; i++) {
		double k = cand[i];
		if (!(k >= 0.36 * k_i && k <= 1.44 * k_i))
			continue;
		double g = cabs(k * u + A) / cabs(k * u + B);
		if (g < best) {
			best = g;
			best_k = k;
		}
	}
	if (t_min)
		*t_min = best;
	return best_k;
}
