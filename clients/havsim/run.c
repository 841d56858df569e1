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
	"                         (a perfect supervisor); planned, planned-wh: the lag-aware\n"
	"                         oracle, which also knows the actuator's lag and plans the\n"
	"                         run's commands (dynamic programming over the effective\n"
	"                         pressure): the least peak |T(f_op)| while the drill passes\n"
	"                         f_MT, then the least handle energy; planned-wh: the least\n"
	"                         handle energy [passive]\n"
	"  --seed N --duration S --fs HZ   override the scenario's [run] values\n"
	"  --pressure PA          passive pressure\n"
	"  --perturb X            true-vs-nominal parameter spread 0..0.5 (scenario's perturb)\n"
	"  --drift X              sinusoidal drift of the true stiffness, +-X over the run, 0..0.3\n"
	"  --detune X|auto        the adaptive tuner's target f_I / f_op, 0.8..1.1, or auto (the\n"
	"                         least |T(f_op)|) [auto]\n"
	"  --valve-band X         the adaptive tuner's dead band in log frequency, 0..0.2 [0.015]\n"
	"  --valve-hold S         ... and its hold for a same-way move after one, s, 0..10 [1]\n"
	"  --tuner-span S         run the adaptive tuner as havd does: through havd's pipeline,\n"
	"                         once per span of S s (0.01..1; havd's span_s is 0.1); 0: once\n"
	"                         per 10-ms block, its own tracker and estimator [0]\n"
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

/* what `havsim run` was asked */
struct run_args {
	const char *scen, *out, *tuner_s, *plot;
	double duration, fs, pressure, perturb, drift; /* NAN: the scenario's */
	long seed;                                     /* -1: the scenario's */
	int json;
};

/* one option of run: 0, or -1 (err set) */
static int run_opt(struct run_args *a, int c, const char *v, char *err)
{
	switch (c) {
	case OPT_JSON:
		a->json = 1;
		return 0;
	case OPT_SCENARIO:
		a->scen = v;
		return 0;
	case OPT_OUT:
		a->out = v;
		return 0;
	case OPT_TUNER:
		a->tuner_s = v;
		return 0;
	case OPT_DURATION:
		if (hav_cli_duration(v, "--duration", &a->duration, err, ERRLEN))
			return -1;
		if (!(a->duration > 0.0)) {
			snprintf(err, ERRLEN, "--duration: must be > 0");
			return -1;
		}
		return 0;
	case OPT_FS:
		return sim_positive(v, "--fs", &a->fs, err) ? -1 : 0;
	case OPT_PRESSURE:
		return sim_nonneg(v, "--pressure", &a->pressure, err) ? -1 : 0;
	case OPT_DRIFT:
		return hav_cli_double(v, "--drift", 0.0, 0.3, &a->drift, err, ERRLEN) ? -1 : 0;
	case OPT_PLOT:
		if (hav_plot_check_path(v, err, ERRLEN) < 0)
			return -1;
		a->plot = v;
		return 0;
	default:
		return -1; /* '?': err set by sim_getopt */
	}
}

/* 0 = parsed, 1 = --help printed, -1 = bad usage (err set) */
static int run_parse(int argc, char **argv, struct run_args *a, char *err)
{
	static const struct option opts[] = {
		SIM_HELP_LONGOPTS, SIM_COMMON_LONGOPTS, SIM_LONGOPT("scenario", OPT_SCENARIO),
		SIM_LONGOPT("out", OPT_OUT), SIM_LONGOPT("tuner", OPT_TUNER),
		SIM_LONGOPT("duration", OPT_DURATION), SIM_LONGOPT("fs", OPT_FS),
		SIM_LONGOPT("pressure", OPT_PRESSURE), SIM_LONGOPT("drift", OPT_DRIFT),
		SIM_LONGOPT("plot", OPT_PLOT), { 0 },
	};
	const char *v;
	for (int c; (c = sim_getopt(argc, argv, opts, "run", &v, err)) != -1;) {
		if (c == 'h') {
			fputs(usage_run, stdout);
			return 1;
		}
		int r = c == '?' ? -1 : sim_common_opt(c, v, &a->seed, &a->perturb, err);
		if (r < 0 || (r == 0 && run_opt(a, c, v, err) < 0))
			return -1;
	}
	if (!a->scen || !*a->scen) {
		snprintf(err, ERRLEN, "run: --scenario NAME|FILE is required");
		return -1;
	}
	if (!a->out || !*a->out) {
		snprintf(err, ERRLEN, "run: --out FILE is required");
		return -1;
	}
	return 0;
}

