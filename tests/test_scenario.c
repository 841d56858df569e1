// SPDX-License-Identifier: MIT
// Tests of the scenario loader: the installed set, malformed files, name resolution.
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <criterion/criterion.h>

#include "scenario.h"
#include "support/check.h"

static const char *standard[] = { "steady", "step", "wander-slow", "wander-fast", "startup",
				  "sweep-25-60", "demo" };

Test(scenario, standard_set_loads)
{
	for (size_t i = 0; i < sizeof standard / sizeof standard[0]; i++) {
		char path[512], err[256] = "";
		cr_assert_eq(hav_scenario_resolve(standard[i], NULL, path, sizeof path), 0, "%s",
			     standard[i]);
		hav_scenario s;
		hav_scenario_default(&s);
		cr_assert_eq(hav_scenario_load(path, &s, err, sizeof err), 0, "%s", err);
		cr_assert_str_eq(s.name, standard[i]);
		cr_assert(s.duration_s > 0.0);
		/* every scenario must be tunable at its nominal frequency or say why not */
		double p = hav_scenario_pressure_for(&s, s.drill.f_op_hz);
		cr_assert(p >= 0.0 && p <= s.twin.actuator.knee, "%s: %g Pa", standard[i], p);
	}
}

Test(scenario, values_reach_the_profile)
{
	char path[512], err[256] = "";
	hav_scenario s;
	hav_scenario_default(&s);
	cr_assert_eq(hav_scenario_resolve("demo", NULL, path, sizeof path), 0);
	cr_assert_eq(hav_scenario_load(path, &s, err, sizeof err), 0, "%s", err);
	HAV_CHECK_DELTA(s.drill.f_op_hz, 33.0, 0.0);
	HAV_CHECK_DELTA(s.drill.collar_ratio, 0.7, 0.0);
	cr_assert_eq(s.drill.n_steps, 1);
	HAV_CHECK_DELTA(s.drill.steps[0].t_s, 40.0, 0.0);
	HAV_CHECK_DELTA(s.drill.steps[0].ratio, 1.06, 0.0);
	HAV_CHECK_DELTA(s.twin.plant.stiffness, 168e3, 0.0);
	HAV_CHECK_DELTA(s.twin.sensor.full_scale, 2000.0, 0.0);
	HAV_CHECK_DELTA(s.perturb, 0.10, 0.0);
	cr_assert_eq(s.seed, 7u);
	cr_assert_eq(s.drill.seed, 7u);
	HAV_CHECK_DELTA(s.drill.noise_rms, 0.0, 0.0);
	HAV_CHECK_DELTA(s.twin.sensor.noise_rms, 0.5, 0.0);
	/* the passive pressure puts the nominal f_I on 33 Hz */
	double pa = hav_scenario_pressure_for(&s, 33.0);
	hav_plant_coeffs c;
	double ratio = hav_actuator_ratio(&s.twin.actuator, pa);
	cr_assert_eq(hav_plant_coeffs_at(&s.twin.plant, ratio, 33.0, 0.0, &c), 0);
	HAV_CHECK_REL(hav_plant_f_i(&c), 33.0, 1e-9);
}

static void write_tmp(char *path, const char *text)
{
	strcpy(path, "/tmp/hav_scn_XXXXXX");
	int fd = mkstemp(path);
	cr_assert(fd >= 0);
	FILE *f = fdopen(fd, "w");
	fputs(text, f);
	fclose(f);
}

static void expect_error(const char *text, const char *needle)
{
	char path[64], err[256] = "", want[128];
	write_tmp(path, text);
	hav_scenario s;
	hav_scenario_default(&s);
	cr_assert_eq(hav_scenario_load(path, &s, err, sizeof err), -EINVAL, "%s", text);
	snprintf(want, sizeof want, "%s:%s", path, needle);
	cr_assert(strstr(err, want) == err, "got \"%s\", want prefix \"%s\"", err, want);
	unlink(path);
}

