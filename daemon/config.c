// SPDX-License-Identifier: MIT
// havd configuration (see config.h).
#include <errno.h>
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <sys/un.h>

#include <havtune/ids.h>
#include <havtune/shm_abi.h>

#include "cli.h"
#include "config.h"
#include "partial.h"
#include "log.h"
#include "inifile.h"

static const char *const cfg_mode_names[] = {"off", "passive", "adaptive", "manual"};

int hav_config_mode_parse(const char *mode)
{
	for (int i = 0; i < 4; i++)
		if (mode && !strcmp(mode, cfg_mode_names[i]))
			return i;
	return -1;
}

const char *hav_config_mode_name(int mode)
{
	return mode >= 0 && mode < 4 ? cfg_mode_names[mode] : "?";
}

int hav_config_mode_ok(const char *mode)
{
	return hav_config_mode_parse(mode) >= 0;
}

/* --- per-key rules the types do not express --- */

static int cfg_check_device_id(const char *key, const char *v, char *err, size_t errlen)
{
	char esc[HAV_DEVICE_ID_ESCAPED_SIZE];

	if (hav_device_id_valid(v))
		return 0;
	/* escaped: a newline in --device-id must not forge a line of havd's log */
	hav_device_id_escape(esc, sizeof esc, v, SIZE_MAX);
	snprintf(err, errlen, "%s: \"%s\" is not " HAV_DEVICE_ID_RULE, key, esc);
	return -EINVAL;
}

static int cfg_check_topic_prefix(const char *key, const char *v, char *err, size_t errlen)
{
	if (hav_topic_prefix_valid(v))
		return 0;
	char q[160];

	snprintf(err, errlen, "%s: \"%s\" is not " HAV_TOPIC_PREFIX_RULE, key,
		 hav_cli_quote(v, q, sizeof q));
	return -EINVAL;
}

static int cfg_check_mode(const char *key, const char *v, char *err, size_t errlen)
{
	if (hav_config_mode_ok(v))
		return 0;
	snprintf(err, errlen, "%s: \"%s\" is unknown (expected off, passive, adaptive or manual)",
		 key, v);
	return -EINVAL;
}

/* The tuner's target ratio: 0 (auto, the least |T(f_op)|) or a fixed ratio 0.8..1.1. */
static int cfg_check_detune(const char *key, const char *v, char *err, size_t errlen)
{
	double d = strcmp(v, "auto") ? strtod(v, NULL) : 0.0;

	if (d == 0.0 || d >= 0.8)
		return 0;
	snprintf(err, errlen, "%s: %s is neither auto (0) nor in 0.8..1.1", key, v);
	return -EINVAL;
}

/* A value of a "DEVICE=VALUE, ..." list, parsed into out: 0, or -EINVAL with why. */
typedef int (*cfg_entry_parse)(const char *v, void *out, char *why, size_t whylen);

/* Trim the spaces and tabs around s, in place. */
static char *cfg_trim(char *s)
{
	char *e = s + strlen(s);

	while (*s == ' ' || *s == '\t')
		s++;
	while (e > s && (e[-1] == ' ' || e[-1] == '\t'))
		*--e = 0;
	return s;
}

/* Walk a "DEVICE=VALUE, ..." list (entries split at any of seps, key names it in messages):
 * every entry checked, the first of device_id parsed into out. 1 found, 0 not, -EINVAL. */
static int cfg_list_find(const char *key, const char *what, const char *list, const char *seps,
			 cfg_entry_parse parse, const char *device_id, void *out, char *err,
			 size_t errlen)
{
	char buf[256], dummy[8], why[96];
	int found = 0, n = 0;

	if (!err) {
		err = dummy;
		errlen = sizeof dummy;
	}
	if ((size_t)snprintf(buf, sizeof buf, "%s", list ? list : "") >= sizeof buf) {
		snprintf(err, errlen, "%s: longer than %zu characters", key, sizeof buf - 1);
		return -EINVAL;
	}
	for (char *save = NULL, *tok = strtok_r(buf, seps, &save); tok;
	     tok = strtok_r(NULL, seps, &save), n++) {
		char *eq = strchr(tok = cfg_trim(tok), '=');
		if (!eq) {
			snprintf(err, errlen, "%s: entry %d \"%.40s\" is not DEVICE=%s", key, n + 1,
				 tok, what);
			return -EINVAL;
		}
		*eq = 0;
		char *dev = cfg_trim(tok), *v = cfg_trim(eq + 1);
		if (!hav_device_id_valid(dev)) {
			snprintf(err, errlen, "%s: entry %d: \"%.40s\" is not " HAV_DEVICE_ID_RULE,
				 key, n + 1, dev);
			return -EINVAL;
		}
		/* parsed into a scratch value unless it is the one looked for */
		union { double d; char s[HAV_CONFIG_MODEL_MAX + 1]; } scratch;
		int mine = device_id && !strcmp(dev, device_id) && !found;
		if (parse(v, mine ? out : &scratch, why, sizeof why) < 0) {
			snprintf(err, errlen, "%s: entry %d: \"%.40s\" is not %s", key, n + 1, v, why);
			return -EINVAL;
		}
		found |= mine;
	}
	return found;
}

