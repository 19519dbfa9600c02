/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "results-json.h"

#include <errno.h>
#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "json.h"
#include "params.h"

/* The numbers of a result, by name. */
static const struct {
	const char *name;
	size_t offset;
} metrics[] = {
	{ "mean_lift_n", offsetof(struct wb_result, mean_lift_n) },
	{ "peak_lift_n", offsetof(struct wb_result, peak_lift_n) },
	{ "min_lift_n", offsetof(struct wb_result, min_lift_n) },
	{ "rep_sd_n", offsetof(struct wb_result, rep_sd_n) },
	{ "ci95_n", offsetof(struct wb_result, ci95_n) },
	{ "mean_power_w", offsetof(struct wb_result, mean_power_w) },
	{ "energy_per_cycle_j", offsetof(struct wb_result, energy_per_cycle_j) },
	{ "lift_per_watt", offsetof(struct wb_result, lift_per_watt) },
	{ "power_loading_g_per_w", offsetof(struct wb_result, power_loading_g_per_w) },
	{ "peak_lift_ci95_n", offsetof(struct wb_result, peak_lift_ci95_n) },
	{ "lift_per_watt_ci95", offsetof(struct wb_result, lift_per_watt_ci95) },
	{ "power_loading_ci95_g_per_w", offsetof(struct wb_result, power_loading_ci95_g_per_w) },
};

#define N_METRICS (sizeof(metrics) / sizeof(metrics[0]))

/* What steps 1-5 gave each repetition. */
static json_t *reps_json(const struct wb_result *r)
{
	json_t *reps = json_array();

	for (size_t i = 0; reps && i < r->reps; i++) {
		const struct wb_rep_result *p = &r->rep[i];
		json_t *bias = json_array();
		for (int g = 0; g < WB_GAUGES; g++)
			json_array_append_new(bias, wb_json_real(p->bias_v[g]));
		if (json_array_append_new(reps, json_pack("{s:i, s:o, s:I, s:I, s:o, s:o, s:I}",
		                                          "index", (int)i + 1, "bias_v", bias,
		                                          "edges", (json_int_t)p->edges, "cycles",
		                                          (json_int_t)p->cycles, "freq_hz",
		                                          wb_json_real(p->freq_hz), "mean_lift_n",
		                                          wb_json_real(p->mean_lift_n),
		                                          "saturated_samples",
		                                          (json_int_t)p->saturated_samples)) < 0) {
			json_decref(reps);
			return NULL;
		}
	}
	return reps;
}

json_t *wb_result_json(const struct wb_result *r)
{
	json_t *o = json_object(), *means = json_array();
	int bad = o && means ? 0 : -1;

	for (size_t i = 0; means && i < r->reps; i++)
		bad |= json_array_append_new(means, wb_json_real(r->rep_mean_lift_n[i]));
	for (size_t i = 0; o && i < N_METRICS; i++) {
		double x;
		memcpy(&x, (const char *)r + metrics[i].offset, sizeof(x));
		bad |= json_object_set_new(o, metrics[i].name, wb_json_real(x));
		/* DESIGN.md's order: the repetitions' means after min_lift_n. */
		if (i == 2)
			bad |= json_object_set_new(o, "rep_mean_lift_n", json_incref(means));
	}
	json_decref(means);
	bad |= json_object_set_new(o, "cycles", json_integer((json_int_t)r->cycles));
	bad |= json_object_set_new(o, "samples_per_cycle",
	                           json_integer((json_int_t)r->samples_per_cycle));
	bad |= json_object_set_new(o, "freq_hz", wb_json_real(r->freq_hz));
	bad |= json_object_set_new(o, "filter",
	                           json_pack("{s:s, s:i, s:o, s:o, s:o}", "kind",
	                                     "cheby2-zero-phase-cyclic", "order", (int)r->order,
	                                     "atten_db", wb_json_real(r->atten_db), "stopband_hz",
	                                     wb_json_real(r->stopband_hz), "rate_hz",
	                                     wb_json_real(r->ensemble_rate_hz)));
	if (r->rep)
		bad |= json_object_set_new(o, "repetitions", reps_json(r));
	if (bad) {
		json_decref(o);
		return NULL;
	}
	return o;
}

