/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * Numbers as outside text holds them: the one grammar that the CSV
 * reader, the rig file, the calibration files and the command line share,
 * and the one way numbers are written back as text (CSV, tables, JSON).
 *
 * A number is [+-] digits [. [digits]] [(e|E) [+-] digits], or with the
 * digits only after the point (".5"): what strtod() reads in the C locale,
 * less hexadecimal, NaN and infinity, which are refused, and less leading
 * white space. A number too large for a double is refused; one too small
 * becomes the nearest subnormal or zero, as strtod() gives it.
 *
 * Values are bit-identical to strtod()'s (correctly rounded, ties to even):
 * up to 19 significant digits are gathered into an integer m with a decimal
 * exponent e, and where m <= 2^53 and |e| <= 22 the double is m * 10^e or
 * m / 10^e, exact operands and one correctly rounded operation (Clinger's
 * fast path). Other numbers go through strtod() in a form without a decimal
 * point, so the process's locale does not matter.
 */

#include <stddef.h>

/*
 * Parses the number of len bytes at s (s need not be NUL-terminated).
 * Returns 0 and sets *ret_value, or -EINVAL when s is not such a number
 * (empty, spaces, trailing text), -EDOM for NaN or infinity text, -ERANGE
 * when it is too large for a double, -ENOMEM.
 */
int wb_number_parse(const char *s, size_t len, double *ret_value);

/* Room wb_number_format() needs at most, NUL included. */
#define WB_NUMBER_MAX 32

/*
 * Writes x into buf (size bytes) as a number that wb_number_parse() and
 * strtod() read back to the very same double (-0 stays -0), with as few
 * significant digits as printf's %.15g, %.16g or %.17g allow (or fewer,
 * for subnormal numbers): "0.1", "0.0005", "1e-05",
 * "-0.11642014732813835", "100". Returns the length (without the NUL),
 * -EDOM when x is NaN or infinite (the reader would refuse it), -ENOBUFS
 * when size is too small (WB_NUMBER_MAX always suffices).
 */
int wb_number_format(double x, char *buf, size_t size);
