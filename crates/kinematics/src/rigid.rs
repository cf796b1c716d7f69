//! Closed-form rigid fits of the palm frame to observed palm markers (Kabsch / Horn by SVD),
//! and the two-marker construction of the paper's 7-marker set.

use glam::{DMat3, DQuat, DVec3};
use handpose_tls::nalgebra::{Matrix3, Vector3};

use crate::KinematicsError;
use crate::posture::WristPose;

/// A rigid fit: the pose and its RMS residual over the points used.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidFit {
    /// Pose mapping the model points onto the observed ones: `world ≈ translation + rotation · model`.
    pub pose: WristPose,
    /// RMS distance between the mapped model points and the observed points, mm.
    pub rms_mm: f64,
}

fn to_na(v: DVec3) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

/// Least-squares rigid motion (rotation and translation, no scaling, no reflection) mapping
/// `model[i]` onto `world[i]` (Kabsch 1976; Horn 1987), optionally weighted. Needs three or
/// more points that are not collinear.
pub fn fit_rigid(
    model: &[DVec3],
    world: &[DVec3],
    weights: Option<&[f64]>,
) -> Result<RigidFit, KinematicsError> {
    let n = model.len();
    if n != world.len() || weights.is_some_and(|w| w.len() != n) {
        return Err(KinematicsError::RigidFit(
            "model, world and weight counts differ".into(),
        ));
    }
    if n < 3 {
        return Err(KinematicsError::RigidFit(format!(
            "needs at least 3 points, got {n}"
        )));
    }
    let w = |i: usize| weights.map_or(1.0, |w| w[i]);
    let mut wsum = 0.0;
    for i in 0..n {
        if !(model[i].is_finite() && world[i].is_finite() && w(i).is_finite() && w(i) >= 0.0) {
            return Err(KinematicsError::RigidFit(format!(
                "point {i} or its weight is not finite"
            )));
        }
        wsum += w(i);
    }
    if wsum <= 0.0 {
        return Err(KinematicsError::RigidFit("weights sum to zero".into()));
    }
    let cm = (0..n).map(|i| model[i] * w(i)).sum::<DVec3>() / wsum;
    let cw = (0..n).map(|i| world[i] * w(i)).sum::<DVec3>() / wsum;
    let mut h = Matrix3::<f64>::zeros();
    for i in 0..n {
        h += to_na(model[i] - cm) * to_na(world[i] - cw).transpose() * w(i);
    }
    let svd = h.svd(true, true);
    let (Some(u), Some(vt)) = (svd.u, svd.v_t) else {
        return Err(KinematicsError::RigidFit("SVD failed".into()));
    };
    let s = svd.singular_values;
    // Collinear (or coincident) points leave the rotation about their line undetermined.
    let mut sv = [s[0], s[1], s[2]];
    sv.sort_by(|a, b| b.total_cmp(a));
    if sv[0].is_nan() || sv[0] <= 0.0 || sv[1] <= 1e-9 * sv[0] {
        return Err(KinematicsError::RigidFit(
            "points are collinear or coincident".into(),
        ));
    }
    let v = vt.transpose();
    let mut d = Matrix3::<f64>::identity();
    if (v * u.transpose()).determinant() < 0.0 {
        d[(2, 2)] = -1.0;
    }
    let r = v * d * u.transpose();
    let m = DMat3::from_cols(
        DVec3::new(r[(0, 0)], r[(1, 0)], r[(2, 0)]),
        DVec3::new(r[(0, 1)], r[(1, 1)], r[(2, 1)]),
        DVec3::new(r[(0, 2)], r[(1, 2)], r[(2, 2)]),
    );
    let rotation = DQuat::from_mat3(&m).normalize();
    let translation = cw - rotation * cm;
    let pose = WristPose {
        translation,
        rotation,
    };
    let ss: f64 = (0..n)
        .map(|i| w(i) * (pose.to_world(model[i]) - world[i]).length_squared())
        .sum();
    Ok(RigidFit {
        pose,
        rms_mm: (ss / wsum).sqrt(),
    })
}

