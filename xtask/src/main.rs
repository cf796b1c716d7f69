//! Project automation for handpose (`cargo xtask <command>`).
//!
//! * `cargo xtask tables` — write `crates/kinematics/src/generated.rs`: the default model
//!   (`fixtures/models/average_right.ron`) and the shipped marker sets
//!   (`fixtures/markersets/*.ron`) as Rust values, and the solution-function coefficient
//!   tables of every model file in `fixtures/models/`, refit by total least squares.
//! * `cargo xtask tables --check` — fail if that file is stale (CI runs this).
//! * `cargo xtask tables --report` — print the fit errors of degrees 2, 3 and 4 per digit
//!   (the table in `docs/model.md`).
//! * `cargo xtask figures` — draw the figures of `docs/results.md` from the CSV files the
//!   experiments wrote into `docs/figures/` (see that page for the commands).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use handpose_io::{markerset, model_ron};
use handpose_kinematics::tables::Method;
use handpose_kinematics::tables::{GENERATED_SETTINGS, TableSettings, fit_hand_tables};
use handpose_kinematics::{BuiltinMarkerSet, HandModel};

mod codegen;
use codegen::{GENERATED_PATH, Inputs, Source, render_generated};

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("xtask lives in the workspace root")
        .to_path_buf()
}

/// The default model's file, relative to the workspace root.
const DEFAULT_MODEL: &str = "fixtures/models/average_right.ron";

/// Reads one file under the workspace root, with the name it is known by.
fn read(root: &Path, file: &str) -> Result<String> {
    std::fs::read_to_string(root.join(file)).with_context(|| format!("reading {file}"))
}

/// The model files of `fixtures/models/`, sorted by file name.
fn models(root: &Path) -> Result<Vec<Source<HandModel>>> {
    let dir = root.join("fixtures/models");
    let mut files: Vec<String> = std::fs::read_dir(&dir)
        .with_context(|| format!("reading {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "ron"))
        .map(|p| {
            let name = p.file_name().unwrap_or_default().to_string_lossy();
            format!("fixtures/models/{name}")
        })
        .collect();
    files.sort();
    files
        .into_iter()
        .map(|file| {
            let text = read(root, &file)?;
            let value = model_ron::parse(&text).with_context(|| format!("parsing {file}"))?;
            Ok(Source { file, text, value })
        })
        .collect()
}

/// The model files, the default among them, and the shipped marker sets'
/// `fixtures/markersets/NAME.ron`.
fn inputs(root: &Path) -> Result<Inputs> {
    let models = models(root)?;
    let default_model = models
        .iter()
        .position(|m| m.file == DEFAULT_MODEL)
        .with_context(|| format!("{DEFAULT_MODEL} is missing"))?;
    let markersets = BuiltinMarkerSet::ALL
        .into_iter()
        .map(|b| {
            let file = format!("fixtures/markersets/{}.ron", b.name());
            let text = read(root, &file)?;
            let value = markerset::parse(&text, markerset::Syntax::Ron)
                .with_context(|| format!("parsing {file}"))?;
            if value.name != b.name() {
                bail!(
                    "{file}: the set is named {:?}, not {:?}",
                    value.name,
                    b.name()
                );
            }
            Ok((b, Source { file, text, value }))
        })
        .collect::<Result<_>>()?;
    Ok(Inputs {
        models,
        default_model,
        markersets,
    })
}

/// Regenerates the tables; with `check`, compares instead of writing.
fn tables(root: &Path, check: bool) -> Result<()> {
    let text = render_generated(&inputs(root)?, &GENERATED_SETTINGS)?;
    let path = root.join(GENERATED_PATH);
    let current = std::fs::read_to_string(&path).unwrap_or_default();
    if current == text {
        eprintln!("{GENERATED_PATH} is up to date");
        return Ok(());
    }
    if check {
        bail!("{GENERATED_PATH} is stale: run `cargo xtask tables` and commit the result");
    }
    std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
    eprintln!("wrote {GENERATED_PATH}");
    Ok(())
}

fn report(root: &Path) -> Result<()> {
    println!(
        "| model | digit | degree | D max mm | D RMS mm | α max ° | B1/B2 max ° | θ_mid max ° | paper IK tip max mm | tip RMS mm |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for Source {
        file, value: model, ..
    } in models(root)?
    {
        for (degree, method) in [
            (2, Method::Tls),
            (3, Method::Tls),
            (4, Method::Tls),
            (2, Method::Ols),
            (3, Method::Ols),
            (4, Method::Ols),
        ] {
            let settings = TableSettings {
                method,
                ..TableSettings::with_degree(degree)
            };
            let t = fit_hand_tables(&model, &settings)?;
            for d in &t.digits {
                let e = &d.error;
                println!(
                    "| {} | {} | {degree} {method:?} | {:.3} | {:.3} | {:.3} | {:.3} | {:.2} | {:.3} | {:.3} |",
                    file.trim_start_matches("fixtures/models/"),
                    d.digit.name(),
                    e.distance_max_mm,
                    e.distance_rms_mm,
                    e.elevation_max_deg,
                    e.bounds_max_deg,
                    e.angle_max_deg,
                    e.position_max_mm,
                    e.position_rms_mm
                );
            }
        }
    }
    Ok(())
}

/// Reads a CSV file with a header into rows of named fields.
fn read_csv(path: &Path) -> Result<Vec<std::collections::HashMap<String, String>>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .with_context(|| format!("{} is empty", path.display()))?
        .split(',')
        .map(str::to_string)
        .collect();
    Ok(lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            header
                .iter()
                .cloned()
                .zip(l.split(',').map(str::to_string))
                .collect()
        })
        .collect())
}

