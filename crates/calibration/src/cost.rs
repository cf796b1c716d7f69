//! The paper's calibration measure for one digit (eq. 4 with the terms of §3.1 a–c).

use handpose_kinematics::branches::{Branches, solve_branches};
use handpose_kinematics::glam::DVec3;
use handpose_kinematics::tables::{DigitTable, TableSettings, table_for};
use handpose_kinematics::{
    Attachment, ChainPolys, Digit, DigitAngles, DigitChain, DigitGeometry, DigitSolution,
    HandModel, IkMode, MarkerSet, ScaleGroup,
};
use handpose_markers::MarkerSequence;

use crate::frames::{self, PalmMethod, digit_axes};
use crate::{CalibrationConfig, CalibrationError, CalibrationParams, CostWeights};

/// The value of the calibration measure at one pair of scales, with its terms.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CostTerms {
    /// `E_fit = Σ d / Σ l`: summed marker residuals over summed digit lengths.
    pub fit: f64,
    /// `E_mov`: mean excess of the elevation η beyond the bounding surfaces, radians.
    pub mov: f64,
    /// `E_rat = λ ‖R/R̄ − 1‖² + κ P`.
    pub rat: f64,
    /// Beyond the paper: `E_size = (l1 + l2) / l̄`, the digit length relative to the
    /// average hand's (weighted by [`CostWeights::size`]): of the models that reach every
    /// tip, prefer the smallest (see the crate docs).
    pub size: f64,
    /// `C = w1 E_fit + w2 E_mov + w3 E_rat`.
    pub total: f64,
}

impl CostTerms {
    /// All terms infinite (scales the kinematics refuses).
    pub const INFINITE: CostTerms = CostTerms {
        fit: f64::INFINITY,
        mov: f64::INFINITY,
        rat: f64::INFINITY,
        size: f64::INFINITY,
        total: f64::INFINITY,
    };
}

/// Where a link marker sits along its link.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Along {
    /// A fraction of the scaled link length (the marker set's definition).
    Fraction(f64),
    /// A fixed distance from the proximal joint, mm (found by the palm placement).
    Mm(f64),
}

/// A link marker of the digit and its observations in the used frames.
#[derive(Debug, Clone)]
pub(crate) struct LinkObs {
    pub(crate) link: usize,
    pub(crate) along: Along,
    pub(crate) dorsal_mm: f64,
    pub(crate) observed: Vec<Option<DVec3>>,
}

/// One digit's calibration problem: its observations in the palm frame and everything the
/// measure needs. Built by [`DigitProblem::new`] (or inside [`crate::calibrate`]);
/// [`DigitProblem::cost`] (also [`digit_cost`]) evaluates the measure.
#[derive(Debug, Clone)]
pub struct DigitProblem {
    digit: Digit,
    geometry: DigitGeometry,
    paper: DigitTable,
    mode: IkMode,
    weights: CostWeights,
    frames: Vec<usize>,
    tips: Vec<DVec3>,
    pub(crate) links: Vec<LinkObs>,
    ratio_avg: f64,
    length_avg: f64,
    axes: (DVec3, DVec3, DVec3),
}

/// Segment lengths `(l1, l2)` of a digit geometry at scales `(s1, s2)` (as
/// `HandModel::segment_lengths_mm`).
pub(crate) fn segment_lengths(g: &DigitGeometry, s1: f64, s2: f64) -> (f64, f64) {
    let l = g.links_mm;
    match g.link0_scale {
        ScaleGroup::S1 => (s1 * l.0, s2 * (l.1 + l.2)),
        ScaleGroup::S2 => {
            let b = DVec3::new(g.base_mm.0, g.base_mm.1, g.base_mm.2);
            (s1 * b.length(), s2 * (l.0 + l.1 + l.2))
        }
    }
}

