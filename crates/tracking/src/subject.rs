//! What this subject's hand does: a linear model of how the digit markers move together,
//! learned online. Over the frames in which the wrist was fit to the palm markers, the
//! moments (count, sum, sum of products) of the digit markers' palm-frame positions are
//! accumulated per *pattern* of hidden markers (every digit marker seen, or one or a few
//! hidden). A hidden marker `h` is predicted by ridge regression on the markers `V` seen in
//! the frame on its own and the neighbouring digits ([`DIGIT_REACH`]), `x̂_h = μ_h + C_hV (C_VV + λI)⁻¹ (x_V − μ_V)`, with the moments of every
//! frame in which `h` and all of `V` were seen (the patterns that hide none of them) — as
//! the causal ridge baseline of `handpose evaluate` does, and in the spirit of the PCA gap
//! filling of Gløersen & Federolf 2016, but streaming: a posture in which some marker is
//! always hidden (a fist hiding the thumb tip) still teaches how the others move together.
//! The regression's residual variance `tr(C_hh − C_hV (C_VV + λI)⁻¹ C_Vh) / 3` says how
//! well it has fit so far.

use std::cell::RefCell;
use std::collections::BTreeMap;
use std::collections::btree_map::Entry;

use handpose_kinematics::glam::DVec3;
use nalgebra::{DMatrix, DVector};

/// Ridge parameter λ, mm² (added to the diagonal of the inputs' covariance).
const RIDGE_MM2: f64 = 0.1;

/// Training frames a regression needs: its input coordinates less this many (at least
/// one; the ridge keeps the system solvable with fewer frames than inputs). On the real
/// recording with injected gaps at 10 Hz (seeds 0–9) requiring 20 frames *more* than the
/// inputs gave 2.88 mm, as many 2.64, 20 fewer 2.39 and one 2.47: early in a file the
/// young regression corrected at the last sighting still beats the blend of the model and
/// the own path it falls back on (docs/results.md, issue #11).
const FRAMES_BELOW_INPUTS: f64 = 20.0;

/// A hidden marker is regressed on the seen markers of its own digit and of the digits
/// at most this far from it in the order thumb, index, middle, ring, little. On the real
/// recording with injected gaps (seeds 0–9, labeled, 10 Hz / 100 Hz) every digit as input
/// gave 2.42 / 0.757 mm; with the shrinkage of a young regression (`YOUNG_FRAMES`) the
/// neighbours (1) 2.05 / 0.759 and the next but one too (2) 2.13 / 0.728. With 600 frames
/// (10 Hz, 60 s) the 27 coordinates of every other marker are more than the frames fit
/// well. 1 brought back the `middle_tip`/`ring_tip` swap of the real excerpt at frames
/// ~170 (the cli test), 2 did not (docs/results.md, issue #11).
const DIGIT_REACH: usize = 2;

/// Members of the ensemble of regressions: member `r` regresses a hidden marker on the
/// seen markers of the digits at most `r` from its own (0 its own digit only, 4 every
/// digit). Each member's errors follow from the inputs it was given, so their average
/// (`crate::occlusion`) is better than any one of them: on the real recording with
/// injected gaps (seeds 0–9, labeled, 100 Hz / 10 Hz) [`DIGIT_REACH`] alone gave
/// 0.728 / 2.196 mm, the average of reaches 1, 2 and 4 0.711 / 2.102, of all five
/// 0.707 / 2.087 (docs/results.md, issue #11).
pub(crate) const ENSEMBLE: usize = 5;

/// The member whose prediction is the subject source of the blend and its judgements:
/// the one of [`DIGIT_REACH`].
pub(crate) const PRIMARY: usize = DIGIT_REACH;

/// A cached regression in continued use (a marker staying hidden) is refit once this many
/// more of its training frames have been accumulated (or their count has grown by a
/// quarter); one not used in the previous frame (a new gap) is refit on any new frame.
const REFIT_FRAMES: f64 = 50.0;

/// Most markers hidden in a frame that is learned.
const MAX_HIDDEN_LEARNED: u32 = 3;

/// Most patterns of hidden markers kept (a frame with a new pattern beyond these is not
/// learned: bounded memory and refit cost whatever the input).
const MAX_PATTERNS: usize = 48;

