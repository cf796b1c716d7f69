//! Beyond the paper: each digit's geometry fit functionally in a technical frame.
//!
//! A digit of the model is a planar chain: its base joint (finger MCP, thumb CMC) at `base`,
//! abduction about the dorsal normal `n`, flexion of three joints toward `−n` (the last
//! coupled), a tip marker at `(along, dorsal)` on the distal link and link markers at
//! `(along, dorsal)` on their links. Given the observations of the digit's tip and link
//! marker in a frame fixed to the palm (the technical frame of the palm markers), the
//! geometry `(base, u0, n, l0, l1, tip offsets, link-marker offsets)` is fit by
//! Levenberg–Marquardt on the link marker's residual at the posture the tip's inverse
//! kinematics gives (the measure's own residual), with a robust (Huber) weight per frame
//! and a weak pull toward the initial guess for what the data leave open.

mod chain_fit;
mod init;
mod limits;
mod posture;
mod rotation;

use handpose_kinematics::glam::{DQuat, DVec3};
use handpose_kinematics::model::TipMarker;
use handpose_kinematics::{Attachment, Digit, DigitGeometry, MarkerSet, ScaleGroup};
use handpose_tls::nalgebra::{Matrix3, SymmetricEigen, Vector3};

pub(crate) use chain_fit::fit_chain;
pub(crate) use init::init_finger;
pub(crate) use limits::{LOWER_SLACK_DEG, limit_mut, marker_reach, relaxed_lower};
pub(crate) use posture::{ChainPoint, fit_posture, solve_frame};

/// Largest number of frames the geometry fit uses (evenly spaced over the usable ones).
pub(crate) const MAX_FIT_FRAMES: usize = 600;

/// How [`fit_chain`] fits a digit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct FitOptions {
    /// The thumb (or a digit like it): wider priors, the first link (metacarpal) fixed and
    /// the phalanges scaled together.
    pub(crate) thumb_like: bool,
    /// At most this many frames (evenly spaced over the usable ones).
    pub(crate) max_frames: usize,
    /// The link lengths stay at the initial geometry's (a length the data do not pin).
    pub(crate) fix_lengths: bool,
    /// The refit of a finger whose rest direction was turned into the palm's plane
    /// (`palm::place`): its base-flexion zero held near the initial geometry's, the rest of
    /// its frame (the abduction axis, the abduction zero) refit about it, its base fixed;
    /// the sequence's most extended posture does not move the zero.
    pub(crate) palm_zero: bool,
    /// With [`FitOptions::palm_zero`]: the abduction zero and the base flexion's stay at the
    /// initial geometry's (the anatomical zero, `palm::place::anatomical_zero`); otherwise
    /// the refit moves the abduction zero within the rotation prior (the data do not
    /// observe it: an offset of every frame's abduction and a rotation about the dorsal
    /// normal give the same markers) and the base flexion's within its 3° prior.
    pub(crate) abduction_fixed: bool,
    /// The base (MCP centre) stays at the initial geometry's: the refits of a finger whose
    /// centre the frames within the chain's reach gave (`palm::place::fit_finger_chain`).
    pub(crate) base_fixed: bool,
}

/// A digit's geometry in some right-hand frame (technical or palm), mm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ChainFit {
    pub(crate) base: DVec3,
    pub(crate) u0: DVec3,
    pub(crate) n: DVec3,
    /// Link lengths, mm.
    pub(crate) links: [f64; 3],
    /// Tip marker: mm along the distal link, mm dorsal.
    pub(crate) tip: (f64, f64),
    /// The link marker: link, mm along it, mm dorsal.
    pub(crate) marker: (usize, f64, f64),
}

impl ChainFit {
    /// The kinematic geometry of this fit (limits, coupling, rest posture, scale group of
    /// `template`), to be used at scales (1, 1).
    pub(crate) fn geometry(&self, template: &DigitGeometry) -> DigitGeometry {
        let t = |v: DVec3| (v.x, v.y, v.z);
        let mut g = *template;
        g.base_mm = t(self.base);
        g.rest_direction = t(self.u0);
        g.dorsal_normal = t(self.n);
        g.links_mm = (self.links[0], self.links[1], self.links[2]);
        g.tip_marker = TipMarker {
            along_fraction: self.tip.0 / self.links[2],
            dorsal_mm: self.tip.1,
        };
        g
    }

    /// The fit moved by a rigid transform `p ↦ t + r p`.
    pub(crate) fn transformed(&self, r: DQuat, t: DVec3) -> ChainFit {
        ChainFit {
            base: t + r * self.base,
            u0: r * self.u0,
            n: r * self.n,
            ..*self
        }
    }
}

/// Observations of one digit in the technical frame (right-hand coordinates), per frame.
#[derive(Debug, Clone, Default)]
pub(crate) struct DigitObs {
    pub(crate) tip: Vec<Option<DVec3>>,
    pub(crate) link: Vec<Option<DVec3>>,
}

