/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * The subcommands of wingbench (tools/cmd-<name>.c) and the few helpers
 * they share: option values (tools/options.c) and what analyse and replay
 * print (tools/report.c). Everything else is lib/'s.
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

#include <signal.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "error.h"
#include "rpc.h"

typedef struct json_t json_t;

/* Options given before the subcommand; NULL when not given (the
 * subcommand then uses the daemon's defaults, lib/paths.h). */
struct wb_globals {
	const char *db_path;
	const char *socket_path;
};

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
int wb_cmd_start(int argc, char **argv, const struct wb_globals *g);
int wb_cmd_status(int argc, char **argv, const struct wb_globals *g);
int wb_cmd_watch(int argc, char **argv, const struct wb_globals *g);
int wb_cmd_stop(int argc, char **argv, const struct wb_globals *g);
int wb_cmd_demo(int argc, char **argv, const struct wb_globals *g);

/* Exit statuses. */
enum {
	WB_EXIT_OK = 0,
	WB_EXIT_FAILURE = 1,
	WB_EXIT_BAD_INPUT = 2,
};

/* ---- errors (tools/options.c) ----------------------------------------- */

/*
 * Says what failed, once, as "wingbench: <what>: <why>" (lib's
 * wb_error_print), and returns the exit status its kind calls for: 2 for
 * bad input, 1 otherwise. A field that names a run parameter or filter
 * setting of an error about no file ("freq_hz") is shown as the option
 * that sets it ("--freq").
 */
int wb_fail(wb_error *e);

/* A message of the command's own (about its options, mostly), through
 * the same formatter: "wingbench: " fmt "\n". The caller chooses the exit
 * status. */
void wb_errorf(const char *fmt, ...) __attribute__((format(printf, 1, 2)));

/* ---- option values (tools/options.c) ---------------------------------- */

/*
 * Option values, strict: the whole of arg must be the value. On failure
 * they print "wingbench: <opt>: expected ..., got \"<arg>\"" and return
 * -EINVAL (the subcommand exits 2); ret_ is then untouched.
 */
int wb_opt_unsigned(const char *opt, const char *arg, unsigned *ret_value);
int wb_opt_double(const char *opt, const char *arg, double *ret_value);

/* --freq-tolerance PCT (above 0, at most 50), or an error printed. */
int wb_opt_freq_tolerance(const char *arg, double *ret_pct);

/* A run id: digits only (no sign, no exponent, no spaces), 1 to
 * INT64_MAX. opt names it in the message ("RUN"). */
int wb_opt_run_id(const char *opt, const char *arg, int64_t *ret_id);

/*
 * The options that name a run's wing and mechanism, as import and start
 * take them: --wing, --veins, --mass, --amplitude, --k, --operator. A
 * command puts WB_RUN_OPTIONS in its getopt_long table (its own option
 * values below 0x200) and hands every option to wb_opt_run_param(): 1
 * when it was one of these (its value parsed into *rp), 0 when not, or
 * -EINVAL with the message printed.
 */
enum {
	WB_OPT_WING = 0x200,
	WB_OPT_VEINS,
	WB_OPT_MASS,
	WB_OPT_AMPLITUDE,
	WB_OPT_K,
	WB_OPT_OPERATOR,
};
#define WB_RUN_OPTIONS \
	{ "wing", required_argument, NULL, WB_OPT_WING }, \
		{ "veins", required_argument, NULL, WB_OPT_VEINS }, \
		{ "mass", required_argument, NULL, WB_OPT_MASS }, \
		{ "amplitude", required_argument, NULL, WB_OPT_AMPLITUDE }, \
		{ "k", required_argument, NULL, WB_OPT_K }, \
	{ \
		"operator", required_argument, NULL, WB_OPT_OPERATOR \
	}
struct wb_run_params;
int wb_opt_run_param(struct wb_run_params *rp, int c, const char *arg);

/* "IN,OUT": two numbers above 0, mm. */
int wb_opt_veins(const char *opt, const char *arg, double *ret_inner_mm, double *ret_outer_mm);

/* --freq HZ[,HZ...]: one frequency or a comma list, each above 0 Hz,
 * appended to *freqs (malloc'd, grown), *n of them. */
int wb_opt_freqs(const char *arg, double **freqs, size_t *n);

/* 0 when no argument is left after the options (optind == argc), else
 * prints "cmd: unexpected argument ..." naming it and its help (help:
 * the command whose --help to see, e.g. "plot") and returns -EINVAL. */
int wb_opt_no_args(const char *cmd, const char *help, int argc, char **argv);

/* Names the options that must be given and were not (missing[i] for
 * names[i], n of them) in one message, "cmd: --wing and --k are required
 * (hint)", and returns -EINVAL; 0 when none is missing. */
int wb_opt_missing(const char *cmd, const char *hint, const char *const *names, const bool *missing,
                   size_t n);

/*
 * Reports a getopt_long() failure (it returned '?' or ':', with opterr 0
 * and an optstring starting with ':') for subcommand cmd, naming the
 * option; returns WB_EXIT_BAD_INPUT.
 */
int wb_opt_failed(const char *cmd, int c, char **argv);

/* --by layout|veins and --metric NAME of compare and plot compare;
 * print and return -EINVAL for another value. */
