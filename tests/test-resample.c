/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * filters/resample against its specification: sines through many rate
 * pairs compared with the analytic sine at the output times (amplitude,
 * time alignment, images), rejection of tones above the output Nyquist
 * frequency, the stream against the whole trace, and the edges.
 *
 * Random frequencies, phases and block sizes come from a seeded generator;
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
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "filters/resample.h"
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
	double *p = malloc((n ? n : 1) * sizeof(*p));

	assert_non_null(p);
	return p;
}

static void make_sine(double *x, size_t n, double rate_hz, double amp, double freq_hz, double phase)
{
	for (size_t i = 0; i < n; i++)
		x[i] = amp * sin(2 * M_PI * freq_hz * (double)i / rate_hz + phase);
}

/* The whole-trace conversion, with the length checked. */
static double *convert(double in_hz, double out_hz, enum wb_resample_quality q, const double *x,
                       size_t n, size_t *ret_len)
{
	size_t len = SIZE_MAX, got = SIZE_MAX;
	double *y;

	assert_int_equal(wb_resample_len(in_hz, out_hz, n, &len), 0);
	y = xmalloc(len);
	assert_int_equal(wb_resample_trace(in_hz, out_hz, q, x, n, y, len, &got), 0);
	CHECK(got == len, "%g -> %g Hz, n %zu: %zu samples, expected %zu", in_hz, out_hz, n, got,
	      len);
	*ret_len = len;
	return y;
}

/* Output samples at each end where the ringing of the cut-off trace ends
 * may exceed the bounds: 200 samples at the lower rate (measured below
 * 3e-4 of the amplitude from about 100 on). */
static size_t margin(double in_hz, double out_hz)
{
	return (size_t)ceil(200.0 * out_hz / fmin(in_hz, out_hz));
}

struct fit {
	double amp;     /* fitted amplitude */
	double shift_s; /* time shift, in seconds */
	double resid;   /* largest |y - analytic sine| */
};

/*
 * Least-squares fit of y[k] = a sin(th_k) + b cos(th_k), th_k the phase of
 * the analytic sine at output time k / out_hz, over [lo, hi). a sin + b cos
 * = R sin(th + psi): R is the amplitude and psi / omega the time by which
 * the output leads the truth.
 */
static struct fit fit_sine(const double *y, size_t lo, size_t hi, double out_hz, double amp,
                           double freq_hz, double phase)
{
	double ss = 0, cc = 0, sc = 0, ys = 0, yc = 0, det, a, b;
	struct fit f = { 0 };

	for (size_t k = lo; k < hi; k++) {
		double th = 2 * M_PI * freq_hz * (double)k / out_hz + phase;
		double s = sin(th), c = cos(th);

		ss += s * s, cc += c * c, sc += s * c;
		ys += y[k] * s, yc += y[k] * c;
		f.resid = fmax(f.resid, fabs(y[k] - amp * s));
	}
	det = ss * cc - sc * sc;
	a = (ys * cc - yc * sc) / det;
	b = (yc * ss - ys * sc) / det;
	f.amp = hypot(a, b);
	f.shift_s = atan2(b, a) / (2 * M_PI * freq_hz);
	return f;
}

struct pair {
	double in_hz, out_hz;
};

/* The rig's cases (CSV at 5 kHz, oversampled acquisitions, audio-rate
 * recordings), upsampling, ratio 1, near 1, an irrational ratio and both
 * ends of the allowed ratio. */
static const struct pair pairs[] = {
	{ 5000, 2000 },
	{ 1000, 2000 },
	{ 44100, 2000 },
	{ 2000, 2000 },
	{ 48000, 44100 },
	{ 16000, 2000 },
	{ 3000, 2000 },
	{ 2000, 1999.9 },
	{ 2000, 2000 * M_PI / 3 },
	{ 2000 * M_SQRT2, 2000 },
	{ 2000, 10000 },
	{ 1000, 1 },
	{ 1, 1000 },
};

#define N_PAIRS (sizeof(pairs) / sizeof(pairs[0]))

