/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * wingbench export: a stored run's repetitions in the CSV exchange format
 * of DESIGN.md, with its rig file and calibration file as recorded, so that
 * the folder can be analysed again (wingbench analyse --rig DIR/rig.ini) or
 * imported elsewhere.
 */
#include <errno.h>
#include <fcntl.h>
#include <getopt.h>
#include <inttypes.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "atomicfile.h"
#include "json.h"
#include "commands.h"
#include "repfile.h"
#include "rig.h"
#include "runfolder.h"
#include "store.h"
#include "storedrun.h"

static void usage(FILE *f)
{
	fputs("usage: wingbench [--db PATH] export RUN --csv DIR\n"
	      "\n"
	      "Writes stored run RUN to folder DIR (made when missing): rep01.csv, rep02.csv ...\n"
	      "in the CSV exchange format (t_s,sg0..sg5,v_motor,v_shunt,trigger), each at its\n"
	      "trace's own recorded rate with every value exactly as recorded, and the run's\n"
	      "rig file (rig.ini) and calibration file, as recorded, under the name the rig\n"
	      "file's calibration line gives. A calibration named with a folder (an absolute\n"
	      "path, say) is written under its file name and that one line of rig.ini made to\n"
	      "name it, so that 'wingbench analyse --rig DIR/rig.ini DIR/rep*.csv' analyses the\n"
	      "folder on its own; a rig file without a calibration line gets SERIAL.cal beside\n"
	      "it for the record. Last, run.json: the wing, veins and mass, the nominal\n"
	      "frequency, amplitude and k, the operator, the files and every analysis with\n"
	      "its filter, so that 'wingbench import --from DIR' or 'wingbench analyse --from\n"
	      "DIR' take the folder as it is.\n"
	      "\n"
	      "  --csv DIR   the folder to write to\n"
	      "\n"
	      "Every trace is checked against the SHA-256 the database recorded: a trace that\n"
	      "was changed is refused. Existing files are never overwritten; each file is\n"
	      "written under a temporary name and renamed when whole, and on failure the files\n"
	      "written so far are removed. Prints the paths written, one a line.\n",
	      f);
}

/* The files an export has written, in order: removed again when it fails. */
struct written {
	char **paths;
	size_t n;
};

typedef int (*fill_fn)(FILE *f, const void *userdata);

static int fill_text(FILE *f, const void *userdata)
{
	fputs(userdata, f);
	return ferror(f) ? -EIO : 0;
}

static int fill_rep(FILE *f, const void *userdata)
{
	const struct wb_repfile *t = userdata;

	return wb_repfile_write(f, t->file_rate_hz, t->ch, t->n);
}

/*
 * Writes dir/name through fill, whole or not at all, never over an
 * existing file (lib/basic/atomicfile.h); records the path in *w. Prints
 * what failed and returns the exit status.
 */
static int write_file(const char *dir, const char *name, fill_fn fill, const void *userdata,
                      struct written *w)
{
	wb_atomic_file *f = NULL;
	char *path = NULL, **v;
	wb_error e;
	int r;

	v = realloc(w->paths, (w->n + 1) * sizeof(*v));
	if (!v || asprintf(&path, "%s/%s", dir, name) < 0) {
		if (v)
			w->paths = v;
		wb_error_errno(&e, ENOMEM, NULL);
		return wb_fail(&e);
	}
	w->paths = v;
	f = wb_atomic_file_open(path, WB_ATOMIC_NOREPLACE, &e);
	if (!f) {
		free(path);
		return wb_fail(&e);
	}
	r = fill(wb_atomic_file_stream(f), userdata);
	if (r < 0) {
		wb_atomic_file_abort(f);
		wb_errorf("%s: %s", path,
		          r == -EDOM ? "a sample is not a finite number" : strerror(-r));
		free(path);
		return WB_EXIT_FAILURE;
	}
	if (wb_atomic_file_commit(f, &e) < 0) {
		free(path);
		return wb_fail(&e);
	}
	w->paths[w->n++] = path;
	return WB_EXIT_OK;
}

/*
 * The name the calibration is written under and the rig file's text to
 * write (*ret_rig_text: NULL for the rig's own, else malloc'd with the
 * calibration line replaced). -ENOMEM.
 */
