//! Wrist fitting with two palm markers (the paper's 7-marker set, §4.1): the modGA search
//! of the swing about the palm-marker axis that maximises the alignment of the model with
//! the visible fingertips.
//!
//! Two palm markers fix the translation and two of the three rotational degrees of freedom
//! in closed form: the candidate rotation is `R(φ) = Rot(f, φ) · R0`, where `f` is the
//! observed marker axis and `R0` the rotation closest to a reference (the predicted wrist
//! rotation) that maps the model axis onto `f`; the translation is pinned by the markers'
//! midpoint. The remaining swing `φ ∈ [−π, π]` is what the modGA searches.
//!
//! **Alignment measure** (minimised; the paper maximises its alignment, Lien & Huang 1999):
//!
//! ```text
//! A(φ) = Σ_palm |R m_i + t − w_i|²                        (palm markers, mm²)
//!      + Σ_tips ( residual_d² + (k_d · (abd_d − abd_rest,d))² + w_l · link_d² )
//!      + (k_t · φ)²                                        (temporal prior)
//! ```
//!
//! where, for each visible fingertip `d`, `residual_d` is the distance the digit's inverse
//! kinematics leaves between model and observed tip in the candidate palm frame (out of
//! reach, or outside the joint limits), `abd_d` its abduction, and `link_d` (when one of
//! the digit's other markers is seen too) that marker's distance from where the tip's
//! solution puts it, weighted by `w_l` = [`LINK_WEIGHT`]: the swing trades against the digits' base flexion, which a tip alone
//! cannot tell apart but a tip and a link marker can (measured in docs/results.md, "A hidden
//! back-of-hand marker"). `k_middle` =
//! [`MIDDLE_ABDUCTION_MM`] per radian encodes the paper's assumption that the middle finger's
//! abduction is near zero (the same one that makes [`fit_two_markers_and_plane`] a closed
//! form), `k_other` = [`OTHER_ABDUCTION_MM`] is a weak prior on the other digits, and
//! `k_t` = [`TEMPORAL_MM`] a weak pull toward the prediction (0 on the first frame).
//!
//! [`fit_two_markers_and_plane`]: handpose_kinematics::fit_two_markers_and_plane

use handpose_genetic::{Bounds, GaConfig, RefineParams, minimize, refine};
use handpose_kinematics::glam::{DQuat, DVec3};
use handpose_kinematics::{
    ChainPlace, DigitAngles, Hand, IkMode, WristPose, fit_two_markers_and_plane,
};

/// Weight of the middle finger's abduction in the alignment measure, mm per radian.
pub const MIDDLE_ABDUCTION_MM: f64 = 100.0;
/// Weight of the other digits' abduction (from rest) in the alignment measure, mm per radian.
pub const OTHER_ABDUCTION_MM: f64 = 15.0;
/// Weight of the swing away from the predicted rotation, mm per radian (the paper's
/// two-marker set).
pub const TEMPORAL_MM: f64 = 10.0;
/// Weight of a seen link marker's squared distance from where its digit's tip solution puts
/// it, against the other terms (mm² each): the swing moves a link marker by a few mm where
/// the tip's IK absorbs it, so its evidence must count more than the abduction priors and
/// the pull toward the prediction. Chosen on the `palm_gaps` example's seeds 1–3 (16, 64 and
/// 256 within 5 % of each other, 1 and 4 well above; docs/results.md, "A hidden
/// back-of-hand marker").
pub const LINK_WEIGHT: f64 = 64.0;
/// The same for a set with three or more palm markers of which two are seen: the marker
/// axis of a small rigid cluster leaves the swing poorly determined by the fingertips, so
/// the prediction dominates.
pub const TEMPORAL_PARTIAL_RIGID_MM: f64 = 300.0;

