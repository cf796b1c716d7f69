//! Scoring: what a tracker's labels and predicted positions are worth against the truth.

use handpose_kinematics::glam::DVec3;
use handpose_kinematics::{DOF_NAMES, Digit};
use serde::Serialize;

use crate::inject::Gap;

/// Summary statistics of a set of values. Empty: `count` 0 and every statistic NaN
/// (`null` in JSON).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Summary {
    /// Number of values.
    pub count: usize,
    /// Mean.
    pub mean: f64,
    /// Median (the mean of the two middle values for an even count).
    pub median: f64,
    /// 95th percentile, linear between order statistics (NumPy's default).
    pub p95: f64,
    /// Largest value.
    pub max: f64,
}

impl Summary {
    /// The summary of `values` (NaNs are not allowed; they sort last).
    pub fn of(values: &[f64]) -> Summary {
        let n = values.len();
        if n == 0 {
            return Summary {
                count: 0,
                mean: f64::NAN,
                median: f64::NAN,
                p95: f64::NAN,
                max: f64::NAN,
            };
        }
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        Summary {
            count: n,
            mean: v.iter().sum::<f64>() / n as f64,
            median: quantile(&v, 0.5),
            p95: quantile(&v, 0.95),
            max: v[n - 1],
        }
    }
}

/// The `q`-quantile of the ascending, non-empty `sorted`, linear between order statistics
/// (NumPy's default).
fn quantile(sorted: &[f64], q: f64) -> f64 {
    let pos = q * (sorted.len() - 1) as f64;
    let lo = pos.floor() as usize;
    let hi = pos.ceil() as usize;
    sorted[lo] + (pos - lo as f64) * (sorted[hi] - sorted[lo])
}

/// How far beyond its own range a digit's tip may be from the same digit's link marker
/// before the frame's labels of the two are doubtful: this fraction of the range's width
/// (1st to 99th percentile) past its 99th percentile ([`doubtful_labels`]).
pub const DOUBTFUL_BEYOND_RANGE: f64 = 0.5;

/// The fewest frames with both markers of a tip–link pair for [`doubtful_labels`] to judge
/// the pair (its percentiles need them).
pub const DOUBTFUL_MIN_FRAMES: usize = 100;

/// The recording's own labels that cannot be where their markers are, from the recording
/// alone (never from a tracker): `doubtful[frame][marker]`. For every digit, each pair of
/// its tip and one of its link markers seen together in at least [`DOUBTFUL_MIN_FRAMES`]
/// frames: the distance of the two over those frames has a 1st and a 99th percentile
/// (p1, p99); a frame in which it exceeds p99 + [`DOUBTFUL_BEYOND_RANGE`] · (p99 − p1)
/// marks both samples doubtful (one of the two labels is not its marker: a tip and its
/// phalanx marker cannot be farther apart than the digit's reach). Only the far side: a
/// fist brings them legitimately close. For normally distributed distances the bound lies
/// 4.65 standard deviations above the mean, so a clean recording has none; doubtful frames
/// are found only while they are fewer than 1 % of the pair's (more would move p99).
/// `kinds[marker]` and `digit_of[marker]` describe the marker set (`None`: palm marker).
pub fn doubtful_labels(
    truth: &[Vec<Option<DVec3>>],
    kinds: &[Option<MarkerKind>],
    digit_of: &[Option<Digit>],
) -> Vec<Vec<bool>> {
    let markers = kinds.len();
    let mut doubtful = vec![vec![false; markers]; truth.len()];
    let of_kind = |k: MarkerKind| {
        (0..markers)
            .filter(move |&i| kinds[i] == Some(k))
            .filter_map(move |i| Some((i, digit_of[i]?)))
    };
    for (tip, d) in of_kind(MarkerKind::Tip) {
        for (link, _) in of_kind(MarkerKind::Link).filter(|&(_, e)| e == d) {
            let dist: Vec<Option<f64>> = truth
                .iter()
                .map(|f| Some((f[tip]? - f[link]?).length()))
                .collect();
            let mut seen: Vec<f64> = dist.iter().flatten().copied().collect();
            if seen.len() < DOUBTFUL_MIN_FRAMES {
                continue;
            }
            seen.sort_by(f64::total_cmp);
            let (p1, p99) = (quantile(&seen, 0.01), quantile(&seen, 0.99));
            let bound = p99 + DOUBTFUL_BEYOND_RANGE * (p99 - p1);
            for (k, e) in dist.iter().enumerate() {
                if e.is_some_and(|e| e > bound) {
                    doubtful[k][tip] = true;
                    doubtful[k][link] = true;
                }
            }
        }
    }
    doubtful
}

