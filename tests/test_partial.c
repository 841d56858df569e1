// SPDX-License-Identifier: MIT
// Tests of dsp/partial: a tool's partial exposure over its trigger time and a person's daily
// exposure from several tools, against ISO 5349-1's formulas and worked figures.
#include <errno.h>
#include <math.h>
#include <string.h>

#include <criterion/criterion.h>

#include "support/check.h"
#include "exposure.h"
#include "partial.h"

static void add_n(hav_partial *p, double ahv_axis, double span_s, int n, int trig, unsigned fl)
{
	const double ahw[3] = {ahv_axis, ahv_axis, ahv_axis};
	for (int i = 0; i < n; i++)
		cr_assert_eq(hav_partial_add(p, ahw, span_s, trig, fl, HAV_PMODE_NONE), 0);
}

Test(partial, one_tool_a8_is_ahv_times_root_of_trigger_time)
{
	hav_partial p;
	hav_partial_result r;
	const double ahw[3] = {2.0, 3.0, 6.0}; /* a_hv = 7 */

	hav_partial_reset(&p);
	/* 2 h of trigger time in 0.1 s spans */
	for (int i = 0; i < 72000; i++)
		cr_assert_eq(hav_partial_add(&p, ahw, 0.1, 1, 0, HAV_PMODE_NONE), 0);
	hav_partial_get(&p, &r);
	/* compensated sums over 72 000 terms: 1e-12 relative is generous */
	HAV_CHECK_REL(r.ahw[0], 2.0, 1e-12);
	HAV_CHECK_REL(r.ahw[1], 3.0, 1e-12);
	HAV_CHECK_REL(r.ahw[2], 6.0, 1e-12);
	HAV_CHECK_REL(r.ahv, 7.0, 1e-12);
	HAV_CHECK_REL(r.trigger_s, 7200.0, 1e-12);
	/* ISO 5349-1 eq. 2: A(8) = a_hv sqrt(T / T0) = 7 sqrt(2/8) = 3.5 */
	HAV_CHECK_REL(r.a8, 3.5, 1e-12);
	HAV_CHECK_REL(r.a8, hav_a8(7.0, 7200.0), 1e-12);
	/* points 100 (3.5/2.5)^2 = 196 */
	HAV_CHECK_REL(r.points, 196.0, 1e-12);
}

Test(partial, idle_and_excluded_time_add_no_energy)
{
	hav_partial p;
	hav_partial_result r;

	hav_partial_reset(&p);
	add_n(&p, 4.0, 0.5, 20, 1, 0);                     /* 10 s running */
	add_n(&p, 40.0, 0.5, 10, 0, 0);                    /* 5 s idle: not counted */
	add_n(&p, 40.0, 0.5, 4, 1, HAV_FLAG_OVERLOAD);     /* 2 s excluded */
	add_n(&p, 40.0, 0.5, 2, 1, HAV_FLAG_OVERLOAD | HAV_FLAG_GUARD); /* 1 s */
	hav_partial_get(&p, &r);
	HAV_CHECK_REL(r.ahv, 4.0 * sqrt(3.0), 1e-12);
	HAV_CHECK_REL(r.trigger_s, 10.0, 1e-12);
	HAV_CHECK_REL(r.excluded_s, 3.0, 1e-12);
	HAV_CHECK_REL(p.idle_s, 5.0, 1e-12);
	HAV_CHECK_REL(p.flag_s[1], 3.0, 1e-12);  /* overload */
	HAV_CHECK_REL(p.flag_s[5], 1.0, 1e-12);  /* guard */
	HAV_CHECK_DELTA(p.flag_s[0], 0.0, 0.0);
	cr_assert_eq(p.flags_seen, HAV_FLAG_OVERLOAD | HAV_FLAG_GUARD);
	cr_assert_eq(p.spans, 36u);
	HAV_CHECK_REL(r.a8, hav_a8(4.0 * sqrt(3.0), 10.0), 1e-12);
}

