/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * The generic part of the sources: the constructor that picks one from the
 * rig, the calls through the ops table, and the pacing that the simulated
 * rig and the replay share (lib/source-private.h).
 */
#include "source.h"

#include <errno.h>
#include <math.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <time.h>
#include <unistd.h>

#include "clock.h"
#include "rig.h"
#include "source-private.h"

wb_source *wb_source_new(const struct wb_rig *rig, double speed, wb_error *ret_err)
{
	if (!rig) {
		wb_error_errno(ret_err, EINVAL, NULL);
		return NULL;
	}
	if (wb_rig_require_source(rig, ret_err) < 0) {
		errno = EBADMSG;
		return NULL;
	}
	if (!(isfinite(speed) && speed >= 0 && speed <= WB_SOURCE_SPEED_MAX)) {
		wb_error_invalid(ret_err, "speed",
		                 "expected a factor of real time 0..%g (1: real time, 0: as fast "
		                 "as it can), got %g",
		                 WB_SOURCE_SPEED_MAX, speed);
		return NULL;
	}
	wb_source *s = NULL;
	switch (rig->daq.source) {
	case WB_RIG_SOURCE_COMEDI:
		s = wb_source_comedi_new(rig, speed, ret_err);
		break;
	case WB_RIG_SOURCE_SIM:
		s = wb_source_sim_new(rig, speed, ret_err);
		break;
	case WB_RIG_SOURCE_REPLAY:
		s = wb_source_replay_new(rig, speed, ret_err);
		break;
	case WB_RIG_SOURCE_NONE:
		wb_error_set(ret_err, EINVAL, rig->path, 0, "daq.source", "unknown source %d",
		             (int)rig->daq.source);
		break;
	}
	if (!s)
		return NULL;
	s->wake_fd = eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
	if (s->wake_fd < 0) {
		int e = errno;
		s->ops->free(s);
		wb_error_errno(ret_err, e, NULL);
		return NULL;
	}
	return s;
}

wb_source *wb_source_free(wb_source *s)
{
	if (s) {
		close(s->wake_fd);
		s->ops->free(s);
	}
	return NULL;
}

void wb_source_wake(wb_source *s)
{
	uint64_t one = 1;

	if (s)
		(void)!write(s->wake_fd, &one, sizeof(one));
}

bool wb_source_wait_until(const wb_source *s, int64_t t_ns)
{
	struct pollfd pfd = { .fd = s->wake_fd, .events = POLLIN };
	int64_t left = t_ns - wb_clock_ns();
	uint64_t v;

	if (left < 0)
		left = 0;
	struct timespec ts = { .tv_sec = left / 1000000000, .tv_nsec = left % 1000000000 };
	/* A signal only ends the wait early: the caller looks at the clock
	 * again. */
	if (ppoll(&pfd, 1, &ts, NULL) <= 0 || !(pfd.revents & POLLIN))
		return false;
	(void)!read(s->wake_fd, &v, sizeof(v));
	return true;
}

int wb_source_prepare(wb_source *s, const struct wb_source_run *run, wb_error *ret_err)
{
	if (!s || !run)
		return wb_error_errno(ret_err, EINVAL, NULL);
	return s->ops->prepare ? s->ops->prepare(s, run, ret_err) : 0;
}

int wb_source_start(wb_source *s, wb_error *ret_err)
{
	uint64_t v;

	if (!s)
		return wb_error_errno(ret_err, EINVAL, NULL);
	/* A wake-up meant for the last acquisition's reader. */
	(void)!read(s->wake_fd, &v, sizeof(v));
	return s->ops->start(s, ret_err);
}

ssize_t wb_source_read(wb_source *s, double *frames, size_t max, int timeout_ms,
                       uint64_t *ret_first_index)
{
	if (!s || (!frames && max > 0) || !ret_first_index)
		return -EINVAL;
	return s->ops->read(s, frames, max, timeout_ms, ret_first_index);
}

int wb_source_stop(wb_source *s)
{
	if (!s)
		return -EINVAL;
	return s->ops->stop(s);
}

int wb_source_set_drive(wb_source *s, double volts, wb_error *ret_err)
{
	if (!s)
		return wb_error_errno(ret_err, EINVAL, NULL);
	if (!s->ops->set_drive)
		return wb_error_set(ret_err, ENOTSUP, NULL, 0, NULL, "the %s source has no drive",
		                    s->info.kind);
	return s->ops->set_drive(s, volts, ret_err);
}

const struct wb_source_info *wb_source_get_info(const wb_source *s)
{
	return s ? &s->info : NULL;
}

/* ---- pacing ----------------------------------------------------------- */

void wb_source_pace_init(struct wb_source_pace *p, double rate_hz, double speed)
{
	p->frames_per_ns = rate_hz * speed * 1e-9;
	p->buffer_frames = (uint64_t)ceil(WB_SOURCE_BUFFER_S * rate_hz);
	p->period_frames = (uint64_t)fmax(1, floor(WB_SOURCE_PERIOD_S * rate_hz));
	p->end_frames = UINT64_MAX;
	p->t0_ns = 0;
	p->handed = 0;
	p->error = 0;
}

void wb_source_pace_start(struct wb_source_pace *p)
{
	p->t0_ns = p->frames_per_ns > 0 ? wb_clock_ns() : 0;
	p->handed = 0;
	p->error = 0;
}

/* Frames due at t_ns. */
static uint64_t due_at(const struct wb_source_pace *p, int64_t t_ns)
{
	double due = (double)(t_ns - p->t0_ns) * p->frames_per_ns;

	if (t_ns <= p->t0_ns)
		return 0;
	return due < (double)p->end_frames ? (uint64_t)due : p->end_frames;
}

/* When the frames before frame index are all due (a nanosecond late
 * rather than early: the product above rounds). */
static int64_t due_time(const struct wb_source_pace *p, uint64_t index)
{
	double dt = ceil((double)index / p->frames_per_ns) + 1;

	/* A speed so slow that the frame is centuries away. */
	return dt < 1e18 ? p->t0_ns + (int64_t)dt : INT64_MAX / 2;
}

ssize_t wb_source_pace_take(struct wb_source_pace *p, const wb_source *s, size_t max,
                            int timeout_ms, uint64_t *ret_first_index)
{
	uint64_t n;

	if (p->error)
		return p->error;
	if (max > p->end_frames - p->handed)
		max = (size_t)(p->end_frames - p->handed);
	if (max == 0 || p->frames_per_ns == 0) {
		n = max;
	} else {
		const int64_t start = wb_clock_ns();
		const int64_t deadline = start +
		                         (int64_t)(timeout_ms > 0 ? timeout_ms : 0) * 1000000;
		int64_t t = start;
		uint64_t due;

		for (;;) {
			due = due_at(p, t);
			if (due - p->handed > p->buffer_frames) {
				p->error = -EPIPE;
				return p->error;
			}
			if (due > p->handed)
				break;
			if (timeout_ms >= 0 && t >= deadline) {
				*ret_first_index = p->handed;
				return 0;
			}
			/* A period's worth, so that frames come in periods. */
			uint64_t want = p->period_frames < max ? p->period_frames : max;
			int64_t wake = due_time(p, p->handed + want);
			if (timeout_ms >= 0 && wake > deadline)
				wake = deadline;
			if (wb_source_wait_until(s, wake)) {
				*ret_first_index = p->handed;
				return 0;
			}
			t = wb_clock_ns();
		}
		n = due - p->handed;
		if (n > max)
			n = max;
	}
	*ret_first_index = p->handed;
	p->handed += n;
	return (ssize_t)n;
}
