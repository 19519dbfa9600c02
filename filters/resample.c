/* SPDX-License-Identifier: GPL-3.0-or-later */

#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <soxr.h>

#include "resample.h"

/* Blocks the whole-trace conversion feeds soxr, so that its queues stay
 * small instead of holding a copy of the trace. */
#define TRACE_BLOCK ((size_t)1 << 16)

/* soxr counts in int inside; one call never asks for more output. */
#define MAX_OLEN ((size_t)INT_MAX / 2)

struct wb_resample {
	soxr_t soxr;
	size_t max_block;
	size_t max_out;
	bool flushed;
};

static int check_rates(double in_rate_hz, double out_rate_hz)
{
	double ratio;

	if (!isfinite(in_rate_hz) || !isfinite(out_rate_hz) || in_rate_hz <= 0 || out_rate_hz <= 0)
		return -EINVAL;
	ratio = out_rate_hz / in_rate_hz;
	/* written so that a ratio that under- or overflowed fails too */
	if (!(ratio <= WB_RESAMPLE_MAX_RATIO && ratio >= 1 / WB_RESAMPLE_MAX_RATIO))
		return -EINVAL;
	return 0;
}

static int soxr_recipe(enum wb_resample_quality quality, unsigned long *ret)
{
	switch (quality) {
	case WB_RESAMPLE_DEFAULT:
	case WB_RESAMPLE_VHQ:
		*ret = SOXR_VHQ;
		return 0;
	case WB_RESAMPLE_HQ:
		*ret = SOXR_HQ;
		return 0;
	}
	return -EINVAL;
}

int wb_resample_len(double in_rate_hz, double out_rate_hz, size_t n, size_t *ret_len)
{
	double len;
	int r;

	if (!ret_len)
		return -EINVAL;
	r = check_rates(in_rate_hz, out_rate_hz);
	if (r < 0)
		return r;
	/* soxr's own expression (io_ratio = in / out, flush to
         * samples_in / io_ratio + .5), so that the two never disagree on a
         * tie; an exact round() could. */
	len = (double)n / (in_rate_hz / out_rate_hz) + .5;
	if (!(len < 0x1p53 && len < (double)(SIZE_MAX / sizeof(double))))
		return -EOVERFLOW;
	*ret_len = (size_t)len;
	return 0;
}

wb_resample *wb_resample_new(double in_rate_hz, double out_rate_hz,
                             enum wb_resample_quality quality, size_t max_block)
{
	soxr_io_spec_t io = soxr_io_spec(SOXR_FLOAT64_I, SOXR_FLOAT64_I);
	soxr_quality_spec_t q;
	soxr_error_t error = NULL;
	unsigned long recipe;
	wb_resample *r = NULL;
	int e;

	e = check_rates(in_rate_hz, out_rate_hz);
	if (e == 0)
		e = soxr_recipe(quality, &recipe);
	if (e == 0 && (max_block == 0 || max_block > WB_RESAMPLE_MAX_BLOCK))
		e = -EINVAL;
	if (e < 0)
		goto fail;

	r = calloc(1, sizeof(*r));
	if (!r) {
		e = -ENOMEM;
		goto fail;
	}
	/* Double precision inside even for HQ (which would otherwise
         * compute in float), and the precise clock, without which an
         * irrational ratio drifts (~2e-6 of a sample over two minutes).
         * The recipe's default phase response is linear, which the time
         * alignment rests on. */
	q = soxr_quality_spec(recipe, SOXR_DOUBLE_PRECISION | SOXR_HI_PREC_CLOCK);
	r->soxr = soxr_create(in_rate_hz, out_rate_hz, 1, &error, &io, &q, NULL);
	if (!r->soxr || error) {
		/* the parameters were checked: what is left is memory */
		e = -ENOMEM;
		goto fail;
	}
	r->max_block = max_block;
	r->max_out = (size_t)ceil((double)max_block * out_rate_hz / in_rate_hz) + 2;
	return r;

fail:
	wb_resample_free(r);
	errno = -e;
	return NULL;
}

wb_resample *wb_resample_free(wb_resample *r)
{
	if (r) {
		soxr_delete(r->soxr);
		free(r);
	}
	return NULL;
}

size_t wb_resample_max_out(const wb_resample *r)
{
	return r ? r->max_out : 0;
}

/* One call to soxr; in NULL ends the input. */
static int run(wb_resample *r, const void *in, size_t n, double *y, size_t y_cap, size_t *ret_n)
{
	size_t odone = 0;
	double spare;

	/* soxr reads from its output buffer even when asked for nothing:
         * give it something to read where the caller has no room. */
	if (y_cap == 0)
		y = &spare;
	/* no idone: soxr then queues the whole block */
	if (soxr_process(r->soxr, in, n, NULL, y, y_cap < MAX_OLEN ? y_cap : MAX_OLEN, &odone))
		return -EIO;
	*ret_n = odone;
	return 0;
}

