/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * lib/store: create and reopen; the migrations built in against
 * the .sql files of schemas/ (same names, same text, each prefix of them loaded into an
 * in-memory database); migrations applied in order on open, all or none,
 * with user_version and the data kept (a test-only list stands in for
 * future versions); newer databases refused with the message, older ones
 * refused read-only; WAL and foreign keys really on; read-only open of a
 * missing file; random bytes and foreign databases refused (-EBADMSG);
 * layout names; wings, mechanisms (Table 4), calibrations, rigs; runs and
 * their states; repetitions; analyses never overwritten and the views;
 * transactions; compare on generated data against a model; two writer
 * processes and a reader at once; processes creating one database at
 * once; the trace folder's naming; the errors (lib/basic/error.h): the
 * file, code, kind and message of each, filled on failure only.
 *
 * Random data come from a seeded generator: WB_SEED=<n> repeats a run.
 * Files go to a mkdtemp() folder, removed at the end.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <cmocka.h>

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <ftw.h>
#include <inttypes.h>
#include <jansson.h>
#include <math.h>
#include <sqlite3.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "config.h"
#include "error.h"
#include "sha256.h"
#include "params.h"
#include "store.h"
#include "testutil.h"

/* ---- helpers ------------------------------------------------------------ */

static char tmpdir[] = "/tmp/wb-test-store-XXXXXX";
static unsigned file_counter;

/* A fresh path in the temporary folder (one of 32 static buffers). */
static const char *new_path(const char *what)
{
	static char bufs[32][160];
	static unsigned k;
	char *b = bufs[k++ % 32];

	snprintf(b, sizeof(bufs[0]), "%s/%03u-%s", tmpdir, file_counter++, what);
	return b;
}

/* The error of the call just checked: tests pass &e where they look at it. */
static wb_error e;

/* Fills err with a pattern: a call that succeeds leaves it so. */
static void poison(wb_error *err)
{
	memset(err, 0xa5, sizeof(*err));
}

static bool is_poisoned(const wb_error *err)
{
	wb_error p;

	poison(&p);
	return memcmp(err, &p, sizeof(p)) == 0;
}

/* The error as its one line, "file: message" (one of 4 static buffers). */
static const char *line_of(const wb_error *err)
{
	static char bufs[4][1024];
	static unsigned k;
	char *b = bufs[k++ % 4];

	wb_error_format(err, b, sizeof(bufs[0]));
	return b;
}

/* The kind of a store error of this code: what wb_error_kind_of() says
 * (a row that does not exist is bad input). */
static enum wb_error_kind row_kind(int code)
{
	return wb_error_kind_of(code);
}

/*
 * A call (its return r) failed with -code and said so in e: that code, its
 * kind, no file (the errors about rows and values name none) and, when
 * part is not NULL, part in the message. Then e is poisoned again, so the
 * next check sees only what its own call filled.
 */
#define check_fail(r, code, part) check_fail_at((r), (code), (part), __FILE__, __LINE__)
static void check_fail_at(int r, int code, const char *part, const char *file, int line)
{
	_assert_int_equal((LargestIntegralType)r, (LargestIntegralType)-code, file, line);
	_assert_int_equal(e.code, code, file, line);
	_assert_int_equal(e.kind, row_kind(code), file, line);
	_assert_string_equal(e.file, "", file, line);
	if (part && !strstr(e.message, part)) {
		print_error("\"%s\" does not say \"%s\"\n", e.message, part);
		_fail(file, line);
	}
	poison(&e);
}

/*
 * An open failed: NULL, errno code, and e with that code, its kind (as
 * wb_error_kind_of() says: a missing file is bad input), the
 * file when path is not NULL, and part in the message. e poisoned again.
 */
#define check_open_fail(s, code, path, part) \
	check_open_fail_at((s), (code), (path), (part), __FILE__, __LINE__)
static void check_open_fail_at(wb_store *s, int code, const char *path, const char *part,
                               const char *file, int line)
{
	int err = errno;

	_assert_true(s == NULL, "s == NULL", file, line);
	_assert_int_equal(err, code, file, line);
	_assert_int_equal(e.code, code, file, line);
	_assert_int_equal(e.kind, wb_error_kind_of(code), file, line);
	if (path)
		_assert_string_equal(e.file, path, file, line);
	if (part && !strstr(e.message, part)) {
		print_error("\"%s\" does not say \"%s\"\n", e.message, part);
		_fail(file, line);
	}
	poison(&e);
}

static wb_store *open_new(const char *path)
{
	wb_error err;
	wb_store *s;

	poison(&err);
	s = wb_store_open(path, WB_STORE_CREATE, &err);
	if (!s)
		fprintf(stderr, "# open %s: %s\n", path, line_of(&err));
	assert_non_null(s);
	assert_true(is_poisoned(&err));
	return s;
}

/* An integer from a query on a connection of the test's own. */
static int64_t raw_int(const char *path, const char *sql)
{
	sqlite3 *db;
	sqlite3_stmt *st;
	int64_t v;

	assert_int_equal(sqlite3_open_v2(path, &db, SQLITE_OPEN_READONLY, NULL), SQLITE_OK);
	assert_int_equal(sqlite3_prepare_v2(db, sql, -1, &st, NULL), SQLITE_OK);
	assert_int_equal(sqlite3_step(st), SQLITE_ROW);
	v = sqlite3_column_int64(st, 0);
	sqlite3_finalize(st);
	sqlite3_close(db);
	return v;
}

static char *raw_text(const char *path, const char *sql)
{
	sqlite3 *db;
	sqlite3_stmt *st;
	char *v;

	assert_int_equal(sqlite3_open_v2(path, &db, SQLITE_OPEN_READONLY, NULL), SQLITE_OK);
	assert_int_equal(sqlite3_prepare_v2(db, sql, -1, &st, NULL), SQLITE_OK);
	assert_int_equal(sqlite3_step(st), SQLITE_ROW);
	v = strdup((const char *)sqlite3_column_text(st, 0));
	sqlite3_finalize(st);
	sqlite3_close(db);
	return v;
}

/* Runs sql on a read-write connection of the test's own; SQLite's code. */
static int raw_exec(const char *path, const char *sql)
{
	sqlite3 *db;
	int rc;

	assert_int_equal(sqlite3_open_v2(path, &db, SQLITE_OPEN_READWRITE, NULL), SQLITE_OK);
	sqlite3_busy_timeout(db, 5000);
	rc = sqlite3_exec(db, sql, NULL, NULL, NULL);
	sqlite3_close(db);
	return rc;
}

static char *slurp(const char *path, size_t *ret_len)
{
	FILE *f = fopen(path, "rb");
	char *b;
	long n;

	assert_non_null(f);
	assert_int_equal(fseek(f, 0, SEEK_END), 0);
	n = ftell(f);
	assert_true(n >= 0);
	rewind(f);
	b = malloc((size_t)n + 1);
	assert_non_null(b);
	assert_int_equal(fread(b, 1, (size_t)n, f), (size_t)n);
	b[n] = '\0';
	fclose(f);
	if (ret_len)
		*ret_len = (size_t)n;
	return b;
}

static bool is_dir(const char *path)
{
	struct stat st;

	return stat(path, &st) == 0 && S_ISDIR(st.st_mode);
}

static void hex_of(const char *text, char hex[WB_SHA256_HEX_SIZE])
{
	uint8_t d[WB_SHA256_DIGEST_SIZE];

	wb_sha256_digest(text, strlen(text), d);
	wb_sha256_to_hex(d, hex);
}

static const char cal_text[] = "<?xml version=\"1.0\"?>\n<FTSensor Serial=\"FT90017\"/>\n";
static const char rig_text[] = "[daq]\nrate_hz = 2000\n";

/* The wing, calibration and rig every run of these tests uses. */
struct basics {
	int64_t wing, cal, rig;
};

static struct basics add_basics(wb_store *s)
{
	struct wb_store_calibration cal = {
		.contents = cal_text,
		.serial = "FT90017",
		.force_units = "N",
		.torque_units = "N-mm",
	};
	struct basics b;

	for (int i = 0; i < 6; i++)
		cal.matrix[i][i] = 1.0 + i / 7.0;
	assert_int_equal(wb_store_wing_get_or_add(s, "Wing8235", 0.5, 0.8, 1.55, &b.wing, NULL), 0);
	assert_int_equal(wb_store_calibration_get_or_add(s, &cal, &b.cal, NULL), 0);
	assert_int_equal(wb_store_rig_get_or_add(s, rig_text, &b.rig, NULL), 0);
	return b;
}

static struct wb_store_run run_template(int64_t wing, const struct basics *b, double freq_hz)
{
	return (struct wb_store_run){
		.wing_id = wing,
		.calibration_id = b->cal,
		.rig_id = b->rig,
		.freq_hz = freq_hz,
		.amplitude_deg = 45,
		.k = 1.282,
		.reps_planned = 3,
		.tare_s = 2,
		.settle_s = 1,
		.measure_s = 10,
		.operator_name = "test",
		.state = WB_STORE_RUN_DONE,
	};
}

static int64_t add_run(wb_store *s, const struct wb_store_run *run)
{
	int64_t id = 0;
	wb_error err;
	int r = wb_store_run_add(s, run, &id, &err);

	if (r < 0)
		fprintf(stderr, "# run_add: %s\n", line_of(&err));
	assert_int_equal(r, 0);
	assert_true(id > 0);
	return id;
}

static void add_reps(wb_store *s, int64_t run, unsigned n)
{
	for (unsigned i = 1; i <= n; i++) {
		struct wb_store_rep rep = {
			.rep = i,
			.samples = 20000 + i,
			.measured_freq_hz = 20.01,
			.bias_v = { 0.1, 0.2, 0.3, 0.4, 0.5, (double)NAN },
			.saturated_samples = i - 1,
			.overruns = 0,
		};
		char *rel = NULL;
		char name[64];

		wb_error err;
		assert_int_equal(wb_store_rep_trace_path(s, run, i, &rel, NULL, NULL), 0);
		rep.trace_path = rel;
		snprintf(name, sizeof(name), "run %" PRId64 " rep %u", run, i);
		hex_of(name, rep.sha256_hex);
		int r = wb_store_rep_add(s, run, &rep, &err);
		if (r < 0)
			fprintf(stderr, "# rep_add: %s\n", line_of(&err));
		assert_int_equal(r, 0);
		free(rel);
	}
}

static const struct wb_store_analysis default_settings = {
	.is_default = true,
	.filter_kind = "cheby2-zero-phase-cyclic",
	.filter = { .order = 4, .atten_db = 40, .cutoff_mult = 8 },
	.padding = "cyclic",
};

/* A result of the default settings at 20 Hz (its rep_mean_lift_n and
 * reps still to be set). */
static struct wb_result result_of(double mean_lift_n, double ci95_n)
{
	return (struct wb_result){
		.mean_lift_n = mean_lift_n,
		.peak_lift_n = 2 * mean_lift_n,
		.min_lift_n = -mean_lift_n,
		.rep_sd_n = isnan(ci95_n) ? (double)NAN : ci95_n / 2,
		.ci95_n = ci95_n,
		.mean_power_w = 1.5,
		.energy_per_cycle_j = 1.5 / 20,
		.lift_per_watt = mean_lift_n / 1.5,
		.power_loading_g_per_w = mean_lift_n * 1000 / 9.80665 / 1.5,
		.cycles = 190,
		.samples_per_cycle = 100,
		.stopband_hz = 160,
	};
}

/* Adds res with nreps mean lifts, res's mean + 0.001 i; not default:
 * settings with a cut-off of 100 Hz. */
static int64_t add_analysis(wb_store *s, int64_t run, bool is_default, const struct wb_result *res,
                            unsigned nreps)
{
	struct wb_store_analysis a = default_settings;
	struct wb_result in = *res;
	double means[16];
	int64_t id = 0;
	wb_error err;
	int r;

	a.is_default = is_default;
	if (!is_default) {
		a.filter.cutoff_mult = 0;
		a.filter.cutoff_hz = 100;
		in.stopband_hz = 100;
	}
	for (unsigned i = 0; i < nreps; i++)
		means[i] = res->mean_lift_n + 0.001 * i;
	in.rep_mean_lift_n = means;
	in.reps = nreps;
	r = wb_store_analysis_add(s, run, &a, &in, &id, &err);
	if (r < 0)
		fprintf(stderr, "# analysis_add: %s\n", line_of(&err));
	assert_int_equal(r, 0);
	assert_true(id > 0);
	return id;
}

static int rm_entry(const char *path, const struct stat *st, int flag, struct FTW *ftw)
{
	/* Trace files are made read-only by the trace writer; remove() does
	 * not care. */
	return remove(path);
}

static int group_setup(void **state)
{
	tu_seed();
	poison(&e);
	if (wb_store_schema_version() == 0) {
		fprintf(stderr,
		        "# this build has no migrations built in: lib/meson.build must "
		        "generate store-migrations.h from schemas/*.sql (schemas/README.md)\n");
		return -1;
	}
	if (!mkdtemp(tmpdir))
		return -1;
	return 0;
}

