#!/usr/bin/python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Issue 12: the disk fills during a repetition. The daemon's state folder
is a small tmpfs of the test's (root only, else skipped, 77). A first run
of one repetition creates the database and tells how much room a
repetition's trace takes; a filler file then takes all the room but that
trace's and a fraction (the seed's, WB_SEED) of another, so that a run of
three repetitions runs out of space in its second. The daemon fails that
repetition, and the run, saying "No space left on device" (run.state,
run.get, its log); the first repetition's trace reads back closed and
whole, the second's up to its last whole block (cut short, never a
damaged block), each with its row, frames and SHA-256 as the file has
them, and no file without a row; PRAGMA integrity_check says ok; status
answers. With the filler deleted, a new run is done, its traces whole.
"""

import os
import subprocess

import wbclient as wb

SIZE_MB = 16


def fill(path, nbytes):
    """A file of nbytes (rounded down to pages) that takes room on the
    tmpfs: written, not sparse."""
    block = b"\0" * (1 << 16)
    with open(path, "wb") as f:
        left = nbytes - nbytes % 4096
        while left > 0:
            left -= f.write(block[:min(left, len(block))])
        f.flush()
        os.fsync(f.fileno())


def allocated_beyond(path):
    """Bytes the filesystem holds for the file past its last page."""
    st = os.stat(path)
    return st.st_blocks * 512 - -(-st.st_size // 4096) * 4096


def free_bytes(path):
    s = os.statvfs(path)
    return s.f_bavail * s.f_frsize


def body(t):
    if os.geteuid() != 0:
        t.skip("mounting a tmpfs needs root")
    folder = os.path.join(t.tmp, "disk")
    state = os.path.join(folder, "state")
    os.makedirs(state)
    p = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={SIZE_MB}m", "tmpfs", state],
                       capture_output=True, text=True)
    if p.returncode != 0:
        t.skip(f"cannot mount a tmpfs: {p.stderr.strip()}")
    d = None
    try:
        d = t.daemon(folder=folder)
        check_full_disk(t, d)
    finally:
        if d and d.running():
            t.check(d.stop() == 0, f"{d.name} ends with status 0 on SIGTERM")
        if subprocess.run(["umount", state]).returncode != 0:
            subprocess.run(["umount", "-l", state])


def check_full_disk(t, d):
    whole = wb.planned_frames()
    c = d.client(timeout_s=20)
    c.subscribe(live=False)

    # A first run: the database made, and a repetition's size on disk.
    first = c.result("run.start", wb.run_params(reps=1))["runs"][0]
    end = c.wait_run_end(first, 40)
    if not t.check(end["state"] == "done", "a first run, with room, is done", end):
        raise wb.Fatal("no first run")
    trace = d.trace_path(d.sql("SELECT trace_path FROM repetition WHERE run_id = ?",
                               (first,))[0]["trace_path"])
    rep_bytes = os.stat(trace).st_blocks * 512
    t.check(allocated_beyond(trace) == 0, "a closed trace holds no room beyond its end",
            allocated_beyond(trace))
    t.note(f"a repetition of {whole} frames takes {rep_bytes} bytes on the tmpfs")

    # All the room taken but a repetition's and a part of the next: what
    # the database adds in between (a run's row, a repetition's) and the
    # writer's reserve (lib/trace.h: room for a block beyond the one it
    # writes) are well within the 40 % of a trace left at the least.
    part = t.rng.uniform(0.4, 0.8)
    leave = int(rep_bytes * (1 + part))
    filler = os.path.join(d.state, "filler")
    fill(filler, free_bytes(d.state) - leave)
    t.note(f"filler: {os.path.getsize(filler)} bytes; {free_bytes(d.state)} bytes left: "
           f"a repetition and {100 * part:.0f} % of one")

    run = c.result("run.start", wb.run_params(reps=3))["runs"][0]
    end = c.wait_run_end(run, 60)
    t.note(f"run {run}: {end}")
    reason = end.get("reason") or ""
    t.check(end["state"] == "failed" and "no space left" in reason.lower(),
            "the run fails, saying there is no space left", end)
    t.check(reason.startswith("repetition 2:"), "in its second repetition", reason)
    # It keeps serving, and says the same everywhere.
    g = wb.check_failed_quietly(t, c, run, reason)
    t.check("no space left" in d.log().lower(), "the daemon's log says so")

    # What was kept: repetition 1 whole, repetition 2 to its last block.
    reps = {x["rep"]: x for x in g["repetitions"]}
    t.check(sorted(reps) == [1, 2], "repetitions 1 and 2 have rows", sorted(reps))
    for k, x in sorted(reps.items()):
        path = d.trace_path(x["trace_path"])
        if not t.check(os.path.isfile(path), f"repetition {k}'s trace is there", path):
            continue
        tr = wb.read_trace(path)
        t.note(f"repetition {k}: {tr['frames']} frames in {tr['blocks']} blocks, "
               f"{tr['file_bytes']} bytes, {tr['tail']}")
        t.check(tr["frames"] == x["samples"] and tr["sha256"] == x["sha256"],
                f"repetition {k}'s trace reads back, its frames and SHA-256 the row's",
                ((tr["frames"], tr["sha256"][:12]), (x["samples"], x["sha256"][:12])))
        if k == 1:
            t.check(tr["closed"] and tr["frames"] == whole,
                    "repetition 1: closed and whole", (tr["tail"], tr["frames"]))
        else:
            t.check(tr["tail"] == "open" and tr["valid_bytes"] == tr["file_bytes"],
                    "repetition 2: cut short after its last whole block, nothing after it",
                    (tr["tail"], tr["valid_bytes"], tr["file_bytes"]))
            t.check(0 < tr["frames"] < whole, "with part of its frames", tr["frames"])
            t.check(allocated_beyond(path) == 0, "and no room held beyond its end",
                    allocated_beyond(path))
    bad = wb.store_problems(d)
    t.check(bad == [], "integrity_check ok; every row has its file and every file its row",
            bad)

    # Room again: a new run is done.
    os.unlink(filler)
    new = c.result("run.start", wb.run_params(reps=2, freq_hz=18))["runs"][0]
    end = c.wait_run_end(new, 60)
    t.check(end["state"] == "done", f"with the filler deleted, a new run ({new}) is done", end)
    n = d.sql("SELECT count(*) AS n FROM repetition WHERE run_id = ? AND samples = ?",
              (new, whole))[0]["n"]
    t.check(n == 2, "with its two whole repetitions", n)
    bad = wb.store_problems(d)
    t.check(bad == [], "and the database and the traces still agree", bad)


wb.Test("daemon-diskfull", limit_s=100).run(body)
