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

/** Everything havfleet is configured with (havfleet.conf(5), then the command line). */
typedef struct fleet_opts {
	hav_fleet_config fleet;
	long dds_domain;           /**< 0..232, -1: Cyclone's default */
	char prefix[HAV_TOPIC_PREFIX_MAX + 1];
	double duration_s;         /**< stop after this long (tests), 0: run until a signal */
	int verbose;
} fleet_opts;

/** Defaults, then $HAV_TOPIC_PREFIX. */
void fleet_opts_default(fleet_opts *o);
/** Apply a config file; 0, or -EINVAL with "FILE:LINE: key: problem" in err (exit 2). */
int fleet_config_load(fleet_opts *o, const char *path, char *err, size_t errlen);
/** Every key of the config file with its value in o, one "section.key = value" per line. */
void fleet_config_print(const fleet_opts *o, FILE *out);

/** Join and publish until *stop is set or the duration ends; 0, or 1 on a DDS failure. */
int fleet_run(const fleet_opts *o, volatile sig_atomic_t *stop);

/** One log line on stderr (journald takes it under systemd): "havfleet: ...". */
void fleet_log(const char *fmt, ...) __attribute__((format(printf, 1, 2)));

#endif
