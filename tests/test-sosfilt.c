/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * Causal and zero-phase execution: against an independent direct-form
 * evaluation, against the analytic steady-state response of sines, and
 * their invariants (blocks, constants, symmetry, channels, periodicity).
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <errno.h>
#include <math.h>
#include <stdbool.h>
#include <string.h>

#include "cheby2.h"
#include "sosfilt.h"
#include "testutil.h"

static wb_cheby2 *random_design(void)
{
	unsigned n = tu_int(1, 10);
	double as = tu_uniform(20, 80);
	double fc = 2000 * tu_loguniform(0.005, 0.45);
	wb_cheby2 *f = wb_cheby2_new(n, as, fc, 2000);
	assert_non_null(f);
	return f;
}

static double max_abs(const double *x, size_t n)
{
	double m = 0;
	for (size_t i = 0; i < n; i++)
		m = fmax(m, fabs(x[i]));
	return m;
}

static double max_diff(const double *a, const double *b, size_t n)
{
	double m = 0;
	for (size_t i = 0; i < n; i++)
		m = fmax(m, fabs(a[i] - b[i]));
	return m;
}

/* The transfer function multiplied out, run as one direct-form I filter in
 * long double: an independent evaluation of the same sections. */
static void direct_form(const wb_cheby2 *f, const double *x, double *y, size_t n)
{
	long double b[2 * WB_CHEBY2_MAX_SECTIONS + 1] = { 1 },
						   a[2 * WB_CHEBY2_MAX_SECTIONS + 1] = { 1 };
	unsigned len = 1;
	const double *sos = wb_cheby2_sos(f);

	for (unsigned s = 0; s < wb_cheby2_sections(f); s++) {
		long double nb[2 * WB_CHEBY2_MAX_SECTIONS + 1] = { 0 },
							    na[2 * WB_CHEBY2_MAX_SECTIONS + 1] = {
								    0
							    };
		for (unsigned i = 0; i < len; i++)
			for (unsigned k = 0; k < 3; k++) {
				nb[i + k] += b[i] * (long double)sos[6 * s + k];
				na[i + k] += a[i] * (long double)sos[6 * s + 3 + k];
			}
		len += 2;
		memcpy(b, nb, sizeof(b));
		memcpy(a, na, sizeof(a));
	}
	for (size_t i = 0; i < n; i++) {
		long double acc = 0;
		for (unsigned k = 0; k < len && k <= i; k++)
			acc += b[k] * (long double)x[i - k] -
			       (k ? a[k] * (long double)y[i - k] : 0);
		y[i] = (double)acc;
	}
}

/* Whether long double really is wider than double here (valgrind, for
 * one, computes it as double): the reference is only as good as that. */
static bool long_double_is_wide(void)
{
	volatile long double one = 1, tiny = 1e-17L;
	return one + tiny != one;
}

static void test_causal_direct_form(void **state)
{
	double tol = long_double_is_wide() ? 1e-9 : 1e-6;

	enum { N = 3000 };
	static double x[N], y[N], ref[N];

	for (int c = 0; c < 60; c++) {
		/* Low orders and edges: the multiplied-out form is itself only
		 * accurate where the poles are not clustered. */
		wb_cheby2 *f = wb_cheby2_new(tu_int(1, 6), tu_uniform(20, 80),
		                             2000 * tu_loguniform(0.02, 0.45), 2000);
		wb_sosfilt *s = wb_sosfilt_new(f);
		assert_non_null(s);
		for (size_t i = 0; i < N; i++)
			x[i] = tu_gauss();
		wb_sosfilt_run(s, x, y, N);
		direct_form(f, x, ref, N);
		assert_true(max_diff(y, ref, N) <= tol * max_abs(ref, N));
		wb_sosfilt_free(s);
		wb_cheby2_free(f);
	}
}

