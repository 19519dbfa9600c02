/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * Runs and their repetitions in the results database (store.h): a run's
 * settings and life (its states), the listing with a filter, and the
 * repetitions recorded, each with its trace file.
 */
#include "store-private.h"

#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* ---- runs --------------------------------------------------------------- */

static const char *const state_names[WB_STORE_RUN_STATE_MAX] = {
	[WB_STORE_RUN_QUEUED] = "queued", [WB_STORE_RUN_RUNNING] = "running",
	[WB_STORE_RUN_DONE] = "done",     [WB_STORE_RUN_ABORTED] = "aborted",
	[WB_STORE_RUN_FAILED] = "failed",
};

DEFINE_NAME_LOOKUP(wb_store_run_state, state_names, WB_STORE_RUN_STATE_MAX, wb_store_run_state_name,
                   wb_store_run_state_from_name)

static const char *const source_names[WB_STORE_SOURCE_MAX] = {
	[WB_STORE_SOURCE_IMPORT] = "import",
	[WB_STORE_SOURCE_COMEDI] = "comedi",
	[WB_STORE_SOURCE_SIM] = "sim",
	[WB_STORE_SOURCE_REPLAY] = "replay",
};

DEFINE_NAME_LOOKUP(wb_store_source, source_names, WB_STORE_SOURCE_MAX, wb_store_source_name,
                   wb_store_source_from_name)

static bool needs_reason(enum wb_store_run_state state)
{
	return state == WB_STORE_RUN_ABORTED || state == WB_STORE_RUN_FAILED;
}

static int run_check(wb_store *s, const struct wb_store_run *run)
{
	if (!run)
		return store_fail(s, -EINVAL, "run: none given");
	if ((unsigned)run->source >= WB_STORE_SOURCE_MAX)
		return store_fail(s, -EINVAL, "run: unknown source %d", (int)run->source);
	if (run->wing_id <= 0 || run->mechanism_id < 0 || run->calibration_id <= 0 ||
	    run->rig_id <= 0)
		return store_fail(s, -EINVAL,
		                  "run: wing, calibration and rig ids must be above 0 "
		                  "(mechanism 0 or above)");
	if (!store_is_positive(run->freq_hz))
		return store_fail(s, -EINVAL,
		                  "run: frequency %g Hz: expected a finite value above "
		                  "0",
		                  run->freq_hz);
	if (!store_is_positive(run->amplitude_deg) || run->amplitude_deg >= 180)
		return store_fail(s, -EINVAL, "run: amplitude %g deg: expected 0 < amplitude < 180",
		                  run->amplitude_deg);
	if (!isfinite(run->k) || run->k < 1)
		return store_fail(s, -EINVAL,
		                  "run: k %g: expected a finite quick-return ratio of 1 "
		                  "or more",
		                  run->k);
	if (run->reps_planned < 1 || run->reps_planned > INT32_MAX)
		return store_fail(s, -EINVAL, "run: %u repetitions planned", run->reps_planned);
	if (!(isnan(run->tare_s) || store_is_positive(run->tare_s)) ||
	    !(isnan(run->settle_s) || (isfinite(run->settle_s) && run->settle_s >= 0)) ||
	    !(isnan(run->measure_s) || store_is_positive(run->measure_s)))
		return store_fail(s, -EINVAL,
		                  "run: durations tare %g s, settle %g s, measure %g s: "
		                  "expected > 0, >= 0, > 0 (or unknown)",
		                  run->tare_s, run->settle_s, run->measure_s);
	if ((unsigned)run->state >= WB_STORE_RUN_STATE_MAX)
		return store_fail(s, -EINVAL, "run: unknown state %d", (int)run->state);
	if (needs_reason(run->state) && !store_nonempty(run->state_reason))
		return store_fail(s, -EINVAL, "run: a run %s needs a reason",
		                  state_names[run->state]);
	return 0;
}

