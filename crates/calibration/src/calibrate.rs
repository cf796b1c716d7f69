//! The calibration driver: palm frames, the per-digit searches (modGA + refinement) in
//! parallel, verdicts and marker residuals.

use handpose_genetic::{Bounds, minimize, refine};
use handpose_kinematics::glam::DVec3;
use handpose_kinematics::{
    Attachment, Digit, DigitAngles, DigitChain, Digits, HandModel, MarkerSet, WristPose,
};
use handpose_markers::MarkerSequence;
use rayon::prelude::*;

use crate::cost::{DigitProblem, segment_lengths};
use crate::frames::{self, PalmMethod};
use crate::functional::{ChainPoint, fit_posture, solve_frame};
use crate::palm::{self, PalmPlacement};
use crate::{CalibrationError, CalibrationParams, CostTerms};

/// Whether the sequence determines a digit's scales.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// The scales are determined: the digit flexed enough and the measure has a clear minimum.
    Determined,
    /// The sequence does not determine the scales; the calibrated model keeps the start
    /// model's scales for this digit. The reason says why (too few frames, no flexion, a
    /// flat measure, no tip marker).
    Undetermined {
        /// Why, in words, with the numbers.
        reason: String,
    },
}

impl Verdict {
    /// Whether this is [`Verdict::Determined`].
    pub fn is_determined(&self) -> bool {
        matches!(self, Verdict::Determined)
    }
}

/// Whether the data pin one segment length of a digit (issue #10: within 2 %).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SegmentVerdict {
    /// The data pin the length within the tolerance (twice its relative standard error
    /// at most 2 %); otherwise the length is taken from the prior.
    pub determined: bool,
    /// The length's relative standard error when measured.
    pub rel_se: Option<f64>,
    /// Where the length comes from, in words (empty when determined).
    pub reason: String,
}

impl SegmentVerdict {
    fn from_prior(reason: String) -> SegmentVerdict {
        SegmentVerdict {
            determined: false,
            rel_se: None,
            reason,
        }
    }

    /// `determined` or `from prior (reason)`, as the summaries print it.
    pub fn describe(&self) -> String {
        if let (true, Some(se)) = (self.determined, self.rel_se) {
            format!("determined (±{:.1} %)", 200.0 * se)
        } else if self.determined {
            "determined".to_string()
        } else {
            format!("from prior ({})", self.reason)
        }
    }
}

/// The calibration of one digit.
#[derive(Debug, Clone, PartialEq)]
pub struct DigitCalibration {
    /// The scales `(s1, s2)` at the minimum of the measure (reported even when
    /// undetermined; the calibrated model then keeps the start scales).
    pub scales: (f64, f64),
    /// The two segment lengths at these scales, mm (`HandModel::segment_lengths_mm`).
    pub segment_lengths_mm: (f64, f64),
    /// The measure and its terms at these scales.
    pub cost: CostTerms,
    /// Frames used: the palm frame and the digit's tip marker both available.
    pub frames_used: usize,
    /// Ranges of the base and middle joint flexion over the fitted postures, radians.
    pub flexion_range: (f64, f64),
    /// RMS distance of the tip marker from its mean position in the palm frame over the
    /// used frames, mm.
    pub tip_excursion_mm: f64,
    /// Smallest rise of the measure from the minimum to its 8 neighbours at the flatness
    /// step (NaN when not computed).
    pub cost_rise: f64,
    /// Objective evaluations spent (GA + refinement).
    pub evaluations: usize,
    /// Whether the data determine the scales.
    pub verdict: Verdict,
    /// Per segment (below and above the MP joint): whether the data pin its length.
    pub segments: [SegmentVerdict; 2],
}

/// The fit of one marker with the calibrated model, over the frames where it was observed
/// and the palm frame placed.
#[derive(Debug, Clone, PartialEq)]
pub struct MarkerResidual {
    /// Marker name.
    pub name: String,
    /// Mean distance between the model's marker and the observation, mm.
    pub mean_mm: f64,
    /// Largest distance, mm.
    pub max_mm: f64,
    /// Frames observed (and fitted).
    pub frames: usize,
}

