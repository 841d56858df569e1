// SPDX-License-Identifier: MIT
// Adaptive isolation-frequency tuner: supervisor, learned f_I(P) map, phase trim, set-point.
#ifndef HAV_TUNER_H
#define HAV_TUNER_H

#include <stddef.h>
#include <stdint.h>

#include "actuator.h"
#include "plant.h"

/*
 * Method (PHYSICS.md section 5; thesis section 5.6 for the actuator).
 *
 * Feed-forward. The pressure comes from the operating frequency through a learned map
 * f_I(P): f_I(P) = f_nom(P) exp(c(P)), f_nom = sqrt(k0 r_nom(P) / Meq3) / 2 pi from the nominal
 * plant and actuator curve (r_nom = hav_actuator_ratio), c(P) a log-frequency correction on a
 * grid of HAV_TUNER_MAP_NODES pressures over [p_min, 1.5 knee], linearly interpolated. The
 * set-point inverts the map on its falling (softening) branch only, so the rising branch
 * beyond the (true, unknown) knee is never used to tune; a target outside that branch clamps
 * to its end. The target frequency is the tracker's f_op through an alpha-beta (level and
 * slope) filter whose band is narrow at steady state (the cycle jitter is not worth
 * following: pressure ripple) and wide while f_op manoeuvres, predicted forward by the
 * estimate's age plus the nominal pneumatic lag, so a ramp of f_op is met without lag.
 *
 * Measurement. At f_op the transmissibility estimate T (complex H1) gives the stiffness that
 * produced it without assuming the damping: eq. 4.12 with structural damping is
 *     T = (K + A) / (K + B),  K = k (1 + i beta),  A = -Meq3 w^2 + i w c3f, B = -Meq1 w^2 + i w c1f
 * (c1f, c3f the port-flow share of Ceq1/Ceq3 from the nominal model), so
 *     K = (A - T B) / (T - 1),  k = Re K,  f_I = sqrt(k / Meq3) / 2 pi.
 * beta drops out, Meq3 is geometry, and an error of the hand mass (Meq1) gives no error where
 * f_I = f_op and a small one at the least-|T| detuning (tests/test_tuner.c measures it with
 * the hand 20 % off). This is the
 * phase criterion of section 5 made quantitative: with the thesis's beta ~0.2 the phase at
 * f_I is about -65 deg rather than -90 deg and depends on beta and the hand, so e = cos(angle T)
 * alone would leave a bias of several percent; the normalised error used here is
 *     e = ln(f_I,meas / (detune f_op))   (0 on tune, > 0 when the absorber is too stiff).
 * Target. What the hand feels is |T(f_op)|, and with damping its least value over the
 * pressure is not where the undamped f_I equals f_op: |T| = |K + A| / |K + B| keeps falling
 * a little below f_I = f_op while the denominator grows, and the port losses deepen the
 * effect. By default (detune 0) the target is therefore the f_I with the least |T(f_op)|
 * (hav_plant_k_least_t on the nominal masses and beta, with the port-flow damping measured:
 * the same complex T also fits a multiple s of the nominal model's port-flow damping, learned
 * as damp_scale, because those losses grow with the amplitude, thesis appendix J, and the
 * nominal model can only guess the amplitude). On the scenarios' plant this is f_I ~0.84-0.9
 * f_op and 1.5-2 dB below the undamped tuning. A fixed detune 0.8..1.1 puts f_I on detune x
 * f_op instead (1: the undamped definition of PHYSICS.md section 5).
 * Each coherent, settled measurement is paired with the effective pressure at the time the
 * estimate refers to (input t_delay_s; a short history of the modelled effective pressure)
 * and pulls the map towards (P, f_I,meas) with a Gaussian kernel in P plus a global share, so a
 * wrong nominal stiffness (a uniform scale of f_I) is learned everywhere at once and a wrong
 * knee or softening depth locally. Learning pauses while the pressure or f_op moved in the
 * averaging span (the pairing would be ambiguous).
 *
 * Phase trim. A slow integrator on e (gain trim_gain, 1/s, 0.1..0.25 per section 5) adds a
 * log-frequency offset to the target; frozen when gamma^2 < coh_min, clamped (anti-windup)
 * while the pressure sits on a limit in the direction of the error and to +-trim_max, and fed
 * only the small residual |e| < trim_band (the map takes larger errors, and both integrating
 * them would wind the trim up).
 *
 * Supervisor (modes below). SWITCHED_OFF commands the switch-off pressure (stiff: f_MT far
 * above the drill) at start-up, while collaring, while the estimate is invalid, and while
 * f_op < on_ratio f_MT(P_ff) (1.15: tuned for the least |T| the absorber beats the stiff
 * state from ~1.15 f_MT, below section 5's 1.3); it switches on straight to the
 * feed-forward pressure (a ramp would drag f_MT through f_op, section 5) by the quickest way
 * the pneumatic lag allows: the lowest command until one block more would pass the
 * feed-forward, then the command that lands on it (the lag still drags f_MT through f_op,
 * but ~1.4 x faster at the crossing than a step to the feed-forward) once f_op has been
 * valid for on_confirm_s (before the map has learned anything, its f_MT there carries the
 * share learn_global of the stiff state's measured log-frequency deviation from the nominal
 * curve: the same rubber carries both states)
 * and stays on down to off_ratio f_MT (hysteresis), or down to keep_ratio f_MT while the
 * measured |T| (coherent, settled) is below keep_t, i.e. the tuned state is shown to beat the
 * stiff one (whose |T| exceeds 1 below its f_MT) even where the map's f_MT is uncertain
 * (the hand's mass is not known). TRACKING <-> HOLD on the coherence with
 * hysteresis (HOLD freezes the trim and the learning; the feed-forward keeps following a valid
 * f_op, which is still trusted). A tracker dropout first holds the pressure for grace_s, then
 * switches off; no f_op for idle_s is IDLE (stiff, ready for the next start-up). A fault flag
 * is FAULT: the safe pressure, until the flags have been clear for fault_clear_s; so is an
 * actuator that does not follow its commands (the measured pressure outside what any lag from
 * half to twice the nominal one makes of them, act_fault_*), latched until hav_tuner_reset or
 * an operator's hav_tuner_override. Rate limit, dead band and the dead band's hold of a
 * same-way move (valve wear) on the command in TRACKING/HOLD; every output is finite and within
 * [p_min, p_max] whatever the inputs (non-finite or contradictory inputs count as invalid).
 */