/* The parents (ST_RUN_PARENTS: the first four of values) exist. */
static int run_parents(wb_store *s, const struct wb_store_run *run,
                       const struct store_value *values)
{
	static const char *const what[] = { "wing", "mechanism", "calibration", "rig" };
	const int64_t ids[] = { run->wing_id, run->mechanism_id, run->calibration_id, run->rig_id };
	sqlite3_stmt *st;
	int r = store_stmt(s, ST_RUN_PARENTS, values, 4, &st);

	if (r < 0)
		return r;
	r = store_step_row(s, st, "run");
	if (r == 0)
		r = store_fail(s, -EIO, "run: no answer about its wing");
	for (int i = 0; r > 0 && i < 4; i++)
		if (!sqlite3_column_int(st, i))
			r = store_fail(s, -ENOENT, "run: no %s %" PRId64, what[i], ids[i]);
	sqlite3_reset(st);
	return r < 0 ? r : 0;
}

static int run_add(wb_store *s, const struct wb_store_run *run, int64_t *ret_run_id)
{
	int64_t id = 0;
	int r = run_check(s, run);

	if (r < 0)
		return r;
	const struct store_value v[] = {
		sv_int(run->wing_id),
		sv_id(run->mechanism_id),
		sv_int(run->calibration_id),
		sv_int(run->rig_id),
		sv_real(run->freq_hz),
		sv_real(run->amplitude_deg),
		sv_real(run->k),
		sv_int(run->reps_planned),
		sv_real(run->tare_s),
		sv_real(run->settle_s),
		sv_real(run->measure_s),
		sv_text(run->operator_name),
		sv_text(state_names[run->state]),
		sv_text(run->state_reason),
		sv_int(run->queued_at_ns ? run->queued_at_ns : store_now_ns()),
		sv_id(run->started_at_ns),
		sv_id(run->ended_at_ns),
		sv_text(source_names[run->source]),
	};

	r = store_op_begin(s);
	if (r < 0)
		return r;
	r = run_parents(s, run, v);
	if (r == 0)
		r = store_write(s, ST_RUN_ADD, v, sizeof(v) / sizeof(v[0]), "adding a run");
	if (r == 0)
		id = sqlite3_last_insert_rowid(s->db);
	r = store_op_end(s, r);
	if (r == 0)
		*ret_run_id = id;
	return r;
}

int wb_store_run_add(wb_store *s, const struct wb_store_run *run, int64_t *ret_run_id,
                     wb_error *ret_err)
{
	return store_done(s, run_add(s, run, ret_run_id), ret_err);
}

static int run_set_state(wb_store *s, int64_t run_id, enum wb_store_run_state state,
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
	const char *from_names[2] = { NULL, NULL };
	sqlite3_stmt *st;
	int r;

	if ((unsigned)state >= WB_STORE_RUN_STATE_MAX)
		return store_fail(s, -EINVAL, "run %" PRId64 ": unknown state %d", run_id,
		                  (int)state);
	if (needs_reason(state) && !store_nonempty(why))
		return store_fail(s, -EINVAL, "run %" PRId64 ": a run %s needs a reason", run_id,
		                  state_names[state]);
	for (int i = 0; i < 2; i++) {
		int f = from[state][i] >= 0 ? from[state][i] : from[state][0];
		if (f >= 0)
			from_names[i] = state_names[f];
	}
	r = store_op_begin(s);
	if (r < 0)
		return r;
	r = store_write(s, ST_RUN_SET_STATE,
	                VALUES(sv_int(run_id), sv_text(state_names[state]), sv_text(why),
	                       sv_int(store_now_ns()), sv_text(from_names[0]),
	                       sv_text(from_names[1])),
	                "changing the run's state");
	if (r == 0 && sqlite3_changes(s->db) == 0) {
		r = store_row_by_id(s, ST_RUN_STATE, run_id, "run", &st);
		if (r == 0) {
			r = store_fail(s, -EPERM, "run %" PRId64 " is %s: it cannot become %s",
			               run_id, (const char *)sqlite3_column_text(st, 0),
			               state_names[state]);
			sqlite3_reset(st);
		}
	}
	return store_op_end(s, r);
}

int wb_store_run_set_state(wb_store *s, int64_t run_id, enum wb_store_run_state state,
                           const char *why, wb_error *ret_err)
{
	return store_done(s, run_set_state(s, run_id, state, why), ret_err);
}