int wb_opt_by(const char *arg, int *ret_by);
int wb_opt_metric(const char *arg, int *ret_metric);

/* --format table|csv|json of the listing commands. */
enum wb_format { WB_FORMAT_TABLE, WB_FORMAT_CSV, WB_FORMAT_JSON };

/* Parses a --format value; prints and returns -EINVAL for another. */
int wb_opt_format(const char *arg, enum wb_format *ret_format);

struct wb_filter_override;

/* The filter options of analyse, replay and plot: opt is "--order",
 * "--atten", "--cutoff-mult" or "--cutoff-hz"; the value is recorded as
 * given (lib/params.h). Prints and returns -EINVAL when it is not a
 * number. */
int wb_opt_filter(struct wb_filter_override *o, const char *opt, const char *arg);

struct wb_store;

/*
 * Opens the results database of --db (or the daemon's, lib/paths.h) with
 * lib/store.h's flags; on failure prints why and returns NULL with *ret_rc
 * the exit status.
 */
struct wb_store *wb_cmd_open_store(const struct wb_globals *g, unsigned flags, int *ret_rc);

/* ---- the daemon (tools/daemon.c) -------------------------------------- */

struct wb_client;

/* The connection to the daemon at --socket (or lib/paths.h's); on
 * failure says why and how to start one, and returns NULL with *ret_rc
 * the exit status (1). */
struct wb_client *wb_cmd_connect(const struct wb_globals *g, int *ret_rc);

/* Says what the daemon refused or why it could not answer (a refusal
 * for want of permission says who may); returns the exit status. */
int wb_cmd_daemon_fail(wb_error *e);

/* A call (params taken) that says what failed: an exit status, and the
 * result in *ret_result when 0. */
int wb_cmd_call(struct wb_client *c, enum wb_rpc_method method, json_t *params,
                json_t **ret_result);

/* A run followed to its end, and how it ended. */
struct wb_followed {
	int64_t run;
	int state;        /* enum wb_store_run_state */
	char reason[512]; /* why it failed or was aborted; "" */
	json_t *results;  /* run.results' results (a reference), or NULL */
};

/* How progress is shown: one line (start --wait, demo), or watch's view
 * (bars, frequency, counts, the live lift). On a terminal (stderr) both
 * redraw in place; otherwise they print plain lines. */
enum wb_follow_view { WB_FOLLOW_LINE, WB_FOLLOW_WATCH };

/*
 * Follows the runs *runs (*n of them; the client subscribed already) until
 * each has ended, showing their progress on stderr; with until_idle (watch
 * without RUN) also the ones that start after them, until nothing runs or
 * waits, *runs and *n growing (from none: the run in progress). Stops
 * early when *interrupted (NULL: never) becomes true. Returns 0 when
 * every run ended done, else 1 (or the exit status of what failed).
 * Free *runs with wb_followed_free().
 */
int wb_follow(struct wb_client *c, struct wb_followed **runs, size_t *n, bool until_idle,
              enum wb_follow_view view, volatile sig_atomic_t *interrupted);
void wb_followed_free(struct wb_followed *runs, size_t n);

/* A run's results as analyse prints them (wb_report_table), or how it
 * ended when not done. Returns an exit status. */
int wb_cmd_print_results(struct wb_client *c, const struct wb_followed *r);

/* ---- what analyse and replay print (tools/report.c) ------------------- */

struct wb_result;
struct wb_filter_settings;

/* The results as a table a technician reads: the metrics, then (when
 * r->rep is there) one line a repetition named files[i], recorded at
 * file_rate[i] Hz. */
void wb_report_table(const struct wb_result *r, const struct wb_filter_settings *fs,
                     const char *const *files, const double *file_rate);

/* The filtered ensemble-averaged lift of r to path ("-": standard
 * output; else lib/basic/atomicfile.h: whole or not at all), a line a
 * sample under the header phase,t_s,lift_n: phase counts cycles from the
 * first edge counted (its fraction is the phase in the cycle), t_s the
 * time from it. Prints what failed; returns an exit status. */
int wb_report_trace(const char *path, const struct wb_result *r);

/* Writes the JSON document j to stdout (lib/json.h, indented); prints
 * what failed. Returns an exit status. Does not take j. */
int wb_report_json(const json_t *j);

/* s for a table on a terminal: control characters (an escape sequence in
 * an operator's name, say) written as \xNN or \uNNNN, never passed on;
 * into buf (cut to size), which it returns. NULL for NULL. */
const char *wb_report_safe(const char *s, char *buf, size_t size);

/* A number for CSV output, shortest round trip; nothing when not finite. */
void wb_report_csv_number(double x);

/*
 * The decimals of a column of n values with their 95 % intervals (ci95
 * may be NULL, entries NaN or 0: none): those that give the smallest
 * interval two significant digits, so that no value shows more than it
 * knows, or without any interval four significant digits of the largest
 * value. 0..12.
 */
int wb_report_decimals(const double *values, const double *ci95, size_t n);

/* "value +- ci95" with that many decimals, or "value" when ci95 is not
 * finite: "0.2599 +- 0.0023", "0.2599 +- 0.0000", "0.2551". */
void wb_report_pm(double value, double ci95, int decimals, char *buf, size_t size);
