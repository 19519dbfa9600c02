/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * Phase-normalisation and ensemble averaging: exactness on linear signals,
 * recovery of a known function of phase within the linear-interpolation
 * error bound over the working range (5-25 Hz at 2000 Hz, jittered cycle
 * lengths, fractional edges), shared edges over several channels, the
 * ensemble's invariants, and the edge cases. Random cases come from a
 * seeded generator: WB_SEED=<n> replays a failure.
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

#include "cycles.h"
#include "edges.h"
#include "stats.h"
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
#define MAX_CYCLES 16
#define MAX_N 8000 /* > 16 cycles of 5 Hz at 2000 Hz, +10 % */
#define MAX_M 400
#define MAX_OUT (MAX_CYCLES * MAX_M)

/* Edges of n_cycles cycles of nominal length len samples, each +-jitter
 * (relative), from a fractional start; returns the samples needed. */
static size_t make_edges(double *e, size_t n_cycles, double len, double jitter)
{
	e[0] = tu_uniform(0.0, 5.0);
	for (size_t j = 1; j <= n_cycles; j++)
		e[j] = e[j - 1] + len * tu_uniform(1.0 - jitter, 1.0 + jitter);
	return (size_t)ceil(e[n_cycles]) + 1 + tu_int(0, 5);
}

/* Phase (cycles since e[0]) at sample position t, linear within each
 * cycle, extended by the first and last cycles outside. */
static double phase_at(const double *e, size_t n_edges, double t)
{
	size_t j = 0;

	while (j + 2 < n_edges && t >= e[j + 1])
		j++;
	return (double)j + (t - e[j]) / (e[j + 1] - e[j]);
}

/* Linear signals come out exact (to rounding): linear interpolation of a
 * line is the line. */
static void test_linear_exact(void **state)
{
	static double x[MAX_N], y[MAX_OUT], e[MAX_CYCLES + 1];

	tu_reseed();
	for (int c = 0; c < 50; c++) {
		size_t nc = tu_int(1, MAX_CYCLES), m = tu_int(2, MAX_M);
		double len = RATE_HZ / tu_uniform(5.0, 25.0);
		size_t n = make_edges(e, nc, len, 0.1);
		double a = tu_uniform(-10.0, 10.0), b = tu_uniform(-1e-2, 1e-2);
		double tol = 1e-12 * (fabs(a) + fabs(b) * (double)n);

		/* Sometimes the last edge on the last sample. */
		if (c % 5 == 0)
			n = (size_t)ceil(e[nc]) + 1, e[nc] = (double)(n - 1);
		for (size_t i = 0; i < n; i++)
			x[i] = a + b * (double)i;
		assert_int_equal(wb_cycles_normalise(x, n, e, nc + 1, m, y), 0);
		for (size_t j = 0; j < nc; j++)
			for (size_t k = 0; k < m; k++) {
				double p = e[j] + (e[j + 1] - e[j]) * (double)k / (double)m;

				check(fabs(y[j * m + k] - (a + b * p)) <= tol,
				      "case %d cycle %zu point %zu", c, j, k);
			}
	}
}

/*
 * A signal that is a known function of phase, sin(2 pi phase), sampled
 * with jittered cycle lengths, comes back as sin(2 pi k / M) within the
 * error of linear interpolation: curvature (2 pi / L)^2 / 8 inside a cycle,
 * plus a quarter of the jump in slope where the two samples straddle an
 * edge (the phase changes speed there).
 */
