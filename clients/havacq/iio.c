// SPDX-License-Identifier: MIT
// havacq IIO backend: a Linux IIO triggered buffer (sysfs scan elements, /dev/iio:deviceN).
//
// The kernel's interface (Documentation/ABI/testing/sysfs-bus-iio, Documentation/iio/):
// $HAV_IIO_SYSFS/iio:deviceN/{name, sampling_frequency, in_accel_[x_]scale|offset,
// scan_elements/*_en|_index|_type, buffer/length|enable|watermark|data_available,
// current_timestamp_clock, trigger/current_trigger}, the scans from $HAV_IIO_DEVDIR/iio:deviceN.
// HAV_IIO_SYSFS (default /sys/bus/iio/devices) and HAV_IIO_DEVDIR (default /dev) are the test
// seam: tests/integ/havacq_iio.sh builds such a tree with a FIFO as the character device.
#include <ctype.h>
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "havacq.h"

#define ACQ_IIO_ELEMS (ACQ_CH_MAX + 1) /* the capture's channels and the timestamp */

typedef struct acq_iio {
	acq_source s;
	char dir[400];       /* sysfs directory of the device */
	char dev[400];       /* its character device */
	int fd;
	size_t scan_bytes;
	size_t nel;          /* enabled elements, in scan order */
	acq_iio_elem el[ACQ_IIO_ELEMS];
	int el_ch[ACQ_IIO_ELEMS];  /* capture channel of element i; -1: the timestamp */
	double offset[ACQ_CH_MAX], gain[ACQ_CH_MAX];
	int ts;              /* the scan carries a usable CLOCK_MONOTONIC timestamp */
	int ts_checked;
	uint64_t last_ts;
	int have_last;
	int overflow_pending;
	long length;         /* buffer/length, scans */
	uint8_t *buf;
	size_t cap, have;    /* bytes */
} acq_iio;

/* ---- sysfs helpers ---- */

static int acq_sysfs_read(const char *path, char *buf, size_t len)
{
	int fd = open(path, O_RDONLY | O_CLOEXEC);
	ssize_t r;

	if (fd < 0)
		return -errno;
	r = read(fd, buf, len - 1);
	close(fd); /* unchecked: read only */
	if (r < 0)
		return -errno;
	buf[r] = 0;
	while (r > 0 && isspace((unsigned char)buf[r - 1]))
		buf[--r] = 0;
	return 0;
}

static int acq_sysfs_write(const char *path, const char *v)
{
	int fd = open(path, O_WRONLY | O_CLOEXEC);
	ssize_t r;
	size_t n = strlen(v);

	if (fd < 0)
		return -errno;
	r = write(fd, v, n);
	if (r < 0) {
		int e = errno;
		close(fd); /* unchecked: the write's error is the one to report */
		return -e;
	}
	return close(fd) < 0 ? -errno : (size_t)r == n ? 0 : -EIO;
}

/* A number in a sysfs file: 0, -ENOENT (no such file), -EINVAL (err names the file). */
static int acq_sysfs_double(const char *path, double *v, char *err, size_t errlen)
{
	char buf[64], *end;
	int rc = acq_sysfs_read(path, buf, sizeof buf);

	if (rc < 0) {
		if (rc != -ENOENT)
			snprintf(err, errlen, "%s: %s", path, strerror(-rc));
		return rc;
	}
	errno = 0;
	*v = strtod(buf, &end);
	if (end == buf || *end || errno || !isfinite(*v)) {
		snprintf(err, errlen, "%s: \"%s\" is not a number (expected e.g. 0.000598)", path, buf);
		return -EINVAL;
	}
	return 0;
}

/* DIR/A[B] into out. A path too long for out is cut: it names no file, so the open that
 * follows fails and says so (not inlined: the callers' buffers are as long as they need). */
static __attribute__((noinline)) void acq_path(char *out, size_t len, const char *dir,
					       const char *a, const char *b)
{
	if ((size_t)snprintf(out, len, "%s/%s%s", dir, a, b ? b : "") >= len && len > 1)
		out[len - 2] = '?';
}

