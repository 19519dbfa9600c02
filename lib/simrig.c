/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * The simulated rig: see simrig.h for the model, its equations and
 * constants. Here: the model's set-up (linkage, constants, the
 * crank-angle table), the per-sample loop, and the truth's bookkeeping.
 */
#include <errno.h>
#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "linkage.h"
#include "number.h"
#include "simrig.h"

#define DEG (180.0 / M_PI)
#define RAD (M_PI / 180.0)
#define TWO_PI (2.0 * M_PI)

/* ---- the model's constants (simrig.h, steps 1-5) -------------------- */

/* Mechanism: Table 4's crank, and the coupler of Table 4's design. */
#define CRANK_MM 3.48
#define REF_ROCKER_MM 10.0
#define REF_K 1.282
#define REF_SWING_DEG 45.0
/* Step for the central differences of the stroke angle, deg. */
#define DIFF_DEG 0.05

/* Wing (section 2.1.2): span 140 mm, root chord 88 mm, tip chord 58 mm.
 * For the chord c(r) = c0 + (c1 - c0) r / R: S = R (c0 + c1) / 2,
 * r2^2 = R^2 (c0/3 + (c1 - c0)/4) / ((c0 + c1)/2), and the centre of
 * pressure of a load c(r) r^2 at R (c0/4 + (c1 - c0)/5) / (c0/3 +
 * (c1 - c0)/4). */
#define WING_SPAN_M 0.140
#define WING_ROOT_M 0.088
#define WING_TIP_M 0.058
#define AIR_KG_M3 1.225
/* Fitted: the reference gives the golden run's 0.2599 N. */
#define CL_EFFECTIVE 10.769
/* K_R / K_L: the lobe reaches about -3 x the mean lift, the peak 7 x. */
#define REVERSAL_RATIO 0.5
/* K_D / K_L, fitted with the motor below: 0.390 W of aerodynamic power
 * at the reference, of its 0.590 W. */
#define DRAG_RATIO 0.1525
#define MASS_RADIUS_SPAN 0.35
#define TILT_DEG 3.0

/* Motor at the crank, for volts_per_hz_nominal = 0.2 V/Hz: Ke and R so
 * that the reference at 20 Hz takes 4.160 V (4 % above the nominal gain)
 * and 0.1419 A, with 0.080 W in the winding and 0.120 W of friction (half
 * Coulomb, half viscous); J for a lag of 0.100 s there. */
#define NOMINAL_REF 0.2
#define KE_V_S 0.028622
#define R_OHM 3.9704
#define FRICTION_NM 4.8e-4
#define VISCOUS_NM_S 3.8e-6
#define INERTIA_KG_M2 2.5954e-5

/* Sensor and stand. */
#define BIAS_RMS_V 0.1
#define DRIFT_PERIOD_S 600.0
#define MAINS_HZ 50.0
#define MOTOR_NOISE_V 2e-3
#define SHUNT_NOISE_V 0.5e-3
#define FLOOR_N_RTHZ 2e-5
#define VIBRATION_MAX_OF_RATE 0.4

/* The largest drive, V per V/Hz of the nominal gain: 12 V at 0.2 V/Hz. */
#define MAX_DRIVE_PER_NOMINAL 60.0

/* Trigger: 5 V pulse, 10 % of a turn. */
#define TRIGGER_V 5.0
#define PULSE_TURNS 0.1

/* Defaults of the zero fields. */
#define DEF_AMPLITUDE_DEG 45.0
#define DEF_K 1.282
#define DEF_WING_FACTOR 1.0
#define DEF_WING_MASS_G 1.55
#define DEF_LEVER_MM 6.0
#define DEF_SHUNT_OHM 0.1
#define DEF_SHUNT_GAIN 20.0
#define DEF_VOLTS_PER_HZ 0.2
#define DEF_GAUGE_NOISE_V 0.5e-3
#define DEF_HUM_V 0.3e-3
#define DEF_DRIFT_V_PER_S 2e-6
#define DEF_JITTER 0.002
#define DEF_VIBRATION_HZ 237.0
#define DEF_VIBRATION_Q 20.0

/* Crank angles tabulated (step 7). */
#define TAB_N 4096
/* The oscillators are renormalised every 2^16 frames. */
#define RENORM_MASK 0xffffu
/* Columns of the main table: six gauge volts, lift, ripple current; a
 * row is a cache line. */
#define TAB_W 8
#define COL_LIFT 6
#define COL_RIPPLE 7
/* Columns of the truth table (read only when loads are asked for): the
 * six loads on the sensor, the stroke angle. */
#define TRU_W 8
#define TRU_STROKE 6

/* The golden run's FT90017 working matrix (UserAxis rows). */
static const double default_cal[6][WB_SIMRIG_GAUGES] = {
	{ 0.00540, -0.22720, -1.14890, 19.00450, 0.51330, -18.81850 },
	{ 1.21120, -22.16270, -0.64000, 10.85920, -0.48880, 11.28880 },
	{ 10.84050, 0.22250, 10.91600, 0.32530, 11.13250, 0.06430 },
	{ 6.80088, -135.14012, 15.11076, 66.61858, -22.73872, 68.81022 },
	{ -21.58342, 1.07041, 18.16769, -115.76323, 8.98692, 114.86628 },
	{ 0.36930, -10.21070, 0.71590, -10.56400, 0.26990, -10.93720 },
};

/* ---- generator: xoshiro256** seeded by splitmix64, polar Gaussian ---- */

struct rng {
	uint64_t s[4];
	double spare;
	bool has_spare;
};

static uint64_t splitmix64(uint64_t *x)
{
	uint64_t z = (*x += 0x9e3779b97f4a7c15u);
	z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9u;
	z = (z ^ (z >> 27)) * 0x94d049bb133111ebu;
	return z ^ (z >> 31);
}

