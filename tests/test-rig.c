/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * lib/rig: the golden rig file; every default; every key's range, each
 * error at the right line and key with the right words; unknown, duplicate
 * and misplaced keys and sections; bad numbers; channel clashes and the
 * other checks across keys; the calibration path against the rig file's
 * folder; comments and the syntax inih allows; I/O errors; and a seeded
 * random round trip (random valid values, formatted at random, read back
 * exactly).
 *
 * Random values come from a seeded generator: WB_SEED=<n> repeats a run.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <cmocka.h>

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "rig.h"
#include "testutil.h"

/* double, not float: -Wdouble-promotion */
#define DNAN ((double)NAN)
#define DINF ((double)INFINITY)

/* ---- helpers ---------------------------------------------------------- */

static wb_rig *parse(const char *text, wb_error *err)
{
	return wb_rig_parse(text, strlen(text), "rig.ini", err);
}

/* text must fail at line, on key ("" for none), with a message holding
 * needle. */
static void expect_error_at(const char *text, size_t line, const char *key, const char *needle,
                            const char *file, int lineno)
{
	wb_error err;
	memset(&err, 0, sizeof(err));
	errno = 0;
	wb_rig *r = parse(text, &err);
	if (r || errno != EBADMSG || err.code != EBADMSG || err.line != line ||
	    strcmp(err.field, key) != 0 || !strstr(err.message, needle) ||
	    strcmp(err.file, "rig.ini") != 0) {
		char buf[600];
		wb_error_format(&err, buf, sizeof(buf));
		print_error("%s:%d: input:\n%s\n-> %s (errno %d, line %zu, key \"%s\")\n"
		            "expected line %zu, key \"%s\", message with \"%s\"\n",
		            file, lineno, text, r ? "success" : buf, errno, err.line, err.field,
		            line, key, needle);
		wb_rig_free(r);
		fail();
	}
}

#define expect_error(text, line, key, needle) \
	expect_error_at(text, line, key, needle, __FILE__, __LINE__)

static wb_rig *expect_ok_at(const char *text, const char *file, int lineno)
{
	wb_error err;
	memset(&err, 0x5a, sizeof(err));
	wb_error before = err;
	wb_rig *r = parse(text, &err);
	if (!r) {
		char buf[600];
		wb_error_format(&err, buf, sizeof(buf));
		print_error("%s:%d: input:\n%s\n-> %s\n", file, lineno, text, buf);
		fail();
	}
	/* untouched on success */
	assert_memory_equal(&err, &before, sizeof(err));
	return r;
}

#define expect_ok(text) expect_ok_at(text, __FILE__, __LINE__)

static char *read_all(const char *path, size_t *ret_len)
{
	FILE *f = fopen(path, "rb");
	assert_non_null(f);
	char *buf = NULL;
	size_t len = 0, cap = 0;
	int c;
	while ((c = fgetc(f)) != EOF) {
		if (len + 1 >= cap) {
			cap = cap ? cap * 2 : 4096;
			buf = realloc(buf, cap);
			assert_non_null(buf);
		}
		buf[len++] = (char)c;
	}
	fclose(f);
	*ret_len = len;
	return buf;
}

static void write_file(const char *path, const char *text, size_t len)
{
	FILE *f = fopen(path, "wb");
	assert_non_null(f);
	assert_int_equal(fwrite(text, 1, len, f), len);
	assert_int_equal(fclose(f), 0);
}

/* The defaults of rig.h, restated. */
static void expect_defaults(const wb_rig *r)
{
	assert_int_equal(r->daq.source, WB_RIG_SOURCE_NONE);
	assert_string_equal(r->daq.device, "/dev/comedi0");
	assert_int_equal(r->daq.subdevice, 0);
	assert_true(r->daq.rate_hz == 2000);
	assert_int_equal(r->daq.oversample, 1);
	assert_true(r->daq.range_v == 10);
	assert_int_equal(r->daq.aref, WB_RIG_AREF_DIFF);
	for (unsigned i = 0; i < WB_RIG_GAUGES; i++)
		assert_int_equal(r->channels.gauges[i], i);
	assert_int_equal(r->channels.motor_voltage, 6);
	assert_int_equal(r->channels.shunt, 7);
	assert_int_equal(r->channels.trigger, 8);
	assert_null(r->sensor.calibration);
	assert_null(r->sensor.calibration_path);
	assert_int_equal(r->sensor.calibration_index, 0);
	assert_int_equal(r->sensor.lift_axis, WB_RIG_AXIS_FZ);
	assert_int_equal(r->sensor.lift_sign, 1);
	assert_true(r->sensor.tool_dx_mm == 0 && r->sensor.tool_dy_mm == 0 &&
	            r->sensor.tool_dz_mm == 0);
	assert_true(r->sensor.tool_rx_deg == 0 && r->sensor.tool_ry_deg == 0 &&
	            r->sensor.tool_rz_deg == 0);
	assert_true(r->power.shunt_ohm == 0.1);
	assert_true(r->power.shunt_gain == 20);
	assert_true(r->trigger.threshold_v == 2.5);
	assert_true(r->trigger.hysteresis_v == 0);
	assert_true(r->run.tare_s == 0.5);
	assert_true(r->run.settle_s == 1.0);
	assert_true(r->run.measure_s == 4.0);
	assert_int_equal(r->run.repetitions, 10);
	assert_int_equal(r->filter.order, 4);
	assert_true(r->filter.atten_db == 40);
	assert_true(r->filter.cutoff_mult == 8);
	assert_true(r->filter.cutoff_hz == 0);
	assert_int_equal(r->motor.drive, WB_RIG_DRIVE_COMEDI);
	assert_int_equal(r->motor.drive_subdevice, 1);
	assert_int_equal(r->motor.drive_channel, 0);
	assert_true(r->motor.volts_per_hz == 0.2);
	assert_true(r->motor.max_v == 10);
}

/* ---- the golden file and the defaults --------------------------------- */

static void test_golden(void **state)
{
	const char *g = getenv("WB_GOLDEN");
	char path[PATH_MAX + 16], dir[PATH_MAX], *real;
	wb_error err;
	size_t len;

	(void)state;
	if (!g)
		skip();
	snprintf(dir, sizeof(dir), "%s/run-wing8235-20hz", g);
	snprintf(path, sizeof(path), "%s/rig.ini", dir);
	wb_rig *r = wb_rig_read_file(path, &err);
	if (!r) {
		char buf[600];
		wb_error_format(&err, buf, sizeof(buf));
		fail_msg("%s", buf);
	}
	/* What the file says, and defaults for the rest. */
	assert_int_equal(r->daq.source, WB_RIG_SOURCE_NONE);
	assert_true(r->daq.rate_hz == 2000);
	for (unsigned i = 0; i < WB_RIG_GAUGES; i++)
		assert_int_equal(r->channels.gauges[i], i);
	assert_int_equal(r->channels.motor_voltage, 6);
	assert_int_equal(r->channels.shunt, 7);
	assert_int_equal(r->channels.trigger, 8);
	assert_string_equal(r->sensor.calibration, "FT90017.cal");
	assert_int_equal(r->sensor.lift_axis, WB_RIG_AXIS_FZ);
	assert_int_equal(r->sensor.lift_sign, 1);
	assert_true(r->power.shunt_ohm == 0.1 && r->power.shunt_gain == 20);
	assert_true(r->trigger.threshold_v == 2.5);
	assert_true(r->run.tare_s == 0.5 && r->run.settle_s == 1 && r->run.measure_s == 4);
	assert_int_equal(r->run.repetitions, 10);
	assert_int_equal(r->filter.order, 4);
	assert_true(r->filter.atten_db == 40 && r->filter.cutoff_mult == 8 &&
	            r->filter.cutoff_hz == 0);
	assert_int_equal(r->motor.drive_subdevice, 1);

	/* Where it came from; the calibration beside it, absolute. */
	assert_string_equal(r->path, path);
	real = realpath(dir, NULL);
	assert_non_null(real);
	assert_string_equal(r->dir, real);
	char cal[PATH_MAX + 16];
	snprintf(cal, sizeof(cal), "%s/FT90017.cal", real);
	assert_string_equal(r->sensor.calibration_path, cal);
	assert_int_equal(access(r->sensor.calibration_path, R_OK), 0);
	free(real);
	char *text = read_all(path, &len);
	assert_int_equal(r->text_len, len);
	assert_memory_equal(r->text, text, len);
	assert_int_equal(r->text[len], '\0');
	free(text);

	assert_int_equal(wb_rig_key_line(r, "daq.rate_hz"), 3);
	assert_int_equal(wb_rig_key_line(r, "run.tare_s"), 19);
	assert_int_equal(wb_rig_key_line(r, "daq.source"), 0);
	assert_int_equal(wb_rig_key_line(r, "daq.bogus"), -ENOENT);
	assert_int_equal(wb_rig_key_line(r, "rate_hz"), -ENOENT);

	/* The golden file names no source: only who acquires minds. */
	memset(&err, 0, sizeof(err));
	assert_int_equal(wb_rig_require_source(r, &err), -EBADMSG);
	assert_int_equal(err.code, EBADMSG);
	assert_string_equal(err.field, "daq.source");
	assert_int_equal(err.line, 0);
	assert_string_equal(err.file, path);
	assert_non_null(strstr(err.message, "comedi, sim or replay"));
	assert_int_equal(wb_rig_require_source(r, NULL), -EBADMSG);
	r = wb_rig_free(r);
	assert_null(r);
}

