//! Scene and split files: the example loads; malformed files get an error naming the
//! file and the field, never a panic.

use proptest::prelude::*;
use std::path::Path;
use topvnav_sim::{render, Scene, SensorConfig, Split, World};

fn example() -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/house.json")).unwrap()
}

/// Parses `text` as a scene and returns the error's field and message.
fn scene_error(text: &str) -> (String, String) {
    let e = Scene::from_json(text, "bad.json").expect_err("should be rejected");
    assert_eq!(e.file, "bad.json");
    assert!(e.to_string().starts_with("bad.json: "), "{e}");
    (e.field, e.message)
}

fn edited(f: impl FnOnce(&mut serde_json::Value)) -> String {
    let mut v: serde_json::Value = serde_json::from_str(&example()).unwrap();
    f(&mut v);
    v.to_string()
}

#[test]
fn the_example_house_loads_and_renders_its_l_shaped_room() {
    let scene = Scene::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/house.json")).unwrap();
    assert_eq!(scene.rooms[0].polygon.len(), 6);
    let world = World::new(scene);
    // Standing in the L's south-west arm looking north up its west arm: the plant at
    // (0.4, 5.6) is visible, the bedroom's west wall (x = 3) bounds the view on the right.
    let cam = topvnav_core::CameraPose {
        pose: topvnav_core::Pose::new(topvnav_core::WorldPoint::new(1.0, 1.6), 100f64.to_radians()),
        height: 0.88,
        pitch: 0.0,
    };
    let f = render(&world, &cam, &SensorConfig::default());
    assert!(f.semantic.pixel_count(3) > 200, "plant pixels: {}", f.semantic.pixel_count(3));
    assert!(f.semantic.pixel_count(4) > 200, "chair pixels: {}", f.semantic.pixel_count(4));
}

#[test]
fn unknown_category_names_the_field() {
    let (field, msg) = scene_error(&edited(|v| v["objects"][2]["category"] = "sofabed".into()));
    assert_eq!(field, "objects[2].category");
    assert!(msg.contains("sofabed"), "{msg}");
}

#[test]
fn self_intersecting_room_names_the_polygon() {
    let (field, msg) = scene_error(&edited(|v| {
        v["rooms"][1]["polygon"] = serde_json::json!([[3, 3], [6, 6], [6, 3], [3, 6]]);
    }));
    assert_eq!(field, "rooms[1].polygon");
    assert!(msg.contains("self-intersecting"), "{msg}");
}

#[test]
fn object_outside_every_room_is_rejected() {
    let (field, msg) = scene_error(&edited(|v| v["objects"][0]["boxes"][1]["center"] = serde_json::json!([20, 1])));
    assert_eq!(field, "objects[0].boxes[1].center");
    assert!(msg.contains("outside every room"), "{msg}");
}

#[test]
fn door_in_no_wall_is_rejected() {
    let (field, msg) = scene_error(&edited(|v| v["doors"][1]["center"] = serde_json::json!([4.5, 2.5])));
    assert_eq!(field, "doors[1].center");
    assert!(msg.contains("no wall"), "{msg}");
    // A door wider than its wall is in no wall either.
    let (field, _) = scene_error(&edited(|v| v["doors"][0]["width"] = serde_json::json!(3.5)));
    assert_eq!(field, "doors[0].center");
}

