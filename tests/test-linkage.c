/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * lib/linkage: the paper's Table 4 both ways; analyse -> design round trips
 * over random crank-rockers; the closed forms against a brute-force
 * simulation that turns the crank through 360 degrees with geometry of its
 * own (circle intersections, no library code); every kind of bad input.
 *
 * Random linkages come from a seeded generator: WB_SEED=<n> repeats a run.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <cmocka.h>

#include <errno.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <string.h>

#include "linkage.h"
#include "testutil.h"

/* double, not float: -Wdouble-promotion */
#define DNAN ((double)NAN)
#define DINF ((double)INFINITY)

#define DEG (180.0 / M_PI)
#define RAD (M_PI / 180.0)

static const struct wb_linkage table4 = { 3.48, 8.96, 10.00, 10.04 };

static void assert_near(double x, double want, double tol, const char *what)
{
	if (!(fabs(x - want) <= tol)) {
		print_error("%s: %.17g, expected %.17g within %g\n", what, x, want, tol);
		fail();
	}
}

/* ---- Table 4 ------------------------------------------------------- */

static void test_table4_analyse(void **state)
{
	struct wb_linkage_kinematics kin;
	wb_error err;

	(void)state;
	assert_int_equal(wb_linkage_analyse(&table4, &kin, &err), 0);
	fprintf(stderr,
	        "# Table 4 analysed: k %.6f, swing %.6f deg, theta %.6f deg, "
	        "gamma %.6f, gamma' %.6f, gamma_min %.6f deg\n",
	        kin.k, kin.swing_deg, kin.dead_centre_deg, kin.gamma_deg, kin.gamma_prime_deg,
	        kin.gamma_min_deg);
	/* The paper's figures, to the digits it prints. */
	assert_near(kin.k, 1.282, 0.0005, "k");
	assert_near(kin.swing_deg, 45, 0.005, "swing");
	assert_near(kin.gamma_min_deg, 40.02, 0.01, "gamma_min");
	/* Here gamma, not 180 - gamma', is the minimum (eq. 20 takes it). */
	assert_true(kin.gamma_deg < 180 - kin.gamma_prime_deg);
	assert_near(kin.gamma_min_deg, kin.gamma_deg, 0, "gamma_min = gamma");
	assert_near(kin.k, wb_linkage_k(kin.dead_centre_deg), 1e-15, "k(theta)");
	assert_int_equal(kin.branch, WB_LINKAGE_NEAR);
	/* The crank turns 180 + theta one way and 180 - theta back. */
	double stroke = kin.crank_folded_deg - kin.crank_extended_deg;
	assert_near(stroke, 180 + kin.dead_centre_deg, 1e-12, "long stroke");
	assert_near(kin.rocker_extended_deg - kin.rocker_folded_deg, kin.swing_deg, 1e-12,
	            "rocker extremes");
}

