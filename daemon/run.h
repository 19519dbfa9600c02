/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * The daemon's test runs: the queue, and for the run in progress the
 * state machine of each repetition (DESIGN.md; issue "wingbenchd"):
 *
 *   motor off -> tare -> motor on at the drive for the nominal frequency
 *   -> settle, the controller locking the motor onto the measured crank
 *   frequency within +-0.5 % (the settle time is its time-out) -> measure
 *   -> motor off
 *
 * then, after the last repetition, the analysis with the rig's default
 * filter off the loop (a worker thread), and the run, its traces and its
 * results in the database as `import` records them. Every repetition's
 * raw frames go to its trace file as they come (lib/trace.h, synced every
 * half second), its row into the database when it ends; a run that fails
 * or is stopped keeps every trace, the one in flight closed too.
 *
 * All of it runs on the main loop (sd-event) except the acquisition
 * thread (acquire.h) and the analysis worker; no call here blocks for
 * more than a few milliseconds (a database write, a trace sync). The
 * database's busy timeout is 20 ms here: rows another writer's lock keeps
 * out wait in memory, in order, and are tried again on a timer until
 * written; a run is done (run.results, then run.state) once they are.
 */

#include <jansson.h>
#include <stdbool.h>
#include <stdint.h>
#include <systemd/sd-event.h>

#include "error.h"
#include "params.h"
#include "rpc.h"
#include "rig.h"
#include "source.h"
#include "store.h"

typedef struct wbd_runs wbd_runs;

/* What a client asks for: one run (a sweep is one request per frequency). */
struct wbd_run_request {
	struct wb_run_params params;        /* the strings are copied */
	unsigned reps;                      /* >= 1; 0: the rig's */
	double tare_s, settle_s, measure_s; /* > 0 (settle >= 0); NaN: the rig's */
};

/* What the runs tell the clients: a whole JSON-RPC notification (the
 * callee takes neither: it copies what it keeps) and its method. */
typedef void (*wbd_notify_fn)(const char *method, json_t *msg, void *userdata);

/*
 * The runs of a daemon on rig (which must outlive them), writing to store,
 * reading src, on loop e. seed: the simulated rig's noise (0: the clock).
 * NULL with errno set and *ret_err filled.
 */
wbd_runs *wbd_runs_new(sd_event *e, wb_store *store, const wb_rig *rig, wb_source *src,
                       uint64_t seed, wbd_notify_fn notify, void *userdata, wb_error *ret_err);

/* Aborts the run in flight (its repetition closed and kept as aborted,
 * why the reason) and the queued ones; writes what waits for the database,
 * waiting up to WB_STORE_BUSY_TIMEOUT_MS for another writer's lock, and
 * logs what it could not (wbd_runs_recover() records its traces at the
 * next start); then frees. Accepts NULL. */
wbd_runs *wbd_runs_free(wbd_runs *r, const char *why);

/*
 * Checks req (the run's parameters, the times against the rig's rate: a
 * tare of at least one sample, whole cycles possible), records the run as
 * queued in the database and queues it. 0 and its id, or a negative errno
 * with *ret_err filled (bad input naming the field as the protocol does:
 * "freq_hz", "tare_s").
 */
int wbd_runs_queue(wbd_runs *r, const struct wbd_run_request *req, int64_t *ret_run_id,
                   wb_error *ret_err);

/* The same checks, with nothing recorded or queued: a sweep is checked
 * whole before any of its runs is queued. */
int wbd_runs_check(wbd_runs *r, const struct wbd_run_request *req, wb_error *ret_err);

/*
 * Stops run run_id (0: the one in progress): a queued run is aborted, the
 * one running has its repetition in flight closed and kept, and is
 * aborted with why. -ENOENT when there is no such run waiting or running
 * (a done one cannot be stopped), with *ret_err filled.
 */
int wbd_runs_stop(wbd_runs *r, int64_t run_id, const char *why, wb_error *ret_err);

/* The run in progress, for status: false when there is none. */
bool wbd_runs_progress(const wbd_runs *r, struct wb_rpc_progress *ret);

/* The queued runs' ids, in order (at most max of them): how many. */
size_t wbd_runs_queue_ids(const wbd_runs *r, int64_t *ids, size_t max);

/* How many runs have rows that wait to be written (their start, their
 * repetitions, their results, their end): the database was locked by
 * another writer, and they are tried again until they are in. 0: none. */
size_t wbd_runs_pending(const wbd_runs *r);

/*
 * On start after a crash: runs the database has as running or queued are
 * aborted with the reason; their repetition files that have no row (the
 * one in flight when it died, or those a locked database kept out when it
 * stopped) get their row, with the SHA-256 of what is on disk, so that
 * replay (with --allow-truncated) reads them.
 * Reports how many runs it aborted.
 */
int wbd_runs_recover(wb_store *store, unsigned *ret_aborted, wb_error *ret_err);
