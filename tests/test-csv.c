/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * lib/csv: the number parser against strtod() on many forms of random
 * numbers, bit for bit; the table reader on good and bad input, with the
 * place and wording of each error; the shortest writer.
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
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "csv.h"

/* ---- seeded generator (xoshiro256**) ------------------------------- */

static uint64_t rng_s[4];

static uint64_t splitmix64(uint64_t *x)
{
	uint64_t z = (*x += UINT64_C(0x9e3779b97f4a7c15));
	z = (z ^ (z >> 30)) * UINT64_C(0xbf58476d1ce4e5b9);
	z = (z ^ (z >> 27)) * UINT64_C(0x94d049bb133111eb);
	return z ^ (z >> 31);
}

static uint64_t rotl(uint64_t x, int k)
{
	return (x << k) | (x >> (64 - k));
}

static uint64_t rnd(void)
{
	uint64_t r = rotl(rng_s[1] * 5, 7) * 9;
	uint64_t t = rng_s[1] << 17;
	rng_s[2] ^= rng_s[0];
	rng_s[3] ^= rng_s[1];
	rng_s[1] ^= rng_s[2];
	rng_s[0] ^= rng_s[3];
	rng_s[2] ^= t;
	rng_s[3] = rotl(rng_s[3], 45);
	return r;
}

/* Uniform in [0, n). */
static unsigned rnd_below(unsigned n)
{
	return (unsigned)(rnd() % n);
}

static double rnd_unit(void)
{
	return (double)(rnd() >> 11) * 0x1p-53;
}

/* A finite double with uniformly random bits. */
static double rnd_bits_double(void)
{
	for (;;) {
		uint64_t b = rnd();
		double x;
		memcpy(&x, &b, sizeof(x));
		if (isfinite(x))
			return x;
	}
}

/* A double of random sign and magnitude 10^[-lo, hi]. */
static double rnd_magnitude(int lo, int hi)
{
	double x = pow(10.0, -lo + (hi + lo) * rnd_unit());
	return rnd() & 1 ? -x : x;
}

static void seed_rng(void)
{
	uint64_t seed = 20240611;
	const char *s = getenv("WB_SEED");
	if (s && *s)
		seed = strtoull(s, NULL, 0);
	printf("# WB_SEED=%" PRIu64 "\n", seed);
	uint64_t x = seed;
	for (int i = 0; i < 4; i++)
		rng_s[i] = splitmix64(&x);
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
	int r = wb_csv_parse_number(s, strlen(s), &got);
	if (isinf(want)) {
		if (r != -ERANGE)
			fail_msg("\"%s\": %d, expected -ERANGE", s, r);
	} else if (r != 0 || !same_bits(got, want)) {
		fail_msg("\"%s\": r=%d got %.17g (%a), strtod %.17g (%a)", s, r,
		         got, got, want, want);
	}
	checked++;
}

static void rnd_digits(char *out, unsigned n, bool nonzero_first)
{
	for (unsigned i = 0; i < n; i++)
		out[i] = (char)('0' + rnd_below(10));
	if (nonzero_first && n > 0)
		out[0] = (char)('1' + rnd_below(9));
	out[n] = '\0';
}

static const char *rnd_sign(void)
{
	switch (rnd_below(4)) {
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
	case 0: snprintf(buf, size, "%.17g", x); return true;
	case 1: snprintf(buf, size, "%.16g", x); return true;
	case 2: snprintf(buf, size, "%.15g", x); return true;
	case 3: snprintf(buf, size, "%.6g", x); return true;
	case 4: snprintf(buf, size, "%.10e", x); return true;
	case 5: snprintf(buf, size, "%.3E", x); return true;
	case 6: snprintf(buf, size, "%.7g", x); return true;
	case 7: snprintf(buf, size, "%+.20g", x); return true;
	case 8: snprintf(buf, size, "%.25e", x); return true;
	/* %f of a huge number is hundreds of digits: good for the slow
	 * path, but keep it bounded. */
	case 9: snprintf(buf, size, "%.1f", fabs(x) < 1e200 ? x : 1.5); return true;
	case 10: snprintf(buf, size, "%.5f", fabs(x) < 1e200 ? x : 2.5); return true;
	case 11: snprintf(buf, size, "%.12f", fabs(x) < 1e200 ? x : 3.5); return true;
	case 12: snprintf(buf, size, "%#.0f", fabs(x) < 1e200 ? x : 4.5); return true;
	default: return false;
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
			x = rnd_bits_double();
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
		assert_int_equal(wb_csv_parse_number(buf, strlen(buf), &v), -EINVAL);
	}
}

