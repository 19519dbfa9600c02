/* SPDX-License-Identifier: GPL-3.0-or-later */
#include <errno.h>
#include <float.h>
#include <math.h>
#include <stdbool.h>
#include <stdlib.h>

#include "stats.h"

/*
 * Student's t distribution through the regularized incomplete beta
 * function: for t > 0, with x = df / (df + t^2) and y = 1 - x,
 *   Q(t) = P(T > t)       = I_x(df/2, 1/2) / 2,
 *   C(t) = P(|T| < t)     = I_y(1/2, df/2).
 * Everything is carried in logarithms (of t, of the probabilities, of x
 * and y) so that tails far out (t up to the largest double, Q down to the
 * smallest) and huge df (x within 1e-12 of 1) keep their relative
 * accuracy.
 */

/* Neumaier's compensated sum: the mean of a few thousand samples stays
 * correct to the last bits and independent of their order. */
static double sum(const double *x, size_t n)
{
	double s = 0.0, c = 0.0;

	for (size_t i = 0; i < n; i++) {
		double t = s + x[i];

		if (fabs(s) >= fabs(x[i]))
			c += (s - t) + x[i];
		else
			c += (x[i] - t) + s;
		s = t;
	}
	return s + c;
}

int wb_stats_mean(const double *x, size_t n, double *ret_mean)
{
	if (!x || n == 0 || !ret_mean)
		return -EINVAL;
	*ret_mean = sum(x, n) / (double)n;
	return 0;
}

static int cmp_double(const void *a, const void *b)
{
	double x = *(const double *)a, y = *(const double *)b;

	return (x > y) - (x < y);
}

int wb_stats_median(double *x, size_t n, double *ret_median)
{
	if (!x || n == 0 || !ret_median)
		return -EINVAL;
	for (size_t i = 0; i < n; i++)
		if (isnan(x[i]))
			return -EINVAL;
	qsort(x, n, sizeof(*x), cmp_double);
	*ret_median = n % 2 ? x[n / 2] : x[n / 2 - 1] + (x[n / 2] - x[n / 2 - 1]) / 2;
	return 0;
}

int wb_stats_sd(const double *x, size_t n, double *ret_sd)
{
	double m, ss = 0.0, d = 0.0, var;

	if (!x || n < 2 || !ret_sd)
		return -EINVAL;
	m = sum(x, n) / (double)n;
	for (size_t i = 0; i < n; i++) {
		ss += (x[i] - m) * (x[i] - m);
		d += x[i] - m;
	}
	/* d would be 0 but for the rounding of m; subtracting d^2 / n
         * removes that error to first order (Chan, Golub and LeVeque). */
	var = (ss - d * d / (double)n) / (double)(n - 1);
	*ret_sd = var < 0.0 ? 0.0 : sqrt(var); /* NaN stays NaN */
	return 0;
}

/* ln Gamma(z) - ((z - 1/2) ln z - z + ln(2 pi) / 2), the Stirling
 * remainder: coefficients B_2k / (2k (2k - 1)); for z >= 10 the first
 * seven terms leave less than 1e-17. */
static double stirling_rem(double z)
{
	static const double c[] = {
		1.0 / 12.0,   -1.0 / 360.0,      1.0 / 1260.0, -1.0 / 1680.0,
		1.0 / 1188.0, -691.0 / 360360.0, 1.0 / 156.0,
	};
	double iz2 = 1.0 / (z * z), s = 0.0;

	for (int k = 6; k >= 0; k--)
		s = s * iz2 + c[k];
	return s / z;
}

/* ln B(a, b). lgamma(a) - lgamma(a + b) would lose all digits of a
 * small difference of two huge numbers when a is large (df = 1e12): the
 * Stirling form cancels the large terms analytically instead. */
static double lbeta(double a, double b)
{
	double big = fmax(a, b), small = fmin(a, b), d;
	int sign;

	/* lgamma_r: lgamma() writes the global signgam. */
	if (big < 10.0)
		return lgamma_r(a, &sign) + lgamma_r(b, &sign) - lgamma_r(a + b, &sign);
	/* ln Gamma(big) - ln Gamma(big + small) */
	d = -small * log(big) - (big + small - 0.5) * log1p(small / big) + small +
	    stirling_rem(big) - stirling_rem(big + small);
	return lgamma_r(small, &sign) + d;
}

