#!/usr/bin/python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Issue 10, done when: kill -9 the daemon mid-repetition and restart it.
A sweep of two runs of three repetitions: the first is killed (SIGKILL)
during its repetition 2 or 3, in the phase and at the point the seed
(WB_SEED) draws, the second still queued. The daemon started again on the
same state folder says what it recovered; the killed run is aborted with
the reason, the queued one aborted as never begun; every trace of the run
reads back (tests/read_trace.py: the repetitions before closed and whole,
the one in flight cut short, its row made from what is on disk: frames and
SHA-256), `wingbench replay --allow-truncated` analyses the run again when
enough of it was kept (and replay without it refuses the cut trace), and
`PRAGMA integrity_check` says ok; then the daemon runs a new run.
"""

import json
import os
import subprocess
import time

import wbclient as wb

WHOLE_S = wb.TARE_S + wb.SETTLE_S + wb.MEASURE_S
PHASES = {"tare": (0, wb.TARE_S), "settle": (wb.TARE_S, wb.TARE_S + wb.SETTLE_S),
          "measure": (wb.TARE_S + wb.SETTLE_S, WHOLE_S)}


def replay(d, run, *args):
    return subprocess.run([wb.WINGBENCH, "--db", d.db, "replay", str(run), "--json", *args],
                          capture_output=True, text=True, timeout=60)


def body(t):
    rng = t.rng
    kill_rep = rng.choice([2, 3])
    phase = rng.choice(["tare", "settle", "measure", "measure"])
    lo, hi = PHASES[phase]
    if phase == "measure":
        # Late enough that what reached the disk (all but up to a block of
        # 1024 frames, 0.5 s) has whole cycles of the measurement: replay.
        lo = hi - 0.7
    at = rng.uniform(lo + 0.2 * (hi - lo), lo + 0.8 * (hi - lo)) / WHOLE_S
    t.note(f"killing in repetition {kill_rep}, {phase}, at {100 * at:.0f} % of it")
    d = t.daemon()
    c = d.client(timeout_s=15)
    c.subscribe(live=False)
    run, queued = c.result("run.start", wb.run_params(reps=3, freq_hz=[20, 17]))["runs"]
    c.wait_note(lambda m, p: m == "rep.done" and p["run"] == run and p["rep"] == kill_rep - 1,
                40, f"the end of repetition {kill_rep - 1}")
    time.sleep(at * WHOLE_S / d.speed)
    killed_at = c.result("status")["run"]
    d.kill9()
    t.note(f"killed at {killed_at}")
    if not t.check(killed_at and killed_at["id"] == run and killed_at["rep"] == kill_rep,
                   f"it was killed in repetition {kill_rep}", killed_at):
        raise wb.Fatal("killed at the wrong time")
    rows = d.sql("SELECT state FROM run ORDER BY id")
    t.check([r["state"] for r in rows] == ["running", "queued"],
            "as it left the database: running, queued", rows)
    before = {x["rep"]: x for x in d.sql("SELECT * FROM repetition WHERE run_id = ?", (run,))}
    t.check(sorted(before) == list(range(1, kill_rep)),
            f"the repetitions before {kill_rep} were recorded", sorted(before))

    # Started again on the same folder (its socket left behind, stale).
    t.check(os.path.exists(d.sock), "the killed daemon's socket is left behind")
    d.start()
    log = d.log()
    t.check("after an unclean stop: 2 runs marked aborted" in log,
            "the daemon says what it recovered", log.strip().splitlines()[-2:])
    c = d.client(timeout_s=15)
    g = c.result("run.get", {"run": run})
    t.check(g["state"] == "aborted" and "killed or crashed" in (g["state_reason"] or ""),
            "the killed run is aborted, the reason saying so", (g["state"], g["state_reason"]))
    q = c.result("run.get", {"run": queued})
    t.check(q["state"] == "aborted" and "before the run began" in (q["state_reason"] or ""),
            "the queued run is aborted as never begun", (q["state"], q["state_reason"]))
    st = c.result("status")
    t.check(st["run"] is None and st["queue"] == [], "nothing runs nor waits", st)

    # Every trace of the run, from the folder (not only the rows).
    whole = wb.planned_frames()
    reps = {x["rep"]: x for x in d.sql("SELECT * FROM repetition WHERE run_id = ?", (run,))}
    folder = os.path.join(d.traces, f"run-{run:06d}")
    files = sorted(os.listdir(folder)) if os.path.isdir(folder) else []
    t.check(files == [f"rep-{k:02d}.wbt" for k in range(1, kill_rep + 1)],
            f"the run's folder holds repetitions 1..{kill_rep}", files)
    t.check(sorted(reps) == list(range(1, kill_rep + 1)),
            "and the database a row for each, the one in flight included", sorted(reps))
    for k in range(1, kill_rep + 1):
        x = reps.get(k)
        path = os.path.join(folder, f"rep-{k:02d}.wbt")
        if not x or not os.path.isfile(path):
            continue
        tr = wb.read_trace(path)
        t.check(x["trace_path"] == f"run-{run:06d}/rep-{k:02d}.wbt" and
                tr["sha256"] == x["sha256"] and tr["frames"] == x["samples"],
                f"repetition {k}'s trace reads back, its frames and SHA-256 the row's",
                {"row": (x["samples"], x["sha256"][:12]), "file": (tr["frames"], tr["sha256"][:12],
                                                                  tr["tail"])})
        if k < kill_rep:
            t.check(tr["closed"] and tr["frames"] == whole and x == before[k],
                    f"repetition {k}: closed, whole, its row as it was", tr["tail"])
        else:
            # Cut short: it holds what the daemon had when status was
            # asked, just before the kill, but for the frames still in the
            # writer's block (written when whole: at most 1024 frames;
            # SIGKILL loses nothing write(2) was given).
            seen = round(killed_at["progress"] * whole)
            t.check(tr["truncated"] and not tr["closed"] and tr["tail"] in ("open", "partial"),
                    f"repetition {k}: cut short ({tr['tail']})", tr["tail"])
            t.check(seen - 1024 - 2 <= tr["frames"] < whole,
                    f"it kept {tr['frames']} frames: all but the last block's of the {seen} "
                    "recorded when it was killed", tr["frames"])
            t.check(tr["params"]["run"] == run and tr["params"]["repetition"] == k,
                    "its header names the run and the repetition", tr["params"])
            t.check(x["measured_freq_hz"] is None and x["bias0_v"] is None,
                    "its row does not make up a frequency or a bias",
                    (x["measured_freq_hz"], x["bias0_v"]))
            cut = tr["frames"]

    # Replay: refused without --allow-truncated, analysed with it when the
    # cut repetition has whole cycles after its settle time.
    p = replay(d, run)
    t.note(f"replay without --allow-truncated: {p.returncode}: {p.stderr.strip()}")
    t.check(p.returncode != 0 and p.stderr.startswith("wingbench: ") and
            ("truncated" in p.stderr or "cut short" in p.stderr),
            "replay refuses the run's cut trace without --allow-truncated, saying so",
            (p.returncode, p.stderr.strip()))
    p = replay(d, run, "--allow-truncated")
    after_settle_s = cut / wb.RATE_HZ - wb.TARE_S - wb.SETTLE_S
    if phase == "measure":
        if t.check(p.returncode == 0, "replay --allow-truncated analyses it",
                   (p.returncode, p.stderr.strip())):
            res = json.loads(p.stdout)
            t.check(len(res["rep_mean_lift_n"]) == kill_rep and res["freq_hz"] == 20,
                    f"from its {kill_rep} repetitions", res["rep_mean_lift_n"])
    else:
        t.note(f"the cut repetition has {after_settle_s:.2f} s of measurement: replay says "
               f"{p.returncode}: {p.stderr.strip()}")
        t.check(p.returncode != 0 and p.stderr.startswith("wingbench: "),
                "replay --allow-truncated refuses it, saying why", p.stderr.strip())

    ic = d.sql("PRAGMA integrity_check")
    t.check([list(r.values())[0] for r in ic] == ["ok"], "PRAGMA integrity_check: ok", ic)
    fk = d.sql("PRAGMA foreign_key_check")
    t.check(fk == [], "PRAGMA foreign_key_check: nothing", fk)

    # The daemon goes on.
    c.subscribe(live=False)
    new = c.result("run.start", wb.run_params(reps=1, freq_hz=22))["runs"][0]
    t.check(new > queued, "a new run gets a new id", new)
    end = c.wait_run_end(new, 30)
    t.check(end["state"] == "done", "and is done", end)

    # A second kill, during the analysis or just after it (the run whole):
    # whatever it had reached, recovery leaves a consistent database.
    new2 = c.result("run.start", wb.run_params(reps=1, freq_hz=18))["runs"][0]
    c.wait_note(lambda m, p: m == "rep.done" and p["run"] == new2, 30, "its repetition done")
    d.kill9()
    d.start()
    g = d.client().result("run.get", {"run": new2})
    t.check(g["state"] in ("done", "aborted") and
            (g["state"] == "done") == (g["results"] is not None),
            f"killed at its analysis, the run is {g['state']}, with results only when done",
            (g["state"], g["state_reason"]))
    ic = d.sql("PRAGMA integrity_check")
    t.check([list(r.values())[0] for r in ic] == ["ok"], "PRAGMA integrity_check: ok again", ic)


wb.Test("daemon-crash", limit_s=100).run(body)