static void test_sine_phase(void **state)
{
	static double x[MAX_N], y[MAX_OUT], e[MAX_CYCLES + 1];

	tu_reseed();
	for (int c = 0; c < 60; c++) {
		double freq_hz = tu_uniform(5.0, 25.0), len = RATE_HZ / freq_hz;
		size_t m = (size_t)lround(len), nc = tu_int(2, MAX_CYCLES);
		double jitter = c % 4 == 0 ? 0.0 : tu_uniform(0.0, 0.1);
		double amp = tu_uniform(0.1, 2.0), off = tu_uniform(-1.0, 1.0);
		size_t n = make_edges(e, nc, len, jitter);

		for (size_t i = 0; i < n; i++)
			x[i] = off + amp * sin(2.0 * M_PI * phase_at(e, nc + 1, (double)i));
		assert_int_equal(wb_cycles_normalise(x, n, e, nc + 1, m, y), 0);

		for (size_t j = 0; j < nc; j++) {
			/* Neighbouring cycles: the samples used may lie
                         * in them (the first and last extend outside). */
			size_t jl = j > 0 ? j - 1 : 0, jh = j + 1 < nc ? j + 1 : j;
			double lmin = HUGE_VAL, kink = 0.0, bound;

			for (size_t q = jl; q <= jh; q++)
				lmin = fmin(lmin, e[q + 1] - e[q]);
			for (size_t q = jl; q < jh; q++)
				kink = fmax(kink, fabs(1.0 / (e[q + 1] - e[q]) -
				                       1.0 / (e[q + 2] - e[q + 1])));
			bound = amp * (2.0 * M_PI / lmin) * (2.0 * M_PI / lmin) / 8.0 +
			        amp * 2.0 * M_PI * kink / 4.0;
			for (size_t k = 0; k < m; k++) {
				double want = off + amp * sin(2.0 * M_PI * (double)k / (double)m);
				double err = fabs(y[j * m + k] - want);

				check(err <= 1.01 * bound + 1e-12,
				      "case %d cycle %zu point %zu: error %.3g "
				      "> bound %.3g",
				      c, j, k, err, bound);
			}
		}
	}
}

/* Second order: with equal cycles, five times the samples per cycle give
 * some 25 times less error. */
static void test_sine_converges(void **state)
{
	static double x[MAX_N], y[MAX_OUT], e[5];
	double err[2];
	const double lens[2] = { 80.0, 400.0 };

	for (int c = 0; c < 2; c++) {
		size_t m = (size_t)lens[c], n;

		for (size_t j = 0; j < 5; j++)
			e[j] = 0.37 + lens[c] * (double)j;
		n = (size_t)ceil(e[4]) + 2;
		for (size_t i = 0; i < n; i++)
			x[i] = sin(2.0 * M_PI * ((double)i - e[0]) / lens[c]);
		assert_int_equal(wb_cycles_normalise(x, n, e, 5, m, y), 0);
		err[c] = 0.0;
		for (size_t k = 0; k < 4 * m; k++)
			err[c] = fmax(err[c], fabs(y[k] - sin(2.0 * M_PI * (double)k / (double)m)));
		assert_true(err[c] <= pow(2.0 * M_PI / lens[c], 2) / 8.0);
	}
	assert_true(err[1] < err[0] / 20.0 && err[1] > err[0] / 30.0);
}

/* Channels sharing a trigger: identical to one call per channel. */
static void test_multi(void **state)
{
	static double x[3][MAX_N], y[3][MAX_OUT], y1[MAX_OUT], e[MAX_CYCLES + 1];
	const double *xs[3] = { x[0], x[1], x[2] };
	double *ys[3] = { y[0], y[1], y[2] };

	tu_reseed();
	for (int c = 0; c < 20; c++) {
		size_t nc = tu_int(1, MAX_CYCLES), m = tu_int(2, MAX_M);
		size_t n = make_edges(e, nc, RATE_HZ / tu_uniform(5.0, 25.0), 0.1);

		for (size_t ch = 0; ch < 3; ch++)
			for (size_t i = 0; i < n; i++)
				x[ch][i] = tu_uniform(-5.0, 5.0);
		assert_int_equal(wb_cycles_normalise_multi(xs, 3, n, e, nc + 1, m, ys), 0);
		for (size_t ch = 0; ch < 3; ch++) {
			assert_int_equal(wb_cycles_normalise(x[ch], n, e, nc + 1, m, y1), 0);
			check(memcmp(y1, y[ch], nc * m * sizeof(double)) == 0,
			      "case %d channel %zu differs", c, ch);
		}
	}
	/* No channel: nothing to do. */
	e[0] = 1.0, e[1] = 5.0;
	assert_int_equal(wb_cycles_normalise_multi(NULL, 0, 10, e, 2, 4, NULL), 0);
	/* A NULL channel. */
	xs[1] = NULL;
	assert_int_equal(wb_cycles_normalise_multi(xs, 3, 10, e, 2, 4, ys), -EINVAL);
}

