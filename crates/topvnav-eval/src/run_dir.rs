//! The output folder of an evaluation and its layout, in one place: `episodes.jsonl`,
//! `episodes.rejected.jsonl`, `summary.json`, `config.toml`, `cache/` and
//! `maps/<episode>/…`; and the lock that keeps two runs out of one folder.

use std::io::Write;
use std::path::{Path, PathBuf};

/// A run's output folder.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunDir {
    root: PathBuf,
}

impl RunDir {
    /// The run folder at `root` (nothing is created yet).
    pub fn new(root: impl Into<PathBuf>) -> Self {
        Self { root: root.into() }
    }

    /// The folder itself.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// One record per finished episode.
    pub fn episodes(&self) -> PathBuf {
        self.root.join("episodes.jsonl")
    }

    /// Lines of `episodes.jsonl` that could not be read, moved aside by a resuming run.
    pub fn rejected(&self) -> PathBuf {
        self.root.join("episodes.rejected.jsonl")
    }

    /// The summary over the finished episodes.
    pub fn summary(&self) -> PathBuf {
        self.root.join("summary.json")
    }

    /// The resolved configuration.
    pub fn config(&self) -> PathBuf {
        self.root.join("config.toml")
    }

    /// The model's reply cache, unless the configuration names another folder.
    pub fn cache(&self) -> PathBuf {
        self.root.join("cache")
    }

    /// The folder of one episode's files ([`crate::record::episode_dir`]).
    pub fn episode(&self, id: &str) -> PathBuf {
        crate::record::episode_dir(&self.root, id)
    }

    /// Creates the folder of one episode's files (and `maps/`), refusing a symbolic link
    /// among them, and returns it.
    pub fn create_episode(&self, id: &str) -> Result<PathBuf, topvnav_files::FileError> {
        let dir = self.episode(id);
        topvnav_files::create_dir(&self.root, &dir)?;
        Ok(dir)
    }

    /// Refuses a run folder where a symbolic link stands in place of one of the run's own
    /// files or of `maps/` (checked before any episode runs, so no work is lost to it).
    pub fn refuse_links(&self) -> Result<(), topvnav_files::FileError> {
        for p in [self.episodes(), self.rejected(), self.summary(), self.config(), self.root.join("maps"), self.cache()]
        {
            topvnav_files::refuse_symlink(&p)?;
        }
        Ok(())
    }

    /// Every file of the run that a reader (`report`, `merge`) must never write over.
    pub fn own_files(&self) -> [PathBuf; 5] {
        [self.episodes(), self.rejected(), self.summary(), self.config(), self.lock_path()]
    }

    /// The lock file.
    fn lock_path(&self) -> PathBuf {
        self.root.join(".lock")
    }

    /// Takes the folder for this process (creating it): a second run into the same folder is
    /// refused while this one lives; a lock left by a process that no longer runs (killed) is
    /// taken over, and `on_stale` is told whose it was. The lock goes when the guard drops.
    pub fn lock(&self, on_stale: impl FnOnce(u32)) -> Result<RunLock, LockError> {
        topvnav_files::create_root(&self.root).map_err(|e| LockError::Io(e.to_string()))?;
        let path = self.lock_path();
        let mut on_stale = Some(on_stale);
        for _ in 0..2 {
            match std::fs::OpenOptions::new().write(true).create_new(true).open(&path) {
                Ok(mut f) => {
                    let _ = writeln!(f, "{}", std::process::id());
                    return Ok(RunLock { path });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    // Read as the run's own small file: a link or a device there is no pid.
                    let holder = topvnav_files::read_own_text(&path, topvnav_files::Kind::Config)
                        .ok()
                        .and_then(|t| t.trim().parse::<u32>().ok());
                    match holder {
                        Some(pid) if process_runs(pid) => {
                            return Err(LockError::Held { dir: self.root.clone(), pid });
                        }
                        // A dead holder, or a lock file with no readable pid (torn by a kill).
                        other => {
                            if let Some(f) = on_stale.take() {
                                f(other.unwrap_or(0));
                            }
                            std::fs::remove_file(&path)
                                .map_err(|e| LockError::Io(format!("cannot remove {}: {e}", path.display())))?;
                        }
                    }
                }
                Err(e) => return Err(LockError::Io(format!("cannot create {}: {e}", path.display()))),
            }
        }
        Err(LockError::Io(format!("cannot take {}: another run keeps taking it", path.display())))
    }
}

/// Whether process `pid` is running (on systems without `/proc`, every process is taken to
/// run, so a stale lock there is removed by hand).
fn process_runs(pid: u32) -> bool {
    let proc = Path::new("/proc");
    if !proc.is_dir() {
        return true;
    }
    proc.join(pid.to_string()).exists()
}

/// The folder is this process's until the guard drops.
#[derive(Debug)]
pub struct RunLock {
    path: PathBuf,
}

impl Drop for RunLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// Why a run folder could not be taken.
#[derive(Debug, thiserror::Error)]
pub enum LockError {
    /// Another run writes there now.
    #[error("{} is in use by process {pid}, another run writing there; wait for it, or choose another --out (if no such run exists, delete {}/.lock)", dir.display(), dir.display())]
    Held {
        /// The folder.
        dir: PathBuf,
        /// The process holding it.
        pid: u32,
    },
    /// The lock file could not be written or removed.
    #[error("{0}")]
    Io(String),
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_live_holder_keeps_the_folder_and_a_dead_one_loses_it() {
        let root = std::env::temp_dir().join(format!("topvnav-lock-{}", std::process::id()));
        std::fs::remove_dir_all(&root).ok();
        let run = RunDir::new(&root);
        let guard = run.lock(|_| panic!("no stale lock")).unwrap();
        assert_eq!(std::fs::read_to_string(root.join(".lock")).unwrap().trim(), std::process::id().to_string());
        // This process holds it and runs: a second taker is refused, naming the holder.
        let e = run.lock(|_| panic!("not stale")).unwrap_err();
        assert!(matches!(e, LockError::Held { pid, .. } if pid == std::process::id()), "{e}");
        drop(guard);
        assert!(!root.join(".lock").exists(), "released on drop");
        // A lock left by a process that has ended is taken over, and said so.
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let dead = child.id();
        child.wait().unwrap();
        std::fs::write(root.join(".lock"), format!("{dead}\n")).unwrap();
        let mut told = None;
        let _guard = run.lock(|pid| told = Some(pid)).unwrap();
        assert_eq!(told, Some(dead));
        std::fs::remove_dir_all(&root).ok();
    }
}
