//! Issue #10, item 3, on subjects drawn like real people (`handpose_synth::realistic_scales`)
//! grasping at 100 Hz for 10 s with 0.3 mm noise. Seeds 0–9 were used while tuning; this
//! test uses seeds 100–109. glove13 (palm and geometry placed by calibration): segment 2
//! (the phalanges) within 1 % for every digit of every subject (measured: at most 0.4 %).
//! The fingers' anatomical abduction zero and the thumb's angles (≤ 1.5°) on seeds 100–104.
//! The other targets (lien7 and dorsum3-tips E(i) ≤ 0.02, angles within 0.3° of the
//! true model's) are measured by `examples/synthetic_subjects.rs` (see docs/results.md).

use handpose_calibration::{Calibration, CalibrationParams, calibrate};
use handpose_kinematics::{Digit, HandModel, MarkerSet};
use handpose_synth::{Motion, SynthParams, generate, realistic_scales, subject};

/// Subject `seed` (drawn like real people), its 10 s grasp at 100 Hz with 0.3 mm noise, and
/// the calibration of the average hand to it.
fn grasp_subject(
    average: &HandModel,
    set: &MarkerSet,
    seed: u64,
) -> (HandModel, handpose_synth::Synthetic, Calibration) {
    let truth = subject(average, &realistic_scales(seed)).unwrap();
    let rec = generate(
        &truth,
        set,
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
        average,
        set,
        &CalibrationParams::default().validate().unwrap(),
    )
    .unwrap();
    (truth, rec, cal)
}

#[test]
fn glove13_phalanges_are_within_one_percent() {
    let average = HandModel::average_right();
    let set = MarkerSet::builtin("glove13").unwrap();
    for seed in 100..110 {
        let (truth, _, cal) = grasp_subject(&average, &set, seed);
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

/// The abduction zero (docs/model.md, "Zero posture"): on these subjects (the average hand
/// scaled, whose MCP layout holds; each metacarpal its own length) every finger's zero is
/// the anatomical one, and its signed mean abduction error over the grasp is within 1°
/// of the truth's (the open hand's zero is off by the motion's open-hand abduction,
/// +8 / +2 / −5 / −10° index … little), its base flexion's within 1°. Measured, seeds
/// 100–104: abduction −0.42 … +0.84°, base flexion −0.64 … +0.74° (seed 101's four
/// fingers +0.58 … +0.74°: its palm plane's tilt). Before session 10: two ring fingers left at the open hand's
/// zero (8.8 and 11.3 mm off the layout with its lengths: 3.4° abduction error), the
/// others' abduction +0.4 … +1.2° (the open hand's mean splay), their base flexion
/// −0.4 … −1.7° (the zero held where the palm-zero refit had left it).
#[test]
fn glove13_anatomical_abduction_zero_where_the_layout_holds() {
    use handpose_tracking::{TrackerParams, track_labeled};
    let average = HandModel::average_right();
    let set = MarkerSet::builtin("glove13").unwrap();
    for seed in 100..105 {
        let (_, rec, cal) = grasp_subject(&average, &set, seed);
        let config = TrackerParams {
            fit_link_markers: true,
            ..TrackerParams::default()
        };
        let est = track_labeled(&cal.model, &cal.markerset, &rec.labeled, &config).unwrap();
        let mut anatomical = 0;
        for d in [Digit::Index, Digit::Middle, Digit::Ring, Digit::Little] {
            let z = cal.zero(d).expect("a placed finger reports its zero");
            assert!(!z.reason.is_empty());
            let signed = |j: usize| {
                est.iter()
                    .zip(&rec.truth)
                    .map(|(e, t)| {
                        let (a, b) = (e.posture.digit(d), t.digit(d));
                        [a.abd - b.abd, a.flex[0] - b.flex[0]][j]
                    })
                    .sum::<f64>()
                    .to_degrees()
                    / est.len() as f64
            };
            let (abd, base) = (signed(0), signed(1));
            eprintln!(
                "seed {seed} {d:?}: anatomical {} mean abduction error {abd:.2}°, base flexion {base:.2}° ({})",
                z.anatomical, z.reason
            );
            if z.anatomical {
                anatomical += 1;
                assert!(abd.abs() <= 1.0, "seed {seed} {d:?}: {abd}");
                assert!(base.abs() <= 1.0, "seed {seed} {d:?}: {base}");
            }
        }
        assert!(anatomical >= 4, "seed {seed}: {anatomical}");
        // The thumb, placed with the layout fit's frame turned by the fingers' yaw
        // correction where the layout holds (`palm::zero::thumb_frame`): mean absolute error
        // of its CMC abduction, CMC flexion and MCP flexion over the grasp within the issue's
        // 1.5° (before that correction seeds 0–9 gave 1.91° on average, up to 3.05°).
        let thumb = est
            .iter()
            .zip(&rec.truth)
            .map(|(e, t)| {
                let (a, b) = (e.posture.digit(Digit::Thumb), t.digit(Digit::Thumb));
                ((a.abd - b.abd).abs()
                    + (a.flex[0] - b.flex[0]).abs()
                    + (a.flex[1] - b.flex[1]).abs())
                    / 3.0
            })
            .sum::<f64>()
            .to_degrees()
            / est.len() as f64;
        eprintln!("seed {seed} thumb: mean angle error {thumb:.2}°");
        assert!(thumb <= 1.5, "seed {seed} thumb: {thumb}");
    }
}
