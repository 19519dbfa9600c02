/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "pipeline.h"

#include <errno.h>
#include <math.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

#include "params.h"
#include "readfile.h"

/* Files read and parsed ahead of the analysis, which takes them in order. */
#define LOAD_THREADS 2

/* What the pipeline knows of a repetition beyond steps 1-5. */
struct rep_extra {
	double file_rate_hz;
	size_t saturated;
	/* Of the samples as recorded: the same repetition given twice. */
	uint8_t sha256[WB_SHA256_DIGEST_SIZE];
	char *name;
};

struct wb_pipeline {
	const wb_rig *rig;
	wb_atical *cal;
	char *cal_text;
	size_t cal_len;
	uint8_t cal_sha256[WB_SHA256_DIGEST_SIZE];
	double file_matrix[6][6];
	wb_analysis *a;
	struct rep_extra *extra;
	size_t nreps, cap;
	/* The last run's repetitions, with their saturated samples. */
	struct wb_rep_result *rep_out;
};

/* The analysis's setup for a run at freq_hz on this rig with cal's
 * working matrix (DESIGN.md: every analysis reads them the same way). */
static void setup_from_rig(const wb_rig *rig, const wb_atical *cal, double freq_hz,
                           struct wb_analysis_setup *ret)
{
	memset(ret, 0, sizeof(*ret));
	ret->rate_hz = rig->daq.rate_hz;
	ret->freq_hz = freq_hz;
	ret->tare_s = rig->run.tare_s;
	ret->settle_s = rig->run.settle_s;
	wb_atical_matrix(cal, ret->cal);
	ret->lift_axis = (unsigned)rig->sensor.lift_axis;
	ret->lift_sign = rig->sensor.lift_sign;
	ret->shunt_ohm = rig->power.shunt_ohm;
	ret->shunt_gain = rig->power.shunt_gain;
	ret->threshold_v = rig->trigger.threshold_v;
	ret->hysteresis_v = rig->trigger.hysteresis_v;
	ret->min_pulse_s = rig->trigger.min_pulse_s;
	ret->freq_tolerance_pct = rig->run.freq_tolerance_pct;
}

wb_pipeline *wb_pipeline_new(const wb_rig *rig, const char *cal_text, size_t cal_len,
                             const char *cal_name, double freq_hz, wb_error *ret_err)
{
	struct wb_analysis_setup setup;
	wb_atical_transform tool = {
		{ rig->sensor.tool_dx_mm, rig->sensor.tool_dy_mm, rig->sensor.tool_dz_mm },
		{ rig->sensor.tool_rx_deg, rig->sensor.tool_ry_deg, rig->sensor.tool_rz_deg },
	};
	wb_pipeline *p;
	int r;

	p = calloc(1, sizeof(*p));
	if (!p) {
		wb_error_errno(ret_err, ENOMEM, NULL);
		return NULL;
	}
	p->rig = rig;
	/* The store keeps text: a NUL inside would cut it short. */
	if (memchr(cal_text, 0, cal_len)) {
		wb_error_set(ret_err, EBADMSG, cal_name, 0, NULL,
		             "a NUL byte in a calibration file");
		goto fail;
	}
	p->cal_text = malloc(cal_len + 1);
	if (!p->cal_text) {
		wb_error_errno(ret_err, ENOMEM, cal_name);
		goto fail;
	}
	memcpy(p->cal_text, cal_text, cal_len);
	p->cal_text[cal_len] = 0;
	p->cal_len = cal_len;
	wb_sha256_digest(cal_text, cal_len, p->cal_sha256);
	p->cal = wb_atical_parse(cal_text, cal_len, rig->sensor.calibration_index, cal_name,
	                         ret_err);
	if (!p->cal)
		goto fail;
	wb_atical_matrix(p->cal, p->file_matrix);
	/* The rig's tool transform, on top of the file's own (DESIGN.md
	 * step 2); the rig file has already checked that it is finite. */
	r = wb_atical_set_tool_transform(p->cal, &tool);
	if (r < 0) {
		wb_error_set(ret_err, -r, rig->path, 0, "sensor.tool_*",
		             "the rig's tool transform is not finite");
		goto fail;
	}
	setup_from_rig(rig, p->cal, freq_hz, &setup);
	p->a = wb_analysis_new(&setup, ret_err);
	if (!p->a)
		goto fail;
	return p;

fail:
	wb_pipeline_free(p);
	return NULL;
}

