"""SciPy's side of bench-filtfilt: the same design and data, timed the same way.

usage: filtfilt_scipy.py ORDER ATTEN_DB STOPBAND_HZ RATE_HZ CHANNELS SAMPLES IN.f64 OUT.f64
Prints the best of three wall-clock times of sosfiltfilt, in seconds.
"""
import sys
import time

import numpy as np
from scipy import signal

order, atten, stop, rate = int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4])
nch, n = int(sys.argv[5]), int(sys.argv[6])
x = np.fromfile(sys.argv[7], dtype=np.float64).reshape(nch, n)
sos = signal.cheby2(order, atten, stop, fs=rate, output="sos")
best = float("inf")
for _ in range(3):
    t = time.perf_counter()
    y = signal.sosfiltfilt(sos, x, axis=-1)
    best = min(best, time.perf_counter() - t)
y.astype(np.float64).tofile(sys.argv[8])
print(f"{best:.6f}")
