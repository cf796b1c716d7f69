//! Behaviour of `calibrate`: exactness on noise-free data, verdicts, tolerance of missing
//! data, bad input, determinism.

mod common;

use handpose_calibration::{
    CalibrationError, CalibrationParams, CostWeights, DigitProblem, UndeterminedReason, Verdict,
    calibrate, digit_cost, segment_length_error,
};
use handpose_genetic::RefineParams;
use handpose_kinematics::{Digit, HandModel, Interval, MarkerSet};
use handpose_markers::MarkerSequence;
use handpose_synth::{Motion, SynthParams};

fn synth(noise_mm: f64, motion: Motion) -> SynthParams {
    SynthParams {
        noise_mm,
        motion,
        ..SynthParams::default()
    }
}

#[test]
fn error_measure_is_zero_for_the_truth_and_relative() {
    let rec = common::recording("lien7", 3, synth(0.5, Motion::Grasp));
    for d in Digit::ALL {
        assert_eq!(segment_length_error(&rec.model, &rec.model, d), 0.0);
    }
    // 10 % too long in both segments: E = 0.1.
    let mut longer = rec.model.clone();
    let (s1, s2) = longer.scale(Digit::Index);
    longer.set_scale(Digit::Index, s1 * 1.1, s2 * 1.1).unwrap();
    let e = segment_length_error(&longer, &rec.model, Digit::Index);
    assert!((e - 0.1).abs() < 1e-12, "{e}");
}

#[test]
fn noise_free_link_markers_recover_the_scales_to_1e_3() {
    // glove13 with its own palm placement: tip and proximal-phalanx markers determine both
    // scales, so without priors the minimum is the truth.
    let rec = common::recording("glove13", 5, synth(0.0, Motion::Grasp));
    let params = CalibrationParams {
        place_palm: false,
        weights: CostWeights {
            ratio_lambda: 0.0,
            ..CostWeights::default()
        },
        refine: RefineParams {
            max_evaluations: 2000,
            initial_step: 0.02,
            tolerance: 1e-9,
        },
        ..CalibrationParams::default()
    };
    let cal = common::run(&rec, &params);
    for d in Digit::ALL {
        let got = cal.digits.get(d).scales.pair();
        let want = rec.model.scale(d);
        eprintln!(
            "{:>6}: got ({:.5}, {:.5}) truth ({:.5}, {:.5})",
            d.name(),
            got.0,
            got.1,
            want.0,
            want.1
        );
        assert!(cal.digits.get(d).verdict.is_determined());
        assert!(
            (got.0 - want.0).abs() < 1e-3 && (got.1 - want.1).abs() < 1e-3,
            "{d:?}: {got:?} vs {want:?}"
        );
    }
}

#[test]
fn noise_free_tips_alone_leave_the_ratio_to_the_prior() {
    // lien7: a tip is reached exactly by every model at least as large as the truth, so
    // the split between s1 and s2 comes from the ratio prior; measured E up to 0.05.
    let rec = common::recording("lien7", 2, synth(0.0, Motion::Grasp));
    let cal = common::run(&rec, &CalibrationParams::default());
    for d in Digit::ALL {
        let e = common::digit_error(&cal, &rec.model, d);
        assert!(e < 0.05, "{d:?}: E = {e}");
        assert!(cal.digits.get(d).verdict.is_determined());
        // The model at the found scales fits every tip to well under a millimetre.
        let c = cal.digits.get(d);
        assert!(c.cost.fit < 1e-3, "{d:?}: {:?}", c.cost);
    }
    for r in &cal.marker_residuals {
        assert!(r.frames > 0 && r.mean_mm < 0.5, "{r:?}");
    }
}

#[test]
fn a_hand_that_never_flexes_is_undetermined() {
    let rec = common::recording("lien7", 4, synth(0.5, Motion::Wrist));
    let cal = common::run(&rec, &CalibrationParams::default());
    for d in Digit::ALL {
        let c = cal.digits.get(d);
        eprintln!(
            "{d:?}: excursion {:.2} mm, flexion range {:?}",
            c.tip_excursion_mm, c.flexion_range
        );
    }
    for d in Digit::ALL {
        let c = cal.digits.get(d);
        match &c.verdict {
            Verdict::Undetermined(reason) => {
                let reason = reason.to_string();
                assert!(reason.contains("never flexes"), "{reason}");
                assert!(
                    matches!(
                        c.verdict.reason(),
                        Some(
                            UndeterminedReason::TipStill { .. }
                                | UndeterminedReason::NoFlexion { .. }
                        )
                    ),
                    "{reason}"
                );
            }
            v => panic!(
                "{d:?}: {v:?} with flexion range {:?}, tip excursion {} mm",
                c.flexion_range, c.tip_excursion_mm
            ),
        }
        // The calibrated model keeps the start scales.
        assert_eq!(cal.model.scale(d), HandModel::average_right().scale(d));
    }
}

