"""What the daemon tests (tests/daemon-*.py) share: a wingbenchd of their
own on the simulated rig in a temporary state folder, a JSON-RPC client of
its control socket, the checks and their tally, the seed, a time limit.

    import wbclient as wb

    def body(t):
        d = t.daemon()                        # rig file, state folder, started
        c = d.client()
        c.subscribe(live=False)
        run = c.result("run.start", wb.run_params(reps=2))["runs"][0]
        end = c.wait_run_end(run)
        t.check(end["state"] == "done", "the run is done", end)

    # Prints the seed (t.rng), arms the time limit, runs body; exits 0, or
    # 1 with the failures (the daemons' stderr shown), the daemons killed.
    wb.Test("daemon-example", limit_s=90).run(body)

Standard library only (Debian's /usr/bin/python3). Environment, all
optional (meson sets them; without it the paths are guessed from this
file's place): WB_BUILD, WB_SOURCE, WB_GOLDEN, WINGBENCHD, WINGBENCH,
WB_SEED (the seed of the generated cases; printed), WB_KEEP=1 (the
temporary folder is kept and named), WB_SIM_SPEED (the simulated clock's
speed-up, default 5: the daemon's ring of four simulated seconds is then
0.8 s of the wall clock, room enough on a loaded machine).
"""

import configparser
import hashlib
import json
import math
import os
import random
import shutil
import signal
import socket
import sqlite3
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE = os.environ.get("WB_SOURCE") or os.path.dirname(HERE)
BUILD = os.environ.get("WB_BUILD") or os.path.join(SOURCE, "build")
GOLDEN = os.environ.get("WB_GOLDEN") or os.path.join(SOURCE, "..", "shared", "golden")
GOLDEN_RUN = os.path.join(GOLDEN, "run-wing8235-20hz")
WINGBENCHD = os.environ.get("WINGBENCHD") or os.path.join(BUILD, "daemon", "wingbenchd")
WINGBENCH = os.environ.get("WINGBENCH") or os.path.join(BUILD, "tools", "wingbench")
READ_TRACE = os.path.join(HERE, "read_trace.py")
PYTHON = "/usr/bin/python3"
SIM_SPEED = float(os.environ.get("WB_SIM_SPEED") or 5)

# The rig of these tests (DESIGN.md, golden/.../rig.ini), the times a run
# takes: the motor controller needs 1.5-2.5 s to lock at 15-25 Hz.
RATE_HZ = 2000
TARE_S, SETTLE_S, MEASURE_S = 0.5, 3.0, 1.5

# JSON-RPC codes (lib/rpc.h).
PARSE_ERROR = -32700
INVALID_REQUEST = -32600
METHOD_NOT_FOUND = -32601
INVALID_PARAMS = -32602
NOT_PERMITTED = -32001
NO_SUCH_RUN = -32002
LINE_TOO_LONG = -32004
TOO_MANY_CLIENTS = -32005
RUN_ENDED = -32006
LINE_MAX = 65536  # a line's bytes, its "\n" included
# daemon/control.h: clients at once, the last of them only for root, the
# daemon's user and the group.
CLIENTS_MAX, CLIENTS_RESERVED = 64, 8
MESSAGES = {PARSE_ERROR: "Parse error", INVALID_REQUEST: "Invalid Request",
            METHOD_NOT_FOUND: "Method not found", INVALID_PARAMS: "Invalid params",
            NOT_PERMITTED: "Not permitted", NO_SUCH_RUN: "No such run",
            LINE_TOO_LONG: "Line too long", RUN_ENDED: "Run has ended"}

END_STATES = ("done", "failed", "aborted")


class Timeout(Exception):
    pass


class Fatal(Exception):
    """What ends a test at once: the rest cannot be checked."""


class RpcError(Exception):
    def __init__(self, answer):
        self.answer = answer
        e = answer.get("error") or {}
        super().__init__(f"{e.get('code')} {e.get('message')}: {e.get('data')}")


def planned_frames(tare_s=TARE_S, settle_s=SETTLE_S, measure_s=MEASURE_S, rate_hz=RATE_HZ):
    """The frames of a whole repetition, as daemon/run.c counts them."""
    return math.ceil((tare_s + settle_s + measure_s) * rate_hz)


