//! Bench-only comparison: the `k` crate's generic Jacobian IK solver (`JacobianIkSolver`)
//! on the same finger chains and targets as handpose's closed-form IK.
//!
//! `k` depends on nalgebra 0.30, so this crate keeps it apart and exchanges plain arrays.
//! The `k` chain has the digit's four joints (abduction, three flexions) without the DIP
//! coupling, which `k` cannot express; only the tip position is constrained.

use handpose_kinematics::{Digit, Hand};
use k::nalgebra as na;
use k::prelude::*;

/// A digit of a [`Hand`] as a `k` serial chain ending at the tip marker.
pub struct KFinger {
    chain: k::SerialChain<f64>,
    solver: k::JacobianIkSolver<f64>,
    start: Vec<f64>,
}

fn v(p: handpose_kinematics::glam::DVec3) -> na::Vector3<f64> {
    na::Vector3::new(p.x, p.y, p.z)
}

impl KFinger {
    /// Builds the chain of `digit` with the solver's tolerance in mm.
    pub fn new(hand: &Hand, digit: Digit, tolerance_mm: f64) -> KFinger {
        let c = hand.chain(digit);
        let [u, w, n] = c.frame();
        let rot = na::Rotation3::from_basis_unchecked(&[v(u), v(w), v(n)]);
        let l = c.links();
        let lim = c.limits();
        let (along, dorsal) = c.tip_offset();
        let joint = |name: &str,
                     axis: na::Unit<na::Vector3<f64>>,
                     t: [f64; 3],
                     r: (f64, f64)|
         -> k::Node<f64> {
            k::NodeBuilder::new()
                .name(name)
                .joint_type(k::JointType::Rotational { axis })
                .translation(na::Translation3::new(t[0], t[1], t[2]))
                .limits(Some(k::joint::Range::new(r.0, r.1)))
                .finalize()
                .into()
        };
        let b = c.base();
        let root: k::Node<f64> = k::NodeBuilder::new()
            .name("base")
            .joint_type(k::JointType::Fixed)
            .translation(na::Translation3::new(b.x, b.y, b.z))
            .rotation(na::UnitQuaternion::from_rotation_matrix(&rot))
            .finalize()
            .into();
        let abd = joint("abd", na::Vector3::z_axis(), [0.0; 3], lim.abd.into());
        let base = joint(
            "base_flex",
            na::Vector3::y_axis(),
            [0.0; 3],
            lim.base.into(),
        );
        let mid = joint(
            "mid_flex",
            na::Vector3::y_axis(),
            [l[0], 0.0, 0.0],
            lim.mid.into(),
        );
        let last = joint(
            "last_flex",
            na::Vector3::y_axis(),
            [l[1], 0.0, 0.0],
            (lim.mid.min * c.coupling(), lim.mid.max * c.coupling()),
        );
        let tip: k::Node<f64> = k::NodeBuilder::new()
            .name("tip")
            .joint_type(k::JointType::Fixed)
            .translation(na::Translation3::new(along, 0.0, dorsal))
            .finalize()
            .into();
        k::connect![root => abd => base => mid => last => tip];
        let chain = k::SerialChain::new_unchecked(k::Chain::from_root(root));
        let rest = c.rest();
        let start = vec![rest.abd, rest.flex[0], rest.flex[1], rest.flex[2]];
        let solver = k::JacobianIkSolver::new(tolerance_mm, 1e9, 0.5, 100);
        KFinger {
            chain,
            solver,
            start,
        }
    }

    /// Solves for a tip target in the right-hand palm frame from the rest posture.
    /// Returns the reached tip position, or `None` when the solver gives up.
    pub fn solve(&self, target: [f64; 3]) -> Option<[f64; 3]> {
        self.chain.set_joint_positions_unchecked(&self.start);
        self.chain.update_transforms();
        let pose = na::Isometry3::from_parts(
            na::Translation3::new(target[0], target[1], target[2]),
            na::UnitQuaternion::identity(),
        );
        let constraints = k::Constraints {
            rotation_x: false,
            rotation_y: false,
            rotation_z: false,
            ..Default::default()
        };
        let ok = self
            .solver
            .solve_with_constraints(&self.chain, &pose, &constraints)
            .is_ok();
        let t = self.chain.end_transform().translation.vector;
        ok.then_some([t.x, t.y, t.z])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use handpose_kinematics::{DigitAngles, Side};

    #[test]
    fn k_reaches_a_reachable_target() {
        let h = Hand::average(Side::Right);
        let c = h.chain(Digit::Index);
        let target = c.tip_marker(&DigitAngles::coupled(0.1, 0.5, 0.7, c.coupling()));
        let kf = KFinger::new(&h, Digit::Index, 0.1);
        // at the rest posture k's chain matches handpose's forward kinematics
        kf.chain.set_joint_positions_unchecked(&kf.start);
        kf.chain.update_transforms();
        let t = kf.chain.end_transform().translation.vector;
        let rest = c.tip_marker(&c.rest());
        assert!(
            (t.x - rest.x).abs() < 1e-9
                && (t.y - rest.y).abs() < 1e-9
                && (t.z - rest.z).abs() < 1e-9,
            "{t:?} vs {rest:?}"
        );
        let reached = kf.solve(target.to_array()).expect("k converges");
        let err = ((reached[0] - target.x).powi(2)
            + (reached[1] - target.y).powi(2)
            + (reached[2] - target.z).powi(2))
        .sqrt();
        assert!(err < 0.1 + 1e-9, "{err}");
    }
}
