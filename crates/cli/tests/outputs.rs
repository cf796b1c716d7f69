//! Outputs all or nothing: a command that fails after its work (an output path taken by a
//! directory, a rename failing part-way) leaves every output as it was (a newcomer's test of
//! the release binary found `fill` and `track` leaving some outputs replaced).

mod common;
use std::path::Path;

use common::{entries, exits, ok, run, stderr};

/// A synthetic glove13 recording `a.csv` (with gaps) and its subject's model `m.json` in
/// `dir`.
fn synth(dir: &Path) {
    ok(
        dir,
        &[
            "-q",
            "synth",
            "-o",
            "a.csv",
            "--frames",
            "60",
            "--occlusions",
            "3",
            "--truth",
            "m.json",
        ],
    );
}

/// `fill -o keep.c3d` with `keep.gaps.csv` a directory: exit 1, but keep.c3d was replaced.
#[test]
fn a_failed_fill_leaves_its_outputs_as_they_were() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    synth(d);
    std::fs::write(d.join("keep.c3d"), "old").unwrap();
    std::fs::create_dir(d.join("keep.gaps.csv")).unwrap();
    exits(
        d,
        &["fill", "a.csv", "--model", "m.json", "-o", "keep.c3d"],
        1,
        "keep.gaps.csv: is a directory",
    );
    assert_eq!(std::fs::read_to_string(d.join("keep.c3d")).unwrap(), "old");
    assert_eq!(entries(d), ["a.csv", "keep.c3d", "keep.gaps.csv", "m.json"]);
}

/// `track -o tdir --offline` with `tdir/pose.bvh` a directory: exit 1, but joints.csv was
/// replaced and joints.mot, markers.csv, report.json moved in.
#[test]
fn a_failed_track_leaves_its_directory_as_it_was() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    synth(d);
    std::fs::create_dir_all(d.join("tdir/pose.bvh")).unwrap();
    std::fs::write(d.join("tdir/joints.csv"), "old").unwrap();
    for extra in [&["--offline"][..], &[], &["--view"]] {
        let mut args = vec!["track", "a.csv", "--model", "m.json", "-o", "tdir"];
        args.extend_from_slice(extra);
        exits(d, &args, 1, "pose.bvh: is a directory");
        let joints = std::fs::read_to_string(d.join("tdir/joints.csv")).unwrap();
        assert_eq!(joints, "old", "{extra:?}");
        assert_eq!(
            entries(&d.join("tdir")),
            ["joints.csv", "pose.bvh"],
            "{extra:?}"
        );
    }
    // --markers-out and the page too, before the run.
    std::fs::remove_dir(d.join("tdir/pose.bvh")).unwrap();
    std::fs::create_dir_all(d.join("tdir/view.html")).unwrap();
    let args = [
        "track", "a.csv", "--model", "m.json", "-o", "tdir", "--view",
    ];
    exits(d, &args, 1, "view.html: is a directory");
    std::fs::create_dir_all(d.join("m.csv")).unwrap();
    let args = ["track", "a.csv", "--model", "m.json", "-o", "t2"];
    let o = run(d, &[&args[..], &["--markers-out", "m.csv"]].concat());
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("m.csv: is a directory"),
        "{}",
        stderr(&o)
    );
    assert!(!d.join("t2").exists());
}
