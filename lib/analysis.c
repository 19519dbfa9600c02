/* SPDX-License-Identifier: GPL-3.0-or-later */
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "analysis.h"
#include "cheby2.h"
#include "cycles.h"
#include "edges.h"
#include "sosfilt.h"
#include "stats.h"

#define G0 9.80665 /* standard gravity, m/s², for g/W */

/* One repetition after steps 1-5: phase-normalised lift and power. */
struct rep {
	struct wb_rep_result r;
	double *lift;  /* cycles * m */
	double *power; /* cycles * m */
};

struct wb_analysis {
	struct wb_analysis_setup s;
	size_t m; /* samples per cycle, round(rate / f) */
	struct rep *reps;
	size_t nreps, cap;
	/* Results of the last run, owned here. */
	double *rep_means;
	struct wb_rep_result *rep_results;
	double *ens, *pens, *filtered, *lift_sd;
};

size_t wb_analysis_tare_samples(double tare_s, double rate_hz)
{
	double n = floor(tare_s * rate_hz + 1e-9);

	return n >= 1 && n < 0x1p53 ? (size_t)n : 0;
}

int wb_analysis_freq_tolerance_check(double pct, wb_error *ret_err)
{
	if (!(pct > 0 && pct <= 50))
		return wb_error_invalid(ret_err, "freq_tolerance_pct",
		                        "expected a frequency tolerance above 0 and at most 50 %%, "
		                        "got %g",
		                        pct);
	return 0;
}

int wb_analysis_setup_check(const struct wb_analysis_setup *s, wb_error *ret_err)
{
	if (!s)
		return wb_error_invalid(ret_err, NULL, "no setup");
	if (!isfinite(s->rate_hz) || s->rate_hz <= 0)
		return wb_error_invalid(ret_err, "rate_hz",
		                        "sample rate must be a finite frequency above 0 Hz");
	if (!isfinite(s->freq_hz) || s->freq_hz <= 0 || s->freq_hz > s->rate_hz / 4)
		return wb_error_invalid(ret_err, "freq_hz",
		                        "flapping frequency %g Hz: it must be above 0 Hz "
		                        "and at most a quarter of the sample rate (%g Hz)",
		                        s->freq_hz, s->rate_hz / 4);
	/* A cycle's phase-normalised points, and so the memory of a run. */
	if (s->rate_hz / s->freq_hz > WB_ANALYSIS_MAX_CYCLE_SAMPLES)
		return wb_error_invalid(ret_err, "freq_hz",
		                        "flapping frequency %g Hz: a cycle would be %.3g samples at "
		                        "%g Hz, more than %d; the lowest frequency at this rate is "
		                        "%.3g Hz",
		                        s->freq_hz, s->rate_hz / s->freq_hz, s->rate_hz,
		                        WB_ANALYSIS_MAX_CYCLE_SAMPLES,
		                        s->rate_hz / WB_ANALYSIS_MAX_CYCLE_SAMPLES);
	if (!isfinite(s->tare_s) || s->tare_s <= 0 ||
	    wb_analysis_tare_samples(s->tare_s, s->rate_hz) < 1)
		return wb_error_invalid(ret_err, "tare_s",
		                        "tare window must be at least one sample long");
	if (!isfinite(s->settle_s) || s->settle_s < 0)
		return wb_error_invalid(ret_err, "settle_s", "settle time must be 0 s or more");
	for (int i = 0; i < 6; i++)
		for (int j = 0; j < WB_GAUGES; j++)
			if (!isfinite(s->cal[i][j]))
				return wb_error_invalid(ret_err, "cal",
				                        "calibration matrix must be finite");
	if (s->lift_axis > 5)
		return wb_error_invalid(ret_err, "lift_axis",
		                        "lift axis must be one of Fx Fy Fz Tx Ty Tz");
	if (s->lift_sign != 1 && s->lift_sign != -1)
		return wb_error_invalid(ret_err, "lift_sign", "lift sign must be 1 or -1");
	if (!isfinite(s->shunt_ohm) || s->shunt_ohm <= 0)
		return wb_error_invalid(ret_err, "shunt_ohm",
		                        "shunt resistance must be above 0 ohm");
	if (!isfinite(s->shunt_gain) || s->shunt_gain <= 0)
		return wb_error_invalid(ret_err, "shunt_gain", "shunt gain must be above 0");
	if (!isfinite(s->threshold_v))
		return wb_error_invalid(ret_err, "threshold_v", "trigger threshold must be finite");
	if (!isfinite(s->hysteresis_v) || s->hysteresis_v < 0)
		return wb_error_invalid(ret_err, "hysteresis_v",
		                        "trigger hysteresis must be 0 V or more");
	if (!isfinite(s->min_pulse_s) || s->min_pulse_s < 0)
		return wb_error_invalid(ret_err, "min_pulse_s",
		                        "minimum trigger pulse must be 0 s or more");
	return wb_analysis_freq_tolerance_check(s->freq_tolerance_pct, ret_err);
}

