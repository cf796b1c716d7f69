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
