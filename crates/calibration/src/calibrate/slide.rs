//! The base joint's slide with its flexion ([`DigitGeometry::base_slide_mm`]): one vector
//! `v` per finger, fitted to the palm-frame residuals of the finger's tip and link markers
//! against its base flexion, pooled over the sequence.
//!
//! Per finger, the frames (every stride-th ([`MAX_FRAMES`])) where the palm frame, the tip and a link
//! marker are seen are fitted with the calibrated chain (least squares over the three
//! angles); those with the base flexed [`MIN_BASE_DEG`] or more are used. `v` enters every marker as `R_digit v (1 − cos θ_base)`: with the angles
//! projected out of each frame's residual (variable projection), one Gauss–Newton step of
//! the pooled linear problem moves `v`, the frames weighed by a Cauchy weight of their rms
//! residual ([`CAUCHY_MM`], so mislabeled or glitching frames do not pull it), and the
//! angles are fitted again at the new `v` ([`OUTER_STEPS`] times). What the data say
//! about `v` is judged by splitting the frames into [`BLOCKS`] contiguous blocks in time and
//! refitting `v` on each: the blocks' spread (their sd over √[`BLOCKS`]) is `v`'s standard
//! error, the frames' correlation in time included. `v` is **determined** when every
//! component's error is at most [`DETERMINED_SE_MM`] and enough flexed frames were seen;
//! it is then shrunk toward 0 by the prior (sd [`PRIOR_SD_MM`] per component:
//! `v τ² / (τ² + se²)`). Otherwise it is the prior's, 0 (the rigid chain), with the
//! reason. The thumb's CMC does not slide (not fitted).

use handpose_kinematics::glam::{DMat3, DVec3};
use handpose_kinematics::{Digit, DigitAngles, DigitChain, HandModel};

use crate::frames;
use crate::functional::{ChainPoint, fit_posture, solve_frame};

use super::residuals::digit_link_points;
use super::{DigitFrames, per_digit};

/// Most frames per finger the fit looks at: a longer sequence is read every
/// `⌈frames / MAX_FRAMES⌉`th frame (the stride), so that its cost stays bounded.
pub(super) const MAX_FRAMES: usize = 750;
/// Outer steps: `v` moved, the angles refitted.
pub(super) const OUTER_STEPS: usize = 3;
/// Contiguous blocks in time whose spread is `v`'s error.
pub(super) const BLOCKS: usize = 4;
/// Scale of the frames' Cauchy weights on their rms residual, mm.
pub(super) const CAUCHY_MM: f64 = 3.0;
/// Largest standard error of each component of a determined `v`, mm: half the prior's sd,
/// so that the data, not the prior, carry a determined estimate (its shrinkage factor
/// `τ² / (τ² + se²)` is 0.8 or more).
pub(super) const DETERMINED_SE_MM: f64 = 0.5 * PRIOR_SD_MM;
/// Prior sd of each component of `v`, mm.
pub(super) const PRIOR_SD_MM: f64 = 5.0;
/// Least base flexion of a frame used, degrees: below it `1 − cos θ` is under 0.06 and a
/// frame says next to nothing about `v`.
pub(super) const MIN_BASE_DEG: f64 = 20.0;
/// Least time with the base flexed 60° or more for a determined `v`, s.
pub(super) const MIN_FLEXED_S: f64 = 1.0;
/// Least [`SlideFit::held_out_gain`] of a determined `v`.
pub(super) const MIN_HELD_OUT_GAIN: f64 = 0.05;
/// Largest `|v|` kept, mm (beyond, the fit is not a slide: left at 0).
pub(super) const MAX_SLIDE_MM: f64 = 15.0;

/// The slide fitted to one finger.
#[derive(Debug, Clone, PartialEq)]
pub struct SlideFit {
    /// `v` written into the model (digit frame: along, flexion axis, dorsal), mm: the
    /// shrunk estimate when determined, else 0.
    pub slide_mm: (f64, f64, f64),
    /// The pooled estimate before shrinkage, mm.
    pub estimate_mm: (f64, f64, f64),
    /// Its standard error per component (the blocks' spread), mm.
    pub se_mm: (f64, f64, f64),
    /// Frames used, and those with the base flexed 60° or more.
    pub frames: (usize, usize),
    /// The share of a block's weighted squared residual (angles refitted) that the `v` of
    /// the other blocks removes, summed over the blocks: what `v` does for frames it was
    /// not fitted on.
    pub held_out_gain: f64,
    /// Whether the data determine `v`.
    pub determined: bool,
    /// Why not, when not.
    pub reason: Option<String>,
}