static void test_normalise_cases(void **state)
{
	double x[12], y[16], e[4];

	for (size_t i = 0; i < 12; i++)
		x[i] = (double)(i * i);
	for (size_t i = 0; i < 16; i++)
		y[i] = -1.0;

	/* No edge or one edge: no whole cycle, nothing written. */
	assert_int_equal(wb_cycles_normalise(x, 12, e, 0, 4, y), 0);
	assert_int_equal(wb_cycles_normalise(NULL, 0, NULL, 0, 4, NULL), 0);
	e[0] = 3.5;
	assert_int_equal(wb_cycles_normalise(x, 12, e, 1, 4, y), 0);
	assert_true(y[0] == -1.0);

	/* Integer edges, M = the cycle length: the samples themselves. */
	e[0] = 2.0, e[1] = 6.0, e[2] = 10.0;
	assert_int_equal(wb_cycles_normalise(x, 12, e, 3, 4, y), 0);
	for (size_t k = 0; k < 8; k++)
		assert_true(y[k] == x[2 + k]);
	assert_true(y[8] == -1.0);

	/* M = 2: the edge and the middle. */
	e[0] = 1.5, e[1] = 4.5, e[2] = 11.0;
	assert_int_equal(wb_cycles_normalise(x, 12, e, 3, 2, y), 0);
	assert_true(y[0] == 0.5 * (x[1] + x[2]));                        /* 1.5 */
	assert_true(y[1] == x[3]);                                       /* 3.0 */
	assert_true(y[2] == 0.5 * (x[4] + x[5]));                        /* 4.5 */
	assert_true(fabs(y[3] - (x[7] + 0.75 * (x[8] - x[7]))) < 1e-12); /* 7.75 */

	/* Invalid: M < 2, edges not increasing, NaN, outside the signal. */
	for (size_t i = 0; i < 16; i++)
		y[i] = -1.0;
	e[0] = 1.0, e[1] = 4.0, e[2] = 8.0;
	assert_int_equal(wb_cycles_normalise(x, 12, e, 3, 1, y), -EINVAL);
	assert_int_equal(wb_cycles_normalise(x, 12, e, 3, 0, y), -EINVAL);
	e[1] = 1.0;
	assert_int_equal(wb_cycles_normalise(x, 12, e, 3, 4, y), -EINVAL);
	e[1] = 0.5;
	assert_int_equal(wb_cycles_normalise(x, 12, e, 3, 4, y), -EINVAL);
	e[1] = (double)NAN;
	assert_int_equal(wb_cycles_normalise(x, 12, e, 3, 4, y), -EINVAL);
	e[1] = 4.0, e[0] = -0.1;
	assert_int_equal(wb_cycles_normalise(x, 12, e, 3, 4, y), -EINVAL);
	e[0] = 1.0, e[2] = 11.01;
	assert_int_equal(wb_cycles_normalise(x, 12, e, 3, 4, y), -EINVAL);
	e[2] = (double)NAN;
	assert_int_equal(wb_cycles_normalise(x, 12, e, 3, 4, y), -EINVAL);
	e[2] = 8.0;
	assert_int_equal(wb_cycles_normalise(NULL, 12, e, 3, 4, y), -EINVAL);
	assert_int_equal(wb_cycles_normalise(x, 12, NULL, 3, 4, y), -EINVAL);
	assert_int_equal(wb_cycles_normalise(x, 12, e, 3, 4, NULL), -EINVAL);
	assert_int_equal(wb_cycles_normalise(x, 12, e, 3, SIZE_MAX / 2 + 1, y), -EOVERFLOW);
	for (size_t i = 0; i < 16; i++)
		assert_true(y[i] == -1.0);

	/* The last edge on the last sample is inside. */
	e[2] = 11.0;
	assert_int_equal(wb_cycles_normalise(x, 12, e, 3, 4, y), 0);

	/* A NaN sample spreads to the points that use it only (at an
         * integer position, the sample after it is used with weight 0). */
	x[5] = (double)NAN;
	e[0] = 0.0, e[1] = 4.0, e[2] = 8.0;
	assert_int_equal(wb_cycles_normalise(x, 12, e, 3, 4, y), 0);
	for (size_t k = 0; k < 8; k++)
		assert_true(!isnan(y[k]) == (k != 4 && k != 5));
}

