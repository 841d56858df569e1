// SPDX-License-Identifier: MIT
// havsim score: the standard tuner scenarios x tuners.
#include "havsim.h"

static const char *usage_score =
	"havsim score: the standard tuner scenarios x tuners {off, passive, adaptive, oracle}.\n"
	"  --json                 {\"scenarios\": {NAME: {TUNER: {penalty_db_mean,\n"
	"                         penalty_db_p95, settle_3db_s, settle_1db_s, ahw,\n"
	"                         valve_actions_per_min, ripple_pa, t_pass_max_db, ...}}}}\n"
	"  --scenarios LIST       a comma-separated subset [all]\n"
	"  --fs HZ                sample rate [10000; the whole score takes ~4 s on one core]\n"
	"  --perturb X            true-vs-nominal spread of the twin (seeded) [0.2]\n"
	"  --seed N               seed of the drill, the twin and the perturbation [each\n"
	"                         scenario's own]\n"
	"  --noise-seed N         seed of the drill's jitter and the twin's noise alone: the same\n"
	"                         true plant (drawn from --seed) under another draw [--seed]\n"
	"  --duration-scale X     scale every duration (0.1..10) [1]\n"
	"  --detune X|auto        the adaptive tuner's target f_I / f_op, 0.8..1.1, or auto: the\n"
	"                         least |T(f_op)| (f_I ~0.76-0.91 f_op) [auto]\n"
	"  --valve-band X         the adaptive tuner's dead band: the command moves when the map\n"
	"                         puts it more than X (log frequency, 0..0.2) off target [0.015]\n"
	"  --valve-hold S         after a move, a further one the same way waits S s (0..10) unless\n"
	"                         1.75 bands off or while f_op manoeuvres [1]\n"
	"  --tuner-span S         score the adaptive tuner as havd runs it: through havd's\n"
	"                         pipeline, once per span of S s (0.01..1; havd's span_s is 0.1);\n"
	"                         0: once per 10-ms block, its own tracker and estimator [0]\n"
	"  --warm                 score the adaptive tuner on a warm start: it first runs each\n"
	"                         scenario once, unscored, on the same plant under another draw\n"
	"                         of the jitter and noise, and the scored run starts from the\n"
	"                         state it left (havd saves it at a detach and loads it at the\n"
	"                         next attach); sweep-25-60's absorbers are designed anew: cold\n"
	"Runs (seconds at the scale 1): steady 20 (true stiffness drifting +-7 % over the run),\n"
	"step 30, wander-slow 30 (one period), wander-fast 20, startup 25, sweep-25-60 8 x 6\n"
	"(one absorber from `havsim design` per drill frequency, its target in the middle of the\n"
	"tuning branch). 10 ms blocks. Every tuner starts switched off; startup is scored from\n"
	"0.2 s, the others (drill running from t = 0) from 1 s of every run or segment, after the\n"
	"switch-on that startup scores.\n"
	"penalty: 20 log10 |T(f_op)| of the true plant at the actual pressure (the twin's own\n"
	"coefficients) minus the same at the oracle's set-point (the true plant's least |T| at the\n"
	"true smoothed f_op, or the stiff state where that transmits less), per block, mean and\n"
	"95th percentile;\n"
	"settle_*: after the start, each step and each segment, the longest time until the\n"
	"penalty stays below 3 / 1 dB; ahw: Wh-weighted r.m.s. of the handle's working axis\n"
	"(true acceleration), m/s^2; valve_actions_per_min: blocks whose command changed by more\n"
	"than 0.5 Pa (valve_actions_per_min_ss: over the second half of each run); ripple_pa:\n"
	"r.m.s. of the command about its median over the centred 1 s (a command that moves one\n"
	"way only within the second, e.g. a held command's whole moves after a drift, has none;\n"
	"one that goes back and forth has), ripple_line_pa: about the line fitted over it (the\n"
	"figure before the dead band: it counts the whole moves too), both over the second half\n"
	"of each run where the centred second lies wholly in it; during the drill's start-up\n"
	"ramp and collaring (where\n"
	"it passes f_MT): t_pass_max_db, the largest |T(f_op)| in dB (rigid handle: 0 dB),\n"
	"t_pass_floor_db, the largest there of the least |T(f_op)| any pressure of the tuning branch\n"
	"or the switch-off state gives (no tuner can stay below it: every compliant mount has\n"
	"|T| > 1 below its f_MT), and pass_ahw_ratio, the\n"
	"largest Wh-weighted handle / body r.m.s. over 0.5 s windows (rigid handle: 1); with the\n"
	"oracle, pass_ahw_floor: the same for the best of 16 fixed pressures (0 Pa to the\n"
	"switch-off state) chosen anew in every 10 ms block, transients ignored.\n"
	"startup also scores stiff (the switch-off state held) and the lag-aware oracle, which\n"
	"knows the actuator's lag too and plans the run's commands by dynamic programming over\n"
	"the effective pressure: planned, the least peak quasi-static |T(f_op)| while passing\n"
	"f_MT (t_pass_lag_floor_db: that floor through the lag; t_pass_plan_db: the plan's own),\n"
	"then the least handle energy; planned-wh, the least handle energy.\n"
	"adaptive only: octave_locks (blocks with its f_op at 2, 3, 1/2 or 1/3 x the truth),\n"
	"f_op_gross_errors (off by > 30 %), hold_frac, off_frac, fault_frac (shares of running\n"
	"blocks).\n";