def run_params(**kw):
    """run.start's params: Wing8235, veins [0.5, 0.8] mm, 20 Hz, 45 deg,
    k 1.282, the test rig's times; kw lays over them (None removes)."""
    p = {"wing": "Wing8235", "veins_mm": [0.5, 0.8], "freq_hz": 20, "amplitude_deg": 45,
         "k": 1.282, "reps": 1, "tare_s": TARE_S, "settle_s": SETTLE_S,
         "measure_s": MEASURE_S, "operator": "daemon tests"}
    p.update(kw)
    return {k: v for k, v in p.items() if v is not None}


def write_rig(folder, **sections):
    """rig.ini in folder, the golden run's with [daq] source = sim, the
    test's times, the golden calibration copied beside it; sections
    ({"run": {"settle_s": 4}}) lay over it. Returns its path."""
    ini = configparser.ConfigParser(interpolation=None)
    ini.read(os.path.join(GOLDEN_RUN, "rig.ini"))
    over = {"daq": {"source": "sim", "rate_hz": RATE_HZ},
            "sensor": {"calibration": "FT90017.cal"},
            "run": {"tare_s": TARE_S, "settle_s": SETTLE_S, "measure_s": MEASURE_S}}
    for s, kv in list(over.items()) + list(sections.items()):
        if not ini.has_section(s):
            ini.add_section(s)
        for k, v in kv.items():
            ini.set(s, k, str(v))
    shutil.copy(os.path.join(GOLDEN_RUN, "FT90017.cal"), folder)
    path = os.path.join(folder, "rig.ini")
    with open(path, "w") as f:
        f.write("# the daemon tests' simulated rig (tests/wbclient.py)\n")
        ini.write(f)
    return path


def read_trace(path):
    """tests/read_trace.py on a trace file: its JSON (frames, closed,
    truncated, params, ...), or raises Fatal with its message."""
    p = subprocess.run([PYTHON, READ_TRACE, path], capture_output=True, text=True, timeout=60)
    if p.returncode != 0:
        raise Fatal(f"read_trace.py {path}: exit {p.returncode}: {p.stderr.strip()}")
    return json.loads(p.stdout)


def sha256_file(path):
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


