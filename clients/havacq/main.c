// SPDX-License-Identifier: MIT
// havacq: one real sensor (ALSA capture or a Linux IIO buffer) streamed into havd.
//
// One process per device, one stream through libhavtune's producer. The capture never waits
// for havd: a full ring drops and counts, and while havd is away (restarting) the frames are
// counted as lost and the next one written carries HAV_SHM_FRAME_GAP. A device that goes
// away detaches with BYE and is opened again with a doubling wait; so is havd. SIGTERM and
// SIGINT drain the ring and detach.
#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <systemd/sd-daemon.h>

#include <havtune/producer.h>

#include "cli.h"
#include "clientcfg.h"
#include "day.h"
#include "havacq.h"

static volatile sig_atomic_t acq_stop;

static void acq_on_signal(int sig)
{
	(void)sig;
	acq_stop = 1;
}

typedef struct acq_stats {
	uint64_t frames;     /* captured */
	uint64_t gaps;       /* frames written with HAV_SHM_FRAME_GAP */
	uint64_t overruns;   /* ALSA xruns, IIO buffer overflows */
	uint64_t dropped;    /* frames the ring had no room for (earlier producers included) */
	uint64_t lost;       /* frames captured while havd was away */
	uint64_t attaches;
	uint64_t device_losses;
} acq_stats;

typedef struct acq_run {
	acq_config *c;
	acq_source *src;
	hav_producer *p;
	hav_producer_config pc;
	char sock[300];
	acq_clock clk;
	int map[ACQ_CH_MAX];
	int nch;
	int pressure;          /* a channel carries the absorber's pressure */
	size_t block;
	float *vals, *frames, *press;
	uint64_t *t;
	uint64_t k;            /* frames since the source opened: the clock's index */
	int gap;               /* the next frame written carries GAP */
	acq_stats st;
	double attach_wait, open_wait;
	uint64_t next_attach, next_open, next_report;
	int attach_failing, open_failing, ready;
	int calib_warned;      /* the calibration record's problem was said (once per problem) */
	hav_producer_instrument ins; /* the handle sensor, with the stream's map */
	double fs_hz;
} acq_run;

static void acq_sleep_ms(long ms)
{
	struct timespec ts = {ms / 1000, (ms % 1000) * 1000000L};

	nanosleep(&ts, NULL); /* unchecked: EINTR (a signal) only shortens it */
}

static uint64_t acq_after(double s)
{
	return acq_now_ns() + (uint64_t)(s * 1e9);
}

/* ---- the map from capture channels to frame slots ---- */

static int acq_map_setup(acq_run *r, char *err, size_t errlen)
{
	const acq_config *c = r->c;
	unsigned present = 0;

	r->nch = r->src->nch;
	r->pressure = 0;
	for (int ch = 0; ch < r->nch; ch++) {
		r->map[ch] = c->nmap ? (ch < c->nmap ? c->map[ch] : -1) : r->src->default_map[ch];
		if (r->map[ch] >= 0 && r->map[ch] < HAV_CH_COUNT)
			present |= 1u << r->map[ch];
		r->pressure |= r->map[ch] == HAV_CH_PRESSURE;
	}
	if (!present) {
		snprintf(err, errlen, "%s: no channel maps to an axis: give --channels (e.g. x,y,z) "
			 "for its %d channels", r->src->desc, r->nch);
		return -EINVAL;
	}
	hav_producer_config_default(&r->pc, c->device_id, r->src->fs_hz);
	r->pc.socket_path = r->sock;
	r->pc.present = present;
	r->pc.timeout_s = 0.5; /* the capture goes on meanwhile: never wait long for havd */
	r->pc.range = c->range;
	for (int s = 0; s < HAV_SHM_SLOTS; s++)
		r->pc.channel_map[s] = -1;
	for (int ch = 0; ch < r->nch; ch++)
		if (r->map[ch] >= 0 && r->map[ch] < HAV_CH_COUNT) {
			r->pc.channel_map[r->map[ch]] = ch;
			if (c->range == 0.0 && r->src->full_scale[ch] > r->pc.range)
				r->pc.range = r->src->full_scale[ch];
		}
	if (r->pc.range > HAV_SHM_RANGE_MAX)
		r->pc.range = 0.0; /* beyond what the ABI declares: unknown */
	acq_config_instrument(c, r->map, r->nch, &r->ins);
	return 0;
}

