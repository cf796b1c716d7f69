//! `handpose evaluate --offline`: the two-sided fill of `handpose fill` scored beside the
//! two-sided baselines on the same injected gaps (no tracking).

use std::fmt::{self, Display};

use handpose_fill::{Filler, Method, digit_numbers, split_markers};
use handpose_kinematics::MarkerSet;
use handpose_markers::MarkerSequence;
use serde::Serialize;

use crate::baselines::{Baselines, Predictions};
use crate::run::{EvalError, EvalOptions, Prepared, prepare};
use crate::score::{GapErrors, MarkerKind, Summary, gap_errors};
use crate::table::{header, row, trim, used_buckets};

/// The name of handpose's own fill in the offline table.
pub const FILL_NAME: &str = "handpose fill";

/// One injected gap in the offline report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OfflineGap {
    /// Marker name.
    pub marker: String,
    /// Tip or link.
    pub kind: MarkerKind,
    /// First hidden frame (of the decimated sequence).
    pub start: usize,
    /// Hidden frames.
    pub len: usize,
    /// The method the fill chose.
    pub method: Option<Method>,
    /// The fill's own error estimate (from nearby observed stretches), mm.
    pub estimated_error_mm: Option<f64>,
    /// The fill's mean error over the gap, mm.
    pub fill_mm: f64,
    /// Each two-sided baseline's mean error over the gap, mm, in the order of
    /// [`OfflineEvaluation::baselines`].
    pub baselines_mm: Vec<f64>,
}

/// A predictor's name and its errors over the injected gaps.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OfflineScored {
    /// The predictor.
    pub name: String,
    /// Its errors.
    pub error_mm: GapErrors,
}

/// The result of [`evaluate_offline`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OfflineEvaluation {
    /// Frames evaluated (after decimation).
    pub frames: usize,
    /// Their rate, Hz.
    pub rate_hz: f64,
    /// Decimation factor.
    pub decimate: usize,
    /// Seed of the gaps.
    pub seed: u64,
    /// The marker set.
    pub markerset: String,
    /// Gaps asked for.
    pub gaps_requested: usize,
    /// The gaps injected.
    pub gaps: Vec<OfflineGap>,
    /// Whether the back-of-hand frame exists.
    pub hand_frame: bool,
    /// handpose's two-sided fill ([`FILL_NAME`]).
    pub fill: OfflineScored,
    /// The two-sided baselines, in [`crate::Offline::ALL`] order.
    pub baselines: Vec<OfflineScored>,
    /// Per method the fill chose, how many gaps.
    pub methods: Vec<(Method, usize)>,
    /// Over the gaps, the mean of |estimated − actual| gap error, mm (how good the
    /// estimate in `FILLED.gaps.csv` is).
    pub estimate_error_mm: Summary,
}

