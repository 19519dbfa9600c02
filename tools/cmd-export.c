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

#include "commands.h"
#include "repfile.h"
#include "rig.h"
#include "sha256.h"
#include "store.h"
#include "trace.h"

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
	      "it for the record.\n"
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

/* A repetition's channels, the rate they were recorded at. */
struct rep_data {
	double rate_hz;
	size_t n;
	const double *ch[WB_REPFILE_CHANNELS];
};

static int fill_rep(FILE *f, const void *userdata)
{
	const struct rep_data *d = userdata;

	return wb_repfile_write(f, d->rate_hz, d->ch, d->n);
}

/* Renames tmp to path unless path exists (-EEXIST). */
static int rename_noreplace(const char *tmp, const char *path)
{
	if (renameat2(AT_FDCWD, tmp, AT_FDCWD, path, RENAME_NOREPLACE) == 0)
		return 0;
	if (errno != EINVAL && errno != ENOSYS)
		return -errno;
	/* A filesystem without RENAME_NOREPLACE: a link fails on an existing
	 * name as well. */
	if (link(tmp, path) < 0)
		return -errno;
	unlink(tmp);
	return 0;
}

/*
 * Writes dir/name through fill, under a temporary name first; records the
 * path in *w. Prints what failed and returns the exit status.
 */
static int write_file(const char *dir, const char *name, fill_fn fill, const void *userdata,
                      struct written *w)
{
	char *path = NULL, *tmp = NULL, **v;
	FILE *f = NULL;
	int fd = -1, r;

	if (asprintf(&path, "%s/%s", dir, name) < 0)
		path = NULL;
	if (!path || asprintf(&tmp, "%s/.%s.XXXXXX", dir, name) < 0) {
		tmp = NULL;
		r = -ENOMEM;
		goto fail;
	}
	fd = mkstemp(tmp);
	if (fd < 0) {
		r = -errno;
		free(tmp);
		tmp = NULL;
		goto fail;
	}
	/* mkstemp makes it 0600; these are ordinary output files. */
	mode_t mask = umask(0);
	umask(mask);
	(void)fchmod(fd, 0666 & ~mask);
	f = fdopen(fd, "w");
	if (!f) {
		r = -errno;
		close(fd);
		goto fail;
	}
	r = fill(f, userdata);
	if (r == 0 && (fflush(f) != 0 || fsync(fileno(f)) < 0))
		r = -errno;
	if (fclose(f) != 0 && r == 0)
		r = -errno;
	if (r == 0)
		r = rename_noreplace(tmp, path);
	if (r < 0)
		goto fail;
	free(tmp);
	v = realloc(w->paths, (w->n + 1) * sizeof(*v));
	if (!v) {
		unlink(path);
		free(path);
		wb_error("export: %s", strerror(ENOMEM));
		return WB_EXIT_FAILURE;
	}
	w->paths = v;
	w->paths[w->n++] = path;
	return WB_EXIT_OK;

fail:
	if (tmp)
		unlink(tmp);
	free(tmp);
	if (r == -EEXIST) {
		wb_error("%s: exists, not overwritten", path);
		free(path);
		return WB_EXIT_BAD_INPUT;
	}
	wb_error("%s: %s", path ? path : dir,
	         r == -EDOM ? "a sample is not a finite number" : strerror(-r));
	free(path);
	return WB_EXIT_FAILURE;
}