/* The run on st's row (RUN_COLUMNS); strings point into the row. */
static int run_from_row(wb_store *s, sqlite3_stmt *st, struct wb_store_run *ret)
{
	struct wb_store_run run = { 0 };
	const char *state = NULL, *source = NULL;

	store_read(s, st, 0,
	           COLUMNS(sc_i64(&run.id), sc_i64(&run.wing_id), sc_i64(&run.mechanism_id),
	                   sc_i64(&run.calibration_id), sc_i64(&run.rig_id), sc_real(&run.freq_hz),
	                   sc_real(&run.amplitude_deg), sc_real(&run.k), sc_uint(&run.reps_planned),
	                   sc_real(&run.tare_s), sc_real(&run.settle_s), sc_real(&run.measure_s),
	                   sc_text(&run.operator_name), sc_text(&state), sc_text(&run.state_reason),
	                   sc_i64(&run.queued_at_ns), sc_i64(&run.started_at_ns),
	                   sc_i64(&run.ended_at_ns), sc_uint(&run.reps_recorded),
	                   sc_text(&run.layout), sc_real(&run.inner_mm), sc_real(&run.outer_mm),
	                   sc_real(&run.mass_g), sc_text(&source)));
	if (wb_store_run_state_from_name(state, &run.state) < 0)
		return store_fail(s, -EBADMSG, "run %" PRId64 ": unknown state \"%s\"", run.id,
		                  state ? state : "(null)");
	if (wb_store_source_from_name(source, &run.source) < 0)
		return store_fail(s, -EBADMSG, "run %" PRId64 ": unknown source \"%s\"", run.id,
		                  source ? source : "(null)");
	*ret = run;
	return 0;
}

void wb_store_run_clear(struct wb_store_run *run)
{
	if (!run)
		return;
	FREE_ALL(run->operator_name, run->state_reason, run->layout);
	memset(run, 0, sizeof(*run));
}

/* The run on ST_RUN_GET's row, its strings copied, into
 * *(struct wb_store_run *). */
static int run_copy_from_row(wb_store *s, sqlite3_stmt *st, void *ret)
{
	struct wb_store_run run;
	int r = run_from_row(s, st, &run);

	if (r < 0)
		return r;
	run.operator_name = run.state_reason = run.layout = NULL;
	if (!store_column_dup(st, 12, &run.operator_name) ||
	    !store_column_dup(st, 14, &run.state_reason) ||
	    !store_column_dup(st, 19, &run.layout)) {
		wb_store_run_clear(&run);
		return store_fail(s, -ENOMEM, "out of memory");
	}
	*(struct wb_store_run *)ret = run;
	return 0;
}

int wb_store_run_get(wb_store *s, int64_t run_id, struct wb_store_run *ret, wb_error *ret_err)
{
	return store_done(s, store_get_by_id(s, ST_RUN_GET, run_id, "run", run_copy_from_row, ret),
	                  ret_err);
}

int store_run_exists(wb_store *s, int64_t run_id)
{
	return store_get_by_id(s, ST_RUN_EXISTS, run_id, "run", NULL, NULL);
}

void store_filter_values(const struct wb_store_run_filter *f, struct store_value first,
                         struct store_value ret[STORE_FILTER_VALUES])
{
	static const struct wb_store_run_filter all = { 0 };

	if (!f)
		f = &all;
	const struct store_value v[STORE_FILTER_VALUES] = {
		first,
		sv_real(WB_STORE_REL_TOL),
		sv_text(f->layout),
		sv_opt(f->inner_mm),
		sv_opt(f->outer_mm),
		sv_opt(f->amplitude_deg),
		sv_opt(f->k),
		sv_id(f->no_sim ? 1 : 0),
	};
	memcpy(ret, v, sizeof(v));
}

static int runs_list(wb_store *s, const struct wb_store_run_filter *filter, wb_store_run_fn fn,
                     void *userdata)
{
	struct store_value v[STORE_FILTER_VALUES];
	struct wb_store_run run;
	sqlite3_stmt *st;
	int r, rc;

	if (!fn)
		return store_fail(s, -EINVAL, "runs: no callback");
	store_filter_values(filter, sv_opt(filter ? filter->freq_hz : 0), v);
	r = store_stmt(s, ST_RUNS_LIST, v, STORE_FILTER_VALUES, &st);
	if (r < 0)
		return r;
	while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
		r = run_from_row(s, st, &run);
		if (r < 0)
			break;
		if (filter && filter->states && !(filter->states & (1u << run.state)))
			continue;
		r = fn(&run, userdata);
		if (r < 0) {
			store_stopped(s, r, "listing runs");
			break;
		}
	}
	if (r >= 0 && rc != SQLITE_DONE)
		r = store_fail_sqlite(s, rc, "listing runs");
	sqlite3_reset(st);
	return r < 0 ? r : 0;
}

