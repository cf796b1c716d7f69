//! The regressions: whole-file and local (time-weighted) ridge fits of a digit marker on
//! the other digits, and their residual at the gap's ends carried across it.

use std::cell::RefCell;
use std::collections::HashMap;
use std::ops::Range;
use std::sync::{Arc, OnceLock};

use handpose_kinematics::glam::DVec3;

use super::Filler;
use crate::interp::{Interp3, Pchip, pchip3};
use crate::params::EndCorrection;
use crate::ridge::{Gram, RidgeFit};
use crate::rows::Design;

/// Whole-file Gram matrices by (target digit, input mask, in the digit frame), with their
/// design: shared by every gap (and thread) of a pass, each computed once, outside the map's
/// lock, by whichever gap needs it first (the same value whoever computes it).
pub(super) type GramCache = HashMap<(usize, u128, bool), Arc<OnceLock<Option<(Design, Gram)>>>>;

/// The local fits' Gram matrices about a gap (cleared per gap), by (target digit, input
/// mask, in the digit frame, wide, the gap's first and end frame), with their design: the
/// gap's stretches tried remove their own rows from them.
pub(super) type LocalCache =
    HashMap<(usize, u128, bool, bool, usize, usize), Option<(Design, Gram)>>;

/// The local fits' Gram matrices of every back-of-hand column about a gap (cleared per
/// gap), by (wide, the gap's first and end frame): each target's local fit is cut from
/// them ([`crate::rows::HandRows::gram_from_full_weighted`]).
pub(super) type LocalFullCache = HashMap<(bool, usize, usize), Gram>;

/// The state of the gap being filled: its local fits' Gram matrices
/// ([`LocalCache`], [`LocalFullCache`]), made for the gap's own fill and reused by its
/// stretches and partners; one per gap (and so per thread), never shared.
#[derive(Debug, Default)]
pub(crate) struct Scratch {
    local: RefCell<LocalCache>,
    local_full: RefCell<LocalFullCache>,
    /// The same for the gap's world fits ([`crate::Method::LocalRidgeWorld`]).
    world: std::cell::OnceCell<Box<Scratch>>,
}

impl Scratch {
    /// The scratch of the gap's world fits.
    pub(super) fn world(&self) -> &Scratch {
        self.world.get_or_init(Box::default)
    }
}

/// Which regression: trained on the whole file or near the gap, one predictor set for the
/// gap or one per frame, the target in the back-of-hand or its digit frame.
#[derive(Debug, Clone, Copy)]
pub(super) struct Fit {
    local: bool,
    /// With `local`: the wide time weight ([`FillParams::wide_local_s`](crate::FillParams::wide_local_s)).
    wide: bool,
    per_frame: bool,
    digit: bool,
}

impl Fit {
    pub(super) const WHOLE: Fit = Fit {
        local: false,
        wide: false,
        per_frame: false,
        digit: false,
    };
    pub(super) const FRAMES: Fit = Fit {
        per_frame: true,
        ..Fit::WHOLE
    };
    pub(super) const LOCAL: Fit = Fit {
        local: true,
        ..Fit::WHOLE
    };
    pub(super) const WIDE: Fit = Fit {
        local: true,
        wide: true,
        ..Fit::WHOLE
    };
    pub(super) const DIGIT: Fit = Fit {
        digit: true,
        ..Fit::WHOLE
    };
}

/// A regression's residual carried across a gap.
#[derive(Debug)]
pub(super) enum Correction {
    Constant(DVec3),
    /// Linear between (frame, residual) before and after, or with a decay time (frames,
    /// > 0) the mean of an Ornstein–Uhlenbeck bridge between them.
    Linear((usize, DVec3), (usize, DVec3), Option<f64>),
    Pchip(Interp3<Pchip>),
}

impl Correction {
    pub(super) fn at(&self, k: usize) -> DVec3 {
        match self {
            Correction::Constant(r) => *r,
            Correction::Linear((a, ra), (b, rb), None) => {
                let t = (k as f64 - *a as f64) / (*b as f64 - *a as f64);
                *ra + (*rb - *ra) * t
            }
            Correction::Linear((a, ra), (b, rb), Some(tau)) => {
                let (da, db, span) = (k as f64 - *a as f64, *b as f64 - k as f64, (*b - *a) as f64);
                let tau = tau.max(span / 50.0);
                let s = (span / tau).sinh();
                *ra * ((db / tau).sinh() / s) + *rb * ((da / tau).sinh() / s)
            }
            Correction::Pchip(p) => p.eval(k as f64),
        }
    }
}

