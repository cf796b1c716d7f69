//! One-dimensional interpolation of samples at strictly increasing abscissae: piecewise
//! linear, the natural cubic spline and PCHIP (Fritsch & Carlson 1980, with the end slopes
//! of SciPy's `PchipInterpolator`). Outside the knots each evaluates its end piece.

use handpose_kinematics::glam::DVec3;

/// The index `i` of the piece `[xs[i], xs[i+1]]` that holds `x` (the end pieces outside).
fn piece(xs: &[f64], x: f64) -> usize {
    let n = xs.len();
    debug_assert!(n >= 2);
    xs.partition_point(|&k| k <= x).clamp(1, n - 1) - 1
}

fn check(xs: &[f64], ys: &[f64]) -> bool {
    !xs.is_empty() && xs.len() == ys.len() && xs.windows(2).all(|w| w[1] > w[0])
}

/// Piecewise-linear interpolation of `(xs, ys)` at `x`; `None` unless `xs` is non-empty,
/// strictly increasing and as long as `ys`.
pub fn linear(xs: &[f64], ys: &[f64], x: f64) -> Option<f64> {
    if !check(xs, ys) {
        return None;
    }
    if xs.len() == 1 {
        return Some(ys[0]);
    }
    let i = piece(xs, x);
    let t = (x - xs[i]) / (xs[i + 1] - xs[i]);
    Some(ys[i] + t * (ys[i + 1] - ys[i]))
}

/// A natural cubic spline (second derivative zero at both ends) through the knots.
#[derive(Debug, Clone, PartialEq)]
pub struct NaturalSpline {
    xs: Vec<f64>,
    ys: Vec<f64>,
    /// Second derivative at each knot.
    m: Vec<f64>,
}

impl NaturalSpline {
    /// The spline through `(xs, ys)`; `None` unless `xs` is non-empty, strictly increasing
    /// and as long as `ys`. One knot gives a constant, two a line.
    pub fn new(xs: &[f64], ys: &[f64]) -> Option<NaturalSpline> {
        if !check(xs, ys) {
            return None;
        }
        let n = xs.len();
        let mut m = vec![0.0; n];
        if n > 2 {
            // Tridiagonal system for m[1..n-1] (Thomas algorithm).
            let h: Vec<f64> = xs.windows(2).map(|w| w[1] - w[0]).collect();
            let k = n - 2;
            let mut diag = vec![0.0; k];
            let mut rhs = vec![0.0; k];
            for i in 0..k {
                diag[i] = 2.0 * (h[i] + h[i + 1]);
                rhs[i] = 6.0 * ((ys[i + 2] - ys[i + 1]) / h[i + 1] - (ys[i + 1] - ys[i]) / h[i]);
            }
            for i in 1..k {
                let w = h[i] / diag[i - 1];
                diag[i] -= w * h[i];
                rhs[i] -= w * rhs[i - 1];
            }
            m[k] = rhs[k - 1] / diag[k - 1];
            for i in (0..k - 1).rev() {
                m[i + 1] = (rhs[i] - h[i + 1] * m[i + 2]) / diag[i];
            }
        }
        Some(NaturalSpline {
            xs: xs.to_vec(),
            ys: ys.to_vec(),
            m,
        })
    }

    /// The spline's value at `x`.
    pub fn eval(&self, x: f64) -> f64 {
        let (xs, ys, m) = (&self.xs, &self.ys, &self.m);
        if xs.len() == 1 {
            return ys[0];
        }
        let i = piece(xs, x);
        let h = xs[i + 1] - xs[i];
        let (a, b) = (xs[i + 1] - x, x - xs[i]);
        m[i] * a * a * a / (6.0 * h)
            + m[i + 1] * b * b * b / (6.0 * h)
            + (ys[i] / h - m[i] * h / 6.0) * a
            + (ys[i + 1] / h - m[i + 1] * h / 6.0) * b
    }
}

/// The piecewise cubic Hermite interpolant that preserves monotonicity (PCHIP).
#[derive(Debug, Clone, PartialEq)]
pub struct Pchip {
    xs: Vec<f64>,
    ys: Vec<f64>,
    /// Slope at each knot.
    d: Vec<f64>,
}

/// SciPy's one-sided three-point end slope, limited to keep the shape.
fn end_slope(h0: f64, h1: f64, m0: f64, m1: f64) -> f64 {
    let d = ((2.0 * h0 + h1) * m0 - h0 * m1) / (h0 + h1);
    if d.signum() != m0.signum() || m0 == 0.0 {
        0.0
    } else if m0.signum() != m1.signum() && d.abs() > 3.0 * m0.abs() {
        3.0 * m0
    } else {
        d
    }
}