#[test]
fn a_door_across_two_collinear_wall_pieces_opens_where_the_file_says() {
    // The living room's east wall (x = 6, y 0–3) drawn as two pieces meeting at y = 1.5,
    // the middle of its 0.9 m door (y 1.05–1.95), and, in another file, as pieces that
    // overlap by 0.2 m: both load and look, through the doorway, exactly like the one-piece
    // wall.
    let split = |pieces: [[f64; 4]; 2]| {
        edited(|v| {
            let walls = v["walls"].as_array_mut().unwrap();
            walls.retain(|w| w["from"] != serde_json::json!([6, 0]) || w["to"] != serde_json::json!([6, 3]));
            for [x0, y0, x1, y1] in pieces {
                walls.push(serde_json::json!({ "from": [x0, y0], "to": [x1, y1] }));
            }
        })
    };
    let cam = topvnav_core::CameraPose {
        pose: topvnav_core::Pose::new(topvnav_core::WorldPoint::new(4.0, 1.5), 0.0),
        height: 0.88,
        pitch: 0.0,
    };
    let depth = |text: &str| {
        let world = World::new(Scene::from_json(text, "house.json").unwrap());
        render(&world, &cam, &SensorConfig::default()).depth.data
    };
    let whole = depth(&example());
    // Through the doorway the camera sees the bathroom, 4.5 m to its far wall: far beyond the
    // wall at x = 6, 2 m away.
    let k = SensorConfig::default().intrinsics();
    let centre = whole[(k.height / 2 * k.width + k.width / 2) as usize];
    assert!(centre > 4.0, "{centre}");
    for pieces in [[[6.0, 0.0, 6.0, 1.5], [6.0, 1.5, 6.0, 3.0]], [[6.0, 3.0, 6.0, 1.4], [6.0, 0.0, 6.0, 1.6]]] {
        let text = split(pieces);
        let scene = Scene::from_json(&text, "house.json").unwrap();
        assert_eq!(scene.walls.len(), 9, "the two pieces became one wall: {pieces:?} {:?}", scene.walls);
        assert_eq!(depth(&text), whole, "{pieces:?}");
    }
    // Pieces with a gap under the door still leave it in no wall: rejected, naming the door.
    let (field, msg) = scene_error(&split([[6.0, 0.0, 6.0, 1.2], [6.0, 1.8, 6.0, 3.0]]));
    assert_eq!(field, "doors[0].center");
    assert!(msg.contains("no wall"), "{msg}");
}

#[test]
fn non_finite_and_non_positive_numbers_are_rejected() {
    // JSON has no NaN; an overflowing literal is the way a non-finite number arrives.
    let text = example().replacen("\"wall_height\": 2.6", "\"wall_height\": 1e999", 1);
    let (field, _) = scene_error(&text);
    assert_eq!(field, "wall_height");
    let (field, msg) = scene_error(&edited(|v| v["objects"][3]["boxes"][0]["size"][2] = serde_json::json!(-0.4)));
    assert_eq!(field, "objects[3].boxes[0].size[2]");
    assert!(msg.contains("positive"), "{msg}");
    let (field, _) = scene_error(&edited(|v| v["walls"][2]["thickness"] = serde_json::json!(0)));
    assert_eq!(field, "walls[2].thickness");
}

#[test]
fn structural_mistakes_name_their_place() {
    assert_eq!(scene_error(&edited(|v| v["objects"][1]["id"] = 1.into())).0, "objects[1].id");
    assert_eq!(scene_error(&edited(|v| v["rooms"][0]["type"] = "garage".into())).0, "rooms[0].type");
    assert_eq!(scene_error(&edited(|v| v["rooms"][0]["colour"] = "red".into())).0, "rooms[0].colour");
    assert_eq!(scene_error(&edited(|v| v["format"] = "other/2".into())).0, "format");
    let (field, _) = scene_error("{\"name\": \"x\", \"rooms\": [}");
    assert!(!field.is_empty());
}

