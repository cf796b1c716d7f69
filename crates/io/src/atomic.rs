//! Whole-or-nothing output files.
//!
//! Every writer of this crate goes through [`write_atomically`]: the content
//! is written to a temporary file in the destination's directory, flushed and
//! synced, then renamed over the destination. If the closure fails (or the
//! process dies), the destination is untouched and the temporary file is
//! removed (on failure) or left as an obviously named `.<name>.*.tmp` file (on
//! a crash).
//!
//! A set of files is written whole or not at all by [`write_dir_atomically`]: into a
//! hidden staging directory (`tempfile`) inside the destination, moved into place only
//! when every file succeeded. [`write_file_staged`] does the same for one file whose
//! writer needs a path of its own (plots, C3D), and [`remove_on_interrupt`] removes what
//! unfinished runs left, from a Ctrl-C handler.
//!
//! **Durability.** Every file is on the disk (`fsync`) before it is renamed to the name a
//! user sees, so a power loss never leaves a visible name on a file with missing or
//! zeroed blocks (ext4 in its default `data=ordered` mode only flushes a renamed file's
//! data itself when the rename replaces a file). The renames themselves are not synced
//! (no `fsync` of the directory): after a power loss the destination holds the old file
//! or the new one, each whole. Inside a staging directory the syncs run concurrently:
//! [`write_atomically`] into a staging directory starts its file's `fsync` on a thread of
//! its own and returns, and [`write_dir_atomically`] syncs the files it has not seen
//! synced (plots, C3D) concurrently too and waits for all of them before the first rename
//! (one `fsync` after another cost about 5–10 ms each on the development machine's disk;
//! concurrent ones share the journal's commits). A file the renames replace is linked
//! into the staging directory first and its last link removed after the renames, those
//! removals concurrently (freeing a synced file's blocks took about 4 ms each, serially
//! inside the rename).

use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::thread::JoinHandle;

use crate::error::IoError;

/// Writes `path` whole or not at all.
///
/// `f` receives a buffered writer; when it returns `Ok`, the data is flushed,
/// synced to disk and the temporary file renamed to `path` (replacing any
/// existing file). When it returns `Err`, nothing is left behind and the error
/// is returned as [`IoError::Io`] with the path.
///
/// Inside a staging directory of a running [`write_dir_atomically`], the sync runs on a
/// thread of its own and that call waits for it (and reports its error) before moving the
/// file into place.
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
    let dir = parent_dir(path);
    let (tmp, name) = temp_file_for(path, &dir).map_err(io_err)?;
    let mut out = BufWriter::with_capacity(1 << 16, tmp);
    f(&mut out).map_err(io_err)?;
    let tmp = out.into_inner().map_err(|e| io_err(e.into_error()))?;
    persist(tmp, path, &dir, name, None)
}

/// A temporary file named after `path`'s file name (`.<name>.*.tmp`, mode `0o644` on Unix)
/// in `dir`, and the name.
fn temp_file_for(path: &Path, dir: &Path) -> std::io::Result<(tempfile::NamedTempFile, String)> {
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
    Ok((builder.tempfile_in(dir)?, name))
}

/// Moves the written temporary file `tmp` (in `dir`) to `path` (whose file name is `name`),
/// synced: inside a registered staging directory the sync runs on a thread of its own
/// (after `earlier`, a sync of the same file still running) and [`write_dir_atomically`]
/// waits for it; elsewhere it runs here, before the rename.
fn persist(
    tmp: tempfile::NamedTempFile,
    path: &Path,
    dir: &Path,
    name: String,
    earlier: Option<JoinHandle<std::io::Result<()>>>,
) -> Result<(), IoError> {
    let io_err = |error: std::io::Error| IoError::Io {
        path: path.to_path_buf(),
        error,
    };
    let wait_earlier = |earlier: Option<JoinHandle<std::io::Result<()>>>| {
        earlier.map_or(Ok(()), |h| {
            h.join()
                .unwrap_or_else(|_| Err(std::io::Error::other("the sync thread panicked")))
        })
    };
    if is_staging(dir) {
        let file = tmp.persist(path).map_err(|e| io_err(e.error))?;
        let sync = std::thread::spawn(move || {
            wait_earlier(earlier)?;
            file.sync_all()
        });
        add_sync(dir, name, sync);
        return Ok(());
    }
    wait_earlier(earlier).map_err(io_err)?;
    tmp.as_file().sync_all().map_err(io_err)?;
    tmp.persist(path).map_err(|e| io_err(e.error))?;
    Ok(())
}

