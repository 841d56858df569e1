// SPDX-License-Identifier: MIT
// havsim design: a geometry and fluid whose f_I is a target frequency.
#include "havsim.h"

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

/* ---- design ----------------------------------------------------------------------------- */

/* thesis section 4.5: for each fluid and envelope, the port that puts f_I on the target for
 * the stiffness; here every (D1, Dp, L) on a grid gives its k = Meq3 w^2 / ratio, and the
 * feasible one with the deepest notch at the target wins (start-up margin first). Returns 1
 * when a candidate was found. */
int sim_design_search(const hav_plant_params *base, double target, double ratio,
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

/* what `havsim design` was asked */
struct design_args {
	hav_plant_params base; /* the fixed parts */
	double pressure, target;
	struct design_lim lim;
	const char *fluids;
	int json;
};

/* 0 = parsed, 1 = --help printed, -1 = bad usage (err set) */
static int design_parse(int argc, char **argv, struct design_args *d, char *err)
{
	static const struct option opts[] = {
		SIM_HELP_LONGOPTS, SIM_PLANT_LONGOPTS, SIM_LONGOPT("target-hz", OPT_TARGET_HZ),
		SIM_LONGOPT("k-min", OPT_K_MIN), SIM_LONGOPT("k-max", OPT_K_MAX),
		SIM_LONGOPT("max-housing-diameter", OPT_MAX_HOUSING_DIAMETER),
		SIM_LONGOPT("min-housing-diameter", OPT_MIN_HOUSING_DIAMETER),
		SIM_LONGOPT("min-port-diameter", OPT_MIN_PORT_DIAMETER),
		SIM_LONGOPT("min-port-length", OPT_MIN_PORT_LENGTH),
		SIM_LONGOPT("max-port-length", OPT_MAX_PORT_LENGTH),
		SIM_LONGOPT("amplitude", OPT_AMPLITUDE), SIM_LONGOPT("fluids", OPT_FLUIDS), { 0 },
	};
	const struct {
		int code;
		const char *name;
		double *dst;
	} nums[] = { { OPT_TARGET_HZ, "--target-hz", &d->target },
		     { OPT_K_MIN, "--k-min", &d->lim.kmin },
		     { OPT_K_MAX, "--k-max", &d->lim.kmax },
		     { OPT_MAX_HOUSING_DIAMETER, "--max-housing-diameter", &d->lim.d1max },
		     { OPT_MIN_HOUSING_DIAMETER, "--min-housing-diameter", &d->lim.d1min },
		     { OPT_MIN_PORT_DIAMETER, "--min-port-diameter", &d->lim.dpmin },
		     { OPT_MIN_PORT_LENGTH, "--min-port-length", &d->lim.lmin },
		     { OPT_MAX_PORT_LENGTH, "--max-port-length", &d->lim.lmax },
		     { OPT_AMPLITUDE, "--amplitude", &d->lim.amp } };
	const char *v;
	for (int c; (c = sim_getopt(argc, argv, opts, "design", &v, err)) != -1;) {
		int r = c == '?' ? -1 : sim_plant_opt(c, v, &d->base, &d->pressure, err);
		for (size_t k = 0; k < sizeof nums / sizeof nums[0] && r == 0; k++)
			if (nums[k].code == c)
				r = sim_positive(v, nums[k].name, nums[k].dst, err) ? -1 : 1;
		if (r < 0)
			return -1;
		if (r > 0)
			continue;
		if (c == 'h') {
			printf("%s\n%s", usage_design, sim_usage_plant);
			return 1;
		} else if (c == OPT_JSON) {
			d->json = 1;
		} else if (c == OPT_FLUIDS) {
			d->fluids = v;
		}
	}
	return 0;
}

/* the constraints must make sense together; 0 or -1 (err set) */
static int design_check(struct design_args *d, char *err)
{
	const struct design_lim *l = &d->lim;
	const char *why = isnan(d->target) ? "design: --target-hz F is required"
			  : !(l->kmax >= l->kmin) ? "--k-max: must be >= --k-min"
			  : !(l->d1max >= l->d1min)
				  ? "--max-housing-diameter: must be >= --min-housing-diameter"
			  : !(l->lmax >= l->lmin) ? "--max-port-length: must be >= --min-port-length"
			  : l->dpmin >= l->d1max
				  ? "--min-port-diameter: must be below --max-housing-diameter"
				  : NULL;
	if (why) {
		snprintf(err, ERRLEN, "%s", why);
		return -1;
	}
	/* the fixed parts must be valid on their own (masses, beta, type) */
	return sim_plant_finish(&d->base, err) ? -1 : 0;
}

/* --fluids: "all" or a comma-separated list; the count (at most 8), or -1 (err set) */
static int design_fluids(const char *fluids, const hav_fluid **fl, char *err)
{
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
				return -1;
			}
			fl[nfl++] = f;
		}
	}
	if (nfl == 0) {
		snprintf(err, ERRLEN, "--fluids: empty list");
		return -1;
	}
	return nfl;
}

/* the least |T| of the proposal around the target (NAN when the search fails) */
static void design_t_min(const struct cand *best, double ratio, double amp, double target,
			 double *tmin, double *ftmin)
{
	if (hav_plant_t_min_model(&best->p, ratio, amp, fmax(1.0, 0.3 * target), 3.0 * target,
				  tmin, ftmin) != 0 &&
	    !hav_plant_damping_given(&best->p))
		*tmin = *ftmin = NAN;
	if (hav_plant_damping_given(&best->p)) {
		hav_plant_coeffs c;
		hav_plant_coeffs_at(&best->p, ratio, target, amp, &c);
		hav_plant_t_min(&c, fmax(1.0, 0.3 * target), 3.0 * target, tmin, ftmin);
	}
}

