/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * Second-order sections in double precision, transposed direct form II,
 * the recurrence of SciPy's sosfilt:
 *   y  = b0 x + z0
 *   z0 = b1 x - a1 y + z1
 *   z1 = b2 x - a2 y
 */
#include <errno.h>
#include <pthread.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "sosfilt.h"

#define LANES 4   /* channels filtered side by side in the zero-phase kernel */
#define TILE 1024 /* samples a tile: all sections run over it while in cache */

typedef double v4 __attribute__((vector_size(LANES * sizeof(double))));

struct sections {
	unsigned n;
	double c[WB_CHEBY2_MAX_SECTIONS][6];
	/* Steady state of each section for a unit input (sosfilt_zi). */
	double zi[WB_CHEBY2_MAX_SECTIONS][2];
};

static void sections_init(struct sections *s, const wb_cheby2 *f)
{
	const double *sos = wb_cheby2_sos(f);
	double scale = 1;

	s->n = wb_cheby2_sections(f);
	memcpy(s->c, sos, s->n * 6 * sizeof(double));
	for (unsigned i = 0; i < s->n; i++) {
		const double *c = s->c[i];
		/* Output g for a constant input 1 ... */
		double g = (c[0] + c[1] + c[2]) / (c[3] + c[4] + c[5]);
		/* ... makes both delays constant; each section sees the DC
		 * output of those before it. */
		s->zi[i][1] = scale * (c[2] - c[5] * g);
		s->zi[i][0] = scale * (c[1] - c[4] * g) + s->zi[i][1];
		scale *= g;
	}
}

struct wb_sosfilt {
	struct sections sec;
	double z[WB_CHEBY2_MAX_SECTIONS][2];
};

wb_sosfilt *wb_sosfilt_new(const wb_cheby2 *f)
{
	wb_sosfilt *s;

	if (!f) {
		errno = EINVAL;
		return NULL;
	}
	s = calloc(1, sizeof(*s));
	if (!s)
		return NULL;
	sections_init(&s->sec, f);
	return s;
}

wb_sosfilt *wb_sosfilt_free(wb_sosfilt *s)
{
	free(s);
	return NULL;
}

void wb_sosfilt_reset(wb_sosfilt *s)
{
	memset(s->z, 0, sizeof(s->z));
}

void wb_sosfilt_reset_steady(wb_sosfilt *s, double x)
{
	for (unsigned i = 0; i < s->sec.n; i++) {
		s->z[i][0] = s->sec.zi[i][0] * x;
		s->z[i][1] = s->sec.zi[i][1] * x;
	}
}

double wb_sosfilt_step(wb_sosfilt *s, double x)
{
	for (unsigned i = 0; i < s->sec.n; i++) {
		const double *c = s->sec.c[i];
		double *z = s->z[i];
		double y = c[0] * x + z[0];
		z[0] = c[1] * x - c[4] * y + z[1];
		z[1] = c[2] * x - c[5] * y;
		x = y;
	}
	return x;
}

void wb_sosfilt_run(wb_sosfilt *s, const double *x, double *y, size_t n)
{
	/* Section by section over the block: the state stays in registers. */
	if (y != x)
		memmove(y, x, n * sizeof(*y));
	for (unsigned i = 0; i < s->sec.n; i++) {
		const double *c = s->sec.c[i];
		double z0 = s->z[i][0], z1 = s->z[i][1];
		for (size_t k = 0; k < n; k++) {
			double u = y[k], v = c[0] * u + z0;
			z0 = c[1] * u - c[4] * v + z1;
			z1 = c[2] * u - c[5] * v;
			y[k] = v;
		}
		s->z[i][0] = z0;
		s->z[i][1] = z1;
	}
}

struct wb_filtfilt {
	struct sections sec;
	size_t max_n;
	size_t padlen;
	size_t settle;
	size_t cap;   /* doubles in work */
	double *work; /* LANES-interleaved extension, or one cyclic signal */
	/* More workers for wb_filtfilt_run_multi, each with its own buffer of
	 * lanes_len doubles. */
	unsigned threads;
	size_t lanes_len;
	double *extra[WB_FILTFILT_MAX_THREADS - 1];
};

