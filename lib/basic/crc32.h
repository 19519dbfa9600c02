/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * CRC-32/ISO-HDLC, the CRC of zlib, PNG and the trace files
 * (schemas/trace-format.md): check value 0xCBF43926 for "123456789".
 */

#include <stddef.h>
#include <stdint.h>

/* The CRC of n bytes at p (p may be NULL when n is 0). Thread-safe. */
uint32_t wb_crc32(const void *p, size_t n);
