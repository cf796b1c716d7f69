//! Streaming hand tracking through occlusion, after C.-C. Lien's scalable hand posture
//! analysis system (§4, "The Dynamic Analysis of the Hand Postures"): wrist fitting,
//! finger inverse kinematics, identification of anonymous markers by path coherence and
//! assignment, and prediction of occluded fingers from the temporal differences of the
//! fitted models.
//!
//! # Overview
//!
//! A [`Tracker`] is made from a (calibrated) [`HandModel`](handpose_kinematics::HandModel),
//! a [`MarkerSet`](handpose_kinematics::MarkerSet) and a [`TrackerParams`]. Push frames in
//! time order; each gives a [`PoseEstimate`]: the 27-DOF posture, every marker of the set
//! with its [`MarkerStatus`] (observed, predicted, missing), the paper's fit error `e(j)`,
//! the [`WristSource`] and identification [`Event`]s.
//!
//! * [`Tracker::push_labeled`]: samples in marker-set order (`None` = not seen).
//! * [`Tracker::push_unlabeled`]: an anonymous point set that may hold points of other
//!   objects. Labels are trusted in the first frame only (which must be labeled).
//! * [`track_labeled`], [`track_unlabeled`]: whole sequences.
//!
//! Each frame runs:
//!
//! 1. **Prediction** in the hand frame: the wrist pose at constant (smoothed, damped)
//!    translational and angular velocity; each digit's angles by the paper's temporal
//!    difference `θ^{k+1} ≈ θ^k + (θ^k − θ^{k−1})`, generalised to a smoothed angle
//!    velocity ([`TrackerParams::velocity_smoothing_s`]) that decays while the digit is
//!    hidden ([`TrackerParams::damping`]), clamped to the joint limits, easing toward the
//!    rest posture over long gaps ([`TrackerParams::rest_time_constant_s`]). A marker's
//!    predicted position is the forward kinematics of the predicted posture plus the
//!    marker's *model offset* (its last palm-frame residual, smoothed): a hidden marker is
//!    held in the hand frame and moved with its predicted digit.
//! 2. **Identification** (unlabeled frames, paper §4.2): the cost of giving point `j` to
//!    marker `i` is `|p_j − p̂_i| + coherence_scale_mm · Ψ(p_i^{k−1}, p_i^k, p_j)` — the
//!    distance to the predicted position plus the path coherence ([`path_coherence`], eq. 6)
//!    of the marker's last two estimated positions continued to the point. `p̂_i` is the
//!    hand-frame prediction above, except for a marker seen in the last frame when the frame
//!    interval is short ([`TrackerParams::world_track_max_interval_s`]): then its own
//!    world track (last position plus smoothed velocity), because the palm frame fit to a
//!    small marker cluster jitters more than a marker moves between two frames at 100 Hz.
//!    Pairs above
//!    [`TrackerParams::gate_mm`] are forbidden. [`Assignment::Optimal`] solves the one-to-one
//!    assignment ([`assign`]) in which a point left over costs
//!    [`TrackerParams::ghost_cost_mm`], a marker seen in the last frame that gets no point
//!    costs the same, and a marker already hidden [`TrackerParams::hidden_cost_mm`];
//!    [`Assignment::Greedy`] is the paper's mapping `M` with the same acceptance. With
//!    [`TrackerParams::second_pass`], the wrist is re-fit to the identified palm markers and
//!    the hidden markers re-predicted in that frame before a second assignment. Points given
//!    to no marker are reported as [`Event::GhostRejected`].
//!    When every palm marker was hidden in the last frame (the hand lost), the palm is
//!    first searched for by its shape among the points (`reacquire` module,
//!    [`SHAPE_TOLERANCE_MM`]) and the identification made in the palm frame found; until
//!    it is found, markers hidden in the last frame take no point (issue #14: a hand hidden
//!    for seconds comes back far from its prediction).
//! 3. **Verification** of the identification against the model (`verify` module): a digit
//!    whose chain cannot hold its points at all (chain residual above [`STUCK_MM`]: the link
//!    marker far from where the tip's IK puts it) gives up the point farther from the
//!    hand-frame model; a reappearing marker whose chain residual exceeds
//!    [`CONSISTENT_MM`] gives its point to a hidden marker of another digit whose chain
//!    holds it clearly better (or drops it above [`DROP_MM`]); a hidden marker of a digit with
//!    another marker seen takes a point no marker took, within [`REACQUIRE_GATE_MM`] of its
//!    prediction, when its chain holds it within [`CONSISTENT_MM`]. Each change is an
//!    [`Event::Reidentified`]. A digit whose markers all kept their points from the last
//!    frame, each within [`SETTLED_MM`] of where the predicted posture puts it, is not in
//!    doubt: its chain residual (a tip IK) is not computed.
//!    Labeled frames instead drop glitches: a sample farther from most of the frame's
//!    samples than any posture allows ([`GLITCH_MARGIN_MM`]) is not fitted and reported as
//!    [`Event::Rejected`].
//! 4. **Wrist fit** (§4.1): Kabsch ([`fit_rigid`](handpose_kinematics::fit_rigid)) with three
//!    or more palm markers ([`WristSource::Rigid`]); with two, the modGA search of the
//!    alignment measure ([`wrist`] module docs) seeded by the closed form
//!    [`fit_two_markers_and_plane`](handpose_kinematics::fit_two_markers_and_plane) (middle
//!    tip seen) and by the prediction ([`WristSource::Genetic`]; or the closed form alone
//!    with [`WristSearch::ClosedForm`]: [`WristSource::TwoMarkerPlane`]); with fewer, the
//!    prediction ([`WristSource::Predicted`]), translated to a single seen palm marker.
//! 5. **Digits**: a seen tip is solved by the closed-form inverse kinematics
//!    ([`TrackerParams::mode`]) started from the prediction. A digit whose tip is hidden
//!    but a link marker seen is fit by a damped Gauss–Newton over its three angles (abd,
//!    base, middle; the last joint coupled) to the seen markers, with a prior of
//!    [`PARTIAL_PRIOR_MM`] mm/rad toward the prediction for what they do not determine.
//!    With [`TrackerParams::fit_link_markers`] (the default), a digit whose tip *and* link
//!    markers are seen is re-fit to all of them by least squares in every such frame (no
//!    threshold on their disagreement: one made the posture switch between the two fits,
//!    issue #10): this is what exposes a tip given the wrong point (its effect on
//!    identification is measured in docs/results.md, "Architecture (issue 15)"). Near
//!    a straight digit the tip IK has two solutions (the tip distance first rises with the
//!    middle joint); both are solved and the one that fits the link markers and the
//!    prediction best is kept. A digit with nothing seen keeps its prediction. Which of a
//!    digit's angles were determined is tracked: only those update their velocity.
//!
//! 6. **Hidden digit markers** (`occlusion` module): each is predicted in the palm frame
//!    from three sources — the model (the digit fit to its seen markers, plus the marker's
//!    offset), the marker's own palm-frame path (last position plus damped velocity), and
//!    an online ridge regression of this subject's digit markers on those seen in the
//!    frame (`subject` module), corrected by the regression's error at the marker's last
//!    sighting (fading with the `occlusion` module's time constant). The corrected
//!    regression carries the prediction whenever
//!    it exists (it beat every blend on the real recording); before it has learned enough,
//!    the sources are blended by inverse variance, each variance growing with the gap and
//!    scaled by how right the source was at past reappearances. A digit whose tip is
//!    hidden is re-fit to its seen markers and these predictions, which are the reported
//!    positions.
//! 7. **Markers, fit error, events**: every marker's estimate, `e(j)`, and an
//!    [`Event::Suspect`] per observed tip farther than [`SUSPECT_MM`] from its digit's fit;
//!    then the **state update** (tracks, offsets, velocities, the subject model).
//!
//! What is measured: on seeded synthetic sequences with ground truth
//! (`examples/identification.rs`; `tests/accuracy.rs` asserts the identification at 100 Hz
//! and 10 Hz and the prediction through gaps against the hand-frame hold, each with its
//! bound written in the test); on the real recording with injected gaps
//! (`examples/real_gaps.rs`, and `handpose evaluate`). The figures, with their commands, are
//! in docs/results.md; the speed in docs/benchmarks.md.
//!
//! Units: millimetres, radians, seconds. Determinism: the output depends only on the
//! input and [`TrackerParams::seed`] (bit for bit, on any thread); a [`Tracker`] is `Send`.
//!
//! # Example
//!
//! ```
//! use handpose_kinematics::{Hand, HandModel, MarkerSet, Side, WristPose};
//! use handpose_tracking::{MarkerStatus, Tracker, TrackerParams, WristSource};
//!
//! let model = HandModel::average(Side::Right);
//! let set = MarkerSet::builtin("glove13")?;
//! let hand = Hand::new(model.clone())?;
//! let mut tracker = Tracker::new(model, set.clone(), TrackerParams::default())?;
//!
//! // Two frames of a hand at rest moving along x; the index tip (marker 5) hides in the second.
//! for (k, x) in [0.0, 2.0].into_iter().enumerate() {
//!     let mut posture = hand.rest_posture(WristPose::default());
//!     posture.wrist.translation.x = x;
//!     let mut samples: Vec<Option<[f64; 3]>> = hand
//!         .markers(&posture, &set)
//!         .iter()
//!         .map(|p| Some(p.to_array()))
//!         .collect();
//!     if k == 1 {
//!         samples[5] = None;
//!     }
//!     let est = tracker.push_labeled(k as f64 * 0.01, &samples)?;
//!     assert_eq!(est.wrist, WristSource::Rigid);
//!     assert!(est.fit_error.unwrap() < 1e-6);
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! # References
//!
//! C.-C. Lien, "A scalable model-based hand posture analysis system" (§4, §5b);
//! I. K. Sethi & R. Jain, "Finding trajectories of feature points in a monocular image
//! sequence", IEEE PAMI 9(1), 1987 (path coherence); C. L. Huang & C. H. Wu, Pattern
//! Recognition 25(5), 1992; H. W. Kuhn 1955 and J. Munkres 1957 (assignment);
//! Z. Michalewicz, *Genetic Algorithms + Data Structures = Evolution Programs* (modGA).
#![deny(missing_docs)]

