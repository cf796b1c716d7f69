//! Contract tests of handpose-synth: determinism, limits, noise, occlusions, unlabeled
//! frames, rate independence, the grasp's range of motion and bad parameters.

use handpose_kinematics::glam::{DQuat, DVec3};
use handpose_kinematics::{Digit, Hand, HandModel, Interval, MarkerSet, Side, WristPose};
use handpose_synth::{
    DEFAULT_SCALE_RANGE, LIMIT_MARGIN_DEG, Motion, MotionVariation, SynthError, SynthParams,
    Synthetic, generate, motion_posture, random_scales, subject,
};

/// A random subject of `side` wearing the shipped set `set`, recorded with `params`.
fn record(side: Side, set: &str, params: &SynthParams) -> Synthetic {
    let model = subject(
        &HandModel::average(side),
        &random_scales(params.seed, DEFAULT_SCALE_RANGE),
    )
    .unwrap();
    generate(&model, &MarkerSet::builtin(set).unwrap(), params).unwrap()
}

/// Every number of a recording as bits, in a fixed order.
fn bits(s: &Synthetic) -> Vec<u64> {
    let mut v = Vec::new();
    for p in &s.truth {
        v.extend(p.to_dof().iter().map(|x| x.to_bits()));
    }
    for f in &s.clean {
        v.extend(f.iter().flat_map(|p| p.to_array()).map(f64::to_bits));
    }
    for smp in s.labeled.samples() {
        match smp {
            Some(p) => v.extend(p.iter().map(|x| x.to_bits())),
            None => v.push(u64::MAX),
        }
    }
    for (pts, lab) in s.unlabeled.iter().zip(&s.unlabeled_truth) {
        v.extend(pts.iter().flatten().map(|x| x.to_bits()));
        v.extend(lab.iter().map(|l| l.map_or(u64::MAX - 1, |i| i as u64)));
    }
    v
}

fn busy(seed: u64) -> SynthParams {
    SynthParams {
        seed,
        frames: 120,
        rate_hz: 30.0,
        motion: Motion::Mixed,
        noise_mm: 0.8,
        occlusions: 6,
        ghosts: 6,
        ..SynthParams::default()
    }
}

#[test]
fn same_seed_same_bits_other_seed_other_bits() {
    let a = record(Side::Right, "glove13", &busy(11));
    let b = record(Side::Right, "glove13", &busy(11));
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(a, b);
    let c = record(Side::Right, "glove13", &busy(12));
    assert_ne!(bits(&a), bits(&c));
}

#[test]
fn ghost_count_does_not_change_the_noise_or_the_occlusions() {
    let a = record(Side::Right, "lien7", &busy(5));
    let b = record(
        Side::Right,
        "lien7",
        &SynthParams {
            ghosts: 40,
            ..busy(5)
        },
    );
    assert_eq!(a.labeled, b.labeled);
    assert_eq!(a.occlusion_intervals, b.occlusion_intervals);
}

