//! One digit's scale search (modGA and refinement) and the verdicts on its scales and segments.

use handpose_genetic::{Bounds, minimize, refine};
use handpose_kinematics::glam::DVec3;
use handpose_kinematics::{Digit, HandModel, Interval, Scales};

use crate::cost::{DigitProblem, segment_lengths};
use crate::palm::PalmPlacement;
use crate::{CalibrationError, CalibrationParams, CostTerms};

use super::{DigitCalibration, SegmentVerdict, Verdict};

/// The seed of a digit's search, derived from the calibration seed.
fn digit_seed(seed: u64, d: Digit) -> u64 {
    seed.wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(0xD1B5_4A32_D192_ED03u64.wrapping_mul(d.index() as u64 + 1))
}

/// The per-segment verdicts of a digit (see [`SegmentVerdict`]).
pub(super) fn segment_verdicts(
    d: Digit,
    c: &DigitCalibration,
    geometry: Option<&crate::GeometryFit>,
    placement: Option<&PalmPlacement>,
    has_link: bool,
) -> [SegmentVerdict; 2] {
    // A functionally fit digit's lengths are its fitted geometry's whatever the measure's
    // verdict (which judges the paper's measure around them).
    if !c.verdict.is_determined() && geometry.is_none() {
        let why = c
            .verdict
            .reason()
            .map(ToString::to_string)
            .unwrap_or_default();
        return [
            SegmentVerdict::from_prior(format!("start model: {why}")),
            SegmentVerdict::from_prior(format!("start model: {why}")),
        ];
    }
    match (geometry, placement) {
        (Some(g), Some(p)) => {
            let first = if d.is_thumb() {
                format!(
                    "the metacarpal lies below the thumb's markers: the average hand's at the hand's scale {:.3}",
                    p.hand_scale
                )
            } else {
                format!(
                    "no wrist or forearm marker: the wrist is placed with the average hand's MCP layout at the hand's scale {:.3} (from the phalanges)",
                    p.hand_scale
                )
            };
            let second = match &g.phalanges_from_prior {
                None => SegmentVerdict {
                    determined: true,
                    rel_se: Some(g.phalanx_rel_se).filter(|v| v.is_finite()),
                    reason: String::new(),
                },
                Some(why) => SegmentVerdict {
                    determined: false,
                    rel_se: Some(g.phalanx_rel_se).filter(|v| v.is_finite()),
                    reason: why.clone(),
                },
            };
            [SegmentVerdict::from_prior(first), second]
        }
        _ if !has_link => {
            let why = "a tip marker alone gives the digit's reach; the split between the segments comes from the ratio prior".to_string();
            [
                SegmentVerdict::from_prior(why.clone()),
                SegmentVerdict::from_prior(why),
            ]
        }
        _ => {
            // Link markers with the set's own palm placement: the measure's minimum.
            let ok = SegmentVerdict {
                determined: true,
                rel_se: None,
                reason: String::new(),
            };
            [ok.clone(), ok]
        }
    }
}

/// Why the sequence does not determine a digit's scales ([`Verdict::Undetermined`]); the
/// `Display` is the sentence `calibrate` prints and MODEL.json records, with the numbers.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum UndeterminedReason {
    /// The marker set has no tip marker for the digit.
    NoTipMarker {
        /// The digit.
        digit: Digit,
    },
    /// Fewer frames show the tip with the palm frame than
    /// [`crate::CalibrationParams::min_frames`].
    TooFewFrames {
        /// The digit.
        digit: Digit,
        /// Frames that show the tip with the palm frame.
        frames: usize,
        /// Frames needed (at least 1).
        needed: usize,
    },
    /// The measure is not finite at the search's best point.
    NonFiniteMeasure {
        /// The best point.
        scales: Scales,
    },
    /// The tip barely moves in the palm frame
    /// ([`crate::CalibrationParams::min_tip_excursion_mm`]).
    TipStill {
        /// The digit.
        digit: Digit,
        /// RMS distance of the tip from its mean position in the palm frame, mm.
        excursion_mm: f64,
        /// Frames used.
        frames: usize,
        /// The excursion needed, mm.
        needed_mm: f64,
    },
    /// The fitted flexion ranges are small ([`crate::CalibrationParams::min_flexion_range`]).
    NoFlexion {
        /// The digit.
        digit: Digit,
        /// Range of the base joint's flexion, radians.
        base_range: f64,
        /// Range of the middle joint's flexion, radians.
        middle_range: f64,
        /// Frames used.
        frames: usize,
        /// The range needed, radians.
        needed: f64,
    },
    /// The measure is flat around its minimum ([`crate::CalibrationParams::min_cost_rise`]).
    FlatMeasure {
        /// The minimum.
        scales: Scales,
        /// The smallest rise to a neighbour at the flatness step.
        rise: f64,
        /// The measure at the minimum.
        value: f64,
        /// The flatness step, in scale units.
        step: f64,
    },
}

