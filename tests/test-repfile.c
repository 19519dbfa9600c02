/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * A repetition's file: CSV export and import exact to the printed
 * precision, other rates converted on import with their time base kept,
 * trace files read the same way, bad files refused, and the threaded
 * loader handing files over in order.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "repfile.h"
#include "testutil.h"
#include "trace.h"

static char dir[] = "/tmp/test-repfile-XXXXXX";

static char *path_of(const char *name)
{
	static char p[4][512];
	static int k;
	k = (k + 1) % 4;
	snprintf(p[k], sizeof(p[k]), "%s/%.200s", dir, name);
	return p[k];
}

/* Random channels of n samples, written at rate_hz to name. */
static double **write_random(const char *name, double rate_hz, size_t n)
{
	double **ch = malloc(WB_REPFILE_CHANNELS * sizeof(*ch));
	FILE *f = fopen(path_of(name), "w");
	assert_non_null(f);
	for (int c = 0; c < WB_REPFILE_CHANNELS; c++) {
		ch[c] = malloc(n * sizeof(double));
		for (size_t i = 0; i < n; i++)
			ch[c][i] = tu_gauss() * pow(10, tu_uniform(-6, 3));
	}
	assert_int_equal(wb_repfile_write(f, rate_hz, (const double *const *)ch, n), 0);
	fclose(f);
	return ch;
}

static void free_ch(double **ch)
{
	for (int c = 0; c < WB_REPFILE_CHANNELS; c++)
		free(ch[c]);
	free(ch);
}

static void test_csv_round_trip(void **state)
{
	static const double rates[] = { 2000, 1000, 3000, 5000, 44100, 1234.5 };
	for (int k = 0; k < 6; k++) {
		size_t n = tu_int(2, 5000);
		double **ch = write_random("rt.csv", rates[k], n);
		struct wb_repfile t;
		wb_error err;
		/* Loaded at its own rate: the very same doubles. */
		assert_int_equal(wb_repfile_load(path_of("rt.csv"), rates[k], 0, &t, &err), 0);
		assert_int_equal(t.n, n);
		assert_false(t.resampled);
		assert_true(fabs(t.file_rate_hz - rates[k]) < 1e-9 * rates[k]);
		for (int c = 0; c < WB_REPFILE_CHANNELS; c++)
			assert_memory_equal(t.ch[c], ch[c], n * sizeof(double));
		wb_repfile_clear(&t);
		free_ch(ch);
	}
}

/* A sine recorded at another rate keeps its amplitude and its time base. */
static void test_other_rates(void **state)
{
	static const double rates[] = { 5000, 1000, 4000, 3000, 10000 };
	for (int k = 0; k < 5; k++) {
		double fr = rates[k], target = 2000, hz = tu_uniform(5, 100), ph = tu_uniform(0, 6);
		size_t n = (size_t)(3 * fr);
		double **ch = malloc(WB_REPFILE_CHANNELS * sizeof(*ch));
		for (int c = 0; c < WB_REPFILE_CHANNELS; c++) {
			ch[c] = malloc(n * sizeof(double));
			for (size_t i = 0; i < n; i++)
				ch[c][i] = sin(2 * M_PI * hz * (i / fr) + ph + c);
		}
		FILE *f = fopen(path_of("rate.csv"), "w");
		assert_int_equal(wb_repfile_write(f, fr, (const double *const *)ch, n), 0);
		fclose(f);
		struct wb_repfile t;
		wb_error err;
		assert_int_equal(wb_repfile_load(path_of("rate.csv"), target, 0, &t, &err), 0);
		assert_true(t.resampled);
		assert_int_equal(t.n, (size_t)llround(n * target / fr));
		double e = 0;
		for (int c = 0; c < WB_REPFILE_CHANNELS; c++)
			for (size_t i = 200; i + 200 < t.n; i++)
				e = fmax(e, fabs(t.ch[c][i] -
				                 sin(2 * M_PI * hz * (i / target) + ph + c)));
		if (e > 1e-3)
			fail_msg("%g Hz -> %g Hz, sine %g Hz: error %g", fr, target, hz, e);
		wb_repfile_clear(&t);
		free_ch(ch);
	}
}

static void expect_bad(const char *text, size_t line, const char *what)
{
	FILE *f = fopen(path_of("bad.csv"), "w");
	struct wb_repfile t;
	wb_error err;
	fputs(text, f);
	fclose(f);
	assert_int_equal(wb_repfile_load(path_of("bad.csv"), 2000, 0, &t, &err), -EBADMSG);
	assert_int_equal(err.code, EBADMSG);
	if (err.line != line || !strstr(err.message, what))
		fail_msg("\"%s\": line %zu \"%s\", expected line %zu and \"%s\"", text, err.line,
		         err.message, line, what);
}

