//! The general path of the digit fit: a forward-difference Jacobian, for a thumb with an
//! MCP abduction (`mid_abd ≠ 0`).

use handpose_kinematics::glam::DVec3;
use handpose_kinematics::{DigitAngles, DigitChain};

use super::{Steps, Stop, Sums, angles, iterate, marker};
use handpose_kinematics::ChainPlace;

/// Minimises `Σ |marker_k(θ) − target_k|² + prior² |θ − θ_prior|²` over (abd, base, mid)
/// from `start` (all in the right-hand palm frame, mm and radians; `prior` in mm per
/// radian). At most `iterations` Gauss–Newton steps, each clamped into the joint limits,
/// stopped as `stop` says. Returns the angles and the RMS marker residual (mm).
///
/// Forward-difference Jacobian: the general path, for a thumb with an MCP abduction
/// (`mid_abd ≠ 0`), which rotates the distal links about a moving axis.
pub(super) fn fit_digit_numeric(
    chain: &DigitChain,
    points: &[(ChainPlace, DVec3)],
    start: &DigitAngles,
    prior_angles: &DigitAngles,
    prior: f64,
    iterations: usize,
    stop: Stop,
) -> (DigitAngles, f64) {
    let mid_abd = start.mid_abd;
    let p0 = [prior_angles.abd, prior_angles.flex[0], prior_angles.flex[1]];
    let clamp = |x: [f64; 3]| {
        let a = chain.clamp(&angles(chain, x, mid_abd));
        [a.abd, a.flex[0], a.flex[1]]
    };
    let eval = |x: &[f64; 3], jacobian: bool| {
        let a = angles(chain, *x, mid_abd);
        let mut e = Numeric {
            f: 0.0,
            ss: 0.0,
            jtj: [[0.0; 3]; 3],
            jtr: [0.0; 3],
        };
        let h = 1e-6;
        for (p, t) in points {
            let r = marker(chain, &a, p) - *t;
            e.ss += r.length_squared();
            if !jacobian {
                continue;
            }
            // J^T J and J^T r over the marker residuals (forward differences).
            let mut cols = [DVec3::ZERO; 3];
            for (k, col) in cols.iter_mut().enumerate() {
                let mut xk = *x;
                xk[k] += h;
                *col = (marker(chain, &angles(chain, xk, mid_abd), p) - (r + *t)) / h;
            }
            for i in 0..3 {
                e.jtr[i] += cols[i].dot(r);
                for j in 0..3 {
                    e.jtj[i][j] += cols[i].dot(cols[j]);
                }
            }
        }
        e.f = e.ss;
        for k in 0..3 {
            e.f += (prior * (x[k] - p0[k])).powi(2);
        }
        e
    };
    let x = clamp([start.abd, start.flex[0], start.flex[1]]);
    let cur = eval(&x, iterations > 0);
    let n = points.len().max(1) as f64;
    let steps = Steps {
        p0: &p0,
        p2: prior * prior,
        iterations,
        stop,
        markers: n,
    };
    let (x, cur) = iterate(x, cur, &steps, clamp, eval);
    (angles(chain, x, mid_abd), (cur.ss / n).sqrt())
}

/// One evaluation of the general path: the objective, the markers' sum of squares and the
/// normal equations' sums (zero without the Jacobian).
struct Numeric {
    f: f64,
    ss: f64,
    jtj: [[f64; 3]; 3],
    jtr: [f64; 3],
}

impl Sums for Numeric {
    fn objective(&self) -> f64 {
        self.f
    }

    fn normal(&self) -> (&[[f64; 3]; 3], &[f64; 3]) {
        (&self.jtj, &self.jtr)
    }

    fn ss(&self) -> f64 {
        self.ss
    }
}
