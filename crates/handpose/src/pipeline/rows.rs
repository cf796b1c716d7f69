//! [`render_while`]: the frame rows of a run's text files (`joints.csv`, `joints.mot`,
//! `markers.csv`, `pose.bvh`) rendered by two threads of their own while the run is still
//! tracking, and written as they come into the files of a staging directory
//! ([`StreamedFile`]), so that the disk writes them while the run tracks and the job's
//! end has only to move them into place; and the rows of a QTM TSV input's
//! `markers_filled.tsv` (whose header, which says which markers were filled, is written
//! last, [`RenderedRows::write_filled`]).

use std::path::Path;
use std::sync::{Arc, Mutex, mpsc};

use handpose_io::atomic::StreamedFile;
use handpose_io::{IoError, MarkerFile, Metadata, WriteError};
use handpose_kinematics::{Hand, Posture};
use handpose_markers::{MarkerSequence, Sample};
use handpose_tracking::PoseEstimate;

use super::outputs::{filled_samples, joint_table_of, marker_table_of, mot_table_of};

/// Frames per part handed to the rendering thread.
const PART_FRAMES: usize = 256;

/// The four text files, in the order of [`Part`]'s buffers.
pub(super) const ROW_FILES: [&str; 4] = ["joints.csv", "joints.mot", "markers.csv", "pose.bvh"];

/// The rows of one part of frames of the text files (buffers reused part after part).
#[derive(Debug, Default)]
struct Part {
    joints_csv: Vec<u8>,
    joints_mot: Vec<u8>,
    markers_csv: Vec<u8>,
}

/// A run's four text files, every frame's rows written by [`render_while`] into a staging
/// directory, not yet moved to their names ([`TrackOutputs::rows`](super::TrackOutputs::rows)),
/// and the rows of the filled file when it was asked for.
#[derive(Debug)]
pub struct RenderedRows {
    /// In [`ROW_FILES`]' order; each taken when it is moved into place (`None`: rendered
    /// whole by the caller).
    files: [Mutex<Option<StreamedFile>>; 4],
    /// The rows of `markers_filled.tsv` (taken when it is written).
    filled: Mutex<Option<FilledRows>>,
}

/// What the rows of a QTM TSV input's `markers_filled.tsv` are rendered from
/// ([`render_while`]): the input file and, per marker of the run's set, its column there
/// ([`handpose_tracking::marker_columns`]: the run's [`Tracked::columns`](super::Tracked::columns)).
#[derive(Debug)]
pub struct FilledInput<'a> {
    /// The input file, read already or handed over by its reader once read.
    pub file: InputFile<'a>,
    /// Per marker of the set: the file's column of the same name.
    pub columns: Vec<Option<usize>>,
}

/// The input file of a [`FilledInput`].
#[derive(Debug)]
pub enum InputFile<'a> {
    /// Read already.
    Read(&'a MarkerFile),
    /// Sent by its reader once read (never, when the reading fails: no filled rows then).
    Later(mpsc::Receiver<Arc<MarkerFile>>),
}

/// The rows of `markers_filled.tsv` rendered while tracking ([`tsv::push_rows`] of every
/// frame of [`filled_sequence`](super::filled_sequence)), with what they were made from.
#[derive(Debug)]
struct FilledRows {
    rows: String,
    frames: usize,
    /// Per column of the file: a sample filled.
    computed: Vec<bool>,
    columns: Vec<Option<usize>>,
    /// The file written as the rows came, under the header of `expected` (the columns
    /// expected to be filled: those of the set's markers with a gap); used when that is the
    /// header of the columns filled.
    streamed: Option<(StreamedFile, Vec<bool>)>,
}

/// The filled rows being rendered, part after part, once the file is there.
struct FilledState<'a> {
    input: FilledInput<'a>,
    /// Where the file is streamed to (the staging directory's `markers_filled.tsv`).
    path: std::path::PathBuf,
    /// Rows rendered but not yet written to the streamed file, from this byte on.
    unwritten: usize,
    /// The file once it is there.
    file: Option<FileRef<'a>>,
    /// Parts received before the file.
    pending: Vec<(usize, Arc<Vec<PoseEstimate>>)>,
    rows: FilledRows,
    /// One frame's filled samples (reused).
    row: Vec<Sample>,
    /// False after a part out of order or a frame the file lacks: no filled rows.
    ok: bool,
}

