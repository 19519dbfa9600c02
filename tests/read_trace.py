#!/usr/bin/python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Reads a wingbench trace file with NumPy alone, following
schemas/trace-format.md and nothing else (no wingbench code): the proof that
the document is enough.

    read_trace.py [--csv REF.csv] [--check-recipe trace-format.md] TRACE

prints the header and how the trace ends as one JSON document on stdout.
--csv compares the frames with a CSV of the exchange format (a header line
"t_s,<channel>,...", one row a frame): the channels named in the CSV must
hold the very same doubles, bit for bit, t_s must be frame / rate.
--check-recipe runs the NumPy recipe of the document and checks that it
reads the same frames.

Exit status: 0 read (and equal), 1 the CSV differs, 2 the trace cannot be
read (corrupt, damaged header, newer major version: the reason on stderr).
"""

import argparse
import datetime
import hashlib
import json
import re
import struct
import sys
import zlib

import numpy as np

READER_MAJOR = 1
MAGIC = b"WBTRACE\0"
CHANNEL_DTYPE = np.dtype([("name", "S32"), ("unit", "S16"),
                          ("daq_channel", "<u4"), ("reserved", "V12")])
TEXTS = ("calibration_serial", "software_version", "params_json", "rig_text")


class TraceError(Exception):
    pass


def crc32(data):
    # CRC-32/ISO-HDLC, zlib's
    return zlib.crc32(data) & 0xFFFFFFFF


def read_trace(data):
    """Returns (header dict, frames as an (n, C) float64 array, status dict)."""
    mv = memoryview(data)
    size = len(data)
    if size == 0:
        raise TraceError("empty file")
    if data[:min(size, 8)] != MAGIC[:min(size, 8)]:
        raise TraceError("header: not a wingbench trace (bad magic)")
    if size < 20:
        raise TraceError("header: truncated within the header")
    major, minor, H = struct.unpack_from("<3I", data, 8)
    if major == 0:
        raise TraceError("header: format version 0 is invalid")
    if major > READER_MAJOR:
        raise TraceError(f"header: format version {major} is newer than this "
                         f"reader ({READER_MAJOR})")
    if H % 8 or H < 80:
        raise TraceError(f"header: header size {H} is invalid")
    if size < H:
        raise TraceError("header: truncated within the header")
    if crc32(mv[:H - 4]) != struct.unpack_from("<I", data, H - 4)[0]:
        raise TraceError("header: checksum mismatch")
    (C,) = struct.unpack_from("<I", data, 20)
    (rate,) = struct.unpack_from("<d", data, 24)
    oversampling, F = struct.unpack_from("<2I", data, 32)
    (t0,) = struct.unpack_from("<q", data, 40)
    cal_sha = bytes(data[48:80])
    if not 1 <= C <= 256 or 80 + 64 * C > H - 4:
        raise TraceError(f"header: channel count {C} is out of range")
    if not (np.isfinite(rate) and rate > 0) or oversampling < 1 or F < 1:
        raise TraceError("header: bad rate, oversampling or frames per block")
    table = np.frombuffer(data, CHANNEL_DTYPE, count=C, offset=80)
    channels = []
    for c, rec in enumerate(table):
        raw = bytes(data[80 + 64 * c:80 + 64 * c + 48])
        if b"\0" not in raw[:32] or b"\0" not in raw[32:48]:
            raise TraceError(f"header: channel {c}: field not NUL-terminated")
        name = rec["name"].decode("utf-8", "replace")
        if not name:
            raise TraceError(f"header: channel {c}: empty name")
        channels.append({"name": name,
                         "unit": rec["unit"].decode("utf-8", "replace"),
                         "daq_channel": int(rec["daq_channel"])})
    names = [ch["name"] for ch in channels]
    if len(set(names)) != len(names):
        raise TraceError("header: two channels have the same name")
    p = 80 + 64 * C
    texts = {}
    for key in TEXTS:
        if p + 4 > H - 4:
            raise TraceError(f"header: {key} runs past the header")
        (n,) = struct.unpack_from("<I", data, p)
        if p + 4 + n > H - 4:
            raise TraceError(f"header: {key} runs past the header")
        raw = bytes(data[p + 4:p + 4 + n])
        if b"\0" in raw:
            raise TraceError(f"header: {key} contains a NUL byte")
        texts[key] = raw.decode("utf-8", "replace")
        p += 4 + n

    header = {
        "format_version": [major, minor],
        "header_size": H,
        "channels": channels,
        "sample_rate_hz": rate,
        "oversampling": oversampling,
        "frames_per_block": F,
        "start_time_ns": t0,
        "start_time_utc": utc(t0),
        "calibration_sha256": cal_sha.hex(),
        **texts,
    }

    # The blocks, as "Reading, and telling truncation from corruption" says.
    parts, p, seq, frames = [], H, 0, 0
    status = {"tail": None, "end_time_ns": None, "elapsed_ns": None}
    while True:
        rest = size - p
        where = f"block {seq} at byte {p}"
        if rest == 0:
            status["tail"] = "open"
            break
        if rest < 32 or crc32(mv[p:p + 24]) != struct.unpack_from("<I", data, p + 24)[0]:
            if not any(mv[p:]):
                status["tail"] = "zeros"
                break
            if rest < 32:
                status["tail"] = "partial"
                break
            raise TraceError(f"{where}: block header checksum mismatch")
        kind, n, s, first, _, pcrc = struct.unpack_from("<4sIQQII", data, p)
        if kind not in (b"WBDA", b"WBEN"):
            raise TraceError(f"{where}: unknown block type {kind.hex(' ')}")
        if s != seq:
            raise TraceError(f"{where}: sequence number {s}, expected {seq}")
        if first != frames:
            raise TraceError(f"{where}: frames before it {first}, expected {frames}")
        if kind == b"WBDA" and not 1 <= n <= F:
            raise TraceError(f"{where}: frame count {n} is out of range (1 to {F})")
        if kind == b"WBEN" and n != 0:
            raise TraceError(f"{where}: end block has a frame count ({n})")
        length = 32 + (16 if kind == b"WBEN" else 8 * C * n)
        if rest < length:
            status["tail"] = "partial"
            break
        if crc32(mv[p + 32:p + length]) != pcrc:
            raise TraceError(f"{where}: checksum mismatch")
        if kind == b"WBEN":
            if rest > length:
                raise TraceError(f"{where}: {rest - length} bytes follow the end block")
            end_ns, elapsed_ns = struct.unpack_from("<2q", data, p + 32)
            status.update(tail="closed", end_time_ns=end_ns, elapsed_ns=elapsed_ns)
            p += length
            break
        parts.append(np.frombuffer(data, "<f8", C * n, p + 32).reshape(n, C))
        p, seq, frames = p + length, seq + 1, frames + n

    x = np.concatenate(parts) if parts else np.zeros((0, C), "<f8")
    status.update(blocks=seq, frames=frames, file_bytes=size, valid_bytes=p,
                  closed=status["tail"] == "closed",
                  truncated=status["tail"] != "closed",
                  sha256=hashlib.sha256(data).hexdigest())
    return header, x, status


def utc(ns):
    try:
        t = datetime.datetime.fromtimestamp(ns // 10**9, datetime.timezone.utc)
        return t.strftime("%Y-%m-%dT%H:%M:%S") + f".{ns % 10**9:09d}Z"
    except (OverflowError, OSError, ValueError):
        return None


def compare_csv(path, header, x):
    """Exact comparison of the frames with a CSV; returns a dict."""
    with open(path, encoding="utf-8") as f:
        cols = f.readline().rstrip("\r\n").split(",")
        rows = np.loadtxt(f, delimiter=",", dtype="<f8", ndmin=2)
    names = [ch["name"] for ch in header["channels"]]
    result = {"rows": int(rows.shape[0]), "mismatches": 0, "problems": []}
    if rows.shape[0] != x.shape[0]:
        result["problems"].append(f"{rows.shape[0]} rows, the trace has {x.shape[0]} frames")
    else:
        for j, col in enumerate(cols):
            if col == "t_s":
                t = np.arange(x.shape[0]) / header["sample_rate_hz"]
                bad = np.abs(rows[:, j] - t) > 1e-12 * np.maximum(1.0, np.abs(t))
            elif col in names:
                want = np.ascontiguousarray(x[:, names.index(col)]).view("<u8")
                bad = np.ascontiguousarray(rows[:, j]).view("<u8") != want
            else:
                result["problems"].append(f"column {col} is not a channel")
                continue
            k = int(np.count_nonzero(bad))
            if k:
                i = int(np.argmax(bad))
                result["problems"].append(f"column {col}: {k} values differ, the first "
                                          f"in row {i + 1}")
                result["mismatches"] += k
    result["equal"] = not result["problems"]
    return result


def check_recipe(doc_path, trace_path, x, status):
    """Runs the document's NumPy recipe; True when it reads what we read."""
    with open(doc_path, encoding="utf-8") as f:
        doc = f.read()
    m = re.search(r"## Reading with NumPy\s+```python\n(.*?)```", doc, re.S)
    if not m:
        raise TraceError(f"{doc_path}: no NumPy recipe")
    scope = {}
    exec(compile(m.group(1), doc_path, "exec"), scope)
    r = scope["read_trace"](trace_path)
    return (r["closed"] == status["closed"] and r["frames"].shape == x.shape
            and bool(np.array_equal(r["frames"].view("<u8"), x.view("<u8")))
            and r["sha256"] == status["sha256"])


def describe(header, status):
    """What this program prints of a trace: its header, its run's
    parameters (params, None when not JSON) and how it ends."""
    out = dict(header)
    try:
        out["params"] = json.loads(header["params_json"])
    except ValueError:
        out["params"] = None
    out.update(status)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("trace")
    ap.add_argument("--csv", help="compare the frames with this CSV")
    ap.add_argument("--check-recipe", metavar="DOC",
                    help="check the NumPy recipe of trace-format.md")
    a = ap.parse_args()
    try:
        with open(a.trace, "rb") as f:
            data = f.read()
        header, x, status = read_trace(data)
    except (OSError, TraceError) as e:
        print(f"read_trace.py: {a.trace}: {e}", file=sys.stderr)
        return 2
    out = describe(header, status)
    rc = 0
    if a.check_recipe:
        out["recipe_agrees"] = check_recipe(a.check_recipe, a.trace, x, status)
        rc = rc or (0 if out["recipe_agrees"] else 1)
    if a.csv:
        out["csv"] = compare_csv(a.csv, header, x)
        rc = rc or (0 if out["csv"]["equal"] else 1)
    json.dump(out, sys.stdout, indent=1)
    sys.stdout.write("\n")
    return rc


if __name__ == "__main__":
    sys.exit(main())