Test(partial, span_length_does_not_matter)
{
	hav_partial a, b;
	hav_partial_result ra, rb;
	const double ahw[3] = {1.25, 0.5, 3.0};

	hav_partial_reset(&a);
	hav_partial_reset(&b);
	cr_assert_eq(hav_partial_add(&a, ahw, 25.1, 1, 0, HAV_PMODE_NONE), 0);
	for (int i = 0; i < 251; i++)
		cr_assert_eq(hav_partial_add(&b, ahw, 0.1, 1, 0, HAV_PMODE_NONE), 0);
	hav_partial_get(&a, &ra);
	hav_partial_get(&b, &rb);
	HAV_CHECK_REL(ra.a8, rb.a8, 1e-12);
	HAV_CHECK_REL(ra.ahv, rb.ahv, 1e-12);
	HAV_CHECK_REL(ra.trigger_s, rb.trigger_s, 1e-12);
}

Test(partial, nothing_yet_is_zero_not_nan)
{
	hav_partial p;
	hav_partial_result r;

	hav_partial_reset(&p);
	hav_partial_get(&p, &r);
	HAV_CHECK_DELTA(r.ahv, 0.0, 0.0);
	HAV_CHECK_DELTA(r.a8, 0.0, 0.0);
	HAV_CHECK_DELTA(r.points, 0.0, 0.0);
}

Test(partial, bad_spans_are_refused_and_add_nothing)
{
	hav_partial p;
	const double ok[3] = {1, 1, 1}, nan3[3] = {NAN, 1, 1}, neg[3] = {1, -1, 1};

	hav_partial_reset(&p);
	cr_assert_eq(hav_partial_add(NULL, ok, 1, 1, 0, HAV_PMODE_NONE), -EINVAL);
	cr_assert_eq(hav_partial_add(&p, NULL, 1, 1, 0, HAV_PMODE_NONE), -EINVAL);
	cr_assert_eq(hav_partial_add(&p, ok, 0, 1, 0, HAV_PMODE_NONE), -EINVAL);
	cr_assert_eq(hav_partial_add(&p, ok, -1, 1, 0, HAV_PMODE_NONE), -EINVAL);
	cr_assert_eq(hav_partial_add(&p, ok, NAN, 1, 0, HAV_PMODE_NONE), -EINVAL);
	cr_assert_eq(hav_partial_add(&p, ok, INFINITY, 1, 0, HAV_PMODE_NONE), -EINVAL);
	cr_assert_eq(hav_partial_add(&p, nan3, 1, 1, 0, HAV_PMODE_NONE), -EINVAL);
	cr_assert_eq(hav_partial_add(&p, neg, 1, 1, 0, HAV_PMODE_NONE), -EINVAL);
	cr_assert_eq(p.spans, 0u);
	HAV_CHECK_DELTA(p.trigger_s, 0.0, 0.0);
	/* an excluded span's values are not used, so a NaN there is no error */
	cr_assert_eq(hav_partial_add(&p, nan3, 1, 1, HAV_FLAG_NONFINITE, HAV_PMODE_NONE), 0);
	HAV_CHECK_DELTA(p.excluded_s, 1.0, 0.0);
}

