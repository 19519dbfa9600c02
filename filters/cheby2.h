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

/* The design parameters, as wb_cheby2_check() names the one at fault. */
enum wb_cheby2_param {
	WB_CHEBY2_ORDER = 1,
	WB_CHEBY2_ATTEN,
	WB_CHEBY2_STOPBAND,
	WB_CHEBY2_RATE,
};

/*
 * Checks design parameters: order 1..16, 0 < atten_db <= 1000 (finite),
 * a finite rate_hz above 0, 0 < stopband_hz < rate_hz / 2. Returns 0 when
 * they are valid, else -EINVAL with *ret_param the parameter at fault and
 * *ret_why a phrase saying what it must be ("must be 1..16", static
 * storage); either pointer may be NULL. Parameters are checked in the
 * order order, atten_db, rate_hz, stopband_hz, so the edge is judged
 * against a valid rate.
 */
int wb_cheby2_check(unsigned order, double atten_db, double stopband_hz, double rate_hz,
                    enum wb_cheby2_param *ret_param, const char **ret_why);

/* The parameter's name as the API spells it: "order", "atten_db",
 * "stopband_hz", "rate_hz"; NULL for another value. */
const char *wb_cheby2_param_name(enum wb_cheby2_param param);

/* Designs the filter. NULL with errno EINVAL for invalid parameters,
 * ENOMEM when out of memory. */
wb_cheby2 *wb_cheby2_new(unsigned order, double atten_db, double stopband_hz, double rate_hz);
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
double wb_sos_response_db(const double *sos, unsigned nsec, double freq_hz, double rate_hz);

/*
 * Samples after which the impulse response has decayed below rel (e.g.
 * 1e-12) of its start, from the largest pole radius. Used to size the
 * cyclic extension of the zero-phase filter.
 */
size_t wb_cheby2_settle_samples(const wb_cheby2 *f, double rel);
