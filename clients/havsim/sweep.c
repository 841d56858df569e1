// SPDX-License-Identifier: MIT
// havsim sweep: the transmissibility of a plant over frequency.
#include "havsim.h"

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

/* ---- sweep ------------------------------------------------------------------------------ */

/* what `havsim sweep` was asked */
struct sweep_args {
	hav_plant_params p;
	double pressure, fmin, fmax, step, amp;
	const char *plot;
	int json;
};

/* 0 = parsed and checked, 1 = --help printed, -1 = bad usage (err set) */
static int sweep_parse(int argc, char **argv, struct sweep_args *a, char *err)
{
	static const struct option opts[] = {
		SIM_HELP_LONGOPTS, SIM_PLANT_LONGOPTS, SIM_LONGOPT("f-min", OPT_F_MIN),
		SIM_LONGOPT("f-max", OPT_F_MAX), SIM_LONGOPT("step", OPT_STEP),
		SIM_LONGOPT("amplitude", OPT_AMPLITUDE), SIM_LONGOPT("plot", OPT_PLOT), { 0 },
	};
	const char *v;
	for (int c; (c = sim_getopt(argc, argv, opts, "sweep", &v, err)) != -1;) {
		int r = sim_plant_opt(c, v, &a->p, &a->pressure, err);
		if (r < 0 || c == '?')
			return -1;
		if (r > 0)
			continue;
		if (c == 'h') {
			printf("%s\n%s", usage_sweep, sim_usage_plant);
			return 1;
		} else if (c == OPT_JSON) {
			a->json = 1;
		} else if (c == OPT_F_MIN) {
			if (sim_positive(v, "--f-min", &a->fmin, err))
				return -1;
		} else if (c == OPT_F_MAX) {
			if (sim_positive(v, "--f-max", &a->fmax, err))
				return -1;
		} else if (c == OPT_STEP) {
			if (sim_positive(v, "--step", &a->step, err))
				return -1;
		} else if (c == OPT_AMPLITUDE) {
			if (sim_nonneg(v, "--amplitude", &a->amp, err))
				return -1;
		} else if (c == OPT_PLOT) {
			if (hav_plot_check_path(v, err, ERRLEN) < 0)
				return -1;
			a->plot = v;
		}
	}
	if (sim_plant_finish(&a->p, err))
		return -1;
	if (!(a->fmax > a->fmin)) {
		snprintf(err, ERRLEN, "--f-max: must be above --f-min");
		return -1;
	}
	if ((a->fmax - a->fmin) / a->step > 1e6) {
		snprintf(err, ERRLEN, "--step: too many points (at most 1e6)");
		return -1;
	}
	return 0;
}

/* the plant's figures at the pressure, and |T| and its phase at every frequency */
struct sweep_report {
	hav_plant_masses m;
	int given;                    /* damping given (--c1/--c3), not modelled */
	double ratio, fi, fmt, k;     /* stiffness ratio of the pressure; f_I, f_MT; k at f_I */
	double tmin, ftmin;
	hav_plant_coeffs cmin;        /* the coefficients at T_min */
	size_t n;
	double *fr, *mag, *ph;
};

/* the figures and the curve: 0 or -1 (reported); r's arrays are the caller's to free */
static int sweep_run(const struct sweep_args *a, struct sweep_report *r)
{
	const hav_plant_params *p = &a->p;
	hav_actuator_params act;
	hav_actuator_params_default(&act);
	r->ratio = hav_actuator_ratio(&act, a->pressure);
	hav_plant_masses_get(p, &r->m);
	r->given = hav_plant_damping_given(p);
	r->fi = hav_plant_f_i_model(p, r->ratio);
	r->fmt = hav_plant_f_mt_model(p, r->ratio);
	r->k = hav_plant_stiffness_at(p, r->fi) * r->ratio;
	/* per-frequency coefficients: modelled damping and k(f) (both fixed when given/slope 0) */
	if (hav_plant_t_min_model(p, r->ratio, a->amp, a->fmin, a->fmax, &r->tmin,
				  &r->ftmin) != 0) {
		fprintf(stderr, "havsim: sweep: minimum search failed\n");
		return -1;
	}
	hav_plant_coeffs_at(p, r->ratio, r->ftmin, a->amp, &r->cmin);
	r->n = (size_t)floor((a->fmax - a->fmin) / a->step + 1e-9) + 1;
	r->fr = malloc(r->n * sizeof *r->fr);
	r->mag = malloc(r->n * sizeof *r->mag);
	r->ph = malloc(r->n * sizeof *r->ph);
	if (!r->fr || !r->mag || !r->ph) {
		fprintf(stderr, "havsim: sweep: out of memory\n");
		return -1;
	}
	for (size_t i = 0; i < r->n; i++) {
		hav_plant_coeffs c;
		r->fr[i] = a->fmin + a->step * (double)i;
		hav_plant_coeffs_at(p, r->ratio, r->fr[i], a->amp, &c);
		double complex t = hav_plant_transmissibility(&c, r->fr[i]);
		r->mag[i] = cabs(t);
		r->ph[i] = carg(t) * 180.0 / M_PI;
	}
	return 0;
}

