//! Closed-form inverse kinematics of one digit, in the paper's mode and in exact mode.

use std::f64::consts::{FRAC_PI_2, PI};

use glam::DVec3;

use crate::KinematicsError;
use crate::chain::{DigitChain, clamp_nan};
use crate::posture::DigitAngles;
use crate::tables::{DigitTable, invert_poly, table_coords};

/// Most rigid solutions of one sliding chain's tip IK ([`DigitChain::solve`]).
pub const SLIDE_STEPS: usize = 3;

/// How the middle-joint angle and the elevation offset are found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum IkMode {
    /// The paper's solution functions: `D` inverted as a polynomial (the quadratic's root),
    /// the elevation offset from its table, η checked against the bounding surfaces B1/B2.
    /// Off by the table's recorded error.
    Paper,
    /// The closed form as a start, then safeguarded Newton steps on the exact `r(θ)`:
    /// exact to round-off.
    #[default]
    Exact,
}

impl IkMode {
    /// The mode's name in reports and on the command line: `paper` or `exact`.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            IkMode::Exact => "exact",
            IkMode::Paper => "paper",
        }
    }
}

/// Where the target's elevation η lies relative to the feasible band `[B2, B1]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ElevationCheck {
    /// Inside the band.
    Within,
    /// Above B1: more flexion than the base joint allows.
    AboveUpper,
    /// Below B2: more extension than the base joint allows.
    BelowLower,
}

/// The result of one digit's inverse kinematics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DigitSolution {
    /// The joint angles (clamped into the limits; last joint coupled).
    pub angles: DigitAngles,
    /// Distance from the model's tip marker at `angles` to the target, mm.
    pub residual_mm: f64,
    /// Whether a limit was hit (the target is not reachable exactly).
    pub clamped: bool,
    /// The elevation check of paper §2.3.
    pub elevation: ElevationCheck,
    /// Whether the abduction was determined by the target (false when the target lies on
    /// the flexion-plane normal through the base: the abduction of the hint was kept).
    pub abduction_determined: bool,
}

/// A digit table evaluated at one chain's scale: polynomials in θ (and in r for B1/B2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChainPolys {
    degree: usize,
    unit: f64,
    range: (f64, f64),
    distance: [f64; 9],
    elevation: [f64; 9],
    upper: [f64; 9],
    lower: [f64; 9],
}

impl ChainPolys {
    /// Evaluates `table` at the scale of `chain`.
    #[must_use]
    pub fn new(table: &DigitTable, chain: &DigitChain) -> ChainPolys {
        let (s, unit) = table_coords(table.ratio_scale, chain.scales());
        let n = table.distance.degree as usize;
        let mut p = ChainPolys {
            degree: n,
            unit,
            range: (
                table.angle_range.min.max(chain.mid_solvable_min()),
                table.angle_range.max.min(chain.limits().mid.max),
            ),
            distance: [0.0; 9],
            elevation: [0.0; 9],
            upper: [0.0; 9],
            lower: [0.0; 9],
        };
        table.distance.coefficients_in_y(s, &mut p.distance[..=n]);
        table.elevation.coefficients_in_y(s, &mut p.elevation[..=n]);
        table.upper.coefficients_in_y(s, &mut p.upper[..=n]);
        table.lower.coefficients_in_y(s, &mut p.lower[..=n]);
        p
    }

    #[inline]
    fn horner(c: &[f64], x: f64) -> f64 {
        c.iter().rev().fold(0.0, |acc, &k| acc * x + k)
    }

    /// θ_mid from the distance `r` (mm), clamped to the table's range.
    #[inline]
    #[must_use]
    pub fn mid_from_distance(&self, r: f64) -> f64 {
        invert_poly(&self.distance[..=self.degree], r / self.unit, self.range)
    }
    /// The tabulated elevation offset α(θ), radians.
    #[inline]
    #[must_use]
    pub fn elevation(&self, mid: f64) -> f64 {
        Self::horner(&self.elevation[..=self.degree], mid)
    }
    /// The bounding surfaces `(B2, B1)` at distance `r` (mm), radians.
    #[inline]
    #[must_use]
    pub fn bounds(&self, r: f64) -> (f64, f64) {
        let x = r / self.unit;
        (
            Self::horner(&self.lower[..=self.degree], x),
            Self::horner(&self.upper[..=self.degree], x),
        )
    }
}

