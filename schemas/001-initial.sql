-- SPDX-License-Identifier: GPL-3.0-or-later
--
-- wingbench results database, version 1 (schemas/README.md says what every
-- table means). lib/store.c applies the migrations in order, each pending
-- one inside one transaction, and sets PRAGMA user_version to the number
-- of the last one applied: this file brings a database from version 0 to 1.
--
-- Conventions: lengths in mm, masses in g, angles in degrees, frequencies
-- in Hz, forces in N, power in W, times as integer ns since 1970-01-01 UTC
-- (leap seconds not counted). NULL means unknown or undefined, never 0.
-- SHA-256 digests are 64 lowercase hexadecimal digits.

-- Vein layouts: Wing<alpha><beta>, the two vein angles in degrees.
CREATE TABLE layout (
	id         INTEGER PRIMARY KEY,
	name       TEXT NOT NULL UNIQUE,
	alpha_deg  INTEGER NOT NULL CHECK (alpha_deg BETWEEN 0 AND 89),
	beta_deg   INTEGER NOT NULL CHECK (beta_deg BETWEEN 0 AND 89),
	UNIQUE (alpha_deg, beta_deg)
);

-- Wings as built: a layout and its two vein diameters (Table 2 of the
-- paper), with the mass when it was weighed.
CREATE TABLE wing (
	id             INTEGER PRIMARY KEY,
	layout_id      INTEGER NOT NULL REFERENCES layout (id),
	inner_vein_mm  REAL NOT NULL CHECK (inner_vein_mm > 0),
	outer_vein_mm  REAL NOT NULL CHECK (outer_vein_mm > 0),
	mass_g         REAL CHECK (mass_g > 0)
);
-- One row per (layout, veins, mass); an unknown mass is a value of its own.
CREATE UNIQUE INDEX wing_identity
	ON wing (layout_id, inner_vein_mm, outer_vein_mm, ifnull(mass_g, 0));
CREATE INDEX wing_veins ON wing (inner_vein_mm, outer_vein_mm);

-- Four-bar flapping mechanisms (Table 4): the rod lengths and what
-- lib/linkage derives from them.
CREATE TABLE mechanism (
	id             INTEGER PRIMARY KEY,
	crank_mm       REAL NOT NULL CHECK (crank_mm > 0),
	coupler_mm     REAL NOT NULL CHECK (coupler_mm > 0),
	rocker_mm      REAL NOT NULL CHECK (rocker_mm > 0),
	frame_mm       REAL NOT NULL CHECK (frame_mm > 0),
	k              REAL NOT NULL CHECK (k >= 1),
	swing_deg      REAL NOT NULL CHECK (swing_deg > 0 AND swing_deg < 180),
	gamma_min_deg  REAL NOT NULL CHECK (gamma_min_deg >= 0 AND gamma_min_deg <= 90),
	UNIQUE (crank_mm, coupler_mm, rocker_mm, frame_mm)
);

-- ATI calibration files, identified by the SHA-256 of their bytes, kept
-- whole so that an analysis can be repeated from the database alone.
CREATE TABLE calibration (
	id            INTEGER PRIMARY KEY,
	sha256        TEXT NOT NULL UNIQUE
	              CHECK (length(sha256) = 64 AND sha256 NOT GLOB '*[^0-9a-f]*'),
	serial        TEXT NOT NULL,
	force_units   TEXT NOT NULL,
	torque_units  TEXT NOT NULL,
	-- The working matrix, N (rows Fx Fy Fz) and N*mm (Tx Ty Tz) per volt of
	-- gauges SG0..SG5, without the rig's tool transform: a JSON array of 6
	-- rows of 6 numbers.
	matrix_json   TEXT NOT NULL,
	contents      TEXT NOT NULL
);

-- Rig configuration files (INI), identified by the SHA-256 of their bytes.
CREATE TABLE rig (
	id        INTEGER PRIMARY KEY,
	sha256    TEXT NOT NULL UNIQUE
	          CHECK (length(sha256) = 64 AND sha256 NOT GLOB '*[^0-9a-f]*'),
	contents  TEXT NOT NULL
);