/* the scenario with the options applied, checked; its truth; 0 or -1 (err set) */
static int run_scenario(const struct run_args *a, const char *argv0, hav_scenario *s,
			struct truth *tr, char *err)
{
	if (sim_load_scenario(a->scen, argv0, s, err) != 0)
		return -1;
	if (!isnan(a->duration))
		s->duration_s = a->duration;
	if (!isnan(a->perturb))
		s->perturb = a->perturb;
	if (!isnan(a->pressure))
		s->pressure_pa = a->pressure;
	hav_scenario_set_rate(s, isnan(a->fs) ? s->fs_hz : a->fs,
			      a->seed >= 0 ? (uint64_t)a->seed : s->seed);
	char why[200];
	if (hav_twin_params_check(&s->twin, why, sizeof why) != 0) {
		snprintf(err, ERRLEN, "%s", why);
		return -1;
	}
	hav_drill *probe = hav_drill_create(&s->drill);
	if (!probe) {
		snprintf(err, ERRLEN, "%.200s: [drill]: a value is out of range at fs %g Hz", a->scen,
			 s->fs_hz);
		return -1;
	}
	hav_drill_destroy(probe);
	/* the twin runs on "true" parameters; s.twin stays the nominal set a controller gets */
	if (sim_truth_make(s, tr, a->drift, s->duration_s) != 0) {
		snprintf(err, ERRLEN, "perturb: cannot perturb the scenario's twin");
		return -1;
	}
	return 0;
}

/* the recording and the track: 0 or -1 (reported) */
static int run_open(struct run_out *ro, const hav_scenario *s, const char *fop_path)
{
	char err[ERRLEN];
	if (!ro->frames) {
		fprintf(stderr, "havsim: run: out of memory\n");
		return -1;
	}
	const int chans[HAV_CH_COUNT] = { HAV_CH_X, HAV_CH_Y, HAV_CH_Z,
					  HAV_CH_BODY_X, HAV_CH_BODY_Y, HAV_CH_BODY_Z };
	ro->w = hav_recording_writer_open(ro->out, s->fs_hz, chans, HAV_CH_COUNT, 0.0, err,
					  ERRLEN);
	if (!ro->w) {
		fprintf(stderr, "havsim: %s\n", err);
		return -1;
	}
	ro->fop = fopen(fop_path, "w");
	if (!ro->fop) {
		fprintf(stderr, "havsim: %s: cannot create (%s)\n", fop_path, strerror(errno));
		return -1;
	}
	fprintf(ro->fop, "t_s,f_op_hz,f_inst_hz,pressure_pa,f_i_hz\n");
	return 0;
}

/* both closed: 0 or -1 (reported) */
static int run_close(struct run_out *ro, const char *fop_path)
{
	int wrc = hav_recording_writer_close(ro->w);
	ro->w = NULL;
	int frc = fclose(ro->fop);
	ro->fop = NULL;
	if (wrc != 0 || frc != 0) {
		fprintf(stderr, "havsim: %s: cannot finish writing\n", wrc ? ro->out : fop_path);
		return -1;
	}
	return 0;
}

