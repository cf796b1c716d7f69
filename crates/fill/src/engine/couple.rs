//! The model member's coupling prior ([`FillParams::model_coupling`](crate::FillParams::model_coupling)):
//! the gap's digit's angles regressed over the whole file on the other digits' markers (back-of-hand
//! frame), the angles fitted at every training frame where all of the digit's markers are
//! seen; during a gap the regression's prediction, its residual at the two ends carried by
//! the same bridge as the regressions', is what the free angles are held toward (blended
//! with the PCHIP of the angles through the two sides).

use std::collections::HashMap;
use std::ops::Range;
use std::sync::{Arc, OnceLock};

use handpose_kinematics::WristPose;
use handpose_kinematics::glam::DVec3;

use super::Filler;
use super::chain::{KNOT_PRIOR, fit};
use super::regress::Correction;
use crate::model::FillModel;
use crate::ridge::Gram;

/// Per digit, its angles fitted at each training frame (`None`: not all of its markers seen).
/// By (digit, every frame from the support rather than the training frames from the samples).
pub(super) type AngleCache = HashMap<(usize, bool), Arc<OnceLock<Vec<Option<DVec3>>>>>;

/// Whole-file Gram matrices of (the inputs' back-of-hand positions, the digit's angles) by
/// (digit, input mask).
pub(super) type CoupleCache = HashMap<(usize, u128), Arc<OnceLock<Option<Gram>>>>;

/// The coupling regression's inputs.
enum Inputs {
    /// The markers' columns (back-of-hand frame).
    Markers(Vec<usize>),
    /// The digits' angles at every frame ([`Filler::digit_angles`]).
    Angles(Vec<Arc<OnceLock<Vec<Option<DVec3>>>>>),
}

impl Inputs {
    /// The number of input columns.
    fn dim(&self) -> usize {
        match self {
            Inputs::Markers(c) => 3 * c.len(),
            Inputs::Angles(d) => 3 * d.len(),
        }
    }
}

