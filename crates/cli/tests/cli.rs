//! The `handpose` binary against the contract of `docs/cli.md`: files, headers, row counts,
//! exit statuses and one-line errors. Every test runs the built binary in a temp dir.

use std::path::Path;

mod common;
use common::{entries, excerpt, fails, ok, run, stderr};

use handpose::kinematics::DOF_NAMES;

const MARKERS_HEADER: &str = "frame,time_s,marker,x_mm,y_mm,z_mm,status";

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&read(path)).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

const TRACK_FILES: [&str; 8] = [
    "fit_error.png",
    "fit_error.svg",
    "joints.csv",
    "markers.csv",
    "pose.bvh",
    "posture.png",
    "posture.svg",
    "report.json",
];

/// Checks the files of a `track` output directory: every file, the headers, one row per
/// frame (joints) and per frame and marker (markers), and the report's required keys.
fn check_track_dir(dir: &Path, frames: usize, markers: usize) -> serde_json::Value {
    let names = entries(dir);
    for f in TRACK_FILES {
        assert!(
            names.contains(&f.to_string()),
            "{} lacks {f}: {names:?}",
            dir.display()
        );
    }
    let joints = read(&dir.join("joints.csv"));
    let mut lines = joints.lines();
    let header = format!("frame,time_s,{}", DOF_NAMES.join(","));
    assert_eq!(lines.next(), Some(header.as_str()));
    assert_eq!(lines.count(), frames);
    let m = read(&dir.join("markers.csv"));
    let mut lines = m.lines();
    assert_eq!(lines.next(), Some(MARKERS_HEADER));
    assert_eq!(lines.count(), frames * markers);
    let report = json(&dir.join("report.json"));
    assert_eq!(report["frames"], frames);
    for key in [
        "observed",
        "predicted",
        "missing",
        "ghosts_rejected",
        "reappeared",
    ] {
        assert!(report[key].is_u64(), "report.json {key}: {}", report[key]);
    }
    let total = ["observed", "predicted", "missing"]
        .iter()
        .map(|k| report[k].as_u64().unwrap())
        .sum::<u64>();
    assert_eq!(total as usize, frames * markers);
    assert!(report["fit_error"]["mean"].is_f64());
    assert!(report["fit_error"]["max"].is_f64());
    assert_eq!(report["markers"].as_array().unwrap().len(), markers);
    assert!(read(&dir.join("pose.bvh")).starts_with("HIERARCHY"));
    assert!(read(&dir.join("fit_error.svg")).starts_with("<svg"));
    report
}

#[test]
fn demo_writes_every_file() {
    let tmp = tempfile::tempdir().unwrap();
    let out = ok(tmp.path(), &["demo", "-o", "d"]);
    let dir = tmp.path().join("d");
    let report = check_track_dir(&dir, 600, 13);
    for f in [
        "MODEL.json",
        "MODEL.calibration.png",
        "MODEL.calibration.svg",
        "input.csv",
        "truth.json",
    ] {
        assert!(dir.join(f).is_file(), "demo lacks {f}");
    }
    assert!(out.contains("calibration error E(i)"), "{out}");
    assert!(out.contains("identification"), "{out}");
    assert!(out.contains("fit error"), "{out}");
    assert!(report["fit_error"]["mean"].as_f64().unwrap() < 0.02);
    assert!(report["identification"]["accuracy"].as_f64().unwrap() > 0.99);
    let model = json(&dir.join("MODEL.json"));
    assert_eq!(model["hand"], "right");
    for d in ["thumb", "index", "middle", "ring", "little"] {
        assert_eq!(model["digits"][d]["scales"].as_array().unwrap().len(), 2);
        assert!(
            model["calibration"]["digits"][d]["calibration_error"]
                .as_f64()
                .unwrap()
                < 0.1
        );
    }
    // Nothing left behind but the outputs.
    assert!(entries(&dir).iter().all(|n| !n.starts_with('.')));
}

