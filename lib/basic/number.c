/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "number.h"
#include "dtoa.h"
#include "number-scan.h"

#include <errno.h>
#include <float.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

const double wb_number_pow10_exact[23] = {
	1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,  1e8,  1e9,  1e10, 1e11,
	1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
};

/*
 * The slow path: the number's digits again, written without a decimal
 * point ("-123456e-9") so that strtod()'s locale cannot matter, then
 * strtod(). Correctly rounded, as the fast path is, so the result is the
 * one strtod() gives for the original text.
 */
static int slow_number(const char *s, const char *end, bool neg, int64_t exp_given,
                       double *ret_value)
{
	char small[128];
	char *buf = small;
	size_t ndig = 0, nfrac = 0;
	bool frac = false;
	int r = 0;

	for (const char *p = s; p < end && (wb_number_is_digit(*p) || *p == '.'); p++)
		ndig++;
	/* sign, digits, 'e', sign, 20 exponent digits, NUL */
	size_t need = ndig + 24;
	if (need > sizeof(small)) {
		buf = malloc(need);
		if (!buf)
			return -ENOMEM;
	}

	char *q = buf;
	if (neg)
		*q++ = '-';
	char *digits = q;
	for (const char *p = s; p < end && (wb_number_is_digit(*p) || *p == '.'); p++) {
		if (*p == '.') {
			frac = true;
			continue;
		}
		if (frac)
			nfrac++;
		if (q == digits && *p == '0')
			continue; /* leading zero */
		*q++ = *p;
	}
	if (q == digits)
		*q++ = '0';
	/* Both terms are far from overflow: exp_given is clamped to ±1e9 and
	 * nfrac is at most the length of the input. */
	int64_t e = exp_given - (int64_t)nfrac;
	if (e < -2000000000)
		e = -2000000000;
	snprintf(q, need - (size_t)(q - buf), "e%" PRId64, e);

	char *stop;
	double v = strtod(buf, &stop);
	if (*stop != '\0')
		r = -EINVAL; /* cannot happen: the text was checked */
	else if (isinf(v))
		r = -ERANGE;
	else
		*ret_value = v;
	if (buf != small)
		free(buf);
	return r;
}

/*
 * The significant digits of the mantissa text [s, end) ("0012.50"): at most
 * the first 19 of them in *ret_m, with *ret_e10 the decimal exponent that
 * goes with them. Returns how many there are, 20 meaning more than 19.
 */
static int significant_digits(const char *s, const char *end, uint64_t *ret_m, int64_t *ret_e10)
{
	uint64_t m = 0;
	int64_t e10 = 0;
	int nsig = 0;
	bool frac = false;

	for (const char *p = s; p < end; p++) {
		if (*p == '.') {
			frac = true;
			continue;
		}
		unsigned d = (unsigned)(*p - '0');
		if (nsig == 0 && d == 0) {
			e10 -= frac;
			continue;
		}
		if (nsig < 19) {
			m = m * 10 + d;
			nsig++;
			e10 -= frac;
		} else {
			nsig = 20;
			break;
		}
	}
	*ret_m = m;
	*ret_e10 = e10;
	return nsig;
}

int wb_number_scan_rest(const char **pp, const char *p, const char *end, const char *digits_start,
                        uint64_t m, size_t ndig, size_t nfrac, bool neg, double *ret_value)
{
	const char *digits_end = p;
	int64_t exp_given = 0;

	if (p < end && (*p == 'e' || *p == 'E')) {
		p++;
		bool eneg = false;
		if (p < end && (*p == '-' || *p == '+')) {
			eneg = *p == '-';
			p++;
		}
		if (p >= end || !wb_number_is_digit(*p))
			return -EINVAL;
		for (; p < end && wb_number_is_digit(*p); p++)
			if (exp_given < 1000000000)
				exp_given = exp_given * 10 + (*p - '0');
		if (eneg)
			exp_given = -exp_given;
	}
	*pp = p;

	int nsig = 0;
	int64_t e10 = -(int64_t)nfrac;
	if (ndig > 19)
		/* Leading zeros do not count: "0.000000000000000000012". */
		nsig = significant_digits(digits_start, digits_end, &m, &e10);
	if (m == 0) {
		/* Only zeros: m is 0 only then (the digit window starts at
		 * the first digit that is not). */
		*ret_value = neg ? -0.0 : 0.0;
		return 0;
	}
	if (WB_NUMBER_FAST_PATH && nsig <= 19 && m <= WB_NUMBER_TWO_53) {
		int64_t e = e10 + exp_given;
		double v = (double)m;
		bool ok = true;
		if (e < 0 && e >= -22) {
			v /= wb_number_pow10_exact[-e];
		} else if (e >= 0 && e <= 22) {
			v *= wb_number_pow10_exact[e];
		} else if (e > 22 && e <= 22 + 15) {
			/* "1e30": m * 10^(e-22) may still be an integer below
			 * 2^53, then one rounding remains. */
			uint64_t mm = m;
			for (int64_t k = 22; k < e && ok; k++) {
				if (mm > WB_NUMBER_TWO_53 / 10)
					ok = false;
				else
					mm *= 10;
			}
			v = (double)mm * wb_number_pow10_exact[22];
		} else {
			ok = false;
		}
		if (ok) {
			*ret_value = neg ? -v : v;
			return 0;
		}
	}
	return slow_number(digits_start, digits_end, neg, exp_given, ret_value);
}

