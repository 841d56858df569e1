// SPDX-License-Identifier: MIT
// havd configuration (see config.h).
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <ini.h>
#include <havtune/ids.h>

#include "config.h"
#include "ingest.h"
#include "log.h"

void hav_config_default(hav_config *c)
{
	const char *e;

	memset(c, 0, sizeof *c);
	snprintf(c->device_id, sizeof c->device_id, "sim-0");
	snprintf(c->state_dir, sizeof c->state_dir, "/var/lib/havd");
	snprintf(c->runtime_dir, sizeof c->runtime_dir, "/run/havd");
	if ((e = getenv("HAV_STATE_DIR")) && *e)
		snprintf(c->state_dir, sizeof c->state_dir, "%s", e);
	if ((e = getenv("HAV_RUNTIME_DIR")) && *e)
		snprintf(c->runtime_dir, sizeof c->runtime_dir, "%s", e);
	c->log_level = HAV_LOG_INFO;
	c->sim = HAV_SIM_AUTO;
	c->dds_domain = -1;
	snprintf(c->topic_prefix, sizeof c->topic_prefix, HAV_TOPIC_PREFIX_DEFAULT);
	if ((e = getenv("HAV_TOPIC_PREFIX")) && *e && hav_topic_prefix_valid(e))
		snprintf(c->topic_prefix, sizeof c->topic_prefix, "%s", e);
	c->rt_priority = 50;
	c->rt_period_ms = 1.0;
	c->rt_cpu = -1;
	c->lock_memory = 1;
	c->span_s = 0.1;
	c->max_producers = 16;
	c->socket_mode = 0660;
	c->flush_interval_s = 1.0;
	c->rollover_min = 0;
	c->sim_fs_hz = 10000.0;
	c->sim_amplitude = 40.0;
	c->sim_f_op_hz = 35.0;
	c->sim_twin = 1;
	snprintf(c->mode, sizeof c->mode, "adaptive");
	c->pressure_pa = 400.0;
	c->sim_perturb = 0.1;
	c->sim_seed = 1;
	c->detune = 0.0;
	c->save_interval_s = 5.0;
	c->status_interval_s = 1.0;
	c->test_hooks = 0;
}

static const char *const hav_mode_names[] = {"off", "passive", "adaptive", "manual"};

int hav_config_mode_parse(const char *mode)
{
	for (int i = 0; i < 4; i++)
		if (mode && !strcmp(mode, hav_mode_names[i]))
			return i;
	return -1;
}

const char *hav_config_mode_name(int mode)
{
	return mode >= 0 && mode < 4 ? hav_mode_names[mode] : "?";
}

int hav_config_mode_ok(const char *mode)
{
	return hav_config_mode_parse(mode) >= 0;
}

static int hav_num(const char *key, const char *v, double lo, double hi, double *out, char *err,
		   size_t errlen)
{
	char *end;
	double d;

	errno = 0;
	d = strtod(v, &end);
	if (!*v || *end || errno || !isfinite(d)) {
		snprintf(err, errlen, "%s: \"%s\" is not a number (expected %g to %g)", key, v, lo, hi);
		return -EINVAL;
	}
	if (d < lo || d > hi) {
		snprintf(err, errlen, "%s: %s is out of range (expected %g to %g)", key, v, lo, hi);
		return -EINVAL;
	}
	*out = d;
	return 0;
}

static int hav_int(const char *key, const char *v, long lo, long hi, int *out, char *err,
		   size_t errlen)
{
	char *end;
	long l;

	errno = 0;
	l = strtol(v, &end, 10);
	if (!*v || *end || errno) {
		snprintf(err, errlen, "%s: \"%s\" is not an integer (expected %ld to %ld)", key, v, lo,
			 hi);
		return -EINVAL;
	}
	if (l < lo || l > hi) {
		snprintf(err, errlen, "%s: %s is out of range (expected %ld to %ld)", key, v, lo, hi);
		return -EINVAL;
	}
	*out = (int)l;
	return 0;
}

static int hav_bool(const char *key, const char *v, int *out, char *err, size_t errlen)
{
	if (!strcmp(v, "true") || !strcmp(v, "yes") || !strcmp(v, "1") || !strcmp(v, "on"))
		*out = 1;
	else if (!strcmp(v, "false") || !strcmp(v, "no") || !strcmp(v, "0") || !strcmp(v, "off"))
		*out = 0;
	else {
		snprintf(err, errlen, "%s: \"%s\" is not a boolean (expected true or false)", key, v);
		return -EINVAL;
	}
	return 0;
}

