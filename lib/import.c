/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "import.h"

#include <errno.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "crashpoint.h"
#include "json.h"
#include "pipeline.h"
#include "repfile.h"
#include "results-json.h"
#include "sha256.h"
#include "trace.h"

/* The repetition's channels, interleaved, as a closed trace file at path,
 * named as the trace header describes it. Kept at the file's own rate: a
 * raw trace is never converted. */
static int write_trace(const char *path, const struct wb_repfile *t,
                       const struct wb_trace_info *info, char ret_hex[WB_SHA256_HEX_SIZE],
                       wb_error *ret_err)
{
	uint8_t sha[WB_SHA256_DIGEST_SIZE];
	wb_trace_writer *w;
	double *frames;
	int r;

	frames = malloc(t->n * WB_REPFILE_CHANNELS * sizeof(double));
	if (!frames)
		return wb_error_errno(ret_err, ENOMEM, path);
	for (size_t i = 0; i < t->n; i++)
		for (int c = 0; c < WB_REPFILE_CHANNELS; c++)
			frames[i * WB_REPFILE_CHANNELS + c] = t->ch[c][i];
	w = wb_trace_create(path, info, NULL);
	if (!w) {
		r = wb_error_errno(ret_err, errno, path);
		free(frames);
		return r;
	}
	r = wb_trace_append(w, frames, t->n);
	if (r == 0)
		r = wb_trace_close(w, sha);
	wb_trace_writer_free(w);
	free(frames);
	if (r < 0)
		return wb_error_errno(ret_err, -r, path);
	wb_sha256_to_hex(sha, ret_hex);
	return 0;
}

/* The run's parameters as the trace header records them. */
static char *params_text(const struct wb_run_params *p, size_t n)
{
	json_t *o = wb_run_params_json(p);
	char *text;

	if (!o || json_object_set_new(o, "repetitions", json_integer((json_int_t)n)) < 0 ||
	    json_object_set_new(o, "imported", json_true()) < 0) {
		json_decref(o);
		return NULL;
	}
	text = wb_json_encode(o, 0, NULL);
	json_decref(o);
	return text;
}

/* Everything that is the same for each repetition of the run. */
struct import {
	wb_store *s;
	wb_pipeline *p;
	int64_t run_id;
	struct wb_trace_info info;
	struct wb_trace_channel chans[WB_REPFILE_CHANNELS];
	wb_store_staging *staging;
};

/* Repetition i from path: its raw trace written, then steps 1-5 from that
 * trace as stored (the very bytes replay will check), then its row. */
static int import_rep(struct import *im, size_t i, const char *path, wb_error *ret_err)
{
	struct wb_repfile t;
	struct wb_rep_result rr;
	char *rel = NULL, *abs = NULL, hex[WB_SHA256_HEX_SIZE];
	uint64_t frames = 0;
	int r;

	/* The raw repetition, at its own rate, for the trace file. */
	r = wb_repfile_load(path, 0, WB_REPFILE_OWN_RATE, &t, ret_err);
	if (r < 0)
		return r;
	im->info.sample_rate_hz = t.file_rate_hz;
	r = wb_store_staging_path(im->staging, im->run_id, (unsigned)i + 1, &rel, &abs, ret_err);
	if (r == 0)
		r = write_trace(abs, &t, &im->info, hex, ret_err);
	wb_repfile_clear(&t);
	wb_crash_point("import: a trace written");
	if (r == 0) {
		r = wb_repfile_load(abs, wb_pipeline_rate_hz(im->p), 0, &t, ret_err);
		/* What the staged copy cannot give (a rate too far from the
		 * rig's) is the file's the technician named. */
		if (r < 0 && ret_err && strcmp(ret_err->file, abs) == 0)
			wb_error_set_file(ret_err, path);
	}
	if (r == 0) {
		frames = wb_trace_frames(t.trace);
		r = wb_pipeline_add(im->p, &t, path, ret_err);
		wb_repfile_clear(&t);
	}
	if (r == 0)
		r = wb_pipeline_rep(im->p, i, &rr);
	if (r == 0) {
		struct wb_store_rep srep = {
			.rep = (unsigned)i + 1,
			.trace_path = rel,
			.samples = frames,
			.measured_freq_hz = rr.freq_hz > 0 ? rr.freq_hz : (double)NAN,
			.saturated_samples = rr.saturated_samples,
			.source_name = path,
		};
		memcpy(srep.sha256_hex, hex, sizeof(hex));
		memcpy(srep.bias_v, rr.bias_v, sizeof(srep.bias_v));
		r = wb_store_rep_add(im->s, im->run_id, &srep, ret_err);
	}
	free(rel);
	free(abs);
	return r;
}