static void test_causal_blocks_and_steps(void **state)
{
	enum { N = 5000 };
	static double x[N], whole[N], parts[N];

	for (int c = 0; c < 40; c++) {
		wb_cheby2 *f = random_design();
		wb_sosfilt *s = wb_sosfilt_new(f);
		for (size_t i = 0; i < N; i++)
			x[i] = tu_gauss();
		wb_sosfilt_run(s, x, whole, N);

		/* Random blocks, in place, and single steps continue the state. */
		wb_sosfilt_reset(s);
		memcpy(parts, x, sizeof(x));
		for (size_t i = 0; i < N;) {
			size_t len = tu_int(0, 300);
			if (len > N - i)
				len = N - i;
			if (len == 1 || tu_int(0, 3) == 0) {
				parts[i] = wb_sosfilt_step(s, parts[i]);
				i++;
			} else {
				wb_sosfilt_run(s, parts + i, parts + i, len);
				i += len;
			}
		}
		assert_memory_equal(whole, parts, sizeof(whole));
		wb_sosfilt_free(s);
		wb_cheby2_free(f);
	}
}

static void test_causal_steady_state(void **state)
{
	for (int c = 0; c < 100; c++) {
		wb_cheby2 *f = random_design();
		wb_sosfilt *s = wb_sosfilt_new(f);
		double level = tu_uniform(-5, 5);
		wb_sosfilt_reset_steady(s, level);
		for (int i = 0; i < 200; i++)
			assert_true(fabs(wb_sosfilt_step(s, level) - level) <=
			            1e-9 * (1 + fabs(level)));
		wb_sosfilt_free(s);
		wb_cheby2_free(f);
	}
	assert_null(wb_sosfilt_new(NULL));
	assert_int_equal(errno, EINVAL);
	assert_null(wb_sosfilt_free(NULL));
}

/* Gain of a zero-phase pass at hz: |H|^2, no phase. */
static double zero_phase_gain(const wb_cheby2 *f, double hz)
{
	return pow(10, wb_cheby2_response_db(f, hz) / 10);
}

static void test_zero_phase_sines(void **state)
{
	enum { N = 8000 };
	static double x[N], y[N];

	for (int c = 0; c < 60; c++) {
		wb_cheby2 *f = wb_cheby2_new(tu_int(1, 10), tu_uniform(20, 80),
		                             2000 * tu_loguniform(0.01, 0.45), 2000);
		wb_filtfilt *z = wb_filtfilt_new(f, N);
		double hz = tu_uniform(0.2, 1) * wb_cheby2_stopband_hz(f);
		double ph = tu_uniform(0, 2 * M_PI);
		size_t settle = wb_cheby2_settle_samples(f, 1e-9);
		assert_non_null(z);
		for (size_t i = 0; i < N; i++)
			x[i] = sin(2 * M_PI * hz * i / 2000 + ph);
		assert_int_equal(wb_filtfilt_run(z, x, y, N), 0);
		if (2 * settle + 10 >= N) {
			wb_filtfilt_free(z);
			wb_cheby2_free(f);
			continue;
		}
		/* Away from the ends the output is the input times |H|^2, in phase. */
		double g = zero_phase_gain(f, hz), e = 0;
		for (size_t i = settle; i < N - settle; i++)
			e = fmax(e, fabs(y[i] - g * x[i]));
		if (e > 1e-6)
			fail_msg("order %u edge %g, sine %g Hz: error %g", wb_cheby2_order(f),
			         wb_cheby2_stopband_hz(f), hz, e);
		wb_filtfilt_free(z);
		wb_cheby2_free(f);
	}
}

static void test_zero_phase_invariants(void **state)
{
	enum { N = 3001 };
	static double x[N], y[N], y2[N];

	for (int c = 0; c < 60; c++) {
		wb_cheby2 *f = random_design();
		wb_filtfilt *z = wb_filtfilt_new(f, N);
		size_t n = tu_int(1, N);
		double level = tu_uniform(-3, 3);

		/* A constant comes out unchanged, whatever the length. */
		for (size_t i = 0; i < n; i++)
			x[i] = level;
		assert_int_equal(wb_filtfilt_run(z, x, y, n), 0);
		for (size_t i = 0; i < n; i++)
			assert_true(fabs(y[i] - level) <= 1e-8 * (1 + fabs(level)));

		/* In place gives the same. */
		memcpy(y2, x, n * sizeof(double));
		assert_int_equal(wb_filtfilt_run(z, y2, y2, n), 0);
		assert_memory_equal(y, y2, n * sizeof(double));
		wb_filtfilt_free(z);
		wb_cheby2_free(f);
	}
}