static int acq_buffers(acq_run *r)
{
	r->block = r->src->block ? r->src->block : 1024;
	if (r->block > ACQ_BLOCK_MAX)
		r->block = ACQ_BLOCK_MAX;
	free(r->vals), free(r->frames), free(r->press), free(r->t);
	r->vals = malloc(sizeof(float) * ACQ_CH_MAX * r->block);
	r->frames = malloc(sizeof(float) * HAV_SHM_SLOTS * r->block);
	r->press = malloc(sizeof(float) * r->block);
	r->t = malloc(sizeof(uint64_t) * r->block);
	return r->vals && r->frames && r->press && r->t ? 0 : -ENOMEM;
}

/* ---- havd ---- */

static void acq_notify_status(acq_run *r, const char *what)
{
	char line[300];

	snprintf(line, sizeof line, "STATUS=%s: %s, %.9g Hz, drift %+.1f ppm, %llu gaps",
		 r->c->device_id, what, r->fs_hz, acq_clock_drift_ppm(&r->clk),
		 (unsigned long long)r->st.gaps);
	sd_notify(0, line);
}

static void acq_detach(acq_run *r, const char *why)
{
	if (!r->p)
		return;
	r->st.dropped += hav_producer_dropped(r->p);
	/* a havd that has gone cannot be told goodbye: the hang-up says it */
	hav_producer_detach(r->p);
	r->p = NULL;
	acq_log(ACQ_LOG_NOTICE, "detached from havd (%s)", why);
}

/* Attach when due; 0, or -EINVAL when havd can never take these settings (exit 2). */
static int acq_attach(acq_run *r)
{
	char err[512];

	/* a stream without its device would only hold havd's slot for the id */
	if (r->p || !r->src || acq_now_ns() < r->next_attach)
		return 0;
	/* the latest check on record, read at every attach: one made while havacq was stopped
	 * goes out with the next stream. A record that cannot be trusted is said once and the
	 * stream goes out as having none (havfleet then raises calibration_missing where a
	 * check is required). */
	hav_producer_calibration cal;
	int have_cal = acq_calib_last(r->c, &cal, err, sizeof err);
	if (have_cal < 0) {
		if (!r->calib_warned)
			acq_log(ACQ_LOG_WARN, "calibration record: %s: the stream goes out with no "
				"check on record", err);
		r->calib_warned = 1;
		memset(&cal, 0, sizeof cal);
	} else {
		r->calib_warned = 0;
	}
	r->p = hav_producer_attach_instr(&r->pc, r->c->operator_id, &cal, &r->ins, err,
					 sizeof err);
	if (!r->p && errno == EINVAL && cal.time_s) {
		/* the record passed our reading but not the ABI's rule (a deviation beyond it,
		 * a time ahead of this clock): the same as an untrusted record */
		acq_log(ACQ_LOG_WARN, "calibration record refused: %s: the stream goes out with no "
			"check on record", err);
		memset(&cal, 0, sizeof cal);
		r->p = hav_producer_attach_instr(&r->pc, r->c->operator_id, &cal, &r->ins, err,
						 sizeof err);
	}
	if (!r->p) {
		if (errno == EINVAL) {
			acq_log(ACQ_LOG_ERR, "%s", err);
			return -EINVAL;
		}
		if (!r->attach_failing)
			acq_log(ACQ_LOG_WARN, "cannot attach to havd: %s; retrying every %.1f s at most",
				err, r->c->retry_max_s);
		r->attach_failing++;
		r->next_attach = acq_after(r->attach_wait);
		r->attach_wait = fmin(2.0 * r->attach_wait, r->c->retry_max_s);
		return 0;
	}
	r->st.attaches++;
	r->gap = r->gap || r->st.frames > 0;
	r->attach_wait = 0.1;
	char calt[96] = "no calibration check on record";
	if (cal.time_s) {
		char when[HAV_UTC_SIZE];
		hav_utc_string(cal.time_s, when, sizeof when);
		snprintf(calt, sizeof calt, "calibration checked %s, deviation %+.2f %%", when,
			 cal.deviation_pct);
	}
	char sens[96] = "";
	if (r->c->sensor_model[0] || r->c->mounting != HAV_SHM_MOUNT_UNKNOWN)
		snprintf(sens, sizeof sens, "; sensor %s, mounting %s",
			 r->c->sensor_model[0] ? r->c->sensor_model : "unknown", r->c->mounting_name);
	acq_log(ACQ_LOG_NOTICE, "attached to havd at %s%s (%s; %s%s)", r->sock,
		r->attach_failing ? " after retrying" : "", r->src->desc, calt, sens);
	r->attach_failing = 0;
	if (!r->ready) {
		sd_notify(0, "READY=1");
		r->ready = 1;
	}
	acq_notify_status(r, "streaming");
	return 0;
}

