/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * The rig configuration file (DESIGN.md, "Channels and the rig"): an INI
 * file, read with inih, that wingbench and wingbenchd both read through
 * wb_rig_read_file(). Example (../shared/golden/run-wing8235-20hz/rig.ini):
 *
 *     [daq]
 *     source = sim
 *     rate_hz = 2000
 *     [channels]
 *     gauges = 0,1,2,3,4,5
 *     [sensor]
 *     calibration = FT90017.cal   ; beside the rig file
 *
 * Syntax, strict so that a typo is an error rather than a default:
 *
 *  - "[section]" lines and "key = value" lines ("key: value" too, as inih
 *    allows); white space around keys and values and at the start of a
 *    line is ignored. Values are one line; there is no quoting.
 *  - Comments: lines starting with ';' or '#', and " ;" to the end of a
 *    line after a value (a ';' preceded by white space; "#" after a value
 *    is part of the value).
 *  - Lines end in "\n" or "\r\n"; a UTF-8 byte order mark is skipped.
 *    A line holds at most WB_RIG_LINE_MAX characters (inih's line buffer;
 *    longer is an error, not a silent cut). No NUL bytes.
 *  - Every section and key below is known; an unknown section or key, a
 *    key outside any section, a key or a section given twice are errors.
 *  - Numbers: [+-] digits [. digits] [e [+-] digits] (as wb_number_parse
 *    reads them), the whole value, finite. Whole numbers: digits only.
 *
 * Every key has a default that works with the simulated rig except
 * [daq] source, which only who acquires needs (wb_rig_require_source()).
 *
 * The keys (the struct fields below carry their names, units and defaults):
 *
 *   [daq]      source (comedi|sim|replay; none), device (/dev/comedi0),
 *              subdevice (0), rate_hz (2000), oversample (1), range_v (10),
 *              aref (diff|ground|common|other; diff)
 *   [channels] gauges (0,1,2,3,4,5; a gauge may be none), motor_voltage (6),
 *              shunt (7), trigger (8); all nine distinct
 *   [sensor]   calibration (none), calibration_index (0), lift_axis (Fz),
 *              lift_sign (1), tool_dx_mm tool_dy_mm tool_dz_mm (0),
 *              tool_rx_deg tool_ry_deg tool_rz_deg (0)
 *   [power]    shunt_ohm (0.1), shunt_gain (20)
 *   [trigger]  threshold_v (2.5), hysteresis_v (0), min_pulse_s (0)
 *   [run]      tare_s (0.5), settle_s (1.0), measure_s (4.0),
 *              repetitions (10), freq_tolerance_pct (10)
 *   [filter]   order (4), atten_db (40), cutoff_mult (8) or cutoff_hz
 *   [motor]    drive (comedi|none; comedi), drive_subdevice (1),
 *              drive_channel (0), volts_per_hz (0.2), max_v (10)
 *
 * Errors name the file, line and key and say what is allowed:
 *
 *     rig.ini:14: run.tare_s: expected a number above 0 s, got "-1"
 */

#include <stddef.h>

#include "error.h"

#define WB_RIG_GAUGES 6

/* A gauge that is not wired ("none" in [channels] gauges). */
#define WB_RIG_CHANNEL_NONE 0xffffffffu

/* Longest line (without its line end) the reader takes. */
#define WB_RIG_LINE_MAX 197

enum wb_rig_source {
	WB_RIG_SOURCE_NONE = 0, /* not given: no default */
	WB_RIG_SOURCE_COMEDI,   /* a Comedi device: [daq] device, subdevice */
	WB_RIG_SOURCE_SIM,      /* the simulated rig */
	WB_RIG_SOURCE_REPLAY,   /* stored traces played back */
};

/* How the analog inputs are referenced (Comedi's AREF_DIFF, AREF_GROUND,
 * AREF_COMMON, AREF_OTHER). */
enum wb_rig_aref {
	WB_RIG_AREF_DIFF = 0, /* differential: the Nano17's amplifier */
	WB_RIG_AREF_GROUND,   /* single-ended against the board's ground */
	WB_RIG_AREF_COMMON,   /* single-ended against a common reference */
	WB_RIG_AREF_OTHER,    /* the board's own meaning */
};

/* What turns the motor. */
enum wb_rig_drive {
	WB_RIG_DRIVE_COMEDI = 0, /* an analog output of the DAQ card */
	WB_RIG_DRIVE_NONE,       /* the technician, by hand */
};

/* The six components of the calibrated load, in the order of the ATI
 * calibration matrix's rows. */
enum wb_rig_axis {
	WB_RIG_AXIS_FX = 0,
	WB_RIG_AXIS_FY,
	WB_RIG_AXIS_FZ,
	WB_RIG_AXIS_TX,
	WB_RIG_AXIS_TY,
	WB_RIG_AXIS_TZ,
};

/*
 * One rig configuration: plain values, one sub-struct per section and one
 * field per key, named as in the file (rig->run.tare_s is [run] tare_s).
 * Ranges are inclusive unless "above"/"below" says otherwise. Made only by
 * the constructors below and released with wb_rig_free(), which also frees
 * the strings; read-only for everyone else.
 */
