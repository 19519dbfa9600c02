"""`wingbench compare` over runs generated across layouts, vein pairs and
frequencies (tests/ref/simrun.py), imported one by one: every cell must be
the mean lift (or lift per watt) and ci95 that the independent SciPy
analysis (tests/ref/analyse_scipy.py) gives for the newest run of that
wing (layout and vein pair) and frequency, and name that run.

Environment: WINGBENCH, WB_SOURCE; WB_SEED (optional).
"""
import json
import os
import subprocess
import sys
import tempfile

wingbench = os.environ["WINGBENCH"]
ref = os.path.join(os.environ["WB_SOURCE"], "tests", "ref")
seed = int(os.environ.get("WB_SEED", "20261212"))
py = "/usr/bin/python3"
print(f"# WB_SEED={seed}")

layouts = ["Wing8235", "Wing6535"]
veins = [(0.5, 0.8), (0.8, 1.0)]
freqs = [8.0, 14.5, 22.0]
failures = []

with tempfile.TemporaryDirectory() as d:
    db = os.path.join(d, "lab.db")
    want = {}  # (layout, veins, freq) -> (run id, oracle result)
    k = 0
    for layout in layouts:
        for v in veins:
            for f in freqs:
                # Two runs of the same group and frequency: the newer one counts.
                for again in range(2 if k % 5 == 0 else 1):
                    k += 1
                    rd = os.path.join(d, f"run{k}")
                    subprocess.run([py, os.path.join(ref, "simrun.py"), rd, "--freq", str(f),
                                    "--reps", "3", "--measure", "1.5", "--seed", str(seed + k)],
                                   check=True, capture_output=True)
                    reps = sorted(os.path.join(rd, x) for x in os.listdir(rd) if x.endswith(".csv"))
                    rig = os.path.join(rd, "rig.ini")
                    p = subprocess.run([wingbench, "--db", db, "import", "--rig", rig, "--wing", layout,
                                        "--veins", f"{v[0]},{v[1]}", "--freq", str(f),
                                        "--amplitude", "45", "--k", "1.282"] + reps,
                                       capture_output=True, text=True)
                    if p.returncode != 0:
                        failures.append(f"import {layout} {v} {f}: {p.stderr.strip()}")
                        continue
                    o = subprocess.run([py, os.path.join(ref, "analyse_scipy.py"), "--rig", rig,
                                        "--freq", str(f)] + reps, check=True, capture_output=True,
                                       text=True)
                    want[(layout, v, f)] = (int(p.stdout), json.loads(o.stdout))

    def check(by, metric):
        p = subprocess.run([wingbench, "--db", db, "compare", "--by", by, "--metric", metric,
                            "--format", "json"], capture_output=True, text=True)
        if p.returncode != 0:
            failures.append(f"compare --by {by}: {p.stderr.strip()}")
            return
        cells = [c for c in json.loads(p.stdout) if c.get(metric) is not None]
        # A cell is one wing, a layout with one vein pair: never two mixed.
        if len(cells) != len(layouts) * len(veins) * len(freqs):
            failures.append(f"compare --by {by}: {len(cells)} cells, expected "
                            f"{len(layouts) * len(veins) * len(freqs)}")
        # By layout the vein pairs come first (a table each), by veins the layouts.
        order = [(tuple(c["veins_mm"]), c["wing"]) if by == "layout" else (c["wing"], tuple(c["veins_mm"]))
                 for c in cells]
        if order != sorted(order):
            failures.append(f"compare --by {by}: rows not table by table: {order}")
        for c in cells:
            key = (c["wing"], tuple(c["veins_mm"]))
            f = next((f for f in freqs if abs(f - c["freq_hz"]) < 1e-9), None)
            if (key[0], key[1], f) not in want:
                failures.append(f"{by} {key} {c['freq_hz']} Hz: no such run made")
                continue
            rid, r = want[(key[0], key[1], f)]
            if c["run"] != rid:
                failures.append(f"{by} {key} {c['freq_hz']} Hz: run {c['run']}, newest is {rid}")
                continue
            got, exp = c[metric], r[metric]
            if abs(got - exp) > 1e-3 * abs(exp):
                failures.append(f"{by} {key} {c['freq_hz']} Hz: {metric} {got} vs SciPy {exp}")
            ci_key = {"mean_lift_n": "ci95_n", "lift_per_watt": "lift_per_watt_ci95"}[metric]
            if abs(c["ci95"] - r[ci_key]) > 1e-2 * r[ci_key]:
                failures.append(f"{by} {key} {c['freq_hz']} Hz: ci95 {c['ci95']} vs SciPy {r[ci_key]}")
        print(f"compare --by {by} --metric {metric}: {len(cells)} cells checked")

    check("layout", "mean_lift_n")
    check("veins", "mean_lift_n")
    check("layout", "lift_per_watt")

for f in failures:
    print("FAIL:", f)
sys.exit(1 if failures else 0)