static int cfg_parse_ahv(const char *v, void *out, char *why, size_t whylen)
{
	char *end;

	errno = 0;
	double a = strtod(v, &end);
	if (end == v || *end || errno || !isfinite(a) || a < 0 || a > 1000) {
		snprintf(why, whylen, "a value 0 to 1000 m/s^2");
		return -EINVAL;
	}
	*(double *)out = a;
	return 0;
}

static int cfg_parse_model(const char *v, void *out, char *why, size_t whylen)
{
	if (!hav_model_valid(v, HAV_CONFIG_MODEL_MAX)) {
		snprintf(why, whylen, "1..%d %s", HAV_CONFIG_MODEL_MAX, HAV_MODEL_RULE);
		return -EINVAL;
	}
	snprintf((char *)out, HAV_CONFIG_MODEL_MAX + 1, "%s", v);
	return 0;
}

int hav_config_declared(const char *list, const char *device_id, double *ahv, char *err,
			size_t errlen)
{
	return cfg_list_find("declared", "AHV", list, ", \t", cfg_parse_ahv, device_id, ahv, err,
			     errlen);
}

int hav_config_model(const char *list, const char *device_id, char model[HAV_CONFIG_MODEL_MAX + 1],
		     char *err, size_t errlen)
{
	return cfg_list_find("models", "MODEL", list, ",", cfg_parse_model, device_id, model, err,
			     errlen);
}

static int cfg_check_models(const char *key, const char *v, char *err, size_t errlen)
{
	(void)key;
	return hav_config_model(v, NULL, NULL, err, errlen) < 0 ? -EINVAL : 0;
}

static int cfg_check_declared(const char *key, const char *v, char *err, size_t errlen)
{
	(void)key;
	return hav_config_declared(v, NULL, NULL, err, errlen) < 0 ? -EINVAL : 0;
}

/* --- the key table --- */

#define HAV_FIELD(f) offsetof(hav_config, f), sizeof(((hav_config *)0)->f)
/* "$runtime_dir/producer.sock" must fit a sockaddr_un */
#define HAV_RUNTIME_DIR_MAX \
	(sizeof(((struct sockaddr_un *)0)->sun_path) - sizeof("/" HAV_SHM_SOCKET_NAME))

/* "error" and "warn" are aliases (hav_log_level_parse's), accepted and not listed */
static const hav_config_choice cfg_log_levels[] = {
	{"err", HAV_LOG_ERR}, {"error", HAV_LOG_ERR}, {"warning", HAV_LOG_WARN},
	{"warn", HAV_LOG_WARN}, {"notice", HAV_LOG_NOTICE}, {"info", HAV_LOG_INFO},
	{"debug", HAV_LOG_DEBUG}, {NULL, 0}};
static const hav_config_choice cfg_sim_modes[] = {
	{"auto", HAV_SIM_AUTO}, {"off", HAV_SIM_OFF}, {"force", HAV_SIM_FORCE}, {NULL, 0}};
static const hav_config_choice cfg_sim_models[] = {{"twin", 1}, {"builtin", 0}, {NULL, 0}};
static const hav_config_choice cfg_triggers[] = {
	{"always", HAV_TRIGGER_ALWAYS}, {"fop", HAV_TRIGGER_FOP}, {"level", HAV_TRIGGER_LEVEL},
	{NULL, 0}};

