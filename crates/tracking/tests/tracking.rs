//! The tracker on synthetic sequences with ground truth: truth reproduced, occlusion and
//! reappearance, ghosts, determinism, parallel runs.

mod common;

use handpose_kinematics::MarkerSet;
use handpose_synth::{Motion, SynthParams, generate};
use handpose_tracking::{
    Event, MarkerStatus, PoseEstimate, Tracker, TrackerParams, WristSource, track_labeled,
};
use rayon::prelude::*;

fn synth(set: &str, params: SynthParams) -> handpose_synth::Synthetic {
    let ms = MarkerSet::builtin(set).unwrap();
    generate(&common::subject_model(params.seed), &ms, &params).unwrap()
}

fn max_angle_error_deg(syn: &handpose_synth::Synthetic, est: &[PoseEstimate]) -> f64 {
    let mut worst = 0.0f64;
    for (e, t) in est.iter().zip(&syn.truth) {
        let (a, b) = (e.posture.to_dof(), t.to_dof());
        for k in 6..27 {
            worst = worst.max((a[k] - b[k]).abs().to_degrees());
        }
    }
    worst
}

/// 150 noise-free glove13 frames at 100 Hz of `motion` (seed 3).
fn noise_free_glove13(motion: Motion) -> handpose_synth::Synthetic {
    synth(
        "glove13",
        SynthParams {
            seed: 3,
            frames: 150,
            rate_hz: 100.0,
            motion,
            noise_mm: 0.0,
            ..SynthParams::default()
        },
    )
}

#[test]
fn noise_free_labeled_glove13_reproduces_the_truth() {
    for motion in [Motion::Grasp, Motion::Mixed] {
        let syn = noise_free_glove13(motion);
        // The markers alone: the synthetic truth abducts flexed fingers, which the default
        // flexed-abduction prior pulls toward zero (the next test).
        let params = TrackerParams {
            abduction_flexed_mm: 0.0,
            ..TrackerParams::default()
        };
        let est = track_labeled(&syn.model, &syn.markerset, &syn.labeled, &params).unwrap();
        assert!(est.iter().all(|e| e.wrist == WristSource::Rigid));
        let worst = max_angle_error_deg(&syn, &est);
        assert!(worst < 1e-4, "{motion:?}: worst angle error {worst}°");
        for (e, t) in est.iter().zip(&syn.truth) {
            assert!((e.posture.wrist.translation - t.wrist.translation).length() < 1e-6);
            assert!(e.fit_error.unwrap() < 1e-9);
        }
    }
}

#[test]
fn noise_free_glove13_with_the_flexed_abduction_prior_stays_close() {
    // The default prior moves a flexed finger's abduction toward zero by at most about a
    // degree where the synthetic truth abducts it (measured 1.26°, little finger, Grasp),
    // and its tips by about 0.1 mm (fit error 0.0015).
    for motion in [Motion::Grasp, Motion::Mixed] {
        let syn = noise_free_glove13(motion);
        let est = track_labeled(
            &syn.model,
            &syn.markerset,
            &syn.labeled,
            &TrackerParams::default(),
        )
        .unwrap();
        let worst = max_angle_error_deg(&syn, &est);
        assert!(worst < 1.5, "{motion:?}: worst angle error {worst}°");
        assert!(est.iter().all(|e| e.fit_error.unwrap() < 0.003));
    }
}

#[test]
fn noise_free_labeled_lien7_is_close() {
    // The paper's set: the wrist swing comes from the modGA (the middle finger's true
    // abduction of about 2° is what the alignment measure cannot see).
    let syn = synth(
        "lien7",
        SynthParams {
            seed: 3,
            frames: 100,
            rate_hz: 100.0,
            motion: Motion::Grasp,
            noise_mm: 0.0,
            ..SynthParams::default()
        },
    );
    let est = track_labeled(
        &syn.model,
        &syn.markerset,
        &syn.labeled,
        &TrackerParams::default(),
    )
    .unwrap();
    assert!(est.iter().all(|e| e.wrist == WristSource::Genetic));
    let (angles, wrist) = common::angle_errors(&syn, &est);
    assert!(
        angles < 4.0 && wrist < 5.0,
        "mean errors: digits {angles}°, wrist {wrist}°"
    );
    for e in &est {
        assert!(e.fit_error.unwrap() < 0.01);
    }
}

