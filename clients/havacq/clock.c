// SPDX-License-Identifier: MIT
// havacq timing: frame times from the sample count, anchored to the device's own timestamps.
//
// A sample clock is a crystal: its rate is constant to a few ppm over minutes and differs from
// CLOCK_MONOTONIC's by up to ~100 ppm. The device's observations (ALSA's htimestamp, the IIO
// timestamp channel, or the arrival time of a read) jitter by the scheduler's latency, so the
// times are a straight line fitted through them: t(k) = mt + slope * (k - mk), with
// exponentially weighted least squares (time constant tau_s) in centred form, which keeps
// full precision with k in the billions and t in ns.
#include <math.h>
#include <string.h>
#include <time.h>

#include "havacq.h"

#define ACQ_CLOCK_TAU_S   30.0   /* forgetting time constant, s */
#define ACQ_CLOCK_MAX_PPM 1000.0 /* a sample clock off by more is a misconfigured rate */
#define ACQ_CLOCK_MIN_SPAN_S 0.5 /* the slope is estimated only over at least this */

uint64_t acq_now_ns(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (uint64_t)ts.tv_sec * UINT64_C(1000000000) + (uint64_t)ts.tv_nsec;
}

void acq_clock_init(acq_clock *c, double fs_hz)
{
	memset(c, 0, sizeof *c);
	c->fs_hz = fs_hz;
	c->nominal = 1e9 / fs_hz;
	c->slope = c->prior = c->nominal;
	c->tau_s = ACQ_CLOCK_TAU_S;
	c->max_ppm = ACQ_CLOCK_MAX_PPM;
}

static void acq_clock_anchor(acq_clock *c, double k, double t)
{
	c->w = 1.0;
	c->mk = k;
	c->mt = t;
	c->vk = c->ckt = 0.0;
	c->span = 0.0;
	c->k_last = k;
	c->anchored = 1;
}

void acq_clock_observe(acq_clock *c, uint64_t k, uint64_t t_ns)
{
	double kd = (double)k, td = (double)t_ns, dk, dt, a, lim;

	if (!c->anchored) {
		acq_clock_anchor(c, kd, td);
		return;
	}
	if (kd < c->k_last)
		return; /* an observation older than the last: nothing new */
	/* the weights decay with the frames elapsed, so the memory is tau_s of signal whatever
	 * the block size */
	c->w = c->w * exp(-(kd - c->k_last) / (c->fs_hz * c->tau_s)) + 1.0;
	c->span += kd - c->k_last;
	c->k_last = kd;
	a = 1.0 / c->w;
	dk = kd - c->mk;
	dt = td - c->mt;
	c->mk += a * dk;
	c->mt += a * dt;
	c->vk = (1.0 - a) * (c->vk + a * dk * dk);
	c->ckt = (1.0 - a) * (c->ckt + a * dk * dt);
	if (c->span < ACQ_CLOCK_MIN_SPAN_S * c->fs_hz || !(c->vk > 0.0)) {
		c->slope = c->prior;
		return;
	}
	c->raw_ppm = (c->ckt / c->vk / c->nominal - 1.0) * 1e6;
	lim = c->max_ppm * 1e-6 * c->nominal;
	c->slope = c->ckt / c->vk;
	if (!(c->slope <= c->nominal + lim))
		c->slope = c->nominal + lim;
	if (!(c->slope >= c->nominal - lim))
		c->slope = c->nominal - lim;
}

void acq_clock_gap(acq_clock *c)
{
	c->prior = c->slope;
	c->anchored = 0;
}

void acq_clock_stamp(acq_clock *c, uint64_t k0, size_t n, uint64_t now_ns, uint64_t *t_ns)
{
	const uint64_t lead = now_ns + ACQ_T_LEAD_MAX_NS;

	if (!c->anchored) /* no observation at all: the block's end is now */
		acq_clock_anchor(c, (double)(k0 + n), (double)now_ns);
	for (size_t i = 0; i < n; i++) {
		double t = c->mt + c->slope * ((double)(k0 + i) - c->mk);
		uint64_t u = t > 1.0 ? (uint64_t)llround(t) : 1u;
		if (u < c->last_t) {
			u = c->last_t;
			c->clamped++;
		} else if (u > lead) {
			u = lead > c->last_t ? lead : c->last_t;
			c->clamped++;
		}
		t_ns[i] = c->last_t = u;
	}
}

double acq_clock_drift_ppm(const acq_clock *c)
{
	return (c->slope / c->nominal - 1.0) * 1e6;
}
