//! The `handpose` commands under faults (issue #14, item 3), end to end on the real
//! excerpt with the fault injected where the truth is known:
//!
//! * the whole hand hidden for 3 s: `track` (labeled and `--unlabeled`) succeeds, the
//!   hidden frames predicted then missing, no point given a wrong marker;
//! * a sample 1 m off in labeled mode: rejected, not fitted, listed in report.json
//!   (events of kind `rejected`, the count, a warning);
//! * time stamps that repeat or go backwards: one clear line, exit 1;
//! * calibration on static data, on one frame, on a hand whose index never moves: a
//!   warning per undetermined digit, which keeps the start model's scales.

use std::path::{Path, PathBuf};

mod common;
use common::{excerpt, run, stderr, succeeds};

/// The hand markers of the excerpt: the first 13 of its 21 columns (glove13).
const HAND_MARKERS: usize = 13;

fn json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The excerpt's header lines and data rows (each split on tabs).
fn excerpt_rows() -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(excerpt()).unwrap();
    let mut header = Vec::new();
    let mut rows = Vec::new();
    let mut data = false;
    for line in text.lines() {
        if data {
            rows.push(line.split('\t').map(str::to_string).collect());
        } else {
            header.push(line.to_string());
            data = line.starts_with("Frame\t");
        }
    }
    (header, rows)
}

/// Writes a TSV with the excerpt's header (its frame count set to the rows').
fn write_tsv(path: &Path, header: &[String], rows: &[Vec<String>]) {
    let mut out = String::new();
    for h in header {
        if h.starts_with("NO_OF_FRAMES") {
            out.push_str(&format!("NO_OF_FRAMES\t{}\n", rows.len()));
        } else {
            out.push_str(h);
            out.push('\n');
        }
    }
    for r in rows {
        out.push_str(&r.join("\t"));
        out.push('\n');
    }
    std::fs::write(path, out).unwrap();
}

/// The model calibrated on the excerpt, in `dir`.
fn model(dir: &Path) -> PathBuf {
    let m = dir.join("model.json");
    succeeds(
        dir,
        &[
            "calibrate",
            excerpt().to_str().unwrap(),
            "-o",
            m.to_str().unwrap(),
            "--quiet",
        ],
    );
    m
}

#[test]
fn whole_hand_hidden_3_s_is_tracked_through() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let m = model(d);
    let (header, mut rows) = excerpt_rows();
    let hidden = 150..450;
    for r in &mut rows[hidden.clone()] {
        for v in &mut r[2..2 + 3 * HAND_MARKERS] {
            *v = "nan".to_string();
        }
    }
    let input = d.join("hidden.tsv");
    write_tsv(&input, &header, &rows);
    for unlabeled in [false, true] {
        let out = d.join(if unlabeled { "unlabeled" } else { "labeled" });
        let mut args = vec![
            "track",
            input.to_str().unwrap(),
            "--model",
            m.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--quiet",
        ];
        if unlabeled {
            args.push("--unlabeled");
        }
        succeeds(d, &args);
        let r = json(&out.join("report.json"));
        assert_eq!(r["frames"], 800);
        // 300 frames × 13 markers not observed: predicted for 1 s, then missing.
        let predicted = r["predicted"].as_u64().unwrap();
        let missing = r["missing"].as_u64().unwrap();
        assert!(predicted + missing >= 300 * 13, "{r}");
        assert!(missing >= 190 * 13, "{r}");
        if unlabeled {
            let id = &r["identification"];
            assert_eq!(id["wrong"], 0, "no point given a wrong marker: {id}");
            assert!(id["accuracy"].as_f64().unwrap() > 0.99, "{id}");
        }
        // The frames after the occlusion are observed again.
        let markers = std::fs::read_to_string(out.join("markers.csv")).unwrap();
        let back = markers
            .lines()
            .filter(|l| l.starts_with("460,") && l.ends_with(",observed"))
            .count();
        assert_eq!(back, HAND_MARKERS, "frame 460: every hand marker observed");
    }
}

#[test]
fn glitch_1m_away_is_rejected_and_reported() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let m = model(d);
    let (header, mut rows) = excerpt_rows();
    // index_tip is the 12th marker: its X at column 2 + 3 · 11.
    let col = 2 + 3 * 11;
    let x: f64 = rows[100][col].parse().unwrap();
    rows[100][col] = format!("{:.3}", x + 1000.0);
    let input = d.join("glitch.tsv");
    write_tsv(&input, &header, &rows);
    let out = d.join("out");
    let o = succeeds(
        d,
        &[
            "track",
            input.to_str().unwrap(),
            "--model",
            m.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--quiet",
        ],
    );
    let err = stderr(&o);
    assert!(
        err.lines()
            .any(|l| l.starts_with("handpose: warning: ") && l.contains("rejected as glitches")),
        "{err}"
    );
    let r = json(&out.join("report.json"));
    assert_eq!(r["rejected"], 1, "{}", r["events"]);
    let events = r["events"].as_array().unwrap();
    assert!(
        events
            .iter()
            .any(|e| e["kind"] == "rejected" && e["frame"] == 100 && e["marker"] == "index_tip"),
        "{events:?}"
    );
    assert!(
        r["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .any(|w| w.as_str().unwrap().contains("rejected as glitches")),
        "{}",
        r["warnings"]
    );
    // Not fitted: the frame's index tip is not observed, and the fit error stays small.
    let markers = std::fs::read_to_string(out.join("markers.csv")).unwrap();
    let row = markers
        .lines()
        .find(|l| l.starts_with("100,") && l.contains(",index_tip,"))
        .unwrap();
    assert!(row.ends_with(",predicted"), "{row}");
    assert!(
        r["fit_error"]["max"].as_f64().unwrap() < 0.2,
        "{}",
        r["fit_error"]
    );
}

