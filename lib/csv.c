/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "csv.h"
#include "number-scan.h"
#include "number.h"
#include "readfile.h"

#include <errno.h>
#include <fcntl.h>
#include <float.h>
#include <inttypes.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

struct wb_csv {
	size_t ncols;
	size_t nrows;
	char **names;  /* ncols pointers into one block */
	double **cols; /* ncols pointers into data */
	double *data;  /* ncols * capacity doubles */
};

/* ---- errors -------------------------------------------------------- */

/* Bad input at line (1-based, 0 none), column (1-based, 0 none) named
 * column_name (NULL when the header itself is wrong). The file is named
 * once, by the function the caller called. */
static int set_error(wb_error *err, size_t line, size_t column, const char *column_name,
                     const char *fmt, ...) __attribute__((format(printf, 5, 6)));

static int set_error(wb_error *err, size_t line, size_t column, const char *column_name,
                     const char *fmt, ...)
{
	char field[WB_ERROR_FIELD_MAX] = "";
	va_list ap;

	if (column > 0 && column_name) {
		/* A long name is cut, the column number never. */
		int n = snprintf(field, sizeof(field), "column %zu (%s)", column, column_name);
		if (n >= (int)sizeof(field))
			memcpy(field + sizeof(field) - 5, "...)", 5);
	} else if (column > 0) {
		snprintf(field, sizeof(field), "column %zu", column);
	}
	va_start(ap, fmt);
	wb_error_setv(err, EBADMSG, NULL, line, field, fmt, ap);
	va_end(ap);
	return -EBADMSG;
}

/* The field as the user should see it in a message: quoted, bytes that
 * are not printable escaped, long ones cut. */
static void quote_field(const char *f, size_t n, char *out, size_t size)
{
	const size_t max_shown = 40;
	size_t o = 0;

	out[o++] = '"';
	for (size_t i = 0; i < n && i < max_shown; i++) {
		unsigned char c = (unsigned char)f[i];
		if (o + 6 >= size)
			break;
		if (c == '"' || c == '\\')
			o += (size_t)snprintf(out + o, size - o, "\\%c", c);
		else if (c >= 0x20 && c < 0x7f)
			out[o++] = (char)c;
		else
			o += (size_t)snprintf(out + o, size - o, "\\x%02x", c);
	}
	if (n > max_shown && o + 5 < size) {
		memcpy(out + o, "...", 3);
		o += 3;
	}
	out[o++] = '"';
	out[o] = '\0';
}

/* ---- the table ----------------------------------------------------- */

wb_csv *wb_csv_free(wb_csv *csv)
{
	if (!csv)
		return NULL;
	if (csv->names)
		free(csv->names[0]);
	free(csv->names);
	free(csv->cols);
	free(csv->data);
	free(csv);
	return NULL;
}

size_t wb_csv_columns(const wb_csv *csv)
{
	return csv->ncols;
}

size_t wb_csv_rows(const wb_csv *csv)
{
	return csv->nrows;
}

const char *wb_csv_column_name(const wb_csv *csv, size_t index)
{
	return index < csv->ncols ? csv->names[index] : NULL;
}

long wb_csv_find(const wb_csv *csv, const char *name)
{
	for (size_t i = 0; i < csv->ncols; i++)
		if (strcmp(csv->names[i], name) == 0)
			return (long)i;
	return -ENOENT;
}

const double *wb_csv_column(const wb_csv *csv, size_t index)
{
	return index < csv->ncols ? csv->cols[index] : NULL;
}

double *wb_csv_column_mut(wb_csv *csv, size_t index)
{
	return index < csv->ncols ? csv->cols[index] : NULL;
}

const double *wb_csv_column_by_name(const wb_csv *csv, const char *name)
{
	long i = wb_csv_find(csv, name);
	if (i < 0) {
		errno = ENOENT;
		return NULL;
	}
	return csv->cols[i];
}

/* ---- parsing ------------------------------------------------------- */

static bool is_line_end(const char *p, const char *end)
{
	return p == end || *p == '\n' || (*p == '\r' && (p + 1 == end || p[1] == '\n'));
}

/* Skips the line end at p ("\n", "\r\n", a final "\r" or the end). */
static const char *skip_line_end(const char *p, const char *end)
{
	if (p < end && *p == '\r')
		p++;
	if (p < end && *p == '\n')
		p++;
	return p;
}

