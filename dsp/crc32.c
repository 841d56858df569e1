// SPDX-License-Identifier: MIT
// CRC-32 (IEEE 802.3, reflected, the zlib one) of the persisted records and state blobs.
#include "crc32.h"

uint32_t hav_crc32(const void *p, size_t n)
{
	const unsigned char *b = p;
	uint32_t c = 0xffffffffu;

	/* bitwise: the records are small and written at most once a second */
	for (size_t i = 0; i < n; i++) {
		c ^= b[i];
		for (int k = 0; k < 8; k++)
			c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
	}
	return ~c;
}
