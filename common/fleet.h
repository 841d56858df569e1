// SPDX-License-Identifier: MIT
// havfleet's join: the partial exposures of every daemon -> a person's daily exposure and the
// alerts (threshold, device, fault). No DDS here: havfleet feeds it samples and publishes what
// it returns, so it is tested on its own and two instances fed the same samples agree.
#ifndef HAV_FLEET_H
#define HAV_FLEET_H

#include <stddef.h>
#include <stdint.h>

#include <havtune/ids.h>

#define HAV_FLEET_TOOLS   64   /**< tools one person can use in a day (Operator.tools) */
#define HAV_FLEET_HOLDERS 64   /**< people one tool can have in a day */

/** Thresholds and limits (havfleet.conf(5)). */
typedef struct hav_fleet_config {
	double approach_fraction;  /**< "approaching" alert at this fraction of the EAV, 0.1..0.99 */
	double excluded_fraction;  /**< device alert: excluded time over trigger time, 0..1 */
	double overload_fraction;  /**< device alert: overload time over trigger time, 0..1 */
	double min_trigger_s;      /**< device alerts wait for this much trigger time, s, >= 0 */
	int keep_days;             /**< days kept (older ones are forgotten), 1..31 */
	size_t max_partials;       /**< partials held at most, 1..10^7 */
	/** "calibration" alert: the tool's latest check deviated more than this, %, 0.1..100 */
	double calibration_tolerance_pct;
	/** "calibration_missing" alert: a tool used with no check on record, or with one older
	 *  than this, h, 0..8784; 0: a check is not required */
	double calibration_max_age_h;
} hav_fleet_config;

/** Defaults: 0.8, 0.1, 0.05, 60 s, 2 days, 100 000 partials, 5 %, 0 h (not required). */
void hav_fleet_config_default(hav_fleet_config *c);

/** One partial as the join needs it (a havtune Partial sample). */
typedef struct hav_fleet_partial {
	char device_id[64];
	char operator_id[64];   /**< HAV_OPERATOR_UNASSIGNED: counted for the device only */
	char day[32];           /**< YYYY-MM-DD */
	double ahv;             /**< over the trigger time, m/s^2 */
	double trigger_s;       /**< included trigger time, s */
	double a8;              /**< A_i(8), m/s^2 */
	double points;
	double excluded_s;      /**< excluded trigger time, s */
	double overload_s;      /**< trigger time with the overload flag, s */
	double run_ahv;         /**< the tool's a_hv now, m/s^2 */
	int active;             /**< the person holds the tool now */
	uint64_t ts_ns;         /**< the sample's source timestamp, ns since the epoch */
	int64_t calib_time_s;   /**< the instrument's last calibration check, Unix s; 0 none */
	double calib_deviation_pct; /**< its level deviation, % (finite when calib_time_s) */
} hav_fleet_partial;

/** One tool in a person's day. */
typedef struct hav_fleet_tool {
	char device_id[64];
	double ahv, trigger_s, a8, points;
} hav_fleet_tool;

/** A person's day (a havtune Operator sample). */
typedef struct hav_fleet_operator {
	char operator_id[64];
	char day[32];
	double a8;              /**< sqrt(sum A_i(8)^2), m/s^2 */
	double points;          /**< sum of the tools' points */
	int status;             /**< enum hav_exposure_status */
	double time_to_eav_s;   /**< at the a_hv of the tools in use now; INFINITY: none in use */
	double time_to_elv_s;
	unsigned n_tools;
	hav_fleet_tool tools[HAV_FLEET_TOOLS]; /**< sorted by device id */
} hav_fleet_operator;

/** Alert states. */
enum hav_alert_state { HAV_ALERT_RAISED = 0, HAV_ALERT_CLEARED, HAV_ALERT_ACKNOWLEDGED };

/** An alert (a havtune Alert sample). */
typedef struct hav_fleet_alert {
	char alert_id[128];     /**< KIND/OPERATOR/DAY or KIND/DEVICE/DAY */
	char kind[32];          /**< approaching_eav eav elv excluded_time overload calibration
				 *   calibration_missing fault */
	char severity[16];      /**< info warning critical */
	int state;              /**< enum hav_alert_state */
	char operator_id[64];
	char device_id[64];
	char day[32];
	double value, threshold;
	char message[256];
	uint64_t raised_ns;     /**< source timestamp of the sample that raised it */
	uint64_t changed_ns;    /**< of its latest state */
	char ack_by[64];
} hav_fleet_alert;

typedef struct hav_fleet hav_fleet;

/** NULL + errno EINVAL (bad config) / ENOMEM. */
hav_fleet *hav_fleet_create(const hav_fleet_config *c);
/** NULL-safe. */
void hav_fleet_destroy(hav_fleet *f);

/**
 * Take a partial (the latest per device, operator and day replaces the one before: state,
 * not events). Its person's day (unless unassigned) is then marked to publish, and its
 * threshold and device alerts evaluated. The tool's calibration check is the newest any of
 * its partials of the day has carried (a partial without one, as after a havd restart,
 * does not forget it).
 * A partial is cumulative: one whose trigger time or A(8) is below the held one's is refused
 * (forged, replayed, or a daemon that lost its state: it would erase a measured dose).
 * @return 1 stored (changed), 0 the same as held, -EINVAL (bad values: ids, day, numbers),
 *         -ESTALE (below the held one), -ENOSPC (max_partials, or a person with
 *         HAV_FLEET_TOOLS tools, or a tool with HAV_FLEET_HOLDERS people that day), -ENOMEM
 */
int hav_fleet_put(hav_fleet *f, const hav_fleet_partial *p);

/**
 * A tool's actuator state (from its set-point): fault raises, anything else clears, the
 * device's fault alert of that day.
 * @param day  the day (YYYY-MM-DD) the state belongs to
 * @return 0, -EINVAL
 */
int hav_fleet_fault(hav_fleet *f, const char *device_id, const char *day, int fault,
		    uint64_t ts_ns);

/**
 * An acknowledgement (havctl ack): sticky; the earliest one wins.
 * @return 0, -ENOENT (no such alert), -EINVAL
 */
int hav_fleet_ack(hav_fleet *f, const char *alert_id, const char *by, uint64_t ts_ns);

/**
 * An alert published by any havfleet (this one too): adopt what it knows earlier (an earlier
 * raise, an acknowledgement), so that instances converge whenever they started.
 * @return 1 adopted something, 0 nothing new, -EINVAL
 */
int hav_fleet_adopt(hav_fleet *f, const hav_fleet_alert *a);

/** The next person's day to publish (marked by a put since the last call): 1, or 0 none. */
int hav_fleet_next_operator(hav_fleet *f, hav_fleet_operator *out);
/** The next alert whose state changed: 1, or 0 none. */
int hav_fleet_next_alert(hav_fleet *f, hav_fleet_alert *out);

/** A person's day as it stands: 0, or -ENOENT. */
int hav_fleet_operator_get(const hav_fleet *f, const char *operator_id, const char *day,
			   hav_fleet_operator *out);

/** Counts: partials held, people's days held, alerts held. */
void hav_fleet_counts(const hav_fleet *f, size_t *partials, size_t *operators, size_t *alerts);

/** "raised", "cleared", "acknowledged". */
const char *hav_alert_state_name(int state);
/** State of a name, or -1. */
int hav_alert_state_from_name(const char *name);

#endif
