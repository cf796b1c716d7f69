//! The streaming tracker.

use handpose_genetic::{Bounds, GaConfig, GaParams};
use handpose_kinematics::glam::{DQuat, DVec3};
use handpose_kinematics::{
    Attachment, Digit, DigitAngles, Hand, HandModel, IkMode, MarkerSet, Posture, WristPose,
    fit_rigid,
};
use handpose_markers::MarkerSequence;

use crate::assign::{Hungarian, greedy_into};
use crate::coherence::coherence_of_steps;
use crate::digit::{DigitPoint, MAX_DIGIT_MARKERS, fit_digit, positions};
use crate::error::TrackingError;
use crate::wrist::TwoMarker;

/// Most points accepted in one unlabeled frame.
pub const MAX_POINTS: usize = 10_000;

/// Prior of the partial-digit fit (seen link markers, hidden tip), mm per radian: how
/// strongly the angles the seen markers do not determine stay at the prediction.
pub const PARTIAL_PRIOR_MM: f64 = 2.0;

/// Distance (mm) within which a link marker agrees with the tip's IK solution (no least
/// squares needed). Zero: every frame with a seen link marker is fit to all the digit's
/// markers, so the posture does not switch between the tip's exact solution and the least
/// squares as the disagreement crosses a threshold (issue #10: 5° spikes and stuck values
/// on the real glove recording).
const LINK_AGREEMENT_MM: f64 = 0.0;

/// RMS residual (mm) of a partial-digit fit above which it is restarted from rest.
const PARTIAL_RESTART_MM: f64 = 2.0;

/// Extra cost (mm) of giving a point to a ghost track (a point rejected in the previous
/// frame) rather than to a marker: a marker wins a point it predicts within this margin.
pub const GHOST_TRACK_BIAS_MM: f64 = 5.0;

/// Most ghost tracks kept from one frame to the next.
const MAX_GHOST_TRACKS: usize = 64;

/// Smoothing of the per-marker model offsets (fraction of the new residual taken per frame).
const OFFSET_GAIN: f64 = 0.05;

/// Largest model offset of a marker, mm: a larger residual is a bad fit, not a placement.
const OFFSET_MAX_MM: f64 = 10.0;

/// Which assignment identifies the points of an unlabeled frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Assignment {
    /// The paper's mapping `M` made one-to-one ([`crate::assign::greedy`]): pairs in
    /// increasing cost, accepted up to `min(gate_mm, 2 · ghost_cost_mm)`.
    Greedy,
    /// The optimal one-to-one assignment with occluded/ghost costs ([`crate::assign::optimal`]).
    #[default]
    Optimal,
}

/// How the wrist is found when exactly two palm markers are seen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum WristSearch {
    /// The paper's modGA search of the alignment measure (seeded by the closed form and the
    /// prediction).
    #[default]
    Genetic,
    /// The closed form of [`handpose_kinematics::fit_two_markers_and_plane`] (middle tip in
    /// the palm-marker plane) when the middle tip is seen; the modGA otherwise.
    ClosedForm,
}

/// Tracker parameters. Build with struct update syntax from [`Default`]; checked by
/// [`TrackerConfig::validate`] (and by [`Tracker::new`]).
#[derive(Debug, Clone, PartialEq)]
pub struct TrackerConfig {
    /// Inverse-kinematics mode of the digit fits (exact by default; [`IkMode::Paper`] for
    /// the paper's solution functions).
    pub mode: IkMode,
    /// Assignment used to identify unlabeled points.
    pub assignment: Assignment,
    /// Largest identification cost (mm) at which a point may be given to a marker.
    pub gate_mm: f64,
    /// Cost (mm) of leaving a marker without a point, and of leaving a point without a
    /// marker (a ghost): a pair is only made when its cost is below twice this.
    pub ghost_cost_mm: f64,
    /// Weights `(w1, w2)` of the path coherence's direction and speed terms (eq. 6).
    pub coherence_weights: (f64, f64),
    /// Scale (mm) of the path-coherence term in the identification cost:
    /// `cost = |point − predicted| + coherence_scale_mm · Ψ` (0 switches Ψ off).
    pub coherence_scale_mm: f64,
    /// Fraction of a predicted velocity (joint angles, wrist) kept after 0.1 s without
    /// observations, in `[0, 1]` (1: the paper's undamped `θ^k + (θ^k − θ^{k−1})`).
    pub damping: f64,
    /// Time constant (s) with which a digit that stays hidden eases toward its rest
    /// posture (`f64::INFINITY`: never).
    pub rest_time_constant_s: f64,
    /// modGA parameters of the two-marker wrist search (`seed` is replaced per frame by one
    /// derived from [`TrackerConfig::seed`] and the frame index).
    pub wrist_ga: GaParams,
    /// Seed of every random choice (the modGA): same input and seed, same output bits.
    pub seed: u64,
    /// Time constant (s) of the exponential smoothing of the velocities used for prediction
    /// (0: the last difference, as the paper).
    pub velocity_smoothing_s: f64,
    /// A hidden marker whose digit (or the wrist) has had no observation for longer than
    /// this (s) is reported [`MarkerStatus::Missing`].
    pub max_prediction_s: f64,
    /// Fit a digit to all its seen markers (tip and link markers, least squares) rather than
    /// to its tip alone when the tip is seen.
    pub fit_link_markers: bool,
    /// Wrist search with two palm markers.
    pub wrist_search: WristSearch,
    /// Re-identify once more after fitting the wrist to the first identification, with
    /// predictions made in the re-fitted palm frame.
    pub second_pass: bool,
    /// Identification: when the frame interval is at most this (s), a marker seen in the last
    /// frame is predicted from its own world track (last position plus smoothed velocity)
    /// instead of the hand-frame model. Over one short frame the track is the better
    /// predictor: the palm frame fit to a small marker triangle jitters by a degree or two,
    /// which the model prediction carries to the fingertips (glove13, 0.5 mm noise: median
    /// 0.2 mm vs 0.9 mm at 100 Hz); over longer intervals the model is better (and catches
    /// swaps: 99.98 % vs 99.85 % at 10 Hz). Hidden markers are always predicted in the hand
    /// frame. 0 switches the world track off.
    pub world_track_max_interval_s: f64,
    /// Keep the points rejected as ghosts as tracks that compete for the next frame's
    /// points (persistent ghosts such as markers of other objects).
    pub ghost_tracks: bool,
    /// Cost (mm) of a marker that was already hidden in the last frame staying hidden (a
    /// marker seen in the last frame costs `ghost_cost_mm` to lose).
    pub hidden_cost_mm: f64,
    /// Identification cost added per second a marker has been hidden (mm/s): the longer
    /// the gap, the less its prediction is trusted against a marker hidden for less time.
    pub hidden_penalty_mm_per_s: f64,
}