static int hav_str(const char *key, const char *v, char *dst, size_t n, char *err, size_t errlen)
{
	if (!*v || strlen(v) >= n) {
		snprintf(err, errlen, "%s: \"%s\" must be 1..%zu characters", key, v, n - 1);
		return -EINVAL;
	}
	memcpy(dst, v, strlen(v) + 1);
	return 0;
}

#define KEY(s, k) (!strcmp(section, s) && !strcmp(key, k))

int hav_config_set(hav_config *c, const char *section, const char *key, const char *value,
		   char *err, size_t errlen)
{
	int i, rc;

	if (KEY("daemon", "device_id")) {
		if (!hav_device_id_valid(value)) {
			snprintf(err, errlen, "device_id: \"%s\" is not " HAV_DEVICE_ID_RULE,
				 value);
			return -EINVAL;
		}
		return hav_str(key, value, c->device_id, sizeof c->device_id, err, errlen);
	}
	if (KEY("daemon", "state_dir"))
		return hav_str(key, value, c->state_dir, sizeof c->state_dir, err, errlen);
	if (KEY("daemon", "runtime_dir"))
		return hav_str(key, value, c->runtime_dir, 100, err, errlen);
	if (KEY("daemon", "log_level")) {
		if ((i = hav_log_level_parse(value)) < 0) {
			snprintf(err, errlen, "log_level: \"%s\" is unknown (expected err, warning, "
					      "notice, info or debug)", value);
			return -EINVAL;
		}
		c->log_level = i;
		return 0;
	}
	if (KEY("daemon", "sim")) {
		if (!strcmp(value, "auto"))
			c->sim = HAV_SIM_AUTO;
		else if (!strcmp(value, "off"))
			c->sim = HAV_SIM_OFF;
		else if (!strcmp(value, "force"))
			c->sim = HAV_SIM_FORCE;
		else {
			snprintf(err, errlen, "sim: \"%s\" is unknown (expected auto, off or force)",
				 value);
			return -EINVAL;
		}
		return 0;
	}
	if (KEY("dds", "domain")) {
		if (!strcmp(value, "default")) {
			c->dds_domain = -1;
			return 0;
		}
		return hav_int(key, value, 0, 232, &c->dds_domain, err, errlen);
	}
	if (KEY("dds", "topic_prefix")) {
		if (!hav_topic_prefix_valid(value)) {
			snprintf(err, errlen, "topic_prefix: \"%s\" is not " HAV_TOPIC_PREFIX_RULE, value);
			return -EINVAL;
		}
		return hav_str(key, value, c->topic_prefix, sizeof c->topic_prefix, err, errlen);
	}
	if (KEY("rt", "priority"))
		return hav_int(key, value, 0, 99, &c->rt_priority, err, errlen);
	if (KEY("rt", "period_ms"))
		return hav_num(key, value, 0.2, 20.0, &c->rt_period_ms, err, errlen);
	if (KEY("rt", "cpu"))
		return hav_int(key, value, -1, 1023, &c->rt_cpu, err, errlen);
	if (KEY("rt", "lock_memory"))
		return hav_bool(key, value, &c->lock_memory, err, errlen);
	if (KEY("pipeline", "span_s"))
		return hav_num(key, value, 0.01, 1.0, &c->span_s, err, errlen);
	if (KEY("ingest", "max_producers")) {
		rc = hav_int(key, value, 1, 64, &i, err, errlen);
		if (!rc)
			c->max_producers = (unsigned)i;
		return rc;
	}
	if (KEY("ingest", "socket_mode")) {
		char *end;
		long m = strtol(value, &end, 8);
		if (!*value || *end || m < 0600 || m > 0777) {
			snprintf(err, errlen, "socket_mode: \"%s\" is not an octal mode 0600..0777",
				 value);
			return -EINVAL;
		}
		c->socket_mode = (unsigned)m;
		return 0;
	}
	if (KEY("dose", "flush_interval_s"))
		return hav_num(key, value, 0.05, 1.0, &c->flush_interval_s, err, errlen);
	if (KEY("dose", "rollover")) {
		int h, m, n = 0;
		if (sscanf(value, "%2d:%2d%n", &h, &m, &n) != 2 || value[n] || h < 0 || h > 23 ||
		    m < 0 || m > 59) {
			snprintf(err, errlen, "rollover: \"%s\" is not a local time HH:MM", value);
			return -EINVAL;
		}
		c->rollover_min = h * 60 + m;
		return 0;
	}
	if (KEY("sim", "fs_hz"))
		return hav_num(key, value, 1000.0, 50000.0, &c->sim_fs_hz, err, errlen);
	if (KEY("sim", "amplitude"))
		return hav_num(key, value, 0.0, 1000.0, &c->sim_amplitude, err, errlen);
	if (KEY("sim", "model")) {
		if (!strcmp(value, "twin") || !strcmp(value, "builtin")) {
			c->sim_twin = !strcmp(value, "twin");
			return 0;
		}
		snprintf(err, errlen, "model: \"%s\" is unknown (expected twin or builtin)", value);
		return -EINVAL;
	}
	if (KEY("sim", "scenario"))
		return hav_str(key, value, c->sim_scenario, sizeof c->sim_scenario, err, errlen);
	if (KEY("sim", "perturb"))
		return hav_num(key, value, 0.0, 0.5, &c->sim_perturb, err, errlen);
	if (KEY("sim", "seed")) {
		char *end;
		errno = 0;
		unsigned long long u = strtoull(value, &end, 10);
		if (!*value || *end || errno || *value == '-') {
			snprintf(err, errlen, "seed: \"%s\" is not an unsigned integer", value);
			return -EINVAL;
		}
		c->sim_seed = u;
		return 0;
	}
	if (KEY("absorber", "plant"))
		return hav_str(key, value, c->plant, sizeof c->plant, err, errlen);
	if (KEY("absorber", "detune")) {
		if (!strcmp(value, "auto")) {
			c->detune = 0.0;
			return 0;
		}
		int r = hav_num(key, value, 0.0, 1.1, &c->detune, err, errlen);
		if (r == 0 && c->detune != 0.0 && c->detune < 0.8) {
			snprintf(err, errlen, "%s: %s is neither auto (0) nor in 0.8..1.1", key, value);
			return -EINVAL;
		}
		return r;
	}
	if (KEY("absorber", "save_interval_s"))
		return hav_num(key, value, 1.0, 3600.0, &c->save_interval_s, err, errlen);
	if (KEY("sim", "f_op_hz"))
		return hav_num(key, value, 5.0, 200.0, &c->sim_f_op_hz, err, errlen);
	if (KEY("absorber", "mode")) {
		if (!hav_config_mode_ok(value)) {
			snprintf(err, errlen, "mode: \"%s\" is unknown (expected off, passive, "
					      "adaptive or manual)", value);
			return -EINVAL;
		}
		return hav_str(key, value, c->mode, sizeof c->mode, err, errlen);
	}
	if (KEY("absorber", "pressure_pa"))
		return hav_num(key, value, 0.0, 1.0e7, &c->pressure_pa, err, errlen);
	if (KEY("status", "interval_s"))
		return hav_num(key, value, 0.1, 10.0, &c->status_interval_s, err, errlen);
	if (KEY("test", "hooks"))
		return hav_bool(key, value, &c->test_hooks, err, errlen);
	snprintf(err, errlen, "%s: unknown key in section [%s]", key, section);
	return -EINVAL;
}

