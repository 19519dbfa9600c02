#!/usr/bin/python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Issue 12, done when: kill -9 at random points of a run, then a restart,
each time. One daemon lifetime per point, all on the same state folder, so
that recoveries accumulate: each lifetime recovers what the last one left,
then starts a sweep of two runs (run 1 of two repetitions, run 2 queued
behind it) and is killed (SIGKILL) at the point's wall-time offset from
run.start. The points are drawn by the seed (WB_SEED) over the run's
planned time, in strata so that every part of it is hit: the start of the
run, tare, settle, measure, the instants around the end of repetition 1
(its trace closed, its row inserted, repetition 2's trace created), the end
of the last repetition (its row, the analysis, the saving of the results,
run 2's start) and the second after it. An offset is waited for from the
notification of the last phase boundary planned before it (a loaded
machine drifts), then slept; what the daemon had said before it died
names the phase each point landed in. Last, the instant a trace is created,
too short to be hit, is made: the file of the repetition in flight empty.

After each restart: the runs it left running or queued are aborted, with
the reason; every repetition row has its trace and every trace its row;
every trace reads back (tests/read_trace.py): closed and whole but for the
repetition in flight, which is cut cleanly (never corrupt) and holds every
frame the daemon had reported but its last block's; a run is done exactly
when it has an analysis, which names each of its repetitions; PRAGMA
integrity_check says ok; nothing runs nor waits; and the next lifetime's
run starts (the last one runs to its end). The empty file gets no row
and is moved to the quarantine; replay analyses the run without it.
"""

import os
import subprocess
import time

import wbclient as wb

REPS = 2
FREQS = [20, 17]
BLOCK = 1024  # frames in a trace block (lib/trace.h): what a kill may cost
PLANNED = wb.planned_frames()

# Per stratum: how many points and the window, in s of the wall clock
# from run.start, given a repetition's planned wall time (tare, settle,
# measure: wt, ws, wm; whole: w) and the random generator.
STRATA = [
    ("run start", 3, lambda g, wt, ws, wm, w: g.uniform(0, 0.02)),
    ("tare", 3, lambda g, wt, ws, wm, w: g.randrange(REPS) * w + g.uniform(0.1, 0.9) * wt),
    ("settle", 3, lambda g, wt, ws, wm, w: g.randrange(REPS) * w + wt + g.uniform(0.05, 0.95) * ws),
    ("measure", 3,
     lambda g, wt, ws, wm, w: g.randrange(REPS) * w + wt + ws + g.uniform(0.05, 0.9) * wm),
    ("repetition end", 4, lambda g, wt, ws, wm, w: w + g.uniform(-0.03, 0.03)),
    ("last repetition end", 5, lambda g, wt, ws, wm, w: REPS * w + g.uniform(-0.015, 0.03)),
    ("the second after", 3, lambda g, wt, ws, wm, w: REPS * w + g.uniform(0.03, 1.0)),
]


def plan(t, speed):
    """The points, shuffled: (stratum, offset_s)."""
    wt, ws, wm = (x / speed for x in (wb.TARE_S, wb.SETTLE_S, wb.MEASURE_S))
    points = [(name, f(t.rng, wt, ws, wm, wt + ws + wm)) for name, n, f in STRATA
              for _ in range(n)]
    t.rng.shuffle(points)
    return points


def boundaries(speed, run1, run2):
    """The phase boundaries a client is told of, in planned order: (offset
    from run.start in s of the wall clock, what to wait for)."""
    wt, ws, wm = (x / speed for x in (wb.TARE_S, wb.SETTLE_S, wb.MEASURE_S))
    w = wt + ws + wm
    out = []

    def progress(run, rep, phase):
        return lambda m, p: (m == "rep.progress" and p["run"] == run and p["rep"] == rep and
                             p["phase"] == phase)

    def done(run, rep):
        return lambda m, p: m == "rep.done" and p["run"] == run and p["rep"] == rep

    for k in range(1, REPS + 1):
        base = (k - 1) * w
        out += [(base + wt, progress(run1, k, "settle")),
                (base + wt + ws, progress(run1, k, "measure")),
                (base + w, done(run1, k))]
    base = REPS * w
    out += [(base + wt, progress(run2, 1, "settle")), (base + wt + ws, progress(run2, 1, "measure")),
            (base + w, done(run2, 1))]
    return out


def ended(runs):
    return lambda m, p: m == "run.state" and p["run"] in runs and p["state"] in ("failed",
                                                                                  "aborted")


def kill_at(t, d, c, offset_s, at_start):
    """Starts the sweep and kills the daemon offset_s after run.start was
    sent; the notifications it sent before it died are in c.seen. The ids
    of the runs, when the answer came; a note when a run ended early."""
    req = c.next_id
    c.next_id += 1
    t0 = time.monotonic()
    c.send({"jsonrpc": "2.0", "id": req, "method": "run.start",
            "params": wb.run_params(reps=REPS, freq_hz=FREQS)})
    early = None
    if at_start:
        # The start of the run: killed whether run.start was answered yet.
        time.sleep(max(0, offset_s - (time.monotonic() - t0)))
        wb.kill9_draining(d, c)
        return None, early
    a = c.answer(want_id=req)
    if "error" in a:
        raise wb.RpcError(a)
    runs = a["result"]["runs"]
    anchor_s, waited = 0.0, None
    for at, pred in boundaries(d.speed, *runs):
        if at <= offset_s:
            anchor_s, waited = at, pred
    if waited:
        stop = ended(runs)
        m = c.wait_note(lambda m, p: waited(m, p) or stop(m, p), 30, "the point's phase boundary")
        if stop(m["method"], m["params"]):
            early = f"run {m['params']['run']} {m['params']['state']}: {m['params'].get('reason')}"
            wb.kill9_draining(d, c)
            return runs, early
        time.sleep(max(0, offset_s - anchor_s))
    else:
        time.sleep(max(0, offset_s - (time.monotonic() - t0)))
    wb.kill9_draining(d, c)
    return runs, early


def snapshot(d, after):
    """The database of the runs after id after: states, repetition rows,
    analyses."""
    runs = {r["id"]: r for r in d.sql("SELECT * FROM run WHERE id > ?", (after,))}
    reps = {(r["run_id"], r["rep"]): r
            for r in d.sql("SELECT * FROM repetition WHERE run_id > ?", (after,))}
    an = {r["run_id"]: r["n"] for r in d.sql(
        "SELECT run_id, count(*) AS n FROM analysis WHERE run_id > ? GROUP BY run_id", (after,))}
    return runs, reps, an


def where(seen, runs, pre, traces):
    """The phase the daemon had said it was in when it died."""
    last = None
    for m in reversed(seen):
        # (Queueing says nothing of where the run in progress is.)
        if m["method"] in ("rep.progress", "rep.done", "run.results") or (
                m["method"] == "run.state" and m["params"]["state"] != "queued"):
            last = m
            break
    first = runs[0] if runs else None
    name = {r: f"run {i + 1}" for i, r in enumerate(runs or [])}
    if last is None or (last["method"] == "run.state" and last["params"]["run"] == first and
                        last["params"]["state"] == "running"):
        return "run 1: start (before its first repetition's progress)"
    p = last["params"]
    who = name.get(p["run"], f"run {p['run']}")
    if last["method"] == "rep.progress":
        if p["phase"] == "analyse":
            if not pre[2].get(p["run"]):
                return f"{who}: analysis (nothing saved)"
            if pre[0][p["run"]]["state"] == "done":
                return f"{who}: analysis saved, the run done, not yet told"
            return f"{who}: analysis saved, the run not yet done"
        tr = traces.get((p["run"], p["rep"]))
        if p["phase"] == "measure" and tr and tr["closed"]:
            return (f"{who}: repetition {p['rep']} end: trace closed, " +
                    ("row inserted" if (p["run"], p["rep"]) in pre[1] else "no row yet"))
        if p["phase"] == "measure" and p["progress"] >= 0.95:
            return f"{who}: repetition {p['rep']} end: the last 5 % of measure, trace open"
        return f"{who}: repetition {p['rep']} {p['phase']} {p['progress']:.0%}"
    if last["method"] == "rep.done":
        if p["rep"] < REPS:
            return f"{who}: repetition {p['rep']} end: rep.done sent, the next not begun"
        return f"{who}: the last rep.done sent, the analysis not begun"
    if last["method"] == "run.results" or p["state"] == "done":
        return f"{who}: results saved, the next run not begun"
    if p["state"] == "running":
        return f"{who}: start (before its first repetition's progress)"
    return f"{who}: {p['state']}"


def trace_rel(run, rep):
    return f"run-{run:06d}/rep-{rep:02d}.wbt"


def check_whole_store(t, d, i, quarantine=False):
    """The invariants of every run so far (with quarantine, a quarantine
    folder allowed)."""
    runs = d.sql("SELECT id, state, state_reason, reps_planned FROM run")
    reps = d.sql("SELECT run_id, rep, trace_path FROM repetition")
    an = {r["run_id"]: r["n"] for r in d.sql(
        "SELECT run_id, count(*) AS n FROM analysis GROUP BY run_id")}
    arep = {(r["id"], r["run_id"]): r["n"] for r in d.sql(
        "SELECT a.id, a.run_id, count(ar.rep) AS n FROM analysis a "
        "LEFT JOIN analysis_rep ar ON ar.analysis_id = a.id GROUP BY a.id")}
    by_run = {}
    for r in reps:
        by_run.setdefault(r["run_id"], []).append(r)
    bad = []
    for r in runs:
        n = len(by_run.get(r["id"], []))
        if r["state"] not in ("done", "aborted", "failed"):
            bad.append(f"run {r['id']} is {r['state']}")
        if (r["state"] == "done") != bool(an.get(r["id"])):
            bad.append(f"run {r['id']} is {r['state']} with {an.get(r['id'], 0)} analyses")
        if r["state"] == "done" and n != r["reps_planned"]:
            bad.append(f"run {r['id']} is done with {n} of {r['reps_planned']} repetitions")
        if r["state"] in ("aborted", "failed") and not r["state_reason"]:
            bad.append(f"run {r['id']} is {r['state']} without a reason")
    for (aid, rid), n in arep.items():
        if n != len(by_run.get(rid, [])):
            bad.append(f"analysis {aid} of run {rid} names {n} repetitions of "
                       f"{len(by_run.get(rid, []))}")
    t.check(not bad, f"point {i}: every run is finished, done exactly when analysed", bad)

    bad = []
    named = set()
    for r in reps:
        named.add(r["trace_path"])
        if r["trace_path"] != trace_rel(r["run_id"], r["rep"]):
            bad.append(f"row ({r['run_id']}, {r['rep']}) names {r['trace_path']}")
        if not os.path.isfile(d.trace_path(r["trace_path"])):
            bad.append(f"row ({r['run_id']}, {r['rep']}): no file {r['trace_path']}")
    for r in runs:
        k = sorted(x["rep"] for x in by_run.get(r["id"], []))
        if k != list(range(1, len(k) + 1)):
            bad.append(f"run {r['id']}: repetitions {k}")
    on_disk = set()
    for name in sorted(os.listdir(d.traces)):
        path = d.trace_path(name)
        if name.startswith("run-"):
            on_disk |= {f"{name}/{f}" for f in os.listdir(path)}
        elif not os.path.isdir(path) or (os.listdir(path) and
                                         not (quarantine and name == ".quarantine")):
            bad.append(f"{name} in the trace folder (a staging folder, a quarantine?)")
    bad += [f"{f}: no row" for f in sorted(on_disk - named)]
    t.check(not bad, f"point {i}: every repetition row has its trace file and every file its "
            "row", bad)
    ic = [list(r.values())[0] for r in d.sql("PRAGMA integrity_check")]
    fk = d.sql("PRAGMA foreign_key_check")
    t.check(ic == ["ok"] and fk == [], f"point {i}: PRAGMA integrity_check ok, no foreign key "
            "broken", (ic, fk))


def check_recovered(t, d, i, last_id, pre, log, seen, traces):
    """What the restart did with the runs the point's lifetime left."""
    runs, reps, _ = pre
    stale = [r for r in runs.values() if r["state"] in ("running", "queued")]
    n = len(stale)
    said = f"after an unclean stop: {n} run{'' if n == 1 else 's'} marked aborted"
    t.check((said in log) if n else "unclean stop" not in log,
            f"point {i}: the daemon says it aborted {n} run{'' if n == 1 else 's'}",
            log.strip().splitlines()[-2:])
    t.check(", 0 run folders quarantined" in log or not n, f"point {i}: nothing quarantined",
            log.strip().splitlines()[-2:])
    now = {r["id"]: r for r in d.sql("SELECT * FROM run WHERE id > ?", (last_id,))}
    bad = []
    for r in runs.values():
        x = now[r["id"]]
        want = {"running": "killed or crashed", "queued": "before the run began"}.get(r["state"])
        if want and (x["state"] != "aborted" or want not in (x["state_reason"] or "")):
            bad.append(f"run {r['id']} was {r['state']}, is {x['state']}: {x['state_reason']}")
        if not want and x["state"] != r["state"]:
            bad.append(f"run {r['id']} was {r['state']}, is {x['state']}")
    t.check(not bad, f"point {i}: the runs it left running or queued are aborted, saying why",
            bad)

    # The traces of its runs, read back; the rows the daemon had made kept.
    bad = []
    after = {(r["run_id"], r["rep"]): r for r in d.sql(
        "SELECT * FROM repetition WHERE run_id > ?", (last_id,))}
    last_rep = {}
    for (run, rep) in after:
        last_rep[run] = max(rep, last_rep.get(run, 0))
    progress = {}
    for m in seen:
        if m["method"] == "rep.progress":
            progress[(m["params"]["run"], m["params"]["rep"])] = m["params"]["progress"]
    for key, x in sorted(after.items()):
        run, rep = key
        tr = traces[key]
        what = f"run {run} repetition {rep}"
        if tr["sha256"] != x["sha256"] or tr["frames"] != x["samples"]:
            bad.append(f"{what}: the file has {tr['frames']} frames, {tr['sha256'][:12]}, the "
                       f"row {x['samples']}, {x['sha256'][:12]}")
        if tr["params"]["run"] != run or tr["params"]["repetition"] != rep:
            bad.append(f"{what}: its header names {tr['params']}")
        if key in reps and reps[key] != x:
            bad.append(f"{what}: its row changed in the recovery")
        in_flight = now[run]["state"] in ("aborted", "failed") and rep == last_rep[run]
        if not in_flight and not (tr["closed"] and tr["frames"] == PLANNED):
            bad.append(f"{what}: {tr['tail']} with {tr['frames']} frames, not closed and whole")
        # In flight: cut short, or (killed as it closed) every frame there
        # and the end block not yet written, or closed; closed short when
        # the run failed (an overrun on a loaded machine).
        failed = now[run]["state"] == "failed"
        if in_flight and not (tr["closed"] and (tr["frames"] == PLANNED or failed)) and not (
                tr["tail"] in ("open", "partial") and tr["frames"] <= PLANNED):
            bad.append(f"{what}, in flight: {tr['tail']} with {tr['frames']} frames")
        seen_frames = round(progress.get(key, 0) * PLANNED)
        if tr["frames"] < seen_frames - BLOCK:
            bad.append(f"{what}: {tr['frames']} frames kept of the {seen_frames} the daemon "
                       "had reported")
        if key not in reps and (x["measured_freq_hz"] is not None or x["bias0_v"] is not None):
            bad.append(f"{what}: its recovered row makes up a frequency or a bias")
    t.check(not bad, f"point {i}: its {len(after)} traces read back, closed and whole but the "
            "one in flight, cut cleanly; rows and files agree", bad)


def body(t):
    d = t.daemon()
    points = plan(t, d.speed)
    t.note(f"{len(points)} points, s from run.start at --sim-speed {d.speed} (replay with "
           f"WB_SEED={t.seed}): " + ", ".join(f"{i + 1}: {o:.3f} ({s})"
                                             for i, (s, o) in enumerate(points)))
    landed = {}
    last_id = 0
    for i, (stratum, offset) in enumerate(points, 1):
        c = d.client(timeout_s=15)
        c.subscribe(live=False)
        st = c.result("status")
        t.check(st["run"] is None and st["queue"] == [], f"point {i}: nothing runs nor waits",
                st)
        runs, early = kill_at(t, d, c, offset, stratum == "run start")
        pre = snapshot(d, last_id)
        if runs is None:
            runs = sorted(pre[0])
        traces = {key: wb.read_trace_here(d.trace_path(x["trace_path"]))
                  for key, x in pre[1].items()}
        # Files with no row yet (the one in flight): read before the restart.
        for run in pre[0]:
            for rep in range(1, REPS + 1):
                path = d.trace_path(trace_rel(run, rep))
                if (run, rep) not in traces and os.path.isfile(path):
                    traces[(run, rep)] = wb.read_trace_here(path)
        phase = where(c.seen, runs, pre, traces)
        if early:
            phase += f" ({early})"
        landed.setdefault(phase, []).append(i)
        t.note(f"point {i}: {offset:.3f} s ({stratum}): killed in {phase}")

        since = os.path.getsize(d.log_path)
        d.start()
        log = d.log(since)
        # Recovery made rows for the files it adopted: read those too.
        for x in d.sql("SELECT run_id, rep, trace_path FROM repetition WHERE run_id > ?",
                       (last_id,)):
            key = (x["run_id"], x["rep"])
            if key not in traces:
                traces[key] = wb.read_trace_here(d.trace_path(x["trace_path"]))
        check_recovered(t, d, i, last_id, pre, log, c.seen, traces)
        check_whole_store(t, d, i)
        last_id = max([last_id] + list(pre[0]))

    t.note("where the points landed: " + "; ".join(f"{k}: {v}" for k, v in sorted(landed.items())))
    # The last lifetime runs a run to its end.
    c = d.client(timeout_s=15)
    c.subscribe(live=False)
    run = c.result("run.start", wb.run_params(reps=1, freq_hz=22))["runs"][0]
    t.check(run > last_id, "the last restart's run gets a new id", (run, last_id))
    end = c.wait_run_end(run, 30)
    t.check(end["state"] == "done", "and is done", end)
    g = c.result("run.get", {"run": run})
    t.check(g["results"] is not None and len(g["repetitions"]) == 1,
            "with its repetition and its results", g["state"])
    check_whole_store(t, d, "last")

    # A kill as a repetition's trace is created, between its creation
    # (O_EXCL) and its header: too short a window to be hit in time, so its
    # state is made: the file of the repetition in flight, empty.
    run = c.result("run.start", wb.run_params(reps=3, freq_hz=18))["runs"][0]
    c.wait_note(lambda m, p: m == "rep.done" and p["run"] == run and p["rep"] == 1, 30,
                "its repetition 1 done")
    d.kill9()
    rel = trace_rel(run, 2)
    with open(d.trace_path(rel), "wb"):
        pass
    since = os.path.getsize(d.log_path)
    d.start()
    log = d.log(since)
    reps = [r["rep"] for r in d.sql("SELECT rep FROM repetition WHERE run_id = ?", (run,))]
    t.check(reps == [1], f"killed as {rel} was created: no row for it", reps)
    qdir = os.path.join(d.traces, ".quarantine")
    q = sorted(os.listdir(qdir)) if os.path.isdir(qdir) else []
    t.check(not os.path.exists(d.trace_path(rel)) and len(q) == 1 and
            q[0].startswith(f"run-{run:06d}-rep-02.wbt."),
            "the empty file is moved to the quarantine (kept, as every trace)", q)
    t.check(rel in log and "quarantine" in log, "the daemon says so",
            log.strip().splitlines()[-3:])
    p = subprocess.run([wb.WINGBENCH, "--db", d.db, "replay", str(run), "--allow-truncated",
                        "--json"], capture_output=True, text=True, timeout=60)
    t.check(p.returncode == 0, "replay --allow-truncated analyses the run's repetition 1",
            (p.returncode, p.stderr.strip()))
    check_whole_store(t, d, "planted", quarantine=True)


wb.Test("daemon-killpoints", limit_s=120).run(body)
