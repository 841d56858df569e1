// SPDX-License-Identifier: MIT
// Tests of havd's configuration: defaults, every section, and file:line: key: problem errors.
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <criterion/criterion.h>

#include "support/check.h"
#include "config.h"
#include "log.h"
#include "partial.h"

static const char *write_file(const char *text)
{
	static char path[64];
	snprintf(path, sizeof path, "/tmp/havconf.XXXXXX");
	int fd = mkstemp(path);
	cr_assert(fd >= 0);
	cr_assert_eq(write(fd, text, strlen(text)), (ssize_t)strlen(text));
	close(fd);
	return path;
}

/* The historical defaults, written out here and not taken from the table: a changed default
 * in the table fails this test, not only the example file's. */
Test(config, defaults_and_environment)
{
	hav_config c;

	unsetenv("HAV_TOPIC_PREFIX");
	setenv("HAV_STATE_DIR", "/tmp/s", 1);
	setenv("HAV_RUNTIME_DIR", "/tmp/r", 1);
	hav_config_default(&c);
	cr_assert_str_eq(c.state_dir, "/tmp/s");
	cr_assert_str_eq(c.runtime_dir, "/tmp/r");
	cr_assert_str_eq(c.device_id, "sim-0");
	cr_assert_eq(c.log_level, HAV_LOG_INFO);
	cr_assert_eq(c.sim, HAV_SIM_AUTO);
	cr_assert_eq(c.dds_domain, -1);
	cr_assert_str_eq(c.topic_prefix, "havtune_");
	cr_assert_eq(c.rt_priority, 50);
	HAV_CHECK_DELTA(c.rt_period_ms, 1.0, 0);
	cr_assert_eq(c.rt_cpu, -1);
	cr_assert_eq(c.lock_memory, 1);
	HAV_CHECK_DELTA(c.span_s, 0.1, 0);
	cr_assert_eq(c.max_producers, 16u);
	cr_assert_eq(c.socket_mode, 0660u);
	HAV_CHECK_DELTA(c.flush_interval_s, 1.0, 0);
	cr_assert_eq(c.rollover_min, 0);
	cr_assert_eq(c.sim_twin, 1);
	HAV_CHECK_DELTA(c.sim_fs_hz, 10000.0, 0);
	cr_assert_str_eq(c.sim_scenario, "");
	HAV_CHECK_DELTA(c.sim_perturb, 0.1, 0);
	cr_assert_eq(c.sim_seed, 1ull);
	HAV_CHECK_DELTA(c.sim_amplitude, 40.0, 0);
	HAV_CHECK_DELTA(c.sim_f_op_hz, 35.0, 0);
	cr_assert_str_eq(c.mode, "adaptive");
	HAV_CHECK_DELTA(c.pressure_pa, 400.0, 0);
	cr_assert_str_eq(c.plant, "");
	HAV_CHECK_DELTA(c.detune, 0.0, 0, "auto: the least |T(f_op)|");
	HAV_CHECK_DELTA(c.save_interval_s, 5.0, 0);
	HAV_CHECK_DELTA(c.status_interval_s, 1.0, 0);
	cr_assert_eq(c.test_hooks, 0);
	cr_assert_eq(c.live, 0);

	setenv("HAV_TOPIC_PREFIX", "site2_", 1);
	hav_config_default(&c);
	cr_assert_str_eq(c.topic_prefix, "site2_");
	setenv("HAV_TOPIC_PREFIX", "no spaces", 1);
	hav_config_default(&c);
	cr_assert_str_eq(c.topic_prefix, "havtune_", "a refused variable is ignored");
	/* ... and havd refuses to start on it (hav_config_env_check): named, quoted */
	char err[512];
	cr_assert_eq(hav_config_env_check(&c, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "$HAV_TOPIC_PREFIX: topic_prefix: \"no spaces\" is not ") == err,
		  "%s", err);
	/* unless the file or an option sets the key: then it is not used */
	cr_assert_eq(hav_config_set(&c, "dds", "topic_prefix", "site3_", err, sizeof err), 0);
	cr_assert_eq(hav_config_env_check(&c, err, sizeof err), 0, "%s", err);
	/* another key set leaves it refused */
	setenv("HAV_TOPIC_PREFIX", "a\033[2J", 1);
	hav_config_default(&c);
	cr_assert_eq(hav_config_set(&c, "daemon", "state_dir", "/tmp/x", err, sizeof err), 0);
	cr_assert_eq(hav_config_env_check(&c, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "\"a\\x1b[2J\""), "%s", err);
	setenv("HAV_TOPIC_PREFIX", "site2_", 1);
	hav_config_default(&c);
	cr_assert_eq(hav_config_env_check(&c, err, sizeof err), 0, "%s", err);
	unsetenv("HAV_STATE_DIR");
	unsetenv("HAV_RUNTIME_DIR");
	unsetenv("HAV_TOPIC_PREFIX");
	hav_config_default(&c);
	cr_assert_str_eq(c.state_dir, "/var/lib/havd");
	cr_assert_str_eq(c.runtime_dir, "/run/havd");
}

/* Every default is a value its own key accepts, and reads back to the same field. */
Test(config, every_default_passes_its_key)
{
	size_t n;
	const hav_config_key *k = hav_config_keys(&n);
	hav_config d, c;
	char err[256];

	unsetenv("HAV_STATE_DIR");
	unsetenv("HAV_RUNTIME_DIR");
	unsetenv("HAV_TOPIC_PREFIX");
	hav_config_default(&d);
	cr_assert_eq(n, 35u, "a new key: add it to every test of this file");
	for (size_t i = 0; i < n; i++) {
		cr_assert(hav_config_key_find(k[i].section, k[i].name) == &k[i],
			  "[%s] %s is in the table twice", k[i].section, k[i].name);
		cr_assert(k[i].doc && *k[i].doc, "[%s] %s has no doc line", k[i].section, k[i].name);
		if (!*k[i].def)
			continue;
		memset(&c, 0, sizeof c);
		cr_assert_eq(hav_config_set(&c, k[i].section, k[i].name, k[i].def, err, sizeof err),
			     0, "%s", err);
		cr_assert_eq(memcmp((char *)&c + k[i].offset, (char *)&d + k[i].offset, k[i].size),
			     0, "[%s] %s", k[i].section, k[i].name);
	}
}

