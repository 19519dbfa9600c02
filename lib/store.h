/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * The results database: one SQLite file (WAL mode, foreign keys on, a busy
 * timeout), its migrations (schemas/NNN-*.sql, built into the library,
 * applied in order and recorded in PRAGMA user_version), and the folder of
 * trace files that belongs to it. schemas/README.md says what each table
 * holds.
 *
 * The trace folder sits beside the database file: the database's path
 * with its extension replaced by ".traces" (/var/lib/wingbench/
 * wingbench.db -> /var/lib/wingbench/wingbench.traces), so a lab copies or
 * backs up the two as one, and two databases in one folder never share
 * one. Trace files are named by wb_store_rep_trace_path(), never by the
 * user: "run-000042/rep-03.wbt". The database records those names
 * relative to the folder, so the pair can move anywhere.
 *
 * Writes: every call that writes is one transaction of its own, or a part
 * of the caller's (wb_store_begin() ... wb_store_commit()), and is then
 * atomic inside it (a savepoint): a call that fails leaves nothing behind.
 * Transactions begin IMMEDIATE, taking the write lock at once, so two
 * writers (the daemon and an import) queue for up to
 * WB_STORE_BUSY_TIMEOUT_MS instead of failing or deadlocking; -EBUSY means
 * that time passed.
 *
 * Conventions: 0 or a negative errno; results through ret_ parameters,
 * untouched on failure, then the error (lib/basic/error.h) last: *ret_err
 * (which may be NULL) says why a call failed, with SQLite's text where
 * SQLite failed; a row that does not exist is ENOENT, bad input. Ids are
 * > 0. NaN stands for unknown or undefined (stored as NULL) where a field
 * says so.
 * Frequencies, amplitudes and k given as filters match within
 * WB_STORE_REL_TOL (|x - X| <= 1e-6 X); lengths match exactly.
 *
 * A wb_store is one connection: use it from one thread at a time. Two
 * threads or processes each open their own.
 */

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "error.h"
#include "linkage.h"
#include "result.h"
#include "sha256.h"

struct wb_filter_override; /* lib/params.h */

typedef struct wb_store wb_store;

/* wb_store_open() flags. */
enum {
	WB_STORE_CREATE = 1u << 0,   /* create the file when it is missing */
	WB_STORE_READONLY = 1u << 1, /* never write (nor migrate, nor mkdir) */
};

#define WB_STORE_BUSY_TIMEOUT_MS 5000
#define WB_STORE_REL_TOL 1e-6
/* PRAGMA application_id of a wingbench database: "WBNC". */
#define WB_STORE_APPLICATION_ID 0x57424e43

/* The schema version this build writes: the number of its migrations. */
unsigned wb_store_schema_version(void);

/*
 * Opens the database file at path (not ":memory:"; a relative path is
 * made absolute against the current folder), creating it with
 * WB_STORE_CREATE. Sets WAL mode, foreign keys and the busy timeout, and
 * brings an older database up to date, all pending migrations in one
 * transaction (another process opening it at the same time waits and
 * finds it done). Creates the trace folder unless WB_STORE_READONLY.
 *
 * Returns NULL with errno set and *ret_err filled, naming the file:
 *   ENOENT   missing (without WB_STORE_CREATE, or read-only)
 *   EBADMSG  not an SQLite database, corrupt, or another program's
 *   EPROTONOSUPPORT  newer than this build: "wingbench.db: database
 *            version 3 is newer than this wingbench (2): upgrade wingbench"
 *   EROFS    older than this build but opened read-only
 *   EBUSY    another process held the lock longer than the busy timeout
 *   EINVAL, EACCES, ENOMEM, EIO ...
 */
wb_store *wb_store_open(const char *path, unsigned flags, wb_error *ret_err);

/* Closes the connection. Accepts NULL; returns NULL. An open transaction
 * is rolled back. */
wb_store *wb_store_close(wb_store *s);

