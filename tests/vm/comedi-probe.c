// SPDX-License-Identifier: GPL-3.0-or-later
/*
 * comedi-probe: a streaming acquisition through comedilib, reduced to what
 * the VM test needs to check the kernel interface end to end. It stands in
 * for the project's Comedi source until that exists, and records what the
 * source will have to do:
 *
 *  - The command is built by hand. comedi_get_cmd_generic_timed() proposes
 *    a convert timer of scan period / channels, which comedi_test rounds to
 *    whole microseconds and then stretches the scan period to fit
 *    (8 channels at 2000 Hz become 1984.1 Hz). With convert_src TRIG_NOW the
 *    scan period is the only timer.
 *  - comedi_command_test() is the only way to learn what the driver will
 *    really do; a rate it changed is refused, because every later stage
 *    (filters, phase normalisation, cycle frequency) takes the rate as
 *    given.
 *  - read() ends at any byte, not at a scan: the tail is carried over.
 *  - An overrun is not a short read: the data already in the buffer is
 *    still delivered, then read() fails with EPIPE and the command is over.
 *
 * Output is one "DEVICE" line, then one "RESULT" line (or "REFUSED") of
 * key=value words for the host to parse; diagnostics go to stderr.
 *
 * Exit status: 0 done (in stall mode also when the overrun came, as it
 * should); 1 acquisition failed (including an overrun in normal mode);
 * 2 bad usage or device; 3 the driver would not run the rate asked for.
 */

#include <comedilib.h>
#include <errno.h>
#include <getopt.h>
#include <limits.h>
#include <math.h>
#include <poll.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#define MAX_CHANNELS 32

/* Without data for this long the driver has stopped; say so, don't hang. */
#define NO_DATA_TIMEOUT_MS 3000

struct options {
	const char *device;
	unsigned int rate_hz;
	double seconds;
	unsigned int channels;
	unsigned int range;
	unsigned int convert_ns;   /* 0: convert_src TRIG_NOW */
	bool stop_none;            /* TRIG_NONE + comedi_cancel */
	unsigned int stall_ms;     /* 0: normal mode */
	unsigned int buffer_bytes; /* 0: one second, or a page when stalling */
	unsigned int read_bytes;   /* 0: up to the buffer size */
	double hysteresis_v;
};

/* What one channel looked like over the run. */
struct chan_stats {
	double min, max;
	unsigned long clipped; /* samples at 0 or maxdata */
};

/*
 * Rising edges of the crank trigger through 0 V, with hysteresis so a noisy
 * real trigger is counted once per turn. The crossing time is interpolated
 * between the two samples either side of 0 V.
 */
struct edge_detector {
	double hyst;
	bool armed; /* has been below -hyst since last edge */
	bool have_prev;
	double prev;
	double cross; /* last upward 0 V crossing, in scans */
	unsigned long edges;
	double first, last; /* first and last edge, in scans */
};

struct acquisition {
	unsigned int nchan;
	unsigned int bytes_per_sample;
	bool lsampl;
	lsampl_t maxdata[MAX_CHANNELS];
	comedi_polynomial_t poly[MAX_CHANNELS];
	comedi_range *range[MAX_CHANNELS];
	bool use_poly;
	unsigned long scans;
	struct chan_stats ch[MAX_CHANNELS];
	struct edge_detector trig;
};

static void usage(FILE *f)
{
	fprintf(f, "usage: comedi-probe [--device DEV] [--rate HZ] [--seconds S] [--channels N]\n"
	           "                    [--range INDEX] [--convert-ns NS] [--stop count|none]\n"
	           "                    [--stall MS] [--buffer BYTES] [--read-bytes N]\n"
	           "                    [--hysteresis V]\n"
	           "Streams channels 0..N-1 of the device's AI subdevice at HZ scans/s\n"
	           "(default /dev/comedi0, 2000 Hz, 2 s, 8 channels, range 0) and prints\n"
	           "DEVICE and RESULT lines. --stall MS sleeps MS between reads with a\n"
	           "one-page buffer, to provoke an overrun. --read-bytes caps each read,\n"
	           "so reads end inside scans and samples. Channel 1 is taken as the\n"
	           "crank trigger.\n");
}

