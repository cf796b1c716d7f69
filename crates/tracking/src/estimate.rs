//! What the tracker reports per frame.

use handpose_kinematics::Posture;

/// How a marker's reported position was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MarkerStatus {
    /// Seen in this frame: the position is the input point.
    Observed,
    /// Not seen: the position is the model's (forward kinematics of the estimated posture,
    /// plus the marker's last model offset).
    Predicted,
    /// Not seen, and nothing it moves with has been observed for longer than
    /// [`TrackerParams::max_prediction_s`](crate::TrackerParams::max_prediction_s) (or ever): no position is reported.
    Missing,
}

/// One marker of the set in one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MarkerEstimate {
    /// Observed, predicted or missing.
    pub status: MarkerStatus,
    /// Position in the world, mm (`None` when missing).
    pub position: Option<[f64; 3]>,
    /// Unlabeled input: the index of the input point identified as this marker.
    pub point: Option<usize>,
}

/// Where the wrist pose of a frame came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum WristSource {
    /// Closed-form rigid fit (Kabsch) to three or more palm markers.
    Rigid,
    /// Two palm markers and the middle fingertip in their plane, closed form.
    TwoMarkerPlane,
    /// Two palm markers and the modGA search of the alignment measure.
    Genetic,
    /// Too few palm markers: predicted from previous frames (constant velocity, damped).
    Predicted,
}

/// Identification events of a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Event {
    /// The marker was observed in the previous frame and is not in this one.
    Disappeared {
        /// Index of the marker in the set.
        marker: usize,
    },
    /// The marker was not observed in the previous frame and is in this one.
    Reappeared {
        /// Index of the marker in the set.
        marker: usize,
    },
    /// An input point (unlabeled mode) was given to no marker: another object, or noise.
    GhostRejected {
        /// Index of the point in the frame.
        point: usize,
    },
    /// The check of the identification against the model (unlabeled mode) changed the
    /// marker's point: a point taken from it because its digit's chain could not hold it
    /// (a swap or a stolen point), or a point given to it because it fits its digit's chain.
    Reidentified {
        /// Index of the marker in the set.
        marker: usize,
    },
    /// A labeled sample was rejected as a glitch: no posture of the hand puts it where it
    /// is, given the frame's other samples (see
    /// [`GLITCH_MARGIN_MM`](crate::GLITCH_MARGIN_MM)). It was not fitted; the marker is
    /// reported as not observed.
    Rejected {
        /// Index of the marker in the set.
        marker: usize,
    },
    /// A digit marker's sample jumped away from its digit's predicted motion for this frame
    /// while the digit's other markers moved as predicted (see
    /// [`JUMP_MM_AT_100HZ`](crate::JUMP_MM_AT_100HZ)): a reconstruction artefact. The
    /// marker is reported as observed; the digit was fitted to its predicted position.
    Jumped {
        /// Index of the marker in the set.
        marker: usize,
    },
    /// An observed tip is farther than [`SUSPECT_MM`](crate::SUSPECT_MM) from the digit
    /// fit to it (its part of the fit error `e(j)` is high): the observation, the
    /// identification or the model is in doubt in this frame.
    Suspect {
        /// Index of the marker in the set.
        marker: usize,
    },
}

/// The tracker's estimate for one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseEstimate {
    /// 0-based index of the frame among those pushed.
    pub frame: usize,
    /// The frame's time, s.
    pub time_s: f64,
    /// The 27-DOF posture.
    pub posture: Posture,
    /// Every marker of the set, in set order.
    pub markers: Vec<MarkerEstimate>,
    /// The paper's fit error `e(j) = Σ d_i / Σ L_i` over the digits whose tip was observed
    /// (`d_i`: model tip to observed tip, `L_i`: the digit's length); `None` when no tip was.
    pub fit_error: Option<f64>,
    /// Where the wrist pose came from.
    pub wrist: WristSource,
    /// Identification events.
    pub events: Vec<Event>,
}

impl PoseEstimate {
    /// Number of markers not observed in this frame (predicted or missing).
    pub fn unobserved_count(&self) -> usize {
        self.markers
            .iter()
            .filter(|m| m.status != MarkerStatus::Observed)
            .count()
    }
}
