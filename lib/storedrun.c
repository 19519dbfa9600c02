/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "storedrun.h"

#include <errno.h>
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "readfile.h"
#include "rig.h"
#include "sha256.h"

int wb_stored_rep_load(const wb_store *s, const struct wb_store_rep *rep, double rate_hz,
                       unsigned flags, struct wb_repfile *ret, wb_error *ret_err)
{
	uint8_t digest[WB_SHA256_DIGEST_SIZE];
	char hex[WB_SHA256_HEX_SIZE], *path = NULL, *buf = NULL;
	wb_trace *tr = NULL;
	size_t len = 0;
	int r;

	if (asprintf(&path, "%s/%s", wb_store_trace_dir(s), rep->trace_path) < 0)
		return wb_error_errno(ret_err, ENOMEM, NULL);
	r = wb_read_file(path, SIZE_MAX / 2, &buf, &len, ret_err);
	if (r < 0)
		goto out;
	/* Identity first: nothing of a changed file is parsed, let alone
	 * resampled. */
	wb_sha256_digest(buf, len, digest);
	wb_sha256_to_hex(digest, hex);
	if (strcmp(hex, rep->sha256_hex) != 0) {
		r = wb_error_set(ret_err, EBADMSG, path, 0, NULL,
		                 "SHA-256 %s, recorded %s: the trace was changed after it was "
		                 "recorded; refusing it",
		                 hex, rep->sha256_hex);
		goto out;
	}
	tr = wb_trace_parse(buf, len, WB_TRACE_NO_SHA256, path, ret_err);
	if (!tr) {
		r = -errno;
		goto out;
	}
	r = wb_repfile_from_trace(tr, rate_hz, flags, path, ret, ret_err);
	if (r == 0)
		tr = NULL; /* *ret has it */
out:
	wb_trace_free(tr);
	free(buf);
	free(path);
	return r;
}

struct wb_stored_run {
	struct wb_store_run info;
	wb_rig *rig;
	wb_pipeline *p;
};

wb_stored_run *wb_stored_run_free(wb_stored_run *r)
{
	if (r) {
		wb_pipeline_free(r->p);
		wb_rig_free(r->rig);
		wb_store_run_clear(&r->info);
		free(r);
	}
	return NULL;
}

struct load_ctx {
	const wb_store *s;
	const struct wb_store_rep *reps;
	double rate_hz;
	unsigned flags;
};

static int load_stored(size_t i, struct wb_repfile *ret, wb_error *ret_err, void *user)
{
	const struct load_ctx *c = user;

	return wb_stored_rep_load(c->s, &c->reps[i], c->rate_hz, c->flags, ret, ret_err);
}

/* Repetitions read, checked and parsed two at a time, analysed in order. */
static int add_reps(wb_stored_run *r, wb_store *s, unsigned flags, wb_error *ret_err)
{
	struct wb_store_rep *reps = NULL;
	char **names = NULL;
	size_t nreps = 0;
	int e;

	e = wb_store_reps_get(s, r->info.id, &reps, &nreps, ret_err);
	if (e < 0)
		return e;
	if (nreps == 0) {
		e = wb_error_set(ret_err, ENODATA, NULL, 0, NULL,
		                 "run %" PRId64 ": no repetition "
		                 "recorded",
		                 r->info.id);
		goto out;
	}
	names = calloc(nreps, sizeof(*names));
	e = names ? 0 : wb_error_errno(ret_err, ENOMEM, NULL);
	for (size_t i = 0; e == 0 && i < nreps; i++)
		if (asprintf(&names[i], "%s/%s", wb_store_trace_dir(s), reps[i].trace_path) < 0) {
			names[i] = NULL;
			e = wb_error_errno(ret_err, ENOMEM, NULL);
		}
	if (e == 0) {
		struct load_ctx c = { s, reps, wb_pipeline_rate_hz(r->p), flags };
		e = wb_pipeline_add_loaded(r->p, nreps, load_stored, &c, (const char *const *)names,
		                           ret_err);
	}
out:
	for (size_t i = 0; names && i < nreps; i++)
		free(names[i]);
	free(names);
	wb_store_reps_free(reps, nreps);
	return e;
}

wb_stored_run *wb_stored_run_load(wb_store *s, int64_t run_id, unsigned flags, wb_error *ret_err)
{
	struct wb_store_calibration scal = { 0 };
	char *rig_text = NULL, name[64];
	wb_stored_run *r;
	int e;

	r = calloc(1, sizeof(*r));
	if (!r) {
		wb_error_errno(ret_err, ENOMEM, NULL);
		return NULL;
	}
	e = wb_store_run_get(s, run_id, &r->info, ret_err);
	if (e == 0)
		e = wb_store_rig_get(s, r->info.rig_id, &rig_text, NULL, ret_err);
	if (e == 0)
		e = wb_store_calibration_get(s, r->info.calibration_id, &scal, ret_err);
	if (e < 0)
		goto fail;
	snprintf(name, sizeof(name), "run %" PRId64 ": rig file", run_id);
	r->rig = wb_rig_parse(rig_text, strlen(rig_text), name, ret_err);
	if (!r->rig) {
		e = -errno;
		goto fail;
	}
	snprintf(name, sizeof(name), "run %" PRId64 ": calibration as recorded", run_id);
	r->p = wb_pipeline_new(r->rig, scal.contents, strlen(scal.contents), name, r->info.freq_hz,
	                       ret_err);
	if (!r->p) {
		e = -errno;
		goto fail;
	}
	e = add_reps(r, s, flags, ret_err);
	if (e < 0)
		goto fail;
	wb_store_calibration_clear(&scal);
	free(rig_text);
	return r;

fail:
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

wb_pipeline *wb_stored_run_pipeline(wb_stored_run *r)
{
	return r->p;
}
