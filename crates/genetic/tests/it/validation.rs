//! Every error variant is reachable; arbitrary parameters, bounds and
//! objectives never panic.

use handpose_genetic::{Bounds, GaError, GaParams, MAX_GENES, RefineParams, minimize, refine};
use proptest::prelude::*;

fn unit(dim: usize) -> Bounds {
    Bounds::cube(dim, 0.0, 1.0).unwrap()
}

fn params_err(p: GaParams) -> GaError {
    p.validate(&unit(2)).unwrap_err()
}

#[test]
fn bounds_errors() {
    assert_eq!(Bounds::new(vec![], vec![]), Err(GaError::EmptyBounds));
    assert_eq!(
        Bounds::new(vec![0.0], vec![1.0, 2.0]),
        Err(GaError::BoundsLength { lower: 1, upper: 2 })
    );
    for (lo, hi) in [
        (1.0, 0.0),
        (f64::NAN, 1.0),
        (0.0, f64::INFINITY),
        (-1e308, 1e308),
    ] {
        let e = Bounds::new(vec![0.0, lo], vec![1.0, hi]).unwrap_err();
        assert!(
            matches!(e, GaError::InvalidBound { index: 1, .. }),
            "{lo} {hi}: {e}"
        );
    }
    let e = Bounds::new(vec![2.0], vec![1.0]).unwrap_err();
    assert_eq!(
        e.to_string(),
        "invalid bound 0: [2, 1] (must be finite, lower <= upper, finite width)"
    );
    // Zero width is allowed.
    assert!(Bounds::new(vec![1.0], vec![1.0]).is_ok());
}

#[test]
fn parameter_errors() {
    let d = GaParams::default;
    assert_eq!(
        params_err(GaParams {
            population: 0,
            ..d()
        }),
        GaError::ZeroPopulation
    );
    assert!(matches!(
        params_err(GaParams {
            population: MAX_GENES,
            ..d()
        }),
        GaError::PopulationTooLarge { dim: 2, .. }
    ));
    for (population, replaced) in [(40, 0), (40, 40), (1, 1)] {
        assert_eq!(
            params_err(GaParams {
                population,
                replaced,
                ..d()
            }),
            GaError::ReplacedOutOfRange {
                replaced,
                population
            }
        );
    }
    assert_eq!(
        params_err(GaParams {
            replaced: 41,
            ..d()
        })
        .to_string(),
        "replaced must be in [1, population - 1] = [1, 39], got 41"
    );
    let e = params_err(GaParams {
        crossover_rate: 1.5,
        ..d()
    });
    assert_eq!(
        e,
        GaError::RateOutOfRange {
            name: "crossover_rate",
            value: 1.5
        }
    );
    assert_eq!(e.to_string(), "crossover_rate must be in [0, 1], got 1.5");
    assert!(matches!(
        params_err(GaParams {
            mutation_rate: f64::NAN,
            ..d()
        }),
        GaError::RateOutOfRange {
            name: "mutation_rate",
            ..
        }
    ));
    for (p, name) in [
        (
            GaParams {
                mutation_scale: -1.0,
                ..d()
            },
            "mutation_scale",
        ),
        (
            GaParams {
                stall_tolerance: f64::INFINITY,
                ..d()
            },
            "stall_tolerance",
        ),
        (
            GaParams {
                distinct_tolerance: f64::NAN,
                ..d()
            },
            "distinct_tolerance",
        ),
        (
            GaParams {
                target: Some(f64::NAN),
                ..d()
            },
            "target",
        ),
    ] {
        assert!(
            matches!(params_err(p), GaError::InvalidParameter { name: n, .. } if n == name),
            "{name}"
        );
    }
    assert_eq!(
        params_err(GaParams {
            tournament: 0,
            ..d()
        }),
        GaError::ZeroCount { name: "tournament" }
    );
    assert_eq!(
        params_err(GaParams {
            stall_generations: Some(0),
            ..d()
        }),
        GaError::ZeroCount {
            name: "stall_generations"
        }
    );
}

