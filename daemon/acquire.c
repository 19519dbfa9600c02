/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "acquire.h"
#include "clock.h"

#include <errno.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stdlib.h>
#include <time.h>
#include <unistd.h>

/* Frames a read asks for at most: 0.5 s at 2 kHz, a few ms at 200 kHz.
 * A read brings a source's period of frames (100 ms, lib/source.h): the
 * main loop is woken at each, and drains the ring in blocks. */
#define CHUNK_FRAMES 1024
/* How long a read may wait for frames: wbd_acquire_stop() wakes it. */
#define READ_TIMEOUT_MS 1000

struct wbd_acquire {
	pthread_t thread;
	wb_source *src;
	wb_ring *ring;
	int notify_fd;
	atomic_bool stop;
	/* The latest frame handed on and when. */
	atomic_uint_least64_t last_index;
	atomic_int_least64_t last_ns;
	double frames[CHUNK_FRAMES * WB_SOURCE_CHANNELS];
};

static void *run(void *p)
{
	wbd_acquire *a = p;

	while (!atomic_load_explicit(&a->stop, memory_order_acquire)) {
		uint64_t first = 0;
		/* The stop flag is looked at every READ_TIMEOUT_MS at least, and
		 * at once when wbd_acquire_stop() wakes the read. */
		ssize_t n = wb_source_read(a->src, a->frames, CHUNK_FRAMES, READ_TIMEOUT_MS,
		                           &first);
		if (n < 0) {
			wb_ring_set_error(a->ring, (int)n);
			break;
		}
		if (n == 0)
			continue;
		size_t put = wb_ring_write(a->ring, a->frames, (size_t)n);
		int64_t t = wb_clock_ns();
		atomic_store_explicit(&a->last_index, first + (uint64_t)n - 1,
		                      memory_order_relaxed);
		atomic_store_explicit(&a->last_ns, t, memory_order_release);
		if (put < (size_t)n) {
			/* The main loop fell behind by a whole ring: an overrun
			 * of ours, counted in the ring, never hidden. */
			wb_ring_set_error(a->ring, -ENOBUFS);
			break;
		}
		if (a->notify_fd >= 0) {
			uint64_t one = 1;
			(void)!write(a->notify_fd, &one, sizeof(one));
		}
	}
	if (a->notify_fd >= 0) {
		uint64_t one = 1;
		(void)!write(a->notify_fd, &one, sizeof(one));
	}
	return NULL;
}

wbd_acquire *wbd_acquire_start(wb_source *src, wb_ring *ring, int notify_fd)
{
	wbd_acquire *a = calloc(1, sizeof(*a));
	int r;

	if (!a)
		return NULL;
	a->src = src;
	a->ring = ring;
	a->notify_fd = notify_fd;
	wb_ring_reset(ring);
	r = pthread_create(&a->thread, NULL, run, a);
	if (r != 0) {
		free(a);
		errno = r;
		return NULL;
	}
	return a;
}

wbd_acquire *wbd_acquire_stop(wbd_acquire *a)
{
	if (!a)
		return NULL;
	atomic_store_explicit(&a->stop, true, memory_order_release);
	wb_source_wake(a->src);
	pthread_join(a->thread, NULL);
	free(a);
	return NULL;
}

void wbd_acquire_last(const wbd_acquire *a, uint64_t *ret_index, int64_t *ret_ns)
{
	*ret_ns = atomic_load_explicit(&((wbd_acquire *)a)->last_ns, memory_order_acquire);
	*ret_index = atomic_load_explicit(&((wbd_acquire *)a)->last_index, memory_order_relaxed);
}
