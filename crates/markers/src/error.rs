//! [`SequenceError`], what building or reshaping a sequence can refuse.

/// Errors raised while building or reshaping a [`MarkerSequence`](crate::MarkerSequence).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SequenceError {
    /// The sampling rate is not a finite positive number.
    #[error("sampling rate must be finite and positive, got {0}")]
    BadRate(f64),
    /// A frame has a different number of samples than there are markers.
    #[error("frame {frame} has {got} samples, expected one per marker ({expected})")]
    FrameWidth {
        /// 0-based frame index.
        frame: usize,
        /// Number of markers.
        expected: usize,
        /// Number of samples given.
        got: usize,
    },
    /// A coordinate is NaN or infinite (missing samples must be `None`).
    #[error("frame {frame}, marker {marker:?}: coordinate is not finite ({value})")]
    NonFinite {
        /// 0-based frame index.
        frame: usize,
        /// Marker name.
        marker: String,
        /// The offending value.
        value: f64,
    },
    /// Two markers share a name.
    #[error("marker name {0:?} appears more than once")]
    DuplicateName(String),
    /// A marker name is empty.
    #[error("marker {0} has an empty name")]
    EmptyName(usize),
    /// A marker name was asked for that the sequence does not have.
    #[error("no marker named {0:?}")]
    UnknownMarker(String),
    /// A frame range reaches past the end of the sequence.
    #[error("frame range {start}..{end} is outside 0..{frames}")]
    BadRange {
        /// Start of the requested range.
        start: usize,
        /// End of the requested range.
        end: usize,
        /// Number of frames in the sequence.
        frames: usize,
    },
    /// A decimation step of zero.
    #[error("decimation step must be at least 1")]
    ZeroStep,
    /// A (frame, marker) index outside the sequence.
    #[error(
        "sample (frame {frame}, marker {marker}) is outside {frames} frames x {markers} markers"
    )]
    BadIndex {
        /// Requested 0-based frame.
        frame: usize,
        /// Requested 0-based marker.
        marker: usize,
        /// Number of frames in the sequence.
        frames: usize,
        /// Number of markers in the sequence.
        markers: usize,
    },
    /// A list of per-sample flags whose length does not match the samples.
    #[error("{got} computed flags given for {expected} samples")]
    FlagCount {
        /// Number of samples.
        expected: usize,
        /// Number of flags given.
        got: usize,
    },
}
