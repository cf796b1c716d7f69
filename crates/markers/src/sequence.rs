//! [`MarkerSequence`]: construction, computed flags and access.

use crate::{Sample, SequenceError};

mod reshape;

/// How many names [`summarize_names`] lists before it says how many there are in all.
pub const NAMES_IN_SUMMARY: usize = 12;

/// A list of names for a one-line message: comma separated, the first
/// [`NAMES_IN_SUMMARY`] then `..., (N in all)`; `none` for an empty list.
pub fn summarize_names(names: &[String]) -> String {
    if names.is_empty() {
        return "none".into();
    }
    let mut s = names
        .iter()
        .take(NAMES_IN_SUMMARY)
        .cloned()
        .collect::<Vec<_>>()
        .join(", ");
    if names.len() > NAMES_IN_SUMMARY {
        s.push_str(&format!(", ... ({} in all)", names.len()));
    }
    s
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

    /// The column of each of `names` (in that order), `None` where the sequence has no marker
    /// of that name.
    pub fn marker_indices<'a>(
        &self,
        names: impl IntoIterator<Item = &'a str>,
    ) -> Vec<Option<usize>> {
        names.into_iter().map(|n| self.marker_index(n)).collect()
    }

    /// The marker names for a message: the first [`NAMES_IN_SUMMARY`], then how many there
    /// are in all ([`summarize_names`]).
    pub fn names_summary(&self) -> String {
        summarize_names(&self.names)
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
}