/* --plot: the run's pressure, f_op, f_I and modes; an exit code */
static int run_plot(const struct run_args *a, const struct run_out *ro,
		    const struct sim_result *res)
{
	/* modes: the adaptive tuner's, else one mode named after the tuner */
	static const char *mode_names[7];
	int nmodes = 0;
	for (int k = 0; k <= HAV_TUNER_MANUAL; k++)
		mode_names[nmodes++] = hav_tuner_mode_name(k);
	mode_names[nmodes++] = a->tuner_s;
	int *mode = malloc((ro->plot.n + 1) * sizeof *mode);
	if (!mode) {
		fprintf(stderr, "havsim: run: out of memory\n");
		return HAV_EXIT_FAIL;
	}
	for (size_t k = 0; k < ro->plot.n; k++) {
		size_t b = k < res->n ? k : res->n - 1;
		mode[k] = res->n && res->b[b].mode >= 0 ? res->b[b].mode : nmodes - 1;
	}
	hav_plot_sweep ps = {
		.title = a->out, .f_i_hz = NAN, .f_mt_hz = NAN,
		.run_t_s = ro->plot.col[0], .pressure_pa = ro->plot.col[2], .mode = mode,
		.mode_names = mode_names, .n_modes = (size_t)nmodes,
		.run_f_op_hz = ro->plot.col[3], .run_f_i_hz = ro->plot.col[1],
		.n_run = ro->plot.n,
	};
	char err[ERRLEN];
	int prc = hav_plot_sweep_page(a->plot, &ps, err, ERRLEN);
	free(mode);
	if (prc < 0) {
		fprintf(stderr, "havsim: %s\n", err);
		return prc == -EINVAL ? HAV_EXIT_USAGE : HAV_EXIT_FAIL;
	}
	return HAV_EXIT_OK;
}

/* the summary (--json: with the score's figures) */
static void run_report(const struct run_args *a, const hav_scenario *s, enum tuner tuner,
		       double p_set, const char *fop_path, const struct sim_result *res)
{
	size_t total = (size_t)llround(s->duration_s * s->fs_hz);
	double fi_end = res->last.f_i_hz, fmt_end = res->last.f_mt_hz;
	if (!a->json) {
		printf("%s: %s, tuner %s, %.1f s at %g Hz, pressure %.1f Pa (f_I %.2f Hz); track %s\n",
		       a->out, s->name, a->tuner_s, (double)total / s->fs_hz, s->fs_hz,
		       res->n ? res->last.command_pa : p_set, fi_end, fop_path);
		return;
	}
	double ev[1 + HAV_DRILL_MAX_STEPS] = { 0.0 };
	int nev = 1;
	for (int k = 0; k < s->drill.n_steps; k++)
		if (s->drill.steps[k].t_s > 0.0)
			ev[nev++] = s->drill.steps[k].t_s;
	struct metrics m;
	sim_metrics_compute(res, ev, nev, &m);
	hav_json j;
	hav_json_init(&j, stdout);
	hav_json_obj(&j, NULL);
	hav_json_str(&j, "scenario", s->name);
	hav_json_str(&j, "tuner", a->tuner_s);
	hav_json_int(&j, "seed", (long long)s->seed);
	hav_json_num(&j, "fs_hz", s->fs_hz);
	hav_json_num(&j, "duration_s", (double)total / s->fs_hz);
	hav_json_int(&j, "frames", (long long)total);
	hav_json_str(&j, "out", a->out);
	hav_json_str(&j, "fop_track", fop_path);
	hav_json_num(&j, "pressure_pa", p_set);
	hav_json_num(&j, "perturb", s->perturb);
	hav_json_num(&j, "drift", a->drift);
	hav_json_num(&j, "f_op_hz", s->drill.f_op_hz);
	hav_json_num(&j, "f_i_hz_end", fi_end);
	hav_json_num(&j, "f_mt_hz_end", fmt_end);
	sim_metrics_json(&j, "score", &m, tuner == TUNER_ADAPTIVE);
	hav_json_end(&j);
}