wb_analysis *wb_analysis_new(const struct wb_analysis_setup *setup, wb_error *ret_err)
{
	wb_analysis *a;

	if (wb_analysis_setup_check(setup, ret_err) < 0)
		return NULL;
	a = calloc(1, sizeof(*a));
	if (!a) {
		wb_error_errno(ret_err, ENOMEM, NULL);
		return NULL;
	}
	a->s = *setup;
	a->m = (size_t)llround(setup->rate_hz / setup->freq_hz);
	return a;
}

static void free_results(wb_analysis *a)
{
	free(a->rep_means);
	free(a->rep_results);
	free(a->ens);
	free(a->pens);
	free(a->filtered);
	free(a->lift_sd);
	a->rep_means = a->ens = a->pens = a->filtered = a->lift_sd = NULL;
	a->rep_results = NULL;
}

wb_analysis *wb_analysis_free(wb_analysis *a)
{
	if (!a)
		return NULL;
	for (size_t i = 0; i < a->nreps; i++) {
		free(a->reps[i].lift);
		free(a->reps[i].power);
	}
	free(a->reps);
	free_results(a);
	free(a);
	return NULL;
}

size_t wb_analysis_reps(const wb_analysis *a)
{
	return a->nreps;
}

const struct wb_rep_result *wb_analysis_rep(const wb_analysis *a, size_t i)
{
	return i < a->nreps ? &a->reps[i].r : NULL;
}

static bool all_finite(const double *x, size_t n)
{
	for (size_t i = 0; i < n; i++)
		if (!isfinite(x[i]))
			return false;
	return true;
}

/*
 * Step 4's checks: every cycle within WB_ANALYSIS_CYCLE_SPREAD of the
 * median length (spurious or missed edges), then the measured frequency
 * within the tolerance of the nominal one (a wrong --freq).
 */
static int check_cycles(const struct wb_analysis_setup *s, size_t idx, const double *edges,
                        size_t nedges, double freq_hz, wb_error *ret_err)
{
	size_t ncyc = nedges - 1;
	double med, *len = malloc(ncyc * sizeof(double));
	int r;

	if (!len)
		return -ENOMEM;
	for (size_t j = 0; j < ncyc; j++)
		len[j] = edges[j + 1] - edges[j];
	r = wb_stats_median(len, ncyc, &med);
	free(len);
	if (r < 0)
		return r;
	for (size_t j = 0; j < ncyc; j++) {
		double d = edges[j + 1] - edges[j];
		if (fabs(d - med) > WB_ANALYSIS_CYCLE_SPREAD * med)
			return wb_error_invalid(ret_err, NULL,
			                        "repetition %zu: cycle %zu lasts %.1f samples, beyond "
			                        "+-%.0f %% of the median %.1f: spurious or missed crank "
			                        "trigger edges (the rig's trigger.hysteresis_v and "
			                        "trigger.min_pulse_s reject noise)",
			                        idx, j + 1, d, 100 * WB_ANALYSIS_CYCLE_SPREAD, med);
	}
	if (fabs(freq_hz - s->freq_hz) > s->freq_tolerance_pct / 100 * s->freq_hz)
		return wb_error_invalid(ret_err, NULL,
		                        "repetition %zu: measured at %.4g Hz, more than %g %% from "
		                        "the nominal %g Hz",
		                        idx, freq_hz, s->freq_tolerance_pct, s->freq_hz);
	return 0;
}

