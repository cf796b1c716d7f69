//! [`ViewError`], what the viewer can refuse.

use handpose_io::IoError;
use handpose_kinematics::KinematicsError;

/// What [`html`](crate::html) can refuse. Messages are one line.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ViewError {
    /// The tables have no frames.
    #[error("the recording has no frames")]
    Empty,
    /// The joint and marker tables disagree on the number of frames.
    #[error("joints.csv has {joints} frames but markers.csv has {markers}")]
    FrameCount {
        /// Frames of the joint table.
        joints: usize,
        /// Frames of the marker table.
        markers: usize,
    },
    /// The joint table lacks a DOF column.
    #[error("joints.csv has no column {0:?}")]
    MissingDof(String),
    /// The rate is not a positive number.
    #[error("the frame rate {0} Hz is not a positive number")]
    BadRate(f64),
    /// A per-frame input has the wrong length.
    #[error("{what} has {given} frames, the recording {frames}")]
    Length {
        /// Which input.
        what: &'static str,
        /// Its length.
        given: usize,
        /// Frames of the recording.
        frames: usize,
    },
    /// An event lies outside the recording.
    #[error("event {kind} at frame {frame} is outside the {frames} frames")]
    EventFrame {
        /// The event's kind.
        kind: &'static str,
        /// Its frame.
        frame: usize,
        /// Frames of the recording.
        frames: usize,
    },
    /// The page's data could not be encoded.
    #[error("cannot encode the page's data: {0}")]
    Encode(String),
    /// The model is invalid.
    #[error("{0}")]
    Kinematics(#[from] KinematicsError),
    /// Writing the page failed (the message starts with the path).
    #[error("{0}")]
    Io(#[from] IoError),
}
