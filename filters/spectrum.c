/* SPDX-License-Identifier: GPL-3.0-or-later */

#include <complex.h>
#include <errno.h>
#include <math.h>
#include <stdbool.h>
#include <stdlib.h>

#include <liquid/liquid.h>

#include "spectrum.h"

struct wb_spectrum {
	size_t n, bins;
	double rate_hz;
	double *window; /* n */
	double wsum;    /* sum of window */
	double *mag2;   /* bins: |X[k]|^2, unscaled */
	liquid_float_complex *in, *out;
	fftplan plan;
};

wb_spectrum *wb_spectrum_new(size_t n, double rate_hz)
{
	wb_spectrum *s = NULL;
	int e = -EINVAL;

	if (n < WB_SPECTRUM_MIN_N || n > WB_SPECTRUM_MAX_N || !isfinite(rate_hz) || rate_hz <= 0)
		goto fail;
	e = -ENOMEM;
	s = calloc(1, sizeof(*s));
	if (!s)
		goto fail;
	s->n = n;
	s->bins = n / 2 + 1;
	s->rate_hz = rate_hz;
	s->window = malloc(n * sizeof(*s->window));
	s->mag2 = malloc(s->bins * sizeof(*s->mag2));
	/* liquid's own allocator, which aligns as its transforms like */
	s->in = fft_malloc((unsigned)(n * sizeof(*s->in)));
	s->out = fft_malloc((unsigned)(n * sizeof(*s->out)));
	if (!s->window || !s->mag2 || !s->in || !s->out)
		goto fail;
	/* Periodic ("DFT-even") Hann: its transform is exactly three bins,
         * 1/2 and -1/4 either side, which the scaling and the frequency
         * interpolation both rest on. */
	for (size_t t = 0; t < n; t++) {
		s->window[t] = 0.5 - 0.5 * cos(2 * M_PI * (double)t / (double)n);
		s->wsum += s->window[t];
	}
	s->plan = fft_create_plan((unsigned)n, s->in, s->out, LIQUID_FFT_FORWARD, 0);
	if (!s->plan)
		goto fail;
	return s;

fail:
	wb_spectrum_free(s);
	errno = -e;
	return NULL;
}

wb_spectrum *wb_spectrum_free(wb_spectrum *s)
{
	if (s) {
		if (s->plan)
			fft_destroy_plan(s->plan);
		if (s->in)
			fft_free(s->in);
		if (s->out)
			fft_free(s->out);
		free(s->mag2);
		free(s->window);
		free(s);
	}
	return NULL;
}

size_t wb_spectrum_n(const wb_spectrum *s)
{
	return s->n;
}

double wb_spectrum_rate_hz(const wb_spectrum *s)
{
	return s->rate_hz;
}

size_t wb_spectrum_bins(const wb_spectrum *s)
{
	return s->bins;
}

double wb_spectrum_bin_hz(const wb_spectrum *s)
{
	return s->rate_hz / (double)s->n;
}

/* |X[k]|^2 of the centred, windowed block into s->mag2. */
static int transform(wb_spectrum *s, const double *x)
{
	double sum = 0, lo = x[0], hi = x[0], mean;

	for (size_t t = 0; t < s->n; t++) {
		sum += x[t];
		lo = fmin(lo, x[t]);
		hi = fmax(hi, x[t]);
	}
	if (!isfinite(sum))
		return -EINVAL;
	/* A constant must leave exactly nothing, which sum / n (rounded)
         * would not: the peak search then finds no peak instead of one in
         * rounding noise. */
	mean = lo == hi ? x[0] : sum / (double)s->n;
	/* centred in double, so an offset far above the signal costs no
         * precision in the float transform */
	for (size_t t = 0; t < s->n; t++)
		s->in[t] = (float)((x[t] - mean) * s->window[t]);
	fft_execute(s->plan);
	for (size_t k = 0; k < s->bins; k++) {
		double re = (double)crealf(s->out[k]), im = (double)cimagf(s->out[k]);

		s->mag2[k] = re * re + im * im;
	}
	return 0;
}

int wb_spectrum_power(wb_spectrum *s, const double *x, double *power, size_t power_len)
{
	double scale;
	int e;

	if (!s || !x || !power)
		return -EINVAL;
	if (power_len < s->bins)
		return -ENOBUFS;
	e = transform(s, x);
	if (e < 0)
		return e;
	scale = 1 / (s->wsum * s->wsum);
	for (size_t k = 0; k < s->bins; k++) {
		/* the bins that also stand for their mirror -k count twice */
		bool single = k == 0 || 2 * k == s->n;

		power[k] = (single ? 1 : 2) * scale * s->mag2[k];
	}
	return 0;
}

int wb_spectrum_peak_hz(wb_spectrum *s, const double *x, double fmin_hz, double fmax_hz,
                        double *ret_freq_hz)
{
	size_t kmin, kmax, best = 0;
	double lo, hi, a, alpha, delta;
	int e;

	if (!s || !x || !ret_freq_hz)
		return -EINVAL;
	if (!(fmin_hz >= 0 && fmin_hz <= fmax_hz && fmax_hz <= s->rate_hz / 2))
		return -EINVAL;
	/* bins in range, where a bound given as k * rate / n, rounded,
         * still counts as bin k */
	lo = ceil(fmin_hz * (double)s->n / s->rate_hz - 1e-9);
	hi = floor(fmax_hz * (double)s->n / s->rate_hz + 1e-9);
	kmin = lo < 1 ? 1 : (size_t)lo;
	kmax = hi > (double)(s->bins - 2) ? s->bins - 2 : (size_t)hi;
	if (hi < 1 || kmin > kmax)
		return -ERANGE;

	e = transform(s, x);
	if (e < 0)
		return e;
	for (size_t k = kmin; k <= kmax; k++) {
		double m = s->mag2[k];

		if (m > 0 && m >= s->mag2[k - 1] && m >= s->mag2[k + 1] &&
		    (best == 0 || m > s->mag2[best]))
			best = k;
	}
	if (best == 0)
		return -ENODATA;

	/* Hann's kernel gives |X[m+1]| / |X[m]| = (1 + d) / (2 - d) for a
         * tone d bins above bin m (0 <= d <= 1/2); solved for d. The larger
         * neighbour says on which side the tone lies. */
	a = sqrt(s->mag2[best]);
	if (s->mag2[best + 1] >= s->mag2[best - 1]) {
		alpha = sqrt(s->mag2[best + 1]) / a;
		delta = (2 * alpha - 1) / (alpha + 1);
	} else {
		alpha = sqrt(s->mag2[best - 1]) / a;
		delta = -(2 * alpha - 1) / (alpha + 1);
	}
	/* noise can push alpha below 1/2 (delta past the other side) */
	delta = fmax(-0.5, fmin(0.5, delta));
	*ret_freq_hz = ((double)best + delta) * s->rate_hz / (double)s->n;
	return 0;
}
