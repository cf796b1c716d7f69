//! The fixed-precision table of an [`Evaluation`] (what `handpose evaluate` prints).

use std::fmt::{self, Display, Write as _};

use crate::run::{Evaluation, Scored};
use crate::score::{BUCKETS, GapErrors, Summary};

pub(crate) fn mm(v: f64) -> String {
    if v.is_nan() {
        "-".into()
    } else {
        format!("{v:.2}")
    }
}

fn bucket_label(lo: usize, hi: usize) -> String {
    if hi == usize::MAX {
        format!("{lo}+")
    } else {
        format!("{lo}-{hi}")
    }
}

pub(crate) fn header(used: &[(usize, usize)]) -> String {
    let mut s = format!(
        "  {:<28} {:>6} {:>7} {:>7} {:>7} {:>7} {:>7} {:>7}",
        "gap error, mm", "frames", "mean", "median", "p95", "max", "tip", "link"
    );
    for &(lo, hi) in used {
        let _ = write!(s, " {:>7}", bucket_label(lo, hi));
    }
    s
}

pub(crate) fn row(name: &str, e: &GapErrors, used: &[(usize, usize)]) -> String {
    let a = &e.all;
    let mut s = format!(
        "  {:<28} {:>6} {:>7} {:>7} {:>7} {:>7} {:>7} {:>7}",
        name,
        a.count,
        mm(a.mean),
        mm(a.median),
        mm(a.p95),
        mm(a.max),
        mm(e.tip.mean),
        mm(e.link.mean)
    );
    for &(lo, _) in used {
        let v = e
            .buckets
            .iter()
            .find(|b| b.min_len == lo)
            .map_or(f64::NAN, |b| b.error_mm.mean);
        let _ = write!(s, " {:>7}", mm(v));
    }
    if e.unpredicted > 0 {
        let _ = write!(s, "  ({} frames unpredicted)", e.unpredicted);
    }
    s
}

/// The buckets of [`BUCKETS`] that hold gaps in `e`.
pub(crate) fn used_buckets(e: &GapErrors) -> Vec<(usize, usize)> {
    BUCKETS
        .iter()
        .copied()
        .filter(|(lo, _)| e.buckets.iter().any(|b| b.min_len == *lo))
        .collect()
}

pub(crate) fn deg(s: &Summary) -> String {
    format!(
        "mean {} deg, median {}, p95 {}, max {} over {} hidden frames",
        mm(s.mean),
        mm(s.median),
        mm(s.p95),
        mm(s.max),
        s.count
    )
}

impl Display for Evaluation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mode = match (self.unlabeled, self.distractors) {
            (false, _) => "labeled".to_string(),
            (true, false) => "unlabeled".to_string(),
            (true, true) => format!("unlabeled + {} distractor markers", self.distractor_markers),
        };
        write_protocol_header(
            f,
            &Protocol {
                frames: self.frames,
                rate_hz: self.rate_hz,
                decimate: self.decimate,
                markerset: &self.markerset,
                mode: &mode,
                seed: self.seed,
                gap_lens: self.gaps.iter().map(|g| g.len).collect(),
                requested: self.gaps_requested,
            },
        )?;
        let id = &self.identification;
        writeln!(
            f,
            "identification: {} points, correct {} ({:.3} %), wrong {}, missed {}; longest wrong run {} frames; reappearances identified in their first frame {} / {}; doubtful recorded labels not scored {}",
            id.points,
            id.correct,
            100.0 * id.accuracy,
            id.wrong,
            id.missed,
            id.longest_wrong_run,
            id.reappearances_identified,
            id.reappearances,
            id.doubtful
        )?;
        for r in self.wrong_runs.iter().take(3) {
            writeln!(
                f,
                "  wrong label: {} from frame {} for {} frames (took {}'s point)",
                r.marker,
                r.start,
                r.len,
                r.took.as_deref().unwrap_or("a distractor")
            )?;
        }
        for r in self.late_reappearances.iter().take(3) {
            writeln!(
                f,
                "  late reappearance: {} at frame {} (not identified there)",
                r.marker, r.frame
            )?;
        }
        let used = used_buckets(&self.tracker);
        writeln!(f, "{}", header(&used))?;
        writeln!(f, "{}", row("tracker", &self.tracker, &used))?;
        let frame = if self.hand_frame {
            ""
        } else {
            " [no hand frame: world]"
        };
        for Scored { name, error_mm, .. } in &self.baselines {
            writeln!(f, "{}", row(&format!("{name}{frame}"), error_mm, &used))?;
        }
        if self.tracker.unpredicted > 0 {
            let means: Vec<String> = self
                .baselines
                .iter()
                .map(|b| format!("{} {}", b.name, mm(b.on_tracker_frames_mm.mean)))
                .collect();
            writeln!(
                f,
                "  baselines' mean over the {} frames the tracker predicted: {}",
                self.tracker.all.count,
                means.join(", ")
            )?;
        }
        if !self.offline_baselines.is_empty() {
            writeln!(f, "  two-sided baselines (for --offline):")?;
            for Scored { name, error_mm, .. } in &self.offline_baselines {
                writeln!(f, "{}", row(name, error_mm, &used))?;
            }
        }
        write!(
            f,
            "joint deviation of the gapped digit from the run without injected gaps: {}",
            deg(&self.joint_deviation_deg)
        )
    }
}

/// What the first two lines of a table say: the data, the mode, the seed and the gaps.
pub(crate) struct Protocol<'a> {
    pub(crate) frames: usize,
    pub(crate) rate_hz: f64,
    pub(crate) decimate: usize,
    pub(crate) markerset: &'a str,
    /// `labeled`, `unlabeled`, `offline (...)`.
    pub(crate) mode: &'a str,
    pub(crate) seed: u64,
    /// The injected gaps' lengths.
    pub(crate) gap_lens: Vec<usize>,
    /// Gaps asked for.
    pub(crate) requested: usize,
}

/// The two lines that open every evaluation table (data and mode; the gaps injected).
pub(crate) fn write_protocol_header(f: &mut fmt::Formatter<'_>, p: &Protocol<'_>) -> fmt::Result {
    let (lo, hi) = p
        .gap_lens
        .iter()
        .fold((usize::MAX, 0), |(lo, hi), &l| (lo.min(l), hi.max(l)));
    writeln!(
        f,
        "{} frames at {} Hz (decimate {}), marker set {}, {}, seed {}",
        p.frames,
        trim(p.rate_hz),
        p.decimate,
        p.markerset,
        p.mode,
        p.seed
    )?;
    writeln!(
        f,
        "{} gaps injected ({} asked), {}-{} frames, {} hidden frames",
        p.gap_lens.len(),
        p.requested,
        if p.gap_lens.is_empty() { 0 } else { lo },
        hi,
        p.gap_lens.iter().sum::<usize>()
    )
}

pub(crate) fn trim(v: f64) -> String {
    let s = format!("{v:.3}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}
