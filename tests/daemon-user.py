#!/usr/bin/python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Issue 12, least privilege: wingbenchd works as a user of its own, as
systemd/wingbenchd.service runs it (User=wingbench), and needs nothing
more. The test (root; else it is skipped, 77) makes a system user
(useradd; removed at the end however the test ends), a state folder it
owns (0700) and a rig and calibration it may only read, and runs the
daemon as that user as the unit does: setpriv with no supplementary
group, an empty capability bounding set, no new privileges, and (where a
mount namespace can be had) a /proc of its own with subset=pid and
hidepid=invisible (ProcSubset=pid, ProtectProc=invisible). Then:

- /proc/PID/status: every uid and gid the user's, no groups, every
  capability set 0, NoNewPrivs 1; its /proc is the subset one;
- a run of 3 repetitions is done: its repetitions, traces (the user's)
  and analysis in the database;
- no file of the user's anywhere but in its state folder (the test's
  folder, /tmp, /var/tmp, /dev/shm);
- a state folder it does not own (root's, 0755; another user's, 0700) is
  refused at start, the message naming the folder and why;
- under strace (when installed), each system call it made from its
  execve on is one the unit's SystemCallFilter= lines allow, by
  systemd-analyze syscall-filter's groups.
"""

import os
import re
import shutil
import subprocess

import wbclient as wb

STRACE = shutil.which("strace")
# ProcSubset=pid and ProtectProc=invisible, as systemd mounts /proc for
# the unit: in a mount namespace of the daemon's own.
UNIT_PROC = ["unshare", "--mount", "--propagation", "private", "sh", "-c",
             'mount -t proc -o subset=pid,hidepid=invisible proc /proc && exec "$@"', "sh"]


def as_unit(user, proc_ns):
    """The command prefix that runs a program as the unit runs wingbenchd."""
    return (UNIT_PROC if proc_ns else []) + [
        "setpriv", f"--reuid={user.pw_uid}", f"--regid={user.pw_gid}", "--clear-groups",
        "--inh-caps=-all", "--bounding-set=-all", "--no-new-privs", "--pdeathsig", "KILL"]


def unit_syscalls():
    """The system calls the unit's SystemCallFilter= lines allow, by
    systemd-analyze's own groups; None without systemd-analyze or the
    built unit."""
    unit = os.path.join(wb.BUILD, "systemd", "wingbenchd.service")
    if not shutil.which("systemd-analyze") or not os.path.exists(unit):
        return None
    p = subprocess.run(["systemd-analyze", "syscall-filter", "--no-pager"], capture_output=True,
                       text=True, timeout=30)
    groups, g = {}, None
    for x in p.stdout.splitlines():
        if x.startswith("@"):
            g = groups.setdefault(x.strip(), [])
        elif g is not None and x.strip() and not x.strip().startswith("#"):
            g.append(x.strip())

    def expand(names):
        out = set()
        for n in names:
            out |= expand(groups.get(n, [])) if n.startswith("@") else {n}
        return out

    allowed = None
    with open(unit) as f:
        for x in f:
            if x.startswith("SystemCallFilter="):
                v = x.split("=", 1)[1].split()
                if v[0].startswith("~"):
                    allowed -= expand([v[0][1:]] + v[1:])
                else:
                    allowed = (allowed or set()) | expand(v)
    return allowed


def used_syscalls(log):
    """The system calls in strace -f's log from wingbenchd's execve on."""
    with open(log, errors="replace") as f:
        lines = f.read().splitlines()
    start = [i for i, x in enumerate(lines) if re.match(r'^\d+\s+execve\(".*/wingbenchd"', x)]
    out = set()
    for x in lines[start[-1] + 1:] if start else []:
        m = re.match(r"^\d+\s+(?:<\.\.\. )?(\w+)", x)
        if m and m.group(1) not in ("exited", "killed"):
            out.add(m.group(1))
    return out


def body(t):
    wb.with_user(t, "wbu", lambda user: check_user(t, user))


def refused_start(t, prefix, rig, state, why):
    """wingbenchd started on state: it must exit, saying what and why."""
    argv = prefix + [wb.WINGBENCHD, "--rig", rig, "--state-dir", state, "--socket",
                     os.path.join(state, "sock"), "--sim-speed", "5"]
    p = subprocess.run(argv, capture_output=True, text=True, timeout=30,
                       stdin=subprocess.DEVNULL)
    msg = p.stderr.strip()
    t.check(p.returncode not in (0, None) and
            msg.startswith(f"wingbenchd: {state}: Permission denied: ") and
            "the state folder must be a folder wingbenchd may write" in msg,
            f"a state folder {why} is refused at start, naming it and why (exit "
            f"{p.returncode})", msg)


def users_files(t, user, state):
    """The files of user's in the test's folder, /tmp, /var/tmp and
    /dev/shm, but those in the folder state."""
    out = set()
    for root in (t.tmp, "/tmp", "/var/tmp", "/dev/shm"):
        p = subprocess.run(["find", root, "-xdev", "-path", state, "-prune", "-o",
                            "-uid", str(user.pw_uid), "-print"],
                           capture_output=True, text=True, timeout=30)
        out.update(p.stdout.split())
    return out


def check_user(t, user):
    proc_ns = subprocess.run(UNIT_PROC + ["true"], capture_output=True).returncode == 0
    if not proc_ns:
        t.note("no mount namespace here: /proc is not the unit's subset=pid one")
    prefix = as_unit(user, proc_ns)
    allowed = unit_syscalls() if STRACE else None
    # The folders above are root's: the user may pass, not write.
    os.chmod(t.tmp, 0o755)
    strace_log = os.path.join(t.tmp, "strace.log")
    d = wb.wrapped_daemon(t, "user", ([STRACE, "-f", "-qq", "-o", strace_log]
                                      if allowed else []) + prefix)
    folder, rig = d.folder, d.rig
    os.chmod(folder, 0o755)
    os.chown(d.state, user.pw_uid, user.pw_gid)
    os.chmod(d.state, 0o700)
    before = users_files(t, user, d.state)
    d.start()
    c = d.client(timeout_s=20)
    pid = d.pid
    t.check(os.readlink(f"/proc/{pid}/exe") == os.path.realpath(wb.WINGBENCHD),
            "the daemon is wingbenchd", os.readlink(f"/proc/{pid}/exe"))

    st = wb.proc_status(pid)
    ids = {k: st.get(k, "").split() for k in ("Uid", "Gid", "Groups")}
    t.check(ids["Uid"] == [str(user.pw_uid)] * 4 and ids["Gid"] == [str(user.pw_gid)] * 4 and
            ids["Groups"] == [], "it runs as the user: real, effective, saved and file uid "
            "and gid, no groups", ids)
    caps = {k: st.get(k) for k in ("CapInh", "CapPrm", "CapEff", "CapBnd", "CapAmb")}
    t.check(all(v is not None and int(v, 16) == 0 for v in caps.values()),
            "no capability at all (CapEff, CapPrm, CapInh, CapAmb and the bounding set 0)",
            caps)
    t.check(st.get("NoNewPrivs") == "1", "and no way to gain any (NoNewPrivs)",
            st.get("NoNewPrivs"))
    if proc_ns:
        with open(f"/proc/{pid}/mountinfo") as f:
            procs = [x for x in f.read().splitlines() if " - proc " in x and " /proc " in x]
        # The last one mounted there is the one it sees.
        t.check(procs and "subset=pid" in procs[-1] and "hidepid=invisible" in procs[-1],
                "its /proc is the unit's (subset=pid, hidepid=invisible)", procs)

    c.subscribe(live=False)
    run = c.result("run.start", wb.run_params(reps=3))["runs"][0]
    end = c.wait_run_end(run, 60)
    t.check(end["state"] == "done", "a run of 3 repetitions is done", end)
    got = c.result("run.get", {"run": run})
    reps = d.sql("SELECT rep FROM repetition WHERE run_id = ? ORDER BY rep", (run,))
    t.check(got["reps_recorded"] == 3 and [r["rep"] for r in reps] == [1, 2, 3],
            "its 3 repetitions are in the database", reps)
    t.check(got.get("results") is not None and
            d.sql("SELECT count(*) AS n FROM analysis WHERE run_id = ?", (run,))[0]["n"] >= 1,
            "and its analysis", got.get("results"))
    owners = {}
    for rep in got["repetitions"]:
        path = d.trace_path(rep["trace_path"])
        owners[rep["trace_path"]] = os.stat(path).st_uid if os.path.exists(path) else None
    t.check(len(owners) == 3 and set(owners.values()) == {user.pw_uid},
            "its traces are the user's, in its state folder", owners)

    # Nothing of the user's outside its state folder (none new: a uid
    # can be a removed user's again).
    theirs = users_files(t, user, d.state) - before
    t.check(not theirs, "no file of the user's outside its state folder", sorted(theirs)[:10])

    # A state folder not its own: refused at start.
    roots = os.path.join(folder, "root-state")
    os.makedirs(roots, mode=0o755)
    refused_start(t, prefix, rig, roots, "of root's (0755)")
    other = wb.useradd(f"{user.pw_name}o")
    try:
        others = os.path.join(folder, "other-state")
        os.makedirs(others, mode=0o700)
        os.chown(others, other.pw_uid, other.pw_gid)
        refused_start(t, prefix, rig, others, "of another user's (0700)")
    finally:
        t.check(wb.userdel(other.pw_name), f"user {other.pw_name} removed")
    t.check(os.listdir(roots) == [], "and nothing was written in it", os.listdir(roots))
    t.check(d.stop() == 0, f"{d.name} ends with status 0 on SIGTERM")
    if allowed:
        used = used_syscalls(strace_log)
        t.note(f"its system calls ({len(used)}): {' '.join(sorted(used))}")
        t.check(len(used) > 20 and used <= allowed, "the unit's SystemCallFilter= allows each "
                "system call it made", sorted(used - allowed))
    else:
        t.note("no strace or no systemd-analyze: the system calls are not checked")


if __name__ == "__main__":
    wb.Test("daemon-user", limit_s=90).run(body)
