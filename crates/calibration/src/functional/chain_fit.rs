//! The bundle adjustment of a digit's geometry and every frame's angles on its tip and
//! link markers.

use handpose_kinematics::glam::{DQuat, DVec3};
use handpose_kinematics::{Digit, DigitAngles, DigitChain, DigitGeometry, Interval};
use handpose_tls::nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use super::limits::{abduction_flexed, at_limit_fraction, relaxed, zero_base_flexion};
use super::posture::solve_frame;
use super::rotation::{base_basis, rotation_basis, rotation_rates};
use super::{ChainFit, DigitObs, FitOptions, FitReport};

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

/// Prior standard deviations of the thumb's base (mm) and frame rotation (rad) about the
/// average thumb placed with the palm frame, in the fit with the phalanx lengths fixed (the
/// second of `palm::thumb`'s fits; the first, which measures the phalanges, keeps
/// 15 mm and 0.3 rad). With the looser prior in both, as before issue #10's fifth session,
/// the thumb's mean base flexion over the real recording differed by 38° between the models
/// of four 15 s windows and `thumb_cmc_flex` sat at its −20° limit in about 620 frames of the
/// two real recordings; with these, 18° and about 80 (docs/results.md). A tighter frame
/// (0.03 rad) removes the real glove's two thumb runs at its CMC limits but raises the
/// occlusion check's joint deviation in the gaps 1.58 → 1.85° (issue #10, session 11:
/// not kept).
const THUMB_PRIOR: (f64, f64) = (8.0, 0.1);

/// Prior standard deviation of a finger's MCP centre along its flexion axis about the
/// initial geometry's, mm (the first fit starts from the centre of the link marker's
/// circle, which lies in the plane the marker moves in; each later fit from the one before). The markers pin the centre's place across its flexion plane only
/// weakly (a shift along the axis trades against the abduction: the tip, three times as far
/// from the centre as the link marker, tells them apart), and with the 8 mm prior of the
/// other directions the real glove's middle-finger centre moved 6 mm along its axis between
/// the excerpt's two halves (segment 1 5.5 % apart; issue #10, session 9). Measured
/// 0.5 / 1 / 1.5 / 2 mm; 1.5 mm kept (docs/results.md).
const MCP_AXIS_SD_MM: f64 = 1.5;

/// Prior standard deviations of the parameters about the initial geometry: base (mm),
/// rotation (rad), the phalanx scale (as mm of the first link: every link and the tip's
/// distance along the distal link scale together), the second link's own change and the
/// tip's distance along the distal link beyond that scale (fixed: the split of the chain's
/// length between its links is not observed — the middle joints of a grasp barely move —
/// and comes from the anthropometric proportions), the tip marker's dorsal offset (fixed:
/// it trades against the middle joint's flexion), the link marker's distance along its link
/// (observed: its circle's radius) and dorsal offset (fixed: it trades against the base
/// flexion's zero); a finger's base is held closer along its flexion axis
/// ([`MCP_AXIS_SD_MM`]). The thumb's initial geometry is the average hand's placed by the
/// fingers at the hand's scale; its metacarpal (below the link marker, which sits on the
/// proximal phalanx) is not observed and stays at that scale, so its first link is fixed
/// and its phalanges scale together. Once they are measured, its base (the CMC centre, two
/// joints below the link marker) and its frame are held closer to that placement
/// ([`THUMB_PRIOR`]): the markers barely observe them, and a loose prior let each
/// calibration turn the thumb's frame (and with it the zero of its angles) its own way.
fn prior_sd(init: &ChainFit, opts: FitOptions) -> [f64; NP] {
    let thumb_like = opts.thumb_like;
    let (b, r) = match (thumb_like, opts.fix_lengths) {
        (true, true) => THUMB_PRIOR,
        (true, false) => (15.0, 0.3),
        _ => (8.0, 0.15),
    };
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
    let mut sd = [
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
    ];
    if !thumb_like {
        sd[1] = MCP_AXIS_SD_MM;
    }
    if opts.base_fixed {
        sd[0] = FIXED_SD;
        sd[1] = FIXED_SD;
        sd[2] = FIXED_SD;
    }
    if opts.palm_zero {
        // The base about the placement's (its distance from the wrist, segment 1, stays);
        // the rotation about the flexion axis (the zero) within PALM_ZERO_SD of the palm's.
        sd[0] = FIXED_SD;
        sd[1] = FIXED_SD;
        sd[2] = FIXED_SD;
        sd[4] = PALM_ZERO_SD_DEG.to_radians();
        if opts.abduction_fixed {
            // The anatomical zero: both zeros held (the base flexion's in the palm's plane;
            // with the 3° prior the index's drifted by −0.4 to −3.5° on synthetic seeds
            // 0–9, issue #10, session 7).
            sd[4] = FIXED_SD;
            sd[5] = FIXED_SD;
        }
    }
    sd
}

