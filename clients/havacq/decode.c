// SPDX-License-Identifier: MIT
// havacq sample decoding: ALSA PCM formats and IIO scan elements (pure arithmetic).
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "havacq.h"

static const char *const acq_fmt_names[ACQ_FMT_COUNT] = {
	[ACQ_FMT_AUTO] = "auto",       [ACQ_FMT_S16_LE] = "S16_LE", [ACQ_FMT_S24_LE] = "S24_LE",
	[ACQ_FMT_S24_3LE] = "S24_3LE", [ACQ_FMT_S32_LE] = "S32_LE", [ACQ_FMT_FLOAT_LE] = "FLOAT_LE",
};

const char *acq_pcm_format_name(int fmt)
{
	return fmt >= 0 && fmt < ACQ_FMT_COUNT ? acq_fmt_names[fmt] : "?";
}

size_t acq_pcm_format_bytes(int fmt)
{
	switch (fmt) {
	case ACQ_FMT_S16_LE: return 2;
	case ACQ_FMT_S24_3LE: return 3;
	case ACQ_FMT_S24_LE: case ACQ_FMT_S32_LE: case ACQ_FMT_FLOAT_LE: return 4;
	default: return 0;
	}
}

static uint32_t acq_le32(const uint8_t *p)
{
	return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

/* The integer sample and the reciprocal of its full scale; libsndfile normalises integer
 * PCM the same way (x * 1/0x8000, x * 1/0x80000000, in float), so that a recording of the
 * same samples replayed by havreplay gives the same floats. */
static float acq_sample(int fmt, const uint8_t *p)
{
	switch (fmt) {
	case ACQ_FMT_S16_LE:
		return (float)(int16_t)(uint16_t)(p[0] | p[1] << 8) * (1.0f / 32768.0f);
	case ACQ_FMT_S24_3LE: {
		uint32_t u = (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16;
		return (float)((int32_t)(u << 8) >> 8) * (1.0f / 8388608.0f);
	}
	case ACQ_FMT_S24_LE: /* 24 bits in the low three bytes of a 32-bit container */
		return (float)((int32_t)(acq_le32(p) << 8) >> 8) * (1.0f / 8388608.0f);
	case ACQ_FMT_S32_LE:
		return (float)(int32_t)acq_le32(p) * (1.0f / 2147483648.0f);
	case ACQ_FMT_FLOAT_LE: {
		uint32_t u = acq_le32(p);
		float f;
		memcpy(&f, &u, sizeof f);
		return f;
	}
	default:
		return 0.0f;
	}
}

void acq_pcm_decode(int fmt, const void *buf, size_t n, int nch, const float *gain, float *out)
{
	const uint8_t *p = buf;
	size_t bytes = acq_pcm_format_bytes(fmt);

	for (size_t i = 0; i < n; i++)
		for (int c = 0; c < nch; c++, p += bytes)
			out[i * (size_t)nch + (size_t)c] = acq_sample(fmt, p) * gain[c];
}

/* ---- IIO ---- */

static int acq_type_fail(const char *s, const char *why, char *err, size_t errlen)
{
	snprintf(err, errlen, "\"%s\": %s (expected e.g. be:s12/16>>4 or le:s64/64>>0)", s, why);
	return -EINVAL;
}

static int acq_parse_uint(const char **p, unsigned *v)
{
	char *end;
	unsigned long u;

	if (**p < '0' || **p > '9')
		return -1;
	u = strtoul(*p, &end, 10);
	if (u > 1024)
		return -1;
	*v = (unsigned)u;
	*p = end;
	return 0;
}

int acq_iio_type_parse(const char *s, acq_iio_type *t, char *err, size_t errlen)
{
	const char *p = s;
	unsigned repeat = 1;

	memset(t, 0, sizeof *t);
	if (!s)
		return acq_type_fail("", "missing", err, errlen);
	if (!strncmp(p, "be:", 3))
		t->be = 1;
	else if (strncmp(p, "le:", 3))
		return acq_type_fail(s, "the endianness is neither be nor le", err, errlen);
	p += 3;
	if (*p != 's' && *p != 'u')
		return acq_type_fail(s, "the sign is neither s nor u", err, errlen);
	t->is_signed = *p++ == 's';
	if (acq_parse_uint(&p, &t->bits) < 0 || *p++ != '/' || acq_parse_uint(&p, &t->storage) < 0)
		return acq_type_fail(s, "not BITS/STORAGE", err, errlen);
	if (*p == 'X') {
		p++;
		if (acq_parse_uint(&p, &repeat) < 0)
			return acq_type_fail(s, "a repeat count that is not a number", err, errlen);
	}
	if (strncmp(p, ">>", 2))
		return acq_type_fail(s, "no >>SHIFT", err, errlen);
	p += 2;
	if (acq_parse_uint(&p, &t->shift) < 0)
		return acq_type_fail(s, "the shift is not a number", err, errlen);
	while (*p == '\n' || *p == ' ')
		p++;
	if (*p)
		return acq_type_fail(s, "trailing characters", err, errlen);
	if (t->storage != 8 && t->storage != 16 && t->storage != 32 && t->storage != 64)
		return acq_type_fail(s, "the storage is not 8, 16, 32 or 64 bits", err, errlen);
	if (t->bits < 1 || t->bits > t->storage)
		return acq_type_fail(s, "the bits are 0 or more than the storage", err, errlen);
	if (t->shift + t->bits > t->storage)
		return acq_type_fail(s, "shift plus bits exceed the storage", err, errlen);
	if (repeat != 1)
		return acq_type_fail(s, "repeated elements are not supported", err, errlen);
	return 0;
}

int64_t acq_iio_decode(const acq_iio_type *t, const uint8_t *p)
{
	unsigned bytes = t->storage / 8;
	uint64_t u = 0, mask;

	for (unsigned i = 0; i < bytes; i++)
		u |= (uint64_t)p[t->be ? i : bytes - 1 - i] << (8 * (bytes - 1 - i));
	u >>= t->shift;
	mask = t->bits == 64 ? ~UINT64_C(0) : (UINT64_C(1) << t->bits) - 1;
	u &= mask;
	if (t->is_signed && t->bits < 64 && (u >> (t->bits - 1)) & 1u)
		u |= ~mask;
	return (int64_t)u;
}

size_t acq_iio_layout(acq_iio_elem *e, size_t n)
{
	size_t bytes = 0, largest = 1;

	for (size_t i = 0; i < n; i++) {
		size_t len = e[i].type.storage / 8;
		bytes = (bytes + len - 1) / len * len;
		e[i].offset = bytes;
		bytes += len;
		if (len > largest)
			largest = len;
	}
	return (bytes + largest - 1) / largest * largest;
}
