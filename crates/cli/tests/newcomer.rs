//! What a new user trips over (session 16, s16-newcomer): two outputs of one command at
//! the same path, a page written into a directory that does not exist yet.

mod common;
use std::path::Path;

use common::{excerpt, exits};

/// The average model as `avg.json` and the real excerpt as `take.tsv` in `dir`, and the
/// arguments of `track take.tsv --model avg.json -o out` followed by `extra`.
fn track_args<'a>(dir: &Path, extra: &[&'a str]) -> Vec<&'a str> {
    std::fs::write(dir.join("avg.json"), common::ok(dir, &["model", "--json"])).unwrap();
    std::fs::copy(excerpt(), dir.join("take.tsv")).unwrap();
    let mut args = vec![
        "-q", "track", "take.tsv", "--model", "avg.json", "-o", "out",
    ];
    args.extend_from_slice(extra);
    args
}

/// `track --markers-out` naming one of track's own files in DIR: one of the two outputs
/// silently replaced the other (joints.csv became the filled markers, exit 0).
#[test]
fn track_markers_out_is_not_one_of_tracks_outputs() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    for out in [
        "out/joints.csv",
        "out/markers.csv",
        "./out/../out/markers_filled.tsv",
        "out/./markers.csv",
    ] {
        let args = track_args(dir, &["--markers-out", out]);
        exits(dir, &args, 2, "is one of track's outputs in out");
        assert!(!dir.join("out").exists(), "{out}: nothing written");
    }
    // Beside them, under another name, it is written.
    common::ok(dir, &track_args(dir, &["--markers-out", "out/filled.csv"]));
    let joints = std::fs::read_to_string(dir.join("out/joints.csv")).unwrap();
    assert!(joints.starts_with("frame,time_s,wrist_tx"));
    assert!(dir.join("out/filled.csv").is_file());
}

/// `view -o` into a directory that does not exist yet: created, as `fill -o`, `convert`,
/// `synth -o` and `model --osim` create theirs (it failed naming a hidden temporary file,
/// `No such file or directory (os error 2) at path ".../.v.html.XXXXXX.tmp"`).
#[test]
fn view_creates_the_directory_of_its_page() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    common::ok(dir, &track_args(dir, &[]));
    common::ok(dir, &["-q", "view", "out", "-o", "pages/new/v.html"]);
    let page = std::fs::read_to_string(dir.join("pages/new/v.html")).unwrap();
    assert!(page.starts_with("<!DOCTYPE html>"));
    let left: Vec<_> = std::fs::read_dir(dir.join("pages/new")).unwrap().collect();
    assert_eq!(left.len(), 1, "only the page: {left:?}");
}

/// A synthetic glove13 TRC in `dir` as `name`, its marker names passed through `rename`.
fn synth_trc(dir: &Path, name: &str, rename: impl Fn(&str) -> String) {
    common::ok(
        dir,
        &[
            "-q",
            "synth",
            "-o",
            "lower.trc",
            "--seed",
            "3",
            "--frames",
            "300",
        ],
    );
    let text = std::fs::read_to_string(dir.join("lower.trc")).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    lines[3] = lines[3]
        .split('\t')
        .map(&rename)
        .collect::<Vec<_>>()
        .join("\t");
    std::fs::write(dir.join(name), lines.join("\n") + "\n").unwrap();
}

