//! Fitting a digit's angles to whatever of its markers is seen: a small damped Gauss–Newton
//! over the digit's three free angles (abduction, base flexion, middle flexion; the last
//! joint coupled), with a prior toward a given posture (the prediction) that fixes the
//! angles the seen markers do not determine. The markers and their Jacobian come in closed
//! form from one evaluation of the chain (four `sin_cos` for all of a digit's markers,
//! [`handpose_kinematics::trig::sin_cos`]).

use handpose_kinematics::glam::DVec3;
use handpose_kinematics::trig::sin_cos;
use handpose_kinematics::{ChainPlace, Digit, DigitAngles, DigitChain};

mod iterate;
mod numeric;
pub(crate) use iterate::Stop;
use iterate::{Steps, Sums, iterate};
use numeric::fit_digit_numeric;

/// The marker `p` in the right-hand palm frame: its chain's
/// [`DigitChain::link_point`] (to round-off; with `mid_abd = 0` the closed form of
/// [`positions`], bit for bit). The tracker's one way to a marker: [`ChainPlace::position`]
/// (libm's `sin_cos`) differs from it by round-off.
#[inline]
pub(crate) fn marker(chain: &DigitChain, a: &DigitAngles, p: &ChainPlace) -> DVec3 {
    if a.mid_abd != 0.0 {
        return p.position(chain, a);
    }
    let mut out = [DVec3::ZERO; MAX_DIGIT_MARKERS];
    positions(chain, a, std::slice::from_ref(p), &mut out);
    out[0]
}

/// A place that fills the unused tail of the closed-form paths' fixed arrays (never read).
pub(crate) const UNUSED: ChainPlace = ChainPlace {
    digit: Digit::Thumb,
    tip: false,
    link: 0,
    along_mm: 0.0,
    dorsal_mm: 0.0,
};

#[inline]
fn angles(chain: &DigitChain, x: [f64; 3], mid_abd: f64) -> DigitAngles {
    let mut a = DigitAngles::coupled(x[0], x[1], x[2], chain.coupling());
    a.mid_abd = mid_abd;
    a
}

/// Most markers per digit of the closed-form paths ([`positions`], [`fit_digit`]); a digit
/// with more takes the general path.
pub(crate) const MAX_DIGIT_MARKERS: usize = 8;

/// The digit's markers `points` at the angles `a` (right-hand palm frame) into `out`, one
/// `sin_cos` per joint for all of them ([`handpose_kinematics::trig::sin_cos`]): the same
/// operations as [`DigitChain::link_point`], with its `sin_cos` (within 2 ulp of libm's,
/// so the points agree to about 1e-13 mm). A thumb with an MCP abduction (`mid_abd ≠ 0`)
/// takes the chain's own.
pub(crate) fn positions(
    chain: &DigitChain,
    a: &DigitAngles,
    points: &[ChainPlace],
    out: &mut [DVec3; MAX_DIGIT_MARKERS],
) {
    if a.mid_abd != 0.0 || points.len() > MAX_DIGIT_MARKERS {
        for (o, p) in out.iter_mut().zip(points) {
            *o = p.position(chain, a);
        }
        return;
    }
    Trig::new(&chain.links(), a, top_link(points)).place(chain, points, out);
}

/// The highest link with one of `points` (0 for none).
#[inline]
pub(crate) fn top_link(points: &[ChainPlace]) -> usize {
    points.iter().map(|p| p.link).max().unwrap_or(0)
}

/// The trigonometry of one evaluation of a digit's closed form (`mid_abd = 0`) at the
/// angles it was made from, up to link `top`: the one home of the chain's angle sums, so
/// that [`positions`] and the least squares' evaluations ([`Planar`]) agree bit for bit and
/// one can reuse the other's (the jump check's markers at the prediction and the warm fit's
/// first evaluation; the fit's last evaluation and the model's markers at the fit).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Trig {
    /// The angles it was made from: abduction and the three flexions.
    at: [f64; 4],
    /// Highest link evaluated.
    top: usize,
    /// (sin, cos) of the abduction.
    abd: (f64, f64),
    /// Per link: (sin φ, cos φ) of its cumulative flexion.
    sc: [(f64, f64); 3],
    /// Per link: the flexion-plane point of its proximal joint, `Σ_{k<L} l_k e(φ_k)` with
    /// `e(φ) = (cos φ, −sin φ)`.
    joint: [(f64, f64); 3],
}

