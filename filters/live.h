/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * The live view's causal filter: liquid-dsp's IIR filter (single precision)
 * running the double-precision design of cheby2.h, one sample or a block at
 * a time, state kept. Single precision serves a display; the analysis runs
 * in double (sosfilt.h).
 *
 * Also liquid-dsp's own design of the same specification, as an
 * independent cross-check of cheby2.c.
 */

#include <stddef.h>

#include "cheby2.h"

typedef struct wb_live wb_live;

/* NULL with errno EINVAL (f NULL) or ENOMEM. The state starts at zero. */
wb_live *wb_live_new(const wb_cheby2 *f);
wb_live *wb_live_free(wb_live *l);

void wb_live_reset(wb_live *l);
float wb_live_step(wb_live *l, float x);

/* Filters n samples; y may be x. */
void wb_live_run(wb_live *l, const float *x, float *y, size_t n);

/*
 * Magnitude response in dB, at each of n frequencies (Hz, 0 ..  rate / 2),
 * of liquid-dsp's own single-precision Chebyshev II design for f's order,
 * attenuation, edge and rate (liquid_iirdes, second-order sections).
 * Returns 0, or -EINVAL for a frequency outside 0 .. rate / 2, -EIO when
 * liquid-dsp refuses the design.
 */
int wb_live_liquid_response_db(const wb_cheby2 *f, const double *freq_hz, double *ret_db, size_t n);