#[inline]
fn wrap(a: f64) -> f64 {
    if (-PI..=PI).contains(&a) {
        a
    } else {
        (a + PI).rem_euclid(2.0 * PI) - PI
    }
}

/// The flexion half of [`DigitChain::solve`], before the base joint is clamped.
struct Flexion {
    /// θ_mid.
    mid: f64,
    /// The tip in the first link's frame at θ_mid.
    q: [f64; 2],
    /// θ_base, unclamped.
    base_raw: f64,
    /// Where the elevation lies against its bounds.
    elevation: ElevationCheck,
    /// Sine and cosine of θ_base, when they came for free.
    sin_cos: Option<(f64, f64)>,
    /// Whether θ_mid was clamped.
    clamped: bool,
}

impl DigitChain {
    /// Solves the digit for a tip-marker target given in the right-hand palm frame (mm).
    ///
    /// `polys` are the chain's solution-function tables (needed for [`IkMode::Paper`];
    /// exact mode ignores them and starts from the chain's own inverse of `D`). `hint` supplies the abduction when the
    /// target lies on the normal through the base (else the rest posture is used).
    ///
    /// A chain whose base joint slides ([`DigitChain::base_shift`]) is solved for
    /// `target − shift(θ_base)` by fixed-point steps on θ_base (started at the hint's base
    /// flexion, else at 0), accelerated by a secant step, until θ_base moves by less than
    /// 1e-9 rad (at most [`SLIDE_STEPS`] solutions; the shift's derivative, `|v| sin θ`, is
    /// a tenth or less of the tip's lever, so each step gains a digit or more away from
    /// the flat top of `D`); one not converged by then is finished by Newton steps on the
    /// tip equation. A rigid chain is solved at once.
    pub fn solve(
        &self,
        target: DVec3,
        mode: IkMode,
        polys: Option<&ChainPolys>,
        hint: Option<&DigitAngles>,
    ) -> Result<DigitSolution, KinematicsError> {
        if !self.slides {
            return self.solve_rigid(target, mode, polys, hint);
        }
        self.check_target(target)?;
        // θ ↦ g(θ): the base flexion of the rigid solution for the target moved back by the
        // shift at θ; its fixed point is the sliding chain's solution.
        let lim = self.limits.base;
        let mut theta = hint.map_or(0.0, |h| clamp_nan(h.flex[0], lim, 0.0));
        let mut sol = self.solve_rigid(target - self.base_shift(theta), mode, polys, hint)?;
        let mut prev: Option<(f64, f64)> = None;
        for step in 1..=SLIDE_STEPS {
            let g = sol.angles.flex[0];
            let h = g - theta;
            if h.abs() < 1e-9 {
                break;
            }
            if step == SLIDE_STEPS {
                // Near the top of `D` (a nearly straight digit) θ_base follows the target
                // steeply and the steps converge slowly: finish by Newton on the tip.
                sol = self.polish_sliding(target, sol);
                break;
            }
            // Secant on h(θ) = g(θ) − θ once two points are known, else a plain step.
            let next = match prev {
                Some((t0, h0)) if (h - h0).abs() > 1e-15 => theta - h * (theta - t0) / (h - h0),
                _ => g,
            };
            prev = Some((theta, h));
            theta = next.clamp(lim.min, lim.max);
            sol = self.solve_rigid(target - self.base_shift(theta), mode, polys, hint)?;
        }
        Ok(sol)
    }

