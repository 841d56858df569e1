// SPDX-License-Identifier: MIT
// Tests of havacq's configuration: the key table (file and options), precedence of the
// command line, and malformed input named by file, line and key (or option).
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <criterion/criterion.h>

#include "support/check.h"
#include "../clients/havacq/havacq.h"

static char dir[64], conf[128];

static void setup(void)
{
	strcpy(dir, "/tmp/havacq-conf.XXXXXX");
	cr_assert_not_null(mkdtemp(dir));
	snprintf(conf, sizeof conf, "%s/a.conf", dir);
}

static void teardown(void)
{
	char cmd[128];
	snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
	cr_assert_eq(system(cmd), 0);
}

static void write_conf(const char *text)
{
	FILE *f = fopen(conf, "w");
	cr_assert_not_null(f);
	fputs(text, f);
	fclose(f);
}

/* load + finish with argv; rc of the first that fails */
static int load(acq_config *c, char *err, size_t errlen, int argc, ...)
{
	char *argv[32];
	va_list ap;
	int rc;

	argv[0] = "havacq";
	va_start(ap, argc);
	for (int i = 1; i < argc; i++)
		argv[i] = va_arg(ap, char *);
	va_end(ap);
	argv[argc] = NULL;
	optind = 1;
	memset(c, 0, sizeof *c);
	err[0] = 0;
	rc = acq_config_load(c, argc, argv, err, errlen);
	return rc ? rc : acq_config_finish(c, err, errlen);
}

TestSuite(acq_config, .init = setup, .fini = teardown);

Test(acq_config, file_then_options)
{
	acq_config c;
	char err[300];

	write_conf("[device]\nid = drill-7\nchannels = x,y,z,body_z\nrate = 48000\n"
		   "[alsa]\npcm = hw:1\nfull_scale_v = 10\nsensitivity = 0.001,0.001,0.002,0.001\n"
		   "[calibration]\nfactor = 1.01\naxis = y\n");
	cr_assert_eq(load(&c, err, sizeof err, 5, "--config", conf, "--pcm", "cap"), 0, "%s", err);
	cr_assert_str_eq(c.device_id, "drill-7");
	cr_assert_str_eq(c.pcm, "cap"); /* the option wins */
	cr_assert_eq(c.nmap, 4);
	cr_assert_eq(c.map[3], HAV_CH_BODY_Z);
	cr_assert_eq(c.nsens, 4);
	HAV_CHECK_DELTA(c.sens[2], 0.002, 0.0);
	HAV_CHECK_DELTA(acq_config_factor(&c, 3), 1.01, 0.0);
	cr_assert_eq(c.axis_slot, HAV_CH_Y);
	HAV_CHECK_DELTA(c.ref_hz, 159.2, 0.0); /* defaults from the table */
	HAV_CHECK_DELTA(c.ref_level, 10.0, 0.0);
	cr_assert_eq(c.timestamp, 1);
}

Test(acq_config, pressure_channel_and_iio)
{
	acq_config c;
	char err[300];

	cr_assert_eq(load(&c, err, sizeof err, 9, "--backend", "iio", "--iio", "adxl355",
			  "--device-id", "g-2", "--channels", "z,-,pressure"), 0, "%s", err);
	cr_assert_eq(c.backend, ACQ_BACKEND_IIO);
	cr_assert_eq(c.map[0], HAV_CH_Z);
	cr_assert_eq(c.map[1], -1);
	cr_assert_eq(c.map[2], HAV_CH_PRESSURE);
}

Test(acq_config, every_key_has_a_default_that_loads)
{
	const char *sec, *name, *opt, *def;
	size_t i;

	for (i = 0; acq_config_key(i, &sec, &name, &opt, &def) == 0; i++)
		cr_assert(sec && name && def, "key %zu", i);
	cr_assert_geq(i, 20);
}

