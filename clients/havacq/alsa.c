// SPDX-License-Identifier: MIT
// havacq ALSA backend: an ALSA capture PCM (USB/PCIe DAQs, IEPE conditioners, USB Audio Class
// accelerometers), read non-blocking with its own htimestamp on CLOCK_MONOTONIC.
#include <errno.h>
#include <math.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <alsa/asoundlib.h>

#include "havacq.h"

typedef struct acq_alsa {
	acq_source s;
	snd_pcm_t *pcm;
	int fmt;
	size_t frame_bytes;
	snd_pcm_uframes_t period, buffer;
	float gain[ACQ_CH_MAX];
	uint8_t *buf;
	int started;
} acq_alsa;

static const snd_pcm_format_t acq_alsa_fmts[ACQ_FMT_COUNT] = {
	[ACQ_FMT_AUTO] = SND_PCM_FORMAT_UNKNOWN,  [ACQ_FMT_S16_LE] = SND_PCM_FORMAT_S16_LE,
	[ACQ_FMT_S24_LE] = SND_PCM_FORMAT_S24_LE, [ACQ_FMT_S24_3LE] = SND_PCM_FORMAT_S24_3LE,
	[ACQ_FMT_S32_LE] = SND_PCM_FORMAT_S32_LE, [ACQ_FMT_FLOAT_LE] = SND_PCM_FORMAT_FLOAT_LE,
};
/* auto: the deepest integer format first (an IEPE interface's 24 bits arrive in S32_LE) */
static const int acq_alsa_auto[] = {ACQ_FMT_S32_LE, ACQ_FMT_S24_LE, ACQ_FMT_S24_3LE,
				    ACQ_FMT_S16_LE, ACQ_FMT_FLOAT_LE};

/* alsa-lib prints its own diagnostics to stderr; every fault here is one line of ours */
static void acq_alsa_quiet(const char *file, int line, const char *function, int err,
			   const char *fmt, ...)
{
	(void)file, (void)line, (void)function, (void)err, (void)fmt;
}

static int acq_alsa_hw(acq_alsa *a, const acq_config *c, unsigned nch, char *err, size_t errlen)
{
	snd_pcm_hw_params_t *hw;
	unsigned rate = (unsigned)lround(c->rate_hz > 0.0 ? c->rate_hz : 48000.0);
	unsigned period_us = (unsigned)lround(c->period_ms * 1000.0);
	unsigned buffer_us = (unsigned)lround(c->buffer_ms * 1000.0);
	const char *name = c->pcm;
	int rc, dir = 0;

	snd_pcm_hw_params_alloca(&hw);
	if ((rc = snd_pcm_hw_params_any(a->pcm, hw)) < 0 ||
	    (rc = snd_pcm_hw_params_set_access(a->pcm, hw, SND_PCM_ACCESS_RW_INTERLEAVED)) < 0) {
		snprintf(err, errlen, "alsa: %s: no interleaved read access: %s", name,
			 snd_strerror(rc));
		return -EINVAL;
	}
	a->fmt = c->format;
	if (a->fmt == ACQ_FMT_AUTO) {
		for (size_t i = 0; i < sizeof acq_alsa_auto / sizeof acq_alsa_auto[0]; i++)
			if (snd_pcm_hw_params_test_format(a->pcm, hw, acq_alsa_fmts[acq_alsa_auto[i]]) == 0) {
				a->fmt = acq_alsa_auto[i];
				break;
			}
	}
	if (a->fmt == ACQ_FMT_AUTO ||
	    (rc = snd_pcm_hw_params_set_format(a->pcm, hw, acq_alsa_fmts[a->fmt])) < 0) {
		snprintf(err, errlen, "alsa: %s: takes no %s samples", name,
			 a->fmt == ACQ_FMT_AUTO ? "S32_LE, S24_LE, S24_3LE, S16_LE or FLOAT_LE"
						: acq_pcm_format_name(a->fmt));
		return -EINVAL;
	}
	if ((rc = snd_pcm_hw_params_set_channels(a->pcm, hw, nch)) < 0) {
		snprintf(err, errlen, "alsa: %s: cannot capture %u channels (--channels): %s", name,
			 nch, snd_strerror(rc));
		return -EINVAL;
	}
	/* the sensor's own rate or nothing: a resampler would filter the signal */
	snd_pcm_hw_params_set_rate_resample(a->pcm, hw, 0);
	if ((rc = snd_pcm_hw_params_set_rate(a->pcm, hw, rate, 0)) < 0) {
		snprintf(err, errlen, "alsa: %s: cannot capture at %u Hz (--rate): %s", name, rate,
			 snd_strerror(rc));
		return -EINVAL;
	}
	if ((rc = snd_pcm_hw_params_set_period_time_near(a->pcm, hw, &period_us, &dir)) < 0 ||
	    (rc = snd_pcm_hw_params_set_buffer_time_near(a->pcm, hw, &buffer_us, &dir)) < 0 ||
	    (rc = snd_pcm_hw_params(a->pcm, hw)) < 0) {
		snprintf(err, errlen, "alsa: %s: hardware parameters refused: %s", name,
			 snd_strerror(rc));
		return -EINVAL;
	}
	snd_pcm_hw_params_get_period_size(hw, &a->period, &dir);
	snd_pcm_hw_params_get_buffer_size(hw, &a->buffer);
	a->s.fs_hz = rate;
	a->s.nch = (int)nch;
	return 0;
}

