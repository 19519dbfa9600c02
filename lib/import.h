/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * Importing a recorded run into the results database: its raw
 * repetitions written as trace files beside the database, the run, its
 * repetitions and its default analysis recorded in one transaction.
 */

#include <stddef.h>
#include <stdint.h>

#include "error.h"
#include "params.h"
#include "rig.h"
#include "store.h"

/*
 * Imports the n repetitions at paths (CSV or trace files, as
 * wb_repfile_load reads them) recorded on rig with the run parameters p
 * (checked: wb_run_params_check): each becomes a trace file in the
 * database's trace folder, unchanged (at its own rate), and the run, its
 * repetitions and its default analysis (the rig's filter) are recorded in
 * one transaction. On any failure nothing is left behind: no row, no trace
 * file. Returns 0 and the run id, or a negative errno with *ret_err
 * saying what, naming the file.
 */
int wb_run_import(wb_store *s, const wb_rig *rig, const char *const *paths, size_t n,
                  const struct wb_run_params *p, int64_t *ret_run_id, wb_error *ret_err);
