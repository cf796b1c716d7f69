//! A digit's phalanx lengths: the scale observed from the tip-to-link-marker distance, its
//! standard error over blocks of frames, and the prior it is combined with.

use handpose_kinematics::glam::DVec3;
use handpose_kinematics::{Digit, DigitChain, HandModel};

use super::{BLOCKS, LENGTH_TOLERANCE, MIN_PLACEMENT_FRAMES, START_FRAMES};
use crate::functional::{self, ChainFit, DigitObs};

pub(super) fn spread_reason(rel: f64) -> String {
    format!(
        "the data pin the phalanges only to ±{:.1} % (twice the standard error over {BLOCKS} blocks of frames; need ±{:.0} %): combined with the average hand's at the hand's scale (sd {:.0} %) by their precisions",
        200.0 * rel,
        100.0 * LENGTH_TOLERANCE,
        100.0 * PRIOR_DIGIT_SD
    )
}

/// Standard deviation of a digit's phalanx scale about the hand's (the prior; adult hands,
/// as `handpose_synth::REALISTIC_SD_DIGIT`).
pub const PRIOR_DIGIT_SD: f64 = 0.03;

/// The observed scale `observed` (relative standard error `rel`) combined with the prior
/// `hand` (relative sd [`PRIOR_DIGIT_SD`]) by their precisions.
pub(super) fn posterior(observed: f64, rel: f64, hand: f64) -> f64 {
    if !rel.is_finite() {
        return hand;
    }
    let wo = 1.0 / rel.max(1e-6).powi(2);
    let wp = 1.0 / PRIOR_DIGIT_SD.powi(2);
    (wo * observed + wp * hand) / (wo + wp)
}

/// Quantile of a finger's tip-to-link-marker distance taken as the chain's reach when its
/// middle joint moves.
const REACH_QUANTILE: f64 = 0.9;
/// Quantile of that distance taken as the straight digit's when the middle joint barely
/// moves.
const OPEN_QUANTILE: f64 = 0.8;
/// The middle joint moves when the tip-to-link-marker distance's 5–95 % range, relative to
/// its 95 % quantile, exceeds this fraction of the relative change of that distance over
/// the template chain's whole middle-joint range. Measured: synthetic grasps 0.46–0.84
/// (the little finger lowest), the real glove recording 0.02–0.31.
const MIDDLE_MOVES_FRACTION: f64 = 0.4;

/// Whether a finger's middle joint moves over the sequence (see [`MIDDLE_MOVES_FRACTION`]).
pub(super) fn middle_moves(
    d: Digit,
    template: &handpose_kinematics::DigitGeometry,
    obs: &DigitObs,
    marker: (usize, f64, f64),
) -> bool {
    let Ok(c) = DigitChain::new(d, template, 1.0, 1.0) else {
        return false;
    };
    let (link, fraction, dorsal) = marker;
    let at = |mid: f64| {
        let a = handpose_kinematics::DigitAngles::coupled(0.0, 0.0, mid, c.coupling());
        let q = c.link_point(&a, link, fraction * c.links()[link.min(2)], dorsal);
        (c.tip_marker(&a) - q).length()
    };
    let (lo, hi) = (c.limits().mid.min, c.limits().mid.max);
    let (mut dmin, mut dmax) = (f64::INFINITY, 0.0f64);
    for k in 0..=REACH_STEPS {
        let v = at(lo + (hi - lo) * k as f64 / REACH_STEPS as f64);
        dmin = dmin.min(v);
        dmax = dmax.max(v);
    }
    let expected = (dmax - dmin) / dmax;
    let mut dist: Vec<f64> = obs
        .tip
        .iter()
        .zip(&obs.link)
        .filter_map(|(t, l)| Some(((*t)? - (*l)?).length()))
        .collect();
    let p5 = quantile(&mut dist, 0.05);
    let p95 = quantile(&mut dist, 0.95);
    p95 - p5 > MIDDLE_MOVES_FRACTION * expected * p95
}

/// Steps over the middle joint's range when searching the chain's reach.
const REACH_STEPS: usize = 200;

