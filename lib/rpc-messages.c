/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * The control protocol's methods (schemas/protocol.md): their params,
 * decoded and checked for the daemon; their results and the daemon's
 * notifications, built for the daemon and decoded for a client. Params
 * are strict (an unknown member is refused, EINVAL), what a client reads
 * is lenient about members it does not know (a newer daemon may add
 * some) and strict about the types of those it does (EBADMSG).
 */
#include "rpc.h"

#include <errno.h>
#include <inttypes.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "json.h"
#include "number.h"
#include "results-json.h"
#include "rpc-private.h"

enum { OPTIONAL = 0, REQUIRED = 1 };

/* ---- reading members -------------------------------------------------- */

/* A member decoded: who is reading (the daemon, params: EINVAL; a client,
 * a result: EBADMSG) and where. */
struct reader {
	const json_t *o; /* an object, or NULL: none given */
	int code;
	wb_error *e;
};

static int wrong(const struct reader *rd, const char *field, const char *what, const json_t *v)
{
	char d[RPC_DESCRIBE_MAX];

	if (!v)
		return rpc_fail(rd->e, rd->code, field, "missing: expected %s", what);
	return rpc_fail(rd->e, rd->code, field, "expected %s, got %s", what, rpc_describe(v, d));
}

/* The member key: 0 and *ret NULL when it is absent and optional. */
static int member(const struct reader *rd, const char *key, int required, const char *what,
                  const json_t **ret)
{
	*ret = rd->o ? json_object_get(rd->o, key) : NULL;
	if (!*ret && required)
		return wrong(rd, key, what, NULL);
	return 0;
}

static const char *fmt_num(double x, char buf[WB_NUMBER_MAX])
{
	if (wb_number_format(x, buf, WB_NUMBER_MAX) < 0)
		snprintf(buf, WB_NUMBER_MAX, "%g", x);
	return buf;
}

/* A number into *ret (untouched when absent); *ret_has whether given. */
static int get_number(const struct reader *rd, const char *key, int required, const char *what,
                      bool *ret_has, double *ret)
{
	const json_t *v;
	int r = member(rd, key, required, what, &v);

	if (r < 0)
		return r;
	if (ret_has)
		*ret_has = v != NULL;
	if (!v)
		return 0;
	if (!json_is_number(v))
		return wrong(rd, key, what, v);
	*ret = json_number_value(v);
	return 0;
}

/* A number or null (NaN), as the daemon writes what is not known. */
static int get_number_or_null(const struct reader *rd, const char *key, int required, double *ret)
{
	const json_t *v;
	int r = member(rd, key, required, "a number or null", &v);

	if (r < 0 || !v)
		return r;
	if (json_is_null(v)) {
		*ret = (double)NAN;
		return 0;
	}
	if (!json_is_number(v))
		return wrong(rd, key, "a number or null", v);
	*ret = json_number_value(v);
	return 0;
}

/* An integer in [lo, hi] (a real is refused, 1.0 too). */
static int get_integer(const struct reader *rd, const char *key, int required, const char *what,
                       json_int_t lo, json_int_t hi, bool *ret_has, json_int_t *ret)
{
	const json_t *v;
	int r = member(rd, key, required, what, &v);

	if (r < 0)
		return r;
	if (ret_has)
		*ret_has = v != NULL;
	if (!v)
		return 0;
	if (!json_is_integer(v) || json_integer_value(v) < lo || json_integer_value(v) > hi)
		return wrong(rd, key, what, v);
	*ret = json_integer_value(v);
	return 0;
}

/* A string without a NUL (*ret points into the object); with null_ok, null
 * is NULL. */
static int get_string(const struct reader *rd, const char *key, int required, bool null_ok,
                      const char *what, const char **ret)
{
	const json_t *v;
	int r = member(rd, key, required, what, &v);

	if (r < 0 || !v)
		return r;
	if (null_ok && json_is_null(v)) {
		*ret = NULL;
		return 0;
	}
	if (!json_is_string(v))
		return wrong(rd, key, what, v);
	if (rpc_string_has_nul(v))
		return rpc_fail(rd->e, rd->code, key,
		                "expected %s, got a string with a NUL (\\u0000)", what);
	*ret = json_string_value(v);
	return 0;
}

static int get_bool(const struct reader *rd, const char *key, int required, bool *ret)
{
	const json_t *v;
	int r = member(rd, key, required, "true or false", &v);

	if (r < 0 || !v)
		return r;
	if (!json_is_boolean(v))
		return wrong(rd, key, "true or false", v);
	*ret = json_is_true(v);
	return 0;
}

/* A count, an integer >= 0. */
static int get_count(const struct reader *rd, const char *key, int required, uint64_t *ret)
{
	json_int_t x;
	bool has;
	int r = get_integer(rd, key, required, "a count, an integer from 0", 0, INT64_MAX, &has,
	                    &x);

	if (r == 0 && has)
		*ret = (uint64_t)x;
	return r;
}

static int get_unsigned(const struct reader *rd, const char *key, int required, const char *what,
                        unsigned lo, unsigned hi, bool *ret_has, unsigned *ret)
{
	json_int_t x;
	bool has;
	int r = get_integer(rd, key, required, what, lo, hi, &has, &x);

	if (r == 0 && has)
		*ret = (unsigned)x;
	if (r == 0 && ret_has)
		*ret_has = has;
	return r;
}

