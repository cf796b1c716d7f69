//! Marker trajectories, the data every other handpose crate exchanges.
//!
//! A [`MarkerSequence`] holds the named 3-D samples of a recording at a fixed
//! rate, always in millimetres, with missing samples explicit (`None`). It is
//! what `handpose-io` reads from C3D, TSV, TRC and CSV files, what
//! `handpose-synth` makes, and what calibration and tracking consume. It knows
//! nothing of files, hand models or threads.
//!
//! # Example
//!
//! ```
//! use handpose_markers::MarkerSequence;
//!
//! let mut seq = MarkerSequence::new(vec!["tip".into(), "base".into()], 100.0)?;
//! seq.push_frame(&[Some([0.0, 1.0, 2.0]), None])?;
//! seq.push_frame(&[Some([0.5, 1.0, 2.0]), Some([3.0, 3.0, 3.0])])?;
//! assert_eq!(seq.frame_count(), 2);
//! assert_eq!(seq.sample(1, 0), Some([0.5, 1.0, 2.0]));
//! assert_eq!(seq.gap_stats(1).missing_frames, 1);
//! assert_eq!(seq.time_s(1), 0.01);
//! # Ok::<(), handpose_markers::SequenceError>(())
//! ```

use std::ops::Range;

/// One 3-D sample in millimetres; `None` when the marker was not seen.
pub type Sample = Option<[f64; 3]>;

/// Errors raised while building or reshaping a [`MarkerSequence`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SequenceError {
    /// The sampling rate is not a finite positive number.
    #[error("sampling rate must be finite and positive, got {0}")]
    BadRate(f64),
    /// A frame has a different number of samples than there are markers.
    #[error("frame {frame} has {got} samples, expected one per marker ({expected})")]
    FrameWidth {
        /// 0-based frame index.
        frame: usize,
        /// Number of markers.
        expected: usize,
        /// Number of samples given.
        got: usize,
    },
    /// A coordinate is NaN or infinite (missing samples must be `None`).
    #[error("frame {frame}, marker {marker:?}: coordinate is not finite ({value})")]
    NonFinite {
        /// 0-based frame index.
        frame: usize,
        /// Marker name.
        marker: String,
        /// The offending value.
        value: f64,
    },
    /// Two markers share a name.
    #[error("marker name {0:?} appears more than once")]
    DuplicateName(String),
    /// A marker name is empty.
    #[error("marker {0} has an empty name")]
    EmptyName(usize),
    /// A marker name was asked for that the sequence does not have.
    #[error("no marker named {0:?}")]
    UnknownMarker(String),
    /// A frame range reaches past the end of the sequence.
    #[error("frame range {start}..{end} is outside 0..{frames}")]
    BadRange {
        /// Start of the requested range.
        start: usize,
        /// End of the requested range.
        end: usize,
        /// Number of frames in the sequence.
        frames: usize,
    },
    /// A decimation step of zero.
    #[error("decimation step must be at least 1")]
    ZeroStep,
}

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

/// Length units found in marker files, with their factor to millimetres.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LengthUnit {
    /// Millimetres (factor 1).
    Millimetre,
    /// Centimetres (factor 10).
    Centimetre,
    /// Metres (factor 1000).
    Metre,
    /// Inches (factor 25.4).
    Inch,
}

impl LengthUnit {
    /// Parses a unit label as files write it (`mm`, `cm`, `m`, `in`, case-insensitive,
    /// surrounding whitespace and NUL padding ignored). `None` for anything else.
    pub fn from_label(label: &str) -> Option<Self> {
        let l = label.trim_matches(|c: char| c.is_whitespace() || c == '\0');
        match l.to_ascii_lowercase().as_str() {
            "mm" | "millimeter" | "millimetre" | "millimeters" | "millimetres" => {
                Some(Self::Millimetre)
            }
            "cm" | "centimeter" | "centimetre" => Some(Self::Centimetre),
            "m" | "meter" | "metre" | "meters" | "metres" => Some(Self::Metre),
            "in" | "inch" | "inches" => Some(Self::Inch),
            _ => None,
        }
    }

    /// Factor that converts a length in this unit to millimetres.
    pub fn to_mm(self) -> f64 {
        match self {
            Self::Millimetre => 1.0,
            Self::Centimetre => 10.0,
            Self::Metre => 1000.0,
            Self::Inch => 25.4,
        }
    }

    /// The label files use for this unit.
    pub fn label(self) -> &'static str {
        match self {
            Self::Millimetre => "mm",
            Self::Centimetre => "cm",
            Self::Metre => "m",
            Self::Inch => "in",
        }
    }
}

/// Named marker trajectories at a fixed rate, in millimetres.
///
/// Samples are stored frame-major: all markers of frame 0, then frame 1, ...
/// Every stored coordinate is finite; a missing sample is `None`.
#[derive(Debug, Clone, PartialEq)]
pub struct MarkerSequence {
    names: Vec<String>,
    rate_hz: f64,
    first_frame_in_file: u64,
    samples: Vec<Sample>,
}

