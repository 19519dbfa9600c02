/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * wb_store_compare() over a database of 10,000 runs with results: 100
 * wings (10 layouts x 10 vein pairs) x 20 frequencies x 5 runs, each with
 * 5 repetitions, a default analysis, and for some a replay with other
 * settings or a second default analysis, filled through the store's API in
 * big transactions in a fresh temporary folder (removed at the end).
 *
 *   build/tests/bench/bench-compare [RUNS_PER_CELL]
 *
 * (WB_BENCH_KEEP=1 keeps the database and says where.)
 * Prints the fill time, then for each comparison the best and the median
 * of 5 calls, and the wall time of a whole process that opens the
 * database, compares and closes (what `wingbench compare` costs, less its
 * argument parsing and printing). The target is under 50 ms.
 */
#include <errno.h>
#include <ftw.h>
#include <inttypes.h>
#include <math.h>
#include <spawn.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "error.h"
#include "sha256.h"
#include "store.h"

extern char **environ;

#define NL 10
#define NV 10
#define NF 20
#define REPS 5
#define TRIES 5

static const char *const layouts[NL] = {
	"Wing00",   "Wing3535", "Wing5035", "Wing5065", "Wing6535",
	"Wing6550", "Wing6565", "Wing7832", "Wing8235", "Wing8638",
};
static const double veins[NV][2] = {
	{ 0.5, 0.5 }, { 0.5, 0.8 }, { 0.5, 1.0 }, { 0.8, 0.8 }, { 0.6, 0.6 },
	{ 0.6, 0.9 }, { 0.7, 0.7 }, { 0.7, 1.0 }, { 0.9, 0.9 }, { 1.0, 1.0 },
};

