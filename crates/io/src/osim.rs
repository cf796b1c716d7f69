//! The hand model as an OpenSim model (`.osim`, OpenSim 4 XML) whose coordinates are the
//! 27 DOF of [`DOF_NAMES`], and the conversion of a [`Posture`] to those coordinates (what
//! `joints.mot` holds, see [`crate::mot`]).
//!
//! Bodies: `palm`, and per digit `<digit>_proximal`, `<digit>_middle`, `<digit>_distal`
//! (for the thumb: metacarpal, proximal and distal phalanx). Joints are `CustomJoint`s:
//!
//! * `wrist` (ground → palm): `rotation1..3` about the ground's x, y, z (coordinates
//!   `wrist_rx`, `wrist_ry`, `wrist_rz`: intrinsic X-Y-Z Euler angles, **not** the rotation
//!   vector of `joints.csv`), then `translation1..3` (`wrist_tx`, `wrist_ty`, `wrist_tz`, in
//!   m) along the ground's axes;
//! * `<digit>_mcp` (palm → proximal; the thumb's is `thumb_cmc`): abduction about the
//!   digit's dorsal normal, then flexion about its lateral axis (the model's own axes);
//! * `<digit>_pip` (the thumb's `thumb_mcp`: abduction about the dorsal normal, then
//!   flexion) and `<digit>_dip` (`thumb_ip`): flexion about the lateral axis.
//!
//! Every body frame is parallel to the palm frame at zero angles; joint centres are the
//! model's (scaled, in m); ranges are the model's limits (the last joint's: the coupling
//! times the middle joint's). Markers of a marker set are placed on their bodies, so that
//! a posture's coordinates put them where [`Hand::marker`] does. A left hand is the right
//! model mirrored in x (positions mirrored, rotation axes mirrored and reversed).

use std::fmt::Write as _;
use std::path::Path;

use handpose_kinematics::glam::{DMat3, DQuat, DVec3};
use handpose_kinematics::{DOF_NAMES, Digit, Hand, MarkerPlace, MarkerSet, Posture, Side};

use crate::IoError;

const BODIES: [&str; 3] = ["proximal", "middle", "distal"];

/// The OpenSim coordinates of a posture in [`DOF_NAMES`] order, in the units of a `.mot`
/// with `inDegrees=yes`: rotations in degrees, the wrist translation in m. The wrist
/// rotation is given as intrinsic X-Y-Z Euler angles (the `wrist` joint's axes); every
/// other value is the posture's own angle.
pub fn coordinates(posture: &Posture) -> [f64; 27] {
    let mut out = posture.to_dof();
    let t = posture.wrist.translation;
    out[0] = t.x / 1000.0;
    out[1] = t.y / 1000.0;
    out[2] = t.z / 1000.0;
    let [a, b, c] = euler_xyz(posture.wrist.rotation);
    out[3] = a;
    out[4] = b;
    out[5] = c;
    for v in &mut out[3..] {
        *v = v.to_degrees();
    }
    out
}

/// Intrinsic X-Y-Z Euler angles `(a, b, c)` of `q`: `q = Rx(a) · Ry(b) · Rz(c)`, radians.
pub fn euler_xyz(q: DQuat) -> [f64; 3] {
    let m = DMat3::from_quat(q);
    // m = Rx Ry Rz: m[2][0] (column 2, row 0) = sin b.
    let sb = m.z_axis.x.clamp(-1.0, 1.0);
    let b = sb.asin();
    if sb.abs() < 1.0 - 1e-12 {
        let a = (-m.z_axis.y).atan2(m.z_axis.z);
        let c = (-m.y_axis.x).atan2(m.x_axis.x);
        [a, b, c]
    } else {
        // Gimbal lock: put the whole rotation about x into a.
        let a = m.y_axis.z.atan2(m.y_axis.y);
        [a, b, 0.0]
    }
}

fn v(p: DVec3) -> String {
    format!("{} {} {}", p.x, p.y, p.z)
}