/// The input file of a [`FilledState`], borrowed or shared.
enum FileRef<'a> {
    Read(&'a MarkerFile),
    Shared(Arc<MarkerFile>),
}

impl FileRef<'_> {
    fn file(&self) -> &MarkerFile {
        match self {
            FileRef::Read(f) => f,
            FileRef::Shared(f) => f,
        }
    }

    fn sequence(&self) -> &MarkerSequence {
        &self.file().sequence
    }

    fn metadata(&self) -> &Metadata {
        &self.file().metadata
    }
}

impl<'a> FilledState<'a> {
    fn new(input: FilledInput<'a>, dir: &Path) -> Self {
        let columns = input.columns.clone();
        Self {
            input,
            path: dir.join(super::filled_name(handpose_io::Format::Tsv)),
            unwritten: 0,
            file: None,
            pending: Vec::new(),
            rows: FilledRows {
                rows: String::new(),
                frames: 0,
                computed: Vec::new(),
                columns,
                streamed: None,
            },
            row: Vec::new(),
            ok: true,
        }
    }

    /// The file, when it is there (`wait`: waiting for its reader).
    fn file(&mut self, wait: bool) -> bool {
        if self.file.is_none() {
            self.file = match &self.input.file {
                InputFile::Read(f) => Some(FileRef::Read(f)),
                InputFile::Later(rx) if wait => rx.recv().ok().map(FileRef::Shared),
                InputFile::Later(rx) => rx.try_recv().ok().map(FileRef::Shared),
            };
            if let Some(f) = &self.file {
                let seq = f.sequence();
                self.rows.computed = vec![false; seq.marker_count()];
                self.rows
                    .rows
                    .reserve(seq.frame_count() * 32 * (seq.marker_count() + 1));
                self.rows.streamed = start_filled(&self.path, f, &self.rows.columns);
            }
        }
        self.file.is_some()
    }

    /// The rows not yet in the streamed file appended to it (it is given up when a write
    /// fails: the rows are written whole at the end then).
    fn stream(&mut self) {
        if let Some((f, _)) = self.rows.streamed.as_mut() {
            if f.write_all(&self.rows.rows.as_bytes()[self.unwritten..])
                .is_err()
            {
                self.rows.streamed = None;
            }
            self.unwritten = self.rows.rows.len();
        }
    }

    /// Renders the part (`first`, `est`), or keeps it until the file is there.
    fn offer(&mut self, first: usize, est: Arc<Vec<PoseEstimate>>) {
        self.pending.push((first, est));
        if self.file(false) {
            self.render_pending();
        }
    }

    /// After the last part: renders what is left, waiting for the file.
    fn finish(mut self, frames: usize) -> Option<FilledRows> {
        if !self.file(true) {
            return None;
        }
        self.render_pending();
        (self.ok && self.rows.frames == frames).then_some(self.rows)
    }

    fn render_pending(&mut self) {
        let Some(file) = &self.file else {
            return;
        };
        let seq = file.sequence();
        let number = seq.first_frame_in_file().max(1);
        for (first, est) in self.pending.drain(..) {
            if first != self.rows.frames || first + est.len() > seq.frame_count() {
                self.ok = false;
            }
            if !self.ok {
                continue;
            }
            for (i, e) in est.iter().enumerate() {
                let k = first + i;
                let frame = seq.frame(k);
                self.row.clear();
                self.row.extend_from_slice(frame);
                // As filled_sequence fills them.
                for (c, p) in filled_samples(e, &self.rows.columns, frame) {
                    self.row[c] = Some(p);
                    self.rows.computed[c] = true;
                }
                handpose_io::tsv::push_rows(
                    &mut self.rows.rows,
                    k,
                    number + k as u64,
                    seq.rate_hz(),
                    [self.row.as_slice()],
                );
            }
            self.rows.frames += est.len();
        }
        self.stream();
    }
}

