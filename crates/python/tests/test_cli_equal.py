"""The Python results equal the `handpose` command's on the same inputs, bit for bit."""

import json

import numpy as np
import pandas as pd
import pytest

import handpose
from conftest import EXCERPT, run_cli


def read_csv_exact(path):
    """A CSV of the command as a DataFrame, every number parsed by Python's float (exact:
    the files hold shortest round-trip text); empty cells NaN."""
    df = pd.read_csv(path, dtype=str, keep_default_na=False)
    for c in df.columns:
        if c == "frame":
            df[c] = df[c].astype(np.int64)
        elif c not in ("marker", "status"):
            df[c] = np.array([float(x) if x else np.nan for x in df[c]], dtype=np.float64)
    return df


def read_joints_csv(path):
    """joints.csv as (names, frames x 27 float64)."""
    df = read_csv_exact(path)
    return list(df.columns[2:]), df.iloc[:, 2:].to_numpy(dtype=np.float64)


def test_read_markers_equals_cli_convert(tmp_path, excerpt):
    out = tmp_path / "excerpt.csv"
    run_cli("convert", EXCERPT, out)
    cli = read_csv_exact(out)
    ours = excerpt.to_pandas()
    assert list(ours.columns) == list(cli.columns)
    pd.testing.assert_frame_equal(ours, cli, check_exact=True, check_dtype=False)
    # The same file written from Python is the same bytes.
    with pytest.warns(UserWarning, match="TSV header fields not written"):
        excerpt.write(tmp_path / "ours.csv")
    assert (tmp_path / "ours.csv").read_bytes() == out.read_bytes()


def test_positions_are_nan_exactly_where_the_file_has_no_sample(excerpt):
    p = excerpt.positions
    assert p.dtype == np.float64 and p.shape == (excerpt.frame_count, len(excerpt.names), 3)
    df = excerpt.to_pandas()
    missing = df["x_mm"].isna().to_numpy().reshape(p.shape[0], p.shape[1])
    assert missing.any(), "the excerpt has gaps"
    assert np.array_equal(np.isnan(p).all(axis=2), missing)
    assert not np.isnan(p[~missing]).any()
    assert excerpt.rate_hz == 100.0


def test_calibrate_writes_the_cli_model_json(tmp_path, excerpt, cli_model_path):
    # The command's default marker set is the best match of the labels: markerset=None.
    model = handpose.calibrate(excerpt, markerset=None)
    model.save(tmp_path / "MODEL.json")
    assert (tmp_path / "MODEL.json").read_bytes() == cli_model_path.read_bytes()
    assert (tmp_path / "MODEL.calibration.png").is_file()
    # glove13, the default, is the set the labels match best here.
    model13 = handpose.calibrate(excerpt)
    model13.save(tmp_path / "M13.json")
    assert (tmp_path / "M13.json").read_bytes() == cli_model_path.read_bytes()


def test_model_properties_are_the_model_json(cli_model_path, cli_model):
    doc = json.loads(cli_model_path.read_text())
    cal = doc["calibration"]
    for digit, (s1, s2) in cli_model.scales.items():
        assert [s1, s2] == cal["digits"][digit]["scales"]
        assert list(cli_model.segment_lengths_mm[digit]) == pytest.approx(
            cal["digits"][digit]["segment_lengths_mm"], rel=0, abs=0
        )
        assert cli_model.verdicts[digit].split(":")[0] == cal["digits"][digit]["verdict"]
    assert set(cli_model.residuals) == {r["name"] for r in cal["marker_residuals"]}
    assert cli_model.markerset == "glove13" and cli_model.hand == "right"
    # A loaded model saves as it was read.
    assert cli_model.calibration == cal