/*
 * A symmetric input gives a symmetric output. The zero-phase operator is
 * symmetric; what breaks it in a finite signal is the start-up transient
 * at each padded end, so the test signal is flat for longer than the
 * impulse response near its ends (no transient) and random, mirrored, in
 * the middle. The cyclic form has no ends: there any circularly symmetric
 * input must come out symmetric.
 */
static void test_zero_phase_symmetry(void **state)
{
	enum { N = 12000 };
	static double x[N], y[N];
	int tested = 0;

	for (int c = 0; c < 200 && tested < 40; c++) {
		wb_cheby2 *f = random_design();
		size_t settle = wb_cheby2_settle_samples(f, 1e-12);
		size_t mid = tu_int(1, 2000), n = 2 * settle + mid;
		double level = tu_uniform(-2, 2);
		if (n > N) {
			wb_cheby2_free(f);
			continue;
		}
		wb_filtfilt *z = wb_filtfilt_new(f, N);
		for (size_t i = 0; i < n; i++)
			x[i] = level;
		for (size_t i = settle; i < settle + (mid + 1) / 2; i++)
			x[i] = x[n - 1 - i] = level + tu_gauss();
		assert_int_equal(wb_filtfilt_run(z, x, y, n), 0);
		double m = max_abs(y, n);
		for (size_t i = 0; i < n / 2; i++)
			if (fabs(y[i] - y[n - 1 - i]) > 1e-9 * m)
				fail_msg("order %u, n %zu: y[%zu] = %.17g, y[%zu] = %.17g",
				         wb_cheby2_order(f), n, i, y[i], n - 1 - i, y[n - 1 - i]);

		/* Cyclic: x[i] = x[(n - i) % n] for a whole number of periods. */
		size_t period = tu_int(10, 300), cycles = tu_int(1, 30);
		size_t cn = period * cycles;
		if (cn <= N) {
			for (size_t i = 0; i <= period / 2; i++)
				x[i] = x[(period - i) % period] = tu_gauss();
			for (size_t i = period; i < cn; i++)
				x[i] = x[i % period];
			assert_int_equal(wb_filtfilt_run_cyclic(z, x, y, cn, period), 0);
			m = max_abs(y, cn);
			for (size_t i = 1; i < cn; i++)
				assert_true(fabs(y[i] - y[cn - i]) <= 1e-9 * m);
		}
		wb_filtfilt_free(z);
		wb_cheby2_free(f);
		tested++;
	}
	assert_true(tested >= 20);
}

static void test_zero_phase_edges(void **state)
{
	wb_cheby2 *f = wb_cheby2_new(4, 40, 160, 2000);
	wb_filtfilt *z = wb_filtfilt_new(f, 100);
	double x[101] = { 0 }, y[101];

	assert_non_null(z);
	assert_int_equal(wb_filtfilt_padlen(z), 15);
	x[0] = 1.5;
	assert_int_equal(wb_filtfilt_run(z, x, y, 1), 0);
	assert_true(fabs(y[0] - 1.5) < 1e-12);
	/* Fewer samples than the padding: shorter extension, finite output. */
	for (size_t n = 2; n <= 15; n++) {
		for (size_t i = 0; i < n; i++)
			x[i] = (double)(i % 3);
		assert_int_equal(wb_filtfilt_run(z, x, y, n), 0);
		for (size_t i = 0; i < n; i++)
			assert_true(isfinite(y[i]));
	}
	assert_int_equal(wb_filtfilt_run(z, x, y, 0), -EINVAL);
	assert_int_equal(wb_filtfilt_run(z, x, y, 101), -EINVAL);
	assert_int_equal(wb_filtfilt_run_cyclic(z, x, y, 100, 0), -EINVAL);
	assert_int_equal(wb_filtfilt_run_cyclic(z, x, y, 100, 30), -EINVAL);
	assert_int_equal(wb_filtfilt_run_cyclic(z, x, y, 0, 10), -EINVAL);
	assert_null(wb_filtfilt_new(f, 0));
	assert_int_equal(wb_filtfilt_set_threads(z, 0), -EINVAL);
	assert_int_equal(wb_filtfilt_set_threads(z, WB_FILTFILT_MAX_THREADS + 1), -EINVAL);
	assert_int_equal(wb_filtfilt_set_threads(z, 3), 0);
	assert_int_equal(wb_filtfilt_set_threads(z, 1), 0);
	assert_null(wb_filtfilt_free(NULL));
	wb_filtfilt_free(z);

	/* Odd orders have a first-order section: one tap fewer. */
	wb_cheby2_free(f);
	f = wb_cheby2_new(3, 40, 160, 2000);
	z = wb_filtfilt_new(f, 100);
	assert_int_equal(wb_filtfilt_padlen(z), 12);
	wb_filtfilt_free(z);
	wb_cheby2_free(f);
}

