// SPDX-License-Identifier: MIT
// Scenario files (INI): drill excitation profile plus twin settings for havsim run and havd --sim.
#ifndef HAV_SCENARIO_H
#define HAV_SCENARIO_H

#include <stddef.h>
#include <stdint.h>

#include "drill.h"
#include "twin.h"

/*
 * A scenario is an INI file (parsed with libinih). Sections and keys, all optional, SI units:
 *   [scenario] name, description
 *   [run]      duration (s or 90m/1h), fs (Hz), seed, pressure (Pa, the passive tuner's fixed
 *              pressure; default: the nominal map's pressure for f_op), perturb (0..0.5, spread
 *              of the twin's true parameters around the nominal ones)
 *   [drill]    f_op, idle, ramp, collar, collar_ratio, collar_end, stop, wander,
 *              wander_period, jitter, harmonics (list "50,16,8"), axis_gain ("0.4,0.3,1"),
 *              steps ("10:1.08, 20:0.94" = t_s:ratio), ring_modes, ring_amp, ring_f_lo,
 *              ring_f_hi, ring_tau, amp_jitter, dc_t, dc_amp, dc_tau (the drill's DC-shift
 *              artefact on the body working axis)
 *   [plant]    type (A|B), port_diameter, housing_diameter, port_length, fluid (name from
 *              hav_fluid_table) or density + viscosity, handle_mass, hand_mass, stiffness (N/m
 *              or "ring"), diaphragm_stiffness, stiffness_slope (N/m per Hz),
 *              stiffness_ref (Hz), ring_outer_radius, ring_inner_radius,
 *              ring_thickness, ring_modulus, ring_poisson, c1, c3, beta
 *   [actuator] p_min, p_max, knee, soft_ratio, off, off_ratio, shape, tau
 *   [twin]     working_axis (x|y|z), mount_f, mount_zeta, update, amp_tau
 *   [sensor]   noise, full_scale, dc_threshold, dc_step, dc_tau (applied to all six channels)
 * Errors read "FILE:LINE: key: problem".
 */

/** A loaded scenario. */
typedef struct hav_scenario {
	char name[64];              /**< [scenario] name (default: the file's base name) */
	char description[256];      /**< [scenario] description */
	double duration_s;          /**< [run] duration, s, > 0 (30) */
	double fs_hz;               /**< [run] fs, Hz (10000) */
	uint64_t seed;              /**< [run] seed (1) */
	double pressure_pa;         /**< [run] pressure for the passive tuner, Pa; NAN = from map */
	double perturb;             /**< [run] relative spread true vs nominal twin, 0..0.5 (0) */
	hav_drill_profile drill;    /**< the excitation (noise_rms kept 0: the twin's sensor adds
				     *   the noise to every channel) */
	hav_twin_params twin;       /**< the nominal twin (what a controller is told) */
} hav_scenario;

/**
 * Defaults: a steady 33 Hz drill (hav_drill_profile_default) on the thesis design with the
 * stiffness raised to 168 kN/m so the tuning branch covers f_I 34 -> 26 Hz (thesis section 5.6)
 * with the least |T(33 Hz)| in its middle, sensor noise 0.5 m/s^2.
 */
void hav_scenario_default(hav_scenario *s);
/**
 * Load a scenario file over the defaults.
 * Read as every configuration is (inifile.h: a regular file; a NUL byte, a continuation or
 * long line, or a key given twice refused at its line).
 * @param err  "FILE:LINE: key: problem" for bad content, "FILE: cannot open: ..." otherwise
 * @return 0, -EINVAL (bad content: exit 2), or -ENOENT (missing or unreadable)
 */
int hav_scenario_load(const char *path, hav_scenario *s, char *err, size_t errlen);
/**
 * Resolve a scenario name ("steady") or path ("my.ini", "./x") to a file: a name is looked up
 * as NAME.ini in $HAV_SCENARIO_DIR, ./scenarios, the scenarios/ folder next to the program's
 * build tree (../../scenarios from the binary), and $PREFIX/share/havtune/scenarios.
 * @param argv0  the program's argv[0] (may be NULL)
 * @return 0 with the path in out, -ENOENT, or -ENAMETOOLONG (the path does not fit out)
 */
int hav_scenario_resolve(const char *name, const char *argv0, char *out, size_t outlen);
/** Set the sample rate and seed of the drill and the twin together (the drill's ringing band
 *  is clipped to 0.45 fs_hz). */
void hav_scenario_set_rate(hav_scenario *s, double fs_hz, uint64_t seed);
/**
 * The pressure that puts the nominal twin's f_I on f_hz, by the nominal actuator map (clamped
 * to the softening branch [0, knee]).
 * @return Pa, or NAN when the scenario's plant is invalid
 */
double hav_scenario_pressure_for(const hav_scenario *s, double f_hz);

#endif
