/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * lib/csv: the table reader on good and bad input, with the place and
 * wording of each error; random tables read back bit for bit.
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
#include "number.h"
#include "testutil.h"

/* A double of random sign and magnitude 10^[-lo, hi]. */
static double rnd_magnitude(int lo, int hi)
{
	double x = pow(10.0, -lo + (hi + lo) * tu_unit());
	return tu_next() & 1 ? -x : x;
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

/* The field an error names for 1-based column (0: none) named name
 * ("": the header has no name for it). */
static const char *column_field(size_t column, const char *name, char buf[WB_ERROR_FIELD_MAX])
{
	if (column == 0)
		snprintf(buf, WB_ERROR_FIELD_MAX, "%s", "");
	else if (!name[0])
		snprintf(buf, WB_ERROR_FIELD_MAX, "column %zu", column);
	else
		snprintf(buf, WB_ERROR_FIELD_MAX, "column %zu (%s)", column, name);
	return buf;
}

static bool same_bits(double a, double b)
{
	return memcmp(&a, &b, sizeof(a)) == 0;
}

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
			switch (tu_below(5)) {
			case 0:
				snprintf(s, 40, "%.17g", tu_bits_double());
				break;
			case 1:
				snprintf(s, 40, "%.7g", rnd_magnitude(6, 2));
				break;
			case 2:
				snprintf(s, 40, "%s%u", rnd_sign(), tu_below(100000));
				break;
			case 3:
				snprintf(s, 40, "%.10e", rnd_magnitude(300, 300));
				break;
			default:
				snprintf(s, 40, "%s.%u", rnd_sign(), tu_below(1000));
				break;
			}
			want[r * ncols + c] = s;
			len += (size_t)snprintf(text + len, cap - len, "%s%s", s,
			                        c + 1 < ncols ? "," : "");
		}
		/* mixed line ends; the last line has none */
		if (r + 1 < nrows)
			len += (size_t)snprintf(text + len, cap - len, "%s", r % 3 ? "\n" : "\r\n");
	}

	wb_error err;
	wb_csv *t = wb_csv_parse(text, len, NULL, &err);
	if (!t)
		fail_msg("%zu: %s: %s", err.line, err.field, err.message);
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

static wb_csv *parse_str(const char *s, wb_error *err)
{
	return wb_csv_parse(s, strlen(s), NULL, err);
}

static void test_table_basic(void **state)
{
	const char *s = "t_s,sg0,v_motor\n0,0.5,-1\n0.0005,.25,2e3\n";
	wb_error err;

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
		("\xef\xbb\xbf"
		 "a,b\n1,2\n3,4\n"),
	};
	(void)state;
	for (size_t i = 0; i < sizeof(texts) / sizeof(texts[0]); i++) {
		wb_error err;
		wb_csv *t = parse_str(texts[i], &err);
		if (!t)
			fail_msg("text %zu: %zu: %s: %s", i, err.line, err.field, err.message);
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
		{ "0,1.5,-2e3\n1,2,3\n", 0, 1, 0, "",
		  "no header line: the first line holds numbers where the column names belong" },
		{ "0,0\n1,2\n", 0, 1, 0, "",
		  "no header line: the first line holds numbers where the column names belong" },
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
		{ "a,b,c\n1,2,3\n4,5", 0, 3, 3, "c",
		  "missing field: row has 2 fields, header has 3" },
		{ "a,b\n1,2,3\n", 0, 2, 0, "", "row has 3 fields, header has 2" },
		{ "a,b\n1,2,\n", 0, 2, 0, "", "row has 3 fields, header has 2" },
		{ "a\n1\n2,,,x\n", 0, 3, 0, "", "row has 4 fields, header has 1" },
		{ "t_s,sg0,sg1,sg2,sg3,sg4,sg5,v_motor,v_shunt,trigger\n"
		  "0,1,2,3,4,5,6,7,8,9,10\n",
		  0, 2, 0, "", "row has 11 fields, header has 10" },
		{ "t_s,sg0,sg1,sg2,sg3,sg4,sg5,v_motor,v_shunt,trigger\n"
		  "0,1,2,3,4,5,6,7,8,9\n0,1,2,3,abc,5,6,7,8,9\n",
		  0, 3, 5, "sg3", "expected a number, got \"abc\"" },
		{ "a\n0123456789012345678901234567890123456789extra\n", 0, 2, 1, "a",
		  "expected a number, got \"0123456789012345678901234567890123456789...\"" },
	};
	(void)state;
	for (size_t i = 0; i < sizeof(cases) / sizeof(cases[0]); i++) {
		const struct bad_case *c = &cases[i];
		size_t len = c->len ? c->len : strlen(c->text);
		char field[WB_ERROR_FIELD_MAX];
		wb_error err;
		memset(&err, 0x5a, sizeof(err));
		errno = 0;
		wb_csv *t = wb_csv_parse(c->text, len, "in.csv", &err);
		if (t)
			fail_msg("case %zu: accepted", i);
		assert_int_equal(errno, EBADMSG);
		assert_int_equal(err.code, EBADMSG);
		assert_int_equal(err.kind, WB_ERROR_INPUT);
		assert_string_equal(err.file, "in.csv");
		column_field(c->column, c->name, field);
		if (err.line != c->line || strcmp(err.field, field) != 0 ||
		    strcmp(err.message, c->message) != 0)
			fail_msg("case %zu: got %zu: %s: %s\n"
			         "   expected %zu: %s: %s",
			         i, err.line, err.field, err.message, c->line, field, c->message);
		/* NULL for the error is allowed too */
		assert_null(wb_csv_parse(c->text, len, NULL, NULL));
	}
}