/// The result of [`calibrate`].
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// The start model with the calibrated scales of every determined digit; with the
    /// functional placement, the functionally fit digits' geometry (base joint, rest
    /// direction, dorsal normal, links, tip marker) and scales (see the crate docs).
    pub model: HandModel,
    /// The marker set; with the functional placement, its palm markers re-placed in the
    /// found palm frame and its link markers' offsets (`along_fraction`, `dorsal_mm`) set
    /// from the fitted geometry.
    pub markerset: MarkerSet,
    /// Per digit.
    pub digits: Digits<DigitCalibration>,
    /// The beyond-paper palm placement, when it was asked for and the set allows it.
    pub palm: Option<PalmPlacement>,
    /// Per marker of `markerset`, in its order: the calibrated model's fit.
    pub marker_residuals: Vec<MarkerResidual>,
    /// Frames in which the palm frame could be placed.
    pub palm_frames: usize,
}

/// The seed of a digit's search, derived from the calibration seed.
fn digit_seed(seed: u64, d: Digit) -> u64 {
    seed.wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(0xD1B5_4A32_D192_ED03u64.wrapping_mul(d.index() as u64 + 1))
}

/// Calibrates the scales of `start` to a grasping sequence (paper §3).
///
/// The sequence's columns are matched to `markerset` by name; markers of the sequence not
/// in the set are ignored, markers of the set missing from the sequence (or from single
/// frames) are tolerated. A frame is used for a digit when the palm frame can be placed in
/// it and the digit's tip marker is visible.
///
/// # Errors
/// Invalid parameters, model or set; an empty sequence; a set or sequence without enough
/// palm markers; no frame in which the palm frame can be placed.
pub fn calibrate(
    sequence: &MarkerSequence,
    start: &HandModel,
    markerset: &MarkerSet,
    params: &CalibrationParams,
) -> Result<Calibration, CalibrationError> {
    params.validate()?;
    start.validate()?;
    markerset.validate()?;
    frames::check_sequence(sequence)?;
    let columns = frames::match_columns(sequence, markerset);

    // Beyond the paper: place the palm frame and fit the digits' geometry functionally
    // when the set allows it.
    let mut set = markerset.clone();
    let mut placement = None;
    let mut s1_placed: Digits<Option<f64>> = Digits::default();
    let mut along_mm: Vec<(usize, f64)> = Vec::new();
    let mut geometry_start = start.clone();
    let mut local: Digits<Option<(f64, f64)>> = Digits::default();
    if params.place_palm
        && let Some(p) = palm::place(sequence, &columns, markerset, start)
    {
        set = p.markerset;
        along_mm = p.along_mm;
        s1_placed = p.placement.s1;
        geometry_start = p.model;
        for g in &p.placement.geometry {
            *local.get_mut(g.digit) = Some(g.scales);
        }
        placement = Some(p.placement);
    }
    let start_model = &geometry_start;
    // The priors of the measure: the start hand, with a functionally fit digit's own
    // geometry at its fitted scales as its "average" (so the ratio and length terms are
    // centred on it).
    let mut prior_model = start_model.clone();
    for d in Digit::ALL {
        if let Some((s1, s2)) = *local.get(d) {
            let g = prior_model.digits.get_mut(d);
            g.base_mm = (g.base_mm.0 * s1, g.base_mm.1 * s1, g.base_mm.2 * s1);
            let s0 = match g.link0_scale {
                handpose_kinematics::ScaleGroup::S1 => s1,
                handpose_kinematics::ScaleGroup::S2 => s2,
            };
            g.links_mm = (g.links_mm.0 * s0, g.links_mm.1 * s2, g.links_mm.2 * s2);
            *prior_model.scales.get_mut(d) = (1.0, 1.0);
        }
    }

    let method = PalmMethod::choose(sequence, &set, start, &columns)?;
    let (poses, palm_marker_frames) = frames::palm_poses(sequence, &columns, &method, start.side);
    let palm_frames = poses.iter().filter(|p| p.is_some()).count();
    if palm_frames == 0 {
        return Err(CalibrationError::NoPalmFrames {
            frames: sequence.frame_count(),
            needed: method.needs(&set),
            markers: method.marker_names(&set),
            palm_frames: palm_marker_frames,
        });
    }

    let mut problems = Vec::with_capacity(5);
    for d in Digit::ALL {
        problems.push(if set.tip_of(d).is_some() {
            Some(DigitProblem::from_poses(
                sequence,
                start_model,
                &prior_model,
                &set,
                &columns,
                &poses,
                d,
                params,
                &along_mm,
            )?)
        } else {
            None
        });
    }
    let run = |d: Digit| -> Result<DigitCalibration, CalibrationError> {
        calibrate_digit(
            problems[d.index()].as_ref(),
            start_model,
            d,
            *s1_placed.get(d),
            *local.get(d),
            params,
        )
    };
    let results: Vec<Result<DigitCalibration, CalibrationError>> = if params.parallel {
        Digit::ALL.par_iter().map(|&d| run(d)).collect()
    } else {
        Digit::ALL.iter().map(|&d| run(d)).collect()
    };
    let mut out = Vec::with_capacity(5);
    for r in results {
        out.push(r?);
    }
    let mut it = out.into_iter();
    let mut next = || {
        it.next().ok_or(CalibrationError::Model(
            handpose_kinematics::KinematicsError::Internal("digit count"),
        ))
    };
    let digits = Digits {
        thumb: next()?,
        index: next()?,
        middle: next()?,
        ring: next()?,
        little: next()?,
    };

    let mut digits = digits;
    for d in Digit::ALL {
        let has_link = crate::functional::link_marker(&set, d).is_some();
        let geometry = placement
            .as_ref()
            .and_then(|p| p.geometry.iter().find(|g| g.digit == d));
        let c = digits.get_mut(d);
        c.segments = segment_verdicts(d, c, geometry, placement.as_ref(), has_link);
    }
    let mut model = start_model.clone();
    for d in Digit::ALL {
        let c = digits.get(d);
        if c.verdict.is_determined() {
            model.set_scale(d, c.scales.0, c.scales.1)?;
        }
    }
    // Link markers placed in mm get their fraction of the calibrated link.
    for &(i, mm) in &along_mm {
        if let Attachment::Link {
            digit,
            link,
            along_fraction,
            ..
        } = &mut set.markers[i].attach
        {
            let chain = DigitChain::new(
                *digit,
                model.digits.get(*digit),
                model.scale(*digit).0,
                model.scale(*digit).1,
            )?;
            let l = chain.links()[(*link).min(2)];
            if l > 0.0 {
                *along_fraction = mm / l;
            }
        }
    }
    let marker_residuals = marker_residuals(sequence, &columns, &set, &model, &poses, params)?;
    Ok(Calibration {
        model,
        markerset: set,
        digits,
        palm: placement,
        marker_residuals,
        palm_frames,
    })
}

