/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * wb-vm-check: the guest's measuring tool in the comedi-vm test
 * (tests/vm/test-comedi-vm.sh). It prints one line of KEY=value fields a
 * command, which the host checks; nothing in it decides pass or fail.
 *
 *   wb-vm-check trace FILE THRESHOLD_V
 *       A repetition's trace, as the daemon wrote it: frames, rate, how it
 *       ends, the wall time it took; the crank trigger's rising edges
 *       (filters/edges.h) and its frequency in the samples' own time;
 *       sg0's sawtooth: extremes, its step, and every step that is not one
 *       (a sample lost or doubled shows as one), wraps apart; the largest
 *       magnitude on the silent channels and on the gauge not wired.
 *   wb-vm-check source RIG SECONDS
 *       Runs the rig's source (lib/source.h) itself, without the daemon,
 *       for SECONDS of frames: frames, contiguous indices, reads, the
 *       trigger's frequency, the square wave's levels, the sawtooth's
 *       steps (as for a trace).
 *   wb-vm-check drive RIG VOLTS...
 *       Sets the source's motor drive to each of VOLTS in turn and reads
 *       the analog output back (comedi_test loops it back to insn_read).
 *   wb-vm-check maxbuf DEVICE SUBDEVICE BYTES
 *       Lowers the subdevice's largest buffer (root only): the test-only
 *       knob that makes an overrun quick to force. The source keeps within
 *       it (comedi_get_max_buffer_size), whoever runs it.
 *
 * Exit status 0 when it could measure, 1 when not (with a message), 2 for
 * a bad command line.
 */
#include <comedilib.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "edges.h"
#include "rig.h"
#include "source.h"
#include "trace.h"

#define DNAN ((double)NAN)
#define DINF ((double)INFINITY)

static const char *const names[WB_SOURCE_CHANNELS] = {
	"sg0", "sg1", "sg2", "sg3", "sg4", "sg5", "v_motor", "v_shunt", "trigger",
};

static int fail(const char *what, const wb_error *e)
{
	char buf[512];

	if (e) {
		wb_error_format(e, buf, sizeof(buf));
		fprintf(stderr, "wb-vm-check: %s: %s\n", what, buf);
	} else {
		fprintf(stderr, "wb-vm-check: %s: %s\n", what, strerror(errno));
	}
	return 1;
}

/* The crank frequency from the rising edges of x at threshold thr: edges
 * counted, frequency in Hz at rate_hz (NaN with fewer than two). */
static double crank_hz(const double *x, size_t n, double thr, double rate_hz, size_t *ret_edges)
{
	size_t cap = n / 2 + 1, ne = 0;
	double *pos = malloc(cap * sizeof(double));
	double f = DNAN;

	if (pos && wb_edges_find(x, n, thr, 0, 0, 0, pos, cap, &ne) == 0 && ne >= 2)
		f = (double)(ne - 1) * rate_hz / (pos[ne - 1] - pos[0]);
	free(pos);
	*ret_edges = ne;
	return f;
}

static double absmax(const double *x, size_t n)
{
	double m = 0;

	for (size_t i = 0; i < n; i++)
		m = fmax(m, fabs(x[i]));
	return m;
}

/* A sawtooth's extremes; its step (the mean of the rises: a wrap is a fall
 * of more than half its range); every difference that is not one step
 * (off by a third of it: a sample lost or doubled) counted as a gap. */
struct saw {
	double lo, hi, step, dev;
	size_t rises, wraps, gaps;
};

static void saw_stats(const double *s, size_t n, struct saw *ret)
{
	struct saw w = { .lo = DINF, .hi = -DINF, .step = DNAN };
	double sum = 0;

	for (size_t i = 0; i < n; i++) {
		w.lo = fmin(w.lo, s[i]);
		w.hi = fmax(w.hi, s[i]);
	}
	const double half = (w.hi - w.lo) / 2;
	for (size_t i = 0; i + 1 < n; i++)
		if (s[i + 1] - s[i] > -half) {
			sum += s[i + 1] - s[i];
			w.rises++;
		}
	if (w.rises)
		w.step = sum / (double)w.rises;
	for (size_t i = 0; i + 1 < n; i++) {
		double d = s[i + 1] - s[i];
		if (d <= -half) {
			w.wraps++;
			continue;
		}
		w.dev = fmax(w.dev, fabs(d - w.step));
		if (fabs(d - w.step) > w.step / 3)
			w.gaps++;
	}
	*ret = w;
}

