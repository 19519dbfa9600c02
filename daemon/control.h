/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * The control socket (schemas/protocol.md): a UNIX stream socket, JSON-RPC
 * 2.0 a line (lib/rpc.h), on the main loop. Any local user may connect
 * and read (status, run.get, subscribe); run.start and run.stop need root,
 * the daemon's own user, or the group wingbench, decided per request from
 * the peer's credentials (SO_PEERCRED, SO_PEERGROUPS), and a refusal is
 * logged. Limits: WB_RPC_LINE_MAX a line (longer: answered, then the
 * connection closed), WBD_CLIENTS_MAX clients (more: told so and closed;
 * the last WBD_CLIENTS_RESERVED for those who may change things),
 * WBD_CLIENT_QUEUE_MAX bytes waiting for a client (a slow subscriber loses
 * notifications, counted and told; a client that does not read its
 * answers is closed), and WBD_CLIENT_TIMEOUT_S for a client that takes
 * nothing of what waits for it (a closing one too) or leaves a line
 * unfinished (told -32700): closed, said in the log. Nothing a client
 * does stalls the loop or the acquisition, or keeps its slot by
 * stalling. No path or file name a client sends is ever opened.
 */

#include <stdint.h>
#include <systemd/sd-event.h>

#include "run.h"
#include "store.h"

#define WBD_CLIENTS_MAX 64
/* Of those, the last this many only for root, the daemon's user and the
 * group: other local users, who may only look, cannot take every place
 * and keep a technician from stopping a run. */
#define WBD_CLIENTS_RESERVED 8
#define WBD_CLIENT_QUEUE_MAX (1u << 20)
/* A client with output waiting, none of it taken for this long, or with a
 * line begun this long ago and not ended, is closed. An idle one (nothing
 * waits, no line begun) is kept however long. */
#define WBD_CLIENT_TIMEOUT_S 30

typedef struct wbd_control wbd_control;

/* What status says of the daemon. Strings must outlive the control. */
struct wbd_info {
	const char *version;
	const char *rig_path;
	const char *source_kind;
	double rate_hz;
	int64_t started_at_ns;
};

/* Serves clients on listen_fd (listening, non-blocking; the control takes
 * it). NULL with errno set. */
wbd_control *wbd_control_new(sd_event *e, int listen_fd, wb_store *store,
                             const struct wbd_info *info);

/* The runs it starts and stops (set once they exist). */
void wbd_control_set_runs(wbd_control *c, wbd_runs *runs);

/* For the runs' notifications (wbd_notify_fn): the message (a whole
 * notification, the callee's to copy) to every subscriber. */
void wbd_control_notify(const char *method, json_t *msg, void *userdata);

/* Stops accepting; run.start is answered "shutting down" from now on. */
void wbd_control_shutdown(wbd_control *c);

wbd_control *wbd_control_free(wbd_control *c);
