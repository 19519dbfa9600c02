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
#include <string.h>

static uint64_t tu_state, tu_seed_used;

/* splitmix64's step: its state advances by TU_GOLDEN a number. */
#define TU_GOLDEN UINT64_C(0x9e3779b97f4a7c15)

/*
 * splitmix64's output for the state z. Stateless, so threads can each run
 * a generator of their own: tu_mix(s += TU_GOLDEN) is tu_next() on s.
 */
static inline uint64_t tu_mix(uint64_t z)
{
	z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9u;
	z = (z ^ (z >> 27)) * 0x94d049bb133111ebu;
	return z ^ (z >> 31);
}

static inline uint64_t tu_next(void)
{
	return tu_mix(tu_state += TU_GOLDEN);
}

/*
 * A fixed seed, not read from WB_SEED nor printed: for programs whose data
 * need only be the same on every run, where a printed seed that nothing
 * can replay would only clutter the output (the benchmarks).
 */
static inline void tu_seed_fixed(uint64_t value)
{
	tu_seed_used = tu_state = value;
}

/* The seed from WB_SEED (unset or empty: the default), printed once. */
static inline void tu_seed(void)
{
	const char *s = getenv("WB_SEED");
	tu_seed_fixed(s && *s ? strtoull(s, NULL, 0) : 20261212u);
	fprintf(stderr, "# WB_SEED=%" PRIu64 "\n", tu_seed_used);
}

/*
 * The seed tu_seed() chose, for failure messages: a message that names it
 * (WB_SEED=<n>) can be replayed without the start of the log.
 */
static inline uint64_t tu_seed_value(void)
{
	return tu_seed_used;
}

/*
 * Back to the seed. A test that calls this first (or has it as its cmocka
 * setup) draws the same numbers whether it runs alone or after the others,
 * so a failure reproduces with that one test alone.
 */
static inline void tu_reseed(void)
{
	tu_state = tu_seed_used;
}

/*
 * tu_reseed() as a cmocka setup function, for tests that each start from
 * the seed: cmocka_unit_test_setup(test_x, tu_reseed_setup). Here once
 * rather than as a wrapper in every file that wants it.
 */
static inline int tu_reseed_setup(void **state)
{
	(void)state;
	tu_reseed();
	return 0;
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

/* Uniform in [0, 1). */
static inline double tu_unit(void)
{
	return (double)(tu_next() >> 11) * 0x1p-53;
}

/* Uniform in [0, n), n >= 1. */
static inline unsigned tu_below(unsigned n)
{
	return (unsigned)(tu_next() % n);
}

/* A finite double with uniformly random bits. */
static inline double tu_bits_double(void)
{
	for (;;) {
		uint64_t b = tu_next();
		double x;
		memcpy(&x, &b, sizeof(x));
		if (isfinite(x))
			return x;
	}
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