-- Test runs: one wing on one mechanism at one nominal parameter set.
-- AUTOINCREMENT: a run's id names its trace folder, so it is never reused,
-- not even after the newest run was deleted by hand.
CREATE TABLE run (
	id              INTEGER PRIMARY KEY AUTOINCREMENT,
	wing_id         INTEGER NOT NULL REFERENCES wing (id),
	mechanism_id    INTEGER REFERENCES mechanism (id),
	calibration_id  INTEGER NOT NULL REFERENCES calibration (id),
	rig_id          INTEGER NOT NULL REFERENCES rig (id),
	freq_hz         REAL NOT NULL CHECK (freq_hz > 0),
	amplitude_deg   REAL NOT NULL CHECK (amplitude_deg > 0 AND amplitude_deg < 180),
	k               REAL NOT NULL CHECK (k >= 1),
	reps_planned    INTEGER NOT NULL CHECK (reps_planned >= 1),
	tare_s          REAL CHECK (tare_s > 0),
	settle_s        REAL CHECK (settle_s >= 0),
	measure_s       REAL CHECK (measure_s > 0),
	operator        TEXT,
	state           TEXT NOT NULL
	                CHECK (state IN ('queued', 'running', 'done', 'aborted', 'failed')),
	-- Why a run was aborted or failed (required then), or a remark.
	state_reason    TEXT
	                CHECK (state NOT IN ('aborted', 'failed') OR state_reason IS NOT NULL),
	queued_at_ns    INTEGER NOT NULL,
	started_at_ns   INTEGER,
	ended_at_ns     INTEGER
);
-- compare's index: the done runs at a frequency, with what it filters and
-- groups on, without reading the table (it covers the query). Also finds
-- the daemon's queued and running runs.
CREATE INDEX run_state_freq ON run (state, freq_hz, wing_id, amplitude_deg, k);
CREATE INDEX run_wing ON run (wing_id);

-- The repetitions of a run as recorded: one trace file each, never changed.
CREATE TABLE repetition (
	run_id             INTEGER NOT NULL REFERENCES run (id),
	rep                INTEGER NOT NULL CHECK (rep >= 1),
	-- Relative to the database's trace folder (schemas/README.md).
	trace_path         TEXT NOT NULL UNIQUE
	                   CHECK (trace_path <> '' AND substr(trace_path, 1, 1) <> '/'),
	sha256             TEXT NOT NULL
	                   CHECK (length(sha256) = 64 AND sha256 NOT GLOB '*[^0-9a-f]*'),
	samples            INTEGER NOT NULL CHECK (samples >= 0),
	measured_freq_hz   REAL CHECK (measured_freq_hz > 0),
	bias0_v            REAL,
	bias1_v            REAL,
	bias2_v            REAL,
	bias3_v            REAL,
	bias4_v            REAL,
	bias5_v            REAL,
	saturated_samples  INTEGER NOT NULL CHECK (saturated_samples >= 0),
	overruns           INTEGER NOT NULL CHECK (overruns >= 0),
	-- The file an imported repetition came from, as the user named it.
	source_name        TEXT,
	recorded_at_ns     INTEGER NOT NULL,
	PRIMARY KEY (run_id, rep)
) WITHOUT ROWID;

-- Analyses of a run: the filter settings, the software, and the results
-- (DESIGN.md's field names). A run can have any number; none is changed.
-- is_default: made with the run's default filter settings (what 'import'
-- and the daemon store), as opposed to a 'replay --save' with others.
-- AUTOINCREMENT: "newest" is the highest id, whatever the clocks said.
CREATE TABLE analysis (
	id                     INTEGER PRIMARY KEY AUTOINCREMENT,
	run_id                 INTEGER NOT NULL REFERENCES run (id),
	is_default             INTEGER NOT NULL CHECK (is_default IN (0, 1)),
	filter_kind            TEXT NOT NULL CHECK (filter_kind <> ''),
	filter_order           INTEGER NOT NULL CHECK (filter_order BETWEEN 1 AND 64),
	atten_db               REAL NOT NULL CHECK (atten_db > 0),
	cutoff_mult            REAL CHECK (cutoff_mult > 0),
	cutoff_hz              REAL CHECK (cutoff_hz > 0),
	stopband_hz            REAL NOT NULL CHECK (stopband_hz > 0),
	padding                TEXT NOT NULL CHECK (padding <> ''),
	software_version       TEXT NOT NULL,
	analysed_at_ns         INTEGER NOT NULL,
	mean_lift_n            REAL NOT NULL,
	peak_lift_n            REAL NOT NULL,
	min_lift_n             REAL NOT NULL,
	rep_sd_n               REAL,
	ci95_n                 REAL,
	mean_power_w           REAL,
	energy_per_cycle_j     REAL,
	lift_per_watt          REAL,
	power_loading_g_per_w  REAL,
	-- 95 % half-widths (Student t) of the per-repetition peak lift, lift
	-- per watt and power loading; NULL with one repetition
	peak_lift_ci95_n       REAL,
	lift_per_watt_ci95     REAL,
	power_loading_ci95_g_per_w REAL,
	cycles                 INTEGER NOT NULL CHECK (cycles >= 1),
	samples_per_cycle      INTEGER NOT NULL CHECK (samples_per_cycle >= 1),
	reps                   INTEGER NOT NULL CHECK (reps >= 1),
	-- The stop-band edge was given either as a multiple of the flapping
	-- frequency or in Hz.
	CHECK ((cutoff_mult IS NULL) <> (cutoff_hz IS NULL)),
	UNIQUE (id, run_id)
);
-- The newest (default) analysis of a run is one index seek.
CREATE INDEX analysis_run ON analysis (run_id, is_default, id);

