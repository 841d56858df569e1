// SPDX-License-Identifier: MIT
// havreplay: run the havd measurement pipeline over a recording and report ISO 5349-1 exposure.
#include <ctype.h>
#include <errno.h>
#include <getopt.h>
#include <signal.h>
#include <time.h>
#include <unistd.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "clientcfg.h"
#include "exposure.h"
#include "havtune/producer.h"
#include "json.h"
#include "pipeline.h"
#include "plot.h"
#include "recording.h"
#include "series.h"
#include "validity.h"
#include "wh_filter.h"

#define READ_FRAMES 4096
#define MAX_BLOCKS  64

static void usage(FILE *f)
{
	fputs("usage: havreplay [options] FILE\n"
	      "       havreplay --to-daemon [SOCKET] [--device-id ID] [--speed X] [--loop] FILE\n"
	      "Replay a recording through the havd pipeline and report the ISO 5349-1 exposure.\n"
	      "FILE: CSV with a header row (t,x,y,z,body_x,body_y,body_z; any subset of axes) or\n"
	      "any format libsndfile reads (3 channels = x,y,z; 6 = x,y,z,body_x,body_y,body_z).\n"
	      "\n"
	      "  --fs HZ              sample rate (required for CSV without a t column)\n"
	      "  --channels LIST      channel map of an audio file, e.g. x,y,z or z,-,body_z\n"
	      "  --scale S            m/s^2 at digital full scale, for integer PCM\n"
	      "  --range A            sensor full scale, m/s^2: enables overload/underload checks\n"
	      "  --exposure-time T    daily exposure duration for A(8): 2.5h, 90m, 3600s\n"
	      "                       (default: the recording's duration)\n"
	      "  --span S             processing block and validity granularity, s (default 0.1)\n"
	      "  --bands              one-third-octave band r.m.s. (unweighted and Wh), 6.3-1250 Hz\n"
	      "  --track              operating-frequency track (body z, else handle z) and the\n"
	      "                       body->handle transmissibility at f_op\n"
	      "  --wisdom FILE        FFTW wisdom file (read, planned with FFTW_MEASURE, saved)\n"
	      "  --plot OUT.svg|png   draw the bands, a_hv over time against EAV/ELV, the f_op track\n"
	      "  --json               print one JSON object instead of the summary\n"
	      "  --to-daemon [SOCKET] stream the recording into havd through shared memory instead\n"
	      "                       (SOCKET default $HAV_RUNTIME_DIR/producer.sock); havd then\n"
	      "                       publishes the exposure this report would show\n"
	      "  --device-id ID       device to stream as (default: the file name)\n"
	      "  --speed X            pace: X times the recorded rate (default 1; 0 = as fast as\n"
	      "                       havd takes it)\n"
	      "  --loop               start again at the end, until interrupted (demos)\n"
	      "  -h, --help           this help\n"
	      "Exit: 0 ok, 2 bad usage or bad input (one line on stderr), 1 other failure.\n",
	      f);
}

struct report {
	const char *path;
	const hav_recording_info *info;
	double duration_s, exposure_s;
	hav_exposure_result ex;
	double a8, points, t_eav, t_elv, dy;
	double flag_s[HAV_FLAG_COUNT];
	unsigned flags;
	int band_limited;
	/* --bands */
	const hav_spectrum *spec;
	/* --track */
	hav_tracker_estimate *track;
	size_t n_track, cap_track;
	double f_op_hz;                 /* median of the valid track, NaN if none */
	hav_pipeline_block last;        /* the final block: transmissibility at the end */
	int tracking;
	const char *track_axis;
	/* --plot: running a_hv per span (columns: t_end_s, run_ahv) */
	hav_series run;
};

static int collect_run(struct report *r, const hav_pipeline_block *b, size_t nb)
{
	for (size_t i = 0; i < nb; i++) {
		const double row[2] = { b[i].t_end_s, b[i].exposure.run_ahv };
		if (hav_series_add(&r->run, row))
			return -ENOMEM;
	}
	return 0;
}