/* ---- score ------------------------------------------------------------------------------ */

/* --noise-seed: the drill's and the twin's noise seed apart from the plant's draw (-1: none) */
static long noise_seed = -1;
/* --warm: the adaptive tuner scored from the state an earlier session of it left */
static int warm;

/* The standard scenarios and how the score runs them (see usage_score). */
static const struct {
	const char *name;
	double duration_s; /* score duration, s */
	double drift;      /* stiffness drift amplitude during the run */
	double score_from_s; /* scored from, s (sweep: within each segment) */
} score_set[] = {
	{ "steady", 20.0, 0.07, SCORE_STEADY_FROM_S },
	{ "step", 30.0, 0.0, SCORE_STEADY_FROM_S },
	{ "wander-slow", 30.0, 0.0, SCORE_STEADY_FROM_S },
	{ "wander-fast", 20.0, 0.0, SCORE_STEADY_FROM_S },
	{ "startup", 25.0, 0.0, SCORE_FROM_S },
	{ "sweep-25-60", 48.0, 0.0, SCORE_STEADY_FROM_S },
};
#define SCORE_N (sizeof score_set / sizeof score_set[0])

/* sweep-25-60: one designed absorber per drill frequency (the scenario's steps), each a
 * steady segment of its own; designed with the target in the middle of the tuning branch */
static int score_sweep(const hav_scenario *s0, enum tuner tuner, double perturb,
		       struct metrics *m, char *err)
{
	int nseg = s0->drill.n_steps > 0 ? s0->drill.n_steps : 1;
	double seg = s0->duration_s / nseg;
	struct sim_result res = { 0 };
	double ev[HAV_DRILL_MAX_STEPS];
	size_t ntab;
	const hav_fluid *tab = hav_fluid_table(&ntab);
	const hav_fluid *fl[3] = { hav_fluid_find("water"), hav_fluid_find("water-mix"),
				   hav_fluid_find("spirits") };
	(void)tab;
	(void)ntab;
	double ratio = sqrt(s0->twin.actuator.soft_ratio);
	struct design_lim lim = { 100e3, 300e3, 0.040, 0.090, 0.005, 0.010, 0.060, 0.5e-3 };
	for (int k = 0; k < nseg; k++) {
		double f = s0->drill.f_op_hz * (s0->drill.n_steps ? s0->drill.steps[k].ratio : 1.0);
		struct cand best;
		long nc = 0, nf = 0;
		if (!sim_design_search(&s0->twin.plant, f, ratio, &lim, fl, 3, &best, &nc, &nf)) {
			snprintf(err, ERRLEN, "sweep-25-60: no absorber design for %g Hz", f);
			free(res.b);
			return -1;
		}
		hav_scenario s = *s0;
		s.twin.plant = best.p;
		s.drill.f_op_hz = f;
		s.drill.n_steps = 0;
		s.duration_s = seg;
		s.perturb = perturb;
		s.seed = s0->seed + (uint64_t)k;
		s.drill.seed = s.seed;
		s.twin.seed = s.seed;
		if (noise_seed >= 0)
			s.drill.seed = s.twin.seed = (uint64_t)noise_seed + (uint64_t)k;
		s.pressure_pa = NAN;
		struct truth tr;
		if (sim_truth_make(&s, &tr, 0.0, 0.0) != 0) {
			snprintf(err, ERRLEN, "sweep-25-60: cannot perturb the design for %g Hz", f);
			free(res.b);
			return -1;
		}
		double p_set = tuner == TUNER_PASSIVE ? sim_passive_pressure(&s, &tr) : 0.0;
		ev[k] = k * seg;
		if (sim_simulate(&s, &tr, tuner, p_set, k * seg, SCORE_STEADY_FROM_S, &res, NULL, NULL) !=
		    0) {
			snprintf(err, ERRLEN, "sweep-25-60: simulation failed");
			free(res.b);
			return -1;
		}
	}
	sim_metrics_compute(&res, ev, nseg, m);
	free(res.b);
	return 0;
}