/* How long a call waits for another writer's lock before -EBUSY (ms; 0:
 * not at all); WB_STORE_BUSY_TIMEOUT_MS from wb_store_open(). A caller on
 * an event loop keeps it short and tries again later (wingbenchd). */
void wb_store_set_busy_timeout(wb_store *s, unsigned timeout_ms);

/* The database file's absolute path, and its trace folder's (no trailing
 * slash). Owned by s. */
const char *wb_store_path(const wb_store *s);
const char *wb_store_trace_dir(const wb_store *s);

/*
 * Where repetition rep (>= 1) of run run_id (> 0) is to be written:
 * "run-000042/rep-03.wbt", relative to the trace folder, in *ret_relative,
 * and the whole path in *ret_absolute (each malloc'd for the caller; either
 * may be NULL). Creates the run's folder; the run needs not exist yet.
 * -EINVAL, -EROFS (read-only store), or mkdir's error.
 */
int wb_store_rep_trace_path(wb_store *s, int64_t run_id, unsigned rep, char **ret_relative,
                            char **ret_absolute, wb_error *ret_err);

/* ---- staging and recovery ------------------------------------------- */

/*
 * A run's trace files written where an unfinished run cannot block a
 * later one, for a writer that records a run whole (an import): a staging
 * folder of its own under the trace folder, locked while it lives. Inside
 * the write transaction that adds the run's rows, wb_store_staging_commit()
 * renames it to the run's folder, just before wb_store_commit(); after a
 * successful commit, wb_store_staging_done(). wb_store_staging_free()
 * removes the folder unless done: a failure leaves nothing, the file that
 * failed half-way included. After a crash at any point, either the rows
 * and their files are there, or neither (wb_store_recover() takes away
 * what is left).
 */
typedef struct wb_store_staging wb_store_staging;

/* A new staging folder, named after prefix ("import"), made inside the
 * write transaction (wb_store_begin()): another process's recovery, which
 * takes the write lock, never meets the folder before its lock is held.
 * NULL with errno set and *ret_err filled (-EROFS read-only, -EINVAL
 * outside a transaction, mkdir's error). */
wb_store_staging *wb_store_staging_new(wb_store *s, const char *prefix, wb_error *ret_err);

/* Where repetition rep of run run_id is written now (*ret_absolute, in the
 * staging folder) and the path its row records (*ret_relative, as
 * wb_store_rep_trace_path() gives it). Both malloc'd. */
int wb_store_staging_path(wb_store_staging *st, int64_t run_id, unsigned rep, char **ret_relative,
                          char **ret_absolute, wb_error *ret_err);

/* Inside the transaction: syncs the folder and renames it to run run_id's
 * (a crashed writer's folder of that name quarantined first). */
int wb_store_staging_commit(wb_store_staging *st, int64_t run_id, wb_error *ret_err);
void wb_store_staging_done(wb_store_staging *st);
wb_store_staging *wb_store_staging_free(wb_store_staging *st);

/* What wb_store_recover() did. */
struct wb_store_recovery {
	unsigned removed;     /* staging folders of writers that died */
	unsigned quarantined; /* run folders no row names, moved to .quarantine */
	char last[512];       /* where the last of those went */
};

/*
 * Takes away the leftovers of writers that died, under the write lock (so
 * that no live writer's folder is taken): staging folders whose lock is
 * free are removed (they hold copies of what an import read), run folders
 * that no run row names are moved to <traces>/.quarantine/ (raw traces
 * are never deleted on a guess). Fills *ret (may be NULL) for the caller
 * to log. 0 or a negative errno; -EBUSY when another writer holds the lock
 * past the busy timeout.
 */
int wb_store_recover(wb_store *s, struct wb_store_recovery *ret, wb_error *ret_err);

/*
 * Moves repetition rep (>= 1) of run run_id's file, which no row names
 * and which is not a trace (a writer died as it created it, before its
 * header), to <traces>/.quarantine/ ("run-000042-rep-03.wbt.<time>"):
 * never deleted on a guess. Counts it in *ret (may be NULL), naming where
 * it went. -EINVAL, -EROFS (read-only store), or rename's error.
 */