/* R repetitions of nc_r >= nc cycles each, values of a known form. */
#define MAX_REPS 12

static void test_ensemble(void **state)
{
	static double reps[MAX_REPS][MAX_OUT + 2 * MAX_M], ens[MAX_OUT];
	static double base[MAX_OUT];
	const double *rp[MAX_REPS], *rev[MAX_REPS];
	double means[MAX_REPS], offs[MAX_REPS];

	tu_reseed();
	for (int c = 0; c < 40; c++) {
		size_t r = tu_int(1, MAX_REPS), nc = tu_int(1, MAX_CYCLES);
		size_t m = tu_int(2, MAX_M), len = nc * m;
		double off_sum = 0.0, mean_ens, mean_reps;

		for (size_t k = 0; k < len; k++)
			base[k] = tu_uniform(-1.0, 1.0);
		for (size_t i = 0; i < r; i++) {
			offs[i] = tu_uniform(-0.5, 0.5);
			off_sum += offs[i];
			for (size_t k = 0; k < len; k++)
				reps[i][k] = base[k] + offs[i];
			/* Extra cycles past nc must not count. */
			for (size_t k = len; k < len + 2 * m; k++)
				reps[i][k] = 1e6;
			rp[i] = reps[i];
			rev[r - 1 - i] = reps[i];
		}

		/* Offsets average out: base + mean offset. */
		assert_int_equal(wb_cycles_ensemble(rp, r, nc, m, ens), 0);
		for (size_t k = 0; k < len; k++)
			check(fabs(ens[k] - (base[k] + off_sum / (double)r)) <= 1e-14,
			      "case %d point %zu", c, k);

		/* Mean of the ensemble = mean of the repetition means
                 * (same nc everywhere). */
		assert_int_equal(wb_cycles_rep_means(rp, r, nc, m, means), 0);
		assert_int_equal(wb_stats_mean(ens, len, &mean_ens), 0);
		assert_int_equal(wb_stats_mean(means, r, &mean_reps), 0);
		check(fabs(mean_ens - mean_reps) <= 1e-14, "case %d: %.17g vs %.17g", c, mean_ens,
		      mean_reps);
		for (size_t i = 0; i < r; i++) {
			double want;

			assert_int_equal(wb_stats_mean(reps[i], len, &want), 0);
			assert_true(means[i] == want);
		}

		/* The order of the repetitions does not matter. */
		{
			static double ens_rev[MAX_OUT];

			assert_int_equal(wb_cycles_ensemble(rev, r, nc, m, ens_rev), 0);
			for (size_t k = 0; k < len; k++)
				check(fabs(ens_rev[k] - ens[k]) <= 1e-14, "case %d point %zu", c,
				      k);
		}

		/* Identical repetitions: the ensemble is each of them. */
		for (size_t i = 0; i < r; i++)
			rp[i] = reps[0];
		assert_int_equal(wb_cycles_ensemble(rp, r, nc, m, ens), 0);
		for (size_t k = 0; k < len; k++)
			check(fabs(ens[k] - reps[0][k]) <= 2e-15 * fabs(reps[0][k]),
			      "case %d point %zu", c, k);
	}

	/* One repetition: a copy. */
	rp[0] = reps[0];
	assert_int_equal(wb_cycles_ensemble(rp, 1, 3, 5, ens), 0);
	assert_memory_equal(ens, reps[0], 15 * sizeof(double));
}

static void test_ensemble_invalid(void **state)
{
	double a[8] = { 1, 2, 3, 4, 5, 6, 7, 8 }, out[8] = { -1 };
	const double *rp[2] = { a, NULL };

	assert_int_equal(wb_cycles_ensemble(rp, 0, 1, 4, out), -EINVAL);
	assert_int_equal(wb_cycles_ensemble(rp, 1, 0, 4, out), -EINVAL);
	assert_int_equal(wb_cycles_ensemble(rp, 1, 1, 0, out), -EINVAL);
	assert_int_equal(wb_cycles_ensemble(rp, 2, 1, 4, out), -EINVAL);
	assert_int_equal(wb_cycles_ensemble(NULL, 1, 1, 4, out), -EINVAL);
	assert_int_equal(wb_cycles_ensemble(rp, 1, 1, 4, NULL), -EINVAL);
	assert_int_equal(wb_cycles_ensemble(rp, 1, SIZE_MAX / 2, 4, out), -EOVERFLOW);
	assert_int_equal(wb_cycles_rep_means(rp, 2, 1, 4, out), -EINVAL);
	assert_int_equal(wb_cycles_rep_means(rp, 1, 0, 4, out), -EINVAL);
	assert_int_equal(wb_cycles_rep_means(rp, 0, 1, 4, out), -EINVAL);
	assert_true(out[0] == -1);
}