static void test_number_integers(void **state)
{
	char buf[64], digits[32];

	(void)state;
	for (unsigned i = 0; i < 100000; i++) {
		unsigned n = 1 + rnd_below(25);
		rnd_digits(digits, n, rnd() & 1);
		snprintf(buf, sizeof(buf), "%s%s", rnd_sign(), digits);
		check_number(buf);
	}
	/* Around 2^53, where the fast path stops, and 2^64, where the
	 * 19-digit window does. */
	for (int k = -300; k <= 300; k++) {
		snprintf(buf, sizeof(buf), "%" PRIu64, (UINT64_C(1) << 53) + (uint64_t)(int64_t)k);
		check_number(buf);
		snprintf(buf, sizeof(buf), "-%" PRIu64 ".0", (UINT64_C(1) << 53) + (uint64_t)(int64_t)k);
		check_number(buf);
		snprintf(buf, sizeof(buf), "%" PRIu64, UINT64_MAX - 300 + (uint64_t)(k + 300));
		check_number(buf);
		snprintf(buf, sizeof(buf), "%" PRIu64 "e-22", (UINT64_C(1) << 53) + (uint64_t)(int64_t)k);
		check_number(buf);
		snprintf(buf, sizeof(buf), "%" PRIu64 "e22", (UINT64_C(1) << 53) + (uint64_t)(int64_t)k);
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
		unsigned na = rnd_below(12), nb = rnd_below(12);
		rnd_digits(a, na, false);
		rnd_digits(b, nb, false);
		if (na + nb == 0)
			a[0] = '7', a[1] = '\0';
		char e[32] = "";
		if (rnd() & 1) {
			static const char *const esign[] = { "", "+", "-" };
			int ev = (int)rnd_below(3) == 0 ? (int)rnd_below(700) - 350
			                                : (int)rnd_below(60) - 30;
			snprintf(e, sizeof(e), "%c%s%.*s%d", rnd() & 1 ? 'e' : 'E',
			         ev < 0 ? "-" : esign[rnd_below(2)],
			         (int)rnd_below(3), "000", abs(ev));
		}
		switch (rnd_below(3)) {
		case 0: /* "5." */
			snprintf(buf, sizeof(buf), "%s%s.%s", rnd_sign(),
			         na ? a : "5", e);
			break;
		case 1: /* ".5" */
			snprintf(buf, sizeof(buf), "%s.%s%s", rnd_sign(),
			         nb ? b : "5", e);
			break;
		default:
			snprintf(buf, sizeof(buf), "%s%s.%s%s", rnd_sign(), a, b, e);
			break;
		}
		check_number(buf);
	}
	static const char *const fixed[] = {
		"0", "-0", "+0", "0.0", "-0.0", "0e0", "-0e-999999999999999999999",
		"0e999999999999999999999", ".0", "0.", "00000.00000e5", "-.0e-0",
		"1e22", "1e23", "9007199254740992e22", "9007199254740993e-22",
		"1e-22", "1e-23", "4.9e-324", "5e-324", "2e-324", "3e-324",
		"2.4703282292062327e-324", "2.4703282292062328e-324",
		"2.2250738585072011e-308", "2.2250738585072012e-308",
		"2.2250738585072014e-308", "1.7976931348623157e308",
		"1.7976931348623158e308", "1.7976931348623159e308",
		"1e-400", "-1e-400", "1e30", "1e37", "123e35", "9e21", "9e22",
		"9e23", "0.1", "0.2", "0.3", "1.1", "2.5", "0.0005",
		"0.30000000000000004", "3.0000000000000004e-1",
		"0.000000000000000000000000000000000000000000001",
		"1000000000000000000000000000000000000000000000000000",
		"3.14159265358979323846264338327950288419716939937510582097494",
		"1.00000000000000011102230246251565404236316680908203125",
		"1.00000000000000011102230246251565404236316680908203124",
		"1.00000000000000011102230246251565404236316680908203126",
		"1e308", "1e309", "-1e309", "1e99999999999999999999",
	};
	for (size_t i = 0; i < sizeof(fixed) / sizeof(fixed[0]); i++)
		check_number(fixed[i]);
}

