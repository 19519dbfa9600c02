/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * The results database (store.h): opening, migrations, the trace folder's
 * paths, transactions, errors, and the statement cache and its helpers
 * (store-private.h), which store-catalog.c, store-runs.c,
 * store-analyses.c and store-compare.c build on. SQLite is met in these
 * files only: its result codes become negative errnos at this boundary,
 * its messages go into the call's wb_error. All SQL is in store-sql.c.
 */
#include "config.h"
#include "store-private.h"

#include <errno.h>
#include <inttypes.h>
#include <limits.h>
#include <math.h>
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
#include "crashpoint.h"

static const struct wb_store_migration builtin_migrations[] = WB_STORE_MIGRATIONS;
#define N_BUILTIN (sizeof(builtin_migrations) / sizeof(builtin_migrations[0]))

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

/* The errno of a negative return (a callback's may be anything). */
static int code_of(int r)
{
	return r < 0 && r > INT_MIN ? -r : EIO;
}

/* The one place s->error is filled. */
static int set_error(wb_store *s, int err, const char *file, const char *fmt, va_list ap)
	__attribute__((format(printf, 4, 0)));

static int set_error(wb_store *s, int err, const char *file, const char *fmt, va_list ap)
{
	/* The kind is the code's: a row or a file that does not exist
	 * ("run 99: no such run") is the user's mistake. */
	return wb_error_setv(&s->error, code_of(err), file, 0, NULL, fmt, ap);
}

int store_fail_at(wb_store *s, int err, const char *file, const char *fmt, ...)
{
	va_list ap;
	int r;

	va_start(ap, fmt);
	r = set_error(s, err, file, fmt, ap);
	va_end(ap);
	return r;
}

int store_fail_sqlite_at(wb_store *s, int rc, const char *file, const char *fmt, ...)
{
	char what[WB_ERROR_MESSAGE_MAX];
	va_list ap;

	if (!fmt)
		return store_fail_at(s, errno_from_sqlite(rc), file, "%s", sqlite3_errmsg(s->db));
	va_start(ap, fmt);
	vsnprintf(what, sizeof(what), fmt, ap);
	va_end(ap);
	return store_fail_at(s, errno_from_sqlite(rc), file, "%s: %s", what, sqlite3_errmsg(s->db));
}

/* What the system said about file: strerror(-err). Returns err. */
int store_fail_errno(wb_store *s, int err, const char *file)
{
	return store_fail_at(s, err, file, "%s", strerror(-err));
}

int store_stopped(wb_store *s, int r, const char *what)
{
	store_fail(s, r, "%s: stopped by the callback", what);
	return r;
}

int store_done(wb_store *s, int r, wb_error *ret_err)
{
	if (r < 0) {
		/* Never another call's error: a callback's stop, say, has none. */
		if (s->error.kind == WB_ERROR_NONE || s->error.code != code_of(r))
			wb_error_errno(&s->error, code_of(r), NULL);
		if (ret_err)
			*ret_err = s->error;
	}
	s->error.kind = WB_ERROR_NONE;
	return r;
}

/* ---- small helpers ------------------------------------------------------ */

int64_t store_now_ns(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_REALTIME, &ts);
	return (int64_t)ts.tv_sec * INT64_C(1000000000) + ts.tv_nsec;
}

void store_free_all(const void *const *p, size_t n)
{
	for (size_t i = 0; i < n; i++)
		free((void *)p[i]);
}

int store_name_index(const char *const *names, size_t n, const char *name)
{
	for (size_t i = 0; name && i < n; i++)
		if (strcmp(name, names[i]) == 0)
			return (int)i;
	return -EINVAL;
}

bool store_is_positive(double x)
{
	return isfinite(x) && x > 0;
}

bool store_is_finite_or_nan(double x)
{
	return isnan(x) || isfinite(x);
}

bool store_nonempty(const char *t)
{
	return t && *t;
}

bool store_is_digest(const char *sha)
{
	return sha && strlen(sha) == WB_SHA256_HEX_SIZE - 1;
}

void store_sha256_hex(const char *text, char ret_hex[WB_SHA256_HEX_SIZE])
{
	uint8_t d[WB_SHA256_DIGEST_SIZE];

	wb_sha256_digest(text, strlen(text), d);
	wb_sha256_to_hex(d, ret_hex);
}

char *store_json_numbers(char *p, const double *x, size_t n)
{
	*p++ = '[';
	for (size_t i = 0; i < n; i++)
		p += sprintf(p, "%s%.17g", i ? "," : "", x[i]);
	*p++ = ']';
	*p = '\0';
	return p;
}

