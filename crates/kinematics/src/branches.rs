//! The two inverse-kinematics solutions of a nearly straight digit, and the one choice
//! between them that the tracker and the calibration share.
//!
//! A tip marker dorsal of the last link makes the tip distance `D(θ_mid)` rise slightly
//! from the middle joint's lower limit `lo` to a turning point `top`
//! ([`DigitChain::mid_solvable_min`]) and fall beyond it. A target distance `r` with
//! `D(lo) ≤ r ≤ D(top)` is then reached twice, once on each side of `top`: the tip alone
//! cannot tell a straight digit from one flexed up to `θ1` (`D(θ1) = D(lo)`, `θ1 > top`).
//! The ambiguity criterion is exact: a solution `θ` has a twin on the other branch if and
//! only if `D(θ) ≥ D(lo)` ([`Branches::ambiguous`]). The choice ([`solve_branches`]) is
//! the smaller of `residual² + misfit + prior_mm² · |Δangles|²` over the two.

use glam::DVec3;

use crate::KinematicsError;
use crate::chain::DigitChain;
use crate::ik::{ChainPolys, DigitSolution, IkMode};
use crate::posture::DigitAngles;

/// Tolerance (mm) of the criterion `D(θ) ≥ D(lo)`.
const D_TOLERANCE_MM: f64 = 1e-9;

/// Margin (rad) around `θ1` within which [`Branches::ambiguous`] evaluates `D` even with
/// the shortcut.
const THETA1_MARGIN: f64 = 1e-5;

/// Where a digit's tip IK has two solutions: the middle angles with `D(θ) ≥ D(lo)`, that is
/// `[lo, θ1]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Branches {
    lo: f64,
    top: f64,
    d_lo: f64,
    /// `θ1` to round-off (bisection), when the shortcut is on.
    theta1: Option<f64>,
}

impl Branches {
    /// The criterion of `chain`, evaluating `D(θ)` at each query (one distance: cheap to
    /// build, for chains that live briefly, as in the calibration's measure).
    pub fn new(chain: &DigitChain) -> Branches {
        let lo = chain.limits().mid.min;
        Branches {
            lo,
            top: chain.mid_solvable_min(),
            d_lo: chain.tip_distance(lo),
            theta1: None,
        }
    }

    /// The same criterion with `θ1` found once (bisection, and the shape `D ≥ D(lo)` below
    /// `θ1`, `D < D(lo)` above it checked on a grid): a query away from `θ1` is one
    /// comparison. For chains that are used for many frames, as in the tracker. A chain
    /// whose `D` breaks the shape keeps evaluating `D`.
    pub fn with_shortcut(chain: &DigitChain) -> Branches {
        let mut b = Branches::new(chain);
        let (lo, hi) = (chain.limits().mid.min, chain.limits().mid.max);
        if b.top <= lo {
            return b;
        }
        let (mut a, mut c) = (b.top.max(lo), hi);
        let theta1 = if chain.tip_distance(c) >= b.d_lo {
            hi
        } else {
            for _ in 0..100 {
                let m = 0.5 * (a + c);
                if m <= a || m >= c {
                    break;
                }
                if chain.tip_distance(m) >= b.d_lo {
                    a = m;
                } else {
                    c = m;
                }
            }
            a
        };
        let shape = (0..=400).all(|k| {
            let t = lo + (hi - lo) * k as f64 / 400.0;
            if t < theta1 - THETA1_MARGIN {
                chain.tip_distance(t) >= b.d_lo - D_TOLERANCE_MM
            } else if t > theta1 + THETA1_MARGIN {
                chain.tip_distance(t) < b.d_lo - D_TOLERANCE_MM
            } else {
                true
            }
        });
        if shape {
            b.theta1 = Some(theta1);
        }
        b
    }

    /// `θ1`, the most flexed middle angle with a twin on the rising branch, when the
    /// shortcut found it.
    pub fn theta1(&self) -> Option<f64> {
        self.theta1
    }

    /// Whether a solution with middle angle `mid` has a twin on the other branch: the chain
    /// has a rising branch (`top > lo`) and `D(mid) ≥ D(lo)`.
    #[inline]
    pub fn ambiguous(&self, chain: &DigitChain, mid: f64) -> bool {
        if self.top <= self.lo {
            return false;
        }
        let exact = || chain.tip_distance(mid) >= self.d_lo - D_TOLERANCE_MM;
        match self.theta1 {
            Some(t1) if mid < t1 - THETA1_MARGIN => mid >= self.lo || exact(),
            Some(t1) if mid > t1 + THETA1_MARGIN => false,
            _ => exact(),
        }
    }
}

