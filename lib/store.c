/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * The results database (store.h). SQLite is met here only: its result
 * codes become negative errnos at this boundary, its messages go into
 * s->error. Every statement is prepared once per connection, with bound
 * parameters; the one string that is formatted into SQL is the integer
 * PRAGMA user_version, which takes no parameter.
 */
#include "config.h"
#include "store.h"

#include <errno.h>
#include <inttypes.h>
#include <jansson.h>
#include <limits.h>
#include <math.h>
#include <sqlite3.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

/*
 * The migrations, generated from schemas/NNN-*.sql by lib/meson.build
 * into store-migrations.h:
 *   #define WB_STORE_MIGRATIONS { { "001-initial.sql",
 *       (const char *const[]){ "line\n", ..., NULL } }, ... }
 * (lines, because ISO C only promises string literals of 4095 bytes).
 */
#include "store-migrations.h"

static const struct wb_store_migration builtin_migrations[] = WB_STORE_MIGRATIONS;
#define N_BUILTIN (sizeof(builtin_migrations) / sizeof(builtin_migrations[0]))

#define ERROR_MAX 512

/* ---- statements --------------------------------------------------------- */

enum stmt_id {
	ST_BEGIN,
	ST_COMMIT,
	ST_ROLLBACK,
	ST_SAVEPOINT,
	ST_RELEASE,
	ST_ROLLBACK_TO,
	ST_LAYOUT_GET,
	ST_LAYOUT_ADD,
	ST_WING_GET,
	ST_WING_ADD,
	ST_MECH_FIND,
	ST_MECH_ADD,
	ST_MECH_GET,
	ST_CAL_FIND,
	ST_CAL_ADD,
	ST_CAL_GET,
	ST_RIG_FIND,
	ST_RIG_ADD,
	ST_RIG_GET,
	ST_RUN_PARENTS,
	ST_RUN_ADD,
	ST_RUN_EXISTS,
	ST_RUN_STATE,
	ST_RUN_SET_STATE,
	ST_RUN_GET,
	ST_RUNS_LIST,
	ST_REP_ADD,
	ST_REP_PLANNED,
	ST_REPS_GET,
	ST_REP_INDEXES,
	ST_ANALYSIS_ADD,
	ST_ANALYSIS_REP_ADD,
	ST_ANALYSIS_GET,
	ST_ANALYSIS_NEWEST,
	ST_ANALYSIS_REPS,
	ST_COMPARE_FREQS,
	ST_COMPARE_LAYOUT,
	ST_COMPARE_VEINS,
	ST_MAX,
};

#define RUN_COLUMNS \
	"SELECT r.id, r.wing_id, r.mechanism_id, r.calibration_id, r.rig_id, " \
	"r.freq_hz, r.amplitude_deg, r.k, r.reps_planned, r.tare_s, r.settle_s, " \
	"r.measure_s, r.operator, r.state, r.state_reason, r.queued_at_ns, " \
	"r.started_at_ns, r.ended_at_ns, " \
	"(SELECT count(*) FROM repetition AS p WHERE p.run_id = r.id), " \
	"l.name, w.inner_vein_mm, w.outer_vein_mm, w.mass_g " \
	"FROM run AS r JOIN wing AS w ON w.id = r.wing_id " \
	"JOIN layout AS l ON l.id = w.layout_id "

/* The run filter of store.h, parameters ?3..?7, tolerance ?2. */
#define FILTER_WHERE \
	"(?3 IS NULL OR l.name = ?3) " \
	"AND (?4 IS NULL OR w.inner_vein_mm = ?4) " \
	"AND (?5 IS NULL OR w.outer_vein_mm = ?5) " \
	"AND (?6 IS NULL OR abs(r.amplitude_deg - ?6) <= ?6 * ?2) " \
	"AND (?7 IS NULL OR abs(r.k - ?7) <= ?7 * ?2) "

#define ANALYSIS_COLUMNS \
	"SELECT id, run_id, is_default, filter_kind, filter_order, atten_db, " \
	"cutoff_mult, cutoff_hz, stopband_hz, padding, software_version, " \
	"analysed_at_ns, mean_lift_n, peak_lift_n, min_lift_n, rep_sd_n, ci95_n, " \
	"mean_power_w, energy_per_cycle_j, lift_per_watt, power_loading_g_per_w, " \
	"cycles, samples_per_cycle, reps, peak_lift_ci95_n, lift_per_watt_ci95, " \
	"power_loading_ci95_g_per_w FROM analysis "

/*
 * One cell per (group, column), in two steps. First the winners: the
 * columns come as a JSON array in ?1 and are the outer loop (CROSS JOIN
 * keeps it so whatever the statistics say); each finds its done runs in
 * run_state_freq, which covers everything this step reads of a run, and
 * keeps those with a default analysis (a seek in analysis_run); per group
 * and column the newest run (max id) and how many there were. Then only
 * the winners' analyses are read, through run_default_analysis.
 */
#define COMPARE_SQL(GROUP, ORDER) \
	"WITH col(pos, hz) AS (SELECT CAST(key AS INTEGER), value FROM json_each(?1)), " \
	"cell AS (SELECT col.pos AS pos, max(r.id) AS run_id, count(*) AS n_runs " \
	"FROM col CROSS JOIN run AS r " \
	"JOIN wing AS w ON w.id = r.wing_id " \
	"JOIN layout AS l ON l.id = w.layout_id " \
	"WHERE r.state = 'done' " \
	"AND r.freq_hz BETWEEN col.hz - col.hz * ?2 AND col.hz + col.hz * ?2 " \
	"AND EXISTS (SELECT 1 FROM analysis AS x WHERE x.run_id = r.id AND x.is_default = 1) " \
	"AND " FILTER_WHERE \
	"GROUP BY " GROUP ", col.pos) " \
	"SELECT cell.pos, l.name, w.inner_vein_mm, w.outer_vein_mm, r.id, r.freq_hz, a.id, " \
	"a.mean_lift_n, a.ci95_n, a.peak_lift_n, a.lift_per_watt, a.power_loading_g_per_w, " \
	"cell.n_runs, a.peak_lift_ci95_n, a.lift_per_watt_ci95, a.power_loading_ci95_g_per_w " \
	"FROM cell JOIN run AS r ON r.id = cell.run_id " \
	"JOIN wing AS w ON w.id = r.wing_id " \
	"JOIN layout AS l ON l.id = w.layout_id " \
	"JOIN run_default_analysis AS a ON a.run_id = r.id " \
	"ORDER BY " ORDER ", cell.pos"

static const char *const stmt_sql[ST_MAX] = {
	[ST_BEGIN] = "BEGIN IMMEDIATE",
	[ST_COMMIT] = "COMMIT",
	[ST_ROLLBACK] = "ROLLBACK",
	[ST_SAVEPOINT] = "SAVEPOINT wb_op",
	[ST_RELEASE] = "RELEASE wb_op",
	[ST_ROLLBACK_TO] = "ROLLBACK TO wb_op",
	[ST_LAYOUT_GET] = "SELECT id FROM layout WHERE name = ?1",
	[ST_LAYOUT_ADD] = "INSERT INTO layout (name, alpha_deg, beta_deg) VALUES (?1, ?2, ?3)",
	[ST_WING_GET] = "SELECT id FROM wing WHERE layout_id = ?1 AND inner_vein_mm = ?2 "
	                "AND outer_vein_mm = ?3 AND ifnull(mass_g, 0) = ifnull(?4, 0)",
	[ST_WING_ADD] = "INSERT INTO wing (layout_id, inner_vein_mm, outer_vein_mm, mass_g) "
	                "VALUES (?1, ?2, ?3, ?4)",
	[ST_MECH_FIND] = "SELECT id FROM mechanism WHERE crank_mm = ?1 AND coupler_mm = ?2 "
	                 "AND rocker_mm = ?3 AND frame_mm = ?4",
	[ST_MECH_ADD] = "INSERT INTO mechanism (crank_mm, coupler_mm, rocker_mm, frame_mm, "
	                "k, swing_deg, gamma_min_deg) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
	[ST_MECH_GET] = "SELECT crank_mm, coupler_mm, rocker_mm, frame_mm, k, swing_deg, "
	                "gamma_min_deg FROM mechanism WHERE id = ?1",
	[ST_CAL_FIND] = "SELECT id FROM calibration WHERE sha256 = ?1",
	[ST_CAL_ADD] = "INSERT INTO calibration (sha256, serial, force_units, torque_units, "
	               "matrix_json, contents) VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
	[ST_CAL_GET] = "SELECT sha256, serial, force_units, torque_units, matrix_json, contents "
	               "FROM calibration WHERE id = ?1",
	[ST_RIG_FIND] = "SELECT id FROM rig WHERE sha256 = ?1",
	[ST_RIG_ADD] = "INSERT INTO rig (sha256, contents) VALUES (?1, ?2)",
	[ST_RIG_GET] = "SELECT contents, sha256 FROM rig WHERE id = ?1",
	[ST_RUN_PARENTS] = "SELECT EXISTS (SELECT 1 FROM wing WHERE id = ?1), "
	                   "?2 IS NULL OR EXISTS (SELECT 1 FROM mechanism WHERE id = ?2), "
	                   "EXISTS (SELECT 1 FROM calibration WHERE id = ?3), "
	                   "EXISTS (SELECT 1 FROM rig WHERE id = ?4)",
	[ST_RUN_ADD] = "INSERT INTO run (wing_id, mechanism_id, calibration_id, rig_id, freq_hz, "
	               "amplitude_deg, k, reps_planned, tare_s, settle_s, measure_s, operator, "
	               "state, state_reason, queued_at_ns, started_at_ns, ended_at_ns) "
	               "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, "
	               "?15, ?16, ?17)",
	[ST_RUN_EXISTS] = "SELECT 1 FROM run WHERE id = ?1",
	[ST_RUN_STATE] = "SELECT state FROM run WHERE id = ?1",
	[ST_RUN_SET_STATE] = "UPDATE run SET state = ?2, state_reason = ?3, "
	                     "started_at_ns = CASE WHEN ?2 = 'running' THEN ?4 "
	                     "ELSE started_at_ns END, "
	                     "ended_at_ns = CASE WHEN ?2 IN ('done', 'aborted', 'failed') "
	                     "THEN ?4 ELSE ended_at_ns END "
	                     "WHERE id = ?1 AND state IN (?5, ?6)",
	[ST_RUN_GET] = RUN_COLUMNS "WHERE r.id = ?1",
	[ST_RUNS_LIST] = RUN_COLUMNS "WHERE (?1 IS NULL OR r.freq_hz BETWEEN ?1 - ?1 * ?2 "
	                 "AND ?1 + ?1 * ?2) AND " FILTER_WHERE "ORDER BY r.id",
	[ST_REP_ADD] = "INSERT INTO repetition (run_id, rep, trace_path, sha256, samples, "
	               "measured_freq_hz, bias0_v, bias1_v, bias2_v, bias3_v, bias4_v, bias5_v, "
	               "saturated_samples, overruns, source_name, recorded_at_ns) "
	               "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, "
	               "?15, ?16)",
	[ST_REP_PLANNED] = "SELECT reps_planned FROM run WHERE id = ?1",
	[ST_REPS_GET] = "SELECT rep, trace_path, sha256, samples, measured_freq_hz, bias0_v, "
	                "bias1_v, bias2_v, bias3_v, bias4_v, bias5_v, saturated_samples, "
	                "overruns, source_name, recorded_at_ns FROM repetition "
	                "WHERE run_id = ?1 ORDER BY rep",
	[ST_REP_INDEXES] = "SELECT rep FROM repetition WHERE run_id = ?1 ORDER BY rep",
	[ST_ANALYSIS_ADD] = "INSERT INTO analysis (run_id, is_default, filter_kind, filter_order, "
	                    "atten_db, cutoff_mult, cutoff_hz, stopband_hz, padding, "
	                    "software_version, analysed_at_ns, mean_lift_n, peak_lift_n, "
	                    "min_lift_n, rep_sd_n, ci95_n, mean_power_w, energy_per_cycle_j, "
	                    "lift_per_watt, power_loading_g_per_w, cycles, samples_per_cycle, "
	                    "reps, peak_lift_ci95_n, lift_per_watt_ci95, "
	                    "power_loading_ci95_g_per_w) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, "
	                    "?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17, ?18, ?19, ?20, ?21, ?22, "
	                    "?23, ?24, ?25, ?26)",
	[ST_ANALYSIS_REP_ADD] = "INSERT INTO analysis_rep (analysis_id, run_id, rep, mean_lift_n) "
	                        "VALUES (?1, ?2, ?3, ?4)",
	[ST_ANALYSIS_GET] = ANALYSIS_COLUMNS "WHERE id = ?1",
	[ST_ANALYSIS_NEWEST] = ANALYSIS_COLUMNS "WHERE run_id = ?1 AND (?2 = 0 OR is_default = 1) "
	                       "ORDER BY id DESC LIMIT 1",
	[ST_ANALYSIS_REPS] = "SELECT mean_lift_n FROM analysis_rep WHERE analysis_id = ?1 "
	                     "ORDER BY rep",
	[ST_COMPARE_FREQS] = "SELECT DISTINCT r.freq_hz FROM run AS r "
	                     "JOIN wing AS w ON w.id = r.wing_id "
	                     "JOIN layout AS l ON l.id = w.layout_id "
	                     "WHERE r.state = 'done' AND EXISTS (SELECT 1 FROM analysis AS a "
	                     "WHERE a.run_id = r.id AND a.is_default = 1) AND "
	                     FILTER_WHERE "ORDER BY r.freq_hz",
	[ST_COMPARE_LAYOUT] = COMPARE_SQL("w.layout_id", "l.name"),
	[ST_COMPARE_VEINS] = COMPARE_SQL("w.inner_vein_mm, w.outer_vein_mm",
	                                 "w.inner_vein_mm, w.outer_vein_mm"),
};