impl Trig {
    /// The sines and cosines at `a` (`mid_abd` ignored) for links `0..=top` of a chain with
    /// link lengths `links`: `φ_L = Σ_{k≤L} flex_k`, summed in that order.
    #[inline(always)]
    pub(crate) fn new(links: &[f64; 3], a: &DigitAngles, top: usize) -> Trig {
        let mut sc = [(0.0, 1.0); 3];
        let mut joint = [(0.0, 0.0); 3];
        let mut phi = 0.0;
        for k in 0..=top {
            phi += a.flex[k];
            sc[k] = sin_cos(phi);
            if k < top {
                let (s, c) = sc[k];
                // e(φ) = (c, −s)
                joint[k + 1] = (joint[k].0 + links[k] * c, joint[k].1 + links[k] * -s);
            }
        }
        Trig {
            at: [a.abd, a.flex[0], a.flex[1], a.flex[2]],
            top,
            abd: sin_cos(a.abd),
            sc,
            joint,
        }
    }

    /// Whether it was made at exactly `a` (bit for bit) up to at least link `top`.
    #[inline]
    pub(crate) fn is_at(&self, a: &DigitAngles, top: usize) -> bool {
        let b = [a.abd, a.flex[0], a.flex[1], a.flex[2]];
        a.mid_abd == 0.0
            && self.top >= top
            && self
                .at
                .iter()
                .zip(&b)
                .all(|(p, q)| p.to_bits() == q.to_bits())
    }

    /// The markers `points` of `chain` (whose links `0..=top` it has) into `out`.
    #[inline]
    pub(crate) fn place(
        &self,
        chain: &DigitChain,
        points: &[ChainPlace],
        out: &mut [DVec3; MAX_DIGIT_MARKERS],
    ) {
        let t = self;
        let [u0, w0, n] = chain.frame();
        let (s, c) = t.abd;
        let u = u0 * c + w0 * s;
        // The base moved by its slide at this base flexion (cos φ_0 from the trig).
        let base = if chain.slides() {
            chain.base() + chain.base_shift_cos(t.sc[0].1)
        } else {
            chain.base()
        };
        for (o, p) in out.iter_mut().zip(points) {
            let (s, c) = t.sc[p.link];
            let mut q = t.joint[p.link];
            q.0 += p.along_mm * c + p.dorsal_mm * s;
            q.1 += -p.along_mm * s + p.dorsal_mm * c;
            *o = base + u * q.0 + n * q.1;
        }
    }
}

/// Minimises `Σ |marker_k(θ) − target_k|² + prior² |θ − θ_prior|²` over (abd, base, mid)
/// from `start` (all in the right-hand palm frame, mm and radians; `prior` in mm per
/// radian). At most `iterations` Gauss–Newton steps, each clamped into the joint limits,
/// stopped at a point that did not move ([`Stop::Still`]). Returns the angles and the RMS
/// marker residual (mm).
///
/// With `mid_abd = 0` (every digit the tracker solves) the markers and their Jacobian come
/// in closed form from one evaluation of the chain ([`Planar`]: four `sin_cos` per
/// evaluation for all the digit's markers); otherwise by forward differences.
pub(crate) fn fit_digit(
    chain: &DigitChain,
    points: &[(ChainPlace, DVec3)],
    start: &DigitAngles,
    prior_angles: &DigitAngles,
    prior: f64,
    iterations: usize,
) -> (DigitAngles, f64) {
    let (a, rms, _) = fit_digit_flexed(
        chain,
        points,
        start,
        prior_angles,
        prior,
        0.0,
        iterations,
        Stop::Still,
        None,
    );
    (a, rms)
}

