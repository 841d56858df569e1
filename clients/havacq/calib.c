// SPDX-License-Identifier: MIT
// havacq calibration check: a reference exciter's sine measured on one axis, and its record.
//
// ISO 8041-1 and ISO 5349-2 require a field check of the whole measurement chain with a
// hand-held reference exciter (159.2 Hz, 1000 rad/s, 10 m/s^2 r.m.s. by convention) before and
// after a measurement, and the result reported. The level is that of the fundamental, from a
// four-parameter least-squares sine fit (IEEE Std 1057, Annex A), so that noise and the
// exciter's harmonics do not inflate it; the fit starts from the zero crossings.
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "day.h"
#include "havacq.h"

/* Coarse frequency: upward crossings of a hysteresis band around the mean. */
static double acq_crossings_hz(const float *x, size_t n, double mean, double rms, double fs)
{
	double h = 0.5 * rms, first = -1.0, last = -1.0;
	int below = 0;
	long count = 0;

	for (size_t i = 1; i < n; i++) {
		double v = x[i] - mean, u = x[i - 1] - mean;
		if (v < -h)
			below = 1;
		if (below && u < 0.0 && v >= 0.0) {
			double frac = u == v ? 0.0 : -u / (v - u), t = (double)(i - 1) + frac;
			if (first < 0.0)
				first = t;
			last = t;
			count++;
			below = 0;
		}
	}
	return count >= 3 ? (double)(count - 1) * fs / (last - first) : 0.0;
}

/* Solve the m x m system a x = b (Gaussian elimination with partial pivoting); -1: singular. */
static int acq_solve(double a[4][4], double b[4], int m)
{
	for (int c = 0; c < m; c++) {
		int p = c;
		for (int r = c + 1; r < m; r++)
			if (fabs(a[r][c]) > fabs(a[p][c]))
				p = r;
		if (!(fabs(a[p][c]) > 1e-300))
			return -1;
		for (int k = 0; k < m; k++) {
			double s = a[c][k];
			a[c][k] = a[p][k];
			a[p][k] = s;
		}
		double s = b[c];
		b[c] = b[p];
		b[p] = s;
		for (int r = c + 1; r < m; r++) {
			double f = a[r][c] / a[c][c];
			for (int k = c; k < m; k++)
				a[r][k] -= f * a[c][k];
			b[r] -= f * b[c];
		}
	}
	for (int c = m - 1; c >= 0; c--) {
		for (int k = c + 1; k < m; k++)
			b[c] -= a[c][k] * b[k];
		b[c] /= a[c][c];
	}
	return 0;
}

/* One Gauss-Newton step of x(t) ~ A cos wt + B sin wt + C (m = 3: w fixed; m = 4: w too,
 * the fourth column d/dw). p = {A, B, C, w}; t in s, centred on the window. */
static int acq_fit_step(const float *x, size_t n, double fs, double p[4], int m)
{
	double ata[4][4] = {{0}}, atb[4] = {0}, t0 = 0.5 * (double)(n - 1) / fs;

	for (size_t i = 0; i < n; i++) {
		double t = (double)i / fs - t0, c = cos(p[3] * t), s = sin(p[3] * t);
		double col[4] = {c, s, 1.0, t * (p[1] * c - p[0] * s)};
		double r = x[i] - (p[0] * c + p[1] * s + p[2]);
		if (m == 3)
			r = x[i];
		for (int j = 0; j < m; j++) {
			atb[j] += col[j] * r;
			for (int k = 0; k < m; k++)
				ata[j][k] += col[j] * col[k];
		}
	}
	if (acq_solve(ata, atb, m) < 0)
		return -1;
	if (m == 3) {
		p[0] = atb[0], p[1] = atb[1], p[2] = atb[2];
	} else {
		p[0] += atb[0], p[1] += atb[1], p[2] += atb[2], p[3] += atb[3];
	}
	return 0;
}