/* The replay page of clients/common/plot.h from what the report holds. */
static int draw_plot(const struct report *r, const char *out, char *err, size_t errlen)
{
	size_t nb = r->spec ? hav_spectrum_band_count(r->spec) : 0;
	double *fc = calloc(nb + 1, sizeof *fc), *u = calloc(nb + 1, sizeof *u);
	double *w = calloc(nb + 1, sizeof *w), *tt = calloc(r->n_track + 1, sizeof *tt);
	double *fo = calloc(r->n_track + 1, sizeof *fo);
	int *va = calloc(r->n_track + 1, sizeof *va), rc = -ENOMEM;

	if (!fc || !u || !w || !tt || !fo || !va) {
		snprintf(err, errlen, "%s: out of memory", out);
		goto done;
	}
	if (nb && hav_spectrum_bands(r->spec, HAV_SPECTRUM_VECTOR, u, w) < 0)
		nb = 0; /* shorter than one spectrum segment: no band panel */
	for (size_t i = 0; i < nb; i++)
		hav_spectrum_band(r->spec, i, NULL, &fc[i], NULL, NULL);
	for (size_t i = 0; i < r->n_track; i++) {
		tt[i] = r->track[i].t_center_s;
		fo[i] = r->track[i].f_hz;
		va[i] = r->track[i].valid;
	}
	hav_plot_replay pr = {
		.title = r->path, .exposure_time_s = r->exposure_s,
		.fc_hz = fc, .unweighted = u, .weighted = w, .n_bands = nb,
		.t_s = r->run.col[0], .ahv = r->run.col[1], .n_ahv = r->run.n,
		.track_t_s = tt, .f_op_hz = fo, .valid = va, .n_track = r->n_track,
	};
	rc = hav_plot_replay_page(out, &pr, err, errlen);
done:
	free(fc);
	free(u);
	free(w);
	free(tt);
	free(fo);
	free(va);
	return rc;
}

static int cmp_double(const void *a, const void *b)
{
	double x = *(const double *)a, y = *(const double *)b;
	return x < y ? -1 : x > y;
}

/* Keep every tracker update of the blocks (not real-time: the tool's own thread). */
static int collect_track(struct report *r, const hav_pipeline_block *b, size_t nb)
{
	for (size_t i = 0; i < nb; i++)
		for (size_t k = 0; k < b[i].n_track; k++) {
			if (r->n_track == r->cap_track) {
				size_t cap = r->cap_track ? 2 * r->cap_track : 1024;
				void *q = realloc(r->track, cap * sizeof *r->track);
				if (!q)
					return -ENOMEM;
				r->track = q;
				r->cap_track = cap;
			}
			r->track[r->n_track++] = b[i].track[k];
		}
	return 0;
}

static double track_median(const struct report *r)
{
	size_t n = 0;
	double *v = malloc((r->n_track + 1) * sizeof *v), m = NAN;
	if (!v)
		return NAN;
	for (size_t i = 0; i < r->n_track; i++)
		if (r->track[i].valid)
			v[n++] = r->track[i].f_hz;
	if (n) {
		qsort(v, n, sizeof *v, cmp_double);
		m = n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
	}
	free(v);
	return m;
}

static void fmt_duration(char *buf, size_t n, double s)
{
	if (!isfinite(s))
		snprintf(buf, n, "never");
	else if (s >= 3600)
		snprintf(buf, n, "%.2f h", s / 3600);
	else if (s >= 60)
		snprintf(buf, n, "%.1f min", s / 60);
	else
		snprintf(buf, n, "%.1f s", s);
}