static int get_id(const struct reader *rd, const char *key, int required, bool *ret_has,
                  int64_t *ret)
{
	json_int_t x;
	bool has;
	int r = get_integer(rd, key, required, "a run id, an integer from 1", 1, INT64_MAX, &has,
	                    &x);

	if (r == 0 && has)
		*ret = x;
	if (r == 0 && ret_has)
		*ret_has = has;
	return r;
}

/* The params of method: an object or nothing, every member one of names. */
static int params_reader(const json_t *params, const char *method, const char *const *names,
                         struct reader *rd, wb_error *e)
{
	char d[RPC_DESCRIBE_MAX];
	const char *key;
	json_t *v;

	rd->o = params;
	rd->code = EINVAL;
	rd->e = e;
	if (!params)
		return 0;
	if (!json_is_object(params))
		return rpc_fail(e, EINVAL, "params",
		                "expected the parameters by name, an object, got %s",
		                rpc_describe(params, d));
	json_object_foreach ((json_t *)params, key, v) {
		const char *const *n = names;
		while (*n && strcmp(*n, key) != 0)
			n++;
		if (!*n && !method)
			return rpc_fail(e, EINVAL, rpc_key_field(key),
			                "not a parameter: this method takes none");
		if (!*n)
			return rpc_fail(e, EINVAL, rpc_key_field(key), "not a parameter of %s",
			                method);
	}
	return 0;
}

/* A result or notification a client reads, what (NULL: a member, which
 * nest() names), an object. */
static int result_reader(const json_t *o, const char *what, struct reader *rd, wb_error *e)
{
	char d[RPC_DESCRIBE_MAX];

	rd->o = o;
	rd->code = EBADMSG;
	rd->e = e;
	if (!json_is_object(o))
		return rpc_fail(e, EBADMSG, NULL, "%s%sexpected an object, got %s",
		                what ? what : "", what ? ": " : "", rpc_describe(o, d));
	return 0;
}

/* Puts the member name before e's field when r failed: "daemon" + "pid"
 * is "daemon.pid", "daemon" + "" is "daemon". Returns r. */
static int nest(wb_error *e, const char *name, int r)
{
	char f[2 * WB_ERROR_FIELD_MAX];
	size_t n;

	if (e && r < 0) {
		n = (size_t)snprintf(f, sizeof(f), "%s%s%s", name, e->field[0] ? "." : "",
		                     e->field);
		n = n < sizeof(e->field) ? n : sizeof(e->field) - 1;
		memcpy(e->field, f, n);
		e->field[n] = 0;
	}
	return r;
}

/* ---- run.start -------------------------------------------------------- */

static const char *const run_start_names[] = {
	"wing", "veins_mm", "wing_mass_g", "freq_hz",   "amplitude_deg", "k",
	"reps", "tare_s",   "settle_s",    "measure_s", "operator",      NULL,
};

/* An array element as a number: field "key[i]". */
static int element_number(const struct reader *rd, const char *key, const json_t *a, size_t i,
                          const char *what, double *ret)
{
	char field[WB_ERROR_FIELD_MAX];
	const json_t *v = json_array_get(a, i);

	if (json_is_number(v)) {
		*ret = json_number_value(v);
		return 0;
	}
	snprintf(field, sizeof(field), "%s[%zu]", key, i);
	return wrong(rd, field, what, v);
}

/* An optional duration in s, in (lo, hi] or [lo, hi]. */
static int get_duration(const struct reader *rd, const char *key, double lo, bool lo_open,
                        double hi, bool *ret_has, double *ret)
{
	char a[WB_NUMBER_MAX];
	double x = 0;
	int r = get_number(rd, key, OPTIONAL, "a number of seconds", ret_has, &x);

	if (r < 0 || !*ret_has)
		return r;
	if (!isfinite(x) || (lo_open ? !(x > lo) : !(x >= lo)) || !(x <= hi))
		return rpc_fail(rd->e, EINVAL, key,
		                "expected a number %s %g s, at most %g s, got %s",
		                lo_open ? "above" : "of at least", lo, hi, fmt_num(x, a));
	*ret = x;
	return 0;
}

static int check_operator(const struct reader *rd, const char *name)
{
	size_t n = strlen(name);

	if (n == 0 || n > WB_RPC_OPERATOR_MAX)
		return rpc_fail(rd->e, EINVAL, "operator",
		                "expected a name of 1 to %d bytes, got %zu bytes",
		                WB_RPC_OPERATOR_MAX, n);
	for (const unsigned char *c = (const unsigned char *)name; *c; c++)
		if (*c < 0x20 || *c == 0x7f)
			return rpc_fail(rd->e, EINVAL, "operator",
			                "expected a name without control characters, got one at byte %zu",
			                (size_t)(c - (const unsigned char *)name) + 1);
	return 0;
}

