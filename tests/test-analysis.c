/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * The analysis of a run on repetitions generated with a known answer
 * (linear interpolation in step 5 costs (pi h f / rate)^2 / 2 of harmonic
 * h, so the harmonics fall as 1/h^2 and rates start at 2 kHz):
 * lift and power as known functions of the crank phase, turned into gauge
 * volts through the inverse of a random calibration matrix, plus a bias;
 * frequencies 5-25 Hz, several rates, repetitions with offsets whose
 * standard deviation and confidence interval are known.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <errno.h>
#include <math.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

#include "analysis.h"
#include "cheby2.h"
#include "stats.h"
#include "testutil.h"

#define HARM 4

struct truth {
	double rate_hz, freq_hz, true_freq_hz, phase0;
	double lift0, amp[HARM + 1], ph[HARM + 1];
	double v0, va, i0, ia; /* motor volts and amps: v0 + va sin, i0 + ia sin */
	double cal[6][6], inv[6][6], bias[6];
	unsigned axis;
	double sign;
	double duty, trig_noise_v; /* trigger: high for duty of a cycle; gaussian noise */
};

static void invert6(double a[6][6], double out[6][6])
{
	double m[6][12];
	for (int i = 0; i < 6; i++)
		for (int j = 0; j < 12; j++)
			m[i][j] = j < 6 ? a[i][j] : (j - 6 == i);
	for (int c = 0; c < 6; c++) {
		int p = c;
		for (int r = c + 1; r < 6; r++)
			if (fabs(m[r][c]) > fabs(m[p][c]))
				p = r;
		for (int j = 0; j < 12; j++) {
			double t = m[c][j];
			m[c][j] = m[p][j];
			m[p][j] = t;
		}
		for (int r = 0; r < 6; r++) {
			if (r == c)
				continue;
			double k = m[r][c] / m[c][c];
			for (int j = 0; j < 12; j++)
				m[r][j] -= k * m[c][j];
		}
	}
	for (int i = 0; i < 6; i++)
		for (int j = 0; j < 6; j++)
			out[i][j] = m[i][j + 6] / m[i][i];
}

static void make_truth(struct truth *t)
{
	static const double rates[] = { 2000, 2000, 4000, 5000, 10000 };
	memset(t, 0, sizeof(*t));
	t->rate_hz = rates[tu_int(0, 4)];
	t->freq_hz = tu_uniform(5, 25);
	t->true_freq_hz = t->freq_hz * tu_uniform(0.995, 1.005);
	t->phase0 = tu_uniform(0, 1);
	t->lift0 = tu_uniform(0.05, 1);
	for (int h = 1; h <= HARM; h++) {
		t->amp[h] = tu_uniform(0, 2) / (h * h);
		t->ph[h] = tu_uniform(0, 2 * M_PI);
	}
	t->v0 = tu_uniform(3, 6);
	t->va = tu_uniform(0, 0.5);
	t->i0 = tu_uniform(0.05, 0.3);
	t->ia = tu_uniform(0, 0.05);
	for (int i = 0; i < 6; i++)
		for (int j = 0; j < 6; j++)
			t->cal[i][j] = (i == j ? tu_uniform(5, 50) : 0) + tu_uniform(-3, 3);
	invert6(t->cal, t->inv);
	for (int g = 0; g < 6; g++)
		t->bias[g] = tu_uniform(-0.3, 0.3);
	t->axis = tu_int(0, 5);
	t->sign = tu_int(0, 1) ? 1 : -1;
	t->duty = 0.1;
}

static double lift_at(const struct truth *t, double phase, double offset)
{
	double l = t->lift0 + offset;
	for (int h = 1; h <= HARM; h++)
		l += t->amp[h] * sin(2 * M_PI * h * phase + t->ph[h]);
	return l;
}

/*
 * A repetition: tare with the motor off, then flapping. The trigger rises
 * as a ramp over two samples, so linear interpolation locates it exactly.
 */
struct gen {
	double *ch[9];
	size_t n;
};