/* Write n frames; the first carries GAP when frames were lost before it. */
static void acq_write(acq_run *r, size_t n)
{
	const float *pa = r->pressure ? r->press : NULL;
	size_t off = 0;
	ssize_t w;

	if (!r->p) {
		r->st.lost += n;
		r->gap = 1;
		return;
	}
	/* the GAP goes on the first frame the ring takes: a frame it has no room for is dropped
	 * (and counted by the library), and the flag moves on to the next */
	while (r->gap && off < n) {
		w = hav_producer_write_p(r->p, r->frames + off * HAV_SHM_SLOTS, r->t + off,
					 pa ? pa + off : NULL, 1, HAV_SHM_FRAME_GAP);
		if (w < 0)
			goto gone;
		if (w == 1) {
			r->gap = 0;
			r->st.gaps++;
		}
		off++;
	}
	if (off < n) {
		w = hav_producer_write_p(r->p, r->frames + off * HAV_SHM_SLOTS, r->t + off,
					 pa ? pa + off : NULL, n - off, 0);
		if (w < 0)
			goto gone;
		if ((size_t)w < n - off)
			r->gap = 1; /* the ring was full: counted by the library */
	}
	return;
gone:
	r->st.lost += n - off;
	r->gap = 1;
	acq_detach(r, "havd has gone");
	r->next_attach = acq_after(0.05);
	acq_notify_status(r, "waiting for havd");
}

/* ---- the device ---- */

static acq_source *acq_source_open(const acq_config *c, char *err, size_t errlen)
{
	return c->backend == ACQ_BACKEND_IIO ? acq_iio_open(c, err, errlen)
					     : acq_alsa_open(c, err, errlen);
}

static void acq_device_lost(acq_run *r, const char *why)
{
	acq_log(ACQ_LOG_WARN, "device lost: %s; reopening every %.1f s at most", why,
		r->c->retry_max_s);
	r->src->close(r->src);
	r->src = NULL;
	r->st.device_losses++;
	acq_detach(r, "the device has gone");
	r->gap = 1;
	r->open_wait = 0.1;
	r->next_open = acq_after(r->open_wait);
	acq_notify_status(r, "waiting for the device");
}

/* Reopen when due; 0, 1 when open, -EINVAL when the device is now described wrongly. */
static int acq_reopen(acq_run *r)
{
	char err[512];
	acq_source *s;

	if (r->src)
		return 1;
	if (acq_now_ns() < r->next_open)
		return 0;
	s = acq_source_open(r->c, err, sizeof err);
	if (!s) {
		if (errno == EINVAL) {
			acq_log(ACQ_LOG_ERR, "%s", err);
			return -EINVAL;
		}
		if (!r->open_failing++)
			acq_log(ACQ_LOG_INFO, "device still absent: %s", err);
		r->open_wait = fmin(2.0 * r->open_wait, r->c->retry_max_s);
		r->next_open = acq_after(r->open_wait);
		return 0;
	}
	if (s->fs_hz != r->fs_hz || s->nch != r->nch) {
		acq_log(ACQ_LOG_ERR, "the device came back as %s, not at %.9g Hz with %d channels",
			s->desc, r->fs_hz, r->nch);
		s->close(s);
		return -EINVAL;
	}
	r->src = s;
	r->open_failing = 0;
	r->k = 0;
	acq_clock_gap(&r->clk);
	acq_log(ACQ_LOG_NOTICE, "device back: %s", s->desc);
	r->next_attach = 0;
	return 1;
}

/* ---- the capture ---- */

static void acq_frames(acq_run *r, size_t n)
{
	memset(r->frames, 0, sizeof(float) * HAV_SHM_SLOTS * n);
	for (size_t i = 0; i < n; i++) {
		const float *v = r->vals + i * (size_t)r->nch;
		r->press[i] = NAN;
		for (int ch = 0; ch < r->nch; ch++) {
			int s = r->map[ch];
			if (s >= 0 && s < HAV_CH_COUNT)
				r->frames[i * HAV_SHM_SLOTS + (size_t)s] = v[ch];
			else if (s == HAV_CH_PRESSURE)
				r->press[i] = v[ch];
		}
	}
}

