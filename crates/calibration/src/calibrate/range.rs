//! The subject's range of motion: a joint limit of the average hand widened where the
//! calibration sequence's own frames show the digit beyond it and the markers fit there
//! as well as they usually do.
//!
//! The average hand's limits are a population's (docs/model.md, "Joint limits"); a
//! subject's active range differs from it by some degrees (and a model's angle is measured
//! from a zero the calibration chose, which moves the range with it). Per digit, every
//! stride-th frame ([`MAX_FRAMES`]) with the palm frame, the tip and a link marker seen is
//! fitted with the calibrated chain (its slide included) with the limits opened by
//! [`MAX_WIDEN_DEG`]. A frame is **evidence** for a limit when its angle lies beyond it and
//! its rms marker residual is no larger than the digit's usual one (the median over the
//! frames): the markers pin the angle there. A frame beyond the limit with a larger
//! residual is the chain's misfit (a wider limit would hide it, not fit the hand) and is
//! not counted. With at least [`MIN_EVIDENCE_S`] of evidence the limit is moved to the
//! farthest evidence angle plus [`MARGIN_DEG`], at most [`MAX_WIDEN_DEG`] beyond the
//! average's. The lower limits that the chain fit already calibrates from the observed
//! range (a finger's PIP, the thumb's CMC flexion: [`crate::functional::LOWER_SLACK_DEG`])
//! are left to it.

use handpose_kinematics::{
    DOF_NAMES, Digit, DigitAngles, DigitChain, DigitGeometry, HandModel, Posture,
};

use crate::functional::{limit_mut, relaxed_lower};

use super::slide::{Frame, digit_frames};
use super::{DigitFrames, per_digit};

/// Most frames per digit looked at (a longer sequence is read every
/// `⌈frames / MAX_FRAMES⌉`th frame).
pub(super) const MAX_FRAMES: usize = 1500;
/// How far beyond the average hand's limit a subject's may lie, degrees: about one
/// standard deviation of the active ranges goniometry finds between healthy adults.
pub(super) const MAX_WIDEN_DEG: f64 = 5.0;
/// Margin beyond the farthest evidence angle, degrees.
pub(super) const MARGIN_DEG: f64 = 1.0;
/// Least time of evidence for a wider limit, s: a shorter excursion is not held at a
/// limit long enough to matter (the angle checks count 0.1 s at one value as stuck).
pub(super) const MIN_EVIDENCE_S: f64 = 0.1;

/// One joint limit the calibration widened.
#[derive(Debug, Clone, PartialEq)]
pub struct WidenedLimit {
    /// The DOF ([`DOF_NAMES`]), e.g. `ring_mcp_abd`.
    pub dof: &'static str,
    /// Whether the upper limit (else the lower).
    pub upper: bool,
    /// The average hand's limit, degrees.
    pub average_deg: f64,
    /// The subject's, degrees.
    pub limit_deg: f64,
    /// Frames beyond the average's limit fitted at the usual residual or better.
    pub evidence_frames: usize,
    /// Frames beyond it in all.
    pub beyond_frames: usize,
}

/// The range-of-motion check of one digit.
#[derive(Debug, Clone, PartialEq)]
pub struct RangeFit {
    /// Frames fitted.
    pub frames: usize,
    /// The digit's usual rms marker residual (the frames' median), mm.
    pub usual_rms_mm: f64,
    /// The limits widened (none when every frame beyond a limit fits worse than usual or
    /// there are too few).
    pub widened: Vec<WidenedLimit>,
}

impl RangeFit {
    /// One line per widened limit, with its reason.
    #[must_use]
    pub fn describe(&self) -> Vec<String> {
        self.widened
            .iter()
            .map(|w| {
                format!(
                    "{} {} {:.0}° → {:.1}°: {} of the {} frames beyond it fitted at the usual rms residual ({:.2} mm) or better",
                    w.dof,
                    if w.upper { "max" } else { "min" },
                    w.average_deg,
                    w.limit_deg,
                    w.evidence_frames,
                    w.beyond_frames,
                    self.usual_rms_mm
                )
            })
            .collect()
    }
}

/// The DOF name of angle `j` (abduction, base, middle flexion) of digit `d`.
fn dof_name(d: Digit, j: usize) -> &'static str {
    let mut p = Posture::default();
    let a = &mut p.digits[d.index()];
    match j {
        0 => a.abd = 1.0,
        1 => a.flex[0] = 1.0,
        _ => a.flex[1] = 1.0,
    }
    let k = p.to_dof().iter().position(|&v| v == 1.0).unwrap_or(0);
    DOF_NAMES[k]
}

