/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * The motor controller (lib/lock.c) against the simulated rig's motor
 * (lib/simrig.h: a lag, friction, the wing's load, a steady gain that is
 * not the nominal one, cycle-to-cycle jitter, trigger edges) over the
 * working range: 5-30 Hz, swings of 30-60 degrees, k 1-1.5, seeded. From
 * rest it must lock within 3 s or sixty cycles, whichever is more;
 * held there, the crank must stay within the tolerance over the next two
 * seconds (the measurement window). Without a drive it only watches.
 * WB_LOCK_TRACE=1 prints every edge (time, cycle Hz, drive, locked),
 * WB_LOCK_TIMES=1 each lock time (s, Hz, swing, k).
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "lock.h"
#include "simrig.h"
#include "testutil.h"

#define RATE 2000.0
#define CHUNK 20

/* A rising-edge finder over chunks, as filters/edges.c finds them. */
struct edges {
	bool high, have;
	double prev;
	uint64_t idx;
};

/* Runs the rig for seconds, the controller (when l) steering it; returns
 * the first frame at which it was locked (0: never), and the mean crank
 * frequency from from_s on in *ret_mean_hz. */
static uint64_t run(wb_simrig *s, wb_lock *l, bool steer, struct edges *ed, double seconds,
                    double from_s, double *ret_mean_hz)
{
	static double frames[CHUNK * WB_SIMRIG_CHANNELS];
	uint64_t end = ed->idx + (uint64_t)(seconds * RATE), locked_at = 0;
	uint64_t from = ed->idx + (uint64_t)(from_s * RATE);
	double first = -1, last = -1;
	unsigned cycles = 0;

	while (ed->idx < end) {
		assert_int_equal(wb_simrig_generate(s, frames, NULL, CHUNK), 0);
		for (int i = 0; i < CHUNK; i++, ed->idx++) {
			double v = frames[i * WB_SIMRIG_CHANNELS + WB_SIMRIG_TRIGGER];
			if (ed->have && !ed->high && v >= 2.5) {
				double pos = (double)ed->idx - 1 +
				             (2.5 - ed->prev) / (v - ed->prev);
				if (l) {
					double d = wb_lock_edge(l, pos);
					if (getenv("WB_LOCK_TRACE"))
						print_message("%.3f %.4f %.4f %d\n", ed->idx / RATE,
						              wb_lock_freq_hz(l), d,
						              wb_lock_locked(l));
					if (steer)
						assert_int_equal(wb_simrig_set_drive(s, d), 0);
					if (!locked_at && wb_lock_locked(l))
						locked_at = ed->idx;
				}
				if (ed->idx >= from) {
					if (first < 0)
						first = pos;
					else
						cycles++;
					last = pos;
				}
			}
			if (ed->have && ed->high && v < 2.0)
				ed->high = false;
			else if (v >= 2.5)
				ed->high = true;
			ed->prev = v;
			ed->have = true;
		}
	}
	*ret_mean_hz = cycles ? RATE * cycles / (last - first) : 0;
	return locked_at;
}

