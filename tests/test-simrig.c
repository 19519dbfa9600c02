/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * lib/simrig: the simulated rig against its own specification (simrig.h)
 * and the invariants of the physics, across the working range (crank 5-30
 * Hz, swing 30-60 deg, k 1-1.5, random calibration matrices and wings):
 *
 *  - the reference figures (the paper's 0.26 N, the golden run's 0.59 W);
 *  - the seed decides every volt, however the frames are asked for;
 *  - the truth over whole cycles equals the steady truth, and so does the
 *    lift the test averages itself over the cycles the trigger marks;
 *  - mean lift scales with f^2 and the wing factor, grows with the swing;
 *  - the lift is positive at mid-stroke on both strokes, dips below zero
 *    at both reversals, peaks several times its mean; quick return;
 *  - the trigger: one rising edge a revolution, where the crank passes
 *    it, periods as wb_simrig_crank_hz() says, jitter as documented;
 *  - the motor: first-order lag of 0.1 s, steady state as V_ss says, not
 *    the nominal gain; drive 0 stops it, static friction holds it;
 *  - C (v - bias) gives back the loads; lift axis and sign;
 *  - the stand's resonance, the hum, the noise: levels and frequencies;
 *  - a 0.5 s tare under the bias drift keeps the mean lift within 0.2 %;
 *  - the acquisition + analysis chain on everything at once;
 *  - every kind of bad configuration and call.
 *
 * Random draws come from testutil.h's generator: WB_SEED=<n> repeats a run.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <cmocka.h>

#include <errno.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "atical.h"
#include "simrig.h"
#include "testutil.h"

#define DNAN ((double)NAN)
#define DINF ((double)INFINITY)

#define RATE 2000.0
#define C9 WB_SIMRIG_CHANNELS
#define CL WB_SIMRIG_LOADS

static void assert_near(double x, double want, double tol, const char *what)
{
	if (!(fabs(x - want) <= tol)) {
		print_error("%s: %.17g, expected %.17g within %g\n", what, x, want, tol);
		fail();
	}
}

static void assert_rel(double x, double want, double rel, const char *what)
{
	assert_near(x, want, rel * fabs(want), what);
}

static void assert_between(double x, double lo, double hi, const char *what)
{
	if (!(x >= lo && x <= hi)) {
		print_error("%s: %.17g, expected %g..%g\n", what, x, lo, hi);
		fail();
	}
}

/* ---- helpers --------------------------------------------------------- */

static double *xmalloc(size_t n)
{
	double *p = malloc(n * sizeof(double));
	assert_non_null(p);
	return p;
}

/* A Nano17-like working matrix: the built-in one with every entry moved
 * by up to 30 % and a little of every gauge added to every axis. */
static void random_cal(double cal[6][6])
{
	wb_simrig_default_cal(cal);
	for (int i = 0; i < 6; i++)
		for (int j = 0; j < 6; j++)
			cal[i][j] = cal[i][j] * tu_uniform(0.7, 1.3) +
			            tu_uniform(-1, 1) * (i < 3 ? 0.5 : 5);
}

/* A random rig across the working range. */
static struct wb_simrig_config random_config(unsigned disable)
{
	struct wb_simrig_config c = {
		.rate_hz = RATE,
		.amplitude_deg = tu_uniform(30, 60),
		.k = tu_int(0, 4) == 0 ? 1 : tu_uniform(1, 1.5),
		.wing_factor = tu_uniform(0.5, 1.5),
		.wing_mass_g = tu_uniform(1.3, 1.8),
		.lever_mm = tu_uniform(-10, 10),
		.disable = disable,
		.seed = tu_next(),
	};
	random_cal(c.cal);
	return c;
}

static void describe(const struct wb_simrig_config *c, double f_hz)
{
	fprintf(stderr, "#   %.3f Hz, swing %.3f deg, k %.4f, wing %.3f, %.3f g\n", f_hz,
	        c->amplitude_deg, c->k, c->wing_factor, c->wing_mass_g);
}

static wb_simrig *make(const struct wb_simrig_config *c)
{
	wb_error err;
	wb_simrig *s = wb_simrig_new(c, &err);
	if (!s) {
		print_error("wb_simrig_new: %s: %s\n", err.field, err.message);
		fail();
	}
	return s;
}

static struct wb_simrig_truth steady(const struct wb_simrig_config *c, double f_hz)
{
	struct wb_simrig_truth t;
	wb_error err;
	if (wb_simrig_steady_truth(c, f_hz, &t, &err) < 0) {
		print_error("wb_simrig_steady_truth: %s: %s\n", err.field, err.message);
		fail();
	}
	return t;
}

/* n frames, and their loads when loads is not NULL. */
static void run(wb_simrig *s, size_t n, double *frames, double *loads)
{
	assert_int_equal(wb_simrig_generate(s, frames, loads, n), 0);
}

/* Runs for seconds at the drive that holds f_hz and throws it away. */
static void spin_up(wb_simrig *s, const struct wb_simrig_config *c, double f_hz, double seconds)
{
	const size_t n = (size_t)(seconds * c->rate_hz);
	double *f = xmalloc(n * C9);
	assert_int_equal(wb_simrig_set_drive(s, steady(c, f_hz).mean_drive_v), 0);
	run(s, n, f, NULL);
	free(f);
}

/* Rising crossings of x (stride values apart) through level, at
 * fractional sample positions by linear interpolation, from sample
 * `from` on. Returns how many, at most max. */
static size_t edges(const double *x, size_t stride, size_t n, size_t from, double level,
                    double *ret, size_t max)
{
	size_t k = 0;
	for (size_t i = from + 1; i < n && k < max; i++) {
		const double a = x[(i - 1) * stride], b = x[i * stride];
		if (a < level && b >= level)
			ret[k++] = (double)(i - 1) + (level - a) / (b - a);
	}
	return k;
}

/* x at fractional sample position t, linearly. */
static double at(const double *x, size_t stride, double t)
{
	const size_t i = (size_t)t;
	const double u = t - (double)i;
	return (1 - u) * x[i * stride] + u * x[(i + 1) * stride];
}

/* DESIGN.md step 5 and the mean of step 8: every whole cycle between the
 * edges resampled to m points, the mean of them all. */
static double cycle_mean(const double *x, size_t stride, const double *e, size_t ne, size_t m)
{
	double sum = 0;
	for (size_t j = 0; j + 1 < ne; j++)
		for (size_t p = 0; p < m; p++)
			sum += at(x, stride, e[j] + (e[j + 1] - e[j]) * (double)p / (double)m);
	return sum / (double)((ne - 1) * m);
}

/* The calibrated loads of frame fr: C (v - bias). */
static void calibrate(double cal[6][6], const double *fr, const double *bias, double *ret)
{
	for (int i = 0; i < 6; i++) {
		ret[i] = 0;
		for (int g = 0; g < 6; g++)
			ret[i] += cal[i][g] * (fr[g] - bias[g]);
	}
}

