//! The simple predictors a model-based tracker must beat, on the same corrupted data.
//!
//! Causal (they see only the frames up to the one predicted; what `track` competes with):
//!
//! * [`Causal::HoldHand`]: the marker held where it was last seen in the back-of-hand frame.
//! * [`Causal::DampedVelocity`]: its last hand-frame velocity (last two seen frames),
//!   decaying with [`BaselineParams::velocity_time_constant_s`].
//! * [`Causal::Ridge`]: a per-subject linear model — ridge regression of the hidden marker's
//!   hand-frame position on the hand-frame positions of the finger markers seen in the
//!   predicted frame, fit on the frames before the gap in which the marker and all of those
//!   were seen (in the spirit of Gløersen & Federolf 2016's PCA gap filling).
//! * [`Causal::RidgeVelocity`]: the two blended, the damped velocity's weight
//!   `exp(−t / blend_time_constant_s)` at `t` seconds into the gap.
//! * [`Causal::RidgeOffset`]: the ridge prediction plus the ridge's own error at the last
//!   sighting (the same fit, from the fingers seen then), fading as
//!   `exp(−t / offset_time_constant_s)`: the regression's per-posture bias removed.
//!
//! Two-sided (they see the whole file; what `--offline` filling competes with):
//!
//! * [`Offline::LinearWorld`]: linear interpolation in the world between the frames either
//!   side of the gap.
//! * [`Offline::SplineWorld`]: a natural cubic spline in the world through up to
//!   [`BaselineParams::knots`] seen frames either side.
//! * [`Offline::PchipHand`]: PCHIP in the back-of-hand frame through the same frames.
//! * [`Offline::RidgePchip`]: ridge regression on the whole file (as above, every frame in
//!   which the marker and the predicting markers were seen) plus its residual at the knots
//!   interpolated across the gap by PCHIP.
//!
//! Every baseline reads the true labels (an unlabeled run's identification is not theirs to
//! make); a baseline that cannot predict a frame (no earlier sighting, too few rows for a
//! fit) falls back to the hold or to PCHIP, so every hidden frame gets a prediction.

use std::collections::HashMap;
use std::ops::Range;

use handpose_fill::interp::{pchip3, spline3};
use handpose_fill::ridge::RidgeFit;
use handpose_fill::rows::{Design, HandRows};
use handpose_fill::{Gap, HandFrames};
use handpose_kinematics::glam::DVec3;
use serde::Serialize;

/// Parameters of the baselines.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BaselineParams {
    /// Time constant of the decay of the damped velocity, s.
    pub velocity_time_constant_s: f64,
    /// Time constant of the damped velocity's weight in the blend, s.
    pub blend_time_constant_s: f64,
    /// Time constant of the fading of the ridge's last-sighting error, s.
    pub offset_time_constant_s: f64,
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
            offset_time_constant_s: 1.0,
            ridge_mm2: 0.1,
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
    /// Ridge plus its error at the last sighting, fading.
    RidgeOffset,
}

impl Causal {
    /// All of them, in report order.
    pub const ALL: [Causal; 5] = [
        Causal::HoldHand,
        Causal::DampedVelocity,
        Causal::Ridge,
        Causal::RidgeVelocity,
        Causal::RidgeOffset,
    ];

