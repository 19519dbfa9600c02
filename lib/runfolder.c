/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "runfolder.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "json.h"
#include "readfile.h"
#include "results-json.h"

/* run.json is small: a run's details and its analyses. */
#define RUN_JSON_MAX (4u << 20)

json_t *wb_run_folder_json(const struct wb_store_run *run, const char *source, const char *rig_name,
                           const char *cal_name, const struct wb_store_rep *rep,
                           const char *const *rep_names, size_t nreps,
                           const struct wb_store_analysis_record *analyses, size_t n)
{
	json_t *o = json_object(), *reps = json_array(), *an = json_array(), *from = json_array();
	int bad = !o || !reps || !an || !from;

	for (size_t i = 0; !bad && i < nreps; i++) {
		bad |= json_array_append_new(reps, wb_json_text(rep_names[i]));
		bad |= json_array_append_new(from, wb_json_text(rep[i].source_name));
	}
	for (size_t i = 0; !bad && i < n; i++) {
		json_t *a = wb_analysis_record_json(&analyses[i]);
		bad |= !a || json_array_append_new(an, a);
	}
	if (!bad) {
		bad |= json_object_set_new(o, "format", json_string(WB_RUN_FOLDER_FORMAT));
		bad |= json_object_set_new(o, "run", wb_run_json(run));
		bad |= json_object_set_new(o, "source", wb_json_text(source));
		bad |= json_object_set_new(o, "imported_from", from);
		bad |= json_object_set_new(o, "rig", wb_json_text(rig_name));
		bad |= json_object_set_new(o, "calibration", wb_json_text(cal_name));
		bad |= json_object_set_new(o, "repetitions", reps);
		bad |= json_object_set_new(o, "analyses", an);
		reps = an = from = NULL;
	}
	json_decref(reps);
	json_decref(an);
	json_decref(from);
	if (bad) {
		json_decref(o);
		return NULL;
	}
	return o;
}

void wb_run_folder_clear(struct wb_run_folder *f)
{
	if (!f)
		return;
	free(f->json_path);
	free(f->rig_path);
	for (size_t i = 0; i < f->nreps; i++)
		free(f->reps[i]);
	free(f->reps);
	free(f->wing);
	free(f->operator_name);
	memset(f, 0, sizeof(*f));
}

/* Bad input at field of run.json, at the line jansson gives for v. */
static int bad(wb_error *e, const struct wb_run_folder *f, const char *field, const char *fmt, ...)
	__attribute__((format(printf, 4, 5)));
static int bad(wb_error *e, const struct wb_run_folder *f, const char *field, const char *fmt, ...)
{
	va_list ap;
	int r;

	va_start(ap, fmt);
	r = wb_error_setv(e, EBADMSG, f->json_path, 0, field, fmt, ap);
	va_end(ap);
	return r;
}

bool wb_run_folder_plain_name(const char *s)
{
	return s && *s && !strchr(s, '/') && strcmp(s, ".") != 0 && strcmp(s, "..") != 0;
}

static int number(const json_t *run, const char *key, bool nullable, double *ret)
{
	const json_t *v = json_object_get(run, key);

	if (nullable && (!v || json_is_null(v))) {
		*ret = (double)NAN;
		return 0;
	}
	if (!json_is_number(v))
		return -1;
	*ret = json_number_value(v);
	return 0;
}

