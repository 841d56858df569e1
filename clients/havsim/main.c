// SPDX-License-Identifier: MIT
// havsim: sweep and design liquid-inertia absorbers, and run the drill + absorber twin.
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "actuator.h"
#include "cli.h"
#include "drill.h"
#include "json.h"
#include "plot.h"
#include "plant.h"
#include "recording.h"
#include "scenario.h"
#include "series.h"
#include "tracker.h"
#include "tuner.h"
#include "twin.h"
#include "wh_filter.h"
#include "xfer.h"

#define ERRLEN 320

static const char *usage_main =
	"usage: havsim sweep  [--json] [plant options] [--f-min HZ] [--f-max HZ] [--step HZ]\n"
	"                     [--amplitude M]\n"
	"       havsim design [--json] --target-hz F [constraints] [plant options]\n"
	"       havsim run    --scenario NAME|FILE --out FILE\n"
	"                     [--tuner off|passive|stiff|adaptive|oracle] [--seed N]\n"
	"                     [--duration S] [--fs HZ] [--pressure PA] [--perturb X] [--drift X]\n"
	"                     [--detune X] [--json]\n"
	"       havsim score  [--json] [--scenarios LIST] [--fs HZ] [--perturb X] [--seed N]\n"
	"                     [--duration-scale X] [--detune X]\n"
	"       havsim COMMAND --help\n"
	"\n"
	"Simulates the diaphragm-type liquid-inertia vibration absorber handle of Strydom's thesis\n"
	"(ch. 4, eq. 4.12-4.13) and the percussive drill that drives it. Exit 0 on success, 2 on a\n"
	"bad parameter (one-line reason), 1 on other failure.\n";

static const char *usage_plant =
	"plant options (SI units; defaults are the thesis design of section 4.5-4.7):\n"
	"  --type A|B               A: port on the base (eq. 4.1), B: on the handle (eq. 4.2) [B]\n"
	"  --port-diameter M        port diameter Dp [0.020]\n"
	"  --housing-diameter M     housing inner diameter D1, > Dp [0.090]\n"
	"  --port-length M          port length L [0.030]\n"
	"  --fluid NAME             water, water-mix, spirits, ccl4, gasoline, mercury [water]\n"
	"  --density KG_M3          fluid density [1000]\n"
	"  --viscosity PA_S         fluid dynamic viscosity [0.001]\n"
	"  --stiffness N_M|ring     element stiffness, or \"ring\" = plate-theory rubber ring\n"
	"                           (appendix I) + --diaphragm-stiffness [128000]\n"
	"  --diaphragm-stiffness N_M  added to the ring model [0]\n"
	"  --stiffness-slope N_M_HZ  rise of k with frequency (thesis fig. 5.10: ~750) [0]\n"
	"  --stiffness-ref HZ       frequency at which --stiffness applies [30]\n"
	"  --handle-mass KG         handle assembly [1.689]\n"
	"  --hand-mass KG           hand-arm apparent mass [1.311, so m1 = 3 kg]\n"
	"  --c1 N_S_M --c3 N_S_M    give Ceq1 and Ceq3; without them the damping is modelled\n"
	"                           (beta k/w + port losses, appendix J) [modelled]\n"
	"  --beta X                 structural loss factor of the rubber [0.2]\n"
	"  --pressure PA            air pressure above the diaphragm (nominal actuator map) [0]\n";

static const char *usage_sweep =
	"havsim sweep: transmissibility T = X1/X3 of a plant (thesis eq. 4.7) over frequency.\n"
	"  --json          one JSON object: f_i_hz, f_mt_hz, t_min, f_t_min_hz, m2_kg, meq1_kg,\n"
	"                  meq3_kg, area_ratio, damping (\"given\"|\"modelled\"), points [{f_hz,\n"
	"                  mag, phase_deg}], ...\n"
	"  --f-min HZ      first frequency [5]\n"
	"  --f-max HZ      last frequency [100]\n"
	"  --step HZ       frequency step [0.5]\n"
	"  --amplitude M   base displacement amplitude for the modelled damping [0.0005]\n"
	"  --plot OUT.svg|png  draw |T| and its phase with f_I and f_MT marked\n";

static const char *usage_design =
	"havsim design: propose port diameter, port length, housing diameter and fluid whose\n"
	"undamped f_I is the target and whose |T| there is smallest (thesis section 4.5).\n"
	"  --target-hz F              target operating frequency (required)\n"
	"  --k-min N_M --k-max N_M    element stiffness range [100000, 300000]\n"
	"  --max-housing-diameter M   envelope [0.090]\n"
	"  --min-housing-diameter M   [0.040]\n"
	"  --min-port-diameter M      [0.005]\n"
	"  --min-port-length M --max-port-length M  [0.010, 0.060]\n"
	"  --fluids LIST              candidate fluids, comma separated, or \"all\"\n"
	"                             [water,water-mix,spirits]\n"
	"  --amplitude M              base displacement amplitude for the damping [0.0005]\n"
	"  --json                     one JSON object\n"
	"  and the plant options below for the fixed parts (--type, --handle-mass, --hand-mass,\n"
	"  --beta, --pressure, --c1/--c3); geometry, fluid and stiffness are searched.\n"
	"Candidates with target >= 1.3 f_MT (start-up margin) are preferred.\n";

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
	"  --duration-scale X     scale every duration (0.1..10) [1]\n"
	"  --detune X|auto        the adaptive tuner's target f_I / f_op, 0.8..1.1, or auto: the\n"
	"                         least |T(f_op)| (f_I ~0.76-0.91 f_op) [auto]\n"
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
	"than 0.5 Pa; ripple_pa: r.m.s. of the command about the line fitted over the centred 1 s,\n"
	"over the second half of each run; during the drill's start-up ramp and collaring (where\n"
	"it passes f_MT): t_pass_max_db, the largest |T(f_op)| in dB (rigid handle: 0 dB),\n"
	"t_pass_floor_db, the largest there of the least |T(f_op)| any pressure of the tuning branch\n"
	"or the switch-off state gives (no tuner can stay below it: every compliant mount has\n"
	"|T| > 1 below its f_MT), and pass_ahw_ratio, the\n"
	"largest Wh-weighted handle / body r.m.s. over 0.5 s windows (rigid handle: 1); with the\n"
	"oracle, pass_ahw_floor: the same for the best of 16 fixed pressures (0 Pa to the\n"
	"switch-off state) chosen anew in every 10 ms block, transients ignored.\n"
	"adaptive only: octave_locks (blocks with its f_op at 2, 3, 1/2 or 1/3 x the truth),\n"
	"f_op_gross_errors (off by > 30 %), hold_frac, off_frac, fault_frac (shares of running\n"
	"blocks).\n";

static int bad(const char *msg)
{
	fprintf(stderr, "havsim: %s\n", msg);
	return HAV_EXIT_USAGE;
}

/* "--opt value" or "--opt=value" */
static const char *optval(int argc, char **argv, int *i, const char *name)
{
	size_t n = strlen(name);
	if (strncmp(argv[*i], name, n) != 0)
		return NULL;
	if (argv[*i][n] == '=')
		return argv[*i] + n + 1;
	if (argv[*i][n] != '\0')
		return NULL;
	if (*i + 1 >= argc)
		return "";
	return argv[++*i];
}

static int positive(const char *v, const char *what, double *out, char *err)
{
	int rc = hav_cli_double(v, what, -INFINITY, INFINITY, out, err, ERRLEN);
	if (rc)
		return rc;
	if (!(*out > 0.0)) {
		snprintf(err, ERRLEN, "%s: %s must be > 0", what, v);
		return -EINVAL;
	}
	return 0;
}

static int nonneg(const char *v, const char *what, double *out, char *err)
{
	int rc = hav_cli_double(v, what, -INFINITY, INFINITY, out, err, ERRLEN);
	if (rc)
		return rc;
	if (!(*out >= 0.0)) {
		snprintf(err, ERRLEN, "%s: %s must be >= 0", what, v);
		return -EINVAL;
	}
	return 0;
}

/* --detune: the adaptive tuner's target f_I / f_op, 0 = auto (an option of run and score) */
static double opt_detune = 0.0;

/* The options `run` and `score` share: --seed N, --perturb X, --detune X (the adaptive
 * tuner's, a global). 1 when argv[*i] was one (consumed), 0 when not, -1 with err. */
