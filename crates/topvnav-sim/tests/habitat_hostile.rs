//! Habitat ObjectNav episode files as a hostile or careless source writes them: ids no
//! split may hold, the same episode in two files, floor ids that climb out of the scene
//! folder, FIFOs and links among the files, streams that inflate without end, a million
//! empty episodes, text after the document. Whatever split comes out, `Split::from_json`
//! (what `eval` reads) accepts; everything left out is named.

mod common;

use common::{block, closed_room};
use proptest::prelude::*;
use std::io::Write;
use std::path::{Path, PathBuf};
use topvnav_core::Category;
use topvnav_sim::episode::{id_problem, unique_id};
use topvnav_sim::habitat_episodes::{episode_files, parse_episodes, read_episode_file, split_from_habitat};
use topvnav_sim::{SimConfig, Split};

fn gz(text: &[u8]) -> Vec<u8> {
    let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    e.write_all(text).unwrap();
    e.finish().unwrap()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("topvnav-habitat-hostile-{name}-{}", std::process::id()));
    std::fs::remove_dir_all(&d).ok();
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// An 8 × 6 m room with a toilet, as `DIR/scenes/Home_0.json`.
fn scenes(dir: &Path) -> PathBuf {
    let scenes = dir.join("scenes");
    std::fs::create_dir_all(&scenes).unwrap();
    let scene = closed_room(
        &[(0.0, 0.0), (8.0, 0.0), (8.0, 6.0), (0.0, 6.0)],
        vec![block(1, Category::Toilet, (7.0, 3.0), [0.4, 0.6, 0.8])],
    );
    std::fs::write(scenes.join("Home_0.json"), scene.to_json()).unwrap();
    scenes
}

/// One episode of `Home` starting at ours (2, 3), with the given id JSON and floor JSON.
fn episode(id: &str, floor: &str) -> String {
    format!(
        r#"{{"episode_id": {id}, "scene_id": "gibson_semantic/Home.glb", "floor_id": {floor}, "start_position": [2.0, 0.1, -3.0], "start_rotation": [0, 0, 0, 1], "object_category": "toilet"}}"#
    )
}

