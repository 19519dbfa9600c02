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
#include "fuzz-check.h"
#include "number.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	static const int codes[] = { EBADMSG, ENOMEM };
	wb_error err;
	wb_csv *t;

	memset(&err, 0, sizeof(err));
	errno = 0;
	t = wb_csv_parse(data, size, "fuzz.csv", &err);
	if (!t) {
		fuzz_check_error(&err, errno, "fuzz.csv", codes, 2);
		/* A column is named only with a line. */
		if (err.line == 0 && err.field[0])
			abort();
		return 0;
	}

	size_t ncols = wb_csv_columns(t), nrows = wb_csv_rows(t);
	if (ncols == 0 || nrows == 0 || wb_csv_column(t, ncols) || wb_csv_column_name(t, ncols))
		abort();
	for (size_t c = 0; c < ncols; c++) {
		const char *name = wb_csv_column_name(t, c);
		if (!name || !*name || wb_csv_find(t, name) != (long)c)
			abort();
		const double *v = wb_csv_column(t, c);
		for (size_t r = 0; r < nrows; r++) {
			char num[WB_NUMBER_MAX];
			double back;
			if (!isfinite(v[r]))
				abort();
			int n = wb_number_format(v[r], num, sizeof(num));
			if (n <= 0 || wb_number_parse(num, (size_t)n, &back) != 0 ||
			    memcmp(&back, &v[r], sizeof(back)) != 0)
				abort();
		}
	}
	wb_csv_free(t);

	/* The number parser alone, over the same bytes. */
	double v;
	int r = wb_number_parse((const char *)data, size, &v);
	if (r != 0 && r != -EINVAL && r != -EDOM && r != -ERANGE && r != -ENOMEM)
		abort();
	if (r == 0 && !isfinite(v))
		abort();
	return 0;
}
