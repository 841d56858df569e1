// SPDX-License-Identifier: MIT
// havvalve: the regulator's sysfs interface, an IIO DAC channel or a PWM channel.
//
// IIO (Documentation/ABI/testing/sysfs-bus-iio): ROOT/sys/bus/iio/devices/iio:deviceN/
//   out_voltageM_raw, out_voltageM_scale (or the shared out_voltage_scale), mV per code,
//   out_voltageM_offset (or out_voltage_offset, else 0), out_voltageM_powerdown (optional).
// PWM (Documentation/ABI/testing/sysfs-class-pwm): ROOT/sys/class/pwm/pwmchipN/export,
//   pwmchipN/pwmM/{period,duty_cycle,enable}, ns.
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "havvalve.h"

struct valve_output {
	int backend;
	char dir[1024];       /* the device's (IIO) or the channel's (PWM) directory */
	char raw_file[1100];  /* out_voltageM_raw or duty_cycle */
	char name[128];
	double scale_mv, offset;
	long raw_min, raw_max, period_ns;
	long long last;      /* last raw value written */
	int written, enabled;
	char powerdown[1100]; /* IIO: out_voltageM_powerdown when the device has one */
	char warning[1300];   /* what --check-config's open found wrong but not fatal, or "" */
	double safe_level;    /* PWM: the safe state's duty fraction, for a period change */
	int reenable;         /* PWM: disabled by havvalve (for the polarity) where it was on */
};

static int valve_read_text(const char *path, char *buf, size_t n)
{
	FILE *f = fopen(path, "re");
	if (!f)
		return -errno;
	/* the fcloses: read only */
	if (!fgets(buf, (int)n, f)) {
		fclose(f);
		return -EIO;
	}
	fclose(f);
	/* the attribute's value: its line without the newline and trailing blanks */
	size_t len = strcspn(buf, "\n");
	while (len > 0 && (buf[len - 1] == ' ' || buf[len - 1] == '\t' || buf[len - 1] == '\r'))
		len--;
	buf[len] = '\0';
	return 0;
}

/* A number from a sysfs attribute; -ENOENT when it is not there. */
static int valve_read_number(const char *path, double *v, char *err, size_t errlen)
{
	char buf[64], q[80], *end;
	int rc = valve_read_text(path, buf, sizeof buf);

	if (rc < 0)
		return rc;
	errno = 0;
	*v = strtod(buf, &end);
	if (end == buf || *end || errno || !isfinite(*v)) {
		/* a driver's text, escaped: it goes to the journal */
		(void)hav_device_id_escape(q, sizeof q, buf, SIZE_MAX);
		snprintf(err, errlen, "%s: \"%s\" is not a number", path, q);
		return -EINVAL;
	}
	return 0;
}

static int valve_write_text(const char *path, const char *text, char *err, size_t errlen)
{
	/* O_TRUNC: a fixture tree's regular files, too, hold only the last value; O_NOFOLLOW: a
	 * sysfs attribute is never a symbolic link, and one put in its place must not have its
	 * target truncated and written */
	int fd = open(path, O_WRONLY | O_TRUNC | O_CLOEXEC | O_NOFOLLOW), rc = 0;
	size_t n = strlen(text);
	ssize_t w;

	if (fd < 0) {
		rc = -errno;
	} else {
		/* an attribute takes its value in one write: a short one is a failed one */
		while ((w = write(fd, text, n)) < 0 && errno == EINTR)
			;
		if (w < 0)
			rc = -errno;
		else if ((size_t)w != n)
			rc = -EIO;
	}
	if (fd >= 0 && close(fd) < 0 && !rc)
		rc = -errno;
	if (rc < 0)
		snprintf(err, errlen, "%s: cannot write \"%.*s\": %s", path,
			 (int)strcspn(text, "\n"), text, strerror(-rc));
	return rc;
}

static int valve_write_ll(const char *path, long long v, char *err, size_t errlen)
{
	char buf[32];

	snprintf(buf, sizeof buf, "%lld\n", v);
	return valve_write_text(path, buf, err, errlen);
}

