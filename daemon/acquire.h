/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * The acquisition plane (STYLE.md, "The daemon"): one thread that only
 * moves frames from the source into the ring. It never waits on disk,
 * SQLite, the analysis or a client: it waits for the device (or the
 * simulated rig's clock) and nothing else. The source must be started
 * before and stopped after (the main loop does both); the thread ends on
 * wbd_acquire_stop(), on a source error (published in the ring: -EPIPE,
 * -ENODATA, ...) or when the ring is full (counted as dropped there).
 */

#include <stdint.h>

#include "ring.h"
#include "source.h"

typedef struct wbd_acquire wbd_acquire;

/*
 * Starts the thread reading src into ring (reset first), at most
 * chunk_frames a read. notify_fd, when >= 0, is written 8 bytes (an
 * eventfd's increment) at most every 10 ms of frames, so that the main
 * loop wakes for them; it may be -1 (the loop polls). NULL with errno set.
 */
wbd_acquire *wbd_acquire_start(wb_source *src, wb_ring *ring, int notify_fd);

/* Asks the thread to end and joins it. Returns NULL. Accepts NULL. */
wbd_acquire *wbd_acquire_stop(wbd_acquire *a);

/* Nanoseconds (CLOCK_MONOTONIC) at which the frame of index idx left the
 * source, as the thread last stamped it (the latest frame it handed on
 * and when): for the latency figures. */
void wbd_acquire_last(const wbd_acquire *a, uint64_t *ret_index, int64_t *ret_ns);