/*
 * Sines at random frequencies up to 0.8 of the lower Nyquist frequency
 * (inside soxr's 0.913 pass band, clear of its roll-off): amplitude within
 * 1e-3 relative (measured up to 3.6e-4, the roll-off at 0.8), and no
 * sample off the analytic sine by more than 1e-3 of the amplitude away
 * from the ends (which also bounds images). The fitted time shift, in
 * samples at the lower rate, must stay below shift_tol: a lost or doubled
 * filter delay, or an origin off by any fraction of a sample that could
 * matter, fails. What shift remains is the quality's precision seen as a
 * phase error, largest at low frequencies: measured up to 6e-9 samples for
 * VHQ and 1.3e-6 for HQ over 40 seeds.
 */
static void check_passband(enum wb_resample_quality q, unsigned tones, double shift_tol)
{
	double worst_amp = 0, worst_shift = 0, worst_resid = 0;

	for (size_t p = 0; p < N_PAIRS; p++) {
		double in_hz = pairs[p].in_hz, out_hz = pairs[p].out_hz;
		double nyq_hz = fmin(in_hz, out_hz) / 2;
		size_t m = margin(in_hz, out_hz);
		/* at least 2000 output samples between the margins */
		size_t n = (size_t)ceil((double)(2 * m + 2000) * in_hz / out_hz);
		double *x = xmalloc(n);

		for (unsigned t = 0; t < tones; t++) {
			double f_hz = tu_uniform(0.02, 0.8) * nyq_hz;
			double amp = tu_uniform(0.1, 10), ph = tu_uniform(0, 2 * M_PI);
			struct fit fit;
			double shift;
			size_t len;
			double *y;

			make_sine(x, n, in_hz, amp, f_hz, ph);
			y = convert(in_hz, out_hz, q, x, n, &len);
			assert_true(len > 2 * m + 1000);
			fit = fit_sine(y, m, len - m, out_hz, amp, f_hz, ph);
			CHECK(fabs(fit.amp / amp - 1) < 1e-3,
			      "%g -> %g Hz, %g Hz: amplitude %.9g, expected %.9g", in_hz, out_hz,
			      f_hz, fit.amp, amp);
			shift = fit.shift_s * fmin(in_hz, out_hz);
			CHECK(fabs(shift) < shift_tol, "%g -> %g Hz, %g Hz: shifted by %g samples",
			      in_hz, out_hz, f_hz, shift);
			CHECK(fit.resid < 1e-3 * amp,
			      "%g -> %g Hz, %g Hz: off the sine by %g (amplitude %g)", in_hz,
			      out_hz, f_hz, fit.resid, amp);
			worst_amp = fmax(worst_amp, fabs(fit.amp / amp - 1));
			worst_shift = fmax(worst_shift, fabs(shift));
			worst_resid = fmax(worst_resid, fit.resid / amp);
			free(y);
		}
		free(x);
	}
	print_message("quality %d: worst amplitude error %.2e, shift %.2e samples, "
	              "residual %.2e\n",
	              (int)q, worst_amp, worst_shift, worst_resid);
}

static void test_passband_vhq(void **state)
{
	(void)state;
	check_passband(WB_RESAMPLE_DEFAULT, 12, 1e-7);
}

static void test_passband_hq(void **state)
{
	(void)state;
	check_passband(WB_RESAMPLE_HQ, 4, 1e-5);
}

/*
 * No drift: over a two-minute trace at an irrational ratio and one close
 * to 1, the last stretch must still be aligned to 1e-7 of a sample. (soxr's
 * ordinary clock, without SOXR_HI_PREC_CLOCK, drifts by ~1e-6 of a sample
 * over this length; with it the shift measured is ~1e-11.)
 */
