// SPDX-License-Identifier: MIT
// Tests of havacq's calibration check: a synthetic reference exciter (159.2 Hz, 10 m/s^2
// r.m.s.) read 3 % high passes, 12 % high fails; frequency, the correction; the record.
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <criterion/criterion.h>

#include "support/check.h"
#include "../clients/havacq/havacq.h"

/* An exciter's output as a sensor reads it: gain x the reference, 1 % second harmonic, a DC
 * offset and uniform noise of 0.05 m/s^2 r.m.s. (a MEMS sensor's floor at this bandwidth). */
static float *exciter(double fs, double seconds, double hz, double rms, size_t *n)
{
	unsigned seed = 11;
	*n = (size_t)(fs * seconds);
	float *x = malloc(*n * sizeof *x);
	cr_assert_not_null(x);
	for (size_t i = 0; i < *n; i++) {
		double t = (double)i / fs, a = rms * sqrt(2.0);
		double noise = ((double)rand_r(&seed) / RAND_MAX - 0.5) * 0.05 * sqrt(12.0);
		x[i] = (float)(a * sin(2 * M_PI * hz * t + 0.3) + 0.01 * a * sin(4 * M_PI * hz * t) +
			       0.2 + noise);
	}
	return x;
}

static void check_at(double gain, double fs, int pass)
{
	acq_calib_result r;
	char err[200];
	size_t n;
	float *x = exciter(fs, 5.0, 159.2, 10.0 * gain, &n);

	cr_assert_eq(acq_calib_measure(x, n, fs, 159.2, 10.0, 5.0, 1.0, &r, err, sizeof err), 0,
		     "%s", err);
	/* the fit's error with this noise over 5 s: far below 0.01 % in level, 1e-4 Hz */
	HAV_CHECK_DELTA(r.deviation_pct, (gain - 1.0) * 100.0, 0.01);
	HAV_CHECK_DELTA(r.f_hz, 159.2, 1e-3);
	HAV_CHECK_DELTA(r.level, 10.0 * gain, 1e-3);
	HAV_CHECK_DELTA(r.correction, 1.0 / gain, 1e-4);
	HAV_CHECK_DELTA(r.freq_dev_pct, 0.0, 1e-3);
	cr_assert_eq(r.pass, pass, "gain %.2f: pass %d", gain, r.pass);
	free(x);
}

Test(acq_calib, plus_3_percent_passes)
{
	check_at(1.03, 48000.0, 1);
	check_at(1.03, 6400.0, 1);
}

Test(acq_calib, plus_12_percent_fails)
{
	check_at(1.12, 48000.0, 0);
	check_at(1.12, 6400.0, 0);
}

Test(acq_calib, wrong_frequency_fails)
{
	acq_calib_result r;
	char err[200];
	size_t n;
	float *x = exciter(8000.0, 5.0, 165.0, 10.0, &n);

	cr_assert_eq(acq_calib_measure(x, n, 8000.0, 159.2, 10.0, 5.0, 1.0, &r, err, sizeof err),
		     0, "%s", err);
	HAV_CHECK_DELTA(r.f_hz, 165.0, 1e-3);
	cr_assert_eq(r.pass, 0);
	free(x);
}

Test(acq_calib, no_sine_is_an_error)
{
	acq_calib_result r;
	char err[200] = "";
	float z[8000] = {0};

	cr_assert_eq(acq_calib_measure(z, 8000, 8000.0, 159.2, 10.0, 5.0, 1.0, &r, err, sizeof err),
		     -EINVAL);
	cr_assert(err[0]);
}

Test(acq_calib, record_appends_one_json_line)
{
	acq_config c;
	acq_calib_result r = {.f_hz = 159.21, .level = 10.3, .deviation_pct = 3.0, .pass = 1,
			      .correction = 1 / 1.03};
	char dir[] = "/tmp/havacq-cal.XXXXXX", path[300], err[200], line[1024], cmd[300];
	FILE *f;
	int lines = 0;

	cr_assert_not_null(mkdtemp(dir));
	memset(&c, 0, sizeof c);
	snprintf(c.state_dir, sizeof c.state_dir, "%s/sub", dir);
	strcpy(c.device_id, "drill-7");
	strcpy(c.axis, "z");
	c.ref_hz = 159.2, c.ref_level = 10.0, c.tolerance_pct = 5.0;
	for (int i = 0; i < 2; i++)
		cr_assert_eq(acq_calib_record(&c, &r, "[alsa] sensitivity", 0.00101, path, sizeof path,
					      err, sizeof err), 0, "%s", err);
	cr_assert(strstr(path, "/sub/calibration-drill-7.jsonl"), "%s", path);
	cr_assert_not_null(f = fopen(path, "r"));
	while (fgets(line, sizeof line, f)) {
		lines++;
		cr_assert(strstr(line, "\"device_id\":\"drill-7\""), "%s", line);
		cr_assert(strstr(line, "\"axis\":\"z\""), "%s", line);
		cr_assert(strstr(line, "\"deviation_pct\":3,"), "%s", line);
		cr_assert(strstr(line, "\"pass\":true"), "%s", line);
	}
	fclose(f);
	cr_assert_eq(lines, 2);
	/* an unwritable directory: an error naming it */
	strcpy(c.state_dir, "/proc/no/such");
	cr_assert_lt(acq_calib_record(&c, &r, "x", 1.0, path, sizeof path, err, sizeof err), 0);
	cr_assert(strstr(err, "/proc/no/such"), "%s", err);
	snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
	cr_assert_eq(system(cmd), 0);
}