/// The kind of a digit marker.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum MarkerKind {
    /// A fingertip marker.
    Tip,
    /// A marker on a phalanx (a `Link` attachment, `*_middle` in glove13).
    Link,
}

/// Gap-length buckets (frames, inclusive) of the report: the three, and one each
/// side for lengths outside them.
pub const BUCKETS: [(usize, usize); 5] = [(1, 2), (3, 10), (11, 20), (21, 30), (31, usize::MAX)];

/// The error of one gap-length bucket.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Bucket {
    /// Shortest gap length of the bucket, frames.
    pub min_len: usize,
    /// Longest gap length of the bucket, frames (`null` in JSON: no limit).
    pub max_len: Option<usize>,
    /// Gaps in the bucket.
    pub gaps: usize,
    /// Error over their hidden frames, mm.
    pub error_mm: Summary,
}

/// The error of a predictor of hidden markers over the injected gaps: per hidden frame the
/// distance of the prediction from the true (removed) position, mm.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GapErrors {
    /// Over every hidden frame that has a prediction.
    pub all: Summary,
    /// Over the fingertip markers' hidden frames.
    pub tip: Summary,
    /// Over the link (phalanx) markers' hidden frames.
    pub link: Summary,
    /// Per gap-length bucket (only the buckets that hold gaps).
    pub buckets: Vec<Bucket>,
    /// Hidden frames without a prediction (not in the statistics).
    pub unpredicted: usize,
}

/// Scores `predictions[g][j]` (the predicted position of gap `g`'s marker in its `j`-th
/// hidden frame) against `truth[frame][marker]`. `kinds[marker]` is the kind of each
/// marker of the set (`None` for palm markers).
pub fn gap_errors(
    gaps: &[Gap],
    kinds: &[Option<MarkerKind>],
    truth: &[Vec<Option<DVec3>>],
    predictions: &[Vec<Option<DVec3>>],
) -> GapErrors {
    assert_eq!(gaps.len(), predictions.len(), "one prediction list per gap");
    let mut all = Vec::new();
    let mut tip = Vec::new();
    let mut link = Vec::new();
    let mut per_bucket: Vec<(usize, Vec<f64>)> = vec![(0, Vec::new()); BUCKETS.len()];
    let mut unpredicted = 0;
    for (g, pred) in gaps.iter().zip(predictions) {
        assert_eq!(pred.len(), g.len, "one prediction per hidden frame");
        let b = BUCKETS
            .iter()
            .position(|&(lo, hi)| (lo..=hi).contains(&g.len))
            .unwrap_or(0);
        per_bucket[b].0 += 1;
        for (k, p) in g.frames().zip(pred) {
            let (Some(p), Some(t)) = (p, truth[k][g.marker]) else {
                unpredicted += 1;
                continue;
            };
            let e = (*p - t).length();
            all.push(e);
            per_bucket[b].1.push(e);
            match kinds[g.marker] {
                Some(MarkerKind::Tip) => tip.push(e),
                Some(MarkerKind::Link) => link.push(e),
                None => {}
            }
        }
    }
    GapErrors {
        all: Summary::of(&all),
        tip: Summary::of(&tip),
        link: Summary::of(&link),
        buckets: BUCKETS
            .iter()
            .zip(per_bucket)
            .filter(|(_, (n, _))| *n > 0)
            .map(|(&(lo, hi), (n, e))| Bucket {
                min_len: lo,
                max_len: (hi != usize::MAX).then_some(hi),
                gaps: n,
                error_mm: Summary::of(&e),
            })
            .collect(),
        unpredicted,
    }
}

/// What a tracker gave a marker in one frame, in terms of the truth.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Given {
    /// No input point (the marker is predicted or missing).
    Nothing,
    /// An input point that truly is this marker of the set.
    Marker(usize),
    /// An input point of no hand marker (a distractor).
    Distractor,
}

