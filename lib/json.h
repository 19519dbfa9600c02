/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * JSON out: the one encoder of every JSON document the project writes,
 * the commands' --json and the daemon's control protocol alike. Values are
 * built with jansson (parsing stays jansson's too); this writes them, so
 * that a number is the shortest text that reads back to the same double
 * (lib/basic/number.h: 0.8, not jansson's 0.80000000000000004), and
 * strings are always valid UTF-8.
 */

#include <jansson.h>
#include <stdio.h>

#include "error.h"

/* wb_json_write() and wb_json_encode() flags. */
enum {
	/* Objects and arrays over several lines, one space an indent level,
	 * ending with a line end: a document for a person. Without it, one
	 * line and no line end: a message of the control protocol. */
	WB_JSON_PRETTY = 1u << 0,
};

/*
 * Writes j to f. Objects keep their keys in the order they were set.
 * Reals that are not finite (no JSON number can hold them) are written as
 * null. Returns 0, or -EIO when f fails, -EINVAL for a NULL j.
 */
int wb_json_write(FILE *f, const json_t *j, unsigned flags);

/* The same into a new NUL-terminated string (malloc'd; *ret_len, when not
 * NULL, its length). NULL with errno set on failure. */
char *wb_json_encode(const json_t *j, unsigned flags, size_t *ret_len);

/* A number, or null when x is NaN or infinite (unknown, undefined). */
json_t *wb_json_real(double x);

/* A string, or null for NULL. Bytes that are not valid UTF-8 (a file name
 * from another locale) become U+FFFD, so that the text is never lost
 * (jansson refuses invalid UTF-8 outright). */
json_t *wb_json_text(const char *s);

/* The same for an integer id, null when it is 0 (none). */
json_t *wb_json_id(long long id);
