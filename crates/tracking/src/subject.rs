//! What this subject's hand does: a linear model of how the digit markers move together,
//! learned online. Over the frames in which every digit marker was seen (and the wrist fit
//! to the palm markers), the mean and covariance of their palm-frame positions are
//! accumulated; a hidden marker is then predicted by ridge regression on the markers seen
//! in the frame, `x̂_h = μ_h + C_hV (C_VV + λI)⁻¹ (x_V − μ_V)` (in the spirit of the PCA gap
//! filling of Gløersen & Federolf 2016, but causal). The regression's residual variance
//! `tr(C_hh − C_hV (C_VV + λI)⁻¹ C_Vh) / 3` says how well it has fit so far.

use std::collections::BTreeMap;

use handpose_kinematics::glam::DVec3;
use nalgebra::{DMatrix, DVector};

/// Ridge parameter λ, mm².
const RIDGE_MM2: f64 = 3.0;

/// Frames with every digit marker seen before the model predicts.
const MIN_FRAMES: f64 = 30.0;

/// A cached regression is refit once this many more frames have been accumulated (or the
/// count has grown by a quarter).
const REFIT_FRAMES: f64 = 200.0;

/// One regression: the markers seen (`visible`, a mask over the model's markers) predicting
/// the others.
#[derive(Debug, Clone)]
struct Fit {
    /// Frames accumulated when it was fit.
    at: f64,
    /// `(3|V|) × (3|H|)` coefficients.
    beta: DMatrix<f64>,
    /// Per hidden marker (in model order): residual variance per axis, mm².
    var: Vec<f64>,
}

/// The online linear model of the digit markers.
#[derive(Debug, Clone)]
pub(crate) struct SubjectModel {
    /// The set's digit markers this model covers (at most 64).
    markers: Vec<usize>,
    count: f64,
    sum: DVector<f64>,
    outer: DMatrix<f64>,
}

/// The regressions fit so far, per mask of seen markers (working memory: refit when stale).
#[derive(Debug, Clone, Default)]
pub(crate) struct SubjectCache {
    fits: BTreeMap<u64, Fit>,
}

impl SubjectModel {
    /// A model of `markers` (indices into the set), with nothing learned.
    pub(crate) fn new(markers: Vec<usize>) -> SubjectModel {
        let mut markers = markers;
        markers.truncate(64);
        let d = 3 * markers.len();
        SubjectModel {
            markers,
            count: 0.0,
            sum: DVector::zeros(d),
            outer: DMatrix::zeros(d, d),
        }
    }

    /// Accumulates a frame in which every marker was seen (palm-frame positions `palm`,
    /// indexed by set marker); a frame with one missing is skipped.
    pub(crate) fn learn(&mut self, palm: &[Option<DVec3>]) {
        if self.markers.is_empty() {
            return;
        }
        let d = 3 * self.markers.len();
        let mut x = DVector::zeros(d);
        for (k, &i) in self.markers.iter().enumerate() {
            let Some(p) = palm[i] else { return };
            if !p.is_finite() {
                return;
            }
            x[3 * k] = p.x;
            x[3 * k + 1] = p.y;
            x[3 * k + 2] = p.z;
        }
        self.count += 1.0;
        self.sum += &x;
        self.outer.ger(1.0, &x, &x, 1.0);
    }

    /// Predicts each marker of the model that is hidden in `palm` from those seen: per set
    /// marker, `Some((position, variance per axis))` into `out` (others untouched).
    pub(crate) fn predict(
        &self,
        cache: &mut SubjectCache,
        palm: &[Option<DVec3>],
        out: &mut [Option<(DVec3, f64)>],
    ) {
        if self.count < MIN_FRAMES {
            return;
        }
        let mut mask = 0u64;
        for (k, &i) in self.markers.iter().enumerate() {
            if palm[i].is_some() {
                mask |= 1 << k;
            }
        }
        let all = if self.markers.len() == 64 {
            u64::MAX
        } else {
            (1u64 << self.markers.len()) - 1
        };
        if mask == all {
            return;
        }
        let stale = cache.fits.get(&mask).is_none_or(|f| {
            f.at > self.count || self.count - f.at >= REFIT_FRAMES.min(0.25 * f.at)
        });
        if stale {
            match self.fit(mask) {
                Some(f) => {
                    cache.fits.insert(mask, f);
                }
                None => return,
            }
        }
        let Some(fit) = cache.fits.get(&mask) else {
            return;
        };
        let n = self.count;
        let mean = |r: usize| self.sum[r] / n;
        let (vis, hid) = self.split(mask);
        let mut xv = DVector::zeros(3 * vis.len());
        for (a, &k) in vis.iter().enumerate() {
            let Some(p) = palm[self.markers[k]] else {
                return;
            };
            for c in 0..3 {
                xv[3 * a + c] = p[c] - mean(3 * k + c);
            }
        }
        let y = fit.beta.tr_mul(&xv);
        for (b, &k) in hid.iter().enumerate() {
            let p = DVec3::new(
                mean(3 * k) + y[3 * b],
                mean(3 * k + 1) + y[3 * b + 1],
                mean(3 * k + 2) + y[3 * b + 2],
            );
            if p.is_finite() {
                out[self.markers[k]] = Some((p, fit.var[b]));
            }
        }
    }