Test(config, absorber_modes_map_both_ways)
{
	static const char *const names[] = {"off", "passive", "adaptive", "manual"};
	for (int i = 0; i < 4; i++) {
		cr_assert_eq(hav_config_mode_parse(names[i]), i);
		cr_assert_str_eq(hav_config_mode_name(i), names[i]);
		cr_assert(hav_config_mode_ok(names[i]));
	}
	cr_assert_eq(HAV_ABS_ADAPTIVE, 2);
	cr_assert_eq(hav_config_mode_parse("tracking"), -1);
	cr_assert_eq(hav_config_mode_parse(NULL), -1);
	cr_assert_str_eq(hav_config_mode_name(4), "?");
	cr_assert_str_eq(hav_config_mode_name(-1), "?");
}

/* Every key of the table set to a value other than its default, each checked on the struct. */
static const struct { const char *section, *key, *value; } every_key[] = {
	{"daemon", "device_id", "drill-7"},   {"daemon", "state_dir", "/tmp/x"},
	{"daemon", "runtime_dir", "/tmp/y"},  {"daemon", "log_level", "debug"},
	{"daemon", "sim", "force"},           {"dds", "domain", "7"},
	{"dds", "topic_prefix", "t1_"},       {"rt", "priority", "20"},
	{"rt", "period_ms", "2"},             {"rt", "cpu", "1"},
	{"rt", "lock_memory", "no"},          {"pipeline", "span_s", "0.05"},
	{"ingest", "max_producers", "8"},     {"ingest", "socket_mode", "0600"},
	{"dose", "flush_interval_s", "0.5"},  {"dose", "rollover", "04:30"},
	{"sim", "model", "builtin"},          {"sim", "fs_hz", "5000"},
	{"sim", "scenario", "startup"},       {"sim", "perturb", "0.2"},
	{"sim", "seed", "42"},                {"sim", "amplitude", "12"},
	{"sim", "f_op_hz", "40"},             {"absorber", "mode", "manual"},
	{"absorber", "pressure_pa", "3e5"},   {"absorber", "plant", "/etc/havd/my-absorber.ini"},
	{"absorber", "detune", "0.9"},        {"absorber", "save_interval_s", "30"},
	{"operators", "trigger", "fop"},      {"operators", "trigger_floor", "2.5"},
	{"operators", "declared", "rig3-drill1=12.5, sim-0=7"},
	{"operators", "models", "rig3-drill1=Atlas Copco RH 572E, sim-0=twin (sim)"},
	{"status", "interval_s", "2"},        {"test", "hooks", "true"},
	{"test", "build_delay_ms", "150"},
};

Test(config, every_key_loads)
{
	const size_t nk = sizeof every_key / sizeof every_key[0];
	char text[2048], err[256];
	const char *sec = "";
	size_t len = 0, n;
	const hav_config_key *k = hav_config_keys(&n);
	hav_config c, d;

	cr_assert_eq(nk, n, "every key of the table is set here");
	len += (size_t)snprintf(text, sizeof text, "; havd test config\n");
	for (size_t i = 0; i < nk; i++) {
		if (strcmp(sec, every_key[i].section))
			len += (size_t)snprintf(text + len, sizeof text - len, "[%s]\n",
						sec = every_key[i].section);
		len += (size_t)snprintf(text + len, sizeof text - len, "%s = %s\n", every_key[i].key,
					every_key[i].value);
	}
	cr_assert_lt(len, sizeof text);
	const char *p = write_file(text);
	hav_config_default(&c);
	d = c;
	cr_assert_eq(hav_config_load(&c, p, err, sizeof err), 0, "%s", err);
	unlink(p);
	for (size_t i = 0; i < n; i++)
		cr_assert_neq(memcmp((char *)&c + k[i].offset, (char *)&d + k[i].offset, k[i].size),
			      0, "[%s] %s: the file's value was not stored", k[i].section,
			      k[i].name);
	cr_assert_str_eq(c.device_id, "drill-7");
	cr_assert_str_eq(c.state_dir, "/tmp/x");
	cr_assert_str_eq(c.runtime_dir, "/tmp/y");
	cr_assert_eq(c.log_level, HAV_LOG_DEBUG);
	cr_assert_eq(c.sim, HAV_SIM_FORCE);
	cr_assert_eq(c.dds_domain, 7);
	cr_assert_str_eq(c.topic_prefix, "t1_");
	cr_assert_eq(c.rt_priority, 20);
	HAV_CHECK_DELTA(c.rt_period_ms, 2.0, 0);
	cr_assert_eq(c.rt_cpu, 1);
	cr_assert_eq(c.lock_memory, 0);
	HAV_CHECK_DELTA(c.span_s, 0.05, 0);
	cr_assert_eq(c.max_producers, 8u);
	cr_assert_eq(c.socket_mode, 0600u);
	HAV_CHECK_DELTA(c.flush_interval_s, 0.5, 0);
	cr_assert_eq(c.rollover_min, 270);
	cr_assert_eq(c.sim_twin, 0);
	HAV_CHECK_DELTA(c.sim_fs_hz, 5000, 0);
	cr_assert_str_eq(c.sim_scenario, "startup");
	HAV_CHECK_DELTA(c.sim_perturb, 0.2, 0);
	cr_assert_eq(c.sim_seed, 42ull);
	HAV_CHECK_DELTA(c.sim_amplitude, 12, 0);
	HAV_CHECK_DELTA(c.sim_f_op_hz, 40, 0);
	cr_assert_str_eq(c.mode, "manual");
	HAV_CHECK_DELTA(c.pressure_pa, 3e5, 0);
	cr_assert_str_eq(c.plant, "/etc/havd/my-absorber.ini");
	HAV_CHECK_DELTA(c.detune, 0.9, 0);
	HAV_CHECK_DELTA(c.save_interval_s, 30, 0);
	cr_assert_eq(c.trigger, HAV_TRIGGER_FOP);
	HAV_CHECK_DELTA(c.trigger_floor, 2.5, 0);
	cr_assert_str_eq(c.declared, "rig3-drill1=12.5, sim-0=7");
	cr_assert_str_eq(c.models, "rig3-drill1=Atlas Copco RH 572E, sim-0=twin (sim)");
	HAV_CHECK_DELTA(c.status_interval_s, 2, 0);
	cr_assert_eq(c.test_hooks, 1);
	HAV_CHECK_DELTA(c.test_build_delay_ms, 150, 0);
}