/// Whether this check may widen angle `j`'s upper (else lower) limit of digit `d`: not the
/// lower limit the chain fit calibrates ([`relaxed_lower`]).
fn widenable(d: Digit, j: usize, upper: bool) -> bool {
    upper || j != relaxed_lower(d.is_thumb())
}

/// The angle `j` of `a`.
fn angle(a: &DigitAngles, j: usize) -> f64 {
    match j {
        0 => a.abd,
        1 => a.flex[0],
        _ => a.flex[1],
    }
}

/// Checks every digit's range of motion and widens the limits of `model` (in place) that
/// the frames show the subject beyond; `None` for a digit without a tip and a link marker.
pub(super) fn widen_limits(data: &DigitFrames, model: &mut HandModel) -> [Option<RangeFit>; 5] {
    let stride = data.poses.len().div_ceil(MAX_FRAMES).max(1);
    let dt = stride as f64 / data.seq.rate_hz();
    let fits = per_digit(data.parallel, |d| -> Option<(RangeFit, DigitGeometry)> {
        let g = *model.digits.get(d);
        let mut open = g;
        for j in 0..3 {
            let lim = limit_mut(&mut open, j);
            if widenable(d, j, true) {
                lim.max += MAX_WIDEN_DEG;
            }
            if widenable(d, j, false) {
                lim.min -= MAX_WIDEN_DEG;
            }
        }
        let (s1, s2) = model.scale(d);
        let chain = DigitChain::new(d, &open, s1, s2).ok()?;
        let frames = digit_frames(data, model.side, &chain, stride)?;
        Some(check_digit(d, &g, &chain, &frames, dt))
    });
    let mut out: [Option<RangeFit>; 5] = Default::default();
    for (d, f) in Digit::ALL.into_iter().zip(fits) {
        let Some((mut r, g)) = f else { continue };
        let mut trial = model.clone();
        *trial.digits.get_mut(d) = g;
        let (s1, s2) = model.scale(d);
        let valid = trial.validate().is_ok()
            && DigitChain::new(d, &g, s1, s2).is_ok_and(|c| c.check_monotone().is_ok());
        if valid {
            *model = trial;
        } else {
            r.widened.clear();
        }
        out[d.index()] = Some(r);
    }
    out
}

