/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * Chebyshev II design against its specification over the working range
 * (orders 1-10, As 20-80 dB, edge 0.001-0.45 of the rate): unit DC gain,
 * -As exactly at the edge, at least As from the edge to Nyquist, a
 * monotonic pass-band, stable poles; and liquid-dsp's independent design
 * of the same specification as a cross-check.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <errno.h>
#include <math.h>

#include "cheby2.h"
#include "live.h"
#include "testutil.h"

#define CASES 400

static void test_invalid(void **state)
{
	struct {
		unsigned order;
		double as, fc, fs;
		enum wb_cheby2_param culprit;
	} bad[] = {
		{ 0, 40, 100, 2000, WB_CHEBY2_ORDER },
		{ 17, 40, 100, 2000, WB_CHEBY2_ORDER },
		{ 4, 0, 100, 2000, WB_CHEBY2_ATTEN },
		{ 4, -3, 100, 2000, WB_CHEBY2_ATTEN },
		{ 4, (double)NAN, 100, 2000, WB_CHEBY2_ATTEN },
		{ 4, HUGE_VAL, 100, 2000, WB_CHEBY2_ATTEN },
		{ 4, 40, 0, 2000, WB_CHEBY2_STOPBAND },
		{ 4, 40, -5, 2000, WB_CHEBY2_STOPBAND },
		{ 4, 40, 1000, 2000, WB_CHEBY2_STOPBAND },
		{ 4, 40, 1500, 2000, WB_CHEBY2_STOPBAND },
		{ 4, 40, (double)NAN, 2000, WB_CHEBY2_STOPBAND },
		{ 4, 40, 100, 0, WB_CHEBY2_RATE },
		{ 4, 40, 100, -2000, WB_CHEBY2_RATE },
		{ 4, 40, 100, HUGE_VAL, WB_CHEBY2_RATE },
		{ 4, 5000, 100, 2000, WB_CHEBY2_ATTEN },
		{ 0, 0, 0, 0, WB_CHEBY2_ORDER },
		{ 4, 0, 100, (double)NAN, WB_CHEBY2_ATTEN },
		{ 4, 40, (double)NAN, (double)NAN, WB_CHEBY2_RATE },
	};
	for (size_t i = 0; i < sizeof(bad) / sizeof(bad[0]); i++) {
		enum wb_cheby2_param param = 0;
		const char *why = NULL;
		assert_int_equal(wb_cheby2_check(bad[i].order, bad[i].as, bad[i].fc, bad[i].fs,
		                                 &param, &why),
		                 -EINVAL);
		assert_int_equal(param, bad[i].culprit);
		assert_non_null(why);
		assert_non_null(wb_cheby2_param_name(param));
		errno = 0;
		assert_null(wb_cheby2_new(bad[i].order, bad[i].as, bad[i].fc, bad[i].fs));
		assert_int_equal(errno, EINVAL);
	}
	assert_int_equal(wb_cheby2_check(16, 40, 100, 2000, NULL, NULL), 0);
	assert_int_equal(wb_cheby2_check(1, 0.5, 999.9, 2000, NULL, NULL), 0);
	assert_string_equal(wb_cheby2_param_name(WB_CHEBY2_STOPBAND), "stopband_hz");
	assert_null(wb_cheby2_param_name(0));
	assert_null(wb_cheby2_free(NULL));
}

static void check_spec(unsigned n, double as, double fc, double fs)
{
	wb_cheby2 *f = wb_cheby2_new(n, as, fc, fs);
	const double *sos;

	if (!f)
		fail_msg("order %u As %g edge %g rate %g: not designed", n, as, fc, fs);
	assert_int_equal(wb_cheby2_sections(f), (n + 1) / 2);
	sos = wb_cheby2_sos(f);
	for (unsigned s = 0; s < wb_cheby2_sections(f); s++) {
		/* Stable sections: |a2| < 1 and |a1| < 1 + a2. */
		assert_true(sos[6 * s + 3] == 1);
		assert_true(fabs(sos[6 * s + 5]) < 1);
		assert_true(fabs(sos[6 * s + 4]) < 1 + sos[6 * s + 5]);
	}

	double dc = wb_cheby2_response_db(f, 0);
	if (fabs(dc) > 1e-6)
		fail_msg("order %u As %g edge %g rate %g: DC gain %g dB", n, as, fc, fs, dc);
	double edge = wb_cheby2_response_db(f, fc);
	if (fabs(edge + as) > 1e-6 * as)
		fail_msg("order %u As %g edge %g rate %g: %.9f dB at the edge", n, as, fc, fs,
		         edge);

	/* From the edge to Nyquist never less than As. */
	for (int k = 0; k <= 4000; k++) {
		double hz = fc + (fs / 2 - fc) * k / 4000.0;
		double db = wb_cheby2_response_db(f, hz);
		if (db > -as + 1e-6 * as)
			fail_msg("order %u As %g edge %g rate %g: %.6f dB at %g Hz", n, as, fc, fs,
			         db, hz);
	}
	/* Monotonic from DC to the edge (no pass-band ripple in type II). */
	double prev = 1;
	for (int k = 0; k <= 1000; k++) {
		double db = wb_cheby2_response_db(f, fc * k / 1000.0);
		if (db > prev + 1e-6)
			fail_msg("order %u As %g edge %g: pass-band rises at %g Hz", n, as, fc,
			         fc * k / 1000.0);
		prev = db;
	}
	assert_true(wb_cheby2_settle_samples(f, 1e-12) > 0);
	wb_cheby2_free(f);
}