class Client:
    """One connection to the daemon's socket: requests with ids, answers
    matched to them, the notifications in between kept in order."""

    def __init__(self, path, timeout_s=10):
        self.path = path
        self.timeout_s = timeout_s
        self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self.sock.settimeout(timeout_s)
        self.sock.connect(path)
        self.buf = b""
        self.eof = False
        self.notes = []  # notifications not yet looked at
        self.seen = []   # every notification, in order
        self.next_id = 1

    def close(self):
        self.sock.close()

    def send_raw(self, data):
        """Bytes as they are (a line is the caller's to end). False when
        the daemon has closed the connection."""
        try:
            self.sock.sendall(data)
            return True
        except (BrokenPipeError, ConnectionResetError):
            return False

    def send(self, obj):
        return self.send_raw(json.dumps(obj).encode() + b"\n")

    def read_line(self, timeout_s=None):
        """The next line, without its "\\n"; None at the end of the
        connection. Raises Timeout."""
        deadline = time.monotonic() + (timeout_s or self.timeout_s)
        while b"\n" not in self.buf:
            if self.eof:
                return None
            left = deadline - time.monotonic()
            if left <= 0:
                raise Timeout(f"no line from the daemon in {timeout_s or self.timeout_s} s")
            self.sock.settimeout(left)
            try:
                chunk = self.sock.recv(1 << 16)
            except socket.timeout:
                continue
            except ConnectionResetError:
                chunk = b""
            if not chunk:
                self.eof = True
                if self.buf:
                    raise Fatal(f"the daemon's last line has no \\n: {self.buf[:200]!r}")
                return None
            self.buf += chunk
            if len(self.buf) > (16 << 20):
                raise Fatal("a line of more than 16 MiB from the daemon")
        line, self.buf = self.buf.split(b"\n", 1)
        return line

    def read_msg(self, timeout_s=None):
        """The next message, parsed; None at the end of the connection.
        Notifications are recorded in self.seen (not in self.notes)."""
        line = self.read_line(timeout_s)
        if line is None:
            return None
        try:
            m = json.loads(line)
        except ValueError as e:
            raise Fatal(f"the daemon sent a line that is not JSON ({e}): {line[:200]!r}")
        if isinstance(m, dict) and "method" in m:
            self.seen.append(m)
        return m

    def answer(self, timeout_s=None, want_id=...):
        """The next answer (an object or a batch's array), the
        notifications before it queued in self.notes."""
        deadline = time.monotonic() + (timeout_s or self.timeout_s)
        while True:
            m = self.read_msg(max(0.01, deadline - time.monotonic()))
            if m is None:
                raise Fatal("the daemon closed the connection instead of answering")
            if isinstance(m, dict) and "method" in m and "id" not in m:
                self.notes.append(m)
                continue
            if want_id is not ... and isinstance(m, dict) and m.get("id") != want_id:
                raise Fatal(f"an answer with id {m.get('id')!r}, expected {want_id!r}: {m}")
            return m

    def call(self, method, params=None, id=None):
        """The whole answer to one request (result or error)."""
        if id is None:
            id = self.next_id
            self.next_id += 1
        req = {"jsonrpc": "2.0", "method": method, "id": id}
        if params is not None:
            req["params"] = params
        if not self.send(req):
            raise Fatal(f"{method}: the daemon closed the connection")
        return self.answer(want_id=id)

    def result(self, method, params=None):
        """The result of one request; an error answer raises RpcError."""
        a = self.call(method, params)
        if "error" in a:
            raise RpcError(a)
        return a["result"]

    def subscribe(self, live=False, rate_hz=None):
        p = {"live": live}
        if rate_hz is not None:
            p["rate_hz"] = rate_hz
        return self.result("subscribe", p)

    def wait_note(self, pred, timeout_s=30, what="a notification"):
        """The first notification, kept or new, for which pred(method,
        params) holds; those before it are passed over."""
        deadline = time.monotonic() + timeout_s
        while True:
            while self.notes:
                m = self.notes.pop(0)
                if pred(m["method"], m.get("params") or {}):
                    return m
            left = deadline - time.monotonic()
            if left <= 0:
                raise Timeout(f"{what}: not seen in {timeout_s} s")
            m = self.read_msg(left)
            if m is None:
                raise Fatal(f"{what}: the daemon closed the connection")
            if isinstance(m, dict) and "method" in m:
                self.notes.append(m)
            else:
                raise Fatal(f"an answer nobody asked for: {m}")

    def wait_run_end(self, run, timeout_s=60):
        """run.state of run reaching done, failed or aborted: its params."""
        return self.wait_note(
            lambda m, p: m == "run.state" and p.get("run") == run and p.get("state") in END_STATES,
            timeout_s, f"the end of run {run}")["params"]

    def seen_of(self, method, run=None):
        return [m["params"] for m in self.seen
                if m["method"] == method and (run is None or m["params"].get("run") == run)]


def _die_with_parent():
    """In the daemon's child before exec: SIGKILL when the test dies, even
    by SIGKILL, so that no daemon outlives its test (PR_SET_PDEATHSIG)."""
    try:
        import ctypes
        ctypes.CDLL(None).prctl(1, int(signal.SIGKILL))
    except (OSError, AttributeError):
        pass


