/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * The JSON-RPC 2.0 envelope of the control protocol: lines, requests and
 * batches, answers, notifications, and a client's reading of what the
 * daemon sends. The methods' params, results and notifications are
 * lib/rpc-messages.c's.
 */
#include "rpc.h"

#include <errno.h>
#include <inttypes.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "json.h"
#include "number.h"
#include "rpc-private.h"

/* ---- errors ----------------------------------------------------------- */

static const struct {
	int rpc;
	int errno_code; /* what a client makes of it */
	const char *message;
} rpc_codes[] = {
	{ WB_RPC_PARSE_ERROR, EBADMSG, "Parse error" },
	{ WB_RPC_INVALID_REQUEST, EPROTO, "Invalid Request" },
	{ WB_RPC_METHOD_NOT_FOUND, ENOSYS, "Method not found" },
	{ WB_RPC_INVALID_PARAMS, EINVAL, "Invalid params" },
	{ WB_RPC_INTERNAL_ERROR, EIO, "Internal error" },
	{ WB_RPC_NOT_PERMITTED, EPERM, "Not permitted" },
	{ WB_RPC_NO_SUCH_RUN, ENOENT, "No such run" },
	{ WB_RPC_BUSY, EBUSY, "Busy" },
	{ WB_RPC_LINE_TOO_LONG, EMSGSIZE, "Line too long" },
	{ WB_RPC_TOO_MANY_CLIENTS, EUSERS, "Too many clients" },
	{ WB_RPC_RUN_ENDED, EALREADY, "Run has ended" },
	{ WB_RPC_SHUTTING_DOWN, ESHUTDOWN, "Shutting down" },
};

#define N_RPC_CODES (sizeof(rpc_codes) / sizeof(rpc_codes[0]))

int wb_rpc_error_code(const wb_error *e)
{
	if (!e || e->kind == WB_ERROR_NONE)
		return WB_RPC_INTERNAL_ERROR;
	switch (e->code) {
	/* The other codes of the same meaning. */
	case ERANGE:
	case EDOM:
		return WB_RPC_INVALID_PARAMS;
	case EACCES:
		return WB_RPC_NOT_PERMITTED;
	case EAGAIN:
		return WB_RPC_BUSY;
	case EIO:
		return WB_RPC_INTERNAL_ERROR;
	default:
		break;
	}
	for (size_t i = 0; i < N_RPC_CODES; i++)
		if (rpc_codes[i].errno_code == e->code)
			return rpc_codes[i].rpc;
	return WB_RPC_INTERNAL_ERROR;
}

int wb_rpc_error_errno(int rpc_code)
{
	for (size_t i = 0; i < N_RPC_CODES; i++)
		if (rpc_codes[i].rpc == rpc_code)
			return rpc_codes[i].errno_code;
	return EIO;
}

const char *wb_rpc_error_message(int rpc_code)
{
	for (size_t i = 0; i < N_RPC_CODES; i++)
		if (rpc_codes[i].rpc == rpc_code)
			return rpc_codes[i].message;
	if (rpc_code >= -32099 && rpc_code <= -32000)
		return "Server error";
	return "Error";
}

int rpc_fail(wb_error *e, int code, const char *field, const char *fmt, ...)
{
	va_list ap;

	va_start(ap, fmt);
	wb_error_setv(e, code, NULL, 0, field, fmt, ap);
	va_end(ap);
	/* Whatever the code, it is the peer's input that is wrong (ENOMEM
	 * aside). */
	if (e && code != ENOMEM)
		e->kind = WB_ERROR_INPUT;
	errno = code;
	return -code;
}

const char *rpc_describe(const json_t *v, char buf[RPC_DESCRIBE_MAX])
{
	char num[WB_NUMBER_MAX];

	switch (v ? json_typeof(v) : JSON_NULL) {
	case JSON_OBJECT:
		return "an object";
	case JSON_ARRAY:
		return "an array";
	case JSON_STRING: {
		size_t n = json_string_length(v);
		snprintf(buf, RPC_DESCRIBE_MAX, "a string (\"%.24s%s\")", json_string_value(v),
		         n > 24 ? "..." : "");
		return buf;
	}
	case JSON_INTEGER:
		snprintf(buf, RPC_DESCRIBE_MAX, "the integer %" JSON_INTEGER_FORMAT,
		         json_integer_value(v));
		return buf;
	case JSON_REAL:
		/* A real, so written "1.0" when it is whole: what makes it no
		 * integer. */
		if (wb_number_format(json_real_value(v), num, sizeof(num)) < 0)
			return "a real number";
		snprintf(buf, RPC_DESCRIBE_MAX, "the real number %s%s", num,
		         strpbrk(num, ".e") ? "" : ".0");
		return buf;
	case JSON_TRUE:
		return "true";
	case JSON_FALSE:
		return "false";
	case JSON_NULL:
	default:
		return v ? "null" : "nothing";
	}
}

