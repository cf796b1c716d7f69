//! `handpose evaluate` on the real recording, 10 seeds × {100 Hz, 10 Hz} × {labeled,
//! unlabeled with distractors}, aggregated into the markdown tables of docs/results.md
//! ("Occlusion on real data").
//!
//! ```text
//! handpose calibrate ../shared/data/hand_embodiment/recording.tsv -o /tmp/real.json
//! cargo run --release -p handpose-evaluate --example occlusion_real -- \
//!     ../shared/data/hand_embodiment/recording.tsv /tmp/real.json [FIRST_SEED]
//! ```
//!
//! Without MODEL.json the model is calibrated here exactly as `handpose calibrate` does
//! (the average right hand, default parameters, seed 0). Every run uses `track`'s default
//! options with the run's seed, as `handpose evaluate --seed N` does.

use std::path::{Path, PathBuf};

use handpose_calibration::{CalibrationParams, calibrate};
use handpose_evaluate::{
    EvalOptions, Evaluation, FILL_NAME, GapErrors, OfflineEvaluation, evaluate, evaluate_offline,
};
use handpose_kinematics::{HandModel, MarkerSet};
use handpose_tracking::TrackerParams;

/// The first of the 10 seeds when none is given (the third argument): the docs' table
/// uses 100..110, seeds no one tuned on.
const FIRST_SEED: u64 = 100;

fn range(values: &[f64]) -> String {
    let mean = values.iter().sum::<f64>() / values.len() as f64;
    let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    format!("{mean:.2} ({lo:.2}–{hi:.2})")
}

