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
#include "gnuplot.h"
#include "plot.h"
#include "store.h"

#define MAX_FREQS 256

struct point {
	double freq_hz, value, ci95;
};

struct series {
	char *label;
	size_t n;
	struct point *pts;
};

struct collect {
	enum wb_store_group by;
	struct series *v;
	size_t n;
};

static int collect_row(const struct wb_store_compare_row *row, void *userdata)
{
	struct collect *c = userdata;
	struct series *v = realloc(c->v, (c->n + 1) * sizeof(*v)), *sr;
	char label[256], a[32], b[32];

	if (!v)
		return -ENOMEM;
	c->v = v;
	sr = &v[c->n];
	*sr = (struct series){ 0 };
	if (c->by == WB_STORE_BY_LAYOUT)
		snprintf(label, sizeof(label), "%s", row->layout ? row->layout : "?");
	else
		snprintf(label, sizeof(label), "[%s, %s] mm", wb_plot_num_mm(row->inner_mm, a),
		         wb_plot_num_mm(row->outer_mm, b));
	sr->label = strdup(label);
	sr->pts = calloc(row->ncols ? row->ncols : 1, sizeof(*sr->pts));
	if (!sr->label || !sr->pts) {
		free(sr->label);
		free(sr->pts);
		return -ENOMEM;
	}
	c->n++;
	for (size_t i = 0; i < row->ncols; i++) {
		const struct wb_store_compare_cell *cell = &row->cells[i];
		if (cell->run_id <= 0 || !isfinite(cell->value))
			continue;
		sr->pts[sr->n++] = (struct point){ row->freqs_hz[i], cell->value, cell->ci95 };
	}
	return 0;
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

static void script_compare(FILE *f, const struct wb_plot_output *o, const struct collect *c,
                           enum wb_store_metric metric, const struct wb_store_run_filter *flt)
{
	double ticks[MAX_FREQS], gap = HUGE_VAL, dodge = 0;
	size_t nticks = 0;
	bool any_ci = false;
	char a[32], b[32];

	/* The columns that have a point, in order. */
	for (size_t i = 0; i < c->n; i++)
		for (size_t j = 0; j < c->v[i].n; j++) {
			const struct point *p = &c->v[i].pts[j];
			bool seen = false;
			any_ci |= isfinite(p->ci95);
			for (size_t k = 0; k < nticks; k++)
				seen |= fabs(ticks[k] - p->freq_hz) <=
				        WB_STORE_REL_TOL * p->freq_hz;
			if (!seen && nticks < MAX_FREQS)
				ticks[nticks++] = p->freq_hz;
		}
	qsort(ticks, nticks, sizeof(ticks[0]), cmp_double);
	for (size_t k = 1; k < nticks; k++)
		gap = fmin(gap, ticks[k] - ticks[k - 1]);
	double lo = ticks[0], hi = ticks[nticks - 1];
	double span = hi - lo;
	if (!(span > 0))
		span = hi > 4 ? 0.5 * hi : 2;
	if (!isfinite(gap))
		gap = span;
	/* Groups measured at the same frequencies would hide each other's
	 * bars: each line is moved sideways a little, at most 4 % of the
	 * spacing of the frequencies, the whole spread within 16 % of it. */
	if (c->n > 1)
		dodge = fmin(0.04 * gap, 0.16 * gap / (double)(c->n - 1));

	for (size_t i = 0; i < c->n; i++) {
		const struct series *sr = &c->v[i];
		double dx = ((double)i - 0.5 * (double)(c->n - 1)) * dodge;
		fprintf(f, "$s%zu << EOD\n", i + 1);
		for (size_t j = 0; j < sr->n; j++) {
			const struct point *p = &sr->pts[j];
			wb_gp_number(f, p->freq_hz + dx);
			fputc(' ', f);
			wb_gp_number(f, p->value);
			fputc(' ', f);
			wb_gp_number(f, p->ci95);
			fputc('\n', f);
		}
		fputs("EOD\n", f);
	}

	{
		char title[1024], only[512] = "";
		size_t len = 0;
		if (flt->layout)
			len += (size_t)snprintf(only + len, sizeof(only) - len, ", %s",
			                        flt->layout);
		if (flt->inner_mm > 0 && len < sizeof(only))
			len += (size_t)snprintf(only + len, sizeof(only) - len,
			                        ", veins [%s, %s] mm",
			                        wb_plot_num_mm(flt->inner_mm, a),
			                        wb_plot_num_mm(flt->outer_mm, b));
		if (flt->amplitude_deg > 0 && len < sizeof(only))
			len += (size_t)snprintf(only + len, sizeof(only) - len, ", amplitude %s°",
			                        wb_plot_num(flt->amplitude_deg, a));
		if (flt->k > 0 && len < sizeof(only))
			snprintf(only + len, sizeof(only) - len, ", k = %s",
			         wb_plot_num(flt->k, a));
		snprintf(title, sizeof(title), "%s by %s%s\n%s", metric_title(metric),
		         c->by == WB_STORE_BY_LAYOUT ? "wing layout" : "vein diameters", only,
		         any_ci ? "newest run per frequency, default analysis; bars: 95 % CI (Student t)"
		                : "newest run per frequency, default analysis");
		wb_gp_title(f, o, title);
	}

	/* The measured frequencies as the ticks, as the paper has them, when
	 * they are few; a margin so that the end points and their bars are not
	 * on the axes. */
	fprintf(f, "set xrange [%.9g:%.9g]\n", lo - 0.08 * span, hi + 0.08 * span);
	if (nticks <= 12) {
		fputs("set xtics (", f);
		for (size_t i = 0; i < nticks; i++)
			fprintf(f, "%s%.6g", i ? ", " : "", ticks[i]);
		fputs(")\nunset mxtics\n", f);
	}
	fputs("set xlabel 'Flapping frequency (Hz)'\n", f);
	fputs("set ylabel ", f);
	wb_gp_string(f, metric_label(metric));
	fputc('\n', f);
	fputs("set offsets 0, 0, graph 0.08, graph 0.08\n", f);
	fputs("set bars 1.5\n", f);
	/* Beside the plot: a legend of ten layouts (Fig. 13 b) inside it would
	 * sit on the data. */
	fputs("set key outside right top vertical Left reverse width 1\n", f);
	gp_series_styles(f, c->n);

	fputs("plot ", f);
	for (size_t i = 0; i < c->n; i++) {
		const struct series *sr = &c->v[i];
		bool all_ci = sr->n > 0;
		size_t ls = i % N_SERIES_STYLES + 1;

		for (size_t j = 0; j < sr->n; j++)
			all_ci &= isfinite(sr->pts[j].ci95);
		if (i)
			fputs(", \\\n     ", f);
		/* yerrorlines where every point has its interval; else the line
		 * with points and bars where there are some (one repetition, or a
		 * metric without an interval): a NaN would break the line. */
		if (all_ci)
			fprintf(f, "$s%zu using 1:2:3 with yerrorlines linestyle %zu title ", i + 1,
			        ls);
		else
			fprintf(f, "$s%zu using 1:2 with linespoints linestyle %zu title ", i + 1,
			        ls);
		wb_gp_string(f, sr->label);
		if (!all_ci && any_ci)
			fprintf(f,
			        ", \\\n     $s%zu using 1:2:3 with yerrorbars linestyle %zu notitle",
			        i + 1, ls);
	}
	fputc('\n', f);
}

int wb_plot_compare(int argc, char **argv, const struct wb_globals *g)
{
	enum { OPT_BY = 256, OPT_METRIC, OPT_FREQ, OPT_WING, OPT_VEINS, OPT_AMPLITUDE, OPT_K };
	static const struct option options[] = {
		{ "by", required_argument, NULL, OPT_BY },
		{ "metric", required_argument, NULL, OPT_METRIC },
		{ "freq", required_argument, NULL, OPT_FREQ },
		{ "wing", required_argument, NULL, OPT_WING },
		{ "veins", required_argument, NULL, OPT_VEINS },
		{ "amplitude", required_argument, NULL, OPT_AMPLITUDE },
		{ "k", required_argument, NULL, OPT_K },
		WB_PLOT_OPTIONS,
	};
	struct wb_plot_output o = { .width = WB_PLOT_WIDTH, .height = WB_PLOT_HEIGHT };
	struct wb_store_run_filter flt = { 0 };
	struct collect col = { 0 };
	enum wb_store_metric metric = WB_STORE_METRIC_MEAN_LIFT_N;
	bool have_by = false;
	double *freqs = NULL;
	size_t nfreqs = 0, npoints = 0;
	wb_store *s = NULL;
	struct wb_plot_script sc;
	wb_error e;
	int by, m, c, r, rc = WB_EXIT_BAD_INPUT;

	while ((c = getopt_long(argc, argv, ":ho:", options, NULL)) != -1) {
		switch (c) {
		case OPT_BY:
			if (wb_opt_by(optarg, &by) < 0)
				goto out;
			col.by = (enum wb_store_group)by;
			have_by = true;
			break;
		case OPT_METRIC:
			if (wb_opt_metric(optarg, &m) < 0)
				goto out;
			metric = (enum wb_store_metric)m;
			break;
		case OPT_FREQ:
			if (wb_opt_freqs(optarg, &freqs, &nfreqs) < 0)
				goto out;
			break;
		case OPT_WING:
			if (wb_store_layout_parse(optarg, NULL, NULL) < 0) {
				wb_errorf("--wing: expected a layout name such as Wing8235 or Wing00, "
				          "got \"%s\"",
				          optarg);
				goto out;
			}
			flt.layout = optarg;
			break;
		case OPT_VEINS:
			if (wb_opt_veins("--veins", optarg, &flt.inner_mm, &flt.outer_mm) < 0)
				goto out;
			break;
		case OPT_AMPLITUDE:
			if (wb_opt_double("--amplitude", optarg, &flt.amplitude_deg) < 0)
				goto out;
			if (!(flt.amplitude_deg > 0 && flt.amplitude_deg < 180)) {
				wb_errorf("--amplitude: expected 0 < DEG < 180, got \"%s\"",
				          optarg);
				goto out;
			}
			break;
		case OPT_K:
			if (wb_opt_double("--k", optarg, &flt.k) < 0)
				goto out;
			if (!(flt.k >= 1)) {
				wb_errorf("--k: expected 1 or more, got \"%s\"", optarg);
				goto out;
			}
			break;
		case WB_PLOT_OPT_TITLE:
		case WB_PLOT_OPT_SIZE:
		case 'o':
			if (wb_plot_output_option(&o, c, optarg) < 0)
				goto out;
			break;
		case 'h':
			wb_plot_usage(stdout);
			rc = WB_EXIT_OK;
			goto out;
		default:
			rc = wb_opt_failed("plot compare", c, argv);
			goto out;
		}
	}
	if (wb_opt_no_args("plot compare", "plot", argc, argv) < 0)
		goto out;
	if (!have_by) {
		wb_errorf("plot compare: --by layout or --by veins is required");
		goto out;
	}
	if (wb_plot_output_check(&o, "plot compare") < 0)
		goto out;

	s = wb_cmd_open_store(g, WB_STORE_READONLY, &rc);
	if (!s)
		goto out;
	r = wb_store_compare(s, col.by, metric, &flt, nfreqs ? freqs : NULL, nfreqs, collect_row,
	                     &col, &e);
	if (r == -ENOMEM)
		wb_error_errno(&e, ENOMEM, NULL);
	if (r < 0) {
		wb_error_prefix(&e, "plot compare");
		rc = wb_fail(&e);
		goto out;
	}
	for (size_t i = 0; i < col.n; i++)
		npoints += col.v[i].n;
	if (npoints == 0) {
		wb_errorf("plot compare: nothing to draw: no done run with a default analysis%s in %s",
		          flt.layout || flt.inner_mm > 0 || flt.amplitude_deg > 0 || flt.k > 0 ||
		                          nfreqs
		                  ? " matches"
		                  : "",
		          wb_store_path(s));
		rc = WB_EXIT_BAD_INPUT;
		goto out;
	}

	rc = WB_EXIT_FAILURE;
	if (!wb_plot_script_begin(&sc))
		goto out;
	script_compare(sc.f, &o, &col, metric, &flt);
	rc = wb_plot_script_render(&o, &sc);
out:
	for (size_t i = 0; i < col.n; i++) {
		free(col.v[i].label);
		free(col.v[i].pts);
	}
	free(col.v);
	free(freqs);
	wb_store_close(s);
	return rc;
}
