// SPDX-License-Identifier: MIT
// Tests of common/fleet: people's days from partials (ISO 5349-1 eq. 3), state not events,
// alerts raised once, device and fault alerts, acknowledgements and instances converging.
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include <criterion/criterion.h>

#include "support/check.h"
#include "exposure.h"
#include "fleet.h"

static hav_fleet *mk(void)
{
	hav_fleet_config c;
	hav_fleet_config_default(&c);
	hav_fleet *f = hav_fleet_create(&c);
	cr_assert_not_null(f);
	return f;
}

/* A partial of a_hv for trigger time t. */
static hav_fleet_partial part(const char *dev, const char *op, const char *day, double ahv,
			      double t, uint64_t ts)
{
	hav_fleet_partial p;
	memset(&p, 0, sizeof p);
	snprintf(p.device_id, sizeof p.device_id, "%s", dev);
	snprintf(p.operator_id, sizeof p.operator_id, "%s", op);
	snprintf(p.day, sizeof p.day, "%s", day);
	p.ahv = ahv;
	p.trigger_s = t;
	p.a8 = hav_a8(ahv, t);
	p.points = hav_points(p.a8);
	p.run_ahv = ahv;
	p.active = 1;
	p.ts_ns = ts;
	return p;
}

/* p's trigger time moved on, its A(8) and points with it (a partial as havd publishes it) */
static void retime(hav_fleet_partial *p, double t)
{
	p->trigger_s = t;
	p->a8 = hav_a8(p->ahv, t);
	p->points = hav_points(p->a8);
}

static int drain_alerts(hav_fleet *f, hav_fleet_alert *out, int max)
{
	int n = 0;
	hav_fleet_alert a;
	while (hav_fleet_next_alert(f, &a))
		if (n < max)
			out[n++] = a;
		else
			n++;
	return n;
}

static int drain_ops(hav_fleet *f)
{
	int n = 0;
	hav_fleet_operator o;
	while (hav_fleet_next_operator(f, &o))
		n++;
	return n;
}

Test(fleet, a_persons_day_sums_the_tools_as_eq_3)
{
	hav_fleet *f = mk();
	hav_fleet_partial a = part("rig-b-drill", "op-17", "2026-12-17", 4.0, 7200, 1);
	hav_fleet_partial b = part("rig-a-drill", "op-17", "2026-12-17", 6.0, 3600, 2);
	hav_fleet_operator o;

	a.active = 0;
	cr_assert_eq(hav_fleet_put(f, &a), 1);
	cr_assert_eq(hav_fleet_put(f, &b), 1);
	cr_assert_eq(hav_fleet_operator_get(f, "op-17", "2026-12-17", &o), 0);
	/* 2.0^2 + (6 sqrt(1/8))^2 = 8.5 */
	HAV_CHECK_REL(o.a8, sqrt(8.5), 1e-12);
	HAV_CHECK_REL(o.points, 136.0, 1e-12);
	cr_assert_eq(o.status, HAV_ABOVE_EAV);
	cr_assert_eq(o.n_tools, 2u);
	cr_assert_str_eq(o.tools[0].device_id, "rig-a-drill"); /* sorted */
	HAV_CHECK_REL(o.tools[1].a8, 2.0, 1e-12);
	/* above the EAV already; ELV at 6 m/s^2 (the tool in use): 8 h (25 - 8.5) / 36 */
	HAV_CHECK_DELTA(o.time_to_eav_s, 0.0, 0.0);
	HAV_CHECK_REL(o.time_to_elv_s, 28800.0 * 16.5 / 36.0, 1e-12);
	cr_assert_eq(hav_fleet_operator_get(f, "op-17", "2026-12-18", &o), -ENOENT);
	hav_fleet_destroy(f);
}

Test(fleet, a_partial_is_state_so_updates_never_count_twice)
{
	hav_fleet *f = mk();
	hav_fleet_operator o;

	for (int i = 1; i <= 10; i++) {
		hav_fleet_partial p = part("d1", "op-1", "2026-12-17", 3.0, 360.0 * i, (uint64_t)i);
		cr_assert_eq(hav_fleet_put(f, &p), 1);
		/* re-delivery of the same sample changes nothing and publishes nothing */
		cr_assert_eq(hav_fleet_put(f, &p), 0);
	}
	cr_assert_eq(hav_fleet_operator_get(f, "op-1", "2026-12-17", &o), 0);
	HAV_CHECK_REL(o.a8, hav_a8(3.0, 3600), 1e-12);
	cr_assert_eq(o.n_tools, 1u);
	cr_assert_eq(drain_ops(f), 1); /* one day queued, however many updates */
	cr_assert_eq(drain_ops(f), 0);
	hav_fleet_destroy(f);
}

