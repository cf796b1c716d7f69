//! The tracker under faults (issue #14, item 3), each with its expected outcome:
//!
//! * the whole hand occluded for 0.1–3 s, then back: no hand marker is given a point while
//!   it is hidden, and after it reappears every point is given its own marker or none
//!   (never a wrong one), and the hand is re-acquired — on the real excerpt (and the full
//!   recording when `../shared/data` is present) with its 8 non-hand markers as
//!   distractors, and on synthetic data;
//! * a frame of [`MAX_POINTS`] points: the hand identified, in bounded time;
//! * NaN among the unlabeled points: a clear error naming the point, the tracker unchanged;
//! * duplicated points: each marker takes one of its copies, the other is a ghost;
//! * time stamps that repeat or go backwards: a clear error, the tracker unchanged;
//! * a labeled sample 1 m from the hand (a glitch): rejected, reported as
//!   [`Event::Rejected`], not fitted.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use handpose_calibration::{CalibrationParams, calibrate};

use handpose_kinematics::{Digit, HandModel, MarkerSet, Side};
use handpose_markers::MarkerSequence;
use handpose_synth::{Motion, SynthParams, generate};
use handpose_tracking::{
    Event, MAX_POINTS, MarkerStatus, PoseEstimate, Tracker, TrackerParams, TrackingError,
    WristSource,
};

fn excerpt() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/hand_embodiment/recording_excerpt.tsv")
}

fn full_recording() -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/hand_embodiment/recording.tsv");
    p.exists().then_some(p)
}

/// The model and marker set calibrated on the excerpt (default parameters), once.
fn calibrated() -> &'static (HandModel, MarkerSet) {
    static CAL: OnceLock<(HandModel, MarkerSet)> = OnceLock::new();
    CAL.get_or_init(|| {
        let seq = handpose_io::read_markers(&excerpt()).unwrap();
        calibrate_glove13(&seq)
    })
}

/// The right hand calibrated to `seq` with the built-in glove13 set and default parameters.
fn calibrate_glove13(seq: &MarkerSequence) -> (HandModel, MarkerSet) {
    let cal = calibrate(
        seq,
        &HandModel::average(Side::Right),
        &MarkerSet::builtin("glove13").unwrap(),
        &CalibrationParams::default().validate().unwrap(),
    )
    .unwrap();
    (cal.model, cal.markerset)
}

/// One unlabeled frame: the points and, per point, its true marker (`None`: a distractor).
struct Frame {
    time_s: f64,
    points: Vec<[f64; 3]>,
    truth: Vec<Option<usize>>,
}

/// A deterministic shuffle (SplitMix64 Fisher–Yates) of a frame's points.
fn shuffle(f: &mut Frame, seed: u64) {
    let mut s = seed;
    let mut next = || {
        s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = s;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    };
    for i in (1..f.points.len()).rev() {
        let j = (next() % (i as u64 + 1)) as usize;
        f.points.swap(i, j);
        f.truth.swap(i, j);
    }
}

/// The real recording's frames as unlabeled point sets: every sample of the frame (the
/// set's markers with their truth, the other columns as distractors), the set's markers
/// dropped in `hidden`, shuffled.
fn real_frames(
    seq: &MarkerSequence,
    set: &MarkerSet,
    hidden: std::ops::Range<usize>,
) -> Vec<Frame> {
    let marker_of: Vec<Option<usize>> = seq
        .names()
        .iter()
        .map(|n| set.markers.iter().position(|m| &m.name == n))
        .collect();
    (0..seq.frame_count())
        .map(|k| {
            let mut f = Frame {
                time_s: seq.time_s(k),
                points: Vec::new(),
                truth: Vec::new(),
            };
            for (c, s) in seq.frame(k).iter().enumerate() {
                let Some(p) = s else { continue };
                if marker_of[c].is_some() && hidden.contains(&k) {
                    continue;
                }
                f.points.push(*p);
                f.truth.push(marker_of[c]);
            }
            shuffle(&mut f, k as u64);
            f
        })
        .collect()
}

/// Frame 0 labeled in set order from the sequence.
fn first_labeled(seq: &MarkerSequence, set: &MarkerSet) -> Vec<Option<[f64; 3]>> {
    set.markers
        .iter()
        .map(|m| seq.marker_index(&m.name).and_then(|c| seq.sample(0, c)))
        .collect()
}

