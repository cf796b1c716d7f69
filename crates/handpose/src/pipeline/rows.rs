//! [`RowStream`]: the frame rows of a run's text files (`joints.csv`, `joints.mot`,
//! `markers.csv`, `pose.bvh`) rendered as rayon tasks while the run is still tracking, so
//! that writing the files after it is mostly copying text.

use std::cell::Cell;
use std::sync::Mutex;

use handpose_io::WriteError;
use handpose_kinematics::{Hand, Posture};
use handpose_tracking::PoseEstimate;

use super::outputs::{joint_table_of, marker_table_of, mot_table_of};

/// Frames per rendering task.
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

/// Renders the rows of a run's text files while it tracks: [`RowStream::offer`] the
/// estimates final so far after each frame (a part of [`PART_FRAMES`] new frames is
/// rendered as a task of the given rayon scope), [`RowStream::finish`] the run's
/// estimates, then, when the scope has ended, [`RowStream::into_rows`].
#[derive(Debug)]
pub struct RowStream<'h> {
    hand: &'h Hand,
    names: Vec<String>,
    rate_hz: f64,
    /// Frames handed to a task so far.
    sent: Cell<usize>,
    /// The parts rendered (in the order the tasks ended); `Err` for a part its table
    /// refused (the whole file is then rendered again, reporting the error as usual).
    parts: Mutex<Vec<Result<Part, WriteError>>>,
}

/// The rows of a run's four text files, every frame's, rendered by a [`RowStream`]
/// ([`TrackOutputs::rows`](super::TrackOutputs::rows)).
#[derive(Debug)]
pub struct RenderedRows {
    /// In frame order, consecutive from frame 0.
    parts: Vec<Part>,
}

impl<'h> RowStream<'h> {
    /// A stream for a run tracked with `hand`, of the markers `names` (the set's, in
    /// order) at `rate_hz`.
    pub fn new(hand: &'h Hand, names: Vec<String>, rate_hz: f64) -> RowStream<'h> {
        RowStream {
            hand,
            names,
            rate_hz,
            sent: Cell::new(0),
            parts: Mutex::new(Vec::new()),
        }
    }

    /// Hands the estimates after the last part to a task of `scope` when there are
    /// [`PART_FRAMES`] of them (`done`: the estimates final so far, in frame order).
    pub fn offer<'s>(&'s self, scope: &rayon::Scope<'s>, done: &[PoseEstimate]) {
        if done.len() >= self.sent.get() + PART_FRAMES {
            self.spawn(scope, done);
        }
    }

    /// Hands every estimate not yet handed over to a task of `scope` (`all`: the run's).
    pub fn finish<'s>(&'s self, scope: &rayon::Scope<'s>, all: &[PoseEstimate]) {
        if all.len() > self.sent.get() {
            self.spawn(scope, all);
        }
    }

    fn spawn<'s>(&'s self, scope: &rayon::Scope<'s>, done: &[PoseEstimate]) {
        let first = self.sent.get();
        let Some(new) = done.get(first..) else {
            return;
        };
        let estimates = new.to_vec();
        self.sent.set(done.len());
        let (hand, names, rate_hz, parts) = (self.hand, &self.names, self.rate_hz, &self.parts);
        scope.spawn(move |_| {
            let part = render(hand, names, rate_hz, first, &estimates);
            if let Ok(mut parts) = parts.lock() {
                parts.push(part);
            }
        });
    }

    /// The rows of frames `0..frames`, when the parts rendered are those (all of them,
    /// none refused); `None` otherwise (the files are then rendered whole).
    pub fn into_rows(self, frames: usize) -> Option<RenderedRows> {
        let parts = self.parts.into_inner().ok()?;
        let mut parts = parts.into_iter().collect::<Result<Vec<Part>, _>>().ok()?;
        parts.sort_by_key(|p| p.first);
        let mut next = 0;
        for p in &parts {
            if p.first != next {
                return None;
            }
            next += p.frames;
        }
        (next == frames).then_some(RenderedRows { parts })
    }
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