static int run_start_freqs(const struct reader *rd, struct wb_rpc_run_start *rs)
{
	const json_t *f;
	int r = member(rd, "freq_hz", REQUIRED, "a frequency in Hz, or an array of them", &f);

	if (r < 0)
		return r;
	if (json_is_number(f)) {
		rs->nfreq = 1;
		rs->freq_hz[0] = json_number_value(f);
		return 0;
	}
	if (!json_is_array(f))
		return wrong(rd, "freq_hz", "a frequency in Hz, or an array of them", f);
	if (json_array_size(f) < 1 || json_array_size(f) > WB_RPC_SWEEP_MAX)
		return rpc_fail(rd->e, EINVAL, "freq_hz", "expected 1 to %d frequencies, got %zu",
		                WB_RPC_SWEEP_MAX, json_array_size(f));
	rs->nfreq = json_array_size(f);
	for (size_t i = 0; i < rs->nfreq; i++) {
		r = element_number(rd, "freq_hz", f, i, "a frequency in Hz", &rs->freq_hz[i]);
		if (r < 0)
			return r;
	}
	return 0;
}

static int run_start_veins(const struct reader *rd, struct wb_rpc_run_start *rs)
{
	const char *what = "[inner, outer], two vein diameters in mm";
	const json_t *v;
	int r = member(rd, "veins_mm", REQUIRED, what, &v);

	if (r < 0)
		return r;
	if (!json_is_array(v) || json_array_size(v) != 2)
		return json_is_array(v)
		               ? rpc_fail(rd->e, EINVAL, "veins_mm", "expected %s, got %zu values",
		                          what, json_array_size(v))
		               : wrong(rd, "veins_mm", what, v);
	r = element_number(rd, "veins_mm", v, 0, "a diameter in mm", &rs->run.inner_mm);
	if (r < 0)
		return r;
	return element_number(rd, "veins_mm", v, 1, "a diameter in mm", &rs->run.outer_mm);
}

int wb_rpc_run_start_decode(const json_t *params, struct wb_rpc_run_start *ret, wb_error *ret_err)
{
	struct wb_rpc_run_start rs;
	struct reader rd;
	bool has;
	int r;

	memset(&rs, 0, sizeof(rs));
	rs.run.mass_g = (double)NAN;
	r = params_reader(params, "run.start", run_start_names, &rd, ret_err);
	if (r < 0)
		return r;
	if ((r = get_string(&rd, "wing", REQUIRED, false, "a wing layout such as \"Wing8235\"",
	                    &rs.run.wing)) < 0 ||
	    (r = run_start_veins(&rd, &rs)) < 0 ||
	    (r = get_number(&rd, "wing_mass_g", OPTIONAL, "a mass in g", &has, &rs.run.mass_g)) <
	            0 ||
	    (r = run_start_freqs(&rd, &rs)) < 0 ||
	    (r = get_number(&rd, "amplitude_deg", REQUIRED, "an amplitude in degrees", NULL,
	                    &rs.run.amplitude_deg)) < 0 ||
	    (r = get_number(&rd, "k", REQUIRED, "a quick-return ratio", NULL, &rs.run.k)) < 0 ||
	    (r = get_unsigned(&rd, "reps", OPTIONAL, "a number of repetitions from 1 to 1000", 1,
	                      1000, &rs.has_reps, &rs.reps)) < 0 ||
	    (r = get_duration(&rd, "tare_s", 0, true, 60, &rs.has_tare_s, &rs.tare_s)) < 0 ||
	    (r = get_duration(&rd, "settle_s", 0, false, 600, &rs.has_settle_s, &rs.settle_s)) <
	            0 ||
	    (r = get_duration(&rd, "measure_s", 0, true, 3600, &rs.has_measure_s, &rs.measure_s)) <
	            0 ||
	    (r = get_string(&rd, "operator", OPTIONAL, false, "a name", &rs.run.operator_name)) < 0)
		return r;
	if (rs.run.operator_name && (r = check_operator(&rd, rs.run.operator_name)) < 0)
		return r;
	/* The one check of a run's parameters, with each frequency. */
	const json_t *f = json_object_get(params, "freq_hz");
	for (size_t i = 0; i < rs.nfreq; i++) {
		rs.run.freq_hz = rs.freq_hz[i];
		r = wb_run_params_check(&rs.run, ret_err);
		if (r < 0) {
			if (ret_err && json_is_array(f) && strcmp(ret_err->field, "freq_hz") == 0)
				snprintf(ret_err->field, sizeof(ret_err->field), "freq_hz[%zu]", i);
			return r;
		}
	}
	rs.run.freq_hz = rs.freq_hz[0];
	*ret = rs;
	return 0;
}

/* ---- run.stop, run.get, subscribe, the others ------------------------- */

static const char *const run_names[] = { "run", NULL };

static int run_ref_decode(const json_t *params, const char *method, int required,
                          struct wb_rpc_run_ref *ret, wb_error *e)
{
	struct wb_rpc_run_ref ref = { 0 };
	struct reader rd;
	int r = params_reader(params, method, run_names, &rd, e);

	if (r == 0)
		r = get_id(&rd, "run", required, &ref.has_run, &ref.run);
	if (r == 0)
		*ret = ref;
	return r;
}

int wb_rpc_run_stop_decode(const json_t *params, struct wb_rpc_run_ref *ret, wb_error *ret_err)
{
	return run_ref_decode(params, "run.stop", OPTIONAL, ret, ret_err);
}

int wb_rpc_run_get_decode(const json_t *params, struct wb_rpc_run_ref *ret, wb_error *ret_err)
{
	return run_ref_decode(params, "run.get", REQUIRED, ret, ret_err);
}

