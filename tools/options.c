/* SPDX-License-Identifier: GPL-3.0-or-later */
/* What the subcommands share: option values and how an error is said. */
#include <errno.h>
#include <getopt.h>
#include <inttypes.h>
#include <limits.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "commands.h"
#include "analysis.h"
#include "cheby2.h"
#include "number.h"
#include "params.h"
#include "paths.h"
#include "store.h"

/* lib/'s names of what a person sets, and the options that set them. */
static const struct {
	const char *field;
	const char *option;
} option_of[] = {
	{ "wing", "--wing" },
	{ "veins_mm", "--veins" },
	{ "wing_mass_g", "--mass" },
	{ "freq_hz", "--freq" },
	{ "freq_tolerance_pct", "--freq-tolerance" },
	{ "amplitude_deg", "--amplitude" },
	{ "k", "--k" },
	{ "order", "--order" },
	{ "atten_db", "--atten" },
	{ "cutoff_mult", "--cutoff-mult" },
	{ "cutoff_hz", "--cutoff-hz" },
	{ "reps", "--reps" },
	{ "tare_s", "--tare" },
	{ "settle_s", "--settle" },
	{ "measure_s", "--measure" },
	{ "operator", "--operator" },
};

int wb_fail(wb_error *e)
{
	/* "freq_hz[2]", the daemon's name of a sweep's third frequency, is
	 * --freq too: the message says which value. */
	size_t n = strcspn(e->field, "[");
	if (e->file[0] == '\0')
		for (size_t i = 0; i < sizeof(option_of) / sizeof(option_of[0]); i++)
			if (strlen(option_of[i].field) == n &&
			    strncmp(e->field, option_of[i].field, n) == 0) {
				snprintf(e->field, sizeof(e->field), "%s", option_of[i].option);
				break;
			}
	wb_error_print(stderr, "wingbench", e);
	return wb_error_is_input(e) ? WB_EXIT_BAD_INPUT : WB_EXIT_FAILURE;
}

void wb_errorf(const char *fmt, ...)
{
	wb_error e;
	va_list ap;

	va_start(ap, fmt);
	wb_error_setv(&e, EINVAL, NULL, 0, NULL, fmt, ap);
	va_end(ap);
	wb_error_print(stderr, "wingbench", &e);
}

int wb_opt_unsigned(const char *opt, const char *arg, unsigned *ret_value)
{
	unsigned long v = 0;
	const char *p = arg;

	/* strtoul() would take spaces, a sign and 0x: digits only. */
	if (*p == '\0')
		goto fail;
	for (; *p; p++) {
		if (*p < '0' || *p > '9')
			goto fail;
		if (v <= UINT_MAX)
			v = v * 10 + (unsigned long)(*p - '0');
	}
	*ret_value = v > UINT_MAX ? UINT_MAX : (unsigned)v;
	return 0;
fail:
	wb_errorf("%s: expected a whole number, got \"%s\"", opt, arg);
	return -EINVAL;
}

int wb_opt_double(const char *opt, const char *arg, double *ret_value)
{
	double v;

	switch (wb_number_parse(arg, strlen(arg), &v)) {
	case 0:
		*ret_value = v;
		return 0;
	case -EDOM:
		wb_errorf("%s: expected a finite number, got \"%s\"", opt, arg);
		return -EINVAL;
	case -ERANGE:
		wb_errorf("%s: number out of range, got \"%s\"", opt, arg);
		return -EINVAL;
	default:
		wb_errorf("%s: expected a number, got \"%s\"", opt, arg);
		return -EINVAL;
	}
}

int wb_opt_freq_tolerance(const char *arg, double *ret_pct)
{
	double v;

	if (wb_number_parse(arg, strlen(arg), &v) < 0 ||
	    wb_analysis_freq_tolerance_check(v, NULL) < 0) {
		wb_errorf("--freq-tolerance: expected a percentage above 0 and at most 50, "
		          "got \"%s\"",
		          arg);
		return -EINVAL;
	}
	*ret_pct = v;
	return 0;
}

