/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * The comparison of the paper's Figs. 13 and 14 over the results database
 * (store.h, wb_store_compare()): a row per layout or vein pair, a column
 * per frequency, each cell the newest done run's default analysis.
 */
#include "store-private.h"

#include "params.h"

#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

static const char *const metric_names[WB_STORE_METRIC_MAX] = {
	[WB_STORE_METRIC_MEAN_LIFT_N] = "mean_lift_n",
	[WB_STORE_METRIC_PEAK_LIFT_N] = "peak_lift_n",
	[WB_STORE_METRIC_LIFT_PER_WATT] = "lift_per_watt",
	[WB_STORE_METRIC_POWER_LOADING_G_PER_W] = "power_loading_g_per_w",
};

/* Where COMPARE_SQL (store-sql.c) gives each metric and its interval. */
static const int metric_columns[WB_STORE_METRIC_MAX][2] = {
	[WB_STORE_METRIC_MEAN_LIFT_N] = { 7, 8 },
	[WB_STORE_METRIC_PEAK_LIFT_N] = { 9, 13 },
	[WB_STORE_METRIC_LIFT_PER_WATT] = { 10, 14 },
	[WB_STORE_METRIC_POWER_LOADING_G_PER_W] = { 11, 15 },
};

DEFINE_NAME_LOOKUP(wb_store_metric, metric_names, WB_STORE_METRIC_MAX, wb_store_metric_name,
                   wb_store_metric_from_name)

/* The qualifying runs' distinct frequencies, those within the tolerance of
 * a column's first merged into it. */
static int compare_columns(wb_store *s, const struct wb_store_run_filter *filter,
                           double **ret_freqs, size_t *ret_n)
{
	struct store_value v[STORE_FILTER_VALUES];
	double *freqs = NULL;
	size_t n = 0, cap = 0;
	sqlite3_stmt *st;
	int r, rc;

	store_filter_values(filter, sv_text(NULL), v);
	r = store_stmt(s, ST_COMPARE_FREQS, v, STORE_FILTER_VALUES, &st);
	if (r < 0)
		return r;
	while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
		double f = sqlite3_column_double(st, 0);
		if (n > 0 && f - freqs[n - 1] <= freqs[n - 1] * WB_STORE_REL_TOL)
			continue;
		if (!store_grow(&freqs, &cap, n, 32, sizeof(*freqs))) {
			r = store_fail(s, -ENOMEM, "out of memory");
			break;
		}
		freqs[n++] = f;
	}
	if (r == 0 && rc != SQLITE_DONE)
		r = store_fail_sqlite(s, rc, "compare: frequencies");
	sqlite3_reset(st);
	if (r < 0) {
		free(freqs);
		return r;
	}
	*ret_freqs = freqs;
	*ret_n = n;
	return 0;
}

static void cells_reset(struct wb_store_compare_cell *cells, size_t n)
{
	for (size_t i = 0; i < n; i++)
		cells[i] = (struct wb_store_compare_cell){
			.value = (double)NAN,
			.ci95 = (double)NAN,
			.run_freq_hz = (double)NAN,
		};
}

/* The cell on st's row. */
static void cell_from_row(wb_store *s, sqlite3_stmt *st, enum wb_store_metric metric,
                          struct wb_store_compare_cell *c)
{
	store_read(s, st, 4,
	           COLUMNS(sc_i64(&c->run_id), sc_real(&c->run_freq_hz), sc_i64(&c->analysis_id)));
	store_read(s, st, 12, COLUMNS(sc_uint(&c->n_runs)));
	c->value = store_column_real(st, metric_columns[metric][0]);
	c->ci95 = store_column_real(st, metric_columns[metric][1]);
}

/* The wing being filled, and the row it is handed out as. */
struct group {
	bool have;
	char *layout;
	struct wb_store_compare_row row;
	struct wb_store_compare_cell *cells;
};

/* Hands the group out (when it has one) and empties it: fn's return. */
static int group_flush(struct group *g, wb_store_compare_fn fn, void *userdata)
{
	int r;

	if (!g->have)
		return 0;
	g->row.layout = g->layout;
	r = fn(&g->row, userdata);
	cells_reset(g->cells, g->row.ncols);
	free(g->layout);
	g->layout = NULL;
	g->have = false;
	return r;
}

bool wb_store_compare_same_table(enum wb_store_group by, const struct wb_store_compare_row *a,
                                 const struct wb_store_compare_row *b)
{
	if (by == WB_STORE_BY_VEINS)
		return a->layout && b->layout && strcmp(a->layout, b->layout) == 0;
	return a->inner_mm == b->inner_mm && a->outer_mm == b->outer_mm;
}

/* The runs of cells without an analysis of the settings asked: how many,
 * and the smallest ids, ascending, to name. */
#define MISSING_NAMED 8
struct missing {
	int64_t ids[MISSING_NAMED];
	size_t n;
};

