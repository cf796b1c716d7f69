//! The paper's experiment 5a: mean `E(i)` over 10 synthetic subjects per digit below the
//! paper's 0.05 (lien7), and what the other marker sets achieve. The bounds are the values
//! measured with `examples/experiment_5a.rs` (see the crate docs) plus a margin.

mod common;

use handpose_calibration::CalibrationParams;
use handpose_kinematics::Digit;

fn check(set: &str, place_palm: bool, mean_bound: f64, max_bound: f64) {
    let params = CalibrationParams {
        place_palm,
        ..CalibrationParams::default()
    };
    let res = common::experiment(set, 10, &params);
    for d in Digit::ALL {
        let (mean, max) = res[d.index()];
        eprintln!(
            "{set} (place_palm {place_palm}) {:>6}: mean E {mean:.4}, max E {max:.4}",
            d.name()
        );
        assert!(
            mean < mean_bound,
            "{set} {}: mean E {mean:.4} >= {mean_bound}",
            d.name()
        );
        assert!(
            max < max_bound,
            "{set} {}: max E {max:.4} >= {max_bound}",
            d.name()
        );
    }
}

#[test]
fn lien7_mean_error_is_below_the_papers_figure() {
    // Measured: mean 0.015–0.018, max 0.050 (ring). The paper: mean below 0.05.
    check("lien7", true, 0.025, 0.07);
}

#[test]
fn dorsum3_tips_matches_lien7() {
    // Measured: mean 0.014–0.018, max 0.050.
    check("dorsum3-tips", true, 0.025, 0.07);
}

#[test]
fn glove13_link_markers_determine_the_scales() {
    // With the set's own palm placement (the one the synthetic markers were made with):
    // measured mean 0.003–0.008, max 0.016.
    check("glove13", false, 0.012, 0.03);
    // With the functional placement and geometry: measured mean 0.022–0.028, max 0.057
    // (before the per-digit geometry fit: mean 0.024–0.038, max 0.073).
    check("glove13", true, 0.04, 0.08);
}
