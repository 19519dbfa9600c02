/* SPDX-License-Identifier: GPL-3.0-or-later */
#include <errno.h>
#include <math.h>
#include <stdbool.h>

#include "edges.h"

void wb_edge_detector_init(struct wb_edge_detector *d, double thr_v, double hyst_v,
                           double min_high_smp)
{
	*d = (struct wb_edge_detector){
		.thr_v = thr_v, .hyst_v = hyst_v, .min_high_smp = min_high_smp, .pending = -1
	};
}

double wb_edge_detector_step(struct wb_edge_detector *d, double x)
{
	double out = -1;
	uint64_t i = d->i++;

	/* The start is high with no edge when it is at the threshold. */
	if (!d->started) {
		d->started = true;
		d->high = x >= d->thr_v;
		d->prev = x;
		return -1;
	}
	if (d->high) {
		/* An edge counts once its pulse has lasted min_high_smp: at a
		 * sample that far on, or at the fall (below the low threshold)
		 * when that is far enough; a spike that falls sooner was no
		 * revolution. */
		bool fall = x < d->thr_v - d->hyst_v;
		if (d->pending >= 0 && (double)i - d->pending >= d->min_high_smp) {
			out = d->pending;
			d->pending = -1;
		}
		if (fall) {
			d->high = false;
			d->pending = -1;
		}
	} else if (x >= d->thr_v) {
		/* In the low state every sample since the fall is below thr_v,
		 * so prev < thr_v <= x: no division by 0. */
		d->high = true;
		double edge = (double)(i - 1) + (d->thr_v - d->prev) / (x - d->prev);
		if (d->min_high_smp == 0)
			out = edge;
		else
			d->pending = edge;
	}
	d->prev = x;
	return out;
}

double wb_edge_detector_end(struct wb_edge_detector *d)
{
	/* Still high at the end: no sign of a spike. */
	double p = d->pending;

	d->pending = -1;
	return p;
}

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

	if (!ret_n || (n > 0 && !x) || (cap > 0 && !pos))
		return -EINVAL;
	if (!isfinite(thr_v) || !isfinite(hyst_v) || hyst_v < 0 || isnan(start_smp) ||
	    !isfinite(min_high_smp) || min_high_smp < 0)
		return -EINVAL;
	/* Checked first so that a bad trace leaves pos untouched. */
	for (size_t i = 0; i < n; i++)
		if (!isfinite(x[i]))
			return -EINVAL;

	struct wb_edge_detector d;
	wb_edge_detector_init(&d, thr_v, hyst_v, min_high_smp);
	for (size_t i = 0; i < n; i++) {
		double p = wb_edge_detector_step(&d, x[i]);
		if (p >= 0)
			keep(p, start_smp, pos, cap, &count);
	}
	double p = wb_edge_detector_end(&d);
	if (p >= 0)
		keep(p, start_smp, pos, cap, &count);
	*ret_n = count;
	return 0;
}