int wb_opt_run_id(const char *opt, const char *arg, int64_t *ret_id)
{
	uint64_t v = 0;

	for (const char *p = arg; *p; p++) {
		if (*p < '0' || *p > '9') {
			wb_errorf("%s: expected a run id (a whole number from 1), got \"%s\"", opt,
			          arg);
			return -EINVAL;
		}
		v = v * 10 + (uint64_t)(*p - '0');
		if (v > INT64_MAX)
			break;
	}
	if (*arg == '\0' || v == 0 || v > INT64_MAX) {
		wb_errorf("%s: expected a run id from 1 to %" PRId64 ", got \"%s\"", opt, INT64_MAX,
		          arg);
		return -EINVAL;
	}
	*ret_id = (int64_t)v;
	return 0;
}

int wb_opt_veins(const char *opt, const char *arg, double *ret_inner_mm, double *ret_outer_mm)
{
	const char *comma = strchr(arg, ',');
	double in, out;

	if (!comma || wb_number_parse(arg, (size_t)(comma - arg), &in) < 0 ||
	    wb_number_parse(comma + 1, strlen(comma + 1), &out) < 0 || !(in > 0) || !(out > 0)) {
		wb_errorf("%s: expected two diameters above 0 mm as IN,OUT, got \"%s\"", opt, arg);
		return -EINVAL;
	}
	*ret_inner_mm = in;
	*ret_outer_mm = out;
	return 0;
}

int wb_opt_freqs(const char *arg, double **freqs, size_t *n)
{
	for (const char *p = arg;;) {
		const char *comma = strchr(p, ',');
		size_t len = comma ? (size_t)(comma - p) : strlen(p);
		double f, *v;

		if (wb_number_parse(p, len, &f) < 0 || !(f > 0)) {
			wb_errorf("--freq: expected frequencies above 0 Hz, got \"%s\"", arg);
			return -EINVAL;
		}
		v = realloc(*freqs, (*n + 1) * sizeof(**freqs));
		if (!v) {
			wb_errorf("--freq: %s", strerror(ENOMEM));
			return -ENOMEM;
		}
		v[(*n)++] = f;
		*freqs = v;
		if (!comma)
			return 0;
		p = comma + 1;
	}
}

int wb_opt_failed(const char *cmd, int c, char **argv)
{
	const char *arg = optind > 0 ? argv[optind - 1] : "?";
	char shortopt[3] = { '-', (char)optopt, '\0' };
	const char *name = strncmp(arg, "--", 2) == 0 || optopt == 0 ? arg : shortopt;
	char help[64];

	snprintf(help, sizeof(help), "wingbench%s%s --help", cmd ? " " : "", cmd ? cmd : "");
	/* The one global option, given where a subcommand's go. */
	if (cmd && (strcmp(name, "--db") == 0 || strncmp(name, "--db=", 5) == 0))
		wb_errorf("--db goes before the subcommand: wingbench --db PATH %s ...", cmd);
	else if (c == ':')
		wb_errorf("%s: missing value (see %s)", name, help);
	else
		wb_errorf("%s: unknown option (see %s)", name, help);
	return WB_EXIT_BAD_INPUT;
}

int wb_opt_no_args(const char *cmd, const char *help, int argc, char **argv)
{
	if (optind >= argc)
		return 0;
	wb_errorf("%s: unexpected argument \"%s\" (see wingbench %s --help)", cmd, argv[optind],
	          help);
	return -EINVAL;
}

int wb_opt_run_param(struct wb_run_params *rp, int c, const char *arg)
{
	int r = 0;

	switch (c) {
	case WB_OPT_WING:
		rp->wing = arg;
		break;
	case WB_OPT_VEINS:
		r = wb_opt_veins("--veins", arg, &rp->inner_mm, &rp->outer_mm);
		break;
	case WB_OPT_MASS:
		r = wb_opt_double("--mass", arg, &rp->mass_g);
		break;
	case WB_OPT_AMPLITUDE:
		r = wb_opt_double("--amplitude", arg, &rp->amplitude_deg);
		break;
	case WB_OPT_K:
		r = wb_opt_double("--k", arg, &rp->k);
		break;
	case WB_OPT_OPERATOR:
		rp->operator_name = arg;
		break;
	default:
		return 0;
	}
	return r < 0 ? r : 1;
}