/* The other spellings each key takes: words, aliases, bounds. */
Test(config, other_spellings)
{
	static const struct { const char *section, *key, *value; } ok[] = {
		{"dds", "domain", "default"}, {"dds", "domain", "0"},   {"dds", "domain", "232"},
		{"dds", "topic_prefix", ""},  {"daemon", "log_level", "error"},
		{"daemon", "log_level", "warn"}, {"rt", "lock_memory", "on"},
		{"dose", "rollover", "4:05"}, {"dose", "rollover", "23:59"},
		{"ingest", "socket_mode", "777"}, {"absorber", "detune", "0"},
		{"absorber", "detune", "0.8"}, {"absorber", "detune", "1.1"},
		{"sim", "seed", "18446744073709551615"},
	};
	hav_config c;
	char err[256];

	hav_config_default(&c);
	for (size_t i = 0; i < sizeof ok / sizeof ok[0]; i++)
		cr_assert_eq(hav_config_set(&c, ok[i].section, ok[i].key, ok[i].value, err,
					    sizeof err), 0, "%s = %s: %s", ok[i].key, ok[i].value, err);
	cr_assert_eq(c.log_level, HAV_LOG_WARN);
	cr_assert_eq(c.rollover_min, 23 * 60 + 59);
	cr_assert_eq(c.socket_mode, 0777u);
	cr_assert_eq(c.dds_domain, 232);
	cr_assert_str_eq(c.topic_prefix, "", "no prefix (ids.h: 0..31 characters)");
	cr_assert_eq(c.sim_seed, 18446744073709551615ull);
	cr_assert_eq(hav_config_set(&c, "dds", "domain", "default", err, sizeof err), 0);
	cr_assert_eq(c.dds_domain, -1);
}

/* For every key a malformed value (M) and, where it has a range, one out of it (R): refused
 * with FILE:LINE: key: problem, the struct unchanged. "@N" stands for N letters 'a'. */