/*
 * The continued fraction of I_x(a, b) (DLMF 8.17.22),
 *   1 + d1 / (1 + d2 / (1 + ...)),
 *   d(2k+1) = -(a + k)(a + b + k) x / ((a + 2k)(a + 2k + 1)),
 *   d(2k)   = k (b - k) x / ((a + 2k - 1)(a + 2k)),
 * evaluated forward by the modified Lentz method. It converges fast for
 * x < (a + 1) / (a + b + 2), which the caller ensures, and a < 15 or x
 * far below 1 (ln_ibeta_large_a covers the rest): under 60 terms over
 * the whole range, 1000 is a safety net.
 */
static double beta_cf(double a, double b, double x)
{
	const double tiny = 1e-300;
	double f = 1.0, c = 1.0, d = 0.0;

	for (int j = 1; j <= 1000; j++) {
		double k = (double)(j / 2), dj, delta;

		if (j % 2)
			dj = -(a + k) * (a + b + k) * x / ((a + 2.0 * k) * (a + 2.0 * k + 1.0));
		else
			dj = k * (b - k) * x / ((a + 2.0 * k - 1.0) * (a + 2.0 * k));
		d = 1.0 + dj * d;
		if (fabs(d) < tiny)
			d = tiny;
		d = 1.0 / d;
		c = 1.0 + dj / c;
		if (fabs(c) < tiny)
			c = tiny;
		delta = c * d;
		f *= delta;
		if (fabs(delta - 1.0) < 1e-16)
			break;
	}
	return f;
}

/* ln I_x(a, b), given y = 1 - x and both logarithms, each computed
 * without cancellation by the caller. */
static double ln_ibeta(double a, double b, double x, double y, double lnx, double lny)
{
	double lnfront = a * lnx + b * lny - lbeta(a, b);

	if (x * (a + b + 2.0) < a + 1.0)
		return lnfront - log(a * beta_cf(a, b, x));
	/* Past the crossover I_x(a, b) is not small: the subtraction
         * keeps its relative accuracy. */
	return log1p(-exp(lnfront) / (b * beta_cf(b, a, y)));
}

/* The quantities of t > 0 (given as ln t) that the distribution needs. */
struct tpoint {
	double x, y, lnx, lny;
	double ln1pr2; /* ln(1 + t^2 / df) */
};

static void t_point(double lnt, double df, struct tpoint *tp)
{
	double lnr = lnt - 0.5 * log(df);

	if (lnr <= 0.0) {
		double r2 = exp(2.0 * lnr), l = log1p(r2);

		tp->x = 1.0 / (1.0 + r2);
		tp->y = r2 / (1.0 + r2);
		tp->lnx = -l;
		tp->lny = 2.0 * lnr - l;
		tp->ln1pr2 = l;
	} else {
		double u2 = exp(-2.0 * lnr), l = log1p(u2);

		tp->x = u2 / (1.0 + u2);
		tp->y = 1.0 / (1.0 + u2);
		tp->lnx = -2.0 * lnr - l;
		tp->lny = -l;
		tp->ln1pr2 = 2.0 * lnr + l;
	}
}

/*
 * ln I_x(a, 1/2) for large a and x = e^-w0 near 1, where the continued
 * fraction would need some sqrt(a) terms (and lose digits on the way).
 * Substituting s = e^-w in the integral of I_x,
 *   I_x(a, b) = 1/B(a, b) * integral from w0 to inf of
 *               e^(-a w) (1 - e^-w)^(b-1) dw,
 * and expanding ((1 - e^-w) / w)^(b-1) = sum h_n w^n (a power of a
 * power series, by J.C.P. Miller's recurrence) gives
 *   I_x(a, b) = 1/B(a, b) * sum h_n Gamma(b + n, a w0) / a^(b+n),
 * with Gamma(1/2, z) = sqrt(pi) erfc(sqrt(z)) and
 * Gamma(s + 1, z) = s Gamma(s, z) + z^s e^-z. The series is asymptotic:
 * its terms fall like (w0 / 2 pi)^n and n! / (2 pi a)^n, so with a >= 15
 * and w0 <= 1, 30 terms leave less than 1e-20. It underflows only where
 * P(T > t) is below the smallest double.
 */
