//! Splits from habitat ObjectNav episode files: both quaternion orders, the simulator's
//! geodesics, and every episode left out with its reason.

mod common;

use common::{block, closed_room};
use std::io::Write;
use topvnav_core::Category;
use topvnav_sim::habitat_episodes::split_from_habitat;

fn gz(text: &str) -> Vec<u8> {
    let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    e.write_all(text.as_bytes()).unwrap();
    e.finish().unwrap()
}

#[test]
fn episode_files_in_either_quaternion_order_give_the_same_starts_and_name_what_they_leave_out() {
    let dir = std::env::temp_dir().join(format!("topvnav-habitat-episodes-{}", std::process::id()));
    let scenes = dir.join("scenes");
    std::fs::create_dir_all(&scenes).unwrap();
    // An 8 × 6 m room (ours: x 0–8, y 0–6) with a toilet at (7, 3).
    let scene = closed_room(
        &[(0.0, 0.0), (8.0, 0.0), (8.0, 6.0), (0.0, 6.0)],
        vec![
            block(1, Category::Toilet, (7.0, 3.0), [0.4, 0.6, 0.8]),
            block(2, Category::Sofa, (2.0, 5.5), [1.8, 0.8, 0.8]),
        ],
    );
    std::fs::write(scenes.join("Home_0.json"), scene.to_json()).unwrap();
    // Start at ours (2, 3) = Habitat (2, y, −3), yaw 20° about +y (our heading 110°).
    let (s, c) = (10f64.to_radians().sin(), 10f64.to_radians().cos());
    let episode = |id: &str, rot: [f64; 4], category: &str, pos: [f64; 3]| {
        format!(
            r#"{{"episode_id": "{id}", "scene_id": "gibson_semantic//Home.glb", "floor_id": 0, "start_position": {pos:?}, "start_rotation": {rot:?}, "object_category": "{category}", "info": {{"geodesic_distance": 99.0}}}}"#
        )
    };
    let xyzw = format!(
        r#"{{"episodes": [{}, {}, {}]}}"#,
        episode("a", [0.0, s, 0.0, c], "toilet", [2.0, 0.1, -3.0]),
        episode("b", [0.0, s, 0.0, c], "couch", [2.0, 0.1, -3.0]),
        episode("c", [0.0, s, 0.0, c], "book", [2.0, 0.1, -3.0]),
    );
    let wxyz = format!(
        r#"{{"episodes": [{}, {}]}}"#,
        episode("a", [c, 0.0, s, 0.0], "toilet", [2.0, 0.1, -3.0]),
        episode("d", [c, 0.0, s, 0.0], "toilet", [20.0, 0.1, -3.0]),
    );
    let tilted = format!(r#"{{"episodes": [{}]}}"#, episode("e", [0.2, 0.1, 0.0, 0.97], "toilet", [2.0, 0.1, -3.0]));
    let files: Vec<_> = [("xyzw.json.gz", xyzw), ("wxyz.json.gz", wxyz), ("tilted.json.gz", tilted)]
        .into_iter()
        .map(|(n, t)| {
            let path = dir.join(n);
            std::fs::write(&path, gz(&t)).unwrap();
            path
        })
        .collect();
    let base = std::fs::canonicalize(&dir).unwrap();
    let topvnav_sim::habitat_episodes::HabitatSplit { split, left_out: skipped, renamed } =
        split_from_habitat(&files, &scenes, &base, "homes", None, &topvnav_sim::SimConfig::default());
    let ids: Vec<&str> = split.episodes.iter().map(|e| e.id.as_str()).collect();
    // Episode `a` of both files: the second made unique, and said.
    assert_eq!(ids, ["homes/Home_0-a", "homes/Home_0-b", "homes/Home_0-a~2"]);
    assert_eq!(renamed.len(), 1, "{renamed:?}");
    assert!(renamed[0].0.ends_with("wxyz.json.gz #a") && renamed[0].1 == "homes/Home_0-a~2", "{renamed:?}");
    let (a, b) = (&split.episodes[0], &split.episodes[2]);
    assert_eq!(a.start, b.start, "the same start in either order");
    assert!((a.start.heading - 110f64.to_radians()).abs() < 1e-9, "{}", a.start.heading.to_degrees());
    assert!((a.start.position.x - 2.0).abs() < 1e-9 && (a.start.position.y - 3.0).abs() < 1e-9);
    // The couch is our sofa. Geodesics are the simulator's, not the file's 99 m: from (2, 3)
    // to within 1 m of the toilet's west face at x = 6.8, about 3.8 m.
    assert_eq!(split.episodes[1].goal, Category::Sofa);
    assert!((a.geodesic_distance - 3.8).abs() < 0.15, "{}", a.geodesic_distance);
    assert_eq!(a.scene, topvnav_sim::SceneRef::File("scenes/Home_0.json".into()));
    // What was left out, and why.
    let why = |id: &str| skipped.iter().find(|(at, _)| at.ends_with(&format!("#{id}"))).map(|(_, w)| w.as_str());
    assert!(why("c").is_some_and(|w| w.contains("\"book\" has no name of ours")), "{skipped:?}");
    assert!(why("d").is_some_and(|w| w.contains("not navigable")), "{skipped:?}");
    assert!(why("e").is_some_and(|w| w.contains("neither")), "{skipped:?}");
    assert_eq!(skipped.len(), 3, "{skipped:?}");
}