int wb_number_parse(const char *s, size_t len, double *ret_value)
{
	const char *p = s, *end = s + len;
	double v;
	int r;

	r = wb_number_scan(&p, end, &v);
	if (r == -EINVAL || ((r == 0 || r == -ERANGE) && p != end)) {
		/* NaN and infinity, which strtod() takes, get their own code. */
		const char *q = s;
		if (q < end && (*q == '+' || *q == '-'))
			q++;
		size_t n = (size_t)(end - q);
		if ((n == 3 && strncasecmp(q, "inf", 3) == 0) ||
		    (n == 8 && strncasecmp(q, "infinity", 8) == 0) ||
		    (n == 3 && strncasecmp(q, "nan", 3) == 0) ||
		    (n >= 5 && strncasecmp(q, "nan(", 4) == 0 && q[n - 1] == ')'))
			return -EDOM;
		return -EINVAL;
	}
	if (r < 0)
		return r;
	*ret_value = v;
	return 0;
}

/*
 * The writer gives what its first version gave, the first of printf's
 * %.15g, %.16g and %.17g (for subnormal numbers %.1g, %.2g, ...) that
 * reads back, with digits from libdouble-conversion instead of up to three
 * snprintf() calls and parses. Where the shortest digits have at most 15
 * digits, %.15g gives them; with 16 or 17, %.16g or %.17g gives the
 * nearest such digits, as libdouble-conversion does, but for two cases:
 *
 *  - A tie, where |x| lies exactly halfway between two decimals of 16 or
 *    17 digits (x = n + 0.25 between 2^50 and 2^51, 2^-24): printf rounds
 *    it to the even digit. libdouble-conversion's header promises the
 *    digit away from zero; version 3.2 gives the even one for the
 *    shortest digits (its exact bignum code), the one away from zero for
 *    a given number of digits. Both are made even here.
 *  - A power of two, whose lower neighbour is nearer than its upper one:
 *    the shortest 16 digits may lie above it while the nearest 16 digits,
 *    %.16g's, lie below and do not read back; then %.17g is written.
 */

/*
 * Whether |x| lies exactly halfway between the n-digit decimal d[0..n) x
 * 10^(point - n) (n is 16 or 17) and the one a unit nearer zero, that is,
 * is h x 10^q with h = 10 d - 5 (odd, below 10^18) and q = point - n - 1.
 * h's odd part is above 2^53, so q >= 0 is impossible; for q < 0, |x| =
 * (h / 5^-q) / 2^-q is dyadic only when 5^-q divides h (so -q <= 25), and
 * then h / 5^-q is odd: |x|'s lowest bit is 2^q and its odd part times
 * 5^-q is h.
 */
static bool halfway_below(double x, const char *d, int n, int point)
{
	static const uint64_t pow5[26] = {
		1u,
		5u,
		25u,
		125u,
		625u,
		3125u,
		15625u,
		78125u,
		390625u,
		1953125u,
		9765625u,
		48828125u,
		244140625u,
		1220703125u,
		6103515625u,
		30517578125u,
		152587890625u,
		762939453125u,
		3814697265625u,
		19073486328125u,
		95367431640625u,
		476837158203125u,
		2384185791015625u,
		11920928955078125u,
		59604644775390625u,
		298023223876953125u,
	};
	const int q = point - n - 1;
	uint64_t b;

	if (q >= 0 || q < -25)
		return false;
	memcpy(&b, &x, sizeof(b));
	const unsigned biased = (unsigned)(b >> 52) & 0x7ff;
	uint64_t mant = b & ((UINT64_C(1) << 52) - 1);
	int e2 = -1074;
	if (biased > 0) {
		mant |= UINT64_C(1) << 52;
		e2 = (int)biased - 1075;
	}
	const int zeros = __builtin_ctzll(mant); /* x is not zero */
	if (e2 + zeros != q)
		return false;

	uint64_t h = 0, odd_times_pow5;
	for (int i = 0; i < n; i++)
		h = h * 10 + (unsigned)(d[i] - '0');
	h = h * 10 - 5;
	return !__builtin_mul_overflow(mant >> zeros, pow5[-q], &odd_times_pow5) &&
	       odd_times_pow5 == h;
}