impl Filler<'_> {
    /// The digit markers (column, marker) on digit `d`.
    fn digit_columns(&self, model: &FillModel, d: usize) -> Vec<(usize, usize)> {
        let f = self.rows.fingers();
        (0..f.len())
            .filter(|&c| model.digit_of(f[c]) == Some(d))
            .map(|c| (c, f[c]))
            .collect()
    }

    /// Digit `d`'s angles at every training frame, its markers from the samples, or with
    /// `every` at every frame, its markers from the support (cached).
    fn digit_angles(
        &self,
        model: &FillModel,
        palm: &WristPose,
        d: usize,
        every: bool,
    ) -> Arc<OnceLock<Vec<Option<DVec3>>>> {
        let cell = {
            let mut cache = self.angles.lock().unwrap_or_else(|e| e.into_inner());
            Arc::clone(cache.entry((d, every)).or_default())
        };
        cell.get_or_init(|| {
            let chain = model.chain(d);
            let rest = chain.rest();
            let mut x = DVec3::new(rest.abd, rest.flex[0], rest.flex[1]);
            let cols = self.digit_columns(model, d);
            let mut out = vec![None; self.rows.len()];
            let frames: Vec<usize> = if every {
                (0..self.rows.len()).collect()
            } else {
                self.whole_file_frames().map(|(k, _)| k).collect()
            };
            for k in frames {
                let at = |c: usize, m: usize| {
                    if every {
                        self.rows.input(k, c)
                    } else {
                        self.rows.hand(k, m)
                    }
                };
                let Some(obs) = cols
                    .iter()
                    .map(|&(c, m)| Some((m, palm.to_palm(at(c, m)?))))
                    .collect::<Option<Vec<_>>>()
                else {
                    continue;
                };
                x = fit(model, chain, &obs, x, KNOT_PRIOR, f64::INFINITY);
                out[k] = Some(x);
            }
            out
        });
        cell
    }

    /// The regression's inputs at frame `k` (`inputs`: the markers' columns, or with
    /// [`FillParams::model_couple_angles`](crate::FillParams::model_couple_angles) the
    /// digits' angles at every frame), then `a`.
    fn couple_row(&self, inputs: &Inputs, k: usize, a: DVec3) -> Option<Vec<f64>> {
        let mut row = Vec::new();
        match inputs {
            Inputs::Markers(cols) => {
                for &c in cols {
                    row.extend_from_slice(&self.rows.input(k, c)?.to_array());
                }
            }
            Inputs::Angles(digits) => {
                for a in digits {
                    row.extend_from_slice(&a.get()?[k]?.to_array());
                }
            }
        }
        row.extend_from_slice(&a.to_array());
        Some(row)
    }

    /// The coupling regression's Gram matrix for `hidden`: `whole` (every training frame)
    /// less the rows of `hidden`, or with
    /// [`FillParams::model_couple_local_s`](crate::FillParams::model_couple_local_s) the
    /// frames outside `hidden` weighted by a Gaussian of their time from it.
    fn couple_gram(
        &self,
        inputs: &Inputs,
        angles: &[Option<DVec3>],
        whole: &Gram,
        hidden: &Range<usize>,
    ) -> Gram {
        let sigma = self.params.model_couple_local_s * self.rate_hz;
        if sigma > 0.0 {
            let mut g = Gram::new(inputs.dim() + 3);
            for (k, a) in angles.iter().enumerate() {
                if hidden.contains(&k) {
                    continue;
                }
                let dt = if k < hidden.start {
                    hidden.start - k
                } else {
                    k + 1 - hidden.end
                } as f64;
                let w = (-0.5 * (dt / sigma).powi(2)).exp();
                if w < 1e-4 {
                    continue;
                }
                if let Some(row) = a.and_then(|a| self.couple_row(inputs, k, a)) {
                    g.add_weighted(&row, w);
                }
            }
            g
        } else {
            let mut g = whole.clone();
            for k in hidden.clone() {
                if let Some(row) = angles[k].and_then(|a| self.couple_row(inputs, k, a)) {
                    g.remove(&row);
                }
            }
            g
        }
    }

    /// The coupling prediction of digit `d`'s angles at the frames of `hidden` from the
    /// other digits' markers of `mask`, trained on the whole file less `hidden`, and its
    /// residual against `at_ends` (the angles fitted at the frames `ends`) carried across.
    pub(super) fn coupled_angles(
        &self,
        model: &FillModel,
        palm: &WristPose,
        d: usize,
        mask: u128,
        hidden: &Range<usize>,
        ends: [(usize, DVec3); 2],
    ) -> Option<Vec<DVec3>> {
        if mask == 0 {
            return None;
        }
        let angles = self.digit_angles(model, palm, d, false);
        let angles = angles.get()?;
        let inputs = if self.params.model_couple_angles {
            let f = self.rows.fingers();
            let mut ds: Vec<usize> = (0..f.len())
                .filter(|&c| mask >> c & 1 == 1)
                .filter_map(|c| model.digit_of(f[c]))
                .collect();
            ds.dedup();
            ds.retain(|&e| {
                e != d
                    && self
                        .digit_columns(model, e)
                        .iter()
                        .all(|&(c, _)| mask >> c & 1 == 1)
            });
            if ds.is_empty() {
                return None;
            }
            Inputs::Angles(
                ds.iter()
                    .map(|&e| self.digit_angles(model, palm, e, true))
                    .collect(),
            )
        } else {
            Inputs::Markers((0..128).filter(|c| mask >> c & 1 == 1).collect())
        };
        let cell = {
            let mut cache = self.couple.lock().unwrap_or_else(|e| e.into_inner());
            Arc::clone(cache.entry((d, mask)).or_default())
        };
        let whole = cell.get_or_init(|| {
            let mut g = Gram::new(inputs.dim() + 3);
            for (k, a) in angles.iter().enumerate() {
                if let Some(row) = a.and_then(|a| self.couple_row(&inputs, k, a)) {
                    g.add(&row);
                }
            }
            Some(g)
        });
        let g = self.couple_gram(&inputs, angles, whole.as_ref()?, hidden);
        let n = inputs.dim();
        let cols: Vec<usize> = (0..n).collect();
        let fit = g.fit(
            &cols,
            &[n, n + 1, n + 2],
            self.params.ridge_mm2,
            n + self.params.min_extra_rows,
        )?;
        let predict = |k: usize| -> Option<DVec3> {
            let row = self.couple_row(&inputs, k, DVec3::ZERO)?;
            Some(DVec3::from_slice(&fit.predict(&row)))
        };
        let [(ka, xa), (kb, xb)] = ends;
        let (ra, rb) = (xa - predict(ka)?, xb - predict(kb)?);
        let bridge = Correction::Linear((ka, ra), (kb, rb), self.end_decay_frames());
        hidden
            .clone()
            .map(|k| Some(predict(k)? + bridge.at(k)))
            .collect()
    }

    /// With the blend `w` > 0: the
    /// coupling prediction of digit `d`'s angles over `hidden` ([`Filler::coupled_angles`]),
    /// its inputs the other digits' markers seen in every hidden frame (and allowed by
    /// `pattern`) and at both `ends`, with the blend weight.
    pub(super) fn coupling_prior(
        &self,
        d: usize,
        hidden: &Range<usize>,
        pattern: &[u128],
        w: f64,
        ends: [(usize, DVec3); 2],
    ) -> Option<(Vec<DVec3>, f64)> {
        if w <= 0.0 {
            return None;
        }
        let (model, palm) = self.model.as_ref()?;
        let own = self
            .digit_columns(model, d)
            .iter()
            .fold(0u128, |b, &(c, _)| b | 1 << c);
        let mask = hidden.clone().zip(pattern).fold(
            self.rows.mask(ends[0].0) & self.rows.mask(ends[1].0),
            |m, (k, &p)| m & self.rows.mask(k) & p,
        ) & !own;
        Some((self.coupled_angles(model, palm, d, mask, hidden, ends)?, w))
    }
}
