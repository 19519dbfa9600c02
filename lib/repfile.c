/* SPDX-License-Identifier: GPL-3.0-or-later */
#include <errno.h>
#include <stdbool.h>
#include <unistd.h>
#include <fcntl.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

#include "repfile.h"
#include "resample.h"

const char *const wb_repfile_header[WB_REPFILE_CHANNELS + 1] = {
	"t_s", "sg0", "sg1", "sg2", "sg3", "sg4", "sg5", "v_motor", "v_shunt", "trigger",
};

static int bad(wb_csv_error *err, size_t line, size_t column, const char *name,
               const char *fmt, ...) __attribute__((format(printf, 5, 6)));

static int bad(wb_csv_error *err, size_t line, size_t column, const char *name,
               const char *fmt, ...)
{
	va_list ap;

	if (err) {
		memset(err, 0, sizeof(*err));
		err->error = EBADMSG;
		err->line = line;
		err->column = column;
		snprintf(err->column_name, sizeof(err->column_name), "%s", name ? name : "");
		va_start(ap, fmt);
		vsnprintf(err->message, sizeof(err->message), fmt, ap);
		va_end(ap);
	}
	errno = EBADMSG;
	return -EBADMSG;
}

static void set_system_error(wb_csv_error *err, int e, const char *why)
{
	if (err) {
		memset(err, 0, sizeof(*err));
		err->error = e;
		snprintf(err->message, sizeof(err->message), "%s", why ? why : strerror(e));
	}
	errno = e;
}

/*
 * The file's rate from its t_s column: it must start at 0 and step
 * uniformly. One percent of a step is far above the rounding of a printed
 * time and far below a missing row.
 */
static int file_rate(const double *t, size_t n, double *ret_rate, wb_csv_error *err)
{
	double dt;

	if (n < 2)
		return bad(err, 2, 1, "t_s", "one sample: a repetition needs more to have a rate");
	dt = (t[n - 1] - t[0]) / (double)(n - 1);
	if (fabs(t[0]) > 0.01 * fabs(dt))
		return bad(err, 2, 1, "t_s", "the first sample must be at 0 s, got %g", t[0]);
	if (!(dt > 0))
		return bad(err, 3, 1, "t_s", "time must increase");
	for (size_t i = 1; i < n; i++) {
		double step = t[i] - t[i - 1];
		if (fabs(step - dt) > 0.01 * dt)
			return bad(err, i + 2, 1, "t_s",
			           "time step %g s where the file's rate gives %g s (a missing or "
			           "repeated row?)", step, dt);
	}
	*ret_rate = 1 / dt;
	return 0;
}

void wb_repfile_clear(struct wb_repfile *t)
{
	if (!t)
		return;
	for (int c = 0; c < WB_REPFILE_CHANNELS; c++)
		free(t->own[c]);
	wb_csv_free(t->csv);
	wb_trace_free(t->trace);
	memset(t, 0, sizeof(*t));
}

/*
 * Points t->ch at the n-sample channels src, or converts them to rate_hz
 * into t->own when the file's rate differs.
 */
static int take_channels(struct wb_repfile *t, const double *const src[WB_REPFILE_CHANNELS],
                         size_t n, double frate, double rate_hz, wb_csv_error *ret_err)
{
	int r;

	t->file_rate_hz = frate;
	t->rate_hz = rate_hz;
	t->resampled = fabs(frate - rate_hz) > 1e-6 * rate_hz;
	if (!t->resampled) {
		t->n = n;
		for (int c = 0; c < WB_REPFILE_CHANNELS; c++)
			t->ch[c] = src[c];
		return 0;
	}
	r = wb_resample_len(frate, rate_hz, n, &t->n);
	if (r < 0)
		return bad(ret_err, 0, 0, NULL, "a rate of %g Hz cannot be converted to %g Hz",
		           frate, rate_hz);
	for (int c = 0; c < WB_REPFILE_CHANNELS; c++) {
		size_t got;
		t->ch[c] = t->own[c] = malloc((t->n ? t->n : 1) * sizeof(double));
		if (!t->own[c]) {
			set_system_error(ret_err, ENOMEM, NULL);
			return -ENOMEM;
		}
		r = wb_resample_trace(frate, rate_hz, WB_RESAMPLE_VHQ, src[c], n, t->own[c], t->n,
		                      &got);
		if (r < 0 || got != t->n) {
			char why[96];
			snprintf(why, sizeof(why), "resampling from %g Hz to %g Hz failed", frate,
			         rate_hz);
			set_system_error(ret_err, EIO, why);
			return r < 0 ? r : -EIO;
		}
	}
	return 0;
}

/* A parsed CSV repetition, converted to rate_hz, or kept at its own rate
 * with WB_REPFILE_OWN_RATE. */
