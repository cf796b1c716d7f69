//! Whole synthetic recordings: truth, clean and noisy markers, occlusions, ghost points.

use std::collections::BTreeMap;
use std::f64::consts::TAU;
use std::ops::Range;

use handpose_kinematics::glam::{DQuat, DVec3};
use handpose_kinematics::{Attachment, Hand, HandModel, Interval, MarkerSet, Posture, WristPose};
use handpose_markers::MarkerSequence;
use rand_chacha::ChaCha8Rng;

use crate::SynthError;
use crate::motion::{Motion, MotionVariation, motion_posture};
use crate::rng::{Gauss, Stream, index, shuffle_pair, stream, uniform};

/// Largest accepted frame count.
pub const MAX_FRAMES: usize = 10_000_000;
/// Largest accepted number of occlusion intervals.
pub const MAX_OCCLUSIONS: usize = 100_000;
/// Largest accepted number of ghost points per frame.
pub const MAX_GHOSTS: usize = 1000;
/// Largest accepted noise standard deviation, mm.
pub const MAX_NOISE_MM: f64 = 100.0;
/// Accepted sampling rates, Hz.
pub const RATE_RANGE_HZ: (f64, f64) = (1.0, 10_000.0);
/// Largest accepted `frames × (markers + ghosts)`: bounds the memory of one recording
/// (about 100 bytes per point over all outputs).
pub const MAX_POINTS: usize = 100_000_000;
/// Ghost points lie in a box of this half-width (mm) around the wrist.
pub const GHOST_BOX_MM: f64 = 200.0;
/// Largest accepted wrist-start coordinate, mm.
const MAX_COORD_MM: f64 = 1e6;
/// A tip marker is this many times as likely as another marker to be occluded.
const TIP_OCCLUSION_WEIGHT: usize = 3;
/// Attempts to place one occlusion interval apart from the marker's others.
const PLACEMENT_ATTEMPTS: usize = 20;

/// Parameters of a synthetic recording. Check them with [`SynthParams::validate`]
/// ([`generate`] does).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SynthParams {
    /// Seed of every random stream (motion variation, noise, occlusions, ghosts, shuffling).
    pub seed: u64,
    /// Number of frames, 1..=[`MAX_FRAMES`].
    pub frames: usize,
    /// Sampling rate, Hz, in [`RATE_RANGE_HZ`]. Frame `k` is at `k / rate_hz` seconds.
    pub rate_hz: f64,
    /// The motion.
    pub motion: Motion,
    /// Standard deviation of the i.i.d. Gaussian noise per coordinate, mm, in [0, [`MAX_NOISE_MM`]].
    pub noise_mm: f64,
    /// Number of occlusion intervals, at most [`MAX_OCCLUSIONS`].
    pub occlusions: usize,
    /// Range of an occlusion's duration, s: finite, `0 < min <= max`.
    pub occlusion_s: Interval,
    /// Largest number of ghost points per frame, at most [`MAX_GHOSTS`].
    pub ghosts: usize,
    /// The wrist pose at t = 0 (finite, unit rotation).
    pub wrist_start: WristPose,
}

impl Default for SynthParams {
    /// Seed 0, 100 frames at 10 Hz of [`Motion::Grasp`], 0.5 mm noise, no occlusions
    /// (durations 0.1–0.3 s when asked for), no ghosts, the wrist 400 mm along +z of the
    /// camera origin with the identity rotation.
    fn default() -> Self {
        SynthParams {
            seed: 0,
            frames: 100,
            rate_hz: 10.0,
            motion: Motion::Grasp,
            noise_mm: 0.5,
            occlusions: 0,
            occlusion_s: Interval::new(0.1, 0.3),
            ghosts: 0,
            wrist_start: WristPose {
                translation: DVec3::new(0.0, 0.0, 400.0),
                rotation: DQuat::IDENTITY,
            },
        }
    }
}

