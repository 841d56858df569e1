// SPDX-License-Identifier: MIT
// havreplay --to-daemon: the reference producer, the recording streamed into havd through
// libhavtune's shared-memory ring, paced, with a progress line a second.
#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include <havtune/producer.h>

#include "cli.h"
#include "clientcfg.h"
#include "havreplay.h"
#include "json.h"

/* How long the end waits for havd to take the frames still in the ring, s. */
#define DRAIN_S 10.0

static volatile sig_atomic_t stop_flag;

static void on_signal(int sig)
{
	(void)sig;
	stop_flag = 1;
}

static double now_s(void)
{
	struct timespec ts;
	(void)clock_gettime(CLOCK_MONOTONIC, &ts); /* cannot fail: a valid clock and pointer */
	return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void sleep_s(double s)
{
	if (s <= 0)
		return;
	struct timespec ts = { (time_t)s, (long)((s - (double)(time_t)s) * 1e9) };
	/* EINTR: a signal cuts the pause short; the caller looks at stop_flag and paces again */
	(void)nanosleep(&ts, NULL);
}

/* Default device id: the file's base name without extension, in [A-Za-z0-9._-]. */
static void device_from_path(const char *path, char *out, size_t n)
{
	const char *b = strrchr(path, '/');
	size_t k = 0;
	b = b ? b + 1 : path;
	for (; *b && *b != '.' && k + 1 < n && k < 63; b++)
		out[k++] = isalnum((unsigned char)*b) || *b == '-' || *b == '_' ? *b : '_';
	if (!k)
		out[k++] = 'r';
	out[k] = 0;
}

/* One stream: the recording, the producer, what was sent. */
struct stream {
	const struct rp_options *o;
	hav_recording *rec;
	hav_recording_info info;  /* a copy: --loop reopens the recording, which frees its own */
	hav_producer *p;
	float *frames;
	size_t chunk;             /* frames per write: 10 ms */
	char dev[64];
	long long sent, total;
	double t0;
	int tty;                  /* stderr is a terminal: the progress line redraws itself */
};

/* The producer attached to havd's socket as the stream's device. The exit status, or -1. */
static int attach(struct stream *s)
{
	char err[512], sock[300];
	hav_producer_config c;
	hav_client_config cc;

	if (s->o->device)
		snprintf(s->dev, sizeof s->dev, "%s", s->o->device);
	else
		device_from_path(s->o->path, s->dev, sizeof s->dev);
	hav_producer_config_default(&c, s->dev, s->info.fs_hz);
	/* the socket havd listens on: --to-daemon SOCKET, else its runtime directory as its
	 * configuration ($HAV_CONFIG) or environment says */
	if (hav_client_config_load(&cc, err, sizeof err) < 0) {
		fprintf(stderr, "havreplay: %s\n", err);
		return HAV_EXIT_USAGE;
	}
	snprintf(sock, sizeof sock, "%s/producer.sock", cc.runtime_dir);
	c.socket_path = s->o->socket ? s->o->socket : sock;
	c.range = s->o->range;
	c.present = 0;
	for (int k = 0; k < HAV_CH_COUNT; k++)
		if (s->info.present[k])
			c.present |= 1u << k;
	if (!(s->p = hav_producer_attach_as(&c, s->o->operator_id, err, sizeof err))) {
		fprintf(stderr, "havreplay: %s\n", err);
		return errno == EINVAL ? HAV_EXIT_USAGE : HAV_EXIT_FAIL;
	}
	return -1;
}

static void progress(const struct stream *s, double t)
{
	const double fs = s->info.fs_hz;
	char of[48] = "";

	if (s->info.frames > 0 && !s->o->loop)
		snprintf(of, sizeof of, " of %.1f s", (double)s->info.frames / fs);
	fprintf(stderr, "%shavreplay: %s -> %s: %.1f s%s sent, %.2fx real time, %llu dropped%s",
		s->tty ? "\r" : "", s->o->path, s->dev, (double)s->sent / fs, of,
		(double)s->sent / fs / (t - s->t0), (unsigned long long)hav_producer_dropped(s->p),
		s->tty ? "   " : "\n");
}

/* Paced writes of 10-ms chunks until the end (or, with --loop, a signal); never more than 1 s
 * of frames pending in the ring, so that the ring (2 s) never drops. The exit status, or -1
 * to drain. */
static int pump(struct stream *s)
{
	const double fs = s->info.fs_hz;
	double next_progress = s->t0 + 1.0;
	char err[512];

	while (!stop_flag) {
		ssize_t n = hav_recording_read(s->rec, s->frames, s->chunk, err, sizeof err);
		if (n < 0) {
			fprintf(stderr, "%shavreplay: %s\n", s->tty ? "\n" : "", err);
			return HAV_EXIT_USAGE;
		}
		if (n == 0) {
			if (!s->o->loop || s->total == 0)
				return -1;
			hav_recording_close(s->rec);
			if (!(s->rec = hav_recording_open(s->o->path, &s->o->ro, err, sizeof err))) {
				fprintf(stderr, "havreplay: %s\n", err);
				return HAV_EXIT_USAGE;
			}
			continue;
		}
		s->total += n;
		if (s->o->speed > 0)
			sleep_s(s->t0 + (double)s->sent / (fs * s->o->speed) - now_s());
		while (hav_producer_pending(s->p) > (uint64_t)fs && !stop_flag)
			sleep_s(0.001);
		ssize_t w = hav_producer_write(s->p, s->frames, NULL, (size_t)n, 0);
		if (w == -EPIPE) {
			fprintf(stderr, "%shavreplay: havd went away after %.3f s of %s\n",
				s->tty ? "\n" : "", (double)s->sent / fs, s->o->path);
			return HAV_EXIT_FAIL;
		}
		if (w < 0) {
			fprintf(stderr, "havreplay: write: %s\n", strerror((int)-w));
			return HAV_EXIT_FAIL;
		}
		s->sent += n;
		double t = now_s();
		if (t >= next_progress) {
			progress(s, t);
			next_progress = t + 1.0;
		}
	}
	return -1;
}

/* Wait until havd has taken every frame, then the one line (or JSON object) on stdout. Exit 1
 * when havd went away or did not take everything within DRAIN_S: its dose then lacks the
 * frames left in the ring. */
static int finish(struct stream *s)
{
	const double fs = s->info.fs_hz;
	int d = hav_producer_drain(s->p, DRAIN_S);
	double el = now_s() - s->t0;
	unsigned long long dropped = (unsigned long long)hav_producer_dropped(s->p);
	unsigned long long left = (unsigned long long)hav_producer_pending(s->p);

	if (s->tty)
		fputc('\n', stderr);
	if (s->o->json) {
		hav_json j;
		hav_json_init(&j, stdout);
		hav_json_obj(&j, NULL);
		hav_json_str(&j, "file", s->o->path);
		hav_json_str(&j, "device_id", s->dev);
		hav_json_num(&j, "fs_hz", fs);
		hav_json_int(&j, "frames", s->sent);
		hav_json_num(&j, "sent_s", (double)s->sent / fs);
		hav_json_num(&j, "elapsed_s", el);
		hav_json_int(&j, "dropped", (long long)dropped);
		hav_json_bool(&j, "drained", d == 0);
		hav_json_end(&j);
	} else {
		printf("havreplay: streamed %s to havd as %s: %lld frames (%.3f s) in %.2f s, "
		       "%llu dropped%s\n", s->o->path, s->dev, s->sent, (double)s->sent / fs, el,
		       dropped, d == 0 ? "" : ", not all consumed");
	}
	if (d == -EPIPE)
		fprintf(stderr, "havreplay: havd went away before consuming everything\n");
	else if (d < 0)
		fprintf(stderr, "havreplay: havd did not consume the last %llu frames (%.3f s) "
			"within %g s\n", left, (double)left / fs, DRAIN_S);
	if (fflush(stdout)) {
		fprintf(stderr, "havreplay: stdout: %s\n", strerror(errno));
		return HAV_EXIT_FAIL;
	}
	return d == 0 ? HAV_EXIT_OK : HAV_EXIT_FAIL;
}

int rp_run_to_daemon(const struct rp_options *o)
{
	char err[512];
	struct stream s = { .o = o, .tty = isatty(2) };
	int rc;

	if (!(s.rec = hav_recording_open(o->path, &o->ro, err, sizeof err))) {
		fprintf(stderr, "havreplay: %s\n", err);
		return HAV_EXIT_USAGE;
	}
	s.info = *hav_recording_info_get(s.rec);
	s.chunk = (size_t)ceil(0.01 * s.info.fs_hz);
	if (!(s.frames = malloc(sizeof(float) * HAV_CH_COUNT * s.chunk))) {
		fprintf(stderr, "havreplay: out of memory\n");
		rc = HAV_EXIT_FAIL;
		goto out;
	}
	if ((rc = attach(&s)) >= 0)
		goto out;
	/* SIG_ERR only for an invalid signal number */
	(void)signal(SIGINT, on_signal);
	(void)signal(SIGTERM, on_signal);
	s.t0 = now_s();
	if ((rc = pump(&s)) < 0)
		rc = finish(&s);
out:
	/* the goodbye is a courtesy: havd also notices the closed socket, so its error is moot */
	(void)hav_producer_detach(s.p);
	free(s.frames);
	hav_recording_close(s.rec);
	return rc;
}