impl Default for TrackerConfig {
    /// Exact IK, optimal assignment, gate 40 mm, ghost cost 20 mm, hidden cost 15 mm,
    /// Ψ weights (0.1, 0.9) (Sethi & Jain) at 1 mm scale, damping 0.5, rest time constant
    /// 3 s, velocity smoothing 0.2 s, Missing after 1 s, link markers fit, world track up to
    /// 25 ms intervals, second pass on, ghost tracks off, a small modGA (16 individuals,
    /// 8 replaced, at most 20 generations). Chosen on seeded synthetic sequences
    /// (glove13, lien7; 10 and 100 Hz): velocity smoothing 0.03 s made 100 Hz gap
    /// predictions worse than holding the marker (the palm-frame jitter enters the angle
    /// velocities); damping 0 was marginally better than 0.5 through gaps and 0.9 clearly
    /// worse; Ψ scales from 0 to 5 mm changed identification by less than 0.01 % at
    /// 100 Hz and a larger scale lowered it at 10 Hz; ghost tracks lost markers whose
    /// prediction was briefly off (a rejected marker was then held as a ghost).
    fn default() -> Self {
        TrackerConfig {
            mode: IkMode::Exact,
            assignment: Assignment::Optimal,
            gate_mm: 40.0,
            ghost_cost_mm: 20.0,
            coherence_weights: (0.1, 0.9),
            coherence_scale_mm: 1.0,
            damping: 0.5,
            rest_time_constant_s: 3.0,
            wrist_ga: GaParams {
                population: 16,
                replaced: 8,
                max_generations: 20,
                crossover_rate: 0.9,
                mutation_rate: 0.6,
                mutation_scale: 0.08,
                tournament: 2,
                stall_generations: Some(6),
                stall_tolerance: 1e-6,
                target: None,
                seed: 0,
                parallel: false,
                distinct_tolerance: 1e-6,
            },
            seed: 0,
            velocity_smoothing_s: 0.2,
            max_prediction_s: 1.0,
            fit_link_markers: true,
            wrist_search: WristSearch::Genetic,
            second_pass: true,
            world_track_max_interval_s: 0.025,
            ghost_tracks: false,
            hidden_cost_mm: 15.0,
            hidden_penalty_mm_per_s: 0.0,
        }
    }
}

fn check(
    field: &'static str,
    value: f64,
    ok: bool,
    why: &'static str,
) -> Result<(), TrackingError> {
    if ok {
        Ok(())
    } else {
        Err(TrackingError::Config { field, why, value })
    }
}

impl TrackerConfig {
    /// Checks every value: costs and scales finite and non-negative (the gate positive),
    /// weights finite and non-negative, `damping` in `[0, 1]`, time constants positive
    /// (the rest constant may be infinite), and the modGA parameters.
    pub fn validate(&self) -> Result<(), TrackingError> {
        let fin_pos = |v: f64| v.is_finite() && v > 0.0;
        let fin_nonneg = |v: f64| v.is_finite() && v >= 0.0;
        check(
            "gate_mm",
            self.gate_mm,
            fin_pos(self.gate_mm),
            "must be finite and > 0",
        )?;
        check(
            "ghost_cost_mm",
            self.ghost_cost_mm,
            fin_nonneg(self.ghost_cost_mm),
            "must be finite and >= 0",
        )?;
        check(
            "coherence_weights.0",
            self.coherence_weights.0,
            fin_nonneg(self.coherence_weights.0),
            "must be finite and >= 0",
        )?;
        check(
            "coherence_weights.1",
            self.coherence_weights.1,
            fin_nonneg(self.coherence_weights.1),
            "must be finite and >= 0",
        )?;
        check(
            "hidden_cost_mm",
            self.hidden_cost_mm,
            fin_nonneg(self.hidden_cost_mm),
            "must be finite and >= 0",
        )?;
        check(
            "world_track_max_interval_s",
            self.world_track_max_interval_s,
            fin_nonneg(self.world_track_max_interval_s),
            "must be finite and >= 0",
        )?;
        check(
            "hidden_penalty_mm_per_s",
            self.hidden_penalty_mm_per_s,
            fin_nonneg(self.hidden_penalty_mm_per_s),
            "must be finite and >= 0",
        )?;
        check(
            "coherence_scale_mm",
            self.coherence_scale_mm,
            fin_nonneg(self.coherence_scale_mm),
            "must be finite and >= 0",
        )?;
        check(
            "damping",
            self.damping,
            (0.0..=1.0).contains(&self.damping),
            "must be in [0, 1]",
        )?;
        check(
            "rest_time_constant_s",
            self.rest_time_constant_s,
            !self.rest_time_constant_s.is_nan() && self.rest_time_constant_s > 0.0,
            "must be > 0 (infinite: never ease to rest)",
        )?;
        check(
            "velocity_smoothing_s",
            self.velocity_smoothing_s,
            fin_nonneg(self.velocity_smoothing_s),
            "must be finite and >= 0",
        )?;
        check(
            "max_prediction_s",
            self.max_prediction_s,
            !self.max_prediction_s.is_nan() && self.max_prediction_s >= 0.0,
            "must be >= 0",
        )?;
        self.ga_config().map(|_| ())
    }

    fn ga_config(&self) -> Result<GaConfig, TrackingError> {
        let pi = std::f64::consts::PI;
        let bounds =
            Bounds::new(vec![-pi], vec![pi]).map_err(|e| TrackingError::WristGa(e.to_string()))?;
        self.wrist_ga
            .validate(&bounds)
            .map_err(|e| TrackingError::WristGa(e.to_string()))
    }
}

/// How a marker's reported position was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MarkerStatus {
    /// Seen in this frame: the position is the input point.
    Observed,
    /// Not seen: the position is the model's (forward kinematics of the estimated posture,
    /// plus the marker's last model offset).
    Predicted,
    /// Not seen, and nothing it moves with has been observed for longer than
    /// [`TrackerConfig::max_prediction_s`] (or ever): no position is reported.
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

#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    /// Palm marker at a right-hand palm-frame position.
    Palm(DVec3),
    /// A digit marker.
    Digit(Digit, DigitPoint),
}

#[derive(Debug, Clone)]
struct MarkerTrack {
    /// Observed in the last frame.
    seen: bool,
    /// Model offset (right-hand palm frame): observed − model, smoothed.
    offset: DVec3,
    offset_set: bool,
    /// Estimated world positions at the last two frames (`[k−1, k]`), `valid` of them valid.
    world: [DVec3; 2],
    valid: u8,
    /// Smoothed world velocity over consecutive observations, mm/s.
    vel: DVec3,
    /// Time of the last observation.
    last_seen: Option<f64>,
    /// Observed in the last two frames (the velocity is current).
    vel_set: bool,
}

#[derive(Debug, Clone)]
struct State {
    frame: usize,
    time: f64,
    posture: Posture,
    /// World translation velocity (mm/s) and angular velocity (rad/s).
    wrist_vel: (DVec3, DVec3),
    wrist_vel_set: bool,
    /// Last time the wrist was fit from palm markers.
    wrist_fit_time: Option<f64>,
    /// Per digit: (abd, base, mid) velocity, rad/s.
    digit_vel: [[f64; 3]; 5],
    digit_vel_set: [bool; 5],
    /// Per digit and free angle (abd, base, middle): determined by observations in the
    /// last frame.
    dof_seen: [[bool; 3]; 5],
    /// Per digit: last time any of its markers was observed.
    digit_obs_time: [Option<f64>; 5],
    markers: Vec<MarkerTrack>,
    /// Points rejected as ghosts in the last frame (unlabeled mode).
    ghosts: Vec<DVec3>,
}

#[derive(Debug, Clone, Default)]
struct Scratch {
    obs: Vec<Option<DVec3>>,
    point_of: Vec<Option<usize>>,
    point_of_rows: Vec<Option<usize>>,
    pred_world: Vec<DVec3>,
    costs: Vec<f64>,
    pairs: Vec<(f64, usize, usize)>,
    point_used: Vec<bool>,
    hungarian: Hungarian,
    model_pts: Vec<DVec3>,
    world_pts: Vec<DVec3>,
    digit_pts: Vec<(DigitPoint, DVec3)>,
    /// Every marker of the set at the frame's fitted posture, right-hand palm frame,
    /// without offsets.
    marker_palm: Vec<DVec3>,
    /// The observed markers in the right-hand palm frame of the frame's wrist fit.
    obs_palm: Vec<Option<DVec3>>,
}