/*
 * What the hand could see at best while the drill passes f_MT: the same drill through the
 * true twin held at each of a grid of fixed pressures (the tuning branch and the stiffening
 * one up to the switch-off state; the body's motion is the same drill in every run). In every
 * 10 ms block the least Wh-weighted handle energy of any of them is kept (an ideal switch
 * between states per block, transients ignored); *floor is the largest 0.5 s window ratio of
 * that envelope to the body's. 0 or -1.
 */
static int pass_floor(const hav_scenario *s, const struct truth *tr, const struct sim_result *ref,
		      double score_from_s, double *floor)
{
	const hav_actuator_params *a = &tr->tp.actuator;
	enum { NP = 16 };
	struct sim_result env = { 0 };
	env.b = malloc(ref->n * sizeof *env.b);
	if (!env.b)
		return -1;
	memcpy(env.b, ref->b, ref->n * sizeof *env.b);
	env.n = ref->n;
	for (size_t i = 0; i < env.n; i++)
		env.b[i].wh_h = INFINITY;
	for (int j = 0; j < NP; j++) {
		/* 0..knee in 8 steps, then geometric up to the switch-off pressure */
		double pa = j < 8 ? a->knee * j / 7.0
				  : a->knee * pow(a->off / a->knee, (double)(j - 7) / (NP - 8));
		struct sim_result r = { 0 };
		if (sim_simulate(s, tr, TUNER_PASSIVE, pa, 0.0, score_from_s, &r, NULL, NULL) != 0) {
			free(r.b);
			free(env.b);
			return -1;
		}
		for (size_t i = 0; i < r.n && i < env.n; i++)
			if (r.b[i].wh_h < env.b[i].wh_h)
				env.b[i].wh_h = r.b[i].wh_h;
		free(r.b);
	}
	*floor = NAN;
	for (size_t i = 0; i + 50 <= env.n; i++) {
		double q = sim_pass_window(&env, i);
		if (isfinite(q) && !(q <= *floor))
			*floor = q;
	}
	free(env.b);
	return 0;
}

