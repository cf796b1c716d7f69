//! `handpose track` of one file whose frames are tracked while the rest of it is read.

use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use anyhow::{Result, anyhow};
use handpose::io::MarkerFile;
use handpose::io::StreamHead;
use handpose::io::atomic::StagedDir;
use handpose::kinematics::Hand;
use handpose::markers::MarkerSequence;
use handpose::pipeline::{self, ChosenSet, FrameStream, InputFile, PipelineError, Report};

use super::{
    Frames, Ran, TrackSetup, at, compile, file_name, filled_input, finish_run, run_tracker,
    track_read,
};
use crate::ui::Ui;

/// [`track_one`] with the frames tracked as the reader hands them over (a thread of its
/// own reads the file while the model is compiled and the first frames are tracked). The
/// outcome is [`track_read`]'s of the file read whole, errors and their order included: a
/// reading that fails is the error whatever the run did; when the file cannot be tracked
/// this way (no frames, no marker set, the model or the staging directory failing) it is
/// read to its end and given to [`track_read`].
pub(super) fn track_streamed(
    input: &Path,
    dir: &Path,
    setup: &TrackSetup,
    ui: &Ui,
    t0: Instant,
) -> Result<Report> {
    std::thread::scope(|scope| {
        let (head_tx, head_rx) = std::sync::mpsc::sync_channel(1);
        let (rows_tx, rows_rx) = std::sync::mpsc::channel();
        // The file once read, for the filled file's rows (rendered while tracking).
        let (file_tx, file_rx) = std::sync::mpsc::channel();
        let reader = scope.spawn(move || {
            let file = pipeline::load_marker_file_streamed(
                input,
                setup.units,
                |head| {
                    let _ = head_tx.send(head);
                },
                |rows| {
                    // A run that ended (failed) takes no more; the file is still read whole.
                    let _ = rows_tx.send(rows.to_vec());
                },
            );
            // The sequence under the names tracked, made here while the run tracks.
            let file = file.map(|f| {
                let seq = pipeline::strip_prefixes(&f.sequence);
                let f = Arc::new(f);
                // (No one takes it when the run ended already.)
                let _ = file_tx.send(Arc::clone(&f));
                (f, seq)
            });
            (file, t0.elapsed().as_secs_f64())
        });
        let started = start(dir, setup, head_rx.recv().ok(), compile(input, setup));
        let (head, skeleton, chosen, hand, staged) = match started {
            Start::Stream(started) => *started,
            Start::Whole(hand) => {
                drop(rows_rx);
                drop(file_rx);
                let (file, _, read_s) = read_whole(input, reader)?;
                return track_read(input, dir, setup, ui, owned(file), read_s, *hand);
            }
        };
        let bar = ui.bar(head.frames as u64, "tracking");
        bar.set_message(file_name(input));
        let names = skeleton.names().to_vec();
        let stream = FrameStream::new(rows_rx, skeleton, head.frames);
        let set = &chosen.set;
        let filled = filled_input(input, InputFile::Later(file_rx), set, stream.skeleton());
        let (tracked, rows, hand_warning) = run_tracker(
            Frames::Stream(stream),
            &hand,
            set,
            setup,
            &bar,
            staged.path(),
            filled,
        );
        bar.finish_and_clear();
        let (file, seq, read_s) = read_whole(input, reader)?;
        if seq.names() != names.as_slice() || seq.frame_count() != head.frames {
            // (Not expected: the head said otherwise than the file.) Tracked again, whole.
            drop(rows);
            drop(staged);
            return track_read(input, dir, setup, ui, owned(file), read_s, Ok(hand));
        }
        for w in &file.warnings {
            crate::ui::warn(&format!("{}: {w}", input.display()));
        }
        let run = Ran {
            seq,
            read_s,
            warnings: chosen.warnings.clone(),
            chosen,
            staged,
            tracked,
            rows,
            hand_warning,
        };
        finish_run(input, dir, setup, ui, &file, run)
    })
}

/// The reader of [`track_streamed`]: the file (or its error) and the reading's time, s.
type Reader<'s> = std::thread::ScopedJoinHandle<'s, (Result<Read, PipelineError>, f64)>;

/// The file read and its sequence with the names tracked ([`pipeline::strip_prefixes`]).
type Read = (Arc<MarkerFile>, MarkerSequence);

/// The file of [`read_whole`] owned (a copy only if the rows' thread still held it, which it
/// does not after its run).
fn owned(file: Arc<MarkerFile>) -> MarkerFile {
    Arc::try_unwrap(file).unwrap_or_else(|shared| (*shared).clone())
}

/// The file `reader` read, its sequence and the reading's time; the reading's error as
/// `input`'s.
fn read_whole(input: &Path, reader: Reader<'_>) -> Result<(Arc<MarkerFile>, MarkerSequence, f64)> {
    let (file, read_s) = reader
        .join()
        .map_err(|_| anyhow!("{}: the reader failed", input.display()))?;
    let (file, seq) = file.map_err(|e| at(input, e))?;
    Ok((file, seq, read_s))
}

/// How [`track_streamed`] goes on ([`start`]).
enum Start {
    /// Streamed: the reader's head, the sequence's names and rate (prefixes stripped), the
    /// marker set, the model and the output's staging directory.
    Stream(Box<(StreamHead, MarkerSequence, ChosenSet, Hand, StagedDir)>),
    /// The file tracked whole, with the model compiled ([`track_read`] says why not
    /// streamed, when it is an error).
    Whole(Box<Result<Hand>>),
}

/// How a streamed run goes on, given the reader's `head` (`None`: the reading failed
/// before it) and the model compiled.
fn start(dir: &Path, setup: &TrackSetup, head: Option<StreamHead>, hand: Result<Hand>) -> Start {
    let Some(head) = head.filter(|h| h.frames > 0) else {
        return Start::Whole(Box::new(hand));
    };
    let Ok(skeleton) = MarkerSequence::new(head.names.clone(), head.rate_hz) else {
        return Start::Whole(Box::new(hand));
    };
    let skeleton = pipeline::strip_prefixes(&skeleton);
    let Ok(chosen) = pipeline::choose_track_markerset(
        setup.markerset.as_deref(),
        setup.model_set.as_ref(),
        skeleton.names(),
    ) else {
        return Start::Whole(Box::new(hand));
    };
    let hand = match hand {
        Ok(hand) => hand,
        Err(e) => return Start::Whole(Box::new(Err(e))),
    };
    match StagedDir::begin(dir) {
        Ok(staged) => Start::Stream(Box::new((head, skeleton, chosen, hand, staged))),
        Err(_) => Start::Whole(Box::new(Ok(hand))),
    }
}
