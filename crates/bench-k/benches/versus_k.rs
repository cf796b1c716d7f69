//! handpose's closed-form IK against `k`'s `JacobianIkSolver` on the same finger chains and
//! targets (`cargo bench -p handpose-bench-k`). Before timing, prints each solver's tip
//! error and success rate over the targets.

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion};
use handpose_bench_k::KFinger;
use handpose_kinematics::glam::DVec3;
use handpose_kinematics::{Digit, DigitAngles, Hand, IkMode, Side};

/// 256 reachable tip targets of a digit, in the right-hand palm frame (fixed grid, no RNG).
fn targets(h: &Hand, d: Digit) -> Vec<DVec3> {
    let c = h.chain(d);
    let l = c.limits();
    (0..256)
        .map(|k| {
            let f = |i: u64| ((k as u64 * 2654435761 + i * 40503) % 1000) as f64 / 999.0;
            let lo = c.mid_solvable_min() + 0.03;
            let a = DigitAngles::coupled(
                l.abd.min + 0.05 + (l.abd.max - l.abd.min - 0.1) * f(1),
                l.base.min + 0.05 + (l.base.max - l.base.min - 0.1) * f(2),
                lo + (l.mid.max - 0.02 - lo) * f(3),
                c.coupling(),
            );
            c.tip_marker(&a)
        })
        .collect()
}

fn accuracy(h: &Hand) {
    println!("tip error over 256 targets (mm): solver, digit, success, mean, max");
    for d in [Digit::Thumb, Digit::Index] {
        let ts = targets(h, d);
        let c = h.chain(d);
        for mode in [IkMode::Exact, IkMode::Paper] {
            let polys = Some(h.chain_polys(d));
            let errs: Vec<f64> = ts
                .iter()
                .map(|&t| c.solve(t, mode, polys, None).unwrap().residual_mm)
                .collect();
            let mean = errs.iter().sum::<f64>() / errs.len() as f64;
            let max = errs.iter().cloned().fold(0.0, f64::max);
            println!(
                "handpose {mode:?}, {}, 256/256, {mean:.2e}, {max:.2e}",
                d.name()
            );
        }
        for tol in [1.0, 0.1] {
            let kf = KFinger::new(h, d, tol);
            let mut errs = Vec::new();
            for t in &ts {
                if let Some(r) = kf.solve(t.to_array()) {
                    errs.push((DVec3::from_array(r) - *t).length());
                }
            }
            let mean = errs.iter().sum::<f64>() / errs.len().max(1) as f64;
            let max = errs.iter().cloned().fold(0.0, f64::max);
            println!(
                "k JacobianIkSolver tol {tol} mm, {}, {}/256, {mean:.2e}, {max:.2e}",
                d.name(),
                errs.len()
            );
        }
    }
}

fn bench(c: &mut Criterion) {
    let h = Hand::average(Side::Right);
    let mut g = c.benchmark_group("versus_k");
    for d in [Digit::Thumb, Digit::Index] {
        let ts = targets(&h, d);
        let chain = h.chain(d);
        let polys = Some(h.chain_polys(d));
        for (name, mode) in [
            ("handpose_exact", IkMode::Exact),
            ("handpose_paper", IkMode::Paper),
        ] {
            g.bench_with_input(BenchmarkId::new(name, d.name()), &d, |b, _| {
                let mut i = 0;
                b.iter(|| {
                    i = (i + 1) % ts.len();
                    black_box(chain.solve(black_box(ts[i]), mode, polys, None).unwrap())
                })
            });
        }
        for tol in [1.0, 0.1] {
            let kf = KFinger::new(&h, d, tol);
            g.bench_with_input(
                BenchmarkId::new(format!("k_jacobian_tol_{tol}mm"), d.name()),
                &d,
                |b, _| {
                    let mut i = 0;
                    b.iter(|| {
                        i = (i + 1) % ts.len();
                        black_box(kf.solve(black_box(ts[i].to_array())))
                    })
                },
            );
        }
    }
    g.finish();
}

fn main() {
    let h = Hand::average(Side::Right);
    accuracy(&h);
    let mut c = Criterion::default().configure_from_args();
    bench(&mut c);
    c.final_summary();
}
