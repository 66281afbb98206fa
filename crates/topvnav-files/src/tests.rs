use super::*;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

/// A fresh folder for one test.
fn folder(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("topvnav-files-{name}-{}", std::process::id()));
    std::fs::remove_dir_all(&d).ok();
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Fails when a writer left a temporary file in `d`.
fn assert_no_temporary_files(d: &Path) {
    let left: Vec<String> = std::fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}

#[test]
fn devices_fifos_and_folders_are_refused_before_a_byte_is_read() {
    let e = read(Path::new("/dev/zero"), Kind::Scene).unwrap_err().to_string();
    assert_eq!(e, "/dev/zero is a character device, not a regular file");
    let d = folder("devices");
    let e = read(&d, Kind::Config).unwrap_err().to_string();
    assert!(e.ends_with("is a folder, not a regular file"), "{e}");
    // A FIFO with no writer would block a plain open for ever.
    let fifo = d.join("fifo");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status().is_ok_and(|s| s.success());
    if made {
        let e = read_text(&fifo, Kind::Split).unwrap_err().to_string();
        assert_eq!(e, format!("{} is a FIFO, not a regular file", fifo.display()));
    }
    // A link to /dev/zero is followed for an input and still refused; a run's own file
    // refuses the link itself.
    let link = d.join("cache.json");
    std::os::unix::fs::symlink("/dev/zero", &link).unwrap();
    assert!(matches!(read(&link, Kind::Config), Err(FileError::NotRegular { what: "a character device", .. })));
    let e = read_own(&link, Kind::CacheEntry).unwrap_err();
    assert!(matches!(&e, FileError::Symlink { target, .. } if target == Path::new("/dev/zero")), "{e}");
    assert!(e.to_string().contains("is a symbolic link (to /dev/zero)"), "{e}");
}

#[test]
fn a_file_over_its_kinds_cap_is_refused_with_both_sizes() {
    let d = folder("caps");
    let big = d.join("big.toml");
    // A sparse file one byte over the cap: nothing of it is read.
    std::fs::File::create(&big).unwrap().set_len(Kind::Config.limit() + 1).unwrap();
    let e = read(&big, Kind::Config).unwrap_err().to_string();
    assert!(e.contains("1048577 bytes; a configuration file may have at most 1048576 bytes"), "{e}");
    // The same bytes are fine for a kind with a larger cap.
    assert_eq!(read(&big, Kind::Scene).unwrap().len() as u64, Kind::Config.limit() + 1);
    // Exactly at the cap is allowed.
    std::fs::File::create(&big).unwrap().set_len(Kind::Config.limit()).unwrap();
    assert_eq!(read(&big, Kind::Config).unwrap().len() as u64, Kind::Config.limit());
    let bad = d.join("bad.txt");
    std::fs::write(&bad, b"ok\xffno").unwrap();
    assert_eq!(
        read_text(&bad, Kind::Prompt).unwrap_err().to_string(),
        format!("{} is not UTF-8 text (byte 2)", bad.display())
    );
    assert!(read(&d.join("missing"), Kind::Config).unwrap_err().is_not_found());
}

#[test]
fn writes_never_go_through_a_link_and_never_leave_half_a_file() {
    let d = folder("writes");
    let victim = d.join("victim");
    std::fs::write(&victim, b"precious").unwrap();
    let summary = d.join("summary.json");
    std::os::unix::fs::symlink(&victim, &summary).unwrap();
    let e = write_atomic(&summary, b"{}").unwrap_err();
    assert!(matches!(e, FileError::Symlink { .. }), "{e}");
    assert!(matches!(open_append(&summary), Err(FileError::Symlink { .. })));
    assert!(matches!(Streamed::create(&summary), Err(FileError::Symlink { .. })));
    // A dangling link is refused the same way (a plain write would create its target).
    let dangling = d.join("trajectory.png");
    std::os::unix::fs::symlink(d.join("outside.png"), &dangling).unwrap();
    assert!(matches!(write_atomic(&dangling, b"x"), Err(FileError::Symlink { .. })));
    assert!(!d.join("outside.png").exists());
    assert_eq!(std::fs::read(&victim).unwrap(), b"precious");
    // A real write replaces the file whole, and leaves no temporary file behind.
    let real = d.join("config.toml");
    write_atomic(&real, b"a = 1\n").unwrap();
    write_atomic(&real, b"a = 2\n").unwrap();
    assert_eq!(std::fs::read(&real).unwrap(), b"a = 2\n");
    let mut f = open_append(&real).unwrap();
    f.write_all(b"b = 3\n").unwrap();
    assert_eq!(std::fs::read(&real).unwrap(), b"a = 2\nb = 3\n");
    // A stream dropped unfinished leaves nothing; finished, it lands whole.
    let gif = d.join("episode.gif");
    let mut s = Streamed::create(&gif).unwrap();
    s.write_all(b"GIF89a").unwrap();
    drop(s);
    assert!(!gif.exists());
    let mut s = Streamed::create(&gif).unwrap();
    s.write_all(b"GIF89a").unwrap();
    s.finish().unwrap();
    assert_eq!(std::fs::read(&gif).unwrap(), b"GIF89a");
    assert_no_temporary_files(&d);
}

