/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * Crank-rocker four-bar kinematics: see linkage.h for the geometry and the
 * conventions.
 *
 * Angles come from triangles of known sides. The paper writes them as
 * arccos of the law of cosines (eqs. 1-7); arccos loses half the digits
 * near 0 and 180 degrees (a swing of a few degrees, a transmission angle
 * near 0), so the angle is computed with Kahan's formula for needle-like
 * triangles instead, after the same check that the arccos form needs: the
 * triangle inequality, i.e. its argument in [-1, 1].
 */
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdio.h>
#include <string.h>

#include "linkage.h"

#define DEG (180.0 / M_PI)
#define RAD (M_PI / 180.0)

/* Rounding allowed on the triangle inequality, relative to the perimeter:
 * a triangle that breaks it by less is flat (an angle of 0 or 180). */
#define FLAT_TOL 1e-12

/* How closely a design must analyse back to what was asked. */
#define DESIGN_TOL 1e-7

/* The messages name the quantity themselves ("coupler_mm: ..."), the
 * way a command shows them after "linkage: ". */
static int set_error(wb_error *err, int error, const char *fmt, ...)
	__attribute__((format(printf, 3, 4)));

static int set_error(wb_error *err, int error, const char *fmt, ...)
{
	va_list ap;
	int r;

	va_start(ap, fmt);
	r = wb_error_setv(err, error, NULL, 0, NULL, fmt, ap);
	va_end(ap);
	return r;
}

double wb_linkage_theta_deg(double k)
{
	if (!isfinite(k) || k <= 0)
		return (double)NAN;
	return 180.0 * (k - 1) / (k + 1);
}

double wb_linkage_k(double theta_deg)
{
	if (!(theta_deg > -180 && theta_deg < 180))
		return (double)NAN;
	return (180.0 + theta_deg) / (180.0 - theta_deg);
}

/*
 * The angle (radians) between sides x and y of a triangle whose third
 * side, opposite it, is z; all > 0. A triangle that does not close (z
 * longer than x + y or shorter than |x - y|) by more than rounding is an
 * error, -EDOM, described with what (e.g. "rocker angle at the extended
 * dead centre").
 */
static int triangle_angle(double x, double y, double z, const char *what, double *ret_rad,
                          wb_error *err)
{
	double p = x > y ? x : y, q = x > y ? y : x; /* p >= q */
	double tol = FLAT_TOL * (x + y + z);

	if (z > p + q) {
		if (z - (p + q) > tol)
			return set_error(err, EDOM,
			                 "%s: sides %.9g and %.9g mm cannot reach %.9g mm "
			                 "(arccos argument below -1)",
			                 what, x, y, z);
		*ret_rad = M_PI;
		return 0;
	}
	if (z < p - q) {
		if ((p - q) - z > tol)
			return set_error(err, EDOM,
			                 "%s: sides %.9g and %.9g mm cannot close on %.9g mm "
			                 "(arccos argument above 1)",
			                 what, x, y, z);
		*ret_rad = 0;
		return 0;
	}
	/* Kahan, "Miscalculating area and angles of a needle-like triangle":
	 * p >= q, and mu = z - (p - q) or q - (p - z), whichever has its
	 * operands ordered. */
	double mu = q >= z ? z - (p - q) : q - (p - z);
	double num = ((p - q) + z) * mu;
	double den = (p + (q + z)) * ((p - z) + q);
	if (den <= 0) {
		*ret_rad = M_PI;
		return 0;
	}
	*ret_rad = 2 * atan(sqrt(num / den));
	return 0;
}

static const char *const link_names[4] = { "crank", "coupler", "rocker", "frame" };

