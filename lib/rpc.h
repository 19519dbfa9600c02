/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * The control protocol of wingbenchd (schemas/protocol.md): JSON-RPC 2.0
 * over a UNIX stream socket, one JSON text a line, UTF-8, ended by "\n".
 * This is its codec and nothing else: no socket, no run, no database.
 *
 *   the daemon:  wb_rpc_line_check() on what it has read so far,
 *                wb_rpc_parse() on each whole line: a batch of checked
 *                requests, each with its params decoded (run.start into a
 *                struct wb_rpc_run_start ...) or with the error to answer;
 *                wb_rpc_result_new() / wb_rpc_error_new() for the answers,
 *                the wb_rpc_notify_*() notifications, wb_rpc_encode() to
 *                make each one a line.
 *   a client:    wb_rpc_request_new(), wb_rpc_encode(); wb_rpc_reply_parse()
 *                on each line the daemon sends (a result, an error, a
 *                notification) and the *_decode() functions for what they
 *                carry.
 *
 * Errors are lib/basic/error.h's, their errno code standing for the
 * JSON-RPC code (wb_rpc_error_code()): EINVAL is -32602 invalid params,
 * ENOENT -32002 no such run, EPERM -32001 not permitted, and so on, so the
 * daemon answers a store's or a check's error as it is. Every error
 * about a request names the field at fault ("jsonrpc", "method",
 * "freq_hz[2]", "run"), which the answer carries as data.field.
 *
 * Field names are DESIGN.md's and lib/results-json.h's, with their units.
 */

#include <jansson.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "error.h"
#include "params.h"
#include "store.h"

/* ---- limits ----------------------------------------------------------- */

/* Bytes of a line the daemon reads, its "\n" included: longer is -32004,
 * and the daemon closes the connection (it cannot find the next line). */
#define WB_RPC_LINE_MAX 65536
/* Bytes of a line a client reads (a run.get of a long run is long). */
#define WB_RPC_REPLY_MAX (16 * 1024 * 1024)
/* Arrays and objects nested in a line, the outermost counted: deeper is
 * -32600 for the whole line. */
#define WB_RPC_DEPTH_MAX 32
/* Requests in a batch: more is -32600 for the whole line. */
#define WB_RPC_BATCH_MAX 100
/* Frequencies in one run.start (a sweep). */
#define WB_RPC_SWEEP_MAX 64
/* Bytes of an operator's name. */
#define WB_RPC_OPERATOR_MAX 128
/* Points of one live notification. */
#define WB_RPC_LIVE_MAX 256

/* ---- error codes ------------------------------------------------------ */

enum {
	/* JSON-RPC 2.0's own */
	WB_RPC_PARSE_ERROR = -32700,      /* EBADMSG: not JSON, a NUL byte, a number too big */
	WB_RPC_INVALID_REQUEST = -32600,  /* EPROTO: not a request, too deep, batch too big */
	WB_RPC_METHOD_NOT_FOUND = -32601, /* ENOSYS */
	WB_RPC_INVALID_PARAMS = -32602,   /* EINVAL, ERANGE, EDOM */
	WB_RPC_INTERNAL_ERROR = -32603,   /* everything else: memory, disk, database */
	/* wingbenchd's, -32000..-32099 */
	WB_RPC_NOT_PERMITTED = -32001, /* EPERM, EACCES: this caller may only read */
	WB_RPC_NO_SUCH_RUN = -32002,   /* ENOENT */
	WB_RPC_BUSY = -32003,          /* EBUSY, EAGAIN: the queue is full, the database locked */
	WB_RPC_LINE_TOO_LONG = -32004, /* EMSGSIZE: then the daemon closes the connection */
	WB_RPC_TOO_MANY_CLIENTS = -32005, /* EUSERS: sent once, then the connection is closed */
	WB_RPC_RUN_ENDED = -32006, /* EALREADY: run.stop of a run that is done, aborted, failed */
	WB_RPC_SHUTTING_DOWN = -32007, /* ESHUTDOWN: the daemon is stopping, it starts nothing */
};