struct wb_store {
	sqlite3 *db;
	sqlite3_stmt *stmt[ST_MAX];
	char *path;
	char *trace_dir;
	bool readonly;
	bool in_tx; /* inside wb_store_begin() */
	char error[ERROR_MAX];
};

static const char *const state_names[WB_STORE_RUN_STATE_MAX] = {
	[WB_STORE_RUN_QUEUED] = "queued",
	[WB_STORE_RUN_RUNNING] = "running",
	[WB_STORE_RUN_DONE] = "done",
	[WB_STORE_RUN_ABORTED] = "aborted",
	[WB_STORE_RUN_FAILED] = "failed",
};

static const char *const metric_names[WB_STORE_METRIC_MAX] = {
	[WB_STORE_METRIC_MEAN_LIFT_N] = "mean_lift_n",
	[WB_STORE_METRIC_PEAK_LIFT_N] = "peak_lift_n",
	[WB_STORE_METRIC_LIFT_PER_WATT] = "lift_per_watt",
	[WB_STORE_METRIC_POWER_LOADING_G_PER_W] = "power_loading_g_per_w",
};

/* ---- errors --------------------------------------------------------------- */

/* SQLite's primary and extended result codes as negative errnos. */
static int errno_from_sqlite(int rc)
{
	switch (rc) {
	case SQLITE_CONSTRAINT_UNIQUE:
	case SQLITE_CONSTRAINT_PRIMARYKEY:
	case SQLITE_CONSTRAINT_ROWID:
		return -EEXIST;
	case SQLITE_CONSTRAINT_FOREIGNKEY:
		return -ENOENT;
	case SQLITE_CONSTRAINT_TRIGGER:
		return -EPERM;
	default:
		break;
	}
	switch (rc & 0xff) {
	case SQLITE_OK:
		return 0;
	case SQLITE_BUSY:
	case SQLITE_LOCKED:
		return -EBUSY;
	case SQLITE_CORRUPT:
	case SQLITE_NOTADB:
	case SQLITE_FORMAT:
		return -EBADMSG;
	case SQLITE_CONSTRAINT:
	case SQLITE_MISMATCH:
	case SQLITE_RANGE:
	case SQLITE_MISUSE:
	case SQLITE_ERROR:
		return -EINVAL;
	case SQLITE_NOMEM:
		return -ENOMEM;
	case SQLITE_READONLY:
		return -EROFS;
	case SQLITE_FULL:
		return -ENOSPC;
	case SQLITE_PERM:
	case SQLITE_AUTH:
		return -EACCES;
	case SQLITE_CANTOPEN:
		return -ENOENT;
	case SQLITE_TOOBIG:
		return -E2BIG;
	case SQLITE_INTERRUPT:
		return -EINTR;
	case SQLITE_PROTOCOL:
		return -EPROTO;
	case SQLITE_NOLFS:
		return -EFBIG;
	default:
		return -EIO;
	}
}

/* Sets s->error and returns err (< 0). */
__attribute__((format(printf, 3, 4)))
static int fail(wb_store *s, int err, const char *fmt, ...)
{
	va_list ap;

	va_start(ap, fmt);
	vsnprintf(s->error, sizeof(s->error), fmt, ap);
	va_end(ap);
	return err;
}

/* The same for SQLite's result rc: the message ends with SQLite's text. */
__attribute__((format(printf, 3, 4)))
static int fail_sqlite(wb_store *s, int rc, const char *fmt, ...)
{
	va_list ap;
	int n;

	va_start(ap, fmt);
	n = vsnprintf(s->error, sizeof(s->error), fmt, ap);
	va_end(ap);
	if (n >= 0 && (size_t)n < sizeof(s->error))
		snprintf(s->error + n, sizeof(s->error) - (size_t)n, ": %s",
		         sqlite3_errmsg(s->db));
	return errno_from_sqlite(rc);
}

/* ---- small helpers ------------------------------------------------------ */

static int64_t now_ns(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_REALTIME, &ts);
	return (int64_t)ts.tv_sec * INT64_C(1000000000) + ts.tv_nsec;
}

static bool is_positive(double x)
{
	return isfinite(x) && x > 0;
}

/* NaN, or a finite value. */
static bool is_finite_or_nan(double x)
{
	return isnan(x) || isfinite(x);
}

static bool is_sha256_hex(const char *h)
{
	for (size_t i = 0; i < WB_SHA256_HEX_SIZE - 1; i++)
		if (!((h[i] >= '0' && h[i] <= '9') || (h[i] >= 'a' && h[i] <= 'f')))
			return false;
	return h[WB_SHA256_HEX_SIZE - 1] == '\0';
}

static void sha256_hex_of(const char *text, char ret_hex[WB_SHA256_HEX_SIZE])
{
	uint8_t d[WB_SHA256_DIGEST_SIZE];

	wb_sha256_digest(text, strlen(text), d);
	wb_sha256_to_hex(d, ret_hex);
}

/* Not empty, not absolute, every component a name (no "", ".", ".."). */
static bool is_relative_path(const char *p)
{
	if (!p || !*p || *p == '/')
		return false;
	for (const char *c = p; *c;) {
		size_t n = strcspn(c, "/");
		if (n == 0 || (n == 1 && c[0] == '.') || (n == 2 && c[0] == '.' && c[1] == '.'))
			return false;
		c += n;
		if (*c == '/') {
			c++;
			if (!*c)
				return false;
		}
	}
	return true;
}

static int bind_double(sqlite3_stmt *st, int i, double x)
{
	return isnan(x) ? sqlite3_bind_null(st, i) : sqlite3_bind_double(st, i, x);
}

/* 0 (or 0 and NaN for doubles) as NULL. */
static int bind_id(sqlite3_stmt *st, int i, int64_t id)
{
	return id ? sqlite3_bind_int64(st, i, id) : sqlite3_bind_null(st, i);
}

static int bind_text(sqlite3_stmt *st, int i, const char *t)
{
	return t ? sqlite3_bind_text(st, i, t, -1, SQLITE_STATIC) : sqlite3_bind_null(st, i);
}

static int bind_filter_double(sqlite3_stmt *st, int i, double x)
{
	return (x == 0 || isnan(x)) ? sqlite3_bind_null(st, i) : sqlite3_bind_double(st, i, x);
}

static double column_double(sqlite3_stmt *st, int i)
{
	return sqlite3_column_type(st, i) == SQLITE_NULL ? (double)NAN : sqlite3_column_double(st, i);
}

static const char *column_text(sqlite3_stmt *st, int i)
{
	return (const char *)sqlite3_column_text(st, i);
}

/* strdup() of a column that may be NULL; false when out of memory. */
static bool column_dup(sqlite3_stmt *st, int i, const char **ret)
{
	const char *t = column_text(st, i);

	*ret = NULL;
	if (!t)
		return sqlite3_column_type(st, i) == SQLITE_NULL;
	*ret = strdup(t);
	return *ret != NULL;
}

/* The cached statement id, reset and unbound. */
static int stmt(wb_store *s, enum stmt_id id, sqlite3_stmt **ret)
{
	if (!s->stmt[id]) {
		int rc = sqlite3_prepare_v3(s->db, stmt_sql[id], -1, SQLITE_PREPARE_PERSISTENT,
		                            &s->stmt[id], NULL);
		if (rc != SQLITE_OK) {
			s->stmt[id] = NULL;
			return fail_sqlite(s, rc, "preparing statement %d", (int)id);
		}
	} else {
		sqlite3_reset(s->stmt[id]);
		sqlite3_clear_bindings(s->stmt[id]);
	}
	*ret = s->stmt[id];
	return 0;
}

/* Runs a statement that returns no row (transaction control), without
 * touching s->error: the SQLite result code. */
static int exec_quiet(wb_store *s, enum stmt_id id)
{
	sqlite3_stmt *st;
	char saved[ERROR_MAX];
	int rc;

	memcpy(saved, s->error, sizeof(saved));
	if (stmt(s, id, &st) < 0) {
		memcpy(s->error, saved, sizeof(saved));
		return SQLITE_ERROR;
	}
	rc = sqlite3_step(st);
	sqlite3_reset(st);
	return rc == SQLITE_DONE ? SQLITE_OK : rc;
}

/* Steps a statement expected to give at most one row: 1 with a row, 0
 * without, or the error (message "what: ..."). The statement is left on
 * its row: the caller resets it. */
static int step_row(wb_store *s, sqlite3_stmt *st, const char *what)
{
	int rc = sqlite3_step(st);

	if (rc == SQLITE_ROW)
		return 1;
	if (rc == SQLITE_DONE)
		return 0;
	return fail_sqlite(s, rc, "%s", what);
}

/* Steps an INSERT, UPDATE or DELETE: 0 or the error. */
static int step_done(wb_store *s, sqlite3_stmt *st, const char *what)
{
	int rc = sqlite3_step(st);

	sqlite3_reset(st);
	if (rc == SQLITE_DONE)
		return 0;
	return fail_sqlite(s, rc, "%s", what);
}

/* Every write is atomic: a transaction of its own, or a savepoint inside
 * the caller's. */
static int op_begin(wb_store *s)
{
	int rc;

	if (s->readonly)
		return fail(s, -EROFS, "the database was opened read-only");
	if (s->in_tx) {
		if (sqlite3_get_autocommit(s->db))
			return fail(s, -ECANCELED,
			            "the transaction was rolled back after an earlier error: "
			            "roll back and start again");
		rc = exec_quiet(s, ST_SAVEPOINT);
	} else {
		rc = exec_quiet(s, ST_BEGIN);
	}
	if (rc != SQLITE_OK)
		return fail_sqlite(s, rc, "beginning a transaction");
	return 0;
}

/* Ends what op_begin() began: commits (releases) when r == 0, rolls back
 * otherwise; returns r, or the commit's error. */
static int op_end(wb_store *s, int r)
{
	int rc;

	if (s->in_tx) {
		if (sqlite3_get_autocommit(s->db))
			return r; /* SQLite rolled the whole transaction back */
		if (r < 0)
			exec_quiet(s, ST_ROLLBACK_TO);
		rc = exec_quiet(s, ST_RELEASE);
		if (rc != SQLITE_OK && r == 0)
			return fail_sqlite(s, rc, "releasing a savepoint");
		return r;
	}
	if (sqlite3_get_autocommit(s->db))
		return r;
	if (r < 0) {
		exec_quiet(s, ST_ROLLBACK);
		return r;
	}
	rc = exec_quiet(s, ST_COMMIT);
	if (rc != SQLITE_OK) {
		r = fail_sqlite(s, rc, "committing");
		if (!sqlite3_get_autocommit(s->db))
			exec_quiet(s, ST_ROLLBACK);
	}
	return r;
}