#[test]
fn quiet_prints_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let o = run(
        tmp.path(),
        &["--quiet", "synth", "-o", "a.csv", "--frames", "20"],
    );
    assert!(o.status.success());
    assert!(o.stdout.is_empty() && o.stderr.is_empty());
    let o = run(tmp.path(), &["convert", "a.csv", "b.tsv", "--quiet"]);
    assert!(o.status.success());
    assert!(o.stdout.is_empty() && o.stderr.is_empty());
}

#[test]
fn synth_inspect_convert_round_trip() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    ok(
        d,
        &[
            "synth",
            "-o",
            "a.trc",
            "--truth",
            "t.json",
            "--frames",
            "150",
            "--seed",
            "5",
            "--occlusions",
            "4",
            "--ghosts",
            "2",
            "--motion",
            "mixed",
        ],
    );
    let a: serde_json::Value =
        serde_json::from_str(&ok(d, &["inspect", "a.trc", "--json"])).unwrap();
    assert_eq!(a["frames"], 150);
    assert_eq!(a["rate_hz"], 100.0);
    assert_eq!(a["units"], "mm");
    assert!(a["first_frame_in_file"].is_u64());
    let markers = a["markers"].as_array().unwrap();
    assert_eq!(markers.len(), 15, "13 glove13 markers and 2 ghost columns");
    assert_eq!(markers[0]["name"], "hand_top");
    for m in markers {
        for k in ["name", "missing_frames", "gaps", "longest_gap"] {
            assert!(!m[k].is_null(), "{m}");
        }
    }
    let hidden: u64 = markers[..13]
        .iter()
        .map(|m| m["missing_frames"].as_u64().unwrap())
        .sum();
    assert!(hidden > 0, "the occlusions are gaps");
    for ext in ["csv", "tsv", "c3d"] {
        let name = format!("b.{ext}");
        ok(d, &["convert", "a.trc", &name]);
        let b: serde_json::Value =
            serde_json::from_str(&ok(d, &["inspect", &name, "--json"])).unwrap();
        assert_eq!(b["frames"], a["frames"], "{ext}");
        assert_eq!(b["rate_hz"], a["rate_hz"], "{ext}");
        assert_eq!(b["markers"], a["markers"], "{ext}");
    }
    // The truth: the model schema plus one frame of the 27 DOF per frame.
    let t = json(&d.join("t.json"));
    assert_eq!(t["hand"], "right");
    let frames = t["frames"].as_array().unwrap();
    assert_eq!(frames.len(), 150);
    assert_eq!(frames[1]["frame"], 1);
    assert_eq!(frames[1]["time_s"], 0.01);
    assert_eq!(frames[0]["joints_deg"].as_object().unwrap().len(), 27);
    assert!(frames[0]["joints_deg"]["index_pip_flex"].is_f64());
    // Human-readable inspect names the rate and every marker.
    let text = ok(d, &["inspect", "b.c3d"]);
    assert!(
        text.contains("rate_hz") && text.contains("little_middle"),
        "{text}"
    );
    // --scales FILE.json: the subject of the truth file again.
    ok(
        d,
        &[
            "synth", "-o", "c.csv", "--frames", "10", "--scales", "t.json",
        ],
    );
}

#[test]
fn calibrate_and_track_a_synthetic_file() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    ok(
        d,
        &[
            "synth",
            "-o",
            "take.c3d",
            "--frames",
            "400",
            "--occlusions",
            "4",
            "--seed",
            "2",
        ],
    );
    let out = ok(
        d,
        &["calibrate", "take.c3d", "-o", "subject.json", "--seed", "1"],
    );
    assert!(out.contains("index"), "{out}");
    for f in [
        "subject.json",
        "subject.calibration.png",
        "subject.calibration.svg",
    ] {
        assert!(d.join(f).is_file(), "{f}");
    }
    let model = json(&d.join("subject.json"));
    assert!(model["markerset"].is_object());
    assert_eq!(
        model["calibration"]["marker_residuals"]
            .as_array()
            .unwrap()
            .len(),
        13
    );
    ok(
        d,
        &[
            "calibrate",
            "take.c3d",
            "-o",
            "part.json",
            "--frames",
            "100..300",
        ],
    );
    ok(
        d,
        &["track", "take.c3d", "--model", "subject.json", "-o", "out"],
    );
    let r = check_track_dir(&d.join("out"), 400, 13);
    assert!(
        r["fit_error"]["mean"].as_f64().unwrap() < 0.02,
        "{}",
        r["fit_error"]
    );
    assert!(
        r["predicted"].as_u64().unwrap() > 0,
        "occluded markers are predicted"
    );
    ok(
        d,
        &[
            "track",
            "take.c3d",
            "--model",
            "subject.json",
            "-o",
            "paper",
            "--paper",
        ],
    );
    assert_eq!(json(&d.join("paper/report.json"))["mode"], "paper");
}

