/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * libFuzzer target over the ATI calibration reader (lib/atical.c): any
 * bytes must give a calibration or an error with a place and a message,
 * never a crash, a leak or a read past the buffer. What it parses is
 * checked against itself: every matrix value and rated load finite, the
 * loads positive, the strings there, C·0 = 0, one sample and the array
 * form agreeing, a tool transform and the saturation count working on it;
 * the error, when there is one, well formed.
 *
 * Built without -fsanitize=fuzzer it is linked with replay.c, whose main()
 * replays the files or folders named on its command line: the seed
 * corpus as a regression test.
 */
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "atical.h"
#include "fuzz-check.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static void check_error(const wb_error *err, int e)
{
	static const int codes[] = { EBADMSG, ERANGE, ENOMEM };

	fuzz_check_error(err, e, "fuzz.cal", codes, 3);
	if (err->code == ERANGE && err->line != 0)
		abort();
}

static void check_cal(wb_atical *cal, unsigned index)
{
	const wb_atical_info *in = wb_atical_get_info(cal);
	double c[6][6], b[6][6], rated[6];

	if (!in->serial || !in->body_style || !in->family || !in->file_version ||
	    !in->part_number || !in->cal_date || !in->force_units || !in->torque_units ||
	    !in->dist_units || !in->angle_units)
		abort();
	if (in->index != index || in->calibrations <= index)
		abort();
	if (!(in->user_axis_worst >= 0 && in->user_axis_worst <= 1) ||
	    (!in->user_axis_checked && in->user_axis_worst != 0))
		abort();
	wb_atical_matrix(cal, c);
	wb_atical_basic_matrix(cal, b);
	wb_atical_rated(cal, rated);
	for (int a = 0; a < 6; a++) {
		if (!isfinite(rated[a]) || !(rated[a] > 0))
			abort();
		for (int g = 0; g < 6; g++)
			if (!isfinite(c[a][g]) || !isfinite(b[a][g]))
				abort();
	}

	const double zero[6] = { 0 };
	double ft[6];
	wb_atical_apply(cal, zero, NULL, ft);
	for (int a = 0; a < 6; a++)
		if (ft[a] != 0)
			abort();

	/* one sample against the array form, over three samples */
	double v[6][3], out[6][3];
	for (int g = 0; g < 6; g++)
		for (int i = 0; i < 3; i++)
			v[g][i] = (g + 1) * 0.25 * (i - 1);
	const double *gv[6] = { v[0], v[1], v[2], v[3], v[4], v[5] };
	double *ov[6] = { out[0], out[1], out[2], out[3], out[4], out[5] };
	if (wb_atical_apply_array(cal, gv, 3, NULL, ov) != 0)
		abort();
	for (int i = 0; i < 3; i++) {
		double s[6];
		for (int g = 0; g < 6; g++)
			s[g] = v[g][i];
		wb_atical_apply(cal, s, NULL, ft);
		/* the same sum in the same order; a tolerance all the same, for
		 * compilers that contract one form into fused multiply-adds */
		for (int a = 0; a < 6; a++) {
			double size = 0;
			for (int g = 0; g < 6; g++)
				size += fabs(c[a][g] * s[g]);
			if (isfinite(size) && !(fabs(ft[a] - out[a][i]) <= 1e-12 * size))
				abort();
		}
	}

	wb_atical_saturation sat;
	if (wb_atical_saturation_count(cal, gv, 3, NULL, -10, 10, &sat) != 0 || sat.samples > 3 ||
	    sat.rail > sat.samples || sat.overload > sat.samples)
		abort();

	wb_atical_transform t = { { 1, -2, 3 }, { 10, 20, 30 } };
	int r = wb_atical_set_tool_transform(cal, &t);
	if (r != 0 && r != -EINVAL)
		abort();
	if (wb_atical_set_tool_transform(cal, NULL) != 0)
		abort();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	for (unsigned index = 0; index < 2; index++) {
		wb_error err;
		memset(&err, 0, sizeof(err));
		errno = 0;
		wb_atical *cal = wb_atical_parse(data, size, index, "fuzz.cal", &err);
		if (!cal) {
			check_error(&err, errno);
			continue;
		}
		check_cal(cal, index);
		if (wb_atical_free(cal))
			abort();
	}
	return 0;
}