static const hav_config_key cfg_keys[] = {
	{"daemon", "device_id", HAV_CONF_STRING, HAV_FIELD(device_id), .hi = HAV_DEVICE_ID_MAX,
	 .check = cfg_check_device_id, .rule = HAV_DEVICE_ID_RULE, .def = "sim-0",
	 .doc = "id of the daemon's own device (the simulated one while no producer is attached)"},
	{"daemon", "state_dir", HAV_CONF_STRING, HAV_FIELD(state_dir), .hi = 255,
	 .def = "/var/lib/havd", .env = "HAV_STATE_DIR",
	 .doc = "directory of the dose journal and the tuner state"},
	{"daemon", "runtime_dir", HAV_CONF_STRING, HAV_FIELD(runtime_dir),
	 .hi = HAV_RUNTIME_DIR_MAX, .def = "/run/havd", .env = "HAV_RUNTIME_DIR",
	 .doc = "directory of the producer socket (producer.sock)"},
	{"daemon", "log_level", HAV_CONF_CHOICE, HAV_FIELD(log_level), .choices = cfg_log_levels,
	 .def = "info", .flags = HAV_CONF_RELOAD, .doc = "least severe message logged"},
	{"daemon", "sim", HAV_CONF_CHOICE, HAV_FIELD(sim), .choices = cfg_sim_modes, .def = "auto",
	 .doc = "simulate the daemon's device: while no producer is attached, never, always"},
	{"dds", "domain", HAV_CONF_INT, HAV_FIELD(dds_domain), 0, 232, .word = "default",
	 .word_value = -1, .def = "default", .doc = "DDS domain id (default: CycloneDDS's)"},
	{"dds", "topic_prefix", HAV_CONF_STRING, HAV_FIELD(topic_prefix),
	 .hi = HAV_TOPIC_PREFIX_MAX, .check = cfg_check_topic_prefix,
	 .rule = HAV_TOPIC_PREFIX_RULE, .def = HAV_TOPIC_PREFIX_DEFAULT,
	 .env = "HAV_TOPIC_PREFIX", .flags = HAV_CONF_EMPTY_OK,
	 .doc = "prefix of every topic name"},
	{"rt", "priority", HAV_CONF_INT, HAV_FIELD(rt_priority), 0, 99, .def = "50",
	 .doc = "SCHED_FIFO priority of the RT thread; 0: normal scheduling"},
	{"rt", "period_ms", HAV_CONF_NUMBER, HAV_FIELD(rt_period_ms), 0.2, 20, .def = "1",
	 .doc = "RT loop period, ms"},
	{"rt", "cpu", HAV_CONF_INT, HAV_FIELD(rt_cpu), -1, 1023, .def = "-1",
	 .doc = "CPU the RT thread is pinned to; -1: none"},
	{"rt", "lock_memory", HAV_CONF_BOOL, HAV_FIELD(lock_memory), .def = "true",
	 .doc = "mlockall the daemon's memory when permitted"},
	{"pipeline", "span_s", HAV_CONF_NUMBER, HAV_FIELD(span_s), 0.01, 1, .def = "0.1",
	 .doc = "processing block, s: validity granularity and exposure publication period"},
	{"ingest", "max_producers", HAV_CONF_UINT, HAV_FIELD(max_producers), 1, 64, .def = "16",
	 .doc = "producers attached at once, one device each"},
	{"ingest", "socket_mode", HAV_CONF_OCTAL, HAV_FIELD(socket_mode), 0600, 0777,
	 .def = "0660", .doc = "file mode of the producer socket"},
	{"dose", "flush_interval_s", HAV_CONF_NUMBER, HAV_FIELD(flush_interval_s), 0.05, 1,
	 .def = "1", .flags = HAV_CONF_RELOAD,
	 .doc = "dose journal fsync interval, s: at most this much dose is lost on SIGKILL"},
	{"dose", "rollover", HAV_CONF_CLOCK, HAV_FIELD(rollover_min), .def = "00:00",
	 .flags = HAV_CONF_RELOAD, .doc = "local time at which the daily dose starts again"},
	{"sim", "model", HAV_CONF_CHOICE, HAV_FIELD(sim_twin), .choices = cfg_sim_models,
	 .def = "twin", .doc = "the digital twin or the built-in percussive source"},
	{"sim", "fs_hz", HAV_CONF_NUMBER, HAV_FIELD(sim_fs_hz), 1000, 50000, .def = "10000",
	 .doc = "sample rate of the simulation, Hz"},
	{"sim", "scenario", HAV_CONF_STRING, HAV_FIELD(sim_scenario), .hi = 255, .def = "",
	 .doc = "the twin's scenario (name or file); empty: the built-in default"},
	{"sim", "perturb", HAV_CONF_NUMBER, HAV_FIELD(sim_perturb), 0, 0.5, .def = "0.1",
	 .doc = "spread of the twin's true parameters around the nominal ones"},
	{"sim", "seed", HAV_CONF_U64, HAV_FIELD(sim_seed), .def = "1",
	 .doc = "seed of that spread (which true absorber)"},
	{"sim", "amplitude", HAV_CONF_NUMBER, HAV_FIELD(sim_amplitude), 0, 1000, .def = "40",
	 .flags = HAV_CONF_RELOAD, .doc = "builtin model: peak handle acceleration, m/s^2"},
	{"sim", "f_op_hz", HAV_CONF_NUMBER, HAV_FIELD(sim_f_op_hz), 5, 200, .def = "35",
	 .flags = HAV_CONF_RELOAD, .doc = "builtin model: percussion frequency, Hz"},
	{"absorber", "mode", HAV_CONF_STRING, HAV_FIELD(mode), .hi = 15, .check = cfg_check_mode,
	 .rule = "off, passive, adaptive or manual", .def = "adaptive",
	 .doc = "initial absorber mode"},
	{"absorber", "pressure_pa", HAV_CONF_NUMBER, HAV_FIELD(pressure_pa), 0, 1e7, .def = "400",
	 .doc = "passive (and initial manual) pressure, Pa"},
	{"absorber", "plant", HAV_CONF_STRING, HAV_FIELD(plant), .hi = 255, .def = "",
	 .doc = "nominal absorber of stream devices (scenario name or file); empty: [sim] scenario's"},
	{"absorber", "detune", HAV_CONF_NUMBER, HAV_FIELD(detune), 0, 1.1, .word = "auto",
	 .word_value = 0, .check = cfg_check_detune, .rule = "auto (0), or 0.8 to 1.1",
	 .def = "auto", .doc = "tuner target f_I / f_op; auto: the least |T(f_op)|"},
	{"absorber", "save_interval_s", HAV_CONF_NUMBER, HAV_FIELD(save_interval_s), 1, 3600,
	 .def = "5", .flags = HAV_CONF_RELOAD,
	 .doc = "learned tuner state written at most this often, s"},
	{"operators", "trigger", HAV_CONF_CHOICE, HAV_FIELD(trigger), .choices = cfg_triggers,
	 .def = "level", .flags = HAV_CONF_RELOAD,
	 .doc = "when a tool counts as running (its trigger time): always, fop (a confirmed "
		"operating frequency) or level (trigger_floor reached)"},
	{"operators", "trigger_floor", HAV_CONF_NUMBER, HAV_FIELD(trigger_floor), 0, 1000,
	 .def = "1", .flags = HAV_CONF_RELOAD,
	 .doc = "level trigger: a span whose weighted vector r.m.s. of the handle reaches this "
		"runs, m/s^2"},
	{"operators", "declared", HAV_CONF_STRING, HAV_FIELD(declared), .hi = 255,
	 .check = cfg_check_declared, .rule = "DEVICE=AHV, ... (AHV 0 to 1000 m/s^2)", .def = "",
	 .flags = HAV_CONF_RELOAD | HAV_CONF_EMPTY_OK,
	 .doc = "declared vibration emissions of the tools (the manufacturer's a_hv), published "
		"with each partial exposure"},
	{"operators", "models", HAV_CONF_STRING, HAV_FIELD(models), .hi = 255,
	 .check = cfg_check_models, .rule = "DEVICE=MODEL, ... (MODEL 1..63 chars of "
	 "[A-Za-z0-9 ._/+()-])", .def = "", .flags = HAV_CONF_RELOAD | HAV_CONF_EMPTY_OK,
	 .doc = "the tools' models (maker and type), published with each partial exposure and "
		"kept in the exposure records"},
	{"status", "interval_s", HAV_CONF_NUMBER, HAV_FIELD(status_interval_s), 0.1, 10,
	 .def = "1", .flags = HAV_CONF_RELOAD, .doc = "status publication period, s"},
	{"test", "hooks", HAV_CONF_BOOL, HAV_FIELD(test_hooks), .def = "false",
	 .doc = "SIGUSR2 stalls the RT thread for 5 s (watchdog test); never in production"},
	{"test", "build_delay_ms", HAV_CONF_NUMBER, HAV_FIELD(test_build_delay_ms), 0, 1000,
	 .def = "0", .doc = "each stream's pipeline takes this much longer to build, ms (the "
			    "admission test's slow host); never in production"},
};

