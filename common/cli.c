// SPDX-License-Identifier: MIT
// Command-line helpers: strict number and duration parsing with one-line messages.
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"

int hav_cli_double(const char *s, const char *what, double lo, double hi, double *out,
		   char *err, size_t errlen)
{
	char *end, q[160];
	double v;

	if (!s || !*s) {
		snprintf(err, errlen, "%s: missing value (expected a number)", what);
		return -EINVAL;
	}
	errno = 0;
	v = strtod(s, &end);
	if (*end || errno == ERANGE || !isfinite(v)) {
		snprintf(err, errlen, "%s: \"%s\" is not a finite number", what,
			 hav_cli_quote(s, q, sizeof q));
		return -EINVAL;
	}
	if (v < lo || v > hi) {
		snprintf(err, errlen, "%s: %s is out of range (expected %g to %g)", what,
			 hav_cli_quote(s, q, sizeof q), lo, hi);
		return -EINVAL;
	}
	*out = v;
	return 0;
}

int hav_cli_long(const char *s, const char *what, long lo, long hi, long *out, char *err,
		 size_t errlen)
{
	char *end, q[160];
	long v;

	if (!s || !*s) {
		snprintf(err, errlen, "%s: missing value (expected an integer)", what);
		return -EINVAL;
	}
	errno = 0;
	v = strtol(s, &end, 10);
	if (*end || errno == ERANGE) {
		snprintf(err, errlen, "%s: \"%s\" is not an integer", what,
			 hav_cli_quote(s, q, sizeof q));
		return -EINVAL;
	}
	if (v < lo || v > hi) {
		snprintf(err, errlen, "%s: %s is out of range (expected %ld to %ld)", what,
			 hav_cli_quote(s, q, sizeof q), lo, hi);
		return -EINVAL;
	}
	*out = v;
	return 0;
}

int hav_cli_duration(const char *s, const char *what, double *out_s, char *err, size_t errlen)
{
	char *end, q[160];
	double v, mul = 1.0;

	if (!s || !*s)
		goto bad;
	errno = 0;
	v = strtod(s, &end);
	if (end == s || errno == ERANGE || !isfinite(v) || v < 0)
		goto bad;
	if (!strcmp(end, "h"))
		mul = 3600.0;
	else if (!strcmp(end, "m") || !strcmp(end, "min"))
		mul = 60.0;
	else if (strcmp(end, "s") && *end)
		goto bad;
	/* a number may fit and its seconds not (1e308h) */
	if (!isfinite(v * mul))
		goto bad;
	*out_s = v * mul;
	return 0;
bad:
	snprintf(err, errlen, "%s: \"%s\" is not a duration (expected e.g. 2.5h, 90m, 3600s)",
		 what, hav_cli_quote(s, q, sizeof q));
	return -EINVAL;
}

const char *hav_cli_quote(const char *s, char *buf, size_t n)
{
	size_t k = 0;

	for (; s && *s && k + 5 < n; s++) {
		unsigned char ch = (unsigned char)*s;
		if (ch < 0x20 || ch == 0x7f)
			k += (size_t)snprintf(buf + k, n - k, "\\x%02x", ch);
		else
			buf[k++] = (char)ch;
	}
	buf[k] = 0;
	return buf;
}