int wb_opt_missing(const char *cmd, const char *hint, const char *const *names, const bool *missing,
                   size_t n)
{
	char list[256] = "";
	size_t count = 0, k = 0, len = 0;

	for (size_t i = 0; i < n; i++)
		count += missing[i];
	if (count == 0)
		return 0;
	for (size_t i = 0; i < n && len < sizeof(list); i++)
		if (missing[i]) {
			k++;
			len += (size_t)snprintf(list + len, sizeof(list) - len, "%s%s",
			                        k == 1       ? ""
			                        : k == count ? " and "
			                                     : ", ",
			                        names[i]);
		}
	wb_errorf("%s: %s %s required (%s)", cmd, list, count == 1 ? "is" : "are", hint);
	return -EINVAL;
}

int wb_opt_by(const char *arg, int *ret_by)
{
	if (strcmp(arg, "layout") == 0)
		*ret_by = WB_STORE_BY_LAYOUT;
	else if (strcmp(arg, "veins") == 0)
		*ret_by = WB_STORE_BY_VEINS;
	else {
		wb_errorf("--by: expected layout or veins, got \"%s\"", arg);
		return -EINVAL;
	}
	return 0;
}

int wb_opt_metric(const char *arg, int *ret_metric)
{
	enum wb_store_metric m;

	if (wb_store_metric_from_name(arg, &m) < 0) {
		wb_errorf("--metric: expected mean_lift_n, peak_lift_n, lift_per_watt or "
		          "power_loading_g_per_w, got \"%s\"",
		          arg);
		return -EINVAL;
	}
	*ret_metric = (int)m;
	return 0;
}

int wb_opt_format(const char *arg, enum wb_format *ret_format)
{
	static const char *const names[] = { "table", "csv", "json" };

	for (int i = 0; i < 3; i++)
		if (strcmp(arg, names[i]) == 0) {
			*ret_format = (enum wb_format)i;
			return 0;
		}
	wb_errorf("--format: expected table, csv or json, got \"%s\"", arg);
	return -EINVAL;
}

int wb_opt_filter(struct wb_filter_override *o, const char *opt, const char *arg)
{
	int r;

	if (strcmp(opt, "--order") == 0) {
		/* Any number that is no order gets the range, "-1" too. */
		unsigned long v = 0;
		const char *p = arg;
		for (; *p >= '0' && *p <= '9' && v <= WB_CHEBY2_MAX_ORDER; p++)
			v = v * 10 + (unsigned long)(*p - '0');
		if (*arg == '\0' || *p || v < 1 || v > WB_CHEBY2_MAX_ORDER) {
			wb_errorf("--order: expected a filter order from 1 to %d, got \"%s\"",
			          WB_CHEBY2_MAX_ORDER, arg);
			return -EINVAL;
		}
		o->order = (unsigned)v;
		o->has_order = true;
		r = 0;
	} else if (strcmp(opt, "--atten") == 0) {
		r = wb_opt_double(opt, arg, &o->atten_db);
		o->has_atten_db = r == 0;
	} else if (strcmp(opt, "--cutoff-mult") == 0) {
		r = wb_opt_double(opt, arg, &o->cutoff_mult);
		o->has_cutoff_mult = r == 0;
	} else {
		r = wb_opt_double(opt, arg, &o->cutoff_hz);
		o->has_cutoff_hz = r == 0;
	}
	return r;
}

struct wb_store *wb_cmd_open_store(const struct wb_globals *g, unsigned flags, int *ret_rc)
{
	const char *path = g && g->db_path ? g->db_path : wb_default_db_path();
	wb_error e;
	wb_store *s = wb_store_open(path, flags, &e);

	if (!s)
		*ret_rc = wb_fail(&e);
	return s;
}
