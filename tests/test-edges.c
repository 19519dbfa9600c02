/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * Rising-edge detection: exact recovery of crossings on linear ramps over
 * the working range (5-25 Hz cycles at 2000 Hz, fractional edge
 * positions), hysteresis against a noisy slow edge, the start index, the
 * capacity contract and the edge cases. Random cases come from a seeded
 * generator: WB_SEED=<n> replays a failure.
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
#include <string.h>

#include <cmocka.h>

#include "edges.h"
#include "testutil.h"

#define check(cond, ...) \
	do { \
		if (!(cond)) { \
			print_error("WB_SEED=%" PRIu64 ": %s:%d: ", tu_seed_value(), __FILE__, \
			            __LINE__); \
			print_error(__VA_ARGS__); \
			print_error("\n"); \
			fail(); \
		} \
	} while (0)

#define RATE_HZ 2000.0
#define MAX_N 40000
#define MAX_EDGES 512

/*
 * A trigger with known edges: cycles of 5-25 Hz with +-10 % jitter, edges
 * at fractional positions. Each cycle is low (lo_v) up to a quarter of the
 * way from the previous mid-cycle to the edge, then a linear ramp of
 * slope_v (volts per sample) through thr_v at the edge, clipped at hi_v,
 * high until mid-cycle, where it drops to lo_v at once. The step onto the
 * ramp stays below thr_v. Returns the number of edges; the signal has
 * *ret_n samples.
 */
static size_t make_trigger(double *x, size_t *ret_n, double *e, double thr_v, double slope_v,
                           double lo_v, double hi_v)
{
	double freq_hz = tu_uniform(5.0, 25.0), len = RATE_HZ / freq_hz;
	size_t n = (size_t)tu_uniform(2.0 * len + 10.0, (double)MAX_N);
	size_t ne = 0;

	/* Edges from 0.6 cycle in to 0.6 cycle before the end. */
	for (double p = tu_uniform(0.6, 1.2) * len; p < (double)n - 0.6 * len && ne < MAX_EDGES;
	     p += len * tu_uniform(0.9, 1.1))
		e[ne++] = p;
	for (size_t i = 0, k0 = 0; i < n; i++) {
		double v = lo_v;

		/* Regions follow each other: search from the last one. */
		for (size_t k = k0; k < ne; k++) {
			double before = k > 0 ? 0.5 * (e[k] - e[k - 1]) : e[0];
			double after = k + 1 < ne ? 0.5 * (e[k + 1] - e[k]) : 0.5 * len;
			double d = (double)i - e[k];

			if (d >= -before && d < after) {
				k0 = k;
				if (d >= -0.25 * before)
					v = fmin(fmax(thr_v + slope_v * d, lo_v), hi_v);
				break;
			}
		}
		x[i] = v;
	}
	*ret_n = n;
	return ne;
}

/* Each case: exact positions for several thresholds, slopes and
 * hysteresis values (a clean ramp is indifferent to hysteresis). */
static void test_ramps_exact(void **state)
{
	static double x[MAX_N], e[MAX_EDGES], pos[MAX_EDGES];

	tu_reseed();
	for (int c = 0; c < 60; c++) {
		double thr_v = tu_uniform(1.0, 4.0);
		/* Both samples around the crossing lie on the ramp. */
		double slope_v = tu_uniform(0.05, 0.95) * fmin(thr_v, 5.0 - thr_v);
		double hyst_v = c % 2 ? tu_uniform(0.0, thr_v - 0.1) : 0.0;
		size_t n, ne, got = 0;

		ne = make_trigger(x, &n, e, thr_v, slope_v, 0.0, 5.0);
		assert_int_equal(wb_edges_find(x, n, thr_v, hyst_v, 0.0, 0.0, pos, MAX_EDGES, &got),
		                 0);
		check(got == ne, "case %d: %zu edges, expected %zu", c, got, ne);
		for (size_t k = 0; k < ne; k++)
			check(fabs(pos[k] - e[k]) <= 1e-9,
			      "case %d edge %zu: %.15g, expected %.15g", c, k, pos[k], e[k]);
	}
}

/*
 * A slow edge with noise as large as +-A crosses the threshold several
 * times; hysteresis above 2 A (plus one step of the ramp) makes it one
 * edge, within A / slope + 1 sample of the noise-free crossing.
 */
