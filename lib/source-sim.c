/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * The simulated source: lib/simrig.h behind lib/source.h (see
 * lib/source-sim.h for what it takes from the rig and the run).
 */
#include "source-sim.h"

#include <errno.h>
#include <math.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "pipeline.h"
#include "rig.h"
#include "simrig.h"
#include "source-private.h"
#include "source.h"
#include "store.h"

#define DEG (M_PI / 180)

/* The reference wing's veins, mm, and its layout's angles. */
#define REF_INNER_MM 0.5
#define REF_OUTER_MM 0.8
#define REF_ALPHA_DEG 82
#define REF_BETA_DEG 35
/* What the wing gives without bracing, and what the veins add at full
 * bracing and the reference stiffness. */
#define WING_BASE 0.7
#define WING_VEINS 0.3
#define VEIN_MAX_MM 10.0

struct sim {
	wb_source pub;
	const wb_rig *rig;
	/* The run's configuration; seed is the run's. */
	struct wb_simrig_config cfg;
	wb_simrig *simrig;
	/* simrig was made by prepare and no start has used it yet. */
	bool fresh;
	/* Starts since the prepare: the next repetition's seed is
	 * cfg.seed + starts. */
	uint64_t starts;
	/* Between start and stop; atomic so that a read that comes after
	 * the stop says so rather than race it. */
	atomic_bool started;
	/* The drive: set_drive's (main loop) and the one the simrig has
	 * (reader), as the bits of a double. */
	_Atomic uint64_t drive_bits;
	double drive_applied_v;
	double drive_max_v;
	struct wb_source_pace pace;
	/* The truth: from which frame; the reset still to be done at it;
	 * whether one was done since the start. */
	uint64_t truth_from;
	bool truth_pending;
	bool truth_armed;
};

static const struct wb_source_ops sim_ops;

static uint64_t bits_of(double x)
{
	uint64_t b;
	memcpy(&b, &x, sizeof(b));
	return b;
}

static double double_of(uint64_t b)
{
	double x;
	memcpy(&x, &b, sizeof(x));
	return x;
}

int wb_source_sim_wing_factor(const char *layout, double inner_mm, double outer_mm,
                              double *ret_factor)
{
	const double ref_q = pow(REF_INNER_MM, 4) + pow(REF_OUTER_MM, 4);
	const double ref_s = (sin(REF_ALPHA_DEG * DEG) + sin(REF_BETA_DEG * DEG)) / 2;
	unsigned alpha, beta;

	if (!layout) {
		*ret_factor = 1;
		return 0;
	}
	if (wb_store_layout_parse(layout, &alpha, &beta) < 0)
		return -EINVAL;
	if (!(inner_mm > 0 && inner_mm <= VEIN_MAX_MM && outer_mm > 0 && outer_mm <= VEIN_MAX_MM))
		return -EINVAL;
	const double s = (sin(alpha * DEG) + sin(beta * DEG)) / 2;
	const double q = (pow(inner_mm, 4) + pow(outer_mm, 4)) / ref_q;
	*ret_factor = (WING_BASE + WING_VEINS * s * pow(q, 0.25)) /
	              (WING_BASE + WING_VEINS * ref_s);
	/* The reference exactly, not to the last bit of pow(). */
	if (alpha == REF_ALPHA_DEG && beta == REF_BETA_DEG && inner_mm == REF_INNER_MM &&
	    outer_mm == REF_OUTER_MM)
		*ret_factor = 1;
	return 0;
}

/* A seed from the clock, never 0 (0 asks for one). */
static uint64_t clock_seed(void)
{
	struct timespec ts;
	uint64_t z;

	clock_gettime(CLOCK_REALTIME, &ts);
	z = (uint64_t)ts.tv_sec * 1000000000u + (uint64_t)ts.tv_nsec;
	z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9u;
	z = (z ^ (z >> 27)) * 0x94d049bb133111ebu;
	z ^= z >> 31;
	return z ? z : 1;
}

