/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * lib/json: the one JSON encoder. Numbers are the shortest text that
 * reads back to the same double, strings escaped and valid UTF-8 whatever
 * they held, and everything it writes parses back (jansson) to the same
 * values, compact or pretty. lib/results-json's decoder gives back, bit
 * for bit, the results it encoded.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <cmocka.h>

#include <errno.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "json.h"
#include "results-json.h"
#include "testutil.h"

static char *encode(const json_t *j, unsigned flags)
{
	char *s = wb_json_encode(j, flags, NULL);
	assert_non_null(s);
	return s;
}

static void test_numbers(void **state)
{
	json_t *a = json_pack("[f,f,f,f,i,f]", 0.8, 0.1 + 0.2, -0.0, 1e-300, 42, 2.5e21);
	char *s;

	(void)state;
	json_array_append_new(a, wb_json_real((double)NAN));
	json_array_append_new(a, wb_json_real(HUGE_VAL));
	json_array_append_new(a, json_real(1.0)); /* jansson's own real */
	s = encode(a, 0);
	assert_string_equal(s, "[0.8,0.30000000000000004,-0,1e-300,42,2.5e+21,null,null,1]");
	free(s);
	json_decref(a);

	/* Random doubles read back bit for bit through jansson's parser. */
	for (int i = 0; i < 20000; i++) {
		double x = tu_bits_double();
		json_t *v = json_pack("[f]", x), *back;
		s = encode(v, 0);
		back = json_loads(s, JSON_DECODE_ANY, NULL);
		assert_non_null(back);
		double y = json_number_value(json_array_get(back, 0));
		if (memcmp(&x, &y, sizeof(x)) != 0)
			fail_msg("%a wrote %s, read back %a", x, s, y);
		free(s);
		json_decref(v);
		json_decref(back);
	}
}

static void test_strings(void **state)
{
	json_t *o = json_object();
	char *s;

	(void)state;
	json_object_set_new(o, "q", json_string("say \"hi\"\\\n\t\x01\x7f"));
	json_object_set_new(o, "bad",
	                    wb_json_text("caf\xe9 \xc3\xa9 \xed\xa0\x80 \xf4\x90\x80\x80"));
	json_object_set_new(o, "none", wb_json_text(NULL));
	json_object_set_new(o, "id", wb_json_id(0));
	json_object_set_new(o, "id2", wb_json_id(7));
	s = encode(o, 0);
	assert_string_equal(s,
	                    "{\"q\":\"say \\\"hi\\\"\\\\\\n\\t\\u0001\\u007f\","
	                    "\"bad\":\"caf\xef\xbf\xbd \xc3\xa9 \xef\xbf\xbd\xef\xbf\xbd\xef\xbf\xbd"
	                    " \xef\xbf\xbd\xef\xbf\xbd\xef\xbf\xbd\xef\xbf\xbd\","
	                    "\"none\":null,\"id\":null,\"id2\":7}");
	/* what it wrote is JSON, with the same strings */
	json_t *back = json_loads(s, 0, NULL);
	assert_non_null(back);
	assert_string_equal(json_string_value(json_object_get(back, "q")),
	                    "say \"hi\"\\\n\t\x01\x7f");
	json_decref(back);
	free(s);
	json_decref(o);
}

static void test_pretty(void **state)
{
	json_t *o = json_pack("{s:[i,i], s:{}, s:[], s:{s:b}}", "a", 1, 2, "e", "f", "g", "h", 1);
	char *s;

	(void)state;
	s = encode(o, WB_JSON_PRETTY);
	assert_string_equal(s, "{\n \"a\": [\n  1,\n  2\n ],\n \"e\": {},\n \"f\": [],\n"
	                       " \"g\": {\n  \"h\": true\n }\n}\n");
	free(s);
	s = encode(o, 0);
	assert_string_equal(s, "{\"a\":[1,2],\"e\":{},\"f\":[],\"g\":{\"h\":true}}");
	free(s);
	json_decref(o);
	assert_null(wb_json_encode(NULL, 0, NULL));
	assert_int_equal(errno, EINVAL);
	assert_int_equal(wb_json_write(stdout, NULL, 0), -EINVAL);
}

