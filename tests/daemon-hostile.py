#!/usr/bin/python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Issue 12, done when: hostile clients neither stall the daemon nor keep
their slots, and the run they come during loses no frame.

While a run of several repetitions records, with a well-behaved
subscriber (the live view) and a client polling status on their own
threads, the daemon faces at once:
  - a subscriber (live, rate 100) that never reads and fills its
    connection with answers it never takes: its notifications are dropped
    and counted (status), and it is closed once it has taken nothing for
    the time-out (schemas/protocol.md, Limits and time-outs);
  - a client that is being closed (a line too long) and never reads its
    -32004 behind a full queue: closed at the same time-out;
  - a client that lets 4 MiB of answers pile up: closed at once;
  - a client that sends half a line and stalls: told -32700 and closed
    at the time-out, and one that sends half a line and goes;
  - clients that go mid-request, before their answers; one that shuts
    its side after its requests still gets all their answers;
  - fifty clients at once, all served; the connections up to the limit
    served, the one beyond it told -32005 and closed; a slot freed is
    taken again.
Then: every repetition has overruns 0 and the planned frames, its trace
closed with exactly those; the status poller was answered within a few
seconds throughout; the subscriber saw rep.progress and live of every
repetition and nothing dropped; the daemon's log says what it did to
each hostile client.
"""

import re
import socket
import threading
import time

import wbclient as wb

CLIENTS_MAX, TOO_MANY_CLIENTS = wb.CLIENTS_MAX, wb.TOO_MANY_CLIENTS
CLIENT_TIMEOUT_S = 30   # WBD_CLIENT_TIMEOUT_S: half a line, or output untaken
ANSWER_QUEUE_MAX = 4 << 20
REPS = 8
STATUS = {"jsonrpc": "2.0", "method": "status", "id": 1}


def line(obj):
    return wb.json.dumps(obj).encode() + b"\n"


def batch(n=100):
    """One line of n status requests: an answer of ~50 KB."""
    return line([dict(STATUS, id=i) for i in range(n)])


def fill(conn, nbytes):
    """Sends batches of status requests until their answers (~460 bytes
    each) come to about nbytes, never read. False when the daemon closed
    the connection."""
    for _ in range(nbytes // (100 * 460) + 1):
        if not conn.send_raw(batch()):
            return False
    return True


def drain(conn, timeout_s=10):
    """Reads a connection to its end: the bytes it held, or None when it
    does not end within timeout_s."""
    got = len(conn.buf)
    conn.sock.settimeout(timeout_s)
    try:
        while True:
            chunk = conn.sock.recv(1 << 16)
            if not chunk:
                return got
            got += len(chunk)
    except socket.timeout:
        return None
    except ConnectionResetError:
        return got


def clients_now(c):
    return c.result("status")["clients"]


def body(t):
    d = t.daemon()
    c = d.client(timeout_s=15)
    planned = wb.planned_frames()

    # ---- the well-behaved: a subscriber and a status poller, each on a thread
    w = d.client(timeout_s=15)
    w.subscribe(live=True, rate_hz=25)
    first_live = threading.Event()
    run_box = {}
    w_out = {"error": None, "end": None}

    def subscriber():
        try:
            deadline = time.monotonic() + 80
            while time.monotonic() < deadline:
                m = w.read_msg(20)
                if m is None:
                    raise wb.Fatal("the daemon closed the subscriber's connection")
                if m.get("method") == "live":
                    first_live.set()
                p = m.get("params") or {}
                if (m.get("method") == "run.state" and p.get("run") == run_box.get("run")
                        and p.get("state") in wb.END_STATES):
                    w_out["end"] = p
                    return
        except Exception as e:  # reported by the main thread
            w_out["error"] = f"{type(e).__name__}: {e}"

    s = d.client(timeout_s=15)
    poll = {"n": 0, "worst_s": 0.0, "error": None}
    stop_poll = threading.Event()

    def poller():
        try:
            while not stop_poll.is_set():
                t0 = time.monotonic()
                s.result("status")
                dt = time.monotonic() - t0
                poll["n"] += 1
                poll["worst_s"] = max(poll["worst_s"], dt)
                time.sleep(0.2)
        except Exception as e:
            poll["error"] = f"{type(e).__name__}: {e}"

    tw = threading.Thread(target=subscriber, daemon=True)
    tp = threading.Thread(target=poller, daemon=True)
    tw.start()
    tp.start()
    run = c.result("run.start", wb.run_params(reps=REPS))["runs"][0]
    run_box["run"] = run
    if not first_live.wait(20):
        raise wb.Fatal("no live block within 20 s of run.start")
    base = clients_now(c)  # c, w, s
    t.check(base == 3, "three clients before the hostile ones", base)

    # ---- those that never read ------------------------------------------------
    hostile_at = time.monotonic()
    never = d.client()
    never.send(dict(STATUS, method="subscribe", params={"live": True, "rate_hz": 100}))
    t.check(fill(never, 1600 << 10), "a subscriber that never reads sent requests for "
            "1.6 MB of answers (it reads none)")
    closing = d.client()
    fill(closing, 600 << 10)
    closing.send_raw(b" " * (wb.LINE_MAX + 100))
    t.note("a client sent 600 KB of requests and a line too long, and reads nothing")
    flood = d.client()
    flooded = fill(flood, ANSWER_QUEUE_MAX + (2 << 20))
    t.note(f"a client asked for more than {ANSWER_QUEUE_MAX >> 20} MiB of answers "
           f"(its last send {'went' if flooded else 'was refused: closed'})")

    # ---- half a line: one stays, one goes -------------------------------------------
    half = d.client()
    half.send_raw(line(STATUS)[:20])
    half_gone = d.client()
    half_gone.send_raw(line(STATUS)[:25])
    half_gone.close()

    # ---- mid-request: gone before the answer ---------------------------------------
    for k in range(3):
        m = d.client()
        m.send_raw(line(dict(STATUS, id=k)))
        m.close()
    m = d.client()
    fill(m, 400 << 10)       # its answers wait in the daemon: the socket is full
    m.send_raw(line({"jsonrpc": "2.0", "method": "run.get", "params": {"run": run}, "id": 9}))
    m.close()

    # One that sends its requests and shuts its side (as `socat -t` does),
    # still reading: it gets every answer, more than its socket holds.
    hc = d.client()
    hc.send_raw(batch() * 10)
    hc.sock.shutdown(socket.SHUT_WR)
    time.sleep(1)  # the daemon sees the end of its requests before it reads
    got = []
    try:
        while True:
            a = hc.read_msg(10)
            if a is None:
                break
            got.append(a)
    except (wb.Timeout, wb.Fatal) as e:
        got.append(str(e))
    t.check(len(got) == 10 and all(isinstance(a, list) and len(a) == 100 for a in got),
            "a client that shuts its side after ten batches of requests gets all their "
            "answers, then the end", [str(a)[:80] for a in got if not isinstance(a, list)])
    hc.close()

    # The flood and the ones that went leave; the daemon still answers.
    want = base + 3  # never, closing, half
    deadline = time.monotonic() + 15
    while clients_now(c) != want and time.monotonic() < deadline:
        time.sleep(0.1)
    t.check(clients_now(c) == want, f"the flooder and those gone have left: {want} clients "
            "(the well-behaved three, the two that never read, the half line)",
            clients_now(c))
    st = c.result("status")
    dropped_early = st["notifications_dropped"]
    t.check(st["run"] and st["run"]["id"] == run and st["run"]["overruns"] == 0,
            "the run goes on, no overrun", st["run"])

    # ---- fifty at once -------------------------------------------------------------
    fifty = [None] * 50
    answers = [None] * 50
    retries = [0] * 50
    go = threading.Barrier(50)

    def one(i):
        try:
            go.wait(10)
            while True:
                try:
                    cl = wb.Client(d.sock, 15)
                    break
                except BlockingIOError:
                    # The listen backlog is full: a connect with a
                    # time-out is refused at once where lib/client.c's
                    # (blocking) waits its turn; waited for here.
                    retries[i] += 1
                    time.sleep(0.05)
            fifty[i] = cl
            answers[i] = cl.result("status")
        except Exception as e:
            answers[i] = f"{type(e).__name__}: {e}"

    t0 = time.monotonic()
    ths = [threading.Thread(target=one, args=(i,), daemon=True) for i in range(50)]
    for x in ths:
        x.start()
    for x in ths:
        x.join(30)
    served = sum(isinstance(a, dict) for a in answers)
    t.check(served == 50, f"fifty clients at once: all served ({time.monotonic() - t0:.1f} s, "
            f"{sum(retries)} connects again after EAGAIN)",
            [a for a in answers if not isinstance(a, dict)][:3])

    # Up to the limit, then one beyond.
    n = clients_now(c)
    extra = []
    for _ in range(CLIENTS_MAX - n):
        e = wb.Client(d.sock, 15)
        extra.append(e)
        e.result("status")
    n = clients_now(c)
    t.check(n == CLIENTS_MAX, f"{CLIENTS_MAX} clients, each served", n)
    beyond = wb.Client(d.sock, 15)
    a = beyond.read_msg(10)
    err = (a or {}).get("error") or {}
    t.check(a is not None and a.get("id", 0) is None and err.get("code") == TOO_MANY_CLIENTS
            and err.get("message") == "Too many clients" and
            (err.get("data") or {}).get("reason"),
            f"client {CLIENTS_MAX + 1}: -32005, id null, with a reason", a)
    t.check(beyond.read_line(10) is None, "and it is closed")
    beyond.close()
    for cl in extra + [x for x in fifty if x]:
        cl.close()
    deadline = time.monotonic() + 15
    while clients_now(c) != want and time.monotonic() < deadline:
        time.sleep(0.1)
    again = wb.Client(d.sock, 15)
    t.check(again.result("status")["clients"] == want + 1,
            "their slots freed, a new connection is served")
    again.close()

    # ---- the run, whole ------------------------------------------------------------
    tw.join(60)
    stop_poll.set()
    tp.join(20)
    t.check(w_out["error"] is None and w_out["end"] is not None,
            "the subscriber followed the run to its end", w_out["error"])
    t.check(w_out["end"] and w_out["end"]["state"] == "done", f"run {run} is done", w_out)
    t.check(poll["error"] is None and poll["n"] > 10 and poll["worst_s"] < 5,
            f"{poll['n']} status calls answered throughout, the slowest in "
            f"{poll['worst_s']:.2f} s", poll["error"])
    prog = w.seen_of("rep.progress", run)
    live = w.seen_of("live", run)
    t.check({p["rep"] for p in prog} == set(range(1, REPS + 1)) and
            all(p["overruns"] == 0 for p in prog),
            f"the subscriber saw rep.progress of every repetition ({len(prog)}), no overrun")
    t.check({p["rep"] for p in live} == set(range(1, REPS + 1)),
            f"the subscriber saw live blocks of every repetition ({len(live)})")
    t.check(not w.seen_of("dropped"), "the subscriber lost nothing", w.seen_of("dropped"))
    rows = d.sql("SELECT * FROM repetition WHERE run_id = ? ORDER BY rep", (run,))
    t.check([x["rep"] for x in rows] == list(range(1, REPS + 1)), f"{REPS} repetitions recorded")
    lost = 0
    for x in rows:
        tr = wb.read_trace(d.trace_path(x["trace_path"]))
        lost += planned - tr["frames"] + x["overruns"]
        t.check(x["overruns"] == 0 and x["samples"] == planned and tr["closed"] and
                tr["frames"] == planned,
                f"repetition {x['rep']}: no overrun, its trace closed with the {planned} "
                "frames planned", {"overruns": x["overruns"], "samples": x["samples"],
                                   "frames": tr["frames"], "closed": tr["closed"]})

    # ---- the stalled ones are closed at the time-out ---------------------------------
    deadline = hostile_at + CLIENT_TIMEOUT_S + 15
    while clients_now(c) > base and time.monotonic() < deadline:
        time.sleep(0.5)
    st = c.result("status")
    t.check(st["clients"] == base, f"within {CLIENT_TIMEOUT_S} s and a little, those that "
            f"never read and the half line are closed ({time.monotonic() - hostile_at:.0f} s "
            "after they came)", st["clients"])
    t.check(st["notifications_dropped"] >= dropped_early > 0,
            f"{st['notifications_dropped']} notifications dropped, counted", dropped_early)
    try:
        a = half.read_msg(5)
    except (wb.Timeout, wb.Fatal) as e:
        a = str(e)
    err = (a or {}).get("error") or {} if isinstance(a, dict) else {}
    reason = (err.get("data") or {}).get("reason") or ""
    t.check(err.get("code") == wb.PARSE_ERROR and a.get("id", 0) is None and
            f"{CLIENT_TIMEOUT_S} s" in reason and "20 bytes" in reason,
            "the half line is told why it is closed: -32700, id null, the time-out and its "
            "bytes named", a)
    for name, conn in (("sent half a line", half), ("never reads", never),
                       ("is closing", closing)):
        # What the socket held, then the end: a line may be cut there
        # (what the daemon had not yet sent when it closed).
        got = drain(conn)
        t.check(got is not None, f"the one that {name} is closed ({got} bytes were waiting)")

    log = d.log()
    hostile = [x for x in log.splitlines() if re.match(r"wingbenchd: client \d+", x) or
               "clients" in x]
    t.note("the daemon's log of them:\n  " + "\n  ".join(hostile))
    for what, pattern, least in [
            ("a subscriber losing notifications", r"notifications are dropped", 1),
            ("the two that never read, closed at the time-out",
             rf"closed: \d+ bytes waiting, none taken for {CLIENT_TIMEOUT_S} s", 2),
            ("the flood, closed", r"closed: \d+ bytes of answers unread", 1),
            ("the half line, closed at the time-out",
             rf"closed: half a line \(20 bytes\) for {CLIENT_TIMEOUT_S} s", 1),
            ("the half line that went", r"gone with half a line \(25 bytes\)", 1),
            ("the one gone before its answers", r"gone before taking \d+ bytes", 1),
            ("the limit reached", rf"refusing connections until one leaves: {CLIENTS_MAX} clients already", 1),
            ("the refusals counted", r"refused 1 connection ", 1)]:
        k = len(re.findall(pattern, log))
        t.check(k >= least, f"the log says so: {what} ({k})", pattern)
    t.note(f"clients tried: {len(d.clients) + 50 + len(extra) + 2}; notifications dropped: "
           f"{st['notifications_dropped']}; frames lost: {lost}")
    t.check(d.running(), "the daemon is still there")


wb.Test("daemon-hostile", limit_s=110).run(body)
