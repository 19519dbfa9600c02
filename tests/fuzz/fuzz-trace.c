/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * libFuzzer target over the trace reader (lib/trace.c, wb_trace_parse):
 * any bytes must give a trace or an error with a message, never a crash, a
 * leak or a read past the buffer. What it reads is checked against itself:
 * the status adds up (blocks, frames, bytes, tail and truncated flag), the
 * header is well formed (names non-empty, NUL-terminated, unique), every
 * channel array is there, the SHA-256 is that of the input; salvage gives
 * the same trace when strict reading succeeds, and the valid part of a
 * damaged one when it fails on a block; a trace re-read from its valid
 * bytes alone is the same. Errors are well formed.
 *
 * Checksums keep random bytes out of most of the reader, so each input is
 * also read a second time with every CRC it seems to have set right (the
 * walk of schemas/trace-format.md, done here again): that reaches the
 * field checks behind the checksums.
 *
 * Built without -fsanitize=fuzzer it is linked with replay.c, whose main()
 * replays the files or folders named on its command line: the seed corpus
 * as a regression test.
 */
#include <dirent.h>
#include <errno.h>
#include <inttypes.h>
#include <fcntl.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "fuzz-check.h"
#include "sha256.h"
#include "trace.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* The block and byte offset of a block error's field; false for another. */
static bool block_place(const wb_error *e, uint64_t *ret_block, uint64_t *ret_offset)
{
	return sscanf(e->field, "block %" SCNu64 " at byte %" SCNu64, ret_block, ret_offset) == 2;
}

static void check_error(const wb_error *e, int e_errno)
{
	static const int codes[] = { EBADMSG, EPROTONOSUPPORT, ENOMEM, EINVAL };
	uint64_t block, offset;

	fuzz_check_error(e, e_errno, "fuzz.wbt", codes, 4);
	/* the whole file, the header, or a block */
	if (e->field[0] && strcmp(e->field, "header") != 0 && !block_place(e, &block, &offset))
		abort();
}

static void check_trace(const wb_trace *t, const uint8_t *data, size_t size)
{
	const struct wb_trace_info *info = wb_trace_get_info(t);
	struct wb_trace_status st;
	uint8_t sha[WB_SHA256_DIGEST_SIZE];
	char buf[512];

	wb_trace_get_status(t, &st);
	if (info->n_channels < 1 || info->n_channels > WB_TRACE_CHANNELS_MAX)
		abort();
	if (!(info->sample_rate_hz > 0) || info->oversampling < 1 || info->frames_per_block < 1)
		abort();
	for (size_t c = 0; c < info->n_channels; c++) {
		const struct wb_trace_channel *ch = &info->channels[c];
		if (!memchr(ch->name, 0, sizeof(ch->name)) || !ch->name[0] ||
		    !memchr(ch->unit, 0, sizeof(ch->unit)))
			abort();
		if (wb_trace_find_channel(t, ch->name) != (long)c)
			abort();
		const double *col = wb_trace_channel(t, c);
		if (!col)
			abort();
		/* touch every value: a short array shows under ASan/valgrind */
		volatile double sink = 0;
		for (size_t i = 0; i < wb_trace_frames(t); i++)
			sink += col[i];
		(void)sink;
	}
	if (wb_trace_channel(t, info->n_channels))
		abort();
	if (!info->calibration_serial || !info->params_json || !info->rig_text ||
	    !info->software_version)
		abort();

	if (st.frames != wb_trace_frames(t) || st.file_bytes != size || st.valid_bytes > size ||
	    st.truncated != (st.tail != WB_TRACE_TAIL_CLOSED) ||
	    st.truncated != wb_trace_truncated(t) || st.version_major != 1)
		abort();
	if (st.frames < st.blocks || st.frames > st.blocks * info->frames_per_block)
		abort();
	if (st.tail == WB_TRACE_TAIL_CLOSED && st.valid_bytes != size)
		abort();
	if (st.tail == WB_TRACE_TAIL_OPEN && st.valid_bytes != size)
		abort();
	if ((st.tail == WB_TRACE_TAIL_PARTIAL || st.tail == WB_TRACE_TAIL_ZEROS) &&
	    st.valid_bytes >= size)
		abort();
	if ((st.tail == WB_TRACE_TAIL_DAMAGED) != (wb_trace_damage(t) != NULL))
		abort();
	if (st.tail != WB_TRACE_TAIL_CLOSED && (st.end_time_ns || st.elapsed_ns))
		abort();
	wb_sha256_digest(data, size, sha);
	if (memcmp(sha, st.sha256, sizeof(sha)) != 0)
		abort();
	wb_trace_format_tail(t, buf, sizeof(buf));
}

