//! BVH (Biovision hierarchy) animation of the hand skeleton: the 27 DOF as joint
//! rotations, for Blender, MotionBuilder and the usual BVH readers.
//!
//! # Conventions
//!
//! * **Hierarchy**: `ROOT wrist` (the palm frame's origin, the wrist joint centre),
//!   then per digit in [`Digit::ALL`] order a chain of three joints and an `End Site`
//!   at the fingertip (the chain end of [`handpose_kinematics::HandJoints`]): `thumb_cmc thumb_mcp
//!   thumb_ip`, `<finger>_mcp <finger>_pip <finger>_dip` ([`JOINT_NAMES`]).
//! * **Skeleton**: the model's rest pose with every angle 0 (straight digits at zero
//!   abduction), scaled (the [`Hand`]'s chains). `OFFSET`s are in the parent's axes,
//!   which at rest are the palm frame's axes: digit bases from the wrist centre, then
//!   each link along the digit's rest direction.
//! * **Units and axes**: millimetres; the world frame is the frame of the input marker
//!   data (the frame of [`handpose_kinematics::WristPose`]). Angles in degrees.
//! * **Channels**: the root has `Xposition Yposition Zposition Zrotation Yrotation
//!   Xrotation` (the wrist translation and the palm frame's orientation), every other
//!   joint `Zrotation Yrotation Xrotation`, except the base joint of a digit whose base
//!   slides ([`DigitChain::slides`], a calibrated `base_slide_mm`): it has the root's six,
//!   its position channels the joint's local position `base + v (1 − cos θ_base)` (the
//!   `OFFSET` is the rest position, `base`; a position channel replaces it, as Blender's
//!   importer and bvhio read it), so the file stays the model's joints. As BVH readers apply them, the local
//!   rotation is `R = Rz(z) · Ry(y) · Rx(x)` (intrinsic z, then y, then x; column
//!   vectors), and `world_child = world_parent · T(offset) · R`. The middle axis is
//!   the palm's y (the fingers' long axis), about which finger joints barely turn, so
//!   the decomposition stays far from gimbal lock (y = ±90°) for every posture within
//!   the joint limits, even at 90° MCP or 110° PIP flexion.
//! * **Joint rotations**: a joint's local rotation is the relative rotation between
//!   the orientations of its parent link and its own link, expressed in the palm
//!   axes: with the digit's base frame `F = [forward, lateral, dorsal]`
//!   ([`DigitChain::frame`]), abduction about the dorsal normal and flexion about the
//!   lateral (flexion) axis, `L_base = F · Rz(abd) · Ry(flex₀) · Fᵀ`, `L_mid = F ·
//!   Rz(mid_abd) · Ry(flex₁) · Fᵀ` (the thumb's MCP abduction), `L_last = F · Ry(flex₂)
//!   · Fᵀ`; positive flexion bends toward the palm as in [`DigitChain::joint_positions`].
//! * **Left hands**: the model's palm frame is mirrored (x → −x, [`Side::mirror`]). BVH
//!   has no mirroring, so a left hand is written with mirrored offsets and every joint
//!   rotation conjugated by the mirror `M = diag(−1, 1, 1)` (`M·L·M` is a proper
//!   rotation); the root rotation is the wrist pose's own rotation.
//! * **Numbers**: Rust's shortest round-trip form (no rounding, no exponent); `Frame
//!   Time` is `1 / rate`. Evaluating the file reproduces [`Hand::joints`] to round-off.
//!
//! # Example
//!
//! ```
//! use handpose_io::bvh;
//! use handpose_kinematics::{Hand, Side, WristPose};
//!
//! let hand = Hand::average(Side::Right);
//! let rest = hand.rest_posture(WristPose::default());
//! let text = bvh::to_bvh_string(&hand, &[rest, rest], 100.0)?;
//! assert!(text.starts_with("HIERARCHY\nROOT wrist\n{\n\tOFFSET 0 0 0\n"));
//! assert!(text.contains("MOTION\nFrames: 2\nFrame Time: 0.01\n"));
//! let last = text.lines().last().unwrap();
//! assert_eq!(last.split(' ').count(), bvh::CHANNEL_COUNT);
//! # Ok::<(), handpose_io::WriteError>(())
//! ```

