#!/usr/bin/env python3
"""Interop check (issue #9): handpose's outputs loaded in the tools labs already use.

Converts, calibrates and tracks the vendored real excerpt
(fixtures/hand_embodiment/recording_excerpt.tsv) and the three vendor C3D files
(../shared/data/c3d-samples/*.c3d, skipped when absent), then loads every output in

* OpenSim 4.6: every TRC in TimeSeriesTableVec3 and MarkersReference, joints.mot in
  TimeSeriesTable, `handpose model --osim` in Model + initSystem(); the .mot drives the
  .osim: with a frame's coordinates, the model's markers lie on the tracked markers;
* ezc3d and the `c3d` package: every C3D we write, values equal to our CSV within
  1e-3 mm, gaps as NaN;
* pandas: joints.csv has every DOF as float64, markers.csv its contract's columns;
* bvhio: pose.bvh parses with one frame per tracked frame;
* `handpose fill`'s TRC in OpenSim and its C3D in ezc3d and `c3d`, the filled samples with
  residual 0 exactly where our CSV says `filled` (issue #12);
* a TRC that OpenSim's TRCFileAdapter wrote, with a gap: `inspect` and `fill`'s gaps.csv
  number its frames as its Frame# column does (session 16).

The whole real recording (../shared/data/hand_embodiment/recording.tsv) goes through the
same checks when it is there. The vendor C3D files hold no hand, so they are converted
(and their C3D / TRC loaded) but not calibrated or tracked.

Usage: check.py HANDPOSE_BINARY WORKDIR. Exit 0 when every check passes, 1 otherwise.
"""

import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd

import checks
from checks import check, hp

ROOT = Path(__file__).resolve().parents[2]
EXCERPT = ROOT / "fixtures/hand_embodiment/recording_excerpt.tsv"
VENDOR = ROOT.parent / "shared/data/c3d-samples"
REAL = ROOT.parent / "shared/data/hand_embodiment/recording.tsv"
DOF = [
    "wrist_tx", "wrist_ty", "wrist_tz", "wrist_rx", "wrist_ry", "wrist_rz",
    "thumb_cmc_flex", "thumb_cmc_abd", "thumb_mcp_flex", "thumb_mcp_abd", "thumb_ip_flex",
] + [f"{d}_{j}" for d in ["index", "middle", "ring", "little"]
     for j in ["mcp_flex", "mcp_abd", "pip_flex", "dip_flex"]]


def long_csv(path):
    """Our marker CSV as {marker: (frames x 3) array with NaN gaps}."""
    df = pd.read_csv(path)
    out = {}
    for name, g in df.groupby("marker", sort=False):
        g = g.sort_values("frame")
        out[name] = g[["x_mm", "y_mm", "z_mm"]].to_numpy(dtype=float)
    return out


def same_points(a, b, tol=1e-3):
    """Equal within tol where both are present, and NaN at the same places."""
    if a.shape != b.shape:
        return False, f"shape {a.shape} vs {b.shape}"
    na, nb = np.isnan(a).any(axis=1), np.isnan(b).any(axis=1)
    if not np.array_equal(na, nb):
        return False, f"gaps differ: {int(na.sum())} vs {int(nb.sum())}"
    ok = ~na
    if ok.any():
        d = np.abs(a[ok] - b[ok]).max()
        if d > tol:
            return False, f"max difference {d} mm"
    return True, ""


