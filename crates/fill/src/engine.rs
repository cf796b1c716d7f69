//! The two-sided prediction of one gap, by each method, and the per-gap choice among them
//! by how well each reproduces nearby observed stretches of the same marker.

use std::cell::RefCell;
use std::collections::HashMap;
use std::ops::Range;

use handpose_kinematics::glam::DVec3;
use serde::Serialize;

use crate::gap::Gap;
use crate::interp::{Interp3, Pchip, pchip3};
use crate::ridge::{Gram, RidgeFit};
use crate::rows::{Design, HandRows};

/// How a gap was filled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// PCHIP of the marker's own path in the back-of-hand frame through
    /// [`FillParams::knots`] seen frames either side.
    Pchip,
    /// Ridge regression of the marker's hand-frame position on the digit markers seen
    /// throughout the gap, fit on the whole file, plus its residual at the two ends of the
    /// gap blended linearly across it (the prediction meets both observed ends).
    Ridge,
    /// The whole-file regression with each missing frame predicted from the digits seen in
    /// it (one fit per distinct set, each with its own end correction): more inputs where
    /// other markers are missing in part of the gap, at the price of steps between sets.
    RidgeFrames,
    /// The same regression fit on the frames near the gap only, weighted by a Gaussian of
    /// their time from it ([`FillParams::local_s`]), plus the same end correction.
    LocalRidge,
    /// The mean of [`Method::Ridge`] and [`Method::LocalRidge`].
    RidgeBlend,
    /// The mean of every method that could predict the gap and the stretches near it,
    /// weighted by the inverse of their error there (power [`FillParams::combine_power`]).
    Weighted,
}

impl Method {
    /// Every single method, in the order of preference when no stretch nearby tells them
    /// apart ([`Method::Weighted`] combines them).
    pub const ALL: [Method; 5] = [
        Method::RidgeBlend,
        Method::LocalRidge,
        Method::Ridge,
        Method::RidgeFrames,
        Method::Pchip,
    ];

    /// The name in reports (`gaps.csv`'s `method`).
    pub fn name(self) -> &'static str {
        match self {
            Method::Pchip => "pchip",
            Method::Ridge => "ridge",
            Method::RidgeFrames => "ridge-frames",
            Method::LocalRidge => "local-ridge",
            Method::RidgeBlend => "ridge-blend",
            Method::Weighted => "weighted",
        }
    }
}

/// How the residual of a regression at the observed frames next to a gap is carried
/// across it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum EndCorrection {
    /// Linear between the residuals of the last frame before and the first after.
    Linear,
    /// PCHIP through the residuals of [`FillParams::knots`] frames either side.
    Pchip,
}

/// Which inputs of a regression also enter with their quadratic terms (the six products of
/// their hand-frame coordinates' departures from the mean).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Quadratic {
    /// None: a linear regression.
    Off,
    /// The other markers on the marker's digit (needs [`Filler::with_digits`]).
    SameDigit,
    /// Every input.
    All,
}

/// Parameters of the filling.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FillParams {
    /// Gaps longer than this stay missing (and are listed), s.
    pub max_gap_s: f64,
    /// Ridge penalty per unit of training weight on the centred normal equations, mm².
    pub ridge_mm2: f64,
    /// A fit needs `3 · inputs + min_extra_rows` training rows.
    pub min_extra_rows: usize,
    /// Half-width of the moving average over a regression's fill, frames (0: none).
    pub smooth_frames: usize,
    /// The whole-file fits train on every k-th frame, k the smallest that leaves at most
    /// this many (speed; 100 Hz frames next to each other say nearly the same).
    pub max_rows: usize,
    /// Seen frames used each side of a gap by PCHIP and the PCHIP end correction.
    pub knots: usize,
    /// Standard deviation of the Gaussian time weight of [`Method::LocalRidge`], s (the
    /// frames within three of it train the fit).
    pub local_s: f64,
    /// The Gaussian's standard deviation is at least this many frames (at a low frame rate
    /// [`FillParams::local_s`] alone would leave too few rows).
    pub local_min_frames: f64,
    /// How the regression's residual at the gap's ends is carried across it.
    pub end_correction: EndCorrection,
    /// One method for every gap, or `None`: per gap the method that best reproduces
    /// [`FillParams::cv_windows`] observed stretches of the same length nearby.
    pub method: Option<Method>,
    /// Observed stretches per gap that the methods are tried on (0: no choice, the first of
    /// [`Method::ALL`] that can predict, and no error estimate).
    pub cv_windows: usize,
    /// How far from the gap the stretches are looked for, s.
    pub cv_radius_s: f64,
    /// Without [`FillParams::method`]: combine the methods ([`Method::Weighted`]) rather
    /// than keep the best alone.
    pub combine: bool,
    /// The power of the inverse error in the weights of [`Method::Weighted`].
    pub combine_power: f64,
    /// Which inputs of the regressions also enter with their quadratic terms (the joints'
    /// rotations make the coupling between markers curved).
    pub quadratic: Quadratic,
}

