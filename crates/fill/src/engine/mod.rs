//! The two-sided prediction of one gap, by each method, and the per-gap choice among them
//! by how well each reproduces nearby observed stretches of the same marker: the filler and
//! PCHIP here, the regressions in [`regress`], the choice in [`choose`].

mod chain;
mod choose;
mod palm;
mod regress;

use std::collections::HashMap;
use std::ops::Range;
use std::sync::{Arc, Mutex, OnceLock};

use handpose_kinematics::WristPose;
use handpose_kinematics::glam::DVec3;

use crate::frame::HandFrames;
use crate::gap::Gap;
use crate::interp::{line_fit, pchip3, spline3};
use crate::model::FillModel;
use crate::params::{FillParams, Method, Quadratic};
use crate::ridge::Gram;
use crate::rows::{Design, HandRows};
use crate::smooth::{savitzky_golay_at, savitzky_golay_table};

use regress::{Fit, GramCache, Scratch};

/// One gap's fill.
#[derive(Debug, Clone, PartialEq)]
pub struct Prediction {
    /// Per missing frame, the filled position (world, mm).
    pub positions: Vec<DVec3>,
    /// The method used.
    pub method: Method,
    /// The fill's expected mean error over the gap, mm: [`Prediction::stretch_error_mm`]
    /// as [`fill_gaps`](crate::fill_gaps) calibrates it over the file's gaps (how the
    /// fill's error on their stretches grows with the marker's move across them,
    /// [`crate::estimate`]); `None`: no stretch was found.
    pub estimated_error_mm: Option<f64>,
    /// The fill's mean error over the nearby observed stretches it was tried on (one method
    /// alone: its error there scaled by the partners), mm (`None`: none was found).
    pub stretch_error_mm: Option<f64>,
    /// The fill on each of those stretches.
    pub stretches: Vec<StretchScore>,
    /// How far the marker moved between the seen frames either side of the gap, in the
    /// back-of-hand frame, mm (`None`: a gap at the start or end of the file).
    pub move_mm: Option<f64>,
    /// With [`Method::Weighted`]: the members mixed, in the mix's order (empty when one
    /// method filled the gap alone).
    pub members: Vec<Member>,
}

/// How a gap's fill did on one nearby observed stretch it was tried on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StretchScore {
    /// How far the marker moved between the seen frames either side of the stretch, in the
    /// back-of-hand frame, mm.
    pub move_mm: f64,
    /// The fill's mean error over the stretch, mm.
    pub error_mm: f64,
}

impl Prediction {
    /// Every position (the members' too) moved by `by`, per missing frame.
    pub(crate) fn shift(&mut self, by: &[DVec3]) {
        let members = self.members.iter_mut().map(|m| &mut m.positions);
        for positions in std::iter::once(&mut self.positions).chain(members) {
            for (p, d) in positions.iter_mut().zip(by) {
                *p += *d;
            }
        }
    }
}

/// One member of a gap's mix ([`Method::Weighted`]) and what weighted it.
#[derive(Debug, Clone, PartialEq)]
pub struct Member {
    /// The method ([`Method::Weighted`]: the members' median,
    /// [`FillParams::median_member`]).
    pub method: Method,
    /// Its fill of the gap, per missing frame (world, mm).
    pub positions: Vec<DVec3>,
    /// Its mean error on the nearby observed stretches tried, mm.
    pub stretch_mm: f64,
    /// That error scaled by the gap's partners ([`FillParams::partner_weight`]): what
    /// weighted it, mm.
    pub estimate_mm: f64,
    /// Its weight in the mix (the weights sum to 1).
    pub weight: f64,
}

/// The two-sided filler of one recording (`samples[frame][marker]`, marker-set order).
/// `Sync`: its gaps can be filled on several threads at once (what [`crate::fill_gaps`]
/// does), with the same fills as one after the other.
#[derive(Debug)]
pub struct Filler<'a> {
    rows: HandRows<'a>,
    rate_hz: f64,
    params: FillParams,
    /// Whole-file Gram matrices by (target digit, input mask, in the digit frame).
    grams: Mutex<GramCache>,
    /// The whole-file Gram matrix of every column over the frames with every digit marker
    /// seen, which the whole-file fits are cut from.
    full: OnceLock<Gram>,
    /// Per digit marker (column index), the digit markers on the same digit (bits).
    same_digit: Vec<u128>,
    /// [`FillParams::model`] and the pose of its palm frame in the back-of-hand frame.
    model: Option<(Arc<FillModel>, WristPose)>,
    /// The Savitzky–Golay weights of [`FillParams::smooth_s`] at `rate_hz`, by half-width
    /// ([`savitzky_golay_table`]; under 3 entries: no smoothing).
    smoothing: Vec<Vec<f64>>,
    /// [`Method::LocalRidgeWorld`]'s filler: the world for a hand frame, the palm markers
    /// inputs after the digit markers.
    world: Option<Box<Filler<'a>>>,
    /// The bits of the palm markers' columns in `world`.
    world_palm: u128,
    /// The palm markers (marker indices; none in `world`).
    palm: Vec<usize>,
}

