//! The page of the real excerpt (fixtures/hand_embodiment/recording_excerpt.tsv), tracked
//! with the average hand: the fit error recomputed from the written tables is the tracker's,
//! the embedded data is what markers.csv says, and the page stays within the size budget
//! (≤ 10 MB for the 6000 frames of the whole recording).

use std::path::Path;

use handpose::io::tables::{JointTable, MarkerEstimate, MarkerTable};
use handpose::kinematics::{Hand, HandModel, Side};
use handpose::pipeline::{self, TrackOptions};
use handpose_view::{ViewInput, decode_f32, fit_errors, html, payload_json, postures};

fn tracked() -> pipeline::Tracked {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/hand_embodiment/recording_excerpt.tsv");
    let seq = pipeline::strip_prefixes(&pipeline::load_markers(&path, None).unwrap());
    let set = pipeline::resolve_markerset(None, seq.names()).unwrap();
    let model = HandModel::average(Side::Right);
    pipeline::track(&seq, &model, &set, &TrackOptions::default(), &mut |_| {}).unwrap()
}

/// The tables as `track` writes them and `view DIR` reads them back.
fn through_files(t: &pipeline::Tracked) -> (JointTable, MarkerTable) {
    let dir = tempfile::tempdir().unwrap();
    let (j, m) = (
        dir.path().join("joints.csv"),
        dir.path().join("markers.csv"),
    );
    pipeline::joint_table(t).write_file(&j).unwrap();
    pipeline::marker_table(t).write_file(&m).unwrap();
    (
        JointTable::parse(&std::fs::read(j).unwrap()).unwrap(),
        MarkerTable::parse(&std::fs::read(m).unwrap()).unwrap(),
    )
}

#[test]
fn recomputed_fit_error_is_the_trackers() {
    let t = tracked();
    let (joints, markers) = through_files(&t);
    let hand = Hand::new(t.hand.model().clone()).unwrap();
    let fit = fit_errors(&hand, &t.markerset, &postures(&joints).unwrap(), &markers);
    assert_eq!(fit.len(), t.estimates.len());
    let mut compared = 0;
    for (k, (a, e)) in fit.iter().zip(&t.estimates).enumerate() {
        match (a, e.fit_error) {
            (Some(a), Some(b)) => {
                assert!(
                    (a - b).abs() <= 1e-9 * b.max(1e-3),
                    "frame {k}: {a} vs the tracker's {b}"
                );
                compared += 1;
            }
            (None, None) => {}
            other => panic!("frame {k}: {other:?}"),
        }
    }
    assert!(compared > 700, "only {compared} frames with a fit error");
}

#[test]
fn embedded_markers_are_markers_csv_and_the_page_is_small() {
    let t = tracked();
    let (joints, markers) = through_files(&t);
    let input =
        ViewInput::new("excerpt", t.hand.model(), &joints, &markers).with_markerset(&t.markerset);
    let v: serde_json::Value = serde_json::from_str(&payload_json(&input).unwrap()).unwrap();
    let n = markers.frames.len();
    let m = markers.names.len();
    assert_eq!(v["frames"], n);
    let pos = decode_f32(v["data"]["markers"].as_str().unwrap()).unwrap();
    assert_eq!(pos.len(), n * m * 3);
    let mut predicted = 0;
    for (k, row) in markers.frames.iter().enumerate() {
        for (i, e) in row.iter().enumerate() {
            let p = &pos[(k * m + i) * 3..(k * m + i) * 3 + 3];
            match e {
                MarkerEstimate::Missing => assert!(p.iter().all(|x| x.is_nan())),
                MarkerEstimate::Observed(q) | MarkerEstimate::Predicted(q) => {
                    predicted += matches!(e, MarkerEstimate::Predicted(_)) as usize;
                    for a in 0..3 {
                        assert!(
                            (f64::from(p[a]) - q[a]).abs() < 1e-4,
                            "frame {k} marker {i}"
                        );
                    }
                }
            }
        }
    }
    assert!(predicted > 0, "the excerpt has gaps");
    // Events: one disappearance per gap start, as markers.csv shows it.
    let gone = v["events"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e["kind"] == "disappeared")
        .count();
    assert!(gone > 0);
    let page = html(&input).unwrap();
    let per_frame = page.len() as f64 / n as f64;
    assert!(
        per_frame * 6000.0 <= 10e6,
        "{per_frame:.0} bytes per frame: 6000 frames would exceed 10 MB"
    );
}