static void bad(const char *text, const char *want, int argc, char *a1, char *a2)
{
	acq_config c;
	char err[300];
	int rc;

	if (text)
		write_conf(text);
	if (text)
		rc = argc ? load(&c, err, sizeof err, 5, "--config", conf, a1, a2)
			  : load(&c, err, sizeof err, 3, "--config", conf);
	else
		rc = load(&c, err, sizeof err, 3, a1, a2);
	cr_assert_eq(rc, -EINVAL, "%s: rc %d", want, rc);
	cr_assert(strstr(err, want), "expected \"%s\" in \"%s\"", want, err);
}

Test(acq_config, malformed_input_named)
{
	char line[160];

	snprintf(line, sizeof line, "a.conf:3: [device] rate");
	bad("[device]\nid = a\nrate = fast\n", line, 0, NULL, NULL);
	bad("[device]\nid = a\nbackend = usb\n", "a.conf:3: [device] backend", 0, NULL, NULL);
	bad("[device]\nid = a\nnosuch = 1\n", "a.conf:3", 0, NULL, NULL);
	bad("[nosection]\nid = a\n", "a.conf:2", 0, NULL, NULL);
	bad("[device]\nid = bad id!\n", "a.conf:2: [device] id", 0, NULL, NULL);
	bad("[device]\nid = a\nchannels = x,q\n[alsa]\nscale=1\n", "a.conf:3: [device] channels", 0,
	    NULL, NULL);
	bad("[device]\nid = a\n[alsa]\nscale = 1\n[calibration]\nfactor = 11\n",
	    "a.conf:6: [calibration] factor", 0, NULL, NULL);
	bad("[device]\nid = a\n[alsa]\nscale = 1\n", "--rate", 2, "--rate", "5");
	bad(NULL, "no device id", 0, "--scale", "1");
	bad(NULL, "--scale", 0, "--scale", "x");
	bad("[device]\nid = a\n", "alsa: no scale", 0, NULL, NULL);
	bad("[device]\nid = a\nbackend = iio\n", "iio: no device", 0, NULL, NULL);
	bad("[device]\nid = a\nbackend = iio\n[iio]\ndevice=0\n", "--scale: ALSA only", 2,
	    "--scale", "3");
	bad("[device]\nid = a\nchannels = x,y\n[alsa]\nfull_scale_v = 1\nsensitivity = 1,2,3\n",
	    "3 values for 2 channels", 0, NULL, NULL);
}

Test(acq_config, missing_file)
{
	acq_config c;
	char err[300];

	cr_assert_eq(load(&c, err, sizeof err, 3, "--config", "/nonexistent/h.conf"), -EINVAL);
	cr_assert(strstr(err, "/nonexistent/h.conf"), "%s", err);
}

/* man/havacq.conf.5 documents every key of the table, in its section, with its default
 * (run from the source tree, as tests/run.sh does) */
Test(acq_config, every_key_in_the_manual)
{
	const char *sec, *name, *opt, *def;
	FILE *f = fopen("man/havacq.conf.5", "r");
	static char page[65536];
	size_t len;

	if (!f)
		cr_skip_test("man/havacq.conf.5 not found from %s (run from the tree)", getcwd(page, 256));
	len = fread(page, 1, sizeof page - 1, f);
	fclose(f);
	page[len] = 0;
	for (size_t i = 0; acq_config_key(i, &sec, &name, &opt, &def) == 0; i++) {
		char head[64], item[160];
		snprintf(head, sizeof head, ".SS [%s]\n", sec);
		const char *s = strstr(page, head), *next;
		cr_assert_not_null(s, "no section %s in the page", head);
		next = strstr(s + 1, ".SS ");
		snprintf(item, sizeof item, ".TP\n.BR %s \" (default %s)\"\n", name, *def ? def : "empty");
		const char *at = strstr(s, item);
		cr_assert(at && (!next || at < next), "[%s] %s: no \"%s\" under its section", sec,
			  name, item);
	}
}

/* [sensor] model and mounting reach the stream's instrument; the sensitivity per handle axis
 * is the [alsa] sensitivity of the channel mapped to it, V -> mV per m/s^2 */