/* run's passive: [run] pressure / --pressure, else the nominal map's pressure for f_op (as a
 * passive absorber set from its data sheet; score uses the best fixed one) */
static double run_pressure(const hav_scenario *s, enum tuner tuner)
{
	if (tuner == TUNER_PASSIVE)
		return !isnan(s->pressure_pa) ? s->pressure_pa
					      : hav_scenario_pressure_for(s, s->drill.f_op_hz);
	return tuner == TUNER_STIFF ? s->twin.actuator.off : 0.0;
}

int cmd_run(int argc, char **argv)
{
	struct run_args a = { .tuner_s = "passive", .duration = NAN, .fs = NAN, .pressure = NAN,
			      .perturb = NAN, .drift = 0.0, .seed = -1 };
	char err[ERRLEN];
	int prc = run_parse(argc, argv, &a, err);
	if (prc != 0)
		return prc > 0 ? HAV_EXIT_OK : sim_bad(err);
	enum tuner tuner;
	if (sim_parse_tuner(a.tuner_s, &tuner) != 0) {
		snprintf(err, ERRLEN, "--tuner: \"%s\" is not off, passive, stiff, adaptive, oracle, "
				      "planned or planned-wh",
			 a.tuner_s);
		return sim_bad(err);
	}
	hav_scenario s;
	struct truth tr;
	if (run_scenario(&a, argv[0], &s, &tr, err) != 0)
		return sim_bad(err);
	double p_set = run_pressure(&s, tuner);
	int rc = HAV_EXIT_FAIL;
	struct sim_plan plan = { 0 };
	if (tuner == TUNER_PLANNED || tuner == TUNER_PLANNED_WH) {
		/* planned on the oracle's run, as in score */
		struct sim_result ref = { 0 };
		int bad = sim_simulate(&s, &tr, TUNER_ORACLE, 0.0, 0.0, SCORE_FROM_S, &ref, NULL,
				       NULL) != 0 ||
			  sim_plan_make(&tr, &ref, tuner == TUNER_PLANNED ? SIM_PLAN_PEAK
									  : SIM_PLAN_ENERGY,
					&plan) != 0;
		free(ref.b);
		if (bad) {
			fprintf(stderr, "havsim: run: planning failed (out of memory?)\n");
			return HAV_EXIT_FAIL;
		}
		tr.plan = &plan;
	}
	char fop_path[1100];
	snprintf(fop_path, sizeof fop_path, "%s.fop.csv", a.out);
	size_t blk = (size_t)fmax(1.0, round(s.fs_hz * BLOCK_S));
	struct run_out ro = { .frames = malloc(HAV_CH_COUNT * blk * sizeof(float)), .out = a.out,
			      .keep = a.plot != NULL };
	hav_series_init(&ro.plot, 4);
	struct sim_result res = { 0 };
	if (run_open(&ro, &s, fop_path) != 0)
		goto done;
	if (sim_simulate(&s, &tr, tuner, p_set, 0.0, SCORE_FROM_S, &res, run_hook, &ro) != 0) {
		fprintf(stderr, "havsim: run: simulation failed (out of memory?)\n");
		goto done;
	}
	if (run_close(&ro, fop_path) != 0)
		goto done;
	if (a.plot && (rc = run_plot(&a, &ro, &res)) != HAV_EXIT_OK)
		goto done;
	run_report(&a, &s, tuner, p_set, fop_path, &res);
	rc = fflush(stdout) == 0 ? HAV_EXIT_OK : HAV_EXIT_FAIL;
done:
	/* on a failure already reported: the close only releases (its error adds nothing) */
	if (ro.w && hav_recording_writer_close(ro.w) != 0)
		rc = HAV_EXIT_FAIL;
	if (ro.fop && fclose(ro.fop) != 0)
		rc = HAV_EXIT_FAIL;
	free(ro.frames);
	hav_series_free(&ro.plot);
	free(res.b);
	sim_plan_free(&plan);
	return rc;
}