/// Per frame: (points given the wrong marker, hand points given no marker, hand points).
fn labels(est: &PoseEstimate, f: &Frame) -> (usize, usize, usize) {
    let mut of_point = vec![None; f.points.len()];
    for (i, m) in est.markers.iter().enumerate() {
        if let Some(j) = m.point {
            of_point[j] = Some(i);
        }
    }
    let mut wrong = 0;
    let mut unlabeled = 0;
    let mut hand = 0;
    for (got, truth) in of_point.iter().zip(&f.truth) {
        match (got, truth) {
            (Some(g), Some(t)) if g != t => wrong += 1,
            (Some(_), None) => wrong += 1,
            (None, Some(_)) => unlabeled += 1,
            _ => {}
        }
        hand += usize::from(truth.is_some());
    }
    (wrong, unlabeled, hand)
}

/// Tracks `frames` (frame 0 labeled); per frame the estimate.
fn track(
    model: &HandModel,
    set: &MarkerSet,
    first: &[Option<[f64; 3]>],
    frames: &[Frame],
) -> Vec<PoseEstimate> {
    let mut t = Tracker::new(model.clone(), set.clone(), TrackerParams::default()).unwrap();
    let mut out = vec![t.push_labeled(frames[0].time_s, first).unwrap()];
    for (k, f) in frames.iter().enumerate().skip(1) {
        out.push(
            t.push_unlabeled(f.time_s, &f.points)
                .unwrap_or_else(|e| panic!("frame {k}: {e}")),
        );
    }
    out
}

/// The occlusion outcome: while the hand is hidden none of its markers is observed; the
/// occlusion adds no wrong label to any frame (against `baseline`, the same frames with
/// the hand never hidden); from `settle` frames after the hand reappears every hand point
/// is labeled (as in the baseline). Returns the frames it took to label every hand point.
fn check_occlusion(
    est: &[PoseEstimate],
    baseline: &[PoseEstimate],
    frames: &[Frame],
    full: &[Frame],
    hidden: std::ops::Range<usize>,
    settle: usize,
    what: &str,
) -> usize {
    let mut reacquired = None;
    for k in 1..frames.len() {
        let (wrong, unlabeled, hand) = labels(&est[k], &frames[k]);
        let (base_wrong, base_unlabeled, _) = labels(&baseline[k], &full[k]);
        if hidden.contains(&k) {
            assert!(
                est[k]
                    .markers
                    .iter()
                    .all(|m| m.status != MarkerStatus::Observed),
                "{what}: frame {k}: a hand marker observed while the hand is hidden"
            );
        }
        assert!(
            wrong <= base_wrong,
            "{what}: frame {k}: {wrong} point(s) given a wrong marker (without the occlusion: {base_wrong})"
        );
        if k >= hidden.end {
            if reacquired.is_none() && unlabeled <= base_unlabeled && hand > 0 {
                reacquired = Some(k - hidden.end);
            }
            if k >= hidden.end + settle {
                assert!(
                    unlabeled <= base_unlabeled,
                    "{what}: frame {k}: {unlabeled} of {hand} hand points not labeled {} frames after the hand reappeared",
                    k - hidden.end
                );
            }
        }
    }
    reacquired.unwrap_or_else(|| panic!("{what}: never re-acquired"))
}

/// The real recording with the whole hand hidden for 0.1, 0.5, 1 and 3 s from each of
/// `starts`.
fn real_occlusions(seq: &MarkerSequence, starts: &[usize]) {
    let (model, set) = calibrated();
    let rate = seq.rate_hz();
    let first = first_labeled(seq, set);
    let full = real_frames(seq, set, 0..0);
    let baseline = track(model, set, &first, &full);
    for &start in starts {
        for secs in [0.1, 0.5, 1.0, 3.0] {
            let len = (secs * rate).round() as usize;
            let hidden = start..(start + len).min(seq.frame_count());
            let frames = real_frames(seq, set, hidden.clone());
            let est = track(model, set, &first, &frames);
            let what = format!("hand hidden {secs} s from frame {start}");
            let k = check_occlusion(&est, &baseline, &frames, &full, hidden, 2, &what);
            eprintln!("{what}: every hand point labeled again after {k} frame(s)");
        }
    }
}

#[test]
fn whole_hand_occluded_real_excerpt_reacquired_without_wrong_labels() {
    let seq = handpose_io::read_markers(&excerpt()).unwrap();
    real_occlusions(&seq, &[150, 400]);
}

/// The full 6000-frame recording (when `../shared/data` is present), hidden at six places.
#[test]
fn whole_hand_occluded_real_recording_reacquired_without_wrong_labels() {
    let Some(path) = full_recording() else {
        eprintln!("skipped: ../shared/data/hand_embodiment/recording.tsv is absent");
        return;
    };
    let seq = handpose_io::read_markers(&path).unwrap();
    real_occlusions(&seq, &[500, 1500, 2500, 3500, 4500, 5500]);
}

