//! The real recording (a Qualisys export of a gloved right hand, marker set glove13): after
//! `calibrate`, every observed hand marker is fit to within 2 mm on average over the
//! recording and every digit, the thumb included, is determined. On the vendored 800-frame
//! excerpt always; on the full 6000-frame file when `../shared/data` is present.
//!
//! Measured (the mean and max per marker are printed by the test and by
//! `examples/real_recording.rs`): the full file's worst marker mean 1.85 mm (ring_middle;
//! 1.46 mm before issue #10 fixed the phalanges to the observed tip-to-marker distance);
//! the bound is the 2 mm.

use std::path::{Path, PathBuf};

mod common;

use handpose_calibration::Calibration;
use handpose_kinematics::glam::DVec3;
use handpose_kinematics::{Attachment, Digit, Hand, IkMode, MarkerSet, Posture, fit_rigid};
use handpose_markers::MarkerSequence;

/// The target of the issue: mean residual of every observed hand marker, mm.
const MEAN_BOUND_MM: f64 = 2.0;

fn shared() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data"))
}

fn run(path: &Path) -> (MarkerSequence, MarkerSet, Calibration) {
    let seq = handpose_io::read_markers(path).unwrap();
    let cal = common::calibrate_glove13(&seq);
    (seq, MarkerSet::builtin("glove13").unwrap(), cal)
}

/// The calibrated model and marker set as plain data reproduce the fit: a `Hand` built from
/// them, the palm frame from the re-placed palm markers, each digit's posture from its tip
/// by the closed-form inverse kinematics, and the link markers predicted at it. Returns the
/// mean link-marker residual per digit (mm) over the frames with the tip and the marker.
fn tip_ik_link_residuals(seq: &MarkerSequence, cal: &Calibration) -> Vec<(String, f64, usize)> {
    let hand = Hand::new(cal.model.clone()).expect("the calibrated model compiles");
    let set = &cal.markerset;
    let col = |i: usize| seq.marker_index(&set.markers[i].name);
    let palm: Vec<(usize, DVec3)> = set
        .palm_markers()
        .into_iter()
        .map(|i| (i, set.palm_position(i).unwrap()))
        .collect();
    let mut acc = vec![(0.0, 0usize); set.markers.len()];
    for k in 0..seq.frame_count() {
        let at = |i: usize| col(i).and_then(|c| seq.sample(k, c)).map(DVec3::from_array);
        let (model, world): (Vec<DVec3>, Vec<DVec3>) = palm
            .iter()
            .filter_map(|&(i, p)| at(i).map(|w| (p, w)))
            .unzip();
        if model.len() < 3 {
            continue;
        }
        let wrist = fit_rigid(&model, &world, None).unwrap().pose;
        let mut posture = Posture {
            wrist,
            ..Posture::default()
        };
        let mut solved = [false; 5];
        for d in Digit::ALL {
            let Some(tip) = set.tip_of(d).and_then(at) else {
                continue;
            };
            let sol = hand
                .solve_digit(d, &wrist, tip, IkMode::Exact, None)
                .unwrap();
            posture.digits[d.index()] = sol.angles;
            solved[d.index()] = true;
        }
        for (i, m) in set.markers.iter().enumerate() {
            if let Attachment::Link { digit, .. } = m.attach
                && solved[digit.index()]
                && let Some(w) = at(i)
            {
                acc[i].0 += (hand.marker(&posture, m) - w).length();
                acc[i].1 += 1;
            }
        }
    }
    set.markers
        .iter()
        .zip(acc)
        .filter(|(_, (_, n))| *n > 0)
        .map(|(m, (s, n))| (m.name.clone(), s / n as f64, n))
        .collect()
}

fn check(path: &Path) {
    let t0 = std::time::Instant::now();
    let (seq, set, cal) = run(path);
    eprintln!("{}: calibrated in {:.2?}", path.display(), t0.elapsed());
    // Every hand marker of the set is in the recording and fit.
    assert_eq!(cal.marker_residuals.len(), set.markers.len());
    let mut worst: f64 = 0.0;
    for r in &cal.marker_residuals {
        eprintln!(
            "{:>14}: mean {:.2} mm, max {:.2} mm over {} frames",
            r.name, r.mean_mm, r.max_mm, r.frames
        );
        let c = seq.marker_index(&r.name).unwrap();
        let observed = (0..seq.frame_count())
            .filter(|&k| seq.sample(k, c).is_some())
            .count();
        assert_eq!(
            r.frames, observed,
            "{}: every observed frame is fit",
            r.name
        );
        assert!(
            r.mean_mm <= MEAN_BOUND_MM,
            "{}: mean residual {:.2} mm > {MEAN_BOUND_MM} mm",
            r.name,
            r.mean_mm
        );
        worst = worst.max(r.mean_mm);
    }
    eprintln!("worst marker mean {worst:.2} mm");
    let placement = cal.palm.as_ref().expect("glove13 is placed functionally");
    assert_eq!(placement.geometry.len(), 5, "{:?}", placement.rejected);
    for d in Digit::ALL {
        let c = cal.digits.get(d);
        eprintln!(
            "{:>6}: scales ({:.3}, {:.3}), segments ({:.1}, {:.1}) mm, {:?}",
            d.name(),
            c.scales.s1,
            c.scales.s2,
            c.segment_lengths_mm.0,
            c.segment_lengths_mm.1,
            c.verdict
        );
        assert!(c.verdict.is_determined(), "{d:?}: {:?}", c.verdict);
        assert_eq!(cal.model.scale(d), c.scales.pair());
    }
    // The geometry lives in the model and the marker set: the closed-form tip IK of a Hand
    // built from them (the tip fit exactly, all the error on the link marker, where the
    // least-squares posture of `marker_residuals` shares it) predicts the link markers to a
    // few millimetres; with the average geometry they were 13–89 mm off. Measured: full
    // file 1.7–3.1 mm, excerpt up to 4.9 mm (thumb).
    for (name, mean, n) in tip_ik_link_residuals(&seq, &cal) {
        eprintln!("{name:>14}: tip-IK mean {mean:.2} mm over {n} frames");
        assert!(mean < 6.0, "{name}: {mean:.2} mm at the tip's IK");
    }
}

#[test]
fn the_excerpt_is_fit_to_2_mm_per_marker() {
    check(&common::real_excerpt());
}

#[test]
fn the_full_recording_is_fit_to_2_mm_per_marker() {
    let path = shared().join("hand_embodiment/recording.tsv");
    if !path.exists() {
        eprintln!("skipping: ../shared/data not present");
        return;
    }
    check(&path);
}
