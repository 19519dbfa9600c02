/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * lib/rpc: the control protocol's codec. Every message makes the round
 * trip (built, encoded as one line, read back by the other side, decoded
 * to the same values); every standard error comes from the input that
 * should give it (bad JSON, NUL bytes, invalid UTF-8, huge numbers, deep
 * nesting, a batch of 1000, a 10 MB line, strings where numbers belong,
 * run ids that are not positive integers, missing and unknown params),
 * naming the field; the ids come back as they were sent; and generated
 * run.start requests across the working range decode to the very values
 * encoded, while their corruptions give a request or the right error.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <cmocka.h>

#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "json.h"
#include "results-json.h"
#include "rpc.h"
#include "testutil.h"

/* ---- helpers ---------------------------------------------------------- */

static struct wb_rpc_batch *parse_ok(const char *line)
{
	wb_error e = { 0 };
	struct wb_rpc_batch *b = wb_rpc_parse(line, strlen(line), &e);

	if (!b)
		fail_msg("%s: %s (%d)", line, e.message, e.code);
	return b;
}

/* One request that parses; the caller frees the batch. */
static struct wb_rpc_request *one(const char *line, struct wb_rpc_batch **ret_b)
{
	struct wb_rpc_batch *b = parse_ok(line);

	assert_false(b->array);
	assert_int_equal(b->n, 1);
	*ret_b = b;
	return &b->req[0];
}

/* msg (taken) as a line. */
static char *line_of(json_t *msg)
{
	char *s = wb_rpc_encode(msg, NULL);

	assert_non_null(s);
	json_decref(msg);
	return s;
}

/* Encodes msg (taken), checks it is one line, reads it back as a client. */
static void reply_of(json_t *msg, struct wb_rpc_reply *ret)
{
	wb_error e = { 0 };
	size_t n;
	char *line;

	assert_non_null(msg);
	line = wb_rpc_encode(msg, &n);
	assert_non_null(line);
	assert_int_equal(strlen(line), n);
	assert_true(n >= 2 && line[n - 1] == '\n');
	assert_null(memchr(line, '\n', n - 1));
	if (wb_rpc_reply_parse(line, n, ret, &e) < 0)
		fail_msg("%s: %s", line, e.message);
	free(line);
	json_decref(msg);
}

/* The answer to an error the line as a whole got: id null, code. */
static void check_line_answer(const wb_error *e, int rpc_code)
{
	struct wb_rpc_reply r;

	reply_of(wb_rpc_error_new(NULL, e), &r);
	assert_int_equal(r.kind, WB_RPC_REPLY_ERROR);
	assert_true(json_is_null(r.id));
	assert_int_equal(r.code, rpc_code);
	assert_int_equal(r.err.code, wb_rpc_error_errno(rpc_code));
	assert_string_equal(json_string_value(json_object_get(r.data, "reason")), e->message);
	wb_rpc_reply_clear(&r);
}

/* A line that gets one error as a whole. */
static void line_fails_n(const char *buf, size_t len, int code, int rpc_code)
{
	wb_error e = { 0 };
	struct wb_rpc_batch *b;

	errno = 0;
	b = wb_rpc_parse(buf, len, &e);
	if (b)
		fail_msg("%.80s: parsed, expected error %d", buf, code);
	if (e.code != code)
		fail_msg("%.80s: error %d (%s), expected %d", buf, e.code, e.message, code);
	assert_int_equal(errno, code);
	assert_int_equal(e.kind, WB_ERROR_INPUT);
	assert_true(e.message[0] != 0);
	assert_int_equal(wb_rpc_error_code(&e), rpc_code);
	check_line_answer(&e, rpc_code);
}

static void line_fails(const char *line, int code, int rpc_code)
{
	line_fails_n(line, strlen(line), code, rpc_code);
}

/*
 * A line of one request that is refused with code, naming field; the
 * answer carries the id id_text (JSON) and data.field.
 */
static void req_fails(const char *line, int code, const char *field, const char *id_text)
{
	struct wb_rpc_batch *b;
	struct wb_rpc_request *q = one(line, &b);
	struct wb_rpc_reply r;
	json_t *want_id = json_loads(id_text, JSON_DECODE_ANY, NULL);

	if (q->err.code != code)
		fail_msg("%s: error %d (%s: %s), expected %d", line, q->err.code, q->err.field,
		         q->err.message, code);
	assert_int_equal(q->err.kind, WB_ERROR_INPUT);
	if (strcmp(q->err.field, field) != 0)
		fail_msg("%s: field \"%s\" (%s), expected \"%s\"", line, q->err.field,
		         q->err.message, field);
	assert_true(q->err.message[0] != 0);
	assert_non_null(want_id);
	assert_true(json_equal(q->id, want_id));
	reply_of(wb_rpc_error_new(q->id, &q->err), &r);
	assert_int_equal(r.kind, WB_RPC_REPLY_ERROR);
	assert_int_equal(r.code, wb_rpc_error_code(&q->err));
	assert_true(json_equal(r.id, want_id));
	if (field[0])
		assert_string_equal(json_string_value(json_object_get(r.data, "field")), field);
	else
		assert_null(json_object_get(r.data, "field"));
	assert_int_equal(r.err.code, code);
	assert_string_equal(r.err.field, field);
	wb_rpc_reply_clear(&r);
	json_decref(want_id);
	wb_rpc_batch_free(b);
}

/* A request with these params (a JSON object's text) refused as invalid
 * params, naming field. */
static void params_fail(const char *method, const char *params, const char *field)
{
	char line[4096];

	snprintf(line, sizeof(line),
	         "{\"jsonrpc\":\"2.0\",\"method\":\"%s\",\"params\":%s,\"id\":9}", method, params);
	req_fails(line, EINVAL, field, "9");
}

/* run.start with the five params it needs and the members extra gives
 * ("\"reps\":3"): one of the five that extra names is left out of them. */
static void start_line(char *line, size_t size, const char *extra)
{
	static const struct {
		const char *key, *member;
	} base[] = {
		{ "\"wing\":", "\"wing\":\"Wing8235\"" },
		{ "\"veins_mm\":", "\"veins_mm\":[0.5,0.8]" },
		{ "\"freq_hz\":", "\"freq_hz\":20" },
		{ "\"amplitude_deg\":", "\"amplitude_deg\":45" },
		{ "\"k\":", "\"k\":1.282" },
	};
	char members[1024] = "";

	for (size_t i = 0; i < sizeof(base) / sizeof(base[0]); i++)
		if (!strstr(extra, base[i].key)) {
			if (members[0])
				strcat(members, ",");
			strcat(members, base[i].member);
		}
	snprintf(line, size,
	         "{\"jsonrpc\":\"2.0\",\"method\":\"run.start\",\"params\":{%s%s%s},\"id\":1}",
	         members, members[0] && extra[0] ? "," : "", extra);
}

static void start_fails(const char *extra, const char *field)
{
	char line[8192];

	start_line(line, sizeof(line), extra);
	req_fails(line, EINVAL, field, "1");
}

static struct wb_rpc_batch *start_parses(const char *extra)
{
	char line[8192];
	struct wb_rpc_batch *b;
	struct wb_rpc_request *q;

	start_line(line, sizeof(line), extra);
	q = one(line, &b);
	if (q->err.code)
		fail_msg("%s: %s: %s", line, q->err.field, q->err.message);
	assert_int_equal(q->method, WB_RPC_RUN_START);
	return b;
}

/* ---- codes ------------------------------------------------------------ */

static void test_codes(void **state)
{
	static const struct {
		int errno_code, rpc;
	} pairs[] = {
		{ EBADMSG, -32700 },  { EPROTO, -32600 },    { ENOSYS, -32601 },
		{ EINVAL, -32602 },   { EPERM, -32001 },     { ENOENT, -32002 },
		{ EBUSY, -32003 },    { EMSGSIZE, -32004 },  { EUSERS, -32005 },
		{ EALREADY, -32006 }, { ESHUTDOWN, -32007 },
	};
	wb_error e;

	(void)state;
	for (size_t i = 0; i < sizeof(pairs) / sizeof(pairs[0]); i++) {
		wb_error_set(&e, pairs[i].errno_code, NULL, 0, NULL, "x");
		assert_int_equal(wb_rpc_error_code(&e), pairs[i].rpc);
		assert_int_equal(wb_rpc_error_errno(pairs[i].rpc), pairs[i].errno_code);
		assert_string_not_equal(wb_rpc_error_message(pairs[i].rpc), "Error");
	}
	/* the other spellings of the same meaning */
	wb_error_set(&e, ERANGE, NULL, 0, NULL, "x");
	assert_int_equal(wb_rpc_error_code(&e), -32602);
	wb_error_set(&e, EACCES, NULL, 0, NULL, "x");
	assert_int_equal(wb_rpc_error_code(&e), -32001);
	wb_error_set(&e, EAGAIN, NULL, 0, NULL, "x");
	assert_int_equal(wb_rpc_error_code(&e), -32003);
	/* failures are internal errors */
	for (int c = 0; c < 4; c++) {
		static const int failures[] = { ENOMEM, EIO, ENOSPC, EROFS };
		wb_error_set(&e, failures[c], NULL, 0, NULL, "x");
		assert_int_equal(wb_rpc_error_code(&e), -32603);
	}
	assert_int_equal(wb_rpc_error_code(NULL), -32603);
	memset(&e, 0, sizeof(e));
	assert_int_equal(wb_rpc_error_code(&e), -32603);
	assert_int_equal(wb_rpc_error_errno(-32603), EIO);
	assert_int_equal(wb_rpc_error_errno(-32099), EIO);
	assert_string_equal(wb_rpc_error_message(-32700), "Parse error");
	assert_string_equal(wb_rpc_error_message(-32600), "Invalid Request");
	assert_string_equal(wb_rpc_error_message(-32601), "Method not found");
	assert_string_equal(wb_rpc_error_message(-32602), "Invalid params");
	assert_string_equal(wb_rpc_error_message(-32603), "Internal error");
	assert_string_equal(wb_rpc_error_message(-32050), "Server error");
	assert_string_equal(wb_rpc_error_message(7), "Error");

	assert_string_equal(wb_rpc_method_name(WB_RPC_RUN_START), "run.start");
	assert_null(wb_rpc_method_name(WB_RPC_NONE));
	assert_null(wb_rpc_method_name(WB_RPC_METHOD_MAX));
	for (int m = 1; m < WB_RPC_METHOD_MAX; m++)
		assert_int_equal(wb_rpc_method_privileged((enum wb_rpc_method)m),
		                 m == WB_RPC_RUN_START || m == WB_RPC_RUN_STOP);
	for (int p = 0; p < WB_RPC_PHASE_MAX; p++) {
		enum wb_rpc_phase back;
		assert_int_equal(wb_rpc_phase_from_name(wb_rpc_phase_name((enum wb_rpc_phase)p),
		                                        &back),
		                 0);
		assert_int_equal(back, p);
	}
	assert_null(wb_rpc_phase_name(WB_RPC_PHASE_MAX));
	enum wb_rpc_phase ph;
	assert_int_equal(wb_rpc_phase_from_name("Tare", &ph), -EINVAL);
	assert_int_equal(wb_rpc_phase_from_name(NULL, &ph), -EINVAL);
}

/* ---- lines ------------------------------------------------------------ */

static void test_line_check(void **state)
{
	size_t big = 10 * 1024 * 1024;
	char *buf = malloc(big);
	wb_error e;

	(void)state;
	assert_non_null(buf);
	memset(buf, ' ', big);
	/* the longest line: 65535 bytes and its newline (or without it) */
	buf[WB_RPC_LINE_MAX - 1] = '\n';
	assert_int_equal(wb_rpc_line_check(buf, WB_RPC_LINE_MAX, &e), 0);
	assert_int_equal(wb_rpc_line_check(buf, WB_RPC_LINE_MAX - 1, NULL), 0);
	/* a byte more: a full buffer without a newline is too long already */
	buf[WB_RPC_LINE_MAX - 1] = ' ';
	assert_int_equal(wb_rpc_line_check(buf, WB_RPC_LINE_MAX, &e), -EMSGSIZE);
	assert_int_equal(e.kind, WB_ERROR_INPUT);
	assert_int_equal(wb_rpc_error_code(&e), WB_RPC_LINE_TOO_LONG);
	buf[WB_RPC_LINE_MAX] = '\n';
	assert_int_equal(wb_rpc_line_check(buf, WB_RPC_LINE_MAX + 1, &e), -EMSGSIZE);
	/* 10 MB: too long, answered with id null, -32004 */
	const char *head =
		"{\"jsonrpc\":\"2.0\",\"method\":\"status\",\"id\":1,\"params\":{\"x\":\"";
	memcpy(buf, head, strlen(head));
	buf[big - 3] = '"';
	buf[big - 2] = '}';
	buf[big - 1] = '\n';
	line_fails_n(buf, big, EMSGSIZE, -32004);
	/* a NUL byte anywhere: a parse error, its place said */
	assert_int_equal(wb_rpc_line_check("{\"a\":\0}", 7, &e), -EBADMSG);
	assert_string_equal(e.message, "byte 6: a NUL byte");
	line_fails_n("{\"jsonrpc\":\"2.0\",\"method\":\"status\",\"id\":1}\0", 43, EBADMSG, -32700);
	line_fails_n("\0", 1, EBADMSG, -32700);
	/* a newline before the end: the reader split the line wrongly */
	assert_int_equal(wb_rpc_line_check("{}\n{}\n", 6, &e), -EBADMSG);
	/* the line end itself and a \r before it are fine */
	struct wb_rpc_batch *b = parse_ok(
		"{\"jsonrpc\":\"2.0\",\"method\":\"status\",\"id\":1}\r\n");
	assert_int_equal(b->req[0].err.code, 0);
	wb_rpc_batch_free(b);
	assert_int_equal(wb_rpc_line_check("", 0, &e), 0);
	free(buf);
}