/// Synthetic grasping at 100 Hz with up to 3 ghosts per frame, every marker hidden for
/// 0.1–3 s: the same outcome.
#[test]
fn whole_hand_occluded_synthetic_reacquired_without_wrong_labels() {
    for (seed, secs) in [(1u64, 0.1), (2, 0.5), (3, 1.0), (4, 3.0)] {
        let set = MarkerSet::builtin("glove13").unwrap();
        let syn = generate(
            &HandModel::average(Side::Right),
            &set,
            &SynthParams {
                seed,
                frames: 800,
                rate_hz: 100.0,
                motion: Motion::Grasp,
                ghosts: 3,
                ..SynthParams::default()
            },
        )
        .unwrap();
        let hidden = 200..200 + (secs * 100.0_f64).round() as usize;
        let full: Vec<Frame> = (0..800)
            .map(|k| Frame {
                time_s: syn.labeled.time_s(k),
                points: syn.unlabeled[k].clone(),
                truth: syn.unlabeled_truth[k].clone(),
            })
            .collect();
        let frames: Vec<Frame> = full
            .iter()
            .enumerate()
            .map(|(k, f)| {
                let keep: Vec<usize> = (0..f.points.len())
                    .filter(|&j| !(hidden.contains(&k) && f.truth[j].is_some()))
                    .collect();
                Frame {
                    time_s: f.time_s,
                    points: keep.iter().map(|&j| f.points[j]).collect(),
                    truth: keep.iter().map(|&j| f.truth[j]).collect(),
                }
            })
            .collect();
        let first = syn.labeled.frame(0).to_vec();
        let baseline = track(&syn.model, &set, &first, &full);
        let est = track(&syn.model, &set, &first, &frames);
        let what = format!("synthetic seed {seed}, hand hidden {secs} s");
        let k = check_occlusion(&est, &baseline, &frames, &full, hidden, 2, &what);
        eprintln!("{what}: every hand point labeled again after {k} frame(s)");
    }
}

/// A synthetic glove13 recording at 100 Hz (no ghosts, no occlusions) and its tracker.
fn synthetic(frames: usize) -> (handpose_synth::Synthetic, Tracker) {
    synthetic_with(frames, Motion::Mixed, SynthParams::default().noise_mm)
}

/// [`synthetic`] with another motion and noise.
fn synthetic_with(
    frames: usize,
    motion: Motion,
    noise_mm: f64,
) -> (handpose_synth::Synthetic, Tracker) {
    let set = MarkerSet::builtin("glove13").unwrap();
    let syn = generate(
        &HandModel::average(Side::Right),
        &set,
        &SynthParams {
            seed: 7,
            frames,
            rate_hz: 100.0,
            motion,
            noise_mm,
            ..SynthParams::default()
        },
    )
    .unwrap();
    let t = Tracker::new(syn.model.clone(), set, TrackerParams::default()).unwrap();
    (syn, t)
}

/// Whether every point of frame `k` was given its true marker (ghosts: none).
fn all_correct(est: &PoseEstimate, points: &[[f64; 3]], truth: &[Option<usize>]) -> bool {
    let f = Frame {
        time_s: est.time_s,
        points: points.to_vec(),
        truth: truth.to_vec(),
    };
    let (wrong, unlabeled, _) = labels(est, &f);
    wrong == 0 && unlabeled == 0
}

/// A frame of exactly [`MAX_POINTS`] points — the hand's 13 among distractors spread over
/// a 4 m cube, none within 60 mm of a hand marker — is identified correctly, in well under
/// a second of tracking time per frame (opt-level 1).
#[test]
fn frame_of_max_points_is_identified() {
    let (syn, mut t) = synthetic(4);
    t.push_labeled(0.0, syn.labeled.frame(0)).unwrap();
    let mut s = 12345u64;
    let mut next = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    for k in 1..4 {
        let mut points = syn.unlabeled[k].clone();
        let mut truth = syn.unlabeled_truth[k].clone();
        while points.len() < MAX_POINTS {
            let p = [
                4000.0 * next() - 2000.0,
                4000.0 * next() - 2000.0,
                4000.0 * next() - 2000.0,
            ];
            let near = syn.clean[k].iter().any(|m| {
                (m.to_array().iter().zip(&p))
                    .map(|(a, b)| (a - b) * (a - b))
                    .sum::<f64>()
                    < 60.0 * 60.0
            });
            if !near {
                points.push(p);
                truth.push(None);
            }
        }
        let start = std::time::Instant::now();
        let est = t.push_unlabeled(syn.labeled.time_s(k), &points).unwrap();
        let took = start.elapsed();
        assert!(all_correct(&est, &points, &truth), "frame {k}");
        let ghosts = est
            .events
            .iter()
            .filter(|e| matches!(e, Event::GhostRejected { .. }))
            .count();
        assert_eq!(ghosts, MAX_POINTS - 13);
        assert!(took.as_secs_f64() < 1.0, "frame {k}: {took:?}");
    }
    let one_more = vec![[0.0; 3]; MAX_POINTS + 1];
    assert!(matches!(
        t.push_unlabeled(0.04, &one_more),
        Err(TrackingError::TooManyPoints { got, max, .. }) if got == MAX_POINTS + 1 && max == MAX_POINTS
    ));
}

