//! What the CLI's test files share: the binary, a fresh temporary folder, a run's records.
#![allow(dead_code)] // each test file uses its own share of these

use std::path::{Path, PathBuf};
use std::process::Command;

/// The `topvnav` binary under test.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_topvnav"))
}

/// Runs `topvnav ARGS`: whether it succeeded, and its standard output then error.
pub fn topvnav(args: &[&str]) -> (bool, String) {
    let out = bin().args(args).output().expect("run topvnav");
    let text = String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    (out.status.success(), text)
}

/// An empty folder of its own for test `name` in this process.
pub fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("topvnav-test-{name}-{}", std::process::id()));
    std::fs::remove_dir_all(&d).ok();
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Every line of a JSON-lines file, each of which must parse.
pub fn lines(path: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(path).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect()
}

/// The records of the run in `dir` that parse (none when there is no file yet).
pub fn records(dir: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(dir.join("episodes.jsonl"))
        .unwrap_or_default()
        .lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect()
}

/// Runs the first `limit` episodes of `val-mini` with the frontier explorer as two shards,
/// `0/2` into `dir/a` and `1/2` into `dir/b`, and returns those folders.
pub fn two_shards(dir: &Path, limit: usize) -> (PathBuf, PathBuf) {
    let (a, b) = (dir.join("a"), dir.join("b"));
    let limit = limit.to_string();
    for (shard, d) in [("0/2", &a), ("1/2", &b)] {
        let out = d.to_str().unwrap();
        let (ok, text) = topvnav(&[
            "eval",
            "--split",
            "val-mini",
            "--limit",
            &limit,
            "--shard",
            shard,
            "--reasoner",
            "frontier",
            "--out",
            out,
            "--quiet",
        ]);
        assert!(ok, "{text}");
    }
    (a, b)
}