/* The JSON-RPC code that answers e (its errno code, as above): -32603 for
 * a code not listed, and for a NULL or unfilled e. */
int wb_rpc_error_code(const wb_error *e);

/* The errno code a client gives an error of that JSON-RPC code: the
 * reverse of the above (-32603 and codes this build does not know: EIO). */
int wb_rpc_error_errno(int rpc_code);

/* The code's words as JSON-RPC gives them, the "message" of an error:
 * "Parse error", "Invalid Request", ..., "No such run"; "Server error"
 * for another code of -32000..-32099, "Error" for anything else. */
const char *wb_rpc_error_message(int rpc_code);

/* ---- methods ---------------------------------------------------------- */

enum wb_rpc_method {
	WB_RPC_NONE, /* not a method (the request was not valid) */
	WB_RPC_STATUS,
	WB_RPC_RUN_START,
	WB_RPC_RUN_STOP,
	WB_RPC_RUN_GET,
	WB_RPC_SUBSCRIBE,
	WB_RPC_UNSUBSCRIBE,
	WB_RPC_METHOD_MAX,
};

/* "status", "run.start", "run.stop", "run.get", "subscribe",
 * "unsubscribe"; NULL for WB_RPC_NONE and out of range. */
const char *wb_rpc_method_name(enum wb_rpc_method method);

/* Whether a method changes what the stand does (run.start, run.stop): the
 * daemon allows it only to root and the group wingbench, by SO_PEERCRED,
 * and answers anyone else EPERM (-32001). The others any local user may
 * call. */
bool wb_rpc_method_privileged(enum wb_rpc_method method);

/* run.start's params: the run, and what it may lay over the rig's [run]
 * section. Each optional value has a has_ flag; zero never means "not
 * given". */
struct wb_rpc_run_start {
	/* Checked by wb_run_params_check() with each frequency; freq_hz is
	 * freq_hz[0], mass_g NaN when not weighed; wing and operator_name
	 * point into the params (valid while the request lives). */
	struct wb_run_params run;
	/* One frequency, or a sweep: one run queued a frequency, in order
	 * (a frequency may come twice). 1..WB_RPC_SWEEP_MAX. */
	size_t nfreq;
	double freq_hz[WB_RPC_SWEEP_MAX];
	/* Repetitions, 1..1000; the rig's run.repetitions when not given. */
	bool has_reps;
	unsigned reps;
	/* Seconds, in the rig file's ranges: tare (0, 60], settle [0, 600],
	 * measure (0, 3600]; the rig's when not given. */
	bool has_tare_s;
	double tare_s;
	bool has_settle_s;
	double settle_s;
	bool has_measure_s;
	double measure_s;
};

/* run.stop's and run.get's params: a run id, an integer >= 1. Optional for
 * run.stop (not given: the run in progress). */
struct wb_rpc_run_ref {
	bool has_run;
	int64_t run;
};

/* subscribe's params. */
struct wb_rpc_subscribe {
	bool live; /* live lift blocks too (default true) */
	/* At most this many rep.progress a second (one at each change of
	 * repetition or phase all the same), 1..100 (25); live blocks go
	 * as they come, 10 a second. */
	double rate_hz;
};

/*
 * Decodes and checks the params (an object, or NULL when the request had
 * none) of each method into *ret: every member must be known, of its type
 * and in its range. 0, or -EINVAL with *ret_err naming the field: the
 * member ("wing", "freq_hz[2]", "veins_mm[1]", "run") or "params". *ret
 * is untouched on failure. wb_rpc_parse() calls them; a request's struct
 * points into params, which must outlive it.
 */
int wb_rpc_run_start_decode(const json_t *params, struct wb_rpc_run_start *ret, wb_error *ret_err);
int wb_rpc_run_stop_decode(const json_t *params, struct wb_rpc_run_ref *ret, wb_error *ret_err);
int wb_rpc_run_get_decode(const json_t *params, struct wb_rpc_run_ref *ret, wb_error *ret_err);
int wb_rpc_subscribe_decode(const json_t *params, struct wb_rpc_subscribe *ret, wb_error *ret_err);
/* status and unsubscribe: none, or {}. */
int wb_rpc_no_params_decode(const json_t *params, wb_error *ret_err);

