/* SPDX-License-Identifier: GPL-3.0-or-later */
/* wingbench plot compare: a metric against frequency (tools/cmd-plot.c). */
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "commands.h"
#include "comparison.h"
#include "gnuplot.h"
#include "plot.h"
#include "store.h"

#define MAX_FREQS 256

/* The series label of a row: the layout, or its veins named in words. */
static void series_label(const struct wb_store_compare_row *r, enum wb_store_group by, char *buf,
                         size_t size)
{
	char a[32], b[32];

	if (by == WB_STORE_BY_LAYOUT)
		snprintf(buf, size, "%s", r->layout);
	else
		snprintf(buf, size, "inner %s mm, outer %s mm", wb_plot_num_mm(r->inner_mm, a),
		         wb_plot_num_mm(r->outer_mm, b));
}

/* What the rows of r's table share, for its panel's title. */
static void panel_label(const struct wb_store_compare_row *r, enum wb_store_group by, char *buf,
                        size_t size)
{
	char a[32], b[32];

	if (by == WB_STORE_BY_LAYOUT)
		snprintf(buf, size, "veins: inner %s mm, outer %s mm",
		         wb_plot_num_mm(r->inner_mm, a), wb_plot_num_mm(r->outer_mm, b));
	else
		snprintf(buf, size, "%s", r->layout);
}

static const char *metric_label(enum wb_store_metric m)
{
	switch (m) {
	case WB_STORE_METRIC_MEAN_LIFT_N:
		return "Mean lift (N)";
	case WB_STORE_METRIC_PEAK_LIFT_N:
		return "Peak lift (N)";
	case WB_STORE_METRIC_LIFT_PER_WATT:
		return "Lift per watt (N/W)";
	case WB_STORE_METRIC_POWER_LOADING_G_PER_W:
		return "Power loading (g/W)";
	default:
		return "?";
	}
}

static const char *metric_title(enum wb_store_metric m)
{
	switch (m) {
	case WB_STORE_METRIC_MEAN_LIFT_N:
		return "Mean lift";
	case WB_STORE_METRIC_PEAK_LIFT_N:
		return "Peak lift";
	case WB_STORE_METRIC_LIFT_PER_WATT:
		return "Lift per watt";
	case WB_STORE_METRIC_POWER_LOADING_G_PER_W:
		return "Power loading";
	default:
		return "?";
	}
}

/*
 * Line styles that stay apart in grey print: eight colours (black and
 * Okabe-Ito's) that differ in lightness, and twelve point shapes, filled
 * then open, so that no two of the first 24 lines look alike. Lines stay
 * solid: a dash pattern would dash the error bars too.
 */
static const char *const series_rgb[] = {
	"#000000", "#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#666666",
};
/* circle, square, triangle, diamond, inverted triangle, pentagon; filled,
 * then open. */
static const int series_pt[] = { 7, 5, 9, 13, 11, 15, 6, 4, 8, 12, 10, 14 };
#define N_SERIES_STYLES 24

static void gp_series_styles(FILE *f, size_t n)
{
	size_t ncol = sizeof(series_rgb) / sizeof(series_rgb[0]);
	size_t npt = sizeof(series_pt) / sizeof(series_pt[0]);

	for (size_t i = 0; i < n && i < N_SERIES_STYLES; i++)
		fprintf(f,
		        "set style line %zu linetype 1 linewidth 2 linecolor rgb '%s'"
		        " pointtype %d pointsize pt_size\n",
		        i + 1, series_rgb[i % ncol], series_pt[i % npt]);
}

static int cmp_double(const void *a, const void *b)
{
	double x = *(const double *)a, y = *(const double *)b;
	return (x > y) - (x < y);
}

/* Whether the cell has a point to draw. */
static bool has_point(const struct wb_store_compare_cell *c)
{
	return c->run_id > 0 && isfinite(c->value);
}

/*
 * One panel: rows [first, end) of t, one table (one vein pair or one
 * layout), a line per row. Data blocks are named $pP_S.
 */
