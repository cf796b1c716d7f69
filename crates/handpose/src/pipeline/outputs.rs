//! The files of a run: the joint and marker tables, the filled input, and
//! [`write_outputs`], which writes all of them into a directory, whole or not at all.

use std::path::{Path, PathBuf};

use handpose_io::atomic::StagedDir;
use handpose_io::report_json::Report;
use handpose_io::tables::{JointTable, MarkerEstimate as TableEstimate, MarkerTable};
use handpose_io::{Format, IoError, Metadata};
use handpose_kinematics::{DOF_NAMES, Posture};
use handpose_markers::{MarkerSequence, Sample};
use handpose_tracking::{MarkerStatus, PoseEstimate};

use super::plots::{fit_error_plot, posture_views};
use super::rows::RenderedRows;
use super::{PipelineError, Tracked};

/// The joint table (degrees, mm) of a run.
pub fn joint_table(tracked: &Tracked) -> JointTable {
    joint_table_of(&tracked.estimates, tracked.rate_hz)
}

/// The joint table of `estimates` at `rate_hz`.
pub(super) fn joint_table_of(estimates: &[PoseEstimate], rate_hz: f64) -> JointTable {
    JointTable {
        names: DOF_NAMES.iter().map(|s| s.to_string()).collect(),
        rate_hz,
        rows: estimates
            .iter()
            .map(|e| e.posture.to_dof_degrees().to_vec())
            .collect(),
    }
}

/// The joint angles of a run as OpenSim coordinates (`joints.mot`): the 27 DOF of the
/// model `handpose model --osim` writes, in degrees, the wrist translation in m and the
/// wrist rotation as intrinsic X-Y-Z Euler angles ([`handpose_io::osim::coordinates`]).
pub fn mot_table(tracked: &Tracked) -> handpose_io::mot::MotTable {
    mot_table_of(&tracked.estimates, 0, tracked.rate_hz)
}

/// The `joints.mot` table of `estimates`, frames `first..` at `rate_hz`.
pub(super) fn mot_table_of(
    estimates: &[PoseEstimate],
    first: usize,
    rate_hz: f64,
) -> handpose_io::mot::MotTable {
    handpose_io::mot::MotTable {
        name: "joints".into(),
        names: DOF_NAMES.iter().map(|s| s.to_string()).collect(),
        in_degrees: true,
        times: (first..first + estimates.len())
            .map(|k| k as f64 / rate_hz)
            .collect(),
        rows: estimates
            .iter()
            .map(|e| handpose_io::osim::coordinates(&e.posture).to_vec())
            .collect(),
    }
}

/// The input with the gaps of the hand markers filled by the run's predictions, each
/// predicted sample marked as computed (C3D residual 0, QTM `Mixed`, CSV `filled`).
/// Measured samples and every other column are the input's own.
pub fn filled_sequence(
    tracked: &Tracked,
    seq: &MarkerSequence,
) -> Result<MarkerSequence, PipelineError> {
    let mut out = seq.clone();
    for (k, e) in tracked.estimates.iter().enumerate() {
        for (c, p) in filled_samples(e, &tracked.columns, seq.frame(k)) {
            out.set_sample(k, c, Some(p), true)?;
        }
    }
    Ok(out)
}

/// The samples a frame's estimate `e` fills in the input `frame` (column, position): each
/// predicted marker's, in its column (`columns`, per marker of the set) where the input's
/// sample is missing.
pub(super) fn filled_samples<'a>(
    e: &'a PoseEstimate,
    columns: &'a [Option<usize>],
    frame: &'a [Sample],
) -> impl Iterator<Item = (usize, [f64; 3])> + 'a {
    e.markers
        .iter()
        .zip(columns)
        .filter_map(move |(m, col)| match (m.status, m.position, *col) {
            (MarkerStatus::Predicted, Some(p), Some(c))
                if frame.get(c).is_some_and(Option::is_none) =>
            {
                Some((c, p))
            }
            _ => None,
        })
}

/// The marker table of a run.
pub fn marker_table(tracked: &Tracked) -> MarkerTable {
    marker_table_of(marker_names(tracked), &tracked.estimates, tracked.rate_hz)
}

/// The names of a run's markers (its set's).
fn marker_names(tracked: &Tracked) -> Vec<String> {
    tracked
        .markerset
        .markers
        .iter()
        .map(|m| m.name.clone())
        .collect()
}

/// The marker table of `estimates` of the markers `names` at `rate_hz`.
pub(super) fn marker_table_of(
    names: Vec<String>,
    estimates: &[PoseEstimate],
    rate_hz: f64,
) -> MarkerTable {
    MarkerTable {
        names,
        rate_hz,
        frames: estimates
            .iter()
            .map(|e| {
                e.markers
                    .iter()
                    .map(|m| match (m.status, m.position) {
                        (MarkerStatus::Observed, Some(p)) => TableEstimate::Observed(p),
                        (MarkerStatus::Predicted, Some(p)) => TableEstimate::Predicted(p),
                        _ => TableEstimate::Missing,
                    })
                    .collect()
            })
            .collect(),
    }
}

