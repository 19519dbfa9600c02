/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * The results database's catalogue (store.h): the things runs are made
 * with, each found by what it is and added when new: vein layouts and
 * wings, four-bar mechanisms, calibration files and rig configurations.
 */
#include "store-private.h"

#include <errno.h>
#include <inttypes.h>
#include <jansson.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* ---- wings -------------------------------------------------------------- */

static bool two_digits(const char *d, unsigned *ret)
{
	if (d[0] < '0' || d[0] > '9' || d[1] < '0' || d[1] > '9')
		return false;
	*ret = (unsigned)(d[0] - '0') * 10 + (unsigned)(d[1] - '0');
	return true;
}

int wb_store_layout_parse(const char *name, unsigned *ret_alpha_deg, unsigned *ret_beta_deg)
{
	unsigned a, b;

	if (!name || strncmp(name, "Wing", 4) != 0)
		return -EINVAL;
	name += 4;
	if (strcmp(name, "00") == 0) {
		a = b = 0;
	} else {
		if (strlen(name) != 4 || !two_digits(name, &a) || !two_digits(name + 2, &b))
			return -EINVAL;
		if (a < 1 || a > 89 || b < 1 || b > 89)
			return -EINVAL;
	}
	if (ret_alpha_deg)
		*ret_alpha_deg = a;
	if (ret_beta_deg)
		*ret_beta_deg = b;
	return 0;
}

static int wing_get_or_add(wb_store *s, const char *layout, double inner_mm, double outer_mm,
                           double mass_g, int64_t *ret_wing_id)
{
	unsigned alpha, beta;
	int64_t layout_id = 0, id = 0;
	int r;

	if (wb_store_layout_parse(layout, &alpha, &beta) < 0)
		return store_fail(s, -EINVAL,
		                  "wing layout \"%s\": expected Wing<alpha><beta>, two "
		                  "angles of 1 to 89 degrees, two digits each (Wing8235), or Wing00",
		                  layout ? layout : "(null)");
	if (!store_is_positive(inner_mm) || !store_is_positive(outer_mm))
		return store_fail(s, -EINVAL,
		                  "vein diameters: expected two finite values above 0 "
		                  "mm, got %g, %g",
		                  inner_mm, outer_mm);
	if (!isnan(mass_g) && !store_is_positive(mass_g))
		return store_fail(s, -EINVAL,
		                  "wing mass: expected a finite value above 0 g (or "
		                  "unknown), got %g",
		                  mass_g);

	r = store_op_begin(s);
	if (r < 0)
		return r;
	r = store_find_or_add(s, ST_LAYOUT_GET, 1, ST_LAYOUT_ADD,
	                      VALUES(sv_text(layout), sv_int(alpha), sv_int(beta)), "layout",
	                      &layout_id);
	if (r == 0)
		r = store_find_or_add(s, ST_WING_GET, 4, ST_WING_ADD,
		                      VALUES(sv_int(layout_id), sv_real(inner_mm),
		                             sv_real(outer_mm), sv_real(mass_g)),
		                      "wing", &id);
	r = store_op_end(s, r);
	if (r == 0)
		*ret_wing_id = id;
	return r;
}

int wb_store_wing_get_or_add(wb_store *s, const char *layout, double inner_mm, double outer_mm,
                             double mass_g, int64_t *ret_wing_id, wb_error *ret_err)
{
	return store_done(s, wing_get_or_add(s, layout, inner_mm, outer_mm, mass_g, ret_wing_id),
	                  ret_err);
}

/* ---- mechanisms --------------------------------------------------------- */

static int mechanism_get_or_add(wb_store *s, const struct wb_linkage *rods,
                                int64_t *ret_mechanism_id)
{
	struct wb_linkage_kinematics kin;
	wb_error err;
	int r;

	if (!rods)
		return store_fail(s, -EINVAL, "mechanism: no rod lengths");
	r = wb_linkage_analyse(rods, &kin, &err);
	if (r < 0)
		return store_fail(s, r, "mechanism: %s", err.message);
	return store_get_or_add(s, ST_MECH_FIND, 4, ST_MECH_ADD,
	                        VALUES(sv_real(rods->crank_mm), sv_real(rods->coupler_mm),
	                               sv_real(rods->rocker_mm), sv_real(rods->frame_mm),
	                               sv_real(kin.k), sv_real(kin.swing_deg),
	                               sv_real(kin.gamma_min_deg)),
	                        "mechanism", ret_mechanism_id);
}

