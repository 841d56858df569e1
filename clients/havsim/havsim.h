// SPDX-License-Identifier: MIT
// havsim's shared parts: the option helpers (main.c), the closed loop (loop.c), the figures (metrics.c).
#ifndef HAVSIM_H
#define HAVSIM_H

#include <errno.h>
#include <getopt.h>
#include <stddef.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "actuator.h"
#include "cli.h"
#include "drill.h"
#include "json.h"
#include "plot.h"
#include "pipeline.h"
#include "plant.h"
#include "recording.h"
#include "scenario.h"
#include "series.h"
#include "tracker.h"
#include "tuner.h"
#include "twin.h"
#include "wh_filter.h"
#include "xfer.h"

/* Static functions carry no prefix; functions shared between havsim's files carry sim_. */

#define ERRLEN 320

/* ---- main.c: usage and the option helpers of every sub-command ---- */

extern const char *sim_usage_plant;
/* --detune: the adaptive tuner's target f_I / f_op, 0 = auto (an option of run and score) */
extern double sim_detune;
/* --valve-band: the adaptive tuner's dead band in log frequency (valve wear), --valve-hold:
 * its hold for a same-way move, s; < 0 = the tuner's default (options of run and score) */
extern double sim_valve_band, sim_valve_hold;
/* --tuner-span: > 0 runs the adaptive tuner as havd does, through havd's pipeline once per
 * span of this many s (havd's [pipeline] span_s); 0 = once per block (options of run and
 * score) */
extern double sim_tuner_span;
/* "havsim: MSG" on stderr; HAV_EXIT_USAGE */
int sim_bad(const char *msg);
int sim_positive(const char *v, const char *what, double *out, char *err);
int sim_nonneg(const char *v, const char *what, double *out, char *err);
int sim_plant_finish(hav_plant_params *p, char *err);

/* getopt_long codes of the long options (each sub-command lists the ones it takes) */
enum sim_opt_code {
	OPT_JSON = 0x100, OPT_PLOT, OPT_AMPLITUDE,
	/* sweep */
	OPT_F_MIN, OPT_F_MAX, OPT_STEP,
	/* design */
	OPT_TARGET_HZ, OPT_K_MIN, OPT_K_MAX, OPT_MAX_HOUSING_DIAMETER, OPT_MIN_HOUSING_DIAMETER,
	OPT_MIN_PORT_DIAMETER, OPT_MIN_PORT_LENGTH, OPT_MAX_PORT_LENGTH, OPT_FLUIDS,
	/* run and score */
	OPT_SEED, OPT_PERTURB, OPT_DETUNE, OPT_VALVE_BAND, OPT_VALVE_HOLD, OPT_TUNER_SPAN,
	OPT_SCENARIO, OPT_OUT, OPT_TUNER, OPT_DURATION,
	OPT_FS, OPT_DRIFT, OPT_SCENARIOS, OPT_DURATION_SCALE, OPT_NOISE_SEED, OPT_WARM,
	/* the plant (sweep and design) */
	OPT_PORT_DIAMETER, OPT_HOUSING_DIAMETER, OPT_PORT_LENGTH, OPT_DENSITY, OPT_VISCOSITY,
	OPT_HANDLE_MASS, OPT_HAND_MASS, OPT_DIAPHRAGM_STIFFNESS, OPT_STIFFNESS_SLOPE,
	OPT_STIFFNESS_REF, OPT_C1, OPT_C3, OPT_BETA, OPT_PRESSURE, OPT_STIFFNESS, OPT_TYPE,
	OPT_FLUID,
};
#define SIM_LONGOPT(name, code) { name, required_argument, NULL, code }
#define SIM_PLANT_LONGOPTS                                                                     \
	SIM_LONGOPT("port-diameter", OPT_PORT_DIAMETER),                                       \
	SIM_LONGOPT("housing-diameter", OPT_HOUSING_DIAMETER),                                 \
	SIM_LONGOPT("port-length", OPT_PORT_LENGTH), SIM_LONGOPT("density", OPT_DENSITY),     \
	SIM_LONGOPT("viscosity", OPT_VISCOSITY), SIM_LONGOPT("handle-mass", OPT_HANDLE_MASS), \
	SIM_LONGOPT("hand-mass", OPT_HAND_MASS),                                               \
	SIM_LONGOPT("diaphragm-stiffness", OPT_DIAPHRAGM_STIFFNESS),                           \
	SIM_LONGOPT("stiffness-slope", OPT_STIFFNESS_SLOPE),                                   \
	SIM_LONGOPT("stiffness-ref", OPT_STIFFNESS_REF), SIM_LONGOPT("c1", OPT_C1),           \
	SIM_LONGOPT("c3", OPT_C3), SIM_LONGOPT("beta", OPT_BETA),                             \
	SIM_LONGOPT("pressure", OPT_PRESSURE), SIM_LONGOPT("stiffness", OPT_STIFFNESS),       \
	SIM_LONGOPT("type", OPT_TYPE), SIM_LONGOPT("fluid", OPT_FLUID)
