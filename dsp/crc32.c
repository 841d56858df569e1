// SPDX-License-Identifier: MIT
// CRC-32 (IEEE 802.3, reflected, the zlib one) of the persisted records and state blobs.
#include "crc32.h"

#include <limits.h>
#include <zlib.h>

uint32_t hav_crc32(const void *p, size_t n)
{
	const Bytef *b = p;
	uLong c = crc32(0L, Z_NULL, 0);

	/* zlib's (table-driven, several bytes a step); its length is a uInt */
	while (n > 0) {
		uInt k = n > UINT_MAX ? UINT_MAX : (uInt)n;
		c = crc32(c, b, k);
		b += k;
		n -= k;
	}
	return (uint32_t)c;
}