/* --plot: |T| and its phase with f_I and f_MT marked; an exit code */
static int sweep_plot(const struct sweep_args *a, const struct sweep_report *r)
{
	hav_plot_sweep ps = {
		.title = "havsim sweep: transmissibility handle / drill", .f_hz = r->fr,
		.mag = r->mag, .phase_deg = r->ph, .n = r->n, .f_i_hz = r->fi, .f_mt_hz = r->fmt,
	};
	char err[ERRLEN];
	int prc = hav_plot_sweep_page(a->plot, &ps, err, ERRLEN);
	if (prc < 0) {
		fprintf(stderr, "havsim: %s\n", err);
		return prc == -EINVAL ? HAV_EXIT_USAGE : HAV_EXIT_FAIL;
	}
	return HAV_EXIT_OK;
}

static void sweep_json(const struct sweep_args *a, const struct sweep_report *r)
{
	const hav_plant_params *p = &a->p;
	hav_json j;
	hav_json_init(&j, stdout);
	hav_json_obj(&j, NULL);
	hav_json_str(&j, "type", p->type == HAV_PLANT_TYPE_A ? "A" : "B");
	hav_json_num(&j, "f_i_hz", r->fi);
	hav_json_num(&j, "f_mt_hz", r->fmt);
	hav_json_num(&j, "t_min", r->tmin);
	hav_json_num(&j, "f_t_min_hz", r->ftmin);
	hav_json_num(&j, "m2_kg", r->m.m2);
	hav_json_num(&j, "m1_kg", r->m.m1);
	hav_json_num(&j, "meq1_kg", r->m.meq1);
	hav_json_num(&j, "meq3_kg", r->m.meq3);
	hav_json_num(&j, "area_ratio", r->m.area_ratio);
	hav_json_num(&j, "gamma", sqrt(r->m.meq3 / r->m.meq1));
	hav_json_num(&j, "k_n_m", r->k);
	hav_json_str(&j, "stiffness", p->stiffness > 0.0 ? "given" : "ring");
	hav_json_num(&j, "pressure_pa", a->pressure);
	hav_json_num(&j, "k_ratio", r->ratio);
	hav_json_str(&j, "damping", r->given ? "given" : "modelled");
	hav_json_num(&j, "c1_n_s_m", r->cmin.c1);
	hav_json_num(&j, "c3_n_s_m", r->cmin.c3);
	hav_json_num(&j, "amplitude_m", r->given ? NAN : a->amp);
	hav_json_arr(&j, "points");
	for (size_t i = 0; i < r->n; i++) {
		hav_json_obj(&j, NULL);
		hav_json_num(&j, "f_hz", r->fr[i]);
		hav_json_num(&j, "mag", r->mag[i]);
		hav_json_num(&j, "phase_deg", r->ph[i]);
		hav_json_end(&j);
	}
	hav_json_end(&j);
	hav_json_end(&j);
}

static void sweep_text(const struct sweep_args *a, const struct sweep_report *r)
{
	printf("type %s, R = %.4g, m2 = %.4g kg, Meq1 = %.4g kg, Meq3 = %.4g kg, k = %.4g N/m\n",
	       a->p.type == HAV_PLANT_TYPE_A ? "A" : "B", r->m.area_ratio, r->m.m2, r->m.meq1,
	       r->m.meq3, r->k);
	printf("f_I = %.3f Hz, f_MT = %.3f Hz, T_min = %.4f at %.3f Hz, damping %s "
	       "(Ceq1 %.4g, Ceq3 %.4g N*s/m at T_min)\n", r->fi, r->fmt, r->tmin, r->ftmin,
	       r->given ? "given" : "modelled", r->cmin.c1, r->cmin.c3);
	printf("%10s %10s %10s\n", "f_hz", "|T|", "phase_deg");
	for (size_t i = 0; i < r->n; i++)
		printf("%10.3f %10.5f %10.3f\n", r->fr[i], r->mag[i], r->ph[i]);
}

int cmd_sweep(int argc, char **argv)
{
	struct sweep_args a = { .pressure = 0.0, .fmin = 5.0, .fmax = 100.0, .step = 0.5,
				.amp = 0.5e-3 };
	hav_plant_params_default(&a.p);
	char err[ERRLEN];
	int prc = sweep_parse(argc, argv, &a, err);
	if (prc != 0)
		return prc > 0 ? HAV_EXIT_OK : sim_bad(err);
	struct sweep_report r = { 0 };
	int rc = HAV_EXIT_FAIL;
	if (sweep_run(&a, &r) != 0)
		goto done;
	if (a.plot && (rc = sweep_plot(&a, &r)) != HAV_EXIT_OK)
		goto done;
	if (a.json)
		sweep_json(&a, &r);
	else
		sweep_text(&a, &r);
	rc = fflush(stdout) == 0 ? HAV_EXIT_OK : HAV_EXIT_FAIL;
done:
	free(r.fr);
	free(r.mag);
	free(r.ph);
	return rc;
}