int wb_rpc_subscribe_decode(const json_t *params, struct wb_rpc_subscribe *ret, wb_error *ret_err)
{
	static const char *const names[] = { "live", "rate_hz", NULL };
	struct wb_rpc_subscribe s = { .live = true, .rate_hz = 25 };
	struct reader rd;
	char a[WB_NUMBER_MAX];
	int r = params_reader(params, "subscribe", names, &rd, ret_err);

	if (r == 0)
		r = get_bool(&rd, "live", OPTIONAL, &s.live);
	if (r == 0)
		r = get_number(&rd, "rate_hz", OPTIONAL, "a rate in Hz", NULL, &s.rate_hz);
	if (r == 0 && !(s.rate_hz >= 1 && s.rate_hz <= 100))
		r = rpc_fail(ret_err, EINVAL, "rate_hz", "expected a rate from 1 to 100 Hz, got %s",
		             fmt_num(s.rate_hz, a));
	if (r == 0)
		*ret = s;
	return r;
}

int wb_rpc_no_params_decode(const json_t *params, wb_error *ret_err)
{
	static const char *const none[] = { NULL };
	struct reader rd;

	return params_reader(params, NULL, none, &rd, ret_err);
}

/* ---- building --------------------------------------------------------- */

/* An integer from a count (there are no negative counts; beyond 2^63 - 1
 * it stays there). */
static json_t *json_count(uint64_t n)
{
	return json_integer(n > INT64_MAX ? INT64_MAX : (json_int_t)n);
}

/* o, or NULL (o freed) when bad. */
static json_t *finish(json_t *o, int bad)
{
	if (bad || !o) {
		json_decref(o);
		return NULL;
	}
	return o;
}

/* What status's run and rep.progress share, after the run's id. */
static int progress_members(json_t *o, const struct wb_rpc_progress *p)
{
	int bad = 0;

	bad |= json_object_set_new(o, "rep", json_integer(p->rep));
	bad |= json_object_set_new(o, "reps", json_integer(p->reps));
	bad |= json_object_set_new(o, "phase", wb_json_text(wb_rpc_phase_name(p->phase)));
	bad |= json_object_set_new(o, "progress", wb_json_real(p->progress));
	bad |= json_object_set_new(o, "measured_freq_hz", wb_json_real(p->measured_freq_hz));
	bad |= json_object_set_new(o, "saturated_samples", json_count(p->saturated_samples));
	bad |= json_object_set_new(o, "overruns", json_count(p->overruns));
	return bad;
}

json_t *wb_rpc_status_json(const struct wb_rpc_status *s)
{
	json_t *o = json_object(), *daemon = json_object(), *source = json_object(),
	       *queue = json_array(), *run = NULL;
	int bad = !o || !daemon || !source || !queue;

	bad |= json_object_set_new(source, "kind", wb_json_text(s->source_kind));
	bad |= json_object_set_new(source, "rate_hz", wb_json_real(s->rate_hz));
	bad |= json_object_set_new(daemon, "version", wb_json_text(s->version));
	bad |= json_object_set_new(daemon, "pid", json_integer(s->pid));
	bad |= json_object_set_new(daemon, "started_at", wb_json_time(s->started_at_ns));
	bad |= json_object_set_new(daemon, "source", source);
	bad |= json_object_set_new(daemon, "rig_path", wb_json_text(s->rig_path));
	bad |= json_object_set_new(o, "daemon", daemon);
	if (s->has_run) {
		run = json_object();
		bad |= !run;
		bad |= json_object_set_new(run, "id", json_integer(s->run.run));
		bad |= json_object_set_new(run, "state",
		                           wb_json_text(wb_store_run_state_name(s->run.state)));
		bad |= progress_members(run, &s->run);
	}
	bad |= json_object_set_new(o, "run", run ? run : json_null());
	for (size_t i = 0; i < s->queue_len; i++)
		bad |= json_array_append_new(queue, json_integer(s->queue[i]));
	bad |= json_object_set_new(o, "queue", queue);
	bad |= json_object_set_new(o, "results_pending", json_boolean(s->results_pending));
	bad |= json_object_set_new(o, "results_pending_runs", json_count(s->results_pending_runs));
	bad |= json_object_set_new(o, "clients", json_integer(s->clients));
	bad |= json_object_set_new(o, "notifications_dropped",
	                           json_count(s->notifications_dropped));
	return finish(o, bad);
}

json_t *wb_rpc_runs_json(const int64_t *ids, size_t n)
{
	json_t *o = json_object(), *a = json_array();
	int bad = !o || !a;

	for (size_t i = 0; i < n; i++)
		bad |= json_array_append_new(a, json_integer(ids[i]));
	bad |= json_object_set_new(o, "runs", a);
	return finish(o, bad);
}

json_t *wb_rpc_run_stop_json(int64_t run, enum wb_store_run_state state)
{
	json_t *o = json_object();
	int bad = !o;

	bad |= json_object_set_new(o, "run", json_integer(run));
	bad |= json_object_set_new(o, "state", wb_json_text(wb_store_run_state_name(state)));
	return finish(o, bad);
}

