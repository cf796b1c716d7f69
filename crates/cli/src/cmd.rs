//! The commands. Each is a few calls into `handpose::pipeline`; this file only adds the
//! paths to error messages, the progress bars and the summaries.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, anyhow, bail};
use handpose::io::Format;
use handpose::kinematics::{Digit, HandModel, MarkerSet, Side};
use handpose::markers::{LengthUnit, MarkerSequence};
use handpose::pipeline::{self, PipelineError, Report, TrackOptions};
use handpose::synth::{DEFAULT_SCALE_RANGE, Motion, SynthParams, generate, random_scales, subject};
use handpose::tracking::{Assignment, IkMode, TrackerConfig};
use rayon::prelude::*;
use serde::Serialize;

use crate::ui::{Ui, out, usage};
use crate::{AssignmentArg, CalibrateArgs, MotionArg, SynthArgs, TrackArgs};

/// An error about `path`: the message names the file once.
pub(crate) fn at(path: &Path, e: PipelineError) -> anyhow::Error {
    if e.path().is_some() {
        anyhow!(e)
    } else {
        anyhow!("{}: {e}", path.display())
    }
}

/// Reads a marker file, printing the reader's warnings (a truncated C3D...).
pub(crate) fn load_file(
    path: &Path,
    units: Option<LengthUnit>,
) -> Result<handpose::io::MarkerFile> {
    let file = pipeline::load_marker_file(path, units).map_err(|e| at(path, e))?;
    for w in &file.warnings {
        crate::ui::warn(&format!("{}: {w}", path.display()));
    }
    Ok(file)
}

fn load(path: &Path, units: Option<LengthUnit>) -> Result<MarkerSequence> {
    Ok(load_file(path, units)?.sequence)
}

/// Refuses `-` as an output path: every output is a file (or a directory) of its own.
pub(crate) fn not_stdout(path: &Path, what: &str) -> Result<()> {
    if path.as_os_str() == "-" {
        return Err(usage(format!(
            "{what} -: writing to stdout is not supported; give a file name"
        )));
    }
    Ok(())
}

/// Whether `a` and `b` are the same existing file, through whatever paths (symbolic links,
/// `..`, hard links).
fn same_file(a: &Path, b: &Path) -> bool {
    let (Ok(ma), Ok(mb)) = (std::fs::metadata(a), std::fs::metadata(b)) else {
        return false;
    };
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        ma.dev() == mb.dev() && ma.ino() == mb.ino()
    }
    #[cfg(not(unix))]
    {
        let _ = (ma, mb);
        matches!((a.canonicalize(), b.canonicalize()), (Ok(x), Ok(y)) if x == y)
    }
}

/// Refuses to write `output` when it is one of the `inputs`.
pub(crate) fn not_an_input(output: &Path, inputs: &[&Path]) -> Result<()> {
    if let Some(i) = inputs.iter().find(|i| same_file(output, i)) {
        return Err(usage(format!(
            "{}: the output is the input {}; give another output path",
            output.display(),
            i.display()
        )));
    }
    Ok(())
}

#[derive(Serialize)]
struct InspectJson {
    rate_hz: f64,
    frames: usize,
    units: &'static str,
    first_frame_in_file: u64,
    markers: Vec<MarkerGaps>,
}

#[derive(Serialize)]
struct MarkerGaps {
    name: String,
    missing_frames: usize,
    gaps: usize,
    longest_gap: usize,
}