int wb_linkage_check(const struct wb_linkage *l, wb_error *ret_err)
{
	if (!l)
		return set_error(ret_err, EINVAL, "no linkage given");

	const double v[4] = { l->crank_mm, l->coupler_mm, l->rocker_mm, l->frame_mm };
	for (int i = 0; i < 4; i++)
		if (!isfinite(v[i]) || v[i] <= 0)
			return set_error(ret_err, EINVAL,
			                 "%s_mm: expected a finite length above 0 mm, got %.9g",
			                 link_names[i], v[i]);
	for (int i = 1; i < 4; i++)
		if (!(v[0] < v[i]))
			return set_error(ret_err, EDOM,
			                 "not a crank-rocker: the crank (%.9g mm) must be the "
			                 "shortest link, but the %s is %.9g mm",
			                 v[0], link_names[i], v[i]);

	int longest = 1;
	for (int i = 2; i < 4; i++)
		if (v[i] > v[longest])
			longest = i;
	double others = 0;
	for (int i = 1; i < 4; i++)
		if (i != longest)
			others += v[i];
	if (v[0] + v[longest] > others)
		return set_error(ret_err, EDOM,
		                 "not a crank-rocker: Grashof's condition fails: crank + %s "
		                 "= %.9g mm is more than the other two together, %.9g mm "
		                 "(the crank cannot turn all the way round)",
		                 link_names[longest], v[0] + v[longest], others);
	return 0;
}

int wb_linkage_analyse(const struct wb_linkage *l, struct wb_linkage_kinematics *ret_kin,
                       wb_error *ret_err)
{
	struct wb_linkage_kinematics kin;
	double be, bf, ae, af, g, gp;
	int r;

	r = wb_linkage_check(l, ret_err);
	if (r < 0)
		return r;
	if (!ret_kin)
		return set_error(ret_err, EINVAL, "nowhere to put the result");

	const double a = l->crank_mm, b = l->coupler_mm, c = l->rocker_mm, d = l->frame_mm;

	/* Eqs. 1, 3: the rocker at the dead centres, from the triangles
	 * O1 O2 B with |O1B| = b + a and b - a. */
	if ((r = triangle_angle(d, c, b + a, "rocker angle at the extended dead centre", &be,
	                        ret_err)) < 0 ||
	    (r = triangle_angle(d, c, b - a, "rocker angle at the folded dead centre", &bf,
	                        ret_err)) < 0)
		return r;
	/* Eqs. 2, 4: the crank. */
	if ((r = triangle_angle(d, b + a, c, "crank angle at the extended dead centre", &ae,
	                        ret_err)) < 0 ||
	    (r = triangle_angle(d, b - a, c, "crank angle at the folded dead centre", &af,
	                        ret_err)) < 0)
		return r;
	/* Eqs. 6, 7. */
	if ((r = triangle_angle(b, c, d - a,
	                        "transmission angle gamma (crank towards the rocker pivot)", &g,
	                        ret_err)) < 0 ||
	    (r = triangle_angle(b, c, d + a,
	                        "transmission angle gamma' (crank away from the rocker pivot)", &gp,
	                        ret_err)) < 0)
		return r;

	/* Counter-clockwise from the extended dead centre (crank at ae) to
	 * the folded one (crank at af + 180) the crank turns
	 * 180 + (af - ae) (eq. 5, there with the opposite sense). */
	double theta_signed = (af - ae) * DEG;

	kin.swing_deg = (be - bf) * DEG;
	kin.dead_centre_deg = fabs(theta_signed);
	kin.k = wb_linkage_k(kin.dead_centre_deg);
	kin.crank_extended_deg = ae * DEG;
	kin.crank_folded_deg = af * DEG + 180.0;
	kin.rocker_extended_deg = be * DEG;
	kin.rocker_folded_deg = bf * DEG;
	kin.gamma_deg = g * DEG;
	kin.gamma_prime_deg = gp * DEG;
	kin.gamma_min_deg = fmin(kin.gamma_deg, 180.0 - kin.gamma_prime_deg);
	/* With B above the frame line, O1 and O2 lie on the same side of
	 * the chord B1B2 exactly when the counter-clockwise stroke from the
	 * extended to the folded dead centre is the long one (tests/
	 * test-linkage.c checks this against the geometry). */
	kin.branch = theta_signed >= 0 ? WB_LINKAGE_NEAR : WB_LINKAGE_FAR;

	if (!isfinite(kin.k) || !(kin.swing_deg > 0))
		return set_error(ret_err, EDOM,
		                 "degenerate linkage: swing %.9g deg, dead-centre angle %.9g deg",
		                 kin.swing_deg, kin.dead_centre_deg);
	*ret_kin = kin;
	return 0;
}