/* |DFT| of x (stride apart, n values) at f_hz, as an amplitude: a
 * sinusoid of amplitude A over whole periods gives A. */
static double dft_amplitude(const double *x, size_t stride, size_t n, double f_hz, double rate)
{
	const double w = 2 * M_PI * f_hz / rate, cw = cos(w), sw = sin(w);
	double c = 1, s = 0, re = 0, im = 0;
	for (size_t i = 0; i < n; i++) {
		re += x[i * stride] * c;
		im -= x[i * stride] * s;
		const double c2 = c * cw - s * sw;
		s = s * cw + c * sw;
		c = c2;
	}
	return 2 * hypot(re, im) / (double)n;
}

/* ---- the reference --------------------------------------------------- */

static void test_reference(void **state)
{
	const struct wb_simrig_config c = { .rate_hz = RATE, .disable = WB_SIMRIG_IDEAL };
	const size_t n = 4 * (size_t)RATE;
	double *fr = xmalloc(n * C9);
	struct wb_simrig_truth st, t;

	(void)state;
	st = steady(&c, 20);
	fprintf(stderr,
	        "# reference, 20 Hz 45 deg k 1.282: lift %.6f N, power %.6f W, "
	        "drive %.5f V, current %.5f A, lift/power %.4f N/W\n",
	        st.mean_lift_n, st.mean_power_w, st.mean_drive_v, st.mean_current_a,
	        st.mean_lift_n / st.mean_power_w);
	/* The golden run's truth (and the paper's 0.260 N). */
	assert_rel(st.mean_lift_n, 0.25992586591017375, 0.01, "reference lift");
	assert_rel(st.mean_power_w, 0.5902175829658882, 0.02, "reference power");
	assert_near(st.crank_hz, 20, 0, "steady crank_hz");
	assert_int_equal(st.cycles, 1);
	assert_near(st.mean_power_w, st.mean_drive_v * st.mean_current_a, 1e-15, "P = V I");

	/* The default configuration is that reference too. */
	struct wb_simrig_config e = c;
	e.amplitude_deg = 45;
	e.k = 1.282;
	e.wing_factor = 1;
	e.wing_mass_g = 1.55;
	wb_simrig_default_cal(e.cal);
	t = steady(&e, 20);
	assert_near(t.mean_lift_n, st.mean_lift_n, 0, "explicit defaults: lift");
	assert_near(t.mean_power_w, st.mean_power_w, 0, "explicit defaults: power");

	wb_simrig *s = make(&c);
	spin_up(s, &c, 20, 2);
	wb_simrig_truth_reset(s);
	run(s, n, fr, NULL);
	assert_int_equal(wb_simrig_truth(s, &t), 0);
	fprintf(stderr, "# generated: lift %.6f N, power %.6f W over %zu cycles at %.6f Hz\n",
	        t.mean_lift_n, t.mean_power_w, t.cycles, t.crank_hz);
	assert_rel(t.mean_lift_n, st.mean_lift_n, 1e-5, "generated lift");
	assert_rel(t.mean_power_w, st.mean_power_w, 1e-5, "generated power");
	assert_rel(t.crank_hz, 20, 1e-6, "generated crank_hz");
	s = wb_simrig_free(s);
	assert_null(s);
	free(fr);
}

/* ---- determinism ------------------------------------------------------ */

static void test_determinism(void **state)
{
	struct wb_simrig_config c = random_config(0);
	const size_t n = 6000;
	double *a = xmalloc(n * C9), *b = xmalloc(n * C9), *la = xmalloc(n * CL),
	       *lb = xmalloc(n * CL);

	(void)state;
	/* One call of n frames against calls of random lengths, the drive
	 * changed at the same frames. */
	wb_simrig *s = make(&c), *t = make(&c);
	assert_int_equal(wb_simrig_set_drive(s, 3), 0);
	run(s, n / 2, a, la);
	assert_int_equal(wb_simrig_set_drive(s, 5), 0);
	run(s, n - n / 2, a + n / 2 * C9, la + n / 2 * CL);
	assert_int_equal(wb_simrig_set_drive(t, 3), 0);
	for (size_t done = 0; done < n;) {
		size_t k = tu_int(0, 777);
		if (done < n / 2 && done + k > n / 2)
			k = n / 2 - done;
		if (done + k > n)
			k = n - done;
		if (done == n / 2)
			assert_int_equal(wb_simrig_set_drive(t, 5), 0);
		run(t, k, b + done * C9, lb + done * CL);
		done += k;
	}
	assert_memory_equal(a, b, n * C9 * sizeof(double));
	assert_memory_equal(la, lb, n * CL * sizeof(double));
	wb_simrig_free(s);
	wb_simrig_free(t);

	/* Another seed: other noise, another bias. */
	c.seed++;
	s = make(&c);
	assert_int_equal(wb_simrig_set_drive(s, 3), 0);
	run(s, n / 2, b, NULL);
	size_t same = 0;
	for (size_t i = 0; i < n / 2; i++)
		for (int g = 0; g < 6; g++)
			same += a[i * C9 + g] == b[i * C9 + g];
	assert_int_equal(same, 0);
	wb_simrig_free(s);
	free(a);
	free(b);
	free(la);
	free(lb);
}

/* ---- the truth -------------------------------------------------------- */

static void test_truth_matches_steady(void **state)
{
	(void)state;
	for (int trial = 0; trial < 8; trial++) {
		const struct wb_simrig_config c = random_config(WB_SIMRIG_IDEAL);
		const double f = tu_uniform(5, 30);
		const size_t n = (size_t)(fmax(2, 40 / f) * RATE);
		double *fr = xmalloc(n * C9), *ld = xmalloc(n * CL), e[200];
		struct wb_simrig_truth st = steady(&c, f), t;

		describe(&c, f);
		wb_simrig *s = make(&c);
		spin_up(s, &c, f, 2);
		wb_simrig_truth_reset(s);
		assert_int_equal(wb_simrig_truth(s, &t), -ENODATA);
		run(s, n, fr, ld);
		assert_int_equal(wb_simrig_truth(s, &t), 0);
		assert_rel(t.crank_hz, f, 1e-6, "truth crank_hz");
		assert_rel(wb_simrig_crank_hz(s), f, 1e-6, "wb_simrig_crank_hz");
		assert_rel(t.mean_lift_n, st.mean_lift_n, 1e-5, "truth lift");
		assert_rel(t.mean_power_w, st.mean_power_w, 1e-5, "truth power");
		assert_rel(t.mean_current_a, st.mean_current_a, 1e-5, "truth current");
		assert_rel(t.mean_drive_v, st.mean_drive_v, 1e-12, "truth drive");

		/* The test's own average over the cycles the trigger marks. */
		const size_t ne = edges(fr + WB_SIMRIG_TRIGGER, C9, n, 0, 2.5, e, 200);
		assert_true(ne >= 10);
		assert_true(t.cycles == ne - 1 || t.cycles == ne);
		const size_t m = (size_t)lround(RATE / f);
		const double lift = cycle_mean(ld + WB_SIMRIG_LIFT_N, CL, e, ne, m);
		const double power = cycle_mean(ld + WB_SIMRIG_POWER_W, CL, e, ne, m);
		assert_rel(lift, st.mean_lift_n, 2e-4, "cycle-averaged lift");
		assert_rel(power, st.mean_power_w, 2e-4, "cycle-averaged power");
		/* Ideal: the channels are the noise-free values. */
		double p = 0;
		for (size_t i = 0; i < n; i++) {
			assert_near(fr[i * C9 + WB_SIMRIG_V_MOTOR], st.mean_drive_v, 0, "v_motor");
			p = fr[i * C9 + WB_SIMRIG_V_MOTOR] * fr[i * C9 + WB_SIMRIG_V_SHUNT] /
			    (0.1 * 20);
			assert_near(p, ld[i * CL + WB_SIMRIG_POWER_W], 1e-12,
			            "v_motor v_shunt / R g");
		}
		wb_simrig_free(s);
		free(fr);
		free(ld);
	}
}

