/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * Trace files: the daemon's own record of one repetition, raw volts as the
 * DAQ measured them, never changed once written. The byte layout is in
 * schemas/trace-format.md; in short:
 *
 *   file header   magic "WBTRACE\0", format version, the channel map, the
 *                 sample rate, the rig file, the calibration's serial and
 *                 SHA-256, the run's parameters (JSON, opaque here), start
 *                 time, software version; one CRC-32 over all of it
 *   data blocks   "WBDA", frame count, sequence number, first frame, a
 *                 CRC-32 of the block header and one of the payload, then
 *                 the frames: float64 little-endian, channels interleaved
 *   end block     "WBEN", total frames, end time; written by close only
 *
 * The writer appends to its final name (created O_EXCL, so a trace is
 * never overwritten) and syncs at least every sync interval (at most a
 * second) while appending, so a crash or a power loss leaves a trace that
 * reads back up to its last whole block, and the reader says it was cut
 * short. It takes room on the filesystem (fallocate) for each block and a
 * whole block beyond before writing it, so a full disk fails a write
 * (ENOSPC) between blocks, never within one, and the room beyond, given
 * back then, is left for whoever records the failure. A checksum that fails on a whole block, or a damaged header, is
 * corruption and an error (EBADMSG) naming the block and its byte offset.
 * Closing writes the end block, makes the file read-only (0444), fsyncs it
 * and returns the SHA-256 of the file's bytes, which the database records.
 *
 * Neither object is thread-safe: the daemon drives its writer from the
 * main loop, never from the acquisition thread.
 */

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "error.h"
#include "sha256.h"

/* The format this code writes; readers refuse a newer major version and
 * accept any minor version of their major. */
#define WB_TRACE_VERSION_MAJOR 1
#define WB_TRACE_VERSION_MINOR 0

#define WB_TRACE_CHANNELS_MAX 256
/* Sizes of a channel's name and unit fields, NUL included: names are 1 to
 * 31 bytes, units 0 to 15. */
#define WB_TRACE_NAME_MAX 32
#define WB_TRACE_UNIT_MAX 16
/* Each text of the header is shorter than this many bytes. */
#define WB_TRACE_TEXT_MAX (16u << 20)
/* A data block's payload (frames_per_block * channels * 8) is at most
 * this many bytes. */
#define WB_TRACE_BLOCK_PAYLOAD_MAX (16u << 20)
/* The largest trace file wb_trace_open() reads: 1 GiB (an hour of nine
 * channels at 14 kHz), refused from its size before it is read (EFBIG). */
#define WB_TRACE_MAX_BYTES ((size_t)1 << 30)
#define WB_TRACE_FRAMES_PER_BLOCK_DEFAULT 1024u
/* How long written frames may wait for fdatasync(), by default and at
 * most. */
#define WB_TRACE_SYNC_INTERVAL_DEFAULT_NS INT64_C(500000000)
#define WB_TRACE_SYNC_INTERVAL_MAX_NS INT64_C(1000000000)

/* One channel of the map. Plain data: { "sg0", "V", 0 }. */
struct wb_trace_channel {
	char name[WB_TRACE_NAME_MAX]; /* NUL-terminated, non-empty, unique */
	char unit[WB_TRACE_UNIT_MAX]; /* NUL-terminated, may be empty: "V" */
	uint32_t daq_channel;         /* the DAQ's channel number */
};

/*
 * What a trace says about itself. The writer copies it into the header;
 * the reader gives one back whose pointers belong to the trace object.
 */
struct wb_trace_info {
	size_t n_channels;                       /* 1..WB_TRACE_CHANNELS_MAX */
	const struct wb_trace_channel *channels; /* n_channels of them, in frame order */
	/* The rate of the frames in this file (finite, > 0): frame i was
	 * sampled at start + i / sample_rate_hz. */
	double sample_rate_hz;
	/* The rig's oversampling factor (>= 1), recorded for the analysis;
	 * it does not change how the frames are read. */
	uint32_t oversampling;
	/* Time of the first frame, UTC: ns since 1970-01-01T00:00:00Z, leap
	 * seconds not counted (CLOCK_REALTIME). Written as given. */
	int64_t start_time_ns;
	uint8_t calibration_sha256[WB_SHA256_DIGEST_SIZE]; /* of the .cal file */
	/* Texts, NUL-terminated, each shorter than WB_TRACE_TEXT_MAX bytes;
	 * NULL is written as "". The trace layer does not look inside them. */
	const char *calibration_serial; /* "FT90017" */
	const char *params_json;        /* the run's parameters, as the caller wrote them */
	const char *rig_text;           /* the rig file's full contents */
	const char *software_version;   /* NULL: this build's version */
	/* Most frames a data block holds: 0 asks the writer for
	 * WB_TRACE_FRAMES_PER_BLOCK_DEFAULT; frames_per_block * n_channels * 8
	 * <= WB_TRACE_BLOCK_PAYLOAD_MAX. The reader fills in the file's. */
	uint32_t frames_per_block;
};

