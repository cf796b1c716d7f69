//! Ridge regression from accumulated sums: the (weighted) Gram matrix of the rows seen so
//! far, from which a fit of any subset of outputs on any subset of inputs is solved
//! (centred, the intercept not penalised). Rows can be removed again (a negative weight),
//! which is how a fit that leaves out a stretch of frames is made from the whole file's.

use nalgebra::{DMatrix, DVector};

/// Weighted sums over rows `x` of `x` and `x xᵀ`.
#[derive(Debug, Clone, PartialEq)]
pub struct Gram {
    dim: usize,
    rows: usize,
    weight: f64,
    sum: Vec<f64>,
    outer: Vec<f64>,
}

/// A fitted ridge regression: `y ≈ mean_y + βᵀ (x − mean_x)` on the chosen columns.
#[derive(Debug, Clone, PartialEq)]
pub struct RidgeFit {
    inputs: Vec<usize>,
    mean_x: DVector<f64>,
    mean_y: DVector<f64>,
    /// βᵀ (outputs × inputs), kept transposed for the predictions.
    beta_t: DMatrix<f64>,
}

impl Gram {
    /// No rows of `dim` columns.
    pub fn new(dim: usize) -> Gram {
        Gram {
            dim,
            rows: 0,
            weight: 0.0,
            sum: vec![0.0; dim],
            outer: vec![0.0; dim * dim],
        }
    }

    /// Number of rows added (less those removed).
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// The dimension of a row.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The sums of the columns `cols` alone (in that order): the Gram matrix of the same
    /// rows cut to those columns.
    pub fn select(&self, cols: &[usize]) -> Gram {
        let dim = cols.len();
        let mut g = Gram::new(dim);
        g.rows = self.rows;
        g.weight = self.weight;
        for (a, &i) in cols.iter().enumerate() {
            g.sum[a] = self.sum[i];
            for (b, &j) in cols.iter().enumerate().skip(a) {
                g.outer[a * dim + b] = self.outer(i, j);
            }
        }
        g
    }

    /// Adds a row (`x.len()` must be the dimension).
    pub fn add(&mut self, x: &[f64]) {
        self.add_weighted(x, 1.0);
    }

    /// Removes a row added before (the sums are exact up to rounding).
    pub fn remove(&mut self, x: &[f64]) {
        assert_eq!(x.len(), self.dim, "row length");
        self.rows = self.rows.saturating_sub(1);
        self.accumulate(x, -1.0);
    }

    /// Removes a row added before with weight `w`.
    pub fn remove_weighted(&mut self, x: &[f64], w: f64) {
        assert_eq!(x.len(), self.dim, "row length");
        self.rows = self.rows.saturating_sub(1);
        self.accumulate(x, -w);
    }

    /// Adds a row with weight `w > 0` (a weighted least-squares row).
    pub fn add_weighted(&mut self, x: &[f64], w: f64) {
        assert_eq!(x.len(), self.dim, "row length");
        self.rows += 1;
        self.accumulate(x, w);
    }

    fn accumulate(&mut self, x: &[f64], w: f64) {
        self.weight += w;
        let dim = self.dim;
        for (i, (s, &xi)) in self.sum.iter_mut().zip(x).enumerate() {
            *s += w * xi;
            let wi = w * xi;
            let row = &mut self.outer[i * dim + i..(i + 1) * dim];
            for (r, &xj) in row.iter_mut().zip(&x[i..]) {
                *r += wi * xj;
            }
        }
    }

    fn outer(&self, i: usize, j: usize) -> f64 {
        let (a, b) = if i <= j { (i, j) } else { (j, i) };
        self.outer[a * self.dim + b]
    }

    /// The ridge fit of columns `outputs` on columns `inputs` with penalty
    /// `lambda_per_row · W` (`W` the total weight, the row count when unweighted) on the
    /// centred normal equations; `None` with fewer than `min_rows` rows, no inputs, or a
    /// singular system.
    pub fn fit(
        &self,
        inputs: &[usize],
        outputs: &[usize],
        lambda_per_row: f64,
        min_rows: usize,
    ) -> Option<RidgeFit> {
        if self.rows < min_rows.max(2) || inputs.is_empty() || self.weight <= 0.0 {
            return None;
        }
        let n = self.weight;
        let p = inputs.len();
        let dim = self.dim;
        // Each column's mean once (the same quotient as `sum / n` at every use).
        let mean = |c: usize| self.sum[c] / n;
        let mi: Vec<f64> = inputs.iter().map(|&i| mean(i)).collect();
        // Column-major, element (a, b) the centred sum of columns `inputs[a]` and
        // `inputs[b]` (or `outputs[b]`): `outer − n · mean_a · mean_b`.
        let column = |j: usize, mj: f64, out: &mut Vec<f64>| {
            for (&i, &ma) in inputs.iter().zip(&mi) {
                let o = if i <= j {
                    self.outer[i * dim + j]
                } else {
                    self.outer[j * dim + i]
                };
                out.push(o - n * ma * mj);
            }
        };
        let mut xx = Vec::with_capacity(p * p);
        for (b, &j) in inputs.iter().enumerate() {
            column(j, mi[b], &mut xx);
            xx[b * p + b] += lambda_per_row * n;
        }
        let sxx = DMatrix::from_vec(p, p, xx);
        let mut xy = Vec::with_capacity(p * outputs.len());
        for &j in outputs {
            column(j, mean(j), &mut xy);
        }
        let sxy = DMatrix::from_vec(p, outputs.len(), xy);
        let beta = sxx.cholesky()?.solve(&sxy);
        if beta.iter().any(|v| !v.is_finite()) {
            return None;
        }
        Some(RidgeFit {
            inputs: inputs.to_vec(),
            mean_x: DVector::from_vec(mi),
            mean_y: DVector::from_iterator(outputs.len(), outputs.iter().map(|&j| mean(j))),
            beta_t: beta.transpose(),
        })
    }
}