static void test_parse_errors(void **state)
{
	static const char *const bad[] = {
		"",
		"   ",
		"\n",
		"{",
		"nope",
		"{'jsonrpc':'2.0'}",
		"{\"jsonrpc\":\"2.0\",\"method\":\"status\",}",
		"{\"jsonrpc\":\"2.0\",\"method\":\"status\"} {}",
		"{\"jsonrpc\":\"2.0\",\"method\":\"status\",\"id\":1}x",
		"[{\"jsonrpc\":\"2.0\",\"method\":\"status\",\"id\":1},",
		"{\"jsonrpc\":\"2.0\",\"method\":\"status\",\"id\":01}",
		"{\"jsonrpc\":\"2.0\",\"method\":\"status\",\"id\":NaN}",
		"{\"jsonrpc\":\"2.0\",\"method\":\"status\",\"id\":Infinity}",
		"{\"jsonrpc\":\"2.0\",\"method\":\"status\",\"id\":0x10}",
		"{\"jsonrpc\":\"2.0\",\"method\":\"status\",\"id\":+1}",
		"{\"jsonrpc\":\"2.0\",\"method\":\"status\",\"id\":.5}",
		/* a BOM is not JSON white space */
		"\xef\xbb\xbf{\"jsonrpc\":\"2.0\",\"method\":\"status\",\"id\":1}",
		/* invalid UTF-8: a stray byte, an overlong '/', a surrogate, a
		 * sequence cut short, beyond U+10FFFF, outside a string */
		"{\"jsonrpc\":\"2.0\",\"method\":\"st\xff\",\"id\":1}",
		"{\"jsonrpc\":\"2.0\",\"method\":\"\xc0\xaf\",\"id\":1}",
		"{\"jsonrpc\":\"2.0\",\"method\":\"\xed\xa0\x80\",\"id\":1}",
		"{\"jsonrpc\":\"2.0\",\"method\":\"\xe2\x82\",\"id\":1}",
		"{\"jsonrpc\":\"2.0\",\"method\":\"\xf4\x90\x80\x80\",\"id\":1}",
		"{\"jsonrpc\":\"2.0\",\"method\":\"status\",\"id\":1}\xc3",
		/* an escape that is no character */
		"{\"jsonrpc\":\"2.0\",\"method\":\"\\ud800\",\"id\":1}",
		"{\"jsonrpc\":\"2.0\",\"method\":\"\\x41\",\"id\":1}",
		/* a raw control byte in a string */
		"{\"jsonrpc\":\"2.0\",\"method\":\"sta\ttus\",\"id\":1}",
		/* numbers no double or 64-bit integer holds */
		"{\"jsonrpc\":\"2.0\",\"method\":\"run.get\",\"params\":{\"run\":1e400},\"id\":1}",
		"{\"jsonrpc\":\"2.0\",\"method\":\"run.get\",\"params\":{\"run\":-1e400},\"id\":1}",
		"{\"jsonrpc\":\"2.0\",\"method\":\"run.get\",\"params\":{\"run\":18446744073709551616},"
		"\"id\":1}",
		"{\"jsonrpc\":\"2.0\",\"method\":\"run.get\",\"params\":{\"run\":9223372036854775808},"
		"\"id\":1}",
		"{\"jsonrpc\":\"2.0\",\"method\":\"status\",\"id\":-9223372036854775809}",
		"{\"jsonrpc\":\"2.0\",\"method\":\"run.start\",\"params\":{\"freq_hz\":[20,1e999]},"
		"\"id\":1}",
	};

	(void)state;
	for (size_t i = 0; i < sizeof(bad) / sizeof(bad[0]); i++)
		line_fails(bad[i], EBADMSG, -32700);
	/* the place is in the reason */
	wb_error e;
	assert_null(wb_rpc_parse("{\"a\":1e400}", 11, &e));
	assert_non_null(strstr(e.message, "byte"));
	assert_non_null(strstr(e.message, "1e400"));
	/* tiny numbers are zero, not an error */
	struct wb_rpc_batch *b;
	struct wb_rpc_request *q =
		one("{\"jsonrpc\":\"2.0\",\"method\":\"subscribe\",\"params\":{\"rate_hz\":1e-400},"
	            "\"id\":1}",
	            &b);
	assert_int_equal(q->err.code, EINVAL);
	assert_string_equal(q->err.field, "rate_hz");
	wb_rpc_batch_free(b);
}

/* n arrays nested around a request's params member. */
static char *nested(unsigned n)
{
	size_t size = 64 + 2 * n + 64;
	char *s = malloc(size), *p = s;

	assert_non_null(s);
	p += sprintf(p, "{\"jsonrpc\":\"2.0\",\"method\":\"status\",\"params\":{\"x\":");
	for (unsigned i = 0; i < n; i++)
		*p++ = '[';
	for (unsigned i = 0; i < n; i++)
		*p++ = ']';
	sprintf(p, "},\"id\":1}");
	return s;
}

static void test_invalid_requests(void **state)
{
	struct wb_rpc_batch *b;
	char *s;

	(void)state;
	/* valid JSON that is neither a request nor a batch */
	line_fails("42", EPROTO, -32600);
	line_fails("\"status\"", EPROTO, -32600);
	line_fails("null", EPROTO, -32600);
	line_fails("true", EPROTO, -32600);
	line_fails("[]", EPROTO, -32600);
	line_fails(" [ ] ", EPROTO, -32600);
	/* duplicate keys, a key with a NUL: refused, not guessed at */
	line_fails("{\"jsonrpc\":\"2.0\",\"method\":\"status\",\"method\":\"run.stop\",\"id\":1}",
	           EPROTO, -32600);
	line_fails("{\"jsonrpc\":\"2.0\",\"method\":\"run.get\",\"params\":{\"run\":1,\"run\":2},"
	           "\"id\":1}",
	           EPROTO, -32600);
	line_fails("{\"jsonrpc\":\"2.0\",\"method\":\"status\",\"i\\u0000d\":1}", EPROTO, -32600);

	/* nesting: 32 levels in all are fine (here the params refuse "x"), 33
	 * are not, nor jansson's own limit */
	s = nested(WB_RPC_DEPTH_MAX - 2);
	b = parse_ok(s);
	assert_int_equal(b->req[0].err.code, EINVAL);
	assert_string_equal(b->req[0].err.field, "x");
	wb_rpc_batch_free(b);
	free(s);
	s = nested(WB_RPC_DEPTH_MAX - 1);
	line_fails(s, EPROTO, -32600);
	free(s);
	s = nested(5000);
	line_fails(s, EPROTO, -32600);
	free(s);
	s = malloc(40002);
	memset(s, '[', 20000);
	memset(s + 20000, ']', 20000);
	s[40000] = 0;
	line_fails(s, EPROTO, -32600);
	free(s);

	/* the envelope, member by member; the id is answered when it can be */
	req_fails("{\"method\":\"status\",\"id\":1}", EPROTO, "jsonrpc", "1");
	req_fails("{\"jsonrpc\":\"1.0\",\"method\":\"status\",\"id\":1}", EPROTO, "jsonrpc", "1");
	req_fails("{\"jsonrpc\":2.0,\"method\":\"status\",\"id\":1}", EPROTO, "jsonrpc", "1");
	req_fails("{\"jsonrpc\":\"2.0\\u0000\",\"method\":\"status\",\"id\":1}", EPROTO, "jsonrpc",
	          "1");
	req_fails("{\"jsonrpc\":\"2.0\",\"id\":\"a\"}", EPROTO, "method", "\"a\"");
	req_fails("{\"jsonrpc\":\"2.0\",\"method\":1,\"id\":1}", EPROTO, "method", "1");
	req_fails("{\"jsonrpc\":\"2.0\",\"method\":null,\"id\":1}", EPROTO, "method", "1");
	req_fails("{\"jsonrpc\":\"2.0\",\"method\":\"status\",\"params\":\"x\",\"id\":1}", EPROTO,
	          "params", "1");
	req_fails("{\"jsonrpc\":\"2.0\",\"method\":\"status\",\"params\":null,\"id\":1}", EPROTO,
	          "params", "1");
	req_fails("{\"jsonrpc\":\"2.0\",\"method\":\"status\",\"params\":3,\"id\":1}", EPROTO,
	          "params", "1");
	req_fails("{\"jsonrpc\":\"2.0\",\"method\":\"status\",\"id\":{\"a\":1}}", EPROTO, "id",
	          "null");
	req_fails("{\"jsonrpc\":\"2.0\",\"method\":\"status\",\"id\":[1]}", EPROTO, "id", "null");
	req_fails("{\"jsonrpc\":\"2.0\",\"method\":\"status\",\"id\":true}", EPROTO, "id", "null");
	req_fails("{\"jsonrpc\":\"2.0\",\"method\":\"status\",\"id\":1,\"extra\":0}", EPROTO,
	          "extra", "1");
	req_fails("{\"jsonrpc\":\"2.0\",\"method\":\"status\",\"id\":1,\"result\":0}", EPROTO,
	          "result", "1");
	req_fails("{}", EPROTO, "jsonrpc", "null");
	req_fails("{\"jsonrpc\":\"2.0\",\"method\":\"status\",\"\":1}", EPROTO, "\"\"", "null");
	/* a request that is not valid is answered even without an id */
	b = parse_ok("{\"jsonrpc\":\"2.0\",\"method\":1,\"params\":\"bar\"}");
	assert_false(b->req[0].notification);
	assert_int_equal(b->req[0].err.code, EPROTO);
	assert_true(json_is_null(b->req[0].id));
	wb_rpc_batch_free(b);

	/* methods */
	req_fails("{\"jsonrpc\":\"2.0\",\"method\":\"nope\",\"id\":1}", ENOSYS, "method", "1");
	req_fails("{\"jsonrpc\":\"2.0\",\"method\":\"Status\",\"id\":1}", ENOSYS, "method", "1");
	req_fails("{\"jsonrpc\":\"2.0\",\"method\":\"status \",\"id\":1}", ENOSYS, "method", "1");
	req_fails("{\"jsonrpc\":\"2.0\",\"method\":\"\",\"id\":1}", ENOSYS, "method", "1");
	req_fails("{\"jsonrpc\":\"2.0\",\"method\":\"rpc.discover\",\"id\":1}", ENOSYS, "method",
	          "1");
	req_fails("{\"jsonrpc\":\"2.0\",\"method\":\"run.get\\u0000x\",\"params\":{\"run\":1},"
	          "\"id\":1}",
	          ENOSYS, "method", "1");
	/* params by position: not these methods' way (an empty array is none) */
	req_fails("{\"jsonrpc\":\"2.0\",\"method\":\"run.get\",\"params\":[7],\"id\":1}", EINVAL,
	          "params", "1");
	b = parse_ok("{\"jsonrpc\":\"2.0\",\"method\":\"status\",\"params\":[],\"id\":1}");
	assert_int_equal(b->req[0].err.code, 0);
	assert_null(b->req[0].params);
	wb_rpc_batch_free(b);

	/* a notification is never answered, whatever its fault past the
	 * envelope */
	b = parse_ok("{\"jsonrpc\":\"2.0\",\"method\":\"nope\"}");
	assert_true(b->req[0].notification);
	assert_int_equal(b->req[0].err.code, ENOSYS);
	wb_rpc_batch_free(b);
	b = parse_ok("{\"jsonrpc\":\"2.0\",\"method\":\"run.get\",\"params\":{\"run\":0}}");
	assert_true(b->req[0].notification);
	assert_int_equal(b->req[0].err.code, EINVAL);
	wb_rpc_batch_free(b);
	b = parse_ok("{\"jsonrpc\":\"2.0\",\"method\":\"unsubscribe\"}");
	assert_true(b->req[0].notification);
	assert_int_equal(b->req[0].err.code, 0);
	assert_int_equal(b->req[0].method, WB_RPC_UNSUBSCRIBE);
	wb_rpc_batch_free(b);
}

/* ---- ids -------------------------------------------------------------- */

/* Whether a and b are the same id: the same string (bytes), null, or the
 * same number (1.0 comes back as 1: the same JSON number). */
static bool same_id(const json_t *a, const json_t *b)
{
	if (json_is_integer(a) && json_is_integer(b))
		return json_integer_value(a) == json_integer_value(b);
	if (json_is_number(a) && json_is_number(b))
		return json_number_value(a) == json_number_value(b);
	return json_equal(a, b);
}