static void test_table4_design(void **state)
{
	struct wb_linkage l, far;
	struct wb_linkage_kinematics kin;
	wb_error err;

	(void)state;
	assert_int_equal(wb_linkage_design(3.48, 10, 1.282, 45, WB_LINKAGE_NEAR, &l, &err), 0);
	fprintf(stderr,
	        "# Table 4 designed: coupler %.6f mm (table 8.96), frame "
	        "%.6f mm (table 10.04)\n",
	        l.coupler_mm, l.frame_mm);
	assert_near(l.crank_mm, 3.48, 0, "crank");
	assert_near(l.rocker_mm, 10, 0, "rocker");
	assert_near(l.coupler_mm, 8.96, 0.005, "coupler");
	assert_near(l.frame_mm, 10.04, 0.005, "frame");
	assert_int_equal(wb_linkage_analyse(&l, &kin, &err), 0);
	assert_near(kin.k, 1.282, 1e-12, "k back");
	assert_near(kin.swing_deg, 45, 1e-11, "swing back");
	assert_near(kin.gamma_min_deg, 40.0, 0.05, "gamma_min back");

	/* The other solution: same b, the rocker pivot beyond the chord. */
	assert_int_equal(wb_linkage_design(3.48, 10, 1.282, 45, WB_LINKAGE_FAR, &far, &err), 0);
	fprintf(stderr, "# far branch: coupler %.6f mm, frame %.6f mm\n", far.coupler_mm,
	        far.frame_mm);
	assert_near(far.coupler_mm, l.coupler_mm, 1e-12, "far coupler");
	assert_true(far.frame_mm > l.frame_mm + 1);
	assert_int_equal(wb_linkage_analyse(&far, &kin, &err), 0);
	assert_int_equal(kin.branch, WB_LINKAGE_FAR);
	assert_near(kin.k, 1.282, 1e-12, "far k");
	assert_near(kin.swing_deg, 45, 1e-11, "far swing");
	assert_true(kin.gamma_min_deg < 40);

	/* The printed eq. (19) (DESIGN.md): it gives another frame, which is
	 * why the geometry, not the formula, is implemented. */
	double a = 3.48, b = l.coupler_mm, c = 10, psi = 45 * RAD;
	double th = wb_linkage_theta_deg(1.282) * RAD, s = sin(psi / 2);
	double eq19 = sqrt(
		c * c + (b - a) * (b - a) -
		2 * (b - a) * c *
			sin(psi / 2 - th - acos((c * c * s * s + a * b) / ((a + b) * c * s))));
	fprintf(stderr, "# eq. (19) as printed: frame %.6f mm\n", eq19);
	assert_true(fabs(eq19 - 10.04) > 1);
}

/* ---- random crank-rockers ------------------------------------------- */

/* A random crank-rocker, not too close to the limits: crank at most 95 %
 * of each other link, Grashof with 2 % slack, k >= 1.02, swing >= 5 deg. */
static void random_linkage(struct wb_linkage *ret)
{
	for (;;) {
		struct wb_linkage l = {
			tu_loguniform(0.5, 10),
			tu_loguniform(0.5, 40),
			tu_loguniform(0.5, 40),
			tu_loguniform(0.5, 40),
		};
		double v[4] = { l.crank_mm, l.coupler_mm, l.rocker_mm, l.frame_mm };
		bool ok = true;
		for (int i = 1; i < 4; i++)
			ok = ok && v[0] < 0.95 * v[i];
		double lo = fmax(fmax(v[1], v[2]), v[3]);
		double sum = v[1] + v[2] + v[3] - lo;
		if (!ok || !(v[0] + lo <= 0.98 * sum))
			continue;
		struct wb_linkage_kinematics kin;
		if (wb_linkage_analyse(&l, &kin, NULL) != 0)
			fail_msg("valid linkage %g %g %g %g refused", v[0], v[1], v[2], v[3]);
		if (kin.k < 1.02 || kin.swing_deg < 5)
			continue;
		*ret = l;
		return;
	}
}

static void test_round_trip(void **state)
{
	double worst_b = 0, worst_d = 0;
	unsigned nfar = 0;
	const unsigned n = 20000;

	(void)state;
	for (unsigned i = 0; i < n; i++) {
		struct wb_linkage l, back;
		struct wb_linkage_kinematics kin;
		wb_error err;

		random_linkage(&l);
		assert_int_equal(wb_linkage_analyse(&l, &kin, &err), 0);
		nfar += kin.branch == WB_LINKAGE_FAR;
		int r = wb_linkage_design(l.crank_mm, l.rocker_mm, kin.k, kin.swing_deg, kin.branch,
		                          &back, &err);
		if (r != 0)
			fail_msg("design of %.17g %.17g %.17g %.17g (k %.17g swing %.17g): %s",
			         l.crank_mm, l.coupler_mm, l.rocker_mm, l.frame_mm, kin.k,
			         kin.swing_deg, err.message);
		double eb = fabs(back.coupler_mm - l.coupler_mm);
		double ed = fabs(back.frame_mm - l.frame_mm);
		if (!(eb <= 1e-9 && ed <= 1e-9))
			fail_msg("%.17g %.17g %.17g %.17g came back as b %.17g d %.17g", l.crank_mm,
			         l.coupler_mm, l.rocker_mm, l.frame_mm, back.coupler_mm,
			         back.frame_mm);
		worst_b = fmax(worst_b, eb);
		worst_d = fmax(worst_d, ed);
		assert_true(back.crank_mm == l.crank_mm && back.rocker_mm == l.rocker_mm);
	}
	fprintf(stderr,
	        "# %u round trips (%u far branch): worst |db| %.3g mm, "
	        "|dd| %.3g mm\n",
	        n, nfar, worst_b, worst_d);
	assert_true(nfar > 0 && nfar < n);
}

