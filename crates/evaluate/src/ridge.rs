//! Ridge regression from accumulated sums: the Gram matrix of the rows seen so far, from
//! which a fit of any subset of outputs on any subset of inputs is solved (centred, the
//! intercept not penalised).

use nalgebra::{DMatrix, DVector};

/// Sums over rows `x` of `x` and `x xᵀ`.
#[derive(Debug, Clone, PartialEq)]
pub struct Gram {
    dim: usize,
    rows: usize,
    sum: Vec<f64>,
    outer: Vec<f64>,
}

/// A fitted ridge regression: `y ≈ mean_y + βᵀ (x − mean_x)` on the chosen columns.
#[derive(Debug, Clone, PartialEq)]
pub struct RidgeFit {
    inputs: Vec<usize>,
    mean_x: DVector<f64>,
    mean_y: DVector<f64>,
    beta: DMatrix<f64>,
}

impl Gram {
    /// No rows of `dim` columns.
    pub fn new(dim: usize) -> Gram {
        Gram {
            dim,
            rows: 0,
            sum: vec![0.0; dim],
            outer: vec![0.0; dim * dim],
        }
    }

    /// Number of rows added.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Adds a row (`x.len()` must be the dimension).
    pub fn add(&mut self, x: &[f64]) {
        assert_eq!(x.len(), self.dim, "row length");
        self.rows += 1;
        for i in 0..self.dim {
            self.sum[i] += x[i];
            let row = &mut self.outer[i * self.dim..(i + 1) * self.dim];
            for j in i..self.dim {
                row[j] += x[i] * x[j];
            }
        }
    }

    fn outer(&self, i: usize, j: usize) -> f64 {
        let (a, b) = if i <= j { (i, j) } else { (j, i) };
        self.outer[a * self.dim + b]
    }

    /// The ridge fit of columns `outputs` on columns `inputs` with penalty
    /// `lambda_per_row · rows` on the centred normal equations; `None` with fewer than
    /// `min_rows` rows, no inputs, or a singular system.
    pub fn fit(
        &self,
        inputs: &[usize],
        outputs: &[usize],
        lambda_per_row: f64,
        min_rows: usize,
    ) -> Option<RidgeFit> {
        if self.rows < min_rows.max(2) || inputs.is_empty() {
            return None;
        }
        let n = self.rows as f64;
        let mean = |c: usize| self.sum[c] / n;
        let p = inputs.len();
        let mut sxx = DMatrix::<f64>::zeros(p, p);
        for (a, &i) in inputs.iter().enumerate() {
            for (b, &j) in inputs.iter().enumerate() {
                sxx[(a, b)] = self.outer(i, j) - n * mean(i) * mean(j);
            }
            sxx[(a, a)] += lambda_per_row * n;
        }
        let mut sxy = DMatrix::<f64>::zeros(p, outputs.len());
        for (a, &i) in inputs.iter().enumerate() {
            for (b, &j) in outputs.iter().enumerate() {
                sxy[(a, b)] = self.outer(i, j) - n * mean(i) * mean(j);
            }
        }
        let beta = sxx.cholesky()?.solve(&sxy);
        if beta.iter().any(|v| !v.is_finite()) {
            return None;
        }
        Some(RidgeFit {
            inputs: inputs.to_vec(),
            mean_x: DVector::from_iterator(p, inputs.iter().map(|&i| mean(i))),
            mean_y: DVector::from_iterator(outputs.len(), outputs.iter().map(|&j| mean(j))),
            beta,
        })
    }
}

impl RidgeFit {
    /// The prediction for a full row `x` (only the fit's input columns are read).
    pub fn predict(&self, x: &[f64]) -> Vec<f64> {
        let dx = DVector::from_iterator(
            self.inputs.len(),
            self.inputs
                .iter()
                .zip(self.mean_x.iter())
                .map(|(&i, m)| x[i] - m),
        );
        (&self.mean_y + self.beta.transpose() * dx)
            .iter()
            .copied()
            .collect()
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
}