/* iio:deviceN as given, or the device whose name attribute is the configured name. */
static int valve_iio_find(const valve_config *c, char *dir, size_t n, char *err, size_t errlen)
{
	char base[300], path[800], name[128];
	DIR *d;
	struct dirent *e;

	snprintf(base, sizeof base, "%s/sys/bus/iio/devices", c->sysfs_root);
	if (!strncmp(c->iio_device, "iio:device", 10)) {
		snprintf(dir, n, "%s/%s", base, c->iio_device);
		if (access(dir, F_OK) < 0) {
			int en = errno; /* ENOENT: not there; another: there but not to be read */
			snprintf(err, errlen, "%s: %s", dir, strerror(en));
			return -en;
		}
		return 0;
	}
	if (!(d = opendir(base))) {
		int en = errno;
		snprintf(err, errlen, "%s: %s", base, strerror(en));
		return -en;
	}
	/* every device of that name: with two (two DACs of one kind) the name does not say
	 * which valve is meant, and readdir's order is no answer */
	char first[256] = "", second[256] = "";
	while ((e = readdir(d))) {
		if (strncmp(e->d_name, "iio:device", 10))
			continue;
		snprintf(path, sizeof path, "%s/%s/name", base, e->d_name);
		if (valve_read_text(path, name, sizeof name) == 0 && !strcmp(name, c->iio_device))
			snprintf(first[0] ? second : first, sizeof first, "%s", e->d_name);
		if (second[0])
			break;
	}
	closedir(d);
	if (second[0]) {
		char q1[HAV_DEVICE_ID_ESCAPED_SIZE], q2[HAV_DEVICE_ID_ESCAPED_SIZE];
		(void)hav_device_id_escape(q1, sizeof q1, first, SIZE_MAX); /* a tree's names */
		(void)hav_device_id_escape(q2, sizeof q2, second, SIZE_MAX);
		snprintf(err, errlen, "%s: more than one IIO device named \"%s\" (%s, %s): name the "
			 "one with [output] iio_device = iio:deviceN", base, c->iio_device, q1, q2);
		return -EINVAL;
	}
	if (first[0]) {
		snprintf(dir, n, "%s/%s", base, first);
		return 0;
	}
	snprintf(err, errlen, "%s: no IIO device named \"%s\"", base, c->iio_device);
	return -ENOENT;
}

/* The channel's attribute, else the one shared by every voltage output channel. */
static int valve_iio_attr(valve_output *o, long ch, const char *attr, double *v, char *err,
			  size_t errlen)
{
	char path[1200];
	int rc;

	snprintf(path, sizeof path, "%s/out_voltage%ld_%s", o->dir, ch, attr);
	if ((rc = valve_read_number(path, v, err, errlen)) != -ENOENT)
		return rc;
	snprintf(path, sizeof path, "%s/out_voltage_%s", o->dir, attr);
	return valve_read_number(path, v, err, errlen);
}