static void make_rep(const struct truth *t, double tare_s, double total_s, double offset,
                     struct gen *g)
{
	size_t n = (size_t)(total_s * t->rate_hz);
	g->n = n;
	for (int c = 0; c < 9; c++)
		g->ch[c] = malloc(n * sizeof(double));
	for (size_t i = 0; i < n; i++) {
		double time = i / t->rate_hz;
		bool on = time >= tare_s;
		double cycles = (time - tare_s) * t->true_freq_hz + t->phase0;
		double phase = cycles - floor(cycles);
		double F[6] = { 0 };
		if (on) {
			for (int k = 0; k < 6; k++)
				F[k] = 0.1 * sin(2 * M_PI * phase * (k + 1));
			F[t->axis] = t->sign * lift_at(t, phase, offset);
		}
		for (int gg = 0; gg < 6; gg++) {
			double v = t->bias[gg];
			for (int k = 0; k < 6; k++)
				v += t->inv[gg][k] * F[k];
			g->ch[gg][i] = v;
		}
		double s = sin(2 * M_PI * phase);
		g->ch[6][i] = on ? t->v0 + t->va * s : 0;
		/* shunt amplifier: I * R * gain, R = 0.1, gain = 20 */
		g->ch[7][i] = on ? (t->i0 + t->ia * s) * 0.1 * 20 : 0;
		/* trigger: 0 V, rising linearly to 5 V over the first 2 samples of
		 * a cycle, high for a tenth of it */
		double into = phase / t->true_freq_hz * t->rate_hz; /* samples into the cycle */
		g->ch[8][i] = !on ? 0 : into < 2 ? 2.5 * into : phase < t->duty ? 5 : 0;
		if (t->trig_noise_v > 0)
			g->ch[8][i] += t->trig_noise_v * tu_gauss();
	}
}

static void free_rep(struct gen *g)
{
	for (int c = 0; c < 9; c++)
		free(g->ch[c]);
}

static void setup_from(const struct truth *t, struct wb_analysis_setup *s)
{
	memset(s, 0, sizeof(*s));
	s->rate_hz = t->rate_hz;
	s->freq_hz = t->freq_hz;
	s->tare_s = 0.5;
	s->settle_s = 0.5;
	memcpy(s->cal, t->cal, sizeof(s->cal));
	s->lift_axis = t->axis;
	s->lift_sign = t->sign;
	s->shunt_ohm = 0.1;
	s->shunt_gain = 20;
	s->threshold_v = 2.5;
	s->hysteresis_v = 0.5;
	s->freq_tolerance_pct = 10;
}

static struct wb_rep rep_of(const struct gen *g)
{
	struct wb_rep r;
	memset(&r, 0, sizeof(r));
	for (int c = 0; c < 6; c++)
		r.gauge[c] = g->ch[c];
	r.v_motor = g->ch[6];
	r.v_shunt = g->ch[7];
	r.trigger = g->ch[8];
	r.n = g->n;
	return r;
}