static void check_id(const char *id_text)
{
	char line[512];
	struct wb_rpc_batch *b;
	struct wb_rpc_request *q;
	struct wb_rpc_reply r;
	json_t *want = json_loads(id_text, JSON_DECODE_ANY | JSON_ALLOW_NUL, NULL);

	assert_non_null(want);
	snprintf(line, sizeof(line), "{\"id\":%s,\"jsonrpc\":\"2.0\",\"method\":\"status\"}",
	         id_text);
	q = one(line, &b);
	assert_int_equal(q->err.code, 0);
	assert_false(q->notification);
	assert_true(json_equal(q->id, want));
	/* a result and an error both carry it back */
	reply_of(wb_rpc_result_new(q->id, wb_rpc_subscribed_json(true)), &r);
	assert_int_equal(r.kind, WB_RPC_REPLY_RESULT);
	if (!same_id(r.id, want))
		fail_msg("id %s came back as something else", id_text);
	wb_rpc_reply_clear(&r);
	wb_error e;
	wb_error_set(&e, ENOENT, NULL, 0, "run", "no run 7");
	reply_of(wb_rpc_error_new(q->id, &e), &r);
	assert_int_equal(r.kind, WB_RPC_REPLY_ERROR);
	assert_int_equal(r.code, -32002);
	assert_true(same_id(r.id, want));
	wb_rpc_reply_clear(&r);
	json_decref(want);
	wb_rpc_batch_free(b);
}

static void test_ids(void **state)
{
	static const char *const ids[] = {
		"1",
		"0",
		"-5",
		"9223372036854775807",
		"-9223372036854775808",
		"1.5",
		"1.0",
		"-0.0",
		"1e300",
		"2.5e-300",
		"0.1",
		"\"abc\"",
		"\"\"",
		"\"a\\u0000b\"",
		"\"\\n\\t\\\"\\\\\\u001f\\u007f\"",
		"\"caf\xc3\xa9 \xf0\x9f\x90\x9d\"",
		"null",
	};

	(void)state;
	for (size_t i = 0; i < sizeof(ids) / sizeof(ids[0]); i++)
		check_id(ids[i]);
	/* the text of an integer id is exact, also at the ends */
	struct wb_rpc_batch *b;
	struct wb_rpc_request *q =
		one("{\"jsonrpc\":\"2.0\",\"method\":\"status\",\"id\":-9223372036854775808}", &b);
	char *line = line_of(wb_rpc_result_new(q->id, json_object()));
	assert_non_null(strstr(line, "\"id\":-9223372036854775808}\n"));
	free(line);
	wb_rpc_batch_free(b);
	/* no id: a notification, answered with nothing */
	q = one("{\"jsonrpc\":\"2.0\",\"method\":\"status\"}", &b);
	assert_true(q->notification);
	assert_true(json_is_null(q->id));
	wb_rpc_batch_free(b);
}

/* Whether a and b hold the same values, numbers compared as numbers (the
 * real 20.0 is written "20" and read back as an integer). */
static bool same_json(const json_t *a, const json_t *b)
{
	const char *key;
	json_t *v;
	size_t i;

	if (json_is_number(a) && json_is_number(b))
		return same_id(a, b);
	if (json_typeof(a) != json_typeof(b))
		return false;
	if (json_is_array(a)) {
		if (json_array_size(a) != json_array_size(b))
			return false;
		json_array_foreach (a, i, v)
			if (!same_json(v, json_array_get(b, i)))
				return false;
		return true;
	}
	if (json_is_object(a)) {
		if (json_object_size(a) != json_object_size(b))
			return false;
		json_object_foreach ((json_t *)a, key, v)
			if (!json_object_get(b, key) || !same_json(v, json_object_get(b, key)))
				return false;
		return true;
	}
	return json_equal(a, b);
}

/* ---- batches ---------------------------------------------------------- */

static void test_batch(void **state)
{
	struct wb_rpc_batch *b;
	char *s, *p;

	(void)state;
	/* JSON-RPC 2.0's own examples */
	b = parse_ok("[1,2,3]");
	assert_true(b->array);
	assert_int_equal(b->n, 3);
	for (size_t i = 0; i < 3; i++) {
		assert_int_equal(b->req[i].err.code, EPROTO);
		assert_false(b->req[i].notification);
		assert_true(json_is_null(b->req[i].id));
	}
	wb_rpc_batch_free(b);
	b = parse_ok("[1]");
	assert_true(b->array);
	assert_int_equal(b->n, 1);
	wb_rpc_batch_free(b);

	/* a mix: answers for all but the notifications, in one array */
	b = parse_ok(
		"[{\"jsonrpc\":\"2.0\",\"method\":\"status\",\"id\":\"1\"},"
		"{\"jsonrpc\":\"2.0\",\"method\":\"subscribe\",\"params\":{\"live\":false}},"
		"{\"foo\":\"boo\"},"
		"{\"jsonrpc\":\"2.0\",\"method\":\"nope\",\"id\":\"5\"},"
		"{\"jsonrpc\":\"2.0\",\"method\":\"run.get\",\"params\":{\"run\":7},\"id\":\"9\"},"
		"[{\"jsonrpc\":\"2.0\",\"method\":\"status\",\"id\":2}]]");
	assert_true(b->array);
	assert_int_equal(b->n, 6);
	assert_int_equal(b->req[0].method, WB_RPC_STATUS);
	assert_int_equal(b->req[0].err.code, 0);
	assert_true(b->req[1].notification);
	assert_int_equal(b->req[1].err.code, 0);
	assert_false(b->req[1].p.subscribe.live);
	assert_int_equal(b->req[2].err.code, EPROTO);
	assert_int_equal(b->req[3].err.code, ENOSYS);
	assert_int_equal(b->req[4].method, WB_RPC_RUN_GET);
	assert_int_equal(b->req[4].p.run.run, 7);
	/* a batch inside a batch is one invalid request */
	assert_int_equal(b->req[5].err.code, EPROTO);
	json_t *answers = json_array();
	for (size_t i = 0; i < b->n; i++) {
		const struct wb_rpc_request *q = &b->req[i];
		if (q->notification)
			continue;
		json_array_append_new(answers, q->err.code
		                                       ? wb_rpc_error_new(q->id, &q->err)
		                                       : wb_rpc_result_new(q->id, json_object()));
	}
	s = wb_rpc_encode(answers, NULL);
	assert_string_equal(s,
	                    "[{\"jsonrpc\":\"2.0\",\"result\":{},\"id\":\"1\"},"
	                    "{\"jsonrpc\":\"2.0\",\"error\":{\"code\":-32600,\"message\":\"Invalid Request\","
	                    "\"data\":{\"field\":\"jsonrpc\",\"reason\":\"expected \\\"2.0\\\", got nothing\"}},"
	                    "\"id\":null},"
	                    "{\"jsonrpc\":\"2.0\",\"error\":{\"code\":-32601,\"message\":\"Method not found\","
	                    "\"data\":{\"field\":\"method\",\"reason\":\"no method \\\"nope\\\"\"}},\"id\":\"5\"},"
	                    "{\"jsonrpc\":\"2.0\",\"result\":{},\"id\":\"9\"},"
	                    "{\"jsonrpc\":\"2.0\",\"error\":{\"code\":-32600,\"message\":\"Invalid Request\","
	                    "\"data\":{\"reason\":\"expected a request (an object), got an array\"}},"
	                    "\"id\":null}]\n");
	free(s);
	json_decref(answers);
	wb_rpc_batch_free(b);

	/* a batch of notifications only: nothing to answer */
	b = parse_ok("[{\"jsonrpc\":\"2.0\",\"method\":\"status\"},"
	             "{\"jsonrpc\":\"2.0\",\"method\":\"unsubscribe\"}]");
	for (size_t i = 0; i < b->n; i++)
		assert_true(b->req[i].notification);
	wb_rpc_batch_free(b);

	/* the size limit: 100 requests are a batch, 101 and 1000 are not */
	const char *req = "{\"jsonrpc\":\"2.0\",\"method\":\"status\",\"id\":1},";
	size_t rl = strlen(req);
	s = malloc(1000 * rl + 8);
	for (unsigned n = 99; n <= 1000; n = n < 102 ? n + 1 : 1000) {
		p = s;
		*p++ = '[';
		for (unsigned i = 0; i < n; i++, p += rl)
			memcpy(p, req, rl);
		p[-1] = ']';
		*p = 0;
		if (n <= WB_RPC_BATCH_MAX) {
			b = parse_ok(s);
			assert_int_equal(b->n, n);
			for (unsigned i = 0; i < n; i++)
				assert_int_equal(b->req[i].err.code, 0);
			wb_rpc_batch_free(b);
		} else {
			line_fails(s, EPROTO, -32600);
		}
		if (n == 1000)
			break;
	}
	free(s);
}

/* ---- run.start -------------------------------------------------------- */

static void test_run_start(void **state)
{
	struct wb_rpc_batch *b;
	const struct wb_rpc_run_start *rs;

	(void)state;
	b = start_parses("");
	rs = &b->req[0].p.run_start;
	assert_string_equal(rs->run.wing, "Wing8235");
	assert_true(rs->run.inner_mm == 0.5 && rs->run.outer_mm == 0.8);
	assert_true(isnan(rs->run.mass_g));
	assert_int_equal(rs->nfreq, 1);
	assert_true(rs->freq_hz[0] == 20 && rs->run.freq_hz == 20);
	assert_true(rs->run.amplitude_deg == 45 && rs->run.k == 1.282);
	assert_null(rs->run.operator_name);
	assert_false(rs->has_reps || rs->has_tare_s || rs->has_settle_s || rs->has_measure_s);
	assert_true(wb_rpc_method_privileged(b->req[0].method));
	wb_rpc_batch_free(b);

	/* everything given; zero is a value, never "not given" */
	b = start_parses("\"wing_mass_g\":1.55,\"reps\":3,\"tare_s\":0.5,\"settle_s\":0,"
	                 "\"measure_s\":4,\"operator\":\"J. Lee\",\"freq_hz\":[15,20.5,25,20]");
	rs = &b->req[0].p.run_start;
	assert_true(rs->run.mass_g == 1.55);
	assert_true(rs->has_reps && rs->reps == 3);
	assert_true(rs->has_tare_s && rs->tare_s == 0.5);
	assert_true(rs->has_settle_s && rs->settle_s == 0);
	assert_true(rs->has_measure_s && rs->measure_s == 4);
	assert_string_equal(rs->run.operator_name, "J. Lee");
	assert_int_equal(rs->nfreq, 4);
	assert_true(rs->freq_hz[0] == 15 && rs->freq_hz[1] == 20.5 && rs->freq_hz[2] == 25 &&
	            rs->freq_hz[3] == 20);
	assert_true(rs->run.freq_hz == 15);
	wb_rpc_batch_free(b);
	b = start_parses("\"freq_hz\":[20],\"wing\":\"Wing00\",\"k\":1,\"amplitude_deg\":179.9");
	assert_int_equal(b->req[0].p.run_start.nfreq, 1);
	wb_rpc_batch_free(b);

	/* what is missing, named */
	params_fail("run.start", "{}", "wing");
	start_fails("\"wing\":null", "wing");
	params_fail("run.start", "{\"wing\":\"Wing8235\"}", "veins_mm");
	params_fail("run.start", "{\"wing\":\"Wing8235\",\"veins_mm\":[0.5,0.8]}", "freq_hz");
	params_fail("run.start", "{\"wing\":\"Wing8235\",\"veins_mm\":[0.5,0.8],\"freq_hz\":20}",
	            "amplitude_deg");
	params_fail("run.start",
	            "{\"wing\":\"Wing8235\",\"veins_mm\":[0.5,0.8],\"freq_hz\":20,"
	            "\"amplitude_deg\":45}",
	            "k");
	req_fails("{\"jsonrpc\":\"2.0\",\"method\":\"run.start\",\"id\":1}", EINVAL, "wing", "1");
	/* unknown params refused, named, before anything else */
	start_fails("\"freq\":20", "freq");
	start_fails("\"Wing\":\"Wing8235\"", "Wing");
	start_fails("\"\":20", "\"\"");
	start_fails("\"rig\":\"/etc/shadow\"", "rig");
	start_fails("\"wing_mass_g\":1,\"\\u001b[31m\":1", "?[31m");
	/* strings where numbers belong, and other types */
	start_fails("\"freq_hz\":\"20\"", "freq_hz");
	start_fails("\"freq_hz\":true", "freq_hz");
	start_fails("\"freq_hz\":null", "freq_hz");
	start_fails("\"freq_hz\":{\"hz\":20}", "freq_hz");
	start_fails("\"freq_hz\":[15,\"20\",25]", "freq_hz[1]");
	start_fails("\"freq_hz\":[15,[20]]", "freq_hz[1]");
	start_fails("\"amplitude_deg\":\"45\"", "amplitude_deg");
	start_fails("\"k\":\"1.282\"", "k");
	start_fails("\"wing_mass_g\":\"1.5\"", "wing_mass_g");
	start_fails("\"wing_mass_g\":null", "wing_mass_g");
	start_fails("\"veins_mm\":\"0.5,0.8\"", "veins_mm");
	start_fails("\"veins_mm\":[0.5,\"0.8\"]", "veins_mm[1]");
	start_fails("\"veins_mm\":[\"0.5\",0.8]", "veins_mm[0]");
	start_fails("\"veins_mm\":[0.5]", "veins_mm");
	start_fails("\"veins_mm\":[0.5,0.8,1]", "veins_mm");
	start_fails("\"wing\":8235", "wing");
	start_fails("\"reps\":\"10\"", "reps");
	start_fails("\"tare_s\":\"1\"", "tare_s");
	start_fails("\"settle_s\":false", "settle_s");
	start_fails("\"measure_s\":[4]", "measure_s");
	start_fails("\"operator\":7", "operator");
	/* values out of range: wb_run_params_check's words and field */
	start_fails("\"wing\":\"Wing99\"", "wing");
	start_fails("\"wing\":\"Wing8235\\u0000x\"", "wing");
	start_fails("\"wing\":\"\"", "wing");
	start_fails("\"veins_mm\":[0,0.8]", "veins_mm");
	start_fails("\"veins_mm\":[0.5,-0.8]", "veins_mm");
	start_fails("\"wing_mass_g\":0", "wing_mass_g");
	start_fails("\"wing_mass_g\":-1", "wing_mass_g");
	start_fails("\"freq_hz\":0", "freq_hz");
	start_fails("\"freq_hz\":-20", "freq_hz");
	start_fails("\"freq_hz\":[15,20,-25]", "freq_hz[2]");
	start_fails("\"freq_hz\":[]", "freq_hz");
	start_fails("\"amplitude_deg\":0", "amplitude_deg");
	start_fails("\"amplitude_deg\":180", "amplitude_deg");
	start_fails("\"k\":0.99", "k");
	start_fails("\"k\":-1e308", "k");
	/* the repetitions: an integer from 1 to 1000, not a real */
	start_fails("\"reps\":0", "reps");
	start_fails("\"reps\":-3", "reps");
	start_fails("\"reps\":1001", "reps");
	start_fails("\"reps\":10.0", "reps");
	start_fails("\"reps\":1e1", "reps");
	start_fails("\"reps\":9223372036854775807", "reps");
	/* the rig file's ranges for the windows */
	start_fails("\"tare_s\":0", "tare_s");
	start_fails("\"tare_s\":60.000001", "tare_s");
	start_fails("\"settle_s\":-0.1", "settle_s");
	start_fails("\"settle_s\":601", "settle_s");
	start_fails("\"measure_s\":0", "measure_s");
	start_fails("\"measure_s\":3601", "measure_s");
	start_fails("\"measure_s\":1e308", "measure_s");
	/* operators: a name, 1 to 128 bytes, no control characters */
	start_fails("\"operator\":\"\"", "operator");
	start_fails("\"operator\":\"a\\u001b[2Jb\"", "operator");
	start_fails("\"operator\":\"a\\nb\"", "operator");
	start_fails("\"operator\":\"a\\u0000b\"", "operator");
	start_fails("\"operator\":\"a\\u007f\"", "operator");
	start_fails("\"operator\":null", "operator");
	char big[400] = "\"operator\":\"";
	memset(big + 12, 'x', 129);
	strcpy(big + 12 + 129, "\"");
	start_fails(big, "operator");
	big[12 + 128] = '"';
	big[12 + 129] = 0;
	b = start_parses(big);
	assert_int_equal(strlen(b->req[0].p.run_start.run.operator_name), 128);
	wb_rpc_batch_free(b);
	b = start_parses("\"operator\":\"Zo\xc3\xab M\xc3\xbcller \xe6\x9d\x8e\"");
	wb_rpc_batch_free(b);

	/* sweeps: up to 64 frequencies */
	char sweep[1024];
	char *p = sweep + sprintf(sweep, "\"freq_hz\":[");
	for (int i = 0; i < WB_RPC_SWEEP_MAX; i++)
		p += sprintf(p, "%s%d", i ? "," : "", 5 + i);
	strcpy(p, "]");
	b = start_parses(sweep);
	assert_int_equal(b->req[0].p.run_start.nfreq, WB_RPC_SWEEP_MAX);
	assert_true(b->req[0].p.run_start.freq_hz[63] == 68);
	wb_rpc_batch_free(b);
	strcpy(p, ",99]");
	start_fails(sweep, "freq_hz");

	/* the decoder alone: no params, params not an object, *ret untouched */
	struct wb_rpc_run_start out;
	wb_error e;
	memset(&out, 0x5a, sizeof(out));
	json_t *arr = json_array();
	assert_int_equal(wb_rpc_run_start_decode(arr, &out, &e), -EINVAL);
	assert_string_equal(e.field, "params");
	assert_int_equal(wb_rpc_run_start_decode(NULL, &out, &e), -EINVAL);
	assert_string_equal(e.field, "wing");
	assert_int_equal(wb_rpc_run_start_decode(NULL, &out, NULL), -EINVAL);
	unsigned char *bytes = (unsigned char *)&out;
	for (size_t i = 0; i < sizeof(out); i++)
		assert_int_equal(bytes[i], 0x5a);
	json_decref(arr);
}

