/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * wingbench filter: every column of a CSV but t_s through a Chebyshev
 * type II low-pass, zero-phase (as SciPy's sosfiltfilt, odd extension)
 * unless --causal (as sosfilt from a zero state). The sample rate is
 * --rate or t_s's; where both are there they must agree.
 *
 * The whole input is read and checked before anything is written: bad
 * input leaves stdout empty.
 */
#include <errno.h>
#include <float.h>
#include <getopt.h>
#include <math.h>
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
	fputs("Usage: wingbench filter --order N --atten DB --stopband HZ [--rate HZ]\n"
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
	      "  --rate HZ        the sample rate of the rows; by default the one\n"
	      "                   t_s steps at, and refused when it is not that one\n"
	      "                   (needed when there is no t_s column)\n"
	      "  --causal         filter forwards only, from rest (the live view);\n"
	      "                   default: zero-phase, forwards and backwards, which\n"
	      "                   needs more rows than its padding (as SciPy's\n"
	      "                   sosfiltfilt)\n"
	      "  -h, --help       this text\n",
	      f);
}

/* The processors there are, as many threads as the filter and the writer
 * can use. */
static unsigned threads_to_use(void)
{
	long cpus = sysconf(_SC_NPROCESSORS_ONLN);
	return cpus < 1                         ? 1
	       : cpus > WB_FILTFILT_MAX_THREADS ? WB_FILTFILT_MAX_THREADS
	                                        : (unsigned)cpus;
}

/*
 * The sample rate: --rate (rate_hz, when have_rate) or the t_s column's
 * steps, which --rate must agree with. WB_EXIT_OK with *rate_hz set, or
 * the exit status after the message.
 */
static int sample_rate(const wb_csv *t, const char *shown, bool have_rate, double *rate_hz,
                       bool *ret_from_t_s)
{
	const long t_col = wb_csv_find(t, "t_s");
	double t_rate_hz;
	wb_error err;

	*ret_from_t_s = false;
	if (t_col < 0) {
		if (have_rate)
			return WB_EXIT_OK;
		wb_errorf("filter: %s has no t_s column to take the rate from: --rate is needed "
		          "(see wingbench filter --help)",
		          shown);
		return WB_EXIT_BAD_INPUT;
	}
	if (wb_csv_rows(t) < 2) {
		if (have_rate)
			return WB_EXIT_OK;
		wb_errorf("filter: %s: one row: t_s gives no rate, --rate is needed", shown);
		return WB_EXIT_BAD_INPUT;
	}
	if (wb_csv_time_rate(t, (size_t)t_col, shown, &t_rate_hz, &err) < 0)
		return wb_fail(&err);
	if (!have_rate) {
		*rate_hz = t_rate_hz;
		*ret_from_t_s = true;
	} else if (fabs(t_rate_hz - *rate_hz) > WB_CSV_RATE_TOLERANCE * *rate_hz) {
		wb_errorf("filter: %s: --rate %.10g Hz disagrees with t_s, which steps at %.10g Hz",
		          shown, *rate_hz, t_rate_hz);
		return WB_EXIT_BAD_INPUT;
	}
	return WB_EXIT_OK;
}

/*
 * The design's parameters, the option at fault named; rate_from_t_s says
 * where the rate came from when the edge is judged against it.
 * WB_EXIT_OK, or WB_EXIT_BAD_INPUT after the message.
 */
