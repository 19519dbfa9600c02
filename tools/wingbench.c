/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * wingbench: the command-line front end, git-style. main() parses the
 * global options and hands the rest to a subcommand (tools/cmd-*.c).
 */
#include <errno.h>
#include <getopt.h>
#include <malloc.h>
#include <limits.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "commands.h"
#include "config.h"

typedef int (*command_fn)(int argc, char **argv, const struct wb_globals *g);

/* One line a subcommand; the order is that of --help. */
static const struct command {
	const char *name;
	command_fn run;
	const char *summary;
} commands[] = {
	{ "start", wb_cmd_start, "queue a test run (or a sweep) on the daemon; --wait follows it" },
	{ "status", wb_cmd_status, "what the daemon is doing: its source, the run, the queue" },
	{ "watch", wb_cmd_watch, "follow a run as it happens: progress, frequency, live lift" },
	{ "stop", wb_cmd_stop, "abort a run on the daemon (the repetition in flight kept)" },
	{ "demo", wb_cmd_demo, "the whole stand in software: a private daemon, a run, results" },
	{ "import", wb_cmd_import,
	  "store a recorded run (CSV repetitions) and its default analysis" },
	{ "replay", wb_cmd_replay, "analyse a stored run again, after checking its traces" },
	{ "runs", wb_cmd_runs, "list the stored runs, with mean lift +- ci95 and lift per watt" },
	{ "compare", wb_cmd_compare, "compare wing layouts or vein diameters across frequencies" },
	{ "export", wb_cmd_export,
	  "write a stored run's traces as CSV, with its rig and calibration" },
	{ "plot", wb_cmd_plot,
	  "pictures (PNG, SVG) of a run's lift over its cycles, or of a comparison" },
	{ "analyse", wb_cmd_analyse,
	  "analyse one run's CSV repetitions: lift, power, lift per watt, ci95" },
	{ "filter", wb_cmd_filter, "run the columns of a CSV through a Chebyshev II low-pass" },
	{ "linkage", wb_cmd_linkage,
	  "four-bar kinematics: k, swing, transmission angle; or design b, d" },
	{ "calibration", wb_cmd_calibration,
	  "what an ATI calibration file holds: units, matrix, rated loads" },
};

#define N_COMMANDS (sizeof(commands) / sizeof(commands[0]))

static void usage(FILE *f)
{
	fputs("Usage: wingbench [--db PATH] [--socket PATH] COMMAND [ARGS]\n"
	      "       wingbench --help | --version\n"
	      "\n"
	      "Acquisition and analysis for the flapping-wing force test stand.\n"
	      "\n"
	      "Options:\n"
	      "  --db PATH      the results database (default: the daemon's)\n"
	      "  --socket PATH  the daemon's control socket\n"
	      "  -h, --help     this text\n"
	      "  --version      the version\n"
	      "\n"
	      "Commands:\n",
	      f);
	for (size_t i = 0; i < N_COMMANDS; i++)
		fprintf(f, "  %-10s %s\n", commands[i].name, commands[i].summary);
	fputs("\n'wingbench COMMAND --help' tells more about a command.\n", f);
}

static const struct command *find_command(const char *name)
{
	for (size_t i = 0; i < N_COMMANDS; i++)
		if (strcmp(commands[i].name, name) == 0)
			return &commands[i];
	return NULL;
}

int main(int argc, char **argv)
{
	enum { OPT_DB = 0x100, OPT_SOCKET, OPT_VERSION };
	static const struct option options[] = {
		{ "db", required_argument, NULL, OPT_DB },
		{ "socket", required_argument, NULL, OPT_SOCKET },
		{ "help", no_argument, NULL, 'h' },
		{ "version", no_argument, NULL, OPT_VERSION },
		{ 0 },
	};
	struct wb_globals g = { 0 };
	int c;

	/* Traces are tens of megabytes, read one after the other: keep freed
	 * memory for the next one instead of handing it back to the kernel and
	 * faulting it in again (a third of the time of an analysis), and in one
	 * arena for the threads that read them. */
	mallopt(M_MMAP_THRESHOLD, 256 << 20);
	mallopt(M_TRIM_THRESHOLD, 512 << 20);
	mallopt(M_ARENA_MAX, 1);

	opterr = 0;
	/* '+': stop at the subcommand; its options are its own. */
	while ((c = getopt_long(argc, argv, "+:h", options, NULL)) != -1) {
		switch (c) {
		case OPT_DB:
			g.db_path = optarg;
			break;
		case OPT_SOCKET:
			g.socket_path = optarg;
			break;
		case 'h':
			usage(stdout);
			return WB_EXIT_OK;
		case OPT_VERSION:
			printf("wingbench %s\n", WB_VERSION);
			return WB_EXIT_OK;
		default:
			return wb_opt_failed(NULL, c, argv);
		}
	}
	if (optind >= argc) {
		usage(stderr);
		return WB_EXIT_BAD_INPUT;
	}

	const char *name = argv[optind];
	const struct command *cmd = find_command(name);
	if (!cmd) {
		wb_errorf("%s: unknown command (see wingbench --help)", name);
		return WB_EXIT_BAD_INPUT;
	}
	int sub_argc = argc - optind;
	char **sub_argv = argv + optind;
	optind = 0; /* glibc: start afresh, at sub_argv[1] */
	return cmd->run(sub_argc, sub_argv, &g);
}