static int cmd_trace(const char *path, double thr)
{
	wb_error e;
	wb_trace *t = wb_trace_open(path, 0, &e);
	const double *ch[WB_SOURCE_CHANNELS];
	struct wb_trace_status st;

	if (!t)
		return fail(path, &e);
	for (int c = 0; c < WB_SOURCE_CHANNELS; c++) {
		long i = wb_trace_find_channel(t, names[c]);
		if (i < 0) {
			fprintf(stderr, "wb-vm-check: %s: no channel %s\n", path, names[c]);
			return 1;
		}
		ch[c] = wb_trace_channel(t, (size_t)i);
	}
	wb_trace_get_status(t, &st);
	const double rate = wb_trace_get_info(t)->sample_rate_hz;
	const size_t n = wb_trace_frames(t);
	size_t edges;
	double f = crank_hz(ch[8], n, thr, rate, &edges);

	struct saw sw;
	saw_stats(ch[0], n, &sw);
	double flat = 0;
	for (int c = 1; c <= 4; c++)
		flat = fmax(flat, absmax(ch[c], n));
	flat = fmax(flat, fmax(absmax(ch[6], n), absmax(ch[7], n)));
	double sq_lo = DINF, sq_hi = -DINF;
	for (size_t i = 0; i < n; i++) {
		sq_lo = fmin(sq_lo, ch[8][i]);
		sq_hi = fmax(sq_hi, ch[8][i]);
	}

	printf("TRACE file=%s frames=%zu rate_hz=%.17g oversampling=%u truncated=%d "
	       "elapsed_s=%.4f edges=%zu freq_hz=%.6f sg0_min=%.6f sg0_max=%.6f saw_step=%.6f "
	       "saw_rises=%zu saw_wraps=%zu saw_gaps=%zu saw_dev_max=%.6f square_lo=%.6f "
	       "square_hi=%.6f flat_max=%.6f none_max=%.6f\n",
	       path, n, rate, wb_trace_get_info(t)->oversampling, st.truncated,
	       (double)st.elapsed_ns * 1e-9, edges, f, sw.lo, sw.hi, sw.step, sw.rises, sw.wraps,
	       sw.gaps, sw.dev, sq_lo, sq_hi, flat, absmax(ch[5], n));
	wb_trace_free(t);
	return 0;
}

