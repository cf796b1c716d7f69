"""Type stubs of the compiled module ``handpose._handpose`` (see docs/python.md)."""

import os
import pathlib
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

_Path = Union[str, "os.PathLike[str]"]
_Array = npt.NDArray[np.float64]

DOF_NAMES: List[str]
"""The 27 degrees of freedom, in the order of ``Tracked.joints``' columns."""

MARKER_STATUS: List[str]
"""The words of the codes of ``Tracked.marker_status``: observed, predicted, missing."""

class HandposeError(Exception):
    """Every error of handpose; the message is the Rust error's."""

class FileError(HandposeError):
    """A file cannot be read or written, or is not what its extension says."""

class ModelError(HandposeError):
    """The hand model or a marker set is invalid (or a MODEL.json is wrong)."""

class InputError(HandposeError):
    """The markers or an argument are refused."""

class Markers:
    """A marker recording: named markers at a fixed rate, mm, gaps as NaN."""

    @staticmethod
    def from_numpy(names: Sequence[str], positions: _Array, rate_hz: float) -> "Markers":
        """Markers from a frames x markers x 3 float64 array (mm; NaN rows missing)."""
    @property
    def names(self) -> List[str]:
        """The marker names, in column order."""
    @property
    def rate_hz(self) -> float:
        """The frame rate, Hz."""
    @property
    def frame_count(self) -> int:
        """Number of frames."""
    @property
    def first_frame_in_file(self) -> int:
        """The file's frame number of frame 0."""
    @property
    def positions(self) -> _Array:
        """float64 frames x markers x 3, mm, NaN where missing (a new array each call)."""
    @property
    def times_s(self) -> _Array:
        """Each frame's time, s."""
    @property
    def computed(self) -> npt.NDArray[np.bool_]:
        """frames x markers: which samples are computed (filled), not measured."""
    @property
    def path(self) -> Optional[pathlib.Path]:
        """The file read from (None in memory)."""
    def to_pandas(self) -> Any:
        """The long marker CSV as a pandas DataFrame (frame, time_s, marker, x_mm, y_mm,
        z_mm[, status])."""
    def write(self, path: _Path) -> None:
        """Writes the markers, format from the extension (.c3d .tsv .trc .csv)."""
    def __len__(self) -> int: ...

class Model:
    """A (calibrated) hand model with its marker set, as MODEL.json holds it."""

    @staticmethod
    def average(hand: str = "right") -> "Model":
        """The average hand of a side, uncalibrated."""
    @staticmethod
    def load(path: _Path) -> "Model":
        """Reads a MODEL.json."""
    def save(self, path: _Path) -> None:
        """Writes MODEL.json (and, for a calibrated model, its calibration pictures)."""
    @property
    def hand(self) -> str:
        """"right" or "left"."""
    @property
    def markerset(self) -> Optional[str]:
        """The calibrated marker set's name."""
    @property
    def marker_names(self) -> List[str]:
        """The calibrated marker set's marker names."""
    @property
    def scales(self) -> Dict[str, Tuple[float, float]]:
        """Per digit, the scale factors (s1, s2)."""
    @property
    def segment_lengths_mm(self) -> Dict[str, Tuple[float, float]]:
        """Per digit, the two scaled segment lengths, mm."""
    @property
    def verdicts(self) -> Dict[str, str]:
        """Per digit, "determined" or "undetermined: REASON"."""
    @property
    def residuals(self) -> Dict[str, Dict[str, Any]]:
        """Per marker, the calibrated fit's residuals (mean_mm, max_mm, frames)."""
    @property
    def calibration(self) -> Optional[Dict[str, Any]]:
        """The whole calibration section of MODEL.json."""