/* ---- finding the device ---- */

static const char *acq_iio_root(void)
{
	const char *e = getenv("HAV_IIO_SYSFS");
	return e && *e ? e : "/sys/bus/iio/devices";
}

static const char *acq_iio_devdir(void)
{
	const char *e = getenv("HAV_IIO_DEVDIR");
	return e && *e ? e : "/dev";
}

/* iio:deviceN of "N", "iio:deviceN" or a device's name; -ENOENT when none is there. */
static int acq_iio_find(const char *want, char *node, size_t len, char *err, size_t errlen)
{
	const char *root = acq_iio_root();
	char path[600], name[128];
	struct dirent *d;
	DIR *dir;
	size_t i;

	for (i = 0; want[i] && isdigit((unsigned char)want[i]); i++)
		;
	if (!want[i] && i > 0 && i < 6 && len > 16) {
		memcpy(node, "iio:device", 10);
		memcpy(node + 10, want, i + 1);
		return 0;
	}
	if (!strncmp(want, "iio:device", 10) && strlen(want) < len) {
		memcpy(node, want, strlen(want) + 1);
		return 0;
	}
	if (!(dir = opendir(root))) {
		snprintf(err, errlen, "iio: %s: %s (no IIO devices)", root, strerror(errno));
		return -ENOENT;
	}
	while ((d = readdir(dir))) {
		if (strncmp(d->d_name, "iio:device", 10) || strlen(d->d_name) >= len)
			continue;
		acq_path(path, sizeof path, root, d->d_name, "/name");
		if (acq_sysfs_read(path, name, sizeof name) == 0 && !strcmp(name, want)) {
			memcpy(node, d->d_name, strlen(d->d_name) + 1);
			closedir(dir);
			return 0;
		}
	}
	closedir(dir);
	snprintf(err, errlen, "iio: no device named \"%s\" under %s", want, root);
	return -ENOENT;
}

/* ---- the scan elements ---- */

enum acq_el_kind { ACQ_EL_ACCEL, ACQ_EL_PRESSURE, ACQ_EL_TIMESTAMP, ACQ_EL_OTHER };

typedef struct acq_el_desc {
	char base[96];       /* e.g. in_accel_x */
	int kind;
	unsigned index;
	acq_iio_type type;
} acq_el_desc;

static int acq_el_kind(const char *base)
{
	if (!strcmp(base, "in_timestamp"))
		return ACQ_EL_TIMESTAMP;
	if (!strncmp(base, "in_accel_", 9))
		return ACQ_EL_ACCEL;
	if (!strncmp(base, "in_pressure", 11))
		return ACQ_EL_PRESSURE;
	return ACQ_EL_OTHER;
}

/* Read one element's index and type from scan_elements/BASE_{index,type}. */
static int acq_el_read(const char *sdir, acq_el_desc *e, char *err, size_t errlen)
{
	char path[600], buf[64], why[200], *end;
	unsigned long u;
	int rc;

	acq_path(path, sizeof path, sdir, e->base, "_index");
	if ((rc = acq_sysfs_read(path, buf, sizeof buf)) < 0) {
		snprintf(err, errlen, "iio: %s: %s", path, strerror(-rc));
		return -EINVAL;
	}
	errno = 0;
	u = strtoul(buf, &end, 10);
	if (end == buf || *end || errno || u > 1023 || buf[0] == '-') {
		snprintf(err, errlen, "iio: %s: \"%s\" is not a scan index (expected 0 to 1023)",
			 path, buf);
		return -EINVAL;
	}
	e->index = (unsigned)u;
	acq_path(path, sizeof path, sdir, e->base, "_type");
	if ((rc = acq_sysfs_read(path, buf, sizeof buf)) < 0) {
		snprintf(err, errlen, "iio: %s: %s", path, strerror(-rc));
		return -EINVAL;
	}
	if (acq_iio_type_parse(buf, &e->type, why, sizeof why) < 0) {
		snprintf(err, errlen, "iio: %s: %s", path, why);
		return -EINVAL;
	}
	if (e->kind == ACQ_EL_TIMESTAMP && !(e->type.storage == 64 && e->type.bits == 64)) {
		snprintf(err, errlen, "iio: %s: \"%s\" is not a 64-bit timestamp (expected le:s64/64>>0)",
			 path, buf);
		return -EINVAL;
	}
	return 0;
}