static void rng_seed(struct rng *r, uint64_t seed)
{
	for (int i = 0; i < 4; i++)
		r->s[i] = splitmix64(&seed);
	r->has_spare = false;
	r->spare = 0;
}

static inline uint64_t rotl(uint64_t x, int k)
{
	return (x << k) | (x >> (64 - k));
}

static inline uint64_t rng_next(struct rng *r)
{
	uint64_t *s = r->s;
	const uint64_t result = rotl(s[1] * 5, 7) * 9;
	const uint64_t t = s[1] << 17;

	s[2] ^= s[0];
	s[3] ^= s[1];
	s[1] ^= s[2];
	s[0] ^= s[3];
	s[2] ^= t;
	s[3] = rotl(s[3], 45);
	return result;
}

/* Uniform in [-1, 1). */
static inline double rng_signed(struct rng *r)
{
	return (double)(int64_t)rng_next(r) * 0x1p-63;
}

/* Uniform in [0, 1). */
static inline double rng_unit(struct rng *r)
{
	return (double)(rng_next(r) >> 11) * 0x1p-53;
}

/* Standard normal (Marsaglia's polar method: no trigonometry; the second
 * value of each pair is kept for the next call). */
static inline double rng_gauss(struct rng *r)
{
	double u, v, q;

	if (r->has_spare) {
		r->has_spare = false;
		return r->spare;
	}
	do {
		u = rng_signed(r);
		v = rng_signed(r);
		q = u * u + v * v;
	} while (q >= 1 || q == 0);
	q = sqrt(-2 * log(q) / q);
	r->spare = v * q;
	r->has_spare = true;
	return u * q;
}

/* ---- the model ------------------------------------------------------ */

/* What a configuration makes of the model: the values every sample and
 * the table need, derived once. Plain data: wb_simrig_steady_truth() makes
 * one on the stack. */
struct model {
	struct wb_simrig_config cfg; /* defaults filled in */
	struct wb_linkage linkage;
	double crank_trigger_deg; /* extended dead centre */
	double rocker_mid_deg;

	/* Step 2, SI (m, kg) except lever_mm. */
	double k_lift, k_rev, k_drag; /* N s^2/rad^2, times the wing factor */
	double r_cp_m, r_mass_m, mass_kg, lever_mm;
	double tilt_sin, tilt_cos;
	/* The sensor's axes in the stand's: rot[i][j], sensor i from stand j. */
	double rot[3][3];
	double cal_inv[WB_SIMRIG_GAUGES][6];

	/* Step 3, at the crank. */
	double ke, r_ohm, inertia, friction, viscous;
	double max_drive_v;
};

/* One crank angle's worth of the model, per Omega^2 (step 2). */
struct shape {
	double stroke_rad;
	double load[6];      /* stand frame: N, N mm */
	double crank_torque; /* N m */
};

/* Gauss-Jordan with partial pivoting of m (6 x 6, row by row); refuses a
 * matrix whose condition number (infinity norm) is above 1e10 or that
 * holds a non-finite value. */
static int invert6(const double *m, double ret[6][6])
{
	double a[6][12];
	double norm = 0, inv_norm = 0;

	for (int i = 0; i < 6; i++) {
		double row = 0;
		for (int j = 0; j < 6; j++) {
			const double x = m[6 * i + j];
			if (!isfinite(x))
				return -EINVAL;
			a[i][j] = x;
			a[i][6 + j] = i == j;
			row += fabs(x);
		}
		norm = fmax(norm, row);
	}
	if (!(norm > 0))
		return -EINVAL;
	for (int c = 0; c < 6; c++) {
		int p = c;
		for (int i = c + 1; i < 6; i++)
			if (fabs(a[i][c]) > fabs(a[p][c]))
				p = i;
		if (!(fabs(a[p][c]) > 1e-300))
			return -EINVAL;
		if (p != c)
			for (int j = 0; j < 12; j++) {
				double t = a[c][j];
				a[c][j] = a[p][j];
				a[p][j] = t;
			}
		const double piv = a[c][c];
		for (int j = 0; j < 12; j++)
			a[c][j] /= piv;
		for (int i = 0; i < 6; i++) {
			if (i == c || a[i][c] == 0)
				continue;
			const double f = a[i][c];
			for (int j = 0; j < 12; j++)
				a[i][j] -= f * a[c][j];
		}
	}
	for (int i = 0; i < 6; i++) {
		double row = 0;
		for (int j = 0; j < 6; j++)
			row += fabs(a[i][6 + j]);
		inv_norm = fmax(inv_norm, row);
	}
	if (!isfinite(inv_norm) || norm * inv_norm > 1e10)
		return -EINVAL;
	for (int i = 0; i < 6; i++)
		for (int j = 0; j < 6; j++)
			ret[i][j] = a[i][6 + j];
	return 0;
}

static bool all_zero(const double *x, size_t n)
{
	for (size_t i = 0; i < n; i++)
		if (x[i] != 0)
			return false;
	return true;
}

/* Below this k the design's coupler, which divides by sin^2(theta/2),
 * loses its digits: the centric crank-rocker stands for it (the two
 * differ by 1e-5 in mean lift). */
#define CENTRIC_BELOW_K (1 + 1e-4)