impl SlideFit {
    /// One line: `v` and its verdict.
    #[must_use]
    pub fn describe(&self) -> String {
        let (a, w, n) = self.slide_mm;
        let (ea, ew, en) = self.se_mm;
        match &self.reason {
            None => format!(
                "({a:.1}, {w:.1}, {n:.1}) mm determined (se {ea:.1} / {ew:.1} / {en:.1} mm, held out {:.0} % of the residual, {} frames, {} flexed)",
                100.0 * self.held_out_gain,
                self.frames.0,
                self.frames.1
            ),
            Some(r) => format!("0 from prior ({r})"),
        }
    }
}

/// One frame's markers of a digit in the palm frame and its fitted angles.
pub(super) struct Frame {
    /// The seen markers: where on the chain, and the observation (palm frame).
    pub(super) points: Vec<(ChainPoint, DVec3)>,
    /// The angles fitted to `points` (least squares within the chain's limits).
    pub(super) angles: DigitAngles,
}

/// A frame's contribution to the linear problem in `δc` (digit-frame components of `v`).
#[derive(Clone, Copy, Default)]
struct Normal {
    n: [[f64; 3]; 3],
    b: [f64; 3],
    /// The weighted squared residual with the angles projected out.
    ss: f64,
}

impl Normal {
    /// The change of the weighted squared residual when `v` moves by `dc`.
    fn change(&self, dc: [f64; 3]) -> f64 {
        let mut q = 0.0;
        for i in 0..3 {
            q += 2.0 * self.b[i] * dc[i];
            for j in 0..3 {
                q += dc[i] * self.n[i][j] * dc[j];
            }
        }
        q
    }
}

/// Fits the four fingers' slides and writes them into `model` (in place); `None` for the
/// thumb and for a finger without a tip and a link marker.
pub(super) fn fit_slides(data: &DigitFrames, model: &mut HandModel) -> [Option<SlideFit>; 5] {
    let stride = data.poses.len().div_ceil(MAX_FRAMES).max(1);
    let dt = stride as f64 / data.seq.rate_hz();
    let fits = per_digit(data.parallel, |d| -> Option<SlideFit> {
        if d.is_thumb() {
            return None;
        }
        let (s1, s2) = model.scale(d);
        let chain = DigitChain::new(d, model.digits.get(d), s1, s2).ok()?;
        let flexed = digit_frames(data, model.side, &chain, stride)?
            .into_iter()
            .filter(|f| f.angles.flex[0] >= MIN_BASE_DEG.to_radians())
            .collect();
        Some(fit_digit(model, d, flexed, dt))
    });
    let mut out: [Option<SlideFit>; 5] = Default::default();
    for (d, f) in Digit::ALL.into_iter().zip(fits) {
        if let Some(f) = &f {
            model.digits.get_mut(d).base_slide_mm = f.slide_mm;
        }
        out[d.index()] = f;
    }
    out
}

