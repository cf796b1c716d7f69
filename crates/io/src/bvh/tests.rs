//! BVH tests: an independent minimal BVH parser and forward evaluator (BVH semantics:
//! `world_child = world_parent · T(offset) · R(channels)`, rotation channels multiplied
//! in the order listed) re-evaluates the written file and must reproduce
//! [`Hand::joints`] within 1e-6 mm, for right and left hands. A position channel gives the
//! joint's local position (it replaces the `OFFSET`, as Blender's importer and bvhio read it).

use super::*;
use handpose_kinematics::glam::{DQuat, DVec3};
use handpose_kinematics::{Digit, DigitAngles, HandJoints, WristPose};
use proptest::prelude::*;

/// Tolerance of a re-evaluated joint centre, mm.
const TOL_MM: f64 = 1e-6;

#[derive(Debug)]
struct Node {
    name: String,
    parent: Option<usize>,
    offset: DVec3,
    channels: Vec<String>,
    /// Whether this is an `End Site` (no name, no channels).
    end_site: bool,
}

#[derive(Debug)]
struct Bvh {
    nodes: Vec<Node>,
    frame_time: f64,
    frames: Vec<Vec<f64>>,
}

/// A deliberately simple reader: whitespace tokens for the hierarchy, lines for the motion.
fn parse_bvh(text: &str) -> Result<Bvh, String> {
    let (head, motion) = text.split_once("\nMOTION\n").ok_or("no MOTION section")?;
    let mut tok = head.split_whitespace().peekable();
    let mut next = || tok.next().ok_or_else(|| "unexpected end".to_string());
    if next()? != "HIERARCHY" {
        return Err("no HIERARCHY".into());
    }
    let mut nodes: Vec<Node> = Vec::new();
    let mut stack: Vec<usize> = Vec::new();
    let num = |s: String| s.parse::<f64>().map_err(|e| format!("{s}: {e}"));
    while let Ok(t) = next() {
        match t {
            "ROOT" | "JOINT" | "End" => {
                let end_site = t == "End";
                let name = next()?.to_string();
                if end_site && name != "Site" {
                    return Err(format!("End {name}"));
                }
                if next()? != "{" {
                    return Err("expected {".into());
                }
                if next()? != "OFFSET" {
                    return Err("expected OFFSET".into());
                }
                let x = num(next()?.to_string())?;
                let y = num(next()?.to_string())?;
                let z = num(next()?.to_string())?;
                let mut channels = Vec::new();
                if !end_site {
                    if next()? != "CHANNELS" {
                        return Err("expected CHANNELS".into());
                    }
                    let n: usize = next()?.parse().map_err(|_| "channel count")?;
                    for _ in 0..n {
                        channels.push(next()?.to_string());
                    }
                }
                nodes.push(Node {
                    name,
                    parent: stack.last().copied(),
                    offset: DVec3::new(x, y, z),
                    channels,
                    end_site,
                });
                stack.push(nodes.len() - 1);
            }
            "}" => {
                stack.pop().ok_or("unbalanced }")?;
            }
            other => return Err(format!("unexpected token {other:?}")),
        }
    }
    if !stack.is_empty() {
        return Err("unclosed {".into());
    }
    let mut lines = motion.lines();
    let frames_n: usize = lines
        .next()
        .and_then(|l| l.strip_prefix("Frames: "))
        .ok_or("Frames:")?
        .parse()
        .map_err(|_| "frame count")?;
    let frame_time: f64 = lines
        .next()
        .and_then(|l| l.strip_prefix("Frame Time: "))
        .ok_or("Frame Time:")?
        .parse()
        .map_err(|_| "frame time")?;
    let width: usize = nodes.iter().map(|n| n.channels.len()).sum();
    let mut frames = Vec::new();
    for l in lines {
        let v: Vec<f64> = l
            .split(' ')
            .map(|s| s.parse::<f64>().map_err(|e| format!("{s}: {e}")))
            .collect::<Result<_, _>>()?;
        if v.len() != width {
            return Err(format!("{} values, expected {width}", v.len()));
        }
        frames.push(v);
    }
    if frames.len() != frames_n {
        return Err(format!(
            "{} frame lines, header says {frames_n}",
            frames.len()
        ));
    }
    Ok(Bvh {
        nodes,
        frame_time,
        frames,
    })
}

