/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * Execution of a Chebyshev II design in double precision (transposed
 * direct form II sections, as SciPy's sosfilt).
 *
 * wb_sosfilt is causal and keeps its state between calls: one sample or a
 * block at a time. wb_filtfilt is zero-phase (forward-backward). Both
 * allocate when they are made and never again.
 */

#include <stddef.h>

#include "cheby2.h"

typedef struct wb_sosfilt wb_sosfilt;

/* Copies the sections of f; f may be freed afterwards. NULL with errno set
 * on failure. The state starts at zero, as sosfilt(sos, x) does. */
wb_sosfilt *wb_sosfilt_new(const wb_cheby2 *f);
wb_sosfilt *wb_sosfilt_free(wb_sosfilt *s);

/* Zero state. */
void wb_sosfilt_reset(wb_sosfilt *s);

/* The state a constant input x has in steady state (SciPy's
 * sosfilt_zi(sos) * x): a block that starts at x has no transient. */
void wb_sosfilt_reset_steady(wb_sosfilt *s, double x);

double wb_sosfilt_step(wb_sosfilt *s, double x);

/* Filters n samples; y may be x. */
void wb_sosfilt_run(wb_sosfilt *s, const double *x, double *y, size_t n);

typedef struct wb_filtfilt wb_filtfilt;

/*
 * The longest impulse response (samples until it is below 1e-12, as
 * wb_cheby2_settle_samples() gives it) the cyclic form extends by: 2^21
 * samples, 16 MiB a side. A filter that rings longer (an edge a tiny
 * fraction of the rate, an extreme attenuation: poles a hair inside the
 * unit circle) would need terabytes and hours; the cyclic form refuses it.
 */
#define WB_FILTFILT_MAX_SETTLE ((size_t)1 << 21)

/*
 * A zero-phase filter for signals of up to max_n samples (and, for the
 * cyclic form, any period, when f settles within WB_FILTFILT_MAX_SETTLE
 * samples). Copies the sections of f.
 */
wb_filtfilt *wb_filtfilt_new(const wb_cheby2 *f, size_t max_n);
wb_filtfilt *wb_filtfilt_free(wb_filtfilt *z);

/* SciPy sosfiltfilt's default padding: 3 * (2 * sections + 1 - k), k the
 * smaller of the numbers of sections with b2 = 0 and with a2 = 0. */
size_t wb_filtfilt_padlen(const wb_filtfilt *z);

/*
 * Forward-backward filtering with SciPy sosfiltfilt's defaults: odd
 * extension by padlen samples at both ends, each pass started in the
 * steady state of its first sample. Where n <= padlen (SciPy refuses
 * those), the extension shrinks to n - 1 samples, so one sample or a
 * constant comes out unchanged, to rounding (the DC gain is 1 within
 * about 1e-14). y may be x.
 * Returns 0, or -EINVAL when n is 0 or exceeds max_n.
 */
int wb_filtfilt_run(wb_filtfilt *z, const double *x, double *y, size_t n);

/*
 * The same over several channels at once (nch arrays of n samples); faster
 * than one at a time, and spread over the threads set below, four
 * channels a thread. y[c] may be x[c].
 */
#define WB_FILTFILT_MAX_THREADS 8

/*
 * Lets wb_filtfilt_run_multi use up to threads (1..8) threads; each beyond
 * the first gets a work buffer now (no allocation while running).
 * Returns 0, -EINVAL, or -ENOMEM (then fewer threads are set).
 */
int wb_filtfilt_set_threads(wb_filtfilt *z, unsigned threads);

int wb_filtfilt_run_multi(wb_filtfilt *z, const double *const *x, double *const *y, size_t nch,
                          size_t n);

/*
 * Forward-backward over a cycle-locked signal of n = cycles * period
 * samples, extended circularly by whole cycles, enough for the impulse
 * response to die out (below 1e-12), on both sides, then cropped: there
 * are no edge transients. Returns 0, -E2BIG when the filter settles in
 * more than WB_FILTFILT_MAX_SETTLE samples, or -EINVAL when period is 0,
 * n is 0, not a multiple of period or exceeds max_n.
 */
int wb_filtfilt_run_cyclic(wb_filtfilt *z, const double *x, double *y, size_t n, size_t period);