static void missing_add(struct missing *m, int64_t id)
{
	size_t kept = m->n < MISSING_NAMED ? m->n : MISSING_NAMED, i;

	for (i = 0; i < kept; i++)
		if (m->ids[i] == id)
			return;
	m->n++;
	for (i = kept; i > 0 && m->ids[i - 1] > id; i--)
		if (i < MISSING_NAMED)
			m->ids[i] = m->ids[i - 1];
	if (i < MISSING_NAMED)
		m->ids[i] = id;
}

/*
 * The rows of the statement st (COMPARE_SQL, bound), a wing each, to fn;
 * with fn NULL, only the runs whose analysis is missing, into *missing.
 */
static int compare_rows(wb_store *s, sqlite3_stmt *st, enum wb_store_metric metric, struct group *g,
                        struct missing *missing, wb_store_compare_fn fn, void *userdata)
{
	int r;

	for (;;) {
		int rc = sqlite3_step(st);
		const char *layout;
		double inner, outer;
		int64_t pos;

		if (rc == SQLITE_DONE)
			break;
		if (rc != SQLITE_ROW)
			return store_fail_sqlite(s, rc, "compare");
		if (!fn) {
			if (sqlite3_column_type(st, 6) == SQLITE_NULL)
				missing_add(missing, sqlite3_column_int64(st, 4));
			continue;
		}
		layout = (const char *)sqlite3_column_text(st, 1);
		inner = sqlite3_column_double(st, 2);
		outer = sqlite3_column_double(st, 3);
		if (!layout)
			return store_fail(s, -ENOMEM, "out of memory");
		if (g->have && (strcmp(layout, g->layout) != 0 || inner != g->row.inner_mm ||
		                outer != g->row.outer_mm)) {
			r = group_flush(g, fn, userdata);
			if (r < 0)
				return store_stopped(s, r, "compare");
		}
		if (!g->have) {
			g->layout = strdup(layout);
			if (!g->layout)
				return store_fail(s, -ENOMEM, "out of memory");
			g->row.inner_mm = inner;
			g->row.outer_mm = outer;
			g->have = true;
		}
		pos = sqlite3_column_int64(st, 0);
		if (pos < 0 || (uint64_t)pos >= g->row.ncols)
			return store_fail(s, -EIO, "compare: column %" PRId64 " out of range", pos);
		cell_from_row(s, st, metric, &g->cells[pos]);
	}
	if (!fn)
		return 0;
	r = group_flush(g, fn, userdata);
	return r < 0 ? store_stopped(s, r, "compare") : 0;
}

static int compare_check(wb_store *s, enum wb_store_group by, enum wb_store_metric metric,
                         const double *freqs_hz, size_t nfreqs, const struct wb_filter_override *fo,
                         wb_store_compare_fn fn)
{
	wb_error e;

	if (by != WB_STORE_BY_LAYOUT && by != WB_STORE_BY_VEINS)
		return store_fail(s, -EINVAL, "compare: unknown grouping %d", (int)by);
	if ((unsigned)metric >= WB_STORE_METRIC_MAX)
		return store_fail(s, -EINVAL, "compare: unknown metric %d", (int)metric);
	if (!fn || (nfreqs > 0 && !freqs_hz))
		return store_fail(s, -EINVAL, "compare: no callback or no frequencies");
	for (size_t i = 0; i < nfreqs; i++)
		if (!store_is_positive(freqs_hz[i]))
			return store_fail(s, -EINVAL,
			                  "compare: frequency %g Hz: expected a finite "
			                  "value above 0",
			                  freqs_hz[i]);
	if (wb_filter_override_check(fo, &e) < 0)
		return store_fail(s, -EINVAL, "compare: %s: %s", e.field, e.message);
	return 0;
}

/* "order 6, atten_db 30": the settings fo gives, for a message. */
static void describe_override(const struct wb_filter_override *fo, char *buf, size_t size)
{
	size_t len = 0;

	buf[0] = '\0';
#define ADD(...) len += (size_t)snprintf(buf + len, len < size ? size - len : 0, __VA_ARGS__)
	if (fo->has_order)
		ADD("%sorder %u", len ? ", " : "", fo->order);
	if (fo->has_atten_db)
		ADD("%satten_db %g", len ? ", " : "", fo->atten_db);
	if (fo->has_cutoff_mult)
		ADD("%scutoff_mult %g", len ? ", " : "", fo->cutoff_mult);
	if (fo->has_cutoff_hz)
		ADD("%scutoff_hz %g", len ? ", " : "", fo->cutoff_hz);
#undef ADD
}

