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

/// A floor key of a SemExp map pickle.
pub enum FloorKey<'a> {
    /// An int, as SemExp writes them.
    Int(u8),
    /// A float.
    Float(f64),
    /// A str.
    Str(&'a str),
}

/// A map's scenes: each scene's key and its floors' keys.
pub type MapKeys<'a> = [(&'a str, Vec<FloorKey<'a>>)];

/// A protocol-4 pickle of SemExp's `{scene: {floor: {"sem_map", "origin"}}}` form (what a
/// `*_info.pbz2` holds, uncompressed: a `.pkl`), every floor the same `uint8` map of
/// `shape` with `origin` [0, 0], written as Python and NumPy write it.
pub fn semexp_pickle(scenes: &MapKeys, sem: &[u8], shape: [u16; 3]) -> Vec<u8> {
    let text = |s: &str| {
        let mut v = vec![0x8c, s.len() as u8];
        v.extend(s.as_bytes());
        v
    };
    let mut b = b"\x80\x04}(".to_vec();
    for (scene, floors) in scenes {
        b.extend(text(scene));
        b.extend(b"}(");
        for f in floors {
            match f {
                FloorKey::Int(i) => b.extend([b'K', *i]),
                FloorKey::Float(x) => {
                    b.push(b'G');
                    b.extend(x.to_be_bytes());
                }
                FloorKey::Str(s) => b.extend(text(s)),
            }
            b.extend(b"}(");
            b.extend(text("sem_map"));
            b.extend(b"\x8c\x15numpy.core.multiarray\x8c\x0c_reconstruct\x93\x8c\x05numpy\x8c\x07ndarray\x93K\x00\x85C\x01b\x87R(K\x01(");
            for d in shape {
                b.push(b'M');
                b.extend(d.to_le_bytes());
            }
            b.extend(b"t\x8c\x05numpy\x8c\x05dtype\x93\x8c\x02u1\x89\x88\x87R(K\x03\x8c\x01|NNNJ\xff\xff\xff\xffJ\xff\xff\xff\xffK\x00tb\x89B");
            b.extend((sem.len() as u32).to_le_bytes());
            b.extend(sem);
            b.extend(b"tb");
            b.extend(text("origin"));
            b.extend(b"](K\x00K\x00eu");
        }
        b.extend(b"u");
    }
    b.extend(b"u.");
    b
}

/// A 60 × 120 cell map (3 × 6 m) for [`semexp_pickle`]: two rooms joined by a 1 m door, a
/// chair in the far corner of the second.
pub fn small_map() -> (Vec<u8>, [u16; 3]) {
    let (rows, cols) = (60usize, 120usize);
    let mut sem = vec![0u8; 2 * rows * cols];
    let mut floor = |r: std::ops::Range<usize>, c: std::ops::Range<usize>| {
        for y in r {
            for x in c.clone() {
                sem[y * cols + x] = 1;
            }
        }
    };
    floor(5..55, 5..55);
    floor(5..55, 60..115);
    floor(20..40, 55..60);
    for r in 44..52 {
        for c in 104..112 {
            sem[r * cols + c] = 0;
            sem[rows * cols + r * cols + c] = 1;
        }
    }
    (sem, [2, rows as u16, cols as u16])
}
