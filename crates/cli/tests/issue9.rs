//! Issue #9: the defects a new user meets on the first day (marker-set placement,
//! exit statuses, outputs that are inputs, interruptions, mismatched inputs) and the files
//! other tools read (`joints.mot`, the filled marker file, `model --osim`).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn excerpt() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/hand_embodiment/recording_excerpt.tsv")
}

fn run(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_handpose"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the handpose binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn ok(dir: &Path, args: &[&str]) -> Output {
    let o = run(dir, args);
    assert!(
        o.status.success(),
        "handpose {args:?} failed with {:?}: {}",
        o.status.code(),
        stderr(&o)
    );
    o
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&read(path)).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Item 1: naming the set the model was calibrated for is the same run as naming none;
/// another set or a file is a reported choice with a warning.
#[test]
fn markerset_flag_keeps_the_calibrated_placement() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let x = excerpt();
    let x = x.to_str().unwrap();
    ok(
        d,
        &[
            "calibrate",
            x,
            "--markerset",
            "glove13",
            "-o",
            "m.json",
            "-q",
        ],
    );
    ok(d, &["track", x, "--model", "m.json", "-o", "plain", "-q"]);
    let named = ok(
        d,
        &[
            "track",
            x,
            "--model",
            "m.json",
            "-o",
            "named",
            "--markerset",
            "glove13",
            "-q",
        ],
    );
    assert!(stderr(&named).is_empty(), "{}", stderr(&named));
    assert_eq!(
        read(&d.join("plain/joints.csv")),
        read(&d.join("named/joints.csv"))
    );
    let plain = json(&d.join("plain/report.json"));
    let r = json(&d.join("named/report.json"));
    assert_eq!(plain["fit_error"], r["fit_error"]);
    assert!(
        r["fit_error"]["mean"].as_f64().unwrap() < 0.01,
        "{}",
        r["fit_error"]
    );
    assert_eq!(r["markerset"]["name"], "glove13");
    assert_eq!(r["markerset"]["placement"], "calibrated");
    assert_eq!(plain["markerset"]["placement"], "calibrated");

    // A marker-set file: the file's placement, said in report.json and on stderr.
    let set = ok(d, &["model", "--markerset", "glove13"]);
    std::fs::write(d.join("g.ron"), &set.stdout).unwrap();
    let o = ok(
        d,
        &[
            "track",
            x,
            "--model",
            "m.json",
            "-o",
            "file",
            "--markerset",
            "g.ron",
            "-q",
        ],
    );
    assert!(stderr(&o).contains("handpose: warning:"), "{}", stderr(&o));
    let r = json(&d.join("file/report.json"));
    assert_eq!(r["markerset"]["placement"], "file");
    assert_eq!(r["warnings"].as_array().unwrap().len(), 1);
}

/// Items 1 and 10: a model calibrated for another marker set is said loudly.
#[test]
fn model_of_another_marker_set_warns() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    ok(
        d,
        &[
            "synth",
            "-o",
            "a.csv",
            "--frames",
            "30",
            "--markerset",
            "lien7",
            "--truth",
            "lien.json",
        ],
    );
    ok(
        d,
        &[
            "synth",
            "-o",
            "g.csv",
            "--frames",
            "30",
            "--markerset",
            "glove13",
        ],
    );
    let o = ok(d, &["track", "g.csv", "--model", "lien.json", "-o", "o"]);
    let err = stderr(&o);
    assert!(
        err.contains("warning") && err.contains("calibrated for marker set lien7"),
        "{err}"
    );
    let r = json(&d.join("o/report.json"));
    assert_eq!(r["markerset"]["name"], "glove13");
    assert_eq!(r["markerset"]["placement"], "default");
    let o = ok(
        d,
        &[
            "track",
            "g.csv",
            "--model",
            "lien.json",
            "-o",
            "o2",
            "--markerset",
            "glove13",
        ],
    );
    assert!(stderr(&o).contains("calibrated for marker set lien7"));
}