int wb_store_rep_quarantine(wb_store *s, int64_t run_id, unsigned rep,
                            struct wb_store_recovery *ret, wb_error *ret_err);

/* ---- transactions --------------------------------------------------- */

/*
 * BEGIN IMMEDIATE: waits up to the busy timeout for the write lock.
 * Transactions do not nest: -EALREADY inside one; -EROFS read-only;
 * -EBUSY when the lock was not had in time.
 */
int wb_store_begin(wb_store *s, wb_error *ret_err);

/* Commits the transaction wb_store_begin() opened: 0, -EINVAL without one,
 * or SQLite's error, the transaction then rolled back. */
int wb_store_commit(wb_store *s, wb_error *ret_err);

/* Rolls it back (also one that SQLite already rolled back after an
 * error): 0, or -EINVAL without one. */
int wb_store_rollback(wb_store *s, wb_error *ret_err);

/* ---- wings ------------------------------------------------------------ */

/*
 * Parses a vein layout name "Wing<alpha><beta>" (the paper's section 3.2):
 * "Wing" then exactly four digits, two per angle, each angle 1..89 degrees
 * (a vein between the leading edge, 0, and its normal, 90: Wing8235 is
 * alpha 82, beta 35; Wing0535 is alpha 5), or "Wing00", the paper's name
 * for the layout with both veins along the leading edge (0, 0). Nothing
 * else: "wing8235", "Wing82", "Wing823", "Wing9935", "Wing8200",
 * "Wing0000", " Wing8235" are refused with -EINVAL. ret_alpha_deg and
 * ret_beta_deg may be NULL (a check only).
 */
int wb_store_layout_parse(const char *name, unsigned *ret_alpha_deg, unsigned *ret_beta_deg);

/*
 * The id of the wing of this layout (checked by wb_store_layout_parse()),
 * inner and outer vein diameters (finite, > 0, mm) and mass (finite,
 * > 0, g, or NaN: not weighed), added when it is new. An unknown mass is a
 * wing of its own: the same veins at 1.55 g and at NaN are two rows.
 */
int wb_store_wing_get_or_add(wb_store *s, const char *layout, double inner_mm, double outer_mm,
                             double mass_g, int64_t *ret_wing_id, wb_error *ret_err);

/* ---- mechanisms, calibrations, rigs ----------------------------------- */

/*
 * The id of the four-bar mechanism with these rod lengths (exactly),
 * added when new with the k, swing and gamma_min wb_linkage_analyse()
 * derives (so they can never disagree with the lengths). -EINVAL or
 * -EDOM as wb_linkage_analyse() (not a crank-rocker).
 */
int wb_store_mechanism_get_or_add(wb_store *s, const struct wb_linkage *rods,
                                  int64_t *ret_mechanism_id, wb_error *ret_err);

/* A mechanism as stored. */
struct wb_store_mechanism {
	struct wb_linkage rods;
	double k;
	double swing_deg;
	double gamma_min_deg;
};

/* -ENOENT when there is no such mechanism. */
int wb_store_mechanism_get(wb_store *s, int64_t mechanism_id, struct wb_store_mechanism *ret,
                           wb_error *ret_err);

/* An ATI calibration file. The strings are NUL-terminated. */
struct wb_store_calibration {
	const char *contents;     /* the file, whole: its SHA-256 is the key */
	const char *serial;       /* "FT90017" */
	const char *force_units;  /* as the file spells them: "N", "lbf" */
	const char *torque_units; /* "N-mm", "lbf-in" */
	/* Working matrix, N (rows Fx Fy Fz) and N*mm (Tx Ty Tz) per volt of
	 * SG0..SG5, without the rig's tool transform; finite. */
	double matrix[6][6];
	/* Filled by wb_store_calibration_get(). */
	char sha256_hex[WB_SHA256_HEX_SIZE];
};

