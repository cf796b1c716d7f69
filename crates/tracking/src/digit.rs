//! Fitting a digit's angles to whatever of its markers is seen: a small damped Gauss–Newton
//! over the digit's three free angles (abduction, base flexion, middle flexion; the last
//! joint coupled), with a prior toward a given posture (the prediction) that fixes the
//! angles the seen markers do not determine.

use handpose_kinematics::glam::{DMat3, DVec3};
use handpose_kinematics::{DigitAngles, DigitChain};

/// Where a marker sits on a digit, in the chain's terms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum DigitPoint {
    /// The tip marker.
    Tip,
    /// A marker on link `link` at `along` mm from its proximal joint, `dorsal` mm nail-side.
    Link {
        link: usize,
        along: f64,
        dorsal: f64,
    },
}

impl DigitPoint {
    /// The marker in the right-hand palm frame.
    #[inline]
    pub(crate) fn position(&self, chain: &DigitChain, a: &DigitAngles) -> DVec3 {
        match *self {
            DigitPoint::Tip => chain.tip_marker(a),
            DigitPoint::Link {
                link,
                along,
                dorsal,
            } => chain.link_point(a, link, along, dorsal),
        }
    }
}

#[inline]
fn angles(chain: &DigitChain, x: [f64; 3], mid_abd: f64) -> DigitAngles {
    let mut a = DigitAngles::coupled(x[0], x[1], x[2], chain.coupling());
    a.mid_abd = mid_abd;
    a
}

/// Minimises `Σ |marker_k(θ) − target_k|² + prior² |θ − θ_prior|²` over (abd, base, mid)
/// from `start` (all in the right-hand palm frame, mm and radians; `prior` in mm per
/// radian). At most `iterations` Gauss–Newton steps, each clamped into the joint limits.
/// Returns the angles and the RMS marker residual (mm).
pub(crate) fn fit_digit(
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
        let p2 = prior * prior;
        for k in 0..3 {
            jtj[k][k] += p2 + 1e-9;
            jtr[k] += p2 * (x[k] - p0[k]);
        }
        let m = DMat3::from_cols_array_2d(&jtj);
        let det = m.determinant();
        if !(det.is_finite() && det.abs() > 1e-300) {
            break;
        }
        let d = m.inverse() * DVec3::from_array(jtr);
        let mut step = 1.0;
        let mut improved = false;
        for _ in 0..4 {
            let cand = clamp([x[0] - step * d.x, x[1] - step * d.y, x[2] - step * d.z]);
            let fc = objective(&cand);
            if fc < f {
                let moved = (cand[0] - x[0])
                    .abs()
                    .max((cand[1] - x[1]).abs())
                    .max((cand[2] - x[2]).abs());
                x = cand;
                f = fc;
                improved = moved > 1e-10;
                break;
            }
            step *= 0.5;
        }
        if !improved {
            break;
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

#[cfg(test)]
mod tests {
    use super::*;
    use handpose_kinematics::{Digit, Hand, Side};

    #[test]
    fn recovers_angles_from_a_tip_and_a_link_marker() {
        let hand = Hand::average(Side::Right);
        let c = hand.chain(Digit::Ring);
        let truth = DigitAngles::coupled(0.1, 0.5, 0.7, c.coupling());
        let link = DigitPoint::Link {
            link: 1,
            along: 10.0,
            dorsal: 7.0,
        };
        let pts = [
            (DigitPoint::Tip, c.tip_marker(&truth)),
            (link, link.position(c, &truth)),
        ];
        let start = c.rest();
        let (a, rms) = fit_digit(c, &pts, &start, &start, 1e-3, 20);
        assert!(rms < 1e-3, "rms {rms}");
        assert!((a.flex[1] - 0.7).abs() < 1e-3 && (a.abd - 0.1).abs() < 1e-3);
    }

    #[test]
    fn a_proximal_marker_keeps_the_prior_for_the_middle_joint() {
        let hand = Hand::average(Side::Right);
        let c = hand.chain(Digit::Index);
        let truth = DigitAngles::coupled(-0.1, 0.6, 0.9, c.coupling());
        let link = DigitPoint::Link {
            link: 0,
            along: 25.0,
            dorsal: 8.0,
        };
        let prior = DigitAngles::coupled(0.0, 0.3, 0.5, c.coupling());
        let (a, rms) = fit_digit(
            c,
            &[(link, link.position(c, &truth))],
            &prior,
            &prior,
            1.0,
            20,
        );
        assert!(rms < 0.05, "rms {rms}");
        assert!((a.flex[0] - 0.6).abs() < 0.01 && (a.abd + 0.1).abs() < 0.01);
        assert!((a.flex[1] - 0.5).abs() < 1e-6);
    }
}