/// `handpose inspect`.
pub fn inspect(input: &Path, json: bool, units: Option<LengthUnit>) -> Result<()> {
    let seq = load(input, units)?;
    let markers: Vec<MarkerGaps> = seq
        .names()
        .iter()
        .enumerate()
        .map(|(i, name)| {
            let g = seq.gap_stats(i);
            MarkerGaps {
                name: name.clone(),
                missing_frames: g.missing_frames,
                gaps: g.gaps,
                longest_gap: g.longest_gap,
            }
        })
        .collect();
    let info = InspectJson {
        rate_hz: seq.rate_hz(),
        frames: seq.frame_count(),
        units: "mm",
        first_frame_in_file: seq.first_frame_in_file(),
        markers,
    };
    if json {
        out(&format!("{}\n", serde_json::to_string_pretty(&info)?));
        return Ok(());
    }
    let mut text = String::new();
    let mut line = |l: String| {
        text.push_str(&l);
        text.push('\n');
    };
    let duration = seq.frame_count() as f64 / seq.rate_hz();
    line(format!("file:                {}", input.display()));
    line(format!("rate_hz:             {}", info.rate_hz));
    line(format!(
        "frames:              {} ({duration:.3} s)",
        info.frames
    ));
    line("units:               mm".to_string());
    line(format!("first_frame_in_file: {}", info.first_frame_in_file));
    let set = pipeline::resolve_markerset(None, seq.names()).ok();
    match &set {
        Some(s) => line(format!(
            "marker set:          {} ({} of its {} markers present)",
            s.name,
            pipeline::matching_markers(s, seq.names()),
            s.markers.len()
        )),
        None => line("marker set:          none of the shipped sets matches".to_string()),
    }
    let complete = seq
        .frames()
        .filter(|f| f.iter().all(Option::is_some))
        .count();
    line(format!(
        "markers:             {} ({} frames with every marker)",
        info.markers.len(),
        complete
    ));
    let width = info
        .markers
        .iter()
        .map(|m| m.name.len())
        .max()
        .unwrap_or(4)
        .max(6);
    line(format!(
        "  {:<width$}  {:>14}  {:>5}  {:>11}",
        "marker", "missing_frames", "gaps", "longest_gap"
    ));
    for m in &info.markers {
        line(format!(
            "  {:<width$}  {:>14}  {:>5}  {:>11}",
            m.name, m.missing_frames, m.gaps, m.longest_gap
        ));
    }
    out(&text);
    Ok(())
}

/// `handpose convert`.
pub fn convert(input: &Path, output: &Path, units: Option<LengthUnit>, ui: &Ui) -> Result<()> {
    not_stdout(output, "OUT")?;
    if Format::from_path(output).is_none() {
        bail!(
            "{}: unknown marker file extension, expected .c3d, .tsv, .trc or .csv",
            output.display()
        );
    }
    not_an_input(output, &[input])?;
    let file = load_file(input, units)?;
    let seq = &file.sequence;
    let mut dropped = Vec::new();
    handpose::io::atomic::write_file_staged(output, |p| {
        dropped = handpose::io::write_marker_file(
            p,
            seq,
            &file.metadata,
            &handpose::io::c3d::WriteOptions::default(),
        )?;
        Ok(())
    })
    .map_err(|e| at(output, e))?;
    for d in &dropped {
        crate::ui::warn(&format!("{}: {d}", output.display()));
    }
    ui.say(&format!(
        "{} -> {}: {} markers, {} frames at {} Hz",
        input.display(),
        output.display(),
        seq.marker_count(),
        seq.frame_count(),
        seq.rate_hz()
    ));
    Ok(())
}

/// `handpose model`.
pub fn model(json: bool, markerset: Option<&str>, side: Side) -> Result<()> {
    if let Some(spec) = markerset {
        let set = pipeline::resolve_markerset(Some(spec), &[]).map_err(|e| anyhow!(e))?;
        if json {
            out(&format!("{}\n", serde_json::to_string_pretty(&set)?));
        } else if let Some(b) = handpose::kinematics::BuiltinMarkerSet::from_name(spec) {
            // The shipped file, with the comments that say where each number comes from.
            out(b.ron());
        } else {
            // A marker-set file (already parsed and validated above): print it as it is.
            let text =
                std::fs::read_to_string(spec).with_context(|| format!("{spec}: cannot read"))?;
            out(&text);
        }
        return Ok(());
    }
    let model = HandModel::average(side);
    if json {
        let text = handpose::io::model_json::to_json_string(&model, None, None)
            .map_err(|e| anyhow!("default model: {e}"))?;
        out(&text);
    } else if side == Side::Right {
        out(handpose::kinematics::model::DEFAULT_MODEL_RON);
    } else {
        out(&format!("{}\n", model.to_ron()));
    }
    Ok(())
}