/// Identification against the truth.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Identification {
    /// Hand-marker points in the input (visible marker-frames scored).
    pub points: usize,
    /// Points given to their own marker.
    pub correct: usize,
    /// Marker-frames given a point of another marker or a distractor.
    pub wrong: usize,
    /// Visible marker-frames whose marker got no point.
    pub missed: usize,
    /// `correct / points`.
    pub accuracy: f64,
    /// The longest run of consecutive frames in which one marker carried a wrong point.
    pub longest_wrong_run: usize,
    /// Frames in which a marker is visible after a frame in which it was not.
    pub reappearances: usize,
    /// Of those, the ones whose point was given to the marker in that very frame.
    pub reappearances_identified: usize,
    /// Visible marker-frames whose recorded label is doubtful ([`doubtful_labels`]): not
    /// scored (not in `points`; a marker given such a point is neither right nor wrong).
    pub doubtful: usize,
}

/// Whether marker `i` reappears in frame `k`: visible with a label that is not doubtful,
/// after a frame in which it was not visible.
fn reappears(visible: &[Vec<bool>], doubtful: &[Vec<bool>], k: usize, i: usize) -> bool {
    k > 0 && visible[k][i] && !doubtful[k][i] && !visible[k - 1][i]
}

/// Every reappearance (as [`identification`] counts them) over frames `from..` whose point
/// was not given to its marker in that frame: (frame, marker), by frame then marker.
pub fn late_reappearances(
    visible: &[Vec<bool>],
    doubtful: &[Vec<bool>],
    given: &[Vec<Given>],
    from: usize,
) -> Vec<(usize, usize)> {
    let mut late = Vec::new();
    for (k, row) in given.iter().enumerate().skip(from) {
        for (i, g) in row.iter().enumerate() {
            if reappears(visible, doubtful, k, i) && *g != Given::Marker(i) {
                late.push((k, i));
            }
        }
    }
    late
}

/// Whether `g`, given to some marker in frame `k`, is a point whose recorded label is
/// doubtful (it is scored for nothing).
fn unscored(g: Given, doubtful: &[bool]) -> bool {
    matches!(g, Given::Marker(j) if doubtful[j])
}

/// Scores `given[frame][marker]` against `visible[frame][marker]` (the marker's point is in
/// the input) over frames `from..`, leaving out the points whose recorded label is
/// `doubtful[frame][marker]` ([`doubtful_labels`]). A frame's visibility change from
/// `from − 1` counts as a reappearance (a doubtful frame is no reappearance, and it is a
/// visible frame before the next).
pub fn identification(
    visible: &[Vec<bool>],
    doubtful: &[Vec<bool>],
    given: &[Vec<Given>],
    from: usize,
) -> Identification {
    assert_eq!(visible.len(), given.len(), "one row per frame");
    assert_eq!(visible.len(), doubtful.len(), "one row per frame");
    let markers = visible.first().map_or(0, Vec::len);
    let mut id = Identification {
        points: 0,
        correct: 0,
        wrong: 0,
        missed: 0,
        accuracy: f64::NAN,
        longest_wrong_run: 0,
        reappearances: 0,
        reappearances_identified: 0,
        doubtful: 0,
    };
    let mut run = vec![0usize; markers];
    for k in from..visible.len() {
        for i in 0..markers {
            if visible[k][i] && doubtful[k][i] {
                id.doubtful += 1;
            }
            let vis = visible[k][i] && !doubtful[k][i];
            let right = given[k][i] == Given::Marker(i);
            if vis {
                id.points += 1;
            }
            match given[k][i] {
                // A doubtful point taken instead of the marker's own: its own is missed.
                g if unscored(g, &doubtful[k]) => {
                    if vis {
                        id.missed += 1;
                    }
                }
                Given::Nothing => {
                    if vis {
                        id.missed += 1;
                    }
                    run[i] = 0;
                }
                _ if right => {
                    id.correct += 1;
                    run[i] = 0;
                }
                _ => {
                    id.wrong += 1;
                    run[i] += 1;
                    id.longest_wrong_run = id.longest_wrong_run.max(run[i]);
                }
            }
            if reappears(visible, doubtful, k, i) {
                id.reappearances += 1;
                if right {
                    id.reappearances_identified += 1;
                }
            }
        }
    }
    if id.points > 0 {
        id.accuracy = id.correct as f64 / id.points as f64;
    }
    id
}

