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
  refused at start, the message naming the folder and why.
"""

import os
import shutil
import subprocess

import wbclient as wb

# ProcSubset=pid and ProtectProc=invisible, as systemd mounts /proc for
# the unit: in a mount namespace of the daemon's own.
UNIT_PROC = ["unshare", "--mount", "--propagation", "private", "sh", "-c",
             'mount -t proc -o subset=pid,hidepid=invisible proc /proc && exec "$@"', "sh"]


def as_unit(user, proc_ns):
    """The command prefix that runs a program as the unit runs wingbenchd."""
    return (UNIT_PROC if proc_ns else []) + [
        "setpriv", f"--reuid={user.pw_uid}", f"--regid={user.pw_gid}", "--clear-groups",
        "--inh-caps=-all", "--bounding-set=-all", "--no-new-privs", "--pdeathsig", "KILL"]


class UserDaemon(wb.Daemon):
    def __init__(self, *a, prefix):
        super().__init__(*a)
        self.prefix = prefix

    def argv(self):
        return self.prefix + super().argv()


def body(t):
    if os.geteuid() != 0:
        t.skip("not root: no user can be made")
    for tool in ("useradd", "userdel", "setpriv"):
        if not shutil.which(tool):
            t.skip(f"no {tool}")
    name = f"wbu{os.getpid() % 100000}x{t.rng.randrange(10**6):06d}"
    user = wb.useradd(name)
    t.note(f"user {name}: uid {user.pw_uid}, gid {user.pw_gid}")
    try:
        check_user(t, user)
    finally:
        # userdel refuses a user with processes.
        for d in t.daemons:
            d.kill9()
        t.check(wb.userdel(name), f"user {name} removed")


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
    # The folders above are root's: the user may pass, not write.
    os.chmod(t.tmp, 0o755)
    folder = os.path.join(t.tmp, "user")
    os.makedirs(folder, mode=0o755)
    rig = wb.write_rig(folder)
    d = UserDaemon(t, folder, rig, wb.SIM_SPEED, t.rng.randrange(1, 1 << 31), "as-user",
                   prefix=prefix)
    os.chown(d.state, user.pw_uid, user.pw_gid)
    os.chmod(d.state, 0o700)
    t.note(f"{d.name}: {' '.join(d.argv())}")
    before = users_files(t, user, d.state)
    t.daemons.append(d)
    d.start()
    c = d.client(timeout_s=20)
    pid = c.result("status")["daemon"]["pid"]
    t.check(pid == d.proc.pid, "the daemon is the process started", (pid, d.proc.pid))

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


if __name__ == "__main__":
    wb.Test("daemon-user", limit_s=90).run(body)