wb_pipeline *wb_pipeline_new_from_rig(const wb_rig *rig, double freq_hz, wb_error *ret_err)
{
	long line = wb_rig_key_line(rig, "sensor.calibration");
	wb_pipeline *p;
	char *text = NULL;
	size_t len = 0;
	int r;

	if (!rig->sensor.calibration_path) {
		wb_error_set(ret_err, ENOENT, rig->path, line > 0 ? (size_t)line : 0,
		             "sensor.calibration", "the rig file names no calibration file");
		wb_error_kind_set(ret_err, WB_ERROR_INPUT);
		return NULL;
	}
	r = wb_read_file(rig->sensor.calibration_path, WB_ATICAL_MAX_BYTES, &text, &len, ret_err);
	if (r < 0) {
		/* The rig file named it: that is where to mend it. */
		if (r == -ENOENT || r == -ENOTDIR || r == -EISDIR || r == -EINVAL) {
			char msg[WB_ERROR_MESSAGE_MAX];
			snprintf(msg, sizeof(msg), "%s", ret_err ? ret_err->message : "");
			wb_error_set(ret_err, -r, rig->path, line > 0 ? (size_t)line : 0,
			             "sensor.calibration", "%s: %s", rig->sensor.calibration_path,
			             msg);
			wb_error_kind_set(ret_err, WB_ERROR_INPUT);
		}
		errno = -r;
		return NULL;
	}
	p = wb_pipeline_new(rig, text, len, rig->sensor.calibration_path, freq_hz, ret_err);
	free(text);
	return p;
}

wb_pipeline *wb_pipeline_free(wb_pipeline *p)
{
	if (!p)
		return NULL;
	wb_analysis_free(p->a);
	wb_atical_free(p->cal);
	free(p->cal_text);
	for (size_t i = 0; i < p->nreps; i++)
		free(p->extra[i].name);
	free(p->extra);
	free(p->rep_out);
	free(p);
	return NULL;
}

const wb_atical *wb_pipeline_calibration(const wb_pipeline *p)
{
	return p->cal;
}

const char *wb_pipeline_calibration_text(const wb_pipeline *p, size_t *ret_len)
{
	if (ret_len)
		*ret_len = p->cal_len;
	return p->cal_text;
}

const uint8_t *wb_pipeline_calibration_sha256(const wb_pipeline *p)
{
	return p->cal_sha256;
}

void wb_pipeline_file_matrix(const wb_pipeline *p, double ret_per_v[6][6])
{
	memcpy(ret_per_v, p->file_matrix, sizeof(p->file_matrix));
}

double wb_pipeline_rate_hz(const wb_pipeline *p)
{
	return p->rig->daq.rate_hz;
}

/* The SHA-256 of t's samples as recorded, channel after channel. */
static void samples_sha256(const struct wb_repfile *t, uint8_t ret[WB_SHA256_DIGEST_SIZE])
{
	wb_sha256 *h = wb_sha256_new();

	if (!h) {
		/* Only the check of duplicates is lost; 0 matches nothing real. */
		memset(ret, 0, WB_SHA256_DIGEST_SIZE);
		return;
	}
	for (int c = 0; c < WB_REPFILE_CHANNELS; c++)
		wb_sha256_update(h, t->file_ch[c], t->file_n * sizeof(double));
	wb_sha256_final(h, ret);
	wb_sha256_free(h);
}

/* A repetition given twice would make the spread 0 and a false +-0
 * interval: refused, naming both. */
static int check_duplicate(const wb_pipeline *p, const uint8_t sha[WB_SHA256_DIGEST_SIZE],
                           const char *name, wb_error *ret_err)
{
	static const uint8_t none[WB_SHA256_DIGEST_SIZE];

	if (memcmp(sha, none, sizeof(none)) == 0)
		return 0;
	for (size_t j = 0; j < p->nreps; j++) {
		const char *other = p->extra[j].name;
		if (memcmp(p->extra[j].sha256, sha, WB_SHA256_DIGEST_SIZE) != 0)
			continue;
		if (name && other && strcmp(name, other) == 0)
			return wb_error_set(ret_err, EINVAL, name, 0, NULL,
			                    "repetition %zu: the same file given twice (repetition %zu)",
			                    p->nreps + 1, j + 1);
		return wb_error_set(ret_err, EINVAL, name, 0, NULL,
		                    "repetition %zu: the same samples as %s (repetition %zu): a "
		                    "repetition given twice",
		                    p->nreps + 1, other ? other : "another", j + 1);
	}
	return 0;
}

int wb_pipeline_add(wb_pipeline *p, const struct wb_repfile *t, const char *name, wb_error *ret_err)
{
	struct wb_rep rep = wb_repfile_rep(t);
	wb_atical_saturation sat = { 0 };
	size_t i = wb_analysis_reps(p->a);
	uint8_t sha[WB_SHA256_DIGEST_SIZE];
	char *copy = NULL;
	int r;

	if (p->nreps == p->cap) {
		size_t cap = p->cap ? 2 * p->cap : 16;
		struct rep_extra *e = realloc(p->extra, cap * sizeof(*e));
		if (!e)
			return wb_error_errno(ret_err, ENOMEM, name);
		p->extra = e;
		p->cap = cap;
	}
	samples_sha256(t, sha);
	r = check_duplicate(p, sha, name, ret_err);
	if (r < 0)
		return r;
	if (name && !(copy = strdup(name)))
		return wb_error_errno(ret_err, ENOMEM, name);
	r = wb_analysis_add(p->a, &rep, ret_err);
	if (r < 0) {
		free(copy);
		wb_error_set_file(ret_err, name);
		return r;
	}
	/* Saturation is of the samples as recorded, not of their resampling. */
	r = wb_atical_saturation_count(p->cal, rep.tare_gauge[0] ? rep.tare_gauge : rep.gauge,
	                               rep.tare_gauge[0] ? rep.tare_n : rep.n,
	                               wb_analysis_rep(p->a, i)->bias_v, -p->rig->daq.range_v,
	                               p->rig->daq.range_v, &sat);
	if (r < 0) {
		/* The analysis has it now: keep the records in step. */
		free(copy);
		return wb_error_errno(ret_err, -r, name);
	}
	p->extra[p->nreps] = (struct rep_extra){ .file_rate_hz = t->file_rate_hz,
		                                 .saturated = sat.samples,
		                                 .name = copy };
	memcpy(p->extra[p->nreps].sha256, sha, sizeof(sha));
	p->nreps++;
	return 0;
}

