// SPDX-License-Identifier: MIT
// Tests of common/recording: writer -> reader round trips in CSV, WAV and FLAC, channel
// maps and names, and malformed input.
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <criterion/criterion.h>

#include "support/check.h"
#include "recording.h"

static char dir[64];

static void setup(void)
{
	strcpy(dir, "/tmp/havrec.XXXXXX");
	cr_assert_not_null(mkdtemp(dir));
}

static void teardown(void)
{
	char cmd[128];
	snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
	cr_assert_eq(system(cmd), 0);
}

static void round_trip(const char *name, double fs, double tol)
{
	char path[128], err[256];
	const int chans[6] = { 0, 1, 2, 3, 4, 5 };
	const size_t n = 5000;
	float *fr = malloc(n * HAV_CH_COUNT * sizeof *fr);
	/* room for the last 777-frame request: libsndfile may fill all it was asked for */
	float *back = malloc((n + 777) * HAV_CH_COUNT * sizeof *back);
	for (size_t i = 0; i < n * HAV_CH_COUNT; i++)
		fr[i] = (float)(300.0 * sin(0.001 * (double)i * (double)(i % 7 + 1)));
	snprintf(path, sizeof path, "%s/%s", dir, name);
	hav_recording_writer *w = hav_recording_writer_open(path, fs, chans, 6, 1000, err, sizeof err);
	cr_assert_not_null(w, "%s", err);
	cr_assert_eq(hav_recording_writer_write(w, fr, 1234), 0);
	cr_assert_eq(hav_recording_writer_write(w, fr + 1234 * HAV_CH_COUNT, n - 1234), 0);
	cr_assert_eq(hav_recording_writer_close(w), 0);
	hav_recording *r = hav_recording_open(path, NULL, err, sizeof err);
	cr_assert_not_null(r, "%s", err);
	const hav_recording_info *in = hav_recording_info_get(r);
	HAV_CHECK_REL(in->fs_hz, fs, 1e-6);
	cr_assert_eq(in->n_present, 6);
	size_t got = 0;
	ssize_t k;
	while ((k = hav_recording_read(r, back + got * HAV_CH_COUNT, 777, err, sizeof err)) > 0)
		got += (size_t)k;
	cr_assert_eq(k, 0, "%s", err);
	cr_assert_eq(got, n);
	for (size_t i = 0; i < n * HAV_CH_COUNT; i++)
		HAV_CHECK_DELTA(back[i], fr[i], tol, "%s sample %zu", name, i);
	hav_recording_close(r);
	free(fr);
	free(back);
}

TestSuite(recording, .init = setup, .fini = teardown);

Test(recording, csv_round_trip) { round_trip("a.csv", 7161.458, 1e-4); }
Test(recording, float_wav_round_trip) { round_trip("a.wav", 10000, 0); }
/* FLAC is 24-bit integer: the writer stores full scale (1000 m/s^2) in the comment and the
 * reader applies it; quantisation 1000/2^23 m/s^2 */
Test(recording, flac_round_trip_with_scale_tag) { round_trip("a.flac", 12800, 2e-4); }

Test(recording, channel_names_and_maps)
{
	int map[8];
	char err[256];
	cr_assert_str_eq(hav_channel_name(HAV_CH_BODY_Z), "body_z");
	cr_assert_eq(hav_channel_from_name("body_y"), HAV_CH_BODY_Y);
	cr_assert_eq(hav_channel_from_name("w"), -1);
	/* an axis is a handle channel's name: body_x, an upper case or a padded name is not */
	cr_assert_eq(hav_axis_from_name("x"), 0);
	cr_assert_eq(hav_axis_from_name("y"), 1);
	cr_assert_eq(hav_axis_from_name("z"), 2);
	cr_assert_eq(hav_axis_from_name("body_x"), -1);
	cr_assert_eq(hav_axis_from_name("pressure"), -1);
	cr_assert_eq(hav_axis_from_name("X"), -1);
	cr_assert_eq(hav_axis_from_name("z "), -1);
	cr_assert_eq(hav_axis_from_name(""), -1);
	cr_assert_eq(hav_channel_map_parse("z,-,x", map, 8, err, sizeof err), 3);
	cr_assert(map[0] == HAV_CH_Z && map[1] == -1 && map[2] == HAV_CH_X);
	cr_assert_eq(hav_channel_map_parse("x,x", map, 8, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "twice"));
	cr_assert_eq(hav_channel_map_parse("x,foo", map, 8, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "\"foo\""));
	cr_assert_eq(hav_channel_map_parse("-,-", map, 8, err, sizeof err), -EINVAL);
	cr_assert_eq(hav_channel_map_parse("x,y,z", map, 2, err, sizeof err), -EINVAL);
	cr_assert_eq(hav_channel_map_parse(NULL, map, 2, err, sizeof err), -EINVAL);
}

