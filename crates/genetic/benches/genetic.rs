//! Benchmarks: time per generation (p = 40, r = 20) on cheap 2-D and 3-D
//! objectives, and a full default `minimize` of the 2-D Rosenbrock function.
//!
//! Run: `cargo bench -p handpose-genetic -- --warm-up-time 1 --measurement-time 3`.
//!
//! Past results (2 shared cores, x86-64, first version):
//! - generation/sphere/p40_d2: 3.64 µs; generation/rotation3/p40_d3: 5.09 µs
//! - minimize/rosenbrock2/default: 547 µs (200 generations, 4040 evaluations)

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use handpose_genetic::{Bounds, Ga, GaParams, minimize};

type Objective = fn(&[f64]) -> f64;

fn sphere(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum()
}

/// A cheap stand-in for the wrist fit: misalignment of two unit vectors
/// rotated by Euler angles (x[0], x[1], x[2]).
fn rotation3(x: &[f64]) -> f64 {
    let (s0, c0) = x[0].sin_cos();
    let (s1, c1) = x[1].sin_cos();
    let (s2, c2) = x[2].sin_cos();
    let a = [c1 * c2, c1 * s2, -s1];
    let b = [s0 * s1 * c2 - c0 * s2, s0 * s1 * s2 + c0 * c2, s0 * c1];
    let ta = [0.36, 0.48, 0.8];
    let tb = [0.8, -0.6, 0.0];
    (0..3)
        .map(|i| (a[i] - ta[i]).powi(2) + (b[i] - tb[i]).powi(2))
        .sum()
}

fn rosenbrock(x: &[f64]) -> f64 {
    100.0 * (x[1] - x[0] * x[0]).powi(2) + (1.0 - x[0]).powi(2)
}

fn generation(c: &mut Criterion) {
    let mut group = c.benchmark_group("generation");
    let cases: [(&str, Objective, usize, f64); 2] = [
        ("sphere", sphere, 2, 5.12),
        ("rotation3", rotation3, 3, std::f64::consts::PI),
    ];
    for (name, f, dim, half) in cases {
        let bounds = Bounds::cube(dim, -half, half).unwrap();
        let params = GaParams {
            population: 40,
            replaced: 20,
            max_generations: usize::MAX, // no annealing during the benchmark
            stall_generations: None,
            seed: 1,
            ..GaParams::default()
        };
        let config = params.validate(&bounds).unwrap();
        let mut ga = Ga::new(f, &bounds, &config, &[]).unwrap();
        group.bench_with_input(
            BenchmarkId::new(name, format!("p{}_d{dim}", params.population)),
            &dim,
            |b, _| {
                b.iter(|| {
                    ga.step();
                    black_box(ga.best_value())
                })
            },
        );
    }
    group.finish();
}

fn full_minimize(c: &mut Criterion) {
    let mut group = c.benchmark_group("minimize");
    let bounds = Bounds::cube(2, -2.048, 2.048).unwrap();
    let config = GaParams::default().validate(&bounds).unwrap();
    group.bench_with_input(
        BenchmarkId::new("rosenbrock2", "default"),
        &config,
        |b, config| b.iter(|| black_box(minimize(rosenbrock, &bounds, config, &[]).unwrap())),
    );
    group.finish();
}

criterion_group!(benches, generation, full_minimize);
criterion_main!(benches);