impl std::fmt::Display for UndeterminedReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            UndeterminedReason::NoTipMarker { digit } => {
                write!(f, "the marker set has no {} tip marker", digit.name())
            }
            UndeterminedReason::TooFewFrames {
                digit,
                frames,
                needed,
            } => write!(
                f,
                "only {frames} frame(s) show the {} tip with the palm frame; at least {needed} are needed",
                digit.name()
            ),
            UndeterminedReason::NonFiniteMeasure {
                scales: Scales { s1, s2 },
            } => write!(
                f,
                "the measure is not finite at its best point ({s1:.4}, {s2:.4})"
            ),
            UndeterminedReason::TipStill {
                digit,
                excursion_mm,
                frames,
                needed_mm,
            } => write!(
                f,
                "the {} never flexes: its tip stays within {excursion_mm:.1} mm (RMS) of its mean position in the palm frame over {frames} frames (need {needed_mm} mm)",
                digit.name()
            ),
            UndeterminedReason::NoFlexion {
                digit,
                base_range,
                middle_range,
                frames,
                needed,
            } => write!(
                f,
                "the {} never flexes: base-joint range {:.1}°, middle-joint range {:.1}° over {frames} frames (need {:.1}°)",
                digit.name(),
                base_range.to_degrees(),
                middle_range.to_degrees(),
                needed.to_degrees()
            ),
            UndeterminedReason::FlatMeasure {
                scales: Scales { s1, s2 },
                rise,
                value,
                step,
            } => write!(
                f,
                "the measure is flat around its minimum at ({s1:.4}, {s2:.4}): it rises by only {rise:.2e} (value {value:.3e}) at a step of {step}"
            ),
        }
    }
}

/// Searches one digit's scales and judges them.
pub(super) fn calibrate_digit(
    problem: Option<&DigitProblem>,
    start: &HandModel,
    d: Digit,
    s1_placed: Option<f64>,
    local: Option<(f64, f64)>,
    params: &CalibrationParams,
) -> Result<DigitCalibration, CalibrationError> {
    let start_scales = start.scale(d);
    let g = start.digits.get(d);
    let idle = |frames: usize, cost: CostTerms, verdict: Verdict| DigitCalibration {
        scales: start_scales.into(),
        segment_lengths_mm: segment_lengths(g, start_scales.0, start_scales.1),
        cost,
        frames_used: frames,
        flexion_range: (0.0, 0.0),
        tip_excursion_mm: 0.0,
        cost_rise: f64::NAN,
        evaluations: 0,
        verdict,
        segments: Default::default(),
        slide: None,
        range: None,
    };
    let Some(problem) = problem else {
        return Ok(idle(
            0,
            CostTerms::default(),
            Verdict::Undetermined(UndeterminedReason::NoTipMarker { digit: d }),
        ));
    };
    let frames = problem.frames().len();
    if frames < params.min_frames.max(1) {
        let cost = problem.cost(start_scales.0, start_scales.1);
        return Ok(idle(
            frames,
            cost,
            Verdict::Undetermined(UndeterminedReason::TooFewFrames {
                digit: d,
                frames,
                needed: params.min_frames.max(1),
            }),
        ));
    }
    let ((s1, s2), evaluations, bounds) =
        search_scales(problem, start_scales, d, s1_placed, local, params)?;
    let mut base = (f64::INFINITY, f64::NEG_INFINITY);
    let mut mid = (f64::INFINITY, f64::NEG_INFINITY);
    let cost = problem.evaluate(s1, s2, |_, sol| {
        let f = sol.angles.flex;
        base = (base.0.min(f[0]), base.1.max(f[0]));
        mid = (mid.0.min(f[1]), mid.1.max(f[1]));
    });
    let flexion_range = ((base.1 - base.0).max(0.0), (mid.1 - mid.0).max(0.0));
    let tip_excursion_mm = tip_excursion(problem);
    // A functionally fit digit's scales minimise the least-squares fit of all its markers,
    // not this measure: there the check asks only that the measure be sensitive to them.
    let cost_rise = flatness(
        problem,
        &bounds,
        (s1, s2),
        cost.total,
        params.flatness_step,
        local.is_some(),
    );
    let verdict = judge(
        d,
        (s1, s2),
        &cost,
        frames,
        tip_excursion_mm,
        flexion_range,
        cost_rise,
        params,
    );
    Ok(DigitCalibration {
        scales: Scales::new(s1, s2),
        segment_lengths_mm: segment_lengths(g, s1, s2),
        cost,
        frames_used: frames,
        flexion_range,
        tip_excursion_mm,
        cost_rise,
        evaluations,
        verdict,
        segments: Default::default(),
        slide: None,
        range: None,
    })
}

