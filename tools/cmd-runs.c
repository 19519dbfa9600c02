/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * wingbench runs: the runs of the results database, each with the newest
 * default analysis's mean lift, its ci95 and the lift per watt.
 */
#include <errno.h>
#include <getopt.h>
#include <inttypes.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "commands.h"
#include "json.h"
#include "results-json.h"
#include "store.h"

static void usage(FILE *f)
{
	fputs("usage: wingbench [--db PATH] runs [--wing NAME] [--veins IN,OUT] [--freq HZ]\n"
	      "                      [--format table|csv|json]\n"
	      "       wingbench [--db PATH] runs RUN [--format table|csv|json]\n"
	      "\n"
	      "With RUN: that run and every analysis of it, oldest first, with its filter\n"
	      "(order, attenuation, cut-off as asked and the stop-band edge as used), whether\n"
	      "it is the default one, and its mean lift +- ci95 and lift per watt: what replay\n"
	      "--save made, for compare and plot to use with those filter options.\n"
	      "\n"
	      "Lists the runs of the results database in id order: state, source (import,\n"
	      "comedi, sim: the simulated rig, replay), wing, veins, mass,\n"
	      "nominal frequency, amplitude and k, repetitions recorded of planned, operator,\n"
	      "times, and the newest default analysis's mean lift +- ci95 and lift per watt.\n"
	      "\n"
	      "  --wing NAME       only runs of this layout (Wing8235)\n"
	      "  --veins IN,OUT    only runs with these vein diameters, mm (0.5,0.8)\n"
	      "  --freq HZ         only runs at this nominal frequency\n"
	      "  --format FORMAT   table (default: local time the run started, or was queued or\n"
	      "                    imported when it has not started), csv (a header line, then one\n"
	      "                    line a run) or json (an array, one object a run); csv and\n"
	      "                    json give times in UTC (ISO 8601) and every number exactly,\n"
	      "                    unknown values empty or null\n",
	      f);
}

/* A run and its newest default analysis (analysis 0: none). */
struct row {
	struct wb_store_run run;
	int64_t analysis;
	double mean_lift_n, ci95_n, lift_per_watt;
};

struct rows {
	struct row *v;
	size_t n, cap;
};

static char *dup_or_null(const char *s, bool *ok)
{
	char *d = s ? strdup(s) : NULL;

	if (s && !d)
		*ok = false;
	return d;
}

/* Collects the listing: the store may not be called during it. */
static int collect(const struct wb_store_run *run, void *userdata)
{
	struct rows *rows = userdata;
	struct row *r;
	bool ok = true;

	if (rows->n == rows->cap) {
		size_t cap = rows->cap ? 2 * rows->cap : 64;
		struct row *v = realloc(rows->v, cap * sizeof(*v));
		if (!v)
			return -ENOMEM;
		rows->v = v;
		rows->cap = cap;
	}
	r = &rows->v[rows->n];
	*r = (struct row){ .run = *run };
	r->run.layout = dup_or_null(run->layout, &ok);
	r->run.operator_name = dup_or_null(run->operator_name, &ok);
	r->run.state_reason = dup_or_null(run->state_reason, &ok);
	rows->n++; /* cleared with the others, also when a copy failed */
	return ok ? 0 : -ENOMEM;
}

/* "2025-03-14T09:26:53Z" (UTC) or, local, "2025-03-14 10:26"; "" for 0. */
static const char *when(int64_t ns, bool utc, char *buf, size_t size)
{
	time_t t = (time_t)(ns / 1000000000);
	struct tm tm;

	buf[0] = '\0';
	if (ns == 0)
		return buf;
	if (utc && gmtime_r(&t, &tm))
		strftime(buf, size, "%Y-%m-%dT%H:%M:%SZ", &tm);
	else if (!utc && localtime_r(&t, &tm))
		strftime(buf, size, "%Y-%m-%d %H:%M", &tm);
	return buf;
}