/// A streaming hand tracker: push frames in time order, get one [`PoseEstimate`] per frame.
///
/// The first frame must be labeled ([`Tracker::push_labeled`]); later frames may be labeled
/// or unlabeled ([`Tracker::push_unlabeled`]). A frame that returns an error leaves the
/// tracker as it was.
#[derive(Debug, Clone)]
pub struct Tracker {
    hand: Hand,
    set: MarkerSet,
    config: TrackerConfig,
    ga: GaConfig,
    kinds: Vec<Kind>,
    palm: Vec<usize>,
    digit_markers: [Vec<usize>; 5],
    /// Where each of `digit_markers` sits on its digit.
    digit_points: [Vec<DigitPoint>; 5],
    tip: [Option<usize>; 5],
    digit_length: [f64; 5],
    /// Per digit: the tip distance at the lower middle-joint limit and the middle angle
    /// above the turning point where the tip distance falls back to it (the ends of the
    /// two-solution range of a nearly straight digit).
    two_solutions: [TwoSolutions; 5],
    /// Plane normal of the two-marker closed form (side's palm frame), when applicable.
    plane_normal: Option<DVec3>,
    state: Option<State>,
    scratch: Scratch,
}

impl Tracker {
    /// A tracker for a (calibrated) hand model and a marker set.
    ///
    /// # Errors
    /// [`TrackingError::Model`] for an invalid model or marker set,
    /// [`TrackingError::MarkerSet`] when the set has fewer than two palm markers (the wrist
    /// could never be fit), [`TrackingError::Config`] / [`TrackingError::WristGa`] for bad
    /// parameters.
    pub fn new(
        model: HandModel,
        markerset: MarkerSet,
        config: TrackerConfig,
    ) -> Result<Tracker, TrackingError> {
        config.validate()?;
        markerset.validate()?;
        let hand = Hand::new(model)?;
        let palm = markerset.palm_markers();
        if palm.len() < 2 {
            return Err(TrackingError::MarkerSet {
                set: markerset.name.clone(),
                why: format!(
                    "needs at least two palm markers to fit the wrist, has {}",
                    palm.len()
                ),
            });
        }
        let mut kinds = Vec::with_capacity(markerset.markers.len());
        let mut digit_markers: [Vec<usize>; 5] = Default::default();
        let mut digit_points: [Vec<DigitPoint>; 5] = Default::default();
        let mut tip = [None; 5];
        for (i, m) in markerset.markers.iter().enumerate() {
            let k = match m.attach {
                Attachment::Palm { position_mm: p } => Kind::Palm(DVec3::new(p.0, p.1, p.2)),
                Attachment::Tip(d) => {
                    tip[d.index()] = Some(i);
                    Kind::Digit(d, DigitPoint::Tip)
                }
                Attachment::Link {
                    digit,
                    link,
                    along_fraction,
                    dorsal_mm,
                } => {
                    let link = link.min(2);
                    let l = hand.chain(digit).links()[link];
                    Kind::Digit(
                        digit,
                        DigitPoint::Link {
                            link,
                            along: along_fraction * l,
                            dorsal: dorsal_mm,
                        },
                    )
                }
            };
            if let Kind::Digit(d, p) = k {
                digit_markers[d.index()].push(i);
                digit_points[d.index()].push(p);
            }
            kinds.push(k);
        }
        let digit_length = std::array::from_fn(|i| hand.chain(Digit::ALL[i]).links().iter().sum());
        let two_solutions = std::array::from_fn(|i| TwoSolutions::new(hand.chain(Digit::ALL[i])));
        let plane_normal = two_marker_plane(&hand, &kinds, &palm);
        let ga = config.ga_config()?;
        Ok(Tracker {
            hand,
            set: markerset,
            config,
            ga,
            kinds,
            palm,
            digit_markers,
            digit_points,
            tip,
            digit_length,
            two_solutions,
            plane_normal,
            state: None,
            scratch: Scratch::default(),
        })
    }

    /// The compiled hand.
    pub fn hand(&self) -> &Hand {
        &self.hand
    }

    /// The marker set.
    pub fn markerset(&self) -> &MarkerSet {
        &self.set
    }

    /// The configuration.
    pub fn config(&self) -> &TrackerConfig {
        &self.config
    }

    /// Number of frames tracked so far.
    pub fn frames(&self) -> usize {
        self.state.as_ref().map_or(0, |s| s.frame + 1)
    }

    /// The predicted world positions of every marker at `time_s` (after the last frame),
    /// as used for identification; `None` before the first frame or for a time that is not
    /// after the last frame.
    pub fn predict_markers(&self, time_s: f64) -> Option<Vec<[f64; 3]>> {
        let st = self.state.as_ref()?;
        if !(time_s.is_finite() && time_s > st.time) {
            return None;
        }
        let pred = self.predict(st, time_s - st.time);
        Some(
            (0..self.kinds.len())
                .map(|i| {
                    self.predicted_world(i, &pred.wrist, &pred.digits)
                        .to_array()
                })
                .collect(),
        )
    }

    /// Forgets every frame: the next frame must be labeled again.
    pub fn reset(&mut self) {
        self.state = None;
    }

    /// Tracks one labeled frame: `samples` in marker-set order, `None` for a marker not seen.
    ///
    /// # Errors
    /// [`TrackingError::SampleCount`], [`TrackingError::NonFiniteSample`],
    /// [`TrackingError::EmptyFrame`], [`TrackingError::NonFiniteTime`],
    /// [`TrackingError::TimeNotIncreasing`], and on the first frame
    /// [`TrackingError::NoWrist`] when fewer than two palm markers are seen.
    pub fn push_labeled(
        &mut self,
        time_s: f64,
        samples: &[Option<[f64; 3]>],
    ) -> Result<PoseEstimate, TrackingError> {
        let frame = self.frames();
        let n = self.kinds.len();
        if samples.len() != n {
            return Err(TrackingError::SampleCount {
                frame,
                expected: n,
                got: samples.len(),
            });
        }
        self.check_time(frame, time_s)?;
        let mut obs = std::mem::take(&mut self.scratch.obs);
        obs.clear();
        for (i, s) in samples.iter().enumerate() {
            match s {
                Some(p) => {
                    if let Some(v) = p.iter().find(|v| !v.is_finite()) {
                        self.scratch.obs = obs;
                        return Err(TrackingError::NonFiniteSample {
                            frame,
                            marker: self.set.markers[i].name.clone(),
                            value: *v,
                        });
                    }
                    obs.push(Some(DVec3::from_array(*p)));
                }
                None => obs.push(None),
            }
        }
        if obs.iter().all(Option::is_none) {
            self.scratch.obs = obs;
            return Err(TrackingError::EmptyFrame { frame });
        }
        let r = self.step(time_s, &obs, None, &[]);
        self.scratch.obs = obs;
        if let Some(st) = self.state.as_mut() {
            st.ghosts.clear();
        }
        r
    }