#define HAV_NKEYS (sizeof cfg_keys / sizeof cfg_keys[0])

const hav_config_key *hav_config_keys(size_t *n)
{
	*n = HAV_NKEYS;
	return cfg_keys;
}

const hav_config_key *hav_config_key_find(const char *section, const char *key)
{
	for (size_t i = 0; i < HAV_NKEYS; i++)
		if (!strcmp(cfg_keys[i].section, section) && !strcmp(cfg_keys[i].name, key))
			return &cfg_keys[i];
	return NULL;
}

const char *hav_config_type_name(enum hav_config_type t)
{
	static const char *const names[] = {
		[HAV_CONF_STRING] = "string", [HAV_CONF_INT] = "integer",
		[HAV_CONF_UINT] = "integer",  [HAV_CONF_U64] = "integer",
		[HAV_CONF_NUMBER] = "number", [HAV_CONF_BOOL] = "boolean",
		[HAV_CONF_CHOICE] = "choice", [HAV_CONF_OCTAL] = "octal",
		[HAV_CONF_CLOCK] = "time"};
	return (unsigned)t < sizeof names / sizeof names[0] ? names[t] : "?";
}

/* A later name with an earlier name's value is an alias. */
static int cfg_choice_alias(const hav_config_choice *ch, const hav_config_choice *c)
{
	for (const hav_config_choice *p = ch; p < c; p++)
		if (p->value == c->value)
			return 1;
	return 0;
}

