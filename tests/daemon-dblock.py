#!/usr/bin/python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Issue 12, a locked database: another writer (sqlite3 here, as an
import would) holds the database's write lock while the daemon records.

1. The lock taken after a run's first repetition and held (8 s at the
   least) across the end of that run and until the next run has recorded
   a repetition: the daemon's loop never waits long for it (status answers
   at once, no frame lost: overruns 0, samples as planned), status says
   results are pending, neither run is done while locked; once the lock is
   released both are written, the stored analysis equal to run.results.
2. A longer lock (20 s) from a run's settle time: run.start answers Busy
   at once meanwhile (it waited 5 s, the motor controller unsteered, and
   the repetition failed to lock); the run is written when the lock goes.
3. SIGTERM while results are pending and the lock held: the daemon ends,
   its log says what was not written; the traces are kept, and the next
   start records them (the run aborted) for `wingbench replay`.
PRAGMA integrity_check is ok at the end.
"""

import os
import sqlite3
import time

import wbclient as wb

ANSWER_MAX_S = 2.0  # a status answer while locked (5 s busy waits failed)


class Lock:
    """The database's write lock, held by a connection of the test's."""

    def __init__(self, path, how="EXCLUSIVE"):
        self.con = sqlite3.connect(path, timeout=10, isolation_level=None)
        self.con.execute(f"BEGIN {how}")
        self.since = time.monotonic()

    def held_s(self):
        return time.monotonic() - self.since

    def release(self):
        self.con.execute("ROLLBACK")
        self.con.close()


def timed_status(c):
    t0 = time.monotonic()
    st = c.result("status")
    return st, time.monotonic() - t0


def hold(t, c, lock, until, min_s, max_s, what):
    """Keeps lock at least min_s and until until() (at most max_s), asking
    status all the while: the answers' longest wait, and the statuses."""
    longest, seen = 0.0, []
    while lock.held_s() < min_s or (not until() and lock.held_s() < max_s):
        st, dt = timed_status(c)
        longest = max(longest, dt)
        seen.append(st)
        time.sleep(0.2)
    t.note(f"{what}: lock held {lock.held_s():.1f} s, {len(seen)} status answers, "
           f"the longest {1000 * longest:.0f} ms")
    t.check(longest < ANSWER_MAX_S, f"{what}: every status answered within {ANSWER_MAX_S} s "
            "while the database was locked", f"{longest:.2f} s")
    return seen


def check_written(t, d, c, run, reps):
    """Run run done in the database as the clients were told: its rows, its
    analysis equal to run.results, every frame of every repetition."""
    rows = d.sql("SELECT state FROM run WHERE id = ?", (run,))
    t.check(rows and rows[0]["state"] == "done", f"run {run} is done in the database", rows)
    reps_rows = d.sql("SELECT * FROM repetition WHERE run_id = ? ORDER BY rep", (run,))
    t.check([r["rep"] for r in reps_rows] == list(range(1, reps + 1)),
            f"run {run}: the rows of repetitions 1..{reps}", [r["rep"] for r in reps_rows])
    planned = wb.planned_frames()
    for r in reps_rows:
        t.check(r["samples"] == planned and r["overruns"] == 0,
                f"run {run} repetition {r['rep']}: {r['samples']} samples of {planned}, "
                f"{r['overruns']} overruns")
        path = d.trace_path(r["trace_path"])
        t.check(os.path.exists(path) and wb.sha256_file(path) == r["sha256"],
                f"run {run} repetition {r['rep']}: its trace, the row's SHA-256")
    results = c.seen_of("run.results", run)
    if not t.check(len(results) == 1, f"run {run}: one run.results", len(results)):
        return
    res = results[0]["results"]
    an = d.sql("SELECT * FROM analysis WHERE run_id = ?", (run,))
    if not t.check(len(an) == 1 and an[0]["id"] == res.get("analysis"),
                   f"run {run}: one analysis, the one run.results named",
                   ([a["id"] for a in an], res.get("analysis"))):
        return
    same = [k for k in ("mean_lift_n", "peak_lift_n", "min_lift_n", "rep_sd_n", "ci95_n",
                        "mean_power_w", "lift_per_watt", "cycles", "samples_per_cycle")
            if an[0][k] != res[k]]
    t.check(not same, f"run {run}: the stored analysis is what run.results said", same)
    rep_means = [x["mean_lift_n"] for x in d.sql(
        "SELECT mean_lift_n FROM analysis_rep WHERE analysis_id = ? ORDER BY rep", (an[0]["id"],))]
    t.check(rep_means == res["rep_mean_lift_n"], f"run {run}: its repetitions' mean lift too")
    states = [s["state"] for s in c.seen_of("run.state", run)]
    t.check(states == ["queued", "running", "done"], f"run {run}: queued, running, done", states)
    notes = [(m["method"], m["params"].get("state")) for m in c.seen
             if m["params"].get("run") == run and m["method"] in ("run.results", "run.state")]
    t.check(notes[-2:] == [("run.results", None), ("run.state", "done")],
            f"run {run}: run.results just before its run.state done", notes[-2:])


def ended(c, run):
    return any(p["state"] in wb.END_STATES for p in c.seen_of("run.state", run))


def rep_done(c, run, rep):
    return any(p["rep"] == rep for p in c.seen_of("rep.done", run))