Test(fleet, unassigned_time_counts_for_the_tool_not_a_person)
{
	hav_fleet *f = mk();
	hav_fleet_partial p = part("d1", HAV_OPERATOR_UNASSIGNED, "2026-12-17", 3.0, 600, 1);
	hav_fleet_operator o;
	size_t np, no, na;

	cr_assert_eq(hav_fleet_put(f, &p), 1);
	cr_assert_eq(hav_fleet_operator_get(f, HAV_OPERATOR_UNASSIGNED, "2026-12-17", &o), -ENOENT);
	hav_fleet_counts(f, &np, &no, &na);
	cr_assert_eq(np, 1u);
	cr_assert_eq(no, 0u);
	cr_assert_eq(drain_ops(f), 0);
	hav_fleet_destroy(f);
}

Test(fleet, threshold_alerts_are_raised_once_per_person_and_day)
{
	hav_fleet *f = mk();
	hav_fleet_alert al[8];
	int n = 0;

	/* 8 m/s^2 for ever longer: A(8) passes 2.0 (80 % of the EAV), 2.5 and 5.0 */
	for (int i = 1; i <= 200; i++) {
		hav_fleet_partial p = part("d1", "op-1", "2026-12-17", 8.0, 60.0 * i, (uint64_t)i);
		cr_assert_geq(hav_fleet_put(f, &p), 0);
		n += drain_alerts(f, al + n, 8 - n);
	}
	cr_assert_eq(n, 3);
	cr_assert_str_eq(al[0].alert_id, "approaching_eav/op-1/2026-12-17");
	cr_assert_str_eq(al[1].alert_id, "eav/op-1/2026-12-17");
	cr_assert_str_eq(al[2].alert_id, "elv/op-1/2026-12-17");
	cr_assert_str_eq(al[2].severity, "critical");
	cr_assert_eq(al[2].state, HAV_ALERT_RAISED);
	/* raised by the sample that crossed: A(8) = 8 sqrt(60 i / 28800) >= 5 first at i = 188 */
	cr_assert_eq(al[2].raised_ns, 188u);
	cr_assert_geq(al[2].value, 5.0);
	HAV_CHECK_DELTA(al[2].threshold, 5.0, 0.0);
	/* the next day starts afresh */
	hav_fleet_partial p = part("d1", "op-1", "2026-12-18", 8.0, 28800, 999);
	cr_assert_eq(hav_fleet_put(f, &p), 1);
	cr_assert_eq(drain_alerts(f, al, 8), 3);
	cr_assert_str_eq(al[0].day, "2026-12-18");
	hav_fleet_destroy(f);
}

Test(fleet, device_alerts_raise_and_clear_with_hysteresis)
{
	hav_fleet *f = mk();
	hav_fleet_alert al[4];
	hav_fleet_partial p = part("d1", "op-1", "2026-12-17", 3.0, 40, 1);

	p.excluded_s = 10; /* 1/5 excluded, but only 50 s of trigger time: too early to say */
	cr_assert_eq(hav_fleet_put(f, &p), 1);
	cr_assert_eq(drain_alerts(f, al, 4), 0);
	retime(&p, 55); p.ts_ns = 2;
	cr_assert_eq(hav_fleet_put(f, &p), 1);
	cr_assert_eq(drain_alerts(f, al, 4), 1);
	cr_assert_str_eq(al[0].alert_id, "excluded_time/d1/2026-12-17");
	HAV_CHECK_REL(al[0].value, 10.0 / 65.0, 1e-12);
	/* 9 % is below 10 % but above 8 %: stays raised */
	retime(&p, 101); p.ts_ns = 3;
	cr_assert_eq(hav_fleet_put(f, &p), 1);
	cr_assert_eq(drain_alerts(f, al, 4), 0);
	/* 5 %: cleared */
	retime(&p, 190); p.ts_ns = 4;
	cr_assert_eq(hav_fleet_put(f, &p), 1);
	cr_assert_eq(drain_alerts(f, al, 4), 1);
	cr_assert_eq(al[0].state, HAV_ALERT_CLEARED);
	cr_assert_eq(al[0].changed_ns, 4u);
	/* overload: 6 % of the trigger time */
	p.excluded_s = 12; p.overload_s = 12; p.ts_ns = 5;
	cr_assert_eq(hav_fleet_put(f, &p), 1);
	cr_assert_eq(drain_alerts(f, al, 4), 1);
	cr_assert_str_eq(al[0].kind, "overload");
	hav_fleet_destroy(f);
}