static void test_number_long_digit_strings(void **state)
{
	char buf[400], d[300];

	(void)state;
	for (unsigned i = 0; i < 40000; i++) {
		unsigned n = 20 + rnd_below(i % 10 == 0 ? 260 : 40);
		rnd_digits(d, n, rnd() & 1);
		unsigned point = rnd_below(n + 1);
		int ev = (int)rnd_below(80) - 40;
		if (i % 7 == 0)
			ev = (int)rnd_below(680) - 340;
		snprintf(buf, sizeof(buf), "%s%.*s.%se%d", rnd_sign(), (int)point,
		         d, d + point, ev);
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
		unsigned n = 1 + rnd_below(7);
		for (unsigned k = 0; k < n; k++)
			s[k] = alpha[rnd_below(sizeof(alpha) - 1)];
		s[n] = '\0';
		char *end;
		double want = strtod(s, &end);
		double got;
		int r = wb_csv_parse_number(s, n, &got);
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
		{ "", -EINVAL },       { "+", -EINVAL },     { "-", -EINVAL },
		{ ".", -EINVAL },      { "-.", -EINVAL },    { "e5", -EINVAL },
		{ "1e", -EINVAL },     { "1e+", -EINVAL },   { "1e-", -EINVAL },
		{ "1.2.3", -EINVAL },  { "0x10", -EINVAL },  { "0X1p3", -EINVAL },
		{ " 1", -EINVAL },     { "1 ", -EINVAL },    { "\t1", -EINVAL },
		{ "--1", -EINVAL },    { "+-1", -EINVAL },   { "1e5.5", -EINVAL },
		{ "1d5", -EINVAL },    { "1,5", -EINVAL },   { "abc", -EINVAL },
		{ "1_000", -EINVAL },  { "infinit", -EINVAL }, { "nanx", -EINVAL },
		{ "inf", -EDOM },      { "-inf", -EDOM },    { "+INF", -EDOM },
		{ "Infinity", -EDOM }, { "-infinity", -EDOM }, { "nan", -EDOM },
		{ "NaN", -EDOM },      { "-nan", -EDOM },    { "nan(123)", -EDOM },
		{ "1e309", -ERANGE },  { "-1e400", -ERANGE },
		{ "179769313486231580793728971405303415079934132710037826936173778980444968292764750946649017977587207096330286416692887910946555547851940402630657488671505820681908902000708383676273854845817711531764475730270069855571366959622842914819860834936475292719074168444365510704342711559699508093042880177904174497792", -ERANGE },
	};
	(void)state;
	for (size_t i = 0; i < sizeof(cases) / sizeof(cases[0]); i++) {
		double v = 42;
		int r = wb_csv_parse_number(cases[i].s, strlen(cases[i].s), &v);
		if (r != cases[i].r)
			fail_msg("\"%s\": %d, expected %d", cases[i].s, r, cases[i].r);
		assert_true(v == 42); /* untouched on failure */
	}
	/* The length counts, not a NUL: "12" of "123". */
	double v;
	assert_int_equal(wb_csv_parse_number("123", 2, &v), 0);
	assert_true(v == 12);
	/* An embedded NUL is not a number. */
	assert_int_equal(wb_csv_parse_number("1\0002", 3, &v), -EINVAL);
}

