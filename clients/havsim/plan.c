// SPDX-License-Identifier: MIT
// havsim: the lag-aware oracle, a command trajectory planned by dynamic programming.
#include "havsim.h"

/*
 * The oracle of loop.c steps its command to the true plant's best pressure and leaves the
 * pneumatic lag alone: at the switch-on the effective pressure falls from the switch-off
 * state through the stiffening branch, f_MT sweeps through f_op and |T| peaks. This one knows
 * the lag too and plans the whole run's commands: the actuator's effective pressure follows
 * p' = c + (p - c) e^(-dt/tau) per 10-ms block from the switch-off state at t = 0 (the true
 * tau; c any command in [p_min, p_max]), and the cost of a block is the quasi-static |T(f_op)|
 * of the true plant at the effective pressure it ends on (its damping at the port velocity of
 * a reference run, the oracle's).
 *
 * The commands are those the oracle uses: levels on the tuning branch [p_min, knee], the
 * switch-off state and p_max (the fastest way up); the effective pressure, the DP's state,
 * lives on a grid over all of [p_min, p_max]. Two backward passes:
 *   1. V_k(p) = min_c max(|T_k(p_k)|, V_k+1(p_k)) over the blocks of the start-up ramp and
 *      collaring (0 elsewhere): the least largest |T| any command sequence reaches there;
 *      V_0(off) is the lag-aware floor of t_pass_max_db.
 *   2. W_k(p) = min_c B_k |T_k(p_k)|^2 + W_k+1(p_k) over every running block (B_k the body's
 *      Wh energy of the block): the least quasi-static handle energy. SIM_PLAN_PEAK keeps to
 *      the commands that hold V within the floor (the least energy among the trajectories
 *      that meet it), SIM_PLAN_ENERGY takes any (the least energy, whatever the peak).
 * The forward pass re-optimises the command at the exact effective pressure each block
 * (interpolating W and V, linear in u = ln(1 + p / 10 Pa)). The grid limits the result: the
 * floor is that of commands on the grid (NG levels), within the interpolation's error.
 */
#define NG 200
#define U_P0 50.0 /* Pa: the grid's scale, ~12 Pa steps over the tuning branch (0..knee) */
#define NKNEE 48  /* command levels on the tuning branch [p_min, knee]; + off and p_max */
#define NC (NKNEE + 2)
#define FEAS_TOL 1e-3

static double u_of(double p) { return log1p(fmax(p, 0.0) / U_P0); }
static double p_of(double u) { return U_P0 * expm1(u); }

/* where p lies on the u grid (from u0 by du): cell i and weight w */
struct at {
	unsigned short i;
	float w;
};

static struct at at_of(double u0, double du, double p)
{
	double x = (u_of(p) - u0) / du;
	struct at r = { 0, 0.0f };
	if (x >= NG - 1) {
		r.i = NG - 2;
		r.w = 1.0f;
	} else if (x > 0.0) {
		r.i = (unsigned short)x;
		r.w = (float)(x - r.i);
	}
	return r;
}

static double at_get(const double *v, struct at a)
{
	double x = v[a.i], y = v[a.i + 1];
	if (!isfinite(x) || !isfinite(y))
		return a.w < 0.5f ? x : y;
	return x + a.w * (y - x);
}

/* v[] (NG values on the u grid from u0 by du) at p, linear in u */
static double interp(const double *v, double u0, double du, double p)
{
	return at_get(v, at_of(u0, du, p));
}