/// Injects gaps into `seq` exactly as [`crate::evaluate`] does (same seed, same gaps), and
/// scores handpose's two-sided fill ([`EvalOptions::fill`]; every gap filled whatever its
/// length) beside the two-sided baselines. The labels are read from the file (nothing is
/// tracked). Deterministic given the options.
pub fn evaluate_offline(
    seq: &MarkerSequence,
    set: &MarkerSet,
    opts: &EvalOptions,
) -> Result<OfflineEvaluation, EvalError> {
    opts.fill.check().map_err(EvalError::Options)?;
    let Prepared {
        n,
        rate,
        columns,
        kinds,
        truth,
        gaps,
        corrupted,
        ..
    } = prepare(seq, set, opts)?;
    let (palm, fingers) = split_markers(set);
    let fingers: Vec<usize> = fingers
        .into_iter()
        .filter(|&i| columns[i].is_some())
        .collect();
    let filler = Filler::new(&corrupted, rate, &palm, &fingers, opts.fill.clone())
        .with_digits(&digit_numbers(set));
    let fills: Vec<_> = gaps.iter().map(|g| filler.fill_gap(g)).collect();
    let ours: Predictions = gaps
        .iter()
        .zip(&fills)
        .map(|(g, f)| match f {
            Some(p) => p.positions.iter().copied().map(Some).collect(),
            None => vec![None; g.len],
        })
        .collect();
    let base = Baselines::new(&corrupted, rate, &palm, &fingers, opts.baselines.clone());
    let offline = base.offline(&gaps);
    let gap_mean = |g: &handpose_fill::Gap, p: &[Option<handpose_kinematics::glam::DVec3>]| {
        let e: Vec<f64> = g
            .frames()
            .zip(p)
            .filter_map(|(k, p)| Some((p.as_ref()? - truth[k][g.marker]?).length()))
            .collect();
        Summary::of(&e).mean
    };
    let mut methods: Vec<(Method, usize)> = Vec::new();
    for f in fills.iter().flatten() {
        match methods.iter_mut().find(|(m, _)| *m == f.method) {
            Some(e) => e.1 += 1,
            None => methods.push((f.method, 1)),
        }
    }
    let reports: Vec<OfflineGap> = gaps
        .iter()
        .enumerate()
        .map(|(i, g)| OfflineGap {
            marker: set.markers[g.marker].name.clone(),
            kind: kinds[g.marker].unwrap_or(MarkerKind::Tip),
            start: g.start,
            len: g.len,
            method: fills[i].as_ref().map(|f| f.method),
            estimated_error_mm: fills[i].as_ref().and_then(|f| f.estimated_error_mm),
            fill_mm: gap_mean(g, &ours[i]),
            baselines_mm: offline.iter().map(|(_, p)| gap_mean(g, &p[i])).collect(),
        })
        .collect();
    let estimate: Vec<f64> = reports
        .iter()
        .filter_map(|r| Some((r.estimated_error_mm? - r.fill_mm).abs()))
        .filter(|v| v.is_finite())
        .collect();
    Ok(OfflineEvaluation {
        frames: n,
        rate_hz: rate,
        decimate: opts.decimate,
        seed: opts.seed,
        markerset: set.name.clone(),
        gaps_requested: opts.gaps,
        gaps: reports,
        hand_frame: base.hand_frames().available,
        fill: OfflineScored {
            name: FILL_NAME.into(),
            error_mm: gap_errors(&gaps, &kinds, &truth, &ours),
        },
        baselines: offline
            .iter()
            .map(|(c, p)| OfflineScored {
                name: c.name().into(),
                error_mm: gap_errors(&gaps, &kinds, &truth, p),
            })
            .collect(),
        methods,
        estimate_error_mm: Summary::of(&estimate),
    })
}

impl Display for OfflineEvaluation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (lo, hi) = self.gaps.iter().fold((usize::MAX, 0), |(lo, hi), g| {
            (lo.min(g.len), hi.max(g.len))
        });
        writeln!(
            f,
            "{} frames at {} Hz (decimate {}), marker set {}, offline (two-sided, labels from the file), seed {}",
            self.frames,
            trim(self.rate_hz),
            self.decimate,
            self.markerset,
            self.seed
        )?;
        writeln!(
            f,
            "{} gaps injected ({} asked), {}-{} frames, {} hidden frames",
            self.gaps.len(),
            self.gaps_requested,
            if self.gaps.is_empty() { 0 } else { lo },
            hi,
            self.gaps.iter().map(|g| g.len).sum::<usize>()
        )?;
        let used = used_buckets(&self.fill.error_mm);
        writeln!(f, "{}", header(&used))?;
        writeln!(f, "{}", row(&self.fill.name, &self.fill.error_mm, &used))?;
        for b in &self.baselines {
            writeln!(f, "{}", row(&b.name, &b.error_mm, &used))?;
        }
        let methods: Vec<String> = self
            .methods
            .iter()
            .map(|(m, c)| format!("{} {c}", m.name()))
            .collect();
        write!(
            f,
            "methods chosen: {}; estimated vs actual gap error: mean |difference| {} mm over {} gaps",
            methods.join(", "),
            crate::table::mm(self.estimate_error_mm.mean),
            self.estimate_error_mm.count
        )
    }
}
