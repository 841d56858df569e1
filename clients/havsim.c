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
#include "plant.h"
#include "recording.h"
#include "scenario.h"
#include "twin.h"

#define ERRLEN 320

static const char *usage_main =
	"usage: havsim sweep  [--json] [plant options] [--f-min HZ] [--f-max HZ] [--step HZ]\n"
	"                     [--amplitude M]\n"
	"       havsim design [--json] --target-hz F [constraints] [plant options]\n"
	"       havsim run    --scenario NAME|FILE --out FILE [--tuner off|passive|stiff]\n"
	"                     [--seed N] [--duration S] [--fs HZ] [--pressure PA] [--perturb X]\n"
	"                     [--json]\n"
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
	"  --amplitude M   base displacement amplitude for the modelled damping [0.0005]\n";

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
	"  --tuner off|passive|stiff  off: no air pressure (f_I at its 0 Pa value); passive: the\n"
	"                         fixed pressure of [run] pressure or --pressure, else the one the\n"
	"                         nominal map gives for the scenario's f_op; stiff: switch-off\n"
	"                         state [passive]\n"
	"  --seed N --duration S --fs HZ   override the scenario's [run] values\n"
	"  --pressure PA          passive pressure\n"
	"  --perturb X            true-vs-nominal parameter spread 0..0.5 (scenario's perturb)\n"
	"  --json                 print a JSON summary\n";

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
			double f = fmin + step * (double)i;
			hav_plant_coeffs c;
			hav_plant_coeffs_at(&p, ratio, f, amp, &c);
			double complex t = hav_plant_transmissibility(&c, f);
			hav_json_obj(&j, NULL);
			hav_json_num(&j, "f_hz", f);
			hav_json_num(&j, "mag", cabs(t));
			hav_json_num(&j, "phase_deg", carg(t) * 180.0 / M_PI);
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
		for (size_t i = 0; i < n; i++) {
			double f = fmin + step * (double)i;
			hav_plant_coeffs c;
			hav_plant_coeffs_at(&p, ratio, f, amp, &c);
			double complex t = hav_plant_transmissibility(&c, f);
			printf("%10.3f %10.5f %10.3f\n", f, cabs(t), carg(t) * 180.0 / M_PI);
		}
	}
	return fflush(stdout) == 0 ? HAV_EXIT_OK : HAV_EXIT_FAIL;
}

/* ---- design ----------------------------------------------------------------------------- */

struct cand {
	hav_plant_params p;
	const char *fluid;
	double k, t_target, fmt, c1, c3;
	int margin;
};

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
	double w = 2 * M_PI * target;
	struct cand best = { 0 };
	int have = 0;
	long ncand = 0, nfeas = 0;
	/* thesis section 4.5: for each fluid and envelope, the port that puts f_I on the target
	 * for the stiffness; here every (D1, Dp, L) on a grid gives its k = Meq3 w^2, and the
	 * feasible one with the deepest notch at the target wins */
	for (int q = 0; q < nfl; q++)
		for (double d1 = d1min; d1 <= d1max + 1e-12; d1 += 0.0025)
			for (double dp = dpmin; dp < 0.9 * d1; dp += 0.0005)
				for (double l = lmin; l <= lmax + 1e-12; l += 0.0025) {
					hav_plant_params p = base;
					p.density = fl[q]->density;
					p.viscosity = fl[q]->viscosity;
					p.housing_diameter = d1;
					p.port_diameter = dp;
					p.port_length = l;
					hav_plant_masses m;
					ncand++;
					if (hav_plant_masses_get(&p, &m) != 0)
						continue;
					double k0 = m.meq3 * w * w / ratio;
					if (k0 < kmin || k0 > kmax)
						continue;
					p.stiffness = k0;
					p.stiffness_ref_hz = target;
					hav_plant_coeffs c;
					if (hav_plant_coeffs_at(&p, ratio, target, amp, &c) != 0)
						continue;
					nfeas++;
					double t = cabs(hav_plant_transmissibility(&c, target));
					double fmt = hav_plant_f_mt(&c);
					int margin = target >= 1.3 * fmt;
					if (!have || margin > best.margin ||
					    (margin == best.margin && t < best.t_target)) {
						best = (struct cand){ p,      fl[q]->name, k0,
								      t,      fmt,         c.c1,
								      c.c3,   margin };
						have = 1;
					}
				}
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

