//! The regression rows of a recording: per frame, every digit marker in the back-of-hand
//! frame, which of them were seen, and the ridge fits of one marker on others over any
//! chosen (weighted) frames.

use std::ops::Range;

use handpose_kinematics::glam::DVec3;
use rayon::prelude::*;

use crate::digit::Sphere;
use crate::frame::HandFrames;
use crate::ridge::{Gram, RidgeFit};

/// Most digit markers a [`HandRows`] keeps (the seen-mask is a `u128`).
pub const MAX_FINGERS: usize = 128;

/// One frame's digit markers in the back-of-hand frame.
#[derive(Debug, Clone)]
struct Row {
    /// Hand-frame coordinates of every digit marker (0 where not seen), `3 · fingers`
    /// columns; then per digit marker the six products of its coordinates' departures from
    /// their whole-file means (`x², y², z², xy, xz, yz`, /100 mm), `6 · fingers` columns;
    /// then per digit marker its coordinates in its digit frame
    /// ([`HandRows::with_digit_frames`]; 0 where none), `3 · fingers` columns.
    x: Vec<f64>,
    /// Bit `c`: digit marker `c` seen (in the support, [`HandRows::with_support`]).
    mask: u128,
    /// Bit `c`: digit marker `c` observed (in the samples proper).
    observed: u128,
    /// The frame has its own back-of-hand frame (palm markers seen), or the recording has
    /// none at all (the world is the hand frame).
    framed: bool,
}

impl Row {
    /// Whether every digit marker (`all`) is seen and observed: a row a full Gram holds.
    fn complete(&self, all: u128) -> bool {
        self.mask == all && self.observed == all
    }
}

/// The hand frames and the regression rows of `samples[frame][marker]`.
#[derive(Debug, Clone)]
pub struct HandRows<'a> {
    samples: &'a [Vec<Option<DVec3>>],
    frames: HandFrames,
    fingers: Vec<usize>,
    rows: Vec<Row>,
    /// Per digit marker (column), the digit marker whose phalanx frame it can be expressed
    /// in, with that marker's sphere.
    partners: Vec<Option<(usize, Sphere)>>,
}

/// Which columns one regression reads: the inputs' hand-frame coordinates, then the
/// target's three.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Design {
    /// Row columns, inputs first, the target's last three.
    cols: Vec<usize>,
    /// The digit markers that must be seen in a training row.
    need: u128,
    /// The target (column).
    target: usize,
    /// The target in its digit frame ([`HandRows::with_digit_frames`]) rather than the
    /// back-of-hand frame.
    in_digit_frame: bool,
}

impl Design {
    /// Number of input columns.
    pub fn inputs(&self) -> usize {
        self.cols.len() - 3
    }
}

impl<'a> HandRows<'a> {
    /// The rows of `samples[frame][marker]`: `palm` are the palm markers (the back-of-hand
    /// frame, [`HandFrames::from_palm`]), `fingers` the digit markers (at most
    /// [`MAX_FINGERS`]; more are ignored).
    pub fn new(samples: &'a [Vec<Option<DVec3>>], palm: &[usize], fingers: &[usize]) -> Self {
        Self::with_support(samples, samples, palm, fingers)
    }

    /// [`HandRows::new`] with the inputs (and the hand frames) read from `support`, the same
    /// frames and markers as `samples` with more of them known (other gaps filled): a
    /// regression may read a digit marker wherever `support` has it, but trains only on
    /// frames where its target is in `samples`.
    pub fn with_support(
        samples: &'a [Vec<Option<DVec3>>],
        support: &[Vec<Option<DVec3>>],
        palm: &[usize],
        fingers: &[usize],
    ) -> Self {
        Self::with_support_in(
            samples,
            support,
            HandFrames::from_palm(support, palm),
            fingers,
        )
    }