/* ---- opening ------------------------------------------------------------ */

unsigned wb_store_schema_version(void)
{
	return (unsigned)N_BUILTIN;
}

const struct wb_store_migration *wb_store_builtin_migrations(size_t *ret_n)
{
	*ret_n = N_BUILTIN;
	return builtin_migrations;
}

/* The migration's lines joined, malloc'd; NULL when out of memory. */
static char *migration_sql(const struct wb_store_migration *m)
{
	size_t len = 0;
	char *sql, *p;

	for (const char *const *l = m->lines; *l; l++)
		len += strlen(*l);
	sql = malloc(len + 1);
	if (!sql)
		return NULL;
	p = sql;
	for (const char *const *l = m->lines; *l; l++) {
		size_t n = strlen(*l);
		memcpy(p, *l, n);
		p += n;
	}
	*p = '\0';
	return sql;
}

/* One integer from a PRAGMA or a query; SQLite's code on failure. */
static int query_int(sqlite3 *db, const char *sql, int64_t *ret)
{
	sqlite3_stmt *st;
	int rc = sqlite3_prepare_v2(db, sql, -1, &st, NULL);

	if (rc != SQLITE_OK)
		return rc;
	rc = sqlite3_step(st);
	if (rc == SQLITE_ROW) {
		*ret = sqlite3_column_int64(st, 0);
		rc = SQLITE_OK;
	} else if (rc == SQLITE_DONE) {
		rc = SQLITE_ERROR;
	}
	sqlite3_finalize(st);
	return rc;
}

/*
 * What the file says it is: application id, version, and whether it holds
 * any table at all. One statement, so one snapshot: read in three, another
 * process's migration could commit between them.
 */
static int read_identity(wb_store *s, int64_t *ret_app, int64_t *ret_version,
                         int64_t *ret_objects)
{
	sqlite3_stmt *st;
	int rc = sqlite3_prepare_v2(s->db,
		"SELECT (SELECT application_id FROM pragma_application_id), "
		"(SELECT user_version FROM pragma_user_version), "
		"(SELECT count(*) FROM sqlite_master)", -1, &st, NULL);

	if (rc == SQLITE_OK) {
		rc = sqlite3_step(st);
		if (rc == SQLITE_ROW) {
			*ret_app = sqlite3_column_int64(st, 0);
			*ret_version = sqlite3_column_int64(st, 1);
			*ret_objects = sqlite3_column_int64(st, 2);
			rc = SQLITE_OK;
		}
		if (rc != SQLITE_OK)
			rc = sqlite3_errcode(s->db);
		sqlite3_finalize(st);
	}
	if (rc != SQLITE_OK)
		return fail_sqlite(s, rc, "%s", s->path);
	return 0;
}

static int check_identity(wb_store *s, int64_t app, int64_t version, int64_t objects,
                          size_t n)
{
	if (app != WB_STORE_APPLICATION_ID && !(app == 0 && objects == 0))
		return fail(s, -EBADMSG, "%s: not a wingbench database (application id %" PRId64
		            ", %" PRId64 " schema objects)", s->path, app, objects);
	if (version < 0 || (uint64_t)version > n)
		return fail(s, -EPROTONOSUPPORT,
		            "%s: database version %" PRId64 " is newer than this wingbench (%zu): "
		            "upgrade wingbench", s->path, version, n);
	return 0;
}

/*
 * Applies migrations version+1..n in one transaction. Foreign keys are off
 * meanwhile (a migration may rebuild a table, as SQLite's ALTER TABLE
 * procedure asks) and checked as a whole before the commit.
 */
static int migrate(wb_store *s, const struct wb_store_migration *m, size_t n)
{
	int64_t app, version, objects;
	char pragma[64];
	char *sql = NULL, *msg = NULL;
	sqlite3_stmt *st = NULL;
	int r, rc;

	rc = sqlite3_exec(s->db, "PRAGMA foreign_keys = OFF", NULL, NULL, NULL);
	if (rc != SQLITE_OK)
		return fail_sqlite(s, rc, "%s: foreign keys", s->path);
	rc = exec_quiet(s, ST_BEGIN);
	if (rc != SQLITE_OK)
		return fail_sqlite(s, rc, "%s: beginning the migration", s->path);

	/* Another process may have migrated while this one waited. */
	r = read_identity(s, &app, &version, &objects);
	if (r < 0)
		goto fail;
	r = check_identity(s, app, version, objects, n);
	if (r < 0)
		goto fail;

	for (size_t i = (size_t)version; i < n; i++) {
		sql = migration_sql(&m[i]);
		if (!sql) {
			r = fail(s, -ENOMEM, "%s: out of memory", s->path);
			goto fail;
		}
		rc = sqlite3_exec(s->db, sql, NULL, NULL, &msg);
		if (rc != SQLITE_OK) {
			r = fail(s, errno_from_sqlite(rc), "%s: migration %s: %s", s->path,
			         m[i].name, msg ? msg : sqlite3_errstr(rc));
			goto fail;
		}
		free(sql);
		sql = NULL;
		/* PRAGMA takes no parameter; the number is ours, not outside input. */
		snprintf(pragma, sizeof(pragma), "PRAGMA user_version = %zu", i + 1);
		rc = sqlite3_exec(s->db, pragma, NULL, NULL, NULL);
		if (rc != SQLITE_OK) {
			r = fail_sqlite(s, rc, "%s: setting the version", s->path);
			goto fail;
		}
	}
	if ((size_t)version < n) {
		snprintf(pragma, sizeof(pragma), "PRAGMA application_id = %d",
		         WB_STORE_APPLICATION_ID);
		rc = sqlite3_exec(s->db, pragma, NULL, NULL, NULL);
		if (rc != SQLITE_OK) {
			r = fail_sqlite(s, rc, "%s: setting the application id", s->path);
			goto fail;
		}
		rc = sqlite3_prepare_v2(s->db, "PRAGMA foreign_key_check", -1, &st, NULL);
		if (rc == SQLITE_OK)
			rc = sqlite3_step(st);
		if (rc == SQLITE_ROW) {
			r = fail(s, -EBADMSG, "%s: after migrating to version %zu, table %s breaks a "
			         "foreign key", s->path, n, column_text(st, 0));
			goto fail;
		}
		if (rc != SQLITE_DONE) {
			r = fail_sqlite(s, rc, "%s: checking foreign keys", s->path);
			goto fail;
		}
		sqlite3_finalize(st);
		st = NULL;
	}
	rc = exec_quiet(s, ST_COMMIT);
	if (rc != SQLITE_OK) {
		r = fail_sqlite(s, rc, "%s: committing the migration", s->path);
		goto fail;
	}
	return 0;

fail:
	sqlite3_finalize(st);
	sqlite3_free(msg);
	free(sql);
	if (!sqlite3_get_autocommit(s->db))
		exec_quiet(s, ST_ROLLBACK);
	return r;
}

/* "<path without its extension>.traces". */
static char *trace_dir_for(const char *path)
{
	const char *base = strrchr(path, '/');
	const char *dot;
	size_t stem;
	char *dir;

	base = base ? base + 1 : path;
	dot = strrchr(base, '.');
	stem = (dot && dot != base) ? (size_t)(dot - path) : strlen(path);
	if (asprintf(&dir, "%.*s.traces", (int)stem, path) < 0)
		return NULL;
	return dir;
}

static int make_dir(const char *dir)
{
	struct stat st;

	if (mkdir(dir, 0777) == 0)
		return 0;
	if (errno != EEXIST)
		return -errno;
	if (stat(dir, &st) < 0)
		return -errno;
	return S_ISDIR(st.st_mode) ? 0 : -ENOTDIR;
}

static int open_connection(wb_store *s, const struct wb_store_migration *m, size_t n,
                           unsigned flags)
{
	int64_t app, version, objects, fk = 0;
	sqlite3_stmt *st;
	int oflags, r, rc;

	if (!(flags & WB_STORE_CREATE) || s->readonly) {
		struct stat sb;
		if (stat(s->path, &sb) < 0)
			return fail(s, -errno, "%s: %s", s->path, strerror(errno));
	}
	if (n == 0)
		return fail(s, -ENOPKG, "%s: this wingbench was built without its database "
		            "schema (store-migrations.h)", s->path);

	oflags = SQLITE_OPEN_NOMUTEX;
	if (s->readonly)
		oflags |= SQLITE_OPEN_READONLY;
	else
		oflags |= SQLITE_OPEN_READWRITE | ((flags & WB_STORE_CREATE) ? SQLITE_OPEN_CREATE : 0);
	rc = sqlite3_open_v2(s->path, &s->db, oflags, NULL);
	if (rc != SQLITE_OK) {
		int e = s->db ? sqlite3_system_errno(s->db) : 0;
		if (!s->db)
			return fail(s, -ENOMEM, "%s: out of memory", s->path);
		return fail(s, e > 0 ? -e : errno_from_sqlite(rc), "%s: %s", s->path,
		            e > 0 ? strerror(e) : sqlite3_errmsg(s->db));
	}
	sqlite3_extended_result_codes(s->db, 1);
	sqlite3_busy_timeout(s->db, WB_STORE_BUSY_TIMEOUT_MS);

	r = read_identity(s, &app, &version, &objects);
	if (r < 0)
		return r;
	r = check_identity(s, app, version, objects, n);
	if (r < 0)
		return r;

	if (!s->readonly) {
		/* journal_mode answers with the mode it is in afterwards. */
		rc = sqlite3_prepare_v2(s->db, "PRAGMA journal_mode = WAL", -1, &st, NULL);
		if (rc == SQLITE_OK) {
			rc = sqlite3_step(st);
			if (rc == SQLITE_ROW) {
				const char *mode = column_text(st, 0);
				rc = (mode && strcmp(mode, "wal") == 0) ? SQLITE_OK : SQLITE_CANTOPEN;
			}
			sqlite3_finalize(st);
		}
		if (rc == SQLITE_CANTOPEN)
			return fail(s, -EIO, "%s: cannot switch to WAL mode", s->path);
		if (rc != SQLITE_OK)
			return fail_sqlite(s, rc, "%s: WAL mode", s->path);
		rc = sqlite3_exec(s->db, "PRAGMA synchronous = FULL", NULL, NULL, NULL);
		if (rc != SQLITE_OK)
			return fail_sqlite(s, rc, "%s: synchronous", s->path);
	}

	if ((size_t)version < n) {
		if (s->readonly)
			return fail(s, -EROFS, "%s: database version %" PRId64 " is older than this "
			            "wingbench (%zu): open it once read-write to upgrade it",
			            s->path, version, n);
		r = migrate(s, m, n);
		if (r < 0)
			return r;
	}

	rc = sqlite3_exec(s->db, "PRAGMA foreign_keys = ON", NULL, NULL, NULL);
	if (rc == SQLITE_OK)
		rc = query_int(s->db, "PRAGMA foreign_keys", &fk);
	if (rc != SQLITE_OK)
		return fail_sqlite(s, rc, "%s: foreign keys", s->path);
	if (fk != 1)
		return fail(s, -ENOTSUP, "%s: this SQLite does not enforce foreign keys", s->path);

	if (!s->readonly) {
		r = make_dir(s->trace_dir);
		if (r < 0)
			return fail(s, r, "%s: %s", s->trace_dir, strerror(-r));
	}
	return 0;
}