#[test]
fn missing_frames_and_markers_are_tolerated() {
    let params = SynthParams {
        occlusions: 30,
        ..synth(0.5, Motion::Grasp)
    };
    let rec = common::recording("lien7", 6, params);
    // Drop the ring tip column altogether, and add a marker that is not in the set.
    let names: Vec<&str> = rec
        .labeled
        .names()
        .iter()
        .map(String::as_str)
        .filter(|n| *n != "ring_tip")
        .collect();
    let mut seq = MarkerSequence::new(
        names
            .iter()
            .map(|s| s.to_string())
            .chain(["pillow".to_string()])
            .collect(),
        rec.labeled.rate_hz(),
    )
    .unwrap();
    for k in 0..rec.labeled.frame_count() {
        let mut row: Vec<_> = names
            .iter()
            .map(|n| rec.labeled.sample(k, rec.labeled.marker_index(n).unwrap()))
            .collect();
        row.push(Some([1.0, 2.0, 3.0]));
        seq.push_frame(&row).unwrap();
    }
    let cal = calibrate(
        &seq,
        &HandModel::average_right(),
        &rec.markerset,
        &CalibrationParams::default().validate().unwrap(),
    )
    .unwrap();
    assert!(
        cal.palm_frames < rec.labeled.frame_count(),
        "occlusions hide some palm frames"
    );
    assert!(!cal.digits.ring.verdict.is_determined());
    assert_eq!(cal.digits.ring.frames_used, 0);
    for d in [Digit::Thumb, Digit::Index, Digit::Middle, Digit::Little] {
        let c = cal.digits.get(d);
        assert!(c.verdict.is_determined(), "{d:?}: {:?}", c.verdict);
        assert!(
            c.frames_used < 100 && c.frames_used > 50,
            "{d:?}: {}",
            c.frames_used
        );
        assert!(common::digit_error(&cal, &rec.model, d) < 0.06);
    }
    let ring = cal
        .marker_residuals
        .iter()
        .find(|r| r.name == "ring_tip")
        .unwrap();
    assert_eq!(ring.frames, 0);
}

#[test]
fn too_few_frames_is_undetermined() {
    let rec = common::recording(
        "lien7",
        1,
        SynthParams {
            frames: 5,
            ..synth(0.5, Motion::Grasp)
        },
    );
    let cal = common::run(&rec, &CalibrationParams::default());
    for d in Digit::ALL {
        let Verdict::Undetermined(reason) = &cal.digits.get(d).verdict else {
            panic!("{d:?} determined from 5 frames");
        };
        assert_eq!(
            reason,
            &UndeterminedReason::TooFewFrames {
                digit: d,
                frames: 5,
                needed: 10
            }
        );
        assert_eq!(
            reason.to_string(),
            format!(
                "only 5 frame(s) show the {} tip with the palm frame; at least 10 are needed",
                d.name()
            )
        );
    }
}