const char *rpc_key_field(const char *key)
{
	return key[0] ? key : "\"\"";
}

int rpc_string_has_nul(const json_t *s)
{
	return memchr(json_string_value(s), 0, json_string_length(s)) != NULL;
}

/* ---- methods ---------------------------------------------------------- */

static const char *const method_names[WB_RPC_METHOD_MAX] = {
	[WB_RPC_STATUS] = "status",       [WB_RPC_RUN_START] = "run.start",
	[WB_RPC_RUN_STOP] = "run.stop",   [WB_RPC_RUN_GET] = "run.get",
	[WB_RPC_SUBSCRIBE] = "subscribe", [WB_RPC_UNSUBSCRIBE] = "unsubscribe",
};

const char *wb_rpc_method_name(enum wb_rpc_method method)
{
	if ((unsigned)method >= WB_RPC_METHOD_MAX)
		return NULL;
	return method_names[method];
}

bool wb_rpc_method_privileged(enum wb_rpc_method method)
{
	return method == WB_RPC_RUN_START || method == WB_RPC_RUN_STOP;
}

/* The method the string s names, by its whole length (a NUL inside names
 * none), or WB_RPC_NONE. */
static enum wb_rpc_method method_lookup(const json_t *s)
{
	size_t n = json_string_length(s);

	for (int m = 1; m < WB_RPC_METHOD_MAX; m++)
		if (strlen(method_names[m]) == n &&
		    memcmp(method_names[m], json_string_value(s), n) == 0)
			return (enum wb_rpc_method)m;
	return WB_RPC_NONE;
}

/* ---- lines and requests ----------------------------------------------- */

/* len without the final "\n", if there is one. */
static size_t line_content(const char *buf, size_t len)
{
	return len > 0 && buf[len - 1] == '\n' ? len - 1 : len;
}

int wb_rpc_line_check(const char *buf, size_t len, wb_error *ret_err)
{
	size_t n = line_content(buf, len);
	const char *p;

	if (n > WB_RPC_LINE_MAX - 1)
		return rpc_fail(ret_err, EMSGSIZE, NULL,
		                "the line is longer than %d bytes before its line end%s",
		                WB_RPC_LINE_MAX - 1, n < len ? "" : " (none yet)");
	p = memchr(buf, 0, n);
	if (p)
		return rpc_fail(ret_err, EBADMSG, NULL, "byte %zu: a NUL byte",
		                (size_t)(p - buf) + 1);
	p = memchr(buf, '\n', n);
	if (p)
		return rpc_fail(ret_err, EBADMSG, NULL, "byte %zu: a line end inside the line",
		                (size_t)(p - buf) + 1);
	return 0;
}

/* Whether v has arrays and objects nested deeper than WB_RPC_DEPTH_MAX,
 * v itself at level. */
static bool too_deep(const json_t *v, unsigned level)
{
	const char *key;
	json_t *c;
	size_t i;

	if (!json_is_object(v) && !json_is_array(v))
		return false;
	if (level > WB_RPC_DEPTH_MAX)
		return true;
	if (json_is_array(v)) {
		json_array_foreach (v, i, c)
			if (too_deep(c, level + 1))
				return true;
		return false;
	}
	json_object_foreach ((json_t *)v, key, c)
		if (too_deep(c, level + 1))
			return true;
	return false;
}

/* jansson's error as ours. */
static int parse_failed(const json_error_t *jerr, wb_error *e)
{
	switch (json_error_code(jerr)) {
	case json_error_out_of_memory:
		return wb_error_errno(e, ENOMEM, NULL);
	case json_error_stack_overflow:
		return rpc_fail(e, EPROTO, NULL, "nested deeper than %d levels", WB_RPC_DEPTH_MAX);
	case json_error_duplicate_key:
	case json_error_null_byte_in_key:
		return rpc_fail(e, EPROTO, NULL, "byte %d: %s", jerr->position, jerr->text);
	default:
		return rpc_fail(e, EBADMSG, NULL, "byte %d: %s", jerr->position, jerr->text);
	}
}