/// `handpose model --osim`.
pub fn osim(
    out: &Path,
    model: Option<&Path>,
    markerset: Option<&str>,
    side: Side,
    ui: &Ui,
) -> Result<()> {
    not_stdout(out, "--osim")?;
    let (model, model_set) = match model {
        Some(p) => {
            not_an_input(out, &[p])?;
            let (m, s) = pipeline::load_model(p).map_err(|e| at(p, e))?;
            (m, s)
        }
        None => (HandModel::average(side), None),
    };
    let set = match (markerset, model_set) {
        (Some(spec), _) => pipeline::resolve_markerset(Some(spec), &[]).map_err(|e| anyhow!(e))?,
        (None, Some(s)) => s,
        (None, None) => MarkerSet::builtin("glove13")?,
    };
    let hand =
        handpose::kinematics::Hand::new(model).map_err(|e| anyhow!("{}: {e}", out.display()))?;
    handpose::io::atomic::write_file_staged(out, |p| {
        Ok(handpose::io::osim::write_osim(p, &hand, Some(&set))?)
    })
    .map_err(|e| at(out, e))?;
    ui.say(&format!(
        "{}: OpenSim model of the {} hand ({}), 27 coordinates, {} markers ({})",
        out.display(),
        hand.model().side.name(),
        hand.model().name,
        set.markers.len(),
        set.name
    ));
    Ok(())
}

fn motion(m: MotionArg) -> Motion {
    match m {
        MotionArg::Grasp => Motion::Grasp,
        MotionArg::Fingers => Motion::Fingers,
        MotionArg::Abduction => Motion::Abduction,
        MotionArg::Wrist => Motion::Wrist,
        MotionArg::Mixed => Motion::Mixed,
    }
}

/// `handpose synth`.
pub fn synth(a: &SynthArgs, ui: &Ui) -> Result<()> {
    not_stdout(&a.output, "-o")?;
    if Format::from_path(&a.output).is_none() {
        bail!(
            "{}: unknown marker file extension, expected .c3d, .tsv, .trc or .csv",
            a.output.display()
        );
    }
    if let Some(t) = &a.truth {
        not_stdout(t, "--truth")?;
        if t == &a.output {
            return Err(usage(format!(
                "{}: --truth and -o name the same file",
                t.display()
            )));
        }
    }
    let set = pipeline::resolve_markerset(Some(&a.markerset), &[]).map_err(|e| anyhow!(e))?;
    let side = a.hand.side();
    let scales = if a.scales == "random" {
        random_scales(a.seed, DEFAULT_SCALE_RANGE)
    } else {
        handpose::io::model_json::read_scales(Path::new(&a.scales))?.scales
    };
    let model =
        subject(&HandModel::average(side), &scales).map_err(|e| anyhow!("{}: {e}", a.scales))?;
    let params = SynthParams {
        seed: a.seed,
        frames: a.frames,
        rate_hz: a.rate,
        motion: motion(a.motion),
        noise_mm: a.noise_mm,
        occlusions: a.occlusions,
        ghosts: a.ghosts,
        ..SynthParams::default()
    };
    params.validate().map_err(|e| usage(e.to_string()))?;
    let rec = generate(&model, &set, &params)
        .map_err(|e| anyhow!("{}: cannot synthesise: {e}", a.output.display()))?;
    let seq = rec
        .with_ghost_columns()
        .map_err(|e| at(&a.output, e.into()))?;
    // Encode the truth before writing anything, so that a bad value writes no file.
    let truth_text = match &a.truth {
        Some(path) => Some((
            path,
            handpose::io::model_json::truth_to_json_string(
                &rec.model,
                Some(&rec.markerset),
                params.rate_hz,
                &rec.truth,
            )
            .map_err(|e| anyhow!("{}: {e}", path.display()))?,
        )),
        None => None,
    };
    handpose::io::atomic::write_file_staged(&a.output, |p| {
        Ok(handpose::io::write_markers(p, &seq)?)
    })
    .map_err(|e| at(&a.output, e))?;
    if let Some((path, text)) = truth_text
        && let Err(e) = handpose::io::atomic::write_file_staged(path, |p| {
            Ok(handpose::io::write_atomically(p, |w| {
                w.write_all(text.as_bytes())
            })?)
        })
    {
        let _ = std::fs::remove_file(&a.output);
        return Err(at(path, e));
    }
    let hidden: usize = rec.occlusion_intervals.iter().map(|o| o.frames.len()).sum();
    ui.say(&format!(
        "{}: {} markers ({}) + {} ghost columns, {} frames at {} Hz, {} occlusions ({} marker-frames hidden), motion {}",
        a.output.display(),
        set.markers.len(),
        set.name,
        seq.marker_count() - set.markers.len(),
        params.frames,
        params.rate_hz,
        rec.occlusion_intervals.len(),
        hidden,
        params.motion.name()
    ));
    if let Some(t) = &a.truth {
        ui.say(&format!(
            "{}: subject model and true joint angles",
            t.display()
        ));
    }
    Ok(())
}