json_t *wb_json_time(int64_t ns)
{
	time_t t = (time_t)(ns / 1000000000);
	struct tm tm;
	char buf[32];

	if (ns == 0 || !gmtime_r(&t, &tm))
		return json_null();
	strftime(buf, sizeof(buf), "%Y-%m-%dT%H:%M:%SZ", &tm);
	return json_string(buf);
}

int wb_json_add_wing(json_t *o, const struct wb_store_run *run)
{
	int r = 0;

	r |= json_object_set_new(o, "wing", wb_json_text(run->layout));
	r |= json_object_set_new(o, "veins_mm", json_pack("[f,f]", run->inner_mm, run->outer_mm));
	r |= json_object_set_new(o, "wing_mass_g", wb_json_real(run->mass_g));
	r |= json_object_set_new(o, "amplitude_deg", wb_json_real(run->amplitude_deg));
	r |= json_object_set_new(o, "k", wb_json_real(run->k));
	return r ? -ENOMEM : 0;
}

json_t *wb_run_json(const struct wb_store_run *run)
{
	json_t *o = json_object();
	int r = o ? 0 : -1;

	r |= json_object_set_new(o, "id", json_integer((json_int_t)run->id));
	r |= json_object_set_new(o, "state", json_string(wb_store_run_state_name(run->state)));
	r |= json_object_set_new(o, "source", json_string(wb_store_source_name(run->source)));
	r |= wb_json_add_wing(o, run);
	r |= json_object_set_new(o, "freq_hz", wb_json_real(run->freq_hz));
	r |= json_object_set_new(o, "reps_recorded", json_integer((json_int_t)run->reps_recorded));
	r |= json_object_set_new(o, "reps_planned", json_integer((json_int_t)run->reps_planned));
	r |= json_object_set_new(o, "operator", wb_json_text(run->operator_name));
	r |= json_object_set_new(o, "queued_at", wb_json_time(run->queued_at_ns));
	r |= json_object_set_new(o, "started_at", wb_json_time(run->started_at_ns));
	r |= json_object_set_new(o, "ended_at", wb_json_time(run->ended_at_ns));
	r |= json_object_set_new(o, "state_reason", wb_json_text(run->state_reason));
	if (r) {
		json_decref(o);
		return NULL;
	}
	return o;
}

json_t *wb_run_params_json(const struct wb_run_params *p)
{
	json_t *o = json_object();
	int bad = o ? 0 : -1;

	bad |= json_object_set_new(o, "wing", wb_json_text(p->wing));
	bad |= json_object_set_new(o, "veins_mm", json_pack("[f,f]", p->inner_mm, p->outer_mm));
	bad |= json_object_set_new(o, "wing_mass_g", wb_json_real(p->mass_g));
	bad |= json_object_set_new(o, "freq_hz", wb_json_real(p->freq_hz));
	bad |= json_object_set_new(o, "amplitude_deg", wb_json_real(p->amplitude_deg));
	bad |= json_object_set_new(o, "k", wb_json_real(p->k));
	bad |= json_object_set_new(o, "operator", wb_json_text(p->operator_name));
	if (bad) {
		json_decref(o);
		return NULL;
	}
	return o;
}

