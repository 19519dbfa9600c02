/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * filters/spectrum against its specification: the power scaling (a sine
 * on a bin, and the exact Parseval form), the dominant-frequency estimate
 * for single tones, two tones and tones in noise, and the edges.
 *
 * Random frequencies, phases and noise come from a seeded generator;
 * WB_SEED=<n> repeats a run, and every failure names the seed.
 */

#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>

#include <cmocka.h>

#include "filters/spectrum.h"
#include "testutil.h"

#define CHECK(cond, ...) \
	do { \
		if (!(cond)) { \
			print_error("WB_SEED=%" PRIu64 ": ", tu_seed_value()); \
			fail_msg(__VA_ARGS__); \
		} \
	} while (0)

static double *xmalloc(size_t n)
{
	double *p = malloc(n * sizeof(*p));

	assert_non_null(p);
	return p;
}

static void add_sine(double *x, size_t n, double rate_hz, double amp, double freq_hz, double phase)
{
	for (size_t i = 0; i < n; i++)
		x[i] += amp * sin(2 * M_PI * freq_hz * (double)i / rate_hz + phase);
}

static void fill(double *x, size_t n, double c)
{
	for (size_t i = 0; i < n; i++)
		x[i] = c;
}

static void test_new(void **state)
{
	static const size_t bad_n[] = { 0, 1, 2, 3, WB_SPECTRUM_MAX_N + 1 };
	static const double bad_rate[] = { 0, -2000, (double)NAN, HUGE_VAL, -HUGE_VAL };
	wb_spectrum *s;

	(void)state;
	for (size_t i = 0; i < sizeof(bad_n) / sizeof(bad_n[0]); i++) {
		errno = 0;
		assert_null(wb_spectrum_new(bad_n[i], 2000));
		assert_int_equal(errno, EINVAL);
	}
	for (size_t i = 0; i < sizeof(bad_rate) / sizeof(bad_rate[0]); i++) {
		errno = 0;
		assert_null(wb_spectrum_new(1024, bad_rate[i]));
		assert_int_equal(errno, EINVAL);
	}

	s = wb_spectrum_new(8000, 2000);
	assert_non_null(s);
	assert_int_equal(wb_spectrum_n(s), 8000);
	assert_int_equal(wb_spectrum_bins(s), 4001);
	assert_true(wb_spectrum_rate_hz(s) == 2000);
	assert_true(wb_spectrum_bin_hz(s) == 0.25);
	s = wb_spectrum_free(s);
	assert_null(s);

	s = wb_spectrum_new(WB_SPECTRUM_MIN_N + 1, 100);
	assert_non_null(s);
	assert_int_equal(wb_spectrum_bins(s), 3);
	assert_true(wb_spectrum_bin_hz(s) == 20);
	wb_spectrum_free(s);
	assert_null(wb_spectrum_free(NULL));
}

struct size {
	size_t n;
	double rate_hz;
};

/* Even, odd, prime (liquid's Rader path), a power of two and the least. */
static const struct size sizes[] = {
	{ 8000, 2000 }, { 1000, 1000 }, { 999, 100 }, { 997, 500 },
	{ 1024, 2000 }, { 64, 64 },     { 5, 10 },
};

#define N_SIZES (sizeof(sizes) / sizeof(sizes[0]))

/*
 * A sine of amplitude A on bin m, over an offset of up to 1e6 A: A^2/2 on
 * m, A^2/8 on its neighbours, nothing elsewhere, DC included (the mean is
 * gone). 1e-5 is the single-precision FFT's accuracy with room; "nothing"
 * is 1e-10 A^2 (float rounding gives ~1e-14). Were the offset removed in
 * float, its rounding (6e-2 A a sample) would fill every bin with ~5e-7 A^2.
 */
static void test_on_bin(void **state)
{
	(void)state;
	for (size_t z = 0; z < N_SIZES; z++) {
		size_t n = sizes[z].n, bins;
		wb_spectrum *s = wb_spectrum_new(n, sizes[z].rate_hz);
		double *x = xmalloc(n), *p;

		assert_non_null(s);
		bins = wb_spectrum_bins(s);
		p = xmalloc(bins);
		if (bins < 5) { /* no bin with two neighbours clear of DC and Nyquist */
			wb_spectrum_free(s);
			free(x);
			free(p);
			continue;
		}
		for (int t = 0; t < 10; t++) {
			size_t m = tu_int(2, (unsigned)(bins - 3));
			double amp = tu_uniform(0.01, 100), a2 = amp * amp;

			fill(x, n, tu_uniform(-1e6, 1e6) * amp);
			add_sine(x, n, sizes[z].rate_hz, amp, (double)m * wb_spectrum_bin_hz(s),
			         tu_uniform(0, 2 * M_PI));
			assert_int_equal(wb_spectrum_power(s, x, p, bins), 0);
			for (size_t k = 0; k < bins; k++) {
				double want = k == m                     ? a2 / 2
				              : k + 1 == m || k == m + 1 ? a2 / 8
				                                         : 0;
				double tol = want > 0 ? 1e-5 * want : 1e-10 * a2;

				CHECK(fabs(p[k] - want) <= tol,
				      "n %zu, amplitude %g on bin %zu: bin %zu holds %.9g, "
				      "expected %.9g",
				      n, amp, m, k, p[k], want);
			}
		}
		wb_spectrum_free(s);
		free(x);
		free(p);
	}
}

