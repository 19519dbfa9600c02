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

#include "number.h"
#include "readfile.h"
#include "repfile.h"
#include "resample.h"
#include "rig.h"

const char *const wb_repfile_header[WB_REPFILE_CHANNELS + 1] = {
	"t_s", "sg0", "sg1", "sg2", "sg3", "sg4", "sg5", "v_motor", "v_shunt", "trigger",
};

/* Bad input in file name, at line (0: none) and column (1-based, 0:
 * none) of the CSV header's column named column_name. */
static int bad(wb_error *err, const char *name, size_t line, size_t column, const char *column_name,
               const char *fmt, ...) __attribute__((format(printf, 6, 7)));

static int bad(wb_error *err, const char *name, size_t line, size_t column, const char *column_name,
               const char *fmt, ...)
{
	char field[WB_ERROR_FIELD_MAX] = "";
	va_list ap;
	int r;

	if (column > 0)
		snprintf(field, sizeof(field), "column %zu (%s)", column,
		         column_name ? column_name : "?");
	va_start(ap, fmt);
	r = wb_error_setv(err, EBADMSG, name, line, field, fmt, ap);
	va_end(ap);
	return r;
}

/*
 * The file's rate from its t_s column: it must start at 0 and step
 * uniformly (wb_csv_time_rate).
 */
static int file_rate(const wb_csv *csv, const char *name, double *ret_rate, wb_error *err)
{
	const double *t = wb_csv_column(csv, 0);
	const size_t n = wb_csv_rows(csv);

	if (n < 2)
		return bad(err, name, 2, 1, "t_s",
		           "one sample: a repetition needs more to have a rate");
	double dt = (t[n - 1] - t[0]) / (double)(n - 1);
	if (fabs(t[0]) > 0.01 * fabs(dt))
		return bad(err, name, 2, 1, "t_s", "the first sample must be at 0 s, got %g", t[0]);
	return wb_csv_time_rate(csv, 0, name, ret_rate, err);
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
                         size_t n, double frate, double rate_hz, const char *name,
                         wb_error *ret_err)
{
	int r;

	t->file_rate_hz = frate;
	t->rate_hz = rate_hz;
	t->resampled = fabs(frate - rate_hz) > WB_CSV_RATE_TOLERANCE * rate_hz;
	t->file_n = n;
	for (int c = 0; c < WB_REPFILE_CHANNELS; c++)
		t->file_ch[c] = src[c];
	if (!t->resampled) {
		t->n = n;
		for (int c = 0; c < WB_REPFILE_CHANNELS; c++)
			t->ch[c] = src[c];
		return 0;
	}
	/* A file cannot ask the resampler for more than an oversampled
	 * acquisition gives (a tampered rate of 3 Hz would ask for 580 MB). */
	if (frate > rate_hz * WB_REPFILE_MAX_RATE_RATIO ||
	    rate_hz > frate * WB_REPFILE_MAX_RATE_RATIO)
		return bad(ret_err, name, 0, 0, NULL,
		           "recorded at %g Hz, more than %d times from the %g Hz it is analysed at",
		           frate, WB_REPFILE_MAX_RATE_RATIO, rate_hz);
	r = wb_resample_len(frate, rate_hz, n, &t->n);
	if (r < 0)
		return bad(ret_err, name, 0, 0, NULL,
		           "a rate of %g Hz cannot be converted to %g Hz", frate, rate_hz);
	for (int c = 0; c < WB_REPFILE_CHANNELS; c++) {
		size_t got;
		t->ch[c] = t->own[c] = malloc((t->n ? t->n : 1) * sizeof(double));
		if (!t->own[c])
			return wb_error_errno(ret_err, ENOMEM, name);
		r = wb_resample_trace_held(frate, rate_hz, WB_RESAMPLE_VHQ, src[c], n, t->own[c],
		                           t->n, &got);
		if (r < 0 || got != t->n)
			return wb_error_set(ret_err, r < 0 ? -r : EIO, name, 0, NULL,
			                    "resampling from %g Hz to %g Hz failed", frate,
			                    rate_hz);
	}
	return 0;
}

int wb_repfile_from_csv(wb_csv *csv, double rate_hz, unsigned flags, const char *name,
                        struct wb_repfile *ret, wb_error *ret_err)
{
	struct wb_repfile t;
	const double *src[WB_REPFILE_CHANNELS];
	size_t n = wb_csv_rows(csv);
	double frate = 0;
	int r;

