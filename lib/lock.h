/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * The motor controller of a repetition's settle time: it brings the crank
 * onto the nominal flapping frequency and says when it is locked there
 * (within a tolerance, +-0.5 % by default), from nothing but the crank
 * trigger's edges and the drive it sets.
 *
 * A motor's speed follows its voltage with a lag, and its steady speed
 * goes with the voltage. So: the drive starts at the nominal volts per Hz
 * times the frequency; near the end of the first approach from rest (the
 * two-cycle means changing by less than 2 %, each step clearly smaller than
 * the one before) the speed it is heading for is extrapolated (Aitken's
 * delta-squared, within 3 %) and the drive scaled by the frequency wanted
 * over it. After that, once the speed has settled (eight cycles since the
 * last correction, the mean of the last four within 0.3 % of the four
 * before) and the last eight cycles' mean is off by more than half the
 * tolerance, the drive is scaled again, at most 20 % a correction, locked
 * or not: the drive follows a slow drift through the measurement. Locked:
 * settled, the eight cycles' mean within half the tolerance and each of
 * the last three within it; it stays locked.
 *
 * On the simulated rig from rest (tests/test-lock.c, 1200 cases of 5-30
 * Hz, swings of 30-60 degrees, k 1-1.5): locked after 1.5 s at 20-25 Hz
 * (median; 2.4 s the longest), 3 s at 5-10 Hz (6.8 s); the longest in
 * cycles, 63. A repetition's settle time must leave that.
 *
 * Without a drive (a motor the technician runs, a replayed trace) the
 * controller only watches: locked once the frequency is within the
 * tolerance given and steady.
 *
 * Pure: no clock, no I/O, no allocation after wb_lock_new(); edges in
 * fractional frame indices (filters/edges.h's positions).
 */

#include <stdbool.h>

#include "error.h"

#define WB_LOCK_TOLERANCE 0.005
/* Cycles it watches at the least before it can say locked: a settle time
 * shorter than this many cycles can never lock. */
#define WB_LOCK_MIN_CYCLES 8

struct wb_lock_config {
	double rate_hz;      /* of the frames, > 0 */
	double freq_hz;      /* the nominal flapping frequency, > 0, < rate / 4 */
	double volts_per_hz; /* the motor's nominal gain, > 0 (driven only) */
	double max_v;        /* the drive's limit, > 0 (driven only) */
	double tolerance;    /* relative, > 0, < 0.5; 0: WB_LOCK_TOLERANCE */
	bool driven;         /* the controller sets the drive */
};

typedef struct wb_lock wb_lock;

/* NULL with errno EINVAL (*ret_err naming the field) or ENOMEM. */
wb_lock *wb_lock_new(const struct wb_lock_config *cfg, wb_error *ret_err);
wb_lock *wb_lock_free(wb_lock *l);

/* The motor is switched on: the controller forgets the edges it saw and
 * returns the drive to start with (0 when not driven). */
double wb_lock_start(wb_lock *l);

/* A rising trigger edge at frame position pos (increasing): returns the
 * drive to set now (the same when nothing changes). */
double wb_lock_edge(wb_lock *l, double pos);

bool wb_lock_locked(const wb_lock *l);

/* The last cycle's frequency, Hz (0 before two edges), and the drive. */
double wb_lock_freq_hz(const wb_lock *l);
double wb_lock_drive_v(const wb_lock *l);