/* A double, now and then NaN (null in JSON). */
static double value(void)
{
	return tu_int(0, 9) == 0 ? (double)NAN : tu_uniform(-1, 1) * pow(10, tu_uniform(-6, 3));
}

static bool same(double a, double b)
{
	return (isnan(a) && isnan(b)) || a == b;
}

/* wb_result_json(), as text and back, decoded: the same numbers. */
static void test_result_roundtrip(void **state)
{
	for (int c = 0; c < 200; c++) {
		size_t reps = (size_t)tu_int(1, 12);
		double means[12];
		struct wb_rep_result rr[12];
		struct wb_result r = {
			.cycles = (size_t)tu_int(1, 500),
			.samples_per_cycle = (size_t)tu_int(8, 4096),
			.reps = reps,
			.freq_hz = tu_uniform(1, 60),
			.order = (unsigned)tu_int(1, 16),
			.atten_db = tu_uniform(10, 120),
			.stopband_hz = tu_uniform(10, 900),
			.ensemble_rate_hz = tu_uniform(100, 1e5),
			.rep_mean_lift_n = means,
			.rep = c % 2 ? rr : NULL,
		};
		double *metrics[] = { &r.mean_lift_n,
			              &r.peak_lift_n,
			              &r.min_lift_n,
			              &r.rep_sd_n,
			              &r.ci95_n,
			              &r.mean_power_w,
			              &r.energy_per_cycle_j,
			              &r.lift_per_watt,
			              &r.power_loading_g_per_w,
			              &r.peak_lift_ci95_n,
			              &r.lift_per_watt_ci95,
			              &r.power_loading_ci95_g_per_w };
		for (size_t m = 0; m < sizeof(metrics) / sizeof(metrics[0]); m++)
			*metrics[m] = value();
		for (size_t i = 0; i < reps; i++) {
			means[i] = value();
			rr[i] = (struct wb_rep_result){ .edges = (size_t)tu_int(0, 999),
				                        .cycles = (size_t)tu_int(0, 999),
				                        .freq_hz = value(),
				                        .mean_lift_n = value(),
				                        .saturated_samples = (size_t)tu_int(0, 9) };
			for (int g = 0; g < WB_GAUGES; g++)
				rr[i].bias_v[g] = tu_uniform(-1, 1);
		}
		json_t *j = wb_result_json(&r);
		char *text = encode(j, 0);
		json_t *back = json_loads(text, JSON_ALLOW_NUL, NULL);
		struct wb_result_decoded d;
		wb_error e;
		assert_non_null(back);
		if (wb_result_json_decode(back, &d, &e) < 0)
			fail_msg("case %d: %s: %s", c, e.field, e.message);
		for (size_t m = 0; m < sizeof(metrics) / sizeof(metrics[0]); m++) {
			const double *got =
				(const double *)((const char *)&d.result +
			                         ((const char *)metrics[m] - (const char *)&r));
			assert_true(same(*got, *metrics[m]));
		}
		assert_int_equal(d.result.reps, reps);
		assert_int_equal(d.result.cycles, r.cycles);
		assert_int_equal(d.result.samples_per_cycle, r.samples_per_cycle);
		assert_int_equal(d.result.order, r.order);
		assert_true(d.result.freq_hz == r.freq_hz && d.result.atten_db == r.atten_db &&
		            d.result.stopband_hz == r.stopband_hz &&
		            d.result.ensemble_rate_hz == r.ensemble_rate_hz);
		assert_true(d.settings.order == r.order && d.settings.cutoff_hz == 0 &&
		            d.settings.cutoff_mult == r.stopband_hz / r.freq_hz);
		for (size_t i = 0; i < reps; i++) {
			assert_true(same(d.result.rep_mean_lift_n[i], means[i]));
			if (!r.rep)
				continue;
			assert_non_null(d.result.rep);
			assert_memory_equal(d.rep[i].bias_v, rr[i].bias_v, sizeof(rr[i].bias_v));
			assert_true(d.rep[i].edges == rr[i].edges &&
			            d.rep[i].cycles == rr[i].cycles &&
			            same(d.rep[i].freq_hz, rr[i].freq_hz) &&
			            same(d.rep[i].mean_lift_n, rr[i].mean_lift_n) &&
			            d.rep[i].saturated_samples == rr[i].saturated_samples);
		}
		if (!r.rep)
			assert_null(d.result.rep);
		wb_result_decoded_clear(&d);
		json_decref(back);
		free(text);
		json_decref(j);
	}
}