    /// Tracks one unlabeled frame: an anonymous set of points, which may include points of
    /// other objects. The points are identified (see the crate docs), ghosts rejected.
    ///
    /// # Errors
    /// [`TrackingError::FirstFrameUnlabeled`] before any labeled frame,
    /// [`TrackingError::EmptyFrame`], [`TrackingError::TooManyPoints`],
    /// [`TrackingError::NonFinitePoint`], [`TrackingError::NonFiniteTime`],
    /// [`TrackingError::TimeNotIncreasing`].
    pub fn push_unlabeled(
        &mut self,
        time_s: f64,
        points: &[[f64; 3]],
    ) -> Result<PoseEstimate, TrackingError> {
        let frame = self.frames();
        if self.state.is_none() {
            return Err(TrackingError::FirstFrameUnlabeled);
        }
        if points.is_empty() {
            return Err(TrackingError::EmptyFrame { frame });
        }
        if points.len() > MAX_POINTS {
            return Err(TrackingError::TooManyPoints {
                frame,
                got: points.len(),
                max: MAX_POINTS,
            });
        }
        for (j, p) in points.iter().enumerate() {
            if let Some(v) = p.iter().find(|v| !v.is_finite()) {
                return Err(TrackingError::NonFinitePoint {
                    frame,
                    point: j,
                    value: *v,
                });
            }
        }
        self.check_time(frame, time_s)?;
        let Some(st) = self.state.as_ref() else {
            return Err(TrackingError::FirstFrameUnlabeled);
        };
        let dt = time_s - st.time;
        let pred = self.predict(st, dt);
        let mut point_of = std::mem::take(&mut self.scratch.point_of);
        self.identify(
            &pred.wrist,
            &pred.wrist,
            &pred.digits,
            time_s,
            points,
            &mut point_of,
        );
        if self.config.second_pass
            && let Some(w) = self.refit_wrist_for_identification(&pred, points, &point_of)
        {
            self.identify(&pred.wrist, &w, &pred.digits, time_s, points, &mut point_of);
        }
        let n = self.kinds.len();
        let mut obs = std::mem::take(&mut self.scratch.obs);
        obs.clear();
        obs.resize(n, None);
        let mut taken = std::mem::take(&mut self.scratch.point_used);
        taken.clear();
        taken.resize(points.len(), false);
        for (i, a) in point_of.iter().enumerate() {
            if let Some(j) = *a {
                obs[i] = Some(DVec3::from_array(points[j]));
                taken[j] = true;
            }
        }
        let ghosts: Vec<Event> = taken
            .iter()
            .enumerate()
            .filter(|(_, t)| !**t)
            .map(|(j, _)| Event::GhostRejected { point: j })
            .collect();
        self.scratch.point_used = taken;
        let r = self.step(time_s, &obs, Some(&point_of), &ghosts);
        if r.is_ok()
            && let Some(st) = self.state.as_mut()
        {
            st.ghosts.clear();
            st.ghosts.extend(
                ghosts
                    .iter()
                    .filter_map(|e| match e {
                        Event::GhostRejected { point } => Some(DVec3::from_array(points[*point])),
                        _ => None,
                    })
                    .take(MAX_GHOST_TRACKS),
            );
        }
        self.scratch.obs = obs;
        self.scratch.point_of = point_of;
        r
    }

    fn check_time(&self, frame: usize, time_s: f64) -> Result<(), TrackingError> {
        if !time_s.is_finite() {
            return Err(TrackingError::NonFiniteTime { frame, time_s });
        }
        if let Some(st) = &self.state
            && time_s <= st.time
        {
            return Err(TrackingError::TimeNotIncreasing {
                frame,
                time_s,
                previous_s: st.time,
            });
        }
        Ok(())
    }

    /// Velocity kept after `dt` seconds without observations.
    fn decay(&self, dt: f64) -> f64 {
        if self.config.damping >= 1.0 {
            1.0
        } else {
            self.config.damping.powf(dt / 0.1)
        }
    }

    fn smoothing_gain(&self, dt: f64) -> f64 {
        let tau = self.config.velocity_smoothing_s;
        if tau <= 0.0 {
            1.0
        } else {
            1.0 - (-dt / tau).exp()
        }
    }

    /// The predicted posture at `dt` after the state: wrist at constant velocity, digits
    /// extrapolated from their angle velocity, clamped, and (while hidden) eased to rest.
    fn predict(&self, st: &State, dt: f64) -> Posture {
        let w = &st.posture.wrist;
        let wrist = WristPose {
            translation: w.translation + st.wrist_vel.0 * dt,
            rotation: (DQuat::from_scaled_axis(st.wrist_vel.1 * dt) * w.rotation).normalize(),
        };
        let ease = if self.config.rest_time_constant_s.is_finite() {
            (-dt / self.config.rest_time_constant_s).exp()
        } else {
            1.0
        };
        let digits = std::array::from_fn(|i| {
            let c = self.hand.chain(Digit::ALL[i]);
            let a = &st.posture.digits[i];
            let v = st.digit_vel[i];
            let mut x = [
                a.abd + v[0] * dt,
                a.flex[0] + v[1] * dt,
                a.flex[1] + v[2] * dt,
            ];
            let r = c.rest();
            let rx = [r.abd, r.flex[0], r.flex[1]];
            for k in 0..3 {
                if !st.dof_seen[i][k] {
                    x[k] = rx[k] + (x[k] - rx[k]) * ease;
                }
            }
            let mut p = DigitAngles::coupled(x[0], x[1], x[2], c.coupling());
            p.mid_abd = a.mid_abd;
            c.clamp(&p)
        });
        Posture { wrist, digits }
    }

    /// A marker in the right-hand palm frame for digit angles, without offset.
    #[inline]
    fn model_palm(&self, k: Kind, digits: &[DigitAngles; 5]) -> DVec3 {
        match k {
            Kind::Palm(p) => p,
            Kind::Digit(d, p) => p.position(self.hand.chain(d), &digits[d.index()]),
        }
    }

    /// The marker's predicted world position (model plus its offset).
    #[inline]
    fn predicted_world(&self, i: usize, wrist: &WristPose, digits: &[DigitAngles; 5]) -> DVec3 {
        let off = self
            .state
            .as_ref()
            .map_or(DVec3::ZERO, |s| s.markers[i].offset);
        self.hand
            .palm_to_world(wrist, self.model_palm(self.kinds[i], digits) + off)
    }