/// The two-marker problem of one frame.
pub(crate) struct TwoMarker<'a> {
    pub hand: &'a Hand,
    pub mode: IkMode,
    /// Palm markers in the (side's) palm frame.
    pub model: [DVec3; 2],
    /// Their observations.
    pub world: [DVec3; 2],
    /// Observed tips in the world, per digit.
    pub tips: [Option<DVec3>; 5],
    /// Per digit with its tip observed, one of its other markers observed: where it sits on
    /// the chain and its world position. The tip's IK then places it, and its distance from
    /// the observation joins the measure: the swing trades against the digits' base flexion,
    /// which a tip alone cannot tell apart, but a tip and a link marker can.
    pub links: [Option<(ChainPlace, DVec3)>; 5],
    /// IK hints (the predicted angles).
    pub hints: [DigitAngles; 5],
    /// Reference rotation (the prediction).
    pub reference: DQuat,
    /// Whether the reference is a real prediction (enables the temporal prior).
    pub has_reference: bool,
    /// Weight of the temporal prior, mm per radian.
    pub temporal_mm: f64,
    /// The plane normal for the closed form (middle tip in the palm-marker plane), if the
    /// marker set and model allow it.
    pub plane_normal: Option<DVec3>,
}

/// Result of the two-marker search.
pub(crate) struct TwoMarkerFit {
    pub pose: WristPose,
    /// Whether the closed form was used as the answer.
    pub closed_form: bool,
}

impl TwoMarker<'_> {
    fn base_rotation(&self) -> Option<(DQuat, DVec3)> {
        let e = self.model[1] - self.model[0];
        let f = self.world[1] - self.world[0];
        if e.length() < 1e-9 || f.length() < 1e-9 {
            return None;
        }
        let e = (self.reference * e).normalize();
        let f = f.normalize();
        let r0 = (DQuat::from_rotation_arc(e, f) * self.reference).normalize();
        Some((r0, f))
    }

    fn pose_at(&self, r0: DQuat, f: DVec3, phi: f64) -> WristPose {
        let rotation = (DQuat::from_axis_angle(f, phi) * r0).normalize();
        let translation =
            0.5 * ((self.world[0] + self.world[1]) - rotation * (self.model[0] + self.model[1]));
        WristPose {
            translation,
            rotation,
        }
    }

    /// The alignment measure at a pose (see the module docs), without the temporal term.
    pub(crate) fn measure(&self, pose: &WristPose) -> f64 {
        let mut s = 0.0;
        for k in 0..2 {
            s += (pose.to_world(self.model[k]) - self.world[k]).length_squared();
        }
        for d in handpose_kinematics::Digit::ALL {
            let Some(t) = self.tips[d.index()] else {
                continue;
            };
            let p = self.hand.world_to_palm(pose, t);
            let polys = Some(self.hand.chain_polys(d));
            let chain = self.hand.chain(d);
            match chain.solve(p, self.mode, polys, Some(&self.hints[d.index()])) {
                Ok(sol) => {
                    let k = if d == handpose_kinematics::Digit::Middle {
                        MIDDLE_ABDUCTION_MM
                    } else {
                        OTHER_ABDUCTION_MM
                    };
                    let da = sol.angles.abd - chain.rest().abd;
                    s += sol.residual_mm * sol.residual_mm + (k * da) * (k * da);
                    if let Some((place, w)) = &self.links[d.index()] {
                        let at = crate::digit::marker(chain, &sol.angles, place);
                        s +=
                            LINK_WEIGHT * (at - self.hand.world_to_palm(pose, *w)).length_squared();
                    }
                }
                Err(_) => return f64::INFINITY,
            }
        }
        s
    }

    fn closed_form(&self, r0: DQuat, f: DVec3) -> Option<f64> {
        let n = self.plane_normal?;
        let tip = self.tips[handpose_kinematics::Digit::Middle.index()]?;
        let reference = self.has_reference.then_some(self.reference);
        let pose = fit_two_markers_and_plane(
            self.model[0],
            self.model[1],
            n,
            [self.world[0], self.world[1], tip],
            reference,
        )
        .ok()?;
        // Its swing relative to r0 about f.
        let q = pose.rotation * r0.inverse();
        let q = if q.w < 0.0 { -q } else { q };
        let v = DVec3::new(q.x, q.y, q.z);
        Some(2.0 * v.dot(f).atan2(q.w))
    }

    /// Searches the swing: closed form only (when `closed_form_only` and it exists), else the
    /// modGA seeded with the closed form and the reference, polished by a pattern search.
    pub(crate) fn solve(&self, ga: &GaConfig, closed_form_only: bool) -> Option<TwoMarkerFit> {
        let (r0, f) = self.base_rotation()?;
        let cf = self.closed_form(r0, f);
        if closed_form_only && let Some(phi) = cf {
            return Some(TwoMarkerFit {
                pose: self.pose_at(r0, f, phi),
                closed_form: true,
            });
        }
        let kt = if self.has_reference {
            self.temporal_mm
        } else {
            0.0
        };
        let objective = |x: &[f64]| {
            let phi = x[0];
            self.measure(&self.pose_at(r0, f, phi)) + (kt * phi) * (kt * phi)
        };
        let pi = std::f64::consts::PI;
        let bounds = Bounds::new(vec![-pi], vec![pi]).ok()?;
        let mut seeds = Vec::with_capacity(2);
        if self.has_reference {
            seeds.push(vec![0.0]);
        }
        if let Some(phi) = cf {
            seeds.push(vec![phi]);
        }
        let result = minimize(objective, &bounds, ga, &seeds).ok()?;
        let polish = RefineParams {
            max_evaluations: 40,
            initial_step: 0.002,
            tolerance: 1e-7,
        };
        let best = match refine(objective, &bounds, &result.best, &polish) {
            Ok(r) if r.best_value <= result.best_value => r.best[0],
            _ => result.best[0],
        };
        Some(TwoMarkerFit {
            pose: self.pose_at(r0, f, best),
            closed_form: false,
        })
    }

    /// The rotation closest to the reference that matches the marker axis (no search).
    pub(crate) fn aligned_reference(&self) -> Option<WristPose> {
        let (r0, f) = self.base_rotation()?;
        Some(self.pose_at(r0, f, 0.0))
    }
}