/* what a proposal is, for the report */
struct design_report {
	const struct cand *best;
	double fi, tmin, ftmin;
	long ncand, nfeas;
};

static void design_json(const struct design_args *d, const struct design_report *r)
{
	const struct cand *best = r->best;
	hav_plant_masses m;
	hav_plant_masses_get(&best->p, &m);
	hav_json j;
	hav_json_init(&j, stdout);
	hav_json_obj(&j, NULL);
	hav_json_num(&j, "target_hz", d->target);
	hav_json_num(&j, "port_diameter_m", best->p.port_diameter);
	hav_json_num(&j, "housing_diameter_m", best->p.housing_diameter);
	hav_json_num(&j, "port_length_m", best->p.port_length);
	hav_json_str(&j, "fluid", best->fluid);
	hav_json_num(&j, "density_kg_m3", best->p.density);
	hav_json_num(&j, "viscosity_pa_s", best->p.viscosity);
	hav_json_num(&j, "stiffness_n_m", best->k);
	hav_json_num(&j, "f_i_hz", r->fi);
	hav_json_num(&j, "f_mt_hz", best->fmt);
	hav_json_num(&j, "t_at_target", best->t_target);
	hav_json_num(&j, "t_min", r->tmin);
	hav_json_num(&j, "f_t_min_hz", r->ftmin);
	hav_json_num(&j, "c1_n_s_m", best->c1);
	hav_json_num(&j, "c3_n_s_m", best->c3);
	hav_json_str(&j, "damping", hav_plant_damping_given(&best->p) ? "given" : "modelled");
	hav_json_num(&j, "area_ratio", m.area_ratio);
	hav_json_num(&j, "m2_kg", m.m2);
	hav_json_num(&j, "meq1_kg", m.meq1);
	hav_json_num(&j, "meq3_kg", m.meq3);
	hav_json_num(&j, "gamma", sqrt(m.meq3 / m.meq1));
	hav_json_bool(&j, "start_up_margin", best->margin);
	hav_json_int(&j, "candidates", r->ncand);
	hav_json_int(&j, "feasible", r->nfeas);
	hav_json_obj(&j, "constraints");
	hav_json_num(&j, "k_min_n_m", d->lim.kmin);
	hav_json_num(&j, "k_max_n_m", d->lim.kmax);
	hav_json_num(&j, "max_housing_diameter_m", d->lim.d1max);
	hav_json_num(&j, "min_port_length_m", d->lim.lmin);
	hav_json_num(&j, "max_port_length_m", d->lim.lmax);
	hav_json_num(&j, "amplitude_m", d->lim.amp);
	hav_json_num(&j, "pressure_pa", d->pressure);
	hav_json_end(&j);
	hav_json_end(&j);
}

static void design_text(const struct design_args *d, const struct design_report *r)
{
	const struct cand *best = r->best;
	printf("target %.3f Hz: port %.1f mm x %.1f mm long, housing %.1f mm, %s "
	       "(%.0f kg/m^3), k %.0f N/m\n", d->target, best->p.port_diameter * 1e3,
	       best->p.port_length * 1e3, best->p.housing_diameter * 1e3, best->fluid,
	       best->p.density, best->k);
	printf("f_I %.3f Hz, f_MT %.3f Hz%s, |T(target)| %.4f, T_min %.4f at %.3f Hz, "
	       "Ceq1 %.4g Ceq3 %.4g N*s/m (%ld feasible of %ld)\n", r->fi, best->fmt,
	       best->margin ? "" : " (below the 1.3 f_MT start-up margin)", best->t_target,
	       r->tmin, r->ftmin, best->c1, best->c3, r->nfeas, r->ncand);
}

int cmd_design(int argc, char **argv)
{
	struct design_args d = {
		.pressure = 0.0, .target = NAN,
		.lim = { .kmin = 100e3, .kmax = 300e3, .d1min = 0.040, .d1max = 0.090,
			 .dpmin = 0.005, .lmin = 0.010, .lmax = 0.060, .amp = 0.5e-3 },
		.fluids = "water,water-mix,spirits",
	};
	hav_plant_params_default(&d.base);
	char err[ERRLEN];
	int prc = design_parse(argc, argv, &d, err);
	if (prc != 0)
		return prc > 0 ? HAV_EXIT_OK : sim_bad(err);
	if (design_check(&d, err))
		return sim_bad(err);
	const hav_fluid *fl[8];
	int nfl = design_fluids(d.fluids, fl, err);
	if (nfl < 0)
		return sim_bad(err);
	hav_actuator_params act;
	hav_actuator_params_default(&act);
	double ratio = hav_actuator_ratio(&act, d.pressure);
	struct cand best = { 0 };
	struct design_report r = { .best = &best };
	if (!sim_design_search(&d.base, d.target, ratio, &d.lim, fl, nfl, &best, &r.ncand,
			       &r.nfeas)) {
		fprintf(stderr, "havsim: design: no geometry meets the constraints (k %g-%g N/m, "
				"D1 <= %g m, L %g-%g m)\n", d.lim.kmin, d.lim.kmax, d.lim.d1max,
			d.lim.lmin, d.lim.lmax);
		return HAV_EXIT_FAIL;
	}
	design_t_min(&best, ratio, d.lim.amp, d.target, &r.tmin, &r.ftmin);
	r.fi = hav_plant_f_i_model(&best.p, ratio);
	if (d.json)
		design_json(&d, &r);
	else
		design_text(&d, &r);
	return fflush(stdout) == 0 ? HAV_EXIT_OK : HAV_EXIT_FAIL;
}
