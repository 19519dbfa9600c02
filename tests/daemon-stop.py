#!/usr/bin/python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Issue 10, done when: stop a run in the middle. A run of five
repetitions is stopped (run.stop) during repetition 2 or 3, in the phase
(tare, settle, measure) and at the point the seed (WB_SEED) draws, timed
on the simulated clock from the end of the repetition before; a run queued behind it is
stopped before it starts. The run is aborted with the reason, the
repetitions recorded are kept, the one in flight too (its row, its trace
closed and read back, what it had recorded when stopped); stopping it
again, or a run that does not exist, is answered as the protocol says;
and the daemon then runs a new run to the end.
"""

import os
import time

import wbclient as wb

# A repetition's phases and where they lie in it (tare, settle, measure).
WHOLE_S = wb.TARE_S + wb.SETTLE_S + wb.MEASURE_S
PHASES = {"tare": (0, wb.TARE_S), "settle": (wb.TARE_S, wb.TARE_S + wb.SETTLE_S),
          "measure": (wb.TARE_S + wb.SETTLE_S, WHOLE_S)}


def body(t):
    rng = t.rng
    stop_rep = rng.choice([2, 3])
    phase = rng.choice(["tare", "settle", "measure"])
    lo, hi = PHASES[phase]
    # Somewhere inside the phase, away from its ends (the progress
    # notifications come every 250 ms, 2.5 s of the simulated clock).
    at = rng.uniform(lo + 0.2 * (hi - lo), lo + 0.6 * (hi - lo)) / WHOLE_S
    t.note(f"stopping in repetition {stop_rep}, {phase}, at {100 * at:.0f} % of it")
    d = t.daemon(speed=5)
    c = d.client(timeout_s=15)
    c.subscribe(live=False, rate_hz=100)
    run = c.result("run.start", wb.run_params(reps=5))["runs"][0]
    queued = c.result("run.start", wb.run_params(reps=1, freq_hz=22))["runs"][0]

    # The queued one, stopped before it runs.
    a = c.result("run.stop", {"run": queued})
    t.check(a == {"run": queued, "state": "aborted"}, "run.stop of the queued run: aborted", a)
    st = c.result("status")
    t.check(st["queue"] == [] and st["run"]["id"] == run, "it has left the queue", st["queue"])

    # From the end of the repetition before, the simulated clock's time
    # to the point drawn.
    c.wait_note(lambda m, p: m == "rep.done" and p["run"] == run and p["rep"] == stop_rep - 1,
                40, f"the end of repetition {stop_rep - 1}")
    time.sleep(at * WHOLE_S / d.speed)
    a = c.result("run.stop", {"run": run})
    t.check(a == {"run": run, "state": "aborted"}, "run.stop answers the run aborted", a)
    end = c.wait_run_end(run, 15)
    t.check(end["state"] == "aborted" and "run.stop" in (end["reason"] or ""),
            "run.state: aborted, the reason saying run.stop", end)

    # The rows: the repetitions before, and the one in flight.
    row = d.sql("SELECT state, state_reason, ended_at_ns FROM run WHERE id = ?", (run,))[0]
    t.check(row["state"] == "aborted" and row["state_reason"] == end["reason"] and
            row["ended_at_ns"], "the database has it aborted with that reason", row)
    reps = d.sql("SELECT * FROM repetition WHERE run_id = ? ORDER BY rep", (run,))
    t.check([x["rep"] for x in reps] == list(range(1, stop_rep + 1)),
            f"repetitions 1..{stop_rep} recorded, the one in flight included",
            [x["rep"] for x in reps])
    whole = wb.planned_frames()
    for x in reps:
        path = d.trace_path(x["trace_path"])
        if not t.check(os.path.isfile(path), f"repetition {x['rep']}'s trace is there", path):
            continue
        tr = wb.read_trace(path)
        t.check(tr["closed"] and tr["frames"] == x["samples"] and
                wb.sha256_file(path) == x["sha256"],
                f"repetition {x['rep']}'s trace reads back closed, {x['samples']} frames, "
                "its SHA-256 the row's",
                {k: tr.get(k) for k in ("closed", "frames", "tail")})
        if x["rep"] < stop_rep:
            t.check(x["samples"] == whole, f"repetition {x['rep']} is whole", x["samples"])
        else:
            # Part of it, and its tare bias only when the tare was over.
            got = x["samples"] / whole
            t.note(f"stopped at {100 * got:.0f} % of repetition {stop_rep} "
                   f"({x['samples']} frames)")
            t.check(0 < got < 1, "the stopped repetition kept part of its frames",
                    x["samples"])
            tare_n = round(wb.TARE_S * wb.RATE_HZ)
            t.check((x["bias0_v"] is None) == (x["samples"] <= tare_n),
                    "its tare bias recorded when, and only when, the tare was over",
                    (x["samples"], x["bias0_v"]))
    q = d.sql("SELECT state, state_reason, started_at_ns FROM run WHERE id = ?", (queued,))[0]
    t.check(q["state"] == "aborted" and q["state_reason"] and q["started_at_ns"] is None,
            "the queued run is aborted, never started, with a reason", q)
    t.check(not d.sql("SELECT 1 FROM repetition WHERE run_id = ?", (queued,)) and
            not os.path.exists(os.path.join(d.traces, f"run-{queued:06d}")),
            "and has no repetition nor traces")
    t.check(not d.sql("SELECT 1 FROM analysis WHERE run_id = ?", (run,)),
            "the stopped run has no analysis")
    t.check(c.seen_of("run.results", run) == [], "nor any results sent")

    # Stopping again, or nothing.
    for ref, code, what in (({"run": run}, wb.RUN_ENDED, "the stopped run again"),
                            ({"run": queued}, wb.RUN_ENDED, "the aborted queued run"),
                            ({}, wb.NO_SUCH_RUN, "with no run in progress"),
                            ({"run": run + 100}, wb.NO_SUCH_RUN, "of a run that does not exist")):
        a = c.call("run.stop", ref)
        t.check((a.get("error") or {}).get("code") == code, f"run.stop {what}: {code}", a)
    st = c.result("status")
    t.check(st["run"] is None and st["queue"] == [], "status: idle", st)

    # The daemon goes on: a new run, to the end.
    new = c.result("run.start", wb.run_params(reps=2, freq_hz=18))["runs"][0]
    end = c.wait_run_end(new, 30)
    t.check(end["state"] == "done", f"a new run after the stop ({new}) is done", end)
    n = d.sql("SELECT count(*) AS n FROM repetition WHERE run_id = ? AND samples = ?",
              (new, whole))[0]["n"]
    t.check(n == 2, "with its two whole repetitions", n)
    t.check("refused" not in d.log(), "nothing was refused on the daemon's side")


wb.Test("daemon-stop", limit_s=90).run(body)