static void test_long_drift(void **state)
{
	static const struct pair slow[] = {
		{ 2000 * M_SQRT2, 2000 },
		{ 2000, 1999.9 },
		{ 2000, 2000 * M_PI / 3 },
	};

	(void)state;
	for (size_t p = 0; p < sizeof(slow) / sizeof(slow[0]); p++) {
		double in_hz = slow[p].in_hz, out_hz = slow[p].out_hz;
		size_t n = (size_t)(120 * in_hz), m = margin(in_hz, out_hz), len;
		double f_hz = tu_uniform(5, 50), amp = tu_uniform(0.5, 2);
		double ph = tu_uniform(0, 2 * M_PI), shift, *x = xmalloc(n), *y;
		struct fit fit;

		make_sine(x, n, in_hz, amp, f_hz, ph);
		y = convert(in_hz, out_hz, WB_RESAMPLE_DEFAULT, x, n, &len);
		fit = fit_sine(y, len - m - 4000, len - m, out_hz, amp, f_hz, ph);
		shift = fit.shift_s * fmin(in_hz, out_hz);
		CHECK(fabs(shift) < 1e-7,
		      "%g -> %g Hz, %g Hz: shifted by %g samples "
		      "after 2 min",
		      in_hz, out_hz, f_hz, shift);
		free(x);
		free(y);
	}
}

/*
 * HQ computes in double too: soxr would use single precision for it, and
 * its output would then be floats. Most samples of noise resampled in
 * double are not.
 */
static void test_double_precision(void **state)
{
	size_t n = 4000, len, floats = 0;
	double *x = xmalloc(n), *y;

	(void)state;
	for (size_t i = 0; i < n; i++)
		x[i] = tu_uniform(-1, 1);
	y = convert(5000, 2000, WB_RESAMPLE_HQ, x, n, &len);
	for (size_t k = 0; k < len; k++)
		floats += (double)(float)y[k] == y[k];
	CHECK(floats < len / 100, "%zu of %zu samples are floats", floats, len);
	free(x);
	free(y);
}

/* A ratio of 1 passes the trace through unchanged. */
static void test_ratio_one(void **state)
{
	size_t n = 5000, len;
	double *x = xmalloc(n), *y;

	(void)state;
	for (size_t i = 0; i < n; i++)
		x[i] = tu_uniform(-1, 1);
	y = convert(2000, 2000, WB_RESAMPLE_DEFAULT, x, n, &len);
	assert_int_equal(len, n);
	for (size_t i = 0; i < n; i++)
		CHECK(y[i] == x[i], "sample %zu: %.17g, was %.17g", i, y[i], x[i]);
	free(x);
	free(y);
}

/*
 * Unit DC gain: a constant stays that constant away from the ends, to the
 * quality's precision (2^-28 for VHQ, 2^-20 for HQ; measured up to 0.8 of
 * that), with a factor 4 of margin. VHQ's bound fails if the quality did
 * not reach soxr.
 */
static void test_dc(void **state)
{
	static const struct {
		enum wb_resample_quality q;
		double tol;
	} qs[] = {
		{ WB_RESAMPLE_DEFAULT, 0x1p-26 },
		{ WB_RESAMPLE_HQ, 0x1p-18 },
	};

	(void)state;
	for (size_t p = 0; p < N_PAIRS; p++) {
		double in_hz = pairs[p].in_hz, out_hz = pairs[p].out_hz;
		size_t m = margin(in_hz, out_hz);
		size_t n = (size_t)ceil((double)(2 * m + 500) * in_hz / out_hz);
		double c = tu_uniform(-5, 5), *x = xmalloc(n);

		for (size_t i = 0; i < n; i++)
			x[i] = c;
		for (size_t qi = 0; qi < 2; qi++) {
			size_t len;
			double *y = convert(in_hz, out_hz, qs[qi].q, x, n, &len);

			for (size_t k = m; k < len - m; k++)
				CHECK(fabs(y[k] - c) < qs[qi].tol * fabs(c),
				      "%g -> %g Hz, quality %d: DC %.12g became "
				      "%.12g at %zu",
				      in_hz, out_hz, (int)qs[qi].q, c, y[k], k);
			free(y);
		}
		free(x);
	}
}

/*
 * Tones between the output Nyquist frequency and the input's must not
 * alias: what comes out, away from the ends (which carry the transient of
 * the cut-off tone), stays below 1e-4 of their amplitude. Just above the
 * Nyquist frequency, where the stop band is at its shallowest, each
 * quality must reach its own rejection: 1e-8 (160 dB) for VHQ, 2e-6
 * (114 dB) for HQ, a little short of their 169 and 120 dB. Further out
 * both reach the arithmetic's floor (~1e-12).
 */
