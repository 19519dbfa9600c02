/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * Lines read from a stream socket: the control protocol's framing (one
 * JSON text a line, lib/rpc.h), as the daemon reads its clients and a
 * client reads the daemon. Bytes go in with wb_linebuf_recv(), whole
 * lines come out with wb_linebuf_next(); a line longer than the limit is
 * refused as soon as the buffer holds that much without a "\n", never
 * read to its end.
 *
 * The buffer grows as lines need it, up to max bytes (a line and its
 * "\n"); one that holds less than a line never allocates again.
 */

#include <stddef.h>
#include <sys/types.h>

struct wb_linebuf {
	char *buf;
	size_t start; /* the first byte not yet handed out */
	size_t len;   /* bytes in buf */
	size_t cap;
	size_t max;
	size_t scanned; /* from start, bytes known to hold no "\n" */
};

/* An empty buffer for lines of at most max bytes with their "\n" (max >=
 * 2). Nothing is allocated until the first read. */
void wb_linebuf_init(struct wb_linebuf *b, size_t max);

/* Frees the buffer; b is empty again (same max). */
void wb_linebuf_clear(struct wb_linebuf *b);

/*
 * One recv() into the free room (flags: MSG_DONTWAIT, say). Returns the
 * bytes read (> 0), 0 at the end of the stream, or a negative errno:
 * recv()'s (-EAGAIN, -EINTR, -ECONNRESET...), -ENOMEM, or -EMSGSIZE when
 * the buffer already holds max bytes and no "\n" (the peer sends a line
 * that is too long: nothing more is read). Take every whole line out
 * (wb_linebuf_next() until it gives 0) before the next call.
 */
ssize_t wb_linebuf_recv(struct wb_linebuf *b, int fd, int flags);

/*
 * The next whole line, without its "\n", in *ret_line (*ret_len bytes; not
 * NUL-terminated; valid until the next call on b): 1, or 0 when no whole
 * line is there yet.
 */
int wb_linebuf_next(struct wb_linebuf *b, const char **ret_line, size_t *ret_len);

/* Bytes of the line not yet whole. */
size_t wb_linebuf_pending(const struct wb_linebuf *b);