static int read_doc(const char *dir, json_t *doc, struct wb_run_folder *f, wb_error *e)
{
	const json_t *run = json_object_get(doc, "run"), *v, *reps;
	const char *format = json_string_value(json_object_get(doc, "format"));
	const char *rig = json_string_value(json_object_get(doc, "rig"));
	struct wb_run_params *p = &f->params;
	char field[WB_ERROR_FIELD_MAX + 8];
	size_t i;

	if (!format || strcmp(format, WB_RUN_FOLDER_FORMAT) != 0)
		return bad(e, f, "format", "expected \"%s\" (a folder wingbench export wrote)",
		           WB_RUN_FOLDER_FORMAT);
	if (!json_is_object(run))
		return bad(e, f, "run", "expected the run's details, an object");
	v = json_object_get(run, "wing");
	if (!json_is_string(v) || !(f->wing = strdup(json_string_value(v))))
		return bad(e, f, "run.wing", "expected the wing layout's name, a string");
	v = json_object_get(run, "veins_mm");
	if (!json_is_array(v) || json_array_size(v) != 2 || !json_is_number(json_array_get(v, 0)) ||
	    !json_is_number(json_array_get(v, 1)))
		return bad(e, f, "run.veins_mm", "expected two diameters, [inner, outer] in mm");
	p->inner_mm = json_number_value(json_array_get(v, 0));
	p->outer_mm = json_number_value(json_array_get(v, 1));
	if (number(run, "wing_mass_g", true, &p->mass_g) < 0)
		return bad(e, f, "run.wing_mass_g", "expected a mass in g, or null");
	if (number(run, "freq_hz", false, &p->freq_hz) < 0)
		return bad(e, f, "run.freq_hz", "expected the nominal frequency in Hz, a number");
	if (number(run, "amplitude_deg", false, &p->amplitude_deg) < 0)
		return bad(e, f, "run.amplitude_deg",
		           "expected the amplitude in degrees, a number");
	if (number(run, "k", false, &p->k) < 0)
		return bad(e, f, "run.k", "expected the quick-return ratio, a number");
	v = json_object_get(run, "operator");
	if (v && !json_is_null(v)) {
		if (!json_is_string(v) || !(f->operator_name = strdup(json_string_value(v))))
			return bad(e, f, "run.operator", "expected a name, a string, or null");
	}
	p->wing = f->wing;
	p->operator_name = f->operator_name;
	if (wb_run_params_check(p, e) < 0) {
		snprintf(field, sizeof(field), "run.%s", e->field);
		return bad(e, f, field, "%s", e->message);
	}
	if (!wb_run_folder_plain_name(rig))
		return bad(e, f, "rig", "expected the rig file's name in the folder");
	if (asprintf(&f->rig_path, "%s/%s", dir, rig) < 0)
		return wb_error_errno(e, ENOMEM, NULL);
	reps = json_object_get(doc, "repetitions");
	if (!json_is_array(reps) || json_array_size(reps) == 0)
		return bad(e, f, "repetitions",
		           "expected the repetitions' file names, at least one");
	f->reps = calloc(json_array_size(reps), sizeof(*f->reps));
	if (!f->reps)
		return wb_error_errno(e, ENOMEM, NULL);
	json_array_foreach (reps, i, v) {
		const char *name = json_string_value(v);
		snprintf(field, sizeof(field), "repetitions[%zu]", i);
		if (!wb_run_folder_plain_name(name))
			return bad(e, f, field, "expected a file name in the folder");
		if (asprintf(&f->reps[i], "%s/%s", dir, name) < 0)
			return wb_error_errno(e, ENOMEM, NULL);
		f->nreps++;
	}
	return 0;
}

int wb_run_folder_read(const char *dir, struct wb_run_folder *ret, wb_error *ret_err)
{
	struct wb_run_folder f = { 0 };
	json_error_t je;
	char *text = NULL;
	size_t len;
	json_t *doc;
	int r;

	if (asprintf(&f.json_path, "%s/%s", dir, WB_RUN_FOLDER_JSON) < 0)
		return wb_error_errno(ret_err, ENOMEM, NULL);
	r = wb_read_file(f.json_path, RUN_JSON_MAX, &text, &len, ret_err);
	if (r < 0) {
		wb_run_folder_clear(&f);
		return r;
	}
	doc = json_loadb(text, len, JSON_REJECT_DUPLICATES, &je);
	free(text);
	if (!doc) {
		r = wb_error_set(ret_err, EBADMSG, f.json_path, (size_t)(je.line > 0 ? je.line : 0),
		                 NULL, "not JSON: %s", je.text);
		wb_run_folder_clear(&f);
		return r;
	}
	r = read_doc(dir, doc, &f, ret_err);
	json_decref(doc);
	if (r < 0) {
		wb_run_folder_clear(&f);
		return r;
	}
	*ret = f;
	return 0;
}