static const struct { const char *section, *key, *value; char kind; const char *expect; } bad[] = {
	{"daemon", "device_id", "a b", 'M', "device_id: \"a b\" is not 1..63 chars of"},
	{"daemon", "device_id", "@64", 'R', "device_id: \"aaaa"},
	/* #12.3: a control byte in an id is quoted escaped, it cannot reach a terminal or log */
	{"daemon", "device_id", "\x1b[31mdrill\x7f", 'M',
	 "device_id: \"\\x1b[31mdrill\\x7f\" is not 1..63 chars of"},
	{"daemon", "state_dir", "", 'M', "state_dir: \"\" must be 1..255 characters"},
	{"daemon", "state_dir", "@256", 'R', "state_dir: \"aaaa"},
	{"daemon", "runtime_dir", "", 'M', "runtime_dir: \"\" must be 1..93 characters"},
	{"daemon", "runtime_dir", "@94", 'R', "runtime_dir: \"aaaa"},
	{"daemon", "log_level", "loud", 'M',
	 "log_level: \"loud\" is unknown (expected err, warning, notice, info or debug)"},
	{"daemon", "sim", "sometimes", 'M',
	 "sim: \"sometimes\" is unknown (expected auto, off or force)"},
	{"dds", "domain", "seven", 'M', "domain: \"seven\" is not an integer (expected 0 to 232)"},
	{"dds", "domain", "233", 'R', "domain: 233 is out of range (expected 0 to 232)"},
	{"dds", "domain", "-1", 'R', "domain: -1 is out of range (expected 0 to 232)"},
	{"dds", "topic_prefix", "a-b", 'M', "topic_prefix: \"a-b\" is not 0..31 chars of"},
	{"dds", "topic_prefix", "@32", 'R', "topic_prefix: \"aaaa"},
	{"rt", "priority", "high", 'M', "priority: \"high\" is not an integer (expected 0 to 99)"},
	{"rt", "priority", "100", 'R', "priority: 100 is out of range (expected 0 to 99)"},
	{"rt", "period_ms", "fast", 'M', "period_ms: \"fast\" is not a number (expected 0.2 to 20)"},
	{"rt", "period_ms", "50", 'R', "period_ms: 50 is out of range (expected 0.2 to 20)"},
	{"rt", "cpu", "any", 'M', "cpu: \"any\" is not an integer (expected -1 to 1023)"},
	{"rt", "cpu", "-2", 'R', "cpu: -2 is out of range (expected -1 to 1023)"},
	{"rt", "lock_memory", "perhaps", 'M',
	 "lock_memory: \"perhaps\" is not a boolean (expected true or false)"},
	{"pipeline", "span_s", "fast", 'M', "span_s: \"fast\" is not a number (expected 0.01 to 1)"},
	{"pipeline", "span_s", "2", 'R', "span_s: 2 is out of range (expected 0.01 to 1)"},
	{"ingest", "max_producers", "many", 'M', "max_producers: \"many\" is not an integer"},
	{"ingest", "max_producers", "65", 'R', "max_producers: 65 is out of range (expected 1 to 64)"},
	{"ingest", "max_producers", "0", 'R', "max_producers: 0 is out of range (expected 1 to 64)"},
	{"ingest", "socket_mode", "0999", 'M', "socket_mode: \"0999\" is not an octal mode 0600..0777"},
	{"ingest", "socket_mode", "0400", 'R', "socket_mode: \"0400\" is not an octal mode 0600..0777"},
	{"dose", "flush_interval_s", "often", 'M', "flush_interval_s: \"often\" is not a number"},
	{"dose", "flush_interval_s", "2", 'R',
	 "flush_interval_s: 2 is out of range (expected 0.05 to 1)"},
	{"dose", "rollover", "noon", 'M', "rollover: \"noon\" is not a local time HH:MM"},
	{"dose", "rollover", "+4:30", 'M', "rollover: \"+4:30\" is not a local time HH:MM"},
	{"dose", "rollover", "25:00", 'R', "rollover: \"25:00\" is not a local time HH:MM"},
	{"dose", "rollover", "4:60", 'R', "rollover: \"4:60\" is not a local time HH:MM"},
	{"sim", "model", "real", 'M', "model: \"real\" is unknown (expected twin or builtin)"},
	{"sim", "fs_hz", "fast", 'M', "fs_hz: \"fast\" is not a number (expected 1000 to 50000)"},
	{"sim", "fs_hz", "100", 'R', "fs_hz: 100 is out of range (expected 1000 to 50000)"},
	{"sim", "scenario", "", 'M', "scenario: \"\" must be 1..255 characters"},
	{"sim", "scenario", "@256", 'R', "scenario: \"aaaa"},
	{"sim", "perturb", "some", 'M', "perturb: \"some\" is not a number (expected 0 to 0.5)"},
	{"sim", "perturb", "0.7", 'R', "perturb: 0.7 is out of range (expected 0 to 0.5)"},
	{"sim", "seed", "-3", 'M', "seed: \"-3\" is not an unsigned integer"},
	{"sim", "seed", "18446744073709551616", 'R',
	 "seed: \"18446744073709551616\" is not an unsigned integer"},
	{"sim", "amplitude", "loud", 'M', "amplitude: \"loud\" is not a number (expected 0 to 1000)"},
	{"sim", "amplitude", "1001", 'R', "amplitude: 1001 is out of range (expected 0 to 1000)"},
	{"sim", "f_op_hz", "x", 'M', "f_op_hz: \"x\" is not a number (expected 5 to 200)"},
	{"sim", "f_op_hz", "4", 'R', "f_op_hz: 4 is out of range (expected 5 to 200)"},
	{"absorber", "mode", "turbo", 'M',
	 "mode: \"turbo\" is unknown (expected off, passive, adaptive or manual)"},
	{"absorber", "mode", "@16", 'R', "mode: \"aaaa"},
	{"absorber", "pressure_pa", "high", 'M', "pressure_pa: \"high\" is not a number"},
	{"absorber", "pressure_pa", "2e7", 'R',
	 "pressure_pa: 2e7 is out of range (expected 0 to 10000000)"},
	{"absorber", "plant", "", 'M', "plant: \"\" must be 1..255 characters"},
	{"absorber", "plant", "@256", 'R', "plant: \"aaaa"},
	{"absorber", "detune", "x", 'M', "detune: \"x\" is not a number (expected 0 to 1.1)"},
	{"absorber", "detune", "1.5", 'R', "detune: 1.5 is out of range (expected 0 to 1.1)"},
	{"absorber", "detune", "0.5", 'R', "detune: 0.5 is neither auto (0) nor in 0.8..1.1"},
	{"absorber", "save_interval_s", "often", 'M', "save_interval_s: \"often\" is not a number"},
	{"absorber", "save_interval_s", "0", 'R',
	 "save_interval_s: 0 is out of range (expected 1 to 3600)"},
	{"operators", "trigger", "sometimes", 'M',
	 "trigger: \"sometimes\" is unknown (expected always, fop or level)"},
	{"operators", "trigger_floor", "low", 'M', "trigger_floor: \"low\" is not a number"},
	{"operators", "trigger_floor", "-1", 'R',
	 "trigger_floor: -1 is out of range (expected 0 to 1000)"},
	{"operators", "declared", "rig3", 'M', "declared: entry 1 \"rig3\" is not DEVICE=AHV"},
	{"operators", "declared", "a=1, b c=2", 'M', "declared: entry 2 \"b\" is not DEVICE=AHV"},
	{"operators", "declared", "bad/id=3", 'M',
	 "declared: entry 1: \"bad/id\" is not 1..63 chars of [A-Za-z0-9._-]"},
	{"operators", "declared", "rig3=loud", 'M',
	 "declared: entry 1: \"loud\" is not a value 0 to 1000 m/s^2"},
	{"operators", "declared", "rig3=1e4", 'R',
	 "declared: entry 1: \"1e4\" is not a value 0 to 1000 m/s^2"},
	{"operators", "declared", "rig3=nan", 'R',
	 "declared: entry 1: \"nan\" is not a value 0 to 1000 m/s^2"},
	{"operators", "declared", "@256", 'R', "declared: \"aaaa"},
	{"operators", "models", "rig3", 'M', "models: entry 1 \"rig3\" is not DEVICE=MODEL"},
	{"operators", "models", "a=X 1, bad/id=Y", 'M',
	 "models: entry 2: \"bad/id\" is not 1..63 chars of [A-Za-z0-9._-]"},
	{"operators", "models", "a=", 'M', "models: entry 1: \"\" is not 1..63 chars of"},
	{"operators", "models", "a=X\"Y", 'M', "models: entry 1: \"X\"Y\" is not 1..63 chars of"},
	{"operators", "models", "a=1;DROP", 'M', "models: entry 1: \"1;DROP\" is not"},
	{"operators", "models", "@256", 'R', "models: \"aaaa"},
	{"status", "interval_s", "x", 'M', "interval_s: \"x\" is not a number (expected 0.1 to 10)"},
	{"status", "interval_s", "11", 'R', "interval_s: 11 is out of range (expected 0.1 to 10)"},
	{"test", "hooks", "maybe", 'M', "hooks: \"maybe\" is not a boolean (expected true or false)"},
	{"test", "build_delay_ms", "slow", 'M', "build_delay_ms: \"slow\" is not a number"},
	{"test", "build_delay_ms", "1001", 'R',
	 "build_delay_ms: 1001 is out of range (expected 0 to 1000)"},
};

