//! `handpose fill`: every gap of the marker set's markers filled from both sides
//! (the library: `handpose::fill`), written with the filled samples marked as computed,
//! plus a per-gap report `FILLED.gaps.csv`.

use std::borrow::Cow;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Result, anyhow};
use clap::Args;
use handpose::fill::{FillParams, Filled, fill};
use handpose::io::atomic::split_file_path;
use handpose::io::{Format, Metadata};
use handpose::kinematics::{HandModel, MarkerSet};
use handpose::markers::MarkerSequence;
use handpose::pipeline::{self, TrackOptions};
use handpose::tracking::TrackerParams;

use crate::ReadArgs;
use crate::cmd::{at, load_file, not_an_input, not_stdout};
use crate::ui::{Ui, usage};

/// `handpose fill`.
#[derive(Debug, Args)]
pub struct FillArgs {
    /// The marker file (.c3d, .tsv, .trc, .csv).
    #[arg(value_name = "MARKERS")]
    input: PathBuf,
    /// The (calibrated) model, as `calibrate` writes it: its marker set is used (as for
    /// `track`), and its digit chains give the fill one more method, `model-chain` (the
    /// digit's angles fitted to its seen markers, the hidden marker placed on the chain).
    #[arg(long, value_name = "MODEL.json")]
    model: PathBuf,
    /// The filled file (.c3d .tsv .trc .csv, from the extension); the per-gap report is
    /// written beside it as <stem>.gaps.csv.
    #[arg(short, long, value_name = "FILLED")]
    output: PathBuf,
    /// Longest gap to fill, seconds; longer gaps stay missing and are listed.
    #[arg(long = "max-gap-s", default_value_t = 1.0, value_name = "S")]
    max_gap_s: f64,
    /// Marker set: lien7, dorsum3-tips, glove13 or a RON file (default: the model's
    /// calibrated set when the file has its markers, else the shipped set that best matches).
    #[arg(long, value_name = "NAME|FILE")]
    markerset: Option<String>,
    /// The file's labels are trusted in the first frame only: the markers are identified
    /// by the tracker first (as `track --unlabeled`), then filled. The set's markers are
    /// written as identified, the file's other columns as they were.
    #[arg(long)]
    unlabeled: bool,
    /// Seed of the tracker's wrist search and shuffling (with --unlabeled).
    #[arg(long, default_value_t = 0, value_name = "N", requires = "unlabeled")]
    seed: u64,
    #[command(flatten)]
    read: ReadArgs,
}

/// `FILLED.gaps.csv` beside `FILLED`: the output's stem with `.gaps.csv`.
pub fn gaps_path(output: &Path) -> PathBuf {
    let stem = output
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "filled".into());
    output.with_file_name(format!("{stem}.gaps.csv"))
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// The per-gap report: one row per gap of the set's markers in the input.
fn gaps_csv(filled: &Filled, seq: &MarkerSequence) -> String {
    let mut s = String::from(
        "marker,first_frame,first_frame_in_file,time_s,length,method,estimated_error_mm,status\n",
    );
    for g in &filled.gaps {
        let _ = writeln!(
            s,
            "{},{},{},{:.6},{},{},{},{}",
            csv_field(&g.marker),
            g.first_frame,
            seq.first_frame_in_file() + g.first_frame as u64,
            seq.time_s(g.first_frame),
            g.len,
            g.method.map_or("", |m| m.name()),
            g.estimated_error_mm
                .map_or(String::new(), |e| format!("{e:.3}")),
            match (&g.method, &g.reason) {
                (Some(_), _) => "filled".to_string(),
                (None, Some(r)) => csv_field(&format!("missing: {r}")),
                (None, None) => "missing".to_string(),
            }
        );
    }
    s
}

/// `handpose fill`.
pub fn run(a: &FillArgs, ui: &Ui) -> Result<()> {
    let report_path = check_args(a)?;
    let t0 = std::time::Instant::now();
    let file = load_file(&a.input, a.read.unit())?;
    // The file's own sequence when no label has a prefix (no 4 MB copy of the samples).
    let seq = pipeline::without_prefixes(&file.sequence);
    let (model, model_set) = pipeline::load_model(&a.model).map_err(|e| at(&a.model, e))?;
    let chosen =
        pipeline::choose_track_markerset(a.markerset.as_deref(), model_set.as_ref(), seq.names())
            .map_err(|e| at(&a.input, e))?;
    for w in chosen
        .warnings
        .iter()
        .chain(&pipeline::units_warning(&seq, &chosen.set))
    {
        crate::ui::warn(&format!("{}: {w}", a.input.display()));
    }
    let set = chosen.set;
    let identified;
    let (input, names): (&MarkerSequence, &[String]) = if a.unlabeled {
        identified = identify(a, ui, &seq, &model, &set)?;
        (&identified, identified.names())
    } else {
        (&seq, file.sequence.names())
    };
    // With the model's chains: the fill's model-based member (docs/cli.md, `handpose fill`).
    let params = FillParams {
        max_gap_s: a.max_gap_s,
        ..FillParams::with_model(&model, &set)
            .map_err(|e| at(&a.model, handpose::pipeline::PipelineError::Kinematics(e)))?
    };
    let filled = fill(input, &set, &params).map_err(|e| anyhow!("{}: {e}", a.input.display()))?;
    // Written under the names `names` (the file's labels, prefixes and all): a copy only
    // when they are not the names filled.
    let out = if filled.sequence.names() == names {
        Cow::Borrowed(&filled.sequence)
    } else {
        Cow::Owned(
            filled
                .sequence
                .with_names(names.to_vec())
                .map_err(|e| anyhow!("{}: {e}", a.input.display()))?,
        )
    };
    write_outputs(a, &report_path, &out, &file.metadata, &filled, input)?;
    say_summary(a, ui, &set.name, &filled, &report_path, t0);
    Ok(())
}

