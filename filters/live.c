/* SPDX-License-Identifier: GPL-3.0-or-later */
#include <errno.h>
#include <math.h>
#include <stdlib.h>

#include <liquid/liquid.h>

#include "live.h"

struct wb_live {
	iirfilt_rrrf q;
};

wb_live *wb_live_new(const wb_cheby2 *f)
{
	float b[3 * WB_CHEBY2_MAX_SECTIONS], a[3 * WB_CHEBY2_MAX_SECTIONS];
	const double *sos;
	unsigned nsec;
	wb_live *l;

	if (!f) {
		errno = EINVAL;
		return NULL;
	}
	sos = wb_cheby2_sos(f);
	nsec = wb_cheby2_sections(f);
	for (unsigned s = 0; s < nsec; s++)
		for (unsigned k = 0; k < 3; k++) {
			b[3 * s + k] = (float)sos[6 * s + k];
			a[3 * s + k] = (float)sos[6 * s + 3 + k];
		}
	l = calloc(1, sizeof(*l));
	if (!l)
		return NULL;
	/* Valid by construction (nsec >= 1, a0 = 1): liquid will not fail. */
	l->q = iirfilt_rrrf_create_sos(b, a, nsec);
	if (!l->q) {
		free(l);
		errno = ENOMEM;
		return NULL;
	}
	return l;
}

wb_live *wb_live_free(wb_live *l)
{
	if (l) {
		iirfilt_rrrf_destroy(l->q);
		free(l);
	}
	return NULL;
}

void wb_live_reset(wb_live *l)
{
	iirfilt_rrrf_reset(l->q);
}

float wb_live_step(wb_live *l, float x)
{
	float y;
	iirfilt_rrrf_execute(l->q, x, &y);
	return y;
}

void wb_live_run(wb_live *l, const float *x, float *y, size_t n)
{
	/* liquid's block call takes an unsigned int count. */
	while (n > 0) {
		unsigned chunk = n > 1u << 20 ? 1u << 20 : (unsigned)n;
		iirfilt_rrrf_execute_block(l->q, (float *)x, chunk, y);
		x += chunk;
		y += chunk;
		n -= chunk;
	}
}

int wb_live_liquid_response_db(const wb_cheby2 *f, const double *freq_hz, double *ret_db, size_t n)
{
	float b[3 * WB_CHEBY2_MAX_SECTIONS], a[3 * WB_CHEBY2_MAX_SECTIONS];
	double sos[6 * WB_CHEBY2_MAX_SECTIONS];
	unsigned order = wb_cheby2_order(f), nsec = wb_cheby2_sections(f);
	double rate = wb_cheby2_rate_hz(f);

	for (size_t i = 0; i < n; i++)
		if (!(freq_hz[i] >= 0 && freq_hz[i] <= rate / 2))
			return -EINVAL;
	/* The parameters were validated when f was made; the pass-band
	 * ripple argument is unused by a Chebyshev II design. */
	if (liquid_iirdes(LIQUID_IIRDES_CHEBY2, LIQUID_IIRDES_LOWPASS, LIQUID_IIRDES_SOS, order,
	                  (float)(wb_cheby2_stopband_hz(f) / rate), 0.0f, 1.0f,
	                  (float)wb_cheby2_atten_db(f), b, a) != LIQUID_OK)
		return -EIO;
	for (unsigned s = 0; s < nsec; s++)
		for (unsigned k = 0; k < 3; k++) {
			sos[6 * s + k] = (double)b[3 * s + k];
			sos[6 * s + 3 + k] = (double)a[3 * s + k];
		}
	for (size_t i = 0; i < n; i++)
		ret_db[i] = wb_sos_response_db(sos, nsec, freq_hz[i], rate);
	return 0;
}
