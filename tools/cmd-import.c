/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * wingbench import: stores a recorded run (its repetitions as trace files
 * beside the database, the run, and its default analysis) and prints the
 * run id.
 */
#include <errno.h>
#include <getopt.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "commands.h"
#include "import.h"
#include "json.h"
#include "params.h"
#include "rig.h"
#include "runfolder.h"
#include "store.h"

static void usage(FILE *f)
{
	fputs("usage: wingbench [--db PATH] import --rig FILE --wing NAME --veins IN,OUT [--mass G]\n"
	      "                 --freq HZ --amplitude DEG --k K [--freq-tolerance PCT]\n"
	      "                 [--operator NAME] [--json] REP...\n"
	      "       wingbench [--db PATH] import --from DIR [--operator NAME]\n"
	      "                 [--freq-tolerance PCT] [--json]\n"
	      "\n"
	      "Stores a recorded run in the results database: each repetition (CSV file or\n"
	      "trace file) becomes a trace file beside the database, unchanged; the run, its\n"
	      "repetitions and its analysis with the rig file's filter settings are recorded\n"
	      "together, or nothing is. Prints the run id (with --json, the run id and its\n"
	      "results as one JSON document).\n"
	      "\n"
	      "  --rig FILE        rig configuration the run was recorded with\n"
	      "  --wing NAME       wing layout, Wing<alpha><beta> (e.g. Wing8235)\n"
	      "  --veins IN,OUT    inner and outer vein diameters, mm (e.g. 0.5,0.8)\n"
	      "  --mass G          wing mass, g\n"
	      "  --freq HZ         nominal flapping frequency\n"
	      "  --amplitude DEG   nominal flapping amplitude\n"
	      "  --k K             quick-return ratio of the mechanism\n"
	      "  --freq-tolerance PCT\n"
	      "                    refuse a repetition measured more than PCT % from --freq\n"
	      "                    (default: the rig file's run.freq_tolerance_pct, 10)\n"
	      "  --operator NAME   who recorded it\n"
	      "  --from DIR        a folder wingbench export wrote: its run.json gives the rig\n"
	      "                    file, the wing, veins, mass, frequency, amplitude, k, the\n"
	      "                    operator and the repetitions\n",
	      f);
}