static int sim_opt(int argc, char **argv, int *i, long *seed, double *perturb, char *err)
{
	const char *v;
	if ((v = optval(argc, argv, i, "--seed")))
		return hav_cli_long(v, "--seed", 0, 0x7fffffffL, seed, err, ERRLEN) ? -1 : 1;
	if ((v = optval(argc, argv, i, "--perturb")))
		return hav_cli_double(v, "--perturb", 0.0, 0.5, perturb, err, ERRLEN) ? -1 : 1;
	if ((v = optval(argc, argv, i, "--detune"))) {
		if (!strcmp(v, "auto")) {
			opt_detune = 0.0;
			return 1;
		}
		return hav_cli_double(v, "--detune", 0.8, 1.1, &opt_detune, err, ERRLEN) ? -1 : 1;
	}
	return 0;
}

/* 1 = consumed, 0 = not a plant option, -1 = bad value (err set) */
static int plant_opt(int argc, char **argv, int *i, hav_plant_params *p, double *pressure,
		     char *err)
{
	const char *v;
	struct {
		const char *name;
		double *dst;
		int pos;
	} nums[] = {
		{ "--port-diameter", &p->port_diameter, 1 },
		{ "--housing-diameter", &p->housing_diameter, 1 },
		{ "--port-length", &p->port_length, 1 },
		{ "--density", &p->density, 1 },
		{ "--viscosity", &p->viscosity, 1 },
		{ "--handle-mass", &p->handle_mass, 1 },
		{ "--hand-mass", &p->hand_mass, 0 },
		{ "--diaphragm-stiffness", &p->diaphragm_stiffness, 0 },
		{ "--stiffness-slope", &p->stiffness_slope, 0 },
		{ "--stiffness-ref", &p->stiffness_ref_hz, 1 },
		{ "--c1", &p->c1, 1 },
		{ "--c3", &p->c3, 1 },
		{ "--beta", &p->beta, 0 },
		{ "--pressure", pressure, 0 },
	};
	for (size_t k = 0; k < sizeof nums / sizeof nums[0]; k++) {
		int j = *i;
		if ((v = optval(argc, argv, &j, nums[k].name))) {
			*i = j;
			int rc = nums[k].pos ? positive(v, nums[k].name, nums[k].dst, err)
					     : nonneg(v, nums[k].name, nums[k].dst, err);
			return rc ? -1 : 1;
		}
	}
	int j = *i;
	if ((v = optval(argc, argv, &j, "--stiffness"))) {
		*i = j;
		if (!strcmp(v, "ring")) {
			p->stiffness = 0.0;
			return 1;
		}
		return positive(v, "--stiffness", &p->stiffness, err) ? -1 : 1;
	}
	j = *i;
	if ((v = optval(argc, argv, &j, "--type"))) {
		*i = j;
		if (!strcasecmp(v, "A"))
			p->type = HAV_PLANT_TYPE_A;
		else if (!strcasecmp(v, "B"))
			p->type = HAV_PLANT_TYPE_B;
		else {
			snprintf(err, ERRLEN, "--type: \"%s\" is not A or B", v);
			return -1;
		}
		return 1;
	}
	j = *i;
	if ((v = optval(argc, argv, &j, "--fluid"))) {
		*i = j;
		const hav_fluid *f = hav_fluid_find(v);
		if (!f) {
			snprintf(err, ERRLEN, "--fluid: unknown fluid \"%s\" (water, water-mix, "
					      "spirits, ccl4, gasoline, mercury)", v);
			return -1;
		}
		p->density = f->density;
		p->viscosity = f->viscosity;
		return 1;
	}
	return 0;
}

static int plant_finish(hav_plant_params *p, char *err)
{
	if ((p->c1 > 0.0) != (p->c3 > 0.0)) {
		snprintf(err, ERRLEN, "--c1/--c3: give both (damping given) or neither (modelled)");
		return -EINVAL;
	}
	char why[200];
	if (hav_plant_params_check(p, why, sizeof why) != 0) {
		snprintf(err, ERRLEN, "plant: %s", why);
		return -EINVAL;
	}
	double k = hav_plant_stiffness(p);
	if (!(isfinite(k) && k > 0.0)) {
		snprintf(err, ERRLEN, "--stiffness: the ring model gives no positive stiffness");
		return -EINVAL;
	}
	return 0;
}

static int is_help(const char *a) { return !strcmp(a, "--help") || !strcmp(a, "-h"); }

/* ---- sweep ------------------------------------------------------------------------------ */

static int cmd_sweep(int argc, char **argv)
{
	hav_plant_params p;
	hav_plant_params_default(&p);
	double pressure = 0.0, fmin = 5.0, fmax = 100.0, step = 0.5, amp = 0.5e-3;
	int json = 0;
	const char *plot = NULL;
	char err[ERRLEN];
	for (int i = 2; i < argc; i++) {
		const char *v;
		int r = plant_opt(argc, argv, &i, &p, &pressure, err);
		if (r < 0)
			return bad(err);
		if (r > 0)
			continue;
		if (is_help(argv[i])) {
			printf("%s\n%s", usage_sweep, usage_plant);
			return HAV_EXIT_OK;
		} else if (!strcmp(argv[i], "--json")) {
			json = 1;
		} else if ((v = optval(argc, argv, &i, "--f-min"))) {
			if (positive(v, "--f-min", &fmin, err))
				return bad(err);
		} else if ((v = optval(argc, argv, &i, "--f-max"))) {
			if (positive(v, "--f-max", &fmax, err))
				return bad(err);
		} else if ((v = optval(argc, argv, &i, "--step"))) {
			if (positive(v, "--step", &step, err))
				return bad(err);
		} else if ((v = optval(argc, argv, &i, "--amplitude"))) {
			if (nonneg(v, "--amplitude", &amp, err))
				return bad(err);
		} else if ((v = optval(argc, argv, &i, "--plot"))) {
			if (hav_plot_check_path(v, err, ERRLEN) < 0)
				return bad(err);
			plot = v;
		} else {
			snprintf(err, ERRLEN, "sweep: unknown option \"%s\" (see havsim sweep --help)",
				 argv[i]);
			return bad(err);
		}
	}
	if (plant_finish(&p, err))
		return bad(err);
	if (!(fmax > fmin))
		return bad("--f-max: must be above --f-min");
	if ((fmax - fmin) / step > 1e6)
		return bad("--step: too many points (at most 1e6)");
	hav_actuator_params act;
	hav_actuator_params_default(&act);
	double ratio = hav_actuator_ratio(&act, pressure);
	hav_plant_masses m;
	hav_plant_masses_get(&p, &m);
	int given = hav_plant_damping_given(&p);
	double fi = hav_plant_f_i_model(&p, ratio), fmt = hav_plant_f_mt_model(&p, ratio);
	double k = hav_plant_stiffness_at(&p, fi) * ratio;
	double tmin, ftmin;
	/* per-frequency coefficients: modelled damping and k(f) (both fixed when given/slope 0) */
	if (hav_plant_t_min_model(&p, ratio, amp, fmin, fmax, &tmin, &ftmin) != 0) {
		fprintf(stderr, "havsim: sweep: minimum search failed\n");
		return HAV_EXIT_FAIL;
	}
	hav_plant_coeffs cmin;
	hav_plant_coeffs_at(&p, ratio, ftmin, amp, &cmin);
	size_t n = (size_t)floor((fmax - fmin) / step + 1e-9) + 1;
	double *fr = malloc(n * sizeof *fr), *mag = malloc(n * sizeof *mag);
	double *ph = malloc(n * sizeof *ph);
	int rc = HAV_EXIT_FAIL;
	if (!fr || !mag || !ph) {
		fprintf(stderr, "havsim: sweep: out of memory\n");
		goto sweep_done;
	}
	for (size_t i = 0; i < n; i++) {
		hav_plant_coeffs c;
		fr[i] = fmin + step * (double)i;
		hav_plant_coeffs_at(&p, ratio, fr[i], amp, &c);
		double complex t = hav_plant_transmissibility(&c, fr[i]);
		mag[i] = cabs(t);
		ph[i] = carg(t) * 180.0 / M_PI;
	}
	if (plot) {
		hav_plot_sweep ps = {
			.title = "havsim sweep: transmissibility handle / drill", .f_hz = fr,
			.mag = mag, .phase_deg = ph, .n = n, .f_i_hz = fi, .f_mt_hz = fmt,
		};
		int prc = hav_plot_sweep_page(plot, &ps, err, ERRLEN);
		if (prc < 0) {
			fprintf(stderr, "havsim: %s\n", err);
			rc = prc == -EINVAL ? HAV_EXIT_USAGE : HAV_EXIT_FAIL;
			goto sweep_done;
		}
	}
	if (json) {
		hav_json j;
		hav_json_init(&j, stdout);
		hav_json_obj(&j, NULL);
		hav_json_str(&j, "type", p.type == HAV_PLANT_TYPE_A ? "A" : "B");
		hav_json_num(&j, "f_i_hz", fi);
		hav_json_num(&j, "f_mt_hz", fmt);
		hav_json_num(&j, "t_min", tmin);
		hav_json_num(&j, "f_t_min_hz", ftmin);
		hav_json_num(&j, "m2_kg", m.m2);
		hav_json_num(&j, "m1_kg", m.m1);
		hav_json_num(&j, "meq1_kg", m.meq1);
		hav_json_num(&j, "meq3_kg", m.meq3);
		hav_json_num(&j, "area_ratio", m.area_ratio);
		hav_json_num(&j, "gamma", sqrt(m.meq3 / m.meq1));
		hav_json_num(&j, "k_n_m", k);
		hav_json_str(&j, "stiffness", p.stiffness > 0.0 ? "given" : "ring");
		hav_json_num(&j, "pressure_pa", pressure);
		hav_json_num(&j, "k_ratio", ratio);
		hav_json_str(&j, "damping", given ? "given" : "modelled");
		hav_json_num(&j, "c1_n_s_m", cmin.c1);
		hav_json_num(&j, "c3_n_s_m", cmin.c3);
		hav_json_num(&j, "amplitude_m", given ? NAN : amp);
		hav_json_arr(&j, "points");
		for (size_t i = 0; i < n; i++) {
			hav_json_obj(&j, NULL);
			hav_json_num(&j, "f_hz", fr[i]);
			hav_json_num(&j, "mag", mag[i]);
			hav_json_num(&j, "phase_deg", ph[i]);
			hav_json_end(&j);
		}
		hav_json_end(&j);
		hav_json_end(&j);
	} else {
		printf("type %s, R = %.4g, m2 = %.4g kg, Meq1 = %.4g kg, Meq3 = %.4g kg, k = %.4g N/m\n",
		       p.type == HAV_PLANT_TYPE_A ? "A" : "B", m.area_ratio, m.m2, m.meq1, m.meq3, k);
		printf("f_I = %.3f Hz, f_MT = %.3f Hz, T_min = %.4f at %.3f Hz, damping %s "
		       "(Ceq1 %.4g, Ceq3 %.4g N*s/m at T_min)\n", fi, fmt, tmin, ftmin,
		       given ? "given" : "modelled", cmin.c1, cmin.c3);
		printf("%10s %10s %10s\n", "f_hz", "|T|", "phase_deg");
		for (size_t i = 0; i < n; i++)
			printf("%10.3f %10.5f %10.3f\n", fr[i], mag[i], ph[i]);
	}
	rc = fflush(stdout) == 0 ? HAV_EXIT_OK : HAV_EXIT_FAIL;
sweep_done:
	free(fr);
	free(mag);
	free(ph);
	return rc;
}

