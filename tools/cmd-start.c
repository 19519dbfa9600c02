/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * wingbench start: queues a run (or a sweep, one run a frequency) on the
 * daemon and prints its id; with --wait follows it to the end and prints
 * the results as analyse does (or, with --json, one JSON document).
 */
#include <errno.h>
#include <getopt.h>
#include <inttypes.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "client.h"
#include "commands.h"
#include "json.h"
#include "params.h"
#include "rpc.h"

static void usage(FILE *f)
{
	fputs("usage: wingbench [--socket PATH] start --wing NAME --veins IN,OUT [--mass G]\n"
	      "                 --freq HZ[,HZ...] --amplitude DEG --k K [--reps N] [--tare S]\n"
	      "                 [--settle S] [--measure S] [--operator NAME] [--wait] [--json]\n"
	      "\n"
	      "Queues a test run on the daemon and prints its id; several frequencies queue\n"
	      "a sweep, one run each, in order. The rig file gives what is not given here.\n"
	      "\n"
	      "  --wing NAME       wing layout, Wing<alpha><beta> (e.g. Wing8235)\n"
	      "  --veins IN,OUT    inner and outer vein diameters, mm (e.g. 0.5,0.8)\n"
	      "  --mass G          wing mass, g\n"
	      "  --freq HZ[,HZ..]  flapping frequency, or a sweep of them\n"
	      "  --amplitude DEG   flapping amplitude\n"
	      "  --k K             quick-return ratio\n"
	      "  --reps N          repetitions (the rig's [run] repetitions)\n"
	      "  --tare S          tare window, motor off (the rig's)\n"
	      "  --settle S        time the motor has to lock onto the frequency (the rig's)\n"
	      "  --measure S       measurement window (the rig's)\n"
	      "  --operator NAME   who runs it\n"
	      "  --wait            follow it to the end and print the results; exit status 0\n"
	      "                    when every run is done, 1 when one failed or was aborted\n"
	      "  --json            the ids (or with --wait the results) as JSON\n",
	      f);
}

static volatile sig_atomic_t interrupted;

static void on_signal(int sig)
{
	(void)sig;
	interrupted = 1;
}

/* The run.start params from the options; NaN and NULL are not sent. */
static json_t *start_params(const struct wb_run_params *rp, const double *freqs, size_t nfreq,
                            unsigned reps, double tare, double settle, double measure)
{
	json_t *p = json_object(), *f = json_array();
	int bad = p && f ? 0 : -1;

	bad |= json_object_set_new(p, "wing", json_string(rp->wing));
	bad |= json_object_set_new(p, "veins_mm", json_pack("[f,f]", rp->inner_mm, rp->outer_mm));
	if (!isnan(rp->mass_g))
		bad |= json_object_set_new(p, "wing_mass_g", json_real(rp->mass_g));
	for (size_t i = 0; f && i < nfreq; i++)
		bad |= json_array_append_new(f, json_real(freqs[i]));
	bad |= json_object_set_new(p, "freq_hz", nfreq == 1 ? json_real(freqs[0]) : f);
	if (nfreq == 1)
		json_decref(f);
	bad |= json_object_set_new(p, "amplitude_deg", json_real(rp->amplitude_deg));
	bad |= json_object_set_new(p, "k", json_real(rp->k));
	if (reps)
		bad |= json_object_set_new(p, "reps", json_integer(reps));
	if (!isnan(tare))
		bad |= json_object_set_new(p, "tare_s", json_real(tare));
	if (!isnan(settle))
		bad |= json_object_set_new(p, "settle_s", json_real(settle));
	if (!isnan(measure))
		bad |= json_object_set_new(p, "measure_s", json_real(measure));
	if (rp->operator_name)
		bad |= json_object_set_new(p, "operator", json_string(rp->operator_name));
	if (bad) {
		json_decref(p);
		return NULL;
	}
	return p;
}

/* --json with --wait: {"run", "state", "reason", "results"} a run. */
static json_t *followed_json(const struct wb_followed *r)
{
	return json_pack("{s:I, s:s, s:o, s:O}", "run", (json_int_t)r->run, "state",
	                 wb_store_run_state_name(r->state), "reason",
	                 r->reason[0] ? json_string(r->reason) : json_null(), "results",
	                 r->results ? r->results : json_null());
}

