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

#[cfg(test)]
mod tests {
    use std::path::{Path, PathBuf};

    use handpose_kinematics::{Hand, HandModel};

    use super::*;
    use crate::pipeline::{self, TrackOptions};

    fn excerpt() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../fixtures/hand_embodiment/recording_excerpt.tsv")
    }

    /// What [`streamed`] gives: the run (none without the reader's head), the first 200
    /// frames' sequence (when they were read) and the reading.
    type Streamed = (
        Option<Result<pipeline::Tracked, PipelineError>>,
        Option<MarkerSequence>,
        Result<handpose_io::MarkerFile, PipelineError>,
    );

    /// The frames of `path` tracked as its reader hands them over.
    fn streamed(path: &Path, hand: &Hand, opts: &TrackOptions) -> Streamed {
        std::thread::scope(|s| {
            let (head_tx, head_rx) = mpsc::sync_channel(1);
            let (tx, rx) = mpsc::channel();
            let reader = s.spawn(move || {
                pipeline::load_marker_file_streamed(
                    path,
                    None,
                    |h| head_tx.send(h).unwrap(),
                    |rows| {
                        let _ = tx.send(rows.to_vec());
                    },
                )
            });
            let run = head_rx.recv().ok().map(|head| {
                let skeleton = pipeline::strip_prefixes(
                    &MarkerSequence::new(head.names, head.rate_hz).unwrap(),
                );
                let set = pipeline::resolve_markerset(None, skeleton.names()).unwrap();
                let mut stream = FrameStream::new(rx, skeleton, head.frames);
                let (first_tx, first_rx) = mpsc::channel();
                stream.on_first(pipeline::CHIRALITY_FRAMES, move |seq| {
                    first_tx.send(seq).unwrap()
                });
                let run = pipeline::track_stream(stream, hand, &set, opts, &mut |_, _| {});
                (run, first_rx.try_recv().ok())
            });
            let file = reader.join().unwrap();
            let (run, first) = run.unzip();
            (run, first.flatten(), file)
        })
    }

    #[test]
    fn a_file_tracked_as_it_is_read_is_the_file_tracked_after_reading() {
        let path = excerpt();
        let file = pipeline::load_marker_file(&path, None).unwrap();
        let seq = pipeline::strip_prefixes(&file.sequence);
        let set = pipeline::resolve_markerset(None, seq.names()).unwrap();
        let hand = Hand::new(HandModel::average_right()).unwrap();
        for unlabeled in [false, true] {
            let opts = TrackOptions {
                unlabeled,
                ..TrackOptions::default()
            };
            let whole = pipeline::track_compiled(&seq, &hand, &set, &opts, &mut |_, _| {}).unwrap();
            let (run, first, read) = streamed(&path, &hand, &opts);
            let run = run.unwrap().unwrap();
            assert_eq!(run.estimates, whole.estimates, "unlabeled {unlabeled}");
            assert_eq!(run.sources, whole.sources);
            assert_eq!(run.columns, whole.columns);
            assert_eq!(read.unwrap().sequence, file.sequence);
            let head = seq.slice(0..pipeline::CHIRALITY_FRAMES).unwrap();
            assert_eq!(first.unwrap().samples(), head.samples());
        }
    }

    #[test]
    fn a_file_that_fails_to_read_ends_the_stream_before_the_bad_row() {
        let text = std::fs::read_to_string(excerpt()).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let hand = Hand::new(HandModel::average_right()).unwrap();
        let lines = text.split('\n').count();
        for bad in [14, 400, lines - 1] {
            let cut: Vec<&str> = text
                .split('\n')
                .enumerate()
                .map(|(i, l)| if i + 1 == bad { "1\t2" } else { l })
                .collect();
            let path = dir.path().join(format!("bad{bad}.tsv"));
            std::fs::write(&path, cut.join("\n")).unwrap();
            let (run, first, read) = streamed(&path, &hand, &TrackOptions::default());
            let e = read.unwrap_err().to_string();
            assert!(e.contains(&format!("line {bad}:")), "{e}");
            // The rows before the bad one at most were tracked.
            let tracked = run.unwrap().unwrap().estimates.len();
            assert!(tracked < bad, "line {bad}: {tracked} frames tracked");
            assert_eq!(first.is_some(), tracked >= pipeline::CHIRALITY_FRAMES);
        }
    }
}
