/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * Analyses in the results database (store.h): how each was made and what
 * it gave (lib/result.h's scalars and the repetitions' mean lift), added,
 * never replaced, and read back.
 */
#include "config.h"
#include "store-private.h"

#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

static bool is_nonneg_or_nan(double x)
{
	return isnan(x) || (isfinite(x) && x >= 0);
}

static int settings_check(wb_store *s, const struct wb_store_analysis *a,
                          const struct wb_result *res)
{
	const struct wb_filter_settings *f = &a->filter;
	bool mult = store_is_positive(f->cutoff_mult), hz = store_is_positive(f->cutoff_hz);

	if (!store_nonempty(a->filter_kind) || !store_nonempty(a->padding))
		return store_fail(s, -EINVAL,
		                  "analysis: filter kind and padding must not be empty");
	if (a->software_version && !*a->software_version)
		return store_fail(s, -EINVAL, "analysis: empty software version");
	if (f->order < 1 || f->order > 64)
		return store_fail(s, -EINVAL, "analysis: filter order %u: expected 1 to 64",
		                  f->order);
	if (!store_is_positive(f->atten_db) || !store_is_positive(res->stopband_hz))
		return store_fail(s, -EINVAL,
		                  "analysis: attenuation %g dB and stop-band edge %g Hz "
		                  "must be finite and above 0",
		                  f->atten_db, res->stopband_hz);
	if (mult == hz || !(mult || f->cutoff_mult == 0 || isnan(f->cutoff_mult)) ||
	    !(hz || f->cutoff_hz == 0 || isnan(f->cutoff_hz)))
		return store_fail(s, -EINVAL,
		                  "analysis: expected either cutoff_mult or cutoff_hz "
		                  "above 0, the other 0, got %g and %g",
		                  f->cutoff_mult, f->cutoff_hz);
	return 0;
}

static int result_check(wb_store *s, const struct wb_result *res)
{
	if (!isfinite(res->mean_lift_n) || !isfinite(res->peak_lift_n) ||
	    !isfinite(res->min_lift_n))
		return store_fail(s, -EINVAL,
		                  "analysis: mean, peak and minimum lift must be finite");
	if (!is_nonneg_or_nan(res->rep_sd_n) || !is_nonneg_or_nan(res->ci95_n) ||
	    !is_nonneg_or_nan(res->peak_lift_ci95_n) ||
	    !is_nonneg_or_nan(res->lift_per_watt_ci95) ||
	    !is_nonneg_or_nan(res->power_loading_ci95_g_per_w))
		return store_fail(s, -EINVAL,
		                  "analysis: rep_sd_n %g, ci95_n %g and the other ci95s "
		                  "must be 0 or more (or undefined)",
		                  res->rep_sd_n, res->ci95_n);
	if (!store_is_finite_or_nan(res->mean_power_w) ||
	    !store_is_finite_or_nan(res->energy_per_cycle_j) ||
	    !store_is_finite_or_nan(res->lift_per_watt) ||
	    !store_is_finite_or_nan(res->power_loading_g_per_w))
		return store_fail(s, -EINVAL,
		                  "analysis: power figures must be finite or undefined "
		                  "(NaN), got %g W, %g J, %g N/W, %g g/W",
		                  res->mean_power_w, res->energy_per_cycle_j, res->lift_per_watt,
		                  res->power_loading_g_per_w);
	if (res->cycles < 1 || res->samples_per_cycle < 1 || res->cycles > INT32_MAX ||
	    res->samples_per_cycle > INT32_MAX)
		return store_fail(s, -EINVAL, "analysis: %zu cycles of %zu samples", res->cycles,
		                  res->samples_per_cycle);
	if (res->reps < 1 || !res->rep_mean_lift_n)
		return store_fail(s, -EINVAL, "analysis: no per-repetition mean lift");
	for (size_t i = 0; i < res->reps; i++)
		if (!isfinite(res->rep_mean_lift_n[i]))
			return store_fail(s, -EINVAL, "analysis: mean lift of repetition %zu is %g",
			                  i + 1, res->rep_mean_lift_n[i]);
	return 0;
}