/* ---- run.stop, run.get, subscribe, status, unsubscribe ---------------- */

static void test_run_ref(void **state)
{
	static const char *const bad_ids[] = {
		"0",
		"-1",
		"1.0",
		"1.5",
		"1e3",
		"\"7\"",
		"true",
		"null",
		"[7]",
		"{\"id\":7}",
		"-9223372036854775808",
	};
	char params[128];
	struct wb_rpc_batch *b;
	struct wb_rpc_request *q;

	(void)state;
	q = one("{\"jsonrpc\":\"2.0\",\"method\":\"run.get\",\"params\":{\"run\":7},\"id\":3}", &b);
	assert_int_equal(q->err.code, 0);
	assert_int_equal(q->method, WB_RPC_RUN_GET);
	assert_true(q->p.run.has_run);
	assert_int_equal(q->p.run.run, 7);
	assert_false(wb_rpc_method_privileged(q->method));
	wb_rpc_batch_free(b);
	q = one("{\"jsonrpc\":\"2.0\",\"method\":\"run.get\",\"params\":{\"run\":9223372036854775807},"
	        "\"id\":3}",
	        &b);
	assert_int_equal(q->err.code, 0);
	assert_int_equal(q->p.run.run, INT64_MAX);
	wb_rpc_batch_free(b);
	/* run.stop: the run is optional */
	q = one("{\"jsonrpc\":\"2.0\",\"method\":\"run.stop\",\"id\":3}", &b);
	assert_int_equal(q->err.code, 0);
	assert_false(q->p.run.has_run);
	wb_rpc_batch_free(b);
	q = one("{\"jsonrpc\":\"2.0\",\"method\":\"run.stop\",\"params\":{},\"id\":3}", &b);
	assert_false(q->p.run.has_run);
	wb_rpc_batch_free(b);
	q = one("{\"jsonrpc\":\"2.0\",\"method\":\"run.stop\",\"params\":{\"run\":12},\"id\":3}",
	        &b);
	assert_true(q->p.run.has_run);
	assert_int_equal(q->p.run.run, 12);
	wb_rpc_batch_free(b);
	/* run.get: it is not */
	params_fail("run.get", "{}", "run");
	req_fails("{\"jsonrpc\":\"2.0\",\"method\":\"run.get\",\"id\":1}", EINVAL, "run", "1");
	for (size_t i = 0; i < sizeof(bad_ids) / sizeof(bad_ids[0]); i++) {
		snprintf(params, sizeof(params), "{\"run\":%s}", bad_ids[i]);
		params_fail("run.get", params, "run");
		params_fail("run.stop", params, "run");
	}
	params_fail("run.get", "{\"run\":7,\"rep\":1}", "rep");
	params_fail("run.stop", "{\"id\":7}", "id");
	/* its words */
	q = one("{\"jsonrpc\":\"2.0\",\"method\":\"run.get\",\"params\":{\"run\":1.5},\"id\":1}",
	        &b);
	assert_string_equal(q->err.message,
	                    "expected a run id, an integer from 1, got the real number 1.5");
	wb_rpc_batch_free(b);
	q = one("{\"jsonrpc\":\"2.0\",\"method\":\"run.get\",\"params\":{\"run\":\"7\"},\"id\":1}",
	        &b);
	assert_string_equal(q->err.message,
	                    "expected a run id, an integer from 1, got a string (\"7\")");
	wb_rpc_batch_free(b);
	q = one("{\"jsonrpc\":\"2.0\",\"method\":\"run.get\",\"params\":{},\"id\":1}", &b);
	assert_string_equal(q->err.message, "missing: expected a run id, an integer from 1");
	wb_rpc_batch_free(b);
}

static void test_subscribe(void **state)
{
	struct wb_rpc_batch *b;
	struct wb_rpc_request *q;

	(void)state;
	q = one("{\"jsonrpc\":\"2.0\",\"method\":\"subscribe\",\"id\":1}", &b);
	assert_int_equal(q->err.code, 0);
	assert_true(q->p.subscribe.live);
	assert_true(q->p.subscribe.rate_hz == 25);
	wb_rpc_batch_free(b);
	q = one("{\"jsonrpc\":\"2.0\",\"method\":\"subscribe\",\"params\":{\"live\":false,"
	        "\"rate_hz\":100},\"id\":1}",
	        &b);
	assert_false(q->p.subscribe.live);
	assert_true(q->p.subscribe.rate_hz == 100);
	wb_rpc_batch_free(b);
	q = one("{\"jsonrpc\":\"2.0\",\"method\":\"subscribe\",\"params\":{\"rate_hz\":1},\"id\":1}",
	        &b);
	assert_true(q->p.subscribe.rate_hz == 1);
	wb_rpc_batch_free(b);
	q = one("{\"jsonrpc\":\"2.0\",\"method\":\"subscribe\",\"params\":{\"rate_hz\":12.5},"
	        "\"id\":1}",
	        &b);
	assert_true(q->p.subscribe.rate_hz == 12.5);
	wb_rpc_batch_free(b);
	params_fail("subscribe", "{\"rate_hz\":0}", "rate_hz");
	params_fail("subscribe", "{\"rate_hz\":0.99}", "rate_hz");
	params_fail("subscribe", "{\"rate_hz\":100.5}", "rate_hz");
	params_fail("subscribe", "{\"rate_hz\":-25}", "rate_hz");
	params_fail("subscribe", "{\"rate_hz\":1e308}", "rate_hz");
	params_fail("subscribe", "{\"rate_hz\":\"25\"}", "rate_hz");
	params_fail("subscribe", "{\"rate_hz\":null}", "rate_hz");
	params_fail("subscribe", "{\"live\":1}", "live");
	params_fail("subscribe", "{\"live\":\"true\"}", "live");
	params_fail("subscribe", "{\"live\":null}", "live");
	params_fail("subscribe", "{\"rate\":25}", "rate");

	/* status and unsubscribe take nothing */
	for (int m = 0; m < 2; m++) {
		const char *name = m ? "unsubscribe" : "status";
		char line[128];
		snprintf(line, sizeof(line),
		         "{\"jsonrpc\":\"2.0\",\"method\":\"%s\",\"params\":{},\"id\":1}", name);
		q = one(line, &b);
		assert_int_equal(q->err.code, 0);
		assert_int_equal(q->method, m ? WB_RPC_UNSUBSCRIBE : WB_RPC_STATUS);
		wb_rpc_batch_free(b);
		params_fail(name, "{\"verbose\":true}", "verbose");
	}
	wb_error e;
	assert_int_equal(wb_rpc_no_params_decode(NULL, &e), 0);
	json_t *s = json_string("x");
	assert_int_equal(wb_rpc_no_params_decode(s, &e), -EINVAL);
	assert_string_equal(e.field, "params");
	json_decref(s);
}

/* ---- messages as lines ------------------------------------------------ */

static void test_encode(void **state)
{
	json_t *id = json_integer(4);
	wb_error e;
	char *s;

	(void)state;
	s = line_of(wb_rpc_result_new(id, wb_rpc_subscribed_json(true)));
	assert_string_equal(s, "{\"jsonrpc\":\"2.0\",\"result\":{\"subscribed\":true},\"id\":4}\n");
	free(s);
	s = line_of(wb_rpc_result_new(NULL, wb_rpc_subscribed_json(false)));
	assert_string_equal(s,
	                    "{\"jsonrpc\":\"2.0\",\"result\":{\"subscribed\":false},\"id\":null}\n");
	free(s);
	wb_error_invalid(&e, "freq_hz", "expected a frequency above 0 Hz, got -1");
	s = line_of(wb_rpc_error_new(id, &e));
	assert_string_equal(s, "{\"jsonrpc\":\"2.0\",\"error\":{\"code\":-32602,\"message\":"
	                       "\"Invalid params\",\"data\":{\"field\":\"freq_hz\",\"reason\":"
	                       "\"expected a frequency above 0 Hz, got -1\"}},\"id\":4}\n");
	free(s);
	/* an error with a file and a line says them in the reason; control
	 * bytes and invalid UTF-8 in it are escaped and mended */
	wb_error_set(&e, EBADMSG, "rig.ini", 14, "run.tare_s", "bad \x01 \xff value\nhere");
	s = line_of(wb_rpc_error_new(NULL, &e));
	assert_string_equal(s,
	                    "{\"jsonrpc\":\"2.0\",\"error\":{\"code\":-32700,\"message\":"
	                    "\"Parse error\",\"data\":{\"field\":\"run.tare_s\",\"reason\":"
	                    "\"rig.ini:14: bad \\u0001 \xef\xbf\xbd value\\nhere\"}},\"id\":null}\n");
	free(s);
	wb_error_errno(&e, ENOSPC, "/var/lib/wingbench/wingbench.db");
	s = line_of(wb_rpc_error_new(id, &e));
	assert_string_equal(s, "{\"jsonrpc\":\"2.0\",\"error\":{\"code\":-32603,\"message\":"
	                       "\"Internal error\",\"data\":{\"reason\":"
	                       "\"/var/lib/wingbench/wingbench.db: No space left on device\"}},"
	                       "\"id\":4}\n");
	free(s);
	/* an error that says nothing still is one */
	s = line_of(wb_rpc_error_new(id, NULL));
	assert_string_equal(s, "{\"jsonrpc\":\"2.0\",\"error\":{\"code\":-32603,\"message\":"
	                       "\"Internal error\"},\"id\":4}\n");
	free(s);
	s = line_of(wb_rpc_notify_dropped(12));
	assert_string_equal(s,
	                    "{\"jsonrpc\":\"2.0\",\"method\":\"dropped\",\"params\":{\"count\":12}}\n");
	free(s);
	s = line_of(wb_rpc_request_new(7, WB_RPC_RUN_GET, json_pack("{s:i}", "run", 3)));
	assert_string_equal(s, "{\"jsonrpc\":\"2.0\",\"method\":\"run.get\",\"params\":{\"run\":3},"
	                       "\"id\":7}\n");
	free(s);
	s = line_of(wb_rpc_request_new(0, WB_RPC_STATUS, NULL));
	assert_string_equal(s, "{\"jsonrpc\":\"2.0\",\"method\":\"status\"}\n");
	free(s);
	/* the shortest numbers */
	s = line_of(wb_rpc_request_new(1, WB_RPC_RUN_START,
	                               json_pack("{s:[f,f], s:f}", "veins_mm", 0.5, 0.8, "k",
	                                         0.1 + 0.2)));
	assert_string_equal(s, "{\"jsonrpc\":\"2.0\",\"method\":\"run.start\",\"params\":"
	                       "{\"veins_mm\":[0.5,0.8],\"k\":0.30000000000000004},\"id\":1}\n");
	free(s);
	assert_null(wb_rpc_request_new(1, WB_RPC_NONE, json_object()));
	assert_int_equal(errno, EINVAL);
	assert_null(wb_rpc_request_new(-1, WB_RPC_STATUS, NULL));
	assert_null(wb_rpc_result_new(id, NULL));
	assert_null(wb_rpc_encode(NULL, NULL));
	assert_null(wb_rpc_notification_new(NULL, json_object()));
	json_decref(id);
}

