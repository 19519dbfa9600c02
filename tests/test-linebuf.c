/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * lib/linebuf: lines out of a stream whatever the pieces it comes in, the
 * longest line taken and one byte more refused without reading on, the
 * end of the stream and a line left unfinished.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#include "linebuf.h"
#include "testutil.h"

static void pair(int sv[2])
{
	assert_int_equal(socketpair(AF_UNIX, SOCK_STREAM, 0, sv), 0);
}

/* Random lines sent in random pieces come out whole, in order. */
static void test_pieces(void **state)
{
	for (int c = 0; c < 50; c++) {
		size_t max = (size_t)tu_int(2, 300), nlines = (size_t)tu_int(1, 200), len = 0;
		char *text = malloc(nlines * max);
		size_t *lens = malloc(nlines * sizeof(*lens));
		int sv[2];
		struct wb_linebuf b;

		assert_non_null(text);
		assert_non_null(lens);
		for (size_t i = 0; i < nlines; i++) {
			lens[i] = (size_t)tu_int(0, (int)max - 1);
			for (size_t k = 0; k < lens[i]; k++)
				text[len++] = (char)('a' + tu_int(0, 25));
			text[len++] = '\n';
		}
		pair(sv);
		wb_linebuf_init(&b, max);
		size_t sent = 0, got = 0, at = 0;
		while (got < nlines) {
			if (sent < len) {
				size_t n = (size_t)tu_int(1, 64);
				if (n > len - sent)
					n = len - sent;
				assert_int_equal(send(sv[0], text + sent, n, 0), (ssize_t)n);
				sent += n;
			}
			ssize_t r = wb_linebuf_recv(&b, sv[1], MSG_DONTWAIT);
			assert_true(r > 0 || r == -EAGAIN);
			const char *line;
			size_t n;
			while (wb_linebuf_next(&b, &line, &n)) {
				assert_int_equal(n, lens[got]);
				assert_memory_equal(line, text + at, n);
				at += n + 1;
				got++;
			}
		}
		assert_int_equal(wb_linebuf_pending(&b), 0);
		wb_linebuf_clear(&b);
		close(sv[0]);
		close(sv[1]);
		free(text);
		free(lens);
	}
}

/* max bytes with the "\n": taken; one more without it: refused, the
 * rest not read. */
static void test_limit(void **state)
{
	enum { MAX = 5000 };
	static char buf[3 * MAX];
	struct wb_linebuf b;
	const char *line;
	size_t n;
	int sv[2];

	pair(sv);
	memset(buf, 'x', sizeof(buf));
	buf[MAX - 1] = '\n';
	wb_linebuf_init(&b, MAX);
	assert_int_equal(send(sv[0], buf, MAX, 0), MAX);
	ssize_t total = 0;
	while (!wb_linebuf_next(&b, &line, &n)) {
		ssize_t r = wb_linebuf_recv(&b, sv[1], 0);
		assert_true(r > 0);
		total += r;
	}
	assert_int_equal(n, MAX - 1);
	assert_int_equal(total, MAX);
	/* Now a line of MAX bytes before its "\n". */
	buf[MAX - 1] = 'x';
	assert_int_equal(send(sv[0], buf, MAX + 10, 0), MAX + 10);
	ssize_t r;
	while ((r = wb_linebuf_recv(&b, sv[1], MSG_DONTWAIT)) > 0)
		assert_int_equal(wb_linebuf_next(&b, &line, &n), 0);
	assert_int_equal(r, -EMSGSIZE);
	assert_int_equal(wb_linebuf_pending(&b), MAX);
	wb_linebuf_clear(&b);
	close(sv[0]);
	close(sv[1]);
}

/* The end of the stream, with half a line: 0, the half kept. */
static void test_eof(void **state)
{
	struct wb_linebuf b;
	const char *line;
	size_t n;
	int sv[2];

	pair(sv);
	wb_linebuf_init(&b, 100);
	assert_int_equal(wb_linebuf_next(&b, &line, &n), 0);
	assert_int_equal(send(sv[0], "one\ntw", 6, 0), 6);
	close(sv[0]);
	assert_int_equal(wb_linebuf_recv(&b, sv[1], 0), 6);
	assert_int_equal(wb_linebuf_next(&b, &line, &n), 1);
	assert_int_equal(n, 3);
	assert_memory_equal(line, "one", 3);
	assert_int_equal(wb_linebuf_next(&b, &line, &n), 0);
	assert_int_equal(wb_linebuf_recv(&b, sv[1], 0), 0);
	assert_int_equal(wb_linebuf_pending(&b), 2);
	assert_int_equal(wb_linebuf_recv(&b, -1, 0), -EBADF);
	wb_linebuf_clear(&b);
	close(sv[1]);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_pieces),
		cmocka_unit_test(test_limit),
		cmocka_unit_test(test_eof),
	};
	tu_seed();
	return cmocka_run_group_tests(tests, NULL, NULL);
}
