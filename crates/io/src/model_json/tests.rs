//! MODEL.json / TRUTH.json: exact round trips, the contract's fields, typed errors with
//! their position, and no panic on arbitrary input.

use super::*;
use handpose_kinematics::glam::{DQuat, DVec3};
use handpose_kinematics::{DigitAngles, WristPose};
use proptest::prelude::*;

fn model_with(side: Side, scales: [(f64, f64); 5]) -> HandModel {
    let mut m = HandModel::average(side);
    for d in Digit::ALL {
        let (s1, s2) = scales[d.index()];
        m.set_scale(d, s1, s2).unwrap();
    }
    m
}

fn some_postures(n: usize) -> Vec<Posture> {
    (0..n)
        .map(|i| {
            let t = i as f64;
            let mut p = Posture {
                wrist: WristPose::from_rotation_vector(
                    DVec3::new(1.5 * t, -20.0, 300.0 + t / 3.0),
                    DVec3::new(0.1 * t, -0.7, 0.25),
                ),
                ..Posture::default()
            };
            for (k, a) in p.digits.iter_mut().enumerate() {
                *a = DigitAngles::coupled(0.01 * k as f64, 0.1 * t, 0.2 + 0.05 * t, 2.0 / 3.0);
            }
            p.digits[0].mid_abd = 0.05;
            p
        })
        .collect()
}

/// The one error helper: parsing `text` fails with exactly `message`.
fn check_err(text: &str, message: &str) {
    match from_json_str(text) {
        Ok(_) => panic!("parsed, expected the error {message:?}"),
        Err(e) => assert_eq!(e.to_string(), message),
    }
}

fn valid_text() -> String {
    to_json_string(&HandModel::average_right(), None, None).unwrap()
}

/// `valid_text()` with one replacement (which must apply).
fn edited(from: &str, to: &str) -> String {
    let t = valid_text();
    assert!(t.contains(from), "{from:?} not in the file");
    t.replacen(from, to, 1)
}

#[test]
fn written_file_has_the_contract_fields() {
    let mut m = HandModel::average(Side::Left);
    m.set_scale(Digit::Ring, 0.9, 1.2).unwrap();
    let set = MarkerSet::builtin("glove13").unwrap();
    let text = to_json_string(&m, Some(&set), None).unwrap();
    let v: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["format"], FORMAT);
    assert_eq!(v["hand"], "left");
    for d in Digit::ALL {
        let (s1, s2) = m.scale(d);
        let (l1, l2) = m.segment_lengths_mm(d);
        assert_eq!(v["digits"][d.name()]["scales"], serde_json::json!([s1, s2]));
        assert_eq!(
            v["digits"][d.name()]["segment_lengths_mm"],
            serde_json::json!([l1, l2])
        );
    }
    assert_eq!(v["digits"]["ring"]["scales"], serde_json::json!([0.9, 1.2]));
    assert_eq!(v["model"]["name"], "average-right");
    assert_eq!(v["markerset"]["name"], "glove13");
    assert!(v.get("calibration").is_none());
    assert!(text.ends_with("}\n") && !text.contains('\r'));
    // The first keys come in the documented order.
    let pos = |k: &str| text.find(&format!("\"{k}\"")).unwrap();
    assert!(pos("format") < pos("hand") && pos("hand") < pos("digits"));
    assert!(pos("digits") < pos("model") && pos("model") < pos("markerset"));
}

#[test]
fn files_round_trip_through_the_path_api() {
    let dir = tempfile::tempdir().unwrap();
    let m = model_with(Side::Right, [(1.1, 0.9); 5]);
    let set = MarkerSet::builtin("dorsum3-tips").unwrap();
    let extra = serde_json::json!({"index": {"cost": 0.5, "verdict": "ok"}, "seed": 7});
    let path = dir.path().join("MODEL.json");
    write_model(&path, &m, Some(&set), Some(&extra)).unwrap();
    let back = read_model(&path).unwrap();
    assert_eq!(
        back,
        ModelFile {
            model: m.clone(),
            markerset: Some(set.clone()),
            extra: Some(extra)
        }
    );
    let s = read_scales(&path).unwrap();
    assert_eq!((s.side, s.scales), (Some(Side::Right), m.scales));

    let tpath = dir.path().join("TRUTH.json");
    let ps = some_postures(5);
    write_truth(&tpath, &m, Some(&set), 120.0, &ps).unwrap();
    let t = read_truth(&tpath).unwrap();
    assert_eq!(t.model, m);
    assert_eq!(t.markerset, Some(set.clone()));
    assert_eq!(t.rate_hz, 120.0);
    // A TRUTH.json is a MODEL.json too.
    let as_model = read_model(&tpath).unwrap();
    assert_eq!(as_model.model, m);
    assert_eq!(read_scales(&tpath).unwrap().scales, m.scales);
}