/* The run's repetition indexes, in order, into reps[0..nreps): the i-th
 * is the one res->rep_mean_lift_n[i] belongs to. */
static int rep_indexes(wb_store *s, int64_t run_id, int64_t *reps, size_t nreps)
{
	sqlite3_stmt *st;
	size_t n = 0;
	int r = store_stmt(s, ST_REP_INDEXES, VALUES(sv_int(run_id)), &st);

	if (r == 0)
		r = store_read_all(s, st, sc_i64(reps), nreps, &n, "run %" PRId64 ": repetitions",
		                   run_id);
	if (r == 0 && n != nreps)
		r = store_fail(s, -EINVAL,
		               "run %" PRId64 " has %zu repetitions recorded; the "
		               "analysis gives %zu mean lifts",
		               run_id, n, nreps);
	return r;
}

static int analysis_insert(wb_store *s, int64_t run_id, const struct wb_store_analysis *a,
                           const struct wb_result *res, int64_t *ret_id)
{
	const struct wb_filter_settings *f = &a->filter;
	int r = store_write(s, ST_ANALYSIS_ADD,
	                    VALUES(sv_int(run_id), sv_int(a->is_default ? 1 : 0),
	                           sv_text(a->filter_kind), sv_int(f->order), sv_real(f->atten_db),
	                           sv_opt(f->cutoff_mult), sv_opt(f->cutoff_hz),
	                           sv_real(res->stopband_hz), sv_text(a->padding),
	                           sv_text(a->software_version ? a->software_version : WB_VERSION),
	                           sv_int(a->analysed_at_ns ? a->analysed_at_ns : store_now_ns()),
	                           sv_real(res->mean_lift_n), sv_real(res->peak_lift_n),
	                           sv_real(res->min_lift_n), sv_real(res->rep_sd_n),
	                           sv_real(res->ci95_n), sv_real(res->mean_power_w),
	                           sv_real(res->energy_per_cycle_j), sv_real(res->lift_per_watt),
	                           sv_real(res->power_loading_g_per_w),
	                           sv_int((int64_t)res->cycles),
	                           sv_int((int64_t)res->samples_per_cycle),
	                           sv_int((int64_t)res->reps), sv_real(res->peak_lift_ci95_n),
	                           sv_real(res->lift_per_watt_ci95),
	                           sv_real(res->power_loading_ci95_g_per_w)),
	                    "adding an analysis");

	if (r == 0)
		*ret_id = sqlite3_last_insert_rowid(s->db);
	return r;
}

static int analysis_add(wb_store *s, int64_t run_id, const struct wb_store_analysis *a,
                        const struct wb_result *res, int64_t *ret_analysis_id)
{
	int64_t *reps = NULL, id = 0;
	int r;

	if (!a || !res)
		return store_fail(s, -EINVAL, "analysis: no settings or results");
	r = settings_check(s, a, res);
	if (r == 0)
		r = result_check(s, res);
	if (r == 0)
		r = store_op_begin(s);
	if (r < 0)
		return r;
	r = store_run_exists(s, run_id);
	if (r == 0) {
		reps = malloc(res->reps * sizeof(*reps));
		if (!reps)
			r = store_fail(s, -ENOMEM, "out of memory");
	}
	if (r == 0)
		r = rep_indexes(s, run_id, reps, res->reps);
	if (r == 0)
		r = analysis_insert(s, run_id, a, res, &id);
	for (size_t i = 0; r == 0 && i < res->reps; i++)
		r = store_write(s, ST_ANALYSIS_REP_ADD,
		                VALUES(sv_int(id), sv_int(run_id), sv_int(reps[i]),
		                       sv_real(res->rep_mean_lift_n[i])),
		                "adding an analysis's repetition");
	free(reps);
	r = store_op_end(s, r);
	if (r == 0)
		*ret_analysis_id = id;
	return r;
}

