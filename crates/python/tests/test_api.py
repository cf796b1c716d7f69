"""The API on its own: arrays in and out, NaN handling, errors, the GIL, parallel tracking,
the kinematics."""

import pathlib
import threading
import time

import numpy as np
import pytest

import handpose
from conftest import EXCERPT, ROOT, run_cli

BAD = pathlib.Path("/work/wt/shared/data/bad-inputs")


def test_from_numpy_round_trips_with_gaps(tmp_path):
    rng = np.random.default_rng(0)
    pos = rng.normal(0.0, 100.0, size=(20, 3, 3))
    pos[4, 1] = np.nan
    pos[10:13, 2] = np.nan
    m = handpose.Markers.from_numpy(["a", "b", "c"], pos, 50.0)
    assert m.names == ["a", "b", "c"] and m.rate_hz == 50.0 and len(m) == 20
    back = m.positions
    assert back.dtype == np.float64
    assert np.array_equal(back, pos, equal_nan=True)
    for ext in ["csv", "trc", "c3d", "tsv"]:
        m.write(tmp_path / f"m.{ext}")
        r = handpose.read_markers(tmp_path / f"m.{ext}")
        assert np.array_equal(np.isnan(r.positions), np.isnan(pos)), ext
    # The CSV keeps every bit.
    r = handpose.read_markers(tmp_path / "m.csv")
    assert np.array_equal(r.positions, pos, equal_nan=True)
    df = r.to_pandas()
    assert list(df.columns) == ["frame", "time_s", "marker", "x_mm", "y_mm", "z_mm"]
    assert df["x_mm"].isna().sum() == 4


def test_from_numpy_accepts_non_contiguous_arrays():
    pos = np.arange(2 * 3 * 6, dtype=np.float64).reshape(2, 3, 6)[:, :, ::2]
    m = handpose.Markers.from_numpy(["a", "b", "c"], pos, 10.0)
    assert np.array_equal(m.positions, pos)


def test_partly_nan_sample_is_refused():
    pos = np.zeros((2, 1, 3))
    pos[1, 0, 2] = np.nan
    with pytest.raises(handpose.InputError, match="frame 1, marker \"a\""):
        handpose.Markers.from_numpy(["a"], pos, 10.0)


@pytest.mark.parametrize(
    "names, shape, rate, match",
    [
        (["a", "b"], (2, 1, 3), 10.0, "expected \\(frames, 2, 3\\)"),
        (["a"], (2, 1, 2), 10.0, "expected \\(frames, 1, 3\\)"),
        (["a", "a"], (2, 2, 3), 10.0, "a"),
        (["a"], (2, 1, 3), -1.0, "rate"),
    ],
)
def test_bad_arrays_raise_input_error(names, shape, rate, match):
    with pytest.raises(handpose.InputError, match=match):
        handpose.Markers.from_numpy(names, np.zeros(shape), rate)


def test_missing_file_is_a_file_error_with_the_cli_message(tmp_path):
    path = tmp_path / "nope.tsv"
    with pytest.raises(handpose.FileError) as e:
        handpose.read_markers(path)
    assert isinstance(e.value, handpose.HandposeError)
    r = run_cli("inspect", path, check=False)
    assert r.returncode != 0
    assert r.stderr.strip() == f"handpose: error: {e.value}"


@pytest.mark.skipif(not BAD.is_dir(), reason="the shared bad inputs are not on this machine")
@pytest.mark.parametrize("name", ["trc-coords-1e300.trc", "c3d-point-used-65535.c3d"])
def test_bad_files_are_file_errors_with_the_cli_message(name):
    with pytest.raises(handpose.FileError) as e:
        handpose.read_markers(BAD / name)
    assert str(BAD / name) in str(e.value)
    r = run_cli("inspect", BAD / name, check=False)
    assert r.stderr.strip().splitlines()[-1] == f"handpose: error: {e.value}"


