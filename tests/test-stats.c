/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * Statistics: mean and sample standard deviation against long-double
 * references and invariants; Student's t quantile and distribution against
 * reference values (computed once, at test-writing time, with mpmath at
 * 40 digits; closed forms for df = 1, 2, 4), round trips, symmetry,
 * monotonicity and the normal limit; the 95 % confidence half-width; the
 * cycle metrics. Random cases come from a seeded generator: WB_SEED=<n>
 * replays a failure.
 */
#include <errno.h>
#include <float.h>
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

#include "stats.h"
#include "testutil.h"

/* A probability in (0, 1): half the time log-uniform in a tail down to
 * 1e-300, else uniform. */
static double random_p(void)
{
	double q = tu_below(2) ? pow(10.0, tu_uniform(-300.0, log10(0.5))) : tu_uniform(1e-9, 0.5);

	if (tu_below(2))
		return q;
	return q < 1e-15 ? 1.0 - 1e-15 : 1.0 - q;
}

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

static bool close_rel(double got, double want, double rel)
{
	return fabs(got - want) <= rel * fabs(want);
}

static double quantile(double p, double df)
{
	double t = (double)NAN;

	assert_int_equal(wb_stats_t_quantile(p, df, &t), 0);
	return t;
}

static double cdf(double t, double df)
{
	double p = (double)NAN;

	assert_int_equal(wb_stats_t_cdf(t, df, &p), 0);
	return p;
}

/*
 * The values the specification lists. Two of them, t(0.975, 9) and
 * t(0.995, 4), as first given (2.2621571627409915, 4.604094871415897) are
 * what SciPy 1.10's t.ppf returns, and that is off by 2.5e-11 and 1.4e-11:
 * mpmath at 40 digits, a quadrature of the density, and for df = 4 the
 * closed form all give the values below. The SciPy values are checked at
 * the accuracy SciPy has.
 */
static void test_t_known(void **state)
{
	const double z975 = 1.959963984540054;

	assert_true(close_rel(quantile(0.975, 1), 12.706204736174698, 1e-14));
	assert_true(close_rel(quantile(0.975, 2), 4.302652729749464, 1e-14));
	assert_true(close_rel(quantile(0.975, 9), 2.262157162798205, 1e-14));
	assert_true(close_rel(quantile(0.975, 30), 2.0422724563012373, 1e-14));
	assert_true(close_rel(quantile(0.995, 4), 4.604094871349992, 1e-14));
	assert_true(close_rel(quantile(0.975, 9), 2.2621571627409915, 1e-10));
	assert_true(close_rel(quantile(0.995, 4), 4.604094871415897, 1e-10));

	/* The median is 0 exactly; the lower quantiles mirror the upper. */
	for (double df = 1.0; df < 1e7; df *= 3.7)
		assert_true(quantile(0.5, df) == 0.0);
	assert_true(close_rel(quantile(0.025, 9), -2.262157162798205, 1e-14));
	assert_true(close_rel(quantile(0.005, 4), -4.604094871349992, 1e-14));

	/* Large df: the normal quantile, with the first Cornish-Fisher
         * term (z^3 + z) / (4 df) still visible at 1e12. */
	assert_true(close_rel(quantile(0.975, 1e15), z975, 1e-14));
	assert_true(
		close_rel(quantile(0.975, 1e12), z975 + (z975 * z975 * z975 + z975) / 4e12, 1e-14));
	assert_true(quantile(0.975, 1e12) > z975);
}

