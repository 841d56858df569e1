// SPDX-License-Identifier: MIT
// havfleet.conf: one table of keys drives parsing, ranges and defaults (havfleet.conf(5)).
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "havfleet.h"
#include "inifile.h"

enum kind { K_DOUBLE, K_LONG, K_DOMAIN, K_PREFIX };

struct key {
	const char *section, *name;
	enum kind kind;
	double lo, hi;
	size_t off;   /* into fleet_opts */
};

#define F(m) offsetof(fleet_opts, fleet.m)
static const struct key keys[] = {
	{"fleet", "approach_fraction", K_DOUBLE, 0.1, 0.99, F(approach_fraction)},
	{"fleet", "excluded_fraction", K_DOUBLE, 0, 1, F(excluded_fraction)},
	{"fleet", "overload_fraction", K_DOUBLE, 0, 1, F(overload_fraction)},
	{"fleet", "min_trigger_s", K_DOUBLE, 0, 86400, F(min_trigger_s)},
	{"fleet", "keep_days", K_LONG, 1, 31, F(keep_days)},
	{"fleet", "max_partials", K_LONG, 1, 10000000, F(max_partials)},
	{"fleet", "calibration_tolerance_pct", K_DOUBLE, 0.1, 100, F(calibration_tolerance_pct)},
	{"fleet", "calibration_max_age_h", K_DOUBLE, 0, 8784, F(calibration_max_age_h)},
	{"dds", "domain", K_DOMAIN, 0, 232, offsetof(fleet_opts, dds_domain)},
	{"dds", "topic_prefix", K_PREFIX, 0, 0, offsetof(fleet_opts, prefix)},
};
#undef F

void fleet_config_print(const fleet_opts *o, FILE *out)
{
	const char *base = (const char *)o;

	for (size_t i = 0; i < sizeof keys / sizeof *keys; i++) {
		const struct key *k = &keys[i];
		fprintf(out, "%s.%s = ", k->section, k->name);
		switch (k->kind) {
		case K_DOUBLE: fprintf(out, "%g\n", *(const double *)(base + k->off)); break;
		case K_LONG:
			fprintf(out, "%ld\n", !strcmp(k->name, "keep_days") ? (long)o->fleet.keep_days
									   : (long)o->fleet.max_partials);
			break;
		case K_DOMAIN:
			if (o->dds_domain < 0)
				fprintf(out, "default\n");
			else
				fprintf(out, "%ld\n", o->dds_domain);
			break;
		case K_PREFIX: fprintf(out, "%s\n", o->prefix); break;
		}
	}
}

void fleet_opts_default(fleet_opts *o)
{
	const char *e = getenv("HAV_TOPIC_PREFIX");

	memset(o, 0, sizeof *o);
	hav_fleet_config_default(&o->fleet);
	o->dds_domain = -1;
	snprintf(o->prefix, sizeof o->prefix, "%s",
		 e && hav_topic_prefix_valid(e) ? e : HAV_TOPIC_PREFIX_DEFAULT);
}

static int set_key(void *user, const char *section, const char *name, const char *value,
		   int line, char *err, size_t errlen)
{
	fleet_opts *o = user;
	char *base = (char *)o;
	double d;
	long l;

	(void)line; /* the parser prefixes FILE:LINE */
	for (size_t i = 0; i < sizeof keys / sizeof *keys; i++) {
		const struct key *k = &keys[i];
		if (strcmp(k->section, section) || strcmp(k->name, name))
			continue;
		switch (k->kind) {
		case K_DOUBLE:
			if (hav_cli_double(value, name, k->lo, k->hi, &d, err, errlen) < 0)
				return -1;
			*(double *)(base + k->off) = d;
			return 0;
		case K_LONG:
			if (hav_cli_long(value, name, (long)k->lo, (long)k->hi, &l, err, errlen) < 0)
				return -1;
			if (!strcmp(name, "keep_days"))
				o->fleet.keep_days = (int)l;
			else
				o->fleet.max_partials = (size_t)l;
			return 0;
		case K_DOMAIN:
			if (!strcmp(value, "default")) {
				o->dds_domain = -1;
				return 0;
			}
			return hav_cli_long(value, name, 0, 232, &o->dds_domain, err, errlen) < 0 ? -1 : 0;
		case K_PREFIX:
			if (!hav_topic_prefix_valid(value)) {
				snprintf(err, errlen, "topic_prefix: \"%.40s\" is not " HAV_TOPIC_PREFIX_RULE,
					 value);
				return -1;
			}
			snprintf(o->prefix, sizeof o->prefix, "%s", value);
			return 0;
		}
	}
	snprintf(err, errlen, "[%.20s] %.40s: unknown key", section, name);
	return -1;
}

int fleet_config_load(fleet_opts *o, const char *path, char *err, size_t errlen)
{
	return hav_ini_parse_file(path, set_key, o, err, errlen);
}
