//! The model-based member ([`Method::ModelChain`](crate::Method::ModelChain)): the gap's
//! digit as the calibrated model's chain, its angles fitted at the frames either side of
//! the gap to all of its markers and, during the gap, to its markers still seen; what those
//! do not pin (e.g. a finger's middle flexion while only its phalanx marker is seen) follows
//! PCHIP of the angles through the two sides; the hidden marker is placed by forward
//! kinematics. Each marker's residual (observed − model) at the two ends, in the frame of
//! the link it is on, is carried across as the regressions' are (the Ornstein–Uhlenbeck
//! bridge): the hidden marker's is added to its fill, the seen markers' taken from them
//! before the angles are fitted to them (so the fit at the ends is the knots' fit).

use std::ops::Range;

use handpose_kinematics::glam::{DMat3, DVec3};
use handpose_kinematics::{DigitAngles, DigitChain, WristPose, fit_rigid};

use super::Filler;
use super::regress::Correction;
use crate::interp::pchip3;
use crate::model::FillModel;
use crate::rows::HandRows;

/// A marker's residual at the last knot before a gap and the first after (`None`: not seen).
type EndResiduals = [Option<DVec3>; 2];

/// Gauss–Newton steps of one frame's fit, at most.
const STEPS: usize = 8;
/// A fit stops when its step is shorter than this, rad.
const TOLERANCE: f64 = 1e-5;
/// The step of the finite-difference Jacobian, rad.
const H: f64 = 1e-6;
/// The knots' fits are held toward the previous knot's angles this much (mm² per rad²):
/// only what the markers leave undetermined.
const KNOT_PRIOR: f64 = 1e-2;
/// The angles stay this far within the chain's limits, rad (the markers may ask a little
/// beyond them: the model is not the hand).
const MARGIN: f64 = 0.35;
/// The longest Gauss–Newton step, rad.
const MAX_STEP: f64 = 0.3;

/// The pose of the model's palm frame in the back-of-hand frame of `rows`: the rigid fit of
/// the model's palm markers to their mean back-of-hand position over the frames where all
/// of them are observed.
pub(super) fn palm_in_hand(rows: &HandRows<'_>, model: &FillModel) -> Option<WristPose> {
    let palm = model.palm_markers();
    if palm.len() < 3 {
        return None;
    }
    let mut sum = vec![DVec3::ZERO; palm.len()];
    let mut n = 0usize;
    for k in 0..rows.len() {
        let Some(h) = palm
            .iter()
            .map(|&m| rows.hand(k, m))
            .collect::<Option<Vec<DVec3>>>()
        else {
            continue;
        };
        for (s, h) in sum.iter_mut().zip(h) {
            *s += h;
        }
        n += 1;
    }
    if n == 0 {
        return None;
    }
    let world: Vec<DVec3> = sum.iter().map(|s| *s / n as f64).collect();
    let local: Vec<DVec3> = palm
        .iter()
        .map(|&m| model.palm_position(m))
        .collect::<Option<_>>()?;
    fit_rigid(&local, &world, None).ok().map(|f| f.pose)
}

/// The angles (abduction, base flexion, middle flexion) of `x`, the last joint coupled.
fn angles(x: DVec3, coupling: f64) -> DigitAngles {
    DigitAngles::coupled(x.x, x.y, x.z, coupling)
}

/// The angles of digit markers `obs` (marker, palm-frame position) by Gauss–Newton from
/// `prior`, held toward it with weight `w` (mm² per rad²) and within `reach` of it (rad,
/// each angle).
fn fit(
    model: &FillModel,
    chain: &DigitChain,
    obs: &[(usize, DVec3)],
    prior: DVec3,
    w: f64,
    reach: f64,
) -> DVec3 {
    let coupling = chain.coupling();
    let l = chain.limits();
    let lo = (DVec3::new(l.abd.min, l.base.min, l.mid.min) - DVec3::splat(MARGIN))
        .max(prior - DVec3::splat(reach));
    let hi = (DVec3::new(l.abd.max, l.base.max, l.mid.max) + DVec3::splat(MARGIN))
        .min(prior + DVec3::splat(reach));
    let mut x = prior.clamp(lo, hi);
    for _ in 0..STEPS {
        let mut jtj = DMat3::from_diagonal(DVec3::splat(w));
        let mut g = (x - prior) * w;
        for &(m, p) in obs {
            let Some(f0) = model.marker(m, &angles(x, coupling)) else {
                continue;
            };
            let col = |e: DVec3| {
                model
                    .marker(m, &angles(x + e * H, coupling))
                    .map_or(DVec3::ZERO, |f| (f - f0) / H)
            };
            let j = DMat3::from_cols(col(DVec3::X), col(DVec3::Y), col(DVec3::Z));
            let jt = j.transpose();
            jtj += jt * j;
            g += jt * (f0 - p);
        }
        if jtj.determinant().abs() < 1e-18 {
            break;
        }
        let mut step = -(jtj.inverse() * g);
        if !step.is_finite() {
            break;
        }
        if step.length() > MAX_STEP {
            step *= MAX_STEP / step.length();
        }
        let before = x;
        x = (x + step).clamp(lo, hi);
        let step = x - before;
        if step.length() < TOLERANCE {
            break;
        }
    }
    x
}

