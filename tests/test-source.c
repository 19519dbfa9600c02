/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * lib/source: the frame sources the daemon's acquisition thread reads.
 *
 *  - sim, as fast as it can (speed 0): exactly the frames of a wb_simrig
 *    made the same way with the same seed, bit for bit, however they are
 *    read and wherever the drive changes, indices from 0 without a gap;
 *    each start a new repetition (seed + 1), from rest; the rig's
 *    calibration file and tool transform are the simrig's matrix;
 *  - sim in real time: 200 ms of frames take about 200 ms (loosely); a
 *    read waits no longer than its timeout; a reader that stops for longer
 *    than the 4 s buffer gets -EPIPE, sticky until the stop;
 *  - the drive: set_drive changes the crank speed, clamped to max_v;
 *  - the truth: a repetition driven at the steady-state drive of 20 Hz
 *    reads back wb_simrig_steady_truth()'s mean lift; the truth counts
 *    from the frame asked for;
 *  - prepare refuses a swing and k outside the mechanism's range, a bad
 *    wing, veins, mass; the wing factor: Wing8235 [0.5, 0.8] is the
 *    reference, other wings differ as the formula says;
 *  - replay of a trace written with lib/trace.h (channels in another
 *    order, found by name; a trace cut short too): its frames exactly,
 *    then -ENODATA; again from frame 0 at the next start; paced;
 *  - refused: a rate mismatch and a missing trace (naming the file), a rig
 *    without [daq] source, a bad speed; a Comedi device that is not there.
 *
 * Random draws come from testutil.h's generator: WB_SEED=<n> repeats a run.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <cmocka.h>

#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "atical.h"
#include "repfile.h"
#include "rig.h"
#include "simrig.h"
#include "source-sim.h"
#include "source.h"
#include "testutil.h"
#include "trace.h"

#define C9 WB_SOURCE_CHANNELS
#define RATE 2000.0
#define DNAN ((double)NAN)
#define DINF ((double)INFINITY)

static char tmpdir[256];