/*
 * Use (havsim's closed loop, one call per 10-ms block; havd's RT thread and havsim
 * --tuner-span, one per pipeline span: hav_pipeline_tuner_input fills the input from the
 * span, and hav_pipeline_restart_xfer is the restart):
 *   create: hav_tuner_params_default(&p, &nominal_plant, &nominal_actuator) (the config's or
 *           the scenario's nominal twin), hav_tuner_create(&p); then hav_tuner_state_load()
 *           of the persisted blob (-ESTALE: made for another absorber; start nominal).
 *   block:  feed the block to the tracker (body working axis) and, with the tracker's last
 *           f_op (NaN while invalid) set by hav_xfer_set_frequency, to the xfer estimator
 *           (body and handle working axes); fill hav_tuner_input from hav_tracker_last
 *           (f_age_s = stream time - t_center_s), hav_xfer_get(x, 1, ...) and
 *           hav_xfer_delay_s, the pressure sensor (or NaN) and the fault flags; call
 *           hav_tuner_execute; command out.pressure_pa; when out.restart_estimate, call
 *           hav_xfer_reset (the frequency is set again at the next block).
 *   commands (main thread -> RT thread through the command ring): hav_tuner_override.
 *   persistence (main thread, e.g. once a minute and at exit, from a copy made on the RT
 *           thread with hav_tuner_state_save into a preallocated buffer): write the blob.
 */

/** Pressure nodes of the learned map. */
#define HAV_TUNER_MAP_NODES 24
/** Entries of the effective-pressure history (at the call rate; 0.64 s at 100 calls/s). */
#define HAV_TUNER_HISTORY 64
/** Version of the state blob written by hav_tuner_state_save. */
#define HAV_TUNER_STATE_VERSION 2u
/** Size of the state blob, bytes. */
#define HAV_TUNER_STATE_SIZE 264u

/** Operating mode of the tuner (also the mode of the set-point). */
enum hav_tuner_mode {
	HAV_TUNER_IDLE = 0,         /**< drill stopped: stiff state, ready for start-up */
	HAV_TUNER_SWITCHED_OFF = 1, /**< start-up, collaring, invalid estimate: stiff state */
	HAV_TUNER_TRACKING = 2,     /**< feed-forward + phase trim + learning */
	HAV_TUNER_HOLD = 3,         /**< low coherence: trim and learning frozen */
	HAV_TUNER_FAULT = 4,        /**< sensor or actuator fault: safe pressure */
	HAV_TUNER_MANUAL = 5        /**< manual pressure from outside */
};

