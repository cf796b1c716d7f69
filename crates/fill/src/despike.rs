//! The recording's own short steps taken out of what the fill reads: a marker whose
//! reconstruction jumps by millimetres from one frame to the next and back a few frames
//! later (a camera-set change, not a motion) would otherwise carry the jump into the fills
//! of the markers regressed on it, its digit frame and its own end residuals.
//!
//! A run of frames `k..e` is a step when the marker's velocity changes by more than
//! [`FillParams::despike`](crate::FillParams::despike) times its median change from one
//! frame to the next (over the file: about 0.1 mm at 100 Hz, the reconstruction's noise;
//! at 10 Hz the motion's, 5 mm, so no step is taken for one there) into it and back out of
//! it (`e − k` ≤ [`FillParams::despike_frames`](crate::FillParams::despike_frames)),
//! each against the velocity next to it inside the run as well,
//! the two jumps nearly cancelling: against the velocity either side of the run, `d_k − v`
//! and `d_e − v` opposite within a third of their size. The run is moved back by half their
//! difference. Only the fill's reading of the samples changes; the filled file keeps every
//! observed sample as it was.

use std::ops::Range;

use handpose_kinematics::glam::DVec3;

/// One run of frames a marker's reconstruction sat shifted by `offset` (taken out).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Run {
    /// The marker (column).
    pub marker: usize,
    /// The frames shifted.
    pub frames: Range<usize>,
    /// How far they were off (moved back by this).
    pub offset: DVec3,
}

/// `samples[frame][marker]` with the steps of more than `factor` times the marker's median
/// velocity change and at most `max_frames` long taken out (see the module documentation;
/// `factor` ≤ 0: unchanged), and the runs taken out, by marker then frame.
pub(crate) fn despike_runs(
    samples: &[Vec<Option<DVec3>>],
    factor: f64,
    max_frames: usize,
) -> (Vec<Vec<Option<DVec3>>>, Vec<Run>) {
    let mut out = samples.to_vec();
    let mut runs = Vec::new();
    if factor <= 0.0 || max_frames == 0 {
        return (out, runs);
    }
    let n = samples.len();
    let markers = samples.first().map_or(0, Vec::len);
    for m in 0..markers {
        let mut x: Vec<Option<DVec3>> = out.iter().map(|f| f[m]).collect();
        let mut changes: Vec<f64> = (2..n)
            .filter_map(|k| Some((vel(&x, k)? - vel(&x, k - 1)?).length()))
            .collect();
        if changes.is_empty() {
            continue;
        }
        let h = changes.len() / 2;
        let min_mm = factor * *changes.select_nth_unstable_by(h, f64::total_cmp).1;
        let mut k = 1;
        while k + 1 < n {
            k = match run_at(&x, k, min_mm, max_frames) {
                Some((e, o)) => {
                    for p in x[k..e].iter_mut().flatten() {
                        *p -= o;
                    }
                    runs.push(Run {
                        marker: m,
                        frames: k..e,
                        offset: o,
                    });
                    e + 1
                }
                None => k + 1,
            };
        }
        for (f, p) in out.iter_mut().zip(x) {
            f[m] = p;
        }
    }
    (out, runs)
}

/// The velocity into frame `k` (both samples seen).
fn vel(x: &[Option<DVec3>], k: usize) -> Option<DVec3> {
    Some(x[k]? - x[k.checked_sub(1)?]?)
}

