// SPDX-License-Identifier: MIT
// havsim run: a recording of a scenario with a chosen tuner.
#include "havsim.h"

static const char *usage_run =
	"havsim run: drive the twin with a scenario's drill and write a 6-channel recording\n"
	"(handle x,y,z then body x,y,z, m/s^2; format from the extension: .csv, .wav, .flac, ...)\n"
	"and, beside it, FILE.fop.csv (t_s, f_op_hz = the true smoothed operating frequency,\n"
	"f_inst_hz, pressure_pa, f_i_hz of the true plant) at 100 Hz.\n"
	"  --scenario NAME|FILE   steady, step, wander-slow, wander-fast, startup, sweep-25-60,\n"
	"                         demo, or an INI file (see scenarios/)\n"
	"  --out FILE             the recording\n"
	"  --tuner T              off: the rigid-handle reference (the handle moves with the\n"
	"                         body, |T| = 1); passive: the fixed pressure of [run] pressure\n"
	"                         or --pressure, else the nominal map's for the scenario's f_op;\n"
	"                         stiff: the switch-off state;\n"
	"                         adaptive: dsp/tuner closing the loop through the tracker and\n"
	"                         the transmissibility estimator on the sensed signals, told only\n"
	"                         the nominal parameters; oracle: knows the true plant, drift\n"
	"                         and f_op, holds the pressure with the true plant's least\n"
	"                         |T(f_op)|, or the stiff state where that transmits less\n"
	"                         (a perfect supervisor) [passive]\n"
	"  --seed N --duration S --fs HZ   override the scenario's [run] values\n"
	"  --pressure PA          passive pressure\n"
	"  --perturb X            true-vs-nominal parameter spread 0..0.5 (scenario's perturb)\n"
	"  --drift X              sinusoidal drift of the true stiffness, +-X over the run, 0..0.3\n"
	"  --detune X|auto        the adaptive tuner's target f_I / f_op, 0.8..1.1, or auto (the\n"
	"                         least |T(f_op)|) [auto]\n"
	"  --json                 print a JSON summary (with \"score\": the figures of havsim\n"
	"                         score for this run)\n";

struct run_out {
	hav_recording_writer *w;
	FILE *fop;
	float *frames;
	const char *out;
	/* --plot, per block: t_s, the true plant's f_I, the pressure, the true f_op */
	hav_series plot;
	int keep;
};

static int run_hook(void *u, const hav_twin_out *o, size_t n, double t_s, double f_smooth,
		    double f_inst_mean, const hav_twin_state *st)
{
	struct run_out *ro = u;
	for (size_t i = 0; i < n; i++)
		memcpy(ro->frames + HAV_CH_COUNT * i, o[i].accel, sizeof o[i].accel);
	if (hav_recording_writer_write(ro->w, ro->frames, n) != 0) {
		fprintf(stderr, "havsim: %s: write failed\n", ro->out);
		return -1;
	}
	fprintf(ro->fop, "%.6f,%.6f,%.6f,%.3f,%.6f\n", t_s, f_smooth, f_inst_mean, st->pressure_pa,
		st->f_i_hz);
	const double row[4] = { t_s, st->f_i_hz, st->pressure_pa, f_smooth > 0 ? f_smooth : NAN };
	if (ro->keep && hav_series_add(&ro->plot, row)) {
		fprintf(stderr, "havsim: run: out of memory\n");
		return -1;
	}
	return 0;
}