static void acq_report(acq_run *r)
{
	uint64_t dropped = r->st.dropped + (r->p ? hav_producer_dropped(r->p) : 0);

	acq_log(ACQ_LOG_INFO, "%.9g Hz: %llu frames, drift %+.1f ppm, %llu overruns, %llu gaps, "
		"%llu dropped, %llu lost while havd was away", r->fs_hz,
		(unsigned long long)r->st.frames, acq_clock_drift_ppm(&r->clk),
		(unsigned long long)r->st.overruns, (unsigned long long)r->st.gaps,
		(unsigned long long)dropped, (unsigned long long)r->st.lost);
	acq_notify_status(r, r->p ? "streaming" : r->src ? "waiting for havd"
							 : "waiting for the device");
}

/* One read of the device: 0 go on, 1 the source ended, -EINVAL exit 2. */
static int acq_step(acq_run *r)
{
	char err[512] = "";
	acq_obs obs;
	ssize_t n;
	uint64_t now;

	n = r->src->read(r->src, r->vals, r->block, &obs, 100, err, sizeof err);
	if (n == 0)
		return 0;
	if (n == -EPIPE) {
		r->st.overruns++;
		acq_log(ACQ_LOG_WARN, "%s after %llu frames: frames lost; the next frame is marked "
			"GAP", err, (unsigned long long)r->st.frames);
		r->gap = 1;
		acq_clock_gap(&r->clk);
		return 0;
	}
	if (n == -ENODATA) {
		acq_log(ACQ_LOG_NOTICE, "%s: stopping after %llu frames", err,
			(unsigned long long)r->st.frames);
		return 1;
	}
	if (n < 0) {
		acq_device_lost(r, err[0] ? err : strerror((int)-n));
		return 0;
	}
	now = acq_now_ns();
	if (obs.valid)
		acq_clock_observe(&r->clk, r->k + obs.k, obs.t_ns);
	else
		acq_clock_observe(&r->clk, r->k + (uint64_t)n, now);
	acq_clock_stamp(&r->clk, r->k, (size_t)n, now, r->t);
	acq_frames(r, (size_t)n);
	acq_write(r, (size_t)n);
	r->k += (uint64_t)n;
	r->st.frames += (uint64_t)n;
	return 0;
}

static void acq_summary(acq_run *r, int rc)
{
	acq_log(ACQ_LOG_NOTICE, "stopped: %llu frames (%.3f s), %llu overruns, %llu gaps, %llu "
		"dropped, %llu lost while havd was away, drift %+.1f ppm",
		(unsigned long long)r->st.frames, (double)r->st.frames / r->fs_hz,
		(unsigned long long)r->st.overruns, (unsigned long long)r->st.gaps,
		(unsigned long long)r->st.dropped, (unsigned long long)r->st.lost,
		acq_clock_drift_ppm(&r->clk));
	if (r->c->json)
		printf("{\"device_id\":\"%s\",\"backend\":\"%s\",\"fs_hz\":%.9g,\"frames\":%llu,"
		       "\"overruns\":%llu,\"gaps\":%llu,\"dropped\":%llu,\"lost\":%llu,"
		       "\"attaches\":%llu,\"device_losses\":%llu,\"drift_ppm\":%.3f,"
		       "\"clamped\":%llu,\"exit\":%d}\n",
		       r->c->device_id, r->c->backend == ACQ_BACKEND_IIO ? "iio" : "alsa", r->fs_hz,
		       (unsigned long long)r->st.frames, (unsigned long long)r->st.overruns,
		       (unsigned long long)r->st.gaps, (unsigned long long)r->st.dropped,
		       (unsigned long long)r->st.lost, (unsigned long long)r->st.attaches,
		       (unsigned long long)r->st.device_losses, acq_clock_drift_ppm(&r->clk),
		       (unsigned long long)r->clk.clamped, rc);
	fflush(stdout); /* unchecked: the exit code stays the run's, not the summary's */
}