/* The id of the calibration whose contents have this SHA-256, added when
 * new (serial and units non-empty). cal->sha256_hex is ignored. */
int wb_store_calibration_get_or_add(wb_store *s, const struct wb_store_calibration *cal,
                                    int64_t *ret_calibration_id, wb_error *ret_err);

/* The stored calibration; its strings are malloc'd, freed by
 * wb_store_calibration_clear(). -ENOENT when there is none. */
int wb_store_calibration_get(wb_store *s, int64_t calibration_id, struct wb_store_calibration *ret,
                             wb_error *ret_err);
void wb_store_calibration_clear(struct wb_store_calibration *cal);

/* The id of the rig configuration with these contents (the whole INI
 * file, NUL-terminated; its SHA-256 is the key), added when new. */
int wb_store_rig_get_or_add(wb_store *s, const char *contents, int64_t *ret_rig_id,
                            wb_error *ret_err);

/* The rig's contents (malloc'd, the caller frees them) and, when
 * ret_sha256_hex is not NULL, their SHA-256. -ENOENT when none. */
int wb_store_rig_get(wb_store *s, int64_t rig_id, char **ret_contents,
                     char ret_sha256_hex[WB_SHA256_HEX_SIZE], wb_error *ret_err);

/* ---- runs ------------------------------------------------------------- */

enum wb_store_run_state {
	WB_STORE_RUN_QUEUED,
	WB_STORE_RUN_RUNNING,
	WB_STORE_RUN_DONE,
	WB_STORE_RUN_ABORTED,
	WB_STORE_RUN_FAILED,
	WB_STORE_RUN_STATE_MAX,
};

/* "queued", "running", "done", "aborted", "failed"; NULL out of range. */
const char *wb_store_run_state_name(enum wb_store_run_state state);

/* Where a run's frames came from. A simulated run is never a measurement:
 * comparisons leave it out unless asked (no_sim). */
enum wb_store_source {
	WB_STORE_SOURCE_IMPORT, /* files imported (wingbench import) */
	WB_STORE_SOURCE_COMEDI, /* the DAQ card */
	WB_STORE_SOURCE_SIM,    /* the simulated rig */
	WB_STORE_SOURCE_REPLAY, /* a stored trace replayed by the daemon */
	WB_STORE_SOURCE_MAX,
};

/* "import", "comedi", "sim", "replay"; NULL out of range. */
const char *wb_store_source_name(enum wb_store_source source);

/* The source of that name; -EINVAL for any other string. */
int wb_store_source_from_name(const char *name, enum wb_store_source *ret_source);

/* The state of that name; -EINVAL for any other string. */
int wb_store_run_state_from_name(const char *name, enum wb_store_run_state *ret_state);

/*
 * A run. wb_store_run_add() reads the fields marked "in"; the others are
 * filled when a run is read back.
 */
struct wb_store_run {
	int64_t id;
	int64_t wing_id;           /* in */
	int64_t mechanism_id;      /* in: 0 = not recorded */
	int64_t calibration_id;    /* in */
	int64_t rig_id;            /* in */
	double freq_hz;            /* in: nominal flapping frequency, > 0 */
	double amplitude_deg;      /* in: nominal flapping amplitude, 0 < x < 180 */
	double k;                  /* in: nominal quick-return ratio, >= 1 */
	unsigned reps_planned;     /* in: >= 1 */
	double tare_s;             /* in: > 0, or NaN: unknown */
	double settle_s;           /* in: >= 0, or NaN */
	double measure_s;          /* in: > 0, or NaN */
	const char *operator_name; /* in: NULL = unknown */
	/* in: any state (the daemon queues, an import adds a done run);
	 * aborted and failed need a reason. */
	enum wb_store_run_state state;
	const char *state_reason;    /* in: NULL, or why */
	int64_t queued_at_ns;        /* in: 0 = now */
	int64_t started_at_ns;       /* in: 0 = not (yet) known */
	int64_t ended_at_ns;         /* in: 0 = not (yet) known */
	enum wb_store_source source; /* in: 0 = import */
	/* Read back only: */
	unsigned reps_recorded; /* repetitions in the database */
	const char *layout;     /* the wing's */
	double inner_mm;
	double outer_mm;
	double mass_g; /* NaN: not weighed */
};