static void test_known_runs(void **state)
{
	for (int c = 0; c < 25; c++) {
		struct truth t;
		struct wb_analysis_setup s;
		struct wb_result res;
		size_t R = tu_int(2, 10);
		double offs[10], rep_mean_sd, ci;
		make_truth(&t);
		setup_from(&t, &s);
		wb_analysis *a = wb_analysis_new(&s, NULL);
		assert_non_null(a);

		double mean_off = 0;
		for (size_t r = 0; r < R; r++) {
			struct gen g;
			offs[r] = tu_uniform(-0.02, 0.02);
			mean_off += offs[r] / R;
			make_rep(&t, 0.5, tu_uniform(2.5, 4), offs[r], &g);
			struct wb_rep rp = rep_of(&g);
			assert_int_equal(wb_analysis_add(a, &rp, NULL), 0);
			free_rep(&g);
		}
		assert_int_equal(wb_analysis_reps(a), R);
		struct wb_filter_settings fs = { tu_int(2, 8), tu_uniform(30, 60),
			                         tu_uniform(4, 12), 0 };
		wb_error err;
		int rr = wb_analysis_run(a, &fs, &res, &err);
		if (rr < 0)
			fail_msg("%s", err.message);

		size_t M = (size_t)llround(t.rate_hz / t.freq_hz);
		assert_int_equal(res.samples_per_cycle, M);
		assert_int_equal(res.reps, R);
		/* Harmonics average out over whole cycles: the mean is lift0. */
		double want = t.lift0 + mean_off;
		if (fabs(res.mean_lift_n - want) > 2e-3 * t.lift0 + 1e-9)
			fail_msg("f %g Hz rate %g: mean lift %.9g, truth %.9g", t.freq_hz,
			         t.rate_hz, res.mean_lift_n, want);
		/* Per-repetition means carry the offsets; their spread is known. */
		wb_stats_sd(offs, R, &rep_mean_sd);
		wb_stats_ci95(offs, R, &ci);
		assert_true(fabs(res.rep_sd_n - rep_mean_sd) < 1e-3 * rep_mean_sd + 1e-5);
		assert_true(fabs(res.ci95_n - ci) < 1e-3 * ci + 1e-5);
		for (size_t r = 0; r < R; r++) {
			assert_true(fabs(res.rep_mean_lift_n[r] - (t.lift0 + offs[r])) <
			            2e-3 * t.lift0 + 1e-9);
			assert_true(fabs(res.rep[r].freq_hz - t.true_freq_hz) <
			            1e-6 * t.true_freq_hz);
			for (int g = 0; g < 6; g++)
				assert_true(fabs(res.rep[r].bias_v[g] - t.bias[g]) < 1e-12);
		}
		/* Power: mean of (v0 + va s)(i0 + ia s) over whole cycles. */
		double pw = t.v0 * t.i0 + t.va * t.ia / 2;
		/* Every repetition has that power: the interval of lift per watt
		 * is the lift's over the power, power loading's in g. */
		assert_true(fabs(res.lift_per_watt_ci95 - ci / pw) < 5e-3 * ci / pw + 1e-6);
		assert_true(fabs(res.power_loading_ci95_g_per_w - ci / pw * 1000 / 9.80665) <
		            5e-3 * ci / pw * 1000 / 9.80665 + 1e-4);
		assert_true(res.peak_lift_ci95_n >= 0);
		for (size_t r = 0; r < R; r++)
			assert_true(fabs(res.rep[r].mean_power_w - pw) < 2e-3 * pw);
		assert_true(fabs(res.mean_power_w - pw) < 2e-3 * pw);
		assert_true(fabs(res.lift_per_watt - res.mean_lift_n / res.mean_power_w) < 1e-12);
		assert_true(fabs(res.power_loading_g_per_w -
		                 res.mean_lift_n * 1000 / 9.80665 / res.mean_power_w) < 1e-9);
		assert_true(fabs(res.energy_per_cycle_j - res.mean_power_w / t.freq_hz) < 1e-12);

		/* The filtered ensemble is each harmonic times |H|^2, in phase. */
		wb_cheby2 *f = wb_cheby2_new(fs.order, fs.atten_db, fs.cutoff_mult * t.freq_hz,
		                             M * t.freq_hz);
		double peak = -HUGE_VAL, lo = HUGE_VAL, e = 0;
		for (size_t k = 0; k < res.cycles * M; k++) {
			/* Point k is at phase (k mod M) / M after its edge, which the
			 * trigger ramp puts one sample after phase 0. */
			double ph = (double)(k % M) / M + t.true_freq_hz / t.rate_hz;
			double v = t.lift0 + mean_off;
			for (int h = 1; h <= HARM; h++) {
				double hz = h * M * t.freq_hz / M;
				double gain = hz < M * t.freq_hz / 2
				                      ? pow(10, wb_cheby2_response_db(f, hz) / 10)
				                      : 0;
				v += gain * t.amp[h] * sin(2 * M_PI * h * ph + t.ph[h]);
			}
			e = fmax(e, fabs(res.lift_n[k] - v));
			peak = fmax(peak, v);
			lo = fmin(lo, v);
		}
		if (e > 5e-3 * (peak - lo))
			fail_msg("f %g Hz rate %g M %zu: filtered ensemble off by %g (range %g)",
			         t.freq_hz, t.rate_hz, M, e, peak - lo);
		assert_true(fabs(res.peak_lift_n - peak) < 5e-3 * (peak - lo));
		assert_true(fabs(res.min_lift_n - lo) < 5e-3 * (peak - lo));
		wb_cheby2_free(f);

		/* The band: repetitions differ by their offsets alone, which a
		 * low-pass keeps, so the spread is their sd at every point. */
		for (size_t k = 0; k < res.cycles * M; k += 7)
			if (fabs(res.lift_sd_n[k] - rep_mean_sd) > 0.05 * rep_mean_sd + 1e-4)
				fail_msg("sd band %g at %zu, repetitions' sd %g", res.lift_sd_n[k],
				         k, rep_mean_sd);

		/* Another filter on the same repetitions: the mean cannot change. */
		struct wb_filter_settings fs2 = { 2, 20, 0, 3 * t.freq_hz };
		double mean1 = res.mean_lift_n;
		assert_int_equal(wb_analysis_run(a, &fs2, &res, NULL), 0);
		assert_true(res.mean_lift_n == mean1);
		assert_true(fabs(res.stopband_hz - 3 * t.freq_hz) < 1e-12);
		wb_analysis_free(a);
	}
}

