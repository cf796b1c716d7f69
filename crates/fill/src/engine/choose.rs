//! The per-gap choice: each method tried on nearby observed stretches of the same marker
//! and length (hidden as the gap is), and the methods mixed by their error there.

use std::ops::Range;

use handpose_kinematics::glam::DVec3;

use super::regress::Scratch;
use super::{Filler, Member, Prediction, StretchScore};
use crate::gap::Gap;
use crate::params::Method;

/// A method's fill of a gap, its predictions of the stretches tried, its error there (scaled
/// by the partners), and that error before the partners' scaling.
type Candidate = (Method, Vec<DVec3>, Vec<Vec<DVec3>>, f64, f64);

impl Filler<'_> {
    /// Observed stretches of `gap.len` frames of the gap's marker near it, with a seen
    /// frame either side, the digits seen throughout the gap seen throughout each, at least
    /// [`FillParams::cv_gap_s`](crate::FillParams::cv_gap_s) from the gap: nearest first,
    /// alternating sides.
    pub(super) fn cv_windows(&self, gap: &Gap) -> Vec<Range<usize>> {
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
        let sep = (self.params.cv_gap_s * self.rate_hz).round() as usize;
        let (mut left, mut right) = (
            gap.start.checked_sub(gap.len + 1 + sep),
            Some(gap.end() + 1 + sep),
        );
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

    /// `method`'s predictions of `windows` (hidden one at a time), the local fits weighted
    /// about the gap `around` as the gap's own fill is; `None` when it cannot predict one
    /// of them.
    pub(super) fn cv_predictions(
        &self,
        scratch: &Scratch,
        method: Method,
        marker: usize,
        windows: &[Range<usize>],
        around: &Range<usize>,
        pattern: &[u128],
    ) -> Option<Vec<Vec<DVec3>>> {
        windows
            .iter()
            .map(|w| self.predict_near(scratch, method, marker, w.clone(), around, pattern))
            .collect()
    }

    /// The mean error of predictions of `windows`, mm.
    pub(super) fn cv_error(
        &self,
        marker: usize,
        windows: &[Range<usize>],
        preds: &[Vec<DVec3>],
    ) -> f64 {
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

    /// The fill of `gap`: with [`FillParams::method`](crate::FillParams::method) that
    /// method; otherwise each method that can predict the gap is tried on nearby observed
    /// stretches, and the gap gets the mean of the methods weighted by the inverse square of
    /// their error there ([`Method::Weighted`]; the best one alone with
    /// [`FillParams::combine`](crate::FillParams::combine) off). `None` when no method can
    /// predict it (the marker unseen on both sides).
    pub fn fill_gap(&self, gap: &Gap) -> Option<Prediction> {
        let windows = if self.params.cv_windows > 0 {
            self.cv_windows(gap)
        } else {
            Vec::new()
        };
        let (mut cands, fallback) = self.candidates(gap, &windows);
        let move_mm = self.move_across(gap.marker, &gap.frames());
        if cands.is_empty() {
            let (method, positions) = fallback?;
            return Some(Prediction {
                positions,
                method,
                estimated_error_mm: None,
                stretch_error_mm: None,
                stretches: Vec::new(),
                move_mm,
                members: Vec::new(),
            });
        }
        let best = (0..cands.len())
            .min_by(|&a, &b| cands[a].3.total_cmp(&cands[b].3))
            .unwrap_or(0);
        if !self.params.combine || cands.len() == 1 {
            let (method, positions, cv, e, _) = cands.swap_remove(best);
            return Some(Prediction {
                positions,
                method,
                estimated_error_mm: Some(e),
                stretch_error_mm: Some(e),
                stretches: self.stretch_scores(gap.marker, &windows, &cv),
                move_mm,
                members: Vec::new(),
            });
        }
        Some(self.weighted(gap.marker, &windows, &cands, move_mm))
    }

    /// How far `marker` moved in the back-of-hand frame between the seen frames either
    /// side of `hidden`, mm (`None` unless both are seen).
    fn move_across(&self, marker: usize, hidden: &Range<usize>) -> Option<f64> {
        let before = self.rows.hand(hidden.start.checked_sub(1)?, marker)?;
        if hidden.end >= self.rows.len() {
            return None;
        }
        let after = self.rows.hand(hidden.end, marker)?;
        Some((after - before).length())
    }

    /// The fill's score on each of `windows` from its predictions `preds` there.
    fn stretch_scores(
        &self,
        marker: usize,
        windows: &[Range<usize>],
        preds: &[Vec<DVec3>],
    ) -> Vec<StretchScore> {
        windows
            .iter()
            .zip(preds)
            .filter_map(|(w, p)| {
                Some(StretchScore {
                    move_mm: self.move_across(marker, w)?,
                    error_mm: self.cv_error(
                        marker,
                        std::slice::from_ref(w),
                        std::slice::from_ref(p),
                    ),
                })
            })
            .collect()
    }

    /// Each method's prediction of `gap` and of `windows` with its error there (the blend
    /// from the two regressions already made; with
    /// [`FillParams::distinct_mix`](crate::FillParams::distinct_mix) a method predicting
    /// exactly what an earlier one does left out; with
    /// [`FillParams::median_member`](crate::FillParams::median_member) their median added,
    /// tagged [`Method::Weighted`]), and the first method that could predict the gap but
    /// not every window.
    fn candidates(
        &self,
        gap: &Gap,
        windows: &[Range<usize>],
    ) -> (Vec<Candidate>, Option<(Method, Vec<DVec3>)>) {
        let methods: Vec<Method> = match self.params.method {
            Some(m) => vec![m],
            None => Method::ALL.to_vec(),
        };
        let pattern: Vec<u128> = gap.frames().map(|k| self.rows.mask(k)).collect();
        // The gap's local fits: made for its own fill, reused by its stretches and partners.
        let scratch = Scratch::default();
        let mut cands: Vec<Candidate> = Vec::new();
        let mut fallback: Option<(Method, Vec<DVec3>)> = None;
        let blend = methods.len() > 1 && methods.contains(&Method::RidgeBlend);
        for m in methods
            .into_iter()
            .filter(|&m| !(blend && m == Method::RidgeBlend))
        {
            let Some(positions) = self.predict_near(
                &scratch,
                m,
                gap.marker,
                gap.frames(),
                &gap.frames(),
                &pattern,
            ) else {
                continue;
            };
            match (!windows.is_empty())
                .then(|| {
                    self.cv_predictions(&scratch, m, gap.marker, windows, &gap.frames(), &pattern)
                })
                .flatten()
            {
                Some(cv) => {
                    let e = self.cv_error(gap.marker, windows, &cv);
                    cands.push((m, positions, cv, e, e));
                }
                None => {
                    if fallback.is_none() {
                        fallback = Some((m, positions));
                    }
                }
            }
        }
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
            let e = self.cv_error(gap.marker, windows, &cv);
            cands.push((Method::RidgeBlend, positions, cv, e, e));
        }
        if self.params.distinct_mix {
            let mut i = 1;
            while i < cands.len() {
                if cands[..i]
                    .iter()
                    .any(|c| c.1 == cands[i].1 && c.2 == cands[i].2)
                {
                    cands.remove(i);
                } else {
                    i += 1;
                }
            }
        }
        let median = self.params.median_member && self.params.combine && cands.len() >= 3;
        if median {
            let positions = median_of(cands.iter().map(|c| c.1.as_slice()).collect());
            let cv: Vec<Vec<DVec3>> = (0..windows.len())
                .map(|i| median_of(cands.iter().map(|c| c.2[i].as_slice()).collect()))
                .collect();
            let e = self.cv_error(gap.marker, windows, &cv);
            cands.push((Method::Weighted, positions, cv, e, e));
        }
        if self.params.partner_weight > 0.0 && cands.len() >= 2 {
            self.scale_by_partners(&scratch, gap, &pattern, &mut cands, median);
        }
        (cands, fallback)
    }

    /// The digit markers tried on the gap's own frames
    /// ([`FillParams::partner_weight`](crate::FillParams::partner_weight)), seen throughout
    /// the gap and in the frame either side, with their weight: the other markers of the
    /// gap's digit 1, the other digits' markers
    /// [`FillParams::partner_others`](crate::FillParams::partner_others).
    fn partners(&self, gap: &Gap) -> Vec<(usize, f64)> {
        let Some(c) = self.rows.finger(gap.marker) else {
            return Vec::new();
        };
        let f = self.rows.fingers();
        let same = self.same_digit.get(c).copied().unwrap_or(0);
        let none = 0..0;
        (0..f.len())
            .filter(|&j| j != c)
            .map(|j| {
                let w = if same >> j & 1 == 1 {
                    1.0
                } else {
                    self.params.partner_others
                };
                (f[j], w)
            })
            .filter(|&(m, w)| {
                w > 0.0
                    && gap.start >= 1
                    && gap.end() < self.rows.len()
                    && (gap.start - 1..=gap.end()).all(|k| self.seen(k, m, &none))
            })
            .collect::<Vec<_>>()
            .pipe_nearest(self, gap)
    }

    /// Each candidate's error on the stretches scaled by how well its method reproduces the
    /// gap's [`Filler::partners`] over the gap's frames (each hidden there, the gap's marker
    /// not an input), relative to the other methods: times (its error there / the
    /// geometric mean of the methods' errors there) to the power
    /// [`FillParams::partner_weight`](crate::FillParams::partner_weight), averaged in logs
    /// over the partners with their weights. The median member (last, with `median`) is the median of the
    /// methods' predictions of the partner; a method that cannot predict a partner keeps
    /// its error for that partner.
    fn scale_by_partners(
        &self,
        scratch: &Scratch,
        gap: &Gap,
        pattern: &[u128],
        cands: &mut [Candidate],
        median: bool,
    ) {
        let partners = self.partners(gap);
        if partners.is_empty() {
            return;
        }
        let own = self
            .rows
            .finger(gap.marker)
            .map_or(u128::MAX, |c| !(1u128 << c));
        let pattern: Vec<u128> = pattern.iter().map(|p| p & own).collect();
        let singles = cands.len() - usize::from(median);
        let mut log_scale = vec![0.0; cands.len()];
        let mut total = 0.0;
        let hidden = [gap.frames()];
        for &(p, weight) in &partners {
            let mut preds: Vec<Option<Vec<DVec3>>> = Vec::with_capacity(cands.len());
            for c in &cands[..singles] {
                let find = |m: Method| {
                    let i = cands.iter().position(|c| c.0 == m)?;
                    preds.get(i)?.as_ref()
                };
                // The blend from the two predictions already made, as in the candidates.
                let q = match (c.0, find(Method::Ridge), find(Method::LocalRidge)) {
                    (Method::RidgeBlend, Some(a), Some(b)) => {
                        Some(a.iter().zip(b).map(|(a, b)| (*a + *b) * 0.5).collect())
                    }
                    _ => self.predict_near(scratch, c.0, p, gap.frames(), &gap.frames(), &pattern),
                };
                preds.push(q);
            }
            if median {
                let have: Vec<&[DVec3]> = preds.iter().flatten().map(|v| v.as_slice()).collect();
                preds.push((have.len() >= 3).then(|| median_of(have)));
            }
            let logs: Vec<Option<f64>> = preds
                .iter()
                .map(|q| {
                    let q = q.as_ref()?;
                    let e = self.cv_error(p, &hidden, std::slice::from_ref(q));
                    Some(e.max(1e-3).ln())
                })
                .collect();
            let known: Vec<f64> = logs.iter().flatten().copied().collect();
            if known.len() < 2 {
                continue;
            }
            let mean = known.iter().sum::<f64>() / known.len() as f64;
            for (s, l) in log_scale.iter_mut().zip(&logs) {
                if let Some(l) = l {
                    *s += weight * (l - mean);
                }
            }
            total += weight;
        }
        if total > 0.0 {
            let beta = self.params.partner_weight / total;
            for (c, s) in cands.iter_mut().zip(&log_scale) {
                c.3 *= (beta * s).exp();
            }
        }
    }

    /// The mean of `cands` weighted by the inverse of their error on `windows` (power
    /// [`FillParams::combine_power`](crate::FillParams::combine_power)), with the mix's own
    /// error there; `move_mm` the gap's [`Prediction::move_mm`].
    fn weighted(
        &self,
        marker: usize,
        windows: &[Range<usize>],
        cands: &[Candidate],
        move_mm: Option<f64>,
    ) -> Prediction {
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
        let members = cands
            .iter()
            .zip(&w)
            .map(|(c, w)| Member {
                method: c.0,
                positions: c.1.clone(),
                stretch_mm: c.4,
                estimate_mm: c.3,
                weight: w / total,
            })
            .collect();
        let e = self.cv_error(marker, windows, &cv);
        Prediction {
            positions,
            method: Method::Weighted,
            estimated_error_mm: Some(e),
            stretch_error_mm: Some(e),
            stretches: self.stretch_scores(marker, windows, &cv),
            move_mm,
            members,
        }
    }
}