/* The same numbers through whole tables, several columns wide. */
static void test_table_random_numbers(void **state)
{
	const size_t ncols = 7, nrows = 20000;
	size_t cap = nrows * ncols * 40 + 100, len = 0;
	char *text = malloc(cap);
	char **want = malloc(nrows * ncols * sizeof(*want));
	char *pool = malloc(nrows * ncols * 40);

	(void)state;
	assert_non_null(text);
	assert_non_null(want);
	assert_non_null(pool);
	len += (size_t)snprintf(text, cap, "a,b,c,d,e,f,g\r\n");
	for (size_t r = 0; r < nrows; r++) {
		for (size_t c = 0; c < ncols; c++) {
			char *s = pool + (r * ncols + c) * 40;
			switch (rnd_below(5)) {
			case 0:
				snprintf(s, 40, "%.17g", rnd_bits_double());
				break;
			case 1:
				snprintf(s, 40, "%.7g", rnd_magnitude(6, 2));
				break;
			case 2:
				snprintf(s, 40, "%s%u", rnd_sign(), rnd_below(100000));
				break;
			case 3:
				snprintf(s, 40, "%.10e", rnd_magnitude(300, 300));
				break;
			default:
				snprintf(s, 40, "%s.%u", rnd_sign(), rnd_below(1000));
				break;
			}
			want[r * ncols + c] = s;
			len += (size_t)snprintf(text + len, cap - len, "%s%s", s,
			                        c + 1 < ncols ? "," : "");
		}
		/* mixed line ends; the last line has none */
		if (r + 1 < nrows)
			len += (size_t)snprintf(text + len, cap - len, "%s",
			                        r % 3 ? "\n" : "\r\n");
	}

	wb_csv_error err;
	wb_csv *t = wb_csv_parse(text, len, &err);
	if (!t)
		fail_msg("%zu:%zu: %s", err.line, err.column, err.message);
	assert_int_equal(wb_csv_columns(t), ncols);
	assert_int_equal(wb_csv_rows(t), nrows);
	for (size_t c = 0; c < ncols; c++) {
		const double *col = wb_csv_column(t, c);
		for (size_t r = 0; r < nrows; r++) {
			double x = strtod(want[r * ncols + c], NULL);
			if (!same_bits(col[r], x))
				fail_msg("row %zu col %zu: \"%s\" read as %.17g", r, c,
				         want[r * ncols + c], col[r]);
		}
	}
	wb_csv_free(t);
	free(text);
	free(want);
	free(pool);
}

/* ---- the table ----------------------------------------------------- */

static wb_csv *parse_str(const char *s, wb_csv_error *err)
{
	return wb_csv_parse(s, strlen(s), err);
}

static void test_table_basic(void **state)
{
	const char *s = "t_s,sg0,v_motor\n0,0.5,-1\n0.0005,.25,2e3\n";
	wb_csv_error err;

	(void)state;
	wb_csv *t = parse_str(s, &err);
	assert_non_null(t);
	assert_int_equal(wb_csv_columns(t), 3);
	assert_int_equal(wb_csv_rows(t), 2);
	assert_string_equal(wb_csv_column_name(t, 0), "t_s");
	assert_string_equal(wb_csv_column_name(t, 2), "v_motor");
	assert_null(wb_csv_column_name(t, 3));
	assert_int_equal(wb_csv_find(t, "sg0"), 1);
	assert_int_equal(wb_csv_find(t, "sg1"), -ENOENT);
	assert_null(wb_csv_column(t, 3));
	assert_null(wb_csv_column_mut(t, 3));
	errno = 0;
	assert_null(wb_csv_column_by_name(t, "nope"));
	assert_int_equal(errno, ENOENT);

	const double *v = wb_csv_column_by_name(t, "v_motor");
	assert_non_null(v);
	assert_true(v[0] == -1 && v[1] == 2000);
	const double *t_s = wb_csv_column(t, 0);
	assert_true(t_s[0] == 0 && t_s[1] == 0.0005);
	assert_true(wb_csv_column(t, 1)[1] == 0.25);

	double *m = wb_csv_column_mut(t, 1);
	m[0] = 7;
	assert_true(wb_csv_column(t, 1)[0] == 7);
	assert_null(wb_csv_free(t));
	assert_null(wb_csv_free(NULL));
}

static void test_table_line_ends(void **state)
{
	static const char *const texts[] = {
		"a,b\n1,2\n3,4\n",
		"a,b\n1,2\n3,4",
		"a,b\r\n1,2\r\n3,4\r\n",
		"a,b\r\n1,2\r\n3,4",
		"a,b\r\n1,2\n3,4\r",
		("\xef\xbb\xbf" "a,b\n1,2\n3,4\n"),
	};
	(void)state;
	for (size_t i = 0; i < sizeof(texts) / sizeof(texts[0]); i++) {
		wb_csv_error err;
		wb_csv *t = parse_str(texts[i], &err);
		if (!t)
			fail_msg("text %zu: %zu:%zu %s", i, err.line, err.column,
			         err.message);
		assert_int_equal(wb_csv_columns(t), 2);
		assert_int_equal(wb_csv_rows(t), 2);
		assert_string_equal(wb_csv_column_name(t, 0), "a");
		assert_string_equal(wb_csv_column_name(t, 1), "b");
		assert_true(wb_csv_column(t, 1)[1] == 4);
		wb_csv_free(t);
	}
	/* one column, one row, no line end at all */
	wb_csv *t = parse_str("x\n-0", NULL);
	assert_non_null(t);
	assert_int_equal(wb_csv_rows(t), 1);
	assert_true(signbit(wb_csv_column(t, 0)[0]));
	wb_csv_free(t);
}