fn axis_rotation(channel: &str, deg: f64) -> DMat3 {
    let a = deg.to_radians();
    match channel {
        "Xrotation" => DMat3::from_rotation_x(a),
        "Yrotation" => DMat3::from_rotation_y(a),
        "Zrotation" => DMat3::from_rotation_z(a),
        other => panic!("not a rotation channel: {other}"),
    }
}

/// World positions of every node for one frame.
fn evaluate(bvh: &Bvh, frame: &[f64]) -> Vec<DVec3> {
    let mut world: Vec<(DMat3, DVec3)> = Vec::with_capacity(bvh.nodes.len());
    let mut k = 0;
    for n in &bvh.nodes {
        let mut t = n.offset;
        let mut r = DMat3::IDENTITY;
        for c in &n.channels {
            let v = frame[k];
            k += 1;
            match c.as_str() {
                "Xposition" => t.x = v,
                "Yposition" => t.y = v,
                "Zposition" => t.z = v,
                rot => r *= axis_rotation(rot, v),
            }
        }
        let w = match n.parent {
            None => (r, t),
            Some(p) => {
                let (pr, pt) = world[p];
                (pr * r, pt + pr * t)
            }
        };
        world.push(w);
    }
    world.into_iter().map(|(_, p)| p).collect()
}

/// The written file re-evaluates to the model's joints, and its header is as documented.
fn check(hand: &Hand, postures: &[Posture], rate: f64) -> Result<(), TestCaseError> {
    let text = to_bvh_string(hand, postures, rate).unwrap();
    let bvh = parse_bvh(&text).map_err(TestCaseError::fail)?;
    prop_assert_eq!(bvh.frame_time, 1.0 / rate);
    prop_assert_eq!(bvh.frames.len(), postures.len());
    let joints: Vec<&Node> = bvh.nodes.iter().filter(|n| !n.end_site).collect();
    let names: Vec<&str> = joints.iter().map(|n| n.name.as_str()).collect();
    prop_assert_eq!(names, JOINT_NAMES.to_vec());
    prop_assert_eq!(bvh.nodes.iter().filter(|n| n.end_site).count(), 5);
    for (frame, p) in bvh.frames.iter().zip(postures) {
        prop_assert_eq!(frame.len(), channel_count(hand));
        prop_assert!(frame.iter().all(|v| v.is_finite()));
        let pos = evaluate(&bvh, frame);
        let want: HandJoints = hand.joints(p);
        prop_assert!((pos[0] - want.wrist).length() < TOL_MM);
        // Node order: wrist, then per digit 3 joints and the end site.
        for d in Digit::ALL {
            for j in 0..4 {
                let got = pos[1 + 4 * d.index() + j];
                let exp = want.digits[d.index()][j];
                prop_assert!(
                    (got - exp).length() < TOL_MM,
                    "{:?} joint {j}: {got:?} vs {exp:?} ({} mm)",
                    d,
                    (got - exp).length()
                );
            }
        }
    }
    Ok(())
}

fn angles() -> impl Strategy<Value = DigitAngles> {
    (
        -0.6f64..0.6,
        -0.6f64..2.0,
        -0.3f64..2.2,
        -0.3f64..1.6,
        prop_oneof![Just(0.0), -0.5f64..0.5],
    )
        .prop_map(|(abd, f0, f1, f2, mid_abd)| DigitAngles {
            abd,
            flex: [f0, f1, f2],
            mid_abd,
        })
}

fn posture() -> impl Strategy<Value = Posture> {
    (
        prop::array::uniform3(-800.0f64..800.0),
        prop::array::uniform3(-2.5f64..2.5),
        prop::array::uniform5(angles()),
    )
        .prop_map(|(t, rv, digits)| Posture {
            wrist: WristPose::from_rotation_vector(DVec3::from_array(t), DVec3::from_array(rv)),
            digits,
        })
}

fn hand() -> impl Strategy<Value = Hand> {
    (
        prop::sample::select(vec![Side::Right, Side::Left]),
        prop::array::uniform5((0.7f64..1.3, 0.7f64..1.3)),
    )
        .prop_map(|(side, scales)| {
            let mut h = Hand::average(side);
            for d in Digit::ALL {
                let (s1, s2) = scales[d.index()];
                h = h.with_scale(d, s1, s2).unwrap();
            }
            h
        })
}

