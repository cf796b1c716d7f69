//! Issue #10, item 3, on subjects drawn like real people (`handpose_synth::realistic_scales`)
//! grasping at 100 Hz for 10 s with 0.3 mm noise. Seeds 0–9 were used while tuning; this
//! test uses seeds 100–109. glove13 (palm and geometry placed by calibration): segment 2
//! (the phalanges) within 1 % for every digit of every subject (measured: at most 0.4 %).
//! The other targets (lien7 and dorsum3-tips E(i) ≤ 0.02, angles within 0.3° of the
//! true model's) are measured by `examples/synthetic_subjects.rs` and not met (see
//! docs/results.md).

use handpose_calibration::{CalibrationParams, calibrate};
use handpose_kinematics::{Digit, HandModel, MarkerSet};
use handpose_synth::{Motion, SynthParams, generate, realistic_scales, subject};

#[test]
fn glove13_phalanges_are_within_one_percent() {
    let average = HandModel::average_right();
    let set = MarkerSet::builtin("glove13").unwrap();
    for seed in 100..110 {
        let truth = subject(&average, &realistic_scales(seed)).unwrap();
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
        )
        .unwrap();
        let cal = calibrate(
            &rec.labeled,
            &average,
            &set,
            &CalibrationParams::default().validate().unwrap(),
        )
        .unwrap();
        for d in Digit::ALL {
            let (a, b) = (
                cal.model.segment_lengths_mm(d).1,
                truth.segment_lengths_mm(d).1,
            );
            let e = (a - b).abs() / b;
            eprintln!(
                "seed {seed} {d:?}: segment 2 {a:.2} vs {b:.2} mm ({:.2} %)",
                100.0 * e
            );
            assert!(e <= 0.01, "seed {seed} {d:?}: {e}");
            assert!(
                cal.digits.get(d).segments[1].determined,
                "seed {seed} {d:?}"
            );
        }
    }
}
