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
    assert_eq!(e.field, "(file)");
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
fn a_door_overhanging_its_wall_by_less_than_half_its_thickness_is_clipped_with_a_warning() {
    // The east wall x = 6 runs y 0–3 and is 0.1 m thick. Its door moved to y = 0.42, 0.9 m
    // wide, spans y −0.03 to 0.87: 0.03 m past the wall's end, less than half of 0.1 m.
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
    // 0.08 m over (more than half the thickness) is no rounding: rejected, naming the door.
    let (field, msg) = scene_error(&moved(0.37));
    assert_eq!(field, "doors[0].center");
    assert!(msg.contains("no wall"), "{msg}");
}