/*
 * Parseval with the window, exactly: sum P = n sum ((x - mean) w)^2 /
 * (sum w)^2, for noise with tones and an offset, to float accuracy; and
 * for white noise, sum P close to 1.5 times its variance (Hann's noise
 * bandwidth): the estimate has a relative spread of sqrt(3.9 / n), 2.2 %
 * at n = 8000, so 12 % is over 5 sigma.
 */
static void test_parseval(void **state)
{
	(void)state;
	for (size_t z = 0; z < N_SIZES; z++) {
		size_t n = sizes[z].n, bins;
		double rate_hz = sizes[z].rate_hz;
		wb_spectrum *s = wb_spectrum_new(n, rate_hz);
		double *x = xmalloc(n), *p;

		assert_non_null(s);
		bins = wb_spectrum_bins(s);
		p = xmalloc(bins);
		for (int t = 0; t < 5; t++) {
			double mean = 0, sw = 0, swx2 = 0, sum = 0;

			for (size_t i = 0; i < n; i++)
				x[i] = 3 + tu_uniform(0.1, 2) * tu_gauss();
			add_sine(x, n, rate_hz, tu_uniform(0, 5), tu_uniform(0, rate_hz / 2),
			         tu_uniform(0, 2 * M_PI));
			add_sine(x, n, rate_hz, tu_uniform(0, 5), tu_uniform(0, rate_hz / 2),
			         tu_uniform(0, 2 * M_PI));
			for (size_t i = 0; i < n; i++)
				mean += x[i] / (double)n;
			for (size_t i = 0; i < n; i++) {
				double w = (1 - cos(2 * M_PI * (double)i / (double)n)) / 2;

				sw += w;
				swx2 += (x[i] - mean) * w * (x[i] - mean) * w;
			}
			assert_int_equal(wb_spectrum_power(s, x, p, bins), 0);
			for (size_t k = 0; k < bins; k++) {
				CHECK(p[k] >= 0, "n %zu: bin %zu negative", n, k);
				sum += p[k];
			}
			CHECK(fabs(sum / ((double)n * swx2 / (sw * sw)) - 1) < 1e-5,
			      "n %zu: sum of the spectrum %.9g, expected %.9g", n, sum,
			      (double)n * swx2 / (sw * sw));
		}
		wb_spectrum_free(s);
		free(x);
		free(p);
	}

	{
		size_t n = 8000, bins;
		wb_spectrum *s = wb_spectrum_new(n, 2000);
		double *x = xmalloc(n), *p, sigma = tu_uniform(0.1, 10), sum = 0;

		assert_non_null(s);
		bins = wb_spectrum_bins(s);
		p = xmalloc(bins);
		for (size_t i = 0; i < n; i++)
			x[i] = sigma * tu_gauss();
		assert_int_equal(wb_spectrum_power(s, x, p, bins), 0);
		for (size_t k = 0; k < bins; k++)
			sum += p[k];
		CHECK(fabs(sum / (1.5 * sigma * sigma) - 1) < 0.12,
		      "white noise of variance %g sums to %g, expected 1.5 times", sigma * sigma,
		      sum);
		wb_spectrum_free(s);
		free(x);
		free(p);
	}
}

struct band {
	size_t n;
	double rate_hz, lo_hz, hi_hz; /* tones drawn from [lo, hi) */
};

/*
 * The rig's case (5-25 Hz flapping, 4 s at 2000 Hz) and others: odd and
 * prime lengths, wide bands. Every band keeps its tones at least 20 bins
 * from DC and from Nyquist.
 */
static const struct band bands[] = {
	{ 8000, 2000, 5, 25 }, { 8000, 2000, 5, 950 }, { 1000, 1000, 20, 400 },
	{ 999, 100, 2, 40 },   { 997, 500, 10, 240 },  { 4096, 2048, 10, 1000 },
};

