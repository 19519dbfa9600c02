/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * What an analysis of a run gives (DESIGN.md "The analysis, defined",
 * steps 6-8, and "The command line": the result fields), in the one form
 * that the analysis fills, the database keeps and every front end shows:
 * lib/analysis.h makes it, lib/store.h stores and reads it back,
 * lib/results-json.h encodes it.
 */

#include <stddef.h>

#define WB_GAUGES 6

/*
 * Step 7's filter: a Chebyshev type II low-pass of order 1..16 with
 * stop-band attenuation atten_db (above 0, at most 200 dB) reached first
 * at the stop-band edge: cutoff_hz when it is above 0, else cutoff_mult
 * times the flapping frequency. Exactly one of the two is above 0, the
 * other 0.
 */
struct wb_filter_settings {
	unsigned order;
	double atten_db;
	double cutoff_mult;
	double cutoff_hz;
};

/* What one repetition gave in steps 1-5 (and its own means, set by the
 * run of steps 6-8). */
struct wb_rep_result {
	double bias_v[WB_GAUGES]; /* per-gauge tare mean */
	size_t edges;             /* trigger edges after tare + settle */
	size_t cycles;            /* whole cycles between them */
	double freq_hz;           /* measured: rate / mean edge spacing (0 without a cycle) */
	double mean_lift_n;       /* over its first Nc cycles */
	double mean_power_w;      /* likewise */
	double peak_lift_n;       /* of its own filtered cycle-locked lift, likewise */
	size_t saturated_samples; /* samples with a gauge at a rail or a load beyond its rating */
};

/*
 * The results, with the field names of DESIGN.md. NaN stands for a value
 * that is undefined: the intervals and the spread with one repetition,
 * the power figures without a power measurement.
 *
 * The arrays belong to whoever filled the struct: a wb_analysis until its
 * next run or its free; a stored analysis's record
 * (wb_store_analysis_record_clear) for rep_mean_lift_n, the others NULL
 * there, since the database keeps no traces of the ensemble.
 */
struct wb_result {
	double mean_lift_n;
	double peak_lift_n;
	double min_lift_n;
	double rep_sd_n;
	double ci95_n;
	double mean_power_w;
	double energy_per_cycle_j;
	double lift_per_watt; /* N/W */
	double power_loading_g_per_w;
	/* 95 % half-widths (Student t, R - 1 degrees of freedom) of the
	 * repetitions' own peak lift, lift per watt (their mean lift over
	 * their mean power) and power loading. */
	double peak_lift_ci95_n;
	double lift_per_watt_ci95;
	double power_loading_ci95_g_per_w;
	size_t cycles;            /* Nc */
	size_t samples_per_cycle; /* M */
	size_t reps;              /* R */
	double freq_hz;           /* nominal */
	/* The filter as used: its order, attenuation and stop-band edge in
	 * Hz, and the rate it ran at, M * f. */
	unsigned order;
	double atten_db;
	double stopband_hz;
	double ensemble_rate_hz;
	const double *rep_mean_lift_n;   /* R values */
	const struct wb_rep_result *rep; /* R values; NULL when stored */
	const double *lift_n;            /* filtered ensemble, Nc * M; NULL when stored */
	/* Per point, the standard deviation across repetitions of each
	 * repetition's own filtered cycle-locked lift (its first Nc cycles,
	 * the same filter): the +-1 sd band of a plot. NaN with one
	 * repetition. Nc * M; NULL when stored. */
	const double *lift_sd_n;
	const double *lift_raw_n; /* unfiltered ensemble, Nc * M; NULL when stored */
	const double *power_w;    /* power ensemble (unfiltered), Nc * M; NULL when stored */
};