fn prepared(path: &Path, units: Option<LengthUnit>) -> Result<MarkerSequence> {
    Ok(pipeline::strip_prefixes(&load(path, units)?))
}

/// Parses a frame range `A..B` (0-based, `B` exclusive; either end may be left out).
fn parse_frame_range(text: &str) -> Result<(Option<usize>, Option<usize>), String> {
    let (a, b) = text
        .split_once("..")
        .ok_or_else(|| format!("expected A..B (0-based, B exclusive), got {text:?}"))?;
    let num = |s: &str| -> Result<Option<usize>, String> {
        let s = s.trim();
        if s.is_empty() {
            Ok(None)
        } else {
            s.parse()
                .map(Some)
                .map_err(|_| format!("expected a frame number, got {s:?}"))
        }
    };
    let (a, b) = (num(a)?, num(b)?);
    if let (Some(a), Some(b)) = (a, b)
        && a >= b
    {
        return Err(format!("empty frame range {a}..{b}"));
    }
    Ok((a, b))
}

/// The frames `range` of `seq` (`None` ends: the sequence's own ends).
fn select_frames(
    seq: &MarkerSequence,
    range: (Option<usize>, Option<usize>),
) -> Result<MarkerSequence, PipelineError> {
    let r: std::ops::Range<usize> = range.0.unwrap_or(0)..range.1.unwrap_or(seq.frame_count());
    Ok(seq.slice(r)?)
}