struct bad_case {
	const char *text;
	size_t len; /* 0: strlen(text) */
	size_t line, column;
	const char *name;
	const char *message;
};

static void test_table_errors(void **state)
{
	static const struct bad_case cases[] = {
		{ "", 0, 0, 0, "", "empty file" },
		{ "\xef\xbb\xbf", 0, 0, 0, "", "empty file" },
		{ "a,b\n", 0, 0, 0, "", "no data rows (header only)" },
		{ "a,b", 0, 0, 0, "", "no data rows (header only)" },
		{ "a,b\r\n", 0, 0, 0, "", "no data rows (header only)" },
		{ "\n1\n", 0, 1, 0, "", "empty header line" },
		{ "\r\n1\n", 0, 1, 0, "", "empty header line" },
		{ "a,,b\n1,2,3\n", 0, 1, 2, "", "empty column name" },
		{ ",a\n1,2\n", 0, 1, 1, "", "empty column name" },
		{ "a,\n1,2\n", 0, 1, 2, "", "empty column name" },
		{ "a,b,a\n1,2,3\n", 0, 1, 3, "a", "duplicate column name (also column 1)" },
		{ "x,b,c,b,x\n1,2,3,4,5\n", 0, 1, 4, "b", "duplicate column name (also column 2)" },
		{ "a,b\0c\n1,2\n", 10, 1, 2, "", "column name contains a NUL byte" },
		{ "a,b\n1,2\n\n3,4\n", 0, 3, 0, "", "empty line" },
		{ "a,b\n1,2\n\r\n", 0, 3, 0, "", "empty line" },
		{ "a,b\n1,2\n3,4\n\n", 0, 4, 0, "", "empty line" },
		{ "a,b\n1,abc\n", 0, 2, 2, "b", "expected a number, got \"abc\"" },
		{ "a,b\n1,2\n1.5x,2\n", 0, 3, 1, "a", "expected a number, got \"1.5x\"" },
		{ "a,b\n1, 2\n", 0, 2, 2, "b", "expected a number, got \" 2\"" },
		{ "a,b\n1,2 \n", 0, 2, 2, "b", "expected a number, got \"2 \"" },
		{ "a,b\n1,0x1A\n", 0, 2, 2, "b", "expected a number, got \"0x1A\"" },
		{ "a,b\n1,\"2\"\n", 0, 2, 2, "b", "expected a number, got \"\\\"2\\\"\"" },
		{ "a,b\n1,2\r3\n", 0, 2, 2, "b", "expected a number, got \"2\\x0d3\"" },
		{ "a,b\n1,\xff\n", 0, 2, 2, "b", "expected a number, got \"\\xff\"" },
		{ "a,b\n1,2\0\n", 9, 2, 2, "b", "expected a number, got \"2\\x00\"" },
		{ "a,b\n1,NaN\n", 0, 2, 2, "b", "expected a finite number, got \"NaN\"" },
		{ "a,b\n-inf,1\n", 0, 2, 1, "a", "expected a finite number, got \"-inf\"" },
		{ "a,b\n1,Infinity\n", 0, 2, 2, "b", "expected a finite number, got \"Infinity\"" },
		{ "a,b\n1,1e999\n", 0, 2, 2, "b", "number out of range, got \"1e999\"" },
		{ "a,b\n1,\n", 0, 2, 2, "b", "empty field" },
		{ "a,b\n,1\n", 0, 2, 1, "a", "empty field" },
		{ "a,b,c\n1,,3\n", 0, 2, 2, "b", "empty field" },
		{ "a,b\n1,\r\n", 0, 2, 2, "b", "empty field" },
		{ "a,b\n1,2\n3,", 0, 3, 2, "b", "empty field" },
		{ "a,b,c\n1,2\n", 0, 2, 3, "c", "missing field: row has 2 fields, header has 3" },
		{ "a,b,c\n1\n", 0, 2, 2, "b", "missing field: row has 1 field, header has 3" },
		{ "a,b,c\n1,2,3\n4,5", 0, 3, 3, "c", "missing field: row has 2 fields, header has 3" },
		{ "a,b\n1,2,3\n", 0, 2, 0, "", "row has 3 fields, header has 2" },
		{ "a,b\n1,2,\n", 0, 2, 0, "", "row has 3 fields, header has 2" },
		{ "a\n1\n2,,,x\n", 0, 3, 0, "", "row has 4 fields, header has 1" },
		{ "t_s,sg0,sg1,sg2,sg3,sg4,sg5,v_motor,v_shunt,trigger\n"
		  "0,1,2,3,4,5,6,7,8,9,10\n", 0, 2, 0, "", "row has 11 fields, header has 10" },
		{ "t_s,sg0,sg1,sg2,sg3,sg4,sg5,v_motor,v_shunt,trigger\n"
		  "0,1,2,3,4,5,6,7,8,9\n0,1,2,3,abc,5,6,7,8,9\n", 0, 3, 5, "sg3",
		  "expected a number, got \"abc\"" },
		{ "a\n0123456789012345678901234567890123456789extra\n", 0, 2, 1, "a",
		  "expected a number, got \"0123456789012345678901234567890123456789...\"" },
	};
	(void)state;
	for (size_t i = 0; i < sizeof(cases) / sizeof(cases[0]); i++) {
		const struct bad_case *c = &cases[i];
		size_t len = c->len ? c->len : strlen(c->text);
		wb_csv_error err;
		memset(&err, 0x5a, sizeof(err));
		errno = 0;
		wb_csv *t = wb_csv_parse(c->text, len, &err);
		if (t)
			fail_msg("case %zu: accepted", i);
		assert_int_equal(errno, EBADMSG);
		assert_int_equal(err.error, EBADMSG);
		if (err.line != c->line || err.column != c->column ||
		    strcmp(err.column_name, c->name) != 0 ||
		    strcmp(err.message, c->message) != 0)
			fail_msg("case %zu: got %zu:%zu (%s): %s\n"
			         "   expected %zu:%zu (%s): %s", i, err.line,
			         err.column, err.column_name, err.message, c->line,
			         c->column, c->name, c->message);
		/* NULL for the error is allowed too */
		assert_null(wb_csv_parse(c->text, len, NULL));
	}
}

