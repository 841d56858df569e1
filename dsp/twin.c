// SPDX-License-Identifier: MIT
// Digital twin of the absorber handle: body acceleration in, handle/body sensor signals out.
#include "twin.h"
#include "rng.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define NW 3 /* working-axis states: z = x1 - x3, z', v3 (body velocity) */
#define NL 2 /* mount-axis states: z, z' */
#define NAUG (NW + 2)

struct hav_twin {
	hav_twin_params p;
	hav_plant_masses m;
	int given; /* damping given (1) or modelled (0) */
	hav_actuator *act;
	size_t update_n;
	double amp_alpha;
	double leak; /* rad/s */
	/* working axis: x+ = phi x + g0 u_k + g1 u_k+1; a1 = oc.x + od u */
	double phi[NW][NW], g0[NW], g1[NW], oc[NW], od;
	double k, c1, c3, c_f;
	/* mount axes */
	double lphi[NL][NL], lg0[NL], lg1[NL], loc[NL];
	/* state */
	double x[NW], u_prev;
	double xl[2][NL], ul_prev[2];
	uint64_t count;
	double ms_acc, ms_smooth;
	double f_exc, cmd;
	double k_scale; /* slow drift of the element stiffness (hav_twin_set_stiffness_scale) */
	/* sensor */
	double dc[HAV_CH_COUNT], dc_decay;
	uint64_t rng[4];
	int have_spare;
	double spare;
};

void hav_twin_params_default(hav_twin_params *p, double fs_hz)
{
	memset(p, 0, sizeof *p);
	p->fs_hz = fs_hz;
	hav_plant_params_default(&p->plant);
	hav_actuator_params_default(&p->actuator);
	p->working_axis = 2;
	p->mount_f_hz = 60.0;
	p->mount_zeta = 0.1;
	p->update_s = 0.0025;
	p->amp_tau_s = 0.1;
	p->excitation_hz = 0.0;
	p->x2_amp_hint = 0.0;
	p->pressure_pa = 0.0;
	p->body_leak_hz = 0.02;
	p->sensor.dc_tau = 0.5;
	p->seed = 1;
}

static int fail(char *err, size_t errlen, const char *msg)
{
	if (err && errlen)
		snprintf(err, errlen, "%s", msg);
	return -EINVAL;
}

