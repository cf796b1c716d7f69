//! The crate's error type.

use handpose_genetic::GaError;
use handpose_kinematics::KinematicsError;

/// Everything that can make [`crate::calibrate`] (or [`crate::DigitProblem::new`]) refuse
/// its input. Messages are lowercase and name what was wrong and where: marker names, frame
/// numbers and counts, parameter values.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CalibrationError {
    /// The sequence has no frames.
    #[error("the calibration sequence is empty (0 frames)")]
    EmptySequence,
    /// The sequence's sampling rate is not a finite positive number.
    #[error("the calibration sequence's rate must be finite and positive, got {0} Hz")]
    BadRate(f64),
    /// A sample has a NaN or infinite coordinate.
    #[error("frame {frame}, marker {marker:?}: coordinate is not finite ({value})")]
    NonFinite {
        /// 0-based frame index.
        frame: usize,
        /// Marker name.
        marker: String,
        /// The offending value.
        value: f64,
    },
    /// The marker set has fewer than two palm markers, so no palm frame can be placed.
    #[error(
        "marker set {set:?} has {count} palm marker(s); at least 2 are needed to place the palm frame"
    )]
    TooFewPalmMarkersInSet {
        /// The set's name.
        set: String,
        /// Its palm markers.
        count: usize,
    },
    /// The sequence has too few of the set's palm markers as columns.
    #[error(
        "the sequence has {found} of the {needed} palm markers of set {set:?} needed to place the palm frame ({markers}); its columns are: {columns}"
    )]
    NoPalmMarkers {
        /// The set's name.
        set: String,
        /// The palm markers of the set.
        markers: String,
        /// How many of them the sequence has.
        found: usize,
        /// How many are needed.
        needed: usize,
        /// The sequence's column names (truncated).
        columns: String,
    },
    /// With two palm markers the middle fingertip is the third point (paper §4.1), and both
    /// palm markers must lie in the middle finger's flexion plane.
    #[error(
        "two-marker palm frame: {why} (markers {a:?}, {b:?} of set {set:?}; the middle fingertip is the third point)"
    )]
    TwoMarkerFrame {
        /// The set's name.
        set: String,
        /// First palm marker.
        a: String,
        /// Second palm marker.
        b: String,
        /// What is wrong.
        why: String,
    },
    /// No frame shows enough palm markers (and, with two palm markers, the middle fingertip).
    #[error(
        "no frame of {frames} places the palm frame: {needed} (palm markers {markers} visible in {palm_frames} frame(s))"
    )]
    NoPalmFrames {
        /// Frames in the sequence.
        frames: usize,
        /// What a frame needs.
        needed: String,
        /// The palm markers.
        markers: String,
        /// Frames where the palm markers themselves were visible.
        palm_frames: usize,
    },
    /// A calibration parameter is out of range.
    #[error("calibration parameter {name} must be {requirement}, got {value}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// Offending value.
        value: f64,
        /// What it must be.
        requirement: &'static str,
    },
    /// The marker set does not have the digit's tip marker (for [`crate::DigitProblem::new`]).
    #[error("marker set {set:?} has no tip marker for the {digit}")]
    NoTipMarker {
        /// The set's name.
        set: String,
        /// The digit.
        digit: &'static str,
    },
    /// The start model or the marker set is invalid.
    #[error("model: {0}")]
    Model(#[from] KinematicsError),
    /// The optimiser refused its parameters.
    #[error("optimiser: {0}")]
    Optimiser(#[from] GaError),
}
