// SPDX-License-Identifier: MIT
// Digital twin of the absorber handle: body acceleration in, handle/body sensor signals out.
#ifndef HAV_TWIN_H
#define HAV_TWIN_H

#include <stddef.h>
#include <stdint.h>

#include "actuator.h"
#include "drill.h"
#include "frame.h"
#include "plant.h"

/*
 * The working axis integrates thesis eq. 4.12 driven by the body acceleration; the other two
 * axes carry the handle on the rubber mount as a base-excited SDOF. The linear part is
 * discretised exactly for an input that is linear between samples (first-order hold, via the
 * matrix exponential of the augmented system), so a sampled sine sees T(w) to within the hold's
 * sinc^2 (< 0.01 % below 100 Hz at 10 kHz) at any stiffness and damping, and the scheme is
 * unconditionally stable. Every `update_s` (counted in samples, so independent of how the
 * caller splits its blocks) the actuator lag advances, the stiffness k(P) and, when the plant's
 * damping is modelled, Ceq1/Ceq3 from beta*k/w and the port losses at the smoothed port
 * velocity amplitude are re-evaluated, and the state transition is recomputed. The physical
 * state (relative displacement and velocity, body velocity) carries over unchanged.
 */

/** Lowest sample rate the twin accepts, Hz. */
#define HAV_TWIN_FS_MIN 1000.0

/** Sensor model applied to each of the six acceleration channels. */
typedef struct hav_sensor_params {
	double noise_rms;    /**< white Gaussian noise, m/s^2 r.m.s., >= 0 (0) */
	double full_scale;   /**< output clipped to +-full_scale, m/s^2; 0 = none (0) */
	double dc_threshold; /**< |a| above which a shock shifts the baseline, m/s^2; 0 = off */
	double dc_step;      /**< baseline shift per triggering sample, m/s^2, sign of the shock */
	double dc_tau;       /**< decay time of the baseline shift, s, > 0 (0.5) */
} hav_sensor_params;

/** Twin parameters. Start from hav_twin_params_default(). */
typedef struct hav_twin_params {
	double fs_hz;                 /**< sample rate, Hz, >= HAV_TWIN_FS_MIN and >= 10 x the
				       *   highest natural frequency of the model */
	hav_plant_params plant;       /**< the ("true") plant */
	hav_actuator_params actuator; /**< the ("true") actuator curve and lag */
	int working_axis;             /**< 0..2: x, y or z is the axis through the absorber (2) */
	double mount_f_hz;            /**< natural frequency of the handle (m1) on the rubber mount
				       *   in the two other axes, Hz, > 0 (60) */
	double mount_zeta;            /**< damping ratio of that mount, 0..2 (0.1) */
	double update_s;              /**< coefficient update interval, s, > 0 (0.0025) */
	double amp_tau_s;             /**< smoothing of the port velocity amplitude, s, > 0 (0.1) */
	double excitation_hz;         /**< frequency for beta*k/w until set; 0 = use f_I (0) */
	double x2_amp_hint;           /**< initial port velocity amplitude, m/s, >= 0 (0) */
	double pressure_pa;           /**< initial pressure (command and effective), Pa (0) */
	double body_leak_hz;          /**< corner of the leaky body-velocity integrator, Hz, > 0
				       *   (0.02; only the Ceq3-Ceq1 and port-velocity terms use it) */
	hav_sensor_params sensor;     /**< sensor model for all six channels */
	uint64_t seed;                /**< seed of the sensor noise */
} hav_twin_params;

/** Defaults at fs_hz: the thesis design plant (hav_plant_params_default), the default actuator,
 *  working axis z, a noiseless unclipped sensor. */
void hav_twin_params_default(hav_twin_params *p, double fs_hz);
/**
 * Validate (plant, actuator, rates).
 * @param err  receives a one-line reason, e.g. "fs: 800 Hz is too low for the model (>= 1000)"
 * @return 0 or -EINVAL
 */
int hav_twin_params_check(const hav_twin_params *p, char *err, size_t errlen);
/**
 * True parameters that differ from nominal ones: the actuator curve as
 * hav_actuator_params_perturb, and stiffness, hand mass and beta each scaled by a factor
 * uniform in [1-amount, 1+amount] (the stiffness only when it is given).
 * @param amount  relative spread, 0..0.5
 * @return 0 or -EINVAL
 */
int hav_twin_params_perturb(const hav_twin_params *nominal, uint64_t seed, double amount,
			    hav_twin_params *out);

/** One output sample. */
typedef struct hav_twin_out {
	float accel[HAV_CH_COUNT];      /**< sensed handle x,y,z then body x,y,z, m/s^2 */
	float accel_true[HAV_CH_COUNT]; /**< the same before the sensor model, m/s^2 */
	float pressure_pa;              /**< dynamic pressure driving the port fluid column
					 *   (m2 x2'' + c_f x2')/a, Pa */
	float port_velocity;            /**< fluid velocity x2' in the port (thesis x2), m/s */
} hav_twin_out;

