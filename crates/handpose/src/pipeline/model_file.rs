//! `MODEL.json` as `calibrate` writes it: the calibrated model and marker set, the typed
//! `calibration` section ([`handpose_io::model_json::CalibrationSection`]) and the
//! calibration picture beside it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use handpose_calibration::{Calibration, Verdict, segment_length_error};
use handpose_io::model_json::{
    CalibrationSection, CostSection, DigitSection, LimitSection, ResidualSection, SegmentSection,
    SlideSection, ZeroSection, finite,
};
use handpose_kinematics::{Digit, Digits, HandModel};

use super::PipelineError;
use super::plots::calibration_plot;

/// The `calibration` section of `MODEL.json`: per digit the scales, segment lengths, cost
/// terms, frames used, flexion ranges and verdict; per marker the calibrated fit's residuals;
/// and, when `truth` is given, the paper's calibration error E(i) per digit.
pub fn calibration_section(cal: &Calibration, truth: Option<&HandModel>) -> CalibrationSection {
    let mut digits = BTreeMap::new();
    for d in Digit::ALL {
        let c = cal.digits.get(d);
        let (verdict, reason) = match &c.verdict {
            Verdict::Determined => ("determined", None),
            Verdict::Undetermined(reason) => ("undetermined", Some(reason.to_string())),
        };
        let section = DigitSection {
            scales: [finite(c.scales.s1), finite(c.scales.s2)],
            segment_lengths_mm: [
                finite(c.segment_lengths_mm.0),
                finite(c.segment_lengths_mm.1),
            ],
            cost: CostSection {
                total: finite(c.cost.total),
                fit: finite(c.cost.fit),
                mov: finite(c.cost.mov),
                rat: finite(c.cost.rat),
                size: finite(c.cost.size),
            },
            frames_used: c.frames_used,
            flexion_range_deg: [
                finite(c.flexion_range.0.to_degrees()),
                finite(c.flexion_range.1.to_degrees()),
            ],
            cost_rise: finite(c.cost_rise),
            evaluations: c.evaluations,
            verdict: verdict.to_string(),
            reason,
            segments: c
                .segments
                .iter()
                .map(|v| SegmentSection {
                    determined: v.determined,
                    rel_se: v.rel_se.and_then(finite),
                    reason: v.reason.clone(),
                })
                .collect(),
            zero: cal.zero(d).map(|z| ZeroSection {
                zero: if z.anatomical {
                    "anatomical"
                } else {
                    "open hand"
                }
                .to_string(),
                reason: z.reason.clone(),
            }),
            base_slide: c.slide.as_ref().map(|s| {
                let three = |t: (f64, f64, f64)| [finite(t.0), finite(t.1), finite(t.2)];
                SlideSection {
                    slide_mm: three(s.slide_mm),
                    estimate_mm: three(s.estimate_mm),
                    se_mm: three(s.se_mm),
                    held_out_gain: finite(s.held_out_gain),
                    frames: s.frames.0,
                    verdict: if s.determined {
                        "determined"
                    } else {
                        "from prior"
                    }
                    .to_string(),
                    reason: s.reason.clone(),
                }
            }),
            range_of_motion: c.range.as_ref().map(|r| {
                r.widened
                    .iter()
                    .zip(r.describe())
                    .map(|(w, reason)| LimitSection {
                        dof: w.dof.to_string(),
                        bound: if w.upper { "max" } else { "min" }.to_string(),
                        average_deg: finite(w.average_deg),
                        limit_deg: finite(w.limit_deg),
                        reason,
                    })
                    .collect()
            }),
            calibration_error: truth.map(|t| finite(segment_length_error(&cal.model, t, d))),
        };
        digits.insert(d.name().to_string(), section);
    }
    CalibrationSection {
        digits,
        marker_residuals: cal
            .marker_residuals
            .iter()
            .map(|r| ResidualSection {
                name: r.name.clone(),
                mean_mm: finite(r.mean_mm),
                max_mm: finite(r.max_mm),
                frames: r.frames,
            })
            .collect(),
        palm_frames: cal.palm_frames,
        palm_placed: cal.palm.is_some(),
        palm_placement_rms_mm: cal.palm.as_ref().and_then(|p| finite(p.placement_rms_mm)),
    }
}

/// The paper's segment-length error `E(i)` (its "calibration error") of every digit of `calibrated` against `truth`.
pub fn segment_length_errors(calibrated: &HandModel, truth: &HandModel) -> Digits<f64> {
    Digits::from_fn(|d| segment_length_error(calibrated, truth, d))
}

/// The calibration picture's paths next to `model_path`: `NAME.calibration.png` and `.svg`.
pub fn calibration_plot_paths(model_path: &Path) -> [PathBuf; 2] {
    let stem = model_path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "model".into());
    ["png", "svg"].map(|ext| model_path.with_file_name(format!("{stem}.calibration.{ext}")))
}

/// Writes `MODEL.json` (the calibrated model and marker set, with [`calibration_section`])
/// and the per-digit calibration plot next to it, all or nothing. With `truth`, the plot
/// shows the calibration error E(i) per digit against the paper's 0.05; otherwise the mean
/// and largest residual of each digit's markers after calibration.
pub fn write_calibration(
    model_path: &Path,
    cal: &Calibration,
    truth: Option<&HandModel>,
) -> Result<Vec<PathBuf>, PipelineError> {
    let (dir, name) = handpose_io::atomic::split_file_path(model_path)?;
    handpose_io::atomic::write_dir_atomically(&dir, |stage| {
        write_calibration_files(stage, &name, cal, truth)
    })
}

/// Writes `dir/name` (the model JSON) and its calibration plots into `dir`; returns the
/// file names (see [`write_calibration`]).
pub fn write_calibration_files(
    dir: &Path,
    name: &str,
    cal: &Calibration,
    truth: Option<&HandModel>,
) -> Result<Vec<String>, PipelineError> {
    let extra =
        serde_json::to_value(calibration_section(cal, truth)).map_err(|e| PipelineError::File {
            path: dir.join(name),
            what: format!("cannot serialise the calibration section: {e}"),
        })?;
    let model_path = dir.join(name);
    handpose_io::model_json::write_model(
        &model_path,
        &cal.model,
        Some(&cal.markerset),
        Some(&extra),
    )?;
    let mut names = vec![name.to_string()];
    for p in calibration_plot_paths(&model_path) {
        calibration_plot(&p, cal, truth)?;
        names.push(
            p.file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default(),
        );
    }
    Ok(names)
}