/* A text field, quoted (RFC 4180) when it holds a comma, a quote or a line
 * end; NULL is empty. */
static void csv_text(const char *s)
{
	if (!s)
		return;
	if (!strpbrk(s, ",\"\r\n")) {
		fputs(s, stdout);
		return;
	}
	putchar('"');
	for (; *s; s++) {
		if (*s == '"')
			putchar('"');
		putchar(*s);
	}
	putchar('"');
}

static void print_csv(const struct rows *rows)
{
	char t[3][32];

	puts("id,state,wing,inner_mm,outer_mm,wing_mass_g,freq_hz,amplitude_deg,k,reps_recorded,"
	     "reps_planned,operator,queued_at,started_at,ended_at,state_reason,analysis,"
	     "mean_lift_n,ci95_n,lift_per_watt,source");
	for (size_t i = 0; i < rows->n; i++) {
		const struct row *r = &rows->v[i];
		const struct wb_store_run *u = &r->run;

		printf("%" PRId64 ",%s,%s,", u->id, wb_store_run_state_name(u->state), u->layout);
		const double nums[] = { u->inner_mm, u->outer_mm,      u->mass_g,
			                u->freq_hz,  u->amplitude_deg, u->k };
		for (size_t k = 0; k < sizeof(nums) / sizeof(nums[0]); k++) {
			wb_report_csv_number(nums[k]);
			putchar(',');
		}
		printf("%u,%u,", u->reps_recorded, u->reps_planned);
		csv_text(u->operator_name);
		printf(",%s,%s,%s,", when(u->queued_at_ns, true, t[0], sizeof(t[0])),
		       when(u->started_at_ns, true, t[1], sizeof(t[1])),
		       when(u->ended_at_ns, true, t[2], sizeof(t[2])));
		csv_text(u->state_reason);
		putchar(',');
		if (r->analysis > 0) {
			printf("%" PRId64 ",", r->analysis);
			wb_report_csv_number(r->mean_lift_n);
			putchar(',');
			wb_report_csv_number(r->ci95_n);
			putchar(',');
			wb_report_csv_number(r->lift_per_watt);
		} else
			fputs(",,,", stdout);
		printf(",%s\n", wb_store_source_name(u->source));
	}
}

static json_t *row_json(const struct row *r)
{
	json_t *o = wb_run_json(&r->run);
	bool a = r->analysis > 0;

	if (o && (json_object_set_new(o, "analysis", wb_json_id(a ? r->analysis : 0)) < 0 ||
	          json_object_set_new(o, "mean_lift_n",
	                              wb_json_real(a ? r->mean_lift_n : (double)NAN)) < 0 ||
	          json_object_set_new(o, "ci95_n", wb_json_real(a ? r->ci95_n : (double)NAN)) < 0 ||
	          json_object_set_new(o, "lift_per_watt",
	                              wb_json_real(a ? r->lift_per_watt : (double)NAN)) < 0)) {
		json_decref(o);
		return NULL;
	}
	return o;
}

static int print_json(const struct rows *rows)
{
	json_t *arr = json_array();
	int rc;

	for (size_t i = 0; arr && i < rows->n; i++)
		if (json_array_append_new(arr, row_json(&rows->v[i])) < 0) {
			json_decref(arr);
			arr = NULL;
		}
	rc = wb_report_json(arr);
	json_decref(arr);
	return rc;
}

/* x to digits significant digits, or "-" when it is unknown. */
static const char *num(double x, int digits, char *buf, size_t size)
{
	if (!isfinite(x))
		return "-";
	snprintf(buf, size, "%.*g", digits, x);
	return buf;
}

/* One format for the header and the rows, so that they line up. */
#define TABLE_LINE "%4s  %-7s  %-6s  %-9s  %-9s  %6s  %7s  %7s  %5s  %7s  %-20s  %10s  %-16s  %s\n"