class Daemon:
    """A wingbenchd of the test's, in its own state folder."""

    def __init__(self, test, folder, rig, speed, seed, name):
        self.test = test
        self.folder = folder
        self.rig = rig
        self.speed = speed
        self.seed = seed
        self.name = name
        self.state = os.path.join(folder, "state")
        self.sock = os.path.join(self.state, "sock")
        self.db = os.path.join(self.state, "wingbench.db")
        self.traces = os.path.join(self.state, "wingbench.traces")
        self.log_path = os.path.join(folder, f"{name}.stderr")
        self.proc = None
        self.clients = []
        os.makedirs(self.state, exist_ok=True)

    def argv(self):
        return [WINGBENCHD, "--rig", self.rig, "--state-dir", self.state, "--socket", self.sock,
                "--sim-speed", repr(self.speed), "--seed", str(self.seed)]

    def start(self, timeout_s=15):
        """Starts it (again, on the same folder) and waits for its socket."""
        if self.proc and self.proc.poll() is None:
            raise Fatal(f"{self.name}: already running")
        log = open(self.log_path, "ab")
        since = log.tell()
        log.write(f"--- {' '.join(self.argv())}\n".encode())
        log.flush()
        self.proc = subprocess.Popen(self.argv(), stdin=subprocess.DEVNULL,
                                     stdout=log, stderr=log, preexec_fn=_die_with_parent)
        log.close()
        deadline = time.monotonic() + timeout_s
        while True:
            if self.proc.poll() is not None:
                raise Fatal(f"{self.name}: exited with {self.proc.returncode} on start:\n"
                            f"{self.log()}")
            if "wingbenchd: ready" in self.log(since):
                try:
                    Client(self.sock, 2).close()
                    return self
                except OSError:
                    pass
            if time.monotonic() > deadline:
                raise Fatal(f"{self.name}: not ready in {timeout_s} s:\n{self.log()}")
            time.sleep(0.02)

    def client(self, timeout_s=10):
        c = Client(self.sock, timeout_s)
        self.clients.append(c)
        return c

    def log(self, since=0):
        """Its stderr so far (from byte since)."""
        try:
            with open(self.log_path, "rb") as f:
                f.seek(since)
                return f.read().decode("utf-8", "replace")
        except OSError:
            return ""

    def running(self):
        return self.proc is not None and self.proc.poll() is None

    def _close_clients(self):
        for c in self.clients:
            c.close()
        self.clients = []

    def stop(self, timeout_s=15):
        """SIGTERM, then waits; a daemon that does not end is killed and
        the test fails. Its exit status (None if it had to be killed)."""
        if not self.proc:
            return None
        self._close_clients()
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout_s)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
                self.test.check(False, f"{self.name} ends within {timeout_s} s of SIGTERM")
                return None
        return self.proc.returncode

    def kill9(self):
        """SIGKILL, at once, and reaped."""
        self._close_clients()
        if self.proc and self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(10)

    def sql(self, query, args=()):
        """Rows of a query on the database, opened read-only."""
        con = sqlite3.connect(f"file:{self.db}?mode=ro", uri=True, timeout=10)
        try:
            con.row_factory = sqlite3.Row
            return [dict(r) for r in con.execute(query, args)]
        finally:
            con.close()

    def trace_path(self, rel):
        return os.path.join(self.traces, rel)


class Test:
    """One test program: the seed, the checks, the time limit, the clean-up
    (daemons killed, the temporary folder removed) however it ends."""

    def __init__(self, name, limit_s=90, default_seed=20261212):
        self.name = name
        self.failures = 0
        self.checks = 0
        self.daemons = []
        env_seed = os.environ.get("WB_SEED")
        self.seed = int(env_seed) if env_seed else default_seed
        print(f"# WB_SEED={self.seed}", flush=True)
        self.rng = random.Random(self.seed)
        self.tmp = tempfile.mkdtemp(prefix=f"{name}.")
        self.limit_s = limit_s
        signal.signal(signal.SIGALRM, self._alarm)
        # meson's own time-out ends a test with SIGTERM: the clean-up runs.
        signal.signal(signal.SIGTERM, self._alarm)
        signal.alarm(limit_s)

    def _alarm(self, signum, frame):
        if signum == signal.SIGTERM:
            raise Timeout(f"{self.name}: terminated (SIGTERM)")
        raise Timeout(f"{self.name}: the test's time limit of {self.limit_s} s was reached")

    def check(self, ok, what, detail=None):
        self.checks += 1
        if ok:
            print(f"ok: {what}", flush=True)
        else:
            self.failures += 1
            print(f"FAIL: {what}" + (f": {detail}" if detail is not None else ""), flush=True)
        return ok

    def note(self, text):
        print(f"# {text}", flush=True)

    def daemon(self, speed=None, seed=None, name=None, rig_sections=None, folder=None):
        """A new daemon (started) in a folder of its own under the test's."""
        n = len(self.daemons) + 1
        name = name or f"wingbenchd{n}"
        folder = folder or os.path.join(self.tmp, name)
        os.makedirs(folder, exist_ok=True)
        rig = write_rig(folder, **(rig_sections or {}))
        d = Daemon(self, folder, rig, SIM_SPEED if speed is None else speed,
                   self.rng.randrange(1, 1 << 31) if seed is None else seed, name)
        self.note(f"{name}: {' '.join(d.argv())}")
        self.daemons.append(d)
        return d.start()

    def cleanup(self):
        signal.alarm(0)
        for d in self.daemons:
            if d.running():
                d.kill9()
        if os.environ.get("WB_KEEP"):
            print(f"# kept: {self.tmp}")
            return
        for root, dirs, _ in os.walk(self.tmp):
            for x in dirs:
                try:
                    os.chmod(os.path.join(root, x), 0o755)
                except OSError:
                    pass
        shutil.rmtree(self.tmp, ignore_errors=True)

    def finish(self):
        """Stops the daemons (each must end on SIGTERM), cleans up, exits."""
        for d in self.daemons:
            if d.running():
                rc = d.stop()
                self.check(rc == 0, f"{d.name} ends with status 0 on SIGTERM", rc)
        self.cleanup()
        print(f"# {self.checks - self.failures} of {self.checks} checks passed")
        sys.exit(1 if self.failures or not self.checks else 0)

    def run(self, body):
        """body(self), then finish(); a Fatal, Timeout or RpcError fails
        the test with the daemons' logs shown, and still cleans up."""
        try:
            body(self)
        except (Fatal, Timeout, RpcError, OSError, subprocess.TimeoutExpired) as e:
            self.failures += 1
            print(f"FAIL: {type(e).__name__}: {e}", flush=True)
            for d in self.daemons:
                print(f"# --- {d.name}'s stderr:\n{d.log()}", flush=True)
            self.cleanup()
            sys.exit(1)
        except BaseException:
            self.cleanup()
            raise
        self.finish()

    def skip(self, why):
        print(f"# SKIP: {why}")
        self.cleanup()
        sys.exit(77)


