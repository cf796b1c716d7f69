//! The setup the per-digit diagnostics of the real recording share (`trace`, `metacarpal`,
//! `palm_frame`): a glove13 file calibrated with the default parameters and tracked labeled
//! with the link markers fitted (as `tests/real_angles.rs`), and one digit's tip and link
//! markers. With `TRACE_OFFLINE=1` the file is tracked as `handpose track --offline` tracks
//! it (the calibration still the file's own): the recording is then the offline tracker's
//! input, the gaps filled and the samples the despike moved where it moved them.
#![allow(dead_code)] // each example uses some of these (`palm_frame` none of the digit fields)

use handpose_calibration::{Calibration, CalibrationParams, calibrate};
use handpose_kinematics::{Digit, Hand, HandModel, MarkerSet};
use handpose_markers::MarkerSequence;
use handpose_tracking::{PoseEstimate, TrackerParams, track_labeled};

/// A calibrated and tracked recording, and the digit the diagnostic looks at.
pub struct Tracked {
    /// The recording.
    pub seq: MarkerSequence,
    /// Its calibration.
    pub cal: Calibration,
    /// The calibrated hand.
    pub hand: Hand,
    /// One estimate per frame.
    pub est: Vec<PoseEstimate>,
    /// The digit.
    pub digit: Digit,
    /// Index in the calibrated marker set of the digit's tip marker.
    pub tip: usize,
    /// Index in the calibrated marker set of the digit's link marker.
    pub link: usize,
}

/// Calibrates and tracks the glove13 recording at `path`; `digit` is a digit's name
/// (thumb, index, middle, ring, little).
pub fn tracked(path: &str, digit: &str) -> Result<Tracked, Box<dyn std::error::Error>> {
    let seq = handpose_io::read_markers(std::path::Path::new(path))?;
    let d = Digit::ALL
        .into_iter()
        .find(|d| d.name() == digit)
        .ok_or("unknown digit (thumb, index, middle, ring, little)")?;
    let cal = calibrate(
        &seq,
        &HandModel::average_right(),
        &MarkerSet::builtin("glove13")?,
        &CalibrationParams::default().validate()?,
    )?;
    let config = TrackerParams {
        fit_link_markers: true,
        ..TrackerParams::default()
    };
    let seq = match std::env::var_os("TRACE_OFFLINE") {
        Some(_) => {
            handpose_fill::fill_for_tracking(
                &seq,
                &cal.markerset,
                &handpose_fill::FillParams::with_model(&cal.model, &cal.markerset)?,
                false,
                None,
            )?
            .sequence
        }
        None => seq,
    };
    let est = track_labeled(&cal.model, &cal.markerset, &seq, &config)?;
    let hand = Hand::new(cal.model.clone())?;
    let idx = |s: &str| {
        cal.markerset
            .markers
            .iter()
            .position(|m| m.name == format!("{}_{s}", d.name()))
    };
    let (tip, link) = (
        idx("tip").ok_or("no tip marker")?,
        idx("middle").ok_or("no link marker")?,
    );
    Ok(Tracked {
        seq,
        cal,
        hand,
        est,
        digit: d,
        tip,
        link,
    })
}
