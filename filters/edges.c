/* SPDX-License-Identifier: GPL-3.0-or-later */
#include <errno.h>
#include <math.h>
#include <stdbool.h>

#include "edges.h"

/* Keeps edge p when it is to be counted: from start_smp on, within cap. */
static void keep(double p, double start_smp, double *pos, size_t cap, size_t *count)
{
	if (p < start_smp)
		return;
	if (*count < cap)
		pos[*count] = p;
	(*count)++;
}

int wb_edges_find(const double *x, size_t n, double thr_v, double hyst_v, double min_high_smp,
                  double start_smp, double *pos, size_t cap, size_t *ret_n)
{
	size_t count = 0;
	double edge = 0;
	bool high;

	if (!ret_n || (n > 0 && !x) || (cap > 0 && !pos))
		return -EINVAL;
	if (!isfinite(thr_v) || !isfinite(hyst_v) || hyst_v < 0 || isnan(start_smp) ||
	    !isfinite(min_high_smp) || min_high_smp < 0)
		return -EINVAL;
	/* Checked first so that a bad trace leaves pos untouched. */
	for (size_t i = 0; i < n; i++)
		if (!isfinite(x[i]))
			return -EINVAL;

	if (n == 0) {
		*ret_n = 0;
		return 0;
	}

	/* An edge is kept when its pulse ends (the fall below the low
	 * threshold) at least min_high_smp after it, or never: a spike that
	 * falls sooner was no revolution. The start is high with no edge. */
	high = x[0] >= thr_v;
	edge = -1;
	for (size_t i = 1; i < n; i++) {
		if (high) {
			if (x[i] < thr_v - hyst_v) {
				high = false;
				if (edge >= 0 && (double)i - edge >= min_high_smp)
					keep(edge, start_smp, pos, cap, &count);
				edge = -1;
			}
			continue;
		}
		if (x[i] < thr_v)
			continue;
		/* In the low state every sample since the fall is below
		 * thr_v, so x[i-1] < thr_v <= x[i]: no division by 0. */
		high = true;
		edge = (double)(i - 1) + (thr_v - x[i - 1]) / (x[i] - x[i - 1]);
		if (min_high_smp == 0) {
			keep(edge, start_smp, pos, cap, &count);
			edge = -1;
		}
	}
	/* Still high at the end: no sign of a spike. */
	if (edge >= 0)
		keep(edge, start_smp, pos, cap, &count);

	*ret_n = count;
	return 0;
}
