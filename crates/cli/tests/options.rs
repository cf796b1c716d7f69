//! Options a newcomer typed that were accepted or refused in the wrong way: out-of-range
//! values said as file errors (exit 1) after the file was read, negative integers refused
//! with clap's `use '-- -1'` tip, options that do nothing in the mode asked for.

mod common;
use std::path::Path;

use common::{exits, ok, run, stderr};

/// A synthetic glove13 recording `a.csv` and its subject's model `m.json` in `dir`.
fn synth(dir: &Path) {
    ok(
        dir,
        &[
            "-q", "synth", "-o", "a.csv", "--frames", "60", "--truth", "m.json",
        ],
    );
}

#[test]
fn evaluate_refuses_out_of_range_options_as_usage_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    synth(d);
    let base = ["evaluate", "a.csv", "--model", "m.json"];
    for (extra, what) in [
        (&["--min-len", "0"][..], "min-len"),
        (&["--max-len", "0"], "min-len <= max-len"),
        (&["--min-len", "20", "--max-len", "5"], "got 20..5"),
        (&["--decimate", "0"], "--decimate must be at least 1"),
    ] {
        exits(d, &[&base[..], extra].concat(), 2, what);
    }
    // Checked before the file is read: a missing file is not what is said.
    exits(
        d,
        &[
            "evaluate",
            "nope.csv",
            "--model",
            "m.json",
            "--decimate",
            "0",
        ],
        2,
        "--decimate",
    );
}

#[test]
fn negative_integers_are_values_everywhere() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    synth(d);
    for args in [
        &["evaluate", "a.csv", "--model", "m.json", "--seed", "-1"][..],
        &["evaluate", "a.csv", "--model", "m.json", "--min-len", "-3"],
        &["evaluate", "a.csv", "--model", "m.json", "--gaps", "-3"],
        &[
            "track", "a.csv", "--model", "m.json", "-o", "t", "--seed", "-1",
        ],
        &["synth", "-o", "b.csv", "--frames", "-5"],
    ] {
        let o = run(d, args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains("invalid value"), "{args:?}: {err}");
        assert!(!err.contains("-- -"), "{args:?}: {err}");
    }
    assert!(!d.join("t").exists() && !d.join("b.csv").exists());
}

#[test]
fn options_that_would_do_nothing_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    synth(d);
    // fill's --seed seeds the identification of --unlabeled only.
    exits(
        d,
        &[
            "fill", "a.csv", "--model", "m.json", "-o", "f.c3d", "--seed", "3",
        ],
        2,
        "--unlabeled",
    );
    assert!(!d.join("f.c3d").exists());
    ok(
        d,
        &[
            "-q",
            "fill",
            "a.csv",
            "--model",
            "m.json",
            "-o",
            "f.c3d",
            "--seed",
            "3",
            "--unlabeled",
        ],
    );
    // evaluate --offline reads the labels: --distractors (of --unlabeled) does not apply.
    exits(
        d,
        &[
            "evaluate",
            "a.csv",
            "--model",
            "m.json",
            "--offline",
            "--distractors",
        ],
        2,
        "--distractors",
    );
}

/// A recording in metres read as millimetres tracked, calibrated and filled without a word
/// (a hand 1000× too small fits nothing): now each command says so and names `--units m`;
/// with `--units m` it is quiet.
#[test]
fn numbers_in_another_unit_are_warned_of() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    synth(d);
    let text = std::fs::read_to_string(d.join("a.csv")).unwrap();
    let mut metres = String::new();
    for (i, line) in text.lines().enumerate() {
        let cells: Vec<String> = line
            .split(',')
            .enumerate()
            .map(|(c, v)| match (i, c, v.parse::<f64>()) {
                (1.., 3..=5, Ok(x)) => format!("{}", x / 1000.0),
                _ => v.to_string(),
            })
            .collect();
        metres.push_str(&cells.join(","));
        metres.push('\n');
    }
    std::fs::write(d.join("am.csv"), metres).unwrap();
    let said = |args: &[&str]| stderr(&run(d, args));
    for args in [
        &["fill", "am.csv", "--model", "m.json", "-o", "f.csv"][..],
        &["track", "am.csv", "--model", "m.json", "-o", "t"],
        &["calibrate", "am.csv", "-o", "c.json"],
        &["evaluate", "am.csv", "--model", "m.json", "--gaps", "2"],
    ] {
        let err = said(args);
        assert!(
            err.contains(
                "handpose: warning: am.csv: the back-of-hand markers are 0.001× as far apart"
            ) && err.contains("Try --units m"),
            "{args:?}: {err}"
        );
    }
    let report = std::fs::read_to_string(d.join("t/report.json")).unwrap();
    assert!(report.contains("Try --units m"), "{report}");
    for args in [
        &[
            "fill", "am.csv", "--model", "m.json", "-o", "g.csv", "--units", "m",
        ][..],
        &["track", "a.csv", "--model", "m.json", "-o", "t2"],
    ] {
        let err = said(args);
        assert!(!err.contains("back-of-hand"), "{args:?}: {err}");
    }
}