/* Step 1: the crank-rocker for this swing and k. */
static int design_linkage(struct model *m, wb_error *err)
{
	const struct wb_simrig_config *cfg = &m->cfg;
	const bool centric = cfg->k < CENTRIC_BELOW_K;
	struct wb_linkage ref, l;
	struct wb_linkage_kinematics kin;
	wb_error sub = { .message = "" };
	int r;

	r = wb_linkage_design(CRANK_MM, REF_ROCKER_MM, REF_K, REF_SWING_DEG, WB_LINKAGE_NEAR, &ref,
	                      &sub);
	if (r < 0)
		return wb_error_set(err, -r, NULL, 0, NULL, "the reference linkage: %s",
		                    sub.message);
	const double a = CRANK_MM, b = ref.coupler_mm;
	const double half = cfg->amplitude_deg * RAD / 2;
	const double th2 = centric ? 0 : wb_linkage_theta_deg(cfg->k) * RAD / 2;
	const double c = hypot(b * sin(th2), a * cos(th2)) / sin(half);

	if (!centric) {
		r = wb_linkage_design(a, c, cfg->k, cfg->amplitude_deg, WB_LINKAGE_NEAR, &l, &sub);
	} else {
		/* wb_linkage_design()'s d at theta = 0 (simrig.h, step 1). */
		const double d2 = a * a + b * b + c * c * cos(2 * half);
		l = (struct wb_linkage){ a, b, c, sqrt(fmax(d2, 0)) };
		r = 0;
	}
	if (r >= 0)
		r = wb_linkage_analyse(&l, &kin, &sub);
	if (r >= 0 && (fabs(kin.k - (centric ? 1 : cfg->k)) > 1e-6 ||
	               fabs(kin.swing_deg - cfg->amplitude_deg) > 1e-6 * cfg->amplitude_deg)) {
		snprintf(sub.message, sizeof(sub.message), "it swings %.9g deg with k %.9g",
		         kin.swing_deg, kin.k);
		r = -EDOM;
	}
	if (r < 0)
		return wb_error_set(err, EDOM, NULL, 0, "amplitude_deg",
		                    "no crank-rocker with crank %.9g mm, coupler %.9g mm, "
		                    "swing %.9g deg and k %.9g: %s",
		                    a, b, cfg->amplitude_deg, cfg->k, sub.message);
	m->linkage = l;
	m->crank_trigger_deg = kin.crank_extended_deg;
	m->rocker_mid_deg = (kin.rocker_extended_deg + kin.rocker_folded_deg) / 2;
	return 0;
}

/* The sensor's axes in the stand's: sensor = rot * stand, with the
 * vertical on lift_sign times axis lift_axis and a right-handed frame. */
static void sensor_rotation(unsigned axis, int sign, double rot[3][3])
{
	double col[3][3] = { { 0 } }; /* images of the stand's x, y, z */

	col[2][axis] = sign;
	col[0][(axis + 1) % 3] = 1;
	/* y = z x x */
	col[1][0] = col[2][1] * col[0][2] - col[2][2] * col[0][1];
	col[1][1] = col[2][2] * col[0][0] - col[2][0] * col[0][2];
	col[1][2] = col[2][0] * col[0][1] - col[2][1] * col[0][0];
	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++)
			rot[i][j] = col[j][i];
}

/* The double fields of the configuration: their defaults (0: none) and
 * ranges, in the order they are checked. */
static const struct field {
	size_t offset;
	double def, lo, hi;
	const char *name, *what;
} fields[] = {
#define F(name, def, lo, hi, what) \
	{ \
		offsetof(struct wb_simrig_config, name), def, lo, hi, #name, what \
	}
	F(rate_hz, 0, 200, 1e7, "a sample rate, Hz,"),
	F(amplitude_deg, DEF_AMPLITUDE_DEG, 20, 90, "a swing, deg,"),
	F(k, DEF_K, 1, 2, "a quick-return ratio"),
	F(wing_factor, DEF_WING_FACTOR, 0.01, 10, "a factor"),
	F(wing_mass_g, DEF_WING_MASS_G, 0.01, 100, "a mass, g,"),
	F(lever_mm, DEF_LEVER_MM, -1000, 1000, "a distance, mm,"),
	F(shunt_ohm, DEF_SHUNT_OHM, 1e-9, 1e3, "a resistance, ohm,"),
	F(shunt_gain, DEF_SHUNT_GAIN, 1e-9, 1e5, "a gain"),
	F(volts_per_hz_nominal, DEF_VOLTS_PER_HZ, 1e-9, 10, "a gain, V/Hz,"),
	F(gauge_noise_v, DEF_GAUGE_NOISE_V, 0, 10, "a level, V,"),
	F(hum_v, DEF_HUM_V, 0, 10, "a level, V,"),
	F(bias_drift_v_per_s, DEF_DRIFT_V_PER_S, 0, 1, "a slope, V/s,"),
	F(speed_jitter, DEF_JITTER, 0, 0.05, "a fraction"),
	F(vibration_hz, DEF_VIBRATION_HZ, 1, 1e5, "a frequency, Hz,"),
	F(vibration_q, DEF_VIBRATION_Q, 0.5, 1000, "a quality factor"),
#undef F
};