impl SynthParams {
    /// Checks every number; the error names the first offending value.
    pub fn validate(&self) -> Result<(), SynthError> {
        if !(1..=MAX_FRAMES).contains(&self.frames) {
            return Err(SynthError::Frames {
                value: self.frames,
                max: MAX_FRAMES,
            });
        }
        let (rlo, rhi) = RATE_RANGE_HZ;
        if !(self.rate_hz.is_finite() && self.rate_hz >= rlo && self.rate_hz <= rhi) {
            return Err(SynthError::Rate(self.rate_hz));
        }
        if !(self.noise_mm.is_finite() && self.noise_mm >= 0.0 && self.noise_mm <= MAX_NOISE_MM) {
            return Err(SynthError::Noise(self.noise_mm));
        }
        if self.occlusions > MAX_OCCLUSIONS {
            return Err(SynthError::Occlusions {
                value: self.occlusions,
                max: MAX_OCCLUSIONS,
            });
        }
        let (lo, hi) = (self.occlusion_s.min, self.occlusion_s.max);
        if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && lo <= hi) {
            return Err(SynthError::OcclusionDuration { lo, hi });
        }
        if self.ghosts > MAX_GHOSTS {
            return Err(SynthError::Ghosts {
                value: self.ghosts,
                max: MAX_GHOSTS,
            });
        }
        let w = &self.wrist_start;
        let t = w.translation;
        let q = w.rotation;
        if !(t.is_finite()
            && t.abs().max_element() <= MAX_COORD_MM
            && q.is_finite()
            && (q.length() - 1.0).abs() <= 1e-6)
        {
            return Err(SynthError::WristStart {
                translation: t.to_array(),
                rotation: q.to_array(),
            });
        }
        Ok(())
    }

    /// Time of a frame, s.
    pub fn time_s(&self, frame: usize) -> f64 {
        frame as f64 / self.rate_hz
    }
}

/// One occlusion interval: a marker missing over a range of frames.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Occlusion {
    /// The marker's index in the marker set.
    pub marker: usize,
    /// The frames in which it is missing (never frame 0 nor the last frame).
    pub frames: Range<usize>,
}

/// A synthetic recording with its ground truth.
#[derive(Debug, Clone, PartialEq)]
pub struct Synthetic {
    /// The subject (the scaled model the markers were made with).
    pub model: HandModel,
    /// The marker set.
    pub markerset: MarkerSet,
    /// The true posture (27 DOF) of every frame.
    pub truth: Vec<Posture>,
    /// Noise-free marker positions per frame, in marker-set order, mm.
    pub clean: Vec<Vec<DVec3>>,
    /// The labeled recording: marker-set names, the rate, noisy positions, `None` inside
    /// occlusion intervals.
    pub labeled: MarkerSequence,
    /// Per frame, per marker: whether it is occluded.
    pub occluded: Vec<Vec<bool>>,
    /// The occlusion intervals, by marker then start frame. Intervals of one marker are
    /// separated by at least one visible frame, so each is one gap of `labeled`.
    pub occlusion_intervals: Vec<Occlusion>,
    /// Per frame: the visible noisy markers and the ghost points, shuffled; frame 0 lists
    /// every marker in marker-set order and no ghost (labels are trusted in the first frame).
    pub unlabeled: Vec<Vec<[f64; 3]>>,
    /// Per frame, per point of `unlabeled`: the marker index, or `None` for a ghost.
    pub unlabeled_truth: Vec<Vec<Option<usize>>>,
    /// The motion variation the truth was sampled with ([`MotionVariation::from_seed`] of the seed).
    pub variation: MotionVariation,
}