/* 2026-12-17T08:00:00Z, and ns since the epoch h hours after it */
#define CAL_T0 INT64_C(1797494400)
#define AT_H(h) ((uint64_t)((double)CAL_T0 * 1e9 + (h) * 3600e9))

Test(fleet, a_failed_calibration_check_raises_until_a_good_one)
{
	hav_fleet *f = mk();
	hav_fleet_alert al[4];
	hav_fleet_partial p = part("d1", "op-1", "2026-12-17", 3.0, 5, AT_H(1));

	/* a check within the 5 % tolerance: nothing; at most 24 h old is not required */
	p.calib_time_s = CAL_T0; p.calib_deviation_pct = -4.9;
	cr_assert_eq(hav_fleet_put(f, &p), 1);
	cr_assert_eq(drain_alerts(f, al, 4), 0);
	/* the tool's next stream carries a failed check (only 5 s of trigger time: the
	 * calibration does not wait for min_trigger_s) */
	p.calib_time_s = CAL_T0 + 600; p.calib_deviation_pct = 7.5; p.ts_ns = AT_H(2);
	cr_assert_eq(hav_fleet_put(f, &p), 1);
	cr_assert_eq(drain_alerts(f, al, 4), 1);
	cr_assert_str_eq(al[0].alert_id, "calibration/d1/2026-12-17");
	cr_assert_str_eq(al[0].severity, "warning");
	cr_assert_eq(al[0].state, HAV_ALERT_RAISED);
	HAV_CHECK_REL(al[0].value, 7.5, 1e-12);
	HAV_CHECK_REL(al[0].threshold, 5.0, 1e-12);
	cr_assert(strstr(al[0].message, "2026-12-17T08:10:00Z"), "%s", al[0].message);
	/* another holder's partial without a check (a havd restarted): the day keeps the newest
	 * check it has seen, so nothing changes */
	hav_fleet_partial q = part("d1", "op-2", "2026-12-17", 3.0, 5, AT_H(3));
	cr_assert_eq(hav_fleet_put(f, &q), 1);
	cr_assert_eq(drain_alerts(f, al, 4), 0);
	/* an older check arriving late changes nothing either */
	q.calib_time_s = CAL_T0 + 1; q.calib_deviation_pct = 0; q.ts_ns = AT_H(3.5);
	cr_assert_eq(hav_fleet_put(f, &q), 1);
	cr_assert_eq(drain_alerts(f, al, 4), 0);
	/* a newer, good check clears it */
	q.calib_time_s = CAL_T0 + 7200; q.calib_deviation_pct = 1.0; q.ts_ns = AT_H(4);
	cr_assert_eq(hav_fleet_put(f, &q), 1);
	cr_assert_eq(drain_alerts(f, al, 4), 1);
	cr_assert_eq(al[0].state, HAV_ALERT_CLEARED);
	cr_assert_eq(al[0].changed_ns, AT_H(4));
	hav_fleet_destroy(f);
}

