//! `handpose track`: one or a batch of marker files tracked into joint angles.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, anyhow, bail};
use handpose::io::Format;
use handpose::io::MarkerFile;
use handpose::io::atomic::StagedDir;
use handpose::kinematics::{Hand, HandModel, MarkerSet};
use handpose::markers::{LengthUnit, MarkerSequence};
use handpose::pipeline::{
    self, FilledInput, FrameStream, InputFile, PipelineError, RenderedRows, Report, TrackOptions,
    Tracked,
};
use handpose::tracking::{Assignment, IkMode, TrackerParams, TrackingError};
use indicatif::ProgressBar;
use rayon::prelude::*;

use crate::ui::{Ui, usage};
use crate::{AssignmentArg, TrackArgs};

mod streamed;
use streamed::track_streamed;

use super::{at, not_an_input, not_stdout, same_path};

/// Marker files named by the arguments: files as given, directories expanded to their
/// marker files (sorted). The flag says whether this is a batch (one subdirectory each).
fn expand_inputs(inputs: &[PathBuf]) -> Result<(Vec<PathBuf>, bool)> {
    let mut out = Vec::new();
    let mut batch = inputs.len() > 1;
    for p in inputs {
        if p.is_dir() {
            batch = true;
            let mut files: Vec<PathBuf> = std::fs::read_dir(p)
                .with_context(|| format!("{}: cannot list the directory", p.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.is_file() && Format::from_path(f).is_some())
                .collect();
            files.sort();
            if files.is_empty() {
                bail!(
                    "{}: no marker files (.c3d, .tsv, .trc, .csv) in the directory",
                    p.display()
                );
            }
            out.extend(files);
        } else {
            out.push(p.clone());
        }
    }
    Ok((out, batch))
}

/// One output subdirectory name per input: the file stem, or the file name when stems clash.
fn output_names(inputs: &[PathBuf]) -> Vec<String> {
    let stem = |p: &PathBuf| {
        p.file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "input".into())
    };
    let stems: Vec<String> = inputs.iter().map(stem).collect();
    let mut names: Vec<String> = inputs
        .iter()
        .zip(&stems)
        .map(|(p, s)| {
            if stems.iter().filter(|t| *t == s).count() > 1 {
                p.file_name()
                    .map(|n| n.to_string_lossy().replace('.', "_"))
                    .unwrap_or_else(|| s.clone())
            } else {
                s.clone()
            }
        })
        .collect();
    // Same file name in different directories: number them.
    for i in 0..names.len() {
        let dup = names[..i].contains(&names[i]);
        if dup {
            names[i] = format!("{}_{}", names[i], i + 1);
        }
    }
    names
}

struct TrackSetup {
    model: HandModel,
    /// The model file, absolute where it can be (report.json's `model`).
    model_path: PathBuf,
    model_set: Option<MarkerSet>,
    markerset: Option<String>,
    options: TrackOptions,
    units: Option<LengthUnit>,
    view: bool,
    markers_out: Option<PathBuf>,
}

/// Refuses, before the run, outputs (the run's files in `dir`, `view.html` with `--view`,
/// `--markers-out`) that would overwrite the input or could not be moved into place (a
/// directory in a file's place, `dir` below a file).
fn check_outputs(input: &Path, dir: &Path, setup: &TrackSetup) -> Result<()> {
    let filled = Format::from_path(input).map(pipeline::filled_name);
    let mut names: Vec<&str> = pipeline::TRACK_FILES
        .iter()
        .copied()
        .chain(filled.as_deref())
        .collect();
    for name in &names {
        not_an_input(&dir.join(name), &[input])?;
    }
    if setup.view {
        names.push(crate::view::VIEW_FILE);
    }
    let io = |e: handpose::io::IoError| at(dir, PipelineError::from(e));
    handpose::io::atomic::check_destinations(dir, &names).map_err(io)?;
    if let Some(out) = &setup.markers_out {
        not_an_input(out, &[input])?;
        let (out_dir, name) = handpose::io::atomic::split_file_path(out).map_err(io)?;
        handpose::io::atomic::check_destinations(&out_dir, &[name]).map_err(io)?;
    }
    Ok(())
}