/* ---- brute force ------------------------------------------------------ */

struct sim {
	double a, b, c, d;
};

/* The mechanism at crank angle phi (rad): rocker angle at O2 from O2->O1
 * (rad), transmission angle at B (rad). B is the intersection of the
 * circles |B - A| = b and |B - O2| = c on the left of A->O2. */
static void sim_at(const struct sim *s, double phi, double *ret_rocker, double *ret_mu)
{
	double ax = s->a * cos(phi), ay = s->a * sin(phi);
	double ux = s->d - ax, uy = -ay;
	double e = sqrt(ux * ux + uy * uy);
	ux /= e;
	uy /= e;
	/* Along A->O2 at distance t from A, height h to the left. */
	double t = (s->b * s->b - s->c * s->c + e * e) / (2 * e);
	double h = sqrt(fmax(0, s->b * s->b - t * t));
	double bx = ax + t * ux - h * uy, by = ay + t * uy + h * ux;
	double ox = s->d, oy = 0;
	/* rocker: angle between (O1 - O2) = (-d, 0) and (B - O2) */
	double rx = bx - ox, ry = by - oy;
	*ret_rocker = atan2(ry, -rx);
	/* transmission: angle between (A - B) and (O2 - B) */
	double p1x = ax - bx, p1y = ay - by, p2x = ox - bx, p2y = oy - by;
	*ret_mu = atan2(fabs(p1x * p2y - p1y * p2x), p1x * p2x + p1y * p2y);
}

static double sim_rocker(const struct sim *s, double phi)
{
	double r, mu;
	sim_at(s, phi, &r, &mu);
	return r;
}

/* Golden-section search for the extremum of the rocker angle (sign +1:
 * maximum, -1: minimum) in [lo, hi]; returns the crank angle. */
static double refine(const struct sim *s, double lo, double hi, double sign)
{
	const double g = (sqrt(5) - 1) / 2;
	double x1 = hi - g * (hi - lo), x2 = lo + g * (hi - lo);
	double f1 = sign * sim_rocker(s, x1), f2 = sign * sim_rocker(s, x2);
	for (int i = 0; i < 200 && hi - lo > 1e-15; i++) {
		if (f1 > f2) {
			hi = x2;
			x2 = x1;
			f2 = f1;
			x1 = hi - g * (hi - lo);
			f1 = sign * sim_rocker(s, x1);
		} else {
			lo = x1;
			x1 = x2;
			f1 = f2;
			x2 = lo + g * (hi - lo);
			f2 = sign * sim_rocker(s, x2);
		}
	}
	return (lo + hi) / 2;
}

