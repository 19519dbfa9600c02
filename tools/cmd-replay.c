/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * wingbench replay: analyses a stored run again from its trace files, with
 * its default or other filter settings, after checking every trace's
 * SHA-256; --save keeps the analysis beside the earlier ones.
 */
#include <errno.h>
#include <getopt.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "analysis.h"
#include "commands.h"
#include "csv.h"
#include "runstore.h"
#include "store.h"

static void usage(FILE *f)
{
	fputs("usage: wingbench [--db PATH] replay RUN [--order N] [--atten DB]\n"
	      "                 [--cutoff-mult M | --cutoff-hz HZ] [--save] [--json]\n"
	      "                 [--trace-out FILE]\n"
	      "\n"
	      "Analyses stored run RUN again from its trace files, with the rig file's filter\n"
	      "settings as recorded unless others are given. Every trace's SHA-256 is checked\n"
	      "first: a changed trace is refused. --save keeps the analysis in the database\n"
	      "beside the earlier ones (none is ever overwritten). --trace-out writes the\n"
	      "filtered ensemble-averaged lift, one value a line under the header lift_n.\n",
	      f);
}

int wb_cmd_replay(int argc, char **argv, const struct wb_globals *g)
{
	enum { O_ORDER = 256, O_ATTEN, O_MULT, O_HZ, O_SAVE, O_JSON, O_TRACE };
	static const struct option options[] = {
		{ "order", required_argument, NULL, O_ORDER },
		{ "atten", required_argument, NULL, O_ATTEN },
		{ "cutoff-mult", required_argument, NULL, O_MULT },
		{ "cutoff-hz", required_argument, NULL, O_HZ },
		{ "save", no_argument, NULL, O_SAVE },
		{ "json", no_argument, NULL, O_JSON },
		{ "trace-out", required_argument, NULL, O_TRACE },
		{ "help", no_argument, NULL, 'h' },
		{ 0 },
	};
	static const char *const names[] = { "--order", "--atten", "--cutoff-mult", "--cutoff-hz" };
	struct wb_filter_opts fo = { 0 };
	struct wb_filter_settings fs;
	struct wb_result res;
	const char *trace_out = NULL;
	bool save = false, json = false;
	wb_stored_run *run = NULL;
	wb_store *s = NULL;
	int64_t analysis_id = 0;
	double id;
	char why[1024];
	int c, rc = WB_EXIT_BAD_INPUT;

	while ((c = getopt_long(argc, argv, ":h", options, NULL)) != -1) {
		switch (c) {
		case O_ORDER:
		case O_ATTEN:
		case O_MULT:
		case O_HZ:
			if (wb_filter_opts_set(&fo, names[c - O_ORDER], optarg) < 0)
				return WB_EXIT_BAD_INPUT;
			break;
		case O_SAVE:
			save = true;
			break;
		case O_JSON:
			json = true;
			break;
		case O_TRACE:
			trace_out = optarg;
			break;
		case 'h':
			usage(stdout);
			return WB_EXIT_OK;
		default:
			return wb_opt_failed("replay", c, argv);
		}
	}
	if (optind != argc - 1) {
		wb_error("replay: expected one run id (see wingbench replay --help)");
		return WB_EXIT_BAD_INPUT;
	}
	if (wb_opt_double("replay: RUN", argv[optind], &id) < 0)
		return WB_EXIT_BAD_INPUT;
	if (!(id >= 1) || id != (double)(int64_t)id) {
		wb_error("replay: RUN: expected a run id (a whole number from 1), got \"%s\"",
		         argv[optind]);
		return WB_EXIT_BAD_INPUT;
	}
	memset(&fs, 0, sizeof(fs));
	if (wb_filter_opts_apply("replay", &fo, &fs) < 0)
		return WB_EXIT_BAD_INPUT;

	s = wb_cmd_open_store(g, save ? 0 : WB_STORE_READONLY);
	if (!s) {
		rc = WB_EXIT_FAILURE;
		goto out;
	}
	run = wb_stored_run_load(s, (int64_t)id, why, sizeof(why));
	if (!run) {
		wb_error("%s", why);
		rc = errno == EBADMSG || errno == ENOENT || errno == ENODATA ? WB_EXIT_BAD_INPUT
		                                                             : WB_EXIT_FAILURE;
		goto out;
	}
	wb_stored_run_default_filter(run, &fs);
	wb_filter_opts_apply("replay", &fo, &fs);
	if (wb_analysis_run(wb_stored_run_analysis(run), &fs, &res) < 0) {
		wb_error("replay: run %lld: %s", (long long)id,
		         wb_analysis_error(wb_stored_run_analysis(run)));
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
	if (save && wb_stored_run_save(s, run, &fs, &res, &analysis_id) < 0) {
		wb_error("replay: run %lld: %s", (long long)id, wb_store_error(s));
		rc = WB_EXIT_FAILURE;
		goto out;
	}
	if (json) {
		const struct wb_store_run *info = wb_stored_run_info(run);
		json_t *o = wb_result_json(&res);
		json_object_set_new(o, "run", json_integer((json_int_t)info->id));
		if (save)
			json_object_set_new(o, "analysis", json_integer((json_int_t)analysis_id));
		json_object_set_new(o, "wing", json_string(info->layout));
		json_object_set_new(o, "veins_mm", json_pack("[f,f]", info->inner_mm, info->outer_mm));
		json_object_set_new(o, "wing_mass_g", isfinite(info->mass_g) ? json_real(info->mass_g)
		                                                             : json_null());
		json_object_set_new(o, "amplitude_deg", json_real(info->amplitude_deg));
		json_object_set_new(o, "k", json_real(info->k));
		json_dumpf(o, stdout, JSON_INDENT(1) | JSON_REAL_PRECISION(17));
		putchar('\n');
		json_decref(o);
	} else {
		const struct wb_store_run *info = wb_stored_run_info(run);
		char (*labels)[32] = calloc(res.reps, sizeof(*labels));
		const char **files = calloc(res.reps, sizeof(*files));
		if (!labels || !files) {
			free(labels);
			free(files);
			wb_error("replay: %s", strerror(ENOMEM));
			rc = WB_EXIT_FAILURE;
			goto out;
		}
		printf("run %lld: %s, veins [%g, %g] mm, %g Hz, amplitude %g deg, k %g\n",
		       (long long)info->id, info->layout, info->inner_mm, info->outer_mm,
		       info->freq_hz, info->amplitude_deg, info->k);
		for (size_t i = 0; i < res.reps; i++) {
			snprintf(labels[i], sizeof(labels[i]), "repetition %zu", i + 1);
			files[i] = labels[i];
		}
		wb_report_table(&res, &fs, files, NULL, NULL);
		free(labels);
		free(files);
		if (save)
			printf("\nsaved as analysis %lld\n", (long long)analysis_id);
	}
	rc = fflush(stdout) == 0 ? WB_EXIT_OK : WB_EXIT_FAILURE;
out:
	wb_stored_run_free(run);
	wb_store_close(s);
	return rc;
}