/// The model's `.osim` text (see the module documentation). `set`: the markers to place.
pub fn to_osim_string(hand: &Hand, set: Option<&MarkerSet>) -> String {
    let model = hand.model();
    let side = Mirror(model.side);
    let mut s = String::new();
    let name = format!(
        "handpose_{}_{}",
        model.name.replace(' ', "_"),
        model.side.name()
    );
    let _ = writeln!(s, r#"<?xml version="1.0" encoding="UTF-8" ?>"#);
    let _ = writeln!(s, r#"<OpenSimDocument Version="40000">"#);
    let _ = writeln!(s, r#"  <Model name="{}">"#, xml(&name));
    let _ = writeln!(
        s,
        "    <credits>written by handpose {} from the (calibrated) hand model</credits>",
        env!("CARGO_PKG_VERSION")
    );
    s.push_str("    <length_units>meters</length_units>\n    <force_units>N</force_units>\n");
    s.push_str("    <gravity>0 -9.80665 0</gravity>\n");
    // Bodies.
    s.push_str("    <BodySet name=\"bodyset\">\n      <objects>\n");
    body(&mut s, "palm", 0.3);
    for d in Digit::ALL {
        for b in BODIES {
            body(&mut s, &format!("{}_{b}", d.name()), 0.01);
        }
    }
    s.push_str("      </objects>\n    </BodySet>\n");
    // Joints.
    s.push_str("    <JointSet name=\"jointset\">\n      <objects>\n");
    wrist_joint(&mut s);
    for d in Digit::ALL {
        digit_joints(&mut s, hand, d, side);
    }
    s.push_str("      </objects>\n    </JointSet>\n");
    // Markers.
    if let Some(set) = set {
        marker_set(&mut s, hand, set, side);
    }
    s.push_str("  </Model>\n</OpenSimDocument>\n");
    debug_assert_eq!(
        DOF_NAMES
            .iter()
            .filter(|n| s.contains(&format!("<Coordinate name=\"{n}\">")))
            .count(),
        27
    );
    s
}

/// The model's side in OpenSim's right-handed metres: points mirror, and
/// rotation axes mirror and reverse (a reflection turns a rotation about a
/// into one about -M a).
#[derive(Clone, Copy)]
struct Mirror(Side);

impl Mirror {
    /// A point (mm) in metres, mirrored for a left hand.
    fn pt(self, p: DVec3) -> DVec3 {
        self.0.mirror(p) / 1000.0
    }

    /// A rotation axis, mirrored and reversed for a left hand.
    fn axis(self, a: DVec3) -> DVec3 {
        match self.0 {
            Side::Right => a,
            Side::Left => -self.0.mirror(a),
        }
    }
}

/// The wrist: three rotations and three translations of the palm.
fn wrist_joint(s: &mut String) {
    let big = 10.0;
    let pi = std::f64::consts::PI;
    let wrist_coords = [
        ("wrist_rx", (-pi, pi)),
        ("wrist_ry", (-pi, pi)),
        ("wrist_rz", (-pi, pi)),
        ("wrist_tx", (-big, big)),
        ("wrist_ty", (-big, big)),
        ("wrist_tz", (-big, big)),
    ];
    joint(
        s,
        &Joint {
            name: "wrist",
            parent: "/ground",
            child: "/bodyset/palm",
            location: DVec3::ZERO,
            coords: &wrist_coords,
            rotations: [DVec3::X, DVec3::Y, DVec3::Z],
            n_rot: 3,
            translations: true,
        },
    );
}

/// A joint's coordinates (name, range), its rotation axes and how many of them carry a
/// coordinate.
type JointAxes<'a> = (&'a [(&'a str, (f64, f64))], [DVec3; 3], usize);

/// A digit's three joints (base: abduction and flexion; middle: flexion,
/// the thumb's also abduction; last: coupled flexion).
fn digit_joints(s: &mut String, hand: &Hand, d: Digit, side: Mirror) {
    let pt = |p: DVec3| side.pt(p);
    let axis = |a: DVec3| side.axis(a);
    let c = hand.chain(d);
    let [u0, w0, n] = c.frame();
    let links = c.links();
    let lim = c.limits();
    let coupling = c.coupling();
    let dn = d.name();
    let names = coordinate_names(d);
    let jname = |k: usize| joint_name(d, k);
    let third = (lim.mid.min * coupling).min(lim.mid.max * coupling);
    let third_hi = (lim.mid.min * coupling).max(lim.mid.max * coupling);
    let half = std::f64::consts::FRAC_PI_2;
    let locations = [pt(c.base()), pt(u0 * links[0]), pt(u0 * links[1])];
    let (u0, w0, n) = (axis(u0), axis(w0), axis(n));
    let parents = [
        "/bodyset/palm".to_string(),
        format!("/bodyset/{dn}_proximal"),
        format!("/bodyset/{dn}_middle"),
    ];
    let children = BODIES.map(|b| format!("/bodyset/{dn}_{b}"));
    // Base joint: abduction then flexion.
    let base_coords = [
        (names[0].as_str(), (lim.abd.min, lim.abd.max)),
        (names[1].as_str(), (lim.base.min, lim.base.max)),
    ];
    let mid_coords_thumb = [
        (names[2].as_str(), (-half, half)),
        (names[3].as_str(), (lim.mid.min, lim.mid.max)),
    ];
    let mid_coords = [(names[3].as_str(), (lim.mid.min, lim.mid.max))];
    let last_coords = [(names[4].as_str(), (third, third_hi))];
    // Per joint: its coordinates, rotation axes and how many of them carry a coordinate
    // (the middle joint: abduction then flexion for the thumb, flexion alone for a finger).
    let mid: JointAxes = if d.is_thumb() {
        (&mid_coords_thumb, [n, w0, u0], 2)
    } else {
        (&mid_coords, [w0, n, u0], 1)
    };
    let joints = [
        (&base_coords[..], [n, w0, u0], 2),
        mid,
        (&last_coords[..], [w0, n, u0], 1),
    ];
    for (k, (coords, rotations, n_rot)) in joints.into_iter().enumerate() {
        joint(
            s,
            &Joint {
                name: &jname(k),
                parent: &parents[k],
                child: &children[k],
                location: locations[k],
                coords,
                rotations,
                n_rot,
                translations: false,
            },
        );
    }
}

/// The five coordinate names of a digit's joints (base abduction and
/// flexion, middle abduction (thumb only, else empty) and flexion, last flexion).
fn coordinate_names(d: Digit) -> [String; 5] {
    let dn = d.name();
    if d.is_thumb() {
        [
            "thumb_cmc_abd".into(),
            "thumb_cmc_flex".into(),
            "thumb_mcp_abd".into(),
            "thumb_mcp_flex".into(),
            "thumb_ip_flex".into(),
        ]
    } else {
        [
            format!("{dn}_mcp_abd"),
            format!("{dn}_mcp_flex"),
            String::new(),
            format!("{dn}_pip_flex"),
            format!("{dn}_dip_flex"),
        ]
    }
}

/// The name of a digit's joint `k` (0 base, 1 middle, 2 last).
fn joint_name(d: Digit, k: usize) -> String {
    if d.is_thumb() {
        ["thumb_cmc", "thumb_mcp", "thumb_ip"][k].to_string()
    } else {
        format!("{}_{}", d.name(), ["mcp", "pip", "dip"][k])
    }
}

/// The marker set, each marker on its body.
fn marker_set(s: &mut String, hand: &Hand, set: &MarkerSet, side: Mirror) {
    let pt = |p: DVec3| side.pt(p);
    s.push_str("    <MarkerSet name=\"markerset\">\n      <objects>\n");
    for m in &set.markers {
        let (frame, p) = match hand.place(&m.attach) {
            MarkerPlace::Palm(p) => ("palm".to_string(), pt(p)),
            MarkerPlace::Chain(p) => {
                let [u0, _, n] = hand.chain(p.digit).frame();
                (
                    format!("{}_{}", p.digit.name(), BODIES[p.link]),
                    pt(u0 * p.along_mm + n * p.dorsal_mm),
                )
            }
        };
        let _ = writeln!(
            s,
            "        <Marker name=\"{}\">\n          <socket_parent_frame>/bodyset/{frame}</socket_parent_frame>\n          <location>{}</location>\n          <fixed>false</fixed>\n        </Marker>",
            xml(&m.name),
            v(p)
        );
    }
    s.push_str("      </objects>\n    </MarkerSet>\n");
}

fn xml(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn body(s: &mut String, name: &str, mass: f64) {
    let i = mass * 1e-4;
    let _ = writeln!(
        s,
        "        <Body name=\"{name}\">\n          <mass>{mass}</mass>\n          <mass_center>0 0 0</mass_center>\n          <inertia>{i} {i} {i} 0 0 0</inertia>\n        </Body>"
    );
}

struct Joint<'a> {
    name: &'a str,
    parent: &'a str,
    child: &'a str,
    /// The joint centre in the parent body, m.
    location: DVec3,
    /// (coordinate, range in the coordinate's unit: rad or m).
    coords: &'a [(&'a str, (f64, f64))],
    /// The three rotation axes; the first `n_rot` carry the first coordinates.
    rotations: [DVec3; 3],
    n_rot: usize,
    /// Whether translation1..3 carry the coordinates after the rotations.
    translations: bool,
}

fn joint(s: &mut String, j: &Joint) {
    let _ = writeln!(s, "        <CustomJoint name=\"{}\">", j.name);
    let _ = writeln!(
        s,
        "          <socket_parent_frame>{0}_parent</socket_parent_frame>\n          <socket_child_frame>{0}_child</socket_child_frame>",
        j.name
    );
    s.push_str("          <coordinates>\n");
    for (name, (lo, hi)) in j.coords {
        let _ = writeln!(
            s,
            "            <Coordinate name=\"{name}\">\n              <default_value>0</default_value>\n              <range>{lo} {hi}</range>\n              <clamped>false</clamped>\n              <locked>false</locked>\n            </Coordinate>"
        );
    }
    s.push_str("          </coordinates>\n          <frames>\n");
    for (suffix, parent, at) in [
        ("parent", j.parent, j.location),
        ("child", j.child, DVec3::ZERO),
    ] {
        let _ = writeln!(
            s,
            "            <PhysicalOffsetFrame name=\"{}_{suffix}\">\n              <socket_parent>{parent}</socket_parent>\n              <translation>{}</translation>\n              <orientation>0 0 0</orientation>\n            </PhysicalOffsetFrame>",
            j.name,
            v(at)
        );
    }
    s.push_str("          </frames>\n          <SpatialTransform>\n");
    let mut next = 0;
    let mut axis = |s: &mut String, name: &str, dir: DVec3, used: bool| {
        let coord = if used {
            let c = j.coords[next].0;
            next += 1;
            Some(c)
        } else {
            None
        };
        let _ = writeln!(s, "            <TransformAxis name=\"{name}\">");
        match coord {
            Some(c) => {
                let _ = writeln!(
                    s,
                    "              <coordinates>{c}</coordinates>\n              <axis>{}</axis>\n              <LinearFunction name=\"function\">\n                <coefficients>1 0</coefficients>\n              </LinearFunction>",
                    v(dir)
                );
            }
            None => {
                let _ = writeln!(
                    s,
                    "              <coordinates></coordinates>\n              <axis>{}</axis>\n              <Constant name=\"function\">\n                <value>0</value>\n              </Constant>",
                    v(dir)
                );
            }
        }
        s.push_str("            </TransformAxis>\n");
    };
    for (k, dir) in j.rotations.iter().enumerate() {
        axis(s, &format!("rotation{}", k + 1), *dir, k < j.n_rot);
    }
    for (k, dir) in [DVec3::X, DVec3::Y, DVec3::Z].iter().enumerate() {
        axis(s, &format!("translation{}", k + 1), *dir, j.translations);
    }
    s.push_str("          </SpatialTransform>\n        </CustomJoint>\n");
}

/// Writes [`to_osim_string`] to `path`, whole or not at all.
pub fn write_osim(path: &Path, hand: &Hand, set: Option<&MarkerSet>) -> Result<(), IoError> {
    let text = to_osim_string(hand, set);
    crate::write_atomically(path, |w| w.write_all(text.as_bytes()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn euler_xyz_recomposes_the_rotation() {
        for (i, rv) in [
            DVec3::new(0.3, -0.2, 1.1),
            DVec3::new(-2.0, 0.5, 0.1),
            DVec3::new(0.0, 1.5, 0.0),
            DVec3::ZERO,
        ]
        .into_iter()
        .enumerate()
        {
            let q = DQuat::from_scaled_axis(rv);
            let [a, b, c] = euler_xyz(q);
            let r =
                DQuat::from_rotation_x(a) * DQuat::from_rotation_y(b) * DQuat::from_rotation_z(c);
            assert!(r.dot(q).abs() > 1.0 - 1e-12, "case {i}: {q:?} vs {r:?}");
        }
    }

    #[test]
    fn model_has_every_coordinate_and_marker() {
        for side in [Side::Right, Side::Left] {
            let hand = Hand::new(handpose_kinematics::HandModel::average(side)).unwrap();
            let set = MarkerSet::builtin("glove13").unwrap();
            let s = to_osim_string(&hand, Some(&set));
            for n in DOF_NAMES {
                assert_eq!(
                    s.matches(&format!("<Coordinate name=\"{n}\">")).count(),
                    1,
                    "{n}"
                );
            }
            for m in &set.markers {
                assert!(s.contains(&format!("<Marker name=\"{}\">", m.name)));
            }
            assert_eq!(s.matches("<Body name=").count(), 16);
            assert_eq!(s.matches("<CustomJoint name=").count(), 16);
        }
    }
}