static void test_hysteresis_noise(void **state)
{
	static double x[MAX_N], e[MAX_EDGES], pos[MAX_EDGES];

	tu_reseed();
	for (int c = 0; c < 40; c++) {
		double thr_v = 2.5, slope_v = tu_uniform(0.01, 0.05);
		/* A >= 1.5 slope: the alternating noise surely
                 * re-crosses right after the first crossing. */
		double a_v = tu_uniform(1.5 * slope_v, 0.2);
		size_t n, ne, got = 0;

		ne = make_trigger(x, &n, e, thr_v, slope_v, 0.0, 5.0);
		for (size_t i = 0; i < n; i++)
			/* Alternating in even cases: certain re-crossings. */
			x[i] += c % 2 ? tu_uniform(-a_v, a_v) : (i % 2 ? a_v : -a_v);

		assert_int_equal(wb_edges_find(x, n, thr_v, 0.0, 0.0, 0.0, NULL, 0, &got), 0);
		if (c % 2 == 0)
			check(got > ne, "case %d: noise gave no extra edges", c);

		assert_int_equal(wb_edges_find(x, n, thr_v, 2.0 * a_v + slope_v + 1e-9, 0.0, 0.0,
		                               pos, MAX_EDGES, &got),
		                 0);
		check(got == ne,
		      "case %d: %zu edges with hysteresis, "
		      "expected %zu",
		      c, got, ne);
		for (size_t k = 0; k < ne && k < got; k++)
			check(fabs(pos[k] - e[k]) <= a_v / slope_v + 1.0,
			      "case %d edge %zu: %.6g, expected %.6g", c, k, pos[k], e[k]);
	}
}

/* Edges from start_smp on are exactly the edges of the whole trace that
 * lie at or after it, with or without hysteresis. */
static void test_start(void **state)
{
	static double x[MAX_N], e[MAX_EDGES], all[MAX_EDGES], pos[MAX_EDGES];

	tu_reseed();
	for (int c = 0; c < 40; c++) {
		double hyst_v = c % 2 ? 0.3 : 0.0;
		size_t n, n_all = 0, got = 0, expect = 0, first = 0;
		double start;

		make_trigger(x, &n, e, 2.5, 0.7, 0.0, 5.0);
		for (size_t i = 0; i < n; i++)
			x[i] += tu_uniform(-0.1, 0.1);
		assert_int_equal(wb_edges_find(x, n, 2.5, hyst_v, 0.0, 0.0, all, MAX_EDGES, &n_all),
		                 0);
		assert_true(n_all > 0);
		/* Sometimes exactly on an edge: it counts (>=). */
		start = c % 4 == 1 ? all[(size_t)tu_uniform(0.0, (double)n_all)]
		                   : tu_uniform(-10.0, (double)n + 10.0);
		for (size_t k = 0; k < n_all; k++)
			if (all[k] >= start) {
				if (expect == 0)
					first = k;
				expect++;
			}
		assert_int_equal(wb_edges_find(x, n, 2.5, hyst_v, 0.0, start, pos, MAX_EDGES, &got),
		                 0);
		check(got == expect,
		      "case %d: start %.6g: %zu edges, "
		      "expected %zu",
		      c, start, got, expect);
		for (size_t k = 0; k < got && k < expect; k++)
			check(pos[k] == all[first + k], "case %d edge %zu", c, k);
	}

	/* -inf and +inf: everything and nothing. */
	{
		size_t n, n_all = 0, got = 1;

		make_trigger(x, &n, e, 2.5, 0.7, 0.0, 5.0);
		assert_int_equal(wb_edges_find(x, n, 2.5, 0.0, 0.0, 0.0, NULL, 0, &n_all), 0);
		assert_int_equal(wb_edges_find(x, n, 2.5, 0.0, 0.0, -HUGE_VAL, NULL, 0, &got), 0);
		assert_int_equal(got, n_all);
		assert_int_equal(wb_edges_find(x, n, 2.5, 0.0, 0.0, HUGE_VAL, NULL, 0, &got), 0);
		assert_int_equal(got, 0);
	}
}