/* Reference quantiles: { p, df, t }, mpmath at 40 digits. */
static const double t_table[][3] = {
	{ 1e-300, 1.0, -3.1830988618379066e+299 },
	{ 1e-20, 1.0, -3.1830988618379067e+19 },
	{ 0.001, 1.0, -318.30883898555044 },
	{ 0.025, 1.0, -12.706204736174705 },
	{ 0.2, 1.0, -1.3763819204711734 },
	{ 0.4, 1.0, -0.32491969623290623 },
	{ 0.4999999, 1.0, -3.141592653680235e-07 },
	{ 0.75, 1.0, 1.0 },
	{ 0.975, 1.0, 12.706204736174694 },
	{ 0.999999, 1.0, 318309.88617359026 },
	{ 1e-300, 1.5, -5.219469427344636e+199 },
	{ 1e-20, 1.5, -11245005997832.137 },
	{ 0.001, 1.5, -52.18443000899265 },
	{ 0.025, 1.5, -6.0166631044279315 },
	{ 0.2, 1.5, -1.1533643782954686 },
	{ 0.4, 1.5, -0.3007453925697954 },
	{ 0.4999999, 1.5, -2.934832215485126e-07 },
	{ 0.75, 1.5, 0.8725946625415706 },
	{ 0.975, 1.5, 6.016663104427928 },
	{ 0.999999, 1.5, 5219.469324606886 },
	{ 1e-300, 2.0, -7.071067811865475e+149 },
	{ 1e-20, 2.0, -7071067811.865476 },
	{ 0.001, 2.0, -22.327124770119877 },
	{ 0.025, 2.0, -4.302652729749464 },
	{ 0.2, 2.0, -1.0606601717798212 },
	{ 0.4, 2.0, -0.2886751345948128 },
	{ 0.4999999, 2.0, -2.82842712482758e-07 },
	{ 0.75, 2.0, 0.816496580927726 },
	{ 0.975, 2.0, 4.302652729749462 },
	{ 0.999999, 2.0, 707.1057205157671 },
	{ 1e-300, 3.0, -1.033110836044653e+100 },
	{ 1e-20, 3.0, -4795275.720468973 },
	{ 0.001, 3.0, -10.214531852407386 },
	{ 0.025, 3.0, -3.1824463052837095 },
	{ 0.2, 3.0, -0.9784723123633043 },
	{ 0.4, 3.0, -0.27667066233268983 },
	{ 0.4999999, 3.0, -2.720699046429607e-07 },
	{ 0.75, 3.0, 0.7648923284043453 },
	{ 0.975, 3.0, 3.1824463052837086 },
	{ 0.999999, 3.0, 103.29946777942897 },
	{ 1e-300, 4.0, -1.3160740129524924e+75 },
	{ 1e-20, 4.0, -131607.4012825853 },
	{ 0.001, 4.0, -7.1731822197823085 },
	{ 0.025, 4.0, -2.7764451051977943 },
	{ 0.2, 4.0, -0.9409645772351811 },
	{ 0.4, 4.0, -0.27072229470759734 },
	{ 0.4999999, 4.0, -2.666666666743388e-07 },
	{ 0.75, 4.0, 0.7406970841126826 },
	{ 0.975, 4.0, 2.7764451051977934 },
	{ 0.999999, 4.0, 41.5778541501515 },
	{ 1e-300, 7.3, -2.580590591242658e+41 },
	{ 1e-20, 7.3, -1136.4586291033759 },
	{ 0.001, 7.3, -4.688865993538374 },
	{ 0.025, 7.3, -2.345066736547704 },
	{ 0.2, 7.3, -0.8936713571802269 },
	{ 0.4, 7.3, -0.26275680525071926 },
	{ 0.4999999, 7.3, -2.593686669414451e-07 },
	{ 0.75, 7.3, 0.7095730204569911 },
	{ 0.975, 7.3, 2.345066736547703 },
	{ 0.999999, 7.3, 13.493523060689595 },
	{ 1e-300, 9.0, -5.1494410746007657e+33 },
	{ 1e-20, 9.0, -398.69226035243577 },
	{ 0.001, 9.0, -4.296805662729918 },
	{ 0.025, 9.0, -2.2621571627982053 },
	{ 0.2, 9.0, -0.8834038596855345 },
	{ 0.4, 9.0, -0.26095533647391095 },
	{ 0.4999999, 9.0, -2.5770877237220146e-07 },
	{ 0.75, 9.0, 0.7027221467513264 },
	{ 0.975, 9.0, 2.262157162798205 },
	{ 0.999999, 9.0, 10.720160409872825 },
	{ 1e-300, 30.0, -50178575360.50508 },
	{ 1e-20, 30.0, -22.658878371940183 },
	{ 0.001, 30.0, -3.385184866829305 },
	{ 0.025, 30.0, -2.042272456301238 },
	{ 0.2, 30.0, -0.8537672614712976 },
	{ 0.4, 30.0, -0.2556053649519127 },
	{ 0.4999999, 30.0, -2.5276002261960695e-07 },
	{ 0.75, 30.0, 0.6827556933212926 },
	{ 0.975, 30.0, 2.0422724563012378 },
	{ 0.999999, 30.0, 5.871117120408623 },
	{ 1e-300, 100.0, -9682.734287069563 },
	{ 1e-20, 100.0, -11.694684673177003 },
	{ 0.001, 100.0, -3.173739493738783 },
	{ 0.025, 100.0, -1.9839715185235522 },
	{ 0.2, 100.0, -0.845230424491016 },
	{ 0.4, 100.0, -0.2540221824582278 },
	{ 0.4999999, 100.0, -2.512902580443267e-07 },
	{ 0.75, 100.0, 0.6769510430114715 },
	{ 0.975, 100.0, 1.9839715185235518 },
	{ 0.999999, 100.0, 5.048830877221447 },
	{ 1e-300, 1000.0, -54.291388553051746 },
	{ 1e-20, 1000.0, -9.467044815255925 },
	{ 0.001, 1000.0, -3.098402163912923 },
	{ 0.025, 1000.0, -1.9623390808264085 },
	{ 0.2, 1000.0, -0.8419808221624285 },
	{ 0.4, 1000.0, -0.2534145158394987 },
	{ 0.4999999, 1000.0, -2.5072550100059754e-07 },
	{ 0.75, 1000.0, 0.6747351646070094 },
	{ 0.975, 1000.0, 1.962339080826408 },
	{ 0.999999, 1000.0, 4.781608620452438 },
	{ 1e-300, 10000.0, -38.35638432100424 },
	{ 1e-20, 10000.0, -9.282474153254304 },
	{ 0.001, 10000.0, -3.091047516030612 },
	{ 0.025, 10000.0, -1.9602012398906263 },
	{ 0.2, 10000.0, -0.8416571791416527 },
	{ 0.4, 10000.0, -0.2533538434457268 },
	{ 0.4999999, 10000.0, -2.5066909411931973e-07 },
	{ 0.75, 10000.0, 0.6745142844835924 },
	{ 0.975, 10000.0, 1.960201239890626 },
	{ 0.999999, 10000.0, 4.756229685050958 },
	{ 1e-300, 1000000.0, -37.05982087277439 },
	{ 1e-20, 1000000.0, -9.262541065291659 },
	{ 0.001, 1000000.0, -3.09024045631652 },
	{ 0.025, 1000000.0, -1.959966356814107 },
	{ 0.2, 1000000.0, -0.841621593013984 },
	{ 0.4, 1000000.0, -0.2533471705378416 },
	{ 0.4999999, 1000000.0, -2.5066289013602534e-07 },
	{ 0.75, 1000000.0, 0.6744899955310873 },
	{ 0.975, 1000000.0, 1.9599663568141066 },
	{ 0.999999, 1000000.0, 4.7534523482738695 },
	{ 1e-300, 100000000.0, -37.047223509020284 },
	{ 1e-20, 100000000.0, -9.262342099516875 },
	{ 0.001, 100000000.0, -3.0902323876691056 },
	{ 0.025, 100000000.0, -1.9599640082627667 },
	{ 0.2, 100000000.0, -0.8416212371673234 },
	{ 0.4, 100000000.0, -0.25334710380982006 },
	{ 0.4999999, 100000000.0, -2.5066282809696773e-07 },
	{ 0.75, 100000000.0, 0.674489752649431 },
	{ 0.975, 100000000.0, 1.9599640082627665 },
	{ 0.999999, 100000000.0, 4.753424589210225 },
	{ 1e-300, 1000000000000.0, -37.047096312082125 },
	{ 1e-20, 1000000000000.0, -9.262340089999379 },
	{ 0.001, 1000000000000.0, -3.0902323061759636 },
	{ 0.025, 1000000000000.0, -1.9599639845424264 },
	{ 0.2, 1000000000000.0, -0.8416212335732736 },
	{ 0.4, 1000000000000.0, -0.25334710313586717 },
	{ 0.4999999, 1000000000000.0, -2.506628274703733e-07 },
	{ 0.75, 1000000000000.0, 0.6744897501963271 },
	{ 0.975, 1000000000000.0, 1.9599639845424262 },
	{ 0.999999, 1000000000000.0, 4.753424308845127 },
};