struct hav_ini_ctx {
	hav_config *c;
	FILE *f;
	int line;
	int failed;
	char msg[256];
};

static char *hav_ini_reader(char *str, int num, void *stream)
{
	struct hav_ini_ctx *x = stream;
	char *r = fgets(str, num, x->f);

	if (r)
		x->line++;
	return r;
}

static int hav_ini_handler(void *user, const char *section, const char *name, const char *value)
{
	struct hav_ini_ctx *x = user;

	if (x->failed)
		return 1;
	if (hav_config_set(x->c, section, name, value, x->msg, sizeof x->msg) < 0)
		x->failed = x->line;
	return 1;
}

int hav_config_load(hav_config *c, const char *path, char *err, size_t errlen)
{
	struct hav_ini_ctx x = {.c = c};
	hav_config work = *c;
	int rc;

	x.c = &work;
	x.f = fopen(path, "r");
	if (!x.f) {
		rc = -errno;
		snprintf(err, errlen, "%s: %s", path, strerror(errno));
		return rc;
	}
	rc = ini_parse_stream(hav_ini_reader, &x, hav_ini_handler, &x);
	fclose(x.f);
	if (x.failed) {
		snprintf(err, errlen, "%s:%d: %s", path, x.failed, x.msg);
		return -EINVAL;
	}
	if (rc != 0) {
		snprintf(err, errlen, "%s:%d: syntax: not a [section] or key = value line", path, rc);
		return -EINVAL;
	}
	*c = work;
	return 0;
}

void hav_config_apply_reloadable(hav_config *dst, const hav_config *src)
{
	dst->log_level = src->log_level;
	dst->flush_interval_s = src->flush_interval_s;
	dst->rollover_min = src->rollover_min;
	dst->sim_amplitude = src->sim_amplitude;
	dst->sim_f_op_hz = src->sim_f_op_hz;
	dst->status_interval_s = src->status_interval_s;
	dst->save_interval_s = src->save_interval_s;
}