Test(scenario, malformed_files)
{
	expect_error("[drill]\nramp = 3\nf_op = 3x3\n", "3: f_op: \"3x3\" is not a number");
	expect_error("[drill]\nbogus = 1\n", "2: bogus: unknown key in [drill]");
	expect_error("[plant]\nfluid = beer\n", "2: fluid: unknown fluid");
	expect_error("[plant]\ntype = C\n", "2: type: expected A or B");
	expect_error("[drill]\nsteps = 10-1.1\n", "2: steps: expected t_s:ratio");
	expect_error("[run]\nduration = -5\n", "2: duration:");
	expect_error("[drill]\njust a line\n", "2: not an INI line");
	/* a key given twice: the second would have won over the first a reader checked */
	expect_error("[drill]\nf_op = 33\nramp = 3\nf_op = 60\n",
		     "4: [drill] f_op: given again (first at line 2)");
	/* what libinih would misread (inifile.h), as in every configuration */
	expect_error("[drill]\nf_op = 33\n  60\n", "3: a continuation line");
	expect_error("[twin]\nworking_axis = w\n", "2: working_axis: expected x, y or z");
	/* values that parse but the models reject: one line naming the field */
	expect_error("[plant]\nport_diameter = 0.2\n", " port_diameter:");
	expect_error("[run]\nfs = 500\n", " fs:");
	expect_error("[drill]\nf_op = 0\n", " [drill]:");
	/* a CR of the file is shown, not sent to the terminal (found by tests/fuzz) */
	expect_error("[drill]\nharmoni\rs = 50\n", "2: harmoni\\x0ds: unknown key in [drill]");
	expect_error("[drill]\nf_op = 3\r3\n", "2: f_op: \"3\\x0d3\" is not a number");
}

/* A list longer than a line the INI reader takes (200 characters in Debian's libinih) is
 * refused at its line by the reader, never read cut as a shorter list; one that fits a line
 * but holds more values than the drill takes, at its key. */
Test(scenario, long_lists_refused)
{
	char text[600] = "[drill]\nharmonics = ", steps[600] = "[drill]\nsteps = ";
	for (int i = 0; i < 130; i++)
		strcat(text, i ? ",1" : "1");
	strcat(text, "\n");
	expect_error(text, "2: line longer than");
	for (int i = 0; i < 40; i++)
		strcat(steps, i ? ",  10:1.0" : "10:1.0");
	strcat(steps, "\n");
	expect_error(steps, "2: line longer than");
	expect_error("[drill]\nharmonics = 1,1,1,1,1,1,1,1,1,1,1,1,1\n",
		     "2: harmonics: more than 12 values");
	expect_error("[drill]\nsteps = 1:1,2:1,3:1,4:1,5:1,6:1,7:1,8:1,9:1\n", "2: steps: ");
}

Test(scenario, missing_and_resolution)
{
	char err[256], path[512];
	hav_scenario s;
	hav_scenario_default(&s);
	cr_assert_eq(hav_scenario_load("/nonexistent/x.ini", &s, err, sizeof err), -ENOENT);
	cr_assert(strstr(err, "/nonexistent/x.ini: cannot open"), "%s", err);
	/* a FIFO is refused at once, never waited on (fopen on one hung havsim) */
	char fifo[] = "/tmp/hav_scn_fifo_XXXXXX";
	cr_assert_not_null(mkdtemp(fifo));
	char fpath[64];
	snprintf(fpath, sizeof fpath, "%s/s.ini", fifo);
	cr_assert_eq(mkfifo(fpath, 0600), 0);
	alarm(10);
	cr_assert_eq(hav_scenario_load(fpath, &s, err, sizeof err), -EINVAL);
	alarm(0);
	cr_assert(strstr(err, ": a FIFO, not a regular file"), "%s", err);
	unlink(fpath);
	rmdir(fifo);
	cr_assert_eq(hav_scenario_resolve("no-such-scenario", NULL, path, sizeof path), -ENOENT);
	cr_assert_eq(hav_scenario_resolve("", NULL, path, sizeof path), -ENOENT);
	cr_assert_eq(hav_scenario_resolve(NULL, NULL, path, sizeof path), -ENOENT);
	cr_assert_eq(hav_scenario_resolve("scenarios/steady.ini", NULL, path, sizeof path), 0);
	setenv("HAV_SCENARIO_DIR", "scenarios", 1);
	cr_assert_eq(hav_scenario_resolve("step", NULL, path, sizeof path), 0);
	cr_assert_str_eq(path, "scenarios/step.ini");
	unsetenv("HAV_SCENARIO_DIR");
}
