//! Toggles that two markers make together. A marker's reconstruction that sits shifted for
//! a run of frames and comes back (a camera losing sight of it: a toggle) would be carried
//! by the regressions into the fills of the markers regressed on it. The short ones are
//! taken out of what the fill reads ([`crate::despike`]); a longer one is taken for a toggle
//! only when another marker follows it: the same cameras often lose sight of a neighbour at
//! the same frames (the real recording's ring and middle tips toggle together about twenty
//! times, by about 9 and 6 mm, always along the same lines). So per marker, the other
//! marker whose toggles best predict its own displacement at those frames (a rank-one map
//! fitted over the file, kept when it predicts them leave-one-out) is its partner: the
//! partner's toggles that it follows are taken out of both markers' reading, and put back
//! into the marker's fill of a gap, at the frames they happen.

use std::ops::Range;

use handpose_kinematics::glam::{DMat3, DVec3};

use crate::FillParams;
use crate::despike::{Run, despike_runs};
use crate::gap::Gap;

/// The least number of a partner's toggles at which the marker is seen, to learn from.
const MIN_EVENTS: usize = 4;

/// The least root-mean-square displacement of the marker at them, mm: a marker that does
/// not move with them (the reconstruction's noise is about 0.1 mm) does not follow them.
const MIN_MM: f64 = 0.5;

/// A marker's partner: the marker whose toggles it follows, and where.
#[derive(Debug, Clone, PartialEq)]
struct Partner {
    /// The partner's column.
    marker: usize,
    /// The partner's toggles the marker follows (at each end either unseen or displaced
    /// as the map says): the frames, and how far they put the marker off.
    lends: Vec<(Range<usize>, DVec3)>,
}

/// Per marker, its partner in toggling (if one predicts its displacements), and every
/// marker's toggles.
#[derive(Debug, Clone)]
pub(crate) struct CoToggles {
    partners: Vec<Option<Partner>>,
    /// Per marker, the runs found (up to [`FillParams::toggle_frames`] long): the frames
    /// and how far they were off.
    runs: Vec<Vec<(Range<usize>, DVec3)>>,
}

/// The displacement of `x` at frame `f` (between `f − 1` and `f`) beyond its velocity
/// either side, over three frames (a toggle may take two): `None` unless seen at
/// `f − 3 ..= f + 2`.
fn displacement(x: &[Option<DVec3>], f: usize) -> Option<DVec3> {
    let at = |k: usize| x.get(k).copied().flatten();
    let a = f.checked_sub(3)?;
    let (p0, p1, p2, p3) = (at(a)?, at(a + 1)?, at(f + 1)?, at(f + 2)?);
    let v = ((p1 - p0) + (p3 - p2)) * 0.5;
    Some(p2 - p1 - v * 3.0)
}

/// A rank-one map `y ≈ (x · u) w` fitted to (partner toggle `x`, displacement `y`) pairs.
struct LineFit {
    /// The toggles' common line (unit).
    u: DVec3,
    /// The displacement per millimetre along it.
    w: DVec3,
    /// The pairs it was fitted to (those it misses by more than `limit` left out).
    kept: Vec<(DVec3, DVec3)>,
    /// How far it may miss a pair, mm.
    limit: f64,
}

/// The rank-one map `y ≈ (x · u) w` over `pairs` (x, y): `u` the toggles' common line
/// (their sign-aligned mean direction), `w` the least-squares displacement per millimetre
/// along it, refitted without the pairs it misses by more than three times their median
/// (a toggle of the marker's own at the same frame, another camera's), at least 0.5 mm.
fn fit_map(pairs: &[(DVec3, DVec3)]) -> Option<LineFit> {
    let first = pairs
        .iter()
        .max_by(|a, b| a.0.length().total_cmp(&b.0.length()))?
        .0;
    let u = pairs
        .iter()
        .map(|p| p.0 * p.0.dot(first).signum())
        .sum::<DVec3>()
        .try_normalize()?;
    let line = |kept: &[(DVec3, DVec3)]| -> Option<DVec3> {
        let ss: f64 = kept.iter().map(|p| p.0.dot(u).powi(2)).sum();
        (ss > 1e-12).then(|| kept.iter().map(|p| p.1 * p.0.dot(u)).sum::<DVec3>() / ss)
    };
    let w = line(pairs)?;
    let misses: Vec<f64> = pairs
        .iter()
        .map(|p| (p.1 - w * p.0.dot(u)).length())
        .collect();
    let mut sorted = misses.clone();
    let h = sorted.len() / 2;
    let limit = (3.0 * *sorted.select_nth_unstable_by(h, f64::total_cmp).1).max(0.5);
    let kept: Vec<(DVec3, DVec3)> = pairs
        .iter()
        .zip(misses)
        .filter(|(_, m)| *m <= limit)
        .map(|(p, _)| *p)
        .collect();
    let w = line(&kept)?;
    Some(LineFit { u, w, kept, limit })
}