static double now_s(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

static int cmd_source(const char *rig_path, double seconds)
{
	enum { CHUNK = 512 };
	static double fr[CHUNK * WB_SOURCE_CHANNELS];
	wb_error e;
	wb_rig *rig = wb_rig_read_file(rig_path, &e);
	wb_source *src;

	if (!rig)
		return fail(rig_path, &e);
	src = wb_source_new(rig, 1, &e);
	if (!src)
		return fail("the source", &e);
	const struct wb_source_info *si = wb_source_get_info(src);
	const size_t want = (size_t)llround(seconds * si->rate_hz);
	double *trig = malloc(want * sizeof(double)), *saw = malloc(want * sizeof(double));
	if (!trig || !saw || wb_source_start(src, &e) < 0)
		return fail("start", &e);
	double t0 = now_s(), first_s = DNAN;
	size_t got = 0, reads = 0, empty = 0, bad_index = 0;
	int err = 0;
	while (got < want) {
		uint64_t first;
		size_t max = want - got < CHUNK ? want - got : CHUNK;
		ssize_t n = wb_source_read(src, fr, max, 20, &first);
		if (n < 0) {
			err = (int)n;
			break;
		}
		reads++;
		if (n == 0) {
			empty++;
			continue;
		}
		if (isnan(first_s))
			first_s = now_s() - t0;
		bad_index += first != got;
		for (ssize_t i = 0; i < n; i++) {
			trig[got + (size_t)i] = fr[(size_t)i * WB_SOURCE_CHANNELS + 8];
			saw[got + (size_t)i] = fr[(size_t)i * WB_SOURCE_CHANNELS + 0];
		}
		got += (size_t)n;
	}
	double wall = now_s() - t0;
	wb_source_stop(src);
	size_t edges;
	double f = crank_hz(trig, got, rig->trigger.threshold_v, si->rate_hz, &edges);
	/* the square wave's levels, away from its edges (decimated, it
	 * rings there) */
	double lo_sum = 0, hi_sum = 0;
	size_t lo_n = 0, hi_n = 0;
	for (size_t i = 8; i + 8 < got; i++) {
		bool steady = true;
		for (size_t k = i - 8; k <= i + 8; k++)
			steady = steady && (trig[k] > 0) == (trig[i] > 0);
		if (!steady)
			continue;
		if (trig[i] > 0) {
			hi_sum += trig[i];
			hi_n++;
		} else {
			lo_sum += trig[i];
			lo_n++;
		}
	}
	struct saw sw;
	saw_stats(saw, got, &sw);
	printf("SOURCE kind=%s rate_hz=%.17g oversample=%u has_drive=%d rail_lo_v=%g rail_hi_v=%g "
	       "expected=%zu frames=%zu bad_index=%zu reads=%zu empty_reads=%zu first_s=%.3f "
	       "wall_s=%.3f error=%d edges=%zu freq_hz=%.6f square_lo=%.6f square_hi=%.6f "
	       "sg0_min=%.6f sg0_max=%.6f saw_step=%.6f saw_wraps=%zu saw_gaps=%zu\n",
	       si->kind, si->rate_hz, rig->daq.oversample, si->has_drive, si->rail_lo_v,
	       si->rail_hi_v, want, got, bad_index, reads, empty, first_s, wall, err, edges, f,
	       lo_n ? lo_sum / (double)lo_n : DNAN, hi_n ? hi_sum / (double)hi_n : DNAN, sw.lo,
	       sw.hi, sw.step, sw.wraps, sw.gaps);
	free(trig);
	free(saw);
	wb_source_free(src);
	wb_rig_free(rig);
	return err ? 1 : 0;
}

/* The volts the analog output holds, read back. */
static double ao_volts(comedi_t *dev, unsigned sub, unsigned chan, double max_v)
{
	int range = comedi_find_range(dev, sub, chan, UNIT_volt, 0, max_v);
	lsampl_t raw = 0;

	if (range < 0 || comedi_data_read(dev, sub, chan, (unsigned)range, AREF_GROUND, &raw) < 0)
		return DNAN;
	return comedi_to_phys(raw, comedi_get_range(dev, sub, chan, (unsigned)range),
	                      comedi_get_maxdata(dev, sub, chan));
}

static int cmd_drive(const char *rig_path, int n, char **volts)
{
	wb_error e;
	wb_rig *rig = wb_rig_read_file(rig_path, &e);
	wb_source *src;
	comedi_t *dev;

	if (!rig)
		return fail(rig_path, &e);
	src = wb_source_new(rig, 1, &e);
	if (!src)
		return fail("the source", &e);
	dev = comedi_open(rig->daq.device);
	if (!dev)
		return fail(rig->daq.device, NULL);
	const unsigned sub = rig->motor.drive_subdevice, chan = rig->motor.drive_channel;
	printf("DRIVE has_drive=%d max_v=%g made=%.4f", wb_source_get_info(src)->has_drive,
	       rig->motor.max_v, ao_volts(dev, sub, chan, rig->motor.max_v));
	for (int i = 0; i < n; i++) {
		double v = strtod(volts[i], NULL);
		int r = wb_source_set_drive(src, v, &e);
		printf(" set%d=%s rc%d=%d read%d=%.4f", i, volts[i], i, r, i,
		       ao_volts(dev, sub, chan, rig->motor.max_v));
	}
	/* start leaves it at 0 V, and so does stop */
	wb_source_set_drive(src, rig->motor.max_v / 2, NULL);
	int r = wb_source_start(src, &e);
	printf(" start_rc=%d after_start=%.4f", r, ao_volts(dev, sub, chan, rig->motor.max_v));
	wb_source_set_drive(src, rig->motor.max_v / 2, NULL);
	wb_source_stop(src);
	printf(" after_stop=%.4f\n", ao_volts(dev, sub, chan, rig->motor.max_v));
	comedi_close(dev);
	wb_source_free(src);
	wb_rig_free(rig);
	return 0;
}

static int cmd_maxbuf(const char *device, unsigned sub, unsigned bytes)
{
	comedi_t *dev = comedi_open(device);

	if (!dev)
		return fail(device, NULL);
	int r = comedi_set_max_buffer_size(dev, sub, bytes);
	printf("MAXBUF device=%s subdevice=%u asked=%u max=%d\n", device, sub, bytes,
	       comedi_get_max_buffer_size(dev, sub));
	comedi_close(dev);
	return r < 0 ? fail("comedi_set_max_buffer_size", NULL) : 0;
}

int main(int argc, char **argv)
{
	setvbuf(stdout, NULL, _IOLBF, 0);
	/* maxdata read back is the range's end, not NaN */
	comedi_set_global_oor_behavior(COMEDI_OOR_NUMBER);
	if (argc == 4 && strcmp(argv[1], "trace") == 0)
		return cmd_trace(argv[2], strtod(argv[3], NULL));
	if (argc == 4 && strcmp(argv[1], "source") == 0)
		return cmd_source(argv[2], strtod(argv[3], NULL));
	if (argc >= 3 && strcmp(argv[1], "drive") == 0)
		return cmd_drive(argv[2], argc - 3, argv + 3);
	if (argc == 5 && strcmp(argv[1], "maxbuf") == 0)
		return cmd_maxbuf(argv[2], (unsigned)strtoul(argv[3], NULL, 0),
		                  (unsigned)strtoul(argv[4], NULL, 0));
	fprintf(stderr, "usage: wb-vm-check trace FILE THRESHOLD_V | source RIG SECONDS |\n"
	                "       drive RIG VOLTS... | maxbuf DEVICE SUBDEVICE BYTES\n");
	return 2;
}
