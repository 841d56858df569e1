// SPDX-License-Identifier: MIT
// Scenario files (INI): drill excitation profile plus twin settings for havsim run and havd --sim.
#include "scenario.h"

#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <unistd.h>

#include "cli.h"
#include "inifile.h"
#include "recording.h"

#ifndef HAV_DATADIR
#define HAV_DATADIR "/usr/local/share/havtune"
#endif

void hav_scenario_default(hav_scenario *s)
{
	memset(s, 0, sizeof *s);
	snprintf(s->name, sizeof s->name, "default");
	s->duration_s = 30.0;
	s->fs_hz = 10000.0;
	s->seed = 1;
	s->pressure_pa = NAN;
	s->perturb = 0.0;
	hav_drill_profile_default(&s->drill, s->fs_hz, s->seed);
	s->drill.noise_rms = 0.0;
	hav_twin_params_default(&s->twin, s->fs_hz);
	s->twin.plant.stiffness = 168e3;
	s->twin.sensor.noise_rms = 0.5;
}

void hav_scenario_set_rate(hav_scenario *s, double fs_hz, uint64_t seed)
{
	s->fs_hz = fs_hz;
	s->seed = seed;
	s->drill.fs_hz = fs_hz;
	s->drill.seed = seed;
	s->twin.fs_hz = fs_hz;
	s->twin.seed = seed ^ 0x5e45u;
	/* keep the drill's impact ringing below Nyquist at low rates */
	if (s->drill.ring_f_hi_hz > 0.45 * fs_hz)
		s->drill.ring_f_hi_hz = 0.45 * fs_hz;
	if (s->drill.ring_f_lo_hz > s->drill.ring_f_hi_hz)
		s->drill.ring_f_lo_hz = s->drill.ring_f_hi_hz;
}

double hav_scenario_pressure_for(const hav_scenario *s, double f_hz)
{
	hav_plant_masses m;
	if (hav_plant_masses_get(&s->twin.plant, &m) != 0 || !(f_hz > 0.0))
		return NAN;
	double k0 = hav_plant_stiffness_at(&s->twin.plant, f_hz), w = 2.0 * M_PI * f_hz;
	return hav_actuator_pressure_for_ratio(&s->twin.actuator, m.meq3 * w * w / k0);
}

struct ctx {
	hav_scenario *s;
	char msg[200]; /* first problem, "key: problem" */
	int bad;
};

static int problem(struct ctx *c, const char *key, const char *what)
{
	char q[64];
	if (!c->bad)
		snprintf(c->msg, sizeof c->msg, "%s: %s", hav_cli_quote(key, q, sizeof q), what);
	c->bad = 1;
	return 0;
}

static int num(struct ctx *c, const char *key, const char *v, double *out)
{
	char *end;
	errno = 0;
	double d = strtod(v, &end);
	while (*end == ' ' || *end == '\t')
		end++;
	if (end == v || *end || errno == ERANGE || !isfinite(d)) {
		char w[160], q[64];
		snprintf(w, sizeof w, "\"%s\" is not a number", hav_cli_quote(v, q, sizeof q));
		return problem(c, key, w);
	}
	*out = d;
	return 1;
}

/* v copied into buf for strtok_r; 0 (a problem) when it does not fit, as a cut value would
 * parse as another one */
static int copy_value(struct ctx *c, const char *key, const char *v, char *buf, size_t n)
{
	if ((size_t)snprintf(buf, n, "%s", v) >= n) {
		char w[80];
		snprintf(w, sizeof w, "longer than %zu characters", n - 1);
		return problem(c, key, w);
	}
	return 1;
}

/* a comma-separated list of up to max numbers */
static int list(struct ctx *c, const char *key, const char *v, double *out, int max, int *n)
{
	char buf[256];
	if (!copy_value(c, key, v, buf, sizeof buf))
		return 0;
	int k = 0;
	for (char *save = NULL, *tok = strtok_r(buf, ", \t", &save); tok;
	     tok = strtok_r(NULL, ", \t", &save)) {
		if (k == max) {
			char w[80];
			snprintf(w, sizeof w, "more than %d values", max);
			return problem(c, key, w);
		}
		if (!num(c, key, tok, &out[k++]))
			return 0;
	}
	*n = k;
	return 1;
}