impl Default for FillParams {
    fn default() -> Self {
        FillParams {
            max_gap_s: 1.0,
            ridge_mm2: 0.02,
            min_extra_rows: 20,
            max_rows: 2000,
            smooth_frames: 0,
            knots: 5,
            local_s: 0.5,
            local_min_frames: 0.0,
            end_correction: EndCorrection::Linear,
            method: None,
            cv_windows: 4,
            cv_radius_s: 10.0,
            combine: true,
            combine_power: 2.0,
            quadratic: Quadratic::All,
        }
    }
}

impl FillParams {
    /// A one-line reason when a parameter is out of range.
    pub fn check(&self) -> Result<(), String> {
        if self.max_gap_s.is_nan() || self.max_gap_s < 0.0 {
            return Err(format!(
                "the longest gap to fill must be >= 0 s, got {}",
                self.max_gap_s
            ));
        }
        if !(self.ridge_mm2 >= 0.0 && self.ridge_mm2.is_finite()) {
            return Err(format!(
                "the ridge penalty must be finite and >= 0, got {}",
                self.ridge_mm2
            ));
        }
        if !(self.local_min_frames >= 0.0 && self.local_min_frames.is_finite()) {
            return Err(format!(
                "the local fit's least width must be >= 0 frames, got {}",
                self.local_min_frames
            ));
        }
        if !(self.local_s > 0.0 && self.local_s.is_finite()) {
            return Err(format!(
                "the local fit's time scale must be positive, got {} s",
                self.local_s
            ));
        }
        if !(self.cv_radius_s >= 0.0 && self.cv_radius_s.is_finite()) {
            return Err(format!(
                "the cross-validation radius must be >= 0 s, got {}",
                self.cv_radius_s
            ));
        }
        if self.knots == 0 {
            return Err("at least one knot each side of a gap".into());
        }
        Ok(())
    }
}

/// One gap's fill.
#[derive(Debug, Clone, PartialEq)]
pub struct Prediction {
    /// Per missing frame, the filled position (world, mm).
    pub positions: Vec<DVec3>,
    /// The method used.
    pub method: Method,
    /// The chosen method's mean error over the nearby observed stretches it was tried on,
    /// mm (`None`: none was found).
    pub estimated_error_mm: Option<f64>,
}

/// Whole-file Gram matrices by (target digit, input mask), with their design.
type GramCache = HashMap<(usize, u128), Option<(Design, Gram)>>;

/// A method's fill of a gap, its predictions of the stretches tried, and its error there.
type Candidate = (Method, Vec<DVec3>, Vec<Vec<DVec3>>, f64);

/// A regression's residual carried across a gap.
#[derive(Debug)]
enum Correction {
    Constant(DVec3),
    /// Linear between (frame, residual) before and after.
    Linear((usize, DVec3), (usize, DVec3)),
    Pchip(Interp3<Pchip>),
}