static void test_t_table(void **state)
{
	for (size_t i = 0; i < sizeof(t_table) / sizeof(t_table[0]); i++) {
		double p = t_table[i][0], df = t_table[i][1], want = t_table[i][2];
		double t = quantile(p, df);

		check(want == 0.0 ? t == 0.0 : close_rel(t, want, 1e-12),
		      "t(%.17g, %.17g) = %.17g, expected %.17g", p, df, t, want);
	}
}

/* Reference lower tails: { t, df, P(T <= -t) }, mpmath at 40 digits. */
static const double cdf_table[][3] = {
	{ 0.1, 1.0, 0.4682744825694464 },           { 1.0, 1.0, 0.25 },
	{ 2.0, 1.0, 0.14758361765043326 },          { 3.0, 1.0, 0.10241638234956672 },
	{ 5.0, 1.0, 0.06283295818900118 },          { 10.0, 1.0, 0.03172551743055357 },
	{ 100.0, 1.0, 0.003182992764908255 },       { 1000000.0, 1.0, 3.1830988618368455e-07 },
	{ 0.1, 2.0, 0.4647327192070701 },           { 1.0, 2.0, 0.2113248654051871 },
	{ 2.0, 2.0, 0.09175170953613698 },          { 3.0, 2.0, 0.04773298313335456 },
	{ 5.0, 2.0, 0.018874775675311862 },         { 10.0, 2.0, 0.004926228511662845 },
	{ 100.0, 2.0, 4.999250124978129e-05 },      { 1000000.0, 2.0, 4.9999999999925e-13 },
	{ 0.1, 5.0, 0.4621150705773302 },           { 1.0, 5.0, 0.1816087338245613 },
	{ 2.0, 5.0, 0.05096973941492918 },          { 3.0, 5.0, 0.015049623948731286 },
	{ 5.0, 5.0, 0.0020523579900266612 },        { 10.0, 5.0, 8.54737878714818e-05 },
	{ 100.0, 5.0, 9.480007112311813e-10 },      { 1000000.0, 5.0, 9.49016724546068e-30 },
	{ 0.1, 10.0, 0.46116035928220417 },         { 1.0, 10.0, 0.17044656615102993 },
	{ 2.0, 10.0, 0.03669401738537018 },         { 3.0, 10.0, 0.006671827511284789 },
	{ 5.0, 10.0, 0.0002686668013782263 },       { 10.0, 10.0, 7.947765877982059e-07 },
	{ 100.0, 10.0, 1.224844777709915e-16 },     { 1000000.0, 10.0, 1.2304687499436035e-56 },
	{ 0.1, 30.0, 0.4605048058951356 },          { 1.0, 30.0, 0.16265430771301495 },
	{ 2.0, 30.0, 0.02731252248149155 },         { 3.0, 30.0, 0.002694982032825973 },
	{ 5.0, 30.0, 1.1648342733503898e-05 },      { 10.0, 30.0, 2.2876257041148064e-11 },
	{ 100.0, 30.0, 9.923058983635125e-40 },     { 1000000.0, 30.0, 1.0364534648043777e-159 },
	{ 0.1, 100.0, 0.4602722655479256 },         { 1.0, 100.0, 0.1598620778920617 },
	{ 2.0, 100.0, 0.02410608936556684 },        { 3.0, 100.0, 0.0017039576716647248 },
	{ 5.0, 100.0, 1.2250867067519001e-06 },     { 10.0, 100.0, 4.9508444922970696e-17 },
	{ 100.0, 100.0, 2.4314972222697398e-102 },  { 0.1, 975.0, 0.46018244144748977 },
	{ 1.0, 975.0, 0.15877930965973414 },        { 2.0, 975.0, 0.022888637517777862 },
	{ 3.0, 975.0, 0.0013842181017273156 },      { 5.0, 975.0, 3.3978103862614237e-07 },
	{ 10.0, 975.0, 8.828630289416995e-23 },     { 0.1, 10000.0, 0.46017316501553746 },
	{ 1.0, 10000.0, 0.15866735216521458 },      { 2.0, 10000.0, 0.02276363033071772 },
	{ 3.0, 10000.0, 0.0013532240949988331 },    { 5.0, 10000.0, 2.9151633068313237e-07 },
	{ 10.0, 10000.0, 9.816403714331914e-24 },   { 0.1, 1000000.0, 0.46017217274602157 },
	{ 1.0, 1000000.0, 0.15865537491678908 },    { 2.0, 1000000.0, 0.022750266925659603 },
	{ 3.0, 1000000.0, 0.0013499312707108985 },  { 5.0, 1000000.0, 2.866998935445371e-07 },
	{ 10.0, 1000000.0, 7.639305384089125e-24 },
};