/// [`fit_digit`] with the anatomical coupling of a finger's MCP: its abduction range closes
/// as it flexes (the collateral ligaments tighten over the metacarpal head), and at 90°
/// flexion an abduction only turns the finger about its own length, which the dorsal
/// markers barely see. The objective gains the residual `abd_flexed · abd · sin(base)`
/// (mm, `abd_flexed` in mm per radian; the abduction measured from the digit's zero): no
/// pull on a straight finger, the full weight on one flexed 90°. Not a temporal prior: the
/// same posture gets the same pull in every frame. `abd_flexed = 0` is [`fit_digit`].
///
/// The iterations stop as `stop` says ([`fit_digit`]: [`Stop::Still`]).
///
/// `start_trig`: the chain's trigonometry at `start`, if at hand (used when made at the
/// clamped start, bit for bit: [`Trig::is_at`]). Returns also the trigonometry at the
/// returned angles (`None` on the general path), from which [`Trig::place`] gives the
/// digit's markers there.
#[allow(clippy::too_many_arguments)]
pub(crate) fn fit_digit_flexed(
    chain: &DigitChain,
    points: &[(ChainPlace, DVec3)],
    start: &DigitAngles,
    prior_angles: &DigitAngles,
    prior: f64,
    abd_flexed: f64,
    iterations: usize,
    stop: Stop,
    start_trig: Option<&Trig>,
) -> (DigitAngles, f64, Option<Trig>) {
    if start.mid_abd != 0.0 || points.len() > MAX_DIGIT_MARKERS {
        let (a, rms) =
            fit_digit_numeric(chain, points, start, prior_angles, prior, iterations, stop);
        return (a, rms, None);
    }
    let planar = Planar::new(chain, points, abd_flexed);
    let p0 = [prior_angles.abd, prior_angles.flex[0], prior_angles.flex[1]];
    // `DigitChain::clamp` of the three free angles: NaN to rest, then into the limits.
    let lim = chain.limits();
    let rest = chain.rest();
    let ranges = [
        (lim.abd, rest.abd),
        (lim.base, rest.flex[0]),
        (lim.mid, rest.flex[1]),
    ];
    let clamp = |x: [f64; 3]| {
        std::array::from_fn(|k| {
            let (range, fallback) = ranges[k];
            let (lo, hi) = (range.min, range.max);
            let v = if x[k].is_nan() { fallback } else { x[k] };
            v.clamp(lo, hi)
        })
    };
    let p2 = prior * prior;
    let x = clamp([start.abd, start.flex[0], start.flex[1]]);
    let cur = match start_trig {
        Some(t) if t.is_at(&angles(chain, x, 0.0), planar.top) => {
            planar.eval_trig(*t, &x, &p0, p2, iterations > 0)
        }
        _ => planar.eval(&x, &p0, p2, iterations > 0),
    };
    let n = points.len().max(1) as f64;
    let steps = Steps {
        p0: &p0,
        p2,
        iterations,
        stop,
        markers: n,
    };
    let eval = |c: &[f64; 3], jacobian| planar.eval(c, &p0, p2, jacobian);
    let (x, cur) = iterate(x, cur, &steps, clamp, eval);
    (angles(chain, x, 0.0), (cur.ss / n).sqrt(), Some(cur.trig))
}

/// A digit's markers in closed form, for `mid_abd = 0`: the marker on link `L` at `along`
/// mm and `dorsal` mm is `base + u(abd) P_x + n P_y` (u, u' and n orthonormal) with the
/// flexion-plane point
/// `P = Σ_{k<L} l_k e(φ_k) + along e(φ_L) + dorsal ν(φ_L)`, `e(φ) = (cos φ, −sin φ)`,
/// `ν(φ) = (sin φ, cos φ)`, `φ_0 = base`, `φ_1 = base + mid`, `φ_2 = base + mid + κ mid`
/// (summed in that order, [`Trig`]) − that is, [`DigitChain::link_point`]. Derivatives: `∂/∂abd = u'(abd) P_x`;
/// `de/dφ = −ν`, `dν/dφ = e`, and `∂φ_k/∂base = 1`, `∂φ_k/∂mid = (0, 1, 1 + κ)_k`.
struct Planar<'a> {
    chain: &'a DigitChain,
    base: DVec3,
    u0: DVec3,
    w0: DVec3,
    n: DVec3,
    links: [f64; 3],
    coupling: f64,
    /// Highest link with a marker.
    top: usize,
    /// The markers and their targets.
    points: &'a [(ChainPlace, DVec3)],
    /// Weight (mm per radian) of the residual `abd · sin(base)` ([`fit_digit_flexed`]).
    abd_flexed: f64,
}

/// The sums of one evaluation: `J^T J`, `J^T r` of the marker residuals, their sum of
/// squares `ss` and the objective `f = ss + prior² |θ − θ_prior|²` (plus the squared
/// residual of [`fit_digit_flexed`]).
#[derive(Clone, Copy)]
struct Eval {
    /// The chain's trigonometry at the point.
    trig: Trig,
    f: f64,
    ss: f64,
    jtj: [[f64; 3]; 3],
    jtr: [f64; 3],
}

