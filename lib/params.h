/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * What a person asks of a run, checked the one way whoever asks (an option
 * of `wingbench import` or `start`, a request to the daemon): the run's
 * parameters, and filter settings laid over the rig's default.
 *
 * Errors name the field as the JSON and the rig file spell it ("wing",
 * "veins_mm", "freq_hz", "order", "cutoff_hz"); a command shows its own
 * option name instead (tools/options.c).
 */

#include <stdbool.h>

#include "error.h"
#include "result.h"

/* A run's parameters. Plain data; the strings are the caller's. */
struct wb_run_params {
	const char *wing; /* layout, Wing<alpha><beta> (lib/store.h) */
	double inner_mm;  /* vein diameters, finite, above 0 */
	double outer_mm;
	double mass_g;             /* finite and above 0, or NaN: not weighed */
	double freq_hz;            /* nominal flapping frequency, finite, above 0 */
	double amplitude_deg;      /* nominal flapping amplitude, 0 < x < 180 */
	double k;                  /* quick-return ratio, finite, at least 1 */
	const char *operator_name; /* NULL: unknown */
};

/* 0, or -EINVAL (bad input) with *ret_err naming the first field that is
 * wrong and what it must be. */
int wb_run_params_check(const struct wb_run_params *p, wb_error *ret_err);

/*
 * Filter settings as a person gives them: each one given or not. One not
 * given keeps the rig's; a value given is taken as it is, zero included
 * (and then refused: zero never means "not given").
 */
struct wb_filter_override {
	bool has_order;
	unsigned order;
	bool has_atten_db;
	double atten_db;
	bool has_cutoff_mult;
	double cutoff_mult;
	bool has_cutoff_hz;
	double cutoff_hz;
};

/*
 * Checks what was given: order 1..16, the attenuation and the cut-offs
 * finite and above 0, at most one of cutoff_mult and cutoff_hz. 0, or
 * -EINVAL with *ret_err naming the field.
 */
int wb_filter_override_check(const struct wb_filter_override *o, wb_error *ret_err);

/*
 * *ret = base with o laid over it (checked as above): a cut-off given in
 * one form replaces the base's in either form. NULL o gives base. 0 or
 * -EINVAL (*ret untouched).
 */
int wb_filter_override_apply(const struct wb_filter_override *o,
                             const struct wb_filter_settings *base, struct wb_filter_settings *ret,
                             wb_error *ret_err);

/* Whether a and b ask for the same filter (order, attenuation, and the
 * cut-off in the same form with the same value). */
bool wb_filter_settings_equal(const struct wb_filter_settings *a,
                              const struct wb_filter_settings *b);