fn num(row: &std::collections::HashMap<String, String>, key: &str) -> f64 {
    row.get(key)
        .and_then(|v| v.parse().ok())
        .unwrap_or(f64::NAN)
}

fn figures(root: &Path) -> Result<()> {
    let dir = root.join("docs/figures");
    let a = dir.join("experiment_5a.csv");
    if a.exists() {
        let rows = read_csv(&a)?;
        let index: Vec<f64> = rows
            .iter()
            .filter(|r| r["config"] == "lien7" && r["digit"] == "index")
            .map(|r| num(r, "e"))
            .collect();
        for ext in ["svg", "png"] {
            handpose_plot::calibration_runs_plot(
                &dir.join(format!("fig5_index_calibration.{ext}")),
                "Index finger: E(i) of 10 calibration runs (lien7)",
                &index,
                Some(0.05),
            )?;
        }
        let configs: Vec<String> = {
            let mut c: Vec<String> = rows.iter().map(|r| r["config"].clone()).collect();
            c.dedup();
            c
        };
        for config in configs {
            let bars: Vec<handpose_plot::DigitBar> = ["thumb", "index", "middle", "ring", "little"]
                .iter()
                .map(|d| {
                    let e: Vec<f64> = rows
                        .iter()
                        .filter(|r| r["config"] == config && r["digit"] == *d)
                        .map(|r| num(r, "e"))
                        .collect();
                    let mean = e.iter().sum::<f64>() / e.len().max(1) as f64;
                    let max = e.iter().cloned().fold(f64::NAN, f64::max);
                    handpose_plot::DigitBar::new(*d, mean, max)
                })
                .collect();
            let slug: String = config
                .split(|c: char| !c.is_ascii_alphanumeric())
                .filter(|w| !w.is_empty())
                .collect::<Vec<_>>()
                .join("-");
            for ext in ["svg", "png"] {
                handpose_plot::calibration_plot_with_reference(
                    &dir.join(format!("calibration_{slug}.{ext}")),
                    &format!("E(i) per digit, {config}: mean and max of 10 runs"),
                    "E(i)",
                    &bars,
                    Some(0.05),
                )?;
            }
        }
        eprintln!("drew the experiment 5a figures");
    }
    let b = dir.join("experiment_5b.csv");
    if b.exists() {
        let rows = read_csv(&b)?;
        let t: Vec<f64> = rows.iter().map(|r| num(r, "time_s")).collect();
        let e: Vec<Option<f64>> = rows
            .iter()
            .map(|r| Some(num(r, "fit_error")).filter(|v| v.is_finite()))
            .collect();
        let k: Vec<usize> = rows
            .iter()
            .map(|r| num(r, "occluded_count").max(0.0) as usize)
            .collect();
        for ext in ["svg", "png"] {
            handpose_plot::fit_error_plot(
                &dir.join(format!("fig8_fit_error.{ext}")),
                &t,
                &e,
                &k,
                "Fit error e(j), 10 Hz, short occlusions (paper Fig. 8)",
            )?;
        }
        eprintln!("drew the experiment 5b figure");
    }
    Ok(())
}

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let root = workspace_root();
    match args.first().map(String::as_str) {
        Some("tables") => {
            let rest = &args[1..];
            if rest.iter().any(|a| a == "--report") {
                report(&root)
            } else {
                for a in rest {
                    if a != "--check" {
                        bail!("unknown flag {a:?} for `tables` (use --check or --report)");
                    }
                }
                tables(&root, rest.iter().any(|a| a == "--check"))
            }
        }
        Some("figures") => figures(&root),
        _ => {
            eprintln!("usage: cargo xtask tables [--check | --report] | cargo xtask figures");
            std::process::exit(2);
        }
    }
}

#[cfg(test)]
mod tests {
    /// Fails when `crates/kinematics/src/generated.rs` does not match the model files.
    #[test]
    fn generated_tables_are_fresh() {
        super::tables(&super::workspace_root(), true).unwrap();
    }
}
