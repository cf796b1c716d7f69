//! `handpose convert`: a marker file rewritten in another format.

use std::path::Path;

use anyhow::{Result, bail};
use handpose::io::Format;
use handpose::markers::LengthUnit;

use crate::ui::Ui;

use super::{at, load_file, not_an_input, not_stdout};

/// `handpose convert`.
pub fn convert(input: &Path, output: &Path, units: Option<LengthUnit>, ui: &Ui) -> Result<()> {
    not_stdout(output, "OUT")?;
    if Format::from_path(output).is_none() {
        bail!(
            "{}: unknown marker file extension, expected .c3d, .tsv, .trc or .csv",
            output.display()
        );
    }
    not_an_input(output, &[input])?;
    let file = load_file(input, units)?;
    let seq = &file.sequence;
    let mut dropped = Vec::new();
    handpose::io::atomic::write_file_staged(output, |p| {
        dropped = handpose::io::write_marker_file(
            p,
            seq,
            &file.metadata,
            &handpose::io::c3d::WriteOptions::default(),
        )?;
        Ok(())
    })
    .map_err(|e| at(output, e))?;
    for d in &dropped {
        crate::ui::warn(&format!("{}: {d}", output.display()));
    }
    ui.say(&format!(
        "{} -> {}: {} markers, {} frames at {} Hz",
        input.display(),
        output.display(),
        seq.marker_count(),
        seq.frame_count(),
        seq.rate_hz()
    ));
    Ok(())
}