static const char *const request_members[] = { "jsonrpc", "method", "params", "id", NULL };

static bool known(const char *key, const char *const *names)
{
	for (; *names; names++)
		if (strcmp(key, *names) == 0)
			return true;
	return false;
}

/* The envelope of one request: sets r->id, r->notification, r->method,
 * r->params, or r->err. */
static void request_envelope(const json_t *o, struct wb_rpc_request *r)
{
	char d[RPC_DESCRIBE_MAX];
	const json_t *id, *v, *params;
	const char *key;
	json_t *m;

	if (!json_is_object(o)) {
		rpc_fail(&r->err, EPROTO, NULL, "expected a request (an object), got %s",
		         rpc_describe(o, d));
		return;
	}
	id = json_object_get(o, "id");
	if (id && !json_is_string(id) && !json_is_number(id) && !json_is_null(id)) {
		rpc_fail(&r->err, EPROTO, "id", "expected a string, a number or null, got %s",
		         rpc_describe(id, d));
		return;
	}
	if (id)
		r->id = json_incref((json_t *)id);
	v = json_object_get(o, "jsonrpc");
	if (!json_is_string(v) || json_string_length(v) != 3 ||
	    strcmp(json_string_value(v), "2.0")) {
		rpc_fail(&r->err, EPROTO, "jsonrpc", "expected \"2.0\", got %s",
		         rpc_describe(v, d));
		return;
	}
	v = json_object_get(o, "method");
	if (!json_is_string(v)) {
		rpc_fail(&r->err, EPROTO, "method", "expected the method's name, a string, got %s",
		         rpc_describe(v, d));
		return;
	}
	params = json_object_get(o, "params");
	if (params && !json_is_object(params) && !json_is_array(params)) {
		rpc_fail(&r->err, EPROTO, "params", "expected an object or an array, got %s",
		         rpc_describe(params, d));
		return;
	}
	json_object_foreach ((json_t *)o, key, m)
		if (!known(key, request_members)) {
			rpc_fail(&r->err, EPROTO, rpc_key_field(key), "not a member of a request");
			return;
		}
	/* A valid request: from here on, an id-less one is never answered. */
	r->notification = !id;
	r->method = method_lookup(v);
	if (r->method == WB_RPC_NONE) {
		rpc_fail(&r->err, ENOSYS, "method", "no method \"%.40s\"", json_string_value(v));
		return;
	}
	if (params && json_is_array(params) && json_array_size(params) > 0) {
		rpc_fail(&r->err, EINVAL, "params",
		         "expected the parameters by name (an object), not by position");
		return;
	}
	if (json_is_object(params))
		r->params = json_incref((json_t *)params);
}

static void request_parse(const json_t *o, struct wb_rpc_request *r)
{
	memset(r, 0, sizeof(*r));
	r->method = WB_RPC_NONE;
	request_envelope(o, r);
	if (!r->id)
		r->id = json_null();
	if (r->err.code)
		return;
	switch (r->method) {
	case WB_RPC_STATUS:
	case WB_RPC_UNSUBSCRIBE:
		wb_rpc_no_params_decode(r->params, &r->err);
		break;
	case WB_RPC_RUN_START:
		wb_rpc_run_start_decode(r->params, &r->p.run_start, &r->err);
		break;
	case WB_RPC_RUN_STOP:
		wb_rpc_run_stop_decode(r->params, &r->p.run, &r->err);
		break;
	case WB_RPC_RUN_GET:
		wb_rpc_run_get_decode(r->params, &r->p.run, &r->err);
		break;
	case WB_RPC_SUBSCRIBE:
		wb_rpc_subscribe_decode(r->params, &r->p.subscribe, &r->err);
		break;
	case WB_RPC_NONE:
	case WB_RPC_METHOD_MAX:
	default:
		break;
	}
}

struct wb_rpc_batch *wb_rpc_parse(const char *buf, size_t len, wb_error *ret_err)
{
	char d[RPC_DESCRIBE_MAX];
	struct wb_rpc_batch *b = NULL;
	json_error_t jerr;
	json_t *root;
	size_t n;

