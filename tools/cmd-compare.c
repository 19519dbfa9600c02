/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * wingbench compare: wing layouts or vein diameters across flapping
 * frequencies, as the paper's Figs. 13 and 14 show them, from the newest
 * default analysis of the newest done run of each group at each frequency
 * (lib/store.h, wb_store_compare).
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
#include "json.h"
#include "store.h"

static void usage(FILE *f)
{
	fputs("usage: wingbench [--db PATH] compare --by layout|veins [--metric NAME]\n"
	      "                         [--freq HZ[,HZ...]]... [--format table|csv|json]\n"
	      "\n"
	      "Compares wing layouts (Fig. 13 of the paper) or vein diameters (Fig. 14) across\n"
	      "flapping frequencies: one row per layout or vein pair, one column per frequency,\n"
	      "each cell the metric of the newest default analysis of the newest done run of\n"
	      "that group at that frequency, with its 95 % confidence interval (mean_lift_n\n"
	      "only: the database keeps no per-repetition power or peak).\n"
	      "\n"
	      "  --by layout|veins  one row per wing layout, or per (inner, outer) vein pair\n"
	      "  --metric NAME      mean_lift_n (default, N), peak_lift_n (N), lift_per_watt\n"
	      "                     (N/W) or power_loading_g_per_w (g/W)\n"
	      "  --freq HZ          the columns, in this order; repeat it or give a comma list\n"
	      "                     (default: every nominal frequency of the done runs)\n"
	      "  --format FORMAT    table (default; \"-\" for an empty cell), csv or json\n"
	      "\n"
	      "csv: long format, a header line then one line per (row, frequency), empty cells\n"
	      "included, values exact:\n"
	      "    wing,inner_mm,outer_mm,freq_hz,METRIC,ci95,run,analysis,n_runs\n"
	      "the row's group (wing, or inner_mm and outer_mm) always set, the rest empty for\n"
	      "an empty cell; run is the run the cell comes from, n_runs how many done runs\n"
	      "qualified (only the newest is shown). json: an array of the same cells as\n"
	      "objects, veins_mm an array of two, unknown values null.\n",
	      f);
}

static const char *const metric_units[WB_STORE_METRIC_MAX] = {
	[WB_STORE_METRIC_MEAN_LIFT_N] = "N",
	[WB_STORE_METRIC_PEAK_LIFT_N] = "N",
	[WB_STORE_METRIC_LIFT_PER_WATT] = "N/W",
	[WB_STORE_METRIC_POWER_LOADING_G_PER_W] = "g/W",
};

/* A row of the comparison, copied out of the callback. */
struct row {
	char *layout;              /* BY_LAYOUT */
	double inner_mm, outer_mm; /* BY_VEINS */
	struct wb_store_compare_cell *cells;
};

struct table {
	struct row *rows;
	size_t n, cap;
	size_t ncols;
	double *freqs_hz;
};

static void row_clear(struct row *r, size_t ncols)
{
	for (size_t i = 0; r->cells && i < ncols; i++)
		free((char *)r->cells[i].layout);
	free(r->cells);
	free(r->layout);
}

static int collect(const struct wb_store_compare_row *in, void *userdata)
{
	struct table *t = userdata;
	struct row *r;
	bool ok = true;

	if (!t->freqs_hz) {
		t->freqs_hz = malloc(in->ncols * sizeof(double));
		if (!t->freqs_hz)
			return -ENOMEM;
		memcpy(t->freqs_hz, in->freqs_hz, in->ncols * sizeof(double));
		t->ncols = in->ncols;
	}
	if (t->n == t->cap) {
		size_t cap = t->cap ? 2 * t->cap : 16;
		struct row *v = realloc(t->rows, cap * sizeof(*v));
		if (!v)
			return -ENOMEM;
		t->rows = v;
		t->cap = cap;
	}
	r = &t->rows[t->n++];
	*r = (struct row){ .inner_mm = in->inner_mm, .outer_mm = in->outer_mm };
	r->layout = in->layout ? strdup(in->layout) : NULL;
	r->cells = calloc(in->ncols, sizeof(*r->cells));
	if ((in->layout && !r->layout) || !r->cells)
		return -ENOMEM;
	for (size_t i = 0; i < in->ncols; i++) {
		r->cells[i] = in->cells[i];
		r->cells[i].layout = in->cells[i].layout ? strdup(in->cells[i].layout) : NULL;
		ok = ok && (r->cells[i].layout || !in->cells[i].layout);
	}
	return ok ? 0 : -ENOMEM;
}

