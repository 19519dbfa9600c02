/* SPDX-License-Identifier: GPL-3.0-or-later */
/* A client of the control socket: see client.h. */
#include "client.h"
#include "clock.h"

#include <errno.h>
#include <poll.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include "linebuf.h"
#include "paths.h"

/* Notifications kept while a call waits: beyond this many the oldest are
 * dropped (a client that never reads them). */
#define KEPT_MAX 65536

struct wb_client {
	int fd;
	char *path;
	int64_t next_id;
	struct wb_linebuf in;
	struct wb_rpc_reply *kept;
	size_t kept_first, kept_n, kept_cap;
};

wb_client *wb_client_connect(const char *path, wb_error *ret_err)
{
	struct sockaddr_un sa = { .sun_family = AF_UNIX };
	wb_client *c;

	if (!path)
		path = wb_default_socket_path();
	if (strlen(path) >= sizeof(sa.sun_path)) {
		wb_error_set(ret_err, ENAMETOOLONG, path, 0, NULL,
		             "a socket's path holds at most %zu bytes", sizeof(sa.sun_path) - 1);
		return NULL;
	}
	strcpy(sa.sun_path, path);
	c = calloc(1, sizeof(*c));
	if (!c || !(c->path = strdup(path))) {
		free(c);
		wb_error_errno(ret_err, ENOMEM, NULL);
		return NULL;
	}
	c->fd = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
	if (c->fd < 0 || connect(c->fd, (struct sockaddr *)&sa, sizeof(sa)) < 0) {
		int err = errno;
		wb_client_free(c);
		wb_error_errno(ret_err, err, path);
		return NULL;
	}
	wb_linebuf_init(&c->in, WB_RPC_REPLY_MAX);
	return c;
}

wb_client *wb_client_free(wb_client *c)
{
	if (!c)
		return NULL;
	if (c->fd >= 0)
		close(c->fd);
	for (size_t i = 0; i < c->kept_n; i++)
		wb_rpc_reply_clear(&c->kept[(c->kept_first + i) % c->kept_cap]);
	free(c->kept);
	wb_linebuf_clear(&c->in);
	free(c->path);
	free(c);
	return NULL;
}

static int gone(const wb_client *c, wb_error *ret_err)
{
	return wb_error_set(ret_err, ECONNRESET, c->path, 0, NULL,
	                    "the daemon closed the connection");
}

/* The next line from the daemon, parsed, waiting until the deadline (ms
 * on wb_clock_ms()'s clock; -1: none). */
static int read_reply(wb_client *c, int64_t deadline, struct wb_rpc_reply *ret, wb_error *ret_err)
{
	for (;;) {
		const char *line;
		size_t len;
		if (wb_linebuf_next(&c->in, &line, &len))
			return wb_rpc_reply_parse(line, len, ret, ret_err);
		int wait = -1;
		if (deadline >= 0) {
			int64_t left = deadline - wb_clock_ms();
			if (left <= 0)
				return wb_error_set(ret_err, ETIMEDOUT, c->path, 0, NULL,
				                    "the daemon did not answer in time");
			wait = left > 60000 ? 60000 : (int)left;
		}
		struct pollfd p = { .fd = c->fd, .events = POLLIN };
		int r = poll(&p, 1, wait);
		if (r < 0 && errno != EINTR)
			return wb_error_errno(ret_err, errno, c->path);
		if (r <= 0)
			continue;
		ssize_t n = wb_linebuf_recv(&c->in, c->fd, MSG_DONTWAIT);
		if (n == 0 || n == -ECONNRESET)
			return gone(c, ret_err);
		if (n == -EMSGSIZE)
			return wb_error_set(ret_err, EBADMSG, c->path, 0, NULL,
			                    "the daemon sent a line longer than %d bytes",
			                    WB_RPC_REPLY_MAX);
		if (n < 0 && n != -EAGAIN && n != -EINTR)
			return wb_error_errno(ret_err, (int)-n, c->path);
	}
}