/*
 * Adds a run and gives its id. The wing, mechanism, calibration and rig
 * must exist (-ENOENT, saying which); values out of range are -EINVAL.
 */
int wb_store_run_add(wb_store *s, const struct wb_store_run *run, int64_t *ret_run_id,
                     wb_error *ret_err);

/*
 * Moves run run_id to state, recording why (NULL allowed except for
 * aborted and failed) and the time: running sets started_at_ns, done,
 * aborted and failed set ended_at_ns. Allowed: queued -> running,
 * aborted, failed; running -> done, aborted, failed. Anything else is
 * -EPERM (a finished run stays finished); -ENOENT without such a run.
 */
int wb_store_run_set_state(wb_store *s, int64_t run_id, enum wb_store_run_state state,
                           const char *why, wb_error *ret_err);

/* The run with its wing's description. Its strings are malloc'd, freed by
 * wb_store_run_clear(). -ENOENT when there is none. */
int wb_store_run_get(wb_store *s, int64_t run_id, struct wb_store_run *ret, wb_error *ret_err);
void wb_store_run_clear(struct wb_store_run *run);

/*
 * Which runs wb_store_runs_list() and wb_store_compare() consider. Zero
 * (or NULL) fields match anything, so { 0 } matches every run.
 */
struct wb_store_run_filter {
	const char *layout;   /* "Wing8235" */
	double inner_mm;      /* exactly */
	double outer_mm;      /* exactly */
	double freq_hz;       /* within WB_STORE_REL_TOL; ignored by compare */
	double amplitude_deg; /* within WB_STORE_REL_TOL */
	double k;             /* within WB_STORE_REL_TOL */
	unsigned states;      /* bit (1u << state) per state wanted; 0: all;
	                         * ignored by compare (done runs only) */
	bool no_sim;          /* leave out the simulated rig's runs */
};

/*
 * Called once per run in id order; the run and its strings are valid
 * during the call only. A negative return stops the listing and is
 * returned by it. The callback must not call functions on the same store
 * (the listing's statement is still running): collect, then act.
 */
typedef int (*wb_store_run_fn)(const struct wb_store_run *run, void *userdata);

/* Lists the runs that filter (NULL: all) lets through. */
int wb_store_runs_list(wb_store *s, const struct wb_store_run_filter *filter, wb_store_run_fn fn,
                       void *userdata, wb_error *ret_err);

/* ---- repetitions ------------------------------------------------------ */

/* One repetition as recorded. */
struct wb_store_rep {
	unsigned rep; /* 1..reps_planned */
	/* Relative to the trace folder, as wb_store_rep_trace_path() gives
	 * it: not empty, not absolute, no "." or ".." component. */
	const char *trace_path;
	char sha256_hex[WB_SHA256_HEX_SIZE]; /* of the trace file, lowercase */
	uint64_t samples;                    /* frames in the trace */
	double measured_freq_hz;             /* > 0, or NaN: no whole cycle */
	double bias_v[6];                    /* tare means of SG0..SG5; NaN: unknown */
	uint64_t saturated_samples;
	uint64_t overruns;
	const char *source_name; /* NULL, or the file an import read */
	int64_t recorded_at_ns;  /* 0 = now */
};

/*
 * Records repetition rep->rep of run run_id. -ENOENT without the run (the
 * foreign key), -EEXIST when that index or that trace path is already
 * recorded, -EINVAL for a bad field.
 */
int wb_store_rep_add(wb_store *s, int64_t run_id, const struct wb_store_rep *rep,
                     wb_error *ret_err);

/* The repetitions of run run_id in index order: *ret_reps (malloc'd,
 * freed by wb_store_reps_free()) and their number (0 and NULL for a run
 * without any). -ENOENT without the run. */