/* More edges than room: the first cap are written, nothing past them,
 * and the count says how many there are. */
static void test_capacity(void **state)
{
	static double x[MAX_N], e[MAX_EDGES], all[MAX_EDGES];
	double pos[8];
	size_t n, ne, got = 0;

	tu_reseed();
	do
		ne = make_trigger(x, &n, e, 2.5, 1.0, 0.0, 5.0);
	while (ne <= 4);
	assert_int_equal(wb_edges_find(x, n, 2.5, 0.0, 0.0, 0.0, all, MAX_EDGES, &got), 0);
	assert_int_equal(got, ne);

	for (size_t i = 0; i < 8; i++)
		pos[i] = -1.0;
	assert_int_equal(wb_edges_find(x, n, 2.5, 0.0, 0.0, 0.0, pos, 3, &got), 0);
	assert_int_equal(got, ne);
	for (size_t i = 0; i < 3; i++)
		assert_true(pos[i] == all[i]);
	for (size_t i = 3; i < 8; i++)
		assert_true(pos[i] == -1.0);

	/* Counting only. */
	got = 0;
	assert_int_equal(wb_edges_find(x, n, 2.5, 0.0, 0.0, 0.0, NULL, 0, &got), 0);
	assert_int_equal(got, ne);

	/* n / 2 is always enough: a square wave at the Nyquist rate. */
	{
		double sq[101], out[50];

		for (size_t i = 0; i < 101; i++)
			sq[i] = i % 2 ? 5.0 : 0.0;
		assert_int_equal(wb_edges_find(sq, 101, 2.5, 0.0, 0.0, 0.0, out, 50, &got), 0);
		assert_int_equal(got, 50);
		for (size_t k = 0; k < 50; k++)
			assert_true(out[k] == (double)(2 * k) + 0.5);
	}
}

static void test_edge_cases(void **state)
{
	double pos[4] = { -1.0, -1.0, -1.0, -1.0 };
	size_t got;

	/* Empty, one sample, constants: no edge, no error. */
	got = 7;
	assert_int_equal(wb_edges_find(NULL, 0, 2.5, 0.0, 0.0, 0.0, NULL, 0, &got), 0);
	assert_int_equal(got, 0);
	{
		const double one[] = { 5.0 };

		got = 7;
		assert_int_equal(wb_edges_find(one, 1, 2.5, 0.0, 0.0, 0.0, pos, 4, &got), 0);
		assert_int_equal(got, 0);
	}
	{
		const double lo[] = { 0.0, 0.0, 0.1, 0.0 };
		const double hi[] = { 5.0, 5.0, 4.9, 5.0 };
		const double fall[] = { 5.0, 4.0, 1.0, 0.0 };

		assert_int_equal(wb_edges_find(lo, 4, 2.5, 0.0, 0.0, 0.0, pos, 4, &got), 0);
		assert_int_equal(got, 0);
		/* Starting high is not an edge. */
		assert_int_equal(wb_edges_find(hi, 4, 2.5, 0.0, 0.0, 0.0, pos, 4, &got), 0);
		assert_int_equal(got, 0);
		assert_int_equal(wb_edges_find(fall, 4, 2.5, 0.0, 0.0, 0.0, pos, 4, &got), 0);
		assert_int_equal(got, 0);
		assert_true(pos[0] == -1.0);
	}
	/* x[i] == thr counts, at i exactly; x[i-1] == thr does not. */
	{
		const double a[] = { 0.0, 2.5, 0.0, 2.5 };
		const double b[] = { 2.5, 0.0, 5.0 };

		assert_int_equal(wb_edges_find(a, 4, 2.5, 0.0, 0.0, 0.0, pos, 4, &got), 0);
		assert_int_equal(got, 2);
		assert_true(pos[0] == 1.0 && pos[1] == 3.0);
		/* b starts at thr: high; falls; rises through at 1.5. */
		assert_int_equal(wb_edges_find(b, 3, 2.5, 0.0, 0.0, 0.0, pos, 4, &got), 0);
		assert_int_equal(got, 1);
		assert_true(pos[0] == 1.5);
	}
	/* A dip that does not go below thr - hyst does not re-arm. */
	{
		const double d[] = { 0.0, 5.0, 2.4, 5.0, 0.0, 5.0 };

		assert_int_equal(wb_edges_find(d, 6, 2.5, 0.0, 0.0, 0.0, pos, 4, &got), 0);
		assert_int_equal(got, 3);
		assert_true(pos[0] == 0.5 && pos[2] == 4.5);
		assert_true(fabs(pos[1] - (2.0 + 0.1 / 2.6)) < 1e-15);
		assert_int_equal(wb_edges_find(d, 6, 2.5, 0.5, 0.0, 0.0, pos, 4, &got), 0);
		assert_int_equal(got, 2);
		assert_true(pos[0] == 0.5 && pos[1] == 4.5);
	}
}

