// SPDX-License-Identifier: MIT
// Liquid-inertia absorber plant: geometry -> equivalent masses, stiffness, damping, T(w).
#ifndef HAV_PLANT_H
#define HAV_PLANT_H

#include <complex.h>
#include <stddef.h>

/*
 * The diaphragm-type liquid-inertia absorber of the thesis (ch. 4, appendices H-J):
 * x1 handle, x3 drill body (base), x2 fluid in the port; a = port area, b = housing area,
 * R = b/a. Equation of motion (thesis eq. 4.12):
 *     Meq1 x1'' + Ceq1 x1' + k x1 = Meq3 x3'' + Ceq3 x3' + k x3
 * and T(w) = X1/X3 = (k + i w C3 - Meq3 w^2) / (k + i w C1 - Meq1 w^2)   (thesis eq. 4.7).
 * Thesis slips corrected here (PHYSICS.md section 3): port sizes printed "0.02 mm" /
 * "0.0125 mm" are 20 mm / 12.5 mm; eq. 10.37 lacks the square on the port velocity; eq.
 * 10.59-10.61 carry Re^-1/4 (Blasius); eq. 10.58 and 10.61 multiply the friction pressure drop
 * by the wall area pi Dp L where the force on the column is dP times the port area a.
 */

/** Absorber configuration (thesis fig. 4.1). */
enum hav_plant_type {
	HAV_PLANT_TYPE_A = 0, /**< port and diaphragm on the base (thesis eq. 4.1) */
	HAV_PLANT_TYPE_B = 1  /**< port and diaphragm on the handle (thesis eq. 4.2; the design) */
};

/** A working fluid. */
typedef struct hav_fluid {
	const char *name;     /**< short name used on the command line ("water", "mercury", ...) */
	double density;       /**< kg/m^3, > 0 */
	double viscosity;     /**< dynamic viscosity, Pa*s, > 0 */
} hav_fluid;

/** The built-in fluids (thesis table 4.1 and ch. 5; property values from White, Fluid
 *  Mechanics): water, water-mix (1043 kg/m^3, measured, ch. 5.2), spirits (840 kg/m^3),
 *  ccl4, gasoline, mercury. Sets *n to the count. */
const hav_fluid *hav_fluid_table(size_t *n);
/** The built-in fluid of that name, or NULL. */
const hav_fluid *hav_fluid_find(const char *name);

/** Everything that defines a plant. Start from hav_plant_params_default(). */
typedef struct hav_plant_params {
	int type;                   /**< enum hav_plant_type */
	double port_diameter;       /**< Dp, m, 0 < Dp < housing_diameter */
	double housing_diameter;    /**< D1, m, > 0 */
	double port_length;         /**< L, m, > 0 */
	double density;             /**< fluid density rho, kg/m^3, > 0 */
	double viscosity;           /**< fluid dynamic viscosity mu, Pa*s, > 0 */
	double handle_mass;         /**< handle assembly moving with x1, kg, > 0 */
	double hand_mass;           /**< hand-arm apparent mass added to the handle, kg, >= 0 */
	double stiffness;           /**< k, N/m, > 0 given; 0 = rubber ring + diaphragm term */
	double diaphragm_stiffness; /**< N/m, >= 0, added to the ring when k is modelled */
	double stiffness_slope;     /**< rise of k with frequency, N/m per Hz, >= 0 (0; the
				     *   rubber's ~30 kN/m per 40 Hz of thesis fig. 5.10 is 750) */
	double stiffness_ref_hz;    /**< frequency at which k has its given/modelled value, Hz,
				     *   > 0 (30) */
	double ring_outer_radius;   /**< rubber ring r_a, m (appendix I) */
	double ring_inner_radius;   /**< rubber ring r_b, m, 0 < r_b < r_a */
	double ring_thickness;      /**< rubber ring t, m, > 0 */
	double ring_modulus;        /**< rubber Young's modulus E, Pa, > 0 (55 Shore PU: 1.4 MPa) */
	double ring_poisson;        /**< rubber Poisson ratio, 0 <= nu < 0.5 (0.48) */
	double c1;                  /**< Ceq1, N*s/m; both c1 and c3 > 0 = given, both 0 = modelled */
	double c3;                  /**< Ceq3, N*s/m */
	double beta;                /**< structural loss factor of the rubber, 0..1 (0.19-0.22) */
} hav_plant_params;

