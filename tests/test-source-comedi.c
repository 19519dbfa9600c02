/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * The Comedi source's parts that need no device (lib/source-comedi.h):
 *
 *  - the scan period: whole nanoseconds exactly, or refused;
 *  - what comedi_command_test() gave back: a scan period the driver
 *    changed is refused naming both rates at the rig's daq.rate_hz line
 *    (comedi_test's 3200 Hz -> 313 us), so are triggers it does not take
 *    and a channel list it refuses; a convert timer it raised is fine;
 *  - scans to frames: 16- and 32-bit samples, columns by the channel map
 *    (a gauge not wired reads 0 V), the rails at 0 and maxdata whatever
 *    the polynomial says; through a pipe read in random pieces, so that
 *    reads end inside scans and inside samples: every scan, in order;
 *  - the decimator: the same frames as libsoxr's held whole-trace
 *    resampling of each repetition (filters/resample.h), again after a
 *    restart; columns not wired stay 0 V; push refuses more than its
 *    room; no allocation once made.
 *
 * The device itself is the comedi-vm test's (tests/vm/).
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <cmocka.h>

#include <errno.h>
#include <fcntl.h>
#include <malloc.h>
#include <math.h>
#include <string.h>
#include <unistd.h>

#include "resample.h"
#include "source-comedi.h"
#include "testutil.h"

static void test_period(void **state)
{
	static const struct {
		double hz;
		unsigned ns;
	} ok[] = {
		{ 2000, 500000 }, { 1600, 625000 }, { 3125, 320000 },      { 3200, 312500 },
		{ 1e6, 1000 },    { 1e9, 1 },       { 0.25, 4000000000u }, { 8000, 125000 },
	};
	static const double domain[] = { 3000, 4096, 6000, 7e8, 2000.5 };
	static const double range[] = { 0, -2000, 2e9, 0.2, (double)NAN, (double)INFINITY };
	unsigned ns;

	(void)state;
	for (size_t i = 0; i < sizeof(ok) / sizeof(ok[0]); i++) {
		ns = 0;
		if (wb_comedi_period_ns(ok[i].hz, &ns) != 0)
			fail_msg("%g Hz", ok[i].hz);
		assert_int_equal(ns, ok[i].ns);
	}
	for (size_t i = 0; i < sizeof(domain) / sizeof(domain[0]); i++) {
		ns = 7;
		assert_int_equal(wb_comedi_period_ns(domain[i], &ns), -EDOM);
		assert_int_equal(ns, 7);
	}
	for (size_t i = 0; i < sizeof(range) / sizeof(range[0]); i++)
		assert_int_equal(wb_comedi_period_ns(range[i], &ns), -ERANGE);
}

static unsigned chanlist[8];

static comedi_cmd command(unsigned period_ns, unsigned convert_src)
{
	comedi_cmd c;

	memset(&c, 0, sizeof(c));
	c.start_src = TRIG_NOW;
	c.scan_begin_src = TRIG_TIMER;
	c.scan_begin_arg = period_ns;
	c.convert_src = convert_src;
	c.scan_end_src = TRIG_COUNT;
	c.scan_end_arg = 8;
	c.stop_src = TRIG_NONE;
	c.chanlist = chanlist;
	c.chanlist_len = 8;
	return c;
}

static void test_check_command(void **state)
{
	const char *what = "/dev/comedi0 (comedi_test)";
	comedi_cmd want, got;
	wb_error err;

	(void)state;
	/* unchanged */
	want = got = command(500000, TRIG_NOW);
	assert_int_equal(wb_comedi_check_command(&want, &got, 0, what, "rig.ini", 4, 1, &err), 0);
	/* a convert timer raised to the board's least: the rate holds */
	want = command(500000, TRIG_TIMER);
	got = want;
	got.convert_arg = 1000;
	assert_int_equal(wb_comedi_check_command(&want, &got, 0, what, "rig.ini", 4, 1, &err), 0);

	/* comedi_test rounds 312.5 us to 313 us */
	want = command(312500, TRIG_NOW);
	got = want;
	got.scan_begin_arg = 313000;
	memset(&err, 0, sizeof(err));
	assert_int_equal(wb_comedi_check_command(&want, &got, 4, what, "rig.ini", 4, 1, &err),
	                 -EINVAL);
	assert_string_equal(err.file, "rig.ini");
	assert_int_equal(err.line, 4);
	assert_string_equal(err.field, "daq.rate_hz");
	assert_true(wb_error_is_input(&err));
	assert_non_null(strstr(err.message,
	                       "/dev/comedi0 (comedi_test) would sample at 3194.888 Hz "
	                       "(a scan period of 313000 ns), not at the 3200 Hz "
	                       "asked for (312500 ns)"));
	/* oversampled: which keys make the rate */
	memset(&err, 0, sizeof(err));
	assert_int_equal(wb_comedi_check_command(&want, &got, 4, what, "rig.ini", 0, 4, &err),
	                 -EINVAL);
	assert_int_equal(err.line, 0);
	assert_non_null(strstr(err.message, "3200 Hz asked for (daq.rate_hz 800 Hz x "
	                                    "daq.oversample 4)"));
	/* generic timing: a convert timer spread over the scan, rounded up,
	 * stretches the scan (2000 Hz -> 1984.127 Hz) */
	want = command(500000, TRIG_TIMER);
	want.convert_arg = 62500;
	got = want;
	got.convert_arg = 63000;
	got.scan_begin_arg = 504000;
	assert_int_equal(wb_comedi_check_command(&want, &got, 4, what, "rig.ini", 4, 1, &err),
	                 -EINVAL);
	assert_non_null(strstr(err.message, "1984.127 Hz"));

	/* triggers it does not take */
	want = command(500000, TRIG_NOW);
	got = want;
	got.stop_src = 0;
	assert_int_equal(wb_comedi_check_command(&want, &got, 1, what, "rig.ini", 4, 1, &err),
	                 -EINVAL);
	assert_non_null(strstr(err.message, "does not take the command's triggers"));
	assert_non_null(strstr(err.message, "stop none"));
	/* a channel list it refuses */
	got = want;
	assert_int_equal(wb_comedi_check_command(&want, &got, 5, what, "rig.ini", 4, 1, &err),
	                 -EINVAL);
	assert_non_null(strstr(err.message, "step 5: the channel list"));
	got.chanlist_len = 4;
	assert_int_equal(wb_comedi_check_command(&want, &got, 0, what, "rig.ini", 4, 1, &err),
	                 -EINVAL);
}

/* comedi_test's board: +-10 V over 16 bits, linear. */
static void linear(comedi_polynomial_t *p, double lo, double hi, lsampl_t maxdata)
{
	memset(p, 0, sizeof(*p));
	p->order = 1;
	p->expansion_origin = 0;
	p->coefficients[0] = lo;
	p->coefficients[1] = (hi - lo) / maxdata;
}

/* Three samples a scan, into columns 0, 5 and 8. */
static struct wb_comedi_scan three(size_t sample_bytes, lsampl_t maxdata)
{
	struct wb_comedi_scan sc;
	static const unsigned col[3] = { 0, 5, 8 };

	memset(&sc, 0, sizeof(sc));
	sc.n = 3;
	sc.sample_bytes = sample_bytes;
	for (unsigned i = 0; i < 3; i++) {
		sc.column[i] = col[i];
		sc.maxdata[i] = maxdata;
		linear(&sc.poly[i], -10, 10, maxdata);
		sc.rail_lo_v[i] = -10;
		sc.rail_hi_v[i] = 10;
	}
	return sc;
}

static double expect_volts(lsampl_t raw, lsampl_t maxdata)
{
	if (raw == 0)
		return -10;
	if (raw >= maxdata)
		return 10;
	return -10 + 20.0 * raw / maxdata;
}

static void test_volts(void **state)
{
	struct wb_comedi_scan sc = three(sizeof(sampl_t), 65535);

	(void)state;
	assert_true(wb_comedi_volts(&sc, 0, 0) == -10);
	assert_true(wb_comedi_volts(&sc, 0, 65535) == 10);
	/* comedi_test's flat line: half an LSB below 0 V */
	assert_true(fabs(wb_comedi_volts(&sc, 1, 32767) - -0.000152590219) < 1e-9);
	assert_true(fabs(wb_comedi_volts(&sc, 2, 1) - (-10 + 20.0 / 65535)) < 1e-12);
	/* a calibration that would put the ends inside the range: the ends
	 * are still the rails, so saturation is counted */
	linear(&sc.poly[0], -9.9, 9.95, 65535);
	assert_true(wb_comedi_volts(&sc, 0, 0) == -10);
	assert_true(wb_comedi_volts(&sc, 0, 65535) == 10);
	assert_true(fabs(wb_comedi_volts(&sc, 0, 65534) - (-9.9 + 19.85 * 65534 / 65535)) < 1e-12);
	/* and a count past maxdata (a driver's bug) */
	sc.maxdata[0] = 4095;
	assert_true(wb_comedi_volts(&sc, 0, 5000) == 10);
}

/* Random raw counts of n scans, ends included now and then. */
static void random_counts(lsampl_t *raw, size_t n, lsampl_t maxdata)
{
	for (size_t i = 0; i < n; i++) {
		unsigned k = tu_int(0, 19);
		raw[i] = k == 0 ? 0 : k == 1 ? maxdata : (lsampl_t)tu_int(1, (unsigned)maxdata - 1);
	}
}

static void to_bytes(const lsampl_t *raw, size_t n, size_t sample_bytes, unsigned char *out)
{
	for (size_t i = 0; i < n; i++) {
		if (sample_bytes == sizeof(lsampl_t)) {
			memcpy(out + i * sample_bytes, &raw[i], sizeof(lsampl_t));
		} else {
			sampl_t s = (sampl_t)raw[i];
			memcpy(out + i * sample_bytes, &s, sizeof(s));
		}
	}
}

static void check_frames(const struct wb_comedi_scan *sc, const double *fr, const lsampl_t *raw,
                         size_t first, size_t n)
{
	for (size_t k = 0; k < n; k++)
		for (unsigned c = 0; c < WB_SOURCE_CHANNELS; c++) {
			double want = 0;
			for (unsigned i = 0; i < sc->n; i++)
				if (sc->column[i] == c)
					want = expect_volts(raw[(first + k) * sc->n + i],
					                    sc->maxdata[i]);
			if (fabs(fr[k * WB_SOURCE_CHANNELS + c] - want) > 1e-12)
				fail_msg("scan %zu column %u: %.15g V, expected %.15g V (WB_SEED=%" PRIu64
				         ")",
				         first + k, c, fr[k * WB_SOURCE_CHANNELS + c], want,
				         tu_seed_value());
		}
}

static void test_decode(void **state)
{
	enum { SCANS = 3000 };
	static lsampl_t raw[SCANS * 3];
	static unsigned char bytes[SCANS * 3 * sizeof(lsampl_t)];
	static double frames[SCANS * WB_SOURCE_CHANNELS];

	(void)state;
	const size_t sizes[2] = { sizeof(sampl_t), sizeof(lsampl_t) };
	const lsampl_t maxes[2] = { 65535, 0xffffff };
	for (int t = 0; t < 2; t++) {
		struct wb_comedi_scan sc = three(sizes[t], maxes[t]);
		size_t sb = wb_comedi_scan_bytes(&sc);
		assert_int_equal(sb, 3 * sizes[t]);
		random_counts(raw, SCANS * 3, maxes[t]);
		to_bytes(raw, SCANS * 3, sizes[t], bytes);
		/* whole scans only, at most max */
		assert_int_equal(wb_comedi_decode(&sc, bytes, sb * 10 + sb - 1, 100, frames), 10);
		check_frames(&sc, frames, raw, 0, 10);
		assert_int_equal(wb_comedi_decode(&sc, bytes, sb * 10, 4, frames), 4);
		assert_int_equal(wb_comedi_decode(&sc, bytes, sb - 1, 4, frames), 0);
		assert_int_equal(wb_comedi_decode(&sc, bytes, SCANS * sb, SCANS, frames), SCANS);
		check_frames(&sc, frames, raw, 0, SCANS);
	}
}

/* Reads through a pipe written in random pieces: every scan once, in
 * order, whatever byte the reads end at. */
static void test_read_pieces(void **state)
{
	enum { SCANS = 4000, WANT = 64 };
	static lsampl_t raw[SCANS * 3];
	static unsigned char bytes[SCANS * 3 * sizeof(lsampl_t)];
	static double frames[WANT * WB_SOURCE_CHANNELS];
	unsigned char buf[WANT * 3 * sizeof(lsampl_t)];
	int fds[2];

	(void)state;
	const size_t sizes[2] = { sizeof(sampl_t), sizeof(lsampl_t) };
	const lsampl_t maxes[2] = { 65535, 0xffffff };
	for (int t = 0; t < 2; t++) {
		struct wb_comedi_scan sc = three(sizes[t], maxes[t]);
		size_t sb = wb_comedi_scan_bytes(&sc), total = SCANS * sb, written = 0;
		size_t scans = 0, carry = 0, reads = 0, mid_sample = 0;
		random_counts(raw, SCANS * 3, maxes[t]);
		to_bytes(raw, SCANS * 3, sizes[t], bytes);
		assert_int_equal(pipe2(fds, O_NONBLOCK | O_CLOEXEC), 0);

		/* nothing there yet */
		assert_int_equal(wb_comedi_read_scans(&sc, fds[0], buf, &carry, WANT, frames), 0);
		while (scans < SCANS) {
			if (written < total) {
				size_t piece = tu_int(0, 3) ? tu_int(1, 7) : tu_int(1, 400);
				if (piece > total - written)
					piece = total - written;
				assert_int_equal(write(fds[1], bytes + written, piece),
				                 (ssize_t)piece);
				written += piece;
			}
			size_t want = tu_int(1, WANT);
			ssize_t n = wb_comedi_read_scans(&sc, fds[0], buf, &carry, want, frames);
			assert_true(n >= 0 && (size_t)n <= want);
			assert_true(carry < sb);
			mid_sample += carry % sizes[t] != 0;
			reads++;
			check_frames(&sc, frames, raw, scans, (size_t)n);
			scans += (size_t)n;
		}
		assert_int_equal(scans, SCANS);
		assert_int_equal(carry, 0);
		assert_true(mid_sample > 0);
		/* the end of the file: the command ended */
		close(fds[1]);
		assert_int_equal(wb_comedi_read_scans(&sc, fds[0], buf, &carry, WANT, frames),
		                 -EIO);
		close(fds[0]);
		/* not a file */
		assert_int_equal(wb_comedi_read_scans(&sc, -1, buf, &carry, WANT, frames), -EBADF);
		fprintf(stderr,
		        "# %zu-byte samples: %d scans in %zu reads, %zu ending inside a sample\n",
		        sizes[t], SCANS, reads, mid_sample);
	}
}

/* A repetition's frames at 4 x 2000 Hz: slow sines on the wired columns,
 * a step now and then. */
static void rep_input(double *in, size_t n, double phase)
{
	for (size_t i = 0; i < n; i++)
		for (unsigned c = 0; c < WB_SOURCE_CHANNELS; c++)
			in[i * WB_SOURCE_CHANNELS + c] =
				sin(2 * M_PI * (10.0 + c) * (double)i / 8000 + phase + c) +
				0.1 * c + (i > n / 2 ? 0.25 : 0);
}

/* Pushes n input frames in random pieces, popping as it goes; returns the
 * frames popped (at most cap). */
static size_t run_rep(wb_decimate *d, const double *in, size_t n, double *out, size_t cap)
{
	size_t fed = 0, got = 0;

	while (fed < n) {
		size_t room = wb_decimate_room(d);
		size_t k = tu_int(1, 700);
		if (k > room)
			k = room;
		if (k > n - fed)
			k = n - fed;
		if (k > 0) {
			assert_int_equal(wb_decimate_push(d, in + fed * WB_SOURCE_CHANNELS, k), 0);
			fed += k;
		}
		size_t want = tu_int(1, 300);
		if (want > cap - got)
			want = cap - got;
		got += wb_decimate_pop(d, out + got * WB_SOURCE_CHANNELS, want);
	}
	for (;;) {
		size_t k = wb_decimate_pop(d, out + got * WB_SOURCE_CHANNELS, cap - got);
		if (k == 0)
			break;
		got += k;
	}
	return got;
}

static void test_decimate(void **state)
{
	enum { FACTOR = 4, N_IN = 8000 * 2, N_OUT = N_IN / FACTOR };
	const bool wired[WB_SOURCE_CHANNELS] = { true, true,  true, true, false,
		                                 true, false, true, true };
	static double in[N_IN * WB_SOURCE_CHANNELS], out[N_OUT * WB_SOURCE_CHANNELS],
		again[N_OUT * WB_SOURCE_CHANNELS];
	static double col[N_IN], ref[N_OUT];

	(void)state;
	errno = 0;
	assert_null(wb_decimate_new(8000, 1, wired));
	assert_int_equal(errno, EINVAL);
	assert_null(wb_decimate_new(8000, 65, wired));
	assert_null(wb_decimate_new(0, 4, wired));
	assert_null(wb_decimate_free(NULL));

	wb_decimate *d = wb_decimate_new(8000, FACTOR, wired);
	assert_non_null(d);
	rep_input(in, N_IN, 0.3);
	size_t got = run_rep(d, in, N_IN, out, N_OUT);
	/* late (soxr gives its output some 850 samples behind its input),
	 * never more than the input gives */
	if (!(got <= N_OUT && got > N_OUT - 1000))
		fail_msg("%zu frames out of %d in", got, N_IN);

	/* each wired column as the held whole-trace resampling of it */
	double worst = 0;
	for (unsigned c = 0; c < WB_SOURCE_CHANNELS; c++) {
		if (!wired[c]) {
			for (size_t k = 0; k < got; k++)
				assert_true(out[k * WB_SOURCE_CHANNELS + c] == 0);
			continue;
		}
		for (size_t i = 0; i < N_IN; i++)
			col[i] = in[i * WB_SOURCE_CHANNELS + c];
		size_t len;
		assert_int_equal(wb_resample_trace_held(8000, 2000, WB_RESAMPLE_DEFAULT, col, N_IN,
		                                        ref, N_OUT, &len),
		                 0);
		assert_int_equal(len, N_OUT);
		for (size_t k = 0; k < got; k++)
			worst = fmax(worst, fabs(out[k * WB_SOURCE_CHANNELS + c] - ref[k]));
	}
	fprintf(stderr,
	        "# decimated by %d: %zu of %d frames out; largest difference from the "
	        "held whole-trace resampling %.3g\n",
	        FACTOR, got, N_OUT, worst);
	assert_true(worst < 1e-9);

	/* The next repetition: the same frames, whatever came before. */
	wb_decimate_restart(d);
	size_t got2 = run_rep(d, in, N_IN / 2, again, N_OUT);
	assert_true(got2 > 0);
	for (size_t k = 0; k < got2; k++)
		for (unsigned c = 0; c < WB_SOURCE_CHANNELS; c++)
			assert_true(fabs(again[k * WB_SOURCE_CHANNELS + c] -
			                 out[k * WB_SOURCE_CHANNELS + c]) < 1e-9);

	/* never more than the room */
	wb_decimate_restart(d);
	size_t room = wb_decimate_room(d);
	assert_true(room > 0);
	assert_int_equal(wb_decimate_push(d, in, room + 1), -EINVAL);
	assert_int_equal(wb_decimate_push(d, in, 0), 0);

	/* no allocation once made: soxr's queues were grown with zeros */
	wb_decimate_restart(d);
	struct mallinfo2 before = mallinfo2();
	for (int rep = 0; rep < 3; rep++) {
		wb_decimate_restart(d);
		run_rep(d, in, N_IN, out, N_OUT);
	}
	struct mallinfo2 after = mallinfo2();
	assert_int_equal(after.uordblks, before.uordblks);
	assert_int_equal(after.hblkhd, before.hblkhd);
	wb_decimate_free(d);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_period),      cmocka_unit_test(test_check_command),
		cmocka_unit_test(test_volts),       cmocka_unit_test(test_decode),
		cmocka_unit_test(test_read_pieces), cmocka_unit_test(test_decimate),
	};
	tu_seed();
	return cmocka_run_group_tests(tests, NULL, NULL);
}
