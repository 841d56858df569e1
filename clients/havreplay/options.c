// SPDX-License-Identifier: MIT
// havreplay's command line: the usage and one parse into struct rp_options (getopt_long).
#include <errno.h>
#include <getopt.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <havtune/ids.h>

#include "cli.h"
#include "havreplay.h"
#include "plot.h"

static void usage(FILE *f)
{
	fputs("usage: havreplay [options] FILE\n"
	      "       havreplay --to-daemon [SOCKET] [--device-id ID] [--operator ID] [--speed X]\n"
	      "                 [--loop] FILE\n"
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
	      "  --track              operating-frequency track (the body's working axis) and the\n"
	      "                       body->handle transmissibility at f_op on that axis\n"
	      "  --working-axis A     x, y or z: the absorber's axis, which the track follows and T\n"
	      "                       is read on (default z)\n"
	      "  --wisdom FILE        FFTW wisdom file (read, planned with FFTW_MEASURE, saved)\n"
	      "  --plot OUT.svg|png   draw the bands, a_hv over time against EAV/ELV, the f_op track\n"
	      "  --json               print one JSON object instead of the summary\n"
	      "  --to-daemon [SOCKET] stream the recording into havd through shared memory instead\n"
	      "                       (SOCKET default $HAV_RUNTIME_DIR/producer.sock); havd then\n"
	      "                       publishes the exposure this report would show\n"
	      "  --device-id ID       device to stream as (default: the file name)\n"
	      "  --operator ID        who holds the tool: havd counts the exposure to that\n"
	      "                       operator (unless havctl assign says otherwise)\n"
	      "  --speed X            pace: X times the recorded rate (default 1; 0 = as fast as\n"
	      "                       havd takes it)\n"
	      "  --loop               start again at the end, until interrupted (demos)\n"
	      "  -h, --help           this help\n"
	      "Exit: 0 ok, 2 bad usage or bad input (one line on stderr), 1 other failure.\n",
	      f);
}

/* One option's value into o; 0, or -EINVAL with err set. */
static int take(struct rp_options *o, int opt, char *err, size_t errlen)
{
	int bad = 0;

	switch (opt) {
	case 'f': return hav_cli_double(optarg, "--fs", 1e-3, 1e7, &o->ro.fs_hz, err, errlen);
	case 'c': o->ro.channels = optarg; return 0;
	case 's': return hav_cli_double(optarg, "--scale", 1e-12, 1e12, &o->ro.scale, err, errlen);
	case 'r': return hav_cli_double(optarg, "--range", 1e-6, 1e9, &o->range, err, errlen);
	case 'e':
		bad = hav_cli_duration(optarg, "--exposure-time", &o->exposure_s, err, errlen);
		if (!bad && !(o->exposure_s > 0)) {
			snprintf(err, errlen, "--exposure-time: \"%s\" is not a positive duration "
				 "(expected e.g. 2.5h, 90m, 3600s)", optarg);
			bad = -EINVAL;
		}
		return bad;
	case 'S': return hav_cli_double(optarg, "--span", 0.01, 1, &o->span_s, err, errlen);
	case 'j': o->json = 1; return 0;
	case 'B': o->bands = 1; return 0;
	case 'T': o->track = 1; return 0;
	case 'A': {
		o->working_axis = hav_axis_from_name(optarg);
		if (o->working_axis >= 0)
			return 0;
		char q[64];
		snprintf(err, errlen, "--working-axis: \"%s\" is not x, y or z",
			 hav_cli_quote(optarg, q, sizeof q));
		return -EINVAL;
	}
	case 'W': o->wisdom = optarg; return 0;
	case 'P': o->plot = optarg; return hav_plot_check_path(optarg, err, errlen);
	case 'D': o->to_daemon = 1; o->socket = optarg; return 0;
	case 'I': o->device = optarg; return 0;
	case 'O': o->operator_id = optarg; return 0;
	case 'X': return hav_cli_double(optarg, "--speed", 0, 1e4, &o->speed, err, errlen);
	case 'L': o->loop = 1; return 0;
	default: /* not reached: rp_parse handles 'h' and '?' itself */
		snprintf(err, errlen, "option code %d is not handled", opt);
		return -EINVAL;
	}
}

int rp_parse(int argc, char **argv, struct rp_options *o)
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
		{ "working-axis", required_argument, NULL, 'A' },
		{ "wisdom", required_argument, NULL, 'W' },
		{ "plot", required_argument, NULL, 'P' },
		{ "to-daemon", optional_argument, NULL, 'D' },
		{ "device-id", required_argument, NULL, 'I' },
		{ "operator", required_argument, NULL, 'O' },
		{ "speed", required_argument, NULL, 'X' },
		{ "loop", no_argument, NULL, 'L' },
		{ "help", no_argument, NULL, 'h' },
		{ NULL, 0, NULL, 0 },
	};
	char err[512];
	int opt;

	memset(o, 0, sizeof *o);
	o->exposure_s = -1;
	o->span_s = 0.1;
	o->speed = 1.0;
	o->working_axis = -1;
	/* getopt prints its own line for an unknown option or a missing value, then the usage */
	while ((opt = getopt_long(argc, argv, "h", opts, NULL)) != -1) {
		if (opt == 'h') {
			usage(stdout);
			return HAV_EXIT_OK;
		}
		if (opt == '?') {
			usage(stderr);
			return HAV_EXIT_USAGE;
		}
		if (take(o, opt, err, sizeof err)) {
			fprintf(stderr, "havreplay: %s\n", err);
			return HAV_EXIT_USAGE;
		}
	}
	/* DESIGN.md's form `--to-daemon [SOCKET] FILE`: getopt only attaches an optional value
	 * written as --to-daemon=SOCKET, so a socket given as its own word is the first of two */
	if (o->to_daemon && !o->socket && optind == argc - 2)
		o->socket = argv[optind++];
	if (optind != argc - 1) {
		fprintf(stderr, "havreplay: expected one FILE (see --help)\n");
		return HAV_EXIT_USAGE;
	}
	o->path = argv[optind];
	if (!o->to_daemon && (o->loop || o->device || o->operator_id)) {
		fprintf(stderr, "havreplay: --%s needs --to-daemon\n",
			o->loop ? "loop" : o->device ? "device-id" : "operator");
		return HAV_EXIT_USAGE;
	}
	if (o->working_axis >= 0 && (o->to_daemon || !(o->track || o->plot))) {
		fprintf(stderr, "havreplay: --working-axis %s\n", o->to_daemon
			? "is not for --to-daemon (havd takes it from its [absorber] plant)"
			: "needs --track or --plot");
		return HAV_EXIT_USAGE;
	}
	if (o->operator_id && !hav_operator_id_valid(o->operator_id)) {
		char esc[HAV_DEVICE_ID_ESCAPED_SIZE];
		hav_device_id_escape(esc, sizeof esc, o->operator_id, SIZE_MAX);
		fprintf(stderr, "havreplay: --operator: \"%s\" is not " HAV_OPERATOR_ID_RULE "\n", esc);
		return HAV_EXIT_USAGE;
	}
	if (o->device && !hav_device_id_valid(o->device)) {
		char esc[HAV_DEVICE_ID_ESCAPED_SIZE];
		hav_device_id_escape(esc, sizeof esc, o->device, SIZE_MAX);
		fprintf(stderr, "havreplay: --device-id: \"%s\" is not " HAV_DEVICE_ID_RULE "\n", esc);
		return HAV_EXIT_USAGE;
	}
	return -1;
}
