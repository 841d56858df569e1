// SPDX-License-Identifier: MIT
// CRC-32 (IEEE 802.3, reflected, the zlib one) of the persisted records and state blobs.
#ifndef HAV_CRC32_H
#define HAV_CRC32_H

#include <stddef.h>
#include <stdint.h>

/** CRC-32 of n bytes at p (check value: "123456789" -> 0xcbf43926). */
uint32_t hav_crc32(const void *p, size_t n);

#endif
