// SPDX-License-Identifier: MIT
// havfleet: the partials of every daemon on the DDS domain -> people's days and alerts.
#ifndef HAVFLEET_H
#define HAVFLEET_H

#include <signal.h>
#include <stddef.h>
#include <stdio.h>

#include <dds/dds.h>
#include <havtune/ids.h>

#include "fleet.h"
#include "records.h"

/** Everything havfleet is configured with (havfleet.conf(5), then the command line). */
typedef struct fleet_opts {
	hav_fleet_config fleet;
	long dds_domain;           /**< 0..232, -1: Cyclone's default */
	char prefix[HAV_TOPIC_PREFIX_MAX + 1];
	double duration_s;         /**< stop after this long (tests), 0: run until a signal */
	int verbose;
	int store_enabled;         /**< [store] enabled: -1 auto, 0 false, 1 true */
	char store_path[512];      /**< [store] path, "" for the default */
	char signing_key[512];     /**< [store] signing_key (PEM), "" none */
	long retention_days;       /**< [store] retention_days: sealed days kept, 0 = all */
	char export_dir[512];      /**< [store] export_dir, "" = the store's own directory */
} fleet_opts;

/** Defaults, then $HAV_TOPIC_PREFIX (hav_client_topic_prefix_env).
 *  @return 0, or -EINVAL with the message in err (a $HAV_TOPIC_PREFIX that is not one) */
int fleet_opts_default(fleet_opts *o, char *err, size_t errlen);
/** Apply a config file; 0, or -EINVAL with "FILE:LINE: key: problem" in err (exit 2). */
int fleet_config_load(fleet_opts *o, const char *path, char *err, size_t errlen);
/** Every key of the config file with its value in o, one "section.key = value" per line. */
void fleet_config_print(const fleet_opts *o, FILE *out);

/**
 * The record store havfleet would write: its path into buf, or "" when the store is off
 * ([store] enabled false, or auto with no path configured and no state directory: neither
 * $STATE_DIRECTORY nor /var/lib/havfleet).
 */
const char *fleet_store_path(const fleet_opts *o, char *buf, size_t len);

/** Join and publish until *stop is set or the duration ends, writing partials to rec when
 *  not NULL; 0, or 1 on a DDS failure. */
int fleet_run(const fleet_opts *o, hav_records *rec, volatile sig_atomic_t *stop);

/** The subcommands (store.c): argv[0] is the subcommand's name; the exit status. */
int fleet_cmd_seal(int argc, char **argv);
int fleet_cmd_verify(int argc, char **argv);
int fleet_cmd_history(int argc, char **argv);
int fleet_cmd_report(int argc, char **argv);
int fleet_cmd_prune(int argc, char **argv);

/**
 * Retention (store.c): move the sealed rows of the days before `before` into an export store
 * (hav_records_prune). export NULL: EXPORT_DIR/records-before-DAY-at-TIME.db, in [store]
 * export_dir or else the store's own directory; the name used goes into used.
 * @return as hav_records_prune
 */
int fleet_store_prune(hav_records *r, const fleet_opts *o, const char *store, const char *before,
		      const char *export, hav_records_pruned *p, char *used, size_t usedlen,
		      char *err, size_t errlen);

/** DAY minus n days into out (YYYY-MM-DD; "" when DAY is not one). */
void fleet_day_minus(const char *day, long n, char *out, size_t cap);

/** One log line on stderr (journald takes it under systemd): "havfleet: ...". */
void fleet_log(const char *fmt, ...) __attribute__((format(printf, 1, 2)));

#endif
