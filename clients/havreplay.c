// SPDX-License-Identifier: MIT
// havreplay: run the havd measurement pipeline over a recording and report ISO 5349-1 exposure.
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "exposure.h"
#include "json.h"
#include "pipeline.h"
#include "recording.h"
#include "validity.h"
#include "wh_filter.h"

#define READ_FRAMES 4096
#define MAX_BLOCKS  64

static void usage(FILE *f)
{
	fputs("usage: havreplay [options] FILE\n"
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
	      "  --json               print one JSON object instead of the summary\n"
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
};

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
	hav_json_null(&j, "f_op_hz");
	hav_json_end(&j);
}

static void print_summary(const struct report *r)
{
	char a[32], b[32], c[32];
	const hav_recording_info *in = r->info;

	printf("havreplay: %s (%s, %d channel%s, %g Hz, %.3f s)\n", r->path, in->format,
	       in->n_present, in->n_present == 1 ? "" : "s", in->fs_hz, r->duration_s);
	printf("  weighting      Wh, ISO 5349-1 / ISO 8041-1%s\n",
	       r->band_limited ? " (band limited: fs < 5 kHz, see README)" : "");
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
		{ "help", no_argument, NULL, 'h' },
		{ NULL, 0, NULL, 0 },
	};
	hav_recording_opts ro = { 0 };
	double range = 0, exposure_s = -1, span_s = 0.1;
	int json = 0, opt;
	char err[512];
	struct report rep;
	hav_recording *rec = NULL;
	hav_pipeline *pl = NULL;
	float *frames = NULL;
	static hav_pipeline_block blocks[MAX_BLOCKS];
	int rc = HAV_EXIT_FAIL;

	memset(&rep, 0, sizeof rep);
	while ((opt = getopt_long(argc, argv, "h", opts, NULL)) != -1) {
		int bad = 0;
		switch (opt) {
		case 'f': bad = hav_cli_double(optarg, "--fs", 1e-3, 1e7, &ro.fs_hz, err, sizeof err); break;
		case 'c': ro.channels = optarg; break;
		case 's': bad = hav_cli_double(optarg, "--scale", 1e-12, 1e12, &ro.scale, err, sizeof err); break;
		case 'r': bad = hav_cli_double(optarg, "--range", 1e-6, 1e9, &range, err, sizeof err); break;
		case 'e': bad = hav_cli_duration(optarg, "--exposure-time", &exposure_s, err, sizeof err); break;
		case 'S': bad = hav_cli_double(optarg, "--span", 0.01, 1, &span_s, err, sizeof err); break;
		case 'j': json = 1; break;
		case 'h': usage(stdout); return HAV_EXIT_OK;
		default: usage(stderr); return HAV_EXIT_USAGE;
		}
		if (bad) {
			fprintf(stderr, "havreplay: %s\n", err);
			return HAV_EXIT_USAGE;
		}
	}
	if (optind != argc - 1) {
		fprintf(stderr, "havreplay: expected one FILE (see --help)\n");
		return HAV_EXIT_USAGE;
	}
	rep.path = argv[optind];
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
		hav_pipeline_execute(pl, frames, (size_t)n, blocks, MAX_BLOCKS);
	}
	if (total == 0) {
		fprintf(stderr, "havreplay: %s: no samples (expected at least one frame)\n", rep.path);
		rc = HAV_EXIT_USAGE;
		goto out;
	}
	hav_pipeline_flush(pl, blocks);

	rep.duration_s = (double)total / rep.info->fs_hz;
	rep.exposure_s = exposure_s >= 0 ? exposure_s : rep.duration_s;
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
	free(frames);
	hav_pipeline_destroy(pl);
	hav_recording_close(rec);
	return rc;
}