Test(config, every_key_refuses_bad_values)
{
	size_t n;
	const hav_config_key *k = hav_config_keys(&n);
	char value[300], text[400], err[512], want[600];

	for (size_t i = 0; i < n; i++) {
		int m = 0, r = 0;
		for (size_t j = 0; j < sizeof bad / sizeof bad[0]; j++)
			if (!strcmp(bad[j].section, k[i].section) && !strcmp(bad[j].key, k[i].name))
				bad[j].kind == 'M' ? m++ : r++;
		cr_expect(m > 0, "[%s] %s: no malformed value tried", k[i].section, k[i].name);
		cr_expect(r > 0 || k[i].type == HAV_CONF_BOOL || k[i].type == HAV_CONF_CHOICE,
			  "[%s] %s: no out-of-range value tried", k[i].section, k[i].name);
	}
	for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
		hav_config c, c0;
		const char *v = bad[i].value;
		if (*v == '@') {
			size_t len = (size_t)atoi(v + 1);
			memset(value, 'a', len);
			value[len] = '\0';
			v = value;
		}
		snprintf(text, sizeof text, "[%s]\n\n%s = %s\n", bad[i].section, bad[i].key, v);
		const char *p = write_file(text);
		hav_config_default(&c);
		c0 = c;
		cr_assert_eq(hav_config_load(&c, p, err, sizeof err), -EINVAL, "[%s] %s = %s",
			     bad[i].section, bad[i].key, bad[i].value);
		/* a value too long for a line of libinih (198 characters) is refused as a line */
		if (strlen(text) > 200)
			snprintf(want, sizeof want, "%s:3: line longer than 198 characters", p);
		else
			snprintf(want, sizeof want, "%s:3: %s", p, bad[i].expect);
		cr_assert(!strncmp(err, want, strlen(want)), "got \"%s\", want \"%s...\"", err, want);
		cr_assert_eq(memcmp(&c, &c0, sizeof c), 0, "a failed load changes nothing");
		unlink(p);
		/* the same value set directly (the command line's way) */
		cr_assert_eq(hav_config_set(&c, bad[i].section, bad[i].key, v, err, sizeof err),
			     -EINVAL);
		cr_assert(!strncmp(err, bad[i].expect, strlen(bad[i].expect)), "got \"%s\", want \"%s\"",
			  err, bad[i].expect);
		cr_assert_eq(memcmp(&c, &c0, sizeof c), 0, "a refused value changes nothing");
	}
}

Test(config, errors_name_file_line_and_key)
{
	static const struct { const char *text, *expect; } cases[] = {
		{"[daemon]\ncolour = red\n", ":2: colour: unknown key in section [daemon]"},
		{"[rt]\nperiod_ms = 2\n[sim]\nperiod_ms = 2\n",
		 ":4: period_ms: unknown key in section [sim]"},
		{"device_id = x\n", ":1: device_id: unknown key in section []"},
		{"[daemon]\nthis line is not ini\n", ":2: not an INI line"},
		{"[sim]\nscenario = \n", ":2: scenario: \"\" must be"},
		/* a CR of the file is shown, not sent to the terminal (found by tests/fuzz) */
		{"[daemon]\ndevice_id = a\rb\n", ":2: device_id: \"a\\rb\" is not"},
		{"[dae\rmon]\nx = 1\n", ":2: x: unknown key in section [dae\\x0dmon]"},
	};
	char err[256], want[300];

	for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
		hav_config c;
		const char *p = write_file(cases[i].text);
		hav_config_default(&c);
		hav_config c0 = c;
		cr_assert_eq(hav_config_load(&c, p, err, sizeof err), -EINVAL, "case %zu", i);
		snprintf(want, sizeof want, "%s%s", p, cases[i].expect);
		cr_assert(!strncmp(err, want, strlen(want)), "case %zu: got \"%s\", want \"%s...\"", i,
			  err, want);
		cr_assert_eq(memcmp(&c, &c0, sizeof c), 0, "a failed load changes nothing");
		unlink(p);
	}
	hav_config c;
	hav_config_default(&c);
	cr_assert(hav_config_load(&c, "/nonexistent.conf", err, sizeof err) < 0);
	cr_assert(strstr(err, "/nonexistent.conf"), "%s", err);
}

/* Files that are not configuration files, refused with one line naming them (found by a
 * review: a directory was "configuration ok", a FIFO hung the load, and so havd's start or
 * its main loop on SIGHUP). */