/// `handpose calibrate`.
pub fn calibrate(a: &CalibrateArgs, ui: &Ui) -> Result<()> {
    let range = match &a.frames {
        Some(r) => Some(parse_frame_range(r).map_err(|e| usage(format!("--frames: {e}")))?),
        None => None,
    };
    not_stdout(&a.output, "-o")?;
    not_an_input(&a.output, &[&a.input])?;
    let seq = prepared(&a.input, a.read.unit())?;
    let set = pipeline::resolve_markerset(a.markerset.as_deref(), seq.names())
        .map_err(|e| at(&a.input, e))?;
    let seq = match range {
        Some(r) => select_frames(&seq, r).map_err(|e| at(&a.input, e))?,
        None => seq,
    };
    if let Some(w) = pipeline::chirality_warning(
        &seq,
        &HandModel::average(a.hand.side()),
        &set,
        &TrackerConfig::default(),
    ) {
        crate::ui::warn(&format!("{}: {w}", a.input.display()));
    }
    let spinner = ui.spinner("calibrating");
    spinner.set_message(format!(
        "{} frames, marker set {}",
        seq.frame_count(),
        set.name
    ));
    let t = Instant::now();
    let cal = pipeline::calibrate(&seq, &set, a.hand.side(), a.seed);
    spinner.finish_and_clear();
    let cal = cal.map_err(|e| at(&a.input, e))?;
    let elapsed = t.elapsed().as_secs_f64();
    let written =
        pipeline::write_calibration(&a.output, &cal, None).map_err(|e| at(&a.output, e))?;
    ui.say(&format!(
        "{}: calibrated on {} frames of {} (marker set {}) in {elapsed:.2} s",
        a.output.display(),
        seq.frame_count(),
        a.input.display(),
        set.name
    ));
    for d in Digit::ALL {
        let c = cal.digits.get(d);
        let verdict = match &c.verdict {
            // The digit was fit; say which of its two segments the data determined.
            handpose::calibration::Verdict::Determined => {
                match (c.segments[0].determined, c.segments[1].determined) {
                    (true, true) => "determined".to_string(),
                    (false, true) => "segment 2 determined, segment 1 from prior".to_string(),
                    (true, false) => "segment 1 determined, segment 2 from prior".to_string(),
                    (false, false) => "fitted, both segments from prior".to_string(),
                }
            }
            handpose::calibration::Verdict::Undetermined { reason } => {
                crate::ui::warn(&format!(
                    "{}: the {} is not determined by the data ({reason}): MODEL.json keeps the start model's scales for it",
                    a.input.display(),
                    d.name()
                ));
                format!("undetermined ({reason})")
            }
        };
        let (s1, s2) = cal.model.scale(d);
        let (l1, l2) = cal.model.segment_lengths_mm(d);
        ui.say(&format!(
            "  {:<6} s1 {s1:.3} s2 {s2:.3}  segments {l1:.1} / {l2:.1} mm  frames {:>5}  cost {:.4}  {verdict}",
            d.name(),
            c.frames_used,
            c.cost.total
        ));
        ui.say(&format!(
            "         segment 1: {}; segment 2: {}",
            c.segments[0].describe(),
            c.segments[1].describe()
        ));
    }
    let _ = written;
    for f in pipeline::calibration_plot_paths(&a.output) {
        ui.say(&format!("  plot: {}", f.display()));
    }
    Ok(())
}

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