# ---- users of the tests' own (root only) --------------------------------

def useradd(name):
    """A system user name of its own group, no home, no login shell
    (useradd, retried while /etc/passwd is locked): its pwd entry."""
    import pwd
    for attempt in range(10):
        p = subprocess.run(["useradd", "--system", "--no-create-home", "--user-group",
                            "--shell", "/usr/sbin/nologin", name],
                           capture_output=True, text=True, timeout=30)
        if p.returncode == 0:
            return pwd.getpwnam(name)
        # 1 and 10: /etc/passwd or /etc/group locked by another program.
        if p.returncode not in (1, 10):
            break
        time.sleep(0.3)
    raise Fatal(f"useradd {name}: exit {p.returncode}: {p.stderr.strip()}")


def userdel(name):
    """Removes the user name (and its group); whether it is gone."""
    import pwd
    for attempt in range(10):
        try:
            pwd.getpwnam(name)
        except KeyError:
            return True
        subprocess.run(["userdel", name], capture_output=True, timeout=30)
        time.sleep(0.1 * attempt)
    return False


def with_user(t, prefix, fn):
    """fn(user) with a system user of the test's own (its pwd entry),
    named prefix and a number, removed after (its daemons killed first:
    userdel refuses a user with processes). Skipped (77) when not root or
    without useradd, userdel and setpriv."""
    if os.geteuid() != 0:
        t.skip("not root: no user can be made")
    for tool in ("useradd", "userdel", "setpriv"):
        if not shutil.which(tool):
            t.skip(f"no {tool}")
    name = f"{prefix}{os.getpid() % 100000}x{t.rng.randrange(10**6):06d}"
    user = useradd(name)
    t.note(f"user {name}: uid {user.pw_uid}, gid {user.pw_gid}")
    try:
        fn(user)
    finally:
        for d in t.daemons:
            d.kill9()
        t.check(userdel(name), f"user {name} removed")


def proc_status(pid):
    """/proc/PID/status as a dict of its lines' text ("Uid": "0 0 0 0")."""
    with open(f"/proc/{pid}/status") as f:
        return dict(x.split(":\t", 1) if ":\t" in x else (x.rstrip(":"), "")
                    for x in f.read().splitlines())


# ---- a daemon under a wrapper --------------------------------------------

