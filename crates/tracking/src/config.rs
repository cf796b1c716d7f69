//! Tracker parameters and their check.

use handpose_genetic::{Bounds, GaConfig, GaParams};
use handpose_kinematics::IkMode;

use crate::coherence::CoherenceWeights;
use crate::error::TrackingError;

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

/// Tracker parameters (public, unchecked). Build with struct update syntax from
/// [`Default`]; [`TrackerParams::validate`] checks them into a [`TrackerConfig`]
/// ([`Tracker::new`](crate::Tracker::new) does it for you).
#[derive(Debug, Clone, PartialEq)]
pub struct TrackerParams {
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
    /// Weights of the path coherence's direction and speed terms (eq. 6).
    pub coherence_weights: CoherenceWeights,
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
    /// derived from [`TrackerParams::seed`] and the frame index).
    pub wrist_ga: GaParams,
    /// Seed of every random choice (the modGA): same input and seed, same output bits.
    pub seed: u64,
    /// Time constant (s) of the exponential smoothing of the velocities used for prediction
    /// (0: the last difference, as the paper).
    pub velocity_smoothing_s: f64,
    /// A hidden marker whose digit (or the wrist) has had no observation for longer than
    /// this (s) is reported [`MarkerStatus::Missing`](crate::MarkerStatus::Missing).
    pub max_prediction_s: f64,
    /// Fit a digit to all its seen markers (tip and link markers, least squares) rather than
    /// to its tip alone when the tip is seen.
    pub fit_link_markers: bool,
    /// Weight (mm per radian) that holds a flexed finger's MCP abduction toward its zero:
    /// the fit of a finger whose tip and link markers are seen gains the residual
    /// `abduction_flexed_mm · abd · sin(mcp_flex)` (docs/model.md, "Abduction of a flexed
    /// finger"). A finger's abduction range closes as the MCP flexes (the collateral
    /// ligaments tighten over the metacarpal head), and at 90° flexion an abduction only turns
    /// the finger about its length, moving its dorsal markers by about 8 mm per radian: there
    /// a few mm of model error (the metacarpal heads move against the back-of-hand markers
    /// in a grasp) would drive it to a limit. 0: the markers alone. Not the thumb.
    pub abduction_flexed_mm: f64,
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
    /// Cost (mm) of a marker that was already hidden in the last frame staying hidden (a
    /// marker seen in the last frame costs `ghost_cost_mm` to lose).
    pub hidden_cost_mm: f64,
}

impl Default for TrackerParams {
    /// Exact IK, optimal assignment, gate 40 mm, ghost cost 20 mm, hidden cost 15 mm,
    /// Ψ weights (0.1, 0.9) (Sethi & Jain) at 1 mm scale, damping 0.5, rest time constant
    /// 3 s, velocity smoothing 0.2 s, Missing after 1 s, link markers fit, a flexed finger's
    /// abduction held toward its zero at 20 mm/rad, world track up to
    /// 25 ms intervals, second pass on, a small modGA (16 individuals,
    /// 8 replaced, at most 20 generations). Chosen on seeded synthetic sequences
    /// (glove13, lien7; 10 and 100 Hz): velocity smoothing 0.03 s made 100 Hz gap
    /// predictions worse than holding the marker (the palm-frame jitter enters the angle
    /// velocities); damping 0 was marginally better than 0.5 through gaps and 0.9 clearly
    /// worse; Ψ scales from 0 to 5 mm changed identification by less than 0.01 % at
    /// 100 Hz and a larger scale lowered it at 10 Hz.
    fn default() -> Self {
        TrackerParams {
            mode: IkMode::Exact,
            assignment: Assignment::Optimal,
            gate_mm: 40.0,
            ghost_cost_mm: 20.0,
            coherence_weights: CoherenceWeights::SETHI_JAIN,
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
            abduction_flexed_mm: 20.0,
            wrist_search: WristSearch::Genetic,
            second_pass: true,
            world_track_max_interval_s: 0.025,
            hidden_cost_mm: 15.0,
        }
    }
}

