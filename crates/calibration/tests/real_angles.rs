//! Issue #10, item 4: joint angles that behave on the real glove recording, tracked with
//! the calibrated model and the default options. Counted over the digit DOF the markers
//! drive (not `thumb_mcp_abd`, which the inverse kinematics holds at 0, nor the coupled
//! DIP / thumb IP): frames in runs of ten or more frames at one exact value while both of
//! the digit's markers are observed; one-frame spikes (a step above 5° and back above 5°);
//! jumps above 5° in the frame one of the digit's markers reappears.
//!
//! Measured on the full recording (the same checks on `track`'s `joints.csv` before this
//! change: see docs/results.md; after: the bounds below). The target (none of each) is
//! not met: the ring finger's MCP still sits at its 90° limit in one grasp (3688–3706; the
//! middle's and most of the ring's went with the base slide of session 13), the ring's
//! abduction at +20° in 596–613, and the thumb's CMC at its limits in two runs (a flexed finger's abduction no longer walks to ±20°: the
//! tracker holds it by the anatomy, docs/model.md), and the spike left (ring PIP at 2378)
//! follows `ring_middle` riding a second reconstruction 3 mm off for five frames (2374–2378)
//! while `ring_tip` steps 7 mm at 2377, which no one-frame check can tell from a step; the
//! reappearance jump left is the ring's at 3170 (excerpt 170) after 0.42 s with the ring
//! and middle tips hidden together: the ring's two markers both reconstructed 5–6 mm off
//! their tracks for three to four frames as the tip comes back (docs/results.md, session
//! 12). The middle's at 3173 went in session 14: its tip flickered before it vanished and
//! the regression's error at that last sighting, carried into the gap, had put the hidden
//! tip 10 mm off.
//!
//! The offline checks count the same on the track of `handpose track --offline` (the gaps
//! filled from both sides, the samples the fill's reading moved fitted where it moved them,
//! a settling reappearance's first samples read where the gap's extended fill puts them),
//! a reappearance's jump counted in its frame or the [`SETTLE`] frames after it: offline the
//! fill meets the reappearing sample, so the step shows where the reconstruction settles.

use std::path::Path;

mod common;

use handpose_kinematics::Digit;
use handpose_markers::MarkerSequence;
use handpose_tracking::{PoseEstimate, TrackerParams, track_labeled};

/// The counts of the causal track ([`track_labeled`]) of the recording at `path`, as
/// [`count`] gives them.
fn checks(path: &Path) -> (usize, usize, usize, usize) {
    let seq = handpose_io::read_markers(path).unwrap();
    let cal = common::calibrate_glove13(&seq);
    let est = track_labeled(&cal.model, &cal.markerset, &seq, &TrackerParams::default()).unwrap();
    eprintln!(
        "{} (causal), reappearances with {SETTLE} frames of settling:",
        path.display()
    );
    count(&seq, &est, SETTLE);
    eprintln!("{} (causal):", path.display());
    count(&seq, &est, 0)
}

/// The counts of the offline track of the recording at `path`, as `handpose track
/// --offline` tracks it: the gaps filled from both sides and the samples the fill's reading
/// moved fitted where it moved them ([`handpose_fill::fill_for_tracking`]), the filled file
/// tracked labeled. Seen and reappearing are the recording's own samples.
fn offline_checks(path: &Path) -> (usize, usize, usize, usize) {
    let seq = handpose_io::read_markers(path).unwrap();
    let cal = common::calibrate_glove13(&seq);
    let input = handpose_fill::fill_for_tracking(
        &seq,
        &cal.markerset,
        &handpose_fill::FillParams::with_model(&cal.model, &cal.markerset).unwrap(),
        false,
        None,
    )
    .unwrap();
    eprintln!(
        "{} (offline): {} samples filled, {} corrected",
        path.display(),
        input.filled.filled_samples(),
        input.corrected.len()
    );
    let est = track_labeled(
        &cal.model,
        &cal.markerset,
        &input.sequence,
        &TrackerParams::default(),
    )
    .unwrap();
    count(&seq, &est, SETTLE)
}