static int steps(struct ctx *c, const char *key, const char *v, hav_drill_profile *d)
{
	char buf[256];
	if (!copy_value(c, key, v, buf, sizeof buf))
		return 0;
	int k = 0;
	for (char *save = NULL, *tok = strtok_r(buf, ", \t", &save); tok;
	     tok = strtok_r(NULL, ", \t", &save)) {
		char *colon = strchr(tok, ':');
		if (!colon)
			return problem(c, key, "expected t_s:ratio entries, e.g. \"10:1.08, 20:0.94\"");
		*colon = '\0';
		if (k == HAV_DRILL_MAX_STEPS)
			return problem(c, key, "too many steps (at most 8)");
		if (!num(c, key, tok, &d->steps[k].t_s) || !num(c, key, colon + 1, &d->steps[k].ratio))
			return 0;
		k++;
	}
	d->n_steps = k;
	return 1;
}

typedef struct {
	const char *sec, *key;
	size_t off; /* offset of a double in hav_scenario */
} field;

#define SC(m) offsetof(hav_scenario, m)
static const field fields[] = {
	{ "drill", "f_op", SC(drill.f_op_hz) },
	{ "drill", "idle", SC(drill.idle_s) },
	{ "drill", "ramp", SC(drill.ramp_s) },
	{ "drill", "collar", SC(drill.collar_s) },
	{ "drill", "collar_ratio", SC(drill.collar_ratio) },
	{ "drill", "collar_end", SC(drill.collar_end_s) },
	{ "drill", "stop", SC(drill.stop_s) },
	{ "drill", "wander", SC(drill.wander) },
	{ "drill", "wander_period", SC(drill.wander_period_s) },
	{ "drill", "jitter", SC(drill.jitter) },
	{ "drill", "ring_amp", SC(drill.ring_amp) },
	{ "drill", "ring_f_lo", SC(drill.ring_f_lo_hz) },
	{ "drill", "ring_f_hi", SC(drill.ring_f_hi_hz) },
	{ "drill", "ring_tau", SC(drill.ring_tau_s) },
	{ "drill", "amp_jitter", SC(drill.amp_jitter) },
	{ "drill", "dc_t", SC(drill.dc_t_s) },
	{ "drill", "dc_amp", SC(drill.dc_amp) },
	{ "drill", "dc_tau", SC(drill.dc_tau_s) },
	{ "plant", "port_diameter", SC(twin.plant.port_diameter) },
	{ "plant", "housing_diameter", SC(twin.plant.housing_diameter) },
	{ "plant", "port_length", SC(twin.plant.port_length) },
	{ "plant", "density", SC(twin.plant.density) },
	{ "plant", "viscosity", SC(twin.plant.viscosity) },
	{ "plant", "handle_mass", SC(twin.plant.handle_mass) },
	{ "plant", "hand_mass", SC(twin.plant.hand_mass) },
	{ "plant", "diaphragm_stiffness", SC(twin.plant.diaphragm_stiffness) },
	{ "plant", "stiffness_slope", SC(twin.plant.stiffness_slope) },
	{ "plant", "stiffness_ref", SC(twin.plant.stiffness_ref_hz) },
	{ "plant", "ring_outer_radius", SC(twin.plant.ring_outer_radius) },
	{ "plant", "ring_inner_radius", SC(twin.plant.ring_inner_radius) },
	{ "plant", "ring_thickness", SC(twin.plant.ring_thickness) },
	{ "plant", "ring_modulus", SC(twin.plant.ring_modulus) },
	{ "plant", "ring_poisson", SC(twin.plant.ring_poisson) },
	{ "plant", "c1", SC(twin.plant.c1) },
	{ "plant", "c3", SC(twin.plant.c3) },
	{ "plant", "beta", SC(twin.plant.beta) },
	{ "actuator", "p_min", SC(twin.actuator.p_min) },
	{ "actuator", "p_max", SC(twin.actuator.p_max) },
	{ "actuator", "knee", SC(twin.actuator.knee) },
	{ "actuator", "soft_ratio", SC(twin.actuator.soft_ratio) },
	{ "actuator", "off", SC(twin.actuator.off) },
	{ "actuator", "off_ratio", SC(twin.actuator.off_ratio) },
	{ "actuator", "shape", SC(twin.actuator.shape) },
	{ "actuator", "tau", SC(twin.actuator.tau) },
	{ "actuator", "stuck", SC(twin.actuator.stuck_s) },
	{ "twin", "mount_f", SC(twin.mount_f_hz) },
	{ "twin", "mount_zeta", SC(twin.mount_zeta) },
	{ "twin", "update", SC(twin.update_s) },
	{ "twin", "amp_tau", SC(twin.amp_tau_s) },
	{ "sensor", "noise", SC(twin.sensor.noise_rms) },
	{ "sensor", "full_scale", SC(twin.sensor.full_scale) },
	{ "sensor", "dc_threshold", SC(twin.sensor.dc_threshold) },
	{ "sensor", "dc_step", SC(twin.sensor.dc_step) },
	{ "sensor", "dc_tau", SC(twin.sensor.dc_tau) },
	{ "run", "fs", SC(fs_hz) },
	{ "run", "pressure", SC(pressure_pa) },
	{ "run", "perturb", SC(perturb) },
};

