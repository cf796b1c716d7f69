//! Writing a figure to disk: format from the extension, the embedded font,
//! drawing into a temporary file next to the target, then an atomic rename.

use std::io::Write;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::register_font;

use crate::PlotError;

/// The font family every text element of this crate asks for.
pub(crate) const FAMILY: &str = "sans-serif";

/// DejaVu Sans (Bitstream Vera licence, see `assets/LICENSE-DejaVu.txt`).
static DEJAVU_SANS: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// Result of a drawing routine; plotters' backend errors are boxed.
pub(crate) type DrawResult = Result<(), Box<dyn std::error::Error + Send + Sync>>;

/// A picture that can be drawn on any plotters backend.
pub(crate) trait Figure {
    /// Picture size in pixels (SVG user units).
    fn size(&self) -> (u32, u32);

    /// Draws the picture on `root`, which is already filled white.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static;
}

/// Output formats, chosen from the path's extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Format {
    Png,
    Svg,
}

impl Format {
    fn from_path(path: &Path) -> Option<Self> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "png" => Some(Self::Png),
            "svg" => Some(Self::Svg),
            _ => None,
        }
    }

    fn suffix(self) -> &'static str {
        match self {
            Self::Png => ".png",
            Self::Svg => ".svg",
        }
    }
}

/// Registers the embedded font with plotters once per process.
fn ensure_font(path: &Path) -> Result<(), PlotError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok =
        *REGISTERED.get_or_init(|| register_font(FAMILY, FontStyle::Normal, DEJAVU_SANS).is_ok());
    if ok {
        Ok(())
    } else {
        Err(PlotError::Font {
            path: path.to_path_buf(),
        })
    }
}

/// Draws `figure` into `path` (PNG or SVG by extension).
///
/// The picture is drawn into a hidden temporary file in the target's
/// directory and renamed over `path` only when complete, so a failure leaves
/// neither a half-written file nor a stray temporary file.
pub(crate) fn render<F: Figure>(path: &Path, figure: &F) -> Result<(), PlotError> {
    let format = Format::from_path(path).ok_or_else(|| PlotError::UnsupportedFormat {
        path: path.to_path_buf(),
    })?;
    ensure_font(path)?;

    let io_err = |source: std::io::Error| PlotError::Io {
        path: path.to_path_buf(),
        source,
    };
    let draw_err = |message: String| PlotError::Draw {
        path: path.to_path_buf(),
        message,
    };

    let dir = parent_dir(path);
    let mut builder = tempfile::Builder::new();
    builder.prefix(".handpose-plot-").suffix(format.suffix());
    // Temporary files are private (0600) by default; the plot should get the
    // permissions of an ordinary new file (0666 less the umask).
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let mut tmp = builder.tempfile_in(&dir).map_err(io_err)?;

    // plotters should not panic on the sanitised inputs we hand it; the guard
    // keeps the "typed error, never a panic" promise if it ever does.
    let drawn = catch_unwind(AssertUnwindSafe(|| -> Result<(), PlotError> {
        let (w, h) = figure.size();
        match format {
            Format::Png => {
                let root = BitMapBackend::new(tmp.path(), (w, h)).into_drawing_area();
                draw_on(&root, figure).map_err(|e| draw_err(e.to_string()))
            }
            Format::Svg => {
                let mut svg = String::new();
                {
                    let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
                    draw_on(&root, figure).map_err(|e| draw_err(e.to_string()))?;
                }
                tmp.as_file_mut()
                    .write_all(svg.as_bytes())
                    .and_then(|()| tmp.as_file_mut().flush())
                    .map_err(io_err)
            }
        }
    }));
    match drawn {
        Ok(result) => result?,
        Err(panic) => {
            let message = panic
                .downcast_ref::<&str>()
                .map(|s| (*s).to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "plotters panicked".to_string());
            return Err(draw_err(format!("plotters panicked: {message}")));
        }
    }
    tmp.persist(path).map_err(|e| io_err(e.error))?;
    Ok(())
}

fn draw_on<DB: DrawingBackend, F: Figure>(root: &DrawingArea<DB, Shift>, figure: &F) -> DrawResult
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    figure.draw(root)?;
    root.present()?;
    Ok(())
}

/// The directory a file path lives in (`.` for a bare file name).
fn parent_dir(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn format_is_case_insensitive_and_strict() {
        assert_eq!(Format::from_path(Path::new("a/b.PNG")), Some(Format::Png));
        assert_eq!(Format::from_path(Path::new("b.svg")), Some(Format::Svg));
        assert_eq!(Format::from_path(Path::new("b.jpg")), None);
        assert_eq!(Format::from_path(Path::new("png")), None);
    }

    #[test]
    fn bare_file_name_lives_in_current_dir() {
        assert_eq!(parent_dir(Path::new("x.png")), PathBuf::from("."));
        assert_eq!(parent_dir(Path::new("d/x.png")), PathBuf::from("d"));
    }
}
