/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * libFuzzer target over the control protocol's codec (lib/rpc.c): any
 * bytes as a line the daemon reads must give a batch of requests, each
 * valid with its params in their ranges or with the error JSON-RPC says,
 * or one error for the whole line; every answer to them must encode as one
 * line of JSON that a client reads back with the same id and code. The
 * same bytes as a line a client reads must give a reply or an error, and
 * the decoders of what a reply carries must take whatever it holds. Never
 * a crash, a leak or a read past the buffer.
 *
 * Built without -fsanitize=fuzzer it is linked with replay.c, whose main()
 * replays the files or folders named on its command line: the seed
 * corpus as a regression test.
 */
#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fuzz-check.h"
#include "rpc.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* The same id: a string's bytes, null, or a number's value (a real that is
 * whole comes back an integer). */
static int same_id(const json_t *a, const json_t *b)
{
	if (json_is_integer(a) && json_is_integer(b))
		return json_integer_value(a) == json_integer_value(b);
	if (json_is_number(a) && json_is_number(b))
		return json_number_value(a) == json_number_value(b);
	return json_equal(a, b);
}

/* msg (taken) as a line: one "\n", at the end; JSON; what a client reads
 * back. */
static void check_line(json_t *msg, struct wb_rpc_reply *ret)
{
	wb_error e;
	size_t n;
	char *line;
	json_t *back;

	if (!msg)
		abort();
	line = wb_rpc_encode(msg, &n);
	json_decref(msg);
	if (!line || n < 2 || strlen(line) != n || line[n - 1] != '\n' || memchr(line, '\n', n - 1))
		abort();
	back = json_loadb(line, n, JSON_ALLOW_NUL, NULL);
	if (!back)
		abort();
	json_decref(back);
	if (ret && wb_rpc_reply_parse(line, n, ret, &e) < 0)
		abort();
	free(line);
}

/* The answer to an error: that code and id, data.field the field. */
static void check_error_answer(const json_t *id, const wb_error *err)
{
	struct wb_rpc_reply r;
	int ascii = 1;

	for (const char *c = err->field; *c; c++)
		ascii &= (unsigned char)*c < 0x80;
	check_line(wb_rpc_error_new(id, err), &r);
	if (r.kind != WB_RPC_REPLY_ERROR || r.code != wb_rpc_error_code(err) ||
	    !same_id(r.id, id ? id : json_null()) || r.err.code != wb_rpc_error_errno(r.code))
		abort();
	/* (a field cut inside a character comes back mended, U+FFFD) */
	if (ascii && strcmp(r.err.field, err->field) != 0)
		abort();
	wb_rpc_reply_clear(&r);
}

static void check_run_start(const struct wb_rpc_run_start *rs)
{
	struct wb_run_params p = rs->run;

	if (rs->nfreq < 1 || rs->nfreq > WB_RPC_SWEEP_MAX || rs->run.freq_hz != rs->freq_hz[0])
		abort();
	for (size_t i = 0; i < rs->nfreq; i++) {
		p.freq_hz = rs->freq_hz[i];
		if (wb_run_params_check(&p, NULL) < 0)
			abort();
	}
	if (rs->has_reps && (rs->reps < 1 || rs->reps > 1000))
		abort();
	if (rs->has_tare_s && !(rs->tare_s > 0 && rs->tare_s <= 60))
		abort();
	if (rs->has_settle_s && !(rs->settle_s >= 0 && rs->settle_s <= 600))
		abort();
	if (rs->has_measure_s && !(rs->measure_s > 0 && rs->measure_s <= 3600))
		abort();
	if (rs->run.operator_name) {
		size_t n = strlen(rs->run.operator_name);
		if (n < 1 || n > WB_RPC_OPERATOR_MAX)
			abort();
		for (size_t i = 0; i < n; i++)
			if ((unsigned char)rs->run.operator_name[i] < 0x20 ||
			    rs->run.operator_name[i] == 0x7f)
				abort();
	}
}

