//! Whole-or-nothing output files.
//!
//! Every writer of this crate goes through [`write_atomically`]: the content
//! is written to a temporary file in the destination's directory, flushed and
//! synced, then renamed over the destination. If the closure fails (or the
//! process dies), the destination is untouched and the temporary file is
//! removed (on failure) or left as an obviously named `.<name>.*.tmp` file (on
//! a crash).

use std::io::{BufWriter, Write};
use std::path::Path;

use crate::error::IoError;

/// Writes `path` whole or not at all.
///
/// `f` receives a buffered writer; when it returns `Ok`, the data is flushed,
/// synced to disk and the temporary file renamed to `path` (replacing any
/// existing file). When it returns `Err`, nothing is left behind and the error
/// is returned as [`IoError::Io`] with the path.
///
/// On Unix the new file gets mode `0o644` (a plain temporary file would be
/// `0o600`).
pub fn write_atomically(
    path: &Path,
    f: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<(), IoError> {
    let io_err = |error: std::io::Error| IoError::Io {
        path: path.to_path_buf(),
        error,
    };
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "output".to_string());
    let mut builder = tempfile::Builder::new();
    let prefix = format!(".{name}.");
    builder.prefix(&prefix).suffix(".tmp");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o644));
    }
    let tmp = builder.tempfile_in(dir).map_err(io_err)?;
    let mut out = BufWriter::with_capacity(1 << 16, tmp);
    f(&mut out).map_err(io_err)?;
    let tmp = out.into_inner().map_err(|e| io_err(e.into_error()))?;
    tmp.as_file().sync_all().map_err(io_err)?;
    tmp.persist(path).map_err(|e| io_err(e.error))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entries(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn writes_whole_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("out.txt");
        write_atomically(&p, |w| w.write_all(b"hello")).unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"hello");
        assert_eq!(entries(dir.path()), vec!["out.txt"]);
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = std::fs::metadata(&p).unwrap().permissions().mode();
            assert_eq!(mode & 0o777, 0o644);
        }
    }

    #[test]
    fn failing_closure_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("out.txt");
        let r = write_atomically(&p, |w| {
            w.write_all(&[b'x'; 100_000])?;
            Err(std::io::Error::other("boom"))
        });
        let e = r.unwrap_err();
        assert!(e.to_string().contains("out.txt"), "{e}");
        assert!(e.to_string().contains("boom"), "{e}");
        assert!(entries(dir.path()).is_empty(), "{:?}", entries(dir.path()));
    }

    #[test]
    fn failing_closure_keeps_old_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("out.txt");
        std::fs::write(&p, b"old").unwrap();
        let r = write_atomically(&p, |w| {
            w.write_all(b"new")?;
            Err(std::io::Error::other("boom"))
        });
        assert!(r.is_err());
        assert_eq!(std::fs::read(&p).unwrap(), b"old");
        assert_eq!(entries(dir.path()), vec!["out.txt"]);
    }

    #[test]
    fn missing_directory_is_an_error_with_path() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("no/such/dir/out.txt");
        let e = write_atomically(&p, |w| w.write_all(b"x")).unwrap_err();
        assert!(matches!(e, IoError::Io { .. }));
        assert!(e.to_string().contains("out.txt"));
    }
}