    /// Identifies `points` against the predictions at `digits`, in the palm frame `wrist_seen`
    /// for markers seen in the last frame and `wrist_hidden` for the others.
    fn identify(
        &mut self,
        wrist_seen: &WristPose,
        wrist_hidden: &WristPose,
        digits: &[DigitAngles; 5],
        now: f64,
        points: &[[f64; 3]],
        out: &mut Vec<Option<usize>>,
    ) {
        let n = self.kinds.len();
        let m = points.len();
        let mut pred = std::mem::take(&mut self.scratch.pred_world);
        pred.clear();
        for i in 0..n {
            let track = self.state.as_ref().map(|s| (&s.markers[i], s.time));
            let p = match track {
                Some((t, time))
                    if t.seen && now - time <= self.config.world_track_max_interval_s =>
                {
                    t.world[1] + t.vel * (now - time)
                }
                Some((t, _)) if t.seen => self.predicted_world(i, wrist_seen, digits),
                _ => self.predicted_world(i, wrist_hidden, digits),
            };
            pred.push(p);
        }
        // Rows: the markers, then the ghost tracks of the last frame.
        let ghosts: &[DVec3] = match &self.state {
            Some(s) if self.config.ghost_tracks => &s.ghosts,
            _ => &[],
        };
        let g = ghosts.len();
        let rows = n + g;
        let mut costs = std::mem::take(&mut self.scratch.costs);
        costs.clear();
        costs.resize(rows * m, f64::INFINITY);
        let gate = self.config.gate_mm;
        let ghost_cost = self.config.ghost_cost_mm;
        let scale = self.config.coherence_scale_mm;
        let weights = self.config.coherence_weights;
        let st = self.state.as_ref();
        let mut seen = [false; 64];
        let seen_of = |i: usize| st.is_some_and(|s| s.markers[i].seen);
        for (i, s) in seen.iter_mut().enumerate().take(n.min(64)) {
            *s = seen_of(i);
        }
        let penalty = self.config.hidden_penalty_mm_per_s;
        for i in 0..n {
            let path = st.and_then(|s| {
                let t = &s.markers[i];
                (t.valid >= 2).then_some((t.world[0], t.world[1]))
            });
            let hidden_s = st.map_or(0.0, |s| {
                let t = &s.markers[i];
                if t.seen {
                    0.0
                } else {
                    // Never seen: as if hidden since one max_prediction_s ago.
                    now - t.last_seen.unwrap_or(now - self.config.max_prediction_s)
                }
            });
            for (j, p) in points.iter().enumerate() {
                let p = DVec3::from_array(*p);
                let d = (p - pred[i]).length();
                if d > gate {
                    continue;
                }
                let mut c = d + penalty * hidden_s;
                if scale > 0.0
                    && let Some((a, b)) = path
                {
                    let psi = coherence_of_steps((b - a).to_array(), (p - b).to_array(), weights);
                    if psi.is_finite() {
                        c += scale * psi;
                    }
                }
                costs[i * m + j] = c;
            }
        }
        for (k, q) in ghosts.iter().enumerate() {
            for (j, p) in points.iter().enumerate() {
                let d = (DVec3::from_array(*p) - *q).length();
                if d <= gate {
                    costs[(n + k) * m + j] = d + GHOST_TRACK_BIAS_MM;
                }
            }
        }
        // A marker seen in the last frame costs `ghost_cost` to lose; one already hidden
        // costs nothing to stay hidden; a ghost track costs nothing to end.
        let hidden_cost = self.config.hidden_cost_mm;
        let occluded = |i: usize| {
            if i >= n {
                0.0
            } else if if i < 64 { seen[i] } else { seen_of(i) } {
                ghost_cost
            } else {
                hidden_cost
            }
        };
        let mut all = std::mem::take(&mut self.scratch.point_of_rows);
        match self.config.assignment {
            Assignment::Optimal => self.scratch.hungarian.solve(
                rows,
                m,
                |i, j| costs[i * m + j],
                gate,
                occluded,
                ghost_cost,
                &mut all,
            ),
            Assignment::Greedy => {
                // The same acceptance as the optimal assignment, pair by pair: a pair is
                // taken only if it is cheaper than leaving both unassigned.
                greedy_into(
                    rows,
                    m,
                    |i, j| {
                        let c = costs[i * m + j];
                        if c < occluded(i) + ghost_cost {
                            c
                        } else {
                            f64::INFINITY
                        }
                    },
                    gate,
                    &mut self.scratch.pairs,
                    &mut self.scratch.point_used,
                    &mut all,
                );
            }
        }
        out.clear();
        out.extend_from_slice(&all[..n]);
        self.scratch.point_of_rows = all;
        self.scratch.costs = costs;
        self.scratch.pred_world = pred;
    }

    /// After a first identification, the wrist fit to the identified palm markers (rigid
    /// with three or more; with two, the prediction turned onto the marker axis).
    fn refit_wrist_for_identification(
        &mut self,
        pred: &Posture,
        points: &[[f64; 3]],
        point_of: &[Option<usize>],
    ) -> Option<WristPose> {
        let side = self.hand.side();
        let mut model = std::mem::take(&mut self.scratch.model_pts);
        let mut world = std::mem::take(&mut self.scratch.world_pts);
        model.clear();
        world.clear();
        for &i in &self.palm {
            if let (Kind::Palm(p), Some(j)) = (self.kinds[i], point_of[i]) {
                model.push(side.mirror(p));
                world.push(DVec3::from_array(points[j]));
            }
        }
        let r = if model.len() >= 3 {
            fit_rigid(&model, &world, None).ok().map(|f| f.pose)
        } else if model.len() == 2 {
            TwoMarker {
                hand: &self.hand,
                mode: self.config.mode,
                model: [model[0], model[1]],
                world: [world[0], world[1]],
                tips: [None; 5],
                hints: pred.digits,
                reference: pred.wrist.rotation,
                has_reference: true,
                temporal_mm: 0.0,
                plane_normal: None,
            }
            .aligned_reference()
        } else {
            None
        };
        self.scratch.model_pts = model;
        self.scratch.world_pts = world;
        r
    }

    /// Fits the wrist to the observed palm markers. Returns the pose and its source.
    fn fit_wrist(
        &mut self,
        frame: usize,
        obs: &[Option<DVec3>],
        pred: &Posture,
        first: bool,
    ) -> Result<(WristPose, WristSource), TrackingError> {
        let side = self.hand.side();
        let mut model = std::mem::take(&mut self.scratch.model_pts);
        let mut world = std::mem::take(&mut self.scratch.world_pts);
        model.clear();
        world.clear();
        for &i in &self.palm {
            // Palm offsets are not used here: a common drift of them could not be observed.
            if let (Kind::Palm(p), Some(w)) = (self.kinds[i], obs[i]) {
                model.push(side.mirror(p));
                world.push(w);
            }
        }
        let mut result = None;
        if model.len() >= 3
            && let Ok(f) = fit_rigid(&model, &world, None)
        {
            result = Some((f.pose, WristSource::Rigid));
        }
        if result.is_none() && model.len() >= 2 {
            let tips = std::array::from_fn(|d| self.tip[d].and_then(|i| obs[i]));
            let problem = TwoMarker {
                hand: &self.hand,
                mode: self.config.mode,
                model: [model[0], model[1]],
                world: [world[0], world[1]],
                tips,
                hints: pred.digits,
                reference: pred.wrist.rotation,
                has_reference: !first,
                temporal_mm: if self.palm.len() >= 3 {
                    crate::wrist::TEMPORAL_PARTIAL_RIGID_MM
                } else {
                    crate::wrist::TEMPORAL_MM
                },
                plane_normal: self.plane_normal,
            };
            let seed = self
                .config
                .seed
                .wrapping_mul(0x9E37_79B9_7F4A_7C15)
                .wrapping_add(frame as u64);
            let ga = self.ga.with_seed(seed);
            let closed_only = self.config.wrist_search == WristSearch::ClosedForm;
            if let Some(fit) = problem.solve(&ga, closed_only) {
                let src = if fit.closed_form {
                    WristSource::TwoMarkerPlane
                } else {
                    WristSource::Genetic
                };
                result = Some((fit.pose, src));
            }
        }
        let n_palm = model.len();
        self.scratch.model_pts = model;
        self.scratch.world_pts = world;
        match result {
            Some(r) => Ok(r),
            None if first => Err(TrackingError::NoWrist {
                frame,
                why: format!(
                    "{n_palm} palm marker(s) seen, at least two are needed in the first frame"
                ),
            }),
            None => {
                // Predicted; one palm marker still pins the translation.
                let mut w = pred.wrist;
                if n_palm == 1
                    && let Some(&i) = self.palm.iter().find(|&&i| obs[i].is_some())
                    && let Some(o) = obs[i]
                {
                    let p = self.predicted_world(i, &w, &pred.digits);
                    w.translation += o - p;
                }
                Ok((w, WristSource::Predicted))
            }
        }
    }