wb_store *wb_store_open_with(const char *path, unsigned flags,
                             const struct wb_store_migration *migrations, size_t n,
                             char **ret_error)
{
	wb_store *s;
	int r;

	if (ret_error)
		*ret_error = NULL;
	if (!path || !*path || strcmp(path, ":memory:") == 0 ||
	    (flags & ~(unsigned)(WB_STORE_CREATE | WB_STORE_READONLY)) ||
	    (n > 0 && !migrations)) {
		if (ret_error)
			*ret_error = strdup("invalid database path or flags");
		errno = EINVAL;
		return NULL;
	}
	s = calloc(1, sizeof(*s));
	if (!s) {
		errno = ENOMEM;
		return NULL;
	}
	s->readonly = (flags & WB_STORE_READONLY) != 0;

	/* Absolute, so the trace folder stays right when the process changes
	 * folder; a leading '/' also keeps SQLite from reading "file:" URIs. */
	if (path[0] == '/') {
		s->path = strdup(path);
	} else {
		char *cwd = getcwd(NULL, 0);
		if (cwd && asprintf(&s->path, "%s/%s", cwd, path) < 0)
			s->path = NULL;
		free(cwd);
	}
	if (s->path)
		s->trace_dir = trace_dir_for(s->path);
	if (!s->path || !s->trace_dir) {
		r = fail(s, -ENOMEM, "%s: out of memory", path);
		goto fail;
	}
	if (strcmp(s->trace_dir, s->path) == 0) {
		r = fail(s, -EINVAL, "%s: a database's name must not end in .traces, the name "
		         "of its trace folder", s->path);
		goto fail;
	}

	r = open_connection(s, migrations, n, flags);
	if (r < 0)
		goto fail;
	return s;

fail:
	if (ret_error)
		*ret_error = strdup(s->error);
	wb_store_close(s);
	errno = -r;
	return NULL;
}

wb_store *wb_store_open(const char *path, unsigned flags, char **ret_error)
{
	return wb_store_open_with(path, flags, builtin_migrations, N_BUILTIN, ret_error);
}

wb_store *wb_store_close(wb_store *s)
{
	if (!s)
		return NULL;
	if (s->db && !sqlite3_get_autocommit(s->db))
		exec_quiet(s, ST_ROLLBACK);
	for (size_t i = 0; i < ST_MAX; i++)
		sqlite3_finalize(s->stmt[i]);
	sqlite3_close(s->db);
	free(s->path);
	free(s->trace_dir);
	free(s);
	return NULL;
}

const char *wb_store_error(const wb_store *s)
{
	return s ? s->error : "";
}

const char *wb_store_path(const wb_store *s)
{
	return s->path;
}

const char *wb_store_trace_dir(const wb_store *s)
{
	return s->trace_dir;
}

int wb_store_rep_trace_path(wb_store *s, int64_t run_id, unsigned rep,
                            char **ret_relative, char **ret_absolute)
{
	char *rel = NULL, *abs = NULL, *dir = NULL;
	int r;

	if (run_id <= 0 || rep < 1)
		return fail(s, -EINVAL, "trace path: run %" PRId64 ", repetition %u", run_id, rep);
	if (s->readonly)
		return fail(s, -EROFS, "the database was opened read-only");
	if (asprintf(&dir, "%s/run-%06" PRId64, s->trace_dir, run_id) < 0) {
		dir = NULL;
		goto nomem;
	}
	if (asprintf(&rel, "run-%06" PRId64 "/rep-%02u.wbt", run_id, rep) < 0) {
		rel = NULL;
		goto nomem;
	}
	if (asprintf(&abs, "%s/%s", s->trace_dir, rel) < 0) {
		abs = NULL;
		goto nomem;
	}
	r = make_dir(dir);
	if (r < 0) {
		r = fail(s, r, "%s: %s", dir, strerror(-r));
		goto fail;
	}
	free(dir);
	if (ret_relative)
		*ret_relative = rel;
	else
		free(rel);
	if (ret_absolute)
		*ret_absolute = abs;
	else
		free(abs);
	return 0;

nomem:
	r = fail(s, -ENOMEM, "out of memory");
fail:
	free(dir);
	free(rel);
	free(abs);
	return r;
}

/* ---- transactions ------------------------------------------------------- */

int wb_store_begin(wb_store *s)
{
	int rc;

	if (s->readonly)
		return fail(s, -EROFS, "the database was opened read-only");
	if (s->in_tx)
		return fail(s, -EALREADY, "a transaction is already open");
	rc = exec_quiet(s, ST_BEGIN);
	if (rc != SQLITE_OK)
		return fail_sqlite(s, rc, "beginning a transaction");
	s->in_tx = true;
	return 0;
}

int wb_store_commit(wb_store *s)
{
	int rc;

	if (!s->in_tx)
		return fail(s, -EINVAL, "no transaction to commit");
	s->in_tx = false;
	if (sqlite3_get_autocommit(s->db))
		return fail(s, -ECANCELED, "the transaction was rolled back after an earlier error");
	rc = exec_quiet(s, ST_COMMIT);
	if (rc != SQLITE_OK) {
		int r = fail_sqlite(s, rc, "committing");
		if (!sqlite3_get_autocommit(s->db))
			exec_quiet(s, ST_ROLLBACK);
		return r;
	}
	return 0;
}

int wb_store_rollback(wb_store *s)
{
	if (!s->in_tx)
		return fail(s, -EINVAL, "no transaction to roll back");
	s->in_tx = false;
	if (!sqlite3_get_autocommit(s->db))
		exec_quiet(s, ST_ROLLBACK);
	return 0;
}

/* ---- wings -------------------------------------------------------------- */

static bool two_digits(const char *d, unsigned *ret)
{
	if (d[0] < '0' || d[0] > '9' || d[1] < '0' || d[1] > '9')
		return false;
	*ret = (unsigned)(d[0] - '0') * 10 + (unsigned)(d[1] - '0');
	return true;
}

int wb_store_layout_parse(const char *name, unsigned *ret_alpha_deg, unsigned *ret_beta_deg)
{
	unsigned a, b;

	if (!name || strncmp(name, "Wing", 4) != 0)
		return -EINVAL;
	name += 4;
	if (strcmp(name, "00") == 0) {
		a = b = 0;
	} else {
		if (strlen(name) != 4 || !two_digits(name, &a) || !two_digits(name + 2, &b))
			return -EINVAL;
		if (a < 1 || a > 89 || b < 1 || b > 89)
			return -EINVAL;
	}
	if (ret_alpha_deg)
		*ret_alpha_deg = a;
	if (ret_beta_deg)
		*ret_beta_deg = b;
	return 0;
}

/* The id of an existing row (SELECT id ...), or 0. */
static int find_id(wb_store *s, sqlite3_stmt *st, const char *what, int64_t *ret_id)
{
	int r = step_row(s, st, what);

	*ret_id = r > 0 ? sqlite3_column_int64(st, 0) : 0;
	sqlite3_reset(st);
	return r < 0 ? r : 0;
}

static int layout_get_or_add(wb_store *s, const char *layout, unsigned alpha, unsigned beta,
                             int64_t *ret_id)
{
	sqlite3_stmt *st;
	int r;

	r = stmt(s, ST_LAYOUT_GET, &st);
	if (r < 0)
		return r;
	bind_text(st, 1, layout);
	r = find_id(s, st, "layout", ret_id);
	if (r < 0 || *ret_id)
		return r;
	r = stmt(s, ST_LAYOUT_ADD, &st);
	if (r < 0)
		return r;
	bind_text(st, 1, layout);
	sqlite3_bind_int(st, 2, (int)alpha);
	sqlite3_bind_int(st, 3, (int)beta);
	r = step_done(s, st, layout);
	if (r < 0)
		return r;
	*ret_id = sqlite3_last_insert_rowid(s->db);
	return 0;
}

int wb_store_wing_get_or_add(wb_store *s, const char *layout, double inner_mm,
                             double outer_mm, double mass_g, int64_t *ret_wing_id)
{
	unsigned alpha, beta;
	int64_t layout_id, id;
	sqlite3_stmt *st;
	int r;

	if (wb_store_layout_parse(layout, &alpha, &beta) < 0)
		return fail(s, -EINVAL, "wing layout \"%s\": expected Wing<alpha><beta>, two "
		            "angles of 1 to 89 degrees, two digits each (Wing8235), or Wing00",
		            layout ? layout : "(null)");
	if (!is_positive(inner_mm) || !is_positive(outer_mm))
		return fail(s, -EINVAL, "vein diameters: expected two finite values above 0 mm, "
		            "got %g, %g", inner_mm, outer_mm);
	if (!isnan(mass_g) && !is_positive(mass_g))
		return fail(s, -EINVAL, "wing mass: expected a finite value above 0 g (or "
		            "unknown), got %g", mass_g);

	r = op_begin(s);
	if (r < 0)
		return r;
	r = layout_get_or_add(s, layout, alpha, beta, &layout_id);
	if (r < 0)
		goto end;
	r = stmt(s, ST_WING_GET, &st);
	if (r < 0)
		goto end;
	sqlite3_bind_int64(st, 1, layout_id);
	sqlite3_bind_double(st, 2, inner_mm);
	sqlite3_bind_double(st, 3, outer_mm);
	bind_double(st, 4, mass_g);
	r = find_id(s, st, "wing", &id);
	if (r < 0 || id)
		goto end;
	r = stmt(s, ST_WING_ADD, &st);
	if (r < 0)
		goto end;
	sqlite3_bind_int64(st, 1, layout_id);
	sqlite3_bind_double(st, 2, inner_mm);
	sqlite3_bind_double(st, 3, outer_mm);
	bind_double(st, 4, mass_g);
	r = step_done(s, st, "adding a wing");
	if (r == 0)
		id = sqlite3_last_insert_rowid(s->db);
end:
	r = op_end(s, r);
	if (r == 0)
		*ret_wing_id = id;
	return r;
}

/* ---- mechanisms, calibrations, rigs -------------------------------------- */

int wb_store_mechanism_get_or_add(wb_store *s, const struct wb_linkage *rods,
                                  int64_t *ret_mechanism_id)
{
	struct wb_linkage_kinematics kin;
	wb_linkage_error err;
	sqlite3_stmt *st;
	int64_t id;
	int r;

	if (!rods)
		return fail(s, -EINVAL, "mechanism: no rod lengths");
	r = wb_linkage_analyse(rods, &kin, &err);
	if (r < 0)
		return fail(s, r, "mechanism: %s", err.message);

	r = op_begin(s);
	if (r < 0)
		return r;
	r = stmt(s, ST_MECH_FIND, &st);
	if (r < 0)
		goto end;
	sqlite3_bind_double(st, 1, rods->crank_mm);
	sqlite3_bind_double(st, 2, rods->coupler_mm);
	sqlite3_bind_double(st, 3, rods->rocker_mm);
	sqlite3_bind_double(st, 4, rods->frame_mm);
	r = find_id(s, st, "mechanism", &id);
	if (r < 0 || id)
		goto end;
	r = stmt(s, ST_MECH_ADD, &st);
	if (r < 0)
		goto end;
	sqlite3_bind_double(st, 1, rods->crank_mm);
	sqlite3_bind_double(st, 2, rods->coupler_mm);
	sqlite3_bind_double(st, 3, rods->rocker_mm);
	sqlite3_bind_double(st, 4, rods->frame_mm);
	sqlite3_bind_double(st, 5, kin.k);
	sqlite3_bind_double(st, 6, kin.swing_deg);
	sqlite3_bind_double(st, 7, kin.gamma_min_deg);
	r = step_done(s, st, "adding a mechanism");
	if (r == 0)
		id = sqlite3_last_insert_rowid(s->db);
end:
	r = op_end(s, r);
	if (r == 0)
		*ret_mechanism_id = id;
	return r;
}

int wb_store_mechanism_get(wb_store *s, int64_t mechanism_id, struct wb_store_mechanism *ret)
{
	sqlite3_stmt *st;
	int r;

	r = stmt(s, ST_MECH_GET, &st);
	if (r < 0)
		return r;
	sqlite3_bind_int64(st, 1, mechanism_id);
	r = step_row(s, st, "mechanism");
	if (r == 0)
		r = fail(s, -ENOENT, "no mechanism %" PRId64, mechanism_id);
	if (r > 0) {
		ret->rods.crank_mm = sqlite3_column_double(st, 0);
		ret->rods.coupler_mm = sqlite3_column_double(st, 1);
		ret->rods.rocker_mm = sqlite3_column_double(st, 2);
		ret->rods.frame_mm = sqlite3_column_double(st, 3);
		ret->k = sqlite3_column_double(st, 4);
		ret->swing_deg = sqlite3_column_double(st, 5);
		ret->gamma_min_deg = sqlite3_column_double(st, 6);
		r = 0;
	}
	sqlite3_reset(st);
	return r;
}

