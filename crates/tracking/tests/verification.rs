//! Identification checked against the model: a point of another object that a marker's own
//! track takes while the marker hides is given up once its digit's chain cannot hold it.

mod common;

use handpose_kinematics::MarkerSet;
use handpose_synth::{Motion, SynthParams, generate};
use handpose_tracking::{Event, Tracker, TrackerParams};

#[test]
fn a_point_stolen_from_another_object_is_given_up() {
    let set = MarkerSet::builtin("glove13").unwrap();
    let params = SynthParams {
        seed: 4,
        frames: 400,
        rate_hz: 100.0,
        motion: Motion::Mixed,
        noise_mm: 0.1,
        ..SynthParams::default()
    };
    let syn = generate(&common::subject_model(params.seed), &set, &params).unwrap();
    let marker = set
        .markers
        .iter()
        .position(|m| m.name == "index_middle")
        .unwrap();
    let (hide_from, hide_to) = (100, 300);
    // A point of another object where the marker was when it hid, drifting away at
    // 50 mm/s (so that the marker's own world track follows it).
    let start = syn.labeled.frame(hide_from - 1)[marker].unwrap();
    let mut tracker =
        Tracker::new(syn.model.clone(), set.clone(), TrackerParams::default()).unwrap();
    let first: Vec<_> = syn.labeled.frame(0).to_vec();
    tracker.push_labeled(0.0, &first).unwrap();
    let (mut stolen, mut reidentified) = (0, false);
    for k in 1..syn.labeled.frame_count() {
        let mut points: Vec<[f64; 3]> = Vec::new();
        for (i, s) in syn.labeled.frame(k).iter().enumerate() {
            if let Some(p) = s
                && !(i == marker && (hide_from..hide_to).contains(&k))
            {
                points.push(*p);
            }
        }
        let drift = 0.5 * k.saturating_sub(hide_from - 1) as f64;
        let decoy_index = points.len();
        points.push([start[0] + drift, start[1], start[2]]);
        let e = tracker.push_unlabeled(k as f64 / 100.0, &points).unwrap();
        if e.markers[marker].point == Some(decoy_index) {
            stolen += 1;
        }
        reidentified |= e.events.contains(&Event::Reidentified { marker });
    }
    assert!(
        reidentified,
        "no re-identification of the marker (decoy kept {stolen} frames)"
    );
    assert!(stolen < 100, "the decoy was kept for {stolen} frames");
}
