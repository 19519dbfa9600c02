/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * The whole daemon on the simulated rig, as a technician's client sees
 * it: starts its own wingbenchd (the build tree's, or --wingbenchd PATH)
 * in a temporary state directory, on a rig file it writes there (the
 * simulated source at 2 kHz, the golden run's calibration and channels,
 * [run] tare_s 0.5, settle_s 3), connects to its socket with lib/client.h,
 * subscribes (live on) and starts one run of one long repetition.
 *
 *   bench-daemon [--wingbenchd PATH] [--seconds S] [--idle-seconds S]
 *                [--seed N] [--golden DIR]
 *                [--sweep | --sweep-only] [--sweep-seconds S]
 *                [--speeds N1,N2,...] [--all]
 *
 * 1. The daemon's CPU time per second of acquisition at 2 kHz x 9
 *    channels: utime + stime of /proc/PID/stat (and the run time of
 *    /proc/PID/task/TID/schedstat, in ns) over a window of S seconds
 *    (default 60) of frames, measured on the live view's frame clock (a
 *    second into the measurement to a second before its end), as % of one
 *    core; per thread too. Before the run, the idle daemon's over
 *    --idle-seconds (default 10) of wall time.
 * 2. The latency from a frame leaving the source to its live point
 *    reaching this client: each live notification's source_ns (when its
 *    newest point's frame left the source, CLOCK_MONOTONIC, daemon/run.c
 *    live_flush) against CLOCK_MONOTONIC here when it is read; p50, p99
 *    and max over the run.
 * 3. With --sweep: for each --sim-speed (default 5, 10, 20, 50, 100, 150,
 *    200, 300, 500, 1000), a new daemon and a run stopped after
 *    --sweep-seconds (default 60) of wall time: whether it held (no
 *    overrun, the run not failed, the frames consumed at the paced rate
 *    within each repetition), up to the first that does not unless --all
 *    (--sweep-only: without 1 and 2).
 *    The settle time grows with the speed (the drive reaches the simulated
 *    motor the main loop's drain of a read late, and at a high speed the
 *    acquisition's reads are whole chunks, 1024 frames). Every
 *    frame is written to a trace: at 1000x, 144 MB/s of disk, removed
 *    after each step.
 *
 * It prints the command that reproduces it and the load average at start
 * and end: on a shared machine the figures are only as good as the load.
 */
#include <errno.h>
#include <fcntl.h>
#include <ftw.h>
#include <inttypes.h>
#include <jansson.h>
#include <math.h>
#include <signal.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <dirent.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "client.h"
#include "rig.h"
#include "rpc.h"
#include "simrig.h"
#include "source.h"
#include "store.h"

#define RATE_HZ 2000.0
#define TARE_S 0.5
#define SETTLE_S 3.0
/* The run.start's measure_s at most (the protocol's limit). */
#define MEASURE_MAX_S 3600.0
/* How long the daemon may take to listen, and to stop. */
#define START_TIMEOUT_MS 10000
#define STOP_TIMEOUT_MS 30000
#define CALL_TIMEOUT_MS 10000
#define TASKS_MAX 64
/* The sweep's settle time: SETTLE_S and this many seconds of frames per
 * unit of speed (0.3 s of wall time). */
#define SWEEP_SETTLE_PER_SPEED_S 0.3

struct options {
	const char *wingbenchd;
	const char *golden;
	double seconds, idle_seconds;
	unsigned long long seed;
	bool sweep, sweep_only, all;
	double sweep_seconds;
	double speeds[32];
	size_t nspeeds;
};

/* The daemon being measured; one at a time. */
static struct daemon {
	pid_t pid;
	char dir[64];
	char sock[128];
	char log[128];
} dmn = { .pid = -1 };

static volatile sig_atomic_t interrupted;

static int64_t mono_ns(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

static void sleep_ms(int ms)
{
	struct timespec ts = { ms / 1000, (long)(ms % 1000) * 1000000 };

	while (nanosleep(&ts, &ts) < 0 && errno == EINTR && !interrupted)
		;
}

static int rm_entry(const char *path, const struct stat *st, int flag, struct FTW *ftw)
{
	(void)st;
	(void)ftw;
	if (flag == FTW_DP) {
		if (rmdir(path) < 0)
			fprintf(stderr, "bench-daemon: %s: %s\n", path, strerror(errno));
		return 0;
	}
	/* Traces are made read-only; unlink needs only the folder's mode.
	 * What cannot go is left, and the walk goes on. */
	if (unlink(path) < 0)
		fprintf(stderr, "bench-daemon: %s: %s\n", path, strerror(errno));
	return 0;
}

/* The daemon's log, for when it did not do what was asked. */
static void print_log(void)
{
	char line[512];
	FILE *f = fopen(dmn.log, "re");

	if (!f)
		return;
	fprintf(stderr, "bench-daemon: wingbenchd's output (%s):\n", dmn.log);
	while (fgets(line, sizeof(line), f))
		fprintf(stderr, "  %s", line);
	fclose(f);
}

/* SIGTERM and the wait for it (SIGKILL after STOP_TIMEOUT_MS): 0 when it
 * exited with status 0. */
static int daemon_stop(void)
{
	int status = 0, ret = -1;

	if (dmn.pid <= 0)
		return 0;
	kill(dmn.pid, SIGTERM);
	for (int64_t t0 = mono_ns(); mono_ns() - t0 < (int64_t)STOP_TIMEOUT_MS * 1000000;) {
		pid_t w = waitpid(dmn.pid, &status, WNOHANG);
		if (w == dmn.pid) {
			ret = WIFEXITED(status) && WEXITSTATUS(status) == 0 ? 0 : -1;
			if (ret < 0) {
				fprintf(stderr,
				        "bench-daemon: wingbenchd (pid %d) ended with %s %d\n",
				        (int)dmn.pid, WIFEXITED(status) ? "status" : "signal",
				        WIFEXITED(status) ? WEXITSTATUS(status) : WTERMSIG(status));
				print_log();
			}
			dmn.pid = -1;
			return ret;
		}
		sleep_ms(20);
	}
	fprintf(stderr, "bench-daemon: wingbenchd (pid %d) did not stop in %d s: killed\n",
	        (int)dmn.pid, STOP_TIMEOUT_MS / 1000);
	kill(dmn.pid, SIGKILL);
	waitpid(dmn.pid, &status, 0);
	dmn.pid = -1;
	return -1;
}

static void daemon_cleanup(void)
{
	daemon_stop();
	if (dmn.dir[0])
		nftw(dmn.dir, rm_entry, 16, FTW_DEPTH | FTW_PHYS);
	dmn.dir[0] = 0;
}

static void on_exit_cleanup(void)
{
	if (dmn.pid > 0) {
		kill(dmn.pid, SIGKILL);
		waitpid(dmn.pid, NULL, 0);
		dmn.pid = -1;
	}
	if (dmn.dir[0])
		nftw(dmn.dir, rm_entry, 16, FTW_DEPTH | FTW_PHYS);
}

static _Noreturn void fail(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
static _Noreturn void fail(const char *fmt, ...)
{
	va_list ap;

	fputs("bench-daemon: ", stderr);
	va_start(ap, fmt);
	vfprintf(stderr, fmt, ap);
	va_end(ap);
	fputc('\n', stderr);
	if (dmn.pid > 0) {
		int status;
		/* Did it end by itself, or was it killed? */
		if (waitpid(dmn.pid, &status, WNOHANG) == dmn.pid) {
			fprintf(stderr, "bench-daemon: wingbenchd (pid %d) had ended: %s %d\n",
			        (int)dmn.pid, WIFEXITED(status) ? "exit status" : "signal",
			        WIFEXITED(status) ? WEXITSTATUS(status) : WTERMSIG(status));
			dmn.pid = -1;
		}
		print_log();
	}
	exit(1);
}

static void fail_err(const char *what, const wb_error *e)
{
	char buf[WB_ERROR_FILE_MAX + WB_ERROR_FIELD_MAX + WB_ERROR_MESSAGE_MAX + 16];

	wb_error_format(e, buf, sizeof(buf));
	fail("%s: %s", what, buf);
}

static void on_signal(int sig)
{
	(void)sig;
	interrupted = 1;
}

/* ---- the machine ------------------------------------------------------ */

static void print_loadavg(const char *when)
{
	char buf[128] = "";
	FILE *f = fopen("/proc/loadavg", "re");

	if (f) {
		if (!fgets(buf, sizeof(buf), f))
			buf[0] = 0;
		fclose(f);
	}
	buf[strcspn(buf, "\n")] = 0;
	printf("load average at %s: %s\n", when, buf);
	fflush(stdout);
}

static void print_machine(void)
{
	char line[256], model[256] = "?";
	FILE *f = fopen("/proc/cpuinfo", "re");

	while (f && fgets(line, sizeof(line), f)) {
		char *colon = strchr(line, ':');
		if (strncmp(line, "model name", 10) == 0 && colon) {
			snprintf(model, sizeof(model), "%s", colon + 2);
			model[strcspn(model, "\n")] = 0;
			break;
		}
	}
	if (f)
		fclose(f);
	printf("machine: %ld cores online, %s\n", sysconf(_SC_NPROCESSORS_ONLN), model);
}

/* ---- CPU time from /proc ---------------------------------------------- */

/* One task's, or the process's, CPU time. */
struct cpu {
	pid_t tid;
	uint64_t ticks;    /* utime + stime, clock ticks */
	uint64_t run_ns;   /* schedstat's time on a CPU; the tasks' summed for a process */
	uint64_t switches; /* context switches, voluntary and not (a task's only) */
};

/* A sample of the process and of each of its tasks. */
struct cpu_sample {
	int64_t wall_ns;
	struct cpu proc;
	struct cpu task[TASKS_MAX];
	size_t ntasks;
};

/* utime + stime (fields 14 and 15) of a stat file, or -1. */
static int read_stat_ticks(const char *path, uint64_t *ret)
{
	char buf[1024];
	unsigned long long ut, st;
	FILE *f = fopen(path, "re");
	size_t n;

	if (!f)
		return -1;
	n = fread(buf, 1, sizeof(buf) - 1, f);
	fclose(f);
	buf[n] = 0;
	/* The name, field 2, is in parentheses and may hold anything. */
	char *p = strrchr(buf, ')');
	if (!p ||
	    sscanf(p + 1, " %*c %*d %*d %*d %*d %*d %*u %*u %*u %*u %*u %llu %llu", &ut, &st) != 2)
		return -1;
	*ret = ut + st;
	return 0;
}

static int read_schedstat_ns(const char *path, uint64_t *ret)
{
	unsigned long long ns;
	FILE *f = fopen(path, "re");
	int n;

	if (!f)
		return -1;
	n = fscanf(f, "%llu", &ns);
	fclose(f);
	if (n != 1)
		return -1;
	*ret = ns;
	return 0;
}

/* A task's context switches from its status file: how often it slept
 * and woke. */
static uint64_t read_switches(const char *path)
{
	char line[128];
	unsigned long long n, sum = 0;
	FILE *f = fopen(path, "re");

	while (f && fgets(line, sizeof(line), f))
		if (sscanf(line, "voluntary_ctxt_switches: %llu", &n) == 1 ||
		    sscanf(line, "nonvoluntary_ctxt_switches: %llu", &n) == 1)
			sum += n;
	if (f)
		fclose(f);
	return sum;
}

static void cpu_sample(pid_t pid, struct cpu_sample *s)
{
	char path[96];
	struct dirent *de;
	DIR *d;

	memset(s, 0, sizeof(*s));
	s->wall_ns = mono_ns();
	s->proc.tid = pid;
	snprintf(path, sizeof(path), "/proc/%d/stat", (int)pid);
	if (read_stat_ticks(path, &s->proc.ticks) < 0)
		fail("%s: cannot read the daemon's CPU time (has it gone?)", path);
	snprintf(path, sizeof(path), "/proc/%d/task", (int)pid);
	d = opendir(path);
	if (!d)
		fail("%s: %s", path, strerror(errno));
	while ((de = readdir(d)) && s->ntasks < TASKS_MAX) {
		struct cpu *t = &s->task[s->ntasks];
		char tp[160];
		if (de->d_name[0] == '.')
			continue;
		t->tid = (pid_t)atoi(de->d_name);
		snprintf(tp, sizeof(tp), "%s/%d/stat", path, (int)t->tid);
		if (read_stat_ticks(tp, &t->ticks) < 0)
			continue; /* ended between readdir and here */
		snprintf(tp, sizeof(tp), "%s/%d/schedstat", path, (int)t->tid);
		if (read_schedstat_ns(tp, &t->run_ns) < 0)
			t->run_ns = 0;
		snprintf(tp, sizeof(tp), "%s/%d/status", path, (int)t->tid);
		t->switches = read_switches(tp);
		s->proc.run_ns += t->run_ns;
		s->ntasks++;
	}
	closedir(d);
}

static const struct cpu *cpu_task(const struct cpu_sample *s, pid_t tid)
{
	for (size_t i = 0; i < s->ntasks; i++)
		if (s->task[i].tid == tid)
			return &s->task[i];
	return NULL;
}

/* What one task did between a and b, per second of per_s, in % of a
 * core: by its ticks and by its run time. */
static void cpu_percent(const struct cpu *a, const struct cpu *b, double per_s,
                        double *ret_ticks_pct, double *ret_ns_pct)
{
	double tick_s = 1.0 / (double)sysconf(_SC_CLK_TCK);

	*ret_ticks_pct = (double)(b->ticks - a->ticks) * tick_s / per_s * 100;
	*ret_ns_pct = (double)(b->run_ns - a->run_ns) * 1e-9 / per_s * 100;
}

/* The process and each thread that lived through both samples: the
 * thread that is not the main one during a repetition is the
 * acquisition thread when it is the only one (wingbenchd names none; the
 * analysis worker starts only after the last repetition). */
static void print_cpu(const char *what, const struct cpu_sample *a, const struct cpu_sample *b,
                      double per_s, const char *per_what, bool running)
{
	double tp, np;
	size_t others = 0;

	cpu_percent(&a->proc, &b->proc, per_s, &tp, &np);
	printf("%s: %.3f %% of one core (utime+stime, %" PRIu64 " ticks of %ld Hz over %.2f %s); "
	       "%.3f %% by schedstat run time\n",
	       what, tp, b->proc.ticks - a->proc.ticks, sysconf(_SC_CLK_TCK), per_s, per_what, np);
	for (size_t i = 0; i < b->ntasks; i++)
		if (b->task[i].tid != b->proc.tid && cpu_task(a, b->task[i].tid))
			others++;
	for (size_t i = 0; i < b->ntasks; i++) {
		const struct cpu *tb = &b->task[i], *ta = cpu_task(a, tb->tid);
		const char *name = tb->tid == b->proc.tid   ? "main loop"
		                   : running && others == 1 ? "acquisition thread"
		                                            : "other thread";
		if (!ta)
			continue;
		cpu_percent(ta, tb, per_s, &tp, &np);
		printf("  tid %-7d %-18s %.3f %% (ticks)  %.3f %% (schedstat)  %.0f wake-ups/s\n",
		       (int)tb->tid, name, tp, np,
		       (double)(tb->switches - ta->switches) /
		               ((double)(b->wall_ns - a->wall_ns) * 1e-9));
	}
	fflush(stdout);
}

/* ---- the daemon ------------------------------------------------------- */

static void copy_file(const char *from, const char *to)
{
	char buf[8192];
	FILE *in = fopen(from, "re"), *out;
	size_t n;

	if (!in)
		fail("%s: %s", from, strerror(errno));
	out = fopen(to, "we");
	if (!out)
		fail("%s: %s", to, strerror(errno));
	while ((n = fread(buf, 1, sizeof(buf), in)) > 0)
		if (fwrite(buf, 1, n, out) != n)
			fail("%s: %s", to, strerror(errno));
	if (ferror(in))
		fail("%s: %s", from, strerror(errno));
	fclose(in);
	if (fclose(out) != 0)
		fail("%s: %s", to, strerror(errno));
}

/* The golden run's rig (its channels, sensor, power, trigger and filter),
 * on the simulated source. */
static void write_rig(const char *path)
{
	FILE *f = fopen(path, "we");

	if (!f)
		fail("%s: %s", path, strerror(errno));
	fprintf(f,
	        "# written by bench-daemon: the golden run's rig on the simulated source\n"
	        "[daq]\nsource = sim\nrate_hz = %g\n"
	        "[channels]\ngauges = 0,1,2,3,4,5\nmotor_voltage = 6\nshunt = 7\ntrigger = 8\n"
	        "[sensor]\ncalibration = FT90017.cal\nlift_axis = Fz\nlift_sign = 1\n"
	        "[power]\nshunt_ohm = 0.1\nshunt_gain = 20.0\n"
	        "[trigger]\nthreshold_v = 2.5\n"
	        "[run]\ntare_s = %g\nsettle_s = %g\nmeasure_s = 4.0\nrepetitions = 1\n"
	        "[filter]\norder = 4\natten_db = 40\ncutoff_mult = 8\n",
	        RATE_HZ, TARE_S, SETTLE_S);
	if (fclose(f) != 0)
		fail("%s: %s", path, strerror(errno));
}

/* A new daemon at speed in a new state directory, and a client of it. */
static wb_client *daemon_start(const struct options *o, double speed)
{
	char rig[96], cal[96], speed_s[32], seed_s[32];
	wb_error err;

	snprintf(dmn.dir, sizeof(dmn.dir), "/tmp/bench-daemon.XXXXXX");
	if (!mkdtemp(dmn.dir)) {
		dmn.dir[0] = 0;
		fail("mkdtemp: %s", strerror(errno));
	}
	snprintf(rig, sizeof(rig), "%s/rig.ini", dmn.dir);
	snprintf(cal, sizeof(cal), "%s/FT90017.cal", dmn.dir);
	snprintf(dmn.sock, sizeof(dmn.sock), "%s/sock", dmn.dir);
	snprintf(dmn.log, sizeof(dmn.log), "%s/wingbenchd.log", dmn.dir);
	snprintf(speed_s, sizeof(speed_s), "%g", speed);
	snprintf(seed_s, sizeof(seed_s), "%llu", o->seed);
	write_rig(rig);
	{
		char from[4096];
		snprintf(from, sizeof(from), "%s/FT90017.cal", o->golden);
		copy_file(from, cal);
	}
	char *argv[] = { (char *)o->wingbenchd,
		         "--rig",
		         rig,
		         "--state-dir",
		         dmn.dir,
		         "--socket",
		         dmn.sock,
		         "--sim-speed",
		         speed_s,
		         "--seed",
		         seed_s,
		         NULL };
	printf("  $");
	for (char **a = argv; *a; a++)
		printf(" %s", *a);
	printf("\n");
	fflush(stdout);

	dmn.pid = fork();
	if (dmn.pid < 0)
		fail("fork: %s", strerror(errno));
	if (dmn.pid == 0) {
		int fd = open(dmn.log, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
		if (fd >= 0) {
			dup2(fd, STDOUT_FILENO);
			dup2(fd, STDERR_FILENO);
		}
		/* Not systemd's: no notify socket to write to. */
		unsetenv("NOTIFY_SOCKET");
		unsetenv("LISTEN_FDS");
		unsetenv("LISTEN_PID");
		execv(argv[0], argv);
		fprintf(stderr, "bench-daemon: %s: %s\n", argv[0], strerror(errno));
		_exit(127);
	}
	for (int64_t t0 = mono_ns();;) {
		wb_client *c = wb_client_connect(dmn.sock, &err);
		if (c)
			return c;
		if (waitpid(dmn.pid, NULL, WNOHANG) == dmn.pid) {
			dmn.pid = -1;
			print_log();
			fail("wingbenchd ended before it listened on %s", dmn.sock);
		}
		if (mono_ns() - t0 > (int64_t)START_TIMEOUT_MS * 1000000)
			fail_err("wingbenchd did not listen in time", &err);
		sleep_ms(20);
	}
}

static json_t *call(wb_client *c, enum wb_rpc_method m, json_t *params)
{
	json_t *res = NULL;
	wb_error err;

	if (wb_client_call(c, m, params, CALL_TIMEOUT_MS, &res, &err) < 0)
		fail_err(wb_rpc_method_name(m), &err);
	return res;
}

static void subscribe(wb_client *c)
{
	json_decref(call(c, WB_RPC_SUBSCRIBE, json_pack("{s:b}", "live", 1)));
}

/* One run of reps repetitions of settle_s and measure_s: its id. */
static int64_t run_start(wb_client *c, unsigned reps, double settle_s, double measure_s)
{
	json_t *res = call(c, WB_RPC_RUN_START,
	                   json_pack("{s:s, s:[f,f], s:f, s:f, s:f, s:i, s:f, s:f, s:s}", "wing",
	                             "Wing8235", "veins_mm", 0.5, 0.8, "freq_hz", 20.0,
	                             "amplitude_deg", 45.0, "k", 1.282, "reps", (int)reps,
	                             "settle_s", settle_s, "measure_s", measure_s, "operator",
	                             "bench-daemon"));
	int64_t id;
	size_t n;
	wb_error err;

	if (wb_rpc_runs_decode(res, &id, 1, &n, &err) < 0)
		fail_err("run.start", &err);
	json_decref(res);
	return id;
}

/* ---- notifications ---------------------------------------------------- */

/* What the notifications said about one run. */
struct watch {
	int64_t run;
	bool ended;
	enum wb_store_run_state state;
	char reason[256];
	struct wb_rpc_progress progress; /* the last rep.progress */
	uint64_t overruns_max;
	uint64_t dropped; /* notifications the daemon dropped for us */
	/* rep.progress notifications lib/rpc.h's decoder refused, the first's
	 * reason. */
	unsigned bad_progress;
	char bad_progress_why[WB_ERROR_FIELD_MAX + WB_ERROR_MESSAGE_MAX + 8];
	/* The last live block: received when, its newest point. */
	int64_t live_recv_ns, live_source_ns;
	double live_t_s;
};

enum event { EV_NONE, EV_LIVE, EV_PROGRESS, EV_ENDED };

/* Waits up to timeout_ms for one notification and notes it in *w. */
static enum event next_event(wb_client *c, struct watch *w, int timeout_ms)
{
	struct wb_rpc_reply rep;
	enum event ev = EV_NONE;
	wb_error err;
	int r = wb_client_next(c, timeout_ms, &rep, &err);
	int64_t t = mono_ns();

	if (r == -ETIMEDOUT)
		return EV_NONE;
	if (r < 0)
		fail_err("the daemon's notifications", &err);
	if (rep.notify == WB_RPC_NOTIFY_LIVE) {
		static struct wb_rpc_live l;
		const json_t *src = json_object_get(rep.params, "source_ns");
		if (wb_rpc_live_decode(rep.params, &l, &err) < 0)
			fail_err("live", &err);
		if (l.run == w->run && l.n > 0) {
			if (!json_is_integer(src))
				fail("live: no source_ns in the notification (is wingbenchd older than "
				     "this benchmark?)");
			w->live_recv_ns = t;
			w->live_source_ns = (int64_t)json_integer_value(src);
			w->live_t_s = l.t_s[l.n - 1];
			ev = EV_LIVE;
		}
	} else if (rep.notify == WB_RPC_NOTIFY_REP_PROGRESS) {
		struct wb_rpc_progress p;
		if (wb_rpc_rep_progress_decode(rep.params, &p, &err) < 0) {
			/* Noted, not fatal: the run goes on. */
			if (!w->bad_progress++)
				wb_error_format(&err, w->bad_progress_why,
				                sizeof(w->bad_progress_why));
		} else if (p.run == w->run) {
			w->progress = p;
			if (p.overruns > w->overruns_max)
				w->overruns_max = p.overruns;
			ev = EV_PROGRESS;
		}
	} else if (rep.notify == WB_RPC_NOTIFY_RUN_STATE) {
		struct wb_rpc_run_state s;
		if (wb_rpc_run_state_decode(rep.params, &s, &err) < 0)
			fail_err("run.state", &err);
		if (s.run == w->run && s.state != WB_STORE_RUN_QUEUED &&
		    s.state != WB_STORE_RUN_RUNNING) {
			w->ended = true;
			w->state = s.state;
			snprintf(w->reason, sizeof(w->reason), "%s", s.reason ? s.reason : "");
			ev = EV_ENDED;
		}
	} else if (rep.notify == WB_RPC_NOTIFY_DROPPED) {
		uint64_t n;
		if (wb_rpc_dropped_decode(rep.params, &n, &err) == 0)
			w->dropped += n;
	}
	wb_rpc_reply_clear(&rep);
	return ev;
}

/* ---- 1 and 2: CPU and latency at 2 kHz --------------------------------- */

static double thread_cpu_s(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
	return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

/*
 * The simulated stand's own work: the same rig's source in this process,
 * unpaced (speed 0), read as the daemon reads it (1024 frames at most)
 * for frames_s seconds of frames. What of the acquisition thread's CPU
 * the stand's model takes, which a Comedi source does not have; CPU
 * seconds per second of frames.
 */
static double sim_model_cost(const char *rig_path, double frames_s, unsigned long long seed)
{
	static double buf[1024 * WB_SOURCE_CHANNELS];
	const struct wb_source_run run = {
		.wing = "Wing8235",
		.inner_mm = 0.5,
		.outer_mm = 0.8,
		.mass_g = (double)NAN,
		.amplitude_deg = 45,
		.k = 1.282,
		.seed = seed + 1,
	};
	const struct wb_simrig_config cfg = { .rate_hz = RATE_HZ, .amplitude_deg = 45, .k = 1.282 };
	struct wb_simrig_truth steady;
	wb_error err;
	wb_rig *rig = wb_rig_read_file(rig_path, &err);
	wb_source *src = rig ? wb_source_new(rig, 0, &err) : NULL;

	if (!src || wb_source_prepare(src, &run, &err) < 0 ||
	    wb_simrig_steady_truth(&cfg, 20, &steady, &err) < 0 || wb_source_start(src, &err) < 0 ||
	    wb_source_set_drive(src, steady.mean_drive_v, &err) < 0)
		fail_err("the simulated source", &err);
	const uint64_t want = (uint64_t)(frames_s * RATE_HZ);
	uint64_t got = 0, first;
	const double c0 = thread_cpu_s();
	while (got < want) {
		ssize_t n = wb_source_read(src, buf, 1024, 100, &first);
		if (n < 0)
			fail("the simulated source: %s", strerror((int)-n));
		got += (uint64_t)n;
	}
	const double cpu = thread_cpu_s() - c0;
	wb_source_stop(src);
	wb_source_free(src);
	wb_rig_free(rig);
	return cpu / ((double)got / RATE_HZ);
}

static int cmp_i64(const void *a, const void *b)
{
	int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;

	return (x > y) - (x < y);
}

/* The nearest-rank percentile of n sorted values. */
static int64_t percentile(const int64_t *v, size_t n, double p)
{
	size_t k = (size_t)ceil(p / 100 * (double)n);

	return v[k ? k - 1 : 0];
}

/* The repetitions' overruns and samples as run.get has them. */
static void print_run_get(wb_client *c, int64_t run)
{
	json_t *res = call(c, WB_RPC_RUN_GET, json_pack("{s:I}", "run", (json_int_t)run));
	json_t *reps = json_object_get(res, "repetitions"), *rep;
	size_t i;

	json_array_foreach (reps, i, rep) {
		printf("  run.get: repetition %lld: %lld samples, %lld overruns, %lld saturated\n",
		       (long long)json_integer_value(json_object_get(rep, "rep")),
		       (long long)json_integer_value(json_object_get(rep, "samples")),
		       (long long)json_integer_value(json_object_get(rep, "overruns")),
		       (long long)json_integer_value(json_object_get(rep, "saturated_samples")));
	}
	json_decref(res);
}

static bool bench_realtime(const struct options *o)
{
	struct cpu_sample idle0, idle1, w0, w1;
	struct watch w = { 0 };
	int64_t *lat = NULL;
	size_t nlat = 0, caplat = 0;
	double t_start = 0, t_end = 0;
	bool in_window = false, window_done = false;
	/* The window on the frame clock: a second into the measurement. */
	const double from_s = TARE_S + SETTLE_S + 1, to_s = from_s + o->seconds;

	printf("\n1, 2. the daemon at 2 kHz x 9 channels, --sim-speed 1\n");
	wb_client *c = daemon_start(o, 1);

	/* Idle: listening, no run. */
	sleep_ms(1000);
	cpu_sample(dmn.pid, &idle0);
	sleep_ms((int)(o->idle_seconds * 1000));
	cpu_sample(dmn.pid, &idle1);
	print_cpu("idle daemon (no run)", &idle0, &idle1,
	          (double)(idle1.wall_ns - idle0.wall_ns) * 1e-9, "s of wall time", false);

	subscribe(c);
	w.run = run_start(c, 1, SETTLE_S, o->seconds + 2);
	printf("run %" PRId64 ": 1 repetition, tare %g s, settle %g s, measure %g s; CPU window "
	       "%.1f s to %.1f s of the repetition's frames\n",
	       w.run, TARE_S, SETTLE_S, o->seconds + 2, from_s, to_s);
	fflush(stdout);

	const int64_t deadline = mono_ns() + (int64_t)((o->seconds + 300) * 1e9);
	while (!w.ended && !interrupted && mono_ns() < deadline) {
		if (next_event(c, &w, 1000) != EV_LIVE)
			continue;
		if (nlat == caplat) {
			caplat = caplat ? 2 * caplat : 1024;
			lat = realloc(lat, caplat * sizeof(*lat));
			if (!lat)
				fail("out of memory");
		}
		lat[nlat++] = w.live_recv_ns - w.live_source_ns;
		if (!in_window && !window_done && w.live_t_s >= from_s) {
			cpu_sample(dmn.pid, &w0);
			t_start = w.live_t_s;
			in_window = true;
		} else if (in_window && w.live_t_s >= to_s) {
			cpu_sample(dmn.pid, &w1);
			t_end = w.live_t_s;
			in_window = false;
			window_done = true;
		}
	}
	if (interrupted)
		fail("interrupted");
	if (!w.ended)
		fail("run %" PRId64 " did not end in time", w.run);
	printf("run %" PRId64 ": %s%s%s; overruns %" PRIu64 ", notifications dropped %" PRIu64 "\n",
	       w.run, wb_store_run_state_name(w.state), w.reason[0] ? ": " : "", w.reason,
	       w.overruns_max, w.dropped);
	if (w.bad_progress)
		printf("  %u rep.progress notifications did not decode, the first: %s\n",
		       w.bad_progress, w.bad_progress_why);
	print_run_get(c, w.run);
	if (!window_done)
		fail("the run ended before the CPU window was whole");

	const double acquired_s = t_end - t_start,
		     wall_s = (double)(w1.wall_ns - w0.wall_ns) * 1e-9;
	printf("window: %.2f s of frames in %.2f s of wall time\n", acquired_s, wall_s);
	print_cpu("daemon CPU per second of acquisition", &w0, &w1, acquired_s, "s of frames",
	          true);
	double tp, np;
	cpu_percent(&w0.proc, &w1.proc, acquired_s, &tp, &np);
	printf("=> CPU: %.3f %% of one core per second of acquisition at 2 kHz x 9 channels "
	       "(target below 0.5 %%): %s\n",
	       tp, tp < 0.5 ? "met" : "NOT met");

	qsort(lat, nlat, sizeof(*lat), cmp_i64);
	if (nlat == 0)
		fail("no live notification came");
	const double p50 = (double)percentile(lat, nlat, 50) * 1e-6,
		     p99 = (double)percentile(lat, nlat, 99) * 1e-6,
		     mx = (double)lat[nlat - 1] * 1e-6, mn = (double)lat[0] * 1e-6;
	printf("latency, source to client, over %zu live notifications: min %.2f ms, p50 %.2f ms, "
	       "p99 %.2f ms, max %.2f ms\n",
	       nlat, mn, p50, p99, mx);
	printf("=> latency p99 %.2f ms (target below 50 ms): %s\n", p99,
	       p99 < 50 ? "met" : "NOT met");
	free(lat);
	wb_client_free(c);
	bool ok = daemon_stop() == 0;

	/* How much of it is the simulated stand. */
	char rig[96];
	snprintf(rig, sizeof(rig), "%s/rig.ini", dmn.dir);
	const double model_pct = sim_model_cost(rig, acquired_s, o->seed) * 100;
	printf("the simulated stand's model alone (this process, unpaced, the same %.0f s of "
	       "frames): %.3f %% of one core per second of frames\n",
	       acquired_s, model_pct);
	printf("=> the daemon less the stand's model: %.3f %% of one core per second of "
	       "acquisition\n",
	       tp - model_pct);
	daemon_cleanup();
	return ok && w.state == WB_STORE_RUN_DONE;
}

/* ---- 3: the highest --sim-speed --------------------------------------- */

struct step {
	bool held;
	double ratio;    /* frames consumed in repetitions / paced frames */
	double cpu_pct;  /* the daemon's, of one core, over the wall time */
	double frames_s; /* frames a second consumed, per channel */
	uint64_t overruns;
	bool overrun; /* it failed on an overrun (not the lock, say) */
	/* Frames the ring dropped (run.get's overruns of the repetitions):
	 * the main loop fell behind, not the acquisition thread. */
	int64_t ring_dropped;
	double settle_s;
	char why[300];
};

static struct step sweep_step(const struct options *o, double speed)
{
	struct step st = { 0 };
	struct watch w = { 0 };
	struct cpu_sample c0, c1;
	/* Each repetition's frames and wall time, from its first rep.progress
	 * to its last: the gaps between repetitions (the trace closed, the
	 * source restarted) are not the source's pace. */
	unsigned cur_rep = 0;
	double rep_f0 = 0, rep_f1 = 0, frames = 0, wall = 0;
	int64_t rep_t0 = 0, rep_t1 = 0;

	wb_client *c = daemon_start(o, speed);
	subscribe(c);
	/* Enough frames for the step, in repetitions of at most an hour. */
	double need_s = speed * (o->sweep_seconds + 10);
	unsigned reps = (unsigned)ceil(need_s / MEASURE_MAX_S);
	double measure_s = need_s > MEASURE_MAX_S ? MEASURE_MAX_S : need_s;
	/* The drive reaches the simulated motor a drain of the ring late,
	 * more frames the faster: the lock needs a settle time that grows
	 * with the speed. */
	double settle_s = fmin(600, SETTLE_S + SWEEP_SETTLE_PER_SPEED_S * speed);
	double total_n = ceil((TARE_S + settle_s + measure_s) * RATE_HZ);
	st.settle_s = settle_s;
	w.run = run_start(c, reps, settle_s, measure_s);
	cpu_sample(dmn.pid, &c0);

	const int64_t end = c0.wall_ns + (int64_t)(o->sweep_seconds * 1e9);
	while (!w.ended && !interrupted && mono_ns() < end) {
		/* Not the live view's latency: above speed 1 its source_ns
		 * counts frames at the nominal rate. */
		if (next_event(c, &w, 200) != EV_PROGRESS)
			continue;
		double f = w.progress.progress * total_n;
		if (w.progress.rep != cur_rep) {
			frames += rep_f1 - rep_f0;
			wall += (double)(rep_t1 - rep_t0) * 1e-9;
			cur_rep = w.progress.rep;
			rep_f0 = f;
			rep_t0 = mono_ns();
		}
		rep_f1 = f;
		rep_t1 = mono_ns();
	}
	frames += rep_f1 - rep_f0;
	wall += (double)(rep_t1 - rep_t0) * 1e-9;
	cpu_sample(dmn.pid, &c1);
	if (interrupted)
		fail("interrupted");
	const double elapsed = (double)(c1.wall_ns - c0.wall_ns) * 1e-9;
	/* Not from a few ticks: nan when the run failed at once. */
	st.cpu_pct = elapsed < 1 ? (double)NAN
	                         : (double)(c1.proc.ticks - c0.proc.ticks) /
	                                   (double)sysconf(_SC_CLK_TCK) / elapsed * 100;
	st.frames_s = wall > 0 ? frames / wall : 0;
	st.ratio = st.frames_s / (RATE_HZ * speed);
	st.overruns = w.overruns_max;
	st.overrun = w.overruns_max > 0 || strstr(w.reason, "overrun");
	if (w.ended) {
		snprintf(st.why, sizeof(st.why), "run %s after %.1f s: %s",
		         wb_store_run_state_name(w.state), elapsed, w.reason);
		json_t *res = call(c, WB_RPC_RUN_GET, json_pack("{s:I}", "run", (json_int_t)w.run));
		json_t *reps_j = json_object_get(res, "repetitions"), *rj;
		size_t k;
		json_array_foreach (reps_j, k, rj) {
			st.ring_dropped += json_integer_value(json_object_get(rj, "overruns"));
		}
		json_decref(res);
	} else {
		json_t *res = NULL;
		wb_error err;
		/* It may have ended since: -EALREADY is fine. */
		int r = wb_client_call(c, WB_RPC_RUN_STOP,
		                       json_pack("{s:I}", "run", (json_int_t)w.run),
		                       CALL_TIMEOUT_MS, &res, &err);
		json_decref(res);
		if (r < 0 && r != -EALREADY)
			fail_err("run.stop", &err);
		if (w.overruns_max)
			snprintf(st.why, sizeof(st.why), "%" PRIu64 " overruns", w.overruns_max);
		else if (st.ratio < 0.99)
			snprintf(st.why, sizeof(st.why), "consumed %.1f %% of the paced frames",
			         st.ratio * 100);
		else
			st.held = true;
	}
	wb_client_free(c);
	if (daemon_stop() < 0 && st.held) {
		st.held = false;
		snprintf(st.why, sizeof(st.why), "wingbenchd did not stop cleanly");
	}
	daemon_cleanup();
	return st;
}

static void bench_sweep(const struct options *o)
{
	double best = 0;
	struct step first_lost = { 0 };
	double first_lost_speed = 0;

	printf("\n3. the highest --sim-speed held for %g s (a new daemon each, live on, every frame "
	       "to a trace)\n",
	       o->sweep_seconds);
	for (size_t i = 0; i < o->nspeeds && !interrupted; i++) {
		const double s = o->speeds[i];
		struct step st = sweep_step(o, s);
		printf("  --sim-speed %-5g %8.0f Hz x 9 ch, settle %g s: %-4s  %9.0f frames/s in "
		       "repetitions (%.1f %%)  daemon cpu %5.1f %% of a core  overruns %" PRIu64
		       "%s%s\n",
		       s, s * RATE_HZ, st.settle_s, st.held ? "held" : "LOST", st.frames_s,
		       st.ratio * 100, st.cpu_pct, st.overruns, st.why[0] ? "  " : "", st.why);
		if (st.overrun)
			printf("    the ring dropped %" PRId64 " frames: %s\n", st.ring_dropped,
			       st.ring_dropped ? "the main loop fell a whole ring behind"
			                       : "none: the acquisition thread fell behind the "
			                         "source's buffer (EPIPE)");
		print_loadavg("this step's end");
		if (st.held && s > best)
			best = s;
		if (!st.held && !first_lost_speed) {
			first_lost = st;
			first_lost_speed = s;
		}
		if (!st.held && !o->all)
			break;
	}
	printf("=> highest --sim-speed held: %g (%.0f Hz per channel x 9 channels)\n", best,
	       best * RATE_HZ);
	if (first_lost_speed)
		printf("   the first not held, %g, %s\n", first_lost_speed,
		       first_lost.overrun
		               ? "on an overrun"
		               : "not on an overrun (the daemon's throughput is not what "
		                 "ended it)");
}

/* ---- main -------------------------------------------------------------- */

static void usage(FILE *f)
{
	fputs("usage: bench-daemon [--wingbenchd PATH] [--seconds S] [--idle-seconds S]\n"
	      "                    [--seed N] [--golden DIR]\n"
	      "                    [--sweep | --sweep-only] [--sweep-seconds S]\n"
	      "                    [--speeds N1,N2,...] [--all]\n",
	      f);
}

static double parse_seconds(const char *opt, const char *s)
{
	char *end;
	double v = strtod(s, &end);

	if (*end || end == s || !(v > 0 && v <= 3000)) {
		fprintf(stderr,
		        "bench-daemon: %s: expected seconds above 0, at most 3000, got \"%s\"\n",
		        opt, s);
		exit(2);
	}
	return v;
}

int main(int argc, char **argv)
{
	struct options o = {
		.wingbenchd = WB_WINGBENCHD,
		.golden = WB_GOLDEN_RUN,
		.seconds = 60,
		.idle_seconds = 10,
		.seed = 1,
		.sweep_seconds = 60,
		.speeds = { 5, 10, 20, 50, 100, 150, 200, 300, 500, 1000 },
		.nspeeds = 10,
	};
	char *end;

	for (int i = 1; i < argc; i++) {
		const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
		if (strcmp(a, "--sweep") == 0) {
			o.sweep = true;
		} else if (strcmp(a, "--sweep-only") == 0) {
			o.sweep = o.sweep_only = true;
		} else if (strcmp(a, "--all") == 0) {
			o.all = true;
		} else if (strcmp(a, "--help") == 0) {
			usage(stdout);
			return 0;
		} else if (!v) {
			usage(stderr);
			return 2;
		} else if (strcmp(a, "--wingbenchd") == 0) {
			o.wingbenchd = argv[++i];
		} else if (strcmp(a, "--golden") == 0) {
			o.golden = argv[++i];
		} else if (strcmp(a, "--seconds") == 0) {
			o.seconds = parse_seconds(a, argv[++i]);
		} else if (strcmp(a, "--idle-seconds") == 0) {
			o.idle_seconds = parse_seconds(a, argv[++i]);
		} else if (strcmp(a, "--sweep-seconds") == 0) {
			o.sweep_seconds = parse_seconds(a, argv[++i]);
		} else if (strcmp(a, "--seed") == 0) {
			o.seed = strtoull(argv[++i], &end, 10);
			if (*end || !*argv[i]) {
				fprintf(stderr, "bench-daemon: --seed: expected a whole number\n");
				return 2;
			}
		} else if (strcmp(a, "--speeds") == 0) {
			char *p = argv[++i];
			o.nspeeds = 0;
			while (o.nspeeds < 32) {
				double s = strtod(p, &end);
				if (end == p || !(s >= 1 && s <= 1000)) {
					fprintf(stderr,
					        "bench-daemon: --speeds: expected speeds from 1 to 1000, "
					        "got \"%s\"\n",
					        argv[i]);
					return 2;
				}
				o.speeds[o.nspeeds++] = s;
				if (*end != ',')
					break;
				p = end + 1;
			}
			if (*end) {
				fprintf(stderr, "bench-daemon: --speeds: at most 32 speeds\n");
				return 2;
			}
		} else {
			usage(stderr);
			return 2;
		}
	}
	if (access(o.wingbenchd, X_OK) < 0) {
		fprintf(stderr, "bench-daemon: %s: %s (build it, or give --wingbenchd PATH)\n",
		        o.wingbenchd, strerror(errno));
		return 1;
	}
	atexit(on_exit_cleanup);
	signal(SIGINT, on_signal);
	signal(SIGTERM, on_signal);
	signal(SIGPIPE, SIG_IGN);

	printf("wingbenchd on the simulated rig through its control socket\n");
	printf("reproduce: %s --wingbenchd %s --golden %s --seconds %g --idle-seconds %g --seed %llu",
	       argv[0], o.wingbenchd, o.golden, o.seconds, o.idle_seconds, o.seed);
	if (o.sweep) {
		printf(" %s --sweep-seconds %g --speeds ",
		       o.sweep_only ? "--sweep-only" : "--sweep", o.sweep_seconds);
		for (size_t i = 0; i < o.nspeeds; i++)
			printf("%s%g", i ? "," : "", o.speeds[i]);
		if (o.all)
			printf(" --all");
	}
	printf("\n");
	print_machine();
	print_loadavg("start");

	bool ok = true;
	if (!o.sweep_only) {
		ok = bench_realtime(&o);
		print_loadavg("the end of 1, 2");
	}
	if (o.sweep)
		bench_sweep(&o);
	print_loadavg("end");
	return ok ? 0 : 1;
}