static int model_init(struct model *m, const struct wb_simrig_config *in, wb_error *err)
{
	struct wb_simrig_config *cfg;
	int r;

	if (!in)
		return wb_error_set(err, EINVAL, NULL, 0, NULL, "no configuration");
	memset(m, 0, sizeof(*m));
	cfg = &m->cfg;
	*cfg = *in;
	for (size_t i = 0; i < sizeof(fields) / sizeof(fields[0]); i++) {
		const struct field *f = &fields[i];
		double *x = (double *)((char *)cfg + f->offset);
		if (*x == 0)
			*x = f->def;
		if (!(isfinite(*x) && *x >= f->lo && *x <= f->hi))
			return wb_error_set(err, EINVAL, NULL, 0, f->name,
			                    "expected %s %.9g..%.9g, got %.9g", f->what, f->lo,
			                    f->hi, *x);
	}
	if (cfg->lift_sign == 0) {
		cfg->lift_axis = 2;
		cfg->lift_sign = 1;
	}
	if (all_zero(&cfg->cal[0][0], 36))
		memcpy(cfg->cal, default_cal, sizeof(cfg->cal));
	if (cfg->lift_axis > 2)
		return wb_error_set(err, EINVAL, NULL, 0, "lift_axis",
		                    "expected 0 (Fx), 1 (Fy) or 2 (Fz), got %u", cfg->lift_axis);
	if (cfg->lift_sign != 1 && cfg->lift_sign != -1)
		return wb_error_set(err, EINVAL, NULL, 0, "lift_sign",
		                    "expected 1, -1 or 0 (the default), got %d", cfg->lift_sign);
	if (cfg->disable & ~(unsigned)WB_SIMRIG_IDEAL)
		return wb_error_set(err, EINVAL, NULL, 0, "disable", "unknown bits 0x%x",
		                    cfg->disable & ~(unsigned)WB_SIMRIG_IDEAL);
	if (invert6(&cfg->cal[0][0], m->cal_inv) < 0)
		return wb_error_set(err, EINVAL, NULL, 0, "cal",
		                    "singular or not finite: the gauges cannot be solved for");
	if ((r = design_linkage(m, err)) < 0)
		return r;

	const double span = WING_SPAN_M, c0 = WING_ROOT_M, c1 = WING_TIP_M;
	const double area = span * (c0 + c1) / 2;
	const double m2 = c0 / 3 + (c1 - c0) / 4, m3 = c0 / 4 + (c1 - c0) / 5;
	const double r2sq = span * span * m2 / ((c0 + c1) / 2);
	m->k_lift = AIR_KG_M3 * area * r2sq * CL_EFFECTIVE / 2 * cfg->wing_factor;
	m->k_rev = REVERSAL_RATIO * m->k_lift;
	m->k_drag = DRAG_RATIO * m->k_lift;
	m->r_cp_m = span * m3 / m2;
	m->r_mass_m = MASS_RADIUS_SPAN * span;
	m->mass_kg = cfg->wing_mass_g * 1e-3;
	m->lever_mm = cfg->lever_mm;
	m->tilt_sin = sin(TILT_DEG * RAD);
	m->tilt_cos = cos(TILT_DEG * RAD);
	sensor_rotation(cfg->lift_axis, cfg->lift_sign, m->rot);

	const double wind = cfg->volts_per_hz_nominal / NOMINAL_REF;
	m->ke = KE_V_S * wind;
	m->r_ohm = R_OHM * wind * wind;
	m->inertia = INERTIA_KG_M2;
	m->friction = FRICTION_NM;
	m->viscous = VISCOUS_NM_S;
	m->max_drive_v = MAX_DRIVE_PER_NOMINAL * cfg->volts_per_hz_nominal;
	return 0;
}

static double stroke_at(const struct model *m, double crank_deg)
{
	struct wb_linkage_pose p;

	/* A checked crank-rocker has a pose at every angle. */
	if (wb_linkage_pose(&m->linkage, crank_deg, &p, NULL) < 0)
		return (double)NAN;
	return (p.rocker_deg - m->rocker_mid_deg) * RAD;
}

static void cross(const double a[3], const double b[3], double ret[3])
{
	ret[0] = a[1] * b[2] - a[2] * b[1];
	ret[1] = a[2] * b[0] - a[0] * b[2];
	ret[2] = a[0] * b[1] - a[1] * b[0];
}

/* Step 2 at crank angle crank_deg (from the frame line), per Omega^2. */
static void shape_at(const struct model *m, double crank_deg, struct shape *ret)
{
	const double h = DIFF_DEG * RAD;
	const double phi = stroke_at(m, crank_deg);
	const double lo = stroke_at(m, crank_deg - DIFF_DEG);
	const double hi = stroke_at(m, crank_deg + DIFF_DEG);
	/* Per Omega and per Omega^2: phi_dot = phi' Omega, phi_ddot =
	 * phi'' Omega^2 (Omega_dot left out, simrig.h step 2). */
	const double d1 = (hi - lo) / (2 * h), d2 = (hi - 2 * phi + lo) / (h * h);
	const double sp = sin(phi), cp = cos(phi), sb = m->tilt_sin, cb = m->tilt_cos;
	const double e_r[3] = { sp, cp * cb, cp * sb };
	const double e_t[3] = { cp, -sp * cb, -sp * sb };
	const double n[3] = { 0, -sb, cb };
	const double lift = m->k_lift * d1 * d1 + m->k_rev * phi * d2;
	const double drag = m->k_drag * d1 * fabs(d1);
	const double mr = m->mass_kg * m->r_mass_m;
	double f_aero[3], f_in[3], p_cp[3], p_m[3], t_aero[3], t_in[3];

	for (int i = 0; i < 3; i++) {
		f_aero[i] = lift * n[i] - drag * e_t[i];
		f_in[i] = -mr * (d2 * e_t[i] - d1 * d1 * e_r[i]);
		p_cp[i] = 1e3 * m->r_cp_m * e_r[i];
		p_m[i] = 1e3 * m->r_mass_m * e_r[i];
	}
	p_cp[2] += m->lever_mm;
	p_m[2] += m->lever_mm;
	cross(p_cp, f_aero, t_aero);
	cross(p_m, f_in, t_in);
	ret->stroke_rad = phi;
	for (int i = 0; i < 3; i++) {
		ret->load[i] = f_aero[i] + f_in[i];
		ret->load[3 + i] = t_aero[i] + t_in[i];
	}
	ret->crank_torque = d1 * (drag * m->r_cp_m + mr * m->r_mass_m * d2);
}

/* The crank angle of table row j: from the trigger's, uniformly. */
static double row_crank_deg(const struct model *m, size_t j)
{
	return m->crank_trigger_deg + 360.0 * (double)j / TAB_N;
}

/* The cycle means of lift and crank torque per Omega^2, over the table's
 * rows in their order (wb_simrig_new() sums the same values the same
 * way, so the two agree to the last bit). */