/// A run of consecutive frames in which one marker carried a wrong point.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct WrongRun {
    /// Index of the marker in the set.
    pub marker: usize,
    /// First frame of the run.
    pub start: usize,
    /// Frames.
    pub len: usize,
    /// The point it carried in the first frame: the marker (index in the set) it truly is,
    /// or `None` for a distractor.
    pub took: Option<usize>,
}

/// Every run of wrong labels in `given[frame][marker]` over frames `from..`, longest first
/// (then by start and marker); a point whose recorded label is `doubtful[frame][marker]` is
/// not wrong (as in [`identification`]).
pub fn wrong_runs(given: &[Vec<Given>], doubtful: &[Vec<bool>], from: usize) -> Vec<WrongRun> {
    let markers = given.first().map_or(0, Vec::len);
    let mut runs = Vec::new();
    let mut open: Vec<Option<WrongRun>> = vec![None; markers];
    for k in from..=given.len() {
        for (i, slot) in open.iter_mut().enumerate() {
            let g = given.get(k).map_or(Given::Nothing, |f| f[i]);
            let wrong = match g {
                Given::Distractor => true,
                Given::Marker(j) => j != i && !doubtful.get(k).is_some_and(|d| d[j]),
                Given::Nothing => false,
            };
            match (wrong, slot.as_mut()) {
                (true, Some(r)) => r.len += 1,
                (true, None) => {
                    *slot = Some(WrongRun {
                        marker: i,
                        start: k,
                        len: 1,
                        took: match g {
                            Given::Marker(j) => Some(j),
                            _ => None,
                        },
                    })
                }
                (false, _) => runs.extend(slot.take()),
            }
        }
    }
    runs.sort_by(|a, b| {
        b.len
            .cmp(&a.len)
            .then(a.start.cmp(&b.start))
            .then(a.marker.cmp(&b.marker))
    });
    runs
}

/// The indices into the 27 DOF ([`DOF_NAMES`]) of a digit's angles.
pub fn digit_dofs(d: Digit) -> Vec<usize> {
    let prefix = format!("{}_", d.name());
    DOF_NAMES
        .iter()
        .enumerate()
        .filter(|(_, n)| n.starts_with(&prefix))
        .map(|(i, _)| i)
        .collect()
}

/// Per hidden frame of every gap, the mean absolute difference (degrees) over the gapped
/// marker's digit's angles between `with_gaps[frame]` and `without[frame]` (27 DOF in
/// [`DOF_NAMES`] order, radians for the angles). `digit_of[marker]` is the digit of each
/// marker of the set.
pub fn joint_deviation(
    gaps: &[Gap],
    digit_of: &[Option<Digit>],
    with_gaps: &[[f64; 27]],
    without: &[[f64; 27]],
) -> Summary {
    let mut values = Vec::new();
    for g in gaps {
        let Some(d) = digit_of[g.marker] else {
            continue;
        };
        let dofs = digit_dofs(d);
        for k in g.frames() {
            let sum: f64 = dofs
                .iter()
                .map(|&i| (with_gaps[k][i] - without[k][i]).abs())
                .sum();
            values.push((sum / dofs.len() as f64).to_degrees());
        }
    }
    Summary::of(&values)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summary_statistics() {
        let s = Summary::of(&[4.0, 1.0, 3.0, 2.0]);
        assert_eq!((s.count, s.mean, s.median, s.max), (4, 2.5, 2.5, 4.0));
        // NumPy: np.percentile([1, 2, 3, 4], 95) = 3.85.
        assert!((s.p95 - 3.85).abs() < 1e-12);
        assert!(Summary::of(&[]).mean.is_nan());
    }

    #[test]
    fn digit_dofs_follow_the_names() {
        assert_eq!(digit_dofs(Digit::Thumb), vec![6, 7, 8, 9, 10]);
        assert_eq!(digit_dofs(Digit::Little), vec![23, 24, 25, 26]);
    }
}