static bool nonempty(const char *t)
{
	return t && *t;
}

/* The working matrix as JSON: 6 rows of 6 numbers, 17 significant digits
 * (each double reads back bit for bit). */
static char *matrix_json(const double m[6][6])
{
	char *buf = malloc(6 * 6 * 26 + 16), *p = buf;

	if (!buf)
		return NULL;
	*p++ = '[';
	for (int i = 0; i < 6; i++) {
		*p++ = '[';
		for (int j = 0; j < 6; j++)
			p += sprintf(p, "%s%.17g", j ? "," : "", m[i][j]);
		*p++ = ']';
		if (i < 5)
			*p++ = ',';
	}
	*p++ = ']';
	*p = '\0';
	return buf;
}

static bool matrix_parse(const char *text, double ret[6][6])
{
	double m[6][6];
	json_t *root = text ? json_loads(text, 0, NULL) : NULL;
	bool ok = json_is_array(root) && json_array_size(root) == 6;

	for (size_t i = 0; ok && i < 6; i++) {
		json_t *row = json_array_get(root, i);
		ok = json_is_array(row) && json_array_size(row) == 6;
		for (size_t j = 0; ok && j < 6; j++) {
			json_t *v = json_array_get(row, j);
			ok = json_is_number(v);
			if (ok)
				m[i][j] = json_number_value(v);
		}
	}
	json_decref(root);
	if (ok)
		memcpy(ret, m, sizeof(m));
	return ok;
}

int wb_store_calibration_get_or_add(wb_store *s, const struct wb_store_calibration *cal,
                                    int64_t *ret_calibration_id)
{
	char hex[WB_SHA256_HEX_SIZE];
	char *json = NULL;
	sqlite3_stmt *st;
	int64_t id;
	int r;

	if (!cal || !cal->contents)
		return fail(s, -EINVAL, "calibration: no file contents");
	if (!nonempty(cal->serial) || !nonempty(cal->force_units) || !nonempty(cal->torque_units))
		return fail(s, -EINVAL, "calibration: serial and units must not be empty");
	for (int i = 0; i < 36; i++)
		if (!isfinite(cal->matrix[i / 6][i % 6]))
			return fail(s, -EINVAL, "calibration: matrix element [%d][%d] is not finite",
			            i / 6, i % 6);
	sha256_hex_of(cal->contents, hex);

	r = op_begin(s);
	if (r < 0)
		return r;
	r = stmt(s, ST_CAL_FIND, &st);
	if (r < 0)
		goto end;
	bind_text(st, 1, hex);
	r = find_id(s, st, "calibration", &id);
	if (r < 0 || id)
		goto end;
	json = matrix_json(cal->matrix);
	if (!json) {
		r = fail(s, -ENOMEM, "out of memory");
		goto end;
	}
	r = stmt(s, ST_CAL_ADD, &st);
	if (r < 0)
		goto end;
	bind_text(st, 1, hex);
	bind_text(st, 2, cal->serial);
	bind_text(st, 3, cal->force_units);
	bind_text(st, 4, cal->torque_units);
	bind_text(st, 5, json);
	bind_text(st, 6, cal->contents);
	r = step_done(s, st, "adding a calibration");
	if (r == 0)
		id = sqlite3_last_insert_rowid(s->db);
end:
	free(json);
	r = op_end(s, r);
	if (r == 0)
		*ret_calibration_id = id;
	return r;
}

void wb_store_calibration_clear(struct wb_store_calibration *cal)
{
	if (!cal)
		return;
	free((char *)cal->contents);
	free((char *)cal->serial);
	free((char *)cal->force_units);
	free((char *)cal->torque_units);
	memset(cal, 0, sizeof(*cal));
}

int wb_store_calibration_get(wb_store *s, int64_t calibration_id,
                             struct wb_store_calibration *ret)
{
	struct wb_store_calibration c = { 0 };
	sqlite3_stmt *st;
	const char *sha;
	int r;

	r = stmt(s, ST_CAL_GET, &st);
	if (r < 0)
		return r;
	sqlite3_bind_int64(st, 1, calibration_id);
	r = step_row(s, st, "calibration");
	if (r == 0)
		r = fail(s, -ENOENT, "no calibration %" PRId64, calibration_id);
	if (r < 0)
		goto fail;
	sha = column_text(st, 0);
	if (!sha || strlen(sha) != WB_SHA256_HEX_SIZE - 1 ||
	    !matrix_parse(column_text(st, 4), c.matrix)) {
		r = fail(s, -EBADMSG, "calibration %" PRId64 ": bad digest or matrix_json",
		         calibration_id);
		goto fail;
	}
	memcpy(c.sha256_hex, sha, WB_SHA256_HEX_SIZE);
	if (!column_dup(st, 1, &c.serial) || !column_dup(st, 2, &c.force_units) ||
	    !column_dup(st, 3, &c.torque_units) || !column_dup(st, 5, &c.contents)) {
		r = fail(s, -ENOMEM, "out of memory");
		goto fail;
	}
	sqlite3_reset(st);
	*ret = c;
	return 0;

fail:
	sqlite3_reset(st);
	wb_store_calibration_clear(&c);
	return r;
}

int wb_store_rig_get_or_add(wb_store *s, const char *contents, int64_t *ret_rig_id)
{
	char hex[WB_SHA256_HEX_SIZE];
	sqlite3_stmt *st;
	int64_t id;
	int r;

	if (!contents)
		return fail(s, -EINVAL, "rig: no contents");
	sha256_hex_of(contents, hex);

	r = op_begin(s);
	if (r < 0)
		return r;
	r = stmt(s, ST_RIG_FIND, &st);
	if (r < 0)
		goto end;
	bind_text(st, 1, hex);
	r = find_id(s, st, "rig", &id);
	if (r < 0 || id)
		goto end;
	r = stmt(s, ST_RIG_ADD, &st);
	if (r < 0)
		goto end;
	bind_text(st, 1, hex);
	bind_text(st, 2, contents);
	r = step_done(s, st, "adding a rig configuration");
	if (r == 0)
		id = sqlite3_last_insert_rowid(s->db);
end:
	r = op_end(s, r);
	if (r == 0)
		*ret_rig_id = id;
	return r;
}

int wb_store_rig_get(wb_store *s, int64_t rig_id, char **ret_contents,
                     char ret_sha256_hex[WB_SHA256_HEX_SIZE])
{
	sqlite3_stmt *st;
	const char *sha;
	char *contents = NULL;
	int r;

	r = stmt(s, ST_RIG_GET, &st);
	if (r < 0)
		return r;
	sqlite3_bind_int64(st, 1, rig_id);
	r = step_row(s, st, "rig");
	if (r == 0)
		r = fail(s, -ENOENT, "no rig configuration %" PRId64, rig_id);
	if (r < 0)
		goto end;
	sha = column_text(st, 1);
	if (!sha || strlen(sha) != WB_SHA256_HEX_SIZE - 1) {
		r = fail(s, -EBADMSG, "rig %" PRId64 ": bad digest", rig_id);
		goto end;
	}
	if (!column_dup(st, 0, (const char **)&contents) || !contents) {
		r = fail(s, -ENOMEM, "out of memory");
		goto end;
	}
	if (ret_sha256_hex)
		memcpy(ret_sha256_hex, sha, WB_SHA256_HEX_SIZE);
	*ret_contents = contents;
	contents = NULL;
	r = 0;
end:
	sqlite3_reset(st);
	free(contents);
	return r;
}

/* ---- runs --------------------------------------------------------------- */

const char *wb_store_run_state_name(enum wb_store_run_state state)
{
	return (unsigned)state < WB_STORE_RUN_STATE_MAX ? state_names[state] : NULL;
}

int wb_store_run_state_from_name(const char *name, enum wb_store_run_state *ret_state)
{
	for (unsigned i = 0; name && i < WB_STORE_RUN_STATE_MAX; i++)
		if (strcmp(name, state_names[i]) == 0) {
			*ret_state = (enum wb_store_run_state)i;
			return 0;
		}
	return -EINVAL;
}

static bool needs_reason(enum wb_store_run_state state)
{
	return state == WB_STORE_RUN_ABORTED || state == WB_STORE_RUN_FAILED;
}

static int run_check(wb_store *s, const struct wb_store_run *run)
{
	if (!run)
		return fail(s, -EINVAL, "run: none given");
	if (run->wing_id <= 0 || run->mechanism_id < 0 || run->calibration_id <= 0 ||
	    run->rig_id <= 0)
		return fail(s, -EINVAL, "run: wing, calibration and rig ids must be above 0 "
		            "(mechanism 0 or above)");
	if (!is_positive(run->freq_hz))
		return fail(s, -EINVAL, "run: frequency %g Hz: expected a finite value above 0",
		            run->freq_hz);
	if (!is_positive(run->amplitude_deg) || run->amplitude_deg >= 180)
		return fail(s, -EINVAL, "run: amplitude %g deg: expected 0 < amplitude < 180",
		            run->amplitude_deg);
	if (!isfinite(run->k) || run->k < 1)
		return fail(s, -EINVAL, "run: k %g: expected a finite quick-return ratio of 1 or "
		            "more", run->k);
	if (run->reps_planned < 1 || run->reps_planned > INT32_MAX)
		return fail(s, -EINVAL, "run: %u repetitions planned", run->reps_planned);
	if (!(isnan(run->tare_s) || is_positive(run->tare_s)) ||
	    !(isnan(run->settle_s) || (isfinite(run->settle_s) && run->settle_s >= 0)) ||
	    !(isnan(run->measure_s) || is_positive(run->measure_s)))
		return fail(s, -EINVAL, "run: durations tare %g s, settle %g s, measure %g s: "
		            "expected > 0, >= 0, > 0 (or unknown)",
		            run->tare_s, run->settle_s, run->measure_s);
	if ((unsigned)run->state >= WB_STORE_RUN_STATE_MAX)
		return fail(s, -EINVAL, "run: unknown state %d", (int)run->state);
	if (needs_reason(run->state) && !nonempty(run->state_reason))
		return fail(s, -EINVAL, "run: a run %s needs a reason", state_names[run->state]);
	return 0;
}

int wb_store_run_add(wb_store *s, const struct wb_store_run *run, int64_t *ret_run_id)
{
	sqlite3_stmt *st;
	int64_t id = 0;
	int r;

	r = run_check(s, run);
	if (r < 0)
		return r;
	r = op_begin(s);
	if (r < 0)
		return r;

	r = stmt(s, ST_RUN_PARENTS, &st);
	if (r < 0)
		goto end;
	sqlite3_bind_int64(st, 1, run->wing_id);
	bind_id(st, 2, run->mechanism_id);
	sqlite3_bind_int64(st, 3, run->calibration_id);
	sqlite3_bind_int64(st, 4, run->rig_id);
	r = step_row(s, st, "run");
	if (r > 0) {
		static const char *const what[] = { "wing", "mechanism", "calibration", "rig" };
		const int64_t ids[] = { run->wing_id, run->mechanism_id, run->calibration_id,
		                        run->rig_id };
		r = 0;
		for (int i = 0; i < 4 && r == 0; i++)
			if (!sqlite3_column_int(st, i))
				r = fail(s, -ENOENT, "run: no %s %" PRId64, what[i], ids[i]);
	} else if (r == 0) {
		r = fail(s, -EIO, "run: no answer about its wing");
	}
	sqlite3_reset(st);
	if (r < 0)
		goto end;

	r = stmt(s, ST_RUN_ADD, &st);
	if (r < 0)
		goto end;
	sqlite3_bind_int64(st, 1, run->wing_id);
	bind_id(st, 2, run->mechanism_id);
	sqlite3_bind_int64(st, 3, run->calibration_id);
	sqlite3_bind_int64(st, 4, run->rig_id);
	sqlite3_bind_double(st, 5, run->freq_hz);
	sqlite3_bind_double(st, 6, run->amplitude_deg);
	sqlite3_bind_double(st, 7, run->k);
	sqlite3_bind_int64(st, 8, run->reps_planned);
	bind_double(st, 9, run->tare_s);
	bind_double(st, 10, run->settle_s);
	bind_double(st, 11, run->measure_s);
	bind_text(st, 12, run->operator_name);
	bind_text(st, 13, state_names[run->state]);
	bind_text(st, 14, run->state_reason);
	sqlite3_bind_int64(st, 15, run->queued_at_ns ? run->queued_at_ns : now_ns());
	bind_id(st, 16, run->started_at_ns);
	bind_id(st, 17, run->ended_at_ns);
	r = step_done(s, st, "adding a run");
	if (r == 0)
		id = sqlite3_last_insert_rowid(s->db);
end:
	r = op_end(s, r);
	if (r == 0)
		*ret_run_id = id;
	return r;
}

