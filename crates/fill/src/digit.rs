//! Digit frames from the data: a marker on a phalanx turns about the joint at the base of
//! that phalanx, so its path in the back-of-hand frame lies on a sphere about the joint. The
//! sphere is fitted to the whole file ([`Sphere::fit`]); per frame, the phalanx's direction
//! from the joint gives a frame that turns with it ([`Sphere::rotation`]: the least rotation
//! from the marker's mean direction). A hidden tip expressed in the frame of its digit's
//! phalanx marker moves only with the joints beyond that phalanx (the MCP motion removed).

use handpose_kinematics::glam::{DQuat, DVec3};
use nalgebra::{Matrix4, Vector4};

/// A sphere fitted to a marker's back-of-hand-frame path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sphere {
    /// The centre (the joint), hand frame, mm.
    pub center: DVec3,
    /// The radius, mm.
    pub radius: f64,
    /// The root-mean-square distance of the points from the sphere, mm.
    pub rms_mm: f64,
    /// The unit mean direction of the points from the centre.
    pub rest: DVec3,
}

impl Sphere {
    /// The algebraic least-squares sphere through `points` (`|p|² = 2 c·p + k`), `None`
    /// with fewer than 10 points, points that do not span a sphere, or a non-finite fit.
    pub fn fit(points: &[DVec3]) -> Option<Sphere> {
        if points.len() < 10 {
            return None;
        }
        // Centred on the mean for conditioning.
        let mean = points.iter().sum::<DVec3>() / points.len() as f64;
        let mut ata = Matrix4::<f64>::zeros();
        let mut atb = Vector4::<f64>::zeros();
        for p in points {
            let q = *p - mean;
            let a = Vector4::new(2.0 * q.x, 2.0 * q.y, 2.0 * q.z, 1.0);
            ata += a * a.transpose();
            atb += a * q.length_squared();
        }
        let s = ata.cholesky()?.solve(&atb);
        let c = DVec3::new(s[0], s[1], s[2]);
        let r2 = s[3] + c.length_squared();
        if !(r2 > 0.0 && r2.is_finite()) {
            return None;
        }
        let center = c + mean;
        let radius = r2.sqrt();
        let ss: f64 = points
            .iter()
            .map(|p| ((*p - center).length() - radius).powi(2))
            .sum();
        let rest = (points
            .iter()
            .map(|p| (*p - center).normalize_or_zero())
            .sum::<DVec3>())
        .normalize_or_zero();
        if rest == DVec3::ZERO {
            return None;
        }
        Some(Sphere {
            center,
            radius,
            rms_mm: (ss / points.len() as f64).sqrt(),
            rest,
        })
    }

    /// The frame of the phalanx when its marker is at `marker` (hand frame): the least
    /// rotation taking the mean direction to the marker's direction from the centre.
    pub fn rotation(&self, marker: DVec3) -> DQuat {
        let d = (marker - self.center).normalize_or_zero();
        if d == DVec3::ZERO {
            return DQuat::IDENTITY;
        }
        DQuat::from_rotation_arc(self.rest, d)
    }

    /// `p` (hand frame) in the phalanx frame of `marker`.
    pub fn to_local(&self, marker: DVec3, p: DVec3) -> DVec3 {
        self.rotation(marker).inverse() * (p - self.center)
    }

    /// `l` (phalanx frame of `marker`) in the hand frame.
    pub fn to_hand(&self, marker: DVec3, l: DVec3) -> DVec3 {
        self.center + self.rotation(marker) * l
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    #[test]
    fn fits_a_patch_of_a_sphere_and_its_frame_turns_with_the_marker() {
        let center = DVec3::new(10.0, 60.0, -5.0);
        let pts: Vec<DVec3> = (0..200)
            .map(|k| {
                let (a, b) = (k as f64 * 0.013, (k as f64 * 0.071).sin() * 0.3);
                center + 40.0 * DVec3::new(b.sin(), a.cos() * b.cos(), a.sin() * b.cos())
            })
            .collect();
        let s = Sphere::fit(&pts).unwrap();
        assert_abs_diff_eq!(s.radius, 40.0, epsilon = 1e-6);
        assert!((s.center - center).length() < 1e-6 && s.rms_mm < 1e-6);
        // A point fixed to the phalanx keeps its local coordinates as the marker moves.
        let tip = |m: DVec3| s.to_hand(m, DVec3::new(3.0, 25.0, -4.0));
        let (m0, m1) = (pts[10], pts[150]);
        assert_abs_diff_eq!(s.to_local(m1, tip(m1)).y, 25.0, epsilon = 1e-9);
        assert!((tip(m0) - tip(m1)).length() > 1.0);
        assert!(Sphere::fit(&pts[..5]).is_none());
        assert!(Sphere::fit(&[DVec3::ONE; 20]).is_none());
    }
}
