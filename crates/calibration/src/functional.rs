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

use handpose_kinematics::branches::{Branches, solve_branches};
use handpose_kinematics::glam::{DQuat, DVec3};
use handpose_kinematics::model::TipMarker;
use handpose_kinematics::{
    Attachment, Digit, DigitAngles, DigitChain, DigitGeometry, IkMode, MarkerSet, ScaleGroup,
};
use handpose_tls::nalgebra::{Matrix3, SMatrix, SVector, SymmetricEigen, Vector3};

/// Largest number of frames the geometry fit uses (evenly spaced over the usable ones).
pub(crate) const MAX_FIT_FRAMES: usize = 600;
/// Huber threshold of the per-frame residual, mm.
const HUBER_MM: f64 = 4.0;
/// Effective number of independent frames of a recording for the prior's weight.
const M_EFF: f64 = 20.0;

/// Prior standard deviation of a parameter the data do not determine: it stays at its
/// initial value (relative to the parameter's scale, effectively fixed).
const FIXED_SD: f64 = 1e-6;

/// Prior standard deviation of a link marker's place along its link about the marker set's
/// fraction of the (fitted) link, mm.
const MARKER_ALONG_SD_MM: f64 = 0.5;

/// Prior standard deviations of the parameters about the initial geometry: base (mm),
/// rotation (rad), the phalanx scale (as mm of the first link: every link and the tip's
/// distance along the distal link scale together), the second link's own change and the
/// tip's distance along the distal link beyond that scale (fixed: the split of the chain's
/// length between its links is not observed — the middle joints of a grasp barely move —
/// and comes from the anthropometric proportions), the tip marker's dorsal offset (fixed:
/// it trades against the middle joint's flexion), the link marker's distance along its link
/// (observed: its circle's radius) and dorsal offset (fixed: it trades against the base
/// flexion's zero). The thumb's initial geometry is the average hand's placed by the
/// fingers at the hand's scale; its metacarpal (below the link marker, which sits on the
/// proximal phalanx) is not observed and stays at that scale, so its first link is fixed
/// and its phalanges scale together.
fn prior_sd(init: &ChainFit, opts: FitOptions) -> [f64; NP] {
    let thumb_like = opts.thumb_like;
    let (b, r) = if thumb_like { (15.0, 0.3) } else { (8.0, 0.15) };
    let free_scale = |sd: f64| if opts.fix_lengths { FIXED_SD } else { sd };
    let scale = if thumb_like {
        FIXED_SD
    } else {
        free_scale(0.15 * init.links[0])
    };
    let phalanges = if thumb_like {
        free_scale(0.15 * init.links[1])
    } else {
        FIXED_SD
    };
    [
        b,
        b,
        b,
        r,
        r,
        r,
        scale,
        phalanges,
        FIXED_SD,
        FIXED_SD,
        MARKER_ALONG_SD_MM,
        FIXED_SD,
    ]
}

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

/// The chain and link marker at a parameter plus and minus its difference step.
type Perturbed = (DigitChain, (usize, f64, f64), DigitChain, (usize, f64, f64));

/// Number of free parameters.
const NP: usize = 12;

/// The geometry at parameter vector `x` (offsets from `init`).
fn at(init: &ChainFit, x: &[f64; NP], tip_fraction: f64) -> ChainFit {
    let rot = DQuat::from_scaled_axis(DVec3::new(x[3], x[4], x[5]));
    // x[6]: every link (and the tip's place along the distal link) scaled with the first;
    // x[7]: the second link and the tip's place beyond that (the thumb's phalanges).
    let f0 = 1.0 + x[6] / init.links[0];
    let f1 = 1.0 + x[7] / init.links[1];
    let l0 = init.links[0] * f0;
    let l1 = init.links[1] * f0 * f1;
    let tip_along = init.tip.0 * f0 * f1 + x[8];
    ChainFit {
        base: init.base + DVec3::new(x[0], x[1], x[2]),
        u0: rot * init.u0,
        n: rot * init.n,
        links: [l0, l1, (tip_along / tip_fraction).max(1.0)],
        tip: (tip_along, init.tip.1 + x[9]),
        // The link marker's place along its link scales with the link (from the marker
        // set's fraction); x[10] moves it beyond that.
        marker: (
            init.marker.0,
            init.marker.1 * if init.marker.0 == 0 { f0 } else { f0 * f1 } + x[10],
            init.marker.2 + x[11],
        ),
    }
}

