//! The calibration driver: palm frames, the per-digit searches (modGA + refinement) in
//! parallel, verdicts and marker residuals.

mod digit;
mod range;
mod residuals;
mod slide;

use handpose_kinematics::{
    Attachment, Digit, DigitChain, Digits, HandModel, MarkerSet, Scales, WristPose,
};
use handpose_markers::MarkerSequence;
use rayon::prelude::*;

use crate::cost::DigitProblem;
use crate::frames::{self, PalmMethod};
use crate::palm::{self, PalmPlacement};
use crate::{CalibrationConfig, CalibrationError, CalibrationParams, CostTerms};

use digit::{calibrate_digit, segment_verdicts};
use residuals::marker_residuals;

pub use digit::UndeterminedReason;
pub use range::{RangeFit, WidenedLimit};
pub use slide::SlideFit;

/// Whether the sequence determines a digit's scales.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// The scales are determined: the digit flexed enough and the measure has a clear minimum.
    Determined,
    /// The sequence does not determine the scales; the calibrated model keeps the start
    /// model's scales for this digit. The reason says why (too few frames, no flexion, a
    /// flat measure, no tip marker); its `Display` is the sentence MODEL.json records.
    Undetermined(UndeterminedReason),
}

impl Verdict {
    /// Whether this is [`Verdict::Determined`].
    #[must_use]
    pub fn is_determined(&self) -> bool {
        matches!(self, Verdict::Determined)
    }

