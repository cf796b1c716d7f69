//! Identification accuracy, gap prediction and joint-angle errors on seeded synthetic
//! sequences with ground truth, printed as markdown tables.
//!
//! `cargo run --release -p handpose-tracking --example identification [seconds]`

#[path = "../tests/common/mod.rs"]
mod common;

use handpose_synth::Motion;
use handpose_tracking::{Assignment, TrackerParams, track_labeled};

fn main() {
    let seconds: f64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(20.0);
    // 10 Hz runs are three times as long (about as many frames per point as 100 Hz gives).
    let secs = |rate: f64| if rate > 50.0 { seconds } else { 3.0 * seconds };
    let seeds = [1u64, 2, 3];

    println!("## Identification (unlabeled input, ~5 % occluded, ≤ 3 ghosts per frame)\n");
    println!(
        "Motion::Mixed, {seconds} s per seed at 100 Hz and {} s at 10 Hz, seeds {seeds:?}, 0.5 mm noise; correct = the tracker's marker for a point equals the truth (ghost → none), over points of frames after the first.\n",
        secs(10.0)
    );
    println!("| set | rate | occluded | greedy | optimal | points |");
    println!("| --- | ---: | ---: | ---: | ---: | ---: |");
    for set in ["glove13", "lien7"] {
        for rate in [100.0, 10.0] {
            let mut tot = [(0usize, 0usize); 2];
            let mut occ = 0.0;
            for &seed in &seeds {
                let syn = common::soma(set, rate, secs(rate), seed, Motion::Mixed);
                occ += common::occluded_fraction(&syn) / seeds.len() as f64;
                for (k, a) in [Assignment::Greedy, Assignment::Optimal].iter().enumerate() {
                    let config = TrackerParams {
                        assignment: *a,
                        seed,
                        ..TrackerParams::default()
                    };
                    let est = common::run_unlabeled(&syn, rate, &config);
                    let (c, t) = common::identification(&syn, &est);
                    tot[k].0 += c;
                    tot[k].1 += t;
                }
            }
            let pct = |(c, t): (usize, usize)| 100.0 * c as f64 / t.max(1) as f64;
            println!(
                "| {set} | {rate} Hz | {:.1} % | {:.3} % | {:.3} % | {} |",
                100.0 * occ,
                pct(tot[0]),
                pct(tot[1]),
                tot[1].1
            );
        }
    }

    println!("\n## Prediction during gaps (labeled glove13, tips hidden)\n");
    println!("| rate | gap | predicted (mm) | hand-frame hold (mm) | samples |");
    println!("| ---: | ---: | ---: | ---: | ---: |");
    for rate in [100.0f64, 10.0] {
        for gap_s in [0.1f64, 0.3] {
            let gap = (gap_s * rate).round() as usize;
            let (mut p, mut h, mut n) = (0.0, 0.0, 0usize);
            for &seed in &seeds {
                let syn = common::clean_sequence("glove13", rate, secs(rate), seed, Motion::Mixed);
                let (samples, hidden) = common::with_tip_gaps(&syn, gap, (rate as usize).max(6));
                let est =
                    common::run_labeled_samples(&syn, &samples, rate, &TrackerParams::default());
                let (ep, eh, c) = common::gap_errors(&syn, &hidden, &samples, &est);
                p += ep * c as f64;
                h += eh * c as f64;
                n += c;
            }
            println!(
                "| {rate} Hz | {} ms | {:.2} | {:.2} | {n} |",
                (gap_s * 1000.0) as u32,
                p / n as f64,
                h / n as f64
            );
        }
    }

    println!("\n## Joint angles vs truth (labeled, 0.5 mm noise, ~5 % occluded)\n");
    println!("| set | rate | motion | digit DOF (°) | wrist rotation (°) |");
    println!("| --- | ---: | --- | ---: | ---: |");
    for set in ["glove13", "lien7"] {
        for rate in [100.0, 10.0] {
            for motion in [Motion::Grasp, Motion::Mixed] {
                let (mut a, mut w) = (0.0, 0.0);
                for &seed in &seeds {
                    let syn = common::soma(set, rate, secs(rate), seed, motion);
                    let config = TrackerParams {
                        seed,
                        ..TrackerParams::default()
                    };
                    let est = track_labeled(&syn.model, &syn.markerset, &syn.labeled, &config)
                        .expect("track");
                    let (ea, ew) = common::angle_errors(&syn, &est);
                    a += ea / seeds.len() as f64;
                    w += ew / seeds.len() as f64;
                }
                println!("| {set} | {rate} Hz | {motion:?} | {a:.2} | {w:.2} |");
            }
        }
    }
}
