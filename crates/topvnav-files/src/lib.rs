//! How topvnav touches the file system, in one place, so that no file a user names and no
//! file a run folder holds can make the program take unbounded memory or write somewhere it
//! should not.
//!
//! * **Reading** ([`read`], [`read_text`], [`read_own`]): every file is read through a size
//!   cap that depends on what kind of file it is ([`Kind`], listed in docs/config.md), and
//!   only if it is a regular file: a device (`/dev/zero`), a FIFO or a folder is refused
//!   with an error naming it, before a byte is read. Files a run folder holds (records,
//!   cached replies, trajectories) are read with [`read_own`], which also refuses a symbolic
//!   link where the program's own file should be.
//! * **Writing** ([`write_atomic`], [`open_append`], [`create_new_file`], [`create_dir`]):
//!   whole files go to a temporary file beside the target and are renamed over it, so a
//!   reader never sees half a file and a link planted where a result should be is never
//!   written through; files that grow (`episodes.jsonl`) and files written as a stream (an
//!   animation) are opened refusing a link; folders inside a run folder are created
//!   refusing a link among their parts.
//!
//! A symbolic link found where the program's own file should be is an error naming it,
//! never followed.

use std::fs::File;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// What a file is, which decides how large it may be.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A TOML configuration (`--config`, `OUT/config.toml`).
    Config,
    /// A prompt template (`[reasoner] prompts_dir`).
    Prompt,
    /// A scene file (docs/scene-format.md).
    Scene,
    /// A split file (`--split FILE`).
    Split,
    /// A poses file (`render --poses`).
    Poses,
    /// A run's `episodes.jsonl`.
    Records,
    /// A run's `summary.json`.
    Summary,
    /// One episode's `trajectory.json`.
    Trajectory,
    /// One decision's JSON under `OUT/maps/`.
    Decision,
    /// One cached model reply under `OUT/cache/`.
    CacheEntry,
}

/// One mebibyte.
const MIB: u64 = 1024 * 1024;

impl Kind {
    /// Every kind, in the order docs/config.md lists them.
    pub const ALL: [Kind; 10] = [
        Kind::Config,
        Kind::Prompt,
        Kind::Scene,
        Kind::Split,
        Kind::Poses,
        Kind::Records,
        Kind::Summary,
        Kind::Trajectory,
        Kind::Decision,
        Kind::CacheEntry,
    ];

    /// The most bytes a file of this kind may have. Each is far above what the program
    /// writes or a real input holds (a scene's 4,000 entries, 100,000 episodes of a split,
    /// a reply of `reasoner.max_reply_bytes`), and far below what would exhaust memory.
    pub const fn limit(self) -> u64 {
        match self {
            Kind::Config | Kind::Prompt => MIB,
            Kind::Scene => 32 * MIB,
            Kind::Split => 64 * MIB,
            Kind::Poses | Kind::Summary | Kind::Trajectory => 16 * MIB,
            Kind::Records => 512 * MIB,
            Kind::Decision => 64 * MIB,
            Kind::CacheEntry => 128 * MIB,
        }
    }

    /// What the file is, in words, for errors and docs.
    pub const fn describe(self) -> &'static str {
        match self {
            Kind::Config => "configuration",
            Kind::Prompt => "prompt template",
            Kind::Scene => "scene",
            Kind::Split => "split",
            Kind::Poses => "poses",
            Kind::Records => "episode records",
            Kind::Summary => "summary",
            Kind::Trajectory => "trajectory",
            Kind::Decision => "decision",
            Kind::CacheEntry => "cached reply",
        }
    }

    /// Which files are of this kind, for docs/config.md.
    const fn files(self) -> &'static str {
        match self {
            Kind::Config => "`--config`, `OUT/config.toml`",
            Kind::Prompt => "each file of `[reasoner] prompts_dir`",
            Kind::Scene => "a scene file (`render --scene`, a split's `scene.file`, `episodes --scenes`)",
            Kind::Split => "`--split FILE`",
            Kind::Poses => "`render --poses`",
            Kind::Records => "`OUT/episodes.jsonl`",
            Kind::Summary => "`OUT/summary.json`",
            Kind::Trajectory => "`OUT/maps/EPISODE/trajectory.json`",
            Kind::Decision => "`OUT/maps/EPISODE/decision-NNN.json`",
            Kind::CacheEntry => "one file of `OUT/cache/` (a larger one is asked again)",
        }
    }
}

