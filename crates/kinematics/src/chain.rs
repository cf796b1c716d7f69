//! One digit as a scaled kinematic chain: forward kinematics and the exact planar functions
//! `r = D(θ_mid)` and `α(θ_mid)` that the solution functions approximate.

use glam::{DQuat, DVec3};

use crate::KinematicsError;
use crate::interval::Interval;
use crate::model::{Digit, DigitGeometry, ScaleGroup, check_scale, v3};
use crate::posture::DigitAngles;

/// Joint ranges of a chain in radians.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChainLimits {
    /// Abduction range.
    pub abd: Interval,
    /// Base flexion range.
    pub base: Interval,
    /// Middle flexion range.
    pub mid: Interval,
}

/// A digit of a scaled model, ready for fast kinematics. Coordinates are the right-hand
/// palm frame (mirroring for left hands happens in [`crate::Hand`]).
#[derive(Debug, Clone, PartialEq)]
pub struct DigitChain {
    pub(crate) digit: Digit,
    pub(crate) base: DVec3,
    pub(crate) u0: DVec3,
    pub(crate) n: DVec3,
    pub(crate) w0: DVec3,
    pub(crate) links: [f64; 3],
    pub(crate) coupling: f64,
    pub(crate) tip_along: f64,
    pub(crate) tip_dorsal: f64,
    pub(crate) limits: ChainLimits,
    /// Start of the part of the middle-joint range where `D` decreases strictly.
    pub(crate) mid_lo_eff: f64,
    /// `D` at the lower limit, at `mid_lo_eff` (its maximum) and at the upper limit.
    pub(crate) d_ends: [f64; 3],
    /// Samples `(r, θ, dθ/dr)` of the falling branch, θ uniform from `mid_lo_eff` to the
    /// upper limit: the start of exact mode by cubic Hermite interpolation of θ(r).
    pub(crate) inverse: [[f64; 3]; INVERSE_SAMPLES],
    pub(crate) rest: DigitAngles,
    pub(crate) scales: (f64, f64),
    /// The base joint's slide `v` in the palm frame ([`DigitGeometry::base_slide_mm`]).
    pub(crate) slide: DVec3,
    /// Whether `slide` is non-zero (false: the rigid chain, every path as without it).
    pub(crate) slides: bool,
}

/// Number of samples of the exact-mode start table (see [`DigitChain::mid_start`]).
pub(crate) const INVERSE_SAMPLES: usize = 24;

/// `e(φ)` and `ν(φ)` in flexion-plane coordinates (forward, dorsal).
#[inline]
fn dir(phi: f64) -> (f64, f64) {
    let (s, c) = phi.sin_cos();
    (c, -s)
}

impl DigitChain {
    /// Builds the chain of `digit` from unscaled geometry and the scales `(s1, s2)`.
    pub fn new(
        digit: Digit,
        g: &DigitGeometry,
        s1: f64,
        s2: f64,
    ) -> Result<DigitChain, KinematicsError> {
        check_scale(digit, s1, s2)?;
        let u0 = v3(g.rest_direction).normalize();
        let n = v3(g.dorsal_normal);
        let n = (n - u0 * n.dot(u0)).normalize();
        let w0 = n.cross(u0);
        let s0 = match g.link0_scale {
            ScaleGroup::S1 => s1,
            ScaleGroup::S2 => s2,
        };
        let links = [s0 * g.links_mm.0, s2 * g.links_mm.1, s2 * g.links_mm.2];
        let r = |t: Interval| t.map(f64::to_radians);
        let limits = ChainLimits {
            abd: r(g.limits.abd_deg),
            base: r(g.limits.base_flex_deg),
            mid: r(g.limits.mid_flex_deg),
        };
        let rest = DigitAngles::coupled(
            g.rest_deg.abd.to_radians(),
            g.rest_deg.base_flex.to_radians(),
            g.rest_deg.mid_flex.to_radians(),
            g.coupling,
        );
        let mut chain = DigitChain {
            digit,
            base: v3(g.base_mm) * s1,
            u0,
            n,
            w0,
            links,
            coupling: g.coupling,
            tip_along: g.tip_marker.along_fraction * links[2],
            tip_dorsal: g.tip_marker.dorsal_mm,
            limits,
            mid_lo_eff: limits.mid.min,
            d_ends: [0.0; 3],
            inverse: [[0.0; 3]; INVERSE_SAMPLES],
            rest,
            scales: (s1, s2),
            slide: DVec3::ZERO,
            slides: false,
        };
        let (sa, sw, sn) = g.base_slide_mm;
        if (sa, sw, sn) != (0.0, 0.0, 0.0) {
            chain.slide = u0 * sa + w0 * sw + n * sn;
            chain.slides = true;
        }
        chain.mid_lo_eff = chain.find_monotone_start()?;
        chain.d_ends = [
            chain.tip_distance(limits.mid.min),
            chain.tip_distance(chain.mid_lo_eff),
            chain.tip_distance(limits.mid.max),
        ];
        let (top, hi) = (chain.mid_lo_eff, limits.mid.max);
        for k in 0..INVERSE_SAMPLES {
            let t = top + (hi - top) * k as f64 / (INVERSE_SAMPLES - 1) as f64;
            let ([x, y], [dx, dy]) = chain.tip_in_link0(t);
            let d = x.hypot(y);
            let slope = (x * dx + y * dy) / d;
            chain.inverse[k] = [
                d,
                t,
                if slope < 0.0 {
                    1.0 / slope
                } else {
                    f64::NEG_INFINITY
                },
            ];
        }
        Ok(chain)
    }