static void test_bad_input(void **state)
{
	struct truth t;
	struct wb_analysis_setup s;
	struct wb_result res;
	struct gen g;
	struct wb_rep rp;

	make_truth(&t);
	setup_from(&t, &s);

	/* Bad setups, each named. */
	static const struct {
		const char *field;
	} fields[] = { { "rate_hz" },   { "freq_hz" },   { "tare_s" }, { "lift_axis" },
		       { "lift_sign" }, { "shunt_ohm" }, { "cal" } };
	struct wb_analysis_setup b[7];
	wb_error e;
	for (int i = 0; i < 7; i++)
		b[i] = s;
	b[0].rate_hz = 0;
	b[1].freq_hz = s.rate_hz;
	b[2].tare_s = -1;
	b[3].lift_axis = 6;
	b[4].lift_sign = 0.5;
	b[5].shunt_ohm = 0;
	b[6].cal[2][3] = (double)NAN;
	for (int i = 0; i < 7; i++) {
		memset(&e, 0, sizeof(e));
		errno = 0;
		assert_null(wb_analysis_new(&b[i], &e));
		assert_int_equal(errno, EINVAL);
		assert_int_equal(wb_analysis_setup_check(&b[i], NULL), -EINVAL);
		assert_string_equal(e.field, fields[i].field);
		assert_int_equal(e.kind, WB_ERROR_INPUT);
	}
	assert_int_equal(wb_analysis_setup_check(&s, NULL), 0);
	assert_null(wb_analysis_free(NULL));

	wb_analysis *a = wb_analysis_new(&s, NULL);
	struct wb_filter_settings fs = { 4, 40, 8, 0 };
	assert_int_equal(wb_analysis_run(a, &fs, &res, &e), -EINVAL);
	assert_non_null(strstr(e.message, "no repetition"));

	/* Shorter than the tare window. */
	make_rep(&t, 0.5, 0.2, 0, &g);
	rp = rep_of(&g);
	assert_int_equal(wb_analysis_add(a, &rp, &e), -EINVAL);
	assert_non_null(strstr(e.message, "tare"));
	assert_int_equal(strncmp(e.message, "repetition 1: ", 14), 0);
	free_rep(&g);

	/* No edges: trigger never rises. */
	make_rep(&t, 0.5, 3, 0, &g);
	memset(g.ch[8], 0, g.n * sizeof(double));
	rp = rep_of(&g);
	assert_int_equal(wb_analysis_add(a, &rp, &e), -EINVAL);
	assert_non_null(strstr(e.message, "no whole cycle"));
	free_rep(&g);

	/* A NaN sample. */
	make_rep(&t, 0.5, 3, 0, &g);
	g.ch[3][100] = (double)NAN;
	rp = rep_of(&g);
	assert_int_equal(wb_analysis_add(a, &rp, &e), -EINVAL);
	assert_non_null(strstr(e.message, "channel 3"));
	g.ch[3][100] = 0;
	/* A success leaves the error alone. */
	wb_error keep = e;
	assert_int_equal(wb_analysis_add(a, &rp, &e), 0);
	assert_memory_equal(&e, &keep, sizeof(e));
	free_rep(&g);

	/* One repetition: no spread. */
	assert_int_equal(wb_analysis_run(a, &fs, &res, &e), 0);
	assert_true(isnan(res.rep_sd_n) && isnan(res.ci95_n));
	assert_true(isnan(res.lift_sd_n[0]));
	assert_true(isnan(res.lift_per_watt_ci95) && isnan(res.peak_lift_ci95_n) &&
	            isnan(res.power_loading_ci95_g_per_w));
	assert_true(isfinite(res.mean_lift_n));

	/* Filter edge at or above half the ensemble rate, bad order, no cut-off:
	 * each names the setting. */
	struct wb_filter_settings bad = { 4, 40, 0, 1e6 };
	assert_int_equal(wb_analysis_run(a, &bad, &res, &e), -EINVAL);
	assert_non_null(strstr(e.message, "half the ensemble rate"));
	assert_string_equal(e.field, "cutoff_hz");
	bad = (struct wb_filter_settings){ 17, 40, 8, 0 };
	assert_int_equal(wb_analysis_run(a, &bad, &res, &e), -EINVAL);
	assert_string_equal(e.field, "order");
	bad = (struct wb_filter_settings){ 4, -1, 8, 0 };
	assert_int_equal(wb_analysis_run(a, &bad, &res, &e), -EINVAL);
	assert_string_equal(e.field, "atten_db");
	bad = (struct wb_filter_settings){ 4, 40, 0, 0 };
	assert_int_equal(wb_analysis_run(a, &bad, &res, &e), -EINVAL);
	assert_string_equal(e.field, "cutoff_mult");
	wb_analysis_free(a);
}

