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
        let text = std::fs::read_to_string(self.dir.join(format!("{key}.json"))).ok()?;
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
        let tmp = self.dir.join(format!("{key}.tmp"));
        if std::fs::write(&tmp, body).is_ok() {
            let _ = std::fs::rename(&tmp, self.dir.join(format!("{key}.json")));
        }
    }
}