/* ---- the daemon's side: requests -------------------------------------- */

/*
 * Whether buf (len bytes: a whole line with or without its "\n", or the
 * start of one still being read) may be a line: 0, or
 *   -EMSGSIZE  longer than WB_RPC_LINE_MAX - 1 bytes before its "\n":
 *              answer it (-32004) and close the connection;
 *   -EBADMSG   a NUL byte, or a "\n" before its end (-32700).
 * Length first: a 10 MB buffer is refused without being read.
 */
int wb_rpc_line_check(const char *buf, size_t len, wb_error *ret_err);

/* One request of a line. */
struct wb_rpc_request {
	/* What to answer with as "id" (owned): the request's id as it was
	 * sent, an integer, a real, a string (a NUL kept) or null; null when
	 * it had none or one of another type. Never NULL. */
	json_t *id;
	/* A valid request without an id: it gets no answer at all, not even
	 * an error (a request that is not valid is answered, id null). */
	bool notification;
	enum wb_rpc_method method; /* WB_RPC_NONE unless the method is known */
	json_t *params;            /* owned; NULL when not given */
	/* err.code is 0 when the request is valid, its params decoded into
	 * p; else what to answer: EPROTO (-32600, field: the member), ENOSYS
	 * (-32601, field "method"), EINVAL (-32602, field: the param),
	 * ENOMEM (-32603). */
	wb_error err;
	union {
		struct wb_rpc_run_start run_start; /* WB_RPC_RUN_START */
		struct wb_rpc_run_ref run;         /* WB_RPC_RUN_STOP, WB_RPC_RUN_GET */
		struct wb_rpc_subscribe subscribe; /* WB_RPC_SUBSCRIBE */
	} p;
};

/* What one line held: one request, or a batch of them. */
struct wb_rpc_batch {
	/* The line was an array: the answers (those of the requests that are
	 * not notifications) go back as one array on one line, and when
	 * there are none, no line at all. */
	bool array;
	size_t n; /* 1..WB_RPC_BATCH_MAX */
	struct wb_rpc_request *req;
};

/*
 * Parses one line (buf, len bytes, with or without its "\n"; "\r" before
 * it is white space): checks it (wb_rpc_line_check()), parses it (jansson,
 * duplicate keys refused), and checks each request: "jsonrpc": "2.0", a
 * method, params an object or an array, an id a string, a number or null,
 * no other member; then the method (known) and its params (decoded as
 * above). A request that is not valid still comes back, with its err set.
 *
 * Returns the batch (free with wb_rpc_batch_free()), or NULL with errno
 * set and *ret_err filled when the line as a whole gets one error, with
 * id null: EMSGSIZE (-32004), EBADMSG (-32700: not JSON, invalid UTF-8,
 * a NUL byte, a number no double or 64-bit integer holds), EPROTO
 * (-32600: neither an object nor an array, an empty batch or one of more
 * than WB_RPC_BATCH_MAX, nesting deeper than WB_RPC_DEPTH_MAX, a duplicate
 * key, a key with \u0000), ENOMEM (-32603).
 */
struct wb_rpc_batch *wb_rpc_parse(const char *buf, size_t len, wb_error *ret_err);

/* Frees b and its requests. Accepts NULL; returns NULL. */
struct wb_rpc_batch *wb_rpc_batch_free(struct wb_rpc_batch *b);

/* ---- messages --------------------------------------------------------- */

/* The answer to a request with id id (NULL: null): {"jsonrpc": "2.0",
 * "result": result, "id": id}. Takes result's reference (even on
 * failure). NULL on ENOMEM (or a NULL result: EINVAL). */
json_t *wb_rpc_result_new(const json_t *id, json_t *result);

