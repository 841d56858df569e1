// SPDX-License-Identifier: MIT
// havsim: sweep and design liquid-inertia absorbers, and run the drill + absorber twin.
#include "havsim.h"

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

const char *sim_usage_plant =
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

int sim_bad(const char *msg)
{
	fprintf(stderr, "havsim: %s\n", msg);
	return HAV_EXIT_USAGE;
}

int sim_positive(const char *v, const char *what, double *out, char *err)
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

int sim_nonneg(const char *v, const char *what, double *out, char *err)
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

double sim_detune = 0.0;
double sim_valve_band = -1.0;
double sim_valve_hold = -1.0;
double sim_tuner_span = 0.0;

/* The options `run` and `score` share: --seed N, --perturb X, --detune X, --valve-band X,
 * --valve-hold S and --tuner-span S (the adaptive tuner's, globals). 1 when code was one, 0
 * when not, -1 with err. */
int sim_common_opt(int code, const char *v, long *seed, double *perturb, char *err)
{
	switch (code) {
	case OPT_SEED:
		return hav_cli_long(v, "--seed", 0, 0x7fffffffL, seed, err, ERRLEN) ? -1 : 1;
	case OPT_PERTURB:
		return hav_cli_double(v, "--perturb", 0.0, 0.5, perturb, err, ERRLEN) ? -1 : 1;
	case OPT_DETUNE:
		if (!strcmp(v, "auto")) {
			sim_detune = 0.0;
			return 1;
		}
		return hav_cli_double(v, "--detune", 0.8, 1.1, &sim_detune, err, ERRLEN) ? -1 : 1;
	case OPT_VALVE_BAND:
		return hav_cli_double(v, "--valve-band", 0.0, 0.2, &sim_valve_band, err, ERRLEN) ? -1
														  : 1;
	case OPT_VALVE_HOLD:
		return hav_cli_double(v, "--valve-hold", 0.0, 10.0, &sim_valve_hold, err, ERRLEN) ? -1
														  : 1;
	case OPT_TUNER_SPAN:
		if (hav_cli_double(v, "--tuner-span", -INFINITY, INFINITY, &sim_tuner_span, err,
				   ERRLEN))
			return -1;
		if (!(sim_tuner_span == 0.0 || (sim_tuner_span >= 0.01 && sim_tuner_span <= 1.0))) {
			snprintf(err, ERRLEN, "--tuner-span: %s is neither 0 nor 0.01 to 1 s", v);
			return -1;
		}
		return 1;
	default:
		return 0;
	}
}

/* the numeric plant options: where the value goes (PRESSURE: the caller's pressure) and
 * whether it must be > 0 (else >= 0) */
#define PRESSURE ((size_t)-1)
static const struct {
	int code;
	const char *name;
	size_t off;
	int pos;
} plant_nums[] = {
	{ OPT_PORT_DIAMETER, "--port-diameter", offsetof(hav_plant_params, port_diameter), 1 },
	{ OPT_HOUSING_DIAMETER, "--housing-diameter", offsetof(hav_plant_params, housing_diameter),
	  1 },
	{ OPT_PORT_LENGTH, "--port-length", offsetof(hav_plant_params, port_length), 1 },
	{ OPT_DENSITY, "--density", offsetof(hav_plant_params, density), 1 },
	{ OPT_VISCOSITY, "--viscosity", offsetof(hav_plant_params, viscosity), 1 },
	{ OPT_HANDLE_MASS, "--handle-mass", offsetof(hav_plant_params, handle_mass), 1 },
	{ OPT_HAND_MASS, "--hand-mass", offsetof(hav_plant_params, hand_mass), 0 },
	{ OPT_DIAPHRAGM_STIFFNESS, "--diaphragm-stiffness",
	  offsetof(hav_plant_params, diaphragm_stiffness), 0 },
	{ OPT_STIFFNESS_SLOPE, "--stiffness-slope", offsetof(hav_plant_params, stiffness_slope),
	  0 },
	{ OPT_STIFFNESS_REF, "--stiffness-ref", offsetof(hav_plant_params, stiffness_ref_hz), 1 },
	{ OPT_C1, "--c1", offsetof(hav_plant_params, c1), 1 },
	{ OPT_C3, "--c3", offsetof(hav_plant_params, c3), 1 },
	{ OPT_BETA, "--beta", offsetof(hav_plant_params, beta), 0 },
	{ OPT_PRESSURE, "--pressure", PRESSURE, 0 },
};

static int plant_choice(int code, const char *v, hav_plant_params *p, char *err)
{
	if (code == OPT_STIFFNESS) {
		if (!strcmp(v, "ring")) {
			p->stiffness = 0.0;
			return 1;
		}
		return sim_positive(v, "--stiffness", &p->stiffness, err) ? -1 : 1;
	}
	if (code == OPT_TYPE) {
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
	if (code == OPT_FLUID) {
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

/* 1 = code was a plant option (value stored), 0 = not a plant option, -1 = bad value (err) */
int sim_plant_opt(int code, const char *v, hav_plant_params *p, double *pressure, char *err)
{
	for (size_t k = 0; k < sizeof plant_nums / sizeof plant_nums[0]; k++) {
		if (plant_nums[k].code != code)
			continue;
		double *dst = plant_nums[k].off == PRESSURE
				      ? pressure
				      : (double *)(void *)((char *)p + plant_nums[k].off);
		int rc = plant_nums[k].pos ? sim_positive(v, plant_nums[k].name, dst, err)
					   : sim_nonneg(v, plant_nums[k].name, dst, err);
		return rc ? -1 : 1;
	}
	return plant_choice(code, v, p, err);
}

int sim_getopt(int argc, char **argv, const struct option *opts, const char *cmd,
	       const char **val, char *err)
{
	int at = optind;
	int c = getopt_long(argc, argv, "+:h", opts, NULL);
	*val = optarg;
	if (c == ':') {
		*val = "";
		return optopt;
	}
	if (c == -1 && optind < argc) {
		at = optind;
		c = '?';
	}
	if (c == '?')
		snprintf(err, ERRLEN, "%s: unknown option \"%s\" (see havsim %s --help)", cmd,
			 argv[at], cmd);
	return c;
}

int sim_plant_finish(hav_plant_params *p, char *err)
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

int main(int argc, char **argv)
{
	opterr = 0; /* sim_getopt words the errors */
	optind = 2; /* the sub-command's options follow its name */
	if (argc < 2) {
		fputs(usage_main, stderr);
		return HAV_EXIT_USAGE;
	}
	if (is_help(argv[1])) {
		printf("%s\n%s", usage_main, sim_usage_plant);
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
