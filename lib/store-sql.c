/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * Every SQL text of the results database (store.h), by statement id
 * (store-private.h), and nothing else: so it is reviewed in one place.
 * Each statement is prepared once per connection, with bound parameters
 * (?N); the only text formatted is a PRAGMA's integer, which takes no
 * parameter. The schema is schemas/NNN-*.sql.
 */
#include "store-private.h"

#define RUN_COLUMNS \
	"SELECT r.id, r.wing_id, r.mechanism_id, r.calibration_id, r.rig_id, " \
	"r.freq_hz, r.amplitude_deg, r.k, r.reps_planned, r.tare_s, r.settle_s, " \
	"r.measure_s, r.operator, r.state, r.state_reason, r.queued_at_ns, " \
	"r.started_at_ns, r.ended_at_ns, " \
	"(SELECT count(*) FROM repetition AS p WHERE p.run_id = r.id), " \
	"l.name, w.inner_vein_mm, w.outer_vein_mm, w.mass_g, r.source " \
	"FROM run AS r JOIN wing AS w ON w.id = r.wing_id " \
	"JOIN layout AS l ON l.id = w.layout_id "

/* The run filter of store.h, parameters ?3..?7, tolerance ?2. */
#define FILTER_WHERE \
	"(?3 IS NULL OR l.name = ?3) " \
	"AND (?4 IS NULL OR w.inner_vein_mm = ?4) " \
	"AND (?5 IS NULL OR w.outer_vein_mm = ?5) " \
	"AND (?6 IS NULL OR abs(r.amplitude_deg - ?6) <= ?6 * ?2) " \
	"AND (?7 IS NULL OR abs(r.k - ?7) <= ?7 * ?2) " \
	"AND (?8 IS NULL OR r.source <> 'sim') "

/* The analysis, and last its run's nominal frequency. */
#define ANALYSIS_COLUMNS \
	"SELECT id, run_id, is_default, filter_kind, filter_order, atten_db, " \
	"cutoff_mult, cutoff_hz, stopband_hz, padding, software_version, " \
	"analysed_at_ns, mean_lift_n, peak_lift_n, min_lift_n, rep_sd_n, ci95_n, " \
	"mean_power_w, energy_per_cycle_j, lift_per_watt, power_loading_g_per_w, " \
	"cycles, samples_per_cycle, reps, peak_lift_ci95_n, lift_per_watt_ci95, " \
	"power_loading_ci95_g_per_w, " \
	"(SELECT r.freq_hz FROM run AS r WHERE r.id = analysis.run_id) FROM analysis "

/*
 * One cell per (group, column), in two steps. First the winners: the
 * columns come as a JSON array in ?1 and are the outer loop (CROSS JOIN
 * keeps it so whatever the statistics say); each finds its done runs in
 * run_state_freq, which covers everything this step reads of a run, and
 * keeps those with a default analysis (a seek in analysis_run); per group
 * and column the newest run (max id) and how many there were. Then only
 * the winners' analyses are read, through run_default_analysis.
 */
/* A row is one wing (a layout and a vein pair; its mass aside): by layout
 * the vein pairs come first, so that each pair's layouts are together, by
 * veins the layouts. The analysis: with ?9 NULL the default one; with ?9
 * set the newest whose settings are the default's with those given laid
 * over (?10 order, ?11 attenuation, ?12 cut-off multiple, ?13 cut-off in
 * Hz; NULL: the default's), NULL where the run has none. */
#define COMPARE_SQL(ORDER) \
	"WITH col(pos, hz) AS (SELECT CAST(key AS INTEGER), value FROM json_each(?1)), " \
	"cell AS (SELECT col.pos AS pos, max(r.id) AS run_id, count(*) AS n_runs " \
	"FROM col CROSS JOIN run AS r " \
	"JOIN wing AS w ON w.id = r.wing_id " \
	"JOIN layout AS l ON l.id = w.layout_id " \
	"WHERE r.state = 'done' " \
	"AND r.freq_hz BETWEEN col.hz - col.hz * ?2 AND col.hz + col.hz * ?2 " \
	"AND EXISTS (SELECT 1 FROM analysis AS x WHERE x.run_id = r.id AND x.is_default = 1) " \
	"AND " FILTER_WHERE "GROUP BY w.layout_id, w.inner_vein_mm, w.outer_vein_mm, col.pos) " \
	"SELECT cell.pos, l.name, w.inner_vein_mm, w.outer_vein_mm, r.id, r.freq_hz, a.id, " \
	"a.mean_lift_n, a.ci95_n, a.peak_lift_n, a.lift_per_watt, a.power_loading_g_per_w, " \
	"cell.n_runs, a.peak_lift_ci95_n, a.lift_per_watt_ci95, a.power_loading_ci95_g_per_w " \
	"FROM cell JOIN run AS r ON r.id = cell.run_id " \
	"JOIN wing AS w ON w.id = r.wing_id " \
	"JOIN layout AS l ON l.id = w.layout_id " \
	"JOIN run_default_analysis AS d ON d.run_id = r.id " \
	"LEFT JOIN analysis AS a ON a.id = (SELECT max(x.id) FROM analysis AS x " \
	"WHERE x.run_id = r.id AND ((?9 IS NULL AND x.id = d.id) OR (?9 IS NOT NULL " \
	"AND x.filter_order = coalesce(?10, d.filter_order) " \
	"AND x.atten_db = coalesce(?11, d.atten_db) " \
	"AND CASE WHEN ?12 IS NOT NULL THEN x.cutoff_mult IS ?12 " \
	"WHEN ?13 IS NOT NULL THEN x.cutoff_hz IS ?13 " \
	"ELSE x.cutoff_mult IS d.cutoff_mult AND x.cutoff_hz IS d.cutoff_hz END))) " \
	"ORDER BY " ORDER ", cell.pos"

