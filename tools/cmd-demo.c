/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * wingbench demo: the whole stand in software. A private wingbenchd on the
 * simulated rig in a temporary state folder, a ten-repetition run of
 * Wing8235 with veins [0.5, 0.8] mm at 20 Hz through it, its progress,
 * its results and the comparison; then the daemon is stopped and the
 * folder removed (kept with --keep).
 */
#include <errno.h>
#include <fcntl.h>
#include <ftw.h>
#include <getopt.h>
#include <inttypes.h>
#include <libgen.h>
#include <limits.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "atomicfile.h"
#include "client.h"
#include "clock.h"
#include "commands.h"
#include "number.h"
#include "rpc.h"
#include "simrig.h"

/* The simulated clock's speed: ten repetitions of 5.5 s in about 15 s. */
#define DEFAULT_SPEED 4.0
/* How long the daemon may take to answer after it starts, and to stop. */
#define START_TIMEOUT_MS 10000
#define STOP_TIMEOUT_MS 10000

static const char demo_rig[] =
	"; wingbench demo: the simulated rig (lib/simrig.h), its sensor the\n"
	"; built-in calibration (sim.cal)\n"
	"[daq]\n"
	"source = sim\n"
	"rate_hz = 2000\n"
	"[sensor]\n"
	"calibration = sim.cal\n"
	"[run]\n"
	"tare_s = 0.5\n"
	"settle_s = 3\n"
	"measure_s = 2\n"
	"repetitions = 10\n";

static void usage(FILE *f)
{
	fputs("usage: wingbench demo [--speed X] [--keep]\n"
	      "\n"
	      "Runs the stand in software: a private wingbenchd on the simulated rig in a\n"
	      "temporary folder, a ten-repetition run of Wing8235, veins [0.5, 0.8] mm, at\n"
	      "20 Hz, 45 deg, k 1.282 (each repetition 0.5 s tare, 3 s to lock the motor,\n"
	      "2 s measured), its progress, results and comparison. Then it stops the daemon\n"
	      "and removes the folder. It leaves nothing running.\n"
	      "\n"
	      "  --speed X   the simulated clock's speed over the real one (4)\n"
	      "  --keep      keep the folder (database, traces, rig) and say where\n"
	      "\n"
	      "WINGBENCHD names the daemon's program (default: beside wingbench).\n",
	      f);
}

static volatile sig_atomic_t interrupted;

static void on_signal(int sig)
{
	(void)sig;
	interrupted = 1;
}

/* wingbenchd: $WINGBENCHD, else beside this program (installed), else in
 * the build tree's daemon/ folder, else on the PATH. */
static void find_daemon(char *buf, size_t size)
{
	const char *env = getenv("WINGBENCHD");
	char exe[PATH_MAX];
	ssize_t n;

	if (env && *env) {
		snprintf(buf, size, "%s", env);
		return;
	}
	n = readlink("/proc/self/exe", exe, sizeof(exe) - 1);
	if (n > 0) {
		exe[n] = '\0';
		const char *dir = dirname(exe);
		snprintf(buf, size, "%s/wingbenchd", dir);
		if (access(buf, X_OK) == 0)
			return;
		snprintf(buf, size, "%s/../daemon/wingbenchd", dir);
		if (access(buf, X_OK) == 0)
			return;
	}
	snprintf(buf, size, "wingbenchd");
}

static int remove_entry(const char *path, const struct stat *st, int flag, struct FTW *ftw)
{
	(void)st;
	(void)flag;
	(void)ftw;
	return remove(path) < 0 && errno != ENOENT ? -1 : 0;
}

/* A file of the demo's folder, whole. */
static int write_file(const char *path, const char *text, wb_error *ret_err)
{
	wb_atomic_file *f = wb_atomic_file_open(path, WB_ATOMIC_NOREPLACE, ret_err);

	if (!f)
		return -1;
	fputs(text, wb_atomic_file_stream(f));
	return wb_atomic_file_commit(f, ret_err);
}

/* The daemon's log, when it failed. */
static void show_log(const char *path)
{
	char line[512];
	FILE *f = fopen(path, "r");

	if (!f)
		return;
	while (fgets(line, sizeof(line), f))
		fprintf(stderr, "  %s", line);
	fclose(f);
}

/* Connects once the daemon listens; NULL when it exited or took too long
 * (said). */
static struct wb_client *await_daemon(pid_t pid, const char *sock, const char *log)
{
	int64_t end = wb_clock_ms() + START_TIMEOUT_MS;
	int status;

