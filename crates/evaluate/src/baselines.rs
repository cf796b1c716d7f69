//! The simple predictors a model-based tracker must beat, on the same corrupted data.
//!
//! Causal (they see only the frames up to the one predicted; what `track` competes with):
//!
//! * [`Causal::HoldHand`]: the marker held where it was last seen in the back-of-hand frame.
//! * [`Causal::DampedVelocity`]: its last hand-frame velocity (last two seen frames),
//!   decaying with [`BaselineParams::velocity_time_constant_s`].
//! * [`Causal::Ridge`]: a per-subject linear model — ridge regression of the hidden marker's
//!   hand-frame position on the hand-frame positions of the finger markers seen in the
//!   predicted frame, fit on the frames before the gap in which every finger marker was seen
//!   (in the spirit of Gløersen & Federolf 2016's PCA gap filling).
//! * [`Causal::RidgeVelocity`]: the two blended, the damped velocity's weight
//!   `exp(−t / blend_time_constant_s)` at `t` seconds into the gap.
//!
//! Two-sided (they see the whole file; what `--offline` filling competes with):
//!
//! * [`Offline::LinearWorld`]: linear interpolation in the world between the frames either
//!   side of the gap.
//! * [`Offline::SplineWorld`]: a natural cubic spline in the world through up to
//!   [`BaselineParams::knots`] seen frames either side.
//! * [`Offline::PchipHand`]: PCHIP in the back-of-hand frame through the same frames.
//! * [`Offline::RidgePchip`]: ridge regression on the whole file (as above, every frame in
//!   which all finger markers were seen) plus its residual at the knots interpolated across
//!   the gap by PCHIP.
//!
//! Every baseline reads the true labels (an unlabeled run's identification is not theirs to
//! make); a baseline that cannot predict a frame (no earlier sighting, too few rows for a
//! fit) falls back to the hold or to PCHIP, so every hidden frame gets a prediction.

use std::collections::HashMap;

use handpose_kinematics::glam::DVec3;
use serde::Serialize;

use crate::frame::HandFrames;
use crate::inject::Gap;
use crate::interp::{NaturalSpline, Pchip};
use crate::ridge::{Gram, RidgeFit};

/// Parameters of the baselines.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BaselineParams {
    /// Time constant of the decay of the damped velocity, s.
    pub velocity_time_constant_s: f64,
    /// Time constant of the damped velocity's weight in the blend, s.
    pub blend_time_constant_s: f64,
    /// Ridge penalty per training row on the centred normal equations, mm².
    pub ridge_mm2: f64,
    /// A ridge fit needs `3 · inputs + min_extra_rows` training rows.
    pub min_extra_rows: usize,
    /// Seen frames used each side of a gap by the two-sided interpolants.
    pub knots: usize,
}

impl Default for BaselineParams {
    fn default() -> Self {
        BaselineParams {
            velocity_time_constant_s: 0.1,
            blend_time_constant_s: 0.1,
            ridge_mm2: 1.0,
            min_extra_rows: 20,
            knots: 5,
        }
    }
}

/// The causal baselines.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Causal {
    /// Held in the back-of-hand frame.
    HoldHand,
    /// Damped constant velocity in the back-of-hand frame.
    DampedVelocity,
    /// Ridge regression on the seen finger markers, fit causally.
    Ridge,
    /// Ridge blended with the damped velocity.
    RidgeVelocity,
}

impl Causal {
    /// All of them, in report order.
    pub const ALL: [Causal; 4] = [
        Causal::HoldHand,
        Causal::DampedVelocity,
        Causal::Ridge,
        Causal::RidgeVelocity,
    ];

    /// The name in reports.
    pub fn name(self) -> &'static str {
        match self {
            Causal::HoldHand => "hold (hand frame)",
            Causal::DampedVelocity => "damped velocity (hand)",
            Causal::Ridge => "ridge, causal",
            Causal::RidgeVelocity => "ridge + damped velocity",
        }
    }
}

/// The two-sided baselines.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Offline {
    /// Linear interpolation in the world.
    LinearWorld,
    /// Natural cubic spline in the world.
    SplineWorld,
    /// PCHIP in the back-of-hand frame.
    PchipHand,
    /// Whole-file ridge regression plus PCHIP of its residual.
    RidgePchip,
}

