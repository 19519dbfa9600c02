/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * lib/basic/number: the number parser against strtod() on many forms of
 * random numbers, bit for bit; the shortest writer, round trip and
 * minimality.
 *
 * Random numbers come from a seeded generator: WB_SEED=<n> repeats a run.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <cmocka.h>

#include <errno.h>
#include <fcntl.h>
#include <float.h>
#include <inttypes.h>
#include <locale.h>
#include <math.h>
#include <pthread.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#if __has_include(<valgrind/valgrind.h>)
#include <valgrind/valgrind.h>
#endif

#include "number.h"
#include "testutil.h"

#ifdef __has_feature
#define WB_HAS_FEATURE(f) __has_feature(f)
#else
#define WB_HAS_FEATURE(f) 0
#endif

/* A double of random sign and magnitude 10^[-lo, hi]. */
static double rnd_magnitude(int lo, int hi)
{
	double x = pow(10.0, -lo + (hi + lo) * tu_unit());
	return tu_next() & 1 ? -x : x;
}

/* ---- helpers ------------------------------------------------------- */

static bool same_bits(double a, double b)
{
	return memcmp(&a, &b, sizeof(a)) == 0;
}

static unsigned long checked;

/* s must be a number strtod() reads whole; the parser must agree. */
static void check_number(const char *s)
{
	char *end;
	double want = strtod(s, &end);
	double got = 12345.0;
	if (*end != '\0')
		fail_msg("generator made \"%s\", which strtod reads only in part", s);
	int r = wb_number_parse(s, strlen(s), &got);
	if (isinf(want)) {
		if (r != -ERANGE)
			fail_msg("\"%s\": %d, expected -ERANGE", s, r);
	} else if (r != 0 || !same_bits(got, want)) {
		fail_msg("\"%s\": r=%d got %.17g (%a), strtod %.17g (%a)", s, r, got, got, want,
		         want);
	}
	checked++;
}

static void rnd_digits(char *out, unsigned n, bool nonzero_first)
{
	for (unsigned i = 0; i < n; i++)
		out[i] = (char)('0' + tu_below(10));
	if (nonzero_first && n > 0)
		out[0] = (char)('1' + tu_below(9));
	out[n] = '\0';
}

static const char *rnd_sign(void)
{
	switch (tu_below(4)) {
	case 0:
		return "-";
	case 1:
		return "+";
	default:
		return "";
	}
}

/* ---- the number parser --------------------------------------------- */

/* x in one of printf's forms; false when there are no more. */
static bool printf_form(unsigned form, double x, char *buf, size_t size)
{
	switch (form) {
	case 0:
		snprintf(buf, size, "%.17g", x);
		return true;
	case 1:
		snprintf(buf, size, "%.16g", x);
		return true;
	case 2:
		snprintf(buf, size, "%.15g", x);
		return true;
	case 3:
		snprintf(buf, size, "%.6g", x);
		return true;
	case 4:
		snprintf(buf, size, "%.10e", x);
		return true;
	case 5:
		snprintf(buf, size, "%.3E", x);
		return true;
	case 6:
		snprintf(buf, size, "%.7g", x);
		return true;
	case 7:
		snprintf(buf, size, "%+.20g", x);
		return true;
	case 8:
		snprintf(buf, size, "%.25e", x);
		return true;
	/* %f of a huge number is hundreds of digits: good for the slow
	 * path, but keep it bounded. */
	case 9:
		snprintf(buf, size, "%.1f", fabs(x) < 1e200 ? x : 1.5);
		return true;
	case 10:
		snprintf(buf, size, "%.5f", fabs(x) < 1e200 ? x : 2.5);
		return true;
	case 11:
		snprintf(buf, size, "%.12f", fabs(x) < 1e200 ? x : 3.5);
		return true;
	case 12:
		snprintf(buf, size, "%#.0f", fabs(x) < 1e200 ? x : 4.5);
		return true;
	default:
		return false;
	}
}