static void write_file(const char *name, const char *text, char *path, size_t n)
{
	snprintf(path, n, "%s/%s", dir, name);
	FILE *f = fopen(path, "w");
	fputs(text, f);
	fclose(f);
}

Test(recording, malformed_csv_names_line_and_column)
{
	char path[128], err[256];
	float fr[6 * 8];
	write_file("bad.csv", "t,x,z\n0,1,2\n0.001,3,x7\n", path, sizeof path);
	hav_recording *r = hav_recording_open(path, NULL, err, sizeof err);
	cr_assert_null(r, "the bad row is within the look-ahead, so open reports it");
	cr_assert(strstr(err, "bad.csv:3: column \"z\": \"x7\" is not a number"), "%s", err);
	/* beyond the look-ahead, read reports it */
	char *big = malloc(2000 * 32 + 64), *p = big;
	p += sprintf(p, "x\n");
	for (int i = 0; i < 2000; i++)
		p += sprintf(p, "%d\n", i);
	sprintf(p, "oops\n");
	write_file("late.csv", big, path, sizeof path);
	free(big);
	hav_recording_opts o = { .fs_hz = 1000 };
	r = hav_recording_open(path, &o, err, sizeof err);
	cr_assert_not_null(r, "%s", err);
	ssize_t k;
	while ((k = hav_recording_read(r, fr, 8, err, sizeof err)) > 0)
		;
	cr_assert_eq(k, -EINVAL);
	cr_assert(strstr(err, "late.csv:2002: column \"x\": \"oops\""), "%s", err);
	hav_recording_close(r);
	cr_assert_null(hav_recording_open(NULL, NULL, err, sizeof err));
	cr_assert_eq(hav_recording_read(NULL, fr, 1, err, sizeof err), -EINVAL);
	hav_recording_close(NULL);
}

/* Issue 12, defect 9: a value that does not fit a float used to become inf in the frame, and
 * the whole file was then excluded as "nonfinite" with exit 0. */