/* ---- writing ------------------------------------------------------- */

typedef struct wb_trace_writer wb_trace_writer;

enum wb_trace_clock {
	WB_TRACE_CLOCK_MONOTONIC, /* the sync timer and the elapsed time */
	WB_TRACE_CLOCK_REALTIME,  /* the end time, UTC */
};

/* A time source: ns on the given clock. */
typedef int64_t (*wb_trace_clock_fn)(enum wb_trace_clock clock, void *userdata);

struct wb_trace_writer_options {
	/* Frames handed to the writer reach stable storage (fdatasync) no
	 * later than the first append or flush call made this long after
	 * them. 0: WB_TRACE_SYNC_INTERVAL_DEFAULT_NS; 1 ns to
	 * WB_TRACE_SYNC_INTERVAL_MAX_NS. */
	int64_t sync_interval_ns;
	/* NULL: clock_gettime() on CLOCK_MONOTONIC and CLOCK_REALTIME. Tests
	 * give a fake one. */
	wb_trace_clock_fn clock;
	void *clock_userdata;
};

/* What the writer has done so far, for tests and the daemon's status. */
struct wb_trace_writer_stats {
	uint64_t frames_appended; /* handed to wb_trace_append() */
	uint64_t frames_written;  /* in whole blocks handed to write(2) */
	uint64_t frames_synced;   /* of those, on stable storage */
	uint64_t blocks_written;  /* data blocks, the end block not counted */
	uint64_t bytes_written;   /* the file's size */
	uint64_t syncs;           /* fdatasync()/fsync() calls that succeeded,
	                           * the header's and the close's included */
	int64_t last_sync_ns;     /* monotonic time of the latest one */
};

/*
 * Creates the trace file at path (O_CREAT | O_EXCL: an existing file,
 * trace or not, is never touched: EEXIST) and writes its header from
 * info, then syncs the file and its folder, so the trace exists on disk
 * before the first frame. options may be NULL for the defaults. Returns
 * NULL with errno set on failure: EINVAL for a bad info or options (the
 * file is then not created), EEXIST, EACCES, ENOSPC, EIO, ...; a file
 * that was created but whose header could not be written is removed.
 * The file is written under its final name: a crash leaves a trace that
 * reads back up to its last whole block, flagged as cut short.
 */
wb_trace_writer *wb_trace_create(const char *path, const struct wb_trace_info *info,
                                 const struct wb_trace_writer_options *options);

/*
 * Appends nframes frames (each info->n_channels doubles, interleaved:
 * frames[i * n_channels + c]), stored bit for bit. Frames fill blocks of
 * frames_per_block; each whole block is written at once; when the sync
 * interval has passed since the last sync, the frames waiting in the
 * current block are written as a shorter block and the file is synced.
 * nframes may be 0: the call then only looks at the clock. Never
 * allocates. Returns 0, -EBADF after wb_trace_close(), -EINVAL for NULL
 * frames with nframes > 0, or the error of a write or sync (-ENOSPC,
 * also when the filesystem has no room for a whole block beyond the one
 * to write; -EIO, -EFBIG, ...). Such an error sticks: every later call
 * returns it, nothing more is written, and the file reads back as cut
 * short after its last whole block.
 */
int wb_trace_append(wb_trace_writer *w, const double *frames, size_t nframes);

/*
 * Writes the frames waiting in the current block (as a shorter block) and
 * syncs the file now, whatever the clock says: before a pause, or from a
 * timer when no frames come (see wb_trace_writer_sync_deadline_ns()).
 * Returns 0 or an error as wb_trace_append() does.
 */
int wb_trace_flush(wb_trace_writer *w);

/*
 * The monotonic time by which wb_trace_append() or wb_trace_flush() must
 * be called to keep the sync interval, when frames wait for a sync;
 * INT64_MAX when nothing does (or after close or an error).
 */
int64_t wb_trace_writer_sync_deadline_ns(const wb_trace_writer *w);

/*
 * Closes the trace: writes the waiting frames and the end block (total
 * frames, end time), makes the file read-only (mode 0444), fsyncs and
 * closes it, and writes the SHA-256 of all the file's bytes to ret_sha256
 * (may be NULL). Returns 0; -EBADF when already closed; the sticky error
 * of an earlier append; or the error of this last write, chmod, sync or
 * close, ret_sha256 then untouched. Whatever it returns, the writer is
 * closed afterwards (appends return -EBADF) and the file is never written
 * again; wb_trace_writer_free() remains to be called.
 */
int wb_trace_close(wb_trace_writer *w, uint8_t ret_sha256[WB_SHA256_DIGEST_SIZE]);

/*
 * Frees the writer. One that was not closed (a daemon stopping in a hurry)
 * is not closed either: its waiting frames are written and synced, as a
 * last effort whose errors are not reported, the file is made read-only
 * and it stays without its end block, so it reads back as cut short.
 * Accepts NULL; returns NULL.
 */
wb_trace_writer *wb_trace_writer_free(wb_trace_writer *w);

