#!/usr/bin/python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Issue 12: a stalled source. The simulated source holds 4 s of its
signal (lib/source-private.h, WB_SOURCE_BUFFER_S); at --sim-speed 1 that
is 4 s of the wall clock. The daemon is stopped (SIGSTOP) for 6 s in the
measurement of a run's second repetition, at the point the seed (WB_SEED)
draws, then continued: its source finds more than its buffer due and
reports an overrun. The repetition, and the run, must fail with "an
overrun" in the reason, naming the frame after which frames were lost;
its trace keeps every frame before it (closed, its frames the row's and
at least those the daemon had counted before the stop), its row counts
the overrun; the first repetition is whole; no file lacks its row;
status answers; and a new run is done.
"""

import os
import re
import signal
import time

import wbclient as wb

STALL_S = 6.0  # wall time, at speed 1: 6 s of the signal, 1.5 buffers
MEASURE_S = 3.0  # room to stop in it on a loaded machine


def body(t):
    whole = wb.planned_frames(measure_s=MEASURE_S)
    measure_at = round((wb.TARE_S + wb.SETTLE_S) * wb.RATE_HZ)
    d = t.daemon(speed=1)
    c = d.client(timeout_s=20)
    c.subscribe(live=False)
    run = c.result("run.start", wb.run_params(reps=2, measure_s=MEASURE_S))["runs"][0]
    c.wait_note(lambda m, p: m == "rep.progress" and p["run"] == run and p["rep"] == 2 and
                p["phase"] == "measure", 40, "the measurement of repetition 2")
    time.sleep(t.rng.uniform(0.1, 1.5))
    before = c.result("status")["run"]
    seen = int(before["progress"] * whole)
    os.kill(d.proc.pid, signal.SIGSTOP)
    try:
        time.sleep(STALL_S)
    finally:
        os.kill(d.proc.pid, signal.SIGCONT)
    t.note(f"stopped {STALL_S} s in repetition {before['rep']}, {before['phase']}, "
           f"after {seen} of its {whole} frames")
    end = c.wait_run_end(run, 30)
    t.note(f"run {run}: {end}")
    reason = end.get("reason") or ""
    m = re.match(r"repetition 2: an overrun: frames were lost after frame (\d+) ", reason)
    t.check(end["state"] == "failed" and m, "repetition 2, and the run, fail with an overrun",
            end)
    lost_after = int(m.group(1)) if m else -1
    g = wb.check_failed_quietly(t, c, run, reason)

    reps = {x["rep"]: x for x in g["repetitions"]}
    t.check(sorted(reps) == [1, 2], "repetitions 1 and 2 have rows", sorted(reps))
    for k, x in sorted(reps.items()):
        tr = wb.read_trace(d.trace_path(x["trace_path"]))
        t.note(f"repetition {k}: {tr['frames']} frames, {tr['tail']}, "
               f"{x['overruns']} overruns recorded")
        t.check(tr["closed"] and tr["frames"] == x["samples"] and tr["sha256"] == x["sha256"],
                f"repetition {k}'s trace reads back closed, its frames and SHA-256 the row's",
                (tr["tail"], tr["frames"], x["samples"]))
        if k == 1:
            t.check(tr["frames"] == whole and x["overruns"] == 0,
                    "repetition 1: whole, no overrun", (tr["frames"], x["overruns"]))
            continue
        t.check(tr["frames"] == lost_after,
                f"repetition 2 kept every frame before the overrun: {lost_after}", tr["frames"])
        t.check(seen <= tr["frames"] < whole and tr["frames"] > measure_at,
                f"at least the {seen} counted before the stop, in the measurement",
                tr["frames"])
        t.check(x["overruns"] >= 1, "its row counts the overrun", x["overruns"])
        t.note(f"frames lost silently: {max(0, seen - tr['frames'])}")
    bad = wb.store_problems(d)
    t.check(bad == [], "integrity_check ok; every row has its file and every file its row",
            bad)

    new = c.result("run.start",
                   wb.run_params(reps=1, freq_hz=18, measure_s=MEASURE_S))["runs"][0]
    end = c.wait_run_end(new, 40)
    t.check(end["state"] == "done", f"a new run after the overrun ({new}) is done", end)
    x = d.sql("SELECT samples, overruns FROM repetition WHERE run_id = ?", (new,))
    t.check(x == [{"samples": whole, "overruns": 0}], "whole, without an overrun", x)


wb.Test("daemon-stall", limit_s=90).run(body)
