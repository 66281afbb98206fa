//! Answers stored on disk, keyed by everything that decides them (server, model, prompts,
//! sampling settings, image), so a rerun of an evaluation sends no request and gets the same
//! replies. Only replies that proved usable are stored: a bad answer is asked again next time.

use sha2::{Digest, Sha256};
use std::path::PathBuf;

/// How the cache is used; `off`, `read`, `readwrite` in files and on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CacheMode {
    /// Never read or write.
    Off,
    /// Use stored replies; ask the model on a miss, but store nothing.
    Read,
    /// Use stored replies and store new ones.
    #[default]
    ReadWrite,
}

impl std::str::FromStr for CacheMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "off" => Ok(CacheMode::Off),
            "read" => Ok(CacheMode::Read),
            "readwrite" => Ok(CacheMode::ReadWrite),
            other => Err(format!("unknown cache mode `{other}` (off, read, readwrite)")),
        }
    }
}

/// A folder of cached replies, one small JSON file per key.
#[derive(Debug, Clone)]
pub struct ReplyCache {
    dir: PathBuf,
    mode: CacheMode,
}

impl ReplyCache {
    /// A cache in `dir` used as `mode`.
    pub fn new(dir: PathBuf, mode: CacheMode) -> Self {
        Self { dir, mode }
    }

    /// The key of a request: SHA-256 over its parts (the client passes the server's base URL,
    /// the model, the system prompt, the sampling settings, the prompt and the image bytes),
    /// each prefixed with its length so that no two lists of parts share a key.
    pub fn key(parts: &[&[u8]]) -> String {
        let mut h = Sha256::new();
        for part in parts {
            h.update((part.len() as u64).to_le_bytes());
            h.update(part);
        }
        h.finalize().iter().map(|b| format!("{b:02x}")).collect()
    }

    /// The stored reply for `key`, if reading is on and there is one.
    pub fn get(&self, key: &str) -> Option<String> {
        if self.mode == CacheMode::Off {
            return None;
        }
        // A link, a device or an oversized file is no entry of ours: asked again.
        let path = self.dir.join(format!("{key}.json"));
        let text = topvnav_files::read_own_text(&path, topvnav_files::Kind::CacheEntry).ok()?;
        let v: serde_json::Value = serde_json::from_str(&text).ok()?;
        v.get("reply")?.as_str().map(str::to_string)
    }

    /// Stores a reply (when writing is on); failures to write are ignored, the run goes on.
    pub fn put(&self, key: &str, model: &str, reply: &str) {
        if self.mode != CacheMode::ReadWrite {
            return;
        }
        if std::fs::create_dir_all(&self.dir).is_err() {
            return;
        }
        let body = serde_json::json!({ "model": model, "reply": reply }).to_string();
        // Through a temporary file and a rename: never half an entry, never through a link.
        let _ = topvnav_files::write_atomic(&self.dir.join(format!("{key}.json")), body.as_bytes());
    }
}

#[cfg(all(test, unix))]
mod tests {
    use super::*;

    #[test]
    fn an_entry_that_is_a_link_a_device_or_too_large_is_a_miss_and_is_never_written_through() {
        let dir = std::env::temp_dir().join(format!("topvnav-cache-{}", std::process::id()));
        std::fs::remove_dir_all(&dir).ok();
        let cache = ReplyCache::new(dir.clone(), CacheMode::ReadWrite);
        cache.put("a", "m", "the reply");
        assert_eq!(cache.get("a").as_deref(), Some("the reply"));
        // A link to /dev/zero where an entry should be: a miss at once (never read).
        std::os::unix::fs::symlink("/dev/zero", dir.join("b.json")).unwrap();
        assert_eq!(cache.get("b"), None);
        let victim = dir.join("victim");
        std::fs::write(&victim, "keep").unwrap();
        std::os::unix::fs::symlink(&victim, dir.join("c.json")).unwrap();
        assert_eq!(cache.get("c"), None, "a link to a regular file is no entry of ours either");
        // Storing that key is refused (the run goes on): nothing is written through the link.
        cache.put("c", "m", "new");
        assert_eq!(std::fs::read_to_string(&victim).unwrap(), "keep");
        // An entry over the cap is a miss (a sparse file: nothing is read).
        std::fs::File::create(dir.join("d.json"))
            .unwrap()
            .set_len(topvnav_files::Kind::CacheEntry.limit() + 1)
            .unwrap();
        assert_eq!(cache.get("d"), None);
        std::fs::remove_dir_all(&dir).ok();
    }
}
