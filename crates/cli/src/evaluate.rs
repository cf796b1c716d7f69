//! `handpose evaluate`: injected gaps with known truth in the user's own recording, tracked
//! and scored beside simple baselines (the library: `handpose::evaluate`).

use std::path::PathBuf;

use anyhow::{Result, anyhow};
use clap::{Args, ValueEnum};
use handpose::evaluate::{EvalOptions, Kinds, evaluate, evaluate_offline_tracked};
use handpose::pipeline;
use handpose::tracking::TrackerParams;

use crate::ReadArgs;
use crate::ui::{Ui, out, usage};

/// A kind of digit marker to hide.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum KindArg {
    /// Fingertip markers.
    Tips,
    /// Phalanx markers (`*_middle` in glove13).
    Links,
}

/// `handpose evaluate`.
#[derive(Debug, Args)]
pub struct EvaluateArgs {
    /// The labeled recording (.c3d, .tsv, .trc, .csv).
    #[arg(value_name = "MARKERS")]
    input: PathBuf,
    /// The (calibrated) model, as `calibrate` writes it.
    #[arg(long, value_name = "MODEL.json")]
    model: PathBuf,
    /// Marker set: lien7, dorsum3-tips, glove13 or a RON file (default: the model's
    /// calibrated set when the file has its markers, else the shipped set that best matches).
    #[arg(long, value_name = "NAME|FILE")]
    markerset: Option<String>,
    /// Number of gaps to inject.
    #[arg(long, default_value_t = 50, value_name = "N")]
    gaps: usize,
    /// Shortest gap, frames (of the decimated file).
    #[arg(long = "min-len", default_value_t = 3, value_name = "N")]
    min_len: usize,
    /// Longest gap, frames (of the decimated file).
    #[arg(long = "max-len", default_value_t = 30, value_name = "N")]
    max_len: usize,
    /// Seed of the gaps, of the shuffling of unlabeled points and of the tracker.
    #[arg(long, default_value_t = 0, value_name = "N")]
    seed: u64,
    /// Keep every K-th frame before injecting the gaps (10: 100 Hz to 10 Hz).
    #[arg(long, default_value_t = 1, value_name = "K")]
    decimate: usize,
    /// Track with the labels of the first frame only; every later frame is a shuffled
    /// anonymous set of the hand markers' points.
    #[arg(long)]
    unlabeled: bool,
    /// With --unlabeled: the file's markers outside the marker set join every frame's points
    /// as distractors (what `track --unlabeled` sees).
    #[arg(long, requires = "unlabeled")]
    distractors: bool,
    /// Which digit markers may be hidden.
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "tips,links",
        value_name = "KINDS"
    )]
    markers: Vec<KindArg>,
    /// Also score the two-sided baselines (linear, cubic spline, PCHIP, ridge + PCHIP): the
    /// targets of offline filling.
    #[arg(long = "baselines-offline")]
    baselines_offline: bool,
    /// Score handpose's offline (two-sided) fill, as `handpose fill` makes it, beside the
    /// two-sided baselines on the same injected gaps (labels from the file, so --unlabeled
    /// does not apply), and the joints of the filled file tracked labeled against the run
    /// without the injected gaps.
    #[arg(long, conflicts_with_all = ["unlabeled", "distractors", "baselines_offline"])]
    offline: bool,
    /// Print the evaluation as JSON instead of the table.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    read: ReadArgs,
}

/// `handpose evaluate`.
pub fn run(a: &EvaluateArgs, ui: &Ui) -> Result<()> {
    let at = |e: pipeline::PipelineError, p: &std::path::Path| {
        if e.path().is_some() {
            anyhow!(e)
        } else {
            anyhow!("{}: {e}", p.display())
        }
    };
    let opts = EvalOptions {
        gaps: a.gaps,
        min_len: a.min_len,
        max_len: a.max_len,
        seed: a.seed,
        decimate: a.decimate,
        unlabeled: a.unlabeled,
        distractors: a.distractors,
        kinds: Kinds {
            tips: a.markers.contains(&KindArg::Tips),
            links: a.markers.contains(&KindArg::Links),
        },
        offline_baselines: a.baselines_offline,
        // `track`'s default options (its --seed seeds the tracker the same way).
        tracker: TrackerParams {
            seed: a.seed,
            ..TrackerParams::default()
        },
        ..EvalOptions::default()
    };
    // Out-of-range options are usage errors, before the file is read.
    opts.check().map_err(|e| usage(e.to_string()))?;
    let seq = pipeline::load_markers(&a.input, a.read.unit()).map_err(|e| at(e, &a.input))?;
    let seq = pipeline::strip_prefixes(&seq);
    let (model, model_set) = pipeline::load_model(&a.model).map_err(|e| at(e, &a.model))?;
    let set = match (&a.markerset, model_set) {
        (None, Some(m)) if pipeline::matching_markers(&m, seq.names()) > 0 => m,
        (spec, _) => pipeline::resolve_markerset(spec.as_deref(), seq.names())
            .map_err(|e| at(e, &a.input))?,
    };
    if let Some(w) = pipeline::units_warning(&seq, &set) {
        crate::ui::warn(&format!("{}: {w}", a.input.display()));
    }
    if a.offline {
        let eval = evaluate_offline_tracked(&seq, &model, &set, &opts)
            .map_err(|e| anyhow!("{}: {e}", a.input.display()))?;
        if a.json {
            out(&format!("{}\n", serde_json::to_string_pretty(&eval)?));
        } else {
            out(&format!("{}: {eval}\n", a.input.display()));
        }
        return Ok(());
    }
    let spinner = ui.spinner("evaluating");
    let eval = evaluate(&seq, &model, &set, &opts);
    spinner.finish_and_clear();
    let eval = eval.map_err(|e| anyhow!("{}: {e}", a.input.display()))?;
    if a.json {
        out(&format!("{}\n", serde_json::to_string_pretty(&eval)?));
    } else {
        out(&format!("{}: {eval}\n", a.input.display()));
    }
    Ok(())
}