    /// The tracking step shared by labeled and unlabeled frames.
    fn step(
        &mut self,
        time_s: f64,
        obs: &[Option<DVec3>],
        point_of: Option<&[Option<usize>]>,
        extra_events: &[Event],
    ) -> Result<PoseEstimate, TrackingError> {
        let first = self.state.is_none();
        let frame = self.frames();
        let dt = self.state.as_ref().map_or(0.0, |s| time_s - s.time);
        let pred = match &self.state {
            Some(st) => self.predict(st, dt),
            None => self.hand.rest_posture(WristPose::default()),
        };
        let (wrist, source) = self.fit_wrist(frame, obs, &pred, first)?;
        if !(wrist.translation.is_finite() && wrist.rotation.is_finite()) {
            return Err(TrackingError::NoWrist {
                frame,
                why: "the wrist fit is not finite".into(),
            });
        }

        // The observations in the palm frame, once (digit fits and offsets).
        let mut obs_palm = std::mem::take(&mut self.scratch.obs_palm);
        obs_palm.clear();
        obs_palm.extend(
            obs.iter()
                .map(|o| o.map(|w| self.hand.world_to_palm(&wrist, w))),
        );

        // Digits.
        let mut digits = pred.digits;
        let mut digit_seen = [false; 5];
        let mut dof_seen = [[false; 3]; 5];
        let mut pts = std::mem::take(&mut self.scratch.digit_pts);
        // Per digit: its markers at the final angles, when already known.
        let mut final_pos = [None; 5];
        for d in Digit::ALL {
            let di = d.index();
            let chain = self.hand.chain(d);
            pts.clear();
            for &i in &self.digit_markers[di] {
                if let (Kind::Digit(_, p), Some(w)) = (self.kinds[i], obs_palm[i]) {
                    pts.push((p, w));
                }
            }
            if pts.is_empty() {
                continue;
            }
            digit_seen[di] = true;
            // A tip, or a marker beyond the first link, determines all three angles; a
            // marker on the first link only the abduction and the base flexion.
            let all = pts.iter().any(|(p, _)| match p {
                DigitPoint::Tip => true,
                DigitPoint::Link { link, .. } => *link >= 1,
            });
            dof_seen[di] = [true, true, all];
            let tip_target = self.tip[di].and_then(|i| obs_palm[i]);
            let hint = pred.digits[di];
            digits[di] = match tip_target {
                Some(t) => {
                    let polys = Some(self.hand.chain_polys(d));
                    let mut a = solve_tip(
                        chain,
                        &self.two_solutions[di],
                        t,
                        self.config.mode,
                        polys,
                        &hint,
                        &pts,
                    )?;
                    a.mid_abd = hint.mid_abd;
                    let mut pos = [DVec3::ZERO; MAX_DIGIT_MARKERS];
                    positions(chain, &a, &self.digit_points[di], &mut pos);
                    // Least squares over all seen markers, when the link markers disagree
                    // with the tip's solution by more than the noise.
                    let disagree = self.digit_markers[di]
                        .iter()
                        .zip(&self.digit_points[di])
                        .zip(&pos)
                        .any(|((&i, p), m)| {
                            *p != DigitPoint::Tip
                                && obs_palm[i].is_some_and(|t| {
                                    (*m - t).length_squared()
                                        > LINK_AGREEMENT_MM * LINK_AGREEMENT_MM
                                })
                        });
                    if self.config.fit_link_markers && pts.len() > 1 && disagree {
                        a = fit_digit(chain, &pts, &a, &a, 1e-3, 4).0;
                    } else {
                        final_pos[di] = Some(pos);
                    }
                    a
                }
                None => {
                    // Link markers only: their targets corrected by their model offsets
                    // (learned while the tip was seen), the rest held at the prediction.
                    let mut j = 0;
                    for &i in &self.digit_markers[di] {
                        if obs[i].is_some() {
                            if let Some(s) = &self.state {
                                pts[j].1 -= s.markers[i].offset;
                            }
                            j += 1;
                        }
                    }
                    let (a, rms) = fit_digit(chain, &pts, &hint, &hint, PARTIAL_PRIOR_MM, 8);
                    if rms > PARTIAL_RESTART_MM {
                        // A wrong local solution (or a wrong prediction): try from rest.
                        let rest = chain.rest();
                        let (b, rms_b) = fit_digit(chain, &pts, &rest, &hint, PARTIAL_PRIOR_MM, 8);
                        if rms_b < rms { b } else { a }
                    } else {
                        a
                    }
                }
            };
        }
        self.scratch.digit_pts = pts;
        let posture = Posture { wrist, digits };

        // Markers, fit error, events.
        let n = self.kinds.len();
        let mut markers = Vec::with_capacity(n);
        let mut events: Vec<Event> = Vec::new();
        let wrist_fit = source != WristSource::Predicted;
        let wrist_fit_time = if wrist_fit {
            Some(time_s)
        } else {
            self.state.as_ref().and_then(|s| s.wrist_fit_time)
        };
        let mut digit_obs_time = self.state.as_ref().map_or([None; 5], |s| s.digit_obs_time);
        for d in 0..5 {
            if digit_seen[d] {
                digit_obs_time[d] = Some(time_s);
            }
        }
        let limit = self.config.max_prediction_s;
        let recent = |t: Option<f64>| t.is_some_and(|t| time_s - t <= limit);
        // The model markers at the fitted posture, once: the predictions of the hidden
        // markers, the fit error and the offsets all use them.
        let mut marker_palm = std::mem::take(&mut self.scratch.marker_palm);
        marker_palm.clear();
        marker_palm.extend(self.kinds.iter().map(|&k| match k {
            Kind::Palm(p) => p,
            Kind::Digit(..) => DVec3::ZERO,
        }));
        for d in Digit::ALL {
            let di = d.index();
            let pos = final_pos[di].unwrap_or_else(|| {
                let mut pos = [DVec3::ZERO; MAX_DIGIT_MARKERS];
                positions(
                    self.hand.chain(d),
                    &digits[di],
                    &self.digit_points[di],
                    &mut pos,
                );
                pos
            });
            for (&i, p) in self.digit_markers[di].iter().zip(&pos) {
                marker_palm[i] = *p;
            }
        }
        let mut estimated_world = std::mem::take(&mut self.scratch.world_pts);
        estimated_world.clear();
        for i in 0..n {
            let k = self.kinds[i];
            let est = MarkerEstimate {
                status: MarkerStatus::Observed,
                position: None,
                point: point_of.and_then(|p| p[i]),
            };
            let e = match obs[i] {
                Some(w) => {
                    estimated_world.push(w);
                    MarkerEstimate {
                        position: Some(w.to_array()),
                        ..est
                    }
                }
                None => {
                    let off = self
                        .state
                        .as_ref()
                        .map_or(DVec3::ZERO, |s| s.markers[i].offset);
                    let world_pred = self.hand.palm_to_world(&wrist, marker_palm[i] + off);
                    estimated_world.push(world_pred);
                    let supported = match k {
                        Kind::Palm(_) => recent(wrist_fit_time),
                        Kind::Digit(d, _) => {
                            recent(wrist_fit_time) && recent(digit_obs_time[d.index()])
                        }
                    };
                    if supported {
                        MarkerEstimate {
                            status: MarkerStatus::Predicted,
                            position: Some(world_pred.to_array()),
                            ..est
                        }
                    } else {
                        MarkerEstimate {
                            status: MarkerStatus::Missing,
                            position: None,
                            ..est
                        }
                    }
                }
            };
            if let Some(st) = &self.state {
                let was = st.markers[i].seen;
                let is = obs[i].is_some();
                if was && !is {
                    events.push(Event::Disappeared { marker: i });
                } else if !was && is {
                    events.push(Event::Reappeared { marker: i });
                }
            }
            markers.push(e);
        }
        events.extend_from_slice(extra_events);
        let mut num = 0.0;
        let mut den = 0.0;
        for d in Digit::ALL {
            if let Some(i) = self.tip[d.index()]
                && let Some(w) = obs[i]
            {
                let model = self.hand.palm_to_world(&wrist, marker_palm[i]);
                num += (model - w).length();
                den += self.digit_length[d.index()];
            }
        }
        let fit_error = (den > 0.0).then(|| num / den);

        // State update.
        let decay = self.decay(dt);
        let gain = self.smoothing_gain(dt);
        let mut tracks = match self.state.as_mut() {
            Some(st) => std::mem::take(&mut st.markers),
            None => vec![
                MarkerTrack {
                    seen: false,
                    offset: DVec3::ZERO,
                    offset_set: false,
                    world: [DVec3::ZERO; 2],
                    valid: 0,
                    vel: DVec3::ZERO,
                    vel_set: false,
                    last_seen: None,
                };
                n
            ],
        };
        for (i, t) in tracks.iter_mut().enumerate() {
            match (t.seen, obs[i]) {
                (true, Some(w)) if dt > 0.0 => {
                    let inst = (w - t.world[1]) / dt;
                    let g = if t.vel_set { gain } else { 1.0 };
                    t.vel += g * (inst - t.vel);
                    t.vel_set = true;
                }
                _ => {
                    t.vel = DVec3::ZERO;
                    t.vel_set = false;
                }
            }
            if obs[i].is_some() {
                t.last_seen = Some(time_s);
            }
            // Offsets are learned from reliable frames only: a fitted wrist and, for a
            // digit marker, its digit's tip seen (the fit does not depend on the marker).
            let reliable = wrist_fit
                && match self.kinds[i] {
                    Kind::Palm(_) => source == WristSource::Rigid,
                    Kind::Digit(d, _) => self.tip[d.index()].is_some_and(|t| obs[t].is_some()),
                };
            if let Some(w) = obs_palm[i].filter(|_| reliable) {
                let resid = w - marker_palm[i];
                if resid.is_finite() {
                    if t.offset_set {
                        t.offset += OFFSET_GAIN * (resid - t.offset);
                    } else {
                        t.offset = resid;
                        t.offset_set = true;
                    }
                    t.offset = t.offset.clamp_length_max(OFFSET_MAX_MM);
                }
            }
            t.seen = obs[i].is_some();
            t.world = [t.world[1], estimated_world[i]];
            t.valid = (t.valid + 1).min(2);
        }
        self.scratch.world_pts = estimated_world;
        self.scratch.marker_palm = marker_palm;
        self.scratch.obs_palm = obs_palm;
        let new_tracks = tracks;
        let new_state = match self.state.take() {
            None => State {
                frame,
                time: time_s,
                posture,
                wrist_vel: (DVec3::ZERO, DVec3::ZERO),
                wrist_vel_set: false,
                wrist_fit_time,
                digit_vel: [[0.0; 3]; 5],
                digit_vel_set: [false; 5],
                dof_seen,
                digit_obs_time,
                markers: new_tracks,
                ghosts: Vec::new(),
            },
            Some(old) => {
                let (mut lin, mut ang) = old.wrist_vel;
                let mut wrist_vel_set = old.wrist_vel_set;
                if wrist_fit && old.wrist_fit_time == Some(old.time) {
                    let il = (wrist.translation - old.posture.wrist.translation) / dt;
                    let mut dq = wrist.rotation * old.posture.wrist.rotation.inverse();
                    if dq.w < 0.0 {
                        dq = -dq;
                    }
                    let ia = dq.to_scaled_axis() / dt;
                    let g = if wrist_vel_set { gain } else { 1.0 };
                    lin += g * (il - lin);
                    ang += g * (ia - ang);
                    wrist_vel_set = true;
                } else if !wrist_fit {
                    lin *= decay;
                    ang *= decay;
                }
                let mut digit_vel = old.digit_vel;
                let mut digit_vel_set = old.digit_vel_set;
                for d in 0..5 {
                    let a = &digits[d];
                    let o = &old.posture.digits[d];
                    let v = &mut digit_vel[d];
                    let lim = self.hand.chain(Digit::ALL[d]).limits();
                    let x = [a.abd, a.flex[0], a.flex[1]];
                    let xo = [o.abd, o.flex[0], o.flex[1]];
                    let r = [lim.abd, lim.base, lim.mid];
                    let g = if digit_vel_set[d] { gain } else { 1.0 };
                    let mut updated = false;
                    for k in 0..3 {
                        if dof_seen[d][k] && old.dof_seen[d][k] {
                            v[k] += g * ((x[k] - xo[k]) / dt - v[k]);
                            updated = true;
                        } else if !dof_seen[d][k] {
                            v[k] *= decay;
                            if x[k] <= r[k].0 || x[k] >= r[k].1 {
                                v[k] = 0.0;
                            }
                        }
                    }
                    digit_vel_set[d] |= updated;
                }
                State {
                    frame,
                    time: time_s,
                    posture,
                    wrist_vel: (lin, ang),
                    wrist_vel_set,
                    wrist_fit_time,
                    digit_vel,
                    digit_vel_set,
                    dof_seen,
                    digit_obs_time,
                    markers: new_tracks,
                    ghosts: old.ghosts,
                }
            }
        };
        self.state = Some(new_state);
        Ok(PoseEstimate {
            frame,
            time_s,
            posture,
            markers,
            fit_error,
            wrist: source,
            events,
        })
    }
}