bool store_grow(void *items, size_t *cap, size_t n, size_t first, size_t size)
{
	size_t c = *cap ? 2 * *cap : first;
	void *p;

	if (n < *cap)
		return true;
	if (c > SIZE_MAX / size)
		return false;
	memcpy(&p, items, sizeof(p));
	p = realloc(p, c * size);
	if (!p)
		return false;
	memcpy(items, &p, sizeof(p));
	*cap = c;
	return true;
}

/* ---- statements --------------------------------------------------------- */

/* The cached statement id, reset and unbound; SQLite's code, s->error
 * untouched. */
static int stmt_quiet(wb_store *s, enum stmt_id id, sqlite3_stmt **ret)
{
	if (!s->stmt[id]) {
		int rc = sqlite3_prepare_v3(s->db, wb_store_sql[id], -1, SQLITE_PREPARE_PERSISTENT,
		                            &s->stmt[id], NULL);
		if (rc != SQLITE_OK) {
			s->stmt[id] = NULL;
			return rc;
		}
	} else {
		sqlite3_reset(s->stmt[id]);
		sqlite3_clear_bindings(s->stmt[id]);
	}
	*ret = s->stmt[id];
	return SQLITE_OK;
}

/* Binds v[0..n) to parameters first .. first + n - 1 of st. */
static int bind_values(wb_store *s, sqlite3_stmt *st, int first, const struct store_value *v,
                       size_t n)
{
	for (size_t k = 0; k < n; k++) {
		int i = first + (int)k, rc;

		switch (v[k].type) {
		case SV_TEXT:
			rc = v[k].text ? sqlite3_bind_text(st, i, v[k].text, -1, SQLITE_STATIC)
			               : sqlite3_bind_null(st, i);
			break;
		case SV_INT:
			rc = sqlite3_bind_int64(st, i, v[k].i);
			break;
		case SV_ID:
			rc = v[k].i ? sqlite3_bind_int64(st, i, v[k].i) : sqlite3_bind_null(st, i);
			break;
		case SV_OPT:
			if (v[k].d == 0) {
				rc = sqlite3_bind_null(st, i);
				break;
			}
			/* fall through */
		case SV_REAL:
		default:
			rc = isnan(v[k].d) ? sqlite3_bind_null(st, i)
			                   : sqlite3_bind_double(st, i, v[k].d);
			break;
		}
		if (rc != SQLITE_OK)
			return store_fail_sqlite(s, rc, "binding parameter %d", i);
	}
	return 0;
}

int store_stmt(wb_store *s, enum stmt_id id, const struct store_value *v, size_t n,
               sqlite3_stmt **ret)
{
	sqlite3_stmt *st;
	int rc = stmt_quiet(s, id, &st);

	if (rc != SQLITE_OK)
		return store_fail_sqlite(s, rc, "preparing statement %d", (int)id);
	*ret = st;
	return bind_values(s, st, 1, v, n);
}

int store_exec_quiet(wb_store *s, enum stmt_id id)
{
	sqlite3_stmt *st;
	int rc = stmt_quiet(s, id, &st);

	if (rc != SQLITE_OK)
		return rc;
	rc = sqlite3_step(st);
	sqlite3_reset(st);
	return rc == SQLITE_DONE ? SQLITE_OK : rc;
}

int store_step_row(wb_store *s, sqlite3_stmt *st, const char *what)
{
	int rc = sqlite3_step(st);

	if (rc == SQLITE_ROW)
		return 1;
	if (rc == SQLITE_DONE)
		return 0;
	return store_fail_sqlite(s, rc, "%s", what);
}

/* Steps an INSERT, UPDATE or DELETE and resets it: 0 or the error. */
static int step_done(wb_store *s, sqlite3_stmt *st, const char *what)
{
	int rc = sqlite3_step(st);

	sqlite3_reset(st);
	if (rc == SQLITE_DONE)
		return 0;
	return store_fail_sqlite(s, rc, "%s", what);
}

int store_write(wb_store *s, enum stmt_id id, const struct store_value *v, size_t n,
                const char *what)
{
	sqlite3_stmt *st;
	int r = store_stmt(s, id, v, n, &st);

	return r < 0 ? r : step_done(s, st, what);
}

