//! [`render_while`]: the frame rows of a run's text files (`joints.csv`, `joints.mot`,
//! `markers.csv`, `pose.bvh`) rendered by a thread of their own while the run is still
//! tracking, so that writing the files after it is mostly copying text.

use std::sync::mpsc;

use handpose_io::WriteError;
use handpose_kinematics::{Hand, Posture};
use handpose_tracking::PoseEstimate;

use super::outputs::{joint_table_of, marker_table_of, mot_table_of};

/// Frames per part handed to the rendering thread.
const PART_FRAMES: usize = 256;

/// The rows of frames `first..first + frames` of the four text files.
#[derive(Debug)]
struct Part {
    first: usize,
    frames: usize,
    joints_csv: Vec<u8>,
    joints_mot: Vec<u8>,
    markers_csv: Vec<u8>,
    bvh: String,
}

/// The rows of a run's four text files, every frame's, rendered by [`render_while`]
/// ([`TrackOutputs::rows`](super::TrackOutputs::rows)).
#[derive(Debug)]
pub struct RenderedRows {
    /// In frame order, consecutive from frame 0.
    parts: Vec<Part>,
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
/// renders their rows. Returns what `run` returned and the rows of frames `0..frames`
/// when those are what was handed over (none refused by its table: the files are then
/// rendered whole, reporting the error as usual); `None` otherwise.
pub fn render_while<T>(
    hand: &Hand,
    names: &[String],
    rate_hz: f64,
    frames: usize,
    run: impl FnOnce(&mut RowSink) -> T,
) -> (T, Option<RenderedRows>) {
    std::thread::scope(|scope| {
        let (tx, rx) = mpsc::channel::<(usize, Vec<PoseEstimate>)>();
        let thread = std::thread::Builder::new()
            .name("rows".into())
            .spawn_scoped(scope, move || {
                rx.into_iter()
                    .map(|(first, est)| render(hand, names, rate_hz, first, &est))
                    .collect::<Result<Vec<Part>, WriteError>>()
            })
            .ok();
        let mut sink = RowSink {
            tx: thread.is_some().then_some(tx),
            sent: 0,
        };
        let out = run(&mut sink);
        drop(sink);
        let parts = thread.and_then(|t| t.join().ok()).and_then(Result::ok);
        (out, parts.and_then(|p| RenderedRows::of(p, frames)))
    })
}

/// The rows of `estimates`, frames `first..`, of the four files (each part validated as
/// its file's table is).
fn render(
    hand: &Hand,
    names: &[String],
    rate_hz: f64,
    first: usize,
    estimates: &[PoseEstimate],
) -> Result<Part, WriteError> {
    let joints = joint_table_of(estimates, rate_hz);
    joints.validate()?;
    let mut joints_csv = Vec::new();
    joints.write_rows(first, &mut joints_csv)?;
    let mot = mot_table_of(estimates, first, rate_hz);
    mot.validate()?;
    let mut joints_mot = Vec::new();
    mot.write_rows(&mut joints_mot)?;
    let markers = marker_table_of(names.to_vec(), estimates, rate_hz);
    markers.validate()?;
    let mut markers_csv = Vec::new();
    markers.write_rows(first, &mut markers_csv)?;
    let postures: Vec<Posture> = estimates.iter().map(|e| e.posture).collect();
    let mut bvh = String::new();
    handpose_io::bvh::push_motion(&mut bvh, hand, first, &postures)?;
    Ok(Part {
        first,
        frames: estimates.len(),
        joints_csv,
        joints_mot,
        markers_csv,
        bvh,
    })
}

impl RenderedRows {
    /// The rows of frames `0..frames` from `parts` (in frame order), if they are those.
    fn of(parts: Vec<Part>, frames: usize) -> Option<RenderedRows> {
        let mut next = 0;
        for p in &parts {
            if p.first != next {
                return None;
            }
            next += p.frames;
        }
        (next == frames).then_some(RenderedRows { parts })
    }

    /// `joints.csv`'s rows, in order.
    pub(super) fn joints_csv(&self) -> impl Iterator<Item = &[u8]> {
        self.parts.iter().map(|p| p.joints_csv.as_slice())
    }

    /// `joints.mot`'s rows, in order.
    pub(super) fn joints_mot(&self) -> impl Iterator<Item = &[u8]> {
        self.parts.iter().map(|p| p.joints_mot.as_slice())
    }

    /// `markers.csv`'s rows, in order.
    pub(super) fn markers_csv(&self) -> impl Iterator<Item = &[u8]> {
        self.parts.iter().map(|p| p.markers_csv.as_slice())
    }

    /// `pose.bvh`'s `MOTION` lines, in order.
    pub(super) fn bvh(&self) -> impl Iterator<Item = &[u8]> {
        self.parts.iter().map(|p| p.bvh.as_bytes())
    }
}