    /// Newton steps on the sliding chain's tip equation `tip(abd, base, mid) = target` from
    /// `sol` (analytic Jacobian, each step clamped into the limits, kept while the residual
    /// falls; at most eight: near the flat top of `D` the Jacobian is nearly singular and
    /// they converge linearly); the residual is the tip's distance from the target.
    fn polish_sliding(&self, target: DVec3, sol: DigitSolution) -> DigitSolution {
        let lim = self.limits;
        // The tip and its Jacobian columns at x = (abd, base, mid).
        let eval = |x: [f64; 3]| {
            let (sa, ca) = x[0].sin_cos();
            let (sb, cb) = x[1].sin_cos();
            let u = self.u0 * ca + self.w0 * sa;
            let du = self.w0 * ca - self.u0 * sa;
            let ([q0, q1], [d0, d1]) = self.tip_in_link0(x[2]);
            let (px, py) = (q0 * cb + q1 * sb, -q0 * sb + q1 * cb);
            let tip = self.base + self.base_shift_cos(cb) + u * px + self.n * py;
            let cols = [
                du * px,
                u * py - self.n * px + self.slide * sb,
                u * (d0 * cb + d1 * sb) + self.n * (-d0 * sb + d1 * cb),
            ];
            (tip - target, cols)
        };
        let mut x = [sol.angles.abd, sol.angles.flex[0], sol.angles.flex[1]];
        let (mut f, mut cols) = eval(x);
        let mut clamped = false;
        for _ in 0..8 {
            let m = glam::DMat3::from_cols(cols[0], cols[1], cols[2]);
            let det = m.determinant();
            if !(det.is_finite() && det.abs() > 1e-12) {
                break;
            }
            let d = m.inverse() * f;
            let raw = [x[0] - d.x, x[1] - d.y, x[2] - d.z];
            let next = [
                raw[0].clamp(lim.abd.min, lim.abd.max),
                raw[1].clamp(lim.base.min, lim.base.max),
                raw[2].clamp(lim.mid.min, lim.mid.max),
            ];
            let (fn_, cn) = eval(next);
            if fn_.length_squared() >= f.length_squared() {
                break;
            }
            clamped = next != raw;
            (x, f, cols) = (next, fn_, cn);
            if d.abs().max_element() < 1e-12 {
                break;
            }
        }
        // An intermediate target out of reach clamped a rigid solution; one reached now
        // is clamped only where a step was.
        let residual_mm = f.length();
        DigitSolution {
            angles: DigitAngles::coupled(x[0], x[1], x[2], self.coupling),
            residual_mm,
            clamped: clamped || (sol.clamped && residual_mm > 1e-6),
            ..sol
        }
    }

    /// A target the inverse kinematics can take: a finite one.
    fn check_target(&self, target: DVec3) -> Result<(), KinematicsError> {
        if target.is_finite() {
            Ok(())
        } else {
            Err(KinematicsError::NonFiniteTarget {
                digit: self.digit,
                target: target.to_array(),
            })
        }
    }

    /// [`Self::solve`] of the rigid chain (the base slide not applied).
    fn solve_rigid(
        &self,
        target: DVec3,
        mode: IkMode,
        polys: Option<&ChainPolys>,
        hint: Option<&DigitAngles>,
    ) -> Result<DigitSolution, KinematicsError> {
        self.check_target(target)?;
        let paper = match (mode, polys) {
            (IkMode::Paper, Some(p)) => Some(p),
            (IkMode::Paper, None) => return Err(KinematicsError::NoTables { digit: self.digit }),
            _ => None,
        };
        let lim = self.limits;
        let v = target - self.base;
        let (abd, u, mut clamped, determined) = self.abduction(v, hint);
        let (x, y) = (v.dot(u), v.dot(self.n));
        let r = x.hypot(y);

        // Middle joint from the distance, the tip `q` in the first link's frame there, and
        // the base joint θ_base = η − α (the paper's Δθ step).
        let f = match paper {
            Some(p) => self.flexion_paper(p, x, y, r),
            None => self.flexion_exact(x, y, r, hint),
        };
        let (mid, q, base_raw, elevation, mut sin_cos) =
            (f.mid, f.q, f.base_raw, f.elevation, f.sin_cos);
        clamped |= f.clamped;
        let base = base_raw.clamp(lim.base.min, lim.base.max);
        if base != base_raw {
            clamped = true;
            sin_cos = None;
        }
        let angles = DigitAngles::coupled(abd, base, mid, self.coupling);
        // Residual without a second forward pass: the tip in the flexion plane is `q`
        // rotated by the base angle; the target's part off the plane adds in quadrature.
        let (sb, cb) = sin_cos.unwrap_or_else(|| base.sin_cos());
        let (px, py) = (q[0] * cb + q[1] * sb, -q[0] * sb + q[1] * cb);
        let off_plane = v.dot(self.n.cross(u));
        let residual_mm = ((px - x).powi(2) + (py - y).powi(2) + off_plane * off_plane).sqrt();
        Ok(DigitSolution {
            angles,
            residual_mm,
            clamped,
            elevation,
            abduction_determined: determined,
        })
    }