    /// [`HandRows::with_support`] in the given back-of-hand `frames` (those of `support`'s
    /// palm markers, e.g. another [`HandRows`]'s when the palm markers are the same).
    pub fn with_support_in(
        samples: &'a [Vec<Option<DVec3>>],
        support: &[Vec<Option<DVec3>>],
        frames: HandFrames,
        fingers: &[usize],
    ) -> Self {
        let fingers: Vec<usize> = fingers.iter().copied().take(MAX_FINGERS).collect();
        let nf = fingers.len();
        // Each frame's row on its own (in parallel).
        let mut rows: Vec<Row> = support
            .par_iter()
            .enumerate()
            .map(|(k, f)| {
                let mut x = vec![0.0; 12 * nf];
                let (mut mask, mut observed) = (0u128, 0u128);
                for (c, &m) in fingers.iter().enumerate() {
                    if let Some(p) = f[m] {
                        x[3 * c..3 * c + 3].copy_from_slice(&frames.to_hand(k, p).to_array());
                        mask |= 1 << c;
                    }
                    if samples[k][m].is_some() {
                        observed |= 1 << c;
                    }
                }
                Row {
                    x,
                    mask,
                    observed,
                    framed: frames.own(k).is_some() || !frames.available,
                }
            })
            .collect();
        // The quadratic columns, about each marker's mean (the means first, then every
        // row on its own, in parallel).
        let means: Vec<Option<[f64; 3]>> = (0..nf)
            .map(|c| {
                let seen: Vec<&Row> = rows.iter().filter(|r| r.mask & (1 << c) != 0).collect();
                if seen.is_empty() {
                    return None;
                }
                let mut mean = [0.0; 3];
                for r in &seen {
                    for (a, m) in mean.iter_mut().enumerate() {
                        *m += r.x[3 * c + a] / seen.len() as f64;
                    }
                }
                Some(mean)
            })
            .collect();
        rows.par_iter_mut().for_each(|r| {
            for (c, mean) in means.iter().enumerate() {
                let Some(mean) = mean.filter(|_| r.mask & (1 << c) != 0) else {
                    continue;
                };
                let d = [0, 1, 2].map(|a| (r.x[3 * c + a] - mean[a]) / 10.0);
                let q = [
                    d[0] * d[0],
                    d[1] * d[1],
                    d[2] * d[2],
                    d[0] * d[1],
                    d[0] * d[2],
                    d[1] * d[2],
                ];
                r.x[3 * nf + 6 * c..3 * nf + 6 * c + 6].copy_from_slice(&q);
            }
        });
        HandRows {
            samples,
            frames,
            fingers,
            rows,
            partners: vec![None; nf],
        }
    }

    /// Gives each digit marker (column `c`) with `partner[c]` a digit frame: the sphere of
    /// the partner's path ([`Sphere::fit`], kept when its rms is at most `max_rms_mm`), in
    /// whose turning frame the marker's coordinates become regression columns and PCHIP
    /// knots ([`HandRows::design_in`], [`HandRows::digit_local`]).
    pub fn with_digit_frames(mut self, partner: &[Option<usize>], max_rms_mm: f64) -> Self {
        let nf = self.fingers.len();
        let partner: Vec<Option<usize>> = (0..nf)
            .map(|c| {
                partner
                    .get(c)
                    .copied()
                    .flatten()
                    .filter(|&p| p < nf && p != c)
            })
            .collect();
        // Each partner's sphere once (in parallel), then every row's digit-frame columns on
        // their own (in parallel).
        let spheres: Vec<Option<Sphere>> = (0..nf)
            .into_par_iter()
            .map(|p| {
                if !partner.contains(&Some(p)) {
                    return None;
                }
                let pts: Vec<DVec3> = (0..self.rows.len())
                    .filter(|&k| self.rows[k].mask & (1 << p) != 0)
                    .map(|k| DVec3::from_slice(&self.rows[k].x[3 * p..3 * p + 3]))
                    .collect();
                Sphere::fit(&pts).filter(|s| s.rms_mm <= max_rms_mm)
            })
            .collect();
        for (c, p) in partner.iter().enumerate() {
            self.partners[c] = p.and_then(|p| Some((p, spheres[p]?)));
        }
        let partners = &self.partners;
        self.rows.par_iter_mut().for_each(|r| {
            for (c, &(p, s)) in partners
                .iter()
                .enumerate()
                .filter_map(|(c, e)| e.as_ref().map(|e| (c, e)))
            {
                let both = (1u128 << c) | (1u128 << p);
                if r.mask & both == both {
                    let at = |j: usize| DVec3::from_slice(&r.x[3 * j..3 * j + 3]);
                    let l = s.to_local(at(p), at(c));
                    r.x[9 * nf + 3 * c..9 * nf + 3 * c + 3].copy_from_slice(&l.to_array());
                }
            }
        });
        self
    }