/* End of the field that starts at f. */
static const char *field_end(const char *f, const char *end)
{
	const char *p = f;
	while (p < end && *p != ',' && !is_line_end(p, end))
		p++;
	return p;
}

struct name_ref {
	const char *name;
	size_t index;
};

static int cmp_name_ref(const void *a, const void *b)
{
	const struct name_ref *x = a, *y = b;
	int c = strcmp(x->name, y->name);
	if (c != 0)
		return c;
	return x->index < y->index ? -1 : x->index > y->index;
}

/*
 * Parses the header line at *pp into csv->names and csv->ncols and leaves
 * *pp at the start of the next line. 0 or -EBADMSG / -ENOMEM.
 */
static int parse_header(wb_csv *csv, const char **pp, const char *end, wb_error *err)
{
	const char *p = *pp;
	const char *line_end = p;
	struct name_ref *refs = NULL;
	char *block = NULL;
	size_t n = 1;

	while (!is_line_end(line_end, end)) {
		if (*line_end == ',')
			n++;
		line_end++;
	}
	if (line_end == p) {
		set_error(err, 1, 0, NULL, "empty header line");
		return -EBADMSG;
	}

	/* strchr() below would stop at a NUL byte. */
	const char *nul = memchr(p, '\0', (size_t)(line_end - p));
	if (nul) {
		size_t col = 1;
		for (const char *q = p; q < nul; q++)
			col += *q == ',';
		set_error(err, 1, col, NULL, "column name contains a NUL byte");
		return -EBADMSG;
	}

	block = malloc((size_t)(line_end - p) + 1);
	csv->names = calloc(n, sizeof(*csv->names));
	refs = calloc(n, sizeof(*refs));
	if (!block || !csv->names || !refs) {
		free(block);
		goto fail_nomem;
	}
	memcpy(block, p, (size_t)(line_end - p));
	block[line_end - p] = '\0';
	csv->names[0] = block;
	csv->ncols = n;

	char *s = block;
	for (size_t i = 0; i < n; i++) {
		char *comma = strchr(s, ',');
		if (comma)
			*comma = '\0';
		size_t len = strlen(s);
		if (len == 0) {
			set_error(err, 1, i + 1, NULL, "empty column name");
			goto fail;
		}
		csv->names[i] = s;
		refs[i].name = s;
		refs[i].index = i;
		s += len + 1;
	}

	/* A first line of numbers is data: the header is missing (a file cut
	 * from another, or written without one). */
	{
		size_t numbers = 0;
		for (size_t i = 0; i < n; i++) {
			double v;
			numbers += wb_number_parse(csv->names[i], strlen(csv->names[i]), &v) == 0;
		}
		if (numbers == n) {
			set_error(err, 1, 0, NULL,
			          "no header line: the first line holds numbers where the column "
			          "names belong");
			goto fail;
		}
	}

	/* Duplicates, in n log n: a header is outside input too. Report the
	 * first column that repeats an earlier one. */
	qsort(refs, n, sizeof(*refs), cmp_name_ref);
	size_t dup = SIZE_MAX, first = 0;
	for (size_t i = 1, g = 0; i < n; i++) {
		/* refs[g] starts the run of equal names: its first column;
		 * refs[g + 1] is the earliest column that repeats it. */
		if (strcmp(refs[i].name, refs[g].name) != 0) {
			g = i;
			continue;
		}
		if (i == g + 1 && refs[i].index < dup) {
			dup = refs[i].index;
			first = refs[g].index;
		}
	}
	if (dup != SIZE_MAX) {
		set_error(err, 1, dup + 1, csv->names[dup],
		          "duplicate column name (also column %zu)", first + 1);
		goto fail;
	}

	free(refs);
	*pp = skip_line_end(line_end, end);
	return 0;

fail_nomem:
	free(refs);
	wb_error_errno(err, ENOMEM, NULL);
	return -ENOMEM;
fail:
	free(refs);
	return -EBADMSG;
}

/* The message for a field that is not a number. */
static void field_error(const wb_csv *csv, const char *f, const char *end, size_t line, size_t col,
                        int r, wb_error *err)
{
	const char *fe = field_end(f, end);
	size_t n = (size_t)(fe - f);
	char quoted[WB_ERROR_MESSAGE_MAX / 2];
	double v;

	if (r == -ENOMEM) {
		wb_error_errno(err, ENOMEM, NULL);
		return;
	}
	if (n == 0) {
		set_error(err, line, col + 1, csv->names[col], "empty field");
		return;
	}
	quote_field(f, n, quoted, sizeof(quoted));
	r = wb_number_parse(f, n, &v);
	if (r == -EDOM)
		set_error(err, line, col + 1, csv->names[col], "expected a finite number, got %s",
		          quoted);
	else if (r == -ERANGE)
		set_error(err, line, col + 1, csv->names[col], "number out of range, got %s",
		          quoted);
	else
		set_error(err, line, col + 1, csv->names[col], "expected a number, got %s", quoted);
}