static void test_table_long_column_name(void **state)
{
	char text[400];
	char name[200];
	wb_csv_error err;

	(void)state;
	memset(name, 'n', sizeof(name) - 1);
	name[sizeof(name) - 1] = '\0';
	snprintf(text, sizeof(text), "%s\nz\n", name);
	assert_null(parse_str(text, &err));
	assert_int_equal(err.column, 1);
	assert_int_equal(strlen(err.column_name), WB_CSV_ERROR_NAME_MAX - 1);
	assert_string_equal(err.column_name + WB_CSV_ERROR_NAME_MAX - 4, "...");
}

/* A header of many columns: duplicates are found without n^2 work. */
static void test_table_wide(void **state)
{
	const size_t n = 50000;
	size_t cap = n * 16 + 16, len = 0;
	char *text = malloc(cap);

	(void)state;
	assert_non_null(text);
	for (size_t i = 0; i < n; i++)
		len += (size_t)snprintf(text + len, cap - len, "c%zu%s", i,
		                        i + 1 < n ? "," : "\n");
	for (size_t i = 0; i < n; i++)
		len += (size_t)snprintf(text + len, cap - len, "%zu%s", i,
		                        i + 1 < n ? "," : "\n");
	wb_csv *t = wb_csv_parse(text, len, NULL);
	assert_non_null(t);
	assert_int_equal(wb_csv_columns(t), n);
	assert_true(wb_csv_column(t, n - 1)[0] == (double)(n - 1));
	assert_int_equal(wb_csv_find(t, "c49999"), (long)(n - 1));
	wb_csv_free(t);

	/* rename the last column to c7 */
	char *last = strstr(text, ",c49999\n");
	assert_non_null(last);
	memcpy(last, ",c7    ", 7);
	/* "c7    " is a different name: spaces are kept */
	t = wb_csv_parse(text, len, NULL);
	assert_non_null(t);
	wb_csv_free(t);
	memcpy(last, ",c7\n", 4);
	wb_csv_error err;
	t = wb_csv_parse(text, (size_t)(last - text) + 4, &err);
	assert_null(t);
	assert_int_equal(err.line, 1);
	assert_int_equal(err.column, n);
	assert_string_equal(err.column_name, "c7");
	assert_string_equal(err.message, "duplicate column name (also column 8)");
	free(text);
}