	if (!(flags & WB_REPFILE_OWN_RATE) && (!(rate_hz > 0) || !isfinite(rate_hz)))
		return wb_error_errno(ret_err, EINVAL, name);
	if (wb_csv_columns(csv) != WB_REPFILE_CHANNELS + 1)
		return bad(ret_err, name, 1, 0, NULL,
		           "%zu columns, expected the %d of t_s,sg0,...,trigger",
		           wb_csv_columns(csv), WB_REPFILE_CHANNELS + 1);
	for (size_t c = 0; c <= WB_REPFILE_CHANNELS; c++)
		if (strcmp(wb_csv_column_name(csv, c), wb_repfile_header[c]) != 0)
			return bad(ret_err, name, 1, c + 1, wb_csv_column_name(csv, c),
			           "expected column \"%s\" here (header t_s,sg0,sg1,sg2,sg3,sg4,sg5,"
			           "v_motor,v_shunt,trigger)",
			           wb_repfile_header[c]);
	r = file_rate(csv, name, &frate, ret_err);
	if (r < 0)
		return r;

	memset(&t, 0, sizeof(t));
	for (int c = 0; c < WB_REPFILE_CHANNELS; c++)
		src[c] = wb_csv_column(csv, c + 1);
	r = take_channels(&t, src, n, frate, flags & WB_REPFILE_OWN_RATE ? frate : rate_hz, name,
	                  ret_err);
	if (r < 0) {
		wb_repfile_clear(&t);
		return r;
	}
	t.csv = csv;
	*ret = t;
	return 0;
}

int wb_repfile_from_trace(wb_trace *tr, double rate_hz, unsigned flags, const char *name,
                          struct wb_repfile *ret, wb_error *ret_err)
{
	struct wb_repfile t;
	const double *src[WB_REPFILE_CHANNELS];
	size_t frames = wb_trace_frames(tr);
	double frate = wb_trace_get_info(tr)->sample_rate_hz;
	int r;

	if (wb_trace_truncated(tr) && !(flags & WB_REPFILE_ALLOW_TRUNCATED)) {
		char tail[WB_ERROR_MESSAGE_MAX / 2];
		wb_trace_format_tail(tr, tail, sizeof(tail));
		return bad(ret_err, name, 0, 0, NULL,
		           "%s (cut short while recording; its whole blocks can be used on purpose, "
		           "see --allow-truncated)",
		           tail);
	}
	for (int c = 0; c < WB_REPFILE_CHANNELS; c++) {
		long i = wb_trace_find_channel(tr, wb_repfile_header[c + 1]);
		if (i < 0)
			return bad(ret_err, name, 0, 0, NULL, "the trace has no channel \"%s\"",
			           wb_repfile_header[c + 1]);
		src[c] = wb_trace_channel(tr, (size_t)i);
	}
	if (frames < 2)
		return bad(ret_err, name, 0, 0, NULL, "%zu frame%s: a repetition needs more",
		           frames, frames == 1 ? "" : "s");
	memset(&t, 0, sizeof(t));
	r = take_channels(&t, src, frames, frate, flags & WB_REPFILE_OWN_RATE ? frate : rate_hz,
	                  name, ret_err);
	if (r < 0) {
		wb_repfile_clear(&t);
		return r;
	}
	t.trace = tr;
	*ret = t;
	return 0;
}

enum kind { KIND_CSV, KIND_TRACE, KIND_XML };

/* What the file's first bytes say it is: a trace (its magic), XML (an ATI
 * calibration given where a repetition belongs), else a CSV, which the CSV
 * reader checks (and says why it cannot be opened). */
static enum kind file_kind(const char *path)
{
	char head[64];
	int fd = wb_open_regular(path, NULL);
	ssize_t n;
	size_t i = 0;

	if (fd < 0)
		return KIND_CSV;
	n = read(fd, head, sizeof(head));
	close(fd);
	if (n >= 8 && memcmp(head, "WBTRACE", 8) == 0)
		return KIND_TRACE;
	if (n >= 3 && memcmp(head, "\xef\xbb\xbf", 3) == 0)
		i = 3; /* a UTF-8 byte order mark */
	while (n > 0 && i < (size_t)n &&
	       (head[i] == ' ' || head[i] == '\t' || head[i] == '\r' || head[i] == '\n'))
		i++;
	return n > 0 && i < (size_t)n && head[i] == '<' ? KIND_XML : KIND_CSV;
}

