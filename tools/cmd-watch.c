/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * wingbench watch [RUN]: follows a run on the daemon as it happens, with a
 * progress bar for the repetition and the run, the measured frequency,
 * saturation and overrun counts and the live lift as a strip chart;
 * without RUN the run in progress and those after it, until the daemon
 * has nothing left to do.
 */
#include <getopt.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>

#include "client.h"
#include "commands.h"
#include "rpc.h"

static void usage(FILE *f)
{
	fputs("usage: wingbench [--socket PATH] watch [RUN]\n"
	      "\n"
	      "Shows run RUN (without RUN: the run in progress, then each one queued after it)\n"
	      "until it ends: the repetition and the run as progress bars, the measured\n"
	      "frequency, saturated samples, overruns, and the live lift (calibrated, causal\n"
	      "Chebyshev II) as a strip chart. On a terminal it redraws in place; otherwise it\n"
	      "prints a line a second. Exit status 0 when every run followed is done, 1 when\n"
	      "one failed or was aborted. Interrupting it leaves the run going.\n",
	      f);
}

static volatile sig_atomic_t interrupted;

static void on_signal(int sig)
{
	(void)sig;
	interrupted = 1;
}

int wb_cmd_watch(int argc, char **argv, const struct wb_globals *g)
{
	static const struct option options[] = {
		{ "help", no_argument, NULL, 'h' },
		{ 0 },
	};
	struct wb_followed *runs = NULL;
	size_t n = 0;
	int64_t run = 0;
	json_t *res = NULL;
	int c, rc;

	while ((c = getopt_long(argc, argv, ":h", options, NULL)) != -1) {
		if (c == 'h') {
			usage(stdout);
			return WB_EXIT_OK;
		}
		return wb_opt_failed("watch", c, argv);
	}
	if (optind < argc && wb_opt_run_id("RUN", argv[optind++], &run) < 0)
		return WB_EXIT_BAD_INPUT;
	if (wb_opt_no_args("watch", "watch", argc, argv) < 0)
		return WB_EXIT_BAD_INPUT;
	struct wb_client *cl = wb_cmd_connect(g, &rc);
	if (!cl)
		return rc;
	rc = wb_cmd_call(cl, WB_RPC_SUBSCRIBE, json_pack("{s:b}", "live", 1), &res);
	json_decref(res);
	if (rc != WB_EXIT_OK)
		goto out;
	if (run) {
		runs = calloc(1, sizeof(*runs));
		if (!runs) {
			rc = WB_EXIT_FAILURE;
			goto out;
		}
		runs[0].run = run;
		n = 1;
	}
	signal(SIGINT, on_signal);
	signal(SIGTERM, on_signal);
	rc = wb_follow(cl, &runs, &n, run == 0, WB_FOLLOW_WATCH, &interrupted);
out:
	wb_followed_free(runs, n);
	wb_client_free(cl);
	return rc;
}