impl Filler<'_> {
    /// The end residual's decay time in frames for [`Correction::Linear`]
    /// ([`FillParams::end_decay_s`](crate::FillParams::end_decay_s), at least
    /// [`FillParams::end_decay_min_frames`](crate::FillParams::end_decay_min_frames)), or
    /// `None` for the straight line.
    pub(super) fn end_decay_frames(&self) -> Option<f64> {
        (self.params.end_decay_s > 0.0)
            .then(|| (self.params.end_decay_s * self.rate_hz).max(self.params.end_decay_min_frames))
    }

    /// The frames that train the whole-file fits: every `stride`-th, at most about
    /// [`FillParams::max_rows`](crate::FillParams::max_rows) of them (neighbouring frames of a fast recording say
    /// nearly the same).
    fn whole_file_frames(&self) -> impl Iterator<Item = (usize, f64)> + use<> {
        (0..self.rows.len())
            .step_by(self.stride())
            .map(|k| (k, 1.0))
    }

    fn stride(&self) -> usize {
        self.rows.len().div_ceil(self.params.max_rows.max(1)).max(1)
    }

    /// The whole-file Gram of `key` (cached) less the rows `frames`, with its design.
    fn whole_file_without(
        &self,
        key: (usize, u128, bool),
        frames: impl IntoIterator<Item = usize>,
    ) -> Option<(Design, Gram)> {
        let cell = {
            let mut cache = self.grams.lock().unwrap_or_else(|e| e.into_inner());
            Arc::clone(cache.entry(key).or_default())
        };
        let (d, g) = cell
            .get_or_init(|| {
                let d = self.design(key.0, key.1, key.2)?;
                let full = self.full.get_or_init(|| {
                    self.rows
                        .full_gram(self.whole_file_frames().map(|(k, _)| k))
                });
                let g =
                    self.rows
                        .gram_from_full(&d, full, self.whole_file_frames().map(|(k, _)| k));
                Some((d, g))
            })
            .as_ref()?;
        Some((d.clone(), self.rows.without(d, g, frames)))
    }

    /// The Gaussian time weight of frame `k` outside `around`, standard deviation `sigma`
    /// frames.
    fn local_weight(k: usize, around: &Range<usize>, sigma: f64) -> f64 {
        let dist = if k < around.start {
            around.start - k
        } else {
            k + 1 - around.end
        } as f64;
        (-0.5 * (dist / sigma).powi(2)).exp()
    }

    /// The fit of `target` on the digits of `mask`, trained on the whole file or (`local`)
    /// the frames near `around` (the gap; `hidden` itself or a stretch tried for it), never
    /// on `hidden`.
    fn fit_for(
        &self,
        scratch: &Scratch,
        target: usize,
        mask: u128,
        hidden: &Range<usize>,
        around: &Range<usize>,
        fit: Fit,
    ) -> Option<(Design, RidgeFit)> {
        let (d, gram) = if fit.local {
            let p = &self.params;
            let sigma = if fit.wide {
                (p.wide_local_s * self.rate_hz).max(p.wide_local_min_frames)
            } else {
                (p.local_s * self.rate_hz).max(p.local_min_frames)
            };
            let reach = (3.0 * sigma).ceil() as usize;
            let span =
                around.start.saturating_sub(reach)..(around.end + reach).min(self.rows.len());
            let mut cache = scratch.local.borrow_mut();
            let (d, g) = cache
                .entry((target, mask, fit.digit, fit.wide, around.start, around.end))
                .or_insert_with(|| {
                    let d = self.design(target, mask, fit.digit)?;
                    let weights = span
                        .clone()
                        .filter(|k| !around.contains(k))
                        .map(|k| (k, Self::local_weight(k, around, sigma)));
                    // Cut from one Gram of every hand column when the partners' fits
                    // (FillParams::partner_weight) share it; else the design's own.
                    if self.params.partner_weight <= 0.0 || !self.rows.in_hand_columns(&d) {
                        return Some((d.clone(), self.rows.gram(&d, weights)));
                    }
                    let g = {
                        let mut full = scratch.local_full.borrow_mut();
                        let full = full
                            .entry((fit.wide, around.start, around.end))
                            .or_insert_with(|| self.rows.full_gram_weighted(weights.clone()));
                        self.rows.gram_from_full_weighted(&d, full, weights)
                    };
                    Some((d, g))
                })
                .as_ref()?;
            let own = hidden
                .clone()
                .filter(|k| span.contains(k) && !around.contains(k))
                .map(|k| (k, Self::local_weight(k, around, sigma)));
            (d.clone(), self.rows.without_weighted(d, g, own))
        } else {
            let stride = self.stride();
            self.whole_file_without(
                (target, mask, fit.digit),
                hidden.clone().filter(|k| k % stride == 0),
            )?
        };
        let fit = self.rows.solve(
            &d,
            &gram,
            self.params.ridge_at(self.rate_hz),
            self.params.min_extra_rows,
        )?;
        Some((d, fit))
    }

    /// The whole-file fit of `target` on the digits of `mask` with the linear terms alone,
    /// trained on every k-th frame outside `hidden` that sees the design's own markers: what
    /// a whole-file fit falls back to when its design has too few training rows among the
    /// frames with every digit marker seen (dense gaps at a low frame rate: 50 gaps in 600
    /// frames at 10 Hz left a ring tip with PCHIP alone, 17–23 mm off, where the linear fit
    /// is 2–4 mm; issue #12, session 17).
    fn linear_fit(
        &self,
        target: usize,
        mask: u128,
        hidden: &Range<usize>,
        digit: bool,
    ) -> Option<(Design, RidgeFit)> {
        let d = self.rows.design_in(target, mask, 0, digit)?;
        let stride = self.stride();
        let train = (0..self.rows.len())
            .filter(|k| k % stride == 0 && !hidden.contains(k))
            .map(|k| (k, 1.0));
        let g = self.rows.gram(&d, train);
        let ridge = self.params.ridge_at(self.rate_hz);
        let fit = self.rows.solve(&d, &g, ridge, self.params.min_extra_rows)?;
        Some((d, fit))
    }

    /// The regression prediction of the hidden frames, in the world. The digits a frame may
    /// use are those seen in it and in `pattern` (per hidden frame: the gap's own pattern
    /// of seen digits, so that a stretch tried for cross-validation is predicted from what
    /// the gap itself has); `per_frame`: each frame from its own digits (one fit per
    /// distinct set), else every frame from the digits allowed throughout. Each fit's
    /// residual at the gap's ends is carried across it ([`FillParams::end_correction`](crate::FillParams::end_correction)).
    pub(super) fn ridge(
        &self,
        scratch: &Scratch,
        marker: usize,
        hidden: &Range<usize>,
        around: &Range<usize>,
        pattern: &[u128],
        how: Fit,
    ) -> Option<Vec<DVec3>> {
        let target = self.rows.finger(marker)?;
        let (left, right) = self.knots(marker, hidden);
        let masks: Vec<u128> = hidden
            .clone()
            .zip(pattern)
            .map(|(k, p)| self.rows.mask(k) & p & !(1u128 << target))
            .collect();
        let all = masks.iter().fold(u128::MAX, |a, m| a & m);
        // One fit per input mask.
        let mut by_mask: Vec<(u128, Design, RidgeFit, Correction)> = Vec::new();
        let frames = self.rows.hand_frames();
        let mut out = Vec::with_capacity(hidden.len());
        for (k, &m) in hidden.clone().zip(&masks) {
            let mask = if how.per_frame { m } else { all };
            if mask == 0 {
                return None;
            }
            let i = match by_mask.iter().position(|e| e.0 == mask) {
                Some(i) => i,
                None => {
                    let fitted = self.fit_for(scratch, target, mask, hidden, around, how);
                    let (d, fit) = match fitted {
                        Some(f) => f,
                        None if !how.local => self.linear_fit(target, mask, hidden, how.digit)?,
                        None => return None,
                    };
                    let c = self.correction(marker, &d, &fit, &left, &right)?;
                    by_mask.push((mask, d, fit, c));
                    by_mask.len() - 1
                }
            };
            let (_, d, fit, c) = &by_mask[i];
            let y = self.rows.predict(d, fit, k) + c.at(k);
            out.push(frames.to_world(k, self.rows.target_to_hand(d, k, y)));
        }
        Some(out)
    }

    /// The residual (observed − predicted) of a fit at the knots that it can predict,
    /// carried across the gap.
    fn correction(
        &self,
        marker: usize,
        d: &Design,
        fit: &RidgeFit,
        left: &[usize],
        right: &[usize],
    ) -> Option<Correction> {
        let residual = |ks: &[usize]| -> Vec<(usize, DVec3)> {
            ks.iter()
                .filter(|&&k| self.rows.predicts(d, k))
                .filter_map(|&k| {
                    let h = self.rows.observed(d, k, marker)?;
                    Some((k, h - self.rows.predict(d, fit, k)))
                })
                .collect()
        };
        let (rl, rr) = (residual(left), residual(right));
        Some(
            match (
                self.params.end_correction,
                rl.last().copied(),
                rr.first().copied(),
            ) {
                (_, None, None) => Correction::Constant(DVec3::ZERO),
                (_, Some((_, r)), None) | (_, None, Some((_, r))) => Correction::Constant(r),
                (EndCorrection::Linear, Some(a), Some(b)) => {
                    Correction::Linear(a, b, self.end_decay_frames())
                }
                (EndCorrection::Pchip, Some(_), Some(_)) => {
                    let all: Vec<(usize, DVec3)> = rl.iter().chain(&rr).copied().collect();
                    let ts: Vec<f64> = all.iter().map(|(k, _)| *k as f64).collect();
                    let ps: Vec<DVec3> = all.iter().map(|(_, r)| *r).collect();
                    Correction::Pchip(pchip3(&ts, &ps)?)
                }
            },
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bridge_meets_both_ends_decays_between_and_is_linear_for_a_long_time() {
        let (a, b) = ((10, DVec3::X), (40, DVec3::Y * 2.0));
        let bridge = Correction::Linear(a, b, Some(5.0));
        assert!((bridge.at(10) - DVec3::X).length() < 1e-12);
        assert!((bridge.at(40) - DVec3::Y * 2.0).length() < 1e-12);
        // Midway, three time constants from either end: little of either residual is left.
        assert!(bridge.at(25).length() < 0.15, "{}", bridge.at(25));
        let line = Correction::Linear(a, b, None);
        let slow = Correction::Linear(a, b, Some(1e4));
        for k in 10..=40 {
            assert!((slow.at(k) - line.at(k)).length() < 1e-5);
            assert!(bridge.at(k).length() <= line.at(k).length() + 1e-12);
        }
    }
}