    /// The name in reports.
    pub fn name(self) -> &'static str {
        match self {
            Causal::HoldHand => "hold (hand frame)",
            Causal::DampedVelocity => "damped velocity (hand)",
            Causal::Ridge => "ridge, causal",
            Causal::RidgeVelocity => "ridge + damped velocity",
            Causal::RidgeOffset => "ridge + last-sighting offset",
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

/// Ridge fits by (target finger, input mask, training frames), with their design.
type FitCache = HashMap<(usize, u128, usize, usize), Option<(RidgeFit, Design)>>;

/// Predictions per gap, per hidden frame (world, mm).
pub type Predictions = Vec<Vec<Option<DVec3>>>;

/// The baselines over one corrupted recording.
#[derive(Debug, Clone)]
pub struct Baselines<'a> {
    rows: HandRows<'a>,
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
            rows: HandRows::new(samples, palm, fingers),
            dt: 1.0 / rate_hz,
            params,
        }
    }

    /// The back-of-hand frames.
    pub fn hand_frames(&self) -> &HandFrames {
        self.rows.hand_frames()
    }

    fn hand(&self, k: usize, m: usize) -> Option<DVec3> {
        self.rows.hand(k, m)
    }

    /// Ridge predictions (hand frame) of finger `target` in `frames`, each from the fingers
    /// seen in that frame, fit on the frames `train` in which the back-of-hand frame, the
    /// target and every one of those fingers were seen.
    fn ridge(
        &self,
        target: usize,
        frames: impl Iterator<Item = usize>,
        train: Range<usize>,
        cache: &mut FitCache,
    ) -> Vec<Option<DVec3>> {
        frames
            .map(|k| {
                let mask = self.rows.mask(k) & !(1 << target);
                let fit = cache
                    .entry((target, mask, train.start, train.end))
                    .or_insert_with(|| {
                        let d = self.rows.design(target, mask)?;
                        let f = self.rows.fit(
                            &d,
                            train.clone(),
                            self.params.ridge_mm2,
                            self.params.min_extra_rows,
                        )?;
                        Some((f, d))
                    });
                fit.as_ref().map(|(f, d)| self.rows.predict(d, f, k))
            })
            .collect()
    }

    fn finger(&self, marker: usize) -> Option<usize> {
        self.rows.finger(marker)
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
        let mut cache = HashMap::new();
        let d = (-self.dt / self.params.velocity_time_constant_s).exp();
        let mut out: Vec<(Causal, Predictions)> =
            Causal::ALL.iter().map(|&c| (c, Vec::new())).collect();
        for gap in gaps {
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
                Some(t) => self.ridge(t, gap.frames(), 0..gap.start, &mut cache),
                None => vec![None; gap.len],
            };
            // The ridge's error at the last sighting (same fit, the fingers seen then).
            let offset = self.finger(gap.marker).and_then(|t| {
                self.ridge(t, std::iter::once(last), 0..gap.start, &mut cache)[0]
                    .map(|r| h_last - r)
            });
            let mut preds: [Vec<Option<DVec3>>; 5] = Default::default();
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
                let fade = (-steps * self.dt / self.params.offset_time_constant_s).exp();
                let corrected = match (ridge[j], offset) {
                    (Some(r), Some(o)) => r + o * fade,
                    (Some(r), None) => r,
                    (None, _) => hold,
                };
                for (p, h) in preds.iter_mut().zip([hold, dv, r, blend, corrected]) {
                    p.push(Some(self.hand_frames().to_world(k, h)));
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
        let seen = |k: usize| self.rows.samples()[k][gap.marker].is_some();
        let w = self.params.knots.max(1);
        let mut left: Vec<usize> = (0..gap.start)
            .rev()
            .take(w)
            .take_while(|&k| seen(k))
            .collect();
        left.reverse();
        let right: Vec<usize> = (gap.start + gap.len..self.rows.len())
            .take(w)
            .take_while(|&k| seen(k))
            .collect();
        (left, right)
    }

    /// Every two-sided baseline's predictions of `gaps`, in [`Offline::ALL`] order.
    pub fn offline(&self, gaps: &[Gap]) -> Vec<(Offline, Predictions)> {
        let mut cache = HashMap::new();
        let all = 0..self.rows.len();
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
                .map(|&k| self.rows.samples()[k][gap.marker].unwrap_or_default())
                .collect();
            let hand: Vec<DVec3> = knots
                .iter()
                .map(|&k| self.hand(k, gap.marker).unwrap_or_default())
                .collect();
            let ends = [left.last(), right.first()];
            let spline = spline3(&ts, &world).expect("knots at distinct increasing frames");
            let pchip = pchip3(&ts, &hand).expect("knots at distinct increasing frames");
            // Whole-file ridge at the knots and in the gap, and PCHIP of its residual.
            let ridge = self.finger(gap.marker).and_then(|t| {
                let at_knots: Option<Vec<DVec3>> = self
                    .ridge(t, knots.iter().copied(), all.clone(), &mut cache)
                    .into_iter()
                    .collect();
                let in_gap: Option<Vec<DVec3>> = self
                    .ridge(t, gap.frames(), all.clone(), &mut cache)
                    .into_iter()
                    .collect();
                let residual: Vec<DVec3> =
                    hand.iter().zip(at_knots?).map(|(h, r)| *h - r).collect();
                Some((in_gap?, pchip3(&ts, &residual)?))
            });
            let mut preds: [Vec<Option<DVec3>>; 4] = Default::default();
            for (j, k) in gap.frames().enumerate() {
                let t = k as f64;
                let linear = match ends {
                    [Some(&a), Some(&b)] => {
                        let (pa, pb) = (
                            self.rows.samples()[a][gap.marker].unwrap_or_default(),
                            self.rows.samples()[b][gap.marker].unwrap_or_default(),
                        );
                        pa + (pb - pa) * ((t - a as f64) / (b - a) as f64)
                    }
                    [Some(&a), None] | [None, Some(&a)] => {
                        self.rows.samples()[a][gap.marker].unwrap_or_default()
                    }
                    [None, None] => unreachable!("knots is not empty"),
                };
                let p_hand = pchip.eval(t);
                let rp = ridge.as_ref().map_or(p_hand, |(r, res)| r[j] + res.eval(t));
                preds[0].push(Some(linear));
                preds[1].push(Some(spline.eval(t)));
                preds[2].push(Some(self.hand_frames().to_world(k, p_hand)));
                preds[3].push(Some(self.hand_frames().to_world(k, rp)));
            }
            for (o, p) in out.iter_mut().zip(preds) {
                o.1.push(p);
            }
        }
        out
    }
}