/// Where a digit's tip IK has two solutions: middle angles with `D(θ) ≥ D(lo)` (`D` the tip
/// distance, `lo` the lower limit of the middle joint), that is `[lo, θ1]` with `D(θ1) =
/// D(lo)` above the turning point, where `D` falls.
#[derive(Debug, Clone, Copy)]
struct TwoSolutions {
    d_lo: f64,
    /// `θ1`, to round-off (bisection).
    theta1: f64,
    /// Whether `θ1` decides (checked on a grid at construction); else `D` is always
    /// evaluated.
    use_theta1: bool,
}

/// Margin (rad) around [`TwoSolutions::theta1`] within which the tip distance is evaluated.
const THETA1_MARGIN: f64 = 1e-5;

impl TwoSolutions {
    fn new(chain: &handpose_kinematics::DigitChain) -> TwoSolutions {
        let (lo, hi) = chain.limits().mid;
        let d_lo = chain.tip_distance(lo);
        let (mut a, mut b) = (chain.mid_solvable_min().max(lo), hi);
        let theta1 = if chain.tip_distance(b) >= d_lo {
            hi
        } else {
            for _ in 0..100 {
                let m = 0.5 * (a + b);
                if m <= a || m >= b {
                    break;
                }
                if chain.tip_distance(m) >= d_lo {
                    a = m;
                } else {
                    b = m;
                }
            }
            a
        };
        // The shape the shortcut relies on (D ≥ D(lo) below θ1, clearly less above it),
        // checked on a grid; a model that breaks it evaluates D every time.
        let use_theta1 = (0..=400).all(|k| {
            let t = lo + (hi - lo) * k as f64 / 400.0;
            if t < theta1 - THETA1_MARGIN {
                chain.tip_distance(t) >= d_lo - 1e-9
            } else if t > theta1 + THETA1_MARGIN {
                chain.tip_distance(t) < d_lo - 1e-9
            } else {
                true
            }
        });
        TwoSolutions {
            d_lo,
            theta1,
            use_theta1,
        }
    }

    /// Whether `D(mid) ≥ D(lo) − 1e-9`: decided by `θ1` away from it (`D` rises to the
    /// turning point, then falls), by `D` itself near it.
    #[inline]
    fn ambiguous(&self, chain: &handpose_kinematics::DigitChain, mid: f64) -> bool {
        if !self.use_theta1 {
            chain.tip_distance(mid) >= self.d_lo - 1e-9
        } else if mid < self.theta1 - THETA1_MARGIN {
            mid >= chain.limits().mid.0 || chain.tip_distance(mid) >= self.d_lo - 1e-9
        } else if mid > self.theta1 + THETA1_MARGIN {
            false
        } else {
            chain.tip_distance(mid) >= self.d_lo - 1e-9
        }
    }
}

/// Weight of the closeness to the prediction when choosing between the two IK branches of a
/// nearly straight digit, mm per radian.
const BRANCH_PRIOR_MM: f64 = 20.0;