int hav_twin_params_check(const hav_twin_params *p, char *err, size_t errlen)
{
	if (!p)
		return fail(err, errlen, "twin: no parameters");
	int rc = hav_plant_params_check(&p->plant, err, errlen);
	if (rc)
		return rc;
	if ((rc = hav_actuator_params_check(&p->actuator, err, errlen)) != 0)
		return rc;
	if (p->working_axis < 0 || p->working_axis > 2)
		return fail(err, errlen, "working_axis: must be 0, 1 or 2 (x, y, z)");
	if (!(isfinite(p->mount_f_hz) && p->mount_f_hz > 0.0))
		return fail(err, errlen, "mount_f_hz: must be > 0 Hz");
	if (!(p->mount_zeta >= 0.0 && p->mount_zeta <= 2.0))
		return fail(err, errlen, "mount_zeta: must be in [0, 2]");
	if (!(isfinite(p->update_s) && p->update_s > 0.0))
		return fail(err, errlen, "update_s: must be > 0 s");
	if (!(isfinite(p->amp_tau_s) && p->amp_tau_s > 0.0))
		return fail(err, errlen, "amp_tau_s: must be > 0 s");
	if (!(isfinite(p->excitation_hz) && p->excitation_hz >= 0.0))
		return fail(err, errlen, "excitation_hz: must be >= 0 Hz");
	if (!(isfinite(p->x2_amp_hint) && p->x2_amp_hint >= 0.0))
		return fail(err, errlen, "x2_amp_hint: must be >= 0 m/s");
	if (!(isfinite(p->body_leak_hz) && p->body_leak_hz > 0.0))
		return fail(err, errlen, "body_leak_hz: must be > 0 Hz");
	const hav_sensor_params *s = &p->sensor;
	if (!(isfinite(s->noise_rms) && s->noise_rms >= 0.0))
		return fail(err, errlen, "sensor.noise_rms: must be >= 0 m/s^2");
	if (!(isfinite(s->full_scale) && s->full_scale >= 0.0))
		return fail(err, errlen, "sensor.full_scale: must be >= 0 m/s^2 (0 = none)");
	if (!(isfinite(s->dc_threshold) && s->dc_threshold >= 0.0) || !isfinite(s->dc_step))
		return fail(err, errlen, "sensor.dc_threshold/dc_step: must be finite, threshold >= 0");
	if (!(isfinite(s->dc_tau) && s->dc_tau > 0.0))
		return fail(err, errlen, "sensor.dc_tau: must be > 0 s");
	if (!(isfinite(p->fs_hz) && p->fs_hz >= HAV_TWIN_FS_MIN)) {
		if (err && errlen)
			snprintf(err, errlen, "fs: %g Hz is too low for the model (>= %g Hz)",
				 p->fs_hz, HAV_TWIN_FS_MIN);
		return -EINVAL;
	}
	hav_plant_masses m;
	if (hav_plant_masses_get(&p->plant, &m) != 0)
		return fail(err, errlen, "plant: invalid");
	double k0 = hav_plant_stiffness(&p->plant);
	if (!(isfinite(k0) && k0 > 0.0))
		return fail(err, errlen, "stiffness: the ring model gives no positive stiffness");
	double rmax = fmax(1.0, p->actuator.off_ratio);
	double fmax_hz = fmax(p->mount_f_hz, hav_plant_f_mt_model(&p->plant, rmax));
	fmax_hz = fmax(fmax_hz, hav_plant_f_i_model(&p->plant, rmax));
	if (p->fs_hz < 10.0 * fmax_hz) {
		if (err && errlen)
			snprintf(err, errlen,
				 "fs: %g Hz is too low for the model (>= 10 x its highest natural "
				 "frequency, %.0f Hz)", p->fs_hz, 10.0 * fmax_hz);
		return -EINVAL;
	}
	return 0;
}

int hav_twin_params_perturb(const hav_twin_params *nominal, uint64_t seed, double amount,
			    hav_twin_params *out)
{
	if (!out || !nominal || !(amount >= 0.0 && amount <= 0.5) ||
	    hav_twin_params_check(nominal, NULL, 0) != 0)
		return -EINVAL;
	*out = *nominal;
	int rc = hav_actuator_params_perturb(&nominal->actuator, seed, amount, &out->actuator);
	if (rc)
		return rc;
	uint64_t s = seed ^ 0x7477696e70657274ull;
	double fk = hav_rng_perturb_factor(&s, amount);
	double fh = hav_rng_perturb_factor(&s, amount);
	double fb = hav_rng_perturb_factor(&s, amount);
	if (out->plant.stiffness > 0.0)
		out->plant.stiffness *= fk;
	out->plant.hand_mass *= fh;
	out->plant.beta = fmin(1.0, out->plant.beta * fb);
	return 0;
}

/* exp(M) of an n x n matrix (n <= NAUG): scaling and squaring with a Taylor series; the
 * matrices here are small and well scaled (|A h| << 1 at audio rates), so this is exact to
 * rounding. */
static void expm(int n, double mat[NAUG][NAUG], double e[NAUG][NAUG])
{
	double norm = 0.0;
	for (int j = 0; j < n; j++) {
		double s = 0.0;
		for (int i = 0; i < n; i++)
			s += fabs(mat[i][j]);
		norm = fmax(norm, s);
	}
	int sq = 0;
	double scale = 1.0;
	while (norm * scale > 0.25 && sq < 60) {
		scale *= 0.5;
		sq++;
	}
	double a[NAUG][NAUG], term[NAUG][NAUG], tmp[NAUG][NAUG];
	for (int i = 0; i < n; i++)
		for (int j = 0; j < n; j++) {
			a[i][j] = mat[i][j] * scale;
			e[i][j] = term[i][j] = (i == j) ? 1.0 : 0.0;
		}
	for (int q = 1; q <= 14; q++) {
		for (int i = 0; i < n; i++)
			for (int j = 0; j < n; j++) {
				double s = 0.0;
				for (int l = 0; l < n; l++)
					s += term[i][l] * a[l][j];
				tmp[i][j] = s / q;
			}
		for (int i = 0; i < n; i++)
			for (int j = 0; j < n; j++) {
				term[i][j] = tmp[i][j];
				e[i][j] += tmp[i][j];
			}
	}
	for (int r = 0; r < sq; r++) {
		for (int i = 0; i < n; i++)
			for (int j = 0; j < n; j++) {
				double s = 0.0;
				for (int l = 0; l < n; l++)
					s += e[i][l] * e[l][j];
				tmp[i][j] = s;
			}
		for (int i = 0; i < n; i++)
			for (int j = 0; j < n; j++)
				e[i][j] = tmp[i][j];
	}
}

