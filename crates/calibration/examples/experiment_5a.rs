//! The paper's experiment 5a (accuracy and time of the scale calibration), reproduced on
//! synthetic subjects.
//!
//! From the average hand, each digit is calibrated 10 times on synthetic subjects
//! (`random_scales` with seeds 0..10; a 10 Hz grasp of 100 frames with 0.5 mm noise) and
//! the paper's `E(i) = ½ Σ_j |l'_ij − l_ij| / l_ij` is reported per digit (mean and max over
//! the runs) with the time per digit, for the paper's marker set `lien7`, for
//! `dorsum3-tips`, and for `glove13` both with the beyond-paper palm placement and with the
//! set's own placement (the one the synthetic markers were made with).
//!
//! ```text
//! cargo run --release -p handpose-calibration --example experiment_5a [runs.csv]
//! ```
//!
//! The time of a digit is the single-threaded time of the whole calibration shared out in
//! proportion to the digit's objective evaluations.

use std::fmt::Write as _;
use std::time::Instant;

use handpose_calibration::{CalibrationParams, calibrate, segment_length_error};
use handpose_kinematics::{Digit, HandModel, MarkerSet};
use handpose_synth::{DEFAULT_SCALE_RANGE, SynthParams, generate, random_scales, subject};

const RUNS: u64 = 10;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let csv_path = std::env::args().nth(1);
    let base = HandModel::average_right();
    let configs = [
        ("lien7", "lien7", true),
        ("dorsum3-tips", "dorsum3-tips", true),
        ("glove13 (palm placed)", "glove13", true),
        ("glove13 (set placement)", "glove13", false),
    ];
    let mut csv = String::from(
        "config,seed,digit,true_s1,true_s2,s1,s2,e,time_ms,frames,evaluations,verdict\n",
    );
    let mut report = String::new();
    for (label, set_name, place_palm) in configs {
        let set = MarkerSet::builtin(set_name)?;
        let params = CalibrationParams {
            parallel: false,
            place_palm,
            ..CalibrationParams::default()
        }
        .validate()?;
        let mut e = [[0.0; RUNS as usize]; 5];
        let mut time_ms = [0.0; 5];
        for seed in 0..RUNS {
            let truth = subject(&base, &random_scales(seed, DEFAULT_SCALE_RANGE))?;
            let rec = generate(
                &truth,
                &set,
                &SynthParams {
                    seed,
                    ..SynthParams::default()
                },
            )?;
            let t0 = Instant::now();
            let cal = calibrate(&rec.labeled, &base, &set, &params)?;
            let total_ms = t0.elapsed().as_secs_f64() * 1e3;
            let evals: usize = Digit::ALL
                .iter()
                .map(|&d| cal.digits.get(d).evaluations)
                .sum();
            for d in Digit::ALL {
                let c = cal.digits.get(d);
                // E(i) of the scales found (also for a digit judged undetermined).
                let mut m = base.clone();
                m.set_scale(d, c.scales.s1, c.scales.s2)?;
                let err = segment_length_error(&m, &truth, d);
                // (Functionally fit digits run no search: the time is shared out equally.)
                let ms = if evals == 0 {
                    total_ms / 5.0
                } else {
                    total_ms * c.evaluations as f64 / evals as f64
                };
                e[d.index()][seed as usize] = err;
                time_ms[d.index()] += ms / RUNS as f64;
                let (t1, t2) = truth.scale(d);
                writeln!(
                    csv,
                    "{label},{seed},{},{t1:.6},{t2:.6},{:.6},{:.6},{err:.6},{ms:.3},{},{},{}",
                    d.name(),
                    c.scales.s1,
                    c.scales.s2,
                    c.frames_used,
                    c.evaluations,
                    if c.verdict.is_determined() {
                        "determined"
                    } else {
                        "undetermined"
                    }
                )?;
            }
        }
        writeln!(report, "\n### {label}\n")?;
        writeln!(report, "| digit | mean E | max E | mean time (ms) |")?;
        writeln!(report, "|---|---|---|---|")?;
        for d in Digit::ALL {
            let v = &e[d.index()];
            let mean = v.iter().sum::<f64>() / v.len() as f64;
            let max = v.iter().copied().fold(0.0, f64::max);
            writeln!(
                report,
                "| {} | {mean:.4} | {max:.4} | {:.2} |",
                d.name(),
                time_ms[d.index()]
            )?;
        }
    }
    println!(
        "# Experiment 5a: E(i) over {RUNS} synthetic subjects per digit (10 Hz grasp, 100 frames, 0.5 mm noise)"
    );
    print!("{report}");
    if let Some(path) = csv_path {
        std::fs::write(&path, csv)?;
        println!("\nwrote every run to {path}");
    }
    Ok(())
}