fn check(
    name: &'static str,
    value: f64,
    ok: bool,
    requirement: &'static str,
) -> Result<(), TrackingError> {
    if ok {
        Ok(())
    } else {
        Err(TrackingError::InvalidParameter {
            name,
            value,
            requirement,
        })
    }
}

impl TrackerParams {
    /// Checks every value: costs and scales finite and non-negative (the gate positive),
    /// weights finite and non-negative, `damping` in `[0, 1]`, time constants positive
    /// (the rest constant may be infinite), and the modGA parameters; returns the checked
    /// configuration a [`Tracker`](crate::Tracker) runs on.
    pub fn validate(&self) -> Result<TrackerConfig, TrackingError> {
        let fin_pos = |v: f64| v.is_finite() && v > 0.0;
        let fin_nonneg = |v: f64| v.is_finite() && v >= 0.0;
        check(
            "gate_mm",
            self.gate_mm,
            fin_pos(self.gate_mm),
            "finite and > 0",
        )?;
        check(
            "ghost_cost_mm",
            self.ghost_cost_mm,
            fin_nonneg(self.ghost_cost_mm),
            "finite and >= 0",
        )?;
        check(
            "coherence_weights.direction",
            self.coherence_weights.direction,
            fin_nonneg(self.coherence_weights.direction),
            "finite and >= 0",
        )?;
        check(
            "coherence_weights.speed",
            self.coherence_weights.speed,
            fin_nonneg(self.coherence_weights.speed),
            "finite and >= 0",
        )?;
        check(
            "abduction_flexed_mm",
            self.abduction_flexed_mm,
            fin_nonneg(self.abduction_flexed_mm),
            "finite and >= 0",
        )?;
        check(
            "hidden_cost_mm",
            self.hidden_cost_mm,
            fin_nonneg(self.hidden_cost_mm),
            "finite and >= 0",
        )?;
        check(
            "world_track_max_interval_s",
            self.world_track_max_interval_s,
            fin_nonneg(self.world_track_max_interval_s),
            "finite and >= 0",
        )?;
        check(
            "coherence_scale_mm",
            self.coherence_scale_mm,
            fin_nonneg(self.coherence_scale_mm),
            "finite and >= 0",
        )?;
        check(
            "damping",
            self.damping,
            (0.0..=1.0).contains(&self.damping),
            "in [0, 1]",
        )?;
        check(
            "rest_time_constant_s",
            self.rest_time_constant_s,
            !self.rest_time_constant_s.is_nan() && self.rest_time_constant_s > 0.0,
            "> 0 (infinite: never ease to rest)",
        )?;
        check(
            "velocity_smoothing_s",
            self.velocity_smoothing_s,
            fin_nonneg(self.velocity_smoothing_s),
            "finite and >= 0",
        )?;
        check(
            "max_prediction_s",
            self.max_prediction_s,
            !self.max_prediction_s.is_nan() && self.max_prediction_s >= 0.0,
            ">= 0",
        )?;
        let pi = std::f64::consts::PI;
        let bounds = Bounds::new(vec![-pi], vec![pi])?;
        let wrist_ga = self.wrist_ga.validate(&bounds)?;
        Ok(TrackerConfig {
            params: self.clone(),
            wrist_ga,
        })
    }
}

/// Checked [`TrackerParams`], made by [`TrackerParams::validate`]: what a
/// [`Tracker`](crate::Tracker) runs on (as the genetic crate's `GaParams` → `GaConfig`).
#[derive(Debug, Clone, PartialEq)]
pub struct TrackerConfig {
    pub(crate) params: TrackerParams,
    /// The checked modGA configuration of the two-marker wrist search.
    pub(crate) wrist_ga: GaConfig,
}

impl TrackerConfig {
    /// The checked parameters.
    pub fn params(&self) -> &TrackerParams {
        &self.params
    }
}
