/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "crc32.h"

#include <pthread.h>

/*
 * The CRC of zlib and PNG, from its definition: polynomial 0x04C11DB7,
 * bits taken least significant first (so the register shifts right and the
 * polynomial is reflected, 0xEDB88320), register preset to all ones, result
 * complemented. Eight bytes at a time ("slicing by 8"): table k gives the
 * effect of a byte followed by k zero bytes, so eight lookups replace
 * sixty-four steps; tables made once, from the bitwise algorithm.
 */

#define CRC_POLY UINT32_C(0xEDB88320)

static uint32_t crc_table[8][256];
static pthread_once_t crc_once = PTHREAD_ONCE_INIT;

static void crc_init(void)
{
	for (uint32_t i = 0; i < 256; i++) {
		uint32_t c = i;
		for (int k = 0; k < 8; k++)
			c = (c >> 1) ^ ((c & 1u) ? CRC_POLY : 0u);
		crc_table[0][i] = c;
	}
	for (int t = 1; t < 8; t++)
		for (int i = 0; i < 256; i++)
			crc_table[t][i] = (crc_table[t - 1][i] >> 8) ^
			                  crc_table[0][crc_table[t - 1][i] & 0xff];
}

uint32_t wb_crc32(const void *data, size_t n)
{
	const uint8_t *p = data;
	uint32_t c = UINT32_C(0xFFFFFFFF);

	pthread_once(&crc_once, crc_init);
	for (; n >= 8; n -= 8, p += 8) {
		uint32_t lo = c ^ ((uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 |
		                   (uint32_t)p[3] << 24);
		uint32_t hi = (uint32_t)p[4] | (uint32_t)p[5] << 8 | (uint32_t)p[6] << 16 |
		              (uint32_t)p[7] << 24;
		c = crc_table[7][lo & 0xff] ^ crc_table[6][(lo >> 8) & 0xff] ^
		    crc_table[5][(lo >> 16) & 0xff] ^ crc_table[4][lo >> 24] ^
		    crc_table[3][hi & 0xff] ^ crc_table[2][(hi >> 8) & 0xff] ^
		    crc_table[1][(hi >> 16) & 0xff] ^ crc_table[0][hi >> 24];
	}
	while (n--)
		c = (c >> 8) ^ crc_table[0][(c ^ *p++) & 0xff];
	return ~c;
}