/*
 * The tare window is the first floor(tare_s * rate) samples (DESIGN.md
 * step 1), whole or not: gauges that step by a volt at sample floor(x)
 * give the bias of the samples before it exactly, and one sample more
 * would show.
 */
static void test_tare_window(void **state)
{
	for (int c = 0; c < 200; c++) {
		struct truth t;
		struct wb_analysis_setup s;
		struct gen g;
		make_truth(&t);
		setup_from(&t, &s);
		/* Whole products half the time, fractional ones otherwise. */
		double x = c % 2 ? (double)tu_int(1, 4000) : tu_uniform(1, 4000);
		s.tare_s = x / t.rate_hz;
		size_t nt = (size_t)floor(s.tare_s * t.rate_hz + 1e-9);
		assert_int_equal(wb_analysis_tare_samples(s.tare_s, t.rate_hz), nt);
		if (c % 2)
			assert_int_equal(nt, (size_t)x);
		make_rep(&t, s.tare_s, s.tare_s + 3, 0, &g);
		for (int k = 0; k < 6; k++)
			for (size_t i = nt; i < g.n; i++)
				g.ch[k][i] += 1.0;
		wb_analysis *a = wb_analysis_new(&s, NULL);
		assert_non_null(a);
		struct wb_rep rp = rep_of(&g);
		wb_error e;
		if (wb_analysis_add(a, &rp, &e) < 0)
			fail_msg("tare %.17g s at %g Hz: %s", s.tare_s, t.rate_hz, e.message);
		for (int k = 0; k < 6; k++)
			if (fabs(wb_analysis_rep(a, 0)->bias_v[k] - t.bias[k]) > 1e-12)
				fail_msg("tare %.17g s at %g Hz (%zu samples): bias %.15g, truth %.15g",
				         s.tare_s, t.rate_hz, nt, wb_analysis_rep(a, 0)->bias_v[k],
				         t.bias[k]);
		wb_analysis_free(a);
		free_rep(&g);
	}
	/* Known products: 0.33335 s at 2 kHz is 666 samples; 0.1 s (not a
	 * binary fraction) at 2 kHz is 200; under one sample is refused. */
	assert_int_equal(wb_analysis_tare_samples(0.33335, 2000), 666);
	assert_int_equal(wb_analysis_tare_samples(0.1, 2000), 200);
	assert_int_equal(wb_analysis_tare_samples(0.3, 10000), 3000);
	assert_int_equal(wb_analysis_tare_samples(0.0004, 2000), 0);
}

/* With tare_gauge given, the bias comes from those samples at their own
 * rate, not from the channels analysed. */