/* First-order-hold discretisation of x' = A x + B u over h: the input is the straight line
 * between u_k and u_k+1. exp([[A h, B h, 0], [0, 0, 1], [0, 0, 0]]) = [[Phi, G0, G1], ...]
 * gives x_k+1 = Phi x_k + G0 u_k + G1 (u_k+1 - u_k). */
static void foh(int n, double a[NW][NW], const double *b, double h, double phi[NW][NW],
		double *g0, double *g1)
{
	double mat[NAUG][NAUG] = { { 0 } }, e[NAUG][NAUG];
	for (int i = 0; i < n; i++) {
		for (int j = 0; j < n; j++)
			mat[i][j] = a[i][j] * h;
		mat[i][n] = b[i] * h;
	}
	mat[n][n + 1] = 1.0;
	expm(n + 2, mat, e);
	for (int i = 0; i < n; i++) {
		for (int j = 0; j < n; j++)
			phi[i][j] = e[i][j];
		g0[i] = e[i][n] - e[i][n + 1];
		g1[i] = e[i][n + 1];
	}
}

/* Relative coordinate z = x1 - x3 in thesis eq. 4.12:
 *   Meq1 z'' + C1 z' + k z = (Meq3 - Meq1) x3'' + (C3 - C1) x3'
 * and the handle acceleration x1'' = x3'' + z''. */
static void discretise_working(hav_twin *t)
{
	double m1 = t->m.meq1, h = 1.0 / t->p.fs_hz;
	double a[NW][NW] = { { 0.0, 1.0, 0.0 },
			     { -t->k / m1, -t->c1 / m1, (t->c3 - t->c1) / m1 },
			     { 0.0, 0.0, -t->leak } };
	double b[NW] = { 0.0, (t->m.meq3 - m1) / m1, 1.0 };
	foh(NW, a, b, h, t->phi, t->g0, t->g1);
	for (int j = 0; j < NW; j++)
		t->oc[j] = a[1][j];
	t->od = 1.0 + b[1];
}

/* The handle m1 on the mount, base excited: m1 z'' + c z' + k z = -m1 x3''. */
static void discretise_mount(hav_twin *t)
{
	double m1 = t->m.m1, w = 2.0 * M_PI * t->p.mount_f_hz;
	double kl = m1 * w * w, cl = 2.0 * t->p.mount_zeta * sqrt(kl * m1);
	double a[NW][NW] = { { 0.0, 1.0, 0.0 }, { -kl / m1, -cl / m1, 0.0 }, { 0 } };
	double b[NW] = { 0.0, -1.0, 0.0 };
	double phi[NW][NW], g0[NW], g1[NW];
	foh(NL, a, b, 1.0 / t->p.fs_hz, phi, g0, g1);
	for (int i = 0; i < NL; i++) {
		for (int j = 0; j < NL; j++)
			t->lphi[i][j] = phi[i][j];
		t->lg0[i] = g0[i];
		t->lg1[i] = g1[i];
	}
	t->loc[0] = -kl / m1;
	t->loc[1] = -cl / m1;
}