static void test_table_long_column_name(void **state)
{
	char text[400];
	char name[200];
	wb_error err;

	(void)state;
	memset(name, 'n', sizeof(name) - 1);
	name[sizeof(name) - 1] = '\0';
	snprintf(text, sizeof(text), "%s\nz\n", name);
	assert_null(parse_str(text, &err));
	/* The name is cut to fit, the column number never. */
	assert_int_equal(strncmp(err.field, "column 1 (nnn", 13), 0);
	assert_int_equal(strlen(err.field), WB_ERROR_FIELD_MAX - 1);
	assert_string_equal(err.field + WB_ERROR_FIELD_MAX - 5, "...)");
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
		len += (size_t)snprintf(text + len, cap - len, "c%zu%s", i, i + 1 < n ? "," : "\n");
	for (size_t i = 0; i < n; i++)
		len += (size_t)snprintf(text + len, cap - len, "%zu%s", i, i + 1 < n ? "," : "\n");
	wb_csv *t = wb_csv_parse(text, len, NULL, NULL);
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
	t = wb_csv_parse(text, len, NULL, NULL);
	assert_non_null(t);
	wb_csv_free(t);
	memcpy(last, ",c7\n", 4);
	wb_error err;
	char field[WB_ERROR_FIELD_MAX];
	t = wb_csv_parse(text, (size_t)(last - text) + 4, NULL, &err);
	assert_null(t);
	assert_int_equal(err.line, 1);
	assert_string_equal(err.field, column_field(n, "c7", field));
	assert_string_equal(err.message, "duplicate column name (also column 8)");
	free(text);
}

