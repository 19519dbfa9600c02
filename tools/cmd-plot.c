/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * wingbench plot: the pictures a lab puts in a paper, PNG or SVG, drawn by
 * gnuplot (tools/gnuplot.c).
 *
 *   plot run RUN      the filtered ensemble-averaged lift of a stored run over
 *                     one cycle or several, with a +-1 sd band across the
 *                     repetitions and the mean lift (the paper's Figs. 9, 11;
 *                     tools/plot-run.c)
 *   plot compare      a metric against flapping frequency, one line per wing
 *                     layout or vein pair, 95 % CI bars (Figs. 10, 12-14;
 *                     tools/plot-compare.c)
 *
 * Everything is computed and checked before gnuplot starts: a bad option or
 * an unknown run leaves no file.
 */
#include <stdio.h>
#include <string.h>

#include "commands.h"
#include "comparison.h"
#include "plot.h"

void wb_plot_usage(FILE *f)
{
	fputs("Usage: wingbench [--db PATH] plot run RUN [--cycles N] [--phase]\n"
	      "                 [--order N] [--atten DB] [--cutoff-mult M | --cutoff-hz HZ]\n"
	      "                 [--allow-truncated] [--title TEXT] [--size WxH] [--force] -o FILE\n"
	      "       wingbench [--db PATH] plot compare --by layout|veins [--veins IN,OUT |\n"
	      "                 --wing NAME] [--metric NAME] [--freq HZ[,HZ...]] [--amplitude DEG]\n"
	      "                 [--k K] [--order N] [--atten DB] [--cutoff-mult M | --cutoff-hz HZ]\n"
	      "                 [--title TEXT] [--size WxH] [--force] -o FILE\n"
	      "\n"
	      "Draws a figure from the results database with gnuplot, as PNG or SVG\n"
	      "(by the extension of FILE: .png or .svg), and prints the path it wrote.\n"
	      "\n"
	      "plot run: the run's filtered ensemble-averaged lift against time over the\n"
	      "first N cycles (default 1), a band of +-1 standard deviation across the\n"
	      "repetitions (and that sd in a panel of its own below), and the mean lift as\n"
	      "a horizontal line. The filter options analyse the run again with other\n"
	      "settings (default: the rig's).\n"
	      "  --cycles N        how many cycles, 1 to the run's whole cycles\n"
	      "  --phase           phase t/T on the horizontal axis instead of ms\n"
	      "  --order N, --atten DB, --cutoff-mult M, --cutoff-hz HZ\n"
	      "                    the Chebyshev II filter, as in wingbench analyse\n"
	      "  --allow-truncated use a trace cut short while recording (refused otherwise)\n"
	      "\n"
	      "plot compare: a metric against flapping frequency, as wingbench compare has\n"
	      "it, a line per row and a panel per table (per vein pair by layout, per\n"
	      "layout by veins); error bars are the 95 % confidence interval where the\n"
	      "database has one.\n" WB_COMPARE_HELP "\n"
	      "Both:\n"
	      "  -o, --output FILE the picture: FILE.png or FILE.svg\n"
	      "  --title TEXT      the title instead of the one made from the run (\"\": none)\n"
	      "  --size WxH        size in pixels (default 1200x760, taller for stacked panels)\n"
	      "  --force           replace FILE if it exists (refused otherwise)\n"
	      "  -h, --help        this text\n"
	      "\n"
	      "Needs gnuplot in PATH (Debian: gnuplot-nox).\n",
	      f);
}

int wb_cmd_plot(int argc, char **argv, const struct wb_globals *g)
{
	if (argc < 2) {
		wb_errorf("plot: expected run or compare (see wingbench plot --help)");
		return WB_EXIT_BAD_INPUT;
	}
	if (strcmp(argv[1], "--help") == 0 || strcmp(argv[1], "-h") == 0) {
		wb_plot_usage(stdout);
		return WB_EXIT_OK;
	}
	/* The subcommand's options are its own: getopt starts after it. */
	if (strcmp(argv[1], "run") == 0)
		return wb_plot_run(argc - 1, argv + 1, g);
	if (strcmp(argv[1], "compare") == 0)
		return wb_plot_compare(argc - 1, argv + 1, g);
	wb_errorf("plot: %s: expected run or compare (see wingbench plot --help)", argv[1]);
	return WB_EXIT_BAD_INPUT;
}
