/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * Trace files: writer and reader of schemas/trace-format.md. The document
 * is the reference; the comments here say why the code does what it does.
 */
#include "atomicfile.h"
#include "crc32.h"
#include "readfile.h"
#include "trace.h"

#include "crashpoint.h"

#include <errno.h>
#include <pthread.h>
#include <fcntl.h>
#include <inttypes.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "config.h"

#define HEADER_FIXED 80 /* bytes before the channel table */
#define CHANNEL_RECORD 64
#define N_TEXTS 4
#define BLOCK_HEADER 32
#define END_PAYLOAD 16
#define END_BLOCK (BLOCK_HEADER + END_PAYLOAD)
/* The smallest header: one channel, four empty texts, the CRC. */
#define HEADER_MIN (HEADER_FIXED + CHANNEL_RECORD + N_TEXTS * 4 + 4)
/* Later minor versions may grow the header; this bounds what a reader
 * allocates for a damaged size field. */
#define HEADER_SIZE_MAX (256u << 20)

static const uint8_t file_magic[8] = { 'W', 'B', 'T', 'R', 'A', 'C', 'E', 0 };
static const uint8_t data_magic[4] = { 'W', 'B', 'D', 'A' };
static const uint8_t end_magic[4] = { 'W', 'B', 'E', 'N' };

static const char *const text_names[N_TEXTS] = {
	"calibration_serial",
	"software_version",
	"params_json",
	"rig_text",
};

/* ---- little-endian fields ---------------------------------------------- */

static void put_u32(uint8_t *p, uint32_t v)
{
	for (unsigned i = 0; i < 4; i++)
		p[i] = (uint8_t)(v >> (8 * i));
}

static void put_u64(uint8_t *p, uint64_t v)
{
	for (unsigned i = 0; i < 8; i++)
		p[i] = (uint8_t)(v >> (8 * i));
}

static void put_f64(uint8_t *p, double x)
{
	uint64_t v;

	memcpy(&v, &x, sizeof(v));
	put_u64(p, v);
}

