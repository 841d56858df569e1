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

int hav_utf8_char_len(const char *s)
{
	const unsigned char *u = (const unsigned char *)s;
	int len = u[0] < 0x80 ? 1 : (u[0] & 0xe0) == 0xc0 && u[0] >= 0xc2 ? 2
		: (u[0] & 0xf0) == 0xe0 ? 3 : (u[0] & 0xf8) == 0xf0 && u[0] <= 0xf4 ? 4 : 0;

	if (!u[0])
		return 0;
	for (int k = 1; k < len; k++)
		if ((u[k] & 0xc0) != 0x80)
			return 0;
	/* overlong 3- and 4-byte forms, UTF-16 surrogates and code points past U+10FFFF */
	if (len == 3 && ((u[0] == 0xe0 && u[1] < 0xa0) || (u[0] == 0xed && u[1] >= 0xa0)))
		return 0;
	if (len == 4 && ((u[0] == 0xf0 && u[1] < 0x90) || (u[0] == 0xf4 && u[1] >= 0x90)))
		return 0;
	return len;
}

/* The code point of a valid UTF-8 character of len bytes */
static unsigned code_point(const unsigned char *u, int len)
{
	static const unsigned lead_mask[5] = { 0, 0x7f, 0x1f, 0x0f, 0x07 };
	unsigned cp = u[0] & lead_mask[len];

	for (int k = 1; k < len; k++)
		cp = cp << 6 | (u[k] & 0x3fu);
	return cp;
}

int hav_cli_quote_escapes(unsigned cp)
{
	/* the C0 and C1 controls and DEL (U+009B, the C1 CSI, opens an escape sequence on some
	 * terminals as ESC [ does); the Arabic letter mark, the zero-width characters and the
	 * left-to-right and right-to-left marks, the line and paragraph separators, the
	 * bidirectional embeddings, overrides and isolates, and the zero-width no-break space:
	 * they break a line, hide in it, or reorder what a terminal shows of it */
	static const unsigned range[][2] = {
		{ 0x00, 0x1f },	    { 0x7f, 0x9f },	{ 0x061c, 0x061c }, { 0x200b, 0x200f },
		{ 0x2028, 0x202e }, { 0x2066, 0x2069 }, { 0xfeff, 0xfeff },
	};
	for (size_t i = 0; i < sizeof range / sizeof range[0]; i++)
		if (cp >= range[i][0] && cp <= range[i][1])
			return 1;
	return 0;
}

/* One character of s as hav_cli_quote shows it: its length in s (*len) and in the
 * quotation; *esc when it is shown as \\xNN per byte (also a byte that is not part of a
 * character) */
static size_t quoted_char(const char *s, int *len, int *esc)
{
	const unsigned char *u = (const unsigned char *)s;

	*len = hav_utf8_char_len(s);
	*esc = *len == 0 || hav_cli_quote_escapes(code_point(u, *len));
	if (!*len)
		*len = 1;
	return *esc ? 4 * (size_t)*len : (size_t)*len;
}

const char *hav_cli_quote(const char *s, char *buf, size_t n)
{
	static const char cut[] = "...";
	size_t k = 0, total = 0;
	int len, esc;

	if (!n)
		return buf;
	for (const char *p = s; p && *p; p += len)
		total += quoted_char(p, &len, &esc);
	for (; s && *s; s += len) {
		size_t need = quoted_char(s, &len, &esc);
		/* all of it if it fits, else what fits before the marker of the cut */
		if (total + 1 > n && k + need + sizeof cut > n) {
			if (k + sizeof cut <= n)
				memcpy(buf + k, cut, sizeof cut);
			else
				buf[k] = 0;
			return buf;
		}
		if (esc)
			for (int i = 0; i < len; i++)
				k += (size_t)snprintf(buf + k, n - k, "\\x%02x", (unsigned char)s[i]);
		else {
			memcpy(buf + k, s, (size_t)len);
			k += (size_t)len;
		}
	}
	buf[k] = 0;
	return buf;
}
