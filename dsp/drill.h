// SPDX-License-Identifier: MIT
// Seeded, deterministic percussive rock-drill excitation: drill-body acceleration (PHYSICS.md §4).
#ifndef HAV_DRILL_H
#define HAV_DRILL_H

#include <stddef.h>
#include <stdint.h>

/*
 * Model (PHYSICS.md §4; thesis §2.3, figs 2.4-2.7: Boart Longyear S215/S25, ~33 Hz, ~50 m/s²
 * at the fundamental in Z, a visible second harmonic, most energy far higher):
 *
 *   f_p(t)   profile frequency (idle, start-up ramp, collaring, run, steps, stop) x (1 + slow
 *            wander): the drill's mean rate, no jitter (hav_drill_profile_f).
 *   cycles   each percussion cycle k runs at f_inst = f_p(t) (1 + jitter g_k), g_k ~ N(0,1)
 *            clipped to +-3, drawn independently per cycle: cycle-to-cycle period jitter of
 *            relative r.m.s. `jitter`. The phase phi = integral of f_inst dt (cycles) therefore
 *            random-walks about the profile, as a real piston does; impact k is at phi = k.
 *   f_smooth the true frequency a short-time analysis can know: f_inst averaged with a centred
 *            triangular kernel of full length smooth_s (the generator runs smooth_s/2 ahead to
 *            produce it). A triangle of 0.69 W has the second moment of the Hann^2 energy
 *            weighting of a Hann window of length W, so smooth_s = 0.18 s matches 256 ms
 *            analysis windows. Frames before t = 0 count as stopped.
 *   periodic sum over h of harm_amp[h-1] * level * sin(2 pi h phi + theta_h), phi the jittered
 *            phase (phi passes k at the impact k); level = min(f_p / f_op_hz, 1.5), so the
 *            amplitude grows through the start-up ramp and is zero while stopped.
 *   ringing  at each impact, ring_modes decaying sinusoids (structural modes of the drill body)
 *            with frequencies uniform in [ring_f_lo_hz, ring_f_hi_hz], onset amplitude ring_amp
 *            x level x (1 + amp_jitter N(0,1)), random sign, decay time ring_tau_s.
 *   noise    white Gaussian sensor noise of noise_rms per axis (present also while stopped).
 *   dc shift optional piezo DC-shift artefact (ISO 5349-2): from the first impact at or after
 *            dc_t_s, an offset dc_amp decaying with dc_tau_s, on the working axis.
 *
 * Axes: index 0 = x, 1 = y, 2 = z. The working (percussion) axis is z (index 2, the thesis's
 * basicentric Z of fig. 2.1); axis_gain scales the x and y components (each axis has its own
 * random harmonic phases and mode signs). Output frames are interleaved x,y,z.
 *
 * Everything is drawn from two xoshiro256** streams seeded by `seed` (one for the cycle
 * schedule, one for the rest): the same profile and seed give bit-identical output whatever
 * the block sizes passed to hav_drill_execute.
 */

/** Number of harmonics of the impact train the profile can carry. */
#define HAV_DRILL_MAX_HARM 12
/** Number of frequency steps the profile can carry. */
#define HAV_DRILL_MAX_STEPS 8
/** Index of the working (percussion) axis in an output frame. */
#define HAV_DRILL_WORKING_AXIS 2

/** One step of the operating frequency. */
typedef struct hav_drill_step {
	double t_s;   /**< time of the step, s, >= 0 (steps are applied in time order) */
	double ratio; /**< new frequency / f_op_hz from t_s on (not cumulative), 0.2..3 */
} hav_drill_step;

