/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * lib/ring: the single-producer single-consumer ring of frames.
 *
 *  - one producer thread and one consumer thread exchange a long seeded
 *    sequence of frames in random chunk sizes (reads, and peeks with
 *    advances, of random sizes too): every frame arrives exactly once, in
 *    order, with its index;
 *  - a full ring writes what fits and counts the rest as dropped;
 *  - wraparound, for reads and for peeks; capacity 1;
 *  - the sticky error, after the frames written before it; the reset;
 *  - sizes out of range.
 *
 * Random draws come from testutil.h's generator: WB_SEED=<n> repeats a run.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <cmocka.h>

#include <errno.h>
#include <pthread.h>
#include <sched.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "ring.h"
#include "testutil.h"

#define NCH 9

/* Channel c of frame i of the sequence a seed makes: every value tells
 * where it belongs. */
static double value(uint64_t seed, uint64_t i, size_t c)
{
	return (double)(tu_mix(seed ^ (i * NCH + c)) >> 11);
}

static void fill(uint64_t seed, uint64_t first, double *frames, size_t n)
{
	for (size_t i = 0; i < n; i++)
		for (size_t c = 0; c < NCH; c++)
			frames[i * NCH + c] = value(seed, first + i, c);
}

/* Frames [first, first + n) of the sequence, or the first that is not. */
static void check(uint64_t seed, uint64_t first, const double *frames, size_t n)
{
	for (size_t i = 0; i < n; i++)
		for (size_t c = 0; c < NCH; c++)
			if (frames[i * NCH + c] != value(seed, first + i, c)) {
				print_error("frame %llu channel %zu: %.17g, expected %.17g "
				            "(WB_SEED=%llu)\n",
				            (unsigned long long)(first + i), c, frames[i * NCH + c],
				            value(seed, first + i, c),
				            (unsigned long long)tu_seed_value());
				fail();
			}
}

/* ---- two threads ------------------------------------------------------ */

struct exchange {
	wb_ring *ring;
	uint64_t seed;    /* of the values */
	uint64_t rng;     /* the producer's chunk sizes */
	uint64_t total;   /* frames to send */
	size_t max_chunk; /* frames a write at most */
};

static void *producer(void *arg)
{
	struct exchange *x = arg;
	double *buf = malloc(x->max_chunk * NCH * sizeof(double));
	uint64_t sent = 0, rng = x->rng;

	if (!buf)
		abort();
	while (sent < x->total) {
		size_t want = 1 + (size_t)(tu_mix(rng += TU_GOLDEN) % x->max_chunk);
		size_t space = wb_ring_space(x->ring);
		if (want > x->total - sent)
			want = (size_t)(x->total - sent);
		/* Only what fits, so that nothing is dropped: the test of the
		 * drops is below, on one thread. */
		if (want > space)
			want = space;
		if (want == 0) {
			sched_yield();
			continue;
		}
		fill(x->seed, sent, buf, want);
		if (wb_ring_write(x->ring, buf, want) != want)
			abort();
		sent += want;
	}
	wb_ring_set_error(x->ring, -ENODATA);
	free(buf);
	return NULL;
}

static void exchange_run(size_t capacity, uint64_t total, size_t max_chunk)
{
	struct exchange x = {
		.seed = tu_next(), .rng = tu_next(), .total = total, .max_chunk = max_chunk
	};
	size_t max_read = 2 * max_chunk;
	double *buf = malloc(max_read * NCH * sizeof(double));
	uint64_t got = 0;
	pthread_t th;

	assert_non_null(buf);
	x.ring = wb_ring_new(capacity, NCH);
	assert_non_null(x.ring);
	assert_int_equal(pthread_create(&th, NULL, producer, &x), 0);
	for (;;) {
		/* The error is published after the last frame: once it shows,
		 * what is available is all there is. */
		int err = wb_ring_error(x.ring);
		size_t avail = wb_ring_available(x.ring);
		uint64_t first;
		size_t n;

		assert_true(avail <= capacity);
		if (avail == 0 && err) {
			assert_int_equal(err, -ENODATA);
			break;
		}
		if (tu_below(2)) {
			n = wb_ring_read(x.ring, buf, 1 + tu_below((unsigned)max_read), &first);
			assert_true(first == got);
			check(x.seed, first, buf, n);
		} else {
			const double *p;
			n = wb_ring_peek(x.ring, &p, &first);
			assert_true(first == got);
			if (n)
				n = 1 + tu_below((unsigned)n);
			check(x.seed, first, p, n);
			assert_int_equal(wb_ring_advance(x.ring, n), n);
		}
		got += n;
		assert_true(wb_ring_read_index(x.ring) == got);
		if (n == 0)
			sched_yield();
	}
	assert_int_equal(pthread_join(th, NULL), 0);
	assert_true(got == total);
	assert_true(wb_ring_read_index(x.ring) == total);
	assert_true(wb_ring_write_index(x.ring) == total);
	assert_true(wb_ring_dropped(x.ring) == 0);
	wb_ring_free(x.ring);
	free(buf);
}