/// [`fit_rigid`] (unweighted) by Newton's method on the rotation from a start `near` the
/// answer (a tracker's predicted wrist rotation), without an SVD: the rotation maximising
/// `tr(Rᵀ A)`, `A = Σ (world_i − c_w)(model_i − c_m)ᵀ`, is approached by
/// `R ← R exp([ω]×)` with `ω = (tr M · I − sym M)⁻¹ vex(M − Mᵀ)`, `M = Rᵀ A` (quadratic
/// convergence; two to four steps from a rotation within a few degrees), and accepted once
/// a step is below 1e-10 rad with `tr M · I − sym M` positive definite (a maximum, which on
/// SO(3) is the global one: every other critical point of `tr(Rᵀ A)` is a saddle or a
/// minimum). The same answer as [`fit_rigid`] to round-off (the rotations agree to about
/// 1e-15 rad); the centroids and the translation are computed as there. Wherever that is
/// not sure — too few or non-finite points, a covariance near rank 1 (positive definiteness
/// with a margin of 1e-6 of the trace), no convergence in eight steps — it is
/// [`fit_rigid`] itself.
///
/// # Errors
/// As [`fit_rigid`].
pub fn fit_rigid_near(
    model: &[DVec3],
    world: &[DVec3],
    near: DQuat,
) -> Result<RigidFit, KinematicsError> {
    let n = model.len();
    let usable = n == world.len()
        && n >= 3
        && near.is_finite()
        && model.iter().chain(world).all(|p| p.is_finite());
    if !usable {
        return fit_rigid(model, world, None);
    }
    let wsum = n as f64;
    let cm = model.iter().copied().sum::<DVec3>() / wsum;
    let cw = world.iter().copied().sum::<DVec3>() / wsum;
    // A = Σ (w − c_w)(m − c_m)ᵀ, by columns.
    let mut a = DMat3::ZERO;
    for (m, w) in model.iter().zip(world) {
        let (m, w) = (*m - cm, *w - cw);
        a.x_axis += w * m.x;
        a.y_axis += w * m.y;
        a.z_axis += w * m.z;
    }
    let Some(rotation) = newton_rotation(&a, near.normalize()) else {
        return fit_rigid(model, world, None);
    };
    // The sign convention of `fit_rigid`'s quaternion (from its rotation matrix).
    let rotation = DQuat::from_mat3(&DMat3::from_quat(rotation)).normalize();
    let translation = cw - rotation * cm;
    let pose = WristPose {
        translation,
        rotation,
    };
    let ss: f64 = (0..n)
        .map(|i| (pose.to_world(model[i]) - world[i]).length_squared())
        .sum();
    Ok(RigidFit {
        pose,
        rms_mm: (ss / wsum).sqrt(),
    })
}

/// The rotation maximising `tr(Rᵀ a)` by Newton steps from `q` ([`fit_rigid_near`]);
/// `None` where the answer is not sure.
fn newton_rotation(a: &DMat3, mut q: DQuat) -> Option<DQuat> {
    for _ in 0..8 {
        let m = DMat3::from_quat(q).transpose() * *a;
        let (c0, c1, c2) = (m.x_axis, m.y_axis, m.z_axis);
        // m_ij = column j, row i.
        let tr = c0.x + c1.y + c2.z;
        // g = vex(M − Mᵀ) = (m32 − m23, m13 − m31, m21 − m12).
        let g = DVec3::new(c1.z - c2.y, c2.x - c0.z, c0.y - c1.x);
        // H = tr·I − sym(M).
        let h01 = -0.5 * (c1.x + c0.y);
        let h02 = -0.5 * (c2.x + c0.z);
        let h12 = -0.5 * (c2.y + c1.z);
        let h = DMat3::from_cols(
            DVec3::new(tr - c0.x, h01, h02),
            DVec3::new(h01, tr - c1.y, h12),
            DVec3::new(h02, h12, tr - c2.z),
        );
        // Positive definite with a margin (leading minors), else not a clear maximum.
        let margin = 1e-6 * tr.abs();
        let d1 = h.x_axis.x;
        let d2 = d1 * h.y_axis.y - h01 * h01;
        let d3 = h.determinant();
        if !(tr > 0.0 && d1 > margin && d2 > margin * d1 && d3 > margin * d2) {
            return None;
        }
        let w = h.inverse() * g;
        if !w.is_finite() {
            return None;
        }
        // R exp([ω]×), to first order in the quaternion (renormalised).
        q = (q * DQuat::from_xyzw(0.5 * w.x, 0.5 * w.y, 0.5 * w.z, 1.0)).normalize();
        if w.length_squared() < 1e-20 {
            return Some(q);
        }
    }
    None
}

