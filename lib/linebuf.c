/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "linebuf.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>

/* The first allocation, and how the buffer grows. */
#define FIRST_CAP 4096

void wb_linebuf_init(struct wb_linebuf *b, size_t max)
{
	*b = (struct wb_linebuf){ .max = max < 2 ? 2 : max };
}

void wb_linebuf_clear(struct wb_linebuf *b)
{
	free(b->buf);
	wb_linebuf_init(b, b->max);
}

ssize_t wb_linebuf_recv(struct wb_linebuf *b, int fd, int flags)
{
	/* What was handed out goes first. */
	if (b->start > 0) {
		memmove(b->buf, b->buf + b->start, b->len - b->start);
		b->len -= b->start;
		b->start = 0;
	}
	if (b->len >= b->max)
		return -EMSGSIZE;
	if (b->len == b->cap) {
		size_t cap = b->cap ? b->cap * 2 : FIRST_CAP;
		if (cap > b->max)
			cap = b->max;
		char *p = realloc(b->buf, cap);
		if (!p)
			return -ENOMEM;
		b->buf = p;
		b->cap = cap;
	}
	ssize_t n = recv(fd, b->buf + b->len, b->cap - b->len, flags);
	if (n < 0)
		return -errno;
	b->len += (size_t)n;
	return n;
}

int wb_linebuf_next(struct wb_linebuf *b, const char **ret_line, size_t *ret_len)
{
	size_t done = b->start + b->scanned;
	const char *nl = b->len > done ? memchr(b->buf + done, '\n', b->len - done) : NULL;

	if (!nl) {
		b->scanned = b->len - b->start;
		return 0;
	}
	*ret_line = b->buf + b->start;
	*ret_len = (size_t)(nl - *ret_line);
	b->start += *ret_len + 1;
	b->scanned = 0;
	return 1;
}

size_t wb_linebuf_pending(const struct wb_linebuf *b)
{
	return b->len - b->start;
}
