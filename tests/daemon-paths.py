#!/usr/bin/python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Issue 12, paths: no path a client sends is ever opened by the daemon.

Hostile strings (../, ../../etc/passwd, /etc/shadow, /tmp/x, paths into
the state folder itself and the daemon's own trace names, NUL bytes,
strings of 4 KiB and 60 KB, format strings, near-miss wing names) go into
every string a request can carry: each parameter of each method (the
number ones included, and as elements of veins_mm and freq_hz), as an
unknown parameter's name, as the method, jsonrpc and id. Each request is
either refused with its JSON-RPC error naming the field (-32602, -32601,
-32600), or accepted with the string kept as data: an operator is 1 to
128 bytes of UTF-8 without control characters, a wing a layout name
(Wing<alpha><beta>), an id echoed. Meanwhile strace (when installed;
else that part is skipped) records every file-name and socket-address
system call of the daemon: none names a client's string, and every path
is in the state folder, the rig's folder or the system's (libraries, NSS,
/proc/self). No file appears outside the state folder (its names are the
daemon's own), and the database and the trace hold each accepted
operator exactly as sent.
"""

import os
import re
import shutil

import wbclient as wb

STRACE = shutil.which("strace")
# What the daemon itself may touch outside its state and rig folders.
SYSTEM = re.compile(r"^(/etc/(ld\.so\.|nsswitch\.conf$|group$|localtime$|userdb/)|/lib|/usr/|"
                    r"/run/(systemd/|userdb/|host/)|/var/run/nscd/|/sys/devices/system/cpu/|"
                    r"/proc/(self|thread-self|\d+)/|/proc/sys/kernel/random/boot_id$|"
                    r"/dev/(u?random|null)$|/$)")
# lib/basic/error.h: an error's field is at most 63 bytes.
FIELD_MAX = 64
STATE_NAME = re.compile(r"^(sock|wingbench\.db(-wal|-shm|-journal)?|wingbench\.traces"
                        r"(/\.staging|/run-\d{6}(/rep-\d{2}\.wbt)?)?)$")


def traced(folder):
    """wingbenchd under strace -f (file names and socket addresses), in a
    working folder of its own, so that a relative open would land there."""
    cwd = os.path.join(folder, "cwd")
    os.makedirs(cwd)
    pre = ["env", "-C", cwd]
    if STRACE:
        pre += [STRACE, "-f", "--seccomp-bpf", "-qq", "-s", "70000", "-o",
                os.path.join(folder, "strace.log"), "-e", "trace=%file,bind,connect",
                # Killed with strace: the tracer's death must not free it.
                "setpriv", "--pdeathsig", "KILL"]
    return pre


def hostile(d, nonce):
    """The strings a client sends, and which of them are the daemon's own
    paths (it opens those itself, as their name is its own)."""
    own = [d.state, d.db, d.traces, os.path.join(d.traces, "run-000001", "rep-01.wbt")]
    return [
        "../", "..", ".", "/", "", "../../etc/passwd", "/etc/passwd", "/etc/shadow", "/tmp/x",
        f"/tmp/wbpaths-{nonce}", f"../../../../../../tmp/wbpaths-{nonce}-up",
        f"wbpaths-{nonce}-rel", "run-000001/rep-01.wbt", "wingbench.traces/../../escape",
        "/proc/self/environ", "/dev/comedi0", "/dev/mem", f"file:///tmp/wbpaths-{nonce}-uri",
        "~root/.bashrc", "%s%s%n%x", "$(touch /tmp/wbpaths-sh)",
        "Wing8235/../../etc/passwd", "Wing8235/", "Wing00/../..", "Wing82355", "Wing9035",
        "Wing8235\n", "Wing8235 ", "wing8235", "Wing8235\u0000",
        "\u0000/etc/passwd", "/etc/passwd\u0000.wbt", "../\u0000../etc/shadow",
        "/" + "a" * 4096, "../" * 20000,
    ] + own, own


def field_of(key):
    """data.field naming an unknown member: lib/basic/error.c cuts it
    with "..." to fit and shows a control byte as "?"."""
    key = re.sub(r"[\x00-\x1f\x7f]", "?", key or '""')
    return key if len(key) < FIELD_MAX else key[:FIELD_MAX - 4] + "..."


def valid_operator(s):
    b = s.encode()
    return 1 <= len(b) <= 128 and not any(c < 0x20 or c == 0x7f for c in b)


def requests(s):
    """(what, method, params or envelope overrides, expected): expected is
    ("ok",) or (code, field)."""
    base = wb.run_params(reps=1)
    out = []
    for key in ("wing", "operator", "veins_mm", "wing_mass_g", "freq_hz", "amplitude_deg", "k",
                "reps", "tare_s", "settle_s", "measure_s"):
        ok = key == "operator" and valid_operator(s)
        out.append((f"run.start {key}", "run.start", {**base, key: s},
                    ("ok",) if ok else (wb.INVALID_PARAMS, key)))
    out.append(("run.start veins_mm[0]", "run.start", {**base, "veins_mm": [s, 0.8]},
                (wb.INVALID_PARAMS, "veins_mm[0]")))
    out.append(("run.start veins_mm[1]", "run.start", {**base, "veins_mm": [0.5, s]},
                (wb.INVALID_PARAMS, "veins_mm[1]")))
    out.append(("run.start freq_hz[1]", "run.start", {**base, "freq_hz": [20, s]},
                (wb.INVALID_PARAMS, "freq_hz[1]")))
    for method, key in (("run.stop", "run"), ("run.get", "run"), ("subscribe", "live"),
                        ("subscribe", "rate_hz")):
        out.append((f"{method} {key}", method, {key: s}, (wb.INVALID_PARAMS, key)))
    # As a parameter's name: refused, named (a NUL in a key spoils the line).
    for method, p in (("run.start", base), ("run.stop", {}), ("run.get", {"run": 1}),
                      ("subscribe", {}), ("unsubscribe", {}), ("status", {})):
        exp = ((wb.INVALID_REQUEST, None) if "\0" in s else (wb.INVALID_PARAMS, field_of(s)))
        out.append((f"{method} a parameter named so", method, {**p, s: 1}, exp))
    for method in ("run.start", "status"):
        out.append((f"{method} params by position", method, [s], (wb.INVALID_PARAMS, "params")))
    out.append(("the method", s, None, (wb.METHOD_NOT_FOUND, "method")))
    out.append(("jsonrpc", {"jsonrpc": s}, None, (wb.INVALID_REQUEST, "jsonrpc")))
    out.append(("the id", {"id": s}, None, ("ok",)))
    return out


def send(c, method, params):
    """One request; method is a name, or a dict laid over a status
    request's envelope. Its answer, and the id sent."""
    req = {"jsonrpc": "2.0", "method": method, "id": c.next_id}
    if isinstance(method, dict):
        req = {"jsonrpc": "2.0", "method": "status", "id": c.next_id, **method}
    c.next_id += 1
    if params is not None:
        req["params"] = params
    if not c.send(req):
        raise wb.Fatal("the daemon closed the connection")
    return c.answer(), req["id"]


def judge(t, what, s, a, rid, exp, accepted):
    """Whether answer a is the expected one; an accepted run.start's runs
    are added to accepted (id -> operator)."""
    if exp[0] == "ok":
        if "result" not in a or a.get("id") != rid:
            return f"accepted expected, got {a}"
        if "runs" in a["result"]:
            for r in a["result"]["runs"]:
                accepted[r] = s
        return None
    e = a.get("error") or {}
    field = (e.get("data") or {}).get("field")
    if e.get("code") != exp[0] or (exp[1] is not None and field != exp[1]):
        return f"expected {exp[0]} naming {exp[1]!r}, got {str(a)[:300]}"
    if e.get("message") != wb.MESSAGES.get(exp[0]) and exp[0] != wb.METHOD_NOT_FOUND:
        return f"the message of {exp[0]}: {e.get('message')!r}"
    return None


def files_outside(root, state):
    out = set()
    for top, dirs, files in os.walk(root):
        if top == state or top.startswith(state + os.sep):
            continue
        out.update(os.path.join(top, x) for x in files + dirs)
    return out


def check_strace(t, d, strings, own, nonce):
    if not STRACE:
        t.note("no strace: the daemon's system calls are not watched")
        return
    with open(os.path.join(d.folder, "strace.log"), encoding="utf-8", errors="replace") as f:
        lines = f.read().splitlines()
    # From the daemon's own execve on (not env's or setpriv's calls).
    start = [i for i, x in enumerate(lines) if re.match(rf'^\d+\s+execve\("{re.escape(wb.WINGBENCHD)}"', x)]
    t.check(len(start) == 1, "strace saw wingbenchd start", lines[:5])
    lines = lines[start[0] + 1:] if start else lines
    t.check(any(f'"{os.path.join(d.traces, "run-000001", "rep-01.wbt")}"' in x and "O_CREAT" in x
                for x in lines), "strace saw the daemon create its trace (it was watching)",
            f"{len(lines)} lines")
    # Every path argument: "..." right after "(" or a dirfd (AT_FDCWD, N).
    path_re = re.compile(r'^\d+\s+(\w+)\((?:(AT_FDCWD|\d+), )?"((?:[^"\\]|\\.)*)"')
    addr_re = re.compile(r'sun_path="((?:[^"\\]|\\.)*)"')
    allowed = (d.state + "/", d.folder + "/")
    above, p = set(), d.folder  # the folders above it (realpath(), SQLite)
    while p != "/":
        p = os.path.dirname(p)
        above.add(p)
    bad, named = [], []
    # "/" the daemon opens itself (NSS).
    hostile_paths = set(x for x in strings if x not in own and x != "/" and "\0" not in x)
    for x in lines:
        m = path_re.match(x)
        paths = []
        if m and m.group(1) != "execve":
            dirfd, p = m.group(2), m.group(3)
            if dirfd not in (None, "AT_FDCWD") and "/" not in p and p not in ("..", "."):
                paths = []  # a component under a folder already open
            else:
                paths = [p]
        paths += addr_re.findall(x)
        for p in paths:
            if p in hostile_paths or nonce in p:
                named.append(x)
            elif not (p.startswith(allowed) or p in above or p in (d.state, d.folder) or SYSTEM.match(p)):
                bad.append(x)
    t.check(not named, "no system call of the daemon names a string a client sent",
            "\n".join(named[:10]))
    t.check(not bad, "every path the daemon touched is its state folder's, its rig's or the "
            "system's", "\n".join(bad[:10]))
    text = "\n".join(lines)
    words = [w for w in ("passwd", "shadow", "environ", "/dev/comedi", "/dev/mem", "bashrc")
             if w in text]
    t.check(not words, "no passwd, shadow, environ, /dev/comedi, /dev/mem or .bashrc anywhere "
            "in its calls", words)


def body(t):
    d = wb.wrapped_daemon(t, "traced", traced).start()
    c = d.client(timeout_s=20)
    nonce = f"{os.getpid()}x{t.rng.randrange(10**6):06d}"
    strings, own = hostile(d, nonce)
    preexisting = {p for p in ("/tmp/x", "/tmp/wbpaths-sh") if os.path.lexists(p)}
    before = files_outside(t.tmp, d.state)

    accepted, wrong, n = {}, [], 0
    for s in strings:
        for what, method, params, exp in requests(s):
            a, rid = send(c, method, params)
            n += 1
            why = judge(t, what, s, a, rid, exp, accepted)
            if why:
                wrong.append(f"{what} = {s[:60]!r}: {why}")
    t.note(f"{len(strings)} strings x {n // len(strings)} places: {n} requests")
    t.check(not wrong, f"each of the {n} requests refused naming its field, or taken as data",
            "\n".join(wrong[:20]) + (f"\n... {len(wrong)} in all" if len(wrong) > 20 else ""))
    want_ops = sorted(s for s in strings if valid_operator(s))
    t.check(sorted(accepted.values()) == want_ops,
            f"run.start took exactly the {len(want_ops)} operators that are names",
            sorted(accepted.values()))

    # A raw NUL byte, and a line past the limit with a path in it.
    raw = b'{"jsonrpc":"2.0","method":"status","params":{"x":"/etc/\x00passwd"},"id":1}\n'
    c2 = d.client()
    c2.send_raw(raw)
    a = c2.answer()
    t.check((a.get("error") or {}).get("code") == wb.PARSE_ERROR,
            "a raw NUL byte in a path: -32700", a)
    c2.send(wb.run_params(operator="../" * 25000))
    a = c2.answer()
    t.check((a.get("error") or {}).get("code") == wb.LINE_TOO_LONG and c2.read_line() is None,
            "a line of 75 KB of ../: -32004, the connection closed", a)

    # The first accepted run records; the others are stopped in the queue.
    first = min(accepted)
    c.subscribe(live=False)
    for r in sorted(accepted)[1:]:
        c.result("run.stop", {"run": r})
    end = c.wait_run_end(first, 60)
    t.check(end["state"] == "done", f"run {first} (operator {accepted[first]!r}) is done", end)

    after = files_outside(t.tmp, d.state)
    t.check(after == before, "no file appeared outside the state folder", after ^ before)
    cwd = os.path.join(d.folder, "cwd")
    t.check(os.listdir(cwd) == [], "nothing in the daemon's working folder", os.listdir(cwd))
    made = [p for p in ("/tmp/x", "/tmp/wbpaths-sh", f"/tmp/wbpaths-{nonce}",
                        f"/tmp/wbpaths-{nonce}-up") if os.path.lexists(p)
            and p not in preexisting]
    t.check(not made, "no /tmp/x, /tmp/wbpaths-* made", made)
    names = []
    for top, dirs, files in os.walk(d.state):
        names += [os.path.relpath(os.path.join(top, x), d.state) for x in dirs + files]
    t.check(all(STATE_NAME.match(x) for x in names), "the state folder holds the daemon's "
            "names only", [x for x in names if not STATE_NAME.match(x)])

    rows = {r["id"]: r for r in d.sql("SELECT id, operator, state FROM run")}
    t.check(set(rows) == set(accepted) and
            all(rows[r]["operator"] == accepted[r] for r in accepted),
            "the database holds each accepted operator exactly as sent",
            {r: (rows.get(r) or {}).get("operator") for r in accepted})
    layouts = [r["name"] for r in d.sql("SELECT name FROM layout")]
    t.check(layouts == ["Wing8235"], "no wing name was taken but Wing8235", layouts)
    got = c.result("run.get", {"run": first})
    t.check(got["operator"] == accepted[first] and
            [x["trace_path"] for x in got["repetitions"]] == ["run-000001/rep-01.wbt"],
            "run.get gives the operator back, the trace named by the daemon",
            {k: got.get(k) for k in ("operator", "repetitions")})
    tr = wb.read_trace(d.trace_path(got["repetitions"][0]["trace_path"]))
    ops = [v for k, v in (tr.get("params") or {}).items() if "operator" in k]
    t.check(ops == [accepted[first]], "the trace holds the operator as data", tr.get("params"))

    check_strace(t, d, strings, own, nonce)


if __name__ == "__main__":
    wb.Test("daemon-paths", limit_s=120).run(body)
