"""handpose: hand posture from optical motion-capture markers, with NumPy arrays in and out.

The Python face of the handpose Rust crates (after C.-C. Lien's scalable model-based hand
posture analysis): read a marker recording, calibrate a subject's hand model on a grasping
sequence, track the 27 degrees of freedom of every frame, fill gaps, evaluate, synthesise.
Every computation is the Rust crates'; the results are the ``handpose`` command's, number
for number. The whole API: ``docs/python.md``.

>>> import handpose
>>> markers = handpose.read_markers("fixtures/hand_embodiment/recording_excerpt.tsv")
>>> model = handpose.calibrate(markers)
>>> tracked = handpose.track(markers, model)
>>> tracked.joints.shape
(..., 27)
"""

from ._handpose import (
    DOF_NAMES,
    MARKER_STATUS,
    FileError,
    Hand,
    HandposeError,
    InputError,
    Markers,
    Model,
    ModelError,
    Tracked,
    calibrate,
    evaluate,
    fill,
    read_markers,
    synth,
    track,
    track_many,
)

__all__ = [
    "DOF_NAMES",
    "MARKER_STATUS",
    "FileError",
    "Hand",
    "HandposeError",
    "InputError",
    "Markers",
    "Model",
    "ModelError",
    "Tracked",
    "calibrate",
    "evaluate",
    "fill",
    "read_markers",
    "synth",
    "track",
    "track_many",
]
