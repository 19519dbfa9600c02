/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * wingbench filter: every column of a CSV but t_s through a Chebyshev
 * type II low-pass, zero-phase (as SciPy's sosfiltfilt, odd extension)
 * unless --causal (as sosfilt from a zero state).
 *
 * The whole input is read and checked before anything is written: bad
 * input leaves stdout empty.
 */
#include <errno.h>
#include <getopt.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cheby2.h"
#include "commands.h"
#include "csv.h"
#include "number.h"
#include "sosfilt.h"

static void usage(FILE *f)
{
	fputs("Usage: wingbench filter --order N --atten DB --stopband HZ --rate HZ\n"
	      "                        [--causal] [FILE|-]\n"
	      "\n"
	      "Runs every column of a CSV with a header line (all but t_s, which\n"
	      "passes through) through a Chebyshev type II low-pass and writes the\n"
	      "result as CSV, same header and columns, to stdout. Reads stdin when\n"
	      "FILE is - or not given.\n"
	      "\n"
	      "  --order N        filter order, 1..16\n"
	      "  --atten DB       stop-band attenuation, dB above 0\n"
	      "  --stopband HZ    stop-band edge: where the attenuation first\n"
	      "                   reaches DB; 0 < HZ < rate / 2\n"
	      "  --rate HZ        the sample rate of the rows\n"
	      "  --causal         filter forwards only, from rest (the live view);\n"
	      "                   default: zero-phase, forwards and backwards\n"
	      "  -h, --help       this text\n",
	      f);
}

static void format_number(double x, char *buf)
{
	/* The input held only finite numbers and the filter is stable, so
	 * -EDOM cannot happen; write something the reader refuses if it
	 * does, rather than nothing. */
	if (wb_number_format(x, buf, WB_NUMBER_MAX) < 0)
		strcpy(buf, "nan");
}

static int write_csv(const wb_csv *t)
{
	const size_t ncols = wb_csv_columns(t), nrows = wb_csv_rows(t);
	const double **cols = malloc(ncols * sizeof(*cols));
	char num[WB_NUMBER_MAX];

	if (!cols) {
		wb_errorf("filter: %s", strerror(ENOMEM));
		return WB_EXIT_FAILURE;
	}
	for (size_t c = 0; c < ncols; c++) {
		cols[c] = wb_csv_column(t, c);
		fputs(wb_csv_column_name(t, c), stdout);
		fputc(c + 1 < ncols ? ',' : '\n', stdout);
	}
	for (size_t r = 0; r < nrows; r++) {
		for (size_t c = 0; c < ncols; c++) {
			format_number(cols[c][r], num);
			fputs(num, stdout);
			fputc(c + 1 < ncols ? ',' : '\n', stdout);
		}
	}
	free(cols);
	if (fflush(stdout) != 0 || ferror(stdout)) {
		wb_errorf("stdout: %s", strerror(errno));
		return WB_EXIT_FAILURE;
	}
	return WB_EXIT_OK;
}

int wb_cmd_filter(int argc, char **argv, const struct wb_globals *g)
{
	enum { OPT_ORDER = 0x100, OPT_ATTEN, OPT_STOPBAND, OPT_RATE, OPT_CAUSAL };
	static const struct option options[] = {
		{ "order", required_argument, NULL, OPT_ORDER },
		{ "atten", required_argument, NULL, OPT_ATTEN },
		{ "stopband", required_argument, NULL, OPT_STOPBAND },
		{ "rate", required_argument, NULL, OPT_RATE },
		{ "causal", no_argument, NULL, OPT_CAUSAL },
		{ "help", no_argument, NULL, 'h' },
		{ 0 },
	};
	unsigned order = 0;
	double atten_db = 0, stopband_hz = 0, rate_hz = 0;
	bool have_order = false, have_atten = false, have_stopband = false, have_rate = false,
	     causal = false;
	wb_cheby2 *design = NULL;
	wb_sosfilt *sos = NULL;
	wb_filtfilt *ff = NULL;
	wb_csv *t = NULL;
	double **x = NULL;
	int ret = WB_EXIT_FAILURE;
	int c;

	(void)g;
	opterr = 0;
	while ((c = getopt_long(argc, argv, ":h", options, NULL)) != -1) {
		switch (c) {
		case OPT_ORDER:
			if (wb_opt_unsigned("--order", optarg, &order) < 0)
				return WB_EXIT_BAD_INPUT;
			have_order = true;
			break;
		case OPT_ATTEN:
			if (wb_opt_double("--atten", optarg, &atten_db) < 0)
				return WB_EXIT_BAD_INPUT;
			have_atten = true;
			break;
		case OPT_STOPBAND:
			if (wb_opt_double("--stopband", optarg, &stopband_hz) < 0)
				return WB_EXIT_BAD_INPUT;
			have_stopband = true;
			break;
		case OPT_RATE:
			if (wb_opt_double("--rate", optarg, &rate_hz) < 0)
				return WB_EXIT_BAD_INPUT;
			have_rate = true;
			break;
		case OPT_CAUSAL:
			causal = true;
			break;
		case 'h':
			usage(stdout);
			return WB_EXIT_OK;
		default:
			return wb_opt_failed("filter", c, argv);
		}
	}

	static const char *const names[] = { "--order", "--atten", "--stopband", "--rate" };
	const bool have[] = { have_order, have_atten, have_stopband, have_rate };
	for (size_t i = 0; i < 4; i++) {
		if (!have[i]) {
			wb_errorf("filter: %s is required (see wingbench filter --help)", names[i]);
			return WB_EXIT_BAD_INPUT;
		}
	}
	if (argc - optind > 1) {
		wb_errorf("filter: %d input files given, one at most (see wingbench filter --help)",
		          argc - optind);
		return WB_EXIT_BAD_INPUT;
	}
	enum wb_cheby2_param bad;
	const char *why;
	if (wb_cheby2_check(order, atten_db, stopband_hz, rate_hz, &bad, &why) < 0) {
		/* The options in the order of enum wb_cheby2_param. */
		static const char *const option_of[] = { "", "--order", "--atten", "--stopband",
			                                 "--rate" };
		wb_errorf("%s: %s", option_of[bad], why);
		return WB_EXIT_BAD_INPUT;
	}

	/* Read and check everything first. */
	const char *path = optind < argc ? argv[optind] : "-";
	const bool is_stdin = strcmp(path, "-") == 0;
	const char *shown = is_stdin ? "stdin" : path;
	wb_error err;
	t = is_stdin ? wb_csv_read_fd(STDIN_FILENO, shown, &err) : wb_csv_read_file(path, &err);
	if (!t)
		return wb_fail(&err);

	const size_t ncols = wb_csv_columns(t), nrows = wb_csv_rows(t);
	const long t_col = wb_csv_find(t, "t_s");
	size_t nx = 0;
	x = malloc(ncols * sizeof(*x));
	if (!x)
		goto fail_errno;
	for (size_t i = 0; i < ncols; i++)
		if ((long)i != t_col)
			x[nx++] = wb_csv_column_mut(t, i);

	design = wb_cheby2_new(order, atten_db, stopband_hz, rate_hz);
	if (!design)
		goto fail_errno;
	if (causal) {
		sos = wb_sosfilt_new(design);
		if (!sos)
			goto fail_errno;
		for (size_t i = 0; i < nx; i++) {
			wb_sosfilt_reset(sos);
			wb_sosfilt_run(sos, x[i], x[i], nrows);
		}
	} else if (nx > 0) {
		ff = wb_filtfilt_new(design, nrows);
		if (!ff)
			goto fail_errno;
		/* Four columns a thread, on the processors there are. */
		long cpus = sysconf(_SC_NPROCESSORS_ONLN);
		wb_filtfilt_set_threads(ff, cpus < 1 ? 1
		                            : cpus > WB_FILTFILT_MAX_THREADS
		                                    ? WB_FILTFILT_MAX_THREADS
		                                    : (unsigned)cpus);
		int r = wb_filtfilt_run_multi(ff, (const double *const *)x, x, nx, nrows);
		if (r < 0) {
			errno = -r;
			goto fail_errno;
		}
	}

	ret = write_csv(t);
	goto out;

fail_errno:
	wb_errorf("filter: %s: %s", shown, strerror(errno));
	ret = WB_EXIT_FAILURE;
out:
	wb_filtfilt_free(ff);
	wb_sosfilt_free(sos);
	wb_cheby2_free(design);
	free(x);
	wb_csv_free(t);
	return ret;
}
