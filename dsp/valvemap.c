// SPDX-License-Identifier: MIT
// Pressure -> regulator output of havvalve (see valvemap.h).
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "valvemap.h"

static int limits_check(double p_min_pa, double p_max_pa, double out_min, double out_max,
			char *err, size_t errlen)
{
	if (!isfinite(p_min_pa) || !isfinite(p_max_pa) || p_min_pa >= p_max_pa) {
		snprintf(err, errlen, "pressure limits %g..%g Pa: need finite p_min < p_max",
			 p_min_pa, p_max_pa);
		return -EINVAL;
	}
	if (!isfinite(out_min) || !isfinite(out_max) || out_min >= out_max) {
		snprintf(err, errlen, "output limits %g..%g: need finite output_min < output_max",
			 out_min, out_max);
		return -EINVAL;
	}
	return 0;
}

int hav_valvemap_linear(hav_valvemap *m, double p_min_pa, double p_max_pa, double gain,
			double offset, double out_min, double out_max, char *err, size_t errlen)
{
	int rc = limits_check(p_min_pa, p_max_pa, out_min, out_max, err, errlen);

	if (rc < 0)
		return rc;
	if (!isfinite(gain) || !isfinite(offset)) {
		snprintf(err, errlen, "gain %g, offset %g: need finite values", gain, offset);
		return -EINVAL;
	}
	/* a straight line is the table of its two end points */
	const double p[2] = {p_min_pa, p_max_pa};
	const double out[2] = {offset + gain * p_min_pa, offset + gain * p_max_pa};
	return hav_valvemap_table(m, p_min_pa, p_max_pa, p, out, 2, out_min, out_max, err, errlen);
}

int hav_valvemap_table(hav_valvemap *m, double p_min_pa, double p_max_pa, const double *p,
		       const double *out, int n, double out_min, double out_max, char *err,
		       size_t errlen)
{
	int rc = limits_check(p_min_pa, p_max_pa, out_min, out_max, err, errlen);

	if (rc < 0)
		return rc;
	if (!p || !out || n < 2 || n > HAV_VALVEMAP_MAX_POINTS) {
		snprintf(err, errlen, "table: %d points (expected 2..%d)", n,
			 HAV_VALVEMAP_MAX_POINTS);
		return -EINVAL;
	}
	for (int i = 0; i < n; i++) {
		if (!isfinite(p[i]) || !isfinite(out[i])) {
			snprintf(err, errlen, "table: point %d is not finite", i + 1);
			return -EINVAL;
		}
		if (i && p[i] <= p[i - 1]) {
			snprintf(err, errlen, "table: point %d: %g Pa does not increase on %g Pa",
				 i + 1, p[i], p[i - 1]);
			return -EINVAL;
		}
	}
	/* a regulator's output follows its pressure one way (flat stretches allowed: a dead
	 * zone); a table that turns back is a typo that would send two pressures one output */
	for (int i = 1, way = 0, since = 1; i < n; i++) {
		int w = (out[i] > out[i - 1]) - (out[i] < out[i - 1]);
		if (w && way && w != way) {
			snprintf(err, errlen, "table: point %d: output %g turns back (the outputs %s "
				 "from point %d to %d): a regulator's output goes one way with its "
				 "pressure", i + 1, out[i], way > 0 ? "rise" : "fall", since, i);
			return -EINVAL;
		}
		if (w && !way) {
			way = w;
			since = i;
		}
	}
	memset(m, 0, sizeof *m);
	m->p_min_pa = p_min_pa;
	m->p_max_pa = p_max_pa;
	m->out_min = out_min;
	m->out_max = out_max;
	m->n = n;
	memcpy(m->p, p, (size_t)n * sizeof *p);
	memcpy(m->out, out, (size_t)n * sizeof *out);
	return 0;
}

double hav_valvemap_clamp(const hav_valvemap *m, double p_pa)
{
	if (!isfinite(p_pa))
		return NAN;
	/* + 0.0: a set-point (or a p_min_pa) of -0 is 0 Pa */
	return (p_pa < m->p_min_pa ? m->p_min_pa : p_pa > m->p_max_pa ? m->p_max_pa : p_pa) + 0.0;
}

int hav_valvemap_holds(const hav_valvemap *m, double p_pa)
{
	double p = hav_valvemap_clamp(m, p_pa);

	return isfinite(p) && (p < m->p[0] || p > m->p[m->n - 1]);
}

double hav_valvemap_unclamped(const hav_valvemap *m, double p_pa)
{
	double p = hav_valvemap_clamp(m, p_pa);
	int i = 1;

	if (!isfinite(p))
		return NAN;
	if (p <= m->p[0])
		return m->out[0];
	if (p >= m->p[m->n - 1])
		return m->out[m->n - 1];
	while (p > m->p[i])
		i++;
	double u = (p - m->p[i - 1]) / (m->p[i] - m->p[i - 1]);
	return m->out[i - 1] + u * (m->out[i] - m->out[i - 1]);
}

double hav_valvemap_output(const hav_valvemap *m, double p_pa)
{
	double o = hav_valvemap_unclamped(m, p_pa);

	if (!isfinite(o))
		return NAN;
	return o < m->out_min ? m->out_min : o > m->out_max ? m->out_max : o;
}

int hav_valvemap_cuts(const hav_valvemap *m, double p_pa)
{
	/* a map that meets a limit but for rounding (10 V at 45 kPa of 10/45000 V/Pa) is not
	 * cut there */
	double o = hav_valvemap_unclamped(m, p_pa), tol = 1e-9 * (m->out_max - m->out_min);

	return o < m->out_min - tol || o > m->out_max + tol;
}

/* The map goes one way (hav_valvemap_table): its extremes are at the actuator's limits. */
int hav_valvemap_saturates(const hav_valvemap *m, double *p_at)
{
	const double ends[2] = {m->p_min_pa, m->p_max_pa};

	for (int i = 0; i < 2; i++)
		if (hav_valvemap_cuts(m, ends[i])) {
			if (p_at)
				*p_at = ends[i];
			return 1;
		}
	return 0;
}

long hav_valvemap_iio_raw(double volts, double scale_mv, double offset, long raw_min,
			  long raw_max)
{
	double r;

	if (!isfinite(volts) || !(scale_mv > 0.0) || !isfinite(offset))
		return raw_min;
	/* Documentation/ABI/testing/sysfs-bus-iio: value in mV = (raw + offset) * scale; the
	 * nearest code, halves away from zero as round() */
	r = round(volts * 1000.0 / scale_mv - offset);
	if (r <= (double)raw_min)
		return raw_min;
	if (r >= (double)raw_max)
		return raw_max;
	return (long)r;
}

double hav_valvemap_iio_volts(long raw, double scale_mv, double offset)
{
	return ((double)raw + offset) * scale_mv * 1e-3;
}

void hav_valvemap_range(const hav_valvemap *m, double *lo, double *hi)
{
	double a = hav_valvemap_output(m, m->p_min_pa), b = hav_valvemap_output(m, m->p_max_pa);

	/* one way: the extremes are at the actuator's limits */
	*lo = a < b ? a : b;
	*hi = a < b ? b : a;
}

long long hav_valvemap_pwm_duty(double frac, long long period_ns)
{
	if (period_ns <= 0 || !(frac > 0.0))
		return 0;
	if (frac >= 1.0)
		return period_ns;
	return (long long)round(frac * (double)period_ns);
}
