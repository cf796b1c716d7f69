//! Calibration accuracy on synthetic subjects drawn like real people
//! (`handpose_synth::realistic_scales`: hand size sd 8 %, each digit sd 3 % around it, its
//! `s1/s2` ratio sd 5 %), grasping at 100 Hz for 10 s with 0.3 mm noise, no occlusion (issue
//! #10, item 3). Prints per marker set and digit the mean and max over the subjects of the
//! paper's `E(i)` and of the relative error of segment 2 (the phalanges).
//!
//! ```text
//! cargo run --release -p handpose-calibration --example synthetic_subjects [-- FIRST_SEED COUNT]
//! ```
//!
//! Seeds 0..10 are the ones the defaults were tuned on; report on others (e.g. `-- 100 10`).

use handpose_calibration::{CalibrationParams, calibrate, calibration_error};
use handpose_kinematics::{Digit, HandModel, MarkerSet};
use handpose_synth::{Motion, SynthParams, generate, realistic_scales, subject};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let first: u64 = std::env::args().nth(1).map_or(Ok(0), |s| s.parse())?;
    let count: u64 = std::env::args().nth(2).map_or(Ok(10), |s| s.parse())?;
    let average = HandModel::average_right();
    println!(
        "Seeds {first}..{}; mean / max over the subjects.\n",
        first + count
    );
    println!(
        "| set | measure | thumb | index | middle | ring | little |\n|---|---|---|---|---|---|---|"
    );
    for set_name in ["glove13", "lien7", "dorsum3-tips"] {
        let set = MarkerSet::builtin(set_name)?;
        let mut e = [(0.0f64, 0.0f64); 5];
        let mut e2 = [(0.0f64, 0.0f64); 5];
        for seed in first..first + count {
            let truth = subject(&average, &realistic_scales(seed))?;
            let rec = generate(
                &truth,
                &set,
                &SynthParams {
                    seed,
                    frames: 1000,
                    rate_hz: 100.0,
                    motion: Motion::Grasp,
                    noise_mm: 0.3,
                    ..SynthParams::default()
                },
            )?;
            let cal = calibrate(&rec.labeled, &average, &set, &CalibrationParams::default())?;
            for d in Digit::ALL {
                let err = calibration_error(&cal.model, &truth, d);
                let (a, b) = (
                    cal.model.segment_lengths_mm(d).1,
                    truth.segment_lengths_mm(d).1,
                );
                let err2 = (a - b).abs() / b;
                let i = d.index();
                e[i] = (e[i].0 + err / count as f64, e[i].1.max(err));
                e2[i] = (e2[i].0 + err2 / count as f64, e2[i].1.max(err2));
            }
        }
        for (name, v) in [("E(i)", e), ("segment 2", e2)] {
            let cells: Vec<String> = v.iter().map(|(m, x)| format!("{m:.4} / {x:.4}")).collect();
            println!("| {set_name} | {name} | {} |", cells.join(" | "));
        }
    }
    Ok(())
}