static void print_json(const struct report *r)
{
	hav_json j;
	static const char *const axis[3] = { "x", "y", "z" };

	hav_json_init(&j, stdout);
	hav_json_obj(&j, NULL);
	hav_json_str(&j, "file", r->path);
	hav_json_str(&j, "format", r->info->format);
	hav_json_num(&j, "fs_hz", r->info->fs_hz);
	hav_json_num(&j, "duration_s", r->duration_s);
	hav_json_num(&j, "exposure_time_s", r->exposure_s);
	hav_json_obj(&j, "ahw");
	for (int a = 0; a < 3; a++)
		hav_json_num(&j, axis[a], r->ex.ahw[a]);
	hav_json_end(&j);
	hav_json_num(&j, "ahv", r->ex.ahv);
	hav_json_num(&j, "a8", r->a8);
	hav_json_num(&j, "points", r->points);
	hav_json_num(&j, "time_to_eav_s", r->t_eav);
	hav_json_num(&j, "time_to_elv_s", r->t_elv);
	hav_json_num(&j, "dy_years", r->dy);
	hav_json_str(&j, "status", hav_exposure_status_name(hav_exposure_status_of(r->a8)));
	hav_json_num(&j, "running_ahv_max", r->ex.run_ahv_max);
	hav_json_num(&j, "included_s", r->ex.included_s);
	hav_json_num(&j, "excluded_s", r->ex.excluded_s);
	hav_json_arr(&j, "flags");
	for (int b = 0; b < HAV_FLAG_COUNT; b++)
		if (r->flags & (1u << b))
			hav_json_str(&j, NULL, hav_validity_flag_name(b));
	if (r->band_limited)
		hav_json_str(&j, NULL, "band_limited");
	hav_json_end(&j);
	hav_json_obj(&j, "flag_durations_s");
	for (int b = 0; b < HAV_FLAG_COUNT; b++)
		if (r->flags & (1u << b))
			hav_json_num(&j, hav_validity_flag_name(b), r->flag_s[b]);
	hav_json_end(&j);
	hav_json_num(&j, "f_op_hz", r->f_op_hz); /* null unless --track found a valid one */
	if (r->spec) {
		size_t nb = hav_spectrum_band_count(r->spec);
		double *u = calloc(4 * nb + 1, sizeof *u), *w = calloc(4 * nb + 1, sizeof *w);
		int ok = u && w && hav_spectrum_bands(r->spec, HAV_SPECTRUM_VECTOR, u, w) >= 0;
		for (int a = 0; ok && a < 3; a++)
			ok = hav_spectrum_bands(r->spec, a, u + (size_t)(a + 1) * nb,
						w + (size_t)(a + 1) * nb) >= 0;
		hav_json_arr(&j, "bands");
		for (size_t i = 0; ok && i < nb; i++) {
			double nominal;
			hav_spectrum_band(r->spec, i, NULL, &nominal, NULL, NULL);
			hav_json_obj(&j, NULL);
			hav_json_num(&j, "fc_hz", nominal);
			hav_json_str(&j, "label", hav_spectrum_band_label(r->spec, i));
			hav_json_num(&j, "unweighted", u[i]);
			hav_json_num(&j, "weighted", w[i]);
			for (int a = 0; a < 3; a++) {
				hav_json_obj(&j, axis[a]);
				hav_json_num(&j, "unweighted", u[(size_t)(a + 1) * nb + i]);
				hav_json_num(&j, "weighted", w[(size_t)(a + 1) * nb + i]);
				hav_json_end(&j);
			}
			hav_json_end(&j);
		}
		hav_json_end(&j);
		free(u);
		free(w);
	}
	if (r->tracking) {
		hav_json_str(&j, "track_axis", r->track_axis);
		hav_json_arr(&j, "track");
		for (size_t i = 0; i < r->n_track; i++) {
			hav_json_obj(&j, NULL);
			hav_json_num(&j, "t_s", r->track[i].t_center_s);
			hav_json_num(&j, "f_op_hz", r->track[i].valid ? r->track[i].f_hz : NAN);
			hav_json_bool(&j, "valid", r->track[i].valid);
			hav_json_end(&j);
		}
		hav_json_end(&j);
		const hav_xfer_point *x = &r->last.xfer;
		hav_json_obj(&j, "transmissibility");
		hav_json_num(&j, "f_hz", x->f_hz);
		hav_json_num(&j, "mag", x->mag);
		hav_json_num(&j, "phase_deg", x->phase_deg);
		hav_json_num(&j, "coherence", x->coh);
		hav_json_bool(&j, "valid", x->valid);
		hav_json_end(&j);
	}
	hav_json_end(&j);
}