Test(fleet, a_missing_or_stale_calibration_check_raises_where_one_is_required)
{
	hav_fleet_config c;
	hav_fleet_alert al[4];
	hav_fleet_config_default(&c);
	hav_fleet *off = hav_fleet_create(&c);
	c.calibration_max_age_h = 24;
	hav_fleet *f = hav_fleet_create(&c);
	hav_fleet_partial p = part("d2", "op-1", "2026-12-17", 3.0, 5, AT_H(1));

	cr_assert_not_null(f);
	/* not required (the default): a tool without a check raises nothing */
	cr_assert_eq(hav_fleet_put(off, &p), 1);
	cr_assert_eq(drain_alerts(off, al, 4), 0);
	/* required: used with none on record */
	cr_assert_eq(hav_fleet_put(f, &p), 1);
	cr_assert_eq(drain_alerts(f, al, 4), 1);
	cr_assert_str_eq(al[0].alert_id, "calibration_missing/d2/2026-12-17");
	cr_assert(strstr(al[0].message, "no calibration check on record"), "%s", al[0].message);
	HAV_CHECK_REL(al[0].threshold, 24.0, 1e-12);
	/* a check 30 h before the partial is too old: still raised (its value now the age) */
	p.calib_time_s = CAL_T0 - 29 * 3600; p.calib_deviation_pct = 0.5; p.ts_ns = AT_H(1);
	cr_assert_eq(hav_fleet_put(f, &p), 1);
	cr_assert_eq(drain_alerts(f, al, 4), 0); /* still raised: nothing new to publish */
	/* a check 2 h old: cleared */
	p.calib_time_s = CAL_T0 - 3600; p.ts_ns = AT_H(1.5);
	cr_assert_eq(hav_fleet_put(f, &p), 1);
	cr_assert_eq(drain_alerts(f, al, 4), 1);
	cr_assert_str_eq(al[0].kind, "calibration_missing");
	cr_assert_eq(al[0].state, HAV_ALERT_CLEARED);
	/* the same check 25 h later, the tool used again: stale, raised again */
	p.ts_ns = AT_H(24.5);
	retime(&p, 6);
	cr_assert_eq(hav_fleet_put(f, &p), 1);
	cr_assert_eq(drain_alerts(f, al, 4), 1);
	cr_assert_eq(al[0].state, HAV_ALERT_RAISED);
	HAV_CHECK_REL(al[0].value, 25.5, 1e-9);
	cr_assert(strstr(al[0].message, "25.5 h old"), "%s", al[0].message);
	hav_fleet_destroy(f);
	hav_fleet_destroy(off);
	/* the config's range */
	c.calibration_max_age_h = -1;
	cr_assert_null(hav_fleet_create(&c));
	c.calibration_max_age_h = 0;
	c.calibration_tolerance_pct = 0;
	cr_assert_null(hav_fleet_create(&c));
}

Test(fleet, fault_alerts_follow_the_actuator)
{
	hav_fleet *f = mk();
	hav_fleet_alert al[4];

	cr_assert_eq(hav_fleet_fault(f, "d1", "2026-12-17", 1, 10), 0);
	cr_assert_eq(hav_fleet_fault(f, "d1", "2026-12-17", 1, 11), 0); /* still: no news */
	cr_assert_eq(drain_alerts(f, al, 4), 1);
	cr_assert_str_eq(al[0].alert_id, "fault/d1/2026-12-17");
	cr_assert_eq(al[0].raised_ns, 10u);
	cr_assert_eq(hav_fleet_fault(f, "d1", "2026-12-17", 0, 12), 0);
	cr_assert_eq(drain_alerts(f, al, 4), 1);
	cr_assert_eq(al[0].state, HAV_ALERT_CLEARED);
	cr_assert_eq(hav_fleet_fault(f, "bad id", "2026-12-17", 1, 13), -EINVAL);
	cr_assert_eq(hav_fleet_fault(f, "d1", "2026-13-01", 1, 13), -EINVAL);
	hav_fleet_destroy(f);
}

Test(fleet, acknowledgements_stick_and_the_earliest_wins)
{
	hav_fleet *f = mk();
	hav_fleet_alert al[4];
	hav_fleet_partial p = part("d1", "op-1", "2026-12-17", 10.0, 28800, 5);

	cr_assert_eq(hav_fleet_put(f, &p), 1);
	cr_assert_eq(drain_alerts(f, al, 4), 3);
	cr_assert_eq(hav_fleet_ack(f, "elv/op-1/2026-12-17", "supervisor-2", 200), 0);
	cr_assert_eq(hav_fleet_ack(f, "elv/op-1/2026-12-17", "supervisor-1", 100), 0);
	cr_assert_eq(hav_fleet_ack(f, "elv/op-1/2026-12-17", "supervisor-3", 300), 0);
	cr_assert_eq(drain_alerts(f, al, 4), 1);
	cr_assert_eq(al[0].state, HAV_ALERT_ACKNOWLEDGED);
	cr_assert_str_eq(al[0].ack_by, "supervisor-1");
	cr_assert_eq(al[0].changed_ns, 100u);
	cr_assert_eq(hav_fleet_ack(f, "elv/op-9/2026-12-17", "supervisor-1", 1), -ENOENT);
	cr_assert_eq(hav_fleet_ack(f, "elv/op-1/2026-12-17", "bad\nname", 1), -EINVAL);
	hav_fleet_destroy(f);
}

