// SPDX-License-Identifier: MIT
// havvalve: the set-point -> output state machine and its safety rules (see havvalve.h).
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "havvalve.h"

static double valve_safe_level(const valve_config *c)
{
	const hav_valvemap *m = &c->map;

	if (c->safe == VALVE_SAFE_STIFF)
		return hav_valvemap_output(m, c->safe_pressure_pa);
	return c->vent_output < m->out_min ? m->out_min
	       : c->vent_output > m->out_max ? m->out_max : c->vent_output;
}

void valve_follow_init(valve_follow *f, const valve_config *c)
{
	memset(f, 0, sizeof *f);
	f->c = c;
	f->state = VALVE_START;
	f->t_valid = -INFINITY;
	f->pressure_pa = c->safe == VALVE_SAFE_STIFF ? c->safe_pressure_pa : NAN;
	f->level = valve_safe_level(c);
	snprintf(f->why, sizeof f->why, "start: no set-point yet");
}

const char *valve_state_name(const valve_follow *f, char *buf, size_t n)
{
	if (f->state == VALVE_FOLLOWING)
		snprintf(buf, n, "following");
	else if (f->c->safe == VALVE_SAFE_STIFF)
		snprintf(buf, n, "safe (stiff %.0f Pa)", f->c->safe_pressure_pa);
	else
		snprintf(buf, n, "safe (vent)");
	return buf;
}

int valve_follow_safe(valve_follow *f, const char *why)
{
	if (f->state != VALVE_FOLLOWING)
		return VALVE_SAME;
	f->state = VALVE_SAFE;
	f->pressure_pa = f->c->safe == VALVE_SAFE_STIFF ? f->c->safe_pressure_pa : NAN;
	f->level = valve_safe_level(f->c);
	f->clamped = 0;
	snprintf(f->why, sizeof f->why, "%s", why);
	return VALVE_TRANSITION;
}

/* A sample that cannot be followed: one log line for each kind at its first in a run, the
 * count at the run's end (a publisher gone wrong, alternating kinds too, must not flood the
 * journal). */
static void valve_ignore(valve_follow *f, int kind, const char *what)
{
	f->ignored++;
	f->n_ignored_total++;
	if (!(f->ignore_kinds & (1u << kind)))
		valve_log(VALVE_WARN, "%s: set-point ignored: %s; the output stays as it is",
			  f->c->device_id, what);
	f->ignore_kinds |= 1u << kind;
}

/* The end of a run of ignored samples: its count, when more than its first was ignored. */
static void valve_ignored_end(valve_follow *f, const char *how)
{
	if (f->ignored > 1)
		valve_log(VALVE_WARN, "%s: %lu set-points in a row were ignored%s", f->c->device_id,
			  f->ignored, how);
	f->ignored = 0;
	f->ignore_kinds = 0;
}

int valve_follow_sample(valve_follow *f, double p_pa, const char *mode, double age_s,
			double now_s)
{
	const valve_config *c = f->c;
	char what[128];

	if (!isfinite(p_pa)) {
		snprintf(what, sizeof what, "pressure %g Pa is not finite", p_pa);
		valve_ignore(f, 1, what);
		return VALVE_SAME;
	}
	if (c->check_age && isfinite(age_s) && age_s > c->timeout_s) {
		snprintf(what, sizeof what, "stale (written %.1f s ago, timeout %g s)", age_s,
			 c->timeout_s);
		valve_ignore(f, 2, what);
		return VALVE_SAME;
	}
	/* a writer's clock that far ahead would make every sample fresh, the stale check off */
	if (c->check_age && isfinite(age_s) && age_s < -c->timeout_s) {
		snprintf(what, sizeof what, "written %.1f s in the future (its writer's clock is "
			 "ahead; timeout %g s)", -age_s, c->timeout_s);
		valve_ignore(f, 3, what);
		return VALVE_SAME;
	}
	valve_ignored_end(f, "");
	/* the timeout runs from the arrival (a sample accepted is at most timeout_s old then):
	 * from its writing, a writer's clock a little behind would make every sample expire
	 * before the next, a second later, and the valve chatter */
	f->t_valid = now_s;
	f->n_valid++;
	double q = hav_valvemap_clamp(&c->map, p_pa), level = hav_valvemap_output(&c->map, q);
	/* one line when clamping starts or moves to the other limit, not one per sample */
	if (q != p_pa && !(f->clamped && q == f->pressure_pa))
		valve_log(VALVE_WARN, "%s: set-point %g Pa clamped to %g Pa (the actuator's limits "
			  "%g..%g Pa)", c->device_id, p_pa, q, c->p_min_pa, c->p_max_pa);
	f->clamped = q != p_pa;
	f->pressure_pa = q;
	if (f->state != VALVE_FOLLOWING) {
		f->state = VALVE_FOLLOWING;
		f->level = level;
		/* any DDS writer on the domain chooses the mode: escaped, or a newline in it would
		 * forge a line of the journal, "<0>" and all */
		char m[64];
		(void)hav_device_id_escape(m, sizeof m, mode, SIZE_MAX); /* a cut one ends in ... */
		snprintf(f->why, sizeof f->why, "set-point received (mode %s)", m);
		return VALVE_TRANSITION;
	}
	if (level == f->level)
		return VALVE_SAME;
	f->level = level;
	return VALVE_MOVED;
}

int valve_follow_tick(valve_follow *f, double now_s)
{
	char why[96];

	if (f->state != VALVE_FOLLOWING || now_s - f->t_valid <= f->c->timeout_s)
		return VALVE_SAME;
	snprintf(why, sizeof why, "no valid set-point for %.1f s (timeout %g s)", now_s - f->t_valid,
		 f->c->timeout_s);
	valve_ignored_end(f, " meanwhile");
	return valve_follow_safe(f, why);
}
