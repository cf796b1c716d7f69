//! Marker trajectories, the data every other handpose crate exchanges.
//!
//! A [`MarkerSequence`] holds the named 3-D samples of a recording at a fixed
//! rate, always in millimetres, with missing samples explicit (`None`). It is
//! what `handpose-io` reads from C3D, TSV, TRC and CSV files, what
//! `handpose-synth` makes, and what calibration and tracking consume. It knows
//! nothing of files, hand models or threads.
//!
//! Every present sample is either *measured* (seen by the capture system) or
//! *computed* (gap-filled, interpolated or predicted): [`MarkerSequence::set_sample`]
//! and [`MarkerSequence::push_frame_flagged`] store the flag,
//! [`MarkerSequence::is_computed`] reads it, and slicing, decimating, selecting
//! and renaming keep it. A sequence in which nothing was computed stores no
//! flags at all (the mask is allocated on the first computed sample).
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
    /// A (frame, marker) index outside the sequence.
    #[error(
        "sample (frame {frame}, marker {marker}) is outside {frames} frames x {markers} markers"
    )]
    BadIndex {
        /// Requested 0-based frame.
        frame: usize,
        /// Requested 0-based marker.
        marker: usize,
        /// Number of frames in the sequence.
        frames: usize,
        /// Number of markers in the sequence.
        markers: usize,
    },
    /// A list of per-sample flags whose length does not match the samples.
    #[error("{got} computed flags given for {expected} samples")]
    FlagCount {
        /// Number of samples.
        expected: usize,
        /// Number of flags given.
        got: usize,
    },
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
/// Every stored coordinate is finite; a missing sample is `None`. A present
/// sample is measured unless flagged computed (see the crate documentation);
/// a missing sample is never computed.
///
/// Equality compares names, rate, first frame number, samples and the
/// computed flags (an all-measured sequence equals one whose mask was never
/// allocated).
#[derive(Debug, Clone)]
pub struct MarkerSequence {
    names: Vec<String>,
    rate_hz: f64,
    first_frame_in_file: u64,
    samples: Vec<Sample>,
    /// Frame-major computed flags: empty while no sample is computed,
    /// otherwise exactly `samples.len()` long.
    computed: Vec<bool>,
}

