//! [`FrameStream`]: the frames of a marker file handed over by the thread that reads it
//! ([`handpose_io::read_marker_file_streamed`]), so that a run tracks the first frames while
//! the rest of the file is read ([`track_stream`](super::track_stream)).

use std::sync::mpsc;

use handpose_markers::{MarkerSequence, Sample};

use super::PipelineError;
use super::track::Frames;

/// Frames of the file handed over at a time ([`handpose_io::read_marker_file_streamed`]'s
/// `every`, in lines).
pub const STREAM_LINES: usize = 256;

/// What the first frames are given to ([`FrameStream::on_first`]).
type OnFirst<'a> = Box<dyn FnOnce(MarkerSequence) + Send + 'a>;

/// The frames of a marker file as its reader hands them over: the samples of the next
/// frames (one per marker and frame, frame after frame) received from a channel, and the
/// file's names, rate and frame count known before the first of them.
pub struct FrameStream<'a> {
    rx: mpsc::Receiver<Vec<Sample>>,
    skeleton: MarkerSequence,
    frames: usize,
    /// The samples received last and where the next frame starts in them.
    chunk: Vec<Sample>,
    at: usize,
    /// Frames handed out so far.
    given: usize,
    /// The first frames' samples, until `on_first` has them.
    first: Vec<Sample>,
    first_frames: usize,
    on_first: Option<OnFirst<'a>>,
}

impl std::fmt::Debug for FrameStream<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FrameStream")
            .field("names", &self.skeleton.names())
            .field("frames", &self.frames)
            .finish_non_exhaustive()
    }
}

impl<'a> FrameStream<'a> {
    /// The frames received from `rx` of a file of `frames` frames whose sequence has the
    /// names and rate of `skeleton` (with no frames: e.g. [`strip_prefixes`](super::strip_prefixes)
    /// of [`MarkerSequence::new`] of the reader's [`handpose_io::StreamHead`]).
    pub fn new(rx: mpsc::Receiver<Vec<Sample>>, skeleton: MarkerSequence, frames: usize) -> Self {
        Self {
            rx,
            skeleton,
            frames,
            chunk: Vec::new(),
            at: 0,
            given: 0,
            first: Vec::new(),
            first_frames: 0,
            on_first: None,
        }
    }

    /// The names and rate of the file's sequence (no frames).
    pub fn skeleton(&self) -> &MarkerSequence {
        &self.skeleton
    }

    /// The frames the file holds (when it reads without error).
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Calls `f` with the sequence of the first `n` frames (at most the file's) once they
    /// are received (never when the stream ends before).
    pub fn on_first(&mut self, n: usize, f: impl FnOnce(MarkerSequence) + Send + 'a) {
        self.first_frames = n.min(self.frames);
        self.on_first = Some(Box::new(f));
    }

    /// Every frame not yet received as a sequence (of the skeleton's names and rate); the
    /// frames given already are not in it.
    pub fn collect(&mut self) -> Result<MarkerSequence, PipelineError> {
        let mut samples = self.chunk.split_off(self.at.min(self.chunk.len()));
        self.at = 0;
        self.chunk.clear();
        for c in self.rx.iter() {
            samples.extend_from_slice(&c);
        }
        let mut seq = MarkerSequence::from_samples(
            self.skeleton.names().to_vec(),
            self.skeleton.rate_hz(),
            samples,
        )?;
        seq.set_first_frame_in_file(self.skeleton.first_frame_in_file());
        Ok(seq)
    }

    /// Hands the first frames to `on_first` when they are all received.
    fn give_first(&mut self, frame: usize) {
        let w = self.skeleton.marker_count();
        if self.on_first.is_none() || frame >= self.first_frames {
            return;
        }
        self.first
            .extend_from_slice(&self.chunk[self.at..self.at + w]);
        if frame + 1 == self.first_frames
            && let Some(f) = self.on_first.take()
            && let Ok(seq) = MarkerSequence::from_samples(
                self.skeleton.names().to_vec(),
                self.skeleton.rate_hz(),
                std::mem::take(&mut self.first),
            )
        {
            f(seq);
        }
    }
}

impl Frames for FrameStream<'_> {
    fn next_frame(&mut self) -> Option<&[Sample]> {
        let w = self.skeleton.marker_count();
        if w == 0 {
            return None;
        }
        while self.at >= self.chunk.len() {
            self.chunk = self.rx.recv().ok()?;
            self.at = 0;
        }
        if self.chunk.len() < self.at + w {
            return None;
        }
        self.give_first(self.given);
        let at = self.at;
        self.at += w;
        self.given += 1;
        Some(&self.chunk[at..at + w])
    }
}
