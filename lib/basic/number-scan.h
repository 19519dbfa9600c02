/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * The scanner behind wb_number_parse() (number.h), inline for the CSV
 * reader's inner loop, where a call per field cost a fifth of the time.
 * Readers of number.h's grammar include this; nobody else needs it.
 */

#include <errno.h>
#include <float.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

/* Clinger's fast path is exact only when every double operation rounds
 * once, to double: not so with x87 extended precision. */
#if defined(FLT_EVAL_METHOD) && FLT_EVAL_METHOD == 0
#define WB_NUMBER_FAST_PATH 1
#else
#define WB_NUMBER_FAST_PATH 0
#endif

#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
#define WB_NUMBER_SWAR 1
#else
#define WB_NUMBER_SWAR 0
#endif

#define WB_NUMBER_TWO_53 (UINT64_C(1) << 53)

/* Powers of ten that are exact doubles (5^22 < 2^53): 1e0 .. 1e22. */
extern const double wb_number_pow10_exact[23];

static inline bool wb_number_is_digit(char c)
{
	return (unsigned char)(c - '0') < 10;
}

/* The value of eight digits, '0' already taken from each byte, the first
 * in the lowest byte (the well-known multiply-and-shift of fast_float). */
static inline uint64_t wb_number_eight_digits(uint64_t v)
{
	const uint64_t mask = UINT64_C(0x000000FF000000FF);
	const uint64_t mul1 = UINT64_C(0x000F424000000064); /* 100 + (10^6 << 32) */
	const uint64_t mul2 = UINT64_C(0x0000271000000001); /* 1 + (10^4 << 32) */
	v = v * 10 + (v >> 8);
	return (((v & mask) * mul1) + (((v >> 16) & mask) * mul2)) >> 32;
}

/*
 * Adds the digits at p to *m (m = m * 10 + d each; it wraps past 19 digits,
 * which the caller sees from the count) and returns where they end. Eight
 * bytes at a time where eight are there: the number of digits comes from
 * a mask, not from a branch per digit, so varying lengths cost no
 * mispredicted branches.
 */
static inline const char *wb_number_scan_digits(const char *p, const char *end, uint64_t *m)
{
	static const uint64_t pow10_u64[] = {
		1, 10, 100, 1000, 10000, 100000, 1000000, 10000000, 100000000,
	};
	uint64_t acc = *m;

#if WB_NUMBER_SWAR
	while (end - p >= 8) {
		uint64_t v;
		memcpy(&v, p, sizeof(v));
		/* High bit of each byte that is not '0'..'9'. Bytes after the
		 * first such one may be wrong (carries), never those before. */
		uint64_t nondigit = ((v + UINT64_C(0x4646464646464646)) |
		                     (v - UINT64_C(0x3030303030303030))) &
		                    UINT64_C(0x8080808080808080);
		unsigned k = nondigit ? (unsigned)__builtin_ctzll(nondigit) >> 3 : 8;
		v -= UINT64_C(0x3030303030303030);
		/* Keep the k digits, moved up: the bytes below read as leading
		 * zeros. */
		v = k ? v << (8 * (8 - k)) : 0;
		acc = acc * pow10_u64[k] + wb_number_eight_digits(v);
		p += k;
		if (k < 8) {
			*m = acc;
			return p;
		}
	}
#endif
	while (p < end && wb_number_is_digit(*p))
		acc = acc * 10 + (unsigned)(*p++ - '0');
	*m = acc;
	return p;
}

/*
 * The rest of wb_number_scan() for what is not plain "-0.1164201": an
 * exponent, more than 19 digits, large or tiny values. p is after the
 * mantissa digits_start.. and m holds them when there are at most 19.
 */
int wb_number_scan_rest(const char **pp, const char *p, const char *end, const char *digits_start,
                        uint64_t m, size_t ndig, size_t nfrac, bool neg, double *ret_value);

/*
 * Reads one number starting at *pp (not beyond end) and leaves *pp after
 * it; the caller checks what follows. Returns 0, -EINVAL when there is no
 * number there, -ERANGE when it is too large, -ENOMEM.
 */
static inline __attribute__((always_inline)) int wb_number_scan(const char **pp, const char *end,
                                                                double *ret_value)
{
	const char *p = *pp;
	bool neg = false;

	if (p < end && (*p == '-' || *p == '+')) {
		neg = *p == '-';
		p++;
	}
	/* The digits, whatever they are, into m (it wraps past 19 digits;
	 * then wb_number_scan_rest() counts again). */
	const char *digits_start = p;
	uint64_t m = 0;
	p = wb_number_scan_digits(p, end, &m);
	size_t ndig = (size_t)(p - digits_start);
	size_t nfrac = 0;
	if (p < end && *p == '.') {
		const char *f = ++p;
		p = wb_number_scan_digits(p, end, &m);
		nfrac = (size_t)(p - f);
		ndig += nfrac;
	}
	if (ndig == 0)
		return -EINVAL;
	/* The common case, in one test: no exponent, m / 10^nfrac exact
	 * operands (10^0 = 1 too), one correctly rounded division. */
	if (WB_NUMBER_FAST_PATH && ndig <= 19 && m <= WB_NUMBER_TWO_53 && nfrac <= 22 &&
	    (p == end || (*p != 'e' && *p != 'E'))) {
		double v = (double)m / wb_number_pow10_exact[nfrac];
		*ret_value = neg ? -v : v;
		*pp = p;
		return 0;
	}
	return wb_number_scan_rest(pp, p, end, digits_start, m, ndig, nfrac, neg, ret_value);
}
