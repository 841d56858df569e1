// SPDX-License-Identifier: MIT
// havacq configuration: one key table drives the INI file, the command line and the checks.
#include <errno.h>
#include <getopt.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <havtune/ids.h>

#include "cli.h"
#include "havacq.h"
#include "inifile.h"

enum acq_key_type { ACQ_K_STR, ACQ_K_NUM, ACQ_K_BOOL, ACQ_K_CHOICE };

typedef struct acq_key {
	const char *section, *name;
	const char *opt;            /**< long option, or NULL: the file only */
	enum acq_key_type type;
	size_t off, size;
	double lo, hi;              /**< ACQ_K_NUM: accepted range */
	const char *const *choices; /**< ACQ_K_CHOICE: names, index = value, NULL-terminated */
	/** extra rule; 0 or -EINVAL with the reason (without the key) in why */
	int (*check)(acq_config *c, const char *v, char *why, size_t whylen);
	const char *def, *arg, *doc;
} acq_key;

static const char *const acq_backends[] = {"alsa", "iio", NULL};
static const char *const acq_formats[] = {"auto", "S16_LE", "S24_LE", "S24_3LE", "S32_LE",
					  "FLOAT_LE", NULL};

const char *acq_slot_name(int slot)
{
	if (slot == HAV_CH_PRESSURE)
		return "pressure";
	return slot >= 0 && slot < HAV_CH_COUNT ? hav_channel_name(slot) : "-";
}

/* ---- per-key rules ---- */

static const char acq_keys_id_default[] = "";

/* "" only as the built-in default: acq_config_finish asks for an id */
static int acq_check_id(acq_config *c, const char *v, char *why, size_t whylen)
{
	(void)c;
	if (hav_device_id_valid(v) || v == acq_keys_id_default)
		return 0;
	snprintf(why, whylen, "\"%s\" is not " HAV_DEVICE_ID_RULE, v);
	return -EINVAL;
}

static int acq_check_operator(acq_config *c, const char *v, char *why, size_t whylen)
{
	(void)c;
	if (!*v || hav_operator_id_valid(v))
		return 0;
	snprintf(why, whylen, "\"%s\" is not " HAV_OPERATOR_ID_RULE, v);
	return -EINVAL;
}

static int acq_check_rate(acq_config *c, const char *v, char *why, size_t whylen)
{
	double r = strtod(v, NULL);

	(void)c;
	if (r == 0.0 || (r >= HAV_SHM_FS_MIN && r <= HAV_SHM_FS_MAX))
		return 0;
	snprintf(why, whylen, "%s Hz is out of range (expected 0: the device's, or %g to %g)", v,
		 HAV_SHM_FS_MIN, HAV_SHM_FS_MAX);
	return -EINVAL;
}

static int acq_check_channels(acq_config *c, const char *v, char *why, size_t whylen)
{
	int n;

	if (!*v) {
		c->nmap = 0;
		return 0;
	}
	n = hav_channel_map_parse_p(v, c->map, ACQ_CH_MAX, 1, why, whylen);
	if (n < 0) {
		/* the parser names "--channels"; the caller names the key or option itself */
		if (!strncmp(why, "--channels: ", 12))
			memmove(why, why + 12, strlen(why + 12) + 1);
		return n;
	}
	c->nmap = n;
	return 0;
}

/* "a,b,c" of positive numbers into out[], count in *n. */
static int acq_parse_list(const char *v, double lo, double hi, double *out, int *n, char *why,
			  size_t whylen)
{
	char buf[256], *save = NULL, *tok;
	int k = 0;

	*n = 0;
	if (!*v)
		return 0;
	snprintf(buf, sizeof buf, "%s", v);
	for (tok = strtok_r(buf, ",", &save); tok; tok = strtok_r(NULL, ",", &save)) {
		while (*tok == ' ')
			tok++;
		if (k >= ACQ_CH_MAX) {
			snprintf(why, whylen, "more than %d values", ACQ_CH_MAX);
			return -EINVAL;
		}
		if (hav_cli_double(tok, "value", lo, hi, &out[k], why, whylen) < 0)
			return -EINVAL;
		k++;
	}
	*n = k;
	return 0;
}

/* V per m/s^2: what the ABI's sensitivity_mv takes (HAV_SHM_SENSITIVITY_MIN..MAX mV), so
 * that every accepted value reaches havd */