static int group_teardown(void **state)
{
	if (strstr(tmpdir, "XXXXXX"))
		return 0; /* never made */
	return nftw(tmpdir, rm_entry, 16, FTW_DEPTH | FTW_PHYS);
}

/* ---- opening, versions, migrations -------------------------------------- */

static void test_create_reopen(void **state)
{
	const char *path = new_path("results.db");
	char trace_dir[256];
	struct basics b;
	int64_t id;
	wb_store *s;

	assert_true(wb_store_schema_version() >= 1);
	s = open_new(path);
	assert_string_equal(wb_store_path(s), path);
	snprintf(trace_dir, sizeof(trace_dir), "%.*s.traces", (int)(strlen(path) - 3), path);
	assert_string_equal(wb_store_trace_dir(s), trace_dir);
	assert_true(is_dir(trace_dir));
	/* Calls that succeed say nothing. */
	assert_int_equal(wb_store_begin(s, &e), 0);
	assert_int_equal(wb_store_rollback(s, &e), 0);
	assert_true(is_poisoned(&e));
	b = add_basics(s);
	s = wb_store_close(s);
	assert_null(s);
	assert_null(wb_store_close(NULL));

	assert_int_equal(raw_int(path, "PRAGMA user_version"), wb_store_schema_version());
	assert_int_equal(raw_int(path, "PRAGMA application_id"), WB_STORE_APPLICATION_ID);

	/* Again, without WB_STORE_CREATE: the same rows. */
	s = wb_store_open(path, 0, &e);
	assert_non_null(s);
	assert_true(is_poisoned(&e));
	assert_int_equal(wb_store_wing_get_or_add(s, "Wing8235", 0.5, 0.8, 1.55, &id, &e), 0);
	assert_int_equal(id, b.wing);
	wb_store_close(s);

	/* Read-only: reads work, writes do not. */
	s = wb_store_open(path, WB_STORE_READONLY, &e);
	assert_non_null(s);
	struct wb_store_calibration cal;
	assert_int_equal(wb_store_calibration_get(s, b.cal, &cal, &e), 0);
	assert_string_equal(cal.serial, "FT90017");
	wb_store_calibration_clear(&cal);
	assert_true(is_poisoned(&e));
	check_fail(wb_store_wing_get_or_add(s, "Wing8235", 0.5, 0.9, 1.6, &id, &e), EROFS,
	           "read-only");
	check_fail(wb_store_begin(s, &e), EROFS, "read-only");
	wb_store_close(s);

	/* A relative path is made absolute. */
	char cwd[4096];
	assert_non_null(getcwd(cwd, sizeof(cwd)));
	assert_int_equal(chdir(tmpdir), 0);
	s = wb_store_open("relative.db", WB_STORE_CREATE, &e);
	assert_int_equal(chdir(cwd), 0);
	assert_non_null(s);
	char expect[512];
	snprintf(expect, sizeof(expect), "%s/relative.traces", tmpdir);
	assert_string_equal(wb_store_trace_dir(s), expect);
	assert_true(is_dir(expect));
	wb_store_close(s);
}

static void test_pragmas(void **state)
{
	const char *path = new_path("pragmas.db");
	wb_store *s = open_new(path);
	struct wb_store_rep rep = { .rep = 1, .trace_path = "run-000099/rep-01.wbt" };
	char *mode;

	/* WAL is a property of the file: another connection sees it. */
	mode = raw_text(path, "PRAGMA journal_mode");
	assert_string_equal(mode, "wal");
	free(mode);

	/* Foreign keys are per connection: the store's must refuse a
	 * repetition of a run that does not exist (no look-up before the
	 * insert: the foreign key is what refuses it). */
	hex_of("x", rep.sha256_hex);
	check_fail(wb_store_rep_add(s, 99, &rep, &e), ENOENT, "no such run");
	assert_int_equal(raw_int(path, "SELECT count(*) FROM repetition"), 0);
	wb_store_close(s);
}

/* The migrations of schemas/, sorted by name (NULL-terminated list of
 * malloc'd names). */
static char **schema_files(const char *dir, size_t *ret_n)
{
	struct dirent **ents;
	char **names;
	size_t k = 0;
	int n = scandir(dir, &ents, NULL, alphasort);

	assert_true(n >= 0);
	names = calloc((size_t)n + 1, sizeof(*names));
	assert_non_null(names);
	for (int i = 0; i < n; i++) {
		size_t len = strlen(ents[i]->d_name);
		if (len > 4 && strcmp(ents[i]->d_name + len - 4, ".sql") == 0)
			names[k++] = strdup(ents[i]->d_name);
		free(ents[i]);
	}
	free(ents);
	*ret_n = k;
	return names;
}

static void test_schema_files(void **state)
{
	const char *src = getenv("WB_SOURCE");
	const struct wb_store_migration *builtin;
	size_t nfiles, nbuiltin;
	char dir[1024];
	char **names;

	if (!src) {
		fprintf(stderr, "# WB_SOURCE not set: schemas/ not checked\n");
		skip();
	}
	snprintf(dir, sizeof(dir), "%s/schemas", src);
	names = schema_files(dir, &nfiles);
	builtin = wb_store_builtin_migrations(&nbuiltin);
	assert_true(nfiles >= 1);
	assert_int_equal(nbuiltin, nfiles);
	assert_int_equal(wb_store_schema_version(), nfiles);

	for (size_t i = 0; i < nfiles; i++) {
		char path[1200], num[24];
		char *text;
		sqlite3 *db;
		char *msg = NULL;

		/* Numbered from 001, no gap, in order. */
		snprintf(num, sizeof(num), "%03zu-", i + 1);
		assert_memory_equal(names[i], num, 4);

		/* What the library has built in is the file, byte for byte. */
		snprintf(path, sizeof(path), "%s/%s", dir, names[i]);
		text = slurp(path, NULL);
		assert_string_equal(builtin[i].name, names[i]);
		size_t len = 0;
		for (const char *const *l = builtin[i].lines; *l; l++)
			len += strlen(*l);
		char *joined = malloc(len + 1), *p = joined;
		for (const char *const *l = builtin[i].lines; *l; l++)
			p = stpcpy(p, *l);
		/* The generator turns every line into "line\n", the last too. */
		size_t tl = strlen(text);
		assert_true(len == tl || (len == tl + 1 && joined[tl] == '\n'));
		assert_memory_equal(joined, text, tl);
		free(joined);
		free(text);

		/* Migrations 1..i+1 load into an in-memory database, in order. */
		assert_int_equal(sqlite3_open(":memory:", &db), SQLITE_OK);
		for (size_t j = 0; j <= i; j++) {
			snprintf(path, sizeof(path), "%s/%s", dir, names[j]);
			text = slurp(path, NULL);
			int rc = sqlite3_exec(db, text, NULL, NULL, &msg);
			if (rc != SQLITE_OK)
				fprintf(stderr, "# %s: %s\n", names[j], msg);
			assert_int_equal(rc, SQLITE_OK);
			free(text);
		}
		assert_int_equal(sqlite3_exec(db,
		                              "PRAGMA foreign_key_check; "
		                              "SELECT * FROM run_result; "
		                              "SELECT * FROM run_default_analysis",
		                              NULL, NULL, NULL),
		                 SQLITE_OK);
		sqlite3_close(db);
	}
	for (size_t i = 0; i < nfiles; i++)
		free(names[i]);
	free(names);
}

/* A test-only version 2 and 3 on top of the real first migration: 2 reads
 * the data 1's tables hold, 3 changes what 2 made; so the order shows. */
static const char *const m2_lines[] = {
	"CREATE TABLE extra (n_layouts INTEGER);\n",
	"INSERT INTO extra SELECT count(*) FROM layout;\n",
	NULL,
};
static const char *const m3_lines[] = {
	"ALTER TABLE extra ADD COLUMN note TEXT DEFAULT 'three';\n",
	"UPDATE extra SET n_layouts = n_layouts * 10;\n",
	NULL,
};
static const char *const bad_lines[] = {
	"CREATE TABLE half_done (x);\n",
	"THIS IS NOT SQL;\n",
	NULL,
};

static void test_migrations(void **state)
{
	const struct wb_store_migration *builtin;
	struct wb_store_migration list[3];
	const char *path = new_path("migrate.db");
	size_t n;
	int64_t id, wing;
	wb_store *s;

	builtin = wb_store_builtin_migrations(&n);
	assert_true(n >= 1);
	list[0] = builtin[0];
	list[1] = (struct wb_store_migration){ "002-test.sql", m2_lines };
	list[2] = (struct wb_store_migration){ "003-test.sql", m3_lines };

	/* A version-1 database with data. */
	s = wb_store_open_with(path, WB_STORE_CREATE, list, 1, &e);
	assert_non_null(s);
	assert_int_equal(wb_store_wing_get_or_add(s, "Wing6535", 0.5, 0.8, (double)NAN, &wing, &e),
	                 0);
	wb_store_close(s);
	assert_int_equal(raw_int(path, "PRAGMA user_version"), 1);

	/* Read-only, an older database is refused: it cannot be migrated. */
	s = wb_store_open_with(path, WB_STORE_READONLY, list, 3, &e);
	check_open_fail(s, EROFS, path, "database version 1 is older than this wingbench (3)");

	/* A failing migration changes nothing: still version 1. */
	struct wb_store_migration bad[2] = { list[0], { "002-bad.sql", bad_lines } };
	s = wb_store_open_with(path, 0, bad, 2, &e);
	check_open_fail(s, EINVAL, path, "002-bad.sql");
	assert_int_equal(raw_int(path, "PRAGMA user_version"), 1);
	assert_int_equal(raw_int(path, "SELECT count(*) FROM sqlite_master WHERE name = "
	                               "'half_done'"),
	                 0);

	/* Opened by a build with versions 2 and 3: both applied, in order. */
	s = wb_store_open_with(path, 0, list, 3, &e);
	if (!s)
		fprintf(stderr, "# %s\n", line_of(&e));
	assert_non_null(s);
	assert_int_equal(wb_store_wing_get_or_add(s, "Wing6535", 0.5, 0.8, (double)NAN, &id, NULL),
	                 0);
	assert_int_equal(id, wing);
	wb_store_close(s);
	assert_int_equal(raw_int(path, "PRAGMA user_version"), 3);
	assert_int_equal(raw_int(path, "SELECT n_layouts FROM extra"), 10);
	char *note = raw_text(path, "SELECT note FROM extra");
	assert_string_equal(note, "three");
	free(note);

	/* Opened again: nothing applied twice. */
	s = wb_store_open_with(path, 0, list, 3, NULL);
	assert_non_null(s);
	wb_store_close(s);
	assert_int_equal(raw_int(path, "SELECT count(*) FROM extra"), 1);

	/* And the version-3 file is newer than a build with 1. */
	s = wb_store_open_with(path, 0, list, 1, &e);
	check_open_fail(s, EPROTONOSUPPORT, path, "database version 3 is newer");
}

static void test_newer_refused(void **state)
{
	const char *path = new_path("newer.db");
	char pragma[64], expect[400], message[160];
	unsigned v = wb_store_schema_version();
	wb_error got;
	wb_store *s = open_new(path);

	wb_store_close(s);
	snprintf(pragma, sizeof(pragma), "PRAGMA user_version = %u", v + 1);
	assert_int_equal(raw_exec(path, pragma), SQLITE_OK);

	s = wb_store_open(path, 0, &e);
	got = e;
	check_open_fail(s, EPROTONOSUPPORT, path, NULL);
	snprintf(message, sizeof(message),
	         "database version %u is newer than this "
	         "wingbench (%u): upgrade wingbench",
	         v + 1, v);
	snprintf(expect, sizeof(expect), "%s: %s", path, message);
	/* The path in the file, the rest in the message: the line as before. */
	assert_string_equal(line_of(&got), expect);
	assert_string_equal(got.message, message);
	assert_true(wb_error_is_input(&got));
	s = wb_store_open(path, WB_STORE_READONLY, &e);
	check_open_fail(s, EPROTONOSUPPORT, path, message);
	/* The file is left as it was. */
	assert_int_equal(raw_int(path, "PRAGMA user_version"), v + 1);
}

