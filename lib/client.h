/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * A client of wingbenchd's control socket (schemas/protocol.md): what the
 * wingbench command, the tests and the benchmarks talk to the daemon
 * with. Blocking, one connection, one request at a time; the notifications
 * that arrive while a call waits for its answer are kept, in order, for
 * wb_client_next().
 *
 * Timeouts are in milliseconds, -1 for none.
 */

#include <jansson.h>
#include <stdint.h>

#include "error.h"
#include "rpc.h"

typedef struct wb_client wb_client;

/*
 * Connects to the socket at path (NULL: wb_default_socket_path()). NULL
 * with errno set and *ret_err naming the path: ENOENT (no socket there:
 * no daemon), ECONNREFUSED (a socket nobody listens on: the daemon has
 * gone), EACCES, ENAMETOOLONG (longer than a socket address holds),
 * ENOTSOCK (a file that is not a socket).
 */
wb_client *wb_client_connect(const char *path, wb_error *ret_err);

/* Closes the connection. NULL is fine; returns NULL. */
wb_client *wb_client_free(wb_client *c);

/*
 * Sends method with params (taken, even on failure; NULL: none) and waits
 * for its answer. 0 with *ret_result (a new reference) for a result. For
 * an error answer, the negative errno of its code (wb_rpc_error_errno():
 * -EPERM for -32001, -EINVAL for -32602...) with *ret_err the daemon's
 * field and reason. Else -ETIMEDOUT, -ECONNRESET (the daemon closed the
 * connection), -EBADMSG (it did not answer in the protocol), -ENOMEM, or
 * send()'s error, *ret_err saying so.
 */
int wb_client_call(wb_client *c, enum wb_rpc_method method, json_t *params, int timeout_ms,
                   json_t **ret_result, wb_error *ret_err);

/*
 * The next notification (a kept one first): 0 with *ret filled (free with
 * wb_rpc_reply_clear()), -ETIMEDOUT when none came in time, or an error as
 * above.
 */
int wb_client_next(wb_client *c, int timeout_ms, struct wb_rpc_reply *ret, wb_error *ret_err);