/** Fault flags of hav_tuner_input.faults. */
#define HAV_TUNER_FAULT_SENSOR 0x1u   /**< sensor stream invalid (clipping, DC shift, lost) */
#define HAV_TUNER_FAULT_ACTUATOR 0x2u /**< actuator does not follow its command */

/** Manual override (hav_tuner_override). */
enum hav_tuner_override_mode {
	HAV_TUNER_OVERRIDE_NONE = 0,     /**< automatic */
	HAV_TUNER_OVERRIDE_PRESSURE = 1, /**< hold the given pressure (mode MANUAL) */
	HAV_TUNER_OVERRIDE_OFF = 2       /**< force the switched-off (stiff) state */
};

/** Settings. Start from hav_tuner_params_default(). */
typedef struct hav_tuner_params {
	hav_plant_params plant;       /**< nominal plant (what the controller is told); valid */
	hav_actuator_params actuator; /**< nominal actuator curve and lag; valid */
	double excitation_x3_m;  /**< base displacement amplitude for the nominal damping model,
				  *   m, 0..0.01 (0.0005) */
	double f_min_hz;         /**< lowest f_op accepted as valid, Hz, > 0 (15) */
	double f_max_hz;         /**< highest f_op accepted as valid, Hz, > f_min_hz (120) */
	double p_safe_pa;        /**< pressure in FAULT, Pa, p_min..p_max (actuator.off) */
	double on_ratio;         /**< switch on at f_op >= on_ratio f_MT(P_ff), 1..3 (1.15) */
	double off_ratio;        /**< switch off below off_ratio f_MT(P_ff), 1..on_ratio (1.1) */
	double keep_ratio;       /**< ... or, while a settled coherent |T| < keep_t shows the tuned
				  *   state working, below keep_ratio f_MT only, 1..off_ratio (1.05) */
	double keep_t;           /**< |T| below which the tuned state is kept, 0..1 (0.95; the stiff
				  *   state gives > 1 below its f_MT) */
	double on_confirm_s;     /**< f_op valid (and above on_ratio f_MT) this long, s, 0..5 (0.2) */
	double grace_s;          /**< tracker dropout held before switching off, s, 0..5 (0.15) */
	double idle_s;           /**< no f_op this long = drill stopped (IDLE), s, > grace_s (1) */
	double coh_min;          /**< gamma^2 below which the trim and map freeze, 0..1 (0.8) */
	double coh_hyst;         /**< gamma^2 must reach coh_min + coh_hyst to resume, 0..0.2 (0.05) */
	double trim_gain;        /**< phase-trim integrator gain, 1/s, 0..1 (0.15) */
	double trim_max;         /**< |trim| bound, log-frequency, 0..0.3 (0.1) */
	double detune;           /**< target f_I / f_op: 0 = the least |T(f_op)| (see Target
				  *   above), or fixed 0.8..1.1 (1: the undamped f_I on f_op) (0) */
	double trim_band;        /**< the trim integrates only errors |e| below this (larger ones
				  *   are the map's to learn), log-frequency, 0..1 (0.01) */
	double learn_gain;       /**< map update per measurement, fraction of the error, 0..1 (0.05) */
	double damp_tau_s;       /**< time constant of the damp_scale average over the coherent
				  *   settled estimates, s, 0.01..600 (3; shorter adds pressure
				  *   ripple) */
	double learn_global;     /**< share of each update applied to every node, 0..1 (0.3) */
	double learn_width_pa;   /**< Gaussian kernel half-width of an update in P, Pa, > 0
				  *   (0.15 knee) */
	double learn_steady;     /**< largest relative change of f_op and of f_nom(P) over the
				  *   averaging span for a measurement to be learned, 0..0.2 (0.03) */
	double predict_max_s;    /**< longest forward prediction of f_op, s, 0..1 (0.35) */
	double slope_max_hz_s;   /**< bound of the f_op slope used for prediction, Hz/s, >= 0 (6) */
	double rate_pa_s;        /**< command slew limit in TRACKING/HOLD, Pa/s, > 0 (5000) */
	double deadband_pa;      /**< command changes smaller than this are not made, Pa, 0..1e4 (2) */
	double deadband_lf;      /**< ... nor those that move the map's f_I by less than this, log
				  *   frequency, 0..0.2 (0.015: valve wear, docs/tuner.md); neither
				  *   band applies to a switch-on, a mode change or a slew under way */
	double deadband_hold_s;  /**< after a move, a further one in the same direction waits
				  *   this long since the command last moved unless the map puts it
				  *   deadband_far dead bands off or f_op manoeuvres, s, 0..10 (1; 0:
				  *   no wait) */
	double deadband_far;     /**< ... multiple of deadband_lf that is not held, >= 1 (1.75) */
	double band_slow_hz;     /**< band of the f_op filter at steady state, Hz, 0.001..10 (0.15) */
	double band_fast_hz;     /**< band while f_op manoeuvres, Hz, band_slow_hz..10 (0.6) */
	double maneuver;         /**< mean relative innovation that selects the fast band, 0..0.5
				  *   (0.025) */
	double maneuver_hold_s;  /**< the fast band is kept this long after, s, 0..10 (1) */
	double step_reset;       /**< relative jump that restarts the filter on the new value,
				  *   0..1 (0.04) */
	double fault_clear_s;    /**< faults clear this long before leaving FAULT, s, 0..60 (1) */
	double act_fault_pa;     /**< actuator watch (with a measured pressure, any finite value):
				  *   the reading outside what the commands give through any lag from
				  *   half to twice the nominal one by more than this, Pa, 0..1e6
				  *   (100), or ... */
	double act_fault_rel;    /**< ... this share of that pressure, 0..10 (0.1), ... */
	double act_fault_s;      /**< ... for this long, on two readings in a row at least (the
				  *   verdict of a reading holds until the next, at most this long),
				  *   is an actuator fault: FAULT, latched until hav_tuner_reset or
				  *   hav_tuner_override, s, 0.01..60 (1) */
} hav_tuner_params;