typedef struct wb_rig {
	/* Where it came from. path: as given to wb_rig_read_file() (or the
	 * name given to wb_rig_parse()); dir: the folder relative paths in
	 * the file are resolved against (absolute for a file that was read;
	 * "." when the path has no folder); text: the file's bytes, verbatim,
	 * with a NUL after them (text_len bytes before it), so that the daemon
	 * can record exactly what it ran with. */
	char *path;
	char *dir;
	char *text;
	size_t text_len;

	struct wb_rig_daq {
		/* No default: WB_RIG_SOURCE_NONE when not given. */
		enum wb_rig_source source;
		/* Comedi device file, non-empty. Default "/dev/comedi0". */
		char *device;
		/* Comedi analog-input subdevice, 0..255. Default 0. */
		unsigned subdevice;
		/* Sample rate of the traces and the analysis, Hz; above 0, at
		 * most 1e6. Default 2000. */
		double rate_hz;
		/* The card samples at rate_hz * oversample (at most 1e6 Hz) and
		 * the recorder decimates to rate_hz; 1..64. Default 1. */
		unsigned oversample;
		/* ADC input range +-range_v, V (saturation); above 0, at most
		 * 100. Default 10. The Comedi source takes the board's
		 * narrowest range that holds it. */
		double range_v;
		/* How the nine inputs are referenced: diff, ground, common or
		 * other; the subdevice must offer it. Default diff. */
		enum wb_rig_aref aref;
	} daq;

	/* Analog-input channel numbers, 0..255, all nine distinct. */
	struct wb_rig_channels {
		/* Strain gauges SG0..SG5, in that order: six numbers separated
		 * by commas. A gauge may be "none" (WB_RIG_CHANNEL_NONE): not
		 * wired, so not acquired, and 0 V in the frames (a board with
		 * fewer inputs than the nine, a transducer with fewer outputs);
		 * at least one is wired. Default 0,1,2,3,4,5. */
		unsigned gauges[WB_RIG_GAUGES];
		/* Motor voltage. Default 6. */
		unsigned motor_voltage;
		/* Shunt amplifier output. Default 7. */
		unsigned shunt;
		/* Crank trigger (TTL, one rising edge per revolution).
		 * Default 8. */
		unsigned trigger;
	} channels;

	struct wb_rig_sensor {
		/* The ATI calibration file as written in the rig file, and
		 * resolved: an absolute path as is, a relative one against dir.
		 * Both NULL when not given or empty: then there is no file and
		 * the simulated rig's built-in calibration applies (a source
		 * that needs a real one says so). Default none. */
		char *calibration;
		char *calibration_path;
		/* Which calibration in the file, 0..63. Default 0. */
		unsigned calibration_index;
		/* The lift component: Fx, Fy, Fz, Tx, Ty or Tz. Default Fz. */
		enum wb_rig_axis lift_axis;
		/* 1 or -1: lift = lift_sign * that component. Default 1. */
		int lift_sign;
		/* The rig's tool transform, applied after the calibration
		 * file's own (DESIGN.md, analysis step 2), as ATI's software
		 * takes one: a displacement, mm, -1000..1000, and rotations about
		 * x, y and z, degrees, -360..360. Default 0 (none). */
		double tool_dx_mm, tool_dy_mm, tool_dz_mm;
		double tool_rx_deg, tool_ry_deg, tool_rz_deg;
	} sensor;

	/* Motor power P = v_motor * v_shunt / (shunt_ohm * shunt_gain). */
	struct wb_rig_power {
		/* Shunt resistance, ohm; above 0, at most 1e6. Default 0.1. */
		double shunt_ohm;
		/* Shunt amplifier gain, V/V; above 0, at most 1e6.
		 * Default 20. */
		double shunt_gain;
	} power;

	/* Crank trigger edges (filters/edges.h). */
	struct wb_rig_trigger {
		/* Rising-edge threshold, V, inside the ADC range (above
		 * -range_v, below range_v). Default 2.5. */
		double threshold_v;
		/* Schmitt-trigger hysteresis, V, 0..100: after an edge the
		 * signal must fall below threshold_v - hysteresis_v, which must
		 * lie above -range_v. Default 0 (none). */
		double hysteresis_v;
		/* Shortest pulse that is a crank revolution, s, 0..10: a rise
		 * that falls again (below threshold_v - hysteresis_v) sooner is
		 * noise. Default 0 (none). */
		double min_pulse_s;
	} trigger;

	/* One repetition: tare window (motor off), settle, measurement. */
	struct wb_rig_run {
		/* s, above 0, at most 60, and at least one sample long.
		 * Default 0.5. */
		double tare_s;
		/* s, 0..600. Default 1.0. */
		double settle_s;
		/* s, above 0, at most 3600. Default 4.0. */
		double measure_s;
		/* Repetitions per parameter set, 1..1000. Default 10. */
		unsigned repetitions;
		/* How far a repetition's measured flapping frequency may lie
		 * from the nominal one, %, above 0, at most 50; beyond it the
		 * repetition is refused (a wrong frequency given). Default 10. */
		double freq_tolerance_pct;
	} run;

	/* The analysis's Chebyshev type II low-pass (DESIGN.md step 7). */
	struct wb_rig_filter {
		/* 1..16. Default 4. */
		unsigned order;
		/* Stop-band attenuation, dB; above 0, at most 200.
		 * Default 40. */
		double atten_db;
		/* Stop-band edge as a multiple of the flapping frequency; above
		 * 0, at most 1000. Default 8; 0 when cutoff_hz is given. */
		double cutoff_mult;
		/* Stop-band edge in Hz, above 0 and below rate_hz / 2; 0 when
		 * not given (then cutoff_mult applies). Giving both cutoff_mult
		 * and cutoff_hz is an error. */
		double cutoff_hz;
	} filter;

	/* The motor drive: one Comedi analog-output channel, driven
	 * open-loop at volts_per_hz times the flapping frequency, never above
	 * max_v. Not used by the simulated rig. Set these for the motor
	 * driver at hand. */
	struct wb_rig_motor {
		/* comedi: the analog output below drives the motor; none: the
		 * technician starts it (the daemon asks, and waits for the
		 * trigger), and drive_subdevice and drive_channel are not
		 * used. Read by the Comedi source only.
		 * Default comedi. */
		enum wb_rig_drive drive;
		/* Analog-output subdevice, 0..255, not daq.subdevice (unless
		 * drive is none). Default 1. */
		unsigned drive_subdevice;
		/* Its channel, 0..255. Default 0. */
		unsigned drive_channel;
		/* V per Hz of flapping frequency; above 0, at most 100.
		 * Default 0.2. */
		double volts_per_hz;
		/* Highest drive voltage, V; above 0, at most 100.
		 * Default 10. */
		double max_v;
	} motor;
} wb_rig;

