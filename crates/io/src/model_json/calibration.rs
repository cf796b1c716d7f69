//! The `calibration` section of `MODEL.json`: what `handpose calibrate` found, per digit
//! and per marker (`docs/model-json.md`). These are the section's schema types; the facade
//! fills them from a calibration. Non-finite numbers are written as `null`.

use std::collections::BTreeMap;

use serde::Serialize;

/// `calibration`: per digit the scales, segment lengths, cost terms, frames used, flexion
/// ranges and verdict; per marker the calibrated fit's residuals; the palm placement.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CalibrationSection {
    /// Per digit, by name (`thumb` ... `little`).
    pub digits: BTreeMap<String, DigitSection>,
    /// Per marker of the set, the residuals of the calibrated fit.
    pub marker_residuals: Vec<ResidualSection>,
    /// Frames the palm placement used.
    pub palm_frames: usize,
    /// Whether the palm markers were placed on the hand.
    pub palm_placed: bool,
    /// RMS of the palm placement, mm (`null` without a placement).
    pub palm_placement_rms_mm: Option<f64>,
}

/// One digit of [`CalibrationSection::digits`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DigitSection {
    /// The two scale factors (s1 below, s2 above the MP joint).
    pub scales: [Option<f64>; 2],
    /// The two scaled segment lengths, mm.
    pub segment_lengths_mm: [Option<f64>; 2],
    /// The cost terms at the optimum.
    pub cost: CostSection,
    /// Frames used.
    pub frames_used: usize,
    /// Flexion range seen, degrees.
    pub flexion_range_deg: [Option<f64>; 2],
    /// Relative rise of the cost away from the optimum.
    pub cost_rise: Option<f64>,
    /// Cost evaluations.
    pub evaluations: usize,
    /// `determined` or `undetermined`.
    pub verdict: String,
    /// Why the scales are undetermined (`null` when determined).
    pub reason: Option<String>,
    /// Per segment: determined or not, relative standard error, reason.
    pub segments: Vec<SegmentSection>,
    /// A finger's abduction zero: `anatomical` (the average hand's rest direction in the
    /// palm frame) or the calibration sequence's open hand, and why. Absent for the thumb,
    /// without a palm placement, and in files written before it existed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub zero: Option<ZeroSection>,
    /// A finger's base-joint slide with its flexion (the model's `base_slide_mm`): the
    /// fitted estimate, its standard error and the verdict. Absent for the thumb, without a
    /// palm placement, and in files written before it existed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub base_slide: Option<SlideSection>,
    /// The joint limits the calibration widened beyond the average hand's to the subject's
    /// range of motion, each with its evidence ([`LimitSection`]; the model's `limits`
    /// hold the widened values). Absent without a palm placement and in files written
    /// before it existed; empty when no limit was widened.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub range_of_motion: Option<Vec<LimitSection>>,
    /// The paper's calibration error E(i) against a known truth (synthetic subjects only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub calibration_error: Option<Option<f64>>,
}

/// The cost terms of [`DigitSection::cost`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CostSection {
    /// The total.
    pub total: Option<f64>,
    /// The fit term.
    pub fit: Option<f64>,
    /// The movement term.
    pub mov: Option<f64>,
    /// The ratio term.
    pub rat: Option<f64>,
    /// The size term.
    pub size: Option<f64>,
}

/// [`DigitSection::base_slide`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SlideSection {
    /// `v` written into the model (along, flexion axis, dorsal), mm.
    pub slide_mm: [Option<f64>; 3],
    /// The pooled estimate before shrinkage toward 0, mm.
    pub estimate_mm: [Option<f64>; 3],
    /// Its standard error per component (blocks in time), mm.
    pub se_mm: [Option<f64>; 3],
    /// Share of a block's residual the other blocks' `v` removes.
    pub held_out_gain: Option<f64>,
    /// Frames used.
    pub frames: usize,
    /// `determined` or `from prior`.
    pub verdict: String,
    /// Why from the prior (`null` when determined).
    pub reason: Option<String>,
}

/// One widened limit of [`DigitSection::range_of_motion`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LimitSection {
    /// The DOF, e.g. `ring_mcp_abd`.
    pub dof: String,
    /// `max` or `min`.
    pub bound: String,
    /// The average hand's limit, degrees.
    pub average_deg: Option<f64>,
    /// The subject's (written into the model), degrees.
    pub limit_deg: Option<f64>,
    /// Why, in words: the frames beyond the average's limit fitted at the digit's usual
    /// residual.
    pub reason: String,
}

/// [`DigitSection::zero`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ZeroSection {
    /// `anatomical` or `open hand`.
    pub zero: String,
    /// Why, in words.
    pub reason: String,
}

/// One segment of [`DigitSection::segments`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SegmentSection {
    /// Whether its scale is determined by the data.
    pub determined: bool,
    /// Relative standard error of the scale.
    pub rel_se: Option<f64>,
    /// Why (empty when determined).
    pub reason: String,
}

/// One marker of [`CalibrationSection::marker_residuals`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ResidualSection {
    /// The marker.
    pub name: String,
    /// Mean residual, mm.
    pub mean_mm: Option<f64>,
    /// Largest residual, mm.
    pub max_mm: Option<f64>,
    /// Frames with the marker observed.
    pub frames: usize,
}

/// `Some(v)` when `v` is finite: JSON has no NaN or infinity, the section writes `null`.
#[must_use]
pub fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_section_serialises_in_its_documented_shape() {
        let digit = DigitSection {
            scales: [finite(1.0), finite(f64::NAN)],
            segment_lengths_mm: [Some(40.0), Some(30.0)],
            cost: CostSection {
                total: Some(1.0),
                fit: Some(0.5),
                mov: None,
                rat: Some(0.25),
                size: Some(0.25),
            },
            frames_used: 10,
            flexion_range_deg: [Some(0.0), Some(90.0)],
            cost_rise: None,
            evaluations: 7,
            verdict: "determined".into(),
            reason: None,
            segments: vec![SegmentSection {
                determined: true,
                rel_se: Some(0.01),
                reason: String::new(),
            }],
            zero: Some(ZeroSection {
                zero: "open hand".into(),
                reason: "r".into(),
            }),
            base_slide: None,
            range_of_motion: None,
            calibration_error: None,
        };
        let s = CalibrationSection {
            digits: [("index".to_string(), digit)].into_iter().collect(),
            marker_residuals: vec![ResidualSection {
                name: "a".into(),
                mean_mm: Some(1.5),
                max_mm: None,
                frames: 3,
            }],
            palm_frames: 4,
            palm_placed: false,
            palm_placement_rms_mm: None,
        };
        let v = serde_json::to_value(&s).unwrap();
        assert_eq!(
            v.to_string(),
            r#"{"digits":{"index":{"cost":{"fit":0.5,"mov":null,"rat":0.25,"size":0.25,"total":1.0},"cost_rise":null,"evaluations":7,"flexion_range_deg":[0.0,90.0],"frames_used":10,"reason":null,"scales":[1.0,null],"segment_lengths_mm":[40.0,30.0],"segments":[{"determined":true,"reason":"","rel_se":0.01}],"verdict":"determined","zero":{"reason":"r","zero":"open hand"}}},"marker_residuals":[{"frames":3,"max_mm":null,"mean_mm":1.5,"name":"a"}],"palm_frames":4,"palm_placed":false,"palm_placement_rms_mm":null}"#
        );
    }
}
