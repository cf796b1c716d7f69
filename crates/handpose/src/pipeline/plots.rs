//! The pictures of a run and of a calibration, from the plot crate's plain-data drawings.

use std::path::Path;

use handpose_calibration::{Calibration, segment_length_error};
use handpose_kinematics::{Digit, Hand, HandModel};
use handpose_plot::{DigitBar, HandView};
use handpose_tracking::{MarkerStatus, PoseEstimate};

use super::{PipelineError, Tracked};

/// Draws the paper's Fig. 8 kind of plot of a run: `e(j)` over time, frames with predicted
/// markers shaded, the number of markers not observed below.
pub fn fit_error_plot(path: &Path, tracked: &Tracked, title: &str) -> Result<(), PipelineError> {
    let est = &tracked.estimates;
    let time: Vec<f64> = (0..est.len()).map(|k| k as f64 / tracked.rate_hz).collect();
    let fit: Vec<Option<f64>> = est.iter().map(|e| e.fit_error).collect();
    let unobserved: Vec<usize> = est.iter().map(PoseEstimate::unobserved_count).collect();
    handpose_plot::fit_error_plot(path, &time, &fit, &unobserved, title)
        .map_err(PipelineError::from)
}

/// The hand of each chosen frame for [`handpose_plot::posture_views`]: the fitted skeleton,
/// observed markers, predicted markers with their names.
pub fn posture_views(hand: &Hand, tracked: &Tracked, frames: &[usize]) -> Vec<HandView> {
    frames
        .iter()
        .filter_map(|&k| tracked.estimates.get(k).map(|e| (k, e)))
        .map(|(k, e)| {
            let j = hand.joints(&e.posture);
            let mut segments = Vec::new();
            let mut joints = vec![j.wrist.to_array()];
            for d in &j.digits {
                segments.push((j.wrist.to_array(), d[0].to_array()));
                for w in d.windows(2) {
                    segments.push((w[0].to_array(), w[1].to_array()));
                }
                joints.extend(d.iter().map(|p| p.to_array()));
            }
            // The knuckle line, so the palm reads as a palm.
            for w in j.digits[1..].windows(2) {
                segments.push((w[0][0].to_array(), w[1][0].to_array()));
            }
            let mut view = HandView {
                segments,
                joints,
                title: format!(
                    "frame {k} (t = {:.2} s), {} of {} markers observed",
                    k as f64 / tracked.rate_hz,
                    e.markers.len() - e.unobserved_count(),
                    e.markers.len()
                ),
                up_axis: tracked.up_axis,
                ..HandView::default()
            };
            for (m, def) in e.markers.iter().zip(&tracked.markerset.markers) {
                match (m.status, m.position) {
                    (MarkerStatus::Observed, Some(p)) => view.observed.push(p),
                    (MarkerStatus::Predicted, Some(p)) => {
                        view.predicted.push(p);
                        view.missing_labels.push(def.name.clone());
                    }
                    _ => {}
                }
            }
            view
        })
        .collect()
}

/// The per-digit calibration plot (see [`write_calibration`](super::write_calibration)).
pub fn calibration_plot(
    path: &Path,
    cal: &Calibration,
    truth: Option<&HandModel>,
) -> Result<(), PipelineError> {
    let r = match truth {
        Some(t) => {
            let bars: Vec<DigitBar> = Digit::ALL
                .iter()
                .map(|&d| {
                    let e = segment_length_error(&cal.model, t, d);
                    DigitBar::new(d.name(), e, e)
                })
                .collect();
            handpose_plot::calibration_plot_with_reference(
                path,
                "calibration error E(i) = ½ Σ |l' − l| / l per digit",
                "E(i)",
                &bars,
                Some(0.05),
            )
        }
        None => {
            let bars: Vec<DigitBar> = Digit::ALL
                .iter()
                .map(|&d| {
                    let idx = cal.markerset.markers_of(d);
                    let rs: Vec<_> = idx
                        .iter()
                        .filter_map(|&i| cal.marker_residuals.get(i))
                        .filter(|r| r.frames > 0)
                        .collect();
                    let frames: usize = rs.iter().map(|r| r.frames).sum();
                    let mean = if frames > 0 {
                        rs.iter().map(|r| r.mean_mm * r.frames as f64).sum::<f64>() / frames as f64
                    } else {
                        f64::NAN
                    };
                    let max = rs.iter().map(|r| r.max_mm).fold(f64::NAN, f64::max);
                    DigitBar::new(d.name(), mean, max)
                })
                .collect();
            handpose_plot::calibration_plot(
                path,
                "calibrated model: marker residuals per digit (bar: mean, whisker: max)",
                "residual (mm)",
                &bars,
            )
        }
    };
    r.map_err(PipelineError::from)
}