/* Coefficient update; `advance` moves the actuator lag by one update interval. */
static void refresh(hav_twin *t, int advance)
{
	double ratio;
	if (advance) {
		hav_actuator_execute(t->act, &t->cmd, &ratio, 1);
		double ms = t->ms_acc / (double)t->update_n;
		t->ms_smooth += t->amp_alpha * (ms - t->ms_smooth);
		t->ms_acc = 0.0;
	} else {
		ratio = hav_actuator_ratio(&t->p.actuator, hav_actuator_pressure(t->act));
	}
	/* flush denormals of a decaying free response (PipeWire practice, per update) */
	for (int i = 0; i < NW; i++)
		if (fabs(t->x[i]) < 1e-200)
			t->x[i] = 0.0;
	for (int q = 0; q < 2; q++)
		for (int i = 0; i < NL; i++)
			if (fabs(t->xl[q][i]) < 1e-200)
				t->xl[q][i] = 0.0;
	/* frequency-dependent rubber stiffness at the excitation frequency (or at f_I) */
	double fk = t->f_exc > 0.0 ? t->f_exc : hav_plant_f_i_model(&t->p.plant, ratio);
	double k = hav_plant_stiffness_at(&t->p.plant, fk) * ratio * t->k_scale, c1, c3, cf;
	if (t->given) {
		c1 = t->p.plant.c1;
		c3 = t->p.plant.c3;
		/* C3 - C1 = -k1 (k1 + k3) c_f: the fluid share of the given pair */
		cf = fmax(0.0, (c3 - c1) / (-t->m.k1 * (t->m.k1 + t->m.k3)));
	} else {
		double f = t->f_exc > 0.0 ? t->f_exc : sqrt(k / t->m.meq3) / (2.0 * M_PI);
		hav_plant_damping d;
		hav_plant_damping_at(&t->p.plant, k, f, sqrt(2.0 * t->ms_smooth), &d);
		c1 = d.c1;
		c3 = d.c3;
		cf = d.c_fluid;
	}
	t->c_f = cf;
	if (k != t->k || c1 != t->c1 || c3 != t->c3) {
		t->k = k;
		t->c1 = c1;
		t->c3 = c3;
		discretise_working(t);
	}
}

hav_twin *hav_twin_create(const hav_twin_params *p)
{
	if (hav_twin_params_check(p, NULL, 0) != 0) {
		errno = EINVAL;
		return NULL;
	}
	hav_twin *t = calloc(1, sizeof *t);
	if (!t)
		goto fail_alloc;
	t->p = *p;
	hav_plant_masses_get(&p->plant, &t->m);
	t->given = hav_plant_damping_given(&p->plant);
	double n = round(p->update_s * p->fs_hz);
	t->update_n = n < 1.0 ? 1u : (size_t)n;
	t->amp_alpha = -expm1(-(double)t->update_n / p->fs_hz / p->amp_tau_s);
	t->leak = 2.0 * M_PI * p->body_leak_hz;
	t->dc_decay = exp(-1.0 / (p->fs_hz * p->sensor.dc_tau));
	t->act = hav_actuator_create(&p->actuator, (double)t->update_n / p->fs_hz);
	if (!t->act)
		goto fail_act;
	discretise_mount(t);
	hav_twin_reset(t);
	return t;
fail_act:
	free(t);
fail_alloc:
	errno = ENOMEM;
	return NULL;
}

void hav_twin_reset(hav_twin *t)
{
	memset(t->x, 0, sizeof t->x);
	memset(t->xl, 0, sizeof t->xl);
	memset(t->ul_prev, 0, sizeof t->ul_prev);
	memset(t->dc, 0, sizeof t->dc);
	t->u_prev = 0.0;
	t->count = 0;
	t->ms_acc = 0.0;
	t->ms_smooth = 0.5 * t->p.x2_amp_hint * t->p.x2_amp_hint;
	t->f_exc = t->p.excitation_hz;
	t->k_scale = 1.0;
	hav_actuator_reset(t->act);
	hav_actuator_preset(t->act, t->p.pressure_pa);
	t->cmd = hav_actuator_pressure(t->act);
	uint64_t s = t->p.seed;
	for (int i = 0; i < 4; i++)
		t->rng[i] = hav_rng_splitmix(&s);
	t->have_spare = 0;
	t->k = t->c1 = t->c3 = -1.0; /* force the first discretisation */
	refresh(t, 0);
}