#[test]
fn truth_frames_follow_the_contract() {
    let m = HandModel::average_right();
    let ps = some_postures(3);
    let text = truth_to_json_string(&m, None, 50.0, &ps).unwrap();
    let v: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["rate_hz"], 50.0);
    let frames = v["frames"].as_array().unwrap();
    assert_eq!(frames.len(), 3);
    for (i, f) in frames.iter().enumerate() {
        assert_eq!(f["frame"], i);
        assert_eq!(f["time_s"], i as f64 / 50.0);
        let j = f["joints_deg"].as_object().unwrap();
        assert_eq!(j.len(), 27);
        let want = ps[i].to_dof_degrees();
        for (k, name) in DOF_NAMES.iter().enumerate() {
            assert_eq!(j[*name].as_f64().unwrap(), want[k], "{name}");
        }
    }
    // Written in DOF order, one line per frame.
    let line = text.lines().find(|l| l.contains("\"frame\":1,")).unwrap();
    let mut last = 0;
    for name in DOF_NAMES {
        let at = line.find(&format!("\"{name}\":")).unwrap();
        assert!(at > last, "{name} out of order");
        last = at;
    }
    assert!(text.ends_with("\n  ]\n}\n"));
    let empty = truth_to_json_string(&m, None, 50.0, &[]).unwrap();
    assert!(empty.ends_with("\"frames\": []\n}\n"));
    assert!(truth_from_json_str(&empty).unwrap().joints_deg.is_empty());
}