#[test]
fn seed_and_dimension_errors() {
    let b = unit(2);
    let cfg = GaParams::default().validate(&b).unwrap();
    let f = |x: &[f64]| x[0];
    assert_eq!(
        minimize(f, &unit(3), &cfg, &[]).unwrap_err(),
        GaError::ConfigDimension {
            config: 2,
            bounds: 3
        }
    );
    assert_eq!(
        minimize(f, &b, &cfg, &vec![vec![0.5, 0.5]; 41]).unwrap_err(),
        GaError::TooManySeeds {
            seeds: 41,
            population: 40
        }
    );
    assert_eq!(
        minimize(f, &b, &cfg, &[vec![0.5, 0.5], vec![0.5]]).unwrap_err(),
        GaError::SeedDimension {
            index: 1,
            expected: 2,
            found: 1
        }
    );
    assert!(matches!(
        minimize(f, &b, &cfg, &[vec![0.5, f64::NEG_INFINITY]]).unwrap_err(),
        GaError::NonFiniteSeed {
            index: 0,
            gene: 1,
            ..
        }
    ));
}

#[test]
fn refine_errors() {
    let b = unit(2);
    let f = |x: &[f64]| x[0];
    let d = RefineParams::default;
    assert_eq!(
        refine(f, &b, &[0.5], &d()).unwrap_err(),
        GaError::StartDimension {
            expected: 2,
            found: 1
        }
    );
    assert!(matches!(
        refine(f, &b, &[0.5, f64::NAN], &d()).unwrap_err(),
        GaError::NonFiniteStart { index: 1, .. }
    ));
    assert_eq!(
        refine(
            f,
            &b,
            &[0.5, 0.5],
            &RefineParams {
                max_evaluations: 0,
                ..d()
            }
        )
        .unwrap_err(),
        GaError::ZeroCount {
            name: "max_evaluations"
        }
    );
    for p in [
        RefineParams {
            initial_step: 0.0,
            ..d()
        },
        RefineParams {
            tolerance: -1.0,
            ..d()
        },
    ] {
        assert!(matches!(
            refine(f, &b, &[0.5, 0.5], &p).unwrap_err(),
            GaError::InvalidParameter { .. }
        ));
    }
}

#[test]
fn seeds_are_clamped_and_used() {
    let b = unit(2);
    let cfg = GaParams {
        max_generations: 0,
        ..GaParams::default()
    }
    .validate(&b)
    .unwrap();
    // The seed lies outside; clamped to (1, 0), which is the optimum.
    let f = |x: &[f64]| (x[0] - 1.0).powi(2) + x[1].powi(2);
    let r = minimize(f, &b, &cfg, &[vec![3.0, -2.0]]).unwrap();
    assert_eq!(r.best, vec![1.0, 0.0]);
    assert_eq!(r.best_value, 0.0);
    assert_eq!((r.generations, r.evaluations), (0, 40));
    assert!(r.history.is_empty());
}

#[test]
fn stop_reasons() {
    let b = unit(2);
    let f = |x: &[f64]| x[0] + x[1];
    let cfg = |p: GaParams| p.validate(&b).unwrap();
    let r = minimize(
        f,
        &b,
        &cfg(GaParams {
            target: Some(0.1),
            ..GaParams::default()
        }),
        &[],
    )
    .unwrap();
    assert_eq!(r.stop, handpose_genetic::StopReason::Target);
    assert!(r.best_value <= 0.1);
    let flat = |_: &[f64]| 1.0;
    let r = minimize(
        flat,
        &b,
        &cfg(GaParams {
            stall_generations: Some(5),
            ..GaParams::default()
        }),
        &[],
    )
    .unwrap();
    assert_eq!(
        (r.stop, r.generations),
        (handpose_genetic::StopReason::Stall, 5)
    );
    let r = minimize(
        f,
        &b,
        &cfg(GaParams {
            stall_generations: None,
            max_generations: 7,
            ..GaParams::default()
        }),
        &[],
    )
    .unwrap();
    assert_eq!(
        (r.stop, r.generations, r.evaluations),
        (handpose_genetic::StopReason::Generations, 7, 40 + 7 * 20)
    );
}

