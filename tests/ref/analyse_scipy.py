"""The analysis of DESIGN.md ("The analysis, defined"), written independently
in NumPy/SciPy: the oracle of the project's generated-run tests and the
SciPy side of the analyse benchmark.

usage: analyse_scipy.py --rig RIG.ini --freq HZ [--order N] [--atten DB]
                        [--cutoff-mult M | --cutoff-hz HZ] [--trace-out F]
                        REP.csv...
Prints one JSON document with the result fields of DESIGN.md.
"""
import argparse
import configparser
import json
import math
import os
import sys
import xml.etree.ElementTree as ET

import numpy as np
from scipy import signal, stats

FORCE = {"lbf": 4.4482216152605, "n": 1.0, "kgf": 9.80665, "g": 0.00980665, "kn": 1000.0,
         "mn": 0.001}
TORQUE = {"lbf-in": 4.4482216152605 * 25.4, "lbf-ft": 4.4482216152605 * 304.8,
          "n-m": 1000.0, "n-mm": 1.0, "kgf-cm": 9.80665 * 10.0, "kn-m": 1e6,
          "nm": 1000.0, "nmm": 1.0}
DIST = {"in": 25.4, "m": 1000.0, "cm": 10.0, "mm": 1.0, "ft": 304.8}


def rot(rx, ry, rz):
    """A = Rx Ry Rz (degrees), ATI's order (ftconfig.c): about x, then the new
    y, then the newest z."""
    cx, sx = math.cos(math.radians(rx)), math.sin(math.radians(rx))
    cy, sy = math.cos(math.radians(ry)), math.sin(math.radians(ry))
    cz, sz = math.cos(math.radians(rz)), math.sin(math.radians(rz))
    Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return Rx @ Ry @ Rz


def ft_transform(dx, dy, dz, rx, ry, rz):
    """6x6 matrix of F' = R^T F, T' = R^T (T - d x F): forces and torques
    seen in a frame displaced by d (mm) and rotated by R."""
    R = rot(rx, ry, rz)
    D = np.array([[0, -dz, dy], [dz, 0, -dx], [-dy, dx, 0]])  # D @ F = d x F
    M = np.zeros((6, 6))
    M[:3, :3] = R.T
    M[3:, 3:] = R.T
    M[3:, :3] = -R.T @ D
    return M


def load_cal(path, index=0, tool=None):
    root = ET.parse(path).getroot()
    cal = root.findall("Calibration")[index]
    fu = FORCE[cal.get("ForceUnits").lower()]
    tu = TORQUE[cal.get("TorqueUnits").lower()]
    du = DIST[cal.get("DistUnits").lower()]
    rows = []
    for ax in cal.findall("Axis"):
        vals = np.array([float(v) for v in ax.get("values").split()])
        rows.append(vals / float(ax.get("scale")))
    C = np.array(rows)
    C[:3] *= fu
    C[3:] *= tu
    bt = cal.find("BasicTransform")
    if bt is not None:
        d = [float(bt.get(k)) * du for k in ("Dx", "Dy", "Dz")]
        r = [float(bt.get(k)) for k in ("Rx", "Ry", "Rz")]
        C = ft_transform(*d, *r) @ C
    if tool is not None:
        C = ft_transform(*tool) @ C
    return C


def read_csv(path):
    if path.endswith(".npy"):
        # the same table, columns t_s, sg0..sg5, v_motor, v_shunt, trigger
        return None, np.load(path)
    with open(path) as f:
        header = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return header, data


def rising_edges(x, thr, start):
    i = np.nonzero((x[:-1] < thr) & (x[1:] >= thr))[0]
    pos = i + (thr - x[i]) / (x[i + 1] - x[i])
    return pos[pos >= start]