/* The rows of the run and of what it refers to (wing, calibration, rig). */
static int add_run(struct import *im, const wb_rig *rig, const struct wb_run_params *p, size_t n,
                   wb_error *ret_err)
{
	const wb_atical_info *ci = wb_atical_get_info(wb_pipeline_calibration(im->p));
	struct wb_store_calibration scal = {
		.contents = wb_pipeline_calibration_text(im->p, NULL),
		.serial = ci->serial,
		.force_units = ci->force_units,
		.torque_units = ci->torque_units,
	};
	struct wb_store_run run = {
		.freq_hz = p->freq_hz,
		.amplitude_deg = p->amplitude_deg,
		.k = p->k,
		.reps_planned = (unsigned)n,
		.tare_s = rig->run.tare_s,
		.settle_s = rig->run.settle_s,
		.measure_s = rig->run.measure_s,
		.operator_name = p->operator_name,
		.state = WB_STORE_RUN_DONE,
	};
	int r;

	wb_pipeline_file_matrix(im->p, scal.matrix);
	r = wb_store_wing_get_or_add(im->s, p->wing, p->inner_mm, p->outer_mm, p->mass_g,
	                             &run.wing_id, ret_err);
	if (r == 0)
		r = wb_store_calibration_get_or_add(im->s, &scal, &run.calibration_id, ret_err);
	if (r == 0)
		r = wb_store_rig_get_or_add(im->s, rig->text, &run.rig_id, ret_err);
	if (r == 0)
		r = wb_store_run_add(im->s, &run, &im->run_id, ret_err);
	return r;
}

int wb_run_import(wb_store *s, const wb_rig *rig, const char *const *paths, size_t n,
                  const struct wb_run_params *p, int64_t *ret_run_id, wb_error *ret_err)
{
	struct import im = { .s = s };
	struct wb_filter_settings fs;
	struct wb_result res;
	const char *serial;
	char *params = NULL;
	bool in_tx = false;
	int64_t aid;
	int r;

	if (n == 0)
		return wb_error_set(ret_err, EINVAL, NULL, 0, NULL, "no repetition given");
	r = wb_run_params_check(p, ret_err);
	if (r < 0)
		return r;
	im.p = wb_pipeline_new_from_rig(rig, p->freq_hz, ret_err);
	if (!im.p)
		return -errno;
	params = params_text(p, n);
	if (!params) {
		r = wb_error_errno(ret_err, ENOMEM, NULL);
		goto out;
	}
	serial = wb_atical_get_info(wb_pipeline_calibration(im.p))->serial;
	wb_repfile_trace_info(rig, 0, 1, serial, wb_pipeline_calibration_sha256(im.p), params,
	                      im.chans, &im.info);

	r = wb_store_begin(s, ret_err);
	if (r < 0)
		goto out;
	in_tx = true;
	/* The traces where a crash cannot block a later import; made inside
	 * the write transaction, so that another's recovery (which takes the
	 * write lock) never meets the folder before its lock is held. */
	im.staging = wb_store_staging_new(s, "import", ret_err);
	if (!im.staging) {
		r = -errno;
		goto out;
	}
	r = add_run(&im, rig, p, n, ret_err);
	for (size_t i = 0; r == 0 && i < n; i++)
		r = import_rep(&im, i, paths[i], ret_err);
	if (r < 0)
		goto out;

	wb_pipeline_default_filter(im.p, &fs);
	r = wb_pipeline_run(im.p, &fs, &res, ret_err);
	if (r == 0)
		r = wb_pipeline_save(im.p, s, im.run_id, &fs, &res, &aid, ret_err);
	if (r == 0)
		r = wb_store_staging_commit(im.staging, im.run_id, ret_err);
	if (r == 0)
		r = wb_store_commit(s, ret_err);
	if (r < 0)
		goto out;
	in_tx = false;
	wb_store_staging_done(im.staging);
	wb_crash_point("import: committed");
	*ret_run_id = im.run_id;
out:
	if (in_tx)
		wb_store_rollback(s, NULL);
	/* Not committed: the staging folder goes, wherever it is. */
	wb_store_staging_free(im.staging);
	free(params);
	wb_pipeline_free(im.p);
	return r;
}
