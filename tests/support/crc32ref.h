// SPDX-License-Identifier: MIT
// The CRC-32 of the persisted records and state blobs by its definition (IEEE 802.3,
// reflected, polynomial 0xedb88320), bit by bit: the tests' reference for dsp/crc32.c and the
// checksum with which they forge blobs and records.
#ifndef HAV_TEST_CRC32REF_H
#define HAV_TEST_CRC32REF_H

#include <stddef.h>
#include <stdint.h>

static inline uint32_t hav_test_crc32_ref(const void *p, size_t n)
{
	const unsigned char *b = p;
	uint32_t c = 0xffffffffu;

	for (size_t i = 0; i < n; i++) {
		c ^= b[i];
		for (int k = 0; k < 8; k++)
			c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
	}
	return ~c;
}

#endif