static void test_threads(void **state)
{
	(void)state;
	/* A capacity that is no power of two, chunks up to about half of
	 * it and reads up to about its size: every kind of wrap. */
	exchange_run(1000, 2000000, 500);
	/* Chunks larger than the ring: writes that fill it. */
	exchange_run(37, 200000, 100);
	/* Capacity 1: one frame at a time, always across the end. */
	exchange_run(1, 20000, 3);
}

/* ---- one thread ------------------------------------------------------- */

static void test_full_drops(void **state)
{
	(void)state;
	const uint64_t seed = tu_next();
	wb_ring *r = wb_ring_new(10, NCH);
	double in[20 * NCH], out[20 * NCH];
	uint64_t first;

	assert_non_null(r);
	assert_int_equal(wb_ring_capacity(r), 10);
	assert_int_equal(wb_ring_channels(r), NCH);
	assert_int_equal(wb_ring_space(r), 10);
	fill(seed, 0, in, 7);
	assert_int_equal(wb_ring_write(r, in, 7), 7);
	assert_int_equal(wb_ring_available(r), 7);
	assert_true(wb_ring_dropped(r) == 0);
	/* Three of the next seven fit: frames 7..9; the last four dropped. */
	fill(seed, 7, in, 7);
	assert_int_equal(wb_ring_write(r, in, 7), 3);
	assert_true(wb_ring_dropped(r) == 4);
	assert_int_equal(wb_ring_space(r), 0);
	assert_int_equal(wb_ring_write(r, in, 1), 0);
	assert_true(wb_ring_dropped(r) == 5);
	assert_true(wb_ring_write_index(r) == 10);
	/* A write of nothing drops nothing. */
	assert_int_equal(wb_ring_write(r, NULL, 0), 0);
	assert_true(wb_ring_dropped(r) == 5);

	assert_int_equal(wb_ring_read(r, out, 5, &first), 5);
	assert_true(first == 0);
	check(seed, 0, out, 5);
	/* Ten offered, five fit, across the end of the memory. */
	fill(seed, 10, in, 10);
	assert_int_equal(wb_ring_write(r, in, 10), 5);
	assert_true(wb_ring_dropped(r) == 10);
	assert_int_equal(wb_ring_available(r), 10);
	/* The numbering skips nothing: dropped frames are not numbered. */
	assert_int_equal(wb_ring_read(r, out, 20, &first), 10);
	assert_true(first == 5);
	check(seed, 5, out, 5);
	check(seed, 10, out + 5 * NCH, 5);
	assert_int_equal(wb_ring_read(r, out, 20, &first), 0);
	assert_true(first == 15);
	assert_true(wb_ring_read_index(r) == 15);

	wb_ring_reset(r);
	assert_true(wb_ring_dropped(r) == 0);
	assert_true(wb_ring_read_index(r) == 0);
	assert_true(wb_ring_write_index(r) == 0);
	assert_int_equal(wb_ring_available(r), 0);
	wb_ring_free(r);
}

