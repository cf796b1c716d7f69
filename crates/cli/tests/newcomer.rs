//! What a new user trips over (session 16, s16-newcomer): two outputs of one command at
//! the same path.

mod common;
use common::{excerpt, exits};

/// `track --markers-out` naming one of track's own files in DIR: one of the two outputs
/// silently replaced the other (joints.csv became the filled markers, exit 0).
#[test]
fn track_markers_out_is_not_one_of_tracks_outputs() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    std::fs::write(dir.join("avg.json"), common::ok(dir, &["model", "--json"])).unwrap();
    std::fs::copy(excerpt(), dir.join("take.tsv")).unwrap();
    for out in [
        "out/joints.csv",
        "out/markers.csv",
        "./out/../out/markers_filled.tsv",
        "out/./markers.csv",
    ] {
        let args = [
            "-q",
            "track",
            "take.tsv",
            "--model",
            "avg.json",
            "-o",
            "out",
            "--markers-out",
            out,
        ];
        exits(dir, &args, 2, "is one of track's outputs in out");
        assert!(!dir.join("out").exists(), "{out}: nothing written");
    }
    // Beside them, under another name, it is written.
    let args = [
        "-q",
        "track",
        "take.tsv",
        "--model",
        "avg.json",
        "-o",
        "out",
        "--markers-out",
        "out/filled.csv",
    ];
    common::ok(dir, &args);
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
    std::fs::write(dir.join("avg.json"), common::ok(dir, &["model", "--json"])).unwrap();
    let input = excerpt();
    let track = [
        "-q",
        "track",
        input.to_str().unwrap(),
        "--model",
        "avg.json",
        "-o",
        "out",
    ];
    common::ok(dir, &track);
    common::ok(dir, &["-q", "view", "out", "-o", "pages/new/v.html"]);
    let page = std::fs::read_to_string(dir.join("pages/new/v.html")).unwrap();
    assert!(page.starts_with("<!DOCTYPE html>"));
    let left: Vec<_> = std::fs::read_dir(dir.join("pages/new")).unwrap().collect();
    assert_eq!(left.len(), 1, "only the page: {left:?}");
}