static bool close_to(double x, double want)
{
	return fabs(x - want) <= DESIGN_TOL * fmax(1.0, fabs(want));
}

int wb_linkage_design(double crank_mm, double rocker_mm, double k, double swing_deg,
                      enum wb_linkage_branch branch, struct wb_linkage *ret_linkage,
                      wb_error *ret_err)
{
	const double a = crank_mm, c = rocker_mm;
	struct wb_linkage_kinematics kin;
	wb_error sub;
	int r;

	if (!isfinite(a) || a <= 0)
		return set_error(ret_err, EINVAL,
		                 "crank_mm: expected a finite length above 0 mm, got %.9g", a);
	if (!isfinite(c) || c <= 0)
		return set_error(ret_err, EINVAL,
		                 "rocker_mm: expected a finite length above 0 mm, got %.9g", c);
	if (!isfinite(k) || k < 1)
		return set_error(ret_err, EINVAL,
		                 "k: expected a finite quick-return ratio above 1 (the slower "
		                 "stroke over the faster), got %.9g",
		                 k);
	if (k == 1)
		return set_error(ret_err, EINVAL,
		                 "k: 1 (no quick return) leaves the coupler free: the rocker "
		                 "tip's travel must then equal the crank's diameter and any "
		                 "coupler fits; give k above 1");
	if (!(swing_deg > 0 && swing_deg < 180))
		return set_error(ret_err, EINVAL,
		                 "swing_deg: expected an angle above 0 and below 180 deg, got %.9g",
		                 swing_deg);
	if (branch != WB_LINKAGE_NEAR && branch != WB_LINKAGE_FAR)
		return set_error(ret_err, EINVAL, "branch: expected near or far");
	if (!ret_linkage)
		return set_error(ret_err, EINVAL, "nowhere to put the result");
	if (!(a < c))
		return set_error(ret_err, EDOM,
		                 "not a crank-rocker: the crank (%.9g mm) must be shorter "
		                 "than the rocker (%.9g mm)",
		                 a, c);

	const double theta = wb_linkage_theta_deg(k) * RAD;
	const double h = swing_deg * RAD / 2;
	const double sh = sin(h), st2 = sin(theta / 2), ct2 = cos(theta / 2);

	/* |O1B1| - |O1B2| = 2a cannot exceed |B1B2| = 2 c sin(psi/2), and
	 * b > a needs it strictly. */
	if (!(c * sh > a))
		return set_error(ret_err, EDOM,
		                 "no crank-rocker: a swing of %.9g deg moves the tip of a "
		                 "%.9g mm rocker %.9g mm, which must be more than the crank's "
		                 "diameter, %.9g mm; give a longer rocker, a larger swing or a "
		                 "shorter crank",
		                 swing_deg, c, 2 * c * sh, 2 * a);

	/* Eq. 18 in the form without cancellation at small theta: the law
	 * of cosines in O1B1B2, 4c^2 sin^2(psi/2) = 2b^2 (1 - cos theta)
	 * + 2a^2 (1 + cos theta). */
	const double b2 = ((c * sh) * (c * sh) - (a * ct2) * (a * ct2)) / (st2 * st2);
	const double b = sqrt(b2);

	/* O2 = M +- c cos(psi/2) n, M the chord's midpoint, n its unit
	 * normal: |O1M|^2 = a^2 + b^2 - c^2 sin^2(psi/2) (the median), and
	 * the height of O1 over B1B2 is (b^2 - a^2) sin theta / |B1B2|. */
	const double cross = (b2 - a * a) * sin(theta) * cos(h) / sh;
	const double base = a * a + b2 + c * c * cos(2 * h);
	const double d2 = branch == WB_LINKAGE_NEAR ? base - cross : base + cross;
	if (!(d2 > 0))
		return set_error(ret_err, EDOM,
		                 "no crank-rocker: the rocker pivot falls on the crank pivot "
		                 "(crank %.9g mm, rocker %.9g mm, k %.9g, swing %.9g deg)",
		                 a, c, k, swing_deg);

	const struct wb_linkage l = { a, b, c, sqrt(d2) };

	/* B1 and B2 must lie on one side of the frame line O1O2, or they are
	 * not the dead centres of one assembly: in coordinates with O1 at the
	 * origin and B1 on +x. */
	const double b1x = b + a, b2x = (b - a) * cos(theta), b2y = (b - a) * sin(theta);
	const double mx = (b1x + b2x) / 2, my = b2y / 2;
	const double ux = b2x - b1x, uy = b2y, len = hypot(ux, uy);
	const double nx = -uy / len, ny = ux / len;
	const double o1_side = -(nx * mx + ny * my);
	const double t = (o1_side >= 0) == (branch == WB_LINKAGE_NEAR) ? c * cos(h) : -c * cos(h);
	const double ox = mx + t * nx, oy = my + t * ny;
	const double s1 = -oy * b1x, s2 = ox * b2y - oy * b2x;
	if (s1 * s2 < 0)
		return set_error(ret_err, EDOM,
		                 "no crank-rocker with crank %.9g mm, rocker %.9g mm, k %.9g "
		                 "and swing %.9g deg on the %s branch: the rocker's two "
		                 "extreme positions would lie on opposite sides of the frame "
		                 "line, so no one assembly passes through both",
		                 a, c, k, swing_deg, branch == WB_LINKAGE_NEAR ? "near" : "far");

	/* The construction puts B1 and B2 at the right distances; they must
	 * also be the dead centres of one assembly of a crank-rocker. */
	r = wb_linkage_analyse(&l, &kin, &sub);
	if (r < 0)
		return set_error(ret_err, EDOM,
		                 "no crank-rocker with crank %.9g mm, rocker %.9g mm, k %.9g "
		                 "and swing %.9g deg: the solution (coupler %.9g mm, frame "
		                 "%.9g mm) is %s",
		                 a, c, k, swing_deg, l.coupler_mm, l.frame_mm, sub.message);
	if (!close_to(kin.k, k) || !close_to(kin.swing_deg, swing_deg) || kin.branch != branch)
		return set_error(ret_err, EDOM,
		                 "no crank-rocker with crank %.9g mm, rocker %.9g mm, k %.9g "
		                 "and swing %.9g deg on the %s branch: the solution "
		                 "(coupler %.9g mm, frame %.9g mm) swings %.9g deg with "
		                 "k %.9g",
		                 a, c, k, swing_deg, branch == WB_LINKAGE_NEAR ? "near" : "far",
		                 l.coupler_mm, l.frame_mm, kin.swing_deg, kin.k);
	*ret_linkage = l;
	return 0;
}

