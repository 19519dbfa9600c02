/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * Numeric CSV tables: the trace exchange format of DESIGN.md.
 *
 * A file is a header line of column names, then one row of numbers a line:
 *
 *     t_s,sg0,sg1,sg2,sg3,sg4,sg5,v_motor,v_shunt,trigger
 *     0,0.07279576,-0.1164201,...
 *
 * The whole input is read, then parsed at once into one array of doubles
 * per column (column-major), owned by a wb_csv object. The reader is
 * strict, so a damaged trace is refused rather than half-read:
 *
 *  - Fields are separated by ',' exactly; there is no quoting and no
 *    trimming: " 1.5" is not a number. Lines end in "\n" or "\r\n"; the
 *    last line may lack its line end. A UTF-8 byte order mark before the
 *    header is skipped.
 *  - Column names are taken verbatim; they must be non-empty and unique.
 *  - A number is [+-] digits [. [digits]] [(e|E) [+-] digits], or with the
 *    digits only after the point (".5"): what strtod() reads in the C
 *    locale, less hexadecimal, NaN and infinity, which are refused. A
 *    number too large for a double is refused; one too small becomes the
 *    nearest subnormal or zero, as strtod() gives it.
 *  - Every row has exactly as many fields as the header; there is at least
 *    one row; empty lines and empty fields are errors.
 *
 * Values are bit-identical to strtod()'s (correctly rounded, ties to even):
 * up to 19 significant digits are gathered into an integer m with a decimal
 * exponent e, and where m <= 2^53 and |e| <= 22 the double is m * 10^e or
 * m / 10^e, exact operands and one correctly rounded operation (Clinger's
 * fast path). Other numbers go through strtod() in a form without a decimal
 * point, so the process's locale does not matter.
 */

#include <stddef.h>

typedef struct wb_csv wb_csv;

#define WB_CSV_ERROR_NAME_MAX 64
#define WB_CSV_ERROR_MESSAGE_MAX 192

/*
 * What went wrong, filled in by the reading functions when they fail (and
 * left alone when they succeed). Plain data that the caller owns, usually
 * on its stack.
 */
typedef struct wb_csv_error {
	/* Positive errno: EBADMSG when the input is not a valid table (bad
	 * input), else what the system said (ENOENT, EACCES, EISDIR, EIO,
	 * ENOMEM, ...). Equals errno after the failing call. */
	int error;
	/* 1-based line of the input (the header is line 1); 0 when the error
	 * is not about a line (I/O, an empty file). */
	size_t line;
	/* 1-based column; 0 when the error is not about one column (a ragged
	 * row, an empty line). */
	size_t column;
	/* That column's name from the header, truncated; "" when column is 0
	 * or the header itself is wrong. */
	char column_name[WB_CSV_ERROR_NAME_MAX];
	/* Why, without the place: "expected a number, got \"abc\"",
	 * "row has 11 fields, header has 10", "empty file",
	 * "No such file or directory". */
	char message[WB_CSV_ERROR_MESSAGE_MAX];
} wb_csv_error;

/*
 * Reads and parses the file at path. The file is read whole (not mapped:
 * a mapped file that another process truncates would kill this one).
 * NULL with errno set on failure; then *ret_err, when not NULL, says what
 * and where.
 */
wb_csv *wb_csv_read_file(const char *path, wb_csv_error *ret_err);

/* The same from an open descriptor (a file, a pipe, standard input), read
 * to its end; fd stays open and belongs to the caller. */
wb_csv *wb_csv_read_fd(int fd, wb_csv_error *ret_err);

/* The same from len bytes in memory (no terminating NUL needed; NUL bytes
 * are simply not numbers). buf is not kept. */
wb_csv *wb_csv_parse(const void *buf, size_t len, wb_csv_error *ret_err);

wb_csv *wb_csv_free(wb_csv *csv);

/* Number of columns (>= 1) and of rows (>= 1; the header is not a row). */
size_t wb_csv_columns(const wb_csv *csv);
size_t wb_csv_rows(const wb_csv *csv);

/* Name of column index (0-based, < wb_csv_columns), NUL-terminated, owned
 * by csv; NULL when index is out of range. */
const char *wb_csv_column_name(const wb_csv *csv, size_t index);

/* Index of the column called name, or -ENOENT. */
long wb_csv_find(const wb_csv *csv, const char *name);

/* The wb_csv_rows() values of column index (0-based), owned by csv; NULL
 * when index is out of range. The _mut form lets a caller work in place
 * (filter a column, say) without a copy. */
const double *wb_csv_column(const wb_csv *csv, size_t index);
double *wb_csv_column_mut(wb_csv *csv, size_t index);

/* Column called name, or NULL (errno ENOENT). */
const double *wb_csv_column_by_name(const wb_csv *csv, const char *name);

/*
 * Parses one number of len bytes at s with the grammar and rounding of the
 * reader above (e.g. a command-line option value; s need not be
 * NUL-terminated). Returns 0 and sets *ret_value, or -EINVAL when s is not
 * such a number (empty, spaces, trailing text), -EDOM for NaN or infinity
 * text, -ERANGE when it is too large for a double.
 */
int wb_csv_parse_number(const char *s, size_t len, double *ret_value);

/* Room wb_csv_format_double() needs at most, NUL included. */
#define WB_CSV_DOUBLE_MAX 32

/*
 * Writes x into buf (size bytes) as a number that the reader and strtod()
 * read back to the very same double (-0 stays -0), with as few significant
 * digits as printf's %.15g, %.16g or %.17g allow (or fewer, for subnormal
 * numbers): "0.1", "0.0005", "1e-05", "-0.11642014732813835", "100".
 * Returns the length (without the NUL), -EDOM when x is NaN or infinite
 * (the reader would refuse it), -ENOBUFS when size is too small
 * (WB_CSV_DOUBLE_MAX always suffices).
 */
int wb_csv_format_double(double x, char *buf, size_t size);

/*
 * Writes "file:line: column 5 (sg3): message" into buf (size bytes,
 * truncated, always NUL-terminated when size > 0), leaving out the line or
 * column part when err has none: "file: empty file". file is how the input
 * is named to the user (a path, "stdin"). Returns what snprintf returns.
 * A command prints it after "wingbench: ".
 */
int wb_csv_error_format(const wb_csv_error *err, const char *file, char *buf,
                        size_t size);