/// A NaN among the unlabeled points is a clear error naming the point, and the frame is
/// not taken: the tracker then gives, bit for bit, what it gives without the bad frame.
#[test]
fn nan_among_unlabeled_points_is_an_error_and_changes_nothing() {
    let (syn, mut t) = synthetic(10);
    let mut reference = t.clone();
    t.push_labeled(0.0, syn.labeled.frame(0)).unwrap();
    reference.push_labeled(0.0, syn.labeled.frame(0)).unwrap();
    for k in 1..10 {
        let time = syn.labeled.time_s(k);
        if k == 5 {
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                let mut points = syn.unlabeled[k].clone();
                points.insert(3, [1.0, bad, 2.0]);
                let e = t.push_unlabeled(time, &points).unwrap_err();
                assert!(
                    matches!(
                        e,
                        TrackingError::NonFinitePoint {
                            frame: 5,
                            point: 3,
                            ..
                        }
                    ),
                    "{e}"
                );
                assert_eq!(e.to_string().lines().count(), 1, "one line: {e}");
                assert!(
                    e.to_string()
                        .starts_with("frame 5, point 3: coordinate is not finite"),
                    "{e}"
                );
            }
        }
        let a = t.push_unlabeled(time, &syn.unlabeled[k]).unwrap();
        let b = reference.push_unlabeled(time, &syn.unlabeled[k]).unwrap();
        assert_eq!(a, b, "frame {k}");
        assert!(all_correct(&a, &syn.unlabeled[k], &syn.unlabeled_truth[k]));
    }
}

/// Duplicated points (every point twice, exactly, or a copy 0.3 mm off as a split
/// reconstruction gives): each marker takes one copy, the other is rejected as a ghost,
/// and the posture is that of the frame without copies (exact copies: bit for bit).
#[test]
fn duplicated_points_give_one_marker_each() {
    for offset in [0.0, 0.3] {
        let (syn, mut t) = synthetic(30);
        let mut reference = t.clone();
        t.push_labeled(0.0, syn.labeled.frame(0)).unwrap();
        reference.push_labeled(0.0, syn.labeled.frame(0)).unwrap();
        for k in 1..30 {
            let time = syn.labeled.time_s(k);
            let n = syn.unlabeled[k].len();
            let mut points = syn.unlabeled[k].clone();
            points.extend(
                syn.unlabeled[k]
                    .iter()
                    .map(|p| [p[0] + offset, p[1], p[2] - offset]),
            );
            let est = t.push_unlabeled(time, &points).unwrap();
            let base = reference.push_unlabeled(time, &syn.unlabeled[k]).unwrap();
            for (i, m) in est.markers.iter().enumerate() {
                let j = m
                    .point
                    .unwrap_or_else(|| panic!("frame {k}: marker {i} took no point"));
                assert_eq!(
                    syn.unlabeled_truth[k][j % n],
                    Some(i),
                    "frame {k}: marker {i} took a copy of another marker's point"
                );
            }
            let ghosts = est
                .events
                .iter()
                .filter(|e| matches!(e, Event::GhostRejected { .. }))
                .count();
            assert_eq!(ghosts, n, "frame {k}");
            if offset == 0.0 {
                assert_eq!(est.posture, base.posture, "frame {k}");
            } else {
                let d = (est.posture.wrist.translation - base.posture.wrist.translation).length();
                assert!(
                    d < 1.0,
                    "frame {k}: wrist {d} mm from the frame without copies"
                );
            }
        }
    }
}