int wb_store_runs_list(wb_store *s, const struct wb_store_run_filter *filter, wb_store_run_fn fn,
                       void *userdata, wb_error *ret_err)
{
	return store_done(s, runs_list(s, filter, fn, userdata), ret_err);
}

/* ---- repetitions -------------------------------------------------------- */

static bool is_sha256_hex(const char *h)
{
	for (size_t i = 0; i < WB_SHA256_HEX_SIZE - 1; i++)
		if (!((h[i] >= '0' && h[i] <= '9') || (h[i] >= 'a' && h[i] <= 'f')))
			return false;
	return h[WB_SHA256_HEX_SIZE - 1] == '\0';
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

static int rep_check(wb_store *s, int64_t run_id, const struct wb_store_rep *rep)
{
	if (!rep || rep->rep < 1 || rep->rep > INT32_MAX)
		return store_fail(s, -EINVAL, "run %" PRId64 ": repetition index must be 1 or more",
		                  run_id);
	if (!is_relative_path(rep->trace_path))
		return store_fail(s, -EINVAL,
		                  "run %" PRId64 ", repetition %u: trace path \"%s\" "
		                  "is not relative to the trace folder",
		                  run_id, rep->rep, rep->trace_path ? rep->trace_path : "(null)");
	if (!is_sha256_hex(rep->sha256_hex))
		return store_fail(s, -EINVAL,
		                  "run %" PRId64 ", repetition %u: SHA-256 must be 64 "
		                  "lowercase hexadecimal digits",
		                  run_id, rep->rep);
	if (rep->samples > INT64_MAX || rep->saturated_samples > INT64_MAX ||
	    rep->overruns > INT64_MAX)
		return store_fail(s, -EINVAL, "run %" PRId64 ", repetition %u: counts out of range",
		                  run_id, rep->rep);
	if (!(isnan(rep->measured_freq_hz) || rep->measured_freq_hz == 0 ||
	      store_is_positive(rep->measured_freq_hz)))
		return store_fail(s, -EINVAL,
		                  "run %" PRId64 ", repetition %u: measured frequency "
		                  "%g Hz",
		                  run_id, rep->rep, rep->measured_freq_hz);
	for (int i = 0; i < 6; i++)
		if (!store_is_finite_or_nan(rep->bias_v[i]))
			return store_fail(s, -EINVAL,
			                  "run %" PRId64 ", repetition %u: bias of SG%d "
			                  "is %g",
			                  run_id, rep->rep, i, rep->bias_v[i]);
	return 0;
}

/* The INSERT: a missing run is the foreign key's refusal. */
static int rep_insert(wb_store *s, int64_t run_id, const struct wb_store_rep *rep)
{
	const double *b = rep->bias_v;
	sqlite3_stmt *st;
	int rc, r = store_stmt(s, ST_REP_ADD,
	                       VALUES(sv_int(run_id), sv_int(rep->rep), sv_text(rep->trace_path),
	                              sv_text(rep->sha256_hex), sv_int((int64_t)rep->samples),
	                              sv_opt(rep->measured_freq_hz), sv_real(b[0]), sv_real(b[1]),
	                              sv_real(b[2]), sv_real(b[3]), sv_real(b[4]), sv_real(b[5]),
	                              sv_int((int64_t)rep->saturated_samples),
	                              sv_int((int64_t)rep->overruns), sv_text(rep->source_name),
	                              sv_int(rep->recorded_at_ns ? rep->recorded_at_ns
	                                                         : store_now_ns())),
	                       &st);

	if (r < 0)
		return r;
	rc = sqlite3_step(st);
	sqlite3_reset(st);
	if (rc == SQLITE_CONSTRAINT_FOREIGNKEY)
		return store_fail(s, -ENOENT, "run %" PRId64 ", repetition %u: no such run", run_id,
		                  rep->rep);
	if (rc != SQLITE_DONE)
		return store_fail_sqlite(s, rc, "run %" PRId64 ", repetition %u", run_id, rep->rep);
	return 0;
}

static int rep_add(wb_store *s, int64_t run_id, const struct wb_store_rep *rep)
{
	sqlite3_stmt *st;
	int r = rep_check(s, run_id, rep);

	if (r < 0)
		return r;
	r = store_op_begin(s);
	if (r < 0)
		return r;
	r = rep_insert(s, run_id, rep);
	/* Only now: the foreign key, not this look-up, finds a missing run. */
	if (r == 0)
		r = store_row_by_id(s, ST_REP_PLANNED, run_id, "run", &st);
	if (r == 0) {
		int64_t planned = sqlite3_column_int64(st, 0);
		if ((uint64_t)planned < rep->rep)
			r = store_fail(s, -EINVAL,
			               "run %" PRId64 ": repetition %u of %" PRId64 " planned",
			               run_id, rep->rep, planned);
		sqlite3_reset(st);
	}
	return store_op_end(s, r);
}

int wb_store_rep_add(wb_store *s, int64_t run_id, const struct wb_store_rep *rep, wb_error *ret_err)
{
	return store_done(s, rep_add(s, run_id, rep), ret_err);
}

struct wb_store_rep *wb_store_reps_free(struct wb_store_rep *reps, size_t n)
{
	for (size_t i = 0; reps && i < n; i++)
		FREE_ALL(reps[i].trace_path, reps[i].source_name);
	free(reps);
	return NULL;
}

/* The repetition on st's row (ST_REPS_GET) into *p, zeroed first. */
static int rep_from_row(wb_store *s, sqlite3_stmt *st, int64_t run_id, struct wb_store_rep *p)
{
	double *b = p->bias_v;
	const char *sha = NULL;
	int r;

	memset(p, 0, sizeof(*p));
	r = store_read(s, st, 0,
	               COLUMNS(sc_uint(&p->rep), sc_dup(&p->trace_path), sc_text(&sha),
	                       sc_u64(&p->samples), sc_real(&p->measured_freq_hz), sc_real(&b[0]),
	                       sc_real(&b[1]), sc_real(&b[2]), sc_real(&b[3]), sc_real(&b[4]),
	                       sc_real(&b[5]), sc_u64(&p->saturated_samples), sc_u64(&p->overruns),
	                       sc_dup(&p->source_name), sc_i64(&p->recorded_at_ns)));
	if (r == 0 && !store_is_digest(sha))
		r = store_fail(s, -EBADMSG, "run %" PRId64 ", repetition %u: bad digest", run_id,
		               p->rep);
	if (r == 0)
		memcpy(p->sha256_hex, sha, WB_SHA256_HEX_SIZE);
	return r;
}

static int reps_get(wb_store *s, int64_t run_id, struct wb_store_rep **ret_reps, size_t *ret_n)
{
	struct wb_store_rep *reps = NULL;
	size_t n = 0, cap = 0;
	sqlite3_stmt *st;
	int r, rc = SQLITE_DONE;

	r = store_run_exists(s, run_id);
	if (r < 0)
		return r;
	r = store_stmt(s, ST_REPS_GET, VALUES(sv_int(run_id)), &st);
	if (r < 0)
		return r;
	while (r == 0 && (rc = sqlite3_step(st)) == SQLITE_ROW) {
		if (!store_grow(&reps, &cap, n, 16, sizeof(*reps)))
			r = store_fail(s, -ENOMEM, "out of memory");
		else
			r = rep_from_row(s, st, run_id, &reps[n++]);
	}
	if (r == 0 && rc != SQLITE_DONE)
		r = store_fail_sqlite(s, rc, "run %" PRId64 ": repetitions", run_id);
	sqlite3_reset(st);
	if (r < 0) {
		wb_store_reps_free(reps, n);
		return r;
	}
	*ret_reps = reps;
	*ret_n = n;
	return 0;
}

int wb_store_reps_get(wb_store *s, int64_t run_id, struct wb_store_rep **ret_reps, size_t *ret_n,
                      wb_error *ret_err)
{
	return store_done(s, reps_get(s, run_id, ret_reps, ret_n), ret_err);
}
