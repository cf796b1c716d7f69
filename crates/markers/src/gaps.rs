//! The gaps of a marker: its runs of missing frames.

use std::ops::Range;

use crate::MarkerSequence;

/// Summary of the gaps of one marker, as `handpose inspect` reports it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct GapStats {
    /// Frames in which the marker is missing.
    pub missing_frames: usize,
    /// Number of maximal runs of missing frames.
    pub gaps: usize,
    /// Length of the longest run of missing frames.
    pub longest_gap: usize,
}

impl MarkerSequence {
    /// Half-open frame ranges in which a marker is missing.
    pub fn gap_intervals(&self, marker: usize) -> Vec<Range<usize>> {
        let mut out = Vec::new();
        let mut start = None;
        let n = self.frame_count();
        for f in 0..n {
            let missing = self.sample(f, marker).is_none();
            match (missing, start) {
                (true, None) => start = Some(f),
                (false, Some(s)) => {
                    out.push(s..f);
                    start = None;
                }
                _ => {}
            }
        }
        if let Some(s) = start {
            out.push(s..n);
        }
        out
    }

    /// Missing frames, gap count and longest gap of one marker.
    pub fn gap_stats(&self, marker: usize) -> GapStats {
        let gaps = self.gap_intervals(marker);
        GapStats {
            missing_frames: gaps.iter().map(|g| g.len()).sum(),
            gaps: gaps.len(),
            longest_gap: gaps.iter().map(|g| g.len()).max().unwrap_or(0),
        }
    }
}
