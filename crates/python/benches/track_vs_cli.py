"""handpose.track from Python against the `handpose track` command on the same file.

    python crates/python/benches/track_vs_cli.py RECORDING MODEL.json [--cli PATH] [--repeats N]

Times, each the minimum (and median) of N rounds after one warm-up round, the runs
interleaved:

* whole job: `handpose track RECORDING --model MODEL.json -o DIR -q` as a process, against
  `read_markers` + `Model.load` + `track` + `Tracked.write(DIR)` in this process (the same
  files written by the same Rust code);
* the call: `handpose.track(markers, model)` plus fetching `joints`, beside the tracking
  time the Rust side measures inside that call (report.json's `timings.track_s`) and the
  command's own `timings.track_s`.

The overhead printed is (Python - command) / command of the whole job's minima.
"""

import argparse
import json
import pathlib
import statistics
import subprocess
import tempfile
import time

import handpose


def timed(fs, repeats):
    """Times of each function, the functions run in turn in every round (so that a change
    of the machine's load hits them alike), after one warm-up round."""
    for f in fs:
        f()  # warm-up (file cache, page faults)
    out = [[] for _ in fs]
    for _ in range(repeats):
        for f, ts in zip(fs, out):
            t0 = time.perf_counter()
            f()
            ts.append(time.perf_counter() - t0)
    return out


def summary(ts):
    return f"min {1e3 * min(ts):8.1f} ms   median {1e3 * statistics.median(ts):8.1f} ms"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("recording")
    ap.add_argument("model")
    here = pathlib.Path(__file__).resolve().parents[3]
    ap.add_argument("--cli", default=str(here / "target" / "release" / "handpose"))
    ap.add_argument("--repeats", type=int, default=10)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        cli_track_s = []

        def cli():
            subprocess.run([a.cli, "track", a.recording, "--model", a.model, "-o", str(tmp / "cli"), "-q"], check=True)
            cli_track_s.append(json.loads((tmp / "cli" / "report.json").read_text())["timings"]["track_s"])

        def python_job():
            markers = handpose.read_markers(a.recording)
            model = handpose.Model.load(a.model)
            handpose.track(markers, model).write(tmp / "py")

        markers = handpose.read_markers(a.recording)
        model = handpose.Model.load(a.model)
        py_track_s = []

        def python_call():
            t = handpose.track(markers, model)
            t.joints
            py_track_s.append(t.report["timings"]["track_s"])

        job_cli, job_py, call_py = timed([cli, python_job, python_call], a.repeats)
        for name in ["joints.csv", "markers.csv", "pose.bvh", "joints.mot"]:
            assert (tmp / "py" / name).read_bytes() == (tmp / "cli" / name).read_bytes(), name
    frames = markers.frame_count
    print(f"{a.recording}: {frames} frames x {len(markers.names)} markers, {a.repeats} runs each")
    print(f"whole job, command (process)        {summary(job_cli)}")
    print(f"whole job, Python (read+track+write) {summary(job_py)}")
    print(f"handpose.track() + .joints           {summary(call_py)}")
    print(f"  tracking inside it (timings.track_s) {summary(py_track_s[1:])}")
    print(f"  the command's timings.track_s        {summary(cli_track_s[1:])}")
    over = (min(job_py) - min(job_cli)) / min(job_cli)
    print(f"overhead of Python over the command, whole job (minima): {100 * over:+.1f} %")
    # The rest of track() is what the command does around its tracking too: the chirality
    # check (the first 200 frames tracked with the model and its mirror), the report.
    rest = min(call_py) - min(py_track_s[1:])
    print(f"track() beyond its tracking loop (chirality check, report; the command's too): {1e3 * rest:.1f} ms")


if __name__ == "__main__":
    main()
