//! Walking a folder a user named: regular files only, no link followed, so a folder linked
//! to itself is read once and a FIFO among the files is named, never opened.

use crate::error::what_it_is;
use crate::FileError;
use std::path::{Path, PathBuf};

/// The most folders deep a walk goes below the folder named.
pub const MAX_WALK_DEPTH: usize = 32;

/// The most entries a walk looks at.
pub const MAX_WALK_ENTRIES: usize = 1_000_000;

/// What a walk found: the files to read, and what it passed over with why.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Walk {
    /// Regular files whose names were accepted, in path order.
    pub files: Vec<PathBuf>,
    /// Entries passed over (links, devices, FIFOs with an accepted name; folders too deep).
    pub passed_over: Vec<(PathBuf, String)>,
}

/// The files under `root` whose paths `accept` takes: `root` itself when it is no folder
/// (a link named by the user is followed there, as any input's); else every regular file
/// below it, in path order, without following a symbolic link below `root`.
pub fn walk(root: &Path, accept: impl Fn(&Path) -> bool) -> Result<Walk, FileError> {
    let meta =
        std::fs::metadata(root).map_err(|e| FileError::Io { path: root.to_path_buf(), action: "read", source: e })?;
    let mut out = Walk::default();
    if !meta.is_dir() {
        out.files.push(root.to_path_buf());
        return Ok(out);
    }
    let mut stack = vec![(root.to_path_buf(), 0usize)];
    let mut seen = 0usize;
    while let Some((dir, depth)) = stack.pop() {
        let rd = std::fs::read_dir(&dir).map_err(|e| FileError::Io { path: dir.clone(), action: "read", source: e })?;
        for entry in rd {
            let entry = entry.map_err(|e| FileError::Io { path: dir.clone(), action: "read", source: e })?;
            seen += 1;
            if seen > MAX_WALK_ENTRIES {
                out.passed_over.push((
                    root.to_path_buf(),
                    format!("more than {MAX_WALK_ENTRIES} entries; the rest not looked at"),
                ));
                stack.clear();
                break;
            }
            let p = entry.path();
            let Ok(m) = std::fs::symlink_metadata(&p) else { continue };
            let t = m.file_type();
            if t.is_dir() {
                if depth + 1 > MAX_WALK_DEPTH {
                    out.passed_over.push((p, format!("more than {MAX_WALK_DEPTH} folders deep")));
                } else {
                    stack.push((p, depth + 1));
                }
            } else if t.is_symlink() {
                if accept(&p) || p.is_dir() {
                    out.passed_over.push((p, "a symbolic link, not followed".into()));
                }
            } else if accept(&p) {
                if t.is_file() {
                    out.files.push(p);
                } else {
                    out.passed_over.push((p, format!("{}, not a regular file", what_it_is(t))));
                }
            }
        }
    }
    out.files.sort();
    out.passed_over.sort();
    Ok(out)
}
