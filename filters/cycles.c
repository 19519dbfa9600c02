/* SPDX-License-Identifier: GPL-3.0-or-later */
#include <errno.h>
#include <stdint.h>

#include "cycles.h"
#include "stats.h"

static int check_edges(size_t n, const double *e, size_t n_edges, size_t m)
{
	if (m < 2)
		return -EINVAL;
	if (n_edges < 2)
		return 0;
	if (!e)
		return -EINVAL;
	if (n_edges - 1 > SIZE_MAX / m)
		return -EOVERFLOW;
	/* Written so that a NaN fails every test. */
	if (!(e[0] >= 0.0) || !(e[n_edges - 1] <= (double)n - 1.0))
		return -EINVAL;
	for (size_t j = 1; j < n_edges; j++)
		if (!(e[j] > e[j - 1]))
			return -EINVAL;
	return 0;
}

int wb_cycles_normalise_multi(const double *const *x, size_t nch, size_t n, const double *e,
                              size_t n_edges, size_t m, double *const *y)
{
	int r;

	r = check_edges(n, e, n_edges, m);
	if (r < 0)
		return r;
	if (n_edges < 2 || nch == 0)
		return 0;
	if (!x || !y)
		return -EINVAL;
	for (size_t c = 0; c < nch; c++)
		if (!x[c] || !y[c])
			return -EINVAL;

	for (size_t j = 0; j + 1 < n_edges; j++) {
		double len = e[j + 1] - e[j];

		for (size_t k = 0; k < m; k++) {
			double p = e[j] + len * (double)k / (double)m;
			size_t i = (size_t)p;
			double w = p - (double)i;
			size_t o = j * m + k;

			/* p < e[n_edges - 1] <= n - 1 but for rounding:
                         * keep x[i + 1] inside the signal. */
			if (i + 1 >= n) {
				i = n - 2;
				w = 1.0;
			}
			for (size_t c = 0; c < nch; c++)
				y[c][o] = x[c][i] + w * (x[c][i + 1] - x[c][i]);
		}
	}
	return 0;
}

int wb_cycles_normalise(const double *x, size_t n, const double *e, size_t n_edges, size_t m,
                        double *y)
{
	return wb_cycles_normalise_multi(&x, 1, n, e, n_edges, m, &y);
}

static int check_reps(const double *const *reps, size_t n_reps, size_t nc, size_t m,
                      const double *out)
{
	if (!reps || !out || n_reps == 0 || nc == 0 || m == 0)
		return -EINVAL;
	if (nc > SIZE_MAX / m)
		return -EOVERFLOW;
	for (size_t r = 0; r < n_reps; r++)
		if (!reps[r])
			return -EINVAL;
	return 0;
}

int wb_cycles_ensemble(const double *const *reps, size_t n_reps, size_t nc, size_t m, double *ens)
{
	size_t len = nc * m;
	int r;

	r = check_reps(reps, n_reps, nc, m, ens);
	if (r < 0)
		return r;

	for (size_t k = 0; k < len; k++)
		ens[k] = reps[0][k];
	for (size_t i = 1; i < n_reps; i++)
		for (size_t k = 0; k < len; k++)
			ens[k] += reps[i][k];
	for (size_t k = 0; k < len; k++)
		ens[k] /= (double)n_reps;
	return 0;
}

int wb_cycles_rep_means(const double *const *reps, size_t n_reps, size_t nc, size_t m,
                        double *means)
{
	int r;

	r = check_reps(reps, n_reps, nc, m, means);
	if (r < 0)
		return r;

	for (size_t i = 0; i < n_reps; i++) {
		r = wb_stats_mean(reps[i], nc * m, &means[i]);
		if (r < 0)
			return r; /* cannot happen: nc * m >= 1 */
	}
	return 0;
}