/// The chain of a geometry at scales (1, 1), `None` when the kinematics refuses it.
fn chain_of(digit: Digit, template: &DigitGeometry, fit: &ChainFit) -> Option<DigitChain> {
    if !(fit.links[0] > 1.0 && fit.links[1] > 1.0 && fit.tip.0 > 0.5) {
        return None;
    }
    DigitChain::new(digit, &fit.geometry(template), 1.0, 1.0).ok()
}

#[inline]
fn angles_of(chain: &DigitChain, t: [f64; 3]) -> DigitAngles {
    DigitAngles::coupled(t[0], t[1], t[2], chain.coupling())
}

/// The tip and link marker of a chain at angles `t`.
#[inline]
fn markers_at(chain: &DigitChain, marker: (usize, f64, f64), t: [f64; 3]) -> [DVec3; 2] {
    let a = angles_of(chain, t);
    [
        chain.tip_marker(&a),
        chain.link_point(&a, marker.0, marker.1, marker.2),
    ]
}

/// Residual of one frame (tip and link marker offsets) and its Huber weight.
#[inline]
fn frame_residual(p: [DVec3; 2], tip: DVec3, link: DVec3) -> ([f64; 6], f64) {
    let (a, b) = (p[0] - tip, p[1] - link);
    let e = (a.length_squared() + b.length_squared()).sqrt();
    let w = if e > HUBER_MM {
        (HUBER_MM / e).sqrt()
    } else {
        1.0
    };
    ([a.x, a.y, a.z, b.x, b.y, b.z], w)
}

/// Fraction of a fit's frames, those with the least base flexion, whose mean base flexion is
/// the zero (see [`fit_chain`]).
const EXTENDED_FRACTION: f64 = 0.05;

/// Weight of a joint-limit excess in the bundle adjustment, mm per radian: the model's
/// inverse kinematics clamps into the limits, so the fit must respect them.
const LIMIT_MM_PER_RAD: f64 = 200.0;

/// The excess of angles `t` beyond the chain's limits, radians (signed), per angle.
#[inline]
fn limit_excess(chain: &DigitChain, t: [f64; 3]) -> [f64; 3] {
    let l = chain.limits();
    let ex = |v: f64, r: (f64, f64)| {
        if v > r.1 {
            v - r.1
        } else if v < r.0 {
            v - r.0
        } else {
            0.0
        }
    };
    [ex(t[0], l.abd), ex(t[1], l.base), ex(t[2], l.mid)]
}