Test(partial, two_tools_combine_as_iso_5349_eq_3)
{
	/* HSE L140 worked example style: 4 m/s^2 for 2 h, then 6 m/s^2 for 1 h */
	hav_partial t1, t2;
	hav_partial_result r1, r2;
	const double a1 = 4.0 / sqrt(3.0), a2 = 6.0 / sqrt(3.0); /* per axis, equal axes */

	hav_partial_reset(&t1);
	hav_partial_reset(&t2);
	add_n(&t1, a1, 1.0, 7200, 1, 0);
	add_n(&t2, a2, 1.0, 3600, 1, 0);
	hav_partial_get(&t1, &r1);
	hav_partial_get(&t2, &r2);
	HAV_CHECK_REL(r1.a8, 2.0, 1e-12);           /* 4 sqrt(2/8) */
	HAV_CHECK_REL(r2.a8, 6.0 / sqrt(8.0), 1e-12);
	const double a8s[2] = {r1.a8, r2.a8};
	double a8 = hav_a8_total(a8s, 2);
	/* sqrt(4 + 4.5) */
	HAV_CHECK_REL(a8, sqrt(8.5), 1e-12);
	/* the same as eq. 3 on (a_hv, T) pairs */
	const double ahv[2] = {4.0, 6.0}, ts[2] = {7200, 3600};
	HAV_CHECK_REL(a8, hav_a8_combine(ahv, ts, 2), 1e-12);
	/* points add: 64 + 72 = 136 = points of the total */
	HAV_CHECK_REL(r1.points + r2.points, 136.0, 1e-12);
	HAV_CHECK_REL(hav_points(a8), 136.0, 1e-12);
}

Test(partial, a8_total_refuses_bad_values)
{
	const double bad[2] = {1.0, NAN}, neg[2] = {1.0, -0.5};
	cr_assert(isnan(hav_a8_total(bad, 2)));
	cr_assert(isnan(hav_a8_total(neg, 2)));
	HAV_CHECK_DELTA(hav_a8_total(NULL, 0), 0.0, 0.0);
}

Test(partial, time_to_limit_after_reaches_the_limit_exactly)
{
	/* A(8) 2.0 so far, 4 m/s^2 from now: t = 8 h (6.25 - 4) / 16 = 4050 s */
	double t = hav_time_to_limit_after(2.0, 4.0, HAV_EAV);
	HAV_CHECK_REL(t, 4050.0, 1e-12);
	/* and then A(8) is the EAV */
	HAV_CHECK_REL(sqrt(2.0 * 2.0 + hav_a8(4.0, t) * hav_a8(4.0, t)), HAV_EAV, 1e-12);
	/* from zero it is hav_time_to_limit */
	HAV_CHECK_REL(hav_time_to_limit_after(0, 5.0, HAV_ELV), hav_time_to_limit(5.0, HAV_ELV), 1e-12);
	HAV_CHECK_DELTA(hav_time_to_limit_after(3.0, 4.0, HAV_EAV), 0.0, 0.0);
	HAV_CHECK_DELTA(hav_time_to_limit_after(2.5, 4.0, HAV_EAV), 0.0, 0.0);
	cr_assert(isinf(hav_time_to_limit_after(1.0, 0.0, HAV_EAV)));
	cr_assert(isnan(hav_time_to_limit_after(NAN, 1.0, HAV_EAV)));
	cr_assert(isnan(hav_time_to_limit_after(1.0, NAN, HAV_EAV)));
	cr_assert(isnan(hav_time_to_limit_after(1.0, -1.0, HAV_EAV)));
	cr_assert(isnan(hav_time_to_limit_after(1.0, 1.0, 0.0)));
}