static void test_number_printf_forms(void **state)
{
	char buf[512];

	(void)state;
	for (unsigned i = 0; i < 40000; i++) {
		double x;
		switch (i % 4) {
		case 0:
			x = tu_bits_double();
			break;
		case 1:
			x = rnd_magnitude(30, 30);
			break;
		case 2:
			x = rnd_magnitude(8, 8); /* volts, seconds */
			break;
		default:
			x = rnd_magnitude(330, 307);
			break;
		}
		for (unsigned f = 0; printf_form(f, x, buf, sizeof(buf)); f++)
			check_number(buf);
		/* %a is hexadecimal: the reader refuses it. */
		snprintf(buf, sizeof(buf), "%a", x);
		double v;
		assert_int_equal(wb_number_parse(buf, strlen(buf), &v), -EINVAL);
	}
}

static void test_number_integers(void **state)
{
	char buf[64], digits[32];

	(void)state;
	for (unsigned i = 0; i < 100000; i++) {
		unsigned n = 1 + tu_below(25);
		rnd_digits(digits, n, tu_next() & 1);
		snprintf(buf, sizeof(buf), "%s%s", rnd_sign(), digits);
		check_number(buf);
	}
	/* Around 2^53, where the fast path stops, and 2^64, where the
	 * 19-digit window does. */
	for (int k = -300; k <= 300; k++) {
		snprintf(buf, sizeof(buf), "%" PRIu64, (UINT64_C(1) << 53) + (uint64_t)(int64_t)k);
		check_number(buf);
		snprintf(buf, sizeof(buf), "-%" PRIu64 ".0",
		         (UINT64_C(1) << 53) + (uint64_t)(int64_t)k);
		check_number(buf);
		snprintf(buf, sizeof(buf), "%" PRIu64, UINT64_MAX - 300 + (uint64_t)(k + 300));
		check_number(buf);
		snprintf(buf, sizeof(buf), "%" PRIu64 "e-22",
		         (UINT64_C(1) << 53) + (uint64_t)(int64_t)k);
		check_number(buf);
		snprintf(buf, sizeof(buf), "%" PRIu64 "e22",
		         (UINT64_C(1) << 53) + (uint64_t)(int64_t)k);
		check_number(buf);
		snprintf(buf, sizeof(buf), "9999999999999999999%03d", k + 300);
		check_number(buf);
		snprintf(buf, sizeof(buf), "1000000000000000000%03d", k + 300);
		check_number(buf);
	}
}

static void test_number_points_and_exponents(void **state)
{
	char buf[160], a[40], b[40];

	(void)state;
	for (unsigned i = 0; i < 150000; i++) {
		unsigned na = tu_below(12), nb = tu_below(12);
		rnd_digits(a, na, false);
		rnd_digits(b, nb, false);
		if (na + nb == 0)
			a[0] = '7', a[1] = '\0';
		char e[32] = "";
		if (tu_next() & 1) {
			static const char *const esign[] = { "", "+", "-" };
			int ev = (int)tu_below(3) == 0 ? (int)tu_below(700) - 350
			                               : (int)tu_below(60) - 30;
			snprintf(e, sizeof(e), "%c%s%.*s%d", tu_next() & 1 ? 'e' : 'E',
			         ev < 0 ? "-" : esign[tu_below(2)], (int)tu_below(3), "000",
			         abs(ev));
		}
		switch (tu_below(3)) {
		case 0: /* "5." */
			snprintf(buf, sizeof(buf), "%s%s.%s", rnd_sign(), na ? a : "5", e);
			break;
		case 1: /* ".5" */
			snprintf(buf, sizeof(buf), "%s.%s%s", rnd_sign(), nb ? b : "5", e);
			break;
		default:
			snprintf(buf, sizeof(buf), "%s%s.%s%s", rnd_sign(), a, b, e);
			break;
		}
		check_number(buf);
	}
	static const char *const fixed[] = {
		"0",
		"-0",
		"+0",
		"0.0",
		"-0.0",
		"0e0",
		"-0e-999999999999999999999",
		"0e999999999999999999999",
		".0",
		"0.",
		"00000.00000e5",
		"-.0e-0",
		"1e22",
		"1e23",
		"9007199254740992e22",
		"9007199254740993e-22",
		"1e-22",
		"1e-23",
		"4.9e-324",
		"5e-324",
		"2e-324",
		"3e-324",
		"2.4703282292062327e-324",
		"2.4703282292062328e-324",
		"2.2250738585072011e-308",
		"2.2250738585072012e-308",
		"2.2250738585072014e-308",
		"1.7976931348623157e308",
		"1.7976931348623158e308",
		"1.7976931348623159e308",
		"1e-400",
		"-1e-400",
		"1e30",
		"1e37",
		"123e35",
		"9e21",
		"9e22",
		"9e23",
		"0.1",
		"0.2",
		"0.3",
		"1.1",
		"2.5",
		"0.0005",
		"0.30000000000000004",
		"3.0000000000000004e-1",
		"0.000000000000000000000000000000000000000000001",
		"1000000000000000000000000000000000000000000000000000",
		"3.14159265358979323846264338327950288419716939937510582097494",
		"1.00000000000000011102230246251565404236316680908203125",
		"1.00000000000000011102230246251565404236316680908203124",
		"1.00000000000000011102230246251565404236316680908203126",
		"1e308",
		"1e309",
		"-1e309",
		"1e99999999999999999999",
	};
	for (size_t i = 0; i < sizeof(fixed) / sizeof(fixed[0]); i++)
		check_number(fixed[i]);
}