static int acq_alsa_sw(acq_alsa *a, const char *name, char *err, size_t errlen)
{
	snd_pcm_sw_params_t *sw;
	int rc;

	snd_pcm_sw_params_alloca(&sw);
	if ((rc = snd_pcm_sw_params_current(a->pcm, sw)) < 0 ||
	    (rc = snd_pcm_sw_params_set_avail_min(a->pcm, sw, a->period)) < 0 ||
	    (rc = snd_pcm_sw_params_set_start_threshold(a->pcm, sw, 1)) < 0 ||
	    (rc = snd_pcm_sw_params_set_tstamp_mode(a->pcm, sw, SND_PCM_TSTAMP_ENABLE)) < 0 ||
	    (rc = snd_pcm_sw_params_set_tstamp_type(a->pcm, sw, SND_PCM_TSTAMP_TYPE_MONOTONIC)) < 0 ||
	    (rc = snd_pcm_sw_params(a->pcm, sw)) < 0) {
		snprintf(err, errlen, "alsa: %s: software parameters refused: %s", name,
			 snd_strerror(rc));
		return -EINVAL;
	}
	return 0;
}

/* The channel's gain, m/s^2 (or Pa) at digital full scale. */
static double acq_alsa_gain(const acq_config *c, int ch, int slot)
{
	double g;

	if (slot == HAV_CH_PRESSURE)
		return c->pressure_scale;
	if (c->scale > 0.0)
		g = c->scale;
	else
		g = c->full_scale_v / c->sens[c->nsens == 1 ? 0 : ch];
	return g * acq_config_factor(c, ch);
}

/* The device's own time of its newest frame: frame (read + avail) at tstamp. */
static void acq_alsa_observe(acq_alsa *a, size_t n, acq_obs *obs)
{
	snd_pcm_uframes_t avail = 0;
	snd_htimestamp_t ts;
	uint64_t t, now;

	obs->valid = 0;
	if (snd_pcm_htimestamp(a->pcm, &avail, &ts) < 0 || (ts.tv_sec == 0 && ts.tv_nsec == 0))
		return;
	t = (uint64_t)ts.tv_sec * UINT64_C(1000000000) + (uint64_t)ts.tv_nsec;
	now = acq_now_ns();
	/* a plugin without hardware time may give another clock's or a stale stamp */
	if (t > now || now - t > UINT64_C(1000000000) || avail > a->buffer)
		return;
	obs->valid = 1;
	obs->k = n + avail;
	obs->t_ns = t;
}