static int handler(void *user, const char *sec, const char *key, const char *v)
{
	struct ctx *c = user;
	hav_scenario *s = c->s;
	if (c->bad)
		return 1; /* report the first problem only */
	for (size_t i = 0; i < sizeof fields / sizeof fields[0]; i++)
		if (!strcmp(sec, fields[i].sec) && !strcmp(key, fields[i].key))
			return num(c, key, v, (double *)(void *)((char *)s + fields[i].off));
	if (!strcmp(sec, "scenario") && !strcmp(key, "name")) {
		/* a longer name or description is cut: they only label the output */
		snprintf(s->name, sizeof s->name, "%s", v);
		return 1;
	}
	if (!strcmp(sec, "scenario") && !strcmp(key, "description")) {
		snprintf(s->description, sizeof s->description, "%s", v);
		return 1;
	}
	if (!strcmp(sec, "run") && !strcmp(key, "duration")) {
		char *end;
		double d = strtod(v, &end), mul = 1.0;
		if (!strcmp(end, "h"))
			mul = 3600.0;
		else if (!strcmp(end, "m") || !strcmp(end, "min"))
			mul = 60.0;
		else if (*end && strcmp(end, "s"))
			end = NULL;
		if (end == v || !end || !isfinite(d) || d <= 0.0)
			return problem(c, key, "expected a positive duration such as 30, 90m, 1h");
		s->duration_s = d * mul;
		return 1;
	}
	if (!strcmp(sec, "run") && !strcmp(key, "seed")) {
		char *end;
		errno = 0;
		unsigned long long u = strtoull(v, &end, 0);
		if (end == v || *end || errno)
			return problem(c, key, "expected a non-negative integer");
		s->seed = u;
		return 1;
	}
	if (!strcmp(sec, "drill") && !strcmp(key, "harmonics")) {
		int n;
		double h[HAV_DRILL_MAX_HARM];
		if (!list(c, key, v, h, HAV_DRILL_MAX_HARM, &n))
			return 0;
		memset(s->drill.harm_amp, 0, sizeof s->drill.harm_amp);
		memcpy(s->drill.harm_amp, h, (size_t)n * sizeof h[0]);
		return 1;
	}
	if (!strcmp(sec, "drill") && !strcmp(key, "axis_gain")) {
		int n;
		double g[3];
		if (!list(c, key, v, g, 3, &n))
			return 0;
		if (n != 3)
			return problem(c, key, "expected three gains x,y,z");
		memcpy(s->drill.axis_gain, g, sizeof g);
		return 1;
	}
	if (!strcmp(sec, "drill") && !strcmp(key, "steps"))
		return steps(c, key, v, &s->drill);
	if (!strcmp(sec, "drill") && !strcmp(key, "ring_modes")) {
		double d;
		if (!num(c, key, v, &d))
			return 0;
		if (d != floor(d) || d < 0 || d > 4)
			return problem(c, key, "expected an integer 0..4");
		s->drill.ring_modes = (int)d;
		return 1;
	}
	if (!strcmp(sec, "plant") && !strcmp(key, "type")) {
		if (!strcasecmp(v, "A"))
			s->twin.plant.type = HAV_PLANT_TYPE_A;
		else if (!strcasecmp(v, "B"))
			s->twin.plant.type = HAV_PLANT_TYPE_B;
		else
			return problem(c, key, "expected A or B");
		return 1;
	}
	if (!strcmp(sec, "plant") && !strcmp(key, "fluid")) {
		const hav_fluid *f = hav_fluid_find(v);
		if (!f)
			return problem(c, key, "unknown fluid (water, water-mix, spirits, ccl4, "
					       "gasoline, mercury)");
		s->twin.plant.density = f->density;
		s->twin.plant.viscosity = f->viscosity;
		return 1;
	}
	if (!strcmp(sec, "plant") && !strcmp(key, "stiffness")) {
		if (!strcmp(v, "ring")) {
			s->twin.plant.stiffness = 0.0;
			return 1;
		}
		return num(c, key, v, &s->twin.plant.stiffness);
	}
	if (!strcmp(sec, "twin") && !strcmp(key, "working_axis")) {
		int axis = hav_axis_from_name(v);
		if (axis < 0)
			return problem(c, key, "expected x, y or z");
		s->twin.working_axis = axis;
		return 1;
	}
	char w[96];
	char q[48];
	snprintf(w, sizeof w, "unknown key in [%s]", hav_cli_quote(sec, q, sizeof q));
	return problem(c, key, w);
}

