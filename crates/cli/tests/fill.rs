//! `handpose fill`, `track --offline` and `evaluate --offline` on the vendored real excerpt:
//! the outputs, the per-gap report, and the refusals (the filling itself is tested in
//! crates/fill and crates/evaluate).

mod common;
use common::{excerpt, exits, ok};

#[test]
fn fill_track_offline_and_evaluate_offline_on_the_real_excerpt() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let x = excerpt();
    let x = x.to_str().unwrap();
    ok(d, &["calibrate", x, "-o", "real.json", "--quiet"]);

    // Every format; the report is named from the output's stem.
    for out in ["filled.c3d", "filled.trc", "filled.tsv", "filled.csv"] {
        let said = ok(d, &["fill", x, "--model", "real.json", "-o", out]);
        assert!(said.contains("filled 5 gaps (145 samples)"), "{said}");
        assert!(said.contains("0 gaps left missing"), "{said}");
        assert!(d.join(out).is_file());
    }
    let csv = std::fs::read_to_string(d.join("filled.gaps.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some(
            "marker,first_frame,first_frame_in_file,time_s,length,method,estimated_error_mm,status"
        )
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 5);
    for r in &rows {
        assert_eq!(r.len(), 8, "{r:?}");
        assert_eq!(r[7], "filled");
        assert!(!r[5].is_empty());
        let e: f64 = r[6].parse().unwrap();
        assert!(e.is_finite() && e >= 0.0);
    }
    // The long CSV marks every filled sample `filled`, and only those.
    let long = std::fs::read_to_string(d.join("filled.csv")).unwrap();
    assert_eq!(
        long.matches(",filled").count(),
        145,
        "filled samples in the long CSV"
    );

    // A maximum shorter than every gap leaves them all, listed with the reason.
    let said = ok(
        d,
        &[
            "fill",
            x,
            "--model",
            "real.json",
            "-o",
            "none.trc",
            "--max-gap-s",
            "0.05",
        ],
    );
    assert!(said.contains("filled 0 gaps"), "{said}");
    let csv = std::fs::read_to_string(d.join("none.gaps.csv")).unwrap();
    assert_eq!(
        csv.matches("missing: longer than the maximum gap").count(),
        5
    );

    // Identified by the tracker first: the same gaps.
    let said = ok(
        d,
        &[
            "fill",
            x,
            "--model",
            "real.json",
            "-o",
            "u.c3d",
            "--unlabeled",
        ],
    );
    assert!(said.contains("filled 5 gaps (145 samples)"), "{said}");

    // The offline track says so in report.json, with the smoothing.
    ok(
        d,
        &[
            "track",
            x,
            "--model",
            "real.json",
            "-o",
            "off",
            "--offline",
            "--smooth-hz",
            "6",
            "-q",
        ],
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("off/report.json")).unwrap()).unwrap();
    assert_eq!(report["offline"]["estimate"], "offline");
    assert_eq!(report["offline"]["samples_filled"], 145);
    assert_eq!(report["offline"]["smooth_hz"], 6.0);
    assert_eq!(report["predicted"], 145);
    assert_eq!(report["offline"]["gaps_left"], 0);
    assert_eq!(report["offline"]["max_gap_s"], 1.0);
    // --max-gap-s as `handpose fill`'s: with 0 every gap is left to the tracker.
    ok(
        d,
        &[
            "track",
            x,
            "--model",
            "real.json",
            "-o",
            "short",
            "--offline",
            "--max-gap-s",
            "0",
            "-q",
        ],
    );
    let short: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("short/report.json")).unwrap())
            .unwrap();
    assert_eq!(short["offline"]["gaps_filled"], 0);
    assert_eq!(short["offline"]["gaps_left"], 5);
    assert_eq!(short["offline"]["samples_filled"], 0);
    assert_eq!(short["offline"]["max_gap_s"], 0.0);
    // The samples the offline reading moved are fitted where it moved them: observed in
    // markers.csv at their recorded position (its three statuses are the contract), each a
    // `corrected` event of report.json.
    let corrected = report["offline"]["samples_corrected"].as_u64().unwrap() as usize;
    assert!(corrected > 0);
    let events = report["events"].as_array().unwrap();
    let listed: Vec<_> = events.iter().filter(|e| e["kind"] == "corrected").collect();
    assert_eq!(listed.len(), corrected);
    let markers = std::fs::read_to_string(d.join("off/markers.csv")).unwrap();
    assert!(!markers.contains(",corrected"));
    let (f, m) = (
        listed[0]["frame"].as_u64().unwrap(),
        listed[0]["marker"].as_str().unwrap(),
    );
    let row = markers
        .lines()
        .find(|l| l.starts_with(&format!("{f},")) && l.contains(&format!(",{m},")))
        .unwrap();
    assert!(row.ends_with(",observed"), "{row}");
    ok(
        d,
        &["track", x, "--model", "real.json", "-o", "causal", "-q"],
    );
    let causal: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("causal/report.json")).unwrap())
            .unwrap();
    assert!(causal["offline"].is_null());
    // The corrected sample's row is the recorded sample, as the causal track writes it.
    let causal_markers = std::fs::read_to_string(d.join("causal/markers.csv")).unwrap();
    assert!(causal_markers.lines().any(|l| l == row), "{row}");

    // evaluate --offline: the table and the JSON.
    let table = ok(
        d,
        &[
            "evaluate",
            x,
            "--model",
            "real.json",
            "--offline",
            "--gaps",
            "10",
            "--seed",
            "2",
        ],
    );
    for line in [
        "offline (two-sided",
        "  handpose fill ",
        "  ridge, whole file + PCHIP ",
        "methods chosen:",
    ] {
        assert!(table.contains(line), "{line:?} missing from\n{table}");
    }
    let json: serde_json::Value = serde_json::from_str(&ok(
        d,
        &[
            "evaluate",
            x,
            "--model",
            "real.json",
            "--offline",
            "--gaps",
            "10",
            "--seed",
            "2",
            "--json",
        ],
    ))
    .unwrap();
    assert_eq!(json["fill"]["name"], "handpose fill");
    assert_eq!(json["baselines"].as_array().unwrap().len(), 4);
    assert_eq!(json["gaps"].as_array().unwrap().len(), 10);

    // Refusals: output = input, unknown extension, bad maximum, offline without labels,
    // smoothing without offline, a cut-off at or above Nyquist.
    exits(
        d,
        &["fill", x, "--model", "real.json", "-o", x],
        2,
        "the output is the input",
    );
    exits(
        d,
        &["fill", x, "--model", "real.json", "-o", "f.xyz"],
        2,
        "unknown marker file extension",
    );
    exits(
        d,
        &[
            "fill",
            x,
            "--model",
            "real.json",
            "-o",
            "f.trc",
            "--max-gap-s",
            "-1",
        ],
        2,
        "--max-gap-s",
    );
    exits(
        d,
        &[
            "track",
            x,
            "--model",
            "real.json",
            "-o",
            "o2",
            "--offline",
            "--unlabeled",
        ],
        2,
        "--offline reads the file's labels",
    );
    exits(
        d,
        &[
            "track",
            x,
            "--model",
            "real.json",
            "-o",
            "o3",
            "--smooth-hz",
            "5",
        ],
        2,
        "--offline",
    );
    exits(
        d,
        &[
            "track",
            x,
            "--model",
            "real.json",
            "-o",
            "o4",
            "--offline",
            "--smooth-hz",
            "60",
        ],
        1,
        "below half the frame rate",
    );
    exits(
        d,
        &[
            "track",
            x,
            "--model",
            "real.json",
            "-o",
            "o5",
            "--max-gap-s",
            "2",
        ],
        2,
        "--offline",
    );
    exits(
        d,
        &[
            "track",
            x,
            "--model",
            "real.json",
            "-o",
            "o6",
            "--offline",
            "--max-gap-s",
            "-1",
        ],
        2,
        "--max-gap-s must be >= 0, got -1",
    );
    exits(
        d,
        &["fill", "nope.trc", "--model", "real.json", "-o", "f.trc"],
        1,
        "nope.trc",
    );
}