#define SIM_COMMON_LONGOPTS                                                                    \
	SIM_LONGOPT("seed", OPT_SEED), SIM_LONGOPT("perturb", OPT_PERTURB),                   \
	SIM_LONGOPT("detune", OPT_DETUNE), SIM_LONGOPT("valve-band", OPT_VALVE_BAND),          \
	SIM_LONGOPT("valve-hold", OPT_VALVE_HOLD), SIM_LONGOPT("tuner-span", OPT_TUNER_SPAN)
#define SIM_HELP_LONGOPTS                                                                      \
	{ "help", no_argument, NULL, 'h' }, { "json", no_argument, NULL, OPT_JSON }

/*
 * The next option of a sub-command (getopt_long; the first operand ends the options and is
 * an error). Returns its code with *val its value ("" when it is missing, so that each
 * option's own check names it), 'h' for --help/-h, -1 at the end, or '?' with err set:
 * "CMD: unknown option "ARG" (see havsim CMD --help)".
 */
int sim_getopt(int argc, char **argv, const struct option *opts, const char *cmd,
	       const char **val, char *err);
/* 1 = code was one of SIM_COMMON_LONGOPTS (stored), 0 = not, -1 = bad value (err set) */
int sim_common_opt(int code, const char *v, long *seed, double *perturb, char *err);
/* 1 = code was one of SIM_PLANT_LONGOPTS (stored), 0 = not, -1 = bad value (err set) */
int sim_plant_opt(int code, const char *v, hav_plant_params *p, double *pressure, char *err);

/* ---- loop.c: the drill, the twin and a tuner in closed loop ---- */

enum tuner { TUNER_OFF, TUNER_PASSIVE, TUNER_STIFF, TUNER_ADAPTIVE, TUNER_ORACLE, TUNER_PLANNED,
	     TUNER_PLANNED_WH, TUNER_N };
extern const char *const sim_tuner_name[TUNER_N];

/* Block length of the loop (the tuner is called once per block), s. */
#define BLOCK_S 0.01
/* "skip the first 0.2 s when scoring: the drill's smoothed f_op starts low" */
#define SCORE_FROM_S 0.2
/* steady-state scenarios (the drill already running at t = 0, every tuner starting switched
 * off) are scored from here: the switch-on itself is what `startup` scores */
#define SCORE_STEADY_FROM_S 1.0


/* The adaptive tuner's learned state carried from one run to the next, as havd saves it at a
 * producer's detach and loads it at the next attach (hav_tuner_state_save / _load). */
struct sim_tuner_state {
	unsigned char blob[HAV_TUNER_STATE_SIZE];
	int have; /* blob holds a saved state */
};

/* The truth a scorer (and the oracle) may know: the true twin and the stiffness drift. */
struct truth {
	hav_twin_params tp;
	hav_plant_masses m;
	double drift, drift_period_s; /* relative stiffness drift amplitude, period */
	const struct sim_plan *plan;  /* the planned tuner's commands (plan.c), or NULL */
	/* the adaptive tuner starts from state->blob when state->have and leaves its state there
	 * at the end of a run (a warm start, havsim score --warm); NULL: nominal, nothing kept */
	struct sim_tuner_state *state;
};

/* One block of a run, for the scorer. */
struct blockrec {
	double t_s;     /* block start, s */
	double f_true;  /* true smoothed f_op, Hz (0 stopped) */
	double pen_db;  /* 20 log10(|T| / |T_oracle|) at f_true (NaN when stopped) */
	double t_db;    /* 20 log10 |T| at f_true */
	double floor_db; /* 20 log10 of the least |T(f_true)| any pressure gives */
	double cmd;     /* commanded pressure, Pa */
	double f_used;  /* the adaptive tuner's f_op, Hz (NaN: none / other tuner) */
	int mode;       /* the adaptive tuner's mode (-1: other tuner) */
	int scored;     /* inside the scored span */
	int steady;     /* inside the steady-state span (second half) for the ripple */
	int pass;       /* the drill's start-up ramp or collaring (it passes f_MT) */
	double t0_s;    /* start of its run or segment, s */
	double wh_h, wh_b; /* sums of squares of the Wh-weighted handle / body working axis */
	double ks, v2;  /* the true stiffness drift factor; the twin's port velocity, m/s */
};

