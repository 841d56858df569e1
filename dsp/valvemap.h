// SPDX-License-Identifier: MIT
// Pressure -> regulator output of havvalve: a linear map with limits or a table, then the raw
// value of an IIO DAC or the duty cycle of a PWM channel. Pure computation.
#ifndef HAV_VALVEMAP_H
#define HAV_VALVEMAP_H

#include <stddef.h>

/** Most points of a table map. */
#define HAV_VALVEMAP_MAX_POINTS 32

/*
 * The map is piecewise linear through n points (p[i], out[i]), p strictly increasing, out
 * going one way (rising or falling); a linear map is its two points at the actuator's limits.
 * A pressure is first clamped to the actuator's [p_min, p_max], then mapped (a table clamps
 * to its end points outside its range), then clamped to [out_min, out_max]: whatever
 * arrives, the output stays within both limits.
 * The output unit is the backend's: volts for an IIO DAC, the duty fraction 0..1 for PWM.
 */
typedef struct hav_valvemap {
	double p_min_pa, p_max_pa; /**< the actuator's pressure limits, Pa, p_min < p_max */
	double out_min, out_max;   /**< the output's limits, out_min < out_max */
	int n;                     /**< points, 2..HAV_VALVEMAP_MAX_POINTS */
	double p[HAV_VALVEMAP_MAX_POINTS];   /**< Pa, strictly increasing */
	double out[HAV_VALVEMAP_MAX_POINTS]; /**< output at p[i] */
} hav_valvemap;

/**
 * A linear map out = offset + gain P with limits.
 * @param p_min_pa,p_max_pa  the actuator's limits, Pa, finite, p_min < p_max
 * @param gain               output per Pa, finite (negative: a normally-open regulator)
 * @param offset             output at 0 Pa, finite
 * @param out_min,out_max    the output's limits, finite, out_min < out_max
 * @return 0, or -EINVAL with the field named in err
 */
int hav_valvemap_linear(hav_valvemap *m, double p_min_pa, double p_max_pa, double gain,
			double offset, double out_min, double out_max, char *err, size_t errlen);
/**
 * A table map through n points.
 * @param p    Pa, finite, strictly increasing
 * @param out  the outputs there, finite, going one way (rising or falling; equal neighbours,
 *             a dead zone, allowed): one that turns back is refused
 * @param n    2..HAV_VALVEMAP_MAX_POINTS
 * @return 0, or -EINVAL with the point named in err
 */
int hav_valvemap_table(hav_valvemap *m, double p_min_pa, double p_max_pa, const double *p,
		       const double *out, int n, double out_min, double out_max, char *err,
		       size_t errlen);
/**
 * The pressure the actuator is given for a request: clamped to [p_min, p_max].
 * @param p_pa  any finite value (a non-finite one returns NAN: the caller ignores it)
 */
double hav_valvemap_clamp(const hav_valvemap *m, double p_pa);
/**
 * The output for a pressure: clamped, mapped, clamped to [out_min, out_max].
 * @return the output, or NAN for a non-finite p_pa
 */
double hav_valvemap_output(const hav_valvemap *m, double p_pa);
/**
 * The map's output for a pressure before the output limits: clamped to [p_min, p_max],
 * mapped. @return it, or NAN for a non-finite p_pa
 */
double hav_valvemap_unclamped(const hav_valvemap *m, double p_pa);
/**
 * Whether the output limits cut the map at p_pa (its unclamped output beyond them by more
 * than 1e-9 of the output range): the output there is the limit, not the pressure's.
 */
int hav_valvemap_cuts(const hav_valvemap *m, double p_pa);
/**
 * Whether a pressure, clamped to [p_min, p_max], lies beyond the table's first or last point
 * (a table narrower than the actuator's limits): its output is that end point's, another
 * pressure's. Never for a linear map (its points are the limits).
 */
int hav_valvemap_holds(const hav_valvemap *m, double p_pa);
/**
 * Whether the output limits cut the map somewhere within [p_min, p_max] (a set-point there
 * gets the limit, not its pressure's output), by more than 1e-9 of the output range: at
 * p_min or p_max, where a map that goes one way has its extremes.
 * @param p_at  receives a pressure where they do (may be NULL)
 * @return 1 or 0
 */
int hav_valvemap_saturates(const hav_valvemap *m, double *p_at);
/**
 * The raw value of an IIO DAC channel for an output in volts (IIO ABI: millivolts =
 * (raw + offset) x scale), rounded and clamped to [raw_min, raw_max].
 * @param volts     finite (NAN gives raw_min)
 * @param scale_mv  the channel's _scale, mV per step, > 0
 * @param offset    the channel's _offset, steps (0 when the device has none)
 * @return the raw value
 */
long hav_valvemap_iio_raw(double volts, double scale_mv, double offset, long raw_min,
			  long raw_max);
/**
 * The output an IIO DAC code gives, the inverse of hav_valvemap_iio_raw within the codes.
 * @param raw       the code
 * @param scale_mv  the channel's _scale, mV per step, > 0
 * @param offset    the channel's _offset, steps
 * @return volts ((raw + offset) x scale / 1000)
 */
double hav_valvemap_iio_volts(long raw, double scale_mv, double offset);
/**
 * The lowest and highest output the map gives for any pressure (its outputs at p_min and
 * p_max, clamped: a map that goes one way has its extremes there).
 * @param lo, hi  receive them, lo <= hi
 */
void hav_valvemap_range(const hav_valvemap *m, double *lo, double *hi);
/**
 * The duty cycle of a PWM channel for a duty fraction, rounded and clamped to [0, period].
 * @param frac       0..1 (clamped; NAN gives 0)
 * @param period_ns  > 0
 */
long long hav_valvemap_pwm_duty(double frac, long long period_ns);

#endif
