/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * The simulated source (lib/source-sim.c, [daq] source = sim): the
 * simulated rig (lib/simrig.h) behind lib/source.h, paced against the
 * clock. What it takes from the rig file: daq.rate_hz; the calibration
 * file's working matrix with the rig's tool transform, exactly as the
 * analysis reads it (lib/pipeline.h), or without a file the simrig's
 * built-in one (wb_simrig_default_cal()); sensor.lift_axis (a force) and
 * lift_sign; power.shunt_ohm and shunt_gain; motor.volts_per_hz (the
 * motor is wound for it) and max_v (the highest drive).
 *
 * A run (wb_source_prepare()) sets the swing, k, the wing mass (NaN: the
 * simrig's 1.55 g) and the wing factor below; a source never prepared
 * runs the reference (Table 4, Wing8235 [0.5, 0.8] mm, 1.55 g) with a
 * seed from the clock. Each start is a new repetition: the simulated rig
 * is made afresh (time 0, drive 0 V, the crank at rest), the r-th start
 * since the prepare (r from 0) seeded with the run's seed + r, so that no
 * two repetitions are the same noise and the first is exactly
 * wb_simrig_new() of the same configuration and the run's seed.
 *
 * Frames are made when they are read: each read makes those due by the
 * clock (scaled by the speed), at most the reader's max, from the drive
 * set last; a reader further behind than WB_SOURCE_BUFFER_S (4 s) of
 * frames gets -EPIPE, as a Comedi card's buffer overruns.
 */

/*
 * The wing factor the simulated rig scales lift and drag by for a wing of
 * layout "Wing<alpha><beta>" (lib/store.h, wb_store_layout_parse()) and
 * vein diameters inner_mm, outer_mm (finite, above 0, at most 10 mm):
 *
 *     s = (sin alpha + sin beta) / 2
 *     q = (inner^4 + outer^4) / (0.5^4 + 0.8^4)
 *     w = (0.7 + 0.3 s q^(1/4)) / (0.7 + 0.3 s_ref),
 *     s_ref = (sin 82 deg + sin 35 deg) / 2 = 0.7819
 *
 * s is how far the veins brace the membrane across the stroke (0 along
 * the leading edge, 1 along its normal), q their bending stiffness against
 * the reference pair's (a round rod's second moment of area goes as d^4),
 * 0.7 what the leading edge and the membrane give without veins. So
 * Wing8235 [0.5, 0.8] mm is 1 exactly; Wing00 (both veins along the
 * leading edge: no bracing) 0.749 whatever the diameters; Wing0535 [0.5,
 * 0.8] 0.855, Wing8989 1.070; Wing8235 with veins [0.3, 0.5] 0.905, with
 * [0.8, 1.2] 1.129; at most 5.35 (Wing8989, both veins 10 mm). Smooth in all four, increasing in each.
 *
 * layout NULL is the reference wing: 1 whatever the diameters. Returns 0
 * and *ret_factor, or -EINVAL (a layout that does not parse, a diameter
 * out of range; *ret_factor untouched).
 */
int wb_source_sim_wing_factor(const char *layout, double inner_mm, double outer_mm,
                              double *ret_factor);