#define N_BANDS (sizeof(bands) / sizeof(bands[0]))

/*
 * One tone, no noise: off by less than 1e-4 of a bin. The interpolation is
 * exact for a lone tone under a Hann window, so what is left is the
 * tone's mirror image at -f: 2 d bins away for a tone d bins from DC, it
 * leaks 1 / (pi 2d ((2d)^2 - 1)) of the peak, < 5e-6 at d = 20, which
 * moves the estimate by about 3 times that. 1e-4 bins leaves a factor 7
 * for single-precision rounding and is 0.025 mHz in the rig's case.
 */
static void test_peak_tone(void **state)
{
	double worst = 0;

	(void)state;
	for (size_t b = 0; b < N_BANDS; b++) {
		size_t n = bands[b].n;
		double rate_hz = bands[b].rate_hz, *x = xmalloc(n);
		wb_spectrum *s = wb_spectrum_new(n, rate_hz);
		double df = wb_spectrum_bin_hz(s);

		assert_non_null(s);
		for (int t = 0; t < 100; t++) {
			double f_hz = tu_uniform(bands[b].lo_hz, bands[b].hi_hz);
			double got = (double)NAN, err;

			fill(x, n, tu_uniform(-100, 100));
			add_sine(x, n, rate_hz, tu_uniform(0.01, 100), f_hz,
			         tu_uniform(0, 2 * M_PI));
			assert_int_equal(wb_spectrum_peak_hz(s, x, bands[b].lo_hz / 2, rate_hz / 2,
			                                     &got),
			                 0);
			err = fabs(got - f_hz) / df;
			CHECK(err < 1e-4,
			      "n %zu at %g Hz: %.9g Hz estimated %.9g Hz, "
			      "%.3g bins off",
			      n, rate_hz, f_hz, got, err);
			worst = fmax(worst, err);
		}
		wb_spectrum_free(s);
		free(x);
	}
	print_message("single tones: worst error %.2e bins\n", worst);
}

/* Exactly on a bin and exactly half way between two. */
static void test_peak_grid(void **state)
{
	size_t n = 8000;
	wb_spectrum *s = wb_spectrum_new(n, 2000);
	double *x = xmalloc(n), got = (double)NAN;

	(void)state;
	assert_non_null(s);
	for (int half = 0; half < 2; half++) {
		for (double f_hz = 5; f_hz <= 25; f_hz += 0.25) {
			double want = f_hz + half * 0.125;

			fill(x, n, 0);
			add_sine(x, n, 2000, 1, want, tu_uniform(0, 2 * M_PI));
			assert_int_equal(wb_spectrum_peak_hz(s, x, 1, 100, &got), 0);
			CHECK(fabs(got - want) < 1e-4 * 0.25, "%.9g Hz estimated %.9g Hz", want,
			      got);
		}
	}
	wb_spectrum_free(s);
	free(x);
}

/*
 * Two tones at least 10 bins apart: the stronger wins, to 0.01 bins (the
 * weaker one leaks at most 0.7 / (pi 10 99) = 2.3e-4 of the peak into it);
 * a range that holds only the weaker finds the weaker.
 */
static void test_peak_two_tones(void **state)
{
	size_t n = 8000;
	double rate_hz = 2000, *x = xmalloc(n);
	wb_spectrum *s = wb_spectrum_new(n, rate_hz);
	double df = wb_spectrum_bin_hz(s);

	(void)state;
	assert_non_null(s);
	for (int t = 0; t < 100; t++) {
		double f1 = tu_uniform(5, 25), f2, a2 = tu_uniform(0.2, 0.7), got = (double)NAN;

		do
			f2 = tu_uniform(5, 25);
		while (fabs(f2 - f1) < 10 * df);
		fill(x, n, 0);
		add_sine(x, n, rate_hz, 1, f1, tu_uniform(0, 2 * M_PI));
		add_sine(x, n, rate_hz, a2, f2, tu_uniform(0, 2 * M_PI));

		assert_int_equal(wb_spectrum_peak_hz(s, x, 1, 100, &got), 0);
		CHECK(fabs(got - f1) < 0.01 * df, "%g Hz (1) and %g Hz (%g): estimated %.9g Hz", f1,
		      f2, a2, got);

		got = (double)NAN;
		assert_int_equal(wb_spectrum_peak_hz(s, x, f2 - 3 * df, f2 + 3 * df, &got), 0);
		CHECK(fabs(got - f2) < 0.01 * df,
		      "%g Hz (1) and %g Hz (%g), range about the second: estimated "
		      "%.9g Hz",
		      f1, f2, a2, got);
	}
	wb_spectrum_free(s);
	free(x);
}