static void test_wrap_peek(void **state)
{
	(void)state;
	const uint64_t seed = tu_next();
	wb_ring *r = wb_ring_new(8, NCH);
	double in[8 * NCH];
	const double *p;
	uint64_t first, next = 0, written = 0;

	assert_non_null(r);
	/* Many laps of the memory in steps that do not divide its size. */
	for (int lap = 0; lap < 100; lap++) {
		size_t n = 1 + tu_below(8);
		if (n > wb_ring_space(r))
			n = wb_ring_space(r);
		fill(seed, written, in, n);
		assert_int_equal(wb_ring_write(r, in, n), n);
		written += n;
		/* Peek sees the piece up to the end of the memory, then the
		 * rest. */
		size_t avail = wb_ring_available(r);
		size_t a = wb_ring_peek(r, &p, &first);
		assert_true(first == next);
		assert_true(a >= 1 && a <= avail);
		assert_true((next % 8) + a == 8 || a == avail);
		check(seed, next, p, a);
		size_t take = tu_below(2) ? a : 1 + tu_below((unsigned)a);
		assert_int_equal(wb_ring_advance(r, take), take);
		next += take;
	}
	/* Advancing past what waits stops there. */
	size_t left = wb_ring_available(r);
	assert_int_equal(wb_ring_advance(r, left + 5), left);
	assert_int_equal(wb_ring_peek(r, &p, &first), 0);
	assert_null(p);
	assert_true(first == written);
	wb_ring_free(r);
}

static void test_capacity_one(void **state)
{
	(void)state;
	wb_ring *r = wb_ring_new(1, 2);
	double a[4] = { 1, 2, 3, 4 }, out[4] = { 0 };
	uint64_t first;

	assert_non_null(r);
	for (int i = 0; i < 5; i++) {
		a[0] = i;
		assert_int_equal(wb_ring_write(r, a, 2), 1);
		assert_int_equal(wb_ring_available(r), 1);
		assert_int_equal(wb_ring_space(r), 0);
		assert_int_equal(wb_ring_read(r, out, 4, &first), 1);
		assert_true(first == (uint64_t)i);
		assert_true(out[0] == i && out[1] == 2);
	}
	assert_true(wb_ring_dropped(r) == 5);
	wb_ring_free(r);
}

static void test_errors(void **state)
{
	(void)state;
	wb_ring *r = wb_ring_new(4, 1);
	double a[3] = { 1, 2, 3 }, out[3];

	assert_non_null(r);
	assert_int_equal(wb_ring_error(r), 0);
	/* 0 and positive values publish nothing. */
	assert_int_equal(wb_ring_set_error(r, 0), 0);
	assert_int_equal(wb_ring_set_error(r, EPIPE), 0);
	assert_int_equal(wb_ring_error(r), 0);
	assert_int_equal(wb_ring_write(r, a, 3), 3);
	assert_int_equal(wb_ring_set_error(r, -EPIPE), -EPIPE);
	/* The first sticks. */
	assert_int_equal(wb_ring_set_error(r, -ENODATA), -EPIPE);
	assert_int_equal(wb_ring_error(r), -EPIPE);
	/* The frames before it are there to read. */
	assert_int_equal(wb_ring_read(r, out, 3, NULL), 3);
	assert_true(out[0] == 1 && out[2] == 3);
	assert_int_equal(wb_ring_error(r), -EPIPE);
	wb_ring_reset(r);
	assert_int_equal(wb_ring_error(r), 0);
	assert_int_equal(wb_ring_set_error(r, -ENODATA), -ENODATA);
	wb_ring_free(r);

	/* Sizes out of range. */
	errno = 0;
	assert_null(wb_ring_new(0, 9));
	assert_int_equal(errno, EINVAL);
	errno = 0;
	assert_null(wb_ring_new(9, 0));
	assert_int_equal(errno, EINVAL);
	errno = 0;
	assert_null(wb_ring_new(WB_RING_MAX_DOUBLES / 9 + 1, 9));
	assert_int_equal(errno, EINVAL);
	errno = 0;
	assert_null(wb_ring_new(SIZE_MAX, SIZE_MAX));
	assert_int_equal(errno, EINVAL);
	assert_null(wb_ring_free(NULL));
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test_setup(test_threads, tu_reseed_setup),
		cmocka_unit_test_setup(test_full_drops, tu_reseed_setup),
		cmocka_unit_test_setup(test_wrap_peek, tu_reseed_setup),
		cmocka_unit_test_setup(test_capacity_one, tu_reseed_setup),
		cmocka_unit_test_setup(test_errors, tu_reseed_setup),
	};

	tu_seed();
	return cmocka_run_group_tests(tests, NULL, NULL);
}