void hav_twin_set_pressure(hav_twin *t, double pa)
{
	if (!isnan(pa))
		t->cmd = pa;
}

void hav_twin_set_excitation_hz(hav_twin *t, double f_hz)
{
	if (isfinite(f_hz) && f_hz >= 0.0)
		t->f_exc = f_hz;
}

void hav_twin_set_stiffness_scale(hav_twin *t, double scale)
{
	if (isfinite(scale) && scale >= 0.5 && scale <= 2.0)
		t->k_scale = scale;
}

static double gauss(hav_twin *t)
{
	return hav_rng_gauss(t->rng, &t->spare, &t->have_spare);
}

static void sense(hav_twin *t, const double *a, float *out)
{
	const hav_sensor_params *s = &t->p.sensor;
	for (int c = 0; c < HAV_CH_COUNT; c++) {
		double v = a[c];
		if (s->dc_threshold > 0.0) {
			/* piezo DC shift (ISO 5349-2): a shock leaves a decaying baseline offset */
			t->dc[c] *= t->dc_decay;
			if (fabs(v) > s->dc_threshold)
				t->dc[c] += v > 0.0 ? s->dc_step : -s->dc_step;
			v += t->dc[c];
		}
		if (s->noise_rms > 0.0)
			v += s->noise_rms * gauss(t);
		if (s->full_scale > 0.0)
			v = fmin(s->full_scale, fmax(-s->full_scale, v));
		out[c] = (float)v;
	}
}

void hav_twin_execute(hav_twin *t, const double *body, hav_twin_out *out, size_t n)
{
	const int wa = t->p.working_axis;
	const int la[2] = { wa == 0 ? 1 : 0, wa == 2 ? 1 : 2 };
	const double k1 = t->m.k1, k3 = t->m.k3, m2 = t->m.m2, area = t->m.port_area;
	for (size_t i = 0; i < n; i++) {
		if (t->count % t->update_n == 0 && t->count > 0)
			refresh(t, 1);
		const double *bin = body + 3 * i;
		/* a non-finite input sample would poison the state for good: treat it as 0 */
		const double b[3] = { isfinite(bin[0]) ? bin[0] : 0.0, isfinite(bin[1]) ? bin[1] : 0.0,
				      isfinite(bin[2]) ? bin[2] : 0.0 };
		double tru[HAV_CH_COUNT];
		/* working axis, thesis eq. 4.12 */
		double u = b[wa], x[NW];
		for (int r = 0; r < NW; r++) {
			double s = t->g0[r] * t->u_prev + t->g1[r] * u;
			for (int c = 0; c < NW; c++)
				s += t->phi[r][c] * t->x[c];
			x[r] = s;
		}
		memcpy(t->x, x, sizeof x);
		t->u_prev = u;
		double a1 = t->od * u;
		for (int c = 0; c < NW; c++)
			a1 += t->oc[c] * x[c];
		/* continuity x2 = k3 x3 + k1 x1 with x1' = x3' + z' */
		double x2d = (k1 + k3) * x[2] + k1 * x[1];
		double x2dd = k3 * u + k1 * a1;
		t->ms_acc += x2d * x2d;
		tru[wa] = a1;
		/* the two mount axes */
		for (int q = 0; q < 2; q++) {
			double ul = b[la[q]], *xl = t->xl[q];
			double y0 = t->lphi[0][0] * xl[0] + t->lphi[0][1] * xl[1] +
				    t->lg0[0] * t->ul_prev[q] + t->lg1[0] * ul;
			double y1 = t->lphi[1][0] * xl[0] + t->lphi[1][1] * xl[1] +
				    t->lg0[1] * t->ul_prev[q] + t->lg1[1] * ul;
			xl[0] = y0;
			xl[1] = y1;
			t->ul_prev[q] = ul;
			tru[la[q]] = t->loc[0] * y0 + t->loc[1] * y1;
		}
		tru[HAV_CH_BODY_X] = b[0];
		tru[HAV_CH_BODY_Y] = b[1];
		tru[HAV_CH_BODY_Z] = b[2];
		hav_twin_out *o = &out[i];
		for (int c = 0; c < HAV_CH_COUNT; c++)
			o->accel_true[c] = (float)tru[c];
		sense(t, tru, o->accel);
		o->pressure_pa = (float)((m2 * x2dd + t->c_f * x2d) / area);
		o->port_velocity = (float)x2d;
		t->count++;
	}
}

