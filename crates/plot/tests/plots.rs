//! Every writer, both formats, normal and degenerate inputs, and the failure
//! contract (typed error, nothing left on disk).

use std::fs;
use std::path::Path;

use handpose_plot::{
    DigitBar, HandView, PlotError, Series, calibration_plot, calibration_plot_with_reference,
    calibration_runs_plot, fit_error_plot, line_chart, posture_views,
};

const PNG_SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', b'\r', b'\n', 0x1a, b'\n'];

/// One way of calling a writer; every case is run for PNG and SVG.
type Writer = fn(&Path) -> Result<(), PlotError>;

fn hand() -> HandView {
    let wrist = [0.0, 0.0, 0.0];
    let tips = [
        [-60.0, 90.0, 0.0],
        [-20.0, 180.0, -10.0],
        [30.0, 170.0, -20.0],
    ];
    HandView {
        segments: tips.iter().map(|&t| (wrist, t)).collect(),
        joints: std::iter::once(wrist).chain(tips).collect(),
        observed: tips[..2].iter().map(|t| [t[0], t[1], t[2] + 8.0]).collect(),
        predicted: vec![[30.0, 170.0, -12.0]],
        missing_labels: vec!["M4".into()],
        title: "frame 3".into(),
        up_axis: None,
    }
}

fn cases() -> Vec<(&'static str, Writer)> {
    vec![
        ("line_chart", |p| {
            let s = Series::new(
                "a",
                vec![(0.0, 1.0), (1.0, f64::NAN), (2.0, 3.0), (3.0, 2.0)],
            );
            line_chart(p, "t", "x (s)", "y (mm)", &[s], &[(0.5, 1.5)])
        }),
        ("line_chart_empty", |p| line_chart(p, "", "", "", &[], &[])),
        ("line_chart_empty_series", |p| {
            line_chart(p, "t", "x", "y", &[Series::new("none", vec![])], &[])
        }),
        ("line_chart_one_point", |p| {
            line_chart(p, "t", "x", "y", &[Series::new("p", vec![(1.0, 1.0)])], &[])
        }),
        ("line_chart_all_equal", |p| {
            let s = Series::new("c", vec![(2.0, 5.0), (2.0, 5.0), (2.0, 5.0)]);
            line_chart(p, "t", "x", "y", &[s], &[(2.0, 2.0)])
        }),
        ("line_chart_all_nan", |p| {
            let s = Series::new("n", vec![(f64::NAN, f64::NAN), (1.0, f64::INFINITY)]);
            line_chart(
                p,
                "t",
                "x",
                "y",
                &[s],
                &[(f64::NAN, 1.0), (3.0, f64::NEG_INFINITY)],
            )
        }),
        ("line_chart_huge", |p| {
            let s = Series::new("h", vec![(-f64::MAX, f64::MAX), (f64::MAX, -f64::MAX)]);
            line_chart(p, "t", "x", "y", &[s], &[])
        }),
        ("line_chart_many_series", |p| {
            let series: Vec<Series> = (0..12)
                .map(|k| {
                    Series::new(
                        format!("s{k}"),
                        vec![(0.0, k as f64), (1.0, k as f64 + 1.0)],
                    )
                })
                .collect();
            line_chart(p, "t", "x", "y", &series, &[])
        }),
        ("fit_error", |p| {
            let t: Vec<f64> = (0..30).map(|j| j as f64 * 0.1).collect();
            let e: Vec<Option<f64>> = (0..30)
                .map(|j| (j != 7).then_some(0.02 + 0.001 * j as f64))
                .collect();
            let c: Vec<usize> = (0..30)
                .map(|j| usize::from((10..15).contains(&j)))
                .collect();
            fit_error_plot(p, &t, &e, &c, "fit")
        }),
        ("fit_error_empty", |p| fit_error_plot(p, &[], &[], &[], "")),
        ("fit_error_one_frame", |p| {
            fit_error_plot(p, &[0.0], &[Some(0.01)], &[2], "one")
        }),
        ("fit_error_no_counts", |p| {
            fit_error_plot(p, &[0.0, 0.1], &[Some(0.01), Some(0.01)], &[], "equal")
        }),
        ("fit_error_nan", |p| {
            fit_error_plot(
                p,
                &[f64::NAN, 0.1, 0.2],
                &[Some(f64::NAN), None, Some(f64::INFINITY)],
                &[1, 0, 3],
                "nan",
            )
        }),
        ("fit_error_equal_times", |p| {
            fit_error_plot(p, &[1.0, 1.0, 1.0], &[Some(0.0); 3], &[0, 1, 0], "equal")
        }),
        ("calibration", |p| {
            let bars = [
                DigitBar::new("thumb", 0.02, 0.03),
                DigitBar::new("index", 0.01, 0.02),
            ];
            calibration_plot(p, "cal", "E", &bars)
        }),
        ("calibration_reference", |p| {
            let bars = [DigitBar::new("thumb", 0.02, 0.03)];
            calibration_plot_with_reference(p, "cal", "E", &bars, Some(0.05))
        }),
        ("calibration_empty", |p| {
            calibration_plot(p, "cal", "E", &[])
        }),
        ("calibration_nan", |p| {
            let bars = [
                DigitBar::new("a", f64::NAN, f64::NAN),
                DigitBar::new("b", 0.0, 0.0),
                DigitBar::new("c", -0.01, f64::NAN),
            ];
            calibration_plot_with_reference(p, "cal", "E", &bars, Some(f64::NAN))
        }),
        ("runs", |p| {
            calibration_runs_plot(p, "runs", &[0.01, 0.03, 0.02], Some(0.05))
        }),
        ("runs_empty", |p| {
            calibration_runs_plot(p, "runs", &[], None)
        }),
        ("runs_one", |p| {
            calibration_runs_plot(p, "runs", &[0.02], None)
        }),
        ("runs_equal_nan", |p| {
            calibration_runs_plot(p, "runs", &[0.02, f64::NAN, 0.02, 0.02], Some(0.02))
        }),
        ("runs_many", |p| {
            let runs: Vec<f64> = (0..250).map(|i| (i % 7) as f64 * 0.01).collect();
            calibration_runs_plot(p, "runs", &runs, None)
        }),
        ("posture", |p| posture_views(p, &[hand(), hand()])),
        ("posture_empty", |p| posture_views(p, &[])),
        ("posture_blank_view", |p| {
            posture_views(p, &[HandView::default()])
        }),
        ("posture_one_point_nan", |p| {
            let view = HandView {
                joints: vec![[1.0, 1.0, 1.0], [f64::NAN, 0.0, 0.0]],
                observed: vec![[1.0, 1.0, 1.0]],
                predicted: vec![[f64::INFINITY, 0.0, 0.0]],
                missing_labels: vec!["a".into(), "b".into()],
                segments: vec![([0.0; 3], [f64::NAN; 3])],
                title: String::new(),
                up_axis: Some(2),
            };
            posture_views(p, &[view])
        }),
    ]
}

