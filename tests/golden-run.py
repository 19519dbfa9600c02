"""`wingbench analyse` on golden/run-wing8235-20hz for every filter setting
of expected.json, with the accuracy golden/README.md requires; then the same
run imported into a database and analysed again from its stored traces
with `wingbench replay`, which must meet the same accuracy.

Environment: WINGBENCH (the command), WB_GOLDEN (the golden folder).
Standard library only.
"""
import json
import math
import os
import subprocess
import sys
import tempfile

wingbench = os.environ["WINGBENCH"]
run = os.path.join(os.environ["WB_GOLDEN"], "run-wing8235-20hz")
exp = json.load(open(os.path.join(run, "expected.json")))
tol = exp["tolerance"]
reps = sorted(os.path.join(run, f) for f in os.listdir(run) if f.startswith("rep"))
failures = []


def check(label, got, want, rel):
    err = abs(got - want) / abs(want)
    ok = err <= rel
    print(f"  {label:16s} {got:.10g}  expected {want:.10g}  rel.err {err:.2e} "
          f"(<= {rel:g}) {'ok' if ok else 'FAIL'}")
    if not ok:
        failures.append(label)


def read_trace(path):
    """The golden traces' one column (lift_n), or --trace-out's three."""
    with open(path) as f:
        header = f.readline().strip()
        if header == "lift_n":
            return [float(line) for line in f]
        assert header == "phase,t_s,lift_n", path
        rows = [[float(x) for x in line.split(",")] for line in f]
    # The time base: phase in cycles from the first edge, t_s in seconds.
    m = next(i for i, r in enumerate(rows) if i > 0 and r[0] >= 1) if len(rows) > 1 else 1
    for i, (ph, t, _) in enumerate(rows):
        assert abs(ph - i / m) < 1e-12 * max(1, i) and abs(t - rows[1][1] * i) <= 1e-12 * max(1, i), path
    return [r[2] for r in rows]


def check_all(how, a, tmp):
    print(f"{how}: order {a['order']}, As {a['atten_db']:g} dB, cut-off {a['cutoff_mult']:g} x f:")
    out = os.path.join(tmp, "lift.csv")
    filt = ["--order", str(a["order"]), "--atten", repr(a["atten_db"]),
            "--cutoff-mult", repr(a["cutoff_mult"]), "--json", "--trace-out", out]
    if how == "analyse":
        cmd = [wingbench, "analyse", "--rig", os.path.join(run, "rig.ini"),
               "--freq", repr(exp["freq_hz"])] + filt + reps
    else:
        cmd = [wingbench, "--db", os.path.join(tmp, "lab.db"), "replay", str(run_id)] + filt
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        print(p.stderr)
        failures.append(f"{how}: exit status")
        return
    r = json.loads(p.stdout)
    trace = read_trace(out)
    check("mean_lift_n", r["mean_lift_n"], a["mean_lift"], tol["mean"])
    check("mean_power_w", r["mean_power_w"], a["mean_power"], tol["mean"])
    check("lift_per_watt", r["lift_per_watt"], a["lift_per_watt"], tol["mean"])
    check("peak_lift_n", r["peak_lift_n"], a["peak_lift"], tol["peak"])
    check("min_lift_n", r["min_lift_n"], a["min_lift"], tol["peak"])
    check("ci95_n", r["ci95_n"], a["ci95"], tol["ci95"])
    check("rep_sd_n", r["rep_sd_n"], a["rep_sd"], tol["ci95"])
    for i, (g, w) in enumerate(zip(r["rep_mean_lift_n"], a["rep_mean_lift"])):
        check(f"rep_mean[{i}]", g, w, tol["mean"])
    for k, key in (("cycles", "cycles"), ("samples_per_cycle", "samples_per_cycle")):
        if r[k] != a[key]:
            print(f"  {k}: {r[k]}, expected {a[key]} FAIL")
            failures.append(k)
    ref = read_trace(os.path.join(run, a["trace"]))
    if len(ref) != len(trace):
        failures.append("trace length")
        print(f"  trace: {len(trace)} values, expected {len(ref)} FAIL")
    else:
        rms = math.sqrt(sum((x - y) ** 2 for x, y in zip(trace, ref)) / len(ref))
        rms_ref = math.sqrt(sum(y * y for y in ref) / len(ref))
        e = rms / rms_ref
        print(f"  trace            rms error {e:.2e} of rms (<= {tol['trace']:g}) "
              f"{'ok' if e <= tol['trace'] else 'FAIL'}")
        if e > tol["trace"]:
            failures.append("trace")
    # The truth: the simulated rig's noise-free mean lift.
    t = exp["truth"]["mean_lift"]
    lim = max(0.01, r["ci95_n"] / t)
    check("vs truth", r["mean_lift_n"], t, lim)



with tempfile.TemporaryDirectory() as tmp:
    for a in exp["analyses"]:
        check_all("analyse", a, tmp)
    p = subprocess.run([wingbench, "--db", os.path.join(tmp, "lab.db"), "import",
                        "--rig", os.path.join(run, "rig.ini"), "--wing", exp["wing"],
                        "--veins", ",".join(repr(v) for v in exp["veins_mm"]),
                        "--mass", repr(exp["wing_mass_g"]), "--freq", repr(exp["freq_hz"]),
                        "--amplitude", repr(exp["amplitude_deg"]), "--k", repr(exp["k"])] + reps,
                       capture_output=True, text=True)
    if p.returncode != 0:
        print(p.stderr)
        failures.append("import")
    else:
        run_id = int(p.stdout)
        for a in exp["analyses"]:
            check_all("replay", a, tmp)

if failures:
    print("FAILED:", ", ".join(failures))
    sys.exit(1)