/* The rig file's key for a field of the simrig's configuration that the
 * rig sets, or NULL. */
static const char *rig_key_of(const char *field)
{
	static const char *const map[][2] = {
		{ "rate_hz", "daq.rate_hz" },
		{ "shunt_ohm", "power.shunt_ohm" },
		{ "shunt_gain", "power.shunt_gain" },
		{ "volts_per_hz_nominal", "motor.volts_per_hz" },
		{ "cal", "sensor.calibration" },
		{ "lift_axis", "sensor.lift_axis" },
		{ "lift_sign", "sensor.lift_sign" },
	};
	for (size_t i = 0; i < sizeof(map) / sizeof(map[0]); i++)
		if (strcmp(field, map[i][0]) == 0)
			return map[i][1];
	return NULL;
}

/* A simrig for cfg; a refusal of what the rig set is put at the rig
 * file's key. */
static wb_simrig *make_simrig(const wb_rig *rig, const struct wb_simrig_config *cfg,
                              wb_error *ret_err)
{
	wb_error e = { 0 };
	wb_simrig *s = wb_simrig_new(cfg, &e);
	const char *key;

	if (s)
		return s;
	int code = e.code ? e.code : errno;
	key = rig_key_of(e.field);
	if (key) {
		long line = wb_rig_key_line(rig, key);
		wb_error_set(ret_err, code, rig->path, line > 0 ? (size_t)line : 0, key,
		             "the simulated rig: %s", e.message);
	} else if (ret_err) {
		*ret_err = e;
	}
	errno = code;
	return NULL;
}

/* The working matrix the analysis uses: the pipeline's own reading of the
 * rig's calibration file (its tool transform on top), so that the
 * analysis of these frames reads the loads back. */
static int rig_calibration(const wb_rig *rig, double ret_cal[6][6], wb_error *ret_err)
{
	wb_error e = { 0 };
	wb_pipeline *p;

	if (!rig->sensor.calibration_path) {
		wb_simrig_default_cal(ret_cal);
		return 0;
	}
	/* Any frequency the analysis accepts at this rate: only the
	 * calibration is wanted. */
	p = wb_pipeline_new_from_rig(rig, rig->daq.rate_hz / 8, &e);
	if (!p) {
		int code = e.code ? e.code : EIO;
		if (ret_err)
			*ret_err = e;
		errno = code;
		return -code;
	}
	wb_atical_matrix(wb_pipeline_calibration(p), ret_cal);
	wb_pipeline_free(p);
	return 0;
}

wb_source *wb_source_sim_new(const struct wb_rig *rig, double speed, wb_error *ret_err)
{
	struct sim *sim;
	long line;
	int r;

	if (rig->sensor.lift_axis > WB_RIG_AXIS_FZ) {
		line = wb_rig_key_line(rig, "sensor.lift_axis");
		wb_error_set(ret_err, EINVAL, rig->path, line > 0 ? (size_t)line : 0,
		             "sensor.lift_axis",
		             "the simulated rig's lift is a force: Fx, Fy or Fz, not %s",
		             wb_rig_axis_name(rig->sensor.lift_axis));
		return NULL;
	}
	sim = calloc(1, sizeof(*sim));
	if (!sim) {
		wb_error_errno(ret_err, ENOMEM, NULL);
		return NULL;
	}
	sim->pub.ops = &sim_ops;
	sim->pub.info = (struct wb_source_info){
		.kind = "sim",
		.rate_hz = rig->daq.rate_hz,
		.rail_lo_v = -rig->daq.range_v,
		.rail_hi_v = rig->daq.range_v,
		.has_drive = true,
	};
	sim->rig = rig;
	r = rig_calibration(rig, sim->cfg.cal, ret_err);
	if (r < 0)
		goto fail;
	sim->cfg.rate_hz = rig->daq.rate_hz;
	sim->cfg.lift_axis = (unsigned)rig->sensor.lift_axis;
	sim->cfg.lift_sign = rig->sensor.lift_sign;
	sim->cfg.shunt_ohm = rig->power.shunt_ohm;
	sim->cfg.shunt_gain = rig->power.shunt_gain;
	sim->cfg.volts_per_hz_nominal = rig->motor.volts_per_hz;
	sim->cfg.seed = clock_seed();
	/* The reference run until a prepare: made now, so that a rig the
	 * simulated rig cannot be is refused here. */
	sim->simrig = make_simrig(rig, &sim->cfg, ret_err);
	if (!sim->simrig)
		goto fail;
	sim->fresh = true;
	sim->drive_max_v = fmin(rig->motor.max_v, 60 * rig->motor.volts_per_hz);
	wb_source_pace_init(&sim->pace, rig->daq.rate_hz, speed);
	return &sim->pub;

fail:
	r = errno;
	sim_ops.free(&sim->pub);
	errno = r;
	return NULL;
}