/* ---- round trips ------------------------------------------------------ */

/* Encoded and read back as a notification of kind n. */
static void notification_of(json_t *msg, enum wb_rpc_notify n, struct wb_rpc_reply *r)
{
	reply_of(msg, r);
	assert_int_equal(r->kind, WB_RPC_REPLY_NOTIFICATION);
	assert_int_equal(r->notify, n);
	if (n != WB_RPC_NOTIFY_OTHER)
		assert_string_equal(r->method, wb_rpc_notify_name(n));
	assert_non_null(r->params);
}

static void assert_same_double(double a, double b)
{
	if (!(a == b || (isnan(a) && isnan(b))))
		fail_msg("%.17g != %.17g", a, b);
}

static void check_progress(const struct wb_rpc_progress *a, const struct wb_rpc_progress *b)
{
	assert_int_equal(a->run, b->run);
	assert_int_equal(a->state, b->state);
	assert_int_equal(a->rep, b->rep);
	assert_int_equal(a->reps, b->reps);
	assert_int_equal(a->phase, b->phase);
	assert_same_double(a->progress, b->progress);
	assert_same_double(a->measured_freq_hz, b->measured_freq_hz);
	assert_true(a->saturated_samples == b->saturated_samples);
	assert_true(a->overruns == b->overruns);
}

static void test_status_round_trip(void **state)
{
	const int64_t queue[] = { 8, 9, 10 };
	struct wb_rpc_status s = {
		.version = "0.4.0",
		.pid = 4242,
		.started_at_ns = INT64_C(1741944413) * 1000000000,
		.source_kind = "sim",
		.rate_hz = 2000,
		.rig_path = "/etc/wingbench/rig.ini",
		.has_run = true,
		.run = { .run = 7,
		         .state = WB_STORE_RUN_RUNNING,
		         .rep = 3,
		         .reps = 10,
		         .phase = WB_RPC_PHASE_MEASURE,
		         .progress = 0.625,
		         .measured_freq_hz = 20.01,
		         .saturated_samples = 2,
		         .overruns = 0 },
		.queue = queue,
		.queue_len = 3,
		.results_pending = true,
		.results_pending_runs = 2,
		.clients = 2,
		.notifications_dropped = 17,
	};
	struct wb_rpc_status back;
	struct wb_rpc_reply r;
	int64_t qbuf[2];
	json_t *j;
	char *line;
	wb_error e;

	(void)state;
	j = wb_rpc_status_json(&s);
	line = wb_rpc_encode(j, NULL);
	assert_string_equal(line,
	                    "{\"daemon\":{\"version\":\"0.4.0\",\"pid\":4242,\"started_at\":\"2025-03-14T09:26:53Z\","
	                    "\"source\":{\"kind\":\"sim\",\"rate_hz\":2000},\"rig_path\":\"/etc/wingbench/rig.ini\"},"
	                    "\"run\":{\"id\":7,\"state\":\"running\",\"rep\":3,\"reps\":10,\"phase\":\"measure\","
	                    "\"progress\":0.625,\"measured_freq_hz\":20.01,\"saturated_samples\":2,\"overruns\":0},"
	                    "\"queue\":[8,9,10],\"results_pending\":true,\"results_pending_runs\":2,\"clients\":2,"
	                    "\"notifications_dropped\":17}"
	                    "\n");
	free(line);
	json_t *id = json_integer(1);
	reply_of(wb_rpc_result_new(id, j), &r);
	assert_int_equal(r.kind, WB_RPC_REPLY_RESULT);
	assert_int_equal(wb_rpc_status_decode(r.result, &back, qbuf, 2, &e), 0);
	assert_string_equal(back.version, s.version);
	assert_int_equal(back.pid, s.pid);
	assert_int_equal(back.started_at_ns, s.started_at_ns);
	assert_string_equal(back.source_kind, "sim");
	assert_true(back.rate_hz == 2000);
	assert_string_equal(back.rig_path, s.rig_path);
	assert_true(back.has_run);
	check_progress(&back.run, &s.run);
	/* two of the three ids fit the buffer; the count is all */
	assert_int_equal(back.queue_len, 3);
	assert_ptr_equal(back.queue, qbuf);
	assert_int_equal(qbuf[0], 8);
	assert_int_equal(qbuf[1], 9);
	assert_true(back.results_pending);
	assert_int_equal(back.results_pending_runs, 2);
	assert_int_equal(back.clients, 2);
	assert_true(back.notifications_dropped == 17);
	wb_rpc_reply_clear(&r);

	/* idle, nothing known: nulls */
	s.has_run = false;
	s.queue_len = 0;
	s.started_at_ns = 0;
	s.rate_hz = (double)NAN;
	s.rig_path = NULL;
	reply_of(wb_rpc_result_new(id, wb_rpc_status_json(&s)), &r);
	assert_true(json_is_null(json_object_get(r.result, "run")));
	assert_int_equal(wb_rpc_status_decode(r.result, &back, qbuf, 2, &e), 0);
	assert_false(back.has_run);
	assert_int_equal(back.queue_len, 0);
	assert_int_equal(back.started_at_ns, 0);
	assert_true(isnan(back.rate_hz));
	assert_null(back.rig_path);
	wb_rpc_reply_clear(&r);

	/* a newer daemon's extra members are left alone; wrong types are not */
	static const struct {
		const char *json, *field;
	} bad[] = {
		{ "[]", "" },
		{ "{}", "daemon" },
		{ "{\"daemon\":{\"version\":1}}", "daemon.version" },
		{ "{\"daemon\":{\"version\":\"1\",\"pid\":-1}}", "daemon.pid" },
		{ "{\"daemon\":{\"version\":\"1\",\"pid\":1,\"started_at\":\"yesterday\"}}",
		  "daemon.started_at" },
		{ "{\"daemon\":{\"version\":\"1\",\"pid\":1,\"started_at\":null,\"rig_path\":null,"
		  "\"source\":{\"kind\":\"sim\",\"rate_hz\":\"2k\"}}}",
		  "daemon.source.rate_hz" },
		{ "{\"daemon\":{\"version\":\"1\",\"pid\":1,\"started_at\":null,\"rig_path\":null}}",
		  "daemon.source" },
	};
	for (size_t i = 0; i < sizeof(bad) / sizeof(bad[0]); i++) {
		json_t *v = json_loads(bad[i].json, 0, NULL);
		assert_int_equal(wb_rpc_status_decode(v, &back, qbuf, 2, &e), -EBADMSG);
		assert_string_equal(e.field, bad[i].field);
		json_decref(v);
	}
	j = wb_rpc_status_json(&s);
	json_object_set_new(j, "future", json_true());
	json_object_set_new(json_object_get(j, "daemon"), "host", json_string("bench1"));
	assert_int_equal(wb_rpc_status_decode(j, &back, qbuf, 2, &e), 0);
	json_object_set_new(j, "queue", json_pack("[i,f]", 3, 4.0));
	assert_int_equal(wb_rpc_status_decode(j, &back, qbuf, 2, &e), -EBADMSG);
	assert_string_equal(e.field, "queue[1]");
	/* an older daemon's status has no count: 0; a wrong one is refused */
	json_object_set_new(j, "queue", json_array());
	json_object_del(j, "results_pending_runs");
	assert_int_equal(wb_rpc_status_decode(j, &back, qbuf, 2, &e), 0);
	assert_int_equal(back.results_pending_runs, 0);
	json_object_set_new(j, "results_pending_runs", json_integer(-1));
	assert_int_equal(wb_rpc_status_decode(j, &back, qbuf, 2, &e), -EBADMSG);
	assert_string_equal(e.field, "results_pending_runs");
	json_object_del(j, "results_pending_runs");
	json_object_set_new(j, "run", json_pack("{s:i}", "id", 3));
	assert_int_equal(wb_rpc_status_decode(j, &back, qbuf, 2, &e), -EBADMSG);
	assert_string_equal(e.field, "run.state");
	json_decref(j);
	json_decref(id);
}

static void test_results_round_trip(void **state)
{
	const int64_t ids[] = { 12, 13, 14 };
	struct wb_rpc_reply r;
	int64_t back[4], run;
	enum wb_store_run_state st;
	size_t n;
	wb_error e;
	json_t *id = json_string("c-1");

	(void)state;
	/* run.start */
	reply_of(wb_rpc_result_new(id, wb_rpc_runs_json(ids, 3)), &r);
	assert_int_equal(wb_rpc_runs_decode(r.result, back, 4, &n, &e), 0);
	assert_int_equal(n, 3);
	assert_memory_equal(back, ids, sizeof(ids));
	assert_int_equal(wb_rpc_runs_decode(r.result, back, 2, &n, &e), -EBADMSG);
	assert_string_equal(e.field, "runs");
	wb_rpc_reply_clear(&r);
	reply_of(wb_rpc_result_new(id, json_pack("{s:[i,s]}", "runs", 3, "4")), &r);
	assert_int_equal(wb_rpc_runs_decode(r.result, back, 4, &n, &e), -EBADMSG);
	assert_string_equal(e.field, "runs[1]");
	wb_rpc_reply_clear(&r);
	/* run.stop */
	reply_of(wb_rpc_result_new(id, wb_rpc_run_stop_json(12, WB_STORE_RUN_ABORTED)), &r);
	assert_int_equal(wb_rpc_run_stop_result_decode(r.result, &run, &st, &e), 0);
	assert_int_equal(run, 12);
	assert_int_equal(st, WB_STORE_RUN_ABORTED);
	wb_rpc_reply_clear(&r);
	reply_of(wb_rpc_result_new(id, json_pack("{s:i,s:s}", "run", 1, "state", "gone")), &r);
	assert_int_equal(wb_rpc_run_stop_result_decode(r.result, &run, &st, &e), -EBADMSG);
	assert_string_equal(e.field, "state");
	wb_rpc_reply_clear(&r);

	/* run.get: the run as wb_run_json() has it, its repetitions, results */
	struct wb_store_run sr = {
		.id = 12,
		.freq_hz = 20,
		.amplitude_deg = 45,
		.k = 1.282,
		.reps_planned = 10,
		.operator_name = "J. Lee",
		.state = WB_STORE_RUN_DONE,
		.queued_at_ns = INT64_C(1741944413) * 1000000000,
		.started_at_ns = INT64_C(1741944414) * 1000000000,
		.ended_at_ns = INT64_C(1741944500) * 1000000000,
		.reps_recorded = 2,
		.layout = "Wing8235",
		.inner_mm = 0.5,
		.outer_mm = 0.8,
		.mass_g = (double)NAN,
	};
	struct wb_store_rep reps[2] = {
		{ .rep = 1,
		  .trace_path = "run-000012/rep-01.wbt",
		  .sha256_hex = "ab01",
		  .samples = 11000,
		  .measured_freq_hz = 20.02,
		  .bias_v = { 0.1, 0.2, 0.3, 0.4, 0.5, 0.6 },
		  .saturated_samples = 0,
		  .overruns = 1,
		  .recorded_at_ns = INT64_C(1741944450) * 1000000000 },
		{ .rep = 2,
		  .trace_path = "run-000012/rep-02.wbt",
		  .sha256_hex = "cd02",
		  .samples = 11000,
		  .measured_freq_hz = (double)NAN,
		  .bias_v = { (double)NAN, 0, 0, 0, 0, 0 } },
	};
	const double means[2] = { 0.0123, 0.0125 };
	struct wb_store_analysis_record rec = {
		.id = 3,
		.run_id = 12,
		.settings = { .is_default = true,
		              .filter_kind = "cheby2-zero-phase-cyclic",
		              .filter = { .order = 4, .atten_db = 40, .cutoff_mult = 8 },
		              .padding = "cyclic",
		              .software_version = "0.4.0",
		              .analysed_at_ns = INT64_C(1741944501) * 1000000000 },
		.result = { .mean_lift_n = 0.0124,
		            .peak_lift_n = 0.03,
		            .min_lift_n = -0.01,
		            .rep_sd_n = 0.00014,
		            .ci95_n = 0.0013,
		            .mean_power_w = 1.2,
		            .energy_per_cycle_j = 0.06,
		            .lift_per_watt = 0.0103,
		            .power_loading_g_per_w = 1.05,
		            .peak_lift_ci95_n = (double)NAN,
		            .lift_per_watt_ci95 = (double)NAN,
		            .power_loading_ci95_g_per_w = (double)NAN,
		            .cycles = 80,
		            .samples_per_cycle = 100,
		            .reps = 2,
		            .freq_hz = 20,
		            .order = 4,
		            .atten_db = 40,
		            .stopband_hz = 160,
		            .ensemble_rate_hz = 2000,
		            .rep_mean_lift_n = means },
	};
	json_t *j = wb_rpc_run_get_json(&sr, reps, 2, &rec);
	assert_non_null(j);
	reply_of(wb_rpc_result_new(id, json_incref(j)), &r);
	/* what the client reads is what the daemon built, value for value */
	assert_true(same_json(r.result, j));
	const json_t *res = r.result;
	assert_int_equal(json_integer_value(json_object_get(res, "id")), 12);
	assert_string_equal(json_string_value(json_object_get(res, "state")), "done");
	assert_string_equal(json_string_value(json_object_get(res, "wing")), "Wing8235");
	assert_true(json_is_null(json_object_get(res, "wing_mass_g")));
	const json_t *rr = json_object_get(res, "repetitions");
	assert_int_equal(json_array_size(rr), 2);
	assert_string_equal(json_string_value(json_object_get(json_array_get(rr, 0), "trace_path")),
	                    "run-000012/rep-01.wbt");
	assert_true(json_is_null(json_object_get(json_array_get(rr, 1), "measured_freq_hz")));
	assert_true(json_is_null(json_object_get(json_array_get(rr, 1), "recorded_at")));
	const json_t *results = json_object_get(res, "results");
	assert_true(json_real_value(json_object_get(results, "mean_lift_n")) == 0.0124);
	assert_true(json_real_value(json_object_get(results, "lift_per_watt")) == 0.0103);
	assert_int_equal(json_array_size(json_object_get(results, "rep_mean_lift_n")), 2);
	wb_rpc_reply_clear(&r);
	json_decref(j);
	/* before its analysis: results null, no repetitions yet */
	sr.state = WB_STORE_RUN_RUNNING;
	j = wb_rpc_run_get_json(&sr, NULL, 0, NULL);
	char *line = wb_rpc_encode(j, NULL);
	assert_non_null(strstr(line, "\"state\":\"running\""));
	assert_non_null(strstr(line, "\"repetitions\":[],\"results\":null}\n"));
	free(line);
	json_decref(j);
	json_decref(id);
}