/// Files in `dir`, so tests can check that nothing (not even a temporary
/// file) was left behind.
fn entries(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

fn check_png(path: &Path) {
    let bytes = fs::read(path).unwrap();
    assert!(
        bytes.len() > 1000,
        "{}: only {} bytes",
        path.display(),
        bytes.len()
    );
    assert_eq!(bytes[..8], PNG_SIGNATURE, "{}", path.display());
}

fn check_svg(path: &Path) {
    let text = fs::read_to_string(path).unwrap();
    assert!(
        text.starts_with("<svg") || text.starts_with("<?xml"),
        "{}: {:?}",
        path.display(),
        &text[..text.len().min(40)]
    );
    assert!(text.trim_end().ends_with("</svg>"), "{}", path.display());
}

#[test]
fn every_writer_writes_png_and_svg() {
    let dir = tempfile::tempdir().unwrap();
    let mut expected = Vec::new();
    for (name, write) in cases() {
        for ext in ["png", "svg"] {
            let path = dir.path().join(format!("{name}.{ext}"));
            write(&path).unwrap_or_else(|e| panic!("{name}.{ext}: {e}"));
            if ext == "png" {
                check_png(&path);
            } else {
                check_svg(&path);
            }
            expected.push(format!("{name}.{ext}"));
        }
    }
    expected.sort();
    assert_eq!(entries(dir.path()), expected, "no temporary files are left");
}

#[test]
fn extension_is_case_insensitive() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("upper.PNG");
    calibration_runs_plot(&path, "runs", &[0.01], None).unwrap();
    check_png(&path);
}

#[test]
fn unsupported_extension_is_an_error_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["plot.jpg", "plot", "plot.png.txt"] {
        for (case, write) in cases() {
            let path = dir.path().join(name);
            let err = write(&path).expect_err(case);
            assert!(
                matches!(err, PlotError::UnsupportedFormat { .. }),
                "{case}: {err}"
            );
            assert_eq!(err.path(), path.as_path());
            assert!(err.to_string().contains(name), "{err}");
        }
    }
    assert!(entries(dir.path()).is_empty());
}

#[test]
fn missing_directory_is_an_error_and_leaves_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("no-such-dir");
    for (case, write) in cases() {
        for ext in ["png", "svg"] {
            let path = missing.join(format!("x.{ext}"));
            let err = write(&path).expect_err(case);
            assert!(matches!(err, PlotError::Io { .. }), "{case}: {err}");
            assert_eq!(err.path(), path.as_path());
        }
    }
    assert!(!missing.exists());
    assert!(entries(dir.path()).is_empty());
}