/* ---- design ----------------------------------------------------------------------------- */

struct cand {
	hav_plant_params p;
	const char *fluid;
	double k, t_target, fmt, c1, c3;
	int margin;
};

struct design_lim {
	double kmin, kmax, d1min, d1max, dpmin, lmin, lmax, amp;
};

/* thesis section 4.5: for each fluid and envelope, the port that puts f_I on the target for
 * the stiffness; here every (D1, Dp, L) on a grid gives its k = Meq3 w^2 / ratio, and the
 * feasible one with the deepest notch at the target wins (start-up margin first). Returns 1
 * when a candidate was found. */
static int design_search(const hav_plant_params *base, double target, double ratio,
			 const struct design_lim *lim, const hav_fluid *const *fl, int nfl,
			 struct cand *best, long *ncand, long *nfeas)
{
	double w = 2 * M_PI * target;
	int have = 0;
	for (int q = 0; q < nfl; q++)
		for (double d1 = lim->d1min; d1 <= lim->d1max + 1e-12; d1 += 0.0025)
			for (double dp = lim->dpmin; dp < 0.9 * d1; dp += 0.0005)
				for (double l = lim->lmin; l <= lim->lmax + 1e-12; l += 0.0025) {
					hav_plant_params p = *base;
					p.density = fl[q]->density;
					p.viscosity = fl[q]->viscosity;
					p.housing_diameter = d1;
					p.port_diameter = dp;
					p.port_length = l;
					hav_plant_masses m;
					(*ncand)++;
					if (hav_plant_masses_get(&p, &m) != 0)
						continue;
					double k0 = m.meq3 * w * w / ratio;
					if (k0 < lim->kmin || k0 > lim->kmax)
						continue;
					p.stiffness = k0;
					p.stiffness_ref_hz = target;
					hav_plant_coeffs c;
					if (hav_plant_coeffs_at(&p, ratio, target, lim->amp, &c) != 0)
						continue;
					(*nfeas)++;
					double t = cabs(hav_plant_transmissibility(&c, target));
					double fmt = hav_plant_f_mt(&c);
					int margin = target >= 1.3 * fmt;
					if (!have || margin > best->margin ||
					    (margin == best->margin && t < best->t_target)) {
						*best = (struct cand){ p,      fl[q]->name, k0,
								       t,      fmt,         c.c1,
								       c.c3,   margin };
						have = 1;
					}
				}
	return have;
}