static void test_zero_phase_multi(void **state)
{
	enum { N = 2500, CH = 9 };
	static double x[CH][N], y[CH][N], one[N];
	const double *xp[CH];
	double *yp[CH];

	for (int c = 0; c < 20; c++) {
		wb_cheby2 *f = random_design();
		wb_filtfilt *z = wb_filtfilt_new(f, N);
		size_t nch = tu_int(1, CH), n = tu_int(1, N);
		/* Any number of threads gives the same, bit for bit. */
		assert_int_equal(wb_filtfilt_set_threads(z, tu_int(1, 4)), 0);
		for (size_t k = 0; k < nch; k++) {
			for (size_t i = 0; i < n; i++)
				x[k][i] = tu_gauss() + (double)k;
			xp[k] = x[k];
			yp[k] = y[k];
		}
		assert_int_equal(wb_filtfilt_run_multi(z, xp, yp, nch, n), 0);
		for (size_t k = 0; k < nch; k++) {
			assert_int_equal(wb_filtfilt_run(z, x[k], one, n), 0);
			assert_memory_equal(one, y[k], n * sizeof(double));
		}
		wb_filtfilt_free(z);
		wb_cheby2_free(f);
	}
}

/*
 * A cycle-locked signal of whole periods: the cyclic pass has no edges, so
 * every sample is the steady-state zero-phase response of each harmonic.
 */
static void test_cyclic_harmonics(void **state)
{
	enum { MAXN = 20000 };
	static double x[MAXN], y[MAXN];

	for (int c = 0; c < 80; c++) {
		size_t period = tu_int(20, 400), cycles = tu_int(1, 60);
		size_t n = period * cycles;
		if (n > MAXN)
			n = period * (cycles = MAXN / period);
		double rate = period * tu_uniform(5, 25); /* M = rate / f */
		wb_cheby2 *f = wb_cheby2_new(tu_int(1, 10), tu_uniform(20, 80),
		                             rate * tu_loguniform(0.01, 0.45), rate);
		wb_filtfilt *z = wb_filtfilt_new(f, n);
		double amp[6], ph[6], ref;
		assert_non_null(z);
		for (int h = 0; h < 6; h++) {
			amp[h] = tu_uniform(0, 1);
			ph[h] = tu_uniform(0, 2 * M_PI);
		}
		for (size_t i = 0; i < n; i++) {
			x[i] = amp[0];
			for (int h = 1; h < 6; h++)
				x[i] += amp[h] * cos(2 * M_PI * h * (double)i / period + ph[h]);
		}
		assert_int_equal(wb_filtfilt_run_cyclic(z, x, y, n, period), 0);
		double e = 0;
		for (size_t i = 0; i < n; i++) {
			ref = amp[0];
			for (int h = 1; h < 6; h++) {
				double hz = h * rate / period;
				if (hz < rate / 2)
					ref += zero_phase_gain(f, hz) * amp[h] *
					       cos(2 * M_PI * h * (double)i / period + ph[h]);
			}
			e = fmax(e, fabs(y[i] - ref));
		}
		if (e > 1e-8)
			fail_msg("period %zu cycles %zu order %u edge %g of rate: error %g", period,
			         cycles, wb_cheby2_order(f), wb_cheby2_stopband_hz(f) / rate, e);
		wb_filtfilt_free(z);
		wb_cheby2_free(f);
	}
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_causal_direct_form),
		cmocka_unit_test(test_causal_blocks_and_steps),
		cmocka_unit_test(test_causal_steady_state),
		cmocka_unit_test(test_zero_phase_sines),
		cmocka_unit_test(test_zero_phase_invariants),
		cmocka_unit_test(test_zero_phase_symmetry),
		cmocka_unit_test(test_zero_phase_edges),
		cmocka_unit_test(test_zero_phase_multi),
		cmocka_unit_test(test_cyclic_harmonics),
	};
	tu_seed();
	return cmocka_run_group_tests(tests, NULL, NULL);
}