static void print_summary(const struct report *r)
{
	char a[32], b[32], c[32];
	const hav_recording_info *in = r->info;

	printf("havreplay: %s (%s, %d channel%s, %g Hz, %.3f s)\n", r->path, in->format,
	       in->n_present, in->n_present == 1 ? "" : "s", in->fs_hz, r->duration_s);
	printf("  weighting      Wh, ISO 5349-1 / ISO 8041-1%s\n",
	       r->band_limited ? " (band limited: fs < 5 kHz, see havreplay(1))" : "");
	printf("  a_hw x y z     %.3f  %.3f  %.3f m/s^2 r.m.s.\n", r->ex.ahw[0], r->ex.ahw[1],
	       r->ex.ahw[2]);
	printf("  a_hv           %.3f m/s^2   (running 1 s r.m.s. max %.3f)\n", r->ex.ahv,
	       r->ex.run_ahv_max);
	fmt_duration(a, sizeof a, r->exposure_s);
	printf("  A(8)           %.3f m/s^2 for %s of exposure: %s\n", r->a8, a,
	       r->a8 > HAV_ELV ? "ABOVE the exposure limit value (5 m/s^2)"
	       : r->a8 > HAV_EAV ? "above the exposure action value (2.5 m/s^2)"
			       : "below the exposure action value (2.5 m/s^2)");
	fmt_duration(b, sizeof b, r->t_eav);
	fmt_duration(c, sizeof c, r->t_elv);
	printf("  points         %.0f  (EAV 100, ELV 400); time to EAV %s, to ELV %s\n", r->points,
	       b, c);
	if (isfinite(r->dy))
		printf("  Dy             %.1f years to 10 %% finger blanching (ISO 5349-1 Annex C)\n",
		       r->dy);
	if (r->tracking) {
		size_t nv = 0;
		for (size_t i = 0; i < r->n_track; i++)
			nv += r->track[i].valid != 0;
		if (isfinite(r->f_op_hz))
			printf("  f_op           %.2f Hz (median of %zu valid of %zu updates, %s)\n",
			       r->f_op_hz, nv, r->n_track, r->track_axis);
		else
			printf("  f_op           none found (%zu updates, %s)\n", r->n_track,
			       r->track_axis);
		if (r->last.xfer.valid)
			printf("  |T| at f_op    %.3f, %.1f deg, coherence %.2f (body -> handle z)\n",
			       r->last.xfer.mag, r->last.xfer.phase_deg, r->last.xfer.coh);
	}
	if (r->spec) {
		size_t nb = hav_spectrum_band_count(r->spec);
		double *u = calloc(nb + 1, sizeof *u), *w = calloc(nb + 1, sizeof *w);
		if (u && w && hav_spectrum_bands(r->spec, HAV_SPECTRUM_VECTOR, u, w) >= 0) {
			printf("  1/3 octave     band Hz   unweighted   Wh-weighted  (vector sum, m/s^2)\n");
			for (size_t i = 0; i < nb; i++)
				printf("                 %7s   %10.3f   %10.3f\n",
				       hav_spectrum_band_label(r->spec, i), u[i], w[i]);
		}
		free(u);
		free(w);
	}
	if (!r->flags) {
		printf("  validity       all %.3f s valid\n", r->ex.included_s);
	} else {
		printf("  validity       %.3f s excluded from the dose:", r->ex.excluded_s);
		for (int k = 0; k < HAV_FLAG_COUNT; k++)
			if (r->flags & (1u << k))
				printf(" %s %.3f s", hav_validity_flag_name(k), r->flag_s[k]);
		printf("\n");
	}
}

static volatile sig_atomic_t stop_flag;

