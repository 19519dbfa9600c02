/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * Crank cycles: phase-normalisation and the ensemble average (DESIGN.md,
 * analysis steps 5 and 6).
 *
 * A normalised repetition is cycles * m contiguous doubles, cycle after
 * cycle, m points per cycle from phase 0 (the start edge) up to but not
 * including phase 1 (the next edge). Stateless: works on the caller's
 * buffers, allocates nothing.
 */

#include <stddef.h>

/*
 * Resamples every whole cycle of x[0..n) between consecutive edges
 * e[j] < e[j+1] (fractional sample positions, as wb_edges_find gives
 * them) to m points: point k of cycle j is x at e[j] + (e[j+1] - e[j]) * k / m,
 * k = 0..m-1, by linear interpolation between the two neighbouring
 * samples. Writes (n_edges - 1) * m values to y (fewer than two edges:
 * no cycle, nothing written, returns 0).
 *
 * Requires m >= 2, e strictly increasing and inside the signal:
 * 0 <= e[0] and e[n_edges - 1] <= n - 1. A NaN sample spreads to the
 * points next to it; it is not checked for. y must not overlap x.
 *
 * Returns 0, or -EINVAL for a NULL pointer (x and y may be NULL when there
 * is no cycle), m < 2, edges not strictly increasing, NaN or outside
 * [0, n - 1]; -EOVERFLOW when (n_edges - 1) * m does not fit a size_t.
 * Nothing is written on failure.
 */
int wb_cycles_normalise(const double *x, size_t n, const double *e, size_t n_edges, size_t m,
                        double *y);

/*
 * The same for nch channels of one repetition that share the trigger
 * (lift, power): x[c] has n samples, y[c] receives (n_edges - 1) * m
 * values. The positions and weights are worked out once per point for all
 * channels; the result is identical to nch calls of wb_cycles_normalise.
 * nch = 0 does nothing. Errors as wb_cycles_normalise, and -EINVAL when
 * one of the x[c] or y[c] is NULL.
 */
int wb_cycles_normalise_multi(const double *const *x, size_t nch, size_t n, const double *e,
                              size_t n_edges, size_t m, double *const *y);

/*
 * Ensemble average over n_reps repetitions: reps[r] holds at least nc
 * normalised cycles of m points (its first nc are used; nc is the fewest
 * whole cycles any repetition has, which the caller knows from the edge
 * counts). ens[k] = (sum over r of reps[r][k]) / n_reps for
 * k < nc * m, summed repetition by repetition in order r = 0, 1, ...
 * ens must not overlap the inputs.
 *
 * Returns 0, or -EINVAL for a NULL pointer, n_reps = 0, nc = 0 (a
 * repetition without one whole cycle has nothing to average) or m = 0;
 * -EOVERFLOW when nc * m does not fit a size_t.
 */
int wb_cycles_ensemble(const double *const *reps, size_t n_reps, size_t nc, size_t m, double *ens);

/*
 * Per-repetition mean over its first nc cycles of m points (rep_mean_lift):
 * means[r] = mean of reps[r][0 .. nc * m), computed as wb_stats_mean does.
 * Errors as wb_cycles_ensemble; nothing is written on failure.
 */
int wb_cycles_rep_means(const double *const *reps, size_t n_reps, size_t nc, size_t m,
                        double *means);