    /// The digit.
    #[must_use]
    pub fn digit(&self) -> Digit {
        self.digit
    }
    /// Base joint centre (MCP / CMC) in the right-hand palm frame, mm, at zero base
    /// flexion (a flexed digit's is moved by [`Self::base_shift`]).
    #[must_use]
    pub fn base(&self) -> DVec3 {
        self.base
    }
    /// The digit's base frame in the right-hand palm frame: forward (rest direction),
    /// lateral (`dorsal × forward`, the direction of positive abduction) and dorsal.
    #[must_use]
    pub fn frame(&self) -> [DVec3; 3] {
        [self.u0, self.w0, self.n]
    }
    /// The tip marker's offset on the distal link: (mm along it from its proximal joint, mm dorsal).
    #[must_use]
    pub fn tip_offset(&self) -> (f64, f64) {
        (self.tip_along, self.tip_dorsal)
    }
    /// The base joint's slide `v` in the right-hand palm frame, mm
    /// ([`DigitGeometry::base_slide_mm`] turned by the digit's rest frame).
    #[must_use]
    pub fn base_slide(&self) -> DVec3 {
        self.slide
    }
    /// Whether the base joint slides (a non-zero [`Self::base_slide`]).
    #[must_use]
    pub fn slides(&self) -> bool {
        self.slides
    }
    /// The move of the whole chain at a base flexion whose cosine is `cos_base`:
    /// `v (1 − cos θ_base)`, the one home of the slide (forward kinematics, the tip IK and
    /// the tracker's least squares all take it from here; its derivative in θ_base is
    /// `v sin θ_base`).
    #[inline]
    #[must_use]
    pub fn base_shift_cos(&self, cos_base: f64) -> DVec3 {
        self.slide * (1.0 - cos_base)
    }
    /// [`Self::base_shift_cos`] at the base flexion `base` (radians).
    #[inline]
    #[must_use]
    pub fn base_shift(&self, base: f64) -> DVec3 {
        if self.slides {
            self.base_shift_cos(base.cos())
        } else {
            DVec3::ZERO
        }
    }
    /// Scaled link lengths, mm.
    #[must_use]
    pub fn links(&self) -> [f64; 3] {
        self.links
    }
    /// The scales `(s1, s2)` the chain was built with.
    #[must_use]
    pub fn scales(&self) -> (f64, f64) {
        self.scales
    }
    /// Joint limits, radians.
    #[must_use]
    pub fn limits(&self) -> ChainLimits {
        self.limits
    }
    /// Coupling κ of the last joint.
    #[must_use]
    pub fn coupling(&self) -> f64 {
        self.coupling
    }
    /// The rest posture.
    #[must_use]
    pub fn rest(&self) -> DigitAngles {
        self.rest
    }
    /// Lower end of the middle-joint range used by the inverse kinematics: above it the
    /// tip-marker distance `D` decreases strictly (a dorsal marker offset makes `D` rise
    /// slightly at first, so a nearly straight digit has two solutions; the more flexed is taken).
    #[must_use]
    pub fn mid_solvable_min(&self) -> f64 {
        self.mid_lo_eff
    }

