/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * The project's objects as JSON values (jansson; lib/json.h writes them):
 * results, runs, the parameters of a run. The commands' --json output and
 * the daemon's control protocol are made of these, with DESIGN.md's field
 * names and units. Every function returns a new reference the caller owns,
 * or NULL when out of memory; undefined values (NaN) are null.
 */

#include <jansson.h>
#include <stdint.h>

#include "error.h"
#include "result.h"
#include "store.h"

/*
 * The results: mean_lift_n, peak_lift_n, min_lift_n, rep_mean_lift_n
 * (array), rep_sd_n, ci95_n, mean_power_w, energy_per_cycle_j,
 * lift_per_watt, power_loading_g_per_w, the intervals of the other
 * metrics, cycles, samples_per_cycle, freq_hz, filter {kind, order,
 * atten_db, stopband_hz, rate_hz} and, when r->rep is there, repetitions
 * [{index, bias_v, edges, cycles, freq_hz, mean_lift_n,
 * saturated_samples}].
 */
json_t *wb_result_json(const struct wb_result *r);

/* A time as JSON: "2025-03-14T09:26:53Z" (UTC, ns since the epoch), null
 * for 0 (not known). */
json_t *wb_json_time(int64_t ns);

/*
 * A run as the database holds it: id, state, wing, veins_mm [inner,
 * outer], wing_mass_g, freq_hz, amplitude_deg, k, reps_recorded,
 * reps_planned, operator, queued_at, started_at, ended_at, state_reason.
 */
json_t *wb_run_json(const struct wb_store_run *run);

/* Adds the run's wing and mechanism to object o: wing, veins_mm,
 * wing_mass_g, amplitude_deg, k. 0 or -ENOMEM. */
int wb_json_add_wing(json_t *o, const struct wb_store_run *run);

/*
 * A stored analysis: "id", "default", "filter" ({"kind", "order",
 * "atten_db", "cutoff_mult" or "cutoff_hz" as asked, "stopband_hz"}),
 * "padding", "software_version", "analysed_at", and its results as
 * wb_result_json() gives them (no repetition details). NULL on ENOMEM.
 */
json_t *wb_analysis_record_json(const struct wb_store_analysis_record *rec);

struct wb_run_params;

/* A run's parameters as they are asked for: wing, veins_mm, wing_mass_g,
 * freq_hz, amplitude_deg, k, operator. */
json_t *wb_run_params_json(const struct wb_run_params *p);

/* ---- decoding: a client's side ------------------------------------------ */

/* A result read back from its JSON, with the arrays it owns. */
struct wb_result_decoded {
	struct wb_result result; /* points into the arrays below */
	/* The filter as asked: cutoff_mult or cutoff_hz when the JSON says
	 * (a stored analysis's), else the multiple the stop-band edge is of
	 * the frequency. */
	struct wb_filter_settings settings;
	double *rep_mean_lift_n;
	struct wb_rep_result *rep; /* NULL without "repetitions" */
};

/*
 * The reverse of wb_result_json() (and of the results in
 * wb_analysis_record_json(), whose filter has no rate_hz and which has no
 * repetitions): every field there, of its type (null for NaN). 0, or
 * -EBADMSG naming the field, or -ENOMEM; *ret untouched on failure. The
 * repetitions' mean power and peak lift, which the JSON does not carry,
 * are NaN. Free with wb_result_decoded_clear().
 */
int wb_result_json_decode(const json_t *j, struct wb_result_decoded *ret, wb_error *ret_err);
void wb_result_decoded_clear(struct wb_result_decoded *d);
