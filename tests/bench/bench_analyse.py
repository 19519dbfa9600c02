"""Whole-process time of `wingbench analyse` on ten CSV repetitions of 33 s
(1 s tare, 2 s settle, 30 s measurement at 2 kHz, 9 channels; about 60 MB)
beside the SciPy script doing the same analysis on the same files with
numpy.loadtxt (tests/ref/analyse_scipy.py), in the same invocation.

usage: /usr/bin/python3 tests/bench/bench_analyse.py [BUILD_DIR]
Target: wingbench at least 10x faster.
"""
import os
import subprocess
import sys
import tempfile
import time

top = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
build = sys.argv[1] if len(sys.argv) > 1 else os.path.join(top, "build")
wingbench = os.path.join(build, "tools", "wingbench")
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
    reps = sorted(os.path.join(d, f) for f in os.listdir(d) if f.startswith("rep"))
    size = sum(os.path.getsize(f) for f in reps)
    args = ["--rig", os.path.join(d, "rig.ini"), "--freq", "20", "--json"] + reps
    ours = best([wingbench, "analyse"] + args, 7)
    scipy = best([sys.executable, os.path.join(ref, "analyse_scipy.py")] + args, 2)
print(f"ten repetitions of 33 s at 2 kHz, {size / 1e6:.1f} MB of CSV")
print(f"wingbench analyse   {ours * 1000:8.1f} ms  (best of 7, whole process)")
print(f"SciPy (loadtxt)     {scipy * 1000:8.1f} ms  (best of 2, whole process)")
print(f"ratio               {scipy / ours:8.1f} x   (target >= 10)")
