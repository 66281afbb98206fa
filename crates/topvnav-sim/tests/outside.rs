//! The outside of a house is not floor (issue 16): beyond a window or an open outer
//! doorway the camera sees nothing in range, and the map marks no free cell there.

use std::path::Path;
use topvnav_core::perception::map::{MapConfig, TopViewMap};
use topvnav_core::{Pose, WorldPoint};
use topvnav_sim::dynamics::{AgentState, BodyConfig};
use topvnav_sim::env::observe;
use topvnav_sim::render::EXTERIOR;
use topvnav_sim::{House, Scene, SensorConfig};

fn house() -> House {
    let scene = Scene::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/windows.json")).unwrap();
    House::new(scene, &BodyConfig::default())
}

fn inside(p: [f64; 3]) -> bool {
    (-0.06..=5.06).contains(&p[0]) && (-0.06..=4.06).contains(&p[1])
}

#[test]
fn a_window_shows_the_outside_as_no_return_and_walls_below_and_above_it() {
    let h = house();
    assert_eq!(h.world.scene.windows.len(), 2);
    let sensors = SensorConfig::default();
    // 1.5 m from the east window, facing it.
    let state = AgentState { pose: Pose::new(WorldPoint::new(3.5, 2.0), 0.0), pitch: 0.0 };
    let obs = observe(&h.world, &sensors, &state);
    let (w, ht) = (obs.depth.width, obs.depth.height);
    let u = w / 2;
    let mut void_rows = 0;
    for v in 0..ht {
        let d = obs.depth.get(u, v);
        let i = (v * w + u) as usize;
        if d >= sensors.max_depth {
            // Nothing in range: the outside, painted the exterior colour, no instance.
            assert_eq!(&obs.rgb.data[i * 3..i * 3 + 3], &EXTERIOR, "row {v}");
            void_rows += 1;
        } else {
            // Every return lies inside the house: floor, the sill wall, the lintel, ceiling.
            let p = obs.camera.unproject(&obs.intrinsics, u, v, f64::from(d));
            assert!(inside(p), "row {v} sees {p:?}");
        }
    }
    // The opening spans 0.9–2.1 m between the wall's faces at 1.45 and 1.55 m; the camera
    // is at 0.88 m, focal length f = 320 / tan(39.5°) ≈ 388.2 px. The top (1.22 m above the
    // camera at 1.45 m: 327 px above the centre) is beyond the image's top row; the sill's
    // outer edge, 0.02 m above the camera at 1.55 m, is f · 0.02 / 1.55 ≈ 5 px above the
    // centre row. So rows 0 to about 235 look out.
    let k = obs.intrinsics;
    let f = k.focal();
    let top = (f64::from(ht) / 2.0 - f * (2.1 - 0.88) / 1.45).max(0.0);
    let bottom = f64::from(ht) / 2.0 - f * (0.9 - 0.88) / 1.55;
    let expected = (bottom - top).round() as i32;
    assert!((void_rows - expected).abs() <= 3, "{void_rows} rows look out, expected {expected}");
}

#[test]
fn the_map_marks_no_free_cell_outside_the_house() {
    let h = house();
    let sensors = SensorConfig::default();
    let mut map = TopViewMap::new(MapConfig::default(), WorldPoint::new(2.5, 2.0));
    // A full turn in the middle, then at the open doorway and facing each window.
    let mut poses = Vec::new();
    for k in 0..12 {
        poses.push(Pose::new(WorldPoint::new(2.5, 2.0), k as f64 * std::f64::consts::PI / 6.0));
    }
    poses.push(Pose::new(WorldPoint::new(2.5, 3.6), std::f64::consts::FRAC_PI_2));
    poses.push(Pose::new(WorldPoint::new(4.2, 2.0), 0.0));
    poses.push(Pose::new(WorldPoint::new(1.5, 0.6), -std::f64::consts::FRAC_PI_2));
    for pose in poses {
        let obs = observe(&h.world, &sensors, &AgentState { pose, pitch: 0.0 });
        map.integrate(&obs);
    }
    let g = map.geometry;
    let mut free_inside = 0;
    for i in 0..g.size as usize * g.size as usize {
        let c = g.cell_at(i);
        if map.is_free(c) {
            let p = g.center(c);
            assert!(inside([p.x, p.y, 0.0]), "free cell outside the house at {p:?}");
            free_inside += 1;
        }
    }
    // Most of the 5 × 4 m floor (8,000 cells of 5 cm, less the sofa) is seen free.
    assert!(free_inside > 4000, "{free_inside} free cells");
}

#[test]
fn the_agent_cannot_pass_a_window_or_leave_by_the_outer_doorway() {
    let h = house();
    // The window's sill and the doorway onto nothing: no navigable cell outside.
    for p in [WorldPoint::new(5.3, 2.0), WorldPoint::new(2.5, 4.3), WorldPoint::new(1.5, -0.3)] {
        assert!(h.world.room_index_at(p).is_none());
        assert!(!h.grid.is_navigable_at(p), "{p:?} is navigable");
    }
    // The sill is a wall to the body: the agent (radius 0.18 m) cannot stand 0.1 m from
    // it, but can 0.5 m from it.
    assert!(!h.grid.is_navigable_at(WorldPoint::new(4.85, 2.0)));
    assert!(h.grid.is_navigable_at(WorldPoint::new(4.5, 2.0)));
}

#[test]
fn a_bad_window_is_refused_naming_the_file_and_the_field() {
    let text =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/windows.json")).unwrap();
    let good = r#"{ "center": [5, 2], "width": 1.6, "sill": 0.9, "top": 2.1 }"#;
    assert!(text.contains(good));
    for (bad, field, says) in [
        (r#"{ "center": [5, 2], "width": 1.6, "sill": 2.1, "top": 0.9 }"#, "windows[0].top", "not above its sill"),
        (r#"{ "center": [4, 2], "width": 1.6 }"#, "windows[0].center", "lies in no wall"),
        (r#"{ "center": [5, 2], "width": 1.6, "top": 3.0 }"#, "windows[0].top", "taller than the walls"),
        (r#"{ "center": [5, 2], "width": 1.6, "sill": -0.5 }"#, "windows[0].sill", "below the floor"),
        (r#"{ "center": [5, 2], "width": 1.6, "sil": 0.9 }"#, "windows[0]", "unknown field `sil`"),
    ] {
        let e = Scene::from_json(&text.replace(good, bad), "w.json").unwrap_err().to_string();
        assert!(e.starts_with("w.json: "), "{e}");
        assert!(e.contains(field) && e.contains(says), "{bad}: {e}");
    }
}
