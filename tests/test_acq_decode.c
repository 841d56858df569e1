// SPDX-License-Identifier: MIT
// Tests of havacq's sample decoding: ALSA PCM formats to m/s^2 as libsndfile scales them, IIO
// scan element types (endianness, shift, sign extension) and the kernel's scan layout.
#include <errno.h>
#include <stdint.h>
#include <string.h>

#include <criterion/criterion.h>

#include "support/check.h"
#include "../clients/havacq/havacq.h"

Test(acq_pcm, formats_scale_like_libsndfile)
{
	const float g[2] = {50.0f, 100.0f};
	float out[4];
	/* S16_LE: 0x4000 = 0.5 of full scale, 0x8000 = -1 */
	const uint8_t s16[] = {0x00, 0x40, 0x00, 0x80, 0xff, 0x7f, 0x01, 0x00};
	acq_pcm_decode(ACQ_FMT_S16_LE, s16, 2, 2, g, out);
	HAV_CHECK_DELTA(out[0], 25.0, 0.0);
	HAV_CHECK_DELTA(out[1], -100.0, 0.0);
	HAV_CHECK_DELTA(out[2], 50.0f * (32767.0f / 32768.0f), 0.0);
	HAV_CHECK_DELTA(out[3], 100.0f * (1.0f / 32768.0f), 0.0);
	/* S24_3LE: packed 3 bytes, sign from bit 23 */
	const uint8_t s24p[] = {0x00, 0x00, 0xc0, 0x00, 0x00, 0x20};
	acq_pcm_decode(ACQ_FMT_S24_3LE, s24p, 1, 2, g, out);
	HAV_CHECK_DELTA(out[0], -25.0, 0.0);
	HAV_CHECK_DELTA(out[1], 25.0, 0.0);
	/* S24_LE: the low three bytes of four, the top byte ignored */
	const uint8_t s24[] = {0x00, 0x00, 0x80, 0x55, 0x00, 0x00, 0x40, 0xaa};
	acq_pcm_decode(ACQ_FMT_S24_LE, s24, 1, 2, g, out);
	HAV_CHECK_DELTA(out[0], -50.0, 0.0);
	HAV_CHECK_DELTA(out[1], 50.0, 0.0);
	/* S32_LE */
	const uint8_t s32[] = {0x00, 0x00, 0x00, 0xe0, 0x00, 0x00, 0x00, 0x10};
	acq_pcm_decode(ACQ_FMT_S32_LE, s32, 1, 2, g, out);
	HAV_CHECK_DELTA(out[0], -12.5, 0.0);
	HAV_CHECK_DELTA(out[1], 12.5, 0.0);
	/* FLOAT_LE: the value times the gain */
	float f[2] = {0.25f, -0.5f};
	acq_pcm_decode(ACQ_FMT_FLOAT_LE, f, 1, 2, g, out);
	HAV_CHECK_DELTA(out[0], 12.5, 0.0);
	HAV_CHECK_DELTA(out[1], -50.0, 0.0);
	cr_assert_eq(acq_pcm_format_bytes(ACQ_FMT_S24_3LE), 3);
	cr_assert_eq(acq_pcm_format_bytes(ACQ_FMT_AUTO), 0);
	cr_assert_str_eq(acq_pcm_format_name(ACQ_FMT_S32_LE), "S32_LE");
}

Test(acq_iio, type_parse)
{
	acq_iio_type t;
	char err[200];

	cr_assert_eq(acq_iio_type_parse("be:s12/16>>4", &t, err, sizeof err), 0, "%s", err);
	cr_assert(t.be && t.is_signed && t.bits == 12 && t.storage == 16 && t.shift == 4);
	cr_assert_eq(acq_iio_type_parse("le:u20/32>>0\n", &t, err, sizeof err), 0, "%s", err);
	cr_assert(!t.be && !t.is_signed && t.bits == 20 && t.storage == 32 && t.shift == 0);
	cr_assert_eq(acq_iio_type_parse("le:s64/64>>0", &t, err, sizeof err), 0);
	cr_assert_eq(acq_iio_type_parse("be:s20/32X1>>4", &t, err, sizeof err), 0);
	static const char *const bad[] = {"", "xe:s12/16>>4", "be:x12/16>>4", "be:s12-16>>4",
					  "be:s12/16", "be:s12/16>>x", "be:s12/24>>0",
					  "be:s0/16>>0", "be:s17/16>>0", "be:s12/16>>5",
					  "be:s12/16>>4 junk", "be:s16/16X3>>0"};
	for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
		err[0] = 0;
		cr_assert_eq(acq_iio_type_parse(bad[i], &t, err, sizeof err), -EINVAL, "%s", bad[i]);
		cr_assert(strstr(err, "expected e.g."), "%s: %s", bad[i], err);
	}
}