int wb_store_run_set_state(wb_store *s, int64_t run_id, enum wb_store_run_state state,
                           const char *why)
{
	/* The states each one may be reached from (two at most). */
	static const int from[WB_STORE_RUN_STATE_MAX][2] = {
		[WB_STORE_RUN_QUEUED] = { -1, -1 },
		[WB_STORE_RUN_RUNNING] = { WB_STORE_RUN_QUEUED, -1 },
		[WB_STORE_RUN_DONE] = { WB_STORE_RUN_RUNNING, -1 },
		[WB_STORE_RUN_ABORTED] = { WB_STORE_RUN_QUEUED, WB_STORE_RUN_RUNNING },
		[WB_STORE_RUN_FAILED] = { WB_STORE_RUN_QUEUED, WB_STORE_RUN_RUNNING },
	};
	sqlite3_stmt *st;
	int r;

	if ((unsigned)state >= WB_STORE_RUN_STATE_MAX)
		return fail(s, -EINVAL, "run %" PRId64 ": unknown state %d", run_id, (int)state);
	if (needs_reason(state) && !nonempty(why))
		return fail(s, -EINVAL, "run %" PRId64 ": a run %s needs a reason", run_id,
		            state_names[state]);
	r = op_begin(s);
	if (r < 0)
		return r;
	r = stmt(s, ST_RUN_SET_STATE, &st);
	if (r < 0)
		goto end;
	sqlite3_bind_int64(st, 1, run_id);
	bind_text(st, 2, state_names[state]);
	bind_text(st, 3, why);
	sqlite3_bind_int64(st, 4, now_ns());
	for (int i = 0; i < 2; i++) {
		int f = from[state][i] >= 0 ? from[state][i] : from[state][0];
		if (f >= 0)
			bind_text(st, 5 + i, state_names[f]);
	}
	r = step_done(s, st, "changing the run's state");
	if (r < 0)
		goto end;
	if (sqlite3_changes(s->db) == 0) {
		r = stmt(s, ST_RUN_STATE, &st);
		if (r < 0)
			goto end;
		sqlite3_bind_int64(st, 1, run_id);
		r = step_row(s, st, "run");
		if (r == 0)
			r = fail(s, -ENOENT, "no run %" PRId64, run_id);
		else if (r > 0)
			r = fail(s, -EPERM, "run %" PRId64 " is %s: it cannot become %s", run_id,
			         column_text(st, 0), state_names[state]);
		sqlite3_reset(st);
	}
end:
	return op_end(s, r);
}

/* The run on st's row (RUN_COLUMNS); strings point into the row. */
static int run_from_row(wb_store *s, sqlite3_stmt *st, struct wb_store_run *ret)
{
	struct wb_store_run run = {
		.id = sqlite3_column_int64(st, 0),
		.wing_id = sqlite3_column_int64(st, 1),
		.mechanism_id = sqlite3_column_int64(st, 2),
		.calibration_id = sqlite3_column_int64(st, 3),
		.rig_id = sqlite3_column_int64(st, 4),
		.freq_hz = sqlite3_column_double(st, 5),
		.amplitude_deg = sqlite3_column_double(st, 6),
		.k = sqlite3_column_double(st, 7),
		.reps_planned = (unsigned)sqlite3_column_int64(st, 8),
		.tare_s = column_double(st, 9),
		.settle_s = column_double(st, 10),
		.measure_s = column_double(st, 11),
		.operator_name = column_text(st, 12),
		.state_reason = column_text(st, 14),
		.queued_at_ns = sqlite3_column_int64(st, 15),
		.started_at_ns = sqlite3_column_int64(st, 16),
		.ended_at_ns = sqlite3_column_int64(st, 17),
		.reps_recorded = (unsigned)sqlite3_column_int64(st, 18),
		.layout = column_text(st, 19),
		.inner_mm = sqlite3_column_double(st, 20),
		.outer_mm = sqlite3_column_double(st, 21),
		.mass_g = column_double(st, 22),
	};

	if (wb_store_run_state_from_name(column_text(st, 13), &run.state) < 0)
		return fail(s, -EBADMSG, "run %" PRId64 ": unknown state \"%s\"", run.id,
		            column_text(st, 13) ? column_text(st, 13) : "(null)");
	*ret = run;
	return 0;
}

void wb_store_run_clear(struct wb_store_run *run)
{
	if (!run)
		return;
	free((char *)run->operator_name);
	free((char *)run->state_reason);
	free((char *)run->layout);
	memset(run, 0, sizeof(*run));
}

int wb_store_run_get(wb_store *s, int64_t run_id, struct wb_store_run *ret)
{
	struct wb_store_run run;
	sqlite3_stmt *st;
	int r;

	r = stmt(s, ST_RUN_GET, &st);
	if (r < 0)
		return r;
	sqlite3_bind_int64(st, 1, run_id);
	r = step_row(s, st, "run");
	if (r == 0)
		r = fail(s, -ENOENT, "no run %" PRId64, run_id);
	if (r > 0)
		r = run_from_row(s, st, &run);
	if (r == 0) {
		/* Copies of the row's strings. */
		if (!column_dup(st, 12, &run.operator_name) ||
		    !column_dup(st, 14, &run.state_reason) || !column_dup(st, 19, &run.layout)) {
			wb_store_run_clear(&run);
			r = fail(s, -ENOMEM, "out of memory");
		}
	}
	sqlite3_reset(st);
	if (r == 0)
		*ret = run;
	return r;
}

static void bind_filter(sqlite3_stmt *st, const struct wb_store_run_filter *f)
{
	sqlite3_bind_double(st, 2, WB_STORE_REL_TOL);
	if (!f)
		return;
	bind_text(st, 3, f->layout);
	bind_filter_double(st, 4, f->inner_mm);
	bind_filter_double(st, 5, f->outer_mm);
	bind_filter_double(st, 6, f->amplitude_deg);
	bind_filter_double(st, 7, f->k);
}

int wb_store_runs_list(wb_store *s, const struct wb_store_run_filter *filter,
                       wb_store_run_fn fn, void *userdata)
{
	struct wb_store_run run;
	sqlite3_stmt *st;
	int r, rc;

	if (!fn)
		return fail(s, -EINVAL, "runs: no callback");
	r = stmt(s, ST_RUNS_LIST, &st);
	if (r < 0)
		return r;
	bind_filter(st, filter);
	if (filter)
		bind_filter_double(st, 1, filter->freq_hz);
	while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
		r = run_from_row(s, st, &run);
		if (r < 0)
			break;
		if (filter && filter->states && !(filter->states & (1u << run.state)))
			continue;
		r = fn(&run, userdata);
		if (r < 0)
			break;
	}
	if (r >= 0 && rc != SQLITE_DONE)
		r = fail_sqlite(s, rc, "listing runs");
	sqlite3_reset(st);
	return r < 0 ? r : 0;
}

/* ---- repetitions -------------------------------------------------------- */

int wb_store_rep_add(wb_store *s, int64_t run_id, const struct wb_store_rep *rep)
{
	sqlite3_stmt *st;
	int r;

	if (!rep || rep->rep < 1 || rep->rep > INT32_MAX)
		return fail(s, -EINVAL, "run %" PRId64 ": repetition index must be 1 or more",
		            run_id);
	if (!is_relative_path(rep->trace_path))
		return fail(s, -EINVAL, "run %" PRId64 ", repetition %u: trace path \"%s\" is not "
		            "relative to the trace folder", run_id, rep->rep,
		            rep->trace_path ? rep->trace_path : "(null)");
	if (!is_sha256_hex(rep->sha256_hex))
		return fail(s, -EINVAL, "run %" PRId64 ", repetition %u: SHA-256 must be 64 "
		            "lowercase hexadecimal digits", run_id, rep->rep);
	if (rep->samples > INT64_MAX || rep->saturated_samples > INT64_MAX ||
	    rep->overruns > INT64_MAX)
		return fail(s, -EINVAL, "run %" PRId64 ", repetition %u: counts out of range",
		            run_id, rep->rep);
	if (!(isnan(rep->measured_freq_hz) || rep->measured_freq_hz == 0 ||
	      is_positive(rep->measured_freq_hz)))
		return fail(s, -EINVAL, "run %" PRId64 ", repetition %u: measured frequency %g Hz",
		            run_id, rep->rep, rep->measured_freq_hz);
	for (int i = 0; i < 6; i++)
		if (!is_finite_or_nan(rep->bias_v[i]))
			return fail(s, -EINVAL, "run %" PRId64 ", repetition %u: bias of SG%d is %g",
			            run_id, rep->rep, i, rep->bias_v[i]);

	r = op_begin(s);
	if (r < 0)
		return r;
	r = stmt(s, ST_REP_ADD, &st);
	if (r < 0)
		goto end;
	sqlite3_bind_int64(st, 1, run_id);
	sqlite3_bind_int64(st, 2, rep->rep);
	bind_text(st, 3, rep->trace_path);
	bind_text(st, 4, rep->sha256_hex);
	sqlite3_bind_int64(st, 5, (int64_t)rep->samples);
	if (rep->measured_freq_hz > 0)
		sqlite3_bind_double(st, 6, rep->measured_freq_hz);
	for (int i = 0; i < 6; i++)
		bind_double(st, 7 + i, rep->bias_v[i]);
	sqlite3_bind_int64(st, 13, (int64_t)rep->saturated_samples);
	sqlite3_bind_int64(st, 14, (int64_t)rep->overruns);
	bind_text(st, 15, rep->source_name);
	sqlite3_bind_int64(st, 16, rep->recorded_at_ns ? rep->recorded_at_ns : now_ns());
	r = sqlite3_step(st);
	sqlite3_reset(st);
	if (r == SQLITE_CONSTRAINT_FOREIGNKEY)
		r = fail(s, -ENOENT, "run %" PRId64 ", repetition %u: no such run", run_id,
		         rep->rep);
	else if (r != SQLITE_DONE)
		r = fail_sqlite(s, r, "run %" PRId64 ", repetition %u", run_id, rep->rep);
	else
		r = 0;
	if (r < 0)
		goto end;

	/* Only now: the foreign key, not this look-up, finds a missing run. */
	r = stmt(s, ST_REP_PLANNED, &st);
	if (r < 0)
		goto end;
	sqlite3_bind_int64(st, 1, run_id);
	r = step_row(s, st, "run");
	if (r > 0 && (uint64_t)sqlite3_column_int64(st, 0) < rep->rep)
		r = fail(s, -EINVAL, "run %" PRId64 ": repetition %u of %" PRId64 " planned",
		         run_id, rep->rep, (int64_t)sqlite3_column_int64(st, 0));
	else if (r >= 0)
		r = 0;
	sqlite3_reset(st);
end:
	return op_end(s, r);
}

struct wb_store_rep *wb_store_reps_free(struct wb_store_rep *reps, size_t n)
{
	for (size_t i = 0; reps && i < n; i++) {
		free((char *)reps[i].trace_path);
		free((char *)reps[i].source_name);
	}
	free(reps);
	return NULL;
}

static int run_exists(wb_store *s, int64_t run_id)
{
	sqlite3_stmt *st;
	int r = stmt(s, ST_RUN_EXISTS, &st);

	if (r < 0)
		return r;
	sqlite3_bind_int64(st, 1, run_id);
	r = step_row(s, st, "run");
	sqlite3_reset(st);
	if (r == 0)
		return fail(s, -ENOENT, "no run %" PRId64, run_id);
	return r < 0 ? r : 0;
}