static int acq_check_sensitivity(acq_config *c, const char *v, char *why, size_t whylen)
{
	return acq_parse_list(v, 1e-6, 100.0, c->sens, &c->nsens, why, whylen);
}

static int acq_check_model(acq_config *c, const char *v, char *why, size_t whylen)
{
	char esc[HAV_DEVICE_ID_ESCAPED_SIZE];

	(void)c;
	if (!*v || hav_model_valid(v, HAV_SHM_SENSOR_MODEL_MAX - 1))
		return 0;
	/* a length, not an error: the message stays one line of printable ASCII */
	(void)hav_device_id_escape(esc, sizeof esc, v, SIZE_MAX);
	snprintf(why, whylen, "\"%s\" is not 1 to %d " HAV_MODEL_RULE, esc,
		 HAV_SHM_SENSOR_MODEL_MAX - 1);
	return -EINVAL;
}

static int acq_check_mounting(acq_config *c, const char *v, char *why, size_t whylen)
{
	int m = hav_shm_mounting_from_name(v);
	char list[120] = "";

	if (m >= 0) {
		c->mounting = (uint32_t)m;
		return 0;
	}
	for (uint32_t i = 0; i < HAV_SHM_MOUNTINGS; i++)
		snprintf(list + strlen(list), sizeof list - strlen(list), "%s%s", i ? ", " : "",
			 hav_shm_mounting_name(i));
	snprintf(why, whylen, "\"%s\" is unknown (expected %s)", v, list);
	return -EINVAL;
}

static int acq_check_factor(acq_config *c, const char *v, char *why, size_t whylen)
{
	return acq_parse_list(v, 0.1, 10.0, c->calib, &c->ncalib, why, whylen);
}

static int acq_check_axis(acq_config *c, const char *v, char *why, size_t whylen)
{
	int s = hav_channel_from_name(v);

	if (s < 0) {
		snprintf(why, whylen, "\"%s\" is not an axis (expected x, y, z, body_x, body_y or "
			 "body_z)", v);
		return -EINVAL;
	}
	c->axis_slot = s;
	return 0;
}

/* ---- the key table ---- */

#define ACQ_F(f) offsetof(acq_config, f), sizeof(((acq_config *)0)->f)