@pytest.mark.parametrize(
    "text",
    [
        "frame,time_s,marker,x\n0,0,a,1\n",
        "frame,time_s,marker,x_mm,y_mm,z_mm\n0,0,a,1,2,zz\n",
        "frame,time_s,marker,x_mm,y_mm,z_mm\n0,0,a,1,2,1e300\n",
    ],
)
def test_malformed_csv_is_a_file_error_with_the_cli_message(tmp_path, text):
    (tmp_path / "bad.csv").write_text(text)
    with pytest.raises(handpose.FileError) as e:
        handpose.read_markers(tmp_path / "bad.csv")
    assert str(tmp_path / "bad.csv") in str(e.value)
    r = run_cli("inspect", tmp_path / "bad.csv", check=False)
    assert r.stderr.strip().splitlines()[-1] == f"handpose: error: {e.value}"


def test_unknown_extension_is_a_file_error(tmp_path):
    (tmp_path / "x.txt").write_text("hello")
    with pytest.raises(handpose.FileError, match="unknown marker file extension"):
        handpose.read_markers(tmp_path / "x.txt")
    m = handpose.Markers.from_numpy(["a"], np.zeros((1, 1, 3)), 10.0)
    with pytest.raises(handpose.FileError):
        m.write(tmp_path / "x.txt")


def test_bad_model_file_is_a_model_error(tmp_path):
    (tmp_path / "MODEL.json").write_text('{"format": "handpose-model", "hand": "middle"}')
    with pytest.raises(handpose.ModelError):
        handpose.Model.load(tmp_path / "MODEL.json")
    with pytest.raises(handpose.FileError):
        handpose.Model.load(tmp_path / "absent.json")


def test_bad_arguments_are_input_errors(excerpt, cli_model):
    with pytest.raises(handpose.InputError, match="hand"):
        handpose.calibrate(excerpt, hand="middle")
    with pytest.raises(handpose.InputError, match="unknown option"):
        handpose.track(excerpt, cli_model, colour="red")
    with pytest.raises(handpose.InputError, match="gate_mm"):
        handpose.track(excerpt, cli_model, gate_mm=-1.0)
    with pytest.raises(handpose.InputError, match="not a shipped marker set"):
        handpose.track(excerpt, cli_model, markerset="no-such-set")
    with pytest.raises(handpose.InputError, match="offline"):
        handpose.track(excerpt, cli_model, unlabeled=True, offline=True)
    with pytest.raises(handpose.InputError, match="offline=True"):
        handpose.track(excerpt, cli_model, smooth_hz=6.0)
    with pytest.raises(handpose.InputError, match="offline=True"):
        handpose.track(excerpt, cli_model, max_gap_s=2.0)
    with pytest.raises(handpose.InputError, match="max_gap_s must be >= 0"):
        handpose.track(excerpt, cli_model, offline=True, max_gap_s=-1.0)
    with pytest.raises(handpose.InputError, match="units"):
        handpose.read_markers(EXCERPT, units="furlong")
    other = handpose.Markers.from_numpy(["x", "y"], np.zeros((3, 2, 3)), 10.0)
    with pytest.raises(handpose.InputError):
        handpose.track(other, cli_model)
    with pytest.raises(handpose.InputError):
        handpose.calibrate(other)


def test_frames_restrict_calibration(excerpt):
    a = handpose.calibrate(excerpt, frames=(0, 400))
    b = handpose.calibrate(excerpt, frames=(None, 400))
    assert a.scales == b.scales
    assert a.scales != handpose.calibrate(excerpt).scales


def test_track_releases_the_gil(excerpt, cli_model):
    """A Python thread makes progress while `track` runs."""
    stamps = []
    stop = threading.Event()

    def spin():
        while not stop.is_set():
            stamps.append(time.perf_counter())
            time.sleep(0.0005)

    th = threading.Thread(target=spin)
    th.start()
    time.sleep(0.01)
    t0 = time.perf_counter()
    handpose.track(excerpt, cli_model)
    t1 = time.perf_counter()
    stop.set()
    th.join()
    inside = [s for s in stamps if t0 < s < t1]
    # Held GIL: no stamp at all during the call. Released: one per ~0.5 ms.
    assert len(inside) >= 10, f"{len(inside)} stamps during {1e3 * (t1 - t0):.0f} ms of track"


def test_calibrate_releases_the_gil(excerpt):
    stamps = []
    stop = threading.Event()

    def spin():
        while not stop.is_set():
            stamps.append(time.perf_counter())
            time.sleep(0.0005)

    th = threading.Thread(target=spin)
    th.start()
    t0 = time.perf_counter()
    handpose.calibrate(excerpt)
    t1 = time.perf_counter()
    stop.set()
    th.join()
    assert len([s for s in stamps if t0 < s < t1]) >= 10