int wb_analysis_add(wb_analysis *a, const struct wb_rep *rep, wb_error *ret_err)
{
	const struct wb_analysis_setup *s = &a->s;
	size_t idx = a->nreps + 1, n, ntare, nedges, ncyc;
	double *lift = NULL, *power = NULL, *edges = NULL;
	const double *ch[9];
	struct rep r;
	int ret;

	memset(&r, 0, sizeof(r));

	if (!rep)
		return wb_error_invalid(ret_err, NULL, "repetition %zu: no data", idx);
	n = rep->n;
	memcpy(ch, rep->gauge, sizeof(rep->gauge));
	ch[6] = rep->v_motor;
	ch[7] = rep->v_shunt;
	ch[8] = rep->trigger;
	for (int c = 0; c < 9; c++) {
		if (!ch[c])
			return wb_error_invalid(ret_err, NULL, "repetition %zu: channel %d missing",
			                        idx, c);
		if (!all_finite(ch[c], n))
			return wb_error_invalid(ret_err, NULL,
			                        "repetition %zu: channel %d has a sample that is not a finite number",
			                        idx, c);
	}
	ntare = wb_analysis_tare_samples(s->tare_s, s->rate_hz);
	if (n < ntare + 2)
		return wb_error_invalid(ret_err, NULL,
		                        "repetition %zu: %zu samples, shorter than its tare window (%zu)",
		                        idx, n, ntare);

	/* Step 1: tare, from the samples as recorded. */
	{
		const double *const *tg = rep->tare_gauge[0] ? rep->tare_gauge : rep->gauge;
		size_t nt = ntare;
		if (rep->tare_gauge[0]) {
			nt = wb_analysis_tare_samples(s->tare_s, rep->tare_rate_hz);
			for (int g = 0; g < WB_GAUGES; g++)
				if (!rep->tare_gauge[g] || !all_finite(rep->tare_gauge[g], nt))
					nt = 0;
			if (nt == 0 || nt > rep->tare_n)
				return wb_error_invalid(ret_err, NULL,
				                        "repetition %zu: its tare window at %g Hz is not "
				                        "in its %zu recorded samples",
				                        idx, rep->tare_rate_hz, rep->tare_n);
		}
		for (int g = 0; g < WB_GAUGES; g++) {
			double sum = 0;
			for (size_t i = 0; i < nt; i++)
				sum += tg[g][i];
			r.r.bias_v[g] = sum / (double)nt;
			if (!isfinite(r.r.bias_v[g]))
				return wb_error_invalid(ret_err, NULL,
				                        "repetition %zu: channel sg%d: its tare mean is "
				                        "not a finite number of volts",
				                        idx, g);
		}
	}

	lift = malloc(n * sizeof(double));
	power = malloc(n * sizeof(double));
	edges = malloc((n / 2 + 1) * sizeof(double));
	if (!lift || !power || !edges) {
		ret = -ENOMEM;
		goto fail;
	}

	/* Steps 2 and 3: the lift row of C (v - bias), and V·I. */
	{
		const double *row = s->cal[s->lift_axis];
		double k[WB_GAUGES], off = 0;
		for (int g = 0; g < WB_GAUGES; g++) {
			k[g] = s->lift_sign * row[g];
			off += k[g] * r.r.bias_v[g];
		}
		for (size_t i = 0; i < n; i++)
			lift[i] = k[0] * rep->gauge[0][i] + k[1] * rep->gauge[1][i] +
			          k[2] * rep->gauge[2][i] + k[3] * rep->gauge[3][i] +
			          k[4] * rep->gauge[4][i] + k[5] * rep->gauge[5][i] - off;
		double per_w = 1 / (s->shunt_ohm * s->shunt_gain);
		for (size_t i = 0; i < n; i++)
			power[i] = rep->v_motor[i] * rep->v_shunt[i] * per_w;

		/* Finite samples can still make an infinite lift or power, or
		 * one whose square, summed over a run, overflows: bad input,
		 * named by the channel that made it. */
		for (size_t i = 0; i < n; i++) {
			if (fabs(lift[i]) <= WB_ANALYSIS_MAX_VALUE)
				continue;
			/* The gauge whose share, bias included, is largest. */
			int worst = 0;
			double most = -1;
			for (int g = 0; g < WB_GAUGES; g++) {
				double part = fabs(k[g] * (rep->gauge[g][i] - r.r.bias_v[g]));
				if (!(part <= most)) {
					most = part;
					worst = g;
				}
			}
			ret = wb_error_invalid(ret_err, NULL,
			                       "repetition %zu: channel sg%d (%g V at sample %zu, tare "
			                       "mean %g V) gives a lift beyond %g N: not a force",
			                       idx, worst, rep->gauge[worst][i], i + 1,
			                       r.r.bias_v[worst], WB_ANALYSIS_MAX_VALUE);
			goto fail;
		}
		for (size_t i = 0; i < n; i++) {
			if (fabs(power[i]) <= WB_ANALYSIS_MAX_VALUE)
				continue;
			bool motor = fabs(rep->v_motor[i]) >= fabs(rep->v_shunt[i]);
			ret = wb_error_invalid(ret_err, NULL,
			                       "repetition %zu: channel %s reads %g V at sample %zu: "
			                       "the power it gives is beyond %g W",
			                       idx, motor ? "v_motor" : "v_shunt",
			                       motor ? rep->v_motor[i] : rep->v_shunt[i], i + 1,
			                       WB_ANALYSIS_MAX_VALUE);
			goto fail;
		}
	}

	/* Step 4: crank cycles after tare + settle. */
	ret = wb_edges_find(rep->trigger, n, s->threshold_v, s->hysteresis_v,
	                    s->min_pulse_s * s->rate_hz, (s->tare_s + s->settle_s) * s->rate_hz,
	                    edges, n / 2 + 1, &nedges);
	if (ret < 0)
		goto fail;
	if (nedges < 2) {
		ret = wb_error_invalid(ret_err, NULL,
		                       "repetition %zu: %zu crank trigger edge%s after tare and "
		                       "settle, no whole cycle (threshold %g V)",
		                       idx, nedges, nedges == 1 ? "" : "s", s->threshold_v);
		goto fail;
	}
	ncyc = nedges - 1;
	r.r.edges = nedges;
	r.r.cycles = ncyc;
	r.r.freq_hz = s->rate_hz * (double)ncyc / (edges[nedges - 1] - edges[0]);
	ret = check_cycles(s, idx, edges, nedges, r.r.freq_hz, ret_err);
	if (ret < 0)
		goto fail;

	/* Step 5: phase-normalise both channels on the same edges. */
	r.lift = malloc(ncyc * a->m * sizeof(double));
	r.power = malloc(ncyc * a->m * sizeof(double));
	if (!r.lift || !r.power) {
		ret = -ENOMEM;
		goto fail;
	}
	{
		const double *in[2] = { lift, power };
		double *out[2] = { r.lift, r.power };
		ret = wb_cycles_normalise_multi(in, 2, n, edges, nedges, a->m, out);
		if (ret < 0)
			goto fail;
	}

	if (a->nreps == a->cap) {
		size_t cap = a->cap ? 2 * a->cap : 16;
		struct rep *p = realloc(a->reps, cap * sizeof(*p));
		if (!p) {
			ret = -ENOMEM;
			goto fail;
		}
		a->reps = p;
		a->cap = cap;
	}
	a->reps[a->nreps++] = r;
	free(lift);
	free(power);
	free(edges);
	return 0;

fail:
	if (ret != -EINVAL)
		wb_error_errno(ret_err, -ret, NULL);
	free(r.lift);
	free(r.power);
	free(lift);
	free(power);
	free(edges);
	return ret;
}