/// A time stamp that repeats or goes backwards is a clear error, labeled and unlabeled,
/// and changes nothing.
#[test]
fn repeated_or_backward_time_is_an_error_and_changes_nothing() {
    let (syn, mut t) = synthetic(6);
    let mut reference = t.clone();
    t.push_labeled(0.0, syn.labeled.frame(0)).unwrap();
    reference.push_labeled(0.0, syn.labeled.frame(0)).unwrap();
    for k in 1..6 {
        let time = syn.labeled.time_s(k);
        let prev = syn.labeled.time_s(k - 1);
        for bad in [prev, prev - 0.005, -1.0] {
            let e = t.push_unlabeled(bad, &syn.unlabeled[k]).unwrap_err();
            assert!(
                matches!(e, TrackingError::TimeNotIncreasing { frame, .. } if frame == k),
                "{e}"
            );
            assert!(
                e.to_string()
                    .contains(&format!("is not after the previous frame's {prev} s")),
                "{e}"
            );
            let e = t.push_labeled(bad, syn.labeled.frame(k)).unwrap_err();
            assert!(matches!(e, TrackingError::TimeNotIncreasing { .. }), "{e}");
        }
        assert_eq!(t.frames(), k);
        let a = t.push_unlabeled(time, &syn.unlabeled[k]).unwrap();
        let b = reference.push_unlabeled(time, &syn.unlabeled[k]).unwrap();
        assert_eq!(a, b, "frame {k}");
    }
}

/// A labeled sample 1 m from the hand (a glitch), on a tip, a link marker or a palm
/// marker, in the first frame or a later one: rejected ([`Event::Rejected`]), the marker
/// reported as not observed, and the posture that of the frame without the sample (the
/// glitch is not fitted). A sample 40 mm off is not a glitch: it is fitted (and a tip shows
/// as suspect).
#[test]
fn labeled_glitch_1m_away_is_rejected_and_not_fitted() {
    let (syn, t0) = synthetic(20);
    let set = syn.markerset.clone();
    let tip = set.tip_of(handpose_kinematics::Digit::Index).unwrap();
    let link = set
        .markers
        .iter()
        .position(|m| m.name == "ring_middle")
        .unwrap();
    let palm = set.palm_markers()[0];
    for (marker, frame) in [(tip, 10), (link, 10), (palm, 10), (tip, 0), (palm, 0)] {
        let mut t = t0.clone();
        let mut reference = t0.clone();
        for k in 0..20 {
            let time = syn.labeled.time_s(k);
            let clean = syn.labeled.frame(k).to_vec();
            if k != frame {
                let a = t.push_labeled(time, &clean).unwrap();
                let b = reference.push_labeled(time, &clean).unwrap();
                assert_eq!(a.posture, b.posture);
                continue;
            }
            let mut glitched = clean.clone();
            let mut p = clean[marker].unwrap();
            p[0] += 1000.0;
            glitched[marker] = Some(p);
            let mut without = clean.clone();
            without[marker] = None;
            let est = t.push_labeled(time, &glitched).unwrap();
            let base = reference.push_labeled(time, &without).unwrap();
            assert!(
                est.events.contains(&Event::Rejected { marker }),
                "frame {k}, marker {}: {:?}",
                set.markers[marker].name,
                est.events
            );
            let rejected = est
                .events
                .iter()
                .filter(|e| matches!(e, Event::Rejected { .. }))
                .count();
            assert_eq!(rejected, 1, "only the glitch is rejected");
            assert_ne!(est.markers[marker].status, MarkerStatus::Observed);
            assert_eq!(est.posture, base.posture, "the glitch is not fitted");
            assert_eq!(est.fit_error, base.fit_error);
        }
    }
    // 40 mm off: fitted, not rejected.
    let mut t = t0.clone();
    t.push_labeled(0.0, syn.labeled.frame(0)).unwrap();
    let mut off = syn.labeled.frame(1).to_vec();
    let mut p = off[tip].unwrap();
    p[1] += 40.0;
    off[tip] = Some(p);
    let est = t.push_labeled(syn.labeled.time_s(1), &off).unwrap();
    assert!(
        !est.events
            .iter()
            .any(|e| matches!(e, Event::Rejected { .. }))
    );
    assert_eq!(est.markers[tip].status, MarkerStatus::Observed);
    assert!(est.events.contains(&Event::Suspect { marker: tip }));
}

