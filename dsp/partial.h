// SPDX-License-Identifier: MIT
// A person's partial exposure from one tool over the tool's trigger time, and the person's daily
// exposure from the partials (ISO 5349-1 §5.2 eq. 3, Directive 2002/44/EC Annex A).
#ifndef HAV_PARTIAL_H
#define HAV_PARTIAL_H

#include <stdint.h>

#include "validity.h"

/**
 * When a tool counts as running (its "trigger time", the exposure duration ISO 5349-2 §7.3
 * asks for): the time over which a partial's energy means are taken.
 */
enum hav_trigger {
	HAV_TRIGGER_ALWAYS = 0, /**< every span of the stream */
	HAV_TRIGGER_FOP,        /**< spans with a confirmed operating frequency */
	HAV_TRIGGER_LEVEL,      /**< spans whose weighted vector r.m.s. reaches a floor */
};

/**
 * The absorber's mode in a span, as the device's set-point names it (Setpoint.mode), for the
 * time a partial's tool ran in each: the order is that of Partial.mode_s.
 */
enum hav_partial_mode {
	HAV_PMODE_NONE = 0,     /**< "none": the stream has no absorber tuner (no body axes) */
	HAV_PMODE_OFF,          /**< "off": the operator's mode, absorber vented */
	HAV_PMODE_PASSIVE,      /**< "passive": held at the passive pressure */
	HAV_PMODE_MANUAL,       /**< "manual": the operator's pressure */
	HAV_PMODE_IDLE,         /**< "idle": adaptive, no operating frequency yet */
	HAV_PMODE_SWITCHED_OFF, /**< "switched_off": adaptive, stiff (tuning would not pay) */
	HAV_PMODE_TRACKING,     /**< "tracking": adaptive, following f_op */
	HAV_PMODE_HOLD,         /**< "hold": adaptive, the pressure held (low coherence) */
	HAV_PMODE_FAULT,        /**< "fault": the actuator watch found a fault */
	HAV_PMODE_COUNT
};

/** The name of a mode as above, or "?" for any other value. */
const char *hav_partial_mode_name(unsigned mode);
/** The mode of a name as above, or -1. */
int hav_partial_mode_from_name(const char *name);
/** A mode's name as above, or "mode_N" for a number this build does not know (a later
 *  havd's), into buf. @return buf */
const char *hav_partial_mode_label(unsigned mode, char buf[24]);

/** Partial exposure of one (device, operator, day): enough to restore it exactly. */
typedef struct hav_partial {
	double energy[3];          /**< integral of a_w^2 dt over included trigger time, per axis, m^2/s^3 */
	double energy_c[3];        /**< compensation terms of energy (Neumaier) */
	double trigger_s;          /**< included trigger time, s */
	double trigger_c;          /**< compensation term of trigger_s */
	double excluded_s;         /**< trigger time excluded (invalid spans), s */
	double idle_s;             /**< time held but not triggered, s */
	double flag_s[HAV_FLAG_COUNT]; /**< trigger time with each validity flag raised, s */
	uint32_t flags_seen;       /**< union of the flags raised in trigger time */
	uint32_t reserved;
	uint64_t spans;            /**< spans added */
	/** trigger time (included and excluded) in each enum hav_partial_mode, s; their sum is
	 *  trigger_s + excluded_s, or less for a partial restored from before they were kept
	 *  (the last member: an older snapshot's record ends before it) */
	double mode_s[HAV_PMODE_COUNT];
} hav_partial;

/** Summary of a partial. */
typedef struct hav_partial_result {
	double ahw[3];      /**< a_hw per axis, energy mean over the trigger time, m/s^2 r.m.s. */
	double ahv;         /**< vibration total value, m/s^2 */
	double trigger_s;   /**< included trigger time, s */
	double excluded_s;  /**< excluded trigger time, s */
	double a8;          /**< partial daily exposure A_i(8), m/s^2 */
	double points;      /**< HSE exposure points of A_i(8) */
} hav_partial_result;

/**
 * Is the tool running in this span?
 * @param rule        enum hav_trigger
 * @param f_op_valid  1 when the span has a confirmed operating frequency
 * @param span_ahv    the span's weighted vector r.m.s., m/s^2 (>= 0; NaN counts as not reached)
 * @param floor       HAV_TRIGGER_LEVEL's floor, m/s^2 (>= 0)
 * @return 1 or 0 (0 for an unknown rule)
 */
int hav_trigger_test(enum hav_trigger rule, int f_op_valid, double span_ahv, double floor);

/** "always", "fop", "level". */
const char *hav_trigger_name(enum hav_trigger rule);
/** Rule of a name (as above), or -1. */
int hav_trigger_from_name(const char *name);

/** Forget everything (a new session, a new day). */
void hav_partial_reset(hav_partial *p);

/**
 * Add one processed span.
 * @param span_ahw   the span's weighted r.m.s. per axis, m/s^2 (finite, >= 0 when included)
 * @param span_s     its duration, s (finite, > 0; other spans are refused)
 * @param triggered  1: the tool ran (hav_trigger_test); 0: idle time, tracked only
 * @param flags      the span's validity flags (enum hav_validity_flag): 0 = included
 * @param mode       the absorber's mode in the span (enum hav_partial_mode)
 * @return 0, or -EINVAL (nothing added) for a bad span or mode
 */
int hav_partial_add(hav_partial *p, const double span_ahw[3], double span_s, int triggered,
		    unsigned flags, unsigned mode);

/** Summary: a_hw = sqrt(E_axis / T), A_i(8) = sqrt(sum E / T0) (ISO 5349-1 eq. 2). */
void hav_partial_get(const hav_partial *p, hav_partial_result *out);

/**
 * Plausibility of a partial from outside (a journal, a DDS sample): every value finite and
 * non-negative, the times within one day, the modes' times within the trigger time.
 * @param day_s  the day's length, s (> 0; 86400 unless a DST day)
 * @return 0, or -EINVAL
 */
int hav_partial_check(const hav_partial *p, double day_s);

/**
 * A person's daily exposure from the partial exposures of the tools used:
 * A(8) = sqrt(sum A_i(8)^2) (ISO 5349-1 eq. 3; Directive 2002/44/EC Annex A.1).
 * @param a8  n partial exposures, m/s^2 (each finite, >= 0)
 * @return A(8), m/s^2, or NaN when a value is not finite or negative
 */
double hav_a8_total(const double *a8, unsigned n);

/**
 * Time left before a daily exposure reaches a limit at a vibration total value from now on:
 * sqrt(A8^2 + ahv^2 t / T0) = limit  =>  t = T0 (limit^2 - A8^2) / ahv^2.
 * @param a8     today's A(8) so far, m/s^2 (>= 0)
 * @param ahv    the a_hv of the tool in use now, m/s^2 (>= 0)
 * @param limit  EAV or ELV, m/s^2 (> 0)
 * @return s; 0 when the limit is reached, INFINITY when ahv is 0, NaN for bad arguments
 */
double hav_time_to_limit_after(double a8, double ahv, double limit);

#endif
