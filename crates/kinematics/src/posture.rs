//! Postures: the 27 degrees of freedom of the hand.

use glam::{DQuat, DVec3};

use crate::model::Digit;

/// The 27 DOF names, in output order (design brief §2). Translations are mm, angles degrees
/// in user-facing tables; the wrist rotation is a rotation vector (axis × angle).
pub const DOF_NAMES: [&str; 27] = [
    "wrist_tx",
    "wrist_ty",
    "wrist_tz",
    "wrist_rx",
    "wrist_ry",
    "wrist_rz",
    "thumb_cmc_flex",
    "thumb_cmc_abd",
    "thumb_mcp_flex",
    "thumb_mcp_abd",
    "thumb_ip_flex",
    "index_mcp_flex",
    "index_mcp_abd",
    "index_pip_flex",
    "index_dip_flex",
    "middle_mcp_flex",
    "middle_mcp_abd",
    "middle_pip_flex",
    "middle_dip_flex",
    "ring_mcp_flex",
    "ring_mcp_abd",
    "ring_pip_flex",
    "ring_dip_flex",
    "little_mcp_flex",
    "little_mcp_abd",
    "little_pip_flex",
    "little_dip_flex",
];

/// Rigid pose of the palm frame in the world: `world = translation + rotation · palm`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WristPose {
    /// Wrist joint centre in the world, mm.
    pub translation: DVec3,
    /// Orientation of the palm frame.
    pub rotation: DQuat,
}

impl Default for WristPose {
    fn default() -> Self {
        WristPose {
            translation: DVec3::ZERO,
            rotation: DQuat::IDENTITY,
        }
    }
}

impl WristPose {
    /// A palm-frame point in the world.
    #[must_use]
    pub fn to_world(&self, p: DVec3) -> DVec3 {
        self.translation + self.rotation * p
    }
    /// A world point in the palm frame.
    #[must_use]
    pub fn to_palm(&self, p: DVec3) -> DVec3 {
        self.rotation.inverse() * (p - self.translation)
    }
    /// The rotation as a rotation vector (axis × angle, radians).
    #[must_use]
    pub fn rotation_vector(&self) -> DVec3 {
        let q = if self.rotation.w < 0.0 {
            -self.rotation
        } else {
            self.rotation
        };
        q.to_scaled_axis()
    }
    /// A pose from a translation and a rotation vector (radians).
    #[must_use]
    pub fn from_rotation_vector(translation: DVec3, rv: DVec3) -> WristPose {
        WristPose {
            translation,
            rotation: DQuat::from_scaled_axis(rv),
        }
    }
}

/// The joint angles of one digit, radians.
///
/// Fingers: `abd` = MCP abduction, `flex` = [MCP, PIP, DIP]; `mid_abd` is unused (0).
/// Thumb: `abd` = CMC abduction, `flex` = [CMC, MCP, IP], `mid_abd` = MCP abduction.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DigitAngles {
    /// Abduction of the base joint (positive toward the thumb side for a finger).
    pub abd: f64,
    /// Flexion of the three joints from the base outward (positive toward the palm).
    pub flex: [f64; 3],
    /// Thumb MCP abduction (held at its rest value by the inverse kinematics).
    pub mid_abd: f64,
}

impl DigitAngles {
    /// Angles with the last joint coupled to the middle one: `flex[2] = coupling · mid`.
    #[must_use]
    pub fn coupled(abd: f64, base: f64, mid: f64, coupling: f64) -> DigitAngles {
        DigitAngles {
            abd,
            flex: [base, mid, coupling * mid],
            mid_abd: 0.0,
        }
    }
    /// Whether every angle is finite.
    #[must_use]
    pub fn is_finite(&self) -> bool {
        self.abd.is_finite() && self.mid_abd.is_finite() && self.flex.iter().all(|v| v.is_finite())
    }
}

/// A whole-hand posture: the wrist pose and the angles of the five digits.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Posture {
    /// Pose of the palm frame.
    pub wrist: WristPose,
    /// Digit angles in [`Digit::ALL`] order.
    pub digits: [DigitAngles; 5],
}

impl Posture {
    /// The angles of one digit.
    #[must_use]
    pub fn digit(&self, d: Digit) -> &DigitAngles {
        &self.digits[d.index()]
    }

    /// The 27 DOF in [`DOF_NAMES`] order, internal units (mm, radians).
    #[must_use]
    pub fn to_dof(&self) -> [f64; 27] {
        let mut out = [0.0; 27];
        let t = self.wrist.translation;
        let r = self.wrist.rotation_vector();
        out[..6].copy_from_slice(&[t.x, t.y, t.z, r.x, r.y, r.z]);
        let th = &self.digits[0];
        out[6..11].copy_from_slice(&[th.flex[0], th.abd, th.flex[1], th.mid_abd, th.flex[2]]);
        for (i, d) in self.digits[1..].iter().enumerate() {
            let k = 11 + 4 * i;
            out[k..k + 4].copy_from_slice(&[d.flex[0], d.abd, d.flex[1], d.flex[2]]);
        }
        out
    }

    /// The 27 DOF for tables: translations mm, every angle (wrist rotation vector too) in degrees.
    #[must_use]
    pub fn to_dof_degrees(&self) -> [f64; 27] {
        let mut v = self.to_dof();
        for x in &mut v[3..] {
            *x = x.to_degrees();
        }
        v
    }

    /// A posture from the 27 DOF in [`DOF_NAMES`] order, internal units (mm, radians).
    #[must_use]
    pub fn from_dof(v: &[f64; 27]) -> Posture {
        let wrist = WristPose::from_rotation_vector(
            DVec3::new(v[0], v[1], v[2]),
            DVec3::new(v[3], v[4], v[5]),
        );
        let mut digits = [DigitAngles::default(); 5];
        digits[0] = DigitAngles {
            abd: v[7],
            flex: [v[6], v[8], v[10]],
            mid_abd: v[9],
        };
        for i in 0..4 {
            let k = 11 + 4 * i;
            digits[i + 1] = DigitAngles {
                abd: v[k + 1],
                flex: [v[k], v[k + 2], v[k + 3]],
                mid_abd: 0.0,
            };
        }
        Posture { wrist, digits }
    }

    /// A posture from the 27 DOF with angles in degrees (the inverse of [`Posture::to_dof_degrees`]).
    #[must_use]
    pub fn from_dof_degrees(v: &[f64; 27]) -> Posture {
        let mut r = *v;
        for x in &mut r[3..] {
            *x = x.to_radians();
        }
        Posture::from_dof(&r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn names_are_27_and_unique() {
        let mut v = DOF_NAMES.to_vec();
        v.sort();
        v.dedup();
        assert_eq!(v.len(), 27);
    }

    proptest! {
        #[test]
        fn dof_vector_round_trips(v in proptest::array::uniform27(-1.5f64..1.5)) {
            let p = Posture::from_dof(&v);
            let back = p.to_dof();
            for (a, b) in v.iter().zip(back.iter()) {
                prop_assert!((a - b).abs() < 1e-9, "{a} vs {b}");
            }
        }
    }
}
