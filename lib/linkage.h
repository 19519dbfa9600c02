/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * Crank-rocker four-bar kinematics (DESIGN.md "Linkage kinematics"; the
 * paper's section 2.1, eqs. 1-7 and 17, and section 3.3, eqs. 18-21).
 *
 * The links, in mm: crank a (O1A, driven round by the motor), coupler b
 * (AB), rocker c (O2B, carries the wing), frame d (O1O2, fixed). The
 * frame lies along +x from the crank pivot O1 = (0, 0) to the rocker
 * pivot O2 = (d, 0); angles are in degrees, counter-clockwise positive,
 * and the coupler joint B is taken above the frame line (the other
 * assembly is the mirror image and has the same figures).
 *
 * The rocker swings between two dead-centre positions, where crank and
 * coupler are collinear: extended (|O1B| = b + a) and folded
 * (|O1B| = b - a). The crank angle between the two dead-centre lines is
 * theta; the crank then turns 180 + theta between one dead centre and the
 * other and 180 - theta back, so the quick-return ratio, the slower stroke
 * over the faster (eq. 17 with the strokes named so that k >= 1), is
 * k = (180 + theta) / (180 - theta), and theta = 180 (k - 1) / (k + 1)
 * (eq. 21). Which stroke is the slow one depends on the way the crank
 * turns; k does not.
 *
 * The transmission angle mu, between coupler and rocker, lies between
 * gamma (crank along the frame towards O2, |AO2| = d - a, eq. 6) and
 * gamma' (crank pointing away, |AO2| = d + a, eq. 7); the minimum
 * transmission angle is min(gamma, 180 - gamma').
 *
 * Pure computation: no allocation, no I/O, no globals; thread-safe.
 */

#include <stddef.h>

#include "error.h"

/* Rod lengths, mm. */
struct wb_linkage {
	double crank_mm;   /* a, O1A */
	double coupler_mm; /* b, AB */
	double rocker_mm;  /* c, O2B */
	double frame_mm;   /* d, O1O2 */
};

/*
 * The two designs that give the same a, c, k and swing (see
 * wb_linkage_design()): the rocker pivot O2 on the same side of the chord
 * B1B2 between the rocker's dead-centre tip points as the crank pivot O1
 * (NEAR: the shorter frame, the better transmission angle; the paper's
 * Table 4 design), or on the other side (FAR). When O1 lies on the line
 * B1B2 (k = 1) the two are the same.
 */
enum wb_linkage_branch {
	WB_LINKAGE_NEAR = 0,
	WB_LINKAGE_FAR = 1,
};

/* What wb_linkage_analyse() derives from the rod lengths. Angles in
 * degrees. */
struct wb_linkage_kinematics {
	/* Quick-return ratio, the slower stroke over the faster, >= 1. */
	double k;
	/* Flapping swing psi: the angle the rocker turns between its dead
	 * centres, 0 < psi < 180. */
	double swing_deg;
	/* theta: the crank angle between the two dead-centre lines,
	 * 0 <= theta < 180. */
	double dead_centre_deg;
	/* Crank angle (from the frame line O1->O2, counter-clockwise,
	 * 0 <= x < 360) at the extended and at the folded dead centre. */
	double crank_extended_deg;
	double crank_folded_deg;
	/* Rocker angle at O2 between O2->O1 and O2->B (0 < x < 180) at the
	 * two dead centres; their difference is the swing. */
	double rocker_extended_deg;
	double rocker_folded_deg;
	/* Transmission angles of eqs. 6 (crank towards O2) and 7 (crank away
	 * from O2), 0 <= gamma <= gamma' <= 180, and min(gamma,
	 * 180 - gamma'). */
	double gamma_deg;
	double gamma_prime_deg;
	double gamma_min_deg;
	/* The design branch these lengths belong to (see
	 * wb_linkage_design()). */
	enum wb_linkage_branch branch;
};

/* The mechanism at one crank angle (wb_linkage_pose()). */
struct wb_linkage_pose {
	/* Rocker angle at O2 between O2->O1 and O2->B, 0..180. */
	double rocker_deg;
	/* Direction of the coupler A->B, -180..180, counter-clockwise from
	 * the frame line. */
	double coupler_deg;
	/* Transmission angle between BA and BO2, 0..180. */
	double transmission_deg;
};

/*
 * Why a linkage function failed (lib/basic/error.h): filled in when one
 * fails, left alone when it succeeds. The message names the quantity and
 * what is wrong: "coupler_mm: expected a finite length above 0 mm, got
 * -1", "not a crank-rocker: ...", EINVAL for a parameter out of its range,
 * EDOM for values that are each fine but make no crank-rocker; no file,
 * line or field. A command prints it after "wingbench: linkage: ".
 */

/* theta = 180 (k - 1) / (k + 1), degrees (eq. 21), for finite k > 0;
 * NaN otherwise. */
double wb_linkage_theta_deg(double k);

/* k = (180 + theta) / (180 - theta) for -180 < theta_deg < 180; NaN
 * otherwise. */
double wb_linkage_k(double theta_deg);

/*
 * Checks that l is a crank-rocker: every length finite and above 0 mm,
 * the crank strictly shorter than each other link, and Grashof's
 * condition s + l <= p + q (shortest plus longest at most the sum of the
 * other two). Equality, a change-point linkage, is accepted: its figures
 * are the limits (a transmission angle of 0 or a degenerate dead centre).
 * Returns 0, -EINVAL (a length not finite or not above 0) or -EDOM (not a
 * crank-rocker), with *ret_err (may be NULL) saying which and why.
 */
int wb_linkage_check(const struct wb_linkage *l, wb_error *ret_err);

/*
 * The closed forms: dead centres, swing, theta, k, transmission angles and
 * branch of crank-rocker l (checked as wb_linkage_check() does). Every
 * angle comes from a triangle of two links and a distance; one whose sides
 * break the triangle inequality (the arccos argument of eqs. 1-7 outside
 * [-1, 1]) beyond rounding is an -EDOM error naming it, never a NaN.
 * Returns 0 and fills *ret_kin, or a negative errno (*ret_kin untouched,
 * *ret_err, which may be NULL, filled).
 */
int wb_linkage_analyse(const struct wb_linkage *l, struct wb_linkage_kinematics *ret_kin,
                       wb_error *ret_err);

/*
 * The design direction (paper section 3.3): the coupler b and frame d of
 * the crank-rocker with crank a = crank_mm, rocker c = rocker_mm (finite,
 * above 0, a < c), quick-return ratio k (finite, > 1) and swing psi =
 * swing_deg (0 < psi < 180), on the given branch.
 *
 * The rocker's dead-centre tips B1, B2 are a chord 2 c sin(psi / 2) long
 * of the circle of radius c about O2, so O2 lies on its perpendicular
 * bisector at c cos(psi / 2) from it; the crank pivot O1 sees B1 at b + a
 * and B2 at b - a, theta apart. The law of cosines in O1B1B2 gives b
 * (eq. 18), and O1O2 by the median and the height of O1 over B1B2:
 *
 *   b^2 = (c^2 sin^2(psi/2) - a^2 cos^2(theta/2)) / sin^2(theta/2)
 *   d^2 = a^2 + b^2 + c^2 cos(psi) -+ (b^2 - a^2) sin(theta) cot(psi/2)
 *
 * with - for the near branch and + for the far one. A solution needs
 * c sin(psi / 2) > a (the rocker's tip must travel further than the
 * crank's diameter); the result is then analysed again and must be a
 * crank-rocker with the asked k and swing (1e-7 relative), or the design
 * is refused (-EDOM).
 *
 * k = 1 is refused (-EINVAL): without quick return the chord must be
 * exactly 2a and b is free, so no single design follows.
 *
 * Returns 0 and fills *ret_linkage (all four lengths), or a negative
 * errno (*ret_linkage untouched, *ret_err, which may be NULL, filled).
 */
int wb_linkage_design(double crank_mm, double rocker_mm, double k, double swing_deg,
                      enum wb_linkage_branch branch, struct wb_linkage *ret_linkage,
                      wb_error *ret_err);

/*
 * Position analysis (eqs. 8-11): the mechanism l (a crank-rocker, checked)
 * at crank angle crank_deg (finite; any value, taken modulo 360), with the
 * coupler joint in the assembly above the frame line at the dead centres
 * (the one wb_linkage_analyse() describes). Returns 0 and fills *ret_pose,
 * or a negative errno as wb_linkage_check().
 */
int wb_linkage_pose(const struct wb_linkage *l, double crank_deg, struct wb_linkage_pose *ret_pose,
                    wb_error *ret_err);