static int valve_open_iio(valve_output *o, const valve_config *c, int read_only, char *err,
			  size_t errlen)
{
	int rc;

	if ((rc = valve_iio_find(c, o->dir, sizeof o->dir, err, errlen)) < 0)
		return rc == -ENOENT ? -ENODEV : rc;
	snprintf(o->raw_file, sizeof o->raw_file, "%s/out_voltage%ld_raw", o->dir, c->iio_channel);
	if (access(o->raw_file, read_only ? F_OK : W_OK) < 0) {
		snprintf(err, errlen, "%s: %s", o->raw_file, strerror(errno));
		return -errno;
	}
	if ((rc = valve_iio_attr(o, c->iio_channel, "scale", &o->scale_mv, err, errlen)) < 0) {
		if (rc == -ENOENT)
			snprintf(err, errlen, "%s: neither out_voltage%ld_scale nor out_voltage_scale",
				 o->dir, c->iio_channel);
		return rc;
	}
	if (!(o->scale_mv > 0.0)) {
		snprintf(err, errlen, "%s: scale %g mV is not positive", o->dir, o->scale_mv);
		return -EINVAL;
	}
	rc = valve_iio_attr(o, c->iio_channel, "offset", &o->offset, err, errlen);
	if (rc == -ENOENT)
		o->offset = 0.0; /* most DACs have no offset attribute: 0 */
	else if (rc < 0)
		return rc;
	/* a DAC powered down holds its output off whatever code is written: one havvalve cannot
	 * power up is a valve it cannot drive (a powered-up one it may leave alone) */
	snprintf(o->powerdown, sizeof o->powerdown, "%s/out_voltage%ld_powerdown", o->dir,
		 c->iio_channel);
	if (access(o->powerdown, F_OK) < 0) {
		o->powerdown[0] = '\0';
	} else if (access(o->powerdown, W_OK) < 0) {
		double pd = 1.0;
		char why[600];
		int e = errno, rd = valve_read_number(o->powerdown, &pd, why, sizeof why);
		if (rd < 0 || pd != 0.0) {
			/* --check-config may run as another user than the service's: said, not
			 * held against the configuration (as a raw file it may not write) */
			snprintf(read_only ? o->warning : err, read_only ? sizeof o->warning : errlen,
				 "%s: %s and not writable by this user (%s): the DAC's output would "
				 "stay off", o->powerdown, rd < 0 ? "unreadable" : "powered down",
				 strerror(e));
			if (!read_only)
				return -EACCES;
		}
		o->powerdown[0] = '\0'; /* powered up, and stays so (or only checked) */
	}
	snprintf(o->name, sizeof o->name, "%s/out_voltage%ld_raw", strrchr(o->dir, '/') + 1,
		 c->iio_channel);
	return 0;
}

/* Write "0\n" or "1\n" to a PWM channel's enable. */
static int valve_pwm_enable(const valve_output *o, int on, char *err, size_t errlen)
{
	char path[1200];

	snprintf(path, sizeof path, "%s/enable", o->dir);
	return valve_write_text(path, on ? "1\n" : "0\n", err, errlen);
}

/* A PWM channel's polarity normal and its period o->period_ns, as opening it, a read-back that
 * finds something changed and the exit make them; writes no level but the safe fraction.
 * @param quiet   no notice line for a polarity set (the read-back says what it found)
 * 0, 1 (something was changed: the level is to be written again, enabled), or -errno with
 * the file in err (the channel enabled or disabled again as enable read before) */
static int valve_pwm_prepare(valve_output *o, int quiet, char *err, size_t errlen)
{
	char path[1200], en[1200], pol[32], q[64], e2[64];
	double was_on = 1.0, period = 0.0;
	int rc, changed = 0, disabled = 0;

	snprintf(en, sizeof en, "%s/enable", o->dir);
	/* an inversed channel would invert every level, the safe one too: normal, which the
	 * kernel changes only on a disabled channel (the next write enables it again) */
	snprintf(path, sizeof path, "%s/polarity", o->dir);
	if (valve_read_text(path, pol, sizeof pol) == 0 && strcmp(pol, "normal")) {
		/* what enable held, to put back if what follows fails (unread: on, as a channel
		 * havvalve drives is; its level is then the safe fraction or the polarity's) */
		if (valve_read_number(en, &was_on, err, errlen) < 0)
			was_on = 1.0;
		if ((rc = valve_pwm_enable(o, 0, err, errlen)) < 0)
			return rc;
		disabled = 1;
		o->enabled = 0;
		if ((rc = valve_write_text(path, "normal\n", err, errlen)) < 0)
			goto restore;
		if (!quiet) {
			(void)hav_device_id_escape(q, sizeof q, pol, SIZE_MAX); /* a driver's text */
			valve_log(VALVE_NOTICE, "%s: polarity was \"%s\": set to normal", o->name, q);
		}
		changed = 1;
	}
	/* a new period without a level above the safe one in between (for a regulator whose
	 * output falls with pressure, below: more pressure, briefly): the duty in force would be
	 * another fraction of the new period (and the kernel refuses a period below the duty),
	 * so the duty goes first to the safe fraction of the shorter period (a fraction of
	 * either at most the safe one), then the period, then (the next write) the level. A
	 * period of 0 (a channel just exported: its duty is 0 too, and the kernel refuses any
	 * duty while the period is 0) or one that cannot be read gets the period alone. */
	snprintf(path, sizeof path, "%s/period", o->dir);
	if (valve_read_number(path, &period, err, errlen) < 0)
		period = 0.0;
	if (period != (double)o->period_ns) {
		long long p_short = period < (double)o->period_ns ? (long long)period : o->period_ns;
		if ((period > 0 &&
		     (rc = valve_write_ll(o->raw_file, hav_valvemap_pwm_duty(o->safe_level, p_short),
					  err, errlen)) < 0) ||
		    (rc = valve_write_ll(path, o->period_ns, err, errlen)) < 0)
			goto restore;
		changed = 1;
	}
	o->reenable = disabled && was_on != 0.0;
	if (changed)
		o->written = 0;
	return changed;
restore:
	/* not left disabled where it was on (its level is the driver's), nor enabled where it
	 * was off (unchecked: failing already, the error is the one in err) */
	if (disabled && was_on != 0.0)
		(void)valve_pwm_enable(o, 1, e2, sizeof e2);
	return rc;
}

