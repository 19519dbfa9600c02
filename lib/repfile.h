/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * One repetition's file, in either of the two forms the project knows:
 *
 *  - the CSV exchange format of DESIGN.md: the header exactly
 *    "t_s,sg0,sg1,sg2,sg3,sg4,sg5,v_motor,v_shunt,trigger", then one row a
 *    sample, volts, t_s in seconds from the start at a uniform step;
 *  - the daemon's trace file (lib/trace.h), told by its magic bytes, with
 *    channels of those names.
 *
 * A file recorded at another rate than the rig's goes through libsoxr
 * (very high quality preset) to the rig's rate when it is loaded, each
 * channel held at its first and last values beyond its ends so that no
 * start-up transient enters it (DESIGN.md, analysis step 5); the samples
 * as recorded stay at hand for the tare (step 1).
 */

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "analysis.h"
#include "csv.h"
#include "error.h"
#include "trace.h"

struct wb_rig;

#define WB_REPFILE_CHANNELS 9

/* The most a file's rate may differ from the rate it is brought to, as a
 * factor either way: as much as [daq] oversample allows. */
#define WB_REPFILE_MAX_RATE_RATIO 64

/* The header's names, t_s first, then the channels in their order. */
extern const char *const wb_repfile_header[WB_REPFILE_CHANNELS + 1];

struct wb_repfile {
	double file_rate_hz; /* the rate the file was recorded at, from t_s */
	double rate_hz;      /* the rate of ch[] */
	bool resampled;      /* file_rate_hz differed from rate_hz */
	size_t n;            /* samples a channel */
	/* sg0..sg5, v_motor, v_shunt, trigger: into the table as read, or
	 * into own[] when converted. */
	const double *ch[WB_REPFILE_CHANNELS];
	/* The channels as recorded, file_n samples at file_rate_hz (the same
	 * as ch[] unless resampled): the tare and the saturation count read
	 * these. */
	const double *file_ch[WB_REPFILE_CHANNELS];
	size_t file_n;
	wb_csv *csv;
	wb_trace *trace; /* a trace file's, with its header and SHA-256 */
	double *own[WB_REPFILE_CHANNELS];
};

/* Flags of wb_repfile_load. */
enum {
	/* A trace cut short (a crash while recording) is used up to its last
	 * whole block instead of being refused. */
	WB_REPFILE_ALLOW_TRUNCATED = 1 << 0,
	/* Keep the file's own rate (rate_hz is then ignored). */
	WB_REPFILE_OWN_RATE = 1 << 1,
};

/*
 * Reads path (a CSV file or a trace file, told by its magic bytes) and
 * brings it to rate_hz. Rates within 1e-6 (relative) of each other count
 * as equal, so the printed precision of t_s does not trigger a conversion.
 * Fills *ret (release it with wb_repfile_clear) and returns 0; on failure
 * returns a negative errno, *ret untouched, and fills *ret_err (the file,
 * line, field "column 1 (t_s)" and why; EBADMSG for a bad file, as
 * wb_csv_read_file and wb_trace_open).
 */
int wb_repfile_load(const char *path, double rate_hz, unsigned flags, struct wb_repfile *ret,
                    wb_error *ret_err);

/* The same from a parsed table, named name in errors, which *ret takes
 * over (freed by wb_repfile_clear) on success; on failure it stays the
 * caller's. */
int wb_repfile_from_csv(wb_csv *csv, double rate_hz, unsigned flags, const char *name,
                        struct wb_repfile *ret, wb_error *ret_err);

/* The same from a trace that was read (channels found by name), which *ret
 * takes over on success; on failure it stays the caller's. A trace cut
 * short is refused unless WB_REPFILE_ALLOW_TRUNCATED. */
int wb_repfile_from_trace(wb_trace *tr, double rate_hz, unsigned flags, const char *name,
                          struct wb_repfile *ret, wb_error *ret_err);

void wb_repfile_clear(struct wb_repfile *t);

/*
 * Writes n samples of the nine channels at rate_hz to f in the exchange
 * format, t_s = i / rate_hz; every number so that it reads back to the
 * same double. Returns 0, -EDOM for a non-finite sample, -EIO when f
 * fails.
 */
int wb_repfile_write(FILE *f, double rate_hz, const double *const ch[WB_REPFILE_CHANNELS],
                     size_t n);

/* Loads repetition i into *ret: 0, or a negative errno with *ret_err
 * filled. Called from the loader's threads, for different i at once. */
typedef int (*wb_repfile_load_fn)(size_t i, struct wb_repfile *ret, wb_error *ret_err, void *user);

/* Takes repetition i (and owns it: clears it when done); 0 to go on, or a
 * negative errno with *ret_err filled to stop. Called in order, 0 to
 * n - 1, in the calling thread. */
typedef int (*wb_repfile_take_fn)(size_t i, struct wb_repfile *t, wb_error *ret_err, void *user);

/*
 * Loads n repetitions with load, up to `threads` threads (1..8) reading and
 * parsing a few files ahead, and hands each to take in order. Stops at the
 * first repetition, in order, that fails to load or that take refuses;
 * returns that negative errno (*ret_err says why), or 0 when every one
 * went through.
 */
int wb_repfile_load_all(size_t n, unsigned threads, wb_repfile_load_fn load,
                        wb_repfile_take_fn take, void *user, wb_error *ret_err);

/* The repetition as the analysis takes it: t's channels, not copied (valid
 * while t is), and, when resampled, its gauges as recorded for the tare. */
struct wb_rep wb_repfile_rep(const struct wb_repfile *t);

/*
 * The header of the trace file of a repetition recorded on rig: its nine
 * channels as wb_repfile_header names them, in volts ("V"), with the rig's
 * DAQ channel numbers, written into ret_chans; rate_hz the trace's rate,
 * oversampling the rig's factor, the calibration's serial and the SHA-256
 * of its file, and the run's parameters (JSON text, kept as it is). The
 * texts are not copied: ret_info points at them and at ret_chans, so they
 * must outlive it. What import and the daemon's recorder write.
 */
void wb_repfile_trace_info(const struct wb_rig *rig, double rate_hz, uint32_t oversampling,
                           const char *cal_serial, const uint8_t cal_sha256[WB_SHA256_DIGEST_SIZE],
                           const char *params_json,
                           struct wb_trace_channel ret_chans[WB_REPFILE_CHANNELS],
                           struct wb_trace_info *ret_info);