/* ---- lift ------------------------------------------------------------- */

static void test_lift_scaling(void **state)
{
	(void)state;
	for (int trial = 0; trial < 10; trial++) {
		struct wb_simrig_config c = random_config(WB_SIMRIG_IDEAL);
		const double f1 = tu_uniform(5, 30), f2 = tu_uniform(5, 30);
		const struct wb_simrig_truth a = steady(&c, f1), b = steady(&c, f2);

		assert_rel(b.mean_lift_n / a.mean_lift_n, (f2 * f2) / (f1 * f1), 1e-12,
		           "lift ~ f^2");
		c.wing_factor *= 2;
		/* To the central differences' truncation, which leaves the
		 * inertia's mean force short of zero by about 1e-9 N. */
		assert_rel(steady(&c, f1).mean_lift_n, 2 * a.mean_lift_n, 1e-7,
		           "lift ~ wing factor");
		c.wing_factor /= 2;
		/* The wing's mass moves no mean force. */
		c.wing_mass_g *= 3;
		assert_rel(steady(&c, f1).mean_lift_n, a.mean_lift_n, 1e-7, "lift and wing mass");
	}

	/* Growing with the swing, close to its square (quasi-steady), and with
	 * the quick return. */
	struct wb_simrig_config c = { .rate_hz = RATE, .k = 1.282 };
	double prev = 0, l30 = 0, l60 = 0;
	for (double psi = 30; psi <= 60; psi += 5) {
		c.amplitude_deg = psi;
		const double l = steady(&c, 20).mean_lift_n;
		fprintf(stderr, "# swing %.0f deg: %.4f N\n", psi, l);
		assert_true(l > prev);
		prev = l;
		if (psi == 30)
			l30 = l;
		l60 = l;
	}
	assert_between(l60 / l30, 3.4, 4.6, "lift(60 deg) / lift(30 deg)");
	c.amplitude_deg = 45;
	prev = 0;
	for (double k = 1; k <= 1.5; k += 0.125) {
		c.k = k;
		const double l = steady(&c, 20).mean_lift_n;
		assert_true(l > prev);
		prev = l;
	}
}

/* Where x (stride apart) has a local extreme, at fractional positions,
 * and its value there, from the parabola through the three samples about
 * it; max at most. */
static size_t extremes(const double *x, size_t stride, size_t n, double *ret, double *ret_x,
                       int *ret_sign, size_t max)
{
	size_t k = 0;
	for (size_t i = 1; i + 1 < n && k < max; i++) {
		const double a = x[(i - 1) * stride], b = x[i * stride], c = x[(i + 1) * stride];
		int sign = (b > a && b >= c) ? 1 : (b < a && b <= c) ? -1 : 0;
		if (!sign)
			continue;
		const double curv = a - 2 * b + c;
		ret[k] = (double)i + 0.5 * (a - c) / curv;
		ret_x[k] = b - (a - c) * (a - c) / (8 * curv);
		ret_sign[k++] = sign;
	}
	return k;
}

static void test_lift_shape(void **state)
{
	(void)state;
	for (int trial = 0; trial < 6; trial++) {
		struct wb_simrig_config c = random_config(WB_SIMRIG_IDEAL);
		c.rate_hz = 20000;
		const double f = tu_uniform(5, 30);
		const size_t n = (size_t)(6 / f * c.rate_hz);
		double *fr = xmalloc(n * C9), *ld = xmalloc(n * CL), ex[64], ex_deg[64];
		int sign[64];

		describe(&c, f);
		wb_simrig *s = make(&c);
		spin_up(s, &c, f, 2);
		run(s, n, fr, ld);
		const double *lift = ld + WB_SIMRIG_LIFT_N, *stroke = ld + WB_SIMRIG_STROKE_DEG;
		const double period = c.rate_hz / f;

		/* The reversals: the stroke's extremes, +-psi/2, alternating. */
		const size_t ne = extremes(stroke, CL, n, ex, ex_deg, sign, 64);
		assert_true(ne >= 10);
		for (size_t j = 0; j < ne; j++) {
			assert_near(sign[j] * ex_deg[j], c.amplitude_deg / 2, 1e-4, "reversal");
			if (j > 0)
				assert_int_equal(sign[j], -sign[j - 1]);
		}
		/* Quick return: alternate strokes last k times the others. */
		for (size_t j = 0; j + 2 < ne; j++) {
			const double d1 = ex[j + 1] - ex[j], d2 = ex[j + 2] - ex[j + 1];
			assert_rel(fmax(d1, d2) / fmin(d1, d2), c.k, 2e-3, "stroke times");
			assert_rel(d1 + d2, period, 1e-4, "cycle");
		}
		/* Around every reversal the lift dips below zero; at every
		 * mid-stroke, either way, it is positive; the peak is several
		 * times the mean. */
		double peak = -1, sum = 0;
		for (size_t j = 0; j < ne; j++) {
			double lo = DINF;
			const double w = 0.03 * period;
			const double end = fmin((double)n - 2, ex[j] + w);
			for (double t = fmax(0, ex[j] - w); t < end; t += 1)
				lo = fmin(lo, at(lift, CL, t));
			assert_true(lo < 0);
			if (j + 1 < ne) {
				/* mid-stroke: the stroke angle crosses 0 between them */
				double a = ex[j], b = ex[j + 1];
				for (int it = 0; it < 60; it++) {
					const double mid = (a + b) / 2;
					if ((at(stroke, CL, mid) > 0) == (sign[j] > 0))
						a = mid;
					else
						b = mid;
				}
				assert_true(at(lift, CL, a) > 0);
			}
		}
		const size_t i0 = (size_t)ceil(ex[0]), i1 = (size_t)floor(ex[ne - 1]);
		for (size_t i = i0; i <= i1; i++) {
			peak = fmax(peak, lift[i * CL]);
			sum += lift[i * CL];
		}
		const double ratio = peak / (sum / (double)(i1 - i0 + 1));
		fprintf(stderr, "#   peak / mean lift %.2f\n", ratio);
		assert_between(ratio, 3, 15, "peak / mean");
		wb_simrig_free(s);
		free(fr);
		free(ld);
	}
}

