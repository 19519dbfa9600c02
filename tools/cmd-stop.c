/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * wingbench stop [RUN]: aborts a run on the daemon, the one in progress
 * when no RUN is given; a queued one never starts. The repetition in
 * flight is closed and kept, as aborted.
 */
#include <getopt.h>
#include <inttypes.h>
#include <stdio.h>

#include "client.h"
#include "commands.h"
#include "rpc.h"

static void usage(FILE *f)
{
	fputs("usage: wingbench [--socket PATH] stop [RUN]\n"
	      "\n"
	      "Aborts run RUN on the daemon (the one in progress without RUN): its\n"
	      "repetition in flight is kept as aborted, the run marked aborted.\n",
	      f);
}

int wb_cmd_stop(int argc, char **argv, const struct wb_globals *g)
{
	static const struct option options[] = {
		{ "help", no_argument, NULL, 'h' },
		{ 0 },
	};
	json_t *params = NULL, *res = NULL;
	int64_t run = 0, stopped;
	enum wb_store_run_state state;
	wb_error e;
	int c, rc;

	while ((c = getopt_long(argc, argv, ":h", options, NULL)) != -1) {
		if (c == 'h') {
			usage(stdout);
			return WB_EXIT_OK;
		}
		return wb_opt_failed("stop", c, argv);
	}
	if (optind < argc && wb_opt_run_id("RUN", argv[optind++], &run) < 0)
		return WB_EXIT_BAD_INPUT;
	if (wb_opt_no_args("stop", "stop", argc, argv) < 0)
		return WB_EXIT_BAD_INPUT;
	struct wb_client *cl = wb_cmd_connect(g, &rc);
	if (!cl)
		return rc;
	if (run)
		params = json_pack("{s:I}", "run", (json_int_t)run);
	rc = wb_cmd_call(cl, WB_RPC_RUN_STOP, params, &res);
	if (rc == WB_EXIT_OK) {
		if (wb_rpc_run_stop_result_decode(res, &stopped, &state, &e) < 0)
			rc = wb_fail(&e);
		else
			printf("run %" PRId64 ": %s\n", stopped, wb_store_run_state_name(state));
	}
	json_decref(res);
	wb_client_free(cl);
	return rc;
}
