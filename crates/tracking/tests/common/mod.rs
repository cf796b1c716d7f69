//! Shared helpers of the tests and examples: synthetic scenarios with ground truth and the
//! figures measured on them (identification accuracy, gap prediction error, angle error).
//! The examples include this file with `#[path]`.
#![allow(dead_code, clippy::needless_range_loop)]

/// Labeled samples per frame, and which marker-frames were hidden on purpose.
pub type GappedSamples = (Vec<Vec<Option<[f64; 3]>>>, Vec<Vec<bool>>);

use handpose_kinematics::glam::DVec3;
use handpose_kinematics::{Hand, HandModel, MarkerSet, Side, WristPose};
use handpose_synth::{Motion, SynthParams, Synthetic, generate, random_scales, subject};
use handpose_tracking::{MarkerStatus, PoseEstimate, TrackerParams, track_unlabeled};

/// A seeded synthetic subject (scaled average hand).
pub fn subject_model(seed: u64) -> HandModel {
    subject(
        &HandModel::average(Side::Right),
        &random_scales(seed, handpose_synth::DEFAULT_SCALE_RANGE),
    )
    .expect("subject")
}

/// Number of occlusion intervals giving about `fraction` of the marker-frames occluded
/// with the default 0.1–0.3 s durations.
pub fn occlusions_for(fraction: f64, frames: usize, markers: usize, rate_hz: f64) -> usize {
    let mean_len = (0.2 * rate_hz).max(1.0);
    ((fraction * frames as f64 * markers as f64) / mean_len).round() as usize
}

/// A synthetic recording at the SOMA stress level: about 5 % of markers occluded, up to
/// 3 ghost points per frame.
pub fn soma(set: &str, rate_hz: f64, seconds: f64, seed: u64, motion: Motion) -> Synthetic {
    let markerset = MarkerSet::builtin(set).expect("set");
    let frames = (seconds * rate_hz).round() as usize;
    let params = SynthParams {
        seed,
        frames,
        rate_hz,
        motion,
        noise_mm: 0.5,
        occlusions: occlusions_for(0.05, frames, markerset.markers.len(), rate_hz),
        ghosts: 3,
        ..SynthParams::default()
    };
    generate(&subject_model(seed), &markerset, &params).expect("generate")
}

/// Tracks a synthetic recording in unlabeled mode.
pub fn run_unlabeled(syn: &Synthetic, rate_hz: f64, config: &TrackerParams) -> Vec<PoseEstimate> {
    let first = syn.labeled.frame(0).to_vec();
    track_unlabeled(
        &syn.model,
        &syn.markerset,
        &first,
        &syn.unlabeled[1..],
        rate_hz,
        config,
    )
    .expect("track")
}

/// (correct, total) over the points of every frame after the first: the tracker's marker
/// for a point equals its true marker (ghost → no marker).
pub fn identification(syn: &Synthetic, est: &[PoseEstimate]) -> (usize, usize) {
    let mut correct = 0;
    let mut total = 0;
    let mut of_point = Vec::new();
    for k in 1..est.len() {
        let truth = &syn.unlabeled_truth[k];
        of_point.clear();
        of_point.resize(truth.len(), None);
        for (i, m) in est[k].markers.iter().enumerate() {
            if let Some(j) = m.point {
                of_point[j] = Some(i);
            }
        }
        for (j, t) in truth.iter().enumerate() {
            total += 1;
            if of_point[j] == *t {
                correct += 1;
            }
        }
    }
    (correct, total)
}

/// Fraction of occluded marker-frames.
pub fn occluded_fraction(syn: &Synthetic) -> f64 {
    let n: usize = syn.occluded.iter().map(|r| r.len()).sum();
    let o: usize = syn
        .occluded
        .iter()
        .map(|r| r.iter().filter(|&&b| b).count())
        .sum();
    o as f64 / n.max(1) as f64
}

