/* SPDX-License-Identifier: GPL-3.0-or-later */
/* wingbench plot run: a stored run's lift over its cycles (tools/cmd-plot.c). */
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "commands.h"
#include "gnuplot.h"
#include "params.h"
#include "pipeline.h"
#include "plot.h"
#include "store.h"
#include "storedrun.h"

/*
 * The script for the lift of one run: data block $lift with x, lift, lift
 * - sd, lift + sd (sd NaN when unknown: one repetition), then the plot.
 */
static void script_run(FILE *f, const struct wb_plot_output *o, const struct wb_store_run *run,
                       int64_t run_id, const struct wb_filter_settings *fs,
                       const struct wb_result *res, unsigned ncycles, bool phase,
                       char ret_title[1024])
{
	size_t m = res->samples_per_cycle;
	/* One cycle more than the ensemble has cannot be drawn; where there is
	 * a next cycle, its first point closes the last one shown. */
	size_t npts = ncycles * m + (ncycles < res->cycles ? 1 : 0);
	double period_ms = 1000.0 / res->freq_hz;
	double xmax = phase ? ncycles : ncycles * period_ms;
	bool band = res->lift_sd_n && res->reps > 1;

	fputs("$lift << EOD\n", f);
	for (size_t i = 0; i < npts; i++) {
		double x = phase ? (double)i / (double)m
		                 : (double)i * 1000.0 / res->ensemble_rate_hz;
		double y = res->lift_n[i];
		double sd = band ? res->lift_sd_n[i] : (double)NAN;
		wb_gp_number(f, x);
		fputc(' ', f);
		wb_gp_number(f, y);
		fputc(' ', f);
		wb_gp_number(f, y - sd);
		fputc(' ', f);
		wb_gp_number(f, y + sd);
		fputc('\n', f);
	}
	fputs("EOD\n", f);

	{
		char title[1024], filter[256], inner[32], outer[32], freq[32], ampl[32], k[32],
			atten[32], edge[32], mult[32];
		wb_plot_num(res->stopband_hz, edge);
		if (fs->cutoff_hz > 0)
			snprintf(filter, sizeof(filter), "%s Hz", edge);
		else
			snprintf(filter, sizeof(filter), "%s Hz (%s f)", edge,
			         wb_plot_num(fs->cutoff_mult, mult));
		snprintf(title, sizeof(title),
		         "%s, veins [%s, %s] mm, %s Hz, amplitude %s°, k = %s (run %lld)\n"
		         "Chebyshev II, order %u, %s dB from %s, zero-phase; %zu repetitions",
		         run->layout ? run->layout : "?", wb_plot_num_mm(run->inner_mm, inner),
		         wb_plot_num_mm(run->outer_mm, outer), wb_plot_num(run->freq_hz, freq),
		         wb_plot_num(run->amplitude_deg, ampl), wb_plot_num(run->k, k),
		         (long long)run_id, res->order, wb_plot_num(res->atten_db, atten), filter,
		         res->reps);
		/* With the sd panel the title is the figure's, above both. */
		if (band) {
			fputs("set multiplot title ", f);
			wb_gp_string(f, o->title ? o->title : title);
			fputc('\n', f);
		} else
			wb_gp_title(f, o, title);
		snprintf(ret_title, 1024, "%s", title);
	}

	fprintf(f, "set xrange [0:%.9g]\n", xmax);
	if (phase) {
		fputs("set xlabel 't / T'\n", f);
		if (ncycles == 1)
			fputs("set xtics 0.1\n", f);
		else if (ncycles <= 4)
			fputs("set xtics 0.5\n", f);
		else if (ncycles <= 10)
			fputs("set xtics 1\n", f);
	} else
		fputs("set xlabel 'Time (ms)'\n", f);
	fputs("set ylabel 'Lift (N)'\n", f);
	fputs("set offsets 0, 0, graph 0.06, graph 0.06\n", f);
	/* Cycle boundaries, where several cycles are drawn. */
	for (unsigned j = 1; j < ncycles && ncycles <= 40; j++)
		fprintf(f,
		        "set arrow from %.9g, graph 0 to %.9g, graph 1 nohead back"
		        " linewidth 1 linecolor rgb '#9a9a9a' dashtype 2\n",
		        phase ? (double)j : j * period_ms, phase ? (double)j : j * period_ms);
	/* Under the plot, two columns: a lift curve fills the plot's width and
	 * height, and one row would not fit. */
	if (band)
		fputs("set key at screen 0.535, 0.85 center center horizontal maxrows 1 Left reverse"
		      " noopaque nobox width 1 samplen 2.5\n",
		      f);
	else
		fputs("set key below center horizontal Left reverse maxcols 2 noopaque nobox width 2"
		      " samplen 2.5\n",
		      f);
	fputs("set style line 1 linetype 1 linewidth 2 linecolor rgb '#000000'\n"
	      "set style line 2 linetype 1 linewidth 2 linecolor rgb '#4d4d4d' dashtype (9, 6)\n"
	      "set style fill solid 1.0 noborder\n",
	      f);
	fprintf(f, "mean_lift = %.9g\n", res->mean_lift_n);
	/* The sd is a few thousandths of the lift's swing: a band around the
	 * curve would hide under its line. It gets a panel of its own below
	 * the lift, on its own scale, over the same time axis. */
	if (band) {
		fputs("set lmargin at screen 0.12\nset rmargin at screen 0.97\n"
		      "set tmargin at screen 0.81\nset bmargin at screen 0.35\n"
		      "set format x ''\nunset xlabel\n",
		      f);
	}
	fputs("plot ", f);
	if (band)
		fputs("$lift using 1:3:4 with filledcurves linecolor rgb '#bdbdbd' "
		      "title '±1 sd (below: its width)', \\\n     ",
		      f);
	fputs("$lift using 1:2 with lines linestyle 1 title 'Ensemble average', \\\n"
	      "     mean_lift with lines linestyle 2 title ",
	      f);
	{
		char label[128];
		if (isfinite(res->ci95_n))
			snprintf(label, sizeof(label), "Mean %.4g ± %.2g N (95 %%)",
			         res->mean_lift_n, res->ci95_n);
		else
			snprintf(label, sizeof(label), "Mean %.4g N", res->mean_lift_n);
		wb_gp_string(f, label);
	}
	fputc('\n', f);
	if (band) {
		char label[128];
		snprintf(label, sizeof(label), "sd (N)");
		fputs("unset title\nunset arrow\n"
		      "set tmargin at screen 0.31\nset bmargin at screen 0.15\nset format x '%g'\n",
		      f);
		fputs(phase ? "set xlabel 't / T'\n" : "set xlabel 'Time (ms)'\n", f);
		/* Three or four ticks: 1, 2 or 5 times a power of ten. */
		double sd_max = 0, step;
		for (size_t i = 0; i < npts; i++)
			if (isfinite(res->lift_sd_n[i]) && res->lift_sd_n[i] > sd_max)
				sd_max = res->lift_sd_n[i];
		step = sd_max > 0 ? pow(10, floor(log10(sd_max / 3))) : 1;
		step *= sd_max / step / 3 > 5 ? 5 : sd_max / step / 3 > 2 ? 2 : 1;
		fputs("set ylabel ", f);
		wb_gp_string(f, label);
		fputs("\nset yrange [0:*]\nset offsets 0, 0, graph 0.1, 0\nunset mytics\n", f);
		fprintf(f, "set ytics %.3g\n", step);
		fputs("plot $lift using 1:($4 - $2) with filledcurves y1=0 linecolor rgb '#8c8c8c' "
		      "notitle\nunset multiplot\n",
		      f);
	}
}