/* Two traces hold the same header and frames. */
static void check_same(const wb_trace *a, const wb_trace *b)
{
	const struct wb_trace_info *x = wb_trace_get_info(a), *y = wb_trace_get_info(b);

	if (x->n_channels != y->n_channels || wb_trace_frames(a) != wb_trace_frames(b) ||
	    strcmp(x->rig_text, y->rig_text) != 0 || strcmp(x->params_json, y->params_json) != 0)
		abort();
	for (size_t c = 0; c < x->n_channels; c++)
		if (memcmp(wb_trace_channel(a, c), wb_trace_channel(b, c),
		           wb_trace_frames(a) * sizeof(double)) != 0)
			abort();
}

static uint32_t crc32_ref(const uint8_t *p, size_t n)
{
	uint32_t c = 0xFFFFFFFFu;

	for (size_t i = 0; i < n; i++) {
		c ^= p[i];
		for (int k = 0; k < 8; k++)
			c = (c & 1) ? (c >> 1) ^ 0xEDB88320u : c >> 1;
	}
	return ~c;
}

static uint32_t rd32(const uint8_t *p)
{
	return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static void wr32(uint8_t *p, uint32_t v)
{
	for (unsigned i = 0; i < 4; i++)
		p[i] = (uint8_t)(v >> (8 * i));
}

/* Sets every CRC the layout places in b; false when there is none. */
static bool fix_crcs(uint8_t *b, size_t size)
{
	if (size < 24)
		return false;
	size_t h = rd32(b + 16);
	if (h < 8 || h > size)
		return false;
	wr32(b + h - 4, crc32_ref(b, h - 4));
	size_t nch = rd32(b + 20), p = h;
	while (size - p >= 32) {
		wr32(b + p + 24, crc32_ref(b + p, 24));
		size_t payload = memcmp(b + p, "WBEN", 4) == 0 ? 16
		                                               : (size_t)rd32(b + p + 4) * nch * 8;
		if (nch > 256 || payload > size - p - 32)
			break;
		wr32(b + p + 28, crc32_ref(b + p + 32, payload));
		p += 32 + payload;
	}
	return true;
}

static int one_input(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	one_input(data, size);
	if (size > 1 << 16)
		return 0;
	uint8_t *copy = malloc(size ? size : 1);
	if (!copy)
		return 0;
	memcpy(copy, data, size);
	if (fix_crcs(copy, size))
		one_input(copy, size);
	free(copy);
	return 0;
}

static int one_input(const uint8_t *data, size_t size)
{
	wb_error e;
	wb_trace *t, *s;
	uint64_t block = 0, offset = 0;

	memset(&e, 0, sizeof(e));
	errno = 0;
	t = wb_trace_parse(data, size, 0, "fuzz.wbt", &e);
	int e_errno = errno;
	s = wb_trace_parse(data, size, WB_TRACE_SALVAGE, "fuzz.wbt", NULL);
	if (!t) {
		check_error(&e, e_errno);
		/* salvage rescues exactly the damage after the header */
		if (block_place(&e, &block, &offset) != (s != NULL) && e.code != ENOMEM)
			abort();
		if (s) {
			struct wb_trace_status st;
			const wb_error *d = wb_trace_damage(s);
			wb_trace_get_status(s, &st);
			if (st.tail != WB_TRACE_TAIL_DAMAGED || !d ||
			    strcmp(d->field, e.field) != 0 || strcmp(d->message, e.message) != 0 ||
			    st.valid_bytes != offset || st.blocks != block)
				abort();
			check_trace(s, data, size);
		}
		wb_trace_free(s);
		return 0;
	}

	check_trace(t, data, size);
	if (!s)
		abort();
	check_trace(s, data, size);
	check_same(t, s);
	if (wb_trace_damage(s))
		abort();
	wb_trace_free(s);

	/* the valid bytes alone read the same frames */
	struct wb_trace_status st;
	wb_trace_get_status(t, &st);
	s = wb_trace_parse(data, (size_t)st.valid_bytes, 0, NULL, NULL);
	if (!s)
		abort();
	check_same(t, s);
	struct wb_trace_status st2;
	wb_trace_get_status(s, &st2);
	if (st2.valid_bytes != st.valid_bytes ||
	    (st.tail == WB_TRACE_TAIL_CLOSED) != (st2.tail == WB_TRACE_TAIL_CLOSED))
		abort();
	wb_trace_free(s);
	wb_trace_free(t);
	return 0;
}