/// A digit sample that jumps 8 mm for one frame while the digit's other marker moves as
/// predicted (a reconstruction artefact) is reported as observed, marked
/// [`Event::Jumped`], and not fitted: the digit's angles stay within 1° of the run without
/// the jump. A sample that jumps and stays there is the marker: fitted from the next frame
/// on, with no event.
#[test]
fn labeled_one_frame_jump_is_not_fitted_and_a_step_is() {
    // The real recording's noise (its markers' palm-frame second differences have a median
    // of 0.2–0.3 mm).
    let (syn, t0) = synthetic_with(40, Motion::Grasp, 0.1);
    let set = syn.markerset.clone();
    let link = set
        .markers
        .iter()
        .position(|m| m.name == "ring_middle")
        .unwrap();
    let ring = handpose_kinematics::Digit::Ring.index();
    let shift = |s: Option<[f64; 3]>| s.map(|[x, y, z]| [x, y + 8.0, z]);
    // One frame (20) moved.
    let mut t = t0.clone();
    let mut reference = t0.clone();
    for k in 0..30 {
        let time = syn.labeled.time_s(k);
        let clean = syn.labeled.frame(k).to_vec();
        let mut input = clean.clone();
        if k == 20 {
            input[link] = shift(input[link]);
        }
        let est = t.push_labeled(time, &input).unwrap();
        let base = reference.push_labeled(time, &clean).unwrap();
        let jumped = est.events.contains(&Event::Jumped { marker: link });
        assert_eq!(jumped, k == 20, "frame {k}: {:?}", est.events);
        assert_eq!(est.markers[link].status, MarkerStatus::Observed);
        let (a, b) = (est.posture.digits[ring], base.posture.digits[ring]);
        for (x, y) in [
            (a.abd, b.abd),
            (a.flex[0], b.flex[0]),
            (a.flex[1], b.flex[1]),
        ] {
            assert!(
                (x - y).abs().to_degrees() < 1.0,
                "frame {k}: {a:?} against {b:?}"
            );
        }
    }
    // Every frame from 20 on moved: fitted from frame 21.
    let mut t = t0.clone();
    for k in 0..30 {
        let time = syn.labeled.time_s(k);
        let clean = syn.labeled.frame(k).to_vec();
        let mut input = clean.clone();
        if k >= 20 {
            input[link] = shift(input[link]);
        }
        let est = t.push_labeled(time, &input).unwrap();
        let jumped = est.events.iter().any(|e| matches!(e, Event::Jumped { .. }));
        assert_eq!(jumped, k == 20, "frame {k}: {:?}", est.events);
    }
}

/// A link marker's jump floor is scaled by its lever on the digit: a 3 mm one-frame jump of
/// `ring_middle` (a third of the way from the base joint to the tip marker) is not fitted,
/// while the same jump of `ring_tip` is within the tip's 4 mm floor and is fitted.
#[test]
fn labeled_link_marker_jump_floor_follows_its_lever() {
    let (syn, t0) = synthetic_with(40, Motion::Grasp, 0.1);
    let set = syn.markerset.clone();
    let index = |name: &str| set.markers.iter().position(|m| m.name == name).unwrap();
    for (name, held) in [("ring_middle", true), ("ring_tip", false)] {
        let i = index(name);
        let mut t = t0.clone();
        for k in 0..30 {
            let mut input = syn.labeled.frame(k).to_vec();
            if k == 20 {
                input[i] = input[i].map(|[x, y, z]| [x, y + 3.0, z]);
            }
            let est = t.push_labeled(syn.labeled.time_s(k), &input).unwrap();
            let jumped = est.events.contains(&Event::Jumped { marker: i });
            assert_eq!(
                jumped,
                held && k == 20,
                "{name} frame {k}: {:?}",
                est.events
            );
        }
    }
}

/// The whole hand hidden in labeled mode (every sample `None` after the first frame) is
/// not an error: the frames are predicted (markers predicted, then missing after
/// `max_prediction_s`), and tracking resumes when the hand is back.
#[test]
fn labeled_frames_with_the_hand_hidden_are_predicted() {
    let (syn, mut t) = synthetic(300);
    let n = syn.markerset.markers.len();
    for k in 0..300 {
        let time = syn.labeled.time_s(k);
        let hidden = (50..200).contains(&k);
        let samples = if hidden {
            vec![None; n]
        } else {
            syn.labeled.frame(k).to_vec()
        };
        let est = t.push_labeled(time, &samples).unwrap();
        if hidden {
            assert_eq!(est.wrist, WristSource::Predicted);
            let want = if time - syn.labeled.time_s(49) <= 1.0 {
                MarkerStatus::Predicted
            } else {
                MarkerStatus::Missing
            };
            assert!(est.markers.iter().all(|m| m.status == want), "frame {k}");
        } else {
            assert_eq!(est.wrist, WristSource::Rigid, "frame {k}");
            assert!(est.fit_error.unwrap() < 0.05, "frame {k}");
        }
    }
    // Unlabeled: an empty point set is a hidden hand too.
    let e = t.push_unlabeled(10.0, &[]).unwrap();
    assert_eq!(e.wrist, WristSource::Predicted);
}