/// Frames shown in `posture.png`: the first, the one with the most markers not observed
/// (the earliest of those), and the last.
pub fn posture_frames(estimates: &[PoseEstimate]) -> Vec<usize> {
    let mut out = Vec::new();
    if estimates.is_empty() {
        return out;
    }
    out.push(0);
    let mut best = (0, 0);
    for (k, e) in estimates.iter().enumerate() {
        let u = e.unobserved_count();
        if u > best.1 {
            best = (k, u);
        }
    }
    if best.1 > 0 && !out.contains(&best.0) {
        out.push(best.0);
    }
    let last = estimates.len() - 1;
    if !out.contains(&last) {
        out.push(last);
    }
    out.sort_unstable();
    out
}

/// The files `track` writes into its output directory, always.
pub const TRACK_FILES: [&str; 9] = [
    "joints.csv",
    "joints.mot",
    "markers.csv",
    "report.json",
    "pose.bvh",
    "fit_error.png",
    "fit_error.svg",
    "posture.png",
    "posture.svg",
];

/// Writes `joints.csv`, `joints.mot`, `markers.csv`, `report.json`, `pose.bvh`,
/// `fit_error.png/.svg` and `posture.png/.svg` of a run into `dir` (created if needed). Everything is written into a
/// hidden staging directory inside `dir` first and moved into place only when all of it
/// succeeded ([`handpose_io::atomic::write_dir_atomically`]): after a failure, `dir` holds none of the new files (and is removed again if
/// this call created it).
pub fn write_outputs(
    dir: &Path,
    tracked: &Tracked,
    report: &Report,
) -> Result<Vec<PathBuf>, PipelineError> {
    handpose_io::atomic::write_dir_atomically(dir, |stage| {
        write_track_files(stage, tracked, report)
    })
}

/// `handpose track`'s output directory (the Python package's `Tracked.write` is the same):
/// the files of [`write_outputs`] and `markers_filled.<ext>`, the filled markers in the
/// input's `format` with its `metadata`, all staged and moved into `dir` together. What the
/// format cannot hold is added to `report.warnings` (prefixed with the file's name) before
/// `report.json` is written. Returns the paths written.
pub fn write_track_outputs(
    dir: &Path,
    tracked: &Tracked,
    report: &mut Report,
    filled: &MarkerSequence,
    metadata: &Metadata,
    format: Format,
) -> Result<Vec<PathBuf>, PipelineError> {
    let input = report.input.clone();
    let outputs = TrackOutputs {
        filled,
        metadata,
        format,
        rows: None,
        input: input.as_deref(),
    };
    let given = report.clone();
    let (paths, written) = write_track_outputs_with(dir, tracked, &outputs, || given)?;
    *report = written;
    Ok(paths)
}

/// What [`write_track_outputs_with`] writes besides the run's own files.
#[derive(Debug, Clone, Copy)]
pub struct TrackOutputs<'a> {
    /// The filled markers ([`filled_sequence`], under the input's labels).
    pub filled: &'a MarkerSequence,
    /// The input's metadata, for the filled file.
    pub metadata: &'a Metadata,
    /// The filled file's format.
    pub format: Format,
    /// The rows of the text files (and of a TSV input's filled file) rendered already (of
    /// every frame of the run, by a [`render_while`](super::render_while)); `None`: rendered
    /// here. The files are the same either way.
    pub rows: Option<&'a RenderedRows>,
    /// The input, as `report.json`'s `input` will name it (the fit-error plot's title).
    pub input: Option<&'a str>,
}

/// [`write_track_outputs`] with the report made by `report` while the other files are
/// written (it is written last, with what the filled file's format could not hold added
/// to its warnings). Returns the paths written and the report as written.
pub fn write_track_outputs_with(
    dir: &Path,
    tracked: &Tracked,
    outputs: &TrackOutputs,
    report: impl FnOnce() -> Report + Send,
) -> Result<(Vec<PathBuf>, Report), PipelineError> {
    let staged = StagedDir::begin(dir)?;
    write_track_outputs_staged(staged, tracked, outputs, report)
}