/* One recorded repetition. */
static json_t *rep_json(const struct wb_store_rep *p)
{
	json_t *o = json_object(), *bias = json_array();
	int bad = !o || !bias;

	for (int g = 0; g < 6; g++)
		bad |= json_array_append_new(bias, wb_json_real(p->bias_v[g]));
	bad |= json_object_set_new(o, "rep", json_integer(p->rep));
	bad |= json_object_set_new(o, "samples", json_count(p->samples));
	bad |= json_object_set_new(o, "measured_freq_hz", wb_json_real(p->measured_freq_hz));
	bad |= json_object_set_new(o, "bias_v", bias);
	bad |= json_object_set_new(o, "saturated_samples", json_count(p->saturated_samples));
	bad |= json_object_set_new(o, "overruns", json_count(p->overruns));
	bad |= json_object_set_new(o, "recorded_at", wb_json_time(p->recorded_at_ns));
	bad |= json_object_set_new(o, "trace_path", wb_json_text(p->trace_path));
	bad |= json_object_set_new(o, "sha256", wb_json_text(p->sha256_hex));
	return finish(o, bad);
}

json_t *wb_rpc_run_get_json(const struct wb_store_run *run, const struct wb_store_rep *reps,
                            size_t n, const struct wb_store_analysis_record *analysis)
{
	json_t *o = wb_run_json(run), *a = json_array();
	int bad = !o || !a;

	for (size_t i = 0; i < n; i++)
		bad |= json_array_append_new(a, rep_json(&reps[i]));
	bad |= json_object_set_new(o, "repetitions", a);
	bad |= json_object_set_new(o, "results",
	                           analysis ? wb_analysis_record_json(analysis) : json_null());
	return finish(o, bad);
}

json_t *wb_rpc_subscribed_json(bool subscribed)
{
	return json_pack("{s:b}", "subscribed", subscribed);
}

json_t *wb_rpc_notify_run_state(const struct wb_rpc_run_state *s)
{
	json_t *o = json_object();
	int bad = !o;

	bad |= json_object_set_new(o, "run", json_integer(s->run));
	bad |= json_object_set_new(o, "state", wb_json_text(wb_store_run_state_name(s->state)));
	bad |= json_object_set_new(o, "reason", wb_json_text(s->reason));
	o = finish(o, bad);
	return o ? wb_rpc_notification_new("run.state", o) : NULL;
}

json_t *wb_rpc_notify_rep_progress(const struct wb_rpc_progress *p)
{
	json_t *o = json_object();
	int bad = !o;

	bad |= json_object_set_new(o, "run", json_integer(p->run));
	bad |= progress_members(o, p);
	o = finish(o, bad);
	return o ? wb_rpc_notification_new("rep.progress", o) : NULL;
}

json_t *wb_rpc_notify_live(const struct wb_rpc_live *l)
{
	json_t *o = json_object(), *t = json_array(), *lift = json_array();
	int bad = !o || !t || !lift || l->n > WB_RPC_LIVE_MAX;

	for (size_t i = 0; !bad && i < l->n; i++) {
		bad |= json_array_append_new(t, wb_json_real(l->t_s[i]));
		bad |= json_array_append_new(lift, wb_json_real(l->lift_n[i]));
	}
	bad |= json_object_set_new(o, "run", json_integer(l->run));
	bad |= json_object_set_new(o, "rep", json_integer(l->rep));
	bad |= json_object_set_new(o, "t_s", t);
	bad |= json_object_set_new(o, "lift_n", lift);
	if (l->source_ns)
		bad |= json_object_set_new(o, "source_ns", json_integer(l->source_ns));
	o = finish(o, bad);
	return o ? wb_rpc_notification_new("live", o) : NULL;
}

json_t *wb_rpc_notify_dropped(uint64_t count)
{
	json_t *o = json_object();

	if (!o || json_object_set_new(o, "count", json_count(count)) < 0) {
		json_decref(o);
		return NULL;
	}
	return wb_rpc_notification_new("dropped", o);
}

/* ---- phases ----------------------------------------------------------- */

static const char *const phase_names[WB_RPC_PHASE_MAX] = {
	[WB_RPC_PHASE_TARE] = "tare",       [WB_RPC_PHASE_SETTLE] = "settle",
	[WB_RPC_PHASE_LOCK] = "lock",       [WB_RPC_PHASE_MEASURE] = "measure",
	[WB_RPC_PHASE_ANALYSE] = "analyse",
};

const char *wb_rpc_phase_name(enum wb_rpc_phase phase)
{
	if ((unsigned)phase >= WB_RPC_PHASE_MAX)
		return NULL;
	return phase_names[phase];
}

int wb_rpc_phase_from_name(const char *name, enum wb_rpc_phase *ret_phase)
{
	for (int p = 0; name && p < WB_RPC_PHASE_MAX; p++)
		if (strcmp(name, phase_names[p]) == 0) {
			*ret_phase = (enum wb_rpc_phase)p;
			return 0;
		}
	return -EINVAL;
}

/* ---- a client's decoding ---------------------------------------------- */

