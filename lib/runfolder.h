/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * A run's folder, as `wingbench export` writes it: the repetitions as CSV
 * files, the rig file and the calibration as recorded, and run.json with
 * what a technician would otherwise have to remember: the wing, veins and
 * mass, the nominal frequency, amplitude and k, the operator, where the
 * run came from, and its analyses. So the folder can be imported or
 * analysed again on its own (`import --from DIR`, `analyse --from DIR`).
 *
 *   {
 *    "format": "wingbench run 1",
 *    "run": { the run as `runs --format json` gives it },
 *    "source": "import", "comedi", "sim" or "replay" (the run's),
 *    "imported_from": [ the file each repetition was imported from, or null ],
 *    "rig": "rig.ini",
 *    "calibration": "FT90017.cal",
 *    "repetitions": [ "rep01.csv", ... ],
 *    "analyses": [ { as `runs RUN --format json` gives them }, ... ]
 *   }
 */

#include <jansson.h>
#include <stdbool.h>
#include <stddef.h>

#include "error.h"
#include "params.h"
#include "store.h"

#define WB_RUN_FOLDER_JSON "run.json"
#define WB_RUN_FOLDER_FORMAT "wingbench run 1"

/* A run folder as read: paths are DIR/name. Owned; wb_run_folder_clear(). */
struct wb_run_folder {
	char *json_path;
	char *rig_path;
	char **reps; /* nreps paths */
	size_t nreps;
	/* The run's parameters; its strings point into the fields below. */
	struct wb_run_params params;
	char *wing;
	char *operator_name;
};

/*
 * Reads DIR/run.json and checks it: the format, the run's parameters (as
 * wb_run_params_check), file names that stay inside DIR. 0, or a negative
 * errno with *ret_err naming run.json, its line and the field ("run.freq_hz")
 * (bad input), *ret untouched.
 */
int wb_run_folder_read(const char *dir, struct wb_run_folder *ret, wb_error *ret_err);

void wb_run_folder_clear(struct wb_run_folder *f);

/* A name for a file of the folder: not empty, no folder in it, not "." or
 * "..". */
bool wb_run_folder_plain_name(const char *name);

/* The run.json document of a run with its analyses (n of them) and its
 * files. NULL on ENOMEM. */
json_t *wb_run_folder_json(const struct wb_store_run *run, const char *source, const char *rig_name,
                           const char *cal_name, const struct wb_store_rep *reps,
                           const char *const *rep_names, size_t nreps,
                           const struct wb_store_analysis_record *analyses, size_t n);