static void test_number_long_digit_strings(void **state)
{
	char buf[400], d[300];

	(void)state;
	for (unsigned i = 0; i < 40000; i++) {
		unsigned n = 20 + tu_below(i % 10 == 0 ? 260 : 40);
		rnd_digits(d, n, tu_next() & 1);
		unsigned point = tu_below(n + 1);
		int ev = (int)tu_below(80) - 40;
		if (i % 7 == 0)
			ev = (int)tu_below(680) - 340;
		snprintf(buf, sizeof(buf), "%s%.*s.%se%d", rnd_sign(), (int)point, d, d + point,
		         ev);
		check_number(buf);
	}
}

/*
 * Decimal strings exactly halfway between two neighbouring doubles (ties
 * go to even), and a hair either side, from the exact long double midpoint
 * (64-bit significand on x86) written out in full by glibc's printf.
 */
static void test_number_halfway(void **state)
{
	char buf[200];

	(void)state;
	if (LDBL_MANT_DIG < 54)
		skip();
	for (unsigned i = 0; i < 20000; i++) {
		double x = fabs(rnd_magnitude(5, 20));
		double y = nextafter(x, HUGE_VAL);
		long double mid = ((long double)x + (long double)y) / 2;
		snprintf(buf, sizeof(buf), "%.90Lg", mid);
		check_number(buf);
		/* the same, nudged in its last digit */
		size_t n = strlen(buf);
		char *last = buf + n - 1;
		if (*last >= '1' && *last <= '8') {
			(*last)++;
			check_number(buf);
			*last = (char)(*last - 2);
			check_number(buf);
		}
	}
}

/*
 * Every short string over the alphabet of numbers: the reader takes
 * exactly what strtod() takes whole (less hexadecimal, NaN and infinity,
 * which this alphabet cannot spell), with the same value.
 */
static void test_number_grammar(void **state)
{
	static const char alpha[] = "0123456789+-.eE";
	char s[8];

	(void)state;
	for (unsigned i = 0; i < 200000; i++) {
		unsigned n = 1 + tu_below(7);
		for (unsigned k = 0; k < n; k++)
			s[k] = alpha[tu_below(sizeof(alpha) - 1)];
		s[n] = '\0';
		char *end;
		double want = strtod(s, &end);
		double got;
		int r = wb_number_parse(s, n, &got);
		if (*end != '\0' || end == s) {
			if (r != -EINVAL)
				fail_msg("\"%s\": strtod stops early, reader says %d", s, r);
		} else if (isinf(want)) {
			assert_int_equal(r, -ERANGE);
		} else {
			if (r != 0 || !same_bits(got, want))
				fail_msg("\"%s\": %d %.17g, strtod %.17g", s, r, got, want);
		}
	}
}