/* ---- run -------------------------------------------------------------------------------- */

enum tuner { TUNER_OFF, TUNER_PASSIVE, TUNER_STIFF };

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

static int cmd_run(int argc, char **argv)
{
	const char *scen = NULL, *out = NULL, *tuner_s = "passive";
	double duration = NAN, fs = NAN, pressure = NAN, perturb = NAN;
	long seed = -1;
	int json = 0;
	char err[ERRLEN];
	for (int i = 2; i < argc; i++) {
		const char *v;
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
		} else if ((v = optval(argc, argv, &i, "--seed"))) {
			if (hav_cli_long(v, "--seed", 0, 0x7fffffffL, &seed, err, ERRLEN))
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
		} else if ((v = optval(argc, argv, &i, "--perturb"))) {
			if (hav_cli_double(v, "--perturb", 0.0, 0.5, &perturb, err, ERRLEN))
				return bad(err);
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
	if (!strcmp(tuner_s, "off"))
		tuner = TUNER_OFF;
	else if (!strcmp(tuner_s, "passive"))
		tuner = TUNER_PASSIVE;
	else if (!strcmp(tuner_s, "stiff"))
		tuner = TUNER_STIFF;
	else {
		snprintf(err, ERRLEN, "--tuner: \"%s\" is not off, passive or stiff", tuner_s);
		return bad(err);
	}
	char path[1024];
	if (hav_scenario_resolve(scen, argv[0], path, sizeof path) != 0) {
		snprintf(err, ERRLEN, "--scenario: unknown scenario \"%s\" (no such name in "
				      "scenarios/ and no such file)", scen);
		return bad(err);
	}
	hav_scenario s;
	hav_scenario_default(&s);
	if (hav_scenario_load(path, &s, err, ERRLEN) != 0)
		return bad(err);
	if (!isnan(duration))
		s.duration_s = duration;
	if (!isnan(perturb))
		s.perturb = perturb;
	hav_scenario_set_rate(&s, isnan(fs) ? s.fs_hz : fs, seed >= 0 ? (uint64_t)seed : s.seed);
	char why[200];
	if (hav_twin_params_check(&s.twin, why, sizeof why) != 0) {
		snprintf(err, ERRLEN, "%s", why);
		return bad(err);
	}
	double p_set = 0.0;
	if (tuner == TUNER_PASSIVE)
		p_set = !isnan(pressure) ? pressure
			: !isnan(s.pressure_pa) ? s.pressure_pa
			: hav_scenario_pressure_for(&s, s.drill.f_op_hz);
	else if (tuner == TUNER_STIFF)
		p_set = s.twin.actuator.off;
	/* the twin runs on "true" parameters; s.twin stays the nominal set a controller gets */
	hav_twin_params truth;
	if (hav_twin_params_perturb(&s.twin, s.seed, s.perturb, &truth) != 0)
		return bad("perturb: cannot perturb the scenario's twin");
	truth.pressure_pa = p_set;
	truth.excitation_hz = s.drill.f_op_hz;
	hav_drill *drill = hav_drill_create(&s.drill);
	if (!drill) {
		snprintf(err, ERRLEN, "%.200s: [drill]: a value is out of range at fs %g Hz", path,
			 s.fs_hz);
		return bad(err);
	}
	hav_twin *twin = hav_twin_create(&truth);
	int rc = HAV_EXIT_FAIL;
	size_t blk = (size_t)fmax(1.0, round(s.fs_hz / 100.0));
	double *acc = malloc(3 * blk * sizeof *acc), *finst = malloc(blk * sizeof *finst);
	double *fsm = malloc(blk * sizeof *fsm);
	hav_twin_out *o = malloc(blk * sizeof *o);
	float *frames = malloc(HAV_CH_COUNT * blk * sizeof *frames);
	char fop_path[1100];
	snprintf(fop_path, sizeof fop_path, "%s.fop.csv", out);
	FILE *fop = NULL;
	hav_recording_writer *w = NULL;
	if (!twin || !acc || !finst || !fsm || !o || !frames) {
		fprintf(stderr, "havsim: run: out of memory\n");
		goto done;
	}
	const int chans[HAV_CH_COUNT] = { HAV_CH_X, HAV_CH_Y, HAV_CH_Z,
					  HAV_CH_BODY_X, HAV_CH_BODY_Y, HAV_CH_BODY_Z };
	w = hav_recording_writer_open(out, s.fs_hz, chans, HAV_CH_COUNT, 0.0, err, ERRLEN);
	if (!w) {
		fprintf(stderr, "havsim: %s\n", err);
		goto done;
	}
	fop = fopen(fop_path, "w");
	if (!fop) {
		fprintf(stderr, "havsim: %s: cannot create (%s)\n", fop_path, strerror(errno));
		goto done;
	}
	fprintf(fop, "t_s,f_op_hz,f_inst_hz,pressure_pa,f_i_hz\n");
	size_t total = (size_t)llround(s.duration_s * s.fs_hz), doneN = 0;
	run_tuner tun = { &p_set, tuner_hold };
	size_t nprev = 0;
	while (doneN < total) {
		size_t n = total - doneN < blk ? total - doneN : blk;
		hav_drill_execute(drill, acc, finst, fsm, n);
		/* structural damping beta k / w at the drill's current frequency (idle: f_I) */
		hav_twin_set_excitation_hz(twin, fsm[0] > 1.0 ? fsm[0] : 0.0);
		double cmd = tun.step(tun.ctx, nprev ? o : NULL, nprev, s.fs_hz,
				      (double)doneN / s.fs_hz, fsm[0]);
		if (!isnan(cmd))
			hav_twin_set_pressure(twin, cmd);
		hav_twin_execute(twin, acc, o, n);
		nprev = n;
		for (size_t i = 0; i < n; i++)
			memcpy(frames + HAV_CH_COUNT * i, o[i].accel, sizeof o[i].accel);
		if (hav_recording_writer_write(w, frames, n) != 0) {
			fprintf(stderr, "havsim: %s: write failed\n", out);
			goto done;
		}
		double fi_mean = 0.0;
		for (size_t i = 0; i < n; i++)
			fi_mean += finst[i];
		hav_twin_state st;
		hav_twin_state_get(twin, &st);
		fprintf(fop, "%.6f,%.6f,%.6f,%.3f,%.6f\n", (double)doneN / s.fs_hz, fsm[0],
			fi_mean / (double)n, st.pressure_pa, st.f_i_hz);
		doneN += n;
	}
	int wrc = hav_recording_writer_close(w);
	w = NULL;
	int frc = fclose(fop);
	fop = NULL;
	if (wrc != 0 || frc != 0) {
		fprintf(stderr, "havsim: %s: cannot finish writing\n", wrc ? out : fop_path);
		goto done;
	}
	hav_twin_state st;
	hav_twin_state_get(twin, &st);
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
		hav_json_num(&j, "f_op_hz", s.drill.f_op_hz);
		hav_json_num(&j, "f_i_hz_end", st.f_i_hz);
		hav_json_num(&j, "f_mt_hz_end", st.f_mt_hz);
		hav_json_end(&j);
	} else {
		printf("%s: %s, tuner %s, %.1f s at %g Hz, pressure %.1f Pa (f_I %.2f Hz); track %s\n",
		       out, s.name, tuner_s, (double)total / s.fs_hz, s.fs_hz, p_set, st.f_i_hz,
		       fop_path);
	}
	rc = fflush(stdout) == 0 ? HAV_EXIT_OK : HAV_EXIT_FAIL;
done:
	if (w)
		hav_recording_writer_close(w);
	if (fop)
		fclose(fop);
	free(frames);
	free(o);
	free(fsm);
	free(finst);
	free(acc);
	hav_twin_destroy(twin);
	hav_drill_destroy(drill);
	return rc;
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
	fprintf(stderr, "havsim: unknown command \"%s\" (sweep, design, run; see havsim --help)\n",
		argv[1]);
	return HAV_EXIT_USAGE;
}