static double now_s(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

static bool parse_uint(const char *s, unsigned int *out)
{
	char *end;
	unsigned long v;

	errno = 0;
	v = strtoul(s, &end, 10);
	if (errno || end == s || *end || v > 0xffffffffUL || s[0] == '-')
		return false;
	*out = (unsigned int)v;
	return true;
}

static bool parse_double(const char *s, double *out)
{
	char *end;

	errno = 0;
	*out = strtod(s, &end);
	return !errno && end != s && !*end && isfinite(*out);
}

static int parse_options(int argc, char **argv, struct options *o)
{
	static const struct option longopts[] = { { "device", required_argument, NULL, 'd' },
		                                  { "rate", required_argument, NULL, 'r' },
		                                  { "seconds", required_argument, NULL, 's' },
		                                  { "channels", required_argument, NULL, 'n' },
		                                  { "range", required_argument, NULL, 'R' },
		                                  { "convert-ns", required_argument, NULL, 'c' },
		                                  { "stop", required_argument, NULL, 'S' },
		                                  { "stall", required_argument, NULL, 'z' },
		                                  { "buffer", required_argument, NULL, 'b' },
		                                  { "read-bytes", required_argument, NULL, 'B' },
		                                  { "hysteresis", required_argument, NULL, 'H' },
		                                  { "help", no_argument, NULL, 'h' },
		                                  { NULL, 0, NULL, 0 } };
	bool ok = true;
	int c, idx = 0;

	*o = (struct options){
		.device = "/dev/comedi0",
		.rate_hz = 2000,
		.seconds = 2.0,
		.channels = 8,
		.hysteresis_v = 0.1,
	};
	while ((c = getopt_long(argc, argv, "", longopts, &idx)) != -1) {
		switch (c) {
		case 'd':
			o->device = optarg;
			break;
		case 'r':
			ok = parse_uint(optarg, &o->rate_hz) && o->rate_hz > 0;
			break;
		case 's':
			ok = parse_double(optarg, &o->seconds) && o->seconds > 0;
			break;
		case 'n':
			ok = parse_uint(optarg, &o->channels) && o->channels >= 1 &&
			     o->channels <= MAX_CHANNELS;
			break;
		case 'R':
			ok = parse_uint(optarg, &o->range);
			break;
		case 'c':
			ok = parse_uint(optarg, &o->convert_ns) && o->convert_ns > 0;
			break;
		case 'S':
			if (!strcmp(optarg, "none"))
				o->stop_none = true;
			else
				ok = !strcmp(optarg, "count");
			break;
		case 'z':
			ok = parse_uint(optarg, &o->stall_ms) && o->stall_ms > 0;
			break;
		case 'b':
			ok = parse_uint(optarg, &o->buffer_bytes) && o->buffer_bytes > 0;
			break;
		case 'B':
			ok = parse_uint(optarg, &o->read_bytes) && o->read_bytes > 0;
			break;
		case 'H':
			ok = parse_double(optarg, &o->hysteresis_v) && o->hysteresis_v >= 0;
			break;
		case 'h':
			usage(stdout);
			exit(0);
		default:
			ok = false;
			break;
		}
		if (!ok) {
			if (c != '?')
				fprintf(stderr, "comedi-probe: bad value for --%s: %s\n",
				        longopts[idx].name, optarg);
			usage(stderr);
			return -1;
		}
	}
	if (optind != argc) {
		usage(stderr);
		return -1;
	}
	return 0;
}

static double to_volts(const struct acquisition *a, unsigned int i, lsampl_t raw)
{
	if (a->use_poly)
		return comedi_to_physical(raw, &a->poly[i]);
	return comedi_to_phys(raw, a->range[i], a->maxdata[i]);
}

static void edge_feed(struct edge_detector *e, double v, unsigned long scan)
{
	if (e->have_prev && e->prev < 0.0 && v >= 0.0)
		e->cross = (double)(scan - 1) + -e->prev / (v - e->prev);
	if (v < -e->hyst) {
		e->armed = true;
	} else if (e->armed && v > e->hyst) {
		/* A start above 0 V has no crossing yet: armed guards that. */
		if (e->edges == 0)
			e->first = e->cross;
		e->last = e->cross;
		e->edges++;
		e->armed = false;
	}
	e->prev = v;
	e->have_prev = true;
}

/* Consumes whole scans from buf; returns how many bytes it used. */
static size_t consume_scans(struct acquisition *a, const unsigned char *buf, size_t len,
                            unsigned long max_scans)
{
	size_t scan_bytes = (size_t)a->nchan * a->bytes_per_sample;
	size_t used = 0;

	while (len - used >= scan_bytes && a->scans < max_scans) {
		for (unsigned int i = 0; i < a->nchan; i++) {
			const unsigned char *p = buf + used + (size_t)i * a->bytes_per_sample;
			struct chan_stats *s = &a->ch[i];
			lsampl_t raw;
			double v;

			/* The buffer has no alignment promise: copy, don't cast. */
			if (a->lsampl) {
				memcpy(&raw, p, sizeof(raw));
			} else {
				sampl_t r16;

				memcpy(&r16, p, sizeof(r16));
				raw = r16;
			}
			if (raw == 0 || raw >= a->maxdata[i])
				s->clipped++;
			v = to_volts(a, i, raw);
			if (a->scans == 0 || v < s->min)
				s->min = v;
			if (a->scans == 0 || v > s->max)
				s->max = v;
			if (i == 1)
				edge_feed(&a->trig, v, a->scans);
		}
		a->scans++;
		used += scan_bytes;
	}
	return used;
}

/* Waits for data; false (with a message) when none comes. */
static bool wait_readable(int fd)
{
	struct pollfd pfd = { .fd = fd, .events = POLLIN };
	int r;

	do
		r = poll(&pfd, 1, NO_DATA_TIMEOUT_MS);
	while (r < 0 && errno == EINTR);
	if (r < 0) {
		perror("comedi-probe: poll");
		return false;
	}
	if (r == 0) {
		fprintf(stderr, "comedi-probe: no data for %d ms\n", NO_DATA_TIMEOUT_MS);
		return false;
	}
	return true;
}

static void sleep_ms(unsigned int ms)
{
	struct timespec ts = { .tv_sec = ms / 1000, .tv_nsec = (long)(ms % 1000) * 1000000L };

	while (nanosleep(&ts, &ts) < 0 && errno == EINTR)
		;
}

static const char *src_name(unsigned int src)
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
		return "other";
	}
}