/// The filled file of `file` started at `path` (in a staging directory) with the header it
/// has when the columns filled are those of the set's markers (`columns`) that have a gap:
/// its rows can then be written as they are rendered. `None` when that header cannot be
/// written (the file is then written whole at the end, which reports why).
fn start_filled(
    path: &Path,
    file: &FileRef<'_>,
    columns: &[Option<usize>],
) -> Option<(StreamedFile, Vec<bool>)> {
    let seq = file.sequence();
    let header = match file.metadata() {
        Metadata::Tsv(h) => Some(h.as_slice()),
        Metadata::None => None,
        _ => return None,
    };
    let m = seq.marker_count();
    let mut expected = vec![false; m];
    for &c in columns.iter().flatten().filter(|&&c| c < m) {
        expected[c] = seq.frames().any(|f| f[c].is_none());
    }
    let head = handpose_io::tsv::head(
        seq.names(),
        seq.frame_count(),
        seq.rate_hz(),
        header,
        &|i| expected[i],
    )
    .ok()?;
    let mut f = StreamedFile::create(path).ok()?;
    f.write_all(head.as_bytes()).ok()?;
    Some((f, expected))
}

/// Where a run hands its final estimates to the rendering threads of [`render_while`].
#[derive(Debug)]
pub struct RowSink {
    /// One per thread started (none: nothing is rendered).
    tx: Vec<mpsc::Sender<(usize, Arc<Vec<PoseEstimate>>)>>,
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
        let Some(new) = done.get(self.sent..) else {
            return;
        };
        let part = Arc::new(new.to_vec());
        // A send fails only when the thread has ended: nothing more is rendered there.
        self.tx
            .retain(|tx| tx.send((self.sent, Arc::clone(&part))).is_ok());
        self.sent = done.len();
    }
}

/// Runs `run` (a run of `hand` over `frames` frames of the markers `names`, the set's in
/// order, at `rate_hz`) with a [`RowSink`] it hands its estimates to, while two threads of
/// their own (not rayon tasks: they wait for parts without spinning, and need no pool)
/// render their rows and append them to the four files [`ROW_FILES`] in `into` (a
/// staging directory, [`handpose_io::atomic::StagedDir`]), their headers first: one
/// `joints.csv`, `joints.mot` and `markers.csv`, the other `pose.bvh` and, with `filled`,
/// the rows of `markers_filled.tsv` (kept in memory: its header is known only after the
/// last frame). Returns what `run` returned and the files that hold every frame
/// `0..frames` (a file whose part was refused by its table or whose write failed is
/// removed and rendered whole later, which reports the error as usual; `None` when no
/// thread could be started).
pub fn render_while<T>(
    hand: &Hand,
    names: &[String],
    rate_hz: f64,
    frames: usize,
    into: &Path,
    filled: Option<FilledInput<'_>>,
    run: impl FnOnce(&mut RowSink) -> T,
) -> (T, Option<RenderedRows>) {
    std::thread::scope(|scope| {
        let (tx_a, rx_a) = mpsc::channel::<(usize, Arc<Vec<PoseEstimate>>)>();
        let (tx_b, rx_b) = mpsc::channel::<(usize, Arc<Vec<PoseEstimate>>)>();
        let tables = std::thread::Builder::new()
            .name("rows".into())
            .spawn_scoped(scope, move || {
                render_tables_into(rx_a, into, hand, names, frames, rate_hz)
            })
            .ok();
        let motion = std::thread::Builder::new()
            .name("rows-bvh".into())
            .spawn_scoped(scope, move || {
                render_motion_into(rx_b, into, hand, names, frames, rate_hz, filled)
            })
            .ok();
        let mut sink = RowSink {
            tx: [(tables.is_some(), tx_a), (motion.is_some(), tx_b)]
                .into_iter()
                .filter_map(|(started, tx)| started.then_some(tx))
                .collect(),
            sent: 0,
        };
        let out = run(&mut sink);
        drop(sink);
        let tables = tables.and_then(|t| t.join().ok());
        let motion = motion.and_then(|t| t.join().ok());
        if tables.is_none() && motion.is_none() {
            return (out, None);
        }
        let [a, b, c] = tables.unwrap_or_default();
        let (d, filled) = motion.unwrap_or_default();
        let rows = RenderedRows {
            files: [a, b, c, d].map(Mutex::new),
            filled: Mutex::new(filled),
        };
        (out, Some(rows))
    })
}