	while (wb_clock_ms() < end && !interrupted) {
		struct wb_client *c = wb_client_connect(sock, NULL);
		if (c)
			return c;
		if (waitpid(pid, &status, WNOHANG) == pid) {
			wb_errorf("demo: wingbenchd exited before it answered; its log:");
			show_log(log);
			return NULL;
		}
		struct timespec ts = { 0, 50 * 1000000 };
		nanosleep(&ts, NULL);
	}
	if (!interrupted)
		wb_errorf("demo: wingbenchd did not answer within %d s; its log:",
		          START_TIMEOUT_MS / 1000);
	show_log(log);
	return NULL;
}

/* SIGTERM, then waits; SIGKILL when it will not stop. 0 when it ended
 * well. */
static int stop_daemon(pid_t pid, const char *log)
{
	int64_t end = wb_clock_ms() + STOP_TIMEOUT_MS;
	int status;

	kill(pid, SIGTERM);
	while (wb_clock_ms() < end) {
		pid_t w = waitpid(pid, &status, WNOHANG);
		if (w == pid) {
			if (WIFEXITED(status) && WEXITSTATUS(status) == 0)
				return 0;
			wb_errorf("demo: wingbenchd ended with status %d; its log:",
			          WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status));
			show_log(log);
			return -1;
		}
		struct timespec ts = { 0, 20 * 1000000 };
		nanosleep(&ts, NULL);
	}
	kill(pid, SIGKILL);
	waitpid(pid, &status, 0);
	wb_errorf("demo: wingbenchd did not stop within %d s: killed", STOP_TIMEOUT_MS / 1000);
	return -1;
}

/* The demo's run, followed; its results and the comparison printed. */
static int demo_run(struct wb_client *c, const char *db)
{
	json_t *res = NULL;
	struct wb_followed *runs = NULL;
	size_t n = 0;
	int64_t id;
	wb_error e;
	int rc;

	if ((rc = wb_cmd_call(c, WB_RPC_SUBSCRIBE, json_pack("{s:b}", "live", 0), &res)) !=
	    WB_EXIT_OK)
		return rc;
	json_decref(res);
	res = NULL;
	rc = wb_cmd_call(c, WB_RPC_RUN_START,
	                 json_pack("{s:s, s:[f,f], s:f, s:f, s:f, s:f, s:i, s:s}", "wing",
	                           "Wing8235", "veins_mm", 0.5, 0.8, "wing_mass_g", 1.55, "freq_hz",
	                           20.0, "amplitude_deg", 45.0, "k", 1.282, "reps", 10, "operator",
	                           "wingbench demo"),
	                 &res);
	if (rc != WB_EXIT_OK)
		return rc;
	if (wb_rpc_runs_decode(res, &id, 1, &n, &e) < 0) {
		json_decref(res);
		return wb_fail(&e);
	}
	json_decref(res);
	runs = calloc(1, sizeof(*runs));
	if (!runs)
		return WB_EXIT_FAILURE;
	runs[0].run = id;
	n = 1;
	printf("run %" PRId64 ": Wing8235, veins [0.5, 0.8] mm, 20 Hz, 45 deg, k 1.282, "
	       "10 repetitions\n",
	       id);
	fflush(stdout);
	rc = wb_follow(c, &runs, &n, false, WB_FOLLOW_LINE, &interrupted);
	if (!interrupted) {
		putchar('\n');
		int prc = wb_cmd_print_results(c, &runs[0]);
		if (rc == WB_EXIT_OK)
			rc = prc;
	}
	wb_followed_free(runs, n);
	if (rc != WB_EXIT_OK)
		return rc;
	/* The comparison, from the database the daemon wrote. */
	char *args[] = { "compare", "--by", "veins", "--include-sim", NULL };
	struct wb_globals g = { .db_path = db };
	printf("\nwingbench compare --by veins --include-sim (the simulated rig: never a "
	       "measurement)\n\n");
	fflush(stdout);
	optind = 0;
	return wb_cmd_compare(4, args, &g);
}