static int acq_el_cmp(const void *a, const void *b)
{
	const acq_el_desc *x = a, *y = b;
	return x->index < y->index ? -1 : x->index > y->index;
}

/* Every element of scan_elements, sorted by index; count in *n. */
static int acq_el_scan(const char *sdir, acq_el_desc *el, size_t max, size_t *n, char *err,
		       size_t errlen)
{
	DIR *dir = opendir(sdir);
	struct dirent *d;
	size_t k = 0;

	if (!dir) {
		snprintf(err, errlen, "iio: %s: %s (not a triggered-buffer device)", sdir,
			 strerror(errno));
		return errno == ENOENT ? -ENODEV : -EINVAL;
	}
	while ((d = readdir(dir))) {
		size_t l = strlen(d->d_name);
		if (l < 4 || strcmp(d->d_name + l - 3, "_en") || l - 3 >= sizeof el[0].base)
			continue;
		if (k >= max) {
			closedir(dir);
			snprintf(err, errlen, "iio: %s: more than %zu scan elements", sdir, max);
			return -EINVAL;
		}
		memset(&el[k], 0, sizeof el[k]);
		memcpy(el[k].base, d->d_name, l - 3);
		el[k].kind = acq_el_kind(el[k].base);
		if (acq_el_read(sdir, &el[k], err, errlen) < 0) {
			closedir(dir);
			return -EINVAL;
		}
		k++;
	}
	closedir(dir);
	qsort(el, k, sizeof el[0], acq_el_cmp);
	for (size_t i = 1; i < k; i++)
		if (el[i].index == el[i - 1].index) {
			snprintf(err, errlen, "iio: %s: %s and %s have the same scan index %u", sdir,
				 el[i - 1].base, el[i].base, el[i].index);
			return -EINVAL;
		}
	*n = k;
	return 0;
}

/* The default slot of a capture channel: in_accel_x -> x, ..., in_pressure -> pressure. */
static int acq_el_default_slot(const acq_el_desc *e)
{
	if (e->kind == ACQ_EL_PRESSURE)
		return HAV_CH_PRESSURE;
	if (!strcmp(e->base, "in_accel_x"))
		return HAV_CH_X;
	if (!strcmp(e->base, "in_accel_y"))
		return HAV_CH_Y;
	if (!strcmp(e->base, "in_accel_z"))
		return HAV_CH_Z;
	return -1;
}

/* The channel's scale and offset: its own file (in_accel_x_scale), else its type's
 * (in_accel_scale); defaults 1 and 0. */
static int acq_el_scale(const char *dir, const acq_el_desc *e, double *scale, double *offset,
			char *err, size_t errlen)
{
	static const char *const what[2] = {"_scale", "_offset"};
	char path[600], type[96];
	const char *us;

	memcpy(type, e->base, sizeof type);
	/* in_accel_x -> in_accel; in_pressure0 -> in_pressure */
	if (e->kind == ACQ_EL_ACCEL && (us = strrchr(type, '_')) && us > type + 3)
		type[us - type] = 0;
	else if (e->kind == ACQ_EL_PRESSURE)
		type[11] = 0;
	for (int w = 0; w < 2; w++) {
		double *v = w ? offset : scale;
		int rc;
		*v = w ? 0.0 : 1.0;
		acq_path(path, sizeof path, dir, e->base, what[w]);
		rc = acq_sysfs_double(path, v, err, errlen);
		if (rc == -ENOENT) {
			acq_path(path, sizeof path, dir, type, what[w]);
			rc = acq_sysfs_double(path, v, err, errlen);
		}
		if (rc == -ENOENT)
			continue;
		if (rc < 0)
			return -EINVAL;
		if (!w && !(*v > 0.0)) {
			snprintf(err, errlen, "iio: %s: the scale must be positive", path);
			return -EINVAL;
		}
	}
	return 0;
}

