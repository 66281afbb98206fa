//! Why a file could not be read or written.

use crate::Kind;
use std::path::{Path, PathBuf};

/// Why a file could not be read or written; every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    /// The operating system refused (missing, no permission, disk full, …).
    #[error("cannot {action} {}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What was tried: `read`, `write`, `create`, `replace`, `open`.
        action: &'static str,
        /// Why it failed.
        source: std::io::Error,
    },
    /// Larger than its kind allows.
    #[error("{}: {size} bytes; a {} file may have at most {limit} bytes (docs/config.md, file limits)", path.display(), kind.describe())]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// What it is.
        kind: Kind,
        /// Its size, or the bytes read before the cap was passed.
        size: u64,
        /// The cap.
        limit: u64,
    },
    /// Inflates to more than its kind allows (a gzip, bz2 or zip entry).
    #[error("{}: inflates to more than {limit} bytes; a {} file may inflate to at most {limit} bytes (docs/config.md, file limits)", path.display(), kind.describe())]
    Inflated {
        /// The file.
        path: PathBuf,
        /// What it is.
        kind: Kind,
        /// The cap on the inflated bytes.
        limit: u64,
    },
    /// A device, a FIFO, a socket or a folder where a file was expected.
    #[error("{} is {what}, not a regular file", path.display())]
    NotRegular {
        /// The file.
        path: PathBuf,
        /// What it is instead.
        what: &'static str,
    },
    /// Something other than a regular file where a file is to be written.
    #[error("{} is {what}; topvnav replaces only regular files: choose another path", path.display())]
    WouldReplace {
        /// The path written to.
        path: PathBuf,
        /// What is there.
        what: &'static str,
    },
    /// An output that is one of the command's inputs.
    #[error("{} is also an input of this command ({}); it is never written over: choose another output", path.display(), input.display())]
    OutputIsInput {
        /// The output.
        path: PathBuf,
        /// The input it is (the same file, perhaps under another name).
        input: PathBuf,
    },
    /// A symbolic link where the program's own file should be.
    #[error("{} is a symbolic link (to {}) where topvnav keeps its own file; it is never followed: remove it, or choose another --out", path.display(), target.display())]
    Symlink {
        /// The link.
        path: PathBuf,
        /// Where it points.
        target: PathBuf,
    },
    /// Something other than a folder where a folder is needed.
    #[error("{} is {what}, not a folder", path.display())]
    NotFolder {
        /// The path.
        path: PathBuf,
        /// What it is instead.
        what: &'static str,
    },
    /// Not UTF-8 where text is expected.
    #[error("{} is not UTF-8 text (byte {at})", path.display())]
    NotText {
        /// The file.
        path: PathBuf,
        /// The offset of the first bad byte.
        at: usize,
    },
}

impl FileError {
    /// Whether the file does not exist (callers that treat a missing file as empty ask this).
    pub fn is_not_found(&self) -> bool {
        matches!(self, FileError::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound)
    }

    /// The file the error is about.
    pub fn path(&self) -> &Path {
        match self {
            FileError::Io { path, .. }
            | FileError::TooLarge { path, .. }
            | FileError::Inflated { path, .. }
            | FileError::NotRegular { path, .. }
            | FileError::WouldReplace { path, .. }
            | FileError::OutputIsInput { path, .. }
            | FileError::Symlink { path, .. }
            | FileError::NotFolder { path, .. }
            | FileError::NotText { path, .. } => path,
        }
    }
}

/// The error maker for an I/O failure of `action` on `path`.
pub(crate) fn io<'a>(path: &'a Path, action: &'static str) -> impl FnOnce(std::io::Error) -> FileError + 'a {
    move |source| FileError::Io { path: path.to_path_buf(), action, source }
}

/// What a file type is, in words.
pub(crate) fn what_it_is(t: std::fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_char_device() {
            return "a character device";
        }
        if t.is_block_device() {
            return "a block device";
        }
        if t.is_fifo() {
            return "a FIFO";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    if t.is_dir() {
        "a folder"
    } else if t.is_symlink() {
        "a symbolic link"
    } else {
        "something else"
    }
}

/// The error for a symbolic link at `path`.
pub(crate) fn symlink_error(path: &Path) -> FileError {
    let target = std::fs::read_link(path).unwrap_or_default();
    FileError::Symlink { path: path.to_path_buf(), target }
}