    /// The tip marker in the frame of the first link (x along the link, y dorsal), as a
    /// function of the middle-joint angle with the last joint coupled, and its derivative.
    #[inline]
    pub(crate) fn tip_in_link0(&self, mid: f64) -> ([f64; 2], [f64; 2]) {
        let [p, d, _] = self.tip_in_link0_d2(mid);
        (p, d)
    }

    /// The tip in the first link's frame with its first and second derivatives in θ_mid.
    #[inline]
    pub(crate) fn tip_in_link0_d2(&self, mid: f64) -> [[f64; 2]; 3] {
        let k1 = 1.0 + self.coupling;
        let (s1, c1) = mid.sin_cos();
        let (s2, c2) = (k1 * mid).sin_cos();
        let [l0, l1, _] = self.links;
        let (a, d) = (self.tip_along, self.tip_dorsal);
        // p = l0 e(0) + l1 e(mid) + a e(k1 mid) + d ν(k1 mid);  e(φ) = (cos, -sin), ν(φ) = (sin, cos)
        let x = l0 + l1 * c1 + a * c2 + d * s2;
        let y = -l1 * s1 - a * s2 + d * c2;
        let dx = -l1 * s1 + k1 * (-a * s2 + d * c2);
        let dy = -l1 * c1 + k1 * (-a * c2 - d * s2);
        let k2 = k1 * k1;
        let ddx = -l1 * c1 + k2 * (-a * c2 - d * s2);
        let ddy = l1 * s1 + k2 * (a * s2 - d * c2);
        [[x, y], [dx, dy], [ddx, ddy]]
    }

    /// A start for θ_mid with `D(θ) = r` on the falling branch: cubic Hermite interpolation
    /// of θ(r) between the chain's samples (about 1e-6 rad off), a square-root model in the
    /// first interval where `D` is flat.
    #[inline]
    pub(crate) fn mid_start(&self, r: f64) -> f64 {
        let s = &self.inverse;
        // r decreases with the index; find k with s[k].r >= r > s[k+1].r.
        let (mut lo, mut hi) = (0usize, INVERSE_SAMPLES - 1);
        if r >= s[0][0] {
            return s[0][1];
        }
        if r <= s[hi][0] {
            return s[hi][1];
        }
        while hi - lo > 1 {
            let m = (lo + hi) / 2;
            if s[m][0] >= r { lo = m } else { hi = m }
        }
        let ([r0, t0, m0], [r1, t1, m1]) = (s[lo], s[hi]);
        if lo == 0 {
            // D ≈ D(top) − c (θ − top)² near its maximum.
            return t0 + (t1 - t0) * ((r0 - r) / (r0 - r1)).max(0.0).sqrt();
        }
        let h = r1 - r0;
        let u = (r - r0) / h;
        let (u2, u3) = (u * u, u * u * u);
        (2.0 * u3 - 3.0 * u2 + 1.0) * t0
            + (u3 - 2.0 * u2 + u) * h * m0
            + (-2.0 * u3 + 3.0 * u2) * t1
            + (u3 - u2) * h * m1
    }

    /// Exact distance from the base joint to the tip marker, mm, for a middle-joint angle.
    #[must_use]
    pub fn tip_distance(&self, mid: f64) -> f64 {
        let ([x, y], _) = self.tip_in_link0(mid);
        x.hypot(y)
    }

    /// Exact elevation offset α(θ_mid): the angle of the tip marker below the first link, radians.
    #[must_use]
    pub fn elevation_offset(&self, mid: f64) -> f64 {
        let ([x, y], _) = self.tip_in_link0(mid);
        (-y).atan2(x)
    }

    #[inline]
    fn distance_slope(&self, t: f64) -> f64 {
        let ([x, y], [dx, dy]) = self.tip_in_link0(t);
        x * dx + y * dy
    }