static void print_table(const struct rows *rows)
{
	double *v = malloc((rows->n ? rows->n : 1) * sizeof(double));
	double *ci = malloc((rows->n ? rows->n : 1) * sizeof(double));
	int decimals = 4;

	/* One column, one number of decimals. */
	if (v && ci) {
		for (size_t i = 0; i < rows->n; i++) {
			bool a = rows->v[i].analysis > 0;
			v[i] = a ? rows->v[i].mean_lift_n : (double)NAN;
			ci[i] = a ? rows->v[i].ci95_n : (double)NAN;
		}
		decimals = wb_report_decimals(v, ci, rows->n);
	}
	free(v);
	free(ci);
	printf(TABLE_LINE, "id", "state", "source", "wing", "veins mm", "mass g", "freq Hz",
	       "amp deg", "k", "reps", "mean lift N", "lift/W N/W", "time", "operator");
	for (size_t i = 0; i < rows->n; i++) {
		const struct row *r = &rows->v[i];
		const struct wb_store_run *u = &r->run;
		char id[24], veins[48], reps[24], lift[48] = "-", b[5][32], t[32], op[256];

		snprintf(id, sizeof(id), "%" PRId64, u->id);
		snprintf(veins, sizeof(veins), "%g/%g", u->inner_mm, u->outer_mm);
		snprintf(reps, sizeof(reps), "%u/%u", u->reps_recorded, u->reps_planned);
		if (r->analysis > 0)
			wb_report_pm(r->mean_lift_n, r->ci95_n, decimals, lift, sizeof(lift));
		/* When it ran; a run that has not started (or an import, which
		 * does not know) shows when it was queued. */
		when(u->started_at_ns ? u->started_at_ns : u->queued_at_ns, false, t, sizeof(t));
		printf(TABLE_LINE, id, wb_store_run_state_name(u->state),
		       wb_store_source_name(u->source), u->layout, veins,
		       num(u->mass_g, 5, b[0], sizeof(b[0])),
		       num(u->freq_hz, 6, b[1], sizeof(b[1])),
		       num(u->amplitude_deg, 6, b[2], sizeof(b[2])),
		       num(u->k, 4, b[3], sizeof(b[3])), reps, lift,
		       num(r->analysis > 0 ? r->lift_per_watt : (double)NAN, 4, b[4], sizeof(b[4])),
		       t[0] ? t : "-",
		       u->operator_name ? wb_report_safe(u->operator_name, op, sizeof(op)) : "-");
	}
}

