/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * The one error type of lib/: what went wrong, where, and whose fault it
 * was. Every function of lib/ that can fail on outside input (a file, an
 * option, a request) fills one, so a caller never guesses which buffer
 * was filled, and the command and the daemon say it the same way:
 *
 *     wingbench: FT90017.cal:12: Axis Fz: 5 values, expected 6
 *                \---- file --/ \line/ \field/  \-- message --/
 *
 * A function takes `wb_error *ret_err` last (NULL when the caller does not
 * want to know), fills it when it fails and leaves it alone when it
 * succeeds, and still returns a negative errno (or NULL with errno set),
 * the code below. filters/ knows nothing of this: its functions return a
 * negative errno and its validators name the bad parameter; lib/ turns
 * that into a wb_error at the boundary.
 *
 * Plain data, owned by the caller (usually on its stack); no allocation,
 * so it can be filled when memory has run out.
 */

#include <stdarg.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdio.h>

/* Whose fault: it decides a command's exit status (2 or 1) and a JSON-RPC
 * error's code. */
enum wb_error_kind {
	WB_ERROR_NONE = 0, /* not filled */
	/* The input is wrong: a file's contents, an option, a request, a run
	 * or file that does not exist. The user can mend it. Exit 2. */
	WB_ERROR_INPUT,
	/* Anything else: the system, the disk, memory, the database. Exit 1. */
	WB_ERROR_FAILURE,
};

#define WB_ERROR_FILE_MAX 256
#define WB_ERROR_FIELD_MAX 64
#define WB_ERROR_MESSAGE_MAX 320

typedef struct wb_error {
	enum wb_error_kind kind;
	/* Positive errno, the one the failing function returned negated:
	 * EBADMSG for a bad file, EINVAL for a bad value, else what the
	 * system said (ENOENT, EACCES, ENOSPC, ENOMEM, ...). */
	int code;
	/* The input as it is named to the user (a path, "stdin", "run 7");
	 * "" when the error is about no file. Cut to fit. */
	char file[WB_ERROR_FILE_MAX];
	/* 1-based line in it; 0 when the error is not about a line. */
	size_t line;
	/* What in it: "run.tare_s", "column 5 (sg3)", "Axis Fz",
	 * "block 12 at byte 49216", "--freq"; "" when none. Control bytes
	 * (from a name in the input) are shown as '?'. */
	char field[WB_ERROR_FIELD_MAX];
	/* Why, without the place, no final period: "expected a number above
	 * 0 s, got \"-1\"", "No such file or directory". */
	char message[WB_ERROR_MESSAGE_MAX];
} wb_error;

/*
 * The kind an errno code is, when nothing says otherwise: contents and
 * values (EBADMSG, EINVAL, ERANGE, EDOM, EPROTONOSUPPORT for a file newer
 * than this build, ENODATA for nothing to work on) and names of nothing
 * (ENOENT, ENOTDIR, EISDIR, ENAMETOOLONG, ELOOP: a run, a file, a folder
 * that is not there or not of its kind) are bad input; everything else
 * (permissions, space, memory, I/O, a busy database) is a failure.
 */
enum wb_error_kind wb_error_kind_of(int code);

/*
 * Fills *e, when e is not NULL, with code (> 0), its kind from
 * wb_error_kind_of(), file (NULL: none), line (0: none), field (NULL:
 * none) and the message fmt. Returns -code, so that a function can end
 * with `return wb_error_set(...)`, and sets errno to code.
 */
int wb_error_set(wb_error *e, int code, const char *file, size_t line, const char *field,
                 const char *fmt, ...) __attribute__((format(printf, 6, 7)));
int wb_error_setv(wb_error *e, int code, const char *file, size_t line, const char *field,
                  const char *fmt, va_list ap) __attribute__((format(printf, 6, 0)));

/* A value that is not allowed (EINVAL, bad input), about field (NULL:
 * none) and no file: what a checker of settings or requests says. */
int wb_error_invalid(wb_error *e, const char *field, const char *fmt, ...)
	__attribute__((format(printf, 3, 4)));

/*
 * What the system said: code (> 0) with strerror's text as the message,
 * about file (NULL: none). Returns -code and sets errno.
 */
int wb_error_errno(wb_error *e, int code, const char *file);

/* Sets the kind, when the errno code alone does not tell it (a file that
 * exists already where a new one is to be written, say). Returns -e->code
 * (or -EIO for NULL e) for the same `return` idiom. */
int wb_error_kind_set(wb_error *e, enum wb_error_kind kind);

/* Names the file when the function that failed did not know it (it parsed
 * memory), or renames it; leaves line and field. NULL e is fine. */
void wb_error_set_file(wb_error *e, const char *file);

/* Puts "fmt: " before the message (the context of a lower error:
 * "repetition 3: ..."), cutting the end if it must. NULL e is fine. */
void wb_error_prefix(wb_error *e, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* Whether e holds bad input: true for WB_ERROR_INPUT. */
bool wb_error_is_input(const wb_error *e);

/*
 * The error as one line, "<what>: <why>": "file:line: field: message",
 * leaving out the parts that are not there ("file: message",
 * "field: message", "message"). Writes into buf (size bytes, cut and
 * always NUL-terminated when size > 0); returns what snprintf returns.
 */
int wb_error_format(const wb_error *e, char *buf, size_t size);

/*
 * Writes "program: <what>: <why>\n" to f: the one way the command
 * ("wingbench") and the daemon say what failed. Bytes that are not
 * printable (a terminal's escape codes in a file name) are escaped.
 */
void wb_error_print(FILE *f, const char *program, const wb_error *e);
