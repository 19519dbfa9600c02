/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "params.h"

#include <errno.h>
#include <math.h>

#include "cheby2.h"
#include "store.h"

static bool positive(double x)
{
	return isfinite(x) && x > 0;
}

int wb_run_params_check(const struct wb_run_params *p, wb_error *ret_err)
{
	if (wb_store_layout_parse(p->wing, NULL, NULL) < 0)
		return wb_error_invalid(ret_err, "wing",
		                        "expected a layout Wing<alpha><beta> with two angles of "
		                        "two digits, 1 to 89 degrees (e.g. Wing8235), or Wing00, got \"%.40s\"",
		                        p->wing ? p->wing : "");
	if (!positive(p->inner_mm) || !positive(p->outer_mm))
		return wb_error_invalid(ret_err, "veins_mm",
		                        "expected two diameters above 0 mm, got %g and %g",
		                        p->inner_mm, p->outer_mm);
	if (!isnan(p->mass_g) && !positive(p->mass_g))
		return wb_error_invalid(ret_err, "wing_mass_g", "expected a mass above 0 g, got %g",
		                        p->mass_g);
	if (!positive(p->freq_hz))
		return wb_error_invalid(ret_err, "freq_hz",
		                        "expected a frequency above 0 Hz, got %g", p->freq_hz);
	if (!(p->amplitude_deg > 0 && p->amplitude_deg < 180))
		return wb_error_invalid(ret_err, "amplitude_deg",
		                        "expected an amplitude between 0 and 180 degrees, got %g",
		                        p->amplitude_deg);
	if (!(isfinite(p->k) && p->k >= 1))
		return wb_error_invalid(ret_err, "k",
		                        "expected a quick-return ratio of at least 1, got %g",
		                        p->k);
	return 0;
}

int wb_filter_override_check(const struct wb_filter_override *o, wb_error *ret_err)
{
	if (!o)
		return 0;
	if (o->has_order && (o->order < 1 || o->order > WB_CHEBY2_MAX_ORDER))
		return wb_error_invalid(ret_err, "order",
		                        "expected a filter order from 1 to %d, got %u",
		                        WB_CHEBY2_MAX_ORDER, o->order);
	if (o->has_atten_db && !positive(o->atten_db))
		return wb_error_invalid(ret_err, "atten_db",
		                        "expected an attenuation above 0 dB, got %g", o->atten_db);
	if (o->has_cutoff_mult && !positive(o->cutoff_mult))
		return wb_error_invalid(ret_err, "cutoff_mult",
		                        "expected a multiple of the flapping frequency "
		                        "above 0, got %g",
		                        o->cutoff_mult);
	if (o->has_cutoff_hz && !positive(o->cutoff_hz))
		return wb_error_invalid(ret_err, "cutoff_hz",
		                        "expected a frequency above 0 Hz, got %g", o->cutoff_hz);
	if (o->has_cutoff_mult && o->has_cutoff_hz)
		return wb_error_invalid(ret_err, "cutoff_hz",
		                        "give the cut-off as a multiple of the flapping "
		                        "frequency or in Hz, not both");
	return 0;
}

int wb_filter_override_apply(const struct wb_filter_override *o,
                             const struct wb_filter_settings *base, struct wb_filter_settings *ret,
                             wb_error *ret_err)
{
	struct wb_filter_settings fs = *base;
	int r;

	r = wb_filter_override_check(o, ret_err);
	if (r < 0)
		return r;
	if (o && o->has_order)
		fs.order = o->order;
	if (o && o->has_atten_db)
		fs.atten_db = o->atten_db;
	if (o && o->has_cutoff_mult) {
		fs.cutoff_mult = o->cutoff_mult;
		fs.cutoff_hz = 0;
	}
	if (o && o->has_cutoff_hz) {
		fs.cutoff_hz = o->cutoff_hz;
		fs.cutoff_mult = 0;
	}
	*ret = fs;
	return 0;
}

bool wb_filter_settings_equal(const struct wb_filter_settings *a,
                              const struct wb_filter_settings *b)
{
	bool a_hz = a->cutoff_hz > 0, b_hz = b->cutoff_hz > 0;

	return a->order == b->order && a->atten_db == b->atten_db && a_hz == b_hz &&
	       (a_hz ? a->cutoff_hz == b->cutoff_hz : a->cutoff_mult == b->cutoff_mult);
}
