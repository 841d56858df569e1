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

int cmd_sweep(int argc, char **argv)
{
	hav_plant_params p;
	hav_plant_params_default(&p);
	double pressure = 0.0, fmin = 5.0, fmax = 100.0, step = 0.5, amp = 0.5e-3;
	int json = 0;
	const char *plot = NULL;
	char err[ERRLEN];
	static const struct option opts[] = {
		SIM_HELP_LONGOPTS, SIM_PLANT_LONGOPTS, SIM_LONGOPT("f-min", OPT_F_MIN),
		SIM_LONGOPT("f-max", OPT_F_MAX), SIM_LONGOPT("step", OPT_STEP),
		SIM_LONGOPT("amplitude", OPT_AMPLITUDE), SIM_LONGOPT("plot", OPT_PLOT), { 0 },
	};
	const char *v;
	for (int c; (c = sim_getopt(argc, argv, opts, "sweep", &v, err)) != -1;) {
		int r = sim_plant_opt(c, v, &p, &pressure, err);
		if (r < 0 || c == '?')
			return sim_bad(err);
		if (r > 0)
			continue;
		if (c == 'h') {
			printf("%s\n%s", usage_sweep, sim_usage_plant);
			return HAV_EXIT_OK;
		} else if (c == OPT_JSON) {
			json = 1;
		} else if (c == OPT_F_MIN) {
			if (sim_positive(v, "--f-min", &fmin, err))
				return sim_bad(err);
		} else if (c == OPT_F_MAX) {
			if (sim_positive(v, "--f-max", &fmax, err))
				return sim_bad(err);
		} else if (c == OPT_STEP) {
			if (sim_positive(v, "--step", &step, err))
				return sim_bad(err);
		} else if (c == OPT_AMPLITUDE) {
			if (sim_nonneg(v, "--amplitude", &amp, err))
				return sim_bad(err);
		} else if (c == OPT_PLOT) {
			if (hav_plot_check_path(v, err, ERRLEN) < 0)
				return sim_bad(err);
			plot = v;
		}
	}
	if (sim_plant_finish(&p, err))
		return sim_bad(err);
	if (!(fmax > fmin))
		return sim_bad("--f-max: must be above --f-min");
	if ((fmax - fmin) / step > 1e6)
		return sim_bad("--step: too many points (at most 1e6)");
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