/// The size caps as the Markdown table of docs/config.md.
pub fn markdown_table() -> String {
    let mut t = String::from("| file | kind | at most |\n|---|---|---|\n");
    for k in Kind::ALL {
        t.push_str(&format!("| {} | {} | {} MiB |\n", k.files(), k.describe(), k.limit() / MIB));
    }
    t
}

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
    /// A device, a FIFO, a socket or a folder where a file was expected.
    #[error("{} is {what}, not a regular file", path.display())]
    NotRegular {
        /// The file.
        path: PathBuf,
        /// What it is instead.
        what: &'static str,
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
            | FileError::NotRegular { path, .. }
            | FileError::Symlink { path, .. }
            | FileError::NotFolder { path, .. }
            | FileError::NotText { path, .. } => path,
        }
    }
}

fn io<'a>(path: &'a Path, action: &'static str) -> impl FnOnce(std::io::Error) -> FileError + 'a {
    move |source| FileError::Io { path: path.to_path_buf(), action, source }
}

/// What a file type is, in words.
fn what_it_is(t: std::fs::FileType) -> &'static str {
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
fn symlink_error(path: &Path) -> FileError {
    let target = std::fs::read_link(path).unwrap_or_default();
    FileError::Symlink { path: path.to_path_buf(), target }
}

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

/// Reads at most `kind`'s cap from an opened regular file.
fn read_capped(mut f: File, path: &Path, kind: Kind) -> Result<Vec<u8>, FileError> {
    let limit = kind.limit();
    let len = f.metadata().map_err(io(path, "read"))?.len();
    if len > limit {
        return Err(FileError::TooLarge { path: path.to_path_buf(), kind, size: len, limit });
    }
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

/// Refuses a symbolic link at `path` (a missing file is fine).
pub fn refuse_symlink(path: &Path) -> Result<(), FileError> {
    match std::fs::symlink_metadata(path) {
        Ok(m) if m.file_type().is_symlink() => Err(symlink_error(path)),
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
/// through a link), then renamed over it, so a reader sees the old file or the new one and
/// a link at `path` is an error, never written through.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), FileError> {
    refuse_symlink(path)?;
    let tmp = temporary_beside(path);
    let written = create_new_file(&tmp).and_then(|mut f| f.write_all(bytes).map_err(io(&tmp, "write")));
    if let Err(e) = written {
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

/// Opens `path` for appending, creating it if missing; a link there is refused.
pub fn open_append(path: &Path) -> Result<File, FileError> {
    let mut o = std::fs::OpenOptions::new();
    o.create(true).append(true);
    nofollow(&mut o);
    #[cfg(not(unix))]
    refuse_symlink(path)?;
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
    o.custom_flags(libc::O_NOFOLLOW);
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
    /// Starts writing `path` (a link there is an error).
    pub fn create(path: &Path) -> Result<Self, FileError> {
        refuse_symlink(path)?;
        let tmp = temporary_beside(path);
        let file = create_new_file(&tmp)?;
        Ok(Self { file: Some(file), tmp, path: path.to_path_buf() })
    }

    /// Moves the finished file into place.
    pub fn finish(mut self) -> Result<(), FileError> {
        if let Some(mut f) = self.file.take() {
            f.flush().map_err(io(&self.tmp, "write"))?;
        }
        refuse_symlink(&self.path)?;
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
            Ok(_) => return Err(FileError::NotFolder { path: at, what: "a file" }),
            Err(_) => match std::fs::create_dir(&at) {
                Ok(()) => {}
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && at.is_dir() => {}
                Err(e) => return Err(FileError::Io { path: at, action: "create", source: e }),
            },
        }
    }
    Ok(())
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
    std::fs::create_dir_all(root).map_err(io(root, "create"))?;
    if !root.is_dir() {
        return Err(FileError::NotFolder { path: root.to_path_buf(), what: "a file" });
    }
    Ok(())
}

#[cfg(all(test, unix))]
mod tests;
