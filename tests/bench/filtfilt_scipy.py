"""SciPy's side of the filter benchmarks: the same design and data, timed the same way.

usage: filtfilt_scipy.py ORDER ATTEN_DB STOPBAND_HZ RATE_HZ CHANNELS SAMPLES IN.f64 OUT.f64
       filtfilt_scipy.py --csv ORDER ATTEN_DB STOPBAND_HZ RATE_HZ IN.csv OUT.csv

The first form (bench-filtfilt) prints the best of three wall-clock times of
sosfiltfilt, in seconds. The second (bench_filter.py) is what `wingbench
filter` does, for timing as a whole process: numpy.loadtxt of a CSV with a
header line, sosfiltfilt of every column, numpy.savetxt with %.17g, the
digits that read back to the same double.
"""
import sys
import time

import numpy as np
from scipy import signal


def design(args):
    order, atten, stop, rate = int(args[0]), float(args[1]), float(args[2]), float(args[3])
    return signal.cheby2(order, atten, stop, fs=rate, output="sos")


if sys.argv[1] == "--csv":
    sos = design(sys.argv[2:6])
    with open(sys.argv[6]) as f:
        header = f.readline().rstrip("\r\n")
    x = np.loadtxt(sys.argv[6], delimiter=",", skiprows=1, ndmin=2)
    y = signal.sosfiltfilt(sos, x, axis=0)
    np.savetxt(sys.argv[7], y, fmt="%.17g", delimiter=",", header=header, comments="")
    sys.exit(0)

sos = design(sys.argv[1:5])
nch, n = int(sys.argv[5]), int(sys.argv[6])
x = np.fromfile(sys.argv[7], dtype=np.float64).reshape(nch, n)
best = float("inf")
for _ in range(3):
    t = time.perf_counter()
    y = signal.sosfiltfilt(sos, x, axis=-1)
    best = min(best, time.perf_counter() - t)
y.astype(np.float64).tofile(sys.argv[8])
print(f"{best:.6f}")
