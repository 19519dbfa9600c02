/* SPDX-License-Identifier: GPL-3.0-or-later */
#include <errno.h>
#include <math.h>
#include <stdbool.h>

#include "edges.h"

int wb_edges_find(const double *x, size_t n, double thr_v, double hyst_v, double start_smp,
                  double *pos, size_t cap, size_t *ret_n)
{
	size_t count = 0;
	bool high;

	if (!ret_n || (n > 0 && !x) || (cap > 0 && !pos))
		return -EINVAL;
	if (!isfinite(thr_v) || !isfinite(hyst_v) || hyst_v < 0 || isnan(start_smp))
		return -EINVAL;
	/* Checked first so that a bad trace leaves pos untouched. */
	for (size_t i = 0; i < n; i++)
		if (!isfinite(x[i]))
			return -EINVAL;

	if (n == 0) {
		*ret_n = 0;
		return 0;
	}

	high = x[0] >= thr_v;
	for (size_t i = 1; i < n; i++) {
		if (high) {
			if (x[i] < thr_v - hyst_v)
				high = false;
			continue;
		}
		if (x[i] < thr_v)
			continue;
		/* In the low state every sample since the fall is below
                 * thr_v, so x[i-1] < thr_v <= x[i]: no division by 0. */
		high = true;
		double p = (double)(i - 1) + (thr_v - x[i - 1]) / (x[i] - x[i - 1]);
		if (p < start_smp)
			continue;
		if (count < cap)
			pos[count] = p;
		count++;
	}

	*ret_n = count;
	return 0;
}
