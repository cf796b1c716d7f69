//! The gaps' error estimates calibrated over the file. A gap's fill is tried on a few
//! nearby observed stretches of the same length ([`crate::FillParams::cv_windows`]), and
//! its mean error there is what the stretches alone say it will be. But a fill's error
//! grows with how far the marker moves across the gap, while the stretches near a gap mostly
//! hold calmer motion: alone, they overstate the calm gaps' error and understate the fast
//! ones' (measured on the real recording: docs/results.md, "Offline filling", session 20).
//!
//! So, over every stretch of every gap of the file, the fill's error on the stretch is
//! regressed on the mean error of the same gap's other stretches and on the marker's move
//! across the stretch (least squares, neither slope negative), and each gap's estimate is
//! that regression at its own stretches' mean error and its own move. Nothing here knows the
//! gaps' truth: the stretches are observed. With fewer than [`MIN_PAIRS`] stretches in the
//! file (a few gaps), the stretches' mean stands.

use handpose_kinematics::glam::{DMat3, DVec3};

use crate::{FillParams, Prediction};

/// The least number of stretches (over the file's gaps) to calibrate from.
pub const MIN_PAIRS: usize = 20;

/// The least estimate, mm (the regression's intercept may be negative).
const FLOOR_MM: f64 = 1e-3;

/// The calibration `error ≈ a · stretch error + b · move + c` (mm).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Calibration {
    /// Per millimetre of the other stretches' mean error.
    pub a: f64,
    /// Per millimetre of the marker's move across the stretch.
    pub b: f64,
    /// The intercept, mm.
    pub c: f64,
}

impl Calibration {
    /// Fitted to the stretches of `fills` (`None` with fewer than [`MIN_PAIRS`] usable ones
    /// or no solution).
    pub fn fit(fills: &[Option<Prediction>]) -> Option<Calibration> {
        // (other stretches' mean error, move, error) per stretch of a gap with two or more.
        let mut rows: Vec<DVec3> = Vec::new();
        for s in fills.iter().flatten().map(|p| &p.stretches) {
            if s.len() < 2 {
                continue;
            }
            let total: f64 = s.iter().map(|w| w.error_mm).sum();
            for w in s {
                let others = (total - w.error_mm) / (s.len() - 1) as f64;
                rows.push(DVec3::new(others, w.move_mm, w.error_mm));
            }
        }
        if rows.len() < MIN_PAIRS || rows.iter().any(|r| !r.is_finite()) {
            return None;
        }
        // Least squares with the slopes in `keep`; a negative slope is dropped and refitted.
        let solve = |keep: [bool; 2]| -> Option<Calibration> {
            let x = |r: &DVec3| {
                DVec3::new(
                    if keep[0] { r.x } else { 0.0 },
                    if keep[1] { r.y } else { 0.0 },
                    1.0,
                )
            };
            let mut xtx = DMat3::ZERO;
            let mut xty = DVec3::ZERO;
            for r in &rows {
                let v = x(r);
                xtx += DMat3::from_cols(v * v.x, v * v.y, v * v.z);
                xty += v * r.z;
            }
            // A slope left out: its row and column the identity's, its coefficient 0.
            for (i, k) in keep.iter().enumerate() {
                if !k {
                    *xtx.col_mut(i) = DVec3::ZERO;
                    xtx.col_mut(i)[i] = 1.0;
                }
            }
            if xtx.determinant().abs() < 1e-12 {
                return None;
            }
            let [a, b, c] = (xtx.inverse() * xty).to_array();
            Some(Calibration { a, b, c })
        };
        // Each turn leaves out at least one more slope; with none left the fit is the mean.
        let mut keep = [true, true];
        loop {
            match solve(keep) {
                Some(f) if f.a >= 0.0 && f.b >= 0.0 => return Some(f),
                Some(f) => keep = [keep[0] && f.a >= 0.0, keep[1] && f.b >= 0.0],
                // No solution: the moves (then the stretches) all alike, left out.
                None if keep[1] => keep[1] = false,
                None if keep[0] => keep[0] = false,
                None => return None,
            }
        }
    }

    /// The estimate of a gap whose stretches' mean error is `stretch_mm` and whose marker
    /// moved `move_mm` across it, mm.
    pub fn estimate(&self, stretch_mm: f64, move_mm: f64) -> f64 {
        (self.a * stretch_mm + self.b * move_mm + self.c).max(FLOOR_MM)
    }
}