int acq_calib_measure(const float *x, size_t n, double fs_hz, double ref_hz, double ref_level,
		      double tol_pct, double freq_tol_pct, acq_calib_result *r, char *err,
		      size_t errlen)
{
	double mean = 0.0, ss = 0.0, f0, p[4], res = 0.0, t0;

	memset(r, 0, sizeof *r);
	if (!x || !(fs_hz > 0.0) || !(ref_hz > 0.0) || !(ref_level > 0.0) || n < 16) {
		snprintf(err, errlen, "too few samples to measure (%zu)", n);
		return -EINVAL;
	}
	for (size_t i = 0; i < n; i++) {
		if (!isfinite(x[i])) {
			snprintf(err, errlen, "sample %zu is not finite", i);
			return -EINVAL;
		}
		mean += x[i];
	}
	mean /= (double)n;
	for (size_t i = 0; i < n; i++)
		ss += (x[i] - mean) * (x[i] - mean);
	if (!(ss > 0.0)) {
		snprintf(err, errlen, "the axis is silent (is the exciter on it and running?)");
		return -EINVAL;
	}
	f0 = acq_crossings_hz(x, n, mean, sqrt(ss / (double)n), fs_hz);
	if (!(f0 > 0.0) || f0 * (double)n / fs_hz < 10.0 || f0 > 0.45 * fs_hz) {
		snprintf(err, errlen, "no sine found on the axis (fewer than 10 periods in %.2f s)",
			 (double)n / fs_hz);
		return -EINVAL;
	}
	p[0] = p[1] = p[2] = 0.0;
	p[3] = 2.0 * M_PI * f0;
	if (acq_fit_step(x, n, fs_hz, p, 3) < 0)
		goto singular;
	for (int it = 0; it < 8; it++) {
		double w = p[3];
		if (acq_fit_step(x, n, fs_hz, p, 4) < 0)
			goto singular;
		if (fabs(p[3] - w) < 1e-12 * w)
			break;
	}
	t0 = 0.5 * (double)(n - 1) / fs_hz;
	for (size_t i = 0; i < n; i++) {
		double t = (double)i / fs_hz - t0;
		double e = x[i] - (p[0] * cos(p[3] * t) + p[1] * sin(p[3] * t) + p[2]);
		res += e * e;
	}
	r->f_hz = p[3] / (2.0 * M_PI);
	r->level = sqrt(0.5 * (p[0] * p[0] + p[1] * p[1]));
	r->residual = sqrt(res / (double)n);
	if (!(r->level > 0.0) || !isfinite(r->f_hz)) {
		snprintf(err, errlen, "the sine fit did not converge");
		return -EINVAL;
	}
	r->deviation_pct = (r->level / ref_level - 1.0) * 100.0;
	r->freq_dev_pct = (r->f_hz / ref_hz - 1.0) * 100.0;
	r->correction = ref_level / r->level;
	r->pass = fabs(r->deviation_pct) <= tol_pct && fabs(r->freq_dev_pct) <= freq_tol_pct;
	return 0;
singular:
	snprintf(err, errlen, "the sine fit is singular (no usable sine)");
	return -EINVAL;
}

/* A JSON string of the few characters a device id, axis or path may hold. */
static void acq_json_str(FILE *f, const char *s)
{
	fputc('"', f);
	for (; *s; s++) {
		if (*s == '"' || *s == '\\')
			fprintf(f, "\\%c", *s);
		else if ((unsigned char)*s < 0x20)
			fprintf(f, "\\u%04x", (unsigned char)*s);
		else
			fputc(*s, f);
	}
	fputc('"', f);
}

int acq_calib_record(const acq_config *c, const acq_calib_result *r, const char *corrected,
		     double corrected_value, char *path, size_t pathlen, char *err, size_t errlen)
{
	char when[HAV_UTC_SIZE];
	time_t now = time(NULL);
	FILE *f;
	int fd, rc = 0;

	if ((size_t)snprintf(path, pathlen, "%s/calibration-%s.jsonl", c->state_dir,
			     c->device_id) >= pathlen) {
		snprintf(err, errlen, "%s: state directory path too long", c->state_dir);
		return -ENAMETOOLONG;
	}
	if (mkdir(c->state_dir, 0750) < 0 && errno != EEXIST) {
		snprintf(err, errlen, "%s: cannot make the state directory: %s", c->state_dir,
			 strerror(errno));
		return -errno;
	}
	fd = open(path, O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0640);
	if (fd < 0 || !(f = fdopen(fd, "a"))) {
		rc = -errno;
		snprintf(err, errlen, "%s: cannot append: %s", path, strerror(errno));
		if (fd >= 0)
			close(fd); /* unchecked: nothing was written through it */
		return rc;
	}
	hav_utc_string((int64_t)now, when, sizeof when);
	fprintf(f, "{\"time\":\"%s\",\"unix_s\":%lld,\"device_id\":", when, (long long)now);
	acq_json_str(f, c->device_id);
	fprintf(f, ",\"axis\":");
	acq_json_str(f, c->axis);
	fprintf(f, ",\"ref_hz\":%.9g,\"ref_level\":%.9g,\"f_hz\":%.9g,\"level\":%.9g,"
		   "\"residual\":%.6g,\"deviation_pct\":%.6g,\"freq_dev_pct\":%.6g,"
		   "\"tolerance_pct\":%.6g,\"pass\":%s,\"corrected\":",
		c->ref_hz, c->ref_level, r->f_hz, r->level, r->residual, r->deviation_pct,
		r->freq_dev_pct, c->tolerance_pct, r->pass ? "true" : "false");
	acq_json_str(f, corrected);
	fprintf(f, ",\"corrected_value\":%.9g,\"operator\":", corrected_value);
	acq_json_str(f, c->operator_id);
	fprintf(f, "}\n");
	/* the record is the evidence of the check: on disk before the exit status says so */
	if (fflush(f) != 0 || fsync(fileno(f)) < 0) {
		rc = -errno;
		snprintf(err, errlen, "%s: write: %s", path, strerror(errno));
	}
	if (fclose(f) != 0 && !rc) {
		rc = -errno;
		snprintf(err, errlen, "%s: close: %s", path, strerror(errno));
	}
	return rc;
}

