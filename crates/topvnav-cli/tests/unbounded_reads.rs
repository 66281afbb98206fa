//! Files that never end: `/dev/zero` named as a split, a configuration, a scene, a split's
//! scene file, and a FIFO with no writer. Each is refused by name before a byte is read, and
//! the processes' peak memory stays under 100 MB (measured by the kernel for the children of
//! this test binary, which runs nothing else).

mod common;
use common::tmp;

/// The largest peak resident set of the children waited for so far, kB (Linux).
fn children_peak_rss_kb() -> u64 {
    // SAFETY: getrusage only writes the struct it is given.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let ok = unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, &mut usage) } == 0;
    assert!(ok, "getrusage failed");
    u64::try_from(usage.ru_maxrss).unwrap_or(0)
}

#[test]
fn files_that_never_end_are_refused_by_name_in_bounded_memory() {
    let dir = tmp("zero");
    let out = dir.join("out");
    let out = out.to_str().unwrap();
    // A split whose one episode names /dev/zero as its scene file.
    let split = dir.join("zero-scene.json");
    std::fs::write(
        &split,
        r#"{"name": "z", "episodes": [{"id": "z/0", "scene": {"file": "/dev/zero"}, "start": {"position": [1, 1], "heading": 0}, "goal": "bed", "geodesic_distance": 3}]}"#,
    )
    .unwrap();
    let fifo = dir.join("fifo.toml");
    let has_fifo = std::process::Command::new("mkfifo").arg(&fifo).status().is_ok_and(|s| s.success());
    let mut cases: Vec<(Vec<String>, String)> = vec![
        (
            vec!["eval".into(), "--split".into(), split.to_str().unwrap().into(), "--out".into(), out.into()],
            "/dev/zero is a character device, not a regular file".into(),
        ),
        (
            vec!["eval".into(), "--split".into(), "/dev/zero".into(), "--out".into(), out.into()],
            "/dev/zero is a character device".into(),
        ),
        (
            vec!["eval".into(), "--config".into(), "/dev/zero".into(), "--out".into(), out.into()],
            "/dev/zero is a character device, not a regular file".into(),
        ),
        (
            vec!["render".into(), "--scene".into(), "/dev/zero".into(), "--out".into(), out.into()],
            "/dev/zero is a character device".into(),
        ),
    ];
    if has_fifo {
        cases.push((
            vec!["eval".into(), "--config".into(), fifo.to_str().unwrap().into(), "--out".into(), out.into()],
            format!("{} is a FIFO, not a regular file", fifo.display()),
        ));
    }
    for (args, says) in &cases {
        // Without a backtrace: symbolising one of the debug binary costs 200 MB by itself.
        let o = common::bin().args(args).env("RUST_BACKTRACE", "0").env("RUST_LIB_BACKTRACE", "0").output().unwrap();
        let (ok, text) = (o.status.success(), String::from_utf8_lossy(&o.stderr).into_owned());
        assert!(!ok, "{args:?} succeeded");
        assert!(text.contains(says.as_str()), "{args:?}: {text}");
        assert!(!text.contains("panicked"), "{text}");
    }
    let peak = children_peak_rss_kb();
    assert!(peak > 0 && peak < 100 * 1024, "peak resident set of the refused runs: {peak} kB");
    std::fs::remove_dir_all(&dir).ok();
}