static void test_missing_and_corrupt(void **state)
{
	const char *missing = new_path("missing.db");
	const char *junk = new_path("junk.db");
	const char *foreign = new_path("foreign.db");
	char *before, *after, expect[256];
	wb_error got;
	size_t len_before, len_after;
	uint8_t bytes[8192];
	wb_store *s;
	FILE *f;

	/* A missing file, read-only or without WB_STORE_CREATE. */
	s = wb_store_open(missing, WB_STORE_READONLY, &e);
	got = e;
	check_open_fail(s, ENOENT, missing, "No such file");
	snprintf(expect, sizeof(expect), "%s: No such file or directory", missing);
	assert_string_equal(line_of(&got), expect);
	s = wb_store_open(missing, WB_STORE_READONLY | WB_STORE_CREATE, &e);
	check_open_fail(s, ENOENT, missing, NULL);
	s = wb_store_open(missing, 0, NULL);
	assert_null(s);
	assert_int_equal(errno, ENOENT);
	assert_int_equal(access(missing, F_OK), -1);

	/* Random bytes: refused, not touched. */
	for (size_t i = 0; i < sizeof(bytes); i++)
		bytes[i] = (uint8_t)tu_next();
	f = fopen(junk, "wb");
	assert_non_null(f);
	assert_int_equal(fwrite(bytes, 1, sizeof(bytes), f), sizeof(bytes));
	fclose(f);
	before = slurp(junk, &len_before);
	for (int pass = 0; pass < 3; pass++) {
		unsigned flags = pass == 0 ? 0 : pass == 1 ? WB_STORE_CREATE : WB_STORE_READONLY;
		s = wb_store_open(junk, flags, &e);
		got = e;
		check_open_fail(s, EBADMSG, junk, "not a database");
		/* Bad input: the user named a file that is no database. */
		assert_true(wb_error_is_input(&got));
		assert_non_null(strstr(line_of(&got), junk));
	}
	after = slurp(junk, &len_after);
	assert_int_equal(len_after, len_before);
	assert_memory_equal(after, before, len_before);
	free(before);
	free(after);

	/* An SQLite header followed by garbage is corrupt too. */
	memcpy(bytes, "SQLite format 3", 16);
	f = fopen(junk, "wb");
	assert_non_null(f);
	assert_int_equal(fwrite(bytes, 1, sizeof(bytes), f), sizeof(bytes));
	fclose(f);
	s = wb_store_open(junk, 0, &e);
	check_open_fail(s, EBADMSG, junk, NULL);

	/* Another program's SQLite database. */
	sqlite3 *db;
	assert_int_equal(sqlite3_open(foreign, &db), SQLITE_OK);
	assert_int_equal(sqlite3_exec(db, "CREATE TABLE photos (x)", NULL, NULL, NULL), SQLITE_OK);
	sqlite3_close(db);
	s = wb_store_open(foreign, 0, &e);
	check_open_fail(s, EBADMSG, foreign, "not a wingbench database");

	/* Paths that cannot be databases. */
	s = wb_store_open(":memory:", WB_STORE_CREATE, &e);
	check_open_fail(s, EINVAL, NULL, "invalid database path");
	const char *traces = new_path("x.traces");
	s = wb_store_open(traces, WB_STORE_CREATE, &e);
	check_open_fail(s, EINVAL, traces, ".traces");
}

static void test_trace_dir(void **state)
{
	static const struct {
		const char *name, *dir;
	} cases[] = {
		{ "a.db", "a.traces" },
		{ "b", "b.traces" },
		{ "c.d.sqlite", "c.d.traces" },
		{ ".hidden", ".hidden.traces" },
	};
	char *rel = NULL, *abs = NULL;
	char expect[512];

	for (size_t i = 0; i < sizeof(cases) / sizeof(cases[0]); i++) {
		char path[256];
		snprintf(path, sizeof(path), "%s/%s", tmpdir, cases[i].name);
		wb_store *s = open_new(path);
		snprintf(expect, sizeof(expect), "%s/%s", tmpdir, cases[i].dir);
		assert_string_equal(wb_store_trace_dir(s), expect);
		assert_true(is_dir(expect));
		if (i == 0) {
			assert_int_equal(wb_store_rep_trace_path(s, 42, 3, &rel, &abs, &e), 0);
			assert_true(is_poisoned(&e));
			assert_string_equal(rel, "run-000042/rep-03.wbt");
			snprintf(expect, sizeof(expect), "%s/a.traces/run-000042/rep-03.wbt",
			         tmpdir);
			assert_string_equal(abs, expect);
			snprintf(expect, sizeof(expect), "%s/a.traces/run-000042", tmpdir);
			assert_true(is_dir(expect));
			free(rel);
			free(abs);
			assert_int_equal(wb_store_rep_trace_path(s, 42, 4, NULL, NULL, NULL), 0);
			check_fail(wb_store_rep_trace_path(s, 0, 1, &rel, NULL, &e), EINVAL,
			           "trace path: run 0");
			check_fail(wb_store_rep_trace_path(s, 1, 0, &rel, NULL, &e), EINVAL,
			           "repetition 0");
		}
		wb_store_close(s);
	}
}

/* ---- wings, mechanisms, calibrations, rigs ------------------------------- */

static void test_layout_parse(void **state)
{
	static const struct {
		const char *name;
		unsigned alpha, beta;
	} good[] = {
		{ "Wing8235", 82, 35 }, { "Wing5424", 54, 24 }, { "Wing3535", 35, 35 },
		{ "Wing8638", 86, 38 }, { "Wing0535", 5, 35 },  { "Wing0101", 1, 1 },
		{ "Wing8989", 89, 89 }, { "Wing00", 0, 0 },
	};
	static const char *const bad[] = {
		"Wing82",   "Wing8",    "Wing823",   "Wing82355",    "wing8235", "WING8235",
		"Wing9935", "Wing8290", "Wing9000",  "Wing8200",     "Wing0035", "Wing0000",
		"Wing",     "",         " Wing8235", "Wing8235 ",    "Wing82a5", "Wing+8235",
		"Wing-1",   "Wing0",    "Wing000",   "Wing８２３５",
	};
	unsigned a, b;

	for (size_t i = 0; i < sizeof(good) / sizeof(good[0]); i++) {
		a = b = 999;
		assert_int_equal(wb_store_layout_parse(good[i].name, &a, &b), 0);
		assert_int_equal(a, good[i].alpha);
		assert_int_equal(b, good[i].beta);
		assert_int_equal(wb_store_layout_parse(good[i].name, NULL, NULL), 0);
	}
	for (size_t i = 0; i < sizeof(bad) / sizeof(bad[0]); i++) {
		a = b = 999;
		if (wb_store_layout_parse(bad[i], &a, &b) != -EINVAL)
			fail_msg("accepted \"%s\"", bad[i]);
		assert_int_equal(a, 999);
		assert_int_equal(b, 999);
	}
	assert_int_equal(wb_store_layout_parse(NULL, &a, &b), -EINVAL);
}

static void test_parts(void **state)
{
	wb_store *s = open_new(new_path("parts.db"));
	struct wb_store_calibration cal = {
		.contents = cal_text, .serial = "FT90017", .force_units = "N", .torque_units = "N-mm",
	}, back;
	struct wb_linkage table4 = { 3.48, 8.96, 10.00, 10.04 }, bad = { 10, 1, 1, 1 };
	struct wb_store_mechanism mech;
	int64_t w1, w2, w3, w4, m1, m2, c1, c2, r1, r2, r3, keep = 12345;
	char hex[WB_SHA256_HEX_SIZE], *text = NULL;

	/* Wings: the same is found again; an unknown mass is its own. */
	assert_int_equal(wb_store_wing_get_or_add(s, "Wing8235", 0.5, 0.8, 1.55, &w1, &e), 0);
	assert_int_equal(wb_store_wing_get_or_add(s, "Wing8235", 0.5, 0.8, 1.55, &w2, &e), 0);
	assert_int_equal(w1, w2);
	assert_int_equal(wb_store_wing_get_or_add(s, "Wing8235", 0.5, 0.8, (double)NAN, &w3, &e),
	                 0);
	assert_int_not_equal(w3, w1);
	assert_int_equal(wb_store_wing_get_or_add(s, "Wing8235", 0.5, 0.8, (double)NAN, &w4, &e),
	                 0);
	assert_int_equal(w4, w3);
	assert_int_equal(wb_store_wing_get_or_add(s, "Wing8235", 0.8, 0.5, 1.55, &w4, &e), 0);
	assert_int_not_equal(w4, w1);
	assert_true(is_poisoned(&e));
	check_fail(wb_store_wing_get_or_add(s, "Wing9935", 0.5, 0.8, 1.55, &keep, &e), EINVAL,
	           "Wing9935");
	check_fail(wb_store_wing_get_or_add(s, "Wing8235", 0, 0.8, 1.55, &keep, &e), EINVAL,
	           "vein diameters");
	check_fail(wb_store_wing_get_or_add(s, "Wing8235", 0.5, (double)INFINITY, 1.55, &keep, &e),
	           EINVAL, "vein diameters");
	check_fail(wb_store_wing_get_or_add(s, "Wing8235", 0.5, 0.8, -1, &keep, &e), EINVAL,
	           "wing mass");
	assert_int_equal(keep, 12345);

	/* Mechanisms: Table 4, derived figures from lib/linkage. */
	assert_int_equal(wb_store_mechanism_get_or_add(s, &table4, &m1, &e), 0);
	assert_int_equal(wb_store_mechanism_get_or_add(s, &table4, &m2, &e), 0);
	assert_int_equal(m1, m2);
	assert_int_equal(wb_store_mechanism_get(s, m1, &mech, &e), 0);
	assert_true(is_poisoned(&e));
	assert_true(mech.rods.coupler_mm == 8.96 && mech.rods.frame_mm == 10.04);
	assert_true(fabs(mech.k - 1.282) < 0.002);
	assert_true(fabs(mech.swing_deg - 45) < 0.5);
	assert_true(fabs(mech.gamma_min_deg - 40.0) < 0.5);
	int r = wb_store_mechanism_get_or_add(s, &bad, &keep, &e);
	assert_int_not_equal(r, 0);
	/* Not a crank-rocker: the linkage's own error (EINVAL or EDOM), bad input. */
	check_fail(r, -r, "mechanism: ");
	assert_int_equal(keep, 12345);
	check_fail(wb_store_mechanism_get(s, 999, &mech, &e), ENOENT,
	           "mechanism 999: no such mechanism");

	/* Calibrations: keyed by the file's SHA-256; the matrix bit for bit. */
	for (int i = 0; i < 36; i++)
		cal.matrix[i / 6][i % 6] = tu_gauss() * pow(10, tu_uniform(-8, 8));
	assert_int_equal(wb_store_calibration_get_or_add(s, &cal, &c1, &e), 0);
	assert_int_equal(wb_store_calibration_get_or_add(s, &cal, &c2, &e), 0);
	assert_int_equal(c1, c2);
	assert_int_equal(wb_store_calibration_get(s, c1, &back, &e), 0);
	assert_true(is_poisoned(&e));
	assert_memory_equal(back.matrix, cal.matrix, sizeof(cal.matrix));
	hex_of(cal_text, hex);
	assert_string_equal(back.sha256_hex, hex);
	assert_string_equal(back.contents, cal_text);
	assert_string_equal(back.torque_units, "N-mm");
	wb_store_calibration_clear(&back);
	cal.matrix[2][3] = (double)NAN;
	check_fail(wb_store_calibration_get_or_add(s, &cal, &keep, &e), EINVAL,
	           "matrix element [2][3]");
	cal.matrix[2][3] = 0;
	cal.serial = "";
	check_fail(wb_store_calibration_get_or_add(s, &cal, &keep, &e), EINVAL,
	           "must not be empty");
	check_fail(wb_store_calibration_get(s, 999, &back, &e), ENOENT,
	           "calibration 999: no such calibration");

	/* Rigs: keyed by their contents' SHA-256. */
	assert_int_equal(wb_store_rig_get_or_add(s, rig_text, &r1, &e), 0);
	assert_int_equal(wb_store_rig_get_or_add(s, rig_text, &r2, &e), 0);
	assert_int_equal(r1, r2);
	assert_int_equal(wb_store_rig_get_or_add(s, "[daq]\nrate_hz = 4000\n", &r3, &e), 0);
	assert_int_not_equal(r3, r1);
	assert_int_equal(wb_store_rig_get(s, r1, &text, hex, &e), 0);
	assert_true(is_poisoned(&e));
	assert_string_equal(text, rig_text);
	free(text);
	char hex2[WB_SHA256_HEX_SIZE];
	hex_of(rig_text, hex2);
	assert_string_equal(hex, hex2);
	check_fail(wb_store_rig_get(s, 999, &text, NULL, &e), ENOENT,
	           "rig configuration 999: no such rig configuration");
	check_fail(wb_store_rig_get_or_add(s, NULL, &keep, &e), EINVAL, "rig: no contents");
	wb_store_close(s);
}

/* ---- runs and repetitions ------------------------------------------------ */

struct list_acc {
	int64_t ids[64];
	size_t n;
};

static int list_cb(const struct wb_store_run *run, void *userdata)
{
	struct list_acc *acc = userdata;

	assert_true(acc->n < 64);
	assert_non_null(run->layout);
	acc->ids[acc->n++] = run->id;
	return 0;
}