/// The digit's frames (every stride-th with the palm frame, the tip and a link marker
/// seen), their angles fitted with `chain`; `None` without a tip or link marker.
pub(super) fn digit_frames(
    data: &DigitFrames,
    side: handpose_kinematics::Side,
    chain: &DigitChain,
    stride: usize,
) -> Option<Vec<Frame>> {
    let (seq, columns, set, poses) = (data.seq, data.columns, data.set, data.poses);
    let d = chain.digit();
    let tip = set.tip_of(d)?;
    let links = digit_link_points(set, chain);
    let &(_, first) = links.first()?;
    let ChainPoint::Link(l, along, dorsal) = first else {
        return None;
    };
    let mut out = Vec::new();
    for (k, pose) in poses.iter().enumerate().step_by(stride) {
        let Some(pose) = pose else { continue };
        let Some(t) = frames::sample(seq, k, columns[tip]) else {
            continue;
        };
        let mut points: Vec<(ChainPoint, DVec3)> = links
            .iter()
            .filter_map(|&(i, p)| {
                frames::sample(seq, k, columns[i]).map(|w| (p, frames::to_palm(side, pose, w)))
            })
            .collect();
        let Some(&(_, link_obs)) = points.first() else {
            continue;
        };
        let tip_palm = frames::to_palm(side, pose, t);
        let Some((start, ..)) = solve_frame(chain, (l, along, dorsal), tip_palm, Some(link_obs))
        else {
            continue;
        };
        points.push((ChainPoint::Tip, tip_palm));
        let angles = fit_posture(chain, &points, &start);
        out.push(Frame { points, angles });
    }
    Some(out)
}

/// [`fit_slides`] of one finger from its frames.
/// `dt`: the time a frame stands for (the stride over the rate), s.
fn fit_digit(model: &HandModel, d: Digit, mut frames: Vec<Frame>, dt: f64) -> SlideFit {
    let g = *model.digits.get(d);
    let (s1, s2) = model.scale(d);
    let flexed = frames
        .iter()
        .filter(|f| f.angles.flex[0] >= 60f64.to_radians())
        .count();
    let mut c = [0.0; 3];
    let mut normals = Vec::new();
    for step in 0..=OUTER_STEPS {
        let mut gs = g;
        gs.base_slide_mm = (c[0], c[1], c[2]);
        let Ok(chain) = DigitChain::new(d, &gs, s1, s2) else {
            break;
        };
        if step > 0 {
            for f in &mut frames {
                f.angles = fit_posture(&chain, &f.points, &f.angles);
            }
        }
        normals = frames.iter().map(|f| frame_normal(&chain, f)).collect();
        if step == OUTER_STEPS {
            break;
        }
        if let Some(dc) = solve(&sum(&normals), &c) {
            c = [c[0] + dc[0], c[1] + dc[1], c[2] + dc[2]];
        }
    }
    // The blocks' refits, linearised at the pooled `v`; and each block's residual with
    // the `v` of the other blocks against the rigid chain's (held out).
    let per = normals.len().div_ceil(BLOCKS).max(1);
    let chunks: Vec<Normal> = normals.chunks(per).map(sum).collect();
    let total = sum(&chunks);
    let blocks: Vec<[f64; 3]> = chunks
        .iter()
        .filter_map(|b| solve(b, &c).map(|dc| [c[0] + dc[0], c[1] + dc[1], c[2] + dc[2]]))
        .collect();
    let (mut rigid, mut moved) = (0.0, 0.0);
    for b in &chunks {
        let mut others = total;
        for i in 0..3 {
            others.b[i] -= b.b[i];
            for j in 0..3 {
                others.n[i][j] -= b.n[i][j];
            }
        }
        if let Some(dc) = solve(&others, &c) {
            rigid += b.ss + b.change([-c[0], -c[1], -c[2]]);
            moved += b.ss + b.change(dc);
        }
    }
    let se: [f64; 3] = std::array::from_fn(|j| {
        if blocks.len() < 2 {
            return f64::INFINITY;
        }
        let m = blocks.iter().map(|b| b[j]).sum::<f64>() / blocks.len() as f64;
        let var =
            blocks.iter().map(|b| (b[j] - m).powi(2)).sum::<f64>() / (blocks.len() - 1) as f64;
        (var / blocks.len() as f64).sqrt()
    });
    let length = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
    let held_out = (rigid > 0.0).then(|| 1.0 - moved / rigid);
    let flexed_s = flexed as f64 * dt;
    let reason = if flexed_s < MIN_FLEXED_S {
        Some(format!(
            "{flexed_s:.1} s with the base flexed 60° or more, under {MIN_FLEXED_S} s"
        ))
    } else if se.iter().any(|&e| e.is_nan() || e > DETERMINED_SE_MM) {
        Some(format!(
            "se {:.1} / {:.1} / {:.1} mm over {BLOCKS} blocks in time, above {DETERMINED_SE_MM} mm",
            se[0], se[1], se[2]
        ))
    } else if !held_out.is_some_and(|g| g >= MIN_HELD_OUT_GAIN) {
        Some(format!(
            "the other blocks' v explains {:.0} % of a block's residual, under {:.0} %",
            100.0 * held_out.unwrap_or(0.0),
            100.0 * MIN_HELD_OUT_GAIN
        ))
    } else if length.is_nan() || length > MAX_SLIDE_MM {
        Some(format!("|v| {length:.1} mm, above {MAX_SLIDE_MM} mm"))
    } else {
        None
    };
    let tau2 = PRIOR_SD_MM * PRIOR_SD_MM;
    let shrunk: [f64; 3] = std::array::from_fn(|j| c[j] * tau2 / (tau2 + se[j] * se[j]));
    SlideFit {
        slide_mm: if reason.is_none() {
            (shrunk[0], shrunk[1], shrunk[2])
        } else {
            (0.0, 0.0, 0.0)
        },
        estimate_mm: (c[0], c[1], c[2]),
        se_mm: (se[0], se[1], se[2]),
        frames: (frames.len(), flexed),
        held_out_gain: held_out.unwrap_or(0.0),
        determined: reason.is_none(),
        reason,
    }
}