#[test]
fn bad_input_is_an_error_naming_it() {
    let avg = HandModel::average_right();
    let set = MarkerSet::builtin("lien7").unwrap();
    let p = CalibrationParams::default().validate().unwrap();
    // Empty sequence.
    let empty = MarkerSequence::new(vec!["wrist".into(), "mcp3".into()], 10.0).unwrap();
    assert_eq!(
        calibrate(&empty, &avg, &set, &p),
        Err(CalibrationError::EmptySequence)
    );
    // No palm marker columns.
    let mut tips = MarkerSequence::new(vec!["index_tip".into()], 10.0).unwrap();
    tips.push_frame(&[Some([0.0, 0.0, 0.0])]).unwrap();
    let e = calibrate(&tips, &avg, &set, &p).unwrap_err();
    assert!(
        matches!(e, CalibrationError::NoPalmMarkers { found: 0, .. }),
        "{e}"
    );
    assert!(
        e.to_string().contains("wrist") && e.to_string().contains("index_tip"),
        "{e}"
    );
    // Palm markers never visible together with the middle tip.
    let mut seq = MarkerSequence::new(
        vec!["wrist".into(), "mcp3".into(), "middle_tip".into()],
        10.0,
    )
    .unwrap();
    seq.push_frame(&[Some([0.0, 0.0, 0.0]), Some([0.0, 80.0, 0.0]), None])
        .unwrap();
    let e = calibrate(&seq, &avg, &set, &p).unwrap_err();
    assert!(
        matches!(
            e,
            CalibrationError::NoPalmFrames {
                frames: 1,
                palm_frames: 1,
                ..
            }
        ),
        "{e}"
    );
    // Parameters.
    let bad = CalibrationParams {
        weights: CostWeights {
            fit: f64::NAN,
            ..CostWeights::default()
        },
        ..CalibrationParams::default()
    };
    let e = bad.validate().unwrap_err();
    assert!(e.to_string().contains("weights.fit"), "{e}");
    let bad = CalibrationParams {
        scale_bounds: Interval::new(1.2, 0.8),
        ..CalibrationParams::default()
    };
    assert!(matches!(
        bad.validate(),
        Err(CalibrationError::InvalidParameter {
            name: "scale_bounds.max",
            ..
        })
    ));
    // A set with a single palm marker.
    let mut one = set.clone();
    one.markers.retain(|m| m.name != "mcp3");
    assert!(matches!(
        calibrate(&seq, &avg, &one, &p),
        Err(CalibrationError::TooFewPalmMarkersInSet { count: 1, .. })
    ));
    // Two palm markers off the middle finger's plane.
    let mut off = set.clone();
    if let handpose_kinematics::Attachment::Palm { position_mm } = &mut off.markers[1].attach {
        position_mm.0 = 10.0;
    }
    let e = calibrate(&seq, &avg, &off, &p).unwrap_err();
    assert!(matches!(e, CalibrationError::TwoMarkerFrame { .. }), "{e}");
}

#[test]
fn digit_cost_is_exposed_and_smallest_near_the_truth() {
    let rec = common::recording("glove13", 8, synth(0.0, Motion::Grasp));
    let p = CalibrationParams {
        place_palm: false,
        ..CalibrationParams::default()
    };
    let problem = DigitProblem::new(
        &rec.labeled,
        &HandModel::average_right(),
        &rec.markerset,
        Digit::Index,
        &p.validate().unwrap(),
    )
    .unwrap();
    assert_eq!(problem.frames().len(), 100);
    assert_eq!(problem.link_marker_count(), 1);
    let (s1, s2) = rec.model.scale(Digit::Index);
    let at = digit_cost(&problem, s1, s2);
    assert!(at.fit < 1e-9 && at.mov == 0.0, "{at:?}");
    for (a, b) in [(0.03, 0.0), (-0.03, 0.0), (0.0, 0.03), (0.0, -0.03)] {
        let c = digit_cost(&problem, s1 + a, s2 + b);
        assert!(c.total > at.total, "({a}, {b}): {c:?} vs {at:?}");
    }
}

#[test]
fn results_are_bit_identical_for_any_thread_count() {
    let rec = common::recording(
        "glove13",
        9,
        SynthParams {
            occlusions: 10,
            ..synth(0.5, Motion::Grasp)
        },
    );
    let p = CalibrationParams::default();
    let run_in = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| common::run(&rec, &p))
    };
    let one = run_in(1);
    let four = run_in(4);
    let sequential = common::run(
        &rec,
        &CalibrationParams {
            parallel: false,
            ..p.clone()
        },
    );
    assert_eq!(one, four);
    assert_eq!(one, sequential);
    for d in Digit::ALL {
        assert_eq!(
            one.digits.get(d).scales.s1.to_bits(),
            four.digits.get(d).scales.s1.to_bits()
        );
    }
}

#[test]
fn left_hands_are_mirrored() {
    use handpose_kinematics::Side;
    let truth = handpose_synth::subject(
        &HandModel::average(Side::Left),
        &handpose_synth::random_scales(11, handpose_synth::DEFAULT_SCALE_RANGE),
    )
    .unwrap();
    let set = MarkerSet::builtin("dorsum3-tips").unwrap();
    let rec = handpose_synth::generate(
        &truth,
        &set,
        &SynthParams {
            seed: 11,
            ..SynthParams::default()
        },
    )
    .unwrap();
    let cal = calibrate(
        &rec.labeled,
        &HandModel::average(Side::Left),
        &set,
        &CalibrationParams::default().validate().unwrap(),
    )
    .unwrap();
    for d in Digit::ALL {
        let e = common::digit_error_side(&cal, &truth, d, Side::Left);
        assert!(e < 0.06, "{d:?}: {e}");
    }
}