static void test_t_cdf_table(void **state)
{
	for (size_t i = 0; i < sizeof(cdf_table) / sizeof(cdf_table[0]); i++) {
		double t = cdf_table[i][0], df = cdf_table[i][1], want = cdf_table[i][2];
		double lo = cdf(-t, df), hi = cdf(t, df);

		check(close_rel(lo, want, 1e-12),
		      "P(T <= %.17g; %.17g) = %.17g, "
		      "expected %.17g",
		      -t, df, lo, want);
		check(close_rel(hi, 1.0 - want, 1e-15), "P(T <= %.17g; %.17g)", t, df);
	}
	for (double df = 1.0; df < 1e7; df *= 3.7) {
		assert_true(cdf(0.0, df) == 0.5);
		assert_true(cdf(HUGE_VAL, df) == 1.0);
		assert_true(cdf(-HUGE_VAL, df) == 0.0);
	}
}

/*
 * Closed forms, over random p down to 1e-300 from either end:
 *   df = 1: t = tan(pi (p - 1/2)) (as -1 / tan(pi q) in the tails),
 *   df = 2: t = (2p - 1) / sqrt(2 p (1 - p)),
 *   df = 4: t = 2 sqrt(cos(acos(sqrt(a)) / 3) / sqrt(a) - 1), a = 4 p (1 - p),
 * and the distribution functions 1/2 + atan(t) / pi and
 * 1/2 + t / (2 sqrt(2 + t^2)).
 */
