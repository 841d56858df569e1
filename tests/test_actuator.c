// SPDX-License-Identifier: MIT
// Tests of the pneumatic actuator: curve shape (thesis section 5.6), inverse, lag, perturbation.
#include <errno.h>
#include <math.h>
#include <string.h>

#include <criterion/criterion.h>

#include "actuator.h"
#include "support/alloc_count.h"
#include "support/check.h"

static hav_actuator_params defaults(void)
{
	hav_actuator_params a;
	hav_actuator_params_default(&a);
	return a;
}

Test(actuator, curve_shape)
{
	hav_actuator_params a = defaults();
	HAV_CHECK_DELTA(hav_actuator_ratio(&a, 0.0), 1.0, 0.0);
	/* softening over 0-680 Pa moves f_I from 34 to 26 Hz (thesis fig. 5.29), 0.5 % */
	HAV_CHECK_REL(34.0 * sqrt(hav_actuator_ratio(&a, 680.0)), 26.0, 0.005);
	/* strictly decreasing up to the knee, increasing after it */
	double prev = hav_actuator_ratio(&a, 0.0);
	for (double p = 5.0; p < 680.0; p += 5.0) {
		double r = hav_actuator_ratio(&a, p);
		cr_assert(r < prev, "not decreasing at %g Pa", p);
		prev = r;
	}
	prev = hav_actuator_ratio(&a, 680.0);
	for (double p = 700.0; p <= 40e3; p += 100.0) {
		double r = hav_actuator_ratio(&a, p);
		/* strictly while the curve is still rising by more than rounding */
		cr_assert(p < 20e3 ? r > prev : r >= prev, "not increasing at %g Pa", p);
		prev = r;
	}
	/* smooth at the knee: one-sided slopes both ~0 (relative to the mean slopes) */
	double h = 1e-3, rk = hav_actuator_ratio(&a, 680.0);
	double sl = (rk - hav_actuator_ratio(&a, 680.0 - h)) / h;
	double sr = (hav_actuator_ratio(&a, 680.0 + h) - rk) / h;
	double mean_soft = (1.0 - rk) / 680.0;
	cr_assert(fabs(sl) < 1e-4 * mean_soft && fabs(sr) < 1e-4 * mean_soft, "%g %g", sl, sr);
	/* switch-off: ~340 kN/m -> ~1.18 MN/m at 40 kPa (section 5.6; "GN/m" is a slip) */
	HAV_CHECK_REL(340e3 * hav_actuator_ratio(&a, 40e3), 1.18e6, 0.005);
	/* ... which moves f_MT up ~40 Hz from the 47 Hz of the stiff large-port configuration */
	HAV_CHECK_DELTA(47.0 * sqrt(hav_actuator_ratio(&a, 40e3)) - 47.0, 40.0, 2.0);
	/* steep: most of the stiffening is done well before 40 kPa */
	cr_assert(hav_actuator_ratio(&a, 10e3) > 0.5 * (1.0 + a.off_ratio));
	HAV_CHECK_DELTA(hav_actuator_ratio(&a, 45e3), a.off_ratio, 0.0);
	cr_assert(isnan(hav_actuator_ratio(&a, NAN)));
}

Test(actuator, inverse_of_soft_branch)
{
	hav_actuator_params a = defaults();
	for (double p = 0.0; p <= 680.0; p += 17.0)
		HAV_CHECK_DELTA(hav_actuator_pressure_for_ratio(&a, hav_actuator_ratio(&a, p)), p,
				1e-6);
	HAV_CHECK_DELTA(hav_actuator_pressure_for_ratio(&a, 2.0), 0.0, 0.0);
	HAV_CHECK_DELTA(hav_actuator_pressure_for_ratio(&a, 0.1), 680.0, 0.0);
}

Test(actuator, first_order_lag)
{
	hav_actuator_params a = defaults();
	double dt = 0.001;
	hav_actuator *act = hav_actuator_create(&a, dt);
	cr_assert_not_null(act);
	double cmd[300], ratio[300];
	for (int i = 0; i < 300; i++)
		cmd[i] = 500.0;
	long before = hav_test_alloc_count();
	hav_actuator_execute(act, cmd, ratio, 100);
	cr_assert_eq(hav_test_alloc_count(), before);
	/* after tau the lag has covered 1 - 1/e of the step (exact discretisation) */
	HAV_CHECK_REL(hav_actuator_pressure(act), 500.0 * (1.0 - exp(-1.0)), 1e-9);
	HAV_CHECK_REL(ratio[99], hav_actuator_ratio(&a, hav_actuator_pressure(act)), 1e-12);
	/* limits: a command beyond p_max is held at p_max */
	for (int i = 0; i < 300; i++)
		cmd[i] = 1e9;
	for (int k = 0; k < 20; k++)
		hav_actuator_execute(act, cmd, NULL, 300);
	HAV_CHECK_REL(hav_actuator_pressure(act), a.p_max, 1e-6);
	cmd[0] = -5.0;
	hav_actuator_preset(act, -5.0);
	HAV_CHECK_DELTA(hav_actuator_pressure(act), a.p_min, 0.0);
	hav_actuator_reset(act);
	HAV_CHECK_DELTA(hav_actuator_pressure(act), 0.0, 0.0);
	/* NaN commands keep the last command */
	cmd[0] = 400.0;
	cmd[1] = NAN;
	hav_actuator_execute(act, cmd, NULL, 2);
	double p2 = hav_actuator_pressure(act);
	HAV_CHECK_REL(p2, 400.0 * (1.0 - exp(-0.02)), 1e-9);
	hav_actuator_destroy(act);
	hav_actuator_destroy(NULL);
}

