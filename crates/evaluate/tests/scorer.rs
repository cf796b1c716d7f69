//! The injected-gap scorer counts what it should: synthetic cases with known answers.

use handpose_evaluate::{
    BaselineParams, Baselines, Causal, Gap, Given, MarkerKind, Offline, apply_gaps,
    doubtful_labels, gap_errors, identification, inject_gaps, late_reappearances, wrong_runs,
};
use handpose_kinematics::Digit;
use handpose_kinematics::glam::{DQuat, DVec3};
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// `markers` markers over `frames` frames, each on its own smooth path, all observed.
fn paths(frames: usize, markers: usize) -> Vec<Vec<Option<DVec3>>> {
    (0..frames)
        .map(|k| {
            (0..markers)
                .map(|i| {
                    let t = k as f64 * 0.05 + i as f64;
                    Some(DVec3::new(
                        t.sin() * 30.0 + 10.0 * i as f64,
                        t.cos() * 20.0,
                        0.3 * t,
                    ))
                })
                .collect()
        })
        .collect()
}

fn kinds(markers: usize) -> Vec<Option<MarkerKind>> {
    (0..markers)
        .map(|i| {
            Some(if i % 2 == 0 {
                MarkerKind::Tip
            } else {
                MarkerKind::Link
            })
        })
        .collect()
}