/// `a bᵀ`.
fn outer(a: DVec3, b: DVec3) -> DMat3 {
    DMat3::from_cols(a * b.x, a * b.y, a * b.z)
}

impl CoToggles {
    /// Learned from `samples[frame][marker]` (as recorded) and the `runs` taken out of it;
    /// a partner kept when its map predicts the marker's displacements at the partner's
    /// toggles, each left out in turn, to within `1 − min_r2` of their squared size.
    pub(crate) fn learn(samples: &[Vec<Option<DVec3>>], runs: &[Run], min_r2: f64) -> CoToggles {
        let markers = samples.first().map_or(0, Vec::len);
        let mut own = vec![Vec::new(); markers];
        let mut toggles = vec![Vec::new(); markers];
        for r in runs {
            own[r.marker].push((r.frames.clone(), r.offset));
            toggles[r.marker].push((r.frames.start, r.offset));
            toggles[r.marker].push((r.frames.end, -r.offset));
        }
        if min_r2 > 1.0 {
            return CoToggles {
                partners: vec![None; markers],
                runs: own,
            };
        }
        let partners = (0..markers)
            .map(|t| {
                let x: Vec<Option<DVec3>> = samples.iter().map(|f| f[t]).collect();
                let mut best: Option<(f64, Partner)> = None;
                for (o, events) in toggles.iter().enumerate() {
                    if o == t {
                        continue;
                    }
                    let pairs: Vec<(DVec3, DVec3)> = events
                        .iter()
                        .filter_map(|&(f, d)| Some((d, displacement(&x, f)?)))
                        .collect();
                    let Some((r2, map, limit)) = Self::score(&pairs) else {
                        continue;
                    };
                    if r2 < min_r2 || best.as_ref().is_some_and(|b| r2 <= b.0) {
                        continue;
                    }
                    let follows = |f: usize, d: DVec3| {
                        displacement(&x, f).is_none_or(|y| (y - map * d).length() <= limit)
                    };
                    let lends = own[o]
                        .iter()
                        .filter(|(frames, d)| follows(frames.start, *d) && follows(frames.end, -*d))
                        .map(|(frames, d)| (frames.clone(), map * *d))
                        .collect();
                    best = Some((r2, Partner { marker: o, lends }));
                }
                best.map(|b| b.1)
            })
            .collect();
        CoToggles {
            partners,
            runs: own,
        }
    }

    /// The leave-one-out R² of the map over `pairs` (partner toggle, displacement; the
    /// pairs it keeps), the map fitted to them all and how far it may miss one.
    fn score(pairs: &[(DVec3, DVec3)]) -> Option<(f64, DMat3, f64)> {
        if pairs.len() < MIN_EVENTS {
            return None;
        }
        let LineFit { u, w, kept, limit } = fit_map(pairs)?;
        if kept.len() < MIN_EVENTS {
            return None;
        }
        let total: f64 = kept.iter().map(|p| p.1.length_squared()).sum();
        if total < MIN_MM * MIN_MM * kept.len() as f64 {
            return None;
        }
        // Each pair left out of the line's least squares in closed form (the line `u` and
        // the pairs kept held): linear in the number of toggles.
        let sy: DVec3 = kept.iter().map(|p| p.1 * p.0.dot(u)).sum();
        let ss: f64 = kept.iter().map(|p| p.0.dot(u).powi(2)).sum();
        let mut missed = 0.0;
        for (x, y) in &kept {
            let s = x.dot(u);
            let rest = ss - s * s;
            if rest <= 1e-12 {
                return None;
            }
            missed += (*y - (sy - *y * s) / rest * s).length_squared();
        }
        Some((1.0 - missed / total.max(1e-12), outer(w, u), limit))
    }

    /// How far marker `t`'s partner's toggles put `t` off at frame `k` (zero without a
    /// partner or outside its toggles).
    fn lent(&self, t: usize, k: usize) -> DVec3 {
        let Some(p) = self.partners.get(t).and_then(Option::as_ref) else {
            return DVec3::ZERO;
        };
        p.lends
            .iter()
            .find(|(frames, _)| frames.contains(&k))
            .map_or(DVec3::ZERO, |(_, d)| *d)
    }