	if (wb_rpc_line_check(buf, len, ret_err) < 0)
		return NULL;
	root = json_loadb(buf, line_content(buf, len),
	                  JSON_DECODE_ANY | JSON_REJECT_DUPLICATES | JSON_ALLOW_NUL, &jerr);
	if (!root) {
		parse_failed(&jerr, ret_err);
		return NULL;
	}
	if (too_deep(root, 1)) {
		rpc_fail(ret_err, EPROTO, NULL, "nested deeper than %d levels", WB_RPC_DEPTH_MAX);
		goto fail;
	}
	if (json_is_array(root)) {
		n = json_array_size(root);
		if (n == 0) {
			rpc_fail(ret_err, EPROTO, NULL, "an empty batch");
			goto fail;
		}
		if (n > WB_RPC_BATCH_MAX) {
			rpc_fail(ret_err, EPROTO, NULL, "a batch of %zu requests, more than %d", n,
			         WB_RPC_BATCH_MAX);
			goto fail;
		}
	} else if (json_is_object(root)) {
		n = 1;
	} else {
		rpc_fail(ret_err, EPROTO, NULL,
		         "expected a request (an object) or a batch (an array), got %s",
		         rpc_describe(root, d));
		goto fail;
	}
	b = calloc(1, sizeof(*b));
	if (b)
		b->req = calloc(n, sizeof(*b->req));
	if (!b || !b->req) {
		free(b);
		b = NULL;
		wb_error_errno(ret_err, ENOMEM, NULL);
		goto fail;
	}
	b->array = json_is_array(root);
	b->n = n;
	for (size_t i = 0; i < n; i++)
		request_parse(b->array ? json_array_get(root, i) : root, &b->req[i]);
fail:
	json_decref(root);
	return b;
}

struct wb_rpc_batch *wb_rpc_batch_free(struct wb_rpc_batch *b)
{
	if (!b)
		return NULL;
	for (size_t i = 0; i < b->n; i++) {
		json_decref(b->req[i].id);
		json_decref(b->req[i].params);
	}
	free(b->req);
	free(b);
	return NULL;
}

/* ---- messages --------------------------------------------------------- */

/* {"jsonrpc": "2.0"}, or NULL. */
static json_t *envelope(void)
{
	json_t *o = json_object();

	if (o && json_object_set_new(o, "jsonrpc", json_string("2.0")) < 0)
		o = (json_decref(o), NULL);
	return o;
}

/* Adds "id" to o, decref'ing o when it fails. */
static json_t *with_id(json_t *o, const json_t *id)
{
	if (o && json_object_set_new(o, "id", id ? json_incref((json_t *)id) : json_null()) < 0)
		o = (json_decref(o), NULL);
	return o;
}

json_t *wb_rpc_result_new(const json_t *id, json_t *result)
{
	json_t *o;

	if (!result) {
		errno = EINVAL;
		return NULL;
	}
	o = envelope();
	if (!o) {
		json_decref(result);
		return NULL;
	}
	if (json_object_set_new(o, "result", result) < 0) {
		json_decref(o);
		return NULL;
	}
	return with_id(o, id);
}

json_t *wb_rpc_error_new(const json_t *id, const wb_error *e)
{
	int code = wb_rpc_error_code(e);
	json_t *o = envelope(), *err = json_object(), *data = json_object();
	char reason[WB_ERROR_FILE_MAX + WB_ERROR_MESSAGE_MAX + 32];
	int bad = 0;

	if (!o || !err || !data) {
		json_decref(o);
		json_decref(err);
		json_decref(data);
		return NULL;
	}
	reason[0] = 0;
	if (e && e->kind != WB_ERROR_NONE) {
		if (e->file[0] && e->line)
			snprintf(reason, sizeof(reason), "%s:%zu: %s", e->file, e->line,
			         e->message);
		else if (e->file[0])
			snprintf(reason, sizeof(reason), "%s: %s", e->file, e->message);
		else
			snprintf(reason, sizeof(reason), "%s", e->message);
		if (e->field[0])
			bad |= json_object_set_new(data, "field", wb_json_text(e->field));
	}
	if (reason[0])
		bad |= json_object_set_new(data, "reason", wb_json_text(reason));
	bad |= json_object_set_new(err, "code", json_integer(code));
	bad |= json_object_set_new(err, "message", json_string(wb_rpc_error_message(code)));
	if (json_object_size(data) > 0)
		bad |= json_object_set_new(err, "data", json_incref(data));
	json_decref(data);
	bad |= json_object_set_new(o, "error", err);
	if (bad) {
		json_decref(o);
		return NULL;
	}
	return with_id(o, id);
}