static int from_csv(wb_csv *csv, double rate_hz, unsigned flags, struct wb_repfile *ret,
                    wb_csv_error *ret_err)
{
	struct wb_repfile t;
	const double *src[WB_REPFILE_CHANNELS];
	size_t n = wb_csv_rows(csv);
	double frate = 0;
	int r;

	if (!(flags & WB_REPFILE_OWN_RATE) && (!(rate_hz > 0) || !isfinite(rate_hz)))
		return -EINVAL;
	if (wb_csv_columns(csv) != WB_REPFILE_CHANNELS + 1)
		return bad(ret_err, 1, 0, NULL, "%zu columns, expected the %d of t_s,sg0,...,trigger",
		           wb_csv_columns(csv), WB_REPFILE_CHANNELS + 1);
	for (size_t c = 0; c <= WB_REPFILE_CHANNELS; c++)
		if (strcmp(wb_csv_column_name(csv, c), wb_repfile_header[c]) != 0)
			return bad(ret_err, 1, c + 1, wb_csv_column_name(csv, c),
			           "expected column \"%s\" here (header t_s,sg0,sg1,sg2,sg3,sg4,sg5,"
			           "v_motor,v_shunt,trigger)", wb_repfile_header[c]);
	r = file_rate(wb_csv_column(csv, 0), n, &frate, ret_err);
	if (r < 0)
		return r;

	memset(&t, 0, sizeof(t));
	for (int c = 0; c < WB_REPFILE_CHANNELS; c++)
		src[c] = wb_csv_column(csv, c + 1);
	r = take_channels(&t, src, n, frate, flags & WB_REPFILE_OWN_RATE ? frate : rate_hz,
	                  ret_err);
	if (r < 0) {
		wb_repfile_clear(&t);
		return r;
	}
	t.csv = csv;
	*ret = t;
	return 0;
}

int wb_repfile_from_csv(wb_csv *csv, double rate_hz, struct wb_repfile *ret,
                        wb_csv_error *ret_err)
{
	return from_csv(csv, rate_hz, 0, ret, ret_err);
}

/* A trace file: its channels by name, refused when damaged, and when cut
 * short unless the caller takes what there is. */
static int from_trace(const char *path, double rate_hz, unsigned flags,
                      struct wb_repfile *ret, wb_csv_error *ret_err)
{
	struct wb_repfile t;
	const double *src[WB_REPFILE_CHANNELS];
	wb_trace_error terr;
	wb_trace *tr;
	int r;

	tr = wb_trace_open(path, 0, &terr);
	if (!tr) {
		char msg[WB_CSV_ERROR_MESSAGE_MAX];
		wb_trace_error_format(&terr, NULL, msg, sizeof(msg));
		if (terr.error == EBADMSG || terr.error == EPROTONOSUPPORT)
			return bad(ret_err, 0, 0, NULL, "%s", msg);
		set_system_error(ret_err, terr.error, msg);
		return -terr.error;
	}
	if (wb_trace_truncated(tr) && !(flags & WB_REPFILE_ALLOW_TRUNCATED)) {
		char tail[WB_CSV_ERROR_MESSAGE_MAX];
		wb_trace_format_tail(tr, tail, sizeof(tail));
		wb_trace_free(tr);
		return bad(ret_err, 0, 0, NULL, "%s (cut short while recording; its whole blocks "
		                                "can be used on purpose, see --allow-truncated)", tail);
	}
	for (int c = 0; c < WB_REPFILE_CHANNELS; c++) {
		long i = wb_trace_find_channel(tr, wb_repfile_header[c + 1]);
		if (i < 0) {
			wb_trace_free(tr);
			return bad(ret_err, 0, 0, NULL, "the trace has no channel \"%s\"",
			           wb_repfile_header[c + 1]);
		}
		src[c] = wb_trace_channel(tr, (size_t)i);
	}
	if (wb_trace_frames(tr) < 2) {
		wb_trace_free(tr);
		return bad(ret_err, 0, 0, NULL, "%zu frames: a repetition needs more",
		           wb_trace_frames(tr));
	}
	memset(&t, 0, sizeof(t));
	double frate = wb_trace_get_info(tr)->sample_rate_hz;
	r = take_channels(&t, src, wb_trace_frames(tr), frate,
	                  flags & WB_REPFILE_OWN_RATE ? frate : rate_hz, ret_err);
	if (r < 0) {
		wb_repfile_clear(&t);
		wb_trace_free(tr);
		return r;
	}
	t.trace = tr;
	*ret = t;
	return 0;
}

static bool is_trace(const char *path)
{
	char magic[8];
	int fd = open(path, O_RDONLY | O_CLOEXEC);
	bool yes;

	if (fd < 0)
		return false; /* the CSV reader will say why */
	yes = read(fd, magic, sizeof(magic)) == (ssize_t)sizeof(magic) &&
	      memcmp(magic, "WBTRACE", 8) == 0;
	close(fd);
	return yes;
}

int wb_repfile_load(const char *path, double rate_hz, unsigned flags, struct wb_repfile *ret,
                    wb_csv_error *ret_err)
{
	wb_csv *csv;
	int r;

	if (is_trace(path))
		return from_trace(path, rate_hz, flags, ret, ret_err);
	csv = wb_csv_read_file(path, ret_err);
	if (!csv)
		return -errno;
	r = from_csv(csv, rate_hz, flags, ret, ret_err);
	if (r < 0)
		wb_csv_free(csv);
	return r;
}

