/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * The one clock of intervals and time-outs: CLOCK_MONOTONIC, which no
 * setting of the date moves, in ns. What the daemon's loop, its
 * acquisition thread, the sources' pacing and a client's time-outs all
 * measure with, so that their times compare (a live point's source_ns
 * against a client's receipt).
 */

#include <stdint.h>
#include <time.h>

static inline int64_t wb_clock_ns(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

/* The same in ms. */
static inline int64_t wb_clock_ms(void)
{
	return wb_clock_ns() / 1000000;
}