static void test_bad_csv(void **state)
{
	const char *h = "t_s,sg0,sg1,sg2,sg3,sg4,sg5,v_motor,v_shunt,trigger\n";
	char buf[1024];
	static char buf2[16384];

	snprintf(buf, sizeof(buf), "%s0,1,2,3,4,5,6,7,8,9\n", h);
	expect_bad(buf, 2, "one sample");
	snprintf(buf, sizeof(buf), "%s0.1,1,2,3,4,5,6,7,8,9\n0.2,1,2,3,4,5,6,7,8,9\n", h);
	expect_bad(buf, 2, "first sample must be at 0 s");
	/* 200 rows at 2 kHz, row 101 (t = 0.0495 s) missing: line 101 has
	 * the double step. */
	{
		size_t len = (size_t)snprintf(buf2, sizeof(buf2), "%s", h);
		for (int i = 0; i < 201; i++)
			if (i != 99)
				len += (size_t)snprintf(buf2 + len, sizeof(buf2) - len,
				                        "%g,1,2,3,4,5,6,7,8,9\n", i / 2000.0);
		expect_bad(buf2, 101, "time step 0.001 s");
	}
	snprintf(buf, sizeof(buf), "%s0,1,2,3,4,5,6,7,8,9\n0,1,2,3,4,5,6,7,8,9\n", h);
	expect_bad(buf, 3, "time must increase");
	expect_bad("t_s,sg0,sg1\n0,1,2\n0.1,1,2\n", 1, "3 columns");
	expect_bad("t_s,sg0,sg1,sg2,sg3,sg4,sg5,v_motor,trigger,v_shunt\n0,1,2,3,4,5,6,7,8,9\n", 1,
	           "expected column \"v_shunt\"");
	expect_bad("", 0, "empty file");
}

/* The same samples as a trace file read back alike, at their own rate or
 * converted. */
static void test_trace_files(void **state)
{
	struct wb_trace_channel chans[WB_REPFILE_CHANNELS];
	struct wb_trace_info info;
	size_t n = 4000;
	double **ch = write_random("tr.csv", 2000, n);
	double *frames = malloc(n * WB_REPFILE_CHANNELS * sizeof(double));
	struct wb_repfile a, b;
	wb_error err;

	memset(chans, 0, sizeof(chans));
	for (int c = 0; c < WB_REPFILE_CHANNELS; c++) {
		/* In another order than the CSV's: found by name. */
		int k = WB_REPFILE_CHANNELS - 1 - c;
		snprintf(chans[c].name, sizeof(chans[c].name), "%s", wb_repfile_header[k + 1]);
		chans[c].daq_channel = (uint32_t)c;
		for (size_t i = 0; i < n; i++)
			frames[i * WB_REPFILE_CHANNELS + c] = ch[k][i];
	}
	memset(&info, 0, sizeof(info));
	info.n_channels = WB_REPFILE_CHANNELS;
	info.channels = chans;
	info.sample_rate_hz = 2000;
	info.oversampling = 1;
	info.calibration_serial = "FT1";
	info.params_json = "{}";
	info.rig_text = "";
	wb_trace_writer *w = wb_trace_create(path_of("tr.wbt"), &info, NULL);
	assert_non_null(w);
	assert_int_equal(wb_trace_append(w, frames, n), 0);
	assert_int_equal(wb_trace_close(w, NULL), 0);
	wb_trace_writer_free(w);

	assert_int_equal(wb_repfile_load(path_of("tr.csv"), 2000, 0, &a, &err), 0);
	assert_int_equal(wb_repfile_load(path_of("tr.wbt"), 2000, 0, &b, &err), 0);
	assert_non_null(b.trace);
	assert_int_equal(a.n, b.n);
	for (int c = 0; c < WB_REPFILE_CHANNELS; c++)
		assert_memory_equal(a.ch[c], b.ch[c], n * sizeof(double));
	wb_repfile_clear(&b);
	assert_int_equal(wb_repfile_load(path_of("tr.wbt"), 1000, 0, &b, &err), 0);
	assert_true(b.resampled);
	assert_int_equal(b.n, n / 2);
	wb_repfile_clear(&a);
	wb_repfile_clear(&b);

	/* Closed traces of 0 and 1 frames: refused, the frames counted in the
	 * message (once read after the trace was freed: ASan's finding). */
	for (size_t k = 0; k < 2; k++) {
		char name[32], want[64];
		snprintf(name, sizeof(name), "short%zu.wbt", k);
		w = wb_trace_create(path_of(name), &info, NULL);
		assert_non_null(w);
		assert_int_equal(wb_trace_append(w, frames, k), 0);
		assert_int_equal(wb_trace_close(w, NULL), 0);
		wb_trace_writer_free(w);
		memset(&err, 0, sizeof(err));
		assert_int_equal(wb_repfile_load(path_of(name), 2000, 0, &b, &err), -EBADMSG);
		snprintf(want, sizeof(want), "%zu frame%s: a repetition needs more", k,
		         k == 1 ? "" : "s");
		assert_string_equal(err.message, want);
	}
	/* A file at more than 64 times the rate asked, or less than 1/64. */
	assert_int_equal(wb_repfile_load(path_of("tr.wbt"), 2000.0 / 65, 0, &b, &err), -EBADMSG);
	assert_non_null(strstr(err.message, "more than 64 times"));
	assert_int_equal(wb_repfile_load(path_of("tr.wbt"), 2000.0 * 65, 0, &b, &err), -EBADMSG);
	assert_int_equal(wb_repfile_load(path_of("tr.wbt"), 2000.0 * 64, 0, &b, &err), 0);
	wb_repfile_clear(&b);
	free(frames);
	free_ch(ch);
}

