// SPDX-License-Identifier: MIT
// Tests of havvalve's pressure -> output map: linear with limits, table, IIO raw, PWM duty.
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include <criterion/criterion.h>

#include "valvemap.h"
#include "support/check.h"

static char err[256];

Test(valvemap, linear_with_limits)
{
	hav_valvemap m;
	/* 0..45 kPa -> 0..10 V: 10/45000 V per Pa */
	cr_assert_eq(hav_valvemap_linear(&m, 0, 45000, 10.0 / 45000, 0, 0, 10, err, sizeof err), 0);
	HAV_CHECK_DELTA(hav_valvemap_output(&m, 0), 0.0, 1e-12);
	HAV_CHECK_DELTA(hav_valvemap_output(&m, 22500), 5.0, 1e-12);
	HAV_CHECK_DELTA(hav_valvemap_output(&m, 45000), 10.0, 1e-12);
	/* outside the actuator's limits: clamped to them first */
	HAV_CHECK_DELTA(hav_valvemap_output(&m, 1e9), 10.0, 1e-12);
	HAV_CHECK_DELTA(hav_valvemap_output(&m, -300), 0.0, 1e-12);
	HAV_CHECK_DELTA(hav_valvemap_clamp(&m, 60000), 45000, 0);
	HAV_CHECK_DELTA(hav_valvemap_clamp(&m, -1), 0, 0);
	HAV_CHECK_DELTA(hav_valvemap_clamp(&m, 1234.5), 1234.5, 0);
	/* the output's own limits bind before the pressure's: 1 V offset, 2..8 V */
	cr_assert_eq(hav_valvemap_linear(&m, 0, 45000, 10.0 / 45000, 1, 2, 8, err, sizeof err), 0);
	HAV_CHECK_DELTA(hav_valvemap_output(&m, 0), 2.0, 1e-12);
	HAV_CHECK_DELTA(hav_valvemap_output(&m, 9000), 3.0, 1e-12);
	HAV_CHECK_DELTA(hav_valvemap_output(&m, 45000), 8.0, 1e-12);
	/* a normally-open regulator: falling output */
	cr_assert_eq(hav_valvemap_linear(&m, 0, 1000, -0.001, 1, 0, 1, err, sizeof err), 0);
	HAV_CHECK_DELTA(hav_valvemap_output(&m, 250), 0.75, 1e-12);
}

Test(valvemap, table)
{
	hav_valvemap m;
	const double p[] = {0, 680, 45000}, o[] = {0.1, 0.2, 0.9};
	cr_assert_eq(hav_valvemap_table(&m, 0, 45000, p, o, 3, 0, 1, err, sizeof err), 0);
	HAV_CHECK_DELTA(hav_valvemap_output(&m, 0), 0.1, 1e-12);
	HAV_CHECK_DELTA(hav_valvemap_output(&m, 340), 0.15, 1e-12);
	HAV_CHECK_DELTA(hav_valvemap_output(&m, 680), 0.2, 1e-12);
	HAV_CHECK_DELTA(hav_valvemap_output(&m, 22840), 0.55, 1e-12);
	HAV_CHECK_DELTA(hav_valvemap_output(&m, 45000), 0.9, 1e-12);
	HAV_CHECK_DELTA(hav_valvemap_output(&m, 99999), 0.9, 1e-12);
	/* a table narrower than the limits holds its end points */
	const double p2[] = {100, 200}, o2[] = {1, 2};
	cr_assert_eq(hav_valvemap_table(&m, 0, 1000, p2, o2, 2, 0, 5, err, sizeof err), 0);
	HAV_CHECK_DELTA(hav_valvemap_output(&m, 50), 1.0, 1e-12);
	HAV_CHECK_DELTA(hav_valvemap_output(&m, 500), 2.0, 1e-12);
	/* monotonic between the points of a rising table */
	double prev = -1;
	for (double q = 0; q <= 45000; q += 37) {
		double v = hav_valvemap_output(&m, q);
		cr_assert(v >= prev, "not monotonic at %g Pa", q);
		prev = v;
	}
}

Test(valvemap, nonfinite_never_an_output)
{
	hav_valvemap m;
	cr_assert_eq(hav_valvemap_linear(&m, 0, 45000, 1e-4, 0, 0, 5, err, sizeof err), 0);
	cr_assert(isnan(hav_valvemap_output(&m, NAN)));
	cr_assert(isnan(hav_valvemap_output(&m, INFINITY)));
	cr_assert(isnan(hav_valvemap_output(&m, -INFINITY)));
	cr_assert(isnan(hav_valvemap_clamp(&m, NAN)));
	/* every finite input lands within both limits */
	const double q[] = {-1e308, -1, 0, 1e-300, 3e4, 4.5e4, 1e308};
	for (size_t i = 0; i < sizeof q / sizeof q[0]; i++) {
		double v = hav_valvemap_output(&m, q[i]);
		cr_assert(v >= 0 && v <= 4.5, "%g Pa -> %g", q[i], v);
	}
}