static void test_error_format(void **state)
{
	wb_csv_error err;
	char buf[256];

	(void)state;
	assert_null(parse_str("t_s,sg0,sg1,sg2,sg3\n0,1,2,3,abc\n", &err));
	wb_csv_error_format(&err, "rep03.csv", buf, sizeof(buf));
	assert_string_equal(buf, "rep03.csv:2: column 5 (sg3): expected a number, got \"abc\"");
	assert_null(parse_str("a,b\n1,2,3\n", &err));
	wb_csv_error_format(&err, "x.csv", buf, sizeof(buf));
	assert_string_equal(buf, "x.csv:2: row has 3 fields, header has 2");
	assert_null(parse_str("", &err));
	wb_csv_error_format(&err, "stdin", buf, sizeof(buf));
	assert_string_equal(buf, "stdin: empty file");
	assert_null(parse_str("a,\n1,2\n", &err));
	wb_csv_error_format(&err, "h.csv", buf, sizeof(buf));
	assert_string_equal(buf, "h.csv:1: column 2: empty column name");
	/* truncation stays terminated */
	int n = wb_csv_error_format(&err, "h.csv", buf, 5);
	assert_true(n > 5);
	assert_string_equal(buf, "h.cs");
}

/* ---- files and descriptors ----------------------------------------- */

static char *write_temp(const char *text, size_t len)
{
	char *path = strdup("/tmp/test-csv-XXXXXX");
	assert_non_null(path);
	int fd = mkstemp(path);
	assert_true(fd >= 0);
	assert_int_equal(write(fd, text, len), (ssize_t)len);
	close(fd);
	return path;
}

static void test_read_file(void **state)
{
	const char *text = "a,b\n1,2\n3,4\n";
	wb_csv_error err;

	(void)state;
	char *path = write_temp(text, strlen(text));
	wb_csv *t = wb_csv_read_file(path, &err);
	assert_non_null(t);
	assert_int_equal(wb_csv_rows(t), 2);
	assert_true(wb_csv_column(t, 1)[1] == 4);
	wb_csv_free(t);

	/* a bad file says where */
	char *bad = write_temp("a,b\n1,2\n3,x\n", 12);
	errno = 0;
	assert_null(wb_csv_read_file(bad, &err));
	assert_int_equal(errno, EBADMSG);
	assert_int_equal(err.line, 3);
	assert_int_equal(err.column, 2);

	/* an empty one */
	char *empty = write_temp("", 0);
	assert_null(wb_csv_read_file(empty, &err));
	assert_int_equal(errno, EBADMSG);
	assert_string_equal(err.message, "empty file");

	errno = 0;
	assert_null(wb_csv_read_file("/nonexistent/x.csv", &err));
	assert_int_equal(errno, ENOENT);
	assert_int_equal(err.error, ENOENT);
	assert_int_equal(err.line, 0);
	assert_string_equal(err.message, "No such file or directory");

	assert_null(wb_csv_read_file("/tmp", &err));
	assert_int_equal(errno, EISDIR);
	assert_int_equal(err.error, EISDIR);

	assert_null(wb_csv_read_fd(-1, &err));
	assert_int_equal(errno, EBADF);

	unlink(path);
	unlink(bad);
	unlink(empty);
	free(path);
	free(bad);
	free(empty);
}

