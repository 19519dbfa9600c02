/* SPDX-License-Identifier: GPL-3.0-or-later */
/* What analyse and replay print: the results table and the lift trace. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <jansson.h>

#include "analysis.h"
#include "commands.h"
#include "csv.h"

/* Writes the trace to a temporary file beside path, then renames it: a
 * failure leaves no half-written file. */
int wb_report_trace(const char *path, const double *x, size_t n)
{
	char tmp[4096], buf[WB_CSV_DOUBLE_MAX];
	FILE *f;
	int fd;

	if (snprintf(tmp, sizeof(tmp), "%s.XXXXXX", path) >= (int)sizeof(tmp))
		return -ENAMETOOLONG;
	fd = mkstemp(tmp);
	if (fd < 0)
		return -errno;
	/* mkstemp makes it 0600; the trace is an ordinary output file. */
	mode_t mask = umask(0);
	umask(mask);
	(void)fchmod(fd, 0666 & ~mask);
	f = fdopen(fd, "w");
	if (!f) {
		close(fd);
		unlink(tmp);
		return -errno;
	}
	fputs("lift_n\n", f);
	for (size_t i = 0; i < n; i++) {
		wb_csv_format_double(x[i], buf, sizeof(buf));
		fputs(buf, f);
		fputc('\n', f);
	}
	if (ferror(f) | fclose(f) || rename(tmp, path) < 0) {
		int e = errno ? errno : EIO;
		unlink(tmp);
		return -e;
	}
	return 0;
}

void wb_report_table(const struct wb_result *r, const struct wb_filter_settings *fs,
                     const char *const *files, const size_t *saturated, const double *file_rate)
{
	int dof = (int)r->reps - 1;

	printf("run           %zu repetitions, %zu whole cycles of %zu samples at %g Hz\n",
	       r->reps, r->cycles, r->samples_per_cycle, r->freq_hz);
	printf("filter        Chebyshev II, order %u, %g dB from %g Hz", r->order, r->atten_db,
	       r->stopband_hz);
	if (!(fs->cutoff_hz > 0))
		printf(" (%g x f)", fs->cutoff_mult);
	printf(", zero-phase, cycle-locked, at %g Hz\n\n", r->ensemble_rate_hz);
	if (isfinite(r->ci95_n))
		printf("mean lift          %12.6f N   +- %.6f N (95 %%, Student t, %d dof)\n",
		       r->mean_lift_n, r->ci95_n, dof);
	else
		printf("mean lift          %12.6f N   (one repetition: no interval)\n", r->mean_lift_n);
	printf("peak lift          %12.6f N\n", r->peak_lift_n);
	printf("min lift           %12.6f N\n", r->min_lift_n);
	if (isfinite(r->rep_sd_n))
		printf("repetition sd      %12.6f N\n", r->rep_sd_n);
	printf("mean power         %12.6f W\n", r->mean_power_w);
	printf("energy per cycle   %12.6f J\n", r->energy_per_cycle_j);
	printf("lift per watt      %12.6f N/W\n", r->lift_per_watt);
	printf("power loading      %12.6f g/W\n\n", r->power_loading_g_per_w);
	printf("%3s  %-24s %12s %7s %10s %10s %9s\n", "#", "file", "mean lift N", "cycles",
	       "freq Hz", "file Hz", "saturated");
	for (size_t i = 0; i < r->reps; i++) {
		const char *base = strrchr(files[i], '/');
		printf("%3zu  %-24s %12.6f %7zu %10.4f %10g %9zu\n", i + 1, base ? base + 1 : files[i],
		       r->rep_mean_lift_n[i], r->rep[i].cycles, r->rep[i].freq_hz,
		       file_rate ? file_rate[i] : (double)NAN, saturated ? saturated[i] : 0);
	}
}


int wb_filter_opts_set(struct wb_filter_opts *o, const char *opt, const char *arg)
{
	if (strcmp(opt, "--order") == 0)
		return wb_opt_unsigned(opt, arg, &o->order);
	if (strcmp(opt, "--atten") == 0)
		return wb_opt_double(opt, arg, &o->atten_db);
	if (strcmp(opt, "--cutoff-mult") == 0)
		return wb_opt_double(opt, arg, &o->cutoff_mult);
	return wb_opt_double(opt, arg, &o->cutoff_hz);
}

int wb_filter_opts_apply(const char *cmd, const struct wb_filter_opts *o,
                         struct wb_filter_settings *fs)
{
	if (o->cutoff_mult != 0 && o->cutoff_hz != 0) {
		wb_error("%s: --cutoff-mult and --cutoff-hz exclude each other", cmd);
		return -EINVAL;
	}
	if ((o->cutoff_mult != 0 && !(o->cutoff_mult > 0)) ||
	    (o->cutoff_hz != 0 && !(o->cutoff_hz > 0)) || (o->atten_db != 0 && !(o->atten_db > 0))) {
		wb_error("%s: --atten, --cutoff-mult and --cutoff-hz must be above 0", cmd);
		return -EINVAL;
	}
	if (o->order)
		fs->order = o->order;
	if (o->atten_db > 0)
		fs->atten_db = o->atten_db;
	if (o->cutoff_mult > 0) {
		fs->cutoff_mult = o->cutoff_mult;
		fs->cutoff_hz = 0;
	}
	if (o->cutoff_hz > 0)
		fs->cutoff_hz = o->cutoff_hz;
	return 0;
}

void wb_report_csv_number(double x)
{
	char buf[WB_CSV_DOUBLE_MAX];

	if (wb_csv_format_double(x, buf, sizeof(buf)) > 0)
		fputs(buf, stdout);
}

json_t *wb_report_json_real(double x)
{
	return isfinite(x) ? json_real(x) : json_null();
}

void wb_report_pm(double value, double ci95, char *buf, size_t size)
{
	int decimals = ci95 > 0 ? 1 - (int)floor(log10(ci95)) : 0;

	decimals = decimals < 0 ? 0 : decimals > 15 ? 15 : decimals;
	snprintf(buf, size, "%.*f +- %.*f", decimals, value, decimals, ci95);
}

int wb_opt_format(const char *arg, enum wb_format *ret_format)
{
	static const char *const names[] = { "table", "csv", "json" };

	for (int i = 0; i < 3; i++)
		if (strcmp(arg, names[i]) == 0) {
			*ret_format = (enum wb_format)i;
			return 0;
		}
	wb_error("--format: expected table, csv or json, got \"%s\"", arg);
	return -EINVAL;
}