static void test_t_closed_forms(void **state)
{
	tu_reseed();
	for (int i = 0; i < 2000; i++) {
		double p = random_p(), q = p < 0.5 ? p : 1.0 - p;
		double sign = p < 0.5 ? -1.0 : 1.0, t1, t2, b;

		t1 = q < 0.25 ? sign / tan(M_PI * q) : tan(M_PI * (p - 0.5));
		t2 = 2.0 * (p - 0.5) / sqrt(2.0 * p * (1.0 - p));
		check(close_rel(quantile(p, 1), t1, 1e-12),
		      "t(%.17g, 1) = %.17g, "
		      "expected %.17g",
		      p, quantile(p, 1), t1);
		check(close_rel(quantile(p, 2), t2, 1e-12),
		      "t(%.17g, 2) = %.17g, "
		      "expected %.17g",
		      p, quantile(p, 2), t2);
		if (q <= 0.25) {
			double a = 4.0 * q * (1.0 - q);
			double t4 = sign * 2.0 * sqrt(cos(acos(sqrt(a)) / 3.0) / sqrt(a) - 1.0);

			check(close_rel(quantile(p, 4), t4, 1e-12),
			      "t(%.17g, 4) = %.17g, expected %.17g", p, quantile(p, 4), t4);
		}

		/* Lower tails, t < 0, computed without cancellation. */
		t1 = -pow(10.0, tu_uniform(-3.0, 250.0));
		check(close_rel(cdf(t1, 1), atan(-1.0 / t1) / M_PI, 1e-12), "P(T <= %.17g; 1)", t1);
		t2 = -pow(10.0, tu_uniform(-3.0, 150.0));
		b = sqrt(2.0 + t2 * t2);
		check(close_rel(cdf(t2, 2), 1.0 / (b * (b - t2)), 1e-12), "P(T <= %.17g; 2)", t2);
	}
}

/* cdf(quantile(p)) = p relative to the smaller tail, for any df. */
static void test_t_round_trip(void **state)
{
	tu_reseed();
	for (int i = 0; i < 3000; i++) {
		double p = random_p(), df = pow(10.0, tu_uniform(0.0, 6.0));
		double t = quantile(p, df), back = cdf(t, df);
		double q = fmin(p, 1.0 - p);

		check(fabs(back - p) <= 1e-12 * q,
		      "df %.17g p %.17g: t %.17g, "
		      "back %.17g",
		      df, p, t, back);
		/* Symmetry: for p > 1/2, 1 - p is exact, and the two
                 * quantiles are exactly opposite. */
		if (p > 0.5)
			check(quantile(1.0 - p, df) == -t, "df %.17g p %.17g: asymmetric", df, p);
	}
}

static void test_t_monotone(void **state)
{
	const double z975 = 1.959963984540054;
	double prev;

	tu_reseed();
	for (int i = 0; i < 20; i++) {
		double df = pow(10.0, tu_uniform(0.0, 8.0));

		prev = -HUGE_VAL;
		for (double lp = -300.0; lp < -0.302; lp += 0.5) {
			double t = quantile(pow(10.0, lp), df);

			check(t > prev, "df %.17g: not increasing at 1e%.1f", df, lp);
			prev = t;
		}
		for (double p = 0.5; p < 1.0 - 1e-9; p = 0.5 * (p + 1.0)) {
			double t = quantile(p, df);

			check(t > prev || (p == 0.5 && t == 0.0 && prev < 0.0),
			      "df %.17g: not increasing at %.17g", df, p);
			prev = t;
		}
	}
	/* Heavier tails at fewer degrees of freedom, down to the normal. */
	prev = HUGE_VAL;
	for (double df = 1.0; df < 1e13; df *= 1.5) {
		double t = quantile(0.975, df);

		check(t < prev && t > z975, "df %.17g: %.17g", df, t);
		prev = t;
	}
}