static void same_alert(const hav_fleet_alert *a, const hav_fleet_alert *b)
{
	cr_assert_str_eq(a->alert_id, b->alert_id);
	cr_assert_eq(a->state, b->state);
	cr_assert_eq(a->raised_ns, b->raised_ns);
	cr_assert_eq(a->changed_ns, b->changed_ns);
	cr_assert_str_eq(a->ack_by, b->ack_by);
	cr_assert_str_eq(a->message, b->message);
	cr_assert(a->value == b->value);
}

Test(fleet, a_late_instance_converges_on_what_the_first_one_published)
{
	hav_fleet *a = mk(), *b = mk();
	hav_fleet_alert out_a[8], out_b[8], x;
	hav_fleet_partial p;

	/* A sees the whole day; B starts late and sees only the latest partial */
	for (int i = 1; i <= 100; i++) {
		p = part("d1", "op-1", "2026-12-17", 9.0, 120.0 * i, (uint64_t)i);
		cr_assert_geq(hav_fleet_put(a, &p), 0);
	}
	cr_assert_eq(hav_fleet_ack(a, "eav/op-1/2026-12-17", "sup", 500), 0);
	cr_assert_eq(hav_fleet_put(b, &p), 1);
	/* B reads A's alerts (transient-local) and A reads B's */
	int na = drain_alerts(a, out_a, 8), nb = drain_alerts(b, out_b, 8);
	cr_assert_eq(na, 3);
	cr_assert_eq(nb, 3);
	for (int i = 0; i < na; i++)
		cr_assert_geq(hav_fleet_adopt(b, &out_a[i]), 0);
	for (int i = 0; i < nb; i++)
		cr_assert_geq(hav_fleet_adopt(a, &out_b[i]), 0);
	while (hav_fleet_next_alert(a, &x))
		cr_assert_fail("A has nothing to learn from B: %s", x.alert_id);
	nb = drain_alerts(b, out_b, 8);
	cr_assert_eq(nb, 3);
	for (int i = 0; i < 3; i++)
		same_alert(&out_a[i], &out_b[i]);
	cr_assert_eq(out_b[1].state, HAV_ALERT_ACKNOWLEDGED);
	/* adopting again changes nothing (no echo loop) */
	for (int i = 0; i < 3; i++)
		cr_assert_eq(hav_fleet_adopt(b, &out_a[i]), 0);
	hav_fleet_operator oa, ob;
	cr_assert_eq(hav_fleet_operator_get(a, "op-1", "2026-12-17", &oa), 0);
	cr_assert_eq(hav_fleet_operator_get(b, "op-1", "2026-12-17", &ob), 0);
	cr_assert(oa.a8 == ob.a8 && oa.points == ob.points);
	hav_fleet_destroy(a);
	hav_fleet_destroy(b);
}

Test(fleet, order_of_arrival_does_not_matter)
{
	hav_fleet *a = mk(), *b = mk();
	hav_fleet_partial ps[12];
	hav_fleet_operator oa, ob;
	int k = 0;

	for (int d = 0; d < 4; d++)
		for (int o = 0; o < 3; o++) {
			char dev[16], op[16];
			snprintf(dev, sizeof dev, "dev-%d", d);
			snprintf(op, sizeof op, "op-%d", o);
			ps[k] = part(dev, op, "2026-12-17", 1.0 + d + 0.5 * o, 500.0 + 100 * k,
				     (uint64_t)k);
			k++;
		}
	for (int i = 0; i < 12; i++)
		cr_assert_eq(hav_fleet_put(a, &ps[i]), 1);
	for (int i = 11; i >= 0; i--)
		cr_assert_eq(hav_fleet_put(b, &ps[(i * 5) % 12]), 1);
	for (int o = 0; o < 3; o++) {
		char op[16];
		snprintf(op, sizeof op, "op-%d", o);
		cr_assert_eq(hav_fleet_operator_get(a, op, "2026-12-17", &oa), 0);
		cr_assert_eq(hav_fleet_operator_get(b, op, "2026-12-17", &ob), 0);
		/* the same sum in another order: equal to rounding */
		HAV_CHECK_REL(oa.a8, ob.a8, 1e-14);
		cr_assert_eq(oa.n_tools, 4u);
		for (unsigned t = 0; t < 4; t++)
			cr_assert_str_eq(oa.tools[t].device_id, ob.tools[t].device_id);
	}
	hav_fleet_destroy(a);
	hav_fleet_destroy(b);
}

