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
//!   the digit length beyond ±[`CostWeights::length_tolerance`] of the average hand's.
//!
//! The IK is [`IkMode::Exact`] by default: the paper's quadratic solution functions
//! ([`IkMode::Paper`], selectable with [`CalibrationParams::mode`]) are off by up to a few
//! millimetres, more than the residuals the measure must see, and exact mode costs about the
//! same (docs/benchmarks.md, "Calibration").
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
//! the average model in more than two scales per digit (on the real recording, with the
//! average geometry and the best two scales per digit the markers stay centimetres off:
//! docs/results.md, issue 10). With [`CalibrationParams::place_palm`] and a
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
//!    synthetic gloves, docs/results.md, "What each marker set can and cannot determine"):
//!    the tip-to-link-marker distance is observed closely, the MCP centre's position along
//!    the finger only to several millimetres (a marker that does
//!    not move on an exact circle, millimetre steps when the camera set changes), and the
//!    split of the chain's length between its links and the middle joint's angle not at all
//!    when the middle joint barely moves. So each finger's **phalanges** are scaled together
//!    (the average hand's proportions) to the observed tip-to-link-marker distance (the open
//!    hand's, as the straight digit, when the middle joint barely moves; the chain's reach
//!    otherwise — see docs/model.md, "Zero posture"), with the link marker at the set's place
//!    on its link; their standard error is the spread of that estimate over [`BLOCKS`]
//!    contiguous blocks of the frames, and they are combined with the prior (the hand's
//!    scale, sd [`PRIOR_DIGIT_SD`] per digit) by precision. They are **determined** when
//!    twice the standard error is at most [`LENGTH_TOLERANCE`].
//! 4. **Chain fit** per digit, with those lengths fixed: a bundle adjustment of the MCP
//!    centre, rest direction and dorsal normal (a rotation) and the link marker's place
//!    along its link (in a narrow band about the set's), together with every used frame's three
//!    angles (abduction, base and middle flexion; the last joint coupled) on the residuals
//!    of the tip and link markers (Levenberg–Marquardt, the frames' angles eliminated by the
//!    Schur complement, a Huber weight per frame, the joint limits as a stiff penalty, at
//!    most 600 evenly spaced frames), started from the link marker's circle and from
//!    centres at three distances along its mean radius (the best start on a subset of the
//!    frames wins; the `palm` module states the numbers).
//! 5. **Palm frame**: the hand's scale `h` is the fingers' phalanx scales pooled as a
//!    random-effects mean (each weighs 1 / (its standard error² + the prior's digit
//!    sd²)); the average hand's MCP centres scaled by `h` are fit rigidly onto the
//!    fitted ones, which places the anatomical palm frame (origin at the wrist, +y toward
//!    the middle MCP, +z dorsal, on the fingers' own dorsal side). The wrist is not
//!    observed: the wrist–MCP segments are the average hand's at scale `h`, reported
//!    **from prior**. The palm markers are re-placed in this frame
//!    ([`Calibration::markerset`]). Each finger's base-flexion zero is turned into the
//!    palm's plane; its abduction zero is the average hand's where the data show the
//!    layout holds, else the sequence's open hand ([`Calibration::zero`], docs/model.md).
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
//! Repeatability on the real recording (four disjoint windows, `examples/windows.rs`,
//! `tests/repeatability.rs`) and accuracy on synthetic subjects drawn like real people
//! (`examples/synthetic_subjects.rs`) are measured in docs/results.md, "Repeatable
//! calibration and angles users can trust".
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
//! link markers stay farther off.
//!
//! # Measured: where the figures are
//!
//! Every figure of this crate is measured, with the command beside it, in one place:
//!
//! * accuracy `E(i)` of experiment 5a (`examples/experiment_5a.rs`, asserted in
//!   `tests/experiment_5a.rs`) and how the defaults ([`CostWeights::default`],
//!   [`default_ga`], [`default_refine`], [`CalibrationParams::default`]) were chosen:
//!   docs/results.md, "Experiment 5a" and "Architecture (issue 15)";
//! * the real recording's residual per marker (`examples/real_recording.rs`,
//!   `tests/real_recording.rs`) and the repeatability over windows: docs/results.md,
//!   "Repeatable calibration and angles users can trust";
//! * speed (one evaluation of the measure, five digits of a lien7 sequence against the
//!   paper's Pentium II, the real recording; `benches/calibration.rs`): docs/benchmarks.md,
//!   "Calibration".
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
    Calibration, DigitCalibration, MarkerResidual, RangeFit, SegmentVerdict, SlideFit,
    UndeterminedReason, Verdict, WidenedLimit, calibrate, segment_length_error,
};
pub use cost::{CostTerms, DigitProblem, digit_cost};
pub use error::CalibrationError;
pub use palm::{BLOCKS, LENGTH_TOLERANCE, PRIOR_DIGIT_SD};
pub use palm::{
    CentreFit, CentreShape, GeometryFit, MAX_CENTRE_RMS_MM, MIN_ARC_DEG, MIN_PLACEMENT_FRAMES,
    MIN_SPREAD_MM, PalmPlacement, ZeroChoice,
};
pub use params::{CalibrationConfig, CalibrationParams, CostWeights, default_ga, default_refine};