static void test_spec_sweep(void **state)
{
	static const double rates[] = { 500, 2000, 5000, 20000, 44100 };

	for (int i = 0; i < CASES; i++) {
		unsigned n = tu_int(1, 10);
		double as = tu_uniform(20, 80);
		double fs = rates[tu_int(0, 4)];
		double fc = fs * tu_loguniform(0.001, 0.45);
		check_spec(n, as, fc, fs);
	}
	/* The corners of the range, and the largest order. */
	for (unsigned n = 1; n <= 16; n++)
		for (int a = 0; a < 2; a++)
			for (int e = 0; e < 2; e++)
				check_spec(n, a ? 80 : 20, e ? 0.45 * 2000 : 0.001 * 2000, 2000);
}

/*
 * liquid-dsp designs the same specification independently, in single
 * precision. Its analog prototype is computed in float, so its poles sit
 * up to about 4e-4 (relative) from the exact ones: a frequency error, which
 * on the steep part of a high-order response is worth tenths of a dB. The
 * check is therefore a mask: liquid's response at f must lie between ours
 * at f (1 - 1e-3) and at f (1 + 1e-3), give or take 0.03 dB, over the
 * pass-band (above -3 dB) and at the edge. It holds where single precision
 * holds: edges from 0.01 of the rate, As 25 to 50 dB. Beyond, liquid's
 * float design loses its accuracy (measured here: 0.5 dB off at order 2,
 * edge 0.001 of the rate; its DC gain 0.02 dB off at order 2, edge 0.007;
 * 0.03 to 0.5 dB off in the pass-band at As 60 to 80 dB; 0.04 dB off at the
 * edge at order 1, As 20), which is why the
 * analysis designs in double.
 */
#define MASK_REL 1e-3
#define MASK_DB 3e-2

static void test_liquid_crosscheck(void **state)
{
	double hz[401], liq[401];

	for (int i = 0; i < CASES; i++) {
		unsigned n = tu_int(1, 10);
		double as = tu_uniform(25, 50);
		double fs = 2000;
		double fc = fs * tu_loguniform(0.01, 0.45);
		wb_cheby2 *f = wb_cheby2_new(n, as, fc, fs);
		assert_non_null(f);
		for (int k = 0; k < 400; k++)
			hz[k] = fc * k / 399.0;
		hz[400] = fc;
		assert_int_equal(wb_live_liquid_response_db(f, hz, liq, 401), 0);
		for (int k = 0; k < 401; k++) {
			if (k < 400 && wb_cheby2_response_db(f, hz[k]) < -3)
				continue;
			double hi = wb_cheby2_response_db(f, hz[k] * (1 - MASK_REL)) + MASK_DB;
			double lo = wb_cheby2_response_db(f, fmin(hz[k] * (1 + MASK_REL), fs / 2)) -
			            MASK_DB;
			if (liq[k] > hi || liq[k] < lo)
				fail_msg("order %u As %g edge %g: liquid-dsp %.5f dB at %g Hz, "
				         "outside [%.5f, %.5f]",
				         n, as, fc, liq[k], hz[k], lo, hi);
		}
		wb_cheby2_free(f);
	}
}

static void test_liquid_bad_frequency(void **state)
{
	wb_cheby2 *f = wb_cheby2_new(4, 40, 160, 2000);
	double hz = 1001, db;
	assert_int_equal(wb_live_liquid_response_db(f, &hz, &db, 1), -EINVAL);
	hz = (double)NAN;
	assert_int_equal(wb_live_liquid_response_db(f, &hz, &db, 1), -EINVAL);
	wb_cheby2_free(f);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_invalid),
		cmocka_unit_test(test_spec_sweep),
		cmocka_unit_test(test_liquid_crosscheck),
		cmocka_unit_test(test_liquid_bad_frequency),
	};
	tu_seed();
	return cmocka_run_group_tests(tests, NULL, NULL);
}