impl Pchip {
    /// The interpolant through `(xs, ys)`; `None` unless `xs` is non-empty, strictly
    /// increasing and as long as `ys`. One knot gives a constant, two a line.
    pub fn new(xs: &[f64], ys: &[f64]) -> Option<Pchip> {
        if !check(xs, ys) {
            return None;
        }
        let n = xs.len();
        let mut d = vec![0.0; n];
        if n == 2 {
            let s = (ys[1] - ys[0]) / (xs[1] - xs[0]);
            d = vec![s, s];
        } else if n > 2 {
            let h: Vec<f64> = xs.windows(2).map(|w| w[1] - w[0]).collect();
            let s: Vec<f64> = (0..n - 1).map(|i| (ys[i + 1] - ys[i]) / h[i]).collect();
            for k in 1..n - 1 {
                if s[k - 1] * s[k] > 0.0 {
                    let w1 = 2.0 * h[k] + h[k - 1];
                    let w2 = h[k] + 2.0 * h[k - 1];
                    d[k] = (w1 + w2) / (w1 / s[k - 1] + w2 / s[k]);
                }
            }
            d[0] = end_slope(h[0], h[1], s[0], s[1]);
            d[n - 1] = end_slope(h[n - 2], h[n - 3], s[n - 2], s[n - 3]);
        }
        Some(Pchip {
            xs: xs.to_vec(),
            ys: ys.to_vec(),
            d,
        })
    }

    /// The interpolant's value at `x`.
    pub fn eval(&self, x: f64) -> f64 {
        let (xs, ys, d) = (&self.xs, &self.ys, &self.d);
        if xs.len() == 1 {
            return ys[0];
        }
        let i = piece(xs, x);
        let h = xs[i + 1] - xs[i];
        let t = (x - xs[i]) / h;
        let (t2, t3) = (t * t, t * t * t);
        (2.0 * t3 - 3.0 * t2 + 1.0) * ys[i]
            + (t3 - 2.0 * t2 + t) * h * d[i]
            + (-2.0 * t3 + 3.0 * t2) * ys[i + 1]
            + (t3 - t2) * h * d[i + 1]
    }
}

/// A one-dimensional interpolant per coordinate of a 3-D point (PCHIP, the natural
/// spline), through knots at strictly increasing abscissae.
#[derive(Debug, Clone)]
pub struct Interp3<I> {
    axes: [I; 3],
    eval: fn(&I, f64) -> f64,
}

impl<I> Interp3<I> {
    /// The interpolant through `(ts, ps)` made by `make` per coordinate and evaluated by
    /// `eval`; `None` when `make` refuses the knots (empty, not increasing, lengths differ).
    pub fn new(
        ts: &[f64],
        ps: &[DVec3],
        make: fn(&[f64], &[f64]) -> Option<I>,
        eval: fn(&I, f64) -> f64,
    ) -> Option<Interp3<I>> {
        let axis = |a: usize| {
            let ys: Vec<f64> = ps.iter().map(|p| p[a]).collect();
            make(ts, &ys)
        };
        Some(Interp3 {
            axes: [axis(0)?, axis(1)?, axis(2)?],
            eval,
        })
    }

    /// The value at `t`.
    pub fn eval(&self, t: f64) -> DVec3 {
        DVec3::new(
            (self.eval)(&self.axes[0], t),
            (self.eval)(&self.axes[1], t),
            (self.eval)(&self.axes[2], t),
        )
    }
}

/// PCHIP per coordinate through `(ts, ps)`.
pub fn pchip3(ts: &[f64], ps: &[DVec3]) -> Option<Interp3<Pchip>> {
    Interp3::new(ts, ps, Pchip::new, Pchip::eval)
}

/// The natural cubic spline per coordinate through `(ts, ps)`.
pub fn spline3(ts: &[f64], ps: &[DVec3]) -> Option<Interp3<NaturalSpline>> {
    Interp3::new(ts, ps, NaturalSpline::new, NaturalSpline::eval)
}

