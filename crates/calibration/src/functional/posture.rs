//! A digit's posture in one frame: the tip's inverse kinematics, or the least-squares fit
//! to every seen marker.

use handpose_kinematics::branches::{Branches, solve_branches};
use handpose_kinematics::glam::DVec3;
use handpose_kinematics::{DigitAngles, DigitChain, IkMode};
use handpose_tls::nalgebra::{Matrix3, Vector3};

/// The tip's inverse kinematics and the link marker's prediction at that posture, choosing
/// between the two solutions of a nearly straight digit by the link marker
/// ([`solve_branches`], as the measure and the tracker).
#[inline]
pub(crate) fn solve_frame(
    chain: &DigitChain,
    marker: (usize, f64, f64),
    tip: DVec3,
    link: Option<DVec3>,
) -> Option<(DigitAngles, f64, Option<DVec3>)> {
    let (l, along, dorsal) = marker;
    let predict = |a: &DigitAngles| chain.link_point(a, l, along, dorsal);
    let misfit = |a: &DigitAngles| link.map_or(0.0, |o| (predict(a) - o).length_squared());
    let branches = Branches::new(chain);
    let sol = solve_branches(
        chain,
        &branches,
        tip,
        IkMode::Exact,
        None,
        None,
        0.0,
        misfit,
    )
    .ok()?;
    Some((
        sol.angles,
        sol.residual_mm,
        link.map(|_| predict(&sol.angles)),
    ))
}

/// Where a marker sits on a digit's chain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum ChainPoint {
    /// The tip marker.
    Tip,
    /// On link `.0`, `.1` mm along it, `.2` mm dorsal.
    Link(usize, f64, f64),
}

impl ChainPoint {
    #[inline]
    pub(crate) fn position(&self, chain: &DigitChain, a: &DigitAngles) -> DVec3 {
        match *self {
            ChainPoint::Tip => chain.tip_marker(a),
            ChainPoint::Link(l, along, dorsal) => chain.link_point(a, l, along, dorsal),
        }
    }
}

/// The digit's angles (abduction, base and middle flexion; the last joint coupled) that fit
/// every seen marker of the digit best in the least-squares sense, from `start`, within the
/// joint limits (damped Gauss–Newton; a weak pull toward `start` fixes what the markers
/// leave open, such as the middle joint when only a first-link marker is seen).
pub(crate) fn fit_posture(
    chain: &DigitChain,
    points: &[(ChainPoint, DVec3)],
    start: &DigitAngles,
) -> DigitAngles {
    let make = |x: [f64; 3]| {
        let mut a = chain.clamp(&DigitAngles::coupled(x[0], x[1], x[2], chain.coupling()));
        a.mid_abd = start.mid_abd;
        a
    };
    let s0 = make([start.abd, start.flex[0], start.flex[1]]);
    let x0 = [s0.abd, s0.flex[0], s0.flex[1]];
    let pull = 1e-2; // mm per radian
    let cost_of = |x: [f64; 3]| -> f64 {
        let a = make(x);
        points
            .iter()
            .map(|(p, t)| (p.position(chain, &a) - *t).length_squared())
            .sum::<f64>()
            + (0..3).map(|j| (pull * (x[j] - x0[j])).powi(2)).sum::<f64>()
    };
    let mut x = x0;
    let mut cost = cost_of(x);
    let mut lambda = 1e-3;
    for _ in 0..20 {
        let a = make(x);
        let mut jtj = [[0.0f64; 3]; 3];
        let mut jtr = [0.0f64; 3];
        let h = 1e-6;
        for (p, t) in points {
            let q = p.position(chain, &a);
            let r = q - *t;
            let mut cols = [DVec3::ZERO; 3];
            for (j, col) in cols.iter_mut().enumerate() {
                let mut xp = x;
                xp[j] += h;
                *col = (p.position(chain, &make(xp)) - q) / h;
            }
            for i in 0..3 {
                jtr[i] += cols[i].dot(r);
                for j in 0..3 {
                    jtj[i][j] += cols[i].dot(cols[j]);
                }
            }
        }
        for j in 0..3 {
            jtj[j][j] += pull * pull;
            jtr[j] += pull * pull * (x[j] - x0[j]);
        }
        let mut improved = false;
        for _ in 0..8 {
            let mut m = Matrix3::<f64>::zeros();
            for i in 0..3 {
                for j in 0..3 {
                    m[(i, j)] = jtj[i][j];
                }
                m[(i, i)] += lambda * (jtj[i][i] + 1e-9);
            }
            let Some(d) = m.lu().solve(&Vector3::new(-jtr[0], -jtr[1], -jtr[2])) else {
                break;
            };
            let xn = make([x[0] + d[0], x[1] + d[1], x[2] + d[2]]);
            let xn = [xn.abd, xn.flex[0], xn.flex[1]];
            let cn = cost_of(xn);
            if cn < cost {
                let done = cost - cn < 1e-10 * cost.max(1e-12);
                x = xn;
                cost = cn;
                lambda = (lambda / 3.0).max(1e-9);
                improved = !done;
                break;
            }
            lambda *= 8.0;
        }
        if !improved {
            break;
        }
    }
    make(x)
}