/* fault injection: from stuck_s after reset the valve holds the pressure it had */
Test(actuator, stuck_valve)
{
	hav_actuator_params a = defaults();
	a.stuck_s = 0.5;
	double dt = 0.001;
	hav_actuator *act = hav_actuator_create(&a, dt);
	cr_assert_not_null(act);
	double cmd[1000];
	for (int i = 0; i < 1000; i++)
		cmd[i] = 500.0;
	hav_actuator_execute(act, cmd, NULL, 600);
	double p_then = hav_actuator_pressure(act);
	/* stuck at 0.5 s (one tick either way: the clock is a sum of ticks) */
	HAV_CHECK_REL(p_then, 500.0 * (1.0 - exp(-5.0)), 1e-4);
	for (int i = 0; i < 1000; i++)
		cmd[i] = 20e3;
	hav_actuator_execute(act, cmd, NULL, 1000);
	HAV_CHECK_DELTA(hav_actuator_pressure(act), p_then, 0.0, "stuck from 0.5 s on");
	hav_actuator_reset(act); /* a reset restarts the clock: it moves again */
	hav_actuator_execute(act, cmd, NULL, 100);
	HAV_CHECK_REL(hav_actuator_pressure(act), 20e3 * (1.0 - exp(-1.0)), 1e-9);
	hav_actuator_destroy(act);
	a.stuck_s = -1.0;
	cr_assert_eq(hav_actuator_params_check(&a, NULL, 0), -EINVAL);
}

Test(actuator, perturbation)
{
	hav_actuator_params a = defaults(), b, c;
	cr_assert_eq(hav_actuator_params_perturb(&a, 42, 0.0, &b), 0);
	cr_assert(memcmp(&a, &b, sizeof a) == 0);
	cr_assert_eq(hav_actuator_params_perturb(&a, 42, 0.1, &b), 0);
	cr_assert_eq(hav_actuator_params_perturb(&a, 42, 0.1, &c), 0);
	cr_assert(memcmp(&b, &c, sizeof b) == 0, "deterministic");
	cr_assert(b.knee != a.knee && fabs(b.knee / a.knee - 1.0) <= 0.1);
	cr_assert(b.soft_ratio < 1.0 && fabs((1 - b.soft_ratio) / (1 - a.soft_ratio) - 1) <= 0.1);
	cr_assert_eq(hav_actuator_params_check(&b, NULL, 0), 0);
	cr_assert_eq(hav_actuator_params_perturb(&a, 43, 0.1, &c), 0);
	cr_assert(memcmp(&b, &c, sizeof b) != 0, "seed matters");
	cr_assert_eq(hav_actuator_params_perturb(&a, 1, 0.9, &c), -EINVAL);
}

Test(actuator, bad_arguments)
{
	char err[128];
	hav_actuator_params a = defaults();
	cr_assert_eq(hav_actuator_params_check(&a, err, sizeof err), 0);
	cr_assert_eq(hav_actuator_params_check(NULL, err, sizeof err), -EINVAL);
	a.soft_ratio = 1.5;
	cr_assert_eq(hav_actuator_params_check(&a, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "soft_ratio"), "%s", err);
	cr_assert(isnan(hav_actuator_ratio(&a, 100.0)));
	cr_assert(isnan(hav_actuator_pressure_for_ratio(&a, 0.9)));
	a = defaults();
	a.off = 100.0;
	cr_assert_eq(hav_actuator_params_check(&a, err, sizeof err), -EINVAL);
	a = defaults();
	a.p_max = -1.0;
	cr_assert_eq(hav_actuator_params_check(&a, err, sizeof err), -EINVAL);
	a = defaults();
	errno = 0;
	cr_assert_null(hav_actuator_create(&a, 0.0));
	cr_assert_eq(errno, EINVAL);
	cr_assert_null(hav_actuator_create(NULL, 0.01));
}