/// Bytes written to a [`StreamedFile`] between the starts of its background writebacks
/// (what is left unsynced when its last piece is written: the final sync's share, on the
/// critical path of a job that streams its outputs).
const WRITEBACK_BYTES: usize = 1 << 19;

/// A file written in pieces over a while (e.g. the rows of a run's text files as its frames
/// are tracked) and then moved to its name whole, as [`write_atomically`] does: the pieces
/// go into a temporary file beside it, and every [`WRITEBACK_BYTES`] a sync of what is
/// written so far starts on a thread of its own, so that the disk writes while the pieces
/// are still coming and the final sync has little left. Dropped without
/// [`finish`](StreamedFile::finish), it removes its temporary file.
#[derive(Debug)]
pub struct StreamedFile {
    tmp: tempfile::NamedTempFile,
    path: PathBuf,
    name: String,
    unsynced: usize,
    writeback: Option<JoinHandle<std::io::Result<()>>>,
}

impl StreamedFile {
    /// Starts writing `path` (its temporary file in `path`'s directory, which must exist).
    pub fn create(path: &Path) -> Result<StreamedFile, IoError> {
        let (tmp, name) = temp_file_for(path, &parent_dir(path)).map_err(|error| IoError::Io {
            path: path.to_path_buf(),
            error,
        })?;
        Ok(StreamedFile {
            tmp,
            path: path.to_path_buf(),
            name,
            unsynced: 0,
            writeback: None,
        })
    }

    /// The file it will be moved to.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Appends `bytes`; starts a background writeback when enough is unsynced and the
    /// previous one has finished.
    pub fn write_all(&mut self, bytes: &[u8]) -> Result<(), IoError> {
        self.tmp
            .as_file_mut()
            .write_all(bytes)
            .map_err(|error| IoError::Io {
                path: self.path.clone(),
                error,
            })?;
        self.unsynced += bytes.len();
        let idle = self.writeback.as_ref().is_none_or(JoinHandle::is_finished);
        if self.unsynced >= WRITEBACK_BYTES
            && idle
            && let Ok(file) = self.tmp.as_file().try_clone()
        {
            // A failed writeback is not an error here: the final sync reports it.
            if let Some(h) = self.writeback.take() {
                let _ = h.join();
            }
            self.writeback = Some(std::thread::spawn(move || {
                let _ = file.sync_data();
                Ok(())
            }));
            self.unsynced = 0;
        }
        Ok(())
    }

    /// Moves the file to its name, synced as [`write_atomically`] syncs it.
    pub fn finish(self) -> Result<(), IoError> {
        let dir = parent_dir(&self.path);
        persist(self.tmp, &self.path, &dir, self.name, self.writeback)
    }
}

