/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * The C side of libdouble-conversion for number.c. Built without
 * exceptions and RTTI and calling only static functions (no function-local
 * statics, no allocation), so the object needs nothing of the C++ runtime
 * and every program links with the C compiler (meson.build).
 */
#include "dtoa.h"

#include <double-conversion/double-to-string.h>

using double_conversion::DoubleToStringConverter;

static int digits_of(double x, DoubleToStringConverter::DtoaMode mode, int ndigits, char *digits,
                     int *ret_point)
{
	bool negative;
	int length, point;

	DoubleToStringConverter::DoubleToAscii(x, mode, ndigits, digits, WB_DTOA_MAX, &negative,
	                                       &length, &point);
	/* PRECISION may leave zeros at the end; the callers want none. */
	while (length > 1 && digits[length - 1] == '0')
		length--;
	digits[length] = '\0';
	*ret_point = point;
	return length;
}

int wb_dtoa_shortest(double x, char digits[WB_DTOA_MAX], int *ret_point)
{
	return digits_of(x, DoubleToStringConverter::SHORTEST, 0, digits, ret_point);
}

int wb_dtoa_precision(double x, int ndigits, char digits[WB_DTOA_MAX], int *ret_point)
{
	if (ndigits < 1)
		ndigits = 1;
	if (ndigits > WB_DTOA_MAX - 1)
		ndigits = WB_DTOA_MAX - 1;
	return digits_of(x, DoubleToStringConverter::PRECISION, ndigits, digits, ret_point);
}
