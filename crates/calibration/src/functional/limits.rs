//! What the chain fit reports beyond its geometry: the base flexion's zero, the fraction of
//! the frames at the joint limits, the limits it relaxes and the chain's reach.

use handpose_kinematics::{Digit, DigitChain, DigitGeometry, Interval};

use super::ChainFit;
use super::chain_fit::{EXTENDED_FRACTION, NEAR_LIMIT_DEG, chain_of, markers_at};

/// The zero of the base flexion: a rotation of the rest direction about the flexion axis
/// and a constant offset of every frame's base flexion give the same markers, so the data
/// leave it open. It is defined as the calibration sequence's most extended posture: the
/// mean base flexion of the [`EXTENDED_FRACTION`] of the frames with the least is zero.
/// (Fingers only: the rotation is exact at zero abduction, and a thumb is far from it;
/// its zero stays the average thumb's, placed with the hand. Defining the thumb's the
/// same way, about its flexion axis at the extended frames' abduction, freed
/// `thumb_cmc_flex` from its −20° limit on the real recording but cost the unlabeled
/// identification of the decimated excerpt 0.7 % (issue #10): not done.)
pub(super) fn zero_base_flexion(fit: &mut ChainFit, theta: &[[f64; 3]]) -> f64 {
    let m = theta.len();
    let mut base: Vec<f64> = theta.iter().map(|t| t[1]).collect();
    base.sort_by(f64::total_cmp);
    let k = ((EXTENDED_FRACTION * m as f64).ceil() as usize).clamp(1, m);
    let zero = base[..k].iter().sum::<f64>() / k as f64;
    if zero.is_finite() {
        let (sz, cz) = zero.sin_cos();
        let (u0, n) = (fit.u0, fit.n);
        fit.u0 = (u0 * cz - n * sz).normalize();
        fit.n = (u0 * sz + n * cz).normalize();
        zero
    } else {
        0.0
    }
}

/// The fraction of the frames' angles `theta` (base flexion shifted by `zero`) whose
/// abduction or base flexion lies within [`NEAR_LIMIT_DEG`] of `chain`'s limits or beyond
/// ([`FitReport::at_limit_fraction`]).
pub(super) fn at_limit_fraction(chain: &DigitChain, theta: &[[f64; 3]], zero: f64) -> f64 {
    let lim = chain.limits();
    let near = NEAR_LIMIT_DEG.to_radians();
    let out = |v: f64, r: Interval| v <= r.min + near || v >= r.max - near;
    let n = theta
        .iter()
        .filter(|t| out(t[0], lim.abd) || out(t[1] - zero, lim.base))
        .count();
    n as f64 / theta.len().max(1) as f64
}

/// How far below the average hand's lower limits the fit lets the thumb's CMC flexion and
/// a finger's middle (PIP) flexion go, degrees. The average thumb's CMC zero is not this
/// subject's (its placement is the average's with the hand), and a glove's extended finger
/// shows the PIP and DIP (coupled to it) a few degrees hyperextended: clamping the fit at
/// the average's limits held these DOF at the limit in whole grasps (issue #10). The
/// calibrated model's lower limit is the observed range's ([`FitReport::observed_low`]),
/// never below the average's by more than this.
pub(crate) const LOWER_SLACK_DEG: (f64, f64) = (0.0, 15.0);

/// Angle `j`'s limits of `g` (0 abduction, 1 base, 2 middle flexion), degrees.
pub(crate) fn limit_mut(g: &mut DigitGeometry, j: usize) -> &mut Interval {
    match j {
        0 => &mut g.limits.abd_deg,
        1 => &mut g.limits.base_flex_deg,
        _ => &mut g.limits.mid_flex_deg,
    }
}

/// The angle whose lower limit the fit relaxes and the calibrated model takes from the
/// observed range ([`LOWER_SLACK_DEG`]): the thumb's CMC (base) flexion, a finger's middle
/// (PIP) flexion.
pub(crate) fn relaxed_lower(thumb_like: bool) -> usize {
    if thumb_like { 1 } else { 2 }
}

/// `template` with the lower limits the fit uses (see [`LOWER_SLACK_DEG`]).
pub(super) fn relaxed(template: &DigitGeometry, thumb_like: bool) -> DigitGeometry {
    let mut g = *template;
    let slack = if thumb_like {
        LOWER_SLACK_DEG.0
    } else {
        LOWER_SLACK_DEG.1
    };
    limit_mut(&mut g, relaxed_lower(thumb_like)).min -= slack;
    g
}