static void test_notifications_round_trip(void **state)
{
	struct wb_rpc_reply r;
	wb_error e;

	(void)state;
	/* run.state */
	struct wb_rpc_run_state rs = { 7, WB_STORE_RUN_ABORTED, "stopped by \"root\"" }, rsb;
	notification_of(wb_rpc_notify_run_state(&rs), WB_RPC_NOTIFY_RUN_STATE, &r);
	assert_int_equal(wb_rpc_run_state_decode(r.params, &rsb, &e), 0);
	assert_int_equal(rsb.run, 7);
	assert_int_equal(rsb.state, WB_STORE_RUN_ABORTED);
	assert_string_equal(rsb.reason, rs.reason);
	wb_rpc_reply_clear(&r);
	rs.reason = NULL;
	rs.state = WB_STORE_RUN_RUNNING;
	notification_of(wb_rpc_notify_run_state(&rs), WB_RPC_NOTIFY_RUN_STATE, &r);
	assert_int_equal(wb_rpc_run_state_decode(r.params, &rsb, &e), 0);
	assert_null(rsb.reason);
	assert_int_equal(rsb.state, WB_STORE_RUN_RUNNING);
	wb_rpc_reply_clear(&r);

	/* rep.progress, before a cycle (null) and after */
	struct wb_rpc_progress p = { .run = 7,
		                     .state = WB_STORE_RUN_RUNNING,
		                     .rep = 1,
		                     .reps = 10,
		                     .phase = WB_RPC_PHASE_LOCK,
		                     .progress = 0.1,
		                     .measured_freq_hz = (double)NAN,
		                     .saturated_samples = 0,
		                     .overruns = 3 },
			       pb;
	for (int k = 0; k < 2; k++) {
		notification_of(wb_rpc_notify_rep_progress(&p), WB_RPC_NOTIFY_REP_PROGRESS, &r);
		assert_null(json_object_get(r.params, "state"));
		assert_int_equal(wb_rpc_rep_progress_decode(r.params, &pb, &e), 0);
		check_progress(&pb, &p);
		wb_rpc_reply_clear(&r);
		p.measured_freq_hz = 19.987654321;
		p.phase = WB_RPC_PHASE_ANALYSE;
		p.progress = 1;
		p.saturated_samples = UINT64_C(1) << 40;
	}

	/* live, full and of one point */
	static struct wb_rpc_live l, lb;
	l.run = 7;
	l.rep = 2;
	l.n = WB_RPC_LIVE_MAX;
	for (size_t i = 0; i < l.n; i++) {
		l.t_s[i] = 1.5 + (double)i / 25;
		l.lift_n[i] = 0.01 * sin((double)i) - 0.003;
	}
	l.lift_n[5] = (double)NAN;
	notification_of(wb_rpc_notify_live(&l), WB_RPC_NOTIFY_LIVE, &r);
	assert_int_equal(wb_rpc_live_decode(r.params, &lb, &e), 0);
	assert_int_equal(lb.run, 7);
	assert_int_equal(lb.rep, 2);
	assert_int_equal(lb.n, l.n);
	for (size_t i = 0; i < l.n; i++) {
		assert_same_double(lb.t_s[i], l.t_s[i]);
		assert_same_double(lb.lift_n[i], l.lift_n[i]);
	}
	wb_rpc_reply_clear(&r);
	l.n = WB_RPC_LIVE_MAX + 1;
	assert_null(wb_rpc_notify_live(&l));
	json_t *bad = json_pack("{s:i,s:i,s:[f,f],s:[f]}", "run", 1, "rep", 1, "t_s", 0.0, 0.1,
	                        "lift_n", 0.0);
	assert_int_equal(wb_rpc_live_decode(bad, &lb, &e), -EBADMSG);
	assert_string_equal(e.field, "lift_n");
	json_object_set_new(bad, "lift_n", json_pack("[f,s]", 0.0, "x"));
	assert_int_equal(wb_rpc_live_decode(bad, &lb, &e), -EBADMSG);
	assert_string_equal(e.field, "lift_n[1]");
	json_object_set_new(bad, "t_s", json_array());
	assert_int_equal(wb_rpc_live_decode(bad, &lb, &e), -EBADMSG);
	assert_string_equal(e.field, "t_s");
	json_decref(bad);

	/* dropped */
	uint64_t count;
	notification_of(wb_rpc_notify_dropped(UINT64_C(123456789012)), WB_RPC_NOTIFY_DROPPED, &r);
	assert_int_equal(wb_rpc_dropped_decode(r.params, &count, &e), 0);
	assert_true(count == UINT64_C(123456789012));
	wb_rpc_reply_clear(&r);

	/* live's source_ns: sent when set, 0 when not */
	l.n = 1;
	l.source_ns = INT64_C(123456789012345);
	notification_of(wb_rpc_notify_live(&l), WB_RPC_NOTIFY_LIVE, &r);
	assert_int_equal(wb_rpc_live_decode(r.params, &lb, &e), 0);
	assert_true(lb.source_ns == l.source_ns);
	wb_rpc_reply_clear(&r);
	l.source_ns = 0;
	notification_of(wb_rpc_notify_live(&l), WB_RPC_NOTIFY_LIVE, &r);
	assert_null(json_object_get(r.params, "source_ns"));
	assert_int_equal(wb_rpc_live_decode(r.params, &lb, &e), 0);
	assert_true(lb.source_ns == 0);
	wb_rpc_reply_clear(&r);

	/* rep.done, its frequency known and not */
	struct wb_rpc_rep_done d = { 7, 3, 10, 19.98765, 12 }, db;
	for (int k = 0; k < 2; k++) {
		notification_of(wb_rpc_notify_rep_done(&d), WB_RPC_NOTIFY_REP_DONE, &r);
		assert_int_equal(wb_rpc_rep_done_decode(r.params, &db, &e), 0);
		assert_true(db.run == 7 && db.rep == 3 && db.reps == 10 && db.saturated == 12);
		assert_same_double(db.measured_freq_hz, d.measured_freq_hz);
		wb_rpc_reply_clear(&r);
		d.measured_freq_hz = (double)NAN;
	}
	bad = json_pack("{s:i,s:i,s:i,s:n,s:i}", "run", 1, "rep", 4, "reps", 3, "measured_freq_hz",
	                "saturated", 0);
	assert_int_equal(wb_rpc_rep_done_decode(bad, &db, &e), -EBADMSG);
	assert_string_equal(e.field, "rep");
	json_object_set_new(bad, "rep", json_integer(1));
	json_object_set_new(bad, "saturated", json_integer(-1));
	assert_int_equal(wb_rpc_rep_done_decode(bad, &db, &e), -EBADMSG);
	assert_string_equal(e.field, "saturated");
	json_decref(bad);

	/* run.results: the results object as given; not an object refused */
	int64_t run;
	const json_t *res;
	notification_of(wb_rpc_notify_run_results(9, json_pack("{s:f}", "mean_lift_n", 0.26)),
	                WB_RPC_NOTIFY_RUN_RESULTS, &r);
	assert_int_equal(wb_rpc_run_results_decode(r.params, &run, &res, &e), 0);
	assert_int_equal(run, 9);
	assert_true(json_real_value(json_object_get(res, "mean_lift_n")) == 0.26);
	wb_rpc_reply_clear(&r);
	assert_null(wb_rpc_notify_run_results(9, json_array()));
	bad = json_pack("{s:i,s:[]}", "run", 9, "results");
	assert_int_equal(wb_rpc_run_results_decode(bad, &run, &res, &e), -EBADMSG);
	assert_string_equal(e.field, "results");
	json_decref(bad);

	/* run.message */
	const char *text;
	notification_of(wb_rpc_notify_run_message(4, "start the motor now"),
	                WB_RPC_NOTIFY_RUN_MESSAGE, &r);
	assert_int_equal(wb_rpc_run_message_decode(r.params, &run, &text, &e), 0);
	assert_int_equal(run, 4);
	assert_string_equal(text, "start the motor now");
	wb_rpc_reply_clear(&r);
	assert_null(wb_rpc_notify_run_message(4, NULL));

	/* a method this build does not know: OTHER, to be ignored */
	notification_of(wb_rpc_notification_new("calibration.changed", json_object()),
	                WB_RPC_NOTIFY_OTHER, &r);
	assert_string_equal(r.method, "calibration.changed");
	wb_rpc_reply_clear(&r);
}

static void test_client_requests_round_trip(void **state)
{
	struct wb_rpc_batch *b;
	char *line;
	wb_error e;

	(void)state;
	/* what `wingbench start` sends, read by the daemon */
	json_t *params = json_pack("{s:s, s:[f,f], s:f, s:[f,f,f], s:f, s:f, s:i, s:f, s:s}",
	                           "wing", "Wing6030", "veins_mm", 0.3, 0.6, "wing_mass_g", 1.2,
	                           "freq_hz", 15.0, 20.0, 25.0, "amplitude_deg", 50.0, "k", 1.3,
	                           "reps", 5, "settle_s", 0.0, "operator", "ops");
	line = line_of(wb_rpc_request_new(31, WB_RPC_RUN_START, params));
	b = wb_rpc_parse(line, strlen(line), &e);
	assert_non_null(b);
	const struct wb_rpc_request *q = &b->req[0];
	assert_int_equal(q->err.code, 0);
	assert_int_equal(json_integer_value(q->id), 31);
	const struct wb_rpc_run_start *rs = &q->p.run_start;
	assert_string_equal(rs->run.wing, "Wing6030");
	assert_true(rs->run.inner_mm == 0.3 && rs->run.outer_mm == 0.6 && rs->run.mass_g == 1.2);
	assert_int_equal(rs->nfreq, 3);
	assert_true(rs->freq_hz[2] == 25 && rs->run.amplitude_deg == 50 && rs->run.k == 1.3);
	assert_true(rs->has_reps && rs->reps == 5 && rs->has_settle_s && rs->settle_s == 0);
	assert_false(rs->has_tare_s || rs->has_measure_s);
	assert_string_equal(rs->run.operator_name, "ops");
	wb_rpc_batch_free(b);
	free(line);

	static const struct {
		enum wb_rpc_method m;
		const char *params;
	} calls[] = {
		{ WB_RPC_STATUS, NULL },
		{ WB_RPC_RUN_STOP, NULL },
		{ WB_RPC_RUN_STOP, "{\"run\":5}" },
		{ WB_RPC_RUN_GET, "{\"run\":5}" },
		{ WB_RPC_SUBSCRIBE, "{\"live\":false,\"rate_hz\":10}" },
		{ WB_RPC_UNSUBSCRIBE, NULL },
	};
	for (size_t i = 0; i < sizeof(calls) / sizeof(calls[0]); i++) {
		json_t *p = calls[i].params ? json_loads(calls[i].params, 0, NULL) : NULL;
		line = line_of(wb_rpc_request_new((int64_t)i + 1, calls[i].m, p));
		b = wb_rpc_parse(line, strlen(line), &e);
		assert_non_null(b);
		assert_int_equal(b->req[0].err.code, 0);
		assert_int_equal(b->req[0].method, calls[i].m);
		assert_int_equal(json_integer_value(b->req[0].id), (json_int_t)i + 1);
		if (calls[i].m == WB_RPC_RUN_GET ||
		    (calls[i].m == WB_RPC_RUN_STOP && calls[i].params))
			assert_int_equal(b->req[0].p.run.run, 5);
		if (calls[i].m == WB_RPC_SUBSCRIBE)
			assert_true(!b->req[0].p.subscribe.live &&
			            b->req[0].p.subscribe.rate_hz == 10);
		wb_rpc_batch_free(b);
		free(line);
	}
}

