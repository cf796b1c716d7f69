//! handpose: hand posture from optical motion-capture markers, after C.-C. Lien's scalable
//! model-based hand posture analysis system.
//!
//! This crate is the facade: each member crate is re-exported as a module, and
//! [`pipeline`] runs the whole analysis in a few calls (it is what the `handpose` command
//! uses). A user who needs only part of it depends on that crate alone, or turns off this
//! crate's default features.
//!
//! | module | crate | what it holds | feature |
//! | --- | --- | --- | --- |
//! | [`kinematics`] | handpose-kinematics | [`HandModel`](kinematics::HandModel), [`MarkerSet`](kinematics::MarkerSet), [`Hand`](kinematics::Hand) (FK, closed-form IK), [`Posture`](kinematics::Posture) and the 27 [`DOF_NAMES`](kinematics::DOF_NAMES) | always |
//! | [`tls`] | handpose-tls | total least squares, the solution-function fits | always |
//! | [`markers`] | handpose-markers | [`MarkerSequence`](markers::MarkerSequence): named samples in mm with explicit gaps | `markers` |
//! | [`genetic`] | handpose-genetic | modGA and pattern-search refinement | `genetic` |
//! | [`synth`] | handpose-synth | synthetic subjects and recordings with ground truth | `synth` |
//! | [`calibration`] | handpose-calibration | per-digit scale calibration (paper §3) | `calibration` |
//! | [`tracking`] | handpose-tracking | the streaming [`Tracker`](tracking::Tracker) (paper §4) | `tracking` |
//! | [`evaluate`] | handpose-evaluate | injected gaps with known truth: identification, gap error, baselines (`handpose evaluate`) | `evaluate` |
//! | [`io`] | handpose-io | C3D, Qualisys TSV, TRC, CSV; result tables; model JSON and RON, marker-set files; BVH | `io` |
//! | [`plot`] | handpose-plot | fit-error, calibration and posture pictures (PNG, SVG) | `plot` |
//! | [`pipeline`] | this crate | load → calibrate → track → write every output | `pipeline` |
//!
//! Every feature is on by default. Units are millimetres and radians inside, degrees in
//! the user-facing tables.
//!
//! # Example
//!
//! Synthesise a subject and a short grasping sequence, calibrate the hand model's scales on
//! it, track it and check the paper's fit error `e(j) = Σ d_i / Σ L_i`:
//!
//! ```
//! use handpose::kinematics::{HandModel, MarkerSet, Side};
//! use handpose::pipeline::{self, TrackOptions};
//! use handpose::synth::{DEFAULT_SCALE_RANGE, Motion, SynthParams, generate, random_scales, subject};
//!
//! let truth = subject(&HandModel::average(Side::Right), &random_scales(3, DEFAULT_SCALE_RANGE))?;
//! let set = MarkerSet::builtin("glove13")?;
//! let params = SynthParams { seed: 3, frames: 120, rate_hz: 30.0, motion: Motion::Grasp,
//!                            occlusions: 2, ..SynthParams::default() };
//! let rec = generate(&truth, &set, &params)?;
//!
//! let cal = pipeline::calibrate(&rec.labeled, &set, Side::Right, 0)?;
//! let tracked = pipeline::track(&rec.labeled, &cal.model, &cal.markerset,
//!                               &TrackOptions::default(), &mut |_| {})?;
//! let report = pipeline::report(&tracked, &rec.labeled);
//! assert_eq!(report.frames, 120);
//! assert!(report.fit_error.mean < 0.05, "fit error {}", report.fit_error.mean);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! # References
//!
//! C.-C. Lien, "A scalable model-based hand posture analysis system", Machine Vision and
//! Applications (2005). The command line and its files: `docs/cli.md`; the model:
//! `docs/model.md`; the crates and their boundaries: `docs/architecture.md`.
#![deny(missing_docs)]

pub use handpose_kinematics as kinematics;
pub use handpose_tls as tls;

#[cfg(feature = "calibration")]
pub use handpose_calibration as calibration;
#[cfg(feature = "evaluate")]
pub use handpose_evaluate as evaluate;
#[cfg(feature = "fill")]
pub use handpose_fill as fill;
#[cfg(feature = "genetic")]
pub use handpose_genetic as genetic;
#[cfg(feature = "io")]
pub use handpose_io as io;
#[cfg(feature = "markers")]
pub use handpose_markers as markers;
#[cfg(feature = "plot")]
pub use handpose_plot as plot;
#[cfg(feature = "synth")]
pub use handpose_synth as synth;
#[cfg(feature = "tracking")]
pub use handpose_tracking as tracking;

#[cfg(feature = "pipeline")]
pub mod pipeline;