/// Refuses a `--markers-out` that is one of track's own files in `dir` (of `input`): one of
/// the two would silently replace the other.
fn not_a_track_output(out: &Path, dir: &Path, input: &Path) -> Result<()> {
    let filled = Format::from_path(input).map(pipeline::filled_name);
    let mut names = pipeline::TRACK_FILES
        .iter()
        .copied()
        .chain(filled.as_deref());
    match names.find(|n| same_path(out, &dir.join(n))) {
        Some(name) => Err(usage(format!(
            "{}: --markers-out is one of track's outputs in {} ({name}); give another file name",
            out.display(),
            dir.display()
        ))),
        None => Ok(()),
    }
}

/// Glitches the tracker did not fit (issue #14): one warning, the events list each.
fn warn_rejected(input: &Path, report: &mut Report) {
    if let Some(first) = report.events.iter().find(|e| e.kind == "rejected") {
        let w = format!(
            "{} sample(s) rejected as glitches, not fitted: no hand posture puts them where they are (first: {} in frame {}; all under events of kind \"rejected\" in report.json)",
            report.rejected, first.marker, first.frame
        );
        crate::ui::warn(&format!("{}: {w}", input.display()));
        report.warnings.push(w);
    }
}

/// What [`run_tracker`] gives: the run, the rows of its text files, the handedness warning.
type Run = (
    Result<Tracked, PipelineError>,
    Option<RenderedRows>,
    Option<String>,
);