static void on_signal(int sig)
{
	(void)sig;
	stop_flag = 1;
}

static double now_s(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void sleep_s(double s)
{
	if (s <= 0)
		return;
	struct timespec ts = { (time_t)s, (long)((s - (double)(time_t)s) * 1e9) };
	nanosleep(&ts, NULL);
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

struct stream_opts {
	const char *socket;   /* NULL: the environment's */
	const char *device;
	double speed;         /* 0: unpaced */
	int loop, json;
	double range;
	const hav_recording_opts *ro;
};

/* --to-daemon: the reference producer. Paced writes of 10 ms chunks; never more than 1 s of
 * frames pending in the ring, so that the ring (2 s) never drops; one progress line a second
 * on stderr. Exit status as main's. */
static int stream_to_daemon(const char *path, const struct stream_opts *so)
{
	char err[512], dev[64];
	hav_recording *rec = hav_recording_open(path, so->ro, err, sizeof err);
	if (!rec) {
		fprintf(stderr, "havreplay: %s\n", err);
		return HAV_EXIT_USAGE;
	}
	/* a copy: --loop reopens the recording, which frees the reader's own */
	const hav_recording_info info = *hav_recording_info_get(rec), *in = &info;
	const double fs = in->fs_hz;
	size_t chunk = (size_t)ceil(0.01 * fs);
	float *frames = malloc(sizeof(float) * HAV_CH_COUNT * chunk);
	hav_producer_config c;
	hav_producer *p = NULL;
	int rc = HAV_EXIT_FAIL, tty = isatty(2);
	long long sent = 0, total = 0;
	double t0, next_progress;

	if (!frames) {
		fprintf(stderr, "havreplay: out of memory\n");
		goto out;
	}
	if (so->device)
		snprintf(dev, sizeof dev, "%s", so->device);
	else
		device_from_path(path, dev, sizeof dev);
	hav_producer_config_default(&c, dev, fs);
	/* the socket havd listens on: --to-daemon SOCKET, else its runtime directory as its
	 * configuration ($HAV_CONFIG) or environment says */
	char sock[300];
	hav_client_config cc;
	if (hav_client_config_load(&cc, err, sizeof err) < 0) {
		fprintf(stderr, "havreplay: %s\n", err);
		rc = HAV_EXIT_USAGE;
		goto out;
	}
	snprintf(sock, sizeof sock, "%s/producer.sock", cc.runtime_dir);
	c.socket_path = so->socket ? so->socket : sock;
	c.range = so->range;
	c.present = 0;
	for (int k = 0; k < HAV_CH_COUNT; k++)
		if (in->present[k])
			c.present |= 1u << k;
	p = hav_producer_attach(&c, err, sizeof err);
	if (!p) {
		fprintf(stderr, "havreplay: %s\n", err);
		rc = errno == EINVAL ? HAV_EXIT_USAGE : HAV_EXIT_FAIL;
		goto out;
	}
	signal(SIGINT, on_signal);
	signal(SIGTERM, on_signal);
	t0 = now_s();
	next_progress = t0 + 1.0;
	while (!stop_flag) {
		ssize_t n = hav_recording_read(rec, frames, chunk, err, sizeof err);
		if (n < 0) {
			fprintf(stderr, "%shavreplay: %s\n", tty ? "\n" : "", err);
			rc = HAV_EXIT_USAGE;
			goto out;
		}
		if (n == 0) {
			if (!so->loop || total == 0)
				break;
			hav_recording_close(rec);
			if (!(rec = hav_recording_open(path, so->ro, err, sizeof err))) {
				fprintf(stderr, "havreplay: %s\n", err);
				rc = HAV_EXIT_USAGE;
				goto out;
			}
			continue;
		}
		total += n;
		if (so->speed > 0)
			sleep_s(t0 + (double)sent / (fs * so->speed) - now_s());
		while (hav_producer_pending(p) > (uint64_t)fs && !stop_flag)
			sleep_s(0.001);
		ssize_t w = hav_producer_write(p, frames, NULL, (size_t)n, 0);
		if (w == -EPIPE) {
			fprintf(stderr, "%shavreplay: havd went away after %.3f s of %s\n",
				tty ? "\n" : "", (double)sent / fs, path);
			goto out;
		}
		if (w < 0) {
			fprintf(stderr, "havreplay: write: %s\n", strerror((int)-w));
			goto out;
		}
		sent += n;
		double t = now_s();
		if (t >= next_progress) {
			char of[48] = "";
			if (in->frames > 0 && !so->loop)
				snprintf(of, sizeof of, " of %.1f s", (double)in->frames / fs);
			fprintf(stderr, "%shavreplay: %s -> %s: %.1f s%s sent, %.2fx real time, "
				"%llu dropped%s", tty ? "\r" : "", path, dev, (double)sent / fs, of,
				(double)sent / fs / (t - t0),
				(unsigned long long)hav_producer_dropped(p), tty ? "   " : "\n");
			next_progress = t + 1.0;
		}
	}
	int d = hav_producer_drain(p, 10.0);
	double el = now_s() - t0;
	unsigned long long dropped = (unsigned long long)hav_producer_dropped(p);
	if (tty)
		fputc('\n', stderr);
	if (so->json)
		printf("{\"file\":\"%s\",\"device_id\":\"%s\",\"fs_hz\":%.9g,\"frames\":%lld,"
		       "\"sent_s\":%.9g,\"elapsed_s\":%.6g,\"dropped\":%llu,\"drained\":%s}\n",
		       path, dev, fs, sent, (double)sent / fs, el, dropped, d == 0 ? "true" : "false");
	else
		printf("havreplay: streamed %s to havd as %s: %lld frames (%.3f s) in %.2f s, "
		       "%llu dropped%s\n", path, dev, sent, (double)sent / fs, el, dropped,
		       d == 0 ? "" : ", not all consumed");
	rc = d == 0 || d == -ETIMEDOUT ? HAV_EXIT_OK : HAV_EXIT_FAIL;
	if (d == -EPIPE)
		fprintf(stderr, "havreplay: havd went away before consuming everything\n");
out:
	hav_producer_detach(p);
	free(frames);
	hav_recording_close(rec);
	return rc;
}

int main(int argc, char **argv)
{
	static const struct option opts[] = {
		{ "fs", required_argument, NULL, 'f' },
		{ "channels", required_argument, NULL, 'c' },
		{ "scale", required_argument, NULL, 's' },
		{ "range", required_argument, NULL, 'r' },
		{ "exposure-time", required_argument, NULL, 'e' },
		{ "span", required_argument, NULL, 'S' },
		{ "json", no_argument, NULL, 'j' },
		{ "bands", no_argument, NULL, 'B' },
		{ "track", no_argument, NULL, 'T' },
		{ "wisdom", required_argument, NULL, 'W' },
		{ "plot", required_argument, NULL, 'P' },
		{ "to-daemon", optional_argument, NULL, 'D' },
		{ "device-id", required_argument, NULL, 'I' },
		{ "speed", required_argument, NULL, 'X' },
		{ "loop", no_argument, NULL, 'L' },
		{ "help", no_argument, NULL, 'h' },
		{ NULL, 0, NULL, 0 },
	};
	hav_recording_opts ro = { 0 };
	double range = 0, exposure_s = -1, span_s = 0.1;
	int json = 0, bands = 0, track = 0, opt;
	const char *wisdom = NULL, *plot = NULL;
	struct stream_opts so = { .speed = 1.0 };
	int to_daemon = 0;
	char err[512];
	struct report rep;
	hav_recording *rec = NULL;
	hav_pipeline *pl = NULL;
	float *frames = NULL;
	static hav_pipeline_block blocks[MAX_BLOCKS];
	int rc = HAV_EXIT_FAIL;

	memset(&rep, 0, sizeof rep);
	hav_series_init(&rep.run, 2);
	while ((opt = getopt_long(argc, argv, "h", opts, NULL)) != -1) {
		int bad = 0;
		switch (opt) {
		case 'f': bad = hav_cli_double(optarg, "--fs", 1e-3, 1e7, &ro.fs_hz, err, sizeof err); break;
		case 'c': ro.channels = optarg; break;
		case 's': bad = hav_cli_double(optarg, "--scale", 1e-12, 1e12, &ro.scale, err, sizeof err); break;
		case 'r': bad = hav_cli_double(optarg, "--range", 1e-6, 1e9, &range, err, sizeof err); break;
		case 'e':
			bad = hav_cli_duration(optarg, "--exposure-time", &exposure_s, err, sizeof err);
			if (!bad && !(exposure_s > 0)) {
				snprintf(err, sizeof err, "--exposure-time: \"%s\" is not a positive "
					 "duration (expected e.g. 2.5h, 90m, 3600s)", optarg);
				bad = -EINVAL;
			}
			break;
		case 'S': bad = hav_cli_double(optarg, "--span", 0.01, 1, &span_s, err, sizeof err); break;
		case 'j': json = 1; break;
		case 'B': bands = 1; break;
		case 'T': track = 1; break;
		case 'W': wisdom = optarg; break;
		case 'P': plot = optarg; bad = hav_plot_check_path(optarg, err, sizeof err); break;
		case 'D': to_daemon = 1; so.socket = optarg; break;
		case 'I': so.device = optarg; break;
		case 'X': bad = hav_cli_double(optarg, "--speed", 0, 1e4, &so.speed, err, sizeof err); break;
		case 'L': so.loop = 1; break;
		case 'h': usage(stdout); return HAV_EXIT_OK;
		default: usage(stderr); return HAV_EXIT_USAGE;
		}
		if (bad) {
			fprintf(stderr, "havreplay: %s\n", err);
			return HAV_EXIT_USAGE;
		}
	}
	/* DESIGN.md's form `--to-daemon [SOCKET] FILE`: getopt only attaches an optional value
	 * written as --to-daemon=SOCKET, so a socket given as its own word is the first of two */
	if (to_daemon && !so.socket && optind == argc - 2)
		so.socket = argv[optind++];
	if (optind != argc - 1) {
		fprintf(stderr, "havreplay: expected one FILE (see --help)\n");
		return HAV_EXIT_USAGE;
	}
	rep.path = argv[optind];
	if (to_daemon) {
		so.json = json;
		so.range = range;
		so.ro = &ro;
		return stream_to_daemon(rep.path, &so);
	}
	if (so.loop || so.device) {
		fprintf(stderr, "havreplay: --%s needs --to-daemon\n", so.loop ? "loop" : "device-id");
		return HAV_EXIT_USAGE;
	}
	rec = hav_recording_open(rep.path, &ro, err, sizeof err);
	if (!rec) {
		fprintf(stderr, "havreplay: %s\n", err);
		return HAV_EXIT_USAGE;
	}
	rep.info = hav_recording_info_get(rec);
	if (rep.info->fs_hz < HAV_WH_FS_MIN) {
		fprintf(stderr, "havreplay: %s: sample rate %g Hz is too low (expected >= %g Hz for "
			"the Wh weighting)\n", rep.path, rep.info->fs_hz, HAV_WH_FS_MIN);
		rc = HAV_EXIT_USAGE;
		goto out;
	}
	{
		hav_pipeline_config pc;
		hav_pipeline_config_default(&pc, rep.info->fs_hz);
		pc.range = range;
		pc.span_s = span_s;
		pc.spectrum = bands || plot;
		pc.track = track || plot;
		pc.wisdom_path = wisdom;
		pc.present = 0;
		for (int c = 0; c < HAV_CH_COUNT; c++)
			if (rep.info->present[c])
				pc.present |= 1u << c;
		if (!(pc.present & HAV_MASK_HANDLE)) {
			fprintf(stderr, "havreplay: %s: no handle channel (expected x, y or z)\n",
				rep.path);
			rc = HAV_EXIT_USAGE;
			goto out;
		}
		pl = hav_pipeline_create(&pc);
	}
	frames = malloc(sizeof(float) * HAV_CH_COUNT * READ_FRAMES);
	if (!pl || !frames) {
		fprintf(stderr, "havreplay: %s: cannot set up the pipeline: %s\n", rep.path,
			strerror(errno));
		goto out;
	}
	long long total = 0;
	for (;;) {
		ssize_t n = hav_recording_read(rec, frames, READ_FRAMES, err, sizeof err);
		if (n < 0) {
			fprintf(stderr, "havreplay: %s\n", err);
			rc = HAV_EXIT_USAGE;
			goto out;
		}
		if (n == 0)
			break;
		total += n;
		size_t nb = hav_pipeline_execute(pl, frames, (size_t)n, blocks, MAX_BLOCKS);
		if ((track || plot) && nb) {
			rep.last = blocks[nb - 1];
			if (collect_track(&rep, blocks, nb) || (plot && collect_run(&rep, blocks, nb))) {
				fprintf(stderr, "havreplay: out of memory\n");
				goto out;
			}
		}
	}
	if (total == 0) {
		fprintf(stderr, "havreplay: %s: no samples (expected at least one frame)\n", rep.path);
		rc = HAV_EXIT_USAGE;
		goto out;
	}
	if (hav_pipeline_flush(pl, blocks) && (track || plot)) {
		rep.last = blocks[0];
		if (collect_track(&rep, blocks, 1) || (plot && collect_run(&rep, blocks, 1))) {
			fprintf(stderr, "havreplay: out of memory\n");
			goto out;
		}
	}
	if (wisdom)
		hav_spectrum_fftw_save(wisdom);
	rep.duration_s = (double)total / rep.info->fs_hz;
	rep.exposure_s = exposure_s >= 0 ? exposure_s : rep.duration_s;
	rep.spec = hav_pipeline_spectrum(pl);
	rep.tracking = track;
	rep.f_op_hz = track ? track_median(&rep) : NAN;
	if (plot) {
		int prc = draw_plot(&rep, plot, err, sizeof err);
		if (prc < 0) {
			fprintf(stderr, "havreplay: %s\n", err);
			rc = prc == -EINVAL ? HAV_EXIT_USAGE : HAV_EXIT_FAIL;
			goto out;
		}
	}
	if (rep.spec && hav_spectrum_bands(rep.spec, 0, NULL, NULL) < 0)
		fprintf(stderr, "havreplay: %s: shorter than one spectrum segment (%.1f s): no "
			"bands\n", rep.path, (double)(hav_spectrum_bins(rep.spec) - 1) * 2.0 /
			rep.info->fs_hz);
	rep.spec = bands ? rep.spec : NULL; /* the report shows bands only when asked */
	if (track) {
		int ch = hav_pipeline_track_channel(pl);
		rep.track_axis = ch >= 0 ? hav_channel_name(ch) : "-";
	}

	hav_exposure_get(hav_pipeline_exposure(pl), &rep.ex);
	rep.a8 = hav_a8(rep.ex.ahv, rep.exposure_s);
	rep.points = hav_points(rep.a8);
	rep.t_eav = hav_time_to_limit(rep.ex.ahv, HAV_EAV);
	rep.t_elv = hav_time_to_limit(rep.ex.ahv, HAV_ELV);
	rep.dy = hav_dy_years(rep.a8);
	hav_pipeline_flag_seconds(pl, rep.flag_s);
	rep.flags = hav_pipeline_flags_seen(pl);
	rep.band_limited = hav_pipeline_band_limited(pl);
	if (json)
		print_json(&rep);
	else
		print_summary(&rep);
	rc = fflush(stdout) ? HAV_EXIT_FAIL : HAV_EXIT_OK;
out:
	free(rep.track);
	hav_series_free(&rep.run);
	free(frames);
	hav_pipeline_destroy(pl);
	hav_recording_close(rec);
	return rc;
}