static void check_request(const struct wb_rpc_request *q)
{
	static const int codes[] = { EPROTO, ENOSYS, EINVAL, ENOMEM };
	struct wb_rpc_reply r;

	if (!q->id || !(json_is_string(q->id) || json_is_number(q->id) || json_is_null(q->id)))
		abort();
	if (q->notification && !json_is_null(q->id))
		abort();
	if (q->err.code) {
		fuzz_check_error(&q->err, q->err.code, "", codes, 4);
		/* the method is known exactly when the params are at fault;
		 * an invalid request is never a notification */
		if ((q->err.code == EINVAL) != (q->method != WB_RPC_NONE))
			abort();
		if (q->err.code == EPROTO && q->notification)
			abort();
		if ((q->err.code == EINVAL || q->err.code == ENOSYS) && !q->err.field[0])
			abort();
		check_error_answer(q->id, &q->err);
		return;
	}
	switch (q->method) {
	case WB_RPC_RUN_START:
		check_run_start(&q->p.run_start);
		break;
	case WB_RPC_RUN_GET:
		if (!q->p.run.has_run)
			abort();
		/* fall through */
	case WB_RPC_RUN_STOP:
		if (q->p.run.has_run && q->p.run.run < 1)
			abort();
		break;
	case WB_RPC_SUBSCRIBE:
		if (!(q->p.subscribe.rate_hz >= 1 && q->p.subscribe.rate_hz <= 100))
			abort();
		break;
	case WB_RPC_STATUS:
	case WB_RPC_UNSUBSCRIBE:
		if (q->params && json_object_size(q->params) != 0)
			abort();
		break;
	case WB_RPC_NONE:
	case WB_RPC_METHOD_MAX:
	default:
		abort();
	}
	if (q->params && !json_is_object(q->params))
		abort();
	check_line(wb_rpc_result_new(q->id, wb_rpc_subscribed_json(true)), &r);
	if (r.kind != WB_RPC_REPLY_RESULT || !same_id(r.id, q->id))
		abort();
	wb_rpc_reply_clear(&r);
}

/* The daemon's side. */
static void fuzz_request(const char *buf, size_t size)
{
	static const int line_codes[] = { EMSGSIZE, EBADMSG, EPROTO, ENOMEM };
	wb_error err, check;
	struct wb_rpc_batch *b;
	int lc;

	memset(&err, 0, sizeof(err));
	lc = wb_rpc_line_check(buf, size, &check);
	errno = 0;
	b = wb_rpc_parse(buf, size, &err);
	if (!b) {
		fuzz_check_error(&err, errno, "", line_codes, 4);
		if (lc < 0 && err.code != -lc)
			abort();
		check_error_answer(NULL, &err);
		return;
	}
	if (lc < 0 || b->n < 1 || b->n > WB_RPC_BATCH_MAX || (!b->array && b->n != 1))
		abort();
	json_t *answers = json_array();
	for (size_t i = 0; i < b->n; i++) {
		const struct wb_rpc_request *q = &b->req[i];
		check_request(q);
		if (!q->notification)
			json_array_append_new(answers,
			                      q->err.code
			                              ? wb_rpc_error_new(q->id, &q->err)
			                              : wb_rpc_result_new(q->id, json_object()));
	}
	if (b->array && json_array_size(answers) > 0)
		check_line(json_incref(answers), NULL);
	json_decref(answers);
	wb_rpc_batch_free(b);
}

/* A client's side: whatever the daemon's line holds. */
static void fuzz_reply(const char *buf, size_t size)
{
	static const int codes[] = { EMSGSIZE, EBADMSG, ENOMEM };
	static struct wb_rpc_live live;
	struct wb_rpc_reply r;
	wb_error e;

	memset(&e, 0, sizeof(e));
	errno = 0;
	if (wb_rpc_reply_parse(buf, size, &r, &e) < 0) {
		fuzz_check_error(&e, errno, "", codes, 3);
		return;
	}
	if (r.kind == WB_RPC_REPLY_RESULT) {
		struct wb_rpc_status st;
		int64_t ids[8], run;
		enum wb_store_run_state state;
		size_t n;
		(void)wb_rpc_status_decode(r.result, &st, ids, 8, NULL);
		(void)wb_rpc_runs_decode(r.result, ids, 8, &n, NULL);
		(void)wb_rpc_run_stop_result_decode(r.result, &run, &state, NULL);
	} else if (r.kind == WB_RPC_REPLY_ERROR) {
		if (r.err.code != wb_rpc_error_errno(r.code) || !r.err.message[0])
			abort();
	} else if (r.kind == WB_RPC_REPLY_NOTIFICATION) {
		struct wb_rpc_run_state rs;
		struct wb_rpc_progress p;
		uint64_t count;
		int k = 0;
		switch (r.notify) {
		case WB_RPC_NOTIFY_RUN_STATE:
			k = wb_rpc_run_state_decode(r.params, &rs, &e);
			break;
		case WB_RPC_NOTIFY_REP_PROGRESS:
			k = wb_rpc_rep_progress_decode(r.params, &p, &e);
			break;
		case WB_RPC_NOTIFY_LIVE:
			k = wb_rpc_live_decode(r.params, &live, &e);
			if (k == 0 && (live.n < 1 || live.n > WB_RPC_LIVE_MAX))
				abort();
			break;
		case WB_RPC_NOTIFY_DROPPED:
			k = wb_rpc_dropped_decode(r.params, &count, &e);
			break;
		case WB_RPC_NOTIFY_OTHER:
		case WB_RPC_NOTIFY_MAX:
		default:
			break;
		}
		if (k < 0 && k != -EBADMSG)
			abort();
	} else {
		abort();
	}
	wb_rpc_reply_clear(&r);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	fuzz_request((const char *)data, size);
	fuzz_reply((const char *)data, size);
	return 0;
}