static void test_tare_of_recording(void **state)
{
	struct truth t;
	struct wb_analysis_setup s;
	struct gen g, rec;
	make_truth(&t);
	setup_from(&t, &s);
	make_rep(&t, 0.5, 3, 0, &g);
	/* "Recorded" at another rate: only its tare matters here. */
	struct truth t2 = t;
	t2.rate_hz = 1234.5;
	for (int k = 0; k < 6; k++)
		t2.bias[k] = t.bias[k] + 0.25;
	make_rep(&t2, 0.5, 1, 0, &rec);
	wb_analysis *a = wb_analysis_new(&s, NULL);
	struct wb_rep rp = rep_of(&g);
	for (int k = 0; k < 6; k++)
		rp.tare_gauge[k] = rec.ch[k];
	rp.tare_n = rec.n;
	rp.tare_rate_hz = t2.rate_hz;
	assert_int_equal(wb_analysis_add(a, &rp, NULL), 0);
	for (int k = 0; k < 6; k++)
		assert_true(fabs(wb_analysis_rep(a, 0)->bias_v[k] - t2.bias[k]) < 1e-12);
	/* A recording shorter than its tare window is refused. */
	wb_error e;
	rp.tare_n = 100;
	assert_int_equal(wb_analysis_add(a, &rp, &e), -EINVAL);
	assert_non_null(strstr(e.message, "tare window"));
	wb_analysis_free(a);
	free_rep(&g);
	free_rep(&rec);
}

/*
 * A repetition measured more than the tolerance from the nominal
 * frequency is refused, naming it and both frequencies; one within it is
 * analysed. Over the working range and tolerances of 1-50 %.
 */
static void test_freq_tolerance(void **state)
{
	for (int c = 0; c < 60; c++) {
		struct truth t;
		struct wb_analysis_setup s;
		struct gen g;
		wb_error e;
		make_truth(&t);
		setup_from(&t, &s);
		s.freq_tolerance_pct = c == 0 ? 10 : tu_uniform(1, 50);
		double tol = s.freq_tolerance_pct / 100;
		/* Off by 0.9 or 1.1 of the tolerance, above or below. */
		bool out = c % 2;
		double off = (out ? 1.1 : 0.9) * tol * (tu_int(0, 1) ? 1 : -1);
		s.freq_hz = t.true_freq_hz / (1 + off);
		if (s.freq_hz > s.rate_hz / 4 || s.freq_hz < 1)
			continue;
		make_rep(&t, 0.5, 4, 0, &g);
		wb_analysis *a = wb_analysis_new(&s, &e);
		assert_non_null(a);
		struct wb_rep rp = rep_of(&g);
		/* A first repetition that passes, so the message names the second. */
		if (out) {
			struct wb_analysis_setup s0 = s;
			s0.freq_hz = t.true_freq_hz;
			wb_analysis *a0 = wb_analysis_new(&s0, NULL);
			assert_int_equal(wb_analysis_add(a0, &rp, NULL), 0);
			wb_analysis_free(a0);
			memset(&e, 0, sizeof(e));
			assert_int_equal(wb_analysis_add(a, &rp, &e), -EINVAL);
			char want[64];
			assert_non_null(strstr(e.message, "repetition 1: measured at "));
			snprintf(want, sizeof(want), "from the nominal %g Hz", s.freq_hz);
			assert_non_null(strstr(e.message, want));
			snprintf(want, sizeof(want), "%.4g Hz", t.true_freq_hz);
			assert_non_null(strstr(e.message, want));
			assert_int_equal(e.kind, WB_ERROR_INPUT);
		} else if (wb_analysis_add(a, &rp, &e) < 0) {
			fail_msg("%g %% off with %g %% allowed: %s", off * 100, tol * 100,
			         e.message);
		}
		wb_analysis_free(a);
		free_rep(&g);
	}
	/* The tolerance must be above 0 and at most 50 %. */
	struct truth t;
	struct wb_analysis_setup s;
	wb_error e;
	make_truth(&t);
	setup_from(&t, &s);
	const double badtol[] = { 0, -1, 50.0001, (double)NAN, HUGE_VAL };
	for (size_t i = 0; i < sizeof(badtol) / sizeof(badtol[0]); i++) {
		s.freq_tolerance_pct = badtol[i];
		assert_int_equal(wb_analysis_setup_check(&s, &e), -EINVAL);
		assert_string_equal(e.field, "freq_tolerance_pct");
	}
	s.freq_tolerance_pct = 50;
	assert_int_equal(wb_analysis_setup_check(&s, NULL), 0);
	const double badpulse[] = { -1e-9, (double)NAN, HUGE_VAL };
	for (size_t i = 0; i < sizeof(badpulse) / sizeof(badpulse[0]); i++) {
		s.min_pulse_s = badpulse[i];
		assert_int_equal(wb_analysis_setup_check(&s, &e), -EINVAL);
		assert_string_equal(e.field, "min_pulse_s");
	}
}