Test(acq_config, sensor_keys_and_the_instrument)
{
	hav_producer_instrument ins;
	acq_config c;
	char err[300];

	write_conf("[device]\nid = drill-7\nchannels = z,-,x,y\n"
		   "[alsa]\nfull_scale_v = 10\nsensitivity = 0.00103,0.005,0.00104,0.00102\n"
		   "[sensor]\nmodel = PCB 356A45 (ICP)\nmounting = adaptor\n");
	cr_assert_eq(load(&c, err, sizeof err, 3, "--config", conf), 0, "%s", err);
	cr_assert_str_eq(c.sensor_model, "PCB 356A45 (ICP)");
	cr_assert_eq(c.mounting, (uint32_t)HAV_SHM_MOUNT_ADAPTOR);
	acq_config_instrument(&c, c.map, c.nmap, &ins);
	cr_assert_str_eq(ins.sensor_model, "PCB 356A45 (ICP)");
	cr_assert_eq(ins.mounting, (unsigned)HAV_SHM_MOUNT_ADAPTOR);
	HAV_CHECK_REL(ins.sensitivity_mv[0], 1.04, 1e-12);
	HAV_CHECK_REL(ins.sensitivity_mv[1], 1.02, 1e-12);
	HAV_CHECK_REL(ins.sensitivity_mv[2], 1.03, 1e-12);
	/* the option wins; one sensitivity for all; an axis without a channel has none */
	write_conf("[device]\nid = drill-7\nchannels = x,y\n[alsa]\nfull_scale_v = 10\n"
		   "sensitivity = 0.01\n[sensor]\nmounting = stud\n");
	cr_assert_eq(load(&c, err, sizeof err, 5, "--config", conf, "--mounting", "magnet"), 0,
		     "%s", err);
	cr_assert_eq(c.mounting, (uint32_t)HAV_SHM_MOUNT_MAGNET);
	cr_assert_str_eq(c.sensor_model, "");
	acq_config_instrument(&c, c.map, c.nmap, &ins);
	HAV_CHECK_REL(ins.sensitivity_mv[0], 10.0, 1e-12);
	HAV_CHECK_REL(ins.sensitivity_mv[1], 10.0, 1e-12);
	cr_assert_eq(ins.sensitivity_mv[2], 0.0);
	/* a sensitivity given but --scale used for the measurement: none reported (it played
	 * no part in it) */
	write_conf("[device]\nid = drill-7\nchannels = x,y,z\n[alsa]\nfull_scale_v = 10\n"
		   "sensitivity = 0.001\n");
	cr_assert_eq(load(&c, err, sizeof err, 5, "--config", conf, "--scale", "500"), 0, "%s", err);
	acq_config_instrument(&c, c.map, c.nmap, &ins);
	cr_assert(ins.sensitivity_mv[0] == 0.0 && ins.sensitivity_mv[1] == 0.0 &&
		  ins.sensitivity_mv[2] == 0.0, "a sensitivity --scale overrode");
	/* by --scale: no sensitivity given, none reported; the default mounting is unknown */
	cr_assert_eq(load(&c, err, sizeof err, 5, "--device-id", "a", "--scale", "50"), 0, "%s",
		     err);
	cr_assert_eq(c.mounting, (uint32_t)HAV_SHM_MOUNT_UNKNOWN);
	int map3[3] = {HAV_CH_X, HAV_CH_Y, HAV_CH_Z};
	acq_config_instrument(&c, map3, 3, &ins);
	cr_assert(ins.sensitivity_mv[0] == 0.0 && ins.sensitivity_mv[1] == 0.0 &&
		  ins.sensitivity_mv[2] == 0.0);
	/* IIO: a digital sensor, no sensitivity, whatever [alsa] says */
	cr_assert_eq(load(&c, err, sizeof err, 11, "--backend", "iio", "--iio", "adxl355",
			  "--device-id", "g-2", "--sensor-model", "ADXL355", "--mounting", "clamp"),
		     0, "%s", err);
	c.nsens = 1;
	c.sens[0] = 0.01;
	acq_config_instrument(&c, map3, 3, &ins);
	cr_assert_str_eq(ins.sensor_model, "ADXL355");
	cr_assert_eq(ins.mounting, (unsigned)HAV_SHM_MOUNT_CLAMP);
	cr_assert(ins.sensitivity_mv[0] == 0.0 && ins.sensitivity_mv[2] == 0.0);
}