/// The frames a run tracks: a file read whole, or one still being read.
enum Frames<'a> {
    Whole(&'a MarkerSequence),
    Stream(FrameStream<'static>),
}

/// Tracks `frames` with `hand`, advancing `bar`: the handedness check (which tracks the first
/// frames twice more) beside the run, not before it (as a rayon task: in a batch this runs
/// on a rayon worker, which must not block; a stream is tracked in a single run only), and
/// the text files' rows rendered as the frames are tracked, by a thread of their own.
fn run_tracker(
    frames: Frames,
    hand: &Hand,
    set: &MarkerSet,
    setup: &TrackSetup,
    bar: &ProgressBar,
    stage: &Path,
    filled: Option<FilledInput<'_>>,
) -> Run {
    let mut warning = None;
    let mut last = 0usize;
    let names: Vec<String> = set.markers.iter().map(|m| m.name.clone()).collect();
    let (count, rate) = match &frames {
        Frames::Whole(seq) => (seq.frame_count(), seq.rate_hz()),
        Frames::Stream(s) => (s.frames(), s.skeleton().rate_hz()),
    };
    let config = &setup.options.config;
    let (tracked, rows) =
        pipeline::render_while(hand, &names, rate, count, stage, filled, |rows| {
            rayon::in_place_scope(|s| {
                let slot = &mut warning;
                let mut on_frames = |k: usize, done: &[_]| {
                    if k - last >= 50 || k == count {
                        bar.set_position(k as u64);
                        last = k;
                    }
                    rows.offer(done);
                };
                let tracked = match frames {
                    Frames::Whole(seq) => {
                        s.spawn(move |_| {
                            *slot = pipeline::hand_warning_compiled(seq, hand, set, config);
                        });
                        pipeline::track_compiled(seq, hand, set, &setup.options, &mut on_frames)
                    }
                    Frames::Stream(mut stream) => {
                        // The check on the first frames once they are read (the task ends when
                        // the stream does before them).
                        let (tx, rx) = std::sync::mpsc::channel();
                        stream.on_first(pipeline::CHIRALITY_FRAMES, move |head| {
                            let _ = tx.send(head);
                        });
                        s.spawn(move |_| {
                            if let Ok(head) = rx.recv() {
                                *slot = pipeline::hand_warning_compiled(&head, hand, set, config);
                            }
                        });
                        pipeline::track_stream(stream, hand, set, &setup.options, &mut on_frames)
                    }
                };
                if let Ok(t) = &tracked {
                    rows.finish(&t.estimates);
                }
                tracked
            })
        });
    (tracked, rows, warning)
}

/// Tracks one input into `dir`: reads it, chooses the marker set, tracks, reports and writes
/// the run's files (and `--markers-out`, and the view with `--view`). `stream`: the frames
/// tracked while the rest of the file is read (a single input; not `--offline`).
fn track_one(
    input: &Path,
    dir: &Path,
    setup: &TrackSetup,
    ui: &Ui,
    stream: bool,
) -> Result<Report> {
    check_outputs(input, dir, setup)?;
    let t0 = Instant::now();
    if stream && !setup.options.offline {
        return track_streamed(input, dir, setup, ui, t0);
    }
    // The model compiled (its digit tables fitted, ≈ 20 ms) while the file is read.
    // (read_s: the reading's own time, without waiting for the model.)
    let (file, hand) = rayon::join(
        || {
            pipeline::load_marker_file(input, setup.units)
                .map(|file| (file, t0.elapsed().as_secs_f64()))
        },
        || compile(input, setup),
    );
    let (file, read_s) = file.map_err(|e| at(input, e))?;
    track_read(input, dir, setup, ui, file, read_s, hand)
}

/// The model of `setup` compiled for kinematics (the error as `input`'s).
fn compile(input: &Path, setup: &TrackSetup) -> Result<Hand> {
    Hand::new(setup.model.clone())
        .map_err(|e| at(input, PipelineError::from(TrackingError::from(e))))
}

/// The file name of `input` (the progress bar's message).
fn file_name(input: &Path) -> String {
    input
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// [`track_one`] of the file `file` read already (in `read_s` s), with `hand` its model
/// compiled.
fn track_read(
    input: &Path,
    dir: &Path,
    setup: &TrackSetup,
    ui: &Ui,
    file: MarkerFile,
    read_s: f64,
    hand: Result<Hand>,
) -> Result<Report> {
    for w in &file.warnings {
        crate::ui::warn(&format!("{}: {w}", input.display()));
    }
    let seq = pipeline::strip_prefixes(&file.sequence);
    let chosen = pipeline::choose_track_markerset(
        setup.markerset.as_deref(),
        setup.model_set.as_ref(),
        seq.names(),
    )
    .map_err(|e| at(input, e))?;
    let bar = ui.bar(seq.frame_count() as u64, "tracking");
    bar.set_message(file_name(input));
    let warnings: Vec<String> = chosen.warnings.clone();
    for w in &warnings {
        crate::ui::warn(&format!("{}: {w}", input.display()));
    }
    let hand = hand?;
    // The output's staging directory made before the run, so that the text files are
    // written into it while the frames are tracked (removed again if the run fails).
    let staged = StagedDir::begin(dir).map_err(|e| at(dir, PipelineError::from(e)))?;
    let filled = filled_input(input, InputFile::Read(&file), &chosen.set, &seq);
    let (tracked, rows, hand_warning) = run_tracker(
        Frames::Whole(&seq),
        &hand,
        &chosen.set,
        setup,
        &bar,
        staged.path(),
        filled,
    );
    bar.finish_and_clear();
    let run = Ran {
        seq,
        read_s,
        warnings: Vec::new(),
        chosen,
        staged,
        tracked,
        rows,
        hand_warning,
    };
    finish_run(input, dir, setup, ui, &file, run)
}

/// What the rows of `input`'s `markers_filled.*` are rendered from while the frames are
/// tracked ([`pipeline::render_while`]): a QTM TSV input's (`file`, whose sequence under the
/// names tracked is `names`'s, tracked with `set`); `None` for the other formats (their
/// filled file is written whole after the run).
fn filled_input<'a>(
    input: &Path,
    file: InputFile<'a>,
    set: &MarkerSet,
    names: &MarkerSequence,
) -> Option<FilledInput<'a>> {
    if Format::from_path(input) != Some(Format::Tsv) {
        return None;
    }
    let columns = handpose::tracking::marker_columns(set, names).ok()?;
    Some(FilledInput { file, columns })
}