/// Per marker, the point it took, through `map` (the index of that point in the
/// reference order).
fn taken(est: &PoseEstimate, map: &[usize]) -> Vec<Option<usize>> {
    est.markers
        .iter()
        .map(|m| m.point.map(|j| map[j]))
        .collect()
}

mod properties {
    use super::*;
    use proptest::prelude::*;

    /// A synthetic recording with occlusions and ghosts (100 Hz, 20 frames) per seed.
    fn recording(seed: u64) -> handpose_synth::Synthetic {
        generate(
            &HandModel::average(Side::Right),
            &MarkerSet::builtin("glove13").unwrap(),
            &SynthParams {
                seed,
                frames: 20,
                rate_hz: 100.0,
                motion: Motion::Mixed,
                occlusions: 6,
                ghosts: 2,
                ..SynthParams::default()
            },
        )
        .unwrap()
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

        /// Any order of a frame's points gives the same labels (and the same posture).
        #[test]
        fn point_order_does_not_change_labels(seed in 0u64..1000, shuffle_seed in any::<u64>()) {
            let syn = recording(seed);
            let new = || Tracker::new(syn.model.clone(), syn.markerset.clone(), TrackerParams::default()).unwrap();
            let (mut a, mut b) = (new(), new());
            a.push_labeled(0.0, syn.labeled.frame(0)).unwrap();
            b.push_labeled(0.0, syn.labeled.frame(0)).unwrap();
            for k in 1..20 {
                let t = syn.labeled.time_s(k);
                let n = syn.unlabeled[k].len();
                let mut f = Frame {
                    time_s: t,
                    points: syn.unlabeled[k].clone(),
                    truth: (0..n).map(Some).collect(),
                };
                shuffle(&mut f, shuffle_seed ^ k as u64);
                // truth[j] is now the original index of shuffled point j.
                let map: Vec<usize> = f.truth.iter().map(|t| t.unwrap()).collect();
                let ea = a.push_unlabeled(t, &syn.unlabeled[k]).unwrap();
                let eb = b.push_unlabeled(t, &f.points).unwrap();
                let identity: Vec<usize> = (0..n).collect();
                prop_assert_eq!(taken(&ea, &identity), taken(&eb, &map), "frame {}", k);
                prop_assert_eq!(ea.posture, eb.posture, "frame {}", k);
            }
        }

        /// A distractor far from the hand (0.5–2 m from every point of the frame) never
        /// changes a label: every marker takes the same point with and without it.
        #[test]
        fn far_distractor_does_not_change_labels(
            seed in 0u64..1000,
            dir in prop::array::uniform3(-1.0f64..1.0),
            dist in 500.0f64..2000.0,
        ) {
            let norm = (dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]).sqrt();
            prop_assume!(norm > 0.1);
            let syn = recording(seed);
            let new = || Tracker::new(syn.model.clone(), syn.markerset.clone(), TrackerParams::default()).unwrap();
            let (mut a, mut b) = (new(), new());
            a.push_labeled(0.0, syn.labeled.frame(0)).unwrap();
            b.push_labeled(0.0, syn.labeled.frame(0)).unwrap();
            for k in 1..20 {
                let t = syn.labeled.time_s(k);
                let pts = &syn.unlabeled[k];
                let n = pts.len();
                // From the frame's centroid, `dist` beyond its farthest point.
                let c = pts.iter().fold([0.0; 3], |s, p| [s[0] + p[0], s[1] + p[1], s[2] + p[2]]);
                let c = c.map(|v| v / n.max(1) as f64);
                let r = pts
                    .iter()
                    .map(|p| ((p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2) + (p[2] - c[2]).powi(2)).sqrt())
                    .fold(0.0, f64::max);
                let far = [0, 1, 2].map(|i| c[i] + dir[i] / norm * (r + dist));
                let mut with = pts.clone();
                with.insert(k % (n + 1), far);
                let at = k % (n + 1);
                // Map the indices of `with` back to those of `pts`.
                let map: Vec<usize> = (0..=n)
                    .map(|j| if j < at { j } else if j == at { usize::MAX } else { j - 1 })
                    .collect();
                let ea = a.push_unlabeled(t, pts).unwrap();
                let eb = b.push_unlabeled(t, &with).unwrap();
                let identity: Vec<usize> = (0..n).collect();
                prop_assert_eq!(taken(&ea, &identity), taken(&eb, &map), "frame {}", k);
                let ghost = Event::GhostRejected { point: at };
                prop_assert!(eb.events.contains(&ghost), "frame {}", k);
                prop_assert_eq!(ea.posture, eb.posture, "frame {}", k);
            }
        }
    }
}