static int sim_prepare(wb_source *s, const struct wb_source_run *run, wb_error *ret_err)
{
	struct sim *sim = (struct sim *)s;
	struct wb_simrig_config cfg = sim->cfg;
	wb_error e = { 0 };
	wb_simrig *n;

	if (atomic_load_explicit(&sim->started, memory_order_relaxed))
		return wb_error_set(ret_err, EBUSY, NULL, 0, NULL,
		                    "the simulated rig is acquiring: stop it first");
	if (wb_source_sim_wing_factor(run->wing, run->inner_mm, run->outer_mm, &cfg.wing_factor) <
	    0) {
		if (wb_store_layout_parse(run->wing, NULL, NULL) < 0)
			return wb_error_invalid(ret_err, "wing",
			                        "wing layout \"%s\": expected Wing<alpha><beta>, two "
			                        "angles of 1 to 89 degrees, two digits each "
			                        "(Wing8235), or Wing00",
			                        run->wing);
		return wb_error_invalid(ret_err, "veins",
		                        "vein diameters: expected two values above 0 and at most "
		                        "%g mm, got %g, %g",
		                        VEIN_MAX_MM, run->inner_mm, run->outer_mm);
	}
	if (!isnan(run->mass_g) && !(run->mass_g > 0))
		return wb_error_invalid(ret_err, "mass_g",
		                        "wing mass: expected a value above 0 g (or NaN: not "
		                        "weighed), got %g",
		                        run->mass_g);
	cfg.wing_mass_g = isnan(run->mass_g) ? 0 : run->mass_g;
	cfg.amplitude_deg = run->amplitude_deg;
	cfg.k = run->k;
	cfg.seed = run->seed ? run->seed : clock_seed();
	n = wb_simrig_new(&cfg, &e);
	if (!n) {
		/* Only the run's fields can be wrong here: the rig's were
		 * checked when the source was made. */
		int code = e.code ? e.code : errno;
		return wb_error_set(ret_err, code, NULL, 0, e.field, "%s", e.message);
	}
	wb_simrig_free(sim->simrig);
	sim->simrig = n;
	sim->cfg = cfg;
	sim->fresh = true;
	sim->starts = 0;
	sim->truth_armed = false;
	return 0;
}

static int sim_start(wb_source *s, wb_error *ret_err)
{
	struct sim *sim = (struct sim *)s;

	if (atomic_load_explicit(&sim->started, memory_order_relaxed))
		return wb_error_set(ret_err, EBUSY, NULL, 0, NULL,
		                    "the simulated rig is acquiring already");
	if (!sim->fresh) {
		struct wb_simrig_config cfg = sim->cfg;
		cfg.seed += sim->starts;
		wb_simrig *n = make_simrig(sim->rig, &cfg, ret_err);
		if (!n)
			return -errno;
		wb_simrig_free(sim->simrig);
		sim->simrig = n;
	}
	sim->fresh = false;
	sim->starts++;
	atomic_store_explicit(&sim->drive_bits, bits_of(0), memory_order_relaxed);
	sim->drive_applied_v = 0;
	sim->truth_armed = sim->truth_from == 0;
	sim->truth_pending = !sim->truth_armed;
	if (sim->truth_armed)
		wb_simrig_truth_reset(sim->simrig);
	wb_source_pace_start(&sim->pace);
	/* The reader thread learns of the start through the daemon's own
	 * synchronisation (pthread_create, a mutex); this flag only guards
	 * against a read out of turn. */
	atomic_store_explicit(&sim->started, true, memory_order_release);
	return 0;
}