/* "a, b or c" of a CHOICE key's names, aliases left out */
static void cfg_choice_list(const hav_config_choice *ch, char *buf, size_t n)
{
	size_t total = 0, i = 0, len = 0;
	const hav_config_choice *c;

	for (c = ch; c->name; c++)
		total += !cfg_choice_alias(ch, c);
	buf[0] = '\0';
	for (c = ch; c->name && len < n; c++) {
		if (cfg_choice_alias(ch, c))
			continue;
		i++;
		len += (size_t)snprintf(buf + len, n - len, "%s%s",
					i == 1 ? "" : i == total ? " or " : ", ", c->name);
	}
}

const char *hav_config_key_form(const hav_config_key *k, char *buf, size_t n)
{
	if (k->rule) {
		snprintf(buf, n, "%s", k->rule);
		return buf;
	}
	switch (k->type) {
	case HAV_CONF_STRING:
		snprintf(buf, n, "%d to %g characters", k->flags & HAV_CONF_EMPTY_OK ? 0 : 1, k->hi);
		break;
	case HAV_CONF_INT:
	case HAV_CONF_UINT:
	case HAV_CONF_NUMBER:
		snprintf(buf, n, "%.15g to %.15g%s%s", k->lo, k->hi, k->word ? ", or " : "",
			 k->word ? k->word : "");
		break;
	case HAV_CONF_U64: snprintf(buf, n, "0 to %llu", (unsigned long long)-1); break;
	case HAV_CONF_BOOL: snprintf(buf, n, "true or false"); break;
	case HAV_CONF_CHOICE: cfg_choice_list(k->choices, buf, n); break;
	case HAV_CONF_OCTAL: snprintf(buf, n, "%04o to %04o", (unsigned)k->lo, (unsigned)k->hi); break;
	case HAV_CONF_CLOCK: snprintf(buf, n, "HH:MM"); break;
	}
	return buf;
}

/* --- reading one value of each type into its field --- */
/* Each takes the value v and qv, v quoted for its messages (hav_cli_quote, once in
 * cfg_read_value: an option or the environment may hold control bytes, a long one is cut
 * marked). */

/* A number (INT, UINT: a decimal integer) in k's range; the messages say the range. */
static int cfg_read_number(const hav_config_key *k, const char *v, const char *qv, double *out,
			   char *err, size_t errlen)
{
	const int integer = k->type != HAV_CONF_NUMBER;
	char *end;
	double d;

	errno = 0;
	d = integer ? (double)strtol(v, &end, 10) : strtod(v, &end);
	if (!*v || *end || errno || !isfinite(d)) {
		snprintf(err, errlen, "%s: \"%s\" is not %s (expected %.15g to %.15g)", k->name, qv,
			 integer ? "an integer" : "a number", k->lo, k->hi);
		return -EINVAL;
	}
	if (d < k->lo || d > k->hi) {
		snprintf(err, errlen, "%s: %s is out of range (expected %.15g to %.15g)", k->name,
			 qv, k->lo, k->hi);
		return -EINVAL;
	}
	*out = d;
	return 0;
}

