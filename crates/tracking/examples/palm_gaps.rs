//! Back-of-hand markers hidden in the real recording (`../shared/data/hand_embodiment/
//! recording.tsv`), tracked labeled: the finger joint angles and the wrist rotation in the
//! gaps against the track of the file without them. `handpose evaluate` never hides a palm
//! marker; with glove13's three, one hidden leaves the swing about the other two's line to
//! the fingers.
//!
//! `cargo run --release -p handpose-tracking --example palm_gaps [seeds] [DIR]` (seeds as
//! `4-9`; default `1-9`; with DIR, each seed's gapped file is written there as
//! `palm_gaps_SEED.csv`, e.g. to time `handpose track` on it).
//!
//! Protocol: the model calibrated on the full recording (default parameters, seed 0); per
//! seed (ChaCha8), 8 gaps, the i-th at a random start in frames `200 + 700 i ..+ 500`, of
//! 10–79 frames, on a random back-of-hand marker.

use std::path::Path;

use handpose_calibration::{CalibrationParams, calibrate};
use handpose_kinematics::{HandModel, MarkerSet, Side};
use handpose_tracking::{PoseEstimate, TrackerParams, track_labeled};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn main() {
    let out_dir = std::env::args().nth(2).map(std::path::PathBuf::from);
    let seeds: Vec<u64> = match std::env::args().nth(1) {
        Some(s) => {
            let (a, b) = s.split_once('-').unwrap_or((&s, &s));
            (a.parse().unwrap_or(1)..=b.parse().unwrap_or(9)).collect()
        }
        None => (1..=9).collect(),
    };
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/hand_embodiment/recording.tsv");
    let seq = match handpose_io::read_markers(&path) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("cannot read {}: {e}", path.display());
            std::process::exit(1);
        }
    };
    let cal = calibrate(
        &seq,
        &HandModel::average(Side::Right),
        &MarkerSet::builtin("glove13").expect("glove13"),
        &CalibrationParams::default().validate().unwrap(),
    )
    .expect("calibration of the recording");
    let (model, set) = (cal.model, cal.markerset);
    let config = TrackerParams::default();
    let full = track_labeled(&model, &set, &seq, &config).expect("track");
    let palm: Vec<usize> = set
        .palm_markers()
        .iter()
        .filter_map(|&i| seq.marker_index(&set.markers[i].name))
        .collect();
    println!("| seed | finger DOF, mean ° | max ° | wrist rotation, mean ° | max ° |");
    println!("|---|---|---|---|---|");
    let mut all = [0.0; 2];
    for &seed in &seeds {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut gapped = seq.clone();
        let mut frames = Vec::new();
        for i in 0..8 {
            let column = palm[rng.random_range(0..palm.len())];
            let start = (200 + 700 * i + rng.random_range(0..500)).min(seq.frame_count());
            let end = (start + rng.random_range(10..80)).min(seq.frame_count());
            for k in start..end {
                gapped.set_sample(k, column, None, false).unwrap();
            }
            frames.extend(start..end);
        }
        if let Some(dir) = &out_dir {
            let path = dir.join(format!("palm_gaps_{seed}.csv"));
            handpose_io::write_markers(&path, &gapped).expect("write the gapped file");
        }
        let est = track_labeled(&model, &set, &gapped, &config).expect("track");
        let (fingers, wrist) = deviations(&full, &est, &frames);
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
        let max = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
        println!(
            "| {seed} | {:.2} | {:.1} | {:.2} | {:.1} |",
            mean(&fingers),
            max(&fingers),
            mean(&wrist),
            max(&wrist)
        );
        all[0] += mean(&fingers) / seeds.len() as f64;
        all[1] += mean(&wrist) / seeds.len() as f64;
    }
    println!(
        "\nmean of the seeds: finger DOF {:.2}°, wrist rotation {:.2}°",
        all[0], all[1]
    );
}

/// In the frames `frames`, every finger DOF's |difference| (°) and the angle between the
/// two wrist rotations (°), `est` against `full`.
fn deviations(
    full: &[PoseEstimate],
    est: &[PoseEstimate],
    frames: &[usize],
) -> (Vec<f64>, Vec<f64>) {
    let mut fingers = Vec::new();
    let mut wrist = Vec::new();
    for &k in frames {
        let (a, b) = (&full[k].posture, &est[k].posture);
        let (da, db) = (a.to_dof_degrees(), b.to_dof_degrees());
        fingers.extend((6..27).map(|j| (da[j] - db[j]).abs()));
        let dot = a.wrist.rotation.dot(b.wrist.rotation).abs().min(1.0);
        wrist.push(2.0 * dot.acos().to_degrees());
    }
    (fingers, wrist)
}