/// The sum of frames' contributions.
fn sum(normals: &[Normal]) -> Normal {
    let mut s = Normal::default();
    for n in normals {
        s.ss += n.ss;
        for i in 0..3 {
            s.b[i] += n.b[i];
            for j in 0..3 {
                s.n[i][j] += n.n[i][j];
            }
        }
    }
    s
}

/// The step `δc` of the pooled problem at `c`: `(N + λ I) δc = −b − λ c`, with `λ` the
/// prior's weight (a marker residual's sd of 1 mm against the prior sd).
fn solve(s: &Normal, c: &[f64; 3]) -> Option<[f64; 3]> {
    let lambda = 1.0 / (PRIOR_SD_MM * PRIOR_SD_MM);
    let mut n = s.n;
    for (i, row) in n.iter_mut().enumerate() {
        row[i] += lambda;
    }
    let m = DMat3::from_cols_array_2d(&n);
    let det = m.determinant();
    if !(det.is_finite() && det.abs() > 1e-300) {
        return None;
    }
    let rhs = DVec3::new(
        -s.b[0] - lambda * c[0],
        -s.b[1] - lambda * c[1],
        -s.b[2] - lambda * c[2],
    );
    let x = m.inverse() * rhs;
    x.is_finite().then(|| x.to_array())
}