fn check_rate(rate_hz: f64) -> Result<(), SequenceError> {
    if rate_hz.is_finite() && rate_hz > 0.0 {
        Ok(())
    } else {
        Err(SequenceError::BadRate(rate_hz))
    }
}

fn check_names(names: &[String]) -> Result<(), SequenceError> {
    let mut seen = std::collections::HashSet::with_capacity(names.len());
    for (i, n) in names.iter().enumerate() {
        if n.is_empty() {
            return Err(SequenceError::EmptyName(i));
        }
        if !seen.insert(n.as_str()) {
            return Err(SequenceError::DuplicateName(n.clone()));
        }
    }
    Ok(())
}

impl MarkerSequence {
    /// An empty sequence (no frames) of the given markers and rate.
    pub fn new(names: Vec<String>, rate_hz: f64) -> Result<Self, SequenceError> {
        check_rate(rate_hz)?;
        check_names(&names)?;
        Ok(Self {
            names,
            rate_hz,
            first_frame_in_file: 0,
            samples: Vec::new(),
        })
    }

    /// A sequence from frame-major samples (`samples.len()` must be a multiple of
    /// the number of markers).
    pub fn from_samples(
        names: Vec<String>,
        rate_hz: f64,
        samples: Vec<Sample>,
    ) -> Result<Self, SequenceError> {
        let mut seq = Self::new(names, rate_hz)?;
        let width = seq.names.len();
        if width == 0 {
            if !samples.is_empty() {
                return Err(SequenceError::FrameWidth {
                    frame: 0,
                    expected: 0,
                    got: samples.len(),
                });
            }
            return Ok(seq);
        }
        if !samples.len().is_multiple_of(width) {
            return Err(SequenceError::FrameWidth {
                frame: samples.len() / width,
                expected: width,
                got: samples.len() % width,
            });
        }
        for (i, s) in samples.iter().enumerate() {
            seq.check_sample(i / width, i % width, s)?;
        }
        seq.samples = samples;
        Ok(seq)
    }

    fn check_sample(&self, frame: usize, marker: usize, s: &Sample) -> Result<(), SequenceError> {
        if let Some(p) = s {
            for &v in p {
                if !v.is_finite() {
                    return Err(SequenceError::NonFinite {
                        frame,
                        marker: self.names[marker].clone(),
                        value: v,
                    });
                }
            }
        }
        Ok(())
    }

    /// Appends one frame (one sample per marker, in marker order).
    pub fn push_frame(&mut self, frame: &[Sample]) -> Result<(), SequenceError> {
        let index = self.frame_count();
        if frame.len() != self.names.len() {
            return Err(SequenceError::FrameWidth {
                frame: index,
                expected: self.names.len(),
                got: frame.len(),
            });
        }
        for (m, s) in frame.iter().enumerate() {
            self.check_sample(index, m, s)?;
        }
        self.samples.extend_from_slice(frame);
        Ok(())
    }

    /// Reserves room for `frames` more frames (callers must bound `frames` by
    /// what their input can actually hold).
    pub fn reserve_frames(&mut self, frames: usize) {
        self.samples
            .reserve(frames.saturating_mul(self.names.len().max(1)));
    }

    /// Marker names, in column order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Sampling rate in hertz.
    pub fn rate_hz(&self) -> f64 {
        self.rate_hz
    }

    /// Number of markers.
    pub fn marker_count(&self) -> usize {
        self.names.len()
    }

    /// Number of frames.
    pub fn frame_count(&self) -> usize {
        self.samples
            .len()
            .checked_div(self.names.len())
            .unwrap_or(0)
    }

    /// The frame number the file gave its first frame (0 when it gave none).
    pub fn first_frame_in_file(&self) -> u64 {
        self.first_frame_in_file
    }

    /// Records the frame number the file gave its first frame.
    pub fn set_first_frame_in_file(&mut self, first: u64) {
        self.first_frame_in_file = first;
    }

    /// Time of a frame in seconds: `frame / rate` (the file's own time stamps are not used).
    pub fn time_s(&self, frame: usize) -> f64 {
        frame as f64 / self.rate_hz
    }

    /// Index of a marker by name.
    pub fn marker_index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// All samples of one frame, in marker order. Panics if `frame` is out of range.
    pub fn frame(&self, frame: usize) -> &[Sample] {
        let w = self.names.len();
        &self.samples[frame * w..(frame + 1) * w]
    }

