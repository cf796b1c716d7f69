//! `handpose evaluate` on the vendored real excerpt: the table, the JSON, determinism and
//! one-line errors (the measurement itself is tested in crates/evaluate).

mod common;
use common::{excerpt, exits, ok};

#[test]
fn evaluates_the_real_excerpt() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let x = excerpt();
    let x = x.to_str().unwrap();
    ok(d, &["calibrate", x, "-o", "real.json", "--quiet"]);
    let args = [
        "evaluate",
        x,
        "--model",
        "real.json",
        "--gaps",
        "20",
        "--seed",
        "1",
        "--unlabeled",
        "--distractors",
        "--baselines-offline",
    ];
    let table = ok(d, &args);
    for line in [
        "800 frames at 100 Hz",
        "unlabeled + 8 distractor markers",
        "20 gaps injected",
        "identification:",
        "  tracker ",
        "  hold (hand frame) ",
        "  ridge + last-sighting offset ",
        "  ridge, whole file + PCHIP ",
        "joint deviation",
    ] {
        assert!(table.contains(line), "{line:?} missing from\n{table}");
    }
    // Deterministic per seed: the same table again.
    assert_eq!(ok(d, &args), table);

    let mut json_args = args.to_vec();
    json_args.push("--json");
    let e: serde_json::Value = serde_json::from_str(&ok(d, &json_args)).unwrap();
    assert_eq!(e["frames"], 800);
    assert_eq!(e["gaps"].as_array().unwrap().len(), 20);
    let hidden: u64 = e["gaps"]
        .as_array()
        .unwrap()
        .iter()
        .map(|g| g["len"].as_u64().unwrap())
        .sum();
    assert_eq!(
        e["tracker"]["all"]["count"].as_u64().unwrap()
            + e["tracker"]["unpredicted"].as_u64().unwrap(),
        hidden
    );
    assert_eq!(e["baselines"].as_array().unwrap().len(), 5);
    assert_eq!(e["offline_baselines"].as_array().unwrap().len(), 4);
    assert!(e["identification"]["accuracy"].as_f64().unwrap() > 0.99);

    // Tips only, decimated: every gap on a tip, lengths within the asked range.
    let e: serde_json::Value = serde_json::from_str(&ok(
        d,
        &[
            "evaluate",
            x,
            "--model",
            "real.json",
            "--decimate",
            "10",
            "--gaps",
            "5",
            "--min-len",
            "2",
            "--max-len",
            "6",
            "--markers",
            "tips",
            "--json",
        ],
    ))
    .unwrap();
    assert_eq!(e["frames"], 80);
    for g in e["gaps"].as_array().unwrap() {
        assert_eq!(g["kind"], "tip");
        assert!((2..=6).contains(&g["len"].as_u64().unwrap()));
    }
}

#[test]
fn bad_evaluate_input_is_one_line() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let x = excerpt();
    let x = x.to_str().unwrap();
    exits(d, &["evaluate", x, "--model", "nope.json"], 1, "nope.json");
    std::fs::write(d.join("m.json"), ok(d, &["model", "--json"])).unwrap();
    exits(
        d,
        &[
            "evaluate",
            x,
            "--model",
            "m.json",
            "--min-len",
            "5",
            "--max-len",
            "3",
        ],
        2,
        "min-len",
    );
    exits(
        d,
        &["evaluate", x, "--model", "m.json", "--decimate", "0"],
        2,
        "decimate",
    );
    exits(
        d,
        &[
            "evaluate",
            x,
            "--model",
            "m.json",
            "--min-len",
            "900",
            "--max-len",
            "900",
        ],
        1,
        "no gap of 900-900 frames",
    );
    exits(
        d,
        &["evaluate", x, "--model", "m.json", "--distractors"],
        2,
        "--unlabeled",
    );
    exits(
        d,
        &["evaluate", x, "--model", "m.json", "--markers", "toes"],
        2,
        "toes",
    );
}

/// `--gaps N` far beyond what fits ran in time linear in N (21.6 s for 100 000 on a
/// 1000-frame file, 10^6 did not finish in a minute): placing stops once it fails
/// repeatedly, and the table says how many fit.
#[test]
fn more_gaps_than_fit_stop_placing() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::write(d.join("m.json"), ok(d, &["model", "--json"])).unwrap();
    let x = excerpt();
    let asked = "100000000";
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_handpose"))
        .args(["-q", "evaluate", x.to_str().unwrap(), "--model", "m.json"])
        .args(["--gaps", asked, "--max-len", "10", "--json"])
        .current_dir(d)
        .stdout(std::fs::File::create(d.join("e.json")).unwrap())
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed().as_secs() > 60 {
            child.kill().unwrap();
            panic!("evaluate --gaps {asked} still placing gaps after 60 s");
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    assert!(child.wait().unwrap().success());
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.join("e.json")).unwrap()).unwrap();
    assert_eq!(report["gaps_requested"], 100_000_000);
    let placed = report["gaps"].as_array().unwrap().len();
    assert!((100..100_000).contains(&placed), "{placed} gaps placed");
}