/**
 * The thesis design (sections 4.5-4.7): type B, Dp 20 mm, D1 90 mm, L 30 mm, water
 * (1000 kg/m^3, 1.0 mPa*s), handle 1.689 kg plus 1.311 kg hand-arm apparent mass (m1 = 3 kg,
 * the thesis's "handle plus apparent hand mass", section 3.4), k = 128 kN/m given, damping
 * modelled with beta = 0.2, and a ring (r_a 61.8 mm, r_b 45 mm, t 10 mm) whose plate-theory
 * stiffness is ~128 kN/m.
 */
void hav_plant_params_default(hav_plant_params *p);
/**
 * Validate a parameter set.
 * @param err  receives a one-line reason naming the field ("port_diameter: must be < ...")
 * @return 0, or -EINVAL
 */
int hav_plant_params_check(const hav_plant_params *p, char *err, size_t errlen);
/** 1 when the damping is given (c1, c3 > 0), 0 when it is modelled. */
int hav_plant_damping_given(const hav_plant_params *p);

/**
 * Stiffness of the annular rubber ring from axisymmetric plate theory (thesis appendix I,
 * eq. 10.50-10.54): outer edge clamped, inner edge guided, load on the inner edge.
 * @param ra  outer radius, m, > rb
 * @param rb  inner radius, m, > 0
 * @param t   thickness, m, > 0
 * @param e   Young's modulus, Pa, > 0
 * @param nu  Poisson ratio, 0 <= nu < 0.5
 * @return stiffness, N/m, or NAN on bad arguments
 */
double hav_plant_ring_stiffness(double ra, double rb, double t, double e, double nu);
/** k of a plant at zero actuator pressure: the given value, or ring + diaphragm, N/m. */
double hav_plant_stiffness(const hav_plant_params *p);
/** k at a frequency: hav_plant_stiffness + stiffness_slope (f - stiffness_ref_hz), never below
 *  a fifth of hav_plant_stiffness, N/m. */
double hav_plant_stiffness_at(const hav_plant_params *p, double f_hz);

/** The geometry and mass terms of a plant. */
typedef struct hav_plant_masses {
	double port_area;    /**< a, m^2 */
	double housing_area; /**< b, m^2 */
	double area_ratio;   /**< R = b/a */
	double m1;           /**< handle + hand, kg */
	double m2;           /**< fluid mass in the port rho*a*L, kg (thesis eq. 5.1) */
	double meq1;         /**< kg (thesis eq. 4.13 for type B) */
	double meq3;         /**< kg */
	double k1;           /**< dx2/dx1 coefficient of the continuity equation (negative) */
	double k3;           /**< dx2/dx3 coefficient */
} hav_plant_masses;

/** Compute the mass terms. 0, or -EINVAL on invalid parameters. */
int hav_plant_masses_get(const hav_plant_params *p, hav_plant_masses *m);

/** The linear coefficients of eq. 4.12 at one operating point. */
typedef struct hav_plant_coeffs {
	double meq1;  /**< kg */
	double meq3;  /**< kg */
	double k;     /**< N/m */
	double c1;    /**< Ceq1, N*s/m */
	double c3;    /**< Ceq3, N*s/m */
} hav_plant_coeffs;

/** Details of a damping-model evaluation (thesis section 4.2, appendix J). */
typedef struct hav_plant_damping {
	double c1;            /**< Ceq1, N*s/m */
	double c3;            /**< Ceq3, N*s/m */
	double c_structural;  /**< beta*k/w, N*s/m (thesis eq. 4.6) */
	double c_fluid;       /**< equivalent viscous fluid damping on x2, N*s/m */
	double v2_amp;        /**< fluid velocity amplitude in the port, m/s */
	double reynolds;      /**< Re at v2_amp (thesis eq. 10.56) */
	int iterations;       /**< amplitude iterations used (0 when v2 was given) */
} hav_plant_damping;

/**
 * Equivalent viscous damping of the port flow at a fluid velocity amplitude: laminar wall
 * shear (Re <= 2100), Blasius turbulent friction (Re >= 2300, blended between), sudden
 * expansion and contraction, quadratic terms linearised by Rao's energy method
 * (c = 8/(3 pi) a w X). Acts on x2 (Rayleigh function 1/2 c x2'^2).
 * @param v2_amp  fluid velocity amplitude, m/s, >= 0
 * @param re      receives the Reynolds number (may be NULL)
 * @return N*s/m, or NAN on invalid parameters
 */
double hav_plant_fluid_damping(const hav_plant_params *p, double v2_amp, double *re);
/**
 * Ceq1, Ceq3 from structural beta*k/w plus port losses at a given fluid velocity amplitude.
 * @param k       stiffness, N/m, > 0
 * @param f_hz    excitation frequency, Hz, > 0
 * @param v2_amp  fluid velocity amplitude, m/s, >= 0
 * @return 0 or -EINVAL
 */
