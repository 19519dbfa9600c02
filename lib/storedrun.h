/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * A stored run, loaded for analysis again: its rig and calibration as
 * recorded, and its repetitions from their trace files, each checked
 * against the SHA-256 the database recorded before anything of it is
 * parsed.
 */

#include <stddef.h>
#include <stdint.h>

#include "error.h"
#include "pipeline.h"
#include "repfile.h"
#include "store.h"
#include "trace.h"

/*
 * Reads repetition rep's trace file from the store's trace folder and
 * checks it: the SHA-256 of its bytes against the recorded one first
 * (EBADMSG, "the trace was changed after it was recorded", before a byte
 * is parsed), then the trace itself. A trace cut short is refused unless
 * flags has WB_REPFILE_ALLOW_TRUNCATED. Brings it to rate_hz, or keeps its
 * own rate with WB_REPFILE_OWN_RATE. Fills *ret and returns 0, or a
 * negative errno with *ret_err filled, naming the file. Thread-safe: it
 * touches no connection.
 */
int wb_stored_rep_load(const wb_store *s, const struct wb_store_rep *rep, double rate_hz,
                       unsigned flags, struct wb_repfile *ret, wb_error *ret_err);

typedef struct wb_stored_run wb_stored_run;

/*
 * Loads run run_id: its record, its rig and calibration as recorded, and
 * every repetition through steps 1-5 (wb_stored_rep_load at the rig's
 * rate, two at a time in threads). NULL with errno set and *ret_err filled
 * on failure: ENOENT (bad input) without such a run, ENODATA without a
 * repetition, EBADMSG for a changed or damaged trace.
 */
wb_stored_run *wb_stored_run_load(wb_store *s, int64_t run_id, unsigned flags, wb_error *ret_err);
wb_stored_run *wb_stored_run_free(wb_stored_run *r);

/* The run's record (strings owned by r) and its pipeline (rig,
 * calibration, repetitions added), for wb_pipeline_run and _save. */
const struct wb_store_run *wb_stored_run_info(const wb_stored_run *r);
wb_pipeline *wb_stored_run_pipeline(wb_stored_run *r);
