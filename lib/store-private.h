/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * Inside the results database (store.h), shared by lib/store*.c and by
 * nothing else: the connection, the statements (their SQL is all in
 * store-sql.c), and the helpers that bind, step and read them.
 *
 * Errors: the helpers fill s->error, the scratch error of the call under
 * way, and return the negative errno; each public function ends in
 * `return store_done(s, r, ret_err)`, which hands the error out and
 * clears it for the next call.
 */

#include <sqlite3.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "error.h"
#include "store.h"

/* ---- statements --------------------------------------------------------- */

enum stmt_id {
	/* Transactions. */
	ST_BEGIN,
	ST_READ_BEGIN,
	ST_COMMIT,
	ST_ROLLBACK,
	ST_SAVEPOINT,
	ST_RELEASE,
	ST_ROLLBACK_TO,
	/* Opening and migrating. Those that give a row are prepared once
	 * (sqlite3_prepare_v2) and finalized, not cached; the SET ones are a
	 * prefix that the number is appended to (a PRAGMA takes no parameter). */
	ST_WAL,
	ST_SYNCHRONOUS,
	ST_FOREIGN_KEYS_OFF,
	ST_FOREIGN_KEYS_ON,
	ST_FOREIGN_KEYS_GET,
	ST_FOREIGN_KEY_CHECK,
	ST_SET_USER_VERSION,
	ST_SET_APPLICATION_ID,
	ST_IDENTITY,
	/* The catalogue. */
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
	/* Runs and repetitions. */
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
	/* Analyses and compare. */
	ST_ANALYSIS_ADD,
	ST_ANALYSIS_REP_ADD,
	ST_ANALYSIS_GET,
	ST_ANALYSIS_NEWEST,
	ST_ANALYSES_OF_RUN,
	ST_ANALYSIS_REPS,
	ST_COMPARE_FREQS,
	ST_COMPARE_LAYOUT,
	ST_COMPARE_VEINS,
	ST_MAX,
};

/* Every SQL text, by id (store-sql.c). */
extern const char *const wb_store_sql[ST_MAX];

struct wb_store {
	sqlite3 *db;
	sqlite3_stmt *stmt[ST_MAX]; /* prepared when first used */
	char *path;
	char *trace_dir;
	bool readonly;
	bool in_tx;     /* inside wb_store_begin() */
	wb_error error; /* the call's, until store_done() */
};

/* ---- errors --------------------------------------------------------------- */

/* SQLite's primary and extended result codes as negative errnos. */
int store_errno_from_sqlite(int rc);

/*
 * Fills s->error with err (< 0), about file (NULL: none, the error is
 * about a row or a value) and the message fmt; returns err. An ENOENT
 * about no file is a row that does not exist: bad input.
 */
int store_fail_at(wb_store *s, int err, const char *file, const char *fmt, ...)
	__attribute__((format(printf, 4, 5)));
#define store_fail(s, err, ...) store_fail_at((s), (err), NULL, __VA_ARGS__)

/* The same for SQLite's result rc, as an errno: the message fmt, then
 * ": " and SQLite's text (only that when fmt is NULL). */
int store_fail_sqlite_at(wb_store *s, int rc, const char *file, const char *fmt, ...)
	__attribute__((format(printf, 4, 5)));
#define store_fail_sqlite(s, rc, ...) store_fail_sqlite_at((s), (rc), NULL, __VA_ARGS__)

/* What the system said about file: strerror(-err). Returns err. */
int store_fail_errno(wb_store *s, int err, const char *file);

/* A repetition's trace, relative to the trace folder:
 * "run-NNNNNN/rep-NN.wbt" (malloc'd into *ret); -EINVAL for ids below 1,
 * -ENOMEM, said in s. */
int store_rep_name(wb_store *s, int64_t run_id, unsigned rep, char **ret);

/* A callback's negative return r stopped what ("listing runs"): says so;
 * returns r, which the function returns. */
int store_stopped(wb_store *s, int r, const char *what);

/*
 * The end of every public function: when r < 0, copies the call's error
 * into *ret_err (NULL allowed; strerror's text if nothing filled it);
 * clears it either way. Returns r.
 */
int store_done(wb_store *s, int r, wb_error *ret_err);

/* ---- checks and small things ---------------------------------------------- */

/* Frees each of p[0..n) (NULL allowed): FREE_ALL(a, b, c) for malloc'd
 * strings kept as const char *. */
void store_free_all(const void *const *p, size_t n);
#define FREE_ALL(...) \
	store_free_all((const void *const[]){ __VA_ARGS__ }, \
	               sizeof((const void *const[]){ __VA_ARGS__ }) / sizeof(const void *))

/* The index of name in names[0..n) (NULL matches none), or -EINVAL. */
int store_name_index(const char *const *names, size_t n, const char *name);

