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

#define WB_GAUGES 6

/* What the rig and the calibration say; plain data, copied by
 * wb_analysis_new(). */
struct wb_analysis_setup {
	double rate_hz;          /* sample rate of the repetitions, > 0 */
	double freq_hz;          /* nominal flapping frequency, > 0, < rate / 4 */
	double tare_s;           /* tare window at the start of each repetition, > 0 */
	double settle_s;         /* then settling, >= 0: cycles count from tare + settle */
	double cal[6][WB_GAUGES];/* working matrix: N (rows Fx Fy Fz) and N·mm (Tx Ty Tz) per volt */
	unsigned lift_axis;      /* 0..5 = Fx Fy Fz Tx Ty Tz */
	double lift_sign;        /* +1 or -1 */
	double shunt_ohm;        /* > 0 */
	double shunt_gain;       /* shunt amplifier gain, > 0 */
	double threshold_v;      /* crank trigger threshold */
	double hysteresis_v;     /* >= 0, 0 = none */
};

/* Step 7's filter: Chebyshev II of order 1..16, stop-band attenuation
 * atten_db > 0, stop-band edge cutoff_hz when > 0, else cutoff_mult times
 * the flapping frequency. */
struct wb_filter_settings {
	unsigned order;
	double atten_db;
	double cutoff_mult;
	double cutoff_hz;
};

/* One repetition: the channels in volts, n samples at the setup's rate. */
struct wb_rep {
	const double *gauge[WB_GAUGES];
	const double *v_motor;
	const double *v_shunt;
	const double *trigger;
	size_t n;
};

/* What one repetition gave in steps 1-5. */
struct wb_rep_result {
	double bias_v[WB_GAUGES]; /* per-gauge tare mean */
	size_t edges;             /* trigger edges after tare + settle */
	size_t cycles;            /* whole cycles between them */
	double freq_hz;           /* measured: rate / mean edge spacing (0 without a cycle) */
	double mean_lift_n;       /* over its first Nc cycles (set by wb_analysis_run) */
	double mean_power_w;      /* likewise */
	double peak_lift_n;       /* of its own filtered cycle-locked lift, likewise */
};

/*
 * The results, with the field names of DESIGN.md ("The command line").
 * Arrays are owned by the wb_analysis and stay valid until its next run or
 * its free.
 */
struct wb_result {
	double mean_lift_n;
	double peak_lift_n;
	double min_lift_n;
	double rep_sd_n;
	double ci95_n;            /* NaN with one repetition */
	double mean_power_w;
	double energy_per_cycle_j;
	double lift_per_watt;     /* N/W */
	double power_loading_g_per_w;
	/* 95 % half-widths (Student t, R - 1 degrees of freedom) of the
	 * repetitions' own peak lift, lift per watt (their mean lift over their
	 * mean power) and power loading; NaN with one repetition. */
	double peak_lift_ci95_n;
	double lift_per_watt_ci95;
	double power_loading_ci95_g_per_w;
	size_t cycles;            /* Nc */
	size_t samples_per_cycle; /* M */
	size_t reps;              /* R */
	double freq_hz;           /* nominal */
	double stopband_hz;       /* the filter's edge as used */
	double ensemble_rate_hz;  /* M * f, the rate the filter ran at */
	unsigned order;
	double atten_db;
	const double *rep_mean_lift_n;       /* R values */
	const struct wb_rep_result *rep;     /* R values */
	const double *lift_n;     /* filtered ensemble, Nc * M */
	/* Per point, the standard deviation across repetitions of each
	 * repetition's own filtered cycle-locked lift (its first Nc cycles,
	 * the same filter): the +-1 sd band of a plot. NaN with one
	 * repetition. Nc * M. */
	const double *lift_sd_n;
	const double *lift_raw_n; /* unfiltered ensemble, Nc * M */
	const double *power_w;    /* power ensemble (unfiltered), Nc * M */
};

typedef struct wb_analysis wb_analysis;

/* Checks the setup; NULL with errno EINVAL (see wb_analysis_setup_invalid
 * for why) or ENOMEM. */
wb_analysis *wb_analysis_new(const struct wb_analysis_setup *setup);
wb_analysis *wb_analysis_free(wb_analysis *a);

/* NULL when the setup is valid, else a sentence naming the field. */
const char *wb_analysis_setup_invalid(const struct wb_analysis_setup *setup);

/*
 * Steps 1-5 for one repetition: its inputs are not kept. Returns 0, or
 * -EINVAL when the repetition cannot be analysed (shorter than the tare
 * window, no whole crank cycle after tare + settle, a non-finite sample,
 * a NULL channel): wb_analysis_error() then says why; -ENOMEM.
 */
int wb_analysis_add(wb_analysis *a, const struct wb_rep *rep);

/* Number of repetitions added. */
size_t wb_analysis_reps(const wb_analysis *a);

/* What steps 1-5 gave for repetition i (0-based, < wb_analysis_reps), its
 * mean_lift_n 0 until a run; NULL when out of range. Owned by a. */
const struct wb_rep_result *wb_analysis_rep(const wb_analysis *a, size_t i);

/*
 * Steps 6-8 over every repetition added, with the given filter. Returns 0
 * and fills *ret, or -EINVAL (no repetition, bad filter settings, an edge
 * at or above half the ensemble rate: wb_analysis_error() says which),
 * -ENOMEM.
 */
int wb_analysis_run(wb_analysis *a, const struct wb_filter_settings *filter,
                    struct wb_result *ret);

/* Why the last call failed with -EINVAL; "" otherwise. Owned by a. */
const char *wb_analysis_error(const wb_analysis *a);

/* From the rig file and its calibration (DESIGN.md: every analysis reads
 * them the same way). */
struct wb_rig;
struct wb_atical;

/*
 * The setup for a run at nominal freq_hz on this rig, with cal's working
 * matrix (the caller has set the rig's tool transform on cal, see
 * wb_analysis_load_calibration). Does not validate: wb_analysis_new does.
 */
void wb_analysis_setup_from_rig(const struct wb_rig *rig, const struct wb_atical *cal,
                                double freq_hz, struct wb_analysis_setup *ret);

/* The rig's default filter ([filter] order, atten_db, cutoff_mult or
 * cutoff_hz). */
void wb_filter_settings_from_rig(const struct wb_rig *rig, struct wb_filter_settings *ret);

/*
 * Reads the rig's calibration file (sensor.calibration, calibration_index)
 * and sets the rig's tool transform on it. NULL with errno set on failure,
 * *ret_err filled: EBADMSG for a bad file, ENOENT also when the rig names
 * none (then ret_err->message says so).
 */
struct wb_atical_error;
struct wb_atical *wb_analysis_load_calibration(const struct wb_rig *rig,
                                               struct wb_atical_error *ret_err);

/* Sets the rig's tool transform ([sensor] tool_*) on cal: 0 or -EINVAL. */
int wb_analysis_set_rig_tool(const struct wb_rig *rig, struct wb_atical *cal);

/*
 * The results as one JSON object with DESIGN.md's field names (jansson;
 * the caller owns the reference). Undefined values (ci95 of one
 * repetition) are null. NULL when out of memory.
 */
typedef struct json_t json_t;
json_t *wb_result_json(const struct wb_result *r);