/*
 * A rig with every default and no file: path "", dir ".", text "".
 * NULL with errno ENOMEM.
 */
wb_rig *wb_rig_new(void);

/*
 * Reads the rig file at path (a regular file of at most 1 MiB, read whole)
 * and checks it. dir is the file's folder as an absolute path (realpath of
 * the folder named in path, so that a later chdir does not move the
 * calibration). NULL with errno set on failure; *ret_err (may be NULL)
 * then says what and where: the file, the line, the key ("run.tare_s") as
 * the field, and what is allowed; EBADMSG for bad contents.
 */
wb_rig *wb_rig_read_file(const char *path, wb_error *ret_err);

/*
 * The same from len bytes at buf (no NUL needed; a NUL byte is an error).
 * name is how errors name the input and where its folder comes from,
 * textually (no file is touched): "dir/rig.ini" resolves relative paths
 * against "dir", "rig.ini" against "."; NULL means "<memory>" in "." .
 * buf is copied, not kept.
 */
wb_rig *wb_rig_parse(const void *buf, size_t len, const char *name, wb_error *ret_err);

/* Frees rig and its strings; accepts NULL; returns NULL. */
wb_rig *wb_rig_free(wb_rig *rig);

/*
 * For who acquires: 0 when [daq] source is given, else -EBADMSG with
 * *ret_err (may be NULL): the file, no line, the field "daq.source" and
 * what the choices are.
 */
int wb_rig_require_source(const wb_rig *rig, wb_error *ret_err);

/*
 * The line of rig's file that set key ("run.tare_s"), so that a later
 * check (a calibration file that will not load, say) can point at it;
 * 0 when the key kept its default; -ENOENT for an unknown key.
 */
long wb_rig_key_line(const wb_rig *rig, const char *key);

/*
 * A path as the rig file gives it, resolved as sensor.calibration is (an
 * absolute path as is, a relative one against rig->dir): for [daq] device
 * naming a replay's trace. A new string to free; NULL with errno ENOMEM.
 */
char *wb_rig_resolve_path(const wb_rig *rig, const char *path);

/*
 * The rig file's text with the n keys ("run.tare_s") set to values (text,
 * as a rig file writes them): a key the file sets on a line gets that line
 * replaced, one it does not gets a line after its section's header, or a
 * new section at the end. What a run records as its rig when it asks for
 * other tare, settle or measurement times than the rig file's, so that a
 * replay analyses it the same. Comments and other lines are kept. The
 * result is not checked: parse it (wb_rig_parse). NULL on ENOMEM; keys
 * must be known keys.
 */
char *wb_rig_text_with(const wb_rig *rig, const char *const *names, const char *const *values,
                       size_t n);

/* "comedi", "sim", "replay"; "" for WB_RIG_SOURCE_NONE; NULL for other
 * values. */
const char *wb_rig_source_name(enum wb_rig_source source);

/* "Fx" .. "Tz"; NULL for other values. */
const char *wb_rig_axis_name(enum wb_rig_axis axis);

/* "diff", "ground", "common", "other"; NULL for other values. */
const char *wb_rig_aref_name(enum wb_rig_aref aref);

/* "comedi", "none"; NULL for other values. */
const char *wb_rig_drive_name(enum wb_rig_drive drive);