static const acq_key acq_keys[] = {
	{"device", "id", "device-id", ACQ_K_STR, ACQ_F(device_id), .check = acq_check_id,
	 .def = acq_keys_id_default, .arg = "ID", .doc = "device id of the stream: havd's dose and DDS key"},
	{"device", "backend", "backend", ACQ_K_CHOICE, ACQ_F(backend), .choices = acq_backends,
	 .def = "alsa", .arg = "alsa|iio", .doc = "ALSA capture or a Linux IIO buffer"},
	{"device", "rate", "rate", ACQ_K_NUM, ACQ_F(rate_hz), 0, HAV_SHM_FS_MAX,
	 .check = acq_check_rate, .def = "0", .arg = "HZ",
	 .doc = "sample rate, Hz; 0: ALSA 48000, IIO the device's sampling_frequency"},
	{"device", "channels", "channels", ACQ_K_STR, ACQ_F(channels), .check = acq_check_channels,
	 .def = "", .arg = "LIST",
	 .doc = "the capture's channels in order, e.g. x,y,z or z,-,body_z (and pressure)"},
	{"device", "range", "range", ACQ_K_NUM, ACQ_F(range), 0, HAV_SHM_RANGE_MAX, .def = "0",
	 .arg = "A", .doc = "sensor full scale declared to havd, m/s^2; 0: from the scales"},
	{"device", "socket", "socket", ACQ_K_STR, ACQ_F(socket), .def = "", .arg = "PATH",
	 .doc = "havd's producer socket; empty: its runtime directory's"},
	{"device", "operator", "operator", ACQ_K_STR, ACQ_F(operator_id),
	 .check = acq_check_operator, .def = "", .arg = "ID",
	 .doc = "operator of the tool (a badge reader's id): havd counts the exposure to them"},
	{"device", "state_dir", "state-dir", ACQ_K_STR, ACQ_F(state_dir), .def = "", .arg = "DIR",
	 .doc = "where calibration checks are recorded; empty: $HAV_STATE_DIR or /var/lib/havacq"},
	{"device", "retry_max_s", NULL, ACQ_K_NUM, ACQ_F(retry_max_s), 0.1, 300, .def = "5",
	 .doc = "longest wait between reattach attempts, s (the wait doubles from 0.1 s)"},
	{"device", "report_interval_s", NULL, ACQ_K_NUM, ACQ_F(report_interval_s), 0, 86400,
	 .def = "60", .doc = "one statistics line per interval, s; 0: none"},
	{"alsa", "pcm", "pcm", ACQ_K_STR, ACQ_F(pcm), .def = "default", .arg = "NAME",
	 .doc = "ALSA capture PCM, e.g. hw:CARD=Dac,DEV=0"},
	{"alsa", "format", NULL, ACQ_K_CHOICE, ACQ_F(format), .choices = acq_formats,
	 .def = "auto", .doc = "sample format; auto: the first of S32_LE, S24_LE, S24_3LE, S16_LE, "
	 "FLOAT_LE the device takes"},
	{"alsa", "period_ms", NULL, ACQ_K_NUM, ACQ_F(period_ms), 1, 100, .def = "10",
	 .doc = "frames per read, ms"},
	{"alsa", "buffer_ms", NULL, ACQ_K_NUM, ACQ_F(buffer_ms), 10, 2000, .def = "500",
	 .doc = "the device's buffer, ms: how long a stall may last before an xrun"},
	{"alsa", "scale", "scale", ACQ_K_NUM, ACQ_F(scale), 0, HAV_SHM_RANGE_MAX, .def = "0",
	 .arg = "S", .doc = "m/s^2 at digital full scale, every channel; 0: full_scale_v / "
	 "sensitivity"},
	{"alsa", "full_scale_v", NULL, ACQ_K_NUM, ACQ_F(full_scale_v), 0, 1000, .def = "0",
	 .doc = "the interface's input at digital full scale, V peak"},
	{"alsa", "sensitivity", NULL, ACQ_K_STR, ACQ_F(sensitivity), .check = acq_check_sensitivity,
	 .def = "", .doc = "sensor sensitivity per capture channel, V per m/s^2 (one value: all)"},
	{"alsa", "pressure_scale", NULL, ACQ_K_NUM, ACQ_F(pressure_scale), 0, 1e8, .def = "0",
	 .doc = "Pa at digital full scale of the pressure channel"},
	{"iio", "device", "iio", ACQ_K_STR, ACQ_F(iio), .def = "", .arg = "NAME|N",
	 .doc = "IIO device: its name (e.g. adxl355), N or iio:deviceN"},
	{"iio", "trigger", NULL, ACQ_K_STR, ACQ_F(trigger), .def = "",
	 .doc = "trigger written to trigger/current_trigger; empty: as it is"},
	{"iio", "timestamp", NULL, ACQ_K_BOOL, ACQ_F(timestamp), .def = "true",
	 .doc = "enable the timestamp channel (when the device has one) and time by it"},
	{"iio", "buffer_s", NULL, ACQ_K_NUM, ACQ_F(iio_buffer_s), 0.01, 10, .def = "0.5",
	 .doc = "the kernel buffer (buffer/length), s of scans"},
	{"sensor", "model", "sensor-model", ACQ_K_STR, ACQ_F(sensor_model), .check = acq_check_model,
	 .def = "", .arg = "MODEL", .doc = "the handle sensor's model, for havd's exposure records"},
	{"sensor", "mounting", "mounting", ACQ_K_STR, ACQ_F(mounting_name),
	 .check = acq_check_mounting, .def = "unknown", .arg = "HOW",
	 .doc = "how the handle sensor is fixed: unknown, adaptor, clamp, stud, adhesive, magnet"},
	{"calibration", "factor", NULL, ACQ_K_STR, ACQ_F(factor), .check = acq_check_factor,
	 .def = "", .doc = "calibration factor per capture channel, 0.1 to 10 (one value: all)"},
	{"calibration", "axis", "axis", ACQ_K_STR, ACQ_F(axis), .check = acq_check_axis,
	 .def = "z", .arg = "AXIS", .doc = "axis the reference exciter is on"},
	{"calibration", "ref_hz", "ref-hz", ACQ_K_NUM, ACQ_F(ref_hz), 1, 20000, .def = "159.2",
	 .arg = "F", .doc = "the exciter's frequency, Hz"},
	{"calibration", "ref_level", "ref-level", ACQ_K_NUM, ACQ_F(ref_level), 0.01, 10000,
	 .def = "10", .arg = "A", .doc = "the exciter's level, m/s^2 r.m.s."},
	{"calibration", "seconds", "seconds", ACQ_K_NUM, ACQ_F(seconds), 0.5, 600, .def = "5",
	 .arg = "S", .doc = "measuring time of a check, s"},
	{"calibration", "tolerance_pct", "tolerance", ACQ_K_NUM, ACQ_F(tolerance_pct), 0.1, 100,
	 .def = "5", .arg = "PCT", .doc = "largest level deviation that passes, %"},
	{"calibration", "freq_tolerance_pct", NULL, ACQ_K_NUM, ACQ_F(freq_tolerance_pct), 0.1, 50,
	 .def = "1", .doc = "largest frequency deviation that passes, %"},
};