/// The tip IK of a digit, with the branch chosen: near a straight digit the dorsal marker
/// offset gives two solutions (the tip distance first rises with the middle joint, then
/// falls); both are solved and the one that best fits the digit's seen link markers and
/// stays closest to the prediction `hint` is kept.
///
/// The other branch is only solved when it can win: its score is at least its prior term
/// on the abduction and the middle joint, `BRANCH_PRIOR_MM² · ((θ_abd − hint_abd)² +
/// (θ_mid − hint_mid)²)`, where its abduction is the first solution's (the target's
/// direction, or the hint's) and its middle angle lies on the other side of the turning
/// point (or it equals the first solution, which then is kept anyway).
fn solve_tip(
    chain: &handpose_kinematics::DigitChain,
    two: &TwoSolutions,
    target: DVec3,
    mode: IkMode,
    polys: Option<&handpose_kinematics::ChainPolys>,
    hint: &DigitAngles,
    pts: &[(DigitPoint, DVec3)],
) -> Result<DigitAngles, TrackingError> {
    let sol = chain.solve(target, mode, polys, Some(hint))?;
    let lo = chain.limits().mid.0;
    let top = chain.mid_solvable_min();
    // Ambiguous where the tip distance is reachable on both branches: D(θ) ≥ D(lo).
    if !(top > lo && two.ambiguous(chain, sol.angles.flex[1])) {
        return Ok(sol.angles);
    }
    let score = |a: &DigitAngles, residual: f64| {
        let mut s = residual * residual;
        for (p, t) in pts {
            if *p != DigitPoint::Tip {
                s += (p.position(chain, a) - *t).length_squared();
            }
        }
        let d = [
            a.abd - hint.abd,
            a.flex[0] - hint.flex[0],
            a.flex[1] - hint.flex[1],
        ];
        s + BRANCH_PRIOR_MM * BRANCH_PRIOR_MM * (d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
    };
    let sol_score = score(&sol.angles, sol.residual_mm);
    let falling = sol.angles.flex[1] >= top;
    // The other branch's middle angles: [lo, top] below the turning point, [top, hi] above.
    let gap = if falling {
        hint.flex[1] - top
    } else {
        top - hint.flex[1]
    };
    // The abduction is the same on both branches (the target's direction, or the hint's).
    let d_abd = sol.angles.abd - hint.abd;
    let bound = BRANCH_PRIOR_MM * BRANCH_PRIOR_MM * (d_abd * d_abd + gap.max(0.0).powi(2));
    if bound >= sol_score {
        return Ok(sol.angles);
    }
    let mut alt_hint = *hint;
    alt_hint.flex[1] = if falling {
        lo + 0.5 * (top - lo)
    } else {
        top + 1e-3
    };
    let alt = chain.solve(target, mode, polys, Some(&alt_hint))?;
    if (alt.angles.flex[1] - sol.angles.flex[1]).abs() < 1e-9 {
        return Ok(sol.angles);
    }
    if score(&alt.angles, alt.residual_mm) < sol_score {
        Ok(alt.angles)
    } else {
        Ok(sol.angles)
    }
}

/// The normal of the plane of the two-marker closed form, in the side's palm frame: the
/// middle finger's flexion plane at zero abduction, when it contains the first two palm
/// markers (within 1 mm), as in the paper's 7-marker set.
fn two_marker_plane(hand: &Hand, kinds: &[Kind], palm: &[usize]) -> Option<DVec3> {
    let c = hand.chain(Digit::Middle);
    let zero = DigitAngles::default();
    let u0 = (c.link_point(&zero, 0, 1.0, 0.0) - c.base()).normalize();
    let n = (c.link_point(&zero, 0, 0.0, 1.0) - c.base()).normalize();
    let w0 = n.cross(u0).normalize();
    let mut k = palm.iter().filter_map(|&i| match kinds[i] {
        Kind::Palm(p) => Some(p),
        _ => None,
    });
    let (a, b) = (k.next()?, k.next()?);
    let ok = |p: DVec3| (p - c.base()).dot(w0).abs() < 1.0;
    (palm.len() == 2 && ok(a) && ok(b) && w0.is_finite()).then(|| hand.side().mirror(w0))
}

/// Tracks a labeled sequence: the set's markers are taken from the sequence's columns of
/// the same name (other columns are ignored; a marker without a column is never seen).
///
/// # Errors
/// [`TrackingError::NoMatchingMarkers`] when no column matches, and the errors of
/// [`Tracker::new`] and [`Tracker::push_labeled`] (for the first frame that fails).
pub fn track_labeled(
    model: &HandModel,
    markerset: &MarkerSet,
    sequence: &MarkerSequence,
    config: &TrackerConfig,
) -> Result<Vec<PoseEstimate>, TrackingError> {
    let mut tracker = Tracker::new(model.clone(), markerset.clone(), config.clone())?;
    let columns: Vec<Option<usize>> = markerset
        .markers
        .iter()
        .map(|m| sequence.marker_index(&m.name))
        .collect();
    if columns.iter().all(Option::is_none) {
        return Err(TrackingError::NoMatchingMarkers {
            set: markerset.name.clone(),
            names: sequence.names().join(", "),
        });
    }
    let mut out = Vec::with_capacity(sequence.frame_count().min(1 << 20));
    let mut samples = vec![None; columns.len()];
    for k in 0..sequence.frame_count() {
        let frame = sequence.frame(k);
        for (s, c) in samples.iter_mut().zip(&columns) {
            *s = c.and_then(|c| frame.get(c).copied().flatten());
        }
        out.push(tracker.push_labeled(sequence.time_s(k), &samples)?);
    }
    Ok(out)
}

/// Tracks an unlabeled recording: `first` is frame 0, labeled in marker-set order (time 0);
/// `frames[k]` is the anonymous point set of frame `k + 1`, at time `(k + 1) / rate_hz`.
/// Returns `1 + frames.len()` estimates.
///
/// # Errors
/// [`TrackingError::BadRate`], and the errors of [`Tracker::new`], [`Tracker::push_labeled`]
/// and [`Tracker::push_unlabeled`].
pub fn track_unlabeled(
    model: &HandModel,
    markerset: &MarkerSet,
    first: &[Option<[f64; 3]>],
    frames: &[Vec<[f64; 3]>],
    rate_hz: f64,
    config: &TrackerConfig,
) -> Result<Vec<PoseEstimate>, TrackingError> {
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(TrackingError::BadRate(rate_hz));
    }
    let mut tracker = Tracker::new(model.clone(), markerset.clone(), config.clone())?;
    let mut out = Vec::with_capacity(frames.len() + 1);
    out.push(tracker.push_labeled(0.0, first)?);
    for (k, pts) in frames.iter().enumerate() {
        out.push(tracker.push_unlabeled((k + 1) as f64 / rate_hz, pts)?);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use handpose_kinematics::{DigitChain, Side};

    #[test]
    fn the_two_solution_range_is_the_tip_distance_test() {
        let model = HandModel::average(Side::Right);
        for d in Digit::ALL {
            for (s1, s2) in [(1.0, 1.0), (0.85, 1.1), (1.15, 0.9)] {
                let c = DigitChain::new(d, model.digits.get(d), s1, s2).unwrap();
                let two = TwoSolutions::new(&c);
                assert!(two.use_theta1, "{d:?} {s1} {s2}");
                let (lo, hi) = c.limits().mid;
                let d_lo = c.tip_distance(lo);
                let check = |t: f64| {
                    assert_eq!(
                        two.ambiguous(&c, t),
                        c.tip_distance(t) >= d_lo - 1e-9,
                        "{d:?} θ {t}"
                    );
                };
                for k in 0..=20_000 {
                    check(lo + (hi - lo) * k as f64 / 20_000.0);
                }
                for k in -200..=200 {
                    check(two.theta1 + k as f64 * 1e-7);
                }
            }
        }
    }
}