#[test]
fn a_scales_only_file_is_read_by_read_scales_not_read_model() {
    let text = r#"{ "hand": "right", "digits": {
        "thumb": { "scales": [1.0, 1.05] }, "index": { "scales": [0.9, 1.1] },
        "middle": { "scales": [1, 1] }, "ring": { "scales": [1.2, 0.8] },
        "little": { "scales": [0.75, 1.3], "segment_lengths_mm": [1, 2] } } }"#;
    let ScalesFile { side, scales: s } = scales_from_json_str(text).unwrap();
    assert_eq!(side, Some(Side::Right));
    assert_eq!(s.thumb, (1.0, 1.05));
    assert_eq!(s.little, (0.75, 1.3));
    let no_hand = text.replacen(r#""hand": "right","#, "", 1);
    assert_eq!(scales_from_json_str(&no_hand).unwrap().side, None);
    assert_eq!(
        from_json_str(text).unwrap_err().to_string(),
        "missing \"model\" (the whole hand model; a file of only \"hand\" and \"digits\" is read by read_scales)"
    );
    let out_of_range = text.replacen("[0.9, 1.1]", "[0.9, 3.5]", 1);
    assert_eq!(
        scales_from_json_str(&out_of_range).unwrap_err().to_string(),
        "index scale s2 must be in [0.5, 2], got 3.5"
    );
    let missing = text.replacen(r#""ring": { "scales": [1.2, 0.8] },"#, "", 1);
    let e = scales_from_json_str(&missing).unwrap_err().to_string();
    assert!(
        e.starts_with("line 4, column ") && e.ends_with("missing field `ring`"),
        "{e}"
    );
}

#[test]
fn errors_say_what_and_where() {
    check_err("", "line 1, column 0: EOF while parsing a value");
    check_err(
        "{\n  \"hand\": \"right\",\n  \"digits\": 12\n}",
        "line 3, column 14: invalid type: integer `12`, expected struct Digits",
    );
    check_err(
        "{ \"hand\": \"up\" }",
        "line 1, column 14: unknown variant `up`, expected `right` or `left`",
    );
    check_err(
        &edited("\"handpose-model/1\"", "\"handpose-model/9\""),
        "format \"handpose-model/9\" is not supported, expected \"handpose-model/1\"",
    );
    check_err(
        &edited("\"hand\": \"right\"", "\"hand\": \"left\""),
        "hand is left, but the model says right",
    );
    check_err(
        &edited(
            "\"scales\": [\n        1.0,\n        1.0\n      ]",
            "\"scales\": [1.0, 1.25]",
        ),
        "digits.thumb.scales is [1, 1.25], but the model says [1, 1]",
    );
    let e = from_json_str(&edited(
        "\"segment_lengths_mm\": [\n        46.435",
        "\"segment_lengths_mm\": [\n        46.5",
    ))
    .unwrap_err()
    .to_string();
    assert!(
        e.starts_with("digits.thumb.segment_lengths_mm is [46.5, "),
        "{e}"
    );
    check_err(
        &edited("\"coupling\": 0.8", "\"coupling\": 3.5"),
        "invalid model (thumb): coupling must be in [0, 2], got 3.5",
    );
    let huge = edited("\"coupling\": 0.8", "\"coupling\": 1e999");
    let e = from_json_str(&huge).unwrap_err().to_string();
    assert!(e.contains("number out of range"), "{e}");
    let set = MarkerSet::builtin("lien7").unwrap();
    let with_set = to_json_string(&HandModel::average_right(), Some(&set), None).unwrap();
    let dup = with_set.replacen("\"mcp3\"", "\"wrist\"", 1);
    assert_eq!(
        from_json_str(&dup).unwrap_err().to_string(),
        "invalid marker set \"lien7\", marker \"wrist\": name appears twice"
    );
}

#[test]
fn truth_errors_say_which_frame() {
    let m = HandModel::average_right();
    let text = truth_to_json_string(&m, None, 100.0, &some_postures(3)).unwrap();
    let t_err = |t: &str| truth_from_json_str(t).unwrap_err().to_string();
    assert_eq!(
        t_err(&text.replacen("\"frame\":2,", "\"frame\":5,", 1)),
        "frame 2: \"frame\" is 5, expected 2"
    );
    assert_eq!(
        t_err(&text.replacen("\"time_s\":0.01,", "\"time_s\":0.02,", 1)),
        "frame 1: \"time_s\" is 0.02, expected frame / rate_hz = 0.01"
    );
    let e = t_err(&text.replacen("\"index_dip_flex\"", "\"index_tip_flex\"", 1));
    assert!(
        e.starts_with("line ")
            && e.contains("unknown field `index_tip_flex`, expected one of `wrist_tx`"),
        "{e}"
    );
    let e = t_err(&text.replacen("\"wrist_ty\"", "\"wrist_tx\"", 1));
    assert!(e.ends_with("duplicate field `wrist_tx`"), "{e}");
    let e = t_err(&text.replacen("\"wrist_rz\":", "\"wrist_rz_\":", 1));
    assert!(e.contains("unknown field `wrist_rz_`"), "{e}");
    let e = t_err(&text.replacen("\"rate_hz\": 100.0", "\"rate_hz\": -100.0", 1));
    assert_eq!(e, "rate_hz must be finite and positive, got -100");
    let no_frames = to_json_string(&m, None, None).unwrap();
    assert!(t_err(&no_frames).contains("missing field `rate_hz`"));
}

#[test]
fn writing_refuses_what_json_cannot_hold_and_leaves_no_file() {
    let dir = tempfile::tempdir().unwrap();
    let m = HandModel::average_right();
    let mut ps = some_postures(3);
    ps[1].digits[3].flex[1] = f64::NAN;
    let path = dir.path().join("TRUTH.json");
    let e = write_truth(&path, &m, None, 100.0, &ps).unwrap_err();
    assert!(
        e.to_string().ends_with("TRUTH.json: frame 1, ring_pip_flex: value NaN is not finite (json has no nan or infinity)"),
        "{e}"
    );
    assert!(matches!(e, IoError::Json { .. }));
    assert!(!path.exists());
    let mut ps = some_postures(2);
    ps[0].wrist.translation.z = f64::INFINITY;
    assert!(matches!(
        truth_to_json_string(&m, None, 100.0, &ps),
        Err(JsonError::NonFinite {
            frame: 0,
            name: "wrist_tz",
            ..
        })
    ));
    let mut ps = some_postures(2);
    ps[1].wrist.rotation = DQuat::from_xyzw(0.0, 0.0, 0.0, 3.0);
    assert!(matches!(
        truth_to_json_string(&m, None, 100.0, &ps),
        Err(JsonError::Frame { index: 1, .. })
    ));
    assert!(matches!(
        truth_to_json_string(&m, None, 0.0, &[]),
        Err(JsonError::BadRate(_))
    ));
    let mut bad = m.clone();
    bad.digits.index.links_mm.0 = f64::NAN;
    let mpath = dir.path().join("MODEL.json");
    let e = write_model(&mpath, &bad, None, None).unwrap_err();
    assert!(
        e.to_string()
            .contains("MODEL.json: invalid model (index): links_mm"),
        "{e}"
    );
    assert!(!mpath.exists());
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn io_errors_carry_the_path() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("none.json");
    let e = read_model(&p).unwrap_err();
    assert!(matches!(e, IoError::Io { .. }) && e.path() == p);
    let bad = dir.path().join("bad.json");
    std::fs::write(&bad, b"{\n \"hand\": \"r\xffght\" }").unwrap();
    let e = read_scales(&bad).unwrap_err();
    assert_eq!(e.path(), bad);
    assert!(
        e.to_string()
            .ends_with("bad.json: line 2, column 12: invalid utf-8"),
        "{e}"
    );
    // A byte-order mark is skipped; positions count from after it.
    std::fs::write(&bad, "\u{feff}{ \"hand\": \"right\", \"digits\": 5 }").unwrap();
    let e = read_truth(&bad).unwrap_err().to_string();
    assert!(
        e.ends_with(
            "bad.json: line 1, column 30: invalid type: integer `5`, expected struct Digits"
        ),
        "{e}"
    );
}

fn scale() -> impl Strategy<Value = f64> {
    prop_oneof![0.5f64..=2.0, 0.7f64..1.3, Just(1.0)]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn model_round_trip_is_exact(
        side in prop::sample::select(vec![Side::Right, Side::Left]),
        scales in prop::array::uniform5((scale(), scale())),
        set in prop::option::of(prop::sample::select(vec!["lien7", "dorsum3-tips", "glove13"])),
        palm in prop::array::uniform3(-1e3f64..1e3),
        cost in prop::option::of(any::<f64>().prop_filter("finite", |v| v.is_finite())),
    ) {
        let m = model_with(side, scales);
        let set = set.map(|n| {
            let mut s = MarkerSet::builtin(n).unwrap();
            // A calibrated palm-marker placement: arbitrary bits must survive.
            if let Some(i) = s.palm_markers().first().copied() {
                s.markers[i].attach = handpose_kinematics::Attachment::Palm {
                    position_mm: (palm[0], palm[1], palm[2]),
                };
            }
            s
        });
        let extra = cost.map(|c| serde_json::json!({ "thumb": { "cost": c } }));
        let text = to_json_string(&m, set.as_ref(), extra.as_ref()).unwrap();
        let back = from_json_str(&text).unwrap();
        prop_assert_eq!(&back.model, &m);
        prop_assert_eq!(&back.markerset, &set);
        prop_assert_eq!(&back.extra, &extra);
        prop_assert_eq!(
            scales_from_json_str(&text).unwrap(),
            ScalesFile { side: Some(side), scales: m.scales }
        );
        // Writing what was read gives the same text.
        let again = to_json_string(&back.model, back.markerset.as_ref(), back.extra.as_ref()).unwrap();
        prop_assert_eq!(again, text);
    }

    #[test]
    fn truth_round_trip_is_exact(
        scales in prop::array::uniform5((scale(), scale())),
        dofs in prop::collection::vec(prop::array::uniform27(-3.0f64..3.0), 0..6),
        t in prop::collection::vec(prop::array::uniform3(-1e4f64..1e4), 6),
        rate in prop_oneof![Just(100.0), Just(120.0), 1.0f64..1000.0],
    ) {
        let m = model_with(Side::Left, scales);
        let ps: Vec<Posture> = dofs.iter().zip(&t).map(|(v, t)| {
            let mut v = *v;
            v[..3].copy_from_slice(t);
            Posture::from_dof(&v)
        }).collect();
        let text = truth_to_json_string(&m, None, rate, &ps).unwrap();
        let back = truth_from_json_str(&text).unwrap();
        prop_assert_eq!(&back.model, &m);
        prop_assert_eq!(back.rate_hz, rate);
        prop_assert_eq!(back.joints_deg.len(), ps.len());
        for (got, p) in back.joints_deg.iter().zip(&ps) {
            prop_assert_eq!(*got, p.to_dof_degrees());
        }
        for (q, p) in back.postures().iter().zip(&ps) {
            prop_assert!((q.wrist.translation - p.wrist.translation).length() == 0.0);
            prop_assert!(q.wrist.rotation.dot(p.wrist.rotation).abs() > 1.0 - 1e-12);
            for (a, b) in q.digits.iter().zip(&p.digits) {
                prop_assert!((a.abd - b.abd).abs() < 1e-12);
                prop_assert!((a.mid_abd - b.mid_abd).abs() < 1e-12);
                for k in 0..3 {
                    prop_assert!((a.flex[k] - b.flex[k]).abs() < 1e-12);
                }
            }
        }
        let again = truth_to_json_string(&back.model, None, back.rate_hz, &ps).unwrap();
        prop_assert_eq!(again, text);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..512)) {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("x.json");
        std::fs::write(&p, &bytes).unwrap();
        let _ = read_model(&p);
        let _ = read_truth(&p);
        let _ = read_scales(&p);
    }

    #[test]
    fn mutated_files_never_panic(
        edits in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..8),
        cut in any::<prop::sample::Index>(),
        truncate in any::<bool>(),
    ) {
        let text = truth_to_json_string(
            &HandModel::average_right(),
            Some(&MarkerSet::builtin("lien7").unwrap()),
            100.0,
            &some_postures(2),
        ).unwrap();
        let mut bytes = text.into_bytes();
        for (at, b) in &edits {
            let i = at.index(bytes.len());
            bytes[i] = *b;
        }
        if truncate {
            bytes.truncate(cut.index(bytes.len()));
        }
        if let Ok(t) = std::str::from_utf8(&bytes) {
            let _ = from_json_str(t);
            let _ = truth_from_json_str(t);
            let _ = scales_from_json_str(t);
        }
    }

    #[test]
    fn deep_nesting_is_an_error_not_a_stack_overflow(depth in 100usize..5000) {
        let text = format!(
            "{{\"hand\": \"right\", \"calibration\": {}{}}}",
            "[".repeat(depth),
            "]".repeat(depth)
        );
        prop_assert!(from_json_str(&text).is_err());
    }
}