static int list_stop(const struct wb_store_run *run, void *userdata)
{
	(*(int *)userdata)++;
	return -ECANCELED;
}

static void test_runs(void **state)
{
	wb_store *s = open_new(new_path("runs.db"));
	struct basics b = add_basics(s);
	struct wb_store_run run = run_template(b.wing, &b, 20), back;
	struct wb_store_run_filter filter = { 0 };
	struct list_acc acc = { 0 };
	struct wb_linkage table4 = { 3.48, 8.96, 10.00, 10.04 };
	int64_t id, id2, id3, wing2, keep = 777;
	int calls = 0;

	/* Bad values, missing parents. */
	struct wb_store_run bad = run;
	bad.freq_hz = 0;
	check_fail(wb_store_run_add(s, &bad, &keep, &e), EINVAL, "frequency 0 Hz");
	bad = run;
	bad.amplitude_deg = 180;
	check_fail(wb_store_run_add(s, &bad, &keep, &e), EINVAL, "amplitude 180 deg");
	bad = run;
	bad.k = 0.9;
	check_fail(wb_store_run_add(s, &bad, &keep, &e), EINVAL, "k 0.9");
	bad = run;
	bad.reps_planned = 0;
	check_fail(wb_store_run_add(s, &bad, &keep, &e), EINVAL, "0 repetitions planned");
	bad = run;
	bad.state = WB_STORE_RUN_FAILED;
	check_fail(wb_store_run_add(s, &bad, &keep, &e), EINVAL, "needs a reason");
	bad = run;
	bad.wing_id = 999;
	check_fail(wb_store_run_add(s, &bad, &keep, &e), ENOENT, "no wing 999");
	bad = run;
	bad.mechanism_id = 5;
	check_fail(wb_store_run_add(s, &bad, &keep, &e), ENOENT, "no mechanism 5");
	assert_int_equal(keep, 777);

	/* A queued run as the daemon makes it, and its life. */
	assert_int_equal(wb_store_mechanism_get_or_add(s, &table4, &run.mechanism_id, NULL), 0);
	run.state = WB_STORE_RUN_QUEUED;
	run.measure_s = (double)NAN;
	id = add_run(s, &run);
	assert_int_equal(wb_store_run_get(s, id, &back, &e), 0);
	assert_true(is_poisoned(&e));
	assert_int_equal(back.id, id);
	assert_int_equal(back.state, WB_STORE_RUN_QUEUED);
	assert_string_equal(back.layout, "Wing8235");
	assert_string_equal(back.operator_name, "test");
	assert_null(back.state_reason);
	assert_true(back.inner_mm == 0.5 && back.outer_mm == 0.8 && back.mass_g == 1.55);
	assert_true(back.freq_hz == 20 && back.amplitude_deg == 45 && back.k == 1.282);
	assert_true(isnan(back.measure_s) && back.tare_s == 2 && back.settle_s == 1);
	assert_int_equal(back.mechanism_id, run.mechanism_id);
	assert_int_equal(back.reps_planned, 3);
	assert_int_equal(back.reps_recorded, 0);
	assert_true(back.queued_at_ns > 0);
	assert_int_equal(back.started_at_ns, 0);
	wb_store_run_clear(&back);

	check_fail(wb_store_run_set_state(s, id, WB_STORE_RUN_DONE, NULL, &e), EPERM, "is queued");
	assert_int_equal(wb_store_run_set_state(s, id, WB_STORE_RUN_RUNNING, NULL, &e), 0);
	assert_true(is_poisoned(&e));
	check_fail(wb_store_run_set_state(s, id, WB_STORE_RUN_QUEUED, NULL, &e), EPERM,
	           "is running: it cannot become queued");
	check_fail(wb_store_run_set_state(s, id, WB_STORE_RUN_ABORTED, NULL, &e), EINVAL,
	           "needs a reason");
	assert_int_equal(wb_store_run_set_state(s, id, WB_STORE_RUN_ABORTED, "stop pressed", &e),
	                 0);
	check_fail(wb_store_run_set_state(s, id, WB_STORE_RUN_RUNNING, NULL, &e), EPERM,
	           "is aborted");
	check_fail(wb_store_run_set_state(s, 999, WB_STORE_RUN_RUNNING, NULL, &e), ENOENT,
	           "run 999: no such run");
	check_fail(wb_store_run_set_state(s, id, (enum wb_store_run_state)17, NULL, &e), EINVAL,
	           "unknown state 17");
	assert_int_equal(wb_store_run_get(s, id, &back, NULL), 0);
	assert_int_equal(back.state, WB_STORE_RUN_ABORTED);
	assert_string_equal(back.state_reason, "stop pressed");
	assert_true(back.started_at_ns > 0 && back.ended_at_ns >= back.started_at_ns);
	wb_store_run_clear(&back);
	check_fail(wb_store_run_get(s, 999, &back, &e), ENOENT, "run 999: no such run");

	/* Listing with filters. */
	assert_int_equal(wb_store_wing_get_or_add(s, "Wing6535", 0.5, 1.0, (double)NAN, &wing2,
	                                          NULL),
	                 0);
	run = run_template(b.wing, &b, 20 * (1 + 5e-7));
	id2 = add_run(s, &run);
	run = run_template(wing2, &b, 12);
	id3 = add_run(s, &run);
	assert_int_equal(wb_store_runs_list(s, NULL, list_cb, &acc, &e), 0);
	assert_int_equal(acc.n, 3);
	assert_true(acc.ids[0] == id && acc.ids[1] == id2 && acc.ids[2] == id3);
	acc.n = 0;
	filter.layout = "Wing8235";
	assert_int_equal(wb_store_runs_list(s, &filter, list_cb, &acc, &e), 0);
	assert_int_equal(acc.n, 2);
	acc.n = 0;
	filter.states = 1u << WB_STORE_RUN_DONE;
	assert_int_equal(wb_store_runs_list(s, &filter, list_cb, &acc, &e), 0);
	assert_int_equal(acc.n, 1);
	assert_int_equal(acc.ids[0], id2);
	acc.n = 0;
	filter = (struct wb_store_run_filter){ .freq_hz = 20 };
	assert_int_equal(wb_store_runs_list(s, &filter, list_cb, &acc, &e), 0);
	assert_int_equal(acc.n, 2);
	acc.n = 0;
	filter = (struct wb_store_run_filter){ .freq_hz = 20 * (1 + 3e-6) };
	assert_int_equal(wb_store_runs_list(s, &filter, list_cb, &acc, &e), 0);
	assert_int_equal(acc.n, 0);
	filter = (struct wb_store_run_filter){ .inner_mm = 0.5, .outer_mm = 1.0 };
	assert_int_equal(wb_store_runs_list(s, &filter, list_cb, &acc, &e), 0);
	assert_int_equal(acc.n, 1);
	assert_int_equal(acc.ids[0], id3);
	acc.n = 0;
	filter = (struct wb_store_run_filter){ .amplitude_deg = 45, .k = 1.282, .outer_mm = 0.8 };
	assert_int_equal(wb_store_runs_list(s, &filter, list_cb, &acc, &e), 0);
	assert_int_equal(acc.n, 2);
	assert_true(is_poisoned(&e));
	/* The callback's stop, with its code. */
	check_fail(wb_store_runs_list(s, NULL, list_stop, &calls, &e), ECANCELED,
	           "stopped by the callback");
	assert_int_equal(calls, 1);
	check_fail(wb_store_runs_list(s, NULL, NULL, NULL, &e), EINVAL, "no callback");

	/* State names. */
	enum wb_store_run_state st;
	for (unsigned i = 0; i < WB_STORE_RUN_STATE_MAX; i++) {
		assert_int_equal(wb_store_run_state_from_name(wb_store_run_state_name(
								      (enum wb_store_run_state)i),
		                                              &st),
		                 0);
		assert_int_equal(st, i);
	}
	assert_int_equal(wb_store_run_state_from_name("finished", &st), -EINVAL);
	assert_null(wb_store_run_state_name(WB_STORE_RUN_STATE_MAX));
	wb_store_close(s);
}

static void test_reps(void **state)
{
	const char *path = new_path("reps.db");
	wb_store *s = open_new(path);
	struct basics b = add_basics(s);
	struct wb_store_run run = run_template(b.wing, &b, 20);
	struct wb_store_rep rep = { .rep = 1 }, *reps = NULL;
	int64_t id, empty;
	size_t n = 99;
	char *rel;

	id = add_run(s, &run);
	empty = add_run(s, &run);
	add_reps(s, id, 3);
	assert_int_equal(wb_store_reps_get(s, id, &reps, &n, &e), 0);
	assert_true(is_poisoned(&e));
	assert_int_equal(n, 3);
	for (unsigned i = 0; i < 3; i++) {
		char name[64], hex[WB_SHA256_HEX_SIZE], want[64];
		snprintf(name, sizeof(name), "run %" PRId64 " rep %u", id, i + 1);
		hex_of(name, hex);
		snprintf(want, sizeof(want), "run-%06" PRId64 "/rep-%02u.wbt", id, i + 1);
		assert_int_equal(reps[i].rep, i + 1);
		assert_string_equal(reps[i].trace_path, want);
		assert_string_equal(reps[i].sha256_hex, hex);
		assert_int_equal(reps[i].samples, 20001 + i);
		assert_true(reps[i].measured_freq_hz == 20.01);
		assert_true(reps[i].bias_v[4] == 0.5 && isnan(reps[i].bias_v[5]));
		assert_int_equal(reps[i].saturated_samples, i);
		assert_null(reps[i].source_name);
		assert_true(reps[i].recorded_at_ns > 0);
	}
	reps = wb_store_reps_free(reps, n);
	assert_null(reps);
	assert_int_equal(wb_store_reps_get(s, empty, &reps, &n, NULL), 0);
	assert_int_equal(n, 0);
	wb_store_reps_free(reps, n);
	check_fail(wb_store_reps_get(s, 999, &reps, &n, &e), ENOENT, "run 999: no such run");

	struct wb_store_run back;
	assert_int_equal(wb_store_run_get(s, id, &back, NULL), 0);
	assert_int_equal(back.reps_recorded, 3);
	wb_store_run_clear(&back);

	/* Refused: the same index or trace again, bad paths and digests,
	 * more repetitions than planned (and nothing of it kept). */
	hex_of("again", rep.sha256_hex);
	rep.trace_path = "run-x/rep-01.wbt";
	rep.source_name = "rep01.csv";
	check_fail(wb_store_rep_add(s, id, &rep, &e), EEXIST, "repetition 1: ");
	rep.rep = 4;
	check_fail(wb_store_rep_add(s, id, &rep, &e), EINVAL, "3 planned");
	assert_int_equal(raw_int(path, "SELECT count(*) FROM repetition"), 3);
	rep.rep = 1;
	assert_int_equal(wb_store_rep_trace_path(s, id, 1, &rel, NULL, NULL), 0);
	rep.trace_path = rel;
	check_fail(wb_store_rep_add(s, empty, &rep, &e), EEXIST, "UNIQUE");
	free(rel);
	static const char *const bad_paths[] = {
		"",     "/abs/rep.wbt", "../rep.wbt", "run/../rep.wbt", "./rep.wbt", "run//rep.wbt",
		"run/", "run/.",        NULL,
	};
	for (size_t i = 0; i < sizeof(bad_paths) / sizeof(bad_paths[0]); i++) {
		rep.trace_path = bad_paths[i];
		check_fail(wb_store_rep_add(s, empty, &rep, &e), EINVAL, "trace path");
	}
	rep.trace_path = "elsewhere/rep-01.wbt";
	rep.sha256_hex[3] = 'G';
	check_fail(wb_store_rep_add(s, empty, &rep, &e), EINVAL, "SHA-256");
	hex_of("ok", rep.sha256_hex);
	rep.sha256_hex[3] = 'A';
	check_fail(wb_store_rep_add(s, empty, &rep, &e), EINVAL, "SHA-256");
	hex_of("ok", rep.sha256_hex);
	rep.bias_v[2] = (double)INFINITY;
	check_fail(wb_store_rep_add(s, empty, &rep, &e), EINVAL, "bias of SG2");
	rep.bias_v[2] = 0;
	rep.measured_freq_hz = -1;
	check_fail(wb_store_rep_add(s, empty, &rep, &e), EINVAL, "measured frequency -1 Hz");
	rep.measured_freq_hz = 0; /* no whole cycle: stored as unknown */
	assert_int_equal(wb_store_rep_add(s, empty, &rep, &e), 0);
	assert_true(is_poisoned(&e));
	assert_int_equal(wb_store_reps_get(s, empty, &reps, &n, NULL), 0);
	assert_int_equal(n, 1);
	assert_true(isnan(reps[0].measured_freq_hz));
	assert_string_equal(reps[0].source_name, "rep01.csv");
	wb_store_reps_free(reps, n);
	wb_store_close(s);

	/* Repetitions are never changed, even by hand. */
	assert_int_equal(raw_exec(path, "UPDATE repetition SET samples = 1"), SQLITE_CONSTRAINT);
}