static const char *plural_fields(size_t n)
{
	return n == 1 ? "field" : "fields";
}

static int parse_rows(wb_csv *csv, const char *p, const char *end, size_t capacity, wb_error *err)
{
	const size_t ncols = csv->ncols;
	double **cols = csv->cols;
	size_t row = 0;

	while (p < end) {
		const size_t line = row + 2;

		if (is_line_end(p, end)) {
			set_error(err, line, 0, NULL, "empty line");
			return -EBADMSG;
		}
		/* Cannot happen (capacity counts the lines), but a wrong
		 * count must not write past the arrays. */
		if (row >= capacity) {
			wb_error_errno(err, EIO, NULL);
			return -EIO;
		}
		for (size_t c = 0; c < ncols; c++) {
			const char *f = p;
			double v;
			int r = wb_number_scan(&p, end, &v);
			if (r < 0 || (p < end && *p != ',' && !is_line_end(p, end))) {
				field_error(csv, f, end, line, c, r, err);
				return r == -ENOMEM ? r : -EBADMSG;
			}
			cols[c][row] = v;
			if (c + 1 == ncols)
				break;
			if (p < end && *p == ',') {
				p++;
				continue;
			}
			set_error(err, line, c + 2, csv->names[c + 1],
			          "missing field: row has %zu %s, header has %zu", c + 1,
			          plural_fields(c + 1), ncols);
			return -EBADMSG;
		}
		if (p < end && *p == ',') {
			size_t n = ncols;
			for (; p < end && !is_line_end(p, end); p++)
				if (*p == ',')
					n++;
			set_error(err, line, 0, NULL, "row has %zu fields, header has %zu", n,
			          ncols);
			return -EBADMSG;
		}
		p = skip_line_end(p, end);
		row++;
	}
	if (row == 0) {
		set_error(err, 0, 0, NULL, "no data rows (header only)");
		return -EBADMSG;
	}
	csv->nrows = row;
	return 0;
}

wb_csv *wb_csv_parse(const void *buf, size_t len, const char *name, wb_error *ret_err)
{
	const char *p = buf, *end = p + len;
	wb_csv *csv = NULL;
	int r;

	if (len >= 3 && memcmp(p, "\xef\xbb\xbf", 3) == 0)
		p += 3;
	if (p == end) {
		r = set_error(ret_err, 0, 0, NULL, "empty file");
		goto fail;
	}

	csv = calloc(1, sizeof(*csv));
	if (!csv) {
		r = wb_error_errno(ret_err, ENOMEM, NULL);
		goto fail;
	}
	r = parse_header(csv, &p, end, ret_err);
	if (r < 0)
		goto fail;

	/* One row a line at most: count them first, so that the arrays are
	 * allocated once. memchr runs far faster than the parser. */
	size_t capacity = 0;
	for (const char *q = p; q < end; capacity++) {
		const char *nl = memchr(q, '\n', (size_t)(end - q));
		q = nl ? nl + 1 : end;
	}
	if (capacity == 0) {
		r = set_error(ret_err, 0, 0, NULL, "no data rows (header only)");
		goto fail;
	}
	if (capacity > SIZE_MAX / sizeof(double) / csv->ncols) {
		r = wb_error_errno(ret_err, ENOMEM, NULL);
		goto fail;
	}
	csv->data = wb_big_alloc(capacity * csv->ncols * sizeof(double));
	csv->cols = malloc(csv->ncols * sizeof(*csv->cols));
	if (!csv->data || !csv->cols) {
		r = wb_error_errno(ret_err, ENOMEM, NULL);
		goto fail;
	}
	for (size_t c = 0; c < csv->ncols; c++)
		csv->cols[c] = csv->data + c * capacity;

	r = parse_rows(csv, p, end, capacity, ret_err);
	if (r < 0)
		goto fail;
	return csv;

fail:
	wb_csv_free(csv);
	wb_error_set_file(ret_err, name);
	errno = -r;
	return NULL;
}