/* A name for a file of DIR: not empty, no folder, not "." or "..". */
static bool plain_name(const char *name)
{
	return name[0] && !strchr(name, '/') && strcmp(name, ".") != 0 && strcmp(name, "..") != 0;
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
		bool ok = serial && plain_name(serial) && serial[0] != '.';
		if (asprintf(&name, "%s.cal", ok ? serial : "calibration") < 0)
			return -ENOMEM;
	} else if (plain_name(cal)) {
		name = strdup(cal);
		if (!name)
			return -ENOMEM;
	} else {
		const char *base = strrchr(cal, '/') ? strrchr(cal, '/') + 1 : cal;
		long line = wb_rig_key_line(rig, "sensor.calibration");
		const char *start = rig->text, *end;

		name = strdup(plain_name(base) ? base : "calibration.cal");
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

/*
 * Checks repetition rep of the run and reads its trace: the file's
 * SHA-256 against the recorded one, before and after reading it.
 * Prints what failed and returns the exit status.
 */
static int read_rep(wb_store *s, int64_t run_id, const struct wb_store_rep *rep,
                    wb_trace **ret_trace, struct rep_data *ret)
{
	uint8_t digest[WB_SHA256_DIGEST_SIZE];
	char hex[WB_SHA256_HEX_SIZE], *path = NULL, msg[512];
	struct wb_trace_status st;
	wb_trace_error terr;
	wb_trace *tr = NULL;
	int r, rc = WB_EXIT_BAD_INPUT;

	if (asprintf(&path, "%s/%s", wb_store_trace_dir(s), rep->trace_path) < 0) {
		wb_error("export: %s", strerror(ENOMEM));
		return WB_EXIT_FAILURE;
	}
	r = wb_sha256_file(path, digest);
	if (r < 0) {
		wb_error("%s: %s", path, strerror(-r));
		rc = WB_EXIT_FAILURE;
		goto out;
	}
	wb_sha256_to_hex(digest, hex);
	if (strcmp(hex, rep->sha256_hex) != 0)
		goto changed;
	tr = wb_trace_open(path, 0, &terr);
	if (!tr) {
		wb_trace_error_format(&terr, path, msg, sizeof(msg));
		wb_error("%s", msg);
		rc = terr.error == EBADMSG || terr.error == EPROTONOSUPPORT ? WB_EXIT_BAD_INPUT
		                                                             : WB_EXIT_FAILURE;
		goto out;
	}
	wb_trace_get_status(tr, &st);
	wb_sha256_to_hex(st.sha256, hex);
	if (strcmp(hex, rep->sha256_hex) != 0)
		goto changed;
	if (wb_trace_truncated(tr)) {
		wb_trace_format_tail(tr, msg, sizeof(msg));
		wb_error("%s: %s: cut short while recording, not exported", path, msg);
		goto out;
	}
	*ret = (struct rep_data){
		.rate_hz = wb_trace_get_info(tr)->sample_rate_hz,
		.n = wb_trace_frames(tr),
	};
	for (int c = 0; c < WB_REPFILE_CHANNELS; c++) {
		long i = wb_trace_find_channel(tr, wb_repfile_header[c + 1]);
		if (i < 0) {
			wb_error("%s: the trace has no channel \"%s\"", path, wb_repfile_header[c + 1]);
			goto out;
		}
		ret->ch[c] = wb_trace_channel(tr, (size_t)i);
	}
	*ret_trace = tr;
	tr = NULL;
	rc = WB_EXIT_OK;
	goto out;

changed:
	wb_error("run %" PRId64 ", repetition %u: %s: the trace was changed since it was recorded "
	         "(SHA-256 %s, recorded %s): not exported", run_id, rep->rep, path, hex,
	         rep->sha256_hex);
out:
	wb_trace_free(tr);
	free(path);
	return rc;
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
	unsigned run_id = 0;
	wb_store *s = NULL;
	struct wb_store_run run = { 0 };
	struct wb_store_calibration cal = { 0 };
	struct wb_store_rep *reps = NULL;
	struct written w = { 0 };
	size_t nreps = 0;
	char *rig_text = NULL, *rig_export = NULL, *cal_name = NULL, **names = NULL;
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
		wb_error("export: which run? (wingbench export RUN --csv DIR)");
		return WB_EXIT_BAD_INPUT;
	}
	if (optind + 1 < argc) {
		wb_error("export: unexpected argument \"%s\": one run at a time", argv[optind + 1]);
		return WB_EXIT_BAD_INPUT;
	}
	if (wb_opt_unsigned("RUN", argv[optind], &run_id) < 0)
		return WB_EXIT_BAD_INPUT;
	if (run_id == 0) {
		wb_error("RUN: expected a run id, 1 or more, got \"%s\"", argv[optind]);
		return WB_EXIT_BAD_INPUT;
	}
	if (!dir || !dir[0]) {
		wb_error("export: --csv DIR is required: the folder to write to");
		return WB_EXIT_BAD_INPUT;
	}

	rc = WB_EXIT_FAILURE;
	s = wb_cmd_open_store(g, WB_STORE_READONLY);
	if (!s)
		goto out;
	r = wb_store_run_get(s, run_id, &run);
	if (r == 0)
		r = wb_store_reps_get(s, run_id, &reps, &nreps);
	if (r == 0)
		r = wb_store_rig_get(s, run.rig_id, &rig_text, NULL);
	if (r == 0)
		r = wb_store_calibration_get(s, run.calibration_id, &cal);
	if (r < 0) {
		wb_error("%s: %s", wb_store_path(s), wb_store_error(s));
		goto out;
	}
	if (nreps == 0) {
		wb_error("export: run %u has no repetition recorded: nothing to export", run_id);
		rc = WB_EXIT_BAD_INPUT;
		goto out;
	}
	{
		wb_rig_error err;
		char msg[512];
		rig = wb_rig_parse(rig_text, strlen(rig_text), "rig.ini", &err);
		if (!rig) {
			wb_rig_error_format(&err, msg, sizeof(msg));
			wb_error("run %u: its recorded rig file: %s", run_id, msg);
			goto out;
		}
	}
	if (calibration_name(rig, cal.serial, &cal_name, &rig_export) < 0)
		goto nomem;

	/* Every name first: refuse before anything is written. */
	names = calloc(nreps + 2, sizeof(*names));
	if (!names)
		goto nomem;
	if (!(names[0] = strdup("rig.ini")) || !(names[1] = strdup(cal_name)))
		goto nomem;
	for (size_t i = 0; i < nreps; i++)
		if (asprintf(&names[i + 2], "rep%02u.csv", reps[i].rep) < 0) {
			names[i + 2] = NULL;
			goto nomem;
		}
	if (mkdir(dir, 0777) == 0)
		made_dir = true;
	else if (errno != EEXIST) {
		wb_error("%s: %s", dir, strerror(errno));
		goto out;
	}
	for (size_t i = 0; i < nreps + 2; i++) {
		struct stat sb;
		char *p;
		if (asprintf(&p, "%s/%s", dir, names[i]) < 0)
			goto nomem;
		r = lstat(p, &sb) == 0 ? -EEXIST : errno == ENOENT ? 0 : -errno;
		if (r < 0)
			wb_error("%s: %s", p, r == -EEXIST ? "exists, not overwritten" : strerror(-r));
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
		struct rep_data d;
		wb_trace *tr = NULL;
		rc = read_rep(s, run.id, &reps[i], &tr, &d);
		if (rc == WB_EXIT_OK)
			rc = write_file(dir, names[i + 2], fill_rep, &d, &w);
		wb_trace_free(tr);
	}
	if (rc != WB_EXIT_OK)
		goto out;
	for (size_t i = 0; i < w.n; i++)
		puts(w.paths[i]);
	if (fflush(stdout) != 0) {
		wb_error("export: standard output: %s", strerror(errno));
		rc = WB_EXIT_FAILURE;
	}
	goto out;

nomem:
	wb_error("export: %s", strerror(ENOMEM));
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
	for (size_t i = 0; names && i < nreps + 2; i++)
		free(names[i]);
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