#[test]
fn folders_inside_a_run_are_created_refusing_links_among_their_parts() {
    let d = folder("dirs");
    let root = d.join("out");
    create_dir(&root, &root.join("maps/ep-1")).unwrap();
    assert!(root.join("maps/ep-1").is_dir());
    // A link planted as an episode's folder is refused, and nothing is made through it.
    let elsewhere = d.join("elsewhere");
    std::fs::create_dir(&elsewhere).unwrap();
    std::os::unix::fs::symlink(&elsewhere, root.join("maps/ep-2")).unwrap();
    let e = create_dir(&root, &root.join("maps/ep-2/sub")).unwrap_err();
    assert!(matches!(&e, FileError::Symlink { path, .. } if path.ends_with("maps/ep-2")), "{e}");
    assert!(!elsewhere.join("sub").exists());
    // A file where a folder belongs.
    std::fs::write(root.join("maps/ep-3"), b"").unwrap();
    let e = create_dir(&root, &root.join("maps/ep-3")).unwrap_err().to_string();
    assert!(e.ends_with("maps/ep-3 is a file, not a folder"), "{e}");
    // The root may be a link to a folder (another disk), but a dangling one is named.
    let linked = d.join("linked");
    std::os::unix::fs::symlink(&elsewhere, &linked).unwrap();
    create_dir(&linked, &linked.join("maps")).unwrap();
    assert!(elsewhere.join("maps").is_dir());
    let dangling = d.join("dangling");
    std::os::unix::fs::symlink(d.join("nowhere"), &dangling).unwrap();
    let e = create_root(&dangling).unwrap_err().to_string();
    assert!(e.contains("it is a symbolic link to") && e.contains("nowhere, which does not exist"), "{e}");
}

#[test]
fn the_documented_table_lists_every_kind() {
    let t = markdown_table();
    assert_eq!(t.lines().count(), 2 + Kind::ALL.len());
    assert!(t.contains("| `--config`, `OUT/config.toml` | configuration | 1 MiB | — |"), "{t}");
    assert!(t.contains("| semantic map | 1024 MiB | 1024 MiB |"), "{t}");
    assert!(t.contains("| scene | 32 MiB | — |"), "{t}");
}

/// Makes a FIFO at `path`; false where `mkfifo` is missing.
fn mkfifo(path: &Path) -> bool {
    std::process::Command::new("mkfifo").arg(path).status().is_ok_and(|s| s.success())
}

#[test]
fn only_a_regular_file_is_ever_replaced_by_a_write() {
    use std::os::unix::fs::FileTypeExt;
    let d = folder("replace");
    // A FIFO (no privilege needed) at the target: refused, and still a FIFO afterwards.
    let fifo = d.join("scene.json");
    if mkfifo(&fifo) {
        let e = write_atomic(&fifo, b"{}").unwrap_err();
        assert!(matches!(e, FileError::WouldReplace { what: "a FIFO", .. }), "{e}");
        assert!(e.to_string().ends_with("is a FIFO; topvnav replaces only regular files: choose another path"), "{e}");
        assert!(std::fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo());
        assert!(matches!(Streamed::create(&fifo), Err(FileError::WouldReplace { .. })));
        assert!(matches!(open_append(&fifo), Err(FileError::WouldReplace { .. })));
    }
    // A character device (as root: `mknod X c 1 3` is /dev/null's twin): never replaced.
    let dev = d.join("null");
    let made = std::process::Command::new("mknod").arg(&dev).args(["c", "1", "3"]).status().is_ok_and(|s| s.success());
    if made {
        let e = write_atomic(&dev, b"{}").unwrap_err();
        assert!(matches!(e, FileError::WouldReplace { what: "a character device", .. }), "{e}");
        assert!(std::fs::symlink_metadata(&dev).unwrap().file_type().is_char_device());
    }
    // A folder at the target.
    std::fs::create_dir(d.join("report.html")).unwrap();
    assert!(matches!(
        write_atomic(&d.join("report.html"), b"x"),
        Err(FileError::WouldReplace { what: "a folder", .. })
    ));
    // No temporary file is left beside any of them.
    assert_no_temporary_files(&d);
}