/// The range check of digit `d` (average-hand limits in `g`) on its `frames`, fitted with
/// the opened `chain`: the report and `g` with the widened limits.
fn check_digit(
    d: Digit,
    g: &DigitGeometry,
    chain: &DigitChain,
    frames: &[Frame],
    dt: f64,
) -> (RangeFit, DigitGeometry) {
    let rms: Vec<f64> = frames
        .iter()
        .map(|f| {
            let ss: f64 = f
                .points
                .iter()
                .map(|(p, o)| (p.position(chain, &f.angles) - *o).length_squared())
                .sum();
            (ss / f.points.len().max(1) as f64).sqrt()
        })
        .collect();
    let mut sorted = rms.clone();
    sorted.sort_by(f64::total_cmp);
    let usual = sorted.get(sorted.len() / 2).copied().unwrap_or(f64::NAN);
    let mut out = *g;
    let mut widened = Vec::new();
    for j in 0..3 {
        for upper in [false, true] {
            if !widenable(d, j, upper) {
                continue;
            }
            let lim = limit_mut(&mut out, j);
            let average = if upper { lim.max } else { lim.min };
            // Degrees beyond the average's limit (positive outward).
            let beyond = |a: &DigitAngles| {
                let v = angle(a, j).to_degrees();
                if upper { v - average } else { average - v }
            };
            let (mut n_beyond, mut n_evidence, mut farthest) = (0usize, 0usize, 0.0f64);
            for (f, &e) in frames.iter().zip(&rms) {
                let b = beyond(&f.angles);
                if b > 0.0 {
                    n_beyond += 1;
                    if e <= usual {
                        n_evidence += 1;
                        farthest = farthest.max(b);
                    }
                }
            }
            if n_evidence as f64 * dt + 1e-9 < MIN_EVIDENCE_S {
                continue;
            }
            let wide = (farthest + MARGIN_DEG).min(MAX_WIDEN_DEG);
            let limit = if upper {
                average + wide
            } else {
                average - wide
            };
            if upper {
                lim.max = limit;
            } else {
                lim.min = limit;
            }
            widened.push(WidenedLimit {
                dof: dof_name(d, j),
                upper,
                average_deg: average,
                limit_deg: limit,
                evidence_frames: n_evidence,
                beyond_frames: n_beyond,
            });
        }
    }
    let fit = RangeFit {
        frames: frames.len(),
        usual_rms_mm: usual,
        widened,
    };
    (fit, out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::functional::ChainPoint;
    use handpose_kinematics::Side;
    use handpose_kinematics::glam::DVec3;

    /// Frames of the ring finger at 100 Hz: `inside` frames abducted 0–15° whose markers are
    /// 1 mm off the chain, then `beyond` frames abducted `abd_deg` whose markers are
    /// `beyond_mm` off; the angles are the truth's (as the opened chain's fit finds them).
    fn frames(beyond: usize, abd_deg: f64, beyond_mm: f64) -> (DigitGeometry, Vec<Frame>) {
        let model = HandModel::average(Side::Right);
        let d = Digit::Ring;
        let g = *model.digits.get(d);
        let chain = DigitChain::new(d, &g, 1.0, 1.0).unwrap();
        let link = ChainPoint::Link(0, 25.0, 8.0);
        let frame = |abd: f64, off_mm: f64| {
            let a = DigitAngles::coupled(
                abd.to_radians(),
                40f64.to_radians(),
                30f64.to_radians(),
                chain.coupling(),
            );
            let off = DVec3::new(0.0, 0.0, off_mm);
            let points = vec![
                (link, link.position(&chain, &a) + off),
                (ChainPoint::Tip, chain.tip_marker(&a) + off),
            ];
            Frame { points, angles: a }
        };
        let mut out: Vec<Frame> = (0..100).map(|k| frame(0.15 * f64::from(k), 1.0)).collect();
        out.extend((0..beyond).map(|_| frame(abd_deg, beyond_mm)));
        (g, out)
    }

    fn check(beyond: usize, abd_deg: f64, beyond_mm: f64) -> (RangeFit, DigitGeometry) {
        let (g, f) = frames(beyond, abd_deg, beyond_mm);
        let chain = DigitChain::new(Digit::Ring, &g, 1.0, 1.0).unwrap();
        check_digit(Digit::Ring, &g, &chain, &f, 0.01)
    }

    /// Frames beyond the average's abduction limit that fit as well as the others widen it
    /// to their angle plus the margin; beyond the cap, to the cap.
    #[test]
    fn a_limit_the_markers_pin_beyond_at_the_usual_residual_is_widened() {
        let (fit, g) = check(20, 22.0, 0.5);
        assert!((fit.usual_rms_mm - 1.0).abs() < 1e-9, "{fit:?}");
        assert_eq!(fit.widened.len(), 1, "{fit:?}");
        let w = &fit.widened[0];
        assert_eq!((w.dof, w.upper), ("ring_mcp_abd", true));
        assert_eq!((w.evidence_frames, w.beyond_frames), (20, 20));
        assert!(
            (g.limits.abd_deg.max - (22.0 + MARGIN_DEG)).abs() < 1e-9,
            "{g:?}"
        );
        assert_eq!(g.limits.abd_deg.min, -20.0);
        assert_eq!(
            g.limits.base_flex_deg,
            HandModel::average(Side::Right)
                .digits
                .ring
                .limits
                .base_flex_deg
        );
        let (_, g) = check(20, 40.0, 0.5);
        assert!(
            (g.limits.abd_deg.max - (20.0 + MAX_WIDEN_DEG)).abs() < 1e-9,
            "{g:?}"
        );
    }

    /// Frames beyond the limit that fit worse than usual are the chain's misfit, and too
    /// short an excursion is no evidence: the limit stays the average's.
    #[test]
    fn a_limit_is_kept_where_the_residual_rises_or_the_excursion_is_short() {
        let (fit, g) = check(20, 22.0, 2.0);
        assert!(fit.widened.is_empty(), "{fit:?}");
        assert_eq!(g.limits.abd_deg.max, 20.0);
        let (fit, g) = check(9, 22.0, 0.5);
        assert!(fit.widened.is_empty(), "{fit:?}");
        assert_eq!(g.limits.abd_deg.max, 20.0);
    }
}
