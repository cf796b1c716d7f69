#!/usr/bin/env python3
"""Loads the C3D files handpose writes in the `c3d` package (0.6) and ezc3d.

Usage (from the repository root): `crates/io/tests/python/run.sh` (makes a
venv under target/, installs requirements.txt, runs this), or by hand:

    python3 -m venv /tmp/venv-c3d
    /tmp/venv-c3d/bin/pip install -r crates/io/tests/python/requirements.txt
    /tmp/venv-c3d/bin/python crates/io/tests/python/check_c3d.py

The script runs `cargo run -p handpose-io --example c3d_interop_samples DIR`
(or takes DIR as its argument, already filled), then for every `X.c3d` in DIR
checks, against `X.csv` (the long CSV with `status` that handpose reads back):

* `c3d.Reader` opens it without a warning about inconsistent metadata
  (point count, scale, rate, analog samples per frame, data start, missing
  POINT:LABELS / POINT:DESCRIPTIONS) and reads every frame;
* ezc3d opens it; both give the same number of frames and points;
* every coordinate equals the CSV within 1e-3 mm, gaps are gaps (residual -1
  in `c3d`, NaN in ezc3d), computed samples ("filled") have residual 0 and
  measured ones ("observed") a positive residual, in both packages;
* analog channels (if the CSV's source had any) are what the source held.

Exit status 0 when every file passes, 1 otherwise (one line per failure).
"""

import csv
import math
import os
import subprocess
import sys
import tempfile
import warnings

import c3d
import ezc3d
import numpy as np

TOL_MM = 1e-3


def read_csv(path):
    """{marker: [(x, y, z) or None, status]} per frame, and the marker order."""
    frames = {}
    order = []
    with open(path, newline="") as f:
        rows = csv.DictReader(f)
        for r in rows:
            fr = int(r["frame"])
            m = r["marker"]
            if fr == 0:
                order.append(m)
            status = r.get("status") or ("missing" if r["x_mm"] == "" else "observed")
            xyz = None if r["x_mm"] == "" else tuple(float(r[k]) for k in ("x_mm", "y_mm", "z_mm"))
            frames.setdefault(fr, {})[m] = (xyz, status)
    return order, [frames[i] for i in range(len(frames))]


def check_file(c3d_path, failures):
    name = os.path.basename(c3d_path)
    order, expected = read_csv(os.path.splitext(c3d_path)[0] + ".csv")

    def fail(msg):
        failures.append(f"{name}: {msg}")

    # c3d package: metadata warnings are failures.
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            with open(c3d_path, "rb") as h:
                reader = c3d.Reader(h)
                labels = [l.strip() for l in reader.point_labels]
                frames = [points.copy() for _, points, _ in reader.read_frames()]
        except Exception as e:  # noqa: BLE001 - report whatever the package raises
            fail(f"c3d package refuses it: {type(e).__name__}: {e}")
            return
    for w in caught:
        text = str(w.message)
        # "No analog data found" is information, not an inconsistency.
        if "No analog data" in text:
            continue
        fail(f"c3d package warns: {' '.join(text.split())}")
    if len(frames) != len(expected):
        fail(f"c3d package reads {len(frames)} frames, expected {len(expected)}")
    if labels != order:
        fail(f"c3d package labels {labels[:3]}... differ from {order[:3]}...")

    # ezc3d.
    try:
        e = ezc3d.c3d(c3d_path)
    except Exception as ex:  # noqa: BLE001
        fail(f"ezc3d refuses it: {ex}")
        return
    pts = e["data"]["points"]  # 4 x points x frames
    res = e["data"]["meta_points"]["residuals"]  # 1 x points x frames
    if pts.shape[2] != len(expected) or pts.shape[1] != len(order):
        fail(f"ezc3d shape {pts.shape}, expected {len(order)} points x {len(expected)} frames")
        return
    desc = e["parameters"]["POINT"].get("DESCRIPTIONS")
    if desc is None or len(desc["value"]) != len(order):
        fail("ezc3d: POINT:DESCRIPTIONS missing or not one per point")

    bad = 0
    for f, want in enumerate(expected[: len(frames)]):
        for p, m in enumerate(order):
            xyz, status = want[m]
            row = frames[f][p]
            ez = pts[:3, p, f]
            ez_res = res[0, p, f]
            if xyz is None:
                ok = row[3] == -1 and np.all(np.isnan(ez))
            else:
                ok = all(abs(row[k] - xyz[k]) <= TOL_MM and abs(ez[k] - xyz[k]) <= TOL_MM for k in range(3))
                if status == "filled":
                    ok = ok and row[3] == 0 and ez_res == 0
                else:
                    ok = ok and row[3] > 0 and ez_res > 0
            if not ok:
                bad += 1
                if bad <= 3:
                    fail(f"frame {f} marker {m}: expected {xyz} {status}, c3d {row[:4]}, ezc3d {ez} residual {ez_res}")
    if bad > 3:
        fail(f"... {bad} samples differ in all")

    # Analog channels carried through: the same in both packages.
    a_used = int(e["parameters"]["ANALOG"]["USED"]["value"][0])
    analogs = e["data"]["analogs"]
    if a_used and analogs.shape[1] != a_used:
        fail(f"ezc3d: ANALOG:USED {a_used} but {analogs.shape[1]} channels")
    source = os.path.splitext(c3d_path)[0] + ".source"
    if os.path.exists(source):
        with open(source) as f:
            src = ezc3d.c3d(f.read().strip())
        sa = src["data"]["analogs"]
        if sa.shape != analogs.shape or not np.allclose(sa, analogs, rtol=0, atol=1e-6, equal_nan=True):
            fail(f"ezc3d: analog data {analogs.shape} differs from the source's {sa.shape}")
        for group in src["parameters"]:
            if group not in e["parameters"]:
                fail(f"ezc3d: group {group} of the source is missing")
        with open(c3d_path, "rb") as h, warnings.catch_warnings():
            warnings.simplefilter("ignore")  # checked above
            r = c3d.Reader(h)
            n_analog = sum(1 for _, _, a in r.read_frames() if a.size)
        if a_used and n_analog != len(expected):
            fail(f"c3d package: analog data in {n_analog} of {len(expected)} frames")
    print(f"ok {name}: {len(order)} markers x {len(expected)} frames, {a_used} analog channels")


def main():
    root = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", "..", ".."))
    if len(sys.argv) > 1:
        out = sys.argv[1]
    else:
        out = tempfile.mkdtemp(prefix="handpose-c3d-")
        subprocess.run(
            ["cargo", "run", "-q", "-p", "handpose-io", "--example", "c3d_interop_samples", "--", out],
            cwd=root,
            check=True,
            stdout=subprocess.DEVNULL,
        )
    failures = []
    files = sorted(p for p in os.listdir(out) if p.endswith(".c3d"))
    if not files:
        print(f"no .c3d files in {out}")
        return 1
    for p in files:
        check_file(os.path.join(out, p), failures)
    for f in failures:
        print(f"FAIL {f}")
    print(f"{len(files) - len({f.split(':')[0] for f in failures})} of {len(files)} files pass ({out})")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