int sim_plan_make(const struct truth *tr, const struct sim_result *ref, int mode,
		  struct sim_plan *pl)
{
	const hav_actuator_params *a = &tr->tp.actuator;
	size_t n = ref->n;
	memset(pl, 0, sizeof *pl);
	pl->floor_db = pl->plan_db = NAN;
	double u0 = u_of(a->p_min), du = (u_of(a->p_max) - u0) / (NG - 1);
	double al = a->tau > 0.0 ? exp(-BLOCK_S / a->tau) : 0.0;
	double pg[NG], pc[NC];
	for (size_t g = 0; g < NG; g++)
		pg[g] = fmin(fmax(p_of(u0 + du * (double)g), a->p_min), a->p_max);
	double top = fmin(a->knee, a->p_max);
	for (size_t c = 0; c < NKNEE; c++)
		pc[c] = a->p_min + (top - a->p_min) * (double)c / (NKNEE - 1);
	pc[NKNEE] = a->off;
	pc[NKNEE + 1] = a->p_max;
	double *tq = malloc(n * NG * sizeof *tq);
	struct at *tab = malloc(NG * NC * sizeof *tab); /* (from g, command c) -> next state */
	double *V = malloc((n + 1) * NG * sizeof *V), *W = malloc((n + 1) * NG * sizeof *W);
	pl->cmd = malloc((n ? n : 1) * sizeof *pl->cmd);
	if (!tq || !tab || !V || !W || !pl->cmd) {
		free(tab);
		free(tq);
		free(V);
		free(W);
		free(pl->cmd);
		pl->cmd = NULL;
		return -1;
	}
	for (size_t k = 0; k < n; k++) {
		const struct blockrec *b = &ref->b[k];
		for (size_t g = 0; g < NG; g++)
			tq[k * NG + g] = b->f_true > 1.0 ? sim_true_t(tr, pg[g], b->ks, b->f_true, b->v2)
							 : 0.0;
	}
	for (size_t g = 0; g < NG; g++) {
		V[n * NG + g] = W[n * NG + g] = 0.0;
		for (size_t c = 0; c < NC; c++)
			tab[g * NC + c] = at_of(u0, du, pc[c] + (pg[g] - pc[c]) * al);
	}
	/* pass 1: minimax over the pass blocks */
	for (size_t k = n; k-- > 0;) {
		const struct blockrec *b = &ref->b[k];
		int pass = b->pass && b->scored && b->f_true > 1.0;
		for (size_t g = 0; g < NG; g++) {
			double best = INFINITY;
			for (size_t c = 0; c < NC; c++) {
				struct at x = tab[g * NC + c];
				double v = at_get(V + (k + 1) * NG, x);
				if (pass)
					v = fmax(v, at_get(tq + k * NG, x));
				if (v < best)
					best = v;
			}
			V[k * NG + g] = best;
		}
	}
	double vmax = mode == SIM_PLAN_PEAK ? interp(V, u0, du, a->off) * (1.0 + FEAS_TOL) : INFINITY;
	/* pass 2: the least energy (within the floor) */
	for (size_t k = n; k-- > 0;) {
		const struct blockrec *b = &ref->b[k];
		int pass = b->pass && b->scored && b->f_true > 1.0;
		for (size_t g = 0; g < NG; g++) {
			double best = INFINITY;
			for (size_t c = 0; c < NC; c++) {
				struct at x = tab[g * NC + c];
				double t = at_get(tq + k * NG, x);
				if (at_get(V + (k + 1) * NG, x) > vmax || (pass && t > vmax))
					continue;
				double w = b->wh_b * t * t + at_get(W + (k + 1) * NG, x);
				if (w < best)
					best = w;
			}
			W[k * NG + g] = best;
		}
	}
	/* forward from the switch-off state: the command at the exact effective pressure */
	double p = a->off, tmax = 0.0;
	for (size_t k = 0; k < n; k++) {
		const struct blockrec *b = &ref->b[k];
		int pass = b->pass && b->scored && b->f_true > 1.0;
		double best = INFINITY, cbest = a->off, pbest = a->off + (p - a->off) * al;
		for (size_t c = 0; c < NC; c++) {
			double p1 = pc[c] + (p - pc[c]) * al;
			double t = interp(tq + k * NG, u0, du, p1);
			if (interp(V + (k + 1) * NG, u0, du, p1) > vmax || (pass && t > vmax))
				continue;
			double w = b->wh_b * t * t + interp(W + (k + 1) * NG, u0, du, p1);
			if (w < best) {
				best = w;
				cbest = pc[c];
				pbest = p1;
			}
		}
		pl->cmd[k] = cbest;
		p = pbest;
		if (pass)
			tmax = fmax(tmax, sim_true_t(tr, p, b->ks, b->f_true, b->v2));
	}
	pl->n = n;
	pl->floor_db = 20.0 * log10(interp(V, u0, du, a->off));
	pl->plan_db = 20.0 * log10(tmax);
	free(tab);
	free(tq);
	free(V);
	free(W);
	return 0;
}

void sim_plan_free(struct sim_plan *pl)
{
	free(pl->cmd);
	pl->cmd = NULL;
	pl->n = 0;
}