/// The per-segment verdicts of a digit (see [`SegmentVerdict`]).
fn segment_verdicts(
    d: Digit,
    c: &DigitCalibration,
    geometry: Option<&crate::GeometryFit>,
    placement: Option<&PalmPlacement>,
    has_link: bool,
) -> [SegmentVerdict; 2] {
    // A functionally fit digit's lengths are its fitted geometry's whatever the measure's
    // verdict (which judges the paper's measure around them).
    if !c.verdict.is_determined() && geometry.is_none() {
        let why = match &c.verdict {
            Verdict::Undetermined { reason } => reason.clone(),
            Verdict::Determined => String::new(),
        };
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

fn undetermined(reason: String) -> Verdict {
    Verdict::Undetermined { reason }
}

/// Searches one digit's scales and judges them.
fn calibrate_digit(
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
        scales: start_scales,
        segment_lengths_mm: segment_lengths(g, start_scales.0, start_scales.1),
        cost,
        frames_used: frames,
        flexion_range: (0.0, 0.0),
        tip_excursion_mm: 0.0,
        cost_rise: f64::NAN,
        evaluations: 0,
        verdict,
        segments: Default::default(),
    };
    let Some(problem) = problem else {
        return Ok(idle(
            0,
            CostTerms::default(),
            undetermined(format!("the marker set has no {} tip marker", d.name())),
        ));
    };
    let frames = problem.frames().len();
    if frames < params.min_frames.max(1) {
        let cost = problem.cost(start_scales.0, start_scales.1);
        return Ok(idle(
            frames,
            cost,
            undetermined(format!(
                "only {frames} frame(s) show the {} tip with the palm frame; at least {} are needed",
                d.name(),
                params.min_frames.max(1)
            )),
        ));
    }
    let (lo, hi) = params.scale_bounds;
    let (lo1, hi1) = (lo, hi);
    let search = Bounds::new(vec![lo1, lo], vec![hi1.max(lo1), hi])?;
    let ((s1, s2), evaluations, bounds) = match local {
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
    };
    let mut base = (f64::INFINITY, f64::NEG_INFINITY);
    let mut mid = (f64::INFINITY, f64::NEG_INFINITY);
    let cost = problem.evaluate(s1, s2, |_, sol| {
        let f = sol.angles.flex;
        base = (base.0.min(f[0]), base.1.max(f[0]));
        mid = (mid.0.min(f[1]), mid.1.max(f[1]));
    });
    let flexion_range = ((base.1 - base.0).max(0.0), (mid.1 - mid.0).max(0.0));
    let tips = problem.tips();
    let mean_tip = tips.iter().copied().sum::<DVec3>() / tips.len().max(1) as f64;
    let tip_excursion_mm = (tips
        .iter()
        .map(|p| (*p - mean_tip).length_squared())
        .sum::<f64>()
        / tips.len().max(1) as f64)
        .sqrt();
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
    let verdict = if !cost.total.is_finite() {
        undetermined(format!(
            "the measure is not finite at its best point ({s1:.4}, {s2:.4})"
        ))
    } else if tip_excursion_mm < params.min_tip_excursion_mm {
        undetermined(format!(
            "the {} never flexes: its tip stays within {tip_excursion_mm:.1} mm (RMS) of its mean position in the palm frame over {frames} frames (need {} mm)",
            d.name(),
            params.min_tip_excursion_mm
        ))
    } else if flexion_range.0.max(flexion_range.1) < params.min_flexion_range {
        undetermined(format!(
            "the {} never flexes: base-joint range {:.1}°, middle-joint range {:.1}° over {frames} frames (need {:.1}°)",
            d.name(),
            flexion_range.0.to_degrees(),
            flexion_range.1.to_degrees(),
            params.min_flexion_range.to_degrees()
        ))
    } else if cost_rise < params.min_cost_rise {
        undetermined(format!(
            "the measure is flat around its minimum at ({s1:.4}, {s2:.4}): it rises by only {:.2e} (value {:.3e}) at a step of {}",
            cost_rise, cost.total, params.flatness_step
        ))
    } else {
        Verdict::Determined
    };
    Ok(DigitCalibration {
        scales: (s1, s2),
        segment_lengths_mm: segment_lengths(g, s1, s2),
        cost,
        frames_used: frames,
        flexion_range,
        tip_excursion_mm,
        cost_rise,
        evaluations,
        verdict,
        segments: Default::default(),
    })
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

/// Per marker: the calibrated model's fit over the frames with a palm frame. Each digit's
/// posture is the one that fits all its seen markers best (least squares, as a tracker
/// fitting every marker does), started from the tip's inverse kinematics when the tip is
/// seen and from the previous frame's posture otherwise.
fn marker_residuals(
    seq: &MarkerSequence,
    columns: &[Option<usize>],
    set: &MarkerSet,
    model: &HandModel,
    poses: &[Option<WristPose>],
    params: &CalibrationParams,
) -> Result<Vec<MarkerResidual>, CalibrationError> {
    let side = model.side;
    let mut chains = Vec::with_capacity(5);
    for d in Digit::ALL {
        let (s1, s2) = model.scale(d);
        chains.push(DigitChain::new(d, model.digits.get(d), s1, s2)?);
    }
    let mut acc: Vec<(f64, f64, usize)> = vec![(0.0, 0.0, 0); set.markers.len()];
    let tips: Vec<Option<usize>> = Digit::ALL.iter().map(|&d| set.tip_of(d)).collect();
    // Per digit: its link markers (set index, place on the chain).
    let links: Vec<Vec<(usize, ChainPoint)>> = Digit::ALL
        .iter()
        .map(|&d| {
            let c = &chains[d.index()];
            set.markers
                .iter()
                .enumerate()
                .filter_map(|(i, m)| match m.attach {
                    Attachment::Link {
                        digit,
                        link,
                        along_fraction,
                        dorsal_mm,
                    } if digit == d => {
                        let l = link.min(2);
                        Some((
                            i,
                            ChainPoint::Link(l, along_fraction * c.links()[l], dorsal_mm),
                        ))
                    }
                    _ => None,
                })
                .collect()
        })
        .collect();
    let mut previous: [Option<DigitAngles>; 5] = [None; 5];
    let mut points = Vec::new();
    for (k, pose) in poses.iter().enumerate() {
        let Some(pose) = pose else {
            previous = [None; 5];
            continue;
        };
        let mut angles: [Option<DigitAngles>; 5] = [None; 5];
        for d in Digit::ALL {
            let c = &chains[d.index()];
            points.clear();
            for &(i, p) in &links[d.index()] {
                if let Some(w) = frames::sample(seq, k, columns[i]) {
                    points.push((p, frames::to_palm(side, pose, w)));
                }
            }
            let tip = tips[d.index()]
                .and_then(|t| frames::sample(seq, k, columns[t]))
                .map(|w| frames::to_palm(side, pose, w));
            let start = match tip {
                Some(t) => {
                    let first = points.first().map(|&(p, q)| (p, q));
                    let marker = match first {
                        Some((ChainPoint::Link(l, a, b), _)) => (l, a, b),
                        _ => (0, 0.0, 0.0),
                    };
                    let Some((a, ..)) = solve_frame(c, marker, t, first.map(|f| f.1)) else {
                        continue;
                    };
                    points.push((ChainPoint::Tip, t));
                    a
                }
                None if points.is_empty() => continue,
                None => previous[d.index()].unwrap_or_else(|| c.rest()),
            };
            let _ = params;
            angles[d.index()] = Some(if points.len() > 1 || tip.is_none() {
                fit_posture(c, &points, &start)
            } else {
                start
            });
        }
        previous = angles;
        for (i, m) in set.markers.iter().enumerate() {
            let Some(w) = frames::sample(seq, k, columns[i]) else {
                continue;
            };
            let e = match m.attach {
                Attachment::Palm { position_mm: p } => {
                    let q = pose.to_world(side.mirror(DVec3::new(p.0, p.1, p.2)));
                    Some((q - w).length())
                }
                Attachment::Tip(d) => angles[d.index()].map(|a| {
                    (chains[d.index()].tip_marker(&a) - frames::to_palm(side, pose, w)).length()
                }),
                Attachment::Link {
                    digit,
                    link,
                    along_fraction,
                    dorsal_mm,
                } => angles[digit.index()].map(|a| {
                    let c = &chains[digit.index()];
                    let along = along_fraction * c.links()[link.min(2)];
                    let q = c.link_point(&a, link, along, dorsal_mm);
                    (q - frames::to_palm(side, pose, w)).length()
                }),
            };
            if let Some(e) = e {
                let a = &mut acc[i];
                a.0 += e;
                a.1 = a.1.max(e);
                a.2 += 1;
            }
        }
    }
    Ok(set
        .markers
        .iter()
        .zip(acc)
        .map(|(m, (sum, max, n))| MarkerResidual {
            name: m.name.clone(),
            mean_mm: if n > 0 { sum / n as f64 } else { f64::NAN },
            max_mm: if n > 0 { max } else { f64::NAN },
            frames: n,
        })
        .collect())
}

/// The paper's accuracy measure `E(i) = ½ Σ_j |l'_ij − l_ij| / l_ij` (§5a) of digit `d`:
/// the mean relative error of the two segment lengths of `calibrated` against `truth`.
pub fn calibration_error(calibrated: &HandModel, truth: &HandModel, d: Digit) -> f64 {
    let (a1, a2) = calibrated.segment_lengths_mm(d);
    let (b1, b2) = truth.segment_lengths_mm(d);
    0.5 * ((a1 - b1).abs() / b1 + (a2 - b2).abs() / b2)
}
