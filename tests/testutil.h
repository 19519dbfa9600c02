/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * Shared by the tests: a seeded generator whose seed can be set with
 * WB_SEED and is printed, so any failure can be replayed.
 */
#include <inttypes.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

static uint64_t tu_state;

static inline uint64_t tu_next(void)
{
	/* splitmix64 */
	uint64_t z = (tu_state += 0x9e3779b97f4a7c15u);
	z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9u;
	z = (z ^ (z >> 27)) * 0x94d049bb133111ebu;
	return z ^ (z >> 31);
}

static inline void tu_seed(void)
{
	const char *s = getenv("WB_SEED");
	tu_state = s ? strtoull(s, NULL, 0) : 20261212u;
	fprintf(stderr, "# WB_SEED=%" PRIu64 "\n", tu_state);
}

/* Uniform in [lo, hi). */
static inline double tu_uniform(double lo, double hi)
{
	return lo + (hi - lo) * (double)(tu_next() >> 11) * 0x1p-53;
}

/* Log-uniform in [lo, hi). */
static inline double tu_loguniform(double lo, double hi)
{
	return exp(tu_uniform(log(lo), log(hi)));
}

static inline unsigned tu_int(unsigned lo, unsigned hi)
{
	return lo + (unsigned)(tu_next() % (hi - lo + 1));
}

static inline double tu_gauss(void)
{
	double u = tu_uniform(0x1p-53, 1), v = tu_uniform(0, 1);
	return sqrt(-2 * log(u)) * cos(2 * M_PI * v);
}
