//! The camera: planar depth of known geometry, clamping, semantics, pitch.

mod common;
use common::*;
use topvnav_core::{CameraPose, Category, Pose};
use topvnav_sim::{render, SensorConfig, World};

fn camera(x: f64, y: f64, heading_deg: f64, pitch_deg: f64) -> CameraPose {
    CameraPose { pose: Pose::new(p(x, y), heading_deg.to_radians()), height: 0.88, pitch: pitch_deg.to_radians() }
}

/// A room whose east wall's inner face is at x = 7.0 (centre line 7.05, 0.1 m thick).
fn east_wall_room() -> World {
    World::new(closed_room(&[(0.0, 0.0), (7.05, 0.0), (7.05, 10.0), (0.0, 10.0)], vec![]))
}

#[test]
fn wall_two_metres_ahead_reads_two_metres() {
    let world = east_wall_room();
    let sensors = SensorConfig::default();
    let f = render(&world, &camera(5.0, 5.0, 0.0, 0.0), &sensors);
    // Planar depth of a wall square to the optical axis is 2.0 m at every pixel that sees it.
    for (u, v) in [(320, 240), (319, 239), (100, 240), (600, 200), (320, 100)] {
        let d = f.depth.get(u, v);
        assert!((d - 2.0).abs() < 1e-3, "pixel ({u},{v}) reads {d}");
        assert_eq!(f.semantic.get(u, v), 0);
    }
}

#[test]
fn oblique_wall_and_floor_follow_the_pinhole_model() {
    let world = east_wall_room();
    let sensors = SensorConfig::default();
    let k = sensors.intrinsics();
    // Facing 30° north of east: the ray of pixel column u meets x = 7 at planar depth
    // s = 2 / (cos 30° + a · sin 30°), with a = (u + 0.5 − 320) / f (the camera's right
    // vector points south-east, so its x component is sin 30°).
    let f = render(&world, &camera(5.0, 5.0, 30.0, 0.0), &sensors);
    for u in [40u32, 200, 320, 500, 630] {
        let (a, _) = k.ray(u, 240);
        let want = 2.0 / (30f64.to_radians().cos() + a * 30f64.to_radians().sin());
        let got = f64::from(f.depth.get(u, 240));
        assert!((got - want).abs() < 1e-3, "column {u}: {got} vs {want}");
    }
    // Floor pixels: planar depth h / b for a level camera, b = (v + 0.5 − 240) / f.
    let f = render(&world, &camera(5.0, 5.0, 180.0, 0.0), &sensors);
    for v in [400u32, 440, 479] {
        let (_, b) = k.ray(320, v);
        let want = 0.88 / b;
        let got = f64::from(f.depth.get(320, v));
        assert!((got - want).abs() < 1e-3, "row {v}: {got} vs {want}");
    }
}

#[test]
fn depth_is_clamped_to_the_sensor_range() {
    let world = east_wall_room();
    let sensors = SensorConfig::default();
    // The west wall is 6.95 m away: beyond 5 m, it reads 5.0.
    let far = render(&world, &camera(7.0 - 0.2, 5.0, 180.0, 0.0), &sensors);
    assert_eq!(far.depth.get(320, 240), 5.0);
    // The east wall 0.2 m ahead reads the 0.5 m minimum.
    let near = render(&world, &camera(6.8, 5.0, 0.0, 0.0), &sensors);
    assert_eq!(near.depth.get(320, 240), 0.5);
}