use std::fmt::Write as _;
use std::path::Path;

use handpose_kinematics::glam::{DMat3, DVec3};
use handpose_kinematics::{Digit, DigitAngles, DigitChain, Hand, Posture, Side};

use crate::atomic::write_atomically;
use crate::error::{IoError, WriteError};

/// The joint names in hierarchy (and channel) order: the root, then three joints per digit.
pub const JOINT_NAMES: [&str; 16] = [
    "wrist",
    "thumb_cmc",
    "thumb_mcp",
    "thumb_ip",
    "index_mcp",
    "index_pip",
    "index_dip",
    "middle_mcp",
    "middle_pip",
    "middle_dip",
    "ring_mcp",
    "ring_pip",
    "ring_dip",
    "little_mcp",
    "little_pip",
    "little_dip",
];

/// Channels per frame line of a hand whose base joints do not slide: 6 for the root, 3 for
/// each of the 15 digit joints ([`channel_count`] for any hand).
pub const CHANNEL_COUNT: usize = 6 + 3 * 15;

/// The rotation channels of every joint (root included), in order.
pub const ROTATION_CHANNELS: &str = "Zrotation Yrotation Xrotation";

/// The channels of the root and of a sliding base joint: position, then rotation.
const POSITION_ROTATION_CHANNELS: &str =
    "CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation";

/// Channels per frame line of `hand`: [`CHANNEL_COUNT`], plus 3 position channels for each
/// digit whose base joint slides.
#[must_use]
pub fn channel_count(hand: &Hand) -> usize {
    let sliding = Digit::ALL
        .iter()
        .filter(|d| hand.chain(**d).slides())
        .count();
    CHANNEL_COUNT + 3 * sliding
}

/// Largest deviation of the wrist quaternion's norm from 1 that is accepted.
const UNIT_TOLERANCE: f64 = 1e-6;

/// Euler angles `(z, y, x)` in radians with `m = Rz(z) · Ry(y) · Rx(x)`, for a rotation
/// matrix `m`. `y` is in [−90°, 90°]; near gimbal lock (`|y|` → 90°) `x` is taken from
/// the matrix and `z` solved from it, so `Rz(z)·Ry(y)·Rx(x)` still reproduces `m` to
/// round-off.
pub fn euler_zyx(m: &DMat3) -> [f64; 3] {
    // Element (row i, column j) is m.col(j)[i].
    let r = |i: usize, j: usize| m.col(j)[i];
    let x = r(2, 1).atan2(r(2, 2));
    let y = (-r(2, 0)).atan2(r(0, 0).hypot(r(1, 0)));
    let (sx, cx) = x.sin_cos();
    let z = (sx * r(0, 2) - cx * r(0, 1)).atan2(cx * r(1, 1) - sx * r(1, 2));
    [z, y, x]
}

/// `Rz(z) · Ry(y) · Rx(x)`.
pub fn matrix_zyx(z: f64, y: f64, x: f64) -> DMat3 {
    DMat3::from_rotation_z(z) * DMat3::from_rotation_y(y) * DMat3::from_rotation_x(x)
}

const MIRROR: DMat3 = DMat3::from_cols(DVec3::NEG_X, DVec3::Y, DVec3::Z);

