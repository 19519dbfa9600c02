/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * wingbench compare: wing layouts or vein diameters across flapping
 * frequencies, as the paper's Figs. 13 and 14 show them, a table per value
 * of the factor not compared (tools/comparison.h, lib/store.h's
 * wb_store_compare).
 */
#include <errno.h>
#include <getopt.h>
#include <inttypes.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "commands.h"
#include "comparison.h"
#include "json.h"
#include "store.h"

static void usage(FILE *f)
{
	fputs("usage: wingbench [--db PATH] compare --by layout|veins [--veins IN,OUT | --wing NAME]\n"
	      "                 [--metric NAME] [--freq HZ[,HZ...]]... [--amplitude DEG] [--k K]\n"
	      "                 [--order N] [--atten DB] [--cutoff-mult M | --cutoff-hz HZ]\n"
	      "                 [--format table|csv|json]\n"
	      "\n"
	      "Compares wing layouts (Fig. 13 of the paper) or vein diameters (Fig. 14) across\n"
	      "flapping frequencies, never mixing the other factor: by layout, one table per\n"
	      "vein pair, a row per layout; by veins, one table per layout, a row per vein\n"
	      "pair; a column per frequency. Each cell is the metric of the newest done run\n"
	      "of that wing at that frequency, from its default analysis (or the one with\n"
	      "the filter options given), with its 95 % confidence interval.\n"
	      "\n" WB_COMPARE_HELP
	      "  --format FORMAT    table (default; \"-\" for an empty cell), csv or json\n"
	      "\n"
	      "csv: long format, a header line then one line per (wing, frequency), empty\n"
	      "cells included, values exact:\n"
	      "    wing,inner_mm,outer_mm,freq_hz,METRIC,ci95,run,analysis,n_runs\n"
	      "the wing always set, the rest empty for an empty cell; run is the run the\n"
	      "cell comes from, n_runs how many done runs qualified (only the newest is\n"
	      "shown). json: an array of the same cells as objects, veins_mm an array of\n"
	      "two, unknown values null.\n",
	      f);
}

static const char *const metric_units[WB_STORE_METRIC_MAX] = {
	[WB_STORE_METRIC_MEAN_LIFT_N] = "N",
	[WB_STORE_METRIC_PEAK_LIFT_N] = "N",
	[WB_STORE_METRIC_LIFT_PER_WATT] = "N/W",
	[WB_STORE_METRIC_POWER_LOADING_G_PER_W] = "g/W",
};

static void print_csv(const struct wb_compare_table *t, const char *metric)
{
	printf("wing,inner_mm,outer_mm,freq_hz,%s,ci95,run,analysis,n_runs\n", metric);
	for (size_t i = 0; i < t->n; i++)
		for (size_t j = 0; j < t->ncols; j++) {
			const struct wb_store_compare_row *r = &t->rows[i];
			const struct wb_store_compare_cell *c = &r->cells[j];

			printf("%s,", r->layout);
			wb_report_csv_number(r->inner_mm);
			putchar(',');
			wb_report_csv_number(r->outer_mm);
			putchar(',');
			wb_report_csv_number(t->freqs_hz[j]);
			putchar(',');
			wb_report_csv_number(c->value);
			putchar(',');
			wb_report_csv_number(c->ci95);
			if (c->run_id > 0)
				printf(",%" PRId64 ",%" PRId64 ",%u\n", c->run_id, c->analysis_id,
				       c->n_runs);
			else
				puts(",,,0");
		}
}

static int print_json(const struct wb_compare_table *t, const char *metric)
{
	json_t *arr = json_array();
	int rc;

	for (size_t i = 0; arr && i < t->n; i++)
		for (size_t j = 0; arr && j < t->ncols; j++) {
			const struct wb_store_compare_row *row = &t->rows[i];
			const struct wb_store_compare_cell *c = &row->cells[j];

			if (json_array_append_new(arr,
			                          json_pack("{so so so so so so so sI}", "wing",
			                                    wb_json_text(row->layout), "veins_mm",
			                                    json_pack("[ff]", row->inner_mm,
			                                              row->outer_mm),
			                                    "freq_hz", wb_json_real(t->freqs_hz[j]),
			                                    metric, wb_json_real(c->value), "ci95",
			                                    wb_json_real(c->ci95), "run",
			                                    wb_json_id(c->run_id), "analysis",
			                                    wb_json_id(c->analysis_id), "n_runs",
			                                    (json_int_t)c->n_runs)) < 0) {
				json_decref(arr);
				arr = NULL;
			}
		}
	rc = wb_report_json(arr);
	json_decref(arr);
	return rc;
}

/* Table cells are formatted first, so that every column is as wide as its
 * widest cell. */
#define CELL_MAX 64

static void format_label(const struct wb_store_compare_row *r, bool by_layout, char *buf)
{
	if (by_layout)
		snprintf(buf, CELL_MAX, "%s", r->layout);
	else
		snprintf(buf, CELL_MAX, "%g/%g", r->inner_mm, r->outer_mm);
}

/* One table: rows [first, end) of t, those of one vein pair (one layout). */
static int print_one(const struct wb_compare_table *t, size_t first, size_t end, bool by_layout,
                     enum wb_store_metric metric)
{
	size_t ncols = t->ncols, nrows = end - first, *width = calloc(ncols + 1, sizeof(size_t));
	char(*text)[CELL_MAX] = calloc((nrows + 1) * (ncols + 1), CELL_MAX);
	double *v = malloc((nrows ? nrows : 1) * sizeof(double)),
	       *ci = malloc((nrows ? nrows : 1) * sizeof(double));
	char name[CELL_MAX];
	int r = -ENOMEM;