/// Frames whose products a pattern's moments hold back and add in at once
/// ([`Products::fold`]): each entry of the sum of products is a running sum kept in a
/// register over the batch instead of loaded and stored per frame, in the same order.
const BATCH: usize = 16;

/// The moments of the frames with one pattern of hidden markers (their coordinates zero).
#[derive(Debug, Clone)]
struct Moments {
    count: f64,
    sum: DVector<f64>,
    /// The sum of the products (folded when a regression reads it: the same sums, so
    /// behind a shared reference).
    products: RefCell<Products>,
}

/// The sum of the products of a pattern's frames, the latest few held back.
#[derive(Debug, Clone)]
struct Products {
    /// The sum over the frames before `pending`, in its upper triangle (row ≤ column;
    /// below it zero).
    outer: DMatrix<f64>,
    /// The latest frames (at most [`BATCH`], one after the other, `d` coordinates each),
    /// whose products are not yet in `outer`.
    pending: Vec<f64>,
}

impl Products {
    /// Adds the pending frames' products into `outer`, entry by entry, frame after frame:
    /// every entry is the running sum of the frames' products in frame order, bit for bit.
    fn fold(&mut self) {
        if self.pending.is_empty() {
            return;
        }
        let d = self.outer.nrows();
        let pending = &self.pending;
        let outer = self.outer.as_mut_slice();
        for j in 0..d {
            let col = &mut outer[j * d..j * d + j + 1];
            // Blocks of 8 entries, then of 2, then one.
            let mut blocks = col.chunks_exact_mut(8);
            let mut i0 = 0;
            for block in &mut blocks {
                fold_block::<8>(block, pending, d, j, i0);
                i0 += 8;
            }
            let mut pairs = blocks.into_remainder().chunks_exact_mut(2);
            for block in &mut pairs {
                fold_block::<2>(block, pending, d, j, i0);
                i0 += 2;
            }
            for block in pairs.into_remainder().chunks_exact_mut(1) {
                fold_block::<1>(block, pending, d, j, i0);
            }
        }
        self.pending.clear();
    }
}

/// Entries `i0..i0 + L` of column `j` of the sum of products (`block`) plus the products
/// of the frames `pending` (`d` coordinates each), in frame order, kept in registers.
#[inline]
fn fold_block<const L: usize>(block: &mut [f64], pending: &[f64], d: usize, j: usize, i0: usize) {
    let mut acc = [0.0; L];
    acc.copy_from_slice(block);
    for x in pending.chunks_exact(d) {
        let xj = x[j];
        let xi: &[f64; L] = x[i0..i0 + L].try_into().expect("a block of the column");
        for (a, &xi) in acc.iter_mut().zip(xi) {
            *a += xj * xi;
        }
    }
    block.copy_from_slice(&acc);
}

/// One regression: the markers seen (a mask over the model's markers) predicting one
/// hidden marker.
#[derive(Debug, Clone)]
struct Fit {
    /// Training frames when it was fit.
    at: f64,
    /// [`SubjectModel::frames`] when it was last used.
    used: u64,
    /// The training frames' mean of the inputs (`3|V|`) and of the target.
    mean_v: DVector<f64>,
    mean_h: DVec3,
    /// `(3|V|) × 3` coefficients.
    beta: DMatrix<f64>,
    /// Residual variance per axis over the training frames, mm².
    var: f64,
}

/// The online linear model of the digit markers.
#[derive(Debug, Clone)]
pub(crate) struct SubjectModel {
    /// The set's digit markers this model covers (at most 64).
    markers: Vec<usize>,
    /// Per covered marker and member of the ensemble ([`ENSEMBLE`]), the mask (positions
    /// in `markers`) of the markers on digits within that member's reach of its own: its
    /// possible inputs.
    reach: Vec<[u64; ENSEMBLE]>,
    /// Per mask of hidden markers (positions in `markers`), its frames' moments.
    patterns: BTreeMap<u64, Moments>,
    /// Frames offered to [`SubjectModel::learn`] (learned or not): the model's clock.
    frames: u64,
    /// Working memory of [`SubjectModel::learn`].
    x: DVector<f64>,
}

/// The regressions fit so far, per (mask of seen markers, target) (working memory: refit
/// when stale).
#[derive(Debug, Clone, Default)]
pub(crate) struct SubjectCache {
    fits: BTreeMap<(u64, usize), Option<Fit>>,
    /// Scratch of a prediction: the inputs, centred.
    xv: Vec<f64>,
    /// Per set marker predicted by the last [`SubjectModel::predict`]: its training frames.
    pub(crate) trained: Vec<f64>,
}

