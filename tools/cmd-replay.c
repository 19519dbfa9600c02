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

#include "commands.h"
#include "json.h"
#include "params.h"
#include "results-json.h"
#include "store.h"
#include "storedrun.h"

static void usage(FILE *f)
{
	fputs("usage: wingbench [--db PATH] replay RUN [--order N] [--atten DB]\n"
	      "                 [--cutoff-mult M | --cutoff-hz HZ] [--save] [--json]\n"
	      "                 [--trace-out FILE] [--allow-truncated]\n"
	      "\n"
	      "Analyses stored run RUN again from its trace files, with the rig file's filter\n"
	      "settings as recorded unless others are given. Every trace's SHA-256 is checked\n"
	      "first: a changed trace is refused. --save keeps the analysis in the database\n"
	      "beside the earlier ones (none is ever overwritten). --trace-out writes the\n"
	      "filtered ensemble-averaged lift (phase,t_s,lift_n; \"-\": standard output).\n"
	      "A trace cut short while recording (a crash) is refused unless\n"
	      "--allow-truncated, which uses it up to its last whole block.\n",
	      f);
}

int wb_cmd_replay(int argc, char **argv, const struct wb_globals *g)
{
	enum { O_ORDER = 256, O_ATTEN, O_MULT, O_HZ, O_SAVE, O_JSON, O_TRACE, O_TRUNC };
	static const struct option options[] = {
		{ "order", required_argument, NULL, O_ORDER },
		{ "atten", required_argument, NULL, O_ATTEN },
		{ "cutoff-mult", required_argument, NULL, O_MULT },
		{ "cutoff-hz", required_argument, NULL, O_HZ },
		{ "save", no_argument, NULL, O_SAVE },
		{ "json", no_argument, NULL, O_JSON },
		{ "trace-out", required_argument, NULL, O_TRACE },
		{ "allow-truncated", no_argument, NULL, O_TRUNC },
		{ "help", no_argument, NULL, 'h' },
		{ 0 },
	};
	static const char *const names[] = { "--order", "--atten", "--cutoff-mult", "--cutoff-hz" };
	struct wb_filter_override fo = { 0 };
	struct wb_filter_settings fs;
	struct wb_result res;
	const char *trace_out = NULL;
	bool save = false, json = false, truncated = false;
	wb_stored_run *run = NULL;
	wb_pipeline *p;
	wb_store *s = NULL;
	int64_t id, analysis_id = 0;
	wb_error e;
	int c, rc = WB_EXIT_BAD_INPUT;

	while ((c = getopt_long(argc, argv, ":h", options, NULL)) != -1) {
		switch (c) {
		case O_ORDER:
		case O_ATTEN:
		case O_MULT:
		case O_HZ:
			if (wb_opt_filter(&fo, names[c - O_ORDER], optarg) < 0)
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
		case O_TRUNC:
			truncated = true;
			break;
		case 'h':
			usage(stdout);
			return WB_EXIT_OK;
		default:
			return wb_opt_failed("replay", c, argv);
		}
	}
	if (optind != argc - 1) {
		wb_errorf("replay: expected one run id (see wingbench replay --help)");
		return WB_EXIT_BAD_INPUT;
	}
	if (wb_opt_run_id("replay: RUN", argv[optind], &id) < 0)
		return WB_EXIT_BAD_INPUT;
	if (wb_filter_override_check(&fo, &e) < 0)
		return wb_fail(&e);

	s = wb_cmd_open_store(g, save ? 0 : WB_STORE_READONLY, &rc);
	if (!s)
		goto out;
	run = wb_stored_run_load(s, id, truncated ? WB_REPFILE_ALLOW_TRUNCATED : 0, &e);
	if (!run)
		goto fail;
	p = wb_stored_run_pipeline(run);
	wb_pipeline_default_filter(p, &fs);
	if (wb_filter_override_apply(&fo, &fs, &fs, &e) < 0 ||
	    wb_pipeline_run(p, &fs, &res, &e) < 0)
		goto fail;
	if (trace_out) {
		rc = wb_report_trace(trace_out, &res);
		/* To standard output, the trace is all it gets. */
		if (rc != WB_EXIT_OK || strcmp(trace_out, "-") == 0)
			goto out;
	}
	if (save && wb_pipeline_save(p, s, id, &fs, &res, &analysis_id, &e) < 0)
		goto fail;
	if (json) {
		const struct wb_store_run *info = wb_stored_run_info(run);
		json_t *o = wb_result_json(&res);
		json_object_set_new(o, "run", json_integer((json_int_t)info->id));
		if (save)
			json_object_set_new(o, "analysis", json_integer((json_int_t)analysis_id));
		wb_json_add_wing(o, info);
		rc = wb_report_json(o);
		json_decref(o);
	} else {
		const struct wb_store_run *info = wb_stored_run_info(run);
		char(*labels)[32] = calloc(res.reps, sizeof(*labels));
		const char **files = calloc(res.reps, sizeof(*files));
		double *rates = calloc(res.reps, sizeof(*rates));
		if (!labels || !files || !rates) {
			free(labels);
			free(files);
			free(rates);
			wb_error_errno(&e, ENOMEM, NULL);
			goto fail;
		}
		printf("run %lld: %s, veins [%g, %g] mm, %g Hz, amplitude %g deg, k %g\n",
		       (long long)info->id, info->layout, info->inner_mm, info->outer_mm,
		       info->freq_hz, info->amplitude_deg, info->k);
		for (size_t i = 0; i < res.reps; i++) {
			snprintf(labels[i], sizeof(labels[i]), "repetition %zu", i + 1);
			files[i] = labels[i];
			rates[i] = wb_pipeline_file_rate_hz(p, i);
		}
		wb_report_table(&res, &fs, files, rates);
		free(labels);
		free(files);
		free(rates);
		if (save)
			printf("\nsaved as analysis %lld\n", (long long)analysis_id);
		rc = fflush(stdout) == 0 ? WB_EXIT_OK : WB_EXIT_FAILURE;
	}
	goto out;

fail:
	rc = wb_fail(&e);
out:
	wb_stored_run_free(run);
	wb_store_close(s);
	return rc;
}