static void check_by_simulation(const struct wb_linkage *l, bool verbose)
{
	const struct sim s = { l->crank_mm, l->coupler_mm, l->rocker_mm, l->frame_mm };
	const int steps = 7200; /* 0.05 deg; 0 and 180 deg are steps */
	struct wb_linkage_kinematics kin;
	double rmax = -DINF, rmin = DINF, mu_min = DINF;
	int imax = 0, imin = 0;

	assert_int_equal(wb_linkage_analyse(l, &kin, NULL), 0);
	for (int i = 0; i < steps; i++) {
		double phi = 2 * M_PI * i / steps, r, mu;
		sim_at(&s, phi, &r, &mu);
		if (r > rmax) {
			rmax = r;
			imax = i;
		}
		if (r < rmin) {
			rmin = r;
			imin = i;
		}
		mu_min = fmin(mu_min, fmin(mu, M_PI - mu));

		/* The library's pose agrees with this geometry. */
		if (i % 97 == 0) {
			struct wb_linkage_pose pose;
			assert_int_equal(wb_linkage_pose(l, phi * DEG, &pose, NULL), 0);
			assert_near(pose.rocker_deg, r * DEG, 1e-9, "pose rocker");
			assert_near(pose.transmission_deg, mu * DEG, 1e-9, "pose mu");
		}
	}
	double step = 2 * M_PI / steps;
	double pmax = refine(&s, (imax - 1) * step, (imax + 1) * step, 1);
	double pmin = refine(&s, (imin - 1) * step, (imin + 1) * step, -1);
	double swing = (sim_rocker(&s, pmax) - sim_rocker(&s, pmin)) * DEG;
	/* From the maximum (extended) to the minimum (folded), counter-
	 * clockwise: 180 + theta signed. */
	double stroke = fmod((pmin - pmax) * DEG + 720, 360);
	double theta = fabs(stroke - 180);
	double k = (180 + theta) / (180 - theta);

	if (verbose)
		fprintf(stderr,
		        "# simulated: swing %.9f deg, theta %.9f deg, k %.9f, "
		        "gamma_min %.9f deg\n",
		        swing, theta, k, mu_min * DEG);
	/* The extremum of a smooth function is flat: the crank angle at it
	 * is good to about sqrt(eps), the rocker angle to eps. */
	assert_near(swing, kin.swing_deg, 1e-9, "simulated swing");
	assert_near(theta, kin.dead_centre_deg, 2e-5, "simulated theta");
	assert_near(k, kin.k, 1e-6 * kin.k, "simulated k");
	assert_near(pmax * DEG, kin.crank_extended_deg, 2e-5, "crank at extended");
	assert_near(fmod(pmin * DEG + 360, 360), fmod(kin.crank_folded_deg, 360), 2e-5,
	            "crank at folded");
	assert_near(rmax * DEG, kin.rocker_extended_deg, 1e-3, "rocker max (coarse)");
	/* The transmission angle's extremes are at crank 0 and 180 deg, which
	 * the scan visits exactly. */
	assert_near(mu_min * DEG, kin.gamma_min_deg, 1e-9, "simulated gamma_min");

	/* The branch, from the geometry: O1 and O2 on the same side of the
	 * chord B1B2 or not. */
	double ae = kin.crank_extended_deg * RAD, af = (kin.crank_folded_deg - 180) * RAD;
	double b1x = (s.b + s.a) * cos(ae), b1y = (s.b + s.a) * sin(ae);
	double b2x = (s.b - s.a) * cos(af), b2y = (s.b - s.a) * sin(af);
	double cx = b2x - b1x, cy = b2y - b1y;
	double side_o1 = cx * (0 - b1y) - cy * (0 - b1x);
	double side_o2 = cx * (0 - b1y) - cy * (s.d - b1x);
	assert_int_equal(kin.branch, side_o1 * side_o2 > 0 ? WB_LINKAGE_NEAR : WB_LINKAGE_FAR);
}

static void test_simulation(void **state)
{
	(void)state;
	check_by_simulation(&table4, true);
	for (int i = 0; i < 300; i++) {
		struct wb_linkage l;
		random_linkage(&l);
		check_by_simulation(&l, false);
	}
}