impl SubjectModel {
    /// A model of `markers` (indices into the set) on the digits `digit` (one index per
    /// marker, 0 thumb … 4 little), with nothing learned.
    pub(crate) fn new(markers: Vec<usize>, digit: Vec<usize>) -> SubjectModel {
        let mut markers = markers;
        markers.truncate(64);
        let mut digit = digit;
        digit.resize(markers.len(), 0);
        let reach = digit
            .iter()
            .map(|&dh| {
                std::array::from_fn(|r| {
                    (0..digit.len())
                        .filter(|&k| digit[k].abs_diff(dh) <= r)
                        .fold(0u64, |m, k| m | 1 << k)
                })
            })
            .collect();
        let d = 3 * markers.len();
        SubjectModel {
            markers,
            reach,
            patterns: BTreeMap::new(),
            frames: 0,
            x: DVector::zeros(d),
        }
    }

    /// Accumulates a frame (palm-frame positions `palm`, indexed by set marker; a
    /// non-finite position counts as hidden) unless more than [`MAX_HIDDEN_LEARNED`]
    /// markers are hidden or its pattern is new and [`MAX_PATTERNS`] are kept.
    pub(crate) fn learn(&mut self, palm: &[Option<DVec3>]) {
        self.frames += 1;
        let mut hidden = 0u64;
        for (k, &i) in self.markers.iter().enumerate() {
            let p = palm[i].filter(|p| p.is_finite());
            if p.is_none() {
                hidden |= 1 << k;
            }
            let p = p.unwrap_or(DVec3::ZERO);
            self.x[3 * k] = p.x;
            self.x[3 * k + 1] = p.y;
            self.x[3 * k + 2] = p.z;
        }
        self.accumulate(hidden);
    }

    /// [`SubjectModel::learn`]'s frame (`self.x`, the markers of `hidden` zero) added to its
    /// pattern's moments.
    fn accumulate(&mut self, hidden: u64) {
        if self.markers.is_empty() || hidden.count_ones() > MAX_HIDDEN_LEARNED {
            return;
        }
        let d = self.x.len();
        let full = self.patterns.len() >= MAX_PATTERNS;
        let m = match self.patterns.entry(hidden) {
            Entry::Occupied(o) => o.into_mut(),
            Entry::Vacant(_) if full => return,
            Entry::Vacant(v) => v.insert(Moments {
                count: 0.0,
                sum: DVector::zeros(d),
                products: RefCell::new(Products {
                    outer: DMatrix::zeros(d, d),
                    pending: Vec::with_capacity(BATCH * d),
                }),
            }),
        };
        m.count += 1.0;
        m.sum += &self.x;
        // The products in the upper triangle only (row ≤ column): the matrix is symmetric,
        // and the entries below it are never read ([`Moments::outer`]).
        let products = m.products.get_mut();
        products.pending.extend_from_slice(self.x.as_slice());
        if products.pending.len() >= BATCH * d {
            products.fold();
        }
    }

    /// Frames learned in which every marker of `need` (a mask) was seen.
    fn frames_seeing(&self, need: u64) -> f64 {
        self.patterns
            .iter()
            .filter(|(h, _)| *h & need == 0)
            .map(|(_, m)| m.count)
            .sum()
    }

