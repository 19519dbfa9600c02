/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * wingbench analyse: the analysis of one run's CSV repetitions, without a
 * database (DESIGN.md "The analysis, defined").
 */
#include <errno.h>
#include <getopt.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "analysis.h"
#include "atical.h"
#include "commands.h"
#include "repfile.h"
#include "rig.h"

static void usage(FILE *f)
{
	fputs("usage: wingbench analyse --rig FILE --freq HZ [--order N] [--atten DB]\n"
	      "                         [--cutoff-mult M | --cutoff-hz HZ] [--json]\n"
	      "                         [--trace-out FILE] [--allow-truncated] REP...\n"
	      "\n"
	      "Analyses one run's repetitions, CSV files (t_s,sg0..sg5,v_motor,v_shunt,trigger)\n"
	      "or the daemon's trace files:\n"
	      "tare, calibration, lift and power, crank cycles, phase-normalisation,\n"
	      "ensemble average, zero-phase Chebyshev II over the cycle-locked ensemble.\n"
	      "\n"
	      "  --rig FILE         rig configuration (rate, channels, calibration, run, filter)\n"
	      "  --freq HZ          nominal flapping frequency\n"
	      "  --order N          filter order 1..16 (default: the rig file's, 4)\n"
	      "  --atten DB         stop-band attenuation (default: the rig file's, 40)\n"
	      "  --cutoff-mult M    stop-band edge as M times the flapping frequency (default 8)\n"
	      "  --cutoff-hz HZ     stop-band edge in Hz instead\n"
	      "  --json             one JSON document with the results on standard output\n"
	      "  --trace-out FILE   write the filtered ensemble-averaged lift, one value a line\n"
	      "                     under the header lift_n\n"
	      "  --allow-truncated  analyse a trace cut short while recording up to its last\n"
	      "                     whole block instead of refusing it\n"
	      "\n"
	      "Files recorded at another rate than the rig's are converted with libsoxr.\n",
	      f);
}

/* Files read and parsed ahead of the analysis, which takes them in order. */
#define LOAD_THREADS 2

struct add_ctx {
	wb_analysis *a;
	const wb_atical *cal;
	const wb_rig *rig;
	size_t *saturated;
	double *file_rate;
	const char *const *paths;
	int rc;
};

/* Steps 1-5 for one repetition, and its saturated samples. */
static int add_rep(size_t i, struct wb_repfile *t, void *user)
{
	struct add_ctx *c = user;
	wb_atical_saturation sat;
	struct wb_rep rep;
	int r;

	rep = wb_repfile_rep(t);
	r = wb_analysis_add(c->a, &rep);
	if (r == 0)
		r = wb_atical_saturation_count(c->cal, rep.gauge, rep.n,
		                               wb_analysis_rep(c->a, i)->bias_v, -c->rig->daq.range_v,
		                               c->rig->daq.range_v, &sat);
	c->file_rate[i] = t->file_rate_hz;
	wb_repfile_clear(t);
	if (r < 0) {
		wb_error("%s: %s", c->paths[i], r == -EINVAL ? wb_analysis_error(c->a) : strerror(-r));
		c->rc = r == -EINVAL ? WB_EXIT_BAD_INPUT : WB_EXIT_FAILURE;
		return r;
	}
	c->saturated[i] = sat.samples;
	return 0;
}