static void script_panel(FILE *f, const struct wb_compare_table *t, size_t first, size_t end,
                         enum wb_store_group by, enum wb_store_metric metric, size_t panel,
                         const char *title)
{
	double ticks[MAX_FREQS], gap = HUGE_VAL, dodge = 0;
	size_t nticks = 0, n = end - first;
	bool any_ci = false, any_missing_ci = false;

	/* The columns that have a point, in order. */
	for (size_t i = first; i < end; i++)
		for (size_t j = 0; j < t->ncols; j++) {
			const struct wb_store_compare_cell *c = &t->rows[i].cells[j];
			bool seen = false;
			if (!has_point(c))
				continue;
			any_ci |= isfinite(c->ci95);
			any_missing_ci |= !isfinite(c->ci95);
			for (size_t k = 0; k < nticks; k++)
				seen |= fabs(ticks[k] - t->freqs_hz[j]) <=
				        WB_STORE_REL_TOL * t->freqs_hz[j];
			if (!seen && nticks < MAX_FREQS)
				ticks[nticks++] = t->freqs_hz[j];
		}
	qsort(ticks, nticks, sizeof(ticks[0]), cmp_double);
	for (size_t k = 1; k < nticks; k++)
		gap = fmin(gap, ticks[k] - ticks[k - 1]);
	double lo = ticks[0], hi = ticks[nticks - 1];
	double span = hi - lo;
	if (!(span > 0))
		span = hi > 4 ? 0.5 * hi : 2;
	/* One frequency: the spacing is the axis's margin around it. */
	if (!isfinite(gap))
		gap = 0.16 * span;
	/* Lines measured at the same frequencies would hide each other's
	 * bars: each is moved sideways a little, at most 4 % of the spacing
	 * of the frequencies, the whole spread within 16 % of it. */
	if (n > 1)
		dodge = fmin(0.04 * gap, 0.16 * gap / (double)(n - 1));

	for (size_t i = first; i < end; i++) {
		double dx = ((double)(i - first) - 0.5 * (double)(n - 1)) * dodge;
		fprintf(f, "$p%zu_%zu << EOD\n", panel, i - first + 1);
		for (size_t j = 0; j < t->ncols; j++) {
			const struct wb_store_compare_cell *c = &t->rows[i].cells[j];
			if (!has_point(c))
				continue;
			wb_gp_number(f, t->freqs_hz[j] + dx);
			fputc(' ', f);
			wb_gp_number(f, c->value);
			fputc(' ', f);
			wb_gp_number(f, c->ci95);
			fputc('\n', f);
		}
		fputs("EOD\n", f);
	}

	fputs("set title ", f);
	wb_gp_string(f, title);
	fputc('\n', f);
	/* The measured frequencies as the ticks, as the paper has them, when
	 * they are few; a margin so that the end points and their bars are not
	 * on the axes. */
	fprintf(f, "set xrange [%.9g:%.9g]\n", lo - 0.08 * span, hi + 0.08 * span);
	if (nticks <= 12) {
		fputs("set xtics (", f);
		for (size_t i = 0; i < nticks; i++)
			fprintf(f, "%s%.6g", i ? ", " : "", ticks[i]);
		fputs(")\nunset mxtics\n", f);
	} else
		fputs("set xtics autofreq\nset mxtics 2\n", f);
	fputs("set xlabel 'Flapping frequency (Hz)'\n", f);
	fputs("set ylabel ", f);
	wb_gp_string(f, metric_label(metric));
	fputc('\n', f);
	fputs("set offsets 0, 0, graph 0.08, graph 0.08\n", f);
	fputs("set bars 1.5\n", f);
	/* Beside the plot: a legend of ten layouts (Fig. 13 b) inside it would
	 * sit on the data. Fixed side margins, so that stacked panels line
	 * up whatever their legends hold. */
	fputs("set lmargin at screen 0.14\nset rmargin at screen 0.58\n"
	      "set key at screen 0.60, graph 1 left top vertical Left reverse width 1\n",
	      f);
	gp_series_styles(f, n);

	fputs("plot ", f);
	for (size_t i = first; i < end; i++) {
		const struct wb_store_compare_row *r = &t->rows[i];
		size_t k = i - first + 1, ls = (k - 1) % N_SERIES_STYLES + 1;
		bool any_pt = false, all_ci = true;
		char label[256];

		for (size_t j = 0; j < t->ncols; j++)
			if (has_point(&r->cells[j])) {
				any_pt = true;
				all_ci &= isfinite(r->cells[j].ci95);
			}
		all_ci &= any_pt;
		if (i > first)
			fputs(", \\\n     ", f);
		/* yerrorlines where every point has its interval; else the line
		 * with points and bars where there are some (one repetition, or a
		 * metric without an interval): a NaN would break the line. */
		if (all_ci)
			fprintf(f, "$p%zu_%zu using 1:2:3 with yerrorlines linestyle %zu title ",
			        panel, k, ls);
		else
			fprintf(f, "$p%zu_%zu using 1:2 with linespoints linestyle %zu title ",
			        panel, k, ls);
		series_label(r, by, label, sizeof(label));
		wb_gp_string(f, label);
		if (!all_ci && any_ci)
			fprintf(f,
			        ", \\\n     $p%zu_%zu using 1:2:3 with yerrorbars linestyle %zu "
			        "notitle",
			        panel, k, ls);
	}
	/* A point without a bar is explained where the reader looks. */
	if (any_missing_ci)
		fputs(", \\\n     keyentry with points pointtype -1 title "
		      "'no bar: 1 repetition'",
		      f);
	fputc('\n', f);
}