/*
 * Lets the driver adjust the command, as many passes as it needs (each
 * pass stops at the first step that changed something), then compares
 * with what was asked. Returns 0 when the command is usable unchanged,
 * 3 when the driver changed the timing, 1 on any other refusal.
 */
static int check_command(comedi_t *dev, comedi_cmd *cmd, const struct options *o,
                         unsigned int period_ns)
{
	comedi_cmd want = *cmd;
	int r = -1;

	for (int pass = 0; pass < 4; pass++) {
		r = comedi_command_test(dev, cmd);
		if (r <= 0)
			break;
	}
	if (r < 0) {
		fprintf(stderr, "comedi-probe: comedi_command_test: %s\n",
		        comedi_strerror(comedi_errno()));
		return 1;
	}
	if (cmd->start_src != want.start_src || cmd->scan_begin_src != want.scan_begin_src ||
	    cmd->convert_src != want.convert_src || cmd->scan_end_src != want.scan_end_src ||
	    cmd->stop_src != want.stop_src) {
		fprintf(stderr,
		        "comedi-probe: driver does not support the trigger sources "
		        "(it offers start=%s scan_begin=%s convert=%s scan_end=%s stop=%s)\n",
		        src_name(cmd->start_src), src_name(cmd->scan_begin_src),
		        src_name(cmd->convert_src), src_name(cmd->scan_end_src),
		        src_name(cmd->stop_src));
		return 1;
	}
	if (cmd->scan_begin_arg != want.scan_begin_arg || cmd->convert_arg != want.convert_arg) {
		double got_hz = cmd->scan_begin_arg ? 1e9 / cmd->scan_begin_arg : 0.0;

		fprintf(stderr,
		        "comedi-probe: the driver would sample at %.3f Hz "
		        "(scan period %u ns), not the %u Hz (%u ns) asked for; refusing\n",
		        got_hz, cmd->scan_begin_arg, o->rate_hz, period_ns);
		if (cmd->convert_arg != want.convert_arg)
			fprintf(stderr, "comedi-probe: (convert period %u ns became %u ns)\n",
			        want.convert_arg, cmd->convert_arg);
		printf("REFUSED rate_hz=%u period_ns=%u driver_rate_hz=%.3f driver_period_ns=%u"
		       " convert_ns=%u driver_convert_ns=%u\n",
		       o->rate_hz, period_ns, got_hz, cmd->scan_begin_arg, want.convert_arg,
		       cmd->convert_arg);
		return 3;
	}
	if (r != 0 || cmd->stop_arg != want.stop_arg || cmd->scan_end_arg != want.scan_end_arg ||
	    cmd->chanlist_len != want.chanlist_len || cmd->start_arg != want.start_arg) {
		fprintf(stderr,
		        "comedi-probe: comedi_command_test refused the command "
		        "(step %d; stop_arg %u->%u, scan_end_arg %u->%u)\n",
		        r, want.stop_arg, cmd->stop_arg, want.scan_end_arg, cmd->scan_end_arg);
		return 1;
	}
	return 0;
}