static int cmd_design(int argc, char **argv)
{
	hav_plant_params base;
	hav_plant_params_default(&base);
	double pressure = 0.0, target = NAN, kmin = 100e3, kmax = 300e3, d1max = 0.090;
	double d1min = 0.040, dpmin = 0.005, lmin = 0.010, lmax = 0.060, amp = 0.5e-3;
	const char *fluids = "water,water-mix,spirits";
	int json = 0;
	char err[ERRLEN];
	for (int i = 2; i < argc; i++) {
		const char *v;
		int r = plant_opt(argc, argv, &i, &base, &pressure, err);
		if (r < 0)
			return bad(err);
		if (r > 0)
			continue;
		struct {
			const char *name;
			double *dst;
		} nums[] = { { "--target-hz", &target }, { "--k-min", &kmin }, { "--k-max", &kmax },
			     { "--max-housing-diameter", &d1max },
			     { "--min-housing-diameter", &d1min },
			     { "--min-port-diameter", &dpmin }, { "--min-port-length", &lmin },
			     { "--max-port-length", &lmax }, { "--amplitude", &amp } };
		int done = 0;
		for (size_t k = 0; k < sizeof nums / sizeof nums[0] && !done; k++)
			if ((v = optval(argc, argv, &i, nums[k].name))) {
				if (positive(v, nums[k].name, nums[k].dst, err))
					return bad(err);
				done = 1;
			}
		if (done)
			continue;
		if (is_help(argv[i])) {
			printf("%s\n%s", usage_design, usage_plant);
			return HAV_EXIT_OK;
		} else if (!strcmp(argv[i], "--json")) {
			json = 1;
		} else if ((v = optval(argc, argv, &i, "--fluids"))) {
			fluids = v;
		} else {
			snprintf(err, ERRLEN,
				 "design: unknown option \"%s\" (see havsim design --help)", argv[i]);
			return bad(err);
		}
	}
	if (isnan(target))
		return bad("design: --target-hz F is required");
	if (!(kmax >= kmin))
		return bad("--k-max: must be >= --k-min");
	if (!(d1max >= d1min))
		return bad("--max-housing-diameter: must be >= --min-housing-diameter");
	if (!(lmax >= lmin))
		return bad("--max-port-length: must be >= --min-port-length");
	if (dpmin >= d1max)
		return bad("--min-port-diameter: must be below --max-housing-diameter");
	/* the fixed parts must be valid on their own (masses, beta, type) */
	if (plant_finish(&base, err))
		return bad(err);
	const hav_fluid *fl[8];
	int nfl = 0;
	size_t ntab;
	const hav_fluid *tab = hav_fluid_table(&ntab);
	if (!strcmp(fluids, "all")) {
		for (size_t q = 0; q < ntab && nfl < 8; q++)
			fl[nfl++] = &tab[q];
	} else {
		char buf[256];
		snprintf(buf, sizeof buf, "%s", fluids);
		for (char *sv = NULL, *tok = strtok_r(buf, ",", &sv); tok && nfl < 8;
		     tok = strtok_r(NULL, ",", &sv)) {
			const hav_fluid *f = hav_fluid_find(tok);
			if (!f) {
				snprintf(err, ERRLEN, "--fluids: unknown fluid \"%s\"", tok);
				return bad(err);
			}
			fl[nfl++] = f;
		}
	}
	if (nfl == 0)
		return bad("--fluids: empty list");
	hav_actuator_params act;
	hav_actuator_params_default(&act);
	double ratio = hav_actuator_ratio(&act, pressure);
	struct design_lim lim = { kmin, kmax, d1min, d1max, dpmin, lmin, lmax, amp };
	struct cand best = { 0 };
	long ncand = 0, nfeas = 0;
	int have = design_search(&base, target, ratio, &lim, fl, nfl, &best, &ncand, &nfeas);
	if (!have) {
		fprintf(stderr, "havsim: design: no geometry meets the constraints (k %g-%g N/m, "
				"D1 <= %g m, L %g-%g m)\n", kmin, kmax, d1max, lmin, lmax);
		return HAV_EXIT_FAIL;
	}
	hav_plant_masses m;
	hav_plant_masses_get(&best.p, &m);
	double tmin, ftmin;
	if (hav_plant_t_min_model(&best.p, ratio, amp, fmax(1.0, 0.3 * target), 3.0 * target,
				  &tmin, &ftmin) != 0 &&
	    !hav_plant_damping_given(&best.p))
		tmin = ftmin = NAN;
	if (hav_plant_damping_given(&best.p)) {
		hav_plant_coeffs c;
		hav_plant_coeffs_at(&best.p, ratio, target, amp, &c);
		hav_plant_t_min(&c, fmax(1.0, 0.3 * target), 3.0 * target, &tmin, &ftmin);
	}
	double fi = hav_plant_f_i_model(&best.p, ratio);
	if (json) {
		hav_json j;
		hav_json_init(&j, stdout);
		hav_json_obj(&j, NULL);
		hav_json_num(&j, "target_hz", target);
		hav_json_num(&j, "port_diameter_m", best.p.port_diameter);
		hav_json_num(&j, "housing_diameter_m", best.p.housing_diameter);
		hav_json_num(&j, "port_length_m", best.p.port_length);
		hav_json_str(&j, "fluid", best.fluid);
		hav_json_num(&j, "density_kg_m3", best.p.density);
		hav_json_num(&j, "viscosity_pa_s", best.p.viscosity);
		hav_json_num(&j, "stiffness_n_m", best.k);
		hav_json_num(&j, "f_i_hz", fi);
		hav_json_num(&j, "f_mt_hz", best.fmt);
		hav_json_num(&j, "t_at_target", best.t_target);
		hav_json_num(&j, "t_min", tmin);
		hav_json_num(&j, "f_t_min_hz", ftmin);
		hav_json_num(&j, "c1_n_s_m", best.c1);
		hav_json_num(&j, "c3_n_s_m", best.c3);
		hav_json_str(&j, "damping", hav_plant_damping_given(&best.p) ? "given" : "modelled");
		hav_json_num(&j, "area_ratio", m.area_ratio);
		hav_json_num(&j, "m2_kg", m.m2);
		hav_json_num(&j, "meq1_kg", m.meq1);
		hav_json_num(&j, "meq3_kg", m.meq3);
		hav_json_num(&j, "gamma", sqrt(m.meq3 / m.meq1));
		hav_json_bool(&j, "start_up_margin", best.margin);
		hav_json_int(&j, "candidates", ncand);
		hav_json_int(&j, "feasible", nfeas);
		hav_json_obj(&j, "constraints");
		hav_json_num(&j, "k_min_n_m", kmin);
		hav_json_num(&j, "k_max_n_m", kmax);
		hav_json_num(&j, "max_housing_diameter_m", d1max);
		hav_json_num(&j, "min_port_length_m", lmin);
		hav_json_num(&j, "max_port_length_m", lmax);
		hav_json_num(&j, "amplitude_m", amp);
		hav_json_num(&j, "pressure_pa", pressure);
		hav_json_end(&j);
		hav_json_end(&j);
	} else {
		printf("target %.3f Hz: port %.1f mm x %.1f mm long, housing %.1f mm, %s "
		       "(%.0f kg/m^3), k %.0f N/m\n", target, best.p.port_diameter * 1e3,
		       best.p.port_length * 1e3, best.p.housing_diameter * 1e3, best.fluid,
		       best.p.density, best.k);
		printf("f_I %.3f Hz, f_MT %.3f Hz%s, |T(target)| %.4f, T_min %.4f at %.3f Hz, "
		       "Ceq1 %.4g Ceq3 %.4g N*s/m (%ld feasible of %ld)\n", fi, best.fmt,
		       best.margin ? "" : " (below the 1.3 f_MT start-up margin)", best.t_target,
		       tmin, ftmin, best.c1, best.c3, nfeas, ncand);
	}
	return fflush(stdout) == 0 ? HAV_EXIT_OK : HAV_EXIT_FAIL;
}

/* ---- run and score: the drill, the twin and a tuner in closed loop ---------------------- */

enum tuner { TUNER_OFF, TUNER_PASSIVE, TUNER_STIFF, TUNER_ADAPTIVE, TUNER_ORACLE, TUNER_N };
static const char *const tuner_name[TUNER_N] = { "off", "passive", "stiff", "adaptive",
						 "oracle" };

/* Block length of the loop (the tuner is called once per block), s. */
#define BLOCK_S 0.01
/* "skip the first 0.2 s when scoring: the drill's smoothed f_op starts low" */
#define SCORE_FROM_S 0.2
/* steady-state scenarios (the drill already running at t = 0, every tuner starting switched
 * off) are scored from here: the switch-on itself is what `startup` scores */
#define SCORE_STEADY_FROM_S 1.0

/*
 * A tuner for `havsim run`: called once per 10 ms block before the twin runs it, with the
 * previous block's twin outputs (sensed accelerations, as a controller would see them) and
 * the drill's true smoothed f_op (for an oracle); returns the pressure command, Pa, or NAN
 * to keep the last one. The nominal twin parameters (what a controller may know) are in the
 * scenario; the twin itself runs on the perturbed "true" set.
 */
typedef struct run_tuner {
	void *ctx;
	double (*step)(void *ctx, const hav_twin_out *prev, size_t nprev, double fs_hz,
		       double t_s, double f_true_hz);
} run_tuner;

/* The truth a scorer (and the oracle) may know: the true twin and the stiffness drift. */
struct truth {
	hav_twin_params tp;
	hav_plant_masses m;
	double drift, drift_period_s; /* relative stiffness drift amplitude, period */
};

static double drift_at(const struct truth *tr, double t_s)
{
	return tr->drift > 0.0 ? 1.0 + tr->drift * sin(2.0 * M_PI * t_s / tr->drift_period_s) : 1.0;
}

/* Stiffness of the true plant at f for an effective pressure, N/m (what the twin uses). */
static double true_k(const struct truth *tr, double pa, double ks, double f)
{
	return hav_plant_stiffness_at(&tr->tp.plant, f) * hav_actuator_ratio(&tr->tp.actuator, pa) *
	       ks;
}

/* |T(f)| of the true plant at stiffness k, with the twin's own damping evaluation at its port
 * velocity amplitude v2 (so the actual and the reference are computed alike) */
static double true_t_k(const struct truth *tr, double k, double f, double v2)
{
	hav_plant_coeffs c = { tr->m.meq1, tr->m.meq3, k, 0.0, 0.0 };
	if (hav_plant_damping_given(&tr->tp.plant)) {
		c.c1 = tr->tp.plant.c1;
		c.c3 = tr->tp.plant.c3;
	} else {
		hav_plant_damping d;
		if (hav_plant_damping_at(&tr->tp.plant, k, f, v2, &d) != 0)
			return NAN;
		c.c1 = d.c1;
		c.c3 = d.c3;
	}
	return cabs(hav_plant_transmissibility(&c, f));
}

/* |T(f)| of the true plant at a stiffness ratio r of the actuator's tuning branch */
struct oracle_q {
	const struct truth *tr;
	double f, ks, v2;
};

static double oracle_t_at(const void *ctx, double r)
{
	const struct oracle_q *q = ctx;
	return true_t_k(q->tr, hav_plant_stiffness_at(&q->tr->tp.plant, q->f) * r * q->ks, q->f,
			q->v2);
}

/* The tuning-branch pressure (0..knee) with the least |T(f)| of the true plant (at the
 * twin's port velocity v2): hav_plant_minimise over the stiffness ratio (the minimum is
 * broad: 24 grid cells). */
static double oracle_pressure(const struct truth *tr, double f, double ks, double v2)
{
	const hav_actuator_params *a = &tr->tp.actuator;
	struct oracle_q q = { tr, f, ks, v2 };
	double t, r = 1.0;
	if (hav_plant_minimise(oracle_t_at, &q, a->soft_ratio, 1.0, 24, &t, &r) != 0)
		r = 1.0;
	return hav_actuator_pressure_for_ratio(a, r);
}