/// Steps over the middle joint's range when searching [`marker_reach`].
const REACH_STEPS: usize = 200;

/// The largest distance between the tip marker and the link marker that `fit`'s chain
/// reaches over its middle joint's range (the lower limit relaxed as the fit relaxes it,
/// [`LOWER_SLACK_DEG`]), mm. `None` when the kinematics refuses the chain.
pub(crate) fn marker_reach(
    digit: Digit,
    template: &DigitGeometry,
    fit: &ChainFit,
    thumb_like: bool,
) -> Option<f64> {
    let c = chain_of(digit, &relaxed(template, thumb_like), fit)?;
    let lim = c.limits().mid;
    let best = (0..=REACH_STEPS)
        .map(|k| {
            let mid = lim.min + (lim.max - lim.min) * k as f64 / REACH_STEPS as f64;
            let [t, l] = markers_at(&c, fit.marker, [0.0, 0.0, mid]);
            (t - l).length()
        })
        .fold(0.0f64, f64::max);
    Some(best)
}

/// Base (MCP) flexion at which [`abduction_flexed`] reads a finger's abduction, degrees:
/// the model's MCP flexion limit, where a finger's abduction range has closed (the
/// collateral ligaments tighten over the metacarpal head as the MCP flexes; docs/model.md,
/// "Abduction of a flexed finger").
pub(crate) const FLEXED_ABDUCTION_DEG: f64 = 90.0;

/// Smallest standard deviation of the frames' base flexion for [`abduction_flexed`],
/// degrees: a sequence that does not flex the finger says nothing about it.
pub(crate) const FLEXED_MIN_SPAN_DEG: f64 = 10.0;

/// The abduction a finger's frames reach at full flexion: the least-squares line of the
/// fitted abduction against the base flexion (measured from `zero`) over the frames
/// `theta` (`[abduction, base, middle]`, radians), evaluated at [`FLEXED_ABDUCTION_DEG`].
/// `None` when the base flexion's standard deviation is below [`FLEXED_MIN_SPAN_DEG`].
pub(super) fn abduction_flexed(theta: &[[f64; 3]], zero: f64) -> Option<f64> {
    if theta.is_empty() {
        return None;
    }
    let n = theta.len() as f64;
    let mx = theta.iter().map(|t| t[1] - zero).sum::<f64>() / n;
    let my = theta.iter().map(|t| t[0]).sum::<f64>() / n;
    let (mut sxx, mut sxy) = (0.0, 0.0);
    for t in theta {
        let x = t[1] - zero - mx;
        sxx += x * x;
        sxy += x * (t[0] - my);
    }
    if (sxx / n).sqrt() < FLEXED_MIN_SPAN_DEG.to_radians() {
        return None;
    }
    Some(my + sxy / sxx * (FLEXED_ABDUCTION_DEG.to_radians() - mx))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A grasp whose abduction closes linearly from +8° open to 0 at 90° of flexion reads
    /// 0 at full flexion whatever its open splay; a finger that does not flex gives `None`.
    #[test]
    fn abduction_flexed_extrapolates_the_grasp_to_full_flexion() {
        let grasp: Vec<[f64; 3]> = (0..=40)
            .map(|k| {
                let flex = (3.0 + 2.0 * f64::from(k)).to_radians();
                let abd = 8f64.to_radians() * (1.0 - flex / 90f64.to_radians()) + 0.01;
                [abd, flex, 0.0]
            })
            .collect();
        let a = abduction_flexed(&grasp, 0.0).unwrap();
        assert!((a - 0.01).abs() < 1e-9, "{a}");
        // The zero's shift moves the flexion, not the reading's meaning.
        let shifted: Vec<[f64; 3]> = grasp.iter().map(|t| [t[0], t[1] + 0.1, t[2]]).collect();
        assert!((abduction_flexed(&shifted, 0.1).unwrap() - a).abs() < 1e-9);
        let still: Vec<[f64; 3]> = (0..40)
            .map(|k| [0.1, 0.2 + 1e-3 * f64::from(k), 0.0])
            .collect();
        assert!(abduction_flexed(&still, 0.0).is_none());
    }
}