/// A run tracked, its files not yet written.
struct Ran {
    /// The input's sequence under the names tracked.
    seq: MarkerSequence,
    read_s: f64,
    /// The marker set's warnings not printed yet (printed first, then `hand_warning`).
    warnings: Vec<String>,
    chosen: pipeline::ChosenSet,
    staged: StagedDir,
    tracked: Result<Tracked, PipelineError>,
    rows: Option<RenderedRows>,
    /// [`pipeline::hand_warning_compiled`]'s: units, or handedness.
    hand_warning: Option<String>,
}

/// The rest of [`track_one`] after the run: the warnings, the report and the files.
fn finish_run(
    input: &Path,
    dir: &Path,
    setup: &TrackSetup,
    ui: &Ui,
    file: &MarkerFile,
    run: Ran,
) -> Result<Report> {
    let Ran {
        seq,
        read_s,
        warnings: unsaid,
        chosen,
        staged,
        tracked,
        rows,
        hand_warning,
    } = run;
    for w in &unsaid {
        crate::ui::warn(&format!("{}: {w}", input.display()));
    }
    let mut warnings: Vec<String> = chosen.warnings.clone();
    if let Some(w) = hand_warning {
        crate::ui::warn(&format!("{}: {w}", input.display()));
        warnings.push(w);
    }
    let mut tracked = tracked.map_err(|e| at(input, e))?;
    tracked.up_axis = Format::from_path(input).and_then(pipeline::up_axis_of);
    // The filled markers under the file's own labels, with its own header (the file's
    // sequence is the run's under those names: the same columns).
    let filled = pipeline::filled_sequence(&tracked, &file.sequence).map_err(|e| at(input, e))?;
    let input_name = input.display().to_string();
    let outputs = pipeline::TrackOutputs {
        filled: &filled,
        metadata: &file.metadata,
        format: Format::from_path(input).unwrap_or(Format::Csv),
        rows: rows.as_ref(),
        input: Some(&input_name),
    };
    // The report is made while the files are written (report.json last).
    let make_report = || {
        let mut report = pipeline::report(&tracked, &seq);
        report.input = Some(input_name.clone());
        report.model = Some(setup.model_path.display().to_string());
        report.timings.read_s = Some(read_s);
        report.markerset = chosen.choice;
        report.warnings = file.warnings.clone();
        report.warnings.extend(warnings);
        warn_rejected(input, &mut report);
        report
    };
    let (_, report) = pipeline::write_track_outputs_staged(staged, &tracked, &outputs, make_report)
        .map_err(|e| at(dir, e))?;
    let c3d = handpose::io::c3d::WriteOptions::default();
    if let Some(out) = &setup.markers_out {
        let mut dropped = Vec::new();
        handpose::io::atomic::write_file_staged(out, |p| {
            dropped = handpose::io::write_marker_file(p, &filled, &file.metadata, &c3d)?;
            Ok(())
        })
        .map_err(|e| at(out, e))?;
        for d in dropped {
            crate::ui::warn(&format!("{}: {d}", out.display()));
        }
    }
    if setup.view {
        crate::view::write_tracked(dir, &tracked, &seq, &report, ui)?;
    }
    Ok(report)
}

fn summary(report: &Report, dir: &Path) -> String {
    let mut s = format!(
        "{}: {} frames ({}, {} placement), fit error e(j) mean {:.4} max {:.4}, markers observed {} / predicted {} / missing {}, reappeared {}, ghosts rejected {}",
        report.input.as_deref().unwrap_or("input"),
        report.frames,
        report.markerset.name,
        match report.markerset.placement {
            pipeline::Placement::Calibrated => "calibrated",
            pipeline::Placement::Default => "default",
            pipeline::Placement::File => "file",
        },
        report.fit_error.mean,
        report.fit_error.max,
        report.observed,
        report.predicted,
        report.missing,
        report.reappeared,
        report.ghosts_rejected,
    );
    if let Some(id) = &report.identification {
        s.push_str(&format!(
            ", identification {:.3} % of {} labeled samples",
            100.0 * id.accuracy,
            id.labeled_samples
        ));
    }
    s.push_str(&format!(
        ", {:.1} µs/frame -> {}",
        report.timings.per_frame_us,
        dir.display()
    ));
    s
}