/// Labeled samples of a recording with artificial gaps: every tip marker hidden for
/// `gap_frames` frames, every `period` frames, staggered by marker.
pub fn with_tip_gaps(syn: &Synthetic, gap_frames: usize, period: usize) -> GappedSamples {
    let set = &syn.markerset;
    let frames = syn.labeled.frame_count();
    let tips: Vec<usize> = handpose_kinematics::Digit::ALL
        .iter()
        .filter_map(|&d| set.tip_of(d))
        .collect();
    let mut hidden = vec![vec![false; set.markers.len()]; frames];
    for (n, &i) in tips.iter().enumerate() {
        let mut start = period / 2 + n * period / tips.len().max(1);
        while start + gap_frames + 1 < frames {
            for row in hidden.iter_mut().skip(start).take(gap_frames) {
                row[i] = true;
            }
            start += period;
        }
    }
    let samples = (0..frames)
        .map(|k| {
            syn.labeled
                .frame(k)
                .iter()
                .zip(&hidden[k])
                .map(|(s, &h)| if h { None } else { *s })
                .collect()
        })
        .collect();
    (samples, hidden)
}

/// Mean error (mm) over hidden marker-frames of the tracker's predicted positions against
/// the clean truth, and of the hand-frame hold baseline (the marker's last observed
/// position held fixed in the tracker's palm frame).
pub fn gap_errors(
    syn: &Synthetic,
    hidden: &[Vec<bool>],
    samples: &[Vec<Option<[f64; 3]>>],
    est: &[PoseEstimate],
) -> (f64, f64, usize) {
    let hand = Hand::new(syn.model.clone()).expect("hand");
    let n = syn.markerset.markers.len();
    let mut last_palm: Vec<Option<DVec3>> = vec![None; n];
    let (mut sum_p, mut sum_h, mut count) = (0.0, 0.0, 0usize);
    for (k, e) in est.iter().enumerate() {
        let w: &WristPose = &e.posture.wrist;
        for i in 0..n {
            match samples[k][i] {
                Some(p) => last_palm[i] = Some(hand.world_to_palm(w, DVec3::from_array(p))),
                None if hidden[k][i] => {
                    let truth = syn.clean[k][i];
                    let m = &e.markers[i];
                    if let (Some(p), Some(h)) = (m.position, last_palm[i]) {
                        assert_eq!(m.status, MarkerStatus::Predicted);
                        sum_p += (DVec3::from_array(p) - truth).length();
                        sum_h += (hand.palm_to_world(w, h) - truth).length();
                        count += 1;
                    }
                }
                None => {}
            }
        }
    }
    (
        sum_p / count.max(1) as f64,
        sum_h / count.max(1) as f64,
        count,
    )
}

/// Mean absolute joint-angle error over the 21 digit DOF, degrees (all frames), and the
/// mean wrist rotation error, degrees.
pub fn angle_errors(syn: &Synthetic, est: &[PoseEstimate]) -> (f64, f64) {
    let mut sum = 0.0;
    let mut count = 0usize;
    let mut wsum = 0.0;
    for (e, t) in est.iter().zip(&syn.truth) {
        let a = e.posture.to_dof();
        let b = t.to_dof();
        for k in 6..27 {
            if k == 9 {
                continue; // thumb MCP abduction: held at rest by design
            }
            sum += (a[k] - b[k]).abs().to_degrees();
            count += 1;
        }
        wsum += e
            .posture
            .wrist
            .rotation
            .angle_between(t.wrist.rotation)
            .to_degrees();
    }
    (sum / count.max(1) as f64, wsum / est.len().max(1) as f64)
}

/// A recording without occlusions or ghosts (0.5 mm noise).
pub fn clean_sequence(
    set: &str,
    rate_hz: f64,
    seconds: f64,
    seed: u64,
    motion: Motion,
) -> Synthetic {
    let markerset = MarkerSet::builtin(set).expect("set");
    let params = SynthParams {
        seed,
        frames: (seconds * rate_hz).round() as usize,
        rate_hz,
        motion,
        noise_mm: 0.5,
        ..SynthParams::default()
    };
    generate(&subject_model(seed), &markerset, &params).expect("generate")
}

/// Tracks labeled samples (frame `k` at `k / rate_hz`).
pub fn run_labeled_samples(
    syn: &Synthetic,
    samples: &[Vec<Option<[f64; 3]>>],
    rate_hz: f64,
    config: &TrackerParams,
) -> Vec<PoseEstimate> {
    let mut t =
        handpose_tracking::Tracker::new(syn.model.clone(), syn.markerset.clone(), config.clone())
            .expect("tracker");
    samples
        .iter()
        .enumerate()
        .map(|(k, s)| t.push_labeled(k as f64 / rate_hz, s).expect("push"))
        .collect()
}