#[test]
fn occlusion_is_predicted_and_reappearance_observed() {
    let syn = synth(
        "glove13",
        SynthParams {
            seed: 5,
            frames: 60,
            rate_hz: 100.0,
            ..SynthParams::default()
        },
    );
    let set = &syn.markerset;
    let tip = set.index_of("index_tip").unwrap();
    let mut tracker =
        Tracker::new(syn.model.clone(), set.clone(), TrackerParams::default()).unwrap();
    for k in 0..60 {
        let mut s = syn.labeled.frame(k).to_vec();
        let hidden = (20..35).contains(&k);
        if hidden {
            s[tip] = None;
        }
        let e = tracker.push_labeled(k as f64 / 100.0, &s).unwrap();
        let m = &e.markers[tip];
        if hidden {
            assert_eq!(m.status, MarkerStatus::Predicted, "frame {k}");
            let err = (handpose_kinematics::glam::DVec3::from_array(m.position.unwrap())
                - syn.clean[k][tip])
                .length();
            assert!(err < 15.0, "frame {k}: predicted {err} mm off");
        } else {
            assert_eq!(m.status, MarkerStatus::Observed);
            assert_eq!(m.position, s[tip]);
        }
        assert_eq!(
            e.events.contains(&Event::Disappeared { marker: tip }),
            k == 20
        );
        assert_eq!(
            e.events.contains(&Event::Reappeared { marker: tip }),
            k == 35
        );
    }
}

#[test]
fn a_marker_unsupported_for_too_long_is_missing() {
    let syn = synth(
        "glove13",
        SynthParams {
            seed: 6,
            frames: 30,
            rate_hz: 10.0,
            ..SynthParams::default()
        },
    );
    let set = &syn.markerset;
    let config = TrackerParams {
        max_prediction_s: 0.5,
        ..TrackerParams::default()
    };
    let mut tracker = Tracker::new(syn.model.clone(), set.clone(), config).unwrap();
    let ring: Vec<usize> = set.markers_of(handpose_kinematics::Digit::Ring);
    for k in 0..30 {
        let mut s = syn.labeled.frame(k).to_vec();
        if k >= 5 {
            for &i in &ring {
                s[i] = None;
            }
        }
        let e = tracker.push_labeled(k as f64 / 10.0, &s).unwrap();
        let want = if k < 5 {
            MarkerStatus::Observed
        } else if k as f64 / 10.0 - 0.4 <= 0.5 + 1e-9 {
            MarkerStatus::Predicted
        } else {
            MarkerStatus::Missing
        };
        for &i in &ring {
            assert_eq!(e.markers[i].status, want, "frame {k}");
            assert_eq!(
                e.markers[i].position.is_some(),
                want != MarkerStatus::Missing
            );
        }
    }
}

#[test]
fn ghosts_are_rejected() {
    let syn = synth(
        "glove13",
        SynthParams {
            seed: 7,
            frames: 200,
            rate_hz: 100.0,
            motion: Motion::Mixed,
            ghosts: 3,
            ..SynthParams::default()
        },
    );
    let est = common::run_unlabeled(&syn, 100.0, &TrackerParams::default());
    let mut ghosts = 0;
    for (k, e) in est.iter().enumerate().skip(1) {
        for (j, t) in syn.unlabeled_truth[k].iter().enumerate() {
            let rejected = e.events.contains(&Event::GhostRejected { point: j });
            assert_eq!(rejected, t.is_none(), "frame {k}, point {j}");
            ghosts += usize::from(t.is_none());
        }
    }
    assert!(ghosts > 200, "the sequence has ghosts ({ghosts})");
    let (c, t) = common::identification(&syn, &est);
    assert_eq!(c, t);
}

#[test]
fn deterministic_and_parallel_runs_agree() {
    let seqs: Vec<_> = [11u64, 12, 13]
        .iter()
        .map(|&seed| {
            common::soma(
                if seed == 12 { "lien7" } else { "glove13" },
                10.0,
                5.0,
                seed,
                Motion::Mixed,
            )
        })
        .collect();
    let config = TrackerParams {
        seed: 9,
        ..TrackerParams::default()
    };
    let run = |s: &handpose_synth::Synthetic| common::run_unlabeled(s, 10.0, &config);
    let seq: Vec<_> = seqs.iter().map(run).collect();
    let again: Vec<_> = seqs.iter().map(run).collect();
    let par: Vec<_> = seqs.par_iter().map(run).collect();
    let bits = |v: &Vec<Vec<PoseEstimate>>| -> Vec<u64> {
        v.iter()
            .flatten()
            .flat_map(|e| {
                e.posture.to_dof().map(f64::to_bits).into_iter().chain(
                    e.markers
                        .iter()
                        .flat_map(|m| m.position.unwrap_or([0.0; 3]).map(f64::to_bits)),
                )
            })
            .collect()
    };
    assert_eq!(bits(&seq), bits(&again));
    assert_eq!(bits(&seq), bits(&par));
    assert_eq!(seq, par);
}

/// A tracker can move to another thread (also asserted statically in the crate).
const _: fn() = || {
    fn assert_send<T: Send>() {}
    assert_send::<Tracker>();
    assert_send::<PoseEstimate>();
};
