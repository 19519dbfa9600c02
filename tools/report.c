/* SPDX-License-Identifier: GPL-3.0-or-later */
/* What analyse and replay print: the results table, the lift trace, JSON. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "atomicfile.h"
#include "commands.h"
#include "json.h"
#include "number.h"
#include "result.h"

int wb_report_trace(const char *path, const struct wb_result *r)
{
	size_t m = r->samples_per_cycle, n = r->cycles * m;
	char buf[3][WB_NUMBER_MAX];
	wb_atomic_file *f;
	wb_error e;
	FILE *out;

	f = wb_atomic_file_open(path, 0, &e);
	if (!f)
		return wb_fail(&e);
	out = wb_atomic_file_stream(f);
	fputs("phase,t_s,lift_n\n", out);
	for (size_t i = 0; i < n; i++) {
		/* The analysis refuses what is not finite: never reached. */
		if (wb_number_format((double)i / (double)m, buf[0], sizeof(buf[0])) < 0 ||
		    wb_number_format((double)i / r->ensemble_rate_hz, buf[1], sizeof(buf[1])) < 0 ||
		    wb_number_format(r->lift_n[i], buf[2], sizeof(buf[2])) < 0) {
			wb_atomic_file_abort(f);
			wb_errorf("%s: lift sample %zu is not a finite number", path, i + 1);
			return WB_EXIT_FAILURE;
		}
		fprintf(out, "%s,%s,%s\n", buf[0], buf[1], buf[2]);
	}
	if (wb_atomic_file_commit(f, &e) < 0)
		return wb_fail(&e);
	return WB_EXIT_OK;
}

void wb_report_table(const struct wb_result *r, const struct wb_filter_settings *fs,
                     const char *const *files, const double *file_rate)
{
	int dof = (int)r->reps - 1;

	printf("run           %zu repetition%s, %zu whole cycle%s of %zu samples at %g Hz\n",
	       r->reps, r->reps == 1 ? "" : "s", r->cycles, r->cycles == 1 ? "" : "s",
	       r->samples_per_cycle, r->freq_hz);
	printf("filter        Chebyshev II, order %u, %g dB from %g Hz", r->order, r->atten_db,
	       r->stopband_hz);
	if (!(fs->cutoff_hz > 0))
		printf(" (%g x f)", fs->cutoff_mult);
	printf(", zero-phase, cycle-locked, at %g Hz\n\n", r->ensemble_rate_hz);
	if (isfinite(r->ci95_n))
		printf("mean lift          %12.6f N   +- %.6f N (95 %%, Student t, %d dof)\n",
		       r->mean_lift_n, r->ci95_n, dof);
	else
		printf("mean lift          %12.6f N   (one repetition: no interval)\n",
		       r->mean_lift_n);
	printf("peak lift          %12.6f N\n", r->peak_lift_n);
	printf("min lift           %12.6f N\n", r->min_lift_n);
	if (isfinite(r->rep_sd_n))
		printf("repetition sd      %12.6f N\n", r->rep_sd_n);
	printf("mean power         %12.6f W\n", r->mean_power_w);
	printf("energy per cycle   %12.6f J\n", r->energy_per_cycle_j);
	printf("lift per watt      %12.6f N/W\n", r->lift_per_watt);
	printf("power loading      %12.6f g/W\n", r->power_loading_g_per_w);
	if (!r->rep)
		return;
	putchar('\n');
	printf("%3s  %-24s %12s %7s %10s %10s %9s\n", "#", "file", "mean lift N", "cycles",
	       "freq Hz", "file Hz", "saturated");
	for (size_t i = 0; i < r->reps; i++) {
		const char *base = strrchr(files[i], '/');
		printf("%3zu  %-24s %12.6f %7zu %10.4f %10g %9zu\n", i + 1,
		       base ? base + 1 : files[i], r->rep_mean_lift_n[i], r->rep[i].cycles,
		       r->rep[i].freq_hz, file_rate[i], r->rep[i].saturated_samples);
	}
}

int wb_report_json(const json_t *j)
{
	if (!j) {
		wb_errorf("cannot make the JSON document: %s", strerror(ENOMEM));
		return WB_EXIT_FAILURE;
	}
	if (wb_json_write(stdout, j, WB_JSON_PRETTY) < 0 || fflush(stdout) != 0) {
		wb_errorf("standard output: %s", strerror(errno ? errno : EIO));
		return WB_EXIT_FAILURE;
	}
	return WB_EXIT_OK;
}

void wb_report_csv_number(double x)
{
	char buf[WB_NUMBER_MAX];

	if (wb_number_format(x, buf, sizeof(buf)) > 0)
		fputs(buf, stdout);
}

int wb_report_decimals(const double *values, const double *ci95, size_t n)
{
	double ci = HUGE_VAL, top = 0;
	int d;

	for (size_t i = 0; i < n; i++) {
		if (ci95 && isfinite(ci95[i]) && ci95[i] > 0 && ci95[i] < ci)
			ci = ci95[i];
		if (isfinite(values[i]) && fabs(values[i]) > top)
			top = fabs(values[i]);
	}
	if (isfinite(ci))
		d = 1 - (int)floor(log10(ci));
	else if (top > 0)
		d = 3 - (int)floor(log10(top));
	else
		d = 0;
	return d < 0 ? 0 : d > 12 ? 12 : d;
}

void wb_report_pm(double value, double ci95, int decimals, char *buf, size_t size)
{
	if (isfinite(ci95))
		snprintf(buf, size, "%.*f +- %.*f", decimals, value, decimals, ci95);
	else
		snprintf(buf, size, "%.*f", decimals, value);
}

const char *wb_report_safe(const char *s, char *buf, size_t size)
{
	const unsigned char *p = (const unsigned char *)s;
	size_t len = 0;

	if (!s)
		return NULL;
	for (; *p && len + 7 < size; p++) {
		/* C0 controls and DEL as \xNN; the C1 controls (U+0080..U+009F,
		 * which some terminals take as escapes) as \uNNNN. */
		if (*p < 0x20 || *p == 0x7f)
			len += (size_t)snprintf(buf + len, size - len, "\\x%02x", *p);
		else if (*p == 0xc2 && p[1] >= 0x80 && p[1] <= 0x9f)
			len += (size_t)snprintf(buf + len, size - len, "\\u%04x", *++p);
		else
			buf[len++] = (char)*p;
	}
	buf[len] = '\0';
	return buf;
}
