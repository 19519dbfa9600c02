"""Whole-process time of `wingbench filter` (zero-phase Chebyshev II, order 8,
40 dB, edge 160 Hz at 2 kHz) on a CSV of 8 columns and 500,000 rows (the
six gauges, the motor voltage and the shunt of 250 s at 2 kHz, as a DAQ
writes volts, 9 significant digits), beside SciPy doing the same in the
same invocation: numpy.loadtxt, sosfiltfilt, numpy.savetxt with %.17g
(filtfilt_scipy.py --csv). Also the largest difference between the two
outputs, which must be rounding.

usage: /usr/bin/python3 tests/bench/bench_filter.py [BUILD_DIR] [ROWS]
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
rows = int(sys.argv[2]) if len(sys.argv) > 2 else 500000
wingbench = os.environ.get("WINGBENCH", os.path.join(build, "tools", "wingbench"))
scipy_side = os.path.join(top, "tests", "bench", "filtfilt_scipy.py")
design = ["8", "40", "160", "2000"]
columns = ["sg0", "sg1", "sg2", "sg3", "sg4", "sg5", "v_motor", "v_shunt"]


def best(cmd, runs, out):
    t_best = float("inf")
    for _ in range(runs):
        with open(out, "wb") as f:
            t = time.perf_counter()
            subprocess.run(cmd, check=True, stdout=f)
            t_best = min(t_best, time.perf_counter() - t)
    return t_best


with tempfile.TemporaryDirectory() as d:
    src = os.path.join(d, "in.csv")
    ours_out, scipy_out = os.path.join(d, "wingbench.csv"), os.path.join(d, "scipy.csv")
    # Noise around an offset, the same on every run.
    rng = np.random.default_rng(42)
    x = rng.normal(0.05, 0.2, size=(rows, len(columns)))
    np.savetxt(src, x, fmt="%.9g", delimiter=",", header=",".join(columns), comments="")
    size = os.path.getsize(src)

    ours = best([wingbench, "filter", "--order", design[0], "--atten", design[1],
                 "--stopband", design[2], "--rate", design[3], src], 5, ours_out)
    scipy = best([sys.executable, scipy_side, "--csv"] + design + [src, scipy_out], 2,
                 os.devnull)

    y = np.loadtxt(ours_out, delimiter=",", skiprows=1)
    ref = np.loadtxt(scipy_out, delimiter=",", skiprows=1)
    err = np.max(np.abs(y - ref)) / np.max(np.abs(ref))

print(f"zero-phase Chebyshev II, order {design[0]}, As {design[1]} dB, edge {design[2]} Hz "
      f"at {design[3]} Hz; {len(columns)} columns x {rows} rows, {size / 1e6:.1f} MB of CSV")
print(f"wingbench filter          {ours * 1000:8.1f} ms  (best of 5, whole process)")
print(f"SciPy (loadtxt, savetxt)  {scipy * 1000:8.1f} ms  (best of 2, whole process)")
print(f"ratio                     {scipy / ours:8.2f} x   (target >= 5)")
print(f"max |wingbench - scipy| = {err:.3g} of peak")