static void test_number_rejects(void **state)
{
	static const struct {
		const char *s;
		int r;
	} cases[] = {
		{ "", -EINVAL },
		{ "+", -EINVAL },
		{ "-", -EINVAL },
		{ ".", -EINVAL },
		{ "-.", -EINVAL },
		{ "e5", -EINVAL },
		{ "1e", -EINVAL },
		{ "1e+", -EINVAL },
		{ "1e-", -EINVAL },
		{ "1.2.3", -EINVAL },
		{ "0x10", -EINVAL },
		{ "0X1p3", -EINVAL },
		{ " 1", -EINVAL },
		{ "1 ", -EINVAL },
		{ "\t1", -EINVAL },
		{ "--1", -EINVAL },
		{ "+-1", -EINVAL },
		{ "1e5.5", -EINVAL },
		{ "1d5", -EINVAL },
		{ "1,5", -EINVAL },
		{ "abc", -EINVAL },
		{ "1_000", -EINVAL },
		{ "infinit", -EINVAL },
		{ "nanx", -EINVAL },
		{ "inf", -EDOM },
		{ "-inf", -EDOM },
		{ "+INF", -EDOM },
		{ "Infinity", -EDOM },
		{ "-infinity", -EDOM },
		{ "nan", -EDOM },
		{ "NaN", -EDOM },
		{ "-nan", -EDOM },
		{ "nan(123)", -EDOM },
		{ "1e309", -ERANGE },
		{ "-1e400", -ERANGE },
		{ "179769313486231580793728971405303415079934132710037826936173778980444968292764750946649017977587207096330286416692887910946555547851940402630657488671505820681908902000708383676273854845817711531764475730270069855571366959622842914819860834936475292719074168444365510704342711559699508093042880177904174497792",
		  -ERANGE },
	};
	(void)state;
	for (size_t i = 0; i < sizeof(cases) / sizeof(cases[0]); i++) {
		double v = 42;
		int r = wb_number_parse(cases[i].s, strlen(cases[i].s), &v);
		if (r != cases[i].r)
			fail_msg("\"%s\": %d, expected %d", cases[i].s, r, cases[i].r);
		assert_true(v == 42); /* untouched on failure */
	}
	/* The length counts, not a NUL: "12" of "123". */
	double v;
	assert_int_equal(wb_number_parse("123", 2, &v), 0);
	assert_true(v == 12);
	/* An embedded NUL is not a number. */
	assert_int_equal(wb_number_parse("1\0002", 3, &v), -EINVAL);
}

/* The same numbers through whole tables, several columns wide. */
/* ---- the writer ---------------------------------------------------- */

/* Significant digits of a number as printf writes it: "100" has one. */
static int digits_of(const char *s)
{
	int n = 0, zeros = 0;
	bool lead = true;
	for (; *s && *s != 'e'; s++) {
		if (*s < '0' || *s > '9')
			continue;
		if (*s != '0')
			lead = false;
		if (lead)
			continue;
		if (*s == '0') {
			zeros++;
		} else {
			n += zeros + 1;
			zeros = 0;
		}
	}
	return n;
}

static void check_format(double x)
{
	char buf[WB_NUMBER_MAX];
	int n = wb_number_format(x, buf, sizeof(buf));
	assert_true(n > 0 && n < WB_NUMBER_MAX);
	assert_int_equal((size_t)n, strlen(buf));
	double back;
	if (wb_number_parse(buf, (size_t)n, &back) != 0 || !same_bits(back, x))
		fail_msg("%a wrote \"%s\", which reads back differently", x, buf);
	char *end;
	back = strtod(buf, &end);
	assert_true(*end == '\0' && same_bits(back, x));
	/* One digit fewer, correctly rounded, would not read back. */
	int d = digits_of(buf);
	if (d > 1) {
		char shorter[400];
		snprintf(shorter, sizeof(shorter), "%.*g", d - 1, x);
		if (same_bits(strtod(shorter, NULL), x))
			fail_msg("%a: \"%s\" could be \"%s\"", x, buf, shorter);
	}
}

