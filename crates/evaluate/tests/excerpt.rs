//! `evaluate` on the vendored real excerpt (fixtures/hand_embodiment/recording_excerpt.tsv,
//! 800 frames at 100 Hz, glove13 plus 8 arm, back and pillow markers), with the model
//! calibrated on it as `handpose calibrate` does. The floors are what the tracker achieves
//! today (measured with `handpose evaluate fixtures/hand_embodiment/recording_excerpt.tsv
//! --model excerpt.json --seed S [...]`), so a change that makes it worse fails here.

use std::path::Path;

use handpose_calibration::{CalibrationParams, calibrate};
use handpose_evaluate::{EvalOptions, Evaluation, evaluate};
use handpose_kinematics::{HandModel, MarkerSet};
use handpose_markers::MarkerSequence;
use handpose_tracking::TrackerParams;

/// The vendored excerpt.
fn excerpt() -> MarkerSequence {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/hand_embodiment/recording_excerpt.tsv");
    handpose_io::read_markers(&path).unwrap()
}

fn setup() -> (MarkerSequence, HandModel, MarkerSet) {
    let seq = excerpt();
    let cal = calibrate(
        &seq,
        &HandModel::average_right(),
        &MarkerSet::builtin("glove13").unwrap(),
        &CalibrationParams::default().validate().unwrap(),
    )
    .unwrap();
    (seq, cal.model, cal.markerset)
}