/* A perfect supervisor: it knows the true plant and f_op, so it switches the absorber on
 * exactly when the tuned state transmits less than the stiff one at f_op (with 0.5 dB of
 * hysteresis); the nominal tuner has to keep a margin instead (on_ratio 1.15 f_MT).
 * *on carries the hysteresis. Returns the pressure to hold. The damping is evaluated at
 * v2 (the twin's port velocity amplitude). */
static double oracle_decide(const struct truth *tr, double f, double ks, double v2, int *on,
			    double *t_floor)
{
	if (!(f > 1.0)) {
		*on = 0;
		return tr->tp.actuator.off;
	}
	double p = oracle_pressure(tr, f, ks, v2);
	double t_on = true_t_k(tr, true_k(tr, p, ks, f), f, v2);
	double t_off = true_t_k(tr, true_k(tr, tr->tp.actuator.off, ks, f), f, v2);
	if (t_floor) /* the least |T(f)| any pressure gives (quasi-static) */
		*t_floor = fmin(t_on, t_off);
	*on = t_on < t_off * (*on ? 1.0 : 0.944);
	return *on ? p : tr->tp.actuator.off;
}

static double tuner_hold(void *ctx, const hav_twin_out *prev, size_t nprev, double fs_hz,
			 double t_s, double f_true_hz)
{
	(void)prev;
	(void)nprev;
	(void)fs_hz;
	(void)t_s;
	(void)f_true_hz;
	return *(const double *)ctx;
}

struct oracle {
	const struct truth *tr;
	const hav_twin *twin;
	int on;
};

/* The oracle knows the true plant, the drift and f_op: it commands the pressure with the true
 * plant's least |T(f_op)| (or the stiff state where that transmits less); like the adaptive
 * tuner it steps the command and leaves the pneumatic lag alone. */
static double tuner_oracle(void *ctx, const hav_twin_out *prev, size_t nprev, double fs_hz,
			   double t_s, double f_true_hz)
{
	(void)prev;
	(void)nprev;
	(void)fs_hz;
	struct oracle *o = ctx;
	const hav_actuator_params *a = &o->tr->tp.actuator;
	hav_twin_state st;
	hav_twin_state_get(o->twin, &st);
	double p = oracle_decide(o->tr, f_true_hz, drift_at(o->tr, t_s), st.v2_amp, &o->on,
				   NULL);
	return o->on ? fmin(fmax(p, a->p_min), a->knee) : p;
}

/* The adaptive tuner in closed loop: the real tracker and transmissibility estimator fed from
 * the twin's sensed body and handle working axes, then dsp/tuner. */
struct adaptive {
	hav_tracker *tr;
	hav_xfer *x;
	hav_tuner *tu;
	const hav_twin *twin;
	float *frames;
	size_t cap;
	int axis;
	uint64_t fed;
	double t_prev;
	hav_tuner_setpoint sp;
	double coh, tmag; /* last coherence and |T|, for the trace */
};

static double tuner_adaptive(void *ctx, const hav_twin_out *prev, size_t nprev, double fs_hz,
			     double t_s, double f_true_hz)
{
	(void)f_true_hz;
	struct adaptive *ad = ctx;
	if (prev && nprev) {
		size_t n = nprev < ad->cap ? nprev : ad->cap;
		for (size_t i = 0; i < n; i++)
			memcpy(ad->frames + HAV_CH_COUNT * i, prev[i].accel, sizeof prev[i].accel);
		hav_tracker_execute(ad->tr, ad->frames + HAV_CH_BODY_X + ad->axis, n, NULL, 0);
		hav_tracker_estimate e;
		hav_tracker_last(ad->tr, &e);
		hav_xfer_set_frequency(ad->x, e.valid ? e.f_hz : NAN);
		hav_xfer_execute(ad->x, ad->frames + HAV_CH_BODY_X + ad->axis,
				 ad->frames + HAV_CH_X + ad->axis, n);
		ad->fed += n;
	}
	hav_tracker_estimate e;
	hav_tracker_last(ad->tr, &e);
	hav_xfer_point pt;
	hav_xfer_get(ad->x, 1, &pt);
	hav_twin_state st;
	hav_twin_state_get(ad->twin, &st);
	hav_tuner_input in = {
		.dt_s = t_s > ad->t_prev ? t_s - ad->t_prev : BLOCK_S,
		.f_op_hz = e.f_hz,
		.f_valid = e.valid,
		.f_age_s = (double)ad->fed / fs_hz - e.t_center_s,
		.t_f_hz = pt.f_hz,
		.t_re = pt.re,
		.t_im = pt.im,
		.t_coh = pt.coh,
		.t_valid = pt.valid,
		.t_delay_s = hav_xfer_delay_s(ad->x),
		.pressure_pa = st.pressure_pa, /* the actuator's pressure sensor */
		.faults = 0,
	};
	ad->t_prev = t_s;
	hav_tuner_execute(ad->tu, &in, &ad->sp);
	if (ad->sp.restart_estimate)
		hav_xfer_reset(ad->x); /* its frequency is set again with the next block */
	ad->coh = pt.coh;
	ad->tmag = pt.valid ? hypot(pt.re, pt.im) : NAN;
	return ad->sp.pressure_pa;
}

static void adaptive_free(struct adaptive *ad)
{
	hav_tuner_destroy(ad->tu);
	hav_xfer_destroy(ad->x);
	hav_tracker_destroy(ad->tr);
	free(ad->frames);
}

static int adaptive_init(struct adaptive *ad, const hav_scenario *s, const hav_twin *twin)
{
	memset(ad, 0, sizeof *ad);
	ad->twin = twin;
	ad->axis = s->twin.working_axis;
	ad->cap = (size_t)ceil(s->fs_hz * BLOCK_S) + 1;
	ad->frames = malloc(HAV_CH_COUNT * ad->cap * sizeof *ad->frames);
	hav_tracker_config tc;
	hav_tracker_config_default(&tc, s->fs_hz);
	tc.stride = HAV_CH_COUNT;
	hav_xfer_config xc;
	hav_xfer_config_default(&xc, s->fs_hz);
	xc.stride = HAV_CH_COUNT;
	xc.n_harm = 1;
	/* restart the averages only on a real step: with the default 5 % a +-10 % wander at
	 * 5 Hz/s restarts them every ~0.3 s and the estimate is invalid (HOLD) a third of the
	 * time; the tuner pairs estimates with a steady span itself */
	xc.retune = 0.12;
	hav_tuner_params tp;
	hav_tuner_params_default(&tp, &s->twin.plant, &s->twin.actuator);
	tp.detune = opt_detune;
	ad->tr = hav_tracker_create(&tc);
	ad->x = hav_xfer_create(&xc);
	ad->tu = hav_tuner_create(&tp);
	if (!ad->frames || !ad->tr || !ad->x || !ad->tu) {
		adaptive_free(ad);
		return -1;
	}
	return 0;
}

/* One block of a run, for the scorer. */
struct blockrec {
	double t_s;     /* block start, s */
	double f_true;  /* true smoothed f_op, Hz (0 stopped) */
	double pen_db;  /* 20 log10(|T| / |T_oracle|) at f_true (NaN when stopped) */
	double t_db;    /* 20 log10 |T| at f_true */
	double floor_db; /* 20 log10 of the least |T(f_true)| any pressure gives */
	double cmd;     /* commanded pressure, Pa */
	double f_used;  /* the adaptive tuner's f_op, Hz (NaN: none / other tuner) */
	int mode;       /* the adaptive tuner's mode (-1: other tuner) */
	int scored;     /* inside the scored span */
	int steady;     /* inside the steady-state span (second half) for the ripple */
	int pass;       /* the drill's start-up ramp or collaring (it passes f_MT) */
	double t0_s;    /* start of its run or segment, s */
	double wh_h, wh_b; /* sums of squares of the Wh-weighted handle / body working axis */
};

struct sim_result {
	struct blockrec *b;
	size_t n, cap;
	hav_twin_state last; /* the twin at the end */
	double wh_ss;   /* sum of squares of the Wh-weighted handle working axis (scored) */
	double wh_n;
};

/* The `off` reference, a rigid handle: the handle moves with the body (|T| = 1); its sensors
 * keep their own noise. */
static void rigid_handle(hav_twin_out *o, size_t n)
{
	for (size_t i = 0; i < n; i++)
		for (int a = 0; a < 3; a++) {
			float noise = o[i].accel[HAV_CH_X + a] - o[i].accel_true[HAV_CH_X + a];
			o[i].accel_true[HAV_CH_X + a] = o[i].accel_true[HAV_CH_BODY_X + a];
			o[i].accel[HAV_CH_X + a] = o[i].accel_true[HAV_CH_X + a] + noise;
		}
}

/* Per-block output hook for `run` (recording and track). 0 or -1. */
typedef int (*block_hook)(void *u, const hav_twin_out *o, size_t n, double t_s, double f_smooth,
			  double f_inst_mean, const hav_twin_state *st);

