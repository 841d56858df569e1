// SPDX-License-Identifier: MIT
// havvalve configuration: one key table drives the defaults, the environment and the INI file.
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>


#include "cli.h"
#include "clientcfg.h"
#include "havvalve.h"
#include "inifile.h"

int valve_log_level = VALVE_INFO;

void valve_log_write(int level, const char *fmt, ...)
{
	char line[1024];
	va_list ap;

	va_start(ap, fmt);
	vsnprintf(line, sizeof line, fmt, ap);
	va_end(ap);
	fprintf(stderr, "<%d>havvalve: %s\n", level, line);
}

enum valve_type { V_STRING, V_NUMBER, V_LONG, V_CHOICE, V_BOOL };

typedef struct valve_choice {
	const char *name;
	int value;
} valve_choice;

typedef struct valve_key {
	const char *section, *name;
	enum valve_type type;
	size_t off, size;
	double lo, hi;       /**< V_NUMBER, V_LONG range; V_STRING: most characters */
	const char *def;     /**< the default, as text */
	const char *env;     /**< environment variable that overrides the default */
	const valve_choice *choices;
} valve_key;

#define VF(f) offsetof(valve_config, f), sizeof(((valve_config *)0)->f)

static const valve_choice valve_safes[] = {{"stiff", VALVE_SAFE_STIFF},
					   {"vent", VALVE_SAFE_VENT}, {NULL, 0}};
static const valve_choice valve_backends[] = {{"iio", VALVE_IIO}, {"pwm", VALVE_PWM},
					      {NULL, 0}};
static const valve_choice valve_maps[] = {{"linear", 0}, {"table", 1}, {NULL, 0}};
static const valve_choice valve_levels[] = {
	{"err", VALVE_ERR}, {"warning", VALVE_WARN}, {"notice", VALVE_NOTICE},
	{"info", VALVE_INFO}, {"debug", VALVE_DEBUG}, {NULL, 0}};

/* man/havvalve.8 and systemd/havvalve.conf list these keys in this order. */
static const valve_key valve_keys[] = {
	{"valve", "device_id", V_STRING, VF(device_id), 1, HAV_DEVICE_ID_MAX, "sim-0", NULL, NULL},
	{"valve", "timeout_s", V_NUMBER, VF(timeout_s), 0.1, 600, "3", NULL, NULL},
	{"valve", "check_age", V_BOOL, VF(check_age), 0, 0, "true", NULL, NULL},
	{"valve", "safe_state", V_CHOICE, VF(safe), 0, 0, "stiff", NULL, valve_safes},
	{"valve", "safe_pressure_pa", V_NUMBER, VF(safe_pressure_pa), 0, 1e7, "40000", NULL, NULL},
	{"valve", "p_min_pa", V_NUMBER, VF(p_min_pa), 0, 1e7, "0", NULL, NULL},
	{"valve", "p_max_pa", V_NUMBER, VF(p_max_pa), 0, 1e7, "45000", NULL, NULL},
	{"valve", "log_level", V_CHOICE, VF(log_level), 0, 0, "info", NULL, valve_levels},
	{"dds", "domain", V_LONG, VF(dds_domain), -1, 232, "default", NULL, NULL},
	{"dds", "topic_prefix", V_STRING, VF(topic_prefix), 0, HAV_TOPIC_PREFIX_MAX,
	 HAV_TOPIC_PREFIX_DEFAULT, "HAV_TOPIC_PREFIX", NULL},
	{"output", "backend", V_CHOICE, VF(backend), 0, 0, "iio", NULL, valve_backends},
	{"output", "sysfs_root", V_STRING, VF(sysfs_root), 1, 255, "/", "HAV_SYSFS_ROOT", NULL},
	{"output", "iio_device", V_STRING, VF(iio_device), 1, 63, "iio:device0", NULL, NULL},
	{"output", "iio_channel", V_LONG, VF(iio_channel), 0, 255, "0", NULL, NULL},
	{"output", "raw_min", V_LONG, VF(raw_min), 0, 16777215, "0", NULL, NULL},
	{"output", "raw_max", V_LONG, VF(raw_max), 0, 16777215, "4095", NULL, NULL},
	{"output", "pwm_chip", V_LONG, VF(pwm_chip), 0, 1023, "0", NULL, NULL},
	{"output", "pwm_channel", V_LONG, VF(pwm_channel), 0, 1023, "0", NULL, NULL},
	{"output", "period_ns", V_LONG, VF(period_ns), 1000, 1000000000, "1000000", NULL, NULL},
	{"map", "kind", V_CHOICE, VF(map_table), 0, 0, "linear", NULL, valve_maps},
	{"map", "gain", V_NUMBER, VF(gain), -1e3, 1e3, "0.000222222222", NULL, NULL},
	{"map", "offset", V_NUMBER, VF(offset), -1e3, 1e3, "0", NULL, NULL},
	{"map", "output_min", V_NUMBER, VF(out_min), -1e3, 1e3, "0", NULL, NULL},
	{"map", "output_max", V_NUMBER, VF(out_max), -1e3, 1e3, "10", NULL, NULL},
	{"map", "table", V_STRING, VF(table), 0, 1023, "", NULL, NULL},
	{"map", "vent_output", V_NUMBER, VF(vent_output), -1e3, 1e3, "0", NULL, NULL},
};
#define VALVE_NKEYS (sizeof valve_keys / sizeof valve_keys[0])