struct add_ctx {
	wb_pipeline *p;
	const char *const *names;
	wb_repfile_load_fn load;
	void *user;
	const char *const *paths;
	unsigned flags;
};

static int take(size_t i, struct wb_repfile *t, wb_error *ret_err, void *user)
{
	struct add_ctx *c = user;
	int r = wb_pipeline_add(c->p, t, c->names ? c->names[i] : NULL, ret_err);

	wb_repfile_clear(t);
	return r;
}

static int load_path(size_t i, struct wb_repfile *ret, wb_error *ret_err, void *user)
{
	struct add_ctx *c = user;

	return wb_repfile_load(c->paths[i], wb_pipeline_rate_hz(c->p), c->flags, ret, ret_err);
}

static int load_own(size_t i, struct wb_repfile *ret, wb_error *ret_err, void *user)
{
	struct add_ctx *c = user;

	return c->load(i, ret, ret_err, c->user);
}

int wb_pipeline_add_files(wb_pipeline *p, const char *const *paths, size_t n, unsigned flags,
                          wb_error *ret_err)
{
	struct add_ctx c = { .p = p, .names = paths, .paths = paths, .flags = flags };

	return wb_repfile_load_all(n, LOAD_THREADS, load_path, take, &c, ret_err);
}

int wb_pipeline_add_loaded(wb_pipeline *p, size_t n, wb_repfile_load_fn load, void *user,
                           const char *const *names, wb_error *ret_err)
{
	struct add_ctx c = { .p = p, .names = names, .load = load, .user = user };

	return wb_repfile_load_all(n, LOAD_THREADS, load_own, take, &c, ret_err);
}

size_t wb_pipeline_reps(const wb_pipeline *p)
{
	return p->nreps;
}

double wb_pipeline_file_rate_hz(const wb_pipeline *p, size_t i)
{
	return i < p->nreps ? p->extra[i].file_rate_hz : 0;
}

int wb_pipeline_rep(const wb_pipeline *p, size_t i, struct wb_rep_result *ret)
{
	if (i >= p->nreps)
		return -ERANGE;
	*ret = *wb_analysis_rep(p->a, i);
	ret->saturated_samples = p->extra[i].saturated;
	return 0;
}

void wb_pipeline_default_filter(const wb_pipeline *p, struct wb_filter_settings *ret)
{
	ret->order = p->rig->filter.order;
	ret->atten_db = p->rig->filter.atten_db;
	ret->cutoff_mult = p->rig->filter.cutoff_hz > 0 ? 0 : p->rig->filter.cutoff_mult;
	ret->cutoff_hz = p->rig->filter.cutoff_hz;
}

int wb_pipeline_run(wb_pipeline *p, const struct wb_filter_settings *fs, struct wb_result *ret,
                    wb_error *ret_err)
{
	struct wb_filter_settings def;
	struct wb_result res;
	struct wb_rep_result *out;
	int r;

	if (!fs) {
		wb_pipeline_default_filter(p, &def);
		fs = &def;
	}
	r = wb_analysis_run(p->a, fs, &res, ret_err);
	if (r < 0)
		return r;
	out = realloc(p->rep_out, (res.reps ? res.reps : 1) * sizeof(*out));
	if (!out)
		return wb_error_errno(ret_err, ENOMEM, NULL);
	p->rep_out = out;
	for (size_t i = 0; i < res.reps; i++) {
		out[i] = res.rep[i];
		out[i].saturated_samples = p->extra[i].saturated;
	}
	res.rep = out;
	*ret = res;
	return 0;
}

int wb_pipeline_save(const wb_pipeline *p, wb_store *s, int64_t run_id,
                     const struct wb_filter_settings *fs, const struct wb_result *res,
                     int64_t *ret_analysis_id, wb_error *ret_err)
{
	struct wb_filter_settings def;
	bool by_hz = fs->cutoff_hz > 0;

	wb_pipeline_default_filter(p, &def);
	struct wb_store_analysis sa = {
		.is_default = wb_filter_settings_equal(fs, &def),
		.filter_kind = "cheby2-zero-phase-cyclic",
		.filter = {
			.order = fs->order,
			.atten_db = fs->atten_db,
			.cutoff_mult = by_hz ? 0 : fs->cutoff_mult,
			.cutoff_hz = by_hz ? fs->cutoff_hz : 0,
		},
		.padding = "cyclic",
	};
	return wb_store_analysis_add(s, run_id, &sa, res, ret_analysis_id, ret_err);
}