/* ---- reading ------------------------------------------------------- */

wb_csv *wb_csv_read_fd(int fd, const char *name, wb_error *ret_err)
{
	char *buf = NULL;
	size_t len = 0;
	wb_csv *csv;
	int r;

	r = wb_read_fd(fd, name, WB_CSV_MAX_BYTES, &buf, &len, ret_err);
	if (r < 0) {
		errno = -r;
		return NULL;
	}
	csv = wb_csv_parse(buf, len, name, ret_err);
	r = errno;
	free(buf);
	errno = r;
	return csv;
}

wb_csv *wb_csv_read_file(const char *path, wb_error *ret_err)
{
	wb_csv *csv;
	int fd, e;

	fd = wb_open_regular(path, ret_err);
	if (fd < 0) {
		errno = -fd;
		return NULL;
	}
	csv = wb_csv_read_fd(fd, path, ret_err);
	e = errno;
	close(fd);
	errno = e;
	return csv;
}

/* ---- the time column ---------------------------------------------- */

int wb_csv_time_rate(const wb_csv *csv, size_t index, const char *name, double *ret_rate_hz,
                     wb_error *ret_err)
{
	const size_t n = csv->nrows;
	int r = -EBADMSG;

	if (index >= csv->ncols || n < 2)
		return wb_error_errno(ret_err, EINVAL, name);
	const double *t = csv->cols[index];
	const char *col = csv->names[index];
	const double dt = (t[n - 1] - t[0]) / (double)(n - 1);
	if (!(dt > 0)) {
		set_error(ret_err, 3, index + 1, col, "time must increase");
		goto fail;
	}
	for (size_t i = 1; i < n; i++) {
		double step = t[i] - t[i - 1];
		if (fabs(step - dt) > 0.01 * dt) {
			set_error(ret_err, i + 2, index + 1, col,
			          "time step %g s where the file's rate gives %g s (a missing or "
			          "repeated row?)",
			          step, dt);
			goto fail;
		}
	}
	*ret_rate_hz = 1 / dt;
	return 0;

fail:
	wb_error_set_file(ret_err, name);
	return r;
}

/* ---- writing ------------------------------------------------------- */

#define WRITE_BLOCK_BYTES (1u << 20)
#define WRITE_MAX_THREADS 8

struct write_block {
	char *buf;
	size_t len;
	int r;
};

/*
 * The blocks go round by round: in each, thread t formats block first + t
 * into blocks[t] (thread 0 is the caller's), then the caller writes them
 * in order while the others wait for the next round.
 */
struct writer {
	const wb_csv *csv;
	size_t rows_per_block, nblocks;
	struct write_block blocks[WRITE_MAX_THREADS];
	pthread_mutex_t lock;
	pthread_cond_t go, finished;
	size_t first;     /* the round's first block */
	unsigned round;   /* counts rounds, so a helper knows a new one */
	unsigned pending; /* helpers still formatting this round */
	bool done;
};

struct write_helper {
	struct writer *w;
	unsigned index;
	pthread_t thread;
};

static void format_block(struct writer *w, unsigned t)
{
	struct write_block *b = &w->blocks[t];
	const wb_csv *csv = w->csv;
	const size_t ncols = csv->ncols, block = w->first + t;

	b->len = 0;
	b->r = 0;
	if (block >= w->nblocks)
		return;
	const size_t r0 = block * w->rows_per_block;
	const size_t r1 = r0 + w->rows_per_block < csv->nrows ? r0 + w->rows_per_block : csv->nrows;
	char *p = b->buf;
	for (size_t r = r0; r < r1; r++) {
		for (size_t c = 0; c < ncols; c++) {
			/* Room for WB_NUMBER_MAX bytes is always there: the
			 * buffer holds that much a number. */
			int n = wb_number_format(csv->cols[c][r], p, WB_NUMBER_MAX);
			if (n < 0) {
				b->r = n;
				return;
			}
			p += n;
			*p++ = ',';
		}
		p[-1] = '\n';
	}
	b->len = (size_t)(p - b->buf);
}