wb_filtfilt *wb_filtfilt_new(const wb_cheby2 *f, size_t max_n)
{
	wb_filtfilt *z;
	size_t ntaps, zb = 0, za = 0, lanes_len, cyclic_len;

	if (!f || max_n == 0 || max_n > SIZE_MAX / (8 * LANES * sizeof(double))) {
		errno = EINVAL;
		return NULL;
	}
	z = calloc(1, sizeof(*z));
	if (!z)
		return NULL;
	sections_init(&z->sec, f);
	z->max_n = max_n;
	/* sosfiltfilt: 3 * (2 * sections + 1) taps, less the smaller of the
	 * counts of sections with b2 = 0 and of sections with a2 = 0 (the
	 * 'nearest' pairing may put the zero and the pole of a first-order
	 * part in different sections). */
	for (unsigned i = 0; i < z->sec.n; i++) {
		zb += z->sec.c[i][2] == 0;
		za += z->sec.c[i][5] == 0;
	}
	ntaps = 2 * z->sec.n + 1 - (zb < za ? zb : za);
	z->padlen = 3 * ntaps;
	z->settle = wb_cheby2_settle_samples(f, 1e-12);

	/* A cyclic extension is whole periods of at least 'settle' samples,
	 * so less than settle + n on each side; none for a filter that rings
	 * too long to be extended by (the cyclic form refuses it). */
	lanes_len = LANES * (max_n + 2 * z->padlen);
	z->lanes_len = lanes_len;
	z->threads = 1;
	cyclic_len = z->settle <= WB_FILTFILT_MAX_SETTLE && max_n <= SIZE_MAX / 8
	                     ? 3 * max_n + 2 * z->settle
	                     : 0;
	z->cap = lanes_len > cyclic_len ? lanes_len : cyclic_len;
	z->work = aligned_alloc(sizeof(v4), (z->cap * sizeof(double) + sizeof(v4) - 1) /
	                                            sizeof(v4) * sizeof(v4));
	if (!z->work) {
		free(z);
		return NULL;
	}
	return z;
}

wb_filtfilt *wb_filtfilt_free(wb_filtfilt *z)
{
	if (z) {
		for (unsigned i = 0; i + 1 < z->threads; i++)
			free(z->extra[i]);
		free(z->work);
		free(z);
	}
	return NULL;
}

int wb_filtfilt_set_threads(wb_filtfilt *z, unsigned threads)
{
	if (threads < 1 || threads > WB_FILTFILT_MAX_THREADS)
		return -EINVAL;
	for (unsigned i = z->threads; i < threads; i++) {
		z->extra[i - 1] = aligned_alloc(sizeof(v4), z->lanes_len * sizeof(double));
		if (!z->extra[i - 1]) {
			z->threads = i;
			return -ENOMEM;
		}
	}
	for (unsigned i = threads; i < z->threads; i++)
		free(z->extra[i - 1]);
	z->threads = threads;
	return 0;
}

size_t wb_filtfilt_padlen(const wb_filtfilt *z)
{
	return z->padlen;
}

/*
 * Samples lo..hi-1 of w (backward: hi-1 down to lo) through every section,
 * one sample at a time. Each section's recurrence is a dependency chain of
 * its own, so the processor overlaps the sections of successive samples,
 * and each chain carries LANES channels. nsec is a constant once inlined:
 * the states stay in registers.
 */
static inline __attribute__((always_inline)) void run_block(const double (*c)[6], unsigned nsec,
                                                            v4 *w, size_t lo, size_t hi, v4 (*z)[2],
                                                            bool backward)
{
	v4 z0[WB_CHEBY2_MAX_SECTIONS], z1[WB_CHEBY2_MAX_SECTIONS];

	for (unsigned i = 0; i < nsec; i++) {
		z0[i] = z[i][0];
		z1[i] = z[i][1];
	}
	for (size_t j = 0; j < hi - lo; j++) {
		size_t k = backward ? hi - 1 - j : lo + j;
		v4 u = w[k];
#pragma GCC unroll 8
		for (unsigned i = 0; i < nsec; i++) {
			v4 v = c[i][0] * u + z0[i];
			z0[i] = c[i][1] * u - c[i][4] * v + z1[i];
			z1[i] = c[i][2] * u - c[i][5] * v;
			u = v;
		}
		w[k] = u;
	}
	for (unsigned i = 0; i < nsec; i++) {
		z[i][0] = z0[i];
		z[i][1] = z1[i];
	}
}

#if defined(__x86_64__) && defined(__has_attribute)
#if __has_attribute(target_clones)
__attribute__((target_clones("arch=x86-64-v3", "default")))
#endif
#endif
static void
run_sections(const struct sections *s, v4 *w, size_t lo, size_t hi, v4 z[][2], bool backward)
{
	switch (s->n) {
#define CASE(k) \
	case k: \
		run_block(s->c, k, w, lo, hi, z, backward); \
		break;
		CASE(1) CASE(2) CASE(3) CASE(4) CASE(5) CASE(6) CASE(7) CASE(8)
#undef CASE
	}
}

static void steady_lanes(const struct sections *s, const v4 *x, v4 z[][2])
{
	for (unsigned i = 0; i < s->n; i++) {
		z[i][0] = s->zi[i][0] * *x;
		z[i][1] = s->zi[i][1] * *x;
	}
}

/*
 * Samples lo..hi-1 of one channel's odd extension (SciPy's odd_ext) by pad
 * samples, into lane l of the interleaved buffer wd.
 */
static void fill_lane(double *wd, size_t l, const double *x, size_t n, size_t pad, size_t lo,
                      size_t hi)
{
	double x0 = 2 * x[0], xn = 2 * x[n - 1];
	size_t i = lo;

	for (; i < hi && i < pad; i++)
		wd[i * LANES + l] = x0 - x[pad - i];
	for (; i < hi && i < pad + n; i++)
		wd[i * LANES + l] = x[i - pad];
	for (; i < hi; i++)
		wd[i * LANES + l] = xn - x[n - 2 - (i - pad - n)];
}