Test(acq_iio, decode_shift_and_sign)
{
	acq_iio_type t;
	char err[200];

	/* adxl372-like: 12 significant bits, big endian, shifted left by 4 in 16 */
	acq_iio_type_parse("be:s12/16>>4", &t, err, sizeof err);
	const uint8_t m5[] = {0xff, 0xb0}, p2047[] = {0x7f, 0xf0}, m2048[] = {0x80, 0x0f};
	cr_assert_eq(acq_iio_decode(&t, m5), -5);
	cr_assert_eq(acq_iio_decode(&t, p2047), 2047);
	cr_assert_eq(acq_iio_decode(&t, m2048), -2048); /* the low 4 bits are not data */
	/* adxl355-like: 20 bits in 32, little endian, shifted by 4 */
	acq_iio_type_parse("le:s20/32>>4", &t, err, sizeof err);
	int32_t v = -123456;
	uint32_t u = (uint32_t)v << 4 | 0xfu;
	const uint8_t le[] = {(uint8_t)u, (uint8_t)(u >> 8), (uint8_t)(u >> 16), (uint8_t)(u >> 24)};
	cr_assert_eq(acq_iio_decode(&t, le), -123456);
	/* unsigned: no sign extension */
	acq_iio_type_parse("le:u12/16>>0", &t, err, sizeof err);
	const uint8_t ux[] = {0xff, 0xff};
	cr_assert_eq(acq_iio_decode(&t, ux), 4095);
	/* the timestamp */
	acq_iio_type_parse("le:s64/64>>0", &t, err, sizeof err);
	uint64_t ts = UINT64_C(1234567890123456789);
	uint8_t b[8];
	for (int i = 0; i < 8; i++)
		b[i] = (uint8_t)(ts >> (8 * i));
	cr_assert_eq((uint64_t)acq_iio_decode(&t, b), ts);
}

/* iio_compute_scan_bytes (drivers/iio/industrialio-buffer.c): each element aligned to its
 * own size, the scan padded to its largest */
Test(acq_iio, layout_like_the_kernel)
{
	acq_iio_elem e[4];
	char err[200];

	memset(e, 0, sizeof e);
	for (int i = 0; i < 3; i++)
		acq_iio_type_parse("be:s12/16>>4", &e[i].type, err, sizeof err);
	acq_iio_type_parse("le:s64/64>>0", &e[3].type, err, sizeof err);
	cr_assert_eq(acq_iio_layout(e, 4), 16);
	cr_assert(e[0].offset == 0 && e[1].offset == 2 && e[2].offset == 4 && e[3].offset == 8);
	/* y disabled: x, z, timestamp */
	e[1] = e[2], e[2] = e[3];
	cr_assert_eq(acq_iio_layout(e, 3), 16);
	cr_assert(e[0].offset == 0 && e[1].offset == 2 && e[2].offset == 8);
	/* three 16-bit elements alone: 6 bytes */
	cr_assert_eq(acq_iio_layout(e, 2), 4);
	acq_iio_type_parse("be:s12/16>>4", &e[2].type, err, sizeof err);
	cr_assert_eq(acq_iio_layout(e, 3), 6);
	/* 32-bit samples after a 16-bit one are aligned to 4 */
	acq_iio_type_parse("le:s20/32>>4", &e[1].type, err, sizeof err);
	cr_assert_eq(acq_iio_layout(e, 3), 12);
	cr_assert(e[1].offset == 4 && e[2].offset == 8);
}
