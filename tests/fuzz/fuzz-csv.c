/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * libFuzzer target over the CSV reader (lib/csv.c): any bytes must give a
 * table or an error with a message, never a crash, a leak or a read past
 * the buffer. What it parses is checked against itself: the shape of the
 * table, every value finite, each written back shortest and read again to
 * the same bits, and the error, when there is one, well formed.
 *
 * Built without -fsanitize=fuzzer (WB_FUZZ_DRIVER), it has a main() that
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

#ifdef WB_FUZZ_DRIVER
static int run_file(const char *path)
{
	int fd = open(path, O_RDONLY | O_CLOEXEC);
	if (fd < 0) {
		fprintf(stderr, "%s: %s\n", path, strerror(errno));
		return -1;
	}
	struct stat st;
	if (fstat(fd, &st) < 0) {
		close(fd);
		return -1;
	}
	size_t len = (size_t)st.st_size;
	/* exactly len bytes, so that ASan or valgrind sees a read past */
	uint8_t *buf = malloc(len ? len : 1);
	size_t got = 0;
	while (buf && got < len) {
		ssize_t n = read(fd, buf + got, len - got);
		if (n <= 0)
			break;
		got += (size_t)n;
	}
	close(fd);
	if (!buf || got != len) {
		fprintf(stderr, "%s: cannot read\n", path);
		free(buf);
		return -1;
	}
	LLVMFuzzerTestOneInput(buf, len);
	free(buf);
	return 0;
}

static int cmp_str(const void *a, const void *b)
{
	return strcmp(*(char *const *)a, *(char *const *)b);
}

int main(int argc, char **argv)
{
	int runs = 0, failed = 0;

	for (int i = 1; i < argc; i++) {
		struct stat st;
		if (stat(argv[i], &st) < 0) {
			fprintf(stderr, "%s: %s\n", argv[i], strerror(errno));
			return 1;
		}
		if (!S_ISDIR(st.st_mode)) {
			failed += run_file(argv[i]) < 0;
			runs++;
			continue;
		}
		DIR *d = opendir(argv[i]);
		if (!d) {
			fprintf(stderr, "%s: %s\n", argv[i], strerror(errno));
			return 1;
		}
		char **names = NULL;
		size_t n = 0;
		struct dirent *de;
		while ((de = readdir(d))) {
			if (de->d_name[0] == '.')
				continue;
			char **nn = realloc(names, (n + 1) * sizeof(*names));
			if (!nn)
				return 1;
			names = nn;
			size_t len = strlen(argv[i]) + strlen(de->d_name) + 2;
			names[n] = malloc(len);
			if (!names[n])
				return 1;
			snprintf(names[n], len, "%s/%s", argv[i], de->d_name);
			n++;
		}
		closedir(d);
		qsort(names, n, sizeof(*names), cmp_str);
		for (size_t k = 0; k < n; k++) {
			failed += run_file(names[k]) < 0;
			runs++;
			free(names[k]);
		}
		free(names);
	}
	printf("# %d inputs replayed\n", runs);
	if (runs == 0) {
		fprintf(stderr, "no inputs\n");
		return 1;
	}
	return failed ? 1 : 0;
}
#endif