/* The whole figure: a panel per table, stacked, under one title. */
static void script_compare(FILE *f, const struct wb_plot_output *o,
                           const struct wb_compare_table *t, enum wb_store_group by,
                           enum wb_store_metric metric, const struct wb_store_run_filter *flt,
                           bool default_analysis, size_t npanels)
{
	char title[1024], only[512] = "", a[32];
	size_t len = 0;

	if (flt->amplitude_deg > 0)
		len += (size_t)snprintf(only + len, sizeof(only) - len, ", amplitude %s°",
		                        wb_plot_num(flt->amplitude_deg, a));
	if (flt->k > 0 && len < sizeof(only))
		snprintf(only + len, sizeof(only) - len, ", k = %s", wb_plot_num(flt->k, a));
	snprintf(title, sizeof(title), "%s by %s%s\nnewest run per frequency, %s analysis%s",
	         metric_title(metric), by == WB_STORE_BY_LAYOUT ? "wing layout" : "vein diameters",
	         only, default_analysis ? "default" : "the given filter's",
	         "; bars: 95 % CI (Student t)");
	if (npanels > 1) {
		fprintf(f, "set multiplot layout %zu,1 title ", npanels);
		wb_gp_string(f, o->title ? o->title : title);
		fputc('\n', f);
	}
	for (size_t first = 0, panel = 1; first < t->n; panel++) {
		size_t end = first + 1;
		char name[256], ptitle[1400];
		while (end < t->n && !wb_compare_table_starts(t, by, end))
			end++;
		panel_label(&t->rows[first], by, name, sizeof(name));
		if (npanels > 1)
			snprintf(ptitle, sizeof(ptitle), "%s", name);
		else if (o->title)
			snprintf(ptitle, sizeof(ptitle), "%s", o->title);
		else
			snprintf(ptitle, sizeof(ptitle), "%s\n%s", title, name);
		script_panel(f, t, first, end, by, metric, panel, ptitle);
		first = end;
	}
	if (npanels > 1)
		fputs("unset multiplot\n", f);
}

int wb_plot_compare(int argc, char **argv, const struct wb_globals *g)
{
	static const struct option options[] = {
		WB_COMPARE_OPTIONS,
		WB_PLOT_OPTIONS,
	};
	struct wb_plot_output o = { .width = WB_PLOT_WIDTH, .height = WB_PLOT_HEIGHT };
	struct wb_compare_query q = { 0 };
	struct wb_compare_table t = { 0 };
	size_t npoints = 0, npanels = 0;
	wb_store *s = NULL;
	struct wb_plot_script sc;
	wb_error e;
	int c, r, rc = WB_EXIT_BAD_INPUT;

	while ((c = getopt_long(argc, argv, ":ho:", options, NULL)) != -1) {
		switch (c) {
		case WB_PLOT_OPT_TITLE:
		case WB_PLOT_OPT_SIZE:
		case WB_PLOT_OPT_FORCE:
		case 'o':
			if (wb_plot_output_option(&o, c, optarg) < 0)
				goto out;
			break;
		case 'h':
			wb_plot_usage(stdout);
			rc = WB_EXIT_OK;
			goto out;
		default:
			r = wb_compare_option(&q, c, optarg, "plot compare", argv);
			if (r != WB_EXIT_OK) {
				rc = r;
				goto out;
			}
		}
	}
	if (wb_opt_no_args("plot compare", "plot", argc, argv) < 0 ||
	    wb_compare_query_check(&q, "plot compare") < 0 ||
	    wb_plot_output_check(&o, "plot compare") < 0)
		goto out;

	s = wb_cmd_open_store(g, WB_STORE_READONLY, &rc);
	if (!s)
		goto out;
	if (wb_compare_read(s, &q, &t, &e) < 0) {
		wb_error_prefix(&e, "plot compare");
		rc = wb_fail(&e);
		goto out;
	}
	for (size_t i = 0; i < t.n; i++) {
		npanels += wb_compare_table_starts(&t, q.by, i);
		for (size_t j = 0; j < t.ncols; j++)
			npoints += has_point(&t.rows[i].cells[j]);
	}
	if (npoints == 0) {
		wb_errorf("plot compare: nothing to draw: no done run%s in %s",
		          q.flt.layout || q.flt.inner_mm > 0 || q.flt.amplitude_deg > 0 ||
		                          q.flt.k > 0 || q.nfreqs
		                  ? " matches"
		                  : "",
		          wb_store_path(s));
		rc = WB_EXIT_BAD_INPUT;
		goto out;
	}
	/* Stacked panels: each as tall as a figure of its own would be, up to
	 * the largest picture, unless a size was asked for. */
	if (npanels > 1 && !o.size_given) {
		unsigned h = o.height * (unsigned)(npanels < 4 ? npanels : 4) * 3 / 4;
		o.height = h > 10000 ? 10000 : h;
	}

	rc = WB_EXIT_FAILURE;
	if (!wb_plot_script_begin(&sc))
		goto out;
	script_compare(sc.f, &o, &t, q.by, q.metric, &q.flt, !q.have_fo, npanels);
	{
		char title[256];
		snprintf(title, sizeof(title), "%s by %s", metric_title(q.metric),
		         q.by == WB_STORE_BY_LAYOUT ? "wing layout" : "vein diameters");
		rc = wb_plot_script_render(&o, &sc, title);
	}
out:
	wb_compare_table_clear(&t);
	wb_compare_query_clear(&q);
	wb_store_close(s);
	return rc;
}