    /// The abduction of `v` (target minus base) from its direction projected on the plane
    /// normal to `n`, clamped to the limits (the hint's, else the rest's, when the target is
    /// on the normal), with the flexion plane's in-plane direction; whether it was clamped
    /// and whether the target determined it.
    fn abduction(&self, v: DVec3, hint: Option<&DigitAngles>) -> (f64, DVec3, bool, bool) {
        let lim = self.limits;
        let mut clamped = false;
        let (pu, pw) = (v.dot(self.u0), v.dot(self.w0));
        let rho = pu.hypot(pw);
        let scale2 = v.length_squared() + 1.0;
        let hint_abd = hint.map_or(self.rest.abd, |h| h.abd);
        let mut abd = clamp_nan(hint_abd, lim.abd, self.rest.abd);
        let mut u = None;
        let determined = rho * rho > 1e-18 * scale2;
        if determined {
            let mut a = pw.atan2(pu);
            let mut sign = 1.0;
            // A tip curled behind the base: the flexion plane is the same, reversed.
            if a > FRAC_PI_2 {
                a -= PI;
                sign = -1.0;
            } else if a < -FRAC_PI_2 {
                a += PI;
                sign = -1.0;
            }
            if a < lim.abd.min || a > lim.abd.max {
                clamped = true;
                abd = a.clamp(lim.abd.min, lim.abd.max);
            } else {
                abd = a;
                u = Some((self.u0 * pu + self.w0 * pw) * (sign / rho));
            }
        }
        let u = u.unwrap_or_else(|| self.forward(abd));
        (abd, u, clamped, determined)
    }

    /// Paper mode's flexion: θ_mid from the solution function of the distance `r`, the
    /// elevation checked against the tables' bounds.
    fn flexion_paper(&self, p: &ChainPolys, x: f64, y: f64, r: f64) -> Flexion {
        let mut clamped = false;
        let eta = (-y).atan2(x);
        let mid = p.mid_from_distance(r);
        if mid <= p.range.0 && self.tip_distance(p.range.0) < r - 1e-9
            || mid >= p.range.1 && self.tip_distance(p.range.1) > r + 1e-9
        {
            clamped = true;
        }
        let (q, _) = self.tip_in_link0(mid);
        let (b2, b1) = p.bounds(r);
        let check = if eta > b1 {
            ElevationCheck::AboveUpper
        } else if eta < b2 {
            ElevationCheck::BelowLower
        } else {
            ElevationCheck::Within
        };
        Flexion {
            mid,
            q,
            base_raw: wrap(eta - p.elevation(mid)),
            elevation: check,
            sin_cos: None,
            clamped,
        }
    }