static int valve_open_pwm(valve_output *o, const valve_config *c, double safe_level, char *err,
			  size_t errlen)
{
	char chip[300], path[1200];
	int rc;

	snprintf(chip, sizeof chip, "%s/sys/class/pwm/pwmchip%ld", c->sysfs_root, c->pwm_chip);
	snprintf(o->dir, sizeof o->dir, "%s/pwm%ld", chip, c->pwm_channel);
	if (access(o->dir, F_OK) < 0) {
		snprintf(path, sizeof path, "%s/export", chip);
		if ((rc = valve_write_ll(path, c->pwm_channel, err, errlen)) < 0)
			return rc;
		/* the kernel creates pwmM (and udev fixes its group) shortly after the export
		 * (nanosleep unchecked: an EINTR only shortens one of the waits) */
		for (int i = 0; i < 100 && access(o->dir, F_OK) < 0; i++)
			nanosleep(&(struct timespec){0, 10000000}, NULL);
		if (access(o->dir, F_OK) < 0) {
			snprintf(err, errlen, "%s: not there 1 s after the export", o->dir);
			return -ENOENT;
		}
	}
	snprintf(o->raw_file, sizeof o->raw_file, "%s/duty_cycle", o->dir);
	o->period_ns = c->period_ns;
	o->safe_level = safe_level;
	snprintf(o->name, sizeof o->name, "pwmchip%ld/pwm%ld", c->pwm_chip, c->pwm_channel);
	rc = valve_pwm_prepare(o, 0, err, errlen);
	return rc < 0 ? rc : 0;
}

valve_output *valve_output_open(const valve_config *c, double safe_level, int read_only, int *rc,
				char *err, size_t errlen)
{
	valve_output *o = calloc(1, sizeof *o);

	*rc = 0;
	if (!o) {
		snprintf(err, errlen, "out of memory");
		*rc = -ENOMEM;
		return NULL;
	}
	o->backend = c->backend;
	o->raw_min = c->raw_min;
	o->raw_max = c->raw_max;
	if (c->backend == VALVE_IIO) {
		*rc = valve_open_iio(o, c, read_only, err, errlen);
	} else if (read_only) {
		snprintf(err, errlen, "pwmchip%ld/pwm%ld not opened (opening exports it and writes "
			 "the period)", c->pwm_chip, c->pwm_channel);
		*rc = -EPERM;
	} else {
		*rc = valve_open_pwm(o, c, safe_level, err, errlen);
	}
	if (*rc < 0) {
		free(o);
		return NULL;
	}
	return o;
}

int valve_output_writable(const valve_output *o)
{
	return access(o->raw_file, W_OK) < 0 ? -errno : 0;
}