def check_c3d(c3d_path, csv_path):
    ref = long_csv(csv_path)
    import ezc3d
    e = ezc3d.c3d(str(c3d_path))
    labels = e["parameters"]["POINT"]["LABELS"]["value"]
    pts = e["data"]["points"]  # 4 x markers x frames
    scale = {"mm": 1.0, "cm": 10.0, "m": 1000.0}.get(
        e["parameters"]["POINT"]["UNITS"]["value"][0].strip(), 1.0)
    bad = []
    for i, name in enumerate(labels):
        name = name.strip()
        if name not in ref:
            bad.append(f"{name} not in CSV")
            continue
        ok, why = same_points(pts[:3, i, :].T * scale, ref[name])
        if not ok:
            bad.append(f"{name}: {why}")
    check(not bad and len(labels) == len(ref), f"ezc3d reads {c3d_path.name} = CSV {bad[:3]}")

    import c3d as c3dpkg
    with open(c3d_path, "rb") as f:
        reader = c3dpkg.Reader(f)
        labels = [l.strip() for l in reader.point_labels]
        frames = []
        for _, points, _ in reader.read_frames():
            p = points[:, :3].astype(float).copy()
            p[points[:, 3] < 0] = np.nan  # residual -1: no sample
            frames.append(p)
    arr = np.stack(frames)  # frames x markers x 3
    bad = []
    for i, name in enumerate(labels):
        if name not in ref:
            bad.append(f"{name} not in CSV")
            continue
        ok, why = same_points(arr[:, i, :] * scale, ref[name])
        if not ok:
            bad.append(f"{name}: {why}")
    check(not bad, f"c3d package reads {c3d_path.name} = CSV {bad[:3]}")


def check_computed(c3d_path, csv_path):
    """ezc3d sees the filled samples (our CSV's `status` `filled`) as computed: residual 0
    exactly there, and at no measured sample (issue #12)."""
    import ezc3d
    df = pd.read_csv(csv_path)
    e = ezc3d.c3d(str(c3d_path))
    labels = [l.strip() for l in e["parameters"]["POINT"]["LABELS"]["value"]]
    res = e["data"]["meta_points"]["residuals"][0]  # markers x frames
    bad = []
    filled = 0
    for name, g in df.groupby("marker", sort=False):
        i = labels.index(name)
        g = g.sort_values("frame")
        want = (g["status"] == "filled").to_numpy()
        present = g["x_mm"].notna().to_numpy()
        got = (res[i, :] == 0) & present
        filled += int(want.sum())
        if not np.array_equal(want, got):
            bad.append(f"{name}: {int(want.sum())} filled vs {int(got.sum())} residual 0")
    check(not bad and filled > 0,
          f"ezc3d: {c3d_path.name}'s {filled} filled samples have residual 0, no other {bad[:3]}")


def check_fill(src, d, model_json):
    """`handpose fill` to TRC (OpenSim) and C3D (ezc3d, c3d) with the computed samples marked."""
    for ext in ["trc", "c3d", "csv"]:
        hp("fill", src, "--model", model_json, "-o", d / f"fill.{ext}", cwd=d)
    check_trc(d / "fill.trc")
    check_c3d(d / "fill.c3d", d / "fill.csv")
    check_computed(d / "fill.c3d", d / "fill.csv")


def check_trc(trc_path):
    import opensim as osim
    try:
        t = osim.TimeSeriesTableVec3(str(trc_path))
        check(t.getNumRows() > 0, f"OpenSim TimeSeriesTableVec3 loads {trc_path.name} "
                                  f"({t.getNumRows()} rows, {t.getNumColumns()} markers)")
    except Exception as ex:  # noqa: BLE001 - report every OpenSim refusal
        check(False, f"OpenSim TimeSeriesTableVec3 loads {trc_path.name}: {ex}")
    try:
        r = osim.MarkersReference(str(trc_path), osim.SetMarkerWeights())
        check(r.getNumRefs() > 0, f"OpenSim MarkersReference loads {trc_path.name} "
                                  f"({r.getNumRefs()} markers)")
    except Exception as ex:  # noqa: BLE001
        check(False, f"OpenSim MarkersReference loads {trc_path.name}: {ex}")


