//! Shared helpers of the calibration tests: one synthetic recording per call.
#![allow(dead_code)]

use handpose_calibration::{Calibration, CalibrationParams, calibrate, segment_length_error};
use handpose_kinematics::{Digit, HandModel, MarkerSet};
use handpose_markers::MarkerSequence;
use handpose_synth::{
    DEFAULT_SCALE_RANGE, SynthParams, Synthetic, generate, random_scales, subject,
};

/// A synthetic subject (seeded scales) wearing `set`, recorded with `params` (seed as given).
pub fn recording(set: &str, seed: u64, params: SynthParams) -> Synthetic {
    let truth = subject(
        &HandModel::average_right(),
        &random_scales(seed, DEFAULT_SCALE_RANGE),
    )
    .unwrap();
    let set = MarkerSet::builtin(set).unwrap();
    generate(&truth, &set, &SynthParams { seed, ..params }).unwrap()
}

/// The real glove recording's vendored 800-frame excerpt (`fixtures/hand_embodiment`).
pub fn real_excerpt() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/hand_embodiment/recording_excerpt.tsv")
}

/// The full real recording (`../shared/data/hand_embodiment/recording.tsv`), `None` (said on
/// stderr) when it is not present.
pub fn full_recording() -> Option<std::path::PathBuf> {
    let path = std::path::PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/data/hand_embodiment/recording.tsv"
    ));
    if !path.exists() {
        eprintln!("skipping: {} not present", path.display());
        return None;
    }
    Some(path)
}

/// Calibrates a real glove13 recording (the real glove's marker set) from the average right
/// hand with the default parameters, as `handpose calibrate` does.
pub fn calibrate_glove13(seq: &MarkerSequence) -> Calibration {
    calibrate(
        seq,
        &HandModel::average_right(),
        &MarkerSet::builtin("glove13").unwrap(),
        &CalibrationParams::default().validate().unwrap(),
    )
    .unwrap()
}

/// Calibrates a recording from the average hand.
pub fn run(rec: &Synthetic, params: &CalibrationParams) -> Calibration {
    calibrate(
        &rec.labeled,
        &HandModel::average_right(),
        &rec.markerset,
        &params.validate().unwrap(),
    )
    .unwrap()
}

/// `E(i)` of the scales found for digit `d` (whatever the verdict).
pub fn digit_error(cal: &Calibration, truth: &HandModel, d: Digit) -> f64 {
    let mut m = HandModel::average_right();
    let (s1, s2) = cal.digits.get(d).scales.pair();
    m.set_scale(d, s1, s2).unwrap();
    segment_length_error(&m, truth, d)
}

/// Experiment 5a for one marker set: per digit, mean and max `E(i)` over `runs` subjects.
pub fn experiment(set: &str, runs: u64, params: &CalibrationParams) -> [(f64, f64); 5] {
    let mut out = [(0.0f64, 0.0f64); 5];
    for seed in 0..runs {
        let rec = recording(set, seed, SynthParams::default());
        let cal = run(&rec, params);
        for d in Digit::ALL {
            let e = digit_error(&cal, &rec.model, d);
            let o = &mut out[d.index()];
            o.0 += e / runs as f64;
            o.1 = o.1.max(e);
        }
    }
    out
}

/// As [`digit_error`] for a start model of the given side.
pub fn digit_error_side(
    cal: &Calibration,
    truth: &HandModel,
    d: Digit,
    side: handpose_kinematics::Side,
) -> f64 {
    let mut m = HandModel::average(side);
    let (s1, s2) = cal.digits.get(d).scales.pair();
    m.set_scale(d, s1, s2).unwrap();
    segment_length_error(&m, truth, d)
}