pub mod assign;
mod coherence;
mod compiled;
mod config;
mod digit;
mod error;
mod estimate;
mod fit;
mod glitch;
mod identify;
mod jump;
mod markers;
mod occlusion;
mod reacquire;
mod sequence;
mod state;
mod subject;
mod tip;
mod tracker;
mod verify;
pub mod wrist;

pub use coherence::{CoherenceWeights, path_coherence};
pub use config::{Assignment, TrackerConfig, TrackerParams, WristSearch};
pub use error::TrackingError;
pub use estimate::{Event, MarkerEstimate, MarkerStatus, PoseEstimate, WristSource};
pub use fit::PARTIAL_PRIOR_MM;
pub use glitch::GLITCH_MARGIN_MM;
pub use handpose_kinematics::IkMode;
pub use jump::JUMP_MM_AT_100HZ;
pub use reacquire::{
    LOST_AFTER_S, MAX_CANDIDATES, MAX_SEARCH_POINTS, MIN_UNANCHORED, SHAPE_TOLERANCE_MM, SUPPORT_MM,
};
pub use sequence::{marker_columns, track_labeled, track_labeled_with_progress, track_unlabeled};
pub use tracker::{MAX_POINTS, Tracker};
pub use verify::{CONSISTENT_MM, DROP_MM, REACQUIRE_GATE_MM, SETTLED_MM, STUCK_MM, SUSPECT_MM};

/// Static assertion that a [`Tracker`] can be moved to another thread.
const _: fn() = || {
    fn assert_send<T: Send>() {}
    assert_send::<Tracker>();
};
