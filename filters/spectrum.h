/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * One-sided power spectrum and dominant-frequency estimate of a block of n
 * samples, through liquid-dsp's FFT (single precision: the values carry
 * ~1e-7 relative error, plenty for a live view and a frequency estimate).
 *
 * The block's mean is removed (in double, so a large offset costs no
 * precision) and a periodic Hann window w[t] = (1 - cos(2 pi t / n)) / 2
 * applied. Bin k (0 .. n/2) lies at k * rate_hz / n and holds
 *
 *     P[k] = c_k |X[k]|^2 / (sum w)^2,   X = DFT of (x - mean) w,
 *
 * with c_k = 2 for the bins that stand for two (k != 0 and 2k != n) and 1
 * for DC and Nyquist. So a sine of amplitude A on a bin shows A^2 / 2 there
 * (its mean power, in the input's unit squared) and A^2 / 8 on both
 * neighbours; off a bin its peak drops by up to 1.42 dB (Hann scalloping).
 * Summed over all bins the spectrum gives 1.5 times the mean power of the
 * signal (1.5 bins is Hann's noise bandwidth): exactly,
 * sum P = n sum ((x - mean) w)^2 / (sum w)^2.
 *
 * The frequency estimate takes the highest local maximum of |X| among the
 * bins in [fmin_hz, fmax_hz] and refines it with the ratio of the larger
 * neighbour to the peak, alpha, which for a Hann window and one tone
 * gives the offset exactly: delta = (2 alpha - 1) / (alpha + 1) bins.
 * What is left is leakage from other components: a tone d bins from DC
 * (its own mirror image) or from another tone is off by about
 * A_other / A / (pi d^3) bins, i.e. < 1e-4 bins beyond 20 bins from DC.
 */

#include <stddef.h>

/* Block lengths: enough bins for a peak with two neighbours, and a bound
 * that keeps the buffers and liquid's unsigned lengths sane. */
#define WB_SPECTRUM_MIN_N 4
#define WB_SPECTRUM_MAX_N ((size_t)1 << 24)

typedef struct wb_spectrum wb_spectrum;

/*
 * For blocks of n samples (WB_SPECTRUM_MIN_N .. WB_SPECTRUM_MAX_N) taken at
 * rate_hz (finite, > 0). Any n works (liquid's own FFT, not FFTW: mixed
 * radix, Rader for primes); products of small primes are fastest.
 * NULL with errno EINVAL for invalid parameters, ENOMEM.
 */
wb_spectrum *wb_spectrum_new(size_t n, double rate_hz);
wb_spectrum *wb_spectrum_free(wb_spectrum *s);

size_t wb_spectrum_n(const wb_spectrum *s);
double wb_spectrum_rate_hz(const wb_spectrum *s);

/* Bins of the one-sided spectrum: n / 2 + 1. */
size_t wb_spectrum_bins(const wb_spectrum *s);

/* Bin spacing, rate_hz / n. */
double wb_spectrum_bin_hz(const wb_spectrum *s);

/*
 * The power spectrum of x[0 .. n) into power[0 .. bins), scaled as above.
 * s keeps working buffers, so one s serves one thread.
 * Returns 0; -EINVAL for NULL pointers or a non-finite sum of x, -ENOBUFS
 * when power_len < bins. power is untouched on failure.
 */
int wb_spectrum_power(wb_spectrum *s, const double *x, double *power, size_t power_len);

/*
 * The dominant frequency of x[0 .. n) within [fmin_hz, fmax_hz], in Hz.
 * Candidates are the bins in the range that have two neighbours (1 ..
 * bins - 2); the estimate can lie up to half a bin outside the range when
 * the peak bin is at its edge.
 * Returns 0 and *ret_freq_hz; -EINVAL for NULL pointers, a non-finite sum
 * of x, or a range that is not 0 <= fmin_hz <= fmax_hz <= rate_hz / 2;
 * -ERANGE when the range holds no candidate bin; -ENODATA when there is
 * no peak in it (a constant signal, or a spectrum that only falls away
 * from a peak outside the range).
 */
int wb_spectrum_peak_hz(wb_spectrum *s, const double *x, double fmin_hz, double fmax_hz,
                        double *ret_freq_hz);
