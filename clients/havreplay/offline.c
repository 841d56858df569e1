// SPDX-License-Identifier: MIT
// havreplay FILE: the pipeline over the recording, then the report (--bands, --track, --plot).
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "exposure.h"
#include "havreplay.h"
#include "wh_filter.h"

#define READ_FRAMES 4096
#define MAX_BLOCKS  64

/* Running a_hv per span, for the plot. */
static int collect_run(struct rp_report *r, const hav_pipeline_block *b, size_t nb)
{
	for (size_t i = 0; i < nb; i++) {
		const double row[2] = { b[i].t_end_s, b[i].exposure.run_ahv };
		if (hav_series_add(&r->run, row))
			return -ENOMEM;
	}
	return 0;
}

/* Keep every tracker update of the blocks (not real-time: the tool's own thread). */
static int collect_track(struct rp_report *r, const hav_pipeline_block *b, size_t nb)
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

/* What --track and --plot keep of nb new blocks; -ENOMEM. */
static int collect(const struct rp_options *o, struct rp_report *r, const hav_pipeline_block *b,
		   size_t nb)
{
	if (!(o->track || o->plot) || !nb)
		return 0;
	r->last = b[nb - 1];
	if (collect_track(r, b, nb) || (o->plot && collect_run(r, b, nb)))
		return -ENOMEM;
	return 0;
}

static int cmp_double(const void *a, const void *b)
{
	double x = *(const double *)a, y = *(const double *)b;
	return x < y ? -1 : x > y;
}

/* Median of the valid track; NaN when there is none (or no memory to sort it: the report then
 * says "none found", as without a valid update). */
static double track_median(const struct rp_report *r)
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

/* The pipeline for the recording's rate and channels; NULL with the exit status in *rc. */
static hav_pipeline *pipeline_for(const struct rp_options *o, const hav_recording_info *in,
				  int *rc)
{
	hav_pipeline_config pc;
	hav_pipeline *pl;

	if (in->fs_hz < HAV_WH_FS_MIN) {
		fprintf(stderr, "havreplay: %s: sample rate %g Hz is too low (expected >= %g Hz for "
			"the Wh weighting)\n", o->path, in->fs_hz, HAV_WH_FS_MIN);
		*rc = HAV_EXIT_USAGE;
		return NULL;
	}
	hav_pipeline_config_default(&pc, in->fs_hz);
	pc.range = o->range;
	pc.span_s = o->span_s;
	pc.spectrum = o->bands || o->plot;
	pc.track = o->track || o->plot;
	if (o->working_axis >= 0)
		pc.working_axis = o->working_axis;
	pc.wisdom_path = o->wisdom;
	pc.present = 0;
	for (int c = 0; c < HAV_CH_COUNT; c++)
		if (in->present[c])
			pc.present |= 1u << c;
	if (!(pc.present & HAV_MASK_HANDLE)) {
		fprintf(stderr, "havreplay: %s: no handle channel (expected x, y or z)\n", o->path);
		*rc = HAV_EXIT_USAGE;
		return NULL;
	}
	if (!(pl = hav_pipeline_create(&pc))) {
		fprintf(stderr, "havreplay: %s: cannot set up the pipeline: %s\n", o->path,
			strerror(errno));
		*rc = HAV_EXIT_FAIL;
	}
	return pl;
}

/* Every frame of the recording through the pipeline, the last partial span flushed; the frames
 * read in *total. The exit status, or -1 to go on. */
static int feed(const struct rp_options *o, hav_recording *rec, hav_pipeline *pl,
		struct rp_report *r, long long *total)
{
	static hav_pipeline_block blocks[MAX_BLOCKS];
	float *frames = malloc(sizeof(float) * HAV_CH_COUNT * READ_FRAMES);
	char err[512];
	int rc = -1;

	if (!frames) {
		fprintf(stderr, "havreplay: %s: cannot set up the pipeline: %s\n", o->path,
			strerror(ENOMEM));
		return HAV_EXIT_FAIL;
	}
	for (*total = 0;;) {
		ssize_t n = hav_recording_read(rec, frames, READ_FRAMES, err, sizeof err);
		if (n < 0) {
			fprintf(stderr, "havreplay: %s\n", err);
			rc = HAV_EXIT_USAGE;
			goto out;
		}
		if (n == 0)
			break;
		*total += n;
		size_t nb = hav_pipeline_execute(pl, frames, (size_t)n, blocks, MAX_BLOCKS);
		if (collect(o, r, blocks, nb)) {
			fprintf(stderr, "havreplay: out of memory\n");
			rc = HAV_EXIT_FAIL;
			goto out;
		}
	}
	if (*total == 0) {
		fprintf(stderr, "havreplay: %s: no samples (expected at least one frame)\n", o->path);
		rc = HAV_EXIT_USAGE;
		goto out;
	}
	if (collect(o, r, blocks, hav_pipeline_flush(pl, blocks))) {
		fprintf(stderr, "havreplay: out of memory\n");
		rc = HAV_EXIT_FAIL;
	}
out:
	free(frames);
	return rc;
}