/* One group of up to LANES channels through both passes, in buffer wd. */
static void run_group(const struct sections *sec, double *wd, const double *const *x,
                      double *const *y, size_t lanes, size_t n, size_t pad)
{
	v4 *w = (v4 *)wd;
	v4 st[WB_CHEBY2_MAX_SECTIONS][2];
	size_t len = n + 2 * pad, ntiles = (len + TILE - 1) / TILE;

	/* Forward, a tile at a time while it is in cache: extend, then
	 * filter. */
	for (size_t t = 0; t < ntiles; t++) {
		size_t lo = t * TILE, hi = lo + TILE < len ? lo + TILE : len;
		if (lanes < LANES)
			memset(w + lo, 0, (hi - lo) * sizeof(*w));
		for (size_t l = 0; l < lanes; l++)
			fill_lane(wd, l, x[l], n, pad, lo, hi);
		if (t == 0)
			steady_lanes(sec, &w[0], st);
		run_sections(sec, w, lo, hi, st, false);
	}
	/* Backward from the end, cropping into y as each tile is done. */
	steady_lanes(sec, &w[len - 1], st);
	for (size_t t = ntiles; t-- > 0;) {
		size_t lo = t * TILE, hi = lo + TILE < len ? lo + TILE : len;
		run_sections(sec, w, lo, hi, st, true);
		size_t a = lo > pad ? lo : pad, b = hi < pad + n ? hi : pad + n;
		for (size_t l = 0; l < lanes; l++)
			for (size_t i = a; i < b; i++)
				y[l][i - pad] = wd[i * LANES + l];
	}
}

struct worker {
	const wb_filtfilt *z;
	double *wd;
	const double *const *x;
	double *const *y;
	size_t nch, n, pad, first, step; /* groups first, first + step, ... */
};

static void *run_groups(void *p)
{
	const struct worker *k = p;
	for (size_t g = k->first; g * LANES < k->nch; g += k->step) {
		size_t c0 = g * LANES, lanes = k->nch - c0 < LANES ? k->nch - c0 : LANES;
		run_group(&k->z->sec, k->wd, k->x + c0, k->y + c0, lanes, k->n, k->pad);
	}
	return NULL;
}

int wb_filtfilt_run_multi(wb_filtfilt *z, const double *const *x, double *const *y, size_t nch,
                          size_t n)
{
	struct worker k[WB_FILTFILT_MAX_THREADS];
	pthread_t tid[WB_FILTFILT_MAX_THREADS];
	size_t groups = (nch + LANES - 1) / LANES, pad;
	unsigned nt = 1, started = 0;

	if (n == 0 || n > z->max_n || !x || !y)
		return -EINVAL;
	pad = n > z->padlen ? z->padlen : n - 1;
	if (z->threads > 1 && groups > 1)
		nt = groups < z->threads ? (unsigned)groups : z->threads;
	for (unsigned t = 0; t < nt; t++)
		k[t] = (struct worker){ z, t ? z->extra[t - 1] : z->work, x, y, nch, n, pad, t, nt };
	/* Workers for all but the first share; a worker that cannot start
	 * leaves its share to this thread. */
	for (unsigned t = 1; t < nt; t++) {
		if (pthread_create(&tid[t], NULL, run_groups, &k[t]) != 0)
			break;
		started = t;
	}
	if (started + 1 < nt) {
		/* Not every worker started: this thread takes the groups of
		 * those that did not, one worker's share at a time. */
		for (unsigned t = started + 1; t < nt; t++) {
			k[t].wd = z->work;
			run_groups(&k[t]);
		}
	}
	run_groups(&k[0]);
	for (unsigned t = 1; t <= started; t++)
		pthread_join(tid[t], NULL);
	return 0;
}

int wb_filtfilt_run(wb_filtfilt *z, const double *x, double *y, size_t n)
{
	return wb_filtfilt_run_multi(z, &x, &y, 1, n);
}

int wb_filtfilt_run_cyclic(wb_filtfilt *z, const double *x, double *y, size_t n, size_t period)
{
	wb_sosfilt s = { .sec = z->sec };
	size_t ext, len;
	double *w = z->work;

	if (period == 0 || n == 0 || n % period || n > z->max_n || !x || !y)
		return -EINVAL;
	if (z->settle > WB_FILTFILT_MAX_SETTLE)
		return -E2BIG;
	ext = (z->settle + period - 1) / period * period;
	len = n + 2 * ext;
	if (len > z->cap)
		return -EINVAL;

	/* ext is a whole number of periods, so the signal continues
	 * seamlessly into its copies on both sides. */
	for (size_t i = 0; i < len; i++)
		w[i] = x[(i + n - ext % n) % n];

	wb_sosfilt_reset_steady(&s, w[0]);
	wb_sosfilt_run(&s, w, w, len);
	for (size_t i = 0, j = len - 1; i < j; i++, j--) {
		double t = w[i];
		w[i] = w[j];
		w[j] = t;
	}
	wb_sosfilt_reset_steady(&s, w[0]);
	wb_sosfilt_run(&s, w, w, len);
	for (size_t i = 0; i < n; i++)
		y[i] = w[len - 1 - ext - i];
	return 0;
}
