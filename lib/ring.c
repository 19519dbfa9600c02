/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "ring.h"

#include <errno.h>
#include <stdalign.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>

/* Apart, so that the two sides' counts do not share a cache line. */
#define LINE 64

struct wb_ring {
	/* Frames written and read since the reset: each written by its own
	 * side only, with a release store after the frames (or before their
	 * room is reused), read by the other side with an acquire load. Both
	 * only grow; their difference is what waits, at most cap. */
	alignas(LINE) _Atomic uint64_t head;
	alignas(LINE) _Atomic uint64_t tail;
	/* The producer's: frames that did not fit, and the first error. */
	alignas(LINE) _Atomic uint64_t dropped;
	_Atomic int error;
	alignas(LINE) size_t cap;
	size_t nch;
	double *buf; /* cap * nch */
};

wb_ring *wb_ring_new(size_t capacity_frames, size_t nch)
{
	wb_ring *r;

	if (capacity_frames < 1 || nch < 1 || nch > WB_RING_MAX_DOUBLES ||
	    capacity_frames > WB_RING_MAX_DOUBLES / nch) {
		errno = EINVAL;
		return NULL;
	}
	r = aligned_alloc(alignof(wb_ring), sizeof(*r));
	if (!r) {
		errno = ENOMEM;
		return NULL;
	}
	memset(r, 0, sizeof(*r));
	r->cap = capacity_frames;
	r->nch = nch;
	r->buf = malloc(capacity_frames * nch * sizeof(double));
	if (!r->buf) {
		free(r);
		errno = ENOMEM;
		return NULL;
	}
	wb_ring_reset(r);
	return r;
}

wb_ring *wb_ring_free(wb_ring *r)
{
	if (!r)
		return NULL;
	free(r->buf);
	free(r);
	return NULL;
}

void wb_ring_reset(wb_ring *r)
{
	atomic_store_explicit(&r->head, 0, memory_order_relaxed);
	atomic_store_explicit(&r->tail, 0, memory_order_relaxed);
	atomic_store_explicit(&r->dropped, 0, memory_order_relaxed);
	atomic_store_explicit(&r->error, 0, memory_order_relaxed);
	/* Whoever starts the two sides next (pthread_create, a mutex, a
	 * flag with its own ordering) publishes these with everything else. */
	atomic_thread_fence(memory_order_seq_cst);
}

size_t wb_ring_capacity(const wb_ring *r)
{
	return r->cap;
}

size_t wb_ring_channels(const wb_ring *r)
{
	return r->nch;
}

size_t wb_ring_available(const wb_ring *r)
{
	uint64_t tail = atomic_load_explicit(&r->tail, memory_order_acquire);
	uint64_t head = atomic_load_explicit(&r->head, memory_order_acquire);

	/* A thread that is neither side may see the two counts at different
	 * times: never more than the ring holds. */
	return head >= tail ? (size_t)(head - tail < r->cap ? head - tail : r->cap) : 0;
}

/* ---- producer --------------------------------------------------------- */

size_t wb_ring_space(const wb_ring *r)
{
	return r->cap - wb_ring_available(r);
}

size_t wb_ring_write(wb_ring *r, const double *frames, size_t n)
{
	/* Only this side writes head: a relaxed load of its own count. The
	 * acquire on tail orders the consumer's reads of the room it freed
	 * before this side's writes into it. */
	uint64_t head = atomic_load_explicit(&r->head, memory_order_relaxed);
	uint64_t tail = atomic_load_explicit(&r->tail, memory_order_acquire);
	size_t space = r->cap - (size_t)(head - tail);
	size_t m = n < space ? n : space;

	if (m > 0) {
		size_t pos = (size_t)(head % r->cap);
		size_t first = r->cap - pos < m ? r->cap - pos : m;
		memcpy(r->buf + pos * r->nch, frames, first * r->nch * sizeof(double));
		if (m > first)
			memcpy(r->buf, frames + first * r->nch,
			       (m - first) * r->nch * sizeof(double));
		atomic_store_explicit(&r->head, head + m, memory_order_release);
	}
	if (m < n) {
		uint64_t d = atomic_load_explicit(&r->dropped, memory_order_relaxed);
		atomic_store_explicit(&r->dropped, d + (n - m), memory_order_release);
	}
	return m;
}

int wb_ring_set_error(wb_ring *r, int error)
{
	int none = 0;

	if (error >= 0)
		return atomic_load_explicit(&r->error, memory_order_acquire);
	/* Release: the frames written before it are visible to whoever sees
	 * the error. */
	if (atomic_compare_exchange_strong_explicit(&r->error, &none, error, memory_order_release,
	                                            memory_order_acquire))
		return error;
	return none;
}

uint64_t wb_ring_write_index(const wb_ring *r)
{
	return atomic_load_explicit(&r->head, memory_order_acquire);
}

/* ---- consumer --------------------------------------------------------- */

size_t wb_ring_peek(const wb_ring *r, const double **ret_frames, uint64_t *ret_first_index)
{
	uint64_t tail = atomic_load_explicit(&r->tail, memory_order_relaxed);
	uint64_t head = atomic_load_explicit(&r->head, memory_order_acquire);
	size_t pos = (size_t)(tail % r->cap);
	size_t avail = (size_t)(head - tail);
	size_t n = r->cap - pos < avail ? r->cap - pos : avail;

	if (ret_frames)
		*ret_frames = n ? r->buf + pos * r->nch : NULL;
	if (ret_first_index)
		*ret_first_index = tail;
	return n;
}

size_t wb_ring_advance(wb_ring *r, size_t n)
{
	uint64_t tail = atomic_load_explicit(&r->tail, memory_order_relaxed);
	uint64_t head = atomic_load_explicit(&r->head, memory_order_acquire);
	size_t avail = (size_t)(head - tail);

	if (n > avail)
		n = avail;
	/* Release: this side's reads of the frames come before the producer
	 * may overwrite them. */
	if (n > 0)
		atomic_store_explicit(&r->tail, tail + n, memory_order_release);
	return n;
}

size_t wb_ring_read(wb_ring *r, double *frames, size_t max, uint64_t *ret_first_index)
{
	uint64_t tail = atomic_load_explicit(&r->tail, memory_order_relaxed);
	uint64_t head = atomic_load_explicit(&r->head, memory_order_acquire);
	size_t avail = (size_t)(head - tail);
	size_t m = max < avail ? max : avail;

	if (ret_first_index)
		*ret_first_index = tail;
	if (m == 0)
		return 0;
	size_t pos = (size_t)(tail % r->cap);
	size_t first = r->cap - pos < m ? r->cap - pos : m;
	memcpy(frames, r->buf + pos * r->nch, first * r->nch * sizeof(double));
	if (m > first)
		memcpy(frames + first * r->nch, r->buf, (m - first) * r->nch * sizeof(double));
	atomic_store_explicit(&r->tail, tail + m, memory_order_release);
	return m;
}

uint64_t wb_ring_read_index(const wb_ring *r)
{
	return atomic_load_explicit(&r->tail, memory_order_acquire);
}

uint64_t wb_ring_dropped(const wb_ring *r)
{
	return atomic_load_explicit(&r->dropped, memory_order_acquire);
}

int wb_ring_error(const wb_ring *r)
{
	return atomic_load_explicit(&r->error, memory_order_acquire);
}