/*
 * Run a scenario's drill through the true twin with one tuner. `t0_s` offsets the times in
 * the records (segments of a sweep). The drift is applied to the twin's stiffness.
 */
static int simulate(const hav_scenario *s, const struct truth *tr, enum tuner tuner,
		    double p_fixed, double t0_s, double score_from_s, struct sim_result *res,
		    block_hook hook, void *u)
{
	hav_twin_params tw = tr->tp;
	tw.pressure_pa = tuner == TUNER_PASSIVE ? p_fixed
			 : tuner == TUNER_OFF   ? 0.0
						: tr->tp.actuator.off;
	tw.excitation_hz = s->drill.f_op_hz;
	hav_drill *drill = hav_drill_create(&s->drill);
	hav_twin *twin = hav_twin_create(&tw);
	hav_wh_filter *wh = hav_wh_filter_create(s->fs_hz), *whb = hav_wh_filter_create(s->fs_hz);
	size_t blk = (size_t)fmax(1.0, round(s->fs_hz * BLOCK_S));
	double *acc = malloc(3 * blk * sizeof *acc), *finst = malloc(blk * sizeof *finst);
	double *fsm = malloc(blk * sizeof *fsm), *hw = malloc(blk * sizeof *hw);
	double *bw = malloc(blk * sizeof *bw);
	hav_twin_out *o = malloc(blk * sizeof *o);
	struct adaptive ad;
	int have_ad = 0, rc = -1;
	FILE *trace = NULL;
	struct oracle orc = { tr, twin, 0 };
	run_tuner tun = { &p_fixed, tuner_hold };
	if (!drill || !twin || !wh || !whb || !acc || !finst || !fsm || !hw || !bw || !o)
		goto done;
	if (tuner == TUNER_ADAPTIVE) {
		if (adaptive_init(&ad, s, twin) != 0)
			goto done;
		have_ad = 1;
		tun = (run_tuner){ &ad, tuner_adaptive };
	} else if (tuner == TUNER_ORACLE) {
		tun = (run_tuner){ &orc, tuner_oracle };
	}
	size_t total = (size_t)llround(s->duration_s * s->fs_hz), done = 0, nprev = 0;
	int ref_on = 0;
	/* HAVSIM_TRACE=FILE: per-block CSV of the adaptive run (t, f_true, f_used, mode, command,
	 * effective and oracle pressure, penalty, target f_I, coherence, |T|, damp_scale, Wh
	 * handle/body), for tuning */
	if (getenv("HAVSIM_TRACE") && tuner == TUNER_ADAPTIVE)
		trace = fopen(getenv("HAVSIM_TRACE"), "a");
	const hav_drill_profile *dp = &s->drill;
	double pass_from = dp->ramp_s > 0.0 || dp->collar_s > 0.0 ? dp->idle_s : INFINITY;
	double pass_to = dp->idle_s + dp->ramp_s + dp->collar_s + dp->collar_end_s;
	while (done < total) {
		size_t n = total - done < blk ? total - done : blk;
		double t = (double)done / s->fs_hz, ks = drift_at(tr, t0_s + t);
		hav_drill_execute(drill, acc, finst, fsm, n);
		/* structural damping beta k / w at the drill's current frequency (idle: f_I) */
		hav_twin_set_excitation_hz(twin, fsm[0] > 1.0 ? fsm[0] : 0.0);
		hav_twin_set_stiffness_scale(twin, ks);
		double cmd = tun.step(tun.ctx, nprev ? o : NULL, nprev, s->fs_hz, t, fsm[0]);
		if (!isnan(cmd))
			hav_twin_set_pressure(twin, cmd);
		hav_twin_execute(twin, acc, o, n);
		if (tuner == TUNER_OFF)
			rigid_handle(o, n);
		nprev = n;
		hav_twin_state st;
		hav_twin_state_get(twin, &st);
		if (hook) {
			double fi = 0.0;
			for (size_t i = 0; i < n; i++)
				fi += finst[i];
			if (hook(u, o, n, t, fsm[0], fi / (double)n, &st) != 0)
				goto done;
		}
		if (res) {
			double f = fsm[n / 2];
			int scored = t >= score_from_s;
			for (size_t i = 0; i < n; i++) {
				hw[i] = o[i].accel_true[tr->tp.working_axis];
				bw[i] = o[i].accel_true[HAV_CH_BODY_X + tr->tp.working_axis];
			}
			hav_wh_filter_execute_d(wh, hw, hw, n);
			hav_wh_filter_execute_d(whb, bw, bw, n);
			double sh = 0.0, sb = 0.0;
			for (size_t i = 0; i < n; i++) {
				sh += hw[i] * hw[i];
				sb += bw[i] * bw[i];
			}
			if (scored) {
				res->wh_ss += sh;
				res->wh_n += (double)n;
			}
			if (res->n == res->cap) {
				size_t nc = res->cap ? 2 * res->cap : 4096;
				struct blockrec *nb = realloc(res->b, nc * sizeof *nb);
				if (!nb)
					goto done;
				res->b = nb;
				res->cap = nc;
			}
			struct blockrec *r = &res->b[res->n++];
			r->t_s = t0_s + t;
			r->f_true = f;
			r->cmd = st.command_pa;
			r->scored = scored;
			r->steady = t >= 0.5 * s->duration_s;
			r->pass = t >= pass_from && t < pass_to;
			r->t0_s = t0_s;
			r->wh_h = sh;
			r->wh_b = sb;
			r->mode = have_ad ? ad.sp.mode : -1;
			r->f_used = have_ad ? ad.sp.f_op_hz : NAN;
			r->pen_db = r->t_db = r->floor_db = NAN;
			double pr = NAN;
			if (f > 1.0) {
				double ta = tuner == TUNER_OFF ? 1.0 : true_t_k(tr, st.k, f, st.v2_amp);
				double tfl = NAN;
				pr = oracle_decide(tr, f, ks, st.v2_amp, &ref_on, &tfl);
				r->floor_db = 20.0 * log10(tfl);
				double tref = true_t_k(tr, true_k(tr, pr, ks, f), f, st.v2_amp);
				r->t_db = 20.0 * log10(ta);
				r->pen_db = 20.0 * log10(ta / tref);
			} else {
				ref_on = 0;
			}
			if (trace) {
				hav_tuner_stats ts = { 0 };
				ts.damp_scale = NAN;
				if (have_ad)
					hav_tuner_stats_get(ad.tu, &ts);
				fprintf(trace,
					"%.2f,%.3f,%.3f,%d,%.1f,%.1f,%.1f,%.3f,%.3f,%.3f,%.3f,%.4f,%.4f\n",
					r->t_s, f, r->f_used, r->mode, r->cmd, st.pressure_pa, pr,
					r->pen_db, have_ad ? ad.sp.target_f_i_hz : NAN,
					have_ad ? ad.coh : NAN, have_ad ? ad.tmag : NAN, ts.damp_scale,
					sb > 0.0 ? sqrt(sh / sb) : NAN);
			}
		}
		done += n;
	}
	if (res)
		hav_twin_state_get(twin, &res->last);
	rc = 0;
done:
	if (trace)
		fclose(trace);
	if (have_ad)
		adaptive_free(&ad);
	free(o);
	free(bw);
	free(hw);
	free(fsm);
	free(finst);
	free(acc);
	hav_wh_filter_destroy(whb);
	hav_wh_filter_destroy(wh);
	hav_twin_destroy(twin);
	hav_drill_destroy(drill);
	return rc;
}

/* The figures of a run (see usage_score). */
struct metrics {
	double pen_mean, pen_p95, settle3, settle1, ahw, vapm, ripple;
	double t_pass_max_db; /* max |T(f_op)| dB during the start-up ramp and collaring */
	double t_pass_floor_db; /* max there of the least |T(f_op)| any pressure gives, dB */
	double pass_ratio;    /* max over 0.5 s windows there of Wh handle / Wh body r.m.s. */
	double pass_floor;    /* the same for the best fixed pressure of each window */
	long octave_locks;    /* blocks with the tuner's f_op on 2, 3, 1/2 or 1/3 x the truth */
	long f_gross;         /* blocks with the tuner's f_op off the truth by > 30 % */
	double hold_frac;     /* share of scored running blocks in HOLD */
	double off_frac;      /* share of scored running blocks switched off (IDLE/OFF) */
	double fault_frac;    /* share of scored running blocks in FAULT */
};

static int cmp_d(const void *a, const void *b)
{
	double x = *(const double *)a, y = *(const double *)b;
	return (x > y) - (x < y);
}