/* "2025-03-14T09:26:53Z" (wb_json_time()) or null (0). */
static int get_time(const struct reader *rd, const char *key, int64_t *ret_ns)
{
	const char *what = "a time \"YYYY-MM-DDThh:mm:ssZ\" or null";
	const char *s = NULL;
	struct tm tm;
	char tail;
	int r = get_string(rd, key, REQUIRED, true, what, &s);

	if (r < 0)
		return r;
	if (!s) {
		*ret_ns = 0;
		return 0;
	}
	memset(&tm, 0, sizeof(tm));
	if (strlen(s) != 20 ||
	    sscanf(s, "%4d-%2d-%2dT%2d:%2d:%2d%c", &tm.tm_year, &tm.tm_mon, &tm.tm_mday,
	           &tm.tm_hour, &tm.tm_min, &tm.tm_sec, &tail) != 7 ||
	    tail != 'Z' || tm.tm_mon < 1 || tm.tm_mon > 12 || tm.tm_mday < 1 || tm.tm_mday > 31 ||
	    tm.tm_hour > 23 || tm.tm_min > 59 || tm.tm_sec > 60)
		return rpc_fail(rd->e, rd->code, key, "expected %s, got \"%.24s\"", what, s);
	tm.tm_year -= 1900;
	tm.tm_mon -= 1;
	time_t t = timegm(&tm);
	/* In ns since 1970 it must fit (up to 2262). */
	if (t < 0 || (int64_t)t > INT64_MAX / 1000000000)
		return rpc_fail(rd->e, rd->code, key,
		                "expected %s from 1970 to 2262, got \"%.24s\"", what, s);
	*ret_ns = (int64_t)t * 1000000000;
	return 0;
}

static int get_state(const struct reader *rd, const char *key, enum wb_store_run_state *ret)
{
	const char *what = "a run state (queued, running, done, aborted, failed)";
	const char *s;
	int r = get_string(rd, key, REQUIRED, false, what, &s);

	if (r == 0 && wb_store_run_state_from_name(s, ret) < 0)
		r = wrong(rd, key, what, json_object_get(rd->o, key));
	return r;
}

static int progress_decode(const struct reader *rd, struct wb_rpc_progress *p)
{
	const char *what = "a phase (tare, settle, lock, measure, analyse)";
	const char *phase;
	int r;

	if ((r = get_unsigned(rd, "rep", REQUIRED, "a repetition, an integer from 1", 1, UINT_MAX,
	                      NULL, &p->rep)) < 0 ||
	    (r = get_unsigned(rd, "reps", REQUIRED, "a number of repetitions from 1", 1, UINT_MAX,
	                      NULL, &p->reps)) < 0 ||
	    (r = get_string(rd, "phase", REQUIRED, false, what, &phase)) < 0)
		return r;
	if (wb_rpc_phase_from_name(phase, &p->phase) < 0)
		return wrong(rd, "phase", what, json_object_get(rd->o, "phase"));
	if ((r = get_number_or_null(rd, "progress", REQUIRED, &p->progress)) < 0 ||
	    (r = get_number_or_null(rd, "measured_freq_hz", REQUIRED, &p->measured_freq_hz)) < 0 ||
	    (r = get_count(rd, "saturated_samples", REQUIRED, &p->saturated_samples)) < 0 ||
	    (r = get_count(rd, "overruns", REQUIRED, &p->overruns)) < 0)
		return r;
	return 0;
}

static int status_daemon(const json_t *d, struct wb_rpc_status *s, wb_error *e)
{
	struct reader rd, src;
	json_int_t pid;
	int r;

	if ((r = result_reader(d, NULL, &rd, e)) < 0)
		return r;
	if ((r = get_string(&rd, "version", REQUIRED, true, "a version", &s->version)) < 0 ||
	    (r = get_integer(&rd, "pid", REQUIRED, "a process id", 0, INT64_MAX, NULL, &pid)) < 0 ||
	    (r = get_time(&rd, "started_at", &s->started_at_ns)) < 0 ||
	    (r = get_string(&rd, "rig_path", REQUIRED, true, "a path", &s->rig_path)) < 0)
		return r;
	s->pid = pid;
	if ((r = result_reader(json_object_get(d, "source"), NULL, &src, e)) < 0 ||
	    (r = get_string(&src, "kind", REQUIRED, true, "a source kind", &s->source_kind)) < 0 ||
	    (r = get_number_or_null(&src, "rate_hz", REQUIRED, &s->rate_hz)) < 0)
		return nest(e, "source", r);
	return 0;
}

int wb_rpc_status_decode(const json_t *result, struct wb_rpc_status *ret, int64_t *queue,
                         size_t queue_max, wb_error *ret_err)
{
	struct wb_rpc_status s;
	struct reader rd, run;
	const json_t *q, *v;
	json_int_t x;
	size_t i;
	int r;

	memset(&s, 0, sizeof(s));
	if ((r = result_reader(result, "status", &rd, ret_err)) < 0)
		return r;
	if ((r = nest(ret_err, "daemon",
	              status_daemon(json_object_get(result, "daemon"), &s, ret_err))) < 0)
		return r;
	v = json_object_get(result, "run");
	if (v && !json_is_null(v)) {
		if ((r = result_reader(v, NULL, &run, ret_err)) < 0 ||
		    (r = get_id(&run, "id", REQUIRED, NULL, &s.run.run)) < 0 ||
		    (r = get_state(&run, "state", &s.run.state)) < 0 ||
		    (r = progress_decode(&run, &s.run)) < 0)
			return nest(ret_err, "run", r);
		s.has_run = true;
	}
	if ((r = member(&rd, "queue", REQUIRED, "an array of run ids", &q)) < 0)
		return r;
	if (!json_is_array(q))
		return wrong(&rd, "queue", "an array of run ids", q);
	json_array_foreach (q, i, v) {
		if (!json_is_integer(v) || (x = json_integer_value(v)) < 1) {
			char field[WB_ERROR_FIELD_MAX];
			snprintf(field, sizeof(field), "queue[%zu]", i);
			return wrong(&rd, field, "a run id, an integer from 1", v);
		}
		if (i < queue_max)
			queue[i] = x;
	}
	s.queue = queue;
	s.queue_len = json_array_size(q);
	if ((r = get_bool(&rd, "results_pending", REQUIRED, &s.results_pending)) < 0 ||
	    (r = get_count(&rd, "results_pending_runs", OPTIONAL, &s.results_pending_runs)) < 0 ||
	    (r = get_unsigned(&rd, "clients", REQUIRED, "a count, an integer from 0", 0, UINT_MAX,
	                      NULL, &s.clients)) < 0 ||
	    (r = get_count(&rd, "notifications_dropped", REQUIRED, &s.notifications_dropped)) < 0)
		return r;
	*ret = s;
	return 0;
}