/** What the twin is doing now. */
typedef struct hav_twin_state {
	double pressure_pa;   /**< effective pressure above the diaphragm, Pa */
	double command_pa;    /**< last commanded pressure (clamped), Pa */
	double k;             /**< stiffness now, N/m */
	double c1, c3;        /**< Ceq1, Ceq3 now, N*s/m */
	double meq1, meq3;    /**< kg */
	double f_i_hz;        /**< undamped isolation frequency now, Hz */
	double f_mt_hz;       /**< undamped maximum-transmissibility frequency now, Hz */
	double excitation_hz; /**< frequency used for beta*k/w, Hz */
	double v2_amp;        /**< smoothed port velocity amplitude, m/s */
	uint64_t samples;     /**< samples processed since reset */
} hav_twin_state;

typedef struct hav_twin hav_twin;

/**
 * Build a twin at rest.
 * @return the twin, or NULL with errno = EINVAL (bad parameters; see hav_twin_params_check)
 *         or ENOMEM
 */
hav_twin *hav_twin_create(const hav_twin_params *p);
/** Back to rest: zero state, initial pressure, sensor state and noise sequence restarted. */
void hav_twin_reset(hav_twin *t);
/** Command the pressure above the diaphragm, Pa (clamped to the actuator's limits); it
 *  takes effect, through the pneumatic lag, from the next coefficient update. */
void hav_twin_set_pressure(hav_twin *t, double pa);
/** Frequency used for the structural damping beta*k/w (e.g. the drill's f_op), Hz, > 0;
 *  0 = follow the current f_I. Takes effect from the next coefficient update. */
void hav_twin_set_excitation_hz(hav_twin *t, double f_hz);
/** Scale the element stiffness k (a slow drift: temperature, ageing; 1 = none), 0.5..2 (other
 *  values ignored); takes effect from the next coefficient update. Reset restores 1. */
void hav_twin_set_stiffness_scale(hav_twin *t, double scale);
/**
 * Run n samples; block-size invariant, no allocation.
 * @param body  3 n doubles, interleaved x,y,z true drill body acceleration, m/s^2 (a
 *              non-finite value is taken as 0)
 *              (hav_drill_execute's layout)
 * @param out   n output samples
 */
void hav_twin_execute(hav_twin *t, const double *body, hav_twin_out *out, size_t n);
/** The current state. */
void hav_twin_state_get(const hav_twin *t, hav_twin_state *s);
/** The parameters the twin runs with. */
const hav_twin_params *hav_twin_params_get(const hav_twin *t);
/** Free (NULL-safe). */
void hav_twin_destroy(hav_twin *t);

/*
 * A ready-made simulated sensor source (for havd when no producer is attached): the drill
 * excitation of dsp/drill.h through the twin, six float channels per frame, consuming a
 * pressure set-point. The drill's true smoothed f_op sets the twin's structural-damping
 * frequency at fixed 256-sample boundaries of the stream, so the output does not depend on
 * how the caller splits it (set-points take effect from the call after they are given).
 */
typedef struct hav_twin_source hav_twin_source;

/** Frames generated per internal step (and the alignment of the excitation updates). */
#define HAV_TWIN_SOURCE_CHUNK 256

/**
 * @param drill  excitation profile (copied; its fs_hz must equal twin->fs_hz; set its
 *               noise_rms to 0 and use twin->sensor for sensor noise)
 * @param twin   the (true) twin parameters (copied)
 * @return the source, or NULL with errno = EINVAL (bad or mismatched parameters) or ENOMEM
 */
hav_twin_source *hav_twin_source_create(const hav_drill_profile *drill,
					const hav_twin_params *twin);
/** Back to t = 0 (drill and twin reset; same seeds, so the stream repeats). */
void hav_twin_source_reset(hav_twin_source *s);
/** The air-pressure set-point, Pa (clamped by the actuator; pneumatic lag applies). */
void hav_twin_source_set_pressure(hav_twin_source *s, double pa);
/**
 * Generate n frames of HAV_CH_COUNT floats (handle x,y,z, body x,y,z, m/s^2, sensed);
 * no allocation, block-size invariant.
 * @param f_op  n true smoothed operating frequencies, Hz (0 while stopped); may be NULL
 */
void hav_twin_source_execute(hav_twin_source *s, float *frames, double *f_op, size_t n);
/** The twin inside (for hav_twin_state_get). */
const hav_twin *hav_twin_source_twin(const hav_twin_source *s);
/** Free (NULL-safe). */
void hav_twin_source_destroy(hav_twin_source *s);

#endif
