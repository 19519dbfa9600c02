"""Whole-process time of `wingbench replay` of a stored run of ten 33 s
repetitions (1 s tare, 2 s settle, 30 s measurement at 2 kHz, 9 channels)
from its own trace files, beside the SciPy script doing the same analysis
on the same data read from NumPy .npy files (tests/ref/analyse_scipy.py),
in the same invocation.

usage: /usr/bin/python3 tests/bench/bench_replay.py [BUILD_DIR]
Target: wingbench at least 5x faster.
"""
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

top = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
build = sys.argv[1] if len(sys.argv) > 1 else os.path.join(top, "build")
wingbench = os.environ.get("WINGBENCH", os.path.join(build, "tools", "wingbench"))
ref = os.path.join(top, "tests", "ref")


def best(cmd, runs):
    t_best = float("inf")
    for _ in range(runs):
        t = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        t_best = min(t_best, time.perf_counter() - t)
    return t_best


with tempfile.TemporaryDirectory() as d:
    subprocess.run([sys.executable, os.path.join(ref, "simrun.py"), d, "--freq", "20",
                    "--reps", "10", "--tare", "1", "--settle", "2", "--measure", "30"],
                   check=True, stdout=subprocess.DEVNULL)
    reps = sorted(os.path.join(d, f) for f in os.listdir(d) if f.endswith(".csv"))
    npys = []
    for r in reps:
        np.save(r[:-4] + ".npy", np.loadtxt(r, delimiter=",", skiprows=1))
        npys.append(r[:-4] + ".npy")
    db = os.path.join(d, "lab.db")
    run = subprocess.run([wingbench, "--db", db, "import", "--rig", os.path.join(d, "rig.ini"),
                          "--wing", "Wing8235", "--veins", "0.5,0.8", "--freq", "20",
                          "--amplitude", "45", "--k", "1.282"] + reps,
                         check=True, capture_output=True, text=True).stdout.strip()
    traces = os.path.join(d, "lab.traces")
    size = sum(os.path.getsize(os.path.join(p, f)) for p, _, fs in os.walk(traces) for f in fs)
    ours = best([wingbench, "--db", db, "replay", run, "--json"], 7)
    scipy = best([sys.executable, os.path.join(ref, "analyse_scipy.py"), "--rig",
                  os.path.join(d, "rig.ini"), "--freq", "20"] + npys, 3)
print(f"replay of a run of ten repetitions of 33 s at 2 kHz, {size / 1e6:.1f} MB of trace files")
print(f"wingbench replay    {ours * 1000:8.1f} ms  (best of 7, whole process, SHA-256 checked)")
print(f"SciPy (.npy)        {scipy * 1000:8.1f} ms  (best of 3, whole process)")
print(f"ratio               {scipy / ours:8.1f} x   (target >= 5)")