static int acq_stream(acq_run *r)
{
	int rc = HAV_EXIT_OK, d;

	r->attach_wait = r->open_wait = 0.1;
	r->next_report = r->c->report_interval_s > 0 ? acq_after(r->c->report_interval_s) : 0;
	while (!acq_stop) {
		int o = acq_reopen(r);
		if (o < 0) {
			rc = HAV_EXIT_USAGE;
			break;
		}
		if (acq_attach(r) < 0) {
			rc = HAV_EXIT_USAGE;
			break;
		}
		if (!o) {
			acq_sleep_ms(20);
			continue;
		}
		if (acq_step(r) == 1)
			break;
		if (r->next_report && acq_now_ns() >= r->next_report) {
			acq_report(r);
			r->next_report = acq_after(r->c->report_interval_s);
		}
	}
	sd_notify(0, "STOPPING=1\nSTATUS=draining the ring and detaching");
	if (r->p && (d = hav_producer_drain(r->p, 2.0)) < 0)
		acq_log(ACQ_LOG_WARN, "havd did not take every frame before the detach (%s)",
			strerror(-d));
	acq_detach(r, acq_stop ? "stopping" : "the source ended");
	if (r->src)
		r->src->close(r->src);
	r->src = NULL;
	acq_summary(r, rc);
	return rc;
}

/* ---- the calibration check ---- */

/* Collect n samples of channel ch; 0, or -errno with err set. */
static int acq_collect(acq_run *r, int ch, float *x, size_t n, char *err, size_t errlen)
{
	size_t have = 0;
	uint64_t deadline = acq_after((double)n / r->fs_hz * 2.0 + 5.0);
	acq_obs obs;

	while (have < n && !acq_stop) {
		ssize_t got = r->src->read(r->src, r->vals, r->block, &obs, 100, err, errlen);
		if (got == -EPIPE) {
			acq_log(ACQ_LOG_WARN, "%s during the check: starting the measurement again", err);
			have = 0;
			continue;
		}
		if (got == -ENODATA) {
			snprintf(err, errlen, "the source ended after %.2f s of the %.2f s asked",
				 (double)have / r->fs_hz, (double)n / r->fs_hz);
			return -ENODATA;
		}
		if (got < 0)
			return (int)got;
		for (ssize_t i = 0; i < got && have < n; i++)
			x[have++] = r->vals[(size_t)i * (size_t)r->nch + (size_t)ch];
		if (acq_now_ns() > deadline) {
			snprintf(err, errlen, "only %.2f s of samples in %.0f s", (double)have / r->fs_hz,
				 (double)n / r->fs_hz * 2.0 + 5.0);
			return -ETIMEDOUT;
		}
	}
	if (acq_stop) {
		snprintf(err, errlen, "interrupted");
		return -EINTR;
	}
	return 0;
}

static int acq_check(acq_run *r)
{
	const acq_config *c = r->c;
	char err[512], path[600];
	acq_calib_result res;
	const char *key;
	double value, fix;
	size_t n = (size_t)llround(c->seconds * r->fs_hz);
	int ch = -1, rc;
	float *x;

	for (int i = 0; i < r->nch; i++)
		if (r->map[i] == c->axis_slot)
			ch = i;
	if (ch < 0) {
		acq_log(ACQ_LOG_ERR, "--axis: %s is not among the capture's channels",
			acq_slot_name(c->axis_slot));
		return HAV_EXIT_USAGE;
	}
	if (!(x = malloc(sizeof(float) * n)))
		return HAV_EXIT_FAIL;
	if ((rc = acq_collect(r, ch, x, n, err, sizeof err)) < 0) {
		acq_log(ACQ_LOG_ERR, "calibration check: %s", err);
		free(x);
		return HAV_EXIT_FAIL;
	}
	rc = acq_calib_measure(x, n, r->fs_hz, c->ref_hz, c->ref_level, c->tolerance_pct,
			       c->freq_tolerance_pct, &res, err, sizeof err);
	free(x);
	if (rc < 0) {
		acq_log(ACQ_LOG_ERR, "calibration check, axis %s: %s", c->axis, err);
		return HAV_EXIT_FAIL;
	}
	/* the setting that would have made the reading exact */
	if (c->backend == ACQ_BACKEND_ALSA && c->scale == 0.0) {
		key = "[alsa] sensitivity";
		value = c->sens[c->nsens == 1 ? 0 : ch] / res.correction;
	} else {
		key = "[calibration] factor";
		value = acq_config_factor(c, ch) * res.correction;
	}
	fix = value;
	printf("calibration check %s axis %s: %.3f Hz, %.4g m/s^2 r.m.s. (reference %.4g Hz, "
	       "%.4g m/s^2): deviation %+.2f %% (tolerance %.3g %%), frequency %+.2f %%: %s\n",
	       c->device_id, c->axis, res.f_hz, res.level, c->ref_hz, c->ref_level,
	       res.deviation_pct, c->tolerance_pct, res.freq_dev_pct, res.pass ? "PASS" : "FAIL");
	printf("corrected %s of channel %d (%s): %.6g%s\n", key, ch + 1, c->axis, fix,
	       key[1] == 'a' ? " V per m/s^2" : "");
	if (acq_calib_record(c, &res, key, fix, path, sizeof path, err, sizeof err) < 0) {
		acq_log(ACQ_LOG_ERR, "calibration check: not recorded: %s", err);
		return HAV_EXIT_FAIL;
	}
	printf("recorded in %s\n", path);
	if (c->json)
		printf("{\"device_id\":\"%s\",\"axis\":\"%s\",\"f_hz\":%.9g,\"level\":%.9g,"
		       "\"deviation_pct\":%.6g,\"freq_dev_pct\":%.6g,\"pass\":%s,\"corrected\":\"%s\","
		       "\"corrected_value\":%.9g,\"record\":\"%s\"}\n",
		       c->device_id, c->axis, res.f_hz, res.level, res.deviation_pct,
		       res.freq_dev_pct, res.pass ? "true" : "false", key, fix, path);
	return res.pass ? HAV_EXIT_OK : HAV_EXIT_FAIL;
}