int wb_cmd_analyse(int argc, char **argv, const struct wb_globals *g)
{
	enum { OPT_RIG = 256, OPT_FREQ, OPT_ORDER, OPT_ATTEN, OPT_MULT, OPT_HZ, OPT_JSON, OPT_TRACE,
	       OPT_TRUNC };
	static const struct option options[] = {
		{ "rig", required_argument, NULL, OPT_RIG },
		{ "freq", required_argument, NULL, OPT_FREQ },
		{ "order", required_argument, NULL, OPT_ORDER },
		{ "atten", required_argument, NULL, OPT_ATTEN },
		{ "cutoff-mult", required_argument, NULL, OPT_MULT },
		{ "cutoff-hz", required_argument, NULL, OPT_HZ },
		{ "json", no_argument, NULL, OPT_JSON },
		{ "trace-out", required_argument, NULL, OPT_TRACE },
		{ "allow-truncated", no_argument, NULL, OPT_TRUNC },
		{ "help", no_argument, NULL, 'h' },
		{ 0 },
	};
	const char *rig_path = NULL, *trace_out = NULL;
	double freq = 0;
	struct wb_filter_opts fo = { 0 };
	bool json = false, allow_truncated = false;
	wb_rig *rig = NULL;
	wb_atical *cal = NULL;
	wb_analysis *a = NULL;
	struct wb_analysis_setup setup;
	struct wb_filter_settings fs;
	struct wb_result res;
	size_t nfiles, *saturated = NULL;
	double *file_rate = NULL;
	int c, rc = WB_EXIT_BAD_INPUT;
	char msg[1024];

	(void)g;
	while ((c = getopt_long(argc, argv, ":h", options, NULL)) != -1) {
		switch (c) {
		case OPT_RIG:
			rig_path = optarg;
			break;
		case OPT_FREQ:
			if (wb_opt_double("--freq", optarg, &freq) < 0)
				return WB_EXIT_BAD_INPUT;
			break;
		case OPT_ORDER:
			if (wb_filter_opts_set(&fo, "--order", optarg) < 0)
				return WB_EXIT_BAD_INPUT;
			break;
		case OPT_ATTEN:
			if (wb_filter_opts_set(&fo, "--atten", optarg) < 0)
				return WB_EXIT_BAD_INPUT;
			break;
		case OPT_MULT:
			if (wb_filter_opts_set(&fo, "--cutoff-mult", optarg) < 0)
				return WB_EXIT_BAD_INPUT;
			break;
		case OPT_HZ:
			if (wb_filter_opts_set(&fo, "--cutoff-hz", optarg) < 0)
				return WB_EXIT_BAD_INPUT;
			break;
		case OPT_JSON:
			json = true;
			break;
		case OPT_TRACE:
			trace_out = optarg;
			break;
		case OPT_TRUNC:
			allow_truncated = true;
			break;
		case 'h':
			usage(stdout);
			return WB_EXIT_OK;
		default:
			return wb_opt_failed("analyse", c, argv);
		}
	}
	nfiles = (size_t)(argc - optind);
	if (!rig_path) {
		wb_error("analyse: --rig is required (see wingbench analyse --help)");
		return WB_EXIT_BAD_INPUT;
	}
	if (!(freq > 0)) {
		wb_error("analyse: --freq is required: the nominal flapping frequency in Hz, above 0");
		return WB_EXIT_BAD_INPUT;
	}
	/* The options are checked before any file is read. */
	memset(&fs, 0, sizeof(fs));
	if (wb_filter_opts_apply("analyse", &fo, &fs) < 0)
		return WB_EXIT_BAD_INPUT;
	if (nfiles == 0) {
		wb_error("analyse: no repetition given (REP.csv...)");
		return WB_EXIT_BAD_INPUT;
	}

	{
		wb_rig_error err;
		rig = wb_rig_read_file(rig_path, &err);
		if (!rig) {
			wb_rig_error_format(&err, msg, sizeof(msg));
			wb_error("%s", msg);
			return err.error == EBADMSG ? WB_EXIT_BAD_INPUT : WB_EXIT_FAILURE;
		}
	}
	{
		wb_atical_error err;
		cal = wb_analysis_load_calibration(rig, &err);
		if (!cal) {
			if (!rig->sensor.calibration_path)
				wb_error("%s: %s", rig_path, err.message);
			else {
				wb_atical_error_format(&err, rig->sensor.calibration_path, msg, sizeof(msg));
				wb_error("%s", msg);
			}
			rc = err.error == EBADMSG || err.error == ERANGE || !rig->sensor.calibration_path ?
			             WB_EXIT_BAD_INPUT : WB_EXIT_FAILURE;
			goto out;
		}
	}
	wb_analysis_setup_from_rig(rig, cal, freq, &setup);
	a = wb_analysis_new(&setup);
	if (!a) {
		wb_error("analyse: --freq %g: %s", freq, wb_analysis_setup_invalid(&setup));
		goto out;
	}
	wb_filter_settings_from_rig(rig, &fs);
	wb_filter_opts_apply("analyse", &fo, &fs);

	saturated = calloc(nfiles, sizeof(*saturated));
	file_rate = calloc(nfiles, sizeof(*file_rate));
	if (!saturated || !file_rate) {
		wb_error("analyse: %s", strerror(ENOMEM));
		rc = WB_EXIT_FAILURE;
		goto out;
	}
	{
		struct add_ctx ctx = { a, cal, rig, saturated, file_rate,
		                       (const char *const *)argv + optind, 0 };
		wb_csv_error err;
		size_t failed = 0;
		int r = wb_repfile_load_all(ctx.paths, nfiles, setup.rate_hz,
		                            allow_truncated ? WB_REPFILE_ALLOW_TRUNCATED : 0,
		                            LOAD_THREADS, add_rep,
		                             &ctx, &failed, &err);
		if (r < 0 && ctx.rc == 0) {
			/* The file could not be read or parsed. */
			wb_csv_error_format(&err, ctx.paths[failed], msg, sizeof(msg));
			wb_error("%s", msg);
			rc = err.error == EBADMSG ? WB_EXIT_BAD_INPUT : WB_EXIT_FAILURE;
			goto out;
		}
		if (r != 0) {
			rc = ctx.rc;
			goto out;
		}
	}

	if (wb_analysis_run(a, &fs, &res) < 0) {
		wb_error("analyse: %s", wb_analysis_error(a));
		goto out;
	}
	if (trace_out) {
		int r = wb_report_trace(trace_out, res.lift_n, res.cycles * res.samples_per_cycle);
		if (r < 0) {
			wb_error("%s: %s", trace_out, strerror(-r));
			rc = WB_EXIT_FAILURE;
			goto out;
		}
	}
	if (json) {
		json_t *o = wb_result_json(&res), *reps = json_object_get(o, "repetitions");
		size_t i;
		json_t *v;
		json_array_foreach(reps, i, v) {
			json_object_set_new(v, "file", json_string(argv[optind + (int)i]));
			json_object_set_new(v, "file_rate_hz", json_real(file_rate[i]));
			json_object_set_new(v, "saturated_samples", json_integer((json_int_t)saturated[i]));
		}
		json_object_set_new(o, "calibration_serial",
		                    json_string(wb_atical_get_info(cal)->serial));
		if (!o || json_dumpf(o, stdout, JSON_INDENT(1) | JSON_REAL_PRECISION(17)) < 0) {
			json_decref(o);
			wb_error("analyse: cannot write the results");
			rc = WB_EXIT_FAILURE;
			goto out;
		}
		putchar('\n');
		json_decref(o);
	} else
		wb_report_table(&res, &fs, (const char *const *)argv + optind, saturated, file_rate);
	rc = fflush(stdout) == 0 ? WB_EXIT_OK : WB_EXIT_FAILURE;
out:
	free(saturated);
	free(file_rate);
	wb_analysis_free(a);
	wb_atical_free(cal);
	wb_rig_free(rig);
	return rc;
}