def check_opensim_written_trc(src_trc, d, model_json):
    """A TRC as OpenSim's TRCFileAdapter writes it (OrigDataStartFrame 0, rows numbered from
    1), with a gap: `inspect` and `fill`'s gaps.csv give the file's own Frame# numbers
    (session 16: they were one less, from OrigDataStartFrame)."""
    import opensim as osim
    t = osim.TimeSeriesTableVec3(str(src_trc))
    col = list(t.getColumnLabels()).index("thumb_tip")
    for row in range(100, 120):
        t.updRowAtIndex(row)[col] = osim.Vec3(math.nan, math.nan, math.nan)
    written = d / "opensim_written.trc"
    osim.TRCFileAdapter().write(t, str(written))
    rows = [l.split("\t") for l in written.read_text().splitlines()[5:] if l.strip()]
    frame_of = {k: int(r[0]) for k, r in enumerate(rows)}
    import json
    info = json.loads(hp("inspect", written, "--json", cwd=d).stdout)
    check(info["first_frame_in_file"] == frame_of[0],
          f"inspect: OpenSim's TRC starts at its Frame# {frame_of[0]} "
          f"(got {info['first_frame_in_file']})")
    hp("fill", written, "--model", model_json, "-o", d / "opensim_filled.trc", cwd=d)
    g = pd.read_csv(d / "opensim_filled.gaps.csv")
    gap = g[g["marker"] == "thumb_tip"].iloc[0]
    check(gap["first_frame"] == 100 and gap["first_frame_in_file"] == frame_of[100],
          f"fill's gaps.csv: the gap in OpenSim's TRC at Frame# {frame_of[100]} "
          f"(got {gap['first_frame_in_file']})")


