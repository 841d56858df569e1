// SPDX-License-Identifier: MIT
// Partial exposure per (device, operator, day) and the daily exposure of a person (partial.h).
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "compsum.h"
#include "exposure.h"
#include "partial.h"

static const char *const trigger_names[] = {"always", "fop", "level"};
static const char *const mode_names[HAV_PMODE_COUNT] = {
	"none", "off", "passive", "manual", "idle", "switched_off", "tracking", "hold", "fault"};

const char *hav_partial_mode_name(unsigned mode)
{
	return mode < HAV_PMODE_COUNT ? mode_names[mode] : "?";
}

const char *hav_partial_mode_label(unsigned mode, char buf[24])
{
	if (mode < HAV_PMODE_COUNT)
		snprintf(buf, 24, "%s", mode_names[mode]);
	else
		snprintf(buf, 24, "mode_%u", mode);
	return buf;
}

int hav_partial_mode_from_name(const char *name)
{
	for (int i = 0; name && i < HAV_PMODE_COUNT; i++)
		if (!strcmp(name, mode_names[i]))
			return i;
	return -1;
}

int hav_trigger_test(enum hav_trigger rule, int f_op_valid, double span_ahv, double floor)
{
	switch (rule) {
	case HAV_TRIGGER_ALWAYS: return 1;
	case HAV_TRIGGER_FOP: return f_op_valid != 0;
	case HAV_TRIGGER_LEVEL: return span_ahv >= floor; /* NaN: not reached */
	}
	return 0;
}

const char *hav_trigger_name(enum hav_trigger rule)
{
	return (unsigned)rule < 3 ? trigger_names[rule] : "?";
}

int hav_trigger_from_name(const char *name)
{
	for (int i = 0; name && i < 3; i++)
		if (!strcmp(name, trigger_names[i]))
			return i;
	return -1;
}

void hav_partial_reset(hav_partial *p)
{
	if (p)
		memset(p, 0, sizeof *p);
}

int hav_partial_add(hav_partial *p, const double span_ahw[3], double span_s, int triggered,
		    unsigned flags, unsigned mode)
{
	if (!p || !span_ahw || !isfinite(span_s) || span_s <= 0 || mode >= HAV_PMODE_COUNT)
		return -EINVAL;
	if (!triggered) {
		p->idle_s += span_s;
		p->spans++;
		return 0;
	}
	if (flags == 0) {
		for (int a = 0; a < 3; a++)
			if (!isfinite(span_ahw[a]) || span_ahw[a] < 0)
				return -EINVAL;
		/* the span's a_hw^2 times its duration is its integral of a_w^2 dt */
		for (int a = 0; a < 3; a++)
			hav_comp_add(&p->energy[a], &p->energy_c[a], span_ahw[a] * span_ahw[a] * span_s);
		hav_comp_add(&p->trigger_s, &p->trigger_c, span_s);
	} else {
		p->excluded_s += span_s;
		for (int b = 0; b < HAV_FLAG_COUNT; b++)
			if (flags & (1u << b))
				p->flag_s[b] += span_s;
		p->flags_seen |= flags & ((1u << HAV_FLAG_COUNT) - 1);
	}
	p->mode_s[mode] += span_s;
	p->spans++;
	return 0;
}

void hav_partial_get(const hav_partial *p, hav_partial_result *out)
{
	double e = 0, s = 0, t = p->trigger_s + p->trigger_c;

	memset(out, 0, sizeof *out);
	for (int a = 0; a < 3; a++) {
		double ea = p->energy[a] + p->energy_c[a];
		e += ea;
		out->ahw[a] = t > 0 ? sqrt(ea / t) : 0;
		s += out->ahw[a] * out->ahw[a];
	}
	out->ahv = sqrt(s);
	out->trigger_s = t;
	out->excluded_s = p->excluded_s;
	out->a8 = hav_a8_from_energy(e);
	out->points = hav_points(out->a8);
}

static int good_time(double t, double day_s)
{
	return isfinite(t) && t >= 0 && t <= day_s;
}

int hav_partial_check(const hav_partial *p, double day_s)
{
	if (!p || !isfinite(day_s) || day_s <= 0)
		return -EINVAL;
	for (int a = 0; a < 3; a++) {
		double ea = p->energy[a] + p->energy_c[a];
		/* each term finite is not enough: two of 1e308 make an infinite A(8); and no
		 * energy beyond what the trigger time holds at the largest weighted level */
		if (!isfinite(p->energy[a]) || !isfinite(p->energy_c[a]) || !isfinite(ea) ||
		    ea < 0 || !(ea <= (p->trigger_s + 1e-6) * HAV_AW_MAX * HAV_AW_MAX))
			return -EINVAL;
	}
	if (!isfinite(p->trigger_c) || fabs(p->trigger_c) > 1e-6 * (p->trigger_s + 1) ||
	    !good_time(p->trigger_s, day_s) || !good_time(p->excluded_s, day_s) ||
	    !good_time(p->idle_s, day_s) ||
	    !good_time(p->trigger_s + p->excluded_s + p->idle_s, day_s))
		return -EINVAL;
	for (int b = 0; b < HAV_FLAG_COUNT; b++)
		if (!good_time(p->flag_s[b], p->excluded_s))
			return -EINVAL;
	if (p->flags_seen >> HAV_FLAG_COUNT)
		return -EINVAL;
	double m = 0;
	for (int i = 0; i < HAV_PMODE_COUNT; i++) {
		if (!good_time(p->mode_s[i], day_s))
			return -EINVAL;
		m += p->mode_s[i];
	}
	/* each span's time went to one mode and to trigger_s or excluded_s: sums rounded alike */
	if (m > (p->trigger_s + p->excluded_s) * (1 + 1e-9) + 1e-6)
		return -EINVAL;
	return 0;
}

double hav_a8_total(const double *a8, unsigned n)
{
	double s = 0;

	for (unsigned i = 0; i < n; i++) {
		if (!isfinite(a8[i]) || a8[i] < 0)
			return NAN;
		s += a8[i] * a8[i];
	}
	return sqrt(s);
}

double hav_time_to_limit_after(double a8, double ahv, double limit)
{
	double left;

	if (!isfinite(a8) || a8 < 0 || !(ahv >= 0) || !isfinite(limit) || limit <= 0)
		return NAN;
	left = limit * limit - a8 * a8;
	if (left <= 0)
		return 0;
	if (ahv == 0 || isinf(ahv))
		return ahv == 0 ? INFINITY : 0;
	return HAV_T0_S * left / (ahv * ahv);
}
