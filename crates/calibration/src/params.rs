//! Parameters of the calibration and their checks.

use handpose_genetic::{GaParams, RefineParams};
use handpose_kinematics::{IkMode, Interval};

use crate::CalibrationError;

/// Weights of the calibration measure `C = w1 E_fit + w2 E_mov + w3 E_rat` (paper eq. 4) and
/// of the two parts of `E_rat = λ ‖R − R̄‖² + κ P`.
///
/// The defaults were chosen on synthetic subjects (see the crate documentation, "Defaults").
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CostWeights {
    /// `w1`, weight of the fitting error `E_fit = Σ d / Σ l` (dimensionless).
    pub fit: f64,
    /// `w2`, weight of the movement penalty `E_mov` (eq. 5; radians beyond the bounding
    /// surfaces, averaged over frames; eq. 5's own `w` is folded into this weight).
    pub mov: f64,
    /// `w3`, weight of the ratio/length term `E_rat`.
    pub rat: f64,
    /// `λ`, weight of the squared deviation of the segment ratio `R = l2 / l1`, taken
    /// relative to the average hand's `R̄` (so `‖R/R̄ − 1‖²`, the same for every digit).
    pub ratio_lambda: f64,
    /// `κ`, weight of the length penalty `P`: the squared relative excess of the digit
    /// length `l1 + l2` beyond ±[`CostWeights::length_tolerance`] of the average hand's.
    pub length_kappa: f64,
    /// Half-width of the plausible digit-length range, as a fraction of the average hand's
    /// digit length (0.35 = ±35 %).
    pub length_tolerance: f64,
    /// Beyond the paper: weight of `E_size`, the digit length relative to the average
    /// hand's. A tip marker alone is reached exactly by every model that is large enough,
    /// so the paper's terms leave a flat valley on the large side; this small pull picks
    /// the smallest model that reaches the tips (the open hand of the grasp fixes it).
    pub size: f64,
}

impl Default for CostWeights {
    /// `w1 = 1`, `w2 = 0.1`, `w3 = 1`, `λ = 0.1`, `κ = 1`, length tolerance 0.35,
    /// size 0.01 (see the crate docs, "Defaults").
    fn default() -> Self {
        CostWeights {
            fit: 1.0,
            mov: 0.1,
            rat: 1.0,
            ratio_lambda: 0.1,
            length_kappa: 1.0,
            length_tolerance: 0.35,
            size: 0.01,
        }
    }
}

/// Parameters of [`crate::calibrate`], unchecked (as the genetic crate's `GaParams`): build
/// with struct update syntax, `CalibrationParams { seed: 3, ..CalibrationParams::default() }`,
/// and check with [`CalibrationParams::validate`], which gives the [`CalibrationConfig`] the
/// calibration runs on.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationParams {
    /// Weights of the measure.
    pub weights: CostWeights,
    /// The search box of both scale factors, `[min, max]²` (default `[0.6, 1.4]`; must lie
    /// in the model's accepted range `[0.5, 2.0]`).
    pub scale_bounds: Interval,
    /// Inverse kinematics used inside the measure. Default [`IkMode::Exact`]: the paper's
    /// quadratic tables are off by up to a few millimetres (their recorded fit error), which
    /// is larger than the fitting error the measure is trying to see; exact mode costs about
    /// the same.
    pub mode: IkMode,
    /// The modGA (its `seed` and `parallel` fields are overridden by [`Self::seed`] and
    /// sequential evaluation: the parallelism is over digits).
    pub ga: GaParams,
    /// The local refinement after the GA.
    pub refine: RefineParams,
    /// A digit with fewer usable frames (tip and palm frame both available) is
    /// [`crate::Verdict::Undetermined`].
    pub min_frames: usize,
    /// Calibrate the five digits in parallel (rayon). Results are bit-identical either way.
    pub parallel: bool,
    /// Seed of the optimiser (each digit derives its own from it).
    pub seed: u64,
    /// Beyond the paper: when the set has three or more rigid palm markers and markers on
    /// the fingers' proximal phalanges, fit each digit's geometry functionally (MCP centre,
    /// flexion plane, link lengths and marker offsets), place the palm frame from the MCP
    /// centres and re-place the palm and link markers (see the crate docs).
    pub place_palm: bool,
    /// Beyond the paper: add the residuals of markers on the digit's links (at the posture
    /// the tip's inverse kinematics gives) to `E_fit`'s `Σ d` (and their digit lengths to
    /// `Σ l`). Without them a tip alone is reached exactly by any model that is large enough,
    /// which leaves the scales to the prior; with them the scales are determined by the data.
    pub link_markers: bool,
    /// Smallest range (radians) of the base or middle joint flexion seen in the fitted
    /// postures for a digit to count as flexing; below it the digit is
    /// [`crate::Verdict::Undetermined`]. Default 15°.
    pub min_flexion_range: f64,
    /// Smallest excursion of the tip marker in the palm frame (RMS distance from its mean
    /// position over the used frames), mm, for the digit to count as moving; below it the
    /// digit is [`crate::Verdict::Undetermined`]. Default 8 mm (measured: a grasp 25–45 mm;
    /// a still hand with 0.5 mm noise 1–4 mm with lien7's two-marker palm frame). Needed
    /// besides the flexion range because a nearly straight digit's fitted joint angles are
    /// very sensitive to noise (the tip distance is stationary there): a still hand's
    /// fitted ranges reach 15–25°.
    pub min_tip_excursion_mm: f64,
    /// Smallest rise of the measure from the optimum to each of its 8 neighbours at
    /// [`Self::flatness_step`] for the scales to count as determined (absolute; default
    /// 1e-6). The ratio prior and the size pull curve the measure, so this catches only
    /// degenerate measures; a digit that does not move is caught by
    /// [`Self::min_flexion_range`].
    pub min_cost_rise: f64,
    /// Step of the flatness check, in scale units (default 0.05).
    pub flatness_step: f64,
}