int wb_cmd_import(int argc, char **argv, const struct wb_globals *g)
{
	enum { O_RIG = 256, O_FREQ, O_JSON, O_TOL, O_FROM };
	static const struct option options[] = {
		{ "rig", required_argument, NULL, O_RIG },
		{ "freq", required_argument, NULL, O_FREQ },
		WB_RUN_OPTIONS,
		{ "json", no_argument, NULL, O_JSON },
		{ "freq-tolerance", required_argument, NULL, O_TOL },
		{ "from", required_argument, NULL, O_FROM },
		{ "help", no_argument, NULL, 'h' },
		{ 0 },
	};
	struct wb_run_params rp = { .mass_g = (double)NAN,
		                    .inner_mm = (double)NAN,
		                    .freq_hz = (double)NAN,
		                    .amplitude_deg = (double)NAN,
		                    .k = (double)NAN };
	const char *rig_path = NULL, *from = NULL;
	struct wb_run_folder folder = { 0 };
	bool run_given = false;
	const char *const *reps;
	size_t nreps;
	double tol = (double)NAN; /* --freq-tolerance; NAN: the rig's */
	bool json = false;
	wb_rig *rig = NULL;
	wb_store *s = NULL;
	int64_t run_id;
	wb_error e;
	int c, rc = WB_EXIT_BAD_INPUT;

	while ((c = getopt_long(argc, argv, ":h", options, NULL)) != -1) {
		switch (c) {
		case 'h':
			usage(stdout);
			return WB_EXIT_OK;
		case O_RIG:
			run_given = true;
			rig_path = optarg;
			break;
		case O_FREQ:
			run_given = true;
			if (wb_opt_double("--freq", optarg, &rp.freq_hz) < 0)
				return WB_EXIT_BAD_INPUT;
			break;
		case O_JSON:
			json = true;
			break;
		case O_FROM:
			from = optarg;
			break;
		case O_TOL:
			if (wb_opt_freq_tolerance(optarg, &tol) < 0)
				return WB_EXIT_BAD_INPUT;
			break;
		default: {
			int r = wb_opt_run_param(&rp, c, optarg);
			if (r < 0)
				return WB_EXIT_BAD_INPUT;
			if (r == 0)
				return wb_opt_failed("import", c, argv);
			/* The operator goes with --from too. */
			run_given |= c != WB_OPT_OPERATOR;
		}
		}
	}
	if (from) {
		const char *op = rp.operator_name;
		if (run_given || optind < argc) {
			wb_errorf("import: --from %s: the folder's run.json gives the rig, the wing, "
			          "veins, mass, frequency, amplitude, k and the repetitions; only "
			          "--operator and --freq-tolerance go with it",
			          from);
			return WB_EXIT_BAD_INPUT;
		}
		if (wb_run_folder_read(from, &folder, &e) < 0)
			return wb_fail(&e);
		rp = folder.params;
		if (op)
			rp.operator_name = op;
		rig_path = folder.rig_path;
	}
	reps = from ? (const char *const *)folder.reps : (const char *const *)argv + optind;
	nreps = from ? folder.nreps : (size_t)(argc - optind);
	{
		/* Only those missing are named. */
		const bool missing[] = { !rig_path,
			                 !rp.wing,
			                 isnan(rp.inner_mm),
			                 isnan(rp.freq_hz),
			                 isnan(rp.amplitude_deg),
			                 isnan(rp.k) };
		static const char *const names[] = { "--rig",  "--wing",      "--veins",
			                             "--freq", "--amplitude", "--k" };
		if (wb_opt_missing("import",
		                   "see wingbench import --help, or --from DIR for an exported run",
		                   names, missing, 6) < 0)
			goto out;
	}
	if (wb_run_params_check(&rp, &e) < 0) {
		rc = wb_fail(&e);
		goto out;
	}
	if (nreps == 0) {
		wb_errorf("import: no repetition given (REP...)");
		goto out;
	}
	rig = wb_rig_read_file(rig_path, &e);
	if (!rig) {
		rc = wb_fail(&e);
		goto out;
	}
	if (!isnan(tol))
		rig->run.freq_tolerance_pct = tol;
	s = wb_cmd_open_store(g, WB_STORE_CREATE, &rc);
	if (!s)
		goto out;
	/* What a crashed import left, taken away first (and said). Another
	 * writer busy for long only postpones it: the import's own rename
	 * moves a stale folder of its run id aside. */
	{
		struct wb_store_recovery rec;
		if (wb_store_recover(s, &rec, &e) < 0) {
			if (e.code != EBUSY) {
				rc = wb_fail(&e);
				goto out;
			}
		} else if (rec.removed || rec.quarantined) {
			fprintf(stderr,
			        "wingbench: notice: an interrupted import left %u staging "
			        "folder%s (removed) and %u run folder%s without a run (moved to %s)\n",
			        rec.removed, rec.removed == 1 ? "" : "s", rec.quarantined,
			        rec.quarantined == 1 ? "" : "s", rec.quarantined ? rec.last : "-");
		}
	}
	if (wb_run_import(s, rig, reps, nreps, &rp, &run_id, &e) < 0) {
		rc = wb_fail(&e);
		goto out;
	}
	if (json) {
		struct wb_store_analysis_record rec;
		json_t *o = json_pack("{s:I}", "run", (json_int_t)run_id);
		if (wb_store_analysis_newest(s, run_id, true, &rec, NULL) == 0) {
			json_object_set_new(o, "analysis", json_integer((json_int_t)rec.id));
			json_object_set_new(o, "mean_lift_n", wb_json_real(rec.result.mean_lift_n));
			json_object_set_new(o, "ci95_n", wb_json_real(rec.result.ci95_n));
			json_object_set_new(o, "lift_per_watt",
			                    wb_json_real(rec.result.lift_per_watt));
			wb_store_analysis_record_clear(&rec);
		}
		rc = wb_report_json(o);
		json_decref(o);
	} else {
		printf("%lld\n", (long long)run_id);
		rc = fflush(stdout) == 0 ? WB_EXIT_OK : WB_EXIT_FAILURE;
	}
out:
	wb_store_close(s);
	wb_rig_free(rig);
	wb_run_folder_clear(&folder);
	return rc;
}
