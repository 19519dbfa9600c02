/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * A source of frames: what the daemon's acquisition thread reads. Three
 * implement it: a Comedi device (the DAQ card, lib/source-comedi.c), the
 * simulated rig (lib/source-sim.c: demo, tests, a lab without hardware)
 * and the replay of a stored trace (lib/source-replay.c).
 *
 * A frame is the nine channels of lib/repfile.h in their order (sg0..sg5,
 * v_motor, v_shunt, trigger), raw volts, frames interleaved
 * (frames[i * 9 + c]), at the source's rate, which is the rig's daq.rate_hz
 * exactly: a source that oversamples decimates before it hands frames on,
 * and one that cannot give the rate exactly refuses to start.
 *
 * Life: made once by its constructor from the rig; then, for each
 * repetition, start .. read* .. stop. Between a stop and the next start
 * (never while started) the main loop may prepare() it for a run.
 *
 * Threads: the constructor, prepare, start, stop and free are called from
 * the daemon's main loop; read from its acquisition thread only, between
 * start and stop; set_drive from the main loop at any time (a source makes
 * it safe against a concurrent read: an atomic the reader picks up). read
 * never allocates and never waits on anything the main loop holds, so the
 * acquisition thread only ever waits for the device (or, for the simulated
 * rig and a replay, for the clock).
 */

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <sys/types.h>

#include "error.h"

struct wb_rig;

#define WB_SOURCE_CHANNELS 9

typedef struct wb_source wb_source;

/* What a source is, once made. */
struct wb_source_info {
	const char *kind; /* "comedi", "sim", "replay" */
	double rate_hz;   /* of the frames handed on, exactly */
	double rail_lo_v; /* the ADC's range, for saturation */
	double rail_hi_v;
	bool has_drive; /* the motor can be driven (set_drive) */
};

/* What a run asks of the stand: what the simulated rig builds its
 * mechanism and wing from; a real device ignores it. */
struct wb_source_run {
	const char *wing; /* layout, "Wing8235" */
	double inner_mm, outer_mm;
	double mass_g; /* NaN: not weighed */
	double amplitude_deg;
	double k;
	uint64_t seed; /* the simulated rig's noise; 0: from the clock */
};

/* The operations each source provides. */
struct wb_source_ops {
	/* Between repetitions: builds what the run needs (the simulated
	 * rig's mechanism for its swing and k). NULL: nothing to do. 0 or a
	 * negative errno with *ret_err filled (bad input: a swing and k no
	 * crank-rocker gives). */
	int (*prepare)(wb_source *s, const struct wb_source_run *run, wb_error *ret_err);
	/* Begins acquiring: frame 0 is the first after this; the drive is
	 * 0 V. 0 or a negative errno with *ret_err filled (a rate the device
	 * would round is refused, naming both rates). */
	int (*start)(wb_source *s, wb_error *ret_err);
	/*
	 * Up to max frames into frames: those there are, or when there are
	 * none, those that come in a period (WB_SOURCE_PERIOD_S of frames,
	 * 100 ms: frames come in blocks, a reader wakes ten times a second,
	 * not at each of a card's interrupts), waiting at
	 * most timeout_ms. Returns how many (0 when the time ran out), with
	 * *ret_first_index the index of the first since start; or -EPIPE for
	 * an overrun (frames were lost: the repetition is failed, never
	 * patched), -ENODATA when a replay has ended, another negative errno
	 * for a device error. Never blocks longer than timeout_ms.
	 */
	ssize_t (*read)(wb_source *s, double *frames, size_t max, int timeout_ms,
	                uint64_t *ret_first_index);
	/* Ends acquiring (comedi_cancel); frames not read are dropped; the
	 * drive goes to 0 V. */
	int (*stop)(wb_source *s);
	/* Sets the motor's drive voltage (0: off), clamped to the rig's
	 * [motor] max_v. -ENOTSUP without a drive. */
	int (*set_drive)(wb_source *s, double volts, wb_error *ret_err);
	void (*free)(wb_source *s);
};

/* Every source begins with this. */
struct wb_source {
	const struct wb_source_ops *ops;
	struct wb_source_info info;
	int wake_fd; /* wb_source_wake()'s eventfd, made by wb_source_new() */
};

/*
 * The source the rig's [daq] source names, made from the rig (which must
 * outlive it): comedi (device, subdevice, channels, range, oversample,
 * [motor]), sim (the simulated rig at the rig's rate, its calibration the
 * rig's sensor.calibration inverted, so the analysis's own path reads it
 * back), replay (the trace file [daq] device names, delivered as it was
 * recorded). speed: how much faster than real time a sim or replay source
 * runs (1: real time; 0: as fast as it can); a Comedi source refuses any
 * other than 1. NULL with errno set and *ret_err filled: no source given
 * (wb_rig_require_source()), a missing device, a trace that will not open.
 */
wb_source *wb_source_new(const struct wb_rig *rig, double speed, wb_error *ret_err);

wb_source *wb_source_free(wb_source *s);

/* The calls, for a caller that does not want the ops table. */
int wb_source_prepare(wb_source *s, const struct wb_source_run *run, wb_error *ret_err);
int wb_source_start(wb_source *s, wb_error *ret_err);
ssize_t wb_source_read(wb_source *s, double *frames, size_t max, int timeout_ms,
                       uint64_t *ret_first_index);
int wb_source_stop(wb_source *s);
/* From another thread: a read waiting for frames returns now, with those
 * it has (0 when none); so does the next one, if none waits. For a
 * reader's stop flag to be seen at once (a stop never waits for a
 * period). */
void wb_source_wake(wb_source *s);
int wb_source_set_drive(wb_source *s, double volts, wb_error *ret_err);
const struct wb_source_info *wb_source_get_info(const wb_source *s);

/*
 * The simulated rig's noise-free truth, for the tests and the demo, which
 * check the whole chain against it: before a start, from which frame of
 * the repetition it counts (the start of the measurement window, say;
 * 0: all); after the stop, the mean lift and power over the whole crank
 * cycles from the first trigger edge at or after that frame to the last
 * (wb_simrig_truth()). -ENOTSUP for another source, -ENODATA without a
 * whole cycle. Main loop only.
 */
struct wb_source_truth {
	double mean_lift_n;
	double mean_power_w;
	double crank_hz;
	size_t cycles;
};
int wb_source_sim_truth_from(wb_source *s, uint64_t from_index);
int wb_source_sim_truth(wb_source *s, struct wb_source_truth *ret);
