//! The per-gap choice: each method tried on nearby observed stretches of the same marker
//! and length (hidden as the gap is), and the methods mixed by their error there.

use std::ops::Range;

use handpose_kinematics::glam::DVec3;

use super::{Filler, Prediction};
use crate::gap::Gap;
use crate::params::Method;

/// A method's fill of a gap, its predictions of the stretches tried, and its error there.
type Candidate = (Method, Vec<DVec3>, Vec<Vec<DVec3>>, f64);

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
        method: Method,
        marker: usize,
        windows: &[Range<usize>],
        around: &Range<usize>,
        pattern: &[u128],
    ) -> Option<Vec<Vec<DVec3>>> {
        windows
            .iter()
            .map(|w| self.predict_near(method, marker, w.clone(), around, pattern))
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
        self.local.borrow_mut().clear();
        let windows = if self.params.cv_windows > 0 {
            self.cv_windows(gap)
        } else {
            Vec::new()
        };
        let (mut cands, fallback) = self.candidates(gap, &windows);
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
        Some(self.weighted(gap.marker, &windows, &cands))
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
                .then(|| self.cv_predictions(m, gap.marker, windows, &gap.frames(), &pattern))
                .flatten()
            {
                Some(cv) => {
                    let e = self.cv_error(gap.marker, windows, &cv);
                    cands.push((m, positions, cv, e));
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
            cands.push((Method::RidgeBlend, positions, cv, e));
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
        if self.params.median_member && self.params.combine && cands.len() >= 3 {
            let positions = median_of(cands.iter().map(|c| c.1.as_slice()).collect());
            let cv: Vec<Vec<DVec3>> = (0..windows.len())
                .map(|i| median_of(cands.iter().map(|c| c.2[i].as_slice()).collect()))
                .collect();
            let e = self.cv_error(gap.marker, windows, &cv);
            cands.push((Method::Weighted, positions, cv, e));
        }
        (cands, fallback)
    }

    /// The mean of `cands` weighted by the inverse of their error on `windows` (power
    /// [`FillParams::combine_power`](crate::FillParams::combine_power)), with the mix's own
    /// error there.
    fn weighted(&self, marker: usize, windows: &[Range<usize>], cands: &[Candidate]) -> Prediction {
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
        Prediction {
            positions,
            method: Method::Weighted,
            estimated_error_mm: Some(self.cv_error(marker, windows, &cv)),
        }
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