/* runs RUN: the run's analyses. */
static int list_analyses(wb_store *s, int64_t run_id, enum wb_format format)
{
	struct wb_store_analysis_record *a = NULL;
	struct wb_store_run run = { 0 };
	size_t n = 0;
	wb_error e;
	int rc = WB_EXIT_FAILURE;

	if (wb_store_run_get(s, run_id, &run, &e) < 0 ||
	    wb_store_analyses_get(s, run_id, &a, &n, &e) < 0) {
		rc = wb_fail(&e);
		goto out;
	}
	if (format == WB_FORMAT_JSON) {
		json_t *o = wb_run_json(&run), *arr = json_array();
		for (size_t i = 0; arr && i < n; i++)
			if (json_array_append_new(arr, wb_analysis_record_json(&a[i])) < 0) {
				json_decref(arr);
				arr = NULL;
			}
		if (o && (!arr || json_object_set_new(o, "analyses", arr) < 0)) {
			json_decref(o);
			o = NULL;
		}
		rc = wb_report_json(o);
		json_decref(o);
		goto out;
	}
	if (format == WB_FORMAT_CSV) {
		puts("analysis,default,order,atten_db,cutoff_mult,cutoff_hz,stopband_hz,mean_lift_n,"
		     "ci95_n,lift_per_watt,analysed_at");
		for (size_t i = 0; i < n; i++) {
			const struct wb_store_analysis *st = &a[i].settings;
			const double nums[] = {
				st->filter.atten_db,
				st->filter.cutoff_mult > 0 ? st->filter.cutoff_mult : (double)NAN,
				st->filter.cutoff_hz > 0 ? st->filter.cutoff_hz : (double)NAN,
				a[i].result.stopband_hz,
				a[i].result.mean_lift_n,
				a[i].result.ci95_n,
				a[i].result.lift_per_watt
			};
			char t[32];
			printf("%" PRId64 ",%s,%u", a[i].id, st->is_default ? "yes" : "no",
			       st->filter.order);
			for (size_t k = 0; k < sizeof(nums) / sizeof(nums[0]); k++) {
				putchar(',');
				wb_report_csv_number(nums[k]);
			}
			printf(",%s\n", when(st->analysed_at_ns, true, t, sizeof(t)));
		}
	} else {
		double *v = calloc(n ? n : 1, sizeof(double)),
		       *ci = calloc(n ? n : 1, sizeof(double));
		int dec = 4;
		if (v && ci) {
			for (size_t i = 0; i < n; i++) {
				v[i] = a[i].result.mean_lift_n;
				ci[i] = a[i].result.ci95_n;
			}
			dec = wb_report_decimals(v, ci, n);
		}
		free(v);
		free(ci);
		printf("run %" PRId64 ": %s %s, veins %g/%g mm, %g Hz, amplitude %g deg, k %g, "
		       "%u repetition%s\n",
		       run.id, wb_store_run_state_name(run.state), run.layout, run.inner_mm,
		       run.outer_mm, run.freq_hz, run.amplitude_deg, run.k, run.reps_recorded,
		       run.reps_recorded == 1 ? "" : "s");
		if (n == 0)
			puts("no analysis");
		else
			printf("%8s  %-7s  %5s  %8s  %-10s  %12s  %-20s  %10s  %s\n", "analysis",
			       "default", "order", "atten dB", "cut-off", "stop-band Hz",
			       "mean lift N", "lift/W N/W", "analysed");
		for (size_t i = 0; i < n; i++) {
			const struct wb_store_analysis *st = &a[i].settings;
			char cut[48], lift[48], t[32], lpw[32];
			if (st->filter.cutoff_hz > 0)
				snprintf(cut, sizeof(cut), "%g Hz", st->filter.cutoff_hz);
			else
				snprintf(cut, sizeof(cut), "%g x f", st->filter.cutoff_mult);
			wb_report_pm(a[i].result.mean_lift_n, a[i].result.ci95_n, dec, lift,
			             sizeof(lift));
			snprintf(lpw, sizeof(lpw), "%.4g", a[i].result.lift_per_watt);
			printf("%8" PRId64 "  %-7s  %5u  %8g  %-10s  %12g  %-20s  %10s  %s\n",
			       a[i].id, st->is_default ? "yes" : "no", st->filter.order,
			       st->filter.atten_db, cut, a[i].result.stopband_hz, lift,
			       isfinite(a[i].result.lift_per_watt) ? lpw : "-",
			       when(st->analysed_at_ns, false, t, sizeof(t)));
		}
	}
	rc = WB_EXIT_OK;
	if (fflush(stdout) != 0 || ferror(stdout)) {
		wb_errorf("runs: standard output: %s", strerror(errno ? errno : EIO));
		rc = WB_EXIT_FAILURE;
	}
out:
	wb_store_analyses_free(a, n);
	wb_store_run_clear(&run);
	return rc;
}