/* ---- trigger ---------------------------------------------------------- */

static void test_trigger(void **state)
{
	(void)state;
	for (int trial = 0; trial < 6; trial++) {
		struct wb_simrig_config c = random_config(WB_SIMRIG_IDEAL);
		c.rate_hz = tu_int(0, 1) ? 2000 : tu_uniform(1000, 50000);
		const double f = tu_uniform(5, 30);
		const size_t n = (size_t)(30 / f * c.rate_hz);
		double *fr = xmalloc(n * C9), *ld = xmalloc(n * CL), rise[64], fall[64];
		struct wb_simrig_truth t;

		describe(&c, f);
		wb_simrig *s = make(&c);
		spin_up(s, &c, f, 4);
		wb_simrig_truth_reset(s);
		run(s, n, fr, ld);
		assert_int_equal(wb_simrig_truth(s, &t), 0);
		const double *trig = fr + WB_SIMRIG_TRIGGER;
		for (size_t i = 0; i < n; i++)
			assert_between(trig[i * C9], 0, 5, "trigger volts");

		const size_t nr = edges(trig, C9, n, 0, 2.5, rise, 64);
		assert_true(nr == t.cycles || nr == t.cycles + 1);
		/* Exactly where the crank passes the trigger's angle. */
		size_t k = 0;
		for (size_t i = 1; i < n; i++) {
			const double a = ld[(i - 1) * CL + WB_SIMRIG_CRANK_DEG],
				     b = ld[i * CL + WB_SIMRIG_CRANK_DEG];
			if (b >= a)
				continue;
			assert_true(k < nr);
			assert_near(rise[k], (double)(i - 1) + (360 - a) / (b + 360 - a), 1e-9,
			            "edge at the crank's passing");
			k++;
		}
		assert_int_equal(k, nr);
		/* Periods as the crank frequency says; the pulse 10 % of one. */
		const double period = c.rate_hz / wb_simrig_crank_hz(s);
		for (size_t j = 1; j < nr; j++)
			assert_rel(rise[j] - rise[j - 1], period, 1e-8, "period");
		/* Falling edges: rising edges of 5 - trigger. */
		double *inv = xmalloc(n);
		for (size_t i = 0; i < n; i++)
			inv[i] = 5 - trig[i * C9];
		const size_t nf = edges(inv, 1, n, (size_t)ceil(rise[0]), 2.5, fall, 64);
		assert_true(nf >= nr - 1);
		for (size_t j = 0; j + 1 < nr; j++)
			assert_rel(fall[j] - rise[j], 0.1 * period, 1e-6, "pulse width");
		free(inv);
		wb_simrig_free(s);
		free(fr);
		free(ld);
	}
}

static void test_jitter(void **state)
{
	(void)state;
	for (int trial = 0; trial < 2; trial++) {
		struct wb_simrig_config c = random_config(WB_SIMRIG_IDEAL & ~WB_SIMRIG_NO_JITTER);
		const double f = 20, want = trial ? 0.01 : 0.002;
		const size_t n = (size_t)(400 / f * RATE), max = 500;
		double *fr = xmalloc(n * C9), *e = xmalloc(max);

		c.speed_jitter = trial ? 0.01 : 0;
		wb_simrig *s = make(&c);
		spin_up(s, &c, f, 2);
		run(s, n, fr, NULL);
		const size_t ne = edges(fr + WB_SIMRIG_TRIGGER, C9, n, 0, 2.5, e, max);
		double sum = 0, sq = 0;
		for (size_t j = 1; j < ne; j++)
			sum += e[j] - e[j - 1];
		const double mean = sum / (double)(ne - 1);
		for (size_t j = 1; j < ne; j++)
			sq += pow((e[j] - e[j - 1]) / mean - 1, 2);
		const double rms = sqrt(sq / (double)(ne - 2));
		fprintf(stderr, "# jitter %.4f: period rms %.5f over %zu cycles\n", want, rms,
		        ne - 1);
		assert_between(rms, 0.8 * want, 1.2 * want, "period jitter");
		assert_rel(RATE / mean, f, 2 * want, "mean frequency");
		wb_simrig_free(s);
		free(fr);
		free(e);
	}
}

/* ---- motor ------------------------------------------------------------ */

static void test_motor_lag(void **state)
{
	const struct wb_simrig_config c = { .rate_hz = RATE, .disable = WB_SIMRIG_IDEAL };
	const size_t n = 2 * (size_t)RATE;
	double fr[C9], *hz = xmalloc(n);

	(void)state;
	wb_simrig *s = make(&c);
	spin_up(s, &c, 19, 3);
	assert_rel(wb_simrig_crank_hz(s), 19, 1e-6, "19 Hz before the step");
	assert_int_equal(wb_simrig_set_drive(s, steady(&c, 20).mean_drive_v), 0);
	for (size_t i = 0; i < n; i++) {
		hz[i] = wb_simrig_crank_hz(s);
		run(s, 1, fr, NULL);
	}
	/* A first-order lag: e^-1 of the step left at tau, e^-2 at 2 tau. */
	size_t i63 = 0;
	while (i63 < n && (20 - hz[i63]) > exp(-1))
		i63++;
	const double tau = (double)i63 / RATE;
	fprintf(stderr, "# step 19 -> 20 Hz: tau %.4f s, left at 2 tau %.4f (e^-2 %.4f)\n", tau,
	        20 - hz[2 * i63], exp(-2));
	assert_rel(tau, 0.100, 0.05, "time constant");
	assert_near(20 - hz[2 * i63], exp(-2), 0.01, "first order at 2 tau");
	assert_near(20 - hz[3 * i63], exp(-3), 0.01, "first order at 3 tau");
	assert_rel(hz[n - 1], 20, 1e-5, "settled");

	/* The steady-state gain is not the nominal 0.2 V/Hz. */
	const double v20 = steady(&c, 20).mean_drive_v;
	fprintf(stderr, "# 20 Hz takes %.4f V: %.4f x the nominal gain\n", v20, v20 / 4);
	assert_between(v20 / 4 - 1, 0.02, 0.06, "true gain / nominal - 1");
	assert_int_equal(wb_simrig_set_drive(s, 0.2 * 20), 0);
	double *big = xmalloc(3 * n * C9);
	run(s, 3 * n, big, NULL);
	const double got = wb_simrig_crank_hz(s);
	fprintf(stderr, "# nominal 4 V: %.4f Hz\n", got);
	assert_true(fabs(got - 20) > 0.2);
	assert_rel(steady(&c, got).mean_drive_v, 4, 1e-5, "V_ss at the speed reached");
	free(big);
	wb_simrig_free(s);
	free(hz);

	/* Across the range: any drive settles where V_ss says. */
	for (int trial = 0; trial < 5; trial++) {
		const struct wb_simrig_config r = random_config(WB_SIMRIG_IDEAL);
		const double v = tu_uniform(1.2, 7);
		double *f = xmalloc((size_t)(3 * RATE) * C9);
		s = make(&r);
		assert_int_equal(wb_simrig_set_drive(s, v), 0);
		run(s, (size_t)(3 * RATE), f, NULL);
		const double hz_v = wb_simrig_crank_hz(s);
		describe(&r, hz_v);
		assert_rel(steady(&r, hz_v).mean_drive_v, v, 1e-5, "V_ss(f) = V");
		wb_simrig_free(s);
		free(f);
	}
}