int wb_store_analysis_add(wb_store *s, int64_t run_id, const struct wb_store_analysis *a,
                          const struct wb_result *res, int64_t *ret_analysis_id, wb_error *ret_err)
{
	return store_done(s, analysis_add(s, run_id, a, res, ret_analysis_id), ret_err);
}

void wb_store_analysis_record_clear(struct wb_store_analysis_record *rec)
{
	if (!rec)
		return;
	FREE_ALL(rec->settings.filter_kind, rec->settings.padding, rec->settings.software_version,
	         rec->result.rep_mean_lift_n);
	memset(rec, 0, sizeof(*rec));
}

/* The analysis's repetitions' mean lift, nreps of them (malloc'd). */
static int rep_means(wb_store *s, int64_t analysis_id, size_t nreps, double **ret)
{
	double *means = malloc(nreps * sizeof(*means));
	sqlite3_stmt *st;
	size_t n = 0;
	int r;

	if (!means)
		return store_fail(s, -ENOMEM, "out of memory");
	r = store_stmt(s, ST_ANALYSIS_REPS, VALUES(sv_int(analysis_id)), &st);
	if (r == 0)
		r = store_read_all(s, st, sc_real(means), nreps, &n,
		                   "analysis %" PRId64 ": repetitions", analysis_id);
	if (r == 0 && n != nreps)
		r = store_fail(s, -EBADMSG,
		               "analysis %" PRId64 ": %zu repetition results, %zu "
		               "expected",
		               analysis_id, n, nreps);
	if (r < 0)
		free(means);
	else
		*ret = means;
	return r;
}

/* The analysis on st's row (ANALYSIS_COLUMNS) with its repetitions, into
 * *(struct wb_store_analysis_record *); resets st. */
static int analysis_from_row(wb_store *s, sqlite3_stmt *st, void *ret)
{
	struct wb_store_analysis_record rec = { 0 };
	struct wb_store_analysis *a = &rec.settings;
	struct wb_result *res = &rec.result;
	double *means = NULL;
	int64_t nreps = 0;
	int r;

	r = store_read(s, st, 0,
	               COLUMNS(sc_i64(&rec.id), sc_i64(&rec.run_id), sc_bool(&a->is_default),
	                       sc_dup(&a->filter_kind), sc_uint(&a->filter.order),
	                       sc_real(&a->filter.atten_db), sc_real0(&a->filter.cutoff_mult),
	                       sc_real0(&a->filter.cutoff_hz), sc_real(&res->stopband_hz),
	                       sc_dup(&a->padding), sc_dup(&a->software_version),
	                       sc_i64(&a->analysed_at_ns), sc_real(&res->mean_lift_n),
	                       sc_real(&res->peak_lift_n), sc_real(&res->min_lift_n),
	                       sc_real(&res->rep_sd_n), sc_real(&res->ci95_n),
	                       sc_real(&res->mean_power_w), sc_real(&res->energy_per_cycle_j),
	                       sc_real(&res->lift_per_watt), sc_real(&res->power_loading_g_per_w),
	                       sc_size(&res->cycles), sc_size(&res->samples_per_cycle),
	                       sc_i64(&nreps), sc_real(&res->peak_lift_ci95_n),
	                       sc_real(&res->lift_per_watt_ci95),
	                       sc_real(&res->power_loading_ci95_g_per_w), sc_real(&res->freq_hz)));
	sqlite3_reset(st);
	if (r == 0 && (nreps < 1 || nreps > INT32_MAX))
		r = store_fail(s, -EBADMSG, "analysis %" PRId64 ": %" PRId64 " repetitions", rec.id,
		               nreps);
	if (r == 0)
		r = rep_means(s, rec.id, (size_t)nreps, &means);
	if (r < 0) {
		wb_store_analysis_record_clear(&rec);
		return r;
	}
	/* The filter as used is the one asked for, at the run's frequency. */
	res->reps = (size_t)nreps;
	res->rep_mean_lift_n = means;
	res->order = a->filter.order;
	res->atten_db = a->filter.atten_db;
	res->ensemble_rate_hz = (double)res->samples_per_cycle * res->freq_hz;
	*(struct wb_store_analysis_record *)ret = rec;
	return 0;
}

