"""Blender check (session 17): `pose.bvh` imported with Blender's own BVH importer (the `bpy`
module, Blender 4.3), as docs/cli.md tells a user to, and compared with the model.

For each tracked run (synthetic right hand at 60 Hz, left hand at 100 Hz, and the excerpt and
the whole real recording that check.py tracked, when WORKDIR holds them):

* `bpy.ops.import_anim.bvh` with its defaults (y up, scale 1: the joints are the model's
  turned from y up to Blender's z up, in Blender units of 1 mm), and with docs/cli.md's options
  (`axis_forward="Y", axis_up="Z", global_scale=0.001`, `update_scene_fps`,
  `update_scene_duration`), finishes with no warning;
* the armature's bones are the BVH's 16 joints (`wrist`, `thumb_cmc` ... `little_dip`);
* one keyframe per tracked frame, from scene frame 1; the scene's rate is the input's;
* every bone head (the wrist and the 15 joints) and each distal bone's tail (the fingertip,
  the chain end) in world coordinates, over sampled frames, is where the model puts that
  joint: the joint centres of `handpose view`'s page (the model's forward kinematics of
  joints.csv), within 0.01 mm (Blender keeps float32);
* the fingertip markers ride on the distal bones: the model's tip-marker place on that bone
  (MODEL.json's `tip_marker`) is within 1 mm, median over frames, of markers.csv's
  observed tip marker.

Usage: blender_check.py HANDPOSE_BINARY WORKDIR. Exit 0 when every check passes, 1 otherwise.
"""

import base64
import contextlib
import csv
import json
import os
import re
import statistics
import sys
import tempfile
from pathlib import Path

import bpy
from bpy_extras.io_utils import axis_conversion
from mathutils import Vector

import checks
from checks import check, hp

JOINTS = ["wrist"] + [f"{d}_{j}" for d, js in [
    ("thumb", ["cmc", "mcp", "ip"])] + [(f, ["mcp", "pip", "dip"])
                                        for f in ["index", "middle", "ring", "little"]]
    for j in js]
DIGITS = ["thumb", "index", "middle", "ring", "little"]
# The options docs/cli.md gives: the capture's z up, its y forward, mm to Blender's metres.
USER = {"axis_forward": "Y", "axis_up": "Z", "global_scale": 0.001}

@contextlib.contextmanager
def captured():
    """Everything written to stdout/stderr (Blender's reports included), as a list's item."""
    out = []
    sys.stdout.flush()
    sys.stderr.flush()
    with tempfile.TemporaryFile(mode="w+") as f:
        saved = os.dup(1), os.dup(2)
        os.dup2(f.fileno(), 1)
        os.dup2(f.fileno(), 2)
        try:
            yield out
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            os.close(saved[0])
            os.close(saved[1])
            f.seek(0)
            out.append(f.read())


def import_bvh(path, **opts):
    """A fresh scene at 24 fps with `path` imported; (result, text printed, armature)."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.context.scene.render.fps, bpy.context.scene.render.fps_base = 24, 1.0
    with captured() as out:
        result = bpy.ops.import_anim.bvh(filepath=str(path), **opts)
    return result, out[0], bpy.context.object


def view_joints(track_dir):
    """The joint centres per frame of `handpose view`'s page: frames x 21 x 3, mm."""
    hp("view", track_dir)
    page = (track_dir / "view.html").read_text()
    m = re.search(r'<script id="handpose-data" type="application/json">(.*?)</script>', page,
                  re.S)
    data = json.loads(m.group(1))["data"]
    raw = base64.b64decode(data["joints"])
    import numpy as np
    return np.frombuffer(raw, dtype="<f4").astype(float).reshape(-1, 21, 3)


def tip_markers(track_dir):
    """markers.csv's observed tip markers: {(frame, digit): Vector mm}."""
    tips = {}
    with open(track_dir / "markers.csv") as f:
        for row in csv.DictReader(f):
            if row["marker"].endswith("_tip") and row["status"] == "observed":
                tips[(int(row["frame"]), row["marker"][:-4])] = Vector(
                    [float(row[k]) for k in ("x_mm", "y_mm", "z_mm")])
    return tips


def world_joints(obj):
    """The bones' heads and the distal bones' tails (the fingertips, the chain ends) at the
    current frame, in world coordinates, in view.html's order (the wrist, then per digit its
    three joints and its tip)."""
    head = [obj.matrix_world @ obj.pose.bones[j].head for j in JOINTS]
    out = [head[0]]
    for k in range(5):
        out += head[1 + 3 * k:4 + 3 * k] + [obj.matrix_world @ obj.pose.bones[JOINTS[3 + 3 * k]].tail]
    return out