/// Generates a recording of `model` wearing `markerset` (see the crate docs).
///
/// Fails on invalid parameters, an invalid or empty marker set, an invalid model, or a
/// recording larger than [`MAX_POINTS`] points.
pub fn generate(
    model: &HandModel,
    markerset: &MarkerSet,
    params: &SynthParams,
) -> Result<Synthetic, SynthError> {
    params.validate()?;
    markerset.validate()?;
    let n_markers = markerset.markers.len();
    if n_markers == 0 {
        return Err(SynthError::EmptyMarkerSet(markerset.name.clone()));
    }
    let per_frame = n_markers + params.ghosts;
    if params
        .frames
        .checked_mul(per_frame)
        .is_none_or(|p| p > MAX_POINTS)
    {
        return Err(SynthError::TooLarge {
            frames: params.frames,
            per_frame,
            max: MAX_POINTS,
        });
    }
    let hand = Hand::new(model.clone())?;
    let variation = MotionVariation::from_seed(params.seed);
    let frames = params.frames;

    let truth: Vec<Posture> = (0..frames)
        .map(|k| {
            let t = params.time_s(k);
            motion_posture(&hand, params.motion, t, &params.wrist_start, &variation)
        })
        .collect();
    let clean: Vec<Vec<DVec3>> = truth.iter().map(|p| hand.markers(p, markerset)).collect();

    let mut gauss = Gauss::new(stream(params.seed, Stream::Noise));
    let noisy: Vec<Vec<DVec3>> = clean
        .iter()
        .map(|frame| {
            frame
                .iter()
                .map(|&p| {
                    let n = DVec3::new(gauss.next(), gauss.next(), gauss.next());
                    p + n * params.noise_mm
                })
                .collect()
        })
        .collect();

    let occlusion_intervals = place_occlusions(markerset, params);
    let mut occluded = vec![vec![false; n_markers]; frames];
    for o in &occlusion_intervals {
        for row in &mut occluded[o.frames.clone()] {
            row[o.marker] = true;
        }
    }

    let mut samples = Vec::with_capacity(frames * n_markers);
    for (pts, occ) in noisy.iter().zip(&occluded) {
        for (p, &o) in pts.iter().zip(occ) {
            samples.push((!o).then(|| p.to_array()));
        }
    }
    let names = markerset.markers.iter().map(|m| m.name.clone()).collect();
    let labeled = MarkerSequence::from_samples(names, params.rate_hz, samples)?;

    let (unlabeled, unlabeled_truth) = unlabeled_frames(params, &truth, &noisy, &occluded);

    Ok(Synthetic {
        model: hand.model().clone(),
        markerset: markerset.clone(),
        truth,
        clean,
        labeled,
        occluded,
        occlusion_intervals,
        unlabeled,
        unlabeled_truth,
        variation,
    })
}

/// Random occlusion intervals: a marker (tips [`TIP_OCCLUSION_WEIGHT`] times as likely), a
/// start in `1..frames-1`, a duration uniform in `occlusion_s` (at least one frame), clipped
/// so that the first and last frames stay complete. An interval that would touch another of
/// the same marker is drawn again, up to [`PLACEMENT_ATTEMPTS`] times, then dropped.
fn place_occlusions(set: &MarkerSet, params: &SynthParams) -> Vec<Occlusion> {
    let frames = params.frames;
    if frames < 3 || params.occlusions == 0 {
        return Vec::new();
    }
    let weights: Vec<usize> = set
        .markers
        .iter()
        .map(|m| match m.attach {
            Attachment::Tip(_) => TIP_OCCLUSION_WEIGHT,
            _ => 1,
        })
        .collect();
    let total: usize = weights.iter().sum();
    let mut rng = stream(params.seed, Stream::Occlusion);
    let mut placed: Vec<BTreeMap<usize, usize>> = vec![BTreeMap::new(); weights.len()];
    let (lo, hi) = (params.occlusion_s.min, params.occlusion_s.max);
    for _ in 0..params.occlusions {
        for _ in 0..PLACEMENT_ATTEMPTS {
            let marker = pick_weighted(&mut rng, &weights, total);
            let dur_s = uniform(&mut rng, lo, hi);
            let len = (dur_s * params.rate_hz).round().clamp(1.0, frames as f64) as usize;
            let start = 1 + index(&mut rng, frames - 2);
            let end = (start + len).min(frames - 1);
            let map = &mut placed[marker];
            let before_ok = map
                .range(..=start)
                .next_back()
                .is_none_or(|(_, &e)| e < start);
            let after_ok = map.range(start..).next().is_none_or(|(&s, _)| end < s);
            if before_ok && after_ok {
                map.insert(start, end);
                break;
            }
        }
    }
    placed
        .into_iter()
        .enumerate()
        .flat_map(|(marker, map)| {
            map.into_iter().map(move |(s, e)| Occlusion {
                marker,
                frames: s..e,
            })
        })
        .collect()
}

