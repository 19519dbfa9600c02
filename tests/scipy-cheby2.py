"""The Chebyshev II design and both filters against SciPy on cases drawn
across the whole working range (orders 1-10, As 20-80 dB, stop-band edge
0.001-0.45 of the rate, several rates), not only the golden ones.

Run by meson with Debian's /usr/bin/python3 (python3-scipy). Environment:
WB_BUILD (build folder), WINGBENCH (the command), WB_SEED (optional seed),
WB_CASES (optional number of cases).
"""
import io
import os
import subprocess
import sys

import numpy as np
from scipy import signal

build = os.environ["WB_BUILD"]
wingbench = os.environ["WINGBENCH"]
dump = os.path.join(build, "tests", "cheby2-dump")
seed = int(os.environ.get("WB_SEED", "20261212"))
cases = int(os.environ.get("WB_CASES", "300"))
rng = np.random.default_rng(seed)
print(f"# WB_SEED={seed}, {cases} cases")

failures = []


def fail(msg):
    failures.append(msg)
    print("FAIL:", msg)


def ours_sos(n, att, fc, fs):
    out = subprocess.run([dump, str(n), repr(att), repr(fc), repr(fs)],
                         check=True, capture_output=True, text=True).stdout
    return np.array([[float(v) for v in line.split()] for line in out.splitlines()])


def run_filter(n, att, fc, fs, x, causal):
    csv = "x\n" + "\n".join(repr(float(v)) for v in x) + "\n"
    args = [wingbench, "filter", "--order", str(n), "--atten", repr(att),
            "--stopband", repr(fc), "--rate", repr(fs)]
    if causal:
        args.append("--causal")
    p = subprocess.run(args, input=csv, capture_output=True, text=True)
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(args)}: exit {p.returncode}: {p.stderr}")
    lines = p.stdout.splitlines()
    assert lines[0] == "x", lines[0]
    return np.array([float(v) for v in lines[1:]])


rates = [500.0, 2000.0, 5000.0, 20000.0, 44100.0]
worst = {"sos": 0.0, "resp": 0.0, "causal": 0.0, "zero": 0.0}
for i in range(cases):
    n = int(rng.integers(1, 11))
    att = float(rng.uniform(20, 80))
    fs = float(rates[rng.integers(0, len(rates))])
    fc = float(fs * np.exp(rng.uniform(np.log(0.001), np.log(0.45))))
    label = f"order {n} As {att:.6g} edge {fc:.6g} rate {fs:g}"
    ref = signal.cheby2(n, att, fc, fs=fs, output="sos")
    got = ours_sos(n, att, fc, fs)
    if got.shape != ref.shape:
        fail(f"{label}: {got.shape[0]} sections, SciPy {ref.shape[0]}")
        continue
    # Same sections in the same order, to rounding.
    e = np.max(np.abs(got - ref) / np.maximum(1, np.abs(ref)))
    worst["sos"] = max(worst["sos"], e)
    if e > 1e-8:
        fail(f"{label}: sections differ by {e:.3g}")
    # Responses within 0.01 dB where the reference is above -60 dB.
    w = np.concatenate([np.linspace(0, fc, 200), np.linspace(fc, fs / 2, 200)])
    _, hr = signal.sosfreqz(ref, worN=w, fs=fs)
    _, hg = signal.sosfreqz(got, worN=w, fs=fs)
    with np.errstate(divide="ignore"):
        dr, dg = 20 * np.log10(np.abs(hr)), 20 * np.log10(np.abs(hg))
    m = dr > -60
    e = float(np.max(np.abs(dr[m] - dg[m])))
    worst["resp"] = max(worst["resp"], e)
    if e > 0.01:
        fail(f"{label}: response differs by {e:.3g} dB")
    # The command on a signal: every tenth case (each is a process).
    if i % 10 == 0:
        length = int(rng.integers(100, 4000))
        t = np.arange(length) / fs
        x = rng.standard_normal(length) + np.sin(2 * np.pi * fc / 3 * t) + 2.0
        for causal, key in ((True, "causal"), (False, "zero")):
            if not causal and length <= 3 * (2 * ref.shape[0] + 1):
                continue
            y_ref = signal.sosfilt(ref, x) if causal else signal.sosfiltfilt(ref, x)
            y = run_filter(n, att, fc, fs, x, causal)
            e = float(np.max(np.abs(y - y_ref)) / np.max(np.abs(y_ref)))
            worst[key] = max(worst[key], e)
            if e > 1e-5:
                fail(f"{label}, {length} samples, {key}: max error {e:.3g} of peak")

print("worst: sections %.2g, response %.2g dB, causal %.2g, zero-phase %.2g of peak"
      % (worst["sos"], worst["resp"], worst["causal"], worst["zero"]))
if failures:
    print(f"{len(failures)} failures")
    sys.exit(1)