/* What is not a result is refused, naming the field. */
static void test_result_bad(void **state)
{
	static const struct {
		const char *json, *field;
	} cases[] = {
		{ "[]", "results" },
		{ "{}", "mean_lift_n" },
		{ "{\"mean_lift_n\": \"0.3\"}", "mean_lift_n" },
	};
	const char *good = "{\"mean_lift_n\":0.26,\"peak_lift_n\":1.6,\"min_lift_n\":-0.7,"
			   "\"rep_sd_n\":null,\"ci95_n\":null,\"mean_power_w\":0.59,"
			   "\"energy_per_cycle_j\":0.03,\"lift_per_watt\":0.44,"
			   "\"power_loading_g_per_w\":44.8,\"peak_lift_ci95_n\":null,"
			   "\"lift_per_watt_ci95\":null,\"power_loading_ci95_g_per_w\":null,"
			   "\"rep_mean_lift_n\":[0.26],\"cycles\":39,\"samples_per_cycle\":100,"
			   "\"freq_hz\":20,\"filter\":{\"kind\":\"cheby2-zero-phase-cyclic\","
			   "\"order\":4,\"atten_db\":40,\"cutoff_mult\":8,\"stopband_hz\":160}";
	static const struct {
		const char *tail, *field;
	} tails[] = {
		{ "}", NULL },
		{ ",\"repetitions\":[]}", "repetitions" },
		{ ",\"repetitions\":[{\"bias_v\":[0,0,0,0,0]}]}", "bias_v" },
		{ ",\"repetitions\":[{\"bias_v\":[0,0,0,0,0,0],\"edges\":-1}]}", "edges" },
	};
	struct wb_result_decoded d;
	wb_error e;
	char buf[2048];

	for (size_t i = 0; i < sizeof(cases) / sizeof(cases[0]); i++) {
		json_t *j = json_loads(cases[i].json, 0, NULL);
		assert_int_equal(wb_result_json_decode(j, &d, &e), -EBADMSG);
		assert_string_equal(e.field, cases[i].field);
		json_decref(j);
	}
	for (size_t i = 0; i < sizeof(tails) / sizeof(tails[0]); i++) {
		snprintf(buf, sizeof(buf), "%s%s", good, tails[i].tail);
		json_t *j = json_loads(buf, 0, NULL);
		assert_non_null(j);
		int r = wb_result_json_decode(j, &d, &e);
		if (!tails[i].field) {
			/* A stored analysis's: no rate, the multiple as asked. */
			assert_int_equal(r, 0);
			assert_true(d.result.ensemble_rate_hz == 2000 &&
			            d.settings.cutoff_mult == 8 && isnan(d.result.ci95_n) &&
			            !d.result.rep);
			wb_result_decoded_clear(&d);
		} else {
			assert_int_equal(r, -EBADMSG);
			assert_string_equal(e.field, tails[i].field);
		}
		json_decref(j);
	}
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_result_roundtrip), cmocka_unit_test(test_result_bad),
		cmocka_unit_test(test_numbers),          cmocka_unit_test(test_strings),
		cmocka_unit_test(test_pretty),
	};
	tu_seed();
	return cmocka_run_group_tests(tests, NULL, NULL);
}