/// [`write_track_outputs_with`] into a staging directory begun already (`staged`: e.g.
/// before the run, for [`render_while`](super::render_while) to write the text files into
/// while it tracked, [`TrackOutputs::rows`]). Dropped on failure: the directory holds
/// none of the new files.
pub fn write_track_outputs_staged(
    staged: StagedDir,
    tracked: &Tracked,
    outputs: &TrackOutputs,
    report: impl FnOnce() -> Report + Send,
) -> Result<(Vec<PathBuf>, Report), PipelineError> {
    let filled_name = filled_name(outputs.format);
    let title = title_of(outputs.input);
    let mut written_report = None;
    let dir = staged.dir().to_path_buf();
    let paths = {
        let stage = staged.path().to_path_buf();
        let names = (|| -> Result<_, PipelineError> {
            let stage = stage.as_path();
            // The report, the filled markers and the other files side by side; report.json
            // last, with what the filled file's format could not hold.
            let (mut report, (dropped, written)) = rayon::join(report, || {
                rayon::join(
                    || {
                        let path = stage.join(&filled_name);
                        // Its rows rendered while tracking (a TSV input), else whole here.
                        let rendered = outputs.rows.and_then(|rows| {
                            rows.write_filled(
                                &path,
                                outputs.filled,
                                outputs.metadata,
                                &tracked.columns,
                            )
                        });
                        rendered.unwrap_or_else(|| {
                            handpose_io::write_marker_file(
                                &path,
                                outputs.filled,
                                outputs.metadata,
                                &handpose_io::c3d::WriteOptions::default(),
                            )
                        })
                    },
                    || write_files(stage, tracked, &title, None, outputs.rows),
                )
            });
            let dropped = dropped?;
            written?;
            report
                .warnings
                .extend(dropped.into_iter().map(|d| format!("{filled_name}: {d}")));
            handpose_io::report_json::write(&stage.join(REPORT), &report)?;
            written_report = Some(report);
            let mut names: Vec<String> = TRACK_FILES.iter().map(|n| n.to_string()).collect();
            names.push(filled_name.clone());
            Ok(names)
        })()?;
        staged.commit(names)?
    };
    // (Always set when the directory was written.)
    let report = written_report.ok_or_else(|| IoError::Io {
        path: dir.join(REPORT),
        error: std::io::Error::other("the report was not made"),
    })?;
    Ok((paths, report))
}

/// The name of the filled markers' file of an input of `format` (`markers_filled.<ext>`).
pub fn filled_name(format: Format) -> String {
    format!("markers_filled.{}", format.extension())
}

/// The name of the report in [`TRACK_FILES`].
const REPORT: &str = "report.json";

/// Writes the files of [`write_outputs`] into `dir` (each whole or not at all, but not the
/// set of them: use [`handpose_io::atomic::write_dir_atomically`] for that) and returns their names.
pub fn write_track_files(
    dir: &Path,
    tracked: &Tracked,
    report: &Report,
) -> Result<Vec<String>, PipelineError> {
    write_files(
        dir,
        tracked,
        &title_of(report.input.as_deref()),
        Some(report),
        None,
    )?;
    Ok(TRACK_FILES.iter().map(|n| n.to_string()).collect())
}

/// The title of `fit_error.png` for the input `input`.
fn title_of(input: Option<&str>) -> String {
    match input {
        Some(input) => format!("fit error e(j): {input}"),
        None => "fit error e(j)".to_string(),
    }
}

/// Writes [`TRACK_FILES`] into `dir` concurrently, `report.json` only when `report` is
/// given (`title`: the fit-error plot's), the text files from `rows` when given.
fn write_files(
    dir: &Path,
    tracked: &Tracked,
    title: &str,
    report: Option<&Report>,
    rows: Option<&RenderedRows>,
) -> Result<(), PipelineError> {
    let hand = &tracked.hand;
    let views = posture_views(hand, tracked, &posture_frames(&tracked.estimates));
    let write = |name: &str| -> Result<(), PipelineError> {
        let path = dir.join(name);
        if let Some(done) = rows.and_then(|rows| write_rendered(&path, name, rows)) {
            return Ok(done?);
        }
        match name {
            "joints.csv" => Ok(joint_table(tracked).write_file(&path)?),
            "joints.mot" => Ok(mot_table(tracked).write_file(&path)?),
            "markers.csv" => Ok(marker_table(tracked).write_file(&path)?),
            REPORT => match report {
                Some(r) => Ok(handpose_io::report_json::write(&path, r)?),
                None => Ok(()),
            },
            "pose.bvh" => {
                let postures: Vec<Posture> = tracked.estimates.iter().map(|e| e.posture).collect();
                Ok(handpose_io::bvh::write_bvh(
                    &path,
                    hand,
                    &postures,
                    tracked.rate_hz,
                )?)
            }
            "fit_error.png" | "fit_error.svg" => fit_error_plot(&path, tracked, title),
            _ => handpose_plot::posture_views(&path, &views).map_err(PipelineError::from),
        }
    };
    use rayon::prelude::*;
    // Errors are reported in file order, whichever thread met them first.
    let results: Vec<Result<(), PipelineError>> =
        TRACK_FILES.par_iter().map(|n| write(n)).collect();
    results.into_iter().collect::<Result<(), _>>()
}

/// Moves the text file `name` of [`TRACK_FILES`] that `rows` wrote for `path` into place;
/// `None` for the files not written there (rendered whole by the caller).
fn write_rendered(path: &Path, name: &str, rows: &RenderedRows) -> Option<Result<(), IoError>> {
    rows.finish(name, path)
}