class Tracked:
    """The result of ``track``."""

    @property
    def joints(self) -> _Array:
        """float64 frames x 27 (DOF_NAMES order): wrist translation mm, angles degrees."""
    @property
    def dof_names(self) -> List[str]:
        """The 27 DOF names."""
    @property
    def times_s(self) -> _Array:
        """Each frame's time, s."""
    @property
    def rate_hz(self) -> float:
        """The frame rate, Hz."""
    @property
    def markerset(self) -> str:
        """The marker set tracked with."""
    @property
    def marker_names(self) -> List[str]:
        """The set's marker names."""
    @property
    def marker_status(self) -> npt.NDArray[np.int8]:
        """frames x markers: 0 observed, 1 predicted, 2 missing."""
    @property
    def marker_positions(self) -> _Array:
        """float64 frames x markers x 3, mm, NaN where missing."""
    @property
    def fit_error(self) -> _Array:
        """Per frame, the paper's fit error e(j) (NaN when no tip was observed)."""
    @property
    def events(self) -> List[Dict[str, Any]]:
        """The identification events, as in report.json."""
    @property
    def report(self) -> Dict[str, Any]:
        """The contents of report.json."""
    @property
    def warnings(self) -> List[str]:
        """The run's warnings."""
    def filled_markers(self) -> Markers:
        """The input with the hand markers' gaps filled by the predictions."""
    def to_pandas(self) -> Any:
        """joints.csv as a pandas DataFrame."""
    def markers_to_pandas(self) -> Any:
        """markers.csv as a pandas DataFrame."""
    def write(self, dir: _Path) -> List[pathlib.Path]:
        """Writes the outputs of ``handpose track`` into ``dir``."""
    def __len__(self) -> int: ...

class Hand:
    """The kinematics of a model with a marker set."""

    def __init__(self, model: Model, markerset: Optional[str] = None) -> None: ...
    @property
    def marker_names(self) -> List[str]:
        """The marker names (rows of fk's result and of ik's input)."""
    def fk(self, posture: _Array) -> _Array:
        """Marker positions (markers x 3, or frames x markers x 3) of postures (27 or
        frames x 27; mm and degrees)."""
    def joints(self, posture: _Array) -> _Array:
        """Joint centres (21 x 3, or frames x 21 x 3) of postures."""
    def ik(self, markers: _Array) -> _Array:
        """The posture (27) of one frame of labeled markers (markers x 3, NaN unseen)."""

def read_markers(path: _Path, units: Optional[str] = None) -> Markers:
    """Reads a marker file (.c3d .tsv .trc .csv) in mm."""

def calibrate(
    markers: Markers,
    markerset: Optional[str] = "glove13",
    hand: str = "right",
    frames: Optional[Tuple[Optional[int], Optional[int]]] = None,
    seed: int = 0,
) -> Model:
    """Scales the average hand to the subject in a grasping sequence."""

def track(
    markers: Markers,
    model: Model,
    unlabeled: bool = False,
    offline: bool = False,
    **config: Any,
) -> Tracked:
    """Tracks every frame (config: markerset, seed, paper, assignment, gate_mm,
    ghost_cost_mm, tips_only, smooth_hz, max_gap_s)."""

def track_many(
    markers: Sequence[Markers],
    model: Model,
    unlabeled: bool = False,
    offline: bool = False,
    **config: Any,
) -> List[Tracked]:
    """Tracks each recording in parallel; equal to ``track`` of each."""

def fill(
    markers: Markers,
    model: Model,
    max_gap_s: float = 1.0,
    markerset: Optional[str] = None,
    unlabeled: bool = False,
    seed: int = 0,
) -> Tuple[Markers, List[Dict[str, Any]]]:
    """Fills the gaps of the set's markers from both sides; returns (filled, gaps).
    ``unlabeled=True`` identifies the markers by an unlabeled track first."""

def evaluate(
    markers: Markers,
    model: Model,
    markerset: Optional[str] = None,
    gaps: int = 50,
    min_len: int = 3,
    max_len: int = 30,
    seed: int = 0,
    decimate: int = 1,
    unlabeled: bool = False,
    distractors: bool = False,
    kinds: Sequence[str] = ("tips", "links"),
    baselines_offline: bool = False,
    offline: bool = False,
) -> Dict[str, Any]:
    """Injected gaps scored against the truth (``handpose evaluate --json``)."""

def synth(
    markerset: str = "glove13",
    hand: str = "right",
    scales: Union[None, str, Mapping[str, Tuple[float, float]]] = None,
    seed: int = 0,
    frames: int = 1000,
    rate_hz: float = 100.0,
    motion: str = "grasp",
    noise_mm: float = ...,
    occlusions: int = ...,
    ghosts: int = ...,
) -> Tuple[Markers, Model, _Array]:
    """A synthetic recording: (markers, truth model, true joints frames x 27)."""