int wb_store_reps_get(wb_store *s, int64_t run_id, struct wb_store_rep **ret_reps,
                      size_t *ret_n)
{
	struct wb_store_rep *reps = NULL;
	size_t n = 0, cap = 0;
	sqlite3_stmt *st;
	int r, rc;

	r = run_exists(s, run_id);
	if (r < 0)
		return r;
	r = stmt(s, ST_REPS_GET, &st);
	if (r < 0)
		return r;
	sqlite3_bind_int64(st, 1, run_id);
	while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
		struct wb_store_rep *p;
		const char *sha = column_text(st, 2);

		if (n == cap) {
			cap = cap ? 2 * cap : 16;
			p = realloc(reps, cap * sizeof(*reps));
			if (!p) {
				r = fail(s, -ENOMEM, "out of memory");
				goto fail;
			}
			reps = p;
		}
		p = &reps[n];
		memset(p, 0, sizeof(*p));
		n++;
		p->rep = (unsigned)sqlite3_column_int64(st, 0);
		if (!sha || strlen(sha) != WB_SHA256_HEX_SIZE - 1) {
			r = fail(s, -EBADMSG, "run %" PRId64 ", repetition %u: bad digest", run_id,
			         p->rep);
			goto fail;
		}
		memcpy(p->sha256_hex, sha, WB_SHA256_HEX_SIZE);
		p->samples = (uint64_t)sqlite3_column_int64(st, 3);
		p->measured_freq_hz = column_double(st, 4);
		for (int i = 0; i < 6; i++)
			p->bias_v[i] = column_double(st, 5 + i);
		p->saturated_samples = (uint64_t)sqlite3_column_int64(st, 11);
		p->overruns = (uint64_t)sqlite3_column_int64(st, 12);
		p->recorded_at_ns = sqlite3_column_int64(st, 14);
		if (!column_dup(st, 1, &p->trace_path) || !column_dup(st, 13, &p->source_name)) {
			r = fail(s, -ENOMEM, "out of memory");
			goto fail;
		}
	}
	if (rc != SQLITE_DONE) {
		r = fail_sqlite(s, rc, "run %" PRId64 ": repetitions", run_id);
		goto fail;
	}
	sqlite3_reset(st);
	*ret_reps = reps;
	*ret_n = n;
	return 0;

fail:
	sqlite3_reset(st);
	wb_store_reps_free(reps, n);
	return r;
}

/* ---- analyses ----------------------------------------------------------- */

static bool is_nonneg_or_nan(double x)
{
	return isnan(x) || (isfinite(x) && x >= 0);
}

static int analysis_check(wb_store *s, const struct wb_store_analysis *a,
                          const struct wb_store_result *res, const double *rep_means,
                          size_t nreps)
{
	bool mult, hz;

	if (!a || !res)
		return fail(s, -EINVAL, "analysis: no settings or results");
	if (!nonempty(a->filter_kind) || !nonempty(a->padding))
		return fail(s, -EINVAL, "analysis: filter kind and padding must not be empty");
	if (a->software_version && !*a->software_version)
		return fail(s, -EINVAL, "analysis: empty software version");
	if (a->filter_order < 1 || a->filter_order > 64)
		return fail(s, -EINVAL, "analysis: filter order %u: expected 1 to 64",
		            a->filter_order);
	if (!is_positive(a->atten_db) || !is_positive(a->stopband_hz))
		return fail(s, -EINVAL, "analysis: attenuation %g dB and stop-band edge %g Hz "
		            "must be finite and above 0", a->atten_db, a->stopband_hz);
	mult = is_positive(a->cutoff_mult);
	hz = is_positive(a->cutoff_hz);
	if (mult == hz || !(mult || a->cutoff_mult == 0 || isnan(a->cutoff_mult)) ||
	    !(hz || a->cutoff_hz == 0 || isnan(a->cutoff_hz)))
		return fail(s, -EINVAL, "analysis: expected either cutoff_mult or cutoff_hz above "
		            "0, the other 0, got %g and %g", a->cutoff_mult, a->cutoff_hz);
	if (!isfinite(res->mean_lift_n) || !isfinite(res->peak_lift_n) ||
	    !isfinite(res->min_lift_n))
		return fail(s, -EINVAL, "analysis: mean, peak and minimum lift must be finite");
	if (!is_nonneg_or_nan(res->rep_sd_n) || !is_nonneg_or_nan(res->ci95_n) ||
	    !is_nonneg_or_nan(res->peak_lift_ci95_n) || !is_nonneg_or_nan(res->lift_per_watt_ci95) ||
	    !is_nonneg_or_nan(res->power_loading_ci95_g_per_w))
		return fail(s, -EINVAL, "analysis: rep_sd_n %g, ci95_n %g and the other ci95s must "
		            "be 0 or more (or undefined)", res->rep_sd_n, res->ci95_n);
	if (!is_finite_or_nan(res->mean_power_w) || !is_finite_or_nan(res->energy_per_cycle_j) ||
	    !is_finite_or_nan(res->lift_per_watt) || !is_finite_or_nan(res->power_loading_g_per_w))
		return fail(s, -EINVAL, "analysis: power figures must be finite or undefined "
		            "(NaN), got %g W, %g J, %g N/W, %g g/W", res->mean_power_w,
		            res->energy_per_cycle_j, res->lift_per_watt, res->power_loading_g_per_w);
	if (res->cycles < 1 || res->samples_per_cycle < 1 || res->cycles > INT32_MAX ||
	    res->samples_per_cycle > INT32_MAX)
		return fail(s, -EINVAL, "analysis: %u cycles of %u samples", res->cycles,
		            res->samples_per_cycle);
	if (nreps < 1 || !rep_means)
		return fail(s, -EINVAL, "analysis: no per-repetition mean lift");
	for (size_t i = 0; i < nreps; i++)
		if (!isfinite(rep_means[i]))
			return fail(s, -EINVAL, "analysis: mean lift of repetition %zu is %g", i + 1,
			            rep_means[i]);
	return 0;
}

int wb_store_analysis_add(wb_store *s, int64_t run_id, const struct wb_store_analysis *a,
                          const struct wb_store_result *res,
                          const double *rep_mean_lift_n, size_t nreps,
                          int64_t *ret_analysis_id)
{
	int64_t *reps = NULL, id = 0;
	size_t n = 0;
	sqlite3_stmt *st;
	int r, rc;

	r = analysis_check(s, a, res, rep_mean_lift_n, nreps);
	if (r < 0)
		return r;
	r = op_begin(s);
	if (r < 0)
		return r;
	r = run_exists(s, run_id);
	if (r < 0)
		goto end;

	/* The run's repetition indexes, in order: rep_mean_lift_n[i] is the
	 * i-th's. */
	reps = malloc(nreps * sizeof(*reps));
	if (!reps) {
		r = fail(s, -ENOMEM, "out of memory");
		goto end;
	}
	r = stmt(s, ST_REP_INDEXES, &st);
	if (r < 0)
		goto end;
	sqlite3_bind_int64(st, 1, run_id);
	while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
		if (n < nreps)
			reps[n] = sqlite3_column_int64(st, 0);
		n++;
	}
	sqlite3_reset(st);
	if (rc != SQLITE_DONE) {
		r = fail_sqlite(s, rc, "run %" PRId64 ": repetitions", run_id);
		goto end;
	}
	if (n != nreps) {
		r = fail(s, -EINVAL, "run %" PRId64 " has %zu repetitions recorded; the analysis "
		         "gives %zu mean lifts", run_id, n, nreps);
		goto end;
	}

	r = stmt(s, ST_ANALYSIS_ADD, &st);
	if (r < 0)
		goto end;
	sqlite3_bind_int64(st, 1, run_id);
	sqlite3_bind_int(st, 2, a->is_default ? 1 : 0);
	bind_text(st, 3, a->filter_kind);
	sqlite3_bind_int(st, 4, (int)a->filter_order);
	sqlite3_bind_double(st, 5, a->atten_db);
	if (is_positive(a->cutoff_mult))
		sqlite3_bind_double(st, 6, a->cutoff_mult);
	if (is_positive(a->cutoff_hz))
		sqlite3_bind_double(st, 7, a->cutoff_hz);
	sqlite3_bind_double(st, 8, a->stopband_hz);
	bind_text(st, 9, a->padding);
	bind_text(st, 10, a->software_version ? a->software_version : WB_VERSION);
	sqlite3_bind_int64(st, 11, a->analysed_at_ns ? a->analysed_at_ns : now_ns());
	sqlite3_bind_double(st, 12, res->mean_lift_n);
	sqlite3_bind_double(st, 13, res->peak_lift_n);
	sqlite3_bind_double(st, 14, res->min_lift_n);
	bind_double(st, 15, res->rep_sd_n);
	bind_double(st, 16, res->ci95_n);
	bind_double(st, 17, res->mean_power_w);
	bind_double(st, 18, res->energy_per_cycle_j);
	bind_double(st, 19, res->lift_per_watt);
	bind_double(st, 20, res->power_loading_g_per_w);
	sqlite3_bind_int64(st, 21, res->cycles);
	sqlite3_bind_int64(st, 22, res->samples_per_cycle);
	sqlite3_bind_int64(st, 23, (int64_t)nreps);
	bind_double(st, 24, res->peak_lift_ci95_n);
	bind_double(st, 25, res->lift_per_watt_ci95);
	bind_double(st, 26, res->power_loading_ci95_g_per_w);
	r = step_done(s, st, "adding an analysis");
	if (r < 0)
		goto end;
	id = sqlite3_last_insert_rowid(s->db);

	r = stmt(s, ST_ANALYSIS_REP_ADD, &st);
	if (r < 0)
		goto end;
	for (size_t i = 0; i < nreps && r == 0; i++) {
		sqlite3_reset(st);
		sqlite3_bind_int64(st, 1, id);
		sqlite3_bind_int64(st, 2, run_id);
		sqlite3_bind_int64(st, 3, reps[i]);
		sqlite3_bind_double(st, 4, rep_mean_lift_n[i]);
		r = step_done(s, st, "adding an analysis's repetition");
	}
end:
	free(reps);
	r = op_end(s, r);
	if (r == 0)
		*ret_analysis_id = id;
	return r;
}

void wb_store_analysis_record_clear(struct wb_store_analysis_record *rec)
{
	if (!rec)
		return;
	free((char *)rec->settings.filter_kind);
	free((char *)rec->settings.padding);
	free((char *)rec->settings.software_version);
	free(rec->rep_mean_lift_n);
	memset(rec, 0, sizeof(*rec));
}

/* The analysis on st's row (ANALYSIS_COLUMNS) with its repetitions. */
static int analysis_from_row(wb_store *s, sqlite3_stmt *st,
                             struct wb_store_analysis_record *ret)
{
	struct wb_store_analysis_record rec = {
		.id = sqlite3_column_int64(st, 0),
		.run_id = sqlite3_column_int64(st, 1),
		.settings = {
			.is_default = sqlite3_column_int(st, 2) != 0,
			.filter_order = (unsigned)sqlite3_column_int(st, 4),
			.atten_db = sqlite3_column_double(st, 5),
			.cutoff_mult = column_double(st, 6),
			.cutoff_hz = column_double(st, 7),
			.stopband_hz = sqlite3_column_double(st, 8),
			.analysed_at_ns = sqlite3_column_int64(st, 11),
		},
		.result = {
			.mean_lift_n = sqlite3_column_double(st, 12),
			.peak_lift_n = sqlite3_column_double(st, 13),
			.min_lift_n = sqlite3_column_double(st, 14),
			.rep_sd_n = column_double(st, 15),
			.ci95_n = column_double(st, 16),
			.mean_power_w = column_double(st, 17),
			.energy_per_cycle_j = column_double(st, 18),
			.lift_per_watt = column_double(st, 19),
			.power_loading_g_per_w = column_double(st, 20),
			.cycles = (unsigned)sqlite3_column_int64(st, 21),
			.samples_per_cycle = (unsigned)sqlite3_column_int64(st, 22),
			.peak_lift_ci95_n = column_double(st, 24),
			.lift_per_watt_ci95 = column_double(st, 25),
			.power_loading_ci95_g_per_w = column_double(st, 26),
		},
	};
	int64_t nreps = sqlite3_column_int64(st, 23);
	sqlite3_stmt *rs;
	size_t n = 0;
	int r, rc;