static void shape_means(const struct model *m, double *ret_lift, double *ret_torque)
{
	double lift = 0, torque = 0;
	struct shape sh;

	for (size_t j = 0; j < TAB_N; j++) {
		shape_at(m, row_crank_deg(m, j), &sh);
		lift += sh.load[2];
		torque += sh.crank_torque;
	}
	*ret_lift = lift / TAB_N;
	*ret_torque = torque / TAB_N;
}

/* Step 3's steady state at crank speed omega: current and drive. */
static void steady_motor(const struct model *m, double cbar, double omega, double *ret_i,
                         double *ret_v)
{
	const double i = (m->friction + m->viscous * omega + cbar * omega * omega) / m->ke;
	*ret_i = i;
	*ret_v = m->ke * omega + m->r_ohm * i;
}

/* ---- the object ------------------------------------------------------ */

/* Running integrals of the noise-free values over time (step 6). */
struct sums {
	double lift, power, drive, current, time;
};

/* Second-order section, transposed direct form II. */
struct biquad {
	double b0, b1, b2, a1, a2;
};

struct wb_simrig {
	struct model m;
	double dt, rate_hz;
	double *tab;   /* (TAB_N + 1) x TAB_W, the last row = the first */
	double *truth; /* (TAB_N + 1) x TRU_W */
	double cbar;   /* mean crank torque per Omega^2, N m s^2 */
	double shunt_v_per_a;
	bool noise, hum, vibration, drift, jitter;

	/* Gauges: bias, drift and hum as sums of a shared oscillator's two
	 * phases; the floor's force in gauge volts. */
	double bias0[WB_SIMRIG_GAUGES];
	double drift_c[WB_SIMRIG_GAUGES], drift_s[WB_SIMRIG_GAUGES];
	double hum_c[WB_SIMRIG_GAUGES], hum_s[WB_SIMRIG_GAUGES];
	double floor_v[WB_SIMRIG_GAUGES];
	double floor_sigma_n;
	double osc_drift[2], rot_drift[2]; /* cos, sin; the step's cos, sin */
	double osc_hum[2], rot_hum[2];
	struct biquad vib;
	double vib_z1[WB_SIMRIG_GAUGES], vib_z2[WB_SIMRIG_GAUGES];

	/* Motor and crank. */
	double drive_v;
	double omega;   /* slow crank speed, rad/s */
	double jit;     /* this revolution's speed factor */
	double turn;    /* crank angle from the trigger's, turns, [0, 1) */
	double crossed; /* where in the last step the crank passed the trigger
	                   (0..1), or -1 */
	struct rng rng;
	uint64_t frame; /* frames made */

	/* Truth. */
	bool have_prev, have_edge;
	struct sums prev; /* the last sample's values (time unused) */
	struct sums open, closed;
	size_t cycles;
};

void wb_simrig_default_cal(double ret_cal[6][WB_SIMRIG_GAUGES])
{
	if (ret_cal)
		memcpy(ret_cal, default_cal, sizeof(default_cal));
}

char *wb_simrig_cal_text(void)
{
	static const char *const axes[6] = { "Fx", "Fy", "Fz", "Tx", "Ty", "Tz" };
	/* The Nano17 SI-25-0.25's rated loads, N and N mm. */
	static const double rated[6] = { 25, 25, 35, 250, 250, 250 };
	char *text = NULL;
	size_t len = 0;
	FILE *f = open_memstream(&text, &len);

	if (!f)
		return NULL;
	fputs("<?xml version=\"1.0\" encoding=\"utf-8\"?>\n"
	      "<!-- The simulated rig's sensor: wingbench's built-in matrix. -->\n"
	      "<FTSensor Serial=\"SIM-FT90017\" BodyStyle=\"Nano17\" Family=\"DAQ\" "
	      "NumGages=\"6\" CalFileVersion=\"1.0\">\n"
	      "  <Calibration PartNumber=\"SI-25-0.25\" CalDate=\"1/1/2026\" ForceUnits=\"N\" "
	      "TorqueUnits=\"N-mm\" DistUnits=\"mm\">\n",
	      f);
	for (int a = 0; a < 6; a++) {
		fprintf(f, "    <Axis Name=\"%s\" values=\"", axes[a]);
		for (int g = 0; g < WB_SIMRIG_GAUGES; g++) {
			char num[WB_NUMBER_MAX];
			wb_number_format(default_cal[a][g], num, sizeof(num));
			fprintf(f, "%s%s", g ? " " : "", num);
		}
		fprintf(f, "\" max=\"%g\" scale=\"1\"/>\n", rated[a]);
	}
	fputs("    <BasicTransform Dx=\"0\" Dy=\"0\" Dz=\"0\" Rx=\"0\" Ry=\"0\" Rz=\"0\"/>\n"
	      "  </Calibration>\n"
	      "</FTSensor>\n",
	      f);
	if (fclose(f) != 0 || !text) {
		free(text);
		errno = ENOMEM;
		return NULL;
	}
	return text;
}