/// The frames after a reappearance that the offline check counts a jump in too: the offline
/// fill meets a reappearing sample at the gap's end, so a reappearing marker reconstructed
/// off its track moves the jump to the frame where the reconstruction settles (the ring's
/// at 3170 to 3174, four frames later).
const SETTLE: usize = 5;

/// (stuck frames, spikes, reappearance jumps, reappearances with a jump) of the estimates
/// `est` of `seq`'s frames: a jump is counted per DOF, a reappearance once per digit and
/// frame however many of its DOF jump, a jump being a step above 5° in the frame a marker
/// reappears or in the `settle` frames after it.
fn count(
    seq: &MarkerSequence,
    est: &[PoseEstimate],
    settle: usize,
) -> (usize, usize, usize, usize) {
    let n = est.len();
    let seen = |d: Digit, k: usize| {
        ["tip", "middle"].iter().all(|s| {
            seq.marker_index(&format!("{}_{s}", d.name()))
                .is_some_and(|c| seq.sample(k, c).is_some())
        })
    };
    let (mut stuck, mut spikes, mut jumps) = (0, 0, 0);
    let mut events = std::collections::BTreeSet::new();
    for d in Digit::ALL {
        // abduction, base flexion, middle flexion (thumb: CMC abduction, CMC flexion, MCP).
        for j in 0..3 {
            let v: Vec<f64> = est
                .iter()
                .map(|e| {
                    let a = e.posture.digit(d);
                    [a.abd, a.flex[0], a.flex[1]][j].to_degrees()
                })
                .collect();
            let mut run = 1;
            for k in 1..=n {
                if k < n && v[k] == v[k - 1] && seen(d, k) {
                    run += 1;
                    continue;
                }
                if run >= 10 {
                    stuck += run;
                    eprintln!("stuck {d:?} {j} frames {}..{k} at {:.4}", k - run, v[k - 1]);
                }
                run = 1;
            }
            for k in 1..n.saturating_sub(1) {
                let (a, b) = (v[k] - v[k - 1], v[k + 1] - v[k]);
                if a.abs() > 5.0 && b.abs() > 5.0 && a * b < 0.0 {
                    spikes += 1;
                    eprintln!(
                        "spike {d:?} {j} frame {k}: {:.2} {:.2} {:.2}",
                        v[k - 1],
                        v[k],
                        v[k + 1]
                    );
                }
            }
            for s in ["tip", "middle"] {
                let Some(c) = seq.marker_index(&format!("{}_{s}", d.name())) else {
                    continue;
                };
                for k in 1..n {
                    if seq.sample(k, c).is_none() || seq.sample(k - 1, c).is_some() {
                        continue;
                    }
                    // The largest step in the reappearance's frame and the `settle` after it.
                    let step = |f: usize| (v[f] - v[f - 1]).abs();
                    let Some(f) = (k..(k + settle + 1).min(n))
                        .max_by(|&a, &b| step(a).total_cmp(&step(b)))
                        .filter(|&f| step(f) > 5.0)
                    else {
                        continue;
                    };
                    jumps += 1;
                    events.insert((d.index(), k));
                    eprintln!(
                        "jump {d:?} {j} {s} frame {k} (at {f}): {:.2} -> {:.2}",
                        v[f - 1],
                        v[f]
                    );
                }
            }
        }
    }
    eprintln!(
        "stuck frames {stuck}, spikes {spikes}, reappearance jumps {jumps} (in {} reappearances)",
        events.len()
    );
    (stuck, spikes, jumps, events.len())
}