impl Correction {
    fn at(&self, k: usize) -> DVec3 {
        match self {
            Correction::Constant(r) => *r,
            Correction::Linear((a, ra), (b, rb)) => {
                let t = (k as f64 - *a as f64) / (*b as f64 - *a as f64);
                *ra + (*rb - *ra) * t
            }
            Correction::Pchip(p) => p.eval(k as f64),
        }
    }
}

/// The two-sided filler of one recording (`samples[frame][marker]`, marker-set order).
#[derive(Debug)]
pub struct Filler<'a> {
    rows: HandRows<'a>,
    rate_hz: f64,
    params: FillParams,
    /// Whole-file Gram matrices by (target digit, input mask).
    grams: RefCell<GramCache>,
    /// Per digit marker (column index), the digit markers on the same digit (bits).
    same_digit: Vec<u128>,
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
        Filler {
            rows: HandRows::new(samples, palm, fingers),
            rate_hz,
            params,
            grams: RefCell::new(HashMap::new()),
            same_digit: Vec::new(),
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
        self
    }

    fn design(&self, target: usize, mask: u128) -> Option<Design> {
        let q = match self.params.quadratic {
            Quadratic::Off => 0,
            Quadratic::SameDigit => self.same_digit.get(target).copied().unwrap_or(0),
            Quadratic::All => mask,
        };
        self.rows.design_quadratic(target, mask, q)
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
        let p = pchip3(&ts, &hand)?;
        Some(
            hidden
                .clone()
                .map(|k| frames.to_world(k, p.eval(k as f64)))
                .collect(),
        )
    }

    /// The frames that train the whole-file fits: every `stride`-th, at most about
    /// [`FillParams::max_rows`] of them (neighbouring frames of a fast recording say
    /// nearly the same).
    fn whole_file_frames(&self) -> impl Iterator<Item = (usize, f64)> + use<> {
        (0..self.rows.len())
            .step_by(self.stride())
            .map(|k| (k, 1.0))
    }

    fn stride(&self) -> usize {
        self.rows.len().div_ceil(self.params.max_rows.max(1)).max(1)
    }

    fn whole_file(&self, key: (usize, u128)) -> Option<(Design, Gram)> {
        self.grams
            .borrow_mut()
            .entry(key)
            .or_insert_with(|| {
                let d = self.design(key.0, key.1)?;
                let g = self.rows.gram(&d, self.whole_file_frames());
                Some((d, g))
            })
            .clone()
    }

    /// The fit of `target` on the digits of `mask`, trained on the whole file or (`local`)
    /// the frames near `hidden`, never on `hidden` itself.
    fn fit_for(
        &self,
        target: usize,
        mask: u128,
        hidden: &Range<usize>,
        local: bool,
    ) -> Option<(Design, RidgeFit)> {
        let (d, gram) = if local {
            let d = self.design(target, mask)?;
            let sigma = (self.params.local_s * self.rate_hz).max(self.params.local_min_frames);
            let reach = (3.0 * sigma).ceil() as usize;
            let lo = hidden.start.saturating_sub(reach);
            let hi = (hidden.end + reach).min(self.rows.len());
            let weights = (lo..hi).filter(|k| !hidden.contains(k)).map(|k| {
                let dist = if k < hidden.start {
                    hidden.start - k
                } else {
                    k + 1 - hidden.end
                } as f64;
                (k, (-0.5 * (dist / sigma).powi(2)).exp())
            });
            let g = self.rows.gram(&d, weights);
            (d, g)
        } else {
            let (d, g) = self.whole_file((target, mask))?;
            let stride = self.stride();
            let g = self
                .rows
                .without(&d, &g, hidden.clone().filter(|k| k % stride == 0));
            (d, g)
        };
        let fit = self
            .rows
            .solve(&d, &gram, self.params.ridge_mm2, self.params.min_extra_rows)?;
        Some((d, fit))
    }

    /// The regression prediction of the hidden frames, in the world. The digits a frame may
    /// use are those seen in it and in `pattern` (per hidden frame: the gap's own pattern
    /// of seen digits, so that a stretch tried for cross-validation is predicted from what
    /// the gap itself has); `per_frame`: each frame from its own digits (one fit per
    /// distinct set), else every frame from the digits allowed throughout. Each fit's
    /// residual at the gap's ends is carried across it ([`FillParams::end_correction`]).
    fn ridge(
        &self,
        marker: usize,
        hidden: &Range<usize>,
        pattern: &[u128],
        local: bool,
        per_frame: bool,
    ) -> Option<Vec<DVec3>> {
        let target = self.rows.finger(marker)?;
        let (left, right) = self.knots(marker, hidden);
        let masks: Vec<u128> = hidden
            .clone()
            .zip(pattern)
            .map(|(k, p)| self.rows.mask(k) & p & !(1u128 << target))
            .collect();
        let all = masks.iter().fold(u128::MAX, |a, m| a & m);
        let mut by_mask: Vec<(u128, Design, RidgeFit, Correction)> = Vec::new();
        let frames = self.rows.hand_frames();
        let mut out = Vec::with_capacity(hidden.len());
        for (k, &m) in hidden.clone().zip(&masks) {
            let mask = if per_frame { m } else { all };
            if mask == 0 {
                return None;
            }
            let i = match by_mask.iter().position(|e| e.0 == mask) {
                Some(i) => i,
                None => {
                    let (d, fit) = self.fit_for(target, mask, hidden, local)?;
                    let c = self.correction(marker, &d, &fit, &left, &right)?;
                    by_mask.push((mask, d, fit, c));
                    by_mask.len() - 1
                }
            };
            let (_, d, fit, c) = &by_mask[i];
            out.push(frames.to_world(k, self.rows.predict(d, fit, k) + c.at(k)));
        }
        Some(out)
    }

    /// The residual (observed − predicted) of a fit at the knots that it can predict,
    /// carried across the gap.
    fn correction(
        &self,
        marker: usize,
        d: &Design,
        fit: &RidgeFit,
        left: &[usize],
        right: &[usize],
    ) -> Option<Correction> {
        let residual = |ks: &[usize]| -> Vec<(usize, DVec3)> {
            ks.iter()
                .filter(|&&k| self.rows.predicts(d, k))
                .filter_map(|&k| {
                    let h = self.rows.hand(k, marker)?;
                    Some((k, h - self.rows.predict(d, fit, k)))
                })
                .collect()
        };
        let (rl, rr) = (residual(left), residual(right));
        Some(
            match (
                self.params.end_correction,
                rl.last().copied(),
                rr.first().copied(),
            ) {
                (_, None, None) => Correction::Constant(DVec3::ZERO),
                (_, Some((_, r)), None) | (_, None, Some((_, r))) => Correction::Constant(r),
                (EndCorrection::Linear, Some(a), Some(b)) => Correction::Linear(a, b),
                (EndCorrection::Pchip, Some(_), Some(_)) => {
                    let all: Vec<(usize, DVec3)> = rl.iter().chain(&rr).copied().collect();
                    let ts: Vec<f64> = all.iter().map(|(k, _)| *k as f64).collect();
                    let ps: Vec<DVec3> = all.iter().map(|(_, r)| *r).collect();
                    Correction::Pchip(pchip3(&ts, &ps)?)
                }
            },
        )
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
        let smooth = |p: Option<Vec<DVec3>>| p.map(|p| self.smooth(marker, &hidden, p));
        match method {
            Method::Pchip => self.pchip(marker, &hidden),
            Method::Ridge => smooth(self.ridge(marker, &hidden, pattern, false, false)),
            Method::RidgeFrames => smooth(self.ridge(marker, &hidden, pattern, false, true)),
            Method::LocalRidge => smooth(self.ridge(marker, &hidden, pattern, true, false)),
            Method::Weighted => {
                let g = Gap {
                    start: hidden.start,
                    marker,
                    len: hidden.len(),
                };
                self.fill_gap(&g).map(|p| p.positions)
            }
            Method::RidgeBlend => {
                let a = self.ridge(marker, &hidden, pattern, false, false)?;
                let b = self.ridge(marker, &hidden, pattern, true, false)?;
                Some(a.iter().zip(&b).map(|(a, b)| (*a + *b) * 0.5).collect())
            }
        }
    }

    /// A centred moving average of `2 · FillParams::smooth_frames + 1` frames over the fill
    /// of `hidden`, the observed samples next to it taking part (so the ends still meet
    /// them): the regression's per-frame noise (it reads the other markers' noise) averaged.
    fn smooth(&self, marker: usize, hidden: &Range<usize>, p: Vec<DVec3>) -> Vec<DVec3> {
        let h = self.params.smooth_frames;
        if h == 0 || p.len() < 2 {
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
            .map(|k| {
                let (lo, hi) = (k.saturating_sub(h), (k + h + 1).min(n));
                let v: Vec<DVec3> = (lo..hi).filter_map(at).collect();
                v.iter().sum::<DVec3>() / v.len() as f64
            })
            .collect()
    }

    /// Observed stretches of `gap.len` frames of the gap's marker near it, with a seen
    /// frame either side, the digits seen throughout the gap seen throughout each, not
    /// touching the gap: nearest first, alternating sides.
    fn cv_windows(&self, gap: &Gap) -> Vec<Range<usize>> {
        let want = self.params.cv_windows;
        let n = self.rows.len();
        let radius = (self.params.cv_radius_s * self.rate_hz).round() as usize;
        let inputs = gap.frames().fold(u128::MAX, |m, k| m & self.rows.mask(k))
            & !(1u128 << self.rows.finger(gap.marker).unwrap_or(127));
        let none = 0..0;
        let ok = |a: usize| -> bool {
            let b = a + gap.len;
            a >= 1
                && b < n
                && (a - 1..=b).all(|k| self.seen(k, gap.marker, &none))
                && (a..b).all(|k| self.rows.mask(k) & inputs == inputs)
        };
        let mut out = Vec::new();
        let (mut left, mut right) = (gap.start.checked_sub(gap.len + 1), Some(gap.end() + 1));
        let near = |a: usize| a + radius >= gap.start && a <= gap.end() + radius;
        while out.len() < want && (left.is_some() || right.is_some()) {
            if let Some(a) = left {
                if !near(a) {
                    left = None;
                } else if ok(a) {
                    out.push(a..a + gap.len);
                    left = a.checked_sub(gap.len + 1);
                } else {
                    left = a.checked_sub(1);
                }
            }
            if out.len() >= want {
                break;
            }
            if let Some(a) = right {
                if !near(a) || a + gap.len >= n {
                    right = None;
                } else if ok(a) {
                    out.push(a..a + gap.len);
                    right = Some(a + gap.len + 1);
                } else {
                    right = Some(a + 1);
                }
            }
        }
        out
    }

    /// `method`'s predictions of `windows` (hidden one at a time); `None` when it cannot
    /// predict one of them.
    fn cv_predictions(
        &self,
        method: Method,
        marker: usize,
        windows: &[Range<usize>],
        pattern: &[u128],
    ) -> Option<Vec<Vec<DVec3>>> {
        windows
            .iter()
            .map(|w| self.predict(method, marker, w.clone(), pattern))
            .collect()
    }

    /// The mean error of predictions of `windows`, mm.
    fn cv_error(&self, marker: usize, windows: &[Range<usize>], preds: &[Vec<DVec3>]) -> f64 {
        let (mut sum, mut count) = (0.0, 0usize);
        for (w, p) in windows.iter().zip(preds) {
            for (k, p) in w.clone().zip(p) {
                if let Some(t) = self.rows.samples()[k][marker] {
                    sum += (*p - t).length();
                    count += 1;
                }
            }
        }
        sum / count.max(1) as f64
    }

    /// The fill of `gap`: with [`FillParams::method`] that method; otherwise each method
    /// that can predict the gap is tried on nearby observed stretches, and the gap gets the
    /// mean of the methods weighted by the inverse square of their error there
    /// ([`Method::Weighted`]; the best one alone with [`FillParams::combine`] off).
    /// `None` when no method can predict it (the marker unseen on both sides).
    pub fn fill_gap(&self, gap: &Gap) -> Option<Prediction> {
        let methods: Vec<Method> = match self.params.method {
            Some(m) => vec![m],
            None => Method::ALL.to_vec(),
        };
        let windows = if self.params.cv_windows > 0 {
            self.cv_windows(gap)
        } else {
            Vec::new()
        };
        let pattern: Vec<u128> = gap.frames().map(|k| self.rows.mask(k)).collect();
        // (method, gap prediction, window predictions, window error)
        let mut cands: Vec<Candidate> = Vec::new();
        let mut fallback: Option<(Method, Vec<DVec3>)> = None;
        let blend = methods.len() > 1 && methods.contains(&Method::RidgeBlend);
        for m in methods
            .into_iter()
            .filter(|&m| !(blend && m == Method::RidgeBlend))
        {
            let Some(positions) = self.predict(m, gap.marker, gap.frames(), &pattern) else {
                continue;
            };
            match (!windows.is_empty())
                .then(|| self.cv_predictions(m, gap.marker, &windows, &pattern))
                .flatten()
            {
                Some(cv) => {
                    let e = self.cv_error(gap.marker, &windows, &cv);
                    cands.push((m, positions, cv, e));
                }
                None => {
                    if fallback.is_none() {
                        fallback = Some((m, positions));
                    }
                }
            }
        }
        // The blend from the two regressions already made.
        let find = |m: Method| cands.iter().position(|c| c.0 == m);
        if let (true, Some(a), Some(b)) = (blend, find(Method::Ridge), find(Method::LocalRidge)) {
            let mean = |x: &[DVec3], y: &[DVec3]| -> Vec<DVec3> {
                x.iter().zip(y).map(|(x, y)| (*x + *y) * 0.5).collect()
            };
            let positions = mean(&cands[a].1, &cands[b].1);
            let cv: Vec<Vec<DVec3>> = cands[a]
                .2
                .iter()
                .zip(&cands[b].2)
                .map(|(x, y)| mean(x, y))
                .collect();
            let e = self.cv_error(gap.marker, &windows, &cv);
            cands.push((Method::RidgeBlend, positions, cv, e));
        }
        if cands.is_empty() {
            let (method, positions) = fallback?;
            return Some(Prediction {
                positions,
                method,
                estimated_error_mm: None,
            });
        }
        let best = (0..cands.len())
            .min_by(|&a, &b| cands[a].3.total_cmp(&cands[b].3))
            .unwrap_or(0);
        if !self.params.combine || cands.len() == 1 {
            let (method, positions, _, e) = cands.swap_remove(best);
            return Some(Prediction {
                positions,
                method,
                estimated_error_mm: Some(e),
            });
        }
        let floor = 1e-3;
        let w: Vec<f64> = cands
            .iter()
            .map(|c| 1.0 / c.3.max(floor).powf(self.params.combine_power))
            .collect();
        let total: f64 = w.iter().sum();
        let mix = |parts: Vec<&[DVec3]>| -> Vec<DVec3> {
            (0..parts[0].len())
                .map(|j| parts.iter().zip(&w).map(|(p, w)| p[j] * *w).sum::<DVec3>() / total)
                .collect()
        };
        let positions = mix(cands.iter().map(|c| c.1.as_slice()).collect());
        let cv: Vec<Vec<DVec3>> = (0..windows.len())
            .map(|i| mix(cands.iter().map(|c| c.2[i].as_slice()).collect()))
            .collect();
        Some(Prediction {
            positions,
            method: Method::Weighted,
            estimated_error_mm: Some(self.cv_error(gap.marker, &windows, &cv)),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
            let worst = gap
                .frames()
                .zip(&p)
                .map(|(k, p)| (*p - truth[k][4].unwrap()).length())
                .fold(0.0, f64::max);
            assert!(worst < 0.01, "{m:?}: {worst} mm");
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
}
