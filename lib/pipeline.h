/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * The one path through the domain that every front end takes with a run
 * (`wingbench analyse`, `import`, `replay` and the daemon):
 *
 *   rig and its calibration -> the analysis set up for a run at a nominal
 *   frequency -> repetitions added from any repetition file (CSV or trace,
 *   at any rate) or from memory -> steps 6-8 for any filter -> the results
 *   saved as an analysis of a stored run.
 *
 * It holds the calibration it was made with, as parsed and as its bytes
 * (what a run records), and counts each repetition's saturated samples
 * against the rig's ADC range and the sensor's rated loads. The analysis
 * itself (lib/analysis.h) stays pure: it knows no rig, no file.
 */

#include <stddef.h>
#include <stdint.h>

#include "analysis.h"
#include "atical.h"
#include "error.h"
#include "repfile.h"
#include "result.h"
#include "rig.h"
#include "sha256.h"
#include "store.h"

typedef struct wb_pipeline wb_pipeline;

/*
 * A pipeline for a run at nominal freq_hz recorded on rig (which must
 * outlive it), with the calibration file whose bytes are cal_text
 * (cal_len bytes, named cal_name in errors; copied): parsed at the rig's
 * sensor.calibration_index, the rig's tool transform set on it, the
 * analysis set up and checked. NULL with errno set and *ret_err filled
 * (the calibration's error, or the setup's with the field of the rig or
 * run parameter at fault: "freq_hz").
 */
wb_pipeline *wb_pipeline_new(const wb_rig *rig, const char *cal_text, size_t cal_len,
                             const char *cal_name, double freq_hz, wb_error *ret_err);

/*
 * The same with the calibration file the rig names, read once (at most
 * WB_ATICAL_MAX_BYTES): a rig that names none, or whose file is missing,
 * is bad input reported at the rig file's line, "rig.ini:12:
 * sensor.calibration: ...".
 */
wb_pipeline *wb_pipeline_new_from_rig(const wb_rig *rig, double freq_hz, wb_error *ret_err);

wb_pipeline *wb_pipeline_free(wb_pipeline *p);

/* The calibration as parsed (with the rig's tool transform), its bytes
 * (NUL-terminated, *ret_len of them when ret_len is not NULL) and their
 * SHA-256. Owned by p. */
const wb_atical *wb_pipeline_calibration(const wb_pipeline *p);
const char *wb_pipeline_calibration_text(const wb_pipeline *p, size_t *ret_len);
const uint8_t *wb_pipeline_calibration_sha256(const wb_pipeline *p);

/* The calibration file's own working matrix, without the rig's tool
 * transform: what the database keeps (the rig has its own record). */
void wb_pipeline_file_matrix(const wb_pipeline *p, double ret_per_v[6][6]);

/* The rate repetitions are analysed at: the rig's daq.rate_hz. */
double wb_pipeline_rate_hz(const wb_pipeline *p);

/*
 * Steps 1-5 for repetition t (at wb_pipeline_rate_hz(); t stays the
 * caller's), with its saturated samples counted. name is how errors name
 * it (the file). 0, or a negative errno with *ret_err filled (EINVAL, bad
 * input: the repetition cannot be analysed).
 */
int wb_pipeline_add(wb_pipeline *p, const struct wb_repfile *t, const char *name,
                    wb_error *ret_err);

/*
 * Loads the n files at paths (wb_repfile_load at the rig's rate; flags:
 * WB_REPFILE_ALLOW_TRUNCATED), two at a time in threads, and adds them in
 * order. Stops at the first that fails; 0 or its negative errno with
 * *ret_err filled, naming the file.
 */
int wb_pipeline_add_files(wb_pipeline *p, const char *const *paths, size_t n, unsigned flags,
                          wb_error *ret_err);

/* The same with a loader of one's own (wb_repfile_load_all), repetitions
 * named names[i] in errors: how stored traces are checked first. */
int wb_pipeline_add_loaded(wb_pipeline *p, size_t n, wb_repfile_load_fn load, void *user,
                           const char *const *names, wb_error *ret_err);

/* Repetitions added so far; the rate the i-th one's file was recorded at
 * (0 when out of range). */
size_t wb_pipeline_reps(const wb_pipeline *p);
double wb_pipeline_file_rate_hz(const wb_pipeline *p, size_t i);

/* What steps 1-5 gave repetition i (0-based), with its saturated samples;
 * its means are 0 until a run. 0, or -ERANGE when out of range. */
int wb_pipeline_rep(const wb_pipeline *p, size_t i, struct wb_rep_result *ret);

/* The rig's default filter ([filter] order, atten_db, cutoff_mult or
 * cutoff_hz). */
void wb_pipeline_default_filter(const wb_pipeline *p, struct wb_filter_settings *ret);

/*
 * Steps 6-8 with filter fs (NULL: the rig's default). Fills *ret (arrays
 * owned by p until the next run or its free) and returns 0, or a negative
 * errno with *ret_err filled (EINVAL, bad input, naming the filter
 * setting).
 */
int wb_pipeline_run(wb_pipeline *p, const struct wb_filter_settings *fs, struct wb_result *ret,
                    wb_error *ret_err);

/*
 * Records res, just run with filter fs, as a new analysis of stored run
 * run_id (never replacing one), marked default when fs asks for the rig's
 * default filter. 0 and the analysis id, or a negative errno.
 */
int wb_pipeline_save(const wb_pipeline *p, wb_store *s, int64_t run_id,
                     const struct wb_filter_settings *fs, const struct wb_result *res,
                     int64_t *ret_analysis_id, wb_error *ret_err);