/*
 * The error answer {"jsonrpc": "2.0", "error": {"code", "message",
 * "data": {"field", "reason"}}, "id": id} for e: code
 * wb_rpc_error_code(e), message wb_rpc_error_message() of it, data.field
 * e->field (left out when empty), data.reason e->message (with e->file
 * and e->line before it when set). NULL on ENOMEM.
 */
json_t *wb_rpc_error_new(const json_t *id, const wb_error *e);

/* A notification {"jsonrpc": "2.0", "method": method, "params": params}
 * (params taken, even on failure; NULL: none). NULL on ENOMEM. */
json_t *wb_rpc_notification_new(const char *method, json_t *params);

/* A client's request (params taken, even on failure; NULL: none); id >= 1
 * or 0 for a notification. NULL on ENOMEM. */
json_t *wb_rpc_request_new(int64_t id, enum wb_rpc_method method, json_t *params);

/*
 * One message (an object, or an array of them for a batch) as one line
 * with its "\n", written by lib/json.h (the shortest numbers, valid
 * UTF-8, control bytes escaped so that no "\n" is inside). A new string
 * (*ret_len, when not NULL, its length, the "\n" included), or NULL with
 * errno set (ENOMEM, EINVAL for NULL).
 */
char *wb_rpc_encode(const json_t *msg, size_t *ret_len);

/* ---- results and notifications: the daemon builds, a client decodes --- */

/* What a repetition is doing. */
enum wb_rpc_phase {
	WB_RPC_PHASE_TARE,    /* motor off, gauges' bias */
	WB_RPC_PHASE_SETTLE,  /* motor on, waiting for it to settle */
	WB_RPC_PHASE_LOCK,    /* waiting for the crank trigger at the frequency */
	WB_RPC_PHASE_MEASURE, /* recording the measurement window */
	WB_RPC_PHASE_ANALYSE, /* the repetition recorded, being analysed */
	WB_RPC_PHASE_MAX,
};

/* "tare", "settle", "lock", "measure", "analyse"; NULL out of range. */
const char *wb_rpc_phase_name(enum wb_rpc_phase phase);
/* The phase of that name; -EINVAL for any other string. */
int wb_rpc_phase_from_name(const char *name, enum wb_rpc_phase *ret_phase);

/* The run in progress, as status and rep.progress give it. */
struct wb_rpc_progress {
	int64_t run; /* >= 1 */
	enum wb_store_run_state state;
	unsigned rep;  /* 1..reps, the repetition in progress */
	unsigned reps; /* planned */
	enum wb_rpc_phase phase;
	double progress;            /* of this repetition's recording, 0..1 */
	double measured_freq_hz;    /* this repetition's, NaN before a whole cycle */
	uint64_t saturated_samples; /* this repetition's, so far */
	uint64_t overruns;          /* this repetition's, so far */
};

/* status's result. Strings are the caller's (a decoded one's point into
 * the result). */
struct wb_rpc_status {
	const char *version;
	int64_t pid;
	int64_t started_at_ns;   /* UTC; 0: not known */
	const char *source_kind; /* "comedi", "sim", "replay" */
	double rate_hz;          /* the source's */
	const char *rig_path;
	bool has_run; /* a run in progress: run */
	struct wb_rpc_progress run;
	/* The queued runs' ids, in the order they will run. Decoded: the
	 * first queue_max ids into the caller's buffer, queue_len all. */
	const int64_t *queue;
	size_t queue_len;
	/* Results waiting to be written: the database is locked by another
	 * writer (an import) and the daemon keeps trying; of how many runs
	 * (their start, repetitions, results or end). Decoded: 0 from a daemon
	 * that does not say. */
	bool results_pending;
	uint64_t results_pending_runs;
	unsigned clients;
	/* Notifications dropped since the daemon started, for all clients
	 * too slow to read them. */
	uint64_t notifications_dropped;
};

