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
#include "rig.h"
#include "runstore.h"
#include "store.h"

static void usage(FILE *f)
{
	fputs("usage: wingbench [--db PATH] import --rig FILE --wing NAME --veins IN,OUT [--mass G]\n"
	      "                 --freq HZ --amplitude DEG --k K [--operator NAME] [--json]\n"
	      "                 REP...\n"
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
	      "  --operator NAME   who recorded it\n",
	      f);
}

int wb_cmd_import(int argc, char **argv, const struct wb_globals *g)
{
	enum { O_RIG = 256, O_WING, O_VEINS, O_MASS, O_FREQ, O_AMP, O_K, O_OPER, O_JSON };
	static const struct option options[] = {
		{ "rig", required_argument, NULL, O_RIG },
		{ "wing", required_argument, NULL, O_WING },
		{ "veins", required_argument, NULL, O_VEINS },
		{ "mass", required_argument, NULL, O_MASS },
		{ "freq", required_argument, NULL, O_FREQ },
		{ "amplitude", required_argument, NULL, O_AMP },
		{ "k", required_argument, NULL, O_K },
		{ "operator", required_argument, NULL, O_OPER },
		{ "json", no_argument, NULL, O_JSON },
		{ "help", no_argument, NULL, 'h' },
		{ 0 },
	};
	struct wb_import imp = { .mass_g = NAN, .inner_mm = NAN, .freq_hz = NAN,
	                         .amplitude_deg = NAN, .k = NAN };
	const char *rig_path = NULL;
	bool json = false;
	unsigned alpha, beta;
	wb_rig *rig = NULL;
	wb_store *s = NULL;
	int64_t run_id;
	char why[1024], msg[1024];
	int c, r, rc = WB_EXIT_BAD_INPUT;

	while ((c = getopt_long(argc, argv, ":h", options, NULL)) != -1) {
		switch (c) {
		case O_RIG:
			rig_path = optarg;
			break;
		case O_WING:
			imp.layout = optarg;
			break;
		case O_VEINS:
			if (wb_opt_veins("--veins", optarg, &imp.inner_mm, &imp.outer_mm) < 0)
				return WB_EXIT_BAD_INPUT;
			break;
		case O_MASS:
			if (wb_opt_double("--mass", optarg, &imp.mass_g) < 0)
				return WB_EXIT_BAD_INPUT;
			break;
		case O_FREQ:
			if (wb_opt_double("--freq", optarg, &imp.freq_hz) < 0)
				return WB_EXIT_BAD_INPUT;
			break;
		case O_AMP:
			if (wb_opt_double("--amplitude", optarg, &imp.amplitude_deg) < 0)
				return WB_EXIT_BAD_INPUT;
			break;
		case O_K:
			if (wb_opt_double("--k", optarg, &imp.k) < 0)
				return WB_EXIT_BAD_INPUT;
			break;
		case O_OPER:
			imp.operator_name = optarg;
			break;
		case O_JSON:
			json = true;
			break;
		case 'h':
			usage(stdout);
			return WB_EXIT_OK;
		default:
			return wb_opt_failed("import", c, argv);
		}
	}
	if (!rig_path || !imp.layout || isnan(imp.inner_mm) || isnan(imp.freq_hz) ||
	    isnan(imp.amplitude_deg) || isnan(imp.k)) {
		wb_error("import: --rig, --wing, --veins, --freq, --amplitude and --k are required "
		         "(see wingbench import --help)");
		return WB_EXIT_BAD_INPUT;
	}
	if (wb_store_layout_parse(imp.layout, &alpha, &beta) < 0) {
		wb_error("import: --wing: expected a layout Wing<alpha><beta> with two angles of "
		         "two digits, 1 to 89 degrees (e.g. Wing8235), got \"%s\"", imp.layout);
		return WB_EXIT_BAD_INPUT;
	}
	if (!(imp.mass_g > 0) && !isnan(imp.mass_g)) {
		wb_error("import: --mass: expected a mass above 0 g");
		return WB_EXIT_BAD_INPUT;
	}
	if (!(imp.freq_hz > 0) || !(imp.amplitude_deg > 0 && imp.amplitude_deg < 180) ||
	    !(imp.k >= 1)) {
		wb_error("import: --freq must be above 0 Hz, --amplitude between 0 and 180 degrees, "
		         "--k at least 1");
		return WB_EXIT_BAD_INPUT;
	}
	if (optind >= argc) {
		wb_error("import: no repetition given (REP...)");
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
	s = wb_cmd_open_store(g, WB_STORE_CREATE);
	if (!s) {
		rc = WB_EXIT_FAILURE;
		goto out;
	}
	r = wb_run_import(s, rig, (const char *const *)argv + optind, (size_t)(argc - optind), &imp,
	                  &run_id, why, sizeof(why));
	if (r < 0) {
		wb_error("%s", why);
		/* Bad files and values are the technician's; the rest is ours. */
		rc = r == -EBADMSG || r == -EINVAL || r == -ERANGE ? WB_EXIT_BAD_INPUT : WB_EXIT_FAILURE;
		goto out;
	}
	if (json) {
		struct wb_store_analysis_record rec;
		json_t *o = json_pack("{s:I}", "run", (json_int_t)run_id);
		if (wb_store_analysis_newest(s, run_id, true, &rec) == 0) {
			json_object_set_new(o, "analysis", json_integer((json_int_t)rec.id));
			json_object_set_new(o, "mean_lift_n", json_real(rec.result.mean_lift_n));
			json_object_set_new(o, "ci95_n", isfinite(rec.result.ci95_n) ?
			                                         json_real(rec.result.ci95_n) : json_null());
			json_object_set_new(o, "lift_per_watt", json_real(rec.result.lift_per_watt));
			wb_store_analysis_record_clear(&rec);
		}
		json_dumpf(o, stdout, JSON_INDENT(1) | JSON_REAL_PRECISION(17));
		putchar('\n');
		json_decref(o);
	} else
		printf("%lld\n", (long long)run_id);
	rc = fflush(stdout) == 0 ? WB_EXIT_OK : WB_EXIT_FAILURE;
out:
	wb_store_close(s);
	wb_rig_free(rig);
	return rc;
}
