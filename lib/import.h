/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * Runs in the results database: importing one from CSV repetitions (its
 * raw traces written as trace files beside the database, the run and its
 * default analysis recorded in one transaction) and analysing a stored
 * run again from its trace files, after checking every trace's SHA-256.
 * The layer between lib/store.h and the commands that import, replay,
 * export and plot.
 */

#include <stddef.h>
#include <stdint.h>

#include "analysis.h"
#include "store.h"

struct wb_rig;

/* What a technician says of a run being imported. */
struct wb_import {
	const char *layout;      /* "Wing8235" */
	double inner_mm;         /* vein diameters */
	double outer_mm;
	double mass_g;           /* NaN: not weighed */
	double freq_hz;          /* nominal flapping frequency */
	double amplitude_deg;
	double k;
	const char *operator_name; /* NULL: unknown */
};

/*
 * Imports the n repetitions at paths (CSV or trace files, as
 * wb_repfile_load reads them) recorded on rig: each becomes a trace file
 * in the database's trace folder, unchanged (at its own rate), and the
 * run, its repetitions and its default analysis (the rig's filter) are
 * recorded in one transaction. On any failure nothing is left behind: no
 * row, no trace file. Returns 0 and the run id, or a negative errno with
 * why[] saying what, naming the file.
 */
int wb_run_import(wb_store *s, const struct wb_rig *rig, const char *const *paths, size_t n,
                  const struct wb_import *imp, int64_t *ret_run_id, char *why, size_t why_size);

/* A stored run, loaded for analysis: its rig and calibration as recorded,
 * and its repetitions through steps 1-5. */
typedef struct wb_stored_run wb_stored_run;

/*
 * Loads run run_id: reads every repetition's trace file, refusing one
 * whose SHA-256 differs from the recorded one (-EBADMSG: the trace was
 * changed), one that is missing (-ENOENT) or damaged. NULL with errno set
 * and why[] filled on failure.
 */
wb_stored_run *wb_stored_run_load(wb_store *s, int64_t run_id, char *why, size_t why_size);
wb_stored_run *wb_stored_run_free(wb_stored_run *r);

/* The run's record (strings owned by r), its rig, its analysis. */
const struct wb_store_run *wb_stored_run_info(const wb_stored_run *r);
const struct wb_rig *wb_stored_run_rig(const wb_stored_run *r);
wb_analysis *wb_stored_run_analysis(wb_stored_run *r);

/* The rig's default filter settings for this run. */
void wb_stored_run_default_filter(const wb_stored_run *r, struct wb_filter_settings *ret);

/*
 * Records the analysis of r just run with filter (wb_analysis_run on
 * wb_stored_run_analysis(r) gave res) as a new analysis of the run, marked
 * default when filter equals the rig's defaults. Never replaces one.
 */
int wb_stored_run_save(wb_store *s, wb_stored_run *r, const struct wb_filter_settings *filter,
                       const struct wb_result *res, int64_t *ret_analysis_id);