int wb_linkage_pose(const struct wb_linkage *l, double crank_deg, struct wb_linkage_pose *ret_pose,
                    wb_error *ret_err)
{
	int r = wb_linkage_check(l, ret_err);
	if (r < 0)
		return r;
	if (!isfinite(crank_deg))
		return set_error(ret_err, EINVAL, "crank_deg: expected a finite angle, got %.9g",
		                 crank_deg);
	if (!ret_pose)
		return set_error(ret_err, EINVAL, "nowhere to put the result");

	const double a = l->crank_mm, b = l->coupler_mm, c = l->rocker_mm, d = l->frame_mm;
	const double phi = fmod(crank_deg, 360.0) * RAD;
	/* Crank pin A; the rocker pivot seen from it. */
	const double ax = a * cos(phi), ay = a * sin(phi);
	const double ex = d - ax, ey = -ay;
	const double e = hypot(ex, ey);
	double delta, mu;

	/* B is at b from A and c from O2, to the left of A->O2 (the
	 * assembly with B above the frame at the dead centres). */
	if ((r = triangle_angle(b, e, c, "coupler angle", &delta, ret_err)) < 0 ||
	    (r = triangle_angle(b, c, e, "transmission angle", &mu, ret_err)) < 0)
		return r;
	const double dir = atan2(ey, ex) + delta;
	const double bx = ax + b * cos(dir), by = ay + b * sin(dir);

	ret_pose->coupler_deg = remainder(dir * DEG, 360.0);
	ret_pose->rocker_deg = remainder(180.0 - atan2(by, bx - d) * DEG, 360.0);
	ret_pose->transmission_deg = mu * DEG;
	return 0;
}
