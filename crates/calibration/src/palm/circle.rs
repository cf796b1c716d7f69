//! The link marker's circle in a finger's flexion plane, about its MCP centre.

use handpose_kinematics::glam::DVec3;
use handpose_tls::nalgebra::{DMatrix, DVector};

use super::{MAX_CENTRE_RMS_MM, MIN_ARC_DEG, MIN_PLACEMENT_FRAMES, MIN_SPREAD_MM};
use crate::functional;

/// Least-squares solution of `A x = b` by SVD (`None` when it is not finite).
fn lsq(a: DMatrix<f64>, b: DVector<f64>) -> Option<DVector<f64>> {
    let svd = a.svd(true, true);
    let x = svd.solve(&b, 1e-12).ok()?;
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// The circle of the link marker's positions `q` in the flexion plane (normal `w` through
/// `mean`, the principal plane of the digit's tip and link marker paths): a circle is a
/// plane section of the marker's sphere about the MCP centre, and the plane through the
/// digit's markers contains that centre. Returns (centre, radius, RMS, arc in degrees);
/// `Err(reason)` when rejected.
pub(crate) fn plane_circle(
    q: &[DVec3],
    w: DVec3,
    mean: DVec3,
) -> Result<(DVec3, f64, f64, f64), String> {
    let m = q.len();
    if m < MIN_PLACEMENT_FRAMES {
        return Err(format!(
            "only {m} frame(s) with the marker and the palm shape (need {MIN_PLACEMENT_FRAMES})"
        ));
    }
    let (_, sd, _) = functional::pca(q);
    if sd[0].is_nan() || sd[0] < MIN_SPREAD_MM {
        return Err(format!(
            "moves too little about the palm: spread {:.2} mm (need {MIN_SPREAD_MM} mm)",
            sd[0]
        ));
    }
    let e0 = w.any_orthonormal_vector();
    let e1 = w.cross(e0);
    let mut a = DMatrix::<f64>::zeros(m, 3);
    let mut b = DVector::<f64>::zeros(m);
    for (k, p) in q.iter().enumerate() {
        let d = *p - mean;
        let (x, y) = (d.dot(e0), d.dot(e1));
        a[(k, 0)] = 2.0 * x;
        a[(k, 1)] = 2.0 * y;
        a[(k, 2)] = 1.0;
        b[k] = x * x + y * y;
    }
    let x = lsq(a, b).ok_or("circle fit failed")?;
    let centre = mean + e0 * x[0] + e1 * x[1];
    let flat = |p: DVec3| {
        let d = p - centre;
        d - w * d.dot(w)
    };
    let radius = q.iter().map(|p| flat(*p).length()).sum::<f64>() / m as f64;
    let rms = (q
        .iter()
        .map(|p| (flat(*p).length() - radius).powi(2))
        .sum::<f64>()
        / m as f64)
        .sqrt();
    let dir = q
        .iter()
        .map(|p| flat(*p).normalize_or_zero())
        .sum::<DVec3>()
        .normalize_or_zero();
    let arc = 2.0
        * q.iter()
            .map(|p| {
                flat(*p)
                    .normalize_or_zero()
                    .dot(dir)
                    .clamp(-1.0, 1.0)
                    .acos()
            })
            .fold(0.0, f64::max)
            .to_degrees();
    if !(centre.is_finite() && radius.is_finite()) {
        return Err("the centre fit is not finite".into());
    }
    if rms > MAX_CENTRE_RMS_MM {
        return Err(format!(
            "does not move about a fixed point: RMS {rms:.2} mm from the fitted circle (limit {MAX_CENTRE_RMS_MM} mm)"
        ));
    }
    if arc < MIN_ARC_DEG {
        return Err(format!(
            "sweeps only {arc:.1}° about the found centre (need {MIN_ARC_DEG}°)"
        ));
    }
    Ok((centre, radius, rms, arc))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn circle_centres_are_found_in_the_flexion_plane() {
        let c = DVec3::new(3.0, -40.0, 12.0);
        // A 90° arc of radius 28 in the plane x = 3.
        let arc: Vec<DVec3> = (0..40)
            .map(|i| {
                let a = (i as f64 / 39.0) * 90f64.to_radians();
                c + DVec3::new(0.0, 28.0 * a.cos(), -28.0 * a.sin())
            })
            .collect();
        let (got, r, rms, deg) = plane_circle(&arc, DVec3::X, c + DVec3::Y * 5.0).unwrap();
        assert!((got - c).length() < 1e-9 && (r - 28.0).abs() < 1e-9 && rms < 1e-9);
        assert!((deg - 90.0).abs() < 1e-6, "{deg}");
        // Too little motion; too short an arc.
        let still = vec![c; 20];
        let e = plane_circle(&still, DVec3::X, c).unwrap_err();
        assert!(e.contains("too little"), "{e}");
        let short: Vec<DVec3> = (0..40)
            .map(|i| {
                let a = (i as f64 / 39.0) * 15f64.to_radians();
                c + DVec3::new(0.0, 200.0 * a.cos(), -200.0 * a.sin())
            })
            .collect();
        let e = plane_circle(&short, DVec3::X, c).unwrap_err();
        assert!(e.contains("sweeps only"), "{e}");
    }
}
