// SPDX-License-Identifier: MIT
// The tuner's supervisor as a function of explicit inputs and state (internal: dsp/tuner.c, tests).
#ifndef HAV_TUNER_SUPERVISOR_H
#define HAV_TUNER_SUPERVISOR_H

#include "tuner.h"

/*
 * The state machine of tuner.h's "Supervisor" paragraph, without the filters that feed it:
 * hav_tuner_execute sanitises its inputs, filters f_op and evaluates the map's f_MT, then
 * calls hav_tuner_supervise once per block with what it found. Pure arithmetic on its
 * arguments (real-time safe); every threshold is a field of hav_tuner_params.
 *
 *   FAULT         while in.fault; left for SWITCHED_OFF once it has been clear fault_clear_s
 *   MANUAL        override PRESSURE (FAULT still wins)
 *   SWITCHED_OFF  override OFF; f_op invalid grace_s (or at once from MANUAL); from
 *                 TRACKING/HOLD when f_sw < off_ratio f_MT (keep_ratio while proven)
 *   IDLE          f_op invalid idle_s
 *   HOLD          switch-on: f_sw >= on_ratio f_MT for on_confirm_s with f_op valid as long;
 *                 or on with gamma^2 < coh_min (or T invalid)
 *   TRACKING      on with gamma^2 >= coh_min, after HOLD once gamma^2 >= coh_min + coh_hyst
 *                 for 0.1 s
 */

/** What the supervisor keeps between blocks. Start from hav_tuner_sup_init(). */
typedef struct hav_tuner_sup_state {
	int mode;                /**< enum hav_tuner_mode */
	int settle_pending;      /**< 1 from a switch-on until the caller sees the actuator's
				  *   transient settled (it clears it); 0 whenever off */
	double on_time;          /**< s the switch-on condition has held, >= 0 */
	double coh_ok_time;      /**< s gamma^2 has been >= coh_min + coh_hyst while on, >= 0 */
	double fault_clear_time; /**< s the fault flags have been clear in FAULT, >= 0 */
	double proven;           /**< s left of the last settled coherent |T| < keep_t (the tuned
				  *   state shown to beat the stiff one), <= 1 */
} hav_tuner_sup_state;

/** One block's inputs of the supervisor (already sanitised by the caller). */
typedef struct hav_tuner_sup_input {
	double dt_s;           /**< time since the previous block, s, (0, 1] */
	int fault;             /**< a fault flag is set or the actuator fault is latched (0/1) */
	int override_mode;     /**< enum hav_tuner_override_mode */
	int f_valid;           /**< f_op valid and within [f_min_hz, f_max_hz] (0/1) */
	double valid_time_s;   /**< s f_op has been valid, >= 0 */
	double invalid_time_s; /**< s f_op has been invalid, >= 0 */
	double f_sw_hz;        /**< f_op compared for switching (the filtered level), Hz */
	double f_mt_hz;        /**< f_MT of the state tuned to the present f_op, Hz (NaN when
				*   f_op is invalid: no switching on) */
	int t_valid;           /**< the transmissibility estimate is valid (0/1) */
	double t_coh;          /**< its coherence gamma^2, 0..1 (read only when t_valid) */
	double t_mag;          /**< its magnitude |T|, >= 0 (read only when t_valid) */
} hav_tuner_sup_input;

/**
 * The state before the first block: IDLE, all timers 0.
 * @param s  the state (not NULL)
 */
void hav_tuner_sup_init(hav_tuner_sup_state *s);
/**
 * One block of the supervisor: the new mode, written to s->mode as well.
 * @param p   thresholds (on_ratio, off_ratio, keep_ratio, keep_t, on_confirm_s, grace_s,
 *            idle_s, coh_min, coh_hyst, fault_clear_s); valid per hav_tuner_params_check
 * @param s   the state, updated
 * @param in  this block's inputs
 * @return the new mode (enum hav_tuner_mode), or -EINVAL when an argument is NULL
 */
int hav_tuner_supervise(const hav_tuner_params *p, hav_tuner_sup_state *s,
			const hav_tuner_sup_input *in);

#endif