/*
 * A tone of amplitude 1 in white noise of sigma 0.1 and 0.5 (SNR 17 and
 * 3 dB), 4 s at 2000 Hz. The Cramer-Rao bound on the standard deviation,
 * in bins, is sqrt(12 / (4 pi^2 snr n)) with snr = 1 / (2 sigma^2):
 * 8.7e-4 and 4.4e-3 bins. The three-bin estimate is not efficient; the
 * RMS error over 200 tones must stay within 3 times the bound (measured
 * up to 2.0 over 60 seeds), and no single error beyond 6 times the RMS
 * bound (the errors are near normal: 6 sigma does not happen).
 */
static void test_peak_noise(void **state)
{
	static const double sigmas[] = { 0.1, 0.5 };
	size_t n = 8000;
	double rate_hz = 2000, *x = xmalloc(n);
	wb_spectrum *s = wb_spectrum_new(n, rate_hz);
	double df = wb_spectrum_bin_hz(s);

	(void)state;
	assert_non_null(s);
	for (size_t si = 0; si < 2; si++) {
		double sigma = sigmas[si], snr = 1 / (2 * sigma * sigma);
		double crb = sqrt(12 / (4 * M_PI * M_PI * snr * (double)n));
		double sum2 = 0, worst = 0;
		int trials = 200;

		for (int t = 0; t < trials; t++) {
			double f_hz = tu_uniform(5, 25), got = (double)NAN, err;

			for (size_t i = 0; i < n; i++)
				x[i] = sigma * tu_gauss();
			add_sine(x, n, rate_hz, 1, f_hz, tu_uniform(0, 2 * M_PI));
			assert_int_equal(wb_spectrum_peak_hz(s, x, 2, 30, &got), 0);
			err = (got - f_hz) / df;
			CHECK(fabs(err) < 6 * 3 * crb,
			      "sigma %g: %.9g Hz estimated "
			      "%.9g Hz, %.3g bins off (bound %.3g)",
			      sigma, f_hz, got, err, crb);
			sum2 += err * err;
			worst = fmax(worst, fabs(err));
		}
		CHECK(sqrt(sum2 / trials) < 3 * crb,
		      "sigma %g: RMS error %.3g bins, Cramer-Rao %.3g", sigma, sqrt(sum2 / trials),
		      crb);
		print_message("sigma %g: RMS error %.2e bins (%.2f x Cramer-Rao), "
		              "worst %.2e\n",
		              sigma, sqrt(sum2 / trials), sqrt(sum2 / trials) / crb, worst);
	}
	wb_spectrum_free(s);
	free(x);
}

