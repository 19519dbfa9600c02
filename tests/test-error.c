/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * lib/basic/error: the one error type: what it holds, how it reads as one
 * line, its kinds, and that printing it never lets a control byte reach
 * the terminal.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <cmocka.h>

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "error.h"

static void test_set_and_format(void **state)
{
	wb_error e;
	char buf[512];

	(void)state;
	errno = 0;
	assert_int_equal(wb_error_set(&e, EBADMSG, "rig.ini", 14, "run.tare_s",
	                              "expected a number above 0 s, got \"%s\"", "-1"),
	                 -EBADMSG);
	assert_int_equal(errno, EBADMSG);
	assert_int_equal(e.kind, WB_ERROR_INPUT);
	assert_int_equal(e.code, EBADMSG);
	wb_error_format(&e, buf, sizeof(buf));
	assert_string_equal(buf, "rig.ini:14: run.tare_s: expected a number above 0 s, got \"-1\"");

	/* The parts that are not there are left out. */
	wb_error_set(&e, EBADMSG, "FT90017.cal", 0, NULL, "empty file");
	wb_error_format(&e, buf, sizeof(buf));
	assert_string_equal(buf, "FT90017.cal: empty file");
	wb_error_set(&e, EINVAL, NULL, 0, "--freq", "expected a frequency above 0 Hz");
	wb_error_format(&e, buf, sizeof(buf));
	assert_string_equal(buf, "--freq: expected a frequency above 0 Hz");
	wb_error_set(&e, EINVAL, NULL, 3, NULL, "empty line");
	wb_error_format(&e, buf, sizeof(buf));
	assert_string_equal(buf, "line 3: empty line");
	wb_error_set(&e, ENOMEM, NULL, 0, NULL, "out of memory");
	wb_error_format(&e, buf, sizeof(buf));
	assert_string_equal(buf, "out of memory");

	/* Never filled: says so rather than printing garbage. */
	memset(&e, 0, sizeof(e));
	wb_error_format(&e, buf, sizeof(buf));
	assert_string_equal(buf, "unknown error");

	/* NULL is fine for who does not want to know. */
	assert_int_equal(wb_error_set(NULL, ENOENT, "x", 0, NULL, "gone"), -ENOENT);
	assert_int_equal(wb_error_errno(NULL, EACCES, "x"), -EACCES);
	/* A code that is not one is a failure all the same. */
	assert_int_equal(wb_error_set(&e, 0, NULL, 0, NULL, "?"), -EIO);
}

static void test_kinds(void **state)
{
	static const int input[] = { EBADMSG,         EINVAL,       ERANGE, EDOM,
		                     EPROTONOSUPPORT, ENODATA,      ENOENT, ENOTDIR,
		                     EISDIR,          ENAMETOOLONG, ELOOP };
	static const int failure[] = { ENOMEM, EIO, ENOSPC, EACCES, EBUSY, EROFS, EPERM };
	wb_error e;

	(void)state;
	for (size_t i = 0; i < sizeof(input) / sizeof(input[0]); i++) {
		assert_int_equal(wb_error_kind_of(input[i]), WB_ERROR_INPUT);
		wb_error_errno(&e, input[i], "f");
		assert_true(wb_error_is_input(&e));
	}
	for (size_t i = 0; i < sizeof(failure) / sizeof(failure[0]); i++) {
		assert_int_equal(wb_error_kind_of(failure[i]), WB_ERROR_FAILURE);
		wb_error_errno(&e, failure[i], "f");
		assert_false(wb_error_is_input(&e));
	}
	/* The kind can be said where the code alone does not tell. */
	wb_error_errno(&e, EEXIST, "out.csv");
	assert_int_equal(wb_error_kind_set(&e, WB_ERROR_INPUT), -EEXIST);
	assert_true(wb_error_is_input(&e));
	assert_false(wb_error_is_input(NULL));
	assert_string_equal(e.message, strerror(EEXIST));
}

static void test_prefix_and_file(void **state)
{
	wb_error e;
	char buf[WB_ERROR_MESSAGE_MAX * 2], big[WB_ERROR_MESSAGE_MAX * 2];

	(void)state;
	wb_error_set(&e, EINVAL, NULL, 0, NULL, "1 crank trigger edge, no whole cycle");
	wb_error_prefix(&e, "repetition %d", 3);
	wb_error_set_file(&e, "rep03.csv");
	wb_error_format(&e, buf, sizeof(buf));
	assert_string_equal(buf, "rep03.csv: repetition 3: 1 crank trigger edge, no whole cycle");

	/* Long texts are cut, visibly, and stay terminated. */
	memset(big, 'x', sizeof(big) - 1);
	big[sizeof(big) - 1] = 0;
	wb_error_set(&e, EINVAL, big, 1, big, "%s", big);
	assert_int_equal(strlen(e.file), WB_ERROR_FILE_MAX - 1);
	assert_string_equal(e.file + WB_ERROR_FILE_MAX - 4, "...");
	assert_int_equal(strlen(e.field), WB_ERROR_FIELD_MAX - 1);
	assert_int_equal(strlen(e.message), WB_ERROR_MESSAGE_MAX - 1);
	assert_string_equal(e.message + WB_ERROR_MESSAGE_MAX - 4, "...");
	wb_error_prefix(&e, "%s", big);
	assert_int_equal(strlen(e.message), WB_ERROR_MESSAGE_MAX - 1);
	wb_error_prefix(NULL, "x");
	wb_error_set_file(NULL, "x");
}

static void test_print(void **state)
{
	char *out = NULL;
	size_t len = 0;
	FILE *f = open_memstream(&out, &len);
	wb_error e;

	(void)state;
	assert_non_null(f);
	wb_error_set(&e, EBADMSG, "evil\x1b[31m.csv", 2, "column 1 (t_s)", "bad\tthing\n");
	wb_error_print(f, "wingbench", &e);
	fclose(f);
	assert_string_equal(out, "wingbench: evil\\x1b[31m.csv:2: column 1 (t_s): "
	                         "bad\\x09thing\\x0a\n");
	free(out);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_set_and_format),
		cmocka_unit_test(test_kinds),
		cmocka_unit_test(test_prefix_and_file),
		cmocka_unit_test(test_print),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