/* Fills s->tab and s->truth, s->cbar. */
static void fill_tables(wb_simrig *s)
{
	const struct model *m = &s->m;
	struct shape sh;
	double torque[TAB_N];
	double cbar = 0;

	for (size_t j = 0; j < TAB_N; j++) {
		double *row = s->tab + j * TAB_W, *tru = s->truth + j * TRU_W;
		double sensor[6];

		shape_at(m, row_crank_deg(m, j), &sh);
		cbar += sh.crank_torque;
		torque[j] = sh.crank_torque;
		for (int i = 0; i < 3; i++) {
			sensor[i] = 0;
			sensor[3 + i] = 0;
			for (int k = 0; k < 3; k++) {
				sensor[i] += m->rot[i][k] * sh.load[k];
				sensor[3 + i] += m->rot[i][k] * sh.load[3 + k];
			}
		}
		for (int g = 0; g < WB_SIMRIG_GAUGES; g++) {
			double v = 0;
			for (int k = 0; k < 6; k++)
				v += m->cal_inv[g][k] * sensor[k];
			row[g] = v;
		}
		row[COL_LIFT] = sh.load[2];
		for (int k = 0; k < 6; k++)
			tru[k] = sensor[k];
		tru[TRU_STROKE] = sh.stroke_rad * DEG;
		tru[TRU_W - 1] = 0;
	}
	s->cbar = cbar / TAB_N;

	/* The ripple (step 3): Q = integral of (torque - cbar) dtheta, less
	 * its mean, by trapezoids; I_ripple = Ke Omega Q / (J R). */
	const double h = TWO_PI / TAB_N;
	double q = 0, qmean = 0;
	s->tab[COL_RIPPLE] = 0;
	for (size_t j = 1; j < TAB_N; j++) {
		q += h * ((torque[j - 1] + torque[j]) / 2 - s->cbar);
		s->tab[j * TAB_W + COL_RIPPLE] = q;
	}
	for (size_t j = 0; j < TAB_N; j++)
		qmean += s->tab[j * TAB_W + COL_RIPPLE];
	qmean /= TAB_N;
	const double scale = m->ke / (m->inertia * m->r_ohm);
	for (size_t j = 0; j < TAB_N; j++)
		s->tab[j * TAB_W + COL_RIPPLE] = scale * (s->tab[j * TAB_W + COL_RIPPLE] - qmean);

	memcpy(s->tab + TAB_N * TAB_W, s->tab, TAB_W * sizeof(double));
	memcpy(s->truth + TAB_N * TRU_W, s->truth, TRU_W * sizeof(double));
}

/* The stand's resonance by the bilinear transform, prewarped at wn. */
static struct biquad resonance(double f_hz, double q, double rate_hz)
{
	const double wn = TWO_PI * f_hz, k = wn / tan(wn / (2 * rate_hz));
	const double a0 = k * k + k * wn / q + wn * wn;
	struct biquad b;

	b.b0 = wn * wn / a0;
	b.b1 = 2 * b.b0;
	b.b2 = b.b0;
	b.a1 = 2 * (wn * wn - k * k) / a0;
	b.a2 = (k * k - k * wn / q + wn * wn) / a0;
	return b;
}

static void rotation_step(double cycles_per_sample, double ret[2])
{
	ret[0] = cos(TWO_PI * cycles_per_sample);
	ret[1] = sin(TWO_PI * cycles_per_sample);
}

static void renormalise(wb_simrig *s)
{
	double g = 1 / hypot(s->osc_drift[0], s->osc_drift[1]);
	s->osc_drift[0] *= g;
	s->osc_drift[1] *= g;
	g = 1 / hypot(s->osc_hum[0], s->osc_hum[1]);
	s->osc_hum[0] *= g;
	s->osc_hum[1] *= g;
}

static double new_jitter(wb_simrig *s)
{
	if (!s->jitter)
		return 1;
	/* Clipped at 5 sigma, so no turn can run backwards. */
	double j = rng_gauss(&s->rng);
	j = fmax(-5, fmin(5, j));
	return 1 + s->m.cfg.speed_jitter * j;
}

wb_simrig *wb_simrig_new(const struct wb_simrig_config *cfg, wb_error *ret_err)
{
	wb_simrig *s;
	int r;

	s = calloc(1, sizeof(*s));
	if (!s) {
		wb_error_errno(ret_err, ENOMEM, NULL);
		return NULL;
	}
	if ((r = model_init(&s->m, cfg, ret_err)) < 0)
		goto fail;
	/* Rows of 64 bytes on cache lines: a sample reads two. */
	s->tab = aligned_alloc(64, (TAB_N + 1) * TAB_W * sizeof(double));
	s->truth = aligned_alloc(64, (TAB_N + 1) * TRU_W * sizeof(double));
	if (!s->tab || !s->truth) {
		r = wb_error_errno(ret_err, ENOMEM, NULL);
		goto fail;
	}

	const struct wb_simrig_config *c = &s->m.cfg;
	s->rate_hz = c->rate_hz;
	s->dt = 1 / c->rate_hz;
	s->shunt_v_per_a = c->shunt_ohm * c->shunt_gain;
	s->noise = !(c->disable & WB_SIMRIG_NO_NOISE);
	s->hum = !(c->disable & WB_SIMRIG_NO_HUM);
	s->vibration = !(c->disable & WB_SIMRIG_NO_VIBRATION) &&
	               c->vibration_hz <= VIBRATION_MAX_OF_RATE * c->rate_hz;
	s->drift = !(c->disable & WB_SIMRIG_NO_DRIFT);
	s->jitter = !(c->disable & WB_SIMRIG_NO_JITTER);
	fill_tables(s);

	/* The random draws, in a fixed order: the seed alone decides them. */
	rng_seed(&s->rng, c->seed);
	for (int g = 0; g < WB_SIMRIG_GAUGES; g++) {
		s->bias0[g] = BIAS_RMS_V * rng_gauss(&s->rng);
		const double amp = c->bias_drift_v_per_s * DRIFT_PERIOD_S / TWO_PI *
		                   (0.5 + 0.5 * rng_unit(&s->rng));
		const double ph = TWO_PI * rng_unit(&s->rng);
		const double hph = TWO_PI * rng_unit(&s->rng);
		/* a sin(wt + p) = a cos p sin wt + a sin p cos wt */
		s->drift_s[g] = s->drift ? amp * cos(ph) : 0;
		s->drift_c[g] = s->drift ? amp * sin(ph) : 0;
		s->hum_s[g] = s->hum ? c->hum_v * cos(hph) : 0;
		s->hum_c[g] = s->hum ? c->hum_v * sin(hph) : 0;
		/* Drift measured from the start: the bias at time 0 is bias0. */
		s->bias0[g] -= s->drift_c[g];
		double v = 0;
		for (int k = 0; k < 3; k++)
			v += s->m.cal_inv[g][k] * s->m.rot[k][2];
		s->floor_v[g] = v;
	}
	s->floor_sigma_n = s->vibration ? FLOOR_N_RTHZ * sqrt(c->rate_hz / 2) : 0;
	s->osc_drift[0] = 1;
	s->osc_hum[0] = 1;
	rotation_step(1 / (DRIFT_PERIOD_S * c->rate_hz), s->rot_drift);
	rotation_step(MAINS_HZ / c->rate_hz, s->rot_hum);
	if (s->vibration)
		s->vib = resonance(c->vibration_hz, c->vibration_q, c->rate_hz);

	/* At rest half a turn from the trigger's angle: the trigger low. */
	s->turn = 0.5;
	s->jit = new_jitter(s);
	s->crossed = -1;
	return s;

fail:
	wb_simrig_free(s);
	errno = -r;
	return NULL;
}

