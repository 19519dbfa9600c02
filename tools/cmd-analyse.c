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

#include "commands.h"
#include "json.h"
#include "params.h"
#include "pipeline.h"
#include "results-json.h"
#include "rig.h"
#include "runfolder.h"

static void usage(FILE *f)
{
	fputs("usage: wingbench analyse --rig FILE --freq HZ [--freq-tolerance PCT]\n"
	      "                         [--order N] [--atten DB]\n"
	      "                         [--cutoff-mult M | --cutoff-hz HZ] [--json]\n"
	      "                         [--trace-out FILE] [--allow-truncated] REP...\n"
	      "       wingbench analyse --from DIR [options but --rig and --freq]\n"
	      "\n"
	      "Analyses one run's repetitions, CSV files (t_s,sg0..sg5,v_motor,v_shunt,trigger)\n"
	      "or the daemon's trace files:\n"
	      "tare, calibration, lift and power, crank cycles, phase-normalisation,\n"
	      "ensemble average, zero-phase Chebyshev II over the cycle-locked ensemble.\n"
	      "\n"
	      "  --rig FILE         rig configuration (rate, channels, calibration, run, filter)\n"
	      "  --freq HZ          nominal flapping frequency\n"
	      "  --freq-tolerance PCT\n"
	      "                     refuse a repetition measured more than PCT % from --freq\n"
	      "                     (default: the rig file's run.freq_tolerance_pct, 10)\n"
	      "  --order N          filter order 1..16 (default: the rig file's, 4)\n"
	      "  --atten DB         stop-band attenuation (default: the rig file's, 40)\n"
	      "  --cutoff-mult M    stop-band edge as M times the flapping frequency (default 8)\n"
	      "  --cutoff-hz HZ     stop-band edge in Hz instead\n"
	      "  --json             one JSON document with the results on standard output\n"
	      "  --trace-out FILE   write the filtered ensemble-averaged lift, one value a line\n"
	      "                     under the header lift_n\n"
	      "  --from DIR         a folder wingbench export wrote: its run.json gives the rig\n"
	      "                     file, the nominal frequency and the repetitions\n"
	      "  --allow-truncated  analyse a trace cut short while recording up to its last\n"
	      "                     whole block instead of refusing it\n"
	      "\n"
	      "Files recorded at another rate than the rig's are converted with libsoxr.\n",
	      f);
}