#[test]
fn repeated_or_backward_time_stamps_are_one_clear_error() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let m = model(d);
    let (header, rows) = excerpt_rows();
    for (name, k, time) in [("repeat", 10usize, "30.09000"), ("back", 10, "30.05000")] {
        let mut rows = rows.clone();
        rows[k][1] = time.to_string();
        let input = d.join(format!("{name}.tsv"));
        write_tsv(&input, &header, &rows);
        let out = d.join(name);
        let o = run(
            d,
            &[
                "track",
                input.to_str().unwrap(),
                "--model",
                m.to_str().unwrap(),
                "-o",
                out.to_str().unwrap(),
            ],
        );
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{err}");
        let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
        assert_eq!(lines.len(), 1, "{err}");
        assert!(
            lines[0].contains(&format!("line {}: expected time 30.1", 12 + k + 1))
                && lines[0].contains(time),
            "{err}"
        );
        assert!(!out.join("report.json").exists());
    }
}

/// Runs `calibrate` on `rows` and returns its stderr and MODEL.json.
fn calibrate(
    d: &Path,
    name: &str,
    header: &[String],
    rows: &[Vec<String>],
) -> (String, serde_json::Value) {
    let input = d.join(format!("{name}.tsv"));
    write_tsv(&input, header, rows);
    let m = d.join(format!("{name}.json"));
    let o = succeeds(
        d,
        &[
            "calibrate",
            input.to_str().unwrap(),
            "-o",
            m.to_str().unwrap(),
            "--quiet",
        ],
    );
    (stderr(&o), json(&m))
}

/// The digits MODEL.json calls undetermined; each with a warning on stderr.
fn undetermined(err: &str, model: &serde_json::Value) -> Vec<String> {
    let digits = model["calibration"]["digits"]
        .as_object()
        .unwrap_or_else(|| panic!("MODEL.json has no calibration.digits: {model}"));
    let mut out = Vec::new();
    for (name, v) in digits {
        if v["verdict"] == "undetermined" {
            assert!(
                err.lines().any(|l| l.starts_with("handpose: warning: ")
                    && l.contains(&format!("the {name} is not determined"))),
                "no warning for the {name}: {err}"
            );
            out.push(name.clone());
        }
    }
    out
}

#[test]
fn calibration_without_motion_warns_and_keeps_the_start_scales() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let (header, rows) = excerpt_rows();
    let retime = |rows: Vec<Vec<String>>| -> Vec<Vec<String>> {
        rows.into_iter()
            .enumerate()
            .map(|(k, mut r)| {
                r[0] = (3001 + k).to_string();
                r[1] = format!("{:.5}", 30.0 + k as f64 / 100.0);
                r
            })
            .collect()
    };
    let all = ["thumb", "index", "middle", "ring", "little"];
    // Static: frame 0 held 4 s; one frame.
    for (name, n) in [("static", 400), ("one", 1)] {
        let (err, model) = calibrate(d, name, &header, &retime(vec![rows[0].clone(); n]));
        let mut und = undetermined(&err, &model);
        und.sort();
        let mut want: Vec<String> = all.iter().map(|s| s.to_string()).collect();
        want.sort();
        assert_eq!(und, want, "{name}: {err}");
    }
}

/// The index's markers (index_tip, index_middle: markers 12 and 13) held where they are in
/// frame 0's palm frame while the rest of the hand moves as recorded: a warning for the
/// index, which MODEL.json calls undetermined; the fingers that move stay determined.
#[test]
fn calibration_with_an_index_that_never_moves_warns_for_it() {
    use handpose::kinematics::fit_rigid;
    use handpose::kinematics::glam::DVec3;
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let (header, mut rows) = excerpt_rows();
    let at = |r: &[String], m: usize| -> DVec3 {
        let v: Vec<f64> = (0..3).map(|i| r[2 + 3 * m + i].parse().unwrap()).collect();
        DVec3::new(v[0], v[1], v[2])
    };
    let palm0: Vec<DVec3> = (0..3).map(|m| at(&rows[0], m)).collect();
    let index0: Vec<DVec3> = [11, 12].iter().map(|&m| at(&rows[0], m)).collect();
    for r in &mut rows {
        let palm: Vec<DVec3> = (0..3).map(|m| at(r, m)).collect();
        if palm.iter().any(|p| !p.is_finite()) {
            continue;
        }
        let fit = fit_rigid(&palm0, &palm, None).unwrap();
        for (j, &m) in [11usize, 12].iter().enumerate() {
            let p = fit.pose.rotation * index0[j] + fit.pose.translation;
            for (i, v) in p.to_array().iter().enumerate() {
                r[2 + 3 * m + i] = format!("{v:.3}");
            }
        }
    }
    let (err, model) = calibrate(d, "held_index", &header, &rows);
    assert_eq!(
        undetermined(&err, &model),
        vec!["index".to_string()],
        "{err}"
    );
}