impl Offline {
    /// All of them, in report order.
    pub const ALL: [Offline; 4] = [
        Offline::LinearWorld,
        Offline::SplineWorld,
        Offline::PchipHand,
        Offline::RidgePchip,
    ];

    /// The name in reports.
    pub fn name(self) -> &'static str {
        match self {
            Offline::LinearWorld => "linear (world)",
            Offline::SplineWorld => "cubic spline (world)",
            Offline::PchipHand => "PCHIP (hand frame)",
            Offline::RidgePchip => "ridge, whole file + PCHIP",
        }
    }
}

/// Predictions per gap, per hidden frame (world, mm).
pub type Predictions = Vec<Vec<Option<DVec3>>>;

/// The baselines over one corrupted recording.
#[derive(Debug, Clone)]
pub struct Baselines<'a> {
    samples: &'a [Vec<Option<DVec3>>],
    frames: HandFrames,
    fingers: Vec<usize>,
    dt: f64,
    params: BaselineParams,
}

impl<'a> Baselines<'a> {
    /// Baselines over `samples[frame][marker]` (the corrupted data, marker-set order) at
    /// `rate_hz`; `palm` are the palm markers (the back-of-hand frame), `fingers` the digit
    /// markers (the regression's inputs and the markers predicted).
    pub fn new(
        samples: &'a [Vec<Option<DVec3>>],
        rate_hz: f64,
        palm: &[usize],
        fingers: &[usize],
        params: BaselineParams,
    ) -> Baselines<'a> {
        Baselines {
            samples,
            frames: HandFrames::from_palm(samples, palm),
            fingers: fingers.to_vec(),
            dt: 1.0 / rate_hz,
            params,
        }
    }

    /// The back-of-hand frames.
    pub fn hand_frames(&self) -> &HandFrames {
        &self.frames
    }

    fn hand(&self, k: usize, m: usize) -> Option<DVec3> {
        self.samples[k][m].map(|p| self.frames.to_hand(k, p))
    }

    /// The regression row of frame `k` (hand-frame coordinates of every finger marker, 0
    /// where not seen) and the mask of the finger markers seen.
    fn row(&self, k: usize) -> (Vec<f64>, u128) {
        let mut x = vec![0.0; 3 * self.fingers.len()];
        let mut mask = 0u128;
        for (c, &m) in self.fingers.iter().enumerate() {
            if let Some(h) = self.hand(k, m) {
                x[3 * c..3 * c + 3].copy_from_slice(&h.to_array());
                mask |= 1 << c;
            }
        }
        (x, mask)
    }

    fn complete(&self, k: usize) -> Option<Vec<f64>> {
        let (x, mask) = self.row(k);
        let all = if self.fingers.len() >= 128 {
            u128::MAX
        } else {
            (1u128 << self.fingers.len()) - 1
        };
        (mask == all && self.frames.own(k).is_some()).then_some(x)
    }

    fn fit(&self, gram: &Gram, target: usize, mask: u128) -> Option<RidgeFit> {
        let inputs: Vec<usize> = (0..self.fingers.len())
            .filter(|&c| c != target && mask & (1 << c) != 0)
            .flat_map(|c| 3 * c..3 * c + 3)
            .collect();
        let outputs = [3 * target, 3 * target + 1, 3 * target + 2];
        gram.fit(
            &inputs,
            &outputs,
            self.params.ridge_mm2,
            inputs.len() + self.params.min_extra_rows,
        )
    }

    /// Ridge predictions (hand frame) of marker `target` (finger index) in `frames`.
    fn ridge(
        &self,
        gram: &Gram,
        target: usize,
        frames: impl Iterator<Item = usize>,
    ) -> Vec<Option<DVec3>> {
        let mut cache: HashMap<u128, Option<RidgeFit>> = HashMap::new();
        frames
            .map(|k| {
                let (x, mask) = self.row(k);
                let mask = mask & !(1 << target);
                let fit = cache
                    .entry(mask)
                    .or_insert_with(|| self.fit(gram, target, mask));
                fit.as_ref().map(|f| {
                    let y = f.predict(&x);
                    DVec3::new(y[0], y[1], y[2])
                })
            })
            .collect()
    }

    fn finger(&self, marker: usize) -> Option<usize> {
        self.fingers.iter().position(|&m| m == marker)
    }

    /// The last seen frame before `start` and the seen frame before it, if any.
    fn history(&self, marker: usize, start: usize) -> Option<(usize, Option<usize>)> {
        let last = (0..start).rev().find(|&k| self.hand(k, marker).is_some())?;
        let prev = last
            .checked_sub(1)
            .filter(|&k| self.hand(k, marker).is_some());
        Some((last, prev))
    }

    /// Every causal baseline's predictions of `gaps`, in [`Causal::ALL`] order.
    pub fn causal(&self, gaps: &[Gap]) -> Vec<(Causal, Predictions)> {
        // The Gram matrix of the complete frames before each gap's start.
        let mut order: Vec<usize> = (0..gaps.len()).collect();
        order.sort_by_key(|&g| gaps[g].start);
        let mut grams = vec![Gram::new(3 * self.fingers.len()); gaps.len()];
        let mut gram = Gram::new(3 * self.fingers.len());
        let mut next = 0;
        for k in 0..self.samples.len() {
            while next < order.len() && gaps[order[next]].start == k {
                grams[order[next]] = gram.clone();
                next += 1;
            }
            if let Some(x) = self.complete(k) {
                gram.add(&x);
            }
        }
        let d = (-self.dt / self.params.velocity_time_constant_s).exp();
        let mut out: Vec<(Causal, Predictions)> =
            Causal::ALL.iter().map(|&c| (c, Vec::new())).collect();
        for (g, gap) in gaps.iter().enumerate() {
            let Some((last, prev)) = self.history(gap.marker, gap.start) else {
                for o in &mut out {
                    o.1.push(vec![None; gap.len]);
                }
                continue;
            };
            let h_last = self.hand(last, gap.marker).unwrap_or_default();
            let v = prev
                .and_then(|p| self.hand(p, gap.marker))
                .map_or(DVec3::ZERO, |h| h_last - h);
            let ridge = match self.finger(gap.marker) {
                Some(t) => self.ridge(&grams[g], t, gap.frames()),
                None => vec![None; gap.len],
            };
            let mut preds: [Vec<Option<DVec3>>; 4] = Default::default();
            for (j, k) in gap.frames().enumerate() {
                let steps = (k - last) as f64;
                let hold = h_last;
                let dv = h_last + v * (d * (1.0 - d.powf(steps)) / (1.0 - d));
                let r = ridge[j].unwrap_or(hold);
                let w = (-steps * self.dt / self.params.blend_time_constant_s).exp();
                let blend = match ridge[j] {
                    Some(r) => dv * w + r * (1.0 - w),
                    None => dv,
                };
                for (p, h) in preds.iter_mut().zip([hold, dv, r, blend]) {
                    p.push(Some(self.frames.to_world(k, h)));
                }
            }
            for (o, p) in out.iter_mut().zip(preds) {
                o.1.push(p);
            }
        }
        out
    }

    /// The seen frames next to a gap: up to [`BaselineParams::knots`] contiguous seen frames
    /// before it and after it.
    fn knots(&self, gap: &Gap) -> (Vec<usize>, Vec<usize>) {
        let seen = |k: usize| self.samples[k][gap.marker].is_some();
        let w = self.params.knots.max(1);
        let mut left: Vec<usize> = (0..gap.start)
            .rev()
            .take(w)
            .take_while(|&k| seen(k))
            .collect();
        left.reverse();
        let right: Vec<usize> = (gap.start + gap.len..self.samples.len())
            .take(w)
            .take_while(|&k| seen(k))
            .collect();
        (left, right)
    }

    /// Every two-sided baseline's predictions of `gaps`, in [`Offline::ALL`] order.
    pub fn offline(&self, gaps: &[Gap]) -> Vec<(Offline, Predictions)> {
        let mut gram = Gram::new(3 * self.fingers.len());
        for k in 0..self.samples.len() {
            if let Some(x) = self.complete(k) {
                gram.add(&x);
            }
        }
        let mut out: Vec<(Offline, Predictions)> =
            Offline::ALL.iter().map(|&c| (c, Vec::new())).collect();
        for gap in gaps {
            let (left, right) = self.knots(gap);
            let knots: Vec<usize> = left.iter().chain(&right).copied().collect();
            if knots.is_empty() {
                for o in &mut out {
                    o.1.push(vec![None; gap.len]);
                }
                continue;
            }
            let ts: Vec<f64> = knots.iter().map(|&k| k as f64).collect();
            let world: Vec<DVec3> = knots
                .iter()
                .map(|&k| self.samples[k][gap.marker].unwrap_or_default())
                .collect();
            let hand: Vec<DVec3> = knots
                .iter()
                .map(|&k| self.hand(k, gap.marker).unwrap_or_default())
                .collect();
            let ends = [left.last(), right.first()];
            let spline = Interp3::new(&ts, &world, NaturalSpline::new, NaturalSpline::eval);
            let pchip = Interp3::new(&ts, &hand, Pchip::new, Pchip::eval);
            // Whole-file ridge at the knots and in the gap, and PCHIP of its residual.
            let ridge = self.finger(gap.marker).and_then(|t| {
                let at_knots: Option<Vec<DVec3>> = self
                    .ridge(&gram, t, knots.iter().copied())
                    .into_iter()
                    .collect();
                let in_gap: Option<Vec<DVec3>> =
                    self.ridge(&gram, t, gap.frames()).into_iter().collect();
                let residual: Vec<DVec3> =
                    hand.iter().zip(at_knots?).map(|(h, r)| *h - r).collect();
                Some((
                    in_gap?,
                    Interp3::new(&ts, &residual, Pchip::new, Pchip::eval),
                ))
            });
            let mut preds: [Vec<Option<DVec3>>; 4] = Default::default();
            for (j, k) in gap.frames().enumerate() {
                let t = k as f64;
                let linear = match ends {
                    [Some(&a), Some(&b)] => {
                        let (pa, pb) = (
                            self.samples[a][gap.marker].unwrap_or_default(),
                            self.samples[b][gap.marker].unwrap_or_default(),
                        );
                        pa + (pb - pa) * ((t - a as f64) / (b - a) as f64)
                    }
                    [Some(&a), None] | [None, Some(&a)] => {
                        self.samples[a][gap.marker].unwrap_or_default()
                    }
                    [None, None] => unreachable!("knots is not empty"),
                };
                let p_hand = pchip.eval(t);
                let rp = ridge.as_ref().map_or(p_hand, |(r, res)| r[j] + res.eval(t));
                preds[0].push(Some(linear));
                preds[1].push(Some(spline.eval(t)));
                preds[2].push(Some(self.frames.to_world(k, p_hand)));
                preds[3].push(Some(self.frames.to_world(k, rp)));
            }
            for (o, p) in out.iter_mut().zip(preds) {
                o.1.push(p);
            }
        }
        out
    }
}

/// A one-dimensional interpolant per coordinate.
struct Interp3<I> {
    axes: [I; 3],
    eval: fn(&I, f64) -> f64,
}

impl<I> Interp3<I> {
    /// Knot abscissae are distinct frame numbers, so construction cannot fail.
    fn new(
        ts: &[f64],
        ps: &[DVec3],
        make: fn(&[f64], &[f64]) -> Option<I>,
        eval: fn(&I, f64) -> f64,
    ) -> Interp3<I> {
        let axis = |a: usize| {
            let ys: Vec<f64> = ps.iter().map(|p| p[a]).collect();
            make(ts, &ys).expect("knots at distinct increasing frames")
        };
        Interp3 {
            axes: [axis(0), axis(1), axis(2)],
            eval,
        }
    }

    fn eval(&self, t: f64) -> DVec3 {
        DVec3::new(
            (self.eval)(&self.axes[0], t),
            (self.eval)(&self.axes[1], t),
            (self.eval)(&self.axes[2], t),
        )
    }
}