static void test_t_invalid(void **state)
{
	double t = 42.0;
	const double bad_p[] = { 0.0, 1.0, -0.1, 1.1, (double)NAN, HUGE_VAL };
	const double bad_df[] = { 0.0, 0.5, 0.999, -1.0, (double)NAN, HUGE_VAL };

	for (size_t i = 0; i < sizeof(bad_p) / sizeof(bad_p[0]); i++)
		assert_int_equal(wb_stats_t_quantile(bad_p[i], 5.0, &t), -EINVAL);
	for (size_t i = 0; i < sizeof(bad_df) / sizeof(bad_df[0]); i++) {
		assert_int_equal(wb_stats_t_quantile(0.9, bad_df[i], &t), -EINVAL);
		assert_int_equal(wb_stats_t_cdf(1.0, bad_df[i], &t), -EINVAL);
	}
	assert_int_equal(wb_stats_t_cdf((double)NAN, 5.0, &t), -EINVAL);
	assert_int_equal(wb_stats_t_quantile(0.9, 5.0, NULL), -EINVAL);
	assert_int_equal(wb_stats_t_cdf(1.0, 5.0, NULL), -EINVAL);
	/* Beyond the largest double: 1 / (pi 1e-310) at df = 1. */
	assert_int_equal(wb_stats_t_quantile(1e-310, 1.0, &t), -ERANGE);
	assert_true(t == 42.0);
	/* Just inside. */
	assert_int_equal(wb_stats_t_quantile(1e-305, 1.0, &t), 0);
	assert_true(close_rel(t, -1.0 / (M_PI * 1e-305), 1e-12));
}

/* The median against counting: for random n (odd and even) and values
 * with ties, as many values lie below as above it; of an even n, the mean
 * of the middle two. */
static void test_median(void **state)
{
	static double x[1001], y[1001];

	tu_reseed();
	for (int c = 0; c < 300; c++) {
		size_t n = 1 + tu_below(1000), below = 0, above = 0;
		double med;

		for (size_t i = 0; i < n; i++)
			y[i] = x[i] = c % 3 ? tu_uniform(-1e3, 1e3) : (double)tu_below(5);
		assert_int_equal(wb_stats_median(x, n, &med), 0);
		for (size_t i = 1; i < n; i++)
			assert_true(x[i - 1] <= x[i]);
		for (size_t i = 0; i < n; i++) {
			below += y[i] < med;
			above += y[i] > med;
		}
		assert_true(below <= n / 2 && above <= n / 2);
		if (n % 2 == 0)
			assert_true(med == x[n / 2 - 1] + (x[n / 2] - x[n / 2 - 1]) / 2);
		else
			assert_true(med == x[n / 2]);
	}
	double one = 7, two[] = { 1, 4 }, nan[] = { 1, (double)NAN }, med = 0;
	assert_int_equal(wb_stats_median(&one, 1, &med), 0);
	assert_true(med == 7);
	assert_int_equal(wb_stats_median(two, 2, &med), 0);
	assert_true(med == 2.5);
	assert_int_equal(wb_stats_median(nan, 2, &med), -EINVAL);
	assert_int_equal(wb_stats_median(two, 0, &med), -EINVAL);
	assert_int_equal(wb_stats_median(NULL, 2, &med), -EINVAL);
}

