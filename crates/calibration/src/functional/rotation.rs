//! The rotation parameters of the chain fit: the rate at which a point turns with each.

use handpose_kinematics::glam::DVec3;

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