#[test]
fn nan_and_infinite_objectives_do_not_panic() {
    let b = unit(3);
    let cfg = GaParams {
        max_generations: 20,
        ..GaParams::default()
    }
    .validate(&b)
    .unwrap();
    let r = minimize(|_: &[f64]| f64::NAN, &b, &cfg, &[]).unwrap();
    assert_eq!(r.best_value, f64::INFINITY);
    assert!(b.contains(&r.best));
    let r = minimize(
        |x: &[f64]| if x[0] < 0.5 { f64::NAN } else { x[1] },
        &b,
        &cfg,
        &[],
    )
    .unwrap();
    assert!(r.best_value.is_finite() && r.best[0] >= 0.5);
    let r = minimize(
        |x: &[f64]| if x[2] > 0.9 { f64::NEG_INFINITY } else { 0.0 },
        &b,
        &cfg,
        &[],
    )
    .unwrap();
    assert!(b.contains(&r.best));
    let p = refine(
        |_: &[f64]| f64::NAN,
        &b,
        &[0.2, 0.2, 0.2],
        &RefineParams::default(),
    )
    .unwrap();
    assert_eq!(p.best, vec![0.2, 0.2, 0.2]);
}

fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -10.0..10.0f64,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => Just(0.0),
        1 => any::<f64>(),
    ]
}

/// Mostly valid, sometimes anything.
fn mostly(valid: std::ops::Range<f64>) -> impl Strategy<Value = f64> {
    prop_oneof![9 => valid, 1 => any_f64()]
}

prop_compose! {
    fn any_params()(
        population in prop_oneof![1 => Just(0usize), 1 => Just(1usize), 18 => 2usize..24],
        replaced in prop_oneof![9 => Just(None), 1 => (0usize..30).prop_map(Some)],
        max_generations in 0usize..12,
        crossover_rate in mostly(0.0..1.0),
        mutation_rate in mostly(0.0..1.0),
        mutation_scale in mostly(0.0..1.0),
        tournament in prop_oneof![1 => Just(0usize), 9 => 1usize..6],
        stall_generations in proptest::option::of(prop_oneof![1 => Just(0usize), 9 => 1usize..6]),
        stall_tolerance in mostly(0.0..1.0),
        target in proptest::option::of(mostly(-1.0..1.0)),
        seed in any::<u64>(),
        parallel in any::<bool>(),
        distinct_tolerance in mostly(0.0..2.0),
    ) -> GaParams {
        GaParams {
            population,
            replaced: replaced.unwrap_or(population / 2),
            max_generations, crossover_rate, mutation_rate,
            mutation_scale, tournament, stall_generations, stall_tolerance, target,
            seed, parallel, distinct_tolerance,
        }
    }
}

fn any_bounds() -> impl Strategy<Value = (Vec<f64>, Vec<f64>)> {
    let valid = proptest::collection::vec(
        (
            -10.0..10.0f64,
            prop_oneof![3 => 0.0..10.0f64, 1 => Just(0.0)],
        ),
        1..4,
    )
    .prop_map(|v| v.into_iter().map(|(lo, w)| (lo, lo + w)).unzip());
    let raw = (
        proptest::collection::vec(any_f64(), 0..4),
        proptest::collection::vec(any_f64(), 0..4),
    );
    prop_oneof![3 => valid, 1 => raw]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn arbitrary_inputs_never_panic(
        params in any_params(),
        (lower, upper) in any_bounds(),
        seeds in proptest::collection::vec(proptest::collection::vec(mostly(-20.0..20.0), 0..4), 0..4),
        kind in 0u8..4,
    ) {
        let Ok(b) = Bounds::new(lower, upper) else { return Ok(()); };
        let Ok(cfg) = params.validate(&b) else { return Ok(()); };
        let f = move |x: &[f64]| match kind {
            0 => x.iter().map(|v| v * v).sum(),
            1 => f64::NAN,
            2 => if x[0] > 0.0 { f64::INFINITY } else { x[0].sin() / x[0] },
            _ => (1.0 / x.iter().sum::<f64>()).ln(),
        };
        // Seeds of the right dimension about half the time.
        let seeds: Vec<Vec<f64>> = seeds
            .into_iter()
            .map(|mut s| {
                if s.len() % 2 == 0 {
                    s.resize(b.dim(), 0.5);
                }
                s
            })
            .collect();
        match minimize(f, &b, &cfg, &seeds) {
            Ok(r) => {
                prop_assert!(b.contains(&r.best), "{:?} outside {:?}", r.best, b);
                prop_assert!(!r.best_value.is_nan());
                prop_assert_eq!(r.history.len(), r.generations);
                let rp = RefineParams { max_evaluations: 50, ..RefineParams::default() };
                let p = refine(f, &b, &r.best, &rp).unwrap();
                prop_assert!(b.contains(&p.best));
                prop_assert!(p.best_value <= r.best_value);
            }
            Err(e) => prop_assert!(!e.to_string().is_empty()),
        }
    }
}
