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
 *  - A field is a number of lib/basic/number.h's grammar, read bit for bit
 *    as strtod() reads it; NaN and infinity are refused.
 *  - Every row has exactly as many fields as the header; there is at least
 *    one row; empty lines and empty fields are errors.
 */

#include <stddef.h>

#include "error.h"

typedef struct wb_csv wb_csv;

/* The largest CSV file read: 512 MiB of text (a repetition of some ten
 * million samples), refused from its size before it is read (EFBIG). */
#define WB_CSV_MAX_BYTES ((size_t)512 << 20)

/*
 * Reads and parses the regular file at path (lib/basic/readfile.h: a FIFO
 * or a device is refused). The file is read whole (not mapped: a mapped
 * file that another process truncates would kill this one). NULL with
 * errno set on failure; then *ret_err, when not NULL, says what and where:
 * the file, the line (the header is line 1), the field "column 5 (sg3)"
 * and why ("expected a number, got \"abc\"", "row has 11 fields, header
 * has 10", "empty file"), EBADMSG for a bad table.
 */
wb_csv *wb_csv_read_file(const char *path, wb_error *ret_err);

/* The same from an open descriptor (a file, a pipe, standard input), read
 * to its end; fd stays open and belongs to the caller. name is how errors
 * name the input ("stdin"). */
wb_csv *wb_csv_read_fd(int fd, const char *name, wb_error *ret_err);

/* The same from len bytes in memory (no terminating NUL needed; NUL bytes
 * are simply not numbers), named name in errors (NULL: no name). buf is
 * not kept. */
wb_csv *wb_csv_parse(const void *buf, size_t len, const char *name, wb_error *ret_err);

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
 * The sample rate of column index (0-based), times in seconds (the
 * exchange format's t_s): they must increase in uniform steps, each
 * within 1 % of the mean step, far above the rounding of a printed time
 * and far below a missing or repeated row. Needs two rows or more. Returns
 * 0 and sets *ret_rate_hz; -EBADMSG with *ret_err naming the file name,
 * the line, the field "column 1 (t_s)" and why ("time must increase"),
 * -EINVAL for fewer rows or no such column.
 */
int wb_csv_time_rate(const wb_csv *csv, size_t index, const char *name, double *ret_rate_hz,
                     wb_error *ret_err);

/* Rates that differ by less than this, relative, are the same rate: the
 * printed precision of t_s never makes two. */
#define WB_CSV_RATE_TOLERANCE 1e-6

/*
 * Writes csv to the descriptor fd in this format: the header line, then
 * every row, each number as wb_number_format() writes it (the shortest
 * text that reads back to the same double), lines ending in "\n". Rows
 * are formatted in blocks of about 1 MiB, up to threads blocks at once on
 * as many threads (0 and 1: this one alone; at most 8), and each block
 * goes out in one write(). fd stays open and belongs to the caller.
 * Returns 0; -EDOM when a number is not finite (the blocks before its own
 * have been written), -ENOMEM, or write()'s negative errno.
 */
int wb_csv_write(const wb_csv *csv, int fd, unsigned threads);