/** One block's inputs. Anything non-finite or out of range counts as invalid. */
typedef struct hav_tuner_input {
	double dt_s;          /**< time since the previous call, s, (0, 1] (e.g. 0.01) */
	double f_op_hz;       /**< tracker's operating frequency, Hz (NaN when none) */
	int f_valid;          /**< tracker's validity (1 = confirmed detection) */
	double f_age_s;       /**< age of f_op: now - the time it refers to, s, 0..2 (tracker
			       *   window centre, e.g. 0.128 s + the hop since it was made) */
	double t_f_hz;        /**< frequency at which T was estimated (xfer point f_hz), Hz */
	double t_re, t_im;    /**< transmissibility H1 handle/body at t_f_hz */
	double t_coh;         /**< coherence gamma^2, 0..1 */
	int t_valid;          /**< the estimator's validity */
	double t_delay_s;     /**< time the estimate refers to before now, s, 0..1
			       *   (hav_xfer_delay_s) */
	double pressure_pa;   /**< measured effective pressure, Pa, or NaN (then modelled from the
			       *   commands with the nominal lag) */
	uint32_t faults;      /**< HAV_TUNER_FAULT_* */
} hav_tuner_input;

/** The set-point (published as the set-point topic). */
typedef struct hav_tuner_setpoint {
	int mode;             /**< enum hav_tuner_mode */
	double pressure_pa;   /**< commanded pressure, Pa, always finite, in [p_min, p_max] */
	double target_f_i_hz; /**< isolation frequency aimed at, Hz (NaN when not tuning) */
	double f_op_hz;       /**< operating frequency used, Hz (NaN when none) */
	double confidence;    /**< 0..1: coherence x how much of the map has been learned;
			       *   0 when not tuning */
	int restart_estimate; /**< 1 once after a switch-on, when the actuator's transient has
			       *   settled: the caller should restart the transmissibility
			       *   estimator (hav_xfer_reset), whose averages still hold the stiff
			       *   state (|T| tens of times larger) and would keep gamma^2 low */
} hav_tuner_setpoint;