/*
 * status's result: {"daemon": {"version", "pid", "started_at", "source":
 * {"kind", "rate_hz"}, "rig_path"}, "run": null or {"id", "state", "rep",
 * "reps", "phase", "progress", "measured_freq_hz", "saturated_samples",
 * "overruns"}, "queue": [ids], "results_pending", "results_pending_runs",
 * "clients", "notifications_dropped"}. NULL on ENOMEM.
 */
json_t *wb_rpc_status_json(const struct wb_rpc_status *s);
/* The reverse, for a client; unknown members are left alone (a newer
 * daemon may add some). 0, or -EBADMSG naming the field. */
int wb_rpc_status_decode(const json_t *result, struct wb_rpc_status *ret, int64_t *queue,
                         size_t queue_max, wb_error *ret_err);

/* run.start's result {"runs": [ids]} (n >= 1 ids), and its reverse (at
 * most max ids; more is -EBADMSG, as is none). */
json_t *wb_rpc_runs_json(const int64_t *ids, size_t n);
int wb_rpc_runs_decode(const json_t *result, int64_t *ids, size_t max, size_t *ret_n,
                       wb_error *ret_err);

/* run.stop's result {"run": id, "state": "aborted"} and its reverse. */
json_t *wb_rpc_run_stop_json(int64_t run, enum wb_store_run_state state);
int wb_rpc_run_stop_result_decode(const json_t *result, int64_t *ret_run,
                                  enum wb_store_run_state *ret_state, wb_error *ret_err);

/*
 * run.get's result: the run as wb_run_json() gives it, with "repetitions":
 * [{"rep", "samples", "measured_freq_hz", "bias_v", "saturated_samples",
 * "overruns", "recorded_at", "trace_path", "sha256"}] (the n recorded so
 * far, in order) and "results": the analysis as
 * wb_analysis_record_json() gives it (DESIGN.md's result fields), or
 * null before there is one. NULL on ENOMEM.
 */
json_t *wb_rpc_run_get_json(const struct wb_store_run *run, const struct wb_store_rep *reps,
                            size_t n, const struct wb_store_analysis_record *analysis);

/* subscribe's and unsubscribe's result: {"subscribed": true or false}. */
json_t *wb_rpc_subscribed_json(bool subscribed);

/* The notifications the daemon sends to subscribers. */
enum wb_rpc_notify {
	WB_RPC_NOTIFY_OTHER, /* a method this build does not know: ignore it */
	WB_RPC_NOTIFY_RUN_STATE,
	WB_RPC_NOTIFY_REP_PROGRESS,
	WB_RPC_NOTIFY_LIVE,
	WB_RPC_NOTIFY_DROPPED,
	WB_RPC_NOTIFY_REP_DONE,
	WB_RPC_NOTIFY_RUN_RESULTS,
	WB_RPC_NOTIFY_RUN_MESSAGE,
	WB_RPC_NOTIFY_MAX,
};

/* "run.state", "rep.progress", "live", "dropped", "rep.done",
 * "run.results", "run.message"; NULL for OTHER. */
const char *wb_rpc_notify_name(enum wb_rpc_notify n);

/* run.state {"run", "state", "reason"}: a run changed state; reason is
 * NULL (null) or why (an abort's, a failure's). */
struct wb_rpc_run_state {
	int64_t run;
	enum wb_store_run_state state;
	const char *reason; /* decoded: points into the params */
};
json_t *wb_rpc_notify_run_state(const struct wb_rpc_run_state *s);
int wb_rpc_run_state_decode(const json_t *params, struct wb_rpc_run_state *ret, wb_error *ret_err);

/* rep.progress {"run", "rep", "reps", "phase", "progress",
 * "measured_freq_hz", "saturated_samples", "overruns"} (p->state is not
 * sent: the run is running; decoded as WB_STORE_RUN_RUNNING). */
json_t *wb_rpc_notify_rep_progress(const struct wb_rpc_progress *p);
int wb_rpc_rep_progress_decode(const json_t *params, struct wb_rpc_progress *ret,
                               wb_error *ret_err);