#[test]
fn malformed_split_files_name_the_field() {
    let dir = std::env::temp_dir().join(format!("topvnav-split-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let good = Split::named_or_file("val-mini").unwrap();
    let write = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    // A good file round-trips.
    let p = write("good.json", &good.to_json());
    assert_eq!(Split::load(&p).unwrap(), good);
    let mut v: serde_json::Value = serde_json::from_str(&good.to_json()).unwrap();
    v["episodes"][4]["goal"] = "unicorn".into();
    let e = Split::load(&write("goal.json", &v.to_string())).unwrap_err();
    assert_eq!(e.field, "episodes[4].goal");
    assert!(e.to_string().contains("goal.json"), "{e}");
    let mut v: serde_json::Value = serde_json::from_str(&good.to_json()).unwrap();
    v["episodes"][2]["id"] = v["episodes"][1]["id"].clone();
    assert_eq!(Split::load(&write("dup.json", &v.to_string())).unwrap_err().field, "episodes[2].id");
    let mut v: serde_json::Value = serde_json::from_str(&good.to_json()).unwrap();
    v["episodes"][0]["start"]["heading"] = "north".into();
    assert_eq!(Split::load(&write("heading.json", &v.to_string())).unwrap_err().field, "episodes[0].start.heading");
    let e = Split::load(&dir.join("missing.json")).unwrap_err();
    assert_eq!(e.field, "");
    assert!(e.to_string().starts_with("cannot read ") && e.to_string().matches("missing.json").count() == 1, "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Truncating or corrupting a valid scene file at any byte gives an error or a valid
    /// scene, never a panic.
    #[test]
    fn corrupted_scene_files_never_panic(cut in 0usize..3000, byte in 0u8..128) {
        let mut text = example().into_bytes();
        let i = cut % text.len();
        text[i] = byte;
        let text = String::from_utf8_lossy(&text[..(cut % (text.len() + 1)).max(i + 1)]).into_owned();
        if let Ok(s) = Scene::from_json(&text, "fuzz.json") {
            World::new(s);
        }
    }
}

#[test]
fn a_door_overhanging_its_wall_by_up_to_its_thickness_is_clipped_with_a_warning() {
    // The east wall x = 6 runs y 0–3 and is 0.1 m thick. Its door moved to y = 0.42, 0.9 m
    // wide, spans y −0.03 to 0.87: 0.03 m past the wall's end.
    let moved = |y: f64| edited(|v| v["doors"][0]["center"] = serde_json::json!([6.0, y]));
    let mut notes = Vec::new();
    let scene = Scene::from_json_noting(&moved(0.42), "house.json", &mut notes).unwrap();
    let d = &scene.doors[0];
    assert!((d.width - 0.87).abs() < 1e-9, "clipped to the wall: {}", d.width);
    assert!((d.center.x - 6.0).abs() < 1e-9 && (d.center.y - 0.435).abs() < 1e-9, "{:?}", d.center);
    assert_eq!(notes.len(), 1, "{notes:?}");
    assert!(notes[0].starts_with("doors[0] overhangs its wall by 0.030 m; clipped to 0.870 m wide"), "{}", notes[0]);
    // A door fully on its wall is not touched, and says nothing.
    let mut quiet = Vec::new();
    let scene = Scene::from_json_noting(&example(), "house.json", &mut quiet).unwrap();
    assert!(quiet.is_empty() && (scene.doors[0].width - 0.9).abs() < 1e-12);
    // 0.08 m over (a door drawn to the outer face of a thicker wall): clipped too.
    let mut notes = Vec::new();
    let scene = Scene::from_json_noting(&moved(0.37), "house.json", &mut notes).unwrap();
    assert!((scene.doors[0].width - 0.82).abs() < 1e-9, "{}", scene.doors[0].width);
    assert!(notes[0].starts_with("doors[0] overhangs its wall by 0.080 m; clipped to 0.820 m wide"), "{notes:?}");
    // 0.12 m over, more than the wall is thick, is no rounding: rejected, naming the door.
    let (field, msg) = scene_error(&moved(0.33));
    assert_eq!(field, "doors[0].center");
    assert!(msg.contains("no wall"), "{msg}");
}

/// A scene's prisms as a sorted list of (corners, bottom, top) rounded to 0.1 mm, corners
/// sorted: what is solid, whatever the order or direction walls were listed in.
fn prisms(scene: Scene) -> Vec<String> {
    let world = World::new(scene);
    let mut out: Vec<String> = world
        .prisms
        .iter()
        .map(|p| {
            let mut c: Vec<(i64, i64)> =
                p.rect.corners().iter().map(|q| ((q.x * 1e4).round() as i64, (q.y * 1e4).round() as i64)).collect();
            c.sort_unstable();
            format!("{c:?} {:.4} {:.4}", p.z0, p.z1)
        })
        .collect();
    out.sort();
    out
}

/// `text` with its walls listed in the order `order` (a permutation of their indices).
fn reordered(text: &str, order: &[usize]) -> String {
    let mut v: serde_json::Value = serde_json::from_str(text).unwrap();
    let walls = v["walls"].as_array().unwrap().clone();
    v["walls"] = serde_json::Value::Array(order.iter().map(|&i| walls[i].clone()).collect());
    v.to_string()
}

#[test]
fn a_door_across_pieces_joins_them_whatever_else_lies_near_or_the_walls_order() {
    // A short wall metres away whose line (x = 6.55) passes 2.5 cm from the door's centre,
    // listed first: it must not keep the two real pieces from joining.
    let probe = r#"{"format":"topvnav-scene/1","name":"probe","rooms":[{"type":"bedroom","polygon":[[5,0],[8,0],[8,3],[5,3]]}],
        "walls":[{"from":[6.55,2.5],"to":[6.55,2.9]},{"from":[5.325,0.85],"to":[6.425,0.85]},{"from":[6.425,0.85],"to":[7.775,0.85]}],
        "doors":[{"center":[6.575,0.85],"width":1.75}]}"#;
    let want = prisms(Scene::from_json(probe, "probe.json").unwrap());
    for order in [[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]] {
        let scene = Scene::from_json(&reordered(probe, &order), "probe.json").unwrap();
        assert_eq!(scene.walls.len(), 2, "{order:?}: {:?}", scene.walls);
        assert_eq!(prisms(scene), want, "{order:?}");
    }
    // The joined wall: x 5.325–7.775 on y = 0.85, cut by the door (5.7–7.45): two pieces of
    // 0.375 and 0.325 m, plus the lintel above the door, plus the short wall.
    assert_eq!(want.len(), 4, "{want:?}");
    // A parallel piece 3 cm off the line, also near the door's centre, is no part of it.
    let offset = probe.replace(r#"{"from":[6.55,2.5],"to":[6.55,2.9]}"#, r#"{"from":[6.0,0.88],"to":[7.0,0.88]}"#);
    for order in [[0, 1, 2], [2, 1, 0], [1, 0, 2]] {
        let scene = Scene::from_json(&reordered(&offset, &order), "probe.json").unwrap();
        assert_eq!(scene.walls.len(), 2, "{order:?}: the two pieces joined, the offset one kept: {:?}", scene.walls);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, .. ProptestConfig::default() })]
    /// Every example scene, and generated houses, give the same solid prisms whatever the
    /// order of their walls.
    #[test]
    fn the_walls_order_never_changes_what_is_solid(seed in 0u64..1_000_000, shuffle in any::<u64>()) {
        let examples = ["house.json", "windows.json"].map(|f| {
            std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples").join(f)).unwrap()
        });
        let generated = topvnav_sim::procgen::generate_house(seed).to_json();
        for text in examples.iter().chain([&generated]) {
            let n = serde_json::from_str::<serde_json::Value>(text).unwrap()["walls"].as_array().unwrap().len();
            let mut order: Vec<usize> = (0..n).collect();
            let mut rng = topvnav_core::rng::Rng::new(shuffle);
            rng.shuffle(&mut order);
            let a = prisms(Scene::from_json(text, "a.json").unwrap());
            let b = prisms(Scene::from_json(&reordered(text, &order), "b.json").unwrap());
            prop_assert_eq!(a, b);
        }
    }
}

#[test]
fn an_unnamed_obstacle_blocks_and_is_seen_but_is_no_object() {
    use topvnav_core::{CameraPose, Pose, WorldPoint};
    // The example house with a 1 × 1 × 0.8 m obstacle east of a camera at (1, 1.6) facing
    // east: its west face at x = 2.3.
    let text = edited(|v| {
        v["obstacles"] = serde_json::json!([{ "center": [2.8, 1.6], "size": [1.0, 1.0, 0.8] }]);
    });
    let scene = Scene::from_json(&text, "obstacle.json").unwrap();
    assert_eq!(scene.obstacles.len(), 1);
    // It round-trips, and one outside every room is named by its field.
    assert_eq!(Scene::from_json(&scene.to_json(), "again.json").unwrap(), scene);
    let (field, msg) = scene_error(&edited(|v| {
        v["obstacles"] = serde_json::json!([{ "center": [90.0, 1.6], "size": [1.0, 1.0, 0.8] }]);
    }));
    assert_eq!(field, "obstacles[0].center");
    assert!(msg.contains("outside every room"), "{msg}");
    let world = World::new(scene);
    let grid = topvnav_sim::NavGrid::build(&world, 0.18, 0.88, 0.05);
    assert!(!grid.is_navigable_at(WorldPoint::new(2.8, 1.6)), "the body cannot stand in it");
    let cam = CameraPose { pose: Pose::new(WorldPoint::new(1.0, 1.6), 0.0), height: 0.88, pitch: -30f64.to_radians() };
    let f = render(&world, &cam, &SensorConfig::default());
    // Looking down 30°, the image centre's ray meets the obstacle's west face 1.3 m ahead,
    // 0.13 m above the floor (0.88 − 1.3·tan 30°; the floor would be 1.52 m ahead): its depth,
    // along the optical axis, is 1.3 / cos 30° = 1.50 m.
    let (w, h) = (f.depth.width as usize, f.depth.height as usize);
    let d = f.depth.data[(h / 2) * w + w / 2];
    assert!((f64::from(d) - 1.3 / 30f64.to_radians().cos()).abs() < 0.03, "depth {d}");
    // Seen, but no instance: the semantic image has 0 there.
    assert_eq!(f.semantic.ids[(h / 2) * w + w / 2], 0);
}
