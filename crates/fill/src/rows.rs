//! The regression rows of a recording: per frame, every digit marker in the back-of-hand
//! frame, which of them were seen, and the ridge fits of one marker on others over any
//! chosen (weighted) frames.

use std::ops::Range;

use handpose_kinematics::glam::DVec3;

use crate::frame::HandFrames;
use crate::ridge::{Gram, RidgeFit};

/// Most digit markers a [`HandRows`] keeps (the seen-mask is a `u128`).
pub const MAX_FINGERS: usize = 128;

/// One frame's digit markers in the back-of-hand frame.
#[derive(Debug, Clone)]
struct Row {
    /// Hand-frame coordinates of every digit marker (0 where not seen), `3 · fingers`
    /// columns; then per digit marker the six products of its coordinates' departures from
    /// their whole-file means (`x², y², z², xy, xz, yz`, /100 mm), `6 · fingers` columns.
    x: Vec<f64>,
    /// Bit `c`: digit marker `c` seen.
    mask: u128,
    /// The frame has its own back-of-hand frame (palm markers seen).
    framed: bool,
}

/// The hand frames and the regression rows of `samples[frame][marker]`.
#[derive(Debug, Clone)]
pub struct HandRows<'a> {
    samples: &'a [Vec<Option<DVec3>>],
    frames: HandFrames,
    fingers: Vec<usize>,
    rows: Vec<Row>,
}

/// Which columns one regression reads: the inputs' hand-frame coordinates, then the
/// target's three.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Design {
    /// Row columns, inputs first, the target's last three.
    cols: Vec<usize>,
    /// The digit markers that must be seen in a training row.
    need: u128,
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
        let frames = HandFrames::from_palm(samples, palm);
        let fingers: Vec<usize> = fingers.iter().copied().take(MAX_FINGERS).collect();
        let nf = fingers.len();
        let mut rows: Vec<Row> = samples
            .iter()
            .enumerate()
            .map(|(k, f)| {
                let mut x = vec![0.0; 9 * nf];
                let mut mask = 0u128;
                for (c, &m) in fingers.iter().enumerate() {
                    if let Some(p) = f[m] {
                        x[3 * c..3 * c + 3].copy_from_slice(&frames.to_hand(k, p).to_array());
                        mask |= 1 << c;
                    }
                }
                Row {
                    x,
                    mask,
                    framed: frames.own(k).is_some(),
                }
            })
            .collect();
        // The quadratic columns, about each marker's mean.
        for c in 0..nf {
            let seen: Vec<&Row> = rows.iter().filter(|r| r.mask & (1 << c) != 0).collect();
            if seen.is_empty() {
                continue;
            }
            let mut mean = [0.0; 3];
            for r in &seen {
                for (a, m) in mean.iter_mut().enumerate() {
                    *m += r.x[3 * c + a] / seen.len() as f64;
                }
            }
            for r in rows.iter_mut().filter(|r| r.mask & (1 << c) != 0) {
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
        }
        HandRows {
            samples,
            frames,
            fingers,
            rows,
        }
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

    /// The regression of digit `target` on the digits of `mask` (the target itself
    /// excluded); `None` when no input remains.
    pub fn design(&self, target: usize, mask: u128) -> Option<Design> {
        self.design_quadratic(target, mask, 0)
    }

    /// [`HandRows::design`] with also the quadratic terms of the inputs in `quadratic`
    /// (bit `c`: digit marker `c`; only those in `mask` count).
    pub fn design_quadratic(&self, target: usize, mask: u128, quadratic: u128) -> Option<Design> {
        let inputs: Vec<usize> = (0..self.fingers.len())
            .filter(|&c| c != target && mask & (1 << c) != 0)
            .collect();
        if inputs.is_empty() {
            return None;
        }
        let nf = self.fingers.len();
        let need = inputs.iter().fold(1u128 << target, |m, &c| m | 1 << c);
        let cols = inputs
            .iter()
            .flat_map(|&c| 3 * c..3 * c + 3)
            .chain(
                inputs
                    .iter()
                    .filter(|&&c| quadratic & (1 << c) != 0)
                    .flat_map(|&c| 3 * nf + 6 * c..3 * nf + 6 * c + 6),
            )
            .chain(3 * target..3 * target + 3)
            .collect();
        Some(Design { cols, need })
    }

    /// Whether `frame` can train `d`: its own hand frame, the target and every input seen.
    pub fn trains(&self, d: &Design, frame: usize) -> bool {
        let r = &self.rows[frame];
        r.framed && r.mask & d.need == d.need
    }

    /// Whether `frame` can be predicted by `d`: every input seen.
    pub fn predicts(&self, d: &Design, frame: usize) -> bool {
        let inputs = d.need & !(1u128 << (d.cols[d.cols.len() - 1] / 3));
        self.rows[frame].mask & inputs == inputs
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

    /// The prediction of `d`'s target (hand frame) in `frame` (its inputs must be seen).
    pub fn predict(&self, d: &Design, fit: &RidgeFit, frame: usize) -> DVec3 {
        let mut x = Vec::with_capacity(d.cols.len());
        self.row_into(d, frame, &mut x);
        let y = fit.predict(&x);
        DVec3::new(y[0], y[1], y[2])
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