fn track_one(input: &Path, dir: &Path, setup: &TrackSetup, ui: &Ui) -> Result<Report> {
    let filled = Format::from_path(input).map(|f| format!("markers_filled.{}", f.extension()));
    for name in pipeline::TRACK_FILES
        .iter()
        .copied()
        .chain(filled.as_deref())
    {
        not_an_input(&dir.join(name), &[input])?;
    }
    if let Some(out) = &setup.markers_out {
        not_an_input(out, &[input])?;
    }
    let t0 = Instant::now();
    let file = load_file(input, setup.units)?;
    let seq = pipeline::strip_prefixes(&file.sequence);
    let read_s = t0.elapsed().as_secs_f64();
    let chosen = pipeline::choose_track_markerset(
        setup.markerset.as_deref(),
        setup.model_set.as_ref(),
        seq.names(),
    )
    .map_err(|e| at(input, e))?;
    let set = chosen.set;
    let name = input
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let bar = ui.bar(seq.frame_count() as u64, "tracking");
    bar.set_message(name.clone());
    let mut last = 0usize;
    let mut warnings: Vec<String> = chosen.warning.into_iter().collect();
    warnings.extend(pipeline::chirality_warning(
        &seq,
        &setup.model,
        &set,
        &setup.options.config,
    ));
    for w in &warnings {
        crate::ui::warn(&format!("{}: {w}", input.display()));
    }
    let tracked = pipeline::track(&seq, &setup.model, &set, &setup.options, &mut |k| {
        if k - last >= 50 || k == seq.frame_count() {
            bar.set_position(k as u64);
            last = k;
        }
    });
    bar.finish_and_clear();
    let mut tracked = tracked.map_err(|e| at(input, e))?;
    tracked.up_axis = Format::from_path(input).and_then(pipeline::up_axis_of);
    let mut report = pipeline::report(&tracked, &seq);
    report.input = Some(input.display().to_string());
    report.model = Some(setup.model_path.display().to_string());
    report.timings.read_s = Some(read_s);
    report.markerset = chosen.choice;
    report.warnings = file.warnings.clone();
    report.warnings.extend(warnings);
    // Glitches the tracker did not fit (issue #14): one warning, the events list each.
    if let Some(first) = report.events.iter().find(|e| e.kind == "rejected") {
        let w = format!(
            "{} sample(s) rejected as glitches, not fitted: no hand posture puts them where they are (first: {} in frame {}; all under events of kind \"rejected\" in report.json)",
            report.rejected, first.marker, first.frame
        );
        crate::ui::warn(&format!("{}: {w}", input.display()));
        report.warnings.push(w);
    }
    // The filled markers under the file's own labels, with its own header.
    let filled = pipeline::filled_sequence(&tracked, &seq)
        .and_then(|f| Ok(f.with_names(file.sequence.names().to_vec())?))
        .map_err(|e| at(input, e))?;
    let format = Format::from_path(input).unwrap_or(Format::Csv);
    let filled_name = format!("markers_filled.{}", format.extension());
    let c3d = handpose::io::c3d::WriteOptions::default();
    handpose::io::atomic::write_dir_atomically(dir, |stage| {
        let dropped = handpose::io::write_marker_file(
            &stage.join(&filled_name),
            &filled,
            &file.metadata,
            &c3d,
        )?;
        report
            .warnings
            .extend(dropped.into_iter().map(|d| format!("{filled_name}: {d}")));
        let mut names = pipeline::write_track_files(stage, &tracked, &report)?;
        names.push(filled_name.clone());
        Ok(names)
    })
    .map_err(|e| at(dir, e))?;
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

fn tracker_config(a: &TrackArgs) -> TrackerConfig {
    let d = TrackerConfig::default();
    TrackerConfig {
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
    let config = tracker_config(a);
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
    }
    if !batch {
        let report = track_one(&inputs[0], &a.output, &setup, ui)?;
        ui.say(&summary(&report, &a.output));
        return Ok(());
    }
    let names = output_names(&inputs);
    let results: Vec<(PathBuf, Result<Report>)> = inputs
        .par_iter()
        .zip(names.par_iter())
        .map(|(input, name)| {
            let dir = a.output.join(name);
            let r = track_one(input, &dir, &setup, ui);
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

/// The embedded demo's settings.
const DEMO_SEED: u64 = 1;
const DEMO_FRAMES: usize = 600;
const DEMO_RATE_HZ: f64 = 100.0;
const DEMO_OCCLUSIONS: usize = 8;
const DEMO_GHOSTS: usize = 4;

/// `handpose demo`.
pub fn demo(dir: &Path, ui: &Ui) -> Result<()> {
    not_stdout(dir, "-o")?;
    let t0 = Instant::now();
    let set = MarkerSet::builtin("glove13")?;
    let truth = subject(
        &HandModel::average(Side::Right),
        &random_scales(DEMO_SEED, DEFAULT_SCALE_RANGE),
    )?;
    let params = SynthParams {
        seed: DEMO_SEED,
        frames: DEMO_FRAMES,
        rate_hz: DEMO_RATE_HZ,
        motion: Motion::Grasp,
        noise_mm: 0.5,
        occlusions: DEMO_OCCLUSIONS,
        ghosts: DEMO_GHOSTS,
        ..SynthParams::default()
    };
    let rec = generate(&truth, &set, &params)?;
    let seq = rec.with_ghost_columns().map_err(|e| at(dir, e.into()))?;

    let spinner = ui.spinner("calibrating");
    let t_cal = Instant::now();
    let cal = pipeline::calibrate(&seq, &set, Side::Right, DEMO_SEED);
    spinner.finish_and_clear();
    let cal = cal.map_err(|e| anyhow!("demo: {e}"))?;
    let calibrate_s = t_cal.elapsed().as_secs_f64();

    let bar = ui.bar(seq.frame_count() as u64, "tracking");
    let options = TrackOptions {
        unlabeled: true,
        config: TrackerConfig::default(),
        ..TrackOptions::default()
    };
    let tracked = pipeline::track(&seq, &cal.model, &cal.markerset, &options, &mut |k| {
        bar.set_position(k as u64)
    });
    bar.finish_and_clear();
    let tracked = tracked.map_err(|e| anyhow!("demo: {e}"))?;
    let mut report = pipeline::report(&tracked, &seq);
    report.input = Some("input.csv".into());
    report.timings.calibrate_s = Some(calibrate_s);
    report.markerset.placement = pipeline::Placement::Calibrated;

    let written = handpose::io::atomic::write_dir_atomically(dir, |stage| {
        let mut names = pipeline::write_track_files(stage, &tracked, &report)?;
        names.extend(pipeline::write_calibration_files(
            stage,
            "MODEL.json",
            &cal,
            Some(&truth),
        )?);
        handpose::io::write_markers(&stage.join("input.csv"), &seq)?;
        names.push("input.csv".into());
        handpose::io::model_json::write_truth(
            &stage.join("truth.json"),
            &rec.model,
            Some(&rec.markerset),
            params.rate_hz,
            &rec.truth,
        )?;
        names.push("truth.json".into());
        Ok(names)
    })
    .map_err(|e| at(dir, e))?;

    let errors = pipeline::calibration_errors(&cal.model, &truth);
    let mean_e = Digit::ALL.iter().map(|&d| *errors.get(d)).sum::<f64>() / 5.0;
    ui.say(&format!(
        "handpose demo: synthetic subject (seed {DEMO_SEED}), glove13, {} frames at {} Hz of grasping, {} occlusions, up to {} ghost points per frame",
        params.frames,
        params.rate_hz,
        rec.occlusion_intervals.len(),
        params.ghosts
    ));
    ui.say(&format!(
        "calibration error E(i) (paper: mean below 0.05): {}  mean {mean_e:.4}",
        Digit::ALL
            .iter()
            .map(|&d| format!("{} {:.4}", d.name(), errors.get(d)))
            .collect::<Vec<_>>()
            .join("  ")
    ));
    ui.say(&format!(
        "fit error e(j): mean {:.4}, max {:.4} over {} frames",
        report.fit_error.mean, report.fit_error.max, report.fit_error.frames
    ));
    if let Some(id) = &report.identification {
        ui.say(&format!(
            "identification (unlabeled after frame 0): {:.3} % of {} marker samples correct, {} wrong, {} missed; {} of {} ghost points rejected",
            100.0 * id.accuracy,
            id.labeled_samples,
            id.wrong,
            id.missed,
            id.other_rejected,
            id.other_points
        ));
    }
    ui.say(&format!(
        "markers: observed {}, predicted {}, missing {}; reappeared {}",
        report.observed, report.predicted, report.missing, report.reappeared
    ));
    ui.say(&format!(
        "wrote {} files into {} in {:.2} s (calibration {:.2} s, tracking {:.2} s)",
        written.len(),
        dir.display(),
        t0.elapsed().as_secs_f64(),
        calibrate_s,
        report.timings.track_s
    ));
    Ok(())
}
