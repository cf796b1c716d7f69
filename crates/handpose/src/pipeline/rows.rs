//! [`render_while`]: the frame rows of a run's text files (`joints.csv`, `joints.mot`,
//! `markers.csv`, `pose.bvh`) rendered by a thread of their own while the run is still
//! tracking, and written as they come into the files of a staging directory
//! ([`StreamedFile`]), so that the disk writes them while the run tracks and the job's
//! end has only to move them into place.

use std::path::Path;
use std::sync::{Mutex, mpsc};

use handpose_io::atomic::StreamedFile;
use handpose_io::{IoError, WriteError};
use handpose_kinematics::{Hand, Posture};
use handpose_tracking::PoseEstimate;

use super::outputs::{joint_table_of, marker_table_of, mot_table_of};

/// Frames per part handed to the rendering thread.
const PART_FRAMES: usize = 256;

/// The four text files, in the order of [`Part`]'s buffers.
pub(super) const ROW_FILES: [&str; 4] = ["joints.csv", "joints.mot", "markers.csv", "pose.bvh"];

/// The rows of one part of frames of the four text files (buffers reused part after part).
#[derive(Debug, Default)]
struct Part {
    joints_csv: Vec<u8>,
    joints_mot: Vec<u8>,
    markers_csv: Vec<u8>,
    bvh: String,
}

/// A run's four text files, every frame's rows written by [`render_while`] into a staging
/// directory, not yet moved to their names ([`TrackOutputs::rows`](super::TrackOutputs::rows)).
#[derive(Debug)]
pub struct RenderedRows {
    /// In [`ROW_FILES`]' order; each taken when it is moved into place.
    files: [Mutex<Option<StreamedFile>>; 4],
}

/// Where a run hands its final estimates to the rendering thread of [`render_while`].
#[derive(Debug)]
pub struct RowSink {
    /// `None` when the thread could not be started (nothing is rendered).
    tx: Option<mpsc::Sender<(usize, Vec<PoseEstimate>)>>,
    /// Frames handed over so far.
    sent: usize,
}

impl RowSink {
    /// Hands the estimates after the last part over when there are [`PART_FRAMES`] of
    /// them (`done`: the estimates final so far, in frame order).
    pub fn offer(&mut self, done: &[PoseEstimate]) {
        if done.len() >= self.sent + PART_FRAMES {
            self.send(done);
        }
    }

    /// Hands every estimate not yet handed over (`all`: the run's).
    pub fn finish(&mut self, all: &[PoseEstimate]) {
        if all.len() > self.sent {
            self.send(all);
        }
    }

    fn send(&mut self, done: &[PoseEstimate]) {
        let (Some(tx), Some(new)) = (&self.tx, done.get(self.sent..)) else {
            return;
        };
        // A send fails only when the thread has ended: nothing more is rendered then.
        if tx.send((self.sent, new.to_vec())).is_err() {
            self.tx = None;
        }
        self.sent = done.len();
    }
}

/// Runs `run` (a run of `hand` over `frames` frames of the markers `names`, the set's in
/// order, at `rate_hz`) with a [`RowSink`] it hands its estimates to, while a thread of
/// its own (not a rayon task: it waits for parts without spinning, and needs no pool)
/// renders their rows and appends them to the four files [`ROW_FILES`] in `into` (a
/// staging directory, [`handpose_io::atomic::StagedDir`]), their headers first. Returns
/// what `run` returned and the files when they hold every frame `0..frames` (no part
/// refused by its table, no write failed: otherwise the files are removed and rendered
/// whole later, which reports the error as usual); `None` otherwise.
pub fn render_while<T>(
    hand: &Hand,
    names: &[String],
    rate_hz: f64,
    frames: usize,
    into: &Path,
    run: impl FnOnce(&mut RowSink) -> T,
) -> (T, Option<RenderedRows>) {
    std::thread::scope(|scope| {
        let (tx, rx) = mpsc::channel::<(usize, Vec<PoseEstimate>)>();
        let thread = std::thread::Builder::new()
            .name("rows".into())
            .spawn_scoped(scope, move || -> Option<RenderedRows> {
                let mut files = start_files(into, hand, names, frames, rate_hz).ok()?;
                let mut part = Part::default();
                let mut next = 0;
                for (first, est) in rx {
                    if first != next {
                        return None;
                    }
                    render(hand, names, rate_hz, first, &est, &mut part).ok()?;
                    let bytes = [
                        part.joints_csv.as_slice(),
                        &part.joints_mot,
                        &part.markers_csv,
                        part.bvh.as_bytes(),
                    ];
                    for (f, b) in files.iter_mut().zip(bytes) {
                        f.write_all(b).ok()?;
                    }
                    next += est.len();
                }
                (next == frames).then(|| RenderedRows {
                    files: files.map(|f| Mutex::new(Some(f))),
                })
            })
            .ok();
        let mut sink = RowSink {
            tx: thread.is_some().then_some(tx),
            sent: 0,
        };
        let out = run(&mut sink);
        drop(sink);
        (out, thread.and_then(|t| t.join().ok()).flatten())
    })
}