static int keep(wb_client *c, struct wb_rpc_reply *r, wb_error *ret_err)
{
	if (c->kept_n == KEPT_MAX) {
		wb_rpc_reply_clear(&c->kept[c->kept_first]);
		c->kept_first = (c->kept_first + 1) % c->kept_cap;
		c->kept_n--;
	}
	if (c->kept_n == c->kept_cap) {
		size_t cap = c->kept_cap ? c->kept_cap * 2 : 16;
		struct wb_rpc_reply *p = malloc(cap * sizeof(*p));
		if (!p) {
			wb_rpc_reply_clear(r);
			return wb_error_errno(ret_err, ENOMEM, NULL);
		}
		for (size_t i = 0; i < c->kept_n; i++)
			p[i] = c->kept[(c->kept_first + i) % c->kept_cap];
		free(c->kept);
		c->kept = p;
		c->kept_cap = cap;
		c->kept_first = 0;
	}
	c->kept[(c->kept_first + c->kept_n) % c->kept_cap] = *r;
	c->kept_n++;
	return 0;
}

static int send_all(wb_client *c, const char *buf, size_t len, wb_error *ret_err)
{
	while (len > 0) {
		ssize_t n = send(c->fd, buf, len, MSG_NOSIGNAL);
		if (n < 0 && errno == EINTR)
			continue;
		if (n < 0)
			return errno == EPIPE || errno == ECONNRESET
			               ? gone(c, ret_err)
			               : wb_error_errno(ret_err, errno, c->path);
		buf += n;
		len -= (size_t)n;
	}
	return 0;
}

int wb_client_call(wb_client *c, enum wb_rpc_method method, json_t *params, int timeout_ms,
                   json_t **ret_result, wb_error *ret_err)
{
	int64_t id = ++c->next_id;
	int64_t deadline = timeout_ms < 0 ? -1 : wb_clock_ms() + timeout_ms;
	json_t *req = wb_rpc_request_new(id, method, params);
	size_t len;
	char *line = req ? wb_rpc_encode(req, &len) : NULL;
	int r;

	json_decref(req);
	if (!line)
		return wb_error_errno(ret_err, ENOMEM, NULL);
	r = send_all(c, line, len, ret_err);
	free(line);
	if (r < 0)
		return r;
	for (;;) {
		struct wb_rpc_reply rep;
		r = read_reply(c, deadline, &rep, ret_err);
		if (r < 0)
			return r;
		if (rep.kind == WB_RPC_REPLY_NOTIFICATION) {
			r = keep(c, &rep, ret_err);
			if (r < 0)
				return r;
			continue;
		}
		/* Our id, or null: an error about the line as a whole. */
		bool ours = json_is_null(rep.id) ||
		            (json_is_integer(rep.id) && json_integer_value(rep.id) == id);
		if (!ours) {
			wb_rpc_reply_clear(&rep);
			continue;
		}
		if (rep.kind == WB_RPC_REPLY_RESULT) {
			*ret_result = json_incref((json_t *)rep.result);
			r = 0;
		} else {
			if (ret_err)
				*ret_err = rep.err;
			r = -rep.err.code;
		}
		wb_rpc_reply_clear(&rep);
		return r;
	}
}

int wb_client_next(wb_client *c, int timeout_ms, struct wb_rpc_reply *ret, wb_error *ret_err)
{
	int64_t deadline = timeout_ms < 0 ? -1 : wb_clock_ms() + timeout_ms;

	if (c->kept_n > 0) {
		*ret = c->kept[c->kept_first];
		c->kept_first = (c->kept_first + 1) % c->kept_cap;
		c->kept_n--;
		return 0;
	}
	for (;;) {
		int r = read_reply(c, deadline, ret, ret_err);
		if (r < 0 || ret->kind == WB_RPC_REPLY_NOTIFICATION)
			return r;
		/* An answer nobody waits for (a call that timed out). */
		wb_rpc_reply_clear(ret);
	}
}