/* ---- analyses ----------------------------------------------------------- */

static void test_analyses(void **state)
{
	const char *path = new_path("analyses.db");
	wb_store *s = open_new(path);
	struct basics b = add_basics(s);
	struct wb_store_run run = run_template(b.wing, &b, 20);
	struct wb_result r1 = result_of(0.25, 0.01), r2 = result_of(0.26, (double)NAN),
			 r3 = result_of(0.30, 0.02);
	struct wb_store_analysis_record rec;
	struct wb_store_analysis a = default_settings;
	double means[3] = { 0.24, 0.25, 0.26 };
	int64_t id, a1, a2, a3, keep = 31;
	char sql[128];

	id = add_run(s, &run);
	add_reps(s, id, 3);
	check_fail(wb_store_analysis_newest(s, id, false, &rec, &e), ENOENT, "has no analysis");
	check_fail(wb_store_analysis_newest(s, 999, false, &rec, &e), ENOENT,
	           "run 999: no such run");

	a1 = add_analysis(s, id, true, &r1, 3);
	a2 = add_analysis(s, id, true, &r2, 3);
	a3 = add_analysis(s, id, false, &r3, 3);
	assert_true(a1 < a2 && a2 < a3);
	assert_int_equal(raw_int(path, "SELECT count(*) FROM analysis"), 3);
	assert_int_equal(raw_int(path, "SELECT count(*) FROM analysis_rep"), 9);

	/* The newest default one, and the newest of all. */
	assert_int_equal(wb_store_analysis_newest(s, id, true, &rec, &e), 0);
	assert_true(is_poisoned(&e));
	assert_int_equal(rec.id, a2);
	assert_int_equal(rec.run_id, id);
	assert_true(rec.settings.is_default);
	assert_string_equal(rec.settings.filter_kind, "cheby2-zero-phase-cyclic");
	assert_string_equal(rec.settings.padding, "cyclic");
	assert_string_equal(rec.settings.software_version, WB_VERSION);
	assert_int_equal(rec.settings.filter.order, 4);
	assert_true(rec.settings.filter.cutoff_mult == 8 && rec.settings.filter.cutoff_hz == 0);
	assert_true(rec.settings.filter.atten_db == 40 && rec.result.stopband_hz == 160);
	assert_true(rec.settings.analysed_at_ns > 0);
	assert_true(rec.result.mean_lift_n == 0.26 && isnan(rec.result.ci95_n) &&
	            isnan(rec.result.rep_sd_n));
	assert_true(rec.result.peak_lift_n == r2.peak_lift_n &&
	            rec.result.min_lift_n == r2.min_lift_n &&
	            rec.result.mean_power_w == r2.mean_power_w &&
	            rec.result.energy_per_cycle_j == r2.energy_per_cycle_j &&
	            rec.result.lift_per_watt == r2.lift_per_watt &&
	            rec.result.power_loading_g_per_w == r2.power_loading_g_per_w);
	assert_int_equal(rec.result.cycles, 190);
	assert_int_equal(rec.result.samples_per_cycle, 100);
	assert_int_equal(rec.result.reps, 3);
	for (unsigned i = 0; i < 3; i++)
		assert_true(rec.result.rep_mean_lift_n[i] == 0.26 + 0.001 * i);
	wb_store_analysis_record_clear(&rec);
	assert_int_equal(wb_store_analysis_newest(s, id, false, &rec, NULL), 0);
	assert_int_equal(rec.id, a3);
	assert_false(rec.settings.is_default);
	assert_true(rec.settings.filter.cutoff_hz == 100 && rec.settings.filter.cutoff_mult == 0);
	assert_true(rec.result.stopband_hz == 100);
	wb_store_analysis_record_clear(&rec);
	assert_int_equal(wb_store_analysis_get(s, a1, &rec, &e), 0);
	assert_true(is_poisoned(&e));
	assert_true(rec.result.mean_lift_n == 0.25 && rec.result.ci95_n == 0.01);
	wb_store_analysis_record_clear(&rec);
	check_fail(wb_store_analysis_get(s, 999, &rec, &e), ENOENT,
	           "analysis 999: no such analysis");

	/* The views agree. */
	snprintf(sql, sizeof(sql), "SELECT id FROM run_default_analysis WHERE run_id = %" PRId64,
	         id);
	assert_int_equal(raw_int(path, sql), a2);
	snprintf(sql, sizeof(sql), "SELECT analysis_id FROM run_result WHERE run_id = %" PRId64,
	         id);
	assert_int_equal(raw_int(path, sql), a2);
	assert_int_equal(raw_int(path, "SELECT count(*) FROM run_default_analysis"), 1);

	/* Refused: wrong repetition count, both or no cutoff, bad results. */
	struct wb_result in = r1;
	in.rep_mean_lift_n = means;
	in.reps = 2;
	check_fail(wb_store_analysis_add(s, id, &a, &in, &keep, &e), EINVAL,
	           "3 repetitions recorded");
	in.reps = 3;
	a.filter.cutoff_hz = 50;
	check_fail(wb_store_analysis_add(s, id, &a, &in, &keep, &e), EINVAL,
	           "either cutoff_mult or cutoff_hz");
	a.filter.cutoff_mult = 0;
	a.filter.cutoff_hz = 0;
	check_fail(wb_store_analysis_add(s, id, &a, &in, &keep, &e), EINVAL,
	           "either cutoff_mult or cutoff_hz");
	a = default_settings;
	a.filter.order = 0;
	check_fail(wb_store_analysis_add(s, id, &a, &in, &keep, &e), EINVAL, "filter order 0");
	a = default_settings;
	a.filter_kind = "";
	check_fail(wb_store_analysis_add(s, id, &a, &in, &keep, &e), EINVAL,
	           "filter kind and padding");
	a = default_settings;
	struct wb_result bad = in;
	bad.mean_lift_n = (double)NAN;
	check_fail(wb_store_analysis_add(s, id, &a, &bad, &keep, &e), EINVAL,
	           "mean, peak and minimum lift");
	bad = in;
	bad.lift_per_watt = (double)INFINITY;
	check_fail(wb_store_analysis_add(s, id, &a, &bad, &keep, &e), EINVAL, "power figures");
	bad = in;
	bad.cycles = 0;
	check_fail(wb_store_analysis_add(s, id, &a, &bad, &keep, &e), EINVAL,
	           "0 cycles of 100 samples");
	bad = in;
	bad.stopband_hz = 0;
	check_fail(wb_store_analysis_add(s, id, &a, &bad, &keep, &e), EINVAL,
	           "stop-band edge 0 Hz");
	bad = in;
	bad.rep_mean_lift_n = NULL;
	check_fail(wb_store_analysis_add(s, id, &a, &bad, &keep, &e), EINVAL,
	           "no per-repetition mean lift");
	check_fail(wb_store_analysis_add(s, id, &a, NULL, &keep, &e), EINVAL,
	           "no settings or results");
	means[1] = (double)NAN;
	check_fail(wb_store_analysis_add(s, id, &a, &in, &keep, &e), EINVAL,
	           "mean lift of repetition 2");
	means[1] = 0.25;
	check_fail(wb_store_analysis_add(s, 999, &a, &in, &keep, &e), ENOENT,
	           "run 999: no such run");
	assert_int_equal(keep, 31);
	/* An undefined power figure is fine. */
	bad = in;
	bad.mean_power_w = bad.energy_per_cycle_j = bad.lift_per_watt = bad.power_loading_g_per_w =
		(double)NAN;
	a.software_version = "wingbench 9.9";
	assert_int_equal(wb_store_analysis_add(s, id, &a, &bad, &keep, &e), 0);
	assert_true(is_poisoned(&e));
	assert_int_equal(wb_store_analysis_get(s, keep, &rec, NULL), 0);
	assert_true(isnan(rec.result.lift_per_watt));
	assert_string_equal(rec.settings.software_version, "wingbench 9.9");
	wb_store_analysis_record_clear(&rec);
	assert_int_equal(raw_int(path, "SELECT count(*) FROM analysis"), 4);
	wb_store_close(s);

	/* Never changed in place, not even by hand. */
	assert_int_equal(raw_exec(path, "UPDATE analysis SET mean_lift_n = 1"), SQLITE_CONSTRAINT);
	assert_int_equal(raw_exec(path, "UPDATE analysis_rep SET mean_lift_n = 1"),
	                 SQLITE_CONSTRAINT);
}

/*
 * A result through the database and back (lib/result.h): every scalar as
 * given, bit for bit (NaN where undefined), the repetitions' mean lift in
 * their index order, the filter from the settings, the frequency from the
 * run and the ensemble's rate from both; no ensemble arrays.
 */
static void test_analysis_result(void **state)
{
	const char *path = new_path("result.db");
	wb_store *s = open_new(path);
	struct basics b = add_basics(s);
	struct wb_store_run run = run_template(b.wing, &b, 17.25);
	static const double lift_n[] = { 0.211, 0.219, 0.224, 0.208 };
	static const double lift[] = { 1, 2, 3 }; /* stands for the ensemble: not kept */
	const struct wb_result res = {
		.mean_lift_n = 0.2155,
		.peak_lift_n = 0.61803398874989479,
		.min_lift_n = -0.14142135623730951,
		.rep_sd_n = 0.0071,
		.ci95_n = 0.0113,
		.mean_power_w = 1.25,
		.energy_per_cycle_j = 1.25 / 17.25,
		.lift_per_watt = 0.2155 / 1.25,
		.power_loading_g_per_w = (double)NAN,
		.peak_lift_ci95_n = 0.031,
		.lift_per_watt_ci95 = 0.0042,
		.power_loading_ci95_g_per_w = (double)NAN,
		.cycles = 321,
		.samples_per_cycle = 64,
		.reps = 4,
		.freq_hz = 99, /* not stored: the run's is read back */
		.order = 6,
		.atten_db = 55,
		.stopband_hz = 73.5,
		.ensemble_rate_hz = 1,
		.rep_mean_lift_n = lift_n,
		.lift_n = lift,
		.lift_raw_n = lift,
	};
	const struct wb_store_analysis a = {
		.filter_kind = "cheby2-zero-phase-cyclic",
		.filter = { .order = 6, .atten_db = 55, .cutoff_hz = 73.5 },
		.padding = "cyclic",
		.software_version = "wingbench 0.0-test",
		.analysed_at_ns = INT64_C(1700000000123456789),
	};
	struct wb_store_analysis_record rec;
	int64_t run_id, id;

	run_id = add_run(s, &run);
	add_reps(s, run_id, 3);
	/* The counts must agree: the run has three repetitions. */
	check_fail(wb_store_analysis_add(s, run_id, &a, &res, &id, &e), EINVAL,
	           "has 3 repetitions recorded; the analysis gives 4 mean lifts");
	run.reps_planned = 4;
	run_id = add_run(s, &run);
	add_reps(s, run_id, 4);
	assert_int_equal(wb_store_analysis_add(s, run_id, &a, &res, &id, &e), 0);
	assert_true(is_poisoned(&e));

	for (int pass = 0; pass < 2; pass++) {
		memset(&rec, 0x5a, sizeof(rec));
		if (pass == 0)
			assert_int_equal(wb_store_analysis_get(s, id, &rec, &e), 0);
		else
			assert_int_equal(wb_store_analysis_newest(s, run_id, false, &rec, &e), 0);
		assert_true(is_poisoned(&e));
		assert_int_equal(rec.id, id);
		assert_int_equal(rec.run_id, run_id);
		assert_false(rec.settings.is_default);
		assert_string_equal(rec.settings.filter_kind, a.filter_kind);
		assert_string_equal(rec.settings.padding, a.padding);
		assert_string_equal(rec.settings.software_version, a.software_version);
		assert_int_equal(rec.settings.analysed_at_ns, a.analysed_at_ns);
		assert_memory_equal(&rec.settings.filter, &a.filter, sizeof(a.filter));

		const struct wb_result *r = &rec.result;
		const double got[] = {
			r->mean_lift_n,        r->peak_lift_n,   r->min_lift_n,
			r->rep_sd_n,           r->ci95_n,        r->mean_power_w,
			r->energy_per_cycle_j, r->lift_per_watt, r->peak_lift_ci95_n,
			r->lift_per_watt_ci95, r->stopband_hz,   r->atten_db,
		};
		const double want[] = {
			res.mean_lift_n,        res.peak_lift_n,   res.min_lift_n,
			res.rep_sd_n,           res.ci95_n,        res.mean_power_w,
			res.energy_per_cycle_j, res.lift_per_watt, res.peak_lift_ci95_n,
			res.lift_per_watt_ci95, res.stopband_hz,   res.atten_db,
		};
		assert_memory_equal(got, want, sizeof(want));
		assert_true(isnan(r->power_loading_g_per_w) &&
		            isnan(r->power_loading_ci95_g_per_w));
		assert_int_equal(r->cycles, 321);
		assert_int_equal(r->samples_per_cycle, 64);
		assert_int_equal(r->order, 6);
		assert_int_equal(r->reps, 4);
		assert_non_null(r->rep_mean_lift_n);
		assert_memory_equal(r->rep_mean_lift_n, lift_n, sizeof(lift_n));
		assert_true(r->freq_hz == 17.25);
		assert_true(r->ensemble_rate_hz == 64 * 17.25);
		assert_null(r->rep);
		assert_null(r->lift_n);
		assert_null(r->lift_sd_n);
		assert_null(r->lift_raw_n);
		assert_null(r->power_w);
		wb_store_analysis_record_clear(&rec);
		assert_null(rec.result.rep_mean_lift_n);
		assert_null(rec.settings.filter_kind);
	}
	/* Not default: compare and the views do not see it. */
	check_fail(wb_store_analysis_newest(s, run_id, true, &rec, &e), ENOENT,
	           "has no default analysis");
	wb_store_analysis_record_clear(NULL);
	wb_store_close(s);
}