def phase_normalise(x, edges, M):
    """Every whole cycle between consecutive edges to M points (cycles x M)."""
    a, b = edges[:-1, None], edges[1:, None]
    p = a + (b - a) * np.arange(M)[None, :] / M
    return np.interp(p.ravel(), np.arange(len(x)), x).reshape(len(a), M)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rig", required=True)
    ap.add_argument("--freq", type=float, required=True)
    ap.add_argument("--order", type=int)
    ap.add_argument("--atten", type=float)
    ap.add_argument("--cutoff-mult", type=float)
    ap.add_argument("--cutoff-hz", type=float)
    ap.add_argument("--trace-out")
    ap.add_argument("--json", action="store_true", help="accepted for symmetry: output is JSON")
    ap.add_argument("reps", nargs="+")
    a = ap.parse_args()

    rig = configparser.ConfigParser(inline_comment_prefixes=("#", ";"))
    rig.read(a.rig)
    g = lambda s, k, d: rig.get(s, k, fallback=d)
    fs = float(g("daq", "rate_hz", "2000"))
    # CSV columns are named, in a fixed order: the rig's channel map is
    # the DAQ's, not the file's.
    gauges, ch_v, ch_i, ch_t = [0, 1, 2, 3, 4, 5], 6, 7, 8
    calpath = os.path.join(os.path.dirname(os.path.abspath(a.rig)), g("sensor", "calibration", ""))
    axis = "FxFyFzTxTyTz".index(g("sensor", "lift_axis", "Fz")) // 2
    sign = float(g("sensor", "lift_sign", "1"))
    r_shunt = float(g("power", "shunt_ohm", "0.1"))
    gain = float(g("power", "shunt_gain", "20"))
    thr = float(g("trigger", "threshold_v", "2.5"))
    tare_s = float(g("run", "tare_s", "0.5"))
    settle_s = float(g("run", "settle_s", "1.0"))
    order = a.order or int(g("filter", "order", "4"))
    atten = a.atten or float(g("filter", "atten_db", "40"))
    mult = a.cutoff_mult or float(g("filter", "cutoff_mult", "8"))
    cutoff_hz = a.cutoff_hz or (None if a.cutoff_mult else
                                (float(g("filter", "cutoff_hz", "0")) or None))

    tool = [float(g("sensor", k, "0")) for k in ("tool_dx_mm", "tool_dy_mm", "tool_dz_mm",
                                                   "tool_rx_deg", "tool_ry_deg", "tool_rz_deg")]
    C = load_cal(calpath, int(g("sensor", "calibration_index", "0")), tool)
    f = a.freq
    M = int(round(fs / f))
    lifts, powers = [], []
    for path in a.reps:
        header, d = read_csv(path)
        t, v = d[:, 0], d[:, 1:]
        csv_rate = 1.0 / np.median(np.diff(t))
        # DESIGN.md step 1: the tare window is the first floor(tare_s * rate)
        # samples, of the file's own samples before any rate change.
        ntare = int(math.floor(tare_s * csv_rate + 1e-9))
        bias = v[:ntare, gauges].mean(axis=0)
        if abs(csv_rate - fs) > 1e-6 * fs:
            from fractions import Fraction
            fr = Fraction(fs / csv_rate).limit_denominator(1000)
            # Step 5: each channel held at its first and last values
            # beyond its ends, so that no start-up transient enters.
            v = signal.resample_poly(v, fr.numerator, fr.denominator, axis=0, padtype="edge")
        g6 = v[:, gauges]
        F = (C @ (g6 - bias).T).T
        lift = sign * F[:, axis]
        p = v[:, ch_v] * v[:, ch_i] / (r_shunt * gain)
        e = rising_edges(v[:, ch_t], thr, (tare_s + settle_s) * fs)
        lifts.append(phase_normalise(lift, e, M))
        powers.append(phase_normalise(p, e, M))
    nc = min(len(x) for x in lifts)
    L = np.array([x[:nc] for x in lifts])  # R x Nc x M
    P = np.array([x[:nc] for x in powers])
    ens = L.mean(axis=0).ravel()
    pens = P.mean(axis=0).ravel()
    rate = M * f
    stop = cutoff_hz if cutoff_hz else mult * f
    sos = signal.cheby2(order, atten, stop, fs=rate, output="sos")
    # cycle-locked: extend circularly by whole cycles, enough for the
    # impulse response to die out, then forward-backward with no padding
    radius = max(abs(signal.sos2zpk(sos)[1]))
    need = int(math.ceil(math.log(1e-12) / math.log(radius))) + 10 * order
    k = int(math.ceil(need / M))
    big = ens[(np.arange(len(ens) + 2 * k * M) - k * M) % len(ens)]
    yf = signal.sosfiltfilt(sos, big, padlen=0)[k * M: k * M + len(ens)]
    R = len(a.reps)
    rep_means = L.reshape(R, -1).mean(axis=1)
    rep_power = P.reshape(R, -1).mean(axis=1)
    rep_lpw = rep_means / rep_power
    tq = stats.t.ppf(0.975, R - 1) if R > 1 else float("nan")
    rep_peak = []
    for Lr in L:
        xr = Lr.ravel()
        br = xr[(np.arange(len(xr) + 2 * k * M) - k * M) % len(xr)]
        rep_peak.append(signal.sosfiltfilt(sos, br, padlen=0)[k * M: k * M + len(xr)].max())
    ci95_of = lambda v: float(tq * np.std(v, ddof=1) / math.sqrt(R)) if R > 1 else None
    sd = float(np.std(rep_means, ddof=1))
    ci = float(stats.t.ppf(0.975, R - 1) * sd / math.sqrt(R))
    mean_lift = float(ens.mean())
    mean_power = float(pens.mean())
    out = {
        "mean_lift_n": mean_lift, "peak_lift_n": float(yf.max()), "min_lift_n": float(yf.min()),
        "rep_mean_lift_n": [float(v) for v in rep_means], "rep_sd_n": sd, "ci95_n": ci,
        "mean_power_w": mean_power, "energy_per_cycle_j": mean_power / f,
        "lift_per_watt": mean_lift / mean_power,
        "power_loading_g_per_w": mean_lift * 1000 / 9.80665 / mean_power,
        "peak_lift_ci95_n": ci95_of(np.array(rep_peak)), "lift_per_watt_ci95": ci95_of(rep_lpw),
        "power_loading_ci95_g_per_w": ci95_of(rep_lpw * 1000 / 9.80665),
        "cycles": nc, "samples_per_cycle": M, "freq_hz": f,
    }
    if a.trace_out:
        n = np.arange(len(yf))
        np.savetxt(a.trace_out, np.column_stack([n / M, n / rate, yf]), delimiter=",",
                   header="phase,t_s,lift_n", comments="", fmt="%.17g")
    json.dump(out, sys.stdout, indent=1)
    print()


if __name__ == "__main__":
    main()