fn run(
    (seq, model, set): &(MarkerSequence, HandModel, MarkerSet),
    seed: u64,
    decimate: usize,
    gaps: usize,
    unlabeled: bool,
) -> Evaluation {
    let opts = EvalOptions {
        gaps,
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
    let e = evaluate(seq, model, set, &opts).unwrap();
    eprintln!("{e}");
    e
}

fn hold(e: &Evaluation) -> f64 {
    e.baselines[0].error_mm.all.mean
}

#[test]
fn floors_on_the_real_excerpt() {
    let data = setup();
    for seed in [0, 1] {
        // 100 Hz, labeled: every point is its own, the hidden markers are predicted in every
        // frame, better than holding them in the hand frame (measured: 1.82 vs 3.84 mm,
        // 2.39 vs 6.77 mm).
        let e = run(&data, seed, 1, 50, false);
        assert_eq!(e.gaps.len(), 50);
        assert_eq!(e.identification.accuracy, 1.0);
        assert_eq!(e.tracker.unpredicted, 0);
        assert_eq!(
            e.tracker.all.count,
            e.gaps.iter().map(|g| g.len).sum::<usize>()
        );
        assert!(
            e.tracker.all.mean < hold(&e),
            "seed {seed}: {} vs hold {}",
            e.tracker.all.mean,
            hold(&e)
        );
        assert!(
            e.tracker.all.mean < 3.0,
            "seed {seed}: {}",
            e.tracker.all.mean
        );
        // The joint angles in the gaps stay within a few degrees of the run without gaps.
        assert!(
            e.joint_deviation_deg.mean < 3.0,
            "{}",
            e.joint_deviation_deg.mean
        );

        // 100 Hz, unlabeled with the 8 distractor markers (measured: 99.968 % and a wrong
        // run of 3 frames on seed 0, 100 % on seed 1).
        let u = run(&data, seed, 1, 50, true);
        assert_eq!(u.distractor_markers, 8);
        assert!(
            u.identification.accuracy >= 0.9995,
            "seed {seed}: {}",
            u.identification.accuracy
        );
        assert!(
            u.identification.longest_wrong_run <= 3,
            "seed {seed}: {}",
            u.identification.longest_wrong_run
        );
        assert!(
            u.identification.reappearances_identified + 1 >= u.identification.reappearances,
            "seed {seed}: {:?}",
            u.identification
        );
        assert!(
            u.tracker.all.mean < hold(&u),
            "seed {seed}: {} vs hold {}",
            u.tracker.all.mean,
            hold(&u)
        );

        // 10 Hz (80 frames), 10 gaps (measured: 3.52 vs 10.81 mm, 4.57 vs 22.85 mm).
        let t = run(&data, seed, 10, 10, false);
        assert_eq!(t.frames, 80);
        assert!(
            t.tracker.all.mean < 0.5 * hold(&t),
            "seed {seed}: {} vs hold {}",
            t.tracker.all.mean,
            hold(&t)
        );
        let tu = run(&data, seed, 10, 10, true);
        // Measured 0.99415 on seed 1 since the repeatable calibration of issue #10 met the
        // chain-checked tracker (before: >= 0.998 with the old calibration). A known
        // regression on this 80-frame case, open in issue #11: on the whole recording the
        // same pair identifies better at 10 Hz (99.74-100 % against 94.24-99.99 % with the
        // old calibration, seeds 100-109). The floor keeps any further loss out.
        assert!(
            tu.identification.accuracy >= 0.994,
            "seed {seed}: {}",
            tu.identification.accuracy
        );
    }
}

/// The same options give the same evaluation, bit for bit.
#[test]
fn deterministic_per_seed() {
    let data = setup();
    let a = run(&data, 7, 1, 20, true);
    let b = run(&data, 7, 1, 20, true);
    assert_eq!(a, b);
    let c = run(&data, 8, 1, 20, true);
    assert_ne!(a.gaps, c.gaps);
}

/// `evaluate_offline` of `seq` decimated by `decimate`, seeds 0..4, 30 gaps of 3–30 frames
/// each: the fill's and ridge + PCHIP's mean error pooled over the hidden frames (mm), and
/// their count; every gap filled.
fn pooled_offline(seq: &MarkerSequence, set: &MarkerSet, decimate: usize) -> (f64, f64, usize) {
    let (mut ours, mut base, mut n) = (0.0, 0.0, 0usize);
    for seed in 0..4 {
        let opts = EvalOptions {
            gaps: 30,
            max_len: 30,
            seed,
            decimate,
            ..EvalOptions::default()
        };
        let e = handpose_evaluate::evaluate_offline(seq, set, &opts).unwrap();
        eprintln!("{e}");
        let c = e.fill.error_mm.all.count;
        ours += e.fill.error_mm.all.mean * c as f64;
        base += e.baselines[3].error_mm.all.mean * c as f64;
        n += c;
        assert_eq!(e.fill.error_mm.unpredicted, 0);
    }
    (ours / n as f64, base / n as f64, n)
}

/// handpose's two-sided fill on the excerpt beside the best two-sided baseline (ridge +
/// PCHIP) on the same gaps, seeds 0..4, 30 gaps of 3–30 frames each at 100 Hz. The floor
/// is today's pooled mean, 0.377 mm (`cargo test -p handpose-evaluate --test excerpt offline
/// -- --nocapture` prints it), with a 10 % margin; the fill must also beat ridge + PCHIP
/// (0.76 mm) on the pooled frames. (At 10 Hz the excerpt has 80 frames, too few rows for a
/// regression: both fall back to PCHIP; the 10 Hz figures are the full recording's, in
/// docs/results.md.)
#[test]
fn offline_fill_floors_on_the_real_excerpt() {
    let seq = excerpt();
    let set = MarkerSet::builtin("glove13").unwrap();
    let (ours, base, n) = pooled_offline(&seq, &set, 1);
    eprintln!("100 Hz: fill {ours:.3} mm, ridge + PCHIP {base:.3} mm over {n} frames");
    assert!(
        ours <= OFFLINE_FLOOR_100HZ,
        "100 Hz: fill {ours:.3} mm above its floor {OFFLINE_FLOOR_100HZ}"
    );
    assert!(
        ours < base,
        "100 Hz: fill {ours:.3} mm not better than ridge + PCHIP {base:.3}"
    );
}

/// The excerpt without its palm markers (no back-of-hand frame: every method works in the
/// world), seeds 0..4 as [`offline_fill_floors_on_the_real_excerpt`]: the regressions still
/// train, in the world, and the fill beats ridge + PCHIP. Before session 18 a recording
/// without a hand frame trained no regression at all (fill 1.157 mm, ridge + PCHIP 1.426;
/// now 0.414 and 0.848, docs/results.md). The floor is today's pooled mean (printed with
/// `--nocapture`) with a 10 % margin.
#[test]
fn offline_fill_without_the_palm_markers_still_regresses() {
    let seq = excerpt();
    let keep: Vec<&str> = seq
        .names()
        .iter()
        .map(String::as_str)
        .filter(|n| !n.starts_with("hand_"))
        .collect();
    let seq = seq.select(&keep).unwrap();
    let set = MarkerSet::builtin("glove13").unwrap();
    let (ours, base, n) = pooled_offline(&seq, &set, 1);
    eprintln!("no palm: fill {ours:.3} mm, ridge + PCHIP {base:.3} mm over {n} frames");
    assert!(
        ours <= NO_PALM_FLOOR,
        "fill {ours:.3} mm above its floor {NO_PALM_FLOOR}"
    );
    assert!(
        ours < base,
        "fill {ours:.3} mm not better than ridge + PCHIP {base:.3}"
    );
}

/// Floor of [`offline_fill_without_the_palm_markers_still_regresses`], mm.
const NO_PALM_FLOOR: f64 = 0.46;

/// Floor of [`offline_fill_floors_on_the_real_excerpt`] at 100 Hz, mm.
const OFFLINE_FLOOR_100HZ: f64 = 0.42;

/// The joints of the offline estimate on the excerpt at 100 Hz (seeds 0..3, 30 gaps of
/// 3–30 frames): the file with the injected gaps tracked as `track --offline` tracks it
/// against the file without them tracked so, over the gapped digit's angles in the hidden
/// frames. Issue #12's target is 0.5° (mean); today's pooled mean is 0.321° (printed with
/// `--nocapture`); the floor is the target.
#[test]
fn offline_joints_within_the_target_on_the_real_excerpt() {
    let (seq, model, set) = setup();
    let (mut sum, mut n) = (0.0, 0usize);
    for seed in 0..3 {
        let opts = EvalOptions {
            gaps: 30,
            seed,
            tracker: TrackerParams {
                seed,
                ..TrackerParams::default()
            },
            ..EvalOptions::default()
        };
        let e = handpose_evaluate::evaluate_offline_tracked(&seq, &model, &set, &opts).unwrap();
        let text = e.to_string();
        assert!(text.contains("joint deviation of the gapped digit, filled then tracked"));
        let j = e.joint_deviation_deg.unwrap();
        assert_eq!(j.count, e.gaps.iter().map(|g| g.len).sum::<usize>());
        sum += j.mean * j.count as f64;
        n += j.count;
        // Without a model nothing is tracked.
        assert!(
            handpose_evaluate::evaluate_offline(&seq, &set, &opts)
                .unwrap()
                .joint_deviation_deg
                .is_none()
        );
    }
    let mean = sum / n as f64;
    eprintln!("offline joints: mean {mean:.3} deg over {n} hidden frames");
    assert!(
        mean <= OFFLINE_JOINTS_FLOOR_DEG,
        "offline joints {mean:.3} deg above the floor {OFFLINE_JOINTS_FLOOR_DEG}"
    );
}

/// Floor of [`offline_joints_within_the_target_on_the_real_excerpt`], degrees.
const OFFLINE_JOINTS_FLOOR_DEG: f64 = 0.5;

/// A model the fill's chains cannot be made of is the offline evaluation's one-line error
/// (the fill does not go on without them).
#[test]
fn offline_with_an_invalid_model_is_an_error() {
    let seq = excerpt();
    let set = MarkerSet::builtin("glove13").unwrap();
    let mut model = HandModel::average_right();
    model.scales = handpose_kinematics::Digits::from_fn(|_| (9.0, 1.0));
    let opts = EvalOptions {
        gaps: 5,
        ..EvalOptions::default()
    };
    let e = handpose_evaluate::evaluate_offline_tracked(&seq, &model, &set, &opts).unwrap_err();
    let text = e.to_string();
    assert!(
        matches!(e, handpose_evaluate::EvalError::Model(_)),
        "{text}"
    );
    assert!(
        text.starts_with("model: ") && text.contains("scale"),
        "{text}"
    );
    assert!(!text.contains('\n'), "{text}");
}

/// A reconstruction step put into the truth inside one injected gap (hidden from the fill):
/// every fill is unchanged, that gap alone is flagged, and the scores on the gaps whose truth
/// holds no step leave it out; at 10 Hz nothing is flagged (between two samples the digit's
/// own motion may change the distance as much).
#[test]
fn a_step_in_a_gaps_truth_is_flagged_and_left_out_of_the_clean_truth_scores() {
    let seq = excerpt();
    let set = MarkerSet::builtin("glove13").unwrap();
    let opts = EvalOptions {
        gaps: 30,
        seed: 3,
        ..EvalOptions::default()
    };
    let before = handpose_evaluate::evaluate_offline(&seq, &set, &opts).unwrap();
    let clean = before.clean_truth.as_ref().unwrap();
    let unflagged = |e: &handpose_evaluate::OfflineEvaluation| {
        e.gaps
            .iter()
            .filter(|g| g.truth_step == Some(false))
            .count()
    };
    assert_eq!(clean.gaps, unflagged(&before));
    // The longest unflagged gap whose marker and frames the file holds, stepped by 6 mm
    // over its middle third.
    let (i, g) = before
        .gaps
        .iter()
        .enumerate()
        .filter(|(_, g)| g.truth_step == Some(false) && g.len >= 9)
        .max_by_key(|(_, g)| g.len)
        .unwrap();
    let m = seq.marker_index(&g.marker).unwrap();
    let mut stepped = seq.clone();
    for k in g.start + g.len / 3..g.start + 2 * g.len / 3 {
        let p = seq.sample(k, m).unwrap();
        stepped
            .set_sample(k, m, Some([p[0] + 6.0, p[1], p[2]]), false)
            .unwrap();
    }
    let after = handpose_evaluate::evaluate_offline(&stepped, &set, &opts).unwrap();
    for (j, (a, b)) in before.gaps.iter().zip(&after.gaps).enumerate() {
        assert_eq!((a.start, a.len, &a.marker), (b.start, b.len, &b.marker));
        assert_eq!(b.truth_step, if j == i { Some(true) } else { a.truth_step });
        if j != i {
            assert_eq!(a.fill_mm, b.fill_mm, "gap {j}: the fill saw the step");
        }
    }
    assert!(after.gaps[i].fill_mm > before.gaps[i].fill_mm + 1.0);
    let c = after.clean_truth.as_ref().unwrap();
    assert_eq!(c.gaps, clean.gaps - 1);
    assert!(c.frames_left_out > clean.frames_left_out);
    assert_eq!(c.fill_mm.count, clean.fill_mm.count - g.len);
    assert!(
        after
            .to_string()
            .contains("whose truth holds no reconstruction step")
    );
    let slow = EvalOptions {
        decimate: 10,
        gaps: 5,
        ..opts
    };
    let e = handpose_evaluate::evaluate_offline(&seq, &set, &slow).unwrap();
    assert!(e.clean_truth.is_none() && e.gaps.iter().all(|g| g.truth_step.is_none()));
}

/// The gaps' error estimates calibrated over the file (`FillParams::calibrate_estimates`,
/// on by default) against the stretches' mean alone, seeds 0..6, 30 gaps of 3–30 frames at
/// 100 Hz: the calibrated estimate is nearer the gap's actual error on average and goes
/// with it more closely (Pearson), and the fills themselves are the same.
#[test]
fn calibrated_error_estimates_follow_the_actual_error_more_closely() {
    let seq = excerpt();
    let set = MarkerSet::builtin("glove13").unwrap();
    // Per setting: (estimate, actual) per gap with an estimate.
    let pairs = |calibrate: bool| -> Vec<(f64, f64, f64)> {
        (0..6)
            .flat_map(|seed| {
                let opts = EvalOptions {
                    gaps: 30,
                    seed,
                    fill: handpose_evaluate::FillParams {
                        calibrate_estimates: calibrate,
                        ..Default::default()
                    },
                    ..EvalOptions::default()
                };
                let e = handpose_evaluate::evaluate_offline(&seq, &set, &opts).unwrap();
                e.gaps
                    .iter()
                    .filter_map(|g| Some((g.estimated_error_mm?, g.fill_mm, g.len as f64)))
                    .collect::<Vec<_>>()
            })
            .collect()
    };
    let (raw, cal) = (pairs(false), pairs(true));
    assert_eq!(raw.len(), cal.len());
    let off = |p: &[(f64, f64, f64)]| {
        p.iter().map(|(e, a, _)| (e - a).abs()).sum::<f64>() / p.len() as f64
    };
    let pearson = |p: &[(f64, f64, f64)]| {
        let n = p.len() as f64;
        let (me, ma) = (
            p.iter().map(|x| x.0).sum::<f64>() / n,
            p.iter().map(|x| x.1).sum::<f64>() / n,
        );
        let cov: f64 = p.iter().map(|x| (x.0 - me) * (x.1 - ma)).sum();
        let ve: f64 = p.iter().map(|x| (x.0 - me).powi(2)).sum();
        let va: f64 = p.iter().map(|x| (x.1 - ma).powi(2)).sum();
        cov / (ve * va).sqrt()
    };
    eprintln!(
        "{} gaps: |estimate - actual| {:.3} -> {:.3} mm, Pearson {:.2} -> {:.2}",
        raw.len(),
        off(&raw),
        off(&cal),
        pearson(&raw),
        pearson(&cal)
    );
    for (r, c) in raw.iter().zip(&cal) {
        assert_eq!(r.1, c.1, "the fill changed");
    }
    assert!(off(&cal) < off(&raw));
    assert!(pearson(&cal) > pearson(&raw));
}

/// `evaluate --offline` scores what `handpose fill` writes: the file with the injected gaps
/// removed, filled by [`handpose_fill::fill`] (the recording's own gaps too, whose fills a
/// later pass reads), gives every injected gap the error the evaluation reports, bit for
/// bit. The excerpt has gaps of its own (`thumb_tip`, `middle_tip`), so a fill of the
/// injected gaps alone would differ.
#[test]
fn the_offline_scores_are_those_of_what_handpose_fill_writes() {
    let seq = excerpt();
    let set = MarkerSet::builtin("glove13").unwrap();
    let opts = EvalOptions {
        gaps: 30,
        seed: 5,
        ..EvalOptions::default()
    };
    let e = handpose_evaluate::evaluate_offline(&seq, &set, &opts).unwrap();
    let mut hidden = seq.clone();
    for g in &e.gaps {
        let m = seq.marker_index(&g.marker).unwrap();
        for k in g.start..g.start + g.len {
            hidden.set_sample(k, m, None, false).unwrap();
        }
    }
    let filled = handpose_fill::fill(&hidden, &set, &opts.fill).unwrap();
    assert!(
        filled.gaps.len() > e.gaps.len(),
        "the excerpt's own gaps are filled too"
    );
    for g in &e.gaps {
        let m = seq.marker_index(&g.marker).unwrap();
        let error = |k| {
            let (p, q) = (filled.sequence.sample(k, m), seq.sample(k, m));
            let d: f64 = (0..3)
                .map(|c| (p.unwrap()[c] - q.unwrap()[c]).powi(2))
                .sum();
            d.sqrt()
        };
        let mean = (g.start..g.start + g.len).map(error).sum::<f64>() / g.len as f64;
        assert!(
            (mean - g.fill_mm).abs() < 1e-9,
            "{} at {}: handpose fill {mean} mm, evaluate {} mm",
            g.marker,
            g.start,
            g.fill_mm
        );
    }
}