/// The scales of digit `d`: a functionally fit digit's own (`local`), else the measure's
/// minimum (modGA, then refinement). Returns them, the evaluations spent and the box of the
/// flatness check.
fn search_scales(
    problem: &DigitProblem,
    start_scales: (f64, f64),
    d: Digit,
    s1_placed: Option<f64>,
    local: Option<(f64, f64)>,
    params: &CalibrationParams,
) -> Result<((f64, f64), usize, Bounds), CalibrationError> {
    let Interval { min: lo, max: hi } = params.scale_bounds;
    let (lo1, hi1) = (lo, hi);
    let search = Bounds::new(vec![lo1, lo], vec![hi1.max(lo1), hi])?;
    Ok(match local {
        // A functionally fit digit: its geometry, scales included, is the subject's own
        // (fit to all its markers); the scale search has nothing left to find. The
        // flatness check runs in the model's whole scale range about it.
        Some(found) => {
            let r = handpose_kinematics::model::SCALE_RANGE;
            (found, 0, Bounds::new(vec![r.0, r.0], vec![r.1, r.1])?)
        }
        None => {
            let mut ga = params.ga.clone();
            ga.seed = digit_seed(params.seed, d);
            ga.parallel = false;
            let config = ga.validate(&search)?;
            let objective = |x: &[f64]| problem.cost(x[0], x[1]).total;
            let seed_point = vec![
                s1_placed.unwrap_or(start_scales.0).clamp(lo1, hi1.max(lo1)),
                start_scales.1.clamp(lo, hi),
            ];
            let found = minimize(objective, &search, &config, &[seed_point])?;
            let polished = refine(objective, &search, &found.best, &params.refine)?;
            (
                (polished.best[0], polished.best[1]),
                found.evaluations + polished.evaluations,
                search,
            )
        }
    })
}

/// RMS distance of the tip marker from its mean position in the palm frame, mm.
fn tip_excursion(problem: &DigitProblem) -> f64 {
    let tips = problem.tips();
    let mean_tip = tips.iter().copied().sum::<DVec3>() / tips.len().max(1) as f64;
    (tips
        .iter()
        .map(|p| (*p - mean_tip).length_squared())
        .sum::<f64>()
        / tips.len().max(1) as f64)
        .sqrt()
}

/// Whether the search's scales `(s1, s2)` of digit `d` are determined (see [`Verdict`]).
#[allow(clippy::too_many_arguments)]
fn judge(
    d: Digit,
    (s1, s2): (f64, f64),
    cost: &CostTerms,
    frames: usize,
    tip_excursion_mm: f64,
    flexion_range: (f64, f64),
    cost_rise: f64,
    params: &CalibrationParams,
) -> Verdict {
    let scales = Scales::new(s1, s2);
    let reason = if !cost.total.is_finite() {
        UndeterminedReason::NonFiniteMeasure { scales }
    } else if tip_excursion_mm < params.min_tip_excursion_mm {
        UndeterminedReason::TipStill {
            digit: d,
            excursion_mm: tip_excursion_mm,
            frames,
            needed_mm: params.min_tip_excursion_mm,
        }
    } else if flexion_range.0.max(flexion_range.1) < params.min_flexion_range {
        UndeterminedReason::NoFlexion {
            digit: d,
            base_range: flexion_range.0,
            middle_range: flexion_range.1,
            frames,
            needed: params.min_flexion_range,
        }
    } else if cost_rise < params.min_cost_rise {
        UndeterminedReason::FlatMeasure {
            scales,
            rise: cost_rise,
            value: cost.total,
            step: params.flatness_step,
        }
    } else {
        return Verdict::Determined;
    };
    Verdict::Undetermined(reason)
}

/// Smallest rise of the measure from `best` to its 8 neighbours at `step`
/// (clamped into the box; neighbours that coincide with `best` are skipped); with
/// `absolute`, the smallest change.
fn flatness(
    problem: &DigitProblem,
    bounds: &Bounds,
    best: (f64, f64),
    value: f64,
    step: f64,
    absolute: bool,
) -> f64 {
    let mut rise = f64::INFINITY;
    for (a, b) in [
        (1.0, 0.0),
        (-1.0, 0.0),
        (0.0, 1.0),
        (0.0, -1.0),
        (1.0, 1.0),
        (-1.0, -1.0),
        (1.0, -1.0),
        (-1.0, 1.0),
    ] {
        let mut x = [best.0 + a * step, best.1 + b * step];
        bounds.clamp(&mut x);
        if (x[0] - best.0).abs() < 0.25 * step && (x[1] - best.1).abs() < 0.25 * step {
            continue;
        }
        let c = problem.cost(x[0], x[1]).total;
        rise = rise.min(if absolute {
            (c - value).abs()
        } else {
            c - value
        });
    }
    rise
}