/** Counters and learned quantities, for status and tests. */
typedef struct hav_tuner_stats {
	uint64_t calls;          /**< execute calls since create/reset */
	uint64_t learned;        /**< measurements learned into the map */
	uint64_t rejected;       /**< inputs rejected as non-finite or contradictory */
	uint64_t switch_ons;     /**< SWITCHED_OFF -> TRACKING transitions */
	uint64_t actuator_faults; /**< actuator faults detected (act_fault_*) */
	double trim;             /**< phase-trim integrator, log-frequency */
	double last_error;       /**< last normalised error e = ln(f_I,meas / (detune f_op))
				  *   (NaN: none) */
	double p_effective_pa;   /**< modelled (or measured) effective pressure, Pa */
	double damp_scale;       /**< the damping that fits the measured T beyond the nominal
				  *   beta, as a multiple of the nominal port-flow damping (1 until
				  *   measured; an error of beta lands here too); it sets the
				  *   least-|T| detune and enters the stiffness measurement */
} hav_tuner_stats;

typedef struct hav_tuner hav_tuner;

/**
 * Defaults for a nominal plant and actuator (copied).
 * @param plant     nominal plant (not NULL)
 * @param actuator  nominal actuator (not NULL)
 */
void hav_tuner_params_default(hav_tuner_params *p, const hav_plant_params *plant,
			      const hav_actuator_params *actuator);
/**
 * Validate.
 * @param err  receives a one-line reason naming the field (may be NULL)
 * @return 0 or -EINVAL
 */
int hav_tuner_params_check(const hav_tuner_params *p, char *err, size_t errlen);
/**
 * Create (allocates, evaluates the nominal damping model; not real-time).
 * @return the tuner in IDLE with the nominal map, or NULL with errno = EINVAL or ENOMEM
 */
hav_tuner *hav_tuner_create(const hav_tuner_params *p);
/** Back to IDLE; the learned map is kept (hav_tuner_forget clears it). */
void hav_tuner_reset(hav_tuner *t);
/** Forget what was learned: the nominal map, trim 0. */
void hav_tuner_forget(hav_tuner *t);
/**
 * One block: update the supervisor, the map and the trim, and make the set-point.
 * Real-time safe (no allocation, no I/O, bounded time).
 * @param in   this block's inputs (NULL = all invalid with dt 0.01 s)
 * @param out  the set-point (not NULL)
 * @return 0, or -EINVAL (t or out NULL)
 */
int hav_tuner_execute(hav_tuner *t, const hav_tuner_input *in, hav_tuner_setpoint *out);
/**
 * Manual override from outside (e.g. the DDS command topic); takes effect at the next call.
 * FAULT still takes precedence.
 * @param mode         enum hav_tuner_override_mode
 * @param pressure_pa  for HAV_TUNER_OVERRIDE_PRESSURE, Pa, finite (clamped to the limits)
 * @return 0, or -EINVAL
 */
int hav_tuner_override(hav_tuner *t, int mode, double pressure_pa);
/**
 * The learned isolation frequency at a pressure.
 * @param p_pa  Pa (clamped to the map's range)
 * @return Hz, or NAN when t is NULL
 */
double hav_tuner_map_f_i(const hav_tuner *t, double p_pa);
/**
 * The feed-forward pressure for an isolation frequency (inverse of the map on its falling
 * branch, clamped to it).
 * @param f_hz  Hz, > 0
 * @return Pa, or NAN on bad arguments
 */
double hav_tuner_pressure_for(const hav_tuner *t, double f_hz);
/** Counters and learned quantities. 0 or -EINVAL. */
int hav_tuner_stats_get(const hav_tuner *t, hav_tuner_stats *s);
/** Name of a mode ("idle", "switched_off", "tracking", "hold", "fault", "manual"; "?"). */
const char *hav_tuner_mode_name(int mode);

/**
 * Export what was learned as a versioned blob (little-endian; magic "HAVTUNER", version,
 * a fingerprint of the nominal plant and actuator, the map, the trim, counters, the damping
 * scale, CRC-32).
 * @param buf  room for HAV_TUNER_STATE_SIZE bytes
 * @param len  bytes available
 * @return bytes written (HAV_TUNER_STATE_SIZE), or -EINVAL (bad arguments), -ENOSPC (short)
 */
int hav_tuner_state_save(const hav_tuner *t, void *buf, size_t len);
/**
 * Import a blob; on any error the tuner is unchanged.
 * @return 0, -EINVAL (bad arguments, wrong size or magic, CRC mismatch, values out of range),
 *         -EPROTONOSUPPORT (other version), -ESTALE (made for another nominal plant/actuator)
 */
int hav_tuner_state_load(hav_tuner *t, const void *buf, size_t len);
/** Free (NULL-safe). */
void hav_tuner_destroy(hav_tuner *t);

#endif
