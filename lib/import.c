/* SPDX-License-Identifier: GPL-3.0-or-later */
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "atical.h"
#include "readfile.h"
#include "repfile.h"
#include "rig.h"
#include "runstore.h"
#include "sha256.h"
#include "trace.h"

#include "config.h"

#define CAL_MAX ((size_t)4 << 20)

static int say(char *why, size_t size, int r, const char *fmt, ...)
	__attribute__((format(printf, 4, 5)));

static int say(char *why, size_t size, int r, const char *fmt, ...)
{
	va_list ap;
	if (why && size) {
		va_start(ap, fmt);
		vsnprintf(why, size, fmt, ap);
		va_end(ap);
	}
	return r;
}

/* The repetition's channels, interleaved, as a closed trace file at path.
 * Kept at the file's own rate: a raw trace is never converted. */
static int write_trace(const char *path, const struct wb_repfile *t, const struct wb_rig *rig,
                       const char *serial, const uint8_t cal_sha[32], const char *params,
                       char ret_hex[WB_SHA256_HEX_SIZE])
{
	struct wb_trace_channel chans[WB_REPFILE_CHANNELS];
	struct wb_trace_info info;
	unsigned daq[WB_REPFILE_CHANNELS];
	uint8_t sha[WB_SHA256_DIGEST_SIZE];
	wb_trace_writer *w;
	double *frames;
	int r;

	memcpy(daq, rig->channels.gauges, sizeof(rig->channels.gauges));
	daq[6] = rig->channels.motor_voltage;
	daq[7] = rig->channels.shunt;
	daq[8] = rig->channels.trigger;
	memset(chans, 0, sizeof(chans));
	for (int c = 0; c < WB_REPFILE_CHANNELS; c++) {
		snprintf(chans[c].name, sizeof(chans[c].name), "%s", wb_repfile_header[c + 1]);
		snprintf(chans[c].unit, sizeof(chans[c].unit), "V");
		chans[c].daq_channel = daq[c];
	}
	memset(&info, 0, sizeof(info));
	info.n_channels = WB_REPFILE_CHANNELS;
	info.channels = chans;
	info.sample_rate_hz = t->file_rate_hz;
	info.oversampling = 1;
	memcpy(info.calibration_sha256, cal_sha, sizeof(info.calibration_sha256));
	info.calibration_serial = serial;
	info.params_json = params;
	info.rig_text = rig->text;

	frames = malloc(t->n * WB_REPFILE_CHANNELS * sizeof(double));
	if (!frames)
		return -ENOMEM;
	for (size_t i = 0; i < t->n; i++)
		for (int c = 0; c < WB_REPFILE_CHANNELS; c++)
			frames[i * WB_REPFILE_CHANNELS + c] = t->ch[c][i];
	w = wb_trace_create(path, &info, NULL);
	if (!w) {
		r = -errno;
		free(frames);
		return r;
	}
	r = wb_trace_append(w, frames, t->n);
	if (r == 0)
		r = wb_trace_close(w, sha);
	wb_trace_writer_free(w);
	free(frames);
	if (r == 0)
		wb_sha256_to_hex(sha, ret_hex);
	return r;
}

/* Records an analysis of run_id, marked default when filter is the rig's. */
static int save_analysis(wb_store *s, const struct wb_rig *rig, int64_t run_id,
                         const struct wb_filter_settings *filter, const struct wb_result *res,
                         int64_t *ret_analysis_id)
{
	struct wb_filter_settings def;
	bool by_hz = filter->cutoff_hz > 0;

	wb_filter_settings_from_rig(rig, &def);
	struct wb_store_analysis sa = {
		.is_default = filter->order == def.order && filter->atten_db == def.atten_db &&
		              (by_hz ? def.cutoff_hz == filter->cutoff_hz
		                     : !(def.cutoff_hz > 0) && def.cutoff_mult == filter->cutoff_mult),
		.filter_kind = "cheby2-zero-phase-cyclic",
		.filter_order = filter->order,
		.atten_db = filter->atten_db,
		.cutoff_mult = by_hz ? 0 : filter->cutoff_mult,
		.cutoff_hz = by_hz ? filter->cutoff_hz : 0,
		.stopband_hz = res->stopband_hz,
		.padding = "cyclic",
	};
	struct wb_store_result sr = {
		res->mean_lift_n, res->peak_lift_n, res->min_lift_n, res->rep_sd_n, res->ci95_n,
		res->mean_power_w, res->energy_per_cycle_j, res->lift_per_watt,
		res->power_loading_g_per_w, (unsigned)res->cycles, (unsigned)res->samples_per_cycle,
		res->peak_lift_ci95_n, res->lift_per_watt_ci95, res->power_loading_ci95_g_per_w,
	};
	return wb_store_analysis_add(s, run_id, &sa, &sr, res->rep_mean_lift_n, res->reps,
	                             ret_analysis_id);
}