#define ACQ_NKEYS (sizeof acq_keys / sizeof acq_keys[0])

/* Set one key from its text; the reason (without the key's name) in why. */
static int acq_key_set(acq_config *c, const acq_key *k, const char *v, char *why, size_t whylen)
{
	char *field = (char *)c + k->off;

	switch (k->type) {
	case ACQ_K_STR:
		if (strlen(v) >= k->size) {
			snprintf(why, whylen, "\"%.40s...\" is too long (at most %zu characters)", v,
				 k->size - 1);
			return -EINVAL;
		}
		break;
	case ACQ_K_NUM: {
		double d;
		if (hav_cli_double(v, "value", k->lo, k->hi, &d, why, whylen) < 0) {
			if (!strncmp(why, "value: ", 7))
				memmove(why, why + 7, strlen(why + 7) + 1);
			return -EINVAL;
		}
		if (k->check && k->check(c, v, why, whylen) < 0)
			return -EINVAL;
		memcpy(field, &d, sizeof d);
		return 0;
	}
	case ACQ_K_BOOL: {
		int b;
		if (!strcmp(v, "true") || !strcmp(v, "yes") || !strcmp(v, "1"))
			b = 1;
		else if (!strcmp(v, "false") || !strcmp(v, "no") || !strcmp(v, "0"))
			b = 0;
		else {
			snprintf(why, whylen, "\"%s\" is not a boolean (expected true or false)", v);
			return -EINVAL;
		}
		memcpy(field, &b, sizeof b);
		return 0;
	}
	case ACQ_K_CHOICE:
		for (int i = 0; k->choices[i]; i++)
			if (!strcmp(v, k->choices[i])) {
				memcpy(field, &i, sizeof i);
				return 0;
			}
		{
			char list[160] = "";
			for (int i = 0; k->choices[i]; i++)
				snprintf(list + strlen(list), sizeof list - strlen(list), "%s%s",
					 i ? ", " : "", k->choices[i]);
			snprintf(why, whylen, "\"%s\" is unknown (expected %s)", v, list);
		}
		return -EINVAL;
	}
	if (k->check && k->check(c, v, why, whylen) < 0)
		return -EINVAL;
	memcpy(field, v, strlen(v) + 1);
	return 0;
}

/* ---- the INI file ---- */

/* One key of the file: "[SECTION] KEY: problem" for hav_ini_parse_file to prefix with
 * "PATH:LINE: " */
static int acq_ini_key(void *user, const char *section, const char *name, const char *value,
		       int line, char *err, size_t errlen)
{
	char why[300];

	(void)line;
	for (size_t i = 0; i < ACQ_NKEYS; i++) {
		const acq_key *k = &acq_keys[i];
		if (strcmp(k->section, section) || strcmp(k->name, name))
			continue;
		if (acq_key_set(user, k, value, why, sizeof why) < 0) {
			snprintf(err, errlen, "[%s] %s: %s", section, name, why);
			return -1;
		}
		return 0;
	}
	snprintf(err, errlen, "[%s] %s: unknown key (see havacq.conf(5))", section, name);
	return -1;
}

static int acq_ini_load(acq_config *c, char *err, size_t errlen)
{
	return hav_ini_parse_file(c->config_path, acq_ini_key, c, err, errlen) < 0 ? -EINVAL : 0;
}

/* ---- the command line ---- */