    /// The digit marker (column) whose phalanx frame column `c` has, if any.
    pub fn partner(&self, c: usize) -> Option<usize> {
        self.partners.get(c).copied().flatten().map(|(p, _)| p)
    }

    /// `marker` (column `c`) in its digit frame in `frame`, when it and its partner are seen.
    pub fn digit_local(&self, frame: usize, c: usize) -> Option<DVec3> {
        let (p, _) = self.partners.get(c).copied().flatten()?;
        let both = (1u128 << c) | (1u128 << p);
        let r = &self.rows[frame];
        let nf = self.fingers.len();
        (r.mask & both == both).then(|| DVec3::from_slice(&r.x[9 * nf + 3 * c..9 * nf + 3 * c + 3]))
    }

    /// `l`, column `c`'s digit-frame coordinates, in the back-of-hand frame of `frame`
    /// (its partner must be seen there).
    pub fn digit_to_hand(&self, frame: usize, c: usize, l: DVec3) -> Option<DVec3> {
        let (p, s) = self.partners.get(c).copied().flatten()?;
        let r = &self.rows[frame];
        (r.mask & (1 << p) != 0).then(|| s.to_hand(DVec3::from_slice(&r.x[3 * p..3 * p + 3]), l))
    }

    /// The samples the rows were made of.
    pub fn samples(&self) -> &'a [Vec<Option<DVec3>>] {
        self.samples
    }

    /// Number of frames.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// Whether there are no frames.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// The back-of-hand frames.
    pub fn hand_frames(&self) -> &HandFrames {
        &self.frames
    }

    /// The digit markers (marker indices), in column order.
    pub fn fingers(&self) -> &[usize] {
        &self.fingers
    }

    /// The digit index (column group) of `marker`, if it is a digit marker.
    pub fn finger(&self, marker: usize) -> Option<usize> {
        self.fingers.iter().position(|&m| m == marker)
    }

    /// Bit `c` set: digit marker `c` seen in `frame`.
    pub fn mask(&self, frame: usize) -> u128 {
        self.rows[frame].mask
    }

    /// Marker `marker` in the hand frame of `frame` (causal pose), if seen.
    pub fn hand(&self, frame: usize, marker: usize) -> Option<DVec3> {
        self.samples[frame][marker].map(|p| self.frames.to_hand(frame, p))
    }

    /// Digit marker column `c` in the hand frame of `frame`, if seen in the support
    /// ([`HandRows::with_support`]: observed, or another gap's fill).
    pub fn input(&self, frame: usize, c: usize) -> Option<DVec3> {
        let r = &self.rows[frame];
        (r.mask >> c & 1 == 1).then(|| DVec3::from_slice(&r.x[3 * c..3 * c + 3]))
    }

    /// The regression of digit `target` on the digits of `mask` (the target itself
    /// excluded); `None` when no input remains.
    pub fn design(&self, target: usize, mask: u128) -> Option<Design> {
        self.design_quadratic(target, mask, 0)
    }

    /// [`HandRows::design`] with also the quadratic terms of the inputs in `quadratic`
    /// (bit `c`: digit marker `c`; only those in `mask` count).
    pub fn design_quadratic(&self, target: usize, mask: u128, quadratic: u128) -> Option<Design> {
        self.design_in(target, mask, quadratic, false)
    }

    /// [`HandRows::design_quadratic`], with `in_digit_frame` the target in its digit frame
    /// (its partner then also needed in every row; `None` without a digit frame).
    pub fn design_in(
        &self,
        target: usize,
        mask: u128,
        quadratic: u128,
        in_digit_frame: bool,
    ) -> Option<Design> {
        let partner = if in_digit_frame {
            Some(self.partner(target).filter(|&p| mask & (1 << p) != 0)?)
        } else {
            None
        };
        let inputs: Vec<usize> = (0..self.fingers.len())
            .filter(|&c| c != target && mask & (1 << c) != 0)
            .collect();
        if inputs.is_empty() {
            return None;
        }
        let nf = self.fingers.len();
        let need = inputs.iter().fold(1u128 << target, |m, &c| m | 1 << c)
            | partner.map_or(0, |p| 1u128 << p);
        let out = if in_digit_frame {
            9 * nf + 3 * target
        } else {
            3 * target
        };
        let cols = inputs
            .iter()
            .flat_map(|&c| 3 * c..3 * c + 3)
            .chain(
                inputs
                    .iter()
                    .filter(|&&c| quadratic & (1 << c) != 0)
                    .flat_map(|&c| 3 * nf + 6 * c..3 * nf + 6 * c + 6),
            )
            .chain(out..out + 3)
            .collect();
        Some(Design {
            cols,
            need,
            target,
            in_digit_frame,
        })
    }

    /// Whether `frame` can train `d`: its own hand frame, the target observed and every
    /// input seen.
    pub fn trains(&self, d: &Design, frame: usize) -> bool {
        let r = &self.rows[frame];
        r.framed && r.mask & d.need == d.need && r.observed & (1 << d.target) != 0
    }

    /// Whether `frame` can be predicted by `d`: every input seen.
    pub fn predicts(&self, d: &Design, frame: usize) -> bool {
        let (inputs, r) = (d.need & !(1u128 << d.target), &self.rows[frame]);
        r.mask & inputs == inputs
    }

    fn row_into(&self, d: &Design, frame: usize, buf: &mut Vec<f64>) {
        buf.clear();
        buf.extend(d.cols.iter().map(|&c| self.rows[frame].x[c]));
    }

    /// The Gram matrix of `d` over `frames` (frame, weight), the frames that cannot train
    /// it skipped.
    pub fn gram(&self, d: &Design, frames: impl IntoIterator<Item = (usize, f64)>) -> Gram {
        let mut g = Gram::new(d.cols.len());
        let mut x = Vec::with_capacity(d.cols.len());
        for (k, w) in frames {
            if w > 0.0 && self.trains(d, k) {
                self.row_into(d, k, &mut x);
                g.add_weighted(&x, w);
            }
        }
        g
    }

    /// The unit-weight Gram matrix of every column over the frames of `frames` in which
    /// every digit marker is seen and the hand has its own frame (what
    /// [`HandRows::gram_from_full`] cuts designs from).
    pub fn full_gram(&self, frames: impl IntoIterator<Item = usize>) -> Gram {
        let all = self.all_fingers();
        let dim = self.rows.first().map_or(0, |r| r.x.len());
        let mut g = Gram::new(dim);
        for k in frames {
            let r = &self.rows[k];
            if r.framed && r.complete(all) {
                g.add(&r.x);
            }
        }
        g
    }

    /// The columns every regression in the back-of-hand frame draws from (the positions
    /// and their quadratic terms, not the digit-frame coordinates).
    pub fn hand_columns(&self) -> usize {
        9 * self.fingers.len()
    }

    /// Whether `d` uses only the first [`HandRows::hand_columns`] columns (what
    /// [`HandRows::gram_from_full_weighted`] can cut it from).
    pub fn in_hand_columns(&self, d: &Design) -> bool {
        d.cols.iter().all(|&c| c < self.hand_columns())
    }

    /// The Gram matrix of the first [`HandRows::hand_columns`] columns over `frames`
    /// (frame, weight) in which every digit marker is seen and the hand has its own frame
    /// (what [`HandRows::gram_from_full_weighted`] cuts designs from).
    pub fn full_gram_weighted(&self, frames: impl IntoIterator<Item = (usize, f64)>) -> Gram {
        let all = self.all_fingers();
        let dim = self.hand_columns();
        let mut g = Gram::new(dim);
        for (k, w) in frames {
            let r = &self.rows[k];
            if w > 0.0 && r.framed && r.complete(all) {
                g.add_weighted(&r.x[..dim], w);
            }
        }
        g
    }

    /// [`HandRows::gram`] of `d` (in [`HandRows::in_hand_columns`]) over `frames` (frame,
    /// weight), from `full` (the [`HandRows::full_gram_weighted`] of the same frames): its
    /// columns cut, plus the frames that train `d` without every digit marker seen. The
    /// same sums as [`HandRows::gram`] but for their order.
    pub fn gram_from_full_weighted(
        &self,
        d: &Design,
        full: &Gram,
        frames: impl IntoIterator<Item = (usize, f64)>,
    ) -> Gram {
        let all = self.all_fingers();
        let mut g = full.select(&d.cols);
        let mut x = Vec::with_capacity(d.cols.len());
        for (k, w) in frames {
            let r = &self.rows[k];
            if w > 0.0 && !r.complete(all) && self.trains(d, k) {
                self.row_into(d, k, &mut x);
                g.add_weighted(&x, w);
            }
        }
        g
    }

    fn all_fingers(&self) -> u128 {
        (0..self.fingers.len()).fold(0u128, |m, c| m | 1 << c)
    }

    /// [`HandRows::gram`] of `d` over the unit-weight `frames`, from `full` (the
    /// [`HandRows::full_gram`] of the same frames): its columns cut, plus the frames that
    /// train `d` without every digit marker seen.
    pub fn gram_from_full(
        &self,
        d: &Design,
        full: &Gram,
        frames: impl IntoIterator<Item = usize>,
    ) -> Gram {
        let all = self.all_fingers();
        let mut g = full.select(&d.cols);
        let mut x = Vec::with_capacity(d.cols.len());
        for k in frames {
            let r = &self.rows[k];
            if !r.complete(all) && self.trains(d, k) {
                self.row_into(d, k, &mut x);
                g.add(&x);
            }
        }
        g
    }

    /// `g` without the unit-weight rows of `frames` (they must have trained it).
    pub fn without(&self, d: &Design, g: &Gram, frames: impl IntoIterator<Item = usize>) -> Gram {
        let mut g = g.clone();
        let mut x = Vec::with_capacity(d.cols.len());
        for k in frames {
            if self.trains(d, k) {
                self.row_into(d, k, &mut x);
                g.remove(&x);
            }
        }
        g
    }

    /// `g` without the rows of `frames` at their weights (they must have trained it).
    pub fn without_weighted(
        &self,
        d: &Design,
        g: &Gram,
        frames: impl IntoIterator<Item = (usize, f64)>,
    ) -> Gram {
        let mut g = g.clone();
        let mut x = Vec::with_capacity(d.cols.len());
        for (k, w) in frames {
            if w > 0.0 && self.trains(d, k) {
                self.row_into(d, k, &mut x);
                g.remove_weighted(&x, w);
            }
        }
        g
    }

    /// The ridge fit of `d` from `g` with penalty `ridge_mm2` per unit of weight; `None`
    /// with fewer than `inputs + min_extra_rows` rows or a singular system.
    pub fn solve(
        &self,
        d: &Design,
        g: &Gram,
        ridge_mm2: f64,
        min_extra_rows: usize,
    ) -> Option<RidgeFit> {
        let p = d.inputs();
        g.fit(
            &(0..p).collect::<Vec<_>>(),
            &[p, p + 1, p + 2],
            ridge_mm2,
            p + min_extra_rows,
        )
    }

    /// `marker`'s observed value in `frame` in the coordinates of `d`'s target (hand or
    /// digit frame).
    pub fn observed(&self, d: &Design, frame: usize, marker: usize) -> Option<DVec3> {
        if d.in_digit_frame {
            self.digit_local(frame, d.target)
        } else {
            self.hand(frame, marker)
        }
    }

    /// `y`, in the coordinates of `d`'s target, in the back-of-hand frame of `frame`.
    pub fn target_to_hand(&self, d: &Design, frame: usize, y: DVec3) -> DVec3 {
        if d.in_digit_frame {
            self.digit_to_hand(frame, d.target, y).unwrap_or(DVec3::NAN)
        } else {
            y
        }
    }

    /// The prediction of `d`'s target (its coordinates) in `frame` (its inputs must be seen).
    pub fn predict(&self, d: &Design, fit: &RidgeFit, frame: usize) -> DVec3 {
        let x = &self.rows[frame].x;
        let mut y = [0.0; 3];
        fit.predict_into(|i| x[d.cols[i]], &mut y);
        DVec3::from_array(y)
    }

    /// The unweighted ridge fit of `d` on the frames `train`.
    pub fn fit(
        &self,
        d: &Design,
        train: Range<usize>,
        ridge_mm2: f64,
        min_extra_rows: usize,
    ) -> Option<RidgeFit> {
        let g = self.gram(d, train.map(|k| (k, 1.0)));
        self.solve(d, &g, ridge_mm2, min_extra_rows)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_design_cut_from_the_full_weighted_gram_is_its_own_gram() {
        // Three palm markers, three digit markers moving, one of them missing now and then.
        let samples: Vec<Vec<Option<DVec3>>> = (0..400)
            .map(|k| {
                let t = k as f64 * 0.01;
                let a = DVec3::new(10.0 * t.sin(), 5.0 * (1.3 * t).cos(), 2.0 * t);
                let b = DVec3::new(a.y, (2.1 * t).sin(), a.x * 0.3);
                let c = a * 0.5 + b;
                vec![
                    Some(DVec3::ZERO),
                    Some(DVec3::new(50.0, 0.0, 0.0)),
                    Some(DVec3::new(0.0, 40.0, 0.0)),
                    Some(a + DVec3::X * 100.0),
                    (k % 7 != 3).then_some(b + DVec3::X * 120.0),
                    Some(c + DVec3::X * 140.0),
                ]
            })
            .collect();
        let rows = HandRows::new(&samples, &[0, 1, 2], &[3, 4, 5]);
        let weights = (0..400).map(|k| (k, (-(k as f64 - 200.0).powi(2) / 5000.0).exp()));
        let full = rows.full_gram_weighted(weights.clone());
        for (target, mask) in [(0, 0b110), (1, 0b101), (2, 0b001)] {
            let d = rows.design_in(target, mask, mask, false).unwrap();
            assert!(rows.in_hand_columns(&d));
            let direct = rows
                .solve(&d, &rows.gram(&d, weights.clone()), 0.02, 5)
                .unwrap();
            let cut = rows
                .solve(
                    &d,
                    &rows.gram_from_full_weighted(&d, &full, weights.clone()),
                    0.02,
                    5,
                )
                .unwrap();
            for k in (0..400).step_by(37).filter(|&k| rows.predicts(&d, k)) {
                let (p, q) = (rows.predict(&d, &direct, k), rows.predict(&d, &cut, k));
                assert!(
                    (p - q).length() < 1e-8,
                    "target {target} frame {k}: {p} {q}"
                );
            }
        }
    }
}