/// The least-squares line through `(ts, ps)` evaluated at each `ts` (the points themselves
/// with fewer than two distinct times).
pub fn line_fit(ts: &[f64], ps: &[DVec3]) -> Vec<DVec3> {
    let n = ts.len() as f64;
    let tm = ts.iter().sum::<f64>() / n;
    let pm = ps.iter().sum::<DVec3>() / n;
    let stt: f64 = ts.iter().map(|t| (t - tm).powi(2)).sum();
    if stt.is_nan() || stt <= 0.0 {
        return ps.to_vec();
    }
    let slope = ts
        .iter()
        .zip(ps)
        .map(|(t, p)| (*p - pm) * (t - tm))
        .sum::<DVec3>()
        / stt;
    ts.iter().map(|t| pm + slope * (t - tm)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_line_fit_passes_a_line_and_averages_alternating_noise() {
        let ts = [3.0, 4.0, 5.0, 6.0, 7.0];
        let line = |t: f64| DVec3::new(2.0 * t - 1.0, -t, 0.5);
        let ps: Vec<DVec3> = ts.iter().map(|&t| line(t)).collect();
        for (a, &t) in line_fit(&ts, &ps).iter().zip(&ts) {
            assert!((*a - line(t)).length() < 1e-12);
        }
        let noisy: Vec<DVec3> = ts
            .iter()
            .enumerate()
            .map(|(i, &t)| line(t) + DVec3::X * if i % 2 == 0 { 0.1 } else { -0.1 })
            .collect();
        let end = line_fit(&ts, &noisy)[4];
        assert!((end - line(7.0)).length() < 0.05, "{end}");
        assert_eq!(line_fit(&[1.0], &[DVec3::ONE]), vec![DVec3::ONE]);
    }
    use approx::assert_abs_diff_eq;

    #[test]
    fn linear_interpolates_and_refuses_bad_knots() {
        assert_eq!(linear(&[0.0, 2.0], &[1.0, 5.0], 0.5), Some(2.0));
        assert_eq!(linear(&[0.0, 2.0, 3.0], &[1.0, 5.0, 4.0], 2.5), Some(4.5));
        assert_eq!(linear(&[1.0], &[7.0], 3.0), Some(7.0));
        assert_eq!(linear(&[0.0, 0.0], &[1.0, 2.0], 0.0), None);
        assert_eq!(linear(&[], &[], 0.0), None);
    }

    #[test]
    fn natural_spline_reproduces_a_line_and_matches_a_hand_solution() {
        let xs = [0.0, 1.0, 3.0, 4.0];
        let line: Vec<f64> = xs.iter().map(|x| 2.0 * x - 1.0).collect();
        let s = NaturalSpline::new(&xs, &line).unwrap();
        for x in [0.5, 2.0, 3.7] {
            assert_abs_diff_eq!(s.eval(x), 2.0 * x - 1.0, epsilon = 1e-12);
        }
        // Knots (0,0), (1,1), (2,0): m1 = 6·(−1 − 1)/4 = −3, so S(0.5) = 0.5·(1/1) ... :
        // S(x) on [0,1] = −3·x³/6 + (1 + 3/6)·x = −x³/2 + 1.5x; S(0.5) = 0.6875.
        let s = NaturalSpline::new(&[0.0, 1.0, 2.0], &[0.0, 1.0, 0.0]).unwrap();
        assert_abs_diff_eq!(s.eval(0.5), 0.6875, epsilon = 1e-12);
        assert_abs_diff_eq!(s.eval(1.5), 0.6875, epsilon = 1e-12);
        for (x, y) in [(0.0, 0.0), (1.0, 1.0), (2.0, 0.0)] {
            assert_abs_diff_eq!(s.eval(x), y, epsilon = 1e-12);
        }
    }

    #[test]
    fn pchip_passes_the_knots_keeps_monotone_data_monotone_and_flat_at_extrema() {
        let xs = [0.0, 1.0, 2.0, 3.0, 4.0];
        let ys = [0.0, 0.1, 5.0, 5.1, 5.2];
        let p = Pchip::new(&xs, &ys).unwrap();
        for (x, y) in xs.iter().zip(&ys) {
            assert_abs_diff_eq!(p.eval(*x), *y, epsilon = 1e-12);
        }
        let mut last = f64::NEG_INFINITY;
        for i in 0..=400 {
            let v = p.eval(i as f64 * 0.01);
            assert!(v >= last - 1e-12, "not monotone at {i}");
            last = v;
        }
        // A local maximum gets slope zero: the curve does not overshoot it.
        let p = Pchip::new(&[0.0, 1.0, 2.0], &[0.0, 1.0, 0.0]).unwrap();
        assert!((0..=200).all(|i| p.eval(i as f64 * 0.01) <= 1.0 + 1e-12));
        // A line is reproduced.
        let p = Pchip::new(&[0.0, 1.0, 3.0, 4.0], &[1.0, 3.0, 7.0, 9.0]).unwrap();
        assert_abs_diff_eq!(p.eval(2.0), 5.0, epsilon = 1e-12);
    }
}
