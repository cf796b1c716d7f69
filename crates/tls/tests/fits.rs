//! Fits against closed forms, seeded errors-in-variables data, and the error cases.

use handpose_tls::nalgebra::{DMatrix, DVector};
use handpose_tls::{FitOptions, Method, TlsError, ols, tls};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::Normal;

/// The design `[x, 1]` of a straight line `y = a x + c`.
fn line_design(xs: &[f64]) -> DMatrix<f64> {
    DMatrix::from_fn(xs.len(), 2, |i, j| if j == 0 { xs[i] } else { 1.0 })
}

/// Orthogonal regression (unscaled, exact intercept column).
fn orthogonal() -> FitOptions {
    FitOptions {
        scale_columns: false,
        exact_columns: vec![1],
        ..FitOptions::default()
    }
}

/// Closed-form orthogonal regression line: slope from the principal
/// eigenvector of the centred 2×2 covariance, through the centroid.
fn closed_form_line(xs: &[f64], ys: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let (mx, my) = (xs.iter().sum::<f64>() / n, ys.iter().sum::<f64>() / n);
    let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
    for (x, y) in xs.iter().zip(ys) {
        sxx += (x - mx) * (x - mx);
        syy += (y - my) * (y - my);
        sxy += (x - mx) * (y - my);
    }
    let slope = (syy - sxx + ((syy - sxx).powi(2) + 4.0 * sxy * sxy).sqrt()) / (2.0 * sxy);
    (slope, my - slope * mx)
}

/// `n` points of `y = slope x + intercept`, x uniform in [-1, 1], with
/// independent N(0, sigma²) errors added to both x and y.
fn noisy_line(seed: u64, n: usize, slope: f64, intercept: f64, sigma: f64) -> (Vec<f64>, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let noise = Normal::new(0.0, sigma).unwrap();
    (0..n)
        .map(|_| {
            let x: f64 = rng.random_range(-1.0..1.0);
            let y = slope * x + intercept;
            (x + rng.sample(noise), y + rng.sample(noise))
        })
        .unzip()
}

#[test]
fn mixed_tls_line_is_closed_form_orthogonal_regression() {
    for seed in 0..5 {
        let (xs, ys) = noisy_line(seed, 50, -0.7, 2.0, 0.2);
        let fit = tls(
            &line_design(&xs),
            &DVector::from_vec(ys.clone()),
            &orthogonal(),
        )
        .unwrap();
        let (slope, intercept) = closed_form_line(&xs, &ys);
        assert_eq!(fit.method, Method::MixedTls);
        assert!(
            (fit.coefficients[0] - slope).abs() < 1e-10,
            "seed {seed}: {fit:?} vs {slope}"
        );
        assert!(
            (fit.coefficients[1] - intercept).abs() < 1e-10,
            "seed {seed}"
        );
        assert!(
            fit.residuals.mean.abs() < 1e-10,
            "the line passes through the centroid"
        );
    }
}

#[test]
fn tls_beats_attenuated_ols_with_equal_noise_in_x_and_y() {
    // var(x) = 1/3 and σ² = 0.09: OLS expects slope · (1/3) / (1/3 + 0.09) ≈ 0.79 · slope.
    let (slope, seeds) = (1.5, 8);
    let (mut tls_error, mut ols_error, mut ols_mean) = (0.0, 0.0, 0.0);
    for seed in 100..100 + seeds {
        let (xs, ys) = noisy_line(seed, 200, slope, 0.5, 0.3);
        let (a, b) = (line_design(&xs), DVector::from_vec(ys));
        let t = tls(&a, &b, &orthogonal()).unwrap().coefficients[0];
        let o = ols(&a, &b, &FitOptions::default()).unwrap().coefficients[0];
        tls_error += (t - slope).abs() / seeds as f64;
        ols_error += (o - slope).abs() / seeds as f64;
        ols_mean += o / seeds as f64;
    }
    assert!(
        ols_mean < 0.9 * slope,
        "ols is biased toward zero: {ols_mean}"
    );
    assert!(
        tls_error < 0.5 * ols_error,
        "tls {tls_error} vs ols {ols_error}"
    );
}

#[test]
fn integer_weights_equal_duplicated_rows() {
    let xs = [0.0, 0.5, 1.1, 1.9, 2.4, 3.0];
    let ys = [0.3, 0.8, 1.2, 2.5, 2.6, 3.9];
    let weights = [1usize, 2, 3, 1, 2, 4];
    let (dup_x, dup_y): (Vec<f64>, Vec<f64>) = weights
        .iter()
        .enumerate()
        .flat_map(|(i, &w)| std::iter::repeat_n((xs[i], ys[i]), w))
        .unzip();
    let weighted = FitOptions {
        weights: Some(weights.iter().map(|&w| w as f64).collect()),
        ..FitOptions::default()
    };
    let (a, b) = (line_design(&xs), DVector::from_column_slice(&ys));
    let (da, db) = (line_design(&dup_x), DVector::from_vec(dup_y));
    type Solver =
        fn(&DMatrix<f64>, &DVector<f64>, &FitOptions) -> Result<handpose_tls::Fit, TlsError>;
    for solve in [ols as Solver, tls as Solver] {
        let w = solve(&a, &b, &weighted).unwrap();
        let d = solve(&da, &db, &FitOptions::default()).unwrap();
        for (p, q) in w.coefficients.iter().zip(&d.coefficients) {
            assert!((p - q).abs() < 1e-12, "{w:?} vs {d:?}");
        }
    }
}