    /// Predicts each marker of the model that is hidden in `palm` from those seen on the
    /// digits within the reach of ensemble member `member` ([`ENSEMBLE`]): per set marker,
    /// `Some((position, variance per axis))` into `out` (others untouched).
    pub(crate) fn predict(
        &self,
        cache: &mut SubjectCache,
        palm: &[Option<DVec3>],
        member: usize,
        out: &mut [Option<(DVec3, f64)>],
    ) {
        let mut seen = 0u64;
        for (k, &i) in self.markers.iter().enumerate() {
            if palm[i].is_some() {
                seen |= 1 << k;
            }
        }
        cache.trained.clear();
        cache.trained.resize(palm.len(), 0.0);
        if seen == 0 {
            return;
        }
        for (h, &i) in self.markers.iter().enumerate() {
            if seen & (1 << h) != 0 {
                continue;
            }
            let mask = seen & self.reach[h][member];
            if mask == 0 {
                continue;
            }
            let have = self.frames_seeing(mask | 1 << h);
            let key = (mask, h);
            let now = self.frames;
            let stale = cache.fits.get(&key).is_none_or(|f| match f {
                None => have > 0.0,
                Some(f) if f.used + 1 < now => have != f.at,
                Some(f) => f.at > have || have - f.at >= REFIT_FRAMES.min(0.25 * f.at),
            });
            if stale {
                let f = self.fit(mask, h, have);
                cache.fits.insert(key, f);
            }
            let Some(Some(fit)) = cache.fits.get_mut(&key) else {
                continue;
            };
            fit.used = now;
            let xv = &mut cache.xv;
            xv.clear();
            for (k, &j) in self.markers.iter().enumerate() {
                if mask & (1 << k) != 0
                    && let Some(p) = palm[j]
                {
                    xv.extend_from_slice(&p.to_array());
                }
            }
            if xv.len() != fit.mean_v.len() {
                continue;
            }
            let mut y = fit.mean_h;
            for (r, (x, m)) in xv.iter().zip(fit.mean_v.iter()).enumerate() {
                let dx = x - m;
                y.x += fit.beta[(r, 0)] * dx;
                y.y += fit.beta[(r, 1)] * dx;
                y.z += fit.beta[(r, 2)] * dx;
            }
            if y.is_finite() {
                cache.trained[i] = fit.at;
                out[i] = Some((y, fit.var));
            }
        }
    }

    /// The regression of marker `h` on the markers of `mask`, from the `have` frames that
    /// saw all of them; `None` with too few frames or a singular system.
    fn fit(&self, mask: u64, h: usize, have: f64) -> Option<Fit> {
        let vis: Vec<usize> = (0..self.markers.len())
            .filter(|&k| mask & (1 << k) != 0)
            .collect();
        let p = 3 * vis.len();
        if have < (p as f64 - FRAMES_BELOW_INPUTS).max(1.0) {
            return None;
        }
        let rows: Vec<usize> = vis
            .iter()
            .chain(std::iter::once(&h))
            .flat_map(|&k| [3 * k, 3 * k + 1, 3 * k + 2])
            .collect();
        let d = rows.len();
        let need = mask | 1 << h;
        let mut sum = DVector::<f64>::zeros(d);
        let mut outer = DMatrix::<f64>::zeros(d, d);
        for (hidden, m) in &self.patterns {
            if hidden & need != 0 {
                continue;
            }
            m.products.borrow_mut().fold();
            let products = m.products.borrow();
            for (a, &ra) in rows.iter().enumerate() {
                sum[a] += m.sum[ra];
                for (b, &rb) in rows.iter().enumerate() {
                    outer[(a, b)] += products.outer[(ra.min(rb), ra.max(rb))];
                }
            }
        }
        let mean = &sum / have;
        let cov = DMatrix::from_fn(d, d, |a, b| outer[(a, b)] / have - mean[a] * mean[b]);
        let cvv = DMatrix::from_fn(p, p, |a, b| {
            cov[(a, b)] + if a == b { RIDGE_MM2 } else { 0.0 }
        });
        let cvh = cov.view((0, p), (p, 3)).clone_owned();
        let beta = cvv.cholesky()?.solve(&cvh);
        let explained = cvh.tr_mul(&beta);
        let var = (0..3)
            .map(|c| cov[(p + c, p + c)] - explained[(c, c)])
            .sum::<f64>()
            / 3.0;
        Some(Fit {
            at: have,
            used: self.frames,
            mean_v: mean.rows(0, p).clone_owned(),
            mean_h: DVec3::new(mean[p], mean[p + 1], mean[p + 2]),
            beta,
            var: var.max(0.0),
        })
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
        let mut m = SubjectModel::new(vec![0, 1, 2, 3], vec![0; 4]);
        let mut cache = SubjectCache::default();
        let mut out = vec![None; 4];
        let mut probe = frame(500);
        let truth = probe[3].unwrap();
        probe[3] = None;
        m.predict(&mut cache, &probe, PRIMARY, &mut out);
        assert!(out[3].is_none(), "predicted with nothing learned");
        for k in 0..400 {
            m.learn(&frame(k));
        }
        m.predict(&mut cache, &probe, PRIMARY, &mut out);
        let (p, var) = out[3].expect("a prediction");
        assert!((p - truth).length() < 1.0, "{p} vs {truth}");
        // The marker itself varies by thousands of mm² per axis.
        assert!(var < 20.0, "residual variance {var}");
        assert!(out[..3].iter().all(Option::is_none));
        // A frame with a marker missing is learned under its own pattern, and teaches the
        // regressions that do not need that marker.
        let before = m.frames_seeing(0b0111);
        m.learn(&probe);
        assert_eq!(m.frames_seeing(0b0111), before + 1.0);
        assert_eq!(m.frames_seeing(0b1111), before);
    }