enum { ACQ_OPT_CONFIG = 1, ACQ_OPT_CHECK, ACQ_OPT_JSON, ACQ_OPT_HELP, ACQ_OPT_KEY = 100 };

static void acq_options(struct option *o)
{
	size_t n = 0;

	o[n++] = (struct option){"config", required_argument, NULL, ACQ_OPT_CONFIG};
	o[n++] = (struct option){"check-calibration", no_argument, NULL, ACQ_OPT_CHECK};
	o[n++] = (struct option){"json", no_argument, NULL, ACQ_OPT_JSON};
	o[n++] = (struct option){"help", no_argument, NULL, ACQ_OPT_HELP};
	for (size_t i = 0; i < ACQ_NKEYS; i++)
		if (acq_keys[i].opt)
			o[n++] = (struct option){acq_keys[i].opt, required_argument, NULL,
						 ACQ_OPT_KEY + (int)i};
	o[n] = (struct option){NULL, 0, NULL, 0};
}

void acq_config_usage(FILE *f)
{
	fprintf(f, "usage: havacq [options]\n"
		   "       havacq --check-calibration [--axis AXIS] [--ref-hz F] [--ref-level A] "
		   "[--seconds S] [options]\n"
		   "Streams a real accelerometer (ALSA capture or a Linux IIO buffer) into havd.\n"
		   "Options override the configuration file's keys (havacq.conf(5)).\n"
		   "  --config FILE        INI configuration file\n"
		   "  --check-calibration  measure a reference exciter on --axis and exit (1: out "
		   "of tolerance)\n"
		   "  --json               print the results as one JSON line on stdout\n");
	for (size_t i = 0; i < ACQ_NKEYS; i++) {
		const acq_key *k = &acq_keys[i];
		char lhs[64];
		if (!k->opt)
			continue;
		snprintf(lhs, sizeof lhs, "--%s %s", k->opt, k->arg ? k->arg : "V");
		fprintf(f, "  %-20s %s ([%s] %s)\n", lhs, k->doc, k->section, k->name);
	}
	fprintf(f, "  --help               this text\n"
		   "Environment: HAV_CONFIG (havd's configuration: its runtime directory), "
		   "HAV_RUNTIME_DIR,\n"
		   "HAV_STATE_DIR, HAV_IIO_SYSFS (default /sys/bus/iio/devices), HAV_IIO_DEVDIR "
		   "(default /dev).\n");
}

static int acq_getopt(int argc, char **argv, const struct option *o)
{
	return getopt_long(argc, argv, "", o, NULL);
}

/* The option as the user wrote it, for messages ("--ratez"), quoted (hav_cli_quote) into q. */
static const char *acq_bad_option(int argc, char **argv, char *q, size_t n)
{
	return hav_cli_quote(optind - 1 < argc && optind >= 1 ? argv[optind - 1] : "?", q, n);
}

int acq_config_load(acq_config *c, int argc, char **argv, char *err, size_t errlen)
{
	struct option o[ACQ_NKEYS + 8];
	char why[300];
	int ch;

	memset(c, 0, sizeof *c);
	for (size_t i = 0; i < ACQ_NKEYS; i++)
		if (acq_key_set(c, &acq_keys[i], acq_keys[i].def, why, sizeof why) < 0) {
			snprintf(err, errlen, "built-in default of [%s] %s: %s", acq_keys[i].section,
				 acq_keys[i].name, why);
			return -EINVAL;
		}
	acq_options(o);
	opterr = 0;
	/* first pass: --help, --version and --config (the file applies before the options) */
	optind = 0;
	while ((ch = acq_getopt(argc, argv, o)) != -1) {
		if (ch == ACQ_OPT_HELP) {
			acq_config_usage(stdout);
			return 1;
		}
		if (ch == ACQ_OPT_CONFIG) {
			if (strlen(optarg) >= sizeof c->config_path) {
				snprintf(err, errlen, "--config: path too long");
				return -EINVAL;
			}
			snprintf(c->config_path, sizeof c->config_path, "%s", optarg);
		}
	}
	if (c->config_path[0] && acq_ini_load(c, err, errlen) < 0)
		return -EINVAL;
	optind = 0;
	while ((ch = acq_getopt(argc, argv, o)) != -1) {
		if (ch == '?' || ch == ':') {
			char q[160];
			snprintf(err, errlen, "%s: %s (see --help)", acq_bad_option(argc, argv, q, sizeof q),
				 optopt ? "needs a value" : "unknown option");
			return -EINVAL;
		}
		if (ch == ACQ_OPT_CHECK)
			c->check = 1;
		else if (ch == ACQ_OPT_JSON)
			c->json = 1;
		else if (ch >= ACQ_OPT_KEY) {
			const acq_key *k = &acq_keys[ch - ACQ_OPT_KEY];
			if (acq_key_set(c, k, optarg, why, sizeof why) < 0) {
				snprintf(err, errlen, "--%s: %s", k->opt, why);
				return -EINVAL;
			}
		}
	}
	if (optind < argc) {
		char q[160];
		snprintf(err, errlen, "%s: unexpected argument (havacq takes options only)",
			 hav_cli_quote(argv[optind], q, sizeof q));
		return -EINVAL;
	}
	return 0;
}