/// The four files of [`ROW_FILES`] started in `dir`, each with its header (for `frames`
/// frames of the markers `names` at `rate_hz`).
fn start_files(
    dir: &Path,
    hand: &Hand,
    names: &[String],
    frames: usize,
    rate_hz: f64,
) -> Result<[StreamedFile; 4], IoError> {
    let mut heads: [Vec<u8>; 4] = Default::default();
    let made = (|| -> Result<(), WriteError> {
        joint_table_of(&[], rate_hz).write_header(&mut heads[0])?;
        mot_table_of(&[], 0, rate_hz).write_header(frames, &mut heads[1])?;
        marker_table_of(names.to_vec(), &[], rate_hz).write_header(&mut heads[2])?;
        heads[3] = handpose_io::bvh::bvh_header(hand, frames, rate_hz)?.into_bytes();
        Ok(())
    })();
    made.map_err(|error| IoError::Write {
        path: dir.to_path_buf(),
        error,
    })?;
    let mut files = Vec::with_capacity(4);
    for (name, head) in ROW_FILES.iter().zip(&heads) {
        let mut f = StreamedFile::create(&dir.join(name))?;
        f.write_all(head)?;
        files.push(f);
    }
    files.try_into().map_err(|_| IoError::Io {
        path: dir.to_path_buf(),
        error: std::io::Error::other("four files"),
    })
}

/// The rows of `estimates`, frames `first..`, of the four files into `part` (its buffers
/// cleared first; each part validated as its file's table is).
fn render(
    hand: &Hand,
    names: &[String],
    rate_hz: f64,
    first: usize,
    estimates: &[PoseEstimate],
    part: &mut Part,
) -> Result<(), WriteError> {
    let joints = joint_table_of(estimates, rate_hz);
    joints.validate()?;
    part.joints_csv.clear();
    joints.write_rows(first, &mut part.joints_csv)?;
    let mot = mot_table_of(estimates, first, rate_hz);
    mot.validate()?;
    part.joints_mot.clear();
    mot.write_rows(&mut part.joints_mot)?;
    let markers = marker_table_of(names.to_vec(), estimates, rate_hz);
    markers.validate()?;
    part.markers_csv.clear();
    markers.write_rows(first, &mut part.markers_csv)?;
    let postures: Vec<Posture> = estimates.iter().map(|e| e.posture).collect();
    part.bvh.clear();
    handpose_io::bvh::push_motion(&mut part.bvh, hand, first, &postures)?;
    Ok(())
}

impl RenderedRows {
    /// The file `name` of [`ROW_FILES`] moved to `path` (synced as
    /// [`handpose_io::write_atomically`] syncs), when it was written here for that path;
    /// `None` otherwise (the caller renders it whole).
    pub(super) fn finish(&self, name: &str, path: &Path) -> Option<Result<(), IoError>> {
        let i = ROW_FILES.iter().position(|n| *n == name)?;
        let mut slot = self.files[i].lock().ok()?;
        if slot.as_ref().is_none_or(|f| f.path() != path) {
            return None;
        }
        slot.take().map(StreamedFile::finish)
    }
}
