#!/usr/bin/python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Issue 10, done when: a user outside the group reads status but is
refused starting. The test (root; else it is skipped, 77) makes a system
user of its own (useradd; removed at the end however the test ends) and
runs a client as that user (setpriv, no supplementary group) while root's
run records: status, run.get and subscribe are answered (and the
notifications come), run.start and run.stop (alone and in a batch) are
refused with -32001, change nothing, and each refusal is logged on the
daemon's stderr with the uid. The user then opens every connection it
can: 56 of the 64 (the last 8 are for root and the group), the next
refused with -32005, while root still connects and stops a run. When the
system has the group wingbench, a
client with it as a supplementary group may start a run (SO_PEERGROUPS).

    daemon-access.py --client SOCKET RUN     (what runs as the user)
"""

import json
import os
import grp
import shutil
import subprocess
import sys

import wbclient as wb


def client(sock, run):
    """As the user: every call's answer, as JSON on stdout."""
    out = {"uid": os.getuid(), "euid": os.geteuid(), "gid": os.getgid(),
           "groups": os.getgroups()}
    c = wb.Client(sock, 10)
    out["status"] = c.call("status")
    out["run.get"] = c.call("run.get", {"run": run})
    out["subscribe"] = c.call("subscribe", {"live": True, "rate_hz": 50})
    try:
        n = c.wait_note(lambda m, p: m in ("rep.progress", "live") and p.get("run") == run, 10)
        out["notified"] = n["method"]
    except (wb.Timeout, wb.Fatal) as e:
        out["notified"] = f"none: {e}"
    out["run.start"] = c.call("run.start", wb.run_params(reps=1))
    out["run.start sweep"] = c.call("run.start", wb.run_params(reps=1, freq_hz=[15, 20]))
    out["run.stop"] = c.call("run.stop", {"run": run})
    out["run.stop current"] = c.call("run.stop")
    c.send([{"jsonrpc": "2.0", "method": "status", "id": "a"},
            {"jsonrpc": "2.0", "method": "run.stop", "params": {"run": run}, "id": "b"},
            {"jsonrpc": "2.0", "method": "run.start", "params": wb.run_params(), "id": "c"}])
    out["batch"] = c.answer()
    out["status after"] = c.call("status")
    json.dump(out, sys.stdout)
    return 0


def hog(sock, n):
    """As the user: up to n connections, each asked for status and kept
    open; how many were answered and what refused the first that was not,
    on stdout; then held until stdin closes."""
    conns, out = [], {"answered": 0, "refused": None}
    for _ in range(n):
        try:
            c = wb.Client(sock, 10)
            conns.append(c)
            c.send({"jsonrpc": "2.0", "method": "status", "id": 1})
            a = c.read_msg(10) or {}
        except (wb.Fatal, wb.Timeout, OSError) as e:
            out["refused"] = f"closed: {e}"
            break
        if "result" not in a:
            out["refused"] = (a.get("error") or {}).get("code")
            out["reason"] = ((a.get("error") or {}).get("data") or {}).get("reason")
            break
        out["answered"] += 1
    print(json.dumps(out), flush=True)
    sys.stdin.read()
    return 0


def as_user(t, user, groups, sock, run, folder):
    """Runs this script's client as user (groups: the supplementary ones)."""
    g = ["--clear-groups"] if not groups else ["--groups", ",".join(str(x) for x in groups)]
    cmd = ["setpriv", f"--reuid={user.pw_uid}", f"--regid={user.pw_gid}", *g,
           wb.PYTHON, "-B", "-s", os.path.join(folder, "daemon-access.py"), "--client", sock,
           str(run)]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=60, cwd=folder)
    if p.returncode != 0:
        raise wb.Fatal(f"the client as {user.pw_name}: exit {p.returncode}:\n{p.stderr}")
    return json.loads(p.stdout)


def is_error(a, code, id=...):
    return (isinstance(a, dict) and (a.get("error") or {}).get("code") == code
            and (id is ... or a.get("id") == id))


def body(t):
    wb.with_user(t, "wbt", lambda user: check_user(t, user))