int store_find_or_add(wb_store *s, enum stmt_id find, size_t nfind, enum stmt_id add,
                      const struct store_value *v, size_t n, const char *what, int64_t *ret_id)
{
	char adding[64];
	sqlite3_stmt *st;
	int r = store_stmt(s, find, v, nfind, &st);

	if (r < 0)
		return r;
	r = store_step_row(s, st, what);
	if (r > 0)
		*ret_id = sqlite3_column_int64(st, 0);
	sqlite3_reset(st);
	if (r != 0)
		return r < 0 ? r : 0;
	snprintf(adding, sizeof(adding), "adding a %s", what);
	r = store_write(s, add, v, n, adding);
	if (r == 0)
		*ret_id = sqlite3_last_insert_rowid(s->db);
	return r;
}

int store_get_or_add(wb_store *s, enum stmt_id find, size_t nfind, enum stmt_id add,
                     const struct store_value *v, size_t n, const char *what, int64_t *ret_id)
{
	int64_t id = 0;
	int r = store_op_begin(s);

	if (r < 0)
		return r;
	r = store_op_end(s, store_find_or_add(s, find, nfind, add, v, n, what, &id));
	if (r == 0)
		*ret_id = id;
	return r;
}

int store_row_by_id(wb_store *s, enum stmt_id id, int64_t key, const char *what, sqlite3_stmt **ret)
{
	sqlite3_stmt *st;
	int r = store_stmt(s, id, VALUES(sv_int(key)), &st);

	if (r < 0)
		return r;
	r = store_step_row(s, st, what);
	if (r > 0) {
		*ret = st;
		return 0;
	}
	sqlite3_reset(st);
	return r < 0 ? r : store_fail(s, -ENOENT, "%s %" PRId64 ": no such %s", what, key, what);
}

int store_get_by_id(wb_store *s, enum stmt_id id, int64_t key, const char *what, store_row_fn fn,
                    void *userdata)
{
	sqlite3_stmt *st;
	int r = store_row_by_id(s, id, key, what, &st);

	if (r < 0)
		return r;
	r = fn ? fn(s, st, userdata) : 0;
	sqlite3_reset(st);
	return r;
}

bool store_column_dup(sqlite3_stmt *st, int i, const char **ret)
{
	const char *t = (const char *)sqlite3_column_text(st, i);

	*ret = NULL;
	if (!t)
		return sqlite3_column_type(st, i) == SQLITE_NULL;
	*ret = strdup(t);
	return *ret != NULL;
}

double store_column_real(sqlite3_stmt *st, int i)
{
	return sqlite3_column_type(st, i) == SQLITE_NULL ? (double)NAN
	                                                 : sqlite3_column_double(st, i);
}

/* Column i of st's row into c's destination, element k of it; false when
 * out of memory. */
static bool read_column(sqlite3_stmt *st, int i, const struct store_column *c, size_t k)
{
	switch (c->type) {
	case SC_I64:
		((int64_t *)c->p)[k] = sqlite3_column_int64(st, i);
		break;
	case SC_U64:
		((uint64_t *)c->p)[k] = (uint64_t)sqlite3_column_int64(st, i);
		break;
	case SC_UINT:
		((unsigned *)c->p)[k] = (unsigned)sqlite3_column_int64(st, i);
		break;
	case SC_SIZE:
		((size_t *)c->p)[k] = (size_t)sqlite3_column_int64(st, i);
		break;
	case SC_BOOL:
		((bool *)c->p)[k] = sqlite3_column_int64(st, i) != 0;
		break;
	case SC_REAL:
		((double *)c->p)[k] = store_column_real(st, i);
		break;
	case SC_REAL0:
		((double *)c->p)[k] = sqlite3_column_double(st, i); /* NULL reads as 0 */
		break;
	case SC_TEXT:
		((const char **)c->p)[k] = (const char *)sqlite3_column_text(st, i);
		break;
	case SC_DUP:
	default:
		return store_column_dup(st, i, &((const char **)c->p)[k]);
	}
	return true;
}

int store_read(wb_store *s, sqlite3_stmt *st, int first, const struct store_column *c, size_t n)
{
	int r = 0;

	for (size_t k = 0; k < n; k++)
		if (!read_column(st, first + (int)k, &c[k], 0))
			r = store_fail(s, -ENOMEM, "out of memory");
	return r;
}

int store_read_all(wb_store *s, sqlite3_stmt *st, struct store_column c, size_t max, size_t *ret_n,
                   const char *fmt, ...)
{
	char what[WB_ERROR_MESSAGE_MAX];
	size_t n = 0;
	va_list ap;
	int rc;

	while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
		if (n < max)
			read_column(st, 0, &c, n);
		n++;
	}
	sqlite3_reset(st);
	if (rc != SQLITE_DONE) {
		va_start(ap, fmt);
		vsnprintf(what, sizeof(what), fmt, ap);
		va_end(ap);
		return store_fail_sqlite(s, rc, "%s", what);
	}
	*ret_n = n;
	return 0;
}