    /// Exact mode's flexion: θ_mid with `D(θ) = r`; the difference of the two angles is one
    /// atan2 of the vectors (x, −y) and (q0, −q1), and its sine and cosine come for free.
    fn flexion_exact(&self, x: f64, y: f64, r: f64, hint: Option<&DigitAngles>) -> Flexion {
        let lim = self.limits;
        let (mid, hit, q) = self.mid_exact(r, hint.map(|h| h.flex[1]));
        let (sn, cs) = (q[1] * x - q[0] * y, x * q[0] + y * q[1]);
        let base = sn.atan2(cs);
        let check = if base > lim.base.max {
            ElevationCheck::AboveUpper
        } else if base < lim.base.min {
            ElevationCheck::BelowLower
        } else {
            ElevationCheck::Within
        };
        let norm = sn.hypot(cs);
        let sc = (norm > 0.0).then(|| (sn / norm, cs / norm));
        Flexion {
            mid,
            q,
            base_raw: base,
            elevation: check,
            sin_cos: sc,
            clamped: hit,
        }
    }

    /// Exact θ_mid with `D(θ) = r`. `D` rises on `[lo, θ*]` (dorsal marker offset) and falls
    /// on `[θ*, hi]`; the falling branch is used unless the hint lies on the rising one and
    /// `r` can be reached there. Returns the angle and whether it was clamped to an end.
    fn mid_exact(&self, r: f64, hint_mid: Option<f64>) -> (f64, bool, [f64; 2]) {
        let (lo, top, hi) = (self.limits.mid.min, self.mid_lo_eff, self.limits.mid.max);
        let [d_lo, d_top, d_hi] = self.d_ends;
        let at = |t: f64| self.tip_in_link0(t).0;
        if top > lo && hint_mid.is_some_and(|h| h < top) && r >= d_lo {
            if r >= d_top {
                return (top, r > d_top + 1e-9, at(top));
            }
            let start = hint_mid.unwrap_or(lo).clamp(lo, top);
            let (t, q) = self.newton_bracketed(r, (lo, top), true, start);
            return (t, false, q);
        }
        if r >= d_top {
            return (top, r > d_top + 1e-9, at(top));
        }
        if r <= d_hi {
            return (hi, r < d_hi - 1e-9, at(hi));
        }
        let start = self.mid_start(r).clamp(top, hi);
        let (t, q) = self.newton_bracketed(r, (top, hi), false, start);
        (t, false, q)
    }

    /// Safeguarded Halley iteration for `D(θ) = r` on a bracket where `D` is monotone;
    /// returns the angle and the tip in the first link's frame at that angle. Cubic
    /// convergence: from the chain's Hermite start (about 1e-6 rad off) one evaluation
    /// usually reaches round-off; the last step updates the tip by its Taylor expansion
    /// instead of another evaluation.
    fn newton_bracketed(
        &self,
        r: f64,
        (mut a, mut b): (f64, f64),
        increasing: bool,
        start: f64,
    ) -> (f64, [f64; 2]) {
        let mut t = start;
        let mut q = [0.0; 2];
        for _ in 0..60 {
            let [[x, y], [dx, dy], [ddx, ddy]] = self.tip_in_link0_d2(t);
            q = [x, y];
            let d = x.hypot(y);
            let f = d - r;
            if f.abs() <= 1e-13 * r.max(1.0) {
                return (t, q);
            }
            if (f > 0.0) != increasing {
                a = t;
            } else {
                b = t;
            }
            let d1 = (x * dx + y * dy) / d;
            let d2 = (dx * dx + dy * dy + x * ddx + y * ddy - d1 * d1) / d;
            let denom = 2.0 * d1 * d1 - f * d2;
            let mut step = if denom != 0.0 {
                -2.0 * f * d1 / denom
            } else {
                -f / d1
            };
            if !step.is_finite() || t + step < a || t + step > b {
                step = 0.5 * (a + b) - t;
            }
            if step.abs() < 1e-5 {
                // Converged to about step³: finish with a Taylor update of the tip.
                let h = step;
                q = [
                    x + dx * h + 0.5 * ddx * h * h,
                    y + dy * h + 0.5 * ddy * h * h,
                ];
                return (t + h, q);
            }
            t += step;
        }
        (t, q)
    }
}