static void test_alias(void **state)
{
	static const struct pair down[] = {
		{ 5000, 2000 }, { 44100, 2000 },          { 48000, 44100 }, { 16000, 2000 },
		{ 3000, 2000 }, { 2000 * M_SQRT2, 2000 }, { 1000, 1 },
	};
	static const struct {
		enum wb_resample_quality q;
		double near_tol;
	} qs[] = {
		{ WB_RESAMPLE_VHQ, 1e-8 },
		{ WB_RESAMPLE_HQ, 2e-6 },
	};
	double worst_near[2] = { 0, 0 };

	(void)state;
	for (size_t p = 0; p < sizeof(down) / sizeof(down[0]); p++) {
		double in_hz = down[p].in_hz, out_hz = down[p].out_hz;
		size_t m = margin(in_hz, out_hz);
		size_t n = (size_t)ceil((double)(2 * m + 2000) * in_hz / out_hz);
		double *x = xmalloc(n);

		for (unsigned t = 0; t < 8; t++) {
			bool near = t % 2 == 0;
			double f_hz = near ? tu_uniform(1.01, 1.1) * out_hz / 2
			                   : tu_uniform(out_hz / 2 * 1.01, in_hz / 2 * 0.98);
			double amp = tu_uniform(0.1, 10), ph = tu_uniform(0, 2 * M_PI);

			make_sine(x, n, in_hz, amp, f_hz, ph);
			for (size_t qi = 0; qi < 2; qi++) {
				double worst = 0;
				size_t len;
				double *y = convert(in_hz, out_hz, qs[qi].q, x, n, &len);

				for (size_t k = m; k < len - m; k++)
					worst = fmax(worst, fabs(y[k]) / amp);
				CHECK(worst < (near ? qs[qi].near_tol : 1e-4),
				      "%g -> %g Hz, quality %d: %g Hz aliased at %g", in_hz, out_hz,
				      (int)qs[qi].q, f_hz, worst);
				if (near)
					worst_near[qi] = fmax(worst_near[qi], worst);
				free(y);
			}
		}
		free(x);
	}
	print_message("worst rejection just above Nyquist: VHQ %.2e, HQ %.2e\n", worst_near[0],
	              worst_near[1]);
}

/*
 * The stream, fed blocks of random sizes (0 included) and drained with
 * random room, must give the whole trace: same length, same samples to
 * 1e-12 of the amplitude. Small room exercises soxr's backlog.
 */
static void check_stream(double in_hz, double out_hz, enum wb_resample_quality q, bool small_room)
{
	size_t n = tu_int(1, 30000), len, max_block = tu_int(1, 4000);
	double *x = xmalloc(n), *ref, *y, *got;
	wb_resample *r = wb_resample_new(in_hz, out_hz, q, max_block);
	size_t done = 0, i = 0, room, k;

	assert_non_null(r);
	for (size_t j = 0; j < n; j++)
		x[j] = sin(0.01 * (double)j) + tu_uniform(-1, 1);
	ref = convert(in_hz, out_hz, q, x, n, &len);
	y = xmalloc(len + 1);
	/* room for the largest small_room too */
	got = xmalloc(wb_resample_max_out(r) + 8);

	while (i < n) {
		size_t b = tu_int(0, (unsigned)(max_block < n - i ? max_block : n - i));

		room = small_room ? tu_int(0, 7) : wb_resample_max_out(r);
		assert_int_equal(wb_resample_process(r, x + i, b, got, room, &k), 0);
		CHECK(k <= room, "wrote %zu samples into room for %zu", k, room);
		CHECK(done + k <= len, "%zu samples, more than %zu", done + k, len);
		memcpy(y + done, got, k * sizeof(*y));
		done += k;
		i += b;
	}
	do {
		room = small_room ? tu_int(1, 7) : wb_resample_max_out(r);
		assert_int_equal(wb_resample_flush(r, got, room, &k), 0);
		CHECK(k <= room, "flush wrote %zu samples into room for %zu", k, room);
		CHECK(done + k <= len, "%zu samples, more than %zu", done + k, len);
		memcpy(y + done, got, k * sizeof(*y));
		done += k;
	} while (k);

	CHECK(done == len,
	      "%g -> %g Hz, n %zu, blocks <= %zu: stream gave %zu, "
	      "trace %zu",
	      in_hz, out_hz, n, max_block, done, len);
	for (size_t j = 0; j < len; j++)
		CHECK(fabs(y[j] - ref[j]) < 1e-12,
		      "%g -> %g Hz, n %zu, blocks <= %zu: sample %zu %.17g, "
		      "trace %.17g",
		      in_hz, out_hz, n, max_block, j, y[j], ref[j]);
	r = wb_resample_free(r);
	assert_null(r);
	free(x);
	free(ref);
	free(y);
	free(got);
}