#[test]
fn column_scaling_makes_tls_unit_free() {
    // Measuring x in millimetres instead of metres rescales the slope by 1000 exactly.
    let (xs, ys) = noisy_line(7, 30, 0.8, -0.2, 0.1);
    let b = DVector::from_vec(ys);
    let metres = tls(&line_design(&xs), &b, &FitOptions::default()).unwrap();
    let mm: Vec<f64> = xs.iter().map(|x| x * 1000.0).collect();
    let millimetres = tls(&line_design(&mm), &b, &FitOptions::default()).unwrap();
    assert!((metres.coefficients[0] / 1000.0 - millimetres.coefficients[0]).abs() < 1e-12);
    assert!((metres.coefficients[1] - millimetres.coefficients[1]).abs() < 1e-12);
}

/// Runs both solvers and checks they fail with `expected`.
fn check_error(a: DMatrix<f64>, b: DVector<f64>, options: FitOptions, expected: TlsError) {
    assert_eq!(tls(&a, &b, &options).unwrap_err(), expected, "tls");
    assert_eq!(ols(&a, &b, &options).unwrap_err(), expected, "ols");
}

#[test]
fn input_errors_name_the_offending_values() {
    let a = line_design(&[0.0, 1.0, 2.0, 3.0]);
    let b = DVector::from_column_slice(&[1.0, 2.0, 2.5, 4.0]);
    let default = FitOptions::default;

    check_error(
        DMatrix::from_row_slice(1, 2, &[1.0, 1.0]),
        DVector::from_column_slice(&[1.0]),
        default(),
        TlsError::TooFewRows {
            rows: 1,
            columns: 2,
        },
    );
    check_error(
        DMatrix::zeros(0, 0),
        DVector::zeros(0),
        default(),
        TlsError::NoColumns { rows: 0 },
    );
    check_error(
        a.clone(),
        DVector::zeros(3),
        default(),
        TlsError::ShapeMismatch {
            what: "b",
            expected: 4,
            found: 3,
        },
    );

    let mut nan = a.clone();
    nan[(2, 0)] = f64::NAN;
    let err = tls(&nan, &b, &default()).unwrap_err();
    assert!(matches!(err, TlsError::NonFinite { row: 2, column: 0, value } if value.is_nan()));
    assert_eq!(err.to_string(), "non-finite value NaN at row 2, column 0");
    let mut inf = b.clone();
    inf[3] = f64::NEG_INFINITY;
    check_error(
        a.clone(),
        inf,
        default(),
        TlsError::NonFinite {
            row: 3,
            column: 2,
            value: f64::NEG_INFINITY,
        },
    );

    for (row, value) in [(1, 0.0), (2, -1.0), (0, f64::INFINITY)] {
        let mut w = vec![1.0; 4];
        w[row] = value;
        check_error(
            a.clone(),
            b.clone(),
            FitOptions {
                weights: Some(w),
                ..default()
            },
            TlsError::BadWeight { row, value },
        );
    }
    check_error(
        a.clone(),
        b.clone(),
        FitOptions {
            weights: Some(vec![1.0; 5]),
            ..default()
        },
        TlsError::WeightCount {
            weights: 5,
            rows: 4,
        },
    );

    let options = FitOptions {
        exact_columns: vec![2],
        ..default()
    };
    assert_eq!(
        tls(&a, &b, &options).unwrap_err(),
        TlsError::BadColumn {
            column: 2,
            columns: 2
        }
    );
}

#[test]
fn duplicate_column_is_rank_deficient() {
    let xs = [0.0, 1.0, 2.0, 3.0, 4.0];
    let a = DMatrix::from_fn(5, 3, |i, j| if j == 2 { 1.0 } else { xs[i] });
    let b = DVector::from_fn(5, |i, _| xs[i] * xs[i]);
    for options in [
        FitOptions::default(),
        FitOptions {
            scale_columns: false,
            ..FitOptions::default()
        },
    ] {
        for result in [tls(&a, &b, &options), ols(&a, &b, &options)] {
            match result {
                Err(TlsError::RankDeficient {
                    rank: 2,
                    columns: 3,
                    smallest,
                    tolerance,
                    ..
                }) => {
                    assert!(smallest <= tolerance)
                }
                other => panic!("expected rank deficiency, got {other:?}"),
            }
        }
    }
    let zero = DMatrix::from_fn(5, 2, |i, j| if j == 0 { xs[i] } else { 0.0 });
    assert!(matches!(
        ols(&zero, &b, &FitOptions::default()),
        Err(TlsError::RankDeficient {
            rank: 1,
            columns: 2,
            ..
        })
    ));
}

#[test]
fn degenerate_tls_is_reported() {
    // Orthogonal columns of norms 1, 0.1 and 1: the smallest singular vector is e₂,
    // whose last component is zero, so no TLS solution exists.
    let a = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.0, 0.1, 0.0, 0.0]);
    let b = DVector::from_column_slice(&[0.0, 0.0, 1.0]);
    let options = FitOptions {
        scale_columns: false,
        ..FitOptions::default()
    };
    let err = tls(&a, &b, &options).unwrap_err();
    assert!(matches!(err, TlsError::Degenerate { last_component } if last_component.abs() < 1e-15));
    assert!(ols(&a, &b, &options).is_ok(), "least squares exists: x = 0");
}
