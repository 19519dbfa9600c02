"""`wingbench analyse` against an independent NumPy/SciPy implementation of
DESIGN.md's analysis (tests/ref/analyse_scipy.py) on runs generated across
the working range (tests/ref/simrun.py): flapping frequencies 5-25 Hz,
calibration files of version 1.0 and 1.1 in N, lbf and kgf units with
random basic transforms, tool transforms, other lift axes and signs, CSVs
recorded at other rates than the rig's.

Environment: WINGBENCH, WB_SOURCE; WB_SEED (optional).
"""
import json
import math
import os
import subprocess
import sys
import tempfile

wingbench = os.environ["WINGBENCH"]
ref = os.path.join(os.environ["WB_SOURCE"], "tests", "ref")
seed = int(os.environ.get("WB_SEED", "20261212"))
py = "/usr/bin/python3"
print(f"# WB_SEED={seed}")

# freq, units, version, csv rate (None = the rig's), lift axis, sign, tool, filter
cases = [
    (5.0, "N", "1.1", None, "Fz", 1, False, ["--order", "4", "--atten", "40", "--cutoff-mult", "8"]),
    (9.5, "lbf", "1.0", None, "Fz", -1, True, ["--order", "6", "--atten", "60", "--cutoff-mult", "5"]),
    (14.0, "kgf", "1.1", None, "Fy", 1, False, ["--order", "2", "--atten", "20", "--cutoff-hz", "150"]),
    (20.0, "lbf", "1.1", None, "Fz", 1, True, []),
    (25.0, "N", "1.0", None, "Fx", -1, False, ["--order", "8", "--atten", "50", "--cutoff-mult", "6"]),
    (17.3, "N", "1.1", 5000.0, "Fz", 1, False, []),
    (11.0, "kgf", "1.0", 1000.0, "Fz", 1, True, ["--order", "4", "--atten", "40", "--cutoff-mult", "10"]),
]
TOL = {"mean": 1e-3, "peak": 5e-3, "trace": 1e-3, "ci95": 1e-2}
# Resamplers differ (soxr here, resample_poly in the oracle): looser there.
TOL_RS = {"mean": 5e-3, "peak": 2e-2, "trace": 1e-2, "ci95": 5e-2}
failures = []


def trace(path):
    with open(path) as f:
        assert f.readline().strip() == "phase,t_s,lift_n"
        return [float(line.split(",")[2]) for line in f]


for i, (freq, units, ver, csv_rate, axis, sign, tool, filt) in enumerate(cases):
    tol = TOL_RS if csv_rate else TOL
    with tempfile.TemporaryDirectory() as d:
        gen = [py, os.path.join(ref, "simrun.py"), d, "--freq", str(freq), "--units", units,
               "--version", ver, "--seed", str(seed + i), "--lift-axis", axis,
               "--lift-sign", str(sign), "--reps", "6", "--measure", "2.5"]
        if csv_rate:
            gen += ["--csv-rate", str(csv_rate)]
        if tool:
            gen.append("--tool")
        truth = json.loads(subprocess.run(gen, check=True, capture_output=True, text=True).stdout)
        reps = sorted(os.path.join(d, f) for f in os.listdir(d) if f.startswith("rep"))
        args = ["--rig", os.path.join(d, "rig.ini"), "--freq", str(freq)] + filt
        p = subprocess.run([wingbench, "analyse", "--json", "--trace-out", d + "/ours.csv"]
                           + args + reps, capture_output=True, text=True)
        label = f"case {i}: {freq} Hz, {units} v{ver}, csv {csv_rate or 'rig'} Hz, {sign:+d}{axis}" \
                f"{', tool' if tool else ''}"
        if p.returncode != 0:
            failures.append(f"{label}: exit {p.returncode}: {p.stderr.strip()}")
            continue
        ours = json.loads(p.stdout)
        o = subprocess.run([py, os.path.join(ref, "analyse_scipy.py"), "--trace-out",
                            d + "/ref.csv"] + args + reps, check=True, capture_output=True, text=True)
        want = json.loads(o.stdout)
        print(label)
        for key, t in (("mean_lift_n", "mean"), ("mean_power_w", "mean"), ("lift_per_watt", "mean"),
                       ("peak_lift_n", "peak"), ("min_lift_n", "peak"), ("ci95_n", "ci95"),
                       ("lift_per_watt_ci95", "ci95"), ("power_loading_ci95_g_per_w", "ci95"),
                       ("peak_lift_ci95_n", "ci95")):
            e = abs(ours[key] - want[key]) / abs(want[key])
            print(f"  {key:14s} {ours[key]:.9g} scipy {want[key]:.9g} rel.err {e:.1e}")
            if e > tol[t]:
                failures.append(f"{label}: {key} {ours[key]} vs {want[key]} (rel {e:.2e})")
        for key in ("cycles", "samples_per_cycle"):
            if ours[key] != want[key]:
                failures.append(f"{label}: {key} {ours[key]} vs {want[key]}")
        a, b = trace(d + "/ours.csv"), trace(d + "/ref.csv")
        if len(a) != len(b):
            failures.append(f"{label}: trace length {len(a)} vs {len(b)}")
        else:
            e = math.sqrt(sum((x - y) ** 2 for x, y in zip(a, b)) / sum(y * y for y in b))
            print(f"  trace rms error {e:.1e}")
            if e > tol["trace"]:
                failures.append(f"{label}: trace rms error {e:.2e}")
        # Against the generator's truth: within the larger of 1 % and ci95.
        lim = max(0.01 * truth["mean_lift_n"], ours["ci95_n"])
        if abs(ours["mean_lift_n"] - truth["mean_lift_n"]) > lim:
            failures.append(f"{label}: mean lift {ours['mean_lift_n']} vs truth {truth['mean_lift_n']}")

for f in failures:
    print("FAIL:", f)
sys.exit(1 if failures else 0)