int wb_cmd_runs(int argc, char **argv, const struct wb_globals *g)
{
	enum { OPT_WING = 256, OPT_VEINS, OPT_FREQ, OPT_FORMAT };
	static const struct option options[] = {
		{ "wing", required_argument, NULL, OPT_WING },
		{ "veins", required_argument, NULL, OPT_VEINS },
		{ "freq", required_argument, NULL, OPT_FREQ },
		{ "format", required_argument, NULL, OPT_FORMAT },
		{ "help", no_argument, NULL, 'h' },
		{ 0 },
	};
	struct wb_store_run_filter filter = { 0 };
	enum wb_format format = WB_FORMAT_TABLE;
	struct rows rows = { 0 };
	wb_store *s;
	wb_error e;
	int c, r, rc = WB_EXIT_FAILURE;

	while ((c = getopt_long(argc, argv, ":h", options, NULL)) != -1) {
		switch (c) {
		case OPT_WING:
			if (wb_store_layout_parse(optarg, NULL, NULL) < 0) {
				wb_errorf("--wing: expected a layout name such as Wing8235 or Wing00, "
				          "got \"%s\"",
				          optarg);
				return WB_EXIT_BAD_INPUT;
			}
			filter.layout = optarg;
			break;
		case OPT_VEINS:
			if (wb_opt_veins("--veins", optarg, &filter.inner_mm, &filter.outer_mm) < 0)
				return WB_EXIT_BAD_INPUT;
			break;
		case OPT_FREQ:
			if (wb_opt_double("--freq", optarg, &filter.freq_hz) < 0)
				return WB_EXIT_BAD_INPUT;
			if (!(filter.freq_hz > 0)) {
				wb_errorf("--freq: expected a frequency above 0 Hz, got \"%s\"",
				          optarg);
				return WB_EXIT_BAD_INPUT;
			}
			break;
		case OPT_FORMAT:
			if (wb_opt_format(optarg, &format) < 0)
				return WB_EXIT_BAD_INPUT;
			break;
		case 'h':
			usage(stdout);
			return WB_EXIT_OK;
		default:
			return wb_opt_failed("runs", c, argv);
		}
	}
	if (optind < argc) {
		int64_t run_id;
		if (optind + 1 < argc) {
			wb_errorf("runs: unexpected argument \"%s\": one RUN at a time",
			          argv[optind + 1]);
			return WB_EXIT_BAD_INPUT;
		}
		if (wb_opt_run_id("RUN", argv[optind], &run_id) < 0)
			return WB_EXIT_BAD_INPUT;
		if (filter.layout || filter.inner_mm > 0 || filter.freq_hz > 0) {
			wb_errorf("runs RUN: --wing, --veins and --freq choose runs; RUN is one");
			return WB_EXIT_BAD_INPUT;
		}
		s = wb_cmd_open_store(g, WB_STORE_READONLY, &rc);
		if (!s)
			return rc;
		rc = list_analyses(s, run_id, format);
		wb_store_close(s);
		return rc;
	}

	s = wb_cmd_open_store(g, WB_STORE_READONLY, &rc);
	if (!s)
		return rc;
	rc = WB_EXIT_FAILURE;
	r = wb_store_runs_list(s, &filter, collect, &rows, &e);
	if (r == -ENOMEM)
		wb_error_errno(&e, ENOMEM, NULL);
	if (r < 0) {
		rc = wb_fail(&e);
		goto out;
	}
	for (size_t i = 0; i < rows.n; i++) {
		struct wb_store_analysis_record rec;
		struct row *row = &rows.v[i];

		r = wb_store_analysis_newest(s, row->run.id, true, &rec, &e);
		if (r == -ENOENT)
			continue;
		if (r < 0) {
			rc = wb_fail(&e);
			goto out;
		}
		row->analysis = rec.id;
		row->mean_lift_n = rec.result.mean_lift_n;
		row->ci95_n = rec.result.ci95_n;
		row->lift_per_watt = rec.result.lift_per_watt;
		wb_store_analysis_record_clear(&rec);
	}

	if (format == WB_FORMAT_JSON) {
		rc = print_json(&rows);
		goto out;
	} else if (format == WB_FORMAT_CSV)
		print_csv(&rows);
	else
		print_table(&rows);
	if (fflush(stdout) != 0 || ferror(stdout)) {
		wb_errorf("runs: standard output: %s", strerror(errno ? errno : EIO));
		goto out;
	}
	rc = WB_EXIT_OK;
out:
	for (size_t i = 0; i < rows.n; i++)
		wb_store_run_clear(&rows.v[i].run);
	free(rows.v);
	wb_store_close(s);
	return rc;
}