/// The parts received from `parts` (a run of `frames` frames) rendered into the tables'
/// files `joints.csv`, `joints.mot` and `markers.csv` in `into` (the thread of
/// [`render_while`]); those that hold every frame.
fn render_tables_into(
    parts: mpsc::Receiver<(usize, Arc<Vec<PoseEstimate>>)>,
    into: &Path,
    hand: &Hand,
    names: &[String],
    frames: usize,
    rate_hz: f64,
) -> [Option<StreamedFile>; 3] {
    let started = start_files(into, hand, names, frames, rate_hz, &ROW_FILES[..3]);
    let Ok(files) = started else {
        return Default::default();
    };
    let mut files = files.map(Some);
    let mut part = Part::default();
    let mut next = 0;
    for (first, est) in parts {
        let ok = first == next && render_tables(names, rate_hz, first, &est, &mut part).is_ok();
        let bytes = [
            part.joints_csv.as_slice(),
            &part.joints_mot,
            &part.markers_csv,
        ];
        for (f, b) in files.iter_mut().zip(bytes) {
            if !ok || f.as_mut().is_some_and(|f| f.write_all(b).is_err()) {
                *f = None;
            }
        }
        next += est.len();
    }
    if next != frames {
        return Default::default();
    }
    files
}

/// The parts received from `parts` rendered into `pose.bvh` in `into` and, with `filled`,
/// the rows of `markers_filled.tsv` (the other thread of [`render_while`]); each when it
/// holds every frame.
fn render_motion_into(
    parts: mpsc::Receiver<(usize, Arc<Vec<PoseEstimate>>)>,
    into: &Path,
    hand: &Hand,
    names: &[String],
    frames: usize,
    rate_hz: f64,
    filled: Option<FilledInput<'_>>,
) -> (Option<StreamedFile>, Option<FilledRows>) {
    let mut bvh = start_files(into, hand, names, frames, rate_hz, &ROW_FILES[3..])
        .ok()
        .map(|[f]| f);
    let mut filled = filled.map(|f| FilledState::new(f, into));
    let mut text = String::new();
    let mut next = 0;
    for (first, est) in parts {
        if let Some(f) = bvh.as_mut() {
            let postures: Vec<Posture> = est.iter().map(|e| e.posture).collect();
            text.clear();
            let ok = first == next
                && handpose_io::bvh::push_motion(&mut text, hand, first, &postures).is_ok()
                && f.write_all(text.as_bytes()).is_ok();
            if !ok {
                bvh = None;
            }
        }
        if let Some(f) = filled.as_mut() {
            f.offer(first, est.clone());
        }
        next += est.len();
    }
    if next != frames {
        return (None, None);
    }
    (bvh, filled.and_then(|f| f.finish(frames)))
}

/// The files `which` of [`ROW_FILES`] started in `dir`, each with its header (for `frames`
/// frames of the markers `names` at `rate_hz`).
fn start_files<const N: usize>(
    dir: &Path,
    hand: &Hand,
    names: &[String],
    frames: usize,
    rate_hz: f64,
    which: &[&str],
) -> Result<[StreamedFile; N], IoError> {
    let mut files = Vec::with_capacity(N);
    for name in which {
        let mut head = Vec::new();
        let made = match *name {
            "joints.csv" => joint_table_of(&[], rate_hz).write_header(&mut head),
            "joints.mot" => mot_table_of(&[], 0, rate_hz).write_header(frames, &mut head),
            "markers.csv" => marker_table_of(names.to_vec(), &[], rate_hz).write_header(&mut head),
            _ => handpose_io::bvh::bvh_header(hand, frames, rate_hz).map(|h| head = h.into_bytes()),
        };
        made.map_err(|error: WriteError| IoError::Write {
            path: dir.to_path_buf(),
            error,
        })?;
        let mut f = StreamedFile::create(&dir.join(name))?;
        f.write_all(&head)?;
        files.push(f);
    }
    files.try_into().map_err(|_| IoError::Io {
        path: dir.to_path_buf(),
        error: std::io::Error::other("the files asked for"),
    })
}