impl<'a> Filler<'a> {
    /// A filler of `samples` at `rate_hz`: `palm` the palm markers (the back-of-hand
    /// frame), `fingers` the digit markers (the regression's inputs).
    pub fn new(
        samples: &'a [Vec<Option<DVec3>>],
        rate_hz: f64,
        palm: &[usize],
        fingers: &[usize],
        params: FillParams,
    ) -> Filler<'a> {
        Self::with_support(samples, samples, rate_hz, palm, fingers, params)
    }

    /// [`Filler::new`] reading the regressions' inputs from `support` (`samples` with other
    /// gaps filled, [`HandRows::with_support`]); the marker filled, its knots and the
    /// stretches tried come from `samples` alone.
    pub fn with_support(
        samples: &'a [Vec<Option<DVec3>>],
        support: &[Vec<Option<DVec3>>],
        rate_hz: f64,
        palm: &[usize],
        fingers: &[usize],
        params: FillParams,
    ) -> Filler<'a> {
        let frames = HandFrames::from_palm(support, palm);
        let rows = HandRows::with_support_in(samples, support, frames, fingers);
        let model = Self::model_in(&rows, &params);
        let mut f = Self::with_rows(rows, rate_hz, params, model);
        f.palm = palm.to_vec();
        if f.params.world_ridge && palm.len() >= 3 && fingers.len() + palm.len() <= 128 {
            let inputs: Vec<usize> = fingers.iter().chain(palm).copied().collect();
            f.world_palm = ((1u128 << palm.len()) - 1) << fingers.len();
            let twin = f.world_twin(samples, support, &inputs);
            f.world = Some(Box::new(twin));
        }
        f
    }

    /// [`Method::LocalRidgeWorld`]'s filler of `samples` (support `support`): no palm, so
    /// the world for the hand frame, `inputs` the digit markers then the palm markers, the
    /// linear terms and [`FillParams::world_local_s`].
    fn world_twin(
        &self,
        samples: &'a [Vec<Option<DVec3>>],
        support: &[Vec<Option<DVec3>>],
        inputs: &[usize],
    ) -> Filler<'a> {
        let params = FillParams {
            world_ridge: false,
            world_spline: false,
            model: None,
            quadratic: Quadratic::Off,
            local_s: self.params.world_local_s,
            local_min_frames: self.params.world_local_min_frames,
            ..self.params.clone()
        };
        Self::with_support(samples, support, self.rate_hz, &[], inputs, params)
    }

    /// [`Filler::with_support`] in the back-of-hand frames of `like` (a filler of the same
    /// samples whose support has the same palm markers; the frames are not made again).
    pub fn with_support_like(
        like: &Filler<'a>,
        support: &[Vec<Option<DVec3>>],
        params: FillParams,
    ) -> Filler<'a> {
        let rows = &like.rows;
        // The same hand frames and palm markers: the same pose of the model's palm.
        let model = match (&like.model, &params.model) {
            (Some((a, pose)), Some(b)) if Arc::ptr_eq(a, b) || a == b => Some((b.clone(), *pose)),
            _ => None,
        };
        let rows = HandRows::with_support_in(
            rows.samples(),
            support,
            rows.hand_frames().clone(),
            rows.fingers(),
        );
        let model = model.or_else(|| Self::model_in(&rows, &params));
        let mut f = Self::with_rows(rows, like.rate_hz, params, model);
        f.palm = like.palm.clone();
        if let Some(w) = like.world.as_ref().filter(|_| f.params.world_ridge) {
            let twin = f.world_twin(w.rows.samples(), support, w.rows.fingers());
            f.world_palm = like.world_palm;
            f.world = Some(Box::new(twin));
        }
        f
    }

    /// [`FillParams::model`] with the pose of its palm in the back-of-hand frames of `rows`.
    fn model_in(rows: &HandRows<'_>, params: &FillParams) -> Option<(Arc<FillModel>, WristPose)> {
        let m = params.model.as_ref()?;
        Some((m.clone(), chain::palm_in_hand(rows, m)?))
    }

    fn with_rows(
        rows: HandRows<'a>,
        rate_hz: f64,
        params: FillParams,
        model: Option<(Arc<FillModel>, WristPose)>,
    ) -> Filler<'a> {
        let smoothing = savitzky_golay_table((params.smooth_s * rate_hz).round() as usize);
        Filler {
            smoothing,
            model,
            rows,
            rate_hz,
            params,
            grams: Mutex::new(HashMap::new()),
            full: OnceLock::new(),
            same_digit: Vec::new(),
            world: None,
            world_palm: 0,
            palm: Vec::new(),
        }
    }

    /// Tells the filler which digit each marker is on (`digit_of[marker]`, any numbering;
    /// `None`: palm): with [`FillParams::quadratic`] a marker's regression then has the
    /// quadratic terms of the other markers of its digit.
    pub fn with_digits(mut self, digit_of: &[Option<usize>]) -> Self {
        let f = self.rows.fingers();
        self.same_digit = f
            .iter()
            .map(|&m| {
                (0..f.len())
                    .filter(|&c| {
                        f[c] != m
                            && digit_of.get(f[c]).copied().flatten().is_some()
                            && digit_of.get(f[c]) == digit_of.get(m)
                    })
                    .fold(0u128, |b, c| b | 1 << c)
            })
            .collect();
        let partner: Vec<Option<usize>> = self
            .same_digit
            .iter()
            .map(|&b| (b != 0).then(|| b.trailing_zeros() as usize))
            .collect();
        self.rows = self
            .rows
            .with_digit_frames(&partner, self.params.digit_frame_max_rms_mm);
        self
    }

    fn design(&self, target: usize, mask: u128, digit_frame: bool) -> Option<Design> {
        let q = match self.params.quadratic {
            Quadratic::Off => 0,
            Quadratic::SameDigit => self.same_digit.get(target).copied().unwrap_or(0),
            Quadratic::All => mask,
        };
        if digit_frame || self.params.every_fit_in_digit_frame {
            if let Some(d) = self.rows.design_in(target, mask, q, true) {
                return Some(d);
            }
            if digit_frame {
                return None;
            }
        }
        self.rows.design_in(target, mask, q, false)
    }

    /// The regression rows (and the back-of-hand frames).
    pub fn rows(&self) -> &HandRows<'a> {
        &self.rows
    }

    /// The parameters.
    pub fn params(&self) -> &FillParams {
        &self.params
    }

    fn seen(&self, k: usize, marker: usize, hidden: &Range<usize>) -> bool {
        !hidden.contains(&k) && self.rows.samples()[k][marker].is_some()
    }

    /// Up to [`FillParams::knots`] contiguous seen frames before and after `hidden`.
    fn knots(&self, marker: usize, hidden: &Range<usize>) -> (Vec<usize>, Vec<usize>) {
        let w = self.params.knots.max(1);
        let n = self.rows.len();
        let mut left: Vec<usize> = (0..hidden.start)
            .rev()
            .take(w)
            .take_while(|&k| self.seen(k, marker, hidden))
            .collect();
        left.reverse();
        let right: Vec<usize> = (hidden.end..n)
            .take(w)
            .take_while(|&k| self.seen(k, marker, hidden))
            .collect();
        (left, right)
    }

    /// Whether `marker` is a palm marker and some frame of `hidden` has fewer than three
    /// other palm markers seen: there the hand frame is not the palm's own fit but the last
    /// one made, and a palm marker's hand-frame path says nothing of where it went
    /// ([`Method::PalmRigid`] carries it).
    fn palm_frame_lost(&self, marker: usize, hidden: &Range<usize>) -> bool {
        let s = self.rows.samples();
        self.palm.contains(&marker)
            && hidden.clone().any(|k| {
                self.palm
                    .iter()
                    .filter(|&&p| p != marker && s[k][p].is_some())
                    .count()
                    < 3
            })
    }

    /// PCHIP in the hand frame (hold when only one side is seen).
    fn pchip(&self, marker: usize, hidden: &Range<usize>) -> Option<Vec<DVec3>> {
        let (left, right) = self.knots(marker, hidden);
        let knots: Vec<usize> = left.iter().chain(&right).copied().collect();
        let hand: Vec<DVec3> = knots
            .iter()
            .map(|&k| self.rows.hand(k, marker))
            .collect::<Option<_>>()?;
        let frames = self.rows.hand_frames();
        if left.is_empty() || right.is_empty() {
            let h = if left.is_empty() {
                *hand.first()?
            } else {
                *hand.last()?
            };
            return Some(hidden.clone().map(|k| frames.to_world(k, h)).collect());
        }
        let ts: Vec<f64> = knots.iter().map(|&k| k as f64).collect();
        let hand = self.knot_lines(hidden, &ts, hand, left.len());
        let p = pchip3(&ts, &hand)?;
        Some(
            hidden
                .clone()
                .map(|k| frames.to_world(k, p.eval(k as f64)))
                .collect(),
        )
    }

    /// The PCHIP knots `ps` (at frames `ts`, the first `n_left` before the gap): for a gap
    /// of `hidden` at least [`FillParams::knot_line_s`] long, each side's knots within
    /// [`FillParams::knot_line_span_s`] of the gap (three or more) replaced by their
    /// least-squares line (the end value and tangent denoised); else as they are.
    fn knot_lines(
        &self,
        hidden: &Range<usize>,
        ts: &[f64],
        mut ps: Vec<DVec3>,
        n_left: usize,
    ) -> Vec<DVec3> {
        let p = &self.params;
        if p.knot_line_s <= 0.0 || (hidden.len() as f64) < p.knot_line_s * self.rate_hz {
            return ps;
        }
        let span = p.knot_line_span_s * self.rate_hz + 1e-9;
        let near = |i: usize| {
            (ts[i] - hidden.start as f64 + 1.0)
                .abs()
                .min((ts[i] - hidden.end as f64).abs())
                <= span
        };
        for side in [0..n_left, n_left..ts.len()] {
            let idx: Vec<usize> = side.filter(|&i| near(i)).collect();
            if idx.len() < 3 {
                continue;
            }
            let t: Vec<f64> = idx.iter().map(|&i| ts[i]).collect();
            let v: Vec<DVec3> = idx.iter().map(|&i| ps[i]).collect();
            for (&i, l) in idx.iter().zip(line_fit(&t, &v)) {
                ps[i] = l;
            }
        }
        ps
    }

    /// The knots either side of `hidden` ([`Filler::knots`]) as times and `at` their
    /// positions, with the count before the gap; `None` unless both sides are seen and `at`
    /// has every knot.
    fn two_sided_knots(
        &self,
        marker: usize,
        hidden: &Range<usize>,
        at: impl Fn(usize) -> Option<DVec3>,
    ) -> Option<(Vec<f64>, Vec<DVec3>, usize)> {
        let (left, right) = self.knots(marker, hidden);
        if left.is_empty() || right.is_empty() {
            return None;
        }
        let knots: Vec<usize> = left.iter().chain(&right).copied().collect();
        let ps: Vec<DVec3> = knots.iter().map(|&k| at(k)).collect::<Option<_>>()?;
        let ts: Vec<f64> = knots.iter().map(|&k| k as f64).collect();
        Some((ts, ps, left.len()))
    }

    /// The natural cubic spline in the world through the knots either side (`None` unless
    /// both sides are seen).
    fn spline_world(&self, marker: usize, hidden: &Range<usize>) -> Option<Vec<DVec3>> {
        if hidden.len() as f64 > self.params.world_max_s * self.rate_hz + 1e-9 {
            return None;
        }
        let (ts, world, _) =
            self.two_sided_knots(marker, hidden, |k| self.rows.samples()[k][marker])?;
        let s = spline3(&ts, &world)?;
        Some(hidden.clone().map(|k| s.eval(k as f64)).collect())
    }

    /// PCHIP in the digit frame (needs the partner seen in every hidden frame and knot).
    fn pchip_digit(&self, marker: usize, hidden: &Range<usize>) -> Option<Vec<DVec3>> {
        let c = self.rows.finger(marker)?;
        let (ts, local, n_left) =
            self.two_sided_knots(marker, hidden, |k| self.rows.digit_local(k, c))?;
        let local = self.knot_lines(hidden, &ts, local, n_left);
        let p = pchip3(&ts, &local)?;
        let frames = self.rows.hand_frames();
        hidden
            .clone()
            .map(|k| {
                let h = self.rows.digit_to_hand(k, c, p.eval(k as f64))?;
                Some(frames.to_world(k, h))
            })
            .collect()
    }

    /// `method`'s prediction of `marker` in the frames `hidden` (as if it were not seen
    /// there), in the world; `None` when the method cannot predict (no seen frame either
    /// side; a regression without inputs or rows). `pattern[j]`: the digits the `j`-th
    /// hidden frame may use (`u128::MAX`: all it has).
    pub fn predict(
        &self,
        method: Method,
        marker: usize,
        hidden: Range<usize>,
        pattern: &[u128],
    ) -> Option<Vec<DVec3>> {
        let scratch = Scratch::default();
        self.predict_near(&scratch, method, marker, hidden.clone(), &hidden, pattern)
    }

    /// [`Filler::predict`] with the local fits' time weights about `around` (the gap that
    /// the stretch `hidden` is tried for) rather than about `hidden`: the stretch is
    /// predicted by the fit the gap gets, less the stretch's own frames. `scratch`: the
    /// gap's local fits (made by the first call that needs them, reused by the next).
    pub(super) fn predict_near(
        &self,
        scratch: &Scratch,
        method: Method,
        marker: usize,
        hidden: Range<usize>,
        around: &Range<usize>,
        pattern: &[u128],
    ) -> Option<Vec<DVec3>> {
        let fit = |f: Fit| self.ridge(scratch, marker, &hidden, around, pattern, f);
        let raw = match method {
            Method::Pchip if self.palm_frame_lost(marker, &hidden) => None,
            Method::Pchip => self.pchip(marker, &hidden),
            Method::PalmRigid => self.palm_rigid(marker, &hidden),
            Method::PchipDigit => self.pchip_digit(marker, &hidden),
            Method::LocalRidgeWorld => {
                let w = self.world.as_ref()?;
                let p: Vec<u128> = pattern.iter().map(|p| p | self.world_palm).collect();
                return w.predict_near(
                    scratch.world(),
                    Method::LocalRidge,
                    marker,
                    hidden,
                    around,
                    &p,
                );
            }
            Method::SplineWorld if !self.params.world_spline => None,
            Method::SplineWorld => self.spline_world(marker, &hidden),
            Method::ModelChain if !self.params.model_member => None,
            Method::ModelChain => self.model_chain(marker, &hidden, pattern),
            Method::Ridge => fit(Fit::WHOLE),
            Method::RidgeFrames => fit(Fit::FRAMES),
            Method::LocalRidge => fit(Fit::LOCAL),
            Method::WideLocalRidge if self.params.wide_local_s <= 0.0 => None,
            Method::WideLocalRidge => fit(Fit::WIDE),
            Method::RidgeDigit => fit(Fit::DIGIT),
            Method::RidgeBlend => {
                let a = fit(Fit::WHOLE)?;
                let b = fit(Fit::LOCAL)?;
                Some(a.iter().zip(&b).map(|(a, b)| (*a + *b) * 0.5).collect())
            }
            // The mix of members already smoothed.
            Method::Weighted => {
                let g = Gap {
                    start: hidden.start,
                    marker,
                    len: hidden.len(),
                };
                return self.fill_gap(&g).map(|p| p.positions);
            }
        };
        raw.map(|p| self.smooth(marker, &hidden, p))
    }

    /// The fill of `hidden` smoothed by the quadratic Savitzky–Golay smoother of half-width
    /// [`FillParams::smooth_s`] (frames), the observed samples next to the gap taking part:
    /// the per-frame noise the fill reads from the other markers averaged out. A frame whose
    /// window lacks a sample (a neighbouring gap, the file's end) takes the widest window
    /// about it that has every sample, none below 2 frames each side.
    fn smooth(&self, marker: usize, hidden: &Range<usize>, p: Vec<DVec3>) -> Vec<DVec3> {
        if self.smoothing.len() < 3 || p.is_empty() {
            return p;
        }
        let n = self.rows.len();
        let at = |k: usize| -> Option<DVec3> {
            if hidden.contains(&k) {
                Some(p[k - hidden.start])
            } else {
                self.rows.samples()[k][marker].filter(|_| self.seen(k, marker, hidden))
            }
        };
        hidden
            .clone()
            .map(|k| savitzky_golay_at(at, k, n, &self.smoothing).unwrap_or(p[k - hidden.start]))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use handpose_kinematics::glam::DQuat;

    /// Three palm markers fixed, two digit markers: marker 4 a fixed linear function of
    /// marker 3 plus a slow drift (what the end matching removes).
    fn recording(n: usize) -> Vec<Vec<Option<DVec3>>> {
        (0..n)
            .map(|k| {
                let t = k as f64 * 0.01;
                let a = DVec3::new(10.0 * t.sin(), 5.0 * (1.3 * t).cos(), 2.0 * (0.7 * t).sin());
                let b =
                    DVec3::new(2.0 * a.x - a.y, 0.5 * a.z + 3.0, a.x + a.y) + DVec3::X * 0.01 * t;
                vec![
                    Some(DVec3::new(0.0, 0.0, 0.0)),
                    Some(DVec3::new(50.0, 0.0, 0.0)),
                    Some(DVec3::new(0.0, 40.0, 0.0)),
                    Some(a + DVec3::new(100.0, 0.0, 0.0)),
                    Some(b + DVec3::new(120.0, 0.0, 0.0)),
                ]
            })
            .collect()
    }

    /// The largest distance between `a` and `b`, pairwise, mm.
    fn farthest(a: &[DVec3], b: impl IntoIterator<Item = DVec3>) -> f64 {
        a.iter()
            .zip(b)
            .map(|(a, b)| (*a - b).length())
            .fold(0.0, f64::max)
    }

    #[test]
    fn each_regression_recovers_a_linear_coupling_and_meets_both_ends() {
        let truth = recording(1500);
        let mut s = truth.clone();
        let gap = Gap {
            start: 700,
            marker: 4,
            len: 40,
        };
        for k in gap.frames() {
            s[k][4] = None;
        }
        let f = Filler::new(&s, 100.0, &[0, 1, 2], &[3, 4], FillParams::default());
        let pattern = vec![u128::MAX; gap.len];
        for m in [
            Method::Ridge,
            Method::RidgeFrames,
            Method::LocalRidge,
            Method::RidgeBlend,
        ] {
            let p = f.predict(m, 4, gap.frames(), &pattern).unwrap();
            let worst = farthest(&p, gap.frames().map(|k| truth[k][4].unwrap()));
            // Within 0.025 mm: the end residuals (the drift, 0.07 mm here) decay into the
            // 40-frame gap over FillParams::end_decay_s (0.2 s) rather than run straight,
            // and the local fit's Gaussian (σ FillParams::local_s, 0.3 s) trains on fewer
            // rows than the whole file's, so its ridge penalty weighs more (0.023 mm).
            assert!(worst < 0.025, "{m:?}: {worst} mm");
        }
        let p = f.fill_gap(&gap).unwrap();
        assert!(p.estimated_error_mm.unwrap() < 0.01);
        // A marker never seen on either side cannot be filled.
        let mut blind = s.clone();
        for f in blind.iter_mut() {
            f[4] = None;
        }
        let f = Filler::new(&blind, 100.0, &[0, 1, 2], &[3, 4], FillParams::default());
        assert!(f.fill_gap(&gap).is_none());
    }

    /// `s` with its palm markers (0–2) turned about z by up to 0.6°, a different turn each
    /// frame.
    fn jittering_palm(mut s: Vec<Vec<Option<DVec3>>>) -> Vec<Vec<Option<DVec3>>> {
        for (k, f) in s.iter_mut().enumerate() {
            let turn = DQuat::from_rotation_z(0.01 * ((k * 7919) % 13) as f64 / 13.0);
            for p in f.iter_mut().take(3) {
                *p = p.map(|p| turn * p);
            }
        }
        s
    }

    #[test]
    fn the_world_spline_ignores_a_jittering_palm_and_keeps_to_short_gaps() {
        // The palm turns by a jitter of up to 0.6° from frame to frame; marker 4 moves on a
        // straight line in the world, which the natural spline through its knots keeps.
        let mut s = jittering_palm(recording(600));
        for (k, f) in s.iter_mut().enumerate() {
            f[4] = Some(DVec3::new(120.0, 0.0, 0.0) + DVec3::new(0.2, -0.1, 0.05) * k as f64);
        }
        let truth = s.clone();
        let gap = 300..320;
        for f in &mut s[gap.clone()] {
            f[4] = None;
        }
        let f = Filler::new(&s, 100.0, &[0, 1, 2], &[3, 4], FillParams::default());
        let pattern = vec![u128::MAX; gap.len()];
        let world = f
            .predict(Method::SplineWorld, 4, gap.clone(), &pattern)
            .unwrap();
        let worst = farthest(&world, gap.clone().map(|k| truth[k][4].unwrap()));
        assert!(worst < 1e-6, "{worst} mm");
        // In the hand frame the same path jitters with the palm.
        let hand = f.predict(Method::Pchip, 4, gap.clone(), &pattern).unwrap();
        assert!(farthest(&hand, gap.clone().map(|k| truth[k][4].unwrap())) > 0.1);
        // A gap longer than FillParams::world_max_s is not the world spline's.
        let long = 300..300 + (f.params().world_max_s * 100.0) as usize + 1;
        assert!(f.predict(Method::SplineWorld, 4, long, &pattern).is_none());
    }

    #[test]
    fn the_world_ridge_recovers_a_world_coupling_under_a_jittering_palm() {
        // Marker 4 a fixed linear function of marker 3 in the world; the palm jitters.
        let mut s = jittering_palm(recording(1500));
        for f in s.iter_mut() {
            let a = f[3].unwrap();
            f[4] = Some(DVec3::new(
                0.5 * a.x + 3.0,
                a.y - 0.2 * a.z,
                0.3 * a.x + a.z,
            ));
        }
        let truth = s.clone();
        let gap = 700..730;
        for f in &mut s[gap.clone()] {
            f[4] = None;
        }
        let pattern = vec![u128::MAX; gap.len()];
        let f = Filler::new(&s, 100.0, &[0, 1, 2], &[3, 4], FillParams::default());
        let p = f
            .predict(Method::LocalRidgeWorld, 4, gap.clone(), &pattern)
            .unwrap();
        let worst = farthest(&p, gap.clone().map(|k| truth[k][4].unwrap()));
        assert!(worst < 0.01, "{worst} mm");
        // At 10 Hz its 0.5 s Gaussian alone has too few rows; its floor of frames has them.
        let f = Filler::new(&s, 10.0, &[0, 1, 2], &[3, 4], FillParams::default());
        assert!(
            f.predict(Method::LocalRidgeWorld, 4, gap.clone(), &pattern)
                .is_some()
        );
        let bare = FillParams {
            world_local_min_frames: 0.0,
            ..FillParams::default()
        };
        let f = Filler::new(&s, 10.0, &[0, 1, 2], &[3, 4], bare);
        assert!(
            f.predict(Method::LocalRidgeWorld, 4, gap.clone(), &pattern)
                .is_none()
        );
        // Off, or with fewer than three palm markers, it is not a member.
        let off = FillParams {
            world_ridge: false,
            ..FillParams::default()
        };
        let f = Filler::new(&s, 100.0, &[0, 1, 2], &[3, 4], off);
        assert!(
            f.predict(Method::LocalRidgeWorld, 4, gap.clone(), &pattern)
                .is_none()
        );
        let f = Filler::new(&s, 100.0, &[0, 1], &[3, 4], FillParams::default());
        assert!(
            f.predict(Method::LocalRidgeWorld, 4, gap, &pattern)
                .is_none()
        );
    }

    #[test]
    fn a_stretch_is_predicted_by_the_gaps_local_fit_less_the_stretch() {
        // Marker 4's coupling to marker 3 changes along the file (its drift is quadratic in
        // time), so a local fit depends on where its weights are centred.
        let mut s = recording(1500);
        for (k, f) in s.iter_mut().enumerate() {
            let t = k as f64 * 0.01;
            f[4] = f[4].map(|p| p + DVec3::Y * 0.5 * t * t);
        }
        let gap = 700..720;
        for f in &mut s[gap.clone()] {
            f[4] = None;
        }
        let f = Filler::new(&s, 100.0, &[0, 1, 2], &[3, 4], FillParams::default());
        let pattern = vec![u128::MAX; 20];
        let stretch = 760..780;
        for m in [Method::LocalRidge, Method::WideLocalRidge] {
            let scratch = Scratch::default();
            let near = f
                .predict_near(&scratch, m, 4, stretch.clone(), &gap, &pattern)
                .unwrap();
            // The gap's own fill is the same whether its fits were cached or not.
            let once = f
                .predict_near(&scratch, m, 4, gap.clone(), &gap, &pattern)
                .unwrap();
            let fresh = Filler::new(&s, 100.0, &[0, 1, 2], &[3, 4], FillParams::default());
            assert_eq!(once, fresh.predict(m, 4, gap.clone(), &pattern).unwrap());
            // The stretch about the gap is not the stretch about itself (the weights moved),
            // and both meet the stretch's observed ends closely.
            let own = f.predict(m, 4, stretch.clone(), &pattern).unwrap();
            let moved = near
                .iter()
                .zip(&own)
                .map(|(a, b)| (*a - *b).length())
                .fold(0.0, f64::max);
            assert!(moved > 1e-9, "{m:?}: the stretch's fit did not move");
            for p in [&near, &own] {
                let end = (p[19] - s[779][4].unwrap()).length();
                assert!(end < 0.05, "{m:?}: {end} mm from the stretch's end");
            }
            // Less the stretch: the same as a file in which the stretch was never seen.
            let mut without = s.clone();
            for f in &mut without[stretch.clone()] {
                f[4] = None;
            }
            let g = Filler::new(&without, 100.0, &[0, 1, 2], &[3, 4], FillParams::default());
            let never = g
                .predict_near(&Scratch::default(), m, 4, stretch.clone(), &gap, &pattern)
                .unwrap();
            for (a, b) in near.iter().zip(&never) {
                assert!((*a - *b).length() < 1e-6, "{m:?}: {a} against {b}");
            }
        }
    }

    #[test]
    fn a_second_pass_reads_the_first_passs_fills_of_the_other_markers() {
        // Marker 4's gap overlaps one of marker 3 (its only input): the first pass has no
        // input seen throughout, the second reads marker 3's fill and regresses.
        let truth = recording(1500);
        let mut s = truth.clone();
        let g4 = Gap {
            start: 700,
            marker: 4,
            len: 40,
        };
        let g3 = Gap {
            start: 720,
            marker: 3,
            len: 5,
        };
        for g in [g4, g3] {
            for k in g.frames() {
                s[k][g.marker] = None;
            }
        }
        let err = |passes: usize| {
            let params = FillParams {
                passes,
                ..FillParams::default()
            };
            let f = crate::fill_gaps(
                &s,
                100.0,
                &[0, 1, 2],
                &[3, 4],
                &[None; 5],
                &params,
                &[g4, g3],
            );
            let p = f[0].as_ref().unwrap();
            g4.frames()
                .zip(&p.positions)
                .map(|(k, p)| (*p - truth[k][4].unwrap()).length())
                .fold(0.0, f64::max)
        };
        let (one, two) = (err(1), err(2));
        assert!(
            two < 0.05 && two < one / 10.0,
            "one pass {one} mm, two {two} mm"
        );
        // The support's fills are inputs only: a fit of marker 4 never trains on frames
        // where only the support has it (here wild values), so it still recovers the coupling.
        let mut support = s.clone();
        for k in g4.frames() {
            support[k][4] = Some(DVec3::splat(1e4));
        }
        let f = Filler::with_support(
            &s,
            &support,
            100.0,
            &[0, 1, 2],
            &[3, 4],
            FillParams::default(),
        );
        let p = f
            .predict(Method::Ridge, 4, 300..320, &[u128::MAX; 20])
            .unwrap();
        let worst = farthest(&p, (300..320).map(|k| truth[k][4].unwrap()));
        assert!(worst < 0.01, "{worst} mm");
    }

    #[test]
    fn a_long_gaps_pchip_knots_are_each_sides_line_a_short_gaps_as_recorded() {
        let s = recording(1000);
        let f = Filler::new(&s, 100.0, &[0, 1, 2], &[3, 4], FillParams::default());
        let line = |k: usize| DVec3::new(0.3 * k as f64, 2.0, -0.1 * k as f64);
        let noise = |k: usize| DVec3::Y * if k.is_multiple_of(2) { 0.1 } else { -0.1 };
        for (hidden, changed) in [(500..520, true), (500..505, false)] {
            let ks: Vec<usize> = (hidden.start - 5..hidden.start)
                .chain(hidden.end..hidden.end + 5)
                .collect();
            let ts: Vec<f64> = ks.iter().map(|&k| k as f64).collect();
            let ps: Vec<DVec3> = ks.iter().map(|&k| line(k) + noise(k)).collect();
            let out = f.knot_lines(&hidden, &ts, ps.clone(), 5);
            if !changed {
                assert_eq!(out, ps);
                continue;
            }
            for (p, &k) in out.iter().zip(&ks) {
                assert!((*p - line(k)).length() < 0.06, "{k}: {p} vs {}", line(k));
            }
        }
        // At 10 Hz a 0.2 s gap is long enough, but the knots 0.04 s from it are one a side: as
        // recorded.
        let f10 = Filler::new(&s, 10.0, &[0, 1, 2], &[3, 4], FillParams::default());
        let ks = [0, 1, 2, 5, 6, 7];
        let ts: Vec<f64> = ks.iter().map(|&k| k as f64).collect();
        let ps: Vec<DVec3> = ks.iter().map(|&k| line(k) + noise(k)).collect();
        assert_eq!(f10.knot_lines(&(3..5), &ts, ps.clone(), 3), ps);
    }

    #[test]
    fn a_whole_file_fit_short_of_rows_for_its_quadratic_terms_falls_back_to_the_linear_one() {
        // 100 frames, a 10-frame gap: 90 training rows. With 85 rows asked beyond the
        // inputs, the linear design of marker 3 (3 inputs) has enough, the quadratic one
        // (3 + 6) not: as dense gaps at 10 Hz leave the frames with every digit marker seen.
        let truth = recording(100);
        let mut s = truth.clone();
        for f in &mut s[40..50] {
            f[4] = None;
        }
        let params = FillParams {
            min_extra_rows: 85,
            ..FillParams::default()
        };
        let f = Filler::new(&s, 100.0, &[0, 1, 2], &[3, 4], params);
        let pattern = vec![u128::MAX; 10];
        let p = f
            .predict(Method::Ridge, 4, 40..50, &pattern)
            .expect("the linear fit");
        let worst = farthest(&p, (40..50).map(|k| truth[k][4].unwrap()));
        assert!(worst < 0.01, "{worst} mm");
    }

    #[test]
    fn the_smoothing_keeps_a_quadratic_path_and_takes_out_most_alternating_noise() {
        // Marker 4 on a quadratic path in the world; hidden 700..740.
        let q = |k: usize| {
            let t = k as f64 * 0.01;
            DVec3::new(3.0 * t * t - t, 2.0 * t, 5.0 - t * t)
        };
        let mut s = recording(1500);
        for (k, f) in s.iter_mut().enumerate() {
            f[4] = (!(700..740).contains(&k)).then(|| q(k));
        }
        let f = Filler::new(&s, 100.0, &[0, 1, 2], &[3, 4], FillParams::default());
        let hidden = 700..740;
        let exact: Vec<DVec3> = hidden.clone().map(q).collect();
        let kept = f.smooth(4, &hidden, exact.clone());
        let worst = farthest(&kept, exact.iter().copied());
        assert!(worst < 1e-9, "a quadratic moved by {worst} mm");
        // ±0.1 mm alternating noise: the 7-point smoother leaves a twentieth of it inside
        // the gap, under a third next to the observed samples.
        let noisy: Vec<DVec3> = hidden
            .clone()
            .map(|k| q(k) + DVec3::X * if k % 2 == 0 { 0.1 } else { -0.1 })
            .collect();
        let out = f.smooth(4, &hidden, noisy);
        let worst = farthest(&out, exact.iter().copied());
        assert!(worst < 0.03, "noise left {worst} mm");
        // At 10 Hz (0.03 s is below 2 frames) nothing changes.
        let f10 = Filler::new(&s, 10.0, &[0, 1, 2], &[3, 4], FillParams::default());
        let noisy: Vec<DVec3> = exact.iter().map(|p| *p + DVec3::Y * 0.1).collect();
        assert_eq!(f10.smooth(4, &hidden, noisy.clone()), noisy);
    }
}