/*
 * Narrow spikes of noise on the low trigger (1-6 samples above thr_v)
 * add edges; a minimum pulse width above their width and below the true
 * pulses' removes exactly them, and a pulse still high at the end counts.
 */
static void test_min_pulse(void **state)
{
	static double x[MAX_N], e[MAX_EDGES], pos[MAX_EDGES];

	tu_reseed();
	for (int c = 0; c < 60; c++) {
		double thr_v = 2.5, slope_v = tu_uniform(0.5, 2.5);
		size_t n, ne, got = 0, spikes = 0;

		ne = make_trigger(x, &n, e, thr_v, slope_v, 0.0, 5.0);
		for (size_t k = 1; k < ne; k++) {
			size_t w = 1 + tu_below(6);
			double lo = e[k - 1] + 0.5 * (e[k] - e[k - 1]) + 2;
			double hi = e[k] - 0.125 * (e[k] - e[k - 1]) - (double)w - 2;
			if (hi <= lo || tu_unit() < 0.3)
				continue;
			size_t at = (size_t)ceil(tu_uniform(lo, hi));
			for (size_t i = at; i < at + w; i++)
				x[i] = 5.0;
			spikes++;
		}
		assert_int_equal(wb_edges_find(x, n, thr_v, 0.0, 0.0, 0.0, pos, MAX_EDGES, &got),
		                 0);
		check(got == ne + spikes, "case %d: %zu edges without a minimum, expected %zu", c,
		      got, ne + spikes);
		/* Spikes are at most 6.5 samples wide, pulses at least 30. */
		double min_smp = tu_uniform(7.0, 25.0);
		assert_int_equal(wb_edges_find(x, n, thr_v, 0.0, min_smp, 0.0, pos, MAX_EDGES,
		                               &got),
		                 0);
		check(got == ne, "case %d: %zu edges with a minimum of %g samples, expected %zu", c,
		      got, min_smp, ne);
		for (size_t k = 0; k < ne && k < got; k++)
			check(fabs(pos[k] - e[k]) <= 1e-9,
			      "case %d edge %zu: %.15g, expected %.15g", c, k, pos[k], e[k]);
		/* Sample by sample: the same edges, each at most the minimum
		 * late (a sample of the fall's included). */
		struct wb_edge_detector det;
		size_t k = 0;
		wb_edge_detector_init(&det, thr_v, 0.0, min_smp);
		for (size_t i = 0; i < n; i++) {
			double p = wb_edge_detector_step(&det, x[i]);
			if (p < 0)
				continue;
			check(k < got && p == pos[k], "case %d: edge %zu streamed at %.15g", c, k,
			      p);
			check((double)i - p <= min_smp + 1, "case %d: edge %.15g came at %zu", c, p,
			      i);
			k++;
		}
		if (wb_edge_detector_end(&det) >= 0)
			k++;
		check(k == got, "case %d: %zu edges streamed, %zu found", c, k, got);
	}

	/* Exactly at the minimum counts; a sample less does not. */
	double d[] = { 0, 0, 5, 5, 5, 0, 0 }; /* edge at 1.5, falls at 5: 3.5 wide */
	size_t got = 0;
	assert_int_equal(wb_edges_find(d, 7, 2.5, 0.0, 3.5, 0.0, pos, 4, &got), 0);
	assert_int_equal(got, 1);
	assert_int_equal(wb_edges_find(d, 7, 2.5, 0.0, 3.6, 0.0, pos, 4, &got), 0);
	assert_int_equal(got, 0);
	/* Still high when the trace ends: counted, however short. */
	double end[] = { 0, 0, 0, 5 };
	assert_int_equal(wb_edges_find(end, 4, 2.5, 0.0, 100.0, 0.0, pos, 4, &got), 0);
	assert_int_equal(got, 1);
	assert_true(pos[0] == 2.5);
	/* The pulse width counts to the fall below thr_v - hyst_v. */
	double h[] = { 0, 5, 2, 2, 2, 0 }; /* edge 0.5; below 1.0 at 5 */
	assert_int_equal(wb_edges_find(h, 6, 2.5, 1.5, 4.5, 0.0, pos, 4, &got), 0);
	assert_int_equal(got, 1);
	assert_int_equal(wb_edges_find(h, 6, 2.5, 0.0, 4.5, 0.0, pos, 4, &got), 0);
	assert_int_equal(got, 0);
}