wb_simrig *wb_simrig_free(wb_simrig *s)
{
	if (s) {
		free(s->tab);
		free(s->truth);
		free(s);
	}
	return NULL;
}

int wb_simrig_set_drive(wb_simrig *s, double volts)
{
	if (!s || !isfinite(volts) || volts < 0 || volts > s->m.max_drive_v)
		return -EINVAL;
	s->drive_v = volts;
	return 0;
}

double wb_simrig_crank_hz(const wb_simrig *s)
{
	return s ? s->omega * s->jit / TWO_PI : 0;
}

static void sums_add(struct sums *a, const struct sums *x0, const struct sums *x1, double dt)
{
	a->lift += (x0->lift + x1->lift) / 2 * dt;
	a->power += (x0->power + x1->power) / 2 * dt;
	a->drive += (x0->drive + x1->drive) / 2 * dt;
	a->current += (x0->current + x1->current) / 2 * dt;
	a->time += dt;
}

/* Step 6 for one sample x, the crank having passed the trigger at
 * s->crossed of the step that led to it. */
static void truth_step(wb_simrig *s, const struct sums *x)
{
	if (s->have_prev) {
		const double a = s->crossed;
		if (a >= 0) {
			const struct sums *p = &s->prev;
			const struct sums c = {
				p->lift + a * (x->lift - p->lift),
				p->power + a * (x->power - p->power),
				p->drive + a * (x->drive - p->drive),
				p->current + a * (x->current - p->current),
				0,
			};
			sums_add(&s->open, p, &c, a * s->dt);
			if (s->have_edge) {
				s->closed.lift += s->open.lift;
				s->closed.power += s->open.power;
				s->closed.drive += s->open.drive;
				s->closed.current += s->open.current;
				s->closed.time += s->open.time;
				s->cycles++;
			}
			s->have_edge = true;
			s->open = (struct sums){ 0 };
			sums_add(&s->open, &c, x, (1 - a) * s->dt);
		} else {
			sums_add(&s->open, &s->prev, x, s->dt);
		}
	}
	s->prev = *x;
	s->have_prev = true;
}

/* The trigger's volts at crank position turn (step 4), the crank turning
 * at f_hz. */
static double trigger_v(double turn, double f_hz, double rate_hz)
{
	if (!(f_hz * 1e9 > rate_hz))
		return turn < PULSE_TURNS ? TRIGGER_V : 0;
	/* Turns to the nearer edge, positive inside the pulse. */
	const double d = turn < (1 + PULSE_TURNS) / 2 ? fmin(turn, PULSE_TURNS - turn) : turn - 1;
	const double x = 0.5 + 0.5 * d * rate_hz / f_hz;
	return TRIGGER_V * fmax(0, fmin(1, x));
}

/* Step 3's slow speed over one sample, semi-implicitly: the derivative
 * linearised at the present speed, stable at any step. */
static void motor_step(wb_simrig *s)
{
	const struct model *m = &s->m;
	const double w = s->omega, v = s->drive_v, ke = m->ke, r = m->r_ohm;
	const double drive_nm = ke * (v - ke * w) / r;

	if (w <= 0 && drive_nm <= m->friction) {
		s->omega = 0; /* static friction holds it */
		return;
	}
	const double f = (drive_nm - m->friction - (m->viscous + s->cbar * w) * w) / m->inertia;
	const double fp = -(ke * ke / r + m->viscous + 2 * s->cbar * w) / m->inertia;
	const double next = w + s->dt * f / (1 - s->dt * fp);
	s->omega = next > 0 ? next : 0;
}

