/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * A single-producer single-consumer ring of frames (nch doubles each):
 * how the daemon's acquisition thread hands frames to its main loop
 * (STYLE.md, "The daemon"; PipeWire's spa/utils/ringbuffer.h). Lock-free:
 * the producer owns the write count, the consumer the read count, each
 * published with a release store and read with an acquire load, so the
 * frames a side sees counted are the frames the other side wrote. The
 * memory is allocated once by wb_ring_new() and never again; neither side
 * ever blocks, allocates, or makes a system call.
 *
 * Frames are numbered from 0 since the last wb_ring_reset() (the start of
 * a repetition) in the order they were written: wb_ring_read_index() is
 * the index of the next frame the consumer gets. A frame the producer
 * could not write because the ring was full is not written and not
 * numbered, but counted (wb_ring_dropped()): frames are never lost
 * silently, and the daemon fails a repetition that dropped any (an
 * overrun). The producer can also publish a sticky error code (-EPIPE for
 * an overrun of the device, -ENODATA at the end of a replay): the first
 * one sticks until the reset; the frames written before it stay readable.
 *
 * Threads: one producer thread calls the producer's functions, one
 * consumer thread the consumer's; the counts (available, space, dropped,
 * error, indices) may be asked from either. wb_ring_new(), wb_ring_reset()
 * and wb_ring_free() need both sides quiet (between repetitions, or with
 * the acquisition thread joined).
 */

#include <stddef.h>
#include <stdint.h>

typedef struct wb_ring wb_ring;

/* The largest capacity_frames * nch wb_ring_new() takes: 2^28 doubles
 * (2 GiB). */
#define WB_RING_MAX_DOUBLES ((size_t)1 << 28)

/*
 * A ring of capacity_frames frames (>= 1) of nch doubles (>= 1), empty,
 * counts and error at 0, with capacity_frames * nch at most
 * WB_RING_MAX_DOUBLES. NULL with errno EINVAL (a size out of range) or
 * ENOMEM.
 */
wb_ring *wb_ring_new(size_t capacity_frames, size_t nch);

/* Frees r; NULL is fine. Returns NULL. */
wb_ring *wb_ring_free(wb_ring *r);

/* Empties r for a new repetition: no frames, indices from 0, no drops,
 * no error. Both sides quiet. */
void wb_ring_reset(wb_ring *r);

size_t wb_ring_capacity(const wb_ring *r); /* frames */
size_t wb_ring_channels(const wb_ring *r); /* doubles a frame */

/* Frames written and not yet read: what the consumer can read now (for
 * the producer, at most that: the consumer may have read more since). */
size_t wb_ring_available(const wb_ring *r);

/* ---- producer --------------------------------------------------------- */

/*
 * Copies as many of the n frames at frames (n * nch doubles, interleaved)
 * as fit into r and publishes them; the ones that do not fit (the last
 * n - returned) are counted as dropped. Returns how many were written,
 * 0..n. frames may be NULL when n is 0.
 */
size_t wb_ring_write(wb_ring *r, const double *frames, size_t n);

/* Frames that would fit now (a lower bound for the producer: the consumer
 * may have read more since). */
size_t wb_ring_space(const wb_ring *r);

/*
 * Publishes error (a negative errno; 0 and positive values are ignored)
 * after the frames written so far, unless an error was published before:
 * the first sticks until wb_ring_reset(). Returns the error that stands.
 */
int wb_ring_set_error(wb_ring *r, int error);

/* The index the next frame written will have: frames written since the
 * reset (dropped frames not counted). */
uint64_t wb_ring_write_index(const wb_ring *r);

/* ---- consumer --------------------------------------------------------- */

/*
 * Copies up to max of the waiting frames into frames (room for max * nch
 * doubles) and frees their room. Returns how many, 0 when none waits; the
 * index of the first in *ret_first_index when not NULL (also for 0: the
 * index of the next frame).
 */
size_t wb_ring_read(wb_ring *r, double *frames, size_t max, uint64_t *ret_first_index);

/*
 * The waiting frames that lie in one piece from the read position
 * (the ring's own memory; valid until they are advanced past): their
 * count, which may be less than wb_ring_available() where the ring wraps,
 * and *ret_frames (NULL when none). The index of the first in
 * *ret_first_index when not NULL. Nothing is freed: wb_ring_advance()
 * does that.
 */
size_t wb_ring_peek(const wb_ring *r, const double **ret_frames, uint64_t *ret_first_index);

/* Frees the room of the next n waiting frames (n at most
 * wb_ring_available(); more is cut to that). Returns how many. */
size_t wb_ring_advance(wb_ring *r, size_t n);

/* The index of the next frame the consumer reads. */
uint64_t wb_ring_read_index(const wb_ring *r);

/* Frames the producer could not write since the reset: the ring was
 * full. */
uint64_t wb_ring_dropped(const wb_ring *r);

/* The error the producer published (a negative errno), 0 when none. The
 * frames written before it are all counted in wb_ring_available() once
 * this returns it. */
int wb_ring_error(const wb_ring *r);