/// Default modGA of the calibration: population 16 (8 offspring per generation), at most
/// 15 generations, stall after 6; chosen for the 50 ms budget of five digits on one core
/// (see the crate docs, "Defaults").
pub fn default_ga() -> GaParams {
    GaParams {
        population: 16,
        replaced: 8,
        max_generations: 15,
        stall_generations: Some(6),
        stall_tolerance: 1e-9,
        ..GaParams::default()
    }
}

/// Default refinement: 60 evaluations, initial step 2 % of the box, tolerance 1e-5 of it.
pub fn default_refine() -> RefineParams {
    RefineParams {
        max_evaluations: 60,
        initial_step: 0.02,
        tolerance: 1e-5,
    }
}

impl Default for CalibrationParams {
    fn default() -> Self {
        CalibrationParams {
            weights: CostWeights::default(),
            scale_bounds: Interval::new(0.6, 1.4),
            mode: IkMode::Exact,
            ga: default_ga(),
            refine: default_refine(),
            min_frames: 10,
            parallel: true,
            seed: 0,
            place_palm: true,
            link_markers: true,
            min_flexion_range: 15f64.to_radians(),
            min_tip_excursion_mm: 8.0,
            min_cost_rise: 1e-6,
            flatness_step: 0.05,
        }
    }
}

fn check(
    name: &'static str,
    value: f64,
    ok: bool,
    requirement: &'static str,
) -> Result<(), CalibrationError> {
    if ok {
        Ok(())
    } else {
        Err(CalibrationError::InvalidParameter {
            name,
            value,
            requirement,
        })
    }
}

impl CostWeights {
    /// Checks that every weight is finite and `>= 0` and the tolerance finite and `> 0`.
    pub fn validate(&self) -> Result<(), CalibrationError> {
        for (name, v) in [
            ("weights.fit", self.fit),
            ("weights.mov", self.mov),
            ("weights.rat", self.rat),
            ("weights.ratio_lambda", self.ratio_lambda),
            ("weights.length_kappa", self.length_kappa),
            ("weights.size", self.size),
        ] {
            check(name, v, v.is_finite() && v >= 0.0, "finite and >= 0")?;
        }
        let t = self.length_tolerance;
        check(
            "weights.length_tolerance",
            t,
            t.is_finite() && t > 0.0,
            "finite and > 0",
        )?;
        if self.fit + self.mov + self.rat <= 0.0 {
            return Err(CalibrationError::InvalidParameter {
                name: "weights.fit + weights.mov + weights.rat",
                value: 0.0,
                requirement: "> 0",
            });
        }
        Ok(())
    }
}

impl CalibrationParams {
    /// Checks the parameters and returns the checked configuration [`crate::calibrate`] runs
    /// on (the GA and refinement parameters are checked by the genetic crate when the search
    /// starts).
    ///
    /// # Errors
    /// [`CalibrationError::InvalidParameter`] naming the first offending parameter.
    pub fn validate(&self) -> Result<CalibrationConfig, CalibrationError> {
        self.weights.validate()?;
        let Interval { min: lo, max: hi } = self.scale_bounds;
        let range = handpose_kinematics::model::SCALE_RANGE;
        check(
            "scale_bounds.min",
            lo,
            lo.is_finite() && lo >= range.0,
            "finite and >= 0.5 (the model's smallest scale)",
        )?;
        check(
            "scale_bounds.max",
            hi,
            hi.is_finite() && hi <= range.1 && hi > lo,
            "finite, > scale_bounds.min and <= 2.0 (the model's largest scale)",
        )?;
        check(
            "min_flexion_range",
            self.min_flexion_range,
            self.min_flexion_range.is_finite() && self.min_flexion_range >= 0.0,
            "finite and >= 0 (radians)",
        )?;
        check(
            "min_tip_excursion_mm",
            self.min_tip_excursion_mm,
            self.min_tip_excursion_mm.is_finite() && self.min_tip_excursion_mm >= 0.0,
            "finite and >= 0 (mm)",
        )?;
        check(
            "min_cost_rise",
            self.min_cost_rise,
            self.min_cost_rise.is_finite() && self.min_cost_rise >= 0.0,
            "finite and >= 0",
        )?;
        check(
            "flatness_step",
            self.flatness_step,
            self.flatness_step.is_finite() && self.flatness_step > 0.0,
            "finite and > 0",
        )?;
        Ok(CalibrationConfig {
            params: self.clone(),
        })
    }
}

/// Checked [`CalibrationParams`], made by [`CalibrationParams::validate`]: what
/// [`crate::calibrate`] and [`crate::DigitProblem::new`] run on (as the genetic crate's
/// `GaParams` → `GaConfig` and tracking's `TrackerParams` → `TrackerConfig`).
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationConfig {
    params: CalibrationParams,
}

impl CalibrationConfig {
    /// The checked parameters.
    #[must_use]
    pub fn params(&self) -> &CalibrationParams {
        &self.params
    }
}