#[test]
fn batch_tracks_each_input_into_its_own_directory() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::create_dir(d.join("takes")).unwrap();
    ok(
        d,
        &[
            "synth",
            "-o",
            "takes/a.trc",
            "--frames",
            "60",
            "--seed",
            "1",
        ],
    );
    ok(
        d,
        &[
            "synth",
            "-o",
            "takes/b.csv",
            "--frames",
            "80",
            "--seed",
            "2",
        ],
    );
    ok(
        d,
        &[
            "synth",
            "-o",
            "truth.trc",
            "--frames",
            "10",
            "--truth",
            "m.json",
        ],
    );
    ok(d, &["track", "takes", "--model", "m.json", "-o", "out"]);
    assert_eq!(entries(&d.join("out")), vec!["a", "b"]);
    check_track_dir(&d.join("out/a"), 60, 13);
    check_track_dir(&d.join("out/b"), 80, 13);
    ok(
        d,
        &[
            "track",
            "takes/a.trc",
            "takes/b.csv",
            "--model",
            "m.json",
            "-o",
            "out2",
        ],
    );
    assert_eq!(entries(&d.join("out2")), vec!["a", "b"]);
}

/// `(observed rows equal to the file's labeled position, observed rows, labeled samples)`.
fn compare_with_labels(markers_csv: &str) -> (usize, usize, usize) {
    compare_with(
        &handpose::io::read_markers(&excerpt()).unwrap(),
        markers_csv,
    )
}

/// (observed rows equal to the labeled sample, observed rows, labeled samples).
fn compare_with(
    seq: &handpose::markers::MarkerSequence,
    markers_csv: &str,
) -> (usize, usize, usize) {
    let mut equal = 0;
    let mut observed = 0;
    let mut labeled = 0;
    for line in markers_csv.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let k: usize = f[0].parse().unwrap();
        let col = seq.marker_index(f[2]).unwrap();
        let truth = seq.sample(k, col);
        if truth.is_some() {
            labeled += 1;
        }
        if f[6] == "observed" {
            observed += 1;
            let p = [f[3], f[4], f[5]].map(|v| v.parse::<f64>().unwrap());
            if truth == Some(p) {
                equal += 1;
            }
        }
    }
    (equal, observed, labeled)
}