/* The device's streaming AI subdevice, checked against the options. */
static int open_ai(const struct options *o, comedi_t **devp, unsigned int *subdevp, int *flagsp)
{
	comedi_t *dev;
	int subdev, flags, nchan, nranges;

	dev = comedi_open(o->device);
	if (!dev) {
		fprintf(stderr, "comedi-probe: %s: %s\n", o->device,
		        comedi_strerror(comedi_errno()));
		return -1;
	}
	subdev = comedi_find_subdevice_by_type(dev, COMEDI_SUBD_AI, 0);
	if (subdev < 0) {
		fprintf(stderr, "comedi-probe: %s has no analog input subdevice\n", o->device);
		goto fail;
	}
	flags = comedi_get_subdevice_flags(dev, (unsigned int)subdev);
	if (flags < 0 || !(flags & SDF_CMD_READ)) {
		fprintf(stderr, "comedi-probe: subdevice %d takes no streaming commands\n", subdev);
		goto fail;
	}
	nchan = comedi_get_n_channels(dev, (unsigned int)subdev);
	if ((int)o->channels > nchan) {
		fprintf(stderr, "comedi-probe: subdevice %d has only %d channels\n", subdev, nchan);
		goto fail;
	}
	nranges = comedi_get_n_ranges(dev, (unsigned int)subdev, 0);
	if ((int)o->range >= nranges) {
		fprintf(stderr, "comedi-probe: no range %u (the subdevice has %d)\n", o->range,
		        nranges);
		goto fail;
	}
	*devp = dev;
	*subdevp = (unsigned int)subdev;
	*flagsp = flags;
	return 0;

fail:
	comedi_close(dev);
	return -1;
}