static const char *valve_choice_list(const valve_choice *ch, char *buf, size_t n)
{
	size_t used = 0;

	buf[0] = '\0';
	for (const valve_choice *c = ch; c->name && used < n; c++)
		used += (size_t)snprintf(buf + used, n - used, "%s%s", c == ch ? "" : ", ", c->name);
	return buf;
}

static int valve_key_set(valve_config *c, const valve_key *k, const char *v, char *err,
			 size_t errlen)
{
	char *field = (char *)c + k->off, why[400], list[128], q[80];
	double d;
	long l;

	/* the value as a message quotes it: a newline in a file's value or an option must not
	 * forge a line of the journal */
	(void)hav_device_id_escape(q, sizeof q, v, SIZE_MAX); /* a cut one ends in "..." */
	switch (k->type) {
	case V_STRING:
		if (strlen(v) < (size_t)k->lo || strlen(v) > (size_t)k->hi) {
			snprintf(err, errlen, "[%s] %s: \"%s\": expected %g..%g characters",
				 k->section, k->name, q, k->lo, k->hi);
			return -EINVAL;
		}
		snprintf(field, k->size, "%s", v);
		return 0;
	case V_NUMBER:
		if (hav_cli_double(v, k->name, k->lo, k->hi, &d, why, sizeof why) < 0)
			break;
		*(double *)(void *)field = d;
		return 0;
	case V_LONG:
		/* the one negative value, -1, is spelt "default" (hav_cli_long: non-negative) */
		if (k->lo < 0 && (!strcmp(v, "default") || !strcmp(v, "-1"))) {
			*(long *)(void *)field = -1;
			return 0;
		}
		if (hav_cli_long(v, k->name, k->lo < 0 ? 0 : (long)k->lo, (long)k->hi, &l, why,
				 sizeof why) < 0)
			break;
		*(long *)(void *)field = l;
		return 0;
	case V_CHOICE:
		for (const valve_choice *ch = k->choices; ch->name; ch++)
			if (!strcmp(v, ch->name)) {
				*(int *)(void *)field = ch->value;
				return 0;
			}
		snprintf(why, sizeof why, "%s: \"%s\" is unknown (expected %s)", k->name, q,
			 valve_choice_list(k->choices, list, sizeof list));
		break;
	case V_BOOL:
		if (!strcmp(v, "true") || !strcmp(v, "yes") || !strcmp(v, "1")) {
			*(int *)(void *)field = 1;
			return 0;
		}
		if (!strcmp(v, "false") || !strcmp(v, "no") || !strcmp(v, "0")) {
			*(int *)(void *)field = 0;
			return 0;
		}
		snprintf(why, sizeof why, "%s: \"%s\" is not a boolean (true or false)", k->name, q);
		break;
	}
	snprintf(err, errlen, "[%s] %s", k->section, why);
	return -EINVAL;
}

int valve_config_set(valve_config *c, const char *section, const char *key, const char *value,
		     char *err, size_t errlen)
{
	for (size_t i = 0; i < VALVE_NKEYS; i++)
		if (!strcmp(valve_keys[i].section, section) && !strcmp(valve_keys[i].name, key))
			return valve_key_set(c, &valve_keys[i], value, err, errlen);
	snprintf(err, errlen, "[%s] %s: unknown key (havvalve(8) lists them)", section, key);
	return -ENOENT;
}