/* Wh handle / Wh body r.m.s. over the 0.5 s window of blocks from i, when it lies wholly in
 * the scored part of the start-up ramp and collaring; NAN otherwise */
static double pass_window(const struct sim_result *r, size_t i)
{
	double h = 0.0, bb = 0.0;
	for (size_t k = i; k < i + 50; k++) {
		if (k >= r->n || !r->b[k].pass || !r->b[k].scored)
			return NAN;
		h += r->b[k].wh_h;
		bb += r->b[k].wh_b;
	}
	return bb > 0.0 ? sqrt(h / bb) : NAN;
}

/* events: times at which settling restarts (run start, steps, sweep segments) */
static void metrics_compute(const struct sim_result *r, const double *ev, int nev,
			    struct metrics *m)
{
	memset(m, 0, sizeof *m);
	double *pen = malloc((r->n + 1) * sizeof *pen);
	size_t np = 0, nrun = 0, nhold = 0, noff = 0, nfault = 0, nact = 0, nscored = 0;
	m->t_pass_max_db = m->t_pass_floor_db = NAN;
	double sum = 0.0, rip = 0.0;
	size_t nrip = 0;
	for (size_t i = 0; i < r->n; i++) {
		const struct blockrec *b = &r->b[i];
		if (!b->scored)
			continue;
		nscored++;
		if (i > 0 && fabs(b->cmd - r->b[i - 1].cmd) > 0.5)
			nact++;
		if (isfinite(b->pen_db)) {
			if (pen)
				pen[np] = b->pen_db;
			np++;
			sum += b->pen_db;
			nrun++;
			if (b->mode == HAV_TUNER_HOLD)
				nhold++;
			if (b->mode == HAV_TUNER_IDLE || b->mode == HAV_TUNER_SWITCHED_OFF)
				noff++;
			if (b->mode == HAV_TUNER_FAULT)
				nfault++;
			if (b->pass && !(b->t_db <= m->t_pass_max_db))
				m->t_pass_max_db = b->t_db;
			if (b->pass && !(b->floor_db <= m->t_pass_floor_db))
				m->t_pass_floor_db = b->floor_db;
			if (isfinite(b->f_used)) {
				double lr = log(b->f_used / b->f_true);
				if (fabs(lr) > log(1.3))
					m->f_gross++;
				for (int q = 2; q <= 3; q++)
					if (fabs(fabs(lr) - log((double)q)) < log(1.1))
						m->octave_locks++;
			}
		}
		if (b->steady) {
			/* ripple: deviation from the straight line fitted to the command over the
			 * centred 1 s (a slow drift being followed is not ripple) */
			size_t lo = i >= 50 ? i - 50 : 0, hi = i + 50 < r->n ? i + 50 : r->n - 1;
			double sx = 0.0, sy = 0.0, sxx = 0.0, sxy = 0.0, nm = 0.0;
			for (size_t k = lo; k <= hi; k++)
				if (r->b[k].t0_s == b->t0_s && r->b[k].steady) {
					double x = r->b[k].t_s - b->t_s, y = r->b[k].cmd;
					sx += x;
					sy += y;
					sxx += x * x;
					sxy += x * y;
					nm += 1.0;
				}
			double den = nm * sxx - sx * sx;
			double fit = den > 0.0 ? (sy * sxx - sx * sxy) / den : sy / nm;
			rip += (b->cmd - fit) * (b->cmd - fit);
			nrip++;
		}
	}
	/* what the hand sees while the drill passes f_MT: weighted handle over weighted body in
	 * sliding 0.5 s windows (1 = the rigid handle) */
	m->pass_ratio = NAN;
	m->pass_floor = NAN;
	for (size_t i = 0; i + 50 <= r->n; i++) {
		double q = pass_window(r, i);
		if (isfinite(q) && !(q <= m->pass_ratio))
			m->pass_ratio = q;
	}
	m->pen_mean = np ? sum / (double)np : NAN;
	m->pen_p95 = NAN;
	if (pen && np) {
		qsort(pen, np, sizeof *pen, cmp_d);
		m->pen_p95 = pen[(size_t)floor(0.95 * (double)(np - 1))];
	}
	free(pen);
	m->ripple = nrip ? sqrt(rip / (double)nrip) : NAN;
	m->vapm = nscored ? (double)nact / ((double)nscored * BLOCK_S / 60.0) : NAN;
	m->ahw = r->wh_n > 0.0 ? sqrt(r->wh_ss / r->wh_n) : NAN;
	m->hold_frac = nrun ? (double)nhold / (double)nrun : NAN;
	m->off_frac = nrun ? (double)noff / (double)nrun : NAN;
	m->fault_frac = nrun ? (double)nfault / (double)nrun : NAN;
	/* settling: after each event, the time until the penalty stays below 3 dB / 1 dB */
	m->settle3 = m->settle1 = 0.0;
	for (int e = 0; e < nev; e++) {
		/* the smoothed truth starts moving half its kernel (0.09 s) before the next event */
		double te = ev[e], tn = e + 1 < nev ? ev[e + 1] - 0.1 : INFINITY;
		double last3 = te, last1 = te;
		for (size_t i = 0; i < r->n; i++) {
			const struct blockrec *b = &r->b[i];
			if (b->t_s < te || b->t_s >= tn || !b->scored || !isfinite(b->pen_db))
				continue;
			if (b->pen_db >= 3.0)
				last3 = b->t_s + BLOCK_S;
			if (b->pen_db >= 1.0)
				last1 = b->t_s + BLOCK_S;
		}
		m->settle3 = fmax(m->settle3, last3 - te);
		m->settle1 = fmax(m->settle1, last1 - te);
	}
}

static void metrics_json(hav_json *j, const char *key, const struct metrics *m, int adaptive)
{
	hav_json_obj(j, key);
	hav_json_num(j, "penalty_db_mean", m->pen_mean);
	hav_json_num(j, "penalty_db_p95", m->pen_p95);
	hav_json_num(j, "settle_3db_s", m->settle3);
	hav_json_num(j, "settle_1db_s", m->settle1);
	hav_json_num(j, "ahw", m->ahw);
	hav_json_num(j, "valve_actions_per_min", m->vapm);
	hav_json_num(j, "ripple_pa", m->ripple);
	hav_json_num(j, "t_pass_max_db", m->t_pass_max_db);
	hav_json_num(j, "t_pass_floor_db", m->t_pass_floor_db);
	hav_json_num(j, "pass_ahw_ratio", m->pass_ratio);
	hav_json_num(j, "pass_ahw_floor", m->pass_floor);
	if (adaptive) {
		hav_json_int(j, "octave_locks", m->octave_locks);
		hav_json_int(j, "f_op_gross_errors", m->f_gross);
		hav_json_num(j, "hold_frac", m->hold_frac);
		hav_json_num(j, "off_frac", m->off_frac);
		hav_json_num(j, "fault_frac", m->fault_frac);
	}
	hav_json_end(j);
}

static int truth_make(const hav_scenario *s, struct truth *tr, double drift, double period)
{
	memset(tr, 0, sizeof *tr);
	if (hav_twin_params_perturb(&s->twin, s->seed, s->perturb, &tr->tp) != 0)
		return -1;
	if (hav_plant_masses_get(&tr->tp.plant, &tr->m) != 0)
		return -1;
	tr->drift = drift;
	tr->drift_period_s = period > 0.0 ? period : s->duration_s;
	return 0;
}

/* score's passive tuner: the best fixed pressure for the scenario's f_op on the true plant
 * (a passive absorber commissioned on this very tool), or [run] pressure when given. */
static double passive_pressure(const hav_scenario *s, const struct truth *tr)
{
	if (!isnan(s->pressure_pa))
		return s->pressure_pa;
	return oracle_pressure(tr, s->drill.f_op_hz, 1.0, 0.0);
}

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

static int parse_tuner(const char *v, enum tuner *t)
{
	for (int i = 0; i < TUNER_N; i++)
		if (!strcmp(v, tuner_name[i])) {
			*t = (enum tuner)i;
			return 0;
		}
	return -1;
}

static int load_scenario(const char *scen, const char *argv0, hav_scenario *s, char *err)
{
	char path[1024];
	if (hav_scenario_resolve(scen, argv0, path, sizeof path) != 0) {
		snprintf(err, ERRLEN, "--scenario: unknown scenario \"%s\" (no such name in "
				      "scenarios/ and no such file)", scen);
		return -EINVAL;
	}
	hav_scenario_default(s);
	return hav_scenario_load(path, s, err, ERRLEN) != 0 ? -EINVAL : 0;
}