/* ---- transactions ------------------------------------------------------- */

static void test_transactions(void **state)
{
	const char *path = new_path("tx.db");
	wb_store *s = open_new(path);
	struct basics b = add_basics(s);
	struct wb_store_run run = run_template(b.wing, &b, 20);
	struct wb_store_rep rep = { .rep = 1, .trace_path = "run-000001/rep-01.wbt" };
	int64_t id, id2;

	check_fail(wb_store_commit(s, &e), EINVAL, "no transaction to commit");
	check_fail(wb_store_rollback(s, &e), EINVAL, "no transaction to roll back");

	/* Rolled back: nothing stays. */
	assert_int_equal(wb_store_begin(s, &e), 0);
	check_fail(wb_store_begin(s, &e), EALREADY, "already open");
	id = add_run(s, &run);
	add_reps(s, id, 2);
	assert_int_equal(wb_store_rollback(s, &e), 0);
	assert_true(is_poisoned(&e));
	assert_int_equal(raw_int(path, "SELECT count(*) FROM run"), 0);
	assert_int_equal(raw_int(path, "SELECT count(*) FROM repetition"), 0);

	/* A failing call inside a transaction takes back only itself. */
	assert_int_equal(wb_store_begin(s, NULL), 0);
	id = add_run(s, &run);
	add_reps(s, id, 2);
	hex_of("dup", rep.sha256_hex);
	rep.trace_path = "run-other/rep-01.wbt";
	check_fail(wb_store_rep_add(s, id, &rep, &e), EEXIST, NULL);
	check_fail(wb_store_rep_add(s, id + 100, &rep, &e), ENOENT, "no such run");
	/* Others do not see it before the commit... */
	assert_int_equal(raw_int(path, "SELECT count(*) FROM run"), 0);
	id2 = add_run(s, &run);
	assert_int_equal(wb_store_commit(s, &e), 0);
	assert_true(is_poisoned(&e));
	/* ...and see all of it after. */
	assert_int_equal(raw_int(path, "SELECT count(*) FROM run"), 2);
	assert_int_equal(raw_int(path, "SELECT count(*) FROM repetition"), 2);
	assert_true(id2 > id);
	wb_store_close(s);

	/* Closing with an open transaction rolls it back. */
	s = wb_store_open(path, 0, NULL);
	assert_non_null(s);
	assert_int_equal(wb_store_begin(s, NULL), 0);
	add_run(s, &run);
	wb_store_close(s);
	assert_int_equal(raw_int(path, "SELECT count(*) FROM run"), 2);
}

/* ---- errors ------------------------------------------------------------- */

static int stop_listing(const struct wb_store_run *run, void *userdata)
{
	return -ECANCELED;
}

/*
 * The one error type (lib/basic/error.h): a call that fails fills
 * *ret_err with its code, kind, file and message; one that succeeds
 * leaves it alone (so a failure stays there however many calls succeed
 * after it); NULL is fine; and no call reports another's error.
 */
static void test_errors(void **state)
{
	const char *path = new_path("errors.db");
	const char *missing = new_path("no-such.db");
	wb_store *s = open_new(path), *s2;
	struct basics b = add_basics(s);
	struct wb_store_run run = run_template(b.wing, &b, 20), back;
	struct wb_store_rep rep = { .rep = 1, .trace_path = "run-000099/rep-01.wbt" };
	struct list_acc acc = { 0 };
	wb_error err, kept;
	int64_t id = 4242, keep = 4242;

	/* A run that does not exist: ENOENT, the user's mistake, about no
	 * file. */
	poison(&err);
	assert_int_equal(wb_store_run_get(s, 99, &back, &err), -ENOENT);
	assert_int_equal(err.code, ENOENT);
	assert_int_equal(err.kind, WB_ERROR_INPUT);
	assert_true(wb_error_is_input(&err));
	assert_string_equal(err.file, "");
	assert_int_equal(err.line, 0);
	assert_string_equal(err.field, "");
	assert_string_equal(err.message, "run 99: no such run");
	assert_string_equal(line_of(&err), "run 99: no such run");
	hex_of("x", rep.sha256_hex);
	assert_int_equal(wb_store_rep_add(s, 99, &rep, &err), -ENOENT);
	assert_string_equal(line_of(&err), "run 99, repetition 1: no such run");
	assert_true(wb_error_is_input(&err));

	/* It stays while later calls succeed, in and out of a transaction. */
	kept = err;
	assert_int_equal(wb_store_wing_get_or_add(s, "Wing5424", 0.5, 0.8, (double)NAN, &id, &err),
	                 0);
	assert_int_equal(wb_store_begin(s, &err), 0);
	assert_int_equal(wb_store_run_add(s, &run, &id, &err), 0);
	assert_int_equal(wb_store_commit(s, &err), 0);
	assert_int_equal(wb_store_run_get(s, id, &back, &err), 0);
	wb_store_run_clear(&back);
	assert_int_equal(wb_store_runs_list(s, NULL, list_cb, &acc, &err), 0);
	assert_int_equal(acc.n, 1);
	assert_memory_equal(&err, &kept, sizeof(err));
	s2 = wb_store_open(path, 0, &err);
	assert_non_null(s2);
	wb_store_close(s2);
	assert_memory_equal(&err, &kept, sizeof(err));

	/* A failure nobody asked about (NULL) leaves nothing behind: the next
	 * call that fails says its own, one that succeeds nothing. */
	assert_int_equal(wb_store_run_get(s, 98, &back, NULL), -ENOENT);
	poison(&err);
	assert_int_equal(wb_store_run_get(s, id, &back, &err), 0);
	wb_store_run_clear(&back);
	assert_true(is_poisoned(&err));
	assert_int_equal(wb_store_run_get(s, 97, &back, NULL), -ENOENT);
	assert_int_equal(wb_store_runs_list(s, NULL, stop_listing, NULL, &err), -ECANCELED);
	assert_int_equal(err.code, ECANCELED);
	assert_int_equal(err.kind, WB_ERROR_FAILURE);
	assert_null(strstr(err.message, "no run"));
	assert_int_equal(wb_store_mechanism_get_or_add(s, NULL, &keep, &err), -EINVAL);
	assert_string_equal(line_of(&err), "mechanism: no rod lengths");
	assert_true(wb_error_is_input(&err));
	assert_int_equal(keep, 4242);

	/* What the code says, where nothing says otherwise: a row already
	 * there and a forbidden change are failures, not bad input. */
	assert_int_equal(wb_store_run_set_state(s, id, WB_STORE_RUN_RUNNING, NULL, &err), -EPERM);
	assert_int_equal(err.kind, wb_error_kind_of(EPERM));
	wb_store_close(s);

	/* The database file names itself in err.file; a missing one is bad
	 * input, as a missing file is everywhere. */
	s = wb_store_open(missing, 0, &err);
	assert_null(s);
	assert_int_equal(errno, ENOENT);
	assert_int_equal(err.code, ENOENT);
	assert_int_equal(err.kind, WB_ERROR_INPUT);
	assert_string_equal(err.file, missing);
	assert_string_equal(err.message, "No such file or directory");
	/* Opened read-only, it refuses writes, the store's own failure. */
	s = wb_store_open(path, WB_STORE_READONLY, NULL);
	assert_non_null(s);
	assert_int_equal(wb_store_rep_trace_path(s, 1, 1, NULL, NULL, &err), -EROFS);
	assert_int_equal(err.kind, WB_ERROR_FAILURE);
	assert_string_equal(err.file, "");
	assert_string_equal(err.message, "the database was opened read-only");
	wb_store_close(s);
}

/* ---- compare ------------------------------------------------------------ */

#define NL 6 /* layouts */
#define NV 4 /* vein pairs */
#define NF 5 /* frequencies */
#define MAX_RUNS 512

static const char *const layouts[NL] = {
	"Wing00", "Wing3535", "Wing6535", "Wing7832", "Wing8235", "Wing8638",
};
static const double veins[NV][2] = { { 0.5, 0.5 }, { 0.5, 0.8 }, { 0.5, 1.0 }, { 0.8, 0.8 } };
static const double freqs[NF] = { 5, 8.5, 11, 14, 20 };

/* What the test put in, to compute the expected cells from. */
struct model_run {
	int l, v, f;
	int64_t id;
	bool done;
	bool has_default;
	int64_t default_analysis; /* the newest default one */
	struct wb_result res;     /* its scalars (no arrays) */
	int64_t hz_analysis;      /* the newest with the cut-off at 100 Hz, 0: none */
	struct wb_result hz_res;
};

struct model {
	struct model_run runs[MAX_RUNS];
	size_t n;
};

/* The expected cell for the wing (layout l, veins v) at frequency f. */
static const struct model_run *model_cell(const struct model *m, int l, int v, int f,
                                          unsigned *ret_n, const char *only_layout)
{
	const struct model_run *best = NULL;
	unsigned n = 0;

	for (size_t i = 0; i < m->n; i++) {
		const struct model_run *r = &m->runs[i];
		if (!r->done || !r->has_default || r->f != f || r->l != l || r->v != v)
			continue;
		if (only_layout && strcmp(layouts[r->l], only_layout) != 0)
			continue;
		n++;
		if (!best || r->id > best->id)
			best = r;
	}
	*ret_n = n;
	return best;
}

static double metric_of(const struct wb_result *r, enum wb_store_metric metric)
{
	switch (metric) {
	case WB_STORE_METRIC_MEAN_LIFT_N:
		return r->mean_lift_n;
	case WB_STORE_METRIC_PEAK_LIFT_N:
		return r->peak_lift_n;
	case WB_STORE_METRIC_LIFT_PER_WATT:
		return r->lift_per_watt;
	default:
		return r->power_loading_g_per_w;
	}
}

/* Its interval: each metric's own. */
static double ci_of(const struct wb_result *r, enum wb_store_metric metric)
{
	switch (metric) {
	case WB_STORE_METRIC_MEAN_LIFT_N:
		return r->ci95_n;
	case WB_STORE_METRIC_PEAK_LIFT_N:
		return r->peak_lift_ci95_n;
	case WB_STORE_METRIC_LIFT_PER_WATT:
		return r->lift_per_watt_ci95;
	default:
		return r->power_loading_ci95_g_per_w;
	}
}

struct compare_acc {
	const struct model *m;
	enum wb_store_group by;
	enum wb_store_metric metric;
	const int *cols; /* model frequency index of each column, -1: none */
	size_t ncols;
	const char *only_layout;
	bool hz; /* the analyses with the cut-off at 100 Hz */
	int last_key;
	size_t rows;
	size_t cells;
	json_t *doc;
};

/* Rows come table by table: by layout the vein pairs in order, within
 * each the layouts by name; by veins the other way round. */
static int row_key(enum wb_store_group by, int l, int v)
{
	return by == WB_STORE_BY_LAYOUT ? v * NL + l : l * NV + v;
}

static bool wing_has_cell(const struct compare_acc *acc, int l, int v)
{
	for (size_t c = 0; c < acc->ncols; c++) {
		unsigned n;
		if (acc->cols[c] >= 0 &&
		    model_cell(acc->m, l, v, acc->cols[c], &n, acc->only_layout))
			return true;
	}
	return false;
}