int wb_cmd_start(int argc, char **argv, const struct wb_globals *g)
{
	enum {
		O_FREQ = 0x100,
		O_REPS,
		O_TARE,
		O_SETTLE,
		O_MEASURE,
		O_WAIT,
		O_JSON,
	};
	static const struct option options[] = {
		WB_RUN_OPTIONS,
		{ "freq", required_argument, NULL, O_FREQ },
		{ "reps", required_argument, NULL, O_REPS },
		{ "tare", required_argument, NULL, O_TARE },
		{ "settle", required_argument, NULL, O_SETTLE },
		{ "measure", required_argument, NULL, O_MEASURE },
		{ "wait", no_argument, NULL, O_WAIT },
		{ "json", no_argument, NULL, O_JSON },
		{ "help", no_argument, NULL, 'h' },
		{ 0 },
	};
	struct wb_run_params rp = { .inner_mm = (double)NAN,
		                    .outer_mm = (double)NAN,
		                    .mass_g = (double)NAN,
		                    .amplitude_deg = (double)NAN,
		                    .k = (double)NAN };
	double *freqs = NULL, tare = (double)NAN, settle = (double)NAN, measure = (double)NAN;
	size_t nfreq = 0, nruns = 0;
	unsigned reps = 0;
	bool wait = false, json = false;
	struct wb_client *c = NULL;
	struct wb_followed *runs = NULL;
	json_t *res = NULL;
	wb_error e;
	int ch, rc = WB_EXIT_BAD_INPUT;

	while ((ch = getopt_long(argc, argv, ":h", options, NULL)) != -1) {
		int r = 0;
		switch (ch) {
		case O_FREQ:
			r = wb_opt_freqs(optarg, &freqs, &nfreq);
			break;
		case O_REPS:
			r = wb_opt_unsigned("--reps", optarg, &reps);
			if (r == 0 && reps == 0) {
				wb_errorf("--reps: expected 1 or more repetitions, got \"%s\"",
				          optarg);
				r = -EINVAL;
			}
			break;
		case O_TARE:
			r = wb_opt_double("--tare", optarg, &tare);
			break;
		case O_SETTLE:
			r = wb_opt_double("--settle", optarg, &settle);
			break;
		case O_MEASURE:
			r = wb_opt_double("--measure", optarg, &measure);
			break;
		case O_WAIT:
			wait = true;
			break;
		case O_JSON:
			json = true;
			break;
		case 'h':
			usage(stdout);
			free(freqs);
			return WB_EXIT_OK;
		default:
			r = wb_opt_run_param(&rp, ch, optarg);
			if (r == 0) {
				free(freqs);
				return wb_opt_failed("start", ch, argv);
			}
		}
		if (r < 0)
			goto out;
	}
	if (wb_opt_no_args("start", "start", argc, argv) < 0)
		goto out;
	{
		static const char *const names[] = { "--wing", "--veins", "--freq", "--amplitude",
			                             "--k" };
		const bool missing[] = { !rp.wing, isnan(rp.inner_mm), nfreq == 0,
			                 isnan(rp.amplitude_deg), isnan(rp.k) };
		if (wb_opt_missing("start", "see wingbench start --help", names, missing, 5) < 0)
			goto out;
	}
	/* The daemon checks them too; here the message names the option. */
	for (size_t i = 0; i < nfreq; i++) {
		rp.freq_hz = freqs[i];
		if (wb_run_params_check(&rp, &e) < 0) {
			rc = wb_fail(&e);
			goto out;
		}
	}
	json_t *params = start_params(&rp, freqs, nfreq, reps, tare, settle, measure);
	if (!params) {
		wb_errorf("%s", strerror(ENOMEM));
		rc = WB_EXIT_FAILURE;
		goto out;
	}
	c = wb_cmd_connect(g, &rc);
	if (!c) {
		json_decref(params);
		goto out;
	}
	/* Subscribed before the run exists: nothing of it is missed. */
	if (wait && (rc = wb_cmd_call(c, WB_RPC_SUBSCRIBE, json_pack("{s:b}", "live", 0), &res)) !=
	                    WB_EXIT_OK) {
		json_decref(params);
		goto out;
	}
	json_decref(res);
	res = NULL;
	if ((rc = wb_cmd_call(c, WB_RPC_RUN_START, params, &res)) != WB_EXIT_OK)
		goto out;
	int64_t ids[WB_RPC_SWEEP_MAX];
	if (wb_rpc_runs_decode(res, ids, WB_RPC_SWEEP_MAX, &nruns, &e) < 0) {
		rc = wb_fail(&e);
		goto out;
	}
	if (!wait) {
		if (json) {
			rc = wb_report_json(res);
		} else {
			for (size_t i = 0; i < nruns; i++)
				printf("%" PRId64 "\n", ids[i]);
			rc = WB_EXIT_OK;
		}
		goto out;
	}
	runs = calloc(nruns, sizeof(*runs));
	if (!runs) {
		wb_errorf("%s", strerror(ENOMEM));
		rc = WB_EXIT_FAILURE;
		goto out;
	}
	for (size_t i = 0; i < nruns; i++)
		runs[i].run = ids[i];
	signal(SIGINT, on_signal);
	signal(SIGTERM, on_signal);
	rc = wb_follow(c, &runs, &nruns, false, WB_FOLLOW_LINE, &interrupted);
	if (interrupted) {
		wb_errorf("start: no longer following; the run goes on in the daemon (wingbench "
		          "watch, wingbench stop %" PRId64 ")",
		          ids[0]);
		goto out;
	}
	if (json) {
		json_t *doc = nruns == 1 ? followed_json(&runs[0]) : json_array();
		for (size_t i = 0; nruns > 1 && doc && i < nruns; i++)
			json_array_append_new(doc, followed_json(&runs[i]));
		int jrc = wb_report_json(doc);
		json_decref(doc);
		if (jrc != WB_EXIT_OK)
			rc = jrc;
	} else {
		for (size_t i = 0; i < nruns; i++) {
			if (i)
				putchar('\n');
			int prc = wb_cmd_print_results(c, &runs[i]);
			if (prc != WB_EXIT_OK)
				rc = prc;
		}
	}
out:
	json_decref(res);
	wb_followed_free(runs, runs ? nruns : 0);
	wb_client_free(c);
	free(freqs);
	return rc;
}