/* live {"run", "rep", "t_s": [..], "lift_n": [..]}: a block of n (1..
 * WB_RPC_LIVE_MAX) points of the live view's lift, decimated to the
 * display rate (100 points a second), t_s from the start of the
 * repetition. */
struct wb_rpc_live {
	int64_t run;
	unsigned rep;
	/* When the newest point's frame left the source, CLOCK_MONOTONIC ns
	 * ("source_ns"; 0: not sent): a client on the same machine sees how
	 * late it is. */
	int64_t source_ns;
	size_t n;
	double t_s[WB_RPC_LIVE_MAX];
	double lift_n[WB_RPC_LIVE_MAX];
};
json_t *wb_rpc_notify_live(const struct wb_rpc_live *l);
int wb_rpc_live_decode(const json_t *params, struct wb_rpc_live *ret, wb_error *ret_err);

/* dropped {"count"}: count notifications were not sent to this client
 * since the last, because it read too slowly. */
json_t *wb_rpc_notify_dropped(uint64_t count);
int wb_rpc_dropped_decode(const json_t *params, uint64_t *ret_count, wb_error *ret_err);

/* rep.done {"run", "rep", "reps", "measured_freq_hz", "saturated"}: a
 * repetition recorded (its trace closed, its row written); the frequency
 * its last cycle's (NaN: null), saturated its samples at a rail. */
struct wb_rpc_rep_done {
	int64_t run;
	unsigned rep, reps;
	double measured_freq_hz;
	uint64_t saturated;
};
json_t *wb_rpc_notify_rep_done(const struct wb_rpc_rep_done *d);
int wb_rpc_rep_done_decode(const json_t *params, struct wb_rpc_rep_done *ret, wb_error *ret_err);

/* run.results {"run", "results"}: the run's results are in the database;
 * results (taken, even on failure) the analysis's as wb_result_json()
 * gives them, with more members the daemon adds. Decoded, *ret_results
 * points into params. */
json_t *wb_rpc_notify_run_results(int64_t run, json_t *results);
int wb_rpc_run_results_decode(const json_t *params, int64_t *ret_run, const json_t **ret_results,
                              wb_error *ret_err);

/* run.message {"run", "message"}: words for the technician (start the
 * motor now). Decoded, *ret_message points into params. */
json_t *wb_rpc_notify_run_message(int64_t run, const char *message);
int wb_rpc_run_message_decode(const json_t *params, int64_t *ret_run, const char **ret_message,
                              wb_error *ret_err);

/* ---- a client's side: what the daemon sends --------------------------- */

enum wb_rpc_reply_kind {
	WB_RPC_REPLY_RESULT,
	WB_RPC_REPLY_ERROR,
	WB_RPC_REPLY_NOTIFICATION,
};

/* One line from the daemon. Everything points into msg, which it owns. */
struct wb_rpc_reply {
	enum wb_rpc_reply_kind kind;
	json_t *msg;
	/* RESULT, ERROR: the request's id (null for an error about a line
	 * as a whole). */
	const json_t *id;
	const json_t *result; /* RESULT */
	/* ERROR: the JSON-RPC code, the data as sent (NULL: none), and the
	 * error as this side says it: errno wb_rpc_error_errno(code), field
	 * data.field, message data.reason (else the message). */
	int code;
	const json_t *data;
	wb_error err;
	/* NOTIFICATION: which, its method as sent, its params (NULL: none). */
	enum wb_rpc_notify notify;
	const char *method;
	const json_t *params;
};

/*
 * Parses one line from the daemon (with or without its "\n"; at most
 * WB_RPC_REPLY_MAX bytes) into *ret. 0, or -EMSGSIZE, -EBADMSG (not a
 * JSON-RPC 2.0 response or notification, naming the member; a batch), or
 * -ENOMEM, *ret untouched. Free with wb_rpc_reply_clear().
 */
int wb_rpc_reply_parse(const char *buf, size_t len, struct wb_rpc_reply *ret, wb_error *ret_err);
void wb_rpc_reply_clear(struct wb_rpc_reply *r);