/* ---- setting the device up ---- */

static int acq_iio_rate(acq_iio *d, const acq_config *c, char *err, size_t errlen)
{
	char path[600], v[64];
	double fs = 0.0;
	int rc;

	acq_path(path, sizeof path, d->dir, "sampling_frequency", NULL);
	if (c->rate_hz > 0.0) {
		snprintf(v, sizeof v, "%.9g", c->rate_hz);
		if ((rc = acq_sysfs_write(path, v)) < 0 && rc != -ENOENT) {
			snprintf(err, errlen, "iio: %s: cannot set %s Hz: %s", path, v, strerror(-rc));
			return -EINVAL;
		}
	}
	rc = acq_sysfs_double(path, &fs, err, errlen);
	if (rc == -ENOENT) {
		if (!(c->rate_hz > 0.0)) {
			snprintf(err, errlen, "iio: %s: missing (give --rate HZ)", path);
			return -EINVAL;
		}
		fs = c->rate_hz;
	} else if (rc < 0) {
		return -EINVAL;
	} else if (c->rate_hz > 0.0 && fabs(fs - c->rate_hz) > 1e-6 * c->rate_hz) {
		snprintf(err, errlen, "iio: %s: the device runs at %.9g Hz, not the configured %.9g Hz",
			 path, fs, c->rate_hz);
		return -EINVAL;
	}
	if (!(fs >= HAV_SHM_FS_MIN && fs <= HAV_SHM_FS_MAX)) {
		snprintf(err, errlen, "iio: %s: %.9g Hz is out of range (expected %g to %g)", path, fs,
			 HAV_SHM_FS_MIN, HAV_SHM_FS_MAX);
		return -EINVAL;
	}
	d->s.fs_hz = fs;
	return 0;
}

/* Enable the wanted elements (and only them), lay the scan out, take scales and offsets. */
static int acq_iio_elements(acq_iio *d, const acq_config *c, char *err, size_t errlen)
{
	acq_el_desc el[64];
	char sdir[600], path[700], back[16];
	size_t n = 0;
	int nch = 0, rc;

	acq_path(sdir, sizeof sdir, d->dir, "scan_elements", NULL);
	if ((rc = acq_el_scan(sdir, el, sizeof el / sizeof el[0], &n, err, errlen)) < 0)
		return rc;
	for (size_t i = 0; i < n; i++)
		if (el[i].kind == ACQ_EL_ACCEL || el[i].kind == ACQ_EL_PRESSURE)
			nch++;
	if (!nch) {
		snprintf(err, errlen, "iio: %s: no in_accel_* scan element (not an accelerometer)",
			 sdir);
		return -EINVAL;
	}
	if (nch > ACQ_CH_MAX || c->nmap > nch) {
		snprintf(err, errlen, "iio: --channels names %d channels, the device has %d", c->nmap,
			 nch);
		return -EINVAL;
	}
	d->s.nch = nch;
	d->nel = 0;
	d->ts = 0;
	for (size_t i = 0, ch = 0; i < n; i++) {
		int want = 0, slot = -1;
		if (el[i].kind == ACQ_EL_ACCEL || el[i].kind == ACQ_EL_PRESSURE) {
			d->s.default_map[ch] = acq_el_default_slot(&el[i]);
			slot = c->nmap ? (ch < (size_t)c->nmap ? c->map[ch] : -1) : d->s.default_map[ch];
			want = slot >= 0;
		} else if (el[i].kind == ACQ_EL_TIMESTAMP) {
			want = c->timestamp;
		}
		acq_path(path, sizeof path, sdir, el[i].base, "_en");
		if ((rc = acq_sysfs_write(path, want ? "1" : "0")) < 0 ||
		    (rc = acq_sysfs_read(path, back, sizeof back)) < 0) {
			snprintf(err, errlen, "iio: %s: %s", path, strerror(-rc));
			return rc == -ENOENT ? -ENODEV : -EINVAL;
		}
		if (strcmp(back, want ? "1" : "0")) {
			snprintf(err, errlen, "iio: %s: reads \"%s\" after writing %d (the driver refused)",
				 path, back, want);
			return -EINVAL;
		}
		if (want) {
			d->el[d->nel].index = el[i].index;
			d->el[d->nel].type = el[i].type;
			d->el_ch[d->nel] = el[i].kind == ACQ_EL_TIMESTAMP ? -1 : (int)ch;
			d->ts |= el[i].kind == ACQ_EL_TIMESTAMP;
			d->nel++;
		}
		if (el[i].kind == ACQ_EL_ACCEL || el[i].kind == ACQ_EL_PRESSURE) {
			double scale, offset, unit = el[i].kind == ACQ_EL_PRESSURE ? 1000.0 : 1.0;
			const acq_iio_type *t = &el[i].type;
			if (acq_el_scale(d->dir, &el[i], &scale, &offset, err, errlen) < 0)
				return -EINVAL;
			/* IIO: acceleration in m/s^2, pressure in kPa (sysfs-bus-iio) */
			d->offset[ch] = offset;
			d->gain[ch] = scale * unit * acq_config_factor(c, (int)ch);
			d->s.full_scale[ch] = ldexp(1.0, (int)t->bits - (t->is_signed ? 1 : 0)) * scale *
					      unit * acq_config_factor(c, (int)ch);
			ch++;
		}
	}
	if (d->nel == (size_t)d->ts) {
		snprintf(err, errlen, "iio: --channels enables none of the device's channels");
		return -EINVAL;
	}
	d->scan_bytes = acq_iio_layout(d->el, d->nel);
	return 0;
}

