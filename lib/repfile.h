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
 * (very high quality preset) to the rig's rate when it is loaded.
 */

#include <stdbool.h>
#include <stddef.h>
#include <stdio.h>

#include "analysis.h"
#include "csv.h"
#include "trace.h"

#define WB_REPFILE_CHANNELS 9

/* The header's names, t_s first, then the channels in their order. */
extern const char *const wb_repfile_header[WB_REPFILE_CHANNELS + 1];

struct wb_repfile {
	double file_rate_hz;  /* the rate the file was recorded at, from t_s */
	double rate_hz;       /* the rate of ch[] */
	bool resampled;       /* file_rate_hz differed from rate_hz */
	size_t n;             /* samples a channel */
	/* sg0..sg5, v_motor, v_shunt, trigger: into the table as read, or
	 * into own[] when converted. */
	const double *ch[WB_REPFILE_CHANNELS];
	wb_csv *csv;
	wb_trace *trace;      /* a trace file's, with its header and SHA-256 */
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
 * Reads path and brings it to rate_hz. Rates within 1e-6 (relative) of each
 * other count as equal, so the printed precision of t_s does not trigger a
 * conversion. Fills *ret (release it with wb_repfile_clear) and returns 0;
 * on failure returns a negative errno, *ret untouched, and fills *ret_err
 * (line, column, message: -EBADMSG for a bad file, as wb_csv_read_file).
 */
int wb_repfile_load(const char *path, double rate_hz, unsigned flags, struct wb_repfile *ret,
                    wb_csv_error *ret_err);

/* The same from a parsed table, which *ret takes over (freed by
 * wb_repfile_clear) on success; on failure it stays the caller's. */
int wb_repfile_from_csv(wb_csv *csv, double rate_hz, struct wb_repfile *ret,
                         wb_csv_error *ret_err);

void wb_repfile_clear(struct wb_repfile *t);

/*
 * Writes n samples of the nine channels at rate_hz to f in the exchange
 * format, t_s = i / rate_hz; every number so that it reads back to the
 * same double. Returns 0, -EDOM for a non-finite sample, -EIO when f
 * fails.
 */
int wb_repfile_write(FILE *f, double rate_hz, const double *const ch[WB_REPFILE_CHANNELS],
                      size_t n);

/*
 * Loads n files (as wb_repfile_load) with up to `threads` threads reading
 * and parsing ahead, and hands each to fn in order, 0 to n - 1, in the
 * calling thread; fn owns the trace it is given (clear it when done).
 * Stops at the first file, in order, that fails to load (*ret_failed is its
 * index, *ret_err says why) or for which fn returns non-zero; returns that
 * negative errno or fn's value, or 0 when every file went through.
 */
int wb_repfile_load_all(const char *const *paths, size_t n, double rate_hz, unsigned flags,
                        unsigned threads,
                         int (*fn)(size_t i, struct wb_repfile *t, void *user), void *user,
                         size_t *ret_failed, wb_csv_error *ret_err);

/* The repetition as the analysis takes it: t's channels, not copied (valid
 * while t is). */
struct wb_rep wb_repfile_rep(const struct wb_repfile *t);
