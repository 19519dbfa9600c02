/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * Sample-rate conversion through libsoxr, in double precision.
 *
 * Brings a trace recorded at another rate (a CSV at 5000 Hz, an oversampled
 * acquisition) to the analysis rate before cycles are cut (DESIGN.md,
 * analysis step 5). The filter is linear phase and soxr removes its delay,
 * so output sample k lies at time k / out_rate_hz on the input's time axis
 * (input sample 0 at time 0): nothing downstream needs to know the trace
 * was resampled. A whole trace of n samples gives round(n * out / in)
 * samples (soxr's own count when it is flushed).
 *
 * Quality. The default is WB_RESAMPLE_VHQ, soxr's "very high quality":
 * 28-bit precision, i.e. about 28 * 6.02 = 169 dB of stop-band rejection,
 * against 20 bits (about 120 dB) for WB_RESAMPLE_HQ. Both keep the band
 * 0 .. 0.913 of the lower Nyquist frequency with at most 0.01 dB of roll-off
 * (soxr's SOXR_ROLLOFF_SMALL; measured below 3e-4 in amplitude up to 0.8 of
 * Nyquist) and start their stop band at that Nyquist frequency, so a tone
 * above it does not alias. VHQ is the default because it puts the resampler
 * far below the noise of any DAQ card (16 to 24 bits) and of the double
 * arithmetic after it, for a cost that does not matter at the rig's trace
 * lengths. Either way soxr computes in double precision (its HQ would
 * otherwise compute in single precision) and with its high-precision clock,
 * which keeps irrational ratios time-aligned to ~1e-12 of a sample.
 *
 * A ratio of exactly 1 is soxr's pass-through: the output is the input.
 */

#include <stddef.h>

enum wb_resample_quality {
	WB_RESAMPLE_DEFAULT = 0, /* WB_RESAMPLE_VHQ */
	WB_RESAMPLE_HQ,          /* soxr SOXR_HQ: 20 bits, ~120 dB */
	WB_RESAMPLE_VHQ,         /* soxr SOXR_VHQ: 28 bits, ~169 dB */
};

/* Largest ratio either way (out/in or in/out). */
#define WB_RESAMPLE_MAX_RATIO 1000.0

/* Largest block the streaming form takes at once. */
#define WB_RESAMPLE_MAX_BLOCK ((size_t)1 << 20)

/*
 * Rates are valid when both are finite and > 0 and neither is more than
 * WB_RESAMPLE_MAX_RATIO times the other.
 */

/*
 * The number of samples a whole trace of n samples becomes:
 * round(n * out_rate_hz / in_rate_hz), computed as soxr computes it.
 * Returns 0, -EINVAL for invalid rates or a NULL ret_len, -EOVERFLOW when
 * the result would not fit.
 */
int wb_resample_len(double in_rate_hz, double out_rate_hz, size_t n, size_t *ret_len);

/*
 * Converts the whole trace x[0 .. n) to y, which must hold
 * wb_resample_len() samples (y_cap is its room) and must not overlap x.
 * Time-aligned as above. Near either end the output rings, as any
 * band-limited version of a signal cut off by the trace ends must: up to
 * ~0.3 of the amplitude at the end itself, below ~3e-4 from 100 samples
 * (at the lower of the two rates) in.
 * n = 0 gives 0 samples. For offline use: it builds and frees a resampler,
 * so it allocates; the streaming form below is for the acquisition path.
 * Returns 0 and the count in *ret_n; -EINVAL for invalid rates or quality
 * or NULL pointers, -ENOBUFS when y_cap is too small, -EOVERFLOW, -ENOMEM,
 * -EIO when soxr fails. y is undefined after a failure.
 */
int wb_resample_trace(double in_rate_hz, double out_rate_hz, enum wb_resample_quality quality,
                      const double *x, size_t n, double *y, size_t y_cap, size_t *ret_n);

/*
 * The same with no start-up or end transient: x is extended at both ends
 * by its first and last values for the length of the resampler's filter
 * (at least WB_RESAMPLE_HOLD output samples), resampled, and cropped back
 * to the wb_resample_len() samples of x, time-aligned as above. A trace
 * whose ends are steady (a tare window with the motor off) comes out
 * without the ringing of a cut-off trace (DESIGN.md, analysis step 5).
 * The extension is chosen so that it is a whole number of output samples
 * (exact for rates whose ratio is a fraction of numbers below 10^5, all a
 * rig uses); otherwise the output is shifted by the remainder, less than
 * half an output sample, the same for every channel of a repetition.
 * Allocates the extended trace. Returns as wb_resample_trace().
 */
#define WB_RESAMPLE_HOLD 256
int wb_resample_trace_held(double in_rate_hz, double out_rate_hz, enum wb_resample_quality quality,
                           const double *x, size_t n, double *y, size_t y_cap, size_t *ret_n);

typedef struct wb_resample wb_resample;

/*
 * A streaming resampler that takes blocks of up to max_block samples
 * (1 .. WB_RESAMPLE_MAX_BLOCK). Feed it with wb_resample_process(), end
 * with wb_resample_flush(): the concatenated output equals
 * wb_resample_trace() of the concatenated input (to rounding; tested to
 * 1e-12).
 * NULL with errno EINVAL for invalid parameters, ENOMEM.
 */
wb_resample *wb_resample_new(double in_rate_hz, double out_rate_hz,
                             enum wb_resample_quality quality, size_t max_block);
wb_resample *wb_resample_free(wb_resample *r);

/*
 * Room for the output of one block that lets the stream keep up:
 * ceil(max_block * out / in) + 2. Less room loses nothing (what does not
 * fit comes out on a later call) but lets soxr's queue grow.
 */
size_t wb_resample_max_out(const wb_resample *r);

/*
 * Takes x[0 .. n), n <= max_block (x may be NULL when n is 0), and writes
 * at most y_cap resampled samples to y, their count in *ret_n. Output lags
 * input by the filter's length and comes in bursts (soxr works on blocks):
 * a call may write nothing. soxr's internal queues grow (realloc) to the
 * size the stream needs early on and never shrink, so a stream that has
 * settled allocates nothing (measured: none after the first ~5000 blocks
 * of random sizes, none at all for fixed-size blocks after the first 50).
 * Returns 0; -EINVAL for NULL pointers, n > max_block, or after a flush
 * (reset first); -EIO when soxr fails.
 */
int wb_resample_process(wb_resample *r, const double *x, size_t n, double *y, size_t y_cap,
                        size_t *ret_n);

/*
 * Ends the input and writes at most y_cap of the remaining samples; call
 * again until *ret_n is 0. Returns 0, -EINVAL for NULL pointers, -EIO.
 */
int wb_resample_flush(wb_resample *r, double *y, size_t y_cap, size_t *ret_n);

/*
 * Readies r for a new trace with the same parameters. soxr rebuilds its
 * filters for this, so it allocates: not for the acquisition path.
 * Returns 0, -EINVAL for NULL, -ENOMEM.
 */
int wb_resample_reset(wb_resample *r);