/* Timestamps on CLOCK_MONOTONIC (IIO's default clock is CLOCK_REALTIME). */
static void acq_iio_ts_clock(acq_iio *d)
{
	char path[600], back[32];

	if (!d->ts)
		return;
	acq_path(path, sizeof path, d->dir, "current_timestamp_clock", NULL);
	/* a kernel before 4.10 has no such file and stamps CLOCK_REALTIME: the stamps are then
	 * checked against the monotonic clock at the first read and left unused */
	if (acq_sysfs_write(path, "monotonic\n") < 0 || acq_sysfs_read(path, back, sizeof back) < 0 ||
	    strcmp(back, "monotonic"))
		acq_log(ACQ_LOG_NOTICE, "iio: %s: not settable to monotonic; the timestamps are "
			"checked at the first read", path);
}

static int acq_iio_buffer(acq_iio *d, const acq_config *c, char *err, size_t errlen)
{
	char path[600], v[32];
	long wm = lround(0.01 * d->s.fs_hz);
	int rc;

	if (c->trigger[0]) {
		acq_path(path, sizeof path, d->dir, "trigger/current_trigger", NULL);
		if ((rc = acq_sysfs_write(path, c->trigger)) < 0) {
			snprintf(err, errlen, "iio: %s: cannot set \"%s\": %s", path, c->trigger,
				 strerror(-rc));
			return -EINVAL;
		}
	}
	d->length = lround(c->iio_buffer_s * d->s.fs_hz);
	if (d->length < 2 * wm)
		d->length = 2 * (wm > 0 ? wm : 1);
	snprintf(v, sizeof v, "%ld", d->length);
	acq_path(path, sizeof path, d->dir, "buffer/length", NULL);
	if ((rc = acq_sysfs_write(path, v)) < 0) {
		snprintf(err, errlen, "iio: %s: %s", path, strerror(-rc));
		return rc == -ENOENT ? -ENODEV : -EINVAL;
	}
	/* wake the reader per ~10 ms of scans, not per scan */
	snprintf(v, sizeof v, "%ld", wm > 0 ? wm : 1);
	acq_path(path, sizeof path, d->dir, "buffer/watermark", NULL);
	if (acq_sysfs_write(path, v) < 0)
		acq_log(ACQ_LOG_INFO, "iio: %s: not set (an older kernel): one wake-up per scan", path);
	acq_path(path, sizeof path, d->dir, "buffer/enable", NULL);
	if ((rc = acq_sysfs_write(path, "1")) < 0) {
		snprintf(err, errlen, "iio: %s: cannot enable the buffer: %s", path, strerror(-rc));
		return rc == -ENOENT ? -ENODEV : -EINVAL;
	}
	return 0;
}