int wb_repfile_write(FILE *f, double rate_hz, const double *const ch[WB_REPFILE_CHANNELS],
                      size_t n)
{
	char buf[WB_CSV_DOUBLE_MAX];

	for (size_t c = 0; c <= WB_REPFILE_CHANNELS; c++)
		fprintf(f, "%s%c", wb_repfile_header[c], c == WB_REPFILE_CHANNELS ? '\n' : ',');
	for (size_t i = 0; i < n; i++) {
		if (wb_csv_format_double((double)i / rate_hz, buf, sizeof(buf)) < 0)
			return -EDOM;
		fputs(buf, f);
		for (int c = 0; c < WB_REPFILE_CHANNELS; c++) {
			if (wb_csv_format_double(ch[c][i], buf, sizeof(buf)) < 0)
				return -EDOM;
			fputc(',', f);
			fputs(buf, f);
		}
		fputc('\n', f);
	}
	return ferror(f) || fflush(f) ? -EIO : 0;
}

struct slot {
	bool done;
	int r;
	struct wb_repfile t;
	wb_csv_error err;
};

struct loader {
	pthread_mutex_t lock;
	pthread_cond_t cond;
	const char *const *paths;
	size_t n, next, current, ahead;
	double rate_hz;
	unsigned flags;
	bool stop;
	struct slot *slots;
};

static void *load_worker(void *p)
{
	struct loader *l = p;

	pthread_mutex_lock(&l->lock);
	for (;;) {
		/* Read ahead of the consumer by a few files, not the whole run. */
		while (!l->stop && l->next < l->n && l->next >= l->current + l->ahead)
			pthread_cond_wait(&l->cond, &l->lock);
		if (l->stop || l->next >= l->n)
			break;
		size_t i = l->next++;
		pthread_mutex_unlock(&l->lock);
		struct slot s = { .done = true };
		s.r = wb_repfile_load(l->paths[i], l->rate_hz, l->flags, &s.t, &s.err);
		pthread_mutex_lock(&l->lock);
		l->slots[i] = s;
		pthread_cond_broadcast(&l->cond);
	}
	pthread_mutex_unlock(&l->lock);
	return NULL;
}

int wb_repfile_load_all(const char *const *paths, size_t n, double rate_hz, unsigned flags,
                        unsigned threads,
                         int (*fn)(size_t i, struct wb_repfile *t, void *user), void *user,
                         size_t *ret_failed, wb_csv_error *ret_err)
{
	struct loader l = {
		.lock = PTHREAD_MUTEX_INITIALIZER,
		.cond = PTHREAD_COND_INITIALIZER,
		.paths = paths,
		.n = n,
		.rate_hz = rate_hz,
		.flags = flags,
	};
	pthread_t tid[8];
	unsigned started = 0;
	int r = 0;

	if (threads < 1)
		threads = 1;
	if (threads > 8)
		threads = 8;
	l.ahead = 2 * threads;
	l.slots = calloc(n ? n : 1, sizeof(*l.slots));
	if (!l.slots)
		return -ENOMEM;
	for (; started < threads && started < n; started++)
		if (pthread_create(&tid[started], NULL, load_worker, &l) != 0)
			break;
	if (started == 0 && n > 0) {
		free(l.slots);
		return -EAGAIN;
	}
	for (size_t i = 0; i < n; i++) {
		pthread_mutex_lock(&l.lock);
		while (!l.slots[i].done)
			pthread_cond_wait(&l.cond, &l.lock);
		pthread_mutex_unlock(&l.lock);
		if (l.slots[i].r < 0) {
			r = l.slots[i].r;
			if (ret_err)
				*ret_err = l.slots[i].err;
		} else {
			struct wb_repfile t = l.slots[i].t;
			memset(&l.slots[i].t, 0, sizeof(t));
			r = fn(i, &t, user);
		}
		if (r != 0) {
			if (ret_failed)
				*ret_failed = i;
			break;
		}
		pthread_mutex_lock(&l.lock);
		l.current = i + 1;
		pthread_cond_broadcast(&l.cond);
		pthread_mutex_unlock(&l.lock);
	}
	pthread_mutex_lock(&l.lock);
	l.stop = true;
	pthread_cond_broadcast(&l.cond);
	pthread_mutex_unlock(&l.lock);
	for (unsigned k = 0; k < started; k++)
		pthread_join(tid[k], NULL);
	for (size_t i = 0; i < n; i++)
		wb_repfile_clear(&l.slots[i].t);
	free(l.slots);
	return r;
}

struct wb_rep wb_repfile_rep(const struct wb_repfile *t)
{
	struct wb_rep rep;

	for (int k = 0; k < WB_GAUGES; k++)
		rep.gauge[k] = t->ch[k];
	rep.v_motor = t->ch[6];
	rep.v_shunt = t->ch[7];
	rep.trigger = t->ch[8];
	rep.n = t->n;
	return rep;
}