static void test_stream(void **state)
{
	(void)state;
	for (size_t p = 0; p < N_PAIRS; p++) {
		/* keep the 1000:1 pairs to sizes where they give output */
		if (pairs[p].in_hz / pairs[p].out_hz > 100 ||
		    pairs[p].out_hz / pairs[p].in_hz > 100)
			continue;
		for (int t = 0; t < 3; t++)
			check_stream(pairs[p].in_hz, pairs[p].out_hz,
			             t == 2 ? WB_RESAMPLE_HQ : WB_RESAMPLE_VHQ, t == 1);
	}
}

/* After a reset the stream starts again from nothing. */
static void test_reset(void **state)
{
	size_t n = 3000, len, done = 0, k;
	double *x = xmalloc(n), *ref, *y, junk[8];
	wb_resample *r = wb_resample_new(5000, 2000, WB_RESAMPLE_DEFAULT, n);

	(void)state;
	assert_non_null(r);
	for (size_t i = 0; i < n; i++)
		x[i] = tu_uniform(-1, 1);
	ref = convert(5000, 2000, WB_RESAMPLE_DEFAULT, x, n, &len);
	y = xmalloc(wb_resample_max_out(r) + len);

	/* half a trace, partly flushed, then thrown away */
	assert_int_equal(wb_resample_process(r, x, n / 2, y, len, &k), 0);
	assert_int_equal(wb_resample_flush(r, junk, 8, &k), 0);
	assert_int_equal(wb_resample_process(r, x, 1, y, len, &k), -EINVAL);
	assert_int_equal(wb_resample_reset(r), 0);

	assert_int_equal(wb_resample_process(r, x, n, y, wb_resample_max_out(r) + len, &k), 0);
	done = k;
	do {
		assert_int_equal(wb_resample_flush(r, y + done, len + 1 - done, &k), 0);
		done += k;
	} while (k);
	assert_int_equal(done, len);
	for (size_t j = 0; j < len; j++)
		CHECK(fabs(y[j] - ref[j]) < 1e-12, "sample %zu: %.17g, trace %.17g", j, y[j],
		      ref[j]);
	wb_resample_free(r);
	free(x);
	free(ref);
	free(y);
}

static void test_len(void **state)
{
	size_t len = 12345;

	(void)state;
	assert_int_equal(wb_resample_len(5000, 2000, 20000, &len), 0);
	assert_int_equal(len, 8000);
	assert_int_equal(wb_resample_len(1000, 2000, 1, &len), 0);
	assert_int_equal(len, 2);
	assert_int_equal(wb_resample_len(5000, 2000, 1, &len), 0);
	assert_int_equal(len, 0); /* round(0.4) */
	assert_int_equal(wb_resample_len(2000, 1000, 1, &len), 0);
	assert_int_equal(len, 1); /* round(0.5) */
	assert_int_equal(wb_resample_len(3000, 2000, 4, &len), 0);
	assert_int_equal(len, 3); /* round(2.67) */
	assert_int_equal(wb_resample_len(44100, 2000, 441001, &len), 0);
	assert_int_equal(len, 20000);
	assert_int_equal(wb_resample_len(2000, 2000, 0, &len), 0);
	assert_int_equal(len, 0);
	len = 7;
	assert_int_equal(wb_resample_len(1, 1000, SIZE_MAX, &len), -EOVERFLOW);
	assert_int_equal(len, 7);
	assert_int_equal(wb_resample_len(2000, 1000, 1, NULL), -EINVAL);
}