/// Fits the geometry of `digit` to its observations, from `init`: a bundle adjustment of
/// the geometry and every used frame's angles (abduction, base and middle flexion) on the
/// tip and link markers' residuals, Levenberg–Marquardt with the frames' angles eliminated
/// (Schur complement). `template` supplies the coupling and the scale group. `None` when
/// there are too few frames or the fit fails.
pub(crate) fn fit_chain(
    digit: Digit,
    template: &DigitGeometry,
    init: &ChainFit,
    obs: &DigitObs,
    min_frames: usize,
    opts: FitOptions,
) -> Option<FitReport> {
    let max_frames = opts.max_frames;
    let usable: Vec<(DVec3, DVec3)> = obs
        .tip
        .iter()
        .zip(&obs.link)
        .filter_map(|(t, l)| Some(((*t)?, (*l)?)))
        .collect();
    if usable.len() < min_frames.max(NP) {
        return None;
    }
    let step = usable.len().div_ceil(max_frames.max(1));
    let frames: Vec<(DVec3, DVec3)> = usable.iter().step_by(step).copied().collect();
    let m = frames.len();
    let tip_fraction = template.tip_marker.along_fraction.max(0.1);
    // The pull toward the initial geometry: a deviation of one prior standard deviation
    // costs as much as one squared millimetre in each of `M_EFF` frames (the frames'
    // residuals are far from independent: a recording has a few grasps).
    let sd = prior_sd(init, opts);
    let free: [bool; NP] = std::array::from_fn(|j| sd[j] > FIXED_SD);
    let weight: [f64; NP] = std::array::from_fn(|j| {
        if free[j] {
            (m as f64 / M_EFF).sqrt() / sd[j]
        } else {
            0.0
        }
    });
    let h = |j: usize| if (3..6).contains(&j) { 1e-6 } else { 1e-4 };
    let ht = 1e-6;

    // Start angles: the tip's inverse kinematics at the initial geometry.
    let chain0 = chain_of(digit, template, init)?;
    let mut theta: Vec<[f64; 3]> = frames
        .iter()
        .map(|&(t, l)| {
            let a = solve_frame(&chain0, init.marker, t, Some(l))
                .map_or_else(|| chain0.rest(), |s| s.0);
            [a.abd, a.flex[0], a.flex[1]]
        })
        .collect();
    let mut x = [0.0f64; NP];
    let total = |x: &[f64; NP], theta: &[[f64; 3]]| -> Option<f64> {
        let f = at(init, x, tip_fraction);
        let c = chain_of(digit, template, &f)?;
        let mut sum = 0.0;
        for (k, &(t, l)) in frames.iter().enumerate() {
            let (r, w) = frame_residual(markers_at(&c, f.marker, theta[k]), t, l);
            sum += w * w * r.iter().map(|v| v * v).sum::<f64>();
            sum += limit_excess(&c, theta[k])
                .iter()
                .map(|e| (LIMIT_MM_PER_RAD * e).powi(2))
                .sum::<f64>();
        }
        for j in 0..NP {
            sum += (weight[j] * x[j]).powi(2);
        }
        sum.is_finite().then_some(sum)
    };
    let mut cost = total(&x, &theta)?;
    let mut lambda = 1e-3;
    for _ in 0..100 {
        let f = at(init, &x, tip_fraction);
        let c = chain_of(digit, template, &f)?;
        let perturbed: Vec<Option<Perturbed>> = (0..NP)
            .map(|j| {
                if !free[j] {
                    return None;
                }
                let (mut xp, mut xm) = (x, x);
                xp[j] += h(j);
                xm[j] -= h(j);
                let (fp, fm) = (at(init, &xp, tip_fraction), at(init, &xm, tip_fraction));
                Some((
                    chain_of(digit, template, &fp)?,
                    fp.marker,
                    chain_of(digit, template, &fm)?,
                    fm.marker,
                ))
            })
            .collect();
        if (0..NP).any(|j| free[j] && perturbed[j].is_none()) {
            break;
        }
        let mut a = SMatrix::<f64, NP, NP>::zeros();
        let mut g = SVector::<f64, NP>::zeros();
        let mut blocks: Vec<(SMatrix<f64, NP, 3>, Matrix3<f64>, Vector3<f64>)> =
            Vec::with_capacity(m);
        for (k, &(t, l)) in frames.iter().enumerate() {
            let p = markers_at(&c, f.marker, theta[k]);
            let (r, w) = frame_residual(p, t, l);
            let mut jg = SMatrix::<f64, 6, NP>::zeros();
            for (j, pj) in perturbed.iter().enumerate() {
                let Some((cp, mp, cm, mm)) = pj else { continue };
                let (qp, qm) = (markers_at(cp, *mp, theta[k]), markers_at(cm, *mm, theta[k]));
                for i in 0..2 {
                    let d = (qp[i] - qm[i]) * (w / (2.0 * h(j)));
                    jg[(3 * i, j)] = d.x;
                    jg[(3 * i + 1, j)] = d.y;
                    jg[(3 * i + 2, j)] = d.z;
                }
            }
            let mut jt = SMatrix::<f64, 6, 3>::zeros();
            for j in 0..3 {
                let mut tp = theta[k];
                tp[j] += ht;
                let q = markers_at(&c, f.marker, tp);
                for i in 0..2 {
                    let d = (q[i] - p[i]) * (w / ht);
                    jt[(3 * i, j)] = d.x;
                    jt[(3 * i + 1, j)] = d.y;
                    jt[(3 * i + 2, j)] = d.z;
                }
            }
            let rv = SVector::<f64, 6>::from_iterator(r.iter().map(|v| v * w));
            a += jg.transpose() * jg;
            g += jg.transpose() * rv;
            let b = jg.transpose() * jt; // NP × 3
            let mut d = jt.transpose() * jt;
            let mut gt = jt.transpose() * rv;
            // Joint limits: a residual on the angles alone.
            for (i, e) in limit_excess(&c, theta[k]).iter().enumerate() {
                if *e != 0.0 {
                    let k2 = LIMIT_MM_PER_RAD * LIMIT_MM_PER_RAD;
                    d[(i, i)] += k2;
                    gt[i] += k2 * e;
                }
            }
            blocks.push((b, d, gt));
        }
        for j in 0..NP {
            if free[j] {
                a[(j, j)] += weight[j] * weight[j];
                g[j] += weight[j] * weight[j] * x[j];
            } else {
                // A fixed parameter: its row and column are empty; keep it where it is.
                a[(j, j)] = 1.0;
                g[j] = 0.0;
            }
        }
        let mut improved = false;
        for _ in 0..12 {
            let mut s = a;
            for j in 0..NP {
                s[(j, j)] += lambda * (a[(j, j)] + 1e-9);
            }
            let mut rhs = -g;
            let mut dinv = Vec::with_capacity(m);
            let mut ok = true;
            for (b, d, gt) in &blocks {
                let mut dl = *d;
                for i in 0..3 {
                    dl[(i, i)] += lambda * d[(i, i)] + 1e-6;
                }
                let Some(di) = dl.try_inverse() else {
                    ok = false;
                    break;
                };
                let bd = b * di;
                s -= bd * b.transpose();
                rhs += bd * gt;
                dinv.push(di);
            }
            if !ok {
                lambda *= 10.0;
                continue;
            }
            let Some(dg) = s.lu().solve(&rhs) else {
                lambda *= 10.0;
                continue;
            };
            let mut xn = x;
            for j in 0..NP {
                xn[j] += dg[j];
            }
            let thn: Vec<[f64; 3]> = blocks
                .iter()
                .zip(&dinv)
                .zip(&theta)
                .map(|(((b, _, gt), di), th)| {
                    let dt = -(di * (gt + b.transpose() * dg));
                    [th[0] + dt[0], th[1] + dt[1], th[2] + dt[2]]
                })
                .collect();
            if let Some(cn) = total(&xn, &thn)
                && cn < cost
            {
                let rel = (cost - cn) / cost.max(1e-300);
                x = xn;
                theta = thn;
                cost = cn;
                lambda = (lambda / 3.0).max(1e-9);
                improved = rel > 1e-9;
                break;
            }
            lambda *= 4.0;
        }
        if !improved {
            break;
        }
    }
    let mut fit = at(init, &x, tip_fraction);
    // Residuals and cost of the fit itself (before its zero is chosen, which moves no marker).
    let c = chain_of(digit, template, &fit)?;
    let (mut tip_sum, mut link_sum) = (0.0, 0.0);
    for (k, &(t, l)) in frames.iter().enumerate() {
        let p = markers_at(&c, fit.marker, theta[k]);
        tip_sum += (p[0] - t).length();
        link_sum += (p[1] - l).length();
    }
    let data_cost = total(&x, &theta)? - (0..NP).map(|j| (weight[j] * x[j]).powi(2)).sum::<f64>();
    // The zero of the base flexion: a rotation of the rest direction about the flexion axis
    // and a constant offset of every frame's base flexion give the same markers, so the data
    // leave it open. It is defined as the calibration sequence's most extended posture: the
    // mean base flexion of the [`EXTENDED_FRACTION`] of the frames with the least is zero.
    // (Fingers only: the rotation is exact at zero abduction, and a thumb is far from it;
    // its zero stays the average thumb's, placed with the hand. Defining the thumb's the
    // same way, about its flexion axis at the extended frames' abduction, freed
    // `thumb_cmc_flex` from its −20° limit on the real recording but cost the unlabeled
    // identification of the decimated excerpt 0.7 % (issue #10): not done.)
    let mut base: Vec<f64> = theta.iter().map(|t| t[1]).collect();
    base.sort_by(f64::total_cmp);
    let k = ((EXTENDED_FRACTION * m as f64).ceil() as usize).clamp(1, m);
    let zero = base[..k].iter().sum::<f64>() / k as f64;
    if zero.is_finite() && !opts.thumb_like {
        let (sz, cz) = zero.sin_cos();
        let (u0, n) = (fit.u0, fit.n);
        fit.u0 = (u0 * cz - n * sz).normalize();
        fit.n = (u0 * sz + n * cz).normalize();
    }
    Some(FitReport {
        fit,
        cost_per_frame: data_cost / m as f64,
        link_mean_mm: link_sum / m as f64,
        tip_mean_mm: tip_sum / m as f64,
        frames: usable.len(),
    })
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

/// A finger's initial geometry from the functional fits: the flexion plane (principal plane
/// of the tip and link marker paths), the MCP centre (circle of the link marker in that
/// plane), the rest direction (the most extended frame's link direction) and the dorsal
/// normal (away from the flexion), lengths from the average chain scaled to the tip's reach.
pub(crate) fn init_finger(
    template: &DigitGeometry,
    digit: Digit,
    centre: DVec3,
    obs: &DigitObs,
    marker: (usize, f64, f64),
) -> Option<ChainFit> {
    let pairs: Vec<(DVec3, DVec3)> = obs
        .tip
        .iter()
        .zip(&obs.link)
        .filter_map(|(t, l)| Some(((*t)?, (*l)?)))
        .collect();
    if pairs.len() < 10 {
        return None;
    }
    let all: Vec<DVec3> = pairs.iter().flat_map(|(t, l)| [*t, *l]).collect();
    let (mean, _, axes) = pca(&all);
    let w = axes[2];
    // The centre projected into the flexion plane.
    let c = centre - w * (centre - mean).dot(w);
    let flat = |v: DVec3| v - w * v.dot(w);
    // The tip lies palmar of the link marker's ray from the centre (the middle joints flex
    // toward the palm and the marker sits dorsally on its link): that fixes the sense of
    // flexion about the plane normal, `−n(a) = σ w × a`.
    let sense: f64 = pairs
        .iter()
        .map(|(t, l)| {
            let a = flat(*l - c).normalize_or_zero();
            flat(*t - c).dot(w.cross(a)).signum()
        })
        .sum();
    let axis = w * if sense >= 0.0 { 1.0 } else { -1.0 };
    let dorsal_of = |a: DVec3| -axis.cross(a);
    let a_ref = pairs
        .iter()
        .map(|(_, l)| flat(*l - c).normalize_or_zero())
        .sum::<DVec3>()
        .normalize_or_zero();
    if a_ref == DVec3::ZERO {
        return None;
    }
    // Flexion angle of the link marker about `axis`; the extended end has the smallest.
    let phi = |l: DVec3| {
        let v = flat(l - c);
        a_ref.cross(v).dot(axis).atan2(a_ref.dot(v))
    };
    let mut by_flexion: Vec<usize> = (0..pairs.len()).collect();
    by_flexion.sort_by(|&x, &y| phi(pairs[x].1).total_cmp(&phi(pairs[y].1)));
    let k = (pairs.len() / 50).max(1);
    let avg = |idx: &[usize], f: &dyn Fn(usize) -> DVec3| {
        idx.iter().map(|&i| f(i)).sum::<DVec3>() / idx.len() as f64
    };
    let ext_tip = avg(&by_flexion[..k], &|i| pairs[i].0);
    let ext_link = avg(&by_flexion[..k], &|i| pairs[i].1);
    let a = flat(ext_link - c).normalize_or_zero();
    let n_a = dorsal_of(a).normalize_or_zero();
    if a == DVec3::ZERO || n_a == DVec3::ZERO {
        return None;
    }
    let radius = (ext_link - c).length();
    let (link, fraction, dorsal0) = marker;
    let dorsal = dorsal0.min(0.8 * radius);
    let along = (radius * radius - dorsal * dorsal).max(1.0).sqrt();
    // The link direction: the marker direction turned palmar by the marker's dorsal angle.
    let beta = dorsal.atan2(along);
    let u0 = (a * beta.cos() - n_a * beta.sin()).normalize();
    let n = (n_a * beta.cos() + a * beta.sin()).normalize();
    // Lengths: the average chain scaled to the extended tip's reach.
    let chain = DigitChain::new(digit, template, 1.0, 1.0).ok()?;
    let reach = chain.tip_distance(chain.rest().flex[1]);
    let s = ((ext_tip - c).length() / reach).clamp(0.5, 2.0);
    let l = template.links_mm;
    let links = [l.0 * s, l.1 * s, l.2 * s];
    Some(ChainFit {
        base: c,
        u0,
        n,
        links,
        tip: (
            template.tip_marker.along_fraction * links[2],
            template.tip_marker.dorsal_mm,
        ),
        // The marker set's placement of the link marker on its link: the data pin the
        // marker's distance from the base joint only weakly (see `prior_sd`).
        marker: (link, fraction * links[link.min(2)], dorsal),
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