static uint32_t get_u32(const uint8_t *p)
{
	return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static uint64_t get_u64(const uint8_t *p)
{
	return (uint64_t)get_u32(p) | (uint64_t)get_u32(p + 4) << 32;
}

static int64_t get_i64(const uint8_t *p)
{
	uint64_t v = get_u64(p);
	int64_t x;

	memcpy(&x, &v, sizeof(x));
	return x;
}

static double get_f64(const uint8_t *p)
{
	uint64_t v = get_u64(p);
	double x;

	memcpy(&x, &v, sizeof(x));
	return x;
}

static uint64_t i64_bits(int64_t x)
{
	uint64_t v;

	memcpy(&v, &x, sizeof(v));
	return v;
}

static bool all_zero(const uint8_t *p, size_t n)
{
	for (size_t i = 0; i < n; i++)
		if (p[i])
			return false;
	return true;
}

/* ---- the header, shared by writer and reader --------------------------- */

static bool name_char_ok(unsigned char c)
{
	/* Names become CSV column names and JSON keys on export. */
	return c >= 0x20 && c != 0x7f && c != ',' && c != '"';
}

/* Checks what the writer is given; fills the frames per block to use. */
static int check_info(const struct wb_trace_info *info, uint32_t *ret_fpb)
{
	if (!info || info->n_channels < 1 || info->n_channels > WB_TRACE_CHANNELS_MAX ||
	    !info->channels)
		return -EINVAL;
	for (size_t c = 0; c < info->n_channels; c++) {
		const struct wb_trace_channel *ch = &info->channels[c];
		const char *end = memchr(ch->name, '\0', sizeof(ch->name));
		if (!end || end == ch->name)
			return -EINVAL;
		for (const char *s = ch->name; s < end; s++)
			if (!name_char_ok((unsigned char)*s))
				return -EINVAL;
		end = memchr(ch->unit, '\0', sizeof(ch->unit));
		if (!end)
			return -EINVAL;
		for (const char *s = ch->unit; s < end; s++)
			if ((unsigned char)*s < 0x20 || *s == 0x7f)
				return -EINVAL;
		for (size_t k = 0; k < c; k++)
			if (strcmp(info->channels[k].name, ch->name) == 0)
				return -EINVAL;
	}
	if (!isfinite(info->sample_rate_hz) || !(info->sample_rate_hz > 0))
		return -EINVAL;
	if (info->oversampling < 1)
		return -EINVAL;

	uint32_t fpb = info->frames_per_block ? info->frames_per_block
	                                      : WB_TRACE_FRAMES_PER_BLOCK_DEFAULT;
	if ((uint64_t)fpb * info->n_channels * 8 > WB_TRACE_BLOCK_PAYLOAD_MAX) {
		if (info->frames_per_block)
			return -EINVAL;
		/* the default, for many channels: as many as fit */
		fpb = (uint32_t)(WB_TRACE_BLOCK_PAYLOAD_MAX / (info->n_channels * 8));
	}

	const char *texts[N_TEXTS] = {
		info->calibration_serial,
		info->software_version,
		info->params_json,
		info->rig_text,
	};
	for (unsigned k = 0; k < N_TEXTS; k++)
		if (texts[k] && strnlen(texts[k], WB_TRACE_TEXT_MAX) >= WB_TRACE_TEXT_MAX)
			return -EINVAL;
	*ret_fpb = fpb;
	return 0;
}

/* The header bytes of info (checked), malloc'd; NULL when out of memory. */
static uint8_t *build_header(const struct wb_trace_info *info, uint32_t fpb, size_t *ret_size)
{
	const char *texts[N_TEXTS] = {
		info->calibration_serial,
		info->software_version ? info->software_version : WB_VERSION,
		info->params_json,
		info->rig_text,
	};
	size_t lens[N_TEXTS];
	size_t size = HEADER_FIXED + CHANNEL_RECORD * info->n_channels;

	for (unsigned k = 0; k < N_TEXTS; k++) {
		if (!texts[k])
			texts[k] = "";
		lens[k] = strlen(texts[k]);
		size += 4 + lens[k];
	}
	size = (size + 4 + 7) / 8 * 8;

	uint8_t *h = calloc(1, size);
	if (!h)
		return NULL;
	memcpy(h, file_magic, sizeof(file_magic));
	put_u32(h + 8, WB_TRACE_VERSION_MAJOR);
	put_u32(h + 12, WB_TRACE_VERSION_MINOR);
	put_u32(h + 16, (uint32_t)size);
	put_u32(h + 20, (uint32_t)info->n_channels);
	put_f64(h + 24, info->sample_rate_hz);
	put_u32(h + 32, info->oversampling);
	put_u32(h + 36, fpb);
	put_u64(h + 40, i64_bits(info->start_time_ns));
	memcpy(h + 48, info->calibration_sha256, WB_SHA256_DIGEST_SIZE);

	uint8_t *p = h + HEADER_FIXED;
	for (size_t c = 0; c < info->n_channels; c++, p += CHANNEL_RECORD) {
		const struct wb_trace_channel *ch = &info->channels[c];
		/* strlen, not the whole array: bytes after the NUL are the
		 * caller's and stay out of the file */
		memcpy(p, ch->name, strlen(ch->name));
		memcpy(p + 32, ch->unit, strlen(ch->unit));
		put_u32(p + 48, ch->daq_channel);
	}
	for (unsigned k = 0; k < N_TEXTS; k++) {
		put_u32(p, (uint32_t)lens[k]);
		memcpy(p + 4, texts[k], lens[k]);
		p += 4 + lens[k];
	}
	put_u32(h + size - 4, wb_crc32(h, size - 4));
	*ret_size = size;
	return h;
}

/* ---- writer ------------------------------------------------------------ */

struct wb_trace_writer {
	int fd;
	size_t nch;
	size_t frame_bytes; /* nch * 8 */
	uint32_t fpb;
	int64_t sync_interval_ns;
	wb_trace_clock_fn clock;
	void *clock_userdata;
	int64_t created_ns; /* monotonic */

	uint8_t *block;   /* header room and fpb frames, made once */
	uint32_t pending; /* frames waiting in block */
	uint64_t seq;     /* of the next block */
	bool unsynced;    /* written since the last sync */
	wb_sha256 *sha;   /* of every byte written */
	/* Bytes of the file the filesystem has given room for (see
	 * reserve()); 0 when it cannot (no fallocate there). */
	uint64_t reserved_to;
	bool can_reserve;

	struct wb_trace_writer_stats st;
	int error; /* sticky, negative errno */
	bool closed;
};

static int64_t default_clock(enum wb_trace_clock clock, void *userdata)
{
	struct timespec ts;

	(void)userdata;
	clock_gettime(clock == WB_TRACE_CLOCK_REALTIME ? CLOCK_REALTIME : CLOCK_MONOTONIC, &ts);
	return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

static int64_t now_ns(const wb_trace_writer *w, enum wb_trace_clock clock)
{
	return w->clock(clock, w->clock_userdata);
}

/* All n bytes, or an error; what reached the file is hashed either way,
 * so the digest always describes the file. */
static int write_bytes(wb_trace_writer *w, const uint8_t *p, size_t n)
{
	while (n > 0) {
		ssize_t k = write(w->fd, p, n);
		if (k < 0) {
			if (errno == EINTR)
				continue;
			return -errno;
		}
		if (k == 0)
			return -EIO;
		wb_sha256_update(w->sha, p, (size_t)k);
		w->st.bytes_written += (uint64_t)k;
		p += k;
		n -= (size_t)k;
	}
	return 0;
}

/*
 * Room on the filesystem for the next n bytes and a whole block after
 * them, taken before they are written (fallocate, the file's size left
 * as it is). A full disk shows here, as ENOSPC, rather than in the middle
 * of a block: the file then ends after its last whole block, and the room
 * kept beyond it, given back by release_reserve(), lets the caller record
 * the failure (the database is on the same disk). Filesystems without
 * fallocate write without a reserve.
 */
static int reserve(wb_trace_writer *w, size_t n)
{
	uint64_t from = w->st.bytes_written > w->reserved_to ? w->st.bytes_written : w->reserved_to;
	uint64_t to = w->st.bytes_written + n + BLOCK_HEADER + (uint64_t)w->fpb * w->frame_bytes;

	if (!w->can_reserve || to <= from)
		return 0;
	/* tmpfs gives up on a signal (a SIGSTOP too), what it took undone */
	while (fallocate(w->fd, FALLOC_FL_KEEP_SIZE, (off_t)from, (off_t)(to - from)) < 0) {
		if (errno == EINTR)
			continue;
		if (errno == EOPNOTSUPP || errno == ENOSYS) {
			w->can_reserve = false;
			return 0;
		}
		return -errno;
	}
	w->reserved_to = to;
	return 0;
}

/* Gives back the room reserved beyond the file's end: once it is closed,
 * or can be written no more. Best effort: tmpfs frees it by the hole,
 * ext4 by the truncation to the file's own size. */
static void release_reserve(wb_trace_writer *w)
{
	uint64_t end = w->st.bytes_written;

	if (w->reserved_to <= end)
		return;
	while (fallocate(w->fd, FALLOC_FL_PUNCH_HOLE | FALLOC_FL_KEEP_SIZE, (off_t)end,
	                 (off_t)(w->reserved_to - end)) < 0 &&
	       errno == EINTR)
		;
	(void)!ftruncate(w->fd, (off_t)end);
	w->reserved_to = end;
}

/* Writes the waiting frames as one block (one write(2)). */
static int emit_block(wb_trace_writer *w)
{
	size_t payload = (size_t)w->pending * w->frame_bytes;
	uint8_t *h = w->block;
	int r;

	if (w->pending == 0)
		return 0;
	r = reserve(w, BLOCK_HEADER + payload);
	if (r < 0)
		return r;
	memcpy(h, data_magic, 4);
	put_u32(h + 4, w->pending);
	put_u64(h + 8, w->seq);
	put_u64(h + 16, w->st.frames_written);
	put_u32(h + 24, wb_crc32(h, 24));
	put_u32(h + 28, wb_crc32(h + BLOCK_HEADER, payload));
	wb_crash_point("trace: before a block");
	r = write_bytes(w, h, BLOCK_HEADER + payload);
	if (r < 0)
		return r;
	w->seq++;
	w->st.frames_written += w->pending;
	w->st.blocks_written++;
	w->pending = 0;
	w->unsynced = true;
	return 0;
}

static int sync_now(wb_trace_writer *w, int64_t now)
{
	if (fdatasync(w->fd) < 0)
		return -errno;
	w->st.syncs++;
	w->st.last_sync_ns = now;
	w->st.frames_synced = w->st.frames_written;
	w->unsynced = false;
	return 0;
}

/* The sync policy: once the interval has passed since the last sync,
 * whatever waits is written and synced. The time is taken before the
 * write, so the interval is never stretched by the sync itself. */
static int maybe_sync(wb_trace_writer *w)
{
	int64_t now;
	int r;

	if (w->pending == 0 && !w->unsynced)
		return 0;
	now = now_ns(w, WB_TRACE_CLOCK_MONOTONIC);
	if (now - w->st.last_sync_ns < w->sync_interval_ns)
		return 0;
	r = emit_block(w);
	if (r < 0)
		return r;
	return sync_now(w, now);
}

wb_trace_writer *wb_trace_create(const char *path, const struct wb_trace_info *info,
                                 const struct wb_trace_writer_options *options)
{
	wb_trace_writer *w = NULL;
	uint8_t *header = NULL;
	size_t header_size = 0;
	bool created = false;
	uint32_t fpb = 0;
	int r;

	if (!path || !*path) {
		r = -EINVAL;
		goto fail;
	}
	r = check_info(info, &fpb);
	if (r < 0)
		goto fail;
	int64_t interval = options ? options->sync_interval_ns : 0;
	if (interval == 0)
		interval = WB_TRACE_SYNC_INTERVAL_DEFAULT_NS;
	if (interval < 0 || interval > WB_TRACE_SYNC_INTERVAL_MAX_NS) {
		r = -EINVAL;
		goto fail;
	}

	w = calloc(1, sizeof(*w));
	if (!w) {
		r = -ENOMEM;
		goto fail;
	}
	w->fd = -1;
	w->nch = info->n_channels;
	w->frame_bytes = w->nch * 8;
	w->fpb = fpb;
	w->sync_interval_ns = interval;
	w->clock = options && options->clock ? options->clock : default_clock;
	w->clock_userdata = options ? options->clock_userdata : NULL;
	w->block = malloc(BLOCK_HEADER + (size_t)fpb * w->frame_bytes);
	w->sha = wb_sha256_new();
	header = build_header(info, fpb, &header_size);
	if (!w->block || !w->sha || !header) {
		r = -ENOMEM;
		goto fail;
	}

	w->fd = open(path, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC | O_NOCTTY, 0644);
	if (w->fd < 0) {
		r = -errno;
		goto fail;
	}
	created = true;
	w->can_reserve = true;
	r = reserve(w, header_size);
	if (r == 0)
		r = write_bytes(w, header, header_size);
	if (r < 0)
		goto fail;
	int64_t now = now_ns(w, WB_TRACE_CLOCK_MONOTONIC);
	w->created_ns = now;
	r = sync_now(w, now);
	if (r < 0)
		goto fail;
	/* The new file's name must be on disk too, not only its data. */
	r = wb_sync_parent(path);
	if (r < 0)
		goto fail;
	free(header);
	return w;

fail:
	if (created)
		unlink(path);
	if (w) {
		if (w->fd >= 0)
			close(w->fd);
		free(w->block);
		wb_sha256_free(w->sha);
		free(w);
	}
	free(header);
	errno = -r;
	return NULL;
}

/* Whether the writer takes calls; 0 or the error they return. */
static int writer_usable(const wb_trace_writer *w)
{
	if (!w)
		return -EINVAL;
	if (w->closed)
		return -EBADF;
	return w->error;
}

int wb_trace_append(wb_trace_writer *w, const double *frames, size_t nframes)
{
	int r = writer_usable(w);

	if (r < 0)
		return r;
	if (nframes > 0 && !frames)
		return -EINVAL;
	while (nframes > 0) {
		size_t take = w->fpb - w->pending;
		if (take > nframes)
			take = nframes;
		uint8_t *dst = w->block + BLOCK_HEADER + (size_t)w->pending * w->frame_bytes;
		size_t nvalues = take * w->nch;
		for (size_t i = 0; i < nvalues; i++)
			put_f64(dst + 8 * i, frames[i]);
		w->pending += (uint32_t)take;
		w->st.frames_appended += take;
		frames += nvalues;
		nframes -= take;
		if (w->pending == w->fpb) {
			r = emit_block(w);
			if (r < 0)
				return w->error = r;
		}
	}
	r = maybe_sync(w);
	if (r < 0)
		return w->error = r;
	return 0;
}

int wb_trace_flush(wb_trace_writer *w)
{
	int r = writer_usable(w);

	if (r < 0)
		return r;
	int64_t now = now_ns(w, WB_TRACE_CLOCK_MONOTONIC);
	r = emit_block(w);
	if (r == 0 && w->unsynced)
		r = sync_now(w, now);
	if (r < 0)
		return w->error = r;
	return 0;
}

int64_t wb_trace_writer_sync_deadline_ns(const wb_trace_writer *w)
{
	if (writer_usable(w) < 0 || (w->pending == 0 && !w->unsynced))
		return INT64_MAX;
	if (w->st.last_sync_ns > INT64_MAX - w->sync_interval_ns)
		return INT64_MAX;
	return w->st.last_sync_ns + w->sync_interval_ns;
}

int wb_trace_close(wb_trace_writer *w, uint8_t ret_sha256[WB_SHA256_DIGEST_SIZE])
{
	uint8_t end[END_BLOCK];
	uint8_t digest[WB_SHA256_DIGEST_SIZE];
	int r;

	if (!w)
		return -EINVAL;
	if (w->closed)
		return -EBADF;
	w->closed = true;
	r = w->error;
	if (r < 0)
		goto fail;

	r = emit_block(w);
	if (r < 0)
		goto fail;
	int64_t mono = now_ns(w, WB_TRACE_CLOCK_MONOTONIC);
	int64_t real = now_ns(w, WB_TRACE_CLOCK_REALTIME);
	memset(end, 0, sizeof(end));
	memcpy(end, end_magic, 4);
	put_u32(end + 4, 0);
	put_u64(end + 8, w->seq);
	put_u64(end + 16, w->st.frames_written);
	put_u64(end + 32, i64_bits(real));
	put_u64(end + 40, i64_bits(mono - w->created_ns));
	put_u32(end + 24, wb_crc32(end, 24));
	put_u32(end + 28, wb_crc32(end + BLOCK_HEADER, END_PAYLOAD));
	r = write_bytes(w, end, sizeof(end));
	if (r < 0)
		goto fail;
	wb_crash_point("trace: end block written, not synced");
	release_reserve(w);
	/* the mode first, so that the one fsync covers it too */
	if (fchmod(w->fd, 0444) < 0 || fsync(w->fd) < 0) {
		r = -errno;
		goto fail;
	}
	w->st.syncs++;
	w->st.last_sync_ns = mono;
	w->st.frames_synced = w->st.frames_written;
	w->unsynced = false;
	int fd = w->fd;
	w->fd = -1;
	/* Linux closes the descriptor even when close() fails */
	if (close(fd) < 0 && errno != EINTR) {
		r = -errno;
		goto fail;
	}
	wb_sha256_final(w->sha, digest);
	if (ret_sha256)
		memcpy(ret_sha256, digest, sizeof(digest));
	return 0;

fail:
	w->error = r;
	if (w->fd >= 0) {
		/* never to be written again, whatever state it is in */
		release_reserve(w);
		(void)fchmod(w->fd, 0444);
		close(w->fd);
		w->fd = -1;
	}
	return r;
}

wb_trace_writer *wb_trace_writer_free(wb_trace_writer *w)
{
	if (!w)
		return NULL;
	if (w->fd >= 0) {
		/* not closed: keep what was measured, as a truncated trace */
		if (!w->error && emit_block(w) == 0)
			(void)fdatasync(w->fd);
		release_reserve(w);
		(void)fchmod(w->fd, 0444);
		close(w->fd);
	}
	free(w->block);
	wb_sha256_free(w->sha);
	free(w);
	return NULL;
}

void wb_trace_writer_get_stats(const wb_trace_writer *w, struct wb_trace_writer_stats *ret_stats)
{
	*ret_stats = w->st;
}

/* ---- reader ------------------------------------------------------------ */

struct wb_trace {
	struct wb_trace_info info;
	struct wb_trace_channel *channels;
	char *texts[N_TEXTS];
	struct wb_trace_status status;
	size_t frames;
	double *data; /* channel c at data + c * frames */
	bool damaged;
	wb_error damage;
};

/* Where in the file an error is: the whole file, the header, or the
 * block of sequence number seq that starts at byte offset. */
enum place { PLACE_FILE, PLACE_HEADER, PLACE_BLOCK };

static int set_error(wb_error *e, int error, enum place place, uint64_t seq, uint64_t offset,
                     const char *fmt, ...) __attribute__((format(printf, 6, 7)));

static int set_error(wb_error *e, int error, enum place place, uint64_t seq, uint64_t offset,
                     const char *fmt, ...)
{
	char field[WB_ERROR_FIELD_MAX] = "";
	va_list ap;

	if (place == PLACE_HEADER)
		snprintf(field, sizeof(field), "header");
	else if (place == PLACE_BLOCK)
		snprintf(field, sizeof(field), "block %" PRIu64 " at byte %" PRIu64, seq, offset);
	va_start(ap, fmt);
	wb_error_setv(e, error, NULL, 0, field, fmt, ap);
	va_end(ap);
	return -error;
}

static int set_errno(wb_error *e, int error)
{
	return wb_error_errno(e, error, NULL);
}

#define HEADER_ERROR(e, off, ...) set_error((e), EBADMSG, PLACE_HEADER, 0, (off), __VA_ARGS__)
#define BLOCK_ERROR(e, seq, off, ...) \
	set_error((e), EBADMSG, PLACE_BLOCK, (seq), (off), __VA_ARGS__)

static int parse_header(wb_trace *t, const uint8_t *b, size_t len, wb_error *e,
                        size_t *ret_header_size)
{
	if (len == 0)
		return set_error(e, EBADMSG, PLACE_FILE, 0, 0, "empty file");
	if (memcmp(b, file_magic, len < 8 ? len : 8) != 0)
		return HEADER_ERROR(e, 0, "not a wingbench trace (bad magic)");
	if (len < 16)
		return HEADER_ERROR(e, len, "truncated within the header (%zu bytes)", len);
	uint32_t major = get_u32(b + 8), minor = get_u32(b + 12);
	/* before the checksum: a newer header may be laid out otherwise */
	if (major == 0)
		return HEADER_ERROR(e, 8, "format version 0 is invalid");
	if (major > WB_TRACE_VERSION_MAJOR)
		return set_error(e, EPROTONOSUPPORT, PLACE_HEADER, 0, 8,
		                 "format version %" PRIu32 " is newer than this reader (%d)", major,
		                 WB_TRACE_VERSION_MAJOR);
	if (len < 20)
		return HEADER_ERROR(e, len, "truncated within the header (%zu bytes)", len);
	uint32_t hsize = get_u32(b + 16);
	if (hsize < HEADER_MIN || hsize % 8 != 0 || hsize > HEADER_SIZE_MAX)
		return HEADER_ERROR(e, 16, "header size %" PRIu32 " is invalid", hsize);
	if (len < hsize)
		return HEADER_ERROR(e, len,
		                    "truncated within the header (%zu of %" PRIu32 " bytes)", len,
		                    hsize);
	if (wb_crc32(b, hsize - 4) != get_u32(b + hsize - 4))
		return HEADER_ERROR(e, hsize - 4, "checksum mismatch");

	/* The checksum holds: what follows is what a writer wrote, so these
	 * checks catch foreign writers (and the fuzzer), not damage. */
	uint32_t nch = get_u32(b + 20);
	if (nch < 1 || nch > WB_TRACE_CHANNELS_MAX)
		return HEADER_ERROR(e, 20, "channel count %" PRIu32 " is out of range (1 to %d)",
		                    nch, WB_TRACE_CHANNELS_MAX);
	size_t end = hsize - 4; /* the header's fields end here */
	if (HEADER_FIXED + (size_t)CHANNEL_RECORD * nch > end)
		return HEADER_ERROR(e, 16,
		                    "header size %" PRIu32 " is too small for %" PRIu32 " channels",
		                    hsize, nch);
	double rate = get_f64(b + 24);
	if (!isfinite(rate) || !(rate > 0))
		return HEADER_ERROR(e, 24, "sample rate is not a positive number");
	uint32_t oversampling = get_u32(b + 32);
	if (oversampling < 1)
		return HEADER_ERROR(e, 32, "oversampling factor is 0");
	uint32_t fpb = get_u32(b + 36);
	if (fpb < 1 || (uint64_t)fpb * nch * 8 > WB_TRACE_BLOCK_PAYLOAD_MAX)
		return HEADER_ERROR(e, 36, "frames per block %" PRIu32 " is out of range", fpb);

	t->channels = calloc(nch, sizeof(*t->channels));
	if (!t->channels)
		return set_errno(e, ENOMEM);
	for (size_t c = 0; c < nch; c++) {
		const uint8_t *rec = b + HEADER_FIXED + CHANNEL_RECORD * c;
		size_t off = HEADER_FIXED + CHANNEL_RECORD * c;
		const uint8_t *z = memchr(rec, 0, WB_TRACE_NAME_MAX);
		if (!z)
			return HEADER_ERROR(e, off, "channel %zu: name is not NUL-terminated", c);
		if (z == rec)
			return HEADER_ERROR(e, off, "channel %zu: empty name", c);
		memcpy(t->channels[c].name, rec, (size_t)(z - rec));
		z = memchr(rec + 32, 0, WB_TRACE_UNIT_MAX);
		if (!z)
			return HEADER_ERROR(e, off + 32, "channel %zu: unit is not NUL-terminated",
			                    c);
		memcpy(t->channels[c].unit, rec + 32, (size_t)(z - (rec + 32)));
		t->channels[c].daq_channel = get_u32(rec + 48);
		for (size_t k = 0; k < c; k++)
			if (strcmp(t->channels[k].name, t->channels[c].name) == 0)
				return HEADER_ERROR(e, off,
				                    "channels %zu and %zu have the same name", k,
				                    c);
	}

	size_t p = HEADER_FIXED + (size_t)CHANNEL_RECORD * nch;
	for (unsigned k = 0; k < N_TEXTS; k++) {
		if (end - p < 4)
			return HEADER_ERROR(e, p, "%s runs past the header", text_names[k]);
		uint32_t n = get_u32(b + p);
		if (n >= WB_TRACE_TEXT_MAX || n > end - p - 4)
			return HEADER_ERROR(e, p, "%s runs past the header", text_names[k]);
		if (memchr(b + p + 4, 0, n))
			return HEADER_ERROR(e, p, "%s contains a NUL byte", text_names[k]);
		t->texts[k] = malloc((size_t)n + 1);
		if (!t->texts[k])
			return set_errno(e, ENOMEM);
		memcpy(t->texts[k], b + p + 4, n);
		t->texts[k][n] = '\0';
		p += 4 + (size_t)n;
	}
	/* what remains up to the checksum is padding, or fields of a later
	 * minor version: not ours to read */

	t->info.n_channels = nch;
	t->info.channels = t->channels;
	t->info.sample_rate_hz = rate;
	t->info.oversampling = oversampling;
	t->info.start_time_ns = get_i64(b + 40);
	memcpy(t->info.calibration_sha256, b + 48, WB_SHA256_DIGEST_SIZE);
	t->info.calibration_serial = t->texts[0];
	t->info.software_version = t->texts[1];
	t->info.params_json = t->texts[2];
	t->info.rig_text = t->texts[3];
	t->info.frames_per_block = fpb;
	t->status.version_major = major;
	t->status.version_minor = minor;
	*ret_header_size = hsize;
	return 0;
}

/*
 * Walks the blocks as schemas/trace-format.md says, checking every
 * checksum, and sets the status: how the trace ends, its whole blocks and
 * frames. Returns 0, or -EBADMSG with e set on corruption (the status then
 * describes the valid part before it).
 */
static int walk_blocks(wb_trace *t, const uint8_t *b, size_t len, size_t hsize, wb_error *e)
{
	const size_t nch = t->info.n_channels;
	const uint32_t fpb = t->info.frames_per_block;
	struct wb_trace_status *st = &t->status;
	size_t p = hsize;
	uint64_t seq = 0, frames = 0;
	int r = 0;

	for (;;) {
		size_t rest = len - p;
		const uint8_t *h = b + p;

		if (rest == 0) {
			st->tail = WB_TRACE_TAIL_OPEN;
			break;
		}
		if (rest < BLOCK_HEADER) {
			st->tail = all_zero(h, rest) ? WB_TRACE_TAIL_ZEROS : WB_TRACE_TAIL_PARTIAL;
			break;
		}
		if (wb_crc32(h, 24) != get_u32(h + 24)) {
			/* A crash can leave zeros where data never arrived;
			 * damage does not look like that. */
			if (all_zero(h, rest)) {
				st->tail = WB_TRACE_TAIL_ZEROS;
				break;
			}
			r = BLOCK_ERROR(e, seq, p, "block header checksum mismatch");
			break;
		}
		bool is_data = memcmp(h, data_magic, 4) == 0;
		bool is_end = memcmp(h, end_magic, 4) == 0;
		uint32_t n = get_u32(h + 4);
		uint64_t s = get_u64(h + 8), first = get_u64(h + 16);
		if (!is_data && !is_end) {
			r = BLOCK_ERROR(e, seq, p, "unknown block type %02x %02x %02x %02x", h[0],
			                h[1], h[2], h[3]);
			break;
		}
		if (s != seq) {
			r = BLOCK_ERROR(e, seq, p, "sequence number %" PRIu64 ", expected %" PRIu64,
			                s, seq);
			break;
		}
		if (first != frames) {
			r = is_end ? BLOCK_ERROR(e, seq, p,
			                         "end block counts %" PRIu64
			                         " frames, the blocks hold %" PRIu64,
			                         first, frames)
			           : BLOCK_ERROR(e, seq, p,
			                         "first frame %" PRIu64 ", expected %" PRIu64,
			                         first, frames);
			break;
		}
		if (is_data && (n < 1 || n > fpb)) {
			r = BLOCK_ERROR(e, seq, p,
			                "frame count %" PRIu32 " is out of range (1 to %" PRIu32
			                ")",
			                n, fpb);
			break;
		}
		if (is_end && n != 0) {
			r = BLOCK_ERROR(e, seq, p, "end block has a frame count (%" PRIu32 ")", n);
			break;
		}
		size_t payload = is_end ? END_PAYLOAD : (size_t)n * nch * 8;
		if (rest - BLOCK_HEADER < payload) {
			st->tail = WB_TRACE_TAIL_PARTIAL;
			break;
		}
		if (wb_crc32(h + BLOCK_HEADER, payload) != get_u32(h + 28)) {
			r = BLOCK_ERROR(e, seq, p, "checksum mismatch");
			break;
		}
		if (is_end) {
			if (rest > END_BLOCK) {
				r = BLOCK_ERROR(e, seq, p, "%zu bytes follow the end block",
				                rest - END_BLOCK);
				break;
			}
			st->end_time_ns = get_i64(h + 32);
			st->elapsed_ns = get_i64(h + 40);
			st->tail = WB_TRACE_TAIL_CLOSED;
			p += END_BLOCK;
			break;
		}
		p += BLOCK_HEADER + payload;
		seq++;
		frames += n;
	}
	st->blocks = seq;
	st->frames = frames;
	st->valid_bytes = p;
	st->truncated = st->tail != WB_TRACE_TAIL_CLOSED;
	return r;
}

/* Copies the frames of the first status.blocks blocks, column-major. */
static int decode_frames(wb_trace *t, const uint8_t *b, size_t hsize)
{
	const size_t nch = t->info.n_channels;
	const size_t frames = (size_t)t->status.frames;
	size_t p = hsize, f = 0;

	/* frames * nch * 8 <= the input's size: no overflow */
	t->data = malloc(nch * (frames ? frames : 1) * sizeof(double));
	if (!t->data)
		return -ENOMEM;
	t->frames = frames;
	for (uint64_t k = 0; k < t->status.blocks; k++) {
		size_t n = get_u32(b + p + 4);
		const uint8_t *v = b + p + BLOCK_HEADER;
		for (size_t i = 0; i < n; i++)
			for (size_t c = 0; c < nch; c++, v += 8)
				t->data[c * frames + f + i] = get_f64(v);
		f += n;
		p += BLOCK_HEADER + n * nch * 8;
	}
	return 0;
}

wb_trace *wb_trace_free(wb_trace *t)
{
	if (!t)
		return NULL;
	free(t->channels);
	for (unsigned k = 0; k < N_TEXTS; k++)
		free(t->texts[k]);
	free(t->data);
	free(t);
	return NULL;
}

wb_trace *wb_trace_parse(const void *buf, size_t len, unsigned flags, const char *name,
                         wb_error *ret_err)
{
	const uint8_t *b = buf;
	wb_error e = { 0 };
	wb_trace *t = NULL;
	size_t hsize = 0;
	int r;

	if (!buf && len > 0) {
		r = set_errno(&e, EINVAL);
		goto fail;
	}
	t = calloc(1, sizeof(*t));
	if (!t) {
		r = set_errno(&e, ENOMEM);
		goto fail;
	}
	r = parse_header(t, b, len, &e, &hsize);
	if (r < 0)
		goto fail;
	r = walk_blocks(t, b, len, hsize, &e);
	if (r < 0) {
		if (!(flags & WB_TRACE_SALVAGE))
			goto fail;
		t->status.tail = WB_TRACE_TAIL_DAMAGED;
		t->status.truncated = true;
		t->damaged = true;
		wb_error_set_file(&e, name);
		t->damage = e;
		memset(&e, 0, sizeof(e));
	}
	if (decode_frames(t, b, hsize) < 0) {
		r = set_errno(&e, ENOMEM);
		goto fail;
	}
	t->status.file_bytes = len;
	if (!(flags & WB_TRACE_NO_SHA256))
		wb_sha256_digest(b, len, t->status.sha256);
	return t;

fail:
	wb_trace_free(t);
	wb_error_set_file(&e, name);
	if (ret_err)
		*ret_err = e;
	errno = -r;
	return NULL;
}

wb_trace *wb_trace_open(const char *path, unsigned flags, wb_error *ret_err)
{
	uint8_t *buf = NULL;
	size_t len = 0;
	int r;

	if (!path) {
		wb_error_errno(ret_err, EINVAL, NULL);
		return NULL;
	}
	/* To its end, which may have moved since it was opened: a trace
	 * being written grows. */
	r = wb_read_file(path, WB_TRACE_MAX_BYTES, (char **)&buf, &len, ret_err);
	if (r < 0) {
		errno = -r;
		return NULL;
	}
	wb_trace *t = wb_trace_parse(buf, len, flags, path, ret_err);
	r = t ? 0 : -errno;
	free(buf);
	errno = -r;
	return t;
}

const struct wb_trace_info *wb_trace_get_info(const wb_trace *t)
{
	return &t->info;
}

void wb_trace_get_status(const wb_trace *t, struct wb_trace_status *ret_status)
{
	*ret_status = t->status;
}

size_t wb_trace_frames(const wb_trace *t)
{
	return t->frames;
}

bool wb_trace_truncated(const wb_trace *t)
{
	return t->status.truncated;
}

const double *wb_trace_channel(const wb_trace *t, size_t index)
{
	if (index >= t->info.n_channels)
		return NULL;
	return t->data + index * t->frames;
}

long wb_trace_find_channel(const wb_trace *t, const char *name)
{
	if (!name)
		return -ENOENT;
	for (size_t c = 0; c < t->info.n_channels; c++)
		if (strcmp(t->channels[c].name, name) == 0)
			return (long)c;
	return -ENOENT;
}

const wb_error *wb_trace_damage(const wb_trace *t)
{
	return t->damaged ? &t->damage : NULL;
}

int wb_trace_format_tail(const wb_trace *t, char *buf, size_t size)
{
	const struct wb_trace_status *st = &t->status;
	char last[64];

	/* the last whole block, by sequence number */
	if (st->blocks > 0)
		snprintf(last, sizeof(last), "block %" PRIu64, st->blocks - 1);
	else
		snprintf(last, sizeof(last), "the header");

	switch (st->tail) {
	case WB_TRACE_TAIL_CLOSED:
		return snprintf(buf, size, "closed after %s, %" PRIu64 " frames", last, st->frames);
	case WB_TRACE_TAIL_OPEN:
		return snprintf(buf, size, "truncated after %s of an unclosed trace", last);
	case WB_TRACE_TAIL_PARTIAL:
		return snprintf(buf, size,
		                "truncated after %s of an unclosed trace: the file "
		                "ends %" PRIu64 " bytes into block %" PRIu64,
		                last, st->file_bytes - st->valid_bytes, st->blocks);
	case WB_TRACE_TAIL_ZEROS:
		return snprintf(buf, size,
		                "truncated after %s of an unclosed trace: %" PRIu64
		                " zero bytes follow",
		                last, st->file_bytes - st->valid_bytes);
	case WB_TRACE_TAIL_DAMAGED:
	default:
		return snprintf(buf, size, "damaged after %s, salvaged %" PRIu64 " frames: %s: %s",
		                last, st->frames, t->damage.field, t->damage.message);
	}
}
