/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * The analysis of a run (DESIGN.md "The analysis, defined", steps 1-8):
 * tare, calibrate, lift and power, crank cycles, phase-normalisation,
 * ensemble average, zero-phase Chebyshev II over the cycle-locked ensemble,
 * metrics.
 *
 * Repetitions are added one by one (steps 1-5 happen then, once); the
 * ensemble, filter and metrics (steps 6-8) run for any filter settings,
 * as often as wanted, so a replay with other settings costs only those.
 */

#include <stddef.h>

#include "error.h"
#include "result.h"

/* What the rig and the calibration say; plain data, copied by
 * wb_analysis_new(). */
struct wb_analysis_setup {
	double rate_hz;           /* sample rate of the repetitions, > 0 */
	double freq_hz;           /* nominal flapping frequency, > 0, < rate / 4 */
	double tare_s;            /* tare window at the start of each repetition, > 0 */
	double settle_s;          /* then settling, >= 0: cycles count from tare + settle */
	double cal[6][WB_GAUGES]; /* working matrix: N (rows Fx Fy Fz) and N·mm (Tx Ty Tz) per volt */
	unsigned lift_axis;       /* 0..5 = Fx Fy Fz Tx Ty Tz */
	double lift_sign;         /* +1 or -1 */
	double shunt_ohm;         /* > 0 */
	double shunt_gain;        /* shunt amplifier gain, > 0 */
	double threshold_v;       /* crank trigger threshold */
	double hysteresis_v;      /* >= 0, 0 = none */
	double min_pulse_s;       /* >= 0, 0 = none: shorter trigger pulses are no edge */
	double freq_tolerance_pct; /* above 0, at most 50: how far a repetition's measured
	                            * frequency may lie from freq_hz */
};

/* The most samples a cycle may have (rate / frequency): bounds the memory
 * of the phase-normalised repetitions. */
#define WB_ANALYSIS_MAX_CYCLE_SAMPLES (1 << 20)

/* The largest lift (N) or power (W) a sample may give: far beyond any
 * stand, and small enough that squares summed over a run stay finite. */
#define WB_ANALYSIS_MAX_VALUE 1e100

/* How far a cycle's length may stray from the median of its repetition's
 * (DESIGN.md step 4), as a fraction. */
#define WB_ANALYSIS_CYCLE_SPREAD 0.25

/* One repetition: the channels in volts, n samples at the setup's rate. */
struct wb_rep {
	const double *gauge[WB_GAUGES];
	const double *v_motor;
	const double *v_shunt;
	const double *trigger;
	size_t n;
	/* For a repetition recorded at another rate and resampled to the
	 * setup's: the gauges as recorded, tare_n samples at tare_rate_hz,
	 * which the bias comes from (DESIGN.md step 1). NULL (and 0): the
	 * channels above. */
	const double *tare_gauge[WB_GAUGES];
	size_t tare_n;
	double tare_rate_hz;
};

/* A frequency tolerance, %: 0, or -EINVAL with *ret_err (may be NULL),
 * field "freq_tolerance_pct", unless above 0 and at most 50. */
int wb_analysis_freq_tolerance_check(double pct, wb_error *ret_err);

/* The tare window of a repetition at rate_hz: its first
 * floor(tare_s * rate_hz) samples, with 1e-9 of round-off allowed. */
size_t wb_analysis_tare_samples(double tare_s, double rate_hz);

typedef struct wb_analysis wb_analysis;

/*
 * Checks the setup: 0, or -EINVAL with *ret_err (may be NULL) naming the
 * field ("freq_hz") and what it must be.
 */
int wb_analysis_setup_check(const struct wb_analysis_setup *setup, wb_error *ret_err);

/* A new analysis of a run with this setup (checked as above); NULL with
 * errno EINVAL or ENOMEM and *ret_err filled. */
wb_analysis *wb_analysis_new(const struct wb_analysis_setup *setup, wb_error *ret_err);
wb_analysis *wb_analysis_free(wb_analysis *a);

/*
 * Steps 1-5 for one repetition: its inputs are not kept. Returns 0, or
 * -EINVAL (bad input) when the repetition cannot be analysed (shorter than
 * the tare window, no whole crank cycle after tare + settle, a cycle whose
 * length strays beyond WB_ANALYSIS_CYCLE_SPREAD of the median, a measured
 * frequency beyond the tolerance from freq_hz, a non-finite sample, a
 * NULL channel), -ENOMEM; *ret_err then says why, its message
 * beginning "repetition N: " (no file: the caller knows it).
 */
int wb_analysis_add(wb_analysis *a, const struct wb_rep *rep, wb_error *ret_err);

/* Number of repetitions added. */
size_t wb_analysis_reps(const wb_analysis *a);

/* What steps 1-5 gave for repetition i (0-based, < wb_analysis_reps), its
 * means 0 until a run and its saturated_samples 0 (the analysis does not
 * count them: lib/pipeline.h does); NULL when out of range. Owned by a. */
const struct wb_rep_result *wb_analysis_rep(const wb_analysis *a, size_t i);

/*
 * Steps 6-8 over every repetition added, with the given filter. Returns 0
 * and fills *ret (its arrays owned by a, valid until the next run or the
 * free), or -EINVAL (no repetition, bad filter settings, an edge at or
 * above half the ensemble rate: *ret_err says which, naming the setting as
 * its field: "order", "atten_db", "cutoff_mult", "cutoff_hz"), -ENOMEM.
 */
int wb_analysis_run(wb_analysis *a, const struct wb_filter_settings *filter, struct wb_result *ret,
                    wb_error *ret_err);
