/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * What `wingbench compare` and `wingbench plot compare` share: their
 * options (what to compare, which runs, which analysis) and the
 * comparison read whole from the database (lib/store.h,
 * wb_store_compare), a row per wing, table after table.
 */

#include <getopt.h>
#include <stdbool.h>

#include "params.h"
#include "store.h"

/* Option ids, below the plot options' 0x200. */
enum {
	WB_CMP_OPT_BY = 0x180,
	WB_CMP_OPT_METRIC,
	WB_CMP_OPT_FREQ,
	WB_CMP_OPT_WING,
	WB_CMP_OPT_VEINS,
	WB_CMP_OPT_AMPLITUDE,
	WB_CMP_OPT_K,
	WB_CMP_OPT_ORDER,
	WB_CMP_OPT_ATTEN,
	WB_CMP_OPT_MULT,
	WB_CMP_OPT_HZ,
	WB_CMP_OPT_SIM,
};

#define WB_COMPARE_OPTIONS \
	{ "by", required_argument, NULL, WB_CMP_OPT_BY }, \
		{ "metric", required_argument, NULL, WB_CMP_OPT_METRIC }, \
		{ "freq", required_argument, NULL, WB_CMP_OPT_FREQ }, \
		{ "wing", required_argument, NULL, WB_CMP_OPT_WING }, \
		{ "veins", required_argument, NULL, WB_CMP_OPT_VEINS }, \
		{ "amplitude", required_argument, NULL, WB_CMP_OPT_AMPLITUDE }, \
		{ "k", required_argument, NULL, WB_CMP_OPT_K }, \
		{ "order", required_argument, NULL, WB_CMP_OPT_ORDER }, \
		{ "atten", required_argument, NULL, WB_CMP_OPT_ATTEN }, \
		{ "cutoff-mult", required_argument, NULL, WB_CMP_OPT_MULT }, \
		{ "cutoff-hz", required_argument, NULL, WB_CMP_OPT_HZ }, \
	{ \
		"include-sim", no_argument, NULL, WB_CMP_OPT_SIM \
	}

/* The options' help, for both usages. */
#define WB_COMPARE_HELP \
	"  --by layout|veins  compare the wing layouts of one vein pair, or the vein\n" \
	"                     pairs of one layout; one table per vein pair (layout)\n" \
	"                     unless --veins (--wing) chooses it\n" \
	"  --veins IN,OUT     with --by layout: only that vein pair, mm\n" \
	"  --wing NAME        with --by veins: only that layout\n" \
	"  --metric NAME      mean_lift_n (default, N), peak_lift_n (N), lift_per_watt\n" \
	"                     (N/W) or power_loading_g_per_w (g/W)\n" \
	"  --freq HZ          the columns, in this order; repeat it or give a comma list\n" \
	"                     (default: every nominal frequency of the done runs)\n" \
	"  --amplitude DEG, --k K\n" \
	"                     only runs at that amplitude, quick-return ratio\n" \
	"  --order N, --atten DB, --cutoff-mult M, --cutoff-hz HZ\n" \
	"                     each run's analysis with its default filter with these\n" \
	"                     laid over (made by replay --save), not its default one\n" \
	"  --include-sim      the simulated rig's runs too (left out: no measurement)\n"

struct wb_compare_query {
	bool have_by;
	enum wb_store_group by;
	enum wb_store_metric metric;
	double *freqs; /* malloc'd; nfreqs 0: the runs' own */
	size_t nfreqs;
	struct wb_store_run_filter flt;
	bool have_fo;
	struct wb_filter_override fo;
	bool include_sim; /* --include-sim */
};

/* Takes getopt's answer c with its argument for cmd ("plot compare"):
 * WB_EXIT_OK, or the exit status after saying what is wrong (an option
 * that is not one of these, from argv, included). */
int wb_compare_option(struct wb_compare_query *q, int c, const char *arg, const char *cmd,
                      char **argv);

/* After the options, for cmd ("compare"): --by given, --wing and --veins
 * where they fix the factor not compared. 0 or -EINVAL (said). */
int wb_compare_query_check(const struct wb_compare_query *q, const char *cmd);

void wb_compare_query_clear(struct wb_compare_query *q);

/* The comparison, its rows owned (layout and cells copied). */
struct wb_compare_table {
	size_t ncols;
	double *freqs_hz;
	size_t n, cap;
	struct wb_store_compare_row *rows;
};

/* Reads the comparison q asks for: 0, or a negative errno with *ret_err
 * filled. An empty comparison has the asked columns, if any. */
int wb_compare_read(wb_store *s, const struct wb_compare_query *q, struct wb_compare_table *ret,
                    wb_error *ret_err);

/* Whether row i begins a table: the first, or another vein pair (by
 * layout) or layout (by veins) than the row before. */
bool wb_compare_table_starts(const struct wb_compare_table *t, enum wb_store_group by, size_t i);

/* "veins 0.5/0.8 mm" or "Wing8235": what the rows of row r's table share. */
void wb_compare_table_name(const struct wb_store_compare_row *r, enum wb_store_group by, char *buf,
                           size_t size);

void wb_compare_table_clear(struct wb_compare_table *t);