/// A calibrated hand whose middle and ring base joints slide (as `calibrate` determines for
/// the real recording: `v` of 6–8 mm), with random scales.
fn sliding_hand() -> impl Strategy<Value = Hand> {
    (
        prop::sample::select(vec![Side::Right, Side::Left]),
        prop::array::uniform3(-8.0f64..8.0),
        prop::array::uniform3(-8.0f64..8.0),
        0.8f64..1.2,
    )
        .prop_map(|(side, v_middle, v_ring, s)| {
            let mut m = handpose_kinematics::HandModel::average(side);
            m.digits.middle.base_slide_mm = (v_middle[0], v_middle[1], v_middle[2]);
            m.digits.ring.base_slide_mm = (v_ring[0], v_ring[1], v_ring[2]);
            m.scales.ring = (s, 2.0 - s);
            Hand::new(m).unwrap()
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 16, ..ProptestConfig::default() })]

    #[test]
    fn sliding_base_joints_re_evaluate_to_the_model_joints(
        h in sliding_hand(),
        ps in prop::collection::vec(posture(), 1..4),
    ) {
        prop_assume!(Digit::ALL.iter().any(|d| h.chain(*d).slides()));
        check(&h, &ps, 100.0)?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn random_postures_re_evaluate_to_the_model_joints(
        h in hand(),
        ps in prop::collection::vec(posture(), 1..4),
        rate in prop::sample::select(vec![30.0, 60.0, 100.0, 120.0, 240.0]),
    ) {
        check(&h, &ps, rate)?;
    }

    #[test]
    fn euler_decomposition_reproduces_the_matrix(
        axis in prop::array::uniform3(-1.0f64..1.0), angle in -3.2f64..3.2,
    ) {
        let a = DVec3::from_array(axis);
        prop_assume!(a.length() > 1e-3);
        let m = DMat3::from_quat(DQuat::from_axis_angle(a.normalize(), angle));
        let [z, y, x] = euler_zyx(&m);
        prop_assert!(y.abs() <= std::f64::consts::FRAC_PI_2);
        let back = matrix_zyx(z, y, x);
        prop_assert!((back - m).to_cols_array().iter().all(|e| e.abs() < 1e-14));
    }
}

#[test]
fn euler_decomposition_is_exact_at_and_near_gimbal_lock() {
    let half = std::f64::consts::FRAC_PI_2;
    for y in [half, -half, half - 1e-9, -half + 1e-12, half - 1e-5] {
        for (z, x) in [(0.3, -1.1), (-2.0, 2.5), (0.0, 0.0), (3.0, 3.0)] {
            let m = matrix_zyx(z, y, x);
            let [z2, y2, x2] = euler_zyx(&m);
            let back = matrix_zyx(z2, y2, x2);
            let err = (back - m)
                .to_cols_array()
                .iter()
                .fold(0.0f64, |a, e| a.max(e.abs()));
            assert!(err < 1e-14, "y = {y}: error {err}");
        }
    }
}

#[test]
fn extreme_flexion_of_every_digit_re_evaluates() {
    // 90° MCP and 110° PIP flexion (the limits) would lock a Z-X-Y decomposition.
    for side in [Side::Right, Side::Left] {
        let hand = Hand::average(side);
        let mut p = hand.rest_posture(WristPose::from_rotation_vector(
            DVec3::new(10.0, -20.0, 300.0),
            DVec3::new(0.0, 0.0, std::f64::consts::FRAC_PI_2),
        ));
        for d in Digit::ALL {
            p.digits[d.index()] =
                DigitAngles::coupled(0.2, 90f64.to_radians(), 110f64.to_radians(), 2.0 / 3.0);
        }
        check(&hand, &[p], 100.0).unwrap();
    }
}