int valve_config_defaults(valve_config *c, char *err, size_t errlen)
{
	hav_client_config cc;
	const char *e;

	memset(c, 0, sizeof *c);
	for (size_t i = 0; i < VALVE_NKEYS; i++) {
		const valve_key *k = &valve_keys[i];
		if (valve_key_set(c, k, k->def, err, errlen) < 0)
			return -EINVAL; /* a bad default is a bug: tests/integ/havvalve.sh runs them */
		if (k->env && (e = getenv(k->env)) && *e &&
		    valve_key_set(c, k, e, err, errlen) < 0) {
			char why[300];
			snprintf(why, sizeof why, "$%s: %s", k->env, err);
			snprintf(err, errlen, "%s", why);
			return -EINVAL;
		}
	}
	/* the daemon's DDS settings ($HAV_CONFIG), so that a shared config file agrees */
	if (hav_client_config_load(&cc, err, errlen) < 0)
		return -EINVAL;
	c->dds_domain = cc.dds_domain;
	snprintf(c->topic_prefix, sizeof c->topic_prefix, "%s", cc.topic_prefix);
	return 0;
}

static int valve_ini_key(void *user, const char *section, const char *name, const char *value,
			 int line, char *err, size_t errlen)
{
	(void)line; /* hav_ini_parse_file puts "PATH:LINE: " before err */
	return valve_config_set(user, section, name, value, err, errlen) < 0 ? -1 : 0;
}

int valve_config_file(valve_config *c, const char *path, char *err, size_t errlen)
{
	return hav_ini_parse_file(path, valve_ini_key, c, err, errlen) < 0 ? -EINVAL : 0;
}

/* The first 20 bytes of a table's text at a bad point, escaped. */
static const char *valve_quote20(const char *s, char *buf, size_t n)
{
	(void)hav_device_id_escape(buf, n, s, 20); /* 20 bytes fit in 84 */
	return buf;
}

/* "P:OUT, P:OUT, ..." (commas or blanks between the points). */
static int valve_table_parse(const char *s, double *p, double *out, int *n, char *err,
			     size_t errlen)
{
	const char *q = s;
	char *end, e[84];

	*n = 0;
	for (;;) {
		while (*q == ' ' || *q == '\t' || *q == ',')
			q++;
		if (!*q)
			return 0;
		if (*n == HAV_VALVEMAP_MAX_POINTS) {
			snprintf(err, errlen, "table: more than %d points", HAV_VALVEMAP_MAX_POINTS);
			return -EINVAL;
		}
		errno = 0;
		p[*n] = strtod(q, &end);
		if (end == q || *end != ':' || errno) {
			snprintf(err, errlen, "table: point %d: \"%s\" is not PA:OUTPUT", *n + 1,
				 valve_quote20(q, e, sizeof e));
			return -EINVAL;
		}
		q = end + 1;
		out[*n] = strtod(q, &end);
		if (end == q || errno || (*end && *end != ',' && *end != ' ' && *end != '\t')) {
			snprintf(err, errlen, "table: point %d: \"%s\" is not a number", *n + 1,
				 valve_quote20(q, e, sizeof e));
			return -EINVAL;
		}
		q = end;
		(*n)++;
	}
}

static int valve_has_control(const char *s)
{
	for (; *s; s++)
		if ((unsigned char)*s < 0x20 || *s == 0x7f)
			return 1;
	return 0;
}

