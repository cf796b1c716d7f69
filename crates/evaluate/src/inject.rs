//! Gaps with known truth: where a marker was observed, pretend it was not.

use handpose_kinematics::glam::DVec3;
use rand::RngExt;
use rand_chacha::ChaCha8Rng;

pub use handpose_fill::Gap;

/// The gap and the observed frame on either side of it.
fn with_margins(g: &Gap) -> std::ops::Range<usize> {
    g.start.saturating_sub(1)..g.start + g.len + 1
}

/// How many draws [`inject_gaps`] makes per requested gap before it gives up.
pub const ATTEMPTS_PER_GAP: usize = 1000;

/// How many draws in a row that place no gap make [`inject_gaps`] give up: the file holds
/// no more gaps, or hardly any.
pub const FAILED_DRAWS: usize = 100_000;

/// Draws up to `count` gaps on the markers `candidates` of `truth` (`truth[frame][marker]`):
/// marker uniform among the candidates, length uniform in `min_len..=max_len` frames,
/// start uniform. A gap is kept only if the marker is observed in every hidden frame and in
/// the frame before and after it (so the truth is known and the gap ends in a
/// reappearance), it does not touch frame 0 (the labeled first frame of an unlabeled run),
/// and it neither overlaps nor touches another gap of the same marker (at least one
/// observed frame between them). Gives up after [`ATTEMPTS_PER_GAP`]` · count` draws, or
/// after [`FAILED_DRAWS`] draws in a row that place none (so that a `count` far beyond
/// what fits costs about what fits); returns the gaps sorted by start, then marker.
pub fn inject_gaps(
    truth: &[Vec<Option<DVec3>>],
    candidates: &[usize],
    count: usize,
    min_len: usize,
    max_len: usize,
    rng: &mut ChaCha8Rng,
) -> Vec<Gap> {
    let n = truth.len();
    let mut gaps: Vec<Gap> = Vec::new();
    if candidates.is_empty() || min_len == 0 || max_len < min_len || n < min_len + 3 {
        return gaps;
    }
    let mut failed = 0;
    for _ in 0..count.saturating_mul(ATTEMPTS_PER_GAP) {
        if gaps.len() == count || failed == FAILED_DRAWS {
            break;
        }
        failed += 1;
        let marker = candidates[rng.random_range(0..candidates.len())];
        let len = rng.random_range(min_len..=max_len);
        if len + 2 >= n {
            continue;
        }
        // start − 1 ≥ 0 and start + len ≤ n − 1.
        let start = rng.random_range(1..n - len);
        let gap = Gap { start, marker, len };
        let observed = with_margins(&gap).all(|k| truth[k][marker].is_some());
        let clear = gaps
            .iter()
            .filter(|g| g.marker == marker)
            .all(|g| gap.start + gap.len < g.start || g.start + g.len < gap.start);
        if observed && clear {
            gaps.push(gap);
            failed = 0;
        }
    }
    gaps.sort();
    gaps
}

/// `truth` with every gap's samples removed.
pub fn apply_gaps(truth: &[Vec<Option<DVec3>>], gaps: &[Gap]) -> Vec<Vec<Option<DVec3>>> {
    let mut out = truth.to_vec();
    for g in gaps {
        for k in g.frames() {
            out[k][g.marker] = None;
        }
    }
    out
}