static void test_drive_zero(void **state)
{
	const struct wb_simrig_config c = { .rate_hz = RATE, .disable = WB_SIMRIG_IDEAL };
	const size_t n = 2 * (size_t)RATE;
	double *fr = xmalloc(n * C9), *ld = xmalloc(n * CL), e[100];

	(void)state;
	wb_simrig *s = make(&c);
	spin_up(s, &c, 20, 2);
	assert_int_equal(wb_simrig_set_drive(s, 0), 0);
	double prev = wb_simrig_crank_hz(s);
	size_t stop = 0;
	for (size_t i = 0; i < n; i++) {
		run(s, 1, fr + i * C9, ld + i * CL);
		const double hz = wb_simrig_crank_hz(s);
		assert_true(hz <= prev);
		if (hz == 0 && !stop)
			stop = i;
		prev = hz;
	}
	fprintf(stderr, "# drive 0 from 20 Hz: stopped after %.3f s\n", (double)stop / RATE);
	assert_true(stop > 0 && stop < RATE);
	assert_near(wb_simrig_crank_hz(s), 0, 0, "stopped");
	/* Stopped: no edge, no load, no current, no drive. */
	assert_int_equal(edges(fr + WB_SIMRIG_TRIGGER, C9, n, stop + 1, 2.5, e, 100), 0);
	for (size_t i = stop + 1; i < n; i++) {
		for (int k = 0; k <= WB_SIMRIG_POWER_W; k++)
			assert_near(ld[i * CL + k], 0, 0, "load at rest");
		assert_near(fr[i * C9 + WB_SIMRIG_V_SHUNT], 0, 0, "shunt at rest");
		assert_near(fr[i * C9 + WB_SIMRIG_V_MOTOR], 0, 0, "v_motor at rest");
	}
	/* Static friction holds the crank below about 0.066 V. */
	assert_int_equal(wb_simrig_set_drive(s, 0.05), 0);
	run(s, n, fr, NULL);
	assert_near(wb_simrig_crank_hz(s), 0, 0, "held by friction");
	assert_int_equal(wb_simrig_set_drive(s, 0.5), 0);
	run(s, n, fr, NULL);
	assert_true(wb_simrig_crank_hz(s) > 1);
	wb_simrig_free(s);
	free(fr);
	free(ld);
}

/* ---- sensor ----------------------------------------------------------- */

static void test_calibration(void **state)
{
	(void)state;
	for (int trial = 0; trial < 10; trial++) {
		struct wb_simrig_config c = random_config(WB_SIMRIG_IDEAL);
		const double f = tu_uniform(5, 30);
		const size_t tare = (size_t)(0.5 * RATE), n = (size_t)(2 * RATE);
		double *fr = xmalloc(n * C9), *ld = xmalloc(n * CL), bias[6], got[6];

		c.lift_axis = tu_int(0, 2);
		c.lift_sign = tu_int(0, 1) ? 1 : -1;
		describe(&c, f);
		wb_simrig *s = make(&c);
		run(s, tare, fr, NULL);
		/* At rest the gauges read their bias and nothing else. */
		for (int g = 0; g < 6; g++) {
			bias[g] = fr[g];
			for (size_t i = 0; i < tare; i++)
				assert_near(fr[i * C9 + g], bias[g], 0, "bias at rest");
			assert_true(fabs(bias[g]) < 1);
		}
		assert_near(fr[WB_SIMRIG_TRIGGER], 0, 0, "trigger low at rest");
		spin_up(s, &c, f, 1);
		run(s, n, fr, ld);
		double big = 0, worst = 0;
		for (size_t i = 0; i < n; i++) {
			calibrate(c.cal, fr + i * C9, bias, got);
			for (int k = 0; k < 6; k++) {
				big = fmax(big, fabs(ld[i * CL + k]));
				worst = fmax(worst, fabs(got[k] - ld[i * CL + k]));
			}
			const double *l = ld + i * CL;
			assert_near(c.lift_sign * l[c.lift_axis], l[WB_SIMRIG_LIFT_N], 1e-12,
			            "lift axis and sign");
		}
		assert_true(big > 0.01);
		assert_true(worst <= 1e-9 * big);
		wb_simrig_free(s);
		free(fr);
		free(ld);
	}
}

/* |H|^2 of the stand's resonance as simrig.h gives it: the second-order
 * low-pass H(s) = wn^2 / (s^2 + (wn/Q) s + wn^2) through the bilinear
 * transform prewarped at wn, i.e. the analog response at
 * tan(pi f / fs) / tan(pi fn / fs) times fn. */
static double resonance_gain2(double f, double fn, double q, double rate)
{
	const double x = tan(M_PI * f / rate) / tan(M_PI * fn / rate);
	return 1 / ((1 - x * x) * (1 - x * x) + (x / q) * (x / q));
}

/* In-place radix-2 FFT of n (a power of two) complex values. */
static void fft(double *re, double *im, size_t n)
{
	for (size_t i = 1, j = 0; i < n; i++) {
		size_t bit = n >> 1;
		for (; j & bit; bit >>= 1)
			j ^= bit;
		j ^= bit;
		if (i < j) {
			double t = re[i];
			re[i] = re[j];
			re[j] = t;
			t = im[i];
			im[i] = im[j];
			im[j] = t;
		}
	}
	for (size_t len = 2; len <= n; len <<= 1) {
		const double a = -2 * M_PI / (double)len;
		for (size_t i = 0; i < n; i += len)
			for (size_t k = 0; k < len / 2; k++) {
				const double wr = cos(a * (double)k), wi = sin(a * (double)k);
				const size_t p = i + k, q = p + len / 2;
				const double xr = re[q] * wr - im[q] * wi;
				const double xi = re[q] * wi + im[q] * wr;
				re[q] = re[p] - xr;
				im[q] = im[p] - xi;
				re[p] += xr;
				im[p] += xi;
			}
	}
}