impl Sums for Eval {
    #[inline(always)]
    fn objective(&self) -> f64 {
        self.f
    }

    #[inline(always)]
    fn normal(&self) -> (&[[f64; 3]; 3], &[f64; 3]) {
        (&self.jtj, &self.jtr)
    }

    #[inline(always)]
    fn ss(&self) -> f64 {
        self.ss
    }
}

impl<'a> Planar<'a> {
    fn new(
        chain: &'a DigitChain,
        points: &'a [(ChainPlace, DVec3)],
        abd_flexed: f64,
    ) -> Planar<'a> {
        let [u0, w0, n] = chain.frame();
        let top = points.iter().map(|(p, _)| p.link).max().unwrap_or(0);
        Planar {
            chain,
            base: chain.base(),
            u0,
            w0,
            n,
            links: chain.links(),
            coupling: chain.coupling(),
            top,
            points,
            abd_flexed,
        }
    }

    /// The base at the trig's base flexion and the base column's extra part `v sin base` in
    /// the (du, u, n) frame: a sliding base moves every marker by `v (1 − cos base)`
    /// ([`DigitChain::base_shift_cos`]); a rigid one is the base and zero.
    #[inline(always)]
    fn slid_base(&self, t: &Trig, du: DVec3, u: DVec3) -> (DVec3, (f64, f64, f64)) {
        if !self.chain.slides() {
            return (self.base, (0.0, 0.0, 0.0));
        }
        let (sb, cb) = t.sc[0];
        let v = self.chain.base_slide() * sb;
        (
            self.base + self.chain.base_shift_cos(cb),
            (du.dot(v), u.dot(v), self.n.dot(v)),
        )
    }

    /// The objective at `x`, with `J^T J` and `J^T r` only when `jacobian` (else zero).
    #[inline(always)]
    fn eval(&self, x: &[f64; 3], p0: &[f64; 3], p2: f64, jacobian: bool) -> Eval {
        let a = DigitAngles::coupled(x[0], x[1], x[2], self.coupling);
        self.eval_trig(Trig::new(&self.links, &a, self.top), x, p0, p2, jacobian)
    }

    /// [`Planar::eval`] with the chain's trigonometry at `x` given (made at `x`'s coupled
    /// angles up to at least `top`).
    #[inline(always)]
    fn eval_trig(&self, t: Trig, x: &[f64; 3], p0: &[f64; 3], p2: f64, jacobian: bool) -> Eval {
        let (sa, ca) = t.abd;
        let u = self.u0 * ca + self.w0 * sa;
        let du = self.w0 * ca - self.u0 * sa;
        // ∂φ_k/∂mid.
        let dmid = [0.0, 1.0, 1.0 + self.coupling];
        // Per link: (cos φ, sin φ), and the running sums of Σ l e(φ) (the trig's joints),
        // Σ l ν(φ), and of Σ l ∂φ/∂mid ν(φ) over the links before it.
        let sc: [(f64, f64); 3] = std::array::from_fn(|l| (t.sc[l].1, t.sc[l].0));
        let acc_e = t.joint;
        let mut acc_nu = [(0.0, 0.0); 3];
        let mut acc_nu_mid = [(0.0, 0.0); 3];
        // (Only the Jacobian reads them.)
        let top = if jacobian { self.top } else { 0 };
        for l in 1..=top {
            let (c, s) = sc[l - 1];
            let lk = self.links[l - 1];
            acc_nu[l] = (acc_nu[l - 1].0 + lk * s, acc_nu[l - 1].1 + lk * c);
            acc_nu_mid[l] = (
                acc_nu_mid[l - 1].0 + lk * dmid[l - 1] * s,
                acc_nu_mid[l - 1].1 + lk * dmid[l - 1] * c,
            );
        }
        let mut out = Eval {
            trig: t,
            f: 0.0,
            ss: 0.0,
            jtj: [[0.0; 3]; 3],
            jtr: [0.0; 3],
        };
        let slides = self.chain.slides();
        let (base, dv) = self.slid_base(&t, du, u);
        for (p, target) in self.points {
            let (l, along, dorsal) = (p.link, p.along_mm, p.dorsal_mm);
            let (c, s) = sc[l];
            // e(φ_L) = (c, −s), ν(φ_L) = (s, c).
            let px = acc_e[l].0 + along * c + dorsal * s;
            let py = acc_e[l].1 - along * s + dorsal * c;
            let r = base + u * px + self.n * py - target;
            out.ss += r.length_squared();
            if !jacobian {
                continue;
            }
            // ∂P/∂base = −Σ l ν − along ν + dorsal e.
            let mut bx = -acc_nu[l].0 - along * s + dorsal * c;
            let mut by = -acc_nu[l].1 - along * c - dorsal * s;
            let m = dmid[l];
            let mx = -acc_nu_mid[l].0 + m * (-along * s + dorsal * c);
            let my = -acc_nu_mid[l].1 + m * (-along * c - dorsal * s);
            // The columns are `du px`, `u bx + n by`, `u mx + n my`, and (du, u, n) is
            // orthonormal (the chain's frame turned about n): their products in the plane.
            let (rd, ru, rn) = (du.dot(r), u.dot(r), self.n.dot(r));
            if slides {
                // The base column's part along du, and its in-plane parts moved.
                bx += dv.1;
                by += dv.2;
                out.jtr[1] += dv.0 * rd;
                out.jtj[0][1] += px * dv.0;
                out.jtj[1][1] += dv.0 * dv.0;
            }
            out.jtr[0] += px * rd;
            out.jtr[1] += bx * ru + by * rn;
            out.jtr[2] += mx * ru + my * rn;
            out.jtj[0][0] += px * px;
            out.jtj[1][1] += bx * bx + by * by;
            out.jtj[1][2] += bx * mx + by * my;
            out.jtj[2][2] += mx * mx + my * my;
        }
        let mut prior_ss = 0.0;
        if self.abd_flexed > 0.0 {
            // r = w abd sin(base): ∂r/∂abd = w sin(base), ∂r/∂base = w abd cos(base).
            // sc[0] = (cos, sin) of φ_0 = base.
            let (cb, sb) = sc[0];
            let w = self.abd_flexed;
            let r = w * x[0] * sb;
            if jacobian {
                let j = [w * sb, w * x[0] * cb];
                for i in 0..2 {
                    out.jtr[i] += j[i] * r;
                    for k in i..2 {
                        out.jtj[i][k] += j[i] * j[k];
                    }
                }
            }
            prior_ss += r * r;
        }
        let jtj = &mut out.jtj;
        (jtj[1][0], jtj[2][0], jtj[2][1]) = (jtj[0][1], jtj[0][2], jtj[1][2]);
        let dp = [x[0] - p0[0], x[1] - p0[1], x[2] - p0[2]];
        prior_ss += p2 * dp[0] * dp[0];
        prior_ss += p2 * dp[1] * dp[1];
        prior_ss += p2 * dp[2] * dp[2];
        out.f = out.ss + prior_ss;
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use handpose_kinematics::{Attachment, Hand, Side};

    /// Digit `d`'s tip marker on its chain `c`.
    fn tip(d: Digit, c: &DigitChain) -> ChainPlace {
        Attachment::Tip(d).place(|_| c).chain().unwrap()
    }

    /// A marker on link `link` at `along` mm, `dorsal` mm nail-side.
    fn link(link: usize, along: f64, dorsal: f64) -> ChainPlace {
        ChainPlace {
            link,
            along_mm: along,
            dorsal_mm: dorsal,
            ..UNUSED
        }
    }

    /// The average hand with every digit's base sliding (as the real glove's middle).
    fn sliding() -> Hand {
        let mut m = handpose_kinematics::HandModel::average(Side::Right);
        for d in Digit::ALL {
            m.digits.get_mut(d).base_slide_mm = (-6.6, 1.5, -5.0);
        }
        Hand::new(m).unwrap()
    }

    #[test]
    fn closed_form_markers_and_jacobian_match_the_chain() {
        for hand in [Hand::average(Side::Right), sliding()] {
            closed_form_matches(&hand);
        }
    }

    fn closed_form_matches(hand: &Hand) {
        for d in Digit::ALL {
            let c = hand.chain(d);
            let pts: Vec<(ChainPlace, DVec3)> = [
                tip(d, c),
                link(0, 12.0, 8.0),
                link(1, 9.0, 7.0),
                link(2, 4.0, -3.0),
            ]
            .iter()
            .map(|p| (*p, DVec3::new(1.0, 2.0, 3.0)))
            .collect();
            let x = [0.11, 0.42, 0.63];
            let a = angles(c, x, 0.0);
            // One marker at a time: its residual is the single term of `ss`, its Jacobian
            // the diagonal of J^T J (squared column norms) and J^T r.
            for (p, t) in &pts {
                let single = [(*p, *t)];
                let one = Planar::new(c, &single, 0.0);
                let e = one.eval(&x, &x, 0.0, true);
                let r = marker(c, &a, p) - *t;
                assert!((e.ss - r.length_squared()).abs() < 1e-9 * (1.0 + e.ss));
                let h = 1e-6;
                for k in 0..3 {
                    let (mut hi, mut lo) = (x, x);
                    hi[k] += h;
                    lo[k] -= h;
                    let col = (marker(c, &angles(c, hi, 0.0), p)
                        - marker(c, &angles(c, lo, 0.0), p))
                        / (2.0 * h);
                    assert!(
                        (e.jtr[k] - col.dot(r)).abs() < 1e-4 * (1.0 + e.jtr[k].abs()),
                        "{d:?} {k} {} {} slides {}",
                        e.jtr[k],
                        col.dot(r),
                        c.slides()
                    );
                    assert!(
                        (e.jtj[k][k] - col.length_squared()).abs() < 1e-4 * (1.0 + e.jtj[k][k])
                    );
                }
                // The off-diagonal products (the slide's base column has a part along du).
                let cols: Vec<DVec3> = (0..3)
                    .map(|k| {
                        let (mut hi, mut lo) = (x, x);
                        hi[k] += h;
                        lo[k] -= h;
                        (marker(c, &angles(c, hi, 0.0), p) - marker(c, &angles(c, lo, 0.0), p))
                            / (2.0 * h)
                    })
                    .collect();
                for (i, j) in [(0, 1), (0, 2), (1, 2)] {
                    let want = cols[i].dot(cols[j]);
                    let scale = cols[i].length() * cols[j].length();
                    assert!(
                        (e.jtj[i][j] - want).abs() < 1e-6 * (1.0 + scale),
                        "{d:?} {i}{j}: {} {want}",
                        e.jtj[i][j]
                    );
                }
            }
        }
    }

    #[test]
    fn positions_are_the_markers_bit_for_bit_and_the_chains_link_points_to_round_off() {
        for hand in [Hand::average(Side::Right), sliding()] {
            positions_match(&hand);
        }
    }

    fn positions_match(hand: &Hand) {
        for d in Digit::ALL {
            let c = hand.chain(d);
            let pts = [link(1, 9.0, 7.0), tip(d, c), link(0, 12.0, 8.0)];
            for a in [
                c.rest(),
                DigitAngles::coupled(-0.12, 0.7, 1.1, c.coupling()),
                DigitAngles {
                    mid_abd: 0.2,
                    ..c.rest()
                },
            ] {
                for n in 1..=pts.len() {
                    let mut out = [DVec3::ZERO; MAX_DIGIT_MARKERS];
                    positions(c, &a, &pts[..n], &mut out);
                    for (p, o) in pts[..n].iter().zip(&out) {
                        assert_eq!(marker(c, &a, p), *o);
                        let chain = if p.tip {
                            c.tip_marker(&a)
                        } else {
                            c.link_point(&a, p.link, p.along_mm, p.dorsal_mm)
                        };
                        assert!((chain - *o).length() < 1e-12, "{chain} {o}");
                    }
                }
            }
        }
    }

    #[test]
    fn a_settled_fit_stops_short_near_the_converged_markers() {
        // Noisy tip and middle-phalanx markers, started 2–3° off: the settled fit stops short
        // of the converged angles, its markers within 1 % of the residual of the converged
        // fit's (measured 0.00005–0.002 mm, residual 0.39–0.64 mm).
        let hand = Hand::average(Side::Right);
        let link = link(1, 10.0, 7.0);
        for d in Digit::ALL {
            let c = hand.chain(d);
            let truth = DigitAngles::coupled(0.05, 0.6, 0.7, c.coupling());
            let pts = [
                (tip(d, c), c.tip_marker(&truth) + DVec3::new(0.4, -0.3, 0.5)),
                (link, marker(c, &truth, &link) + DVec3::new(-0.5, 0.2, -0.3)),
            ];
            let start = DigitAngles::coupled(0.09, 0.56, 0.75, c.coupling());
            let fit = |iterations, stop| {
                fit_digit_flexed(c, &pts, &start, &start, 1e-3, 20.0, iterations, stop, None)
            };
            let (conv, rms, _) = fit(20, Stop::Still);
            let (settled, rms_s, _) = fit(4, Stop::Settled(0.01));
            for (p, _) in &pts {
                let moved = (marker(c, &conv, p) - marker(c, &settled, p)).length();
                assert!(moved <= 0.01 * rms, "{d:?}: {moved} mm, rms {rms}");
            }
            assert!((rms_s - rms).abs() <= 1e-3 * rms, "{d:?} {rms_s} {rms}");
            // It stopped short of the converged angles.
            assert!(settled != conv, "{d:?}");
        }
    }

    #[test]
    fn closed_form_and_numeric_fits_agree() {
        let hand = Hand::average(Side::Right);
        let c = hand.chain(Digit::Middle);
        let truth = DigitAngles::coupled(0.05, 0.4, 0.8, c.coupling());
        let link = link(0, 20.0, 8.0);
        let noise = DVec3::new(0.3, -0.4, 0.2);
        let pts = [
            (tip(Digit::Middle, c), c.tip_marker(&truth) + noise),
            (link, marker(c, &truth, &link) - noise),
        ];
        let start = c.rest();
        let (a, rms) = fit_digit(c, &pts, &start, &start, 2.0, 8);
        let (b, rms_b) = fit_digit_numeric(c, &pts, &start, &start, 2.0, 8, Stop::Still);
        assert!((rms - rms_b).abs() < 1e-4, "{rms} {rms_b}");
        assert!((a.abd - b.abd).abs() < 1e-4 && (a.flex[1] - b.flex[1]).abs() < 1e-4);
    }

    #[test]
    fn recovers_angles_from_a_tip_and_a_link_marker() {
        let hand = Hand::average(Side::Right);
        let c = hand.chain(Digit::Ring);
        let truth = DigitAngles::coupled(0.1, 0.5, 0.7, c.coupling());
        let link = link(1, 10.0, 7.0);
        let pts = [
            (tip(Digit::Ring, c), c.tip_marker(&truth)),
            (link, marker(c, &truth, &link)),
        ];
        let start = c.rest();
        let (a, rms) = fit_digit(c, &pts, &start, &start, 1e-3, 20);
        assert!(rms < 1e-3, "rms {rms}");
        assert!((a.flex[1] - 0.7).abs() < 1e-3 && (a.abd - 0.1).abs() < 1e-3);
    }

    #[test]
    fn a_flexed_finger_keeps_its_abduction_off_the_limit_when_its_base_is_off() {
        // A finger flexed 85° with its PIP nearly straight points palmar: abduction turns it
        // about its length. Its markers 3 mm to the side of the chain (a metacarpal head
        // moved in a grasp) turn the plain fit's abduction by 14°; the flexed-abduction prior
        // halves that and leaves the flexion.
        let hand = Hand::average(Side::Right);
        let c = hand.chain(Digit::Ring);
        let truth = DigitAngles::coupled(0.0, 85f64.to_radians(), 0.05, c.coupling());
        let side = c.frame()[1] * 3.0;
        let link = link(1, 10.0, 7.0);
        let pts = [
            (tip(Digit::Ring, c), c.tip_marker(&truth) + side),
            (link, marker(c, &truth, &link) + side),
        ];
        let (plain, _) = fit_digit(c, &pts, &truth, &truth, 1e-3, 12);
        let (held, _, _) =
            fit_digit_flexed(c, &pts, &truth, &truth, 1e-3, 20.0, 12, Stop::Still, None);
        // Measured: 13.7° plain, 6.1° held.
        assert!(
            plain.abd.abs().to_degrees() > 10.0,
            "{}",
            plain.abd.to_degrees()
        );
        assert!(
            held.abd.abs() < 0.5 * plain.abd.abs(),
            "{}",
            held.abd.to_degrees()
        );
        assert!((held.flex[0] - truth.flex[0]).abs().to_degrees() < 2.0);
    }

    #[test]
    fn a_proximal_marker_keeps_the_prior_for_the_middle_joint() {
        let hand = Hand::average(Side::Right);
        let c = hand.chain(Digit::Index);
        let truth = DigitAngles::coupled(-0.1, 0.6, 0.9, c.coupling());
        let link = link(0, 25.0, 8.0);
        let prior = DigitAngles::coupled(0.0, 0.3, 0.5, c.coupling());
        let (a, rms) = fit_digit(
            c,
            &[(link, marker(c, &truth, &link))],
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