static double now_s(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

static uint64_t rng = 42;

static double uniform(double lo, double hi)
{
	uint64_t z = (rng += 0x9e3779b97f4a7c15u);
	z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9u;
	z = (z ^ (z >> 27)) * 0x94d049bb133111ebu;
	z ^= z >> 31;
	return lo + (hi - lo) * (double)(z >> 11) * 0x1p-53;
}

/* The error of the store's last failing call here. */
static wb_error err;

static void die(const char *what, int r)
{
	char line[1024];

	wb_error_format(&err, line, sizeof(line));
	fprintf(stderr, "bench-compare: %s: %s (%s)\n", what, line, strerror(-r));
	exit(1);
}

static int count_rows(const struct wb_store_compare_row *row, void *userdata)
{
	size_t *n = userdata;

	n[0]++;
	for (size_t i = 0; i < row->ncols; i++)
		n[1] += row->cells[i].run_id != 0;
	return 0;
}

static const double *columns(void)
{
	static double f[NF];

	for (int i = 0; i < NF; i++)
		f[i] = 5 + i;
	return f;
}

/* The comparisons timed. */
struct job {
	const char *what;
	enum wb_store_group by;
	enum wb_store_metric metric;
	const char *only_layout;
	size_t nfreqs;
};

static const struct job jobs[] = {
	{ "compare --by layout --metric mean_lift_n --freq 5,6,...,24", WB_STORE_BY_LAYOUT,
	  WB_STORE_METRIC_MEAN_LIFT_N, NULL, NF },
	{ "compare --by veins --metric lift_per_watt --freq 5,6,...,24", WB_STORE_BY_VEINS,
	  WB_STORE_METRIC_LIFT_PER_WATT, NULL, NF },
	{ "compare --by veins --wing Wing8235 --metric power_loading_g_per_w", WB_STORE_BY_VEINS,
	  WB_STORE_METRIC_POWER_LOADING_G_PER_W, "Wing8235", 0 },
	{ "compare --by layout --metric mean_lift_n (all frequencies)", WB_STORE_BY_LAYOUT,
	  WB_STORE_METRIC_MEAN_LIFT_N, NULL, 0 },
	{ "compare --by layout --metric peak_lift_n --freq 20", WB_STORE_BY_LAYOUT,
	  WB_STORE_METRIC_PEAK_LIFT_N, NULL, 1 },
};

static double run_job(wb_store *s, const struct job *j, size_t counts[2])
{
	struct wb_store_run_filter f = { .layout = j->only_layout };
	const double *freqs = columns() + (j->nfreqs == 1 ? 15 : 0);
	double t0 = now_s();
	int r;

	counts[0] = counts[1] = 0;
	r = wb_store_compare(s, j->by, j->metric, &f, j->nfreqs ? freqs : NULL, j->nfreqs, NULL,
	                     count_rows, counts, &err);
	if (r < 0)
		die("compare", r);
	return now_s() - t0;
}

/* The child of the whole-process timing: open, compare, close. */
static int once(const char *path, size_t k)
{
	size_t counts[2];
	wb_store *s = wb_store_open(path, 0, &err);

	if (!s)
		die("open", -errno);
	run_job(s, &jobs[k], counts);
	wb_store_close(s);
	return counts[0] > 0 ? 0 : 1;
}

static int cmp_double(const void *a, const void *b)
{
	double x = *(const double *)a, y = *(const double *)b;

	return (x > y) - (x < y);
}

static int rm_entry(const char *p, const struct stat *st, int flag, struct FTW *ftw)
{
	return remove(p);
}

static void fill(wb_store *s, unsigned per_cell, size_t *ret_runs, size_t *ret_analyses)
{
	struct wb_store_calibration cal = {
		.contents = "<FTSensor Serial=\"FT90017\"/>\n",
		.serial = "FT90017",
		.force_units = "N",
		.torque_units = "N-mm",
	};
	int64_t wings[NL][NV], cal_id, rig_id;
	size_t runs = 0, analyses = 0, total = (size_t)NL * NV * NF * per_cell;
	int r;

	for (int i = 0; i < 6; i++)
		cal.matrix[i][i] = 1;
	r = wb_store_calibration_get_or_add(s, &cal, &cal_id, &err);
	if (r == 0)
		r = wb_store_rig_get_or_add(s, "[daq]\nsource = sim\n", &rig_id, &err);
	for (int l = 0; r == 0 && l < NL; l++)
		for (int v = 0; r == 0 && v < NV; v++)
			r = wb_store_wing_get_or_add(s, layouts[l], veins[v][0], veins[v][1],
			                             1.3 + 0.05 * v, &wings[l][v], &err);
	if (r < 0)
		die("wings", r);

	/* Runs go in round after round (all cells, then all again), as a
	 * lab's sweeps would, so a cell's runs are spread over the ids. */
	for (size_t i = 0; i < total; i++) {
		size_t cell = i % ((size_t)NL * NV * NF);
		int l = (int)(cell / (NV * NF)), v = (int)(cell / NF % NV), f = (int)(cell % NF);
		struct wb_store_run run = {
			.wing_id = wings[l][v],
			.calibration_id = cal_id,
			.rig_id = rig_id,
			.freq_hz = 5 + f,
			.amplitude_deg = 45,
			.k = 1.282,
			.reps_planned = REPS,
			.tare_s = 2,
			.settle_s = 1,
			.measure_s = 30,
			.operator_name = "bench",
			.state = WB_STORE_RUN_DONE,
		};
		struct wb_store_analysis a = {
			.is_default = true,
			.filter_kind = "cheby2-zero-phase-cyclic",
			.filter = { .order = 4, .atten_db = 40, .cutoff_mult = 8 },
			.padding = "cyclic",
		};
		double lift = uniform(0.05, 0.3), means[REPS];
		struct wb_result res = {
			.mean_lift_n = lift,
			.peak_lift_n = 2 * lift,
			.min_lift_n = -lift,
			.rep_sd_n = 0.01,
			.ci95_n = 0.007,
			.mean_power_w = uniform(1, 2),
			.cycles = 300,
			.samples_per_cycle = 100,
			.reps = REPS,
			.stopband_hz = 8.0 * (5 + f),
			.rep_mean_lift_n = means,
		};
		int64_t id, aid;

		res.energy_per_cycle_j = res.mean_power_w / run.freq_hz;
		res.lift_per_watt = lift / res.mean_power_w;
		res.power_loading_g_per_w = lift * 1000 / 9.80665 / res.mean_power_w;
		for (int k = 0; k < REPS; k++)
			means[k] = lift + uniform(-0.01, 0.01);

		if (i % 1000 == 0 && (r = wb_store_begin(s, &err)) < 0)
			die("begin", r);
		r = wb_store_run_add(s, &run, &id, &err);
		if (r < 0)
			die("run", r);
		for (unsigned k = 1; k <= REPS; k++) {
			struct wb_store_rep rep = { .rep = k,
				                    .samples = 64000,
				                    .measured_freq_hz = run.freq_hz };
			char rel[64];
			uint8_t d[WB_SHA256_DIGEST_SIZE];

			/* The names wb_store_rep_trace_path() gives, without making
			 * 10,000 empty folders. */
			snprintf(rel, sizeof(rel), "run-%06" PRId64 "/rep-%02u.wbt", id, k);
			rep.trace_path = rel;
			wb_sha256_digest(rel, strlen(rel), d);
			wb_sha256_to_hex(d, rep.sha256_hex);
			r = wb_store_rep_add(s, id, &rep, &err);
			if (r < 0)
				die("repetition", r);
		}
		r = wb_store_analysis_add(s, id, &a, &res, &aid, &err);
		analyses++;
		if (r == 0 && i % 3 == 0) {
			/* A replay with other settings, kept beside. */
			struct wb_store_analysis b = a;
			struct wb_result replay = res;
			b.is_default = false;
			b.filter.cutoff_mult = 0;
			b.filter.cutoff_hz = 100;
			replay.stopband_hz = 100;
			replay.mean_lift_n *= 1.01;
			r = wb_store_analysis_add(s, id, &b, &replay, &aid, &err);
			analyses++;
		}
		if (r == 0 && i % 10 == 0) {
			/* A second default analysis (a newer wingbench). */
			res.mean_lift_n = lift * 1.001;
			r = wb_store_analysis_add(s, id, &a, &res, &aid, &err);
			analyses++;
		}
		if (r < 0)
			die("analysis", r);
		runs++;
		if ((i % 1000 == 999 || i + 1 == total) && (r = wb_store_commit(s, &err)) < 0)
			die("commit", r);
	}
	*ret_runs = runs;
	*ret_analyses = analyses;
}

int main(int argc, char **argv)
{
	char dir[] = "/tmp/wb-bench-compare-XXXXXX", path[128], self[4096];
	unsigned per_cell = 5;
	size_t runs, analyses;
	struct stat st;
	wb_store *s;
	double t;
	ssize_t n;

	if (argc == 4 && strcmp(argv[1], "--once") == 0)
		return once(argv[2], (size_t)atoi(argv[3]));
	if (argc > 1)
		per_cell = (unsigned)atoi(argv[1]);
	if (per_cell < 1) {
		fprintf(stderr, "usage: bench-compare [RUNS_PER_CELL]\n");
		return 2;
	}
	if (!mkdtemp(dir)) {
		perror("bench-compare: mkdtemp");
		return 1;
	}
	snprintf(path, sizeof(path), "%s/wingbench.db", dir);
	s = wb_store_open(path, WB_STORE_CREATE, &err);
	if (!s)
		die("open", -errno);

	t = now_s();
	fill(s, per_cell, &runs, &analyses);
	t = now_s() - t;
	stat(path, &st);
	printf("database: %zu runs (%d wings x %d frequencies x %u), %zu repetitions, "
	       "%zu analyses, %.1f MB\n",
	       runs, NL * NV, NF, per_cell, runs * REPS, analyses, (double)st.st_size / 1e6);
	printf("fill: %.2f s through the store's API (%zu transactions)\n", t, (runs + 999) / 1000);
	wb_store_close(s);

	/* In this process: a fresh connection, as the command has. */
	s = wb_store_open(path, 0, &err);
	if (!s)
		die("open", -errno);
	printf("\nwb_store_compare(), best and median of %d calls (the first on a fresh "
	       "connection):\n",
	       TRIES);
	for (size_t k = 0; k < sizeof(jobs) / sizeof(jobs[0]); k++) {
		double times[TRIES];
		size_t counts[2];

		for (int i = 0; i < TRIES; i++)
			times[i] = run_job(s, &jobs[k], counts);
		double first = times[0];
		qsort(times, TRIES, sizeof(times[0]), cmp_double);
		printf("  %-66s best %6.2f ms  median %6.2f ms  first %6.2f ms  (%zu rows, "
		       "%zu cells)\n",
		       jobs[k].what, times[0] * 1e3, times[TRIES / 2] * 1e3, first * 1e3, counts[0],
		       counts[1]);
	}
	wb_store_close(s);

	/* A whole process: exec, open (version check, WAL), compare, close. */
	n = readlink("/proc/self/exe", self, sizeof(self) - 1);
	if (n > 0) {
		self[n] = '\0';
		printf("\nwhole process (exec, open, compare, close), best and median of %d:\n",
		       TRIES);
		for (size_t k = 0; k < sizeof(jobs) / sizeof(jobs[0]); k++) {
			double times[TRIES];
			char idx[16];

			snprintf(idx, sizeof(idx), "%zu", k);
			for (int i = 0; i < TRIES; i++) {
				char *args[] = { self, (char *)"--once", path, idx, NULL };
				pid_t pid;
				int status;

				t = now_s();
				if (posix_spawn(&pid, self, NULL, NULL, args, environ) != 0 ||
				    waitpid(pid, &status, 0) != pid || !WIFEXITED(status) ||
				    WEXITSTATUS(status) != 0) {
					fprintf(stderr, "bench-compare: the child failed\n");
					return 1;
				}
				times[i] = now_s() - t;
			}
			qsort(times, TRIES, sizeof(times[0]), cmp_double);
			printf("  %-66s best %6.2f ms  median %6.2f ms\n", jobs[k].what,
			       times[0] * 1e3, times[TRIES / 2] * 1e3);
		}
	}
	printf("\ntarget: compare under 50 ms\n");
	if (getenv("WB_BENCH_KEEP"))
		printf("kept: %s\n", path);
	else
		nftw(dir, rm_entry, 16, FTW_DEPTH | FTW_PHYS);
	return 0;
}