/* ---- reading ---- */

/* Decode whole scans [0, n) of d->buf into v; stops before a timestamp jump (an overflow:
 * scans were lost) and leaves it pending. Frames decoded in *got. */
static void acq_iio_decode_scans(acq_iio *d, size_t n, float *v, acq_obs *obs, size_t *got)
{
	const double gap = 2.5e9 / d->s.fs_hz;
	size_t i;

	for (i = 0; i < n; i++) {
		const uint8_t *scan = d->buf + i * d->scan_bytes;
		float *out = v + i * (size_t)d->s.nch;
		for (int c = 0; c < d->s.nch; c++)
			out[c] = 0.0f;
		for (size_t e = 0; e < d->nel; e++) {
			int64_t raw = acq_iio_decode(&d->el[e].type, scan + d->el[e].offset);
			int ch = d->el_ch[e];
			if (ch < 0) {
				uint64_t t = (uint64_t)raw;
				if (d->ts && d->have_last && (double)(t - d->last_ts) > gap &&
				    t > d->last_ts) {
					d->overflow_pending = 1;
					d->have_last = 0;
					*got = i;
					return;
				}
				if (d->ts) {
					obs->valid = 1;
					obs->k = i;
					obs->t_ns = t;
				}
				d->last_ts = t;
				d->have_last = 1;
			} else {
				out[ch] = (float)(((double)raw + d->offset[ch]) * d->gain[ch]);
			}
		}
	}
	*got = i;
}

/* The first stamps decide whether the timestamp channel is on CLOCK_MONOTONIC. */
static void acq_iio_check_ts(acq_iio *d, const acq_obs *obs)
{
	uint64_t now = acq_now_ns();
	double off = obs->valid ? fabs((double)now - (double)obs->t_ns) : 0.0;

	if (d->ts_checked || !obs->valid)
		return;
	d->ts_checked = 1;
	if (off > 10e9) {
		acq_log(ACQ_LOG_WARN, "iio: the timestamp channel is %.0f s off CLOCK_MONOTONIC: "
			"timing by the arrival of the scans instead", off * 1e-9);
		d->ts = 0;
	}
}

static ssize_t acq_iio_read(acq_source *s, float *v, size_t n, acq_obs *obs, int timeout_ms,
			    char *err, size_t errlen)
{
	acq_iio *d = s->priv;
	struct pollfd pfd = {.fd = d->fd, .events = POLLIN};
	size_t scans, got = 0;
	ssize_t r;

	obs->valid = 0;
	if (d->overflow_pending) {
		d->overflow_pending = 0;
		snprintf(err, errlen, "iio: %s: timestamps jump: the buffer overflowed", d->dev);
		return -EPIPE;
	}
	if (d->have < d->scan_bytes) {
		int p = poll(&pfd, 1, timeout_ms);
		if (p < 0)
			return errno == EINTR ? 0 : -errno;
		if (p == 0)
			return 0;
		r = read(d->fd, d->buf + d->have, d->cap - d->have);
		if (r < 0) {
			if (errno == EAGAIN || errno == EINTR)
				return 0;
			snprintf(err, errlen, "iio: %s: read: %s", d->dev, strerror(errno));
			return -ENODEV;
		}
		if (r == 0) {
			/* a character device never ends; its writer (a FIFO) having gone is the
			 * same as a device unbound */
			snprintf(err, errlen, "iio: %s: the device has gone", d->dev);
			return -ENODEV;
		}
		d->have += (size_t)r;
	}
	scans = d->have / d->scan_bytes;
	if (scans > n)
		scans = n;
	acq_iio_decode_scans(d, scans, v, obs, &got);
	memmove(d->buf, d->buf + got * d->scan_bytes, d->have - got * d->scan_bytes);
	d->have -= got * d->scan_bytes;
	acq_iio_check_ts(d, obs);
	if (!d->ts)
		obs->valid = 0;
	if (got == 0 && d->overflow_pending) {
		d->overflow_pending = 0;
		snprintf(err, errlen, "iio: %s: timestamps jump: the buffer overflowed", d->dev);
		return -EPIPE;
	}
	return (ssize_t)got;
}