def test_model_with_an_upper_case_set_loads_as_the_cli_reads_it(tmp_path, excerpt, cli_model_path):
    # A MODEL.json whose calibrated set is spelled in upper case (a custom set file in upper
    # case, as some labs write them): the command spells its names as the shipped sets do
    # (pipeline::load_model), and Model.load must read it the same way.
    doc = json.loads(cli_model_path.read_text())
    doc["markerset"]["name"] = "GLOVE13_UPPER"
    for m in doc["markerset"]["markers"]:
        m["name"] = m["name"].upper()
    path = tmp_path / "UPPER.json"
    path.write_text(json.dumps(doc))
    model = handpose.Model.load(path)
    assert model.marker_names == handpose.Model.load(cli_model_path).marker_names
    run_cli("track", EXCERPT, "--model", path, "-o", tmp_path / "cli")
    _, joints = read_joints_csv(tmp_path / "cli" / "joints.csv")
    assert np.array_equal(handpose.track(excerpt, model).joints, joints, equal_nan=True)


def test_model_saved_after_load_is_the_same_file(tmp_path, cli_model, cli_model_path):
    cli_model.save(tmp_path / "again.json")
    assert (tmp_path / "again.json").read_bytes() == cli_model_path.read_bytes()


@pytest.mark.parametrize("name", ["joints.csv", "joints.mot", "markers.csv", "pose.bvh", "markers_filled.tsv"])
def test_track_write_is_the_cli_output(tmp_path, excerpt, cli_model, cli_track_dir, name):
    t = handpose.track(excerpt, cli_model)
    t.write(tmp_path / "out")
    assert (tmp_path / "out" / name).read_bytes() == (cli_track_dir / name).read_bytes()


def test_track_arrays_are_the_cli_tables(excerpt, cli_model, cli_track_dir):
    t = handpose.track(excerpt, cli_model)
    names, joints = read_joints_csv(cli_track_dir / "joints.csv")
    assert names == t.dof_names == handpose.DOF_NAMES
    assert t.joints.dtype == np.float64 and t.joints.shape == (800, 27)
    assert np.array_equal(t.joints, joints, equal_nan=True)
    pd.testing.assert_frame_equal(
        t.to_pandas(), read_csv_exact(cli_track_dir / "joints.csv"), check_exact=True
    )
    cli_markers = read_csv_exact(cli_track_dir / "markers.csv")
    pd.testing.assert_frame_equal(t.markers_to_pandas(), cli_markers, check_exact=True, check_dtype=False)
    status = np.asarray(handpose.MARKER_STATUS)[t.marker_status].reshape(-1)
    assert list(status) == list(cli_markers["status"])
    report = json.loads((cli_track_dir / "report.json").read_text())
    assert t.report["fit_error"] == report["fit_error"]
    assert t.events == report["events"]
    assert np.nanmean(t.fit_error) == pytest.approx(report["fit_error"]["mean"], rel=1e-12)
    assert report["predicted"] == int((t.marker_status == 1).sum())


def test_track_unlabeled_equals_cli(tmp_path, excerpt, cli_model, cli_model_path):
    run_cli("track", EXCERPT, "--model", cli_model_path, "--unlabeled", "--seed", 3, "-o", tmp_path / "cli")
    t = handpose.track(excerpt, cli_model, unlabeled=True, seed=3)
    _, joints = read_joints_csv(tmp_path / "cli" / "joints.csv")
    assert np.array_equal(t.joints, joints, equal_nan=True)
    report = json.loads((tmp_path / "cli" / "report.json").read_text())
    assert t.report["identification"] == report["identification"]


def test_track_offline_paper_equals_cli(tmp_path, excerpt, cli_model, cli_model_path):
    run_cli("track", EXCERPT, "--model", cli_model_path, "--offline", "--paper", "--smooth-hz", 6, "-o", tmp_path / "cli")
    t = handpose.track(excerpt, cli_model, offline=True, paper=True, smooth_hz=6.0)
    _, joints = read_joints_csv(tmp_path / "cli" / "joints.csv")
    assert np.array_equal(t.joints, joints, equal_nan=True)


def test_track_offline_max_gap_equals_cli(tmp_path, excerpt, cli_model, cli_model_path):
    # 0.3 s: the excerpt's gaps of 42-56 frames are left to the tracker, the shorter filled.
    run_cli("track", EXCERPT, "--model", cli_model_path, "--offline", "--max-gap-s", 0.3, "-o", tmp_path / "cli")
    t = handpose.track(excerpt, cli_model, offline=True, max_gap_s=0.3)
    _, joints = read_joints_csv(tmp_path / "cli" / "joints.csv")
    assert np.array_equal(t.joints, joints, equal_nan=True)
    report = json.loads((tmp_path / "cli" / "report.json").read_text())
    assert report["offline"]["gaps_left"] > 0 and report["offline"]["gaps_filled"] > 0
    assert report["offline"]["max_gap_s"] == 0.3
    assert t.report["offline"] == report["offline"]