fn pick_weighted(rng: &mut ChaCha8Rng, weights: &[usize], total: usize) -> usize {
    let mut r = index(rng, total);
    for (i, &w) in weights.iter().enumerate() {
        if r < w {
            return i;
        }
        r -= w;
    }
    weights.len() - 1
}

/// A slowly moving distractor (a marker on the arm or on a nearby object).
struct Distractor {
    centre: DVec3,
    amplitude: DVec3,
    period_s: DVec3,
    phase: DVec3,
}

impl Distractor {
    fn random(rng: &mut ChaCha8Rng, around: DVec3) -> Distractor {
        let mut v = |lo: f64, hi: f64| {
            DVec3::new(
                uniform(rng, lo, hi),
                uniform(rng, lo, hi),
                uniform(rng, lo, hi),
            )
        };
        Distractor {
            centre: around + v(-GHOST_BOX_MM, GHOST_BOX_MM),
            amplitude: v(5.0, 20.0),
            period_s: v(6.0, 20.0),
            phase: v(0.0, TAU),
        }
    }

    fn at(&self, t: f64) -> DVec3 {
        let s = |i: usize| (TAU * t / self.period_s[i] + self.phase[i]).sin();
        self.centre + self.amplitude * DVec3::new(s(0), s(1), s(2))
    }
}

type Unlabeled = (Vec<Vec<[f64; 3]>>, Vec<Vec<Option<usize>>>);

/// The unlabeled point sets. Of `ghosts`, `ghosts / 3` are persistent distractors (visible
/// in every frame after the first, moving slowly about a fixed place near the start of the
/// wrist, with the recording's noise); each frame adds `0..=ghosts - ghosts / 3` points
/// uniform in a box of half-width [`GHOST_BOX_MM`] around the current wrist.
fn unlabeled_frames(
    params: &SynthParams,
    truth: &[Posture],
    noisy: &[Vec<DVec3>],
    occluded: &[Vec<bool>],
) -> Unlabeled {
    let mut ghost_rng = stream(params.seed, Stream::Ghosts);
    let mut ghost_noise = Gauss::new(stream(params.seed, Stream::GhostNoise));
    let mut shuffle_rng = stream(params.seed, Stream::Shuffle);
    let persistent = params.ghosts / 3;
    let transient_max = params.ghosts - persistent;
    let distractors: Vec<Distractor> = (0..persistent)
        .map(|_| Distractor::random(&mut ghost_rng, params.wrist_start.translation))
        .collect();

    let mut points = Vec::with_capacity(noisy.len());
    let mut labels = Vec::with_capacity(noisy.len());
    for (k, (pts, occ)) in noisy.iter().zip(occluded).enumerate() {
        if k == 0 {
            points.push(pts.iter().map(|p| p.to_array()).collect());
            labels.push((0..pts.len()).map(Some).collect());
            continue;
        }
        let mut p: Vec<[f64; 3]> = Vec::with_capacity(pts.len() + params.ghosts);
        let mut l: Vec<Option<usize>> = Vec::with_capacity(pts.len() + params.ghosts);
        for (i, (q, &o)) in pts.iter().zip(occ).enumerate() {
            if !o {
                p.push(q.to_array());
                l.push(Some(i));
            }
        }
        let t = params.time_s(k);
        for d in &distractors {
            let n = DVec3::new(ghost_noise.next(), ghost_noise.next(), ghost_noise.next());
            p.push((d.at(t) + n * params.noise_mm).to_array());
            l.push(None);
        }
        let wrist = truth[k].wrist.translation;
        for _ in 0..index(&mut ghost_rng, transient_max + 1) {
            let b = GHOST_BOX_MM;
            let off = DVec3::new(
                uniform(&mut ghost_rng, -b, b),
                uniform(&mut ghost_rng, -b, b),
                uniform(&mut ghost_rng, -b, b),
            );
            p.push((wrist + off).to_array());
            l.push(None);
        }
        shuffle_pair(&mut shuffle_rng, &mut p, &mut l);
        points.push(p);
        labels.push(l);
    }
    (points, labels)
}
