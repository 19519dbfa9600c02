#!/usr/bin/python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Issue 10, done when: malformed, oversized and wrong-typed requests get
the right JSON-RPC errors while a run goes on without a lost frame.

While a run of four repetitions records (and a subscriber with the live
view takes its notifications on the same connection), one connection
sends lines that are not JSON (-32700: cut short, trailing text, bad
UTF-8, a NUL byte, numbers no double holds), JSON that is no request
(-32600), unknown methods (-32601, a notification of one unanswered), the
methods' params with a member of the wrong type or out of range (-32602,
data.field naming it), batches mixing all of these, and valid requests cut
into pieces or packed together; others send a line of exactly the most
bytes (answered) and longer ones up to 10 MB (-32004, then closed), in
pieces; a batch of a thousand (-32600: the limit is 100). Each
answer is checked: jsonrpc, id, code, message, data.field and a reason.
Then the run must be done, every repetition with no overrun and its trace
holding exactly the frames planned. The cases are drawn from the seed
(WB_SEED).
"""

import json
import threading
import time

import wbclient as wb

ANY = object()


def body(t):
    rng = t.rng
    d = t.daemon(speed=4)
    c = d.client(timeout_s=10)
    c.subscribe(live=True, rate_hz=100)
    reps = 4
    run = c.result("run.start", wb.run_params(reps=reps))["runs"][0]
    c.wait_note(lambda m, p: m == "live" and p["run"] == run, 10, "a live block")

    counts = {}

    def answer_ok(a, code, id=None, field=ANY, what=""):
        """Whether answer a is the error code (0: a result) for id; why not."""
        if not isinstance(a, dict):
            return False, f"not an object: {a}"
        if a.get("jsonrpc") != "2.0" or set(a) != {"jsonrpc", "id", "error" if code else
                                                    "result"}:
            return False, f"not a JSON-RPC 2.0 answer: {a}"
        if a["id"] != id or type(a["id"]) is not type(id):
            return False, f"id {a['id']!r}, expected {id!r}: {a}"
        if code == 0:
            return True, None
        e = a["error"]
        data = e.get("data") or {}
        if e.get("code") != code:
            return False, f"code {e.get('code')}, expected {code}: {a}"
        if e.get("message") != wb.MESSAGES[code]:
            return False, f"message {e.get('message')!r}: {a}"
        if not isinstance(data.get("reason"), str) or not data["reason"]:
            return False, f"no reason: {a}"
        if field is not ANY and data.get("field") != field:
            return False, f"data.field {data.get('field')!r}, expected {field!r}: {a}"
        return True, None

    def expect(raw, code, id=None, field=ANY, what=None, conn=None):
        """Sends raw (bytes, a line) and checks the one answer."""
        conn = conn or c
        conn.send_raw(raw)
        a = conn.answer()
        ok, why = answer_ok(a, code, id, field)
        counts[code] = counts.get(code, 0) + 1
        return t.check(ok, what or f"{raw[:80]!r}: {code}", why)

    def line(obj):
        return json.dumps(obj, separators=(",", ":")).encode() + b"\n"

    status_req = {"jsonrpc": "2.0", "method": "status", "id": 1}

    # ---- -32700: not JSON -------------------------------------------------
    valid = line(status_req)[:-1]
    for k in sorted(rng.sample(range(1, len(valid)), 4)):
        expect(valid[:k] + b"\n", wb.PARSE_ERROR, what=f"a request cut at byte {k}: -32700")
    for k in sorted(rng.sample(range(0, len(valid) + 1), 3)):
        expect(valid[:k] + b"\0" + valid[k:] + b"\n", wb.PARSE_ERROR,
               what=f"a NUL byte at {k}: -32700")
    for raw in [b"\n", b"not json\n", b"{'jsonrpc':'2.0'}\n", valid + b" x\n", valid + b"}\n",
                b"\xef\xbb\xbf" + valid + b"\n",
                b'{"jsonrpc":"2.0","method":"st\xffatus","id":1}\n',
                b'{"jsonrpc":"2.0","method":"\xc0\xafstatus","id":1}\n',
                b'{"jsonrpc":"2.0","method":"\xed\xa0\x80","id":1}\n',
                b'{"jsonrpc":"2.0","method":"status","id":18446744073709551616}\n',
                b'{"jsonrpc":"2.0","method":"run.get","params":{"run":1e400},"id":1}\n',
                b'{"jsonrpc":"2.0","method":"run.get","params":{"run":9223372036854775808},'
                b'"id":1}\n',
                b'{"jsonrpc":"2.0","method":"status","id":NaN}\n', b"[1,2\n"]:
        expect(raw, wb.PARSE_ERROR)

    # ---- -32600: JSON, but no request -------------------------------------
    deep = 33
    nested = b'{"jsonrpc":"2.0","method":"status","params":{"a":' + b"[" * (deep - 2) + \
        b"]" * (deep - 2) + b'},"id":1}\n'
    for raw, id, field in [
            (b'{"foo":"boo"}\n', None, ANY),
            (b'{"jsonrpc":"1.0","method":"status","id":2}\n', 2, "jsonrpc"),
            (b'{"method":"status","id":3}\n', 3, "jsonrpc"),
            (b'{"jsonrpc":"2.0","id":4}\n', 4, "method"),
            (b'{"jsonrpc":"2.0","method":7,"id":5}\n', 5, "method"),
            (b'{"jsonrpc":"2.0","method":"status","id":6,"extra":1}\n', 6, "extra"),
            (b'{"jsonrpc":"2.0","method":"status","params":5,"id":7}\n', 7, "params"),
            (b'{"jsonrpc":"2.0","method":"status","id":{"a":1}}\n', None, "id"),
            (b'{"jsonrpc":"2.0","method":"status","id":1,"id":2}\n', None, ANY),
            (b"[]\n", None, ANY), (b"5\n", None, ANY), (b'"status"\n', None, ANY),
            (b"null\n", None, ANY), (nested, None, ANY),
            (line([status_req] * 101), None, ANY)]:
        expect(raw, wb.INVALID_REQUEST, id, field, f"{raw[:60]!r}: -32600, id {id!r}")

    # ---- -32601: no such method, with ids of each kind ----------------------
    names = ["run.explode", "Status", "status ", "", "run.start.now", "rpc.discover",
             "run", "subscribe\u0000", "r\u00e9sultats"]
    for name in rng.sample(names, 6):
        id = rng.choice([rng.randrange(1, 1 << 53), -rng.randrange(1, 1000), "x-" + name,
                         "nul\u0000in an id", None, 0.5])
        expect(line({"jsonrpc": "2.0", "method": name, "id": id}), wb.METHOD_NOT_FOUND, id,
               "method", f"method {name!r}, id {id!r}: -32601")
    # A notification of one is not answered: the next answer is the status's.
    c.send_raw(line({"jsonrpc": "2.0", "method": "run.explode"}))
    expect(line(status_req), 0, 1, what="a notification of an unknown method gets no answer")

    # ---- -32602: params of the wrong type or out of range --------------------
    base = wb.run_params(reps=1)
    bad_start = [
        ("wing", [5, True, ["Wing8235"], {"a": 1}, "Wing", "Wing99", "Wing8235\u0000"], "wing"),
        ("veins_mm", ["0.5,0.8", 0.5, [0.5], [0.5, 0.8, 1.0], {"in": 0.5}, [0.5, -0.8],
                      [0, 0.8]], "veins_mm"),
        ("veins_mm", [[0.5, "0.8"], [0.5, None], [0.5, [0.8]]], "veins_mm[1]"),
        ("freq_hz", ["20", True, None, {"hz": 20}, [], -20, 0], "freq_hz"),
        ("freq_hz", [[20, "25"], [20, 0], [20, None], [20, [25]]], "freq_hz[1]"),
        ("amplitude_deg", ["45", None, [45], 0, 180, -3], "amplitude_deg"),
        ("k", ["1.282", False, [1.2], 0.5, None], "k"),
        ("reps", [2.5, "3", True, 1.0, 0, 1001, -1], "reps"),
        ("tare_s", ["0.5", [0.5], 0, -1, 61], "tare_s"),
        ("settle_s", ["3", True, -0.1, 601], "settle_s"),
        ("measure_s", [{"s": 1}, 0, 3601], "measure_s"),
        ("operator", [5, ["me"], True, "", "x" * 129, "a\nb"], "operator"),
        ("rig", ["/etc/shadow"], "rig"),
        ("wing_mass_g", ["1.5", 0, -1], "wing_mass_g"),
    ]
    cases = []
    for member, values, field in bad_start:
        for v in rng.sample(values, min(3, len(values))):
            p = dict(base)
            p[member] = v
            cases.append(("run.start", p, field))
    for member in rng.sample(["wing", "veins_mm", "freq_hz", "amplitude_deg", "k"], 2):
        p = dict(base)
        del p[member]
        cases.append(("run.start", p, member))
    cases += [("run.get", {"run": v}, "run") for v in rng.sample(["1", 1.0, 0, -1, True, [1],
                                                                  None, 1e300], 4)]
    cases += [("run.get", {}, "run"), ("run.get", {"run": run, "x": 1}, "x"),
              ("run.stop", {"run": "1"}, "run"), ("run.stop", {"run": 0}, "run"),
              ("subscribe", {"live": "yes"}, "live"), ("subscribe", {"rate_hz": "fast"},
                                                        "rate_hz"),
              ("subscribe", {"rate_hz": 0}, "rate_hz"), ("subscribe", {"rate_hz": 101},
                                                          "rate_hz"),
              ("subscribe", {"other": 1}, "other"), ("status", {"verbose": True}, "verbose"),
              ("status", ["x"], "params"), ("run.start", [base], "params")]
    rng.shuffle(cases)
    for i, (method, params, field) in enumerate(cases):
        id = 1000 + i
        expect(line({"jsonrpc": "2.0", "method": method, "params": params, "id": id}),
               wb.INVALID_PARAMS, id, field,
               f"{method} {json.dumps(params)[:70]}: -32602 naming {field}")
    # None of them queued a run.
    st = c.result("status")
    t.check(st["queue"] == [] and st["run"]["id"] == run, "none of them queued a run",
            st["queue"])

    # ---- batches ------------------------------------------------------------
    elems = [
        ({"jsonrpc": "2.0", "method": "status", "id": "s"}, (0, "s", ANY)),
        ({"jsonrpc": "2.0", "method": "status"}, None),
        ({"jsonrpc": "2.0", "method": "nope", "id": "u"}, (wb.METHOD_NOT_FOUND, "u", "method")),
        ({"jsonrpc": "2.0", "method": "nope"}, None),
        ({"foo": "boo"}, (wb.INVALID_REQUEST, None, ANY)),
        ({"jsonrpc": "2.0", "method": "run.get", "params": {"run": "x"}, "id": "g"},
         (wb.INVALID_PARAMS, "g", "run")),
        ({"jsonrpc": "2.0", "method": "run.get", "params": {"run": run}, "id": "r"},
         (0, "r", ANY)),
        ({"jsonrpc": "2.0", "method": "run.get", "params": {"run": run + 50}, "id": "n"},
         (wb.NO_SUCH_RUN, "n", ANY)),
        (1, (wb.INVALID_REQUEST, None, ANY)),
        ([status_req], (wb.INVALID_REQUEST, None, ANY)),
    ]
    for b in range(3):
        batch = rng.sample(elems, rng.randrange(3, len(elems) + 1))
        c.send_raw(line([x for x, _ in batch]))
        a = c.answer()
        want = [w for _, w in batch if w is not None]
        ok = isinstance(a, list) and len(a) == len(want)
        why = None if ok else f"{len(a) if isinstance(a, list) else a} answers, expected " \
                              f"{len(want)}"
        for x, (code, id, field) in zip(a if ok else [], want):
            good, why1 = answer_ok(x, code, id, field)
            ok, why = ok and good, why or why1
        kinds = ", ".join(str(w[1]) if w else "notification" for _, w in batch)
        t.check(ok, f"a batch of {len(batch)} ({kinds}): its answers in order, in one array",
                why)
    c.send_raw(line([{"jsonrpc": "2.0", "method": "status"}] * 3))
    expect(line(status_req), 0, 1, what="a batch of notifications only gets no line")
    c.send_raw(line([status_req] * 100))
    a = c.answer()
    t.check(isinstance(a, list) and len(a) == 100 and all(answer_ok(x, 0, 1)[0] for x in a),
            "a batch of 100 is answered whole")
    # A thousand in one line (within the line limit): beyond the batch
    # limit (100), one -32600 for the line, nothing of it done.
    thousand = line([{"jsonrpc": "2.0", "method": "status", "id": i} for i in range(1000)])
    t.check(len(thousand) < wb.LINE_MAX, f"a batch of 1000 is a line of {len(thousand)} bytes")
    c.send_raw(thousand)
    a = c.answer()
    ok, why = answer_ok(a, wb.INVALID_REQUEST, None)
    t.check(ok and "100" in a["error"].get("data", {}).get("reason", json.dumps(a)),
            "a batch of 1000: one -32600 for the line, saying the limit", a if ok else why)
    counts[wb.INVALID_REQUEST] = counts.get(wb.INVALID_REQUEST, 0) + 1

    # ---- valid requests in pieces, and packed together ------------------------
    raw = line({"jsonrpc": "2.0", "method": "run.get", "params": {"run": run}, "id": "pieces"})
    cuts = sorted(rng.sample(range(1, len(raw)), 6))
    for a_, b_ in zip([0] + cuts, cuts + [len(raw)]):
        c.send_raw(raw[a_:b_])
        time.sleep(0.005)
    t.check(answer_ok(c.answer(), 0, "pieces")[0], "a request sent in seven pieces is answered")
    ids = list(range(500, 500 + rng.randrange(5, 20)))
    c.send_raw(b"".join(line({"jsonrpc": "2.0", "method": "status", "id": i}) for i in ids))
    got = [c.answer().get("id") for _ in ids]
    t.check(got == ids, f"{len(ids)} requests in one write: answered in order", got)
    expect(line(status_req)[:-1] + b"\r\n", 0, 1, what="\\r\\n ends a line too")

    # ---- the line limit --------------------------------------------------------
    def padded(n):
        """A status request padded with spaces to n bytes, its \\n included."""
        r = line(status_req)[:-1]
        return r + b" " * (n - len(r) - 1) + b"\n"

    def in_pieces(conn, raw):
        k = 0
        while k < len(raw):
            step = rng.randrange(1, 20000)
            if not conn.send_raw(raw[k:k + step]):
                return False
            k += step
        return True

    c2 = d.client()
    in_pieces(c2, padded(wb.LINE_MAX))
    t.check(answer_ok(c2.answer(), 0, 1)[0], f"a line of {wb.LINE_MAX} bytes is answered")
    expect(line(status_req), 0, 1, what="and the connection goes on", conn=c2)
    for n, newline in [(wb.LINE_MAX + 1, True), (rng.randrange(70000, 300000), True),
                       (rng.randrange(70000, 300000), False), (10 << 20, True)]:
        c3 = d.client()
        raw = padded(n) if newline else padded(n)[:-1]
        in_pieces(c3, raw)
        a = c3.answer()
        ok, why = answer_ok(a, wb.LINE_TOO_LONG, None)
        t.check(ok, f"a line of {n} bytes{'' if newline else ' without its end'}: -32004", why)
        eof = c3.read_line(5) is None
        t.check(eof, "and the daemon closes that connection")
        counts[wb.LINE_TOO_LONG] = counts.get(wb.LINE_TOO_LONG, 0) + 1
    expect(line(status_req), 0, 1, what="the other connections go on", conn=c2)

    # The run went on all the while: still recording, no overrun so far.
    st = c.result("status")
    t.note(f"after the hostile requests: {st['run']}")
    if not t.check(st["run"] is not None and st["run"]["id"] == run and
                   st["run"]["overruns"] == 0,
                   "the run is still recording, with no overrun (the requests came while it "
                   "ran)", st["run"]):
        raise wb.Fatal("the run ended before the hostile requests were over: a longer run")
    t.note("answers checked: " + ", ".join(f"{k}: {v}" for k, v in sorted(counts.items())))

    # ---- and until the run ends: mutated requests as fast as they are answered
    # (bytes replaced, never a "\n"; no mutation of status, run.get or subscribe
    # reaches a method that changes anything), each line followed by a
    # status whose answer closes what it got: at most one answer, well formed.
    fuzz = {"lines": 0, "bad": [], "error": None}
    bases = [line(x)[:-1] for x in (
        status_req, {"jsonrpc": "2.0", "method": "run.get", "params": {"run": run}, "id": 7},
        {"jsonrpc": "2.0", "method": "subscribe", "params": {"live": False, "rate_hz": 5},
         "id": "s"}, [status_req, {"jsonrpc": "2.0", "method": "run.get",
                                   "params": {"run": 1}}])]
    frng = wb.random.Random(rng.randrange(1 << 30))
    stop = threading.Event()

    def hammer():
        h = d.client(timeout_s=10)
        try:
            while not stop.is_set():
                b = bytearray(frng.choice(bases))
                for _ in range(frng.randrange(1, 4)):
                    b[frng.randrange(len(b))] = frng.choice(b'{}[]",:0\\\x00 \xff\x80ae1-.')
                sentinel = f"end-{fuzz['lines']}"
                h.send_raw(bytes(b) + b"\n" + line({"jsonrpc": "2.0", "method": "status",
                                                    "id": sentinel}))
                got = []
                while True:
                    a = h.answer()
                    if isinstance(a, dict) and a.get("id") == sentinel:
                        break
                    got.append(a)
                fuzz["lines"] += 1
                time.sleep(0.0005)  # a neighbour to the other tests, not a flood
                for a in got:
                    items = a if isinstance(a, list) else [a]
                    if len(got) > 1 or not items or not all(
                            isinstance(x, dict) and x.get("jsonrpc") == "2.0" and "id" in x
                            and (("result" in x) != ("error" in x)) for x in items):
                        fuzz["bad"].append((bytes(b), got))
        except Exception as e:  # reported by the main thread
            fuzz["error"] = f"{type(e).__name__}: {e}"

    th = threading.Thread(target=hammer, daemon=True)
    th.start()

    # ---- the run, whole ----------------------------------------------------------
    end = c.wait_run_end(run, 40)
    stop.set()
    th.join(15)
    t.check(fuzz["error"] is None and not th.is_alive(), "the mutated requests' connection "
            "went on to the end", fuzz["error"])
    t.check(fuzz["lines"] > 50 and not fuzz["bad"],
            f"{fuzz['lines']} mutated lines, each answered once at most, well formed",
            fuzz["bad"][:3])
    t.check(end["state"] == "done", f"run {run} is done", end)
    prog = c.seen_of("rep.progress", run)
    t.check(prog and all(p["overruns"] == 0 for p in prog),
            f"no overrun in any of {len(prog)} rep.progress", [p["overruns"] for p in prog][-5:])
    t.check(all(1 <= p["rep"] <= p["reps"] == reps for p in prog),
            "every rep.progress names a repetition of the run, 1 to reps",
            sorted({(p["rep"], p["phase"]) for p in prog}))
    t.check(any(p["rep"] == reps and p["phase"] == "analyse" for p in prog),
            "the analysis is reported as the last repetition's phase",
            sorted({(p["rep"], p["phase"]) for p in prog}))
    live = c.seen_of("live", run)
    t.check(len(live) >= 10 and {p["rep"] for p in live} == set(range(1, reps + 1)),
            f"{len(live)} live blocks came, of every repetition")
    t.check([x["id"] for x in d.sql("SELECT id FROM run")] == [run],
            "no request of them all made or changed another run in the database")
    rows = d.sql("SELECT * FROM repetition WHERE run_id = ? ORDER BY rep", (run,))
    whole = wb.planned_frames()
    t.check([x["rep"] for x in rows] == list(range(1, reps + 1)), f"{reps} repetitions recorded")
    for x in rows:
        tr = wb.read_trace(d.trace_path(x["trace_path"]))
        t.check(x["overruns"] == 0 and x["samples"] == whole and tr["closed"] and
                tr["frames"] == whole,
                f"repetition {x['rep']}: no overrun, its trace closed with exactly the "
                f"{whole} frames planned",
                {"overruns": x["overruns"], "samples": x["samples"], "frames": tr["frames"],
                 "closed": tr["closed"]})
    t.check(d.running() and "wingbenchd:" in d.log(), "the daemon is still there")


wb.Test("daemon-protocol", limit_s=100).run(body)