Test(fleet, hostile_partials_are_refused)
{
	hav_fleet *f = mk();
	hav_fleet_partial ok = part("d1", "op-1", "2026-12-17", 3.0, 600, 1), p;
	const char *bad_days[] = {"2026-02-30", "2026-02-29", "2100-02-29", "2026-13-01", "2026-00-10",
				  "2026-12-00", "2026-12-32", "2026-12-1", "2026-12-17 ", "2026-1-01", "26-12-17",
				  "2026-12-17x", "", "2026/12/17", "1969-12-31"};

	for (size_t i = 0; i < sizeof bad_days / sizeof *bad_days; i++) {
		p = ok;
		snprintf(p.day, sizeof p.day, "%s", bad_days[i]);
		cr_assert_eq(hav_fleet_put(f, &p), -EINVAL, "%s", bad_days[i]);
	}
	p = ok; p.device_id[0] = 0;                 cr_assert_eq(hav_fleet_put(f, &p), -EINVAL);
	p = ok; strcpy(p.operator_id, "op\n1");     cr_assert_eq(hav_fleet_put(f, &p), -EINVAL);
	p = ok; strcpy(p.operator_id, "%s%n");      cr_assert_eq(hav_fleet_put(f, &p), -EINVAL);
	p = ok; p.ahv = NAN;                        cr_assert_eq(hav_fleet_put(f, &p), -EINVAL);
	p = ok; p.a8 = -1;                          cr_assert_eq(hav_fleet_put(f, &p), -EINVAL);
	p = ok; p.points = INFINITY;                cr_assert_eq(hav_fleet_put(f, &p), -EINVAL);
	p = ok; p.trigger_s = 1e12;                 cr_assert_eq(hav_fleet_put(f, &p), -EINVAL);
	/* figures that do not agree (ISO 5349-1 eq. 2, the points) or beyond a sensor's: a
	 * forged A(8) lowered a person's dose against its own a_hv and time (an audit) */
	p = ok; p.a8 = 0.1;                         cr_assert_eq(hav_fleet_put(f, &p), -EINVAL);
	p = ok; p.a8 *= 1.00001; p.points = hav_points(p.a8);
	cr_assert_eq(hav_fleet_put(f, &p), -EINVAL);
	p = ok; p.points *= 0.5;                    cr_assert_eq(hav_fleet_put(f, &p), -EINVAL);
	p = ok; p.trigger_s = 6000;                 cr_assert_eq(hav_fleet_put(f, &p), -EINVAL);
	p = ok; p.ahv = 1e200; retime(&p, p.trigger_s);
	cr_assert_eq(hav_fleet_put(f, &p), -EINVAL);
	p = ok; p.run_ahv = 1e300;                  cr_assert_eq(hav_fleet_put(f, &p), -EINVAL);
	p = ok; p.a8 *= 1.0000001; p.points = hav_points(p.a8); /* rounding: within 1e-6 */
	cr_assert_eq(hav_fleet_put(f, &p), 1);
	p = ok; p.overload_s = 5; p.excluded_s = 1; cr_assert_eq(hav_fleet_put(f, &p), -EINVAL);
	p = ok; p.active = 2;                       cr_assert_eq(hav_fleet_put(f, &p), -EINVAL);
	p = ok; p.calib_time_s = -1;                cr_assert_eq(hav_fleet_put(f, &p), -EINVAL);
	p = ok; p.calib_time_s = 1LL << 33;         cr_assert_eq(hav_fleet_put(f, &p), -EINVAL);
	p = ok; p.calib_time_s = 1; p.calib_deviation_pct = NAN;
	cr_assert_eq(hav_fleet_put(f, &p), -EINVAL);
	p = ok; p.calib_time_s = 1; p.calib_deviation_pct = 2000;
	cr_assert_eq(hav_fleet_put(f, &p), -EINVAL);
	/* leap days that exist */
	p = ok; snprintf(p.day, sizeof p.day, "2024-02-29"); cr_assert_eq(hav_fleet_put(f, &p), 1);
	p = ok; snprintf(p.day, sizeof p.day, "2000-02-29"); cr_assert_eq(hav_fleet_put(f, &p), 1);
	hav_fleet_destroy(f);
	f = mk();
	cr_assert_eq(hav_fleet_put(NULL, &ok), -EINVAL);
	cr_assert_eq(hav_fleet_put(f, NULL), -EINVAL);
	size_t np, no, na;
	hav_fleet_counts(f, &np, &no, &na);
	cr_assert_eq(np + no + na, 0u);
	hav_fleet_destroy(f);
}