int wb_analysis_run(wb_analysis *a, const struct wb_filter_settings *filter, struct wb_result *ret,
                    wb_error *ret_err)
{
	const struct wb_analysis_setup *s = &a->s;
	size_t R = a->nreps, m = a->m, nc, len;
	const double **lifts = NULL, **powers = NULL;
	wb_cheby2 *f = NULL;
	wb_filtfilt *z = NULL;
	double stop_hz, ens_rate;
	const char *why, *cut_field;
	enum wb_cheby2_param param;
	wb_cycle_metrics cm;
	double *tmp = NULL, cis[3];
	int r;

	if (R == 0)
		return wb_error_invalid(ret_err, NULL, "no repetition to analyse");
	if (!filter)
		return wb_error_invalid(ret_err, NULL, "no filter settings");
	cut_field = filter->cutoff_hz > 0 ? "cutoff_hz" : "cutoff_mult";
	if (filter->cutoff_hz > 0)
		stop_hz = filter->cutoff_hz;
	else if (isfinite(filter->cutoff_mult) && filter->cutoff_mult > 0)
		stop_hz = filter->cutoff_mult * s->freq_hz;
	else
		return wb_error_invalid(ret_err, cut_field,
		                        "cut-off must be given in Hz or as a multiple of "
		                        "the flapping frequency above 0");
	ens_rate = (double)m * s->freq_hz;
	if (!isfinite(stop_hz) || stop_hz >= ens_rate / 2)
		return wb_error_invalid(ret_err, cut_field,
		                        "cut-off %g Hz must lie below half the ensemble rate "
		                        "(%g Hz, %zu samples a cycle at %g Hz)",
		                        stop_hz, ens_rate / 2, m, s->freq_hz);
	if (wb_cheby2_check(filter->order, filter->atten_db, stop_hz, ens_rate, &param, &why) < 0)
		return wb_error_invalid(ret_err,
		                        param == WB_CHEBY2_ORDER   ? "order"
		                        : param == WB_CHEBY2_ATTEN ? "atten_db"
		                                                   : cut_field,
		                        "filter: %s", why);
	/* Designed before anything is allocated: a filter whose impulse
	 * response takes longer to die out than the cyclic extension may be
	 * would need terabytes (sosfilt.h). */
	f = wb_cheby2_new(filter->order, filter->atten_db, stop_hz, ens_rate);
	if (!f)
		return wb_error_errno(ret_err, errno, NULL);
	{
		size_t settle = wb_cheby2_settle_samples(f, 1e-12);
		if (settle > WB_FILTFILT_MAX_SETTLE) {
			wb_cheby2_free(f);
			return wb_error_invalid(ret_err,
			                        filter->atten_db > 200 ? "atten_db" : cut_field,
			                        "filter: order %u, %g dB from %g Hz at %g Hz rings for "
			                        "more than %zu samples (%.3g s) before it dies out: move "
			                        "the cut-off away from 0 Hz and from half that rate, or "
			                        "lower the attenuation",
			                        filter->order, filter->atten_db, stop_hz, ens_rate,
			                        WB_FILTFILT_MAX_SETTLE,
			                        (double)WB_FILTFILT_MAX_SETTLE / ens_rate);
		}
	}

	/* Step 6: the first Nc cycles of every repetition. */
	nc = a->reps[0].r.cycles;
	for (size_t i = 1; i < R; i++)
		if (a->reps[i].r.cycles < nc)
			nc = a->reps[i].r.cycles;
	len = nc * m;

	free_results(a);
	lifts = malloc(R * sizeof(*lifts));
	powers = malloc(R * sizeof(*powers));
	a->rep_means = malloc(R * sizeof(double));
	a->rep_results = malloc(R * sizeof(*a->rep_results));
	a->ens = malloc(len * sizeof(double));
	a->pens = malloc(len * sizeof(double));
	a->filtered = malloc(len * sizeof(double));
	a->lift_sd = calloc(len, sizeof(double));
	tmp = malloc((2 * len > 3 * R ? 2 * len : 3 * R) * sizeof(double));
	if (!lifts || !powers || !a->rep_means || !a->rep_results || !a->ens || !a->pens ||
	    !a->filtered || !a->lift_sd || !tmp) {
		r = -ENOMEM;
		goto out;
	}
	for (size_t i = 0; i < R; i++) {
		lifts[i] = a->reps[i].lift;
		powers[i] = a->reps[i].power;
	}
	r = wb_cycles_ensemble(lifts, R, nc, m, a->ens);
	if (r >= 0)
		r = wb_cycles_ensemble(powers, R, nc, m, a->pens);
	if (r >= 0)
		r = wb_cycles_rep_means(lifts, R, nc, m, a->rep_means);
	if (r < 0)
		goto out;
	for (size_t i = 0; i < R; i++)
		a->rep_results[i] = a->reps[i].r;

	/* Step 7: zero-phase over the cycle-locked ensemble, no edges. */
	z = wb_filtfilt_new(f, len);
	if (!z) {
		r = -errno;
		goto out;
	}
	r = wb_filtfilt_run_cyclic(z, a->ens, a->filtered, len, m);
	if (r < 0)
		goto out;

	/* The spread across repetitions, point by point (Welford's update:
	 * tmp holds the running mean, lift_sd the sum of squares). */
	{
		double *mean = tmp, *y = tmp + len;
		memset(mean, 0, len * sizeof(double));
		for (size_t i = 0; i < R; i++) {
			r = wb_filtfilt_run_cyclic(z, a->reps[i].lift, y, len, m);
			if (r < 0)
				goto out;
			double peak = y[0];
			for (size_t k = 1; k < len; k++)
				peak = fmax(peak, y[k]);
			a->rep_results[i].peak_lift_n = peak;
			for (size_t k = 0; k < len; k++) {
				double d = y[k] - mean[k];
				mean[k] += d / (double)(i + 1);
				a->lift_sd[k] += d * (y[k] - mean[k]);
			}
		}
		for (size_t k = 0; k < len; k++)
			a->lift_sd[k] = R > 1 ? sqrt(a->lift_sd[k] / (double)(R - 1)) : (double)NAN;
	}

	/* Step 8. */
	r = wb_stats_cycle_metrics(a->ens, a->filtered, len, a->rep_means, R, &cm);
	if (r < 0)
		goto out;
	/* The other metrics' intervals, from each repetition's own values. */
	{
		double *per = tmp, *pw = tmp + R, *pl = tmp + 2 * R;
		r = wb_cycles_rep_means(powers, R, nc, m, per);
		if (r < 0)
			goto out;
		for (size_t i = 0; i < R; i++) {
			a->rep_results[i].mean_lift_n = a->rep_means[i];
			a->rep_results[i].mean_power_w = per[i];
			pw[i] = a->rep_means[i] / per[i];
			pl[i] = pw[i] * 1000 / G0;
			per[i] = a->rep_results[i].peak_lift_n;
		}
		if (R < 2 || wb_stats_ci95(per, R, &cis[0]) < 0 ||
		    wb_stats_ci95(pw, R, &cis[1]) < 0 || wb_stats_ci95(pl, R, &cis[2]) < 0)
			cis[0] = cis[1] = cis[2] = (double)NAN;
	}

	memset(ret, 0, sizeof(*ret));
	ret->mean_lift_n = cm.mean;
	ret->peak_lift_n = cm.peak;
	ret->min_lift_n = cm.min;
	ret->rep_sd_n = cm.rep_sd;
	ret->ci95_n = cm.ci95;
	wb_stats_mean(a->pens, len, &ret->mean_power_w);
	ret->energy_per_cycle_j = ret->mean_power_w / s->freq_hz;
	ret->lift_per_watt = ret->mean_lift_n / ret->mean_power_w;
	ret->power_loading_g_per_w = ret->mean_lift_n * 1000 / G0 / ret->mean_power_w;
	ret->peak_lift_ci95_n = cis[0];
	ret->lift_per_watt_ci95 = cis[1];
	ret->power_loading_ci95_g_per_w = cis[2];
	ret->cycles = nc;
	ret->samples_per_cycle = m;
	ret->reps = R;
	ret->freq_hz = s->freq_hz;
	ret->stopband_hz = stop_hz;
	ret->ensemble_rate_hz = ens_rate;
	ret->order = filter->order;
	ret->atten_db = filter->atten_db;
	ret->rep_mean_lift_n = a->rep_means;
	ret->rep = a->rep_results;
	ret->lift_n = a->filtered;
	ret->lift_sd_n = a->lift_sd;
	ret->lift_raw_n = a->ens;
	ret->power_w = a->pens;
	r = 0;
out:
	if (r < 0)
		wb_error_errno(ret_err, -r, NULL);
	free(tmp);
	free(lifts);
	free(powers);
	wb_filtfilt_free(z);
	wb_cheby2_free(f);
	return r;
}