static void test_vibration(void **state)
{
	(void)state;
	for (int trial = 0; trial < 3; trial++) {
		const unsigned disable = WB_SIMRIG_IDEAL & ~WB_SIMRIG_NO_VIBRATION;
		struct wb_simrig_config c = random_config(disable);
		if (trial > 0) {
			c.vibration_hz = tu_uniform(150, 300);
			c.vibration_q = tu_uniform(10, 40);
		}
		const double fn = trial ? c.vibration_hz : 237, q = trial ? c.vibration_q : 20;
		enum { SEG = 2048, NSEG = 400 };
		const double df = RATE / SEG;
		double *fr = xmalloc(SEG * C9), *psd = xmalloc(SEG / 2), re[SEG], im[SEG], bias[6],
		       ld[6];

		/* At rest the floor keeps the stand ringing: the spectrum of
		 * Fz (Welch: Hann-windowed segments of 2048, 0.98 Hz bins). The
		 * bias: the first segment's mean (a constant shifts only bin 0). */
		wb_simrig *s = make(&c);
		memset(psd, 0, SEG / 2 * sizeof(double));
		for (int sgi = 0; sgi < NSEG; sgi++) {
			run(s, SEG, fr, NULL);
			if (sgi == 0)
				for (int g = 0; g < 6; g++) {
					bias[g] = 0;
					for (size_t i = 0; i < SEG; i++)
						bias[g] += fr[i * C9 + g] / SEG;
				}
			for (size_t i = 0; i < SEG; i++) {
				calibrate(c.cal, fr + i * C9, bias, ld);
				re[i] = ld[2] * (0.5 - 0.5 * cos(2 * M_PI * (double)i / SEG));
				im[i] = 0;
			}
			fft(re, im, SEG);
			for (size_t b = 0; b < SEG / 2; b++)
				psd[b] += re[b] * re[b] + im[b] * im[b];
		}
		/* The peak: the centroid of the bins above half the highest. */
		size_t peak = 2, top = SEG / 2 - 1;
		for (size_t b = 2; b <= top; b++)
			if (psd[b] > psd[peak])
				peak = b;
		size_t lo = peak, hi = peak;
		while (lo > 2 && psd[lo - 1] > psd[peak] / 2)
			lo--;
		while (hi < top && psd[hi + 1] > psd[peak] / 2)
			hi++;
		double sum = 0, moment = 0;
		for (size_t b = lo; b <= hi; b++) {
			sum += psd[b];
			moment += psd[b] * (double)b * df;
		}
		const double centre = moment / sum;
		/* The white floor makes the spectrum |H|^2: its area over its
		 * level at 10-30 Hz, measured and as documented. */
		double low = 0, area = 0, want_low = 0, want_area = 0;
		for (size_t b = 2; b <= top; b++) {
			const double h2 = resonance_gain2((double)b * df, fn, q, RATE);
			if (b * df >= 10 && b * df <= 30) {
				low += psd[b];
				want_low += h2;
			}
			area += psd[b];
			want_area += h2;
		}
		fprintf(stderr,
		        "# resonance %.2f Hz Q %.1f: centre %.2f Hz, area / level %.1f "
		        "(documented %.1f)\n",
		        fn, q, centre, area / low, want_area / want_low);
		/* Within a tenth of the half-power width fn / Q (the centroid
		 * of an asymmetric peak sits a little low), and the area,
		 * which Q sets, within 10 % (its estimate scatters by 2 %). */
		assert_near(centre, fn, fmax(0.6, 0.1 * fn / q), "resonance frequency");
		assert_rel(area / low, want_area / want_low, 0.1, "resonance area");
		wb_simrig_free(s);
		free(fr);
		free(psd);
	}
}

static void test_hum_and_noise(void **state)
{
	(void)state;
	/* Hum alone: 50 Hz at the documented amplitude on every gauge. */
	struct wb_simrig_config c = random_config(WB_SIMRIG_IDEAL & ~WB_SIMRIG_NO_HUM);
	c.hum_v = tu_uniform(1e-4, 1e-2);
	c.rate_hz = tu_int(0, 1) ? 2000 : 5000;
	size_t n = (size_t)c.rate_hz;
	double *fr = xmalloc(n * C9);
	wb_simrig *s = make(&c);
	run(s, n, fr, NULL);
	for (int g = 0; g < 6; g++) {
		const double *x = fr + g;
		assert_rel(dft_amplitude(x, C9, n, 50, c.rate_hz), c.hum_v, 1e-9, "hum at 50 Hz");
		assert_near(dft_amplitude(x, C9, n, 60, c.rate_hz), 0, 1e-9 * c.hum_v, "at 60 Hz");
		assert_near(dft_amplitude(x, C9, n, 150, c.rate_hz), 0, 1e-9 * c.hum_v,
		            "at 150 Hz");
	}
	wb_simrig_free(s);
	free(fr);

	/* Noise alone: its rms, Gaussian; v_motor 2 mV, v_shunt 0.5 mV. */
	c = random_config(WB_SIMRIG_IDEAL & ~WB_SIMRIG_NO_NOISE);
	c.gauge_noise_v = tu_uniform(1e-4, 1e-2);
	n = 40000;
	fr = xmalloc(n * C9);
	s = make(&c);
	run(s, n, fr, NULL);
	const double gn = c.gauge_noise_v, want[C9] = { gn, gn, gn, gn, gn, gn, 2e-3, 0.5e-3, 0 };
	for (int ch = 0; ch < WB_SIMRIG_TRIGGER; ch++) {
		double mean = 0, sq = 0;
		size_t inside = 0;
		for (size_t i = 0; i < n; i++)
			mean += fr[i * C9 + ch] / (double)n;
		for (size_t i = 0; i < n; i++) {
			const double d = fr[i * C9 + ch] - mean;
			sq += d * d;
			inside += fabs(d) < want[ch];
		}
		assert_rel(sqrt(sq / (double)(n - 1)), want[ch], 0.03, "noise rms");
		assert_near((double)inside / (double)n, 0.6827, 0.01, "within one sigma");
	}
	wb_simrig_free(s);
	free(fr);
}

/* ---- tare, drift, the whole chain -------------------------------------- */

/* One repetition as the daemon records it (DESIGN.md): tare_s at rest,
 * settle_s at the drive for f_hz, measure_s on; the analysis's mean lift
 * and power over the whole cycles after tare + settle, against the truth
 * of the same cycles. */
struct rep_result {
	double lift, truth_lift, power, truth_power, crank_hz, truth_hz;
};