/*
 * A trigger with 0.9 V of noise on 5 V pulses: with a little hysteresis
 * and no minimum pulse its spurious edges make cycles of the wrong length,
 * and the repetition is refused for it; with the hysteresis and minimum
 * pulse a rig can set, the same repetition is analysed to the clean
 * trigger's answer. A missed edge (a pulse lost) is refused too.
 */
static void test_noisy_trigger(void **state)
{
	for (int c = 0; c < 12; c++) {
		struct truth t;
		struct wb_analysis_setup s;
		struct gen g, clean;
		wb_error e;
		make_truth(&t);
		t.rate_hz = 2000;
		t.freq_hz = tu_uniform(5, 25);
		t.true_freq_hz = t.freq_hz;
		t.duty = 0.4;
		setup_from(&t, &s);
		make_rep(&t, 0.5, 4, 0, &clean);
		t.trig_noise_v = 0.9;
		make_rep(&t, 0.5, 4, 0, &g);

		wb_analysis *a = wb_analysis_new(&s, NULL);
		struct wb_rep rp = rep_of(&g);
		memset(&e, 0, sizeof(e));
		assert_int_equal(wb_analysis_add(a, &rp, &e), -EINVAL);
		if (!strstr(e.message, "spurious or missed crank trigger edges"))
			fail_msg("%s", e.message);
		assert_non_null(strstr(e.message, "of the median"));
		wb_analysis_free(a);

		/* Hysteresis 2 V (re-arm below 0.5 V: 5.5 sd from 5 V) and a
		 * pulse of at least a tenth of a cycle (a noise spike from 0 V
		 * stays above 0.5 V for k samples with probability 0.29^k). */
		s.hysteresis_v = 2;
		s.min_pulse_s = 0.1 / t.freq_hz;
		a = wb_analysis_new(&s, NULL);
		if (wb_analysis_add(a, &rp, &e) < 0)
			fail_msg("%g Hz: %s", t.freq_hz, e.message);
		wb_analysis *b = wb_analysis_new(&s, NULL);
		struct wb_rep rc = rep_of(&clean);
		assert_int_equal(wb_analysis_add(b, &rc, NULL), 0);
		struct wb_filter_settings fs = { 4, 40, 8, 0 };
		struct wb_result ra, rb;
		assert_int_equal(wb_analysis_run(a, &fs, &ra, NULL), 0);
		double noisy = ra.mean_lift_n;
		assert_int_equal(wb_analysis_run(b, &fs, &rb, NULL), 0);
		/* The noise moves each edge by a fraction of a sample. */
		if (fabs(noisy - rb.mean_lift_n) > 0.01 * fabs(rb.mean_lift_n))
			fail_msg("%g Hz: mean lift %g with the noisy trigger, %g clean", t.freq_hz,
			         noisy, rb.mean_lift_n);
		assert_int_equal(wb_analysis_rep(a, 0)->cycles, wb_analysis_rep(b, 0)->cycles);
		wb_analysis_free(a);
		wb_analysis_free(b);

		/* Pulses lost: two cycles' worth of trigger at 0 V removes at
		 * least one edge, wherever it starts. */
		size_t from = (size_t)((0.5 + 1.5 + tu_unit() / t.freq_hz) * t.rate_hz);
		for (size_t i = from; i < from + (size_t)(2 * t.rate_hz / t.freq_hz); i++)
			clean.ch[8][i] = 0;
		a = wb_analysis_new(&s, NULL);
		rc = rep_of(&clean);
		assert_int_equal(wb_analysis_add(a, &rc, &e), -EINVAL);
		assert_non_null(strstr(e.message, "spurious or missed"));
		wb_analysis_free(a);
		free_rep(&g);
		free_rep(&clean);
	}
}

/*
 * What no stand gives is bad input, named, never a number: samples whose
 * lift or power is beyond any force (1e308 V, or finite values whose
 * squares would overflow), a filter that rings too long to extend by, a
 * cycle too long to hold.
 */
