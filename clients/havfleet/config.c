// SPDX-License-Identifier: MIT
// havfleet.conf: one table of keys drives parsing, ranges and defaults (havfleet.conf(5)).
#include <errno.h>
#include <stdio.h>
#include <sys/stat.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "clientcfg.h"
#include "havfleet.h"
#include "inifile.h"

enum kind { K_DOUBLE, K_LONG, K_DAYS, K_DOMAIN, K_PREFIX, K_ENABLED, K_PATH };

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
	{"store", "enabled", K_ENABLED, 0, 0, offsetof(fleet_opts, store_enabled)},
	{"store", "path", K_PATH, 0, 0, offsetof(fleet_opts, store_path)},
	{"store", "signing_key", K_PATH, 0, 0, offsetof(fleet_opts, signing_key)},
	{"store", "retention_days", K_DAYS, 0, 36500, offsetof(fleet_opts, retention_days)},
	{"store", "export_dir", K_PATH, 0, 0, offsetof(fleet_opts, export_dir)},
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
		case K_ENABLED:
			fprintf(out, "%s\n", o->store_enabled < 0 ? "auto" :
					     o->store_enabled ? "true" : "false");
			break;
		case K_PATH:
			if (k->off == offsetof(fleet_opts, store_path)) {
				char p[600];
				const char *s = fleet_store_path(o, p, sizeof p);
				fprintf(out, "%s\n", *s ? s : "none");
			} else {
				const char *v = base + k->off;
				fprintf(out, "%s\n", *v ? v : k->off == offsetof(fleet_opts, export_dir)
					? "the store's directory" : "none");
			}
			break;
		case K_DAYS: fprintf(out, "%ld\n", *(const long *)(base + k->off)); break;
		}
	}
}

const char *fleet_store_path(const fleet_opts *o, char *buf, size_t len)
{
	const char *sd = getenv("STATE_DIRECTORY");
	struct stat st;
	char dir[512];
	int have_dir;

	buf[0] = 0;
	if (o->store_enabled == 0)
		return buf;
	if (o->store_path[0]) {
		snprintf(buf, len, "%s", o->store_path);
		return buf;
	}
	/* systemd's StateDirectory= (the first of a list), else the FHS place */
	if (sd && *sd)
		snprintf(dir, sizeof dir, "%.*s", (int)strcspn(sd, ":"), sd);
	else
		snprintf(dir, sizeof dir, "/var/lib/havfleet");
	have_dir = stat(dir, &st) == 0 && S_ISDIR(st.st_mode);
	if (o->store_enabled == 1 || have_dir)
		snprintf(buf, len, "%s/records.db", dir);
	return buf;
}

int fleet_opts_default(fleet_opts *o, char *err, size_t errlen)
{
	memset(o, 0, sizeof *o);
	hav_fleet_config_default(&o->fleet);
	o->dds_domain = -1;
	o->store_enabled = -1;
	snprintf(o->prefix, sizeof o->prefix, "%s", HAV_TOPIC_PREFIX_DEFAULT);
	return hav_client_topic_prefix_env(o->prefix, err, errlen) < 0 ? -EINVAL : 0;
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
		case K_DAYS:
			return hav_cli_long(value, name, (long)k->lo, (long)k->hi,
					    (long *)(base + k->off), err, errlen) < 0 ? -1 : 0;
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
		case K_ENABLED:
			if (!strcmp(value, "auto"))
				o->store_enabled = -1;
			else if (!strcmp(value, "true") || !strcmp(value, "yes"))
				o->store_enabled = 1;
			else if (!strcmp(value, "false") || !strcmp(value, "no"))
				o->store_enabled = 0;
			else {
				snprintf(err, errlen, "enabled: \"%.40s\" is not auto, true or false",
					 value);
				return -1;
			}
			return 0;
		case K_PATH:
			if (!*value || strlen(value) >= sizeof o->store_path || value[0] != '/') {
				snprintf(err, errlen, "%s: \"%.60s\" is not an absolute path of at "
					 "most %zu characters", name, value, sizeof o->store_path - 1);
				return -1;
			}
			snprintf(base + k->off, sizeof o->store_path, "%s", value);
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