static void test_format_double(void **state)
{
	static const struct {
		double x;
		const char *s;
	} known[] = {
		{ 0.0, "0" },
		{ -0.0, "-0" },
		{ 0.1, "0.1" },
		{ 0.0005, "0.0005" },
		{ 1e-05, "1e-05" },
		{ 100, "100" },
		{ -1.5, "-1.5" },
		{ 1e21, "1e+21" },
		{ 0.30000000000000004, "0.30000000000000004" },
		{ 5e-324, "5e-324" },
		{ DBL_MAX, "1.7976931348623157e+308" },
		{ DBL_MIN, "2.2250738585072014e-308" },
		{ 1.0 / 3, "0.3333333333333333" },
		{ 2.0 / 3, "0.6666666666666666" },
		{ 9007199254740993.0, "9007199254740992" },
	};
	char buf[WB_NUMBER_MAX];

	(void)state;
	for (size_t i = 0; i < sizeof(known) / sizeof(known[0]); i++) {
		int n = wb_number_format(known[i].x, buf, sizeof(buf));
		assert_int_equal(n, (int)strlen(known[i].s));
		assert_string_equal(buf, known[i].s);
		check_format(known[i].x);
	}
	for (unsigned i = 0; i < 30000; i++) {
		check_format(tu_bits_double());
		check_format(rnd_magnitude(8, 8));
		check_format(tu_unit());
		check_format((double)tu_below(100000) / 2000); /* t_s */
	}
	/* subnormals need fewer digits */
	for (unsigned i = 0; i < 2000; i++) {
		uint64_t b = tu_next() >> 12 | (tu_next() & 1 ? UINT64_C(1) << 63 : 0);
		double x;
		memcpy(&x, &b, sizeof(x));
		check_format(x);
	}

	assert_int_equal(wb_number_format((double)NAN, buf, sizeof(buf)), -EDOM);
	assert_int_equal(wb_number_format(HUGE_VAL, buf, sizeof(buf)), -EDOM);
	assert_int_equal(wb_number_format(-HUGE_VAL, buf, sizeof(buf)), -EDOM);
	assert_int_equal(wb_number_format(0.1, buf, 3), -ENOBUFS);
	assert_int_equal(wb_number_format(0.1, buf, 4), 3);
	assert_int_equal(wb_number_format(-DBL_MIN, buf, sizeof(buf)), 24);
}

/* ---- the writer against its first algorithm ------------------------ */

/*
 * The writer as it was before libdouble-conversion, the reference: the
 * first of %.15g, %.16g and %.17g (for subnormal numbers from %.1g on)
 * that reads back. Tests run in the C locale, so printf's point is '.'.
 */
static int reference_format(double x, char *buf, size_t size)
{
	int prec = (x != 0 && fabs(x) < DBL_MIN) ? 1 : 15;
	int n;

	for (;; prec++) {
		double back;
		n = snprintf(buf, size, "%.*g", prec, x);
		if (n < 0 || (size_t)n >= size)
			return -EIO;
		if (prec >= 17)
			break;
		if (wb_number_parse(buf, (size_t)n, &back) == 0 && same_bits(back, x))
			break;
	}
	return n;
}

/* A generator of one thread's own: splitmix64 from the seed and the
 * thread's number. */
struct draw {
	uint64_t state;
};

static uint64_t draw_next(struct draw *g)
{
	return tu_mix(g->state += TU_GOLDEN);
}

static double draw_unit(struct draw *g)
{
	return (double)(draw_next(g) >> 11) * 0x1p-53;
}

static double from_bits(uint64_t b)
{
	double x;
	memcpy(&x, &b, sizeof(x));
	return x;
}

/* n random digits, the first not 0. */
static void draw_digits(struct draw *g, char *out, unsigned n)
{
	for (unsigned i = 0; i < n; i++)
		out[i] = (char)('0' + draw_next(g) % 10);
	out[0] = (char)('1' + draw_next(g) % 9);
	out[n] = '\0';
}

static double parsed(const char *s)
{
	double v = 0;
	assert_int_equal(wb_number_parse(s, strlen(s), &v), 0);
	return v;
}