int wb_plot_run(int argc, char **argv, const struct wb_globals *g)
{
	enum { OPT_CYCLES = 256, OPT_PHASE, OPT_ORDER, OPT_ATTEN, OPT_MULT, OPT_HZ, OPT_TRUNC };
	static const struct option options[] = {
		{ "cycles", required_argument, NULL, OPT_CYCLES },
		{ "phase", no_argument, NULL, OPT_PHASE },
		{ "order", required_argument, NULL, OPT_ORDER },
		{ "atten", required_argument, NULL, OPT_ATTEN },
		{ "cutoff-mult", required_argument, NULL, OPT_MULT },
		{ "cutoff-hz", required_argument, NULL, OPT_HZ },
		{ "allow-truncated", no_argument, NULL, OPT_TRUNC },
		WB_PLOT_OPTIONS,
	};
	struct wb_plot_output o = { .width = WB_PLOT_WIDTH, .height = WB_PLOT_HEIGHT };
	static const char *const names[] = { "--order", "--atten", "--cutoff-mult", "--cutoff-hz" };
	struct wb_filter_override fo = { 0 };
	unsigned ncycles = 1;
	bool phase = false, truncated = false;
	int64_t run_id;
	wb_store *s = NULL;
	wb_stored_run *sr = NULL;
	wb_pipeline *p;
	struct wb_filter_settings fs = { 0 };
	struct wb_result res;
	struct wb_plot_script sc;
	wb_error e;
	int c, rc = WB_EXIT_BAD_INPUT;

	while ((c = getopt_long(argc, argv, ":ho:", options, NULL)) != -1) {
		switch (c) {
		case OPT_CYCLES:
			if (wb_opt_unsigned("--cycles", optarg, &ncycles) < 0)
				return WB_EXIT_BAD_INPUT;
			if (ncycles == 0) {
				wb_errorf("--cycles: expected 1 or more, got \"%s\"", optarg);
				return WB_EXIT_BAD_INPUT;
			}
			break;
		case OPT_PHASE:
			phase = true;
			break;
		case OPT_TRUNC:
			truncated = true;
			break;
		case OPT_ORDER:
		case OPT_ATTEN:
		case OPT_MULT:
		case OPT_HZ:
			if (wb_opt_filter(&fo, names[c - OPT_ORDER], optarg) < 0)
				return WB_EXIT_BAD_INPUT;
			break;
		case WB_PLOT_OPT_TITLE:
		case WB_PLOT_OPT_SIZE:
		case WB_PLOT_OPT_FORCE:
		case 'o':
			if (wb_plot_output_option(&o, c, optarg) < 0)
				return WB_EXIT_BAD_INPUT;
			break;
		case 'h':
			wb_plot_usage(stdout);
			return WB_EXIT_OK;
		default:
			return wb_opt_failed("plot run", c, argv);
		}
	}
	if (argc - optind != 1) {
		wb_errorf("plot run: %s (see wingbench plot --help)",
		          argc - optind < 1 ? "missing RUN, the run's id" : "one RUN only");
		return WB_EXIT_BAD_INPUT;
	}
	if (wb_opt_run_id("plot run: RUN", argv[optind], &run_id) < 0)
		return WB_EXIT_BAD_INPUT;
	if (wb_plot_output_check(&o, "plot run") < 0)
		return WB_EXIT_BAD_INPUT;
	/* Checked before the database is opened; laid over the run's defaults
	 * once it is loaded. */
	if (wb_filter_override_check(&fo, &e) < 0)
		return wb_fail(&e);

	s = wb_cmd_open_store(g, WB_STORE_READONLY, &rc);
	if (!s)
		return rc;
	sr = wb_stored_run_load(s, run_id, truncated ? WB_REPFILE_ALLOW_TRUNCATED : 0, &e);
	if (!sr) {
		wb_error_prefix(&e, "plot run");
		rc = wb_fail(&e);
		goto out;
	}
	p = wb_stored_run_pipeline(sr);
	wb_pipeline_default_filter(p, &fs);
	if (wb_filter_override_apply(&fo, &fs, &fs, &e) < 0 ||
	    wb_pipeline_run(p, &fs, &res, &e) < 0) {
		rc = wb_fail(&e);
		goto out;
	}
	if (ncycles > res.cycles) {
		wb_errorf("plot run: --cycles %u: run %lld has %zu whole cycles (the fewest of any "
		          "repetition)",
		          ncycles, (long long)run_id, res.cycles);
		rc = WB_EXIT_BAD_INPUT;
		goto out;
	}

	rc = WB_EXIT_FAILURE;
	if (!wb_plot_script_begin(&sc))
		goto out;
	{
		char title[1024];
		script_run(sc.f, &o, wb_stored_run_info(sr), run_id, &fs, &res, ncycles, phase,
		           title);
		rc = wb_plot_script_render(&o, &sc, title);
	}
out:
	wb_stored_run_free(sr);
	wb_store_close(s);
	return rc;
}