int wb_store_mechanism_get_or_add(wb_store *s, const struct wb_linkage *rods,
                                  int64_t *ret_mechanism_id, wb_error *ret_err)
{
	return store_done(s, mechanism_get_or_add(s, rods, ret_mechanism_id), ret_err);
}

/* The mechanism on ST_MECH_GET's row into *(struct wb_store_mechanism *)
 * (no failure: nothing is copied). */
static int mechanism_from_row(wb_store *s, sqlite3_stmt *st, void *ret)
{
	struct wb_store_mechanism *m = ret;

	return store_read(s, st, 0,
	                  COLUMNS(sc_real(&m->rods.crank_mm), sc_real(&m->rods.coupler_mm),
	                          sc_real(&m->rods.rocker_mm), sc_real(&m->rods.frame_mm),
	                          sc_real(&m->k), sc_real(&m->swing_deg),
	                          sc_real(&m->gamma_min_deg)));
}

int wb_store_mechanism_get(wb_store *s, int64_t mechanism_id, struct wb_store_mechanism *ret,
                           wb_error *ret_err)
{
	return store_done(s,
	                  store_get_by_id(s, ST_MECH_GET, mechanism_id, "mechanism",
	                                  mechanism_from_row, ret),
	                  ret_err);
}

/* ---- calibrations ------------------------------------------------------- */

/* The working matrix as JSON: 6 rows of 6 numbers, each reading back bit
 * for bit. */
static char *matrix_json(const double m[6][6])
{
	char *buf = malloc(6 * STORE_JSON_NUMBERS_SIZE(6) + 3), *p = buf;

	if (!buf)
		return NULL;
	*p++ = '[';
	for (int i = 0; i < 6; i++) {
		if (i)
			*p++ = ',';
		p = store_json_numbers(p, m[i], 6);
	}
	*p++ = ']';
	*p = '\0';
	return buf;
}

static bool matrix_parse(const char *text, double ret[6][6])
{
	double m[6][6];
	json_t *root = text ? json_loads(text, 0, NULL) : NULL;
	bool ok = json_is_array(root) && json_array_size(root) == 6;

	for (size_t i = 0; ok && i < 6; i++) {
		json_t *row = json_array_get(root, i);
		ok = json_is_array(row) && json_array_size(row) == 6;
		for (size_t j = 0; ok && j < 6; j++) {
			json_t *v = json_array_get(row, j);
			ok = json_is_number(v);
			if (ok)
				m[i][j] = json_number_value(v);
		}
	}
	json_decref(root);
	if (ok)
		memcpy(ret, m, sizeof(m));
	return ok;
}

static int calibration_get_or_add(wb_store *s, const struct wb_store_calibration *cal,
                                  int64_t *ret_calibration_id)
{
	char hex[WB_SHA256_HEX_SIZE];
	char *json;
	int r;

	if (!cal || !cal->contents)
		return store_fail(s, -EINVAL, "calibration: no file contents");
	if (!store_nonempty(cal->serial) || !store_nonempty(cal->force_units) ||
	    !store_nonempty(cal->torque_units))
		return store_fail(s, -EINVAL, "calibration: serial and units must not be empty");
	for (int i = 0; i < 36; i++)
		if (!isfinite(cal->matrix[i / 6][i % 6]))
			return store_fail(s, -EINVAL,
			                  "calibration: matrix element [%d][%d] is not "
			                  "finite",
			                  i / 6, i % 6);
	store_sha256_hex(cal->contents, hex);
	json = matrix_json(cal->matrix);
	if (!json)
		return store_fail(s, -ENOMEM, "out of memory");

	r = store_get_or_add(s, ST_CAL_FIND, 1, ST_CAL_ADD,
	                     VALUES(sv_text(hex), sv_text(cal->serial), sv_text(cal->force_units),
	                            sv_text(cal->torque_units), sv_text(json),
	                            sv_text(cal->contents)),
	                     "calibration", ret_calibration_id);
	free(json);
	return r;
}

