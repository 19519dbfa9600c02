/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * The live view's single-precision filter (liquid-dsp) runs the same
 * design as the double-precision analysis: outputs agree to what single
 * precision allows, block and step agree, reset restarts.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <errno.h>
#include <math.h>
#include <string.h>

#include "cheby2.h"
#include "live.h"
#include "sosfilt.h"
#include "testutil.h"

enum { N = 6000 };

static void test_live_matches_double(void **state)
{
	static double xd[N], yd[N];
	static float xf[N], yf[N];
	double worst = 0;

	for (int c = 0; c < 100; c++) {
		/* Float coefficients and state: display-grade, within 3 % of the
		 * peak for edges from 0.01 of the rate (measured: up to 1.7 % at order 2,
		 * As 79 dB, edge 0.015 of the rate; 1e-4 at moderate edges). */
		wb_cheby2 *f = wb_cheby2_new(tu_int(1, 10), tu_uniform(20, 80),
		                             2000 * tu_loguniform(0.01, 0.45), 2000);
		wb_sosfilt *s = wb_sosfilt_new(f);
		wb_live *l = wb_live_new(f);
		assert_non_null(l);
		for (size_t i = 0; i < N; i++) {
			xf[i] = (float)(tu_gauss() + 0.5 * sin(i * 0.01));
			xd[i] = (double)xf[i];
		}
		wb_sosfilt_run(s, xd, yd, N);
		wb_live_run(l, xf, yf, N);
		double e = 0, m = 0;
		for (size_t i = 0; i < N; i++) {
			e = fmax(e, fabs((double)yf[i] - yd[i]));
			m = fmax(m, fabs(yd[i]));
		}
		worst = fmax(worst, e / m);
		if (e > 3e-2 * m)
			fail_msg("order %u As %g edge %g: live differs by %g of peak",
			         wb_cheby2_order(f), wb_cheby2_atten_db(f),
			         wb_cheby2_stopband_hz(f), e / m);
		wb_live_free(l);
		wb_sosfilt_free(s);
		wb_cheby2_free(f);
	}
	print_message("live (float) vs double: worst %.2e of peak\n", worst);
}

static void test_live_steps_and_reset(void **state)
{
	static float x[N], a[N], b[N];
	wb_cheby2 *f = wb_cheby2_new(4, 40, 160, 2000);
	wb_live *l = wb_live_new(f);

	for (size_t i = 0; i < N; i++)
		x[i] = (float)tu_gauss();
	wb_live_run(l, x, a, N);
	wb_live_reset(l);
	for (size_t i = 0; i < N; i++)
		b[i] = wb_live_step(l, x[i]);
	assert_memory_equal(a, b, sizeof(a));
	/* In place, after a reset, from the same zero state. */
	wb_live_reset(l);
	memcpy(b, x, sizeof(b));
	wb_live_run(l, b, b, N);
	assert_memory_equal(a, b, sizeof(a));
	wb_live_free(l);
	wb_cheby2_free(f);

	errno = 0;
	assert_null(wb_live_new(NULL));
	assert_int_equal(errno, EINVAL);
	assert_null(wb_live_free(NULL));
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_live_matches_double),
		cmocka_unit_test(test_live_steps_and_reset),
	};
	tu_seed();
	return cmocka_run_group_tests(tests, NULL, NULL);
}
