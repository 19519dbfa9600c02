#!/usr/bin/python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Issue 10, done when: a ten-repetition run on the simulated rig, whose
mean lift and lift per watt are within 1 % (or the ci95) of the rig's
noise-free truth; the run in the database done, from source 'sim', with
its ten repetitions (each trace there, whole, its SHA-256 the row's) and
its analysis. The run's parameters are drawn from the seed (WB_SEED).
"""

import os

import wbclient as wb


def body(t):
    rng = t.rng
    params = wb.run_params(
        wing=rng.choice(["Wing8235", "Wing7045", "Wing6020", "Wing8810"]),
        veins_mm=rng.choice([[0.5, 0.8], [0.3, 0.5], [0.8, 1.0]]),
        freq_hz=round(rng.uniform(16, 24), 2),
        amplitude_deg=round(rng.uniform(40, 50), 1),
        k=round(rng.uniform(1.15, 1.35), 3),
        reps=10)
    t.note(f"run.start {params}")
    d = t.daemon()
    c = d.client(timeout_s=15)
    c.subscribe(live=False)
    runs = c.result("run.start", params)["runs"]
    t.check(len(runs) == 1 and isinstance(runs[0], int) and runs[0] >= 1,
            "run.start answers one run id", runs)
    run = runs[0]
    end = c.wait_run_end(run, timeout_s=60)
    if not t.check(end["state"] == "done", f"run {run} is done", end):
        raise wb.Fatal(f"run {run} ended {end}:\n{d.log()}")

    # What the clients were told: ten repetitions, in order, then results.
    done = c.seen_of("rep.done", run)
    t.check([x["rep"] for x in done] == list(range(1, 11)), "rep.done for repetitions 1..10",
            [x["rep"] for x in done])
    f = params["freq_hz"]
    off = [x["measured_freq_hz"] for x in done if abs(x["measured_freq_hz"] / f - 1) > 0.005]
    t.check(not off, f"every repetition's crank locked within 0.5 % of {f} Hz", off)
    t.check(all(x["saturated"] == 0 for x in done), "no saturated samples")
    results = c.seen_of("run.results", run)
    if not t.check(len(results) == 1, "one run.results", len(results)):
        raise wb.Fatal("no results")
    res = results[0]["results"]
    truth = res.get("sim_truth")
    if not t.check(isinstance(truth, dict), "the results carry the simulated rig's truth", res):
        raise wb.Fatal("no truth")

    # The analysis against the truth: within 1 %, or within the ci95.
    def near(name, got, want, ci95):
        err = abs(got - want)
        t.check(err <= 0.01 * abs(want) or (ci95 is not None and err <= ci95),
                f"{name} {got:.6g} against the truth {want:.6g}: off by {100 * err / want:.3f} %"
                f" (ci95 {ci95 if ci95 is None else f'{ci95:.3g}'})")

    near("mean lift (N)", res["mean_lift_n"], truth["mean_lift_n"], res["ci95_n"])
    near("lift per watt (N/W)", res["lift_per_watt"],
         truth["mean_lift_n"] / truth["mean_power_w"], res.get("lift_per_watt_ci95"))
    t.check(abs(truth["crank_hz"] / f - 1) <= 0.005, "the rig's crank ran at the run's frequency",
            truth["crank_hz"])
    t.check(res["freq_hz"] == f and len(res["rep_mean_lift_n"]) == 10,
            "the results are of the run's frequency and ten repetitions")
    # The truth is not the results made up: an analysis this good is no
    # copy of it (the noise makes the two differ).
    t.check(res["mean_lift_n"] != truth["mean_lift_n"], "the mean lift is measured, not copied")

    # The database, read-only.
    rows = d.sql("SELECT r.*, l.name AS wing, w.inner_vein_mm, w.outer_vein_mm FROM run r "
                 "JOIN wing w ON w.id = r.wing_id JOIN layout l ON l.id = w.layout_id "
                 "WHERE r.id = ?", (run,))
    if not t.check(len(rows) == 1, f"run {run} is in the database"):
        raise wb.Fatal("no run row")
    r = rows[0]
    t.check(r["state"] == "done" and r["state_reason"] is None, "its state is done", r["state"])
    t.check(r["source"] == "sim", "its source is 'sim'", r["source"])
    t.check((r["wing"], [r["inner_vein_mm"], r["outer_vein_mm"]], r["freq_hz"],
             r["amplitude_deg"], r["k"], r["reps_planned"], r["operator"])
            == (params["wing"], params["veins_mm"], f, params["amplitude_deg"], params["k"], 10,
                params["operator"]), "it records the parameters asked for", r)
    t.check((r["tare_s"], r["settle_s"], r["measure_s"]) == (wb.TARE_S, wb.SETTLE_S, wb.MEASURE_S),
            "and the times", (r["tare_s"], r["settle_s"], r["measure_s"]))
    t.check(r["started_at_ns"] and r["ended_at_ns"] and
            r["queued_at_ns"] <= r["started_at_ns"] <= r["ended_at_ns"], "its times are in order")
    reps = d.sql("SELECT * FROM repetition WHERE run_id = ? ORDER BY rep", (run,))
    t.check([x["rep"] for x in reps] == list(range(1, 11)), "ten repetition rows",
            [x["rep"] for x in reps])
    n = wb.planned_frames()
    bad = [(x["rep"], x["samples"], x["overruns"]) for x in reps
           if x["samples"] != n or x["overruns"] != 0]
    t.check(not bad, f"each of {n} samples, no overrun", bad)
    bad = []
    for x in reps:
        p = d.trace_path(x["trace_path"])
        if not os.path.isfile(p) or wb.sha256_file(p) != x["sha256"]:
            bad.append(x["trace_path"])
    t.check(not bad, "each trace file is there with the row's SHA-256", bad)
    bad = [(x["rep"], x["measured_freq_hz"]) for x in reps
           if x["measured_freq_hz"] is None or abs(x["measured_freq_hz"] / f - 1) > 0.005]
    t.check(not bad, "each row's measured frequency within 0.5 %", bad)
    # The row's frequency is the measurement window's, as the analysis
    # finds it (and import records it), not one cycle's.
    an_f = [x["freq_hz"] for x in res.get("repetitions", [])]
    bad = [(x["rep"], x["measured_freq_hz"], g) for x, g in zip(reps, an_f)
           if x["measured_freq_hz"] is None or abs(x["measured_freq_hz"] / g - 1) > 1e-9]
    t.check(len(an_f) == 10 and not bad,
            "each row's measured frequency is the analysis's (within 1e-9)", bad or an_f)
    bad = [x["rep"] for x in reps if any(x[f"bias{g}_v"] is None for g in range(6))]
    t.check(not bad, "each row has its tare bias", bad)
    # One repetition's trace read back by the reference reader.
    k = rng.randrange(len(reps))
    tr = wb.read_trace(d.trace_path(reps[k]["trace_path"]))
    t.check(tr["closed"] and tr["frames"] == n and tr["sample_rate_hz"] == wb.RATE_HZ and
            tr["params"]["run"] == run and tr["params"]["repetition"] == k + 1,
            f"repetition {k + 1}'s trace reads back closed, {n} frames, its run's",
            {x: tr.get(x) for x in ("closed", "frames", "sample_rate_hz", "params")})

    an = d.sql("SELECT * FROM analysis WHERE run_id = ?", (run,))
    if t.check(len(an) == 1, "one analysis row", len(an)):
        a = an[0]
        t.check(a["is_default"] == 1 and a["reps"] == 10, "the default analysis of ten repetitions")
        t.check(a["id"] == res["analysis"], "the one the results name", (a["id"], res["analysis"]))
        diff = {k: (a[k], res[k]) for k in ("mean_lift_n", "lift_per_watt", "mean_power_w",
                                            "ci95_n", "cycles", "samples_per_cycle")
                if a[k] != res[k]}
        t.check(not diff, "its figures are the ones sent", diff)
        per = d.sql("SELECT rep, mean_lift_n FROM analysis_rep WHERE analysis_id = ? ORDER BY rep",
                    (a["id"],))
        t.check([x["mean_lift_n"] for x in per] == res["rep_mean_lift_n"],
                "its per-repetition lift is the one sent")

    # run.get says the same.
    g = c.result("run.get", {"run": run})
    t.check(g["state"] == "done" and g["reps_recorded"] == 10 and len(g["repetitions"]) == 10
            and g["results"] is not None and g["results"]["mean_lift_n"] == res["mean_lift_n"],
            "run.get: done, ten repetitions, the results",
            {k: g.get(k) for k in ("state", "reps_recorded")})
    st = c.result("status")
    t.check(st["run"] is None and st["queue"] == [], "status: nothing running or queued", st)


wb.Test("daemon-run", limit_s=100).run(body)
