/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * wingbench status: the daemon, its source, the run in progress and the
 * queue, as a table or (--json) as the daemon's status result.
 */
#include <getopt.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <time.h>

#include "client.h"
#include "commands.h"
#include "rpc.h"

static void usage(FILE *f)
{
	fputs("usage: wingbench [--socket PATH] status [--json]\n"
	      "\n"
	      "What the daemon is doing: its source and rig, the run in progress (repetition,\n"
	      "phase, measured frequency, saturation and overrun counts) and the queue.\n"
	      "\n"
	      "  --json   the daemon's status as JSON (schemas/protocol.md)\n",
	      f);
}

#define QUEUE_SHOWN 64

static void print_status(const struct wb_rpc_status *st, const int64_t *queue)
{
	char rig[256], started[32] = "-";

	if (st->started_at_ns) {
		time_t t = (time_t)(st->started_at_ns / 1000000000);
		struct tm tm;
		if (gmtime_r(&t, &tm))
			strftime(started, sizeof(started), "%Y-%m-%d %H:%M:%SZ", &tm);
	}
	printf("daemon        wingbenchd %s, pid %" PRId64 ", since %s\n",
	       wb_report_safe(st->version, rig, sizeof(rig)), st->pid, started);
	printf("source        %s at %g Hz\n", wb_report_safe(st->source_kind, rig, sizeof(rig)),
	       st->rate_hz);
	printf("rig           %s\n", wb_report_safe(st->rig_path, rig, sizeof(rig)));
	printf("clients       %u (notifications dropped: %" PRIu64 ")\n", st->clients,
	       st->notifications_dropped);
	if (st->results_pending)
		printf("results       of %" PRIu64 " run(s) waiting to be written: the database is "
		       "locked by another writer\n",
		       st->results_pending_runs);
	if (st->has_run) {
		const struct wb_rpc_progress *p = &st->run;
		printf("run           %" PRId64 ", repetition %u/%u, %s, %.0f %%\n", p->run, p->rep,
		       p->reps, wb_rpc_phase_name(p->phase), 100 * p->progress);
		if (isfinite(p->measured_freq_hz))
			printf("frequency     %.4f Hz\n", p->measured_freq_hz);
		printf("saturated     %" PRIu64 " samples, overruns %" PRIu64 "\n",
		       p->saturated_samples, p->overruns);
	} else {
		printf("run           none\n");
	}
	printf("queue         ");
	if (st->queue_len == 0)
		printf("empty");
	for (size_t i = 0; i < st->queue_len && i < QUEUE_SHOWN; i++)
		printf("%s%" PRId64, i ? ", " : "", queue[i]);
	if (st->queue_len > QUEUE_SHOWN)
		printf(" and %zu more", st->queue_len - QUEUE_SHOWN);
	putchar('\n');
}

int wb_cmd_status(int argc, char **argv, const struct wb_globals *g)
{
	static const struct option options[] = {
		{ "json", no_argument, NULL, 'j' },
		{ "help", no_argument, NULL, 'h' },
		{ 0 },
	};
	bool json = false;
	json_t *res = NULL;
	struct wb_rpc_status st;
	int64_t queue[QUEUE_SHOWN];
	wb_error e;
	int c, rc;

	while ((c = getopt_long(argc, argv, ":h", options, NULL)) != -1) {
		if (c == 'j') {
			json = true;
			continue;
		}
		if (c == 'h') {
			usage(stdout);
			return WB_EXIT_OK;
		}
		return wb_opt_failed("status", c, argv);
	}
	if (wb_opt_no_args("status", "status", argc, argv) < 0)
		return WB_EXIT_BAD_INPUT;
	struct wb_client *cl = wb_cmd_connect(g, &rc);
	if (!cl)
		return rc;
	rc = wb_cmd_call(cl, WB_RPC_STATUS, NULL, &res);
	if (rc == WB_EXIT_OK) {
		if (json)
			rc = wb_report_json(res);
		else if (wb_rpc_status_decode(res, &st, queue, QUEUE_SHOWN, &e) < 0)
			rc = wb_fail(&e);
		else
			print_status(&st, queue);
	}
	json_decref(res);
	wb_client_free(cl);
	return rc;
}
