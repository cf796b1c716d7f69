//! The tracker's per-frame input and the stages' working memory (no meaning between
//! frames).

use handpose_kinematics::glam::DVec3;

use crate::digit::Trig;
use crate::fit::{FitScratch, RigidMemo};
use crate::identify::IdentifyScratch;
use crate::jump::Jumps;
use crate::occlusion::JudgeScratch;
use crate::subject::{ENSEMBLE, SubjectCache};
use crate::verify::VerifyScratch;

/// The frame's input in the set's order.
#[derive(Debug, Clone, Default)]
pub(super) struct Input {
    /// Per marker: its observation.
    pub(super) obs: Vec<Option<DVec3>>,
    /// Unlabeled: per marker, the index of its point.
    pub(super) point_of: Vec<Option<usize>>,
    /// Unlabeled: per point, whether a marker took it.
    pub(super) taken: Vec<bool>,
    /// The points of the last frame tracked, if unlabeled, that no marker took (world,
    /// mm): a lost digit's tip does not take a point that was there already.
    pub(super) free_before: Vec<DVec3>,
}

/// Working memory of the stages (no meaning between frames).
#[derive(Debug, Clone, Default)]
pub(crate) struct Scratch {
    pub(super) identify: IdentifyScratch,
    pub(super) verify: VerifyScratch,
    pub(super) fit: FitScratch,
    /// The last rigid wrist fit (shared by the identification's re-fit and the wrist fit).
    pub(super) rigid: RigidMemo,
    /// The observed markers in the right-hand palm frame of the frame's wrist fit.
    pub(super) obs_palm: Vec<Option<DVec3>>,
    /// The frame's jumped digit samples and the digit fit's input ([`hold_jumps`]).
    pub(super) jumps: Jumps,
    /// Every marker of the set at the predicted posture, right-hand palm frame, without
    /// offsets, and per digit the chain's trigonometry there ([`model_markers_at`]).
    pub(super) pred_palm: Vec<DVec3>,
    pub(super) pred_trig: [Option<Trig>; 5],
    /// Every marker of the set at the frame's fitted posture, right-hand palm frame,
    /// without offsets.
    pub(crate) marker_palm: Vec<DVec3>,
    /// Every marker's reported world position (observed or predicted).
    pub(crate) estimated_world: Vec<DVec3>,
    /// Per hidden digit marker: its predicted palm-frame position.
    pub(crate) hidden_palm: Vec<Option<DVec3>>,
    /// Per hidden digit marker: the subject regression's prediction and variance.
    pub(super) subject: Vec<Option<(DVec3, f64)>>,
    pub(super) subject_cache: SubjectCache,
    /// Per marker disappearing in this frame: the subject regression's last-sighting error.
    pub(super) subject_offset: Vec<[Option<DVec3>; ENSEMBLE]>,
    /// The sources' judgements at this frame's reappearances.
    pub(super) judged: Vec<(usize, f64)>,
    pub(super) judge_tmp: JudgeScratch,
}