static int score_one(const char *argv0, int si, enum tuner tuner, double fs, double perturb,
		     double dscale, long seed, struct metrics *m, char *err)
{
	hav_scenario s;
	if (sim_load_scenario(score_set[si].name, argv0, &s, err) != 0)
		return -1;
	s.duration_s = score_set[si].duration_s * dscale;
	s.perturb = perturb;
	s.pressure_pa = NAN;
	hav_scenario_set_rate(&s, fs, seed >= 0 ? (uint64_t)seed : s.seed);
	if (noise_seed >= 0) { /* hav_scenario_set_rate's derivation, from the noise seed */
		s.drill.seed = (uint64_t)noise_seed;
		s.twin.seed = (uint64_t)noise_seed ^ 0x5e45u;
	}
	if (!strcmp(score_set[si].name, "sweep-25-60"))
		return score_sweep(&s, tuner, perturb, m, err);
	struct truth tr;
	if (sim_truth_make(&s, &tr, score_set[si].drift, s.duration_s) != 0) {
		snprintf(err, ERRLEN, "%s: cannot perturb the twin", score_set[si].name);
		return -1;
	}
	double p_set = tuner == TUNER_PASSIVE ? sim_passive_pressure(&s, &tr)
		       : tuner == TUNER_STIFF ? tr.tp.actuator.off
					      : 0.0;
	struct sim_result res = { 0 };
	struct sim_plan plan = { 0 };
	int planned = tuner == TUNER_PLANNED || tuner == TUNER_PLANNED_WH;
	if (planned) {
		/* planned on the oracle's run (its port velocities for the damping) */
		int bad = sim_simulate(&s, &tr, TUNER_ORACLE, 0.0, 0.0, score_set[si].score_from_s,
				       &res, NULL, NULL) != 0 ||
			  sim_plan_make(&tr, &res, tuner == TUNER_PLANNED ? SIM_PLAN_PEAK : SIM_PLAN_ENERGY,
					&plan) != 0;
		free(res.b);
		res = (struct sim_result){ 0 };
		if (bad) {
			snprintf(err, ERRLEN, "%s: planning failed", score_set[si].name);
			return -1;
		}
		tr.plan = &plan;
	}
	struct sim_tuner_state ts = { .have = 0 };
	if (warm && tuner == TUNER_ADAPTIVE) {
		/* the earlier session: the same scenario and plant under another draw of the drill's
		 * jitter and the twin's noise, unscored; the scored run starts from its state */
		hav_scenario w = s;
		w.drill.seed ^= 0x3c3c3c3cu;
		w.twin.seed ^= 0x3c3c3c3cu;
		tr.state = &ts;
		int wrc = sim_simulate(&w, &tr, tuner, p_set, 0.0, score_set[si].score_from_s, &res,
				       NULL, NULL);
		free(res.b);
		res = (struct sim_result){ 0 };
		if (wrc != 0 || !ts.have) {
			snprintf(err, ERRLEN, "%s: the warm-up session failed", score_set[si].name);
			return -1;
		}
	}
	int simrc = sim_simulate(&s, &tr, tuner, p_set, 0.0, score_set[si].score_from_s, &res,
				 NULL, NULL);
	tr.state = NULL;
	double lag_floor = plan.floor_db, plan_db = plan.plan_db;
	sim_plan_free(&plan);
	tr.plan = NULL;
	if (simrc != 0) {
		free(res.b);
		snprintf(err, ERRLEN, "%s: simulation failed", score_set[si].name);
		return -1;
	}
	/* settling after the steps when there are any, else after the start (the switch-on) */
	double ev[1 + HAV_DRILL_MAX_STEPS] = { 0.0 };
	int nev = 0;
	for (int k = 0; k < s.drill.n_steps; k++)
		if (s.drill.steps[k].t_s > 0.0 && s.drill.steps[k].t_s < s.duration_s)
			ev[nev++] = s.drill.steps[k].t_s;
	if (nev == 0)
		ev[nev++] = 0.0;
	sim_metrics_compute(&res, ev, nev, m);
	if (planned) {
		m->lag_floor_db = lag_floor;
		m->plan_db = plan_db;
	}
	/* the floor depends on the scenario only: once, with the oracle */
	if (tuner == TUNER_ORACLE && isfinite(m->pass_ratio) &&
	    pass_floor(&s, &tr, &res, score_set[si].score_from_s, &m->pass_floor) != 0) {
		free(res.b);
		snprintf(err, ERRLEN, "%s: simulation failed", score_set[si].name);
		return -1;
	}
	free(res.b);
	return 0;
}

