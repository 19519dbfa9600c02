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

/* The daemon's database, used when --db is not given. */
#define WB_DEFAULT_DB "/var/lib/wingbench/wingbench.db"

int wb_cmd_analyse(int argc, char **argv, const struct wb_globals *g);
int wb_cmd_import(int argc, char **argv, const struct wb_globals *g);
int wb_cmd_replay(int argc, char **argv, const struct wb_globals *g);
int wb_cmd_filter(int argc, char **argv, const struct wb_globals *g);
int wb_cmd_calibration(int argc, char **argv, const struct wb_globals *g);
int wb_cmd_linkage(int argc, char **argv, const struct wb_globals *g);
int wb_cmd_plot(int argc, char **argv, const struct wb_globals *g);
int wb_cmd_runs(int argc, char **argv, const struct wb_globals *g);
int wb_cmd_compare(int argc, char **argv, const struct wb_globals *g);
int wb_cmd_export(int argc, char **argv, const struct wb_globals *g);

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

struct wb_store;

/*
 * Opens the results database of --db (or WB_DEFAULT_DB) with lib/store.h's
 * flags; on failure prints why and returns NULL.
 */
struct wb_store *wb_cmd_open_store(const struct wb_globals *g, unsigned flags);

/*
 * Parses "IN,OUT" (two numbers above 0, mm) for option opt; prints and
 * returns -EINVAL when it is not that.
 */
int wb_opt_veins(const char *opt, const char *arg, double *ret_inner_mm, double *ret_outer_mm);

struct wb_result;
struct wb_filter_settings;

/* The results as a table a technician reads: the metrics, then one line a
 * repetition named files[i] (saturated and file_rate may be NULL). */
void wb_report_table(const struct wb_result *r, const struct wb_filter_settings *fs,
                     const char *const *files, const size_t *saturated,
                     const double *file_rate);

/* The filtered ensemble-averaged lift to path, one value a line under the
 * header lift_n, through a temporary file renamed when complete. 0 or a
 * negative errno. */
int wb_report_trace(const char *path, const double *x, size_t n);

/* The filter options of analyse, replay and plot: --order N, --atten DB,
 * --cutoff-mult M or --cutoff-hz HZ; 0 = not given. */
struct wb_filter_opts {
	unsigned order;
	double atten_db;
	double cutoff_mult;
	double cutoff_hz;
};

/* Parses the value of option opt (one of the four names above). Prints and
 * returns -EINVAL when it is not a number. */
int wb_filter_opts_set(struct wb_filter_opts *o, const char *opt, const char *arg);

/* Checks the options given (the two cut-offs exclude each other, values
 * above 0) and lays them over the defaults in *fs. Prints and returns
 * -EINVAL when they are wrong. */
int wb_filter_opts_apply(const char *cmd, const struct wb_filter_opts *o,
                         struct wb_filter_settings *fs);

/* A number for CSV output, shortest round trip; nothing when not finite. */
void wb_report_csv_number(double x);

/* A JSON number, or null when x is not finite (NaN: unknown). */
typedef struct json_t json_t;
json_t *wb_report_json_real(double x);

/* "value +- ci95", both to the decimals that give the interval two
 * significant digits, so that the value shows no more than it knows:
 * "0.2599 +- 0.0023". */
void wb_report_pm(double value, double ci95, char *buf, size_t size);

/* --format table|csv|json of the listing commands. */
enum wb_format { WB_FORMAT_TABLE, WB_FORMAT_CSV, WB_FORMAT_JSON };

/* Parses a --format value; prints and returns -EINVAL for another. */
int wb_opt_format(const char *arg, enum wb_format *ret_format);
