/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "number.h"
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
 * printf's %g writes the locale's decimal point; the format wants '.'.
 * Whatever is not a digit, a sign or the 'e' is that point: one run of
 * bytes, replaced by '.'.
 */
static int c_locale_point(char *s, int n)
{
	int i = 0;
	while (i < n && (wb_number_is_digit(s[i]) || s[i] == '-' || s[i] == '+' || s[i] == 'e'))
		i++;
	if (i == n || (s[i] == '.'))
		return n;
	int j = i;
	while (j < n && !(wb_number_is_digit(s[j]) || s[j] == '-' || s[j] == '+' || s[j] == 'e'))
		j++;
	s[i] = '.';
	memmove(s + i + 1, s + j, (size_t)(n - j) + 1);
	return n - (j - i - 1);
}

static bool same_double(double a, double b)
{
	return memcmp(&a, &b, sizeof(a)) == 0;
}

int wb_number_format(double x, char *buf, size_t size)
{
	char tmp[WB_NUMBER_MAX + 16];
	int n = 0;

	if (!isfinite(x))
		return -EDOM;
	/*
	 * Any decimal of 15 significant digits or fewer survives the trip
	 * through a double (DBL_DIG), so where the shortest form that reads
	 * back has at most 15 digits, %.15g is it. Subnormal numbers carry
	 * fewer bits, and fewer digits may do.
	 */
	int prec = (x != 0 && fabs(x) < DBL_MIN) ? 1 : 15;
	for (;; prec++) {
		double back;
		n = snprintf(tmp, sizeof(tmp), "%.*g", prec, x);
		if (n < 0 || (size_t)n >= sizeof(tmp))
			return -EIO;
		n = c_locale_point(tmp, n);
		if (prec >= 17)
			break;
		if (wb_number_parse(tmp, (size_t)n, &back) == 0 && same_double(back, x))
			break;
	}
	if ((size_t)n >= size)
		return -ENOBUFS;
	memcpy(buf, tmp, (size_t)n + 1);
	return n;
}
