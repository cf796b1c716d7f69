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
//! Without a functional geometry (below), [`calibrate`] minimises each digit's measure over the box `[0.6, 1.4]²`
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
//! # Beyond the paper: functional placement and geometry
//!
//! A real recording gives no anatomical frame, and a subject's hand in a glove differs from
//! the average model in more than two scales per digit (measured on the Qualisys recording
//! of `../shared/data/hand_embodiment`: with the average geometry and the best two scales
//! per digit the markers stay 36–57 mm off). With [`CalibrationParams::place_palm`] and a
//! set with three or more rigid palm markers and a link marker on at least three fingers
//! (glove13), [`calibrate`] therefore fits each digit's geometry functionally:
//!
//! 1. **Technical frame**: the palm markers' mean shape (generalised Procrustes), then a
//!    Kabsch fit per frame; every digit marker is expressed in it (mirrored for a left
//!    hand, so that the fits see a right hand).
//! 2. **Flexion plane and MCP centre** per finger: the principal plane of the tip and link
//!    marker paths (its normal is the flexion axis), and in it the circle of the link
//!    marker (a plane section of the marker's sphere about the MCP; the plane through the
//!    digit's markers contains the centre, which pins the centre along the circle's axis).
//!    Fits that move less than [`MIN_SPREAD_MM`], sweep less than [`MIN_ARC_DEG`] or leave
//!    the circle by more than [`MAX_CENTRE_RMS_MM`] are rejected, with the reason, in
//!    [`PalmPlacement::rejected`]. The sense of flexion comes from the tip lying palmar of
//!    the link marker's ray; the most extended frames give the rest direction (the link
//!    direction at zero flexion, the marker's dorsal angle taken off) and the dorsal normal.
//! 3. **What the markers determine** (issue #10; measured on the real recording and on
//!    synthetic gloves): the tip-to-link-marker distance is observed to about 1 %, the MCP
//!    centre's position along the finger only to several millimetres (a marker that does
//!    not move on an exact circle, millimetre steps when the camera set changes), and the
//!    split of the chain's length between its links and the middle joint's angle not at all
//!    when the middle joint barely moves. So each finger's **phalanges** are scaled together
//!    (the average hand's proportions) to the observed tip-to-link-marker distance (the open
//!    hand's, as the straight digit, when the middle joint barely moves; the chain's reach
//!    otherwise — see docs/model.md, "Zero posture"), with the link marker at the set's place
//!    on its link; their standard error is the spread of that estimate over [`BLOCKS`]
//!    contiguous blocks of the frames, and they are combined with the prior (the hand's
//!    scale, sd [`PRIOR_DIGIT_SD`] per digit) by precision. They are **determined** when
//!    twice the standard error is at most [`LENGTH_TOLERANCE`] (2 %).
//! 4. **Chain fit** per digit, with those lengths fixed: a bundle adjustment of the MCP
//!    centre, rest direction and dorsal normal (a rotation) and the link marker's place
//!    along its link (±0.5 mm about the set's), together with every used frame's three
//!    angles (abduction, base and middle flexion; the last joint coupled) on the residuals
//!    of the tip and link markers (Levenberg–Marquardt, the frames' angles eliminated by the
//!    Schur complement, a Huber weight per frame, the joint limits as a stiff penalty, at
//!    most 600 evenly spaced frames), started from the link marker's circle and from
//!    centres at 24, 36 and 48 mm along its mean radius (the best start on 150 frames wins).
//! 5. **Palm frame**: the hand's scale `h` is the fingers' phalanx scales pooled by their
//!    precisions; the average hand's MCP centres scaled by `h` are fit rigidly onto the
//!    fitted ones, which places the anatomical palm frame (origin at the wrist, +y toward
//!    the middle MCP, +z dorsal). The wrist is not observed: the wrist–MCP segments are the
//!    average hand's at scale `h`, reported **from prior**. The palm markers are re-placed
//!    in this frame ([`Calibration::markerset`]).
//! 6. **Thumb**: the average thumb placed at scale `h` starts the same chain fit; its
//!    metacarpal lies below its markers (the link marker is on the proximal phalanx) and
//!    stays at scale `h` (from prior); its phalanges scale together, free, with the same
//!    block standard error and combination with the prior.
//! 7. **Model**: each fitted digit's geometry is written into [`Calibration::model`]
//!    (`base_mm`, `rest_direction`, `dorsal_normal`, `links_mm`, `tip_marker`) with
//!    scales relative to the average hand — finger: `s1 = |base| / |average base|` (the
//!    wrist–MCP distance), `s2` = the phalanges' summed length over the average's; thumb:
//!    `s1` the metacarpal, `s2` the phalanges — so that `segment_lengths_mm` gives the
//!    fitted lengths; the link markers' offsets go into [`Calibration::markerset`]. The
//!    fit is reported in [`PalmPlacement::geometry`], the per-segment verdicts in
//!    [`DigitCalibration::segments`].
//!
//! Repeatability on the real recording (`examples/windows.rs`, `tests/repeatability.rs`):
//! four disjoint 15 s windows agree within 1.0–2.8 % on segment 2 (before: 5–24 %, the
//! thumb 12 %) and within 1.1–3.6 % on segment 1 (before: up to 41 % for the thumb).
//! On synthetic subjects drawn like real people (`examples/synthetic_subjects.rs`) segment 2
//! is within 0.4 % for every digit.
//!
//! A functionally fit digit's scales are those of its geometry: the modGA search is not run
//! for it (it would only move the base joint along the ray from the wrist); the measure is
//! evaluated there for the verdict, whose flatness check then asks only that the measure
//! change at the neighbouring scales. Digits whose fit fails keep the average geometry and
//! the search as before. dorsum3-tips has no link markers, so nothing is placed.
//!
//! [`Calibration::marker_residuals`] fits each digit's posture to all its seen markers
//! (least squares from the tip's inverse kinematics, as a tracker fitting every marker
//! does; from the previous frame's posture when the tip is hidden), so every observed
//! frame of every marker counts. A tracker that builds its `Hand` from
//! [`Calibration::model`] and [`Calibration::markerset`] uses the fitted geometry; it
//! should fit each digit to all its markers too: from the tip alone (closed-form IK) the
//! link markers of the real recording stay 1.7–3.1 mm off on average.
//!
//! Measured on the real recording (`examples/real_recording.rs`, `tests/real_recording.rs`;
//! mean / max residual per marker, mm): the full 6000 frames 0.05–0.07 / ≤ 0.7 for the palm
//! markers, tips 0.51–1.26 / 2.8–13.0, link markers 0.93–1.85 / 5.5–13.1 (worst mean: the
//! ring's link marker; before issue #10's fixed phalanx lengths 0.71–1.46). About 1.4 s on
//! the loaded 2-core machine.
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
//! | glove13, palm placed | 0.023 / 0.038 | 0.026 / 0.042 | 0.022 / 0.057 | 0.023 / 0.048 | 0.028 / 0.049 |
//!
//! With tips only the error is that of the ratio prior (the subjects' `s2/s1` varies by about
//! 3.5 %); on noise-free lien7 data it stays at that level. With glove13's phalanx markers
//! and a known palm placement, noise-free data give the scales to better than 1e-3. The
//! functional placement costs accuracy on these synthetic data (0.5 mm noise on 100 frames
//! leaves a short arc's centre uncertain by a few millimetres, and `s1` is measured from an
//! origin placed by one common scale), but a real recording has no other placement, and
//! noise-free synthetic data give the fingers' segments to 0.3 %.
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
//! use handpose_calibration::{CalibrationParams, calibrate, segment_length_error};
//! use handpose_kinematics::{Digit, HandModel, MarkerSet};
//! use handpose_synth::{SynthParams, generate, random_scales, subject};
//!
//! // A synthetic subject grasping, seen with the paper's seven markers.
//! let average = HandModel::average_right();
//! let truth = subject(&average, &random_scales(3, (0.75, 1.25)))?;
//! let set = MarkerSet::builtin("lien7")?;
//! let rec = generate(&truth, &set, &SynthParams { seed: 3, frames: 50, ..SynthParams::default() })?;
//!
//! let config = CalibrationParams::default().validate()?;
//! let cal = calibrate(&rec.labeled, &average, &set, &config)?;
//! let index = &cal.digits.index;
//! assert!(index.verdict.is_determined());
//! assert!(segment_length_error(&cal.model, &truth, Digit::Index) < 0.06);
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
mod functional;
mod palm;
mod params;

pub use calibrate::{
    Calibration, DigitCalibration, MarkerResidual, SegmentVerdict, UndeterminedReason, Verdict,
    calibrate, segment_length_error,
};
pub use cost::{CostTerms, DigitProblem, digit_cost};
pub use error::CalibrationError;
pub use palm::{BLOCKS, LENGTH_TOLERANCE, PRIOR_DIGIT_SD};
pub use palm::{
    CentreFit, CentreShape, GeometryFit, MAX_CENTRE_RMS_MM, MIN_ARC_DEG, MIN_PLACEMENT_FRAMES,
    MIN_SPREAD_MM, PalmPlacement,
};
pub use params::{CalibrationConfig, CalibrationParams, CostWeights, default_ga, default_refine};