#[test]
fn palm_placement_recovers_the_glove_layout() {
    // Noise-free glove13: the re-placed palm markers against the set's own positions (which
    // the synthetic markers were made with). Measured: within 11.3 mm (4 mm before the
    // wrist was placed at the hand's scale from the phalanges: this subject's s1 differs
    // from its s2, and the rigid fit of four nearly collinear MCP centres leaves the tilt
    // about their line loosely pinned).
    let rec = common::recording("glove13", 0, synth(0.0, Motion::Grasp));
    let cal = common::run(&rec, &CalibrationParams::default());
    let placement = cal.palm.as_ref().expect("glove13 allows the placement");
    assert_eq!(placement.centres.len(), 4, "{:?}", placement.rejected);
    for (name, p) in &placement.palm_positions_mm {
        let i = rec.markerset.index_of(name).unwrap();
        let want = rec.markerset.palm_position(i).unwrap();
        eprintln!(
            "{name}: placed {p:.2?}, set {want:.2?}, off {:.2} mm",
            (*p - want).length()
        );
        assert!((*p - want).length() < 12.0, "{name}: {p:?} vs {want:?}");
    }
    // The hand's scale comes from the phalanges the glove observes: within 3 % of the
    // fingers' mean s2 (measured 2.4 %: this grasp's little finger moves its tip-to-marker
    // distance by less than 10 %, so its straight-digit case is taken, 9 % long).
    let mean_s2 = [Digit::Index, Digit::Middle, Digit::Ring, Digit::Little]
        .iter()
        .map(|&d| rec.model.scale(d).1)
        .sum::<f64>()
        / 4.0;
    let h = placement.hand_scale;
    eprintln!("hand scale {h:.4}, fingers' mean s2 {mean_s2:.4}");
    assert!((h / mean_s2 - 1.0).abs() < 0.03);
    for c in &placement.centres {
        assert!(c.rms_mm < 0.1, "{c:?}");
    }
}

#[test]
fn left_gloves_are_placed_functionally() {
    // glove13 on a left hand: the functional fits see the mirrored data; the residuals and
    // errors match the right hand's.
    use handpose_kinematics::Side;
    let truth = handpose_synth::subject(
        &HandModel::average(Side::Left),
        &handpose_synth::random_scales(12, handpose_synth::DEFAULT_SCALE_RANGE),
    )
    .unwrap();
    let set = MarkerSet::builtin("glove13").unwrap();
    let rec = handpose_synth::generate(
        &truth,
        &set,
        &SynthParams {
            seed: 12,
            ..SynthParams::default()
        },
    )
    .unwrap();
    let cal = calibrate(
        &rec.labeled,
        &HandModel::average(Side::Left),
        &set,
        &CalibrationParams::default().validate().unwrap(),
    )
    .unwrap();
    let placement = cal.palm.as_ref().expect("glove13 is placed");
    assert_eq!(placement.geometry.len(), 5, "{:?}", placement.rejected);
    for r in &cal.marker_residuals {
        // 1.5 mm before the phalanges were fixed to the observed tip-to-marker distance
        // (measured now: at most 1.57 mm, index_middle).
        assert!(r.frames == 100 && r.mean_mm < 1.65, "{r:?}");
    }
    for d in Digit::ALL {
        let e = common::digit_error_side(&cal, &truth, d, Side::Left);
        eprintln!("{d:?}: E {e:.4}");
        assert!(cal.digits.get(d).verdict.is_determined());
        assert!(e < 0.08, "{d:?}: {e}");
    }
}

#[test]
fn segment_verdicts_say_where_lengths_come_from() {
    // Tips only: the split between the segments comes from the ratio prior, whatever the
    // digit verdict says.
    let rec = common::recording("lien7", 3, synth(0.5, Motion::Grasp));
    let cal = common::run(&rec, &CalibrationParams::default());
    for d in Digit::ALL {
        let s = &cal.digits.get(d).segments;
        assert!(!s[0].determined && !s[1].determined, "{d:?}: {s:?}");
        assert!(s[1].reason.contains("ratio prior"), "{:?}", s[1]);
    }
    // glove13 placed: the wrist is not observed (segment 1 from the prior), the phalanges are
    // (determined, with their standard error).
    let rec = common::recording("glove13", 3, synth(0.5, Motion::Grasp));
    let cal = common::run(&rec, &CalibrationParams::default());
    for d in Digit::ALL {
        let s = &cal.digits.get(d).segments;
        assert!(!s[0].determined, "{d:?}: {s:?}");
        assert!(
            s[1].determined && s[1].rel_se.is_some_and(|v| 2.0 * v <= 0.02),
            "{d:?}: {s:?}"
        );
    }
}