/* One key for hav_ini_parse_file, which puts "PATH:LINE: " before err. */
static int scenario_key(void *user, const char *sec, const char *key, const char *v, int line,
			char *err, size_t errlen)
{
	struct ctx *c = user;

	(void)line;
	if (handler(c, sec, key, v))
		return 0;
	snprintf(err, errlen, "%s", c->msg);
	return -1;
}

int hav_scenario_load(const char *path, hav_scenario *s, char *err, size_t errlen)
{
	const char *base = strrchr(path, '/');
	base = base ? base + 1 : path;
	snprintf(s->name, sizeof s->name, "%.*s", (int)strcspn(base, "."), base);
	struct ctx c = { .s = s };
	/* the reader every configuration has: a regular file, no NUL byte, continuation or long
	 * line, no key given twice */
	int rc = hav_ini_parse_file(path, scenario_key, &c, err, errlen);
	if (rc < 0)
		return rc == -ENOENT ? -ENOENT : -EINVAL;
	/* the drill's own noise would be filtered by the plant: the twin's sensor adds it */
	s->drill.noise_rms = 0.0;
	hav_scenario_set_rate(s, s->fs_hz, s->seed);
	char why[160];
	if (hav_twin_params_check(&s->twin, why, sizeof why) != 0) {
		snprintf(err, errlen, "%s: %s", path, why);
		return -EINVAL;
	}
	if (!(s->perturb >= 0.0 && s->perturb <= 0.5)) {
		snprintf(err, errlen, "%s: perturb: must be in [0, 0.5]", path);
		return -EINVAL;
	}
	if (!isnan(s->pressure_pa) && !(s->pressure_pa >= 0.0)) {
		snprintf(err, errlen, "%s: pressure: must be >= 0 Pa", path);
		return -EINVAL;
	}
	hav_drill *d = hav_drill_create(&s->drill);
	if (!d) {
		snprintf(err, errlen, "%s: [drill]: a value is out of range (see dsp/drill.h)", path);
		return -EINVAL;
	}
	hav_drill_destroy(d);
	return 0;
}

static int readable(const char *p) { return access(p, R_OK) == 0; }

/* cand, of size PATH_MAX, formatted: 1 when the whole path fits and is readable (a cut path
 * could name another file) */
__attribute__((format(printf, 2, 3))) static int candidate(char *cand, const char *fmt, ...)
{
	va_list ap;
	va_start(ap, fmt);
	int n = vsnprintf(cand, PATH_MAX, fmt, ap);
	va_end(ap);
	return n >= 0 && n < PATH_MAX && readable(cand);
}

int hav_scenario_resolve(const char *name, const char *argv0, char *out, size_t outlen)
{
	if (!name || !*name)
		return -ENOENT;
	char cand[PATH_MAX];
	if (strchr(name, '/') || strstr(name, ".ini")) {
		if (!candidate(cand, "%s", name))
			return -ENOENT;
		goto found;
	}
	const char *env = getenv("HAV_SCENARIO_DIR");
	if (env && *env && candidate(cand, "%s/%s.ini", env, name))
		goto found;
	if (candidate(cand, "scenarios/%s.ini", name))
		goto found;
	const char *slash = argv0 ? strrchr(argv0, '/') : NULL;
	if (slash) {
		int dl = (int)(slash - argv0); /* the program's folder: argv0 up to its last '/' */
		if (candidate(cand, "%.*s/../../scenarios/%s.ini", dl, argv0, name) ||
		    candidate(cand, "%.*s/../share/havtune/scenarios/%s.ini", dl, argv0, name))
			goto found;
	}
	if (candidate(cand, "%s/scenarios/%s.ini", HAV_DATADIR, name))
		goto found;
	return -ENOENT;
found:
	if ((size_t)snprintf(out, outlen, "%s", cand) >= outlen)
		return -ENAMETOOLONG;
	return 0;
}
