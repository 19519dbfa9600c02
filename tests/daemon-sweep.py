#!/usr/bin/python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Issue 10, done when: a three-frequency sweep. One run.start with three
frequencies (15-25 Hz, drawn from the seed, in no particular order) queues
three runs in that order; they run one after the other, each done, each
one's results and database row at its own frequency, its crank locked
there. A sweep with a bad frequency is refused naming it; a sweep the
queue (64 runs) cannot take is refused and queues nothing.
"""

import wbclient as wb


def body(t):
    rng = t.rng
    # Three frequencies at least 2 Hz apart, in the order drawn.
    while True:
        freqs = [round(rng.uniform(15, 25), 2) for _ in range(3)]
        if all(abs(a - b) >= 2 for i, a in enumerate(freqs) for b in freqs[i + 1:]):
            break
    reps = 2
    params = wb.run_params(freq_hz=freqs, reps=reps, amplitude_deg=45, k=1.282)
    t.note(f"run.start {params}")
    d = t.daemon()
    c = d.client(timeout_s=15)
    c.subscribe(live=False)

    # A frequency the rig cannot resolve (above its Nyquist frequency) or
    # not above 0, anywhere in the sweep: -32602 naming it, and nothing of
    # the sweep queued (each run is checked before any is queued).
    for i in range(3):
        bad = list(freqs)
        bad[i] = rng.choice([-1, 0, 1e6, 1500])
        a = c.call("run.start", wb.run_params(freq_hz=bad, reps=reps))
        e = a.get("error") or {}
        data = e.get("data") or {}
        t.check(e.get("code") == wb.INVALID_PARAMS and data.get("field") == f"freq_hz[{i}]",
                f"a sweep with freq_hz[{i}] = {bad[i]} is -32602 naming freq_hz[{i}]", a)
        st = c.result("status")
        queued = ([st["run"]["id"]] if st["run"] else []) + st["queue"]
        t.check(queued == [], "and nothing was queued", queued)
        for r in queued:
            c.result("run.stop", {"run": r})
            c.wait_run_end(r)
    st = c.result("status")
    t.check(st["queue"] == [] and st["run"] is None, "nothing is left queued", st)

    # The queue takes 64 runs behind the one in progress: a sweep that does
    # not fit is -32003 and queues nothing.
    first = c.result("run.start", wb.run_params(reps=1))["runs"][0]
    k = rng.randrange(40, 61)
    fill = c.result("run.start", wb.run_params(reps=1, freq_hz=[20] * k))["runs"]
    a = c.call("run.start", wb.run_params(reps=1, freq_hz=[20] * (64 - k + 1)))
    t.check((a.get("error") or {}).get("code") == -32003 and
            f"{k} runs of its most 64" in a["error"]["data"]["reason"],
            f"{k} queued: a sweep of {64 - k + 1} more is -32003, saying why", a)
    t.check(c.result("status")["queue"] == fill, "and queues nothing")
    fill += c.result("run.start", wb.run_params(reps=1, freq_hz=[20] * (64 - k)))["runs"]
    a = c.call("run.start", wb.run_params(reps=1))
    t.check((a.get("error") or {}).get("code") == -32003 and
            a["error"]["data"]["reason"] == "the queue holds 64 runs, its most",
            "64 queued: one more is -32003", a)
    st = c.result("status")
    t.check(st["run"]["id"] == first and st["queue"] == fill and len(fill) == 64,
            "status lists the 64, in order", (st["run"]["id"], len(st["queue"])))
    for r in reversed(fill + [first]):
        c.result("run.stop", {"run": r})
    left = d.sql("SELECT count(*) AS n FROM run WHERE state NOT IN ('aborted', 'done')")
    t.check(left[0]["n"] == 0, "all stopped", left)

    runs = c.result("run.start", params)["runs"]
    if not t.check(len(runs) == 3 and runs == sorted(runs) and len(set(runs)) == 3,
                   "run.start of three frequencies answers three runs, in order", runs):
        raise wb.Fatal(f"runs {runs}")
    st = c.result("status")
    t.check(st["run"] is not None and st["run"]["id"] == runs[0] and st["queue"] == runs[1:],
            "status: the first running, the other two queued in order",
            {"run": st["run"], "queue": st["queue"]})
    ends = [c.wait_run_end(r, timeout_s=40) for r in runs]
    t.check([e["state"] for e in ends] == ["done"] * 3, "each run is done", ends)

    # The order they ran in: one at a time, in the order queued, each
    # queued before it runs (the first may start before the others are
    # queued: the sweep is queued a run at a time).
    states = [(p["run"], p["state"]) for p in c.seen_of("run.state") if p["run"] in runs]
    ran = [x for x in states if x[1] != "queued"]
    t.check(ran == [x for r in runs for x in ((r, "running"), (r, "done"))],
            "run.state: each running and done before the next", ran)
    t.check(all(states.index((r, "queued")) < states.index((r, "running")) for r in runs
                if (r, "queued") in states and (r, "running") in states)
            and all((r, "queued") in states for r in runs), "each queued before it runs", states)

    results = {p["run"]: p["results"] for p in c.seen_of("run.results")}
    for r, f in zip(runs, freqs):
        res = results.get(r)
        if not t.check(res is not None, f"run {r} has results"):
            continue
        t.check(res["freq_hz"] == f, f"run {r}: results at {f} Hz", res["freq_hz"])
        t.check(res["samples_per_cycle"] == round(wb.RATE_HZ / f),
                f"run {r}: {round(wb.RATE_HZ / f)} samples a cycle", res["samples_per_cycle"])
        t.check(abs(res["sim_truth"]["crank_hz"] / f - 1) <= 0.005,
                f"run {r}: the crank ran within 0.5 % of {f} Hz", res["sim_truth"]["crank_hz"])
        done = c.seen_of("rep.done", r)
        t.check(len(done) == reps and
                all(abs(p["measured_freq_hz"] / f - 1) <= 0.005 for p in done),
                f"run {r}: {reps} repetitions, each measured within 0.5 % of {f} Hz",
                [p["measured_freq_hz"] for p in done])
        t.check(all(abs(p["freq_hz"] / f - 1) <= 0.005 for p in res["repetitions"]),
                f"run {r}: the analysis finds each repetition within 0.5 % of {f} Hz",
                [p["freq_hz"] for p in res["repetitions"]])
        row = d.sql("SELECT state, freq_hz, source, reps_planned FROM run WHERE id = ?", (r,))
        t.check(row == [{"state": "done", "freq_hz": f, "source": "sim", "reps_planned": reps}],
                f"run {r}: the database has it done at {f} Hz", row)
        an = d.sql("SELECT count(*) AS n FROM analysis WHERE run_id = ?", (r,))
        t.check(an[0]["n"] == 1, f"run {r}: one analysis", an)
    # The lift grows with the frequency (the quasi-steady model: about as
    # its square): the runs are not one another's.
    by_f = sorted((f, results[r]["mean_lift_n"]) for r, f in zip(runs, freqs) if r in results)
    t.check(all(a[1] < b[1] for a, b in zip(by_f, by_f[1:])),
            "the mean lift grows with the frequency", by_f)


wb.Test("daemon-sweep", limit_s=90).run(body)
