//! The iterations of the digit fits, the one home of their loop ([`iterate`]): damped
//! Gauss–Newton steps with a prior, backtracked, stopped as a [`Stop`] says. The closed
//! form ([`super::Planar`]) and the general path ([`super::numeric`]) give it their
//! evaluations.

use handpose_kinematics::glam::DVec3;

/// Step (rad, largest of the three angles) below which a point counts as not moved: a fit
/// with [`Stop::Still`] stops there.
pub(crate) const STILL_RAD: f64 = 1e-10;

/// When a digit fit's iterations stop, short of their count.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Stop {
    /// After the first accepted step no larger than [`STILL_RAD`] in every angle: at a point
    /// that did not move.
    Still,
    /// When the markers have settled to within this fraction of their RMS residual (at the
    /// step's start): a step that moves them by at most that much is not taken, and a step
    /// after which the next is predicted to move them by at most that much is the last (its
    /// point evaluated without the Jacobian). A step `δ` moves them by `√(δᵀ JᵀJ δ)` to
    /// first order (J at the step's start, the flexed-abduction residual counted as a
    /// marker): the root of the sum of the markers' squared moves, so no marker moves
    /// farther. The next step's move is predicted at the rate of the last two
    /// (`m_k² / m_{k−1}`: exact for linear convergence, an overestimate for quadratic).
    /// Against the residual, not a fixed distance: noisy markers stop at their noise, a
    /// noise-free fit converges.
    Settled(f64),
}

/// What an evaluation of a digit fit's objective gives its iterations ([`iterate`]).
pub(super) trait Sums {
    /// The objective.
    fn objective(&self) -> f64;
    /// `J^T J` and `J^T r` (zero when evaluated without the Jacobian).
    fn normal(&self) -> (&[[f64; 3]; 3], &[f64; 3]);
    /// The markers' sum of squared residuals.
    fn ss(&self) -> f64;
}

/// How a digit fit iterates ([`iterate`]).
pub(super) struct Steps<'a> {
    /// The prior's angles (abd, base, mid).
    pub(super) p0: &'a [f64; 3],
    /// The prior's weight squared (mm² per rad²).
    pub(super) p2: f64,
    /// Most Gauss–Newton steps.
    pub(super) iterations: usize,
    /// When to stop short of them.
    pub(super) stop: Stop,
    /// The number of markers (at least 1), for the RMS residual of [`Stop::Settled`].
    pub(super) markers: f64,
}

/// The iterations of the digit fits, the one home of their loop: from `x` (clamped), with
/// `cur` its evaluation (with the Jacobian if `iterations > 0`), at most `iterations` damped
/// Gauss–Newton steps ([`prior_step`] with the prior), each backtracked along the step (1,
/// ½, ¼, ⅛, each clamped by `clamp`) to the first point whose objective is below the
/// current one; stopped as `stop` says, or when no point is. `eval(x, jacobian)` evaluates
/// a point, the Jacobian only when asked (not for the last point, nor for one where the fit
/// stops). Returns the last accepted point and its evaluation.
#[inline(always)]
pub(super) fn iterate<E: Sums>(
    mut x: [f64; 3],
    mut cur: E,
    steps: &Steps<'_>,
    clamp: impl Fn([f64; 3]) -> [f64; 3],
    mut eval: impl FnMut(&[f64; 3], bool) -> E,
) -> ([f64; 3], E) {
    let Steps {
        p0,
        p2,
        iterations,
        stop,
        markers: n,
    } = *steps;
    // The markers' move of the last accepted step ([`Stop::Settled`]).
    let mut last_move: Option<f64> = None;
    'steps: for it in 0..iterations {
        let (jtj, jtr) = cur.normal();
        let Some(d) = prior_step(jtj, jtr, &x, p0, p2) else {
            break;
        };
        let last = it + 1 == iterations;
        let mut step = 1.0;
        for _ in 0..4 {
            let cand = clamp([x[0] - step * d.x, x[1] - step * d.y, x[2] - step * d.z]);
            let delta: [f64; 3] = std::array::from_fn(|k| cand[k] - x[k]);
            let (final_step, moved) = match stop {
                Stop::Still => (delta.iter().all(|v| v.abs() <= STILL_RAD), 0.0),
                Stop::Settled(frac) => {
                    let mm = frac * (cur.ss() / n).sqrt();
                    let moved = marker_move(cur.normal().0, &delta);
                    if moved <= mm {
                        break 'steps;
                    }
                    (last_move.is_some_and(|m| moved * (moved / m) <= mm), moved)
                }
            };
            let e = eval(&cand, !final_step && !last);
            if e.objective() < cur.objective() {
                x = cand;
                cur = e;
                if final_step {
                    break 'steps;
                }
                last_move = Some(moved);
                continue 'steps;
            }
            step *= 0.5;
        }
        break;
    }
    (x, cur)
}

/// `√(δᵀ JᵀJ δ)` (`jtj` symmetric): how far a step `δ` moves the markers to first order
/// ([`Stop::Settled`]).
#[inline]
fn marker_move(jtj: &[[f64; 3]; 3], delta: &[f64; 3]) -> f64 {
    let mut q = 0.0;
    for i in 0..3 {
        let row = jtj[i][0] * delta[0] + jtj[i][1] * delta[1] + jtj[i][2] * delta[2];
        q += delta[i] * row;
    }
    q.max(0.0).sqrt()
}

/// The damped Gauss–Newton step of the digit fits: `J^T J + (prior² + 1e-9) I` against
/// `J^T r + prior² (x − p0)`; `None` when the system is singular. The new point is `x − d`.
/// `jtj` is symmetric (its upper half is read): solved by its cofactors (Cramer's rule).
fn prior_step(
    jtj: &[[f64; 3]; 3],
    jtr: &[f64; 3],
    x: &[f64; 3],
    p0: &[f64; 3],
    p2: f64,
) -> Option<DVec3> {
    let damp = p2 + 1e-9;
    let (a00, a11, a22) = (jtj[0][0] + damp, jtj[1][1] + damp, jtj[2][2] + damp);
    let (a01, a02, a12) = (jtj[0][1], jtj[0][2], jtj[1][2]);
    let b: [f64; 3] = std::array::from_fn(|k| jtr[k] + p2 * (x[k] - p0[k]));
    let c00 = a11 * a22 - a12 * a12;
    let c01 = a02 * a12 - a01 * a22;
    let c02 = a01 * a12 - a02 * a11;
    let det = a00 * c00 + a01 * c01 + a02 * c02;
    if !(det.is_finite() && det.abs() > 1e-300) {
        return None;
    }
    let c11 = a00 * a22 - a02 * a02;
    let c12 = a01 * a02 - a00 * a12;
    let c22 = a00 * a11 - a01 * a01;
    let inv = 1.0 / det;
    Some(DVec3::new(
        (c00 * b[0] + c01 * b[1] + c02 * b[2]) * inv,
        (c01 * b[0] + c11 * b[1] + c12 * b[2]) * inv,
        (c02 * b[0] + c12 * b[1] + c22 * b[2]) * inv,
    ))
}
