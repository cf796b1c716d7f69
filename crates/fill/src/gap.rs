//! A gap: a marker missing in a run of frames.

use serde::Serialize;

/// `marker` (index in the marker set) missing in frames `start..start + len`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub struct Gap {
    /// First missing frame.
    pub start: usize,
    /// Index of the marker in the marker set.
    pub marker: usize,
    /// Number of missing frames.
    pub len: usize,
}

impl Gap {
    /// The missing frames.
    pub fn frames(&self) -> std::ops::Range<usize> {
        self.start..self.start + self.len
    }

    /// One past the last missing frame.
    pub fn end(&self) -> usize {
        self.start + self.len
    }
}

/// Every gap of every marker of `samples[frame][marker]` (runs of `None`, including those
/// at the start and end of the recording), sorted by start, then marker. A marker never
/// seen has none (there is nothing to fill it from).
pub fn find_gaps<T>(samples: &[Vec<Option<T>>], markers: usize) -> Vec<Gap> {
    let mut gaps = Vec::new();
    for m in 0..markers {
        if !samples.iter().any(|f| f[m].is_some()) {
            continue;
        }
        let mut start = None;
        for (k, f) in samples.iter().enumerate() {
            match (f[m].is_some(), start) {
                (false, None) => start = Some(k),
                (true, Some(s)) => {
                    gaps.push(Gap {
                        start: s,
                        marker: m,
                        len: k - s,
                    });
                    start = None;
                }
                _ => {}
            }
        }
        if let Some(s) = start {
            gaps.push(Gap {
                start: s,
                marker: m,
                len: samples.len() - s,
            });
        }
    }
    gaps.sort();
    gaps
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_inner_leading_and_trailing_gaps_and_skips_unseen_markers() {
        let s = vec![
            vec![None, Some(1), None],
            vec![Some(1), None, None],
            vec![Some(1), None, None],
            vec![None, Some(1), None],
        ];
        let g = find_gaps(&s, 3);
        assert_eq!(
            g,
            vec![
                Gap {
                    start: 0,
                    marker: 0,
                    len: 1
                },
                Gap {
                    start: 1,
                    marker: 1,
                    len: 2
                },
                Gap {
                    start: 3,
                    marker: 0,
                    len: 1
                },
            ]
        );
    }
}
