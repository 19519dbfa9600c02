/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "csv.h"
#include "readfile.h"

#include <errno.h>
#include <fcntl.h>
#include <float.h>
#include <inttypes.h>
#include <math.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

struct wb_csv {
	size_t ncols;
	size_t nrows;
	char **names;   /* ncols pointers into one block */
	double **cols;  /* ncols pointers into data */
	double *data;   /* ncols * capacity doubles */
};

/* Clinger's fast path is exact only when every double operation rounds
 * once, to double: not so with x87 extended precision. */
#if defined(FLT_EVAL_METHOD) && FLT_EVAL_METHOD == 0
#define FAST_PATH 1
#else
#define FAST_PATH 0
#endif

/* Powers of ten that are exact doubles (5^22 < 2^53). */
static const double pow10_exact[] = {
	1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,  1e8,  1e9,  1e10, 1e11,
	1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
};

#define TWO_53 (UINT64_C(1) << 53)

static bool is_digit(char c)
{
	return (unsigned char)(c - '0') < 10;
}

/*
 * The slow path: the number's digits again, written without a decimal
 * point ("-123456e-9") so that strtod()'s locale cannot matter, then
 * strtod(). Correctly rounded, as the fast path is, so the result is the
 * one strtod() gives for the original text.
 */
static int slow_number(const char *s, const char *end, bool neg,
                       int64_t exp_given, double *ret_value)
{
	char small[128];
	char *buf = small;
	size_t ndig = 0, nfrac = 0;
	bool frac = false;
	int r = 0;

	for (const char *p = s; p < end && (is_digit(*p) || *p == '.'); p++)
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
	for (const char *p = s; p < end && (is_digit(*p) || *p == '.'); p++) {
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

#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
#define SWAR_DIGITS 1
#else
#define SWAR_DIGITS 0
#endif

static const uint64_t pow10_u64[] = {
	1, 10, 100, 1000, 10000, 100000, 1000000, 10000000, 100000000,
};

/* The value of eight digits, '0' already taken from each byte, the first
 * in the lowest byte (the well-known multiply-and-shift of fast_float). */
static inline uint64_t eight_digits(uint64_t v)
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
static inline const char *scan_digits(const char *p, const char *end,
                                      uint64_t *m)
{
	uint64_t acc = *m;

#if SWAR_DIGITS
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
		acc = acc * pow10_u64[k] + eight_digits(v);
		p += k;
		if (k < 8) {
			*m = acc;
			return p;
		}
	}
#endif
	while (p < end && is_digit(*p))
		acc = acc * 10 + (unsigned)(*p++ - '0');
	*m = acc;
	return p;
}

/*
 * The significant digits of the mantissa text [s, end) ("0012.50"): at most
 * the first 19 of them in *ret_m, with *ret_e10 the decimal exponent that
 * goes with them. Returns how many there are, 20 meaning more than 19.
 */
static int significant_digits(const char *s, const char *end, uint64_t *ret_m,
                              int64_t *ret_e10)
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

/*
 * The rest of scan_number() for what is not plain "-0.1164201": an
 * exponent, more than 19 digits, large or tiny values. p is after the
 * mantissa digits_start.. and m holds them when there are at most 19.
 */
static __attribute__((noinline)) int
scan_number_rest(const char **pp, const char *p, const char *end,
                 const char *digits_start, uint64_t m, size_t ndig,
                 size_t nfrac, bool neg, double *ret_value)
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
		if (p >= end || !is_digit(*p))
			return -EINVAL;
		for (; p < end && is_digit(*p); p++)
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
	if (FAST_PATH && nsig <= 19 && m <= TWO_53) {
		int64_t e = e10 + exp_given;
		double v = (double)m;
		bool ok = true;
		if (e < 0 && e >= -22) {
			v /= pow10_exact[-e];
		} else if (e >= 0 && e <= 22) {
			v *= pow10_exact[e];
		} else if (e > 22 && e <= 22 + 15) {
			/* "1e30": m * 10^(e-22) may still be an integer below
			 * 2^53, then one rounding remains. */
			uint64_t mm = m;
			for (int64_t k = 22; k < e && ok; k++) {
				if (mm > TWO_53 / 10)
					ok = false;
				else
					mm *= 10;
			}
			v = (double)mm * pow10_exact[22];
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

/*
 * Reads one number starting at *pp (not beyond end) and leaves *pp after
 * it; the caller checks what follows. Returns 0, -EINVAL when there is no
 * number there, -ERANGE when it is too large, -ENOMEM.
 */
static inline __attribute__((always_inline)) int
scan_number(const char **pp, const char *end, double *ret_value)
{
	const char *p = *pp;
	bool neg = false;

	if (p < end && (*p == '-' || *p == '+')) {
		neg = *p == '-';
		p++;
	}
	/* The digits, whatever they are, into m (it wraps past 19 digits;
	 * then scan_number_rest() counts again). */
	const char *digits_start = p;
	uint64_t m = 0;
	p = scan_digits(p, end, &m);
	size_t ndig = (size_t)(p - digits_start);
	size_t nfrac = 0;
	if (p < end && *p == '.') {
		const char *f = ++p;
		p = scan_digits(p, end, &m);
		nfrac = (size_t)(p - f);
		ndig += nfrac;
	}
	if (ndig == 0)
		return -EINVAL;
	/* The common case, in one test: no exponent, m / 10^nfrac exact
	 * operands (10^0 = 1 too), one correctly rounded division. */
	if (FAST_PATH && ndig <= 19 && m <= TWO_53 && nfrac <= 22 &&
	    (p == end || (*p != 'e' && *p != 'E'))) {
		double v = (double)m / pow10_exact[nfrac];
		*ret_value = neg ? -v : v;
		*pp = p;
		return 0;
	}
	return scan_number_rest(pp, p, end, digits_start, m, ndig, nfrac, neg,
	                        ret_value);
}

int wb_csv_parse_number(const char *s, size_t len, double *ret_value)
{
	const char *p = s, *end = s + len;
	double v;
	int r;

	r = scan_number(&p, end, &v);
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

/* ---- errors -------------------------------------------------------- */

static void set_error(wb_csv_error *err, int error, size_t line,
                      size_t column, const char *column_name,
                      const char *fmt, ...)
	__attribute__((format(printf, 6, 7)));

static void set_error(wb_csv_error *err, int error, size_t line,
                      size_t column, const char *column_name,
                      const char *fmt, ...)
{
	if (!err)
		return;
	err->error = error;
	err->line = line;
	err->column = column;
	err->column_name[0] = '\0';
	if (column_name) {
		size_t n = strlen(column_name);
		if (n < sizeof(err->column_name)) {
			memcpy(err->column_name, column_name, n + 1);
		} else {
			size_t keep = sizeof(err->column_name) - 4;
			memcpy(err->column_name, column_name, keep);
			memcpy(err->column_name + keep, "...", 4);
		}
	}
	va_list ap;
	va_start(ap, fmt);
	vsnprintf(err->message, sizeof(err->message), fmt, ap);
	va_end(ap);
}

static void set_errno_error(wb_csv_error *err, int error)
{
	char buf[128];
	/* GNU strerror_r (the project builds with _GNU_SOURCE). */
	const char *s = strerror_r(error, buf, sizeof(buf));
	set_error(err, error, 0, 0, NULL, "%s", s);
}

/* The field as the user should see it in a message: quoted, bytes that
 * are not printable escaped, long ones cut. */
static void quote_field(const char *f, size_t n, char *out, size_t size)
{
	const size_t max_shown = 40;
	size_t o = 0;

	out[o++] = '"';
	for (size_t i = 0; i < n && i < max_shown; i++) {
		unsigned char c = (unsigned char)f[i];
		if (o + 6 >= size)
			break;
		if (c == '"' || c == '\\')
			o += (size_t)snprintf(out + o, size - o, "\\%c", c);
		else if (c >= 0x20 && c < 0x7f)
			out[o++] = (char)c;
		else
			o += (size_t)snprintf(out + o, size - o, "\\x%02x", c);
	}
	if (n > max_shown && o + 5 < size) {
		memcpy(out + o, "...", 3);
		o += 3;
	}
	out[o++] = '"';
	out[o] = '\0';
}

int wb_csv_error_format(const wb_csv_error *err, const char *file, char *buf,
                        size_t size)
{
	if (err->line == 0)
		return snprintf(buf, size, "%s: %s", file, err->message);
	if (err->column == 0)
		return snprintf(buf, size, "%s:%zu: %s", file, err->line,
		                err->message);
	if (err->column_name[0] == '\0')
		return snprintf(buf, size, "%s:%zu: column %zu: %s", file,
		                err->line, err->column, err->message);
	return snprintf(buf, size, "%s:%zu: column %zu (%s): %s", file,
	                err->line, err->column, err->column_name, err->message);
}

/* ---- the table ----------------------------------------------------- */

wb_csv *wb_csv_free(wb_csv *csv)
{
	if (!csv)
		return NULL;
	if (csv->names)
		free(csv->names[0]);
	free(csv->names);
	free(csv->cols);
	free(csv->data);
	free(csv);
	return NULL;
}

size_t wb_csv_columns(const wb_csv *csv)
{
	return csv->ncols;
}

size_t wb_csv_rows(const wb_csv *csv)
{
	return csv->nrows;
}

const char *wb_csv_column_name(const wb_csv *csv, size_t index)
{
	return index < csv->ncols ? csv->names[index] : NULL;
}

long wb_csv_find(const wb_csv *csv, const char *name)
{
	for (size_t i = 0; i < csv->ncols; i++)
		if (strcmp(csv->names[i], name) == 0)
			return (long)i;
	return -ENOENT;
}

const double *wb_csv_column(const wb_csv *csv, size_t index)
{
	return index < csv->ncols ? csv->cols[index] : NULL;
}

double *wb_csv_column_mut(wb_csv *csv, size_t index)
{
	return index < csv->ncols ? csv->cols[index] : NULL;
}

const double *wb_csv_column_by_name(const wb_csv *csv, const char *name)
{
	long i = wb_csv_find(csv, name);
	if (i < 0) {
		errno = ENOENT;
		return NULL;
	}
	return csv->cols[i];
}

/* ---- parsing ------------------------------------------------------- */

static bool is_line_end(const char *p, const char *end)
{
	return p == end || *p == '\n' ||
	       (*p == '\r' && (p + 1 == end || p[1] == '\n'));
}

/* Skips the line end at p ("\n", "\r\n", a final "\r" or the end). */
static const char *skip_line_end(const char *p, const char *end)
{
	if (p < end && *p == '\r')
		p++;
	if (p < end && *p == '\n')
		p++;
	return p;
}

/* End of the field that starts at f. */
static const char *field_end(const char *f, const char *end)
{
	const char *p = f;
	while (p < end && *p != ',' && !is_line_end(p, end))
		p++;
	return p;
}

struct name_ref {
	const char *name;
	size_t index;
};

static int cmp_name_ref(const void *a, const void *b)
{
	const struct name_ref *x = a, *y = b;
	int c = strcmp(x->name, y->name);
	if (c != 0)
		return c;
	return x->index < y->index ? -1 : x->index > y->index;
}

/*
 * Parses the header line at *pp into csv->names and csv->ncols and leaves
 * *pp at the start of the next line. 0 or -EBADMSG / -ENOMEM.
 */
static int parse_header(wb_csv *csv, const char **pp, const char *end,
                        wb_csv_error *err)
{
	const char *p = *pp;
	const char *line_end = p;
	struct name_ref *refs = NULL;
	char *block = NULL;
	size_t n = 1;

	while (!is_line_end(line_end, end)) {
		if (*line_end == ',')
			n++;
		line_end++;
	}
	if (line_end == p) {
		set_error(err, EBADMSG, 1, 0, NULL, "empty header line");
		return -EBADMSG;
	}

	/* strchr() below would stop at a NUL byte. */
	const char *nul = memchr(p, '\0', (size_t)(line_end - p));
	if (nul) {
		size_t col = 1;
		for (const char *q = p; q < nul; q++)
			col += *q == ',';
		set_error(err, EBADMSG, 1, col, NULL,
		          "column name contains a NUL byte");
		return -EBADMSG;
	}

	block = malloc((size_t)(line_end - p) + 1);
	csv->names = calloc(n, sizeof(*csv->names));
	refs = calloc(n, sizeof(*refs));
	if (!block || !csv->names || !refs) {
		free(block);
		goto fail_nomem;
	}
	memcpy(block, p, (size_t)(line_end - p));
	block[line_end - p] = '\0';
	csv->names[0] = block;
	csv->ncols = n;

	char *s = block;
	for (size_t i = 0; i < n; i++) {
		char *comma = strchr(s, ',');
		if (comma)
			*comma = '\0';
		size_t len = strlen(s);
		if (len == 0) {
			set_error(err, EBADMSG, 1, i + 1, NULL, "empty column name");
			goto fail;
		}
		csv->names[i] = s;
		refs[i].name = s;
		refs[i].index = i;
		s += len + 1;
	}

	/* Duplicates, in n log n: a header is outside input too. Report the
	 * first column that repeats an earlier one. */
	qsort(refs, n, sizeof(*refs), cmp_name_ref);
	size_t dup = SIZE_MAX, first = 0;
	for (size_t i = 1, g = 0; i < n; i++) {
		/* refs[g] starts the run of equal names: its first column;
		 * refs[g + 1] is the earliest column that repeats it. */
		if (strcmp(refs[i].name, refs[g].name) != 0) {
			g = i;
			continue;
		}
		if (i == g + 1 && refs[i].index < dup) {
			dup = refs[i].index;
			first = refs[g].index;
		}
	}
	if (dup != SIZE_MAX) {
		set_error(err, EBADMSG, 1, dup + 1, csv->names[dup],
		          "duplicate column name (also column %zu)", first + 1);
		goto fail;
	}

	free(refs);
	*pp = skip_line_end(line_end, end);
	return 0;

fail_nomem:
	free(refs);
	set_errno_error(err, ENOMEM);
	return -ENOMEM;
fail:
	free(refs);
	return -EBADMSG;
}

/* The message for a field that is not a number. */
static void field_error(const wb_csv *csv, const char *f, const char *end,
                        size_t line, size_t col, int r, wb_csv_error *err)
{
	const char *fe = field_end(f, end);
	size_t n = (size_t)(fe - f);
	char quoted[WB_CSV_ERROR_MESSAGE_MAX / 2];
	double v;

	if (r == -ENOMEM) {
		set_errno_error(err, ENOMEM);
		return;
	}
	if (n == 0) {
		set_error(err, EBADMSG, line, col + 1, csv->names[col],
		          "empty field");
		return;
	}
	quote_field(f, n, quoted, sizeof(quoted));
	r = wb_csv_parse_number(f, n, &v);
	if (r == -EDOM)
		set_error(err, EBADMSG, line, col + 1, csv->names[col],
		          "expected a finite number, got %s", quoted);
	else if (r == -ERANGE)
		set_error(err, EBADMSG, line, col + 1, csv->names[col],
		          "number out of range, got %s", quoted);
	else
		set_error(err, EBADMSG, line, col + 1, csv->names[col],
		          "expected a number, got %s", quoted);
}

static const char *plural_fields(size_t n)
{
	return n == 1 ? "field" : "fields";
}

static int parse_rows(wb_csv *csv, const char *p, const char *end,
                      size_t capacity, wb_csv_error *err)
{
	const size_t ncols = csv->ncols;
	double **cols = csv->cols;
	size_t row = 0;

	while (p < end) {
		const size_t line = row + 2;

		if (is_line_end(p, end)) {
			set_error(err, EBADMSG, line, 0, NULL, "empty line");
			return -EBADMSG;
		}
		/* Cannot happen (capacity counts the lines), but a wrong
		 * count must not write past the arrays. */
		if (row >= capacity) {
			set_errno_error(err, EIO);
			return -EIO;
		}
		for (size_t c = 0; c < ncols; c++) {
			const char *f = p;
			double v;
			int r = scan_number(&p, end, &v);
			if (r < 0 || (p < end && *p != ',' && !is_line_end(p, end))) {
				field_error(csv, f, end, line, c, r, err);
				return r == -ENOMEM ? r : -EBADMSG;
			}
			cols[c][row] = v;
			if (c + 1 == ncols)
				break;
			if (p < end && *p == ',') {
				p++;
				continue;
			}
			set_error(err, EBADMSG, line, c + 2, csv->names[c + 1],
			          "missing field: row has %zu %s, header has %zu",
			          c + 1, plural_fields(c + 1), ncols);
			return -EBADMSG;
		}
		if (p < end && *p == ',') {
			size_t n = ncols;
			for (; p < end && !is_line_end(p, end); p++)
				if (*p == ',')
					n++;
			set_error(err, EBADMSG, line, 0, NULL,
			          "row has %zu fields, header has %zu", n, ncols);
			return -EBADMSG;
		}
		p = skip_line_end(p, end);
		row++;
	}
	if (row == 0) {
		set_error(err, EBADMSG, 0, 0, NULL,
		          "no data rows (header only)");
		return -EBADMSG;
	}
	csv->nrows = row;
	return 0;
}

wb_csv *wb_csv_parse(const void *buf, size_t len, wb_csv_error *ret_err)
{
	const char *p = buf, *end = p + len;
	wb_csv *csv = NULL;
	int r;

	if (len >= 3 && memcmp(p, "\xef\xbb\xbf", 3) == 0)
		p += 3;
	if (p == end) {
		set_error(ret_err, EBADMSG, 0, 0, NULL, "empty file");
		r = -EBADMSG;
		goto fail;
	}

	csv = calloc(1, sizeof(*csv));
	if (!csv) {
		set_errno_error(ret_err, ENOMEM);
		r = -ENOMEM;
		goto fail;
	}
	r = parse_header(csv, &p, end, ret_err);
	if (r < 0)
		goto fail;

	/* One row a line at most: count them first, so that the arrays are
	 * allocated once. memchr runs far faster than the parser. */
	size_t capacity = 0;
	for (const char *q = p; q < end; capacity++) {
		const char *nl = memchr(q, '\n', (size_t)(end - q));
		q = nl ? nl + 1 : end;
	}
	if (capacity == 0) {
		set_error(ret_err, EBADMSG, 0, 0, NULL,
		          "no data rows (header only)");
		r = -EBADMSG;
		goto fail;
	}
	if (capacity > SIZE_MAX / sizeof(double) / csv->ncols) {
		set_errno_error(ret_err, ENOMEM);
		r = -ENOMEM;
		goto fail;
	}
	csv->data = wb_big_alloc(capacity * csv->ncols * sizeof(double));
	csv->cols = malloc(csv->ncols * sizeof(*csv->cols));
	if (!csv->data || !csv->cols) {
		set_errno_error(ret_err, ENOMEM);
		r = -ENOMEM;
		goto fail;
	}
	for (size_t c = 0; c < csv->ncols; c++)
		csv->cols[c] = csv->data + c * capacity;

	r = parse_rows(csv, p, end, capacity, ret_err);
	if (r < 0)
		goto fail;
	return csv;

fail:
	wb_csv_free(csv);
	errno = -r;
	return NULL;
}

/* ---- reading ------------------------------------------------------- */

wb_csv *wb_csv_read_fd(int fd, wb_csv_error *ret_err)
{
	char *buf = NULL;
	size_t len = 0;
	wb_csv *csv;
	int r;

	r = wb_read_fd(fd, SIZE_MAX / 2, &buf, &len);
	if (r < 0) {
		set_errno_error(ret_err, -r);
		errno = -r;
		return NULL;
	}
	csv = wb_csv_parse(buf, len, ret_err);
	r = errno;
	free(buf);
	errno = r;
	return csv;
}

wb_csv *wb_csv_read_file(const char *path, wb_csv_error *ret_err)
{
	wb_csv *csv;
	int fd, e;

	fd = open(path, O_RDONLY | O_CLOEXEC | O_NOCTTY);
	if (fd < 0) {
		e = errno;
		set_errno_error(ret_err, e);
		errno = e;
		return NULL;
	}
	csv = wb_csv_read_fd(fd, ret_err);
	e = errno;
	close(fd);
	errno = e;
	return csv;
}

/* ---- writing ------------------------------------------------------- */

/*
 * printf's %g writes the locale's decimal point; the format wants '.'.
 * Whatever is not a digit, a sign or the 'e' is that point: one run of
 * bytes, replaced by '.'.
 */
static int c_locale_point(char *s, int n)
{
	int i = 0;
	while (i < n && (is_digit(s[i]) || s[i] == '-' || s[i] == '+' ||
	                 s[i] == 'e'))
		i++;
	if (i == n || (s[i] == '.' ))
		return n;
	int j = i;
	while (j < n && !(is_digit(s[j]) || s[j] == '-' || s[j] == '+' ||
	                  s[j] == 'e'))
		j++;
	s[i] = '.';
	memmove(s + i + 1, s + j, (size_t)(n - j) + 1);
	return n - (j - i - 1);
}

static bool same_double(double a, double b)
{
	return memcmp(&a, &b, sizeof(a)) == 0;
}

int wb_csv_format_double(double x, char *buf, size_t size)
{
	char tmp[WB_CSV_DOUBLE_MAX + 16];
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
		if (wb_csv_parse_number(tmp, (size_t)n, &back) == 0 &&
		    same_double(back, x))
			break;
	}
	if ((size_t)n >= size)
		return -ENOBUFS;
	memcpy(buf, tmp, (size_t)n + 1);
	return n;
}