/// The quantile `q` of `v` (sorted in place); NaN when empty.
fn quantile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// A finger's phalanx scale (relative to `template`) from the observed tip-to-link-marker
/// distance of the open hand ([`OPEN_QUANTILE`] over the frames with both markers): the
/// scale at which the template chain with its middle joint straight, the link marker at
/// `marker` (link, fraction of the link, dorsal mm), puts the two markers that far apart.
/// Also the relative standard error of that scale: the spread of the quantile over
/// [`BLOCKS`] contiguous blocks of the frames over √[`BLOCKS`]. `None` without frames.
pub(super) fn observed_phalanx_scale(
    d: Digit,
    template: &handpose_kinematics::DigitGeometry,
    obs: &DigitObs,
    marker: (usize, f64, f64),
    moves: bool,
) -> Option<(f64, f64)> {
    let dist: Vec<f64> = obs
        .tip
        .iter()
        .zip(&obs.link)
        .filter_map(|(t, l)| Some(((*t)? - (*l)?).length()))
        .collect();
    if dist.len() < BLOCKS * MIN_PLACEMENT_FRAMES {
        return None;
    }
    // The chain's largest tip-to-link-marker distance over the middle joint's range (a
    // dorsal tip marker moves away from the link marker over the first degrees of flexion).
    //
    // Two cases ([`middle_moves`]): the middle joint moves through its range (`moves`: the
    // upper end of the distances, [`REACH_QUANTILE`], is the chain's reach), or it barely
    // moves and its angle is not observed (as on the real glove recording): the open
    // hand's distance, [`OPEN_QUANTILE`], is then the straight digit's (the zero posture).
    let q_used = if moves { REACH_QUANTILE } else { OPEN_QUANTILE };
    let model_distance = |s: f64| -> Option<f64> {
        let c = DigitChain::new(d, template, 1.0, s).ok()?;
        let (link, fraction, dorsal) = marker;
        let (lo, hi) = (c.limits().mid.min, c.limits().mid.max);
        if !moves {
            let a = handpose_kinematics::DigitAngles::default();
            let q = c.link_point(&a, link, fraction * c.links()[link.min(2)], dorsal);
            return Some((c.tip_marker(&a) - q).length());
        }
        let mut best: f64 = 0.0;
        for k in 0..=REACH_STEPS {
            let mid = lo + (hi - lo) * k as f64 / REACH_STEPS as f64;
            let a = handpose_kinematics::DigitAngles::coupled(0.0, 0.0, mid, c.coupling());
            let q = c.link_point(&a, link, fraction * c.links()[link.min(2)], dorsal);
            best = best.max((c.tip_marker(&a) - q).length());
        }
        Some(best)
    };
    let scale_for = |target: f64| -> Option<f64> {
        // The distance grows with the scale (the dorsal offsets do not scale): bisection.
        let (mut lo, mut hi) = (0.5, 2.0);
        for _ in 0..50 {
            let mid = 0.5 * (lo + hi);
            if model_distance(mid)? < target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Some(0.5 * (lo + hi))
    };
    let s = scale_for(quantile(&mut dist.clone(), q_used))?;
    let n = dist.len();
    let blocks: Vec<f64> = (0..BLOCKS)
        .filter_map(|b| {
            let mut part = dist[b * n / BLOCKS..(b + 1) * n / BLOCKS].to_vec();
            scale_for(quantile(&mut part, q_used))
        })
        .collect();
    let k = blocks.len() as f64;
    let mean = blocks.iter().sum::<f64>() / k;
    let var = blocks.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (k - 1.0);
    Some((s, (var / k).sqrt() / mean))
}

/// The summed length of a digit's phalanges (segment 2) in a fit, mm.
pub(super) fn phalanx_sum(f: &ChainFit, d: Digit) -> f64 {
    if d.is_thumb() {
        f.links[1] + f.links[2]
    } else {
        f.links.iter().sum()
    }
}

/// The same in the start model at its scales, mm.
pub(super) fn phalanx_sum_model(model: &HandModel, d: Digit) -> f64 {
    model.segment_lengths_mm(d).1
}

/// The fit with its phalanges (and the markers' places along them) scaled to sum `target` mm.
pub(super) fn rescaled(f: &ChainFit, d: Digit, target: f64) -> ChainFit {
    let k = target / phalanx_sum(f, d).max(1e-9);
    let first = if d.is_thumb() { 1.0 } else { k };
    let mut g = *f;
    g.links = [f.links[0] * first, f.links[1] * k, f.links[2] * k];
    g.tip.0 *= k;
    g.marker.1 *= if g.marker.0 == 0 { first } else { k };
    g
}

/// Relative standard error of the phalanges' summed length: the fit, from `fit`, on each
/// of [`BLOCKS`] contiguous blocks of the frames; the spread of the sums over √[`BLOCKS`]
/// and their mean. Infinite when a block fails.
pub(super) fn block_spread(
    d: Digit,
    template: &handpose_kinematics::DigitGeometry,
    fit: &ChainFit,
    obs: &DigitObs,
    opts: functional::FitOptions,
) -> f64 {
    let n = obs.tip.len();
    let mut sums = Vec::with_capacity(BLOCKS);
    for b in 0..BLOCKS {
        let (lo, hi) = (b * n / BLOCKS, (b + 1) * n / BLOCKS);
        let keep = |v: &Vec<Option<DVec3>>| -> Vec<Option<DVec3>> {
            v.iter()
                .enumerate()
                .map(|(k, p)| if (lo..hi).contains(&k) { *p } else { None })
                .collect()
        };
        let part = DigitObs {
            tip: keep(&obs.tip),
            link: keep(&obs.link),
        };
        let o = functional::FitOptions {
            max_frames: START_FRAMES,
            ..opts
        };
        match functional::fit_chain(d, template, fit, &part, MIN_PLACEMENT_FRAMES, o) {
            Some(rep) => sums.push(phalanx_sum(&rep.fit, d)),
            None => return f64::INFINITY,
        }
    }
    let k = sums.len() as f64;
    let mean = sums.iter().sum::<f64>() / k;
    let var = sums.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (k - 1.0);
    (var / k).sqrt() / mean
}