	/* No cutoff given in one of the two forms reads back as 0, as
	 * analysis.h's wb_filter_settings has it. */
	if (isnan(rec.settings.cutoff_mult))
		rec.settings.cutoff_mult = 0;
	if (isnan(rec.settings.cutoff_hz))
		rec.settings.cutoff_hz = 0;
	if (!column_dup(st, 3, &rec.settings.filter_kind) ||
	    !column_dup(st, 9, &rec.settings.padding) ||
	    !column_dup(st, 10, &rec.settings.software_version))
		goto nomem;
	sqlite3_reset(st);
	if (nreps < 1 || nreps > INT32_MAX) {
		r = fail(s, -EBADMSG, "analysis %" PRId64 ": %" PRId64 " repetitions", rec.id, nreps);
		goto fail;
	}
	rec.rep_mean_lift_n = malloc((size_t)nreps * sizeof(double));
	if (!rec.rep_mean_lift_n)
		goto nomem;
	r = stmt(s, ST_ANALYSIS_REPS, &rs);
	if (r < 0)
		goto fail;
	sqlite3_bind_int64(rs, 1, rec.id);
	while ((rc = sqlite3_step(rs)) == SQLITE_ROW) {
		if (n < (size_t)nreps)
			rec.rep_mean_lift_n[n] = sqlite3_column_double(rs, 0);
		n++;
	}
	sqlite3_reset(rs);
	if (rc != SQLITE_DONE) {
		r = fail_sqlite(s, rc, "analysis %" PRId64 ": repetitions", rec.id);
		goto fail;
	}
	if (n != (size_t)nreps) {
		r = fail(s, -EBADMSG, "analysis %" PRId64 ": %zu repetition results, %" PRId64
		         " expected", rec.id, n, nreps);
		goto fail;
	}
	rec.nreps = n;
	*ret = rec;
	return 0;

nomem:
	r = fail(s, -ENOMEM, "out of memory");
fail:
	wb_store_analysis_record_clear(&rec);
	return r;
}

int wb_store_analysis_get(wb_store *s, int64_t analysis_id,
                          struct wb_store_analysis_record *ret)
{
	sqlite3_stmt *st;
	int r;

	r = stmt(s, ST_ANALYSIS_GET, &st);
	if (r < 0)
		return r;
	sqlite3_bind_int64(st, 1, analysis_id);
	r = step_row(s, st, "analysis");
	if (r == 0)
		r = fail(s, -ENOENT, "no analysis %" PRId64, analysis_id);
	if (r > 0)
		r = analysis_from_row(s, st, ret);
	sqlite3_reset(st);
	return r;
}

int wb_store_analysis_newest(wb_store *s, int64_t run_id, bool default_only,
                             struct wb_store_analysis_record *ret)
{
	sqlite3_stmt *st;
	int r;

	r = stmt(s, ST_ANALYSIS_NEWEST, &st);
	if (r < 0)
		return r;
	sqlite3_bind_int64(st, 1, run_id);
	sqlite3_bind_int(st, 2, default_only ? 1 : 0);
	r = step_row(s, st, "analysis");
	if (r > 0) {
		r = analysis_from_row(s, st, ret);
		sqlite3_reset(st);
		return r;
	}
	sqlite3_reset(st);
	if (r < 0)
		return r;
	r = run_exists(s, run_id);
	if (r < 0)
		return r;
	return fail(s, -ENOENT, "run %" PRId64 " has no %sanalysis", run_id,
	            default_only ? "default " : "");
}

/* ---- comparisons -------------------------------------------------------- */

const char *wb_store_metric_name(enum wb_store_metric metric)
{
	return (unsigned)metric < WB_STORE_METRIC_MAX ? metric_names[metric] : NULL;
}

int wb_store_metric_from_name(const char *name, enum wb_store_metric *ret_metric)
{
	for (unsigned i = 0; name && i < WB_STORE_METRIC_MAX; i++)
		if (strcmp(name, metric_names[i]) == 0) {
			*ret_metric = (enum wb_store_metric)i;
			return 0;
		}
	return -EINVAL;
}

/* The qualifying runs' distinct frequencies, those within the tolerance of
 * a column's first merged into it. */
static int compare_columns(wb_store *s, const struct wb_store_run_filter *filter,
                           double **ret_freqs, size_t *ret_n)
{
	double *freqs = NULL;
	size_t n = 0, cap = 0;
	sqlite3_stmt *st;
	int r, rc;

	r = stmt(s, ST_COMPARE_FREQS, &st);
	if (r < 0)
		return r;
	bind_filter(st, filter);
	while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
		double f = sqlite3_column_double(st, 0);
		if (n > 0 && f - freqs[n - 1] <= freqs[n - 1] * WB_STORE_REL_TOL)
			continue;
		if (n == cap) {
			double *p;
			cap = cap ? 2 * cap : 32;
			p = realloc(freqs, cap * sizeof(*freqs));
			if (!p) {
				r = fail(s, -ENOMEM, "out of memory");
				goto fail;
			}
			freqs = p;
		}
		freqs[n++] = f;
	}
	if (rc != SQLITE_DONE) {
		r = fail_sqlite(s, rc, "compare: frequencies");
		goto fail;
	}
	sqlite3_reset(st);
	*ret_freqs = freqs;
	*ret_n = n;
	return 0;

fail:
	sqlite3_reset(st);
	free(freqs);
	return r;
}

static void cells_reset(struct wb_store_compare_cell *cells, size_t n)
{
	for (size_t i = 0; i < n; i++) {
		free((char *)cells[i].layout);
		cells[i] = (struct wb_store_compare_cell){
			.value = (double)NAN, .ci95 = (double)NAN, .run_freq_hz = (double)NAN,
			.inner_mm = (double)NAN, .outer_mm = (double)NAN,
		};
	}
}

int wb_store_compare(wb_store *s, enum wb_store_group by, enum wb_store_metric metric,
                     const struct wb_store_run_filter *filter, const double *freqs_hz,
                     size_t nfreqs, wb_store_compare_fn fn, void *userdata)
{
	struct wb_store_compare_cell *cells = NULL;
	struct wb_store_compare_row row = { 0 };
	double *cols = NULL;
	char *json = NULL, *p;
	char *group_layout = NULL;
	double group_inner = (double)NAN, group_outer = (double)NAN;
	bool have_group = false, read_tx = false;
	sqlite3_stmt *st = NULL;
	size_t ncols = 0;
	int r, rc;

	if (by != WB_STORE_BY_LAYOUT && by != WB_STORE_BY_VEINS)
		return fail(s, -EINVAL, "compare: unknown grouping %d", (int)by);
	if ((unsigned)metric >= WB_STORE_METRIC_MAX)
		return fail(s, -EINVAL, "compare: unknown metric %d", (int)metric);
	if (!fn || (nfreqs > 0 && !freqs_hz))
		return fail(s, -EINVAL, "compare: no callback or no frequencies");
	for (size_t i = 0; i < nfreqs; i++)
		if (!is_positive(freqs_hz[i]))
			return fail(s, -EINVAL, "compare: frequency %g Hz: expected a finite value "
			            "above 0", freqs_hz[i]);

	/* The columns and the cells from one snapshot. */
	if (!s->in_tx && sqlite3_get_autocommit(s->db)) {
		rc = sqlite3_exec(s->db, "BEGIN", NULL, NULL, NULL);
		if (rc != SQLITE_OK)
			return fail_sqlite(s, rc, "compare");
		read_tx = true;
	}
	if (nfreqs > 0) {
		ncols = nfreqs;
		cols = malloc(ncols * sizeof(*cols));
		if (!cols)
			goto nomem;
		memcpy(cols, freqs_hz, ncols * sizeof(*cols));
	} else {
		r = compare_columns(s, filter, &cols, &ncols);
		if (r < 0)
			goto end;
		if (ncols == 0) {
			r = 0;
			goto end;
		}
	}

	json = malloc(ncols * 26 + 3);
	cells = calloc(ncols, sizeof(*cells));
	if (!json || !cells)
		goto nomem;
	p = json;
	*p++ = '[';
	for (size_t i = 0; i < ncols; i++)
		p += sprintf(p, "%s%.17g", i ? "," : "", cols[i]);
	*p++ = ']';
	*p = '\0';
	cells_reset(cells, ncols);
	row.ncols = ncols;
	row.freqs_hz = cols;
	row.cells = cells;

	r = stmt(s, by == WB_STORE_BY_LAYOUT ? ST_COMPARE_LAYOUT : ST_COMPARE_VEINS, &st);
	if (r < 0)
		goto end;
	bind_text(st, 1, json);
	bind_filter(st, filter);
	for (;;) {
		const char *layout;
		double inner, outer;
		int64_t pos;
		bool same;

		rc = sqlite3_step(st);
		if (rc != SQLITE_ROW && rc != SQLITE_DONE) {
			r = fail_sqlite(s, rc, "compare");
			goto end;
		}
		layout = rc == SQLITE_ROW ? column_text(st, 1) : NULL;
		inner = rc == SQLITE_ROW ? sqlite3_column_double(st, 2) : (double)NAN;
		outer = rc == SQLITE_ROW ? sqlite3_column_double(st, 3) : (double)NAN;
		if (rc == SQLITE_ROW && !layout)
			goto nomem;
		same = rc == SQLITE_ROW && have_group &&
		       (by == WB_STORE_BY_LAYOUT ? strcmp(layout, group_layout) == 0
		                                 : inner == group_inner && outer == group_outer);
		if (have_group && !same) {
			row.layout = by == WB_STORE_BY_LAYOUT ? group_layout : NULL;
			row.inner_mm = by == WB_STORE_BY_VEINS ? group_inner : (double)NAN;
			row.outer_mm = by == WB_STORE_BY_VEINS ? group_outer : (double)NAN;
			r = fn(&row, userdata);
			cells_reset(cells, ncols);
			free(group_layout);
			group_layout = NULL;
			have_group = false;
			if (r < 0)
				goto end;
		}
		if (rc == SQLITE_DONE)
			break;
		if (!have_group) {
			group_layout = strdup(layout);
			if (!group_layout)
				goto nomem;
			group_inner = inner;
			group_outer = outer;
			have_group = true;
		}
		pos = sqlite3_column_int64(st, 0);
		if (pos < 0 || (uint64_t)pos >= ncols) {
			r = fail(s, -EIO, "compare: column %" PRId64 " out of range", pos);
			goto end;
		}
		struct wb_store_compare_cell *c = &cells[pos];
		free((char *)c->layout);
		c->layout = strdup(layout);
		if (!c->layout)
			goto nomem;
		c->inner_mm = inner;
		c->outer_mm = outer;
		c->run_id = sqlite3_column_int64(st, 4);
		c->run_freq_hz = sqlite3_column_double(st, 5);
		c->analysis_id = sqlite3_column_int64(st, 6);
		c->n_runs = (unsigned)sqlite3_column_int64(st, 12);
		switch (metric) {
		case WB_STORE_METRIC_MEAN_LIFT_N:
			c->value = column_double(st, 7);
			c->ci95 = column_double(st, 8);
			break;
		case WB_STORE_METRIC_PEAK_LIFT_N:
			c->value = column_double(st, 9);
			c->ci95 = column_double(st, 13);
			break;
		case WB_STORE_METRIC_LIFT_PER_WATT:
			c->value = column_double(st, 10);
			c->ci95 = column_double(st, 14);
			break;
		case WB_STORE_METRIC_POWER_LOADING_G_PER_W:
		default:
			c->value = column_double(st, 11);
			c->ci95 = column_double(st, 15);
			break;
		}
	}
	r = 0;
	goto end;

nomem:
	r = fail(s, -ENOMEM, "out of memory");
end:
	if (st)
		sqlite3_reset(st);
	if (read_tx)
		sqlite3_exec(s->db, "COMMIT", NULL, NULL, NULL);
	if (cells)
		cells_reset(cells, ncols);
	free(cells);
	free(group_layout);
	free(json);
	free(cols);
	return r;
}