int wb_store_reps_get(wb_store *s, int64_t run_id, struct wb_store_rep **ret_reps, size_t *ret_n,
                      wb_error *ret_err);
struct wb_store_rep *wb_store_reps_free(struct wb_store_rep *reps, size_t n);

/* ---- analyses --------------------------------------------------------- */

/* How an analysis was made. */
struct wb_store_analysis {
	/* Made with the run's default filter settings: the views and compare
	 * use the newest such analysis. */
	bool is_default;
	const char *filter_kind; /* "cheby2-zero-phase-cyclic" */
	/* The filter as asked: order 1..64, attenuation > 0, and exactly one
	 * of cutoff_mult (a multiple of freq_hz) and cutoff_hz above 0, the
	 * other 0. The edge as used is the result's stopband_hz. */
	struct wb_filter_settings filter;
	const char *padding;          /* "cyclic" */
	const char *software_version; /* NULL: this build's */
	int64_t analysed_at_ns;       /* 0 = now */
};

/*
 * Adds an analysis of run run_id, never replacing one: its settings and
 * its results (lib/result.h): the metrics, finite where they must be
 * (mean, peak and minimum lift) and finite or NaN (stored as NULL)
 * elsewhere, stopband_hz > 0, cycles and samples_per_cycle >= 1, and
 * res->rep_mean_lift_n[i], the mean lift of the run's i-th repetition in
 * index order (res->reps finite values, as many as the run has
 * repetitions recorded). The arrays of the ensemble are not kept. Gives
 * the new analysis's id. -ENOENT without the run, -EINVAL for bad
 * settings, results or repetition count.
 */
int wb_store_analysis_add(wb_store *s, int64_t run_id, const struct wb_store_analysis *a,
                          const struct wb_result *res, int64_t *ret_analysis_id, wb_error *ret_err);

/* An analysis as stored. */
struct wb_store_analysis_record {
	int64_t id;
	int64_t run_id;
	struct wb_store_analysis settings; /* strings malloc'd */
	/* Its results; result.rep_mean_lift_n (result.reps values, in
	 * repetition index order) is owned by the record, result.rep and the
	 * ensemble arrays are NULL, result.freq_hz is the run's. */
	struct wb_result result;
};

/* The analysis with this id. Free with wb_store_analysis_record_clear().
 * -ENOENT when there is none. */
int wb_store_analysis_get(wb_store *s, int64_t analysis_id, struct wb_store_analysis_record *ret,
                          wb_error *ret_err);

/* The newest analysis of run run_id (the highest id), or with default_only
 * the newest made with the run's default settings. -ENOENT when none. */
int wb_store_analysis_newest(wb_store *s, int64_t run_id, bool default_only,
                             struct wb_store_analysis_record *ret, wb_error *ret_err);

void wb_store_analysis_record_clear(struct wb_store_analysis_record *rec);

/* Every analysis of run run_id, oldest first: *ret (malloc'd, freed by
 * wb_store_analyses_free()) and their number (0 and NULL for none).
 * -ENOENT without the run. */
int wb_store_analyses_get(wb_store *s, int64_t run_id, struct wb_store_analysis_record **ret,
                          size_t *ret_n, wb_error *ret_err);
struct wb_store_analysis_record *wb_store_analyses_free(struct wb_store_analysis_record *recs,
                                                        size_t n);

/* ---- comparisons ------------------------------------------------------ */

enum wb_store_group {
	WB_STORE_BY_LAYOUT, /* layouts compared, within each vein pair */
	WB_STORE_BY_VEINS,  /* (inner, outer) vein pairs compared, within each layout */
};

enum wb_store_metric {
	WB_STORE_METRIC_MEAN_LIFT_N,
	WB_STORE_METRIC_PEAK_LIFT_N,
	WB_STORE_METRIC_LIFT_PER_WATT,
	WB_STORE_METRIC_POWER_LOADING_G_PER_W,
	WB_STORE_METRIC_MAX,
};