Test(partial, check_refuses_what_a_day_cannot_hold)
{
	hav_partial p, q;

	hav_partial_reset(&p);
	add_n(&p, 3.0, 1.0, 100, 1, 0);
	add_n(&p, 3.0, 1.0, 10, 1, HAV_FLAG_CLIPPING);
	cr_assert_eq(hav_partial_check(&p, 86400), 0);
	cr_assert_eq(hav_partial_check(NULL, 86400), -EINVAL);
	cr_assert_eq(hav_partial_check(&p, 0), -EINVAL);

	q = p; q.energy[1] = NAN;        cr_assert_eq(hav_partial_check(&q, 86400), -EINVAL);
	q = p; q.energy[2] = -1;         cr_assert_eq(hav_partial_check(&q, 86400), -EINVAL);
	q = p; q.energy_c[0] = INFINITY; cr_assert_eq(hav_partial_check(&q, 86400), -EINVAL);
	q = p; q.trigger_s = 86401;      cr_assert_eq(hav_partial_check(&q, 86400), -EINVAL);
	q = p; q.trigger_s = -1;         cr_assert_eq(hav_partial_check(&q, 86400), -EINVAL);
	q = p; q.idle_s = 86350;         cr_assert_eq(hav_partial_check(&q, 86400), -EINVAL);
	q = p; q.excluded_s = NAN;       cr_assert_eq(hav_partial_check(&q, 86400), -EINVAL);
	q = p; q.flag_s[2] = 11;         cr_assert_eq(hav_partial_check(&q, 86400), -EINVAL);
	q = p; q.flags_seen = 1u << 7;   cr_assert_eq(hav_partial_check(&q, 86400), -EINVAL);
	/* each finite, their sum infinite: an A(8) of inf once published (a forged state file) */
	q = p; q.energy[0] = 1e308; q.energy_c[0] = 1e308;
	cr_assert_eq(hav_partial_check(&q, 86400), -EINVAL);
	/* more energy than the trigger time holds at 4e6 m/s^2 (100 s here) */
	q = p; q.energy[1] = 100.0 * 4.0e6 * 4.0e6 * 1.01;
	cr_assert_eq(hav_partial_check(&q, 86400), -EINVAL);
	q = p; q.energy[1] = 100.0 * 4.0e6 * 4.0e6 * 0.99;
	cr_assert_eq(hav_partial_check(&q, 86400), 0, "the largest a trigger time holds");
}

Test(partial, trigger_rules)
{
	cr_assert_eq(hav_trigger_test(HAV_TRIGGER_ALWAYS, 0, 0, 1), 1);
	cr_assert_eq(hav_trigger_test(HAV_TRIGGER_FOP, 1, 0, 1), 1);
	cr_assert_eq(hav_trigger_test(HAV_TRIGGER_FOP, 0, 99, 1), 0);
	cr_assert_eq(hav_trigger_test(HAV_TRIGGER_LEVEL, 0, 1.0, 1.0), 1);
	cr_assert_eq(hav_trigger_test(HAV_TRIGGER_LEVEL, 1, 0.99, 1.0), 0);
	cr_assert_eq(hav_trigger_test(HAV_TRIGGER_LEVEL, 1, NAN, 0.0), 0);
	cr_assert_eq(hav_trigger_test((enum hav_trigger)7, 1, 9, 0), 0);
	cr_assert_str_eq(hav_trigger_name(HAV_TRIGGER_FOP), "fop");
	cr_assert_eq(hav_trigger_from_name("level"), HAV_TRIGGER_LEVEL);
	cr_assert_eq(hav_trigger_from_name("Level"), -1);
	cr_assert_eq(hav_trigger_from_name(NULL), -1);
}

Test(partial, trigger_time_goes_to_the_span_mode_and_idle_time_to_none)
{
	hav_partial p;
	const double ahw[3] = {1, 2, 2}, nan3[3] = {NAN, 1, 1};

	hav_partial_reset(&p);
	/* 30 s switched off (stiff), 60 s tracking of which 5 s excluded, 10 s idle held */
	for (int i = 0; i < 300; i++)
		cr_assert_eq(hav_partial_add(&p, ahw, 0.1, 1, 0, HAV_PMODE_SWITCHED_OFF), 0);
	for (int i = 0; i < 550; i++)
		cr_assert_eq(hav_partial_add(&p, ahw, 0.1, 1, 0, HAV_PMODE_TRACKING), 0);
	for (int i = 0; i < 50; i++)
		cr_assert_eq(hav_partial_add(&p, nan3, 0.1, 1, HAV_FLAG_NONFINITE,
					     HAV_PMODE_TRACKING), 0);
	for (int i = 0; i < 100; i++)
		cr_assert_eq(hav_partial_add(&p, ahw, 0.1, 0, 0, HAV_PMODE_HOLD), 0);
	HAV_CHECK_REL(p.mode_s[HAV_PMODE_SWITCHED_OFF], 30.0, 1e-12);
	HAV_CHECK_REL(p.mode_s[HAV_PMODE_TRACKING], 60.0, 1e-12);
	/* idle (not triggered) time is no mode's: the modes split the trigger time */
	HAV_CHECK_DELTA(p.mode_s[HAV_PMODE_HOLD], 0.0, 0.0);
	HAV_CHECK_REL(p.idle_s, 10.0, 1e-12);
	double sum = 0;
	for (int m = 0; m < HAV_PMODE_COUNT; m++)
		sum += p.mode_s[m];
	HAV_CHECK_REL(sum, p.trigger_s + p.excluded_s, 1e-12);
	cr_assert_eq(hav_partial_check(&p, 86400), 0);
	/* a mode that does not exist adds nothing, to the modes or to the times */
	const hav_partial before = p;
	cr_assert_eq(hav_partial_add(&p, ahw, 0.1, 1, 0, HAV_PMODE_COUNT), -EINVAL);
	cr_assert_eq(memcmp(&p, &before, sizeof p), 0, "a refused span changed the partial");
}