/// The local rotations of a digit's three joints in palm axes (right-hand geometry).
fn digit_rotations(chain: &DigitChain, a: &DigitAngles) -> [DMat3; 3] {
    let [u, w, n] = chain.frame();
    let f = DMat3::from_cols(u, w, n);
    let ft = f.transpose();
    let local = [
        DMat3::from_rotation_z(a.abd) * DMat3::from_rotation_y(a.flex[0]),
        DMat3::from_rotation_z(a.mid_abd) * DMat3::from_rotation_y(a.flex[1]),
        DMat3::from_rotation_y(a.flex[2]),
    ];
    // F·L·Fᵀ written as I + F·(L − I)·Fᵀ: the same rotation, but a zero angle gives the
    // identity exactly (F·Fᵀ is the identity only to round-off) and small ones keep
    // their relative precision.
    local.map(|l| DMat3::IDENTITY + f * (l - DMat3::IDENTITY) * ft)
}

fn push_num(s: &mut String, v: f64) {
    // `+ 0.0` turns −0 into 0 and changes nothing else.
    crate::float::push_display(s, v + 0.0);
}

fn push_offset(s: &mut String, depth: usize, v: DVec3) {
    indent(s, depth);
    s.push_str("OFFSET ");
    push_num(s, v.x);
    s.push(' ');
    push_num(s, v.y);
    s.push(' ');
    push_num(s, v.z);
    s.push('\n');
}

fn indent(s: &mut String, depth: usize) {
    for _ in 0..depth {
        s.push('\t');
    }
}

fn line(s: &mut String, depth: usize, text: &str) {
    indent(s, depth);
    s.push_str(text);
    s.push('\n');
}

/// The `HIERARCHY` section of a hand.
fn hierarchy(hand: &Hand) -> String {
    let side = hand.side();
    let mut s = String::with_capacity(4096);
    s.push_str("HIERARCHY\nROOT wrist\n{\n");
    push_offset(&mut s, 1, DVec3::ZERO);
    line(&mut s, 1, POSITION_ROTATION_CHANNELS);
    for (k, d) in Digit::ALL.into_iter().enumerate() {
        let chain = hand.chain(d);
        let u = chain.frame()[0];
        let links = chain.links();
        // Each joint's offset from its parent: the base from the wrist, then the links.
        let offsets = [chain.base(), u * links[0], u * links[1]];
        for (j, off) in offsets.iter().enumerate() {
            line(
                &mut s,
                1 + j,
                &format!("JOINT {}", JOINT_NAMES[1 + 3 * k + j]),
            );
            line(&mut s, 1 + j, "{");
            push_offset(&mut s, 2 + j, side.mirror(*off));
            if j == 0 && chain.slides() {
                line(&mut s, 2, POSITION_ROTATION_CHANNELS);
            } else {
                line(&mut s, 2 + j, &format!("CHANNELS 3 {ROTATION_CHANNELS}"));
            }
        }
        line(&mut s, 4, "End Site");
        line(&mut s, 4, "{");
        push_offset(&mut s, 5, side.mirror(u * links[2]));
        line(&mut s, 4, "}");
        for j in (0..3).rev() {
            line(&mut s, 1 + j, "}");
        }
    }
    s.push_str("}\n");
    s
}

/// Checks a posture can be written: finite values, unit wrist quaternion.
fn check_posture(row: usize, p: &Posture) -> Result<(), WriteError> {
    let t = p.wrist.translation;
    let q = p.wrist.rotation;
    let named = [
        ("wrist_tx", t.x),
        ("wrist_ty", t.y),
        ("wrist_tz", t.z),
        ("wrist_qx", q.x),
        ("wrist_qy", q.y),
        ("wrist_qz", q.z),
        ("wrist_qw", q.w),
    ];
    if let Some((name, v)) = named.iter().find(|(_, v)| !v.is_finite()) {
        return Err(WriteError::NonFinite {
            row,
            column: (*name).to_string(),
            value: *v,
        });
    }
    let norm = q.length();
    if (norm - 1.0).abs() > UNIT_TOLERANCE {
        return Err(WriteError::NotUnitRotation { row, norm });
    }
    for (d, a) in Digit::ALL.iter().zip(&p.digits) {
        let vals = [
            ("abd", a.abd),
            ("flex0", a.flex[0]),
            ("flex1", a.flex[1]),
            ("flex2", a.flex[2]),
            ("mid_abd", a.mid_abd),
        ];
        if let Some((name, v)) = vals.iter().find(|(_, v)| !v.is_finite()) {
            return Err(WriteError::NonFinite {
                row,
                column: format!("{}.{name}", d.name()),
                value: *v,
            });
        }
    }
    Ok(())
}