/* The result field's name, "mean_lift_n" ...; NULL out of range. */
const char *wb_store_metric_name(enum wb_store_metric metric);

/* The metric of that name; -EINVAL for any other string. */
int wb_store_metric_from_name(const char *name, enum wb_store_metric *ret_metric);

/* One cell: the row's wing at one column frequency. */
struct wb_store_compare_cell {
	/* The newest done run of the wing at that frequency that has a
	 * default analysis, and the analysis used; 0 when the wing has none
	 * there (the other fields are then NaN or 0). */
	int64_t run_id;
	int64_t analysis_id;
	double value; /* the metric */
	/* The 95 % confidence interval half-width of the metric; NaN with
	 * one repetition. */
	double ci95;
	double run_freq_hz; /* the run's nominal frequency */
	/* How many runs qualified for the cell; only the newest is shown. */
	unsigned n_runs;
};

/* One row: one wing, a layout with one vein pair (whatever its mass), and
 * a cell per column. Valid during the call only; as with
 * wb_store_runs_list(), the callback must not call the store. */
struct wb_store_compare_row {
	const char *layout;
	double inner_mm;
	double outer_mm;
	size_t ncols;
	const double *freqs_hz;                    /* the columns' frequencies */
	const struct wb_store_compare_cell *cells; /* ncols */
};

typedef int (*wb_store_compare_fn)(const struct wb_store_compare_row *row, void *userdata);

/*
 * The comparison of the paper's Figs. 13 and 14, which never mixes the
 * factor it does not compare: one row per wing (layout and vein pair)
 * that has at least one cell, one column per frequency. By layout, the
 * rows come vein pair by vein pair (inner, then outer diameter), each
 * pair's layouts by name: a table per vein pair, the layouts compared
 * within it; by veins, layout by layout, its vein pairs in order.
 * wb_store_compare_same_table() tells where a table ends. Each cell is
 * the metric of the NEWEST done run (highest id) of that wing at that
 * frequency among those the filter (NULL: all) lets through; older runs
 * are not averaged in, only counted (n_runs). The analysis: with fo NULL
 * the run's default one; with fo, the run's newest analysis with its
 * default settings with fo's laid over them, and when some cell's run has
 * none, nothing is handed out and it fails with -ENOENT (bad input),
 * naming those runs. Columns are freqs_hz[0..nfreqs) in that order
 * (finite, > 0, matched within WB_STORE_REL_TOL), or with nfreqs 0 the
 * nominal frequencies of the qualifying runs, ascending, those within the
 * tolerance of each other merged. fn's negative return stops and is
 * returned. -EINVAL for a bad group, metric, frequency or fo.
 */
int wb_store_compare(wb_store *s, enum wb_store_group by, enum wb_store_metric metric,
                     const struct wb_store_run_filter *filter, const double *freqs_hz,
                     size_t nfreqs, const struct wb_filter_override *fo, wb_store_compare_fn fn,
                     void *userdata, wb_error *ret_err);

/* Whether rows a and b of a comparison by `by` belong to one table: the
 * same vein pair (by layout) or the same layout (by veins). */
bool wb_store_compare_same_table(enum wb_store_group by, const struct wb_store_compare_row *a,
                                 const struct wb_store_compare_row *b);

/* ---- for the tests ---------------------------------------------------- */

/* A migration: its file name ("001-initial.sql") and its SQL, the
 * concatenation of lines[] up to a NULL. */
struct wb_store_migration {
	const char *name;
	const char *const *lines;
};

/* The migrations built into this library (wb_store_schema_version() of
 * them), in order. */
const struct wb_store_migration *wb_store_builtin_migrations(size_t *ret_n);

/* wb_store_open() with another list of migrations: migration i brings a
 * database to version i + 1. The tests use it to make databases of older
 * versions and to migrate them. */
wb_store *wb_store_open_with(const char *path, unsigned flags,
                             const struct wb_store_migration *migrations, size_t n,
                             wb_error *ret_err);