impl PartialEq for MarkerSequence {
    fn eq(&self, other: &Self) -> bool {
        self.names == other.names
            && self.rate_hz == other.rate_hz
            && self.first_frame_in_file == other.first_frame_in_file
            && self.samples == other.samples
            && (0..self.samples.len()).all(|i| self.flag(i) == other.flag(i))
    }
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
            computed: Vec::new(),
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
        if !self.computed.is_empty() {
            self.computed.resize(self.samples.len(), false);
        }
        Ok(())
    }

    /// Appends one frame with a computed flag per sample (`computed[m]` for
    /// marker `m`; a flag on a missing sample is ignored). Checks like
    /// [`push_frame`](Self::push_frame).
    pub fn push_frame_flagged(
        &mut self,
        frame: &[Sample],
        computed: &[bool],
    ) -> Result<(), SequenceError> {
        if computed.len() != frame.len() {
            return Err(SequenceError::FlagCount {
                expected: frame.len(),
                got: computed.len(),
            });
        }
        let start = self.samples.len();
        self.push_frame(frame)?;
        for (m, (&c, s)) in computed.iter().zip(frame).enumerate() {
            if c && s.is_some() {
                self.set_flag(start + m, true);
            }
        }
        Ok(())
    }

    /// A sequence from frame-major samples and their computed flags (same
    /// length; flags on missing samples are ignored). Checks like
    /// [`from_samples`](Self::from_samples).
    pub fn from_samples_flagged(
        names: Vec<String>,
        rate_hz: f64,
        samples: Vec<Sample>,
        computed: Vec<bool>,
    ) -> Result<Self, SequenceError> {
        if computed.len() != samples.len() {
            return Err(SequenceError::FlagCount {
                expected: samples.len(),
                got: computed.len(),
            });
        }
        let mut seq = Self::from_samples(names, rate_hz, samples)?;
        if computed
            .iter()
            .zip(&seq.samples)
            .any(|(&c, s)| c && s.is_some())
        {
            seq.computed = computed
                .iter()
                .zip(&seq.samples)
                .map(|(&c, s)| c && s.is_some())
                .collect();
        }
        Ok(seq)
    }

    /// Replaces one sample and its provenance (`computed`: gap-filled or
    /// predicted rather than measured; ignored when `sample` is `None`).
    /// Errors, leaving the sequence unchanged, when the index is out of range
    /// or a coordinate is not finite.
    pub fn set_sample(
        &mut self,
        frame: usize,
        marker: usize,
        sample: Sample,
        computed: bool,
    ) -> Result<(), SequenceError> {
        let frames = self.frame_count();
        let markers = self.names.len();
        if frame >= frames || marker >= markers {
            return Err(SequenceError::BadIndex {
                frame,
                marker,
                frames,
                markers,
            });
        }
        self.check_sample(frame, marker, &sample)?;
        let i = frame * markers + marker;
        self.samples[i] = sample;
        self.set_flag(i, computed && sample.is_some());
        Ok(())
    }

    fn flag(&self, i: usize) -> bool {
        self.computed.get(i).copied().unwrap_or(false)
    }

    fn set_flag(&mut self, i: usize, value: bool) {
        if self.computed.is_empty() {
            if !value {
                return;
            }
            self.computed = vec![false; self.samples.len()];
        }
        self.computed[i] = value;
    }

    /// Whether a sample is computed (gap-filled or predicted); `false` for a
    /// measured or missing sample and for an index out of range.
    pub fn is_computed(&self, frame: usize, marker: usize) -> bool {
        if marker >= self.names.len() || self.computed.is_empty() {
            return false;
        }
        self.flag(frame * self.names.len() + marker)
    }

    /// Number of computed samples of one marker (0 for an unknown index).
    pub fn computed_count(&self, marker: usize) -> usize {
        let w = self.names.len();
        if marker >= w || self.computed.is_empty() {
            return 0;
        }
        self.computed
            .iter()
            .skip(marker)
            .step_by(w)
            .filter(|&&c| c)
            .count()
    }

    /// Whether any sample of the sequence is computed.
    pub fn any_computed(&self) -> bool {
        self.computed.iter().any(|&c| c)
    }

    /// The frame-major computed flags, `None` when no sample was ever flagged
    /// (every present sample measured).
    pub fn computed_mask(&self) -> Option<&[bool]> {
        (!self.computed.is_empty()).then_some(self.computed.as_slice())
    }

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
    fn computed_flags_survive_reshaping() {
        let mut s = seq3();
        assert_eq!(s.computed_mask(), None);
        assert!(!s.any_computed());
        // Fill the gap of "a" at frame 1 and of "b" at frame 0.
        s.set_sample(1, 0, Some([0.5; 3]), true).unwrap();
        s.set_sample(0, 1, Some([2.0; 3]), true).unwrap();
        assert!(s.is_computed(1, 0) && s.is_computed(0, 1));
        assert!(!s.is_computed(0, 0) && !s.is_computed(3, 1) && !s.is_computed(9, 9));
        assert_eq!((s.computed_count(0), s.computed_count(1)), (1, 1));
        // A frame pushed later is measured.
        s.push_frame(&[Some([3.0; 3]), Some([3.0; 3])]).unwrap();
        assert!(!s.is_computed(4, 0));
        let sl = s.slice(1..3).unwrap();
        assert!(sl.is_computed(0, 0) && !sl.is_computed(1, 0));
        assert_eq!(sl.computed_count(1), 0);
        let d = s.decimate(2).unwrap();
        assert_eq!((d.computed_count(0), d.computed_count(1)), (0, 1));
        assert!(d.is_computed(0, 1));
        let b = s.select(&["b", "a"]).unwrap();
        assert!(b.is_computed(0, 0) && b.is_computed(1, 1));
        let r = s.with_names(vec!["x".into(), "y".into()]).unwrap();
        assert!(r.is_computed(1, 0));
        // Overwriting with a measured sample or a gap clears the flag.
        s.set_sample(1, 0, Some([0.5; 3]), false).unwrap();
        s.set_sample(0, 1, None, true).unwrap();
        assert!(!s.any_computed());
        assert_eq!(s.computed_count(1), 0);
        // Equal to a sequence that never had a mask.
        let mut t = seq3();
        t.set_sample(1, 0, Some([0.5; 3]), false).unwrap();
        t.push_frame(&[Some([3.0; 3]), Some([3.0; 3])]).unwrap();
        assert_eq!(s, t);
    }

    #[test]
    fn set_sample_checks_like_push_frame() {
        let mut s = seq3();
        let before = s.clone();
        assert!(matches!(
            s.set_sample(4, 0, Some([0.0; 3]), true),
            Err(SequenceError::BadIndex { frame: 4, .. })
        ));
        assert!(matches!(
            s.set_sample(0, 2, None, false),
            Err(SequenceError::BadIndex { marker: 2, .. })
        ));
        assert!(matches!(
            s.set_sample(0, 0, Some([f64::NAN, 0.0, 0.0]), true),
            Err(SequenceError::NonFinite { frame: 0, .. })
        ));
        assert_eq!(s, before);
        assert_eq!(s.computed_mask(), None);
        assert!(matches!(
            s.push_frame_flagged(&[None, None], &[true]),
            Err(SequenceError::FlagCount { .. })
        ));
        s.push_frame_flagged(&[None, Some([1.0; 3])], &[true, true])
            .unwrap();
        assert!(!s.is_computed(4, 0) && s.is_computed(4, 1));
        let f = MarkerSequence::from_samples_flagged(
            vec!["a".into()],
            1.0,
            vec![Some([0.0; 3]), None],
            vec![true, true],
        )
        .unwrap();
        assert_eq!(f.computed_count(0), 1);
        assert!(!f.is_computed(1, 0));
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