def test_track_many_equals_sequential_track(excerpt, cli_model):
    synthetic, _, _ = handpose.synth(seed=4, frames=120, occlusions=2)
    half = handpose.Markers.from_numpy(excerpt.names, excerpt.positions[:300], excerpt.rate_hz)
    inputs = [excerpt, half, synthetic, excerpt]
    many = handpose.track_many(inputs, cli_model, seed=2)
    assert len(many) == 4
    for m, t in zip(inputs, many):
        one = handpose.track(m, cli_model, seed=2)
        assert np.array_equal(one.joints, t.joints, equal_nan=True)
        assert np.array_equal(one.marker_status, t.marker_status)
        assert np.array_equal(one.fit_error, t.fit_error, equal_nan=True)


def test_track_many_raises_the_failure(excerpt, cli_model):
    other = handpose.Markers.from_numpy(["x"], np.zeros((3, 1, 3)), 10.0)
    with pytest.raises(handpose.InputError):
        handpose.track_many([excerpt, other], cli_model)


def test_tracked_nan_and_status_agree(excerpt, cli_model):
    t = handpose.track(excerpt, cli_model)
    status = t.marker_status
    pos = t.marker_positions
    assert pos.shape == (800, len(t.marker_names), 3)
    assert np.array_equal(np.isnan(pos).any(axis=2), status == 2)
    observed = status == 0
    # Observed estimates are the file's samples.
    cols = [excerpt.names.index(n) for n in t.marker_names]
    assert np.array_equal(pos[observed], excerpt.positions[:, cols][observed])
    filled = t.filled_markers()
    assert filled.computed.sum() == int((status == 1).sum())


def test_fk_of_the_truth_places_the_clean_markers():
    markers, truth, joints = handpose.synth(seed=11, frames=30, noise_mm=0.0)
    hand = handpose.Hand(truth)
    assert hand.marker_names == truth.marker_names
    one = hand.fk(joints[5])
    many = hand.fk(joints)
    assert one.shape == (len(hand.marker_names), 3) and many.shape == (30, len(hand.marker_names), 3)
    assert np.array_equal(many[5], one)
    n = len(hand.marker_names)
    assert markers.names[:n] == hand.marker_names
    assert np.allclose(many, markers.positions[:, :n], rtol=0, atol=1e-9)
    assert hand.joints(joints[0]).shape == (21, 3)


def test_ik_inverts_fk():
    _, truth, joints = handpose.synth(seed=12, frames=10, noise_mm=0.0, motion="fingers")
    hand = handpose.Hand(truth)
    p = hand.ik(hand.fk(joints[7]))
    assert p.shape == (27,)
    assert np.allclose(hand.fk(p), hand.fk(joints[7]), rtol=0, atol=1e-3)
    with pytest.raises(handpose.InputError, match="shape"):
        hand.ik(np.zeros((3, 3)))
    with pytest.raises(handpose.InputError, match="27"):
        hand.fk(np.zeros(26))


def test_readme_example_runs(tmp_path):
    """The README's Python example, as written there (matplotlib's Agg backend)."""
    readme = (ROOT / "README.md").read_text()
    start = readme.index("```python\n", readme.index("## Python")) + len("```python\n")
    code = readme[start : readme.index("```", start)]
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    import os

    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        exec(compile(code.replace("index_mcp_flex.png", str(tmp_path / "plot.png")), "README.md", "exec"), {})
    finally:
        os.chdir(cwd)
    assert (tmp_path / "plot.png").stat().st_size > 1000


def test_numbers_in_metres_read_as_mm_are_warned_of(excerpt, cli_model):
    # The excerpt in metres, given as millimetres: a hand 1000x too small fits nothing.
    m = handpose.Markers.from_numpy(excerpt.names, excerpt.positions / 1000.0, excerpt.rate_hz)
    for call in [
        lambda: handpose.track(m, cli_model),
        lambda: handpose.calibrate(m),
        lambda: handpose.fill(m, cli_model),
    ]:
        with pytest.warns(UserWarning, match=r"0\.00\d*× as far apart.*Try --units m"):
            call()