/// The partners kept ([`FillParams::partner_max`](crate::FillParams::partner_max)):
/// the gap's digit's own first, then the others nearest the gap's marker in the
/// back-of-hand frame of the frame before the gap.
trait NearestPartners {
    fn pipe_nearest(self, f: &Filler<'_>, gap: &Gap) -> Vec<(usize, f64)>;
}

impl NearestPartners for Vec<(usize, f64)> {
    fn pipe_nearest(mut self, f: &Filler<'_>, gap: &Gap) -> Vec<(usize, f64)> {
        let max = f.params.partner_max;
        if max == 0 || self.len() <= max {
            return self;
        }
        let at = gap.start - 1;
        let Some(here) = f.rows.hand(at, gap.marker) else {
            return self;
        };
        let key = |&(m, w): &(usize, f64)| {
            let d = f
                .rows
                .hand(at, m)
                .map_or(f64::INFINITY, |p| (p - here).length());
            (if w >= 1.0 { 0 } else { 1 }, d)
        };
        self.sort_by(|a, b| {
            let (ka, kb) = (key(a), key(b));
            ka.0.cmp(&kb.0).then(ka.1.total_cmp(&kb.1))
        });
        self.truncate(max);
        self
    }
}

/// The median of `parts` (equally long) frame by frame and coordinate by coordinate: the
/// mean of the middle two of an even count.
fn median_of(parts: Vec<&[DVec3]>) -> Vec<DVec3> {
    let mut v = vec![0.0; parts.len()];
    let n = parts.len();
    (0..parts[0].len())
        .map(|j| {
            let mut c = |f: fn(&DVec3) -> f64| {
                for (x, p) in v.iter_mut().zip(&parts) {
                    *x = f(&p[j]);
                }
                v.sort_by(f64::total_cmp);
                if n % 2 == 1 {
                    v[n / 2]
                } else {
                    0.5 * (v[n / 2 - 1] + v[n / 2])
                }
            };
            DVec3::new(c(|p| p.x), c(|p| p.y), c(|p| p.z))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::FillParams;

    /// Three palm markers fixed, two digit markers coupled with a slow drift, every marker
    /// seen but in the gap: the per-frame whole-file fit is the whole-file fit.
    fn recording(n: usize) -> Vec<Vec<Option<DVec3>>> {
        (0..n)
            .map(|k| {
                let t = k as f64 * 0.01;
                let a = DVec3::new(10.0 * t.sin(), 5.0 * (1.3 * t).cos(), 2.0 * (0.7 * t).sin());
                let b =
                    DVec3::new(a.x * a.y * 0.1, 0.5 * a.z + 3.0, a.x - a.y) + DVec3::X * 0.1 * t;
                vec![
                    Some(DVec3::ZERO),
                    Some(DVec3::new(50.0, 0.0, 0.0)),
                    Some(DVec3::new(0.0, 40.0, 0.0)),
                    Some(a + DVec3::new(100.0, 0.0, 0.0)),
                    Some(b + DVec3::new(120.0, 0.0, 0.0)),
                ]
            })
            .collect()
    }

    /// [`recording`] of 1500 frames with marker 4 hidden in frames 700..720, and that gap.
    fn gapped_recording() -> (Vec<Vec<Option<DVec3>>>, Gap) {
        let mut s = recording(1500);
        let gap = Gap {
            start: 700,
            marker: 4,
            len: 20,
        };
        for k in gap.frames() {
            s[k][4] = None;
        }
        (s, gap)
    }

    #[test]
    fn a_method_predicting_what_an_earlier_one_does_enters_the_mix_once() {
        let (s, gap) = gapped_recording();
        let count = |distinct: bool| {
            let params = FillParams {
                distinct_mix: distinct,
                ..FillParams::default()
            };
            let f = Filler::new(&s, 100.0, &[0, 1, 2], &[3, 4], params);
            let windows = f.cv_windows(&gap);
            assert_eq!(windows.len(), 4);
            let (cands, _) = f.candidates(&gap, &windows);
            let has = |m: Method| cands.iter().any(|c| c.0 == m);
            let same = (0..cands.len())
                .flat_map(|i| (0..i).map(move |j| (i, j)))
                .filter(|&(i, j)| cands[i].1 == cands[j].1 && cands[i].2 == cands[j].2)
                .count();
            (has(Method::Ridge), has(Method::RidgeFrames), same)
        };
        assert_eq!(count(false), (true, true, 1));
        assert_eq!(count(true), (true, false, 0));
    }

    #[test]
    fn partners_are_the_digit_markers_seen_throughout_the_gap() {
        let (mut s, gap) = gapped_recording();
        let f = Filler::new(&s, 100.0, &[0, 1, 2], &[3, 4], FillParams::default());
        assert_eq!(f.partners(&gap), vec![(3, 1.0)]);
        // The other digits' markers left out: marker 3 is on no digit with marker 4.
        let only_own = FillParams {
            partner_others: 0.0,
            ..FillParams::default()
        };
        let f = Filler::new(&s, 100.0, &[0, 1, 2], &[3, 4], only_own);
        assert!(f.partners(&gap).is_empty());
        // Marker 3 hidden in one frame of the gap, or in the frame after it: no partner.
        for k in [710, gap.end()] {
            let mut t = s.clone();
            t[k][3] = None;
            let f = Filler::new(&t, 100.0, &[0, 1, 2], &[3, 4], FillParams::default());
            assert!(f.partners(&gap).is_empty(), "hidden at {k}");
        }
        s[gap.end() + 1][3] = None;
        let f = Filler::new(&s, 100.0, &[0, 1, 2], &[3, 4], FillParams::default());
        assert_eq!(f.partners(&gap), vec![(3, 1.0)]);
    }

    #[test]
    fn the_partners_rescale_the_errors_about_their_geometric_mean() {
        // Marker 3 with a fast wobble of its own (the methods reproduce it unequally) and
        // a third digit marker 5 to predict it from when the gap's marker is not an input.
        let (mut s, gap) = gapped_recording();
        for (k, f) in s.iter_mut().enumerate() {
            let t = k as f64 * 0.01;
            let a = f[3].unwrap();
            f[3] = Some(a + DVec3::new(2.0, 1.0, 0.0) * (40.0 * t).sin());
            f.push(Some(DVec3::new(0.5 * a.y, a.x + (0.3 * t).cos(), 60.0)));
        }
        let cands = |beta: f64| {
            let params = FillParams {
                partner_weight: beta,
                ..FillParams::default()
            };
            let f = Filler::new(&s, 100.0, &[0, 1, 2], &[3, 4, 5], params);
            assert_eq!(f.partners(&gap), vec![(3, 1.0), (5, 1.0)]);
            let windows = f.cv_windows(&gap);
            f.candidates(&gap, &windows).0
        };
        let (off, on, twice) = (cands(0.0), cands(1.0), cands(2.0));
        assert_eq!(off.len(), on.len());
        assert!(off.len() >= 3);
        let logs: Vec<f64> = off.iter().zip(&on).map(|(a, b)| (b.3 / a.3).ln()).collect();
        // The fills are the same (but for the rounding of the local fits, cut from the
        // shared Gram when the partners are on); only the errors move, about their
        // geometric mean.
        for (a, b) in off.iter().zip(&on) {
            assert_eq!(a.0, b.0);
            let moved = a.1.iter().zip(&b.1).map(|(p, q)| (*p - *q).length());
            assert!(moved.fold(0.0, f64::max) < 1e-9, "{:?}", a.0);
        }
        assert!(logs.iter().sum::<f64>().abs() < 1e-9, "{logs:?}");
        assert!(logs.iter().any(|l| l.abs() > 1e-3), "{logs:?}");
        // The power scales the logs.
        for ((a, b), l) in off.iter().zip(&twice).zip(&logs) {
            assert!(((b.3 / a.3).ln() - 2.0 * l).abs() < 1e-9);
        }
    }

    #[test]
    fn the_median_is_taken_frame_by_frame_and_coordinate_by_coordinate() {
        let a = [DVec3::new(1.0, 9.0, 0.0), DVec3::new(4.0, 0.0, 2.0)];
        let b = [DVec3::new(3.0, 5.0, 7.0), DVec3::new(2.0, 1.0, 1.0)];
        let c = [DVec3::new(2.0, 6.0, 1.0), DVec3::new(8.0, 3.0, 5.0)];
        let d = [DVec3::new(0.0, 7.0, 3.0), DVec3::new(6.0, 2.0, 9.0)];
        assert_eq!(
            median_of(vec![&a, &b, &c]),
            vec![DVec3::new(2.0, 6.0, 1.0), DVec3::new(4.0, 1.0, 2.0)]
        );
        assert_eq!(
            median_of(vec![&a, &b, &c, &d]),
            vec![DVec3::new(1.5, 6.5, 2.0), DVec3::new(5.0, 1.5, 3.5)]
        );
    }

    #[test]
    fn the_members_are_the_mix_weight_for_weight() {
        let (s, gap) = gapped_recording();
        let f = Filler::new(&s, 100.0, &[0, 1, 2], &[3, 4], FillParams::default());
        let p = f.fill_gap(&gap).unwrap();
        assert_eq!(p.method, Method::Weighted);
        assert!(p.members.len() >= 3);
        let total: f64 = p.members.iter().map(|m| m.weight).sum();
        assert!((total - 1.0).abs() < 1e-12, "{total}");
        for (j, q) in p.positions.iter().enumerate() {
            let mix: DVec3 = p.members.iter().map(|m| m.positions[j] * m.weight).sum();
            assert!((mix - *q).length() < 1e-9, "frame {j}: {mix} against {q}");
        }
        // The partners only scale the stretches' error.
        assert!(
            p.members
                .iter()
                .all(|m| m.stretch_mm > 0.0 && m.estimate_mm > 0.0)
        );
        // One method alone: no members.
        let one = FillParams {
            combine: false,
            ..FillParams::default()
        };
        let f = Filler::new(&s, 100.0, &[0, 1, 2], &[3, 4], one);
        assert!(f.fill_gap(&gap).unwrap().members.is_empty());
    }

    #[test]
    fn the_median_member_enters_the_mix_once_with_its_own_error() {
        let (s, gap) = gapped_recording();
        let cands = |median: bool| {
            let params = FillParams {
                median_member: median,
                ..FillParams::default()
            };
            let f = Filler::new(&s, 100.0, &[0, 1, 2], &[3, 4], params);
            let windows = f.cv_windows(&gap);
            f.candidates(&gap, &windows).0
        };
        let (without, with) = (cands(false), cands(true));
        assert!(without.len() >= 3);
        assert_eq!(with.len(), without.len() + 1);
        let m = with.last().unwrap();
        assert_eq!(m.0, Method::Weighted);
        let parts: Vec<&[DVec3]> = without.iter().map(|c| c.1.as_slice()).collect();
        assert_eq!(m.1, median_of(parts));
        assert!(m.3.is_finite() && m.3 >= 0.0);
    }
}
