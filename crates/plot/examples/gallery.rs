//! Renders every plot of `handpose-plot` with made-up but plausible data, as
//! PNG and SVG, so they can be looked at.
//!
//! ```text
//! cargo run -p handpose-plot --example gallery -- OUTDIR
//! ```

use std::error::Error;
use std::path::{Path, PathBuf};

use handpose_plot::{
    DigitBar, HandView, Series, calibration_plot_with_reference, calibration_runs_plot,
    fit_error_plot, line_chart, posture_views,
};

/// Deterministic noise in [-1, 1] (a tiny LCG, so the gallery never changes).
struct Noise(u64);

impl Noise {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// A right hand in mm: wrist at the origin, fingers along +y, palm facing
/// -z; `curl` in [0, 1] flexes the fingers towards -z.
fn hand(curl: f64, title: &str, occluded: &[(usize, &str)]) -> HandView {
    // (base x, base y, bone lengths, spread angle in degrees)
    let digits: [(f64, f64, [f64; 3], f64); 5] = [
        (-35.0, 25.0, [45.0, 32.0, 28.0], -40.0), // thumb
        (-24.0, 95.0, [45.0, 25.0, 20.0], -6.0),  // index
        (-4.0, 98.0, [50.0, 30.0, 22.0], 0.0),    // middle
        (15.0, 94.0, [46.0, 28.0, 21.0], 5.0),    // ring
        (32.0, 86.0, [36.0, 21.0, 19.0], 11.0),   // little
    ];
    let names = ["T", "I", "M", "R", "L"];
    let wrist = [0.0, 0.0, 0.0];
    let mut view = HandView {
        title: title.to_string(),
        joints: vec![wrist],
        ..HandView::default()
    };
    let mut markers: Vec<(String, [f64; 3])> = vec![("WR".to_string(), [0.0, 0.0, 8.0])];
    for (d, &(bx, by, bones, spread)) in digits.iter().enumerate() {
        let base = [bx, by, 0.0];
        view.segments.push((wrist, base));
        view.joints.push(base);
        markers.push((format!("{}1", names[d]), [bx, by, 8.0]));
        let (sa, ca) = spread.to_radians().sin_cos();
        let mut p = base;
        let mut pitch = 0.0f64;
        for (k, &len) in bones.iter().enumerate() {
            pitch += curl * if d == 0 { 0.35 } else { 0.75 };
            let (sp, cp) = pitch.sin_cos();
            let q = [p[0] + len * cp * sa, p[1] + len * cp * ca, p[2] - len * sp];
            view.segments.push((p, q));
            view.joints.push(q);
            markers.push((
                format!("{}{}", names[d], k + 2),
                [q[0], q[1], q[2] + 8.0 * cp],
            ));
            p = q;
        }
    }
    let mut noise = Noise(7);
    for (name, m) in markers {
        if let Some((_, label)) = occluded.iter().find(|(_, l)| *l == name) {
            let jitter = [noise.next() * 3.0, noise.next() * 3.0, noise.next() * 3.0];
            view.predicted
                .push([m[0] + jitter[0], m[1] + jitter[1], m[2] + jitter[2]]);
            view.missing_labels.push((*label).to_string());
        } else {
            view.observed.push(m);
        }
    }
    view
}

fn main() -> Result<(), Box<dyn Error>> {
    let out = PathBuf::from(
        std::env::args()
            .nth(1)
            .ok_or("usage: gallery OUTDIR (PNG and SVG files are written there)")?,
    );
    std::fs::create_dir_all(&out)?;
    for ext in ["png", "svg"] {
        render_all(&out, ext)?;
    }
    render_degenerate(&out)?;
    println!("wrote the gallery to {}", out.display());
    Ok(())
}

fn render_all(out: &Path, ext: &str) -> Result<(), Box<dyn Error>> {
    let file = |name: &str| out.join(format!("{name}.{ext}"));

    // Fig. 8 kind: 100 frames at 10 Hz, two occluded intervals.
    let mut noise = Noise(42);
    let n = 100;
    let time: Vec<f64> = (0..n).map(|j| j as f64 / 10.0).collect();
    let predicted: Vec<usize> = (0..n)
        .map(|j| match j {
            28..=31 => 1,
            32..=36 => 2,
            37..=39 => 1,
            63..=71 => 1,
            _ => 0,
        })
        .collect();
    let fit_error: Vec<Option<f64>> = (0..n)
        .map(|j| {
            if j == 67 {
                return None; // a frame where the fit failed
            }
            let base = 0.018 + 0.004 * (j as f64 * 0.15).sin() + 0.002 * noise.next();
            Some(base + 0.012 * predicted[j] as f64 + 0.002 * noise.next().abs())
        })
        .collect();
    fit_error_plot(
        &file("fit_error"),
        &time,
        &fit_error,
        &predicted,
        "Fit error e(j) over a 10 Hz sequence with occlusions",
    )?;

    // Generic line chart: two joint angles with a tracking gap.
    let angle = |phase: f64, amp: f64| -> Vec<(f64, f64)> {
        time.iter()
            .enumerate()
            .map(|(j, &t)| {
                let y = if (45..50).contains(&j) {
                    f64::NAN
                } else {
                    20.0 + amp * (t * 0.9 + phase).sin()
                };
                (t, y)
            })
            .collect()
    };
    line_chart(
        &file("line_chart"),
        "Index finger flexion",
        "time (s)",
        "joint angle (deg)",
        &[
            Series::new("MCP flexion", angle(0.0, 25.0)),
            Series::new("PIP flexion", angle(0.6, 35.0)),
            Series::new("DIP flexion", angle(1.1, 18.0)),
        ],
        &[(2.75, 3.95), (6.25, 7.15)],
    )?;

    // Per-digit calibration bars.
    let bars = [
        ("thumb", 0.021, 0.029),
        ("index", 0.012, 0.019),
        ("middle", 0.010, 0.016),
        ("ring", 0.015, 0.024),
        ("little", 0.024, 0.031),
    ]
    .map(|(d, mean, max)| DigitBar::new(d, mean, max));
    calibration_plot_with_reference(
        &file("calibration_digits"),
        "Scale calibration error per digit (10 runs)",
        "relative bone-length error",
        &bars,
        Some(0.05),
    )?;

    // Fig. 5 kind: E(i) of ten runs for the index finger.
    let runs = [
        0.018, 0.031, 0.012, 0.024, 0.041, 0.015, 0.027, 0.020, 0.035, 0.011,
    ];
    calibration_runs_plot(
        &file("calibration_runs"),
        "Scale calibration of the index finger: E(i) over 10 runs",
        &runs,
        Some(0.05),
    )?;

    // Two frames: an open hand and a curled hand with two occluded tips.
    let views = [
        hand(0.1, "frame 12 (t = 1.2 s): open hand", &[]),
        hand(
            0.8,
            "frame 34 (t = 3.4 s): fist closing, two fingertips occluded",
            &[(0, "I4"), (1, "M4")],
        ),
    ];
    posture_views(&file("posture"), &views)?;
    Ok(())
}

/// Degenerate inputs, to check they still give readable axes.
fn render_degenerate(out: &Path) -> Result<(), Box<dyn Error>> {
    let f = |name: &str| out.join(format!("degenerate_{name}.png"));
    line_chart(&f("line_empty"), "No data", "x", "y", &[], &[])?;
    line_chart(
        &f("line_single"),
        "One point, constant series",
        "x (mm)",
        "y (mm)",
        &[
            Series::new("one point", vec![(1.0, 2.0)]),
            Series::new("constant", vec![(0.0, 2.0), (2.0, 2.0), (3.0, f64::NAN)]),
        ],
        &[(f64::NAN, 1.0)],
    )?;
    fit_error_plot(&f("fit_single"), &[0.5], &[Some(0.02)], &[1], "One frame")?;
    fit_error_plot(&f("fit_empty"), &[], &[], &[], "No frames")?;
    calibration_runs_plot(&f("runs_equal"), "All equal", &[0.02; 4], None)?;
    calibration_plot_with_reference(
        &f("bars_nan"),
        "NaN bars",
        "error",
        &[
            DigitBar::new("thumb", f64::NAN, 0.01),
            DigitBar::new("index", 0.0, 0.0),
        ],
        None,
    )?;
    posture_views(&f("posture_empty"), &[])?;
    posture_views(
        &f("posture_point"),
        &[HandView {
            joints: vec![[1.0, 2.0, 3.0]],
            title: "one joint".into(),
            ..HandView::default()
        }],
    )?;
    Ok(())
}