/// A tip that flickers as it vanishes (the jump check holds two of its samples in the
/// 0.1 s before its last sighting) does not carry that last sighting's error into its gap:
/// on the full real recording `middle_tip` is held at 3118–3120, lies beyond the straight
/// finger's reach at 3121–3125 and is hidden 3126–3172; when it reappears at 3173 none of
/// the middle finger's angles jumps by more than 5° (with the last sighting's 16.8 mm
/// error carried into the gap the PIP jumped 10.3 → 21.3°, issue #10, session 14).
#[test]
fn a_tip_that_flickered_as_it_vanished_reappears_without_a_jump() {
    let Some(path) = full_recording() else {
        eprintln!("skipping: ../shared/data/hand_embodiment/recording.tsv not present");
        return;
    };
    let seq = handpose_io::read_markers(&path).unwrap();
    let (model, markerset) = calibrate_glove13(&seq);
    let config = TrackerParams {
        fit_link_markers: true,
        ..TrackerParams::default()
    };
    let est = handpose_tracking::track_labeled(&model, &markerset, &seq, &config).unwrap();
    let c = seq.marker_index("middle_tip").unwrap();
    assert!(seq.sample(3125, c).is_some() && seq.sample(3173, c).is_some());
    assert!((3126..=3172).all(|k| seq.sample(k, c).is_none()));
    let angles = |k: usize| {
        let a = est[k].posture.digit(Digit::Middle);
        [a.abd, a.flex[0], a.flex[1]].map(f64::to_degrees)
    };
    let (before, after) = (angles(3172), angles(3173));
    eprintln!("middle at 3172 {before:.1?}, at 3173 {after:.1?} (deg)");
    for j in 0..3 {
        assert!(
            (after[j] - before[j]).abs() <= 5.0,
            "{before:?} -> {after:?}"
        );
    }
}

/// A back-of-hand marker hidden on the real excerpt (labeled): with two of the three seen
/// the swing about their line is what the fingers must tell, and a digit's tip alone trades
/// it against its base flexion. The tip and link markers together do not (the wrist
/// search's link term). The finger joint angles in the gaps against the track without them.
#[test]
fn a_hidden_back_of_hand_marker_keeps_the_finger_angles() {
    let seq = handpose_io::read_markers(&excerpt()).unwrap();
    let (model, set) = calibrated();
    let config = TrackerParams::default();
    let full = handpose_tracking::track_labeled(model, set, &seq, &config).unwrap();
    let gaps = [
        ("hand_top", 100, 50),
        ("hand_left", 300, 40),
        ("hand_right", 550, 60),
    ];
    let mut gapped = seq.clone();
    for &(name, start, len) in &gaps {
        let c = seq.marker_index(name).unwrap();
        for k in start..start + len {
            gapped.set_sample(k, c, None, false).unwrap();
        }
    }
    let est = handpose_tracking::track_labeled(model, set, &gapped, &config).unwrap();
    let (mut sum, mut n, mut max) = (0.0, 0usize, 0.0f64);
    for &(name, start, len) in &gaps {
        let (s0, n0, m0) = (sum, n, max);
        for k in start..start + len {
            let (a, b) = (
                full[k].posture.to_dof_degrees(),
                est[k].posture.to_dof_degrees(),
            );
            for j in 6..27 {
                let d = (a[j] - b[j]).abs();
                sum += d;
                n += 1;
                max = max.max(d);
            }
        }
        eprintln!(
            "{name} {start}: mean {:.3}°, max {:.2}°",
            (sum - s0) / (n - n0) as f64,
            max.max(m0)
        );
    }
    let mean = sum / n as f64;
    eprintln!(
        "finger angles in the gaps: mean {mean:.3}°, max {max:.2}° from the track without them"
    );
    // Measured: 1.210° (2.719° without the link term, 1.711° with it unweighted; hand_top's
    // gap 3.02°, 5.24° before, its worst the middle PIP at the gap's end, 22.0°, 29.9°
    // before).
    assert!(mean < 1.5, "mean {mean}°, max {max}°");
}