int wb_cmd_demo(int argc, char **argv, const struct wb_globals *g)
{
	static const struct option options[] = {
		{ "speed", required_argument, NULL, 's' },
		{ "keep", no_argument, NULL, 'k' },
		{ "help", no_argument, NULL, 'h' },
		{ 0 },
	};
	double speed = DEFAULT_SPEED;
	bool keep = false;
	/* Room for the names below after the folder. */
	char dir[PATH_MAX - 64], path[PATH_MAX], rig[PATH_MAX], sock[PATH_MAX], log[PATH_MAX],
		db[PATH_MAX], daemon[PATH_MAX], speed_arg[WB_NUMBER_MAX];
	const char *tmp = getenv("TMPDIR");
	pid_t pid = 0;
	struct wb_client *c = NULL;
	wb_error e;
	int ch, rc = WB_EXIT_FAILURE;

	(void)g;
	while ((ch = getopt_long(argc, argv, ":h", options, NULL)) != -1) {
		switch (ch) {
		case 's':
			if (wb_opt_double("--speed", optarg, &speed) < 0)
				return WB_EXIT_BAD_INPUT;
			if (!(speed >= 0.1 && speed <= 100)) {
				wb_errorf("--speed: expected 0.1 to 100, got \"%s\"", optarg);
				return WB_EXIT_BAD_INPUT;
			}
			break;
		case 'k':
			keep = true;
			break;
		case 'h':
			usage(stdout);
			return WB_EXIT_OK;
		default:
			return wb_opt_failed("demo", ch, argv);
		}
	}
	if (wb_opt_no_args("demo", "demo", argc, argv) < 0)
		return WB_EXIT_BAD_INPUT;

	snprintf(dir, sizeof(dir), "%s/wingbench-demo-XXXXXX", tmp && *tmp ? tmp : "/tmp");
	if (!mkdtemp(dir)) {
		wb_errorf("demo: %s: %s", dir, strerror(errno));
		return WB_EXIT_FAILURE;
	}
	snprintf(rig, sizeof(rig), "%s/rig.ini", dir);
	snprintf(sock, sizeof(sock), "%s/wingbenchd.sock", dir);
	snprintf(log, sizeof(log), "%s/wingbenchd.log", dir);
	snprintf(db, sizeof(db), "%s/wingbench.db", dir);
	snprintf(path, sizeof(path), "%s/sim.cal", dir);
	char *cal = wb_simrig_cal_text();
	if (!cal || write_file(path, cal, &e) < 0 || write_file(rig, demo_rig, &e) < 0) {
		free(cal);
		if (cal)
			wb_fail(&e);
		else
			wb_errorf("demo: %s", strerror(ENOMEM));
		goto out;
	}
	free(cal);

	find_daemon(daemon, sizeof(daemon));
	wb_number_format(speed, speed_arg, sizeof(speed_arg));
	char *dargv[] = { daemon,     "--rig", rig,           "--state-dir", dir,
		          "--socket", sock,    "--sim-speed", speed_arg,     NULL };
	pid_t parent = getpid();
	pid = fork();
	if (pid < 0) {
		wb_errorf("demo: cannot start %s: %s", daemon, strerror(errno));
		pid = 0;
		goto out;
	}
	if (pid == 0) {
		/* The daemon ends with the demo, however the demo ends. */
		int fd = open(log, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
		int nul = open("/dev/null", O_RDONLY | O_CLOEXEC);
		if (fd < 0 || nul < 0 || dup2(nul, STDIN_FILENO) < 0 ||
		    dup2(fd, STDOUT_FILENO) < 0 || dup2(fd, STDERR_FILENO) < 0 ||
		    prctl(PR_SET_PDEATHSIG, SIGTERM) < 0 || getppid() != parent)
			_exit(127);
		execvp(daemon, dargv);
		dprintf(STDERR_FILENO, "wingbench demo: cannot run %s: %s (WINGBENCHD names it)\n",
		        daemon, strerror(errno));
		_exit(127);
	}
	signal(SIGINT, on_signal);
	signal(SIGTERM, on_signal);
	signal(SIGHUP, on_signal);
	printf("wingbench demo: wingbenchd (pid %d) on the simulated rig at %g x real time,\n"
	       "its state in %s\n\n",
	       (int)pid, speed, dir);
	fflush(stdout);
	c = await_daemon(pid, sock, log);
	if (c)
		rc = demo_run(c, db);
out:
	wb_client_free(c);
	if (pid > 0 && stop_daemon(pid, log) < 0 && rc == WB_EXIT_OK)
		rc = WB_EXIT_FAILURE;
	if (interrupted)
		wb_errorf("demo: interrupted");
	if (keep)
		printf("\nthe demo's folder, kept: %s (wingbench --db %s runs)\n", dir, db);
	else if (nftw(dir, remove_entry, 16, FTW_DEPTH | FTW_PHYS) < 0)
		wb_errorf("demo: cannot remove %s: %s", dir, strerror(errno));
	return interrupted ? WB_EXIT_FAILURE : rc;
}