int wb_run_import(wb_store *s, const struct wb_rig *rig, const char *const *paths, size_t n,
                  const struct wb_import *imp, int64_t *ret_run_id, char *why, size_t why_size)
{
	struct wb_store_calibration scal;
	struct wb_analysis_setup setup;
	struct wb_filter_settings fs;
	struct wb_result res;
	struct wb_atical_error cerr;
	wb_atical *cal = NULL;
	wb_analysis *a = NULL;
	char *cal_text = NULL, **written = NULL, params[512];
	size_t cal_len = 0, nwritten = 0;
	uint8_t cal_sha[WB_SHA256_DIGEST_SIZE];
	int64_t wing_id, cal_id, rig_id, run_id = 0;
	bool in_tx = false;
	int r;

	if (n == 0)
		return say(why, why_size, -EINVAL, "no repetition given");
	if (!rig->sensor.calibration_path)
		return say(why, why_size, -EINVAL, "%s: sensor.calibration: the rig file names no "
		                                   "calibration file", rig->path);
	/* Read once: the text recorded is the text the matrix comes from. */
	r = wb_read_file(rig->sensor.calibration_path, CAL_MAX, &cal_text, &cal_len);
	if (r < 0) {
		say(why, why_size, r, "%s: %s", rig->sensor.calibration_path, strerror(-r));
		goto out;
	}
	/* The store keeps text: a NUL inside would cut it short. */
	if (memchr(cal_text, 0, cal_len)) {
		r = say(why, why_size, -EINVAL, "%s: a NUL byte in a calibration file",
		        rig->sensor.calibration_path);
		goto out;
	}
	{
		char *t = realloc(cal_text, cal_len + 1);
		if (!t) {
			r = -ENOMEM;
			goto out;
		}
		cal_text = t;
		cal_text[cal_len] = 0;
	}
	cal = wb_atical_parse(cal_text, cal_len, rig->sensor.calibration_index, &cerr);
	if (!cal) {
		char msg[512];
		wb_atical_error_format(&cerr, rig->sensor.calibration_path, msg, sizeof(msg));
		r = say(why, why_size, -(cerr.error ? cerr.error : EIO), "%s", msg);
		goto out;
	}
	/* The store keeps the file's own matrix, without the rig's tool
	 * transform (the rig has its own record); the analysis uses both. */
	memset(&scal, 0, sizeof(scal));
	wb_atical_matrix(cal, scal.matrix);
	r = wb_analysis_set_rig_tool(rig, cal);
	if (r < 0) {
		say(why, why_size, r, "%s: the rig's tool transform: %s", rig->path, strerror(-r));
		goto out;
	}
	wb_sha256_digest(cal_text, cal_len, cal_sha);

	wb_analysis_setup_from_rig(rig, cal, imp->freq_hz, &setup);
	a = wb_analysis_new(&setup);
	if (!a) {
		r = say(why, why_size, -EINVAL, "--freq %g: %s", imp->freq_hz,
		        wb_analysis_setup_invalid(&setup));
		goto out;
	}
	written = calloc(n, sizeof(*written));
	if (!written) {
		r = -ENOMEM;
		goto out;
	}

	r = wb_store_begin(s);
	if (r < 0) {
		say(why, why_size, r, "%s: %s", wb_store_path(s), wb_store_error(s));
		goto out;
	}
	in_tx = true;
	scal.contents = cal_text;
	scal.serial = wb_atical_get_info(cal)->serial;
	scal.force_units = wb_atical_get_info(cal)->force_units;
	scal.torque_units = wb_atical_get_info(cal)->torque_units;
	r = wb_store_wing_get_or_add(s, imp->layout, imp->inner_mm, imp->outer_mm, imp->mass_g,
	                             &wing_id);
	if (r == 0)
		r = wb_store_calibration_get_or_add(s, &scal, &cal_id);
	if (r == 0)
		r = wb_store_rig_get_or_add(s, rig->text, &rig_id);
	if (r == 0) {
		struct wb_store_run run = {
			.wing_id = wing_id,
			.calibration_id = cal_id,
			.rig_id = rig_id,
			.freq_hz = imp->freq_hz,
			.amplitude_deg = imp->amplitude_deg,
			.k = imp->k,
			.reps_planned = (unsigned)n,
			.tare_s = rig->run.tare_s,
			.settle_s = rig->run.settle_s,
			.measure_s = rig->run.measure_s,
			.operator_name = imp->operator_name,
			.state = WB_STORE_RUN_DONE,
		};
		r = wb_store_run_add(s, &run, &run_id);
	}
	if (r < 0) {
		say(why, why_size, r, "%s", wb_store_error(s));
		goto out;
	}
	snprintf(params, sizeof(params),
	         "{\"wing\":\"%s\",\"veins_mm\":[%.17g,%.17g],\"freq_hz\":%.17g,"
	         "\"amplitude_deg\":%.17g,\"k\":%.17g,\"repetitions\":%zu,\"imported\":true}",
	         imp->layout, imp->inner_mm, imp->outer_mm, imp->freq_hz, imp->amplitude_deg,
	         imp->k, n);

	for (size_t i = 0; i < n; i++) {
		struct wb_repfile t;
		wb_csv_error err;
		char *rel = NULL, *abs = NULL, hex[WB_SHA256_HEX_SIZE];

		/* The raw repetition, at its own rate, for the trace file. */
		r = wb_repfile_load(paths[i], 0, WB_REPFILE_OWN_RATE, &t, &err);
		if (r < 0) {
			char msg[512];
			wb_csv_error_format(&err, paths[i], msg, sizeof(msg));
			say(why, why_size, r, "%s", msg);
			goto out;
		}
		r = wb_store_rep_trace_path(s, run_id, (unsigned)i + 1, &rel, &abs);
		if (r == 0) {
			r = write_trace(abs, &t, rig, scal.serial, cal_sha, params, hex);
			if (r == 0)
				written[nwritten++] = strdup(abs);
			else
				say(why, why_size, r, "%s: %s", abs, strerror(-r));
		} else
			say(why, why_size, r, "%s", wb_store_error(s));
		wb_repfile_clear(&t);

		/* Steps 1-5 from the trace as stored, at the rig's rate. */
		if (r == 0) {
			r = wb_repfile_load(abs, setup.rate_hz, 0, &t, &err);
			if (r < 0)
				say(why, why_size, r, "%s: %s", abs, err.message);
		}
		if (r == 0) {
			struct wb_rep rep;
			wb_atical_saturation sat = { 0 };
			rep = wb_repfile_rep(&t);
			r = wb_analysis_add(a, &rep);
			if (r == -EINVAL)
				say(why, why_size, r, "%s: %s", paths[i], wb_analysis_error(a));
			if (r == 0)
				r = wb_atical_saturation_count(cal, rep.gauge, rep.n,
				                               wb_analysis_rep(a, i)->bias_v,
				                               -rig->daq.range_v, rig->daq.range_v, &sat);
			if (r == 0) {
				const struct wb_rep_result *rr = wb_analysis_rep(a, i);
				struct wb_store_rep srep = {
					.rep = (unsigned)i + 1,
					.trace_path = rel,
					.measured_freq_hz = rr->freq_hz > 0 ? rr->freq_hz : (double)NAN,
					.saturated_samples = sat.samples,
					.source_name = paths[i],
				};
				memcpy(srep.sha256_hex, hex, sizeof(hex));
				memcpy(srep.bias_v, rr->bias_v, sizeof(srep.bias_v));
				srep.samples = wb_trace_frames(t.trace);
				r = wb_store_rep_add(s, run_id, &srep);
				if (r < 0)
					say(why, why_size, r, "%s", wb_store_error(s));
			}
			wb_repfile_clear(&t);
		}
		free(rel);
		free(abs);
		if (r < 0)
			goto out;
	}

	wb_filter_settings_from_rig(rig, &fs);
	r = wb_analysis_run(a, &fs, &res);
	if (r < 0) {
		say(why, why_size, r, "%s", r == -EINVAL ? wb_analysis_error(a) : strerror(-r));
		goto out;
	}
	{
		int64_t aid;
		r = save_analysis(s, rig, run_id, &fs, &res, &aid);
		if (r < 0) {
			say(why, why_size, r, "%s", wb_store_error(s));
			goto out;
		}
	}
	r = wb_store_commit(s);
	if (r < 0) {
		say(why, why_size, r, "%s", wb_store_error(s));
		goto out;
	}
	in_tx = false;
	*ret_run_id = run_id;
out:
	if (in_tx) {
		wb_store_rollback(s);
		/* Nothing left behind: the run's trace files go with its rows. */
		for (size_t i = 0; i < nwritten; i++)
			unlink(written[i]);
		/* and the run's folder, which only they were in */
		if (nwritten > 0) {
			char *slash = strrchr(written[0], '/');
			if (slash) {
				*slash = 0;
				(void)rmdir(written[0]);
			}
		}
	}
	for (size_t i = 0; i < nwritten; i++)
		free(written[i]);
	free(written);
	free(cal_text);
	wb_analysis_free(a);
	wb_atical_free(cal);
	return r;
}