int wb_rpc_runs_decode(const json_t *result, int64_t *ids, size_t max, size_t *ret_n,
                       wb_error *ret_err)
{
	struct reader rd;
	const json_t *a, *v;
	size_t i;
	int r;

	if ((r = result_reader(result, "run.start", &rd, ret_err)) < 0 ||
	    (r = member(&rd, "runs", REQUIRED, "an array of run ids", &a)) < 0)
		return r;
	if (!json_is_array(a))
		return wrong(&rd, "runs", "an array of run ids", a);
	if (json_array_size(a) < 1 || json_array_size(a) > max)
		return rpc_fail(ret_err, EBADMSG, "runs", "expected 1 to %zu run ids, got %zu", max,
		                json_array_size(a));
	json_array_foreach (a, i, v)
		if (!json_is_integer(v) || json_integer_value(v) < 1) {
			char field[WB_ERROR_FIELD_MAX];
			snprintf(field, sizeof(field), "runs[%zu]", i);
			return wrong(&rd, field, "a run id, an integer from 1", v);
		}
	json_array_foreach (a, i, v)
		ids[i] = json_integer_value(v);
	if (ret_n)
		*ret_n = json_array_size(a);
	return 0;
}

int wb_rpc_run_stop_result_decode(const json_t *result, int64_t *ret_run,
                                  enum wb_store_run_state *ret_state, wb_error *ret_err)
{
	struct reader rd;
	enum wb_store_run_state st;
	int64_t run;
	int r;

	if ((r = result_reader(result, "run.stop", &rd, ret_err)) < 0 ||
	    (r = get_id(&rd, "run", REQUIRED, NULL, &run)) < 0 ||
	    (r = get_state(&rd, "state", &st)) < 0)
		return r;
	*ret_run = run;
	*ret_state = st;
	return 0;
}

int wb_rpc_run_state_decode(const json_t *params, struct wb_rpc_run_state *ret, wb_error *ret_err)
{
	struct wb_rpc_run_state s = { 0 };
	struct reader rd;
	int r;

	if ((r = result_reader(params, "run.state", &rd, ret_err)) < 0 ||
	    (r = get_id(&rd, "run", REQUIRED, NULL, &s.run)) < 0 ||
	    (r = get_state(&rd, "state", &s.state)) < 0 ||
	    (r = get_string(&rd, "reason", OPTIONAL, true, "a reason or null", &s.reason)) < 0)
		return r;
	*ret = s;
	return 0;
}

int wb_rpc_rep_progress_decode(const json_t *params, struct wb_rpc_progress *ret, wb_error *ret_err)
{
	struct wb_rpc_progress p = { 0 };
	struct reader rd;
	int r;

	p.state = WB_STORE_RUN_RUNNING;
	if ((r = result_reader(params, "rep.progress", &rd, ret_err)) < 0 ||
	    (r = get_id(&rd, "run", REQUIRED, NULL, &p.run)) < 0 ||
	    (r = progress_decode(&rd, &p)) < 0)
		return r;
	*ret = p;
	return 0;
}

/* One of live's arrays, n values (null: NaN). */
static int live_array(const struct reader *rd, const char *key, double *out, size_t *ret_n)
{
	const char *what = "an array of 1 to 256 numbers";
	const json_t *a, *v;
	size_t i;
	int r = member(rd, key, REQUIRED, what, &a);

	if (r < 0)
		return r;
	if (!json_is_array(a) || json_array_size(a) < 1 || json_array_size(a) > WB_RPC_LIVE_MAX)
		return wrong(rd, key, what, a);
	json_array_foreach (a, i, v) {
		if (json_is_null(v)) {
			out[i] = (double)NAN;
			continue;
		}
		r = element_number(rd, key, a, i, "a number or null", &out[i]);
		if (r < 0)
			return r;
	}
	*ret_n = json_array_size(a);
	return 0;
}