    /// The model's markers seen and hidden under `mask` (positions in `markers`).
    fn split(&self, mask: u64) -> (Vec<usize>, Vec<usize>) {
        (0..self.markers.len()).partition(|&k| mask & (1 << k) != 0)
    }

    fn fit(&self, mask: u64) -> Option<Fit> {
        let n = self.count;
        let (vis, hid) = self.split(mask);
        let cov = |r: usize, c: usize| self.outer[(r, c)] / n - self.sum[r] * self.sum[c] / (n * n);
        let rows = |ks: &[usize]| -> Vec<usize> {
            ks.iter()
                .flat_map(|&k| [3 * k, 3 * k + 1, 3 * k + 2])
                .collect()
        };
        let (rv, rh) = (rows(&vis), rows(&hid));
        let cvv = DMatrix::from_fn(rv.len(), rv.len(), |a, b| {
            cov(rv[a], rv[b]) + if a == b { RIDGE_MM2 } else { 0.0 }
        });
        let cvh = DMatrix::from_fn(rv.len(), rh.len(), |a, b| cov(rv[a], rh[b]));
        let beta = if rv.is_empty() {
            DMatrix::zeros(0, rh.len())
        } else {
            cvv.cholesky()?.solve(&cvh)
        };
        let explained = cvh.tr_mul(&beta);
        let var = (0..hid.len())
            .map(|b| {
                let t: f64 = (0..3)
                    .map(|c| cov(rh[3 * b + c], rh[3 * b + c]) - explained[(3 * b + c, 3 * b + c)])
                    .sum();
                (t / 3.0).max(0.0)
            })
            .collect();
        Some(Fit { at: n, beta, var })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Four markers in a plane-like linear relation: marker 3 = marker 0 + marker 1 −
    /// marker 2 + (1, 2, 3), so the regression recovers it from the other three.
    fn frame(k: usize) -> Vec<Option<DVec3>> {
        let t = k as f64 * 0.1;
        let a = DVec3::new(t.sin() * 100.0, t.cos() * 70.0, 30.0 * (0.2 * t).sin());
        let b = DVec3::new(
            (1.3 * t).cos() * 50.0,
            20.0 * (0.9 * t).cos(),
            (0.7 * t).sin() * 90.0,
        );
        let c = DVec3::new(
            40.0 * (0.3 * t).cos(),
            (0.4 * t).sin() * 60.0,
            (2.1 * t).cos() * 40.0,
        );
        vec![
            Some(a),
            Some(b),
            Some(c),
            Some(a + b - c + DVec3::new(1.0, 2.0, 3.0)),
        ]
    }

    #[test]
    fn a_linear_relation_is_learned_and_predicts_the_hidden_marker() {
        let mut m = SubjectModel::new(vec![0, 1, 2, 3]);
        let mut cache = SubjectCache::default();
        let mut out = vec![None; 4];
        for k in 0..20 {
            m.learn(&frame(k));
        }
        let mut probe = frame(500);
        let truth = probe[3].unwrap();
        probe[3] = None;
        m.predict(&mut cache, &probe, &mut out);
        assert!(out[3].is_none(), "predicted before {MIN_FRAMES} frames");
        for k in 20..400 {
            m.learn(&frame(k));
        }
        m.predict(&mut cache, &probe, &mut out);
        let (p, var) = out[3].expect("a prediction");
        assert!((p - truth).length() < 1.0, "{p} vs {truth}");
        // The marker itself varies by thousands of mm² per axis.
        assert!(var < 20.0, "residual variance {var}");
        assert!(out[..3].iter().all(Option::is_none));
        // A frame with a marker missing is not learned.
        let before = m.count;
        m.learn(&probe);
        assert_eq!(m.count, before);
    }
}