Test(config, only_a_regular_file_loads)
{
	/* a hang is a failure (SIGALRM), in seconds not at the binary's limit: not Criterion's
	 * .timeout, whose request boxfort leaks (LeakSanitizer in make asan, tests/run.sh) */
	alarm(10);
	char dir[64] = "/tmp/havconfdir.XXXXXX", fifo[96], link[96], flink[96], err[256];
	char want[160];
	const char *good = write_file("[daemon]\nlog_level = debug\n");
	const struct { const char *path, *expect; } cases[] = {
		{dir, ": a directory, not a regular file"},
		{fifo, ": a FIFO, not a regular file"},
		/* a link is followed (configuration under /etc often is one), to what it names */
		{flink, ": a FIFO, not a regular file"},
		{"/dev/null", ": a character device, not a regular file"},
		/* a regular file whose read(2) fails (EIO at offset 0): an error, not an empty file */
		{"/proc/self/mem", ":1: cannot read: "},
	};

	cr_assert(mkdtemp(dir));
	snprintf(fifo, sizeof fifo, "%s/fifo.conf", dir);
	snprintf(link, sizeof link, "%s/link.conf", dir);
	snprintf(flink, sizeof flink, "%s/flink.conf", dir);
	cr_assert_eq(mkfifo(fifo, 0600), 0);
	cr_assert_eq(symlink(good, link), 0);
	cr_assert_eq(symlink(fifo, flink), 0);
	for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
		hav_config c;
		hav_config_default(&c);
		hav_config c0 = c;
		cr_assert(hav_config_load(&c, cases[i].path, err, sizeof err) < 0, "%s loaded",
			  cases[i].path);
		snprintf(want, sizeof want, "%s%s", cases[i].path, cases[i].expect);
		cr_assert(!strncmp(err, want, strlen(want)), "got \"%s\", want \"%s...\"", err, want);
		cr_assert_eq(memcmp(&c, &c0, sizeof c), 0, "a failed load changes nothing");
	}
	hav_config c;
	hav_config_default(&c);
	cr_assert_eq(hav_config_load(&c, link, err, sizeof err), 0, "a link to a file: %s", err);
	cr_assert_eq(c.log_level, HAV_LOG_DEBUG);
	unlink(fifo);
	unlink(link);
	unlink(flink);
	rmdir(dir);
	unlink(good);
}

/* Text that libinih would read otherwise than it is written, refused at its line. */
Test(config, nul_bytes_and_continuation_lines_are_refused)
{
	/* the text and its length: a NUL of it is written too */
#define TEXT(t) t, sizeof t - 1
	static const struct { const char *text; size_t len; const char *expect; } cases[] = {
		/* fgets and inih saw "adaptive" and dropped the rest */
		{TEXT("[absorber]\nmode = adaptive\0junk\n"), ":2: a NUL byte in the line"},
		{TEXT("[daemon]\n\0\n"), ":2: a NUL byte in the line"},
		/* inih's multiline mode made the value "def" */
		{TEXT("[daemon]\ndevice_id = abc\n  def\n"), ":3: a continuation line"},
		{TEXT("[daemon]\nlog_level = info\n\t[absorber]\nmode = off\n"),
		 ":3: a continuation line"},
		{TEXT("[daemon]\nlog_level = info\n; c\n\n    sim = off\n"), ":5: a continuation line"},
		/* the first problem is reported, not a later one */
		{TEXT("[daemon]\nthis line is not ini\n  x\n"), ":2: not an INI line"},
		{TEXT("[daemon]\ncolour = red\n  x\n"), ":2: colour: unknown key"},
		{TEXT("[daemon]\nthis line is not ini\ncolour = red\n"), ":2: not an INI line"},
	};
#undef TEXT
	char err[256], want[300];

	for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
		char path[64] = "/tmp/havconf.XXXXXX";
		size_t len = cases[i].len;
		int fd = mkstemp(path);
		hav_config c;

		cr_assert(fd >= 0);
		cr_assert_eq(write(fd, cases[i].text, len), (ssize_t)len);
		close(fd);
		hav_config_default(&c);
		hav_config c0 = c;
		cr_assert_eq(hav_config_load(&c, path, err, sizeof err), -EINVAL, "case %zu", i);
		snprintf(want, sizeof want, "%s%s", path, cases[i].expect);
		cr_assert(!strncmp(err, want, strlen(want)), "case %zu: got \"%s\", want \"%s...\"", i,
			  err, want);
		cr_assert_eq(memcmp(&c, &c0, sizeof c), 0, "a failed load changes nothing");
		unlink(path);
	}
}

/* What inih reads as written stays accepted: an indented key right after its [section] (no
 * key to continue), indented comments, blank lines of spaces, CRLF line ends. */
Test(config, indentation_that_continues_nothing_loads)
{
	hav_config c;
	char err[256];
	const char *p = write_file("  [daemon]\n  log_level = debug\n  ; a comment\n   \n"
				   "[absorber]\n\tmode = manual\r\n# x\n\t# y\n[sim]\r\namplitude = 7\r\n");

	hav_config_default(&c);
	cr_assert_eq(hav_config_load(&c, p, err, sizeof err), 0, "%s", err);
	cr_assert_eq(c.log_level, HAV_LOG_DEBUG);
	cr_assert_str_eq(c.mode, "manual");
	HAV_CHECK_DELTA(c.sim_amplitude, 7, 0);
	unlink(p);
}

Test(config, reloadable_subset)
{
	hav_config a, b;

	hav_config_default(&a);
	hav_config_default(&b);
	b.log_level = HAV_LOG_DEBUG;
	b.rollover_min = 60;
	b.span_s = 0.5;
	snprintf(b.device_id, sizeof b.device_id, "other");
	b.save_interval_s = 60;
	b.detune = 0.9;
	hav_config_apply_reloadable(&a, &b);
	HAV_CHECK_DELTA(a.save_interval_s, 60, 0);
	HAV_CHECK_DELTA(a.detune, 0.0, 0, "the tuner's parameters need a restart");
	cr_assert_eq(a.log_level, HAV_LOG_DEBUG);
	cr_assert_eq(a.rollover_min, 60);
	HAV_CHECK_DELTA(a.span_s, 0.1, 0, "span needs a restart");
	cr_assert_str_eq(a.device_id, "sim-0");
}