/* The report's figures from the pipeline after the whole recording; the plot drawn. The exit
 * status, or -1 to go on. */
static int conclude(const struct rp_options *o, hav_pipeline *pl, struct rp_report *r,
		    long long total)
{
	char err[512];
	int wrc = o->wisdom ? hav_spectrum_fftw_save(o->wisdom) : 0;

	if (wrc < 0) /* the report does not depend on it: the next run only plans again */
		fprintf(stderr, "havreplay: %s: cannot save the FFTW wisdom: %s\n", o->wisdom,
			strerror(-wrc));
	r->duration_s = (double)total / r->info->fs_hz;
	r->exposure_s = o->exposure_s >= 0 ? o->exposure_s : r->duration_s;
	r->spec = hav_pipeline_spectrum(pl);
	r->tracking = o->track;
	r->f_op_hz = o->track ? track_median(r) : NAN;
	if (o->plot) {
		int prc = rp_draw_plot(r, o->plot, err, sizeof err);
		if (prc < 0) {
			fprintf(stderr, "havreplay: %s\n", err);
			return prc == -EINVAL ? HAV_EXIT_USAGE : HAV_EXIT_FAIL;
		}
	}
	if (r->spec && hav_spectrum_bands(r->spec, 0, NULL, NULL) < 0)
		fprintf(stderr, "havreplay: %s: shorter than one spectrum segment (%.1f s): no "
			"bands\n", o->path, (double)(hav_spectrum_bins(r->spec) - 1) * 2.0 /
			r->info->fs_hz);
	r->spec = o->bands ? r->spec : NULL; /* the report shows bands only when asked */
	if (o->track) {
		int ch = hav_pipeline_track_channel(pl);
		r->track_axis = ch >= 0 ? hav_channel_name(ch) : "-";
		ch = hav_pipeline_xfer_channel(pl);
		r->xfer_axis = ch >= 0 ? hav_channel_name(ch) : "-";
	}
	hav_exposure_get(hav_pipeline_exposure(pl), &r->ex);
	r->a8 = hav_a8(r->ex.ahv, r->exposure_s);
	r->points = hav_points(r->a8);
	r->t_eav = hav_time_to_limit(r->ex.ahv, HAV_EAV);
	r->t_elv = hav_time_to_limit(r->ex.ahv, HAV_ELV);
	r->dy = hav_dy_years(r->a8);
	hav_pipeline_flag_seconds(pl, r->flag_s);
	r->flags = hav_pipeline_flags_seen(pl);
	r->band_limited = hav_pipeline_band_limited(pl);
	return -1;
}

int rp_run_offline(const struct rp_options *o)
{
	char err[512];
	struct rp_report rep;
	hav_recording *rec;
	hav_pipeline *pl = NULL;
	long long total = 0;
	int rc = HAV_EXIT_FAIL;

	memset(&rep, 0, sizeof rep);
	hav_series_init(&rep.run, 2);
	rep.path = o->path;
	if (!(rec = hav_recording_open(o->path, &o->ro, err, sizeof err))) {
		fprintf(stderr, "havreplay: %s\n", err);
		return HAV_EXIT_USAGE;
	}
	rep.info = hav_recording_info_get(rec);
	if (!(pl = pipeline_for(o, rep.info, &rc)))
		goto out;
	if ((rc = feed(o, rec, pl, &rep, &total)) >= 0 || (rc = conclude(o, pl, &rep, total)) >= 0)
		goto out;
	if ((o->json ? rp_print_json(&rep) : rp_print_summary(&rep)) < 0) {
		fprintf(stderr, "havreplay: out of memory\n");
		rc = HAV_EXIT_FAIL;
		goto out;
	}
	rc = HAV_EXIT_OK;
	if (fflush(stdout)) {
		fprintf(stderr, "havreplay: stdout: %s\n", strerror(errno));
		rc = HAV_EXIT_FAIL;
	}
out:
	free(rep.track);
	hav_series_free(&rep.run);
	hav_pipeline_destroy(pl);
	hav_recording_close(rec);
	return rc;
}
