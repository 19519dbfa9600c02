"""Generates a run as the test stand would record it, in the files wingbench
reads: an ATI calibration file (version 1.0 or 1.1, in N, lbf or kgf
units, a random basic transform), a rig file and CSV repetitions (at the
rig's rate or another), for tests across the working range.

usage: simrun.py DIR --freq HZ [--reps N] [--units N|lbf|kgf] [--version 1.0|1.1]
                 [--csv-rate HZ] [--rig-rate HZ] [--seed S] [--measure S]
                 [--lift-axis Fz] [--lift-sign 1] [--tool]
Prints the truth (noise-free mean lift and mean power) as JSON.
"""
import argparse
import json
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import analyse_scipy as oracle  # noqa: E402

UNITS = {"N": ("N", "N-mm", "mm"), "lbf": ("lbf", "lbf-in", "in"), "kgf": ("kgf", "kgf-cm", "cm")}


def write_cal(path, rng, units, version):
    fu, tu, du = UNITS[units]
    # A Nano17-like basic matrix in N and N-mm per volt, then in the file's units.
    B = rng.uniform(-3, 3, (6, 6))
    B[:3] += np.diag(rng.uniform(8, 12, 3)) @ np.eye(3, 6)
    B[3:] += np.diag(rng.uniform(80, 120, 3)) @ np.eye(3, 6, 3)
    B[:3] /= oracle.FORCE[fu.lower()]
    B[3:] /= oracle.TORQUE[tu.lower()]
    scale = [rng.uniform(1, 6)] * 3 + [rng.uniform(0.5, 2)] * 3
    d = rng.uniform(-10, 10, 3) / oracle.DIST[du.lower()]
    r = rng.uniform(-30, 30, 3)
    rated = [25, 25, 35, 250, 250, 250]
    lines = ['<?xml version="1.0" encoding="utf-8"?>',
             f'<FTSensor Serial="FT{rng.integers(10000, 99999)}" BodyStyle="Nano17" Family="DAQ" '
             f'NumGages="6" CalFileVersion="{version}">',
             f'  <Calibration PartNumber="SI-25-0.25" CalDate="1/2/2026" ForceUnits="{fu}" '
             f'TorqueUnits="{tu}" DistUnits="{du}" OutputMode="Ground Referenced Differential">']
    names = ["Fx", "Fy", "Fz", "Tx", "Ty", "Tz"]
    for i in range(6):
        vals = " ".join(f"{v * scale[i]:.12g}" for v in B[i])
        lines.append(f'    <Axis Name="{names[i]}" values="{vals}" max="{rated[i]}" scale="{scale[i]:.15g}"/>')
    lines.append(f'    <BasicTransform Dx="{d[0]:.12g}" Dy="{d[1]:.12g}" Dz="{d[2]:.12g}" '
                 f'Rx="{r[0]:.12g}" Ry="{r[1]:.12g}" Rz="{r[2]:.12g}"/>')
    if version == "1.1":
        du_mm = oracle.DIST[du.lower()]
        fuN, tuN = oracle.FORCE[fu.lower()], oracle.TORQUE[tu.lower()]
        U = np.vstack([B[:3] * fuN, B[3:] * tuN])
        U = oracle.ft_transform(*(d * du_mm), *r) @ U
        U[:3] /= fuN
        U[3:] /= tuN
        for i in range(6):
            vals = " ".join(f"{v:.5f}" for v in U[i])
            lines.append(f'    <UserAxis Name="{names[i]}" values="{vals}" max="{rated[i]}"/>')
    lines += ["  </Calibration>", "</FTSensor>", ""]
    with open(path, "w") as f:
        f.write("\n".join(lines))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("dir")
    ap.add_argument("--freq", type=float, required=True)
    ap.add_argument("--reps", type=int, default=10)
    ap.add_argument("--units", default="N", choices=UNITS)
    ap.add_argument("--version", default="1.1", choices=["1.0", "1.1"])
    ap.add_argument("--rig-rate", type=float, default=2000.0)
    ap.add_argument("--csv-rate", type=float)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--tare", type=float, default=0.5)
    ap.add_argument("--settle", type=float, default=1.0)
    ap.add_argument("--measure", type=float, default=3.0)
    ap.add_argument("--lift-axis", default="Fz")
    ap.add_argument("--lift-sign", type=int, default=1)
    ap.add_argument("--tool", action="store_true", help="a random tool transform in the rig file")
    ap.add_argument("--noise", type=float, default=2e-4, help="gauge noise, V rms")
    a = ap.parse_args()
    rng = np.random.default_rng(a.seed)
    os.makedirs(a.dir, exist_ok=True)
    cal = os.path.join(a.dir, "sensor.cal")
    write_cal(cal, rng, a.units, a.version)

    tool = [0.0] * 6
    rig = ["[daq]", f"rate_hz = {a.rig_rate:g}", "[sensor]", "calibration = sensor.cal",
           f"lift_axis = {a.lift_axis}", f"lift_sign = {a.lift_sign}"]
    if a.tool:
        tool = list(rng.uniform(-5, 5, 3)) + list(rng.uniform(-20, 20, 3))
        keys = ("tool_dx_mm", "tool_dy_mm", "tool_dz_mm", "tool_rx_deg", "tool_ry_deg", "tool_rz_deg")
        rig += [f"{k} = {v:.9g}" for k, v in zip(keys, tool)]
    rig += ["[power]", "shunt_ohm = 0.1", "shunt_gain = 20", "[trigger]", "threshold_v = 2.5",
            "[run]", f"tare_s = {a.tare:g}", f"settle_s = {a.settle:g}", f"measure_s = {a.measure:g}",
            f"repetitions = {a.reps}", ""]
    with open(os.path.join(a.dir, "rig.ini"), "w") as f:
        f.write("\n".join(rig))

    C = oracle.load_cal(cal, 0, tool)
    Cinv = np.linalg.inv(C)
    axis = "FxFyFzTxTyTz".index(a.lift_axis) // 2
    rate = a.csv_rate or a.rig_rate
    n = int(round((a.tare + a.settle + a.measure) * rate))
    t = np.arange(n) / rate
    f_true = a.freq * (1 + rng.uniform(-0.003, 0.003))
    lift0 = rng.uniform(0.05, 0.5)
    harm = [(rng.uniform(0.3, 1.5) / h, rng.uniform(0, 2 * np.pi)) for h in range(1, 5)]
    v0, va, i0, ia = rng.uniform(3, 6), rng.uniform(0, 0.5), rng.uniform(0.05, 0.2), rng.uniform(0, 0.05)
    truth_lift, truth_power = lift0, v0 * i0 + va * ia / 2
    bias = rng.uniform(-0.2, 0.2, 6)
    for r in range(a.reps):
        on = t >= a.tare
        ph0 = rng.uniform(0, 1)
        cyc = (t - a.tare) * f_true + ph0
        phase = cyc - np.floor(cyc)
        F = np.zeros((6, n))
        for k in range(6):
            F[k] = 0.05 * np.sin(2 * np.pi * phase * (k + 1) + k)
        L = lift0 + rng.normal(0, 0.005) + sum(A * np.sin(2 * np.pi * h * phase + p)
                                                for h, (A, p) in enumerate(harm, start=1))
        F[axis] = a.lift_sign * L
        F *= on
        v = Cinv @ F + bias[:, None] + rng.normal(0, a.noise, (6, n))
        s = np.sin(2 * np.pi * phase)
        vm = np.where(on, v0 + va * s, 0.0)
        vs = np.where(on, (i0 + ia * s) * 0.1 * 20, 0.0) + rng.normal(0, 1e-4, n)
        trig = np.where(on & (phase < 0.1), 5.0, 0.0)
        data = np.column_stack([t, v.T, vm, vs, trig])
        path = os.path.join(a.dir, f"rep{r + 1:02d}.csv")
        with open(path, "w") as f:
            f.write("t_s,sg0,sg1,sg2,sg3,sg4,sg5,v_motor,v_shunt,trigger\n")
            np.savetxt(f, data, fmt=["%.10g"] + ["%.8g"] * 9, delimiter=",")
    json.dump({"mean_lift_n": truth_lift, "mean_power_w": truth_power, "freq_hz": a.freq,
               "true_freq_hz": f_true}, sys.stdout)
    print()


if __name__ == "__main__":
    main()