/* Channel list, sample size and the counts-to-volts conversion. */
static int setup_channels(comedi_t *dev, unsigned int subdev, int flags, const struct options *o,
                          struct acquisition *a, unsigned int *chanlist)
{
	a->nchan = o->channels;
	a->lsampl = flags & SDF_LSAMPL;
	a->bytes_per_sample = a->lsampl ? sizeof(lsampl_t) : sizeof(sampl_t);
	a->trig.hyst = o->hysteresis_v;
	/*
	 * Boards calibrated in software (SDF_SOFT_CALIBRATED) need their
	 * calibration file's polynomial; the others are calibrated in hardware
	 * and the range alone converts. comedi_to_phys() would turn 0 and
	 * maxdata into NaN by default; a clipped sample is counted instead.
	 */
	a->use_poly = !(flags & SDF_SOFT_CALIBRATED);
	if (!a->use_poly)
		fprintf(stderr, "comedi-probe: soft-calibrated board: volts are uncalibrated\n");
	comedi_set_global_oor_behavior(COMEDI_OOR_NUMBER);
	for (unsigned int i = 0; i < a->nchan; i++) {
		chanlist[i] = CR_PACK(i, o->range, AREF_GROUND);
		a->maxdata[i] = comedi_get_maxdata(dev, subdev, i);
		a->range[i] = comedi_get_range(dev, subdev, i, o->range);
		if (!a->range[i] || a->maxdata[i] == 0) {
			fprintf(stderr, "comedi-probe: channel %u: no range or maxdata\n", i);
			return -1;
		}
		if (a->use_poly &&
		    comedi_get_hardcal_converter(dev, subdev, i, o->range, COMEDI_TO_PHYSICAL,
		                                 &a->poly[i]) < 0)
			a->use_poly = false;
	}
	return 0;
}

/*
 * Normal mode: a second of data, so a reader held up for a moment (page
 * faults, a slow disk write in the real daemon) loses nothing. Stall mode:
 * the smallest buffer the kernel allows (it rounds up to a page). Returns
 * the size the kernel set, or -1.
 */
static int size_buffer(comedi_t *dev, unsigned int subdev, const struct options *o,
                       size_t scan_bytes)
{
	unsigned int want = o->buffer_bytes;
	int size;

	if (want == 0)
		want = o->stall_ms ? 1 : (unsigned int)(scan_bytes * o->rate_hz);
	if ((int)want > comedi_get_max_buffer_size(dev, subdev) &&
	    comedi_set_max_buffer_size(dev, subdev, want) < 0) {
		fprintf(stderr, "comedi-probe: cannot raise the buffer limit to %u bytes: %s\n",
		        want, comedi_strerror(comedi_errno()));
		return -1;
	}
	size = comedi_set_buffer_size(dev, subdev, want);
	if (size < 0)
		fprintf(stderr, "comedi-probe: comedi_set_buffer_size(%u): %s\n", want,
		        comedi_strerror(comedi_errno()));
	return size;
}

/* How the reads went. */
struct stream_stats {
	unsigned long reads, bytes;
	size_t read_min, read_max;
	size_t carry; /* bytes of an unfinished scan at the end */
	bool overrun, eof;
	double wall_s; /* comedi_command() to the last read */
};

/*
 * Runs the command and reads until it ends. With TRIG_COUNT the driver
 * ends the command itself and read() then returns 0: reading to that end
 * counts what the driver really sent, not what was asked. With TRIG_NONE
 * only what is wanted is read, then the command is cancelled.
 */