int acq_config_key(size_t i, const char **section, const char **name, const char **opt,
		   const char **def)
{
	if (i >= ACQ_NKEYS)
		return -1;
	*section = acq_keys[i].section;
	*name = acq_keys[i].name;
	*opt = acq_keys[i].opt;
	*def = acq_keys[i].def;
	return 0;
}

double acq_config_factor(const acq_config *c, int ch)
{
	if (c->ncalib == 1)
		return c->calib[0];
	return ch >= 0 && ch < c->ncalib ? c->calib[ch] : 1.0;
}

void acq_config_instrument(const acq_config *c, const int *map, int nch,
			   hav_producer_instrument *ins)
{
	memset(ins, 0, sizeof *ins);
	ins->sensor_model = c->sensor_model;
	ins->mounting = c->mounting;
	/* only a sensitivity the measurement used (--scale wins over it: acq_alsa_gain) */
	if (c->backend != ACQ_BACKEND_ALSA || c->nsens == 0 || c->scale > 0)
		return;
	for (int ch = 0; ch < nch; ch++)
		if (map[ch] >= HAV_CH_X && map[ch] <= HAV_CH_Z &&
		    (c->nsens == 1 || ch < c->nsens))
			ins->sensitivity_mv[map[ch]] = 1e3 * c->sens[c->nsens == 1 ? 0 : ch];
}

int acq_config_finish(acq_config *c, char *err, size_t errlen)
{
	const char *e;

	if (!c->device_id[0]) {
		snprintf(err, errlen, "no device id (--device-id ID or [device] id)");
		return -EINVAL;
	}
	if (!c->state_dir[0])
		snprintf(c->state_dir, sizeof c->state_dir, "%s",
			 (e = getenv("HAV_STATE_DIR")) && *e ? e : "/var/lib/havacq");
	if (c->backend == ACQ_BACKEND_ALSA) {
		if (c->scale == 0.0 && (c->full_scale_v == 0.0 || c->nsens == 0)) {
			snprintf(err, errlen, "alsa: no scale (give --scale, m/s^2 at digital full "
				 "scale, or [alsa] full_scale_v and sensitivity)");
			return -EINVAL;
		}
		if (c->nsens > 1 && c->nmap && c->nsens != c->nmap) {
			snprintf(err, errlen, "[alsa] sensitivity: %d values for %d channels (expected "
				 "one, or one per channel of --channels)", c->nsens, c->nmap);
			return -EINVAL;
		}
	} else if (c->scale != 0.0) {
		snprintf(err, errlen, "--scale: ALSA only (IIO applies the driver's scale and "
			 "offset; [calibration] factor corrects them)");
		return -EINVAL;
	} else if (!c->iio[0]) {
		snprintf(err, errlen, "iio: no device (--iio NAME|N or [iio] device)");
		return -EINVAL;
	}
	if (c->ncalib > 1 && c->nmap && c->ncalib != c->nmap) {
		snprintf(err, errlen, "[calibration] factor: %d values for %d channels (expected "
			 "one, or one per channel of --channels)", c->ncalib, c->nmap);
		return -EINVAL;
	}
	if (c->check && c->nmap) {
		int found = 0;
		for (int i = 0; i < c->nmap; i++)
			found |= c->map[i] == c->axis_slot;
		if (!found) {
			snprintf(err, errlen, "--axis: %s is not among --channels %s",
				 acq_slot_name(c->axis_slot), c->channels);
			return -EINVAL;
		}
	}
	return 0;
}
