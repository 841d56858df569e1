// SPDX-License-Identifier: MIT
// havreplay's shared parts: the options (options.c), the two modes (offline.c, stream.c), the
// report (report.c) and its plot (draw.c).
#ifndef HAVREPLAY_H
#define HAVREPLAY_H

#include <stddef.h>

#include "pipeline.h"
#include "recording.h"
#include "series.h"
#include "spectrum.h"
#include "tracker.h"
#include "validity.h"

/* Static functions carry no prefix; functions shared between havreplay's files carry rp_. */

/* What the command line asks for. */
struct rp_options {
	const char *path;        /* FILE */
	hav_recording_opts ro;   /* --fs, --channels, --scale */
	double range;            /* --range, m/s^2; 0 = unknown (no overload/underload check) */
	double exposure_s;       /* --exposure-time, s; < 0 = the recording's duration */
	double span_s;           /* --span, s */
	int json, bands, track;  /* --json, --bands, --track */
	int working_axis;        /* --working-axis: 0..2 (x, y, z); -1: not given (z) */
	const char *wisdom;      /* --wisdom FILE, or NULL */
	const char *plot;        /* --plot OUT.svg|png, or NULL */
	/* --to-daemon */
	int to_daemon;
	const char *socket;      /* --to-daemon SOCKET; NULL: the configuration's */
	const char *device;      /* --device-id; NULL: from the file name */
	const char *operator_id; /* --operator: who holds the tool; NULL: nobody named */
	double speed;            /* --speed: times the recorded rate; 0 = unpaced */
	int loop;                /* --loop */
};

/* ---- options.c ---- */

/*
 * Parse the command line into o (defaults first). Returns -1 when the program is to run, else
 * the exit status: HAV_EXIT_OK after --help, HAV_EXIT_USAGE after a one-line message.
 */
int rp_parse(int argc, char **argv, struct rp_options *o);

/* ---- the modes: each returns the exit status ---- */

/* offline.c: the report of the recording (with --bands, --track, --plot). */
int rp_run_offline(const struct rp_options *o);
/* stream.c: --to-daemon, the reference producer. */
int rp_run_to_daemon(const struct rp_options *o);

/* ---- report.c, draw.c: what the offline run found ---- */

struct rp_report {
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
	const char *xfer_axis;          /* the handle channel of the transmissibility, or "-" */
	/* --plot: running a_hv per span (columns: t_end_s, run_ahv) */
	hav_series run;
};

/* The report as one JSON object on stdout. 0, or -ENOMEM before anything is printed. */
int rp_print_json(const struct rp_report *r);
/* The report as text on stdout. 0, or -ENOMEM before anything is printed. */
int rp_print_summary(const struct rp_report *r);
/* The replay page (common/plot.h) at out. 0, or as hav_plot_replay_page with err set. */
int rp_draw_plot(const struct rp_report *r, const char *out, char *err, size_t errlen);

#endif