int cmd_run(int argc, char **argv)
{
	const char *scen = NULL, *out = NULL, *tuner_s = "passive";
	double duration = NAN, fs = NAN, pressure = NAN, perturb = NAN, drift = 0.0;
	long seed = -1;
	int json = 0;
	const char *plot = NULL;
	char err[ERRLEN];
	for (int i = 2; i < argc; i++) {
		const char *v;
		int r;
		if (sim_is_help(argv[i])) {
			fputs(usage_run, stdout);
			return HAV_EXIT_OK;
		} else if (!strcmp(argv[i], "--json")) {
			json = 1;
		} else if ((v = sim_optval(argc, argv, &i, "--scenario"))) {
			scen = v;
		} else if ((v = sim_optval(argc, argv, &i, "--out"))) {
			out = v;
		} else if ((v = sim_optval(argc, argv, &i, "--tuner"))) {
			tuner_s = v;
		} else if ((r = sim_common_opt(argc, argv, &i, &seed, &perturb, err)) != 0) {
			if (r < 0)
				return sim_bad(err);
		} else if ((v = sim_optval(argc, argv, &i, "--duration"))) {
			if (hav_cli_duration(v, "--duration", &duration, err, ERRLEN))
				return sim_bad(err);
			if (!(duration > 0.0))
				return sim_bad("--duration: must be > 0");
		} else if ((v = sim_optval(argc, argv, &i, "--fs"))) {
			if (sim_positive(v, "--fs", &fs, err))
				return sim_bad(err);
		} else if ((v = sim_optval(argc, argv, &i, "--pressure"))) {
			if (sim_nonneg(v, "--pressure", &pressure, err))
				return sim_bad(err);
		} else if ((v = sim_optval(argc, argv, &i, "--drift"))) {
			if (hav_cli_double(v, "--drift", 0.0, 0.3, &drift, err, ERRLEN))
				return sim_bad(err);
		} else if ((v = sim_optval(argc, argv, &i, "--plot"))) {
			if (hav_plot_check_path(v, err, ERRLEN) < 0)
				return sim_bad(err);
			plot = v;
		} else {
			snprintf(err, ERRLEN, "run: unknown option \"%s\" (see havsim run --help)",
				 argv[i]);
			return sim_bad(err);
		}
	}
	if (!scen || !*scen)
		return sim_bad("run: --scenario NAME|FILE is required");
	if (!out || !*out)
		return sim_bad("run: --out FILE is required");
	enum tuner tuner;
	if (sim_parse_tuner(tuner_s, &tuner) != 0) {
		snprintf(err, ERRLEN, "--tuner: \"%s\" is not off, passive, stiff, adaptive or oracle",
			 tuner_s);
		return sim_bad(err);
	}
	hav_scenario s;
	if (sim_load_scenario(scen, argv[0], &s, err) != 0)
		return sim_bad(err);
	if (!isnan(duration))
		s.duration_s = duration;
	if (!isnan(perturb))
		s.perturb = perturb;
	if (!isnan(pressure))
		s.pressure_pa = pressure;
	hav_scenario_set_rate(&s, isnan(fs) ? s.fs_hz : fs, seed >= 0 ? (uint64_t)seed : s.seed);
	char why[200];
	if (hav_twin_params_check(&s.twin, why, sizeof why) != 0) {
		snprintf(err, ERRLEN, "%s", why);
		return sim_bad(err);
	}
	{
		hav_drill *probe = hav_drill_create(&s.drill);
		if (!probe) {
			snprintf(err, ERRLEN, "%.200s: [drill]: a value is out of range at fs %g Hz",
				 scen, s.fs_hz);
			return sim_bad(err);
		}
		hav_drill_destroy(probe);
	}
	/* the twin runs on "true" parameters; s.twin stays the nominal set a controller gets */
	struct truth tr;
	if (sim_truth_make(&s, &tr, drift, s.duration_s) != 0)
		return sim_bad("perturb: cannot perturb the scenario's twin");
	/* run's passive: [run] pressure / --pressure, else the nominal map's pressure for f_op
	 * (as a passive absorber set from its data sheet; score uses the best fixed one) */
	double p_set = tuner == TUNER_PASSIVE ? (!isnan(s.pressure_pa)
						 ? s.pressure_pa
						 : hav_scenario_pressure_for(&s, s.drill.f_op_hz))
		       : tuner == TUNER_STIFF ? s.twin.actuator.off
					      : 0.0;
	int rc = HAV_EXIT_FAIL;
	char fop_path[1100];
	snprintf(fop_path, sizeof fop_path, "%s.fop.csv", out);
	size_t blk = (size_t)fmax(1.0, round(s.fs_hz * BLOCK_S));
	struct run_out ro = { .frames = malloc(HAV_CH_COUNT * blk * sizeof(float)), .out = out,
			      .keep = plot != NULL };
	hav_series_init(&ro.plot, 4);
	struct sim_result res = { 0 };
	if (!ro.frames) {
		fprintf(stderr, "havsim: run: out of memory\n");
		goto done;
	}
	const int chans[HAV_CH_COUNT] = { HAV_CH_X, HAV_CH_Y, HAV_CH_Z,
					  HAV_CH_BODY_X, HAV_CH_BODY_Y, HAV_CH_BODY_Z };
	ro.w = hav_recording_writer_open(out, s.fs_hz, chans, HAV_CH_COUNT, 0.0, err, ERRLEN);
	if (!ro.w) {
		fprintf(stderr, "havsim: %s\n", err);
		goto done;
	}
	ro.fop = fopen(fop_path, "w");
	if (!ro.fop) {
		fprintf(stderr, "havsim: %s: cannot create (%s)\n", fop_path, strerror(errno));
		goto done;
	}
	fprintf(ro.fop, "t_s,f_op_hz,f_inst_hz,pressure_pa,f_i_hz\n");
	if (sim_simulate(&s, &tr, tuner, p_set, 0.0, SCORE_FROM_S, &res, run_hook, &ro) != 0) {
		fprintf(stderr, "havsim: run: simulation failed (out of memory?)\n");
		goto done;
	}
	int wrc = hav_recording_writer_close(ro.w);
	ro.w = NULL;
	int frc = fclose(ro.fop);
	ro.fop = NULL;
	if (wrc != 0 || frc != 0) {
		fprintf(stderr, "havsim: %s: cannot finish writing\n", wrc ? out : fop_path);
		goto done;
	}
	size_t total = (size_t)llround(s.duration_s * s.fs_hz);
	double fi_end = res.last.f_i_hz, fmt_end = res.last.f_mt_hz;
	double ev[1 + HAV_DRILL_MAX_STEPS] = { 0.0 };
	int nev = 1;
	for (int k = 0; k < s.drill.n_steps; k++)
		if (s.drill.steps[k].t_s > 0.0)
			ev[nev++] = s.drill.steps[k].t_s;
	struct metrics m;
	sim_metrics_compute(&res, ev, nev, &m);
	if (plot) {
		/* modes: the adaptive tuner's, else one mode named after the tuner */
		static const char *mode_names[7];
		int nmodes = 0;
		for (int k = 0; k <= HAV_TUNER_MANUAL; k++)
			mode_names[nmodes++] = hav_tuner_mode_name(k);
		mode_names[nmodes++] = tuner_s;
		int *mode = malloc((ro.plot.n + 1) * sizeof *mode);
		if (!mode) {
			fprintf(stderr, "havsim: run: out of memory\n");
			goto done;
		}
		for (size_t k = 0; k < ro.plot.n; k++) {
			size_t b = k < res.n ? k : res.n - 1;
			mode[k] = res.n && res.b[b].mode >= 0 ? res.b[b].mode : nmodes - 1;
		}
		hav_plot_sweep ps = {
			.title = out, .f_i_hz = NAN, .f_mt_hz = NAN,
			.run_t_s = ro.plot.col[0], .pressure_pa = ro.plot.col[2], .mode = mode,
			.mode_names = mode_names, .n_modes = (size_t)nmodes,
			.run_f_op_hz = ro.plot.col[3], .run_f_i_hz = ro.plot.col[1],
			.n_run = ro.plot.n,
		};
		int prc = hav_plot_sweep_page(plot, &ps, err, ERRLEN);
		free(mode);
		if (prc < 0) {
			fprintf(stderr, "havsim: %s\n", err);
			rc = prc == -EINVAL ? HAV_EXIT_USAGE : HAV_EXIT_FAIL;
			goto done;
		}
	}
	if (json) {
		hav_json j;
		hav_json_init(&j, stdout);
		hav_json_obj(&j, NULL);
		hav_json_str(&j, "scenario", s.name);
		hav_json_str(&j, "tuner", tuner_s);
		hav_json_int(&j, "seed", (long long)s.seed);
		hav_json_num(&j, "fs_hz", s.fs_hz);
		hav_json_num(&j, "duration_s", (double)total / s.fs_hz);
		hav_json_int(&j, "frames", (long long)total);
		hav_json_str(&j, "out", out);
		hav_json_str(&j, "fop_track", fop_path);
		hav_json_num(&j, "pressure_pa", p_set);
		hav_json_num(&j, "perturb", s.perturb);
		hav_json_num(&j, "drift", drift);
		hav_json_num(&j, "f_op_hz", s.drill.f_op_hz);
		hav_json_num(&j, "f_i_hz_end", fi_end);
		hav_json_num(&j, "f_mt_hz_end", fmt_end);
		sim_metrics_json(&j, "score", &m, tuner == TUNER_ADAPTIVE);
		hav_json_end(&j);
	} else {
		printf("%s: %s, tuner %s, %.1f s at %g Hz, pressure %.1f Pa (f_I %.2f Hz); track %s\n",
		       out, s.name, tuner_s, (double)total / s.fs_hz, s.fs_hz,
		       res.n ? res.last.command_pa : p_set, fi_end, fop_path);
	}
	rc = fflush(stdout) == 0 ? HAV_EXIT_OK : HAV_EXIT_FAIL;
done:
	if (ro.w)
		hav_recording_writer_close(ro.w);
	if (ro.fop)
		fclose(ro.fop);
	free(ro.frames);
	hav_series_free(&ro.plot);
	free(res.b);
	return rc;
}