/* ---- a client reading what is not an answer -------------------------- */

static void reply_fails(const char *line, int code, const char *field)
{
	struct wb_rpc_reply r;
	wb_error e = { 0 };

	memset(&r, 0x5a, sizeof(r));
	if (wb_rpc_reply_parse(line, strlen(line), &r, &e) != -code)
		fail_msg("%s: not refused with %d (%d %s)", line, code, e.code, e.message);
	assert_string_equal(e.field, field);
	assert_true(e.message[0] != 0);
	assert_int_equal(((unsigned char *)&r)[0], 0x5a);
}

static void test_reply_errors(void **state)
{
	struct wb_rpc_reply r;
	wb_error e;

	(void)state;
	reply_fails("", EBADMSG, "");
	reply_fails("nope", EBADMSG, "");
	reply_fails("42", EBADMSG, "");
	reply_fails("[{\"jsonrpc\":\"2.0\",\"result\":1,\"id\":1}]", EBADMSG, "");
	reply_fails("{\"result\":1,\"id\":1}", EBADMSG, "jsonrpc");
	reply_fails("{\"jsonrpc\":\"2.0\",\"result\":1}", EBADMSG, "id");
	reply_fails("{\"jsonrpc\":\"2.0\",\"result\":1,\"id\":[1]}", EBADMSG, "id");
	reply_fails("{\"jsonrpc\":\"2.0\",\"id\":1}", EBADMSG, "result");
	reply_fails("{\"jsonrpc\":\"2.0\",\"result\":1,\"error\":{},\"id\":1}", EBADMSG, "error");
	reply_fails("{\"jsonrpc\":\"2.0\",\"error\":\"bad\",\"id\":1}", EBADMSG, "error");
	reply_fails("{\"jsonrpc\":\"2.0\",\"error\":{\"code\":\"-32600\",\"message\":\"x\"},\"id\":1}",
	            EBADMSG, "error.code");
	reply_fails("{\"jsonrpc\":\"2.0\",\"error\":{\"code\":-32600.0,\"message\":\"x\"},\"id\":1}",
	            EBADMSG, "error.code");
	reply_fails("{\"jsonrpc\":\"2.0\",\"error\":{\"code\":99999999999,\"message\":\"x\"},\"id\":1}",
	            EBADMSG, "error.code");
	reply_fails("{\"jsonrpc\":\"2.0\",\"error\":{\"code\":-32600},\"id\":1}", EBADMSG,
	            "error.message");
	reply_fails("{\"jsonrpc\":\"2.0\",\"method\":7}", EBADMSG, "method");
	reply_fails("{\"jsonrpc\":\"2.0\",\"method\":\"run.state\",\"params\":1}", EBADMSG,
	            "params");
	reply_fails("{\"jsonrpc\":\"2.0\",\"method\":\"ping\",\"id\":1}", EBADMSG, "id");
	assert_int_equal(wb_rpc_reply_parse("{\"jsonrpc\":\"2.0\",\0}", 19, &r, &e), -EBADMSG);
	/* the client's limit */
	size_t big = WB_RPC_REPLY_MAX + 1;
	char *buf = malloc(big);
	memset(buf, ' ', big);
	assert_int_equal(wb_rpc_reply_parse(buf, big, &r, &e), -EMSGSIZE);
	free(buf);

	/* an error answer, as the client says it */
	const char *line =
		"{\"jsonrpc\":\"2.0\",\"error\":{\"code\":-32001,\"message\":\"Not permitted\","
		"\"data\":{\"field\":\"method\",\"reason\":\"run.start needs root or the "
		"group wingbench\"}},\"id\":2}\n";
	assert_int_equal(wb_rpc_reply_parse(line, strlen(line), &r, &e), 0);
	assert_int_equal(r.kind, WB_RPC_REPLY_ERROR);
	assert_int_equal(r.code, -32001);
	assert_int_equal(r.err.code, EPERM);
	assert_string_equal(r.err.field, "method");
	assert_string_equal(r.err.message, "run.start needs root or the group wingbench");
	wb_rpc_reply_clear(&r);
	/* without data: the message; an unknown code: EIO; data of any kind */
	line = "{\"jsonrpc\":\"2.0\",\"error\":{\"code\":-32099,\"message\":\"Odd\",\"data\":[1]},"
	       "\"id\":null}";
	assert_int_equal(wb_rpc_reply_parse(line, strlen(line), &r, &e), 0);
	assert_int_equal(r.err.code, EIO);
	assert_string_equal(r.err.message, "Odd");
	assert_string_equal(r.err.field, "");
	assert_true(json_is_array(r.data));
	wb_rpc_reply_clear(&r);
	wb_rpc_reply_clear(NULL);
}

/* ---- generated cases -------------------------------------------------- */

/* A random string of printable ASCII and some UTF-8, 1..max bytes. */
static void random_name(char *buf, size_t max)
{
	static const char *const extra[] = { "\xc3\xa9", "\xe6\x9d\x8e", "\xf0\x9f\x90\x9d",
		                             "\"",       "\\",           "/" };
	size_t n = 0, want = 1 + tu_below((unsigned)max);

	while (n < want) {
		if (tu_below(8) == 0) {
			const char *x = extra[tu_below(6)];
			if (n + strlen(x) > max)
				break;
			memcpy(buf + n, x, strlen(x));
			n += strlen(x);
		} else {
			buf[n++] = (char)(' ' + tu_below(95));
		}
	}
	if (n == 0)
		buf[n++] = 'x';
	buf[n] = 0;
}

static void test_random_run_start(void **state)
{
	(void)state;
	tu_reseed();
	for (int iter = 0; iter < 3000; iter++) {
		char wing[16], op[WB_RPC_OPERATOR_MAX + 1];
		double veins[2], freqs[WB_RPC_SWEEP_MAX], mass = (double)NAN, tare = 0, settle = -1,
							  measure = 0;
		unsigned nf = 1 + tu_below(tu_below(4) ? 3 : WB_RPC_SWEEP_MAX), reps = 0;
		bool sweep = nf > 1 || tu_below(2);
		json_t *p = json_object(), *fa = json_array();

		if (tu_below(10) == 0)
			strcpy(wing, "Wing00");
		else
			snprintf(wing, sizeof(wing), "Wing%02u%02u", tu_int(1, 89), tu_int(1, 89));
		veins[0] = tu_loguniform(0.01, 5);
		veins[1] = tu_loguniform(0.01, 5);
		for (unsigned i = 0; i < nf; i++)
			freqs[i] = tu_below(3) ? tu_loguniform(0.5, 200) : (double)tu_int(1, 100);
		json_object_set_new(p, "wing", json_string(wing));
		json_object_set_new(p, "veins_mm", json_pack("[f,f]", veins[0], veins[1]));
		if (tu_below(2))
			json_object_set_new(p, "wing_mass_g",
			                    json_real(mass = tu_loguniform(0.01, 50)));
		for (unsigned i = 0; i < nf; i++)
			json_array_append_new(fa, json_real(freqs[i]));
		if (sweep)
			json_object_set_new(p, "freq_hz", fa);
		else {
			json_object_set_new(p, "freq_hz", json_real(freqs[0]));
			json_decref(fa);
		}
		double amp = tu_uniform(0.001, 179.999), k = 1 + tu_loguniform(1e-9, 3);
		json_object_set_new(p, "amplitude_deg", json_real(amp));
		json_object_set_new(p, "k", json_real(k));
		if (tu_below(2))
			json_object_set_new(p, "reps", json_integer(reps = tu_int(1, 1000)));
		if (tu_below(2))
			json_object_set_new(p, "tare_s", json_real(tare = tu_uniform(1e-6, 60)));
		if (tu_below(2))
			json_object_set_new(p, "settle_s",
			                    tu_below(4) ? json_real(settle = tu_uniform(0, 600))
			                                : json_integer((json_int_t)(settle = 0)));
		if (tu_below(2))
			json_object_set_new(p, "measure_s",
			                    json_real(measure = tu_uniform(1e-3, 3600)));
		op[0] = 0;
		if (tu_below(2)) {
			random_name(op, WB_RPC_OPERATOR_MAX);
			json_object_set_new(p, "operator", json_string(op));
		}
		int64_t id = 1 + (int64_t)(tu_next() >> 2);
		char *line = line_of(wb_rpc_request_new(id, WB_RPC_RUN_START, p));
		assert_true(strlen(line) < WB_RPC_LINE_MAX);

		wb_error e;
		struct wb_rpc_batch *b = wb_rpc_parse(line, strlen(line), &e);
		if (!b || b->req[0].err.code)
			fail_msg("WB_SEED=%" PRIu64 " case %d: %s: %s: %s", tu_seed_value(), iter,
			         line, b ? b->req[0].err.field : "",
			         b ? b->req[0].err.message : e.message);
		const struct wb_rpc_run_start *rs = &b->req[0].p.run_start;
		assert_int_equal(json_integer_value(b->req[0].id), id);
		assert_string_equal(rs->run.wing, wing);
		/* every number bit for bit: the shortest text reads back */
		assert_true(rs->run.inner_mm == veins[0] && rs->run.outer_mm == veins[1]);
		assert_same_double(rs->run.mass_g, mass);
		assert_int_equal(rs->nfreq, nf);
		assert_memory_equal(rs->freq_hz, freqs, nf * sizeof(double));
		assert_true(rs->run.amplitude_deg == amp && rs->run.k == k);
		assert_int_equal(rs->has_reps, reps > 0);
		if (reps)
			assert_int_equal(rs->reps, reps);
		assert_int_equal(rs->has_tare_s, tare > 0);
		if (rs->has_tare_s)
			assert_true(rs->tare_s == tare);
		assert_int_equal(rs->has_settle_s, settle >= 0);
		if (rs->has_settle_s)
			assert_true(rs->settle_s == settle);
		assert_int_equal(rs->has_measure_s, measure > 0);
		if (rs->has_measure_s)
			assert_true(rs->measure_s == measure);
		if (op[0])
			assert_string_equal(rs->run.operator_name, op);
		else
			assert_null(rs->run.operator_name);
		wb_rpc_batch_free(b);
		free(line);
	}
}

/* One field of a valid run.start set to a value out of its range (or of
 * the wrong type): refused, naming it. */
static void test_random_out_of_range(void **state)
{
	static const struct {
		const char *field;
		double lo, hi; /* the working range; outside it is refused */
		bool lo_ok;    /* lo itself is in it */
	} ranges[] = {
		{ "wing_mass_g", 0, (double)INFINITY, false },
		{ "amplitude_deg", 0, 180, false },
		{ "k", 1, (double)INFINITY, true },
		{ "tare_s", 0, 60, false },
		{ "settle_s", 0, 600, true },
		{ "measure_s", 0, 3600, false },
		{ "freq_hz", 0, (double)INFINITY, false },
	};

	(void)state;
	tu_reseed();
	for (int iter = 0; iter < 2000; iter++) {
		size_t f = tu_below(sizeof(ranges) / sizeof(ranges[0]));
		char extra[256], num[64];
		double x;
		bool string = tu_below(5) == 0;

		/* below lo (or at it), or above hi */
		if (!isfinite(ranges[f].hi) || tu_below(2))
			x = ranges[f].lo_ok
			            ? ranges[f].lo - tu_loguniform(1e-9, 1e6)
			            : ranges[f].lo - (tu_below(4) ? tu_loguniform(1e-9, 1e6) : 0);
		else
			x = ranges[f].hi + ranges[f].hi * tu_loguniform(1e-12, 1e6);
		snprintf(num, sizeof(num), "%.17g", x);
		snprintf(extra, sizeof(extra), string ? "\"%s\":\"%s\"" : "\"%s\":%s",
		         ranges[f].field, num);
		start_fails(extra, ranges[f].field);
		/* and inside it, given as the same kind of text, fine */
		x = isfinite(ranges[f].hi) ? tu_uniform(ranges[f].lo, ranges[f].hi)
		                           : ranges[f].lo + tu_loguniform(1e-6, 1e6);
		if (!ranges[f].lo_ok && x == ranges[f].lo)
			continue;
		snprintf(extra, sizeof(extra), "\"%s\":%.17g", ranges[f].field, x);
		wb_rpc_batch_free(start_parses(extra));
	}
	/* run ids across the range and outside it */
	for (int iter = 0; iter < 2000; iter++) {
		char params[128];
		int64_t id = (int64_t)(tu_next() >> (1 + tu_below(63)));
		struct wb_rpc_batch *b;
		struct wb_rpc_request *q;
		char line[256];

		if (tu_below(3) == 0)
			id = -id;
		snprintf(params, sizeof(params), "{\"run\":%" PRId64 "}", id);
		snprintf(line, sizeof(line),
		         "{\"jsonrpc\":\"2.0\",\"method\":\"run.get\",\"params\":%s,\"id\":1}",
		         params);
		q = one(line, &b);
		if (id >= 1) {
			assert_int_equal(q->err.code, 0);
			assert_int_equal(q->p.run.run, id);
		} else {
			assert_int_equal(q->err.code, EINVAL);
			assert_string_equal(q->err.field, "run");
		}
		wb_rpc_batch_free(b);
	}
}

