//! Bounded local refinement: Hooke–Jeeves pattern search.

use crate::{Bounds, GaError};

/// Parameters of [`refine`].
#[derive(Debug, Clone, PartialEq)]
pub struct RefineParams {
    /// Evaluation budget (at least 1; the start point costs one).
    pub max_evaluations: usize,
    /// Initial step per coordinate as a fraction of its bound width (finite, `> 0`).
    pub initial_step: f64,
    /// Stop when every step is below this fraction of its bound width (finite, `>= 0`).
    pub tolerance: f64,
}

impl Default for RefineParams {
    /// 2000 evaluations, initial step 0.05 of the width (a GA result is usually
    /// that close), tolerance 1e-9 of the width (near `f64` resolution for scales
    /// of order 1 without wasting evaluations).
    fn default() -> Self {
        Self {
            max_evaluations: 2000,
            initial_step: 0.05,
            tolerance: 1e-9,
        }
    }
}

/// Outcome of [`refine`].
#[derive(Debug, Clone, PartialEq)]
pub struct RefineResult {
    /// Best point found (inside the bounds).
    pub best: Vec<f64>,
    /// Its value (NaN counts as `+inf`).
    pub best_value: f64,
    /// Objective evaluations made.
    pub evaluations: usize,
}

/// Polishes `start` (clamped into the box) by Hooke–Jeeves pattern search:
/// exploratory ± moves along each coordinate, pattern moves along successful
/// directions, every trial point clamped into the box, steps halved when no
/// move improves. Coordinate directions suit a box: the search converges to a
/// point where no feasible coordinate move decreases the objective, which may
/// lie on the boundary. Deterministic; never returns a point worse than the start.
///
/// # Errors
/// [`GaError::StartDimension`], [`GaError::NonFiniteStart`],
/// [`GaError::ZeroCount`] (`max_evaluations`) or [`GaError::InvalidParameter`].
pub fn refine<F>(
    objective: F,
    bounds: &Bounds,
    start: &[f64],
    params: &RefineParams,
) -> Result<RefineResult, GaError>
where
    F: Fn(&[f64]) -> f64,
{
    let d = bounds.dim();
    if start.len() != d {
        return Err(GaError::StartDimension {
            expected: d,
            found: start.len(),
        });
    }
    if let Some((index, &value)) = start.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(GaError::NonFiniteStart { index, value });
    }
    if params.max_evaluations == 0 {
        return Err(GaError::ZeroCount {
            name: "max_evaluations",
        });
    }
    if !(params.initial_step.is_finite() && params.initial_step > 0.0) {
        return Err(GaError::InvalidParameter {
            name: "initial_step",
            value: params.initial_step,
            requirement: "finite and > 0",
        });
    }
    if !(params.tolerance.is_finite() && params.tolerance >= 0.0) {
        return Err(GaError::InvalidParameter {
            name: "tolerance",
            value: params.tolerance,
            requirement: "finite and >= 0",
        });
    }

    let mut search = Search {
        objective: &objective,
        bounds,
        evaluations: 0,
        budget: params.max_evaluations,
    };
    let widths: Vec<f64> = (0..d).map(|i| bounds.width(i)).collect();
    let mut step: Vec<f64> = widths.iter().map(|w| w * params.initial_step).collect();
    let mut base = start.to_vec();
    bounds.clamp(&mut base);
    let mut f_base = search.eval(&base);
    let mut trial = base.clone();
    let mut previous = base.clone();

    // Bounded: each halving shrinks steps, at most ~1100 halvings reach 0.
    for _ in 0..4096 {
        let converged = (0..d).all(|i| {
            step[i] <= params.tolerance * widths[i]
                || (base[i] + step[i] == base[i] && base[i] - step[i] == base[i])
        });
        if converged || search.exhausted() {
            break;
        }
        trial.copy_from_slice(&base);
        let f_trial = search.explore(&mut trial, f_base, &step);
        if f_trial < f_base {
            // Pattern moves while they keep improving.
            let mut f_new = f_trial;
            loop {
                previous.copy_from_slice(&base);
                base.copy_from_slice(&trial);
                f_base = f_new;
                if search.exhausted() {
                    break;
                }
                for i in 0..d {
                    trial[i] = base[i] + (base[i] - previous[i]);
                }
                bounds.clamp(&mut trial);
                let f_pattern = search.eval(&trial);
                f_new = search.explore(&mut trial, f_pattern, &step);
                if f_new >= f_base {
                    break;
                }
            }
        } else {
            for s in &mut step {
                *s *= 0.5;
            }
        }
    }
    Ok(RefineResult {
        best: base,
        best_value: f_base,
        evaluations: search.evaluations,
    })
}

struct Search<'a, F> {
    objective: &'a F,
    bounds: &'a Bounds,
    evaluations: usize,
    budget: usize,
}

impl<F: Fn(&[f64]) -> f64> Search<'_, F> {
    fn exhausted(&self) -> bool {
        self.evaluations >= self.budget
    }

    /// Evaluates `x`; `+inf` once the budget is spent (so it is never accepted).
    fn eval(&mut self, x: &[f64]) -> f64 {
        if self.exhausted() {
            return f64::INFINITY;
        }
        self.evaluations += 1;
        let v = (self.objective)(x);
        if v.is_nan() { f64::INFINITY } else { v }
    }

    /// Hooke–Jeeves exploratory moves around `x` (value `fx`), in place; returns the new value.
    fn explore(&mut self, x: &mut [f64], mut fx: f64, step: &[f64]) -> f64 {
        for i in 0..x.len() {
            let old = x[i];
            let (lo, hi) = (self.bounds.lower()[i], self.bounds.upper()[i]);
            let mut moved = false;
            for cand in [(old + step[i]).min(hi), (old - step[i]).max(lo)] {
                if cand == old || self.exhausted() {
                    continue;
                }
                x[i] = cand;
                let f = self.eval(x);
                if f < fx {
                    fx = f;
                    moved = true;
                    break;
                }
            }
            if !moved {
                x[i] = old;
            }
        }
        fx
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn budget_is_respected() {
        let b = Bounds::cube(2, -1.0, 1.0).unwrap();
        let p = RefineParams {
            max_evaluations: 7,
            ..RefineParams::default()
        };
        let r = refine(|x: &[f64]| x[0] * x[0] + x[1] * x[1], &b, &[0.9, 0.9], &p).unwrap();
        assert!(r.evaluations <= 7);
        assert!(r.best_value < 1.62);
    }
}