json_t *wb_analysis_record_json(const struct wb_store_analysis_record *rec)
{
	const struct wb_store_analysis *a = &rec->settings;
	bool by_hz = a->filter.cutoff_hz > 0;
	json_t *o = wb_result_json(&rec->result), *f;
	int bad = !o;

	if (!o)
		return NULL;
	/* The filter as asked, with the edge as used. */
	f = json_pack("{s:s, s:i, s:o, s:o, s:o}", "kind", a->filter_kind ? a->filter_kind : "",
	              "order", (int)a->filter.order, "atten_db", wb_json_real(a->filter.atten_db),
	              by_hz ? "cutoff_hz" : "cutoff_mult",
	              wb_json_real(by_hz ? a->filter.cutoff_hz : a->filter.cutoff_mult),
	              "stopband_hz", wb_json_real(rec->result.stopband_hz));
	bad |= json_object_set_new(o, "filter", f);
	bad |= json_object_set_new(o, "id", json_integer((json_int_t)rec->id));
	bad |= json_object_set_new(o, "default", json_boolean(a->is_default));
	bad |= json_object_set_new(o, "padding", wb_json_text(a->padding));
	bad |= json_object_set_new(o, "software_version", wb_json_text(a->software_version));
	bad |= json_object_set_new(o, "analysed_at", wb_json_time(a->analysed_at_ns));
	if (bad) {
		json_decref(o);
		return NULL;
	}
	return o;
}

/* ---- decoding --------------------------------------------------------- */

/* A number of the result: a JSON number, or null for NaN. */
static int get_real(const json_t *o, const char *name, double *ret, wb_error *ret_err)
{
	const json_t *v = json_object_get(o, name);

	if (json_is_null(v)) {
		*ret = (double)NAN;
		return 0;
	}
	if (!json_is_number(v))
		return wb_error_set(ret_err, EBADMSG, NULL, 0, name, "expected a number or null");
	*ret = json_number_value(v);
	return 0;
}

static int get_count(const json_t *o, const char *name, size_t *ret, wb_error *ret_err)
{
	const json_t *v = json_object_get(o, name);

	if (!json_is_integer(v) || json_integer_value(v) < 0)
		return wb_error_set(ret_err, EBADMSG, NULL, 0, name,
		                    "expected a whole number >= 0");
	*ret = (size_t)json_integer_value(v);
	return 0;
}

static int rep_decode(const json_t *j, struct wb_rep_result *p, wb_error *ret_err)
{
	const json_t *bias = json_object_get(j, "bias_v");
	int r;

	if (!json_is_object(j))
		return wb_error_set(ret_err, EBADMSG, NULL, 0, "repetitions",
		                    "expected an object a repetition");
	if (json_array_size(bias) != WB_GAUGES)
		return wb_error_set(ret_err, EBADMSG, NULL, 0, "bias_v",
		                    "expected %d numbers, one a gauge", WB_GAUGES);
	for (size_t g = 0; g < WB_GAUGES; g++) {
		const json_t *v = json_array_get(bias, g);
		if (!json_is_number(v))
			return wb_error_set(ret_err, EBADMSG, NULL, 0, "bias_v",
			                    "expected %d numbers, one a gauge", WB_GAUGES);
		p->bias_v[g] = json_number_value(v);
	}
	if ((r = get_count(j, "edges", &p->edges, ret_err)) < 0 ||
	    (r = get_count(j, "cycles", &p->cycles, ret_err)) < 0 ||
	    (r = get_real(j, "freq_hz", &p->freq_hz, ret_err)) < 0 ||
	    (r = get_real(j, "mean_lift_n", &p->mean_lift_n, ret_err)) < 0 ||
	    (r = get_count(j, "saturated_samples", &p->saturated_samples, ret_err)) < 0)
		return r;
	p->mean_power_w = p->peak_lift_n = (double)NAN;
	return 0;
}

