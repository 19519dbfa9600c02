/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * The parts of the Comedi source (lib/source-comedi.c) that need no
 * device, so that tests/test-source-comedi.c can drive them with made-up
 * bytes and commands: the scan period, the check of what the driver made
 * of the command, the bytes of whole scans turned into frames (a read
 * that ends inside a scan, even inside a sample, is carried over by the
 * caller), and the decimation of an oversampled acquisition. Inside lib/
 * only.
 */

#include <comedilib.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "error.h"
#include "source.h"

/*
 * The command's scan period for rate_hz: whole nanoseconds, as a Comedi
 * timer counts them, exactly (1e9 / *ret_ns == rate_hz). -EDOM for a rate
 * that has none (3000 Hz: 333333.33 ns), -ERANGE for one outside
 * 1 ns .. UINT_MAX ns.
 */
int wb_comedi_period_ns(double rate_hz, unsigned *ret_ns);

/*
 * What comedi_command_test() gave back (got, after as many passes as it
 * took; test_ret its last result) against the command asked for (want).
 * 0 when got is want's timing exactly (a convert timer the driver raised
 * to its minimum is fine: only the scan period sets the rate). Else
 * -EINVAL with *ret_err: a scan period the driver changed (naming both
 * rates, at the rig file's daq.rate_hz line: rig_path, rate_line; what
 * names the device), trigger sources it does not offer, or another
 * refusal. mult > 1: the acquisition rate is daq.rate_hz times it (the
 * message says so).
 */
int wb_comedi_check_command(const comedi_cmd *want, const comedi_cmd *got, int test_ret,
                            const char *what, const char *rig_path, size_t rate_line, unsigned mult,
                            wb_error *ret_err);

/* How the samples of one scan become one frame. */
struct wb_comedi_scan {
	unsigned n;          /* samples a scan: the wired channels, 1..9 */
	size_t sample_bytes; /* sizeof(sampl_t) or, with SDF_LSAMPL, sizeof(lsampl_t) */
	/* Per sample of the scan: */
	unsigned column[WB_SOURCE_CHANNELS]; /* its frame column, 0..8 */
	lsampl_t maxdata[WB_SOURCE_CHANNELS];
	comedi_polynomial_t poly[WB_SOURCE_CHANNELS]; /* counts to volts */
	double rail_lo_v[WB_SOURCE_CHANNELS];         /* what 0 reads as */
	double rail_hi_v[WB_SOURCE_CHANNELS];         /* what maxdata reads as */
};

/* Bytes a scan takes. */
size_t wb_comedi_scan_bytes(const struct wb_comedi_scan *sc);

/*
 * Volts of raw count of sample i: its polynomial, but a count at either
 * end of the ADC (0, maxdata and above) is the rail itself, so that a
 * saturated sample reads at least the range (the daemon counts |v| >=
 * range as saturated) whatever the calibration says.
 */
double wb_comedi_volts(const struct wb_comedi_scan *sc, unsigned i, lsampl_t raw);

/*
 * The whole scans among the len bytes at buf, at most max, as frames
 * (frames[k * 9 + c]; a column no sample fills is 0 V). Returns how many;
 * they used that many times wb_comedi_scan_bytes() bytes, and what is
 * left after them is the start of the next scan.
 */
size_t wb_comedi_decode(const struct wb_comedi_scan *sc, const void *buf, size_t len, size_t max,
                        double *frames);

/*
 * One read(2) of fd (non-blocking) into buf after the carry bytes there
 * (a scan a read ended inside of; reads end at any byte), at most want
 * scans' worth in all (want >= 1; buf holds want scans): the whole scans
 * there are then, at most want, decoded into frames, and what is left
 * after them moved to buf[0], *carry its length. 0: nothing to read yet
 * (EAGAIN); -EIO for the end of the file (the command ended, and not by
 * an overrun); -EPIPE for an overrun (every sample before it has been
 * read); another negative errno.
 */
ssize_t wb_comedi_read_scans(const struct wb_comedi_scan *sc, int fd, unsigned char *buf,
                             size_t *carry, size_t want, double *frames);

/*
 * Frames at factor times the rate, decimated to the rate through libsoxr
 * (filters/resample.h), column by column (the wired ones; the others stay
 * 0 V), as the Comedi source's oversampling needs it in its read():
 *
 *  - One stream for the source's whole life, fed in blocks of one size,
 *    warmed up with blocks of zeros when it is made: soxr's queues grow
 *    (realloc) in the first few dozen blocks of a stream and never after,
 *    so push and pop allocate nothing.
 *  - Each repetition (wb_decimate_restart) begins with a hold: its first
 *    frame repeated for WB_RESAMPLE_HOLD output samples, which are
 *    dropped with everything before them, so the repetition's frames have
 *    neither the previous one's tail nor a start-up transient, and output
 *    frame k lies at input frame k * factor (soxr removes its delay).
 *  - Output comes late (the filter's length) and in bursts: it is queued
 *    until popped. What push may take is what the queue has room for.
 */
typedef struct wb_decimate wb_decimate;

/* factor 2..64 at in_rate_hz, the columns wired[c] resampled. NULL with
 * errno EINVAL or ENOMEM. Allocates; warms up. */
wb_decimate *wb_decimate_new(double in_rate_hz, unsigned factor,
                             const bool wired[WB_SOURCE_CHANNELS]);
wb_decimate *wb_decimate_free(wb_decimate *d);

/* A new repetition: drops the queue and a block half filled; the next
 * frame pushed is its first. */
void wb_decimate_restart(wb_decimate *d);

/* How many input frames push takes now (0: pop first). */
size_t wb_decimate_room(const wb_decimate *d);

/* Takes n <= room input frames. 0, -EINVAL for n > room, -EIO when soxr
 * fails (sticky). */
int wb_decimate_push(wb_decimate *d, const double *frames, size_t n);

/* Up to max output frames, in order; returns how many. */
size_t wb_decimate_pop(wb_decimate *d, double *frames, size_t max);