/* The cell's wing: the row's when grouped by layout, else the run's. */
static const char *cell_layout(const struct row *r, const struct wb_store_compare_cell *c)
{
	return r->layout ? r->layout : c->layout;
}

static void cell_veins(const struct row *r, const struct wb_store_compare_cell *c,
                       double *ret_inner, double *ret_outer)
{
	*ret_inner = r->layout ? c->inner_mm : r->inner_mm;
	*ret_outer = r->layout ? c->outer_mm : r->outer_mm;
}

static void print_csv(const struct table *t, const char *metric)
{
	printf("wing,inner_mm,outer_mm,freq_hz,%s,ci95,run,analysis,n_runs\n", metric);
	for (size_t i = 0; i < t->n; i++)
		for (size_t j = 0; j < t->ncols; j++) {
			const struct row *r = &t->rows[i];
			const struct wb_store_compare_cell *c = &r->cells[j];
			const char *layout = cell_layout(r, c);
			double in, out;

			cell_veins(r, c, &in, &out);
			printf("%s,", layout ? layout : "");
			wb_report_csv_number(in);
			putchar(',');
			wb_report_csv_number(out);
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

static int print_json(const struct table *t, const char *metric)
{
	json_t *arr = json_array();
	int rc;

	for (size_t i = 0; arr && i < t->n; i++)
		for (size_t j = 0; arr && j < t->ncols; j++) {
			const struct row *row = &t->rows[i];
			const struct wb_store_compare_cell *c = &row->cells[j];
			double in, out;

			cell_veins(row, c, &in, &out);
			if (json_array_append_new(arr,
			                          json_pack("{so so so so so so so sI}", "wing",
			                                    wb_json_text(cell_layout(row, c)),
			                                    "veins_mm",
			                                    isfinite(in)
			                                            ? json_pack("[ff]", in, out)
			                                            : json_null(),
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

static void format_cell(const struct wb_store_compare_cell *c, char *buf)
{
	if (c->run_id <= 0 || !isfinite(c->value))
		snprintf(buf, CELL_MAX, "-");
	else if (isfinite(c->ci95))
		wb_report_pm(c->value, c->ci95, buf, CELL_MAX);
	else
		snprintf(buf, CELL_MAX, "%.5g", c->value);
}

static void format_label(const struct row *r, char *buf)
{
	if (r->layout)
		snprintf(buf, CELL_MAX, "%s", r->layout);
	else
		snprintf(buf, CELL_MAX, "%g/%g", r->inner_mm, r->outer_mm);
}

static int print_table(const struct table *t, bool by_layout, enum wb_store_metric metric)
{
	size_t ncols = t->ncols, *width = calloc(ncols + 1, sizeof(size_t));
	char(*text)[CELL_MAX] = calloc((t->n + 1) * (ncols + 1), CELL_MAX);

	if (!width || !text) {
		free(width);
		free(text);
		return -ENOMEM;
	}
	/* text[i * (ncols + 1) + j]: line i (0 the header), column j (0 the
	 * group). */
	snprintf(text[0], CELL_MAX, "%s", by_layout ? "wing" : "veins mm");
	for (size_t j = 0; j < ncols; j++)
		snprintf(text[1 + j], CELL_MAX, "%g Hz", t->freqs_hz[j]);
	for (size_t i = 0; i < t->n; i++) {
		format_label(&t->rows[i], text[(i + 1) * (ncols + 1)]);
		for (size_t j = 0; j < ncols; j++)
			format_cell(&t->rows[i].cells[j], text[(i + 1) * (ncols + 1) + 1 + j]);
	}
	for (size_t i = 0; i <= t->n; i++)
		for (size_t j = 0; j <= ncols; j++) {
			size_t len = strlen(text[i * (ncols + 1) + j]);
			if (len > width[j])
				width[j] = len;
		}

	printf("%s (%s)%s\n", wb_store_metric_name(metric), metric_units[metric],
	       metric == WB_STORE_METRIC_MEAN_LIFT_N ? " +- ci95" : "");
	for (size_t i = 0; i <= t->n; i++) {
		printf("%-*s", (int)width[0], text[i * (ncols + 1)]);
		for (size_t j = 1; j <= ncols; j++)
			printf("  %*s", (int)width[j], text[i * (ncols + 1) + j]);
		putchar('\n');
	}
	free(width);
	free(text);
	return 0;
}

int wb_cmd_compare(int argc, char **argv, const struct wb_globals *g)
{
	enum { OPT_BY = 256, OPT_METRIC, OPT_FREQ, OPT_FORMAT };
	static const struct option options[] = {
		{ "by", required_argument, NULL, OPT_BY },
		{ "metric", required_argument, NULL, OPT_METRIC },
		{ "freq", required_argument, NULL, OPT_FREQ },
		{ "format", required_argument, NULL, OPT_FORMAT },
		{ "help", no_argument, NULL, 'h' },
		{ 0 },
	};
	enum wb_store_metric metric = WB_STORE_METRIC_MEAN_LIFT_N;
	enum wb_format format = WB_FORMAT_TABLE;
	struct table t = { 0 };
	double *freqs = NULL;
	size_t nfreqs = 0;
	wb_store *s = NULL;
	wb_error e;
	int by = -1, m, c, r, rc = WB_EXIT_BAD_INPUT;

	while ((c = getopt_long(argc, argv, ":h", options, NULL)) != -1) {
		switch (c) {
		case OPT_BY:
			if (wb_opt_by(optarg, &by) < 0)
				goto out;
			break;
		case OPT_METRIC:
			if (wb_opt_metric(optarg, &m) < 0)
				goto out;
			metric = (enum wb_store_metric)m;
			break;
		case OPT_FREQ:
			r = wb_opt_freqs(optarg, &freqs, &nfreqs);
			if (r == -ENOMEM)
				rc = WB_EXIT_FAILURE;
			if (r < 0)
				goto out;
			break;
		case OPT_FORMAT:
			if (wb_opt_format(optarg, &format) < 0)
				goto out;
			break;
		case 'h':
			usage(stdout);
			rc = WB_EXIT_OK;
			goto out;
		default:
			rc = wb_opt_failed("compare", c, argv);
			goto out;
		}
	}
	if (wb_opt_no_args("compare", "compare", argc, argv) < 0)
		goto out;
	if (by < 0) {
		wb_errorf("compare: --by is required: layout or veins");
		goto out;
	}

	s = wb_cmd_open_store(g, WB_STORE_READONLY, &rc);
	if (!s)
		goto out;
	r = wb_store_compare(s, (enum wb_store_group)by, metric, NULL, freqs, nfreqs, collect, &t,
	                     &e);
	if (r == -ENOMEM)
		wb_error_errno(&e, ENOMEM, NULL);
	if (r < 0) {
		rc = wb_fail(&e);
		goto out;
	}
	if (!t.freqs_hz) /* no row: the columns asked for, if any */
		t.freqs_hz = freqs, t.ncols = nfreqs, freqs = NULL;

	if (format == WB_FORMAT_JSON) {
		rc = print_json(&t, wb_store_metric_name(metric));
		goto out;
	}
	r = 0;
	if (format == WB_FORMAT_CSV)
		print_csv(&t, wb_store_metric_name(metric));
	else
		r = print_table(&t, by == WB_STORE_BY_LAYOUT, metric);
	rc = WB_EXIT_FAILURE;
	if (r < 0 || fflush(stdout) != 0 || ferror(stdout)) {
		wb_errorf("compare: cannot write the comparison: %s", strerror(r == -ENOMEM ? ENOMEM
		                                                               : errno      ? errno
		                                                                            : EIO));
		goto out;
	}
	rc = WB_EXIT_OK;
out:
	for (size_t i = 0; i < t.n; i++)
		row_clear(&t.rows[i], t.ncols);
	free(t.rows);
	free(t.freqs_hz);
	free(freqs);
	wb_store_close(s);
	return rc;
}
