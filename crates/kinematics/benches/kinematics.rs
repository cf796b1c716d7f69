//! Benchmarks of forward and inverse kinematics (`cargo bench -p handpose-kinematics`).
//!
//! Inputs are made up front from a fixed grid of postures; see docs/benchmarks.md for the
//! figures and the budget (exact IK ≤ 200 ns per digit, whole hand ≤ 1 µs).

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use handpose_kinematics::glam::{DQuat, DVec3};
use handpose_kinematics::{Digit, DigitAngles, Hand, IkMode, MarkerSet, Posture, Side, WristPose};

/// 64 postures spread over the joint ranges (deterministic).
fn postures(h: &Hand) -> Vec<Posture> {
    let w = WristPose {
        translation: DVec3::new(100.0, -50.0, 800.0),
        rotation: DQuat::from_axis_angle(DVec3::new(0.3, 0.5, 0.8).normalize(), 0.9),
    };
    (0..64)
        .map(|k| {
            let f = |i: usize| ((k * 37 + i * 11) % 64) as f64 / 63.0;
            let mut p = h.rest_posture(w);
            for d in Digit::ALL {
                let c = h.chain(d);
                let l = c.limits();
                let lo = c.mid_solvable_min() + 0.05;
                p.digits[d.index()] = DigitAngles::coupled(
                    l.abd.min
                        + (l.abd.max - l.abd.min) * 0.8 * f(1)
                        + 0.1 * (l.abd.max - l.abd.min),
                    l.base.min + (l.base.max - l.base.min) * (0.1 + 0.8 * f(2)),
                    lo + (l.mid.max - lo) * 0.9 * f(3),
                    c.coupling(),
                );
            }
            p
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let h = Hand::average(Side::Right);
    let set = MarkerSet::builtin("glove13").unwrap();
    let ps = postures(&h);
    let tips: Vec<[Option<DVec3>; 5]> = ps
        .iter()
        .map(|p| {
            std::array::from_fn(|i| {
                Some(h.palm_to_world(&p.wrist, h.chain(Digit::ALL[i]).tip_marker(&p.digits[i])))
            })
        })
        .collect();

    let mut g = c.benchmark_group("fk");
    g.bench_function("joints", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % ps.len();
            black_box(h.joints(black_box(&ps[i])))
        })
    });
    g.bench_function("markers_glove13", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % ps.len();
            black_box(h.markers(black_box(&ps[i]), &set))
        })
    });
    g.finish();

    let mut g = c.benchmark_group("ik_digit");
    for mode in [IkMode::Paper, IkMode::Exact] {
        for d in [Digit::Thumb, Digit::Index] {
            g.bench_with_input(
                BenchmarkId::new(format!("{mode:?}"), d.name()),
                &d,
                |b, &d| {
                    let mut i = 0;
                    b.iter(|| {
                        i = (i + 1) % ps.len();
                        let t = tips[i][d.index()].unwrap();
                        black_box(
                            h.solve_digit(d, &ps[i].wrist, black_box(t), mode, None)
                                .unwrap(),
                        )
                    })
                },
            );
        }
    }
    g.finish();

    let mut g = c.benchmark_group("ik_hand");
    for mode in [IkMode::Paper, IkMode::Exact] {
        g.bench_with_input(
            BenchmarkId::new("wrist_given", format!("{mode:?}")),
            &mode,
            |b, &mode| {
                let mut i = 0;
                b.iter(|| {
                    i = (i + 1) % ps.len();
                    black_box(
                        h.solve(&ps[i].wrist, black_box(&tips[i]), mode, None)
                            .unwrap(),
                    )
                })
            },
        );
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