struct sim_result {
	struct blockrec *b;
	size_t n, cap;
	hav_twin_state last; /* the twin at the end */
	double wh_ss;   /* sum of squares of the Wh-weighted handle working axis (scored) */
	double wh_n;
};

/* Per-block output hook for `run` (recording and track). 0 or -1. */
typedef int (*block_hook)(void *u, const hav_twin_out *o, size_t n, double t_s, double f_smooth,
			  double f_inst_mean, const hav_twin_state *st);

int sim_simulate(const hav_scenario *s, const struct truth *tr, enum tuner tuner,
		 double p_fixed, double t0_s, double score_from_s, struct sim_result *res,
		 block_hook hook, void *u);
int sim_truth_make(const hav_scenario *s, struct truth *tr, double drift, double period);
double sim_oracle_pressure(const struct truth *tr, double f, double ks, double v2);
double sim_passive_pressure(const hav_scenario *s, const struct truth *tr);
int sim_parse_tuner(const char *v, enum tuner *t);
/* |T(f)| of the true plant at the effective pressure pa, drift factor ks and port velocity v2
 * (the twin's own damping evaluation) */
double sim_true_t(const struct truth *tr, double pa, double ks, double f, double v2);

/* ---- plan.c: the lag-aware oracle ---- */

/* A command per 10-ms block planned over the whole run (see plan.c). */
struct sim_plan {
	double *cmd;     /* Pa, one per block */
	size_t n;
	double floor_db; /* the least largest quasi-static |T(f_op)| over the start-up ramp and
			  * collaring through the true lag (the grid's), dB */
	double plan_db;  /* the same of the plan itself, evaluated exactly, dB */
};

enum { SIM_PLAN_PEAK, SIM_PLAN_ENERGY };
/* Plan on the blocks of a reference run (its f_op, drift, port velocity, body energy, and
 * which blocks pass f_MT); mode SIM_PLAN_PEAK or SIM_PLAN_ENERGY. 0, or -1 out of memory. */
int sim_plan_make(const struct truth *tr, const struct sim_result *ref, int mode,
		  struct sim_plan *pl);
void sim_plan_free(struct sim_plan *pl);
int sim_load_scenario(const char *scen, const char *argv0, hav_scenario *s, char *err);

/* ---- metrics.c: the figures of a run ---- */

/* The figures of a run (see usage_score). */
struct metrics {
	double pen_mean, pen_p95, settle3, settle1, ahw, vapm;
	double ripple;        /* r.m.s. of the command about its centred 1-s median (steady) */
	double ripple_line;   /* ... about the line fitted over the centred 1 s */
	double vapm_ss;       /* valve actions per minute over the second half (steady state) */
	double t_pass_max_db; /* max |T(f_op)| dB during the start-up ramp and collaring */
	double t_pass_floor_db; /* max there of the least |T(f_op)| any pressure gives, dB */
	double pass_ratio;    /* max over 0.5 s windows there of Wh handle / Wh body r.m.s. */
	double pass_floor;    /* the same for the best fixed pressure of each window */
	long octave_locks;    /* blocks with the tuner's f_op on 2, 3, 1/2 or 1/3 x the truth */
	long f_gross;         /* blocks with the tuner's f_op off the truth by > 30 % */
	double hold_frac;     /* share of scored running blocks in HOLD */
	double off_frac;      /* share of scored running blocks switched off (IDLE/OFF) */
	double fault_frac;    /* share of scored running blocks in FAULT */
	double lag_floor_db;  /* planned: the lag-aware floor of t_pass_max_db (NAN: none) */
	double plan_db;       /* planned: the plan's own largest quasi-static |T| there, dB */
};

double sim_pass_window(const struct sim_result *r, size_t i);
void sim_metrics_compute(const struct sim_result *r, const double *ev, int nev,
			 struct metrics *m);
void sim_metrics_json(hav_json *j, const char *key, const struct metrics *m, int adaptive);

/* ---- design.c: the geometry search (also score's sweep-25-60) ---- */

struct cand {
	hav_plant_params p;
	const char *fluid;
	double k, t_target, fmt, c1, c3;
	int margin;
};

struct design_lim {
	double kmin, kmax, d1min, d1max, dpmin, lmin, lmax, amp;
};

int sim_design_search(const hav_plant_params *base, double target, double ratio,
		      const struct design_lim *lim, const hav_fluid *const *fl, int nfl,
		      struct cand *best, long *ncand, long *nfeas);

/* ---- the sub-commands ---- */

int cmd_sweep(int argc, char **argv);
int cmd_design(int argc, char **argv);
int cmd_run(int argc, char **argv);
int cmd_score(int argc, char **argv);

#endif