/// The chain and link marker at a parameter plus and minus its difference step.
type Perturbed = (DigitChain, (usize, f64, f64), DigitChain, (usize, f64, f64));

/// Number of free parameters.
const NP: usize = 12;

/// The first parameters: the base's offset along the coordinate axes, mm.
const BASE_PARAMS: usize = 3;

/// The geometry at parameter vector `x` (offsets from `init`).
fn at(
    init: &ChainFit,
    x: &[f64; NP],
    tip_fraction: f64,
    basis: &[DVec3; 3],
    base_basis: &[DVec3; 3],
) -> ChainFit {
    let rot = DQuat::from_scaled_axis(basis[0] * x[3] + basis[1] * x[4] + basis[2] * x[5]);
    // x[6]: every link (and the tip's place along the distal link) scaled with the first;
    // x[7]: the second link and the tip's place beyond that (the thumb's phalanges).
    let f0 = 1.0 + x[6] / init.links[0];
    let f1 = 1.0 + x[7] / init.links[1];
    let l0 = init.links[0] * f0;
    let l1 = init.links[1] * f0 * f1;
    let tip_along = init.tip.0 * f0 * f1 + x[8];
    ChainFit {
        base: init.base + base_basis[0] * x[0] + base_basis[1] * x[1] + base_basis[2] * x[2],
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
pub(super) fn chain_of(
    digit: Digit,
    template: &DigitGeometry,
    fit: &ChainFit,
) -> Option<DigitChain> {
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
pub(super) fn markers_at(chain: &DigitChain, marker: (usize, f64, f64), t: [f64; 3]) -> [DVec3; 2] {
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

/// Prior standard deviation of a finger's base-flexion zero about the palm's plane in the
/// refit of [`FitOptions::palm_zero`], degrees. The markers observe the zero only through
/// the abducted frames (a rotation about the flexion axis and an offset of every frame's base
/// flexion give the same markers at zero abduction); the pull keeps it near the palm's, the
/// data (the joint limits among them) move it by a few degrees. Tuned on synthetic seeds 0–9
/// and the real recording (issue #10, session 6): held fixed, the real excerpt's grasps put
/// the ring's MCP at its 90° limit; 8° let the zero follow each window's grasps (glove13
/// finger angles 2.3–5.5° off on seeds 0–9, against 1.3–3.1° with 3°).
const PALM_ZERO_SD_DEG: f64 = 3.0;

/// An angle this close to its limit (degrees) counts as at the limit in
/// [`FitReport::at_limit_fraction`].
pub(crate) const NEAR_LIMIT_DEG: f64 = 0.5;

/// Fraction of a fit's frames, those with the least base flexion, whose mean base flexion is
/// the zero (see [`fit_chain`]).
pub(super) const EXTENDED_FRACTION: f64 = 0.05;

/// Weight of a joint-limit excess in the bundle adjustment, mm per radian: the model's
/// inverse kinematics clamps into the limits, so the fit must respect them.
const LIMIT_MM_PER_RAD: f64 = 200.0;

/// The excess of angles `t` beyond the chain's limits, radians (signed), per angle.
#[inline]
fn limit_excess(chain: &DigitChain, t: [f64; 3]) -> [f64; 3] {
    let l = chain.limits();
    let ex = |v: f64, r: Interval| {
        if v > r.max {
            v - r.max
        } else if v < r.min {
            v - r.min
        } else {
            0.0
        }
    };
    [ex(t[0], l.abd), ex(t[1], l.base), ex(t[2], l.mid)]
}

/// The bundle adjustment's data: the used frames, the initial geometry and the prior.
struct Problem<'a> {
    digit: Digit,
    template: &'a DigitGeometry,
    init: &'a ChainFit,
    /// The used frames' (tip, link marker).
    frames: Vec<(DVec3, DVec3)>,
    tip_fraction: f64,
    /// Which parameters are free.
    free: [bool; NP],
    /// The prior's weight per parameter (0 for a fixed one).
    weight: [f64; NP],
    /// The axes of the geometry's rotation parameters (see [`rotation_basis`]).
    basis: [DVec3; 3],
    /// The axes of the base's offset parameters (see [`base_basis`]).
    base_basis: [DVec3; 3],
}

/// The normal equations of one Levenberg–Marquardt iteration: the geometry block and
/// gradient, and per frame (geometry × angle block, angle block, angle gradient).
type Normal = (
    SMatrix<f64, NP, NP>,
    SVector<f64, NP>,
    Vec<(SMatrix<f64, NP, 3>, Matrix3<f64>, Vector3<f64>)>,
);

/// Difference step of parameter `j` (rotations in rad, the rest in mm).
fn h(j: usize) -> f64 {
    if (3..6).contains(&j) { 1e-6 } else { 1e-4 }
}

/// Difference step of the angles, rad.
const HT: f64 = 1e-6;

impl Problem<'_> {
    fn at(&self, x: &[f64; NP]) -> ChainFit {
        at(
            self.init,
            x,
            self.tip_fraction,
            &self.basis,
            &self.base_basis,
        )
    }

    fn chain(&self, f: &ChainFit) -> Option<DigitChain> {
        chain_of(self.digit, self.template, f)
    }

    /// The prior's part of the cost at `x`.
    fn prior_cost(&self, x: &[f64; NP]) -> f64 {
        (0..NP)
            .map(|j| (self.weight[j] * x[j]).powi(2))
            .sum::<f64>()
    }

    /// The whole cost at geometry `x` and angles `theta`; `None` when not finite or the
    /// chain is refused.
    fn total(&self, x: &[f64; NP], theta: &[[f64; 3]]) -> Option<f64> {
        let f = self.at(x);
        let c = self.chain(&f)?;
        let mut sum = 0.0;
        for (k, &(t, l)) in self.frames.iter().enumerate() {
            let (r, w) = frame_residual(markers_at(&c, f.marker, theta[k]), t, l);
            sum += w * w * r.iter().map(|v| v * v).sum::<f64>();
            sum += limit_excess(&c, theta[k])
                .iter()
                .map(|e| (LIMIT_MM_PER_RAD * e).powi(2))
                .sum::<f64>();
        }
        for (w, xj) in self.weight.iter().zip(x) {
            sum += (w * xj).powi(2);
        }
        sum.is_finite().then_some(sum)
    }

    /// The normal equations at `x`, `theta`; `None` when a perturbed chain is refused.
    fn normal(&self, x: &[f64; NP], theta: &[[f64; 3]]) -> Option<Normal> {
        let f = self.at(x);
        let c = self.chain(&f)?;
        // The base's offsets (x[0..3]) translate both markers by the offset itself, and the
        // rotation parameters (x[3..6]) turn them rigidly about the base: their columns are
        // exact without perturbed chains (below; `omega`: the turn's angular rate per
        // parameter, the left Jacobian of the rotation vector).
        let omega = rotation_rates(&self.basis, [x[3], x[4], x[5]]);
        let perturbed: Vec<Option<Perturbed>> = (0..NP)
            .map(|j| {
                if !self.free[j] || j < BASE_PARAMS + 3 {
                    return None;
                }
                let (mut xp, mut xm) = (*x, *x);
                xp[j] += h(j);
                xm[j] -= h(j);
                let (fp, fm) = (self.at(&xp), self.at(&xm));
                Some((self.chain(&fp)?, fp.marker, self.chain(&fm)?, fm.marker))
            })
            .collect();
        if (BASE_PARAMS + 3..NP).any(|j| self.free[j] && perturbed[j].is_none()) {
            return None;
        }
        let mut a = SMatrix::<f64, NP, NP>::zeros();
        let mut g = SVector::<f64, NP>::zeros();
        let mut blocks = Vec::with_capacity(self.frames.len());
        for (k, &(t, l)) in self.frames.iter().enumerate() {
            let p = markers_at(&c, f.marker, theta[k]);
            let (r, w) = frame_residual(p, t, l);
            let mut jg = SMatrix::<f64, 6, NP>::zeros();
            for j in (0..BASE_PARAMS).filter(|&j| self.free[j]) {
                let e = self.base_basis[j] * w;
                for i in 0..2 {
                    jg[(3 * i, j)] = e.x;
                    jg[(3 * i + 1, j)] = e.y;
                    jg[(3 * i + 2, j)] = e.z;
                }
            }
            for j in (BASE_PARAMS..BASE_PARAMS + 3).filter(|&j| self.free[j]) {
                for i in 0..2 {
                    let d = omega[j - BASE_PARAMS].cross(p[i] - f.base) * w;
                    jg[(3 * i, j)] = d.x;
                    jg[(3 * i + 1, j)] = d.y;
                    jg[(3 * i + 2, j)] = d.z;
                }
            }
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
                tp[j] += HT;
                let q = markers_at(&c, f.marker, tp);
                for i in 0..2 {
                    let d = (q[i] - p[i]) * (w / HT);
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
            if self.free[j] {
                a[(j, j)] += self.weight[j] * self.weight[j];
                g[j] += self.weight[j] * self.weight[j] * x[j];
            } else {
                // A fixed parameter: its row and column are empty; keep it where it is.
                a[(j, j)] = 1.0;
                g[j] = 0.0;
            }
        }
        Some((a, g, blocks))
    }

    /// The damped step at `lambda` from `x`, `theta` (the angles eliminated by their Schur
    /// complement); `None` when a block or the reduced system is singular.
    fn step(
        &self,
        (a, g, blocks): &Normal,
        lambda: f64,
        x: &[f64; NP],
        theta: &[[f64; 3]],
    ) -> Option<([f64; NP], Vec<[f64; 3]>)> {
        let mut s = *a;
        for j in 0..NP {
            s[(j, j)] += lambda * (a[(j, j)] + 1e-9);
        }
        let mut rhs = -g;
        let mut dinv = Vec::with_capacity(blocks.len());
        for (b, d, gt) in blocks {
            let mut dl = *d;
            for i in 0..3 {
                dl[(i, i)] += lambda * d[(i, i)] + 1e-6;
            }
            let di = dl.try_inverse()?;
            let bd = b * di;
            s -= bd * b.transpose();
            rhs += bd * gt;
            dinv.push(di);
        }
        let dg = s.lu().solve(&rhs)?;
        let mut xn = *x;
        for j in 0..NP {
            xn[j] += dg[j];
        }
        let thn: Vec<[f64; 3]> = blocks
            .iter()
            .zip(&dinv)
            .zip(theta)
            .map(|(((b, _, gt), di), th)| {
                let dt = -(di * (gt + b.transpose() * dg));
                [th[0] + dt[0], th[1] + dt[1], th[2] + dt[2]]
            })
            .collect();
        Some((xn, thn))
    }

    /// Levenberg–Marquardt from `x`, `theta` (at most 100 iterations); returns the cost.
    fn minimise(&self, x: &mut [f64; NP], theta: &mut Vec<[f64; 3]>) -> Option<f64> {
        let mut cost = self.total(x, theta)?;
        let mut lambda = 1e-3;
        for _ in 0..100 {
            self.chain(&self.at(x))?;
            let Some(normal) = self.normal(x, theta) else {
                break;
            };
            let mut improved = false;
            for _ in 0..12 {
                let Some((xn, thn)) = self.step(&normal, lambda, x, theta) else {
                    lambda *= 10.0;
                    continue;
                };
                if let Some(cn) = self.total(&xn, &thn)
                    && cn < cost
                {
                    let rel = (cost - cn) / cost.max(1e-300);
                    *x = xn;
                    *theta = thn;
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
        Some(cost)
    }
}

/// Quantile of the fitted angles that [`FitReport::observed_low`] reports.
const LOW_QUANTILE: f64 = 0.002;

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
    let template = &relaxed(template, opts.thumb_like);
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
    let problem = Problem {
        digit,
        template,
        init,
        frames,
        tip_fraction: template.tip_marker.along_fraction.max(0.1),
        free,
        weight,
        basis: rotation_basis(init, opts),
        base_basis: base_basis(init, opts),
    };
    // Start angles: the tip's inverse kinematics at the initial geometry.
    let chain0 = chain_of(digit, template, init)?;
    let mut theta: Vec<[f64; 3]> = problem
        .frames
        .iter()
        .map(|&(t, l)| {
            let a = solve_frame(&chain0, init.marker, t, Some(l))
                .map_or_else(|| chain0.rest(), |s| s.0);
            [a.abd, a.flex[0], a.flex[1]]
        })
        .collect();
    let mut x = [0.0f64; NP];
    problem.minimise(&mut x, &mut theta)?;
    let mut fit = problem.at(&x);
    // Residuals and cost of the fit itself (before its zero is chosen, which moves no marker).
    let c = problem.chain(&fit)?;
    let (mut tip_sum, mut link_sum) = (0.0, 0.0);
    for (k, &(t, l)) in problem.frames.iter().enumerate() {
        let p = markers_at(&c, fit.marker, theta[k]);
        tip_sum += (p[0] - t).length();
        link_sum += (p[1] - l).length();
    }
    let data_cost = problem.total(&x, &theta)? - problem.prior_cost(&x);
    let zero = if opts.thumb_like || opts.palm_zero {
        0.0
    } else {
        zero_base_flexion(&mut fit, &theta)
    };
    let low = |j: usize, shift: f64| {
        let mut v: Vec<f64> = theta.iter().map(|t| t[j] - shift).collect();
        v.sort_by(f64::total_cmp);
        v[((LOW_QUANTILE * m as f64) as usize).min(m - 1)]
    };
    Some(FitReport {
        observed_low: (low(1, zero), low(2, 0.0)),
        at_limit_fraction: at_limit_fraction(&c, &theta, zero),
        abduction_flexed: abduction_flexed(&theta, zero),
        fit,
        cost_per_frame: data_cost / m as f64,
        link_mean_mm: link_sum / m as f64,
        tip_mean_mm: tip_sum / m as f64,
        frames: usable.len(),
    })
}