static void test_impossible(void **state)
{
	struct truth t;
	struct wb_analysis_setup s;
	struct gen g;
	wb_error e;

	tu_reseed();
	make_truth(&t);
	setup_from(&t, &s);
	wb_analysis *a = wb_analysis_new(&s, NULL);
	make_rep(&t, 0.5, 3, 0, &g);
	struct wb_rep rp = rep_of(&g);
	/* Where in the 3 s: fractions of the repetition (the tare is its
	 * first sixth). */
	const struct {
		int ch;
		double at;
		double v;
		const char *says;
	} cases[] = {
		{ 3, 0.5, 1e308, "channel sg3 (1e+308 V at sample " },
		{ 3, 0.05, 1e308, "channel sg3 (" }, /* in the tare: its mean is huge */
		{ 0, 0.7, -1e200, "channel sg0 (-1e+200 V" },
		{ 6, 0.6, 1e200, "channel v_motor reads 1e+200 V at sample " },
		{ 7, 0.6, -1e290, "channel v_shunt reads -1e+290 V" },
	};
	for (size_t i = 0; i < sizeof(cases) / sizeof(cases[0]); i++) {
		size_t at = (size_t)(cases[i].at * (double)g.n);
		double keep = g.ch[cases[i].ch][at];
		g.ch[cases[i].ch][at] = cases[i].v;
		if (cases[i].ch == 7)
			g.ch[6][at] = 5; /* a finite product beyond 1e100 W */
		memset(&e, 0, sizeof(e));
		assert_int_equal(wb_analysis_add(a, &rp, &e), -EINVAL);
		if (!strstr(e.message, cases[i].says))
			fail_msg("case %zu: \"%s\" does not say \"%s\"", i, e.message,
			         cases[i].says);
		assert_int_equal(strncmp(e.message, "repetition 1: ", 14), 0);
		assert_int_equal(e.kind, WB_ERROR_INPUT);
		g.ch[cases[i].ch][at] = keep;
	}
	assert_int_equal(wb_analysis_reps(a), 0);
	assert_int_equal(wb_analysis_add(a, &rp, NULL), 0);

	/* Filters that ring for more than the cyclic extension may be. */
	struct wb_result res;
	const struct {
		struct wb_filter_settings fs;
		const char *field;
	} rings[] = {
		{ { 4, 1000, 8, 0 }, "atten_db" },
		{ { 4, 500, 8, 0 }, "atten_db" },
		{ { 4, 40, 1e-9, 0 }, "cutoff_mult" },
		{ { 4, 40, 0, (double)llround(t.rate_hz / t.freq_hz) * t.freq_hz / 2 * (1 - 1e-9) },
		  "cutoff_hz" },
	};
	for (size_t i = 0; i < sizeof(rings) / sizeof(rings[0]); i++) {
		memset(&e, 0, sizeof(e));
		assert_int_equal(wb_analysis_run(a, &rings[i].fs, &res, &e), -EINVAL);
		if (!strstr(e.message, "rings for more than"))
			fail_msg("ring %zu: %s", i, e.message);
		assert_string_equal(e.field, rings[i].field);
	}
	/* What the extension can hold runs. */
	struct wb_filter_settings ok = { 4, 200, 8, 0 };
	assert_int_equal(wb_analysis_run(a, &ok, &res, &e), 0);
	assert_true(isfinite(res.mean_lift_n) && isfinite(res.peak_lift_n));
	wb_analysis_free(a);
	free_rep(&g);

	/* A cycle of more than 2^20 samples. */
	s.freq_hz = s.rate_hz / 2e6;
	assert_int_equal(wb_analysis_setup_check(&s, &e), -EINVAL);
	assert_string_equal(e.field, "freq_hz");
	assert_non_null(strstr(e.message, "the lowest frequency at this rate"));
	s.freq_hz = 1e-308;
	assert_int_equal(wb_analysis_setup_check(&s, &e), -EINVAL);
	s.freq_hz = s.rate_hz / WB_ANALYSIS_MAX_CYCLE_SAMPLES;
	assert_int_equal(wb_analysis_setup_check(&s, NULL), 0);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_known_runs),     cmocka_unit_test(test_bad_input),
		cmocka_unit_test(test_tare_window),    cmocka_unit_test(test_tare_of_recording),
		cmocka_unit_test(test_freq_tolerance), cmocka_unit_test(test_noisy_trigger),
		cmocka_unit_test(test_impossible),
	};
	tu_seed();
	return cmocka_run_group_tests(tests, NULL, NULL);
}