int cmd_score(int argc, char **argv)
{
	double fs = 10000.0, perturb = 0.2, dscale = 1.0;
	long seed = -1;
	const char *only = NULL;
	int json = 0;
	char err[ERRLEN];
	static const struct option opts[] = {
		SIM_HELP_LONGOPTS, SIM_COMMON_LONGOPTS, SIM_LONGOPT("scenarios", OPT_SCENARIOS),
		SIM_LONGOPT("fs", OPT_FS), SIM_LONGOPT("duration-scale", OPT_DURATION_SCALE),
		SIM_LONGOPT("noise-seed", OPT_NOISE_SEED), { "warm", no_argument, NULL, OPT_WARM },
		{ 0 },
	};
	const char *v;
	for (int c; (c = sim_getopt(argc, argv, opts, "score", &v, err)) != -1;) {
		int r = sim_common_opt(c, v, &seed, &perturb, err);
		if (r < 0 || c == '?')
			return sim_bad(err);
		if (r > 0)
			continue;
		if (c == 'h') {
			fputs(usage_score, stdout);
			return HAV_EXIT_OK;
		} else if (c == OPT_JSON) {
			json = 1;
		} else if (c == OPT_SCENARIOS) {
			only = v;
		} else if (c == OPT_FS) {
			if (hav_cli_double(v, "--fs", 2000.0, 50000.0, &fs, err, ERRLEN))
				return sim_bad(err);
		} else if (c == OPT_WARM) {
			warm = 1;
		} else if (c == OPT_NOISE_SEED) {
			if (hav_cli_long(v, "--noise-seed", 0, 0x7fffffffL, &noise_seed, err, ERRLEN))
				return sim_bad(err);
		} else if (c == OPT_DURATION_SCALE) {
			if (hav_cli_double(v, "--duration-scale", 0.1, 10.0, &dscale, err, ERRLEN))
				return sim_bad(err);
		}
	}
	int want[SCORE_N];
	for (size_t k = 0; k < SCORE_N; k++)
		want[k] = only == NULL;
	if (only) {
		char buf[256];
		snprintf(buf, sizeof buf, "%s", only);
		for (char *sv = NULL, *tok = strtok_r(buf, ",", &sv); tok;
		     tok = strtok_r(NULL, ",", &sv)) {
			size_t k = 0;
			while (k < SCORE_N && strcmp(score_set[k].name, tok))
				k++;
			if (k == SCORE_N) {
				snprintf(err, ERRLEN, "--scenarios: \"%s\" is not a standard scenario "
						      "(steady, step, wander-slow, wander-fast, "
						      "startup, sweep-25-60)", tok);
				return sim_bad(err);
			}
			want[k] = 1;
		}
	}
	static const enum tuner order[] = { TUNER_OFF, TUNER_PASSIVE, TUNER_ADAPTIVE,
					    TUNER_ORACLE };
	hav_json j;
	if (json) {
		hav_json_init(&j, stdout);
		hav_json_obj(&j, NULL);
		hav_json_num(&j, "fs_hz", fs);
		hav_json_num(&j, "perturb", perturb);
		hav_json_num(&j, "duration_scale", dscale);
		hav_json_num(&j, "detune", sim_detune);
		if (sim_valve_band >= 0.0)
			hav_json_num(&j, "valve_band", sim_valve_band);
		if (sim_valve_hold >= 0.0)
			hav_json_num(&j, "valve_hold", sim_valve_hold);
		if (sim_tuner_span > 0.0)
			hav_json_num(&j, "tuner_span", sim_tuner_span);
		if (warm)
			hav_json_int(&j, "warm", 1);
		if (seed >= 0)
			hav_json_int(&j, "seed", seed);
		if (noise_seed >= 0)
			hav_json_int(&j, "noise_seed", noise_seed);
		hav_json_obj(&j, "scenarios");
	} else {
		printf("%-12s %-9s %9s %9s %8s %8s %8s %8s %8s %9s %6s\n", "scenario", "tuner",
		       "pen_mean", "pen_p95", "set3_s", "set1_s", "ahw", "valve/m", "ripple",
		       "Tpass_dB", "pass");
	}
	for (size_t k = 0; k < SCORE_N; k++) {
		if (!want[k])
			continue;
		if (json)
			hav_json_obj(&j, score_set[k].name);
		/* where the drill passes f_MT also the stiff state and the lag-aware oracle */
		int pass = !strcmp(score_set[k].name, "startup");
		static const enum tuner extra[] = { TUNER_STIFF, TUNER_PLANNED, TUNER_PLANNED_WH };
		const size_t no = sizeof order / sizeof order[0];
		size_t nq = no + (pass ? sizeof extra / sizeof extra[0] : 0);
		for (size_t q = 0; q < nq; q++) {
			enum tuner tq = q < no ? order[q] : extra[q - no];
			struct metrics m;
			if (score_one(argv[0], (int)k, tq, fs, perturb, dscale, seed, &m, err) != 0) {
				fprintf(stderr, "havsim: score: %s\n", err);
				return HAV_EXIT_FAIL;
			}
			if (json)
				sim_metrics_json(&j, sim_tuner_name[tq], &m, tq == TUNER_ADAPTIVE);
			else
				printf("%-12s %-9s %9.3f %9.3f %8.3f %8.3f %8.3f %8.1f %8.2f %9.2f "
				       "%6.3f\n", score_set[k].name, sim_tuner_name[tq], m.pen_mean,
				       m.pen_p95, m.settle3, m.settle1, m.ahw, m.vapm, m.ripple,
				       m.t_pass_max_db, m.pass_ratio);
			fflush(stdout); /* row by row; a write error shows in the exit code below */
		}
		if (json)
			hav_json_end(&j);
	}
	if (json) {
		hav_json_end(&j);
		hav_json_end(&j);
	}
	return fflush(stdout) == 0 && !ferror(stdout) ? HAV_EXIT_OK : HAV_EXIT_FAIL;
}

