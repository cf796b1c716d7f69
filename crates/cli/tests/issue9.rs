//! Issue #9: the defects a new user meets on the first day (marker-set placement,
//! exit statuses, outputs that are inputs, interruptions, mismatched inputs) and the files
//! other tools read (`joints.mot`, the filled marker file, `model --osim`).

use std::path::Path;
use std::process::Command;

mod common;
use common::{excerpt, run, stderr, succeeds};

/// Runs and requires `status` with exactly one line on stderr that contains `what`.
fn fails_with(dir: &Path, args: &[&str], status: i32, what: &str) -> String {
    let o = run(dir, args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(status), "handpose {args:?}: {err}");
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert!(
        lines.iter().any(|l| l.contains(what)),
        "{args:?}: {err:?} should say {what:?}"
    );
    err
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
    succeeds(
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
    succeeds(d, &["track", x, "--model", "m.json", "-o", "plain", "-q"]);
    let named = succeeds(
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
    let set = succeeds(d, &["model", "--markerset", "glove13"]);
    std::fs::write(d.join("g.ron"), &set.stdout).unwrap();
    let o = succeeds(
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
    succeeds(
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
    succeeds(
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
    let o = succeeds(d, &["track", "g.csv", "--model", "lien.json", "-o", "o"]);
    let err = stderr(&o);
    assert!(
        err.contains("warning") && err.contains("calibrated for marker set lien7"),
        "{err}"
    );
    let r = json(&d.join("o/report.json"));
    assert_eq!(r["markerset"]["name"], "glove13");
    assert_eq!(r["markerset"]["placement"], "default");
    let o = succeeds(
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

/// Items 6 and 11: one message per error; every usage error exits 2, negative numbers are
/// values, subcommands say `handpose <version>`, `-o -` is refused.
#[test]
fn usage_errors_exit_2_and_errors_say_it_once() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let err = fails_with(d, &["inspect", "nope.tsv"], 1, "nope.tsv");
    assert_eq!(
        err.matches("No such file").count(),
        1,
        "the cause is said once: {err}"
    );
    succeeds(
        d,
        &[
            "synth", "-o", "a.csv", "--frames", "30", "--truth", "m.json",
        ],
    );
    fails_with(d, &["synth", "-o", "b.csv", "--noise-mm", "-1"], 2, "noise");
    fails_with(d, &["synth", "-o", "b.csv", "--noise-mm=-1"], 2, "noise");
    fails_with(d, &["synth", "-o", "b.csv", "--rate", "-5"], 2, "rate");
    fails_with(d, &["synth", "-o", "b.csv", "--frames", "0"], 2, "frames");
    fails_with(
        d,
        &["calibrate", "a.csv", "-o", "c.json", "--frames", "10..5"],
        2,
        "--frames",
    );
    fails_with(
        d,
        &[
            "track",
            "a.csv",
            "--model",
            "m.json",
            "-o",
            "o",
            "--gate-mm",
            "-1",
        ],
        2,
        "gate_mm",
    );
    fails_with(d, &["inspect", "a.csv", "--units", "furlong"], 2, "furlong");
    for args in [
        &["synth", "-o", "-"][..],
        &["convert", "a.csv", "-"],
        &["track", "a.csv", "--model", "m.json", "-o", "-"],
        &["calibrate", "a.csv", "-o", "-"],
    ] {
        fails_with(d, args, 2, "stdout");
    }
    assert!(!d.join("-").exists());
    assert!(!d.join("b.csv").exists());
    assert!(!d.join("o").exists());
    for sub in ["track", "synth", "convert"] {
        let o = succeeds(d, &[sub, "--version"]);
        assert_eq!(
            String::from_utf8_lossy(&o.stdout).trim(),
            format!("handpose {}", env!("CARGO_PKG_VERSION"))
        );
    }
}

/// Item 4: an output that is the input (through any path) is refused; an output directory
/// that is a file says so.
#[test]
fn output_that_is_the_input_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    succeeds(
        d,
        &[
            "synth", "-o", "a.csv", "--frames", "30", "--truth", "m.json",
        ],
    );
    let before = read(&d.join("a.csv"));
    std::fs::create_dir(d.join("sub")).unwrap();
    std::os::unix::fs::symlink(d.join("a.csv"), d.join("link.csv")).unwrap();
    for out in ["a.csv", "./a.csv", "sub/../a.csv", "link.csv"] {
        fails_with(d, &["convert", "a.csv", out], 2, "is the input");
    }
    std::fs::hard_link(d.join("a.csv"), d.join("hard.csv")).unwrap();
    fails_with(d, &["convert", "hard.csv", "a.csv"], 2, "is the input");
    assert_eq!(read(&d.join("a.csv")), before);
    // Tracking into the directory the input sits in, under an output's name.
    std::fs::create_dir(d.join("out")).unwrap();
    std::fs::copy(d.join("a.csv"), d.join("out/markers.csv")).unwrap();
    fails_with(
        d,
        &["track", "out/markers.csv", "--model", "m.json", "-o", "out"],
        2,
        "is the input",
    );
    std::fs::write(d.join("file"), "x").unwrap();
    fails_with(
        d,
        &["track", "a.csv", "--model", "m.json", "-o", "file"],
        1,
        "not a directory",
    );
    assert_eq!(read(&d.join("file")), "x");
}

/// Item 9: Ctrl-C while `track` writes leaves neither the staging directory nor the
/// directory it created.
#[test]
fn ctrl_c_leaves_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    succeeds(
        d,
        &[
            "synth", "-o", "big.csv", "--frames", "60000", "--truth", "m.json", "-q",
        ],
    );
    let mut child = Command::new(env!("CARGO_BIN_EXE_handpose"))
        .args(["track", "big.csv", "--model", "m.json", "-o", "out", "-q"])
        .current_dir(d)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let out = d.join("out");
    let t0 = std::time::Instant::now();
    let staging = loop {
        let found = std::fs::read_dir(&out).ok().and_then(|mut r| {
            r.find_map(|e| {
                let e = e.ok()?;
                e.file_name()
                    .to_string_lossy()
                    .starts_with(".handpose-staging")
                    .then(|| e.path())
            })
        });
        if let Some(s) = found {
            break s;
        }
        assert!(
            child.try_wait().unwrap().is_none(),
            "track finished before it could be interrupted"
        );
        assert!(
            t0.elapsed().as_secs() < 300,
            "no staging directory appeared"
        );
        std::thread::sleep(std::time::Duration::from_millis(2));
    };
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
    assert!(!staging.exists(), "{} left", staging.display());
    assert!(!out.exists(), "the created output directory is left");
    let mut left: Vec<String> = std::fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    left.sort();
    assert_eq!(left, ["big.csv", "m.json"]);
}

/// Items 7, 8 and 12: `track` writes the filled markers in the input's format (predicted
/// samples computed) and `joints.mot`; `markers.csv` is a marker file; joints.csv holds
/// floats; `model --osim` has the 27 coordinates and the set's markers.
#[test]
fn track_writes_filled_markers_mot_and_floats() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    succeeds(
        d,
        &[
            "synth",
            "-o",
            "a.tsv",
            "--frames",
            "200",
            "--occlusions",
            "6",
            "--truth",
            "m.json",
            "--seed",
            "3",
        ],
    );
    succeeds(
        d,
        &[
            "track",
            "a.tsv",
            "--model",
            "m.json",
            "-o",
            "o",
            "--markers-out",
            "f.c3d",
            "-q",
        ],
    );
    let r = json(&d.join("o/report.json"));
    let predicted = r["predicted"].as_u64().unwrap() as usize;
    assert!(predicted > 0, "the occlusions give predicted samples");
    let input = handpose::io::read_markers(&d.join("a.tsv")).unwrap();
    for file in ["o/markers_filled.tsv", "f.c3d"] {
        let filled = handpose::io::read_markers(&d.join(file)).unwrap();
        assert_eq!(filled.names(), input.names(), "{file}");
        let (mut added, mut computed) = (0, 0);
        for k in 0..filled.frame_count() {
            for m in 0..filled.marker_count() {
                let (a, b) = (input.frame(k)[m], filled.frame(k)[m]);
                if let Some(a) = a {
                    // C3D stores f32: equal to 1e-3 mm.
                    let b = b.expect("a measured sample is kept");
                    assert!(
                        (0..3).all(|i| (a[i] - b[i]).abs() < 1e-3),
                        "{file}: measured samples kept"
                    );
                }
                if a.is_none() && b.is_some() {
                    added += 1;
                }
                if filled.is_computed(k, m) {
                    computed += 1;
                    assert!(a.is_none() && b.is_some(), "{file}: frame {k} marker {m}");
                }
            }
        }
        assert_eq!(added, predicted, "{file}: every predicted sample");
        if file.ends_with(".c3d") {
            // C3D says it per sample (residual 0); QTM's TSV per marker (`Mixed`).
            assert_eq!(
                computed, predicted,
                "{file}: predicted samples marked computed"
            );
        }
    }
    let tsv = read(&d.join("o/markers_filled.tsv"));
    let types = tsv
        .lines()
        .find(|l| l.starts_with("TRAJECTORY_TYPES"))
        .unwrap();
    assert!(types.contains("Mixed"), "{types}");
    // markers.csv is a marker file for every command.
    let o = succeeds(d, &["inspect", "o/markers.csv", "--json"]);
    let info: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(info["frames"], 200);
    succeeds(d, &["convert", "o/markers.csv", "from_markers.trc"]);

    // joints.mot: OpenSim's Storage header, then time and the 27 DOF.
    let mot = read(&d.join("o/joints.mot"));
    let mut lines = mot.lines();
    let header: Vec<&str> = lines.by_ref().take(7).collect();
    assert_eq!(
        header[..6],
        [
            "joints",
            "version=1",
            "nRows=200",
            "nColumns=28",
            "inDegrees=yes",
            "endheader"
        ]
    );
    let names = header[6].split('\t').collect::<Vec<_>>();
    assert_eq!(names[0], "time");
    assert_eq!(names[1..], handpose::kinematics::DOF_NAMES);
    assert_eq!(lines.clone().count(), 200);
    assert!(lines.all(|l| l.split('\t').count() == 28));

    // joints.csv: every value a float (`0.0`, not `0`).
    let joints = read(&d.join("o/joints.csv"));
    for line in joints.lines().skip(1) {
        for cell in line.split(',').skip(1) {
            assert!(
                cell.is_empty() || cell.contains('.') || cell.contains('e') || cell == "NaN",
                "{cell:?} in {line}"
            );
        }
    }

    // model --osim: the 27 coordinates, the model's marker set on its bodies.
    succeeds(
        d,
        &["model", "--osim", "hand.osim", "--model", "m.json", "-q"],
    );
    let osim = read(&d.join("hand.osim"));
    for n in handpose::kinematics::DOF_NAMES {
        assert!(osim.contains(&format!("<Coordinate name=\"{n}\">")), "{n}");
    }
    assert_eq!(osim.matches("<Marker name=").count(), 13);
    fails_with(d, &["model", "--osim", "-"], 2, "stdout");
}

/// Item 10: a left hand processed as right is said (from the markers' chirality), on
/// `calibrate` and `track`; the right hand tracked as right is not.
#[test]
fn left_hand_processed_as_right_warns() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    succeeds(
        d,
        &[
            "synth",
            "-o",
            "left.csv",
            "--hand",
            "left",
            "--frames",
            "150",
            "--truth",
            "left.json",
        ],
    );
    succeeds(
        d,
        &[
            "synth",
            "-o",
            "right.csv",
            "--frames",
            "150",
            "--truth",
            "right.json",
        ],
    );
    let o = succeeds(d, &["calibrate", "left.csv", "-o", "c.json", "-q"]);
    assert!(
        stderr(&o).contains("fit a left hand better"),
        "{}",
        stderr(&o)
    );
    let o = succeeds(
        d,
        &[
            "track",
            "left.csv",
            "--model",
            "right.json",
            "-o",
            "o",
            "-q",
        ],
    );
    assert!(stderr(&o).contains("--hand left"), "{}", stderr(&o));
    let r = json(&d.join("o/report.json"));
    assert!(r["warnings"][0].as_str().unwrap().contains("left hand"));
    for (file, model) in [("left.csv", "left.json"), ("right.csv", "right.json")] {
        let o = succeeds(d, &["track", file, "--model", model, "-o", "ok", "-q"]);
        assert!(stderr(&o).is_empty(), "{file}: {}", stderr(&o));
        std::fs::remove_dir_all(d.join("ok")).unwrap();
    }
}

/// Item 10: a truncated C3D is read with a warning (present vs declared frames) that
/// report.json keeps; converting to a format that cannot hold a header says what is dropped.
#[test]
fn truncated_c3d_is_said() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    succeeds(
        d,
        &[
            "synth", "-o", "a.c3d", "--frames", "200", "--truth", "m.json",
        ],
    );
    let bytes = std::fs::read(d.join("a.c3d")).unwrap();
    std::fs::write(d.join("cut.c3d"), &bytes[..bytes.len() * 6 / 10]).unwrap();
    let o = succeeds(d, &["inspect", "cut.c3d"]);
    let err = stderr(&o);
    assert!(
        err.contains("handpose: warning: cut.c3d") && err.contains("of the 200 frames"),
        "{err}"
    );
    succeeds(
        d,
        &["track", "cut.c3d", "--model", "m.json", "-o", "o", "-q"],
    );
    let r = json(&d.join("o/report.json"));
    let w = r["warnings"].as_array().unwrap();
    assert!(
        w.iter()
            .any(|w| w.as_str().unwrap().contains("of the 200 frames")),
        "{w:?}"
    );
}