json_t *wb_rpc_notification_new(const char *method, json_t *params)
{
	json_t *o = envelope();
	int bad = !o || !method;

	if (!bad)
		bad |= json_object_set_new(o, "method", wb_json_text(method));
	if (params) {
		if (bad)
			json_decref(params);
		else
			bad |= json_object_set_new(o, "params", params);
	}
	if (bad) {
		json_decref(o);
		return NULL;
	}
	return o;
}

json_t *wb_rpc_request_new(int64_t id, enum wb_rpc_method method, json_t *params)
{
	const char *name = wb_rpc_method_name(method);
	json_t *o;

	if (!name || id < 0) {
		json_decref(params);
		errno = EINVAL;
		return NULL;
	}
	o = wb_rpc_notification_new(name, params);
	if (o && id > 0 && json_object_set_new(o, "id", json_integer(id)) < 0)
		o = (json_decref(o), NULL);
	return o;
}

char *wb_rpc_encode(const json_t *msg, size_t *ret_len)
{
	size_t n;
	char *s = wb_json_encode(msg, 0, &n), *t;

	if (!s)
		return NULL;
	t = realloc(s, n + 2);
	if (!t) {
		free(s);
		errno = ENOMEM;
		return NULL;
	}
	t[n] = '\n';
	t[n + 1] = 0;
	if (ret_len)
		*ret_len = n + 1;
	return t;
}

/* ---- a client's side -------------------------------------------------- */

static const char *const notify_names[WB_RPC_NOTIFY_MAX] = {
	[WB_RPC_NOTIFY_RUN_STATE] = "run.state",
	[WB_RPC_NOTIFY_REP_PROGRESS] = "rep.progress",
	[WB_RPC_NOTIFY_LIVE] = "live",
	[WB_RPC_NOTIFY_DROPPED] = "dropped",
	[WB_RPC_NOTIFY_REP_DONE] = "rep.done",
	[WB_RPC_NOTIFY_RUN_RESULTS] = "run.results",
	[WB_RPC_NOTIFY_RUN_MESSAGE] = "run.message",
};

const char *wb_rpc_notify_name(enum wb_rpc_notify n)
{
	if ((unsigned)n >= WB_RPC_NOTIFY_MAX)
		return NULL;
	return notify_names[n];
}

static enum wb_rpc_notify notify_lookup(const json_t *s)
{
	size_t n = json_string_length(s);

	for (int k = 1; k < WB_RPC_NOTIFY_MAX; k++)
		if (strlen(notify_names[k]) == n &&
		    memcmp(notify_names[k], json_string_value(s), n) == 0)
			return (enum wb_rpc_notify)k;
	return WB_RPC_NOTIFY_OTHER;
}

/* The error member of an answer into r. */
static int reply_error(const json_t *err, struct wb_rpc_reply *r, wb_error *e)
{
	char d[RPC_DESCRIBE_MAX];
	const json_t *code = json_object_get(err, "code"), *msg = json_object_get(err, "message");
	const json_t *field = NULL, *reason = NULL;
	json_int_t c;

	if (!json_is_object(err))
		return rpc_fail(e, EBADMSG, "error", "expected an object, got %s",
		                rpc_describe(err, d));
	if (!json_is_integer(code))
		return rpc_fail(e, EBADMSG, "error.code", "expected an integer, got %s",
		                rpc_describe(code, d));
	c = json_integer_value(code);
	if (c < INT32_MIN || c > INT32_MAX)
		return rpc_fail(e, EBADMSG, "error.code", "expected a 32-bit integer, got %s",
		                rpc_describe(code, d));
	if (!json_is_string(msg))
		return rpc_fail(e, EBADMSG, "error.message", "expected a string, got %s",
		                rpc_describe(msg, d));
	r->code = (int)c;
	r->data = json_object_get(err, "data");
	if (json_is_object(r->data)) {
		field = json_object_get(r->data, "field");
		reason = json_object_get(r->data, "reason");
	}
	int ec = wb_rpc_error_errno(r->code);
	wb_error_set(&r->err, ec, NULL, 0, json_is_string(field) ? json_string_value(field) : NULL,
	             "%s",
	             json_is_string(reason) ? json_string_value(reason) : json_string_value(msg));
	if (!r->err.message[0])
		snprintf(r->err.message, sizeof(r->err.message), "%s",
		         wb_rpc_error_message(r->code));
	return 0;
}