#[test]
fn what_a_decompressor_yields_stops_at_the_inflated_cap() {
    let path = Path::new("big.json.gz");
    let limit = Kind::EpisodeFile.inflated_limit().unwrap();
    // Exactly the cap is fine.
    let mut ok = Inflating::new(std::io::repeat(7).take(limit), path, Kind::EpisodeFile);
    assert_eq!(std::io::copy(&mut ok, &mut std::io::sink()).unwrap(), limit);
    // One byte more is the cap's error, naming the file, kind and cap.
    let mut endless = Inflating::new(std::io::repeat(0), path, Kind::EpisodeFile);
    let e = std::io::copy(&mut endless, &mut std::io::sink()).unwrap_err();
    let fe = file_error_of(&e).expect("the cap's error");
    assert!(matches!(fe, FileError::Inflated { limit: l, .. } if *l == limit), "{fe}");
    assert_eq!(
        fe.to_string(),
        format!("big.json.gz: inflates to more than {limit} bytes; a habitat episodes file may inflate to at most {limit} bytes (docs/config.md, file limits)")
    );
    assert!(endless.inflated() <= limit + 1);
    // A streamed input is checked as a read one.
    assert!(matches!(open(Path::new("/dev/zero"), Kind::EpisodeFile), Err(FileError::NotRegular { .. })));
}

#[test]
fn a_walk_reads_regular_files_once_and_names_links_and_fifos() {
    let d = folder("walk");
    std::fs::create_dir_all(d.join("val/content")).unwrap();
    std::fs::write(d.join("val/val.json.gz"), b"x").unwrap();
    std::fs::write(d.join("val/content/a.json.gz"), b"x").unwrap();
    std::fs::write(d.join("val/content/notes.txt"), b"x").unwrap();
    // A folder linked to itself, a link to a file, a FIFO with an accepted name.
    std::os::unix::fs::symlink(d.join("val"), d.join("val/content/loop")).unwrap();
    std::os::unix::fs::symlink(d.join("val/val.json.gz"), d.join("val/copy.json.gz")).unwrap();
    let fifo = mkfifo(&d.join("val/content/fifo.json.gz"));
    let w = walk(&d, |p| p.to_string_lossy().ends_with(".json.gz")).unwrap();
    assert_eq!(w.files, vec![d.join("val/content/a.json.gz"), d.join("val/val.json.gz")]);
    let over: Vec<(String, &str)> = w
        .passed_over
        .iter()
        .map(|(p, why)| (p.strip_prefix(&d).unwrap().display().to_string(), why.as_str()))
        .collect();
    let mut want = vec![
        ("val/content/loop".to_string(), "a symbolic link, not followed"),
        ("val/copy.json.gz".to_string(), "a symbolic link, not followed"),
    ];
    if fifo {
        want.push(("val/content/fifo.json.gz".to_string(), "a FIFO, not a regular file"));
    }
    want.sort();
    assert_eq!(over, want);
    // A file named directly is itself, a link to it followed.
    assert_eq!(walk(&d.join("val/copy.json.gz"), |_| true).unwrap().files, vec![d.join("val/copy.json.gz")]);
}

#[test]
fn an_output_that_is_an_input_under_any_name_is_refused() {
    let d = folder("same");
    let input = d.join("train_info.pbz2");
    std::fs::write(&input, b"map").unwrap();
    std::os::unix::fs::symlink(&input, d.join("alias.json")).unwrap();
    std::fs::hard_link(&input, d.join("hard.json")).unwrap();
    std::fs::write(d.join("other.json"), b"x").unwrap();
    for out in ["train_info.pbz2", "alias.json", "hard.json", "./train_info.pbz2"] {
        let e = refuse_input(&d.join(out), &[&input]).unwrap_err();
        assert!(matches!(e, FileError::OutputIsInput { .. }), "{out}: {e}");
        assert!(e.to_string().contains("is also an input of this command"), "{e}");
    }
    refuse_input(&d.join("other.json"), &[&input]).unwrap();
    refuse_input(&d.join("missing.json"), &[&input]).unwrap();
    assert_eq!(std::fs::read(&input).unwrap(), b"map");
}