static void test_pose_dead_centres(void **state)
{
	struct wb_linkage_kinematics kin;
	struct wb_linkage_pose p;

	(void)state;
	assert_int_equal(wb_linkage_analyse(&table4, &kin, NULL), 0);
	assert_int_equal(wb_linkage_pose(&table4, kin.crank_extended_deg, &p, NULL), 0);
	assert_near(p.rocker_deg, kin.rocker_extended_deg, 1e-9, "extended rocker");
	/* crank and coupler collinear */
	assert_near(p.coupler_deg, kin.crank_extended_deg, 1e-6, "extended coupler");
	assert_int_equal(wb_linkage_pose(&table4, kin.crank_folded_deg, &p, NULL), 0);
	assert_near(p.rocker_deg, kin.rocker_folded_deg, 1e-9, "folded rocker");
	assert_near(p.coupler_deg, kin.crank_folded_deg - 180, 1e-6, "folded coupler");
	assert_int_equal(wb_linkage_pose(&table4, 0, &p, NULL), 0);
	assert_near(p.transmission_deg, kin.gamma_deg, 1e-12, "gamma at 0");
	assert_int_equal(wb_linkage_pose(&table4, -180, &p, NULL), 0);
	assert_near(p.transmission_deg, kin.gamma_prime_deg, 1e-12, "gamma' at 180");
	assert_int_equal(wb_linkage_pose(&table4, 720 + 90, &p, NULL), 0);
	struct wb_linkage_pose q;
	assert_int_equal(wb_linkage_pose(&table4, 90, &q, NULL), 0);
	assert_near(p.rocker_deg, q.rocker_deg, 1e-9, "modulo 360");
}

/* ---- helpers and bad input -------------------------------------------- */

static void test_theta_k(void **state)
{
	(void)state;
	assert_near(wb_linkage_theta_deg(1), 0, 0, "theta(1)");
	assert_near(wb_linkage_theta_deg(2), 60, 1e-12, "theta(2)");
	assert_near(wb_linkage_k(60), 2, 1e-15, "k(60)");
	assert_near(wb_linkage_k(wb_linkage_theta_deg(1.282)), 1.282, 1e-15, "k(theta(k))");
	assert_true(isnan(wb_linkage_theta_deg(0)));
	assert_true(isnan(wb_linkage_theta_deg(-1)));
	assert_true(isnan(wb_linkage_theta_deg(DNAN)));
	assert_true(isnan(wb_linkage_theta_deg(DINF)));
	assert_true(isnan(wb_linkage_k(180)));
	assert_true(isnan(wb_linkage_k(-180)));
	assert_true(isnan(wb_linkage_k(DNAN)));
}

static void expect_analyse_error(struct wb_linkage l, int want, const char *needle)
{
	struct wb_linkage_kinematics kin;
	wb_error err;
	memset(&kin, 0x5a, sizeof(kin));
	struct wb_linkage_kinematics before = kin;

	memset(&err, 0, sizeof(err));
	int r = wb_linkage_analyse(&l, &kin, &err);
	if (r != want || err.code != -want || !strstr(err.message, needle))
		fail_msg("%g %g %g %g: returned %d (%s), expected %d with \"%s\"", l.crank_mm,
		         l.coupler_mm, l.rocker_mm, l.frame_mm, r, err.message, want, needle);
	assert_memory_equal(&kin, &before, sizeof(kin));
	assert_int_equal(wb_linkage_check(&l, NULL), want);
	assert_int_equal(wb_linkage_analyse(&l, &kin, NULL), want);
}