Test(recording, out_of_range_values_are_input_errors)
{
	static const struct { const char *text, *want; } cases[] = {
		{ "t,x,y\n0,1,2\n0.001,1e39,2\n", "big.csv:3: column \"x\": \"1e39\" is out of range" },
		{ "t,x,y\n0,1,2\n0.001,1,-1e39\n", "big.csv:3: column \"y\": \"-1e39\" is out of range" },
		{ "t,body_z\n0,1\n0.001,3.5e38\n", "big.csv:3: column \"body_z\": \"3.5e38\" is out of range" },
		{ "t,x\n0,1\n1e309,1\n", "big.csv:3: column \"t\": \"1e309\" is out of range" },
		{ "t,x\n0,1\n0.001,-1e400\n", "big.csv:3: column \"x\": \"-1e400\" is out of range" },
		{ "t,x\n0,1\n0.001,inf\n", "big.csv:3: column \"x\": \"inf\" is not finite" },
		/* a CR inside a field or a name is shown, not sent to the terminal (tests/fuzz) */
		{ "t,x\n0,1\n0.001,4\r5\n", "big.csv:3: column \"x\": \"4\\x0d5\" is not a number" },
		{ "t,x\ry\n0,1\n", "big.csv:1: column \"x\\x0dy\": unknown column name" },
		/* a second t with white space around it: named trimmed (found by tests/fuzz) */
		{ "t,x, \r\rt\n0,1\n", "big.csv:1: column \"t\" appears twice" },
	};
	char path[128], err[256];
	for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
		write_file("big.csv", cases[i].text, path, sizeof path);
		err[0] = 0;
		cr_assert_null(hav_recording_open(path, NULL, err, sizeof err), "%s", cases[i].text);
		cr_assert(strstr(err, cases[i].want), "case %zu: %s", i, err);
	}
	/* the largest float and an underflow to zero are values */
	write_file("ok.csv", "t,x,y\n0,3.4e38,1e-400\n0.001,-3.4e38,1e-50\n", path, sizeof path);
	hav_recording *r = hav_recording_open(path, NULL, err, sizeof err);
	cr_assert_not_null(r, "%s", err);
	float fr[6 * 2];
	cr_assert_eq(hav_recording_read(r, fr, 2, err, sizeof err), 2);
	cr_assert_eq(fr[0], 3.4e38f);
	cr_assert_eq(fr[1], 0.0f);
	cr_assert_eq(fr[6], -3.4e38f);
	hav_recording_close(r);
	/* beyond the look-ahead, read reports it */
	char *big = malloc(2000 * 32 + 64), *p = big;
	p += sprintf(p, "x\n");
	for (int i = 0; i < 2000; i++)
		p += sprintf(p, "%d\n", i);
	sprintf(p, "1e39\n");
	write_file("late.csv", big, path, sizeof path);
	free(big);
	hav_recording_opts o = { .fs_hz = 1000 };
	r = hav_recording_open(path, &o, err, sizeof err);
	cr_assert_not_null(r, "%s", err);
	ssize_t k;
	while ((k = hav_recording_read(r, fr, 2, err, sizeof err)) > 0)
		;
	cr_assert_eq(k, -EINVAL);
	cr_assert(strstr(err, "late.csv:2002: column \"x\": \"1e39\" is out of range"), "%s", err);
	hav_recording_close(r);
}

Test(recording, scale_beyond_a_float_is_an_input_error)
{
	char path[128], err[256];
	const int chans[3] = { 0, 1, 2 };
	float fr[6 * 16] = { 0 };
	snprintf(path, sizeof path, "%s/s.flac", dir);
	hav_recording_writer *w = hav_recording_writer_open(path, 8000, chans, 3, 1e300, err,
							    sizeof err);
	cr_assert_not_null(w, "%s", err);
	cr_assert_eq(hav_recording_writer_write(w, fr, 16), 0);
	cr_assert_eq(hav_recording_writer_close(w), 0);
	cr_assert_null(hav_recording_open(path, NULL, err, sizeof err));
	cr_assert(strstr(err, "s.flac: comment \"hav-scale=\" 1e+300 is out of range"), "%s", err);
	hav_recording_opts o = { .scale = 1e39 };
	cr_assert_null(hav_recording_open(path, &o, err, sizeof err));
	cr_assert(strstr(err, "s.flac: --scale 1e+39 is out of range"), "%s", err);
	o.scale = 1000;
	hav_recording *r = hav_recording_open(path, &o, err, sizeof err);
	cr_assert_not_null(r, "%s", err);
	hav_recording_close(r);
}

Test(recording, writer_rejects_bad_arguments)
{
	char path[128], err[256];
	const int chans[2] = { 0, 7 };
	snprintf(path, sizeof path, "%s/w.wav", dir);
	cr_assert_null(hav_recording_writer_open(path, 0, chans, 1, 0, err, sizeof err));
	cr_assert_null(hav_recording_writer_open(path, 1000, chans, 0, 0, err, sizeof err));
	cr_assert_null(hav_recording_writer_open(path, 1000, chans, 2, 0, err, sizeof err));
	cr_assert(strstr(err, "slot 7"), "%s", err);
	cr_assert_null(hav_recording_writer_open(path, 1000.5, chans, 1, 0, err, sizeof err));
	cr_assert(strstr(err, "not an integer rate"), "%s", err);
	snprintf(path, sizeof path, "%s/w.zzz", dir);
	cr_assert_null(hav_recording_writer_open(path, 1000, chans, 1, 0, err, sizeof err));
	cr_assert(strstr(err, "unknown output format"), "%s", err);
	cr_assert_eq(hav_recording_writer_write(NULL, NULL, 0), -EINVAL);
	cr_assert_eq(hav_recording_writer_close(NULL), 0);
}
