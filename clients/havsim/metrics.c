// SPDX-License-Identifier: MIT
// havsim run and score: the figures of a run.
#include "havsim.h"


static int cmp_d(const void *a, const void *b)
{
	double x = *(const double *)a, y = *(const double *)b;
	return (x > y) - (x < y);
}

/* Wh handle / Wh body r.m.s. over the 0.5 s window of blocks from i, when it lies wholly in
 * the scored part of the start-up ramp and collaring; NAN otherwise */
double sim_pass_window(const struct sim_result *r, size_t i)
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

/*
 * The command's ripple at steady-state block i, over the centred 1 s of the same run or
 * segment (its steady part): *med, the deviation from the window's median, and *lin, the
 * deviation from the straight line fitted over it. The median of a monotone sequence is its
 * centre, so a command that only ever moves one way within the second (a held command's whole
 * moves following a drift, each counted as a valve action) has no median ripple; a command
 * that goes back and forth (hunting, jitter) has. The line fit, the figure before the valve's
 * dead band, also counts a staircase's steps: informational (ripple_line_pa).
 * Returns 1 when the whole centred second lies in the steady part: within 0.5 s of its ends
 * the window is cut to one side, its median is no longer the centre of a monotone sequence,
 * and a one-way move would read as ripple; the figure takes those blocks only when a steady
 * part is shorter than a second.
 */
static int ripple_at(const struct sim_result *r, size_t i, double *lin, double *med)
{
	enum { HALF = 50 };
	const struct blockrec *b = &r->b[i];
	double v[2 * HALF + 1];
	size_t lo = i >= HALF ? i - HALF : 0, hi = i + HALF < r->n ? i + HALF : r->n - 1, nv = 0;
	double sx = 0.0, sy = 0.0, sxx = 0.0, sxy = 0.0, nm = 0.0;
	for (size_t k = lo; k <= hi; k++)
		if (r->b[k].t0_s == b->t0_s && r->b[k].steady) {
			double x = r->b[k].t_s - b->t_s, y = r->b[k].cmd;
			sx += x;
			sy += y;
			sxx += x * x;
			sxy += x * y;
			nm += 1.0;
			v[nv++] = y;
		}
	double den = nm * sxx - sx * sx;
	double fit = den > 0.0 ? (sy * sxx - sx * sxy) / den : sy / nm;
	*lin = b->cmd - fit;
	qsort(v, nv, sizeof v[0], cmp_d);
	double m = nv % 2 ? v[nv / 2] : 0.5 * (v[nv / 2 - 1] + v[nv / 2]);
	*med = b->cmd - m;
	return nv == 2 * HALF + 1;
}

/* events: times at which settling restarts (run start, steps, sweep segments) */
void sim_metrics_compute(const struct sim_result *r, const double *ev, int nev,
			    struct metrics *m)
{
	memset(m, 0, sizeof *m);
	double *pen = malloc((r->n + 1) * sizeof *pen);
	size_t np = 0, nrun = 0, nhold = 0, noff = 0, nfault = 0, nact = 0, nscored = 0;
	size_t nact_ss = 0, nss = 0;
	m->t_pass_max_db = m->t_pass_floor_db = NAN;
	m->lag_floor_db = m->plan_db = NAN;
	/* [0] blocks whose centred second is whole, [1] every steady block */
	double sum = 0.0, rip[2] = {0.0, 0.0}, rip_line[2] = {0.0, 0.0};
	size_t nrip[2] = {0, 0};
	for (size_t i = 0; i < r->n; i++) {
		const struct blockrec *b = &r->b[i];
		if (!b->scored)
			continue;
		nscored++;
		int moved = i > 0 && fabs(b->cmd - r->b[i - 1].cmd) > 0.5;
		nact += (size_t)moved;
		if (b->steady) {
			nss++;
			nact_ss += (size_t)moved;
		}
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
			double lin, med;
			int whole = ripple_at(r, i, &lin, &med);
			for (int k = whole ? 0 : 1; k < 2; k++) {
				rip_line[k] += lin * lin;
				rip[k] += med * med;
				nrip[k]++;
			}
		}
	}
	/* what the hand sees while the drill passes f_MT: weighted handle over weighted body in
	 * sliding 0.5 s windows (1 = the rigid handle) */
	m->pass_ratio = NAN;
	m->pass_floor = NAN;
	for (size_t i = 0; i + 50 <= r->n; i++) {
		double q = sim_pass_window(r, i);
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
	int all = nrip[0] == 0;  /* no steady part a second long: its cut windows */
	m->ripple = nrip[all] ? sqrt(rip[all] / (double)nrip[all]) : NAN;
	m->ripple_line = nrip[all] ? sqrt(rip_line[all] / (double)nrip[all]) : NAN;
	m->vapm = nscored ? (double)nact / ((double)nscored * BLOCK_S / 60.0) : NAN;
	m->vapm_ss = nss ? (double)nact_ss / ((double)nss * BLOCK_S / 60.0) : NAN;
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

void sim_metrics_json(hav_json *j, const char *key, const struct metrics *m, int adaptive)
{
	hav_json_obj(j, key);
	hav_json_num(j, "penalty_db_mean", m->pen_mean);
	hav_json_num(j, "penalty_db_p95", m->pen_p95);
	hav_json_num(j, "settle_3db_s", m->settle3);
	hav_json_num(j, "settle_1db_s", m->settle1);
	hav_json_num(j, "ahw", m->ahw);
	hav_json_num(j, "valve_actions_per_min", m->vapm);
	hav_json_num(j, "valve_actions_per_min_ss", m->vapm_ss);
	hav_json_num(j, "ripple_pa", m->ripple);
	hav_json_num(j, "ripple_line_pa", m->ripple_line);
	hav_json_num(j, "t_pass_max_db", m->t_pass_max_db);
	hav_json_num(j, "t_pass_floor_db", m->t_pass_floor_db);
	hav_json_num(j, "pass_ahw_ratio", m->pass_ratio);
	hav_json_num(j, "pass_ahw_floor", m->pass_floor);
	if (isfinite(m->lag_floor_db)) {
		hav_json_num(j, "t_pass_lag_floor_db", m->lag_floor_db);
		hav_json_num(j, "t_pass_plan_db", m->plan_db);
	}
	if (adaptive) {
		hav_json_int(j, "octave_locks", m->octave_locks);
		hav_json_int(j, "f_op_gross_errors", m->f_gross);
		hav_json_num(j, "hold_frac", m->hold_frac);
		hav_json_num(j, "off_frac", m->off_frac);
		hav_json_num(j, "fault_frac", m->fault_frac);
	}
	hav_json_end(j);
}