const char *const wb_store_sql[ST_MAX] = {
	[ST_BEGIN] = "BEGIN IMMEDIATE",
	/* compare's: one snapshot for its two statements, no write lock. */
	[ST_READ_BEGIN] = "BEGIN",
	[ST_COMMIT] = "COMMIT",
	[ST_ROLLBACK] = "ROLLBACK",
	[ST_SAVEPOINT] = "SAVEPOINT wb_op",
	[ST_RELEASE] = "RELEASE wb_op",
	[ST_ROLLBACK_TO] = "ROLLBACK TO wb_op",
	/* journal_mode answers with the mode it is in afterwards. */
	[ST_WAL] = "PRAGMA journal_mode = WAL",
	[ST_SYNCHRONOUS] = "PRAGMA synchronous = FULL",
	[ST_FOREIGN_KEYS_OFF] = "PRAGMA foreign_keys = OFF",
	[ST_FOREIGN_KEYS_ON] = "PRAGMA foreign_keys = ON",
	[ST_FOREIGN_KEYS_GET] = "PRAGMA foreign_keys",
	[ST_FOREIGN_KEY_CHECK] = "PRAGMA foreign_key_check",
	/* PRAGMA takes no parameter: the number (ours, not outside input) is
	 * appended. */
	[ST_SET_USER_VERSION] = "PRAGMA user_version = ",
	[ST_SET_APPLICATION_ID] = "PRAGMA application_id = ",
	/* What the file says it is, in one statement, so one snapshot: read in
	 * three, another process's migration could commit between them. */
	[ST_IDENTITY] = "SELECT (SELECT application_id FROM pragma_application_id), "
			"(SELECT user_version FROM pragma_user_version), "
			"(SELECT count(*) FROM sqlite_master)",
	[ST_LAYOUT_GET] = "SELECT id FROM layout WHERE name = ?1",
	[ST_LAYOUT_ADD] = "INSERT INTO layout (name, alpha_deg, beta_deg) VALUES (?1, ?2, ?3)",
	[ST_WING_GET] = "SELECT id FROM wing WHERE layout_id = ?1 AND inner_vein_mm = ?2 "
			"AND outer_vein_mm = ?3 AND ifnull(mass_g, 0) = ifnull(?4, 0)",
	[ST_WING_ADD] = "INSERT INTO wing (layout_id, inner_vein_mm, outer_vein_mm, mass_g) "
			"VALUES (?1, ?2, ?3, ?4)",
	[ST_MECH_FIND] = "SELECT id FROM mechanism WHERE crank_mm = ?1 AND coupler_mm = ?2 "
			 "AND rocker_mm = ?3 AND frame_mm = ?4",
	[ST_MECH_ADD] = "INSERT INTO mechanism (crank_mm, coupler_mm, rocker_mm, frame_mm, "
			"k, swing_deg, gamma_min_deg) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
	[ST_MECH_GET] = "SELECT crank_mm, coupler_mm, rocker_mm, frame_mm, k, swing_deg, "
			"gamma_min_deg FROM mechanism WHERE id = ?1",
	[ST_CAL_FIND] = "SELECT id FROM calibration WHERE sha256 = ?1",
	[ST_CAL_ADD] = "INSERT INTO calibration (sha256, serial, force_units, torque_units, "
		       "matrix_json, contents) VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
	[ST_CAL_GET] = "SELECT sha256, serial, force_units, torque_units, matrix_json, contents, "
		       "id FROM calibration WHERE id = ?1",
	[ST_RIG_FIND] = "SELECT id FROM rig WHERE sha256 = ?1",
	[ST_RIG_ADD] = "INSERT INTO rig (sha256, contents) VALUES (?1, ?2)",
	[ST_RIG_GET] = "SELECT contents, sha256, id FROM rig WHERE id = ?1",
	[ST_RUN_PARENTS] = "SELECT EXISTS (SELECT 1 FROM wing WHERE id = ?1), "
			   "?2 IS NULL OR EXISTS (SELECT 1 FROM mechanism WHERE id = ?2), "
			   "EXISTS (SELECT 1 FROM calibration WHERE id = ?3), "
			   "EXISTS (SELECT 1 FROM rig WHERE id = ?4)",
	[ST_RUN_ADD] = "INSERT INTO run (wing_id, mechanism_id, calibration_id, rig_id, freq_hz, "
		       "amplitude_deg, k, reps_planned, tare_s, settle_s, measure_s, operator, "
		       "state, state_reason, queued_at_ns, started_at_ns, ended_at_ns, source) "
		       "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, "
		       "?15, ?16, ?17, ?18)",
	[ST_RUN_EXISTS] = "SELECT 1 FROM run WHERE id = ?1",
	[ST_RUN_STATE] = "SELECT state FROM run WHERE id = ?1",
	[ST_RUN_SET_STATE] = "UPDATE run SET state = ?2, state_reason = ?3, "
			     "started_at_ns = CASE WHEN ?2 = 'running' THEN ?4 "
			     "ELSE started_at_ns END, "
			     "ended_at_ns = CASE WHEN ?2 IN ('done', 'aborted', 'failed') "
			     "THEN ?4 ELSE ended_at_ns END "
			     "WHERE id = ?1 AND state IN (?5, ?6)",
	[ST_RUN_GET] = RUN_COLUMNS "WHERE r.id = ?1",
	[ST_RUNS_LIST] = RUN_COLUMNS "WHERE (?1 IS NULL OR r.freq_hz BETWEEN ?1 - ?1 * ?2 "
				     "AND ?1 + ?1 * ?2) AND " FILTER_WHERE "ORDER BY r.id",
	[ST_REP_ADD] = "INSERT INTO repetition (run_id, rep, trace_path, sha256, samples, "
		       "measured_freq_hz, bias0_v, bias1_v, bias2_v, bias3_v, bias4_v, bias5_v, "
		       "saturated_samples, overruns, source_name, recorded_at_ns) "
		       "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, "
		       "?15, ?16)",
	[ST_REP_PLANNED] = "SELECT reps_planned FROM run WHERE id = ?1",
	[ST_REPS_GET] = "SELECT rep, trace_path, sha256, samples, measured_freq_hz, bias0_v, "
			"bias1_v, bias2_v, bias3_v, bias4_v, bias5_v, saturated_samples, "
			"overruns, source_name, recorded_at_ns FROM repetition "
			"WHERE run_id = ?1 ORDER BY rep",
	[ST_REP_INDEXES] = "SELECT rep FROM repetition WHERE run_id = ?1 ORDER BY rep",
	[ST_ANALYSIS_ADD] = "INSERT INTO analysis (run_id, is_default, filter_kind, filter_order, "
			    "atten_db, cutoff_mult, cutoff_hz, stopband_hz, padding, "
			    "software_version, analysed_at_ns, mean_lift_n, peak_lift_n, "
			    "min_lift_n, rep_sd_n, ci95_n, mean_power_w, energy_per_cycle_j, "
			    "lift_per_watt, power_loading_g_per_w, cycles, samples_per_cycle, "
			    "reps, peak_lift_ci95_n, lift_per_watt_ci95, "
			    "power_loading_ci95_g_per_w) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, "
			    "?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17, ?18, ?19, ?20, ?21, ?22, "
			    "?23, ?24, ?25, ?26)",
	[ST_ANALYSIS_REP_ADD] = "INSERT INTO analysis_rep (analysis_id, run_id, rep, mean_lift_n) "
				"VALUES (?1, ?2, ?3, ?4)",
	[ST_ANALYSIS_GET] = ANALYSIS_COLUMNS "WHERE id = ?1",
	[ST_ANALYSIS_NEWEST] = ANALYSIS_COLUMNS "WHERE run_id = ?1 AND (?2 = 0 OR is_default = 1) "
						"ORDER BY id DESC LIMIT 1",
	[ST_ANALYSES_OF_RUN] = "SELECT id FROM analysis WHERE run_id = ?1 ORDER BY id",
	[ST_ANALYSIS_REPS] = "SELECT mean_lift_n FROM analysis_rep WHERE analysis_id = ?1 "
			     "ORDER BY rep",
	[ST_COMPARE_FREQS] = "SELECT DISTINCT r.freq_hz FROM run AS r "
			     "JOIN wing AS w ON w.id = r.wing_id "
			     "JOIN layout AS l ON l.id = w.layout_id "
			     "WHERE r.state = 'done' AND EXISTS (SELECT 1 FROM analysis AS a "
			     "WHERE a.run_id = r.id AND a.is_default = 1) AND " FILTER_WHERE
			     "ORDER BY r.freq_hz",
	[ST_COMPARE_LAYOUT] = COMPARE_SQL("w.inner_vein_mm, w.outer_vein_mm, l.name"),
	[ST_COMPARE_VEINS] = COMPARE_SQL("l.name, w.inner_vein_mm, w.outer_vein_mm"),
};