/// Labels in upper case (`HAND_TOP`, `INDEX_TIP`, as some labs' files have) matched no
/// shipped set, and `--markerset glove13` did not help: they match ignoring case, and two
/// labels that differ only by case are an error that names both.
#[test]
fn labels_match_marker_names_ignoring_case() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    synth_trc(dir, "upper.trc", |n| n.to_uppercase());
    let inspect = common::ok(dir, &["inspect", "upper.trc"]);
    assert!(inspect.contains("glove13 (13 of its 13"), "{inspect}");
    common::ok(dir, &["-q", "calibrate", "upper.trc", "-o", "up.json"]);
    common::ok(dir, &["-q", "calibrate", "lower.trc", "-o", "low.json"]);
    let model = |f: &str| std::fs::read_to_string(dir.join(f)).unwrap();
    assert_eq!(model("up.json"), model("low.json"));
    for (input, out) in [("upper.trc", "up"), ("lower.trc", "low")] {
        let args = ["-q", "track", input, "--model", "low.json", "-o", out];
        common::ok(dir, &args);
        common::ok(dir, &[&args[..], &["--markerset", "glove13"]].concat());
    }
    let joints = |d: &str| std::fs::read(dir.join(d).join("joints.csv")).unwrap();
    assert_eq!(joints("up"), joints("low"));
    common::ok(
        dir,
        &[
            "-q",
            "fill",
            "upper.trc",
            "--model",
            "low.json",
            "-o",
            "f.trc",
        ],
    );
    // A marker-set file whose names are in upper case meets the labels in either case.
    let mut set = common::ok(dir, &["model", "--markerset", "glove13"]);
    for n in [
        "hand_top",
        "hand_left",
        "hand_right",
        "thumb_tip",
        "index_tip",
        "little_tip",
    ] {
        set = set.replace(&format!("\"{n}\""), &format!("\"{}\"", n.to_uppercase()));
    }
    std::fs::write(dir.join("up.ron"), set).unwrap();
    for input in ["upper.trc", "lower.trc"] {
        let args = [
            "-q",
            "calibrate",
            input,
            "--markerset",
            "up.ron",
            "-o",
            "f.json",
        ];
        common::ok(dir, &args);
        common::ok(dir, &["-q", "track", input, "--model", "f.json", "-o", "f"]);
        let warned = common::stderr(&common::succeeds(
            dir,
            &["track", input, "--model", "f.json", "-o", "f2", "-q"],
        ));
        assert!(warned.is_empty(), "{input}: {warned}");
        std::fs::remove_dir_all(dir.join("f")).unwrap();
        std::fs::remove_dir_all(dir.join("f2")).unwrap();
    }
    synth_trc(dir, "clash.trc", |n| {
        if n == "thumb_tip" {
            "INDEX_TIP".into()
        } else {
            n.into()
        }
    });
    for cmd in [
        &["calibrate", "clash.trc", "-o", "c.json"][..],
        &["track", "clash.trc", "--model", "low.json", "-o", "c"],
    ] {
        common::fails(
            dir,
            cmd,
            "labels INDEX_TIP and index_tip differ only by case",
        );
    }
}

/// `track`'s warning that the markers are of the other hand ended in `(--hand left)`, a
/// flag `track` does not have: it names the command that makes a left-hand model.
#[test]
fn the_other_hand_warning_names_what_to_do() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let synth = [
        "-q", "synth", "-o", "left.csv", "--hand", "left", "--seed", "3",
    ];
    common::ok(dir, &[&synth[..], &["--frames", "200"]].concat());
    std::fs::write(dir.join("avg.json"), common::ok(dir, &["model", "--json"])).unwrap();
    let args = [
        "-q", "track", "left.csv", "--model", "avg.json", "-o", "out",
    ];
    let err = common::stderr(&common::succeeds(dir, &args));
    let remedy = "calibrate a left-hand model (handpose calibrate --hand left) and track with it";
    assert!(err.contains(remedy), "{err}");
    let report = std::fs::read_to_string(dir.join("out/report.json")).unwrap();
    assert!(report.contains(remedy), "{report}");
}

/// `inspect` of a file with two labels that differ only by case said "none of the shipped
/// sets matches", where every other command says why (session 17): it names both.
#[test]
fn inspect_reports_labels_that_differ_only_by_case() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    synth_trc(dir, "clash.trc", |n| {
        if n == "thumb_tip" {
            "INDEX_TIP".into()
        } else {
            n.into()
        }
    });
    let text = common::ok(dir, &["inspect", "clash.trc"]);
    assert!(
        text.contains(
            "marker set:          none: labels INDEX_TIP and index_tip differ only by case"
        ),
        "{text}"
    );
    assert!(text.contains("INDEX_TIP"), "{text}");
}

/// A file without some of the set's markers (no `little_*`, no `ring_tip`): `track` and
/// `fill` said nothing, and joints.csv gave the little finger its rest angles in every frame
/// as if measured (session 17). They warn, naming the absent markers.
#[test]
fn absent_markers_of_the_set_are_named() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    common::ok(
        dir,
        &[
            "-q", "synth", "-o", "t.csv", "--truth", "t.json", "--seed", "6", "--frames", "200",
        ],
    );
    let text = std::fs::read_to_string(dir.join("t.csv")).unwrap();
    let kept: String = text
        .lines()
        .filter(|l| !l.contains(",little_") && !l.contains(",ring_tip,"))
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(dir.join("sub.csv"), kept).unwrap();
    let want = "3 of marker set glove13's 13 markers are not in the file (ring_tip, little_tip, little_middle): a joint that no marker measures keeps its rest angle in every frame of joints.csv (every one of little's)";
    let track = ["track", "sub.csv", "--model", "t.json", "-o", "out", "-q"];
    let err = common::stderr(&common::succeeds(dir, &track));
    assert!(err.contains(want), "{err}");
    let report = std::fs::read_to_string(dir.join("out/report.json")).unwrap();
    assert!(report.contains(want), "{report}");
    let fill = ["fill", "sub.csv", "--model", "t.json", "-o", "f.csv", "-q"];
    let err = common::stderr(&common::succeeds(dir, &fill));
    assert!(err.contains(want), "{err}");
    // The whole file: no such warning.
    let whole = ["track", "t.csv", "--model", "t.json", "-o", "all", "-q"];
    assert!(!common::stderr(&common::succeeds(dir, &whole)).contains("not in the file"));
}