/// The step starting at frame `k`, if one does: its end `e` (the run is `k..e`) and how far
/// it is off.
fn run_at(x: &[Option<DVec3>], k: usize, min_mm: f64, max_frames: usize) -> Option<(usize, DVec3)> {
    let (before, into) = (vel(x, k - 1)?, vel(x, k)?);
    if (into - before).length() <= min_mm {
        return None;
    }
    for e in k + 1..(k + 1).saturating_add(max_frames).min(x.len() - 1) {
        let (back, after) = (vel(x, e)?, vel(x, e + 1)?);
        // The velocity changes out of the run too, not only against the one after it.
        if (back - vel(x, e - 1)?).length() <= min_mm {
            continue;
        }
        let v = (before + after) * 0.5;
        let (a, b) = (into - v, back - v);
        let small = a.length().min(b.length());
        if small > min_mm && (a + b).length() < small / 3.0 {
            return Some((e, (a - b) * 0.5));
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn despike(
        samples: &[Vec<Option<DVec3>>],
        factor: f64,
        max_frames: usize,
    ) -> Vec<Vec<Option<DVec3>>> {
        despike_runs(samples, factor, max_frames).0
    }

    /// One marker moving on a parabola (a real motion), 40 frames.
    fn path() -> Vec<Vec<Option<DVec3>>> {
        (0..40)
            .map(|k| {
                let t = k as f64;
                vec![Some(DVec3::new(t * 0.8, 0.02 * (t - 20.0).powi(2), 5.0))]
            })
            .collect()
    }

    #[test]
    fn a_step_and_back_is_taken_out_and_a_smooth_motion_is_left_alone() {
        let clean = path();
        assert_eq!(despike(&clean, 20.0, 6), clean);
        // The recording's noise: 0.05 mm, alternating.
        let noisy = |mut v: Vec<Vec<Option<DVec3>>>| {
            for (k, f) in v.iter_mut().enumerate() {
                f[0] = f[0].map(|p| p + DVec3::X * if k % 2 == 0 { 0.05 } else { -0.05 });
            }
            v
        };
        let clean = noisy(clean);
        assert_eq!(despike(&clean, 20.0, 6), clean);
        let mut stepped = clean.clone();
        for f in &mut stepped[12..16] {
            f[0] = f[0].map(|p| p + DVec3::new(0.0, 4.0, -3.0));
        }
        // Moved back to within the noise (the velocities either side read it), 5 mm out.
        let out = despike(&stepped, 20.0, 6);
        for (k, (o, c)) in out.iter().zip(&clean).enumerate() {
            assert!((o[0].unwrap() - c[0].unwrap()).length() < 0.25, "frame {k}");
        }
        // Longer than the longest step: left as recorded.
        assert_eq!(despike(&stepped, 20.0, 3), stepped);
        // Off: unchanged.
        assert_eq!(despike(&stepped, 0.0, 6), stepped);
        // Any length at all (the library's parameters are public): no overflow.
        assert_eq!(
            despike(&stepped, 20.0, usize::MAX),
            despike(&stepped, 20.0, 100)
        );
    }

    #[test]
    fn a_step_that_stays_is_not_paired_with_a_later_flicker() {
        // A step that stays at 12, then a one-frame flicker of the same size at 18: against
        // the velocity after 18, the smooth frame 17 would look like the step back of 12.
        let d = DVec3::new(0.0, 4.0, -3.0);
        let mut x = path();
        for f in &mut x[12..] {
            f[0] = f[0].map(|p| p + d);
        }
        x[18][0] = x[18][0].map(|p| p + d);
        let out = despike(&x, 20.0, 6);
        for k in (0..40).filter(|&k| k != 18) {
            assert_eq!(out[k], x[k], "frame {k}");
        }
        assert!((out[18][0].unwrap() - (x[18][0].unwrap() - d)).length() < 0.25);
    }

    #[test]
    fn a_step_that_does_not_come_back_and_missing_samples_are_left_alone() {
        let mut moved = path();
        for f in &mut moved[20..] {
            f[0] = f[0].map(|p| p + DVec3::Y * 5.0);
        }
        assert_eq!(despike(&moved, 20.0, 6), moved);
        let mut holed = path();
        for f in &mut holed[12..16] {
            f[0] = f[0].map(|p| p + DVec3::Y * 5.0);
        }
        holed[16][0] = None;
        assert_eq!(despike(&holed, 20.0, 6), holed);
    }
}
