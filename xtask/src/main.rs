//! Project automation for handpose (`cargo xtask <command>`).
//!
//! * `cargo xtask tables` — refit the solution-function coefficient tables of every model
//!   file in `fixtures/models/` by total least squares and write
//!   `crates/kinematics/src/generated.rs`.
//! * `cargo xtask tables --check` — fail if that file is stale (CI runs this).
//! * `cargo xtask tables --report` — print the fit errors of degrees 2, 3 and 4 per digit
//!   (the table in `docs/model.md`).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use handpose_kinematics::HandModel;
use handpose_kinematics::tables::Method;
use handpose_kinematics::tables::{
    GENERATED_PATH, GENERATED_SETTINGS, TableSettings, fit_hand_tables, render_generated,
};

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("xtask lives in the workspace root")
        .to_path_buf()
}

/// The model files of `fixtures/models/`, sorted by file name.
fn models(root: &Path) -> Result<Vec<(String, HandModel)>> {
    let dir = root.join("fixtures/models");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .with_context(|| format!("reading {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "ron"))
        .collect();
    files.sort();
    files
        .into_iter()
        .map(|p| {
            let text =
                std::fs::read_to_string(&p).with_context(|| format!("reading {}", p.display()))?;
            let model =
                HandModel::from_ron(&text).with_context(|| format!("parsing {}", p.display()))?;
            let name = format!(
                "fixtures/models/{}",
                p.file_name().unwrap_or_default().to_string_lossy()
            );
            Ok((name, model))
        })
        .collect()
}

/// Regenerates the tables; with `check`, compares instead of writing.
fn tables(root: &Path, check: bool) -> Result<()> {
    let text = render_generated(&models(root)?, &GENERATED_SETTINGS)?;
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
    for (file, model) in models(root)? {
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
        _ => {
            eprintln!("usage: cargo xtask tables [--check | --report]");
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