int wb_store_analysis_get(wb_store *s, int64_t analysis_id, struct wb_store_analysis_record *ret,
                          wb_error *ret_err)
{
	return store_done(s,
	                  store_get_by_id(s, ST_ANALYSIS_GET, analysis_id, "analysis",
	                                  analysis_from_row, ret),
	                  ret_err);
}

static int analysis_newest(wb_store *s, int64_t run_id, bool default_only,
                           struct wb_store_analysis_record *ret)
{
	sqlite3_stmt *st;
	int r = store_stmt(s, ST_ANALYSIS_NEWEST,
	                   VALUES(sv_int(run_id), sv_int(default_only ? 1 : 0)), &st);

	if (r < 0)
		return r;
	r = store_step_row(s, st, "analysis");
	if (r > 0)
		return analysis_from_row(s, st, ret);
	sqlite3_reset(st);
	if (r == 0)
		r = store_run_exists(s, run_id);
	if (r < 0)
		return r;
	return store_fail(s, -ENOENT, "run %" PRId64 " has no %sanalysis", run_id,
	                  default_only ? "default " : "");
}

int wb_store_analysis_newest(wb_store *s, int64_t run_id, bool default_only,
                             struct wb_store_analysis_record *ret, wb_error *ret_err)
{
	return store_done(s, analysis_newest(s, run_id, default_only, ret), ret_err);
}

static int analyses_get(wb_store *s, int64_t run_id, struct wb_store_analysis_record **ret,
                        size_t *ret_n)
{
	struct wb_store_analysis_record *recs = NULL;
	int64_t *ids = NULL;
	size_t n = 0, cap = 0, got = 0;
	sqlite3_stmt *st;
	int r, rc = SQLITE_DONE;

	r = store_run_exists(s, run_id);
	if (r == 0)
		r = store_stmt(s, ST_ANALYSES_OF_RUN, VALUES(sv_int(run_id)), &st);
	if (r < 0)
		return r;
	/* The ids first: the records are read by another statement. */
	while (r == 0 && (rc = sqlite3_step(st)) == SQLITE_ROW) {
		if (!store_grow(&ids, &cap, n, 8, sizeof(*ids)))
			r = store_fail(s, -ENOMEM, "out of memory");
		else
			ids[n++] = sqlite3_column_int64(st, 0);
	}
	if (r == 0 && rc != SQLITE_DONE)
		r = store_fail_sqlite(s, rc, "run %" PRId64 ": analyses", run_id);
	sqlite3_reset(st);
	if (r == 0 && n > 0 && !(recs = calloc(n, sizeof(*recs))))
		r = store_fail(s, -ENOMEM, "out of memory");
	for (; r == 0 && got < n; got++)
		r = store_get_by_id(s, ST_ANALYSIS_GET, ids[got], "analysis", analysis_from_row,
		                    &recs[got]);
	free(ids);
	if (r < 0) {
		wb_store_analyses_free(recs, got);
		return r;
	}
	*ret = recs;
	*ret_n = n;
	return 0;
}

int wb_store_analyses_get(wb_store *s, int64_t run_id, struct wb_store_analysis_record **ret,
                          size_t *ret_n, wb_error *ret_err)
{
	return store_done(s, analyses_get(s, run_id, ret, ret_n), ret_err);
}

struct wb_store_analysis_record *wb_store_analyses_free(struct wb_store_analysis_record *recs,
                                                        size_t n)
{
	for (size_t i = 0; recs && i < n; i++)
		wb_store_analysis_record_clear(&recs[i]);
	free(recs);
	return NULL;
}