int hav_plant_damping_at(const hav_plant_params *p, double k, double f_hz, double v2_amp,
			 hav_plant_damping *d);
/**
 * Ceq1, Ceq3 for a sinusoidal base displacement amplitude: the port amplitude is iterated
 * with T(w) until it is self-consistent (thesis appendix J's procedure).
 * @param k       stiffness, N/m, > 0
 * @param f_hz    excitation frequency, Hz, > 0
 * @param x3_amp  base displacement amplitude, m, >= 0
 * @return 0, or -EINVAL
 */
int hav_plant_damping_model(const hav_plant_params *p, double k, double f_hz, double x3_amp,
			    hav_plant_damping *d);
/**
 * The coefficients of eq. 4.12 at a frequency: k = hav_plant_stiffness_at(f) * k_ratio (the
 * actuator's ratio, 1 = none); given damping as given, modelled damping by
 * hav_plant_damping_model at x3_amp.
 * @return 0, or -EINVAL
 */
int hav_plant_coeffs_at(const hav_plant_params *p, double k_ratio, double f_hz, double x3_amp,
			hav_plant_coeffs *c);

/** T(j 2 pi f) = X1/X3 (thesis eq. 4.7 / 10.42) for fixed coefficients; f_hz >= 0. */
double complex hav_plant_transmissibility(const hav_plant_coeffs *c, double f_hz);
/** Undamped isolation frequency sqrt(k/Meq3)/(2 pi), Hz (INFINITY when Meq3 = 0). */
double hav_plant_f_i(const hav_plant_coeffs *c);
/** Undamped maximum-transmissibility frequency sqrt(k/Meq1)/(2 pi), Hz. */
double hav_plant_f_mt(const hav_plant_coeffs *c);
/**
 * Undamped f_I with the frequency-dependent stiffness: the f with f = sqrt(k(f) k_ratio /
 * Meq3) / (2 pi) (the closed form when stiffness_slope = 0).
 * @return Hz, or NAN on invalid parameters
 */
double hav_plant_f_i_model(const hav_plant_params *p, double k_ratio);
/** As hav_plant_f_i_model for f_MT = sqrt(k(f) k_ratio / Meq1) / (2 pi), Hz. */
double hav_plant_f_mt_model(const hav_plant_params *p, double k_ratio);
/** A real function of one variable (hav_plant_minimise). */
typedef double (*hav_plant_fn)(const void *ctx, double x);
/**
 * Least value of fn over [lo, hi]: a grid of n cells, then golden section on the two cells
 * around the grid's best (the search behind hav_plant_t_min; havsim's oracle uses it over
 * the actuator's stiffness ratio).
 * @param n      grid cells, >= 2 (more where the minimum is narrow)
 * @param v_min  receives the least value;  x_min  where it is
 * @return 0, or -EINVAL (bad arguments, fn not finite anywhere on the grid)
 */
int hav_plant_minimise(hav_plant_fn fn, const void *ctx, double lo, double hi, int n,
		       double *v_min, double *x_min);
/**
 * Minimum of |T| over [f_lo, f_hi] with fixed coefficients (grid then golden section).
 * @return 0, or -EINVAL
 */
int hav_plant_t_min(const hav_plant_coeffs *c, double f_lo, double f_hi, double *t_min,
		    double *f_hz);
/**
 * As hav_plant_t_min, with the coefficients re-evaluated at every frequency (frequency- and
 * amplitude-dependent damping) by hav_plant_coeffs_at.
 */
int hav_plant_t_min_model(const hav_plant_params *p, double k_ratio, double x3_amp,
			  double f_lo, double f_hi, double *t_min, double *f_hz);
/**
 * The stiffness k with the least |T(f)| at one frequency f, for structural damping
 * K = k (1 + i beta) and fixed port-flow damping c1f, c3f (eq. 4.12 with c = beta k / w plus
 * the port's share): the root of least |T| of N'(k) D(k) = N(k) D'(k), a quadratic in k.
 * With beta ~0.2 it lies near 0.79 Meq3 w^2 (undamped f_I ~0.89 f): tuning the undamped f_I
 * onto f is not where the hand feels least.
 * @param meq1, meq3  kg, > 0;  c1f, c3f  N*s/m, >= 0;  beta  0..1;  f_hz  > 0
 * @param t_min       receives that |T| (may be NULL)
 * @return N/m within [0.36, 1.44] Meq3 w^2 (undamped f_I 0.6..1.2 f; the better end of that
 *         range when the least |T| lies outside it), or NAN on invalid arguments
 */
double hav_plant_k_least_t(double meq1, double meq3, double c1f, double c3f, double beta,
			   double f_hz, double *t_min);

#endif