/// The palm frame from two palm markers and a third point known to lie in a model plane:
/// the paper's 7-marker set, whose fit uses the middle fingertip (its abduction is near
/// zero, so the tip lies in the palm's mid-sagittal plane `normal · p = offset`).
///
/// `model_a`, `model_b` are the palm markers in the palm frame, `plane_normal` the unit
/// normal of the model plane containing both markers and the third point; `world_a`,
/// `world_b`, `world_c` the observations. `reference` resolves the sign of the plane
/// normal (the previous frame's rotation); without it the third point is assumed to lie on
/// the palmar side of the line through the markers, as a fingertip does.
pub fn fit_two_markers_and_plane(
    model_a: DVec3,
    model_b: DVec3,
    plane_normal: DVec3,
    world: [DVec3; 3],
    reference: Option<DQuat>,
) -> Result<WristPose, KinematicsError> {
    let [wa, wb, wc] = world;
    if !(model_a.is_finite()
        && model_b.is_finite()
        && plane_normal.is_finite()
        && wa.is_finite()
        && wb.is_finite()
        && wc.is_finite())
    {
        return Err(KinematicsError::RigidFit("a point is not finite".into()));
    }
    let ab = model_b - model_a;
    let wab = wb - wa;
    if ab.length() < 1e-9 || wab.length() < 1e-9 {
        return Err(KinematicsError::RigidFit(
            "the two palm markers coincide".into(),
        ));
    }
    let mut wn = wab.cross(wc - wa);
    if wn.length() < 1e-9 * wab.length() * (wc - wa).length().max(1e-300) {
        return Err(KinematicsError::RigidFit(
            "the third point lies on the marker line".into(),
        ));
    }
    wn = wn.normalize();
    // Model frame: e1 along the markers, e2 = plane normal (made orthogonal), e3 = e1 × e2.
    let e1 = ab.normalize();
    let n = plane_normal - e1 * plane_normal.dot(e1);
    if n.length() < 1e-9 {
        return Err(KinematicsError::RigidFit(
            "plane normal is parallel to the marker line".into(),
        ));
    }
    let e2 = n.normalize();
    let f1 = wab.normalize();
    let f2_candidates = [wn, -wn];
    let make = |f2: DVec3| {
        let f2 = (f2 - f1 * f2.dot(f1)).normalize();
        let m = DMat3::from_cols(e1, e2, e1.cross(e2));
        let w = DMat3::from_cols(f1, f2, f1.cross(f2));
        let rot = DQuat::from_mat3(&(w * m.transpose())).normalize();
        WristPose {
            translation: wa - rot * model_a,
            rotation: rot,
        }
    };
    let pick = match reference {
        Some(q) => {
            let a = make(f2_candidates[0]);
            let b = make(f2_candidates[1]);
            if a.rotation.dot(q).abs() >= b.rotation.dot(q).abs() {
                a
            } else {
                b
            }
        }
        None => {
            // The third point lies palmar (-z side) of the marker line in the palm frame.
            let a = make(f2_candidates[0]);
            let c = a.to_palm(wc) - model_a;
            let side = c - e1 * c.dot(e1);
            if side.z <= 0.0 {
                a
            } else {
                make(f2_candidates[1])
            }
        }
    };
    Ok(pick)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn newton_kabsch_is_the_svd_kabsch(
            axis in prop::array::uniform3(-1.0f64..1.0), angle in -3.0f64..3.0,
            off in prop::array::uniform3(-0.2f64..0.2),
            t in prop::array::uniform3(-500.0f64..500.0),
            pts in prop::collection::vec(prop::array::uniform3(-60.0f64..60.0), 3..7),
            noise in prop::collection::vec(prop::array::uniform3(-3.0f64..3.0), 7),
        ) {
            let model: Vec<DVec3> = pts.iter().map(|p| DVec3::from_array(*p)).collect();
            let a = DVec3::from_array(axis);
            prop_assume!(a.length() > 1e-3);
            let rot = DQuat::from_axis_angle(a.normalize(), angle);
            let truth = WristPose { translation: DVec3::from_array(t), rotation: rot };
            let world: Vec<DVec3> = model
                .iter()
                .zip(&noise)
                .map(|(&p, e)| truth.to_world(p) + DVec3::from_array(*e))
                .collect();
            let near = DQuat::from_scaled_axis(DVec3::from_array(off)) * rot;
            match (fit_rigid(&model, &world, None), fit_rigid_near(&model, &world, near)) {
                (Ok(svd), Ok(newton)) => {
                    // The angle between them (2 |vector part| of the relative rotation: acos
                    // of the dot product cannot resolve below 1e-8).
                    let d = 2.0 * (svd.pose.rotation.inverse() * newton.pose.rotation).xyz().length();
                    prop_assert!(d < 1e-9, "{d}");
                    prop_assert!((svd.pose.translation - newton.pose.translation).length() < 1e-9);
                    prop_assert!((svd.rms_mm - newton.rms_mm).abs() < 1e-9);
                    // The same quaternion, not its negative.
                    prop_assert!(svd.pose.rotation.dot(newton.pose.rotation) > 0.0);
                }
                (Err(_), Err(_)) => {}
                (svd, newton) => prop_assert!(false, "{svd:?} {newton:?}"),
            }
        }
    }

    proptest! {
        #[test]
        fn kabsch_recovers_a_rigid_motion(
            axis in prop::array::uniform3(-1.0f64..1.0), angle in -3.0f64..3.0,
            t in prop::array::uniform3(-500.0f64..500.0),
            pts in prop::collection::vec(prop::array::uniform3(-60.0f64..60.0), 3..8),
        ) {
            let model: Vec<DVec3> = pts.iter().map(|p| DVec3::from_array(*p)).collect();
            let a = DVec3::from_array(axis);
            prop_assume!(a.length() > 1e-3);
            let truth = WristPose { translation: DVec3::from_array(t), rotation: DQuat::from_axis_angle(a.normalize(), angle) };
            let world: Vec<DVec3> = model.iter().map(|&p| truth.to_world(p)).collect();
            match fit_rigid(&model, &world, None) {
                Ok(fit) => {
                    prop_assert!(fit.rms_mm < 1e-6);
                    for (m, w) in model.iter().zip(&world) {
                        prop_assert!((fit.pose.to_world(*m) - *w).length() < 1e-6);
                    }
                }
                Err(_) => {
                    // only for (nearly) collinear random points
                    let d1 = model[1] - model[0];
                    let worst = model.iter().map(|p| (*p - model[0]).cross(d1).length()).fold(0.0, f64::max);
                    prop_assert!(worst < 1e-3 * d1.length_squared().max(1.0) || d1.length() < 1e-6);
                }
            }
        }
    }

    #[test]
    fn two_markers_and_plane_recovers_the_frame() {
        let truth = WristPose {
            translation: DVec3::new(10.0, 20.0, 400.0),
            rotation: DQuat::from_euler(glam::EulerRot::XYZ, 0.4, -0.3, 1.2),
        };
        let a = DVec3::new(0.0, 0.0, 14.0);
        let b = DVec3::new(0.0, 84.0, 14.0);
        let tip = DVec3::new(0.0, 150.0, -40.0);
        let w = [truth.to_world(a), truth.to_world(b), truth.to_world(tip)];
        let fit = fit_two_markers_and_plane(a, b, DVec3::X, w, None).unwrap();
        assert!(fit.rotation.angle_between(truth.rotation) < 1e-9);
        assert!((fit.translation - truth.translation).length() < 1e-9);
        let again = fit_two_markers_and_plane(a, b, DVec3::X, w, Some(truth.rotation)).unwrap();
        assert!(again.rotation.angle_between(truth.rotation) < 1e-9);
    }

    #[test]
    fn degenerate_inputs_are_errors() {
        let p = [DVec3::ZERO, DVec3::X, DVec3::X * 2.0];
        assert!(fit_rigid(&p, &p, None).is_err());
        assert!(fit_rigid(&p[..2], &p[..2], None).is_err());
        let q = [DVec3::ZERO, DVec3::Y, DVec3::new(f64::NAN, 0.0, 0.0)];
        assert!(fit_rigid(&q, &q, None).is_err());
        assert!(
            fit_two_markers_and_plane(DVec3::ZERO, DVec3::ZERO, DVec3::X, [DVec3::ZERO; 3], None)
                .is_err()
        );
    }
}