	if (!width || !text || !v || !ci)
		goto out;
	/* text[i * (ncols + 1) + j]: line i (0 the header), column j (0 the
	 * row's label). */
	snprintf(text[0], CELL_MAX, "%s", by_layout ? "wing" : "veins mm");
	for (size_t j = 0; j < ncols; j++) {
		/* Each column with the decimals its values need. */
		for (size_t i = 0; i < nrows; i++) {
			const struct wb_store_compare_cell *c = &t->rows[first + i].cells[j];
			v[i] = c->run_id > 0 ? c->value : (double)NAN;
			ci[i] = c->run_id > 0 ? c->ci95 : (double)NAN;
		}
		int dec = wb_report_decimals(v, ci, nrows);
		snprintf(text[1 + j], CELL_MAX, "%g Hz", t->freqs_hz[j]);
		for (size_t i = 0; i < nrows; i++) {
			char *cell = text[(i + 1) * (ncols + 1) + 1 + j];
			if (isfinite(v[i]))
				wb_report_pm(v[i], ci[i], dec, cell, CELL_MAX);
			else
				snprintf(cell, CELL_MAX, "-");
		}
	}
	for (size_t i = 0; i < nrows; i++)
		format_label(&t->rows[first + i], by_layout, text[(i + 1) * (ncols + 1)]);
	for (size_t i = 0; i <= nrows; i++)
		for (size_t j = 0; j <= ncols; j++) {
			size_t len = strlen(text[i * (ncols + 1) + j]);
			if (len > width[j])
				width[j] = len;
		}

	wb_compare_table_name(&t->rows[first], by_layout ? WB_STORE_BY_LAYOUT : WB_STORE_BY_VEINS,
	                      name, sizeof(name));
	printf("%s (%s) +- ci95, %s\n", wb_store_metric_name(metric), metric_units[metric], name);
	for (size_t i = 0; i <= nrows; i++) {
		printf("%-*s", (int)width[0], text[i * (ncols + 1)]);
		for (size_t j = 1; j <= ncols; j++)
			printf("  %*s", (int)width[j], text[i * (ncols + 1) + j]);
		putchar('\n');
	}
	r = 0;
out:
	free(width);
	free(text);
	free(v);
	free(ci);
	return r;
}

/* Table after table, a blank line between them. */
static int print_tables(const struct wb_compare_table *t, enum wb_store_group by,
                        enum wb_store_metric metric)
{
	for (size_t first = 0; first < t->n;) {
		size_t end = first + 1;
		while (end < t->n && !wb_compare_table_starts(t, by, end))
			end++;
		if (first > 0)
			putchar('\n');
		int r = print_one(t, first, end, by == WB_STORE_BY_LAYOUT, metric);
		if (r < 0)
			return r;
		first = end;
	}
	return 0;
}

int wb_cmd_compare(int argc, char **argv, const struct wb_globals *g)
{
	enum { OPT_FORMAT = 256 };
	static const struct option options[] = {
		WB_COMPARE_OPTIONS,
		{ "format", required_argument, NULL, OPT_FORMAT },
		{ "help", no_argument, NULL, 'h' },
		{ 0 },
	};
	struct wb_compare_query q = { 0 };
	enum wb_format format = WB_FORMAT_TABLE;
	struct wb_compare_table t = { 0 };
	wb_store *s = NULL;
	wb_error e;
	int c, r, rc = WB_EXIT_BAD_INPUT;

	while ((c = getopt_long(argc, argv, ":h", options, NULL)) != -1) {
		switch (c) {
		case OPT_FORMAT:
			if (wb_opt_format(optarg, &format) < 0)
				goto out;
			break;
		case 'h':
			usage(stdout);
			rc = WB_EXIT_OK;
			goto out;
		default:
			r = wb_compare_option(&q, c, optarg, "compare", argv);
			if (r != WB_EXIT_OK) {
				rc = r;
				goto out;
			}
		}
	}
	if (wb_opt_no_args("compare", "compare", argc, argv) < 0 ||
	    wb_compare_query_check(&q, "compare") < 0)
		goto out;

	s = wb_cmd_open_store(g, WB_STORE_READONLY, &rc);
	if (!s)
		goto out;
	if (wb_compare_read(s, &q, &t, &e) < 0) {
		rc = wb_fail(&e);
		goto out;
	}
	if (format == WB_FORMAT_JSON) {
		rc = print_json(&t, wb_store_metric_name(q.metric));
		goto out;
	}
	r = 0;
	if (format == WB_FORMAT_CSV)
		print_csv(&t, wb_store_metric_name(q.metric));
	else if (t.n == 0)
		printf("%s: no done run%s\n", wb_store_metric_name(q.metric),
		       q.flt.layout || q.flt.inner_mm > 0 || q.nfreqs || q.flt.amplitude_deg > 0 ||
		                       q.flt.k > 0
		               ? " matches"
		               : "");
	else
		r = print_tables(&t, q.by, q.metric);
	rc = WB_EXIT_FAILURE;
	if (r < 0 || fflush(stdout) != 0 || ferror(stdout)) {
		wb_errorf("compare: cannot write the comparison: %s", strerror(r == -ENOMEM ? ENOMEM
		                                                               : errno      ? errno
		                                                                            : EIO));
		goto out;
	}
	rc = WB_EXIT_OK;
out:
	wb_compare_table_clear(&t);
	wb_compare_query_clear(&q);
	wb_store_close(s);
	return rc;
}