/// One frame's contribution: its residual `r` (model − observed, all markers) and the
/// slide's columns `A = (1 − cos θ_base) R_digit` per marker, both with the angles'
/// Jacobian `J` projected out (`P = I − J (JᵀJ)⁻¹ Jᵀ`), weighed by a Cauchy weight of the
/// frame's rms residual.
fn frame_normal(chain: &DigitChain, f: &Frame) -> Normal {
    let a = f.angles;
    let m = f.points.len();
    let mut r = Vec::with_capacity(3 * m);
    let mut jac = vec![[0.0; 3]; 3 * m];
    let h = 1e-6;
    let at = |x: [f64; 3]| {
        let mut b = DigitAngles::coupled(x[0], x[1], x[2], chain.coupling());
        b.mid_abd = a.mid_abd;
        b
    };
    let x = [a.abd, a.flex[0], a.flex[1]];
    for (k, (p, t)) in f.points.iter().enumerate() {
        let q = p.position(chain, &a);
        r.extend_from_slice(&(q - *t).to_array());
        for j in 0..3 {
            let (mut hi, mut lo) = (x, x);
            hi[j] += h;
            lo[j] -= h;
            let col = (p.position(chain, &at(hi)) - p.position(chain, &at(lo))) / (2.0 * h);
            for (i, v) in col.to_array().into_iter().enumerate() {
                jac[3 * k + i][j] = v;
            }
        }
    }
    let ss: f64 = r.iter().map(|v| v * v).sum();
    let rms = (ss / m.max(1) as f64).sqrt();
    let w = 1.0 / (1.0 + (rms / CAUCHY_MM).powi(2));
    // (JᵀJ)⁻¹ with a little damping (a marker set that leaves an angle open).
    let mut jtj = [[0.0; 3]; 3];
    for row in &jac {
        for i in 0..3 {
            for j in 0..3 {
                jtj[i][j] += row[i] * row[j];
            }
        }
    }
    for (i, row) in jtj.iter_mut().enumerate() {
        row[i] += 1e-6;
    }
    let inv = DMat3::from_cols_array_2d(&jtj).inverse();
    let project = |y: &[f64]| -> Vec<f64> {
        let mut jty = DVec3::ZERO;
        for (row, v) in jac.iter().zip(y) {
            jty += DVec3::from_array(*row) * *v;
        }
        let z = inv * jty;
        jac.iter()
            .zip(y)
            .map(|(row, v)| v - DVec3::from_array(*row).dot(z))
            .collect()
    };
    let [u0, w0, n0] = chain.frame();
    let s = 1.0 - a.flex[0].cos();
    let cols: [Vec<f64>; 3] = std::array::from_fn(|j| {
        let axis = [u0, w0, n0][j] * s;
        let y: Vec<f64> = (0..m).flat_map(|_| axis.to_array()).collect();
        project(&y)
    });
    let pr = project(&r);
    let mut out = Normal {
        ss: w * pr.iter().map(|v| v * v).sum::<f64>(),
        ..Normal::default()
    };
    for i in 0..3 {
        out.b[i] = w * cols[i].iter().zip(&pr).map(|(x, y)| x * y).sum::<f64>();
        for j in 0..3 {
            out.n[i][j] = w * cols[i]
                .iter()
                .zip(&cols[j])
                .map(|(x, y)| x * y)
                .sum::<f64>();
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use handpose_kinematics::Side;

    /// Frames of the middle finger moved by `v` (its tip and a first-link marker), flexed
    /// through 20–90° at the base, fitted with the rigid chain.
    fn frames(v: (f64, f64, f64)) -> (HandModel, Vec<Frame>) {
        let model = HandModel::average(Side::Right);
        let d = Digit::Middle;
        let mut g = *model.digits.get(d);
        g.base_slide_mm = v;
        let truth = DigitChain::new(d, &g, 1.0, 1.0).unwrap();
        let rigid = DigitChain::new(d, model.digits.get(d), 1.0, 1.0).unwrap();
        let link = ChainPoint::Link(0, 25.0, 8.0);
        let out = (0..400)
            .map(|k| {
                let t = k as f64 / 400.0;
                let a = DigitAngles::coupled(
                    0.05 * (7.0 * t).sin(),
                    (20.0 + 70.0 * (0.5 - 0.5 * (23.0 * t).cos())).to_radians(),
                    (10.0 + 60.0 * t).to_radians(),
                    truth.coupling(),
                );
                let points = vec![
                    (link, link.position(&truth, &a)),
                    (ChainPoint::Tip, truth.tip_marker(&a)),
                ];
                let angles = fit_posture(&rigid, &points, &a);
                Frame { points, angles }
            })
            .collect();
        (model, out)
    }

    #[test]
    fn the_slide_of_a_sliding_finger_is_found_and_a_rigid_one_is_not_given_one() {
        let v = (-6.0, 1.0, -5.0);
        let (model, f) = frames(v);
        let fit = fit_digit(&model, Digit::Middle, f, 0.05);
        assert!(fit.determined, "{fit:?}");
        let got = fit.slide_mm;
        for (x, y) in [(got.0, v.0), (got.1, v.1), (got.2, v.2)] {
            assert!((x - y).abs() < 0.3, "{fit:?}");
        }
        assert!(fit.held_out_gain > 0.9, "{fit:?}");
        let (model, f) = frames((0.0, 0.0, 0.0));
        let fit = fit_digit(&model, Digit::Middle, f, 0.05);
        let (a, w, n) = fit.estimate_mm;
        assert!((a * a + w * w + n * n).sqrt() < 0.1, "{fit:?}");
        assert!(!fit.determined, "nothing to explain: {fit:?}");
        assert_eq!(fit.slide_mm, (0.0, 0.0, 0.0));
    }
}