static int calibration_name(const wb_rig *rig, const char *serial, char **ret_name,
                            char **ret_rig_text)
{
	const char *cal = rig->sensor.calibration;
	char *name = NULL, *text = NULL;

	if (!cal) {
		bool ok = serial && wb_run_folder_plain_name(serial) && serial[0] != '.';
		if (asprintf(&name, "%s.cal", ok ? serial : "calibration") < 0)
			return -ENOMEM;
	} else if (wb_run_folder_plain_name(cal)) {
		name = strdup(cal);
		if (!name)
			return -ENOMEM;
	} else {
		const char *base = strrchr(cal, '/') ? strrchr(cal, '/') + 1 : cal;
		long line = wb_rig_key_line(rig, "sensor.calibration");
		const char *start = rig->text, *end;

		name = strdup(wb_run_folder_plain_name(base) ? base : "calibration.cal");
		if (!name)
			return -ENOMEM;
		for (long i = 1; i < line && start; i++) {
			start = strchr(start, '\n');
			start = start ? start + 1 : NULL;
		}
		if (line > 0 && start) {
			end = start + strcspn(start, "\r\n");
			if (asprintf(&text, "%.*scalibration = %s%s", (int)(start - rig->text),
			             rig->text, name, end) < 0) {
				free(name);
				return -ENOMEM;
			}
		}
	}
	*ret_name = name;
	*ret_rig_text = text;
	return 0;
}