Test(partial, check_refuses_mode_times_beyond_the_trigger_time)
{
	hav_partial p;
	const double ahw[3] = {1, 1, 1};

	hav_partial_reset(&p);
	add_n(&p, 1.0, 1.0, 100, 1, 0);
	cr_assert_eq(hav_partial_check(&p, 86400), 0);
	/* a partial of an older snapshot has no mode times: less than the trigger time is fine */
	memset(p.mode_s, 0, sizeof p.mode_s);
	cr_assert_eq(hav_partial_check(&p, 86400), 0);
	/* more is not (a forged file), nor NaN, negative or a day's worth */
	p.mode_s[HAV_PMODE_TRACKING] = 100.5;
	cr_assert_eq(hav_partial_check(&p, 86400), -EINVAL);
	p.mode_s[HAV_PMODE_TRACKING] = NAN;
	cr_assert_eq(hav_partial_check(&p, 86400), -EINVAL);
	p.mode_s[HAV_PMODE_TRACKING] = -1;
	cr_assert_eq(hav_partial_check(&p, 86400), -EINVAL);
	p.mode_s[HAV_PMODE_TRACKING] = 60;
	p.mode_s[HAV_PMODE_HOLD] = 41;
	cr_assert_eq(hav_partial_check(&p, 86400), -EINVAL);
	/* at the trigger time again, then a span in its mode keeps them equal */
	p.mode_s[HAV_PMODE_HOLD] = 40;
	cr_assert_eq(hav_partial_check(&p, 86400), 0);
	cr_assert_eq(hav_partial_add(&p, ahw, 1.0, 1, 0, HAV_PMODE_HOLD), 0);
	cr_assert_eq(hav_partial_check(&p, 86400), 0);
}

Test(partial, mode_names_round_trip)
{
	for (unsigned m = 0; m < HAV_PMODE_COUNT; m++)
		cr_assert_eq(hav_partial_mode_from_name(hav_partial_mode_name(m)), (int)m);
	cr_assert_str_eq(hav_partial_mode_name(HAV_PMODE_SWITCHED_OFF), "switched_off");
	cr_assert_str_eq(hav_partial_mode_name(HAV_PMODE_COUNT), "?");
	cr_assert_eq(hav_partial_mode_from_name("?"), -1);
	cr_assert_eq(hav_partial_mode_from_name(NULL), -1);
	cr_assert_eq(hav_partial_mode_from_name("Tracking"), -1);
}

Test(partial, a_mode_this_build_does_not_know_is_labelled_by_number)
{
	char b[24];

	cr_assert_str_eq(hav_partial_mode_label(HAV_PMODE_TRACKING, b), "tracking");
	cr_assert_str_eq(hav_partial_mode_label(HAV_PMODE_COUNT, b), "mode_9");
	cr_assert_str_eq(hav_partial_mode_label(4000000000u, b), "mode_4000000000");
}
