/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * The Comedi source ([daq] source = comedi): the DAQ card, through
 * comedilib, behind lib/source.h.
 *
 * Everything that can be refused is refused when the source is made, so
 * that wingbenchd will not start on a rig it cannot run: the device (not
 * there, no board attached, no permission), the analog-input subdevice and
 * its reference (daq.aref), the channels, an input range that holds
 * +-daq.range_v, the calibration (the board's own polynomials; a
 * soft-calibrated board's calibration file), and the command itself:
 * hand-built (scan_begin TRIG_TIMER at the exact period, convert TRIG_NOW
 * or, where the board has only a timer, its fastest; stop TRIG_NONE) and
 * put to comedi_command_test(), whose answer must keep the period to the
 * nanosecond (comedi_get_cmd_generic_timed() would round 2000 Hz to
 * 1984 Hz on comedi_test: a rate the driver rounds is refused, naming
 * both). Then the motor drive, an analog output written with
 * comedi_data_write() (or none).
 *
 * Each start sets the read buffer (WB_SOURCE_BUFFER_S of scans, within
 * the subdevice's maximum: the size stays with the subdevice, so it is
 * set every time) and issues the command; stop cancels it. read() polls
 * the card (comedi_poll, where the driver has it, so samples do not sit in
 * its FIFO), waits for the file descriptor, reads what there is, carries
 * the bytes of a scan that a read ended inside of (reads end at any byte)
 * and hands whole scans on as frames; with [daq] oversample it decimates
 * them first (wb_decimate, libsoxr). An overrun (read() fails with EPIPE
 * once the buffer's last sample is delivered; the driver has stopped) is
 * -EPIPE, sticky until the next start: samples are never dropped
 * silently. read() allocates nothing and waits for nothing but the
 * device.
 */
#include "source-comedi.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "clock.h"
#include "resample.h"
#include "rig.h"
#include "source-private.h"

/* Scans one read() takes at most (the bytes of a partial scan besides). */
#define READ_SCANS 4096
/* When the buffer is empty, read() sleeps a period of frames (or what is
 * left of its timeout), then moves what sits in the card's FIFO
 * (comedi_poll, where the driver can) and takes the block: one wake-up a
 * period, not one at each of the card's interrupts. */
#define PERIOD_MS ((int)(WB_SOURCE_PERIOD_S * 1000))

/* The decimator: output samples one block makes, blocks of zeros it is
 * warmed up with, blocks of output its queue holds. */
#define DECIM_BLOCK_OUT 64
#define DECIM_WARMUP_BLOCKS 128
#define DECIM_QUEUE_BLOCKS 8

struct comedi_src {
	wb_source pub;
	const wb_rig *rig;
	comedi_t *dev;
	int fd;
	unsigned subdev;
	char what[128];            /* "/dev/comedi0 (comedi_test)", for messages */
	comedi_calibration_t *cal; /* a soft-calibrated board's, while made */
	bool cal_read;

	/* The command, as comedi_command_test() left it. */
	comedi_cmd cmd;
	unsigned chanlist[WB_SOURCE_CHANNELS];
	struct wb_comedi_scan scan;
	size_t scan_bytes;
	unsigned buffer_bytes; /* asked for at each start */
	bool can_poll;         /* comedi_poll works on this driver, so far */

	/* The reader's, between start and stop. */
	atomic_bool started;
	unsigned char *raw; /* READ_SCANS scans and a partial one */
	size_t carry;       /* bytes of a partial scan at raw[0] */
	double *scratch;    /* READ_SCANS frames, when oversampling */
	wb_decimate *dec;   /* NULL: no oversampling */
	uint64_t handed;    /* frames handed on since the start */
	int error;          /* sticky: -EPIPE, a device error */

	/* The motor drive. */
	bool drive;
	unsigned ao_subdev, ao_chan, ao_range;
	lsampl_t ao_maxdata;
	comedi_polynomial_t ao_poly;
	double max_v;
};

static const struct wb_source_ops comedi_ops;

/* ---- what needs no device ----------------------------------------------- */

int wb_comedi_period_ns(double rate_hz, unsigned *ret_ns)
{
	if (!(rate_hz > 0) || !isfinite(rate_hz))
		return -ERANGE;
	double p = 1e9 / rate_hz;
	if (!(p >= 1 && p <= (double)UINT_MAX))
		return -ERANGE;
	double whole = round(p);
	if (1e9 / whole != rate_hz)
		return -EDOM;
	*ret_ns = (unsigned)whole;
	return 0;
}

static const char *src_name(unsigned src)
{
	switch (src) {
	case TRIG_NONE:
		return "none";
	case TRIG_NOW:
		return "now";
	case TRIG_FOLLOW:
		return "follow";
	case TRIG_TIMER:
		return "timer";
	case TRIG_COUNT:
		return "count";
	case TRIG_EXT:
		return "ext";
	case TRIG_INT:
		return "int";
	default:
		return "several";
	}
}

int wb_comedi_check_command(const comedi_cmd *want, const comedi_cmd *got, int test_ret,
                            const char *what, const char *rig_path, size_t rate_line, unsigned mult,
                            wb_error *ret_err)
{
	if (got->start_src != want->start_src || got->scan_begin_src != want->scan_begin_src ||
	    got->convert_src != want->convert_src || got->scan_end_src != want->scan_end_src ||
	    got->stop_src != want->stop_src)
		return wb_error_set(ret_err, EINVAL, NULL, 0, NULL,
		                    "%s does not take the command's triggers (start %s, scan_begin "
		                    "%s, convert %s, scan_end %s, stop %s): its driver left start "
		                    "%s, scan_begin %s, convert %s, scan_end %s, stop %s",
		                    what, src_name(want->start_src), src_name(want->scan_begin_src),
		                    src_name(want->convert_src), src_name(want->scan_end_src),
		                    src_name(want->stop_src), src_name(got->start_src),
		                    src_name(got->scan_begin_src), src_name(got->convert_src),
		                    src_name(got->scan_end_src), src_name(got->stop_src));
	if (got->scan_begin_arg != want->scan_begin_arg) {
		char how[96] = "";
		double asked = 1e9 / want->scan_begin_arg;
		if (mult > 1)
			snprintf(how, sizeof(how), " (daq.rate_hz %.15g Hz x daq.oversample %u)",
			         asked / mult, mult);
		return wb_error_set(ret_err, EINVAL, rig_path, rate_line, "daq.rate_hz",
		                    "%s would sample at %.3f Hz (a scan period of %u ns), not at "
		                    "the %.15g Hz asked for%s (%u ns): its timer cannot give that "
		                    "rate exactly; choose one it can",
		                    what, got->scan_begin_arg ? 1e9 / got->scan_begin_arg : 0.0,
		                    got->scan_begin_arg, asked, how, want->scan_begin_arg);
	}
	if (test_ret != 0 || got->start_arg != want->start_arg ||
	    got->scan_end_arg != want->scan_end_arg || got->stop_arg != want->stop_arg ||
	    got->chanlist_len != want->chanlist_len)
		return wb_error_set(ret_err, EINVAL, NULL, 0, NULL,
		                    "%s refuses the command (comedi_command_test stopped at step %d%s)",
		                    what, test_ret,
		                    test_ret == 5 ? ": the channel list, its order or its ranges"
		                                  : "");
	return 0;
}

size_t wb_comedi_scan_bytes(const struct wb_comedi_scan *sc)
{
	return sc->n * sc->sample_bytes;
}

double wb_comedi_volts(const struct wb_comedi_scan *sc, unsigned i, lsampl_t raw)
{
	if (raw == 0)
		return sc->rail_lo_v[i];
	if (raw >= sc->maxdata[i])
		return sc->rail_hi_v[i];
	return comedi_to_physical(raw, &sc->poly[i]);
}

size_t wb_comedi_decode(const struct wb_comedi_scan *sc, const void *buf, size_t len, size_t max,
                        double *frames)
{
	const size_t sb = wb_comedi_scan_bytes(sc);
	const unsigned char *p = buf;
	size_t n = sb ? len / sb : 0;

	if (n > max)
		n = max;
	for (size_t k = 0; k < n; k++, p += sb) {
		double *fr = frames + k * WB_SOURCE_CHANNELS;
		for (unsigned c = 0; c < WB_SOURCE_CHANNELS; c++)
			fr[c] = 0;
		for (unsigned i = 0; i < sc->n; i++) {
			lsampl_t raw;
			if (sc->sample_bytes == sizeof(lsampl_t)) {
				memcpy(&raw, p + i * sizeof(lsampl_t), sizeof(raw));
			} else {
				sampl_t s16;
				memcpy(&s16, p + i * sizeof(sampl_t), sizeof(s16));
				raw = s16;
			}
			fr[sc->column[i]] = wb_comedi_volts(sc, i, raw);
		}
	}
	return n;
}

ssize_t wb_comedi_read_scans(const struct wb_comedi_scan *sc, int fd, unsigned char *buf,
                             size_t *carry, size_t want, double *frames)
{
	const size_t sb = wb_comedi_scan_bytes(sc);
	ssize_t n;

	do
		n = read(fd, buf + *carry, want * sb - *carry);
	while (n < 0 && errno == EINTR);
	if (n < 0)
		return errno == EAGAIN || errno == EWOULDBLOCK ? 0 : -errno;
	if (n == 0)
		return -EIO;
	*carry += (size_t)n;
	size_t got = wb_comedi_decode(sc, buf, *carry, want, frames);
	size_t used = got * sb;
	*carry -= used;
	if (*carry)
		memmove(buf, buf + used, *carry);
	return (ssize_t)got;
}

/* ---- decimation --------------------------------------------------------- */

struct wb_decimate {
	unsigned factor;
	size_t block;   /* input frames of a block */
	size_t max_out; /* output of a block, at most, per column */
	unsigned nw;
	unsigned col[WB_SOURCE_CHANNELS];
	wb_resample *rs[WB_SOURCE_CHANNELS];
	double *in;  /* nw blocks */
	double *out; /* nw * max_out */
	size_t fill; /* frames in the block being filled */
	uint64_t fed, emitted, keep_from;
	bool hold; /* the next push begins a repetition */
	double *queue;
	size_t qcap, qhead, qlen; /* frames */
	int error;
};

/* Runs the block through every column's resampler; queues the output
 * from keep_from on. */
static int decimate_block(wb_decimate *d)
{
	size_t got = 0;

	for (unsigned w = 0; w < d->nw; w++) {
		size_t g;
		int r = wb_resample_process(d->rs[w], d->in + w * d->block, d->block,
		                            d->out + w * d->max_out, d->max_out, &g);
		if (r < 0 || (w > 0 && g != got))
			return d->error = r < 0 ? r : -EIO;
		got = g;
	}
	for (size_t k = 0; k < got; k++) {
		if (d->emitted + k < d->keep_from)
			continue;
		if (d->qlen == d->qcap)
			return d->error = -ENOBUFS; /* room() keeps this from happening */
		double *fr = d->queue + ((d->qhead + d->qlen) % d->qcap) * WB_SOURCE_CHANNELS;
		for (unsigned c = 0; c < WB_SOURCE_CHANNELS; c++)
			fr[c] = 0;
		for (unsigned w = 0; w < d->nw; w++)
			fr[d->col[w]] = d->out[w * d->max_out + k];
		d->qlen++;
	}
	d->emitted += got;
	d->fed += d->block;
	d->fill = 0;
	return 0;
}

wb_decimate *wb_decimate_free(wb_decimate *d)
{
	if (!d)
		return NULL;
	for (unsigned w = 0; w < d->nw; w++)
		wb_resample_free(d->rs[w]);
	free(d->in);
	free(d->out);
	free(d->queue);
	free(d);
	return NULL;
}

void wb_decimate_restart(wb_decimate *d)
{
	d->fill = 0;
	d->qhead = d->qlen = 0;
	d->hold = true;
	/* fed is whole blocks, so whole output samples */
	d->keep_from = d->fed / d->factor + WB_RESAMPLE_HOLD;
}

wb_decimate *wb_decimate_new(double in_rate_hz, unsigned factor,
                             const bool wired[WB_SOURCE_CHANNELS])
{
	wb_decimate *d;

	if (factor < 2 || factor > 64 || !(in_rate_hz > 0) || !isfinite(in_rate_hz) || !wired) {
		errno = EINVAL;
		return NULL;
	}
	d = calloc(1, sizeof(*d));
	if (!d)
		return NULL;
	d->factor = factor;
	d->block = (size_t)factor * DECIM_BLOCK_OUT;
	for (unsigned c = 0; c < WB_SOURCE_CHANNELS; c++)
		if (wired[c])
			d->col[d->nw++] = c;
	for (unsigned w = 0; w < d->nw; w++) {
		d->rs[w] = wb_resample_new(in_rate_hz, in_rate_hz / factor, WB_RESAMPLE_DEFAULT,
		                           d->block);
		if (!d->rs[w]) {
			d->nw = w;
			goto fail;
		}
	}
	d->max_out = d->nw ? wb_resample_max_out(d->rs[0]) : DECIM_BLOCK_OUT + 2;
	d->qcap = DECIM_QUEUE_BLOCKS * d->max_out;
	d->in = calloc((size_t)(d->nw ? d->nw : 1) * d->block, sizeof(double));
	d->out = calloc((size_t)(d->nw ? d->nw : 1) * d->max_out, sizeof(double));
	d->queue = calloc(d->qcap * WB_SOURCE_CHANNELS, sizeof(double));
	if (!d->in || !d->out || !d->queue)
		goto fail;
	/* soxr's queues grow over a stream's first blocks: grow them now.
	 * Nothing of this is kept (keep_from). */
	d->keep_from = UINT64_MAX;
	for (int b = 0; b < DECIM_WARMUP_BLOCKS; b++)
		if (decimate_block(d) < 0)
			goto fail;
	wb_decimate_restart(d);
	return d;

fail:
	wb_decimate_free(d);
	errno = ENOMEM;
	return NULL;
}

size_t wb_decimate_room(const wb_decimate *d)
{
	size_t blocks = (d->qcap - d->qlen) / d->max_out;
	size_t room = blocks * d->block;
	return room > d->fill ? room - d->fill : 0;
}

int wb_decimate_push(wb_decimate *d, const double *frames, size_t n)
{
	if (d->error)
		return d->error;
	if (n > wb_decimate_room(d))
		return -EINVAL;
	if (n == 0)
		return 0;
	if (d->hold) {
		/* The repetition's first frame, held for WB_RESAMPLE_HOLD
		 * output samples: whole blocks, as fill is 0 here. */
		for (size_t b = 0; b < WB_RESAMPLE_HOLD / DECIM_BLOCK_OUT; b++) {
			for (unsigned w = 0; w < d->nw; w++)
				for (size_t i = 0; i < d->block; i++)
					d->in[w * d->block + i] = frames[d->col[w]];
			if (decimate_block(d) < 0)
				return d->error;
		}
		d->hold = false;
	}
	for (size_t i = 0; i < n; i++) {
		const double *fr = frames + i * WB_SOURCE_CHANNELS;
		for (unsigned w = 0; w < d->nw; w++)
			d->in[w * d->block + d->fill] = fr[d->col[w]];
		if (++d->fill == d->block && decimate_block(d) < 0)
			return d->error;
	}
	return 0;
}

size_t wb_decimate_pop(wb_decimate *d, double *frames, size_t max)
{
	size_t n = d->qlen < max ? d->qlen : max;

	for (size_t k = 0; k < n; k++) {
		memcpy(frames + k * WB_SOURCE_CHANNELS, d->queue + d->qhead * WB_SOURCE_CHANNELS,
		       WB_SOURCE_CHANNELS * sizeof(double));
		d->qhead = (d->qhead + 1) % d->qcap;
	}
	d->qlen -= n;
	return n;
}

/* ---- construction -------------------------------------------------------- */

/* An error about the rig file's key (NULL: none): the file and the key's
 * line. */
static int rig_fail(wb_error *ret_err, const wb_rig *rig, int code, const char *key,
                    const char *fmt, ...) __attribute__((format(printf, 5, 6)));

static int rig_fail(wb_error *ret_err, const wb_rig *rig, int code, const char *key,
                    const char *fmt, ...)
{
	long line = key ? wb_rig_key_line(rig, key) : 0;
	va_list ap;
	int r;

	va_start(ap, fmt);
	r = wb_error_setv(ret_err, code, rig->path, line > 0 ? (size_t)line : 0, key, fmt, ap);
	va_end(ap);
	return r;
}

static const char *subdevice_type_name(int type)
{
	switch (type) {
	case COMEDI_SUBD_UNUSED:
		return "unused";
	case COMEDI_SUBD_AI:
		return "an analog input";
	case COMEDI_SUBD_AO:
		return "an analog output";
	case COMEDI_SUBD_DI:
		return "a digital input";
	case COMEDI_SUBD_DO:
		return "a digital output";
	case COMEDI_SUBD_DIO:
		return "a digital I/O";
	case COMEDI_SUBD_COUNTER:
		return "a counter";
	case COMEDI_SUBD_TIMER:
		return "a timer";
	default:
		return "of another kind";
	}
}

static int open_device(struct comedi_src *c, wb_error *ret_err)
{
	const wb_rig *rig = c->rig;
	const char *dev = rig->daq.device;
	const char *hint = "";

	errno = 0;
	c->dev = comedi_open(dev);
	if (!c->dev) {
		int e = errno ? errno : ENODEV;
		if (e == ENOENT)
			hint = " (is the board's driver loaded?)";
		else if (e == ENODEV)
			hint = ": no board is attached to it (comedi_config)";
		else if (e == EACCES || e == EPERM)
			hint = " (the udev rule gives /dev/comedi* to the wingbench group)";
		return rig_fail(ret_err, rig, e, "daq.device", "cannot open %s: %s%s", dev,
		                strerror(e), hint);
	}
	c->fd = comedi_fileno(c->dev);
	/* comedilib opens it neither close-on-exec nor non-blocking */
	int fl = fcntl(c->fd, F_GETFL);
	if (fcntl(c->fd, F_SETFD, FD_CLOEXEC) < 0 || fl < 0 ||
	    fcntl(c->fd, F_SETFL, fl | O_NONBLOCK) < 0)
		return rig_fail(ret_err, rig, errno, "daq.device", "%s: %s", dev, strerror(errno));
	snprintf(c->what, sizeof(c->what), "%s (%s)", dev, comedi_get_board_name(c->dev));
	return 0;
}

/* The polynomial of a channel's range, direction dir: the board's own
 * (hardware-calibrated), or its calibration file's. key: what to blame. */
static int converter(struct comedi_src *c, unsigned sub, unsigned chan, unsigned range,
                     enum comedi_conversion_direction dir, const char *key,
                     comedi_polynomial_t *ret, wb_error *ret_err)
{
	int flags = comedi_get_subdevice_flags(c->dev, sub);

	if (flags >= 0 && (flags & SDF_SOFT_CALIBRATED)) {
		if (!c->cal_read) {
			char *path = comedi_get_default_calibration_path(c->dev);
			c->cal_read = true;
			c->cal = path ? comedi_parse_calibration_file(path) : NULL;
			if (!c->cal) {
				int r = rig_fail(ret_err, c->rig, EINVAL, "daq.device",
				                 "%s is calibrated in software and its calibration file "
				                 "%s cannot be read: comedi_soft_calibrate writes it",
				                 c->what, path ? path : "(none)");
				free(path);
				return r;
			}
			free(path);
		}
		if (!c->cal)
			return -EINVAL;
		if (comedi_get_softcal_converter(sub, chan, range, dir, c->cal, ret) < 0)
			return rig_fail(ret_err, c->rig, EINVAL, key,
			                "%s: its calibration file has nothing for subdevice %u "
			                "channel %u range %u",
			                c->what, sub, chan, range);
		return 0;
	}
	if (comedi_get_hardcal_converter(c->dev, sub, chan, range, dir, ret) < 0)
		return rig_fail(ret_err, c->rig, EIO, key,
		                "%s: no conversion to volts for subdevice %u channel %u range %u",
		                c->what, sub, chan, range);
	return 0;
}

/* The subdevice's ranges, for a message. */
static void list_ranges(struct comedi_src *c, unsigned sub, unsigned chan, char *buf, size_t size)
{
	int n = comedi_get_n_ranges(c->dev, sub, chan);
	size_t o = 0;

	buf[0] = '\0';
	for (int i = 0; i < n && o < size; i++) {
		comedi_range *rg = comedi_get_range(c->dev, sub, chan, (unsigned)i);
		if (rg)
			o += (size_t)snprintf(buf + o, size - o, "%s%g to %g%s", i ? ", " : "",
			                      rg->min, rg->max, rg->unit == UNIT_volt ? " V" : "");
	}
}

/* The frame column's channel and its rig key; NONE for a gauge not
 * wired. */
static unsigned column_channel(const wb_rig *rig, unsigned col, const char **ret_key)
{
	if (col < WB_RIG_GAUGES) {
		*ret_key = "channels.gauges";
		return rig->channels.gauges[col];
	}
	switch (col) {
	case 6:
		*ret_key = "channels.motor_voltage";
		return rig->channels.motor_voltage;
	case 7:
		*ret_key = "channels.shunt";
		return rig->channels.shunt;
	default:
		*ret_key = "channels.trigger";
		return rig->channels.trigger;
	}
}

static const unsigned aref_flag[] = { SDF_DIFF, SDF_GROUND, SDF_COMMON, SDF_OTHER };
static const unsigned aref_comedi[] = { AREF_DIFF, AREF_GROUND, AREF_COMMON, AREF_OTHER };

static int setup_input(struct comedi_src *c, wb_error *ret_err)
{
	const wb_rig *rig = c->rig;
	const unsigned sub = rig->daq.subdevice;
	int nsub = comedi_get_n_subdevices(c->dev);
	char list[160];
	int r;

	if (nsub < 0 || sub >= (unsigned)nsub)
		return rig_fail(ret_err, rig, EINVAL, "daq.subdevice",
		                "%s has %d subdevices (0 to %d), not %u", c->what, nsub, nsub - 1,
		                sub);
	int type = comedi_get_subdevice_type(c->dev, sub);
	if (type != COMEDI_SUBD_AI)
		return rig_fail(ret_err, rig, EINVAL, "daq.subdevice",
		                "subdevice %u of %s is %s, not an analog input", sub, c->what,
		                subdevice_type_name(type));
	int flags = comedi_get_subdevice_flags(c->dev, sub);
	if (flags < 0 || !(flags & SDF_CMD_READ))
		return rig_fail(ret_err, rig, EINVAL, "daq.subdevice",
		                "subdevice %u of %s takes no streaming commands: it cannot "
		                "acquire hardware-timed",
		                sub, c->what);
	const unsigned aref = (unsigned)rig->daq.aref;
	if (!((unsigned)flags & aref_flag[aref])) {
		size_t o = 0;
		list[0] = '\0';
		for (unsigned a = 0; a < 4; a++)
			if ((unsigned)flags & aref_flag[a])
				o += (size_t)snprintf(list + o, sizeof(list) - o, "%s%s",
				                      o ? ", " : "",
				                      wb_rig_aref_name((enum wb_rig_aref)a));
		return rig_fail(ret_err, rig, EINVAL, "daq.aref",
		                "subdevice %u of %s has no %s inputs (it offers %s)", sub, c->what,
		                wb_rig_aref_name(rig->daq.aref), o ? list : "none");
	}
	int nchan = comedi_get_n_channels(c->dev, sub);

	c->subdev = sub;
	c->scan.sample_bytes = (flags & SDF_LSAMPL) ? sizeof(lsampl_t) : sizeof(sampl_t);
	c->scan.n = 0;
	for (unsigned col = 0; col < WB_SOURCE_CHANNELS; col++) {
		const char *key;
		unsigned ch = column_channel(rig, col, &key);
		if (ch == WB_RIG_CHANNEL_NONE)
			continue;
		if (nchan < 0 || ch >= (unsigned)nchan)
			return rig_fail(ret_err, rig, EINVAL, key,
			                "channel %u: subdevice %u of %s has %d channels, 0 to %d",
			                ch, sub, c->what, nchan, nchan - 1);
		int range = comedi_find_range(c->dev, sub, ch, UNIT_volt, -rig->daq.range_v,
		                              rig->daq.range_v);
		if (range < 0) {
			list_ranges(c, sub, ch, list, sizeof(list));
			return rig_fail(ret_err, rig, EINVAL, "daq.range_v",
			                "no input range of channel %u of %s holds -%g to %g V "
			                "(its ranges: %s)",
			                ch, c->what, rig->daq.range_v, rig->daq.range_v, list);
		}
		comedi_range *rg = comedi_get_range(c->dev, sub, ch, (unsigned)range);
		lsampl_t maxdata = comedi_get_maxdata(c->dev, sub, ch);
		if (!rg || maxdata == 0)
			return rig_fail(ret_err, rig, EIO, key,
			                "%s: channel %u has no range or maxdata", c->what, ch);
		const unsigned i = c->scan.n++;
		r = converter(c, sub, ch, (unsigned)range, COMEDI_TO_PHYSICAL, key,
		              &c->scan.poly[i], ret_err);
		if (r < 0)
			return r;
		c->scan.column[i] = col;
		c->scan.maxdata[i] = maxdata;
		c->scan.rail_lo_v[i] = rg->min;
		c->scan.rail_hi_v[i] = rg->max;
		c->chanlist[i] = CR_PACK(ch, (unsigned)range, aref_comedi[aref]);
	}
	c->scan_bytes = wb_comedi_scan_bytes(&c->scan);
	return 0;
}

/* The trigger sources the subdevice takes, for the command. */
static int command_sources(struct comedi_src *c, comedi_cmd *cmd, wb_error *ret_err)
{
	comedi_cmd mask;

	memset(&mask, 0, sizeof(mask));
	if (comedi_get_cmd_src_mask(c->dev, c->subdev, &mask) < 0)
		return rig_fail(ret_err, c->rig, errno ? errno : EIO, "daq.subdevice",
		                "%s: cannot ask which triggers subdevice %u takes: %s", c->what,
		                c->subdev, strerror(errno ? errno : EIO));
	if (!(mask.scan_begin_src & TRIG_TIMER) || !(mask.start_src & TRIG_NOW) ||
	    !(mask.stop_src & TRIG_NONE) || !(mask.scan_end_src & TRIG_COUNT) ||
	    !(mask.convert_src & (TRIG_NOW | TRIG_TIMER)))
		return rig_fail(ret_err, c->rig, EINVAL, "daq.subdevice",
		                "subdevice %u of %s cannot run a timed scan without end (it takes "
		                "start 0x%x, scan_begin 0x%x, convert 0x%x, scan_end 0x%x, stop 0x%x; "
		                "wingbench needs start now, scan_begin timer, convert now or timer, "
		                "scan_end count, stop none)",
		                c->subdev, c->what, mask.start_src, mask.scan_begin_src,
		                mask.convert_src, mask.scan_end_src, mask.stop_src);
	cmd->start_src = TRIG_NOW;
	cmd->scan_begin_src = TRIG_TIMER;
	/* All channels of a scan at once where the board can; else its
	 * fastest convert timer (0: the driver raises it to its least). */
	cmd->convert_src = (mask.convert_src & TRIG_NOW) ? TRIG_NOW : TRIG_TIMER;
	cmd->scan_end_src = TRIG_COUNT;
	cmd->stop_src = TRIG_NONE;
	return 0;
}

static int setup_command(struct comedi_src *c, wb_error *ret_err)
{
	const wb_rig *rig = c->rig;
	const double acq_hz = rig->daq.rate_hz * rig->daq.oversample;
	const long rate_line = wb_rig_key_line(rig, "daq.rate_hz");
	comedi_cmd want, got;
	unsigned period;
	int r;

	r = wb_comedi_period_ns(acq_hz, &period);
	if (r < 0)
		return rig_fail(ret_err, rig, EINVAL, "daq.rate_hz",
		                "%.15g Hz%s has no scan period of whole nanoseconds (%.3f ns), "
		                "which a Comedi timer counts: choose a rate that divides 1 GHz",
		                acq_hz,
		                rig->daq.oversample > 1 ? " (daq.rate_hz x daq.oversample)" : "",
		                1e9 / acq_hz);
	memset(&want, 0, sizeof(want));
	r = command_sources(c, &want, ret_err);
	if (r < 0)
		return r;
	want.subdev = c->subdev;
	want.start_arg = 0;
	want.scan_begin_arg = period;
	want.convert_arg = 0;
	want.scan_end_arg = c->scan.n;
	want.stop_arg = 0;
	want.chanlist = c->chanlist;
	want.chanlist_len = c->scan.n;

	/* The driver adjusts a step at a time: as many passes as it takes. */
	got = want;
	r = 0;
	for (int pass = 0; pass < 5; pass++) {
		r = comedi_command_test(c->dev, &got);
		if (r <= 0)
			break;
	}
	if (r < 0)
		return rig_fail(ret_err, rig, errno ? errno : EIO, "daq.subdevice",
		                "%s: comedi_command_test: %s", c->what,
		                strerror(errno ? errno : EIO));
	r = wb_comedi_check_command(&want, &got, r, c->what, rig->path,
	                            rate_line > 0 ? (size_t)rate_line : 0, rig->daq.oversample,
	                            ret_err);
	if (r < 0)
		return r;
	c->cmd = got;
	c->cmd.chanlist = c->chanlist;

	/* WB_SOURCE_BUFFER_S of scans, a page at least */
	double bytes = ceil(WB_SOURCE_BUFFER_S * acq_hz) * (double)c->scan_bytes;
	c->buffer_bytes = bytes < (double)(INT_MAX / 2) ? (unsigned)bytes : (unsigned)(INT_MAX / 2);
	return 0;
}

/* Writes volts (within the range) to the drive's channel. */
static int drive_write(struct comedi_src *c, double volts)
{
	lsampl_t raw = comedi_from_physical(volts, &c->ao_poly);

	if (raw > c->ao_maxdata)
		raw = c->ao_maxdata;
	if (comedi_data_write(c->dev, c->ao_subdev, c->ao_chan, c->ao_range, AREF_GROUND, raw) < 0)
		return -(errno ? errno : EIO);
	return 0;
}

static int setup_drive(struct comedi_src *c, wb_error *ret_err)
{
	const wb_rig *rig = c->rig;
	const unsigned sub = rig->motor.drive_subdevice, chan = rig->motor.drive_channel;
	const char *none = "; [motor] drive = none when the technician runs the motor";
	int nsub = comedi_get_n_subdevices(c->dev);
	char list[160];
	int r;

	c->drive = false;
	if (rig->motor.drive == WB_RIG_DRIVE_NONE)
		return 0;
	if (nsub < 0 || sub >= (unsigned)nsub)
		return rig_fail(ret_err, rig, EINVAL, "motor.drive_subdevice",
		                "%s has %d subdevices (0 to %d), not %u%s", c->what, nsub, nsub - 1,
		                sub, none);
	int type = comedi_get_subdevice_type(c->dev, sub);
	if (type != COMEDI_SUBD_AO)
		return rig_fail(ret_err, rig, EINVAL, "motor.drive_subdevice",
		                "subdevice %u of %s is %s, not an analog output%s", sub, c->what,
		                subdevice_type_name(type), none);
	int nchan = comedi_get_n_channels(c->dev, sub);
	if (nchan < 0 || chan >= (unsigned)nchan)
		return rig_fail(ret_err, rig, EINVAL, "motor.drive_channel",
		                "channel %u: subdevice %u of %s has %d channels, 0 to %d", chan,
		                sub, c->what, nchan, nchan - 1);
	int range = comedi_find_range(c->dev, sub, chan, UNIT_volt, 0, rig->motor.max_v);
	if (range < 0) {
		list_ranges(c, sub, chan, list, sizeof(list));
		return rig_fail(ret_err, rig, EINVAL, "motor.max_v",
		                "no output range of channel %u of subdevice %u of %s holds 0 to %g V "
		                "(its ranges: %s)",
		                chan, sub, c->what, rig->motor.max_v, list);
	}
	r = converter(c, sub, chan, (unsigned)range, COMEDI_FROM_PHYSICAL, "motor.drive_subdevice",
	              &c->ao_poly, ret_err);
	if (r < 0)
		return r;
	c->ao_subdev = sub;
	c->ao_chan = chan;
	c->ao_range = (unsigned)range;
	c->ao_maxdata = comedi_get_maxdata(c->dev, sub, chan);
	c->max_v = rig->motor.max_v;
	r = drive_write(c, 0);
	if (r < 0)
		return rig_fail(ret_err, rig, -r, "motor.drive_subdevice",
		                "%s: cannot write 0 V to channel %u of subdevice %u: %s", c->what,
		                chan, sub, strerror(-r));
	c->drive = true;
	return 0;
}

static void comedi_src_free(wb_source *s)
{
	struct comedi_src *c = (struct comedi_src *)s;

	if (c->dev) {
		if (atomic_load_explicit(&c->started, memory_order_acquire))
			comedi_cancel(c->dev, c->subdev);
		if (c->drive)
			(void)drive_write(c, 0);
		comedi_close(c->dev);
	}
	if (c->cal)
		comedi_cleanup_calibration(c->cal);
	wb_decimate_free(c->dec);
	free(c->raw);
	free(c->scratch);
	free(c);
}

wb_source *wb_source_comedi_new(const struct wb_rig *rig, double speed, wb_error *ret_err)
{
	struct comedi_src *c;
	int r;

	if (speed != 1) {
		wb_error_invalid(ret_err, "speed",
		                 "a Comedi device acquires in real time only (speed 1), not at %g",
		                 speed);
		return NULL;
	}
	c = calloc(1, sizeof(*c));
	if (!c) {
		wb_error_errno(ret_err, ENOMEM, NULL);
		return NULL;
	}
	c->rig = rig;
	c->fd = -1;
	r = open_device(c, ret_err);
	if (r == 0)
		r = setup_input(c, ret_err);
	if (r == 0)
		r = setup_command(c, ret_err);
	if (r == 0)
		r = setup_drive(c, ret_err);
	if (r < 0)
		goto fail;
	if (c->cal) {
		comedi_cleanup_calibration(c->cal);
		c->cal = NULL;
	}

	c->raw = malloc((READ_SCANS + 1) * c->scan_bytes);
	if (rig->daq.oversample > 1) {
		bool wired[WB_SOURCE_CHANNELS] = { false };
		for (unsigned i = 0; i < c->scan.n; i++)
			wired[c->scan.column[i]] = true;
		c->scratch = malloc((size_t)READ_SCANS * WB_SOURCE_CHANNELS * sizeof(double));
		c->dec = wb_decimate_new(rig->daq.rate_hz * rig->daq.oversample,
		                         rig->daq.oversample, wired);
		if (!c->scratch || !c->dec) {
			r = wb_error_errno(ret_err, ENOMEM, NULL);
			goto fail;
		}
	}
	if (!c->raw) {
		r = wb_error_errno(ret_err, ENOMEM, NULL);
		goto fail;
	}

	double lo = -(double)INFINITY, hi = (double)INFINITY;
	for (unsigned i = 0; i < c->scan.n; i++) {
		lo = fmax(lo, c->scan.rail_lo_v[i]);
		hi = fmin(hi, c->scan.rail_hi_v[i]);
	}
	c->pub.ops = &comedi_ops;
	c->pub.info = (struct wb_source_info){
		.kind = "comedi",
		.rate_hz = rig->daq.rate_hz,
		.rail_lo_v = lo,
		.rail_hi_v = hi,
		.has_drive = c->drive,
	};
	return &c->pub;

fail:
	comedi_src_free(&c->pub);
	errno = -r;
	return NULL;
}

/* ---- acquiring ------------------------------------------------------------ */

static int comedi_src_start(wb_source *s, wb_error *ret_err)
{
	struct comedi_src *c = (struct comedi_src *)s;
	comedi_cmd cmd = c->cmd;
	unsigned want = c->buffer_bytes;
	int r;

	if (atomic_load_explicit(&c->started, memory_order_relaxed))
		return wb_error_set(ret_err, EBUSY, NULL, 0, NULL, "%s is acquiring already",
		                    c->what);
	/* The buffer stays as the last program left it: set it each time,
	 * within the subdevice's maximum. */
	int most = comedi_get_max_buffer_size(c->dev, c->subdev);
	if (most > 0 && want > (unsigned)most)
		want = (unsigned)most;
	if (comedi_set_buffer_size(c->dev, c->subdev, want) < 0)
		return wb_error_set(ret_err, errno ? errno : EIO, NULL, 0, NULL,
		                    "%s: cannot set the read buffer to %u bytes: %s", c->what, want,
		                    strerror(errno ? errno : EIO));
	if (c->drive) {
		r = drive_write(c, 0);
		if (r < 0)
			return wb_error_set(ret_err, -r, NULL, 0, NULL,
			                    "%s: cannot set the drive to 0 V: %s", c->what,
			                    strerror(-r));
	}
	c->carry = 0;
	c->handed = 0;
	c->error = 0;
	c->can_poll = true;
	if (c->dec)
		wb_decimate_restart(c->dec);
	if (comedi_command(c->dev, &cmd) < 0) {
		int e = errno ? errno : EIO;
		return wb_error_set(ret_err, e, NULL, 0, NULL, "%s: cannot start acquiring: %s%s",
		                    c->what, strerror(e),
		                    e == EBUSY ? " (another program is acquiring from it)" : "");
	}
	atomic_store_explicit(&c->started, true, memory_order_release);
	return 0;
}

/* What read() can take now: into frames, or through the decimator. 0:
 * nothing there; a negative errno. */
static ssize_t take(struct comedi_src *c, double *frames, size_t max)
{
	if (!c->dec)
		return wb_comedi_read_scans(&c->scan, c->fd, c->raw, &c->carry,
		                            max < READ_SCANS ? max : READ_SCANS, frames);
	size_t want = wb_decimate_room(c->dec);
	if (want > READ_SCANS)
		want = READ_SCANS;
	ssize_t n = want ? wb_comedi_read_scans(&c->scan, c->fd, c->raw, &c->carry, want,
	                                        c->scratch)
	                 : 0;
	if (n > 0) {
		int r = wb_decimate_push(c->dec, c->scratch, (size_t)n);
		if (r < 0)
			return r;
	}
	return n;
}

static ssize_t comedi_src_read(wb_source *s, double *frames, size_t max, int timeout_ms,
                               uint64_t *ret_first_index)
{
	struct comedi_src *c = (struct comedi_src *)s;
	const int64_t deadline = timeout_ms > 0 ? wb_clock_ms() + timeout_ms : 0;

	if (!atomic_load_explicit(&c->started, memory_order_acquire))
		return -EINVAL;
	*ret_first_index = c->handed;
	if (max == 0)
		return 0;
	for (;;) {
		if (c->dec) {
			size_t k = wb_decimate_pop(c->dec, frames, max);
			if (k > 0) {
				c->handed += k;
				return (ssize_t)k;
			}
		}
		/* After an overrun (EPIPE: the driver has stopped, and every
		 * sample before it was handed on) or a device error. */
		if (c->error)
			return c->error;
		ssize_t n = take(c, frames, max);
		if (n == 0 && c->can_poll) {
			/* Nothing in the buffer: move what sits in the card. */
			if (comedi_poll(c->dev, c->subdev) < 0)
				c->can_poll = false;
			else
				n = take(c, frames, max);
		}
		if (n < 0) {
			c->error = (int)n;
			continue;
		}
		if (n > 0) {
			if (c->dec)
				continue;
			c->handed += (uint64_t)n;
			return n;
		}
		int wait = PERIOD_MS;
		if (timeout_ms >= 0) {
			int64_t left = timeout_ms > 0 ? deadline - wb_clock_ms() : 0;
			if (left <= 0)
				return 0;
			if (left < wait)
				wait = (int)left;
		}
		if (wb_source_wait_until(s, wb_clock_ns() + (int64_t)wait * 1000000))
			return 0;
	}
}

static int comedi_src_stop(wb_source *s)
{
	struct comedi_src *c = (struct comedi_src *)s;
	int r = 0;

	if (atomic_load_explicit(&c->started, memory_order_acquire) &&
	    comedi_cancel(c->dev, c->subdev) < 0)
		r = -(errno ? errno : EIO);
	atomic_store_explicit(&c->started, false, memory_order_release);
	c->carry = 0;
	if (c->drive && drive_write(c, 0) < 0 && r == 0)
		r = -(errno ? errno : EIO);
	return r;
}

static int comedi_src_set_drive(wb_source *s, double volts, wb_error *ret_err)
{
	struct comedi_src *c = (struct comedi_src *)s;

	if (!c->drive)
		return wb_error_set(ret_err, ENOTSUP, NULL, 0, NULL,
		                    "the comedi source has no drive ([motor] drive = none)");
	if (!isfinite(volts))
		return wb_error_invalid(ret_err, NULL, "a drive of %g V", volts);
	volts = fmin(fmax(volts, 0), c->max_v);
	int r = drive_write(c, volts);
	if (r < 0)
		return wb_error_set(ret_err, -r, NULL, 0, NULL,
		                    "%s: cannot set the drive to %.4g V: %s", c->what, volts,
		                    strerror(-r));
	return 0;
}

static const struct wb_source_ops comedi_ops = {
	.start = comedi_src_start,
	.read = comedi_src_read,
	.stop = comedi_src_stop,
	.set_drive = comedi_src_set_drive,
	.free = comedi_src_free,
};