/// The result of a geometry fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct FitReport {
    pub(crate) fit: ChainFit,
    /// The robust (Huber-weighted) squared residual per fitted frame at the fit, mm².
    pub(crate) cost_per_frame: f64,
    /// Mean link-marker residual over the frames with both markers, mm.
    pub(crate) link_mean_mm: f64,
    /// Mean tip residual (unreachable tips), mm.
    pub(crate) tip_mean_mm: f64,
    /// Frames used by the fit.
    pub(crate) frames: usize,
    /// Low quantiles of the fitted base flexion (at the fit's zero) and middle flexion over
    /// the frames, radians: the observed range's lower end.
    pub(crate) observed_low: (f64, f64),
    /// Fraction of the fitted frames whose abduction or base flexion lies at (within
    /// `chain_fit::NEAR_LIMIT_DEG`) or beyond its limit: how far the fit's zero puts the
    /// sequence against the joint limits.
    pub(crate) at_limit_fraction: f64,
    /// The abduction (from the fit's zero, radians) the fitted frames reach at full base
    /// flexion: their least-squares line of abduction against base flexion at
    /// `limits::FLEXED_ABDUCTION_DEG`, where a finger's abduction range closes (the
    /// anatomical abduction zero's yaw, `palm::zero`). `None` when the frames' base flexion
    /// spans too little (`limits::FLEXED_MIN_SPAN_DEG`).
    pub(crate) abduction_flexed: Option<f64>,
}

fn na(v: DVec3) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}
fn gl(v: &Vector3<f64>) -> DVec3 {
    DVec3::new(v[0], v[1], v[2])
}

/// Mean, standard deviations (descending) and principal axes of a point cloud.
pub(crate) fn pca(p: &[DVec3]) -> (DVec3, [f64; 3], [DVec3; 3]) {
    let m = p.iter().copied().sum::<DVec3>() / p.len().max(1) as f64;
    let mut c = Matrix3::<f64>::zeros();
    for q in p {
        let d = na(*q - m);
        c += d * d.transpose();
    }
    c /= p.len().max(1) as f64;
    let e = SymmetricEigen::new(c);
    let mut o = [0usize, 1, 2];
    o.sort_by(|&a, &b| e.eigenvalues[b].total_cmp(&e.eigenvalues[a]));
    let v = |i: usize| gl(&e.eigenvectors.column(i).into_owned());
    (m, o.map(|i| e.eigenvalues[i].max(0.0).sqrt()), o.map(v))
}

/// The link marker of `digit` in `set` (index, link, along fraction, dorsal mm): the first
/// link marker of the digit.
pub(crate) fn link_marker(set: &MarkerSet, d: Digit) -> Option<(usize, usize, f64, f64)> {
    set.markers
        .iter()
        .enumerate()
        .find_map(|(i, m)| match m.attach {
            Attachment::Link {
                digit,
                link,
                along_fraction,
                dorsal_mm,
            } if digit == d => Some((i, link.min(2), along_fraction, dorsal_mm)),
            _ => None,
        })
}

/// The fitted geometry as model data relative to the start geometry `g0`: scales `(s1, s2)`
/// as the model defines them (finger: `s1` the wrist–MCP distance, `s2` the phalanges'
/// sum; thumb: `s1` the metacarpal, `s2` the phalanges), clamped into the model's range,
/// and the unscaled geometry that gives exactly the fitted chain at these scales.
pub(crate) fn to_model(g0: &DigitGeometry, f: &ChainFit) -> Option<(DigitGeometry, (f64, f64))> {
    let range = handpose_kinematics::model::SCALE_RANGE;
    let clamp = |s: f64| s.clamp(range.0, range.1);
    let l = g0.links_mm;
    let b0 = DVec3::new(g0.base_mm.0, g0.base_mm.1, g0.base_mm.2).length();
    let [f0, f1, f2] = f.links;
    let (s1, s2, links) = match g0.link0_scale {
        ScaleGroup::S2 => {
            let s1 = clamp(f.base.length() / b0);
            let s2 = clamp((f0 + f1 + f2) / (l.0 + l.1 + l.2));
            (s1, s2, (f0 / s2, f1 / s2, f2 / s2))
        }
        ScaleGroup::S1 => {
            let s1 = clamp(f0 / l.0);
            let s2 = clamp((f1 + f2) / (l.1 + l.2));
            (s1, s2, (f0 / s1, f1 / s2, f2 / s2))
        }
    };
    if !(s1.is_finite() && s2.is_finite() && f.base.is_finite()) {
        return None;
    }
    let mut g = f.geometry(g0);
    let b = f.base / s1;
    g.base_mm = (b.x, b.y, b.z);
    g.links_mm = links;
    Some((g, (s1, s2)))
}