static void test_invalid(void **state)
{
	static const double bad[][2] = {
		{ 0, 2000 },        { 2000, 0 },           { -5000, 2000 },
		{ 5000, -2000 },    { (double)NAN, 2000 }, { 2000, (double)NAN },
		{ HUGE_VAL, 2000 }, { 2000, HUGE_VAL },    { 2000, 1.999 },
		{ 1.999, 2000 },    { 1e-300, 1e300 },
	};
	double x[4] = { 1, 2, 3, 4 }, y[64];
	size_t len = 99, got = 99;
	wb_resample *r;

	(void)state;
	for (size_t i = 0; i < sizeof(bad) / sizeof(bad[0]); i++) {
		errno = 0;
		assert_null(wb_resample_new(bad[i][0], bad[i][1], WB_RESAMPLE_DEFAULT, 16));
		assert_int_equal(errno, EINVAL);
		assert_int_equal(wb_resample_len(bad[i][0], bad[i][1], 4, &len), -EINVAL);
		assert_int_equal(wb_resample_trace(bad[i][0], bad[i][1], WB_RESAMPLE_DEFAULT, x, 4,
		                                   y, 64, &got),
		                 -EINVAL);
	}
	assert_int_equal(len, 99);
	assert_int_equal(got, 99);

	/* the largest ratio either way is allowed */
	r = wb_resample_new(2000, 2, WB_RESAMPLE_DEFAULT, 16);
	assert_non_null(r);
	r = wb_resample_free(r);
	r = wb_resample_new(2, 2000, WB_RESAMPLE_DEFAULT, 16);
	assert_non_null(r);
	r = wb_resample_free(r);

	errno = 0;
	assert_null(wb_resample_new(5000, 2000, (enum wb_resample_quality)99, 16));
	assert_int_equal(errno, EINVAL);
	assert_int_equal(wb_resample_trace(5000, 2000, (enum wb_resample_quality) - 1, x, 4, y, 64,
	                                   &got),
	                 -EINVAL);
	errno = 0;
	assert_null(wb_resample_new(5000, 2000, WB_RESAMPLE_DEFAULT, 0));
	assert_int_equal(errno, EINVAL);
	errno = 0;
	assert_null(wb_resample_new(5000, 2000, WB_RESAMPLE_DEFAULT, WB_RESAMPLE_MAX_BLOCK + 1));
	assert_int_equal(errno, EINVAL);

	/* too little room for the trace: nothing reported */
	assert_int_equal(wb_resample_trace(1000, 2000, WB_RESAMPLE_DEFAULT, x, 4, y, 7, &got),
	                 -ENOBUFS);
	assert_int_equal(got, 99);
	assert_int_equal(wb_resample_trace(1000, 2000, WB_RESAMPLE_DEFAULT, NULL, 4, y, 64, &got),
	                 -EINVAL);
	assert_int_equal(wb_resample_trace(1000, 2000, WB_RESAMPLE_DEFAULT, x, 4, NULL, 64, &got),
	                 -EINVAL);
	assert_int_equal(wb_resample_trace(1000, 2000, WB_RESAMPLE_DEFAULT, x, 4, y, 64, NULL),
	                 -EINVAL);

	r = wb_resample_new(1000, 2000, WB_RESAMPLE_DEFAULT, 4);
	assert_non_null(r);
	assert_int_equal(wb_resample_max_out(r), 10);
	assert_int_equal(wb_resample_process(r, x, 5, y, 64, &got), -EINVAL);
	assert_int_equal(wb_resample_process(r, NULL, 4, y, 64, &got), -EINVAL);
	assert_int_equal(wb_resample_process(r, x, 4, NULL, 64, &got), -EINVAL);
	assert_int_equal(wb_resample_process(r, x, 4, y, 64, NULL), -EINVAL);
	assert_int_equal(wb_resample_process(NULL, x, 4, y, 64, &got), -EINVAL);
	assert_int_equal(wb_resample_flush(r, NULL, 64, &got), -EINVAL);
	assert_int_equal(wb_resample_flush(r, y, 64, NULL), -EINVAL);
	assert_int_equal(wb_resample_flush(NULL, y, 64, &got), -EINVAL);
	assert_int_equal(wb_resample_reset(NULL), -EINVAL);
	assert_int_equal(got, 99);
	wb_resample_free(r);
	assert_null(wb_resample_free(NULL));
}