static void test_error_format(void **state)
{
	wb_error err;
	char buf[256];
	static const char text[] = "t_s,sg0,sg1,sg2,sg3\n0,1,2,3,abc\n";

	(void)state;
	assert_null(wb_csv_parse(text, strlen(text), "rep03.csv", &err));
	wb_error_format(&err, buf, sizeof(buf));
	assert_string_equal(buf, "rep03.csv:2: column 5 (sg3): expected a number, got \"abc\"");
	assert_null(wb_csv_parse("a,b\n1,2,3\n", 10, "x.csv", &err));
	wb_error_format(&err, buf, sizeof(buf));
	assert_string_equal(buf, "x.csv:2: row has 3 fields, header has 2");
	assert_null(wb_csv_parse("", 0, "stdin", &err));
	wb_error_format(&err, buf, sizeof(buf));
	assert_string_equal(buf, "stdin: empty file");
	assert_null(wb_csv_parse("a,\n1,2\n", 7, "h.csv", &err));
	wb_error_format(&err, buf, sizeof(buf));
	assert_string_equal(buf, "h.csv:1: column 2: empty column name");
	/* without a name the place stays */
	assert_null(parse_str("a,\n1,2\n", &err));
	wb_error_format(&err, buf, sizeof(buf));
	assert_string_equal(buf, "line 1: column 2: empty column name");
	/* truncation stays terminated */
	assert_null(wb_csv_parse("a,\n1,2\n", 7, "h.csv", &err));
	int n = wb_error_format(&err, buf, 5);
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
	char field[WB_ERROR_FIELD_MAX];
	wb_error err;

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
	assert_string_equal(err.field, column_field(2, "b", field));
	assert_string_equal(err.file, bad);

	/* an empty one */
	char *empty = write_temp("", 0);
	assert_null(wb_csv_read_file(empty, &err));
	assert_int_equal(errno, EBADMSG);
	assert_string_equal(err.message, "empty file");

	errno = 0;
	assert_null(wb_csv_read_file("/nonexistent/x.csv", &err));
	assert_int_equal(errno, ENOENT);
	assert_int_equal(err.code, ENOENT);
	assert_int_equal(err.line, 0);
	assert_string_equal(err.message, "No such file or directory");
	assert_string_equal(err.file, "/nonexistent/x.csv");

	assert_null(wb_csv_read_file("/tmp", &err));
	assert_int_equal(errno, EISDIR);
	assert_int_equal(err.code, EISDIR);

	/* what is not a regular file is refused before it can block */
	assert_null(wb_csv_read_file("/dev/zero", &err));
	assert_int_equal(err.kind, WB_ERROR_INPUT);
	assert_string_equal(err.message, "not a regular file: a character device");

	assert_null(wb_csv_read_fd(-1, "fd", &err));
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
	wb_error err;
	wb_csv *t = wb_csv_read_fd(fds[0], "pipe", &err);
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

/* ---- writing and the time column ---------------------------------- */

/* The whole of what fd holds, NUL-terminated; *ret_len its length. */
static char *read_back(int fd, size_t *ret_len)
{
	struct stat st;
	assert_int_equal(fstat(fd, &st), 0);
	char *buf = malloc((size_t)st.st_size + 1);
	assert_non_null(buf);
	assert_int_equal(pread(fd, buf, (size_t)st.st_size, 0), (ssize_t)st.st_size);
	buf[st.st_size] = '\0';
	*ret_len = (size_t)st.st_size;
	return buf;
}

/*
 * A table of many blocks (about 11,000 rows of three columns a block)
 * written on one to eight threads: the text is what wb_number_format()
 * gives number by number, the same whatever the threads, and it reads
 * back bit for bit.
 */
static void test_write(void **state)
{
	const size_t rows = 70001;
	wb_error err;

	(void)state;
	/* The table, from numbers of every kind. */
	size_t cap = rows * 3 * 32 + 64, len = 0;
	char *text = malloc(cap);
	assert_non_null(text);
	len += (size_t)snprintf(text + len, cap - len, "t_s,volts,any\n");
	for (size_t i = 0; i < rows; i++)
		len += (size_t)snprintf(text + len, cap - len, "%.17g,%.9g,%.17g\n", i / 2000.0,
		                        rnd_magnitude(4, 2), tu_bits_double() / 1e300);
	wb_csv *t = wb_csv_parse(text, len, "table", &err);
	assert_non_null(t);

	/* What it must write. */
	char *want = malloc(cap), num[WB_NUMBER_MAX];
	size_t want_len = (size_t)snprintf(want, cap, "t_s,volts,any\n");
	for (size_t i = 0; i < rows; i++)
		for (size_t c = 0; c < 3; c++) {
			int n = wb_number_format(wb_csv_column(t, c)[i], num, sizeof(num));
			assert_true(n > 0);
			memcpy(want + want_len, num, (size_t)n);
			want_len += (size_t)n;
			want[want_len++] = c < 2 ? ',' : '\n';
		}
	want[want_len] = '\0';

	static const unsigned threads[] = { 0, 1, 2, 3, 8, 100 };
	for (size_t k = 0; k < sizeof(threads) / sizeof(threads[0]); k++) {
		char path[] = "/tmp/test-csv-write-XXXXXX";
		int fd = mkstemp(path);
		assert_true(fd >= 0);
		unlink(path);
		assert_int_equal(wb_csv_write(t, fd, threads[k]), 0);
		size_t got_len;
		char *got = read_back(fd, &got_len);
		close(fd);
		if (got_len != want_len || memcmp(got, want, want_len) != 0)
			fail_msg("%u threads: the text differs", threads[k]);
		wb_csv *back = wb_csv_parse(got, got_len, "back", &err);
		assert_non_null(back);
		for (size_t c = 0; c < 3; c++)
			for (size_t i = 0; i < rows; i++)
				if (!same_bits(wb_csv_column(back, c)[i], wb_csv_column(t, c)[i]))
					fail_msg("column %zu row %zu reads back differently", c, i);
		wb_csv_free(back);
		free(got);
	}

	/* A number that is not finite: -EDOM, and what was written is the
	 * rows before its block, whole. */
	wb_csv_column_mut(t, 1)[rows - 100] = (double)NAN;
	char path[] = "/tmp/test-csv-write-XXXXXX";
	int fd = mkstemp(path);
	assert_true(fd >= 0);
	unlink(path);
	assert_int_equal(wb_csv_write(t, fd, 2), -EDOM);
	size_t got_len;
	char *got = read_back(fd, &got_len);
	close(fd);
	assert_true(got_len > 0 && got_len < want_len && got[got_len - 1] == '\n');
	assert_memory_equal(got, want, got_len);
	free(got);

	/* A descriptor that cannot be written to. */
	fd = open("/dev/null", O_RDONLY);
	assert_true(fd >= 0);
	wb_csv_column_mut(t, 1)[rows - 100] = 1;
	assert_int_equal(wb_csv_write(t, fd, 2), -EBADF);
	close(fd);

	wb_csv_free(t);
	free(want);
	free(text);
}

static void test_time_rate(void **state)
{
	char field[WB_ERROR_FIELD_MAX];
	wb_error err;
	double rate;

	(void)state;
	/* Uniform steps from anywhere, printed as shortest or %.9g. */
	wb_csv *t = wb_csv_parse("a,t_s\n1,5.25\n2,5.2505\n3,5.251\n4,5.2515\n", 39, "x", &err);
	assert_non_null(t);
	assert_int_equal(wb_csv_time_rate(t, 1, "x", &rate, &err), 0);
	assert_true(fabs(rate - 2000) < 1e-6 * 2000);
	wb_csv_free(t);

	/* A time out of step: the line of the step. */
	const char *skipped = "a,t_s\n1,0\n2,0.0005\n3,0.0012\n4,0.0015\n5,0.002\n";
	t = wb_csv_parse(skipped, strlen(skipped), "x", &err);
	assert_non_null(t);
	assert_int_equal(wb_csv_time_rate(t, 1, "skipped.csv", &rate, &err), -EBADMSG);
	assert_int_equal(err.line, 4);
	assert_string_equal(err.field, column_field(2, "t_s", field));
	assert_string_equal(err.file, "skipped.csv");
	assert_non_null(strstr(err.message, "time step 0.0007 s"));
	/* Not a column; fewer than two rows. */
	assert_int_equal(wb_csv_time_rate(t, 2, "x", &rate, &err), -EINVAL);
	wb_csv_free(t);

	const char *backwards = "t_s\n0.5\n0.25\n0\n";
	t = wb_csv_parse(backwards, strlen(backwards), "x", &err);
	assert_non_null(t);
	assert_int_equal(wb_csv_time_rate(t, 0, "x", &rate, &err), -EBADMSG);
	assert_int_equal(err.line, 3);
	assert_string_equal(err.message, "time must increase");
	wb_csv_free(t);

	t = wb_csv_parse("t_s\n0\n", 6, "x", &err);
	assert_non_null(t);
	rate = 42;
	assert_int_equal(wb_csv_time_rate(t, 0, "x", &rate, &err), -EINVAL);
	assert_true(rate == 42);
	wb_csv_free(t);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_table_random_numbers),
		cmocka_unit_test(test_table_basic),
		cmocka_unit_test(test_table_line_ends),
		cmocka_unit_test(test_table_errors),
		cmocka_unit_test(test_table_long_column_name),
		cmocka_unit_test(test_table_wide),
		cmocka_unit_test(test_error_format),
		cmocka_unit_test(test_read_file),
		cmocka_unit_test(test_read_pipe),
		cmocka_unit_test(test_write),
		cmocka_unit_test(test_time_rate),
	};
	tu_seed();
	return cmocka_run_group_tests(tests, NULL, NULL);
}