/// The schema of `MODEL.json` is pinned: renaming a field of `HandModel` or `MarkerSet`
/// (or of anything they hold) must not change the file. If the model data itself changed
/// on purpose, regenerate the golden file with
/// `HANDPOSE_BLESS=1 cargo test -p handpose-io the_json_of_a_fixed_model_is_pinned`.
#[test]
fn the_json_of_a_fixed_model_is_pinned() {
    let golden_path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/golden/model_average_right_lien7.json");
    let text = to_json_string(
        &HandModel::average(Side::Right),
        Some(&MarkerSet::builtin("lien7").unwrap()),
        None,
    )
    .unwrap();
    if std::env::var_os("HANDPOSE_BLESS").is_some() {
        std::fs::write(&golden_path, &text).unwrap();
    }
    let golden = std::fs::read_to_string(&golden_path).unwrap();
    assert!(
        text == golden,
        "MODEL.json of the average right hand with lien7 differs from {}",
        golden_path.display()
    );
    let back = from_json_str(&golden).unwrap();
    assert_eq!(back.model, HandModel::average(Side::Right));
}

#[test]
fn a_base_slide_round_trips_and_is_absent_when_zero() {
    let rigid = HandModel::average(Side::Right);
    let text = to_json_string(&rigid, None, None).unwrap();
    assert!(
        !text.contains("base_slide_mm"),
        "a rigid model writes as before"
    );
    let mut m = rigid.clone();
    m.digits.middle.base_slide_mm = (-6.6, 0.25, -5.0);
    let text = to_json_string(&m, None, None).unwrap();
    assert_eq!(text.matches("base_slide_mm").count(), 1);
    let back: ModelFile = from_json_str(&text).unwrap();
    assert_eq!(back.model, m);
    // A file without the field (every file before it) reads as the rigid model.
    let old: ModelFile = from_json_str(&to_json_string(&rigid, None, None).unwrap()).unwrap();
    assert_eq!(old.model.digits.middle.base_slide_mm, (0.0, 0.0, 0.0));
    // Out of range is refused with the field's name.
    m.digits.ring.base_slide_mm = (40.0, 0.0, 0.0);
    let e = to_json_string(&m, None, None).unwrap_err().to_string();
    assert!(e.contains("base_slide_mm"), "{e}");
}