-- Per-repetition results of an analysis (rep_mean_lift_n). The foreign
-- keys tie each row to its analysis and to a repetition of the same run.
CREATE TABLE analysis_rep (
	analysis_id  INTEGER NOT NULL,
	run_id       INTEGER NOT NULL,
	rep          INTEGER NOT NULL,
	mean_lift_n  REAL NOT NULL,
	PRIMARY KEY (analysis_id, rep),
	FOREIGN KEY (analysis_id, run_id) REFERENCES analysis (id, run_id),
	FOREIGN KEY (run_id, rep) REFERENCES repetition (run_id, rep)
) WITHOUT ROWID;

-- What was measured and computed is never rewritten in place.
CREATE TRIGGER repetition_immutable BEFORE UPDATE ON repetition
BEGIN
	SELECT RAISE(ABORT, 'repetitions are never changed');
END;
CREATE TRIGGER analysis_immutable BEFORE UPDATE ON analysis
BEGIN
	SELECT RAISE(ABORT, 'analyses are never changed: add a new one');
END;
CREATE TRIGGER analysis_rep_immutable BEFORE UPDATE ON analysis_rep
BEGIN
	SELECT RAISE(ABORT, 'analyses are never changed: add a new one');
END;

-- Per run, its newest analysis made with the run's default filter
-- settings (runs without one do not appear).
CREATE VIEW run_default_analysis AS
SELECT a.*
FROM analysis AS a
WHERE a.is_default = 1
  AND a.id = (SELECT max(b.id) FROM analysis AS b
              WHERE b.run_id = a.run_id AND b.is_default = 1);

-- Per run, everything DESIGN.md's result fields name, from that analysis:
-- what 'runs' and 'compare' show, and what a person queries by hand.
CREATE VIEW run_result AS
SELECT r.id AS run_id,
       r.state AS state,
       l.name AS wing,
       l.alpha_deg AS alpha_deg,
       l.beta_deg AS beta_deg,
       w.inner_vein_mm AS inner_vein_mm,
       w.outer_vein_mm AS outer_vein_mm,
       w.mass_g AS wing_mass_g,
       r.freq_hz AS freq_hz,
       r.amplitude_deg AS amplitude_deg,
       r.k AS k,
       a.id AS analysis_id,
       a.filter_kind AS filter_kind,
       a.filter_order AS filter_order,
       a.atten_db AS atten_db,
       a.cutoff_mult AS cutoff_mult,
       a.cutoff_hz AS cutoff_hz,
       a.stopband_hz AS stopband_hz,
       a.padding AS padding,
       a.software_version AS software_version,
       a.mean_lift_n AS mean_lift_n,
       a.peak_lift_n AS peak_lift_n,
       a.min_lift_n AS min_lift_n,
       a.rep_sd_n AS rep_sd_n,
       a.ci95_n AS ci95_n,
       a.mean_power_w AS mean_power_w,
       a.energy_per_cycle_j AS energy_per_cycle_j,
       a.lift_per_watt AS lift_per_watt,
       a.power_loading_g_per_w AS power_loading_g_per_w,
       a.peak_lift_ci95_n AS peak_lift_ci95_n,
       a.lift_per_watt_ci95 AS lift_per_watt_ci95,
       a.power_loading_ci95_g_per_w AS power_loading_ci95_g_per_w,
       a.cycles AS cycles,
       a.samples_per_cycle AS samples_per_cycle,
       a.reps AS reps
FROM run AS r
JOIN wing AS w ON w.id = r.wing_id
JOIN layout AS l ON l.id = w.layout_id
JOIN run_default_analysis AS a ON a.run_id = r.id;