def check_track_dir(out, work, model_json):
    import opensim as osim
    # pandas: every DOF a float64 column.
    j = pd.read_csv(out / "joints.csv")
    bad = [c for c in DOF if j[c].dtype != np.float64]
    check(list(j.columns) == ["frame", "time_s", *DOF] and not bad,
          f"pandas: joints.csv columns and every DOF float64 (not: {bad})")
    m = pd.read_csv(out / "markers.csv")
    check(list(m.columns) == ["frame", "time_s", "marker", "x_mm", "y_mm", "z_mm", "status"]
          and set(m["status"]) <= {"observed", "predicted", "missing"},
          "pandas: markers.csv columns and statuses")

    # OpenSim: the .mot, the .osim, and the .mot driving the .osim.
    mot = osim.TimeSeriesTable(str(out / "joints.mot"))
    labels = list(mot.getColumnLabels())
    check(labels == DOF and mot.getNumRows() == len(j),
          f"OpenSim TimeSeriesTable loads joints.mot ({mot.getNumRows()} rows)")
    osim_path = work / (out.name + ".osim")
    hp("model", "--osim", osim_path, "--model", model_json, cwd=work)
    model = osim.Model(str(osim_path))
    state = model.initSystem()
    coords = model.getCoordinateSet()
    names = [coords.get(i).getName() for i in range(coords.getSize())]
    check(sorted(names) == sorted(DOF), "OpenSim Model + initSystem(): 27 coordinates named as joints.mot")
    ms = model.getMarkerSet()
    obs = m[m["status"] == "observed"]
    dists = []
    step = max(1, mot.getNumRows() // 25)
    for row in range(0, mot.getNumRows(), step):
        vals = mot.getRowAtIndex(row)
        for k, name in enumerate(labels):
            c = coords.get(name)
            v = vals[k]
            if c.getMotionType() == osim.Coordinate.Rotational:
                v = math.radians(v)
            c.setValue(state, v, False)
        model.realizePosition(state)
        fr = obs[obs["frame"] == row]
        for _, r in fr.iterrows():
            if ms.contains(r["marker"]):
                p = ms.get(r["marker"]).getLocationInGround(state)
                d = math.dist([p.get(0) * 1000, p.get(1) * 1000, p.get(2) * 1000],
                              [r["x_mm"], r["y_mm"], r["z_mm"]])
                dists.append(d)
    mean = float(np.mean(dists)) if dists else float("nan")
    check(dists and mean < 3.0,
          f"the .mot drives the .osim: its markers on the observed ones, mean {mean:.3f} mm "
          f"over {len(dists)} samples")

    # BVH.
    import bvhio
    root = bvhio.readAsHierarchy(str(out / "pose.bvh"))
    n = len(root.Keyframes) if hasattr(root, "Keyframes") else None
    check(n == len(j), f"bvhio parses pose.bvh ({n} frames)")


def run_recording(src, work):
    name = src.stem
    print(f"{name}:")
    d = work / name
    d.mkdir(parents=True, exist_ok=True)
    # Convert to every format; TRC in OpenSim, C3D in ezc3d and c3d against the CSV.
    hp("convert", src, d / "m.csv", cwd=d)
    for ext in ["trc", "c3d", "tsv"]:
        hp("convert", src, d / f"m.{ext}", cwd=d)
    check_trc(d / "m.trc")
    check_c3d(d / "m.c3d", d / "m.csv")
    return d


def main():
    checks.HANDPOSE = Path(sys.argv[1]).resolve()
    work = Path(sys.argv[2]).resolve()
    work.mkdir(parents=True, exist_ok=True)

    d = run_recording(EXCERPT, work)
    hp("calibrate", EXCERPT, "-o", d / "model.json", cwd=d)
    out = d / "track"
    hp("track", EXCERPT, "--model", d / "model.json", "-o", out,
       "--markers-out", d / "filled.c3d", cwd=d)
    hp("track", EXCERPT, "--model", d / "model.json", "-o", d / "track_trc",
       "--markers-out", d / "filled.trc", cwd=d)
    hp("track", EXCERPT, "--model", d / "model.json", "-o", d / "track_csv",
       "--markers-out", d / "filled.csv", cwd=d)
    check_trc(d / "filled.trc")
    check_c3d(d / "filled.c3d", d / "filled.csv")
    check_track_dir(out, d, d / "model.json")
    check_fill(EXCERPT, d, d / "model.json")
    check_opensim_written_trc(d / "m.trc", d, d / "model.json")

    # The whole real recording (6000 frames), when the shared data is there: its TRC, the
    # filled TRC and C3D and the .mot in OpenSim.
    if REAL.is_file():
        print("recording (real, whole):")
        rd = work / "recording"
        rd.mkdir(parents=True, exist_ok=True)
        hp("convert", REAL, rd / "m.trc", cwd=rd)
        check_trc(rd / "m.trc")
        hp("calibrate", REAL, "-o", rd / "model.json", cwd=rd)
        hp("track", REAL, "--model", rd / "model.json", "-o", rd / "track",
           "--markers-out", rd / "filled.trc", cwd=rd)
        hp("convert", rd / "track/markers_filled.tsv", rd / "filled.c3d", cwd=rd)
        hp("convert", rd / "track/markers_filled.tsv", rd / "filled.csv", cwd=rd)
        check_trc(rd / "filled.trc")
        check_c3d(rd / "filled.c3d", rd / "filled.csv")
        check_track_dir(rd / "track", rd, rd / "model.json")
        check_fill(REAL, rd, rd / "model.json")
    else:
        print(f"skip: the whole real recording ({REAL}) absent")

    vendors = sorted(VENDOR.glob("*.c3d")) if VENDOR.is_dir() else []
    if not vendors:
        print(f"skip: vendor C3D files ({VENDOR}) absent")
    for v in vendors:
        vd = run_recording(v, work)
        # Our C3D of the vendor file, read back through our CSV, equals the vendor's points.
        hp("convert", vd / "m.c3d", vd / "again.csv", cwd=vd)
        a, b = long_csv(vd / "m.csv"), long_csv(vd / "again.csv")
        check(all(same_points(a[k], b[k])[0] for k in a) and a.keys() == b.keys(),
              f"{v.name}: C3D -> C3D -> CSV keeps every sample")

    return checks.summary("interop")


if __name__ == "__main__":
    sys.exit(main())
