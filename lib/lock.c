/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "lock.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Two-cycle means this close to the two before: the speed has settled. */
#define STEADY 0.003
/* Near the end of an approach: extrapolate. */
#define NEAR 0.02
/* The most one correction changes the drive. */
#define MAX_STEP 0.2
/* Cycles kept, and waited for after a correction. */
#define HIST WB_LOCK_MIN_CYCLES
/* Locked: the last eight cycles' mean within this much of the tolerance;
 * corrected: outside this much. */
#define LOCK_BAND 0.5
#define CORRECT_BAND 0.5

struct wb_lock {
	struct wb_lock_config c;
	double last_edge;
	double hist[HIST]; /* cycle frequencies, newest last */
	unsigned n;        /* in hist */
	unsigned since;    /* cycles since the last correction */
	double drive_v;
	bool locked, corrected;
};

wb_lock *wb_lock_new(const struct wb_lock_config *cfg, wb_error *ret_err)
{
	wb_lock *l;

	if (!(cfg->rate_hz > 0) || !isfinite(cfg->rate_hz))
		return wb_error_invalid(ret_err, "rate_hz", "expected a rate above 0 Hz"), NULL;
	if (!(cfg->freq_hz > 0 && cfg->freq_hz < cfg->rate_hz / 4))
		return wb_error_invalid(ret_err, "freq_hz",
		                        "expected a frequency above 0 and below a quarter of the "
		                        "rate"),
		       NULL;
	if (cfg->driven && (!(cfg->volts_per_hz > 0) || !(cfg->max_v > 0) ||
	                    !isfinite(cfg->volts_per_hz) || !isfinite(cfg->max_v)))
		return wb_error_invalid(ret_err, "volts_per_hz",
		                        "a driven motor needs its volts per Hz and its limit "
		                        "above 0"),
		       NULL;
	if (!(cfg->tolerance >= 0 && cfg->tolerance < 0.5))
		return wb_error_invalid(ret_err, "tolerance", "expected 0 to 0.5"), NULL;
	l = calloc(1, sizeof(*l));
	if (!l) {
		wb_error_errno(ret_err, ENOMEM, NULL);
		return NULL;
	}
	l->c = *cfg;
	if (l->c.tolerance == 0)
		l->c.tolerance = WB_LOCK_TOLERANCE;
	l->last_edge = -1;
	return l;
}

wb_lock *wb_lock_free(wb_lock *l)
{
	free(l);
	return NULL;
}

double wb_lock_start(wb_lock *l)
{
	l->last_edge = -1;
	l->n = 0;
	l->since = 0;
	l->locked = false;
	l->corrected = false;
	l->drive_v = l->c.driven ? fmin(l->c.volts_per_hz * l->c.freq_hz, l->c.max_v) : 0;
	return l->drive_v;
}

/* The mean of the k cycles ending j back from the newest (j = 0: the newest). */
static double mean(const wb_lock *l, unsigned j, unsigned k)
{
	double s = 0;

	for (unsigned i = 0; i < k; i++)
		s += l->hist[l->n - 1 - j - i];
	return s / k;
}

double wb_lock_edge(wb_lock *l, double pos)
{
	double f = l->c.freq_hz, tol = l->c.tolerance;

	if (l->last_edge >= 0 && pos > l->last_edge) {
		if (l->n == HIST)
			memmove(l->hist, l->hist + 1, (HIST - 1) * sizeof(double));
		else
			l->n++;
		l->hist[l->n - 1] = l->c.rate_hz / (pos - l->last_edge);
		l->since++;
	}
	l->last_edge = pos;
	if (l->n < HIST)
		return l->drive_v;

	/* Means over four and eight cycles against the jitter (0.2 % a cycle
	 * on the simulated rig); over two to see the approach early. */
	double now4 = mean(l, 0, 4), before4 = mean(l, 4, 4), now8 = (now4 + before4) / 2;
	double m3 = mean(l, 0, 2), m2 = mean(l, 2, 2), m1 = mean(l, 4, 2);
	bool steady = fabs(now4 - before4) <= STEADY * now4;
	bool each = true;
	for (unsigned i = 0; i < 3; i++)
		each = each && fabs(l->hist[l->n - 1 - i] - f) <= tol * f;
	/* Locked: settled since the last correction, and there. */
	if (!l->locked && steady && each && l->since >= HIST &&
	    fabs(now8 - f) <= LOCK_BAND * tol * f)
		l->locked = true;
	if (!l->c.driven)
		return l->drive_v;
	double target = 0;
	if (steady && l->since >= HIST) {
		target = now8;
	} else if (!l->corrected && fabs(m3 - m2) <= NEAR * m3) {
		/* The first approach from rest, its steps shrinking clearly
		 * (near 1 the extrapolation runs away), to a speed not far off. */
		double d1 = m2 - m1, d2 = m3 - m2, ratio = d1 != 0 ? d2 / d1 : 0;
		if (ratio > 0.1 && ratio < 0.7) {
			double t = m3 + d2 * ratio / (1 - ratio);
			if (fabs(t - m3) <= 0.03 * m3)
				target = t;
		}
	}
	/* Within the band the jitter, not the drive, moves it; locked, the
	 * drive still follows a slow drift out of it. */
	if (target > 0 && fabs(target - f) > CORRECT_BAND * tol * f) {
		double k = fmin(fmax(f / target, 1 - MAX_STEP), 1 + MAX_STEP);
		l->drive_v = fmin(fmax(l->drive_v * k, 0), l->c.max_v);
		l->since = 0;
		l->corrected = true;
	}
	return l->drive_v;
}

bool wb_lock_locked(const wb_lock *l)
{
	return l->locked;
}

double wb_lock_freq_hz(const wb_lock *l)
{
	return l->n ? l->hist[l->n - 1] : 0;
}

double wb_lock_drive_v(const wb_lock *l)
{
	return l->drive_v;
}