    /// Why the scales are undetermined (`None` when determined).
    #[must_use]
    pub fn reason(&self) -> Option<&UndeterminedReason> {
        match self {
            Verdict::Determined => None,
            Verdict::Undetermined(reason) => Some(reason),
        }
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
    /// The scales at the minimum of the measure (reported even when undetermined; the
    /// calibrated model then keeps the start scales).
    pub scales: Scales,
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
    /// The base joint's slide with its flexion, fitted with the functional placement for a
    /// finger with a tip and a link marker ([`SlideFit`]); `None` otherwise (the model's
    /// slide is then the start model's).
    pub slide: Option<SlideFit>,
    /// The subject's range of motion: the joint limits widened beyond the average hand's
    /// where the sequence's frames show the digit there at its usual residual
    /// ([`RangeFit`]), with the functional placement and a tip and a link marker; `None`
    /// otherwise (the average hand's limits).
    pub range: Option<RangeFit>,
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

impl Calibration {
    /// Which zero a finger's abduction is measured from and why (the functional placement's
    /// [`palm::ZeroChoice`]); `None` for the thumb and without a placement.
    #[must_use]
    pub fn zero(&self, d: Digit) -> Option<&palm::ZeroChoice> {
        self.palm
            .as_ref()?
            .geometry
            .iter()
            .find(|g| g.digit == d)?
            .zero
            .as_ref()
    }
}

/// Calibrates the scales of `start` to a grasping sequence (paper §3).
///
/// The sequence's columns are matched to `markerset` by name; markers of the sequence not
/// in the set are ignored, markers of the set missing from the sequence (or from single
/// frames) are tolerated. A frame is used for a digit when the palm frame can be placed in
/// it and the digit's tip marker is visible.
///
/// # Errors
/// Invalid model or set; an empty sequence; a set or sequence without enough
/// palm markers; no frame in which the palm frame can be placed.
pub fn calibrate(
    sequence: &MarkerSequence,
    start: &HandModel,
    markerset: &MarkerSet,
    config: &CalibrationConfig,
) -> Result<Calibration, CalibrationError> {
    let params = config.params();
    start.validate()?;
    markerset.validate()?;
    frames::check_sequence(sequence)?;
    let columns = frames::match_columns(sequence, markerset);

    // Beyond the paper: place the palm frame and fit the digits' geometry functionally
    // when the set allows it.
    let Functional {
        mut set,
        placement,
        s1_placed,
        along_mm,
        model: geometry_start,
        local,
    } = functional_placement(sequence, &columns, markerset, start, params);
    let start_model = &geometry_start;
    let prior_model = prior_model(start_model, &local);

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
    let results = per_digit(params.parallel, run);
    let mut digits = digits_of(results)?;
    set_segment_verdicts(&mut digits, &set, placement.as_ref());
    let mut model = scaled_model(start_model, &digits)?;
    set_link_fractions(&mut set, &model, &along_mm)?;
    if placement.is_some() {
        let frames = DigitFrames {
            seq: sequence,
            columns: &columns,
            set: &set,
            poses: &poses,
            parallel: params.parallel,
        };
        beyond_the_paper(&frames, &mut model, &mut digits);
    }
    let marker_residuals = marker_residuals(sequence, &columns, &set, &model, &poses)?;
    Ok(Calibration {
        model,
        markerset: set,
        digits,
        palm: placement,
        marker_residuals,
        palm_frames,
    })
}

/// What the per-digit fits after the scales read: the sequence, its columns matched to the
/// set, the palm frames, and whether to fit the digits in parallel.
pub(super) struct DigitFrames<'a> {
    pub(super) seq: &'a MarkerSequence,
    pub(super) columns: &'a [Option<usize>],
    pub(super) set: &'a MarkerSet,
    pub(super) poses: &'a [Option<WristPose>],
    pub(super) parallel: bool,
}

/// `f` of every digit, in digit order, on the thread pool when `parallel`.
pub(super) fn per_digit<T: Send>(parallel: bool, f: impl Fn(Digit) -> T + Sync + Send) -> Vec<T> {
    if parallel {
        Digit::ALL.par_iter().map(|&d| f(d)).collect()
    } else {
        Digit::ALL.iter().map(|&d| f(d)).collect()
    }
}

/// Beyond the paper, with the functional placement: the fingers' base joints sliding with
/// their flexion ([`slide`]), then the subject's range of motion where the frames show it
/// ([`range`]), each written into `model` and reported in `digits`.
fn beyond_the_paper(
    frames: &DigitFrames,
    model: &mut HandModel,
    digits: &mut Digits<DigitCalibration>,
) {
    let slides = slide::fit_slides(frames, model);
    for (d, s) in Digit::ALL.into_iter().zip(slides) {
        digits.get_mut(d).slide = s;
    }
    let ranges = range::widen_limits(frames, model);
    for (d, r) in Digit::ALL.into_iter().zip(ranges) {
        digits.get_mut(d).range = r;
    }
}

/// Every digit's verdicts per segment ([`segment_verdicts`]).
fn set_segment_verdicts(
    digits: &mut Digits<DigitCalibration>,
    set: &MarkerSet,
    placement: Option<&PalmPlacement>,
) {
    for d in Digit::ALL {
        let has_link = crate::functional::link_marker(set, d).is_some();
        let geometry = placement.and_then(|p| p.geometry.iter().find(|g| g.digit == d));
        let c = digits.get_mut(d);
        c.segments = segment_verdicts(d, c, geometry, placement, has_link);
    }
}

/// The start model with the calibrated scales of every determined digit.
fn scaled_model(
    start_model: &HandModel,
    digits: &Digits<DigitCalibration>,
) -> Result<HandModel, CalibrationError> {
    let mut model = start_model.clone();
    for d in Digit::ALL {
        let c = digits.get(d);
        if c.verdict.is_determined() {
            model.set_scale(d, c.scales.s1, c.scales.s2)?;
        }
    }
    Ok(model)
}

/// What the functional placement gives the calibration (the set and start model unchanged
/// when it is not asked for or the set does not allow it).
struct Functional {
    /// The marker set, its palm and link markers re-placed.
    set: MarkerSet,
    placement: Option<PalmPlacement>,
    /// The hand's scale for the placed fingers.
    s1_placed: Digits<Option<f64>>,
    /// The link markers' places along their links, mm.
    along_mm: Vec<(usize, f64)>,
    /// The start model with the fitted digits' geometry.
    model: HandModel,
    /// The fitted digits' scales.
    local: Digits<Option<(f64, f64)>>,
}

/// Places the palm frame and fits the digits' geometry when `params` ask for it and the set
/// allows it (see [`crate::palm`]).
fn functional_placement(
    sequence: &MarkerSequence,
    columns: &[Option<usize>],
    markerset: &MarkerSet,
    start: &HandModel,
    params: &CalibrationParams,
) -> Functional {
    let mut out = Functional {
        set: markerset.clone(),
        placement: None,
        s1_placed: Digits::default(),
        along_mm: Vec::new(),
        model: start.clone(),
        local: Digits::default(),
    };
    if params.place_palm
        && let Some(p) = palm::place(sequence, columns, markerset, start)
    {
        out.set = p.markerset;
        out.along_mm = p.along_mm;
        out.s1_placed = p.placement.s1;
        out.model = p.model;
        for g in &p.placement.geometry {
            *out.local.get_mut(g.digit) = Some(g.scales.pair());
        }
        out.placement = Some(p.placement);
    }
    out
}

/// The priors of the measure: the start hand, with a functionally fit digit's own geometry
/// at its fitted scales as its "average" (so the ratio and length terms are centred on it).
fn prior_model(start_model: &HandModel, local: &Digits<Option<(f64, f64)>>) -> HandModel {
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
    prior_model
}

/// The five digits' results in digit order, the first error if any.
fn digits_of(
    results: Vec<Result<DigitCalibration, CalibrationError>>,
) -> Result<Digits<DigitCalibration>, CalibrationError> {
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
    Ok(Digits {
        thumb: next()?,
        index: next()?,
        middle: next()?,
        ring: next()?,
        little: next()?,
    })
}

/// Link markers placed in mm get their fraction of the calibrated link.
fn set_link_fractions(
    set: &mut MarkerSet,
    model: &HandModel,
    along_mm: &[(usize, f64)],
) -> Result<(), CalibrationError> {
    for &(i, mm) in along_mm {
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
    Ok(())
}

/// The paper's accuracy measure `E(i) = ½ Σ_j |l'_ij − l_ij| / l_ij` (§5a) of digit `d`:
/// the mean relative error of the two segment lengths of `calibrated` against `truth`.
#[must_use]
pub fn segment_length_error(calibrated: &HandModel, truth: &HandModel, d: Digit) -> f64 {
    let (a1, a2) = calibrated.segment_lengths_mm(d);
    let (b1, b2) = truth.segment_lengths_mm(d);
    0.5 * ((a1 - b1).abs() / b1 + (a2 - b2).abs() / b2)
}
