//! The third round of hostile inputs, on the command line: outputs that name a device or
//! FIFO, or one of the command's own inputs; map keys that would write one file twice;
//! flags that do nothing without another; numbers no pose has; configuration errors that
//! must say where; addresses holding a password. Every file lies in a temporary folder.

mod common;
use common::{semexp_pickle, small_map, tmp, topvnav, FloorKey, MapKeys};
use std::path::{Path, PathBuf};

/// A special file at `path` that a write must never replace: a character device where
/// `mknod` works (as root; `c 1 3` is /dev/null's twin), else a FIFO. None where neither can
/// be made.
fn special(path: &Path) -> Option<&'static str> {
    let dev = std::process::Command::new("mknod").arg(path).args(["c", "1", "3"]).status();
    if dev.is_ok_and(|s| s.success()) {
        return Some("a character device");
    }
    let fifo = std::process::Command::new("mkfifo").arg(path).status();
    fifo.is_ok_and(|s| s.success()).then_some("a FIFO")
}

/// Whether `path` is still the special file [`special`] made.
fn still_special(path: &Path) -> bool {
    use std::os::unix::fs::FileTypeExt;
    let t = std::fs::symlink_metadata(path).unwrap().file_type();
    t.is_char_device() || t.is_fifo()
}

/// A map file of `scenes` as `.pkl`.
fn pickle_map(dir: &Path, name: &str, scenes: &MapKeys) -> PathBuf {
    let (sem, shape) = small_map();
    let p = dir.join(name);
    std::fs::write(&p, semexp_pickle(scenes, &sem, shape)).unwrap();
    p
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn an_output_naming_a_device_or_fifo_is_refused_and_the_device_stays() {
    let dir = tmp("r3-devices");
    let map = pickle_map(&dir, "home.pkl", &[("Home", vec![FloorKey::Int(0)])]);
    let target = dir.join("target");
    let Some(what) = special(&target) else { return };
    let want = format!("{} is {what}; topvnav replaces only regular files", target.display());
    // A run folder for `report`.
    let run = dir.join("run");
    let (ok, text) = topvnav(&[
        "eval",
        "--split",
        "val-mini",
        "--limit",
        "1",
        "--reasoner",
        "frontier",
        "--quiet",
        "--out",
        s(&run),
    ]);
    assert!(ok, "{text}");
    let homes = dir.join("homes");
    let cases: Vec<Vec<&str>> = vec![
        vec!["render", "--seed", "3", "--out", s(&dir), "--write-scene", s(&target)],
        vec!["scenes", "import-semantic-maps", s(&map), "--out", s(&homes), "--split-out", s(&target)],
        vec!["episodes", "--split", "val-mini", "--out", s(&target)],
        vec!["report", s(&run), "--out", s(&target), "--no-images"],
    ];
    for args in cases {
        let (ok, text) = topvnav(&args);
        assert!(!ok, "{args:?} succeeded: {text}");
        assert!(text.contains(&want), "{args:?}: {text}");
        assert!(still_special(&target), "{args:?} replaced the device");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn an_output_that_is_one_of_the_commands_inputs_is_refused_and_the_input_kept() {
    let dir = tmp("r3-inputs");
    let map = pickle_map(&dir, "home.pkl", &[("Home", vec![FloorKey::Int(0)])]);
    let before = std::fs::read(&map).unwrap();
    let homes = dir.join("homes");
    let (ok, text) = topvnav(&["scenes", "import-semantic-maps", s(&map), "--out", s(&homes), "--split-out", s(&map)]);
    assert!(!ok && text.contains("is also an input of this command"), "{text}");
    // The same file under another name.
    let alias = dir.join("alias.json");
    std::os::unix::fs::symlink(&map, &alias).unwrap();
    let (ok, text) =
        topvnav(&["scenes", "import-semantic-maps", s(&map), "--out", s(&homes), "--split-out", s(&alias)]);
    assert!(!ok && text.contains("is also an input of this command"), "{text}");
    assert_eq!(std::fs::read(&map).unwrap(), before);
    // An episode file written over by the split made from it.
    let (ok, text) = topvnav(&["scenes", "import-semantic-maps", s(&map), "--out", s(&homes)]);
    assert!(ok, "{text}");
    let episodes = dir.join("e.json.gz");
    std::fs::write(&episodes, b"{\"episodes\": []}").unwrap();
    let (ok, text) =
        topvnav(&["episodes", "--habitat-episodes", s(&episodes), "--scenes", s(&homes), "--out", s(&episodes)]);
    assert!(!ok && text.contains("is also an input of this command"), "{text}");
    assert_eq!(std::fs::read(&episodes).unwrap(), b"{\"episodes\": []}");
    // A split file written over by itself.
    let split = dir.join("split.json");
    let (ok, text) = topvnav(&["episodes", "--split", "val-mini", "--out", s(&split)]);
    assert!(ok, "{text}");
    let (ok, text) = topvnav(&["episodes", "--split", s(&split), "--out", s(&split)]);
    assert!(!ok && text.contains("is also an input of this command"), "{text}");
    // render --write-scene over its --scene.
    let scene = dir.join("scene.json");
    let (ok, text) = topvnav(&["render", "--seed", "3", "--out", s(&dir.join("r")), "--write-scene", s(&scene)]);
    assert!(ok, "{text}");
    let (ok, text) = topvnav(&["render", "--scene", s(&scene), "--out", s(&dir.join("r")), "--write-scene", s(&scene)]);
    assert!(!ok && text.contains("is also an input of this command"), "{text}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn map_keys_that_would_write_one_file_twice_are_refused_before_anything_is_written() {
    let dir = tmp("r3-names");
    let homes = dir.join("homes");
    let cases: Vec<(&str, Box<MapKeys>)> = vec![
        (
            "a_b_0.json",
            Box::new([
                ("a.b", vec![FloorKey::Int(0)]),
                ("a_b", vec![FloorKey::Int(0)]),
                ("a/b", vec![FloorKey::Int(0)]),
            ]),
        ),
        ("a_1_0.json", Box::new([("a_1", vec![FloorKey::Int(0)]), ("a", vec![FloorKey::Str("1_0")])])),
    ];
    for (clash, scenes) in cases {
        let map = pickle_map(&dir, "clash.pkl", &scenes);
        let (ok, text) = topvnav(&["scenes", "import-semantic-maps", s(&map), "--out", s(&homes)]);
        assert!(!ok, "{text}");
        assert!(text.contains("would both be written as") && text.contains(clash), "{text}");
        assert!(!homes.exists() || std::fs::read_dir(&homes).unwrap().next().is_none(), "something was written");
    }
    // Floors keyed 0.0 and 1.0 are two floors, two files.
    let map = pickle_map(&dir, "floats.pkl", &[("H", vec![FloorKey::Float(0.0), FloorKey::Float(1.0)])]);
    let (ok, text) = topvnav(&["scenes", "import-semantic-maps", s(&map), "--out", s(&homes)]);
    assert!(ok, "{text}");
    assert!(homes.join("H_0_0.json").is_file() && homes.join("H_1_0.json").is_file(), "{text}");
    // Two different home.npz from two folders.
    std::fs::create_dir_all(dir.join("x")).unwrap();
    std::fs::create_dir_all(dir.join("y")).unwrap();
    let (sem, shape) = small_map();
    let shape = [shape[0] as usize, shape[1] as usize, shape[2] as usize];
    for (sub, origin) in [("x", 0.0), ("y", 5.0)] {
        let arrays = topvnav_semmap::npz::map_arrays(&sem, shape, &["chair"], [origin, 0.0]);
        topvnav_semmap::npz::write_npz(&dir.join(sub).join("home.npz"), &arrays).unwrap();
    }
    let other = dir.join("other");
    let (ok, text) = topvnav(&[
        "scenes",
        "import-semantic-maps",
        s(&dir.join("x/home.npz")),
        s(&dir.join("y/home.npz")),
        "--out",
        s(&other),
    ]);
    assert!(!ok && text.contains("would both be written as") && text.contains("home_0.json"), "{text}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn flags_that_only_matter_with_another_are_refused_without_it() {
    for (args, says) in [
        (
            vec!["--detector-url", "http://127.0.0.1:9/detect"],
            "--detector-url is for a detection server, but the detector is simulated",
        ),
        (vec!["--base-url", "http://127.0.0.1:9/v1"], "--base-url is for a model server, but the reasoner is prior"),
        (vec!["--model", "m", "--reasoner", "frontier"], "--model is for a model server, but the reasoner is frontier"),
    ] {
        let mut all = vec!["eval", "--split", "val-mini", "--limit", "1", "--print-config"];
        all.extend(args);
        let (ok, text) = topvnav(&all);
        assert!(!ok && text.contains(says), "{text}");
    }
}

#[test]
fn poses_and_pitches_no_camera_has_are_refused() {
    let dir = tmp("r3-pose");
    for args in [
        vec!["--pose", "nan", "nan", "nan"],
        vec!["--pose", "1e400", "0", "0"],
        vec!["--pitch", "1e400"],
        vec!["--pitch", "91"],
    ] {
        let mut all = vec!["render", "--seed", "3", "--out", s(&dir)];
        all.extend(args.iter().copied());
        let (ok, text) = topvnav(&all);
        assert!(!ok && (text.contains("--pose") || text.contains("--pitch")), "{args:?}: {text}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn configuration_errors_say_where_and_addresses_never_show_a_password() {
    let dir = tmp("r3-config");
    let cfg = dir.join("c.toml");
    std::fs::write(&cfg, "[agent]\ndecision_interval = 5\n[sim.body\nradius = 0.2\n").unwrap();
    let (ok, text) = topvnav(&["eval", "--config", s(&cfg), "--print-config"]);
    assert!(!ok && text.contains("c.toml: line 3:"), "{text}");
    // The top of a seed's range is what TOML can hold, and it is accepted.
    std::fs::write(&cfg, "[detector.simulated]\nseed = 9223372036854775807\n").unwrap();
    let (ok, text) = topvnav(&["eval", "--config", s(&cfg), "--print-config"]);
    assert!(ok && text.contains("seed = 9223372036854775807"), "{text}");
    let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/config.md")).unwrap();
    assert!(doc.contains("| `detector.simulated.seed` | 0 | 9223372036854775807 |"), "docs/config.md");
    // A password in the server's address.
    let (ok, text) = topvnav(&[
        "eval",
        "--reasoner",
        "openai",
        "--base-url",
        "http://admin:hunter2@127.0.0.1:9/v1",
        "--model",
        "m",
        "--print-config",
    ]);
    assert!(!ok && text.contains("[credentials]@127.0.0.1:9") && !text.contains("hunter2"), "{text}");
    // A cache folder that is a file: said before anything runs.
    let file = dir.join("cache-file");
    std::fs::write(&file, b"").unwrap();
    std::fs::write(
        &cfg,
        format!(
            "[reasoner]\nkind = \"openai\"\ncache_dir = {:?}\n[reasoner.openai]\nbase_url = \"http://127.0.0.1:9/v1\"\nmodel = \"m\"\npreflight = false\n",
            s(&file)
        ),
    )
    .unwrap();
    let (ok, text) = topvnav(&["eval", "--config", s(&cfg), "--limit", "1", "--quiet", "--out", s(&dir.join("run"))]);
    assert!(!ok && text.contains("is not a folder, so no reply could be cached"), "{text}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_cache_folder_linked_elsewhere_in_a_run_folder_is_refused() {
    let dir = tmp("r3-cache");
    let out = dir.join("out");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::create_dir_all(dir.join("elsewhere")).unwrap();
    std::os::unix::fs::symlink(dir.join("elsewhere"), out.join("cache")).unwrap();
    let (ok, text) = topvnav(&["eval", "--split", "val-mini", "--limit", "1", "--quiet", "--out", s(&out)]);
    assert!(!ok && text.contains("cache is a symbolic link"), "{text}");
    assert!(std::fs::read_dir(dir.join("elsewhere")).unwrap().next().is_none());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn episode_commands_say_what_is_wrong_in_their_own_terms() {
    let dir = tmp("r3-episodes");
    let map = pickle_map(&dir, "home.pkl", &[("Home", vec![FloorKey::Int(0)])]);
    let homes = dir.join("homes");
    let (ok, text) = topvnav(&["scenes", "import-semantic-maps", s(&map), "--out", s(&homes)]);
    assert!(ok, "{text}");
    let (ok, text) = topvnav(&["episodes", "--scenes", s(&homes), "--per-scene", "0", "--out", s(&dir.join("s.json"))]);
    assert!(!ok && text.contains("--per-scene 0 draws no episode"), "{text}");
    let empty = dir.join("empty.json.gz");
    std::fs::write(&empty, b"{\"episodes\": []}").unwrap();
    let (ok, text) =
        topvnav(&["episodes", "--habitat-episodes", s(&empty), "--scenes", s(&homes), "--out", s(&dir.join("s.json"))]);
    assert!(!ok && text.contains("hold no episodes") && !text.contains("reasons above"), "{text}");
    std::fs::remove_dir_all(&dir).ok();
}