/** Drill excitation profile: plain data, fill with hav_drill_profile_default then edit. */
typedef struct hav_drill_profile {
	double fs_hz;       /**< sample rate, Hz, 200..1e6 */
	uint64_t seed;      /**< random seed (any value) */
	/* operating frequency and its timeline */
	double f_op_hz;     /**< nominal running operating frequency, Hz, 1..500 (drills 25-60) */
	double idle_s;      /**< stopped (noise only) from t = 0 for this long, s, >= 0 */
	double ramp_s;      /**< start-up ramp 0 -> first running frequency, s, >= 0 (0: instant) */
	double collar_s;    /**< collaring duration after the ramp, s, >= 0 (0: none) */
	double collar_ratio;/**< collaring frequency / f_op_hz, 0.2..1 (thesis: runs lower) */
	double collar_end_s;/**< linear transition collaring -> running, s, >= 0 */
	double stop_s;      /**< time the drill stops (noise only afterwards), s; <= 0: never */
	hav_drill_step steps[HAV_DRILL_MAX_STEPS]; /**< frequency steps (after idle/ramp/collar) */
	int n_steps;        /**< number of valid entries in steps, 0..HAV_DRILL_MAX_STEPS */
	double wander;      /**< slow wander amplitude, fraction of f, 0..0.3 (typ. 0.10) */
	double wander_period_s; /**< period of the main wander component, s, >= 0.1 */
	double jitter;      /**< cycle-to-cycle period jitter, relative r.m.s., 0..0.1 (typ. 0.02) */
	double smooth_s;    /**< full length of the f_smooth kernel, s, 0..2 (0: f_smooth = f_inst) */
	/* periodic part (working axis) */
	double harm_amp[HAV_DRILL_MAX_HARM]; /**< peak amplitude of harmonic h = i+1, m/s², >= 0 */
	double axis_gain[3]; /**< gain of each axis relative to the working axis, >= 0 (z = 1) */
	/* broadband impact ringing */
	int ring_modes;     /**< decaying modes started per impact, 0..4 */
	double ring_amp;    /**< onset peak amplitude of each mode, m/s², >= 0 */
	double ring_f_lo_hz;/**< lowest mode frequency, Hz, > 0 */
	double ring_f_hi_hz;/**< highest mode frequency, Hz, ring_f_lo_hz..0.45 fs_hz */
	double ring_tau_s;  /**< mode decay time constant, s, > 0 (typ. 1-3 ms) */
	double amp_jitter;  /**< impact-to-impact relative amplitude r.m.s. of the ringing, 0..1 */
	/* sensor */
	double noise_rms;   /**< white sensor noise per axis, m/s² r.m.s., >= 0 */
	double dc_t_s;      /**< DC-shift artefact: time, s; < 0: no artefact */
	double dc_amp;      /**< DC-shift offset at onset, m/s², any sign */
	double dc_tau_s;    /**< DC-shift decay time constant, s, > 0 */
} hav_drill_profile;

/**
 * Fill p with a steady S215-like drill: f_op 33 Hz, 2 % jitter, smooth_s 0.18 s, harmonics 50, 16, 8, 5, 3, 2,
 * 1.5, 1 m/s² (z), axis gains x 0.4, y 0.3, three ringing modes per impact of 450 m/s² in
 * 600-3000 Hz with 1.5 ms decay (about 100 m/s² r.m.s. above 500 Hz), noise 0.5 m/s², no idle,
 * ramp, collaring, wander, steps, stop or DC shift.
 * @param p      profile to fill (not NULL)
 * @param fs_hz  sample rate, Hz, 200..1e6
 * @param seed   random seed
 */
void hav_drill_profile_default(hav_drill_profile *p, double fs_hz, uint64_t seed);

/**
 * Profile frequency f_p at time t: the drill's mean rate with wander, without cycle jitter.
 * NaN if p is NULL.
 * @param t_s  time, s, >= 0
 */
double hav_drill_profile_f(const hav_drill_profile *p, double t_s);

typedef struct hav_drill hav_drill;

/**
 * Create a generator at t = 0.
 * @param p  profile (copied); every field checked against its range
 * @return the generator, or NULL with errno = EINVAL (p NULL or a field out of range) or ENOMEM
 */
hav_drill *hav_drill_create(const hav_drill_profile *p);
/** Back to t = 0 with the same seed (the output then repeats exactly). */
void hav_drill_reset(hav_drill *d);
/**
 * Generate the next n frames; block-size invariant; no allocation.
 * @param acc       3 n doubles, interleaved x,y,z drill-body acceleration, m/s² (not NULL)
 * @param f_inst    n doubles, instantaneous operating frequency of the current cycle, Hz, 0
 *                  while stopped; may be NULL
 * @param f_smooth  n doubles, f_inst smoothed over smooth_s (centred), Hz; may be NULL
 * @param n         number of frames, any
 */
void hav_drill_execute(hav_drill *d, double *acc, double *f_inst, double *f_smooth, size_t n);
/** Time of the next frame to be generated, s. */
double hav_drill_time(const hav_drill *d);
/** Number of impacts generated so far. */
uint64_t hav_drill_impacts(const hav_drill *d);
/** The profile the generator was created with. */
const hav_drill_profile *hav_drill_get_profile(const hav_drill *d);
/** Free (NULL-safe). */
void hav_drill_destroy(hav_drill *d);

#endif
