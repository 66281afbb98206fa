//! Writing: whole files through a temporary file and a rename, appends and streams that
//! never follow a link, folders created refusing links among their parts; only regular
//! files are ever replaced.

use crate::error::{io, symlink_error, what_it_is};
use crate::FileError;
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Refuses a symbolic link at `path` (a missing file is fine).
pub fn refuse_symlink(path: &Path) -> Result<(), FileError> {
    match std::fs::symlink_metadata(path) {
        Ok(m) if m.file_type().is_symlink() => Err(symlink_error(path)),
        _ => Ok(()),
    }
}

/// Refuses to replace what is at `path` unless it is a regular file (or nothing): a link is
/// never written through, and a device, FIFO, socket or folder is never replaced by a file
/// (as root, a rename over `/dev/null` would replace the device).
pub fn refuse_replacing(path: &Path) -> Result<(), FileError> {
    match std::fs::symlink_metadata(path) {
        Ok(m) if m.file_type().is_symlink() => Err(symlink_error(path)),
        Ok(m) if !m.is_file() => {
            Err(FileError::WouldReplace { path: path.to_path_buf(), what: what_it_is(m.file_type()) })
        }
        _ => Ok(()),
    }
}

/// A name for a temporary file beside `path` that no other writer in this process or
/// another uses at the same time.
fn temporary_beside(path: &Path) -> PathBuf {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let name = path.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{name}.{}-{n}.tmp", std::process::id()))
}

/// Writes `bytes` as `path`: to a new temporary file beside it (created exclusively, never
/// through a link), then renamed over it, so a reader sees the old file or the new one; a
/// link, device, FIFO or folder at `path` is an error, never replaced or written through.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), FileError> {
    refuse_replacing(path)?;
    let tmp = temporary_beside(path);
    let written = create_new_file(&tmp).and_then(|mut f| f.write_all(bytes).map_err(io(&tmp, "write")));
    if let Err(e) = written {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    if let Err(e) = refuse_replacing(path) {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        FileError::Io { path: path.to_path_buf(), action: "replace", source: e }
    })
}

/// Creates `path` as a new file for writing; it must not exist, not even as a link (the
/// exclusive create refuses both).
pub fn create_new_file(path: &Path) -> Result<File, FileError> {
    std::fs::OpenOptions::new().write(true).create_new(true).open(path).map_err(|e| {
        if std::fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_symlink()) {
            symlink_error(path)
        } else {
            FileError::Io { path: path.to_path_buf(), action: "create", source: e }
        }
    })
}

/// Opens `path` for appending, creating it if missing; a link there is refused, and so is
/// anything but a regular file.
pub fn open_append(path: &Path) -> Result<File, FileError> {
    refuse_replacing(path)?;
    let mut o = std::fs::OpenOptions::new();
    o.create(true).append(true);
    nofollow(&mut o);
    let f = o.open(path).map_err(|e| {
        if std::fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_symlink()) {
            symlink_error(path)
        } else {
            FileError::Io { path: path.to_path_buf(), action: "open", source: e }
        }
    })?;
    let meta = f.metadata().map_err(io(path, "open"))?;
    if !meta.is_file() {
        return Err(FileError::NotRegular { path: path.to_path_buf(), what: what_it_is(meta.file_type()) });
    }
    Ok(f)
}

#[cfg(unix)]
fn nofollow(o: &mut std::fs::OpenOptions) {
    use std::os::unix::fs::OpenOptionsExt;
    // O_NONBLOCK too: an open of a FIFO planted after the check must not wait for a reader.
    o.custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK);
}

#[cfg(not(unix))]
fn nofollow(_: &mut std::fs::OpenOptions) {}

/// A file written as a stream and renamed into place when [`Streamed::finish`] is called
/// (an animation): until then, and if it is dropped unfinished, `path` is untouched.
#[derive(Debug)]
pub struct Streamed {
    file: Option<File>,
    tmp: PathBuf,
    path: PathBuf,
}

impl Streamed {
    /// Starts writing `path` (a link or anything but a regular file there is an error).
    pub fn create(path: &Path) -> Result<Self, FileError> {
        refuse_replacing(path)?;
        let tmp = temporary_beside(path);
        let file = create_new_file(&tmp)?;
        Ok(Self { file: Some(file), tmp, path: path.to_path_buf() })
    }

    /// Moves the finished file into place.
    pub fn finish(mut self) -> Result<(), FileError> {
        if let Some(mut f) = self.file.take() {
            f.flush().map_err(io(&self.tmp, "write"))?;
        }
        if let Err(e) = refuse_replacing(&self.path) {
            let _ = std::fs::remove_file(&self.tmp);
            return Err(e);
        }
        std::fs::rename(&self.tmp, &self.path).map_err(io(&self.path, "replace"))
    }
}

impl Write for Streamed {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match self.file.as_mut() {
            Some(f) => f.write(buf),
            None => Err(std::io::Error::other("the file is finished")),
        }
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.file.as_mut().map_or(Ok(()), File::flush)
    }
}

impl Drop for Streamed {
    fn drop(&mut self) {
        if self.file.is_some() {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// Creates the run folder `root` (a link to a folder is fine: users point `--out` at other
/// disks; a dangling link is named) and then `dir` inside it with every folder between,
/// refusing a symbolic link among the parts below `root`.
pub fn create_dir(root: &Path, dir: &Path) -> Result<(), FileError> {
    create_root(root)?;
    let rel = dir.strip_prefix(root).unwrap_or(Path::new(""));
    let mut at = root.to_path_buf();
    for part in rel.components() {
        at.push(part);
        match std::fs::symlink_metadata(&at) {
            Ok(m) if m.file_type().is_symlink() => return Err(symlink_error(&at)),
            Ok(m) if m.is_dir() => {}
            Ok(m) => return Err(FileError::NotFolder { path: at, what: folder_word(m.file_type()) }),
            Err(_) => match std::fs::create_dir(&at) {
                Ok(()) => {}
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && at.is_dir() => {}
                Err(e) => return Err(FileError::Io { path: at, action: "create", source: e }),
            },
        }
    }
    Ok(())
}

/// "a file" for a regular file, else what it is.
fn folder_word(t: std::fs::FileType) -> &'static str {
    if t.is_file() {
        "a file"
    } else {
        what_it_is(t)
    }
}

/// Creates the folder `root`; a link there must lead to a folder.
pub fn create_root(root: &Path) -> Result<(), FileError> {
    if let Ok(m) = std::fs::symlink_metadata(root) {
        if m.file_type().is_symlink() && !root.exists() {
            let target = std::fs::read_link(root).unwrap_or_default();
            return Err(FileError::Io {
                path: root.to_path_buf(),
                action: "create",
                source: std::io::Error::new(
                    std::io::ErrorKind::NotFound,
                    format!("it is a symbolic link to {}, which does not exist", target.display()),
                ),
            });
        }
    }
    if let Ok(m) = std::fs::metadata(root) {
        if !m.is_dir() {
            return Err(FileError::NotFolder { path: root.to_path_buf(), what: folder_word(m.file_type()) });
        }
    }
    std::fs::create_dir_all(root).map_err(io(root, "create"))?;
    if !root.is_dir() {
        return Err(FileError::NotFolder { path: root.to_path_buf(), what: "a file" });
    }
    Ok(())
}
