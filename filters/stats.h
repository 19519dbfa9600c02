/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * Statistics of the analysis (DESIGN.md, step 8): mean, sample standard
 * deviation, Student's t distribution and the 95 % confidence half-width
 * of a mean, and the cycle metrics built from them.
 *
 * Pure functions over the caller's arrays. NaN samples are not checked for:
 * they make the result NaN.
 */

#include <stddef.h>

/* Mean of x[0..n). Returns 0, or -EINVAL when n = 0 or a pointer is NULL. */
int wb_stats_mean(const double *x, size_t n, double *ret_mean);

/*
 * Median of x[0..n), which it sorts in place (ascending); of an even n,
 * the mean of the two middle values. Returns 0, or -EINVAL when n = 0, a
 * pointer is NULL or a value is NaN (no order).
 */
int wb_stats_median(double *x, size_t n, double *ret_median);

/*
 * Sample standard deviation of x[0..n) (ddof = 1: divides by n - 1), two
 * passes about the mean. Returns 0, or -EINVAL when n < 2 (undefined) or
 * a pointer is NULL.
 */
int wb_stats_sd(const double *x, size_t n, double *ret_sd);

/*
 * Student's t distribution with df degrees of freedom: P(T <= t).
 * df >= 1 and finite (need not be an integer); t any value but NaN
 * (+-inf give 1 and 0). The smaller of P and 1 - P is accurate to ~1e-14
 * relative, and to ~|ln P| * 1e-15 in the far tails (it is computed
 * through its logarithm). Returns 0, or -EINVAL for df or t out of range.
 */
int wb_stats_t_cdf(double t, double df, double *ret_p);

/*
 * The inverse: t such that P(T <= t) = p, for 0 < p < 1 and df >= 1 and
 * finite, to better than 1e-13 relative (checked against 40-digit values
 * for df from 1 to 1e12 and p down to 1e-300). p = 0.5 gives 0 exactly;
 * t(1 - p) = -t(p) exactly where 1 - p is exact (p >= 1/2). Returns 0,
 * -EINVAL for p or df out of range, or -ERANGE when |t| exceeds the
 * largest double (p below some 1e-308, at df near 1).
 */
int wb_stats_t_quantile(double p, double df, double *ret_t);

/*
 * Half-width of the 95 % confidence interval of the mean of x[0..n):
 * t(0.975, n - 1) * sd / sqrt(n), in the unit of x. Returns 0, or -EINVAL
 * when n < 2 (one value says nothing about its spread) or a pointer is
 * NULL.
 */
int wb_stats_ci95(const double *x, size_t n, double *ret_ci95);

/* Metrics of one channel of a run (lift in N or power in W, say). */
typedef struct wb_cycle_metrics {
	double mean;   /* mean of the unfiltered ensemble */
	double peak;   /* maximum of the filtered ensemble */
	double min;    /* minimum of the filtered ensemble */
	double rep_sd; /* sample sd of the per-repetition means */
	double ci95;   /* 95 % half-width of the mean of those */
} wb_cycle_metrics;

/*
 * ens: the unfiltered ensemble, filtered: the filtered one, both n values
 * (nc cycles of m points: a low-pass cannot change the mean of whole
 * cycles, so the mean comes from the unfiltered one); rep_means: the
 * n_reps per-repetition means. With one repetition rep_sd and ci95 are
 * NaN (undefined; the caller stores them as null) and the rest is
 * computed, so that a single-repetition run still has its figures.
 * Returns 0, or -EINVAL when n = 0, n_reps = 0 or a pointer is NULL.
 */
int wb_stats_cycle_metrics(const double *ens, const double *filtered, size_t n,
                           const double *rep_means, size_t n_reps, wb_cycle_metrics *ret);