int wb_simrig_generate(wb_simrig *s, double *frames, double *loads, size_t nframes)
{
	if (!s || (!frames && nframes > 0))
		return -EINVAL;

	const struct model *m = &s->m;
	const double noise_v = s->noise ? m->cfg.gauge_noise_v : 0;
	const double motor_noise = s->noise ? MOTOR_NOISE_V : 0;
	const double shunt_noise = s->noise ? SHUNT_NOISE_V : 0;
	const struct biquad bq = s->vib;

	for (size_t i = 0; i < nframes; i++) {
		double *fr = frames + i * WB_SIMRIG_CHANNELS;
		const double omega = s->omega * s->jit, f_hz = omega / TWO_PI;
		const double pos = s->turn * TAB_N;
		size_t j = (size_t)pos;
		if (j >= TAB_N)
			j = TAB_N - 1;
		const double u = pos - (double)j, w2 = omega * omega;
		const double *r0 = s->tab + j * TAB_W, *r1 = r0 + TAB_W;
		const double c0 = w2 * (1 - u), c1 = w2 * u;
		const double v = s->drive_v;
		const double current = (v - m->ke * omega) / m->r_ohm +
		                       omega * ((1 - u) * r0[COL_RIPPLE] + u * r1[COL_RIPPLE]);
		const double dc = s->osc_drift[0], ds = s->osc_drift[1];
		const double hc = s->osc_hum[0], hs = s->osc_hum[1];
		const double floor_n = s->vibration ? s->floor_sigma_n * rng_gauss(&s->rng) : 0;

		for (int g = 0; g < WB_SIMRIG_GAUGES; g++) {
			double x = c0 * r0[g] + c1 * r1[g];
			if (s->vibration) {
				const double in = x + floor_n * s->floor_v[g];
				x = bq.b0 * in + s->vib_z1[g];
				s->vib_z1[g] = bq.b1 * in - bq.a1 * x + s->vib_z2[g];
				s->vib_z2[g] = bq.b2 * in - bq.a2 * x;
			}
			x += s->bias0[g] + s->drift_c[g] * dc + s->drift_s[g] * ds +
			     s->hum_c[g] * hc + s->hum_s[g] * hs;
			if (noise_v > 0)
				x += noise_v * rng_gauss(&s->rng);
			fr[g] = x;
		}
		fr[WB_SIMRIG_V_MOTOR] = v;
		if (motor_noise > 0)
			fr[WB_SIMRIG_V_MOTOR] += motor_noise * rng_gauss(&s->rng);
		fr[WB_SIMRIG_V_SHUNT] = current * s->shunt_v_per_a +
		                        (shunt_noise > 0 ? shunt_noise * rng_gauss(&s->rng) : 0);
		fr[WB_SIMRIG_TRIGGER] = trigger_v(s->turn, f_hz, s->rate_hz);

		const struct sums x = {
			c0 * r0[COL_LIFT] + c1 * r1[COL_LIFT], v * current, v, current, 0,
		};
		truth_step(s, &x);
		if (loads) {
			double *ld = loads + i * WB_SIMRIG_LOADS;
			const double *t0 = s->truth + j * TRU_W, *t1 = t0 + TRU_W;
			for (int k = 0; k < 6; k++)
				ld[k] = c0 * t0[k] + c1 * t1[k];
			ld[WB_SIMRIG_LIFT_N] = x.lift;
			ld[WB_SIMRIG_POWER_W] = x.power;
			ld[WB_SIMRIG_STROKE_DEG] = (1 - u) * t0[TRU_STROKE] + u * t1[TRU_STROKE];
			ld[WB_SIMRIG_CRANK_DEG] = 360 * s->turn;
		}

		/* On to the next sample. */
		const double next = s->turn + f_hz * s->dt;
		if (next >= 1) {
			s->crossed = (1 - s->turn) / (next - s->turn);
			s->turn = next - 1;
			if (s->turn >= 1) /* rounding: never a whole turn a sample */
				s->turn = 0;
			s->jit = new_jitter(s);
		} else {
			s->crossed = -1;
			s->turn = next;
		}
		motor_step(s);
		const double d0 = dc * s->rot_drift[0] - ds * s->rot_drift[1];
		const double d1 = ds * s->rot_drift[0] + dc * s->rot_drift[1];
		const double h0 = hc * s->rot_hum[0] - hs * s->rot_hum[1];
		const double h1 = hs * s->rot_hum[0] + hc * s->rot_hum[1];
		s->osc_drift[0] = d0;
		s->osc_drift[1] = d1;
		s->osc_hum[0] = h0;
		s->osc_hum[1] = h1;
		/* Rounding would change the oscillators' amplitude slowly; set it
		 * back at fixed frames, so the output does not depend on how the
		 * frames were asked for. */
		if ((++s->frame & RENORM_MASK) == 0)
			renormalise(s);
	}

	return 0;
}

int wb_simrig_truth(const wb_simrig *s, struct wb_simrig_truth *ret)
{
	if (!s || !ret)
		return -EINVAL;
	if (s->cycles == 0 || !(s->closed.time > 0))
		return -ENODATA;
	const double t = s->closed.time;
	*ret = (struct wb_simrig_truth){
		.mean_lift_n = s->closed.lift / t,
		.mean_power_w = s->closed.power / t,
		.mean_drive_v = s->closed.drive / t,
		.mean_current_a = s->closed.current / t,
		.crank_hz = (double)s->cycles / t,
		.cycles = s->cycles,
	};
	return 0;
}

void wb_simrig_truth_reset(wb_simrig *s)
{
	if (!s)
		return;
	s->closed = (struct sums){ 0 };
	s->open = (struct sums){ 0 };
	s->cycles = 0;
	s->have_edge = false;
}

int wb_simrig_steady_truth(const struct wb_simrig_config *cfg, double crank_hz,
                           struct wb_simrig_truth *ret, wb_error *ret_err)
{
	struct model m;
	double lift, cbar, current, drive;
	int r;

	if ((r = model_init(&m, cfg, ret_err)) < 0)
		return r;
	if (!isfinite(crank_hz) || !(crank_hz > 0) || crank_hz > 100)
		return wb_error_set(ret_err, EINVAL, NULL, 0, "crank_hz",
		                    "expected a frequency above 0 and at most 100 Hz, got %.9g",
		                    crank_hz);
	if (!ret)
		return wb_error_set(ret_err, EINVAL, NULL, 0, NULL, "nowhere to put the result");
	const double omega = TWO_PI * crank_hz;
	shape_means(&m, &lift, &cbar);
	steady_motor(&m, cbar, omega, &current, &drive);
	*ret = (struct wb_simrig_truth){
		.mean_lift_n = lift * omega * omega,
		.mean_power_w = drive * current,
		.mean_drive_v = drive,
		.mean_current_a = current,
		.crank_hz = crank_hz,
		.cycles = 1,
	};
	return 0;
}