    fn find_monotone_start(&self) -> Result<f64, KinematicsError> {
        let (lo, hi) = (self.limits.mid.min, self.limits.mid.max);
        if self.distance_slope(lo) < 0.0 {
            return Ok(lo);
        }
        // A dorsal offset makes D rise for the first few degrees: step 1° until it falls,
        // then bisect the turning point.
        let h = 1f64.to_radians();
        let mut t = lo;
        while t < hi {
            let next = (t + h).min(hi);
            if self.distance_slope(next) < 0.0 {
                let (mut a, mut b) = (t, next);
                for _ in 0..60 {
                    let m = 0.5 * (a + b);
                    if self.distance_slope(m) >= 0.0 {
                        a = m
                    } else {
                        b = m
                    }
                }
                return Ok(b);
            }
            t = next;
        }
        Err(KinematicsError::NotMonotonic { digit: self.digit })
    }

    /// Checks on a fine grid that `D` decreases strictly from [`Self::mid_solvable_min`] to
    /// the upper limit (the closed-form inversion needs it).
    pub fn check_monotone(&self) -> Result<(), KinematicsError> {
        let (start, hi) = (self.mid_lo_eff, self.limits.mid.max);
        for i in 1..=400 {
            let t = start + (hi - start) * i as f64 / 400.0;
            if self.distance_slope(t) >= 0.0 {
                return Err(KinematicsError::NotMonotonic { digit: self.digit });
            }
        }
        Ok(())
    }

    /// Flexion-plane direction `u(abd)`.
    #[inline]
    pub(crate) fn forward(&self, abd: f64) -> DVec3 {
        let (s, c) = abd.sin_cos();
        self.u0 * c + self.w0 * s
    }

    /// Joint centres (base, two middle joints, chain end) in the right-hand palm frame, the
    /// chain moved by its base slide ([`Self::base_shift`]).
    #[must_use]
    pub fn joint_positions(&self, a: &DigitAngles) -> [DVec3; 4] {
        let u = self.forward(a.abd);
        let n = self.n;
        let to3 = |p: (f64, f64)| u * p.0 + n * p.1;
        let mut phi = a.flex[0];
        let (c, s) = dir(phi);
        let j1 = self.base + to3((self.links[0] * c, self.links[0] * s));
        phi += a.flex[1];
        let e1 = dir(phi);
        let mut j2 = j1 + to3((self.links[1] * e1.0, self.links[1] * e1.1));
        phi += a.flex[2];
        let e2 = dir(phi);
        let mut j3 = j2 + to3((self.links[2] * e2.0, self.links[2] * e2.1));
        if a.mid_abd != 0.0 {
            let rot = self.mid_abd_rotation(a);
            j2 = j1 + rot * (j2 - j1);
            j3 = j1 + rot * (j3 - j1);
        }
        if self.slides {
            let m = self.base_shift(a.flex[0]);
            return [self.base + m, j1 + m, j2 + m, j3 + m];
        }
        [self.base, j1, j2, j3]
    }

    fn mid_abd_rotation(&self, a: &DigitAngles) -> DQuat {
        // Rotation of the links beyond the first about the first link's dorsal normal.
        let u = self.forward(a.abd);
        let (s, c) = a.flex[0].sin_cos();
        let nu = u * s + self.n * c;
        DQuat::from_axis_angle(nu.normalize(), a.mid_abd)
    }

    /// A marker on link `link` (0 = first link) at `along` mm from the link's proximal joint
    /// and `dorsal` mm toward the nail side, in the right-hand palm frame.
    #[must_use]
    pub fn link_point(&self, a: &DigitAngles, link: usize, along: f64, dorsal: f64) -> DVec3 {
        let link = link.min(2);
        let u = self.forward(a.abd);
        let n = self.n;
        let mut p = (0.0, 0.0);
        let mut phi = 0.0;
        for k in 0..=link {
            phi += a.flex[k];
            if k < link {
                let e = dir(phi);
                p.0 += self.links[k] * e.0;
                p.1 += self.links[k] * e.1;
            }
        }
        let (s, c) = phi.sin_cos();
        // e(φ) = (c, -s), ν(φ) = (s, c)
        p.0 += along * c + dorsal * s;
        p.1 += -along * s + dorsal * c;
        let rigid = if link == 0 || a.mid_abd == 0.0 {
            self.base + u * p.0 + n * p.1
        } else {
            let e0 = dir(a.flex[0]);
            let j1 = self.base + (u * e0.0 + n * e0.1) * self.links[0];
            let rot = self.mid_abd_rotation(a);
            j1 + rot * (self.base + u * p.0 + n * p.1 - j1)
        };
        if self.slides {
            rigid + self.base_shift(a.flex[0])
        } else {
            rigid
        }
    }