struct wb_stored_run {
	struct wb_store_run info;
	wb_rig *rig;
	wb_atical *cal;
	wb_analysis *a;
};

wb_stored_run *wb_stored_run_free(wb_stored_run *r)
{
	if (r) {
		wb_analysis_free(r->a);
		wb_atical_free(r->cal);
		wb_rig_free(r->rig);
		wb_store_run_clear(&r->info);
		free(r);
	}
	return NULL;
}

struct load_ctx {
	wb_stored_run *r;
	const struct wb_store_rep *reps;
	const char *const *paths;
	char *why;
	size_t why_size;
	int said;
};

/* One stored repetition: the trace it recorded (the SHA-256 its reader
 * worked out over every byte), then steps 1-5. */
static int add_stored(size_t i, struct wb_repfile *t, void *user)
{
	struct load_ctx *c = user;
	struct wb_trace_status st;
	char hex[WB_SHA256_HEX_SIZE];
	struct wb_rep rep;
	int e;

	if (!t->trace) {
		wb_repfile_clear(t);
		c->said = 1;
		return say(c->why, c->why_size, -EBADMSG, "%s: not a trace file", c->paths[i]);
	}
	wb_trace_get_status(t->trace, &st);
	wb_sha256_to_hex(st.sha256, hex);
	if (strcmp(hex, c->reps[i].sha256_hex) != 0) {
		wb_repfile_clear(t);
		c->said = 1;
		return say(c->why, c->why_size, -EBADMSG,
		           "%s: SHA-256 %s, recorded %s: the trace was changed after it was "
		           "recorded; refusing it", c->paths[i], hex, c->reps[i].sha256_hex);
	}
	rep = wb_repfile_rep(t);
	e = wb_analysis_add(c->r->a, &rep);
	wb_repfile_clear(t);
	if (e < 0) {
		c->said = 1;
		say(c->why, c->why_size, e, "%s: %s", c->paths[i],
		    e == -EINVAL ? wb_analysis_error(c->r->a) : strerror(-e));
	}
	return e;
}