/// Gaps drawn by the injector (which the other tests also check).
fn gaps_for(
    truth: &[Vec<Option<DVec3>>],
    count: usize,
    lo: usize,
    hi: usize,
    seed: u64,
) -> Vec<Gap> {
    let candidates: Vec<usize> = (0..truth[0].len()).collect();
    inject_gaps(
        truth,
        &candidates,
        count,
        lo,
        hi,
        &mut ChaCha8Rng::seed_from_u64(seed),
    )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// Every gap is of an allowed length, inside the sequence, away from frame 0, on a
    /// marker observed in it and either side of it, and apart from the marker's other gaps;
    /// the draw is deterministic.
    #[test]
    fn injected_gaps_follow_the_protocol(seed in 0u64..1000, count in 1usize..40,
                                         lo in 1usize..6, extra in 0usize..20,
                                         holes in proptest::collection::vec((0usize..300, 0usize..4), 0..30)) {
        let mut truth = paths(300, 4);
        for (k, i) in &holes {
            truth[*k][*i] = None;
        }
        let hi = lo + extra;
        let gaps = gaps_for(&truth, count, lo, hi, seed);
        prop_assert!(gaps.len() <= count);
        prop_assert_eq!(&gaps, &gaps_for(&truth, count, lo, hi, seed));
        for g in &gaps {
            prop_assert!((lo..=hi).contains(&g.len));
            prop_assert!(g.start >= 1 && g.start + g.len < 300);
            prop_assert!(truth[g.start - 1..=g.start + g.len].iter().all(|f| f[g.marker].is_some()));
            for h in gaps.iter().filter(|h| h.marker == g.marker && *h != g) {
                prop_assert!(g.start + g.len < h.start || h.start + h.len < g.start);
            }
        }
        // The corrupted data lack exactly the hidden samples.
        let corrupted = apply_gaps(&truth, &gaps);
        let hidden: usize = gaps.iter().map(|g| g.len).sum();
        let lost = truth.iter().flatten().filter(|s| s.is_some()).count()
            - corrupted.iter().flatten().filter(|s| s.is_some()).count();
        prop_assert_eq!(lost, hidden);
    }

    /// A perfect predictor scores 0; a constant offset scores exactly its length in every
    /// statistic, kind and bucket; frames without a prediction are counted, not scored.
    #[test]
    fn gap_error_of_known_predictions(seed in 0u64..1000, ox in -5.0f64..5.0, oy in -5.0f64..5.0,
                                      oz in -5.0f64..5.0, drop in 0usize..3) {
        let truth = paths(400, 6);
        let gaps = gaps_for(&truth, 30, 3, 30, seed);
        prop_assume!(!gaps.is_empty());
        let hidden: usize = gaps.iter().map(|g| g.len).sum();
        let exact: Vec<Vec<Option<DVec3>>> =
            gaps.iter().map(|g| g.frames().map(|k| truth[k][g.marker]).collect()).collect();
        let e = gap_errors(&gaps, &kinds(6), &truth, &exact);
        prop_assert_eq!(e.all.count, hidden);
        prop_assert_eq!(e.tip.count + e.link.count, hidden);
        prop_assert_eq!((e.all.mean, e.all.median, e.all.p95, e.all.max), (0.0, 0.0, 0.0, 0.0));
        prop_assert_eq!(e.buckets.iter().map(|b| b.gaps).sum::<usize>(), gaps.len());

        let offset = DVec3::new(ox, oy, oz);
        let d = offset.length();
        let mut shifted: Vec<Vec<Option<DVec3>>> = exact
            .iter()
            .map(|g| g.iter().map(|p| p.map(|p| p + offset)).collect())
            .collect();
        // Drop the first `drop` predictions of the first gap.
        let dropped = drop.min(gaps[0].len);
        for p in shifted[0].iter_mut().take(dropped) {
            *p = None;
        }
        let e = gap_errors(&gaps, &kinds(6), &truth, &shifted);
        prop_assert_eq!(e.unpredicted, dropped);
        prop_assert_eq!(e.all.count, hidden - dropped);
        for s in [e.all, e.tip, e.link].iter().filter(|s| s.count > 0) {
            for v in [s.mean, s.median, s.p95, s.max] {
                prop_assert!((v - d).abs() < 1e-9, "{v} vs {d}");
            }
        }
        for b in &e.buckets {
            prop_assert!([3, 11, 21].contains(&b.min_len));
            if b.error_mm.count > 0 {
                prop_assert!((b.error_mm.mean - d).abs() < 1e-9);
            }
        }
    }

    /// A swap of two markers' points for `k` frames: 2k wrong, a wrong run of exactly k, two
    /// runs listed; a distractor taken by a hidden marker for `j` frames: j more wrong, no
    /// point missed or lost.
    #[test]
    fn label_swaps_and_stolen_points(frames in 20usize..200, a in 0usize..5, b in 0usize..5,
                                     start in 1usize..100, k in 1usize..50, j in 1usize..10) {
        prop_assume!(a != b);
        let markers = 5;
        let visible = vec![vec![true; markers]; frames];
        let mut given: Vec<Vec<Given>> =
            (0..frames).map(|_| (0..markers).map(Given::Marker).collect()).collect();
        let start = start.min(frames - 1);
        let end = (start + k).min(frames);
        for f in &mut given[start..end] {
            f[a] = Given::Marker(b);
            f[b] = Given::Marker(a);
        }
        let none = vec![vec![false; markers]; frames];
        let id = identification(&visible, &none, &given, 1);
        let k = end - start;
        prop_assert_eq!(id.points, (frames - 1) * markers);
        prop_assert_eq!(id.wrong, 2 * k);
        prop_assert_eq!(id.correct, id.points - 2 * k);
        prop_assert_eq!(id.missed, 0);
        prop_assert_eq!(id.longest_wrong_run, k);
        let runs = wrong_runs(&given, &none, 1);
        prop_assert_eq!(runs.len(), 2);
        prop_assert!(runs.iter().all(|r| r.len == k && r.start == start));

        // Marker c hidden for j frames at the start, and given a distractor there.
        let c = (0..markers).find(|c| *c != a && *c != b).unwrap();
        let mut visible = visible;
        let hide = 1..(1 + j).min(frames);
        for f in hide.clone() {
            visible[f][c] = false;
            given[f][c] = Given::Distractor;
        }
        let id2 = identification(&visible, &none, &given, 1);
        prop_assert_eq!(id2.points, id.points - hide.len());
        prop_assert_eq!(id2.missed, 0);
        prop_assert_eq!(id2.wrong, 2 * k + hide.len());
        // Reappearance after the hidden frames: identified (given its own point).
        prop_assert_eq!(id2.reappearances, usize::from(hide.end < frames));
        prop_assert_eq!(id2.reappearances_identified, id2.reappearances);
        prop_assert!(late_reappearances(&visible, &none, &given, 1).is_empty());
        // Not given its point there: late, listed with its frame.
        if hide.end < frames {
            given[hide.end][c] = Given::Nothing;
            let id3 = identification(&visible, &none, &given, 1);
            prop_assert_eq!(id3.reappearances_identified, 0);
            prop_assert_eq!(late_reappearances(&visible, &none, &given, 1), vec![(hide.end, c)]);
        }
    }

    /// Two digits, each a tip and a link marker whose distance sweeps 50–60 mm; in `far`
    /// frames (fewer than 1 % of them) digit A's tip is 15 mm past its range: exactly those frames' two samples of
    /// digit A are doubtful; a marker given such a point is neither right nor wrong, and
    /// the frame is no reappearance of the tip.
    #[test]
    fn doubtful_labels_are_the_far_ones_and_unscored(frames in 400usize..800, seed in 0u64..1000,
                                                     far_n in 1usize..4) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        // Three frames apart at least, so no hidden frame is a far one.
        let far: Vec<usize> = rand::seq::index::sample(&mut rng, (frames - 2) / 3, far_n)
            .into_iter()
            .map(|k| 3 * k + 2)
            .collect();
        let truth: Vec<Vec<Option<DVec3>>> = (0..frames)
            .map(|k| {
                let d = 55.0 + 5.0 * (k as f64 * 0.1).sin();
                let da = if far.contains(&k) { 75.0 } else { d };
                let base = DVec3::new(k as f64, 0.0, 0.0);
                vec![
                    Some(base + DVec3::new(0.0, da, 0.0)),
                    Some(base),
                    Some(base + DVec3::new(30.0, d, 0.0)),
                    Some(base + DVec3::new(30.0, 0.0, 0.0)),
                ]
            })
            .collect();
        let kinds = kinds(4);
        let digit_of = [Digit::Middle, Digit::Middle, Digit::Ring, Digit::Ring].map(Some);
        let doubtful = doubtful_labels(&truth, &kinds, &digit_of);
        for (k, row) in doubtful.iter().enumerate() {
            let f = far.contains(&k);
            prop_assert_eq!(row.clone(), vec![f, f, false, false], "frame {}", k);
        }
        // Digit B's tip takes digit A's doubtful tip point in the far frames (A's tip gets
        // nothing there); A's tip is hidden in the frame before each.
        let mut visible = vec![vec![true; 4]; frames];
        let mut given: Vec<Vec<Given>> =
            (0..frames).map(|_| (0..4).map(Given::Marker).collect()).collect();
        for &k in &far {
            given[k][2] = Given::Marker(0);
            given[k][0] = Given::Nothing;
            visible[k - 1][0] = false;
            given[k - 1][0] = Given::Nothing;
        }
        let id = identification(&visible, &doubtful, &given, 1);
        let hidden: usize = visible[1..].iter().filter(|f| !f[0]).count();
        let doubtful_n = 2 * far.len();
        prop_assert_eq!(id.doubtful, doubtful_n);
        prop_assert_eq!(id.points, (frames - 1) * 4 - hidden - doubtful_n);
        prop_assert_eq!(id.wrong, 0);
        // B's own tip point went unlabeled in the far frames.
        prop_assert_eq!(id.missed, far.len());
        prop_assert_eq!(id.correct, id.points - far.len());
        // A reappearance only where a hidden frame is followed by a scorable one.
        let reappear = (2..frames).filter(|&k| !visible[k - 1][0] && !far.contains(&k)).count();
        prop_assert_eq!(id.reappearances, reappear);
        prop_assert_eq!(late_reappearances(&visible, &doubtful, &given, 1).len(),
                        id.reappearances - id.reappearances_identified);
        prop_assert!(wrong_runs(&given, &doubtful, 1).is_empty());
        let none = vec![vec![false; 4]; frames];
        prop_assert_eq!(wrong_runs(&given, &none, 1).len(), far.len());
    }

    /// Markers rigidly attached to a moving hand: holding them in the hand frame and every
    /// hand-frame baseline predicts them exactly; a marker moving at constant velocity in the
    /// world under a still hand is predicted exactly by linear interpolation, the spline
    /// and PCHIP.
    #[test]
    fn baselines_exact_where_their_model_holds(seed in 0u64..1000, w in 0.0f64..0.05) {
        let frames = 300;
        // Palm markers 0..3, digit markers 3..7.
        let local = [
            DVec3::new(0.0, 60.0, 20.0), DVec3::new(-15.0, 20.0, 20.0), DVec3::new(15.0, 20.0, 20.0),
            DVec3::new(-30.0, 120.0, 0.0), DVec3::new(-10.0, 150.0, 0.0),
            DVec3::new(10.0, 140.0, 0.0), DVec3::new(30.0, 110.0, 0.0),
        ];
        let rigid: Vec<Vec<Option<DVec3>>> = (0..frames)
            .map(|k| {
                let t = k as f64;
                let q = DQuat::from_rotation_z(w * t) * DQuat::from_rotation_x(0.5 * w * t);
                let x = DVec3::new(100.0 + t, 50.0 * (0.01 * t).sin(), 0.0);
                local.iter().map(|p| Some(x + q * *p)).collect()
            })
            .collect();
        let truth = rigid;
        let candidates: Vec<usize> = (3..7).collect();
        let gaps = inject_gaps(&truth, &candidates, 20, 3, 30, &mut ChaCha8Rng::seed_from_u64(seed));
        prop_assume!(!gaps.is_empty());
        let corrupted = apply_gaps(&truth, &gaps);
        let kinds: Vec<Option<MarkerKind>> = (0..7).map(|i| (i >= 3).then_some(MarkerKind::Tip)).collect();
        let base = Baselines::new(&corrupted, 100.0, &[0, 1, 2], &candidates, BaselineParams::default());
        prop_assert!(base.hand_frames().available);
        for (which, preds) in base.causal(&gaps) {
            let e = gap_errors(&gaps, &kinds, &truth, &preds);
            prop_assert!(e.all.max < 1e-6, "{:?}: {}", which, e.all.max);
        }
        for (which, preds) in base.offline(&gaps) {
            if matches!(which, Offline::PchipHand | Offline::RidgePchip) {
                let e = gap_errors(&gaps, &kinds, &truth, &preds);
                prop_assert!(e.all.max < 1e-6, "{:?}: {}", which, e.all.max);
            }
        }

        // A still hand, one digit marker sliding at constant velocity in the world.
        let v = DVec3::new(0.3, -0.2, 0.1);
        let slide: Vec<Vec<Option<DVec3>>> = (0..frames)
            .map(|k| {
                local
                    .iter()
                    .enumerate()
                    .map(|(i, p)| Some(if i == 4 { *p + v * k as f64 } else { *p }))
                    .collect()
            })
            .collect();
        let gaps = inject_gaps(&slide, &[4], 10, 3, 30, &mut ChaCha8Rng::seed_from_u64(seed));
        prop_assume!(!gaps.is_empty());
        let corrupted = apply_gaps(&slide, &gaps);
        let base = Baselines::new(&corrupted, 100.0, &[0, 1, 2], &candidates, BaselineParams::default());
        for (which, preds) in base.offline(&gaps) {
            if which != Offline::RidgePchip {
                let e = gap_errors(&gaps, &kinds, &slide, &preds);
                prop_assert!(e.all.max < 1e-6, "{:?}: {}", which, e.all.max);
            }
        }
        // The undamped hold is off by exactly the distance travelled since the last sighting.
        let causal = base.causal(&gaps);
        let hold = &causal.iter().find(|(c, _)| *c == Causal::HoldHand).unwrap().1;
        for (g, p) in gaps.iter().zip(hold) {
            for (j, p) in p.iter().enumerate() {
                let err = (p.unwrap() - slide[g.start + j][4].unwrap()).length();
                prop_assert!((err - v.length() * (j + 1) as f64).abs() < 1e-6);
            }
        }
    }
}