/// The tracker's errors (`None`) or causal baseline `b`'s.
fn errors_of(e: &Evaluation, which: Option<usize>) -> &GapErrors {
    match which {
        None => &e.tracker,
        Some(b) => &e.baselines[b].error_mm,
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let input = args.first().map_or_else(
        || {
            PathBuf::from(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../../../shared/data/hand_embodiment/recording.tsv"
            ))
        },
        PathBuf::from,
    );
    let seq = handpose_io::read_markers(&input)?;
    let (model, set): (HandModel, MarkerSet) = match args.get(1) {
        Some(m) => {
            let f = handpose_io::model_json::read_model(Path::new(m))?;
            let set = match f.markerset {
                Some(s) => s,
                None => MarkerSet::builtin("glove13")?,
            };
            (f.model, set)
        }
        None => {
            let cal = calibrate(
                &seq,
                &HandModel::average_right(),
                &MarkerSet::builtin("glove13")?,
                &CalibrationParams::default().validate()?,
            )?;
            (cal.model, cal.markerset)
        }
    };
    let first: u64 = match args.get(2) {
        Some(s) => s.parse()?,
        None => FIRST_SEED,
    };
    let seeds = first..first + 10;
    let conditions = [
        ("100 Hz labeled", 1, false),
        ("100 Hz unlabeled + distractors", 1, true),
        ("10 Hz labeled", 10, false),
        ("10 Hz unlabeled + distractors", 10, true),
    ];
    let t = std::time::Instant::now();
    let mut all: Vec<Vec<Evaluation>> = Vec::new();
    for &(_, decimate, unlabeled) in &conditions {
        let mut runs = Vec::new();
        for seed in seeds.clone() {
            let opts = EvalOptions {
                seed,
                decimate,
                unlabeled,
                distractors: unlabeled,
                offline_baselines: true,
                tracker: TrackerParams {
                    seed,
                    ..TrackerParams::default()
                },
                ..EvalOptions::default()
            };
            runs.push(evaluate(&seq, &model, &set, &opts)?);
        }
        all.push(runs);
    }
    eprintln!(
        "{} evaluations in {:.2} s",
        conditions.len() as u64 * (seeds.end - seeds.start),
        t.elapsed().as_secs_f64()
    );
    println!(
        "Seeds {}..{} (gaps, shuffle and tracker seed); every cell: mean over the seeds (min–max).\n",
        seeds.start,
        seeds.end - 1
    );
    print!("| |");
    for (name, ..) in &conditions {
        print!(" {name} |");
    }
    println!();
    println!("|---|{}", "---|".repeat(conditions.len()));
    let line = |label: &str, f: &dyn Fn(&Evaluation) -> f64, fmt: &dyn Fn(&[f64]) -> String| {
        print!("| {label} |");
        for runs in &all {
            let v: Vec<f64> = runs.iter().map(f).collect();
            print!(" {} |", fmt(&v));
        }
        println!();
    };
    let pct = |v: &[f64]| {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        format!("{:.3}–{:.3} %", 100.0 * lo, 100.0 * hi)
    };
    let max_int = |v: &[f64]| format!("{}", v.iter().copied().fold(0.0, f64::max));
    let sum_int = |v: &[f64]| format!("{}", v.iter().sum::<f64>());
    line(
        "identification (correct / points)",
        &|e| e.identification.accuracy,
        &pct,
    );
    line(
        "wrong labels (sum over seeds)",
        &|e| e.identification.wrong as f64,
        &sum_int,
    );
    line(
        "longest wrong run, frames (max)",
        &|e| e.identification.longest_wrong_run as f64,
        &max_int,
    );
    line(
        "reappearances not identified in their first frame (sum)",
        &|e| (e.identification.reappearances - e.identification.reappearances_identified) as f64,
        &sum_int,
    );
    line(
        "doubtful recorded labels, not scored (sum)",
        &|e| e.identification.doubtful as f64,
        &sum_int,
    );
    line(
        "hidden frames without a prediction (sum)",
        &|e| e.tracker.unpredicted as f64,
        &sum_int,
    );
    let errors = |label: &str, get: &dyn Fn(&Evaluation) -> &GapErrors| {
        line(&format!("{label}: mean"), &|e| get(e).all.mean, &range);
        line(
            &format!("{label}: median / p95"),
            &|e| get(e).all.median,
            &|v: &[f64]| format!("{:.2}", v.iter().sum::<f64>() / v.len() as f64),
        );
    };
    errors("**tracker**, mm", &|e| &e.tracker);
    line("tracker p95, mm", &|e| e.tracker.all.p95, &range);
    for b in 0..all[0][0].baselines.len() {
        let name = all[0][0].baselines[b].name.clone();
        line(
            &format!("{name}, mean mm"),
            &|e| e.baselines[b].error_mm.all.mean,
            &range,
        );
        line(
            &format!("{name}, on the frames the tracker predicted"),
            &|e| e.baselines[b].on_tracker_frames_mm.mean,
            &range,
        );
    }
    for b in 0..all[0][0].offline_baselines.len() {
        let name = all[0][0].offline_baselines[b].name.clone();
        line(
            &format!("two-sided: {name}, mean mm"),
            &|e| e.offline_baselines[b].error_mm.all.mean,
            &range,
        );
    }
    // handpose's two-sided fill on the same gaps (the labels are the file's: the labeled and
    // unlabeled columns of a rate share it).
    let offline: Vec<Vec<OfflineEvaluation>> = conditions
        .iter()
        .map(|&(_, decimate, _)| {
            seeds
                .clone()
                .map(|seed| {
                    let opts = EvalOptions {
                        seed,
                        decimate,
                        ..EvalOptions::default()
                    };
                    evaluate_offline(&seq, &set, &opts)
                })
                .collect::<Result<Vec<_>, _>>()
        })
        .collect::<Result<_, _>>()?;
    print!("| two-sided: **{FILL_NAME}** (offline), mean mm |");
    for runs in &offline {
        let v: Vec<f64> = runs.iter().map(|e| e.fill.error_mm.all.mean).collect();
        print!(" {} |", range(&v));
    }
    println!();
    line(
        "joint deviation in the gaps, deg (mean)",
        &|e| e.joint_deviation_deg.mean,
        &range,
    );
    println!(
        "\nPer gap-length bucket, mean error over the 10 seeds' hidden frames of that bucket (mm):\n"
    );
    let labels = ["3–10", "11–20", "21–30"];
    println!("| | predictor | {} |", labels.join(" | "));
    println!("|---|---|---|---|---|");
    for ((name, ..), runs) in conditions.iter().zip(&all) {
        let bucket = |which: Option<usize>, lo: usize| -> f64 {
            let (mut sum, mut n) = (0.0, 0usize);
            for e in runs {
                if let Some(b) = errors_of(e, which).buckets.iter().find(|b| b.min_len == lo) {
                    sum += b.error_mm.mean * b.error_mm.count as f64;
                    n += b.error_mm.count;
                }
            }
            sum / n as f64
        };
        // `None`: the tracker; `Some(b)`: causal baseline `b`.
        let mut rows: Vec<(String, Option<usize>)> = vec![("tracker".into(), None)];
        // The baselines read the labels: the unlabeled rows would repeat the labeled ones.
        if !name.contains("unlabeled") {
            for b in 0..runs[0].baselines.len() {
                rows.push((runs[0].baselines[b].name.clone(), Some(b)));
            }
        }
        for (label, which) in &rows {
            let cells: Vec<String> = [3, 11, 21]
                .iter()
                .map(|&lo| format!("{:.2}", bucket(*which, lo)))
                .collect();
            println!("| {name} | {label} | {} |", cells.join(" | "));
        }
    }
    Ok(())
}