const char *valve_output_raw_file(const valve_output *o)
{
	return o->raw_file;
}

long long valve_output_raw(const valve_output *o, double level)
{
	if (o->backend == VALVE_IIO)
		return hav_valvemap_iio_raw(level, o->scale_mv, o->offset, o->raw_min, o->raw_max);
	return hav_valvemap_pwm_duty(level, o->period_ns);
}

double valve_output_level(const valve_output *o, long long raw)
{
	if (o->backend == VALVE_IIO)
		return hav_valvemap_iio_volts((long)raw, o->scale_mv, o->offset);
	return (double)raw / (double)o->period_ns;
}

/* One raw step as an output level (V per code, or 1 / period). */
static double output_step(const valve_output *o)
{
	return o->backend == VALVE_IIO ? o->scale_mv * 1e-3 : 1.0 / (double)o->period_ns;
}

int valve_output_clamped(const valve_output *o, double level)
{
	double got = valve_output_level(o, valve_output_raw(o, level));

	return fabs(got - level) > 0.5 * output_step(o) * (1.0 + 1e-9);
}

int valve_output_check(const valve_output *o, const valve_config *c, double safe_level,
		       char *err, size_t errlen)
{
	double lo, hi, v_min, v_max;
	char codes[400];

	/* a duty fraction within 0..1 (valve_config_finish) is always a duty cycle */
	if (o->backend != VALVE_IIO)
		return 0;
	v_min = hav_valvemap_iio_volts(o->raw_min, o->scale_mv, o->offset);
	v_max = hav_valvemap_iio_volts(o->raw_max, o->scale_mv, o->offset);
	snprintf(codes, sizeof codes, "[output] raw_min..raw_max %ld..%ld of %s (%.4g..%.4g V at "
		 "%g mV per code, offset %g)", o->raw_min, o->raw_max, o->name, v_min, v_max,
		 o->scale_mv, o->offset);
	if (valve_output_clamped(o, safe_level)) {
		if (c->safe == VALVE_SAFE_STIFF)
			snprintf(err, errlen, "%s: [valve] safe_pressure_pa %g Pa is %.4g V on the map, "
				 "beyond %s: the stiff state would get %.4g V", c->where,
				 c->safe_pressure_pa, safe_level, codes,
				 valve_output_level(o, valve_output_raw(o, safe_level)));
		else
			snprintf(err, errlen, "%s: [map] vent_output %.4g V is beyond %s: the vent state "
				 "would get %.4g V", c->where, safe_level, codes,
				 valve_output_level(o, valve_output_raw(o, safe_level)));
		return -EINVAL;
	}
	hav_valvemap_range(&c->map, &lo, &hi);
	if (valve_output_clamped(o, lo) || valve_output_clamped(o, hi)) {
		snprintf(err, errlen, "%s: [map] the map's outputs %.4g..%.4g V reach beyond %s: a "
			 "level beyond is clamped to the nearest code", c->where, lo, hi, codes);
		return 1;
	}
	return 0;
}

int valve_output_write(valve_output *o, long long raw, char *err, size_t errlen)
{
	int rc;

	if (o->written && raw == o->last)
		return 0;
	if ((rc = valve_write_ll(o->raw_file, raw, err, errlen)) < 0) {
		/* a channel havvalve disabled (for its polarity) where it was on is not left off
		 * (unchecked: failing already, the error is the duty's) */
		if (o->backend == VALVE_PWM && !o->enabled && o->reenable) {
			char e2[64];
			(void)valve_pwm_enable(o, 1, e2, sizeof e2);
		}
		return rc;
	}
	o->last = raw;
	o->written = 1;
	if (o->backend == VALVE_IIO && o->powerdown[0] && !o->enabled) {
		if ((rc = valve_write_text(o->powerdown, "0\n", err, errlen)) < 0)
			return rc;
		o->enabled = 1;
	} else if (o->backend == VALVE_PWM && !o->enabled) {
		if ((rc = valve_pwm_enable(o, 1, err, errlen)) < 0)
			return rc;
		o->enabled = 1;
		o->reenable = 0;
	}
	return 0;
}