static double ln_ibeta_large_a(double a, double w0, double lnb)
{
	enum { N = 30 };
	const double b = 0.5;
	double g[N], h[N], z = a * w0, gam, inc, s;

	g[0] = 1.0; /* (1 - e^-w) / w = sum (-w)^k / (k + 1)! */
	for (int k = 1; k < N; k++)
		g[k] = -g[k - 1] / (double)(k + 1);
	h[0] = 1.0;
	for (int n = 1; n < N; n++) {
		h[n] = 0.0;
		for (int k = 1; k <= n; k++)
			h[n] += (b * (double)k - (double)n) * g[k] * h[n - k];
		h[n] /= (double)n;
	}

	/* gam = Gamma(b + n, z) / a^n, inc = z^(b+n) e^-z / a^n */
	gam = sqrt(M_PI) * erfc(sqrt(z));
	inc = sqrt(z) * exp(-z);
	s = gam;
	for (int n = 0; n + 1 < N; n++) {
		gam = ((b + (double)n) * gam + inc) / a;
		inc *= w0;
		s += h[n + 1] * gam;
	}
	return log(s) - lnb - b * log(a);
}

/* ln P(T > t) */
static double t_lntail(const struct tpoint *tp, double df, double lnb)
{
	if (df >= 30.0 && tp->ln1pr2 <= 1.0)
		return ln_ibeta_large_a(0.5 * df, tp->ln1pr2, lnb) - M_LN2;
	return ln_ibeta(0.5 * df, 0.5, tp->x, tp->y, tp->lnx, tp->lny) - M_LN2;
}

/* ln P(|T| < t) */
static double t_lncentral(const struct tpoint *tp, double df)
{
	return ln_ibeta(0.5, 0.5 * df, tp->y, tp->x, tp->lny, tp->lnx);
}

/* ln of the density at t */
static double t_lnpdf(const struct tpoint *tp, double df, double lnb)
{
	return -0.5 * log(df) - lnb - 0.5 * (df + 1.0) * tp->ln1pr2;
}

static bool df_valid(double df)
{
	return df >= 1.0 && isfinite(df);
}

int wb_stats_t_cdf(double t, double df, double *ret_p)
{
	struct tpoint tp;
	double q;

	if (!ret_p || !df_valid(df) || isnan(t))
		return -EINVAL;
	if (t == 0.0) {
		*ret_p = 0.5;
		return 0;
	}
	if (isinf(t)) {
		*ret_p = t > 0 ? 1.0 : 0.0;
		return 0;
	}
	t_point(log(fabs(t)), df, &tp);
	q = exp(t_lntail(&tp, df, lbeta(0.5 * df, 0.5)));
	*ret_p = t < 0 ? q : 1.0 - q;
	return 0;
}

/*
 * A first guess at t > 0 with P(T > t) = q. The normal quantile
 * (Abramowitz and Stegun 26.2.23, 5e-4) with the first Cornish-Fisher
 * term of t fits moderate tails and large df; the power law of the far
 * tail, Q(t) ~ df^(df/2 - 1) t^-df / B(df/2, 1/2), fits small df (and
 * is all but exact far out). The larger of the two is mostly above the
 * root, from where Newton's method below converges monotonically; 15
 * iterations at most over the whole range, 8 typically.
 */
static double t_guess_ln(double q, double df, double lnb)
{
	double w = sqrt(-2.0 * log(q));
	double z = w - (2.515517 + w * (0.802853 + w * 0.010328)) /
	                       (1.0 + w * (1.432788 + w * (0.189269 + w * 0.001308)));
	double t_cf = z + (z * z * z + z) / (4.0 * df);
	double lnt_pow = ((0.5 * df - 1.0) * log(df) - lnb - log(q)) / df;

	return fmax(log(fmax(t_cf, 0.1)), lnt_pow);
}