#[test]
fn tracks_the_real_excerpt_labeled_and_unlabeled() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let x = excerpt();
    let x = x.to_str().unwrap();
    ok(d, &["calibrate", x, "-o", "real.json"]);
    ok(d, &["track", x, "--model", "real.json", "-o", "labeled"]);
    check_track_dir(&d.join("labeled"), 800, 13);
    // Labeled: every observed row is the file's sample, and every sample is observed.
    let (equal, observed, labeled) = compare_with_labels(&read(&d.join("labeled/markers.csv")));
    assert_eq!(equal, observed);
    assert_eq!(observed, labeled);

    ok(
        d,
        &[
            "track",
            x,
            "--model",
            "real.json",
            "-o",
            "unlabeled",
            "--unlabeled",
        ],
    );
    let r = check_track_dir(&d.join("unlabeled"), 800, 13);
    assert_eq!(r["unlabeled"], true);
    // The 8 arm, back and pillow markers are points of no hand marker.
    let id = &r["identification"];
    assert_eq!(id["other_points"], 8 * 799);
    assert!(r["ghosts_rejected"].as_u64().unwrap() > 0);
    let (equal, observed, labeled) = compare_with_labels(&read(&d.join("unlabeled/markers.csv")));
    let precision = equal as f64 / observed as f64;
    let recall = equal as f64 / labeled as f64;
    eprintln!(
        "unlabeled excerpt: {equal} of {observed} observed rows equal the labels ({precision:.5}); {recall:.5} of {labeled} labeled samples identified"
    );
    // Issue #6 asked for at least 99.99 % at 100 Hz. Measured 100 % again since issue #11's
    // fix of the middle_tip/ring_tip swap at excerpt frames ~170-172 (99.971 % before).
    assert!(
        precision >= 0.9999,
        "identified points are the labeled ones: {precision}"
    );
    // Every labeled sample is found again, including after the real thumb gaps (the same
    // 3 frames are the misses).
    assert!(recall >= 0.9997, "labeled samples identified: {recall}");

    // Decimated to the paper's 10 Hz: at least 99.9 % (issue #6).
    let ten = handpose::io::read_markers(&excerpt())
        .unwrap()
        .decimate(10)
        .unwrap();
    handpose::io::write_markers(&d.join("ten.tsv"), &ten).unwrap();
    ok(
        d,
        &[
            "track",
            "ten.tsv",
            "--model",
            "real.json",
            "-o",
            "ten",
            "--unlabeled",
        ],
    );
    check_track_dir(&d.join("ten"), 80, 13);
    let (equal, observed, labeled) = compare_with(&ten, &read(&d.join("ten/markers.csv")));
    let precision = equal as f64 / observed as f64;
    let recall = equal as f64 / labeled as f64;
    eprintln!(
        "unlabeled excerpt at 10 Hz: {equal} of {observed} ({precision:.5}), recall {recall:.5}"
    );
    assert!(
        precision >= 0.999 && recall >= 0.999,
        "10 Hz: {precision} {recall}"
    );
}

/// A second `track` into the same directory replaces every file whole (a new file under the
/// old name, never the old one rewritten in place: another link to the old file keeps the
/// old content) and leaves nothing hidden behind (session 9: the replaced files are freed
/// from the staging directory after the renames).
#[test]
fn a_second_track_into_the_same_directory_replaces_each_file_whole() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let x = excerpt();
    let x = x.to_str().unwrap();
    ok(d, &["calibrate", x, "-o", "real.json"]);
    ok(d, &["track", x, "--model", "real.json", "-o", "out"]);
    let out = d.join("out");
    let first = entries(&out);
    let joints = std::fs::read(out.join("joints.csv")).unwrap();
    std::fs::hard_link(out.join("joints.csv"), d.join("old_joints.csv")).unwrap();
    ok(
        d,
        &[
            "track",
            x,
            "--model",
            "real.json",
            "-o",
            "out",
            "--unlabeled",
        ],
    );
    assert_eq!(entries(&out), first);
    assert!(first.iter().all(|n| !n.starts_with('.')), "{first:?}");
    check_track_dir(&out, 800, 13);
    assert_eq!(std::fs::read(d.join("old_joints.csv")).unwrap(), joints);
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        let ino = |p: &Path| std::fs::metadata(p).unwrap().ino();
        assert_ne!(ino(&out.join("joints.csv")), ino(&d.join("old_joints.csv")));
        assert_eq!(
            std::fs::metadata(d.join("old_joints.csv")).unwrap().nlink(),
            1
        );
    }
}