static int check_design(unsigned order, double atten_db, double stopband_hz, double rate_hz,
                        bool rate_from_t_s)
{
	/* The options in the order of enum wb_cheby2_param. */
	static const char *const option_of[] = { "", "--order", "--atten", "--stopband", "--rate" };
	enum wb_cheby2_param bad;
	const char *why;

	if (wb_cheby2_check(order, atten_db, stopband_hz, rate_hz, &bad, &why) == 0)
		return WB_EXIT_OK;
	if (rate_from_t_s)
		wb_errorf("%s: %s (%.10g Hz, from t_s)", option_of[bad], why, rate_hz);
	else
		wb_errorf("%s: %s", option_of[bad], why);
	return WB_EXIT_BAD_INPUT;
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

	static const char *const names[] = { "--order", "--atten", "--stopband" };
	const bool have[] = { have_order, have_atten, have_stopband };
	for (size_t i = 0; i < 3; i++) {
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
	/* The options before the file; without --rate, the edge is judged
	 * against t_s's rate once the file is read. */
	ret = check_design(order, atten_db, stopband_hz, have_rate ? rate_hz : DBL_MAX, false);
	if (ret != WB_EXIT_OK)
		return ret;

	/* Read and check everything first. */
	const char *path = optind < argc ? argv[optind] : "-";
	const bool is_stdin = strcmp(path, "-") == 0;
	const char *shown = is_stdin ? "stdin" : path;
	wb_error err;
	t = is_stdin ? wb_csv_read_fd(STDIN_FILENO, shown, &err) : wb_csv_read_file(path, &err);
	if (!t)
		return wb_fail(&err);

	bool rate_from_t_s;
	ret = sample_rate(t, shown, have_rate, &rate_hz, &rate_from_t_s);
	if (ret == WB_EXIT_OK)
		ret = check_design(order, atten_db, stopband_hz, rate_hz, rate_from_t_s);
	if (ret != WB_EXIT_OK)
		goto out;

	const size_t ncols = wb_csv_columns(t), nrows = wb_csv_rows(t);
	const long t_col = wb_csv_find(t, "t_s");
	const unsigned threads = threads_to_use();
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
	} else {
		ff = wb_filtfilt_new(design, nrows);
		if (!ff)
			goto fail_errno;
		/* SciPy's sosfiltfilt refuses these; the odd extension would
		 * reach past the signal. */
		const size_t pad = wb_filtfilt_padlen(ff);
		if (nrows <= pad) {
			wb_errorf("filter: %s: %zu %s: the signal must be longer than the padding of "
			          "%zu samples of a zero-phase filter of order %u, as SciPy's "
			          "sosfiltfilt requires (--causal has none)",
			          shown, nrows, nrows == 1 ? "row" : "rows", pad, order);
			ret = WB_EXIT_BAD_INPUT;
			goto out;
		}
		/* Four columns a thread, on the processors there are. */
		wb_filtfilt_set_threads(ff, threads);
		int r = nx > 0 ? wb_filtfilt_run_multi(ff, (const double *const *)x, x, nx, nrows)
		               : 0;
		if (r < 0) {
			errno = -r;
			goto fail_errno;
		}
	}

	/* A design at the edge of double precision (an edge a billionth of
	 * the rate, 1000 dB) can blow up: refuse it rather than write what
	 * does not read back. */
	for (size_t i = 0; i < ncols; i++) {
		const double *y = wb_csv_column(t, i);
		for (size_t k = 0; (long)i != t_col && k < nrows; k++) {
			if (isfinite(y[k]))
				continue;
			wb_errorf("filter: %s:%zu: column %zu (%s): order %u, %g dB from %g Hz at %g Hz "
			          "gives a number that is not finite (a design beyond double "
			          "precision)",
			          shown, k + 2, i + 1, wb_csv_column_name(t, i), order, atten_db,
			          stopband_hz, rate_hz);
			ret = WB_EXIT_BAD_INPUT;
			goto out;
		}
	}

	/* Nothing was written to stdout before; the table goes out through
	 * the descriptor, in blocks formatted on every processor. */
	int r = fflush(stdout) == 0 ? wb_csv_write(t, STDOUT_FILENO, threads) : -errno;
	if (r < 0) {
		wb_errorf("stdout: %s", strerror(-r));
		ret = WB_EXIT_FAILURE;
	} else {
		ret = WB_EXIT_OK;
	}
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
