/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * The replay source ([daq] source = replay): the trace file [daq] device
 * names (relative to the rig file's folder), read whole when the source
 * is made, its channels found by their names (lib/repfile.h), handed on
 * from frame 0 at each start, paced against the clock as the simulated
 * rig is (lib/source-private.h), and -ENODATA after its last frame. A
 * trace cut short while recording replays up to its last whole block. Its
 * rate must be the rig's: a replay hands frames on as they were recorded.
 */
#include <errno.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stdlib.h>

#include "repfile.h"
#include "rig.h"
#include "source-private.h"
#include "source.h"
#include "trace.h"

struct replay {
	wb_source pub;
	struct wb_repfile rep; /* owns the trace */
	struct wb_source_pace pace;
	atomic_bool started;
};

static const struct wb_source_ops replay_ops;

wb_source *wb_source_replay_new(const struct wb_rig *rig, double speed, wb_error *ret_err)
{
	struct replay *rp;
	char *path;
	wb_trace *tr;
	int r;

	path = wb_rig_resolve_path(rig, rig->daq.device);
	if (!path) {
		wb_error_errno(ret_err, ENOMEM, NULL);
		return NULL;
	}
	rp = calloc(1, sizeof(*rp));
	if (!rp) {
		wb_error_errno(ret_err, ENOMEM, path);
		free(path);
		return NULL;
	}
	tr = wb_trace_open(path, 0, ret_err);
	if (!tr) {
		r = -errno;
		goto fail;
	}
	const double rate = wb_trace_get_info(tr)->sample_rate_hz;
	if (rate != rig->daq.rate_hz) {
		long line = wb_rig_key_line(rig, "daq.rate_hz");
		r = wb_error_set(ret_err, EINVAL, path, 0, NULL,
		                 "recorded at %.9g Hz, but %s%s%ld sets daq.rate_hz %.9g Hz: a replay "
		                 "hands frames on at the rate they were recorded",
		                 rate, rig->path[0] ? rig->path : "the rig", line > 0 ? ":" : "",
		                 line > 0 ? line : 0L, rig->daq.rate_hz);
		wb_trace_free(tr);
		goto fail;
	}
	r = wb_repfile_from_trace(tr, rate, WB_REPFILE_ALLOW_TRUNCATED | WB_REPFILE_OWN_RATE, path,
	                          &rp->rep, ret_err);
	if (r < 0) {
		wb_trace_free(tr);
		goto fail;
	}
	free(path);
	rp->pub.ops = &replay_ops;
	rp->pub.info = (struct wb_source_info){
		.kind = "replay",
		.rate_hz = rig->daq.rate_hz,
		.rail_lo_v = -rig->daq.range_v,
		.rail_hi_v = rig->daq.range_v,
		.has_drive = false,
	};
	wb_source_pace_init(&rp->pace, rate, speed);
	rp->pace.end_frames = rp->rep.n;
	return &rp->pub;

fail:
	free(path);
	free(rp);
	errno = -r;
	return NULL;
}

static int replay_start(wb_source *s, wb_error *ret_err)
{
	struct replay *rp = (struct replay *)s;

	if (atomic_load_explicit(&rp->started, memory_order_relaxed))
		return wb_error_set(ret_err, EBUSY, NULL, 0, NULL, "the replay is running already");
	wb_source_pace_start(&rp->pace);
	atomic_store_explicit(&rp->started, true, memory_order_release);
	return 0;
}

static ssize_t replay_read(wb_source *s, double *frames, size_t max, int timeout_ms,
                           uint64_t *ret_first_index)
{
	struct replay *rp = (struct replay *)s;
	uint64_t first = rp->pace.handed;
	ssize_t n;

	if (!atomic_load_explicit(&rp->started, memory_order_acquire))
		return -EINVAL;
	if (rp->pace.error == 0 && rp->pace.handed >= rp->rep.n)
		return -ENODATA;
	n = wb_source_pace_take(&rp->pace, s, max, timeout_ms, &first);
	*ret_first_index = first;
	for (ssize_t i = 0; i < n; i++)
		for (int c = 0; c < WB_SOURCE_CHANNELS; c++)
			frames[(size_t)i * WB_SOURCE_CHANNELS + (size_t)c] =
				rp->rep.ch[c][first + (uint64_t)i];
	return n;
}

static int replay_stop(wb_source *s)
{
	struct replay *rp = (struct replay *)s;

	atomic_store_explicit(&rp->started, false, memory_order_release);
	return 0;
}

static void replay_free(wb_source *s)
{
	struct replay *rp = (struct replay *)s;

	wb_repfile_clear(&rp->rep);
	free(rp);
}

static const struct wb_source_ops replay_ops = {
	.start = replay_start,
	.read = replay_read,
	.stop = replay_stop,
	.free = replay_free,
};