Test(fleet, limits_are_reported_not_overrun)
{
	hav_fleet_config c;
	hav_fleet *f;
	hav_fleet_partial p;
	char dev[16];

	hav_fleet_config_default(&c);
	c.max_partials = 100;
	f = hav_fleet_create(&c);
	for (int i = 0; i < HAV_FLEET_TOOLS; i++) {
		snprintf(dev, sizeof dev, "dev-%d", i);
		p = part(dev, "op-1", "2026-12-17", 1.0, 10, 1);
		cr_assert_eq(hav_fleet_put(f, &p), 1);
	}
	p = part("dev-x", "op-1", "2026-12-17", 1.0, 10, 1);
	cr_assert_eq(hav_fleet_put(f, &p), -ENOSPC); /* 65th tool of one person */
	for (int i = 0; i < 36; i++) {
		snprintf(dev, sizeof dev, "dev-%d", i);
		p = part(dev, "op-2", "2026-12-17", 1.0, 10, 1);
		cr_assert_eq(hav_fleet_put(f, &p), 1);
	}
	p = part("dev-0", "op-3", "2026-12-17", 1.0, 10, 1);
	cr_assert_eq(hav_fleet_put(f, &p), -ENOSPC); /* max_partials */
	/* what is held is intact and still updates */
	p = part("dev-0", "op-2", "2026-12-17", 2.0, 10, 2);
	cr_assert_eq(hav_fleet_put(f, &p), 1);
	hav_fleet_destroy(f);
	c.keep_days = 0;
	cr_assert_null(hav_fleet_create(&c));
	c.keep_days = 2; c.approach_fraction = 1.5;
	cr_assert_null(hav_fleet_create(&c));
	cr_assert_null(hav_fleet_create(NULL));
}

Test(fleet, old_days_are_forgotten)
{
	hav_fleet *f = mk(); /* keep_days 2 */
	hav_fleet_operator o;
	hav_fleet_partial p;
	size_t np, no, na;

	p = part("d1", "op-1", "2026-12-14", 9.0, 28800, 1);
	cr_assert_eq(hav_fleet_put(f, &p), 1);
	p = part("d1", "op-1", "2026-12-15", 1.0, 60, 2);
	cr_assert_eq(hav_fleet_put(f, &p), 1);
	p = part("d1", "op-1", "2026-12-17", 1.0, 60, 3);
	cr_assert_eq(hav_fleet_put(f, &p), 1);
	cr_assert_eq(hav_fleet_operator_get(f, "op-1", "2026-12-14", &o), -ENOENT);
	cr_assert_eq(hav_fleet_operator_get(f, "op-1", "2026-12-15", &o), 0);
	cr_assert_eq(hav_fleet_operator_get(f, "op-1", "2026-12-17", &o), 0);
	hav_fleet_counts(f, &np, &no, &na);
	cr_assert_eq(np, 2u);
	cr_assert_eq(no, 2u);
	cr_assert_eq(na, 0u); /* the 14th's alerts went with it */
	/* a late sample for the 15th still updates it */
	p = part("d1", "op-1", "2026-12-15", 1.0, 120, 4);
	cr_assert_eq(hav_fleet_put(f, &p), 1);
	cr_assert_eq(hav_fleet_operator_get(f, "op-1", "2026-12-15", &o), 0);
	HAV_CHECK_REL(o.a8, hav_a8(1.0, 120), 1e-12);
	hav_fleet_destroy(f);
}

/* Alerts another instance would not have raised are not adopted (an audit): a threshold
 * alert cleared, an id of one kind carrying another, a person's alert naming a tool, one
 * whose value is below its threshold. Held ahead of the crossing, each kept the real alert
 * from being raised and was republished as this instance's own. */