    #[test]
    fn the_batched_products_are_the_running_sums_bit_for_bit() {
        // 3 · BATCH + 5 frames: folded batches and pending frames alike.
        let mut m = SubjectModel::new(vec![0, 1, 2, 3], vec![0; 4]);
        let frames: Vec<_> = (0..3 * BATCH + 5).map(|k| frame(7 * k + 3)).collect();
        let d = 12;
        let mut want = vec![0.0f64; d * d];
        for f in &frames {
            m.learn(f);
            let x: Vec<f64> = f.iter().flat_map(|p| p.unwrap().to_array()).collect();
            for c in 0..d {
                for r in 0..=c {
                    want[c * d + r] += x[c] * x[r];
                }
            }
            let mut products = m.patterns[&0].products.borrow().clone();
            products.fold();
            for c in 0..d {
                for r in 0..=c {
                    assert_eq!(
                        products.outer[(r, c)].to_bits(),
                        want[c * d + r].to_bits(),
                        "entry ({r}, {c})"
                    );
                }
            }
        }
        assert_eq!(m.patterns[&0].products.borrow().pending.len(), 5 * d);
    }

    #[test]
    fn frames_with_a_marker_always_hidden_still_teach_the_others() {
        // Marker 2 is never seen; marker 3 = marker 0 + marker 1 − c must be learned from
        // those frames alone (a model of complete frames would never predict).
        let mut m = SubjectModel::new(vec![0, 1, 2, 3], vec![0; 4]);
        let mut cache = SubjectCache::default();
        let hide = |k: usize| {
            let mut f = frame(k);
            f[2] = None;
            f
        };
        for k in 0..400 {
            m.learn(&hide(k));
        }
        let mut probe = hide(700);
        let mut out = vec![None; 4];
        m.predict(&mut cache, &probe, PRIMARY, &mut out);
        assert!(out[2].is_none(), "never seen, never predicted");
        assert!(out[3].is_none(), "seen in this frame");
        let truth = probe[3].take().unwrap();
        m.predict(&mut cache, &probe, PRIMARY, &mut out);
        // Marker 3 depends on marker 2 too: from 0 and 1 alone it is known up to c's spread.
        let (p, var) = out[3].expect("a prediction from the frames that hid marker 2");
        assert!(var.is_finite() && var > 0.0);
        assert!(
            (p - truth).length() < 4.0 * (3.0 * var).sqrt(),
            "{p} vs {truth}, var {var}"
        );
    }

    #[test]
    fn markers_of_digits_out_of_reach_are_no_input() {
        // Marker 3 on digit 4 depends on marker 0 (digit 0, four away) too: with it out of
        // reach, moving marker 0 in the probe does not move the prediction, and moving
        // marker 2 (digit 3, a neighbour) does.
        let mut m = SubjectModel::new(vec![0, 1, 2, 3], vec![0, 4, 3, 4]);
        let mut cache = SubjectCache::default();
        for k in 0..400 {
            m.learn(&frame(k));
        }
        let mut probe = frame(500);
        probe[3] = None;
        let predict = |cache: &mut SubjectCache, probe: &[Option<DVec3>]| {
            let mut out = vec![None; 4];
            m.predict(cache, probe, PRIMARY, &mut out);
            out[3].expect("a prediction").0
        };
        let p = predict(&mut cache, &probe);
        assert_eq!(cache.trained[3], m.frames_seeing(0b1110));
        let mut far = probe.clone();
        far[0] = far[0].map(|p| p + DVec3::splat(50.0));
        assert_eq!(predict(&mut cache, &far), p);
        let mut near = probe.clone();
        near[2] = near[2].map(|p| p + DVec3::splat(50.0));
        assert!((predict(&mut cache, &near) - p).length() > 1.0);
    }
}
