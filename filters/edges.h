/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * Rising edges of the crank trigger (TTL, one rising edge per crank
 * revolution), located to a fraction of a sample (DESIGN.md, analysis
 * step 4).
 *
 * An edge is at sample i where x[i-1] < thr_v <= x[i]; its position is
 * (i-1) + (thr_v - x[i-1]) / (x[i] - x[i-1]) samples, in (i-1, i]: the
 * linear interpolation of the crossing.
 *
 * With hysteresis the detector is a Schmitt trigger: after an edge, the
 * signal must fall below thr_v - hyst_v before the next edge counts, so
 * that noise on a slow edge does not count one revolution twice. The
 * state starts "high" when x[0] >= thr_v (as if an edge had just
 * happened: a trace that starts with the trigger high needs a fall first)
 * and "low" otherwise. The position of an edge is always the
 * interpolation above, between the two samples around thr_v.
 *
 * With a minimum pulse width, an edge counts only when the signal stays
 * high (at or above thr_v - hyst_v) for at least that many samples after
 * it: a narrow spike of noise on a low trigger is no revolution. A pulse
 * still high when the trace ends counts.
 *
 * wb_edges_find() works on a whole trace; a wb_edge_detector finds the
 * same edges sample by sample, as they come (the daemon's controller and
 * live count): wb_edges_find() is made of it. Neither allocates.
 */

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/* The detector's state; set up by wb_edge_detector_init(), then private. */
struct wb_edge_detector {
	double thr_v, hyst_v, min_high_smp;
	bool started, high;
	double prev;    /* the sample before */
	double pending; /* an edge waiting for its pulse to be wide enough; < 0 none */
	uint64_t i;     /* the index of the next sample */
};

/* A detector with these settings (checked by the caller: finite, hyst_v
 * and min_high_smp >= 0), before the first sample. */
void wb_edge_detector_init(struct wb_edge_detector *d, double thr_v, double hyst_v,
                           double min_high_smp);

/*
 * The next sample (finite). Returns the position of an edge once it counts
 * (a fractional sample index from the first sample given, as
 * wb_edges_find() gives it), or -1. With a minimum pulse width an edge
 * counts that many samples after it, or at the fall that shows its pulse
 * wide enough, so a position comes out up to min_high_smp samples late;
 * at most one a sample, and in order.
 */
double wb_edge_detector_step(struct wb_edge_detector *d, double x);

/* The end of the signal: the edge of a pulse still high then counts (its
 * position), or -1. */
double wb_edge_detector_end(struct wb_edge_detector *d);

/*
 * Finds the rising edges of x[0..n) (volts) through thr_v and writes their
 * positions (fractional sample indices into x, increasing) to pos.
 *
 * hyst_v >= 0 (0: none); min_high_smp >= 0 samples (0: none). Only edges at positions >= start_smp count
 * (start_smp in samples, e.g. (tare_s + settle_s) * rate_hz); the
 * hysteresis state still follows the signal before start_smp, so the
 * result is exactly the edges of the whole signal from start_smp on.
 *
 * Capacity: at most cap positions are written, the first ones; *ret_n is
 * always the number of edges found, which may exceed cap (as snprintf):
 * the caller sees truncation as *ret_n > cap. pos may be NULL when cap is
 * 0, to count before allocating. n / 2 positions always suffice: every
 * edge needs one sample below the threshold and one at or above it.
 *
 * No edge (a constant, a trace too short, n = 0 with x NULL) gives
 * *ret_n = 0 and returns 0.
 *
 * Returns 0, or -EINVAL (nothing written, *ret_n untouched) when a
 * sample, thr_v, hyst_v, min_high_smp or start_smp is NaN, a sample or
 * thr_v or hyst_v or min_high_smp is infinite, hyst_v or min_high_smp < 0, x is NULL with n > 0, pos is NULL with
 * cap > 0, or ret_n is NULL. A NaN in a trigger trace means a broken
 * recording: no guess about where its edges were is safe.
 */
int wb_edges_find(const double *x, size_t n, double thr_v, double hyst_v, double min_high_smp,
                  double start_smp, double *pos, size_t cap, size_t *ret_n);
