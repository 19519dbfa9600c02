/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * Test helper: writes a CSV repetition (DESIGN.md's exchange format) as a
 * trace file (lib/trace.h), channels sg0..sg5, v_motor, v_shunt, trigger
 * on DAQ channels 0..8, so that tests can give the command real traces.
 *
 *   csv2trace IN.csv OUT.wbt
 */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "repfile.h"
#include "trace.h"

int main(int argc, char **argv)
{
	struct wb_trace_channel chans[WB_REPFILE_CHANNELS];
	struct wb_trace_info info;
	struct wb_repfile rep;
	wb_error err;
	wb_trace_writer *w;
	double *frames;

	if (argc != 3) {
		fprintf(stderr, "usage: csv2trace IN.csv OUT.wbt\n");
		return 2;
	}
	/* Keep the file's own rate: the loader converts only when asked to. */
	wb_csv *csv = wb_csv_read_file(argv[1], &err);
	if (!csv) {
		fprintf(stderr, "csv2trace: %s: %s\n", argv[1], err.message);
		return 2;
	}
	const double *t = wb_csv_column(csv, 0);
	double rate = (wb_csv_rows(csv) - 1) / (t[wb_csv_rows(csv) - 1] - t[0]);
	if (wb_repfile_from_csv(csv, rate, 0, argv[1], &rep, &err) < 0) {
		fprintf(stderr, "csv2trace: %s: %s\n", argv[1], err.message);
		return 2;
	}
	memset(chans, 0, sizeof(chans));
	for (int c = 0; c < WB_REPFILE_CHANNELS; c++) {
		snprintf(chans[c].name, sizeof(chans[c].name), "%s", wb_repfile_header[c + 1]);
		snprintf(chans[c].unit, sizeof(chans[c].unit), "V");
		chans[c].daq_channel = (uint32_t)c;
	}
	memset(&info, 0, sizeof(info));
	info.n_channels = WB_REPFILE_CHANNELS;
	info.channels = chans;
	info.sample_rate_hz = rate;
	info.oversampling = 1;
	info.calibration_serial = "FT90017";
	info.params_json = "{}";
	info.rig_text = "";
	w = wb_trace_create(argv[2], &info, NULL);
	frames = malloc(rep.n * WB_REPFILE_CHANNELS * sizeof(double));
	if (!w || !frames) {
		fprintf(stderr, "csv2trace: %s: %s\n", argv[2], strerror(errno));
		return 1;
	}
	for (size_t i = 0; i < rep.n; i++)
		for (int c = 0; c < WB_REPFILE_CHANNELS; c++)
			frames[i * WB_REPFILE_CHANNELS + c] = rep.ch[c][i];
	if (wb_trace_append(w, frames, rep.n) < 0 || wb_trace_close(w, NULL) < 0) {
		fprintf(stderr, "csv2trace: %s: write failed\n", argv[2]);
		return 1;
	}
	wb_trace_writer_free(w);
	free(frames);
	wb_repfile_clear(&rep);
	return 0;
}