impl Filler<'_> {
    /// `observed` (hand frame) less marker `m`'s model position for angles `a`, in the
    /// frame of `m`'s link.
    fn local_residual(
        &self,
        model: &FillModel,
        palm: &WristPose,
        m: usize,
        a: &DigitAngles,
        observed: DVec3,
    ) -> Option<DVec3> {
        let (p, f) = model.marker_frame(m, a)?;
        Some(f.transpose() * (palm.to_palm(observed) - p))
    }

    /// The angles of `marker`'s digit fitted at each of `knots` to the digit's markers
    /// (`marker` and `others`, (column, marker)), and per marker (`marker` first) its
    /// residual (observed − model, in the frame of its link) at `knots[ends.0]` and
    /// `knots[ends.1]` (the last knot before the gap and the first after).
    fn knot_fits(
        &self,
        model: &FillModel,
        palm: &WristPose,
        marker: usize,
        others: &[(usize, usize)],
        knots: &[usize],
        ends_at: (usize, usize),
    ) -> Option<(Vec<DVec3>, Vec<EndResiduals>)> {
        let d = model.digit_of(marker)?;
        let chain = model.chain(d);
        let coupling = chain.coupling();
        let rest = chain.rest();
        let mut x = DVec3::new(rest.abd, rest.flex[0], rest.flex[1]);
        let mut at_knots = Vec::with_capacity(knots.len());
        let mut ends = vec![[None; 2]; others.len() + 1];
        for (i, &k) in knots.iter().enumerate() {
            let own = self.rows.hand(k, marker)?;
            let mut obs: Vec<(usize, DVec3)> = others
                .iter()
                .filter_map(|&(c, m)| Some((m, palm.to_palm(self.rows.input(k, c)?))))
                .collect();
            obs.push((marker, palm.to_palm(own)));
            x = fit(model, chain, &obs, x, KNOT_PRIOR, f64::INFINITY);
            at_knots.push(x);
            let side = match i {
                i if i == ends_at.0 => 0,
                i if i == ends_at.1 => 1,
                _ => continue,
            };
            let local =
                |m: usize, o: DVec3| self.local_residual(model, palm, m, &angles(x, coupling), o);
            ends[0][side] = Some(local(marker, own)?);
            for (j, &(c, m)) in others.iter().enumerate() {
                ends[j + 1][side] = self.rows.input(k, c).and_then(|o| local(m, o));
            }
        }
        Some((at_knots, ends))
    }

    /// The model-based prediction of `marker` over `hidden` (see the module), in the world;
    /// `None` without a model, for a palm marker, or without a seen frame either side.
    /// `pattern[j]`: the digit markers the `j`-th hidden frame may use.
    pub(super) fn model_chain(
        &self,
        marker: usize,
        hidden: &Range<usize>,
        pattern: &[u128],
    ) -> Option<Vec<DVec3>> {
        let (model, palm) = self.model.as_ref()?;
        let d = model.digit_of(marker)?;
        let chain = model.chain(d);
        let coupling = chain.coupling();
        let fingers = self.rows.fingers();
        let others: Vec<(usize, usize)> = (0..fingers.len())
            .filter(|&c| fingers[c] != marker && model.digit_of(fingers[c]) == Some(d))
            .map(|c| (c, fingers[c]))
            .collect();
        // The knots: those with every marker of the digit seen (the angles pinned).
        let (left, right) = self.knots(marker, hidden);
        let all = others.iter().fold(0u128, |b, &(c, _)| b | 1 << c);
        let full = |k: &usize| self.rows.mask(*k) & all == all;
        let left: Vec<usize> = {
            let mut l: Vec<usize> = left.iter().rev().copied().take_while(full).collect();
            l.reverse();
            l
        };
        let right: Vec<usize> = right.iter().copied().take_while(full).collect();
        if left.is_empty() || right.is_empty() {
            return None;
        }
        // The digit's other markers seen at `k` (and allowed by `allow`), in the palm frame,
        // less `less(j)` (hand frame) for the `j`-th of them.
        let seen_less =
            |k: usize, allow: u128, less: &dyn Fn(usize) -> DVec3| -> Vec<(usize, DVec3)> {
                others
                    .iter()
                    .enumerate()
                    .filter(|(_, (c, _))| allow >> c & 1 == 1)
                    .filter_map(|(j, &(c, m))| {
                        Some((m, palm.to_palm(self.rows.input(k, c)? - less(j))))
                    })
                    .collect()
            };
        let knots: Vec<usize> = left.iter().chain(&right).copied().collect();
        let (a, b) = (left.len() - 1, left.len());
        let (at_knots, ends) = self.knot_fits(model, palm, marker, &others, &knots, (a, b))?;
        let tau = self.end_decay_frames();
        let bridge = |e: [Option<DVec3>; 2]| match e {
            [Some(ra), Some(rb)] => Correction::Linear((knots[a], ra), (knots[b], rb), tau),
            [Some(r), None] | [None, Some(r)] => Correction::Constant(r),
            [None, None] => Correction::Constant(DVec3::ZERO),
        };
        let end = bridge(ends[0]);
        let carried: Vec<Correction> = ends[1..].iter().map(|&e| bridge(e)).collect();
        let ts: Vec<f64> = knots.iter().map(|&k| k as f64).collect();
        let path = pchip3(&ts, &at_knots)?;
        let frames = self.rows.hand_frames();
        hidden
            .clone()
            .zip(pattern)
            .map(|(k, &allow)| {
                let prior = path.eval(k as f64);
                // The seen markers less their residual carried in their link's frame at
                // the prior's angles.
                let pa = angles(prior, coupling);
                let less = |j: usize| {
                    let m = others[j].1;
                    model
                        .marker_frame(m, &pa)
                        .map_or(DVec3::ZERO, |(_, f)| palm.rotation * (f * carried[j].at(k)))
                };
                let obs = seen_less(k, allow, &less);
                let x = if obs.is_empty() {
                    prior
                } else {
                    fit(
                        model,
                        chain,
                        &obs,
                        prior,
                        self.params.model_prior,
                        self.params.model_reach,
                    )
                };
                let (p, f) = model.marker_frame(marker, &angles(x, coupling))?;
                let h = palm.to_world(p + f * end.at(k));
                Some(frames.to_world(k, h))
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use handpose_kinematics::{HandModel, MarkerSet};

    use super::*;
    use crate::params::{FillParams, Method};
    use crate::{digit_numbers, split_markers};

    /// glove13 on the average hand, the palm still, the index flexing and abducting
    /// smoothly, every other digit at rest: `samples[frame][marker]`.
    fn recording(model: &FillModel, set: &MarkerSet, n: usize) -> Vec<Vec<Option<DVec3>>> {
        let index = 1;
        let coupling = model.chain(index).coupling();
        (0..n)
            .map(|k| {
                let t = k as f64 * 0.03;
                let a = DigitAngles::coupled(
                    0.1 * t.sin(),
                    0.5 + 0.4 * (1.3 * t).sin(),
                    0.6 + 0.5 * (0.9 * t).sin(),
                    coupling,
                );
                (0..set.markers.len())
                    .map(|m| {
                        let p = match (model.palm_position(m), model.digit_of(m)) {
                            (Some(p), _) => p,
                            (None, Some(d)) if d == index => model.marker(m, &a)?,
                            (None, Some(d)) => model.marker(m, &model.chain(d).rest())?,
                            (None, None) => return None,
                        };
                        Some(p + DVec3::new(100.0, -50.0, 20.0))
                    })
                    .collect()
            })
            .collect()
    }

    #[test]
    fn a_hidden_tip_follows_the_chain_its_phalanx_marker_turns() {
        let set = MarkerSet::builtin("glove13").unwrap();
        let model = FillModel::new(&HandModel::average_right(), &set).unwrap();
        let truth = recording(&model, &set, 400);
        let tip = set.index_of("index_tip").unwrap();
        let hidden = 200..225;
        let mut s = truth.clone();
        for f in &mut s[hidden.clone()] {
            f[tip] = None;
        }
        let (palm, fingers) = split_markers(&set);
        let params = FillParams {
            model: Some(Arc::new(model)),
            ..FillParams::default()
        };
        let f = Filler::new(&s, 100.0, &palm, &fingers, params).with_digits(&digit_numbers(&set));
        let pattern = vec![u128::MAX; hidden.len()];
        let worst = |m: Method| {
            let p = f.predict(m, tip, hidden.clone(), &pattern).unwrap();
            hidden
                .clone()
                .zip(&p)
                .map(|(k, p)| (*p - truth[k][tip].unwrap()).length())
                .fold(0.0, f64::max)
        };
        let (chain, pchip) = (worst(Method::ModelChain), worst(Method::Pchip));
        assert!(
            chain < 0.3 && chain < pchip / 5.0,
            "model chain {chain} mm, pchip {pchip} mm"
        );
        // Without the model's chains the member predicts nothing.
        let f = Filler::new(&s, 100.0, &palm, &fingers, FillParams::default());
        assert!(
            f.predict(Method::ModelChain, tip, hidden.clone(), &pattern)
                .is_none()
        );
    }
}