int wb_cmd_analyse(int argc, char **argv, const struct wb_globals *g)
{
	enum {
		OPT_RIG = 256,
		OPT_FREQ,
		OPT_ORDER,
		OPT_ATTEN,
		OPT_MULT,
		OPT_HZ,
		OPT_JSON,
		OPT_TRACE,
		OPT_TRUNC,
		OPT_TOL,
		OPT_FROM
	};
	static const char *const filter_opts[] = { "--order", "--atten", "--cutoff-mult",
		                                   "--cutoff-hz" };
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
		{ "freq-tolerance", required_argument, NULL, OPT_TOL },
		{ "from", required_argument, NULL, OPT_FROM },
		{ "help", no_argument, NULL, 'h' },
		{ 0 },
	};
	const char *rig_path = NULL, *trace_out = NULL, *from = NULL;
	struct wb_run_folder folder = { 0 };
	const char *const *files;
	bool freq_given = false;
	/* --freq-tolerance, NAN when not given (the rig's then). */
	double freq = 0, tol = (double)NAN;
	struct wb_filter_override fo = { 0 };
	bool json = false, allow_truncated = false;
	wb_rig *rig = NULL;
	wb_pipeline *p = NULL;
	struct wb_filter_settings fs;
	struct wb_result res;
	double *file_rate = NULL;
	size_t nfiles;
	wb_error e;
	int c, rc = WB_EXIT_BAD_INPUT;

	(void)g;
	while ((c = getopt_long(argc, argv, ":h", options, NULL)) != -1) {
		switch (c) {
		case OPT_RIG:
			rig_path = optarg;
			break;
		case OPT_FREQ:
			if (wb_opt_double("--freq", optarg, &freq) < 0)
				return WB_EXIT_BAD_INPUT;
			freq_given = true;
			break;
		case OPT_FROM:
			from = optarg;
			break;
		case OPT_ORDER:
		case OPT_ATTEN:
		case OPT_MULT:
		case OPT_HZ:
			if (wb_opt_filter(&fo, filter_opts[c - OPT_ORDER], optarg) < 0)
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
		case OPT_TOL:
			if (wb_opt_freq_tolerance(optarg, &tol) < 0)
				return WB_EXIT_BAD_INPUT;
			break;
		case 'h':
			usage(stdout);
			return WB_EXIT_OK;
		default:
			return wb_opt_failed("analyse", c, argv);
		}
	}
	nfiles = (size_t)(argc - optind);
	files = (const char *const *)argv + optind;
	if (from) {
		if (rig_path || freq_given || nfiles > 0) {
			wb_errorf("analyse: --from %s: the folder's run.json gives the rig file, the "
			          "frequency and the repetitions: no --rig, --freq or REP with it",
			          from);
			return WB_EXIT_BAD_INPUT;
		}
		if (wb_run_folder_read(from, &folder, &e) < 0)
			return wb_fail(&e);
		rig_path = folder.rig_path;
		freq = folder.params.freq_hz;
		files = (const char *const *)folder.reps;
		nfiles = folder.nreps;
	}
	if (!rig_path) {
		wb_errorf("analyse: --rig is required (see wingbench analyse --help)");
		goto out;
	}
	if (!freq_given && !from) {
		wb_errorf("analyse: --freq is required: the nominal flapping frequency in Hz");
		goto out;
	}
	if (!(freq > 0)) {
		wb_errorf("--freq: expected a frequency above 0 Hz, got %g", freq);
		goto out;
	}
	/* The options are checked before any file is read. */
	if (wb_filter_override_check(&fo, &e) < 0)
		goto fail;
	if (nfiles == 0) {
		wb_errorf("analyse: no repetition given (REP.csv...)");
		goto out;
	}

	rig = wb_rig_read_file(rig_path, &e);
	if (!rig)
		goto fail;
	if (!isnan(tol))
		rig->run.freq_tolerance_pct = tol;
	p = wb_pipeline_new_from_rig(rig, freq, &e);
	if (!p)
		goto fail;
	wb_pipeline_default_filter(p, &fs);
	if (wb_filter_override_apply(&fo, &fs, &fs, &e) < 0 ||
	    wb_pipeline_add_files(p, files, nfiles,
	                          allow_truncated ? WB_REPFILE_ALLOW_TRUNCATED : 0, &e) < 0 ||
	    wb_pipeline_run(p, &fs, &res, &e) < 0)
		goto fail;
	file_rate = calloc(nfiles, sizeof(*file_rate));
	if (!file_rate) {
		wb_error_errno(&e, ENOMEM, NULL);
		goto fail;
	}
	for (size_t i = 0; i < nfiles; i++)
		file_rate[i] = wb_pipeline_file_rate_hz(p, i);
	if (trace_out) {
		rc = wb_report_trace(trace_out, &res);
		/* To standard output, the trace is all it gets. */
		if (rc != WB_EXIT_OK || strcmp(trace_out, "-") == 0)
			goto out;
	}
	if (json) {
		json_t *o = wb_result_json(&res), *reps = json_object_get(o, "repetitions");
		size_t i;
		json_t *v;
		json_array_foreach (reps, i, v) {
			json_object_set_new(v, "file", wb_json_text(files[i]));
			json_object_set_new(v, "file_rate_hz", json_real(file_rate[i]));
		}
		json_object_set_new(o, "calibration_serial",
		                    wb_json_text(
					    wb_atical_get_info(wb_pipeline_calibration(p))->serial));
		rc = wb_report_json(o);
		json_decref(o);
	} else {
		wb_report_table(&res, &fs, files, file_rate);
		rc = fflush(stdout) == 0 ? WB_EXIT_OK : WB_EXIT_FAILURE;
	}
	goto out;

fail:
	rc = wb_fail(&e);
out:
	free(file_rate);
	wb_pipeline_free(p);
	wb_rig_free(rig);
	wb_run_folder_clear(&folder);
	return rc;
}