/* A pipe, several megabytes, so the buffer has to grow. */
static void test_read_pipe(void **state)
{
	const unsigned rows = 300000;
	int fds[2];

	(void)state;
	assert_int_equal(pipe(fds), 0);
	pid_t pid = fork();
	assert_true(pid >= 0);
	if (pid == 0) {
		close(fds[0]);
		FILE *f = fdopen(fds[1], "w");
		fputs("i,half\n", f);
		for (unsigned i = 0; i < rows; i++)
			fprintf(f, "%u,%.17g\n", i, i / 2.0);
		fclose(f);
		_exit(0);
	}
	close(fds[1]);
	wb_csv_error err;
	wb_csv *t = wb_csv_read_fd(fds[0], &err);
	close(fds[0]);
	int status;
	assert_int_equal(waitpid(pid, &status, 0), pid);
	assert_non_null(t);
	assert_int_equal(wb_csv_rows(t), rows);
	const double *i_col = wb_csv_column(t, 0), *h = wb_csv_column(t, 1);
	for (unsigned i = 0; i < rows; i++)
		if (i_col[i] != i || h[i] != i / 2.0)
			fail_msg("row %u", i);
	wb_csv_free(t);
}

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
	char buf[WB_CSV_DOUBLE_MAX];
	int n = wb_csv_format_double(x, buf, sizeof(buf));
	assert_true(n > 0 && n < WB_CSV_DOUBLE_MAX);
	assert_int_equal((size_t)n, strlen(buf));
	double back;
	if (wb_csv_parse_number(buf, (size_t)n, &back) != 0 || !same_bits(back, x))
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
		{ 0.0, "0" }, { -0.0, "-0" }, { 0.1, "0.1" }, { 0.0005, "0.0005" },
		{ 1e-05, "1e-05" }, { 100, "100" }, { -1.5, "-1.5" },
		{ 1e21, "1e+21" }, { 0.30000000000000004, "0.30000000000000004" },
		{ 5e-324, "5e-324" }, { DBL_MAX, "1.7976931348623157e+308" },
		{ DBL_MIN, "2.2250738585072014e-308" },
		{ 1.0 / 3, "0.3333333333333333" }, { 2.0 / 3, "0.6666666666666666" },
		{ 9007199254740993.0, "9007199254740992" },
	};
	char buf[WB_CSV_DOUBLE_MAX];

	(void)state;
	for (size_t i = 0; i < sizeof(known) / sizeof(known[0]); i++) {
		int n = wb_csv_format_double(known[i].x, buf, sizeof(buf));
		assert_int_equal(n, (int)strlen(known[i].s));
		assert_string_equal(buf, known[i].s);
		check_format(known[i].x);
	}
	for (unsigned i = 0; i < 30000; i++) {
		check_format(rnd_bits_double());
		check_format(rnd_magnitude(8, 8));
		check_format(rnd_unit());
		check_format((double)rnd_below(100000) / 2000); /* t_s */
	}
	/* subnormals need fewer digits */
	for (unsigned i = 0; i < 2000; i++) {
		uint64_t b = rnd() >> 12 | (rnd() & 1 ? UINT64_C(1) << 63 : 0);
		double x;
		memcpy(&x, &b, sizeof(x));
		check_format(x);
	}

	assert_int_equal(wb_csv_format_double((double)NAN, buf, sizeof(buf)), -EDOM);
	assert_int_equal(wb_csv_format_double(HUGE_VAL, buf, sizeof(buf)), -EDOM);
	assert_int_equal(wb_csv_format_double(-HUGE_VAL, buf, sizeof(buf)), -EDOM);
	assert_int_equal(wb_csv_format_double(0.1, buf, 3), -ENOBUFS);
	assert_int_equal(wb_csv_format_double(0.1, buf, 4), 3);
	assert_int_equal(wb_csv_format_double(-DBL_MIN, buf, sizeof(buf)), 24);
}

/* A locale with a decimal comma changes neither reading nor writing. */
static void test_locale(void **state)
{
	static const char *const locales[] = {
		"de_DE.UTF-8", "de_DE.utf8", "fr_FR.UTF-8", "nl_NL.UTF-8",
	};
	const char *got = NULL;
	char buf[WB_CSV_DOUBLE_MAX];

	(void)state;
	for (size_t i = 0; i < sizeof(locales) / sizeof(locales[0]) && !got; i++)
		got = setlocale(LC_NUMERIC, locales[i]);
	if (!got)
		skip();
	assert_int_equal(wb_csv_format_double(-1.25, buf, sizeof(buf)), 5);
	assert_string_equal(buf, "-1.25");
	double v;
	assert_int_equal(wb_csv_parse_number("1.000000000000000000000001", 26, &v), 0);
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
		cmocka_unit_test(test_table_random_numbers),
		cmocka_unit_test(test_table_basic),
		cmocka_unit_test(test_table_line_ends),
		cmocka_unit_test(test_table_errors),
		cmocka_unit_test(test_table_long_column_name),
		cmocka_unit_test(test_table_wide),
		cmocka_unit_test(test_error_format),
		cmocka_unit_test(test_read_file),
		cmocka_unit_test(test_read_pipe),
		cmocka_unit_test(test_format_double),
		cmocka_unit_test(test_locale),
	};
	seed_rng();
	int failed = cmocka_run_group_tests(tests, NULL, NULL);
	printf("# %lu numbers checked against strtod\n", checked);
	return failed;
}
