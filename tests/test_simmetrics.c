// SPDX-License-Identifier: MIT
// Tests of havsim's scoring figures (clients/havsim/metrics.c) on made-up command tracks: the
// pressure ripple about the command's centred 1-s median counts a command that goes back and
// forth, and not one that only moves one way (a staircase), wherever its steps fall.
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <criterion/criterion.h>

#include "../clients/havsim/havsim.h"

/* 20 s of 10-ms blocks, all scored, the second half steady; cmd(i) the command */
static struct metrics score(double (*cmd)(size_t i))
{
	struct sim_result r;
	struct metrics m;

	memset(&r, 0, sizeof r);
	r.n = r.cap = 2000;
	r.b = calloc(r.n, sizeof *r.b);
	cr_assert_not_null(r.b);
	for (size_t i = 0; i < r.n; i++) {
		struct blockrec *b = &r.b[i];
		b->t_s = (double)i * BLOCK_S;
		b->f_true = 40;
		b->f_used = NAN;
		b->mode = -1;
		b->scored = 1;
		b->steady = i >= 1000;
		b->wh_h = b->wh_b = 1;
		b->cmd = cmd(i);
	}
	sim_metrics_compute(&r, NULL, 0, &m);
	free(r.b);
	return m;
}

/* one way only: a 20-Pa step every 0.4 s (some within 0.5 s of the steady half's ends) */
static double staircase(size_t i)
{
	return 1000.0 + 20.0 * (double)(i / 40);
}

/* back and forth: +-10 Pa, turning every 0.1 s */
static double hunting(size_t i)
{
	return 1000.0 + ((i / 10) % 2 ? 10.0 : -10.0);
}

/* a held command with one step 0.2 s before the end of the run */
static double late_step(size_t i)
{
	return i >= 1980 ? 1030.0 : 1000.0;
}

Test(simmetrics, a_staircase_has_no_ripple_even_at_the_edges)
{
	struct metrics m = score(staircase);
	cr_assert(m.ripple < 1e-9, "one-way steps read as %.3f Pa of ripple", m.ripple);
	/* the line fit counts the steps (informational) */
	cr_assert(m.ripple_line > 1.0, "%.3f", m.ripple_line);
	m = score(late_step);
	cr_assert(m.ripple < 1e-9, "a step at the end read as %.3f Pa of ripple", m.ripple);
}

Test(simmetrics, hunting_is_ripple)
{
	struct metrics m = score(hunting);
	/* about the median (+10 or -10) a sample sits 0 or 20 Pa off: between 10 and 20 Pa r.m.s.
	 * (turning every 0.1 s, the centre of a second is mostly in the minority: 20) */
	cr_assert(m.ripple >= 10 && m.ripple <= 20 + 1e-9, "%.3f Pa", m.ripple);
}