def test_fill_equals_cli(tmp_path, excerpt, cli_model, cli_model_path):
    run_cli("fill", EXCERPT, "--model", cli_model_path, "-o", tmp_path / "cli.tsv")
    filled, gaps = handpose.fill(excerpt, cli_model)
    filled.write(tmp_path / "ours.tsv")
    assert (tmp_path / "ours.tsv").read_bytes() == (tmp_path / "cli.tsv").read_bytes()
    cli_gaps = pd.read_csv(tmp_path / "cli.gaps.csv")
    assert len(gaps) == len(cli_gaps) > 0
    assert [g["marker"] for g in gaps] == list(cli_gaps["marker"])
    assert [g["first_frame"] for g in gaps] == list(cli_gaps["first_frame"])
    assert [g["len"] for g in gaps] == list(cli_gaps["length"])
    assert filled.computed.sum() == sum(g["len"] for g in gaps if g["method"] is not None)


def test_fill_unlabeled_equals_cli(tmp_path, excerpt, cli_model, cli_model_path):
    run_cli("fill", EXCERPT, "--model", cli_model_path, "-o", tmp_path / "cli.csv", "--unlabeled", "--seed", 3)
    filled, gaps = handpose.fill(excerpt, cli_model, unlabeled=True, seed=3)
    with pytest.warns(UserWarning, match="TSV header fields not written"):
        filled.write(tmp_path / "ours.csv")
    assert (tmp_path / "ours.csv").read_bytes() == (tmp_path / "cli.csv").read_bytes()
    cli_gaps = pd.read_csv(tmp_path / "cli.gaps.csv")
    assert [g["marker"] for g in gaps] == list(cli_gaps["marker"])
    assert [g["len"] for g in gaps] == list(cli_gaps["length"])
    # The set's markers come first, as identified; the file's other columns follow.
    labeled, _ = handpose.fill(excerpt, cli_model)
    assert sorted(filled.names) == sorted(labeled.names)


def test_evaluate_equals_cli_json(excerpt, cli_model, cli_model_path):
    r = run_cli("evaluate", EXCERPT, "--model", cli_model_path, "--gaps", 8, "--seed", 5, "--json")
    assert handpose.evaluate(excerpt, cli_model, gaps=8, seed=5) == json.loads(r.stdout)
    r = run_cli("evaluate", EXCERPT, "--model", cli_model_path, "--gaps", 8, "--offline", "--json")
    assert handpose.evaluate(excerpt, cli_model, gaps=8, offline=True) == json.loads(r.stdout)


@pytest.mark.parametrize("ext", ["csv", "trc", "c3d"])
def test_synth_equals_cli(tmp_path, ext):
    # The same file name: a TRC header holds it.
    (tmp_path / "cli").mkdir()
    (tmp_path / "py").mkdir()
    out = tmp_path / "cli" / f"synth.{ext}"
    run_cli("synth", "-o", out, "--seed", 7, "--frames", 150, "--occlusions", 3, "--ghosts", 2, "--truth", tmp_path / "TRUTH.json")
    markers, truth, joints = handpose.synth(seed=7, frames=150, occlusions=3, ghosts=2)
    markers.write(tmp_path / "py" / f"synth.{ext}")
    assert (tmp_path / "py" / f"synth.{ext}").read_bytes() == out.read_bytes()
    doc = json.loads((tmp_path / "TRUTH.json").read_text())
    assert truth.scales == {d: tuple(v["scales"]) for d, v in doc["digits"].items()}
    assert joints.shape == (150, 27)
    table = np.array([[f["joints_deg"][n] for n in handpose.DOF_NAMES] for f in doc["frames"]])
    assert np.array_equal(joints, table)
