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

/// At the paper's 10 Hz a tip that hides next to its neighbours never keeps one of their
/// points (the second pass predicts every marker in the re-fit wrist; a tip whose chain
/// cannot hold a point far from its prediction gives it up).
#[test]
fn a_hidden_tip_does_not_keep_a_neighbours_point_at_10_hz() {
    let set = MarkerSet::builtin("glove13").unwrap();
    let params = SynthParams {
        seed: 11,
        frames: 300,
        rate_hz: 10.0,
        motion: Motion::Mixed,
        noise_mm: 0.3,
        ..SynthParams::default()
    };
    let syn = generate(&common::subject_model(params.seed), &set, &params).unwrap();
    let index = |name: &str| set.markers.iter().position(|m| m.name == name).unwrap();
    let hidden = [
        (index("middle_tip"), 40..60),
        (index("ring_tip"), 100..115),
        (index("index_tip"), 160..180),
        (index("little_tip"), 220..240),
    ];
    let mut tracker =
        Tracker::new(syn.model.clone(), set.clone(), TrackerParams::default()).unwrap();
    tracker.push_labeled(0.0, syn.labeled.frame(0)).unwrap();
    let (mut wrong, mut run, mut longest) = (0, vec![0usize; set.markers.len()], 0);
    for k in 1..syn.labeled.frame_count() {
        // Points in marker order (each point's true marker kept), the hidden ones left out.
        let mut points: Vec<[f64; 3]> = Vec::new();
        let mut truth: Vec<usize> = Vec::new();
        for (i, s) in syn.labeled.frame(k).iter().enumerate() {
            if let Some(p) = s
                && !hidden.iter().any(|(m, r)| *m == i && r.contains(&k))
            {
                points.push(*p);
                truth.push(i);
            }
        }
        let e = tracker.push_unlabeled(k as f64 / 10.0, &points).unwrap();
        for (i, m) in e.markers.iter().enumerate() {
            match m.point {
                Some(j) if truth[j] != i => {
                    wrong += 1;
                    run[i] += 1;
                    longest = longest.max(run[i]);
                }
                _ => run[i] = 0,
            }
        }
    }
    assert!(longest <= 2, "a wrong label kept {longest} frames");
    assert!(wrong <= 3, "{wrong} wrong labels");
}