#[test]
fn the_full_recording_angles_behave() {
    let Some(path) = common::full_recording() else {
        return;
    };
    let (stuck, spikes, jumps, events) = checks(&path);
    assert!(stuck <= STUCK_BOUND, "{stuck}");
    assert!(spikes <= SPIKE_BOUND, "{spikes}");
    assert!(jumps <= JUMP_BOUND, "{jumps}");
    assert!(events <= JUMP_EVENT_BOUND, "{events}");
}

#[test]
fn the_full_recording_offline_angles_behave() {
    let Some(path) = common::full_recording() else {
        return;
    };
    let (stuck, spikes, jumps, events) = offline_checks(&path);
    assert!(stuck <= OFFLINE_STUCK_BOUND, "{stuck}");
    assert!(spikes <= OFFLINE_SPIKE_BOUND, "{spikes}");
    assert_eq!(jumps, OFFLINE_JUMP_BOUND, "{jumps}");
    assert_eq!(events, OFFLINE_JUMP_EVENT_BOUND, "{events}");
}

#[test]
fn the_excerpt_offline_angles_behave() {
    let (stuck, spikes, jumps, events) = offline_checks(&common::real_excerpt());
    assert_eq!(
        (stuck, spikes, jumps, events),
        (0, 0, 0, 0),
        "stuck, spikes, jumps, reappearances with a jump"
    );
}

#[test]
fn the_excerpt_angles_behave() {
    let (stuck, spikes, jumps, events) = checks(&common::real_excerpt());
    assert_eq!(stuck, EXCERPT_STUCK_BOUND, "{stuck}");
    assert_eq!(spikes, EXCERPT_SPIKE_BOUND, "{spikes}");
    assert!(jumps <= EXCERPT_JUMP_BOUND, "{jumps}");
    assert!(events <= EXCERPT_JUMP_EVENT_BOUND, "{events}");
}

