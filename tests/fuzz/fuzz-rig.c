/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * libFuzzer target over the rig file reader (lib/rig.c, through inih):
 * any bytes must give a rig or an error with a place and a message, never
 * a crash, a leak or a read past the buffer. A rig that is read is checked
 * against rig.h's promises: every value in its range, the nine channels
 * distinct, cutoff_mult and cutoff_hz not both, the text kept verbatim, the
 * calibration resolved when given. An error must name a line of the input
 * (or none) and carry no control bytes in its key.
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

#include "fuzz-check.h"
#include "rig.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static void check_range(double x, double lo, double hi, int lo_open)
{
	if (!isfinite(x) || x > hi || (lo_open ? !(x > lo) : !(x >= lo)))
		abort();
}

static void check_rig(const wb_rig *r, const uint8_t *data, size_t size)
{
	if (r->text_len != size || (size && memcmp(r->text, data, size) != 0) ||
	    r->text[size] != '\0')
		abort();
	if (strcmp(r->path, "fuzz/rig.ini") != 0 || strcmp(r->dir, "fuzz") != 0)
		abort();
	if (!wb_rig_source_name(r->daq.source) || !r->daq.device || !*r->daq.device)
		abort();
	if (r->daq.subdevice > 255 || r->daq.oversample < 1 || r->daq.oversample > 64)
		abort();
	check_range(r->daq.rate_hz, 0, 1e6, 1);
	check_range(r->daq.rate_hz * r->daq.oversample, 0, 1e6, 1);
	check_range(r->daq.range_v, 0, 100, 1);

	unsigned ch[9];
	memcpy(ch, r->channels.gauges, sizeof(r->channels.gauges));
	ch[6] = r->channels.motor_voltage;
	ch[7] = r->channels.shunt;
	ch[8] = r->channels.trigger;
	unsigned wired = 0;
	for (int i = 0; i < 9; i++) {
		/* only a gauge may be not wired, and not all six */
		if (ch[i] == WB_RIG_CHANNEL_NONE && i < 6)
			continue;
		wired += i < 6;
		if (ch[i] > 255)
			abort();
		for (int j = 0; j < i; j++)
			if (ch[i] == ch[j])
				abort();
	}

	if (wired == 0 || !wb_rig_aref_name(r->daq.aref) || !wb_rig_drive_name(r->motor.drive))
		abort();

	if (!r->sensor.calibration != !r->sensor.calibration_path)
		abort();
	if (r->sensor.calibration &&
	    (!*r->sensor.calibration || (r->sensor.calibration[0] != '/' &&
	                                 strncmp(r->sensor.calibration_path, "fuzz/", 5) != 0)))
		abort();
	if (r->sensor.calibration_index > 63 || !wb_rig_axis_name(r->sensor.lift_axis) ||
	    (r->sensor.lift_sign != 1 && r->sensor.lift_sign != -1))
		abort();
	check_range(r->sensor.tool_dx_mm, -1000, 1000, 0);
	check_range(r->sensor.tool_dy_mm, -1000, 1000, 0);
	check_range(r->sensor.tool_dz_mm, -1000, 1000, 0);
	check_range(r->sensor.tool_rx_deg, -360, 360, 0);
	check_range(r->sensor.tool_ry_deg, -360, 360, 0);
	check_range(r->sensor.tool_rz_deg, -360, 360, 0);
	check_range(r->power.shunt_ohm, 0, 1e6, 1);
	check_range(r->power.shunt_gain, 0, 1e6, 1);
	if (!(fabs(r->trigger.threshold_v) < r->daq.range_v))
		abort();
	check_range(r->trigger.hysteresis_v, 0, 100, 0);
	if (!(r->trigger.threshold_v - r->trigger.hysteresis_v > -r->daq.range_v))
		abort();
	check_range(r->run.tare_s, 0, 60, 1);
	if (!(r->run.tare_s * r->daq.rate_hz >= 1))
		abort();
	check_range(r->run.settle_s, 0, 600, 0);
	check_range(r->run.measure_s, 0, 3600, 1);
	if (r->run.repetitions < 1 || r->run.repetitions > 1000)
		abort();
	if (r->filter.order < 1 || r->filter.order > 16)
		abort();
	check_range(r->filter.atten_db, 0, 200, 1);
	/* exactly one of the two */
	if ((r->filter.cutoff_mult > 0) == (r->filter.cutoff_hz > 0))
		abort();
	if (r->filter.cutoff_hz > 0 && !(r->filter.cutoff_hz < r->daq.rate_hz / 2))
		abort();
	if (r->filter.cutoff_mult > 0)
		check_range(r->filter.cutoff_mult, 0, 1000, 1);
	if (r->motor.drive_subdevice > 255 || r->motor.drive_channel > 255 ||
	    (r->motor.drive == WB_RIG_DRIVE_COMEDI && r->motor.drive_subdevice == r->daq.subdevice))
		abort();
	check_range(r->motor.volts_per_hz, 0, 100, 1);
	check_range(r->motor.max_v, 0, 100, 1);

	long line = wb_rig_key_line(r, "run.tare_s");
	if (line < 0)
		abort();
	(void)wb_rig_require_source(r, NULL);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	static const int codes[] = { EBADMSG, ENOMEM };
	wb_error err;
	wb_rig *r;

	memset(&err, 0, sizeof(err));
	errno = 0;
	r = wb_rig_parse(data, size, "fuzz/rig.ini", &err);
	if (r) {
		check_rig(r, data, size);
		wb_rig_free(r);
		return 0;
	}

	size_t lines = 1;
	for (size_t i = 0; i < size; i++)
		lines += data[i] == '\n';
	fuzz_check_error(&err, errno, "fuzz/rig.ini", codes, 2);
	if (err.line > lines)
		abort();
	return 0;
}