void valve_output_unwritten(valve_output *o)
{
	o->written = 0;
	o->enabled = 0; /* and enabled (powered up) again */
}

/* A read-back's failure: the device gone (unbound, unexported) is the end; another (a bus's
 * passing error, a file this user may write but not read) a warning. */
static int valve_readback_failed(const char *path, int rc, char *err, size_t errlen)
{
	snprintf(err, errlen, "%s: cannot read back: %s", path, strerror(-rc));
	return rc == -ENOENT || rc == -ENODEV || rc == -ENXIO ? rc : VALVE_REFRESH_UNREAD;
}

int valve_output_reassert(valve_output *o, long long raw, char *err, size_t errlen)
{
	int rc;

	if (o->backend == VALVE_PWM && (rc = valve_pwm_prepare(o, 1, err, errlen)) < 0)
		return rc;
	valve_output_unwritten(o);
	return valve_output_write(o, raw, err, errlen);
}

int valve_output_refresh(valve_output *o, char *found, size_t n, char *err, size_t errlen)
{
	/* what the attributes must read back: the level written, and the output on (an IIO
	 * powerdown 0; a PWM channel enabled, its period, its polarity normal: a hand that set
	 * the polarity had to disable it, and enabled again as it is, it would drive every
	 * level inverted); a missing optional one (a channel without polarity) holds what it
	 * must */
	struct {
		char path[1200], want[24];
		int optional;
		const char *what; /* said after what it held */
	} a[4];
	char buf[64], q[80];
	int k = 0, rc;

	if (!o->written)
		return 0;
	snprintf(a[k].path, sizeof a[k].path, "%s", o->raw_file);
	snprintf(a[k].want, sizeof a[k].want, "%lld", o->last);
	a[k].optional = 0;
	a[k++].what = "";
	if (o->backend == VALVE_IIO && o->powerdown[0]) {
		snprintf(a[k].path, sizeof a[k].path, "%s", o->powerdown);
		snprintf(a[k].want, sizeof a[k].want, "0");
		a[k].optional = 0;
		a[k++].what = " (powered down)";
	} else if (o->backend == VALVE_PWM) {
		static const char *const attr[3] = { "enable", "period", "polarity" };
		for (int i = 0; i < 3; i++, k++) {
			snprintf(a[k].path, sizeof a[k].path, "%s/%s", o->dir, attr[i]);
			if (i == 1)
				snprintf(a[k].want, sizeof a[k].want, "%ld", o->period_ns);
			else
				snprintf(a[k].want, sizeof a[k].want, "%s", i ? "normal" : "1");
			a[k].optional = i == 2;
			a[k].what = "";
		}
	}
	int i;
	for (i = 0; i < k; i++) {
		if ((rc = valve_read_text(a[i].path, buf, sizeof buf)) == -ENOENT && a[i].optional)
			continue;
		if (rc < 0)
			return valve_readback_failed(a[i].path, rc, err, errlen);
		if (strcmp(buf, a[i].want))
			break;
	}
	if (i == k)
		return 0;
	(void)hav_device_id_escape(q, sizeof q, buf, SIZE_MAX); /* a driver's text */
	snprintf(found, n, "%s held \"%s\"%s", a[i].path, q, a[i].what);
	/* whatever tripped: for PWM the polarity and the period first (a duty written into
	 * another period is another level), then the level written again, enabled */
	if ((rc = valve_output_reassert(o, o->last, err, errlen)) < 0)
		return rc;
	return 1;
}

const char *valve_output_warning(const valve_output *o)
{
	return o->warning[0] ? o->warning : NULL;
}

const char *valve_output_name(const valve_output *o)
{
	return o->name;
}

const char *valve_output_unit(const valve_output *o)
{
	return o->backend == VALVE_IIO ? "V" : "duty";
}

void valve_output_close(valve_output *o)
{
	/* the output is left as it is (the safe state): nothing is disabled or unexported */
	free(o);
}