static int cfg_read_u64(const hav_config_key *k, const char *v, const char *qv,
			unsigned long long *out, char *err, size_t errlen)
{
	char *end;

	errno = 0;
	*out = strtoull(v, &end, 10);
	if (*v < '0' || *v > '9' || *end || errno) {
		snprintf(err, errlen, "%s: \"%s\" is not an unsigned integer", k->name, qv);
		return -EINVAL;
	}
	return 0;
}

static int cfg_read_bool(const hav_config_key *k, const char *v, const char *qv, int *out,
			 char *err, size_t errlen)
{
	static const char *const yes[] = {"true", "yes", "on", "1"};
	static const char *const no[] = {"false", "no", "off", "0"};

	for (int i = 0; i < 4; i++)
		if (!strcmp(v, yes[i]) || !strcmp(v, no[i])) {
			*out = !strcmp(v, yes[i]);
			return 0;
		}
	snprintf(err, errlen, "%s: \"%s\" is not a boolean (expected true or false)", k->name, qv);
	return -EINVAL;
}

static int cfg_read_choice(const hav_config_key *k, const char *v, const char *qv, int *out,
			   char *err, size_t errlen)
{
	char list[128];

	for (const hav_config_choice *c = k->choices; c->name; c++)
		if (!strcmp(v, c->name)) {
			*out = c->value;
			return 0;
		}
	snprintf(err, errlen, "%s: \"%s\" is unknown (expected %s)", k->name, qv,
		 hav_config_key_form(k, list, sizeof list));
	return -EINVAL;
}

static int cfg_read_octal(const hav_config_key *k, const char *v, const char *qv, unsigned *out,
			  char *err, size_t errlen)
{
	char *end;
	long m = strtol(v, &end, 8);

	if (*v < '0' || *v > '7' || *end || (double)m < k->lo || (double)m > k->hi) {
		snprintf(err, errlen, "%s: \"%s\" is not an octal mode %04o..%04o", k->name, qv,
			 (unsigned)k->lo, (unsigned)k->hi);
		return -EINVAL;
	}
	*out = (unsigned)m;
	return 0;
}

/* H:MM or HH:MM, digits only */
static int cfg_read_clock(const hav_config_key *k, const char *v, const char *qv, int *out,
			  char *err, size_t errlen)
{
	size_t nh = strspn(v, "0123456789");
	int h = nh ? atoi(v) : -1, m = -1;

	if ((nh == 1 || nh == 2) && v[nh] == ':' && strspn(v + nh + 1, "0123456789") == 2 &&
	    !v[nh + 3])
		m = atoi(v + nh + 1);
	if (h < 0 || h > 23 || m < 0 || m > 59) {
		snprintf(err, errlen, "%s: \"%s\" is not a local time HH:MM", k->name, qv);
		return -EINVAL;
	}
	*out = h * 60 + m;
	return 0;
}

static int cfg_read_string(const hav_config_key *k, const char *v, const char *qv, char *dst,
			   char *err, size_t errlen)
{
	size_t len = strlen(v), lo = k->flags & HAV_CONF_EMPTY_OK ? 0 : 1;

	if (len < lo || (double)len > k->hi || len >= k->size) {
		snprintf(err, errlen, "%s: \"%s\" must be %zu..%g characters", k->name,
			 qv, lo, k->hi);
		return -EINVAL;
	}
	memcpy(dst, v, len + 1);
	return 0;
}