/// Palm markers closer together than this (mm) are coincident: they cannot orient the hand.
const COINCIDENT_MM: f64 = 1e-3;

/// Why no wrist could be fit to the palm markers seen at `world` in the first frame (the
/// text of [`TrackingError::NoWrist`](crate::TrackingError::NoWrist)): too few, coincident,
/// collinear, or no pose found.
pub(crate) fn no_wrist_why(world: &[DVec3]) -> String {
    let n = world.len();
    if n < 2 {
        return format!("{n} palm marker(s) seen, at least two are needed in the first frame");
    }
    let (mut far, mut a, mut b) = (0.0, 0, 0);
    for i in 0..n {
        for j in i + 1..n {
            let d = (world[i] - world[j]).length();
            if d > far {
                (far, a, b) = (d, i, j);
            }
        }
    }
    if far < COINCIDENT_MM {
        return format!(
            "the {n} palm markers seen are coincident (all within {far:.1e} mm of each other), \
             a degenerate palm that cannot orient the hand"
        );
    }
    let axis = (world[b] - world[a]) / far;
    let off_line = world
        .iter()
        .map(|p| (*p - world[a]).reject_from_normalized(axis).length())
        .fold(0.0, f64::max);
    if n >= 3 && off_line < COINCIDENT_MM {
        return format!(
            "the {n} palm markers seen are collinear (within {off_line:.1e} mm of one line), \
             a degenerate palm, and the two-marker search found no wrist"
        );
    }
    format!("no wrist pose fits the {n} palm markers seen (rigid fit and two-marker search)")
}