/*
 * Case i of the comparison, one of eight kinds in turn: random bits, the
 * working range 1e-6..1e6, subnormal numbers, powers of ten and their
 * neighbours, integers, the cases where printf's rounding differs from
 * libdouble-conversion's (ties, powers of two), doubles nearest to
 * decimals halfway between two of 16 or 17 digits, and short decimals as
 * a DAQ or a clock writes them.
 */
static double writer_case(struct draw *g, uint64_t i)
{
	const uint64_t r = draw_next(g);
	const double sign = r >> 63 ? -1.0 : 1.0;
	char s[64], d[24];
	double x;

	switch (i % 8) {
	case 0:
		x = from_bits(r);
		return isfinite(x) ? x : from_bits(r & ~(UINT64_C(1) << 62));
	case 1:
		return sign * pow(10.0, -6 + 12 * draw_unit(g));
	case 2:
		return from_bits(r & ((UINT64_C(1) << 52) - 1)) * sign;
	case 3:
		snprintf(s, sizeof(s), "1e%d", (int)(r % 632) - 323);
		x = parsed(s);
		for (int k = (int)(r >> 32) % 5 - 2; k != 0; k += k < 0 ? 1 : -1)
			x = nextafter(x, k < 0 ? 0 : HUGE_VAL);
		return sign * x;
	case 4:
		if (r & 2)
			return sign * (double)(draw_next(g) >> (11 + r % 53)); /* below 2^53 */
		return sign * (double)(draw_next(g) >> r % 12);
	case 5:
		if (r & 2) {
			/* An odd 53-bit integer scaled by 2^e: the 17-digit ties
			 * lie in [2^50, 2^51) (x = n + 0.25, n + 0.75). */
			uint64_t mant = (UINT64_C(1) << 52) | (draw_next(g) >> 12) | 1;
			int e = r & 4 ? -2 : (int)(r >> 8) % 80 - 60;
			return sign * ldexp((double)mant, e);
		}
		/* Powers of two (their lower neighbour is nearer) and theirs. */
		x = ldexp(1.0, (int)(r >> 8) % 2098 - 1074);
		if (r & 4)
			x = nextafter(x, r & 8 ? 0 : HUGE_VAL);
		return sign * x;
	case 6:
		/* The double nearest 16 or 17 digits and a 5: halfway between
		 * two decimals of the writer's longest forms. */
		draw_digits(g, d, 16 + (unsigned)(r & 2) / 2);
		snprintf(s, sizeof(s), "%s%c.%s5e%d", sign < 0 ? "-" : "", d[0], d + 1,
		         r & 4 ? (int)(r >> 8) % 40 - 20 : (int)(r >> 8) % 600 - 300);
		x = parsed(s);
		if (r & 8)
			x = nextafter(x, r & 16 ? 0 : HUGE_VAL);
		return x;
	default:
		if (r & 2)
			return (double)(r >> 8 & 0xfffff) / (r & 4 ? 2000 : 48000); /* t_s */
		snprintf(s, sizeof(s), "%s%" PRIu64 "e-%d", sign < 0 ? "-" : "",
		         (r >> 8) % 10000000, (int)(r >> 40) % 12);
		return parsed(s);
	}
}

struct writer_job {
	uint64_t first, count, seed;
	/* results */
	uint64_t differ, unreadable;
	double bad_x;
	char got[WB_NUMBER_MAX], want[WB_NUMBER_MAX];
};

static void *writer_worker(void *arg)
{
	struct writer_job *j = arg;
	struct draw g = { j->seed };
	char got[WB_NUMBER_MAX], want[WB_NUMBER_MAX];

	for (uint64_t i = j->first; i < j->first + j->count; i++) {
		double x = writer_case(&g, i), back;
		int n = wb_number_format(x, got, sizeof(got));
		int m = reference_format(x, want, sizeof(want));
		bool readable = n > 0 && wb_number_parse(got, (size_t)n, &back) == 0 &&
		                same_bits(back, x);
		if (n == m && strcmp(got, want) == 0 && readable)
			continue;
		if (j->differ + j->unreadable == 0) {
			j->bad_x = x;
			snprintf(j->got, sizeof(j->got), "%s", n > 0 ? got : "(error)");
			snprintf(j->want, sizeof(j->want), "%s", want);
		}
		if (readable)
			j->differ++;
		else
			j->unreadable++;
	}
	return NULL;
}