/* hostile [sensor] values are refused with file, line and key, in one line */
Test(acq_config, sensor_keys_malformed)
{
	/* (the file's values are trimmed: the spaces are tried as options below) */
	const char *models[] = {"PCB\"1", "PCB;rm", "PCB\x1b[1m", "caf\xc3\xa9",
				"0123456789012345678901234567890x"};
	char text[200];

	for (size_t i = 0; i < sizeof models / sizeof models[0]; i++) {
		acq_config c;
		char err[300];
		snprintf(text, sizeof text, "[device]\nid = a\n[alsa]\nscale = 1\n[sensor]\n"
			 "model = %s\n", models[i]);
		write_conf(text);
		cr_assert_eq(load(&c, err, sizeof err, 3, "--config", conf), -EINVAL, "%s", models[i]);
		cr_assert(strstr(err, "a.conf:6: [sensor] model: "), "%s: %s", models[i], err);
		cr_assert(!strchr(err, '\n') && !strchr(err, 0x1b) && !strchr(err, '\xc3'), "%s", err);
	}
	bad("[device]\nid = a\n[alsa]\nscale = 1\n[sensor]\nmounting = glue\n",
	    "a.conf:6: [sensor] mounting: \"glue\" is unknown (expected unknown, adaptor, clamp, "
	    "stud, adhesive, magnet)", 0, NULL, NULL);
	bad("[device]\nid = a\n[alsa]\nscale = 1\n[sensor]\nmounting = 3\n",
	    "a.conf:6: [sensor] mounting", 0, NULL, NULL);
	bad("[device]\nid = a\n[alsa]\nscale = 1\n", "--mounting: \"Stud\" is unknown", 2,
	    "--mounting", "Stud");
	bad("[device]\nid = a\n[alsa]\nscale = 1\n", "--sensor-model: \"a\\tb\"", 2,
	    "--sensor-model", "a\tb");
	bad("[device]\nid = a\n[alsa]\nscale = 1\n", "--sensor-model: \" PCB\" is not", 2,
	    "--sensor-model", " PCB");
	bad("[device]\nid = a\n[alsa]\nscale = 1\n", "--sensor-model: \"PCB \" is not", 2,
	    "--sensor-model", "PCB ");
	/* a sensitivity beyond what havd records (the ABI's 1e-3 to 1e5 mV per m/s^2) */
	bad("[device]\nid = a\n[alsa]\nfull_scale_v = 1\nsensitivity = 0.0000005\n",
	    "a.conf:5: [alsa] sensitivity", 0, NULL, NULL);
	bad("[device]\nid = a\n[alsa]\nfull_scale_v = 1\nsensitivity = 1,200\n",
	    "a.conf:5: [alsa] sensitivity", 0, NULL, NULL);
}

/* The shipped example configurations load as they are (the package installs them). */
Test(acq_config, the_example_files_load)
{
	static const char *const files[] = {"systemd/havacq-alsa.conf", "systemd/havacq-iio.conf"};
	acq_config c;
	char err[300], path[256];

	for (size_t i = 0; i < sizeof files / sizeof *files; i++) {
		/* the tests run from the source tree */
		snprintf(path, sizeof path, "%s", files[i]);
		cr_assert_eq(load(&c, err, sizeof err, 3, "--config", path), 0, "%s: %s", path, err);
		cr_assert(c.sensor_model[0], "%s names its sensor", path);
		cr_assert_neq(c.mounting, (uint32_t)HAV_SHM_MOUNT_UNKNOWN, "%s", path);
	}
}
