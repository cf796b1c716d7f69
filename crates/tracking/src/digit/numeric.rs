//! The general path of the digit fit: a forward-difference Jacobian, for a thumb with an
//! MCP abduction (`mid_abd ≠ 0`).

use handpose_kinematics::glam::DVec3;
use handpose_kinematics::{DigitAngles, DigitChain};

use super::{DigitPoint, STILL_RAD, angles, line_search, prior_step};

/// Minimises `Σ |marker_k(θ) − target_k|² + prior² |θ − θ_prior|²` over (abd, base, mid)
/// from `start` (all in the right-hand palm frame, mm and radians; `prior` in mm per
/// radian). At most `iterations` Gauss–Newton steps, each clamped into the joint limits.
/// Returns the angles and the RMS marker residual (mm).
///
/// Forward-difference Jacobian: the general path, for a thumb with an MCP abduction
/// (`mid_abd ≠ 0`), which rotates the distal links about a moving axis.
pub(super) fn fit_digit_numeric(
    chain: &DigitChain,
    points: &[(DigitPoint, DVec3)],
    start: &DigitAngles,
    prior_angles: &DigitAngles,
    prior: f64,
    iterations: usize,
) -> (DigitAngles, f64) {
    let mid_abd = start.mid_abd;
    let p0 = [prior_angles.abd, prior_angles.flex[0], prior_angles.flex[1]];
    let clamp = |x: [f64; 3]| {
        let a = chain.clamp(&angles(chain, x, mid_abd));
        [a.abd, a.flex[0], a.flex[1]]
    };
    let mut x = clamp([start.abd, start.flex[0], start.flex[1]]);
    let objective = |x: &[f64; 3]| {
        let a = angles(chain, *x, mid_abd);
        let mut s = 0.0;
        for (p, t) in points {
            s += (p.position(chain, &a) - *t).length_squared();
        }
        for k in 0..3 {
            s += (prior * (x[k] - p0[k])).powi(2);
        }
        s
    };
    let mut f = objective(&x);
    let h = 1e-6;
    for _ in 0..iterations {
        let a = angles(chain, x, mid_abd);
        // J^T J and J^T r over the marker residuals (forward differences), plus the prior.
        let mut jtj = [[0.0f64; 3]; 3];
        let mut jtr = [0.0f64; 3];
        for (p, t) in points {
            let r = p.position(chain, &a) - *t;
            let mut cols = [DVec3::ZERO; 3];
            for (k, col) in cols.iter_mut().enumerate() {
                let mut xk = x;
                xk[k] += h;
                *col = (p.position(chain, &angles(chain, xk, mid_abd)) - (r + *t)) / h;
            }
            for i in 0..3 {
                jtr[i] += cols[i].dot(r);
                for j in 0..3 {
                    jtj[i][j] += cols[i].dot(cols[j]);
                }
            }
        }
        let Some(d) = prior_step(jtj, jtr, &x, &p0, prior * prior) else {
            break;
        };
        let mut fc = f;
        match line_search(&x, d, f, STILL_RAD, clamp, |c, _| {
            fc = objective(c);
            fc
        }) {
            Some((next, moved)) => {
                f = fc;
                x = next;
                if !moved {
                    break;
                }
            }
            None => break,
        }
    }
    let a = angles(chain, x, mid_abd);
    let n = points.len().max(1) as f64;
    let ss: f64 = points
        .iter()
        .map(|(p, t)| (p.position(chain, &a) - *t).length_squared())
        .sum();
    (a, (ss / n).sqrt())
}