void wb_trace_writer_get_stats(const wb_trace_writer *w, struct wb_trace_writer_stats *ret_stats);

/* ---- reading ------------------------------------------------------- */

typedef struct wb_trace wb_trace;

/* How a trace ends. All but CLOSED mean it was cut short (truncated). */
enum wb_trace_tail {
	WB_TRACE_TAIL_CLOSED,  /* its end block: complete */
	WB_TRACE_TAIL_OPEN,    /* ends after a whole block, no end block: the
	                        * writer stopped (or is still writing) */
	WB_TRACE_TAIL_PARTIAL, /* ends within a block: cut short mid-write */
	WB_TRACE_TAIL_ZEROS,   /* zero bytes after the last whole block: a crash
	                        * on a filesystem that grew the file before
	                        * writing its data */
	WB_TRACE_TAIL_DAMAGED, /* WB_TRACE_SALVAGE only: read up to a damaged
	                        * block, see wb_trace_damage() */
};

/* Flags of wb_trace_open() and wb_trace_parse(). */
enum {
	/* Damage after the header is not an error: the frames of the whole
	 * valid blocks before it are returned, with the tail
	 * WB_TRACE_TAIL_DAMAGED. A last resort for a damaged measurement; a
	 * damaged header is an error all the same. */
	WB_TRACE_SALVAGE = 1u << 0,
	/* The caller has hashed the bytes itself (to check them against a
	 * recorded digest before parsing): the status's sha256 is then left
	 * zero, and the bytes are not read a second time for it. */
	WB_TRACE_NO_SHA256 = 1u << 1,
};

/* What a reader found, besides the header and the frames. */
struct wb_trace_status {
	uint32_t version_major, version_minor; /* the file's format version */
	enum wb_trace_tail tail;
	bool truncated;                        /* tail != WB_TRACE_TAIL_CLOSED */
	uint64_t frames;                       /* in the whole valid data blocks */
	uint64_t blocks;                       /* whole valid data blocks */
	uint64_t valid_bytes;                  /* header and those blocks (and the end block) */
	uint64_t file_bytes;                   /* all bytes read */
	int64_t end_time_ns;                   /* closed traces: UTC time of the close, else 0 */
	int64_t elapsed_ns;                    /* closed traces: monotonic time from create to
	                        * close, else 0 */
	uint8_t sha256[WB_SHA256_DIGEST_SIZE]; /* of all file_bytes */
};

/*
 * Reads the whole regular file at path (read, not mapped: a file that
 * another process truncates would kill this one) and checks every
 * checksum. A trace cut short is no error: it reads up to its last whole
 * valid block and its status says how it ends. NULL with errno set on
 * failure; then *ret_err, when not NULL, says what and where: the file;
 * as the field "header" or "block 12 at byte 49216" (the block's sequence
 * number, 0 for the first after the header, and its first byte), none
 * for the file as a whole; why ("checksum mismatch", "format version 3 is
 * newer than this reader (1)"). EBADMSG for a damaged or foreign file,
 * EPROTONOSUPPORT for a newer major version, else what the system said.
 * flags: 0 or WB_TRACE_SALVAGE. A trace still being written may be read:
 * it shows as cut short after its last written block.
 */
wb_trace *wb_trace_open(const char *path, unsigned flags, wb_error *ret_err);

/* The same from len bytes in memory (not kept), named name in errors
 * (NULL: no name). */
wb_trace *wb_trace_parse(const void *buf, size_t len, unsigned flags, const char *name,
                         wb_error *ret_err);

wb_trace *wb_trace_free(wb_trace *t);

/* The header, owned by t: texts NUL-terminated (the format has no NUL in
 * them), channels[] as in the file. */
const struct wb_trace_info *wb_trace_get_info(const wb_trace *t);

void wb_trace_get_status(const wb_trace *t, struct wb_trace_status *ret_status);

/* Frames read (the length of every channel array). */
size_t wb_trace_frames(const wb_trace *t);

/* Cut short: no end block (the status says how it ends). */
bool wb_trace_truncated(const wb_trace *t);

/* The wb_trace_frames() values of channel index (0-based, in the order of
 * the channel map), volts as measured, owned by t; NULL when index is out
 * of range. Never NULL for a valid index, even with no frames. */
const double *wb_trace_channel(const wb_trace *t, size_t index);

/* Index of the channel called name, or -ENOENT. */
long wb_trace_find_channel(const wb_trace *t, const char *name);

/* With WB_TRACE_SALVAGE, the damage that stopped the reading when the
 * tail is WB_TRACE_TAIL_DAMAGED; else NULL. Owned by t. */
const wb_error *wb_trace_damage(const wb_trace *t);

/*
 * How the trace ends, in words: "closed after block 40, 41000 frames",
 * "truncated after block 40 of an unclosed trace", "truncated after block
 * 40 of an unclosed trace: the file ends 1234 bytes into block 41", ...
 * Writes into buf (size bytes, cut, NUL-terminated when size > 0);
 * returns what snprintf returns.
 */
int wb_trace_format_tail(const wb_trace *t, char *buf, size_t size);
