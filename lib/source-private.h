/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * What the sources share inside lib/: their constructors, which
 * wb_source_new() calls after it has checked that the rig names a source
 * and that speed is allowed (finite, 0..WB_SOURCE_SPEED_MAX), and the
 * pacing of the simulated rig and the replay against the clock.
 */

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <sys/types.h>

#include "source.h"

struct wb_rig;

/* The fastest a sim or replay source may be asked to run (times real
 * time). */
#define WB_SOURCE_SPEED_MAX 1e6

/* The frames a paced source keeps for a reader that falls behind, in
 * seconds of frames (of the signal's time, whatever the speed): what a
 * Comedi card's buffer holds. A reader further behind is an overrun. */
#define WB_SOURCE_BUFFER_S 4.0

/* When no frame is there, a read waits until this long of frames are (of
 * the signal's time, whatever the speed; or its timeout): frames come in
 * blocks, one wake-up of the reader and of the daemon's loop a block,
 * rather than one a frame or one at each of a card's interrupts
 * (comedi_test's come every 4 ms). Each wake-up costs 30-100 us of CPU on
 * a virtual machine; 100 ms: ten a second, one a block of the live view,
 * and a motor controller that hears of its edges 100 ms late at most
 * (tests/bench/bench-daemon measures the CPU and the latency: 0.4 % of a
 * core at 2 kHz x 9, against 2.7 % with 1 ms). */
#define WB_SOURCE_PERIOD_S 100e-3

wb_source *wb_source_comedi_new(const struct wb_rig *rig, double speed, wb_error *ret_err);
wb_source *wb_source_sim_new(const struct wb_rig *rig, double speed, wb_error *ret_err);
wb_source *wb_source_replay_new(const struct wb_rig *rig, double speed, wb_error *ret_err);

/*
 * Frames handed on in real time (scaled by speed) from a start: frame i
 * is due once (i + 1) / (rate_hz * speed) seconds have passed since it,
 * on CLOCK_MONOTONIC. Speed 0: every frame is due at once (no clock).
 * Plain data inside the source; only the reader thread touches it
 * between start and stop.
 */
struct wb_source_pace {
	double frames_per_ns; /* rate_hz * speed / 1e9; 0: unpaced */
	uint64_t buffer_frames;
	uint64_t period_frames;
	/* Frames there are: a replay's; UINT64_MAX for the simulated rig.
	 * None beyond it is due, so a reader late at the end of a replay
	 * has overrun nothing. wb_source_pace_init() sets UINT64_MAX. */
	uint64_t end_frames;
	int64_t t0_ns;
	uint64_t handed; /* frames handed on since the start */
	int error;       /* sticky: -EPIPE */
};

/* For frames at rate_hz, run at speed (as wb_source_new() checked). */
void wb_source_pace_init(struct wb_source_pace *p, double rate_hz, double speed);

/* Starts the clock: frame 0 is the next. */
void wb_source_pace_start(struct wb_source_pace *p);

/*
 * How many of the next frames the reader may hand on now, at most max:
 * waits (wb_source_wait_until() on s, never longer than timeout_ms;
 * negative: until a period's frames are due) when none is due yet.
 * Returns the count, 0 when the time ran out, s was woken or all
 * end_frames were handed on, with the index of the first in
 * *ret_first_index and the count added to p->handed; or -EPIPE (sticky
 * until the next start) when more than buffer_frames were due and not yet
 * handed on.
 */
ssize_t wb_source_pace_take(struct wb_source_pace *p, const wb_source *s, size_t max,
                            int timeout_ms, uint64_t *ret_first_index);

/* Sleeps until t_ns (wb_clock_ns()) or until wb_source_wake(s): true
 * when woken (the wake-up is taken), false at t_ns or a signal. */
bool wb_source_wait_until(const wb_source *s, int64_t t_ns);