#[test]
fn objects_appear_in_the_semantic_image_with_their_category() {
    let scene = closed_room(
        &[(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)],
        vec![block(7, Category::Bed, (6.5, 5.0), [1.0, 1.0, 0.5])],
    );
    let world = World::new(scene);
    let sensors = SensorConfig::default();
    let f = render(&world, &camera(3.0, 5.0, 0.0, 0.0), &sensors);
    // The bed's near face (x = 6.0) is 3 m ahead; its top at 0.5 m is below the eye, so
    // the pixel row looking 0.1 m down at 3 m (b = 0.1/3) hits the face at depth 3.0.
    let v = (240.0 + 0.38 / 3.0 * sensors.intrinsics().focal()) as u32;
    assert_eq!(f.semantic.get(320, v), 7);
    assert!((f.depth.get(320, v) - 3.0).abs() < 1e-3, "{}", f.depth.get(320, v));
    assert_eq!(f.semantic.category_of(7), Some(Category::Bed));
    assert!(f.semantic.pixel_count(7) > 500);
    // Looking away from it, it is gone.
    let away = render(&world, &camera(3.0, 5.0, 180.0, 0.0), &sensors);
    assert_eq!(away.semantic.pixel_count(7), 0);
    assert!(away.semantic.categories.is_empty());
}

#[test]
fn tilted_camera_agrees_with_unprojection() {
    // Looking 30° down at the floor: every floor pixel unprojects to z = 0.
    let world = east_wall_room();
    let sensors = SensorConfig::default();
    let cam = camera(3.0, 5.0, 90.0, -30.0);
    let f = render(&world, &cam, &sensors);
    let k = sensors.intrinsics();
    let mut checked = 0;
    for v in (250..480).step_by(23) {
        for u in (0..640).step_by(71) {
            let d = f64::from(f.depth.get(u, v));
            if d > 0.5 && d < 5.0 {
                let q = cam.unproject(&k, u, v, d);
                if q[1] < 9.9 {
                    assert!(q[2].abs() < 1e-3, "pixel ({u},{v}) unprojects to z = {}", q[2]);
                    checked += 1;
                }
            }
        }
    }
    assert!(checked > 50);
    // The level and the tilted code paths agree where they overlap (pitch 0 through the
    // tilted path is not reachable, so compare a tiny pitch with the level render).
    let level = render(&world, &camera(3.0, 5.0, 20.0, 0.0), &sensors);
    let almost = render(&world, &camera(3.0, 5.0, 20.0, 1e-6), &sensors);
    let differing =
        level.depth.data.iter().zip(almost.depth.data.iter()).filter(|(a, b)| (*a - *b).abs() > 1e-3).count();
    assert!(differing < 10, "{differing} pixels differ");
}

#[test]
fn without_colour_depth_and_semantics_are_the_same_bits_and_no_colour_is_drawn() {
    // A val house, looking around from its first episode's start: walls, furniture, floor,
    // windows and doorways all in view over eight headings, level and tilted.
    let split = topvnav_sim::Split::generate(&topvnav_sim::episode::BUILTIN_SPLITS[0]);
    let ep = &split.episodes[0];
    let world = World::new(ep.scene.load(std::path::Path::new(".")).unwrap());
    let with = SensorConfig::default();
    let without = SensorConfig { colour: false, ..with };
    for k in 0..8 {
        for pitch in [0.0, -30.0] {
            let mut cam = camera(ep.start.position.x, ep.start.position.y, 45.0 * f64::from(k), pitch);
            cam.pose.heading += ep.start.heading;
            let (a, b) = (render(&world, &cam, &with), render(&world, &cam, &without));
            assert_eq!(a.depth, b.depth, "heading {k}, pitch {pitch}");
            assert_eq!(a.semantic, b.semantic, "heading {k}, pitch {pitch}");
            assert_eq!((a.rgb.width, a.rgb.height, a.rgb.data.len()), (640, 480, 640 * 480 * 3));
            assert_eq!((b.rgb.width, b.rgb.height, b.rgb.data.len()), (0, 0, 0));
        }
    }
    // It is not a setting: a configuration file neither shows nor takes it.
    let text = serde_json::to_string(&without).unwrap();
    assert!(!text.contains("colour"), "{text}");
    let read: SensorConfig = serde_json::from_str(r#"{"width": 320}"#).unwrap();
    assert!(read.colour, "read from a file, colour stays on");
    assert!(serde_json::from_str::<SensorConfig>(r#"{"colour": false}"#).is_err(), "not a key a file may set");
}
