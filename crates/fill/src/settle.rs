//! A reappearing marker's reconstruction settling, judged from both sides (`track
//! --offline`, [`crate::fill_for_tracking`]): the first samples after a gap that lie far off
//! the marker's two-sided estimate with them hidden — the gap's fill extended over them,
//! which meets the marker's later track instead of them — are not trusted where they were
//! recorded: the gap is filled again extended over them, and they are read where that fill
//! puts them.
//!
//! On the real recording the ring tip reappearing at 3170 (after 0.42 s hidden with the
//! middle tip) lies 8.7–9.5 mm off that estimate in its first three frames, reconstructed
//! toward the still-hidden middle tip; every other reappearance's first samples are within
//! 2.4 mm of it (docs/results.md, issue #10, session 16).

use handpose_kinematics::glam::DVec3;

use crate::{FillParams, Gap, Prediction, fill_gaps};

/// The samples after a gap judged, s (at least one frame).
pub const SETTLE_S: f64 = 0.06;

/// A sample after a gap is not trusted when it lies farther than this from the extended
/// fill, mm, and farther than [`SETTLE_ERRORS`] times that fill's error on its nearby
/// stretches ([`Prediction::stretch_error_mm`]).
pub const SETTLE_MIN_MM: f64 = 5.0;

/// See [`SETTLE_MIN_MM`].
pub const SETTLE_ERRORS: f64 = 10.0;

/// What the fill reads: the samples (set order) and the gaps' context.
pub struct Reading<'a> {
    /// `samples[frame][marker]`, set order (the despiked reading).
    pub samples: &'a [Vec<Option<DVec3>>],
    /// Frame rate, Hz.
    pub rate_hz: f64,
    /// The palm markers.
    pub palm: &'a [usize],
    /// The digit markers present.
    pub fingers: &'a [usize],
    /// Each marker's digit.
    pub digit_of: &'a [Option<usize>],
    /// The fill's parameters (no despike: the samples are read already).
    pub params: &'a FillParams,
}

impl Reading<'_> {
    /// The fills of the gaps `gaps[i]` with `extend[i]` > 0 extended over the `extend[i]`
    /// samples after them (hidden for the fill), filled by [`fill_gaps`] with the gaps
    /// overlapping them in time (whose fills are their inputs in the later passes) and no
    /// others (the whole file's gaps would cost a whole fill); `None` for every other gap.
    fn fill_extended(&self, gaps: &[Gap], extend: &[usize]) -> Vec<Option<Prediction>> {
        let mut hidden = self.samples.to_vec();
        let extended: Vec<Gap> = gaps
            .iter()
            .zip(extend)
            .map(|(g, &e)| {
                for f in &mut hidden[g.end()..g.end() + e] {
                    f[g.marker] = None;
                }
                Gap {
                    len: g.len + e,
                    ..*g
                }
            })
            .collect();
        let judged = |i: usize| extend[i] > 0;
        let near: Vec<usize> = (0..gaps.len())
            .filter(|&i| {
                let g = &extended[i];
                (0..gaps.len()).any(|j| {
                    let h = &extended[j];
                    judged(j) && h.start < g.end() && g.start < h.end()
                })
            })
            .collect();
        let list: Vec<Gap> = near.iter().map(|&i| extended[i]).collect();
        let (r, p) = (self.rate_hz, self.params);
        let fills = fill_gaps(&hidden, r, self.palm, self.fingers, self.digit_of, p, &list);
        let mut out = vec![None; gaps.len()];
        for (i, f) in near.into_iter().zip(fills) {
            out[i] = f.filter(|_| judged(i));
        }
        out
    }
}