def tip_rest(obj, model, digit):
    """The tip marker of `digit` on its distal bone in the rest pose, armature space (m)."""
    g = model["model"]["digits"][digit]
    bone = obj.data.bones[JOINTS[3 + 3 * DIGITS.index(digit)]]
    head, tail = bone.head_local, bone.tail_local
    u = (tail - head).normalized()
    n = Vector(g["dorsal_normal"])
    if model["hand"] == "left":
        n.x = -n.x
    n = (n - u * n.dot(u)).normalized()
    along = g["tip_marker"]["along_fraction"] * (tail - head).length
    return head + u * along + n * (g["tip_marker"]["dorsal_mm"] * USER["global_scale"])


def check_run(name, track_dir, model_path, rate, frames):
    print(f"{name}:")
    bvh = track_dir / "pose.bvh"
    want = view_joints(track_dir)
    check(len(want) == frames, f"view.html has {frames} frames ({len(want)})")
    result, text, obj = import_bvh(bvh)
    check(result == {"FINISHED"} and "warning" not in text.lower(),
          f"imports with the importer's defaults {sorted(result)}")
    # Its defaults read y up (turning a z-up capture on its side) and the mm as metres.
    bpy.context.scene.frame_set(frames // 2 + 1)
    conv = axis_conversion(from_forward="-Z", from_up="Y").to_4x4()
    worst = max((Vector(p) - conv @ Vector(q)).length
                for p, q in zip(world_joints(obj), want[frames // 2]))
    check(worst < 0.01, f"... at scale 1, the joints turned y up to z up (worst {worst:.2g} mm)")
    result, text, obj = import_bvh(bvh, update_scene_fps=True, update_scene_duration=True,
                                   **USER)
    check(result == {"FINISHED"} and "warning" not in text.lower() and obj.type == "ARMATURE",
          f"imports with docs/cli.md's options {sorted(result)}")
    bones = [b.name for b in obj.data.bones]
    check(bones == JOINTS, f"the armature's bones are the 16 joints ({len(bones)})")
    scene = bpy.context.scene
    fps = scene.render.fps / scene.render.fps_base
    check(abs(fps - rate) < 1e-6 * rate, f"scene rate {fps} Hz = the input's {rate} Hz")
    fr = obj.animation_data.action.frame_range
    check(tuple(fr) == (1.0, float(frames)) and scene.frame_start == 1
          and scene.frame_end >= frames, f"keyframes 1..{frames} ({tuple(fr)})")

    model = json.loads(Path(model_path).read_text())
    tips = tip_markers(track_dir)
    rest = {d: tip_rest(obj, model, d) for d in DIGITS}
    worst, tip_d = 0.0, {d: [] for d in DIGITS}
    to_mm = 1.0 / USER["global_scale"]
    for f in range(0, frames, max(1, frames // 150)):
        scene.frame_set(f + 1)
        for p, q in zip(world_joints(obj), want[f]):
            worst = max(worst, (Vector(p) * to_mm - Vector(q)).length)
        for d in DIGITS:
            if (f, d) in tips:
                pb = obj.pose.bones[JOINTS[3 + 3 * DIGITS.index(d)]]
                m = obj.matrix_world @ pb.matrix @ pb.bone.matrix_local.inverted() @ rest[d]
                tip_d[d].append((m * to_mm - tips[(f, d)]).length)
    check(worst < 0.01, f"bone heads and fingertips = the model's joints (worst {worst:.2g} mm)")
    med = {d: statistics.median(v) for d, v in tip_d.items() if v}
    check(med and max(med.values()) < 1.0,
          "tip markers on the distal bones, median mm: "
          + ", ".join(f"{d} {v:.2f}" for d, v in med.items()))


def main():
    checks.HANDPOSE = Path(sys.argv[1]).resolve()
    work = Path(sys.argv[2]).resolve() / "blender"
    work.mkdir(parents=True, exist_ok=True)
    print(f"Blender {bpy.app.version_string}:")
    runs = []
    for hand, rate, seed in [("right", 60, 3), ("left", 100, 4)]:
        d = work / f"{hand}{rate}"
        src = work / f"{hand}{rate}.c3d"
        hp("synth", "-o", src, "--truth", work / f"{hand}{rate}.json", "--seed", seed,
           "--frames", 300, "--rate", rate, "--hand", hand, "--occlusions", 4)
        hp("track", src, "--model", work / f"{hand}{rate}.json", "-o", d)
        runs.append((f"synth {hand} hand, {rate} Hz", d, work / f"{hand}{rate}.json", rate, 300))
    # check.py's tracked real data (its calibrated models slide the middle and ring bases).
    for name, sub in [("excerpt", "recording_excerpt"), ("real recording", "recording")]:
        d = work.parent / sub
        if (d / "track/pose.bvh").is_file():
            with open(d / "track/joints.csv") as f:
                frames = sum(1 for _ in f) - 1
            runs.append((name, d / "track", d / "model.json", 100, frames))
        else:
            print(f"skip: {name}: {d / 'track/pose.bvh'} absent (check.py makes it)")
    for r in runs:
        check_run(*r)
    return checks.summary("blender")


if __name__ == "__main__":
    sys.exit(main())
