// SPDX-License-Identifier: MIT
// Tests of havd's configuration: defaults, every section, and file:line: key: problem errors.
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <criterion/criterion.h>

#include "support/check.h"
#include "config.h"
#include "log.h"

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

Test(config, defaults_and_environment)
{
	hav_config c;

	setenv("HAV_STATE_DIR", "/tmp/s", 1);
	setenv("HAV_RUNTIME_DIR", "/tmp/r", 1);
	hav_config_default(&c);
	cr_assert_str_eq(c.state_dir, "/tmp/s");
	cr_assert_str_eq(c.runtime_dir, "/tmp/r");
	HAV_CHECK_DELTA(c.span_s, 0.1, 0);
	HAV_CHECK_DELTA(c.flush_interval_s, 1.0, 0);
	cr_assert_eq(c.socket_mode, 0660u);
	cr_assert_eq(c.sim, HAV_SIM_AUTO);
	cr_assert_str_eq(c.mode, "adaptive");
	HAV_CHECK_DELTA(c.pressure_pa, 400.0, 0);
	cr_assert_str_eq(c.sim_scenario, "");
	cr_assert_str_eq(c.plant, "");
	HAV_CHECK_DELTA(c.sim_perturb, 0.1, 0);
	cr_assert_eq(c.sim_seed, 1ull);
	HAV_CHECK_DELTA(c.detune, 0.0, 0, "auto: the least |T(f_op)|");
	HAV_CHECK_DELTA(c.save_interval_s, 5.0, 0);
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

Test(config, every_section_loads)
{
	const char *p = write_file(
		"; havd test config\n[daemon]\ndevice_id = drill-7\nlog_level = debug\nsim = force\n"
		"state_dir = /tmp/x\nruntime_dir = /tmp/y\n[dds]\ndomain = 7\ntopic_prefix = t1_\n"
		"[rt]\npriority = 20\nperiod_ms = 2\ncpu = 1\nlock_memory = no\n[pipeline]\n"
		"span_s = 0.05\n[ingest]\nmax_producers = 8\nsocket_mode = 0600\n[dose]\n"
		"flush_interval_s = 0.5\nrollover = 04:30\n[sim]\nfs_hz = 5000\namplitude = 12\n"
		"f_op_hz = 40\nscenario = startup\nperturb = 0.2\nseed = 42\n[absorber]\n"
		"mode = manual\npressure_pa = 3e5\nplant = /etc/havd/my-absorber.ini\n"
		"detune = 0.9\nsave_interval_s = 30\n[status]\n"
		"interval_s = 2\n[test]\nhooks = true\n");
	hav_config c;
	char err[256];

	hav_config_default(&c);
	cr_assert_eq(hav_config_load(&c, p, err, sizeof err), 0, "%s", err);
	unlink(p);
	cr_assert_str_eq(c.device_id, "drill-7");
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
	cr_assert_eq(c.rollover_min, 270);
	HAV_CHECK_DELTA(c.sim_fs_hz, 5000, 0);
	cr_assert_str_eq(c.mode, "manual");
	HAV_CHECK_DELTA(c.pressure_pa, 3e5, 0);
	cr_assert_str_eq(c.sim_scenario, "startup");
	HAV_CHECK_DELTA(c.sim_perturb, 0.2, 0);
	cr_assert_eq(c.sim_seed, 42ull);
	cr_assert_str_eq(c.plant, "/etc/havd/my-absorber.ini");
	HAV_CHECK_DELTA(c.detune, 0.9, 0);
	HAV_CHECK_DELTA(c.save_interval_s, 30, 0);
	HAV_CHECK_DELTA(c.status_interval_s, 2, 0);
	cr_assert_eq(c.test_hooks, 1);
}

Test(config, errors_name_file_line_and_key)
{
	static const struct { const char *text, *expect; } cases[] = {
		{"[rt]\n\nperiod_ms = 50\n", ":3: period_ms: 50 is out of range"},
		{"[daemon]\ndevice_id = a b\n", ":2: device_id: \"a b\" is not"},
		{"[pipeline]\nspan_s = fast\n", ":2: span_s: \"fast\" is not a number"},
		{"[daemon]\ncolour = red\n", ":2: colour: unknown key in section [daemon]"},
		{"[dose]\nrollover = 25:00\n", ":2: rollover: \"25:00\" is not a local time HH:MM"},
		{"[rt]\nlock_memory = perhaps\n", ":2: lock_memory: \"perhaps\" is not a boolean"},
		{"[daemon]\nthis line is not ini\n", ":2: syntax"},
		{"[absorber]\nmode = turbo\n", ":2: mode: \"turbo\" is unknown"},
		{"[ingest]\nsocket_mode = 0999\n", ":2: socket_mode"},
		{"[sim]\nperturb = 0.7\n", ":2: perturb: 0.7 is out of range (expected 0 to 0.5)"},
		{"[sim]\nseed = -3\n", ":2: seed: \"-3\" is not an unsigned integer"},
		{"[absorber]\ndetune = 1.5\n", ":2: detune: 1.5 is out of range"},
		{"[absorber]\ndetune = 0.5\n", ":2: detune: 0.5 is neither auto (0) nor in 0.8..1.1"},
		{"[absorber]\nsave_interval_s = 0\n", ":2: save_interval_s: 0 is out of range"},
		{"[sim]\nscenario = \n", ":2: scenario: \"\" must be"},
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