impl DigitProblem {
    /// The problem of digit `d` for a sequence, placing the palm frame with the set's palm
    /// markers as given (no beyond-paper placement). `start` supplies the geometry (its
    /// scales are not used except the middle finger's `s1` for the two-marker palm frame);
    /// the average hand's ratios `R̄` and lengths are those of `start` at scale 1.
    pub fn new(
        sequence: &MarkerSequence,
        start: &HandModel,
        markerset: &MarkerSet,
        d: Digit,
        config: &CalibrationConfig,
    ) -> Result<DigitProblem, CalibrationError> {
        let params = config.params();
        start.validate()?;
        markerset.validate()?;
        frames::check_sequence(sequence)?;
        if markerset.tip_of(d).is_none() {
            return Err(CalibrationError::NoTipMarker {
                set: markerset.name.clone(),
                digit: d.name(),
            });
        }
        let columns = frames::match_columns(sequence, markerset);
        let method = PalmMethod::choose(sequence, markerset, start, &columns)?;
        let (poses, _) = frames::palm_poses(sequence, &columns, &method, start.side);
        Self::from_poses(
            sequence,
            start,
            start,
            markerset,
            &columns,
            &poses,
            d,
            params,
            &[],
        )
    }

    /// Builds the problem from per-frame palm poses. `along_mm` overrides link-marker
    /// offsets (set index → mm along the link). `start` gives the geometry, `prior` the
    /// average hand of the ratio and length terms.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn from_poses(
        seq: &MarkerSequence,
        start: &HandModel,
        prior: &HandModel,
        set: &MarkerSet,
        columns: &[Option<usize>],
        poses: &[Option<handpose_kinematics::WristPose>],
        d: Digit,
        params: &CalibrationParams,
        along_mm: &[(usize, f64)],
    ) -> Result<DigitProblem, CalibrationError> {
        let side = start.side;
        let geometry = *start.digits.get(d);
        let mut unit = start.clone();
        unit.scales = handpose_kinematics::Digits::from_fn(|_| (1.0, 1.0));
        let paper = table_for(&unit, d, &TableSettings::PAPER)?;
        let (tip, link_idx) = frames::digit_columns(set, d);
        let mut frames_used = Vec::new();
        let mut tips = Vec::new();
        let mut links: Vec<LinkObs> = link_idx
            .iter()
            .filter_map(|&i| match set.markers[i].attach {
                Attachment::Link {
                    link,
                    along_fraction,
                    dorsal_mm,
                    ..
                } => Some(LinkObs {
                    link: link.min(2),
                    along: along_mm
                        .iter()
                        .find(|(j, _)| *j == i)
                        .map_or(Along::Fraction(along_fraction), |(_, mm)| Along::Mm(*mm)),
                    dorsal_mm,
                    observed: Vec::new(),
                }),
                _ => None,
            })
            .collect();
        if !params.link_markers {
            links.clear();
        }
        let link_cols: Vec<Option<usize>> = link_idx.iter().map(|&i| columns[i]).collect();
        if let Some(t) = tip {
            for (k, pose) in poses.iter().enumerate() {
                let (Some(pose), Some(w)) = (pose, frames::sample(seq, k, columns[t])) else {
                    continue;
                };
                frames_used.push(k);
                tips.push(frames::to_palm(side, pose, w));
                for (l, c) in links.iter_mut().zip(&link_cols) {
                    l.observed
                        .push(frames::sample(seq, k, *c).map(|p| frames::to_palm(side, pose, p)));
                }
            }
        }
        links.retain(|l| l.observed.iter().any(Option::is_some));
        let (l1, l2) = segment_lengths(prior.digits.get(d), 1.0, 1.0);
        Ok(DigitProblem {
            digit: d,
            geometry,
            paper,
            mode: params.mode,
            weights: params.weights,
            frames: frames_used,
            tips,
            links,
            ratio_avg: l2 / l1,
            length_avg: l1 + l2,
            axes: digit_axes(&geometry),
        })
    }

    /// The digit.
    pub fn digit(&self) -> Digit {
        self.digit
    }

    /// Sequence frame indices used (palm frame and tip both available).
    pub fn frames(&self) -> &[usize] {
        &self.frames
    }

    /// The tip-marker observations in right-hand palm coordinates, one per used frame.
    pub fn tips(&self) -> &[DVec3] {
        &self.tips
    }

    /// Number of link markers whose residuals join `E_fit`.
    pub fn link_marker_count(&self) -> usize {
        self.links.len()
    }

    /// The same problem with other weights.
    pub fn with_weights(mut self, weights: CostWeights) -> DigitProblem {
        self.weights = weights;
        self
    }

    /// The same problem with another inverse-kinematics mode.
    pub fn with_mode(mut self, mode: IkMode) -> DigitProblem {
        self.mode = mode;
        self
    }

    /// The measure at `(s1, s2)`. Scales the kinematics refuses give [`CostTerms::INFINITE`].
    pub fn cost(&self, s1: f64, s2: f64) -> CostTerms {
        self.evaluate(s1, s2, |_, _| {})
    }

    /// Evaluates the measure, calling `visit(frame_position, solution)` for each used frame.
    pub(crate) fn evaluate(
        &self,
        s1: f64,
        s2: f64,
        mut visit: impl FnMut(usize, &DigitSolution),
    ) -> CostTerms {
        let Ok(chain) = DigitChain::new(self.digit, &self.geometry, s1, s2) else {
            return CostTerms::INFINITE;
        };
        let paper = ChainPolys::new(&self.paper, &chain);
        let polys = Some(&paper);
        let w = &self.weights;
        let (l1, l2) = segment_lengths(&self.geometry, s1, s2);
        let length = l1 + l2;
        let links = chain.links();
        let base = chain.base();
        let (u0, n, w0) = self.axes;
        let mut dsum = 0.0;
        let mut lsum = 0.0;
        let mut mov = 0.0;
        let branches = Branches::new(&chain);
        // Summed distances and squared distances of the frame's link markers at `a`.
        let link_residual = |k: usize, a: &DigitAngles| -> (f64, f64, usize) {
            let (mut d, mut d2) = (0.0, 0.0);
            let mut count = 0;
            for obs in &self.links {
                if let Some(p) = obs.observed[k] {
                    let along = match obs.along {
                        Along::Fraction(f) => f * links[obs.link],
                        Along::Mm(mm) => mm,
                    };
                    let q = chain.link_point(a, obs.link, along, obs.dorsal_mm);
                    d += (q - p).length();
                    d2 += (q - p).length_squared();
                    count += 1;
                }
            }
            (d, d2, count)
        };
        for (k, &target) in self.tips.iter().enumerate() {
            // A dorsal tip offset gives a nearly straight digit two solutions: the links
            // choose between them (the one choice the tracker makes too).
            let misfit = |a: &DigitAngles| link_residual(k, a).1;
            let Ok(sol) = solve_branches(
                &chain, &branches, target, self.mode, polys, None, 0.0, misfit,
            ) else {
                return CostTerms::INFINITE;
            };
            let (dl, _, count) = link_residual(k, &sol.angles);
            let d = sol.residual_mm + dl;
            let l = length * (1 + count) as f64;
            dsum += d;
            lsum += l;
            // Elevation η and distance r of the target in the flexion plane (as the IK).
            let v = target - base;
            let (sa, ca) = sol.angles.abd.sin_cos();
            let u = u0 * ca + w0 * sa;
            let (x, y) = (v.dot(u), v.dot(n));
            let r = x.hypot(y);
            let eta = (-y).atan2(x);
            let (b2, b1) = paper.bounds(r);
            if eta > b1 {
                mov += eta - b1;
            } else if eta < b2 {
                mov += b2 - eta;
            }
            visit(k, &sol);
        }
        let frames = self.tips.len();
        let fit = if lsum > 0.0 { dsum / lsum } else { 0.0 };
        let mov = if frames > 0 { mov / frames as f64 } else { 0.0 };
        let ratio = (l2 / l1) / self.ratio_avg - 1.0;
        let excess = ((length / self.length_avg - 1.0).abs() - w.length_tolerance).max(0.0);
        let rat = w.ratio_lambda * ratio * ratio + w.length_kappa * excess * excess;
        let size = length / self.length_avg;
        // The size pull only resolves the tip-only valley: link markers determine the size.
        let w_size = if self.links.is_empty() { w.size } else { 0.0 };
        let total = w.fit * fit + w.mov * mov + w.rat * rat + w_size * size;
        CostTerms {
            fit,
            mov,
            rat,
            size,
            total: if total.is_nan() { f64::INFINITY } else { total },
        }
    }
}

/// The calibration measure of one digit at `(s1, s2)`: [`DigitProblem::cost`].
pub fn digit_cost(problem: &DigitProblem, s1: f64, s2: f64) -> CostTerms {
    problem.cost(s1, s2)
}