/*
 * Millions of doubles, written by the writer and by its first algorithm:
 * the same text for every one, and it reads back. Two threads, each its
 * own half with a generator of its own; fewer numbers under valgrind and
 * AddressSanitizer.
 */
static void test_format_against_reference(void **state)
{
	enum { THREADS = 2 };
	uint64_t total = 3000000;
	struct writer_job jobs[THREADS];
	pthread_t t[THREADS];

	(void)state;
#ifdef RUNNING_ON_VALGRIND
	if (RUNNING_ON_VALGRIND)
		total = 40000;
#endif
#if defined(__SANITIZE_ADDRESS__) || WB_HAS_FEATURE(address_sanitizer)
	total = 1000000; /* several times slower, and at -O0 in build-asan */
#endif
	const char *env = getenv("WB_NUMBER_WRITER_CASES");
	if (env && *env)
		total = strtoull(env, NULL, 10);
	for (int k = 0; k < THREADS; k++) {
		jobs[k] = (struct writer_job){ .first = total / THREADS * (uint64_t)k,
			                       .count = total / THREADS,
			                       .seed = tu_mix(tu_seed_value() + (uint64_t)k) };
		assert_int_equal(pthread_create(&t[k], NULL, writer_worker, &jobs[k]), 0);
	}
	uint64_t differ = 0, unreadable = 0;
	for (int k = 0; k < THREADS; k++) {
		assert_int_equal(pthread_join(t[k], NULL), 0);
		differ += jobs[k].differ;
		unreadable += jobs[k].unreadable;
	}
	for (int k = 0; k < THREADS; k++)
		if (jobs[k].differ + jobs[k].unreadable > 0)
			fail_msg("WB_SEED=%" PRIu64 ": %" PRIu64 " of %" PRIu64
			         " written differently, %" PRIu64
			         " not read back; first %a: \"%s\", "
			         "reference \"%s\"",
			         tu_seed_value(), differ, total, unreadable, jobs[k].bad_x,
			         jobs[k].got, jobs[k].want);
	printf("# %" PRIu64 " doubles written as the reference writes them\n",
	       total / THREADS * THREADS);
}

/* A locale with a decimal comma changes neither reading nor writing. */
static void test_locale(void **state)
{
	static const char *const locales[] = {
		"de_DE.UTF-8",
		"de_DE.utf8",
		"fr_FR.UTF-8",
		"nl_NL.UTF-8",
	};
	const char *got = NULL;
	char buf[WB_NUMBER_MAX];

	(void)state;
	for (size_t i = 0; i < sizeof(locales) / sizeof(locales[0]) && !got; i++)
		got = setlocale(LC_NUMERIC, locales[i]);
	if (!got)
		skip();
	assert_int_equal(wb_number_format(-1.25, buf, sizeof(buf)), 5);
	assert_string_equal(buf, "-1.25");
	double v;
	assert_int_equal(wb_number_parse("1.000000000000000000000001", 26, &v), 0);
	assert_true(v == 1);
	setlocale(LC_NUMERIC, "C");
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_number_printf_forms),
		cmocka_unit_test(test_number_integers),
		cmocka_unit_test(test_number_points_and_exponents),
		cmocka_unit_test(test_number_long_digit_strings),
		cmocka_unit_test(test_number_halfway),
		cmocka_unit_test(test_number_grammar),
		cmocka_unit_test(test_number_rejects),
		cmocka_unit_test(test_format_double),
		cmocka_unit_test(test_format_against_reference),
		cmocka_unit_test(test_locale),
	};
	tu_seed();
	int failed = cmocka_run_group_tests(tests, NULL, NULL);
	printf("# %lu numbers checked against strtod\n", checked);
	return failed;
}