/// Per gap of `gaps` (every gap the fill fills): how many of the samples right after it are
/// not trusted (see the module documentation) and, when some are, the fill of the gap
/// extended over them (its positions: the gap's frames, then theirs).
pub fn settling(r: &Reading<'_>, gaps: &[Gap]) -> Vec<(usize, Option<Prediction>)> {
    let n = r.samples.len();
    let settle = ((SETTLE_S * r.rate_hz).round() as usize).max(1);
    // A digit marker's gap with `settle` samples after it, and one more after those.
    let judged: Vec<usize> = gaps
        .iter()
        .map(|g| {
            let seen = g.end() + settle < n
                && (g.end()..=g.end() + settle).all(|k| r.samples[k][g.marker].is_some());
            usize::from(g.start > 0 && r.fingers.contains(&g.marker) && seen) * settle
        })
        .collect();
    let mut untrusted = vec![0; gaps.len()];
    if judged.iter().any(|&s| s > 0) {
        let fills = r.fill_extended(gaps, &judged);
        for ((u, g), (f, &s)) in untrusted
            .iter_mut()
            .zip(gaps)
            .zip(fills.iter().zip(&judged))
        {
            let Some(f) = f.as_ref().filter(|_| s > 0) else {
                continue;
            };
            let limit = SETTLE_MIN_MM.max(SETTLE_ERRORS * f.stretch_error_mm.unwrap_or(0.0));
            *u = (0..s)
                .take_while(|&i| {
                    let sample = r.samples[g.end() + i][g.marker];
                    sample.is_some_and(|p| (p - f.positions[g.len + i]).length() > limit)
                })
                .count();
        }
    }
    if untrusted.iter().all(|&u| u == 0) {
        return untrusted.into_iter().map(|u| (u, None)).collect();
    }
    let fills = r.fill_extended(gaps, &untrusted);
    untrusted
        .into_iter()
        .zip(fills)
        .map(|(u, f)| (u, f.filter(|_| u > 0)))
        .collect()
}

#[cfg(test)]
mod tests {
    use handpose_kinematics::{HandModel, MarkerSet};
    use handpose_markers::MarkerSequence;

    /// glove13's markers moving smoothly for 200 frames at 100 Hz, marker 5 hidden in
    /// 80..110 and its first three samples after the gap `off` mm off its path.
    fn recording(off: f64) -> (MarkerSequence, MarkerSet) {
        let set = MarkerSet::builtin("glove13").unwrap();
        let names: Vec<String> = set.markers.iter().map(|m| m.name.clone()).collect();
        let mut seq = MarkerSequence::new(names, 100.0).unwrap();
        for k in 0..200 {
            let t = k as f64 * 0.01;
            let frame: Vec<Option<[f64; 3]>> = (0..set.markers.len())
                .map(|m| {
                    let mut p = [
                        m as f64 * 20.0 + 10.0 * t.sin(),
                        (m % 3) as f64 * 15.0 + 5.0 * t,
                        (m % 2) as f64 * 7.0,
                    ];
                    if m == 5 && (110..113).contains(&k) {
                        p[2] += off;
                    }
                    (m != 5 || !(80..110).contains(&k)).then_some(p)
                })
                .collect();
            seq.push_frame(&frame).unwrap();
        }
        (seq, set)
    }

    /// `track --offline`'s fill parameters for `model`.
    fn with_model(model: &HandModel, set: &MarkerSet) -> crate::FillParams {
        crate::FillParams::with_model(model, set).unwrap()
    }

    #[test]
    fn a_reappearance_far_off_its_two_sided_estimate_is_replaced_and_a_close_one_is_not() {
        let model = HandModel::average_right();
        let (seq, set) = recording(9.0);
        let input =
            crate::fill_for_tracking(&seq, &set, &with_model(&model, &set), false, None).unwrap();
        let c = seq.marker_index(&set.markers[5].name).unwrap();
        assert_eq!(input.corrected, vec![(110, c), (111, c), (112, c)]);
        for k in 110..113 {
            let p = input.sequence.sample(k, c).unwrap();
            let q = input.sequence.sample(k - 1, c).unwrap();
            assert!((p[2] - q[2]).abs() < 1.0, "frame {k}: {p:?} after {q:?}");
            assert!(!input.sequence.is_computed(k, c));
        }
        assert!(input.sequence.is_computed(109, c));
        // The fill itself keeps the samples as recorded.
        assert_eq!(input.filled.sequence.sample(110, c), seq.sample(110, c));
        let (seq, set) = recording(1.0);
        let input =
            crate::fill_for_tracking(&seq, &set, &with_model(&model, &set), false, None).unwrap();
        assert!(input.corrected.is_empty(), "{:?}", input.corrected);
    }
}
