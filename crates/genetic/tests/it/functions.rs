//! Success rates on standard test functions over 20 seeds with the default
//! parameters (p = 40, r = 20, 200 generations, about 4000 evaluations), and a
//! comparison with pure random search at the same number of evaluations.
//!
//! Measured (seeds 0..20, debug-test profile, x86-64):
//!
//! | function   | dim | box            | success threshold | successes | median GA | median random |
//! |------------|-----|----------------|-------------------|-----------|-----------|---------------|
//! | sphere     | 2   | [-5.12, 5.12]  | f < 1e-6          | 20/20     | 5.7e-20   | 1.4e-2        |
//! | sphere     | 6   | [-5.12, 5.12]  | f < 1e-3          | 20/20     | 4.0e-7    | 3.4e0         |
//! | rosenbrock | 2   | [-2.048, 2.048]| f < 1e-3          | 20/20     | 4.2e-19   | 7.5e-3        |
//! | rosenbrock | 3   | [-2.048, 2.048]| f < 1e-1          | 19/20     | 1.5e-5    | 6.7e-1        |
//! | rosenbrock | 4   | [-2.048, 2.048]| f < 1             | 19/20     | 2.6e-1    | 5.2e0         |
//! | rastrigin  | 2   | [-5.12, 5.12]  | f < 1e-2          | 20/20     | 0         | 1.3e0         |
//! | rastrigin  | 3   | [-5.12, 5.12]  | f < 1e-2          | 16/20     | 3.1e-12   | 4.7e0         |
//! | rastrigin  | 4   | [-5.12, 5.12]  | f < 1e-2          | 8/20      | 9.9e-1    | 1.2e1         |
//! | ackley     | 2   | [-32.768, ..]  | f < 1e-2          | 20/20     | 3.5e-9    | 3.3e0         |
//! | ackley     | 4   | [-32.768, ..]  | f < 1e-2          | 20/20     | 9.6e-5    | 8.6e0         |
//! | ackley     | 6   | [-32.768, ..]  | f < 1e-2          | 19/20     | 6.0e-3    | 1.4e1         |
//!
//! The asserted minimum counts leave a margin of one to three runs below these.
//! A 20-generation GA followed by `refine` on 2-D Rosenbrock: 20/20 below 1e-10 (asserted: at least 18).

use crate::common::{Problem, ackley, median, random_search, rastrigin, rosenbrock, run, sphere};
use handpose_genetic::{GaParams, RefineParams, refine};

const SEEDS: u64 = 20;

fn problem(name: &'static str, dim: usize) -> Problem {
    let (f, half_width): (fn(&[f64]) -> f64, f64) = match name {
        "sphere" => (sphere, 5.12),
        "rosenbrock" => (rosenbrock, 2.048),
        "rastrigin" => (rastrigin, 5.12),
        _ => (ackley, 32.768),
    };
    Problem {
        name,
        f,
        dim,
        half_width,
    }
}

/// Runs 20 seeds; asserts at least `min_ok` runs below `threshold` and a GA
/// median below the random-search median at the same evaluation counts.
fn check(name: &'static str, dim: usize, threshold: f64, min_ok: usize) {
    let problem = problem(name, dim);
    let params = GaParams::default();
    let mut ga = Vec::new();
    let mut rs = Vec::new();
    for seed in 0..SEEDS {
        let r = run(&problem, &params, seed);
        assert!(problem.bounds().contains(&r.best));
        rs.push(random_search(&problem, r.evaluations, seed + 1000));
        ga.push(r.best_value);
    }
    let ok = ga.iter().filter(|&&v| v < threshold).count();
    println!(
        "{name} {dim}-D: {ok}/20 < {threshold:e}, median ga {:.1e}, median random {:.1e}",
        median(&ga),
        median(&rs)
    );
    assert!(ok >= min_ok, "{name} {dim}-D: {ok}/20 < {threshold:e}");
    assert!(
        median(&ga) < median(&rs),
        "{name} {dim}-D: ga median {} vs random {}",
        median(&ga),
        median(&rs)
    );
}

#[test]
fn sphere_2d() {
    check("sphere", 2, 1e-6, 20);
}

#[test]
fn sphere_6d() {
    check("sphere", 6, 1e-3, 20);
}

#[test]
fn rosenbrock_2d() {
    check("rosenbrock", 2, 1e-3, 18);
}

#[test]
fn rosenbrock_3d() {
    check("rosenbrock", 3, 1e-1, 17);
}

#[test]
fn rosenbrock_4d() {
    check("rosenbrock", 4, 1.0, 16);
}

#[test]
fn rastrigin_2d() {
    check("rastrigin", 2, 1e-2, 18);
}

#[test]
fn rastrigin_3d() {
    check("rastrigin", 3, 1e-2, 13);
}

#[test]
fn rastrigin_4d() {
    check("rastrigin", 4, 1e-2, 5);
}

#[test]
fn ackley_2d() {
    check("ackley", 2, 1e-2, 19);
}

#[test]
fn ackley_4d() {
    check("ackley", 4, 1e-2, 18);
}

#[test]
fn ackley_6d() {
    check("ackley", 6, 1e-2, 16);
}

/// A short GA (20 generations) polished by `refine` reaches the Rosenbrock minimum.
#[test]
fn short_ga_then_refine_on_rosenbrock() {
    let problem = problem("rosenbrock", 2);
    let b = problem.bounds();
    let short = GaParams {
        max_generations: 20,
        ..GaParams::default()
    };
    let mut ok = 0;
    for seed in 0..SEEDS {
        let r = run(&problem, &short, seed);
        let p = refine(rosenbrock, &b, &r.best, &RefineParams::default()).unwrap();
        assert!(p.best_value <= r.best_value);
        assert!(b.contains(&p.best));
        if p.best_value < 1e-10 {
            ok += 1;
        }
    }
    println!("short ga + refine: {ok}/20");
    assert!(ok >= 18, "{ok}/20");
}