    /// The fingertip marker in the right-hand palm frame.
    #[must_use]
    pub fn tip_marker(&self, a: &DigitAngles) -> DVec3 {
        self.link_point(a, 2, self.tip_along, self.tip_dorsal)
    }

    /// Whether the angles respect the limits (the last joint is not checked: it is coupled).
    #[must_use]
    pub fn within_limits(&self, a: &DigitAngles) -> bool {
        let l = self.limits;
        let inside = |v: f64, r: Interval| r.contains(v);
        inside(a.abd, l.abd) && inside(a.flex[0], l.base) && inside(a.flex[1], l.mid)
    }

    /// The angles clamped into the limits, with the last joint re-coupled.
    #[must_use]
    pub fn clamp(&self, a: &DigitAngles) -> DigitAngles {
        let l = self.limits;
        let abd = clamp_nan(a.abd, l.abd, self.rest.abd);
        let base = clamp_nan(a.flex[0], l.base, self.rest.flex[0]);
        let mid = clamp_nan(a.flex[1], l.mid, self.rest.flex[1]);
        let mut out = DigitAngles::coupled(abd, base, mid, self.coupling);
        out.mid_abd = if a.mid_abd.is_finite() {
            a.mid_abd
        } else {
            0.0
        };
        out
    }
}

/// Clamps into `r`; NaN becomes `fallback` (itself clamped).
pub(crate) fn clamp_nan(v: f64, r: Interval, fallback: f64) -> f64 {
    let v = if v.is_nan() { fallback } else { v };
    v.clamp(r.min, r.max)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::HandModel;

    fn chain(d: Digit) -> DigitChain {
        let m = HandModel::average_right();
        DigitChain::new(d, m.digits.get(d), 1.0, 1.0).unwrap()
    }

    #[test]
    fn straight_finger_points_along_rest_direction() {
        let c = chain(Digit::Middle);
        let j = c.joint_positions(&DigitAngles::default());
        let total: f64 = c.links.iter().sum();
        assert!((j[3] - (c.base + DVec3::Y * total)).length() < 1e-12);
    }

    #[test]
    fn flexion_bends_toward_the_palm_and_abduction_toward_the_thumb() {
        let c = chain(Digit::Middle);
        let bent = c.joint_positions(&DigitAngles::coupled(0.0, 0.5, 0.0, c.coupling));
        assert!(bent[3].z < 0.0);
        let abd = c.joint_positions(&DigitAngles::coupled(0.3, 0.0, 0.0, c.coupling));
        assert!(
            abd[3].x < 0.0,
            "positive abduction goes radial (-x) on a right hand"
        );
    }

    #[test]
    fn tip_distance_matches_forward_kinematics() {
        for d in Digit::ALL {
            let c = chain(d);
            for &mid in &[0.0, 0.3, 0.9, 1.5] {
                let a = DigitAngles::coupled(0.1, 0.4, mid, c.coupling);
                let p = c.tip_marker(&a);
                assert!(((p - c.base).length() - c.tip_distance(mid)).abs() < 1e-9);
                // derivative check
                let h = 1e-6;
                let (_, dd) = c.tip_in_link0(mid);
                let (p1, _) = c.tip_in_link0(mid + h);
                let (p0, _) = c.tip_in_link0(mid - h);
                assert!(((p1[0] - p0[0]) / (2.0 * h) - dd[0]).abs() < 1e-5);
                assert!(((p1[1] - p0[1]) / (2.0 * h) - dd[1]).abs() < 1e-5);
            }
        }
    }

    #[test]
    fn monotone_start_is_small_and_after_the_maximum() {
        for d in Digit::ALL {
            let c = chain(d);
            let s = c.mid_solvable_min();
            assert!(
                s >= c.limits.mid.min && s < 15f64.to_radians(),
                "{d:?}: {}",
                s.to_degrees()
            );
            assert!(c.tip_distance(s) >= c.tip_distance(c.limits.mid.min) - 1e-12);
        }
    }
}
