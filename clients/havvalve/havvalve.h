// SPDX-License-Identifier: MIT
// havvalve: one device's absorber set-point (DDS) -> the pressure regulator (IIO DAC or PWM).
#ifndef HAVVALVE_H
#define HAVVALVE_H

#include <stddef.h>

#include <havtune/ids.h>

#include "valvemap.h"

enum valve_backend { VALVE_IIO = 0, VALVE_PWM = 1 };
enum valve_safe { VALVE_SAFE_STIFF = 0, VALVE_SAFE_VENT = 1 };

/** havvalve's configuration (havvalve(8)); every field has its key in config.c's table. */
typedef struct valve_config {
	char device_id[HAV_DEVICE_ID_MAX + 1]; /**< whose set-point is followed */
	double timeout_s;        /**< no valid set-point for this long: safe state, s */
	int check_age;           /**< a sample written longer than timeout_s ago is stale */
	int safe;                /**< enum valve_safe */
	double safe_pressure_pa; /**< the stiff state's pressure, Pa */
	double p_min_pa, p_max_pa; /**< the actuator's limits, Pa */
	int log_level;           /**< syslog level 3..7 */
	long dds_domain;         /**< 0..232, -1: Cyclone's default */
	char topic_prefix[HAV_TOPIC_PREFIX_MAX + 1];
	int backend;             /**< enum valve_backend */
	char sysfs_root[256];    /**< prefix of /sys (the test seam) */
	char iio_device[64];     /**< iio:deviceN, or the device's name attribute */
	long iio_channel;        /**< N of out_voltageN_raw */
	long raw_min, raw_max;   /**< the DAC's code range */
	long pwm_chip, pwm_channel; /**< pwmchipN / pwmM */
	long period_ns;          /**< PWM period, ns */
	int map_table;           /**< 0: linear (gain, offset), 1: table */
	double gain, offset;     /**< linear map: output = offset + gain P */
	double out_min, out_max; /**< output limits (V or duty fraction) */
	char table[1024];        /**< "P:OUT, P:OUT, ..." */
	double vent_output;      /**< output of the vent state (V or duty fraction) */
	hav_valvemap map;        /**< built by valve_config_finish */
	char where[256];         /**< the configuration's name (its file) for messages */
} valve_config;

/** Built-in defaults, then the environment ($HAV_CONFIG's [dds], $HAV_TOPIC_PREFIX,
 *  $HAV_SYSFS_ROOT). @return 0 or -EINVAL with the message in err */
int valve_config_defaults(valve_config *c, char *err, size_t errlen);
/** Apply the INI file at path. @return 0 or -EINVAL ("FILE:LINE: [section] key: ...") */
int valve_config_file(valve_config *c, const char *path, char *err, size_t errlen);
/** Set one key from text, as a file line would ("section", "key", "value").
 *  @return 0, -ENOENT (unknown key) or -EINVAL ("[section] key: ...") */
int valve_config_set(valve_config *c, const char *section, const char *key, const char *value,
		     char *err, size_t errlen);
/** Check the keys against one another and build the map. @param where names the config
 *  (file or "defaults") in err. @return 0 or -EINVAL */
int valve_config_finish(valve_config *c, const char *where, char *err, size_t errlen);