static int compare_cb(const struct wb_store_compare_row *row, void *userdata)
{
	struct compare_acc *acc = userdata;
	json_t *jrow = json_object(), *jcells = json_array();
	int l = -1, v = -1;

	assert_int_equal(row->ncols, acc->ncols);
	assert_non_null(row->layout);
	for (int i = 0; i < NL; i++)
		if (strcmp(layouts[i], row->layout) == 0)
			l = i;
	for (int i = 0; i < NV; i++)
		if (veins[i][0] == row->inner_mm && veins[i][1] == row->outer_mm)
			v = i;
	assert_true(l >= 0 && v >= 0);
	json_object_set_new(jrow, "wing", json_string(row->layout));
	json_object_set_new(jrow, "veins_mm", json_pack("[f,f]", row->inner_mm, row->outer_mm));
	/* Rows in order, each wing once; a wing left out has no cell. */
	int key = row_key(acc->by, l, v);
	assert_true(key > acc->last_key);
	for (int k = acc->last_key + 1; k < key; k++) {
		int kl = acc->by == WB_STORE_BY_LAYOUT ? k % NL : k / NV;
		int kv = acc->by == WB_STORE_BY_LAYOUT ? k / NL : k % NV;
		assert_false(wing_has_cell(acc, kl, kv));
	}
	acc->last_key = key;
	acc->rows++;

	bool any = false;
	for (size_t c = 0; c < row->ncols; c++) {
		const struct wb_store_compare_cell *cell = &row->cells[c];
		const struct model_run *want = NULL;
		unsigned n = 0;
		json_t *jc;

		if (acc->cols[c] >= 0) {
			assert_true(fabs(row->freqs_hz[c] - freqs[acc->cols[c]]) <=
			            1e-6 * freqs[acc->cols[c]]);
			want = model_cell(acc->m, l, v, acc->cols[c], &n, acc->only_layout);
		}
		if (!want) {
			assert_int_equal(cell->run_id, 0);
			assert_int_equal(cell->n_runs, 0);
			assert_true(isnan(cell->value));
			json_array_append_new(jcells, json_null());
			continue;
		}
		any = true;
		acc->cells++;
		const struct wb_result *res = acc->hz ? &want->hz_res : &want->res;
		assert_int_equal(cell->run_id, want->id);
		assert_int_equal(cell->analysis_id,
		                 acc->hz ? want->hz_analysis : want->default_analysis);
		assert_int_equal(cell->n_runs, n);
		/* Exactly the stored value, not an average. */
		assert_true(cell->value == metric_of(res, acc->metric));
		if (!isnan(ci_of(res, acc->metric)))
			assert_true(cell->ci95 == ci_of(res, acc->metric));
		else
			assert_true(isnan(cell->ci95));
		assert_true(cell->run_freq_hz == freqs[want->f]);
		jc = json_pack("{s:f,s:f,s:I,s:I,s:i}", "freq_hz", row->freqs_hz[c],
		               wb_store_metric_name(acc->metric), cell->value, "run_id",
		               (json_int_t)cell->run_id, "analysis_id",
		               (json_int_t)cell->analysis_id, "n_runs", (int)cell->n_runs);
		json_object_set_new(jc, "ci95",
		                    isnan(cell->ci95) ? json_null() : json_real(cell->ci95));
		json_array_append_new(jcells, jc);
	}
	assert_true(any);
	json_object_set_new(jrow, "cells", jcells);
	json_array_append_new(acc->doc, jrow);
	return 0;
}

/* Runs one comparison and checks every row against the model; returns the
 * number of non-empty cells. hz: with the override "cut-off 100 Hz". */
static size_t check_compare(wb_store *s, const struct model *m, enum wb_store_group by,
                            enum wb_store_metric metric, const double *asked, const int *cols,
                            size_t ncols, const char *only_layout, bool hz)
{
	struct wb_store_run_filter filter = { .layout = only_layout };
	const struct wb_filter_override fo = { .has_cutoff_hz = true, .cutoff_hz = 100 };
	struct compare_acc acc = {
		.m = m,
		.by = by,
		.metric = metric,
		.cols = cols,
		.ncols = ncols,
		.only_layout = only_layout,
		.hz = hz,
		.last_key = -1,
		.doc = json_array(),
	};
	int r = wb_store_compare(s, by, metric, &filter, asked, asked ? ncols : 0, hz ? &fo : NULL,
	                         compare_cb, &acc, &e);

	if (r < 0)
		fprintf(stderr, "# compare: %s\n", line_of(&e));
	assert_int_equal(r, 0);
	assert_true(is_poisoned(&e));
	/* Wings after the last row have no cell either. */
	for (int k = acc.last_key + 1; k < NL * NV; k++) {
		int kl = by == WB_STORE_BY_LAYOUT ? k % NL : k / NV;
		int kv = by == WB_STORE_BY_LAYOUT ? k / NL : k % NV;
		assert_false(wing_has_cell(&acc, kl, kv));
	}

	/* What a --json output would be: it round-trips. */
	char *text = json_dumps(acc.doc, JSON_REAL_PRECISION(17) | JSON_COMPACT);
	assert_non_null(text);
	json_t *back = json_loads(text, 0, NULL);
	assert_non_null(back);
	assert_true(json_equal(back, acc.doc));
	json_decref(back);
	free(text);
	json_decref(acc.doc);
	return acc.cells;
}

static int stop_cb(const struct wb_store_compare_row *row, void *userdata)
{
	(*(int *)userdata)++;
	return -EINTR;
}

static void test_compare(void **state)
{
	wb_store *s = open_new(new_path("compare.db"));
	struct basics b = add_basics(s);
	struct model *m = calloc(1, sizeof(*m));
	int64_t wings[NL][NV];
	int order[NL * NV * NF * 3];
	size_t norder = 0;

	assert_non_null(m);
	for (int l = 0; l < NL; l++)
		for (int v = 0; v < NV; v++)
			assert_int_equal(wb_store_wing_get_or_add(s, layouts[l], veins[v][0],
			                                          veins[v][1], (double)NAN,
			                                          &wings[l][v], NULL),
			                 0);

	/* 0 to 3 runs per (layout, veins, frequency), made in a random order
	 * (so run ids do not follow the cells), in random states, each with 0
	 * to 3 analyses of random kinds. */
	for (int l = 0; l < NL; l++)
		for (int v = 0; v < NV; v++)
			for (int f = 0; f < NF; f++)
				for (unsigned k = tu_int(0, 3); k > 0; k--)
					order[norder++] = (l * NV + v) * NF + f;
	for (size_t i = norder; i > 1; i--) {
		size_t j = tu_next() % i;
		int t = order[i - 1];
		order[i - 1] = order[j];
		order[j] = t;
	}
	assert_true(norder <= MAX_RUNS);
	assert_int_equal(wb_store_begin(s, NULL), 0);
	for (size_t i = 0; i < norder; i++) {
		struct model_run *mr = &m->runs[m->n++];
		int cell = order[i];
		unsigned kind = tu_int(0, 9);
		struct wb_store_run run;

		mr->l = cell / (NV * NF);
		mr->v = cell / NF % NV;
		mr->f = cell % NF;
		/* A nominal frequency a hair off the column's still belongs to it. */
		run = run_template(wings[mr->l][mr->v], &b, freqs[mr->f]);
		run.state = kind < 7    ? WB_STORE_RUN_DONE
		            : kind == 7 ? WB_STORE_RUN_RUNNING
		                        : WB_STORE_RUN_FAILED;
		run.state_reason = run.state == WB_STORE_RUN_FAILED ? "overrun" : NULL;
		mr->done = run.state == WB_STORE_RUN_DONE;
		mr->id = add_run(s, &run);
		add_reps(s, mr->id, 3);
		for (unsigned k = tu_int(0, 3); k > 0; k--) {
			bool def = tu_int(0, 2) != 0;
			struct wb_result res = result_of(tu_uniform(0.05, 0.3),
			                                 tu_int(0, 4) ? tu_uniform(0.001, 0.02)
			                                              : (double)NAN);
			res.lift_per_watt = tu_uniform(0.01, 0.2);
			res.power_loading_g_per_w = tu_uniform(1, 20);
			int64_t aid = add_analysis(s, mr->id, def, &res, 3);
			if (def) {
				mr->has_default = true;
				mr->default_analysis = aid;
				mr->res = res;
			} else {
				mr->hz_analysis = aid;
				mr->hz_res = res;
			}
		}
	}
	assert_int_equal(wb_store_commit(s, NULL), 0);

	/* All frequencies, asked for in a shuffled order, with a frequency that
	 * nothing ran at and one a hair away from 11 Hz. */
	const double asked[] = { 14, 5, 99, 20, 11 * (1 + 4e-7), 8.5 };
	const int cols[] = { 3, 0, -1, 4, 2, 1 };
	const size_t nasked = sizeof(asked) / sizeof(asked[0]);
	size_t cells = 0;
	for (int by = WB_STORE_BY_LAYOUT; by <= WB_STORE_BY_VEINS; by++)
		for (int metric = 0; metric < WB_STORE_METRIC_MAX; metric++)
			cells += check_compare(s, m, (enum wb_store_group)by,
			                       (enum wb_store_metric)metric, asked, cols, nasked,
			                       NULL, false);
	assert_true(cells > 0);

	/* nfreqs 0: the frequencies of the qualifying runs, ascending. (With
	 * this many runs every one of the five has some, whatever the seed,
	 * only with vanishing probability not.) */
	bool present[NF] = { false };
	int all_cols[NF], nall = 0;
	for (size_t i = 0; i < m->n; i++)
		if (m->runs[i].done && m->runs[i].has_default)
			present[m->runs[i].f] = true;
	for (int f = 0; f < NF; f++)
		if (present[f])
			all_cols[nall++] = f;
	check_compare(s, m, WB_STORE_BY_LAYOUT, WB_STORE_METRIC_MEAN_LIFT_N, NULL, all_cols,
	              (size_t)nall, NULL, false);

	/* Veins of one layout: the paper's Fig. 14. */
	check_compare(s, m, WB_STORE_BY_VEINS, WB_STORE_METRIC_LIFT_PER_WATT, asked, cols, nasked,
	              "Wing8235", false);

	/* A frequency 2e-6 away is another column: empty. */
	double far = 20 * (1 + 2e-6);
	int none = -1;
	check_compare(s, m, WB_STORE_BY_LAYOUT, WB_STORE_METRIC_MEAN_LIFT_N, &far, &none, 1, NULL,
	              false);

	/* Another filter: the cells' runs without such an analysis are named
	 * and nothing is handed out; once they have one, it is used. */
	{
		const struct wb_filter_override fo = { .has_cutoff_hz = true, .cutoff_hz = 100 };
		int64_t lacking[MAX_RUNS];
		size_t nlacking = 0;
		for (int l = 0; l < NL; l++)
			for (int v = 0; v < NV; v++)
				for (int f = 0; f < NF; f++) {
					unsigned n;
					const struct model_run *c = model_cell(m, l, v, f, &n,
					                                       NULL);
					if (c && !c->hz_analysis)
						lacking[nlacking++] = c->id;
				}
		int calls = 0;
		if (nlacking > 0) {
			int r = wb_store_compare(s, WB_STORE_BY_LAYOUT, WB_STORE_METRIC_MEAN_LIFT_N,
			                         NULL, NULL, 0, &fo, stop_cb, &calls, &e);
			assert_int_equal(calls, 0);
			/* The smallest id among them is named. */
			int64_t lo = lacking[0];
			for (size_t i = 1; i < nlacking; i++)
				lo = lacking[i] < lo ? lacking[i] : lo;
			char want[32];
			snprintf(want, sizeof(want), " %" PRId64, lo);
			if (!strstr(e.message, want))
				fail_msg("\"%s\" does not name run %" PRId64, e.message, lo);
			check_fail(r, ENOENT, "no analysis with cutoff_hz 100");
		}
		assert_int_equal(wb_store_begin(s, NULL), 0);
		for (size_t i = 0; i < m->n; i++) {
			struct model_run *mr = &m->runs[i];
			if (!mr->done || !mr->has_default)
				continue;
			/* Two: the newer is the one used. */
			for (int k = 0; k < 2; k++) {
				struct wb_result res = result_of(tu_uniform(0.05, 0.3),
				                                 (double)NAN);
				mr->hz_analysis = add_analysis(s, mr->id, false, &res, 3);
				mr->hz_res = res;
			}
		}
		assert_int_equal(wb_store_commit(s, NULL), 0);
		for (int by = WB_STORE_BY_LAYOUT; by <= WB_STORE_BY_VEINS; by++)
			check_compare(s, m, (enum wb_store_group)by, WB_STORE_METRIC_MEAN_LIFT_N,
			              asked, cols, nasked, NULL, true);
		/* The override checked as any: zero is no value. */
		const struct wb_filter_override zero_fo = { .has_order = true, .order = 0 };
		check_fail(wb_store_compare(s, WB_STORE_BY_LAYOUT, WB_STORE_METRIC_MEAN_LIFT_N,
		                            NULL, NULL, 0, &zero_fo, stop_cb, &calls, &e),
		           EINVAL, "order");
	}

	/* Bad arguments; the callback stops it. */
	int calls = 0;
	double zero = 0;
	check_fail(wb_store_compare(s, (enum wb_store_group)7, WB_STORE_METRIC_MEAN_LIFT_N, NULL,
	                            NULL, 0, NULL, stop_cb, &calls, &e),
	           EINVAL, "unknown grouping 7");
	check_fail(wb_store_compare(s, WB_STORE_BY_LAYOUT, WB_STORE_METRIC_MAX, NULL, NULL, 0, NULL,
	                            stop_cb, &calls, &e),
	           EINVAL, "unknown metric");
	check_fail(wb_store_compare(s, WB_STORE_BY_LAYOUT, WB_STORE_METRIC_MEAN_LIFT_N, NULL, &zero,
	                            1, NULL, stop_cb, &calls, &e),
	           EINVAL, "frequency 0 Hz");
	check_fail(wb_store_compare(s, WB_STORE_BY_LAYOUT, WB_STORE_METRIC_MEAN_LIFT_N, NULL, NULL,
	                            0, NULL, stop_cb, &calls, &e),
	           EINTR, "stopped by the callback");
	assert_int_equal(calls, 1);

	/* Metric names. */
	enum wb_store_metric met;
	for (int i = 0; i < WB_STORE_METRIC_MAX; i++) {
		assert_int_equal(wb_store_metric_from_name(wb_store_metric_name(
								   (enum wb_store_metric)i),
		                                           &met),
		                 0);
		assert_int_equal(met, i);
	}
	assert_int_equal(wb_store_metric_from_name("mean_lift_n; DROP TABLE run", &met), -EINVAL);
	assert_null(wb_store_metric_name(WB_STORE_METRIC_MAX));
	free(m);
	wb_store_close(s);
}