void hav_twin_state_get(const hav_twin *t, hav_twin_state *s)
{
	s->pressure_pa = hav_actuator_pressure(t->act);
	s->command_pa = fmin(t->p.actuator.p_max, fmax(t->p.actuator.p_min, t->cmd));
	s->k = t->k;
	s->c1 = t->c1;
	s->c3 = t->c3;
	s->meq1 = t->m.meq1;
	s->meq3 = t->m.meq3;
	s->f_i_hz = t->m.meq3 > 0.0 ? sqrt(t->k / t->m.meq3) / (2.0 * M_PI) : INFINITY;
	s->f_mt_hz = sqrt(t->k / t->m.meq1) / (2.0 * M_PI);
	s->excitation_hz = t->f_exc > 0.0 ? t->f_exc : s->f_i_hz;
	s->v2_amp = sqrt(2.0 * t->ms_smooth);
	s->samples = t->count;
}

const hav_twin_params *hav_twin_params_get(const hav_twin *t) { return &t->p; }

void hav_twin_destroy(hav_twin *t)
{
	if (!t)
		return;
	hav_actuator_destroy(t->act);
	free(t);
}

struct hav_twin_source {
	hav_drill *drill;
	hav_twin *twin;
	uint64_t n;
	double acc[3 * HAV_TWIN_SOURCE_CHUNK], fsm[HAV_TWIN_SOURCE_CHUNK];
	hav_twin_out out[HAV_TWIN_SOURCE_CHUNK];
};

hav_twin_source *hav_twin_source_create(const hav_drill_profile *drill,
					const hav_twin_params *twin)
{
	if (!drill || !twin || drill->fs_hz != twin->fs_hz) {
		errno = EINVAL;
		return NULL;
	}
	hav_twin_source *s = calloc(1, sizeof *s);
	if (!s) {
		errno = ENOMEM;
		return NULL;
	}
	s->drill = hav_drill_create(drill);
	if (!s->drill)
		goto fail;
	s->twin = hav_twin_create(twin);
	if (!s->twin)
		goto fail;
	return s;
fail:;
	int e = errno;
	hav_drill_destroy(s->drill);
	free(s);
	errno = e;
	return NULL;
}

void hav_twin_source_reset(hav_twin_source *s)
{
	hav_drill_reset(s->drill);
	hav_twin_reset(s->twin);
	s->n = 0;
}

void hav_twin_source_set_pressure(hav_twin_source *s, double pa)
{
	hav_twin_set_pressure(s->twin, pa);
}

void hav_twin_source_execute(hav_twin_source *s, float *frames, double *f_op, size_t n)
{
	while (n > 0) {
		/* chunks end on absolute multiples of the chunk size: block-size invariant */
		size_t m = HAV_TWIN_SOURCE_CHUNK - (size_t)(s->n % HAV_TWIN_SOURCE_CHUNK);
		if (m > n)
			m = n;
		hav_drill_execute(s->drill, s->acc, NULL, s->fsm, m);
		if (s->n % HAV_TWIN_SOURCE_CHUNK == 0)
			hav_twin_set_excitation_hz(s->twin, s->fsm[0] > 1.0 ? s->fsm[0] : 0.0);
		hav_twin_execute(s->twin, s->acc, s->out, m);
		for (size_t i = 0; i < m; i++) {
			memcpy(frames + HAV_CH_COUNT * i, s->out[i].accel, sizeof s->out[i].accel);
			if (f_op)
				f_op[i] = s->fsm[i];
		}
		frames += HAV_CH_COUNT * m;
		if (f_op)
			f_op += m;
		s->n += m;
		n -= m;
	}
}

const hav_twin *hav_twin_source_twin(const hav_twin_source *s) { return s->twin; }

void hav_twin_source_destroy(hav_twin_source *s)
{
	if (!s)
		return;
	hav_twin_destroy(s->twin);
	hav_drill_destroy(s->drill);
	free(s);
}