int wb_resample_process(wb_resample *r, const double *x, size_t n, double *y, size_t y_cap,
                        size_t *ret_n)
{
	if (!r || (!x && n) || !y || !ret_n || n > r->max_block || r->flushed)
		return -EINVAL;
	/* soxr reads a NULL input as the end of the input: an empty block
         * needs some other pointer, and nothing is read from it. */
	return run(r, n ? (const void *)x : (const void *)y, n, y, y_cap, ret_n);
}

int wb_resample_flush(wb_resample *r, double *y, size_t y_cap, size_t *ret_n)
{
	if (!r || !y || !ret_n)
		return -EINVAL;
	/* from here soxr takes no more input: wb_resample_process refuses */
	r->flushed = true;
	return run(r, NULL, 0, y, y_cap, ret_n);
}

int wb_resample_reset(wb_resample *r)
{
	if (!r)
		return -EINVAL;
	if (soxr_clear(r->soxr))
		return -ENOMEM;
	r->flushed = false;
	return 0;
}

/* The checks of a whole-trace resampling: its length, *ret_len. */
static int trace_len(double in_rate_hz, double out_rate_hz, enum wb_resample_quality quality,
                     const double *x, size_t n, const double *y, size_t y_cap, const size_t *ret_n,
                     size_t *ret_len)
{
	unsigned long recipe;
	int e;

	if ((!x && n) || !y || !ret_n)
		return -EINVAL;
	e = wb_resample_len(in_rate_hz, out_rate_hz, n, ret_len);
	if (e < 0)
		return e;
	e = soxr_recipe(quality, &recipe);
	if (e < 0)
		return e;
	return *ret_len > y_cap ? -ENOBUFS : 0;
}

int wb_resample_trace(double in_rate_hz, double out_rate_hz, enum wb_resample_quality quality,
                      const double *x, size_t n, double *y, size_t y_cap, size_t *ret_n)
{
	wb_resample *r = NULL;
	size_t len, done = 0, got;
	int e;

	e = trace_len(in_rate_hz, out_rate_hz, quality, x, n, y, y_cap, ret_n, &len);
	if (e < 0)
		return e;
	if (n == 0) {
		*ret_n = 0;
		return 0;
	}

	r = wb_resample_new(in_rate_hz, out_rate_hz, quality, n < TRACE_BLOCK ? n : TRACE_BLOCK);
	if (!r)
		return -errno;
	/* soxr never gives more than len in all, so the room left always
         * suffices and nothing stays queued behind a full buffer. */
	for (size_t i = 0; i < n; i += r->max_block) {
		size_t b = n - i < r->max_block ? n - i : r->max_block;

		e = wb_resample_process(r, x + i, b, y + done, len - done, &got);
		if (e < 0)
			goto fail;
		done += got;
	}
	do {
		e = wb_resample_flush(r, y + done, len - done, &got);
		if (e < 0)
			goto fail;
		done += got;
	} while (got);
	if (done != len) {
		e = -EIO;
		goto fail;
	}
	wb_resample_free(r);
	*ret_n = done;
	return 0;

fail:
	wb_resample_free(r);
	return e;
}

int wb_resample_trace_held(double in_rate_hz, double out_rate_hz, enum wb_resample_quality quality,
                           const double *x, size_t n, double *y, size_t y_cap, size_t *ret_n)
{
	size_t len, pad_in, pad_out, plen, got;
	double ratio = out_rate_hz / in_rate_hz;
	double *px = NULL, *py = NULL;
	int e;

	e = trace_len(in_rate_hz, out_rate_hz, quality, x, n, y, y_cap, ret_n, &len);
	if (e < 0)
		return e;
	if (n == 0 || ratio == 1)
		return wb_resample_trace(in_rate_hz, out_rate_hz, quality, x, n, y, y_cap, ret_n);
	/* An extension of pad_in input samples that is pad_out output
	 * samples, a whole number, so that cropping keeps the time axis. */
	size_t first = (size_t)ceil(WB_RESAMPLE_HOLD / (ratio < 1 ? ratio : 1.0));
	pad_in = first;
	for (size_t p = first; p < first + 100000; p++) {
		double k = (double)p * ratio;
		if (fabs(k - round(k)) < 1e-6 * k) {
			pad_in = p;
			break;
		}
	}
	pad_out = (size_t)llround((double)pad_in * ratio);
	px = malloc((n + 2 * pad_in) * sizeof(double));
	e = px ? wb_resample_len(in_rate_hz, out_rate_hz, n + 2 * pad_in, &plen) : -ENOMEM;
	if (e == 0 && plen < pad_out + len)
		e = -EIO;
	if (e == 0 && !(py = malloc(plen * sizeof(double))))
		e = -ENOMEM;
	if (e < 0)
		goto out;
	for (size_t i = 0; i < pad_in; i++) {
		px[i] = x[0];
		px[pad_in + n + i] = x[n - 1];
	}
	memcpy(px + pad_in, x, n * sizeof(double));
	e = wb_resample_trace(in_rate_hz, out_rate_hz, quality, px, n + 2 * pad_in, py, plen, &got);
	if (e == 0 && got < pad_out + len)
		e = -EIO;
	if (e == 0) {
		memcpy(y, py + pad_out, len * sizeof(double));
		*ret_n = len;
	}
out:
	free(px);
	free(py);
	return e;
}