static int stream(comedi_t *dev, comedi_cmd *cmd, const struct options *o, struct acquisition *a,
                  unsigned long want_scans, size_t bufsize, struct stream_stats *st)
{
	size_t scan_bytes = (size_t)a->nchan * a->bytes_per_sample;
	unsigned long max_scans = o->stop_none ? want_scans : ULONG_MAX;
	int fd = comedi_fileno(dev);
	unsigned char *buf;
	double t0;

	/* One read can take at most the whole buffer; one scan may be carried. */
	buf = malloc(bufsize + scan_bytes);
	if (!buf) {
		perror("comedi-probe");
		return -1;
	}
	if (comedi_command(dev, cmd) < 0) {
		fprintf(stderr, "comedi-probe: comedi_command: %s\n",
		        comedi_strerror(comedi_errno()));
		free(buf);
		return -1;
	}
	t0 = now_s();

	while (!(o->stop_none && a->scans >= want_scans)) {
		size_t chunk = bufsize, used;
		ssize_t n;

		if (o->read_bytes && chunk > o->read_bytes)
			chunk = o->read_bytes;
		if (o->stop_none) {
			size_t left = (want_scans - a->scans) * scan_bytes - st->carry;

			if (chunk > left)
				chunk = left;
		}
		if (!wait_readable(fd))
			break;
		n = read(fd, buf + st->carry, chunk);
		if (n < 0) {
			if (errno == EINTR)
				continue;
			if (errno == EPIPE)
				st->overrun = true;
			else
				perror("comedi-probe: read");
			break;
		}
		if (n == 0) {
			st->eof = true;
			break;
		}
		if (st->reads == 0 || (size_t)n < st->read_min)
			st->read_min = (size_t)n;
		if ((size_t)n > st->read_max)
			st->read_max = (size_t)n;
		st->reads++;
		st->bytes += (unsigned long)n;

		/* The read may end inside a scan, even inside a sample. */
		st->carry += (size_t)n;
		used = consume_scans(a, buf, st->carry, max_scans);
		st->carry -= used;
		memmove(buf, buf + used, st->carry);

		if (o->stall_ms)
			sleep_ms(o->stall_ms);
	}
	st->wall_s = now_s() - t0;
	if (o->stop_none || !st->eof)
		comedi_cancel(dev, cmd->subdev);
	free(buf);
	return 0;
}

static void print_result(const struct options *o, const struct acquisition *a,
                         unsigned int period_ns, unsigned long want_scans, int bufsize,
                         const struct stream_stats *st)
{
	double bytes_per_s = (double)a->nchan * a->bytes_per_sample * o->rate_hz;
	double span = a->trig.last - a->trig.first;
	double freq = a->trig.edges >= 2 && span > 0
	                      ? (double)(a->trig.edges - 1) * o->rate_hz / span
	                      : (double)NAN;
	unsigned long samples = st->bytes / a->bytes_per_sample;

	printf("RESULT mode=%s stop=%s rate_hz=%u period_ns=%u channels=%u range=%u"
	       " expected_scans=%lu scans=%lu samples=%lu leftover_bytes=%zu buffer=%d"
	       " reads=%lu read_bytes_min=%zu read_bytes_max=%zu read_ms_mean=%.2f"
	       " wall_s=%.3f wall_rate_hz=%.1f edges=%lu freq_hz=%.4f overrun=%d",
	       o->stall_ms ? "stall" : "normal", o->stop_none ? "none" : "count", o->rate_hz,
	       period_ns, a->nchan, o->range, want_scans, a->scans, samples, st->carry, bufsize,
	       st->reads, st->read_min, st->read_max,
	       st->reads ? 1e3 * (double)st->bytes / (double)st->reads / bytes_per_s : 0.0,
	       st->wall_s, st->wall_s > 0 ? (double)a->scans / st->wall_s : 0.0, a->trig.edges,
	       freq, st->overrun);
	if (st->overrun)
		printf(" samples_before_overrun=%lu", samples);
	for (unsigned int i = 0; i < a->nchan; i++)
		printf(" ch%u_min=%.6f ch%u_max=%.6f ch%u_clipped=%lu", i, a->ch[i].min, i,
		       a->ch[i].max, i, a->ch[i].clipped);
	printf("\n");
	fflush(stdout);
}

