//! How well does handpose fill and label *your* recording? Gaps with known truth are
//! injected into a labeled recording, it is tracked, and what the tracker did is scored
//! beside simple baselines on the same corrupted data (what `handpose evaluate` runs).
//!
//! # The protocol
//!
//! 1. Optionally decimate ([`EvalOptions::decimate`], before anything else: gap lengths are
//!    in frames of the decimated sequence).
//! 2. Inject [`EvalOptions::gaps`] gaps ([`inject_gaps`]) on random digit markers of the
//!    marker set (tips and phalanx markers, or the [`Kinds`] asked for), lengths uniform in
//!    `min_len..=max_len` frames, at random times, only where the marker was observed in every
//!    hidden frame and the frame either side, never two touching gaps on one marker.
//! 3. Track the corrupted data with the given [`TrackerParams`](handpose_tracking::TrackerParams):
//!    labeled, or [`EvalOptions::unlabeled`] (the labels of the first frame only, every later
//!    frame a shuffled anonymous point set, with [`EvalOptions::distractors`] the file's
//!    other markers among them). Track the uncorrupted data the same way.
//! 4. Score ([`score`] functions, usable on their own): identification in the frames after
//!    the first ([`identification`]: correct, wrong, missed, the longest run of a wrong label,
//!    reappearances identified in their first visible frame); the distance of the predicted
//!    hidden markers from the removed truth ([`gap_errors`]: mean, median, p95, per marker kind,
//!    per gap-length bucket); the gapped digit's angle deviation from the uncorrupted run
//!    ([`joint_deviation`]); and the same gap error for the causal [`Baselines`]
//!    (hold and damped velocity in the back-of-hand frame, causal ridge regression, ridge
//!    blended with velocity) and, with [`EvalOptions::offline_baselines`], the two-sided
//!    ones (linear and natural cubic spline in the world, PCHIP in the hand frame, whole-file
//!    ridge + PCHIP).
//!
//! Deterministic: the gaps and the shuffling each come from their own ChaCha8 stream of
//! [`EvalOptions::seed`]; the tracker is deterministic given its own seed.
//!
//! # Example
//!
//! ```
//! use handpose_evaluate::{EvalOptions, evaluate};
//! use handpose_kinematics::{HandModel, MarkerSet, Side};
//! use handpose_synth::{Motion, SynthParams, generate, random_scales, subject, DEFAULT_SCALE_RANGE};
//!
//! let model = subject(&HandModel::average(Side::Right), &random_scales(2, DEFAULT_SCALE_RANGE))?;
//! let set = MarkerSet::builtin("glove13")?;
//! let rec = generate(&model, &set, &SynthParams { frames: 300, rate_hz: 100.0,
//!                    motion: Motion::Grasp, ..SynthParams::default() })?;
//! let eval = evaluate(&rec.labeled, &model, &set, &EvalOptions { gaps: 10, ..EvalOptions::default() })?;
//! assert_eq!(eval.gaps.len(), 10);
//! assert_eq!(eval.identification.wrong, 0);
//! println!("{eval}");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![deny(missing_docs)]

mod baselines;
mod inject;
mod offline;
mod run;
pub mod score;
mod table;
mod track;

pub use baselines::{BaselineParams, Baselines, Causal, Offline, Predictions};
pub use handpose_fill::{FillParams, HandFrames, Method, interp, ridge};
pub use inject::{ATTEMPTS_PER_GAP, FAILED_DRAWS, Gap, apply_gaps, inject_gaps};
pub use offline::{
    CleanTruth, FILL_NAME, OfflineEvaluation, OfflineGap, OfflineMember, OfflineScored,
    TRUTH_STEP_MIN_RATE_HZ, TRUTH_STEP_MM, evaluate_offline, evaluate_offline_tracked,
};
pub use run::{
    EvalError, EvalOptions, Evaluation, GapReport, Kinds, LATE_LISTED, LateReport, Scored,
    WRONG_RUNS_LISTED, WrongRunReport, evaluate, marker_kinds,
};
pub use score::{
    Bucket, DOUBTFUL_BEYOND_RANGE, DOUBTFUL_MIN_FRAMES, GapErrors, Given, Identification,
    MarkerKind, Summary, WrongRun, doubtful_labels, gap_errors, identification, joint_deviation,
    late_reappearances, wrong_runs,
};