static void test_defaults(void **state)
{
	(void)state;
	wb_rig *r = wb_rig_new();
	assert_non_null(r);
	expect_defaults(r);
	assert_string_equal(r->path, "");
	assert_string_equal(r->dir, ".");
	assert_int_equal(r->text_len, 0);
	assert_string_equal(r->text, "");
	wb_rig_free(r);

	static const char *const empties[] = {
		"",
		"\n\n\n",
		"; nothing\n# at all\n",
		"[daq]\n[channels]\n[sensor]\n[power]\n[trigger]\n[run]\n[filter]\n[motor]\n",
		"\xef\xbb\xbf",
		"  \t \r\n",
	};
	for (size_t i = 0; i < sizeof(empties) / sizeof(empties[0]); i++) {
		r = expect_ok(empties[i]);
		expect_defaults(r);
		assert_int_equal(wb_rig_key_line(r, "run.tare_s"), 0);
		wb_rig_free(r);
	}
	/* NULL and zero bytes: an empty file */
	wb_error err;
	r = wb_rig_parse(NULL, 0, NULL, &err);
	assert_non_null(r);
	expect_defaults(r);
	assert_string_equal(r->path, "<memory>");
	assert_string_equal(r->dir, ".");
	wb_rig_free(r);
	assert_null(wb_rig_free(NULL));

	r = expect_ok("[daq]\nsource = sim\n");
	assert_int_equal(wb_rig_require_source(r, NULL), 0);
	assert_int_equal(r->daq.source, WB_RIG_SOURCE_SIM);
	wb_rig_free(r);
}

/* ---- every key's range ------------------------------------------------- */

enum kind { K_DOUBLE, K_UINT };

struct spec {
	const char *section, *name;
	enum kind kind;
	double lo, hi;
	bool lo_open, hi_open;
	const char *unit;
	/* text before the key's section (other sections) and inside it,
	 * before the key, that makes the bounds acceptable; NULL: none. */
	const char *before, *within;
	/* a cross-key check refuses the bounds themselves: skip accepting
	 * them */
	bool bounds_refused;
};

static const struct spec specs[] = {
	{ "daq", "subdevice", K_UINT, 0, 255, 0, 0, "", "[motor]\ndrive_subdevice = 7\n", NULL, 0 },
	{ "daq", "rate_hz", K_DOUBLE, 0, 1e6, 1, 0, "Hz", NULL, NULL, 0 },
	{ "daq", "oversample", K_UINT, 1, 64, 0, 0, "", NULL, NULL, 0 },
	{ "daq", "range_v", K_DOUBLE, 0, 100, 1, 0, "V", NULL, NULL, 0 },
	{ "channels", "motor_voltage", K_UINT, 0, 255, 0, 0, "", NULL,
	  "gauges = 10,11,12,13,14,15\n", 0 },
	{ "channels", "shunt", K_UINT, 0, 255, 0, 0, "", NULL, "gauges = 10,11,12,13,14,15\n", 0 },
	{ "channels", "trigger", K_UINT, 0, 255, 0, 0, "", NULL, "gauges = 10,11,12,13,14,15\n",
	  0 },
	{ "sensor", "calibration_index", K_UINT, 0, 63, 0, 0, "", NULL, NULL, 0 },
	{ "sensor", "tool_dx_mm", K_DOUBLE, -1000, 1000, 0, 0, "mm", NULL, NULL, 0 },
	{ "sensor", "tool_dy_mm", K_DOUBLE, -1000, 1000, 0, 0, "mm", NULL, NULL, 0 },
	{ "sensor", "tool_dz_mm", K_DOUBLE, -1000, 1000, 0, 0, "mm", NULL, NULL, 0 },
	{ "sensor", "tool_rx_deg", K_DOUBLE, -360, 360, 0, 0, "deg", NULL, NULL, 0 },
	{ "sensor", "tool_ry_deg", K_DOUBLE, -360, 360, 0, 0, "deg", NULL, NULL, 0 },
	{ "sensor", "tool_rz_deg", K_DOUBLE, -360, 360, 0, 0, "deg", NULL, NULL, 0 },
	{ "power", "shunt_ohm", K_DOUBLE, 0, 1e6, 1, 0, "ohm", NULL, NULL, 0 },
	{ "power", "shunt_gain", K_DOUBLE, 0, 1e6, 1, 0, "", NULL, NULL, 0 },
	{ "trigger", "threshold_v", K_DOUBLE, -100, 100, 0, 0, "V", NULL, NULL, 1 },
	{ "trigger", "hysteresis_v", K_DOUBLE, 0, 100, 0, 0, "V", "[daq]\nrange_v = 100\n", NULL,
	  0 },
	{ "run", "tare_s", K_DOUBLE, 0, 60, 1, 0, "s", NULL, NULL, 0 },
	{ "run", "settle_s", K_DOUBLE, 0, 600, 0, 0, "s", NULL, NULL, 0 },
	{ "run", "measure_s", K_DOUBLE, 0, 3600, 1, 0, "s", NULL, NULL, 0 },
	{ "run", "repetitions", K_UINT, 1, 1000, 0, 0, "", NULL, NULL, 0 },
	{ "filter", "order", K_UINT, 1, 16, 0, 0, "", NULL, NULL, 0 },
	{ "filter", "atten_db", K_DOUBLE, 0, 200, 1, 0, "dB", NULL, NULL, 0 },
	{ "filter", "cutoff_mult", K_DOUBLE, 0, 1000, 1, 0, "", NULL, NULL, 0 },
	{ "filter", "cutoff_hz", K_DOUBLE, 0, 1e6, 1, 0, "Hz", NULL, NULL, 1 },
	{ "motor", "drive_subdevice", K_UINT, 0, 255, 0, 0, "", "[daq]\nsubdevice = 9\n", NULL, 0 },
	{ "motor", "drive_channel", K_UINT, 0, 255, 0, 0, "", NULL, NULL, 0 },
	{ "motor", "volts_per_hz", K_DOUBLE, 0, 100, 1, 0, "V/Hz", NULL, NULL, 0 },
	{ "motor", "max_v", K_DOUBLE, 0, 100, 1, 0, "V", NULL, NULL, 0 },
};

#define N_SPECS (sizeof(specs) / sizeof(specs[0]))

/* The file for spec s with value v, a random number of comment and blank
 * lines before the key; the key's line goes to *ret_line. */
static void spec_file(const struct spec *s, const char *v, char *buf, size_t size, size_t *ret_line)
{
	size_t o = 0, line = 1;
	const char *p;

	o += (size_t)snprintf(buf + o, size - o, "%s", s->before ? s->before : "");
	for (p = buf; *p; p++)
		line += *p == '\n';
	unsigned pad = tu_int(0, 4);
	for (unsigned i = 0; i < pad; i++, line++)
		o += (size_t)snprintf(buf + o, size - o, i % 2 ? "\n" : "; padding %u\n", i);
	o += (size_t)snprintf(buf + o, size - o, "[%s]\n", s->section);
	line++;
	if (s->within) {
		o += (size_t)snprintf(buf + o, size - o, "%s", s->within);
		for (p = s->within; *p; p++)
			line += *p == '\n';
	}
	o += (size_t)snprintf(buf + o, size - o, "%s = %s\n", s->name, v);
	*ret_line = line;
}