static void test_mean_sd(void **state)
{
	const double four[] = { 1.0, 2.0, 3.0, 4.0 };
	static double x[1000], y[1000];
	double m, s, s2;

	assert_int_equal(wb_stats_mean(four, 4, &m), 0);
	assert_true(m == 2.5);
	assert_int_equal(wb_stats_sd(four, 4, &s), 0);
	assert_true(close_rel(s, sqrt(5.0 / 3.0), 1e-15));

	/*
         * Random data on a grid, x = mu + k 2^-b, |k| <= 2^20: every sum
         * is exact in double, so the mean must be the correctly rounded
         * sum / n, and integers give the exact variance,
         *   n (n - 1) var = (n sum k^2 - (sum k)^2) 2^-2b.
         * (No long double: valgrind computes it in double.)
         */
	tu_reseed();
	for (int c = 0; c < 200; c++) {
		size_t n = tu_int(2, 1000);
		int b = (int)tu_int(10, 32);
		double mu = round(tu_uniform(-1e3, 1e3) * 1024.0) / 1024.0;
		double scale = ldexp(1.0, -b), sum = 0.0, sd_ref;
		int64_t sk = 0, skk = 0;

		for (size_t i = 0; i < n; i++) {
			int64_t k = (int64_t)tu_below(2u << 20) - (1 << 20);

			x[i] = mu + (double)k * scale;
			sum += x[i];
			sk += k;
			skk += k * k;
		}
		sd_ref = sqrt((double)((int64_t)n * skk - sk * sk) /
		              ((double)n * (double)(n - 1))) *
		         scale;

		assert_int_equal(wb_stats_mean(x, n, &m), 0);
		assert_int_equal(wb_stats_sd(x, n, &s), 0);
		check(m == sum / (double)n, "case %d mean %.17g, expected %.17g", c, m,
		      sum / (double)n);
		check(close_rel(s, sd_ref, 1e-12),
		      "case %d sd %.17g, expected "
		      "%.17g",
		      c, s, sd_ref);

		/* Scaling by a power of two is exact. */
		for (size_t i = 0; i < n; i++)
			y[i] = 8.0 * x[i];
		assert_int_equal(wb_stats_sd(y, n, &s2), 0);
		check(s2 == 8.0 * s, "case %d: sd not scale-equivariant", c);
		/* A shift leaves the spread. */
		for (size_t i = 0; i < n; i++)
			y[i] = x[i] - mu;
		assert_int_equal(wb_stats_sd(y, n, &s2), 0);
		check(close_rel(s2, s, 1e-11), "case %d: sd not shift-invariant", c);
	}

	/* Constants: mean exact, no spread. */
	for (size_t i = 0; i < 1000; i++)
		x[i] = 0.1;
	assert_int_equal(wb_stats_mean(x, 1000, &m), 0);
	assert_true(m == 0.1);
	assert_int_equal(wb_stats_sd(x, 1000, &s), 0);
	assert_true(s <= 1e-17);

	/* One value: a mean, no sd. Nothing: neither. */
	m = s = 42.0;
	assert_int_equal(wb_stats_mean(four, 1, &m), 0);
	assert_true(m == 1.0);
	assert_int_equal(wb_stats_sd(four, 1, &s), -EINVAL);
	assert_int_equal(wb_stats_mean(four, 0, &m), -EINVAL);
	assert_int_equal(wb_stats_mean(NULL, 4, &m), -EINVAL);
	assert_int_equal(wb_stats_sd(NULL, 4, &s), -EINVAL);
	assert_int_equal(wb_stats_mean(four, 4, NULL), -EINVAL);
	assert_int_equal(wb_stats_sd(four, 4, NULL), -EINVAL);
	assert_true(m == 1.0 && s == 42.0);

	/* NaN propagates. */
	x[3] = (double)NAN;
	assert_int_equal(wb_stats_mean(x, 10, &m), 0);
	assert_int_equal(wb_stats_sd(x, 10, &s), 0);
	assert_true(isnan(m) && isnan(s));
}

/*
 * The specification's example: ten repetition means. Their sd is
 * 0.003207250402809844; the half-width with the exact t(0.975, 9) is
 * 0.0022943287248272182 (mpmath), where SciPy 1.10's t.ppf gives
 * 0.002294328724769191, 2.5e-11 low.
 */
static void test_ci95(void **state)
{
	const double rep[] = {
		0.2551506338994657,  0.2562356976923594,  0.25713477535621665, 0.25817833026116144,
		0.25958434848454004, 0.2605491716539469,  0.26112925229261036, 0.2620649931046411,
		0.26346383126653383, 0.26505598702272426,
	};
	static double x[200];
	double sd, ci, t;

	assert_int_equal(wb_stats_sd(rep, 10, &sd), 0);
	assert_true(close_rel(sd, 0.003207250402809844, 1e-12));
	assert_int_equal(wb_stats_ci95(rep, 10, &ci), 0);
	assert_true(close_rel(ci, 0.0022943287248272182, 1e-12));
	assert_true(close_rel(ci, 0.002294328724769191, 1e-10));

	/* Two values: t(0.975, 1) |a - b| / 2. */
	assert_int_equal(wb_stats_ci95(rep, 2, &ci), 0);
	assert_true(close_rel(ci, 12.706204736174698 * (rep[1] - rep[0]) / 2.0, 1e-12));

	/* Random: t(0.975, n - 1) sd / sqrt(n). */
	tu_reseed();
	for (int c = 0; c < 50; c++) {
		size_t n = tu_int(2, 200);

		for (size_t i = 0; i < n; i++)
			x[i] = tu_uniform(0.1, 0.4);
		assert_int_equal(wb_stats_sd(x, n, &sd), 0);
		assert_int_equal(wb_stats_t_quantile(0.975, (double)(n - 1), &t), 0);
		assert_int_equal(wb_stats_ci95(x, n, &ci), 0);
		check(close_rel(ci, t * sd / sqrt((double)n), 1e-15), "case %d", c);
	}

	/* One repetition: no interval. */
	ci = 42.0;
	assert_int_equal(wb_stats_ci95(rep, 1, &ci), -EINVAL);
	assert_int_equal(wb_stats_ci95(rep, 0, &ci), -EINVAL);
	assert_int_equal(wb_stats_ci95(NULL, 5, &ci), -EINVAL);
	assert_int_equal(wb_stats_ci95(rep, 5, NULL), -EINVAL);
	assert_true(ci == 42.0);
}