#[test]
fn whatever_ids_the_files_hold_the_split_written_reads_back_as_eval_reads_it() {
    let dir = tmp("ids");
    let scenes = scenes(&dir);
    let long = format!("\"{}\"", "x".repeat(300));
    let one = format!(
        r#"{{"episodes": [{}, {}, {}, {}, {}, {}]}}"#,
        episode("\"bell\\u0007\"", "0"),
        episode(&long, "0"),
        episode("\"twice\"", "0"),
        episode("\"twice\"", "0"),
        episode("7", "0"),
        episode("\"7\"", "0"),
    );
    // A second file with episode 0 of the same scan, as two splits' files would.
    let a = dir.join("a.json.gz");
    let b = dir.join("b.json.gz");
    std::fs::write(&a, gz(one.as_bytes())).unwrap();
    std::fs::write(&b, gz(format!(r#"{{"episodes": [{}]}}"#, episode("0", "0")).as_bytes())).unwrap();
    std::fs::write(dir.join("c.json.gz"), gz(format!(r#"{{"episodes": [{}]}}"#, episode("0", "0")).as_bytes()))
        .unwrap();
    let files = episode_files(&dir).unwrap().files;
    assert_eq!(files.len(), 3);
    let base = std::fs::canonicalize(&dir).unwrap();
    let topvnav_sim::habitat_episodes::HabitatSplit { split, left_out: skipped, renamed } =
        split_from_habitat(&files, &scenes, &base, "s", None, &SimConfig::default());
    assert!(skipped.is_empty(), "{skipped:?}");
    assert_eq!(split.episodes.len(), 8);
    let ids: Vec<&str> = split.episodes.iter().map(|e| e.id.as_str()).collect();
    assert_eq!(ids[0], "s/Home_0-bell?");
    assert!(
        ids[1].len() <= topvnav_sim::episode::MAX_EPISODE_ID_BYTES && ids[1].starts_with("s/Home_0-xxx"),
        "{}",
        ids[1]
    );
    assert_eq!(
        &ids[2..],
        ["s/Home_0-twice", "s/Home_0-twice~2", "s/Home_0-7", "s/Home_0-7~2", "s/Home_0-0", "s/Home_0-0~2"]
    );
    assert_eq!(renamed.len(), 5, "{renamed:?}");
    // What eval reads.
    let back = Split::from_json(&split.to_json(), "split.json").unwrap();
    assert_eq!(back.episodes.len(), 8);
}

#[test]
fn a_floor_id_that_climbs_out_of_the_scene_folder_reads_nothing_outside_it() {
    let dir = tmp("floor");
    let scenes = scenes(&dir);
    // A scene outside the folder that a path `scenes/Home_x/../../outside.json` would reach.
    std::fs::copy(scenes.join("Home_0.json"), dir.join("outside.json")).unwrap();
    let f = dir.join("e.json.gz");
    std::fs::write(&f, gz(format!(r#"{{"episodes": [{}]}}"#, episode("1", "\"x/../../outside\"")).as_bytes())).unwrap();
    let base = std::fs::canonicalize(&dir).unwrap();
    let topvnav_sim::habitat_episodes::HabitatSplit { split, left_out: skipped, renamed: _ } =
        split_from_habitat(&[f], &scenes, &base, "s", None, &SimConfig::default());
    assert!(split.episodes.is_empty());
    assert_eq!(skipped.len(), 1);
    assert!(skipped[0].1.starts_with("no readable scene Home_x_______outside.json"), "{skipped:?}");
}

#[test]
fn fifos_links_and_a_folder_linked_to_itself_are_passed_over_and_named() {
    let dir = tmp("walk");
    let content = dir.join("val/content");
    std::fs::create_dir_all(&content).unwrap();
    std::fs::write(content.join("Home.json.gz"), gz(format!(r#"{{"episodes": [{}]}}"#, episode("1", "0")).as_bytes()))
        .unwrap();
    std::os::unix::fs::symlink(dir.join("val"), content.join("again")).unwrap();
    std::os::unix::fs::symlink("/dev/zero", content.join("zero.json.gz")).unwrap();
    let fifo = content.join("fifo.json.gz");
    let has_fifo = std::process::Command::new("mkfifo").arg(&fifo).status().is_ok_and(|s| s.success());
    let w = episode_files(&dir).unwrap();
    assert_eq!(w.files, vec![content.join("Home.json.gz")], "read once, through no link");
    assert_eq!(w.passed_over.len(), 2 + usize::from(has_fifo), "{:?}", w.passed_over);
    // Named directly, a FIFO or a device is refused before a byte is read.
    if has_fifo {
        let e = read_episode_file(&fifo).unwrap_err();
        assert_eq!(e, format!("{} is a FIFO, not a regular file", fifo.display()));
    }
    let e = read_episode_file(&content.join("zero.json.gz")).unwrap_err();
    assert!(e.ends_with("is a character device, not a regular file"), "{e}");
}

#[test]
fn streams_that_inflate_past_the_cap_or_hold_a_million_episodes_are_refused_by_what_they_pass() {
    let dir = tmp("caps");
    // 1 MiB of spaces as one gzip member, 1,100 members over: 1.1 GiB from some 1 MB.
    let member = gz(&vec![b' '; 1 << 20]);
    let mut file = gz(b"{\"episodes\": [");
    for _ in 0..1100 {
        file.extend_from_slice(&member);
    }
    let p = dir.join("spaces.json.gz");
    std::fs::write(&p, &file).unwrap();
    let e = read_episode_file(&p).unwrap_err();
    let cap = topvnav_files::Kind::EpisodeFile.inflated_limit().unwrap();
    assert!(e.starts_with(&format!("{}: inflates to more than {cap} bytes", p.display())), "{e}");
    // One more empty episode than a file may hold.
    let n = topvnav_sim::habitat_episodes::MAX_EPISODES_PER_FILE + 1;
    let mut text = b"{\"episodes\": [".to_vec();
    for i in 0..n {
        text.extend(if i == 0 { &b"{}"[..] } else { &b",{}"[..] });
    }
    text.extend(b"]}");
    let p = dir.join("many.json.gz");
    std::fs::write(&p, gz(&text)).unwrap();
    let e = read_episode_file(&p).unwrap_err();
    assert!(e.contains(&format!("more than {} episodes in one file", n - 1)), "{e}");
    // Text after the document, and an empty list.
    let e = parse_episodes("{\"episodes\": []}]]garbage").unwrap_err();
    assert!(e.starts_with("trailing characters"), "{e}");
    assert_eq!(parse_episodes("{\"episodes\": []}").unwrap().len(), 0);
    // The rest of a content file is skipped unread, whatever it holds.
    let skipped = parse_episodes(&format!(
        r#"{{"goals_by_category": {{"a": [1, 2, {{"b": null}}]}}, "episodes": [{}]}}"#,
        episode("1", "0")
    ));
    assert_eq!(skipped.unwrap().len(), 1);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Any text in an episode's fields is an episode or a named problem, never a panic.
    #[test]
    fn any_episode_fields_give_an_episode_or_a_reason(
        id in prop_oneof![any::<i64>().prop_map(|i| i.to_string()), "\\PC{0,20}".prop_map(|s| serde_json::to_string(&s).unwrap()), Just("null".into()), Just("[1]".into())],
        position in proptest::collection::vec(prop_oneof![any::<f64>().prop_map(|v| if v.is_finite() { v.to_string() } else { "1e400".into() }), Just("\"x\"".to_string())], 0..5),
        floor in prop_oneof![Just("0".to_string()), Just("\"../a\"".to_string()), Just("{}".to_string()), "\\PC{0,10}".prop_map(|s| serde_json::to_string(&s).unwrap())],
        cut in any::<prop::sample::Index>(),
    ) {
        let e = format!(
            r#"{{"episodes": [{{"episode_id": {id}, "scene_id": "a/B.glb", "floor_id": {floor}, "start_position": [{}], "start_rotation": [0, 0, 0, 1], "object_category": "bed"}}]}}"#,
            position.join(", ")
        );
        let _ = parse_episodes(&e);
        let n = cut.index(e.len() + 1);
        if e.is_char_boundary(n) {
            let _ = parse_episodes(&e[..n]);
        }
    }

    /// Whatever the raw ids, the ids made are valid and distinct.
    #[test]
    fn ids_made_from_any_raw_ids_are_valid_and_distinct(raw in proptest::collection::vec("\\PC{0,300}|[\\x00-\\x1f]{1,4}", 1..40)) {
        let mut used = std::collections::HashSet::new();
        let made: Vec<String> = raw.iter().map(|r| unique_id(r, &mut used)).collect();
        for id in &made {
            prop_assert!(id_problem(id).is_none(), "{id:?}: {:?}", id_problem(id));
        }
        prop_assert_eq!(made.iter().collect::<std::collections::HashSet<_>>().len(), made.len());
    }
}

#[test]
fn an_unplayable_episode_is_left_out_with_its_reason_and_the_rule_in_force_decides_which() {
    // A toilet behind a wall that no door crosses: within 1 m of places on the start's side
    // (SemExp's rule counts them), out of their view (the paper's does not). A sofa on the
    // start's side.
    let dir = tmp("rule");
    let scenes = dir.join("scenes");
    std::fs::create_dir_all(&scenes).unwrap();
    let mut scene = closed_room(
        &[(0.0, 0.0), (10.0, 0.0), (10.0, 6.0), (0.0, 6.0)],
        vec![
            block(1, Category::Toilet, (4.7, 2.0), [0.8, 0.8, 0.8]),
            block(2, Category::Sofa, (1.0, 5.4), [1.6, 0.8, 0.8]),
        ],
    );
    scene.walls.push(topvnav_sim::scene::Wall { from: common::p(4.0, 0.0), to: common::p(4.0, 6.0), thickness: None });
    std::fs::write(scenes.join("Home_0.json"), scene.to_json()).unwrap();
    let one = |id: &str, category: &str| {
        format!(
            r#"{{"episode_id": "{id}", "scene_id": "Home.glb", "start_position": [2.0, 0.0, -2.0], "start_rotation": [0, 0, 0, 1], "object_category": "{category}"}}"#
        )
    };
    let f = dir.join("e.json.gz");
    std::fs::write(&f, gz(format!(r#"{{"episodes": [{}, {}]}}"#, one("t", "toilet"), one("s", "couch")).as_bytes()))
        .unwrap();
    let base = std::fs::canonicalize(&dir).unwrap();
    let run = |sim: SimConfig| split_from_habitat(std::slice::from_ref(&f), &scenes, &base, "s", None, &sim);
    let paper = run(SimConfig::default());
    assert_eq!(paper.split.episodes.iter().map(|e| e.id.as_str()).collect::<Vec<_>>(), ["s/Home_0-s"]);
    assert_eq!(paper.left_out.len(), 1);
    assert!(
        paper.left_out[0].0.ends_with("#t") && paper.left_out[0].1.starts_with("start: no path leads"),
        "{:?}",
        paper.left_out
    );
    let semexp = run(SimConfig { success: topvnav_sim::SuccessRule::semexp(), ..SimConfig::default() });
    assert_eq!(semexp.split.episodes.len(), 2, "{:?}", semexp.left_out);
}