wb_stored_run *wb_stored_run_load(wb_store *s, int64_t run_id, char *why, size_t why_size)
{
	struct wb_store_calibration scal;
	struct wb_store_rep *reps = NULL;
	struct wb_analysis_setup setup;
	char *rig_text = NULL, rig_sha[WB_SHA256_HEX_SIZE], name[64];
	size_t nreps = 0;
	wb_stored_run *r;
	int e;

	memset(&scal, 0, sizeof(scal));
	r = calloc(1, sizeof(*r));
	if (!r)
		return NULL;
	e = wb_store_run_get(s, run_id, &r->info);
	if (e < 0) {
		say(why, why_size, e, e == -ENOENT ? "run %lld: no such run" : "run %lld: %s",
		    (long long)run_id, wb_store_error(s));
		goto fail;
	}
	e = wb_store_rig_get(s, r->info.rig_id, &rig_text, rig_sha);
	if (e == 0)
		e = wb_store_calibration_get(s, r->info.calibration_id, &scal);
	if (e < 0) {
		say(why, why_size, e, "run %lld: %s", (long long)run_id, wb_store_error(s));
		goto fail;
	}
	snprintf(name, sizeof(name), "run %lld: rig file", (long long)run_id);
	{
		wb_rig_error rerr;
		r->rig = wb_rig_parse(rig_text, strlen(rig_text), name, &rerr);
		if (!r->rig) {
			char msg[512];
			wb_rig_error_format(&rerr, msg, sizeof(msg));
			e = say(why, why_size, -EBADMSG, "%s", msg);
			goto fail;
		}
	}
	{
		wb_atical_error cerr;
		r->cal = wb_atical_parse(scal.contents, strlen(scal.contents),
		                         r->rig->sensor.calibration_index, &cerr);
		if (!r->cal || wb_analysis_set_rig_tool(r->rig, r->cal) < 0) {
			e = say(why, why_size, -EBADMSG, "run %lld: calibration as recorded: %s",
			        (long long)run_id, cerr.message);
			goto fail;
		}
	}
	wb_analysis_setup_from_rig(r->rig, r->cal, r->info.freq_hz, &setup);
	r->a = wb_analysis_new(&setup);
	if (!r->a) {
		e = say(why, why_size, -EINVAL, "run %lld: %s", (long long)run_id,
		        wb_analysis_setup_invalid(&setup));
		goto fail;
	}
	e = wb_store_reps_get(s, run_id, &reps, &nreps);
	if (e < 0) {
		say(why, why_size, e, "run %lld: %s", (long long)run_id, wb_store_error(s));
		goto fail;
	}
	if (nreps == 0) {
		e = say(why, why_size, -ENODATA, "run %lld: no repetition recorded", (long long)run_id);
		goto fail;
	}
	{
		struct load_ctx ctx = { r, reps, NULL, why, why_size, 0 };
		char **paths = calloc(nreps, sizeof(*paths));
		wb_csv_error err;
		size_t failed = 0;
		e = paths ? 0 : -ENOMEM;
		for (size_t i = 0; e == 0 && i < nreps; i++)
			if (asprintf(&paths[i], "%s/%s", wb_store_trace_dir(s), reps[i].trace_path) < 0) {
				paths[i] = NULL;
				e = -ENOMEM;
			}
		ctx.paths = (const char *const *)paths;
		/* Read, checked and parsed two at a time, analysed in order. */
		if (e == 0)
			e = wb_repfile_load_all(ctx.paths, nreps, setup.rate_hz,
			                        WB_REPFILE_ALLOW_TRUNCATED, 2, add_stored, &ctx, &failed,
			                        &err);
		if (e < 0 && !ctx.said)
			say(why, why_size, e, "%s: %s", paths && paths[failed] ? paths[failed] : "run",
			    e == -ENOMEM ? strerror(ENOMEM) : err.message);
		for (size_t i = 0; paths && i < nreps; i++)
			free(paths[i]);
		free(paths);
		if (e < 0)
			goto fail;
	}
	wb_store_reps_free(reps, nreps);
	wb_store_calibration_clear(&scal);
	free(rig_text);
	return r;

fail:
	wb_store_reps_free(reps, nreps);
	wb_store_calibration_clear(&scal);
	free(rig_text);
	wb_stored_run_free(r);
	errno = e < 0 ? -e : EIO;
	return NULL;
}

const struct wb_store_run *wb_stored_run_info(const wb_stored_run *r)
{
	return &r->info;
}

const struct wb_rig *wb_stored_run_rig(const wb_stored_run *r)
{
	return r->rig;
}

wb_analysis *wb_stored_run_analysis(wb_stored_run *r)
{
	return r->a;
}

void wb_stored_run_default_filter(const wb_stored_run *r, struct wb_filter_settings *ret)
{
	wb_filter_settings_from_rig(r->rig, ret);
}

int wb_stored_run_save(wb_store *s, wb_stored_run *r, const struct wb_filter_settings *filter,
                       const struct wb_result *res, int64_t *ret_analysis_id)
{
	return save_analysis(s, r->rig, r->info.id, filter, res, ret_analysis_id);
}