/*
 * Defines the pair of store.h functions that name the values of enum
 * type from the table names[max] and find a value by its name (as
 * systemd's DEFINE_STRING_TABLE_LOOKUP): name_fn(value) gives NULL out of
 * range, from_name_fn(name, &value) -EINVAL for any other string.
 */
#define DEFINE_NAME_LOOKUP(type, names, max, name_fn, from_name_fn) \
	const char *name_fn(enum type value) \
	{ \
		return (unsigned)value < (max) ? (names)[value] : NULL; \
	} \
	int from_name_fn(const char *name, enum type *ret) \
	{ \
		int i = store_name_index((names), (max), name); \
		if (i < 0) \
			return i; \
		*ret = (enum type)i; \
		return 0; \
	}

int64_t store_now_ns(void);
bool store_is_positive(double x); /* finite, > 0 */
bool store_is_finite_or_nan(double x);
bool store_nonempty(const char *t); /* not NULL, not "" */
/* A digest as stored: 64 characters. */
bool store_is_digest(const char *sha);
void store_sha256_hex(const char *text, char ret_hex[WB_SHA256_HEX_SIZE]);

/* Writes "[x0,x1,...]" (17 significant digits, so each double reads back
 * bit for bit) at p, which has room for STORE_JSON_NUMBERS_SIZE(n) bytes;
 * returns the end (its NUL). */
#define STORE_JSON_NUMBERS_SIZE(n) ((n)*26 + 3)
char *store_json_numbers(char *p, const double *x, size_t n);

/* Makes room for one more element (of size bytes) in the array *items,
 * which has *cap of them, n in use: doubles *cap (from first) when it is
 * full; false when out of memory (*items and *cap unchanged). */
bool store_grow(void *items, size_t *cap, size_t n, size_t first, size_t size);

/* ---- binding -------------------------------------------------------------- */

/* A value for a statement's parameter. */
enum store_value_type {
	SV_TEXT, /* a string, or NULL */
	SV_INT,  /* an integer */
	SV_REAL, /* a double, NULL for NaN */
	SV_ID,   /* an integer, NULL for 0 (an id not given, a time not known) */
	SV_OPT,  /* a double, NULL for 0 and NaN (a filter or a figure not given) */
};

struct store_value {
	enum store_value_type type;
	union {
		const char *text;
		int64_t i;
		double d;
	};
};

#define STORE_VALUE(name, vtype, ctype, member) \
	static inline struct store_value name(ctype x) \
	{ \
		return (struct store_value){ .type = vtype, .member = x }; \
	}
STORE_VALUE(sv_text, SV_TEXT, const char *, text)
STORE_VALUE(sv_int, SV_INT, int64_t, i)
STORE_VALUE(sv_real, SV_REAL, double, d)
STORE_VALUE(sv_id, SV_ID, int64_t, i)
STORE_VALUE(sv_opt, SV_OPT, double, d)
#undef STORE_VALUE

/* "values, count" for the functions below: VALUES(sv_int(id), sv_text(t)). */
#define VALUES(...) \
	(const struct store_value[]){ __VA_ARGS__ }, \
		sizeof((const struct store_value[]){ __VA_ARGS__ }) / sizeof(struct store_value)

/* Binds v[0..n) to parameters first .. first + n - 1 of st. */
int store_bind(wb_store *s, sqlite3_stmt *st, int first, const struct store_value *v, size_t n);

/* The cached statement id, reset, unbound, then v[0..n) bound to ?1..?n
 * (n may be 0). */
int store_stmt(wb_store *s, enum stmt_id id, const struct store_value *v, size_t n,
               sqlite3_stmt **ret);

/* ---- stepping ------------------------------------------------------------- */

/* Runs a statement that gives no row (transaction control), without
 * touching s->error: SQLite's result code. */
int store_exec_quiet(wb_store *s, enum stmt_id id);

/* Steps st, expected to give at most one row: 1 with a row (st left on
 * it: the caller resets), 0 without, or the error ("what: <SQLite's>"). */
int store_step_row(wb_store *s, sqlite3_stmt *st, const char *what);

/* Steps an INSERT, UPDATE or DELETE and resets it: 0 or the error. */
int store_step_done(wb_store *s, sqlite3_stmt *st, const char *what);

/* store_stmt(), then steps the INSERT, UPDATE or DELETE and resets it: 0
 * or the error ("what: <SQLite's>"). */
int store_write(wb_store *s, enum stmt_id id, const struct store_value *v, size_t n,
                const char *what);

/*
 * The id of the row find (SELECT id ...) gives for the first nfind of
 * v[0..n), or else of the row add (INSERT ...) adds with all of them.
 * what names the row in an error ("wing": "adding a wing: ..."). No
 * transaction of its own: the caller's store_op_begin().
 */