/* The number after "KEY": in a record line, or -EINVAL. */
static int acq_json_number(const char *line, const char *key, double *v)
{
	char pat[40];
	const char *at;
	char *end;

	snprintf(pat, sizeof pat, "\"%s\":", key);
	if (!(at = strstr(line, pat)))
		return -EINVAL;
	at += strlen(pat);
	errno = 0;
	*v = strtod(at, &end);
	if (end == at || errno || (*end != ',' && *end != '}'))
		return -EINVAL;
	return 0;
}

int acq_calib_last(const acq_config *c, hav_producer_calibration *out, char *err,
		   size_t errlen)
{
	char path[512], buf[8192], want[160];
	struct stat st;
	ssize_t n;
	off_t from;
	long line_no = 0;
	double t, dev;
	int fd;

	memset(out, 0, sizeof *out);
	if ((size_t)snprintf(path, sizeof path, "%s/calibration-%s.jsonl", c->state_dir,
			     c->device_id) >= sizeof path) {
		snprintf(err, errlen, "%s: state directory path too long", c->state_dir);
		return -ENAMETOOLONG;
	}
	/* a state file: never a link, never blocking on a FIFO */
	fd = open(path, O_RDONLY | O_NOFOLLOW | O_NONBLOCK | O_CLOEXEC);
	if (fd < 0) {
		if (errno == ENOENT)
			return 0;
		snprintf(err, errlen, "%s: %s", path, errno == ELOOP ? "a symbolic link (refused)"
							     : strerror(errno));
		return -errno;
	}
	/* the closes below: read only */
	if (fstat(fd, &st) < 0 || !S_ISREG(st.st_mode)) {
		snprintf(err, errlen, "%s: not a regular file (refused)", path);
		close(fd);
		return -EINVAL;
	}
	if (st.st_size == 0) {
		close(fd);
		return 0;
	}
	/* the last record is within the file's last 8 KiB (a record is one short line) */
	from = st.st_size > (off_t)sizeof buf - 1 ? st.st_size - (off_t)sizeof buf + 1 : 0;
	n = pread(fd, buf, sizeof buf - 1, from);
	close(fd);
	if (n <= 0) {
		snprintf(err, errlen, "%s: read: %s", path, n < 0 ? strerror(errno) : "empty");
		return n < 0 ? -EIO : 0;
	}
	buf[n] = 0;
	if (memchr(buf, 0, (size_t)n)) {
		snprintf(err, errlen, "%s: holds a NUL byte (not a record file)", path);
		return -EINVAL;
	}
	while (n > 0 && (buf[n - 1] == '\n' || buf[n - 1] == ' '))
		buf[--n] = 0;
	char *last = strrchr(buf, '\n');
	last = last ? last + 1 : buf;
	if (last == buf && from > 0) {
		snprintf(err, errlen, "%s: its last record is longer than %zu bytes", path,
			 sizeof buf - 1);
		return -EINVAL;
	}
	for (const char *q = buf; q < last; q++)
		line_no += *q == '\n';
	if (from == 0)
		line_no++; /* lines counted from the file's start */
	else
		line_no = -1; /* only the tail was read */
	snprintf(want, sizeof want, "\"device_id\":\"%s\",", c->device_id);
	if (!strstr(last, want) || acq_json_number(last, "unix_s", &t) < 0 ||
	    acq_json_number(last, "deviation_pct", &dev) < 0 || !(t >= 1 && t <= 4294967295.0) ||
	    t != floor(t) || !isfinite(dev)) {
		if (line_no > 0)
			snprintf(err, errlen, "%s:%ld: not a calibration record of %s", path, line_no,
				 c->device_id);
		else
			snprintf(err, errlen, "%s: the last line is not a calibration record of %s",
				 path, c->device_id);
		return -EINVAL;
	}
	out->time_s = (int64_t)t;
	out->deviation_pct = dev;
	return 1;
}
