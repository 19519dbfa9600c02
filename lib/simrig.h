/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * The simulated rig: the force test stand in software (DESIGN.md "Channels
 * and the rig"; the paper's sections 2.1, 2.3 and 3), for the daemon's
 * demo, its integration tests and a lab without hardware. It makes frames
 * of raw volts on demand, nine channels a frame in this order:
 *
 *     sg0..sg5 (the Nano17's gauges), v_motor, v_shunt, trigger
 *
 * interleaved, frames[i * WB_SIMRIG_CHANNELS + c]. The physics only: no
 * I/O, no threads, no globals, no clock; memory is allocated by
 * wb_simrig_new() and nowhere else; the same configuration and seed give
 * the same volts, bit for bit, however the frames are asked for (one call
 * of n frames or n calls of one). One thread at a time per object.
 *
 * Symbols: theta the crank angle (rad), Omega = dtheta/dt the crank speed
 * (rad/s), f = Omega / 2 pi the crank (flapping) frequency (Hz), phi the
 * stroke angle (rad), phi' = dphi/dtheta, phi'' = d2phi/dtheta2, so that
 * phi_dot = phi' Omega and phi_ddot = phi'' Omega^2.
 *
 * 1. Mechanism (linkage.h; the paper's section 2.1 and Table 4). A
 *    crank-rocker on the near branch with Table 4's crank a = 3.48 mm and
 *    coupler b = 8.9565 mm (what wb_linkage_design() gives for crank 3.48,
 *    rocker 10 mm, k 1.282, swing 45 deg). The run's swing psi and
 *    quick-return ratio k set the rocker, eq. 18 solved for c,
 *
 *        c = sqrt(b^2 sin^2(theta_k/2) + a^2 cos^2(theta_k/2)) / sin(psi/2),
 *        theta_k = 180 (k - 1) / (k + 1)   (eq. 21),
 *
 *    and wb_linkage_design() the frame d: at the reference this is Table 4
 *    (c 10.00, d 10.04 mm). Why not c = 10 mm always: a 10 mm rocker
 *    cannot swing less than 40.7 deg about a 3.48 mm crank, and its
 *    coupler grows without bound as k -> 1 (203 mm at k 1.01); the
 *    paper's optimisation (eq. 22) varies c the same way. k below 1.0001
 *    is the centric crank-rocker, c = a / sin(psi/2), d^2 = a^2 + b^2 +
 *    c^2 cos psi (wb_linkage_design()'s d at theta = 0; it refuses k = 1,
 *    where b is free), checked with wb_linkage_analyse(). The crank turns
 *    counter-clockwise; the stroke angle is wb_linkage_pose()'s rocker
 *    angle less the middle of its swing, phi = rocker - (rocker_extended
 *    + rocker_folded) / 2: phi swings +-psi/2, one stroke in 180 + theta_k
 *    degrees of crank and the other in 180 - theta_k (quick return).
 *    phi' and phi'' are central differences of poses 0.05 deg apart.
 *
 * 2. Aerodynamics, quasi-steady, one wing of section 2.1.2's planform
 *    (span R = 140 mm, root and tip chords 88 and 58 mm: area S = 0.01022
 *    m^2, radius of the second moment of area r2 = 0.5469 R, centre of
 *    pressure r_cp = 0.7328 R = 102.6 mm), air rho = 1.225 kg/m^3
 *    (section 2.2). With w the wing factor (1: Wing8235, veins [0.5,
 *    0.8] mm):
 *
 *        lift  L = w (K_L phi_dot^2 + K_R phi phi_ddot)              N
 *        drag  D = w K_D phi_dot |phi_dot|   (against the stroke)    N
 *        K_L = rho S r2^2 C_L / 2 = 3.952e-4 N s^2/rad^2,  C_L = 10.769
 *        K_R = 0.5 K_L,  K_D = 0.1525 K_L
 *
 *    The first term is translational lift, positive on both strokes. The
 *    second stands for the rotational and added-mass forces of stroke
 *    reversal: it follows the stroke's angular acceleration, signed by the
 *    stroke position, so it is zero at mid-stroke and negative at both
 *    reversals (there phi_dot = 0 and phi phi_ddot < 0): a negative lobe.
 *    The mean of phi phi_ddot over a cycle is minus that of phi_dot^2, so
 *    the mean lift is w (K_L - K_R) cos(beta) mean(phi_dot^2) and a small
 *    drag term: proportional to f^2 and to w, growing with the swing (as
 *    psi^2, quasi-steady: 0.115 N at 30 deg, 0.465 N at 60) and with k
 *    (0.248 N at k = 1). C_L is fitted so that the reference gives the
 *    paper's 0.260 N (Table 3, No. 13; the golden run's truth, 0.2599 N);
 *    it is high for a real wing's because it stands for the whole measured
 *    wing. The peak lift is several times the mean (7 at the reference,
 *    5-10 across the range), the lobe about -3 x the mean.
 *
 *    Wing inertia: a point mass m (wing_mass_g, Table 2) at r_m = 0.35 R
 *    = 49 mm on the span axis, accelerating at r_m (phi_ddot e_t -
 *    phi_dot^2 e_r); the stand feels -m times that: mostly horizontal,
 *    with a mean of zero (to 1e-8 of the lift: the central differences).
 *
 *    Geometry (stand frame: z up, x along the stroke at mid-stroke): the
 *    stroke plane is tilted by beta = 3 deg about x; e_r = (sin phi,
 *    cos phi cos beta, cos phi sin beta) along the span, e_t = de_r/dphi
 *    along the stroke, n = (0, -sin beta, cos beta) its normal. The force
 *    on the stand F = L n - D e_t - m r_m (phi_ddot e_t - phi_dot^2 e_r):
 *    drag and inertia on Fx (and Fy), and through the tilt a little of
 *    them on Fz. Torques about the sensor origin, N mm: T = p_cp x F_aero
 *    + p_m x F_inertia, p = (0, 0, lever_mm) + r e_r, with r = r_cp for
 *    lift and drag, r_m for inertia: the stroke axis crosses the sensor's
 *    z axis lever_mm above its origin. The lift of the truth is the
 *    vertical force, F_z of the stand; the sensor is mounted so that the
 *    vertical is lift_sign times its axis lift_axis (default +Fz), and
 *    its loads are the stand's turned so (a right-handed rotation).
 *
 * 3. Motor: a DC motor with its gearbox, referred to the crank: back-EMF
 *    constant Ke = 0.028622 K V s/rad, winding R = 3.9704 K^2 ohm (K =
 *    volts_per_hz_nominal / 0.2: wound for the rig's nominal gain),
 *    inertia J = 2.5954e-5 kg m^2, Coulomb friction tau_f = 4.8e-4 N m,
 *    viscous friction c_v = 3.8e-6 N m s:
 *
 *        I = (V - Ke Omega) / R + I_ripple                                A
 *        J dOmega/dt = Ke (V - Ke Omega) / R - tau_f - c_v Omega - cbar Omega^2
 *        cbar = mean over a turn of tau_crank / Omega^2
 *        tau_crank = phi' (w K_D r_cp phi_dot |phi_dot| + m r_m^2 phi_ddot)
 *
 *    tau_crank is the torque the wing's drag and inertia take from the
 *    crank (the inertia's averages to zero). The slow speed Omega steps
 *    semi-implicitly once a sample. It is a first-order lag of time
 *    constant tau = J / (Ke^2/R + c_v + 2 cbar Omega): 0.100 s at 20 Hz
 *    with the reference wing (J is chosen so), 0.11-0.12 s at 5 Hz. Drive
 *    0 V: the motor brakes (I = -Ke Omega / R) to a stop in about 0.5 s;
 *    static friction holds it at rest below V = R tau_f / Ke (0.066 V).
 *    Steady state:
 *
 *        V_ss(f) = Ke Omega + R I_ss,  I_ss = (tau_f + c_v Omega + cbar Omega^2) / Ke
 *
 *    4.160 V and 0.1419 A at 20 Hz with the reference wing: 1.040 x the
 *    nominal 0.2 V/Hz (1.009 at 5 Hz, 1.003 at 10, 1.088 at 30; 0.96 for a
 *    30 deg swing), so the nominal gain alone misses the frequency (19.29
 *    Hz for 4 V) and a controller has work to do. At 20 Hz the 0.590 W
 *    are 0.390 W of aerodynamic power, 0.120 W of friction and 0.080 W in
 *    the winding. Within a turn the crank turns uniformly (the gear
 *    train's flywheel); the speed ripple the load torque's swing would
 *    make, delta = -(Omega/J) integral (tau_crank/Omega^2 - cbar) dtheta
 *    (zero mean; inertia-dominated, 2 f tau >> 1), is kept in the back-EMF
 *    only, I_ripple = -Ke delta / R (about +-10 %), so the shunt shows the
 *    current's swing while the means and the truth are those of a uniform
 *    crank. Jitter: each revolution turns at (1 + j) times the speed, j
 *    Gaussian with rms speed_jitter (0.2 %), clipped at 5 rms.
 *    v_motor = V + noise; v_shunt = I shunt_ohm shunt_gain + noise.
 *
 * 4. Trigger: one pulse a revolution, 0 -> 5 V as the crank passes the
 *    extended dead centre (a stroke reversal: every cycle starts with the
 *    slow stroke), back to 0 36 deg later (10 % of a turn). Each edge is a
 *    linear ramp two samples long centred on the instant the crank passes
 *    (a TTL edge through the DAQ's anti-alias filter), so interpolating
 *    linearly at 2.5 V finds that instant exactly. No noise. Below about
 *    20 samples a turn the ramps overlap and the pulse loses height.
 *
 * 5. Sensor: the loads F (Fx, Fy, Fz in N; Tx, Ty, Tz in N mm) become
 *    gauge volts v = C^-1 F' + bias(t) + hum(t) + noise, C the 6 x 6
 *    working matrix (cal), F' the loads as the stand passes them on:
 *    every component through one lightly damped resonance,
 *    H(s) = wn^2 / (s^2 + (wn/Q) s + wn^2), wn = 2 pi vibration_hz (237
 *    Hz), Q = vibration_q (20), by the bilinear transform prewarped at wn.
 *    Its DC gain is 1, so the means are untouched, while the flapping's
 *    harmonics near wn ring up to Q times; the floor keeps it ringing with
 *    a white vertical force of 2e-5 N/sqrt(Hz) at the origin (1.7 mN rms
 *    of Fz at rest). It is left out above 0.4 rate_hz (the anti-alias
 *    filter's job). bias: Gaussian, 0.1 V rms a gauge, plus the drift, a
 *    sinusoid of period 600 s and random phase whose slope is at most
 *    bias_drift_v_per_s (0.5 to 1 times it a gauge). hum: 50 Hz at
 *    amplitude hum_v (peak) on every gauge, random phases. noise: white
 *    Gaussian, gauge_noise_v rms a gauge, 2 mV on v_motor, 0.5 mV on
 *    v_shunt.
 *
 * 6. Truth, from the noise-free values (the loads before the stand's
 *    resonance, V, I): wb_simrig_truth() integrates lift, V I, V and I
 *    over time, by trapezoids between samples split where the crank
 *    passes the trigger, over the whole cycles since the last truth reset,
 *    from the first rising edge after it to the last. The steady truth is
 *    the means over the crank-angle table (step 7) times Omega^2, and
 *    V_ss I_ss.
 *
 * 7. Speed: the shapes per Omega^2 (gauge volts, lift, ripple current)
 *    are tabulated once per object at 4096 crank angles and interpolated
 *    linearly (about 1e-5 of the peak off the continuous model); the
 *    table is the model, so the truth is exact for it. About 6 million
 *    frames a second on one core with everything on, 20 million ideal.
 *
 * The reference (Table 4, 20 Hz, wing factor 1, 1.55 g): mean lift
 * 0.2599 N, peak 1.83 N, minimum -0.80 N; 4.160 V, 0.1419 A, 0.5905 W.
 */

#include <stddef.h>
#include <stdint.h>

#include "error.h"

#define WB_SIMRIG_CHANNELS 9
#define WB_SIMRIG_GAUGES 6

/* Channel indices within a frame. */
enum wb_simrig_channel {
	WB_SIMRIG_SG0 = 0, /* ..SG5 = 5 */
	WB_SIMRIG_V_MOTOR = 6,
	WB_SIMRIG_V_SHUNT = 7,
	WB_SIMRIG_TRIGGER = 8,
};

/* The noise-free values of a frame (wb_simrig_generate()'s loads), in
 * this order, WB_SIMRIG_LOADS of them a frame. */
enum wb_simrig_load {
	WB_SIMRIG_FX = 0, /* loads on the sensor, its axes, N */
	WB_SIMRIG_FY,
	WB_SIMRIG_FZ,
	WB_SIMRIG_TX, /* about its origin, N mm */
	WB_SIMRIG_TY,
	WB_SIMRIG_TZ,
	WB_SIMRIG_LIFT_N,     /* the vertical force, N */
	WB_SIMRIG_POWER_W,    /* V I, W */
	WB_SIMRIG_STROKE_DEG, /* stroke angle phi, +psi/2 at the trigger */
	WB_SIMRIG_CRANK_DEG,  /* crank angle from the trigger's, 0..360 */
	WB_SIMRIG_LOADS,
};

/* Imperfections that can be switched off (wb_simrig_config.disable). */
enum {
	WB_SIMRIG_NO_NOISE = 1u << 0,     /* white noise on gauges, v_motor, v_shunt */
	WB_SIMRIG_NO_HUM = 1u << 1,       /* 50 Hz on the gauges */
	WB_SIMRIG_NO_VIBRATION = 1u << 2, /* the stand's resonance and the floor */
	WB_SIMRIG_NO_DRIFT = 1u << 3,     /* bias drift (the bias itself stays) */
	WB_SIMRIG_NO_JITTER = 1u << 4,    /* cycle-to-cycle speed jitter */
	WB_SIMRIG_IDEAL = (1u << 5) - 1,  /* all of them: the truth's own signals */
};

/*
 * A simulated rig's configuration: plain data, copied by wb_simrig_new().
 * A field whose comment gives "0: x" takes x when it is zero, so that
 * `struct wb_simrig_config c = { .rate_hz = 2000 }` is the reference wing
 * on the built-in calibration. Ranges are inclusive.
 */
struct wb_simrig_config {
	/* Sample rate, Hz; 200..1e7 (at least a few samples a turn). */
	double rate_hz;
	/* Flapping swing psi, deg; 20..90. 0: 45 (Table 4). */
	double amplitude_deg;
	/* Quick-return ratio, the slower stroke's time over the faster's;
	 * 1..2. 0: 1.282 (Table 4). */
	double k;
	/* Scales lift and drag (the wing layout and veins); 0.01..10.
	 * 0: 1, the reference wing (Wing8235, veins [0.5, 0.8] mm). */
	double wing_factor;
	/* Wing mass, g; 0.01..100. 0: 1.55 (Table 2, [0.5, 0.8] mm). */
	double wing_mass_g;
	/* The working matrix C: rows Fx, Fy, Fz (N per gauge volt) and Tx,
	 * Ty, Tz (N mm per gauge volt), columns sg0..sg5, as the analysis
	 * uses it (F = C (v - bias)); inverted once, refused when singular
	 * (condition number above 1e10). All zero: the built-in one
	 * (wb_simrig_default_cal()). */
	double cal[6][WB_SIMRIG_GAUGES];
	/* The lift component: lift_sign times component lift_axis (0 Fx,
	 * 1 Fy, 2 Fz) of the sensor's loads is the vertical force. lift_sign
	 * 1 or -1; 0: +Fz whatever lift_axis says. */
	unsigned lift_axis;
	int lift_sign;
	/* Where the stroke axis crosses the sensor's z axis, mm above the
	 * origin; finite, |x| <= 1000. 0: 6. */
	double lever_mm;
	/* Shunt, ohm, and its amplifier's gain (the rig's [power]); both
	 * above 0, at most 1e3 and 1e5. 0: 0.1 and 20. */
	double shunt_ohm;
	double shunt_gain;
	/* The rig's [motor] volts_per_hz, V/Hz, above 0 and at most 10: the
	 * motor is wound for it (Ke and R scale with it) but its true
	 * steady-state gain differs (step 3). 0: 0.2. */
	double volts_per_hz_nominal;
	/* Imperfections; each finite and >= 0 (0: the default shown).
	 * gauge_noise_v: rms, V (0.5e-3); hum_v: 50 Hz peak, V (0.3e-3);
	 * bias_drift_v_per_s: largest slope, V/s (2e-6); speed_jitter: rms
	 * fraction of speed a revolution, at most 0.05 (0.002). */
	double gauge_noise_v;
	double hum_v;
	double bias_drift_v_per_s;
	double speed_jitter;
	/* The stand's resonance: frequency, Hz, 1..1e5 (237), and Q,
	 * 0.5..1000 (20). */
	double vibration_hz;
	double vibration_q;
	/* WB_SIMRIG_NO_* bits: what to leave out; 0: nothing. */
	unsigned disable;
	/* Seeds the rig's own generator (xoshiro256**): the bias, the phases,
	 * the noise, the jitter. Any value. */
	uint64_t seed;
};

typedef struct wb_simrig wb_simrig;

/* What a stretch of generated frames held (wb_simrig_truth()), or a
 * steady state holds (wb_simrig_steady_truth()), from noise-free values. */
struct wb_simrig_truth {
	double mean_lift_n;    /* the vertical force, N */
	double mean_power_w;   /* electrical, V I, W */
	double mean_drive_v;   /* V */
	double mean_current_a; /* I, A */
	double crank_hz;       /* cycles over their duration */
	size_t cycles;         /* whole cycles behind the means (steady: 1) */
};

/*
 * The built-in working matrix (the golden run's FT90017, a Nano17
 * SI-25-0.25's UserAxis rows), the one cal = all zero takes; what an
 * analysis of the simulated rig without a calibration file must use.
 * Fills ret_cal (6 x 6, rows Fx..Tz).
 */
void wb_simrig_default_cal(double ret_cal[6][WB_SIMRIG_GAUGES]);

/*
 * An ATI calibration file (lib/atical.h; version 1.0, N and N-mm, scale 1,
 * no basic transform) whose working matrix is exactly the built-in one:
 * serial "SIM-FT90017", the Nano17's rated loads. For a rig file of the
 * simulated rig written on the spot (wingbench demo). A new string, or
 * NULL with errno ENOMEM.
 */
char *wb_simrig_cal_text(void);

/*
 * A simulated rig at rest (drive 0 V, time 0, the crank half a turn from
 * the trigger's angle, so the trigger is low), configured by *cfg
 * (checked as its comments say; copied). NULL with errno EINVAL (a field
 * out of range, a singular calibration: *ret_err, which may be NULL,
 * names the field), EDOM (no crank-rocker for that swing and k; none
 * within the ranges above) or ENOMEM. Takes a few milliseconds (the
 * table).
 */
wb_simrig *wb_simrig_new(const struct wb_simrig_config *cfg, wb_error *ret_err);

/* Frees s; NULL is fine. Returns NULL. */
wb_simrig *wb_simrig_free(wb_simrig *s);

/*
 * Sets the motor's drive from the next frame on: volts finite, 0..60 x
 * volts_per_hz_nominal (12 V at 0.2 V/Hz). Returns 0 or -EINVAL (the
 * drive unchanged).
 */
int wb_simrig_set_drive(wb_simrig *s, double volts);

/*
 * The next nframes frames into frames (nframes x WB_SIMRIG_CHANNELS
 * doubles, volts, frames[i * WB_SIMRIG_CHANNELS + c]) and, when loads is
 * not NULL, their noise-free values into loads (nframes x WB_SIMRIG_LOADS
 * doubles, enum wb_simrig_load). Never allocates; the frames belong to
 * the caller. Returns 0, or -EINVAL (s NULL, frames NULL with nframes >
 * 0: nothing generated).
 */
int wb_simrig_generate(wb_simrig *s, double *frames, double *loads, size_t nframes);

/* The true crank frequency now (the speed the next frame is made at), Hz;
 * 0 for NULL. */
double wb_simrig_crank_hz(const wb_simrig *s);

/*
 * The truth over the whole crank cycles generated since the last
 * wb_simrig_truth_reset() (or wb_simrig_new()): means over time from the
 * first rising trigger edge to the last. Returns 0 and fills *ret, or
 * -EINVAL (NULL), -ENODATA (no whole cycle yet; *ret untouched).
 */
int wb_simrig_truth(const wb_simrig *s, struct wb_simrig_truth *ret);

/* Starts the truth afresh: cycles count from the next rising edge. */
void wb_simrig_truth_reset(wb_simrig *s);

/*
 * The steady state of the rig cfg describes (checked as wb_simrig_new()
 * does) turning at a constant crank_hz (finite, above 0, at most 100 Hz):
 * the cycle means of the noise-free lift, power, current and the drive
 * that holds that speed (V_ss), from the same crank-angle table the rig
 * would use, so a rig held there averages to these (to the interpolation
 * between samples). Allocates nothing. Returns 0 and fills *ret
 * (crank_hz = crank_hz, cycles = 1), or a negative errno as
 * wb_simrig_new() (-EINVAL also for crank_hz), *ret untouched and
 * *ret_err (may be NULL) filled.
 */
int wb_simrig_steady_truth(const struct wb_simrig_config *cfg, double crank_hz,
                           struct wb_simrig_truth *ret, wb_error *ret_err);
