//! An output is never one of the command's inputs.

use crate::FileError;
use std::path::Path;

/// The identity of an existing file: device and inode (its canonical path elsewhere).
fn identity(path: &Path) -> Option<(u64, u64)> {
    let m = std::fs::metadata(path).ok()?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        Some((m.dev(), m.ino()))
    }
    #[cfg(not(unix))]
    {
        let _ = m;
        let c = std::fs::canonicalize(path).ok()?;
        Some((topvnav_hash(&c.to_string_lossy()), 0))
    }
}

#[cfg(not(unix))]
fn topvnav_hash(s: &str) -> u64 {
    s.bytes().fold(0xcbf29ce484222325u64, |h, b| (h ^ u64::from(b)).wrapping_mul(0x100000001b3))
}

/// Refuses `output` when it is one of `inputs` (the same file under any name: the same
/// device and inode, links followed). A missing output is no input.
pub fn refuse_input<P: AsRef<Path>>(output: &Path, inputs: &[P]) -> Result<(), FileError> {
    let Some(out) = identity(output) else { return Ok(()) };
    for input in inputs {
        if identity(input.as_ref()) == Some(out) {
            return Err(FileError::OutputIsInput { path: output.to_path_buf(), input: input.as_ref().to_path_buf() });
        }
    }
    Ok(())
}
