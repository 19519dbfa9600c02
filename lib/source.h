/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * A source of frames: what the daemon's acquisition thread reads. Three
 * implement it: a Comedi device (the DAQ card), the simulated rig (demo,
 * tests, a lab without hardware) and the replay of a stored trace.
 *
 * A frame is the nine channels of lib/repfile.h in their order (sg0..sg5,
 * v_motor, v_shunt, trigger), raw volts, frames interleaved
 * (frames[i * 9 + c]), at the source's rate, which is the rig's daq.rate_hz
 * exactly: a source that oversamples decimates before it hands frames on,
 * and one that cannot give the rate exactly refuses to start.
 *
 * Threads: open, start, stop, set_drive and free are called from the
 * daemon's main loop; read from its acquisition thread only. read never
 * allocates and never waits on anything the main loop holds, so the
 * acquisition thread only ever waits for the device.
 *
 * This is the interface as the library is shaped for the daemon; the
 * sources themselves come with the daemon.
 */

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <sys/types.h>

#include "error.h"

#define WB_SOURCE_CHANNELS 9

typedef struct wb_source wb_source;

/* What a source is, once open. */
struct wb_source_info {
	const char *kind; /* "comedi", "sim", "replay" */
	double rate_hz;   /* of the frames handed on, exactly */
	double rail_lo_v; /* the ADC's range, for saturation */
	double rail_hi_v;
	bool has_drive; /* the motor can be driven (set_drive) */
};

/* The operations each source provides. */
struct wb_source_ops {
	/* Begins acquiring: frame 0 is the first after this. 0 or a negative
	 * errno with *ret_err filled (a rate the device would round is
	 * refused, naming both rates). */
	int (*start)(wb_source *s, wb_error *ret_err);
	/*
	 * Up to max frames into frames, waiting at most timeout_ms for the
	 * first. Returns how many (0 when the time ran out), with
	 * *ret_first_index the index of the first since start; or -EPIPE for
	 * an overrun (frames were lost: the repetition is failed, never
	 * patched), -ENODATA when a replay has ended, another negative errno
	 * for a device error.
	 */
	ssize_t (*read)(wb_source *s, double *frames, size_t max, int timeout_ms,
	                uint64_t *ret_first_index);
	/* Ends acquiring (comedi_cancel); frames not read are dropped. */
	int (*stop)(wb_source *s);
	/* Sets the motor's drive voltage (0: off). -ENOTSUP without a drive. */
	int (*set_drive)(wb_source *s, double volts, wb_error *ret_err);
	void (*free)(wb_source *s);
};

/* Every source begins with this. */
struct wb_source {
	const struct wb_source_ops *ops;
	struct wb_source_info info;
};