static void test_invalid(void **state)
{
	double x[] = { 0.0, 5.0, 0.0, 5.0 };
	double pos[2] = { -1.0, -1.0 };
	size_t got = 42;

	x[2] = (double)NAN;
	assert_int_equal(wb_edges_find(x, 4, 2.5, 0.0, 0.0, 0.0, pos, 2, &got), -EINVAL);
	x[2] = HUGE_VAL;
	assert_int_equal(wb_edges_find(x, 4, 2.5, 0.0, 0.0, 0.0, pos, 2, &got), -EINVAL);
	x[2] = 0.0;
	/* Nothing written on failure, even for the edge before the NaN. */
	assert_true(pos[0] == -1.0);
	assert_int_equal(got, 42);

	assert_int_equal(wb_edges_find(x, 4, (double)NAN, 0.0, 0.0, 0.0, pos, 2, &got), -EINVAL);
	assert_int_equal(wb_edges_find(x, 4, HUGE_VAL, 0.0, 0.0, 0.0, pos, 2, &got), -EINVAL);
	assert_int_equal(wb_edges_find(x, 4, 2.5, -0.1, 0.0, 0.0, pos, 2, &got), -EINVAL);
	assert_int_equal(wb_edges_find(x, 4, 2.5, (double)NAN, 0.0, 0.0, pos, 2, &got), -EINVAL);
	assert_int_equal(wb_edges_find(x, 4, 2.5, HUGE_VAL, 0.0, 0.0, pos, 2, &got), -EINVAL);
	assert_int_equal(wb_edges_find(x, 4, 2.5, 0.0, 0.0, (double)NAN, pos, 2, &got), -EINVAL);
	assert_int_equal(wb_edges_find(x, 4, 2.5, 0.0, (double)NAN, 0.0, pos, 2, &got), -EINVAL);
	assert_int_equal(wb_edges_find(x, 4, 2.5, 0.0, HUGE_VAL, 0.0, pos, 2, &got), -EINVAL);
	assert_int_equal(wb_edges_find(x, 4, 2.5, 0.0, -1.0, 0.0, pos, 2, &got), -EINVAL);
	assert_int_equal(wb_edges_find(NULL, 4, 2.5, 0.0, 0.0, 0.0, pos, 2, &got), -EINVAL);
	assert_int_equal(wb_edges_find(x, 4, 2.5, 0.0, 0.0, 0.0, NULL, 2, &got), -EINVAL);
	assert_int_equal(wb_edges_find(x, 4, 2.5, 0.0, 0.0, 0.0, pos, 2, NULL), -EINVAL);
	assert_int_equal(got, 42);
	assert_true(pos[0] == -1.0 && pos[1] == -1.0);

	/* The same trace, valid: two edges. */
	assert_int_equal(wb_edges_find(x, 4, 2.5, 0.0, 0.0, 0.0, pos, 2, &got), 0);
	assert_int_equal(got, 2);
	assert_true(pos[0] == 0.5 && pos[1] == 2.5);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_ramps_exact), cmocka_unit_test(test_hysteresis_noise),
		cmocka_unit_test(test_start),       cmocka_unit_test(test_capacity),
		cmocka_unit_test(test_edge_cases),  cmocka_unit_test(test_min_pulse),
		cmocka_unit_test(test_invalid),
	};
	tu_seed();
	return cmocka_run_group_tests(tests, NULL, NULL);
}
