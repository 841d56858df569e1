// SPDX-License-Identifier: MIT
// ISO 5349-1 daily exposure: per-axis a_hw, a_hv, running r.m.s., A(8), points, Dy, EAV/ELV.
#ifndef HAV_EXPOSURE_H
#define HAV_EXPOSURE_H

#include <stddef.h>
#include <stdint.h>

#define HAV_T0_S   28800.0 /**< reference duration T0 = 8 h (ISO 5349-1 §5.2), s */
#define HAV_EAV    2.5     /**< exposure action value, A(8) m/s^2 (Directive 2002/44/EC) */
#define HAV_ELV    5.0     /**< exposure limit value, A(8) m/s^2 (Directive 2002/44/EC) */
/** Largest weighted acceleration a plausible dose holds, m/s^2: the shared memory's largest
 * sample (HAV_SHM_ABS_MAX, 1e6) through Wh, whose gain stays below 1.1 and whose overshoot on a
 * full-scale step is far below a factor of 4 (the bound of the dose journal, of a partial from
 * outside). */
#define HAV_AW_MAX 4.0e6

/** Where a daily exposure stands against the Directive's values. */
enum hav_exposure_status { HAV_BELOW_EAV = 0, HAV_ABOVE_EAV = 1, HAV_ABOVE_ELV = 2 };

/**
 * What an exposure accumulator holds: enough to restore it exactly (persistence).
 * Sums are compensated (Kahan) so that an 8-h shift at 50 kHz loses no precision.
 */
typedef struct hav_exposure_state {
	double sum_sq[3];      /**< sum of a_w^2 over included samples, per axis, (m/s^2)^2 */
	double sum_sq_c[3];    /**< compensation terms of sum_sq */
	uint64_t n_included;   /**< samples counted in the dose */
	uint64_t n_excluded;   /**< samples excluded (invalid spans) */
	double run_ms[3];      /**< running mean square per axis (exponential, tau 1 s) */
	double run_acc[3];     /**< squares of the current running-r.m.s. sub-block */
	uint32_t run_fill;     /**< samples in the current sub-block */
	double run_ahv_max;    /**< maximum of the running vector r.m.s. so far, m/s^2 */
} hav_exposure_state;

/** A summary of an accumulator (see hav_exposure_result). */
typedef struct hav_exposure_result {
	double ahw[3];         /**< a_hw per axis over the included time, m/s^2 r.m.s. */
	double ahv;            /**< vibration total value sqrt(sum a_hw^2), m/s^2 */
	double included_s;     /**< time counted in the dose, s */
	double excluded_s;     /**< time excluded from it (invalid spans), s */
	double energy;         /**< E = integral of (awx^2+awy^2+awz^2) dt over included, m^2/s^3 */
	double run_ahv;        /**< running (1 s) vector r.m.s. now, m/s^2 */
	double run_ahv_max;    /**< its maximum, m/s^2 */
} hav_exposure_result;

typedef struct hav_exposure hav_exposure;

/** @param fs_hz sample rate, Hz (> 0). NULL + errno EINVAL/ENOMEM. */
hav_exposure *hav_exposure_create(double fs_hz);
/** Forget everything (a new day). */
void hav_exposure_reset(hav_exposure *e);
/**
 * Accumulate n frames of weighted acceleration; no allocation.
 * @param aw        n frames of 3 floats (x,y,z), m/s^2 weighted; NULL axes not allowed
 * @param n         frames, any count
 * @param included  1: counted in the dose; 0: an excluded span (time is still tracked)
 * @param span_sq   if not NULL, receives the sum of a_w^2 of these n frames per axis (whether
 *                  included or not), (m/s^2)^2
 */
void hav_exposure_execute(hav_exposure *e, const float *aw, size_t n, int included,
			  double span_sq[3]);
/** Summary of what has been accumulated. */
void hav_exposure_get(const hav_exposure *e, hav_exposure_result *out);
/** Export the accumulator (for persistence). */
void hav_exposure_save(const hav_exposure *e, hav_exposure_state *out);
/** Restore an exported accumulator; -EINVAL when the state is not finite/non-negative. */
int hav_exposure_load(hav_exposure *e, const hav_exposure_state *in);
/** Free (NULL-safe). */
void hav_exposure_destroy(hav_exposure *e);

/** A(8) = a_hv sqrt(T/T0) (ISO 5349-1 eq. 2). ahv m/s^2 >= 0, t_s exposure time s >= 0. */
double hav_a8(double ahv, double t_s);
/** A(8) of several operations sqrt((1/T0) sum ahv_i^2 T_i) (ISO 5349-1 eq. 3); n >= 0. */
double hav_a8_combine(const double *ahv, const double *t_s, size_t n);
/** A(8) from accumulated energy E (m^2/s^3): sqrt(E/T0). */
double hav_a8_from_energy(double energy);
/** HSE exposure points 100 (A(8)/2.5)^2. */
double hav_points(double a8);
/** Largest a_hv a day's figures may hold: sqrt(3) x the validity stage's bound on a sample
 *  (HAV_VALIDITY_ABS_MAX, 1e6 m/s^2), the Wh weighting's gain being at most 1, rounded up. */
#define HAV_EXPOSURE_AHV_MAX 2.0e6
/**
 * Whether a day's figures agree as ISO 5349-1 computes them: A(8) = a_hv sqrt(T/T0) (eq. 2)
 * and points = 100 (A(8)/2.5)^2, each to 1e-6 of its value (1e-9 absolute), a_hv within
 * 0..HAV_EXPOSURE_AHV_MAX and T within 0..1.05 days, all finite. What havd publishes always
 * agrees (dsp/partial: both from the same energy); a received day that does not (a forged or
 * corrupt partial whose A(8) would lower or raise a person's dose against its own a_hv and
 * time) is refused by havfleet and the record store.
 * @return 1 or 0
 */
int hav_exposure_consistent(double ahv, double trigger_s, double a8, double points);
/**
 * Whether a day's cumulative figures went back: a trigger time or an A(8) (its energy) below
 * the ones held, beyond rounding (1e-9). A partial of a tool's day only grows; one that goes
 * back is forged, replayed, or from a daemon that lost its state (havfleet and the record
 * store refuse it: it would erase a measured dose).
 * @return 1 or 0
 */
int hav_exposure_goes_back(double trigger_s, double a8, double held_trigger_s, double held_a8);
/** Time for a_hv to reach a daily A(8) limit (EAV or ELV): T0 (limit/ahv)^2, s; inf if 0. */
double hav_time_to_limit(double ahv, double limit);
/** ISO 5349-1 Annex C: years to 10 % finger blanching Dy = 31.8 A(8)^-1.06; inf if 0. */
double hav_dy_years(double a8);
/** Status of a daily A(8) against EAV and ELV. */
enum hav_exposure_status hav_exposure_status_of(double a8);
/** "below_eav", "above_eav" or "above_elv". */
const char *hav_exposure_status_name(enum hav_exposure_status s);

#endif