/// The causal ridge regression recovers a marker that is an exact linear function of the
/// others in the hand frame, from the frames before the gap alone.
#[test]
fn causal_ridge_is_exact_for_a_linear_hand() {
    let frames = 400;
    let data: Vec<Vec<Option<DVec3>>> = (0..frames)
        .map(|k| {
            let t = k as f64 * 0.07;
            let a = DVec3::new(t.sin() * 20.0, t.cos() * 10.0, (0.3 * t).sin() * 5.0);
            let b = DVec3::new(
                (0.5 * t).cos() * 15.0,
                (1.3 * t).sin() * 8.0,
                (0.7 * t).cos() * 3.0,
            );
            vec![
                Some(DVec3::new(0.0, 60.0, 20.0)),
                Some(DVec3::new(-15.0, 20.0, 20.0)),
                Some(DVec3::new(15.0, 20.0, 20.0)),
                Some(a),
                Some(b),
                Some(DVec3::new(5.0, 1.0, -2.0) + a * 0.5 - b * 0.25),
            ]
        })
        .collect();
    let gaps = vec![Gap {
        start: 300,
        marker: 5,
        len: 25,
    }];
    let corrupted = apply_gaps(&data, &gaps);
    let params = BaselineParams {
        ridge_mm2: 0.0,
        ..BaselineParams::default()
    };
    let base = Baselines::new(&corrupted, 100.0, &[0, 1, 2], &[3, 4, 5], params);
    let kinds = vec![
        None,
        None,
        None,
        Some(MarkerKind::Tip),
        Some(MarkerKind::Tip),
        Some(MarkerKind::Link),
    ];
    let causal = base.causal(&gaps);
    let ridge = &causal.iter().find(|(c, _)| *c == Causal::Ridge).unwrap().1;
    let e = gap_errors(&gaps, &kinds, &data, ridge);
    assert!(e.all.max < 1e-6, "ridge error {}", e.all.max);
    let hold = &causal
        .iter()
        .find(|(c, _)| *c == Causal::HoldHand)
        .unwrap()
        .1;
    assert!(gap_errors(&gaps, &kinds, &data, hold).all.mean > 0.5);
}