/// The rows of `estimates`, frames `first..`, of the three tables' files into `part` (its
/// buffers cleared first; each part validated as its file's table is).
fn render_tables(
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

impl RenderedRows {
    /// `markers_filled.tsv` at `path` from the rows rendered while tracking, when they are
    /// `filled`'s (the run's [`filled_sequence`](super::filled_sequence), whose `metadata`
    /// is a TSV header or none, tracked with the marker `columns`): the file
    /// [`handpose_io::write_marker_file`] writes, its header from `filled` itself, and what it
    /// returns. `None` otherwise (the caller writes the file whole, which also reports any
    /// error the header has).
    pub(super) fn write_filled(
        &self,
        path: &Path,
        filled: &MarkerSequence,
        metadata: &Metadata,
        columns: &[Option<usize>],
    ) -> Option<Result<Vec<String>, IoError>> {
        let header = match metadata {
            Metadata::Tsv(h) => Some(h.as_slice()),
            Metadata::None => None,
            _ => return None,
        };
        if handpose_io::Format::from_path(path) != Some(handpose_io::Format::Tsv) {
            return None;
        }
        let rows = self.filled.lock().ok()?.take()?;
        let m = filled.marker_count();
        let same = rows.frames == filled.frame_count()
            && rows.columns == columns
            && rows.computed.len() == m
            && (0..m).all(|i| rows.computed[i] == (filled.computed_count(i) > 0));
        if !same {
            return None;
        }
        let head = handpose_io::tsv::head(
            filled.names(),
            filled.frame_count(),
            filled.rate_hz(),
            header,
            &|i| filled.computed_count(i) > 0,
        )
        .ok()?;
        let written = match rows.streamed {
            // Written already under this header, as the rows came.
            Some((f, expected)) if expected == rows.computed && f.path() == path => f.finish(),
            _ => handpose_io::write_tsv_rendered(path, &head, &rows.rows),
        };
        Some(written.map(|()| handpose_io::tsv_gap_code_loss(filled).into_iter().collect()))
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use handpose_kinematics::HandModel;

    use super::*;
    use crate::pipeline::{self, TrackOptions};

    /// A file's bytes and what its writer said it dropped.
    type Written = (Vec<u8>, Vec<String>);

    /// The filled file of the vendored excerpt: the one whose rows `render_while` rendered
    /// as the run tracked (`later`: the file handed over after the first parts, as its
    /// reader does; `mistaken`: the header it was streamed under made wrong, so that it is
    /// written again from the rows kept) and the one written whole, with what each said it
    /// dropped.
    fn both(unlabeled: bool, later: bool, mistaken: bool) -> (Written, Written) {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../fixtures/hand_embodiment/recording_excerpt.tsv");
        let file = pipeline::load_marker_file(&path, None).unwrap();
        let seq = pipeline::strip_prefixes(&file.sequence);
        let set = pipeline::resolve_markerset(None, seq.names()).unwrap();
        let hand = Hand::new(HandModel::average_right()).unwrap();
        let opts = TrackOptions {
            unlabeled,
            ..TrackOptions::default()
        };
        let names: Vec<String> = set.markers.iter().map(|m| m.name.clone()).collect();
        let dir = tempfile::tempdir().unwrap();
        let columns = handpose_tracking::marker_columns(&set, &seq).unwrap();
        let shared = Arc::new(file.clone());
        let (tx, rx) = mpsc::channel();
        let input = FilledInput {
            file: if later {
                InputFile::Later(rx)
            } else {
                InputFile::Read(&file)
            },
            columns,
        };
        let n = seq.frame_count();
        let (tracked, rows) = render_while(
            &hand,
            &names,
            seq.rate_hz(),
            n,
            dir.path(),
            Some(input),
            |sink| {
                let mut tx = Some(tx);
                let t = pipeline::track_compiled(&seq, &hand, &set, &opts, &mut |k, done| {
                    sink.offer(done);
                    if k == 3 * PART_FRAMES / 2 {
                        let _ = tx.take().map(|tx| tx.send(Arc::clone(&shared)));
                    }
                })
                .unwrap();
                let _ = tx.take().map(|tx| tx.send(Arc::clone(&shared)));
                sink.finish(&t.estimates);
                t
            },
        );
        let filled = pipeline::filled_sequence(&tracked, &file.sequence).unwrap();
        assert!((0..filled.marker_count()).any(|i| filled.computed_count(i) > 0));
        let a = dir.path().join("a.tsv");
        let b = dir.path().join("b.tsv");
        let rows = rows.unwrap();
        {
            let mut f = rows.filled.lock().unwrap();
            let (_, expected) = f.as_mut().unwrap().streamed.as_mut().expect("streamed");
            // The excerpt's set markers with a gap are those filled.
            let computed: Vec<bool> = (0..filled.marker_count())
                .map(|i| filled.computed_count(i) > 0)
                .collect();
            assert_eq!(*expected, computed);
            if mistaken {
                expected[0] = !expected[0];
            }
        }
        let rendered = rows
            .write_filled(&a, &filled, &file.metadata, &tracked.columns)
            .expect("the rows rendered")
            .unwrap();
        let whole = handpose_io::write_marker_file(
            &b,
            &filled,
            &file.metadata,
            &handpose_io::c3d::WriteOptions::default(),
        )
        .unwrap();
        (
            (std::fs::read(&a).unwrap(), rendered),
            (std::fs::read(&b).unwrap(), whole),
        )
    }

    #[test]
    fn filled_rows_rendered_while_tracking_are_the_filled_file_written_whole() {
        for unlabeled in [false, true] {
            for later in [false, true] {
                for mistaken in [false, true] {
                    let (rendered, whole) = both(unlabeled, later, mistaken);
                    assert!(
                        rendered == whole,
                        "unlabeled {unlabeled}, file handed over later {later}, header mistaken {mistaken}"
                    );
                }
            }
        }
    }

    #[test]
    fn filled_rows_of_other_columns_are_not_written() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../fixtures/hand_embodiment/recording_excerpt.tsv");
        let file = pipeline::load_marker_file(&path, None).unwrap();
        let seq = pipeline::strip_prefixes(&file.sequence);
        let set = pipeline::resolve_markerset(None, seq.names()).unwrap();
        let hand = Hand::new(HandModel::average_right()).unwrap();
        let names: Vec<String> = set.markers.iter().map(|m| m.name.clone()).collect();
        let dir = tempfile::tempdir().unwrap();
        let columns = handpose_tracking::marker_columns(&set, &seq).unwrap();
        let input = FilledInput {
            file: InputFile::Read(&file),
            columns,
        };
        let n = seq.frame_count();
        let opts = TrackOptions::default();
        let (tracked, rows) = render_while(
            &hand,
            &names,
            seq.rate_hz(),
            n,
            dir.path(),
            Some(input),
            |sink| {
                let t = pipeline::track_compiled(&seq, &hand, &set, &opts, &mut |_, done| {
                    sink.offer(done)
                })
                .unwrap();
                sink.finish(&t.estimates);
                t
            },
        );
        let filled = pipeline::filled_sequence(&tracked, &file.sequence).unwrap();
        let rows = rows.unwrap();
        let mut other = tracked.columns.clone();
        other.swap(0, 1);
        let a = dir.path().join("a.tsv");
        // Not into another format, nor with other columns than the run's.
        let c = dir.path().join("a.csv");
        assert!(
            rows.write_filled(&c, &filled, &file.metadata, &tracked.columns)
                .is_none()
        );
        assert!(
            rows.write_filled(&a, &filled, &file.metadata, &other)
                .is_none()
        );
        assert!(!a.exists() && !c.exists());
    }
}