/* Exactly the keys marked reload are copied by hav_config_apply_reloadable, field by field. */
Test(config, reload_copies_the_marked_keys)
{
	static const char *const reload[] = {"log_level", "flush_interval_s", "rollover",
					     "amplitude", "f_op_hz", "save_interval_s", "interval_s",
					     "trigger", "trigger_floor", "declared", "models"};
	size_t n;
	const hav_config_key *k = hav_config_keys(&n);
	hav_config a, b;
	char err[256];

	hav_config_default(&a);
	hav_config_default(&b);
	for (size_t i = 0; i < sizeof every_key / sizeof every_key[0]; i++)
		cr_assert_eq(hav_config_set(&b, every_key[i].section, every_key[i].key,
					    every_key[i].value, err, sizeof err), 0, "%s", err);
	hav_config_apply_reloadable(&a, &b);
	for (size_t i = 0; i < n; i++) {
		int want = 0;
		for (size_t j = 0; j < sizeof reload / sizeof reload[0]; j++)
			want |= !strcmp(k[i].name, reload[j]);
		cr_assert_eq(!!(k[i].flags & HAV_CONF_RELOAD), want, "[%s] %s", k[i].section,
			     k[i].name);
		cr_assert_eq(!memcmp((char *)&a + k[i].offset, (char *)&b + k[i].offset, k[i].size),
			     want, "[%s] %s: %s", k[i].section, k[i].name,
			     want ? "reloaded but not copied" : "copied but needs a restart");
	}
}

/* [absorber] detune = auto is the least-|T| target (0), a number the fixed ratio */
Test(config, detune_auto)
{
	hav_config c;
	char err[256];
	hav_config_default(&c);
	cr_assert_eq(hav_config_load(&c, write_file("[absorber]\ndetune = 0.95\n"), err, sizeof err),
		     0, "%s", err);
	HAV_CHECK_DELTA(c.detune, 0.95, 0);
	cr_assert_eq(hav_config_load(&c, write_file("[absorber]\ndetune = auto\n"), err, sizeof err),
		     0, "%s", err);
	HAV_CHECK_DELTA(c.detune, 0.0, 0);
}

/* --- systemd/havd.conf and man/havd.conf.5 held to the key table (run from the project root) */

static FILE *open_doc(const char *path)
{
	FILE *f = fopen(path, "r");
	cr_assert_not_null(f, "%s (run the test from the project root)", path);
	return f;
}

static void chomp(char *s)
{
	s[strcspn(s, "\n")] = '\0';
}

static void no_environment(void)
{
	unsetenv("HAV_STATE_DIR");
	unsetenv("HAV_RUNTIME_DIR");
	unsetenv("HAV_TOPIC_PREFIX");
}

/* A key line of the example file, "key = value" or "# key = value": 1 and its parts, else 0. */
static int conf_key_line(char *line, int *commented, char **key, char **value)
{
	char *p = line, *eq;

	*commented = *p == '#';
	if (*commented && *++p == ' ')
		p++;
	if (!(eq = strstr(p, " = ")) || strspn(p, "abcdefghijklmnopqrstuvwxyz_") != (size_t)(eq - p) ||
	    eq == p)
		return 0;
	*eq = '\0';
	*key = p;
	*value = eq + 3;
	return 1;
}

Test(config, example_file_shows_every_key_with_its_default)
{
	const char *path = "systemd/havd.conf";
	size_t n;
	const hav_config_key *k0 = hav_config_keys(&n);
	int seen[64] = {0}, ln = 0, commented;
	char line[512], sec[32] = "", err[256], *key, *value;
	hav_config d, c;
	FILE *f = open_doc(path);

	no_environment();
	hav_config_default(&d);
	cr_assert_leq(n, 64u);
	while (fgets(line, sizeof line, f)) {
		ln++;
		chomp(line);
		if (line[0] == '[') {
			cr_assert_eq(sscanf(line, "[%31[^]]]", sec), 1, "%s:%d", path, ln);
			continue;
		}
		if (!conf_key_line(line, &commented, &key, &value))
			continue;
		const hav_config_key *k = hav_config_key_find(sec, key);
		cr_expect(k, "%s:%d: [%s] %s is not a key of daemon/config.c", path, ln, sec, key);
		if (!k)
			continue;
		seen[k - k0]++;
		if (!commented) {
			cr_expect(!k->env, "%s:%d: %s must be commented: set, it overrides $%s", path,
				  ln, key, k->env);
			cr_expect_str_eq(value, k->def, "%s:%d: %s = %s, but its default is \"%s\"",
					 path, ln, key, value, k->def);
		} else if (*k->def) {
			cr_expect_str_eq(value, k->def, "%s:%d: # %s = %s, but its default is \"%s\"",
					 path, ln, key, value, k->def);
		} else {
			c = d;
			cr_expect_eq(hav_config_set(&c, sec, key, value, err, sizeof err), 0,
				     "%s:%d: the example value is refused: %s", path, ln, err);
		}
	}
	fclose(f);
	for (size_t i = 0; i < n; i++)
		cr_expect_eq(seen[i], 1, "%s: [%s] %s appears %d times (once, commented or not)",
			     path, k0[i].section, k0[i].name, seen[i]);
	c = d;
	cr_assert_eq(hav_config_load(&c, path, err, sizeof err), 0, "%s", err);
	cr_assert_eq(memcmp(&c, &d, sizeof c), 0, "%s sets something other than the defaults", path);
}

/* roff text as read: font escapes dropped, \- and \e read as - and \, \& dropped */
static void unroff(const char *in, char *out, size_t n)
{
	size_t o = 0;

	for (; *in && o + 1 < n; in++) {
		if (*in != '\\') {
			out[o++] = *in;
			continue;
		}
		if (!*++in)
			break;
		if (*in == 'f' && in[1])
			in++;
		else if (*in == '-')
			out[o++] = '-';
		else if (*in == 'e')
			out[o++] = '\\';
		else if (*in != '&')
			out[o++] = *in;
	}
	out[o] = '\0';
}

/* The man page's tag line of a key: "name = type (form; default D[; environment E][; reload])" */
static void man_tag(const hav_config_key *k, char *buf, size_t n)
{
	char form[128];

	snprintf(buf, n, "%s = %s (%s; default %s%s%s%s)", k->name, hav_config_type_name(k->type),
		 hav_config_key_form(k, form, sizeof form), *k->def ? k->def : "empty",
		 k->env ? "; environment " : "", k->env ? k->env : "",
		 k->flags & HAV_CONF_RELOAD ? "; reload" : "");
}