int store_find_or_add(wb_store *s, enum stmt_id find, size_t nfind, enum stmt_id add,
                      const struct store_value *v, size_t n, const char *what, int64_t *ret_id);

/* store_find_or_add() as one atomic operation, setting *ret_id only when
 * it succeeds. */
int store_get_or_add(wb_store *s, enum stmt_id find, size_t nfind, enum stmt_id add,
                     const struct store_value *v, size_t n, const char *what, int64_t *ret_id);

/*
 * Statement id with key as ?1, stepped to its row: 0 with *ret on it (the
 * caller reads, then resets it), or -ENOENT "no <what> <key>", or the
 * error.
 */
int store_row_by_id(wb_store *s, enum stmt_id id, int64_t key, const char *what,
                    sqlite3_stmt **ret);

/* Reads st's row into userdata: 0 or a negative errno (s->error filled). */
typedef int (*store_row_fn)(wb_store *s, sqlite3_stmt *st, void *userdata);

/* store_row_by_id(), then fn (NULL: nothing to read) on the row, then the
 * reset: fn's return or the error. */
int store_get_by_id(wb_store *s, enum stmt_id id, int64_t key, const char *what, store_row_fn fn,
                    void *userdata);

/* ---- reading -------------------------------------------------------------- */

/* Where a column goes. */
enum store_column_type {
	SC_I64,   /* int64_t */
	SC_U64,   /* uint64_t */
	SC_UINT,  /* unsigned */
	SC_SIZE,  /* size_t */
	SC_BOOL,  /* bool: not 0 */
	SC_REAL,  /* double, NaN for NULL */
	SC_REAL0, /* double, 0 for NULL (a cut-off not given in that form) */
	SC_TEXT,  /* const char *, into the row: valid until the step or reset */
	SC_DUP,   /* const char *, malloc'd (NULL for NULL) */
};

struct store_column {
	enum store_column_type type;
	void *p;
};

#define STORE_COLUMN(name, type, ctype) \
	static inline struct store_column name(ctype *p) \
	{ \
		return (struct store_column){ type, p }; \
	}
STORE_COLUMN(sc_i64, SC_I64, int64_t)
STORE_COLUMN(sc_u64, SC_U64, uint64_t)
STORE_COLUMN(sc_uint, SC_UINT, unsigned)
STORE_COLUMN(sc_size, SC_SIZE, size_t)
STORE_COLUMN(sc_bool, SC_BOOL, bool)
STORE_COLUMN(sc_real, SC_REAL, double)
STORE_COLUMN(sc_real0, SC_REAL0, double)
STORE_COLUMN(sc_text, SC_TEXT, const char *)
STORE_COLUMN(sc_dup, SC_DUP, const char *)
#undef STORE_COLUMN

/* "columns, count": COLUMNS(sc_i64(&id), sc_real(&x)). */
#define COLUMNS(...) \
	(const struct store_column[]){ __VA_ARGS__ }, \
		sizeof((const struct store_column[]){ __VA_ARGS__ }) / sizeof(struct store_column)

/*
 * Reads columns first .. first + n - 1 of st's row into c[0..n). 0, or
 * -ENOMEM when an SC_DUP could not be copied (those copied stay set: the
 * caller frees them with the rest).
 */
int store_read(wb_store *s, sqlite3_stmt *st, int first, const struct store_column *c, size_t n);

/* strdup() of a column that may be NULL; false when out of memory. */
bool store_column_dup(sqlite3_stmt *st, int i, const char **ret);

/* Column i of st's row as a double, NaN for NULL. */
double store_column_real(sqlite3_stmt *st, int i);

/*
 * Steps st to its end, reading column 0 of each row as c.type into the
 * array c.p (of max elements; rows after those are counted, not read),
 * then resets it. The number of rows in *ret_n; 0 or the error, its
 * message fmt.
 */
int store_read_all(wb_store *s, sqlite3_stmt *st, struct store_column c, size_t max, size_t *ret_n,
                   const char *fmt, ...) __attribute__((format(printf, 6, 7)));

/* ---- operations and shared look-ups ----------------------------------------- */

/* Every write is atomic: a transaction of its own, or a savepoint inside
 * the caller's. store_op_end() commits (releases) when r == 0, rolls back
 * otherwise, and returns r or the commit's error. */
int store_op_begin(wb_store *s);
int store_op_end(wb_store *s, int r);

/* 0, or -ENOENT "no run N" (store-runs.c). */
int store_run_exists(wb_store *s, int64_t run_id);

/* The values of the run filter's parameters: first as ?1, then ?2..?7 as
 * FILTER_WHERE in store-sql.c has them (store-runs.c). */
#define STORE_FILTER_VALUES 8
void store_filter_values(const struct wb_store_run_filter *f, struct store_value first,
                         struct store_value ret[STORE_FILTER_VALUES]);
