//! The tracking crate's error type.

use handpose_genetic::GaError;
use handpose_kinematics::KinematicsError;
use handpose_markers::SequenceError;

/// Everything that can go wrong while tracking. Every variant says where (frame, marker or
/// point) and what; a frame that fails leaves the tracker unchanged, so the caller may skip
/// it and push the next one.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TrackingError {
    /// A parameter is out of range.
    #[error("tracker parameter {name} must be {requirement}, got {value}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// Offending value (NaN when it is not a number).
        value: f64,
        /// What the value must be.
        requirement: &'static str,
    },
    /// The modGA parameters of the wrist search are invalid.
    #[error("tracker parameter wrist_ga: {0}")]
    WristGa(#[from] GaError),
    /// The hand model or marker set is unusable.
    #[error("model: {0}")]
    Model(#[from] KinematicsError),
    /// The marker set cannot be tracked (for example, fewer than two palm markers).
    #[error("marker set {set:?}: {why}")]
    MarkerSet {
        /// The set's name.
        set: String,
        /// What is wrong.
        why: String,
    },
    /// A labeled frame has a different number of samples than the marker set has markers.
    #[error("frame {frame}: {got} samples, expected one per marker of the set ({expected})")]
    SampleCount {
        /// 0-based frame index.
        frame: usize,
        /// Number of markers of the set.
        expected: usize,
        /// Number of samples given.
        got: usize,
    },
    /// A labeled sample has a NaN or infinite coordinate (unseen markers must be `None`).
    #[error("frame {frame}, marker {marker:?}: coordinate is not finite ({value})")]
    NonFiniteSample {
        /// 0-based frame index.
        frame: usize,
        /// Marker name.
        marker: String,
        /// The offending value.
        value: f64,
    },
    /// An unlabeled point has a NaN or infinite coordinate.
    #[error("frame {frame}, point {point}: coordinate is not finite ({value})")]
    NonFinitePoint {
        /// 0-based frame index.
        frame: usize,
        /// Index of the point in the frame.
        point: usize,
        /// The offending value.
        value: f64,
    },
    /// More points in one frame than the tracker accepts.
    #[error("frame {frame}: {got} points, at most {max} are accepted")]
    TooManyPoints {
        /// 0-based frame index.
        frame: usize,
        /// Number of points given.
        got: usize,
        /// The limit ([`crate::MAX_POINTS`]).
        max: usize,
    },
    /// A first frame without any observation (later empty frames are predicted).
    #[error("frame {frame}: the frame is empty (no marker observed)")]
    EmptyFrame {
        /// 0-based frame index.
        frame: usize,
    },
    /// A time stamp that is not finite.
    #[error("frame {frame}: time {time_s} s is not finite")]
    NonFiniteTime {
        /// 0-based frame index.
        frame: usize,
        /// The time given.
        time_s: f64,
    },
    /// A time stamp that does not increase.
    #[error("frame {frame}: time {time_s} s is not after the previous frame's {previous_s} s")]
    TimeNotIncreasing {
        /// 0-based frame index.
        frame: usize,
        /// The time given.
        time_s: f64,
        /// The previous frame's time.
        previous_s: f64,
    },
    /// The first frame was unlabeled: identities are only known from a labeled frame.
    #[error("frame 0: the first frame must be labeled (push_labeled), not unlabeled")]
    FirstFrameUnlabeled,
    /// The wrist cannot be fit in the first frame (too few palm markers to start from).
    #[error("frame {frame}: cannot fit the wrist: {why}")]
    NoWrist {
        /// 0-based frame index.
        frame: usize,
        /// What is missing.
        why: String,
    },
    /// No column of a sequence has the name of a marker of the set.
    #[error("the sequence has no marker of set {set:?} (its markers: {names})")]
    NoMatchingMarkers {
        /// The set's name.
        set: String,
        /// The sequence's marker names, comma separated.
        names: String,
    },
    /// A sampling rate that is not finite and positive.
    #[error("sampling rate must be finite and positive, got {0}")]
    BadRate(f64),
    /// A sequence error.
    #[error("sequence: {0}")]
    Sequence(#[from] SequenceError),
}
