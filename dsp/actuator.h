// SPDX-License-Identifier: MIT
// Pneumatic actuator of the absorber: air pressure above the diaphragm -> stiffness, with lag.
#ifndef HAV_ACTUATOR_H
#define HAV_ACTUATOR_H

#include <stddef.h>
#include <stdint.h>

/*
 * Thesis section 5.6, figs. 5.26-5.29: from 0 to ~680 Pa the stiffness falls (f_I moved down
 * ~8 Hz, ~34 -> ~26 Hz, i.e. k x (26/34)^2); beyond the knee the rubber geometry changes and
 * the stiffness rises steeply; ~40 kPa took it from ~340 kN/m to ~1.18 MN/m ("switch-off",
 * f_MT up ~40 Hz). The thesis has no analytic curve, so this is a parameterised smooth map of
 * the stiffness ratio r(P) = k(P)/k(0):
 *   0 <= P <= knee:    r = 1 - (1 - soft_ratio) u (2 - u),        u = P/knee
 *   knee < P < off:    r = soft_ratio + (off_ratio - soft_ratio) (1 - (1 - v)^n)^2,
 *                                                              v = (P - knee)/(off - knee)
 *   P >= off:          r = off_ratio
 * It is C1 at the knee (slope 0 on both sides), strictly decreasing below it and increasing
 * above it, so f_I(P) is invertible on the tuning branch [0, knee]. A first-order pneumatic lag
 * (time constant tau) sits between the commanded and the effective pressure.
 */

/** Actuator curve and dynamics. Start from hav_actuator_params_default(). */
typedef struct hav_actuator_params {
	double p_min;       /**< lowest command, Pa, >= 0 (0) */
	double p_max;       /**< highest command, Pa, > p_min (45 kPa) */
	double knee;        /**< end of the softening branch, Pa, > 0 (680) */
	double soft_ratio;  /**< k(knee)/k(0), (0, 1] ((26/34)^2 = 0.585) */
	double off;         /**< pressure of the switch-off state, Pa, > knee (40 kPa) */
	double off_ratio;   /**< k(off)/k(0), >= 1 (1.18 MN/m / 340 kN/m = 3.47) */
	double shape;       /**< steepness n of the stiffening branch, >= 1 (8) */
	double tau;         /**< pneumatic lag time constant, s, >= 0 (0.1) */
	double stuck_s;     /**< fault injection: from this long after create/reset on the valve
			     *   no longer moves (the effective pressure stays where it is), s,
			     *   >= 0 (0: never) */
} hav_actuator_params;

/** The thesis-shaped defaults above. */
void hav_actuator_params_default(hav_actuator_params *p);
/** Validate; 0 or -EINVAL with a one-line reason naming the field in err. */
int hav_actuator_params_check(const hav_actuator_params *p, char *err, size_t errlen);
/**
 * Stiffness ratio k(P)/k(0) of the static map.
 * @param p_pa  effective pressure, Pa (clamped to [0, inf))
 * @return ratio > 0, or NAN on invalid parameters
 */
double hav_actuator_ratio(const hav_actuator_params *a, double p_pa);
/**
 * Inverse of the softening branch: the pressure in [0, knee] with k(P)/k(0) = ratio.
 * @param ratio  soft_ratio..1 (clamped into that range)
 * @return Pa, or NAN on invalid parameters
 */
double hav_actuator_pressure_for_ratio(const hav_actuator_params *a, double ratio);
/**
 * "True" parameters that differ from the nominal ones a controller is given: knee, soft_ratio,
 * off_ratio, off and tau each scaled by an independent factor uniform in [1-amount, 1+amount]
 * (soft_ratio kept <= 1), from a seed. amount = 0 copies.
 * @param amount  relative spread, 0..0.5
 * @return 0 or -EINVAL
 */
int hav_actuator_params_perturb(const hav_actuator_params *nominal, uint64_t seed, double amount,
				hav_actuator_params *out);

typedef struct hav_actuator hav_actuator;

/**
 * An actuator at rest at p_min.
 * @param dt_s  time per execute() tick, s, > 0
 * @return the actuator, or NULL with errno = EINVAL or ENOMEM
 */
hav_actuator *hav_actuator_create(const hav_actuator_params *a, double dt_s);
/** Back to rest: command and effective pressure p_min. */
void hav_actuator_reset(hav_actuator *act);
/** Jump both command and effective pressure to p_pa (clamped); for starting in a state. */
void hav_actuator_preset(hav_actuator *act, double p_pa);
/**
 * Advance n ticks of dt_s with the first-order lag; no allocation.
 * @param cmd_pa  n commanded pressures, Pa (clamped to [p_min, p_max]; NaN keeps the last)
 * @param ratio   n stiffness ratios k/k(0) after each tick (may be NULL)
 */
void hav_actuator_execute(hav_actuator *act, const double *cmd_pa, double *ratio, size_t n);
/** Effective pressure now, Pa. */
double hav_actuator_pressure(const hav_actuator *act);
/** The parameters the actuator runs with. */
const hav_actuator_params *hav_actuator_params_get(const hav_actuator *act);
/** Free (NULL-safe). */
void hav_actuator_destroy(hav_actuator *act);

#endif