impl RidgeFit {
    /// The prediction for a full row `x` (only the fit's input columns are read).
    pub fn predict(&self, x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; self.mean_y.len()];
        self.predict_into(|i| x[i], &mut y);
        y
    }

    /// The prediction into `y` (one per output), column `i` of the row read as `x(i)`
    /// (only the fit's input columns are read): `mean_y + βᵀ (x − mean_x)`, summed over
    /// the inputs in order.
    pub fn predict_into(&self, x: impl Fn(usize) -> f64, y: &mut [f64]) {
        y.fill(0.0);
        let (mean_x, mean_y) = (self.mean_x.as_slice(), self.mean_y.as_slice());
        debug_assert_eq!(y.len(), mean_y.len());
        let beta = self.beta_t.as_slice().chunks_exact(mean_y.len().max(1));
        for ((&i, m), b) in self.inputs.iter().zip(mean_x).zip(beta) {
            let dx = x(i) - m;
            for (y, b) in y.iter_mut().zip(b) {
                *y += b * dx;
            }
        }
        for (y, m) in y.iter_mut().zip(mean_y) {
            *y += m;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    #[test]
    fn recovers_an_exact_linear_relation_and_refuses_too_few_rows() {
        let mut g = Gram::new(3);
        for k in 0..50 {
            let a = (k as f64 * 0.37).sin() * 10.0;
            let b = (k as f64 * 0.11).cos() * 5.0;
            g.add(&[a, b, 3.0 + 2.0 * a - 0.5 * b]);
        }
        let fit = g.fit(&[0, 1], &[2], 0.0, 10).unwrap();
        assert_abs_diff_eq!(fit.predict(&[1.0, 2.0, f64::NAN])[0], 4.0, epsilon = 1e-9);
        assert!(g.fit(&[0, 1], &[2], 0.0, 51).is_none());
        assert!(g.fit(&[], &[2], 0.0, 1).is_none());
        // A penalty shrinks the slope toward zero: the prediction moves toward the mean.
        let shrunk = g
            .fit(&[0, 1], &[2], 1e6, 1)
            .unwrap()
            .predict(&[20.0, 0.0, 0.0])[0];
        let exact = 3.0 + 40.0;
        assert!(shrunk < exact);
    }

    #[test]
    fn removing_rows_equals_never_adding_them_and_weights_count() {
        let row = |k: usize| {
            let a = (k as f64 * 0.37).sin() * 10.0;
            let b = (k as f64 * 0.11).cos() * 5.0;
            [a, b, 1.0 + a - b + (k as f64 * 1.7).sin()]
        };
        let (mut all, mut some) = (Gram::new(3), Gram::new(3));
        for k in 0..60 {
            all.add(&row(k));
            if !(10..20).contains(&k) {
                some.add(&row(k));
            }
        }
        for k in 10..20 {
            all.remove(&row(k));
        }
        assert_eq!(all.rows(), some.rows());
        let x = [1.0, 2.0, 0.0];
        let a = all.fit(&[0, 1], &[2], 0.1, 5).unwrap().predict(&x)[0];
        let b = some.fit(&[0, 1], &[2], 0.1, 5).unwrap().predict(&x)[0];
        assert_abs_diff_eq!(a, b, epsilon = 1e-9);
        // The Gram of some columns is that of the rows cut to them.
        let mut cut = Gram::new(2);
        for k in 0..60 {
            let r = row(k);
            cut.add(&[r[2], r[0]]);
        }
        let mut full = Gram::new(3);
        (0..60).for_each(|k| full.add(&row(k)));
        let sel = full.select(&[2, 0]);
        assert_eq!(sel.rows(), cut.rows());
        for (a, b) in sel
            .outer
            .iter()
            .zip(&cut.outer)
            .chain(sel.sum.iter().zip(&cut.sum))
        {
            assert_abs_diff_eq!(a, b, epsilon = 1e-9);
        }
        // Weight 2 on every row is the same fit as weight 1 (the penalty scales with W).
        let mut twice = Gram::new(3);
        for k in 0..60 {
            if !(10..20).contains(&k) {
                twice.add_weighted(&row(k), 2.0);
            }
        }
        let c = twice.fit(&[0, 1], &[2], 0.1, 5).unwrap().predict(&x)[0];
        assert_abs_diff_eq!(a, c, epsilon = 1e-9);
        // Weighted rows removed at their weights: the same as never added (rows, weight, fit).
        let w = |k: usize| 0.2 + (k as f64 * 0.3).cos().abs();
        let mut most = Gram::new(3);
        for k in 0..60 {
            most.add_weighted(&row(k), w(k));
        }
        for k in 10..20 {
            most.remove_weighted(&row(k), w(k));
        }
        let mut rest = Gram::new(3);
        for k in (0..60).filter(|k| !(10..20).contains(k)) {
            rest.add_weighted(&row(k), w(k));
        }
        assert_eq!(most.rows(), rest.rows());
        assert_abs_diff_eq!(most.weight, rest.weight, epsilon = 1e-9);
        let (p, q) = (
            most.fit(&[0, 1], &[2], 0.1, 5).unwrap().predict(&x)[0],
            rest.fit(&[0, 1], &[2], 0.1, 5).unwrap().predict(&x)[0],
        );
        assert_abs_diff_eq!(p, q, epsilon = 1e-9);
    }
}