static void acq_iio_close(acq_source *s)
{
	acq_iio *d;
	char path[600];

	if (!s)
		return;
	d = s->priv;
	acq_path(path, sizeof path, d->dir, "buffer/enable", NULL);
	/* a device that has gone takes its buffer with it: nothing to disable then */
	if (acq_sysfs_write(path, "0") < 0 && access(d->dir, F_OK) == 0)
		acq_log(ACQ_LOG_WARN, "iio: %s: could not disable the buffer", path);
	if (d->fd >= 0)
		close(d->fd); /* unchecked: the buffer's character device, read only */
	free(d->buf);
	free(d);
}

acq_source *acq_iio_open(const acq_config *c, char *err, size_t errlen)
{
	acq_iio *d = calloc(1, sizeof *d);
	char node[128], path[600], back[16];
	int rc = -EINVAL;

	if (!d) {
		snprintf(err, errlen, "out of memory");
		errno = ENOMEM;
		return NULL;
	}
	d->fd = -1;
	d->s.kind = "iio";
	d->s.priv = d;
	d->s.read = acq_iio_read;
	d->s.close = acq_iio_close;
	if ((rc = acq_iio_find(c->iio, node, sizeof node, err, errlen)) < 0)
		goto fail;
	acq_path(d->dir, sizeof d->dir, acq_iio_root(), node, NULL);
	acq_path(d->dev, sizeof d->dev, acq_iio_devdir(), node, NULL);
	if (access(d->dir, F_OK) < 0) {
		snprintf(err, errlen, "iio: %s: no such device", d->dir);
		rc = -ENOENT;
		goto fail;
	}
	/* the scan elements and the length can only change while the buffer is off (a stale
	 * enable of a process that died) */
	acq_path(path, sizeof path, d->dir, "buffer/enable", NULL);
	if (acq_sysfs_read(path, back, sizeof back) == 0 && strcmp(back, "0") &&
	    acq_sysfs_write(path, "0") < 0)
		acq_log(ACQ_LOG_WARN, "iio: %s: could not disable the buffer left on", path);
	if ((rc = acq_iio_rate(d, c, err, errlen)) < 0 ||
	    (rc = acq_iio_elements(d, c, err, errlen)) < 0)
		goto fail;
	acq_iio_ts_clock(d);
	if ((rc = acq_iio_buffer(d, c, err, errlen)) < 0)
		goto fail;
	d->fd = open(d->dev, O_RDONLY | O_NONBLOCK | O_CLOEXEC);
	if (d->fd < 0) {
		rc = errno == ENOENT ? -ENOENT : -errno;
		snprintf(err, errlen, "iio: %s: %s", d->dev, strerror(errno));
		goto fail_buf;
	}
	d->s.block = (size_t)lround(0.02 * d->s.fs_hz) + 1;
	if (d->s.block > ACQ_BLOCK_MAX)
		d->s.block = ACQ_BLOCK_MAX;
	d->cap = d->s.block * d->scan_bytes;
	if (!(d->buf = malloc(d->cap))) {
		rc = -ENOMEM;
		snprintf(err, errlen, "out of memory");
		goto fail_buf;
	}
	if (snprintf(d->s.desc, sizeof d->s.desc, "%s: %d channels%s, %zu-byte scans, %.9g Hz",
		     d->dev, d->s.nch, d->ts ? " + timestamp" : "", d->scan_bytes, d->s.fs_hz) < 0)
		d->s.desc[0] = 0; /* a description only: an empty one harms nothing */
	return &d->s;
fail_buf:
	acq_iio_close(&d->s);
	errno = -rc;
	return NULL;
fail:
	free(d);
	errno = -rc;
	return NULL;
}