int wb_stats_t_quantile(double p, double df, double *ret_t)
{
	const double s_max = log(DBL_MAX);
	double q, target, lnb, s, lo = -HUGE_VAL, hi = HUGE_VAL;
	double step_prev = HUGE_VAL;
	bool central;

	if (!ret_t || !(p > 0.0 && p < 1.0) || !df_valid(df))
		return -EINVAL;
	if (p == 0.5) {
		*ret_t = 0.0;
		return 0;
	}

	/* Exact: p - 1/2 and 1 - p lose nothing (Sterbenz). */
	q = p < 0.5 ? p : 1.0 - p;
	lnb = lbeta(0.5 * df, 0.5);
	/* Near the median t is small and C(t) = 1 - 2q is the quantity
         * known to full relative accuracy; in the tails it is q. */
	central = q > 0.25;
	if (central) {
		target = log(1.0 - 2.0 * q);
		/* C(t) ~ 2 t pdf(0) */
		s = target - M_LN2 + 0.5 * log(df) + lnb;
	} else {
		target = log(q);
		s = t_guess_ln(q, df, lnb);
	}

	/*
         * Newton's method on h(s) = ln C(e^s) or ln Q(e^s), s = ln t: both
         * are close to straight lines in s (power laws), concave, and
         * monotone, so the iteration converges from either side after at
         * most one overshoot. A bracket of the root catches the rest.
         */
	for (int it = 0; it < 200; it++) {
		struct tpoint tp;
		double h, lnslope, step, s_new;
		bool below;

		if (s > s_max)
			s = s_max;
		t_point(s, df, &tp);
		lnslope = s + t_lnpdf(&tp, df, lnb);
		if (central) {
			h = t_lncentral(&tp, df);
			lnslope += M_LN2 - h;
			below = h < target; /* t too small */
			step = (target - h) / exp(lnslope);
		} else {
			h = t_lntail(&tp, df, lnb);
			lnslope -= h;
			below = h > target; /* t too small */
			step = (h - target) / exp(lnslope);
		}
		if (below)
			lo = s;
		else
			hi = s;
		if (below && s == s_max)
			return -ERANGE;

		s_new = s + step;
		if (!isfinite(s_new) || s_new < lo || s_new > hi) {
			if (isfinite(lo) && isfinite(hi))
				s_new = 0.5 * (lo + hi);
			else if (isfinite(lo))
				s_new = lo + 8.0;
			else
				s_new = hi - 8.0;
		}
		step = fabs(s_new - s);
		s = s_new;
		if (step <= 1e-15 + 4.0 * DBL_EPSILON * fabs(s))
			break;
		/* The noise of h reached: further steps only wander. */
		if (step < 1e-11 && step >= step_prev)
			break;
		step_prev = step;
	}

	if (s > s_max)
		return -ERANGE;
	*ret_t = p < 0.5 ? -exp(s) : exp(s);
	return 0;
}

static int ci95_from_sd(double sd, size_t n, double *ret_ci95)
{
	double t;
	int r;

	r = wb_stats_t_quantile(0.975, (double)(n - 1), &t);
	if (r < 0)
		return r;
	*ret_ci95 = t * sd / sqrt((double)n);
	return 0;
}

int wb_stats_ci95(const double *x, size_t n, double *ret_ci95)
{
	double sd;
	int r;

	if (!ret_ci95)
		return -EINVAL;
	r = wb_stats_sd(x, n, &sd);
	if (r < 0)
		return r;
	return ci95_from_sd(sd, n, ret_ci95);
}

int wb_stats_cycle_metrics(const double *ens, const double *filtered, size_t n,
                           const double *rep_means, size_t n_reps, wb_cycle_metrics *ret)
{
	wb_cycle_metrics m;
	int r;

	if (!ens || !filtered || n == 0 || !rep_means || n_reps == 0 || !ret)
		return -EINVAL;

	r = wb_stats_mean(ens, n, &m.mean);
	if (r < 0)
		return r;
	m.peak = m.min = filtered[0];
	for (size_t i = 1; i < n; i++) {
		/* A NaN must not be skipped as fmax() would. */
		if (isnan(filtered[i])) {
			m.peak = m.min = filtered[i];
			break;
		}
		if (filtered[i] > m.peak)
			m.peak = filtered[i];
		if (filtered[i] < m.min)
			m.min = filtered[i];
	}

	if (n_reps < 2) {
		m.rep_sd = (double)NAN;
		m.ci95 = (double)NAN;
	} else {
		r = wb_stats_sd(rep_means, n_reps, &m.rep_sd);
		if (r < 0)
			return r;
		r = ci95_from_sd(m.rep_sd, n_reps, &m.ci95);
		if (r < 0)
			return r;
	}

	*ret = m;
	return 0;
}