/// The tip IK of a digit with the branch chosen. The first solution is
/// [`DigitChain::solve`]'s from `hint` (the falling branch without a hint); when
/// [`Branches::ambiguous`] holds, the twin on the other branch is solved too and the one
/// with the smaller score `residual² + misfit(angles) + prior_mm² · |angles − hint|²` is
/// returned (the prior term over abduction, base and middle flexion, only with a hint).
/// `misfit` is the squared distance (mm²) of the digit's other observed markers at the
/// angles, zero when there are none.
///
/// The twin is not solved when it cannot win: its score is at least its prior term, in
/// which the abduction is the first solution's (the target's direction, or the hint's) and
/// the middle angle lies on the other side of `top`, plus its residual off the flexion plane
/// (the first solution's): without other markers and a hint the first solution is kept.
#[allow(clippy::too_many_arguments)]
pub fn solve_branches(
    chain: &DigitChain,
    branches: &Branches,
    target: DVec3,
    mode: IkMode,
    polys: Option<&ChainPolys>,
    hint: Option<&DigitAngles>,
    prior_mm: f64,
    mut misfit: impl FnMut(&DigitAngles) -> f64,
) -> Result<DigitSolution, KinematicsError> {
    let sol = chain.solve(target, mode, polys, hint)?;
    // A cheap sufficient test first: in exact mode `D(θ)` is the target's in-plane distance,
    // at most `|target − base|`, unless `θ` is clamped at the upper limit.
    let mid = sol.angles.flex[1];
    // The rigid chain's target: the base moved with the solution's flexion.
    let base = chain.base() + chain.base_shift(sol.angles.flex[0]);
    if mode == IkMode::Exact
        && mid < chain.limits().mid.max
        && (target - base).length() < branches.d_lo - D_TOLERANCE_MM
    {
        return Ok(sol);
    }
    if !branches.ambiguous(chain, mid) {
        return Ok(sol);
    }
    let (lo, top) = (branches.lo, branches.top);
    let w2 = prior_mm * prior_mm;
    let mut score = |a: &DigitAngles, residual: f64| {
        let mut s = residual * residual + misfit(a);
        if let Some(h) = hint {
            let d = [a.abd - h.abd, a.flex[0] - h.flex[0], a.flex[1] - h.flex[1]];
            s += w2 * (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        }
        s
    };
    let sol_score = score(&sol.angles, sol.residual_mm);
    let falling = sol.angles.flex[1] >= top;
    // A lower bound of the twin's score: its prior term (zero without a hint) plus its
    // residual off the flexion plane, which it shares with the first solution (the same
    // abduction).
    let [u0, w0, n] = chain.frame();
    let (sa, ca) = sol.angles.abd.sin_cos();
    let off = (target - base).dot(n.cross(u0 * ca + w0 * sa));
    let off_plane = off * off;
    let bound = off_plane
        + hint.map_or(0.0, |h| {
            let gap = if falling {
                h.flex[1] - top
            } else {
                top - h.flex[1]
            };
            let d_abd = sol.angles.abd - h.abd;
            w2 * (d_abd * d_abd + gap.max(0.0).powi(2))
        });
    if bound >= sol_score {
        return Ok(sol);
    }
    let mut alt_hint = hint.copied().unwrap_or_else(|| chain.rest());
    alt_hint.flex[1] = if falling {
        lo + 0.5 * (top - lo)
    } else {
        top + 1e-3
    };
    let alt = chain.solve(target, mode, polys, Some(&alt_hint))?;
    if (alt.angles.flex[1] - sol.angles.flex[1]).abs() < 1e-9 {
        return Ok(sol);
    }
    if score(&alt.angles, alt.residual_mm) < sol_score {
        Ok(alt)
    } else {
        Ok(sol)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Digit, HandModel, Side};

    #[test]
    fn the_shortcut_is_the_tip_distance_test() {
        let model = HandModel::average(Side::Right);
        for d in Digit::ALL {
            for (s1, s2) in [(1.0, 1.0), (0.85, 1.1), (1.15, 0.9)] {
                let c = DigitChain::new(d, model.digits.get(d), s1, s2).unwrap();
                let (fast, slow) = (Branches::with_shortcut(&c), Branches::new(&c));
                let t1 = fast.theta1().expect("the shape holds for the average hand");
                let (lo, hi) = (c.limits().mid.min, c.limits().mid.max);
                let d_lo = c.tip_distance(lo);
                let check = |t: f64| {
                    let want = c.tip_distance(t) >= d_lo - 1e-9;
                    assert_eq!(fast.ambiguous(&c, t), want, "{d:?} θ {t}");
                    assert_eq!(slow.ambiguous(&c, t), want, "{d:?} θ {t}");
                };
                for k in 0..=20_000 {
                    check(lo + (hi - lo) * k as f64 / 20_000.0);
                }
                for k in -200..=200 {
                    check(t1 + k as f64 * 1e-7);
                }
            }
        }
    }

    #[test]
    fn the_other_marker_chooses_the_branch_of_a_nearly_straight_digit() {
        let model = HandModel::average(Side::Right);
        let c = DigitChain::new(Digit::Index, model.digits.get(Digit::Index), 1.0, 1.0).unwrap();
        let b = Branches::new(&c);
        let (lo, top) = (c.limits().mid.min, c.mid_solvable_min());
        assert!(top > lo);
        for mid in [
            lo + 0.3 * (top - lo),
            top + 0.6 * (Branches::with_shortcut(&c).theta1().unwrap() - top),
        ] {
            let truth = DigitAngles::coupled(0.05, 0.3, mid, c.coupling());
            let tip = c.tip_marker(&truth);
            let link = c.link_point(&truth, 1, 0.5 * c.links()[1], 5.0);
            let sol = solve_branches(&c, &b, tip, IkMode::Exact, None, None, 0.0, |a| {
                (c.link_point(a, 1, 0.5 * c.links()[1], 5.0) - link).length_squared()
            })
            .unwrap();
            assert!((sol.angles.flex[1] - mid).abs() < 1e-6, "{mid} {sol:?}");
            // Without the other marker both fit the tip: the hint decides.
            let near = solve_branches(&c, &b, tip, IkMode::Exact, None, Some(&truth), 20.0, |_| {
                0.0
            })
            .unwrap();
            assert!((near.angles.flex[1] - mid).abs() < 1e-6, "{mid} {near:?}");
        }
    }
}