/// `--max-gap-s` (of `fill` and `track --offline`): at least 0.
pub(crate) fn check_max_gap_s(s: f64) -> Result<()> {
    if s.is_nan() || s < 0.0 {
        return Err(usage(format!("--max-gap-s must be >= 0, got {s}")));
    }
    Ok(())
}

/// Checks the output's format, `--max-gap-s` and that no output overwrites an input;
/// returns the gap report's path.
fn check_args(a: &FillArgs) -> Result<PathBuf> {
    not_stdout(&a.output, "-o")?;
    if Format::from_path(&a.output).is_none() {
        return Err(usage(format!(
            "{}: unknown marker file extension, expected .c3d, .tsv, .trc or .csv",
            a.output.display()
        )));
    }
    check_max_gap_s(a.max_gap_s)?;
    let report_path = gaps_path(&a.output);
    not_an_input(&a.output, &[&a.input, &a.model])?;
    not_an_input(&report_path, &[&a.input, &a.model])?;
    // Both outputs can be moved into place (checked again at the move).
    let (dir, names) = output_names(a, &report_path)?;
    handpose::io::atomic::check_destinations(&dir, &names).map_err(|e| at(&a.output, e.into()))?;
    Ok(report_path)
}

/// The directory of the filled file and the names of the two outputs in it (the filled
/// file, its gap report).
fn output_names(a: &FillArgs, report_path: &Path) -> Result<(PathBuf, [String; 2])> {
    let (dir, name) = split_file_path(&a.output).map_err(|e| at(&a.output, e.into()))?;
    let report_name = report_path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    Ok((dir, [name, report_name]))
}

/// The set's markers as an unlabeled run (seeded by `--seed`) identifies them, under the
/// names they are written under.
fn identify(
    a: &FillArgs,
    ui: &Ui,
    seq: &MarkerSequence,
    model: &HandModel,
    set: &MarkerSet,
) -> Result<MarkerSequence> {
    let opts = TrackOptions {
        unlabeled: true,
        config: TrackerParams {
            seed: a.seed,
            ..TrackerParams::default()
        },
        ..TrackOptions::default()
    };
    let spinner = ui.spinner("identifying");
    let tracked = pipeline::track(seq, model, set, &opts, &mut |_| {});
    spinner.finish_and_clear();
    let tracked = tracked.map_err(|e| at(&a.input, e))?;
    tracked
        .identified_sequence(seq)
        .map_err(|e| anyhow!("{}: {e}", a.input.display()))
}

/// Writes the filled file `out` and the per-gap report at `report_path` (beside it)
/// together: both into one staging directory, synced concurrently, then moved into place
/// (a failure while writing or syncing either leaves neither); then warns about what the
/// filled file's format drops.
fn write_outputs(
    a: &FillArgs,
    report_path: &Path,
    out: &MarkerSequence,
    metadata: &Metadata,
    filled: &Filled,
    input: &MarkerSequence,
) -> Result<()> {
    let (dir, [name, report_name]) = output_names(a, report_path)?;
    let mut dropped = Vec::new();
    handpose::io::atomic::write_dir_atomically(&dir, |st| {
        dropped = handpose::io::write_marker_file(
            &st.join(&name),
            out,
            metadata,
            &handpose::io::c3d::WriteOptions::default(),
        )?;
        let csv = gaps_csv(filled, input);
        handpose::io::atomic::write_atomically(&st.join(&report_name), |w| {
            w.write_all(csv.as_bytes())
        })?;
        Ok::<_, pipeline::PipelineError>(vec![name.clone(), report_name.clone()])
    })
    .map_err(|e| at(&a.output, e))?;
    for d in &dropped {
        crate::ui::warn(&format!("{}: {d}", a.output.display()));
    }
    Ok(())
}

/// The one-line summary, and the first gaps left missing.
fn say_summary(
    a: &FillArgs,
    ui: &Ui,
    set_name: &str,
    filled: &Filled,
    report_path: &Path,
    t0: std::time::Instant,
) {
    let left: Vec<&handpose::fill::FilledGap> =
        filled.gaps.iter().filter(|g| g.method.is_none()).collect();
    let estimates: Vec<f64> = filled
        .gaps
        .iter()
        .filter_map(|g| g.estimated_error_mm)
        .collect();
    let est = if estimates.is_empty() {
        String::new()
    } else {
        format!(
            ", estimated error mean {:.2} mm (from nearby observed stretches and how far each marker moved)",
            estimates.iter().sum::<f64>() / estimates.len() as f64
        )
    };
    ui.say(&format!(
        "{} -> {}: marker set {}, filled {} gaps ({} samples){est}; {} gaps left missing; per gap: {} ({:.2} s)",
        a.input.display(),
        a.output.display(),
        set_name,
        filled.filled(),
        filled.filled_samples(),
        left.len(),
        report_path.display(),
        t0.elapsed().as_secs_f64()
    ));
    for g in left.iter().take(5) {
        ui.say(&format!(
            "  left missing: {} from frame {} for {} frames ({})",
            g.marker,
            g.first_frame,
            g.len,
            g.reason.as_deref().unwrap_or("")
        ));
    }
    if left.len() > 5 {
        ui.say(&format!(
            "  ... and {} more (see {})",
            left.len() - 5,
            report_path.display()
        ));
    }
}