/* Corrupted lines: a request, or the error the rules give, never a
 * crash; the error encodes as a line a client reads back. */
static void test_random_corruption(void **state)
{
	const char *seeds[] = {
		("{\"jsonrpc\":\"2.0\",\"method\":\"run.start\",\"params\":{\"wing\":\"Wing8235\","
		 "\"veins_mm\":[0.5,0.8],\"freq_hz\":[15,20],\"amplitude_deg\":45,\"k\":1.282,"
		 "\"reps\":10,\"operator\":\"J\"},\"id\":1}"),
		("[{\"jsonrpc\":\"2.0\",\"method\":\"status\",\"id\":\"a\"},{\"jsonrpc\":\"2.0\","
		 "\"method\":\"run.get\",\"params\":{\"run\":3},\"id\":2}]"),
		"{\"jsonrpc\":\"2.0\",\"method\":\"subscribe\",\"params\":{\"live\":true,\"rate_hz\":25}}",
	};
	char buf[512];

	(void)state;
	tu_reseed();
	for (int iter = 0; iter < 20000; iter++) {
		const char *s = seeds[tu_below(3)];
		size_t n = strlen(s);
		wb_error e = { 0 };

		memcpy(buf, s, n);
		for (unsigned k = 1 + tu_below(3); k > 0; k--) {
			switch (tu_below(4)) {
			case 0: /* a random byte */
				buf[tu_below((unsigned)n)] = (char)tu_below(256);
				break;
			case 1: /* cut short */
				n = tu_below((unsigned)n + 1);
				break;
			case 2: /* a structural character */
				buf[tu_below((unsigned)n)] = "{}[]\",:0-e.\\"[tu_below(12)];
				break;
			default: /* a byte doubled */
				if (n > 0 && n + 1 < sizeof(buf)) {
					size_t at = tu_below((unsigned)n);
					memmove(buf + at + 1, buf + at, n - at);
					n++;
				}
			}
			if (n == 0)
				break;
		}
		struct wb_rpc_batch *b = wb_rpc_parse(buf, n, &e);
		if (!b) {
			if (e.code != EBADMSG && e.code != EPROTO && e.code != EMSGSIZE)
				fail_msg("WB_SEED=%" PRIu64 " case %d: code %d", tu_seed_value(),
				         iter, e.code);
			check_line_answer(&e, wb_rpc_error_code(&e));
			continue;
		}
		for (size_t i = 0; i < b->n; i++) {
			const struct wb_rpc_request *q = &b->req[i];
			if (q->err.code) {
				int c = q->err.code;
				assert_true(c == EPROTO || c == ENOSYS || c == EINVAL);
				/* the method is known exactly when the params are at fault */
				assert_int_equal(q->method != WB_RPC_NONE, c == EINVAL);
				struct wb_rpc_reply r;
				reply_of(wb_rpc_error_new(q->id, &q->err), &r);
				assert_true(same_id(r.id, q->id));
				assert_int_equal(r.err.code, c);
				wb_rpc_reply_clear(&r);
			} else {
				assert_true(q->method > WB_RPC_NONE &&
				            q->method < WB_RPC_METHOD_MAX);
			}
		}
		wb_rpc_batch_free(b);
	}
}

/* ---- the protocol's document ------------------------------------------ */

/* What the daemon itself (not the codec) answers a request the codec took:
 * its result, decoded as a client does, or an error of its own. */
static void check_server_answer(const struct wb_rpc_request *q, const json_t *answer,
                                const char *doc_line)
{
	char *line = wb_rpc_encode(answer, NULL);
	struct wb_rpc_reply r;
	wb_error e;
	int64_t ids[WB_RPC_SWEEP_MAX], run;
	size_t n;

	assert_non_null(line);
	if (wb_rpc_reply_parse(line, strlen(line), &r, &e) < 0)
		fail_msg("protocol.md: %s: %s", doc_line, e.message);
	if (r.kind == WB_RPC_REPLY_NOTIFICATION || !same_id(r.id, q->id))
		fail_msg("protocol.md: %s: not the answer to its request", doc_line);
	if (r.kind == WB_RPC_REPLY_ERROR) {
		/* what the codec answers is the codec's to say */
		if (r.code <= -32600 && r.code != -32603)
			fail_msg("protocol.md: %s: the codec would not let this through", doc_line);
		assert_true(r.err.message[0] != 0);
	} else {
		const json_t *res = r.result;
		int k = 0;
		switch (q->method) {
		case WB_RPC_STATUS: {
			struct wb_rpc_status st;
			k = wb_rpc_status_decode(res, &st, ids, WB_RPC_SWEEP_MAX, &e);
			break;
		}
		case WB_RPC_RUN_START:
			k = wb_rpc_runs_decode(res, ids, WB_RPC_SWEEP_MAX, &n, &e);
			assert_int_equal(n, q->p.run_start.nfreq);
			break;
		case WB_RPC_RUN_STOP: {
			enum wb_store_run_state st;
			k = wb_rpc_run_stop_result_decode(res, &run, &st, &e);
			assert_true(!q->p.run.has_run || run == q->p.run.run);
			break;
		}
		case WB_RPC_RUN_GET:
			assert_int_equal(json_integer_value(json_object_get(res, "id")),
			                 q->p.run.run);
			assert_true(json_is_array(json_object_get(res, "repetitions")));
			assert_non_null(json_object_get(res, "results"));
			break;
		case WB_RPC_SUBSCRIBE:
		case WB_RPC_UNSUBSCRIBE:
			assert_true(json_is_boolean(json_object_get(res, "subscribed")));
			assert_int_equal(json_is_true(json_object_get(res, "subscribed")),
			                 q->method == WB_RPC_SUBSCRIBE);
			break;
		default:
			fail_msg("protocol.md: %s: an answer to no method", doc_line);
		}
		if (k < 0)
			fail_msg("protocol.md: %s: %s: %s", doc_line, e.field, e.message);
	}
	wb_rpc_reply_clear(&r);
	free(line);
}

/* A notification line of the document, decoded as a client does. */
static void check_doc_notification(const struct wb_rpc_reply *r, const char *doc_line)
{
	static struct wb_rpc_live live;
	struct wb_rpc_rep_done done;
	struct wb_rpc_run_state rs;
	struct wb_rpc_progress p;
	uint64_t count;
	wb_error e;
	int k = -1;

	switch (r->notify) {
	case WB_RPC_NOTIFY_RUN_STATE:
		k = wb_rpc_run_state_decode(r->params, &rs, &e);
		break;
	case WB_RPC_NOTIFY_REP_PROGRESS:
		k = wb_rpc_rep_progress_decode(r->params, &p, &e);
		break;
	case WB_RPC_NOTIFY_LIVE:
		k = wb_rpc_live_decode(r->params, &live, &e);
		break;
	case WB_RPC_NOTIFY_DROPPED:
		k = wb_rpc_dropped_decode(r->params, &count, &e);
		break;
	case WB_RPC_NOTIFY_REP_DONE:
		k = wb_rpc_rep_done_decode(r->params, &done, &e);
		break;
	case WB_RPC_NOTIFY_RUN_RESULTS: {
		int64_t run;
		const json_t *res;
		struct wb_result_decoded d;
		k = wb_rpc_run_results_decode(r->params, &run, &res, &e);
		if (k == 0 && (k = wb_result_json_decode(res, &d, &e)) == 0)
			wb_result_decoded_clear(&d);
		break;
	}
	case WB_RPC_NOTIFY_RUN_MESSAGE: {
		int64_t run;
		const char *m;
		k = wb_rpc_run_message_decode(r->params, &run, &m, &e);
		break;
	}
	default:
		fail_msg("protocol.md: %s: no such notification", doc_line);
	}
	if (k < 0)
		fail_msg("protocol.md: %s: %s: %s", doc_line, e.field, e.message);
}

/*
 * Every example of schemas/protocol.md: each "--> " line is read by the
 * codec, and the "<-- " line after it is exactly what the codec answers,
 * where the codec answers (a parse error, an invalid request, an unknown
 * method, bad params), and otherwise a valid answer of the daemon's,
 * written as lib/json.h writes it, that a client decodes; each
 * notification decodes.
 */
static void test_protocol_doc(void **state)
{
	const char *src = getenv("WB_SOURCE");
	char path[4096], *text = NULL;
	size_t cap = 0;
	ssize_t len;
	struct wb_rpc_batch *b = NULL;
	wb_error line_err;
	bool pending = false, in_code = false;
	unsigned requests = 0, answers = 0, notes = 0;
	FILE *f;

	(void)state;
	if (!src) {
		fprintf(stderr, "# WB_SOURCE not set: protocol.md not checked\n");
		skip();
	}
	snprintf(path, sizeof(path), "%s/schemas/protocol.md", src);
	f = fopen(path, "r");
	assert_non_null(f);
	while ((len = getline(&text, &cap, f)) > 0) {
		if (strncmp(text, "```", 3) == 0)
			in_code = !in_code;
		if (!in_code || len < 5 || (strncmp(text, "--> ", 4) && strncmp(text, "<-- ", 4)))
			continue;
		char *line = text + 4;
		size_t n = (size_t)len - 4;
		if (text[0] == '-') {
			if (pending)
				fail_msg("protocol.md: no answer before %s", line);
			b = wb_rpc_batch_free(b);
			b = wb_rpc_parse(line, n, &line_err);
			pending = !b;
			for (size_t i = 0; b && i < b->n; i++)
				pending |= !b->req[i].notification;
			requests++;
			continue;
		}
		/* the daemon's line */
		struct wb_rpc_reply r;
		wb_error e;
		json_t *doc = json_loadb(line, n, JSON_DECODE_ANY | JSON_ALLOW_NUL, NULL);
		if (!doc)
			fail_msg("protocol.md: not JSON: %s", line);
		if (!json_is_array(doc)) {
			if (wb_rpc_reply_parse(line, n, &r, &e) < 0)
				fail_msg("protocol.md: %s: %s", line, e.message);
			if (r.kind == WB_RPC_REPLY_NOTIFICATION) {
				check_doc_notification(&r, line);
				wb_rpc_reply_clear(&r);
				json_decref(doc);
				notes++;
				continue;
			}
			wb_rpc_reply_clear(&r);
		}
		/* an answer: as the codec makes it, the daemon's parts taken from
		 * the document */
		json_t *expect;
		if (!pending) {
			/* an error to no request: a line too long */
			assert_true(json_is_null(json_object_get(doc, "id")));
			assert_non_null(json_object_get(doc, "error"));
			expect = json_incref(doc);
		} else if (!b) {
			expect = wb_rpc_error_new(NULL, &line_err);
		} else {
			size_t k = 0;
			expect = b->array ? json_array() : NULL;
			for (size_t i = 0; i < b->n; i++) {
				const struct wb_rpc_request *q = &b->req[i];
				json_t *a;
				if (q->notification)
					continue;
				if (q->err.code) {
					a = wb_rpc_error_new(q->id, &q->err);
				} else {
					a = json_incref(b->array ? json_array_get(doc, k) : doc);
					if (!a)
						fail_msg("protocol.md: too few answers in %s",
						         line);
					check_server_answer(q, a, line);
				}
				k++;
				if (b->array)
					json_array_append_new(expect, a);
				else
					expect = a;
			}
		}
		char *want = wb_rpc_encode(expect, NULL);
		if (strcmp(want, line) != 0)
			fail_msg("protocol.md:\n  has    %s  codec: %s", line, want);
		free(want);
		json_decref(expect);
		json_decref(doc);
		pending = false;
		answers++;
	}
	if (pending)
		fail_msg("protocol.md: the last request has no answer");
	wb_rpc_batch_free(b);
	free(text);
	fclose(f);
	fprintf(stderr, "# protocol.md: %u requests, %u answers, %u notifications\n", requests,
	        answers, notes);
	assert_true(requests >= 30 && answers >= 30 && notes >= 5);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_codes),
		cmocka_unit_test(test_line_check),
		cmocka_unit_test(test_parse_errors),
		cmocka_unit_test(test_invalid_requests),
		cmocka_unit_test(test_ids),
		cmocka_unit_test(test_batch),
		cmocka_unit_test(test_run_start),
		cmocka_unit_test(test_run_ref),
		cmocka_unit_test(test_subscribe),
		cmocka_unit_test(test_encode),
		cmocka_unit_test(test_status_round_trip),
		cmocka_unit_test(test_results_round_trip),
		cmocka_unit_test(test_notifications_round_trip),
		cmocka_unit_test(test_client_requests_round_trip),
		cmocka_unit_test(test_reply_errors),
		cmocka_unit_test(test_random_run_start),
		cmocka_unit_test(test_random_out_of_range),
		cmocka_unit_test(test_random_corruption),
		cmocka_unit_test(test_protocol_doc),
	};
	tu_seed();
	return cmocka_run_group_tests(tests, NULL, NULL);
}