static void test_cycle_metrics(void **state)
{
	static double ens[2000], filt[2000];
	double reps[10];
	wb_cycle_metrics m, before;
	double want;

	tu_reseed();
	for (int c = 0; c < 30; c++) {
		size_t n = tu_int(1, 2000), r = tu_int(2, 10);
		double hi = -HUGE_VAL, lo = HUGE_VAL;

		for (size_t i = 0; i < n; i++) {
			ens[i] = tu_uniform(-0.1, 0.6);
			filt[i] = tu_uniform(-0.1, 0.6);
			hi = fmax(hi, filt[i]);
			lo = fmin(lo, filt[i]);
		}
		for (size_t i = 0; i < r; i++)
			reps[i] = tu_uniform(0.2, 0.3);
		assert_int_equal(wb_stats_cycle_metrics(ens, filt, n, reps, r, &m), 0);
		assert_int_equal(wb_stats_mean(ens, n, &want), 0);
		check(m.mean == want, "case %d mean", c);
		check(m.peak == hi && m.min == lo, "case %d peak/min", c);
		assert_int_equal(wb_stats_sd(reps, r, &want), 0);
		check(m.rep_sd == want, "case %d rep_sd", c);
		assert_int_equal(wb_stats_ci95(reps, r, &want), 0);
		check(m.ci95 == want, "case %d ci95", c);
	}

	/* One repetition: figures, but no spread or interval. */
	assert_int_equal(wb_stats_cycle_metrics(ens, filt, 10, reps, 1, &m), 0);
	assert_true(isfinite(m.mean) && isfinite(m.peak) && isfinite(m.min));
	assert_true(isnan(m.rep_sd) && isnan(m.ci95));

	/* A NaN in the filtered ensemble is not skipped. */
	filt[5] = (double)NAN;
	assert_int_equal(wb_stats_cycle_metrics(ens, filt, 10, reps, 3, &m), 0);
	assert_true(isnan(m.peak) && isnan(m.min));
	filt[0] = (double)NAN;
	assert_int_equal(wb_stats_cycle_metrics(ens, filt, 10, reps, 3, &m), 0);
	assert_true(isnan(m.peak) && isnan(m.min));

	/* Invalid: untouched. */
	memset(&before, 0x5a, sizeof(before));
	m = before;
	assert_int_equal(wb_stats_cycle_metrics(ens, filt, 0, reps, 3, &m), -EINVAL);
	assert_int_equal(wb_stats_cycle_metrics(ens, filt, 10, reps, 0, &m), -EINVAL);
	assert_int_equal(wb_stats_cycle_metrics(NULL, filt, 10, reps, 3, &m), -EINVAL);
	assert_int_equal(wb_stats_cycle_metrics(ens, NULL, 10, reps, 3, &m), -EINVAL);
	assert_int_equal(wb_stats_cycle_metrics(ens, filt, 10, NULL, 3, &m), -EINVAL);
	assert_int_equal(wb_stats_cycle_metrics(ens, filt, 10, reps, 3, NULL), -EINVAL);
	assert_memory_equal(&m, &before, sizeof(m));
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_t_known),       cmocka_unit_test(test_t_table),
		cmocka_unit_test(test_t_cdf_table),   cmocka_unit_test(test_t_closed_forms),
		cmocka_unit_test(test_t_round_trip),  cmocka_unit_test(test_t_monotone),
		cmocka_unit_test(test_t_invalid),     cmocka_unit_test(test_mean_sd),
		cmocka_unit_test(test_median),        cmocka_unit_test(test_ci95),
		cmocka_unit_test(test_cycle_metrics),
	};
	tu_seed();
	return cmocka_run_group_tests(tests, NULL, NULL);
}