    /// What the fill reads: `despiked[frame][marker]` (the samples with the short runs
    /// `short` taken out) less this file's longer toggles that another marker follows (a
    /// longer shift seen by one marker alone may be its motion) where they do not overlap
    /// a short one, and less the partners' toggles wherever a marker's own were not taken
    /// out.
    pub(crate) fn reading(
        &self,
        despiked: &[Vec<Option<DVec3>>],
        short: &[Run],
    ) -> Vec<Vec<Option<DVec3>>> {
        let followed = |m: usize, frames: &Range<usize>| {
            self.partners
                .iter()
                .flatten()
                .any(|p| p.marker == m && p.lends.iter().any(|l| l.0 == *frames))
        };
        let overlaps = |m: usize, frames: &Range<usize>| {
            short.iter().any(|r| {
                r.marker == m && r.frames.start < frames.end && frames.start < r.frames.end
            })
        };
        let long: Vec<Vec<(Range<usize>, DVec3)>> = (0..self.runs.len())
            .map(|m| {
                self.runs[m]
                    .iter()
                    .filter(|(frames, _)| followed(m, frames) && !overlaps(m, frames))
                    .cloned()
                    .collect()
            })
            .collect();
        let mut out = despiked.to_vec();
        for (m, runs) in long.iter().enumerate() {
            for (frames, d) in runs {
                for f in &mut out[frames.clone()] {
                    if let Some(p) = f[m].as_mut() {
                        *p -= *d;
                    }
                }
            }
        }
        // Each marker's own runs taken out: the partner's are not taken out over them.
        let mut own = long;
        for r in short {
            own[r.marker].push((r.frames.clone(), r.offset));
        }
        for t in (0..self.partners.len()).filter(|&t| self.partners[t].is_some()) {
            for (k, f) in out.iter_mut().enumerate() {
                let inside = own[t].iter().any(|(frames, _)| frames.contains(&k));
                if let (Some(p), false) = (f[t].as_mut(), inside) {
                    *p -= self.lent(t, k);
                }
            }
        }
        out
    }

    /// What `gap`'s fill (made from the reading without the toggles, [`CoToggles::reading`])
    /// gets back per missing frame: the partner's toggles during it. `None`: nothing.
    pub(crate) fn put_back(&self, gap: &Gap) -> Option<Vec<DVec3>> {
        let back: Vec<DVec3> = gap.frames().map(|k| self.lent(gap.marker, k)).collect();
        back.iter().any(|d| *d != DVec3::ZERO).then_some(back)
    }
}

/// What the fill reads of `samples[frame][marker]`: the recording's short steps taken out
/// ([`FillParams::despike`]) and the toggles two markers make together
/// ([`FillParams::toggle_frames`], [`FillParams::co_toggle_r2`]); and those toggles, to put
/// back into a gap's fill.
pub(crate) fn reading(
    samples: &[Vec<Option<DVec3>>],
    params: &FillParams,
) -> (Vec<Vec<Option<DVec3>>>, CoToggles) {
    let (despiked, short) = despike_runs(samples, params.despike, params.despike_frames);
    let (_, long) = despike_runs(samples, params.despike, params.toggle_frames);
    let toggles = CoToggles::learn(samples, &long, params.co_toggle_r2);
    (toggles.reading(&despiked, &short), toggles)
}

#[cfg(test)]
mod tests {
    use super::*;

    const D1: DVec3 = DVec3::new(5.0, -4.0, 6.0);

    /// Two markers moving on lines (the clean paths), marker 1 toggling by `D1` over `runs`,
    /// marker 0 by `m · D1` at the same frames; and marker 1's runs.
    type Pair = (Vec<Vec<Option<DVec3>>>, Vec<Vec<Option<DVec3>>>, Vec<Run>);
    fn pair(m: DMat3, runs: &[(usize, usize)]) -> Pair {
        let clean: Vec<Vec<Option<DVec3>>> = (0..400)
            .map(|k| {
                let t = k as f64;
                vec![
                    Some(DVec3::new(0.1 * t, 2.0, 0.0)),
                    Some(DVec3::new(0.0, 0.05 * t, 1.0)),
                ]
            })
            .collect();
        let mut s = clean.clone();
        let mut out = Vec::new();
        for &(a, e) in runs {
            for f in &mut s[a..e] {
                f[0] = f[0].map(|p| p + m * D1);
                f[1] = f[1].map(|p| p + D1);
            }
            out.push(Run {
                marker: 1,
                frames: a..e,
                offset: D1,
            });
        }
        (clean, s, out)
    }

    const RUNS: [(usize, usize); 4] = [(20, 60), (100, 130), (200, 260), (300, 340)];

    fn close(a: Option<DVec3>, b: Option<DVec3>) -> bool {
        match (a, b) {
            (Some(a), Some(b)) => (a - b).length() < 1e-9,
            (a, b) => a == b,
        }
    }