static double now_s(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

static void sleep_s(double s)
{
	struct timespec ts = { (time_t)s, (long)((s - floor(s)) * 1e9) };
	while (nanosleep(&ts, &ts) != 0)
		;
}

static double *xmalloc(size_t n)
{
	double *p = malloc(n * sizeof(double));
	assert_non_null(p);
	return p;
}

/* A rig from text, named name (its folder resolves relative paths). */
static wb_rig *rig_from(const char *name, const char *text)
{
	wb_error err = { 0 };
	wb_rig *rig = wb_rig_parse(text, strlen(text), name, &err);
	if (!rig) {
		print_error("rig: %s: %s\n", err.field, err.message);
		fail();
	}
	return rig;
}

static wb_source *source_or_fail(const wb_rig *rig, double speed)
{
	wb_error err = { 0 };
	wb_source *s = wb_source_new(rig, speed, &err);
	if (!s) {
		char buf[1024];
		wb_error_format(&err, buf, sizeof(buf));
		print_error("wb_source_new: %s\n", buf);
		fail();
	}
	return s;
}

static const struct wb_source_run reference_run = {
	.wing = "Wing8235",
	.inner_mm = 0.5,
	.outer_mm = 0.8,
	.mass_g = DNAN,
	.amplitude_deg = 45,
	.k = 1.282,
	.seed = 42,
};

static void prepare_or_fail(wb_source *s, const struct wb_source_run *run)
{
	wb_error err = { 0 };
	if (wb_source_prepare(s, run, &err) < 0) {
		print_error("prepare: %s: %s\n", err.field, err.message);
		fail();
	}
}

static void start_or_fail(wb_source *s)
{
	wb_error err = { 0 };
	if (wb_source_start(s, &err) < 0) {
		print_error("start: %s: %s\n", err.field, err.message);
		fail();
	}
}

/* Reads n frames at speed 0 in one go, checking the index. */
static void read_exactly(wb_source *s, double *frames, size_t n, uint64_t want_first)
{
	uint64_t first = 0;
	ssize_t r = wb_source_read(s, frames, n, 0, &first);
	assert_int_equal(r, (ssize_t)n);
	assert_true(first == want_first);
}

static void assert_same_frames(const double *got, const double *want, size_t n, const char *what)
{
	for (size_t i = 0; i < n * C9; i++)
		if (memcmp(&got[i], &want[i], sizeof(double)) != 0) {
			print_error("%s: frame %zu channel %zu: %.17g, expected %.17g (WB_SEED=%llu)\n",
			            what, i / C9, i % C9, got[i], want[i],
			            (unsigned long long)tu_seed_value());
			fail();
		}
}

/* The steady-state drive of the reference rig at f_hz. */
static double steady_drive(double f_hz, struct wb_simrig_truth *ret)
{
	struct wb_simrig_config cfg = { .rate_hz = RATE };
	struct wb_simrig_truth t;
	assert_int_equal(wb_simrig_steady_truth(&cfg, f_hz, &t, NULL), 0);
	if (ret)
		*ret = t;
	return t.mean_drive_v;
}

/* ---- sim, as fast as it can ------------------------------------------- */

static void test_sim_exact(void **state)
{
	(void)state;
	wb_rig *rig = rig_from("rig.ini", "[daq]\nsource = sim\nrate_hz = 2000\n");
	wb_source *s = source_or_fail(rig, 0);
	const struct wb_source_info *info = wb_source_get_info(s);
	struct wb_simrig_config cfg = { .rate_hz = RATE, .seed = 42 };
	const size_t total = 30000;
	double *got = xmalloc(total * C9), *want = xmalloc(total * C9);
	const double v20 = steady_drive(20, NULL);
	wb_error err;

	assert_string_equal(info->kind, "sim");
	assert_true(info->rate_hz == RATE);
	assert_true(info->rail_lo_v == -10 && info->rail_hi_v == 10);
	assert_true(info->has_drive);

	prepare_or_fail(s, &reference_run);
	start_or_fail(s);
	wb_simrig *ref = wb_simrig_new(&cfg, &err);
	assert_non_null(ref);
	/* Random chunks; the drive changes between some of them, for the
	 * source from its next read on, for the simrig from that frame. */
	size_t done = 0;
	while (done < total) {
		size_t n = 1 + tu_below(3000);
		uint64_t first = 0;
		if (n > total - done)
			n = total - done;
		if (tu_below(4) == 0) {
			double v = tu_uniform(0, 1.2 * v20);
			assert_int_equal(wb_source_set_drive(s, v, &err), 0);
			assert_int_equal(wb_simrig_set_drive(ref, v), 0);
		}
		ssize_t r = wb_source_read(s, got + done * C9, n, 0, &first);
		assert_int_equal(r, (ssize_t)n);
		assert_true(first == done);
		assert_int_equal(wb_simrig_generate(ref, want + done * C9, NULL, n), 0);
		done += n;
	}
	assert_same_frames(got, want, total, "first repetition");
	assert_int_equal(wb_source_stop(s), 0);
	/* Reading after the stop is out of turn. */
	uint64_t first;
	assert_int_equal(wb_source_read(s, got, 1, 0, &first), -EINVAL);

	/* The next start: a new repetition from rest, seeded 43. */
	start_or_fail(s);
	read_exactly(s, got, 5000, 0);
	wb_simrig_free(ref);
	cfg.seed = 43;
	ref = wb_simrig_new(&cfg, &err);
	assert_non_null(ref);
	wb_simrig_generate(ref, want, NULL, 5000);
	assert_same_frames(got, want, 5000, "second repetition");
	assert_int_equal(wb_source_stop(s), 0);
	/* A prepare starts the seeds again. */
	prepare_or_fail(s, &reference_run);
	start_or_fail(s);
	read_exactly(s, got, 100, 0);
	wb_simrig_free(ref);
	cfg.seed = 42;
	ref = wb_simrig_new(&cfg, &err);
	wb_simrig_generate(ref, want, NULL, 100);
	assert_same_frames(got, want, 100, "after a new prepare");
	wb_source_stop(s);

	wb_simrig_free(ref);
	free(got);
	free(want);
	assert_null(wb_source_free(s));
	wb_rig_free(rig);
}

/* The rig's calibration file, with its tool transform, is the simrig's
 * working matrix; the rig's shunt and motor gain are the simrig's. */
static void test_sim_rig_calibration(void **state)
{
	(void)state;
	const char *golden = getenv("WB_GOLDEN");
	char text[1024], cal_path[512];
	wb_atical_transform tool = { { 1.5, -2, 3 }, { 5, 0, -10 } };
	struct wb_simrig_config cfg = {
		.rate_hz = RATE,
		.seed = 7,
		.shunt_ohm = 0.2,
		.shunt_gain = 50,
		.volts_per_hz_nominal = 0.25,
		.lift_axis = 1,
		.lift_sign = -1,
	};
	double got[500 * C9], want[500 * C9];
	struct wb_source_run run = reference_run;
	wb_error err;

	if (!golden)
		skip();
	snprintf(cal_path, sizeof(cal_path), "%s/run-wing8235-20hz/FT90017.cal", golden);
	snprintf(text, sizeof(text),
	         "[daq]\nsource = sim\nrate_hz = 2000\n"
	         "[sensor]\ncalibration = %s\nlift_axis = Fy\nlift_sign = -1\n"
	         "tool_dx_mm = 1.5\ntool_dy_mm = -2\ntool_dz_mm = 3\n"
	         "tool_rx_deg = 5\ntool_rz_deg = -10\n"
	         "[power]\nshunt_ohm = 0.2\nshunt_gain = 50\n"
	         "[motor]\nvolts_per_hz = 0.25\n",
	         cal_path);
	wb_rig *rig = rig_from("rig.ini", text);
	wb_source *s = source_or_fail(rig, 0);
	wb_atical *cal = wb_atical_read_file(cal_path, 0, &err);
	assert_non_null(cal);
	assert_int_equal(wb_atical_set_tool_transform(cal, &tool), 0);
	wb_atical_matrix(cal, cfg.cal);
	wb_atical_free(cal);

	run.seed = 7;
	prepare_or_fail(s, &run);
	start_or_fail(s);
	assert_int_equal(wb_source_set_drive(s, 3, &err), 0);
	read_exactly(s, got, 500, 0);
	wb_simrig *ref = wb_simrig_new(&cfg, &err);
	assert_non_null(ref);
	wb_simrig_set_drive(ref, 3);
	wb_simrig_generate(ref, want, NULL, 500);
	assert_same_frames(got, want, 500, "calibration file and tool transform");
	wb_simrig_free(ref);
	wb_source_free(s);
	wb_rig_free(rig);

	/* A calibration file that is not there: the rig file's line. */
	rig = rig_from("dir/rig.ini", "[daq]\nsource = sim\n[sensor]\ncalibration = none.cal\n");
	memset(&err, 0, sizeof(err));
	assert_null(wb_source_new(rig, 0, &err));
	assert_int_equal(err.code, ENOENT);
	assert_string_equal(err.file, "dir/rig.ini");
	assert_int_equal(err.line, 4);
	assert_string_equal(err.field, "sensor.calibration");
	assert_non_null(strstr(err.message, "dir/none.cal"));
	wb_rig_free(rig);

	/* What the simulated rig cannot be, at the rig file's key. */
	rig = rig_from("rig.ini", "[daq]\nsource = sim\nrate_hz = 100\n");
	memset(&err, 0, sizeof(err));
	assert_null(wb_source_new(rig, 0, &err));
	assert_int_equal(err.code, EINVAL);
	assert_string_equal(err.field, "daq.rate_hz");
	assert_int_equal(err.line, 3);
	assert_non_null(strstr(err.message, "100"));
	wb_rig_free(rig);
	rig = rig_from("rig.ini", "[daq]\nsource = sim\n[sensor]\nlift_axis = Tz\n");
	memset(&err, 0, sizeof(err));
	assert_null(wb_source_new(rig, 0, &err));
	assert_string_equal(err.field, "sensor.lift_axis");
	assert_non_null(strstr(err.message, "Tz"));
	wb_rig_free(rig);
}

/* ---- sim in real time ------------------------------------------------- */

static void test_sim_paced(void **state)
{
	(void)state;
	wb_rig *rig = rig_from("rig.ini", "[daq]\nsource = sim\nrate_hz = 2000\n");
	wb_source *s = source_or_fail(rig, 1);
	double *buf = xmalloc(1000 * C9);
	uint64_t first, next = 0;

	start_or_fail(s);
	/* 200 ms of frames take about 200 ms: loosely, a loaded machine
	 * must not fail it. */
	const double t0 = now_s();
	while (next < 400) {
		ssize_t n = wb_source_read(s, buf, 400 - next, 100, &first);
		assert_true(n >= 0);
		assert_true(first == next);
		next += (uint64_t)n;
	}
	const double took = now_s() - t0;
	if (!(took >= 0.15 && took <= 1.0)) {
		print_error("400 frames at 2000 Hz took %.3f s\n", took);
		fail();
	}
	wb_source_stop(s);
	wb_source_free(s);

	/* A read waits no longer than its timeout: at a thousandth of real
	 * time the first frame is due after half a second. */
	s = source_or_fail(rig, 1e-3);
	start_or_fail(s);
	double t1 = now_s();
	assert_int_equal(wb_source_read(s, buf, 10, 30, &first), 0);
	assert_true(first == 0);
	assert_true(now_s() - t1 < 0.4);
	t1 = now_s();
	assert_int_equal(wb_source_read(s, buf, 10, 0, &first), 0);
	assert_true(now_s() - t1 < 0.1);
	wb_source_stop(s);
	wb_source_free(s);

	free(buf);
	wb_rig_free(rig);
}

struct waiting_read {
	wb_source *s;
	double *buf;
	ssize_t n;
	double took_s;
};

static void *read_long(void *p)
{
	struct waiting_read *w = p;
	uint64_t first;
	const double t0 = now_s();

	w->n = wb_source_read(w->s, w->buf, 10, 20000, &first);
	w->took_s = now_s() - t0;
	return NULL;
}

/* wb_source_wake() ends a read's wait from another thread at once, or the
 * next read's when none waits; a new start forgets a wake-up meant for the
 * last acquisition. At a thousandth of real time no frame is due for
 * 100 s: every return before is the wake-up's (or a time-out's). */
static void test_source_wake(void **state)
{
	(void)state;
	wb_rig *rig = rig_from("rig.ini", "[daq]\nsource = sim\nrate_hz = 2000\n");
	wb_source *s = source_or_fail(rig, 1e-3);
	struct waiting_read w = { .s = s, .buf = xmalloc(10 * C9) };
	pthread_t th;
	uint64_t first;

	start_or_fail(s);
	assert_int_equal(pthread_create(&th, NULL, read_long, &w), 0);
	struct timespec pause = { .tv_nsec = 100000000 };
	nanosleep(&pause, NULL);
	wb_source_wake(s);
	assert_int_equal(pthread_join(th, NULL), 0);
	if (!(w.n == 0 && w.took_s >= 0.05 && w.took_s < 5)) {
		print_error("a woken read: %zd frames after %.3f s\n", w.n, w.took_s);
		fail();
	}

	/* No reader waits: the next read returns at once; the one after
	 * waits its time-out again. */
	wb_source_wake(s);
	double t0 = now_s();
	assert_int_equal(wb_source_read(s, w.buf, 10, 20000, &first), 0);
	assert_true(now_s() - t0 < 5);
	t0 = now_s();
	assert_int_equal(wb_source_read(s, w.buf, 10, 200, &first), 0);
	assert_true(now_s() - t0 >= 0.15);

	/* A wake-up before a stop is not the next start's. */
	wb_source_wake(s);
	wb_source_stop(s);
	start_or_fail(s);
	t0 = now_s();
	assert_int_equal(wb_source_read(s, w.buf, 10, 200, &first), 0);
	assert_true(now_s() - t0 >= 0.15);

	wb_source_stop(s);
	wb_source_free(s);
	free(w.buf);
	wb_rig_free(rig);
}

static void test_sim_overrun(void **state)
{
	(void)state;
	wb_rig *rig = rig_from("rig.ini", "[daq]\nsource = sim\nrate_hz = 2000\n");
	/* 100 times real time: the 4 s buffer is 40 ms. */
	wb_source *s = source_or_fail(rig, 100);
	double *buf = xmalloc(8192 * C9);
	uint64_t first;
	ssize_t n;

	start_or_fail(s);
	n = wb_source_read(s, buf, 8192, 100, &first);
	assert_true(n > 0);
	assert_true(first == 0);
	/* Keeping up for a while loses nothing. */
	for (int i = 0; i < 20; i++) {
		uint64_t expect = first + (uint64_t)n;
		n = wb_source_read(s, buf, 8192, 100, &first);
		assert_true(n >= 0);
		assert_true(first == expect);
	}
	/* A reader that stops for 3 buffers' worth has overrun. */
	sleep_s(0.12);
	assert_int_equal(wb_source_read(s, buf, 8192, 100, &first), -EPIPE);
	/* Sticky until the stop. */
	assert_int_equal(wb_source_read(s, buf, 8192, 0, &first), -EPIPE);
	assert_int_equal(wb_source_read(s, buf, 1, 0, &first), -EPIPE);
	wb_source_stop(s);
	start_or_fail(s);
	n = wb_source_read(s, buf, 100, 100, &first);
	assert_true(n > 0);
	assert_true(first == 0);
	wb_source_stop(s);
	wb_source_free(s);
	free(buf);
	wb_rig_free(rig);
}

/* ---- the drive and the truth ------------------------------------------ */

/* One repetition at speed 0 driven at v from frame 0: the truth over the
 * frames from from_index to n. */
static struct wb_source_truth run_at(wb_source *s, double v, uint64_t from_index, size_t n)
{
	struct wb_source_truth t = { 0 };
	double *buf = xmalloc(n * C9);
	wb_error err;

	assert_int_equal(wb_source_sim_truth_from(s, from_index), 0);
	start_or_fail(s);
	assert_int_equal(wb_source_set_drive(s, v, &err), 0);
	read_exactly(s, buf, n, 0);
	/* Not while acquiring. */
	assert_int_equal(wb_source_sim_truth(s, &t), -EBUSY);
	assert_int_equal(wb_source_sim_truth_from(s, 0), -EBUSY);
	wb_source_stop(s);
	assert_int_equal(wb_source_sim_truth(s, &t), 0);
	free(buf);
	return t;
}

static void test_sim_drive(void **state)
{
	(void)state;
	wb_rig *rig = rig_from("rig.ini", "[daq]\nsource = sim\nrate_hz = 2000\n[motor]\n"
	                                  "max_v = 5\n");
	wb_source *s = source_or_fail(rig, 0);
	struct wb_source_truth t10, t20, tmax, tmore;
	wb_error err;

	prepare_or_fail(s, &reference_run);
	t10 = run_at(s, steady_drive(10, NULL), 4000, 8000);
	t20 = run_at(s, steady_drive(20, NULL), 4000, 8000);
	assert_true(fabs(t10.crank_hz - 10) < 0.2);
	assert_true(fabs(t20.crank_hz - 20) < 0.2);
	assert_true(t20.mean_lift_n > 3 * t10.mean_lift_n);
	assert_true(t20.mean_power_w > t10.mean_power_w);
	/* Clamped to [motor] max_v: 5 V and 50 V turn it at the same
	 * speed (the same seed each time, by a prepare). */
	prepare_or_fail(s, &reference_run);
	tmax = run_at(s, 5, 4000, 8000);
	prepare_or_fail(s, &reference_run);
	tmore = run_at(s, 50, 4000, 8000);
	assert_true(tmax.crank_hz > t20.crank_hz);
	assert_true(tmax.crank_hz == tmore.crank_hz);
	/* Below 0 V is 0 V: the crank stays at rest, no cycle. */
	struct wb_source_truth t;
	double buf[100 * C9];
	assert_int_equal(wb_source_sim_truth_from(s, 0), 0);
	start_or_fail(s);
	assert_int_equal(wb_source_set_drive(s, -3, &err), 0);
	read_exactly(s, buf, 100, 0);
	wb_source_stop(s);
	assert_int_equal(wb_source_sim_truth(s, &t), -ENODATA);
	memset(&err, 0, sizeof(err));
	assert_int_equal(wb_source_set_drive(s, DNAN, &err), -EINVAL);
	assert_string_equal(err.field, "drive");
	wb_source_free(s);
	wb_rig_free(rig);
}

static void test_sim_truth(void **state)
{
	(void)state;
	wb_rig *rig = rig_from("rig.ini", "[daq]\nsource = sim\nrate_hz = 2000\n");
	wb_source *s = source_or_fail(rig, 0);
	struct wb_simrig_truth steady;
	struct wb_source_truth t;
	const double v = steady_drive(20, &steady);
	double buf[10 * C9];

	/* Before any start there is nothing. */
	assert_int_equal(wb_source_sim_truth(s, &t), -ENODATA);
	prepare_or_fail(s, &reference_run);
	/* The tare and settle of a repetition (1.5 s, 15 time constants of
	 * the motor), then 4 s of measurement. */
	t = run_at(s, v, 3000, 11000);
	if (!(fabs(t.mean_lift_n - steady.mean_lift_n) < 0.01 * steady.mean_lift_n)) {
		print_error("mean lift %.6g N, steady %.6g N\n", t.mean_lift_n, steady.mean_lift_n);
		fail();
	}
	assert_true(fabs(t.mean_power_w - steady.mean_power_w) < 0.01 * steady.mean_power_w);
	assert_true(fabs(t.crank_hz - 20) < 0.1);
	assert_true(t.cycles >= 77 && t.cycles <= 80);

	/* From frame 0 the spin-up is in it: another mean. */
	struct wb_source_truth all = run_at(s, v, 0, 11000);
	assert_true(all.cycles > t.cycles);
	assert_true(all.mean_lift_n < t.mean_lift_n);

	/* A truth from beyond the frames read: none. */
	assert_int_equal(wb_source_sim_truth_from(s, 1000000), 0);
	start_or_fail(s);
	read_exactly(s, buf, 10, 0);
	wb_source_stop(s);
	assert_int_equal(wb_source_sim_truth(s, &t), -ENODATA);
	wb_source_free(s);
	wb_rig_free(rig);
}

/* ---- prepare and the wing --------------------------------------------- */

static void test_sim_prepare_refused(void **state)
{
	(void)state;
	wb_rig *rig = rig_from("rig.ini", "[daq]\nsource = sim\n");
	wb_source *s = source_or_fail(rig, 0);
	struct wb_source_run run;
	wb_error err;

	run = reference_run;
	run.amplitude_deg = 95;
	memset(&err, 0, sizeof(err));
	assert_int_equal(wb_source_prepare(s, &run, &err), -EINVAL);
	assert_string_equal(err.field, "amplitude_deg");
	assert_non_null(strstr(err.message, "95"));
	run = reference_run;
	run.k = 2.5;
	memset(&err, 0, sizeof(err));
	assert_int_equal(wb_source_prepare(s, &run, &err), -EINVAL);
	assert_string_equal(err.field, "k");
	assert_non_null(strstr(err.message, "2.5"));
	run = reference_run;
	run.wing = "wing8235";
	memset(&err, 0, sizeof(err));
	assert_int_equal(wb_source_prepare(s, &run, &err), -EINVAL);
	assert_string_equal(err.field, "wing");
	assert_non_null(strstr(err.message, "wing8235"));
	run = reference_run;
	run.outer_mm = -1;
	memset(&err, 0, sizeof(err));
	assert_int_equal(wb_source_prepare(s, &run, &err), -EINVAL);
	assert_string_equal(err.field, "veins");
	run = reference_run;
	run.mass_g = 0;
	memset(&err, 0, sizeof(err));
	assert_int_equal(wb_source_prepare(s, &run, &err), -EINVAL);
	assert_string_equal(err.field, "mass_g");
	run.mass_g = 500;
	memset(&err, 0, sizeof(err));
	assert_int_equal(wb_source_prepare(s, &run, &err), -EINVAL);
	assert_string_equal(err.field, "wing_mass_g");

	/* Not while acquiring. */
	start_or_fail(s);
	assert_int_equal(wb_source_prepare(s, &reference_run, &err), -EBUSY);
	wb_source_stop(s);
	prepare_or_fail(s, &reference_run);
	wb_source_free(s);
	wb_rig_free(rig);
}

/* The truth of a 2 s repetition at the reference's 20 Hz drive from
 * frame 2000, for run. */
static struct wb_source_truth wing_truth(wb_source *s, const struct wb_source_run *run)
{
	prepare_or_fail(s, run);
	return run_at(s, steady_drive(20, NULL), 2000, 6000);
}

static void test_wing_factor(void **state)
{
	(void)state;
	static const struct {
		const char *layout;
		double inner, outer, factor;
	} cases[] = {
		{ "Wing8235", 0.5, 0.8, 1.0 },   { "Wing00", 0.5, 0.8, 0.749 },
		{ "Wing00", 1.0, 2.0, 0.749 },   { "Wing0535", 0.5, 0.8, 0.855 },
		{ "Wing8989", 0.5, 0.8, 1.070 }, { "Wing8235", 0.3, 0.5, 0.905 },
		{ "Wing8235", 0.8, 1.2, 1.129 },
	};
	wb_rig *rig = rig_from("rig.ini", "[daq]\nsource = sim\n");
	wb_source *s = source_or_fail(rig, 0);
	double w, prev;

	/* The figures the header gives. */
	for (size_t i = 0; i < sizeof(cases) / sizeof(cases[0]); i++) {
		assert_int_equal(wb_source_sim_wing_factor(cases[i].layout, cases[i].inner,
		                                           cases[i].outer, &w),
		                 0);
		if (!(fabs(w - cases[i].factor) < 0.0006)) {
			print_error("%s [%g, %g]: %.6f, expected %.3f\n", cases[i].layout,
			            cases[i].inner, cases[i].outer, w, cases[i].factor);
			fail();
		}
	}
	assert_int_equal(wb_source_sim_wing_factor("Wing8235", 0.5, 0.8, &w), 0);
	assert_true(w == 1);
	assert_int_equal(wb_source_sim_wing_factor(NULL, 0, 0, &w), 0);
	assert_true(w == 1);
	/* Increasing and smooth in a vein's diameter. */
	assert_int_equal(wb_source_sim_wing_factor("Wing8235", 0.5, 0.1, &prev), 0);
	for (double d = 0.11; d < 3; d += 0.01) {
		assert_int_equal(wb_source_sim_wing_factor("Wing8235", 0.5, d, &w), 0);
		assert_true(w > prev && w - prev < 0.01);
		prev = w;
	}
	w = 7;
	assert_int_equal(wb_source_sim_wing_factor("Wing9935", 0.5, 0.8, &w), -EINVAL);
	assert_int_equal(wb_source_sim_wing_factor("Wing8235", 0, 0.8, &w), -EINVAL);
	assert_int_equal(wb_source_sim_wing_factor("Wing8235", 0.5, DNAN, &w), -EINVAL);
	assert_int_equal(wb_source_sim_wing_factor("Wing8235", 0.5, 11, &w), -EINVAL);
	assert_true(w == 7);

	/* Wing8235 [0.5, 0.8] is the reference wing: the same truth as the
	 * simrig's own reference, to the bit (the same frames). */
	struct wb_source_truth ref = wing_truth(s, &reference_run);
	{
		struct wb_simrig_config cfg = { .rate_hz = RATE, .seed = reference_run.seed };
		struct wb_simrig_truth t;
		double *buf = xmalloc(6000 * C9);
		wb_simrig *sr = wb_simrig_new(&cfg, NULL);
		assert_non_null(sr);
		wb_simrig_set_drive(sr, steady_drive(20, NULL));
		wb_simrig_generate(sr, buf, NULL, 2000);
		wb_simrig_truth_reset(sr);
		wb_simrig_generate(sr, buf, NULL, 4000);
		assert_int_equal(wb_simrig_truth(sr, &t), 0);
		assert_true(t.mean_lift_n == ref.mean_lift_n);
		assert_true(t.mean_power_w == ref.mean_power_w);
		wb_simrig_free(sr);
		free(buf);
	}
	/* Another wing another truth: less lift without bracing, more with
	 * thicker veins. */
	struct wb_source_run run = reference_run;
	run.wing = "Wing00";
	struct wb_source_truth bare = wing_truth(s, &run);
	run = reference_run;
	run.inner_mm = 0.8;
	run.outer_mm = 1.2;
	struct wb_source_truth thick = wing_truth(s, &run);
	assert_true(bare.mean_lift_n < 0.85 * ref.mean_lift_n);
	assert_true(thick.mean_lift_n > 1.05 * ref.mean_lift_n);
	/* A weighed wing changes the inertia only: the same mean lift to a
	 * fraction of a percent, not the same frames. */
	run = reference_run;
	run.mass_g = 3;
	struct wb_source_truth heavy = wing_truth(s, &run);
	assert_true(heavy.mean_lift_n != ref.mean_lift_n);
	assert_true(fabs(heavy.mean_lift_n - ref.mean_lift_n) < 0.02 * ref.mean_lift_n);
	wb_source_free(s);
	wb_rig_free(rig);
}

/* ---- replay ----------------------------------------------------------- */

/* Writes a trace of n random frames at rate_hz to tmpdir/name, channels
 * in reverse order; closed or left cut short. Returns the frames as the
 * source hands them on (sg0..trigger). */
static double *write_trace(const char *name, double rate_hz, size_t n, bool close)
{
	wb_rig *rig = wb_rig_new();
	struct wb_trace_channel chans[C9], rev[C9];
	struct wb_trace_info info;
	static const uint8_t sha[WB_SHA256_DIGEST_SIZE];
	char path[512];
	double *frames = xmalloc(n * C9), *file = xmalloc(n * C9);

	assert_non_null(rig);
	wb_repfile_trace_info(rig, rate_hz, 1, "FT00000", sha, "{}", chans, &info);
	for (int c = 0; c < C9; c++)
		rev[c] = chans[C9 - 1 - c];
	info.channels = rev;
	info.frames_per_block = 256;
	for (size_t i = 0; i < n * C9; i++)
		frames[i] = tu_uniform(-10, 10);
	for (size_t i = 0; i < n; i++)
		for (int c = 0; c < C9; c++)
			file[i * C9 + (size_t)c] = frames[i * C9 + (size_t)(C9 - 1 - c)];
	snprintf(path, sizeof(path), "%s/%s", tmpdir, name);
	unlink(path);
	wb_trace_writer *w = wb_trace_create(path, &info, NULL);
	assert_non_null(w);
	assert_int_equal(wb_trace_append(w, file, n), 0);
	if (close)
		assert_int_equal(wb_trace_close(w, NULL), 0);
	wb_trace_writer_free(w);
	free(file);
	wb_rig_free(rig);
	return frames;
}

static wb_rig *replay_rig(const char *device, double rate_hz)
{
	char name[512], text[1024];

	snprintf(name, sizeof(name), "%s/rig.ini", tmpdir);
	snprintf(text, sizeof(text), "[daq]\nsource = replay\ndevice = %s\nrate_hz = %g\n", device,
	         rate_hz);
	return rig_from(name, text);
}

static void test_replay(void **state)
{
	(void)state;
	const size_t n = 3000;
	double *want = write_trace("rep.wbt", RATE, n, true);
	wb_rig *rig = replay_rig("rep.wbt", RATE);
	wb_source *s = source_or_fail(rig, 0);
	const struct wb_source_info *info = wb_source_get_info(s);
	double *got = xmalloc(n * C9);
	struct wb_source_truth t;
	uint64_t first;
	wb_error err;

	assert_string_equal(info->kind, "replay");
	assert_true(info->rate_hz == RATE);
	assert_true(info->rail_lo_v == -10 && info->rail_hi_v == 10);
	assert_false(info->has_drive);
	/* Nothing to prepare for. */
	prepare_or_fail(s, &reference_run);
	for (int rep = 0; rep < 2; rep++) {
		size_t done = 0;
		start_or_fail(s);
		while (done < n) {
			ssize_t r = wb_source_read(s, got + done * C9, 1 + tu_below(700), 0,
			                           &first);
			assert_true(r > 0);
			assert_true(first == done);
			done += (size_t)r;
		}
		assert_int_equal(done, n);
		assert_same_frames(got, want, n, "replay");
		assert_int_equal(wb_source_read(s, got, 10, 0, &first), -ENODATA);
		assert_int_equal(wb_source_read(s, got, 10, 100, &first), -ENODATA);
		wb_source_stop(s);
	}
	memset(&err, 0, sizeof(err));
	assert_int_equal(wb_source_set_drive(s, 1, &err), -ENOTSUP);
	assert_int_equal(wb_source_sim_truth_from(s, 0), -ENOTSUP);
	assert_int_equal(wb_source_sim_truth(s, &t), -ENOTSUP);
	wb_source_free(s);

	/* Paced: 3000 frames at ten times 2000 Hz take about 150 ms; a late
	 * reader at the end has overrun nothing. */
	s = source_or_fail(rig, 10);
	start_or_fail(s);
	const double t0 = now_s();
	size_t done = 0;
	while (done < 1000) {
		ssize_t r = wb_source_read(s, got + done * C9, 1000 - done, 100, &first);
		assert_true(r >= 0);
		done += (size_t)r;
	}
	sleep_s(0.3);
	while (done < n) {
		ssize_t r = wb_source_read(s, got + done * C9, n, 100, &first);
		assert_true(r > 0);
		assert_true(first == done);
		done += (size_t)r;
	}
	assert_true(now_s() - t0 > 0.3);
	assert_same_frames(got, want, n, "paced replay");
	assert_int_equal(wb_source_read(s, got, 10, 10, &first), -ENODATA);
	wb_source_stop(s);
	wb_source_free(s);
	wb_rig_free(rig);
	free(want);

	/* A trace cut short (its writer gone without closing it): its whole
	 * blocks. */
	want = write_trace("short.wbt", RATE, 1000, false);
	rig = replay_rig("short.wbt", RATE);
	s = source_or_fail(rig, 0);
	start_or_fail(s);
	read_exactly(s, got, 1000, 0);
	assert_same_frames(got, want, 1000, "a trace cut short");
	assert_int_equal(wb_source_read(s, got, 10, 0, &first), -ENODATA);
	wb_source_stop(s);
	wb_source_free(s);
	wb_rig_free(rig);
	free(want);
	free(got);
}

static void test_replay_refused(void **state)
{
	(void)state;
	char path[512];
	wb_error err;
	wb_rig *rig;

	/* A rate that is not the rig's, naming the file and both rates. */
	free(write_trace("fast.wbt", 5000, 100, true));
	snprintf(path, sizeof(path), "%s/fast.wbt", tmpdir);
	rig = replay_rig("fast.wbt", RATE);
	memset(&err, 0, sizeof(err));
	assert_null(wb_source_new(rig, 1, &err));
	assert_int_equal(err.code, EINVAL);
	assert_string_equal(err.file, path);
	assert_non_null(strstr(err.message, "5000 Hz"));
	assert_non_null(strstr(err.message, "2000 Hz"));
	wb_rig_free(rig);

	/* A file that is not there, named as resolved against the rig's
	 * folder. */
	snprintf(path, sizeof(path), "%s/missing.wbt", tmpdir);
	rig = replay_rig("missing.wbt", RATE);
	memset(&err, 0, sizeof(err));
	errno = 0;
	assert_null(wb_source_new(rig, 1, &err));
	assert_int_equal(errno, ENOENT);
	assert_int_equal(err.code, ENOENT);
	assert_string_equal(err.file, path);
	wb_rig_free(rig);

	/* A file that is no trace: the trace's own error. */
	snprintf(path, sizeof(path), "%s/rig.ini", tmpdir);
	FILE *f = fopen(path, "w");
	assert_non_null(f);
	fputs("not a trace\n", f);
	fclose(f);
	rig = replay_rig(path, RATE);
	memset(&err, 0, sizeof(err));
	assert_null(wb_source_new(rig, 1, &err));
	assert_int_equal(err.code, EBADMSG);
	assert_string_equal(err.file, path);
	wb_rig_free(rig);
}

/* ---- the choice of source ---------------------------------------------- */

static void test_choice(void **state)
{
	(void)state;
	wb_error err, want;
	wb_rig *rig;

	/* No [daq] source: wb_rig_require_source()'s refusal. */
	rig = rig_from("rig.ini", "[daq]\nrate_hz = 2000\n");
	memset(&err, 0, sizeof(err));
	memset(&want, 0, sizeof(want));
	errno = 0;
	assert_null(wb_source_new(rig, 1, &err));
	assert_int_equal(errno, EBADMSG);
	assert_int_equal(wb_rig_require_source(rig, &want), -EBADMSG);
	assert_int_equal(err.code, want.code);
	assert_string_equal(err.file, want.file);
	assert_string_equal(err.field, want.field);
	assert_string_equal(err.message, want.message);
	wb_rig_free(rig);

	/* Comedi: a device that is not there is refused at its line
	 * (tests/test-source-comedi.c and the comedi-vm test do the rest). */
	rig = rig_from("rig.ini", "[daq]\nsource = comedi\ndevice = /nonexistent/comedi9\n");
	memset(&err, 0, sizeof(err));
	errno = 0;
	assert_null(wb_source_new(rig, 1, &err));
	assert_int_equal(errno, ENOENT);
	assert_int_equal(err.code, ENOENT);
	assert_string_equal(err.field, "daq.device");
	assert_int_equal(err.line, 3);
	assert_non_null(strstr(err.message, "/nonexistent/comedi9"));
	wb_rig_free(rig);

	/* Speeds. */
	rig = rig_from("rig.ini", "[daq]\nsource = sim\n");
	const double bad[] = { -1, DNAN, DINF, 2e6 };
	for (size_t i = 0; i < sizeof(bad) / sizeof(bad[0]); i++) {
		memset(&err, 0, sizeof(err));
		assert_null(wb_source_new(rig, bad[i], &err));
		assert_int_equal(err.code, EINVAL);
		assert_string_equal(err.field, "speed");
	}
	assert_null(wb_source_new(NULL, 1, &err));
	assert_null(wb_source_free(NULL));
	assert_null(wb_source_get_info(NULL));
	assert_int_equal(wb_source_sim_truth_from(NULL, 0), -ENOTSUP);
	wb_rig_free(rig);
}

static int setup_tmpdir(void **state)
{
	(void)state;
	snprintf(tmpdir, sizeof(tmpdir), "%s/test-source-XXXXXX",
	         getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp");
	return mkdtemp(tmpdir) ? 0 : -1;
}

static int teardown_tmpdir(void **state)
{
	static const char *const names[] = { "rep.wbt", "short.wbt", "fast.wbt", "rig.ini" };
	char path[512];

	(void)state;
	for (size_t i = 0; i < sizeof(names) / sizeof(names[0]); i++) {
		snprintf(path, sizeof(path), "%s/%s", tmpdir, names[i]);
		unlink(path);
	}
	return rmdir(tmpdir);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test_setup(test_sim_exact, tu_reseed_setup),
		cmocka_unit_test_setup(test_sim_rig_calibration, tu_reseed_setup),
		cmocka_unit_test_setup(test_sim_paced, tu_reseed_setup),
		cmocka_unit_test_setup(test_source_wake, tu_reseed_setup),
		cmocka_unit_test_setup(test_sim_overrun, tu_reseed_setup),
		cmocka_unit_test_setup(test_sim_drive, tu_reseed_setup),
		cmocka_unit_test_setup(test_sim_truth, tu_reseed_setup),
		cmocka_unit_test_setup(test_sim_prepare_refused, tu_reseed_setup),
		cmocka_unit_test_setup(test_wing_factor, tu_reseed_setup),
		cmocka_unit_test_setup(test_replay, tu_reseed_setup),
		cmocka_unit_test_setup(test_replay_refused, tu_reseed_setup),
		cmocka_unit_test_setup(test_choice, tu_reseed_setup),
	};

	tu_seed();
	return cmocka_run_group_tests(tests, setup_tmpdir, teardown_tmpdir);
}