/// `path`'s directory (`.` when it has none).
fn parent_dir(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// A staging directory of a running [`write_dir_atomically`] and the syncs
/// [`write_atomically`] started for its files (by file name).
struct Staging {
    dir: PathBuf,
    syncs: Vec<(String, JoinHandle<std::io::Result<()>>)>,
}

/// The staging directories being written (across threads: a batch writes several).
static STAGING: Mutex<Vec<Staging>> = Mutex::new(Vec::new());

/// Whether `dir` is a registered staging directory.
fn is_staging(dir: &Path) -> bool {
    STAGING
        .lock()
        .is_ok_and(|s| s.iter().any(|st| st.dir == dir))
}

/// Records the started `sync` of the file `name` of the staging directory `dir`.
fn add_sync(dir: &Path, name: String, sync: JoinHandle<std::io::Result<()>>) {
    if let Ok(mut s) = STAGING.lock()
        && let Some(st) = s.iter_mut().find(|st| st.dir == dir)
    {
        st.syncs.push((name, sync));
    }
}

/// A registered staging directory; dropping it unregisters it (syncs still running are
/// left to finish on their own).
#[derive(Debug)]
struct StagingGuard(PathBuf);

impl StagingGuard {
    fn register(dir: PathBuf) -> StagingGuard {
        if let Ok(mut s) = STAGING.lock() {
            s.push(Staging {
                dir: dir.clone(),
                syncs: Vec::new(),
            });
        }
        StagingGuard(dir)
    }

    /// Unregisters the directory and returns the syncs started for its files.
    fn take_syncs(&self) -> Vec<(String, JoinHandle<std::io::Result<()>>)> {
        let Ok(mut s) = STAGING.lock() else {
            return Vec::new();
        };
        match s.iter().rposition(|st| st.dir == self.0) {
            Some(i) => s.remove(i).syncs,
            None => Vec::new(),
        }
    }
}

impl Drop for StagingGuard {
    fn drop(&mut self) {
        drop(self.take_syncs());
    }
}

/// Syncs the files `names` of `staging`, concurrently: waits for the syncs started by
/// [`write_atomically`] (`started`) and runs the others on threads of their own. The first
/// failure in `names`' order is the error, with the file's path.
fn sync_staged(
    staging: &Path,
    names: &[String],
    mut started: Vec<(String, JoinHandle<std::io::Result<()>>)>,
) -> Result<(), IoError> {
    let syncs: Vec<(PathBuf, JoinHandle<std::io::Result<()>>)> = names
        .iter()
        .map(|name| {
            let path = staging.join(name);
            let sync = match started.iter().position(|(n, _)| n == name) {
                Some(i) => started.swap_remove(i).1,
                None => {
                    let p = path.clone();
                    std::thread::spawn(move || std::fs::File::open(p)?.sync_all())
                }
            };
            (path, sync)
        })
        .collect();
    let mut first = None;
    for (path, sync) in syncs {
        let result = sync
            .join()
            .unwrap_or_else(|_| Err(std::io::Error::other("the sync thread panicked")));
        if let (Err(error), None) = (result, &first) {
            first = Some(IoError::Io { path, error });
        }
    }
    first.map_or(Ok(()), Err)
}

/// Paths that a run made and must not leave behind if it stops early: staging directories
/// and output directories it created. Dropping a [`Litter`] removes its path; `keep`
/// forgets it; [`remove_on_interrupt`] removes every registered path (from a signal handler).
static LITTER: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// A registered path that is removed when this guard drops (unless kept).
#[derive(Debug)]
struct Litter(Option<PathBuf>);

impl Litter {
    fn register(path: PathBuf) -> Litter {
        if let Ok(mut l) = LITTER.lock() {
            l.push(path.clone());
        }
        Litter(Some(path))
    }

    fn forget(path: &Path) {
        if let Ok(mut l) = LITTER.lock()
            && let Some(i) = l.iter().rposition(|p| p == path)
        {
            l.remove(i);
        }
    }

    fn keep(mut self) {
        if let Some(p) = self.0.take() {
            Litter::forget(&p);
        }
    }
}

impl Drop for Litter {
    fn drop(&mut self) {
        if let Some(p) = self.0.take() {
            Litter::forget(&p);
            let _ = std::fs::remove_dir_all(&p);
        }
    }
}

/// Removes every staging directory and every output directory created by a
/// [`write_dir_atomically`] that has not finished, newest first, and returns how many. For a
/// Ctrl-C handler: call it, then exit. The registry stays locked afterwards, so a writer
/// still running cannot register anything new (it blocks until the process exits).
pub fn remove_on_interrupt() -> usize {
    let guard = match LITTER.lock() {
        Ok(g) => g,
        Err(p) => p.into_inner(),
    };
    let mut n = 0;
    for p in guard.iter().rev() {
        // A writer may still be creating files inside: try a few times.
        for _ in 0..5 {
            if std::fs::remove_dir_all(p).is_ok() || !p.exists() {
                n += 1;
                break;
            }
        }
    }
    std::mem::forget(guard);
    n
}

/// Runs `f` on a fresh staging directory inside `dir` (created if needed), then syncs every
/// file `f` names (concurrently, see the module's "Durability"), moves them into `dir` and
/// returns their paths, in `f`'s order.
///
/// After a failure of `f` or of a sync (or a Ctrl-C, with [`remove_on_interrupt`]), `dir`
/// holds none of the new files, and is removed again if this call created it.
pub fn write_dir_atomically<E: From<IoError>>(
    dir: &Path,
    f: impl FnOnce(&Path) -> Result<Vec<String>, E>,
) -> Result<Vec<PathBuf>, E> {
    let staged = StagedDir::begin(dir)?;
    let names = f(staged.path())?;
    Ok(staged.commit(names)?)
}

/// [`write_dir_atomically`] in two steps, for files written over a while (e.g. while a run
/// is still tracking, [`StreamedFile`]): [`begin`](StagedDir::begin) makes the staging
/// directory, [`commit`](StagedDir::commit) syncs and moves the files named into place.
/// Dropped without `commit` (a failure, an early return), it removes the staging directory,
/// and `dir` when `begin` created it.
#[derive(Debug)]
pub struct StagedDir {
    // (Dropped in this order: the registration, the staging directory, the created `dir`.)
    registered: StagingGuard,
    staging: Litter,
    created: Option<Litter>,
    dir: PathBuf,
}

impl StagedDir {
    /// Creates `dir` if needed and a fresh staging directory inside it.
    pub fn begin(dir: &Path) -> Result<StagedDir, IoError> {
        let io_err = |path: &Path, error: std::io::Error| IoError::Io {
            path: path.to_path_buf(),
            error,
        };
        if dir.exists() && !dir.is_dir() {
            return Err(IoError::NotADirectory {
                path: dir.to_path_buf(),
            });
        }
        let created = !dir.exists();
        std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
        // Removed on every way out, and by [`remove_on_interrupt`] on Ctrl-C.
        let created = created.then(|| Litter::register(dir.to_path_buf()));
        let staging = tempfile::Builder::new()
            .prefix(".handpose-staging-")
            .tempdir_in(dir)
            .map_err(|e| io_err(dir, e))?
            .keep();
        let litter = Litter::register(staging.clone());
        Ok(StagedDir {
            registered: StagingGuard::register(staging),
            staging: litter,
            created,
            dir: dir.to_path_buf(),
        })
    }

    /// The directory the files are moved into.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The staging directory, where the files are written.
    pub fn path(&self) -> &Path {
        self.registered.0.as_path()
    }

    /// Syncs the files `names` of the staging directory (concurrently), moves them into the
    /// directory and returns their paths, in order.
    pub fn commit(self, names: Vec<String>) -> Result<Vec<PathBuf>, IoError> {
        let (dir, staging) = (&self.dir, self.path());
        check_destinations(dir, &names)?;
        sync_staged(staging, &names, self.registered.take_syncs())?;
        let replaced = link_replaced(staging, dir, &names);
        let written = move_into_place(staging, dir, &names, &replaced)?;
        std::thread::scope(|s| {
            for old in replaced.iter().filter_map(|r| r.link.as_ref()) {
                s.spawn(move || std::fs::remove_file(old));
            }
        });
        let StagedDir {
            registered,
            staging,
            created,
            ..
        } = self;
        drop(registered);
        drop(staging);
        if let Some(c) = created {
            c.keep();
        }
        Ok(written)
    }
}

/// What a destination of [`StagedDir::commit`] held before its rename: whether it existed,
/// and the link to the old file kept in the staging directory (`None`: none, or it could
/// not be linked).
#[derive(Debug)]
struct Replaced {
    existed: bool,
    link: Option<PathBuf>,
}

/// Links the files of `dir` that the renames of `names` will replace into `staging`: so
/// that freeing them (a few ms each) happens after the renames, concurrently, and so that a
/// rename failing part-way can put them back ([`move_into_place`]). A file that cannot be
/// linked (no such file, no hard links on this file system) is replaced as it is.
fn link_replaced(staging: &Path, dir: &Path, names: &[String]) -> Vec<Replaced> {
    names
        .iter()
        .enumerate()
        .map(|(i, name)| {
            let to = dir.join(name);
            let old = staging.join(format!(".replaced-{i}"));
            Replaced {
                existed: to.symlink_metadata().is_ok(),
                link: std::fs::hard_link(&to, &old).ok().map(|()| old),
            }
        })
        .collect()
}

/// Renames the staged files `names` from `staging` into `dir`, in order, and returns their
/// paths. When a rename fails, the ones made already are undone (newest first): a replaced
/// file is put back from its link in `replaced`, a file that did not exist before is
/// removed (a replaced file that could not be linked stays replaced); the error names the
/// file that failed.
fn move_into_place(
    staging: &Path,
    dir: &Path,
    names: &[String],
    replaced: &[Replaced],
) -> Result<Vec<PathBuf>, IoError> {
    let mut written: Vec<PathBuf> = Vec::with_capacity(names.len());
    for name in names {
        let to = dir.join(name);
        if let Err(error) = std::fs::rename(staging.join(name), &to) {
            for (done, old) in written.iter().zip(replaced).rev() {
                let _ = match (&old.link, old.existed) {
                    (Some(link), _) => std::fs::rename(link, done),
                    (None, false) => std::fs::remove_file(done),
                    (None, true) => Ok(()),
                };
            }
            return Err(IoError::Io { path: to, error });
        }
        written.push(to);
    }
    Ok(written)
}

/// Refuses, before anything is written, outputs that could not all be moved into place:
/// `dir` (or the nearest of its ancestors that exists) existing as something other than a
/// directory, or one of the files `names` in `dir` existing as a directory. The commands
/// call it up front, before their work; [`StagedDir::commit`] again before its first rename.
pub fn check_destinations<S: AsRef<str>>(dir: &Path, names: &[S]) -> Result<(), IoError> {
    let mut nearest = Some(dir);
    while let Some(d) = nearest.filter(|d| !d.as_os_str().is_empty()) {
        match std::fs::metadata(d) {
            Ok(m) if m.is_dir() => break,
            Ok(_) => {
                return Err(IoError::NotADirectory {
                    path: d.to_path_buf(),
                });
            }
            Err(_) => nearest = d.parent(),
        }
    }
    for name in names {
        let path = dir.join(name.as_ref());
        if path.symlink_metadata().is_ok_and(|m| m.is_dir()) {
            return Err(IoError::IsADirectory { path });
        }
    }
    Ok(())
}

/// Writes the one file `path` through a staging directory beside it
/// ([`write_dir_atomically`]): `f` receives the path to write. Nothing is left behind on
/// failure or Ctrl-C.
pub fn write_file_staged<E: From<IoError>>(
    path: &Path,
    f: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<(), E> {
    let (dir, name) = split_file_path(path)?;
    write_dir_atomically(&dir, |st| {
        f(&st.join(&name))?;
        Ok(vec![name])
    })
    .map(|_| ())
}

/// A file path's directory (`.` when it has none) and file name.
pub fn split_file_path(path: &Path) -> Result<(PathBuf, String), IoError> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .ok_or_else(|| IoError::NotAFileName {
            path: path.to_path_buf(),
        })?;
    Ok((dir, name))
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

    #[test]
    fn a_staged_directory_is_written_whole_or_not_at_all() {
        let root = tempfile::tempdir().unwrap();
        let dir = root.path().join("out");
        let files = write_dir_atomically(&dir, |st| -> Result<_, IoError> {
            std::fs::write(st.join("a.txt"), b"a").unwrap();
            std::fs::write(st.join("b.txt"), b"b").unwrap();
            Ok(vec!["a.txt".to_string(), "b.txt".to_string()])
        })
        .unwrap();
        assert_eq!(files, vec![dir.join("a.txt"), dir.join("b.txt")]);
        assert_eq!(entries(&dir), vec!["a.txt", "b.txt"]);

        // A failure leaves the new directory removed, an existing one as it was.
        let new = root.path().join("new");
        let r = write_dir_atomically(&new, |st| -> Result<Vec<String>, IoError> {
            std::fs::write(st.join("c.txt"), b"c").unwrap();
            Err(IoError::NotAFileName { path: st.into() })
        });
        assert!(r.is_err());
        assert!(!new.exists());
        let r = write_dir_atomically(&dir, |_| -> Result<Vec<String>, IoError> {
            Err(IoError::NotAFileName { path: "x".into() })
        });
        assert!(r.is_err());
        assert_eq!(entries(&dir), vec!["a.txt", "b.txt"]);
    }

    #[test]
    fn staged_files_are_synced_and_replace_the_old_ones_without_leftovers() {
        let root = tempfile::tempdir().unwrap();
        let dir = root.path().join("out");
        std::fs::create_dir(&dir).unwrap();
        std::fs::write(dir.join("a.txt"), b"old a").unwrap();
        std::fs::write(dir.join("keep.txt"), b"keep").unwrap();
        // Another name of the old file still reads it afterwards (a rename over a file
        // removes one link, as before).
        std::fs::hard_link(dir.join("a.txt"), root.path().join("other")).unwrap();
        let files = write_dir_atomically(&dir, |st| -> Result<_, IoError> {
            assert!(is_staging(st));
            // Synced on a thread of its own (write_atomically) or at the commit (a writer
            // that needs a path, like the plots).
            write_atomically(&st.join("a.txt"), |w| w.write_all(b"new a"))?;
            std::fs::write(st.join("b.txt"), b"new b").unwrap();
            Ok(vec!["a.txt".to_string(), "b.txt".to_string()])
        })
        .unwrap();
        assert_eq!(files, vec![dir.join("a.txt"), dir.join("b.txt")]);
        assert_eq!(entries(&dir), vec!["a.txt", "b.txt", "keep.txt"]);
        assert_eq!(std::fs::read(dir.join("a.txt")).unwrap(), b"new a");
        assert_eq!(std::fs::read(dir.join("b.txt")).unwrap(), b"new b");
        assert_eq!(std::fs::read(root.path().join("other")).unwrap(), b"old a");
        // Outside a staging directory, a write syncs itself.
        assert!(!is_staging(&dir));
        assert!(
            STAGING
                .lock()
                .unwrap()
                .iter()
                .all(|s| !s.dir.starts_with(&dir))
        );
    }

    #[test]
    fn a_staged_file_that_cannot_be_synced_moves_nothing() {
        let root = tempfile::tempdir().unwrap();
        let dir = root.path().join("out");
        std::fs::create_dir(&dir).unwrap();
        std::fs::write(dir.join("a.txt"), b"old a").unwrap();
        // The second name was never written: its sync fails before the first rename.
        let e = write_dir_atomically(&dir, |st| -> Result<_, IoError> {
            write_atomically(&st.join("a.txt"), |w| w.write_all(b"new a"))?;
            Ok(vec!["a.txt".to_string(), "missing.txt".to_string()])
        })
        .unwrap_err();
        assert!(e.to_string().contains("missing.txt"), "{e}");
        assert_eq!(entries(&dir), vec!["a.txt"]);
        assert_eq!(std::fs::read(dir.join("a.txt")).unwrap(), b"old a");
    }

    #[test]
    fn a_destination_taken_by_a_directory_moves_nothing() {
        let root = tempfile::tempdir().unwrap();
        let dir = root.path().join("out");
        std::fs::create_dir_all(dir.join("b.txt")).unwrap();
        std::fs::write(dir.join("a.txt"), b"old a").unwrap();
        let names = ["a.txt".to_string(), "b.txt".to_string()];
        let e = check_destinations(&dir, &names).unwrap_err();
        assert!(matches!(&e, IoError::IsADirectory { path } if path.ends_with("b.txt")));
        let e = write_dir_atomically(&dir, |st| -> Result<_, IoError> {
            write_atomically(&st.join("a.txt"), |w| w.write_all(b"new a"))?;
            std::fs::write(st.join("b.txt"), b"new b").unwrap();
            Ok(names.to_vec())
        })
        .unwrap_err();
        assert!(e.to_string().contains("b.txt: is a directory"), "{e}");
        assert_eq!(std::fs::read(dir.join("a.txt")).unwrap(), b"old a");
        assert_eq!(entries(&dir), vec!["a.txt", "b.txt"]);
        // Below a file, nothing can be written.
        let e = check_destinations(&dir.join("a.txt/sub"), &names).unwrap_err();
        assert!(matches!(&e, IoError::NotADirectory { path } if path.ends_with("a.txt")));
        assert!(check_destinations(&root.path().join("new/sub"), &names).is_ok());
    }

    #[test]
    fn a_rename_failing_part_way_puts_the_replaced_files_back() {
        let root = tempfile::tempdir().unwrap();
        let (staging, dir) = (root.path().join("st"), root.path().join("out"));
        std::fs::create_dir(&staging).unwrap();
        std::fs::create_dir(&dir).unwrap();
        std::fs::write(dir.join("a.txt"), b"old a").unwrap();
        std::fs::write(staging.join("a.txt"), b"new a").unwrap();
        std::fs::write(staging.join("c.txt"), b"new c").unwrap();
        // The third was never staged: its rename fails after the first two.
        let names = ["a.txt", "c.txt", "z.txt"].map(String::from);
        let replaced = link_replaced(&staging, &dir, &names);
        let e = move_into_place(&staging, &dir, &names, &replaced).unwrap_err();
        assert!(e.to_string().contains("z.txt"), "{e}");
        assert_eq!(std::fs::read(dir.join("a.txt")).unwrap(), b"old a");
        assert_eq!(entries(&dir), vec!["a.txt"]);
    }

    #[test]
    fn a_file_is_not_a_directory_for_outputs() {
        let root = tempfile::tempdir().unwrap();
        let f = root.path().join("f");
        std::fs::write(&f, b"x").unwrap();
        let e = write_dir_atomically(&f, |_| -> Result<Vec<String>, IoError> { Ok(vec![]) })
            .unwrap_err();
        assert!(e.to_string().ends_with(
            "f: exists and is not a directory; give a directory (new or existing) for the outputs"
        ));
        write_file_staged(&root.path().join("g.txt"), |p| -> Result<(), IoError> {
            std::fs::write(p, b"g").unwrap();
            Ok(())
        })
        .unwrap();
        assert_eq!(entries(root.path()), vec!["f", "g.txt"]);
    }

    #[test]
    fn a_streamed_file_gets_its_name_only_at_the_commit() {
        let root = tempfile::tempdir().unwrap();
        let dir = root.path().join("out");
        std::fs::create_dir(&dir).unwrap();
        std::fs::write(dir.join("a.txt"), b"old a").unwrap();
        let staged = StagedDir::begin(&dir).unwrap();
        let mut f = StreamedFile::create(&staged.path().join("a.txt")).unwrap();
        // More than two writeback thresholds, in uneven pieces.
        let piece: Vec<u8> = (0..=250u8).cycle().take(300_001).collect();
        let mut want = Vec::new();
        for _ in 0..16 {
            f.write_all(&piece).unwrap();
            want.extend_from_slice(&piece);
            // Until the commit the old file is the one with the name.
            assert_eq!(std::fs::read(dir.join("a.txt")).unwrap(), b"old a");
        }
        assert!(want.len() > 2 * WRITEBACK_BYTES);
        f.finish().unwrap();
        assert_eq!(std::fs::read(dir.join("a.txt")).unwrap(), b"old a");
        let written = staged.commit(vec!["a.txt".to_string()]).unwrap();
        assert_eq!(written, vec![dir.join("a.txt")]);
        assert_eq!(std::fs::read(dir.join("a.txt")).unwrap(), want);
        assert_eq!(entries(&dir), vec!["a.txt"]);
    }

    #[test]
    fn a_staged_dir_dropped_before_its_commit_leaves_nothing() {
        let root = tempfile::tempdir().unwrap();
        let dir = root.path().join("new");
        let staged = StagedDir::begin(&dir).unwrap();
        let mut f = StreamedFile::create(&staged.path().join("a.txt")).unwrap();
        f.write_all(&[b'x'; 3 << 20]).unwrap();
        f.finish().unwrap();
        let mut g = StreamedFile::create(&staged.path().join("b.txt")).unwrap();
        g.write_all(b"half").unwrap();
        drop(staged);
        drop(g);
        // The directory was made by `begin`: removed with the staging directory.
        assert!(!dir.exists());
        assert!(
            entries(root.path()).is_empty(),
            "{:?}",
            entries(root.path())
        );
        // Into an existing directory: the directory stays, empty.
        let staged = StagedDir::begin(root.path()).unwrap();
        let mut g = StreamedFile::create(&staged.path().join("b.txt")).unwrap();
        g.write_all(b"half").unwrap();
        drop(g);
        drop(staged);
        assert!(
            entries(root.path()).is_empty(),
            "{:?}",
            entries(root.path())
        );
    }
}
