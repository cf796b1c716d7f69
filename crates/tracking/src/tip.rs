//! The tip inverse kinematics of a digit with the branch chosen: near a straight digit the
//! dorsal marker offset gives two solutions.

use handpose_kinematics::glam::DVec3;
use handpose_kinematics::{ChainPolys, DigitAngles, DigitChain, IkMode};

use crate::digit::DigitPoint;
use crate::error::TrackingError;

/// Where a digit's tip IK has two solutions: middle angles with `D(θ) ≥ D(lo)` (`D` the tip
/// distance, `lo` the lower limit of the middle joint), that is `[lo, θ1]` with `D(θ1) =
/// D(lo)` above the turning point, where `D` falls.
#[derive(Debug, Clone, Copy)]
pub(crate) struct TwoSolutions {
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
    pub(crate) fn new(chain: &DigitChain) -> TwoSolutions {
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
    pub(crate) fn ambiguous(&self, chain: &DigitChain, mid: f64) -> bool {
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
pub(crate) fn solve_tip(
    chain: &DigitChain,
    two: &TwoSolutions,
    target: DVec3,
    mode: IkMode,
    polys: Option<&ChainPolys>,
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

#[cfg(test)]
mod tests {
    use super::*;
    use handpose_kinematics::{Digit, HandModel, Side};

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