Test(fleet, forged_alerts_are_not_adopted)
{
	hav_fleet *a = mk(), *b = mk();
	hav_fleet_alert al[8], x, y;
	hav_fleet_partial p = part("d1", "op-2", "2026-12-17", 10.0, 14400, 5);

	/* real ones, from an instance that saw the crossing */
	cr_assert_eq(hav_fleet_put(a, &p), 1);
	cr_assert_eq(drain_alerts(a, al, 8), 3);
	cr_assert_str_eq(al[2].alert_id, "elv/op-2/2026-12-17");
	x = al[2];
	x.state = HAV_ALERT_CLEARED;
	cr_assert_eq(hav_fleet_adopt(b, &x), -EINVAL, "a threshold alert is never cleared");
	x = al[0];
	snprintf(x.kind, sizeof x.kind, "fault");
	cr_assert_eq(hav_fleet_adopt(b, &x), -EINVAL, "a tool's kind naming a person");
	/* the id alone wrong: an eav alert, everything of an elv one's but its id (its value
	 * 7.07 reaches the elv's threshold, a person's kind, no tool) */
	x = al[1];
	snprintf(x.kind, sizeof x.kind, "elv");
	cr_assert(x.value >= x.threshold && x.operator_id[0] && !x.device_id[0]);
	cr_assert_eq(hav_fleet_adopt(b, &x), -EINVAL, "the id is not the kind's");
	x = al[1];
	snprintf(x.device_id, sizeof x.device_id, "d1");
	cr_assert_eq(hav_fleet_adopt(b, &x), -EINVAL, "a person's alert names no tool");
	x = al[1];
	x.value = x.threshold * 0.5;
	cr_assert_eq(hav_fleet_adopt(b, &x), -EINVAL, "raised below its threshold");
	x = al[1];
	snprintf(x.alert_id, sizeof x.alert_id, "eav/op-3/2026-12-17");
	cr_assert_eq(hav_fleet_adopt(b, &x), -EINVAL, "the id names another person");
	/* a tool's alert under a person's id */
	cr_assert_eq(hav_fleet_fault(a, "d1", "2026-12-17", 1, 10), 0);
	cr_assert_eq(drain_alerts(a, &y, 1), 1);
	x = y;
	snprintf(x.operator_id, sizeof x.operator_id, "op-2");
	cr_assert_eq(hav_fleet_adopt(b, &x), -EINVAL, "a tool's alert names no person");
	/* nothing forged was held: b raises its own on the crossing, and adopts the real ones */
	cr_assert_eq(hav_fleet_put(b, &p), 1);
	cr_assert_eq(drain_alerts(b, al + 3, 5), 3);
	cr_assert_eq(al[5].state, HAV_ALERT_RAISED);
	cr_assert_str_eq(al[5].alert_id, "elv/op-2/2026-12-17");
	cr_assert_geq(hav_fleet_adopt(b, &y), 0);
	cr_assert_geq(hav_fleet_adopt(b, &al[1]), 0);
	hav_fleet_destroy(a);
	hav_fleet_destroy(b);
}

/* A partial is cumulative: one below the held (a lower trigger time, or a lower A(8) for the
 * same time) is refused, the dose kept (an audit: a forged one erased it) */
Test(fleet, a_partial_below_the_held_is_refused)
{
	hav_fleet *f = mk();
	hav_fleet_partial p = part("d1", "op-1", "2026-12-17", 6.0, 14400, 1), x;
	hav_fleet_operator o;

	cr_assert_eq(hav_fleet_put(f, &p), 1);
	x = part("d1", "op-1", "2026-12-17", 6.0, 600, 2);
	cr_assert_eq(hav_fleet_put(f, &x), -ESTALE);
	x = part("d1", "op-1", "2026-12-17", 0.1, 14400, 3);
	cr_assert_eq(hav_fleet_put(f, &x), -ESTALE);
	cr_assert_eq(hav_fleet_operator_get(f, "op-1", "2026-12-17", &o), 0);
	HAV_CHECK_REL(o.a8, hav_a8(6.0, 14400), 1e-12);
	/* the same again, or more: taken */
	cr_assert_eq(hav_fleet_put(f, &p), 0);
	x = part("d1", "op-1", "2026-12-17", 5.9, 15000, 4);
	cr_assert_eq(hav_fleet_put(f, &x), 1);
	x.active = 0; /* the same time and dose, the tool put down: taken */
	cr_assert_eq(hav_fleet_put(f, &x), 1);
	hav_fleet_destroy(f);
}
