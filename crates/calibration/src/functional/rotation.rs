//! The axes of the chain fit's base and rotation parameters, and the rate at which a point
//! turns with each rotation parameter.

use handpose_kinematics::glam::DVec3;

use super::{ChainFit, FitOptions};

/// The angular rate of the rotation `exp(Σ basis[j] · r[j])` per unit of each `r[j]`: the
/// rotation vector's left Jacobian applied to `basis[j]`.
pub(super) fn rotation_rates(basis: &[DVec3; 3], r: [f64; 3]) -> [DVec3; 3] {
    let v = basis[0] * r[0] + basis[1] * r[1] + basis[2] * r[2];
    let t2 = v.length_squared();
    let (a, b) = if t2 < 1e-8 {
        (0.5 - t2 / 24.0, 1.0 / 6.0 - t2 / 120.0)
    } else {
        let t = t2.sqrt();
        ((1.0 - t.cos()) / t2, (t - t.sin()) / (t2 * t))
    };
    basis.map(|e| e + v.cross(e) * a + v.cross(v.cross(e)) * b)
}

/// A digit's own axes at `init`: its rest direction, flexion axis and their normal.
fn digit_axes(init: &ChainFit) -> [DVec3; 3] {
    let u = init.u0.normalize();
    let a = u.cross(init.n).normalize();
    [u, a, a.cross(u)]
}

/// The axes about which the rotation parameters turn the initial geometry: the coordinate
/// axes, or with [`FitOptions::palm_zero`] the initial digit's rest direction, flexion axis
/// and dorsal normal (the rotation about the flexion axis, the base flexion's zero, held
/// within `chain_fit::PALM_ZERO_SD_DEG` of the initial's).
pub(super) fn rotation_basis(init: &ChainFit, opts: FitOptions) -> [DVec3; 3] {
    if opts.palm_zero {
        digit_axes(init)
    } else {
        [DVec3::X, DVec3::Y, DVec3::Z]
    }
}

/// The axes along which the base's offset parameters move it: for a finger its initial
/// rest direction, flexion axis and their normal (so that the prior can hold the centre's
/// place along the flexion axis, `chain_fit::MCP_AXIS_SD_MM`); for the thumb the coordinate axes.
pub(super) fn base_basis(init: &ChainFit, opts: FitOptions) -> [DVec3; 3] {
    if !opts.thumb_like {
        digit_axes(init)
    } else {
        [DVec3::X, DVec3::Y, DVec3::Z]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use handpose_kinematics::glam::DQuat;

    /// The analytic rotation columns of the normal equations: the rate at which a point
    /// turns with each rotation parameter matches central differences of the rotation.
    #[test]
    fn rotation_rates_match_differences() {
        let basis = [
            DVec3::new(0.6, 0.8, 0.0),
            DVec3::new(-0.8, 0.6, 0.0),
            DVec3::Z,
        ];
        let q = DVec3::new(12.0, -30.0, 7.5);
        for r in [[0.0, 0.0, 0.0], [0.1, -0.2, 0.05], [1e-5, 2e-5, -1e-5]] {
            let rot = |r: [f64; 3]| {
                DQuat::from_scaled_axis(basis[0] * r[0] + basis[1] * r[1] + basis[2] * r[2])
            };
            let omega = rotation_rates(&basis, r);
            for j in 0..3 {
                let (mut rp, mut rm) = (r, r);
                rp[j] += 1e-6;
                rm[j] -= 1e-6;
                let fd = (rot(rp) * q - rot(rm) * q) / 2e-6;
                let exact = omega[j].cross(rot(r) * q);
                assert!((fd - exact).length() < 1e-6, "{r:?} {j}: {fd} vs {exact}");
            }
        }
    }
}