/* Empty and one-sample traces, and a stream that never saw input. */
static void test_tiny(void **state)
{
	double x[1] = { 0.75 }, y[4] = { 9, 9, 9, 9 }, *end;
	size_t got = 99;
	wb_resample *r;

	(void)state;
	assert_int_equal(wb_resample_trace(5000, 2000, WB_RESAMPLE_DEFAULT, NULL, 0, y, 0, &got),
	                 0);
	assert_int_equal(got, 0);

	/* one sample at ratio 1 stays itself */
	assert_int_equal(wb_resample_trace(2000, 2000, WB_RESAMPLE_DEFAULT, x, 1, y, 4, &got), 0);
	assert_int_equal(got, 1);
	assert_true(y[0] == 0.75);

	/* round(0.4) = 0 samples: y untouched */
	y[0] = 9;
	assert_int_equal(wb_resample_trace(5000, 2000, WB_RESAMPLE_DEFAULT, x, 1, y, 4, &got), 0);
	assert_int_equal(got, 0);
	assert_true(y[0] == 9);

	/* upsampled by 2: two finite samples, the first near the input */
	assert_int_equal(wb_resample_trace(1000, 2000, WB_RESAMPLE_DEFAULT, x, 1, y, 4, &got), 0);
	assert_int_equal(got, 2);
	assert_true(isfinite(y[0]) && isfinite(y[1]));
	assert_true(fabs(y[0] - 0.75) < 0.25);
	assert_true(y[2] == 9);

	r = wb_resample_new(5000, 2000, WB_RESAMPLE_DEFAULT, 1);
	assert_non_null(r);
	assert_int_equal(wb_resample_process(r, NULL, 0, y, 4, &got), 0);
	assert_int_equal(got, 0);
	assert_int_equal(wb_resample_flush(r, y, 4, &got), 0);
	assert_int_equal(got, 0);
	wb_resample_free(r);

	/* no room, y just past the end of its buffer: nothing may touch it
         * (soxr reads its output buffer even for 0 samples; valgrind
         * watches) */
	r = wb_resample_new(2000, 2000, WB_RESAMPLE_DEFAULT, 1);
	assert_non_null(r);
	end = xmalloc(1);
	assert_int_equal(wb_resample_process(r, x, 1, end + 1, 0, &got), 0);
	assert_int_equal(got, 0);
	assert_int_equal(wb_resample_flush(r, end + 1, 0, &got), 0);
	assert_int_equal(got, 0);
	assert_int_equal(wb_resample_flush(r, end, 1, &got), 0);
	assert_int_equal(got, 1);
	assert_true(end[0] == 0.75);
	free(end);
	wb_resample_free(r);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test_setup(test_len, tu_reseed_setup),
		cmocka_unit_test_setup(test_invalid, tu_reseed_setup),
		cmocka_unit_test_setup(test_tiny, tu_reseed_setup),
		cmocka_unit_test_setup(test_ratio_one, tu_reseed_setup),
		cmocka_unit_test_setup(test_dc, tu_reseed_setup),
		cmocka_unit_test_setup(test_passband_vhq, tu_reseed_setup),
		cmocka_unit_test_setup(test_passband_hq, tu_reseed_setup),
		cmocka_unit_test_setup(test_long_drift, tu_reseed_setup),
		cmocka_unit_test_setup(test_double_precision, tu_reseed_setup),
		cmocka_unit_test_setup(test_alias, tu_reseed_setup),
		cmocka_unit_test_setup(test_stream, tu_reseed_setup),
		cmocka_unit_test_setup(test_reset, tu_reseed_setup),
	};

	tu_seed();
	return cmocka_run_group_tests(tests, NULL, NULL);
}
