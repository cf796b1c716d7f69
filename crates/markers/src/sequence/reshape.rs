//! New sequences from a sequence: renamed, sliced, decimated, selected.

use std::ops::Range;

use super::check_names;
use crate::{MarkerSequence, SequenceError};

impl MarkerSequence {
    /// The same sequence with new marker names (one per marker, checked like
    /// [`new`](Self::new)); samples, flags and frame numbering are kept.
    pub fn with_names(&self, names: Vec<String>) -> Result<Self, SequenceError> {
        if names.len() != self.names.len() {
            return Err(SequenceError::FrameWidth {
                frame: 0,
                expected: self.names.len(),
                got: names.len(),
            });
        }
        check_names(&names)?;
        Ok(Self {
            names,
            ..self.clone()
        })
    }

    /// The frames in `range`, as a new sequence at the same rate.
    pub fn slice(&self, range: Range<usize>) -> Result<Self, SequenceError> {
        let n = self.frame_count();
        if range.start > range.end || range.end > n {
            return Err(SequenceError::BadRange {
                start: range.start,
                end: range.end,
                frames: n,
            });
        }
        let w = self.names.len();
        Ok(Self {
            names: self.names.clone(),
            rate_hz: self.rate_hz,
            first_frame_in_file: self.first_frame_in_file + range.start as u64,
            samples: self.samples[range.start * w..range.end * w].to_vec(),
            computed: if self.computed.is_empty() {
                Vec::new()
            } else {
                self.computed[range.start * w..range.end * w].to_vec()
            },
        })
    }

    /// Every `step`-th frame, starting with the first; the rate is divided by `step`.
    pub fn decimate(&self, step: usize) -> Result<Self, SequenceError> {
        if step == 0 {
            return Err(SequenceError::ZeroStep);
        }
        let w = self.names.len();
        let mut samples = Vec::with_capacity(self.samples.len() / step + w);
        let mut computed = Vec::new();
        for f in (0..self.frame_count()).step_by(step) {
            samples.extend_from_slice(&self.samples[f * w..(f + 1) * w]);
            if !self.computed.is_empty() {
                computed.extend_from_slice(&self.computed[f * w..(f + 1) * w]);
            }
        }
        Ok(Self {
            names: self.names.clone(),
            rate_hz: self.rate_hz / step as f64,
            first_frame_in_file: self.first_frame_in_file,
            samples,
            computed,
        })
    }

    /// A sequence with only the named markers, in the order given.
    pub fn select(&self, names: &[&str]) -> Result<Self, SequenceError> {
        let idx: Vec<usize> = names
            .iter()
            .map(|n| {
                self.marker_index(n)
                    .ok_or_else(|| SequenceError::UnknownMarker((*n).to_string()))
            })
            .collect::<Result<_, _>>()?;
        let new_names: Vec<String> = names.iter().map(|n| (*n).to_string()).collect();
        check_names(&new_names)?;
        let mut samples = Vec::with_capacity(self.frame_count() * idx.len());
        let mut computed = Vec::new();
        for f in 0..self.frame_count() {
            for &m in &idx {
                samples.push(self.sample(f, m));
                if !self.computed.is_empty() {
                    computed.push(self.is_computed(f, m));
                }
            }
        }
        if !computed.iter().any(|&c| c) {
            computed = Vec::new();
        }
        Ok(Self {
            names: new_names,
            rate_hz: self.rate_hz,
            first_frame_in_file: self.first_frame_in_file,
            samples,
            computed,
        })
    }
}
