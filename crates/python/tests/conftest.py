"""Shared fixtures: the vendored real excerpt, the `handpose` command and its outputs.

The command is `$HANDPOSE_CLI`, else the workspace's `target/release/handpose` (.ci/python
builds it). Every comparison is against what that binary writes for the same input.
"""

import os
import pathlib
import subprocess

import pytest

import handpose

ROOT = pathlib.Path(__file__).resolve().parents[3]
EXCERPT = ROOT / "fixtures" / "hand_embodiment" / "recording_excerpt.tsv"


def cli_path():
    p = os.environ.get("HANDPOSE_CLI")
    return pathlib.Path(p) if p else ROOT / "target" / "release" / "handpose"


def run_cli(*args, check=True):
    """Runs the command; returns the CompletedProcess (text)."""
    exe = cli_path()
    assert exe.is_file(), f"{exe}: build the command first (cargo build --release -p handpose-cli) or set HANDPOSE_CLI"
    r = subprocess.run([str(exe), "--quiet", *map(str, args)], capture_output=True, text=True)
    if check:
        assert r.returncode == 0, f"handpose {' '.join(map(str, args))}: {r.stderr}"
    return r


@pytest.fixture(scope="session")
def excerpt():
    return handpose.read_markers(EXCERPT)


@pytest.fixture(scope="session")
def cli_model_path(tmp_path_factory):
    d = tmp_path_factory.mktemp("cli-model")
    run_cli("calibrate", EXCERPT, "-o", d / "MODEL.json")
    return d / "MODEL.json"


@pytest.fixture(scope="session")
def cli_model(cli_model_path):
    return handpose.Model.load(cli_model_path)


@pytest.fixture(scope="session")
def cli_track_dir(tmp_path_factory, cli_model_path):
    d = tmp_path_factory.mktemp("cli-track") / "out"
    run_cli("track", EXCERPT, "--model", cli_model_path, "-o", d)
    return d