static void test_analyse_errors(void **state)
{
	(void)state;
	expect_analyse_error((struct wb_linkage){ -3.48, 8.96, 10, 10.04 }, -EINVAL,
	                     "crank_mm: expected a finite length above 0 mm, got -3.48");
	expect_analyse_error((struct wb_linkage){ 3.48, 0, 10, 10.04 }, -EINVAL,
	                     "coupler_mm: expected a finite length above 0 mm, got 0");
	expect_analyse_error((struct wb_linkage){ 3.48, 8.96, DNAN, 10.04 }, -EINVAL, "rocker_mm");
	expect_analyse_error((struct wb_linkage){ 3.48, 8.96, 10, DINF }, -EINVAL, "frame_mm");
	expect_analyse_error((struct wb_linkage){ 3.48, 8.96, 10, -DINF }, -EINVAL, "frame_mm");
	/* crank not the shortest */
	expect_analyse_error((struct wb_linkage){ 5, 4, 10, 10 }, -EDOM,
	                     "the crank (5 mm) must be the shortest link, but the coupler is 4 mm");
	expect_analyse_error((struct wb_linkage){ 4, 8, 10, 4 }, -EDOM, "but the frame is 4 mm");
	/* non-Grashof: 3 + 20 > 8 + 10 */
	expect_analyse_error((struct wb_linkage){ 3, 8, 10, 20 }, -EDOM,
	                     "Grashof's condition fails: crank + frame = 23 mm is more "
	                     "than the other two together, 18 mm");
	expect_analyse_error((struct wb_linkage){ 3, 30, 10, 12 }, -EDOM, "crank + coupler");
	expect_analyse_error((struct wb_linkage){ 3, 10, 30, 12 }, -EDOM, "crank + rocker");

	struct wb_linkage_kinematics kin;
	wb_error err;
	assert_int_equal(wb_linkage_analyse(NULL, &kin, &err), -EINVAL);
	assert_int_equal(wb_linkage_analyse(&table4, NULL, &err), -EINVAL);
}

static void test_change_point(void **state)
{
	/* s + l = p + q: accepted, figures at the limit, never NaN. */
	const struct wb_linkage l[] = {
		{ 2, 9, 5, 6 }, /* a + b = c + d: extended dead centre flat */
		{ 2, 5, 9, 6 }, /* a + c = b + d */
		{ 2, 5, 6, 9 }, /* a + d = b + c: gamma' = 180 */
	};
	(void)state;
	for (size_t i = 0; i < sizeof(l) / sizeof(l[0]); i++) {
		struct wb_linkage_kinematics kin;
		wb_error err;
		int r = wb_linkage_analyse(&l[i], &kin, &err);
		if (r != 0)
			fail_msg("change point %zu: %s", i, err.message);
		assert_true(isfinite(kin.k) && isfinite(kin.swing_deg) &&
		            isfinite(kin.gamma_min_deg));
		assert_true(kin.gamma_min_deg >= 0 && kin.gamma_min_deg <= 90);
	}
	struct wb_linkage_kinematics kin;
	assert_int_equal(wb_linkage_analyse(&l[2], &kin, NULL), 0);
	assert_near(kin.gamma_prime_deg, 180, 1e-9, "gamma' at the change point");
	assert_near(kin.gamma_min_deg, 0, 1e-9, "gamma_min at the change point");
}

static void expect_design_error(double a, double c, double k, double psi, enum wb_linkage_branch br,
                                int want, const char *needle)
{
	struct wb_linkage l, before;
	wb_error err;

	memset(&l, 0x5a, sizeof(l));
	before = l;
	memset(&err, 0, sizeof(err));
	int r = wb_linkage_design(a, c, k, psi, br, &l, &err);
	if (r != want || err.code != -want || !strstr(err.message, needle))
		fail_msg("design %g %g %g %g: returned %d (%s), expected %d with \"%s\"", a, c, k,
		         psi, r, err.message, want, needle);
	assert_memory_equal(&l, &before, sizeof(l));
	assert_int_equal(wb_linkage_design(a, c, k, psi, br, &l, NULL), want);
}