static ssize_t acq_alsa_read(acq_source *s, float *v, size_t n, acq_obs *obs, int timeout_ms,
			     char *err, size_t errlen)
{
	acq_alsa *a = s->priv;
	snd_pcm_sframes_t r;
	snd_pcm_uframes_t want = n < a->period ? n : a->period;
	int w;

	obs->valid = 0;
	if (!a->started) {
		if ((r = snd_pcm_start(a->pcm)) < 0 && snd_pcm_state(a->pcm) != SND_PCM_STATE_RUNNING) {
			snprintf(err, errlen, "alsa: start: %s", snd_strerror((int)r));
			return r == -ENODEV || r == -EBADFD ? -ENODEV : (ssize_t)r;
		}
		a->started = 1;
	}
	r = snd_pcm_readi(a->pcm, a->buf, want);
	if (r == -EAGAIN) {
		w = snd_pcm_wait(a->pcm, timeout_ms);
		if (w == 0 || w == -EINTR)
			return 0;
		r = w < 0 ? w : snd_pcm_readi(a->pcm, a->buf, want);
		if (r == -EAGAIN || r == -EINTR)
			return 0;
	}
	if (r == -EINTR)
		return 0;
	if (r == -EPIPE || r == -ESTRPIPE) {
		/* overrun (or a suspend): the device goes on from now after a prepare */
		snprintf(err, errlen, "alsa: %s", r == -EPIPE ? "overrun (xrun)" : "suspended");
		if ((w = snd_pcm_recover(a->pcm, (int)r, 1)) < 0) {
			snprintf(err, errlen, "alsa: cannot recover from %s: %s",
				 r == -EPIPE ? "an xrun" : "a suspend", snd_strerror(w));
			return -ENODEV;
		}
		a->started = 0;
		return -EPIPE;
	}
	if (r == -ENODEV || r == -EBADFD || r == -EIO || r == -ENOTTY) {
		snprintf(err, errlen, "alsa: read: %s (the device has gone)", snd_strerror((int)r));
		return -ENODEV;
	}
	if (r < 0) {
		snprintf(err, errlen, "alsa: read: %s", snd_strerror((int)r));
		return (ssize_t)r;
	}
	if (r == 0) {
		/* a blocking capture never returns nothing: a file source (alsa-lib's file
		 * plugin with an infile) has come to its end */
		snprintf(err, errlen, "alsa: the PCM delivered no more frames (its end)");
		return -ENODATA;
	}
	acq_pcm_decode(a->fmt, a->buf, (size_t)r, s->nch, a->gain, v);
	acq_alsa_observe(a, (size_t)r, obs);
	return (ssize_t)r;
}

static void acq_alsa_close(acq_source *s)
{
	acq_alsa *a;

	if (!s)
		return;
	a = s->priv;
	if (a->pcm) {
		/* the device may have gone already: drop and close can only fail then */
		snd_pcm_drop(a->pcm);
		snd_pcm_close(a->pcm);
	}
	free(a->buf);
	free(a);
}

acq_source *acq_alsa_open(const acq_config *c, char *err, size_t errlen)
{
	acq_alsa *a = calloc(1, sizeof *a);
	unsigned nch = c->nmap ? (unsigned)c->nmap : 3;
	int rc;

	if (!a) {
		snprintf(err, errlen, "out of memory");
		errno = ENOMEM;
		return NULL;
	}
	snd_lib_error_set_handler(acq_alsa_quiet);
	a->s.kind = "alsa";
	a->s.priv = a;
	a->s.read = acq_alsa_read;
	a->s.close = acq_alsa_close;
	rc = snd_pcm_open(&a->pcm, c->pcm, SND_PCM_STREAM_CAPTURE, SND_PCM_NONBLOCK);
	if (rc < 0) {
		snprintf(err, errlen, "alsa: cannot open capture PCM \"%s\": %s", c->pcm,
			 snd_strerror(rc));
		a->pcm = NULL;
		acq_alsa_close(&a->s);
		errno = rc == -EINVAL ? ENOENT : -rc;
		return NULL;
	}
	if ((rc = acq_alsa_hw(a, c, nch, err, errlen)) < 0 ||
	    (rc = acq_alsa_sw(a, c->pcm, err, errlen)) < 0)
		goto fail;
	for (unsigned ch = 0; ch < nch; ch++) {
		a->s.default_map[ch] = ch < HAV_CH_COUNT && (nch == 3 || nch == 6) ? (int)ch : -1;
		int slot = c->nmap ? c->map[ch] : a->s.default_map[ch];
		double g = acq_alsa_gain(c, (int)ch, slot);
		if (slot == HAV_CH_PRESSURE && !(g > 0.0)) {
			snprintf(err, errlen, "alsa: the pressure channel needs [alsa] pressure_scale "
				 "(Pa at digital full scale)");
			rc = -EINVAL;
			goto fail;
		}
		a->gain[ch] = (float)g;
		a->s.full_scale[ch] = g;
	}
	a->frame_bytes = acq_pcm_format_bytes(a->fmt) * nch;
	if (!(a->buf = malloc(a->period * a->frame_bytes))) {
		snprintf(err, errlen, "out of memory");
		rc = -ENOMEM;
		goto fail;
	}
	if ((rc = snd_pcm_prepare(a->pcm)) < 0) {
		snprintf(err, errlen, "alsa: %s: prepare: %s", c->pcm, snd_strerror(rc));
		goto fail;
	}
	a->s.block = a->period;
	snprintf(a->s.desc, sizeof a->s.desc, "%s: %s, %u channels, %.9g Hz, period %lu, buffer %lu",
		 c->pcm, acq_pcm_format_name(a->fmt), nch, a->s.fs_hz, (unsigned long)a->period,
		 (unsigned long)a->buffer);
	return &a->s;
fail:
	acq_alsa_close(&a->s);
	errno = -rc;
	return NULL;
}