/* compare() inside its snapshot. */
static int compare_in(wb_store *s, enum wb_store_group by, enum wb_store_metric metric,
                      const struct wb_store_run_filter *filter, const double *freqs_hz,
                      size_t nfreqs, const struct wb_filter_override *fo, wb_store_compare_fn fn,
                      void *userdata)
{
	struct store_value v[STORE_FILTER_VALUES + 5];
	struct group g = { 0 };
	struct missing missing = { 0 };
	double *cols = NULL;
	char *json = NULL;
	sqlite3_stmt *st;
	size_t ncols = nfreqs;
	int r = 0;

	if (nfreqs > 0) {
		cols = malloc(ncols * sizeof(*cols));
		if (cols)
			memcpy(cols, freqs_hz, ncols * sizeof(*cols));
		else
			r = store_fail(s, -ENOMEM, "out of memory");
	} else {
		r = compare_columns(s, filter, &cols, &ncols);
	}
	if (r < 0 || ncols == 0)
		goto end;

	json = malloc(STORE_JSON_NUMBERS_SIZE(ncols));
	g.cells = calloc(ncols, sizeof(*g.cells));
	if (!json || !g.cells) {
		r = store_fail(s, -ENOMEM, "out of memory");
		goto end;
	}
	store_json_numbers(json, cols, ncols);
	cells_reset(g.cells, ncols);
	g.row = (struct wb_store_compare_row){ .ncols = ncols, .freqs_hz = cols, .cells = g.cells };

	store_filter_values(filter, sv_text(json), v);
	v[STORE_FILTER_VALUES] = sv_id(fo ? 1 : 0);
	v[STORE_FILTER_VALUES + 1] = sv_id(fo && fo->has_order ? fo->order : 0);
	v[STORE_FILTER_VALUES + 2] = sv_opt(fo && fo->has_atten_db ? fo->atten_db : 0);
	v[STORE_FILTER_VALUES + 3] = sv_opt(fo && fo->has_cutoff_mult ? fo->cutoff_mult : 0);
	v[STORE_FILTER_VALUES + 4] = sv_opt(fo && fo->has_cutoff_hz ? fo->cutoff_hz : 0);
	enum stmt_id id = by == WB_STORE_BY_LAYOUT ? ST_COMPARE_LAYOUT : ST_COMPARE_VEINS;
	/* First whether every cell has its analysis: nothing is handed out
	 * of a comparison that cannot be made whole. */
	if (fo) {
		r = store_stmt(s, id, v, STORE_FILTER_VALUES + 5, &st);
		if (r == 0) {
			r = compare_rows(s, st, metric, &g, &missing, NULL, NULL);
			sqlite3_reset(st);
		}
		if (r == 0 && missing.n > 0) {
			char list[160] = "", what[160];
			size_t len = 0;
			for (size_t i = 0; i < missing.n && i < MISSING_NAMED; i++)
				len += (size_t)snprintf(list + len, sizeof(list) - len,
				                        "%s%" PRId64, i ? ", " : "",
				                        missing.ids[i]);
			if (missing.n > MISSING_NAMED)
				snprintf(list + len, sizeof(list) - len, " and %zu more",
				         missing.n - MISSING_NAMED);
			describe_override(fo, what, sizeof(what));
			r = store_fail(s, -ENOENT,
			               "run%s %s: no analysis with %s (the rest as in the run's "
			               "default): a replay with these settings and --save makes one",
			               missing.n > 1 ? "s" : "", list, what);
			goto end;
		}
	}
	if (r == 0)
		r = store_stmt(s, id, v, STORE_FILTER_VALUES + 5, &st);
	if (r == 0) {
		r = compare_rows(s, st, metric, &g, NULL, fn, userdata);
		sqlite3_reset(st);
	}
end:
	free(g.cells);
	free(g.layout);
	free(json);
	free(cols);
	return r;
}

static int compare(wb_store *s, enum wb_store_group by, enum wb_store_metric metric,
                   const struct wb_store_run_filter *filter, const double *freqs_hz, size_t nfreqs,
                   const struct wb_filter_override *fo, wb_store_compare_fn fn, void *userdata)
{
	bool read_tx = false;
	int r = compare_check(s, by, metric, freqs_hz, nfreqs, fo, fn);

	if (r < 0)
		return r;
	/* The columns and the cells from one snapshot. */
	if (!s->in_tx && sqlite3_get_autocommit(s->db)) {
		int rc = store_exec_quiet(s, ST_READ_BEGIN);
		if (rc != SQLITE_OK)
			return store_fail_sqlite(s, rc, "compare");
		read_tx = true;
	}
	r = compare_in(s, by, metric, filter, freqs_hz, nfreqs, fo, fn, userdata);
	if (read_tx)
		store_exec_quiet(s, ST_COMMIT);
	return r;
}

int wb_store_compare(wb_store *s, enum wb_store_group by, enum wb_store_metric metric,
                     const struct wb_store_run_filter *filter, const double *freqs_hz,
                     size_t nfreqs, const struct wb_filter_override *fo, wb_store_compare_fn fn,
                     void *userdata, wb_error *ret_err)
{
	return store_done(s, compare(s, by, metric, filter, freqs_hz, nfreqs, fo, fn, userdata),
	                  ret_err);
}