int wb_result_json_decode(const json_t *j, struct wb_result_decoded *ret, wb_error *ret_err)
{
	struct wb_result_decoded d = { 0 };
	const json_t *means = json_object_get(j, "rep_mean_lift_n");
	const json_t *filter = json_object_get(j, "filter");
	const json_t *reps = json_object_get(j, "repetitions");
	size_t order;
	int r;

	if (!json_is_object(j))
		return wb_error_set(ret_err, EBADMSG, NULL, 0, "results", "expected an object");
	for (size_t i = 0; i < N_METRICS; i++) {
		double x;
		if ((r = get_real(j, metrics[i].name, &x, ret_err)) < 0)
			return r;
		memcpy((char *)&d.result + metrics[i].offset, &x, sizeof(x));
	}
	if ((r = get_count(j, "cycles", &d.result.cycles, ret_err)) < 0 ||
	    (r = get_count(j, "samples_per_cycle", &d.result.samples_per_cycle, ret_err)) < 0 ||
	    (r = get_real(j, "freq_hz", &d.result.freq_hz, ret_err)) < 0)
		return r;
	if (!json_is_object(filter))
		return wb_error_set(ret_err, EBADMSG, NULL, 0, "filter", "expected an object");
	if ((r = get_count(filter, "order", &order, ret_err)) < 0 ||
	    (r = get_real(filter, "atten_db", &d.result.atten_db, ret_err)) < 0 ||
	    (r = get_real(filter, "stopband_hz", &d.result.stopband_hz, ret_err)) < 0)
		return r;
	d.result.order = (unsigned)order;
	/* A stored analysis's filter has no rate: M f. */
	if (json_object_get(filter, "rate_hz")) {
		if ((r = get_real(filter, "rate_hz", &d.result.ensemble_rate_hz, ret_err)) < 0)
			return r;
	} else {
		d.result.ensemble_rate_hz = (double)d.result.samples_per_cycle * d.result.freq_hz;
	}
	d.settings.order = d.result.order;
	d.settings.atten_db = d.result.atten_db;
	/* As asked: a stored analysis's; the analysis's own says only the
	 * stop-band edge. */
	d.settings.cutoff_hz = d.settings.cutoff_mult = (double)NAN;
	if ((json_object_get(filter, "cutoff_hz") &&
	     (r = get_real(filter, "cutoff_hz", &d.settings.cutoff_hz, ret_err)) < 0) ||
	    (json_object_get(filter, "cutoff_mult") &&
	     (r = get_real(filter, "cutoff_mult", &d.settings.cutoff_mult, ret_err)) < 0))
		return r;
	if (!(d.settings.cutoff_hz > 0))
		d.settings.cutoff_hz = 0;
	if (!(d.settings.cutoff_mult > 0))
		d.settings.cutoff_mult = d.settings.cutoff_hz > 0
		                                 ? 0
		                                 : d.result.stopband_hz / d.result.freq_hz;
	if (!json_is_array(means) || json_array_size(means) == 0)
		return wb_error_set(ret_err, EBADMSG, NULL, 0, "rep_mean_lift_n",
		                    "expected an array of numbers, one a repetition");
	d.result.reps = json_array_size(means);
	if (reps && (!json_is_array(reps) || json_array_size(reps) != d.result.reps))
		return wb_error_set(ret_err, EBADMSG, NULL, 0, "repetitions",
		                    "expected one object a repetition (%zu)", d.result.reps);
	d.rep_mean_lift_n = malloc(d.result.reps * sizeof(double));
	d.rep = reps ? calloc(d.result.reps, sizeof(*d.rep)) : NULL;
	if (!d.rep_mean_lift_n || (reps && !d.rep)) {
		r = wb_error_errno(ret_err, ENOMEM, NULL);
		goto fail;
	}
	for (size_t i = 0; i < d.result.reps; i++) {
		const json_t *v = json_array_get(means, i);
		if (!json_is_number(v) && !json_is_null(v)) {
			r = wb_error_set(ret_err, EBADMSG, NULL, 0, "rep_mean_lift_n",
			                 "expected an array of numbers, one a repetition");
			goto fail;
		}
		d.rep_mean_lift_n[i] = json_is_null(v) ? (double)NAN : json_number_value(v);
		if (reps && (r = rep_decode(json_array_get(reps, i), &d.rep[i], ret_err)) < 0)
			goto fail;
	}
	d.result.rep_mean_lift_n = d.rep_mean_lift_n;
	d.result.rep = d.rep;
	*ret = d;
	return 0;
fail:
	wb_result_decoded_clear(&d);
	return r;
}

void wb_result_decoded_clear(struct wb_result_decoded *d)
{
	free(d->rep_mean_lift_n);
	free(d->rep);
	memset(d, 0, sizeof(*d));
}
