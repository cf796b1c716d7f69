//! The compass search the per-digit refits of the diagnostics share (`metacarpal`,
//! `sliding_centre`): their problems have at most four unknowns.

/// Minimises `cost` over the first `free` coordinates of `x` by a compass search, the step
/// halved from `step` until it is below `min_step`.
pub fn compass<const N: usize>(
    x: &mut [f64; N],
    free: usize,
    step: f64,
    min_step: f64,
    cost: impl Fn(&[f64; N]) -> f64,
) {
    let mut step = step;
    let mut c = cost(x);
    while step >= min_step {
        let mut improved = false;
        for j in 0..free.min(N) {
            for s in [step, -step] {
                let mut y = *x;
                y[j] += s;
                let cy = cost(&y);
                if cy < c {
                    (*x, c, improved) = (y, cy, true);
                }
            }
        }
        if !improved {
            step *= 0.5;
        }
    }
}
