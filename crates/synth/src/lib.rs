//! Synthetic hand subjects and marker sequences with ground truth, seeded and deterministic.
//!
//! This crate is the engine of `handpose synth` and the test bench of calibration and
//! tracking: it makes recordings whose every number is known.
//!
//! * Subjects: [`random_scales`] draws plausible per-digit scale factors (a common
//!   hand-size factor times per-digit and per-segment factors), [`subject`] applies them
//!   to a base [`HandModel`].
//! * Motions: [`motion_posture`] gives the 27-DOF [`Posture`] of a [`Motion`] (grasp,
//!   single fingers, abduction, wrist, mixed) at any time, smooth in continuous time, inside
//!   the joint limits less [`LIMIT_MARGIN_DEG`], with the last joint of each digit coupled.
//!   [`MotionVariation`] varies periods, amplitudes and phases per subject.
//! * Recordings: [`generate`] samples a motion at [`SynthParams::rate_hz`] and returns a
//!   [`Synthetic`]: the truth, clean marker positions, a labeled [`MarkerSequence`] with
//!   Gaussian noise and occlusion gaps, and an unlabeled version (shuffled points per frame
//!   with ghost points, and the true identity of each point).
//!
//! Determinism: the same inputs give the same bits. The seed is split into independent
//! ChaCha8 streams (motion variation, noise, occlusions, ghosts, shuffling), so changing the
//! ghost count, say, does not change the noise. Frame 0 is always complete and, in the
//! unlabeled version, lists the markers in marker-set order without ghosts (trackers trust
//! the labels of the first frame); the last frame is complete too.
//!
//! Units: millimetres, radians, seconds.
//!
//! # Example
//!
//! ```
//! use handpose_kinematics::{HandModel, MarkerSet, Side};
//! use handpose_synth::{DEFAULT_SCALE_RANGE, Motion, SynthParams, generate, random_scales, subject};
//!
//! let model = subject(&HandModel::average(Side::Right), &random_scales(7, DEFAULT_SCALE_RANGE))?;
//! let set = MarkerSet::builtin("lien7")?;
//! let params = SynthParams { seed: 7, frames: 50, motion: Motion::Grasp, occlusions: 3, ghosts: 4, ..SynthParams::default() };
//! let rec = generate(&model, &set, &params)?;
//!
//! assert_eq!(rec.truth.len(), 50);
//! assert_eq!(rec.labeled.frame_count(), 50);
//! assert!(rec.labeled.frame(0).iter().all(|s| s.is_some()));
//! // Every unlabeled point is a visible marker or a ghost.
//! let seen = rec.unlabeled_truth[10].iter().filter(|l| l.is_some()).count();
//! assert_eq!(seen, rec.occluded[10].iter().filter(|&&o| !o).count());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![deny(missing_docs)]

mod generate;
mod ghosts;
mod motion;
mod rng;
mod scales;

pub use generate::{
    GHOST_BOX_MM, MAX_FRAMES, MAX_GHOSTS, MAX_NOISE_MM, MAX_OCCLUSIONS, MAX_POINTS, Occlusion,
    RATE_RANGE_HZ, SynthParams, Synthetic, generate,
};
pub use motion::{LIMIT_MARGIN_DEG, Motion, MotionVariation, motion_posture};
pub use scales::{
    DEFAULT_SCALE_RANGE, REALISTIC_SD_DIGIT, REALISTIC_SD_HAND, REALISTIC_SD_RATIO, random_scales,
    realistic_scales, subject,
};

use handpose_kinematics::KinematicsError;
#[cfg(doc)]
use handpose_kinematics::{HandModel, Posture};
#[cfg(doc)]
use handpose_markers::MarkerSequence;
use handpose_markers::SequenceError;

/// Errors of the synthesis.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SynthError {
    /// A frame count of zero or above the limit.
    #[error("frames must be in [1, {max}], got {value}")]
    Frames {
        /// The count given.
        value: usize,
        /// The largest accepted count.
        max: usize,
    },
    /// A sampling rate that is not finite or outside [`RATE_RANGE_HZ`].
    #[error("rate must be finite in [1, 10000] Hz, got {0}")]
    Rate(f64),
    /// A noise level that is not finite, negative or above [`MAX_NOISE_MM`].
    #[error("noise must be finite in [0, 100] mm, got {0}")]
    Noise(f64),
    /// Too many occlusion intervals.
    #[error("occlusions must be at most {max}, got {value}")]
    Occlusions {
        /// The count given.
        value: usize,
        /// The largest accepted count.
        max: usize,
    },
    /// An occlusion duration range that is not finite or not `0 < lo <= hi`.
    #[error("occlusion durations must be finite with 0 < lo <= hi, got ({lo}, {hi}) s")]
    OcclusionDuration {
        /// Lower end given.
        lo: f64,
        /// Upper end given.
        hi: f64,
    },
    /// Too many ghost points per frame.
    #[error("ghosts must be at most {max} per frame, got {value}")]
    Ghosts {
        /// The count given.
        value: usize,
        /// The largest accepted count.
        max: usize,
    },
    /// A wrist start pose that is not finite, too far away, or not a unit rotation.
    #[error(
        "wrist start must be finite, within 1e6 mm, with a unit rotation; got translation {translation:?}, rotation {rotation:?}"
    )]
    WristStart {
        /// The translation given.
        translation: [f64; 3],
        /// The rotation given (x, y, z, w).
        rotation: [f64; 4],
    },
    /// A marker set without markers.
    #[error("marker set {0:?} has no markers")]
    EmptyMarkerSet(String),
    /// A recording larger than [`MAX_POINTS`] points.
    #[error("{frames} frames of {per_frame} points each exceed the limit of {max} points")]
    TooLarge {
        /// Frames asked for.
        frames: usize,
        /// Markers plus ghosts per frame.
        per_frame: usize,
        /// The limit.
        max: usize,
    },
    /// The model or marker set is invalid.
    #[error(transparent)]
    Kinematics(#[from] KinematicsError),
    /// The labeled sequence could not be built.
    #[error(transparent)]
    Sequence(#[from] SequenceError),
}