#[test]
fn header_structure() {
    let hand = Hand::average(Side::Right);
    let rest = hand.rest_posture(WristPose::default());
    let zero = Posture::default();
    let text = to_bvh_string(&hand, &[rest, zero, zero], 120.0).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "HIERARCHY");
    assert_eq!(lines[1], "ROOT wrist");
    assert_eq!(lines[2], "{");
    assert_eq!(lines[3], "\tOFFSET 0 0 0");
    assert_eq!(
        lines[4],
        "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation"
    );
    assert_eq!(lines[5], "\tJOINT thumb_cmc");
    assert_eq!(lines[6], "\t{");
    assert!(lines[7].starts_with("\t\tOFFSET "));
    assert_eq!(lines[8], "\t\tCHANNELS 3 Zrotation Yrotation Xrotation");
    assert_eq!(text.matches("JOINT ").count(), 15);
    assert_eq!(text.matches("End Site").count(), 5);
    assert_eq!(text.matches('{').count(), text.matches('}').count());
    let m = lines.iter().position(|l| *l == "MOTION").unwrap();
    assert_eq!(lines[m + 1], "Frames: 3");
    assert_eq!(lines[m + 2], "Frame Time: 0.008333333333333333");
    assert_eq!(lines.len(), m + 3 + 3);
    let channels: usize = lines[..m]
        .iter()
        .filter_map(|l| l.trim_start().strip_prefix("CHANNELS "))
        .map(|l| l.split(' ').next().unwrap().parse::<usize>().unwrap())
        .sum();
    assert_eq!(channels, CHANNEL_COUNT);
    assert_eq!(channels, 6 + 3 * 15);
    for l in &lines[m + 3..] {
        assert_eq!(l.split(' ').count(), CHANNEL_COUNT);
    }
    // The all-zero posture is the skeleton's rest pose: every channel exactly 0.
    assert_eq!(lines[m + 4], vec!["0"; CHANNEL_COUNT].join(" "));
    // Indentation is by tabs, one per level; no trailing whitespace.
    for l in &lines {
        assert!(!l.ends_with([' ', '\t']), "{l:?}");
        assert!(!l.trim_start_matches('\t').starts_with(' '), "{l:?}");
    }
    // Offsets: the middle finger's MCP from the model, its links along +y.
    let c = hand.chain(Digit::Middle);
    let b = c.base();
    let at = lines
        .iter()
        .position(|l| *l == "\tJOINT middle_mcp")
        .unwrap();
    assert_eq!(
        lines[at + 2],
        format!("\t\tOFFSET {} {} {}", b.x + 0.0, b.y, b.z + 0.0)
    );
    assert_eq!(lines[at + 4], "\t\tJOINT middle_pip");
    let l0 = c.links()[0];
    let o = c.frame()[0] * l0;
    assert_eq!(
        lines[at + 6],
        format!("\t\t\tOFFSET {} {} {}", o.x + 0.0, o.y, o.z + 0.0)
    );
}

#[test]
fn left_hand_offsets_are_mirrored() {
    let r = to_bvh_string(&Hand::average(Side::Right), &[], 100.0).unwrap();
    let l = to_bvh_string(&Hand::average(Side::Left), &[], 100.0).unwrap();
    let offsets = |t: &str| -> Vec<[f64; 3]> {
        t.lines()
            .filter_map(|l| l.trim_start().strip_prefix("OFFSET "))
            .map(|l| {
                let v: Vec<f64> = l.split(' ').map(|s| s.parse().unwrap()).collect();
                [v[0], v[1], v[2]]
            })
            .collect()
    };
    let (ro, lo) = (offsets(&r), offsets(&l));
    assert_eq!(ro.len(), 21);
    for (a, b) in ro.iter().zip(&lo) {
        assert_eq!([-a[0] + 0.0, a[1], a[2]], [b[0] + 0.0, b[1], b[2]]);
    }
    assert!(l.ends_with("MOTION\nFrames: 0\nFrame Time: 0.01\n"));
}

#[test]
fn bad_postures_and_rates_are_errors_and_write_nothing() {
    let hand = Hand::average(Side::Right);
    let good = hand.rest_posture(WristPose::default());
    let mut nan = good;
    nan.digits[2].flex[1] = f64::NAN;
    let e = to_bvh_string(&hand, &[good, nan], 100.0).unwrap_err();
    assert_eq!(
        e.to_string(),
        "row 1, column \"middle.flex1\": value NaN is not finite"
    );
    let mut inf = good;
    inf.wrist.translation.y = f64::INFINITY;
    assert!(matches!(
        to_bvh_string(&hand, &[inf], 100.0),
        Err(WriteError::NonFinite { row: 0, .. })
    ));
    let mut scaled = good;
    scaled.wrist.rotation = DQuat::from_xyzw(0.0, 0.0, 0.0, 2.0);
    assert!(matches!(
        to_bvh_string(&hand, &[scaled], 100.0),
        Err(WriteError::NotUnitRotation { row: 0, .. })
    ));
    for rate in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            to_bvh_string(&hand, &[good], rate),
            Err(WriteError::BadRate(_))
        ));
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("pose.bvh");
    let e = write_bvh(&path, &hand, &[nan], 100.0).unwrap_err();
    assert!(e.to_string().contains("pose.bvh: row 0"), "{e}");
    assert!(!path.exists());
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    write_bvh(&path, &hand, &[good], 100.0).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    assert_eq!(text, to_bvh_string(&hand, &[good], 100.0).unwrap());
}