/// With [`FillParams::calibrate_estimates`], each fill's [`Prediction::estimated_error_mm`]
/// set from the calibration over `fills` (those with stretches and a move; the others, and
/// every fill when the calibration cannot be fitted, keep their stretches' mean error).
pub fn calibrate(fills: &mut [Option<Prediction>], params: &FillParams) {
    if !params.calibrate_estimates {
        return;
    }
    let Some(cal) = Calibration::fit(fills) else {
        return;
    };
    for p in fills.iter_mut().flatten() {
        if let (Some(m), false) = (p.move_mm, p.stretches.is_empty()) {
            let mean =
                p.stretches.iter().map(|w| w.error_mm).sum::<f64>() / p.stretches.len() as f64;
            p.estimated_error_mm = Some(cal.estimate(mean, m));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Method, StretchScore};

    /// A fill whose stretches moved `moves` with errors `errors`, its own move `m`.
    fn fill(moves: &[f64], errors: &[f64], m: f64) -> Option<Prediction> {
        let stretches: Vec<StretchScore> = moves
            .iter()
            .zip(errors)
            .map(|(&move_mm, &error_mm)| StretchScore { move_mm, error_mm })
            .collect();
        let e = errors.iter().sum::<f64>() / errors.len() as f64;
        Some(Prediction {
            positions: Vec::new(),
            method: Method::Weighted,
            estimated_error_mm: Some(e),
            stretch_error_mm: Some(e),
            stretches,
            move_mm: Some(m),
            members: Vec::new(),
        })
    }

    #[test]
    fn an_error_that_grows_with_the_move_is_learned_from_the_stretches() {
        // error = 0.1 + 0.03 · move on every stretch, whatever the other stretches say.
        let fills: Vec<Option<Prediction>> = (0..10)
            .map(|g| {
                let moves: Vec<f64> = (0..4).map(|w| ((g * 4 + w) % 13) as f64 * 3.0).collect();
                let errors: Vec<f64> = moves.iter().map(|m| 0.1 + 0.03 * m).collect();
                fill(&moves, &errors, 40.0)
            })
            .collect();
        let cal = Calibration::fit(&fills).unwrap();
        assert!(
            (cal.b - 0.03).abs() < 1e-9 && (cal.c - 0.1).abs() < 1e-9,
            "{cal:?}"
        );
        let mut out = fills.clone();
        calibrate(&mut out, &FillParams::default());
        for (p, before) in out.iter().flatten().zip(fills.iter().flatten()) {
            // A gap moving 40 mm: 1.3 mm, however calm its own stretches were.
            assert!((p.estimated_error_mm.unwrap() - 1.3).abs() < 1e-9);
            assert_eq!(p.stretch_error_mm, before.stretch_error_mm);
        }
    }

    #[test]
    fn moves_all_alike_leave_the_move_out() {
        let fills: Vec<Option<Prediction>> = (0..10)
            .map(|g| {
                let errors: Vec<f64> = (0..4)
                    .map(|w| 0.1 + 0.01 * ((g * 3 + w) % 7) as f64)
                    .collect();
                fill(&[2.0; 4], &errors, 2.0)
            })
            .collect();
        let cal = Calibration::fit(&fills).unwrap();
        assert_eq!(cal.b, 0.0, "{cal:?}");
        assert!(cal.estimate(0.13, 2.0).is_finite());
    }

    #[test]
    fn a_negative_slope_is_dropped_and_too_few_stretches_change_nothing() {
        // The error falls with the move: the move is left out, the mean stands.
        let fills: Vec<Option<Prediction>> = (0..10)
            .map(|g| {
                let moves: Vec<f64> = (0..4).map(|w| (g + w) as f64).collect();
                let errors: Vec<f64> = moves.iter().map(|m| 2.0 - 0.1 * m).collect();
                fill(&moves, &errors, 5.0)
            })
            .collect();
        let cal = Calibration::fit(&fills).unwrap();
        assert!(cal.b == 0.0 && cal.a >= 0.0, "{cal:?}");
        let few: Vec<Option<Prediction>> = fills[..4].to_vec();
        let mut out = few.clone();
        calibrate(&mut out, &FillParams::default());
        assert_eq!(out, few, "16 stretches: below MIN_PAIRS");
        let off = FillParams {
            calibrate_estimates: false,
            ..FillParams::default()
        };
        let mut out = fills.clone();
        calibrate(&mut out, &off);
        assert_eq!(out, fills, "off: nothing changes");
    }
}