Test(config, man_page_shows_every_key_as_the_table)
{
	const char *path = "man/havd.conf.5";
	size_t n, elen = 0;
	const hav_config_key *k0 = hav_config_keys(&n);
	int seen[64] = {0}, ln = 0, in_keys = 0, tag = 0, in_ex = 0;
	char line[512], text[512], want[512], sec[32] = "", example[2048] = "", err[256];
	FILE *f = open_doc(path);

	while (fgets(line, sizeof line, f)) {
		ln++;
		chomp(line);
		if (!strncmp(line, ".SH", 3)) {
			in_keys = !strcmp(line, ".SH KEYS");
			sec[0] = '\0';
		} else if (in_keys && !strncmp(line, ".SS", 3)) {
			cr_assert_eq(sscanf(line, ".SS \"[%31[^]]]\"", sec), 1, "%s:%d", path, ln);
		} else if (!strcmp(line, ".EX") || !strcmp(line, ".EE")) {
			in_ex = line[2] == 'X';
		} else if (in_ex) {
			unroff(line, text, sizeof text);
			elen += (size_t)snprintf(example + elen, sizeof example - elen, "%s\n", text);
			cr_assert_lt(elen, sizeof example);
		} else if (tag && in_keys) {
			unroff(line, text, sizeof text);
			text[strcspn(text, " ")] = '\0';
			const hav_config_key *k = hav_config_key_find(sec, text);
			cr_expect(k, "%s:%d: [%s] %s is not a key of daemon/config.c", path, ln, sec,
				  text);
			if (k) {
				seen[k - k0]++;
				man_tag(k, want, sizeof want);
				unroff(line, text, sizeof text);
				cr_expect_str_eq(text, want, "%s:%d: [%s] %s: \"%s\", the table says \"%s\"",
						 path, ln, sec, k->name, text, want);
			}
		}
		tag = !strcmp(line, ".TP");
	}
	fclose(f);
	for (size_t i = 0; i < n; i++)
		cr_expect_eq(seen[i], 1, "%s: [%s] %s is documented %d times (once under KEYS)",
			     path, k0[i].section, k0[i].name, seen[i]);
	cr_assert_gt(elen, 0, "%s has an EXAMPLE (.EX ... .EE)", path);
	hav_config c;
	const char *p = write_file(example);
	hav_config_default(&c);
	cr_assert_eq(hav_config_load(&c, p, err, sizeof err), 0, "the EXAMPLE: %s", err);
	unlink(p);
}

/* A device's model from the list: spaces around entries trimmed, inside kept; the first entry
 * of a device wins; a model over 63 characters is refused; a lookup of a bad list fails. */
Test(config, model_lookup)
{
	char m[HAV_CONFIG_MODEL_MAX + 1] = "untouched", err[160], long_list[200];

	cr_assert_eq(hav_config_model(" d1 = Atlas Copco RH 572E ,d2=Hilti TE 1000-AVR, d1=X", "d1",
				      m, err, sizeof err), 1);
	cr_assert_str_eq(m, "Atlas Copco RH 572E");
	cr_assert_eq(hav_config_model("d1=A, d2=Hilti TE 1000-AVR", "d2", m, err, sizeof err), 1);
	cr_assert_str_eq(m, "Hilti TE 1000-AVR");
	snprintf(m, sizeof m, "untouched");
	cr_assert_eq(hav_config_model("d1=A", "d3", m, err, sizeof err), 0);
	cr_assert_str_eq(m, "untouched");
	cr_assert_eq(hav_config_model("", "d3", m, err, sizeof err), 0);
	snprintf(long_list, sizeof long_list, "d1=%064d", 7);
	cr_assert_eq(hav_config_model(long_list, "d1", m, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "models: entry 1:"), "%s", err);
	snprintf(long_list, sizeof long_list, "d1=%063d", 7);
	cr_assert_eq(hav_config_model(long_list, "d1", m, err, sizeof err), 1);
	cr_assert_eq(strlen(m), 63u);
	/* a newline or a tab inside a model would forge a log line or a CSV row */
	cr_assert_eq(hav_config_model("d1=A\nB", "d1", m, err, sizeof err), -EINVAL);
	cr_assert_eq(hav_config_model("d1=A\tB", "d1", m, err, sizeof err), -EINVAL);
}

/* A value set the command line's way (--state-dir, --dds-domain) or from the environment is
 * quoted in its message: a control byte is shown, a long value cut marked. */
Test(config, a_refused_value_is_quoted)
{
	static const struct { const char *section, *key, *value, *expect; } cases[] = {
		{"dds", "domain", "1\r2", "domain: \"1\\x0d2\" is not an integer"},
		{"daemon", "log_level", "x\033[2J", "log_level: \"x\\x1b[2J\" is unknown"},
		{"rt", "lock_memory", "\xc2\x9b", "lock_memory: \"\\xc2\\x9b\" is not a boolean"},
		{"dose", "rollover", "7:00\n", "rollover: \"7:00\\x0a\" is not a local time"},
	};
	char err[512];
	hav_config c;

	hav_config_default(&c);
	for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
		cr_assert_eq(hav_config_set(&c, cases[i].section, cases[i].key, cases[i].value, err,
					    sizeof err), -EINVAL, "case %zu", i);
		cr_assert(strstr(err, cases[i].expect) == err, "case %zu: \"%s\"", i, err);
	}
	char longv[400];
	memset(longv, 'a', sizeof longv - 1);
	longv[sizeof longv - 1] = '\0';
	cr_assert_eq(hav_config_set(&c, "daemon", "state_dir", longv, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "...\" must be 1..255 characters"), "%s", err);
	cr_assert_lt(strlen(err), 250);
}
