/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * What every fuzz target asks of an error a parser gave (lib/basic/error.h):
 * filled, with errno's code and one of the codes the parser promises, a
 * kind, a message, NUL-terminated fields without control bytes in the
 * field, the input's name as its file, and a formatted line that starts
 * with it. A violation aborts, which the fuzzer reports.
 */

#include <stdlib.h>
#include <string.h>

#include "error.h"

static inline void fuzz_check_error(const wb_error *e, int errno_after, const char *file,
                                    const int *codes, size_t ncodes)
{
	char buf[WB_ERROR_FILE_MAX + WB_ERROR_FIELD_MAX + WB_ERROR_MESSAGE_MAX + 64];
	int ok = 0;

	if (e->kind != WB_ERROR_INPUT && e->kind != WB_ERROR_FAILURE)
		abort();
	if (e->code != errno_after)
		abort();
	for (size_t i = 0; i < ncodes; i++)
		ok |= e->code == codes[i];
	if (!ok)
		abort();
	if (!memchr(e->message, 0, sizeof(e->message)) || e->message[0] == 0 ||
	    !memchr(e->field, 0, sizeof(e->field)) || !memchr(e->file, 0, sizeof(e->file)))
		abort();
	for (const char *c = e->field; *c; c++)
		if ((unsigned char)*c < 0x20 || (unsigned char)*c == 0x7f)
			abort();
	if (strcmp(e->file, file) != 0)
		abort();
	wb_error_format(e, buf, sizeof(buf));
	if (strncmp(buf, file, strlen(file)) != 0)
		abort();
}