int wb_store_calibration_get_or_add(wb_store *s, const struct wb_store_calibration *cal,
                                    int64_t *ret_calibration_id, wb_error *ret_err)
{
	return store_done(s, calibration_get_or_add(s, cal, ret_calibration_id), ret_err);
}

void wb_store_calibration_clear(struct wb_store_calibration *cal)
{
	if (!cal)
		return;
	FREE_ALL(cal->contents, cal->serial, cal->force_units, cal->torque_units);
	memset(cal, 0, sizeof(*cal));
}

/* The calibration on ST_CAL_GET's row into *(struct wb_store_calibration *). */
static int calibration_from_row(wb_store *s, sqlite3_stmt *st, void *ret)
{
	struct wb_store_calibration c = { 0 };
	const char *sha = NULL, *json = NULL;
	int64_t id = 0;
	int r = store_read(s, st, 0,
	                   COLUMNS(sc_text(&sha), sc_dup(&c.serial), sc_dup(&c.force_units),
	                           sc_dup(&c.torque_units), sc_text(&json), sc_dup(&c.contents),
	                           sc_i64(&id)));

	if (r == 0 && (!store_is_digest(sha) || !matrix_parse(json, c.matrix)))
		r = store_fail(s, -EBADMSG, "calibration %" PRId64 ": bad digest or matrix_json",
		               id);
	if (r == 0) {
		memcpy(c.sha256_hex, sha, WB_SHA256_HEX_SIZE);
		*(struct wb_store_calibration *)ret = c;
	} else {
		wb_store_calibration_clear(&c);
	}
	return r;
}

int wb_store_calibration_get(wb_store *s, int64_t calibration_id, struct wb_store_calibration *ret,
                             wb_error *ret_err)
{
	return store_done(s,
	                  store_get_by_id(s, ST_CAL_GET, calibration_id, "calibration",
	                                  calibration_from_row, ret),
	                  ret_err);
}

/* ---- rigs --------------------------------------------------------------- */

static int rig_get_or_add(wb_store *s, const char *contents, int64_t *ret_rig_id)
{
	char hex[WB_SHA256_HEX_SIZE];

	if (!contents)
		return store_fail(s, -EINVAL, "rig: no contents");
	store_sha256_hex(contents, hex);
	return store_get_or_add(s, ST_RIG_FIND, 1, ST_RIG_ADD,
	                        VALUES(sv_text(hex), sv_text(contents)), "rig configuration",
	                        ret_rig_id);
}

int wb_store_rig_get_or_add(wb_store *s, const char *contents, int64_t *ret_rig_id,
                            wb_error *ret_err)
{
	return store_done(s, rig_get_or_add(s, contents, ret_rig_id), ret_err);
}

/* Where rig_from_row() puts the row of ST_RIG_GET. */
struct rig_out {
	char **contents;
	char *sha256_hex; /* NULL: not wanted */
};

static int rig_from_row(wb_store *s, sqlite3_stmt *st, void *userdata)
{
	const struct rig_out *out = userdata;
	const char *contents = NULL, *sha = NULL;
	int64_t id = 0;
	int r = store_read(s, st, 0, COLUMNS(sc_dup(&contents), sc_text(&sha), sc_i64(&id)));

	if (r == 0 && !contents)
		r = store_fail(s, -ENOMEM, "out of memory");
	if (r == 0 && !store_is_digest(sha))
		r = store_fail(s, -EBADMSG, "rig %" PRId64 ": bad digest", id);
	if (r < 0) {
		free((char *)contents);
		return r;
	}
	if (out->sha256_hex)
		memcpy(out->sha256_hex, sha, WB_SHA256_HEX_SIZE);
	*out->contents = (char *)contents;
	return 0;
}

int wb_store_rig_get(wb_store *s, int64_t rig_id, char **ret_contents,
                     char ret_sha256_hex[WB_SHA256_HEX_SIZE], wb_error *ret_err)
{
	struct rig_out out = { ret_contents, ret_sha256_hex };

	return store_done(s,
	                  store_get_by_id(s, ST_RIG_GET, rig_id, "rig configuration", rig_from_row,
	                                  &out),
	                  ret_err);
}