#[test]
fn usage_errors_exit_2() {
    let tmp = tempfile::tempdir().unwrap();
    for args in [
        &["track"][..],
        &["bogus"],
        &["synth"],
        &["track", "a.tsv", "-o", "x"],
        &["synth", "-o", "a.csv", "--motion", "dance"],
        &["inspect", "a.tsv", "--units", "furlong"],
        &[
            "track", "a.tsv", "--model", "m.json", "-o", "x", "--exact", "--paper",
        ],
    ] {
        let o = run(tmp.path(), args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
    }
    let help = ok(tmp.path(), &["track", "--help"]);
    for flag in [
        "--model",
        "--unlabeled",
        "--paper",
        "--markerset",
        "--units",
        "--quiet",
        "--seed",
    ] {
        assert!(help.contains(flag), "track --help lacks {flag}");
    }
}

#[test]
fn errors_exit_1_with_one_line_naming_the_file() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    fails(d, &["inspect", "nope.tsv"], "nope.tsv");
    std::fs::write(
        d.join("x.c3d"),
        b"this is not a c3d file at all, just some garbage bytes",
    )
    .unwrap();
    fails(d, &["inspect", "x.c3d"], "x.c3d");
    fails(d, &["convert", "x.c3d", "y.trc"], "x.c3d");
    assert!(!d.join("y.trc").exists());
    fails(d, &["calibrate", "x.c3d", "-o", "m.json"], "x.c3d");
    assert!(!d.join("m.json").exists());
    ok(
        d,
        &[
            "synth", "-o", "a.csv", "--frames", "30", "--truth", "m.json",
        ],
    );
    fails(
        d,
        &["synth", "-o", "b.csv", "--markerset", "nosuchset"],
        "nosuchset",
    );
    fails(
        d,
        &[
            "calibrate",
            "a.csv",
            "-o",
            "c.json",
            "--markerset",
            "nosuchset",
        ],
        "nosuchset",
    );
    fails(
        d,
        &[
            "track",
            "a.csv",
            "--model",
            "m.json",
            "-o",
            "o",
            "--markerset",
            "nosuchset",
        ],
        "nosuchset",
    );
    fails(
        d,
        &["track", "a.csv", "--model", "missing.json", "-o", "o"],
        "missing.json",
    );
    fails(
        d,
        &["track", "x.c3d", "--model", "m.json", "-o", "o"],
        "x.c3d",
    );
    fails(d, &["convert", "a.csv", "b.xyz"], "b.xyz");
    std::fs::write(d.join("bad.json"), "{ \"hand\": \"up\" }").unwrap();
    fails(
        d,
        &["track", "a.csv", "--model", "bad.json", "-o", "o"],
        "bad.json",
    );
    // A value out of range is a usage error (issue #9): exit 2.
    let o = run(
        d,
        &["calibrate", "a.csv", "-o", "c.json", "--frames", "9..3"],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--frames"));
    // No half-written output after any of these failures.
    assert!(!d.join("o").exists());
    assert!(!d.join("c.json").exists());
    assert!(!d.join("b.csv").exists());
    // A tracker parameter the tracker refuses: a usage error, and no output directory.
    let o = run(
        d,
        &[
            "track",
            "a.csv",
            "--model",
            "m.json",
            "-o",
            "o",
            "--gate-mm=-1",
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(!d.join("o").exists());
    // A directory that exists keeps only what it had.
    std::fs::create_dir(d.join("keep")).unwrap();
    std::fs::write(d.join("keep/old.txt"), "old").unwrap();
    fails(
        d,
        &["track", "x.c3d", "--model", "m.json", "-o", "keep"],
        "x.c3d",
    );
    assert_eq!(entries(&d.join("keep")), vec!["old.txt"]);
}

#[test]
fn model_prints_the_default_model_and_marker_sets() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let ron = ok(d, &["model"]);
    assert!(ron.contains("index"), "{ron}");
    let j: serde_json::Value = serde_json::from_str(&ok(d, &["model", "--json"])).unwrap();
    assert_eq!(j["hand"], "right");
    assert!(j["digits"]["little"]["segment_lengths_mm"].is_array());
    // The printed model is a MODEL.json that `track` takes.
    std::fs::write(d.join("avg.json"), serde_json::to_string(&j).unwrap()).unwrap();
    ok(d, &["synth", "-o", "a.csv", "--frames", "30"]);
    ok(d, &["track", "a.csv", "--model", "avg.json", "-o", "o"]);
    for set in ["lien7", "dorsum3-tips", "glove13"] {
        assert!(ok(d, &["model", "--markerset", set]).contains(set));
        let j: serde_json::Value =
            serde_json::from_str(&ok(d, &["model", "--markerset", set, "--json"])).unwrap();
        assert_eq!(j["name"], set);
    }
    fails(d, &["model", "--markerset", "nosuchset"], "nosuchset");
}

#[test]
fn vicon_subject_prefixes_are_matched() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    ok(
        d,
        &[
            "synth",
            "-o",
            "a.csv",
            "--frames",
            "40",
            "--markerset",
            "lien7",
            "--truth",
            "m.json",
        ],
    );
    let text = read(&d.join("a.csv"));
    let mut out = String::new();
    for (i, line) in text.lines().enumerate() {
        if i == 0 {
            out.push_str(line);
        } else {
            let mut f: Vec<String> = line.split(',').map(str::to_string).collect();
            f[2] = format!("Subject1:{}", f[2]);
            out.push_str(&f.join(","));
        }
        out.push('\n');
    }
    std::fs::write(d.join("vicon.csv"), out).unwrap();
    ok(d, &["track", "vicon.csv", "--model", "m.json", "-o", "o"]);
    let r = check_track_dir(&d.join("o"), 40, 7);
    assert_eq!(r["markerset"]["name"], "lien7");
    assert_eq!(r["markerset"]["placement"], "calibrated");
}

/// The `[default: X]` of every option of `handpose SUB --help`, by long flag.
fn help_defaults(sub: &str) -> Vec<(String, String)> {
    let dir = tempfile::tempdir().unwrap();
    let help = ok(dir.path(), &[sub, "--help"]);
    let mut out = Vec::new();
    let mut flag: Option<String> = None;
    for line in help.lines() {
        let t = line.trim_start();
        if t.starts_with('-') {
            flag = t
                .split([' ', ','])
                .find(|w| w.starts_with("--"))
                .map(str::to_string);
        }
        if let (Some(f), Some(i)) = (&flag, t.find("[default: ")) {
            let rest = &t[i + "[default: ".len()..];
            out.push((f.clone(), rest[..rest.find(']').unwrap()].to_string()));
        }
    }
    out
}

/// docs/cli.md's option tables, per subcommand: (flag, default column).
fn documented_defaults() -> Vec<(String, String, String)> {
    let text = read(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/cli.md"));
    let mut out = Vec::new();
    let mut sub = String::new();
    for line in text.lines() {
        if let Some(h) = line.strip_prefix("## `handpose ") {
            sub = h.split([' ', '`']).next().unwrap().to_string();
        } else if line.starts_with("## ") {
            sub.clear();
        } else if let Some(row) = line.strip_prefix("| `")
            && !sub.is_empty()
        {
            let cells: Vec<&str> = row.split(" | ").collect();
            // One row may document several flags with one default each
            // (`--min-len F`, `--max-len F` | 3, 30).
            let flags: Vec<&str> = cells[0]
                .split([' ', '`', ','])
                .filter(|w| w.starts_with("--"))
                .collect();
            if flags.is_empty() || cells.len() < 2 {
                continue;
            }
            let default = cells[1].replace('`', "");
            let defaults: Vec<&str> = default.split(", ").collect();
            for (k, flag) in flags.iter().enumerate() {
                let d = if defaults.len() == flags.len() {
                    defaults[k]
                } else {
                    default.as_str()
                };
                out.push((sub.clone(), flag.to_string(), d.to_string()));
            }
        }
    }
    out
}

#[test]
fn docs_cli_md_defaults_equal_the_help_output() {
    let documented = documented_defaults();
    let mut compared = 0;
    // Every subcommand with an option table in docs/cli.md.
    for sub in ["synth", "calibrate", "track", "fill", "view", "evaluate"] {
        for (flag, default) in help_defaults(sub) {
            let Some((_, _, doc)) = documented.iter().find(|(s, f, _)| s == sub && *f == flag)
            else {
                continue;
            };
            assert_eq!(
                doc, &default,
                "docs/cli.md says `handpose {sub} {flag}` defaults to {doc}, --help says {default}"
            );
            compared += 1;
        }
    }
    // Twelve before fill, view and evaluate joined (track's --gate-mm and --ghost-cost-mm
    // among them): a parser that stopped finding rows must not pass by comparing nothing.
    assert!(compared >= 12, "only {compared} defaults compared");
}