#[test]
fn random_scales_are_in_range_and_plausibly_spread() {
    let (lo, hi) = DEFAULT_SCALE_RANGE;
    let mut all = Vec::new();
    let mut spreads = 0;
    for seed in 0..200 {
        let s = random_scales(seed, DEFAULT_SCALE_RANGE);
        let mut this = Vec::new();
        for d in Digit::ALL {
            let (s1, s2) = *s.get(d);
            assert!((lo..=hi).contains(&s1) && (lo..=hi).contains(&s2), "{seed}");
            this.extend([s1, s2]);
        }
        let (mn, mx) = this
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
        if mx - mn > 0.02 {
            spreads += 1; // the digits of one hand differ
        }
        all.extend(this);
        subject(&HandModel::average_right(), &s).unwrap();
    }
    let n = all.len() as f64;
    let mean = all.iter().sum::<f64>() / n;
    let sd = (all.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt();
    assert!((mean - 1.0).abs() < 0.02, "mean {mean}");
    assert!((0.04..0.12).contains(&sd), "sd {sd}");
    assert!(spreads > 150, "{spreads}");
    assert_ne!(
        random_scales(1, DEFAULT_SCALE_RANGE),
        random_scales(2, DEFAULT_SCALE_RANGE)
    );
    // A narrow range is respected.
    let s = random_scales(3, (0.9, 0.95));
    assert!(Digit::ALL.iter().all(|&d| {
        let (a, b) = *s.get(d);
        (0.9..=0.95).contains(&a) && (0.9..=0.95).contains(&b)
    }));
}

#[test]
fn every_motion_stays_inside_the_limits_with_coupled_last_joints() {
    let margin = LIMIT_MARGIN_DEG.to_radians() - 1e-9;
    for side in [Side::Right, Side::Left] {
        for seed in [0, 1, 2] {
            let model = subject(
                &HandModel::average(side),
                &random_scales(seed, DEFAULT_SCALE_RANGE),
            )
            .unwrap();
            let hand = Hand::new(model).unwrap();
            let v = MotionVariation::from_seed(seed);
            for motion in Motion::ALL {
                for k in 0..600 {
                    let t = k as f64 * 0.05;
                    let p = motion_posture(&hand, motion, t, &WristPose::default(), &v);
                    for d in Digit::ALL {
                        let c = hand.chain(d);
                        let a = p.digit(d);
                        let l = c.limits();
                        for (x, r) in [(a.abd, l.abd), (a.flex[0], l.base), (a.flex[1], l.mid)] {
                            let (lo, hi) = (r.min, r.max);
                            assert!(
                                x >= lo + margin && x <= hi - margin,
                                "{side:?} {motion:?} t={t} {d:?}: {} not in ({}, {})",
                                x.to_degrees(),
                                lo.to_degrees(),
                                hi.to_degrees()
                            );
                        }
                        assert_eq!(a.flex[2], c.coupling() * a.flex[1]);
                        assert_eq!(a.mid_abd, 0.0);
                    }
                }
            }
        }
    }
}

#[test]
fn motions_are_smooth_at_1khz() {
    let hand = Hand::average(Side::Right);
    let v = MotionVariation::from_seed(4);
    let w = WristPose::default();
    for motion in Motion::ALL {
        let mut prev = motion_posture(&hand, motion, 0.0, &w, &v).to_dof();
        for k in 1..12_000 {
            let cur = motion_posture(&hand, motion, k as f64 * 1e-3, &w, &v).to_dof();
            for (i, (a, b)) in prev.iter().zip(&cur).enumerate() {
                let step = if i < 3 { 0.5 } else { 0.005 }; // mm, rad per ms
                assert!(
                    (a - b).abs() < step,
                    "{motion:?} dof {i} at {k} ms: {a} -> {b}"
                );
            }
            prev = cur;
        }
    }
}

#[test]
fn labeled_is_fk_of_truth_plus_noise() {
    for set in ["lien7", "glove13"] {
        let quiet = record(
            Side::Left,
            set,
            &SynthParams {
                noise_mm: 0.0,
                ..busy(21)
            },
        );
        let hand = Hand::new(quiet.model.clone()).unwrap();
        for (k, p) in quiet.truth.iter().enumerate() {
            assert_eq!(hand.markers(p, &quiet.markerset), quiet.clean[k]);
            for (i, c) in quiet.clean[k].iter().enumerate() {
                let s = quiet.labeled.sample(k, i);
                if quiet.occluded[k][i] {
                    assert_eq!(s, None);
                } else {
                    assert_eq!(s, Some(c.to_array()));
                }
            }
        }
        // With noise: the residuals are Gaussian with the asked standard deviation.
        let noisy = record(Side::Left, set, &busy(21));
        assert_eq!(noisy.clean, quiet.clean);
        let mut res = Vec::new();
        for (k, f) in noisy.clean.iter().enumerate() {
            for (i, c) in f.iter().enumerate() {
                if let Some(p) = noisy.labeled.sample(k, i) {
                    res.extend((DVec3::from_array(p) - *c).to_array());
                }
            }
        }
        let n = res.len() as f64;
        let sd = (res.iter().map(|x| x * x).sum::<f64>() / n).sqrt();
        assert!((sd - 0.8).abs() < 0.05, "{set}: sd {sd}");
        assert!(res.iter().all(|x| x.abs() < 6.0 * 0.8));
    }
}

#[test]
fn occlusions_make_the_gaps_and_spare_the_first_and_last_frames() {
    let params = SynthParams {
        frames: 600,
        rate_hz: 60.0,
        occlusions: 12,
        occlusion_s: Interval::new(0.1, 0.5),
        ..busy(8)
    };
    let s = record(Side::Right, "glove13", &params);
    assert_eq!(s.occlusion_intervals.len(), 12);
    let gaps: usize = (0..s.labeled.marker_count())
        .map(|m| s.labeled.gap_intervals(m).len())
        .sum();
    assert_eq!(gaps, 12);
    for o in &s.occlusion_intervals {
        let len = o.frames.len();
        assert!((6..=30).contains(&len), "{o:?}");
        assert!(s.labeled.gap_intervals(o.marker).contains(&o.frames));
    }
    let last = params.frames - 1;
    assert!(s.labeled.frame(0).iter().all(Option::is_some));
    assert!(s.labeled.frame(last).iter().all(Option::is_some));
    for (k, row) in s.occluded.iter().enumerate() {
        for (i, &o) in row.iter().enumerate() {
            assert_eq!(o, s.labeled.sample(k, i).is_none());
        }
    }
    // Tips are occluded more often than the other markers (over many intervals).
    let many = record(
        Side::Right,
        "glove13",
        &SynthParams {
            frames: 3000,
            occlusions: 400,
            ..params
        },
    );
    let tips = many
        .occlusion_intervals
        .iter()
        .filter(|o| many.markerset.markers[o.marker].name.ends_with("_tip"))
        .count();
    // 5 tips of weight 3 against 8 markers of weight 1: 15/23 of the intervals.
    let frac = tips as f64 / many.occlusion_intervals.len() as f64;
    assert!((0.55..0.75).contains(&frac), "{frac}");
    // Short sequences: nothing to occlude between the first and the last frame.
    let two = record(
        Side::Right,
        "lien7",
        &SynthParams {
            frames: 2,
            ..params
        },
    );
    assert!(two.occlusion_intervals.is_empty());
}

#[test]
fn unlabeled_points_are_the_visible_markers_and_the_ghosts() {
    let params = SynthParams {
        ghosts: 9,
        ..busy(3)
    };
    let s = record(Side::Right, "dorsum3-tips", &params);
    let n = s.markerset.markers.len();
    assert_eq!(s.unlabeled[0].len(), n);
    for (i, l) in s.unlabeled_truth[0].iter().enumerate() {
        assert_eq!(*l, Some(i));
        assert_eq!(Some(s.unlabeled[0][i]), s.labeled.sample(0, i));
    }
    let mut shuffled = 0;
    for k in 1..params.frames {
        let (pts, lab) = (&s.unlabeled[k], &s.unlabeled_truth[k]);
        assert_eq!(pts.len(), lab.len());
        let mut seen = vec![false; n];
        let mut ghosts = 0;
        for (p, l) in pts.iter().zip(lab) {
            match l {
                Some(i) => {
                    assert!(!seen[*i], "marker {i} twice in frame {k}");
                    seen[*i] = true;
                    assert_eq!(s.labeled.sample(k, *i), Some(*p));
                }
                None => {
                    ghosts += 1;
                    let d = DVec3::from_array(*p) - s.truth[k].wrist.translation;
                    assert!(d.length() < 1000.0);
                }
            }
        }
        for (i, &v) in seen.iter().enumerate() {
            assert_eq!(v, !s.occluded[k][i], "frame {k} marker {i}");
        }
        // 9 ghosts: 3 persistent distractors plus 0..=6 transient points.
        assert!((3..=9).contains(&ghosts), "{ghosts}");
        let mut canonical: Vec<Option<usize>> =
            lab.iter().filter(|l| l.is_some()).copied().collect();
        canonical.sort();
        canonical.resize(lab.len(), None);
        if *lab != canonical {
            shuffled += 1;
        }
    }
    assert!(shuffled > 100, "{shuffled}");
}

#[test]
fn persistent_ghosts_move_slowly() {
    // 3 ghosts: one persistent distractor and up to two transient points; some ghost of every frame lies within a few mm of one of the previous frame's.
    let s = record(
        Side::Right,
        "lien7",
        &SynthParams {
            ghosts: 3,
            noise_mm: 0.0,
            ..busy(9)
        },
    );
    for k in 2..s.unlabeled.len() {
        let ghosts = |f: usize| -> Vec<DVec3> {
            s.unlabeled[f]
                .iter()
                .zip(&s.unlabeled_truth[f])
                .filter(|(_, l)| l.is_none())
                .map(|(p, _)| DVec3::from_array(*p))
                .collect()
        };
        let (a, b) = (ghosts(k - 1), ghosts(k));
        let near = b.iter().any(|p| a.iter().any(|q| (*p - *q).length() < 5.0));
        assert!(near, "frame {k}");
    }
}

#[test]
fn rates_sample_the_same_motion() {
    let slow = SynthParams {
        frames: 31,
        rate_hz: 10.0,
        ..busy(6)
    };
    let fast = SynthParams {
        frames: 3001,
        rate_hz: 1000.0,
        ..busy(6)
    };
    let a = record(Side::Right, "lien7", &slow);
    let b = record(Side::Right, "lien7", &fast);
    for k in 0..slow.frames {
        let (pa, pb) = (a.truth[k].to_dof(), b.truth[100 * k].to_dof());
        for (x, y) in pa.iter().zip(&pb) {
            assert!((x - y).abs() < 1e-12, "frame {k}: {x} vs {y}");
        }
        for (x, y) in a.clean[k].iter().zip(&b.clean[100 * k]) {
            assert!((*x - *y).length() < 1e-9);
        }
    }
}

#[test]
fn a_grasp_flexes_mcp_and_pip_of_every_finger_by_30_degrees() {
    for seed in 0..5 {
        let s = record(
            Side::Right,
            "lien7",
            &SynthParams {
                seed,
                frames: 300,
                rate_hz: 100.0,
                motion: Motion::Grasp,
                ..SynthParams::default()
            },
        );
        for d in Digit::ALL {
            for j in 0..2 {
                let v: Vec<f64> = s.truth.iter().map(|p| p.digit(d).flex[j]).collect();
                let range = v.iter().cloned().fold(f64::MIN, f64::max)
                    - v.iter().cloned().fold(f64::MAX, f64::min);
                let need = if d.is_thumb() { 25.0 } else { 30.0 };
                assert!(
                    range.to_degrees() > need,
                    "seed {seed} {d:?} joint {j}: {}°",
                    range.to_degrees()
                );
            }
        }
        // The wrist moves: some translation and rotation within ±30 mm and ±20° per axis.
        let start = SynthParams::default().wrist_start;
        let mut max_t: f64 = 0.0;
        for p in &s.truth {
            let d = p.wrist.translation - start.translation;
            assert!(d.abs().max_element() <= 30.0 + 1e-9);
            let r = p.wrist.rotation_vector();
            assert!(r.abs().max_element() <= 20f64.to_radians() + 1e-9);
            max_t = max_t.max(d.length());
        }
        assert!(max_t > 5.0, "{max_t}");
    }
}

#[test]
fn bad_parameters_are_rejected_with_their_values() {
    let model = HandModel::average_right();
    let set = MarkerSet::builtin("lien7").unwrap();
    let ok = SynthParams::default();
    let cases: Vec<(SynthParams, &str)> = vec![
        (SynthParams { frames: 0, ..ok }, "got 0"),
        (
            SynthParams {
                rate_hz: f64::NAN,
                ..ok
            },
            "NaN",
        ),
        (SynthParams { rate_hz: 0.5, ..ok }, "0.5"),
        (
            SynthParams {
                noise_mm: -1.0,
                ..ok
            },
            "-1",
        ),
        (
            SynthParams {
                noise_mm: f64::INFINITY,
                ..ok
            },
            "inf",
        ),
        (
            SynthParams {
                occlusion_s: Interval::new(0.3, 0.1),
                ..ok
            },
            "(0.3, 0.1)",
        ),
        (
            SynthParams {
                occlusion_s: Interval::new(0.0, 0.1),
                ..ok
            },
            "(0, 0.1)",
        ),
        (SynthParams { ghosts: 5000, ..ok }, "5000"),
        (
            SynthParams {
                occlusions: usize::MAX,
                ..ok
            },
            "occlusions",
        ),
        (
            SynthParams {
                wrist_start: WristPose {
                    translation: DVec3::ZERO,
                    rotation: DQuat::from_xyzw(0.0, 0.0, 0.0, 2.0),
                },
                ..ok
            },
            "rotation",
        ),
    ];
    for (p, needle) in cases {
        let e = generate(&model, &set, &p).unwrap_err();
        assert!(e.to_string().contains(needle), "{e} lacks {needle}");
        assert_eq!(p.validate().unwrap_err().to_string(), e.to_string());
    }
    let empty = MarkerSet {
        name: "none".into(),
        markers: vec![],
    };
    assert!(matches!(
        generate(&model, &empty, &ok),
        Err(SynthError::EmptyMarkerSet(_))
    ));
    let huge = SynthParams {
        frames: handpose_synth::MAX_FRAMES,
        ghosts: 1000,
        ..ok
    };
    assert!(matches!(
        generate(&model, &set, &huge),
        Err(SynthError::TooLarge { .. })
    ));
    let mut bad = model.clone();
    bad.scales.index = (9.0, 1.0);
    assert!(matches!(
        generate(&bad, &set, &ok),
        Err(SynthError::Kinematics(_))
    ));
}