static ssize_t sim_read(wb_source *s, double *frames, size_t max, int timeout_ms,
                        uint64_t *ret_first_index)
{
	struct sim *sim = (struct sim *)s;
	uint64_t first = sim->pace.handed;
	ssize_t n;

	if (!atomic_load_explicit(&sim->started, memory_order_acquire))
		return -EINVAL;
	n = wb_source_pace_take(&sim->pace, s, max, timeout_ms, &first);
	if (n <= 0) {
		*ret_first_index = first;
		return n;
	}
	double v = double_of(atomic_load_explicit(&sim->drive_bits, memory_order_relaxed));
	if (v != sim->drive_applied_v) {
		/* In range: set_drive clamped it to what the simrig takes. */
		wb_simrig_set_drive(sim->simrig, v);
		sim->drive_applied_v = v;
	}
	size_t done = 0;
	if (sim->truth_pending && first + (uint64_t)n > sim->truth_from) {
		done = (size_t)(sim->truth_from - first);
		wb_simrig_generate(sim->simrig, frames, NULL, done);
		wb_simrig_truth_reset(sim->simrig);
		sim->truth_pending = false;
		sim->truth_armed = true;
	}
	wb_simrig_generate(sim->simrig, frames + done * WB_SOURCE_CHANNELS, NULL, (size_t)n - done);
	*ret_first_index = first;
	return n;
}

static int sim_stop(wb_source *s)
{
	struct sim *sim = (struct sim *)s;

	atomic_store_explicit(&sim->started, false, memory_order_release);
	atomic_store_explicit(&sim->drive_bits, bits_of(0), memory_order_relaxed);
	return 0;
}

static int sim_set_drive(wb_source *s, double volts, wb_error *ret_err)
{
	struct sim *sim = (struct sim *)s;

	if (!isfinite(volts))
		return wb_error_invalid(ret_err, "drive", "expected a finite voltage, got %g",
		                        volts);
	volts = fmin(fmax(volts, 0), sim->drive_max_v);
	atomic_store_explicit(&sim->drive_bits, bits_of(volts), memory_order_relaxed);
	return 0;
}

static void sim_free(wb_source *s)
{
	struct sim *sim = (struct sim *)s;

	wb_simrig_free(sim->simrig);
	free(sim);
}

static const struct wb_source_ops sim_ops = {
	.prepare = sim_prepare,
	.start = sim_start,
	.read = sim_read,
	.stop = sim_stop,
	.set_drive = sim_set_drive,
	.free = sim_free,
};

int wb_source_sim_truth_from(wb_source *s, uint64_t from_index)
{
	struct sim *sim = (struct sim *)s;

	if (!s || s->ops != &sim_ops)
		return -ENOTSUP;
	if (atomic_load_explicit(&sim->started, memory_order_relaxed))
		return -EBUSY;
	sim->truth_from = from_index;
	return 0;
}

int wb_source_sim_truth(wb_source *s, struct wb_source_truth *ret)
{
	struct sim *sim = (struct sim *)s;
	struct wb_simrig_truth t;
	int r;

	if (!s || s->ops != &sim_ops)
		return -ENOTSUP;
	if (atomic_load_explicit(&sim->started, memory_order_relaxed))
		return -EBUSY;
	if (!sim->truth_armed)
		return -ENODATA;
	r = wb_simrig_truth(sim->simrig, &t);
	if (r < 0)
		return r;
	*ret = (struct wb_source_truth){
		.mean_lift_n = t.mean_lift_n,
		.mean_power_w = t.mean_power_w,
		.crank_hz = t.crank_hz,
		.cycles = t.cycles,
	};
	return 0;
}