static struct rep_result repetition(const struct wb_simrig_config *c, double f_hz)
{
	const double tare_s = 0.5, settle_s = 1.0, measure_s = 4.0;
	const size_t nt = (size_t)(tare_s * c->rate_hz), ns = (size_t)(settle_s * c->rate_hz),
		     nm = (size_t)(measure_s * c->rate_hz), n = nt + ns + nm;
	double *fr = xmalloc(n * C9), *lift = xmalloc(n), *power = xmalloc(n);
	double e[200], bias[6] = { 0 };
	struct wb_simrig_truth t;
	struct rep_result r;
	double cal[6][6];

	/* All zero: the built-in matrix. */
	memcpy(cal, c->cal, sizeof(cal));
	if (cal[0][0] == 0 && !memcmp(cal[0], cal[1], sizeof(cal[0])))
		wb_simrig_default_cal(cal);
	wb_simrig *s = make(c);
	run(s, nt, fr, NULL);
	assert_int_equal(wb_simrig_set_drive(s, steady(c, f_hz).mean_drive_v), 0);
	run(s, ns, fr + nt * C9, NULL);
	wb_simrig_truth_reset(s);
	run(s, nm, fr + (nt + ns) * C9, NULL);
	assert_int_equal(wb_simrig_truth(s, &t), 0);
	for (int g = 0; g < 6; g++)
		for (size_t i = 0; i < nt; i++)
			bias[g] += fr[i * C9 + g] / (double)nt;
	for (size_t i = 0; i < n; i++) {
		double ld[6];
		calibrate(cal, fr + i * C9, bias, ld);
		lift[i] = ld[2];
		const double *f = fr + i * C9;
		power[i] = f[WB_SIMRIG_V_MOTOR] * f[WB_SIMRIG_V_SHUNT] / (0.1 * 20);
	}
	/* The edge at the boundary, if there is one, is the truth's too. */
	const size_t ne = edges(fr + WB_SIMRIG_TRIGGER, C9, n, nt + ns - 1, 2.5, e, 200);
	const size_t m = (size_t)lround(c->rate_hz / f_hz);
	assert_int_equal(t.cycles, ne - 1);
	r.lift = cycle_mean(lift, 1, e, ne, m);
	r.power = cycle_mean(power, 1, e, ne, m);
	r.crank_hz = c->rate_hz * (double)(ne - 1) / (e[ne - 1] - e[0]);
	r.truth_lift = t.mean_lift_n;
	r.truth_power = t.mean_power_w;
	r.truth_hz = t.crank_hz;
	wb_simrig_free(s);
	free(fr);
	free(lift);
	free(power);
	return r;
}

static void test_drift_tare(void **state)
{
	(void)state;
	/* The bias drift alone, its slope as documented, over its period. */
	struct wb_simrig_config c = {
		.rate_hz = RATE,
		.disable = WB_SIMRIG_IDEAL & ~WB_SIMRIG_NO_DRIFT,
	};
	const size_t block = 10000, n = 600 * (size_t)RATE;
	double *fr = xmalloc(block * C9), last[6], most[6] = { 0 };
	c.seed = tu_next();
	wb_simrig *s = make(&c);
	for (size_t done = 0; done < n; done += block) {
		run(s, block, fr, NULL);
		for (int g = 0; g < 6; g++) {
			for (size_t i = done ? 0 : 1; i < block; i++) {
				const double prev = i ? fr[(i - 1) * C9 + g] : last[g];
				most[g] = fmax(most[g], fabs(fr[i * C9 + g] - prev) * RATE);
			}
			last[g] = fr[(block - 1) * C9 + g];
		}
	}
	for (int g = 0; g < 6; g++)
		assert_between(most[g], 0.5 * 2e-6, 2e-6 * (1 + 1e-6), "largest drift slope");
	wb_simrig_free(s);
	free(fr);

	/* A 0.5 s tare keeps the mean lift within 0.2 % over the next 5 s,
	 * with the built-in calibration, whatever the drift's phases. */
	double worst = 0;
	for (int rep = 0; rep < 10; rep++) {
		c.seed = tu_next();
		const struct rep_result r = repetition(&c, 20);
		worst = fmax(worst, fabs(r.lift / r.truth_lift - 1));
		assert_rel(r.lift, r.truth_lift, 0.002, "mean lift after a tare, drifting");
	}
	fprintf(stderr, "# drift: worst mean lift error after the tare %.4f %%\n", 100 * worst);
}

static void test_chain(void **state)
{
	(void)state;
	/* Everything on: the acquisition + analysis chain against the truth,
	 * the golden run's way (20 Hz, 0.5 s tare, 1 s settle, 4 s). */
	for (int rep = 0; rep < 4; rep++) {
		struct wb_simrig_config c = { .rate_hz = RATE, .seed = tu_next() };
		if (rep > 0)
			c = random_config(0);
		const double f = rep ? tu_uniform(8, 30) : 20;
		const struct rep_result r = repetition(&c, f);
		fprintf(stderr,
		        "# chain at %.2f Hz: lift %.5f N (truth %.5f), power %.5f W "
		        "(truth %.5f), %.4f Hz (truth %.4f)\n",
		        f, r.lift, r.truth_lift, r.power, r.truth_power, r.crank_hz, r.truth_hz);
		/* The noise the documented levels leave: the gauges' (0.5 mV)
		 * through C's Fz row in the tare's and the measurement's means,
		 * and the drift's 0.2 %. */
		double cal[6][6], row = 0;
		if (rep == 0)
			wb_simrig_default_cal(cal);
		else
			memcpy(cal, c.cal, sizeof(cal));
		for (int g = 0; g < 6; g++)
			row += cal[2][g] * cal[2][g];
		const double sigma = 0.5e-3 * sqrt(row) * sqrt(1 / (0.5 * RATE) + 1 / (4 * RATE));
		assert_near(r.lift, r.truth_lift, 5 * sigma + 0.002 * r.truth_lift, "chain lift");
		assert_rel(r.power, r.truth_power, 0.003, "chain power");
		assert_rel(r.crank_hz, r.truth_hz, 1e-4, "chain frequency");
		assert_rel(r.crank_hz, f, 0.01, "held at f");
	}
}

/* ---- bad input -------------------------------------------------------- */

static void refused(const struct wb_simrig_config *c, int code, const char *field)
{
	wb_error err;
	struct wb_simrig_truth t = { .mean_lift_n = 42 };

	memset(&err, 0, sizeof(err));
	errno = 0;
	wb_simrig *s = wb_simrig_new(c, &err);
	if (s) {
		print_error("accepted, expected %s refused\n", field ? field : "it");
		wb_simrig_free(s);
		fail();
	}
	assert_int_equal(errno, code);
	assert_int_equal(err.code, code);
	assert_true(err.message[0] != '\0');
	if (field)
		assert_string_equal(err.field, field);
	assert_null(wb_simrig_new(c, NULL));
	assert_int_equal(wb_simrig_steady_truth(c, 20, &t, NULL), -code);
	assert_near(t.mean_lift_n, 42, 0, "untouched on failure");
}