/* Parse v as k's type into field (a scratch copy of k's field); the key's word first. */
static int cfg_read_value(const hav_config_key *k, const char *v, void *field, char *err,
			  size_t errlen)
{
	char q[160];
	const char *qv = hav_cli_quote(v, q, sizeof q);
	double d = 0;
	int rc;

	switch (k->type) {
	case HAV_CONF_STRING: return cfg_read_string(k, v, qv, field, err, errlen);
	case HAV_CONF_U64: return cfg_read_u64(k, v, qv, field, err, errlen);
	case HAV_CONF_BOOL: return cfg_read_bool(k, v, qv, field, err, errlen);
	case HAV_CONF_CHOICE: return cfg_read_choice(k, v, qv, field, err, errlen);
	case HAV_CONF_OCTAL: return cfg_read_octal(k, v, qv, field, err, errlen);
	case HAV_CONF_CLOCK: return cfg_read_clock(k, v, qv, field, err, errlen);
	case HAV_CONF_NUMBER:
	case HAV_CONF_INT:
	case HAV_CONF_UINT:
		if (k->word && !strcmp(v, k->word))
			d = k->word_value;
		else if ((rc = cfg_read_number(k, v, qv, &d, err, errlen)) < 0)
			return rc;
		if (k->type == HAV_CONF_NUMBER)
			*(double *)field = d;
		else if (k->type == HAV_CONF_INT)
			*(int *)field = (int)d;
		else
			*(unsigned *)field = (unsigned)d;
		return 0;
	}
	return -EINVAL;
}

static int cfg_set_key(hav_config *c, const hav_config_key *k, const char *value,
		       char *err, size_t errlen)
{
	union { char s[256]; double d; unsigned long long u; int i; unsigned m; } tmp;
	int rc;

	/* a value is stored only once it passed the type and the key's own rule */
	if (k->size > sizeof tmp) {
		snprintf(err, errlen, "%s: field larger than %zu bytes", k->name, sizeof tmp);
		return -EINVAL;
	}
	memset(&tmp, 0, sizeof tmp);
	if ((rc = cfg_read_value(k, value, &tmp, err, errlen)) < 0 ||
	    (k->check && (rc = k->check(k->name, value, err, errlen)) < 0))
		return rc;
	memcpy((char *)c + k->offset, &tmp, k->size);
	return 0;
}

int hav_config_set(hav_config *c, const char *section, const char *key, const char *value,
		   char *err, size_t errlen)
{
	const hav_config_key *k = hav_config_key_find(section, key);

	if (!k) {
		snprintf(err, errlen, "%s: unknown key in section [%s]", key, section);
		return -EINVAL;
	}
	int rc = cfg_set_key(c, k, value, err, errlen);

	/* the file or an option set the key of a refused environment variable: not used */
	if (!rc && c->env_refused[0] && c->env_refused_key == k - cfg_keys)
		c->env_refused[0] = '\0';
	return rc;
}

void hav_config_default(hav_config *c)
{
	char err[256];
	const char *e;

	memset(c, 0, sizeof *c);
	for (size_t i = 0; i < HAV_NKEYS; i++) {
		const hav_config_key *k = &cfg_keys[i];
		/* every default passes its own key (test_config checks it) */
		if (*k->def)
			cfg_set_key(c, k, k->def, err, sizeof err);
		if (k->env && (e = getenv(k->env)) && *e &&
		    cfg_set_key(c, k, e, err, sizeof err) < 0 && !c->env_refused[0]) {
			snprintf(c->env_refused, sizeof c->env_refused, "$%s: %s", k->env, err);
			c->env_refused_key = (int)i;
		}
	}
}

int hav_config_env_check(const hav_config *c, char *err, size_t errlen)
{
	if (!c->env_refused[0])
		return 0;
	snprintf(err, errlen, "%s", c->env_refused);
	return -EINVAL;
}

/* One key of the file, for hav_ini_parse_file (which puts "PATH:LINE: " before err). */
static int cfg_ini_key(void *user, const char *section, const char *name, const char *value,
		       int line, char *err, size_t errlen)
{
	(void)line;
	return hav_config_set(user, section, name, value, err, errlen) < 0 ? -1 : 0;
}

int hav_config_load(hav_config *c, const char *path, char *err, size_t errlen)
{
	hav_config work = *c;

	/* the clients' reader (inifile.h): a regular file or a link to one, NUL bytes, long
	 * and continuation lines refused at their line */
	if (hav_ini_parse_file(path, cfg_ini_key, &work, err, errlen) < 0)
		return -EINVAL;
	*c = work;
	return 0;
}

void hav_config_apply_reloadable(hav_config *dst, const hav_config *src)
{
	for (size_t i = 0; i < HAV_NKEYS; i++)
		if (cfg_keys[i].flags & HAV_CONF_RELOAD)
			memcpy((char *)dst + cfg_keys[i].offset, (const char *)src + cfg_keys[i].offset,
			       cfg_keys[i].size);
}
