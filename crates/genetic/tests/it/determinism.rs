//! Determinism is a contract: the same seed gives the same bits, sequential
//! or parallel, in rayon pools of any size.

use crate::common::{rastrigin, rosenbrock};
use handpose_genetic::{Bounds, GaParams, GaResult, minimize};

fn run(parallel: bool, seed: u64) -> GaResult {
    let b = Bounds::new(vec![-5.12, -5.12, -2.0], vec![5.12, 5.12, 2.0]).unwrap();
    let cfg = GaParams {
        parallel,
        seed,
        max_generations: 60,
        ..GaParams::default()
    }
    .validate(&b)
    .unwrap();
    let f = |x: &[f64]| rastrigin(&x[..2]) + rosenbrock(&x[1..]);
    minimize(f, &b, &cfg, &[vec![1.0, 1.0, 1.0]]).unwrap()
}

fn bits(r: &GaResult) -> (Vec<u64>, u64, Vec<u64>, usize, usize) {
    (
        r.best.iter().map(|v| v.to_bits()).collect(),
        r.best_value.to_bits(),
        r.history.iter().map(|v| v.to_bits()).collect(),
        r.generations,
        r.evaluations,
    )
}

#[test]
fn same_seed_same_bits() {
    for seed in [0, 1, 42] {
        assert_eq!(bits(&run(false, seed)), bits(&run(false, seed)));
    }
    assert_ne!(bits(&run(false, 0)), bits(&run(false, 1)));
}

#[test]
fn thread_count_determinism() {
    let reference = bits(&run(false, 7));
    for threads in [1, 2, 8] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let got = pool.install(|| bits(&run(true, 7)));
        assert_eq!(got, reference, "{threads} threads");
    }
}
