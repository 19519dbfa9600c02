/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * The decimal digits of a double, from libdouble-conversion (C++, behind
 * the C functions of dtoa.cc): what number.c's writer lays out. Nothing
 * else needs it.
 *
 * Digits are written without sign, point or trailing zeros and
 * NUL-terminated; the value is 0.DIGITS x 10^point (0.1 is "1" with point
 * 0, 100 is "1" with point 3). x must be finite and not zero.
 */

#ifdef __cplusplus
extern "C" {
#endif

/* Room for the digits of either function, NUL included. */
#define WB_DTOA_MAX 18

/*
 * The fewest digits that read back to |x| (Grisu3, exact bignum arithmetic
 * where Grisu3 cannot decide), the nearest to |x| of those; of two equally
 * near, the even one in version 3.2 (the header says the one farther from
 * zero). Returns how many (1..17).
 */
int wb_dtoa_shortest(double x, char digits[WB_DTOA_MAX], int *ret_point);

/*
 * |x| rounded to ndigits (1..17) significant digits, ties away from zero.
 * Returns how many digits are written (fewer when the rest are zeros).
 */
int wb_dtoa_precision(double x, int ndigits, char digits[WB_DTOA_MAX], int *ret_point);

#ifdef __cplusplus
}
#endif