int valve_config_finish(valve_config *c, const char *where, char *err, size_t errlen)
{
	char why[300], q[120];
	int rc;

	snprintf(c->where, sizeof c->where, "%s", where);
	/* every value quoted escaped: --device-id and the file are another's text */
	if (!hav_device_id_valid(c->device_id)) {
		(void)hav_device_id_escape(q, sizeof q, c->device_id, SIZE_MAX);
		snprintf(why, sizeof why, "[valve] device_id: \"%s\" is not " HAV_DEVICE_ID_RULE, q);
		goto bad;
	}
	if (!hav_topic_prefix_valid(c->topic_prefix)) {
		(void)hav_device_id_escape(q, sizeof q, c->topic_prefix, SIZE_MAX);
		snprintf(why, sizeof why, "[dds] topic_prefix: \"%s\" is not " HAV_TOPIC_PREFIX_RULE,
			 q);
		goto bad;
	}
	/* the paths made of these are quoted in every output error: no control byte in them */
	if (valve_has_control(c->sysfs_root) || valve_has_control(c->iio_device)) {
		int root = valve_has_control(c->sysfs_root);
		(void)hav_device_id_escape(q, sizeof q, root ? c->sysfs_root : c->iio_device,
					   SIZE_MAX);
		snprintf(why, sizeof why, "[output] %s: \"%s\" holds a control character",
			 root ? "sysfs_root" : "iio_device", q);
		goto bad;
	}
	if (c->p_min_pa >= c->p_max_pa) {
		snprintf(why, sizeof why, "[valve] p_min_pa %g is not below p_max_pa %g", c->p_min_pa,
			 c->p_max_pa);
		goto bad;
	}
	if (c->safe == VALVE_SAFE_STIFF &&
	    (c->safe_pressure_pa < c->p_min_pa || c->safe_pressure_pa > c->p_max_pa)) {
		snprintf(why, sizeof why, "[valve] safe_pressure_pa %g is outside p_min_pa..p_max_pa "
			 "(%g..%g)", c->safe_pressure_pa, c->p_min_pa, c->p_max_pa);
		goto bad;
	}
	if (c->raw_min >= c->raw_max) {
		snprintf(why, sizeof why, "[output] raw_min %ld is not below raw_max %ld", c->raw_min,
			 c->raw_max);
		goto bad;
	}
	if (c->backend == VALVE_PWM && (c->out_min < 0.0 || c->out_max > 1.0)) {
		snprintf(why, sizeof why, "[map] output_min..output_max %g..%g: a PWM output is a "
			 "duty fraction within 0..1", c->out_min, c->out_max);
		goto bad;
	}
	if (!(c->out_min < c->out_max)) {
		snprintf(why, sizeof why, "[map] output_min %g is not below output_max %g",
			 c->out_min, c->out_max);
		goto bad;
	}
	if (c->vent_output < c->out_min || c->vent_output > c->out_max) {
		snprintf(why, sizeof why, "[map] vent_output %g is outside output_min..output_max "
			 "(%g..%g)", c->vent_output, c->out_min, c->out_max);
		goto bad;
	}
	if (!c->map_table && c->table[strspn(c->table, " \t,")]) {
		/* a table written and kind left linear ran the default line, not the table */
		snprintf(why, sizeof why, "[map] table: given with kind = linear (set kind = table "
			 "to use it, or empty it)");
		goto bad;
	}
	if (c->map_table) {
		double p[HAV_VALVEMAP_MAX_POINTS], out[HAV_VALVEMAP_MAX_POINTS];
		int n;
		char w2[200];
		if (valve_table_parse(c->table, p, out, &n, w2, sizeof w2) < 0 ||
		    (rc = hav_valvemap_table(&c->map, c->p_min_pa, c->p_max_pa, p, out, n, c->out_min,
					     c->out_max, w2, sizeof w2)) < 0) {
			snprintf(why, sizeof why, "[map] %s", w2);
			goto bad;
		}
	} else {
		char w2[200];
		if ((rc = hav_valvemap_linear(&c->map, c->p_min_pa, c->p_max_pa, c->gain, c->offset,
					      c->out_min, c->out_max, w2, sizeof w2)) < 0) {
			snprintf(why, sizeof why, "[map] %s", w2);
			goto bad;
		}
	}
	/* the stiff state must be its pressure's output: one the output limits cut is not it */
	if (c->safe == VALVE_SAFE_STIFF && hav_valvemap_cuts(&c->map, c->safe_pressure_pa)) {
		snprintf(why, sizeof why, "[valve] safe_pressure_pa %g Pa is %g on the map, beyond "
			 "[map] output_min..output_max %g..%g: the stiff state would get %g, another "
			 "pressure", c->safe_pressure_pa,
			 hav_valvemap_unclamped(&c->map, c->safe_pressure_pa), c->out_min, c->out_max,
			 hav_valvemap_output(&c->map, c->safe_pressure_pa));
		goto bad;
	}
	/* nor may a table's end hold it: the stiff state would get the end point's output */
	if (c->safe == VALVE_SAFE_STIFF && hav_valvemap_holds(&c->map, c->safe_pressure_pa)) {
		snprintf(why, sizeof why, "[valve] safe_pressure_pa %g Pa lies beyond [map] table's "
			 "points %g..%g Pa: the stiff state would get the output of %g Pa, another "
			 "pressure", c->safe_pressure_pa, c->map.p[0], c->map.p[c->map.n - 1],
			 c->safe_pressure_pa < c->map.p[0] ? c->map.p[0] : c->map.p[c->map.n - 1]);
		goto bad;
	}
	return 0;
bad:
	snprintf(err, errlen, "%s: %s", where, why);
	return -EINVAL;
}
