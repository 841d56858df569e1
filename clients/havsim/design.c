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

int cmd_design(int argc, char **argv)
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
		int r = sim_plant_opt(argc, argv, &i, &base, &pressure, err);
		if (r < 0)
			return sim_bad(err);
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
			if ((v = sim_optval(argc, argv, &i, nums[k].name))) {
				if (sim_positive(v, nums[k].name, nums[k].dst, err))
					return sim_bad(err);
				done = 1;
			}
		if (done)
			continue;
		if (sim_is_help(argv[i])) {
			printf("%s\n%s", usage_design, sim_usage_plant);
			return HAV_EXIT_OK;
		} else if (!strcmp(argv[i], "--json")) {
			json = 1;
		} else if ((v = sim_optval(argc, argv, &i, "--fluids"))) {
			fluids = v;
		} else {
			snprintf(err, ERRLEN,
				 "design: unknown option \"%s\" (see havsim design --help)", argv[i]);
			return sim_bad(err);
		}
	}
	if (isnan(target))
		return sim_bad("design: --target-hz F is required");
	if (!(kmax >= kmin))
		return sim_bad("--k-max: must be >= --k-min");
	if (!(d1max >= d1min))
		return sim_bad("--max-housing-diameter: must be >= --min-housing-diameter");
	if (!(lmax >= lmin))
		return sim_bad("--max-port-length: must be >= --min-port-length");
	if (dpmin >= d1max)
		return sim_bad("--min-port-diameter: must be below --max-housing-diameter");
	/* the fixed parts must be valid on their own (masses, beta, type) */
	if (sim_plant_finish(&base, err))
		return sim_bad(err);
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
				return sim_bad(err);
			}
			fl[nfl++] = f;
		}
	}
	if (nfl == 0)
		return sim_bad("--fluids: empty list");
	hav_actuator_params act;
	hav_actuator_params_default(&act);
	double ratio = hav_actuator_ratio(&act, pressure);
	struct design_lim lim = { kmin, kmax, d1min, d1max, dpmin, lmin, lmax, amp };
	struct cand best = { 0 };
	long ncand = 0, nfeas = 0;
	int have = sim_design_search(&base, target, ratio, &lim, fl, nfl, &best, &ncand, &nfeas);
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