static void test_design_errors(void **state)
{
	(void)state;
	expect_design_error(-1, 10, 1.282, 45, 0, -EINVAL, "crank_mm: expected");
	expect_design_error(0, 10, 1.282, 45, 0, -EINVAL, "crank_mm");
	expect_design_error(DNAN, 10, 1.282, 45, 0, -EINVAL, "crank_mm");
	expect_design_error(3.48, -10, 1.282, 45, 0, -EINVAL, "rocker_mm");
	expect_design_error(3.48, DINF, 1.282, 45, 0, -EINVAL, "rocker_mm");
	expect_design_error(3.48, 10, DNAN, 45, 0, -EINVAL, "k: expected");
	expect_design_error(3.48, 10, 0.78, 45, 0, -EINVAL, "k: expected");
	expect_design_error(3.48, 10, -2, 45, 0, -EINVAL, "k: expected");
	expect_design_error(3.48, 10, 1, 45, 0, -EINVAL, "leaves the coupler free");
	expect_design_error(3.48, 10, 1.282, 0, 0, -EINVAL, "swing_deg: expected");
	expect_design_error(3.48, 10, 1.282, 180, 0, -EINVAL, "swing_deg");
	expect_design_error(3.48, 10, 1.282, -45, 0, -EINVAL, "swing_deg");
	expect_design_error(3.48, 10, 1.282, DNAN, 0, -EINVAL, "swing_deg");
	expect_design_error(3.48, 10, 1.282, 45, (enum wb_linkage_branch)7, -EINVAL, "branch");
	expect_design_error(10, 10, 1.282, 45, 0, -EDOM, "must be shorter than the rocker");
	/* 2 * 5 * sin(22.5 deg) = 3.83 mm < 6.96 mm */
	expect_design_error(3.48, 5, 1.282, 45, 0, -EDOM,
	                    "which must be more than the crank's diameter, 6.96 mm");
	expect_design_error(3.48, 10, 1.282, 40, 0, -EDOM, "crank's diameter");
	/* Large k with a small swing: the dead centres of the construction
	 * are not those of one crank-rocker. */
	expect_design_error(3.48, 10, 6, 45, WB_LINKAGE_NEAR, -EDOM,
	                    "extreme positions would lie on opposite sides of the frame line");
	expect_design_error(3.48, 10, 6, 45, WB_LINKAGE_FAR, -EDOM,
	                    "on the far branch: the rocker's two extreme positions");
	expect_design_error(3.48, 10, 1.282, 90, WB_LINKAGE_NEAR, -EDOM, "opposite sides");

	struct wb_linkage l;
	assert_int_equal(wb_linkage_design(3.48, 10, 1.282, 45, 0, NULL, NULL), -EINVAL);
	assert_int_equal(wb_linkage_design(3.48, 10, 1.282, 45, 0, &l, NULL), 0);
}

/* Designs over the paper's optimisation box (c 8..14 mm, k 1..2, swing
 * 25..65 deg, a = 3.48 mm): each either fails with a message or gives a
 * crank-rocker that analyses back to what was asked. */
static void test_design_sweep(void **state)
{
	unsigned ok = 0, refused = 0;

	(void)state;
	for (int i = 0; i < 5000; i++) {
		double c = tu_uniform(8, 14), k = tu_uniform(1.001, 2), psi = tu_uniform(25, 65);
		enum wb_linkage_branch br = tu_int(0, 1);
		struct wb_linkage l;
		struct wb_linkage_kinematics kin;
		wb_error err;
		memset(&err, 0, sizeof(err));
		int r = wb_linkage_design(3.48, c, k, psi, br, &l, &err);
		if (r < 0) {
			assert_int_equal(r, -EDOM);
			assert_true(err.message[0] != '\0');
			refused++;
			continue;
		}
		ok++;
		assert_int_equal(wb_linkage_analyse(&l, &kin, &err), 0);
		assert_near(kin.k, k, 1e-9 * k, "sweep k");
		assert_near(kin.swing_deg, psi, 1e-9 * psi, "sweep swing");
		assert_int_equal(kin.branch, br);
	}
	fprintf(stderr, "# design sweep: %u designs, %u refused\n", ok, refused);
	assert_true(ok > 1000);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_table4_analyse),    cmocka_unit_test(test_table4_design),
		cmocka_unit_test(test_round_trip),        cmocka_unit_test(test_simulation),
		cmocka_unit_test(test_pose_dead_centres), cmocka_unit_test(test_theta_k),
		cmocka_unit_test(test_analyse_errors),    cmocka_unit_test(test_change_point),
		cmocka_unit_test(test_design_errors),     cmocka_unit_test(test_design_sweep),
	};
	tu_seed();
	return cmocka_run_group_tests(tests, NULL, NULL);
}
