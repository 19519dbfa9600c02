/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * The subcommands of wingbench (tools/cmd-<name>.c) and the few helpers
 * they share (tools/wingbench.c).
 *
 * A subcommand is called with argv[0] its own name and the arguments after
 * it; it parses them with getopt_long (optind is reset for it), does its
 * job and returns the exit status: 0 success, 1 failure (a file that cannot
 * be read, the daemon gone), 2 bad input (options, file contents). Errors go
 * to stderr once, as "wingbench: <what>: <why>"; results alone go to stdout.
 *
 * Adding a subcommand: write tools/cmd-<name>.c, declare its function below,
 * add one line to the table in tools/wingbench.c and the file to
 * tools/meson.build.
 */

#include <stdarg.h>

/* Options given before the subcommand; NULL when not given (the
 * subcommand then uses the daemon's defaults). */
struct wb_globals {
	const char *db_path;
	const char *socket_path;
};

int wb_cmd_analyse(int argc, char **argv, const struct wb_globals *g);
int wb_cmd_filter(int argc, char **argv, const struct wb_globals *g);
int wb_cmd_calibration(int argc, char **argv, const struct wb_globals *g);
int wb_cmd_linkage(int argc, char **argv, const struct wb_globals *g);

/* Exit statuses. */
enum {
	WB_EXIT_OK = 0,
	WB_EXIT_FAILURE = 1,
	WB_EXIT_BAD_INPUT = 2,
};

/* Prints "wingbench: " fmt "\n" to stderr. */
void wb_error(const char *fmt, ...) __attribute__((format(printf, 1, 2)));

/*
 * Option values, strict: the whole of arg must be the value. On failure
 * they print "wingbench: <opt>: expected ..., got \"<arg>\"" and return
 * -EINVAL (the subcommand exits 2); ret_ is then untouched.
 */
int wb_opt_unsigned(const char *opt, const char *arg, unsigned *ret_value);
int wb_opt_double(const char *opt, const char *arg, double *ret_value);

/*
 * Reports a getopt_long() failure (it returned '?' or ':', with opterr 0
 * and an optstring starting with ':') for subcommand cmd, naming the
 * option; returns WB_EXIT_BAD_INPUT.
 */
int wb_opt_failed(const char *cmd, int c, char **argv);
