//! Reading: regular files only, at most their kind's cap, on disk and after inflating.

use crate::error::{io, symlink_error, what_it_is};
use crate::{FileError, Kind};
use std::fs::File;
use std::io::Read;
use std::path::{Path, PathBuf};

/// Opens `path` for reading without blocking on a FIFO, refusing a link when `follow` is
/// false, and checks that what was opened is a regular file.
fn open_regular(path: &Path, follow: bool) -> Result<File, FileError> {
    let mut o = std::fs::OpenOptions::new();
    o.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        // A FIFO would block the open until a writer came; a device is refused below.
        let mut flags = libc::O_NONBLOCK;
        if !follow {
            flags |= libc::O_NOFOLLOW;
        }
        o.custom_flags(flags);
    }
    #[cfg(not(unix))]
    if !follow && std::fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_symlink()) {
        return Err(symlink_error(path));
    }
    #[cfg(not(unix))]
    if let Ok(m) = std::fs::metadata(path) {
        if !m.is_file() {
            return Err(FileError::NotRegular { path: path.to_path_buf(), what: what_it_is(m.file_type()) });
        }
    }
    let f = o.open(path).map_err(|e| {
        let link = !follow && std::fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_symlink());
        if link {
            symlink_error(path)
        } else {
            FileError::Io { path: path.to_path_buf(), action: "read", source: e }
        }
    })?;
    let meta = f.metadata().map_err(io(path, "read"))?;
    if !meta.is_file() {
        return Err(FileError::NotRegular { path: path.to_path_buf(), what: what_it_is(meta.file_type()) });
    }
    Ok(f)
}

/// The size of an opened file, refused when over `kind`'s cap.
fn checked_len(f: &File, path: &Path, kind: Kind) -> Result<u64, FileError> {
    let limit = kind.limit();
    let len = f.metadata().map_err(io(path, "read"))?.len();
    if len > limit {
        return Err(FileError::TooLarge { path: path.to_path_buf(), kind, size: len, limit });
    }
    Ok(len)
}

/// Reads at most `kind`'s cap from an opened regular file.
fn read_capped(mut f: File, path: &Path, kind: Kind) -> Result<Vec<u8>, FileError> {
    let limit = kind.limit();
    let len = checked_len(&f, path, kind)?;
    let mut buf = Vec::with_capacity(len as usize);
    (&mut f).take(limit + 1).read_to_end(&mut buf).map_err(io(path, "read"))?;
    if buf.len() as u64 > limit {
        // The file grew while it was read.
        return Err(FileError::TooLarge { path: path.to_path_buf(), kind, size: buf.len() as u64, limit });
    }
    Ok(buf)
}

/// The bytes of the file a user named at `path` (a link to a regular file is followed), at
/// most `kind`'s cap; a device, FIFO or folder is refused.
pub fn read(path: &Path, kind: Kind) -> Result<Vec<u8>, FileError> {
    read_capped(open_regular(path, true)?, path, kind)
}

/// [`read`] as UTF-8 text.
pub fn read_text(path: &Path, kind: Kind) -> Result<String, FileError> {
    text(read(path, kind)?, path)
}

/// The bytes of a file the program keeps itself (under a run folder), at most `kind`'s cap;
/// a symbolic link there is refused ([`FileError::Symlink`]), as are devices and FIFOs.
pub fn read_own(path: &Path, kind: Kind) -> Result<Vec<u8>, FileError> {
    read_capped(open_regular(path, false)?, path, kind)
}

/// [`read_own`] as UTF-8 text.
pub fn read_own_text(path: &Path, kind: Kind) -> Result<String, FileError> {
    text(read_own(path, kind)?, path)
}

fn text(bytes: Vec<u8>, path: &Path) -> Result<String, FileError> {
    String::from_utf8(bytes)
        .map_err(|e| FileError::NotText { path: path.to_path_buf(), at: e.utf8_error().valid_up_to() })
}

/// A file a user named, opened to be read as a stream (by a decompressor or a parser that
/// reads as it goes): a regular file (a link to one is followed) of at most `kind`'s cap.
/// Reads stop at the cap even if the file grows.
pub fn open(path: &Path, kind: Kind) -> Result<std::io::Take<File>, FileError> {
    let f = open_regular(path, true)?;
    checked_len(&f, path, kind)?;
    Ok(f.take(kind.limit()))
}

/// What a decompressor of a file yields, counted: more than the kind's inflated cap
/// ([`Kind::inflated_limit`]) is an I/O error holding [`FileError::Inflated`]
/// ([`file_error_of`] gets it back), so a small file that would inflate without end stops
/// at the cap and says which.
#[derive(Debug)]
pub struct Inflating<R> {
    inner: R,
    read: u64,
    limit: u64,
    path: PathBuf,
    kind: Kind,
}

impl<R> Inflating<R> {
    /// Counts what `inner`, the decompressed stream of the file `path` of `kind`, yields.
    pub fn new(inner: R, path: &Path, kind: Kind) -> Self {
        let limit = kind.inflated_limit().unwrap_or(kind.limit());
        Self { inner, read: 0, limit, path: path.to_path_buf(), kind }
    }

    /// Counts as [`Inflating::new`], against `limit` bytes (what is left of a cap shared by
    /// the entries of one archive) rather than the kind's whole cap.
    pub fn with_limit(inner: R, path: &Path, kind: Kind, limit: u64) -> Self {
        Self { inner, read: 0, limit, path: path.to_path_buf(), kind }
    }

    /// The bytes yielded so far.
    pub fn inflated(&self) -> u64 {
        self.read
    }

    fn passed(&self) -> std::io::Error {
        // The message names the kind's cap, which an archive's entries share.
        let limit = self.kind.inflated_limit().unwrap_or(self.limit);
        std::io::Error::other(FileError::Inflated { path: self.path.clone(), kind: self.kind, limit })
    }
}

impl<R: Read> Read for Inflating<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        if self.read > self.limit {
            return Err(self.passed());
        }
        let room = (self.limit + 1 - self.read).min(buf.len() as u64) as usize;
        let n = self.inner.read(&mut buf[..room])?;
        self.read += n as u64;
        if self.read > self.limit {
            return Err(self.passed());
        }
        Ok(n)
    }
}

/// The file error an I/O error of these readers carries ([`Inflating`]'s cap), if any.
pub fn file_error_of(e: &std::io::Error) -> Option<&FileError> {
    e.get_ref()?.downcast_ref::<FileError>()
}

/// The file error an I/O error of these readers carries, taken out of it; else the error.
pub fn into_file_error(e: std::io::Error) -> Result<FileError, std::io::Error> {
    if file_error_of(&e).is_none() {
        return Err(e);
    }
    match e.into_inner().map(|b| b.downcast::<FileError>()) {
        Some(Ok(fe)) => Ok(*fe),
        _ => Err(std::io::Error::other("unreachable: checked above")),
    }
}