// Regression bounds: the measured counts (printed by the tests) plus 10 % (session 13: the
// measured counts themselves).
// Measured (session 15, the ring's MCP abduction limit widened to the subject's range of
// motion by calibration, 20 → 24.3°, where its frames are fitted beyond 20° at the ring's
// usual residual): full recording 48, 1, 2 in 1 reappearance (the ring's run at +20° in
// 596–613 gone); excerpt 0, 0, 3 in 1 (before: 65, 1, 2 in 1 and 0, 0, 3 in 1).
// Measured (session 14, a regression's last-sighting error not carried into the gap of a
// marker that jumped twice in the 0.1 s before it vanished): full recording 65, 1, 2 in 1
// reappearance; excerpt 0, 0, 3 in 1 (before: 65, 1, 2 in 2 and 0, 0, 2 in 1 — the middle's
// jump at 3173 gone, the ring's at 3170, its markers reconstructed off their tracks as the
// tip comes back, now in three DOF of the excerpt against a better-predicted gap: one DOF
// more than before).
// Measured (session 13, the middle and ring MCPs sliding with their flexion, `base_slide_mm`
// fitted by calibration): full recording 65, 1, 2; excerpt 0, 0, 2 (before: 144, 1, 2 and
// 24, 0, 2).
// Measured (session 12, a digit sample's jump judged against its own path too, not only the
// digit's predicted motion): full recording 144, 1, 2; excerpt 24, 0, 2 (before: 144, 3, 2).
// Measured (session 11, a link marker's jump floor scaled by its lever on the digit):
// full recording 145, 3, 2; excerpt 24, 0, 2 (with the warm-started digit fit of session 11
// too, the merged tree: 144, 3, 2; excerpt 24, 0, 2).
// Measured (session 10, a step's innovation clipped at the jump limit in the running rms of
// the jump check): full recording 145, 5, 2; excerpt 24, 0, 2. Measured (session 10, the
// thumb's CMC abduction limit 40 → 50°): full recording 145, 7, 2; excerpt 24, 0, 2.
// Measured (session 9, with a digit sample that jumps for one frame not fitted by the
// tracker, `crates/tracking/src/jump.rs`): full recording 184, 7, 2; excerpt 24, 0, 2.
// Measured (session 9, a finger's MCP centre held within 1.5 mm along its flexion axis by
// each chain fit): full recording 184, 23, 2; excerpt 24, 2, 2. Measured (session 8, the flexed finger's abduction prior in the tracker and a finger's MCP
// centre from the frames within the chain's reach, together): full recording 187, 23, 2;
// excerpt 24, 2, 3 (each alone: 177, 24, 2 / 23, 2, 3 and 325, 26, 2 / 45, 2, 2; before
// both: 381, 26, 3 and 67, 2, 2). Before: full recording 509, 27, 2 (before the thumb's
// frame prior: 1073, 27, 2; before the fingers' PIP lower limit came from the data: 1656,
// 26, 2); excerpt 70, 4, 3 (before: 70, 4, 4; 340, 3, 4).
const STUCK_BOUND: usize = 48;
const SPIKE_BOUND: usize = 1;
const JUMP_BOUND: usize = 2;
const EXCERPT_STUCK_BOUND: usize = 0;
const EXCERPT_SPIKE_BOUND: usize = 0;
const EXCERPT_JUMP_BOUND: usize = 3;
const JUMP_EVENT_BOUND: usize = 1;
const EXCERPT_JUMP_EVENT_BOUND: usize = 1;
// The offline track (session 16, the despike's step back judged against the velocity inside
// the run too): full recording 48, 1, 0 in 0 — the spike at 2378 back, as the causal track
// has it: the despike had paired `ring_middle`'s one-frame step at 2372 with a smooth frame
// (2378) against the flicker after it and moved 2372-2377 by 3.1 mm, two of them off their
// track; `ring_tip`'s 8.5 mm step at 2377 stays (the samples after it are the right ones), so
// no step-and-back reading takes it; excerpt 0, 0, 0 in 0.
// Measured (session 16, a settling reappearance's first samples replaced by the gap's fill
// extended over them, `handpose_fill::settle`): full recording 48, 0, 0 in 0 (the ring tip's
// first three samples at 3170, 8.7-9.5 mm off, replaced); excerpt 0, 0, 0 in 0.
// Measured (session 16, `track --offline` fitting the fill's despiked reading):
// full recording 48, 0, 1 in 1 (the spike at 2378 gone; the ring's reappearance at 3170 in
// the frame where its tip's reconstruction settles, 3174, the fill having met the
// reappearing sample; its 3171 steps, MCP -6.9 and PIP +7.9°, gone with `ring_middle`'s
// second reconstruction at 3170-3173 moved back); excerpt 0, 0, 0 in 0. Before (the filled
// file tracked with the samples as recorded): 48, 1, 2 in 1 and 0, 0, 2 in 1 (ring 171).
const OFFLINE_STUCK_BOUND: usize = 48;
const OFFLINE_SPIKE_BOUND: usize = 1;
const OFFLINE_JUMP_BOUND: usize = 0;
const OFFLINE_JUMP_EVENT_BOUND: usize = 0;

/// The real glove's ring and little MCP centres lie 14–25 mm from the average hand's layout
/// (docs/model.md, "Zero posture"): no finger's abduction zero is the anatomical one there;
/// each says why.
#[test]
fn the_excerpt_keeps_the_open_hand_abduction_zero() {
    let seq = handpose_io::read_markers(&common::real_excerpt()).unwrap();
    let cal = common::calibrate_glove13(&seq);
    assert!(cal.zero(Digit::Thumb).is_none());
    for d in [Digit::Index, Digit::Middle, Digit::Ring, Digit::Little] {
        let z = cal.zero(d).expect("a placed finger reports its zero");
        eprintln!("{d:?}: {}", z.reason);
        assert!(!z.anatomical, "{d:?}: {}", z.reason);
        assert!(!z.reason.is_empty());
    }
}