/* ---- start ---- */

static int acq_socket(acq_run *r, char *err, size_t errlen)
{
	hav_client_config cc;

	if (r->c->socket[0]) {
		snprintf(r->sock, sizeof r->sock, "%s", r->c->socket);
		return 0;
	}
	if (hav_client_config_load(&cc, err, errlen) < 0)
		return -EINVAL;
	snprintf(r->sock, sizeof r->sock, "%s/" HAV_SHM_SOCKET_NAME, cc.runtime_dir);
	return 0;
}

int main(int argc, char **argv)
{
	static acq_config c;
	acq_run r;
	char err[512];
	struct sigaction sa;
	int rc;

	memset(&r, 0, sizeof r);
	r.c = &c;
	rc = acq_config_load(&c, argc, argv, err, sizeof err);
	if (rc == 1)
		return HAV_EXIT_OK;
	if (rc < 0 || acq_config_finish(&c, err, sizeof err) < 0 ||
	    acq_socket(&r, err, sizeof err) < 0) {
		acq_log(ACQ_LOG_ERR, "%s", err);
		return HAV_EXIT_USAGE;
	}
	acq_log_set_device(c.device_id);
	memset(&sa, 0, sizeof sa);
	sa.sa_handler = acq_on_signal; /* no SA_RESTART: a blocked read returns */
	sigaction(SIGTERM, &sa, NULL);
	sigaction(SIGINT, &sa, NULL);
	signal(SIGPIPE, SIG_IGN);
	if (c.operator_id[0])
		acq_log(ACQ_LOG_NOTICE, "operator %s: havd counts the tool's exposure to this "
			"operator unless a command assigns it to another", c.operator_id);
	if (!(r.src = acq_source_open(&c, err, sizeof err))) {
		acq_log(ACQ_LOG_ERR, "%s", err);
		return errno == EINVAL ? HAV_EXIT_USAGE : HAV_EXIT_FAIL;
	}
	r.fs_hz = r.src->fs_hz;
	acq_clock_init(&r.clk, r.fs_hz);
	if (acq_map_setup(&r, err, sizeof err) < 0) {
		acq_log(ACQ_LOG_ERR, "%s", err);
		r.src->close(r.src);
		return HAV_EXIT_USAGE;
	}
	if (acq_buffers(&r) < 0) {
		acq_log(ACQ_LOG_ERR, "out of memory");
		r.src->close(r.src);
		return HAV_EXIT_FAIL;
	}
	acq_log(ACQ_LOG_INFO, "%s", r.src->desc);
	if (c.check) {
		rc = acq_check(&r);
		r.src->close(r.src);
	} else {
		rc = acq_stream(&r);
	}
	free(r.vals), free(r.frames), free(r.press), free(r.t);
	return rc;
}