/// Appends one `MOTION` line (the [`CHANNEL_COUNT`] values of a posture).
fn motion_line(s: &mut String, hand: &Hand, p: &Posture) {
    let mirror = hand.side() == Side::Left;
    let t = p.wrist.translation;
    let root = DMat3::from_quat(p.wrist.rotation.normalize());
    let mut first = true;
    let mut push = |s: &mut String, v: f64| {
        if !first {
            s.push(' ');
        }
        first = false;
        push_num(s, v);
    };
    for v in [t.x, t.y, t.z] {
        push(s, v);
    }
    for v in euler_zyx(&root) {
        push(s, v.to_degrees());
    }
    for d in Digit::ALL {
        let (chain, a) = (hand.chain(d), &p.digits[d.index()]);
        if chain.slides() {
            let at = hand
                .side()
                .mirror(chain.base() + chain.base_shift(a.flex[0]));
            for v in [at.x, at.y, at.z] {
                push(s, v);
            }
        }
        for l in digit_rotations(chain, a) {
            let l = if mirror { MIRROR * l * MIRROR } else { l };
            for v in euler_zyx(&l) {
                push(s, v.to_degrees());
            }
        }
    }
    s.push('\n');
}

/// The BVH text of a hand's postures at `rate_hz` (see the module docs).
pub fn to_bvh_string(
    hand: &Hand,
    postures: &[Posture],
    rate_hz: f64,
) -> Result<String, WriteError> {
    let mut s = bvh_header(hand, postures.len(), rate_hz)?;
    s.reserve(postures.len() * channel_count(hand) * 20);
    push_motion(&mut s, hand, 0, postures)?;
    Ok(s)
}

/// The BVH text of [`to_bvh_string`] up to its first `MOTION` line, for `frames` frames at
/// `rate_hz`: it and the [`push_motion`] lines of consecutive parts of the postures are
/// [`to_bvh_string`]'s text.
pub fn bvh_header(hand: &Hand, frames: usize, rate_hz: f64) -> Result<String, WriteError> {
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(WriteError::BadRate(rate_hz));
    }
    let mut s = hierarchy(hand);
    s.reserve(64);
    let _ = writeln!(s, "MOTION\nFrames: {frames}");
    s.push_str("Frame Time: ");
    push_num(&mut s, 1.0 / rate_hz);
    s.push('\n');
    Ok(s)
}

/// Appends the `MOTION` lines of `postures` (frames `first_frame..`, for the errors) to
/// `s`, checking them all first (nothing appended on error).
pub fn push_motion(
    s: &mut String,
    hand: &Hand,
    first_frame: usize,
    postures: &[Posture],
) -> Result<(), WriteError> {
    for (i, p) in (first_frame..).zip(postures) {
        check_posture(i, p)?;
    }
    for p in postures {
        motion_line(s, hand, p);
    }
    Ok(())
}

/// Writes a BVH file whole or not at all (see [`to_bvh_string`]).
pub fn write_bvh(
    path: &Path,
    hand: &Hand,
    postures: &[Posture],
    rate_hz: f64,
) -> Result<(), IoError> {
    let text = to_bvh_string(hand, postures, rate_hz).map_err(|error| IoError::Write {
        path: path.to_path_buf(),
        error,
    })?;
    write_atomically(path, |w| w.write_all(text.as_bytes()))
}

#[cfg(test)]
mod tests;