    #[test]
    fn a_marker_that_toggles_with_another_reads_neither_toggle_and_gets_its_own_back() {
        let m = DMat3::from_diagonal(DVec3::new(0.5, 0.8, 0.6));
        let (clean, mut s, runs) = pair(m, &RUNS);
        // Marker 0 hidden over 95..110: the partner's toggle at 100 falls in the gap.
        let gap = Gap {
            start: 95,
            marker: 0,
            len: 15,
        };
        let truth: Vec<DVec3> = gap.frames().map(|k| s[k][0].unwrap()).collect();
        for f in &mut s[gap.frames()] {
            f[0] = None;
        }
        let c = CoToggles::learn(&s, &runs, 0.5);
        let read = c.reading(&s, &[]);
        for (k, (r, c)) in read.iter().zip(&clean).enumerate() {
            let hidden = gap.frames().contains(&k);
            assert!(hidden || close(r[0], c[0]), "marker 0, frame {k}");
            assert!(close(r[1], c[1]), "marker 1, frame {k}");
        }
        // The clean path (what the fill makes of the reading) and the toggle put back: the
        // truth.
        let back = c.put_back(&gap).expect("partner");
        for (i, k) in gap.frames().enumerate() {
            assert!(
                (clean[k][0].unwrap() + back[i] - truth[i]).length() < 1e-9,
                "frame {k}"
            );
        }
        // No toggle of the partner during a gap: nothing to put back.
        let quiet = Gap {
            start: 70,
            marker: 0,
            len: 10,
        };
        assert_eq!(c.put_back(&quiet), None);
    }

    #[test]
    fn a_long_shift_no_other_marker_follows_is_read_as_recorded() {
        // Marker 0 does not toggle with marker 1: no partner, and marker 1's long shifts
        // may be its motion.
        let (_, s, runs) = pair(DMat3::ZERO, &RUNS);
        let c = CoToggles::learn(&s, &runs, 0.5);
        assert_eq!(c.reading(&s, &[]), s);
        let gap = Gap {
            start: 95,
            marker: 0,
            len: 15,
        };
        assert_eq!(c.put_back(&gap), None);
        // Off, or too few toggles to learn from: the same.
        let m = DMat3::IDENTITY;
        for (runs, r2) in [(&RUNS[..], 2.0), (&RUNS[..1], 0.5)] {
            let (_, s, runs) = pair(m, runs);
            let c = CoToggles::learn(&s, &runs, r2);
            assert_eq!(c.reading(&s, &[]), s);
            assert_eq!(c.put_back(&gap), None);
        }
    }

    #[test]
    fn the_leave_one_out_score_is_each_pair_refitted_without_it() {
        // Toggles along one line, the marker's displacement a fixed vector per millimetre
        // along it plus a wobble; one outlier (the trimming's).
        let u = DVec3::new(5.0, -4.0, 6.0).normalize();
        let w = DVec3::new(0.3, -0.5, 0.4);
        let mut pairs: Vec<(DVec3, DVec3)> = (0..12)
            .map(|i| {
                let s = if i % 2 == 0 { 8.0 } else { -9.0 } + i as f64 * 0.1;
                let wobble = DVec3::new((i as f64).sin(), (i as f64 * 1.7).cos(), 0.3) * 0.2;
                (u * s + DVec3::X * 0.1 * i as f64, w * s + wobble)
            })
            .collect();
        pairs.push((u * 8.0, DVec3::new(9.0, 9.0, 9.0)));
        let (r2, map, _) = CoToggles::score(&pairs).expect("scored");
        let fit = fit_map(&pairs).unwrap();
        assert_eq!(fit.kept.len(), 12, "the outlier trimmed");
        let (mut missed, mut total) = (0.0, 0.0);
        for i in 0..fit.kept.len() {
            let rest: Vec<&(DVec3, DVec3)> = (0..fit.kept.len())
                .filter(|&j| j != i)
                .map(|j| &fit.kept[j])
                .collect();
            let ss: f64 = rest.iter().map(|p| p.0.dot(fit.u).powi(2)).sum();
            let wi = rest.iter().map(|p| p.1 * p.0.dot(fit.u)).sum::<DVec3>() / ss;
            let (x, y) = fit.kept[i];
            missed += (y - wi * x.dot(fit.u)).length_squared();
            total += y.length_squared();
        }
        assert!((r2 - (1.0 - missed / total)).abs() < 1e-12, "{r2}");
        assert!(r2 > 0.9, "{r2}");
        assert!((map * fit.u - fit.w).length() < 1e-12);
    }
}