static void *write_helper_main(void *arg)
{
	struct write_helper *h = arg;
	struct writer *w = h->w;
	unsigned seen = 0;

	for (;;) {
		pthread_mutex_lock(&w->lock);
		while (w->round == seen && !w->done)
			pthread_cond_wait(&w->go, &w->lock);
		if (w->done) {
			pthread_mutex_unlock(&w->lock);
			return NULL;
		}
		seen = w->round;
		pthread_mutex_unlock(&w->lock);

		format_block(w, h->index);

		pthread_mutex_lock(&w->lock);
		if (--w->pending == 0)
			pthread_cond_signal(&w->finished);
		pthread_mutex_unlock(&w->lock);
	}
}

static int write_all(int fd, const char *p, size_t n)
{
	while (n > 0) {
		ssize_t k = write(fd, p, n);
		if (k < 0) {
			if (errno == EINTR)
				continue;
			return -errno;
		}
		p += k;
		n -= (size_t)k;
	}
	return 0;
}

static int write_header(const wb_csv *csv, int fd)
{
	size_t len = 0;
	for (size_t c = 0; c < csv->ncols; c++)
		len += strlen(csv->names[c]) + 1;
	char *line = malloc(len), *p = line;
	if (!line)
		return -ENOMEM;
	for (size_t c = 0; c < csv->ncols; c++) {
		size_t n = strlen(csv->names[c]);
		memcpy(p, csv->names[c], n);
		p += n;
		*p++ = c + 1 < csv->ncols ? ',' : '\n';
	}
	int r = write_all(fd, line, len);
	free(line);
	return r;
}

int wb_csv_write(const wb_csv *csv, int fd, unsigned threads)
{
	struct writer w = { .csv = csv };
	struct write_helper helpers[WRITE_MAX_THREADS];
	unsigned nthreads = 0, nhelpers = 0;
	int r;

	r = write_header(csv, fd);
	if (r < 0)
		return r;

	/* A number and its separator take WB_NUMBER_MAX bytes at most. */
	const size_t row_max = csv->ncols * WB_NUMBER_MAX;
	w.rows_per_block = WRITE_BLOCK_BYTES / row_max > 0 ? WRITE_BLOCK_BYTES / row_max : 1;
	w.nblocks = (csv->nrows + w.rows_per_block - 1) / w.rows_per_block;
	threads = threads < 1 ? 1 : threads > WRITE_MAX_THREADS ? WRITE_MAX_THREADS : threads;
	if (threads > w.nblocks)
		threads = w.nblocks > 0 ? (unsigned)w.nblocks : 1;

	const size_t block_bytes = w.rows_per_block * row_max;
	for (; nthreads < threads; nthreads++) {
		w.blocks[nthreads].buf = malloc(block_bytes);
		if (!w.blocks[nthreads].buf)
			break;
	}
	if (nthreads == 0)
		return -ENOMEM;
	pthread_mutex_init(&w.lock, NULL);
	pthread_cond_init(&w.go, NULL);
	pthread_cond_init(&w.finished, NULL);
	/* Fewer helpers than asked for, if threads cannot be had. */
	for (; nhelpers + 1 < nthreads; nhelpers++) {
		helpers[nhelpers] = (struct write_helper){ .w = &w, .index = nhelpers + 1 };
		if (pthread_create(&helpers[nhelpers].thread, NULL, write_helper_main,
		                   &helpers[nhelpers]) != 0)
			break;
	}

	r = 0;
	for (w.first = 0; w.first < w.nblocks && r == 0; w.first += nhelpers + 1) {
		pthread_mutex_lock(&w.lock);
		w.pending = nhelpers;
		w.round++;
		pthread_cond_broadcast(&w.go);
		pthread_mutex_unlock(&w.lock);

		format_block(&w, 0);

		pthread_mutex_lock(&w.lock);
		while (w.pending > 0)
			pthread_cond_wait(&w.finished, &w.lock);
		pthread_mutex_unlock(&w.lock);

		for (unsigned t = 0; t <= nhelpers && r == 0; t++) {
			r = w.blocks[t].r;
			if (r == 0)
				r = write_all(fd, w.blocks[t].buf, w.blocks[t].len);
		}
	}

	pthread_mutex_lock(&w.lock);
	w.done = true;
	pthread_cond_broadcast(&w.go);
	pthread_mutex_unlock(&w.lock);
	for (unsigned t = 0; t < nhelpers; t++)
		pthread_join(helpers[t].thread, NULL);
	pthread_cond_destroy(&w.finished);
	pthread_cond_destroy(&w.go);
	pthread_mutex_destroy(&w.lock);
	for (unsigned t = 0; t < nthreads; t++)
		free(w.blocks[t].buf);
	return r;
}