fn tracker_params(a: &TrackArgs) -> TrackerParams {
    let d = TrackerParams::default();
    TrackerParams {
        mode: if a.paper {
            IkMode::Paper
        } else {
            IkMode::Exact
        },
        seed: a.seed,
        assignment: match a.assignment {
            AssignmentArg::Optimal => Assignment::Optimal,
            AssignmentArg::Greedy => Assignment::Greedy,
        },
        gate_mm: a.gate_mm,
        ghost_cost_mm: a.ghost_cost_mm,
        fit_link_markers: a.fit_link_markers || !a.tips_only,
        ..d
    }
}

/// `handpose track`.
pub fn track(a: &TrackArgs, ui: &Ui) -> Result<()> {
    not_stdout(&a.output, "-o")?;
    let config = tracker_params(a);
    config.validate().map_err(|e| usage(e.to_string()))?;
    if a.offline && a.unlabeled {
        return Err(usage(
            "--offline reads the file's labels: fill an unlabeled file first (handpose fill --unlabeled), then track the filled file --offline",
        ));
    }
    if let Some(hz) = a.smooth_hz
        && !(hz > 0.0 && hz.is_finite())
    {
        return Err(usage(format!("--smooth-hz must be positive, got {hz}")));
    }
    if let Some(s) = a.max_gap_s {
        crate::fill::check_max_gap_s(s)?;
    }
    let (inputs, batch) = expand_inputs(&a.inputs)?;
    let (model, model_set) = pipeline::load_model(&a.model).map_err(|e| at(&a.model, e))?;
    let setup = TrackSetup {
        model,
        model_path: std::fs::canonicalize(&a.model).unwrap_or_else(|_| a.model.clone()),
        model_set,
        markerset: a.markerset.clone(),
        options: TrackOptions {
            unlabeled: a.unlabeled,
            config,
            offline: a.offline,
            smooth_hz: a.smooth_hz,
            max_gap_s: a.max_gap_s,
        },
        units: a.read.unit(),
        view: a.view,
        markers_out: a.markers_out.clone(),
    };
    if let Some(spec) = &setup.markerset {
        // A bad --markerset is the same error for every input: say it once, up front.
        pipeline::resolve_markerset(Some(spec), &[]).map_err(|e| anyhow!(e))?;
    }
    if let Some(out) = &a.markers_out {
        not_stdout(out, "--markers-out")?;
        if Format::from_path(out).is_none() {
            return Err(usage(format!(
                "{}: unknown marker file extension, expected .c3d, .tsv, .trc or .csv",
                out.display()
            )));
        }
        if batch {
            return Err(usage(
                "--markers-out names one file: give it with one input only (each input's DIR/<name>/markers_filled.* is written anyway)",
            ));
        }
        not_a_track_output(out, &a.output, &inputs[0])?;
    }
    if !batch {
        let report = track_one(&inputs[0], &a.output, &setup, ui, true)?;
        ui.say(&summary(&report, &a.output));
        return Ok(());
    }
    let names = output_names(&inputs);
    let results: Vec<(PathBuf, Result<Report>)> = inputs
        .par_iter()
        .zip(names.par_iter())
        .map(|(input, name)| {
            let dir = a.output.join(name);
            let r = track_one(input, &dir, &setup, ui, false);
            (dir, r)
        })
        .collect();
    let mut failed = 0;
    for (dir, r) in &results {
        match r {
            Ok(report) => ui.say(&summary(report, dir)),
            Err(e) => {
                failed += 1;
                crate::ui::print_error(e);
            }
        }
    }
    if failed > 0 {
        // The per-input lines above said what; exit 1 without another line.
        return Err(anyhow!(
            "{}: {failed} of {} inputs failed (see above)",
            a.output.display(),
            results.len()
        ));
    }
    Ok(())
}