/* ---- operations ----------------------------------------------------------- */

int store_op_begin(wb_store *s)
{
	int rc;

	if (s->readonly)
		return store_fail(s, -EROFS, "the database was opened read-only");
	if (s->in_tx) {
		if (sqlite3_get_autocommit(s->db))
			return store_fail(s, -ECANCELED,
			                  "the transaction was rolled back after an earlier error: "
			                  "roll back and start again");
		rc = store_exec_quiet(s, ST_SAVEPOINT);
	} else {
		rc = store_exec_quiet(s, ST_BEGIN);
	}
	if (rc != SQLITE_OK)
		return store_fail_sqlite(s, rc, "beginning a transaction");
	return 0;
}

/* COMMIT; on failure rolls back what SQLite has not: 0 or the error. */
static int commit(wb_store *s)
{
	int r, rc = store_exec_quiet(s, ST_COMMIT);

	if (rc == SQLITE_OK)
		return 0;
	r = store_fail_sqlite(s, rc, "committing");
	if (!sqlite3_get_autocommit(s->db))
		store_exec_quiet(s, ST_ROLLBACK);
	return r;
}

int store_op_end(wb_store *s, int r)
{
	int rc;

	if (s->in_tx) {
		if (sqlite3_get_autocommit(s->db))
			return r; /* SQLite rolled the whole transaction back */
		if (r < 0)
			store_exec_quiet(s, ST_ROLLBACK_TO);
		rc = store_exec_quiet(s, ST_RELEASE);
		if (rc != SQLITE_OK && r == 0)
			return store_fail_sqlite(s, rc, "releasing a savepoint");
		return r;
	}
	if (sqlite3_get_autocommit(s->db))
		return r;
	if (r < 0) {
		store_exec_quiet(s, ST_ROLLBACK);
		return r;
	}
	wb_crash_point("store: before an operation's commit");
	r = commit(s);
	wb_crash_point("store: after an operation's commit");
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

/*
 * Prepares statement id for one use (sqlite3_prepare_v2, finalized by
 * the caller) and steps it once: SQLITE_ROW with *ret on its row,
 * SQLITE_DONE, or SQLite's error (*ret NULL or to be finalized).
 */
static int step_once(wb_store *s, enum stmt_id id, sqlite3_stmt **ret)
{
	int rc = sqlite3_prepare_v2(s->db, wb_store_sql[id], -1, ret, NULL);

	return rc == SQLITE_OK ? sqlite3_step(*ret) : rc;
}

/* The integer a one-row PRAGMA or query gives; SQLite's code on failure. */
static int query_int(wb_store *s, enum stmt_id id, int64_t *ret)
{
	sqlite3_stmt *st = NULL;
	int rc = step_once(s, id, &st);

	if (rc == SQLITE_ROW) {
		*ret = sqlite3_column_int64(st, 0);
		rc = SQLITE_OK;
	} else if (rc == SQLITE_DONE) {
		rc = SQLITE_ERROR;
	}
	sqlite3_finalize(st);
	return rc;
}

/* Runs the SQL of id followed by the number n (a PRAGMA's value). */
static int exec_with_number(wb_store *s, enum stmt_id id, int64_t n)
{
	char sql[96];

	snprintf(sql, sizeof(sql), "%s%" PRId64, wb_store_sql[id], n);
	return sqlite3_exec(s->db, sql, NULL, NULL, NULL);
}

/* What the file says it is: application id, version, and how many schema
 * objects it holds. */
static int read_identity(wb_store *s, int64_t *ret_app, int64_t *ret_version, int64_t *ret_objects)
{
	sqlite3_stmt *st = NULL;
	int rc = step_once(s, ST_IDENTITY, &st);

	if (rc == SQLITE_ROW) {
		*ret_app = sqlite3_column_int64(st, 0);
		*ret_version = sqlite3_column_int64(st, 1);
		*ret_objects = sqlite3_column_int64(st, 2);
		rc = SQLITE_OK;
	} else {
		rc = sqlite3_errcode(s->db);
	}
	sqlite3_finalize(st);
	if (rc != SQLITE_OK)
		return store_fail_sqlite_at(s, rc, s->path, NULL);
	return 0;
}

static int check_identity(wb_store *s, int64_t app, int64_t version, int64_t objects, size_t n)
{
	if (app != WB_STORE_APPLICATION_ID && !(app == 0 && objects == 0))
		return store_fail_at(s, -EBADMSG, s->path,
		                     "not a wingbench database (application "
		                     "id %" PRId64 ", %" PRId64 " schema objects)",
		                     app, objects);
	if (version < 0 || (uint64_t)version > n)
		return store_fail_at(s, -EPROTONOSUPPORT, s->path,
		                     "database version %" PRId64
		                     " is newer than this wingbench (%zu): upgrade wingbench",
		                     version, n);
	return 0;
}

/* The identity read and checked against n migrations: the version. */
static int identity(wb_store *s, size_t n, int64_t *ret_version)
{
	int64_t app = 0, objects = 0;
	int r = read_identity(s, &app, ret_version, &objects);

	return r < 0 ? r : check_identity(s, app, *ret_version, objects, n);
}

/* After the migrations: no foreign key broken. */
static int foreign_key_check(wb_store *s, size_t n)
{
	sqlite3_stmt *st = NULL;
	int r = 0, rc = step_once(s, ST_FOREIGN_KEY_CHECK, &st);

	if (rc == SQLITE_ROW)
		r = store_fail_at(s, -EBADMSG, s->path,
		                  "after migrating to version %zu, table %s "
		                  "breaks a foreign key",
		                  n, (const char *)sqlite3_column_text(st, 0));
	else if (rc != SQLITE_DONE)
		r = store_fail_sqlite_at(s, rc, s->path, "checking foreign keys");
	sqlite3_finalize(st);
	return r;
}

/*
 * Applies migrations version+1..n in one transaction. Foreign keys are off
 * meanwhile (a migration may rebuild a table, as SQLite's ALTER TABLE
 * procedure asks) and checked as a whole before the commit.
 */
static int migrate(wb_store *s, const struct wb_store_migration *m, size_t n)
{
	int64_t version;
	char *sql = NULL, *msg = NULL;
	int r, rc;

	rc = store_exec_quiet(s, ST_FOREIGN_KEYS_OFF);
	if (rc != SQLITE_OK)
		return store_fail_sqlite_at(s, rc, s->path, "foreign keys");
	rc = store_exec_quiet(s, ST_BEGIN);
	if (rc != SQLITE_OK)
		return store_fail_sqlite_at(s, rc, s->path, "beginning the migration");

	/* Another process may have migrated while this one waited. */
	r = identity(s, n, &version);
	if (r < 0)
		goto fail;

	for (size_t i = (size_t)version; i < n; i++) {
		sql = migration_sql(&m[i]);
		if (!sql) {
			r = store_fail_at(s, -ENOMEM, s->path, "out of memory");
			goto fail;
		}
		rc = sqlite3_exec(s->db, sql, NULL, NULL, &msg);
		if (rc != SQLITE_OK) {
			r = store_fail_at(s, errno_from_sqlite(rc), s->path, "migration %s: %s",
			                  m[i].name, msg ? msg : sqlite3_errstr(rc));
			goto fail;
		}
		free(sql);
		sql = NULL;
		rc = exec_with_number(s, ST_SET_USER_VERSION, (int64_t)i + 1);
		if (rc != SQLITE_OK) {
			r = store_fail_sqlite_at(s, rc, s->path, "setting the version");
			goto fail;
		}
	}
	if ((size_t)version < n) {
		rc = exec_with_number(s, ST_SET_APPLICATION_ID, WB_STORE_APPLICATION_ID);
		if (rc != SQLITE_OK) {
			r = store_fail_sqlite_at(s, rc, s->path, "setting the application id");
			goto fail;
		}
		r = foreign_key_check(s, n);
		if (r < 0)
			goto fail;
	}
	rc = store_exec_quiet(s, ST_COMMIT);
	if (rc != SQLITE_OK) {
		r = store_fail_sqlite_at(s, rc, s->path, "committing the migration");
		goto fail;
	}
	return 0;

fail:
	sqlite3_free(msg);
	free(sql);
	if (!sqlite3_get_autocommit(s->db))
		store_exec_quiet(s, ST_ROLLBACK);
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

/* Makes the folder dir, or finds it made; the error names it. */
static int make_dir(wb_store *s, const char *dir)
{
	struct stat st;

	if (mkdir(dir, 0777) == 0)
		return 0;
	if (errno != EEXIST || stat(dir, &st) < 0)
		return store_fail_errno(s, -errno, dir);
	return S_ISDIR(st.st_mode) ? 0 : store_fail_errno(s, -ENOTDIR, dir);
}

/*
 * WAL mode (a property of the file) and synchronous writes. Switching to
 * WAL takes the file's exclusive lock, and SQLite answers busy at once,
 * without its busy handler, while another process holds a lock (two
 * creating the same new database): so retry for the busy timeout.
 */
static int set_wal(wb_store *s)
{
	const struct timespec pause = { 0, 10 * 1000 * 1000 };
	sqlite3_stmt *st = NULL;
	int rc;

	for (int waited_ms = 0;; waited_ms += 10) {
		rc = step_once(s, ST_WAL, &st);
		if ((rc & 0xff) != SQLITE_BUSY || waited_ms >= WB_STORE_BUSY_TIMEOUT_MS)
			break;
		sqlite3_finalize(st);
		st = NULL;
		nanosleep(&pause, NULL);
	}
	if (rc == SQLITE_ROW) {
		const char *mode = (const char *)sqlite3_column_text(st, 0);
		rc = (mode && strcmp(mode, "wal") == 0) ? SQLITE_OK : SQLITE_CANTOPEN;
	}
	sqlite3_finalize(st);
	if (rc == SQLITE_CANTOPEN)
		return store_fail_at(s, -EIO, s->path, "cannot switch to WAL mode");
	if (rc != SQLITE_OK)
		return store_fail_sqlite_at(s, rc, s->path, "WAL mode");
	rc = store_exec_quiet(s, ST_SYNCHRONOUS);
	if (rc != SQLITE_OK)
		return store_fail_sqlite_at(s, rc, s->path, "synchronous");
	return 0;
}

/*
 * A database a user may only read, in a folder they may not write: SQLite
 * cannot make the -shm file every reader of a WAL database needs. When
 * there is no -shm (no one has it open) and no write-ahead log to read
 * (none, or empty: its last writer closed it), the file is read as
 * immutable, through a "file:" URI; *ret_uri is then that URI (malloc'd).
 * 0, or -ENOMEM.
 */
static int immutable_uri(const char *path, char **ret_uri)
{
	char *aux = NULL, *dir, *slash;
	struct stat st;
	bool writable, wal;
	FILE *m;
	size_t len;

	*ret_uri = NULL;
	if (asprintf(&aux, "%s-shm", path) < 0)
		return -ENOMEM;
	if (access(aux, F_OK) == 0) {
		free(aux);
		return 0;
	}
	free(aux);
	dir = strdup(path);
	if (!dir)
		return -ENOMEM;
	slash = strrchr(dir, '/');
	if (slash)
		*(slash == dir ? slash + 1 : slash) = '\0';
	writable = access(slash ? dir : ".", W_OK) == 0;
	free(dir);
	if (asprintf(&aux, "%s-wal", path) < 0)
		return -ENOMEM;
	wal = stat(aux, &st) == 0 && st.st_size > 0;
	free(aux);
	if (writable || wal)
		return 0;
	m = open_memstream(ret_uri, &len);
	if (!m)
		return -ENOMEM;
	fputs("file:", m);
	for (const unsigned char *p = (const unsigned char *)path; *p; p++)
		if (*p == '%' || *p == '?' || *p == '#' || *p < 0x21 || *p > 0x7e)
			fprintf(m, "%%%02X", *p);
		else
			fputc(*p, m);
	fputs("?immutable=1", m);
	if (fclose(m) != 0) {
		free(*ret_uri);
		*ret_uri = NULL;
		return -ENOMEM;
	}
	return 0;
}

static int open_connection(wb_store *s, const struct wb_store_migration *m, size_t n,
                           unsigned flags)
{
	char *uri = NULL;
	int64_t version, fk = 0;
	int oflags, r, rc;

	struct stat sb;
	/* A FIFO or a device would block SQLite's open, or be no database. */
	if (stat(s->path, &sb) == 0 && !S_ISREG(sb.st_mode))
		return store_fail_at(s, S_ISDIR(sb.st_mode) ? -EISDIR : -EINVAL, s->path,
		                     S_ISDIR(sb.st_mode) ? "Is a directory"
		                                         : "not a regular file, no database");
	if (!(flags & WB_STORE_CREATE) || s->readonly) {
		if (stat(s->path, &sb) < 0)
			return store_fail_errno(s, -errno, s->path);
	} else if (access(s->path, F_OK) < 0 && errno == ENOENT) {
		/* A new database: its folder must take it (SQLite would say
		 * "No such file" of the file it could not make). */
		char *dir = strdup(s->path), *slash = dir ? strrchr(dir, '/') : NULL;
		int e = 0;
		if (!dir)
			return store_fail_at(s, -ENOMEM, s->path, "out of memory");
		if (slash)
			*(slash == dir ? slash + 1 : slash) = '\0';
		if (access(slash ? dir : ".", W_OK | X_OK) < 0)
			e = errno;
		if (e)
			r = store_fail_at(s, -e, s->path, "cannot make a new database in %s: %s",
			                  slash ? dir : ".", strerror(e));
		free(dir);
		if (e)
			return r;
	}
	if (n == 0)
		return store_fail_at(s, -ENOPKG, s->path,
		                     "this wingbench was built without its "
		                     "database schema (store-migrations.h)");

	oflags = SQLITE_OPEN_NOMUTEX;
	if (s->readonly) {
		oflags |= SQLITE_OPEN_READONLY;
		if (immutable_uri(s->path, &uri) < 0)
			return store_fail_at(s, -ENOMEM, s->path, "out of memory");
		if (uri)
			oflags |= SQLITE_OPEN_URI;
	} else
		oflags |= SQLITE_OPEN_READWRITE |
		          ((flags & WB_STORE_CREATE) ? SQLITE_OPEN_CREATE : 0);
	rc = sqlite3_open_v2(uri ? uri : s->path, &s->db, oflags, NULL);
	free(uri);
	if (rc != SQLITE_OK) {
		int e = s->db ? sqlite3_system_errno(s->db) : 0;
		if (!s->db)
			return store_fail_at(s, -ENOMEM, s->path, "out of memory");
		if (e > 0)
			return store_fail_errno(s, -e, s->path);
		return store_fail_sqlite_at(s, rc, s->path, NULL);
	}
	sqlite3_extended_result_codes(s->db, 1);
	sqlite3_busy_timeout(s->db, WB_STORE_BUSY_TIMEOUT_MS);

	r = identity(s, n, &version);
	if (r < 0)
		return r;
	if (!s->readonly) {
		r = set_wal(s);
		if (r < 0)
			return r;
	}
	if ((size_t)version < n) {
		if (s->readonly)
			return store_fail_at(s, -EROFS, s->path,
			                     "database version %" PRId64 " is "
			                     "older than this wingbench (%zu): open it once read-write "
			                     "to upgrade it",
			                     version, n);
		r = migrate(s, m, n);
		if (r < 0)
			return r;
	}

	rc = store_exec_quiet(s, ST_FOREIGN_KEYS_ON);
	if (rc == SQLITE_OK)
		rc = query_int(s, ST_FOREIGN_KEYS_GET, &fk);
	if (rc != SQLITE_OK)
		return store_fail_sqlite_at(s, rc, s->path, "foreign keys");
	if (fk != 1)
		return store_fail_at(s, -ENOTSUP, s->path,
		                     "this SQLite does not enforce foreign "
		                     "keys");
	return s->readonly ? 0 : make_dir(s, s->trace_dir);
}

/* The path made absolute, so the trace folder stays right when the
 * process changes folder; a leading '/' also keeps SQLite from reading
 * "file:" URIs. NULL when out of memory. */
static char *absolute_path(const char *path)
{
	char *abs = NULL, *cwd;

	if (path[0] == '/')
		return strdup(path);
	cwd = getcwd(NULL, 0);
	if (cwd && asprintf(&abs, "%s/%s", cwd, path) < 0)
		abs = NULL;
	free(cwd);
	return abs;
}

wb_store *wb_store_open_with(const char *path, unsigned flags,
                             const struct wb_store_migration *migrations, size_t n,
                             wb_error *ret_err)
{
	wb_store *s;
	int r;

	if (!path || !*path || strcmp(path, ":memory:") == 0 ||
	    (flags & ~(unsigned)(WB_STORE_CREATE | WB_STORE_READONLY)) || (n > 0 && !migrations)) {
		wb_error_set(ret_err, EINVAL, NULL, 0, NULL, "invalid database path or flags");
		return NULL;
	}
	s = calloc(1, sizeof(*s));
	if (!s) {
		wb_error_set(ret_err, ENOMEM, path, 0, NULL, "out of memory");
		return NULL;
	}
	s->readonly = (flags & WB_STORE_READONLY) != 0;
	s->path = absolute_path(path);
	if (s->path)
		s->trace_dir = trace_dir_for(s->path);
	if (!s->path || !s->trace_dir)
		r = store_fail_at(s, -ENOMEM, path, "out of memory");
	else if (strcmp(s->trace_dir, s->path) == 0)
		r = store_fail_at(s, -EINVAL, s->path,
		                  "a database's name must not end in .traces, "
		                  "the name of its trace folder");
	else
		r = open_connection(s, migrations, n, flags);
	if (r == 0)
		return s;

	store_done(s, r, ret_err);
	wb_store_close(s);
	errno = -r;
	return NULL;
}

wb_store *wb_store_open(const char *path, unsigned flags, wb_error *ret_err)
{
	return wb_store_open_with(path, flags, builtin_migrations, N_BUILTIN, ret_err);
}

wb_store *wb_store_close(wb_store *s)
{
	if (!s)
		return NULL;
	if (s->db && !sqlite3_get_autocommit(s->db))
		store_exec_quiet(s, ST_ROLLBACK);
	for (size_t i = 0; i < ST_MAX; i++)
		sqlite3_finalize(s->stmt[i]);
	sqlite3_close(s->db);
	FREE_ALL(s->path, s->trace_dir, s);
	return NULL;
}

void wb_store_set_busy_timeout(wb_store *s, unsigned timeout_ms)
{
	sqlite3_busy_timeout(s->db, timeout_ms > INT_MAX ? INT_MAX : (int)timeout_ms);
}

const char *wb_store_path(const wb_store *s)
{
	return s->path;
}

const char *wb_store_trace_dir(const wb_store *s)
{
	return s->trace_dir;
}

/* ---- trace paths ---------------------------------------------------------- */

int store_rep_name(wb_store *s, int64_t run_id, unsigned rep, char **ret)
{
	if (run_id <= 0 || rep < 1)
		return store_fail(s, -EINVAL, "trace path: run %" PRId64 ", repetition %u", run_id,
		                  rep);
	if (asprintf(ret, "run-%06" PRId64 "/rep-%02u.wbt", run_id, rep) < 0)
		return store_fail(s, -ENOMEM, "out of memory");
	return 0;
}

static int rep_trace_path(wb_store *s, int64_t run_id, unsigned rep, char **ret_relative,
                          char **ret_absolute)
{
	char *rel = NULL, *abs = NULL, *dir = NULL;
	int r;

	if (s->readonly)
		return store_fail(s, -EROFS, "the database was opened read-only");
	r = store_rep_name(s, run_id, rep, &rel);
	if (r < 0)
		return r;
	if (asprintf(&dir, "%s/run-%06" PRId64, s->trace_dir, run_id) < 0)
		dir = NULL;
	if (asprintf(&abs, "%s/%s", s->trace_dir, rel) < 0)
		abs = NULL;
	if (!dir || !rel || !abs)
		r = store_fail(s, -ENOMEM, "out of memory");
	else
		r = make_dir(s, dir);
	free(dir);
	if (r == 0 && ret_relative) {
		*ret_relative = rel;
		rel = NULL;
	}
	if (r == 0 && ret_absolute) {
		*ret_absolute = abs;
		abs = NULL;
	}
	free(rel);
	free(abs);
	return r;
}

int wb_store_rep_trace_path(wb_store *s, int64_t run_id, unsigned rep, char **ret_relative,
                            char **ret_absolute, wb_error *ret_err)
{
	return store_done(s, rep_trace_path(s, run_id, rep, ret_relative, ret_absolute), ret_err);
}

/* ---- transactions ------------------------------------------------------- */

static int begin(wb_store *s)
{
	int rc;

	if (s->readonly)
		return store_fail(s, -EROFS, "the database was opened read-only");
	if (s->in_tx)
		return store_fail(s, -EALREADY, "a transaction is already open");
	rc = store_exec_quiet(s, ST_BEGIN);
	if (rc != SQLITE_OK)
		return store_fail_sqlite(s, rc, "beginning a transaction");
	s->in_tx = true;
	return 0;
}

int wb_store_begin(wb_store *s, wb_error *ret_err)
{
	return store_done(s, begin(s), ret_err);
}

static int end(wb_store *s, bool commit_it)
{
	if (!s->in_tx)
		return store_fail(s, -EINVAL, "no transaction to %s",
		                  commit_it ? "commit" : "roll back");
	s->in_tx = false;
	if (!commit_it) {
		if (!sqlite3_get_autocommit(s->db))
			store_exec_quiet(s, ST_ROLLBACK);
		return 0;
	}
	if (sqlite3_get_autocommit(s->db))
		return store_fail(s, -ECANCELED,
		                  "the transaction was rolled back after an earlier error");
	wb_crash_point("store: before the commit");
	int r = commit(s);
	wb_crash_point("store: after the commit");
	return r;
}

int wb_store_commit(wb_store *s, wb_error *ret_err)
{
	return store_done(s, end(s, true), ret_err);
}

int wb_store_rollback(wb_store *s, wb_error *ret_err)
{
	return store_done(s, end(s, false), ret_err);
}