/*
 * d[0..n) are |x| rounded to ndigits digits, to the nearest, ties away
 * from zero (trailing zeros left out); makes them printf's rounding, ties
 * to even: where |x| is exactly halfway between them and the decimal a
 * unit nearer zero, and their last digit is odd, that nearer one. Returns
 * the number of digits, trailing zeros left out again.
 */
static int ties_to_even(double x, char *d, int n, int ndigits, int point)
{
	if (n != ndigits || (d[n - 1] - '0') % 2 == 0 || !halfway_below(x, d, n, point))
		return n;
	d[n - 1]--; /* odd, so no borrow */
	while (n > 1 && d[n - 1] == '0')
		n--;
	d[n] = '\0';
	return n;
}

static bool is_power_of_two_above_min(double x)
{
	uint64_t b;
	memcpy(&b, &x, sizeof(b));
	uint64_t biased = (b >> 52) & 0x7ff;
	return (b & ((UINT64_C(1) << 52) - 1)) == 0 && biased > 1;
}

/*
 * Writes the digits d[0..n) (no trailing zeros) of the value 0.d x
 * 10^point, negative when neg, as printf's %.{prec}g: exponent form when
 * the exponent of the first digit is below -4 or at least prec ("1e-05",
 * "1.5e+300"), else positional ("0.0001", "123.5", "1000"). out has room
 * for WB_NUMBER_MAX bytes. Returns the length.
 */
static int lay_out(bool neg, const char *d, int n, int point, int prec, char *out)
{
	const int x10 = point - 1;
	char *o = out;

	if (neg)
		*o++ = '-';
	if (x10 < -4 || x10 >= prec) {
		*o++ = d[0];
		if (n > 1) {
			*o++ = '.';
			memcpy(o, d + 1, (size_t)n - 1);
			o += n - 1;
		}
		int e = x10 < 0 ? -x10 : x10;
		*o++ = 'e';
		*o++ = x10 < 0 ? '-' : '+';
		if (e >= 100)
			*o++ = (char)('0' + e / 100);
		*o++ = (char)('0' + e / 10 % 10);
		*o++ = (char)('0' + e % 10);
	} else if (x10 < 0) {
		*o++ = '0';
		*o++ = '.';
		for (int i = 0; i < -point; i++)
			*o++ = '0';
		memcpy(o, d, (size_t)n);
		o += n;
	} else if (n <= point) {
		memcpy(o, d, (size_t)n);
		o += n;
		for (int i = n; i < point; i++)
			*o++ = '0';
	} else {
		memcpy(o, d, (size_t)point);
		o += point;
		*o++ = '.';
		memcpy(o, d + point, (size_t)(n - point));
		o += n - point;
	}
	*o = '\0';
	return (int)(o - out);
}

static bool same_double(double a, double b)
{
	return memcmp(&a, &b, sizeof(a)) == 0;
}

int wb_number_format(double x, char *buf, size_t size)
{
	char tmp[WB_NUMBER_MAX], d[WB_DTOA_MAX];
	/* Straight into buf where it has room for the longest. */
	char *out = size >= WB_NUMBER_MAX ? buf : tmp;
	int n, point, prec;

	if (!isfinite(x))
		return -EDOM;
	const bool neg = signbit(x);
	if (x == 0) {
		n = lay_out(neg, "0", 1, 1, 15, out);
	} else {
		n = wb_dtoa_shortest(x, d, &point);
		if (fabs(x) < DBL_MIN) {
			/* %.{n}g: exponent form, whatever n is. */
			prec = n;
		} else if (n <= 15) {
			prec = 15;
		} else if (n == 16 && !is_power_of_two_above_min(x)) {
			prec = 16;
		} else if (n == 17) {
			n = ties_to_even(x, d, n, 17, point);
			prec = 17;
		} else {
			/* A power of two: %.16g if it reads back, else %.17g. */
			double back;
			n = wb_dtoa_precision(x, 16, d, &point);
			n = ties_to_even(x, d, n, 16, point);
			prec = 16;
			int len = lay_out(neg, d, n, point, prec, tmp);
			if (wb_number_parse(tmp, (size_t)len, &back) != 0 ||
			    !same_double(back, x)) {
				n = wb_dtoa_precision(x, 17, d, &point);
				n = ties_to_even(x, d, n, 17, point);
				prec = 17;
			}
		}
		n = lay_out(neg, d, n, point, prec, out);
	}
	if (out == buf)
		return n;
	if ((size_t)n >= size)
		return -ENOBUFS;
	memcpy(buf, tmp, (size_t)n + 1);
	return n;
}
