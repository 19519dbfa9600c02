/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * lib/json: the one JSON encoder. Numbers are the shortest text that
 * reads back to the same double, strings escaped and valid UTF-8 whatever
 * they held, and everything it writes parses back (jansson) to the same
 * values, compact or pretty.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <cmocka.h>

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "json.h"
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

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_numbers),
		cmocka_unit_test(test_strings),
		cmocka_unit_test(test_pretty),
	};
	tu_seed();
	return cmocka_run_group_tests(tests, NULL, NULL);
}