class WrappedDaemon(Daemon):
    """A wingbenchd whose command runs under prefix (strace, unshare,
    setpriv ...; each execs the next, or traces it): self.pid is the
    daemon's own, from status, and stop() signals the daemon, not the
    wrapper, then waits for the wrapper to end with it (strace would pass
    a signal on as a kill)."""

    def __init__(self, test, folder, rig, prefix, name, speed=SIM_SPEED, seed=1):
        super().__init__(test, folder, rig, speed, seed, name)
        self.prefix = prefix
        self.pid = None

    def argv(self):
        return self.prefix + super().argv()

    def start(self, timeout_s=15):
        super().start(timeout_s)
        c = Client(self.sock, 10)
        try:
            self.pid = c.result("status")["daemon"]["pid"]
        finally:
            c.close()
        return self

    def stop(self, timeout_s=15):
        if self.pid and self.proc.poll() is None:
            os.kill(self.pid, signal.SIGTERM)
            try:
                self.proc.wait(timeout_s)
            except subprocess.TimeoutExpired:
                pass
        return super().stop(timeout_s)

    def kill9(self):
        if self.pid and self.proc and self.proc.poll() is None:
            try:
                os.kill(self.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        super().kill9()


def wrapped_daemon(t, name, prefix):
    """A WrappedDaemon of test t's in a folder of its own, its rig
    written, not yet started (its folders are the caller's to prepare);
    prefix may be a function of that folder."""
    folder = os.path.join(t.tmp, name)
    os.makedirs(folder, exist_ok=True)
    rig = write_rig(folder)
    d = WrappedDaemon(t, folder, rig, prefix(folder) if callable(prefix) else prefix, name,
                      seed=t.rng.randrange(1, 1 << 31))
    t.note(f"{name}: {' '.join(d.argv())}")
    t.daemons.append(d)
    return d


def check_failed_quietly(t, c, run, reason):
    """Run failed with reason: no results were sent, status answers idle,
    run.get says the same (its answer returned)."""
    t.check(c.seen_of("run.results", run) == [], "no results are sent")
    st = c.result("status")
    t.check(st["run"] is None and st["queue"] == [], "status answers: idle", st)
    g = c.result("run.get", {"run": run})
    t.check(g["state"] == "failed" and g["state_reason"] == reason,
            "run.get: failed, with that reason", (g["state"], g["state_reason"]))
    return g


def store_problems(d):
    """What is wrong between d's database and its trace folder: PRAGMA
    integrity_check not ok, a repetition row without its trace file or
    with another file's SHA-256 or frames, a trace file (outside
    .quarantine) without its row. An empty list when all agree."""
    bad = [f"integrity_check: {r}" for r in d.sql("PRAGMA integrity_check")
           if list(r.values())[0] != "ok"]
    rows = {x["trace_path"]: x
            for x in d.sql("SELECT trace_path, sha256, samples FROM repetition")}
    files = set()
    for root, dirs, names in os.walk(d.traces):
        dirs[:] = [x for x in dirs if x != ".quarantine"]
        files |= {os.path.relpath(os.path.join(root, n), d.traces)
                  for n in names if n.endswith(".wbt")}
    bad += [f"a file without its row: {p}" for p in sorted(files - set(rows))]
    for p in sorted(rows):
        if p not in files:
            bad.append(f"a row without its file: {p}")
            continue
        tr = read_trace(d.trace_path(p))
        if tr["sha256"] != rows[p]["sha256"] or tr["frames"] != rows[p]["samples"]:
            bad.append(f"{p}: the file has {tr['frames']} frames, SHA-256 {tr['sha256'][:12]}; "
                       f"its row {rows[p]['samples']}, {(rows[p]['sha256'] or '')[:12]}")
    return bad


def read_trace_here(path):
    """read_trace()'s answer without a process per trace: tests/read_trace.py
    imported once (NumPy loaded once), for a test that reads many traces.
    The same dict (header, params, how it ends, sha256); Fatal as there."""
    sys.path.insert(0, HERE)
    try:
        import read_trace as rt
    finally:
        sys.path.remove(HERE)
    try:
        with open(path, "rb") as f:
            header, _, status = rt.read_trace(f.read())
    except (OSError, rt.TraceError) as e:
        raise Fatal(f"read_trace {path}: {e}")
    return rt.describe(header, status)


def kill9_draining(d, c):
    """SIGKILL to d, reaped; then what client c still had to read, to the
    end of the connection: the notifications the daemon sent before it
    died land in c.seen (and c.notes). The clients are closed after."""
    if d.proc and d.proc.poll() is None:
        d.proc.kill()
        d.proc.wait(10)
    try:
        while c.read_msg(5) is not None:
            pass
    except (Timeout, Fatal, OSError):
        pass  # a line cut by the kill: what came before it is kept
    d.kill9()
