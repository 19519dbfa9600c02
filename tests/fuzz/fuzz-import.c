/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * libFuzzer target over import into a scratch database (lib/import.c,
 * lib/store*.c): the input is a repetition file, imported twice as a run
 * of two repetitions (so the second one is refused as the same samples
 * given twice, and one copy alone is imported). Whatever happens, the
 * database and the trace folder agree afterwards: an import that worked
 * added one run with its two trace files and rows; one that failed left no
 * row and no file, no staging folder; the error is well formed.
 *
 * The scratch database lives in a folder of its own under $TMPDIR (best on
 * a tmpfs: every import syncs), made once per process.
 *
 * Built without -fsanitize=fuzzer it is linked with replay.c, whose main()
 * replays the files or folders named on its command line: the seed corpus
 * as a regression test.
 */
#include <dirent.h>
#include <ftw.h>
#include <errno.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "cal-template.h"
#include "import.h"
#include "rig.h"
#include "store.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static char dir[4096], db[4200], traces[4200], input[4200], input2[4200], cal[4200];
static wb_store *store;
static wb_rig *rig;

/* Trace files under the trace folder, and staging folders' entries. */
static size_t count_files(const char *path, int depth)
{
	DIR *d = opendir(path);
	struct dirent *de;
	size_t n = 0;

	if (!d)
		return 0;
	while ((de = readdir(d))) {
		char p[8192];
		struct stat st;
		if (strcmp(de->d_name, ".") == 0 || strcmp(de->d_name, "..") == 0)
			continue;
		snprintf(p, sizeof(p), "%s/%s", path, de->d_name);
		if (lstat(p, &st) < 0)
			continue;
		if (S_ISDIR(st.st_mode) && depth < 3)
			n += count_files(p, depth + 1);
		else if (!S_ISDIR(st.st_mode))
			n++;
	}
	closedir(d);
	return n;
}

static int count(const struct wb_store_run *run, void *user)
{
	(void)run;
	(*(size_t *)user)++;
	return 0;
}

static size_t count_runs(void)
{
	struct wb_store_run_filter all = { 0 };
	size_t n = 0;

	if (wb_store_runs_list(store, &all, count, &n, NULL) < 0)
		abort();
	return n;
}

static int rm_entry(const char *path, const struct stat *st, int flag, struct FTW *ftw)
{
	(void)st;
	(void)flag;
	(void)ftw;
	return remove(path) < 0 ? 0 : 0;
}

/* The scratch folder goes with the process. */
static void cleanup(void)
{
	wb_store_close(store);
	wb_rig_free(rig);
	store = NULL;
	rig = NULL;
	if (dir[0])
		nftw(dir, rm_entry, 16, FTW_DEPTH | FTW_PHYS);
}

static void setup(void)
{
	const char *tmp = getenv("TMPDIR");
	char rig_text[8192];
	FILE *f;

	snprintf(dir, sizeof(dir), "%s/fuzz-import.XXXXXX", tmp && *tmp ? tmp : "/tmp");
	if (!mkdtemp(dir))
		abort();
	snprintf(db, sizeof(db), "%s/lab.db", dir);
	snprintf(traces, sizeof(traces), "%s/lab.traces", dir);
	snprintf(input, sizeof(input), "%s/rep01.csv", dir);
	snprintf(input2, sizeof(input2), "%s/rep02.csv", dir);
	snprintf(cal, sizeof(cal), "%s/fuzz.cal", dir);
	f = fopen(cal, "w");
	if (!f || fputs(wb_test_cal_template, f) < 0 || fclose(f) != 0)
		abort();
	snprintf(rig_text, sizeof(rig_text),
	         "[sensor]\ncalibration = %s\n[run]\ntare_s = 0.05\nsettle_s = 0.05\n", cal);
	rig = wb_rig_parse(rig_text, strlen(rig_text), "rig.ini", NULL);
	store = wb_store_open(db, WB_STORE_CREATE, NULL);
	if (!rig || !store)
		abort();
	atexit(cleanup);
}

static void write_input(const char *path, const uint8_t *data, size_t size)
{
	FILE *f = fopen(path, "w");

	if (!f || fwrite(data, 1, size, f) != size || fclose(f) != 0)
		abort();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	const struct wb_run_params params = {
		.wing = "Wing8235",
		.inner_mm = 0.5,
		.outer_mm = 0.8,
		.mass_g = 1.55,
		.freq_hz = 20,
		.amplitude_deg = 45,
		.k = 1.282,
	};
	size_t runs, files;
	int64_t id;
	wb_error e;
	int r;

	if (!store)
		setup();
	write_input(input, data, size);
	runs = count_runs();
	files = count_files(traces, 0);

	/* One repetition, then the same twice. */
	for (int twice = 0; twice < 2; twice++) {
		const char *paths[2] = { input, input2 };
		if (twice)
			write_input(input2, data, size);
		memset(&e, 0, sizeof(e));
		r = wb_run_import(store, rig, paths, twice ? 2 : 1, &params, &id, &e);
		if (r == 0) {
			if (twice || count_runs() != runs + 1 ||
			    count_files(traces, 0) != files + 1)
				abort();
			runs++;
			files++;
			continue;
		}
		if (e.kind == WB_ERROR_NONE || !e.message[0])
			abort();
		if (e.kind == WB_ERROR_INPUT && e.file[0] && strcmp(e.file, input) != 0 &&
		    strcmp(e.file, input2) != 0) {
			fprintf(stderr, "fuzz-import: bad input blamed on %s: %s\n", e.file,
			        e.message);
			abort();
		}
		if (count_runs() != runs || count_files(traces, 0) != files)
			abort();
	}
	return 0;
}
