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
        "3",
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
        1,
        "min-len",
    );
    exits(
        d,
        &["evaluate", x, "--model", "m.json", "--decimate", "0"],
        1,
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