def body(t):
    d = t.daemon()
    c = d.client(timeout_s=30)
    c.subscribe(live=False)

    # 1. Across the end of run a and into run b.
    a, b = c.result("run.start", wb.run_params(reps=2, freq_hz=[20, 20]))["runs"]
    c.wait_note(lambda m, p: m == "rep.done" and p["run"] == a and p["rep"] == 1, 60,
                f"run {a}'s first repetition")
    lock = Lock(d.db)
    seen = hold(t, c, lock, lambda: rep_done(c, b, 1), 8, 30, "the 8 s lock")
    t.check(rep_done(c, b, 1), f"run {b} recorded a repetition while the database was locked")
    t.check(not ended(c, a) and not c.seen_of("run.results", a),
            f"run {a}: neither run.results nor done while locked")
    t.check(any(s["results_pending"] and s.get("results_pending_runs", 0) >= 1 for s in seen),
            "status said results were pending while locked",
            [(s["results_pending"], s.get("results_pending_runs")) for s in seen][-3:])
    t.check(any(s.get("results_pending_runs", 0) >= 2 for s in seen),
            "status counted both runs pending once run b had begun",
            [s.get("results_pending_runs") for s in seen])
    rows = d.sql("SELECT run_id, rep FROM repetition WHERE run_id IN (?, ?)", (a, b))
    t.check(len(rows) == 1, "while locked only the first repetition's row is there", rows)
    lock.release()
    for run in (a, b):
        end = c.wait_run_end(run, timeout_s=60)
        t.check(end["state"] == "done", f"run {run} is done once the lock is released", end)
    for run in (a, b):
        check_written(t, d, c, run, 2)
    st = c.result("status")
    t.check(not st["results_pending"] and st.get("results_pending_runs") == 0,
            "nothing pending once written", st)

    # 2. A long lock over a whole run, from its settle time (the motor
    # controller steers on the loop: a loop waiting 5 s for the lock lost
    # it); run.start refused at once meanwhile.
    (e,) = c.result("run.start", wb.run_params(reps=1))["runs"]
    c.wait_note(lambda m, p: m == "rep.progress" and p["run"] == e
                and p["phase"] in ("settle", "lock"), 60, f"run {e}'s settle time")
    lock = Lock(d.db, "IMMEDIATE")
    t0 = time.monotonic()
    busy = c.call("run.start", wb.run_params(reps=1))
    dt = time.monotonic() - t0
    t.check(busy.get("error", {}).get("code") == -32003,
            "run.start answers Busy while the database is locked", busy)
    t.check(dt < ANSWER_MAX_S, f"... at once ({1000 * dt:.0f} ms)")
    hold(t, c, lock, lambda: False, 20, 20, "the 20 s lock")
    t.check(not ended(c, e), f"run {e} is not done while locked")
    lock.release()
    end = c.wait_run_end(e, timeout_s=60)
    t.check(end["state"] == "done", f"run {e} is done after the 20 s lock", end)
    check_written(t, d, c, e, 1)

    # 3. SIGTERM with results pending: run g's end, all of run h (its
    # start too: the database still has it queued).
    g, h = c.result("run.start", wb.run_params(reps=1, freq_hz=[20, 20]))["runs"]
    c.wait_note(lambda m, p: m == "rep.done" and p["run"] == g, 60, f"run {g}'s repetition")
    lock = Lock(d.db)
    deadline = time.monotonic() + 40
    while True:
        st = c.result("status")
        if st["run"] is None and st["results_pending_runs"] == 2:
            break
        if time.monotonic() > deadline:
            raise wb.Fatal(f"runs {g} and {h} not analysed and pending in 40 s: {st}")
        time.sleep(0.2)
    since = len(d.log())
    rc = d.stop(timeout_s=30)
    t.check(rc == 0, "the daemon ends with status 0 on SIGTERM, results pending", rc)
    log = d.log(since)
    t.note(f"its log: {log.strip()}")
    for run in (g, h):
        t.check(f"run {run}: not written" in log,
                f"its log says run {run}'s results were not written", log)
        rel = f"run-{run:06d}/rep-01.wbt"
        t.check(os.path.exists(d.trace_path(rel)), f"run {run}'s trace is kept", rel)
    lock.release()
    d.start()
    for run, was in ((g, "running"), (h, "queued")):
        rows = d.sql("SELECT state, state_reason FROM run WHERE id = ?", (run,))
        t.check(rows and rows[0]["state"] == "aborted"
                and "traces are kept" in (rows[0]["state_reason"] or ""),
                f"run {run} (left {was}) is aborted on the next start, its traces kept", rows)
        rel = f"run-{run:06d}/rep-01.wbt"
        reps = d.sql("SELECT * FROM repetition WHERE run_id = ?", (run,))
        t.check(len(reps) == 1 and reps[0]["trace_path"] == rel
                and reps[0]["samples"] == wb.planned_frames()
                and reps[0]["sha256"] == wb.sha256_file(d.trace_path(rel)),
                f"run {run}: its trace recorded whole, for replay",
                [(r["trace_path"], r["samples"]) for r in reps])

    ok = d.sql("PRAGMA integrity_check")
    t.check([list(r.values())[0] for r in ok] == ["ok"], "PRAGMA integrity_check: ok", ok)


wb.Test("daemon-dblock", limit_s=140).run(body)