#[test]
fn target_that_is_a_directory_is_an_error_and_is_kept() {
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("taken.svg");
    fs::create_dir(&target).unwrap();
    let err = calibration_runs_plot(&target, "runs", &[0.01], None).unwrap_err();
    assert!(matches!(err, PlotError::Io { .. }), "{err}");
    assert!(target.is_dir());
    assert_eq!(entries(dir.path()), vec!["taken.svg".to_string()]);
}

#[test]
fn failed_write_keeps_the_previous_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("fit.png");
    fs::write(&path, b"old").unwrap();
    let err = fit_error_plot(&path, &[0.0, 0.1], &[Some(0.01)], &[], "bad").unwrap_err();
    assert!(matches!(
        err,
        PlotError::LengthMismatch {
            times: 2,
            fit_errors: 1,
            predicted_counts: 0,
            ..
        }
    ));
    assert_eq!(fs::read(&path).unwrap(), b"old");
    assert_eq!(entries(dir.path()), vec!["fit.png".to_string()]);
}

#[test]
fn fit_error_lengths_must_match() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("fit.svg");
    let err = fit_error_plot(&path, &[0.0, 0.1], &[None, None], &[1], "bad").unwrap_err();
    assert!(matches!(
        err,
        PlotError::LengthMismatch {
            predicted_counts: 1,
            ..
        }
    ));
    assert!(err.to_string().contains("fit.svg"), "{err}");
    assert!(!path.exists());
}

#[test]
fn rewriting_replaces_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("runs.svg");
    fs::write(&path, b"old").unwrap();
    calibration_runs_plot(&path, "runs", &[0.01, 0.02], Some(0.05)).unwrap();
    check_svg(&path);
}

#[test]
fn svg_contains_the_texts() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("fit.svg");
    fit_error_plot(
        &path,
        &[0.0, 0.1, 0.2],
        &[Some(0.01), Some(0.02), None],
        &[0, 1, 0],
        "My title",
    )
    .unwrap();
    let svg = fs::read_to_string(&path).unwrap();
    for needle in [
        "My title",
        "time (s)",
        "fit error e(j)",
        "markers occluded",
        "no fit",
    ] {
        assert!(svg.contains(needle), "missing {needle:?}");
    }
    calibration_runs_plot(&path, "E(i) < 0.05 & done", &[0.01], None).unwrap();
    let svg = fs::read_to_string(&path).unwrap();
    assert!(svg.contains("E(i) &lt; 0.05 &amp; done"), "text is escaped");
}

#[test]
fn output_is_deterministic() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.png"), dir.path().join("b.png"));
    posture_views(&a, &[hand()]).unwrap();
    posture_views(&b, &[hand()]).unwrap();
    assert_eq!(fs::read(&a).unwrap(), fs::read(&b).unwrap());
}

#[cfg(unix)]
#[test]
fn output_is_not_private_like_a_temporary_file() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("p.png");
    calibration_runs_plot(&path, "runs", &[0.01], None).unwrap();
    let mode = fs::metadata(&path).unwrap().permissions().mode();
    // 0666 less the umask: at least the owner can read and write; with the
    // usual umask 022 the group and others can read.
    assert_eq!(mode & 0o600, 0o600, "{mode:o}");
    assert_ne!(
        mode & 0o777,
        0o600,
        "{mode:o}: still the temporary file's mode"
    );
}

#[test]
fn extreme_values_still_draw() {
    let dir = tempfile::tempdir().unwrap();
    let values = [
        0.0,
        -0.0,
        5e-324,
        1e-300,
        1e-12,
        1.0,
        1.0 + 1e-12,
        -1e300,
        1e300,
        1e301,
        f64::MAX,
        f64::NAN,
        f64::INFINITY,
    ];
    for (k, &a) in values.iter().enumerate() {
        for (m, &b) in values.iter().enumerate() {
            // Mostly SVG: the coordinate arithmetic is shared with PNG, and
            // it is much faster than rasterising 845 pictures.
            let ext = if m == 5 { "png" } else { "svg" };
            let path = dir.path().join(format!("v{k}_{m}.{ext}"));
            let s = Series::new("s", vec![(a, b), (b, a), (1.0, 1.0)]);
            line_chart(&path, "t", "x", "y", &[s], &[(a, b)]).unwrap();
            fit_error_plot(&path, &[a, b], &[Some(b), Some(a)], &[1, 0], "f").unwrap();
            calibration_plot_with_reference(&path, "c", "E", &[DigitBar::new("d", a, b)], Some(b))
                .unwrap();
            calibration_runs_plot(&path, "r", &[a, b], Some(a)).unwrap();
            let view = HandView {
                joints: vec![[a, b, 0.0], [b, a, 1.0]],
                predicted: vec![[a, a, b]],
                ..HandView::default()
            };
            posture_views(&path, &[view]).unwrap();
            if m == 5 {
                check_png(&path);
            } else {
                check_svg(&path);
            }
        }
    }
}