def check_user(t, user):
    try:
        wbg = grp.getgrnam("wingbench")
    except KeyError:
        wbg = None
    t.check(user.pw_uid != 0 and (wbg is None or (user.pw_gid != wbg.gr_gid and
                                                  user.pw_name not in wbg.gr_mem)),
            "the user is neither root nor in the group wingbench")
    # The user reaches the socket (the temporary folders are root's, 0700)
    # and reads the client: a copy in a folder of its own.
    os.chmod(t.tmp, 0o755)
    folder = os.path.join(t.tmp, "client")
    os.makedirs(folder, mode=0o755)
    for f in ("daemon-access.py", "wbclient.py"):
        shutil.copy(os.path.join(wb.HERE, f), folder)
        os.chmod(os.path.join(folder, f), 0o644)
    d = t.daemon()
    os.chmod(d.folder, 0o755)
    os.chmod(d.state, 0o755)
    c = d.client(timeout_s=15)
    c.subscribe(live=False)
    run = c.result("run.start", wb.run_params(reps=3))["runs"][0]

    out = as_user(t, user, [], d.sock, run, folder)
    t.check(out["uid"] == out["euid"] == user.pw_uid and out["gid"] == user.pw_gid and
            out["groups"] == [], "the client ran as the user, without supplementary groups",
            {k: out[k] for k in ("uid", "euid", "gid", "groups")})
    st = out["status"].get("result") or {}
    t.check(st.get("daemon", {}).get("source", {}).get("kind") == "sim" and
            (st.get("run") or {}).get("id") == run, "status is answered, the run in it",
            out["status"])
    t.check((out["run.get"].get("result") or {}).get("id") == run, "run.get is answered",
            out["run.get"])
    t.check(out["subscribe"].get("result") == {"subscribed": True}, "subscribe is answered",
            out["subscribe"])
    t.check(out["notified"] in ("rep.progress", "live"), "and the notifications come",
            out["notified"])
    for k in ("run.start", "run.start sweep", "run.stop", "run.stop current"):
        a = out[k]
        t.check(is_error(a, wb.NOT_PERMITTED) and a["error"]["message"] == "Not permitted"
                and "wingbench" in a["error"]["data"]["reason"],
                f"{k} is refused: -32001, the reason naming the group", a)
    b = out["batch"]
    t.check(isinstance(b, list) and len(b) == 3 and "result" in b[0] and b[0]["id"] == "a" and
            is_error(b[1], wb.NOT_PERMITTED, "b") and is_error(b[2], wb.NOT_PERMITTED, "c"),
            "in a batch: status answered, run.stop and run.start refused", b)
    sa = out["status after"].get("result") or {}
    t.check((sa.get("run") or {}).get("id") == run and sa.get("queue") == [],
            "the refusals changed nothing: the run goes on, nothing queued",
            {k: sa.get(k) for k in ("run", "queue")})

    # The user takes every place it can: 56 of the 64, and the 57th is
    # refused; root is still served, and may stop a run meanwhile.
    p = subprocess.Popen(["setpriv", f"--reuid={user.pw_uid}", f"--regid={user.pw_gid}",
                          "--clear-groups", wb.PYTHON, "-B", "-s",
                          os.path.join(folder, "daemon-access.py"), "--hog", d.sock, "64"],
                         stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, cwd=folder)
    try:
        got = json.loads(p.stdout.readline() or "{}")
        looks = wb.CLIENTS_MAX - wb.CLIENTS_RESERVED
        t.check(got.get("answered") == looks and got.get("refused") == wb.TOO_MANY_CLIENTS and
                "the last 8 places are for root and the group" in (got.get("reason") or ""),
                f"a user who may only look gets {looks} connections, the next refused "
                "with -32005, saying why", got)
        c2 = d.client(timeout_s=15)
        t.check("result" in c2.call("status"), "root still connects and is answered")
        extra = c.result("run.start", wb.run_params(reps=1))["runs"][0]
        a = c2.call("run.stop", {"run": extra})
        t.check("result" in a, "and stops a run meanwhile", a)
        c2.close()
    finally:
        p.stdin.close()
        p.wait(30)

    log = d.log()
    for method, n in (("run.start", 3), ("run.stop", 3)):
        k = log.count(f"refused {method} to uid {user.pw_uid} ")
        t.check(k == n, f"the daemon logged each refusal of {method} with the uid ({n})",
                f"{k} in:\n{log}")
    end = c.wait_run_end(run, 40)
    t.check(end["state"] == "done", "root's run is done, untouched", end)
    t.check([x["state"] for x in d.sql("SELECT state FROM run ORDER BY id")] ==
            ["done", "aborted"], "no other run was recorded than root's two (one stopped)")

    # A member of the group wingbench (supplementary) may start and stop.
    if wbg is None:
        t.note("no group wingbench on this system: the member's case is not tried")
        return
    out = as_user(t, user, [wbg.gr_gid], d.sock, run, folder)
    a = out["run.start"]
    t.check("result" in a, "with the group wingbench, run.start is accepted", a)
    for r in (a.get("result") or {}).get("runs", []) + \
            ((out["run.start sweep"].get("result") or {}).get("runs", [])):
        c.call("run.stop", {"run": r})


if __name__ == "__main__":
    if sys.argv[1:2] == ["--client"]:
        sys.exit(client(sys.argv[2], int(sys.argv[3])))
    if sys.argv[1:2] == ["--hog"]:
        sys.exit(hog(sys.argv[2], int(sys.argv[3])))
    wb.Test("daemon-access", limit_s=90).run(body)