/* --- log: "<N>havvalve: ..." lines on stderr (journald reads the priority) --- */
extern int valve_log_level;
void valve_log_write(int level, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
#define valve_log(level, ...)                                  \
	do {                                                   \
		if ((level) <= valve_log_level)                \
			valve_log_write((level), __VA_ARGS__); \
	} while (0)
#define VALVE_ERR 3
#define VALVE_WARN 4
#define VALVE_NOTICE 5
#define VALVE_INFO 6
#define VALVE_DEBUG 7

/* --- output: the regulator's sysfs interface --- */
typedef struct valve_output valve_output;
/** Open the backend (IIO: read _scale/_offset, refuse a DAC powered down that this user
 *  cannot power up (read_only: a warning, valve_output_warning), or a name two devices
 *  have; PWM: export, polarity normal, period) and
 *  write no level yet but, where a PWM channel's period changes, the safe fraction of the
 *  shorter period first.
 *  @param safe_level  the safe state's output level (V or duty)
 *  @param read_only  the raw file need not be writable (IIO); a PWM channel is not opened
 *                    so (its opening writes): -EPERM
 *  @param rc  0, or the negative errno: -ENODEV when the IIO device is not there
 *  @return the output, or NULL with the reason in err */
valve_output *valve_output_open(const valve_config *c, double safe_level, int read_only, int *rc,
				char *err, size_t errlen);
/** 0 when this process may write the output's raw file (IIO code, PWM duty_cycle), else the
 *  negative errno. */
int valve_output_writable(const valve_output *o);
/** The path of the output's raw file. */
const char *valve_output_raw_file(const valve_output *o);
/** The raw value (IIO code or PWM duty, ns) an output level gives: the nearest. */
long long valve_output_raw(const valve_output *o, double level);
/**
 * Whether the levels the configuration can ask for are codes of the channel (IIO: raw_min..
 * raw_max with its _scale and _offset; a PWM duty fraction always is). The safe level must be:
 * a safe state the DAC clamps is not safe.
 * @param safe_level  the safe state's output level (V or duty)
 * @return 0; 1 with a warning in err (part of the map's range is clamped to the nearest
 *         code); -EINVAL with the refusal in err (the safe level is not a code), each naming
 *         the configuration, its keys and the numbers
 */
int valve_output_check(const valve_output *o, const valve_config *c, double safe_level,
		       char *err, size_t errlen);
/** The output level a raw value gives (IIO: volts of the code; PWM: duty fraction). */
double valve_output_level(const valve_output *o, long long raw);
/** Whether a level is off the code it is written as by more than the rounding's half a step:
 * beyond the codes, clamped. */
int valve_output_clamped(const valve_output *o, double level);
/** Write a raw value when it differs from the last one written (PWM: enabled after the first
 *  write). @return 0, or -errno with the file named in err */
int valve_output_write(valve_output *o, long long raw, char *err, size_t errlen);
/** Read the raw file back (an IIO channel's powerdown; a PWM channel's enable, period and
 *  polarity) and, when something holds another value than havvalve's (a write from outside;
 *  a reset the driver reports), make it right: for PWM the polarity normal and the period
 *  through the safe fraction, then the last value written again and enabled: the output is
 *  the state machine's, not whoever wrote last.
 *  @param found  receives what was there ("PATH held "..."") when it differed
 *  @return 0 (as written, or nothing written yet), 1 (made right), VALVE_REFRESH_UNREAD
 *          (an attribute could not be read back: err; nothing written), or -errno (err):
 *          the device gone (no such file or device) or a write that failed */
int valve_output_refresh(valve_output *o, char *found, size_t n, char *err, size_t errlen);
#define VALVE_REFRESH_UNREAD 2
/** The next write writes whatever the last was, and enables (powers up) the output. */
void valve_output_unwritten(valve_output *o);
/** Write raw whatever was written before, enabled, a PWM channel's polarity and period made
 *  right first (the exit's safe state). @return 0, or -errno with the file in err */
int valve_output_reassert(valve_output *o, long long raw, char *err, size_t errlen);
/** What the read-only open of --check-config found wrong but did not refuse (a powerdown
 *  this user cannot clear), or NULL. */
const char *valve_output_warning(const valve_output *o);
/** "out_voltage0_raw of iio:device0" or "pwmchip0/pwm1" */
const char *valve_output_name(const valve_output *o);
/** The unit of an output level: "V" or "duty". */
const char *valve_output_unit(const valve_output *o);
void valve_output_close(valve_output *o);

/* --- follow: the set-point -> output state machine with its safety rules --- */
enum valve_state { VALVE_START = 0, VALVE_FOLLOWING, VALVE_SAFE };

typedef struct valve_follow {
	const valve_config *c;
	int state;           /**< enum valve_state */
	double t_valid;      /**< monotonic time of the last valid set-point, s */
	double pressure_pa;  /**< the pressure applied (clamped); NAN in the vent state */
	double level;        /**< the output level applied (V or duty) */
	int clamped;         /**< the last valid set-point was clamped */
	unsigned long ignored; /**< non-finite, stale or future set-points ignored in a row */
	unsigned ignore_kinds; /**< the kinds logged in this run: bit 1 non-finite, 2 stale,
				*   3 written in the future */
	unsigned long n_valid, n_ignored_total;
	char why[160];       /**< the reason of the last transition, for its log line */
} valve_follow;

/** What a follow call did: nothing, a new output level, or a new state (f->why says why). */
enum { VALVE_SAME = 0, VALVE_MOVED = 1, VALVE_TRANSITION = 2 };

/** Start in the safe state (START). */
void valve_follow_init(valve_follow *f, const valve_config *c);
/**
 * One set-point sample.
 * @param p_pa   its pressure_pa (anything: non-finite is ignored with a log line)
 * @param mode   its mode string (for the log)
 * @param age_s  now - its source timestamp, s (NAN: unknown); with check_age, beyond
 *               timeout_s either way (stale, or from the future) it is ignored
 * @param now_s  monotonic time, s
 * @return VALVE_SAME, VALVE_MOVED or VALVE_TRANSITION
 */
int valve_follow_sample(valve_follow *f, double p_pa, const char *mode, double age_s,
			double now_s);
/** Time passes: the timeout. @return VALVE_SAME or VALVE_TRANSITION (to the safe state) */
int valve_follow_tick(valve_follow *f, double now_s);
/** Enter the safe state for a reason (put in f->why). @return VALVE_TRANSITION, or
 *  VALVE_SAME when already safe */
int valve_follow_safe(valve_follow *f, const char *why);
/** "safe (stiff 40000 Pa)", "safe (vent)" or "following" */
const char *valve_state_name(const valve_follow *f, char *buf, size_t n);

#endif