int wb_rpc_live_decode(const json_t *params, struct wb_rpc_live *ret, wb_error *ret_err)
{
	struct wb_rpc_live l;
	struct reader rd;
	size_t n_lift = 0;
	int r;

	if ((r = result_reader(params, "live", &rd, ret_err)) < 0 ||
	    (r = get_id(&rd, "run", REQUIRED, NULL, &l.run)) < 0 ||
	    (r = get_unsigned(&rd, "rep", REQUIRED, "a repetition, an integer from 1", 1, UINT_MAX,
	                      NULL, &l.rep)) < 0 ||
	    (r = live_array(&rd, "t_s", l.t_s, &l.n)) < 0 ||
	    (r = live_array(&rd, "lift_n", l.lift_n, &n_lift)) < 0)
		return r;
	if (l.n != n_lift)
		return rpc_fail(ret_err, EBADMSG, "lift_n", "%zu values for %zu times", n_lift,
		                l.n);
	bool has_ns;
	json_int_t ns = 0;
	if ((r = get_integer(&rd, "source_ns", OPTIONAL, "a time in ns, an integer from 1", 1,
	                     INT64_MAX, &has_ns, &ns)) < 0)
		return r;
	l.source_ns = has_ns ? ns : 0;
	*ret = l;
	return 0;
}

int wb_rpc_dropped_decode(const json_t *params, uint64_t *ret_count, wb_error *ret_err)
{
	struct reader rd;
	uint64_t n = 0;
	int r;

	if ((r = result_reader(params, "dropped", &rd, ret_err)) < 0 ||
	    (r = get_count(&rd, "count", REQUIRED, &n)) < 0)
		return r;
	*ret_count = n;
	return 0;
}

/* ---- the daemon's own notifications ----------------------------------- */

json_t *wb_rpc_notify_rep_done(const struct wb_rpc_rep_done *d)
{
	json_t *o = json_object();
	int bad = !o;

	bad |= json_object_set_new(o, "run", json_integer(d->run));
	bad |= json_object_set_new(o, "rep", json_integer(d->rep));
	bad |= json_object_set_new(o, "reps", json_integer(d->reps));
	bad |= json_object_set_new(o, "measured_freq_hz", wb_json_real(d->measured_freq_hz));
	bad |= json_object_set_new(o, "saturated", json_count(d->saturated));
	o = finish(o, bad);
	return o ? wb_rpc_notification_new("rep.done", o) : NULL;
}

int wb_rpc_rep_done_decode(const json_t *params, struct wb_rpc_rep_done *ret, wb_error *ret_err)
{
	struct wb_rpc_rep_done d = { 0 };
	struct reader rd;
	int r;

	if ((r = result_reader(params, "rep.done", &rd, ret_err)) < 0 ||
	    (r = get_id(&rd, "run", REQUIRED, NULL, &d.run)) < 0 ||
	    (r = get_unsigned(&rd, "rep", REQUIRED, "a repetition, an integer from 1", 1, UINT_MAX,
	                      NULL, &d.rep)) < 0 ||
	    (r = get_unsigned(&rd, "reps", REQUIRED, "repetitions, an integer from 1", 1, UINT_MAX,
	                      NULL, &d.reps)) < 0 ||
	    (r = get_number_or_null(&rd, "measured_freq_hz", REQUIRED, &d.measured_freq_hz)) < 0 ||
	    (r = get_count(&rd, "saturated", REQUIRED, &d.saturated)) < 0)
		return r;
	if (d.rep > d.reps)
		return rpc_fail(ret_err, EBADMSG, "rep", "repetition %u of %u", d.rep, d.reps);
	*ret = d;
	return 0;
}

/* A notification of a run and one member, key (value taken; NULL: none
 * made). */
static json_t *notify_run(const char *method, int64_t run, const char *key, json_t *value)
{
	json_t *o = json_object();
	int bad = !o || !value;

	bad |= json_object_set_new(o, "run", json_integer(run));
	bad |= json_object_set_new(o, key, value);
	o = finish(o, bad);
	return o ? wb_rpc_notification_new(method, o) : NULL;
}

json_t *wb_rpc_notify_run_results(int64_t run, json_t *results)
{
	if (results && !json_is_object(results)) {
		json_decref(results);
		results = NULL;
	}
	return notify_run("run.results", run, "results", results);
}

int wb_rpc_run_results_decode(const json_t *params, int64_t *ret_run, const json_t **ret_results,
                              wb_error *ret_err)
{
	struct reader rd;
	const json_t *res;
	int64_t run;
	int r;

	if ((r = result_reader(params, "run.results", &rd, ret_err)) < 0 ||
	    (r = get_id(&rd, "run", REQUIRED, NULL, &run)) < 0 ||
	    (r = member(&rd, "results", REQUIRED, "an object", &res)) < 0)
		return r;
	if (!json_is_object(res))
		return wrong(&rd, "results", "an object", res);
	*ret_run = run;
	*ret_results = res;
	return 0;
}

json_t *wb_rpc_notify_run_message(int64_t run, const char *message)
{
	return notify_run("run.message", run, "message", message ? wb_json_text(message) : NULL);
}

int wb_rpc_run_message_decode(const json_t *params, int64_t *ret_run, const char **ret_message,
                              wb_error *ret_err)
{
	struct reader rd;
	const char *m;
	int64_t run;
	int r;

	if ((r = result_reader(params, "run.message", &rd, ret_err)) < 0 ||
	    (r = get_id(&rd, "run", REQUIRED, NULL, &run)) < 0 ||
	    (r = get_string(&rd, "message", REQUIRED, false, "words for the technician", &m)) < 0)
		return r;
	*ret_run = run;
	*ret_message = m;
	return 0;
}