Test(valvemap, iio_raw)
{
	/* sysfs-bus-iio: mV = (raw + offset) x scale; 12 bits over 5 V: 1.220703125 mV */
	cr_assert_eq(hav_valvemap_iio_raw(0.0, 1.220703125, 0, 0, 4095), 0);
	cr_assert_eq(hav_valvemap_iio_raw(2.5, 1.220703125, 0, 0, 4095), 2048);
	cr_assert_eq(hav_valvemap_iio_raw(2.5, 1.220703125, 8, 0, 4095), 2040);
	cr_assert_eq(hav_valvemap_iio_raw(2.5, 1.220703125, -8, 0, 4095), 2056);
	/* rounded to the nearest code */
	cr_assert_eq(hav_valvemap_iio_raw(0.0006, 1.220703125, 0, 0, 4095), 0);
	cr_assert_eq(hav_valvemap_iio_raw(0.0007, 1.220703125, 0, 0, 4095), 1);
	/* clamped to the code range */
	cr_assert_eq(hav_valvemap_iio_raw(10.0, 1.220703125, 0, 0, 4095), 4095);
	cr_assert_eq(hav_valvemap_iio_raw(-1.0, 1.220703125, 0, 0, 4095), 0);
	cr_assert_eq(hav_valvemap_iio_raw(1.0, 1.220703125, 0, 100, 200), 200);
	/* bad arguments: the lowest code */
	cr_assert_eq(hav_valvemap_iio_raw(NAN, 1.2, 0, 7, 4095), 7);
	cr_assert_eq(hav_valvemap_iio_raw(1.0, 0.0, 0, 7, 4095), 7);
	cr_assert_eq(hav_valvemap_iio_raw(1.0, NAN, 0, 7, 4095), 7);
	cr_assert_eq(hav_valvemap_iio_raw(1.0, 1.2, INFINITY, 7, 4095), 7);
}

Test(valvemap, iio_volts_inverts_raw)
{
	/* (raw + offset) x scale: 4095 codes of 1.220703125 mV are 4.999 V, not 5 */
	HAV_CHECK_DELTA(hav_valvemap_iio_volts(4095, 1.220703125, 0), 4.998779296875, 1e-12);
	HAV_CHECK_DELTA(hav_valvemap_iio_volts(0, 1.220703125, 8), 0.009765625, 1e-12);
	HAV_CHECK_DELTA(hav_valvemap_iio_volts(2040, 1.220703125, 8), 2.5, 1e-12);
	/* within the codes, a level comes back within half a code (0.6104 mV) */
	for (double v = 0.0; v <= 4.99; v += 0.0137) {
		long r = hav_valvemap_iio_raw(v, 1.220703125, 8, 0, 4095);
		if (r > 0)
			HAV_CHECK_DELTA(hav_valvemap_iio_volts(r, 1.220703125, 8), v, 0.6104e-3);
	}
	/* beyond them it does not: 8.889 V on a 5-V DAC is 4095 codes, 4.999 V (the review's
	 * stiff state that was not one) */
	long r = hav_valvemap_iio_raw(40000.0 * 10 / 45000, 1.220703125, 0, 0, 4095);
	cr_assert_eq(r, 4095);
	cr_assert(hav_valvemap_iio_volts(r, 1.220703125, 0) < 5.0);
}

