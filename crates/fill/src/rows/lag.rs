//! The inputs' temporal context ([`FillParams::lag_s`](crate::FillParams::lag_s)): per
//! frame, each digit marker's hand-frame central difference over ± `d` frames, as extra
//! regression columns after the digit-frame ones.

use rayon::prelude::*;

use super::{Design, HandRows};

impl HandRows<'_> {
    /// Gives each row the central differences `(x(k + d) − x(k − d)) · scale / 2` of every
    /// digit marker seen (in the support) at both frames, the columns a
    /// [`HandRows::lagged`] design adds; `d = 0`: none (the rows unchanged).
    pub fn with_lag(mut self, d: usize, scale: f64) -> Self {
        if d == 0 || self.lag {
            return self;
        }
        let (nf, n) = (self.fingers.len(), self.rows.len());
        let rows = &self.rows;
        let lagged: Vec<(Vec<f64>, u128)> = (0..n)
            .into_par_iter()
            .map(|k| {
                let mut v = vec![0.0; 3 * nf];
                if k < d || k + d >= n {
                    return (v, 0);
                }
                let (a, r, b) = (&rows[k - d], &rows[k], &rows[k + d]);
                let seen = r.mask & (a.mask | b.mask);
                for c in (0..nf).filter(|c| seen >> c & 1 == 1) {
                    // One side missing: the one-sided difference (the same scale).
                    let (lo, hi, half) = match (a.mask >> c & 1, b.mask >> c & 1) {
                        (1, 1) => (a, b, 0.5),
                        (1, _) => (a, r, 1.0),
                        _ => (r, b, 1.0),
                    };
                    let cols = 3 * c..3 * c + 3;
                    for ((v, h), l) in v[cols.clone()]
                        .iter_mut()
                        .zip(&hi.x[cols.clone()])
                        .zip(&lo.x[cols])
                    {
                        *v = (h - l) * half * scale;
                    }
                }
                (v, seen)
            })
            .collect();
        for (r, (v, m)) in self.rows.iter_mut().zip(lagged) {
            r.x.extend(v);
            r.lagged = m;
        }
        self.lag = true;
        self
    }

    /// `d` with also its inputs' central differences ([`HandRows::with_lag`]; every input
    /// then needed at both lags); `None` without the lag columns.
    pub fn lagged(&self, d: &Design) -> Option<Design> {
        if !self.lag {
            return None;
        }
        let inputs = d.need & !(1u128 << d.target);
        let base = 12 * self.fingers.len();
        let out = d.cols.len() - 3;
        let cols = d.cols[..out]
            .iter()
            .copied()
            .chain(
                (0..self.fingers.len())
                    .filter(|c| inputs >> c & 1 == 1)
                    .flat_map(|c| base + 3 * c..base + 3 * c + 3),
            )
            .chain(d.cols[out..].iter().copied())
            .collect();
        Some(Design {
            cols,
            lag_need: inputs,
            ..d.clone()
        })
    }

    /// Whether every digit marker of `mask` is seen at both lags of `frame` (false without
    /// the lag columns).
    pub fn lag_seen(&self, frame: usize, mask: u128) -> bool {
        self.lag && self.rows[frame].lagged & mask == mask
    }
}

#[cfg(test)]
mod tests {
    use handpose_kinematics::glam::DVec3;

    use super::*;

    #[test]
    fn a_target_driven_by_an_inputs_velocity_is_fitted_only_with_the_lags() {
        // Palm fixed; digit marker 1 is marker 0 plus five times its central difference
        // over ± 2 frames, which no linear function of marker 0's position gives.
        let at = |k: usize| {
            let t = k as f64 * 0.05;
            DVec3::new(10.0 * t.sin(), 5.0 * (1.3 * t).cos(), 2.0 * t) + DVec3::X * 100.0
        };
        let n = 300;
        let samples: Vec<Vec<Option<DVec3>>> = (0..n)
            .map(|k| {
                let v = (at(k + 2) - at(k.saturating_sub(2))) * 0.5;
                vec![
                    Some(DVec3::ZERO),
                    Some(DVec3::new(50.0, 0.0, 0.0)),
                    Some(DVec3::new(0.0, 40.0, 0.0)),
                    Some(at(k)),
                    Some(at(k) + v * 5.0 + DVec3::Y * 20.0),
                ]
            })
            .collect();
        let rows = HandRows::new(&samples, &[0, 1, 2], &[3, 4]).with_lag(2, 1.0);
        let plain = rows.design(1, 0b01).unwrap();
        assert!(rows.lagged(&plain).is_some() && rows.lag_seen(100, 0b01));
        assert!(
            !rows.lag_seen(1, 0b01),
            "no sample two frames before frame 1"
        );
        let lagged = rows.lagged(&plain).unwrap();
        let err = |d: &Design| {
            let fit = rows.fit(d, 0..n, 1e-9, 5).unwrap();
            (10..n - 10)
                .map(|k| (rows.predict(d, &fit, k) - rows.hand(k, 4).unwrap()).length())
                .fold(0.0, f64::max)
        };
        assert!(err(&lagged) < 1e-4, "{}", err(&lagged));
        assert!(err(&plain) > 1.0, "{}", err(&plain));
        // Without the lag columns a design has no lagged form.
        assert!(
            HandRows::new(&samples, &[0, 1, 2], &[3, 4])
                .lagged(&plain)
                .is_none()
        );
    }
}