/// The rows of a CSV with a header, by column name.
fn csv_columns(text: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| {
            l.split(',')
                .map(|v| v.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    (header, rows)
}

/// `evaluate --offline`'s figures are what a user measures with the other commands: each
/// injected gap's `fill_mm` is the error of the sample `handpose fill` writes in the file
/// with those gaps removed, and the joint deviation is the difference of `track --offline`'s
/// joints.csv between that file and the excerpt (per hidden frame, the mean over the
/// gapped digit's angles).
#[test]
fn offline_figures_are_what_fill_and_track_offline_write() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let x = excerpt();
    let x = x.to_str().unwrap();
    ok(d, &["calibrate", x, "-o", "real.json", "--quiet"]);
    let json = ok(
        d,
        &[
            "evaluate",
            x,
            "--model",
            "real.json",
            "--offline",
            "--gaps",
            "30",
            "--seed",
            "1",
            "--json",
        ],
    );
    let e: serde_json::Value = serde_json::from_str(&json).unwrap();
    let gaps: Vec<(String, usize, usize, f64)> = e["gaps"]
        .as_array()
        .unwrap()
        .iter()
        .map(|g| {
            (
                g["marker"].as_str().unwrap().to_string(),
                g["start"].as_u64().unwrap() as usize,
                g["len"].as_u64().unwrap() as usize,
                g["fill_mm"].as_f64().unwrap(),
            )
        })
        .collect();
    assert_eq!(gaps.len(), 30);
    // The excerpt with the injected gaps removed (QTM TSV: Frame, Time, then x y z per
    // marker of MARKER_NAMES).
    let text = std::fs::read_to_string(x).unwrap();
    let names: Vec<&str> = text
        .lines()
        .find_map(|l| l.strip_prefix("MARKER_NAMES\t"))
        .unwrap()
        .split('\t')
        .filter(|s| !s.is_empty())
        .collect();
    let header = text.lines().position(|l| l.starts_with("Frame\t")).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    for (marker, start, len, _) in &gaps {
        let m = names.iter().position(|n| n == marker).unwrap();
        for k in *start..start + len {
            let mut f: Vec<&str> = lines[header + 1 + k].split('\t').collect();
            f[2 + 3 * m..5 + 3 * m].fill("nan");
            lines[header + 1 + k] = f.join("\t");
        }
    }
    std::fs::write(d.join("hidden.tsv"), lines.join("\n") + "\n").unwrap();
    ok(
        d,
        &[
            "fill",
            "hidden.tsv",
            "--model",
            "real.json",
            "-o",
            "filled.tsv",
        ],
    );
    let read = |f: &str| handpose::io::read_markers(&d.join(f)).unwrap();
    let (filled, truth) = (read("filled.tsv"), read(x));
    for (marker, start, len, fill_mm) in &gaps {
        let m = truth.marker_index(marker).unwrap();
        let mean = (*start..start + len)
            .map(|k| {
                let (p, q) = (filled.sample(k, m).unwrap(), truth.sample(k, m).unwrap());
                (0..3).map(|c| (p[c] - q[c]).powi(2)).sum::<f64>().sqrt()
            })
            .sum::<f64>()
            / *len as f64;
        assert!(
            (mean - fill_mm).abs() < 1e-6,
            "{marker} at {start}: {mean} vs {fill_mm}"
        );
    }
    for (file, out) in [(x, "clean"), ("hidden.tsv", "gapped")] {
        ok(
            d,
            &[
                "track",
                file,
                "--model",
                "real.json",
                "-o",
                out,
                "--offline",
                "--quiet",
            ],
        );
    }
    let joints =
        |dir: &str| csv_columns(&std::fs::read_to_string(d.join(dir).join("joints.csv")).unwrap());
    let ((cols, clean), (_, gapped)) = (joints("clean"), joints("gapped"));
    let mut deviations = Vec::new();
    for (marker, start, len, _) in &gaps {
        let digit = marker.split('_').next().unwrap();
        let dofs: Vec<usize> = (0..cols.len())
            .filter(|&i| cols[i].starts_with(&format!("{digit}_")))
            .collect();
        for k in *start..start + len {
            let sum: f64 = dofs
                .iter()
                .map(|&i| (gapped[k][i] - clean[k][i]).abs())
                .sum();
            deviations.push(sum / dofs.len() as f64);
        }
    }
    let mean = deviations.iter().sum::<f64>() / deviations.len() as f64;
    let reported = e["joint_deviation_deg"]["mean"].as_f64().unwrap();
    assert!(
        (mean - reported).abs() < 1e-6,
        "track --offline's joints differ by {mean}° in the gaps, evaluate says {reported}°"
    );
}