static void test_locks(void **state)
{
	tu_reseed();
	for (int c = 0; c < 40; c++) {
		double f = c == 0 ? 20 : tu_uniform(5, 30);
		struct wb_simrig_config cfg = {
			.rate_hz = RATE,
			.amplitude_deg = c == 0 ? 45 : tu_uniform(30, 60),
			.k = c == 0 ? 1.282 : tu_uniform(1.0, 1.5),
			.seed = tu_next(),
		};
		wb_error e;
		wb_simrig *s = wb_simrig_new(&cfg, &e);
		if (!s)
			continue; /* no mechanism for that swing and k */
		struct wb_lock_config lc = { .rate_hz = RATE,
			                     .freq_hz = f,
			                     .volts_per_hz = 0.2,
			                     .max_v = 12,
			                     .driven = true };
		wb_lock *l = wb_lock_new(&lc, &e);
		assert_non_null(l);
		struct edges ed = { 0 };
		double mean;
		/* The tare, motor off; then on. */
		run(s, NULL, false, &ed, 0.3, 0, &mean);
		uint64_t on = ed.idx;
		assert_int_equal(wb_simrig_set_drive(s, wb_lock_start(l)), 0);
		double limit = fmax(3.0, 60 / f);
		uint64_t at = run(s, l, true, &ed, limit, 0, &mean);
		if (!at)
			fail_msg("case %d: %.3f Hz, swing %.1f, k %.3f: not locked within %.2f s "
			         "(last cycle %.4f Hz, drive %.4f V)",
			         c, f, cfg.amplitude_deg, cfg.k, limit, wb_lock_freq_hz(l),
			         wb_lock_drive_v(l));
		if (getenv("WB_LOCK_TIMES"))
			print_message("T %.3f %.3f %.1f %.3f\n", (double)(at - on) / RATE, f,
			              cfg.amplitude_deg, cfg.k);
		/* Held: the measurement window. */
		run(s, l, true, &ed, 2.0, 0, &mean);
		if (fabs(mean - f) > WB_LOCK_TOLERANCE * f)
			fail_msg("case %d: %.3f Hz, swing %.1f, k %.3f: locked after %.3f s, then "
			         "%.4f Hz held (drive %.4f V)",
			         c, f, cfg.amplitude_deg, cfg.k, (double)(at - on) / RATE, mean,
			         wb_lock_drive_v(l));
		wb_lock_free(l);
		wb_simrig_free(s);
	}
}

/* Without a drive it sets nothing and locks once the crank is there. */
static void test_undriven(void **state)
{
	struct wb_simrig_config cfg = { .rate_hz = RATE, .seed = 3 };
	struct wb_simrig_truth st;
	wb_simrig *s = wb_simrig_new(&cfg, NULL);
	struct wb_lock_config lc = { .rate_hz = RATE, .freq_hz = 20, .tolerance = 0.1 };
	wb_lock *l = wb_lock_new(&lc, NULL);
	struct edges ed = { 0 };
	double mean;

	assert_non_null(s);
	assert_non_null(l);
	assert_true(wb_lock_start(l) == 0);
	assert_int_equal(wb_simrig_steady_truth(&cfg, 20, &st, NULL), 0);
	assert_int_equal(wb_simrig_set_drive(s, st.mean_drive_v), 0);
	/* The technician's drive; the controller only watches. */
	uint64_t at = run(s, l, false, &ed, 3.0, 0, &mean);
	assert_true(at > 0);
	assert_true(wb_lock_drive_v(l) == 0);
	wb_lock_free(l);
	wb_simrig_free(s);
}

static void test_bad(void **state)
{
	wb_error e;
	struct wb_lock_config good = {
		.rate_hz = RATE, .freq_hz = 20, .volts_per_hz = 0.2, .max_v = 10, .driven = true
	};
	struct wb_lock_config c;

	c = good;
	c.rate_hz = 0;
	assert_null(wb_lock_new(&c, &e));
	assert_string_equal(e.field, "rate_hz");
	c = good;
	c.freq_hz = RATE / 4;
	assert_null(wb_lock_new(&c, &e));
	assert_string_equal(e.field, "freq_hz");
	c = good;
	c.volts_per_hz = (double)NAN;
	assert_null(wb_lock_new(&c, &e));
	c = good;
	c.tolerance = 0.5;
	assert_null(wb_lock_new(&c, &e));
	wb_lock *l = wb_lock_new(&good, &e);
	assert_non_null(l);
	/* The drive never goes past the limit. */
	assert_true(wb_lock_start(l) <= 10);
	wb_lock_free(l);
	assert_null(wb_lock_free(NULL));
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_locks),
		cmocka_unit_test(test_undriven),
		cmocka_unit_test(test_bad),
	};
	tu_seed();
	return cmocka_run_group_tests(tests, NULL, NULL);
}