Test(valvemap, range)
{
	hav_valvemap m;
	double lo, hi;
	/* the default map: 0..10 V over 0..45 kPa */
	cr_assert_eq(hav_valvemap_linear(&m, 0, 45000, 10.0 / 45000, 0, 0, 10, err, sizeof err), 0);
	hav_valvemap_range(&m, &lo, &hi);
	HAV_CHECK_DELTA(lo, 0.0, 1e-12);
	HAV_CHECK_DELTA(hi, 10.0, 1e-12);
	/* limits the map never reaches are not its range: 0..4.5 V within 0..10 */
	cr_assert_eq(hav_valvemap_linear(&m, 0, 45000, 1e-4, 0, 0, 10, err, sizeof err), 0);
	hav_valvemap_range(&m, &lo, &hi);
	HAV_CHECK_DELTA(lo, 0.0, 1e-12);
	HAV_CHECK_DELTA(hi, 4.5, 1e-12);
	/* a falling map, and the output limits binding */
	cr_assert_eq(hav_valvemap_linear(&m, 0, 1000, -0.01, 9, 1, 8, err, sizeof err), 0);
	hav_valvemap_range(&m, &lo, &hi);
	HAV_CHECK_DELTA(lo, 1.0, 1e-12);
	HAV_CHECK_DELTA(hi, 8.0, 1e-12);
	/* a falling table with a dead zone, narrower than the limits (held at its ends) */
	const double p[] = {100, 500, 800, 900}, o[] = {3, 2, 2, 1.5};
	cr_assert_eq(hav_valvemap_table(&m, 0, 1000, p, o, 4, 0, 5, err, sizeof err), 0, "%s", err);
	hav_valvemap_range(&m, &lo, &hi);
	HAV_CHECK_DELTA(lo, 1.5, 1e-12);
	HAV_CHECK_DELTA(hi, 3.0, 1e-12);
	/* where the held ends are */
	cr_assert(hav_valvemap_holds(&m, 50) && hav_valvemap_holds(&m, 950) &&
		  hav_valvemap_holds(&m, -1e9) && hav_valvemap_holds(&m, 1e9));
	cr_assert(!hav_valvemap_holds(&m, 100) && !hav_valvemap_holds(&m, 900) &&
		  !hav_valvemap_holds(&m, 600) && !hav_valvemap_holds(&m, NAN));
	/* a linear map holds nowhere */
	cr_assert_eq(hav_valvemap_linear(&m, 0, 1000, 0.001, 0, 0, 5, err, sizeof err), 0);
	cr_assert(!hav_valvemap_holds(&m, 0) && !hav_valvemap_holds(&m, 1000) &&
		  !hav_valvemap_holds(&m, 2000));
}

/* A regulator's output goes one way with its pressure: a table that turns back (a typo that
 * sends two pressures one output) is refused naming the point; a flat stretch is not. */
Test(valvemap, a_table_that_turns_back_is_refused)
{
	hav_valvemap m;
	static const struct { double p[4], o[4]; int n, point; } cases[] = {
		{{0, 500, 1000}, {1, 3, 2}, 3, 3},         /* up, then down */
		{{0, 500, 1000}, {1, 6, 2}, 3, 3},
		{{0, 500, 700, 1000}, {4, 2, 2, 3}, 4, 4}, /* down, flat, up */
		{{0, 500, 700, 1000}, {2, 2, 3, 2.5}, 4, 4},
	};
	for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
		char want[32];
		cr_assert_eq(hav_valvemap_table(&m, 0, 1000, cases[i].p, cases[i].o, cases[i].n, 0,
						5, err, sizeof err), -EINVAL, "case %zu", i);
		snprintf(want, sizeof want, "table: point %d: output ", cases[i].point);
		cr_assert(strstr(err, want) == err && strstr(err, "turns back"), "case %zu: %s", i,
			  err);
	}
	cr_assert(strstr(err, "(the outputs rise from point 2 to 3)"), "%s", err);
	const double fp[] = {0, 500, 1000}, fo[] = {2, 2, 2};
	cr_assert_eq(hav_valvemap_table(&m, 0, 1000, fp, fo, 3, 0, 5, err, sizeof err), 0);
}

Test(valvemap, pwm_duty)
{
	cr_assert_eq(hav_valvemap_pwm_duty(0.15, 100000), 15000);
	cr_assert_eq(hav_valvemap_pwm_duty(0.0, 100000), 0);
	cr_assert_eq(hav_valvemap_pwm_duty(1.0, 100000), 100000);
	cr_assert_eq(hav_valvemap_pwm_duty(1.5, 100000), 100000);
	cr_assert_eq(hav_valvemap_pwm_duty(-0.5, 100000), 0);
	cr_assert_eq(hav_valvemap_pwm_duty(NAN, 100000), 0);
	cr_assert_eq(hav_valvemap_pwm_duty(0.5, 0), 0);
	cr_assert_eq(hav_valvemap_pwm_duty(1.0 / 3.0, 1000000), 333333);
}

