/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * libFuzzer target over the repetition loader and the analysis behind it
 * (lib/repfile.c, lib/pipeline.c): any bytes, read as the loader reads a
 * file (a trace when they start with its magic, else a CSV), at a rig rate
 * the first byte picks, must give a repetition or an error with a message;
 * a repetition goes through steps 1-5 and, when they take it, steps 6-8,
 * which give finite results or an error: never a crash, a leak, a
 * non-finite number printed, or memory or time out of proportion to the
 * input (the loader bounds the rate ratio, the analysis its filter).
 *
 * Built without -fsanitize=fuzzer it is linked with replay.c, whose main()
 * replays the files or folders named on its command line: the seed corpus
 * as a regression test.
 */
#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cal-template.h"
#include "csv.h"
#include "fuzz-check.h"
#include "pipeline.h"
#include "repfile.h"
#include "rig.h"
#include "trace.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static const int codes[] = {
	EBADMSG, EINVAL, ENOMEM, ERANGE, EDOM, EFBIG, ENODATA, EPROTONOSUPPORT
};
#define NCODES (sizeof(codes) / sizeof(codes[0]))

static void check_result(const struct wb_result *r)
{
	const double must[] = { r->mean_lift_n, r->peak_lift_n, r->min_lift_n, r->mean_power_w };

	for (size_t i = 0; i < sizeof(must) / sizeof(must[0]); i++)
		if (!isfinite(must[i]))
			abort();
	for (size_t i = 0; i < r->cycles * r->samples_per_cycle; i++)
		if (!isfinite(r->lift_n[i]))
			abort();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	/* The rig's rate: 2 kHz, or another the first byte asks for. */
	static const double rates[] = { 2000, 1000, 500, 4410, 10000, 125, 100000, 2000 };
	struct wb_repfile t;
	wb_rig *rig;
	wb_pipeline *p;
	wb_error e;
	int r;

	if (size < 1)
		return 0;
	rig = wb_rig_new();
	if (!rig)
		return 0;
	rig->daq.rate_hz = rates[data[0] & 7];
	/* Short repetitions reach every step: a small input is a whole one. */
	rig->run.tare_s = 0.05;
	rig->run.settle_s = 0.05;
	p = wb_pipeline_new(rig, wb_test_cal_template, sizeof(wb_test_cal_template) - 1, "fuzz.cal",
	                    20, NULL);
	if (!p)
		abort();
	data++;
	size--;

	memset(&e, 0, sizeof(e));
	errno = 0;
	if (size >= 8 && memcmp(data, "WBTRACE", 8) == 0) {
		wb_trace *tr = wb_trace_parse(data, size, 0, "fuzz.wbt", &e);
		if (!tr) {
			fuzz_check_error(&e, errno, "fuzz.wbt", codes, NCODES);
			goto out;
		}
		r = wb_repfile_from_trace(tr, rig->daq.rate_hz, WB_REPFILE_ALLOW_TRUNCATED,
		                          "fuzz.wbt", &t, &e);
		if (r < 0) {
			fuzz_check_error(&e, -r, "fuzz.wbt", codes, NCODES);
			wb_trace_free(tr);
			goto out;
		}
	} else {
		wb_csv *csv = wb_csv_parse(data, size, "fuzz.csv", &e);
		if (!csv) {
			fuzz_check_error(&e, errno, "fuzz.csv", codes, NCODES);
			goto out;
		}
		r = wb_repfile_from_csv(csv, rig->daq.rate_hz, 0, "fuzz.csv", &t, &e);
		if (r < 0) {
			fuzz_check_error(&e, -r, "fuzz.csv", codes, NCODES);
			wb_csv_free(csv);
			goto out;
		}
	}
	/* What was loaded is whole: every channel, n samples at the rig's rate. */
	for (int c = 0; c < WB_REPFILE_CHANNELS; c++) {
		volatile double sink = 0;
		for (size_t i = 0; i < t.n; i++)
			sink += t.ch[c][i];
		(void)sink;
	}
	r = wb_pipeline_add(p, &t, t.trace ? "fuzz.wbt" : "fuzz.csv", &e);
	if (r < 0) {
		fuzz_check_error(&e, -r, t.trace ? "fuzz.wbt" : "fuzz.csv", codes, NCODES);
	} else {
		struct wb_result res;
		memset(&e, 0, sizeof(e));
		r = wb_pipeline_run(p, NULL, &res, &e);
		if (r == 0)
			check_result(&res);
		else if (e.kind == WB_ERROR_NONE || !e.message[0])
			abort();
	}
	wb_repfile_clear(&t);
out:
	wb_pipeline_free(p);
	wb_rig_free(rig);
	return 0;
}