static int reply_members(const json_t *o, struct wb_rpc_reply *r, wb_error *e)
{
	char d[RPC_DESCRIBE_MAX];
	const json_t *v = json_object_get(o, "jsonrpc"), *m, *id, *result, *err;

	if (!json_is_string(v) || json_string_length(v) != 3 || strcmp(json_string_value(v), "2.0"))
		return rpc_fail(e, EBADMSG, "jsonrpc", "expected \"2.0\", got %s",
		                rpc_describe(v, d));
	m = json_object_get(o, "method");
	id = json_object_get(o, "id");
	if (m) {
		if (!json_is_string(m))
			return rpc_fail(e, EBADMSG, "method", "expected a string, got %s",
			                rpc_describe(m, d));
		if (id)
			return rpc_fail(e, EBADMSG, "id",
			                "a request from the daemon: only notifications are expected");
		r->params = json_object_get(o, "params");
		if (r->params && !json_is_object(r->params) && !json_is_array(r->params))
			return rpc_fail(e, EBADMSG, "params",
			                "expected an object or an array, got %s",
			                rpc_describe(r->params, d));
		r->kind = WB_RPC_REPLY_NOTIFICATION;
		r->method = json_string_value(m);
		r->notify = notify_lookup(m);
		return 0;
	}
	if (!id)
		return rpc_fail(e, EBADMSG, "id", "an answer without an id");
	if (!json_is_string(id) && !json_is_number(id) && !json_is_null(id))
		return rpc_fail(e, EBADMSG, "id", "expected a string, a number or null, got %s",
		                rpc_describe(id, d));
	r->id = id;
	result = json_object_get(o, "result");
	err = json_object_get(o, "error");
	if (result && err)
		return rpc_fail(e, EBADMSG, "error", "an answer with both a result and an error");
	if (result) {
		r->kind = WB_RPC_REPLY_RESULT;
		r->result = result;
		return 0;
	}
	if (!err)
		return rpc_fail(e, EBADMSG, "result",
		                "an answer with neither a result nor an error");
	r->kind = WB_RPC_REPLY_ERROR;
	return reply_error(err, r, e);
}

int wb_rpc_reply_parse(const char *buf, size_t len, struct wb_rpc_reply *ret, wb_error *ret_err)
{
	struct wb_rpc_reply r;
	size_t n = line_content(buf, len);
	json_error_t jerr;
	const char *p;
	int k;

	if (n > WB_RPC_REPLY_MAX - 1)
		return rpc_fail(ret_err, EMSGSIZE, NULL, "a line longer than %d bytes",
		                WB_RPC_REPLY_MAX - 1);
	p = memchr(buf, 0, n);
	if (p)
		return rpc_fail(ret_err, EBADMSG, NULL, "byte %zu: a NUL byte",
		                (size_t)(p - buf) + 1);
	memset(&r, 0, sizeof(r));
	r.msg = json_loadb(buf, n, JSON_REJECT_DUPLICATES | JSON_ALLOW_NUL, &jerr);
	if (!r.msg) {
		if (json_error_code(&jerr) == json_error_out_of_memory)
			return wb_error_errno(ret_err, ENOMEM, NULL);
		return rpc_fail(ret_err, EBADMSG, NULL, "byte %d: %s", jerr.position, jerr.text);
	}
	if (!json_is_object(r.msg)) {
		json_decref(r.msg);
		return rpc_fail(ret_err, EBADMSG, NULL,
		                "a batch of answers (wingbench sends no batches)");
	}
	k = reply_members(r.msg, &r, ret_err);
	if (k < 0) {
		json_decref(r.msg);
		return k;
	}
	*ret = r;
	return 0;
}

void wb_rpc_reply_clear(struct wb_rpc_reply *r)
{
	if (!r)
		return;
	json_decref(r->msg);
	memset(r, 0, sizeof(*r));
}