static int cmd_run(int argc, char **argv)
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
		if (is_help(argv[i])) {
			fputs(usage_run, stdout);
			return HAV_EXIT_OK;
		} else if (!strcmp(argv[i], "--json")) {
			json = 1;
		} else if ((v = optval(argc, argv, &i, "--scenario"))) {
			scen = v;
		} else if ((v = optval(argc, argv, &i, "--out"))) {
			out = v;
		} else if ((v = optval(argc, argv, &i, "--tuner"))) {
			tuner_s = v;
		} else if ((r = sim_opt(argc, argv, &i, &seed, &perturb, err)) != 0) {
			if (r < 0)
				return bad(err);
		} else if ((v = optval(argc, argv, &i, "--duration"))) {
			if (hav_cli_duration(v, "--duration", &duration, err, ERRLEN))
				return bad(err);
			if (!(duration > 0.0))
				return bad("--duration: must be > 0");
		} else if ((v = optval(argc, argv, &i, "--fs"))) {
			if (positive(v, "--fs", &fs, err))
				return bad(err);
		} else if ((v = optval(argc, argv, &i, "--pressure"))) {
			if (nonneg(v, "--pressure", &pressure, err))
				return bad(err);
		} else if ((v = optval(argc, argv, &i, "--drift"))) {
			if (hav_cli_double(v, "--drift", 0.0, 0.3, &drift, err, ERRLEN))
				return bad(err);
		} else if ((v = optval(argc, argv, &i, "--plot"))) {
			if (hav_plot_check_path(v, err, ERRLEN) < 0)
				return bad(err);
			plot = v;
		} else {
			snprintf(err, ERRLEN, "run: unknown option \"%s\" (see havsim run --help)",
				 argv[i]);
			return bad(err);
		}
	}
	if (!scen || !*scen)
		return bad("run: --scenario NAME|FILE is required");
	if (!out || !*out)
		return bad("run: --out FILE is required");
	enum tuner tuner;
	if (parse_tuner(tuner_s, &tuner) != 0) {
		snprintf(err, ERRLEN, "--tuner: \"%s\" is not off, passive, stiff, adaptive or oracle",
			 tuner_s);
		return bad(err);
	}
	hav_scenario s;
	if (load_scenario(scen, argv[0], &s, err) != 0)
		return bad(err);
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
		return bad(err);
	}
	{
		hav_drill *probe = hav_drill_create(&s.drill);
		if (!probe) {
			snprintf(err, ERRLEN, "%.200s: [drill]: a value is out of range at fs %g Hz",
				 scen, s.fs_hz);
			return bad(err);
		}
		hav_drill_destroy(probe);
	}
	/* the twin runs on "true" parameters; s.twin stays the nominal set a controller gets */
	struct truth tr;
	if (truth_make(&s, &tr, drift, s.duration_s) != 0)
		return bad("perturb: cannot perturb the scenario's twin");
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
	if (simulate(&s, &tr, tuner, p_set, 0.0, SCORE_FROM_S, &res, run_hook, &ro) != 0) {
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
	metrics_compute(&res, ev, nev, &m);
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
		metrics_json(&j, "score", &m, tuner == TUNER_ADAPTIVE);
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

/* ---- score ------------------------------------------------------------------------------ */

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
		if (!design_search(&s0->twin.plant, f, ratio, &lim, fl, 3, &best, &nc, &nf)) {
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
		s.pressure_pa = NAN;
		struct truth tr;
		if (truth_make(&s, &tr, 0.0, 0.0) != 0) {
			snprintf(err, ERRLEN, "sweep-25-60: cannot perturb the design for %g Hz", f);
			free(res.b);
			return -1;
		}
		double p_set = tuner == TUNER_PASSIVE ? passive_pressure(&s, &tr) : 0.0;
		ev[k] = k * seg;
		if (simulate(&s, &tr, tuner, p_set, k * seg, SCORE_STEADY_FROM_S, &res, NULL, NULL) !=
		    0) {
			snprintf(err, ERRLEN, "sweep-25-60: simulation failed");
			free(res.b);
			return -1;
		}
	}
	metrics_compute(&res, ev, nseg, m);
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
		if (simulate(s, tr, TUNER_PASSIVE, pa, 0.0, score_from_s, &r, NULL, NULL) != 0) {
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
		double q = pass_window(&env, i);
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
	if (load_scenario(score_set[si].name, argv0, &s, err) != 0)
		return -1;
	s.duration_s = score_set[si].duration_s * dscale;
	s.perturb = perturb;
	s.pressure_pa = NAN;
	hav_scenario_set_rate(&s, fs, seed >= 0 ? (uint64_t)seed : s.seed);
	if (!strcmp(score_set[si].name, "sweep-25-60"))
		return score_sweep(&s, tuner, perturb, m, err);
	struct truth tr;
	if (truth_make(&s, &tr, score_set[si].drift, s.duration_s) != 0) {
		snprintf(err, ERRLEN, "%s: cannot perturb the twin", score_set[si].name);
		return -1;
	}
	double p_set = tuner == TUNER_PASSIVE ? passive_pressure(&s, &tr) : 0.0;
	struct sim_result res = { 0 };
	if (simulate(&s, &tr, tuner, p_set, 0.0, score_set[si].score_from_s, &res, NULL, NULL) !=
	    0) {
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
	metrics_compute(&res, ev, nev, m);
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

static int cmd_score(int argc, char **argv)
{
	double fs = 10000.0, perturb = 0.2, dscale = 1.0;
	long seed = -1;
	const char *only = NULL;
	int json = 0;
	char err[ERRLEN];
	for (int i = 2; i < argc; i++) {
		const char *v;
		int r;
		if (is_help(argv[i])) {
			fputs(usage_score, stdout);
			return HAV_EXIT_OK;
		} else if (!strcmp(argv[i], "--json")) {
			json = 1;
		} else if ((v = optval(argc, argv, &i, "--scenarios"))) {
			only = v;
		} else if ((v = optval(argc, argv, &i, "--fs"))) {
			if (hav_cli_double(v, "--fs", 2000.0, 50000.0, &fs, err, ERRLEN))
				return bad(err);
		} else if ((r = sim_opt(argc, argv, &i, &seed, &perturb, err)) != 0) {
			if (r < 0)
				return bad(err);
		} else if ((v = optval(argc, argv, &i, "--duration-scale"))) {
			if (hav_cli_double(v, "--duration-scale", 0.1, 10.0, &dscale, err, ERRLEN))
				return bad(err);
		} else {
			snprintf(err, ERRLEN, "score: unknown option \"%s\" (see havsim score --help)",
				 argv[i]);
			return bad(err);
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
				return bad(err);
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
		hav_json_num(&j, "detune", opt_detune);
		if (seed >= 0)
			hav_json_int(&j, "seed", seed);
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
		for (size_t q = 0; q < sizeof order / sizeof order[0]; q++) {
			struct metrics m;
			if (score_one(argv[0], (int)k, order[q], fs, perturb, dscale, seed, &m, err) !=
			    0) {
				fprintf(stderr, "havsim: score: %s\n", err);
				return HAV_EXIT_FAIL;
			}
			if (json)
				metrics_json(&j, tuner_name[order[q]], &m, order[q] == TUNER_ADAPTIVE);
			else
				printf("%-12s %-9s %9.3f %9.3f %8.3f %8.3f %8.3f %8.1f %8.2f %9.2f "
				       "%6.3f\n", score_set[k].name, tuner_name[order[q]], m.pen_mean,
				       m.pen_p95, m.settle3, m.settle1, m.ahw, m.vapm, m.ripple,
				       m.t_pass_max_db, m.pass_ratio);
			fflush(stdout);
		}
		if (json)
			hav_json_end(&j);
	}
	if (json) {
		hav_json_end(&j);
		hav_json_end(&j);
	}
	return fflush(stdout) == 0 ? HAV_EXIT_OK : HAV_EXIT_FAIL;
}

int main(int argc, char **argv)
{
	if (argc < 2) {
		fputs(usage_main, stderr);
		return HAV_EXIT_USAGE;
	}
	if (is_help(argv[1])) {
		printf("%s\n%s", usage_main, usage_plant);
		return HAV_EXIT_OK;
	}
	if (!strcmp(argv[1], "sweep"))
		return cmd_sweep(argc, argv);
	if (!strcmp(argv[1], "design"))
		return cmd_design(argc, argv);
	if (!strcmp(argv[1], "run"))
		return cmd_run(argc, argv);
	if (!strcmp(argv[1], "score"))
		return cmd_score(argc, argv);
	fprintf(stderr, "havsim: unknown command \"%s\" (sweep, design, run, score; see havsim "
			"--help)\n",
		argv[1]);
	return HAV_EXIT_USAGE;
}
