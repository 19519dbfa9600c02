/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * libFuzzer target over the CSV reader (lib/csv.c): any bytes must give a
 * table or an error with a message, never a crash, a leak or a read past
 * the buffer. What it parses is checked against itself: the shape of the
 * table, every value finite, each written back shortest and read again to
 * the same bits, and the error, when there is one, well formed.
 *
 * Built without -fsanitize=fuzzer it is linked with replay.c, whose main()
 * replays the files or folders named on its command line: the seed
 * corpus as a regression test.
 */
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "csv.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	wb_csv_error err;
	wb_csv *t;

	memset(&err, 0, sizeof(err));
	t = wb_csv_parse(data, size, &err);
	if (!t) {
		char buf[512];
		if (err.error == 0 || err.message[0] == '\0' ||
		    strlen(err.message) >= sizeof(err.message) ||
		    strlen(err.column_name) >= sizeof(err.column_name))
			abort();
		if (err.line == 0 && err.column != 0)
			abort();
		wb_csv_error_format(&err, "fuzz.csv", buf, sizeof(buf));
		return 0;
	}

	size_t ncols = wb_csv_columns(t), nrows = wb_csv_rows(t);
	if (ncols == 0 || nrows == 0 || wb_csv_column(t, ncols) ||
	    wb_csv_column_name(t, ncols))
		abort();
	for (size_t c = 0; c < ncols; c++) {
		const char *name = wb_csv_column_name(t, c);
		if (!name || !*name || wb_csv_find(t, name) != (long)c)
			abort();
		const double *v = wb_csv_column(t, c);
		for (size_t r = 0; r < nrows; r++) {
			char num[WB_CSV_DOUBLE_MAX];
			double back;
			if (!isfinite(v[r]))
				abort();
			int n = wb_csv_format_double(v[r], num, sizeof(num));
			if (n <= 0 || wb_csv_parse_number(num, (size_t)n, &back) != 0 ||
			    memcmp(&back, &v[r], sizeof(back)) != 0)
				abort();
		}
	}
	wb_csv_free(t);

	/* The number parser alone, over the same bytes. */
	double v;
	int r = wb_csv_parse_number((const char *)data, size, &v);
	if (r != 0 && r != -EINVAL && r != -EDOM && r != -ERANGE && r != -ENOMEM)
		abort();
	if (r == 0 && !isfinite(v))
		abort();
	return 0;
}