int main(int argc, char **argv)
{
	static struct acquisition a;
	struct stream_stats st = { 0 };
	unsigned int chanlist[MAX_CHANNELS];
	unsigned int subdev, period_ns;
	unsigned long want_scans;
	struct options o;
	comedi_cmd cmd;
	comedi_t *dev;
	int flags, bufsize, r;

	/* Lines in the order they happen, also when stdout is a file or pipe
	 * shared with stderr. */
	setvbuf(stdout, NULL, _IOLBF, 0);
	if (parse_options(argc, argv, &o) < 0)
		return 2;

	/* The command's period is whole nanoseconds: a rate that has none is
	 * not to be had from any driver, exactly. */
	if (1000000000u % o.rate_hz != 0) {
		fprintf(stderr, "comedi-probe: %u Hz has no whole-nanosecond period\n", o.rate_hz);
		printf("REFUSED rate_hz=%u period_ns=none\n", o.rate_hz);
		return 3;
	}
	period_ns = 1000000000u / o.rate_hz;
	want_scans = (unsigned long)llround(o.seconds * o.rate_hz);
	if (want_scans == 0 || want_scans > UINT_MAX) {
		fprintf(stderr, "comedi-probe: %g s at %u Hz is not a scan count\n", o.seconds,
		        o.rate_hz);
		return 2;
	}

	if (open_ai(&o, &dev, &subdev, &flags) < 0)
		return 2;
	if (setup_channels(dev, subdev, flags, &o, &a, chanlist) < 0) {
		r = 2;
		goto out;
	}

	printf("DEVICE driver=%s board=%s subdevice=%u channels=%d maxdata=%u ranges=%d"
	       " range=%u range_min_v=%g range_max_v=%g sample_bytes=%u convert=%s"
	       " buffer_now=%d buffer_limit=%d\n",
	       comedi_get_driver_name(dev), comedi_get_board_name(dev), subdev,
	       comedi_get_n_channels(dev, subdev), a.maxdata[0],
	       comedi_get_n_ranges(dev, subdev, 0), o.range, a.range[0]->min, a.range[0]->max,
	       a.bytes_per_sample, a.use_poly ? "hardcal" : "range",
	       comedi_get_buffer_size(dev, subdev), comedi_get_max_buffer_size(dev, subdev));

	memset(&cmd, 0, sizeof(cmd));
	cmd.subdev = subdev;
	cmd.start_src = TRIG_NOW;
	cmd.scan_begin_src = TRIG_TIMER;
	cmd.scan_begin_arg = period_ns;
	cmd.convert_src = o.convert_ns ? TRIG_TIMER : TRIG_NOW;
	cmd.convert_arg = o.convert_ns;
	cmd.scan_end_src = TRIG_COUNT;
	cmd.scan_end_arg = a.nchan;
	cmd.stop_src = o.stop_none ? TRIG_NONE : TRIG_COUNT;
	cmd.stop_arg = o.stop_none ? 0 : (unsigned int)want_scans;
	cmd.chanlist = chanlist;
	cmd.chanlist_len = a.nchan;

	r = check_command(dev, &cmd, &o, period_ns);
	if (r)
		goto out;

	r = 1;
	bufsize = size_buffer(dev, subdev, &o, (size_t)a.nchan * a.bytes_per_sample);
	if (bufsize < 0 || stream(dev, &cmd, &o, &a, want_scans, (size_t)bufsize, &st) < 0)
		goto out;
	print_result(&o, &a, period_ns, want_scans, bufsize, &st);

	if (st.overrun) {
		fprintf(stderr, "comedi-probe: buffer overrun (read: EPIPE) after %lu samples\n",
		        st.bytes / a.bytes_per_sample);
		r = o.stall_ms ? 0 : 1;
	} else if (st.eof || (o.stop_none && a.scans >= want_scans)) {
		r = 0;
	}
out:
	comedi_close(dev);
	return r;
}