int wb_cmd_export(int argc, char **argv, const struct wb_globals *g)
{
	enum { OPT_CSV = 256 };
	static const struct option options[] = {
		{ "csv", required_argument, NULL, OPT_CSV },
		{ "help", no_argument, NULL, 'h' },
		{ 0 },
	};
	const char *dir = NULL;
	int64_t run_id = 0;
	wb_store *s = NULL;
	wb_error e;
	struct wb_store_run run = { 0 };
	struct wb_store_calibration cal = { 0 };
	struct wb_store_rep *reps = NULL;
	struct written w = { 0 };
	size_t nreps = 0;
	char *rig_text = NULL, *rig_export = NULL, *cal_name = NULL, **names = NULL;
	char *run_json = NULL;
	struct wb_store_analysis_record *analyses = NULL;
	size_t nanalyses = 0;
	wb_rig *rig = NULL;
	bool made_dir = false;
	int c, r, rc = WB_EXIT_BAD_INPUT;

	while ((c = getopt_long(argc, argv, ":h", options, NULL)) != -1) {
		switch (c) {
		case OPT_CSV:
			/* "out/" names files "out/rep01.csv", not "out//rep01.csv". */
			for (size_t n = strlen(optarg); n > 1 && optarg[n - 1] == '/'; n--)
				optarg[n - 1] = '\0';
			dir = optarg;
			break;
		case 'h':
			usage(stdout);
			return WB_EXIT_OK;
		default:
			return wb_opt_failed("export", c, argv);
		}
	}
	if (optind >= argc) {
		wb_errorf("export: which run? (wingbench export RUN --csv DIR)");
		return WB_EXIT_BAD_INPUT;
	}
	if (optind + 1 < argc) {
		wb_errorf("export: unexpected argument \"%s\": one run at a time",
		          argv[optind + 1]);
		return WB_EXIT_BAD_INPUT;
	}
	if (wb_opt_run_id("RUN", argv[optind], &run_id) < 0)
		return WB_EXIT_BAD_INPUT;
	if (!dir || !dir[0]) {
		wb_errorf("export: --csv DIR is required: the folder to write to");
		return WB_EXIT_BAD_INPUT;
	}

	s = wb_cmd_open_store(g, WB_STORE_READONLY, &rc);
	if (!s)
		goto out;
	rc = WB_EXIT_FAILURE;
	r = wb_store_run_get(s, run_id, &run, &e);
	if (r == 0)
		r = wb_store_reps_get(s, run_id, &reps, &nreps, &e);
	if (r == 0)
		r = wb_store_rig_get(s, run.rig_id, &rig_text, NULL, &e);
	if (r == 0)
		r = wb_store_calibration_get(s, run.calibration_id, &cal, &e);
	if (r == 0)
		r = wb_store_analyses_get(s, run_id, &analyses, &nanalyses, &e);
	if (r < 0) {
		rc = wb_fail(&e);
		goto out;
	}
	if (nreps == 0) {
		wb_errorf("export: run %" PRId64 " has no repetition recorded: nothing to export",
		          run_id);
		rc = WB_EXIT_BAD_INPUT;
		goto out;
	}
	rig = wb_rig_parse(rig_text, strlen(rig_text), "rig.ini", &e);
	if (!rig) {
		wb_error_prefix(&e, "run %" PRId64 ": its recorded rig file", run_id);
		rc = wb_fail(&e);
		goto out;
	}
	if (calibration_name(rig, cal.serial, &cal_name, &rig_export) < 0)
		goto nomem;

	/* Every name first: refuse before anything is written. */
	names = calloc(nreps + 3, sizeof(*names));
	if (!names)
		goto nomem;
	if (!(names[0] = strdup("rig.ini")) || !(names[1] = strdup(cal_name)) ||
	    !(names[nreps + 2] = strdup(WB_RUN_FOLDER_JSON)))
		goto nomem;
	for (size_t i = 0; i < nreps; i++)
		if (asprintf(&names[i + 2], "rep%02u.csv", reps[i].rep) < 0) {
			names[i + 2] = NULL;
			goto nomem;
		}
	{
		json_t *doc = wb_run_folder_json(&run, wb_store_source_name(run.source), names[0],
		                                 names[1], reps, (const char *const *)names + 2,
		                                 nreps, analyses, nanalyses);
		run_json = doc ? wb_json_encode(doc, WB_JSON_PRETTY, NULL) : NULL;
		json_decref(doc);
		if (!run_json)
			goto nomem;
	}
	if (mkdir(dir, 0777) == 0)
		made_dir = true;
	else if (errno != EEXIST) {
		wb_errorf("%s: %s", dir, strerror(errno));
		goto out;
	}
	for (size_t i = 0; i < nreps + 3; i++) {
		struct stat sb;
		char *p;
		if (asprintf(&p, "%s/%s", dir, names[i]) < 0)
			goto nomem;
		r = lstat(p, &sb) == 0 ? -EEXIST : errno == ENOENT ? 0 : -errno;
		if (r < 0)
			wb_errorf("%s: %s", p,
			          r == -EEXIST ? "exists, not overwritten" : strerror(-r));
		free(p);
		if (r < 0) {
			rc = r == -EEXIST ? WB_EXIT_BAD_INPUT : WB_EXIT_FAILURE;
			goto out;
		}
	}

	rc = write_file(dir, names[0], fill_text, rig_export ? rig_export : rig_text, &w);
	if (rc == WB_EXIT_OK)
		rc = write_file(dir, names[1], fill_text, cal.contents, &w);
	for (size_t i = 0; rc == WB_EXIT_OK && i < nreps; i++) {
		struct wb_repfile t;
		/* Exactly as recorded: at its own rate, checked first. */
		if (wb_stored_rep_load(s, &reps[i], 0, WB_REPFILE_OWN_RATE, &t, &e) < 0) {
			rc = wb_fail(&e);
			break;
		}
		rc = write_file(dir, names[i + 2], fill_rep, &t, &w);
		wb_repfile_clear(&t);
	}
	if (rc == WB_EXIT_OK)
		rc = write_file(dir, names[nreps + 2], fill_text, run_json, &w);
	if (rc != WB_EXIT_OK)
		goto out;
	for (size_t i = 0; i < w.n; i++)
		puts(w.paths[i]);
	if (fflush(stdout) != 0) {
		wb_errorf("export: standard output: %s", strerror(errno));
		rc = WB_EXIT_FAILURE;
	}
	goto out;

nomem:
	wb_errorf("export: %s", strerror(ENOMEM));
	rc = WB_EXIT_FAILURE;
out:
	for (size_t i = 0; i < w.n; i++) {
		if (rc != WB_EXIT_OK)
			unlink(w.paths[i]);
		free(w.paths[i]);
	}
	if (rc != WB_EXIT_OK && made_dir)
		rmdir(dir);
	free(w.paths);
	for (size_t i = 0; names && i < nreps + 3; i++)
		free(names[i]);
	free(run_json);
	wb_store_analyses_free(analyses, nanalyses);
	free(names);
	free(cal_name);
	free(rig_export);
	free(rig_text);
	wb_rig_free(rig);
	wb_store_calibration_clear(&cal);
	wb_store_reps_free(reps, nreps);
	wb_store_run_clear(&run);
	wb_store_close(s);
	return rc;
}