struct order {
	const char *const *paths;
	size_t seen[16], count;
	size_t stop_at;
};

static int load(size_t i, struct wb_repfile *ret, wb_error *ret_err, void *user)
{
	const struct order *o = user;

	return wb_repfile_load(o->paths[i], 2000, 0, ret, ret_err);
}

static int take(size_t i, struct wb_repfile *t, wb_error *ret_err, void *user)
{
	struct order *o = user;
	o->seen[o->count++] = i;
	wb_repfile_clear(t);
	if (i == o->stop_at)
		return wb_error_set(ret_err, ECANCELED, NULL, 0, NULL, "stopped at %zu", i);
	return 0;
}

static void test_load_all(void **state)
{
	const char *paths[8];
	char names[8][64];
	for (int i = 0; i < 8; i++) {
		snprintf(names[i], sizeof(names[i]), "all%d.csv", i);
		free_ch(write_random(names[i], 2000, tu_int(2, 3000)));
		paths[i] = strdup(path_of(names[i]));
	}
	for (unsigned threads = 1; threads <= 3; threads++) {
		struct order o = { .paths = paths, .stop_at = 99 };
		wb_error err;
		assert_int_equal(wb_repfile_load_all(8, threads, load, take, &o, &err), 0);
		assert_int_equal(o.count, 8);
		for (size_t i = 0; i < 8; i++)
			assert_int_equal(o.seen[i], i);
		/* The consumer stops the run, and says why. */
		o = (struct order){ .paths = paths, .stop_at = 3 };
		assert_int_equal(wb_repfile_load_all(8, threads, load, take, &o, &err), -ECANCELED);
		assert_int_equal(o.count, 4);
		assert_string_equal(err.message, "stopped at 3");
	}
	/* A file that fails to load stops it there, in order, named. */
	const char *saved = paths[5];
	char *missing = strdup(path_of("missing.csv"));
	paths[5] = missing;
	struct order o = { .paths = paths, .stop_at = 99 };
	wb_error err;
	assert_int_equal(wb_repfile_load_all(8, 2, load, take, &o, &err), -ENOENT);
	assert_int_equal(o.count, 5);
	assert_int_equal(err.code, ENOENT);
	assert_string_equal(err.file, missing);
	paths[5] = saved;
	free(missing);
	for (int i = 0; i < 8; i++)
		free((char *)paths[i]);
}

static int setup(void **state)
{
	return mkdtemp(dir) ? 0 : -1;
}

static int teardown(void **state)
{
	char cmd[512];
	snprintf(cmd, sizeof(cmd), "rm -rf '%s'", dir);
	return system(cmd) == 0 ? 0 : -1;
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_csv_round_trip), cmocka_unit_test(test_other_rates),
		cmocka_unit_test(test_bad_csv),        cmocka_unit_test(test_trace_files),
		cmocka_unit_test(test_load_all),
	};
	tu_seed();
	return cmocka_run_group_tests(tests, setup, teardown);
}
