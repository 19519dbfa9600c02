/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * Chebyshev type II low-pass design, in double precision.
 *
 * The design follows SciPy's cheby2(output='sos') step for step: the analog
 * prototype of cheb2ap, prewarping, lp2lp, the bilinear transform and the
 * 'nearest' pairing of zpk2sos, so that its sections match SciPy's to
 * rounding. The stop-band edge is where the attenuation first reaches
 * atten_db (the SciPy and MATLAB convention).
 */

#include <stddef.h>

#define WB_CHEBY2_MAX_ORDER 16
#define WB_CHEBY2_MAX_SECTIONS ((WB_CHEBY2_MAX_ORDER + 1) / 2)

typedef struct wb_cheby2 wb_cheby2;

/*
 * Checks design parameters. Returns NULL when they are valid, else a
 * sentence that names the parameter and what is allowed (static storage):
 * order 1..16, atten_db > 0 and finite, 0 < stopband_hz < rate_hz / 2.
 */
const char *wb_cheby2_invalid(unsigned order, double atten_db,
                              double stopband_hz, double rate_hz);

/* Designs the filter. NULL with errno EINVAL for invalid parameters,
 * ENOMEM when out of memory. */
wb_cheby2 *wb_cheby2_new(unsigned order, double atten_db, double stopband_hz,
                         double rate_hz);
wb_cheby2 *wb_cheby2_free(wb_cheby2 *f);

unsigned wb_cheby2_order(const wb_cheby2 *f);
double wb_cheby2_atten_db(const wb_cheby2 *f);
double wb_cheby2_stopband_hz(const wb_cheby2 *f);
double wb_cheby2_rate_hz(const wb_cheby2 *f);

/* Number of second-order sections: (order + 1) / 2. */
unsigned wb_cheby2_sections(const wb_cheby2 *f);

/* The sections, 6 doubles a row as SciPy prints them: b0 b1 b2 a0 a1 a2
 * (a0 = 1). The gain sits in the first row. Owned by f. */
const double *wb_cheby2_sos(const wb_cheby2 *f);

/* Magnitude response in dB at freq_hz (0 <= freq_hz <= rate_hz / 2). */
double wb_cheby2_response_db(const wb_cheby2 *f, double freq_hz);

/* The same for any nsec sections in the layout of wb_cheby2_sos(). */
double wb_sos_response_db(const double *sos, unsigned nsec, double freq_hz,
                          double rate_hz);

/*
 * Samples after which the impulse response has decayed below rel (e.g.
 * 1e-12) of its start, from the largest pole radius. Used to size the
 * cyclic extension of the zero-phase filter.
 */
size_t wb_cheby2_settle_samples(const wb_cheby2 *f, double rel);