static double spec_value(const wb_rig *r, const struct spec *s)
{
	/* by name, without the library's table */
#define F(sec, k) \
	if (strcmp(s->section, #sec) == 0 && strcmp(s->name, #k) == 0) \
	return (double)r->sec.k
	F(daq, subdevice);
	F(daq, rate_hz);
	F(daq, oversample);
	F(daq, range_v);
	F(channels, motor_voltage);
	F(channels, shunt);
	F(channels, trigger);
	F(sensor, calibration_index);
	F(sensor, tool_dx_mm);
	F(sensor, tool_dy_mm);
	F(sensor, tool_dz_mm);
	F(sensor, tool_rx_deg);
	F(sensor, tool_ry_deg);
	F(sensor, tool_rz_deg);
	F(power, shunt_ohm);
	F(power, shunt_gain);
	F(trigger, threshold_v);
	F(trigger, hysteresis_v);
	F(run, tare_s);
	F(run, settle_s);
	F(run, measure_s);
	F(run, repetitions);
	F(filter, order);
	F(filter, atten_db);
	F(filter, cutoff_mult);
	F(filter, cutoff_hz);
	F(motor, drive_subdevice);
	F(motor, drive_channel);
	F(motor, volts_per_hz);
	F(motor, max_v);
#undef F
	fail_msg("no field for %s.%s", s->section, s->name);
	return DNAN;
}

static void spec_reject(const struct spec *s, const char *v, const char *needle)
{
	char text[1024], key[64];
	size_t line;
	spec_file(s, v, text, sizeof(text), &line);
	snprintf(key, sizeof(key), "%s.%s", s->section, s->name);
	expect_error_at(text, line, key, needle, __FILE__, __LINE__);
}

static void spec_accept(const struct spec *s, const char *v, double want)
{
	char text[1024];
	size_t line;
	spec_file(s, v, text, sizeof(text), &line);
	wb_rig *r = expect_ok(text);
	double got = spec_value(r, s);
	if (!(got == want))
		fail_msg("%s.%s = %s read as %.17g, expected %.17g", s->section, s->name, v, got,
		         want);
	char key[64];
	snprintf(key, sizeof(key), "%s.%s", s->section, s->name);
	assert_int_equal(wb_rig_key_line(r, key), (long)line);
	wb_rig_free(r);
}

static void test_ranges(void **state)
{
	char v[64], needle[200], range[128];
	unsigned checked = 0;

	(void)state;
	for (size_t i = 0; i < N_SPECS; i++) {
		const struct spec *s = &specs[i];
		const char *sp = *s->unit ? " " : "";
		char lo[32], hi[32];
		snprintf(lo, sizeof(lo), "%.15g", s->lo);
		snprintf(hi, sizeof(hi), "%.15g", s->hi);

		if (s->kind == K_UINT) {
			snprintf(range, sizeof(range), "expected a whole number from %s to %s, got",
			         lo, hi);
			static const char *const bad[] = {
				"-1",  "1.0", "+1",  "0x1", "",
				"1e2", "4x",  "1 2", "nan", "99999999999999999999"
			};
			for (size_t j = 0; j < sizeof(bad) / sizeof(bad[0]); j++) {
				snprintf(needle, sizeof(needle), "%s \"%s\"", range, bad[j]);
				spec_reject(s, bad[j], needle);
				checked++;
			}
			snprintf(v, sizeof(v), "%.0f", s->hi + 1);
			snprintf(needle, sizeof(needle), "%s \"%s\"", range, v);
			spec_reject(s, v, needle);
			if (s->lo > 0) {
				snprintf(v, sizeof(v), "%.0f", s->lo - 1);
				snprintf(needle, sizeof(needle), "%s \"%s\"", range, v);
				spec_reject(s, v, needle);
			}
			if (!s->bounds_refused) {
				spec_accept(s, lo, s->lo);
				spec_accept(s, hi, s->hi);
			}
			snprintf(v, sizeof(v), "%.0f", floor((s->lo + s->hi) / 2));
			if (!s->within && !s->before && strcmp(s->section, "channels") != 0)
				spec_accept(s, v, floor((s->lo + s->hi) / 2));
			checked += 4;
			continue;
		}

		/* doubles: the whole range when the value is no number */
		if (!s->lo_open && !s->hi_open)
			snprintf(range, sizeof(range), "from %s to %s%s%s", lo, hi, sp, s->unit);
		else
			snprintf(range, sizeof(range), "%s %s and %s %s%s%s",
			         s->lo_open ? "above" : "at least", lo,
			         s->hi_open ? "below" : "at most", hi, sp, s->unit);
		static const char *const bad[] = { "4x",    "",      "1e",  "0x10", "1,5",
			                           "1.5.2", "+",     ".",   "e5",   "1 5",
			                           "- 1",   "1e5e5", "--1", "\"1\"" };
		for (size_t j = 0; j < sizeof(bad) / sizeof(bad[0]); j++) {
			char q[32];
			snprintf(q, sizeof(q), "%s", bad[j]);
			if (strcmp(bad[j], "\"1\"") == 0)
				snprintf(q, sizeof(q), "\\\"1\\\"");
			snprintf(needle, sizeof(needle), "expected a number %s, got \"%s\"", range,
			         q);
			spec_reject(s, bad[j], needle);
			checked++;
		}
		static const char *const nonfinite[] = { "nan", "NaN", "inf", "-inf", "infinity" };
		for (size_t j = 0; j < sizeof(nonfinite) / sizeof(nonfinite[0]); j++) {
			snprintf(needle, sizeof(needle), "expected a finite number %s, got \"%s\"",
			         range, nonfinite[j]);
			spec_reject(s, nonfinite[j], needle);
			checked++;
		}
		snprintf(needle, sizeof(needle), "expected a number %s, got \"1e999\" (too large",
		         range);
		spec_reject(s, "1e999", needle);
		snprintf(needle, sizeof(needle), "expected a number %s, got \"-1e999\" (too large",
		         range);
		spec_reject(s, "-1e999", needle);

		/* each bound: the violated one named */
		double below = s->lo_open ? s->lo : s->lo - fmax(1e-9, fabs(s->lo) * 1e-12);
		double above = s->hi_open ? s->hi : s->hi + fmax(1e-9, fabs(s->hi) * 1e-12);
		snprintf(v, sizeof(v), "%.17g", below);
		snprintf(needle, sizeof(needle), "expected a number %s %s%s%s, got \"%s\"",
		         s->lo_open ? "above" : "at least", lo, sp, s->unit, v);
		spec_reject(s, v, needle);
		snprintf(v, sizeof(v), "%.17g", above);
		snprintf(needle, sizeof(needle), "expected a number %s %s%s%s, got \"%s\"",
		         s->hi_open ? "below" : "at most", hi, sp, s->unit, v);
		spec_reject(s, v, needle);
		spec_reject(s, "-1e300", "expected a number");
		spec_reject(s, "1e300", "expected a number");
		checked += 6;

		if (!s->bounds_refused) {
			if (!s->lo_open)
				spec_accept(s, lo, s->lo);
			if (!s->hi_open)
				spec_accept(s, hi, s->hi);
		}
		/* a value inside, in some of the forms the grammar allows */
		double mid = s->lo + (s->hi - s->lo) * 0.00390625;
		if (strcmp(s->name, "rate_hz") == 0)
			mid = 2000;
		if (strcmp(s->name, "range_v") == 0 || strcmp(s->name, "threshold_v") == 0 ||
		    strcmp(s->name, "cutoff_hz") == 0)
			mid = 3.25;
		snprintf(v, sizeof(v), "%.17g", mid);
		spec_accept(s, v, mid);
		snprintf(v, sizeof(v), "%.6e", mid);
		spec_accept(s, v, strtod(v, NULL));
		snprintf(v, sizeof(v), "+%.17g", fabs(mid));
		if (mid >= 0)
			spec_accept(s, v, mid);
		checked += 3;
	}
	fprintf(stderr, "# %u range checks over %zu keys\n", checked, N_SPECS);
}

static void test_other_values(void **state)
{
	wb_rig *r;

	(void)state;
	/* source */
	static const struct {
		const char *text;
		enum wb_rig_source want;
	} src[] = {
		{ "comedi", WB_RIG_SOURCE_COMEDI },
		{ "sim", WB_RIG_SOURCE_SIM },
		{ "replay", WB_RIG_SOURCE_REPLAY },
	};
	for (size_t i = 0; i < 3; i++) {
		char text[64];
		snprintf(text, sizeof(text), "[daq]\nsource = %s\n", src[i].text);
		r = expect_ok(text);
		assert_int_equal(r->daq.source, src[i].want);
		assert_string_equal(wb_rig_source_name(r->daq.source), src[i].text);
		wb_rig_free(r);
	}
	assert_string_equal(wb_rig_source_name(WB_RIG_SOURCE_NONE), "");
	assert_null(wb_rig_source_name((enum wb_rig_source)9));
	expect_error("[daq]\nsource = Sim\n", 2, "daq.source",
	             "expected comedi, sim or replay, got \"Sim\"");
	expect_error("[daq]\nsource =\n", 2, "daq.source", "got \"\"");
	expect_error("[daq]\nsource = sim sim\n", 2, "daq.source", "got \"sim sim\"");

	/* device */
	r = expect_ok("[daq]\ndevice = /dev/comedi3\n");
	assert_string_equal(r->daq.device, "/dev/comedi3");
	wb_rig_free(r);
	expect_error("[daq]\ndevice =\n", 2, "daq.device", "expected a device path");

	/* axis and sign */
	static const char *const axes[] = { "Fx", "Fy", "Fz", "Tx", "Ty", "Tz" };
	for (int i = 0; i < 6; i++) {
		char text[64];
		snprintf(text, sizeof(text), "[sensor]\nlift_axis = %s\nlift_sign = -1\n", axes[i]);
		r = expect_ok(text);
		assert_int_equal(r->sensor.lift_axis, i);
		assert_int_equal(r->sensor.lift_sign, -1);
		assert_string_equal(wb_rig_axis_name(r->sensor.lift_axis), axes[i]);
		wb_rig_free(r);
	}
	assert_null(wb_rig_axis_name((enum wb_rig_axis)6));
	expect_error("[sensor]\nlift_axis = fz\n", 2, "sensor.lift_axis",
	             "expected Fx, Fy, Fz, Tx, Ty or Tz, got \"fz\"");
	expect_error("[sensor]\nlift_axis = Mz\n", 2, "sensor.lift_axis", "got \"Mz\"");
	r = expect_ok("[sensor]\nlift_sign = +1\n");
	assert_int_equal(r->sensor.lift_sign, 1);
	wb_rig_free(r);
	static const char *const signs[] = { "0", "2", "-2", "1.0", "-1.0", "", "one", "--1" };
	for (size_t i = 0; i < sizeof(signs) / sizeof(signs[0]); i++) {
		char text[64], needle[64];
		snprintf(text, sizeof(text), "\n[sensor]\nlift_sign = %s\n", signs[i]);
		snprintf(needle, sizeof(needle), "expected 1 or -1, got \"%s\"", signs[i]);
		expect_error(text, 3, "sensor.lift_sign", needle);
	}

	/* gauges */
	r = expect_ok("[channels]\ngauges = 5, 4 ,3,\t2 , 1,0\nmotor_voltage = 200\n");
	for (unsigned i = 0; i < 6; i++)
		assert_int_equal(r->channels.gauges[i], 5 - i);
	wb_rig_free(r);
	static const char *const gauges[] = {
		"0,1,2,3,4",     "0,1,2,3,4,5,9", "",
		"0,1,2,3,4,",    ",0,1,2,3,4",    "0,1,2,3,4,x",
		"0;1;2;3;4;5",   "0,1,2,3,4,256", "0,1,2,3,4,-5",
		"0 1,2,3,4,5,9", "0,,1,2,3,4",    "0,1,2,3,4,5.0",
	};
	for (size_t i = 0; i < sizeof(gauges) / sizeof(gauges[0]); i++) {
		char text[128];
		snprintf(text, sizeof(text), "[channels]\ngauges = %s\n", gauges[i]);
		expect_error(text, 2, "channels.gauges",
		             "expected six channel numbers from 0 to 255 separated by commas "
		             "(SG0 to SG5; none for a gauge not wired)");
	}
	expect_error("[channels]\ngauges = 0,1,2,3,4,0\n", 2, "channels.gauges",
	             "channel 0 is listed twice (SG0 and SG5)");

	/* gauges not wired: none, as often as wanted, never all six */
	r = expect_ok("[channels]\ngauges = 0, none,2,none ,4,\tnone\n");
	for (unsigned i = 0; i < 6; i++)
		assert_int_equal(r->channels.gauges[i], i % 2 ? WB_RIG_CHANNEL_NONE : i);
	wb_rig_free(r);
	static const char *const nones[] = { "None,1,2,3,4,5", "0,1,2,3,4,non\xd0\xb5",
		                             "0,1,2,3,4,non", "0,1,2,3,4,none5",
		                             "0,1,2,3,4,n one" };
	for (size_t i = 0; i < sizeof(nones) / sizeof(nones[0]); i++) {
		char text[128];
		snprintf(text, sizeof(text), "[channels]\ngauges = %s\n", nones[i]);
		expect_error(text, 2, "channels.gauges", "none for a gauge not wired");
	}
	expect_error("[channels]\ngauges = none,none,none,none,none,none\n", 2, "channels.gauges",
	             "no gauge is wired: at least one must be a channel");
	/* a gauge that is none frees its channel for another role */
	r = expect_ok("[channels]\ngauges = 0,1,2,3,4,none\ntrigger = 5\nshunt = 8\n");
	assert_int_equal(r->channels.gauges[5], WB_RIG_CHANNEL_NONE);
	assert_int_equal(r->channels.trigger, 5);
	wb_rig_free(r);
	/* the kernel's comedi_test board: eight inputs for nine roles */
	r = expect_ok("[channels]\ngauges = 0,2,3,4,5,none\nmotor_voltage = 6\nshunt = 7\n"
	              "trigger = 1\n");
	wb_rig_free(r);

	/* aref */
	static const char *const arefs[] = { "diff", "ground", "common", "other" };
	for (int i = 0; i < 4; i++) {
		char text[64];
		snprintf(text, sizeof(text), "[daq]\naref = %s\n", arefs[i]);
		r = expect_ok(text);
		assert_int_equal(r->daq.aref, i);
		assert_string_equal(wb_rig_aref_name(r->daq.aref), arefs[i]);
		wb_rig_free(r);
	}
	assert_null(wb_rig_aref_name((enum wb_rig_aref)4));
	expect_error("[daq]\naref = DIFF\n", 2, "daq.aref",
	             "expected diff, ground, common or other, got \"DIFF\"");
	expect_error("[daq]\naref =\n", 2, "daq.aref", "got \"\"");

	/* the motor drive */
	r = expect_ok("[motor]\ndrive = none\n");
	assert_int_equal(r->motor.drive, WB_RIG_DRIVE_NONE);
	assert_string_equal(wb_rig_drive_name(r->motor.drive), "none");
	wb_rig_free(r);
	r = expect_ok("[motor]\ndrive = comedi\n");
	assert_int_equal(r->motor.drive, WB_RIG_DRIVE_COMEDI);
	assert_string_equal(wb_rig_drive_name(r->motor.drive), "comedi");
	wb_rig_free(r);
	assert_null(wb_rig_drive_name((enum wb_rig_drive)2));
	expect_error("[motor]\ndrive = off\n", 2, "motor.drive",
	             "expected comedi or none, got \"off\"");
	expect_error("[motor]\ndrive = none\ndrive = comedi\n", 3, "motor.drive",
	             "given twice (first on line 2)");

	/* calibration: empty means none */
	r = expect_ok("[sensor]\ncalibration =\n");
	assert_null(r->sensor.calibration);
	assert_null(r->sensor.calibration_path);
	wb_rig_free(r);
}

/* ---- structure --------------------------------------------------------- */

static void test_structure(void **state)
{
	(void)state;
	expect_error("[daq]\nrate_hz = 2000\n[bogus]\n", 3, "",
	             "unknown section [bogus]; the sections are [daq], [channels]");
	/* an unknown section without keys is still an error */
	expect_error("[Daq]\n", 1, "", "unknown section [Daq]");
	expect_error("[ daq ]\n", 1, "", "unknown section [ daq ]");
	expect_error("[]\nrate_hz = 1\n", 1, "", "unknown section []");
	expect_error("[daq\n", 1, "", "section header \"[daq\" without a closing ]");
	expect_error("[daq] junk\n", 1, "", "unexpected text \"junk\" after the section header");
	expect_error("[daq]\nsource = sim\n\n[daq]\n", 4, "",
	             "section [daq] given twice (first on line 1)");
	expect_error("[run]\nfoo = 1\n", 2, "run.foo",
	             "unknown key \"foo\"; [run] has tare_s, settle_s, measure_s, repetitions");
	expect_error("[run]\nTare_s = 1\n", 2, "run.Tare_s", "unknown key");
	expect_error("[daq]\nrate_hz = 2000\n[run]\nrate_hz = 2000\n", 4, "run.rate_hz",
	             "unknown key");
	expect_error("rate_hz = 2000\n[daq]\n", 1, "rate_hz", "key outside any section");
	expect_error("[run]\ntare_s = 1\nsettle_s = 1\ntare_s = 1\n", 4, "run.tare_s",
	             "given twice (first on line 2)");
	/* the same key twice, once with ':' */
	expect_error("[run]\ntare_s = 1\ntare_s: 2\n", 3, "run.tare_s", "given twice");
	expect_error("[run]\ngarbage\n", 2, "",
	             "expected \"key = value\", a [section] or a comment, got \"garbage\"");
	expect_error("[run]\n   garbage  \r\n", 2, "", "got \"garbage  \"");
	expect_error("[run]\n= 3\n", 2, "", "expected a key before '='");
	/* the first error is the one reported */
	expect_error("[run]\ntare_s = -1\n[bogus]\nsettle_s = x\n", 2, "run.tare_s", "above 0 s");
	expect_error("[run]\ngarbage\ntare_s = -1\n", 2, "", "garbage");
	expect_error("[bogus]\n[run]\ngarbage\n", 1, "", "unknown section");
	/* a NUL byte, a line too long */
	static const char nul[] = "[run]\ntare_s = 1\0\n";
	wb_error err;
	assert_null(wb_rig_parse(nul, sizeof(nul) - 1, "rig.ini", &err));
	assert_int_equal(err.line, 2);
	assert_string_equal(err.message, "NUL byte in the line");
	char longline[400];
	snprintf(longline, sizeof(longline), "[sensor]\n\ncalibration = %0*d\n", 190, 0);
	expect_error(longline, 3, "", "line longer than 197 characters");
	/* 197 characters exactly is fine */
	snprintf(longline, sizeof(longline), "[sensor]\ncalibration = %0*d\r\n", 197 - 14, 7);
	wb_rig *r = expect_ok(longline);
	assert_int_equal(strlen(r->sensor.calibration), 197 - 14);
	wb_rig_free(r);
	/* a long comment line too */
	snprintf(longline, sizeof(longline), "; %0*d\n[run]\n", 300, 0);
	expect_error(longline, 1, "", "line longer than");
}

static void test_comments_and_syntax(void **state)
{
	wb_rig *r;

	(void)state;
	r = expect_ok("; a comment\n"
	              "# another\n"
	              "  ; indented comment\n"
	              "[run] ; the run\n");
	expect_defaults(r);
	wb_rig_free(r);
	expect_error("[run]\nrepetitions = 7;x\n", 2, "run.repetitions", "got \"7;x\"");
	expect_error("[run]\ntare_s = 1 # not a comment\n", 2, "run.tare_s",
	             "got \"1 # not a comment\"");
	r = expect_ok("[run] # a comment\n"
	              "tare_s = 0.25 ; inline\n"
	              "  settle_s=2\n"
	              "\tmeasure_s :  3\n"
	              "repetitions\t=\t7\t;\tseven\n");
	assert_true(r->run.tare_s == 0.25 && r->run.settle_s == 2 && r->run.measure_s == 3);
	assert_int_equal(r->run.repetitions, 7);
	assert_int_equal(wb_rig_key_line(r, "run.measure_s"), 4);
	wb_rig_free(r);

	/* CRLF, a byte order mark, no final line end */
	r = expect_ok("\xef\xbb\xbf[run]\r\ntare_s = 0.75\r\n\r\nsettle_s = 0");
	assert_true(r->run.tare_s == 0.75 && r->run.settle_s == 0);
	assert_int_equal(wb_rig_key_line(r, "run.settle_s"), 4);
	wb_rig_free(r);
	/* a byte order mark only counts at the start */
	expect_error("[run]\n\xef\xbb\xbftare_s = 1\n", 2, "run.\xef\xbb\xbftare_s",
	             "unknown key \"\xef\xbb\xbftare_s\"");
	/* control bytes in a key are not copied into the error's key */
	expect_error("[run]\nta\x1bre = 1\n", 2, "run.ta?re", "unknown key \"ta\\x1bre\"");

	/* indented keys are keys, not continuation lines */
	r = expect_ok("[run]\n  tare_s = 1\n  settle_s = 2\n");
	assert_true(r->run.tare_s == 1 && r->run.settle_s == 2);
	wb_rig_free(r);

	/* values keep inner spaces; a path may hold ';' without a space */
	r = expect_ok("[sensor]\ncalibration = my cal;v2.cal ; the file\n");
	assert_string_equal(r->sensor.calibration, "my cal;v2.cal");
	wb_rig_free(r);
}

/* ---- checks across keys ------------------------------------------------- */

static void test_channel_clash(void **state)
{
	static const char *const names[] = { "motor_voltage", "shunt", "trigger" };
	char text[256], needle[128];

	(void)state;
	/* each single channel onto each gauge and onto each other */
	for (int i = 0; i < 3; i++) {
		for (unsigned g = 0; g < 6; g++) {
			snprintf(text, sizeof(text), "[channels]\n%s = %u\n", names[i], g);
			snprintf(needle, sizeof(needle),
			         "channel %u is also SG%u of channels.gauges (its default)", g, g);
			char key[64];
			snprintf(key, sizeof(key), "channels.%s", names[i]);
			expect_error(text, 2, key, needle);
		}
		for (int j = 0; j < 3; j++) {
			if (i == j)
				continue;
			unsigned ch = 6 + (unsigned)j;
			snprintf(text, sizeof(text), "[channels]\n%s = %u\n", names[i], ch);
			snprintf(needle, sizeof(needle),
			         "channel %u is also channels.%s (its default)", ch, names[j]);
			char key[64];
			snprintf(key, sizeof(key), "channels.%s", names[i]);
			expect_error(text, 2, key, needle);
		}
	}
	/* reported at the later line, naming the earlier */
	expect_error("[channels]\ntrigger = 20\n\nshunt = 20\n", 4, "channels.shunt",
	             "channel 20 is also channels.trigger (line 2)");
	expect_error("[channels]\ntrigger = 3\ngauges = 9,10,11,12,3,13\n", 3, "channels.gauges",
	             "channel 3 (SG4) is also channels.trigger (line 2)");
	expect_error("[channels]\ngauges = 9,10,11,12,3,13\ntrigger = 12\n", 3, "channels.trigger",
	             "channel 12 is also SG3 of channels.gauges (line 2)");
	/* moving gauges onto a default channel */
	expect_error("[channels]\ngauges = 0,1,2,3,4,7\n", 2, "channels.gauges",
	             "channel 7 (SG5) is also channels.shunt (its default)");
	/* the first clash met in the file */
	expect_error("[channels]\nshunt = 30\ntrigger = 31\nmotor_voltage = 31\n"
	             "gauges = 30,1,2,3,4,5\n",
	             4, "channels.motor_voltage", "also channels.trigger (line 3)");

	/* a permutation is fine */
	wb_rig *r = expect_ok("[channels]\ngauges = 8,7,6,5,4,3\nmotor_voltage = 2\n"
	                      "shunt = 1\ntrigger = 0\n");
	assert_int_equal(r->channels.gauges[0], 8);
	assert_int_equal(r->channels.trigger, 0);
	wb_rig_free(r);
}

static void test_cross_checks(void **state)
{
	wb_rig *r;

	(void)state;
	/* cutoff_mult and cutoff_hz: one or the other */
	expect_error("[filter]\ncutoff_mult = 8\ncutoff_hz = 100\n", 3, "filter.cutoff_hz",
	             "give filter.cutoff_mult or filter.cutoff_hz, not both "
	             "(filter.cutoff_mult is on line 2)");
	expect_error("[filter]\ncutoff_hz = 100\n\ncutoff_mult = 8\n", 4, "filter.cutoff_mult",
	             "(filter.cutoff_hz is on line 2)");
	r = expect_ok("[filter]\ncutoff_hz = 160\n");
	assert_true(r->filter.cutoff_hz == 160 && r->filter.cutoff_mult == 0);
	wb_rig_free(r);
	/* cutoff_hz against the rate, wherever the rate is */
	expect_error("[filter]\ncutoff_hz = 1000\n", 2, "filter.cutoff_hz",
	             "must lie below half the sample rate, daq.rate_hz / 2 = 1000 Hz");
	expect_error("[filter]\ncutoff_hz = 400\n[daq]\nrate_hz = 800\n", 4, "daq.rate_hz",
	             "filter.cutoff_hz = 400 Hz must lie below half");
	r = expect_ok("[filter]\ncutoff_hz = 999.5\n");
	wb_rig_free(r);

	/* oversampling */
	expect_error("[daq]\nrate_hz = 100000\noversample = 11\n", 3, "daq.oversample",
	             "daq.rate_hz * daq.oversample = 1100000 Hz, above the most the "
	             "acquisition runs at, 1000000 Hz");
	r = expect_ok("[daq]\nrate_hz = 100000\noversample = 10\n");
	assert_int_equal(r->daq.oversample, 10);
	wb_rig_free(r);

	/* trigger threshold inside the ADC range; hysteresis that re-arms */
	expect_error("[trigger]\nthreshold_v = 10\n", 2, "trigger.threshold_v",
	             "trigger.threshold_v = 10 V must lie inside the ADC range, -10 to 10 V");
	expect_error("[trigger]\nthreshold_v = -11\n", 2, "trigger.threshold_v", "ADC range");
	expect_error("[trigger]\nthreshold_v = 2\n[daq]\nrange_v = 1\n", 4, "daq.range_v",
	             "-1 to 1 V");
	expect_error("[trigger]\nhysteresis_v = 12.5\n", 2, "trigger.hysteresis_v",
	             "threshold_v - trigger.hysteresis_v = -10 V must lie above "
	             "-daq.range_v = -10 V");
	r = expect_ok("[trigger]\nhysteresis_v = 12.4\n");
	wb_rig_free(r);

	/* at least one sample of tare */
	expect_error("[run]\ntare_s = 0.0004\n", 2, "run.tare_s",
	             "run.tare_s = 0.0004 s is less than one sample at daq.rate_hz = 2000 Hz");
	r = expect_ok("[run]\ntare_s = 0.0005\n");
	wb_rig_free(r);
	expect_error("[run]\ntare_s = 0.01\n[daq]\nrate_hz = 50\n", 4, "daq.rate_hz",
	             "less than one sample");

	/* of several checks across keys, the earliest line is reported */
	expect_error("[filter]\ncutoff_mult = 8\ncutoff_hz = 100\n[channels]\ntrigger = 3\n", 3,
	             "filter.cutoff_hz", "not both");
	expect_error("[channels]\ntrigger = 3\n[filter]\ncutoff_mult = 8\ncutoff_hz = 100\n", 2,
	             "channels.trigger", "channel 3");
	expect_error("[motor]\ndrive_subdevice = 0\n[run]\ntare_s = 0.0001\n", 2,
	             "motor.drive_subdevice", "are both 0");

	/* the motor drive is not the analog input */
	expect_error("[motor]\ndrive_subdevice = 0\n", 2, "motor.drive_subdevice",
	             "motor.drive_subdevice and daq.subdevice are both 0");
	expect_error("[daq]\nsubdevice = 1\n", 2, "daq.subdevice", "are both 1");
	r = expect_ok("[daq]\nsubdevice = 1\n[motor]\ndrive_subdevice = 0\n");
	wb_rig_free(r);
	/* without a drive, its subdevice does not matter */
	r = expect_ok("[motor]\ndrive = none\ndrive_subdevice = 0\n");
	wb_rig_free(r);
	expect_error("[motor]\ndrive = comedi\ndrive_subdevice = 0\n", 3, "motor.drive_subdevice",
	             "are both 0");
}

/* ---- paths and files ---------------------------------------------------- */

static char tmpdir[PATH_MAX];

static void rm_rf(const char *path)
{
	char cmd[PATH_MAX + 16];
	snprintf(cmd, sizeof(cmd), "rm -rf '%s'", path);
	if (system(cmd) != 0)
		fprintf(stderr, "# could not remove %s\n", path);
}

static void test_paths(void **state)
{
	char path[PATH_MAX + 64], want[PATH_MAX * 2], cwd[PATH_MAX], *real;
	wb_error err;
	wb_rig *r;

	(void)state;
	const char *t = getenv("TMPDIR");
	snprintf(tmpdir, sizeof(tmpdir), "%s/test-rig.XXXXXX", t && *t ? t : "/tmp");
	assert_non_null(mkdtemp(tmpdir));
	snprintf(path, sizeof(path), "%s/sub", tmpdir);
	assert_int_equal(mkdir(path, 0700), 0);
	snprintf(path, sizeof(path), "%s/sub/rig.ini", tmpdir);
	const char *text = "[sensor]\ncalibration = cal/FT1.cal\n";
	write_file(path, text, strlen(text));

	/* absolute path to the file: relative to its folder */
	r = wb_rig_read_file(path, &err);
	assert_non_null(r);
	snprintf(want, sizeof(want), "%s/sub", tmpdir);
	real = realpath(want, NULL);
	assert_non_null(real);
	assert_string_equal(r->dir, real);
	snprintf(want, sizeof(want), "%s/cal/FT1.cal", real);
	assert_string_equal(r->sensor.calibration_path, want);
	assert_string_equal(r->sensor.calibration, "cal/FT1.cal");
	wb_rig_free(r);

	/* a relative path to the file, from elsewhere: still absolute, and a
	 * later chdir does not move it */
	assert_non_null(getcwd(cwd, sizeof(cwd)));
	assert_int_equal(chdir(tmpdir), 0);
	r = wb_rig_read_file("sub/rig.ini", &err);
	assert_non_null(r);
	assert_string_equal(r->path, "sub/rig.ini");
	assert_string_equal(r->sensor.calibration_path, want);
	wb_rig_free(r);
	assert_int_equal(chdir("sub"), 0);
	r = wb_rig_read_file("rig.ini", &err);
	assert_non_null(r);
	assert_string_equal(r->sensor.calibration_path, want);
	wb_rig_free(r);
	r = wb_rig_read_file(".//rig.ini", &err);
	assert_non_null(r);
	assert_string_equal(r->dir, real);
	wb_rig_free(r);
	assert_int_equal(chdir(cwd), 0);
	free(real);

	/* an absolute calibration path stays as it is */
	r = expect_ok("[sensor]\ncalibration = /etc/wingbench/FT2.cal\n");
	assert_string_equal(r->sensor.calibration_path, "/etc/wingbench/FT2.cal");
	wb_rig_free(r);

	/* parse: the name's folder, textually */
	static const struct {
		const char *name, *dir, *cal;
	} names[] = {
		{ "rig.ini", ".", "FT.cal" },
		{ "a/b/rig.ini", "a/b", "a/b/FT.cal" },
		{ "/etc/rig.ini", "/etc", "/etc/FT.cal" },
		{ "/rig.ini", "/", "/FT.cal" },
		{ "a//rig.ini", "a", "a/FT.cal" },
		{ NULL, ".", "FT.cal" },
	};
	for (size_t i = 0; i < sizeof(names) / sizeof(names[0]); i++) {
		const char *s = "[sensor]\ncalibration = FT.cal\n";
		r = wb_rig_parse(s, strlen(s), names[i].name, &err);
		assert_non_null(r);
		assert_string_equal(r->dir, names[i].dir);
		assert_string_equal(r->sensor.calibration_path, names[i].cal);
		wb_rig_free(r);
	}
}

static void test_files(void **state)
{
	char path[PATH_MAX + 64], buf[600];
	wb_error err;

	(void)state;
	assert_true(tmpdir[0] != '\0'); /* test_paths made it */

	/* missing, a folder, too large, unreadable */
	snprintf(path, sizeof(path), "%s/missing.ini", tmpdir);
	errno = 0;
	assert_null(wb_rig_read_file(path, &err));
	assert_int_equal(errno, ENOENT);
	assert_int_equal(err.code, ENOENT);
	assert_int_equal(err.line, 0);
	assert_string_equal(err.field, "");
	assert_string_equal(err.file, path);
	wb_error_format(&err, buf, sizeof(buf));
	char want[PATH_MAX + 128];
	snprintf(want, sizeof(want), "%s: No such file or directory", path);
	assert_string_equal(buf, want);

	assert_null(wb_rig_read_file(tmpdir, &err));
	assert_int_equal(err.code, EISDIR);

	snprintf(path, sizeof(path), "%s/big.ini", tmpdir);
	size_t big = (1u << 20) + 1;
	char *text = malloc(big);
	assert_non_null(text);
	memset(text, '\n', big);
	write_file(path, text, big);
	assert_null(wb_rig_read_file(path, &err));
	assert_int_equal(err.code, EFBIG);
	/* exactly the limit is fine: empty lines */
	write_file(path, text, big - 1);
	wb_rig *r = wb_rig_read_file(path, &err);
	assert_non_null(r);
	assert_int_equal(r->text_len, big - 1);
	wb_rig_free(r);
	free(text);

	assert_null(wb_rig_read_file(NULL, &err));
	assert_int_equal(err.code, EINVAL);

	/* a bad file names itself in the error */
	snprintf(path, sizeof(path), "%s/bad.ini", tmpdir);
	write_file(path, "[run]\n\n\ntare_s = -1\n", strlen("[run]\n\n\ntare_s = -1\n"));
	assert_null(wb_rig_read_file(path, NULL));
	assert_int_equal(errno, EBADMSG);
	assert_null(wb_rig_read_file(path, &err));
	wb_error_format(&err, buf, sizeof(buf));
	snprintf(want, sizeof(want), "%s:4: run.tare_s: expected a number above 0 s, got \"-1\"",
	         path);
	assert_string_equal(buf, want);

	/* the format without a key, and truncated */
	memset(&err, 0, sizeof(err));
	err.kind = WB_ERROR_INPUT;
	err.code = EBADMSG;
	snprintf(err.file, sizeof(err.file), "rig.ini");
	err.line = 3;
	snprintf(err.message, sizeof(err.message), "unknown section [x]");
	wb_error_format(&err, buf, sizeof(buf));
	assert_string_equal(buf, "rig.ini:3: unknown section [x]");
	assert_int_equal(wb_error_format(&err, buf, 8),
	                 (int)strlen("rig.ini:3: unknown section [x]"));
	assert_string_equal(buf, "rig.ini");

	/* long values are cut in messages */
	char line[300];
	snprintf(line, sizeof(line), "[run]\ntare_s = %0*d x\n", 100, 1);
	assert_null(parse(line, &err));
	assert_non_null(strstr(err.message, "...\""));
	assert_true(strlen(err.message) < 200);
	/* control bytes are escaped */
	assert_null(parse("[run]\ntare_s = 1\x1b[31m\n", &err));
	assert_non_null(strstr(err.message, "\"1\\x1b[31m\""));

	rm_rf(tmpdir);
}

/* ---- random round trip --------------------------------------------------- */

struct item {
	char line[220];
};

static void add(struct item *it, size_t *n, const char *fmt, ...)
	__attribute__((format(printf, 3, 4)));

static void add(struct item *it, size_t *n, const char *fmt, ...)
{
	va_list ap;
	va_start(ap, fmt);
	vsnprintf(it[*n].line, sizeof(it[*n].line), fmt, ap);
	va_end(ap);
	(*n)++;
}

/* One key line: random spacing, separator and comment. */
static void key_line(struct item *it, size_t *n, const char *name, const char *value)
{
	static const char *const pre[] = { "", "", " ", "\t", "  " };
	static const char *const sep[] = { " = ", "=", " =", "= ", "\t=\t", ": ", ":" };
	const char *comment = tu_int(0, 4) == 0 ? " ; a comment" : "";
	if (!*value && tu_int(0, 1))
		comment = "";
	add(it, n, "%s%s%s%s%s", pre[tu_int(0, 4)], name, sep[tu_int(0, 6)], value, comment);
}

static void shuffle(struct item *it, size_t n)
{
	for (size_t i = n; i > 1; i--) {
		size_t j = tu_int(0, (unsigned)(i - 1));
		struct item t = it[i - 1];
		it[i - 1] = it[j];
		it[j] = t;
	}
}

#define MAYBE (tu_int(0, 9) < 7)

static void test_round_trip(void **state)
{
	const unsigned rounds = 1500;

	(void)state;
	for (unsigned round = 0; round < rounds; round++) {
		wb_rig *want = wb_rig_new();
		assert_non_null(want);
		struct item sec[8][16];
		size_t ns[8] = { 0 };
		char v[128];

		/* [daq] */
		if (MAYBE) {
			want->daq.source = (enum wb_rig_source)tu_int(1, 3);
			key_line(sec[0], &ns[0], "source", wb_rig_source_name(want->daq.source));
		}
		if (MAYBE) {
			snprintf(v, sizeof(v), "/dev/comedi%u", tu_int(0, 15));
			free(want->daq.device);
			want->daq.device = strdup(v);
			key_line(sec[0], &ns[0], "device", v);
		}
		if (MAYBE) {
			want->daq.subdevice = tu_int(0, 255);
			snprintf(v, sizeof(v), "%u", want->daq.subdevice);
			key_line(sec[0], &ns[0], "subdevice", v);
		}
		if (MAYBE) {
			want->daq.rate_hz = tu_loguniform(100, 100000);
			snprintf(v, sizeof(v), "%.17g", want->daq.rate_hz);
			key_line(sec[0], &ns[0], "rate_hz", v);
		}
		if (MAYBE) {
			unsigned most = (unsigned)fmin(64, floor(1e6 / want->daq.rate_hz));
			want->daq.oversample = tu_int(1, most);
			snprintf(v, sizeof(v), "%u", want->daq.oversample);
			key_line(sec[0], &ns[0], "oversample", v);
		}
		if (MAYBE) {
			want->daq.range_v = tu_uniform(3, 100);
			snprintf(v, sizeof(v), "%.17g", want->daq.range_v);
			key_line(sec[0], &ns[0], "range_v", v);
		}
		if (MAYBE) {
			want->daq.aref = (enum wb_rig_aref)tu_int(0, 3);
			key_line(sec[0], &ns[0], "aref", wb_rig_aref_name(want->daq.aref));
		}

		/* [channels]: nine distinct of 0..255 */
		if (MAYBE) {
			unsigned ch[9], used = 0;
			while (used < 9) {
				unsigned c = tu_int(0, 255);
				bool dup = false;
				for (unsigned i = 0; i < used; i++)
					dup = dup || ch[i] == c;
				if (!dup)
					ch[used++] = c;
			}
			/* now and then gauges not wired, never all six */
			char g[6][12];
			for (unsigned i = 0; i < 6; i++) {
				if (i > 0 && tu_int(0, 7) == 0)
					ch[i] = WB_RIG_CHANNEL_NONE;
				if (ch[i] == WB_RIG_CHANNEL_NONE)
					snprintf(g[i], sizeof(g[i]), "none");
				else
					snprintf(g[i], sizeof(g[i]), "%u", ch[i]);
			}
			memcpy(want->channels.gauges, ch, sizeof(want->channels.gauges));
			want->channels.motor_voltage = ch[6];
			want->channels.shunt = ch[7];
			want->channels.trigger = ch[8];
			snprintf(v, sizeof(v), "%s,%s%s,%s, %s,%s ,%s", g[0],
			         tu_int(0, 1) ? " " : "", g[1], g[2], g[3], g[4], g[5]);
			key_line(sec[1], &ns[1], "gauges", v);
			snprintf(v, sizeof(v), "%u", ch[6]);
			key_line(sec[1], &ns[1], "motor_voltage", v);
			snprintf(v, sizeof(v), "%u", ch[7]);
			key_line(sec[1], &ns[1], "shunt", v);
			snprintf(v, sizeof(v), "%u", ch[8]);
			key_line(sec[1], &ns[1], "trigger", v);
		}

		/* [sensor] */
		if (MAYBE) {
			if (tu_int(0, 3)) {
				snprintf(v, sizeof(v), "%sFT%u.cal", tu_int(0, 1) ? "/abs/" : "",
				         tu_int(0, 99999));
				want->sensor.calibration = strdup(v);
				want->sensor.calibration_path = strdup(v);
			} else {
				v[0] = '\0';
			}
			key_line(sec[2], &ns[2], "calibration", v);
		}
		if (MAYBE) {
			want->sensor.calibration_index = tu_int(0, 63);
			snprintf(v, sizeof(v), "%u", want->sensor.calibration_index);
			key_line(sec[2], &ns[2], "calibration_index", v);
		}
		if (MAYBE) {
			want->sensor.lift_axis = (enum wb_rig_axis)tu_int(0, 5);
			key_line(sec[2], &ns[2], "lift_axis",
			         wb_rig_axis_name(want->sensor.lift_axis));
		}
		if (MAYBE) {
			want->sensor.lift_sign = tu_int(0, 1) ? 1 : -1;
			key_line(sec[2], &ns[2], "lift_sign",
			         want->sensor.lift_sign > 0 ? "1" : "-1");
		}
		struct {
			const char *name;
			double *field, lim;
		} tool[] = {
			{ "tool_dx_mm", &want->sensor.tool_dx_mm, 1000 },
			{ "tool_dy_mm", &want->sensor.tool_dy_mm, 1000 },
			{ "tool_dz_mm", &want->sensor.tool_dz_mm, 1000 },
			{ "tool_rx_deg", &want->sensor.tool_rx_deg, 360 },
			{ "tool_ry_deg", &want->sensor.tool_ry_deg, 360 },
			{ "tool_rz_deg", &want->sensor.tool_rz_deg, 360 },
		};
		for (int i = 0; i < 6; i++)
			if (MAYBE) {
				*tool[i].field = tu_uniform(-tool[i].lim, tool[i].lim);
				snprintf(v, sizeof(v), "%.17g", *tool[i].field);
				key_line(sec[2], &ns[2], tool[i].name, v);
			}

		/* [power] */
		if (MAYBE) {
			want->power.shunt_ohm = tu_loguniform(1e-3, 1e3);
			snprintf(v, sizeof(v), "%.17g", want->power.shunt_ohm);
			key_line(sec[3], &ns[3], "shunt_ohm", v);
		}
		if (MAYBE) {
			want->power.shunt_gain = tu_loguniform(1, 1e3);
			snprintf(v, sizeof(v), "%.17g", want->power.shunt_gain);
			key_line(sec[3], &ns[3], "shunt_gain", v);
		}

		/* [trigger], inside the range chosen above */
		double range = want->daq.range_v;
		if (MAYBE) {
			want->trigger.threshold_v = tu_uniform(-0.9 * range, 0.9 * range);
			snprintf(v, sizeof(v), "%.17g", want->trigger.threshold_v);
			key_line(sec[4], &ns[4], "threshold_v", v);
		}
		if (MAYBE) {
			want->trigger.hysteresis_v =
				tu_uniform(0, fmin(100, 0.9 * (want->trigger.threshold_v + range)));
			snprintf(v, sizeof(v), "%.17g", want->trigger.hysteresis_v);
			key_line(sec[4], &ns[4], "hysteresis_v", v);
		}

		/* [run] */
		if (MAYBE) {
			want->run.tare_s = tu_uniform(fmax(0.001, 2 / want->daq.rate_hz), 60);
			snprintf(v, sizeof(v), "%.17g", want->run.tare_s);
			key_line(sec[5], &ns[5], "tare_s", v);
		}
		if (MAYBE) {
			want->run.settle_s = tu_int(0, 5) ? tu_uniform(0, 600) : 0;
			snprintf(v, sizeof(v), "%.17g", want->run.settle_s);
			key_line(sec[5], &ns[5], "settle_s", v);
		}
		if (MAYBE) {
			want->run.measure_s = tu_uniform(0.01, 3600);
			snprintf(v, sizeof(v), "%.17g", want->run.measure_s);
			key_line(sec[5], &ns[5], "measure_s", v);
		}
		if (MAYBE) {
			want->run.repetitions = tu_int(1, 1000);
			snprintf(v, sizeof(v), "%u", want->run.repetitions);
			key_line(sec[5], &ns[5], "repetitions", v);
		}

		/* [filter] */
		if (MAYBE) {
			want->filter.order = tu_int(1, 16);
			snprintf(v, sizeof(v), "%u", want->filter.order);
			key_line(sec[6], &ns[6], "order", v);
		}
		if (MAYBE) {
			want->filter.atten_db = tu_uniform(1, 200);
			snprintf(v, sizeof(v), "%.17g", want->filter.atten_db);
			key_line(sec[6], &ns[6], "atten_db", v);
		}
		switch (tu_int(0, 2)) {
		case 0:
			break;
		case 1:
			want->filter.cutoff_mult = tu_uniform(0.5, 1000);
			snprintf(v, sizeof(v), "%.17g", want->filter.cutoff_mult);
			key_line(sec[6], &ns[6], "cutoff_mult", v);
			break;
		case 2:
			want->filter.cutoff_mult = 0;
			want->filter.cutoff_hz = tu_uniform(0.01, 0.49) * want->daq.rate_hz;
			snprintf(v, sizeof(v), "%.17g", want->filter.cutoff_hz);
			key_line(sec[6], &ns[6], "cutoff_hz", v);
			break;
		}

		/* [motor] */
		if (MAYBE) {
			want->motor.drive = (enum wb_rig_drive)tu_int(0, 1);
			key_line(sec[7], &ns[7], "drive", wb_rig_drive_name(want->motor.drive));
		}
		/* not the analog input's subdevice (default 1 for the drive) */
		if (MAYBE || want->daq.subdevice == want->motor.drive_subdevice) {
			do
				want->motor.drive_subdevice = tu_int(0, 255);
			while (want->motor.drive_subdevice == want->daq.subdevice);
			snprintf(v, sizeof(v), "%u", want->motor.drive_subdevice);
			key_line(sec[7], &ns[7], "drive_subdevice", v);
		}
		if (MAYBE) {
			want->motor.drive_channel = tu_int(0, 255);
			snprintf(v, sizeof(v), "%u", want->motor.drive_channel);
			key_line(sec[7], &ns[7], "drive_channel", v);
		}
		if (MAYBE) {
			want->motor.volts_per_hz = tu_uniform(0.001, 100);
			snprintf(v, sizeof(v), "%.17g", want->motor.volts_per_hz);
			key_line(sec[7], &ns[7], "volts_per_hz", v);
		}
		if (MAYBE) {
			want->motor.max_v = tu_uniform(0.1, 100);
			snprintf(v, sizeof(v), "%.17g", want->motor.max_v);
			key_line(sec[7], &ns[7], "max_v", v);
		}

		/* The file: sections in random order (empty ones sometimes left
		 * out), keys shuffled, comments and blank lines between. */
		static const char *const names[8] = { "daq",     "channels", "sensor", "power",
			                              "trigger", "run",      "filter", "motor" };
		unsigned order[8] = { 0, 1, 2, 3, 4, 5, 6, 7 };
		for (unsigned i = 8; i > 1; i--) {
			unsigned j = tu_int(0, i - 1), t = order[i - 1];
			order[i - 1] = order[j];
			order[j] = t;
		}
		const char *eol = tu_int(0, 3) ? "\n" : "\r\n";
		size_t cap = 16384, len = 0;
		char *text = malloc(cap);
		assert_non_null(text);
		if (tu_int(0, 9) == 0)
			len += (size_t)snprintf(text + len, cap - len, "\xef\xbb\xbf");
		len += (size_t)snprintf(text + len, cap - len, "; round %u%s", round, eol);
		for (unsigned si = 0; si < 8; si++) {
			unsigned s = order[si];
			if (ns[s] == 0 && tu_int(0, 1))
				continue;
			len += (size_t)snprintf(text + len, cap - len, "[%s]%s%s", names[s],
			                        tu_int(0, 3) ? "" : " ; section", eol);
			shuffle(sec[s], ns[s]);
			for (size_t k = 0; k < ns[s]; k++) {
				if (tu_int(0, 5) == 0)
					len += (size_t)snprintf(text + len, cap - len, "%s%s",
					                        tu_int(0, 1) ? "# note" : "", eol);
				len += (size_t)snprintf(text + len, cap - len, "%s%s",
				                        sec[s][k].line, eol);
			}
		}
		if (tu_int(0, 4) == 0 && len >= strlen(eol))
			len -= strlen(eol); /* no final line end */
		assert_true(len < cap);

		wb_error err;
		wb_rig *got = wb_rig_parse(text, len, "rig.ini", &err);
		if (!got) {
			char buf[600];
			wb_error_format(&err, buf, sizeof(buf));
			fail_msg("round %u: %s\n%.*s", round, buf, (int)len, text);
		}
		assert_int_equal(got->text_len, len);
		assert_memory_equal(got->text, text, len);
		/* every value, exactly */
		assert_int_equal(got->daq.source, want->daq.source);
		assert_string_equal(got->daq.device, want->daq.device);
		assert_int_equal(got->daq.subdevice, want->daq.subdevice);
		assert_memory_equal(&got->daq.rate_hz, &want->daq.rate_hz, sizeof(double));
		assert_int_equal(got->daq.oversample, want->daq.oversample);
		assert_memory_equal(&got->daq.range_v, &want->daq.range_v, sizeof(double));
		assert_int_equal(got->daq.aref, want->daq.aref);
		assert_memory_equal(&got->channels, &want->channels, sizeof(got->channels));
		if (want->sensor.calibration) {
			assert_string_equal(got->sensor.calibration, want->sensor.calibration);
			assert_string_equal(got->sensor.calibration_path,
			                    want->sensor.calibration_path);
		} else {
			assert_null(got->sensor.calibration);
			assert_null(got->sensor.calibration_path);
		}
		assert_int_equal(got->sensor.calibration_index, want->sensor.calibration_index);
		assert_int_equal(got->sensor.lift_axis, want->sensor.lift_axis);
		assert_int_equal(got->sensor.lift_sign, want->sensor.lift_sign);
		for (int i = 0; i < 6; i++) {
			const double *g = (const double *)((const char *)got +
			                                   ((const char *)tool[i].field -
			                                    (const char *)want));
			assert_memory_equal(g, tool[i].field, sizeof(double));
		}
		assert_memory_equal(&got->power, &want->power, sizeof(got->power));
		assert_memory_equal(&got->trigger, &want->trigger, sizeof(got->trigger));
		assert_memory_equal(&got->run.tare_s, &want->run.tare_s, sizeof(double));
		assert_memory_equal(&got->run.settle_s, &want->run.settle_s, sizeof(double));
		assert_memory_equal(&got->run.measure_s, &want->run.measure_s, sizeof(double));
		assert_int_equal(got->run.repetitions, want->run.repetitions);
		assert_int_equal(got->filter.order, want->filter.order);
		assert_memory_equal(&got->filter.atten_db, &want->filter.atten_db, sizeof(double));
		assert_memory_equal(&got->filter.cutoff_mult, &want->filter.cutoff_mult,
		                    sizeof(double));
		assert_memory_equal(&got->filter.cutoff_hz, &want->filter.cutoff_hz,
		                    sizeof(double));
		assert_int_equal(got->motor.drive, want->motor.drive);
		assert_int_equal(got->motor.drive_subdevice, want->motor.drive_subdevice);
		assert_int_equal(got->motor.drive_channel, want->motor.drive_channel);
		assert_memory_equal(&got->motor.volts_per_hz, &want->motor.volts_per_hz,
		                    sizeof(double));
		assert_memory_equal(&got->motor.max_v, &want->motor.max_v, sizeof(double));

		/* Mutated: never a crash, and an error names a line of the file. */
		for (int m = 0; m < 4; m++) {
			size_t at = len ? tu_int(0, (unsigned)len - 1) : 0;
			char saved = len ? text[at] : 0;
			if (len)
				text[at] = (char)tu_int(0, 255);
			wb_rig *x = wb_rig_parse(text, len, "rig.ini", &err);
			if (!x) {
				assert_int_equal(err.code, EBADMSG);
				assert_true(err.message[0] != '\0');
				assert_true(err.line <= len + 1);
			}
			wb_rig_free(x);
			if (len)
				text[at] = saved;
		}
		free(text);
		wb_rig_free(got);
		wb_rig_free(want);
	}
	fprintf(stderr, "# %u random rig files read back\n", rounds);
}

/* The text with keys set: replaced where the file sets them, inserted
 * under their section where it does not, a section appended where it has
 * none; the rest kept; the result reads back with the values. */
static void test_text_with(void **state)
{
	const char *text = "; a rig\n[daq]\nrate_hz = 2000\n[run]  ; times\ntare_s = 0.5\n"
			   "repetitions = 10\n[trigger]\nthreshold_v = 2.5\n";
	const char *names[] = { "run.tare_s", "run.settle_s", "filter.order", "run.measure_s" };
	const char *values[] = { "0.25", "0.75", "6", "2.5" };
	wb_error e;
	wb_rig *r = parse(text, &e), *back;
	char *out;

	(void)state;
	assert_non_null(r);
	out = wb_rig_text_with(r, names, values, 4);
	assert_non_null(out);
	back = parse(out, &e);
	if (!back)
		fail_msg("%s: %s", e.message, out);
	assert_true(back->run.tare_s == 0.25 && back->run.settle_s == 0.75 &&
	            back->run.measure_s == 2.5 && back->filter.order == 6);
	assert_true(back->daq.rate_hz == 2000 && back->run.repetitions == 10 &&
	            back->trigger.threshold_v == 2.5);
	assert_non_null(strstr(out, "; a rig\n"));
	assert_non_null(strstr(out, "[run]  ; times\nsettle_s = 0.75\nmeasure_s = 2.5\n"));
	assert_null(strstr(out, "0.5\n"));
	assert_non_null(strstr(out, "[filter]\norder = 6\n"));
	/* Nothing to set: the same text. */
	char *same = wb_rig_text_with(r, names, values, 0);
	assert_string_equal(same, text);
	free(same);
	free(out);
	wb_rig_free(back);
	wb_rig_free(r);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_golden),        cmocka_unit_test(test_defaults),
		cmocka_unit_test(test_ranges),        cmocka_unit_test(test_other_values),
		cmocka_unit_test(test_structure),     cmocka_unit_test(test_comments_and_syntax),
		cmocka_unit_test(test_channel_clash), cmocka_unit_test(test_cross_checks),
		cmocka_unit_test(test_paths),         cmocka_unit_test(test_files),
		cmocka_unit_test(test_round_trip),    cmocka_unit_test(test_text_with),
	};
	tu_seed();
	return cmocka_run_group_tests(tests, NULL, NULL);
}
