//! Property tests: exact recovery, rigid-motion invariance, no panics.

use handpose_tls::nalgebra::{DMatrix, DVector, Rotation3, Vector3};
use handpose_tls::poly::BivariatePoly;
use handpose_tls::{FitOptions, Method, ols, tls};
use proptest::prelude::*;

/// A 9 × 9 grid over the kinematics fits' domain: scale s ∈ [0.7, 1.3], angle θ ∈ [0, 1.9] rad.
fn grid() -> (Vec<f64>, Vec<f64>) {
    (0..81)
        .map(|k| (0.7 + 0.075 * (k / 9) as f64, 1.9 / 8.0 * (k % 9) as f64))
        .unzip()
}

/// Orthogonal plane fit `z = a x + b y + c` (unscaled, constant column exact): `[a, b, c]`.
fn plane(points: &[Vector3<f64>]) -> [f64; 3] {
    let a = DMatrix::from_fn(
        points.len(),
        3,
        |i, j| if j < 2 { points[i][j] } else { 1.0 },
    );
    let b = DVector::from_fn(points.len(), |i, _| points[i].z);
    let options = FitOptions {
        scale_columns: false,
        exact_columns: vec![2],
        ..FitOptions::default()
    };
    let x = tls(&a, &b, &options).unwrap().coefficients;
    [x[0], x[1], x[2]]
}

/// The unit normal `(a, b, -1) / ‖·‖` of `z = a x + b y + c`.
fn normal(p: [f64; 3]) -> Vector3<f64> {
    Vector3::new(p[0], p[1], -1.0).normalize()
}

fn entry() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(0.0),
        Just(1e300),
        Just(-1e-300),
        Just(1.0),
        -10.0..10.0,
    ]
}

proptest! {
    /// Noise-free samples give back the coefficients: relative error below 1e-7
    /// (of max(1, ‖c‖∞)) for TLS and OLS, degrees 1–4 on the grid above.
    #[test]
    fn polynomial_coefficients_are_recovered(
        degree in 1u32..=4,
        all in prop::collection::vec(-2.0..2.0f64, 15),
        ols_method in any::<bool>(),
    ) {
        let coefficients = all[..BivariatePoly::term_count(degree)].to_vec();
        let truth = BivariatePoly::new(degree, coefficients.clone()).unwrap();
        let (xs, ys) = grid();
        let zs: Vec<f64> = xs.iter().zip(&ys).map(|(&x, &y)| truth.eval(x, y)).collect();
        let method = if ols_method { Method::Ols } else { Method::Tls };
        let (fitted, fit) =
            BivariatePoly::fit(&xs, &ys, &zs, degree, method, &FitOptions::default()).unwrap();
        prop_assert_eq!(fit.method, method);
        let scale = coefficients.iter().fold(1.0_f64, |m, c| m.max(c.abs()));
        for (got, want) in fitted.coefficients.iter().zip(&coefficients) {
            prop_assert!((got - want).abs() <= 1e-7 * scale, "{} vs {}", got, want);
        }
        prop_assert!(fit.residuals.max_abs <= 1e-9 * scale);
    }

    /// Rotating and translating noisy points moves the orthogonal TLS plane with
    /// them: normals agree to 1e-9 (up to sign) and the moved point lies on the refit plane.
    #[test]
    fn plane_fit_is_invariant_under_rigid_motion(
        slope in (-0.5..0.5f64, -0.5..0.5f64, -1.0..1.0f64),
        xy in prop::collection::vec((-1.0..1.0f64, -1.0..1.0f64, -0.05..0.05f64), 8..30),
        angles in (-0.4..0.4f64, -0.4..0.4f64, -3.0..3.0f64),
        shift in (-2.0..2.0f64, -2.0..2.0f64, -2.0..2.0f64),
    ) {
        let points: Vec<Vector3<f64>> = xy
            .iter()
            .map(|&(x, y, e)| Vector3::new(x, y, slope.0 * x + slope.1 * y + slope.2 + e))
            .collect();
        let rotation = Rotation3::from_euler_angles(angles.0, angles.1, angles.2);
        let t = Vector3::new(shift.0, shift.1, shift.2);
        let moved: Vec<Vector3<f64>> = points.iter().map(|p| rotation * p + t).collect();
        let (p0, p1) = (plane(&points), plane(&moved));
        prop_assert!((rotation * normal(p0)).dot(&normal(p1)).abs() > 1.0 - 1e-9);
        // The point (0, 0, c) of the first plane, moved, lies on the refit plane.
        let q = rotation * Vector3::new(0.0, 0.0, p0[2]) + t;
        let off_plane = q.z - p1[0] * q.x - p1[1] * q.y - p1[2];
        prop_assert!(off_plane.abs() < 1e-9, "vertical distance {}", off_plane);
    }

    /// Arbitrary shapes and entries (NaN, inf, huge, tiny) give Ok or Err, never a
    /// panic, and Ok fits have finite coefficients.
    #[test]
    fn no_input_panics(
        rows in 0usize..6,
        columns in 0usize..4,
        b_extra in 0usize..2,
        values in prop::collection::vec(entry(), 30),
        weights in prop::option::of(prop::collection::vec(entry(), 0..7)),
        exact in prop::collection::vec(0usize..4, 0..3),
        scale_columns in any::<bool>(),
    ) {
        let a = DMatrix::from_fn(rows, columns, |i, j| values[i * 4 + j]);
        let b = DVector::from_fn(rows + b_extra, |i, _| values[24 + i % 6]);
        let options = FitOptions { weights, scale_columns, exact_columns: exact };
        for fit in [tls(&a, &b, &options), ols(&a, &b, &options)].into_iter().flatten() {
            prop_assert!(fit.coefficients.iter().all(|c| c.is_finite()));
        }
        let n = rows.min(values.len() / 3);
        let (xs, rest) = values.split_at(n);
        let _ = BivariatePoly::fit(xs, &rest[..n], &rest[n..2 * n], (columns as u32) * 3, Method::MixedTls, &options);
    }
}