/*
 * Edges and cycles together, as the analysis strings them: repetitions
 * with their own trigger (exact ramps), jittered cycles and offsets; the
 * ensemble of the first Nc cycles is the mean offset plus sin(2 pi phase).
 */
static void test_pipeline(void **state)
{
	static double trig[MAX_N], lift[MAX_N], e[MAX_CYCLES + 1], found[64];
	static double norm[MAX_REPS][MAX_OUT], ens[MAX_OUT];
	const double *rp[MAX_REPS];
	size_t ncyc[MAX_REPS], nc = SIZE_MAX;
	double len = RATE_HZ / 20.0, off_sum = 0.0;
	size_t m = (size_t)lround(len), r = 10;

	tu_reseed();
	for (size_t i = 0; i < r; i++) {
		size_t cyc = tu_int(8, MAX_CYCLES), n = make_edges(e, cyc, len, 0.05);
		double off = tu_uniform(0.2, 0.3), start = tu_uniform(0.0, 30.0);
		size_t got = 0;

		for (size_t s = 0; s < n; s++) {
			/* Trigger: high for the first half of each cycle,
                         * with a ramp of 1 V per sample through 2.5 V
                         * at each edge. */
			double ph = phase_at(e, cyc + 1, (double)s);
			double fl = floor(ph), frac = ph - fl;
			double jn = frac < 0.5 ? fl : fl + 1.0; /* nearest edge */
			double v = frac < 0.5 ? 5.0 : 0.0;

			if (jn >= 0.0 && jn <= (double)cyc) {
				double d = (double)s - e[(size_t)jn];

				if (fabs(d) < 3.0)
					v = fmin(fmax(2.5 + d, 0.0), 5.0);
			}
			trig[s] = v;
			lift[s] = off + sin(2.0 * M_PI * ph);
		}
		assert_int_equal(wb_edges_find(trig, n, 2.5, 0.5, 0.0, start, found, 64, &got), 0);
		check(got >= 2 && got <= cyc + 1, "rep %zu: %zu edges", i, got);
		for (size_t k = 0; k < got; k++)
			check(fabs(found[k] - e[cyc + 1 - got + k]) < 1e-9,
			      "rep %zu edge %zu: %.12g", i, k, found[k]);
		assert_int_equal(wb_cycles_normalise(lift, n, found, got, m, norm[i]), 0);
		ncyc[i] = got - 1;
		rp[i] = norm[i];
		off_sum += off;
	}
	for (size_t i = 0; i < r; i++)
		nc = ncyc[i] < nc ? ncyc[i] : nc;
	assert_int_equal(wb_cycles_ensemble(rp, r, nc, m, ens), 0);
	for (size_t k = 0; k < nc * m; k++) {
		double want = off_sum / (double)r + sin(2.0 * M_PI * (double)(k % m) / (double)m);

		/* Curvature (2 pi / 95)^2 / 8 plus a quarter of the kink
                 * of 5 % jitter, 2 pi (1 / 95 - 1 / 105). */
		check(fabs(ens[k] - want) < 2.2e-3, "point %zu: %.6g vs %.6g", k, ens[k], want);
	}
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_linear_exact),     cmocka_unit_test(test_sine_phase),
		cmocka_unit_test(test_sine_converges),   cmocka_unit_test(test_multi),
		cmocka_unit_test(test_normalise_cases),  cmocka_unit_test(test_ensemble),
		cmocka_unit_test(test_ensemble_invalid), cmocka_unit_test(test_pipeline),
	};
	tu_seed();
	return cmocka_run_group_tests(tests, NULL, NULL);
}