/* ---- the source of a run -------------------------------------------------- */

static int collect_sources(const struct wb_store_run *run, void *userdata)
{
	unsigned *seen = userdata;
	seen[run->source]++;
	return 0;
}

static int count_cells(const struct wb_store_compare_row *row, void *userdata)
{
	for (size_t c = 0; c < row->ncols; c++)
		*(size_t *)userdata += row->cells[c].run_id > 0;
	return 0;
}

/* Every run records where its frames came from; a simulated run is left
 * out of comparisons that ask so, never out of the listing. */
static void test_source(void **state)
{
	wb_store *s = open_new(new_path("source.db"));
	struct basics b = add_basics(s);
	int64_t wing, ids[WB_STORE_SOURCE_MAX];
	struct wb_store_run got;

	assert_int_equal(wb_store_wing_get_or_add(s, "Wing8235", 0.5, 0.8, (double)NAN, &wing,
	                                          NULL),
	                 0);
	for (int k = 0; k < WB_STORE_SOURCE_MAX; k++) {
		struct wb_store_run run = run_template(wing, &b, 20 + k);
		run.source = (enum wb_store_source)k;
		ids[k] = add_run(s, &run);
		add_reps(s, ids[k], 3);
		struct wb_result res = result_of(0.25, 0.01);
		add_analysis(s, ids[k], true, &res, 3);
		assert_int_equal(wb_store_run_get(s, ids[k], &got, &e), 0);
		assert_int_equal(got.source, k);
		wb_store_run_clear(&got);
		enum wb_store_source back;
		assert_int_equal(wb_store_source_from_name(wb_store_source_name(run.source), &back),
		                 0);
		assert_int_equal(back, k);
	}
	assert_null(wb_store_source_name(WB_STORE_SOURCE_MAX));
	enum wb_store_source back;
	assert_int_equal(wb_store_source_from_name("simulated", &back), -EINVAL);
	struct wb_store_run bad = run_template(wing, &b, 20);
	bad.source = WB_STORE_SOURCE_MAX;
	int64_t id;
	check_fail(wb_store_run_add(s, &bad, &id, &e), EINVAL, "unknown source");

	unsigned seen[WB_STORE_SOURCE_MAX] = { 0 };
	assert_int_equal(wb_store_runs_list(s, NULL, collect_sources, seen, &e), 0);
	for (int k = 0; k < WB_STORE_SOURCE_MAX; k++)
		assert_int_equal(seen[k], 1);
	size_t all = 0, measured = 0;
	struct wb_store_run_filter no_sim = { .no_sim = true };
	assert_int_equal(wb_store_compare(s, WB_STORE_BY_LAYOUT, WB_STORE_METRIC_MEAN_LIFT_N, NULL,
	                                  NULL, 0, NULL, count_cells, &all, &e),
	                 0);
	assert_int_equal(wb_store_compare(s, WB_STORE_BY_LAYOUT, WB_STORE_METRIC_MEAN_LIFT_N,
	                                  &no_sim, NULL, 0, NULL, count_cells, &measured, &e),
	                 0);
	assert_int_equal(all, WB_STORE_SOURCE_MAX);
	assert_int_equal(measured, WB_STORE_SOURCE_MAX - 1);
	wb_store_close(s);
}

/* ---- two writers -------------------------------------------------------- */

static double now_s(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

/* One writer process: transactions of a run, its repetitions and its
 * analysis for a while, between them single autocommitted calls; writes
 * how many runs it committed to fd. Exits 0, or 1 with the error. */
static void writer(const char *path, int who, int fd, double seconds)
{
	wb_store *s = wb_store_open(path, 0, NULL);
	struct basics b;
	char op[16];
	int64_t count = 0;
	double end = now_s() + seconds;

	if (!s)
		_exit(3);
	snprintf(op, sizeof(op), "writer-%d", who);
	b = add_basics(s); /* both at once: found or added, never twice */
	while (now_s() < end || count < 5) {
		struct wb_store_run run = run_template(b.wing, &b, 10 + who);
		struct wb_result res = result_of(0.1 + (double)count, 0.01);
		double means[5] = { 1, 2, 3, 4, 5 };
		int64_t id, wing;
		wb_error err;
		int r;

		run.operator_name = op;
		run.reps_planned = 5;
		res.rep_mean_lift_n = means;
		res.reps = 5;
		r = wb_store_begin(s, &err);
		if (r == 0)
			r = wb_store_run_add(s, &run, &id, &err);
		for (unsigned i = 1; r == 0 && i <= 5; i++) {
			struct wb_store_rep rep = { .rep = i, .samples = i };
			char *rel = NULL;
			r = wb_store_rep_trace_path(s, id, i, &rel, NULL, &err);
			if (r < 0)
				break;
			rep.trace_path = rel;
			hex_of(rel, rep.sha256_hex);
			r = wb_store_rep_add(s, id, &rep, &err);
			free(rel);
		}
		if (r == 0) {
			int64_t aid;
			struct wb_store_analysis a = default_settings;
			r = wb_store_analysis_add(s, id, &a, &res, &aid, &err);
		}
		if (r == 0)
			r = wb_store_commit(s, &err);
		else
			wb_store_rollback(s, NULL);
		/* And outside a transaction. */
		if (r == 0)
			r = wb_store_wing_get_or_add(s, "Wing3535",
			                             0.5 + 0.001 * (double)(count % 7), 0.8,
			                             (double)NAN, &wing, &err);
		if (r < 0) {
			fprintf(stderr, "# writer %d: %d %s\n", who, r, line_of(&err));
			wb_store_close(s);
			_exit(1);
		}
		count++;
		/* Neither the daemon nor an import writes back to back without
		 * a pause; without one, a writer that re-begins at once can keep
		 * the lock from the other (SQLite's busy handler polls) for
		 * longer than the busy timeout. */
		usleep(500);
	}
	wb_store_close(s);
	if (write(fd, &count, sizeof(count)) != sizeof(count))
		_exit(2);
	_exit(0);
}

/* A reader meanwhile: lists and compares, never failing. */
static int count_cb(const struct wb_store_run *run, void *userdata)
{
	(*(int64_t *)userdata)++;
	return 0;
}

static int row_cb(const struct wb_store_compare_row *row, void *userdata)
{
	return 0;
}

static void reader(const char *path, double seconds)
{
	wb_store *s = wb_store_open(path, WB_STORE_READONLY, NULL);
	double end = now_s() + seconds;
	wb_error err;

	if (!s)
		_exit(3);
	while (now_s() < end) {
		int64_t n = 0;
		if (wb_store_runs_list(s, NULL, count_cb, &n, &err) < 0 ||
		    wb_store_compare(s, WB_STORE_BY_LAYOUT, WB_STORE_METRIC_MEAN_LIFT_N, NULL, NULL,
		                     0, NULL, row_cb, NULL, &err) < 0) {
			fprintf(stderr, "# reader: %s\n", line_of(&err));
			wb_store_close(s);
			_exit(1);
		}
	}
	wb_store_close(s);
	_exit(0);
}

static void test_two_writers(void **state)
{
	const char *path = new_path("writers.db");
	const double seconds = 1.5;
	wb_store *s = open_new(path);
	int fds[2][2];
	pid_t pids[3];
	int64_t counts[2];
	char sql[128];

	wb_store_close(s);
	for (int i = 0; i < 2; i++) {
		assert_int_equal(pipe(fds[i]), 0);
		pids[i] = fork();
		assert_true(pids[i] >= 0);
		if (pids[i] == 0) {
			close(fds[i][0]);
			writer(path, i, fds[i][1], seconds);
		}
		close(fds[i][1]);
	}
	pids[2] = fork();
	assert_true(pids[2] >= 0);
	if (pids[2] == 0)
		reader(path, seconds);

	for (int i = 0; i < 3; i++) {
		int status;
		assert_int_equal(waitpid(pids[i], &status, 0), pids[i]);
		assert_true(WIFEXITED(status));
		assert_int_equal(WEXITSTATUS(status), 0);
	}
	for (int i = 0; i < 2; i++) {
		assert_int_equal(read(fds[i][0], &counts[i], sizeof(counts[i])), sizeof(counts[i]));
		close(fds[i][0]);
		fprintf(stderr, "# writer %d committed %" PRId64 " runs\n", i, counts[i]);
		snprintf(sql, sizeof(sql), "SELECT count(*) FROM run WHERE operator = 'writer-%d'",
		         i);
		assert_int_equal(raw_int(path, sql), counts[i]);
	}
	assert_int_equal(raw_int(path, "SELECT count(*) FROM repetition"),
	                 5 * (counts[0] + counts[1]));
	assert_int_equal(raw_int(path, "SELECT count(*) FROM run_result"), counts[0] + counts[1]);
	assert_int_equal(raw_int(path, "SELECT count(*) FROM wing WHERE layout_id = "
	                               "(SELECT id FROM layout WHERE name = 'Wing8235')"),
	                 1);
	assert_int_equal(raw_int(path, "SELECT count(*) FROM calibration"), 1);
	char *ok = raw_text(path, "PRAGMA integrity_check");
	assert_string_equal(ok, "ok");
	free(ok);
}

/* Several processes create the same new database at once (the daemon and
 * a command on a first start): one creates and migrates it, the others
 * wait and find it done; all then write. */
static void test_concurrent_create(void **state)
{
	const char *path = new_path("together.db");
	pid_t pids[4];

	for (int i = 0; i < 4; i++) {
		pids[i] = fork();
		assert_true(pids[i] >= 0);
		if (pids[i] == 0) {
			wb_error err;
			int64_t id;
			wb_store *s = wb_store_open(path, WB_STORE_CREATE, &err);
			if (!s) {
				fprintf(stderr, "# process %d: %s\n", i, line_of(&err));
				_exit(1);
			}
			int r = wb_store_wing_get_or_add(s, "Wing8235", 0.5, 0.8 + 0.1 * i,
			                                 (double)NAN, &id, &err);
			if (r < 0)
				fprintf(stderr, "# process %d: %s\n", i, line_of(&err));
			wb_store_close(s);
			_exit(r < 0 ? 1 : 0);
		}
	}
	for (int i = 0; i < 4; i++) {
		int status;
		assert_int_equal(waitpid(pids[i], &status, 0), pids[i]);
		assert_true(WIFEXITED(status));
		assert_int_equal(WEXITSTATUS(status), 0);
	}
	assert_int_equal(raw_int(path, "PRAGMA user_version"), wb_store_schema_version());
	assert_int_equal(raw_int(path, "SELECT count(*) FROM wing"), 4);
	assert_int_equal(raw_int(path, "SELECT count(*) FROM layout"), 1);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_create_reopen),
		cmocka_unit_test(test_pragmas),
		cmocka_unit_test(test_schema_files),
		cmocka_unit_test(test_migrations),
		cmocka_unit_test(test_source),
		cmocka_unit_test(test_newer_refused),
		cmocka_unit_test(test_missing_and_corrupt),
		cmocka_unit_test(test_trace_dir),
		cmocka_unit_test(test_layout_parse),
		cmocka_unit_test(test_parts),
		cmocka_unit_test(test_runs),
		cmocka_unit_test(test_reps),
		cmocka_unit_test(test_analyses),
		cmocka_unit_test(test_analysis_result),
		cmocka_unit_test(test_transactions),
		cmocka_unit_test(test_errors),
		cmocka_unit_test(test_compare),
		cmocka_unit_test(test_two_writers),
		cmocka_unit_test(test_concurrent_create),
	};

	return cmocka_run_group_tests(tests, group_setup, group_teardown);
}