static void test_peak_errors(void **state)
{
	size_t n = 8000;
	double rate_hz = 2000, *x = xmalloc(n), got = 42, p[4];
	wb_spectrum *s = wb_spectrum_new(n, rate_hz);

	(void)state;
	assert_non_null(s);
	fill(x, n, 0);
	add_sine(x, n, rate_hz, 1, 10.1, 0.3);

	/* bad ranges */
	assert_int_equal(wb_spectrum_peak_hz(s, x, 20, 10, &got), -EINVAL);
	assert_int_equal(wb_spectrum_peak_hz(s, x, -1, 10, &got), -EINVAL);
	assert_int_equal(wb_spectrum_peak_hz(s, x, 1, 1000.5, &got), -EINVAL);
	assert_int_equal(wb_spectrum_peak_hz(s, x, (double)NAN, 10, &got), -EINVAL);
	assert_int_equal(wb_spectrum_peak_hz(s, x, 1, (double)NAN, &got), -EINVAL);
	assert_int_equal(wb_spectrum_peak_hz(s, x, 1, HUGE_VAL, &got), -EINVAL);
	assert_int_equal(wb_spectrum_peak_hz(NULL, x, 1, 10, &got), -EINVAL);
	assert_int_equal(wb_spectrum_peak_hz(s, NULL, 1, 10, &got), -EINVAL);
	assert_int_equal(wb_spectrum_peak_hz(s, x, 1, 10, NULL), -EINVAL);

	/* ranges that hold no candidate: between two bins, DC only,
         * Nyquist only */
	assert_int_equal(wb_spectrum_peak_hz(s, x, 10.01, 10.24, &got), -ERANGE);
	assert_int_equal(wb_spectrum_peak_hz(s, x, 0, 0.2, &got), -ERANGE);
	assert_int_equal(wb_spectrum_peak_hz(s, x, 999.9, 1000, &got), -ERANGE);

	/* the peak (10.1 Hz, on bin 40 at 10 Hz) lies below the range, in
         * which the spectrum only falls away */
	assert_int_equal(wb_spectrum_peak_hz(s, x, 10.05, 11, &got), -ENODATA);

	/* constant signals have no peak, whatever their value */
	fill(x, n, 0);
	assert_int_equal(wb_spectrum_peak_hz(s, x, 1, 100, &got), -ENODATA);
	fill(x, n, 0.1);
	assert_int_equal(wb_spectrum_peak_hz(s, x, 1, 100, &got), -ENODATA);
	fill(x, n, -1234.5678);
	assert_int_equal(wb_spectrum_peak_hz(s, x, 1, 100, &got), -ENODATA);

	/* input that cannot be summed */
	x[17] = (double)NAN;
	assert_int_equal(wb_spectrum_peak_hz(s, x, 1, 100, &got), -EINVAL);
	x[17] = HUGE_VAL;
	assert_int_equal(wb_spectrum_peak_hz(s, x, 1, 100, &got), -EINVAL);
	assert_true(got == 42);

	/* a range of one bin given with rounding error (0.3 * 2.5 is a
         * little above bin 3's 0.75 Hz) still holds that bin */
	fill(x, n, 0);
	add_sine(x, n, rate_hz, 1, 0.75, 0.7);
	assert_true((0.1 + 0.2) * 2.5 > 0.75);
	assert_int_equal(wb_spectrum_peak_hz(s, x, (0.1 + 0.2) * 2.5, (0.1 + 0.2) * 2.5, &got), 0);
	assert_true(fabs(got - 0.75) < 1e-4 * 0.25);

	/* the power spectrum's own edges; p untouched */
	p[0] = 42;
	assert_int_equal(wb_spectrum_power(s, x, p, 4), -ENOBUFS);
	assert_int_equal(wb_spectrum_power(NULL, x, p, 4), -EINVAL);
	assert_int_equal(wb_spectrum_power(s, NULL, p, 4), -EINVAL);
	assert_int_equal(wb_spectrum_power(s, x, NULL, 4), -EINVAL);
	assert_true(p[0] == 42);
	wb_spectrum_free(s);
	free(x);
}

/* A constant has a spectrum of zeros, and the smallest block works. */
static void test_power_edges(void **state)
{
	double x[5] = { 7, 7, 7, 7, 7 }, p[3] = { 1, 1, 1 };
	double y[4] = { 1, -1, 1, -1 };
	wb_spectrum *s = wb_spectrum_new(5, 10), *s4 = wb_spectrum_new(4, 4);

	(void)state;
	assert_non_null(s);
	assert_non_null(s4);
	assert_int_equal(wb_spectrum_power(s, x, p, 3), 0);
	for (int k = 0; k < 3; k++)
		assert_true(p[k] == 0);

	/* NaN input is refused, and p kept */
	x[2] = (double)NAN;
	p[0] = 42;
	assert_int_equal(wb_spectrum_power(s, x, p, 3), -EINVAL);
	assert_true(p[0] == 42);

	/* n = 4, the Nyquist alternation, by hand: w = 0, .5, 1, .5 and
         * sum w = 2; x w = 0, -.5, 1, -.5 has X[0] = 0, X[1] = -1, X[2] = 2,
         * so P = 0, 2 * 1 / 4, 4 / 4 (Nyquist not doubled) */
	assert_int_equal(wb_spectrum_power(s4, y, p, 3), 0);
	assert_true(fabs(p[0]) < 1e-12);
	assert_true(fabs(p[1] - 0.5) < 1e-6);
	assert_true(fabs(p[2] - 1) < 1e-6);
	wb_spectrum_free(s);
	wb_spectrum_free(s4);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test_setup(test_new, tu_reseed_setup),
		cmocka_unit_test_setup(test_on_bin, tu_reseed_setup),
		cmocka_unit_test_setup(test_parseval, tu_reseed_setup),
		cmocka_unit_test_setup(test_power_edges, tu_reseed_setup),
		cmocka_unit_test_setup(test_peak_tone, tu_reseed_setup),
		cmocka_unit_test_setup(test_peak_grid, tu_reseed_setup),
		cmocka_unit_test_setup(test_peak_two_tones, tu_reseed_setup),
		cmocka_unit_test_setup(test_peak_noise, tu_reseed_setup),
		cmocka_unit_test_setup(test_peak_errors, tu_reseed_setup),
	};

	tu_seed();
	return cmocka_run_group_tests(tests, NULL, NULL);
}
