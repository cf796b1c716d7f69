//! The bounded local refinement.

use approx::assert_abs_diff_eq;
use handpose_genetic::{Bounds, RefineParams, refine};

fn quadratic(c: [f64; 2]) -> impl Fn(&[f64]) -> f64 {
    // An ill-conditioned, rotated quadratic with minimum at c.
    move |x: &[f64]| {
        let (u, v) = (x[0] - c[0], x[1] - c[1]);
        (u + v).powi(2) + 10.0 * (u - 0.5 * v).powi(2)
    }
}

#[test]
fn converges_inside_the_box() {
    let b = Bounds::new(vec![0.6, 0.6], vec![1.4, 1.4]).unwrap();
    let r = refine(
        quadratic([1.1, 0.9]),
        &b,
        &[0.7, 1.3],
        &RefineParams::default(),
    )
    .unwrap();
    assert_abs_diff_eq!(r.best[0], 1.1, epsilon = 1e-6);
    assert_abs_diff_eq!(r.best[1], 0.9, epsilon = 1e-6);
    assert!(r.best_value < 1e-12);
    assert!(r.evaluations <= RefineParams::default().max_evaluations);
}

#[test]
fn minimum_outside_the_box_ends_on_the_boundary() {
    // f = (u + v)² + 10 (u − v/2)², u = x0 − c0, v = x1 − c1; convex, so the
    // KKT point is the constrained minimum.
    let b = Bounds::new(vec![0.6, 0.6], vec![1.4, 1.4]).unwrap();

    // c = (2, 1): at the corner (1.4, 0.6), u = −0.6, v = −0.4 and
    // ∂f/∂u = 2(u+v) + 20(u − v/2) = −10 < 0 (x0 at its upper bound),
    // ∂f/∂v = 2(u+v) − 10(u − v/2) = 2 > 0 (x1 at its lower bound).
    let r = refine(
        quadratic([2.0, 1.0]),
        &b,
        &[1.0, 1.0],
        &RefineParams::default(),
    )
    .unwrap();
    assert!(b.contains(&r.best));
    assert_eq!(r.best, vec![1.4, 0.6]);

    // c = (0.9, 0.2): only x1's optimum lies outside. On x1 = 0.6 (v = 0.4),
    // ∂f/∂u = 22u − 3.2 = 0 gives u = 3.2/22, and there ∂f/∂v = 1.64 > 0.
    let r = refine(
        quadratic([0.9, 0.2]),
        &b,
        &[1.2, 1.2],
        &RefineParams::default(),
    )
    .unwrap();
    assert_eq!(r.best[1], 0.6);
    assert_abs_diff_eq!(r.best[0], 0.9 + 3.2 / 22.0, epsilon = 1e-6);
}

#[test]
fn zero_width_dimension_is_kept() {
    let b = Bounds::new(vec![0.0, 0.5], vec![1.0, 0.5]).unwrap();
    let r = refine(
        quadratic([0.3, 0.1]),
        &b,
        &[0.9, 0.5],
        &RefineParams::default(),
    )
    .unwrap();
    assert_eq!(r.best[1], 0.5);
    assert!(b.contains(&r.best));
}