static void test_bad_config(void **state)
{
	const struct wb_simrig_config ok = { .rate_hz = RATE };
	struct wb_simrig_config c;

	(void)state;
#define BAD(field_, value_, name_) \
	do { \
		c = ok; \
		c.field_ = value_; \
		refused(&c, EINVAL, name_); \
	} while (0)
	BAD(rate_hz, 0, "rate_hz");
	BAD(rate_hz, -2000, "rate_hz");
	BAD(rate_hz, 100, "rate_hz");
	BAD(rate_hz, DNAN, "rate_hz");
	BAD(rate_hz, DINF, "rate_hz");
	BAD(amplitude_deg, 10, "amplitude_deg");
	BAD(amplitude_deg, 120, "amplitude_deg");
	BAD(amplitude_deg, -45, "amplitude_deg");
	BAD(amplitude_deg, DNAN, "amplitude_deg");
	BAD(k, 0.9, "k");
	BAD(k, 2.5, "k");
	BAD(k, DNAN, "k");
	BAD(wing_factor, -1, "wing_factor");
	BAD(wing_factor, DINF, "wing_factor");
	BAD(wing_mass_g, -1.55, "wing_mass_g");
	BAD(lever_mm, DNAN, "lever_mm");
	BAD(shunt_ohm, -0.1, "shunt_ohm");
	BAD(shunt_gain, DNAN, "shunt_gain");
	BAD(volts_per_hz_nominal, -0.2, "volts_per_hz_nominal");
	BAD(volts_per_hz_nominal, 20, "volts_per_hz_nominal");
	BAD(gauge_noise_v, -1e-3, "gauge_noise_v");
	BAD(hum_v, DNAN, "hum_v");
	BAD(bias_drift_v_per_s, -1, "bias_drift_v_per_s");
	BAD(speed_jitter, 0.5, "speed_jitter");
	BAD(vibration_hz, -237, "vibration_hz");
	BAD(vibration_q, 0.1, "vibration_q");
	c = ok;
	c.lift_sign = 1;
	c.lift_axis = 3;
	refused(&c, EINVAL, "lift_axis");
	BAD(lift_sign, 2, "lift_sign");
	BAD(disable, 1u << 12, "disable");
#undef BAD

	/* Calibration: singular (a gauge that no axis sees, two equal rows),
	 * not finite. */
	c = ok;
	random_cal(c.cal);
	for (int i = 0; i < 6; i++)
		c.cal[i][3] = 0;
	refused(&c, EINVAL, "cal");
	c = ok;
	random_cal(c.cal);
	memcpy(c.cal[4], c.cal[1], sizeof(c.cal[1]));
	refused(&c, EINVAL, "cal");
	c = ok;
	random_cal(c.cal);
	c.cal[2][2] = DNAN;
	refused(&c, EINVAL, "cal");

	errno = 0;
	assert_null(wb_simrig_new(NULL, NULL));
	assert_int_equal(errno, EINVAL);

	/* Calls. */
	wb_simrig *s = make(&ok);
	struct wb_simrig_truth t = { .mean_lift_n = 42 };
	double fr[C9];
	assert_int_equal(wb_simrig_set_drive(s, DNAN), -EINVAL);
	assert_int_equal(wb_simrig_set_drive(s, -1), -EINVAL);
	assert_int_equal(wb_simrig_set_drive(s, 12.0001), -EINVAL);
	assert_int_equal(wb_simrig_set_drive(s, 12), 0);
	assert_int_equal(wb_simrig_set_drive(NULL, 1), -EINVAL);
	assert_int_equal(wb_simrig_generate(s, NULL, NULL, 1), -EINVAL);
	assert_int_equal(wb_simrig_generate(NULL, fr, NULL, 1), -EINVAL);
	assert_int_equal(wb_simrig_generate(s, NULL, NULL, 0), 0);
	assert_int_equal(wb_simrig_truth(s, &t), -ENODATA);
	assert_int_equal(wb_simrig_truth(s, NULL), -EINVAL);
	assert_int_equal(wb_simrig_truth(NULL, &t), -EINVAL);
	assert_near(t.mean_lift_n, 42, 0, "untouched");
	wb_simrig_truth_reset(NULL);
	assert_near(wb_simrig_crank_hz(NULL), 0, 0, "crank_hz(NULL)");
	assert_int_equal(wb_simrig_steady_truth(&ok, 0, &t, NULL), -EINVAL);
	assert_int_equal(wb_simrig_steady_truth(&ok, DNAN, &t, NULL), -EINVAL);
	assert_int_equal(wb_simrig_steady_truth(&ok, 101, &t, NULL), -EINVAL);
	assert_int_equal(wb_simrig_steady_truth(&ok, 20, NULL, NULL), -EINVAL);
	assert_int_equal(wb_simrig_steady_truth(NULL, 20, &t, NULL), -EINVAL);
	assert_near(t.mean_lift_n, 42, 0, "untouched");
	s = wb_simrig_free(s);
	assert_null(s);
	assert_null(wb_simrig_free(NULL));

	/* The ends of the ranges are accepted, and k = 1. */
	c = ok;
	c.amplitude_deg = 20;
	c.k = 2;
	wb_simrig_free(make(&c));
	c.amplitude_deg = 90;
	c.k = 1;
	wb_simrig_free(make(&c));
}

/* The calibration file of the built-in matrix reads back as exactly that
 * matrix, through the parser the analysis uses. */
static void test_cal_text(void **state)
{
	char *text = wb_simrig_cal_text();
	double want[6][6], got[6][6], rated[6];
	wb_error e;

	assert_non_null(text);
	wb_atical *cal = wb_atical_parse(text, strlen(text), 0, "sim.cal", &e);
	if (!cal)
		fail_msg("%s: %s", e.field, e.message);
	wb_simrig_default_cal(want);
	wb_atical_matrix(cal, got);
	assert_memory_equal(want, got, sizeof(want));
	wb_atical_rated(cal, rated);
	assert_true(rated[2] == 35 && rated[5] == 250);
	wb_atical_free(cal);
	free(text);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_cal_text),      cmocka_unit_test(test_reference),
		cmocka_unit_test(test_determinism),   cmocka_unit_test(test_truth_matches_steady),
		cmocka_unit_test(test_lift_scaling),  cmocka_unit_test(test_lift_shape),
		cmocka_unit_test(test_trigger),       cmocka_unit_test(test_jitter),
		cmocka_unit_test(test_motor_lag),     cmocka_unit_test(test_drive_zero),
		cmocka_unit_test(test_calibration),   cmocka_unit_test(test_vibration),
		cmocka_unit_test(test_hum_and_noise), cmocka_unit_test(test_drift_tare),
		cmocka_unit_test(test_chain),         cmocka_unit_test(test_bad_config),
	};
	tu_seed();
	return cmocka_run_group_tests(tests, NULL, NULL);
}
