//! Per-digit scale calibration of the hand model: C.-C. Lien's calibration measure (paper
//! §3), minimised per digit by the modGA of `handpose-genetic`, plus a beyond-paper palm
//! placement for marker sets that allow it.
//!
//! # The measure
//!
//! Each digit `i` has two scale factors: `s1` below the MP joint (finger: wrist→MCP; thumb:
//! CMC offset and metacarpal) and `s2` above it (the phalanges). Over the frames of a
//! grasping sequence in which the palm frame can be placed and the digit's tip marker is
//! seen (no frame needs every marker), the digit's tip (in the palm frame) is solved by the
//! scaled chain's closed-form inverse kinematics and
//!
//! `C_i(s1, s2) = w1 E_fit + w2 E_mov + w3 E_rat` (paper eq. 4), with
//!
//! * `E_fit = Σ d / Σ l` (§3.1a): `d` the tip residual after the IK, `l` the digit length
//!   `l1 + l2` at these scales ([`HandModel::segment_lengths_mm`]), summed over the frames;
//! * `E_mov` (§3.1b, eq. 5): the excess of the tip's elevation η above the bounding surface
//!   `B1(s, r)` or below `B2(s, r)` (the paper's quadratic surfaces at the model's scale,
//!   [`handpose_kinematics::ChainPolys::bounds`]), radians, averaged over the frames (eq. 5's
//!   `w` is folded into `w2`);
//! * `E_rat = λ ‖R/R̄ − 1‖² + κ P` (§3.1c): `R = l2 / l1` against the average hand's `R̄`
//!   (taken relative, so one `λ` suits every digit), `P` the squared relative excess of
//!   the digit length beyond ±35 % of the average hand's.
//!
//! The IK is [`IkMode::Exact`] by default: the paper's quadratic solution functions
//! ([`IkMode::Paper`], selectable with [`CalibrationParams::mode`]) are off by up to a few
//! millimetres, more than the residuals the measure must see, and exact mode costs the same
//! (about 0.25 µs per frame).
//!
//! Beyond the paper, two terms make the measure determine what the paper's leaves open:
//!
//! * **Link markers** ([`CalibrationParams::link_markers`]): the residuals of markers on the
//!   digit's links (glove13's `<digit>_middle`) at the tip's IK posture join `Σ d` (and
//!   their digit lengths `Σ l`). A tip alone is reached exactly by every model that is large
//!   enough: three joint angles for three coordinates.
//! * **Size pull** `E_size = (l1 + l2) / l̄` with weight [`CostWeights::size`], for digits with
//!   a tip marker only: of the models that reach every tip, prefer the smallest. The open
//!   hand of the grasp (a nearly straight digit) puts the truth on that boundary; along the
//!   boundary (a longer phalanx chain from a more distal MCP) the ratio prior decides.
//!
//! # Search and verdict
//!
//! [`calibrate`] minimises each digit's measure over the box `[0.6, 1.4]²`
//! ([`CalibrationParams::scale_bounds`]) with `handpose_genetic::minimize` (seeded per digit
//! from [`CalibrationParams::seed`]) and polishes with `handpose_genetic::refine`; the
//! five digits run in parallel on rayon, bit-identically for any thread count. A digit is
//! [`Verdict::Undetermined`] (and keeps the start scales in [`Calibration::model`]) when it
//! has fewer than [`CalibrationParams::min_frames`] frames, when its tip barely moves in the
//! palm frame ([`CalibrationParams::min_tip_excursion_mm`]) or its fitted flexion ranges are
//! small ([`CalibrationParams::min_flexion_range`]), or when the measure is flat around the
//! minimum ([`CalibrationParams::min_cost_rise`]).
//!
//! Palm frame per frame: three or more palm markers → Kabsch fit
//! ([`handpose_kinematics::fit_rigid`]) of the set's palm positions; exactly two (lien7's
//! `wrist`, `mcp3`) → [`handpose_kinematics::fit_two_markers_and_plane`] with the middle
//! fingertip as the third point in the middle finger's plane (so the middle finger's
//! abduction is zero by construction; the previous frame's rotation resolves the mirror
//! ambiguity).
//!
//! # Beyond the paper: placing the palm frame
//!
//! A real recording gives no anatomical frame. With [`CalibrationParams::place_palm`] and a
//! set with three or more rigid palm markers and proximal-phalanx markers on at least three
//! fingers (glove13), [`calibrate`] first
//!
//! 1. builds a technical frame from the palm markers' mean shape (generalised Procrustes,
//!    then Kabsch per frame);
//! 2. finds each finger's MCP centre as the fixed point of its phalanx marker in that frame:
//!    a linear least-squares circle fit when the positions are planar (pure flexion; a
//!    circle is a plane section of the marker's sphere, so the centre is then moved along
//!    the circle's axis to the point from which the flexion planes through the phalanx and
//!    tip markers share one axis, the abduction axis), a sphere fit otherwise; fits that
//!    sweep less than [`MIN_ARC_DEG`], move less than [`MIN_SPREAD_MM`] or leave the
//!    circle/sphere by more than [`MAX_CENTRE_RMS_MM`] are rejected, with the reason, in
//!    [`PalmPlacement::rejected`];
//! 3. places the anatomical palm frame by a similarity (Umeyama: rotation, translation,
//!    common scale `s1`) of the model's MCP centres to the found ones, re-places the palm
//!    markers in it ([`Calibration::markerset`]) and sets the phalanx markers' distance
//!    along their link from the found radius (the dorsal offset is the set's).
//!
//! Then the per-digit search runs as above (`s1` seeded by the similarity's scale).
//! dorsum3-tips has no phalanx markers, so its palm markers keep the set's placement.
//!
//! # Defaults and how they were chosen
//!
//! Measured with `examples/experiment_5a.rs` (10 synthetic subjects from
//! `handpose_synth::random_scales`, a 10 Hz grasp of 100 frames with 0.5 mm noise):
//!
//! * `w1 = 1`, `w2 = 0.1`, `w3 = 1`, `κ = 1`, length tolerance ±35 %: `E_mov` and `P` are
//!   zero at good scales; the results do not change between `w2 = 0`, `0.1` and `1`.
//! * `λ = 0.1`: with tips only it fixes the split between `s1` and `s2`; mean `E` is 0.017 at
//!   `λ = 0.05`–`0.3` and 0.02–0.21 (the thumb) at `λ = 0.002`. With link markers it biases
//!   little (glove13 mean E 0.003–0.009 at `λ` 0.01 or 0.1).
//! * `size = 0.01`: 0.005–0.02 give the same errors (±0.001).
//! * modGA population 16 (8 offspring), 15 generations, stall 6; refinement 60 evaluations
//!   (about 200 evaluations per digit): the same accuracy as population 24 / 25 generations
//!   / 120 refinement evaluations in half the time.
//!
//! Results (mean / max `E(i)` over the 10 subjects; the paper: mean below 0.05):
//!
//! | set | thumb | index | middle | ring | little |
//! |---|---|---|---|---|---|
//! | lien7 | 0.018 / 0.028 | 0.017 / 0.031 | 0.015 / 0.030 | 0.016 / 0.050 | 0.017 / 0.040 |
//! | dorsum3-tips | 0.017 / 0.027 | 0.018 / 0.034 | 0.015 / 0.029 | 0.015 / 0.050 | 0.014 / 0.040 |
//! | glove13, set placement | 0.003 / 0.011 | 0.003 / 0.010 | 0.003 / 0.008 | 0.004 / 0.013 | 0.008 / 0.016 |
//! | glove13, palm placed | 0.024 / 0.073 | 0.038 / 0.057 | 0.030 / 0.056 | 0.026 / 0.057 | 0.037 / 0.063 |
//!
//! With tips only the error is that of the ratio prior (the subjects' `s2/s1` varies by about
//! 3.5 %); on noise-free lien7 data it stays at that level. With glove13's phalanx markers
//! and a known palm placement, noise-free data give the scales to better than 1e-3. The
//! functional palm placement costs accuracy (one common `s1` places the frame; a per-finger
//! `s1` with the pose is too poorly conditioned), but a real recording has no other.
//!
//! # Speed
//!
//! About 0.25 µs per frame and digit for one evaluation of the measure (exact mode; paper
//! mode 0.2 µs), about 200 evaluations per digit: 43 ms for the five digits of a 100-frame
//! lien7 sequence on one core, measured on a loaded 2-core machine (budget 50 ms; the
//! paper: 81 s on a Pentium II 300 MHz). See `benches/calibration.rs`.
//!
//! # Example
//!
//! ```
//! use handpose_calibration::{CalibrationParams, calibrate, calibration_error};
//! use handpose_kinematics::{Digit, HandModel, MarkerSet};
//! use handpose_synth::{SynthParams, generate, random_scales, subject};
//!
//! // A synthetic subject grasping, seen with the paper's seven markers.
//! let average = HandModel::average_right();
//! let truth = subject(&average, &random_scales(3, (0.75, 1.25)))?;
//! let set = MarkerSet::builtin("lien7")?;
//! let rec = generate(&truth, &set, &SynthParams { seed: 3, frames: 50, ..SynthParams::default() })?;
//!
//! let cal = calibrate(&rec.labeled, &average, &set, &CalibrationParams::default())?;
//! let index = &cal.digits.index;
//! assert!(index.verdict.is_determined());
//! assert!(calibration_error(&cal.model, &truth, Digit::Index) < 0.06);
//! println!("index scales {:?}, segments {:?} mm", index.scales, index.segment_lengths_mm);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! [`HandModel::segment_lengths_mm`]: handpose_kinematics::HandModel::segment_lengths_mm
//! [`IkMode::Exact`]: handpose_kinematics::IkMode::Exact
//! [`IkMode::Paper`]: handpose_kinematics::IkMode::Paper
#![deny(missing_docs)]

mod calibrate;
mod cost;
mod error;
mod frames;
mod palm;
mod params;

pub use calibrate::{
    Calibration, DigitCalibration, MarkerResidual, Verdict, calibrate, calibration_error,
};
pub use cost::{CostTerms, DigitProblem, digit_cost};
pub use error::CalibrationError;
pub use palm::{
    CentreFit, CentreShape, MAX_CENTRE_RMS_MM, MIN_ARC_DEG, MIN_PLACEMENT_FRAMES, MIN_SPREAD_MM,
    PalmPlacement,
};
pub use params::{CalibrationParams, CostWeights, default_ga, default_refine};