    /// Iterator over frames.
    pub fn frames(&self) -> impl ExactSizeIterator<Item = &[Sample]> + '_ {
        let w = self.names.len().max(1);
        let n = self.frame_count();
        (0..n).map(move |f| &self.samples[f * w..(f + 1) * w])
    }

    /// One sample; `None` if missing or out of range.
    pub fn sample(&self, frame: usize, marker: usize) -> Sample {
        if marker >= self.names.len() {
            return None;
        }
        self.samples
            .get(frame * self.names.len() + marker)
            .copied()
            .flatten()
    }

    /// All frame-major samples.
    pub fn samples(&self) -> &[Sample] {
        &self.samples
    }

    /// The trajectory of one marker over all frames.
    pub fn trajectory(&self, marker: usize) -> impl Iterator<Item = Sample> + '_ {
        (0..self.frame_count()).map(move |f| self.sample(f, marker))
    }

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
        })
    }

    /// Every `step`-th frame, starting with the first; the rate is divided by `step`.
    pub fn decimate(&self, step: usize) -> Result<Self, SequenceError> {
        if step == 0 {
            return Err(SequenceError::ZeroStep);
        }
        let w = self.names.len();
        let mut samples = Vec::with_capacity(self.samples.len() / step + w);
        for f in (0..self.frame_count()).step_by(step) {
            samples.extend_from_slice(&self.samples[f * w..(f + 1) * w]);
        }
        Ok(Self {
            names: self.names.clone(),
            rate_hz: self.rate_hz / step as f64,
            first_frame_in_file: self.first_frame_in_file,
            samples,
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
        for f in 0..self.frame_count() {
            for &m in &idx {
                samples.push(self.sample(f, m));
            }
        }
        Ok(Self {
            names: new_names,
            rate_hz: self.rate_hz,
            first_frame_in_file: self.first_frame_in_file,
            samples,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn seq3() -> MarkerSequence {
        let mut s = MarkerSequence::new(vec!["a".into(), "b".into()], 10.0).unwrap();
        s.push_frame(&[Some([0.0; 3]), None]).unwrap();
        s.push_frame(&[None, None]).unwrap();
        s.push_frame(&[Some([1.0; 3]), Some([2.0; 3])]).unwrap();
        s.push_frame(&[None, Some([2.0; 3])]).unwrap();
        s
    }

    #[test]
    fn gaps_are_maximal_runs() {
        let s = seq3();
        assert_eq!(s.gap_intervals(0), vec![1..2, 3..4]);
        assert_eq!(s.gap_intervals(1), vec![0..2]);
        assert_eq!(
            s.gap_stats(0),
            GapStats {
                missing_frames: 2,
                gaps: 2,
                longest_gap: 1
            }
        );
        assert_eq!(s.gap_stats(1).longest_gap, 2);
    }

    #[test]
    fn rejects_bad_input_with_where() {
        assert!(matches!(
            MarkerSequence::new(vec![], f64::NAN),
            Err(SequenceError::BadRate(_))
        ));
        assert!(matches!(
            MarkerSequence::new(vec!["a".into(), "a".into()], 1.0),
            Err(SequenceError::DuplicateName(_))
        ));
        let mut s = MarkerSequence::new(vec!["a".into()], 1.0).unwrap();
        assert!(matches!(
            s.push_frame(&[Some([0.0, f64::INFINITY, 0.0])]),
            Err(SequenceError::NonFinite { frame: 0, .. })
        ));
        assert!(matches!(
            s.push_frame(&[None, None]),
            Err(SequenceError::FrameWidth {
                expected: 1,
                got: 2,
                ..
            })
        ));
        assert_eq!(s.frame_count(), 0);
    }

    #[test]
    fn slice_decimate_select() {
        let s = seq3();
        let d = s.decimate(2).unwrap();
        assert_eq!(d.frame_count(), 2);
        assert_eq!(d.rate_hz(), 5.0);
        assert_eq!(d.sample(1, 1), Some([2.0; 3]));
        let sl = s.slice(1..3).unwrap();
        assert_eq!(sl.first_frame_in_file(), 1);
        assert_eq!(sl.frame_count(), 2);
        assert!(s.slice(2..9).is_err());
        let b = s.select(&["b"]).unwrap();
        assert_eq!(b.marker_count(), 1);
        assert_eq!(b.sample(2, 0), Some([2.0; 3]));
        assert!(s.select(&["zz"]).is_err());
        assert!(s.decimate(0).is_err());
    }

    #[test]
    fn units() {
        assert_eq!(
            LengthUnit::from_label(" MM\0\0"),
            Some(LengthUnit::Millimetre)
        );
        assert_eq!(LengthUnit::from_label("m").map(|u| u.to_mm()), Some(1000.0));
        assert_eq!(LengthUnit::from_label("furlong"), None);
    }

    proptest! {
        #[test]
        fn gap_stats_count_missing(mask in proptest::collection::vec(any::<bool>(), 0..200)) {
            let samples: Vec<Sample> = mask.iter().map(|&m| if m { None } else { Some([1.0; 3]) }).collect();
            let s = MarkerSequence::from_samples(vec!["a".into()], 100.0, samples).unwrap();
            let g = s.gap_stats(0);
            prop_assert_eq!(g.missing_frames, mask.iter().filter(|&&m| m).count());
            let runs = s.gap_intervals(0);
            prop_assert!(runs.windows(2).all(|w| w[0].end < w[1].start));
            prop_assert_eq!(g.gaps, runs.len());
        }
    }
}