Test(valvemap, bad_arguments)
{
	hav_valvemap m;
	const double p[] = {0, 500, 400}, o[] = {0, 1, 2}, nan_p[] = {0, NAN}, o2[] = {0, 1};

	cr_assert_eq(hav_valvemap_linear(&m, 10, 10, 1, 0, 0, 1, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "p_min < p_max"), "%s", err);
	cr_assert_eq(hav_valvemap_linear(&m, NAN, 10, 1, 0, 0, 1, err, sizeof err), -EINVAL);
	cr_assert_eq(hav_valvemap_linear(&m, 0, 10, 1, 0, 1, 1, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "output_min < output_max"), "%s", err);
	cr_assert_eq(hav_valvemap_linear(&m, 0, 10, INFINITY, 0, 0, 1, err, sizeof err), -EINVAL);
	cr_assert_eq(hav_valvemap_linear(&m, 0, 10, 1, NAN, 0, 1, err, sizeof err), -EINVAL);
	cr_assert_eq(hav_valvemap_table(&m, 0, 1000, p, o, 3, 0, 5, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "point 3"), "%s", err);
	cr_assert_eq(hav_valvemap_table(&m, 0, 1000, nan_p, o2, 2, 0, 5, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "point 2 is not finite"), "%s", err);
	cr_assert_eq(hav_valvemap_table(&m, 0, 1000, p, o, 1, 0, 5, err, sizeof err), -EINVAL);
	cr_assert_eq(hav_valvemap_table(&m, 0, 1000, p, o, HAV_VALVEMAP_MAX_POINTS + 1, 0, 5, err,
					sizeof err), -EINVAL);
	cr_assert_eq(hav_valvemap_table(&m, 0, 1000, NULL, o, 2, 0, 5, err, sizeof err), -EINVAL);
}

/* Before the output limits: what havvalve checks the stiff state against (a safe pressure
 * whose output the limits cut is another pressure), and where the limits cut the map. */
Test(valvemap, unclamped_and_saturation)
{
	hav_valvemap m;

	/* 10 V at 45 kPa, limited to 0..5 V: cut from 22.5 kPa on */
	cr_assert_eq(hav_valvemap_linear(&m, 0, 45000, 10.0 / 45000, 0, 0, 5, err, sizeof err), 0);
	HAV_CHECK_DELTA(hav_valvemap_unclamped(&m, 40000), 8.888889, 1e-6);
	HAV_CHECK_DELTA(hav_valvemap_output(&m, 40000), 5.0, 1e-12);
	HAV_CHECK_DELTA(hav_valvemap_unclamped(&m, 60000), 10.0, 1e-12); /* the pressure clamps */
	cr_assert(isnan(hav_valvemap_unclamped(&m, NAN)));
	cr_assert(hav_valvemap_cuts(&m, 40000) && !hav_valvemap_cuts(&m, 20000));
	double at = 0;
	cr_assert_eq(hav_valvemap_saturates(&m, &at), 1);
	HAV_CHECK_DELTA(at, 45000, 1e-9);
	/* a limit met but for rounding is not cut: 10/45000 V/Pa at 45 kPa, limit 10 V */
	cr_assert_eq(hav_valvemap_linear(&m, 0, 45000, 10.0 / 45000 * (1 + 1e-15), 0, 0, 10, err,
					 sizeof err), 0);
	cr_assert_eq(hav_valvemap_saturates(&m, NULL), 0);
	/* within the limits everywhere: no cut */
	cr_assert_eq(hav_valvemap_linear(&m, 0, 45000, 10.0 / 45000, 0, 0, 10, err, sizeof err), 0);
	cr_assert_eq(hav_valvemap_saturates(&m, NULL), 0);
	/* a falling table cut at its low end only */
	const double p[] = {0, 500, 1000}, o[] = {6, 4, 2};
	cr_assert_eq(hav_valvemap_table(&m, 0, 1000, p, o, 3, 0, 5, err, sizeof err), 0);
	cr_assert_eq(hav_valvemap_saturates(&m, &at), 1);
	HAV_CHECK_DELTA(at, 0, 1e-9);
	HAV_CHECK_DELTA(hav_valvemap_unclamped(&m, 250), 5.0, 1e-12);
	HAV_CHECK_DELTA(hav_valvemap_output(&m, 100), 5.0, 1e-12);
}

/* A set-point of -0 is 0 Pa (a log line printed "-0 Pa") */
Test(valvemap, minus_zero_is_zero)
{
	hav_valvemap m;

	cr_assert_eq(hav_valvemap_linear(&m, -10, 1000, 0.001, 1, 0, 5, err, sizeof err), 0);
	cr_assert(!signbit(hav_valvemap_clamp(&m, -0.0)));
	/* a p_min_pa of -0 too */
	cr_assert_eq(hav_valvemap_linear(&m, -0.0, 1000, 0.001, 1, 0, 5, err, sizeof err), 0);
	cr_assert(!signbit(hav_valvemap_clamp(&m, -5.0)));
}

/* The nearest code or duty, halves away from zero (round, as havvalve(8) says), not to even */
Test(valvemap, rounding_halves_away_from_zero)
{
	/* 2.5 codes of 1 mV: 3, where nearbyint's to-even gave 2 */
	cr_assert_eq(hav_valvemap_iio_raw(0.0025, 1.0, 0, 0, 4095), 3);
	cr_assert_eq(hav_valvemap_iio_raw(0.0035, 1.0, 0, 0, 4095), 4);
	cr_assert_eq(hav_valvemap_pwm_duty(0.25, 10), 3);
}