int wb_repfile_load(const char *path, double rate_hz, unsigned flags, struct wb_repfile *ret,
                    wb_error *ret_err)
{
	wb_trace *tr;
	wb_csv *csv;
	int r;

	switch (file_kind(path)) {
	case KIND_XML:
		return bad(ret_err, path, 1, 0, NULL,
		           "an XML file (an ATI calibration?), not a repetition: a repetition is a "
		           "CSV file (t_s,sg0,...,trigger) or a trace file; a calibration is named by "
		           "the rig file's sensor.calibration");
	case KIND_TRACE:
		break;
	case KIND_CSV:
		goto csv;
	}
	{
		tr = wb_trace_open(path, 0, ret_err);
		if (!tr)
			return -errno;
		r = wb_repfile_from_trace(tr, rate_hz, flags, path, ret, ret_err);
		if (r < 0)
			wb_trace_free(tr);
		return r;
	}
csv:
	csv = wb_csv_read_file(path, ret_err);
	if (!csv)
		return -errno;
	r = wb_repfile_from_csv(csv, rate_hz, flags, path, ret, ret_err);
	if (r < 0)
		wb_csv_free(csv);
	return r;
}

int wb_repfile_write(FILE *f, double rate_hz, const double *const ch[WB_REPFILE_CHANNELS], size_t n)
{
	char buf[WB_NUMBER_MAX];

	for (size_t c = 0; c <= WB_REPFILE_CHANNELS; c++)
		fprintf(f, "%s%c", wb_repfile_header[c], c == WB_REPFILE_CHANNELS ? '\n' : ',');
	for (size_t i = 0; i < n; i++) {
		if (wb_number_format((double)i / rate_hz, buf, sizeof(buf)) < 0)
			return -EDOM;
		fputs(buf, f);
		for (int c = 0; c < WB_REPFILE_CHANNELS; c++) {
			if (wb_number_format(ch[c][i], buf, sizeof(buf)) < 0)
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
	wb_error err;
};

struct loader {
	pthread_mutex_t lock;
	pthread_cond_t cond;
	size_t n, next, current, ahead;
	wb_repfile_load_fn load;
	void *user;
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
		s.r = l->load(i, &s.t, &s.err, l->user);
		pthread_mutex_lock(&l->lock);
		l->slots[i] = s;
		pthread_cond_broadcast(&l->cond);
	}
	pthread_mutex_unlock(&l->lock);
	return NULL;
}

int wb_repfile_load_all(size_t n, unsigned threads, wb_repfile_load_fn load,
                        wb_repfile_take_fn take, void *user, wb_error *ret_err)
{
	struct loader l = {
		.lock = PTHREAD_MUTEX_INITIALIZER,
		.cond = PTHREAD_COND_INITIALIZER,
		.n = n,
		.load = load,
		.user = user,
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
		return wb_error_errno(ret_err, ENOMEM, NULL);
	for (; started < threads && started < n; started++)
		if (pthread_create(&tid[started], NULL, load_worker, &l) != 0)
			break;
	if (started == 0 && n > 0) {
		free(l.slots);
		return wb_error_errno(ret_err, EAGAIN, NULL);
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
			r = take(i, &t, ret_err, user);
		}
		if (r != 0)
			break;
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
	for (int k = 0; k < WB_GAUGES; k++)
		rep.tare_gauge[k] = t->resampled ? t->file_ch[k] : NULL;
	rep.tare_n = t->resampled ? t->file_n : 0;
	rep.tare_rate_hz = t->resampled ? t->file_rate_hz : 0;
	return rep;
}

void wb_repfile_trace_info(const struct wb_rig *rig, double rate_hz, uint32_t oversampling,
                           const char *cal_serial, const uint8_t cal_sha256[WB_SHA256_DIGEST_SIZE],
                           const char *params_json,
                           struct wb_trace_channel ret_chans[WB_REPFILE_CHANNELS],
                           struct wb_trace_info *ret_info)
{
	unsigned daq[WB_REPFILE_CHANNELS];

	memcpy(daq, rig->channels.gauges, sizeof(rig->channels.gauges));
	daq[6] = rig->channels.motor_voltage;
	daq[7] = rig->channels.shunt;
	daq[8] = rig->channels.trigger;
	memset(ret_chans, 0, WB_REPFILE_CHANNELS * sizeof(*ret_chans));
	for (int c = 0; c < WB_REPFILE_CHANNELS; c++) {
		snprintf(ret_chans[c].name, sizeof(ret_chans[c].name), "%s",
		         wb_repfile_header[c + 1]);
		snprintf(ret_chans[c].unit, sizeof(ret_chans[c].unit), "V");
		ret_chans[c].daq_channel = daq[c];
	}
	memset(ret_info, 0, sizeof(*ret_info));
	ret_info->n_channels = WB_REPFILE_CHANNELS;
	ret_info->channels = ret_chans;
	ret_info->sample_rate_hz = rate_hz;
	ret_info->oversampling = oversampling;
	memcpy(ret_info->calibration_sha256, cal_sha256, WB_SHA256_DIGEST_SIZE);
	ret_info->calibration_serial = cal_serial;
	ret_info->params_json = params_json;
	ret_info->rig_text = rig->text;
}
