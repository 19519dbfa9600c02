-- Where a run's frames came from: files imported (every run before this
-- migration), the DAQ card, the simulated rig, or a replay of a stored
-- trace. A simulated run can never pass for a measurement: runs, compare
-- and export show the source, and compare leaves simulated runs out unless
-- asked.
ALTER TABLE run ADD COLUMN source TEXT NOT NULL DEFAULT 'import'
	CHECK (source IN ('import', 'comedi', 'sim', 'replay'));

-- run_result with the source.
DROP VIEW run_result;
-- Per run, everything DESIGN.md's result fields name, from that analysis:
-- what 'runs' and 'compare' show, and what a person queries by hand.
CREATE VIEW run_result AS
SELECT r.id AS run_id,
       r.state AS state,
       r.source AS source,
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
