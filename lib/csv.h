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
