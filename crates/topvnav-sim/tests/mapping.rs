//! Top-view mapping on the simulator's frames: the map, detector, frontiers, key areas and
//! AVPG fed by a walk in the example house (the hand-computed cases are core's
//! `tests/mapping.rs`).

use topvnav_core::perception::detection::{Detector, GroundTruthDetector};
use topvnav_core::perception::frontier::frontiers;
use topvnav_core::perception::map::{MapConfig, TopViewMap};
use topvnav_core::perception::objects::{ObjectConfig, ObjectMap};
use topvnav_core::perception::Snapshot;
use topvnav_core::prompting::avpg::{self, AvpgOptions};
use topvnav_core::prompting::key_area::{markers_of, KeyAreaConfig};
use topvnav_core::{Action, Category, Pose, WorldPoint};
use topvnav_sim::dynamics::AgentState;
use topvnav_sim::env::observe;
use topvnav_sim::{SensorConfig, World};

#[test]
fn the_simulator_feeds_the_map_detector_frontiers_and_markers() {
    // The example house: stand in the living room and look around.
    let scene =
        topvnav_sim::Scene::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/house.json"))
            .unwrap();
    let world = World::new(scene);
    let sensors = SensorConfig::default();
    let start = WorldPoint::new(1.5, 1.8);
    let mut map = TopViewMap::new(MapConfig::default(), start);
    let mut objects = ObjectMap::default();
    let mut det = GroundTruthDetector::default();
    let cfg = topvnav_sim::BodyConfig::default();
    let mut state = AgentState { pose: Pose::new(start, 0.0), pitch: 0.0 };
    for step in 0..12 {
        let obs = observe(&world, &sensors, &state);
        map.integrate(&obs);
        let d = det.detect(&obs, &[]).unwrap();
        objects.integrate(&obs, &d, &ObjectConfig::default(), step);
        topvnav_sim::dynamics::apply(&world, &cfg, &mut state, Action::TurnLeft);
    }
    // Every obstacle cell is within a cell of a real wall or object (no phantom obstacles).
    let g = map.geometry;
    let mut n = 0;
    for i in 0..g.size as usize * g.size as usize {
        let c = g.cell_at(i);
        if map.is_obstacle(c) {
            n += 1;
            let p = g.center(c);
            let clearance = world.clearance(p, 0.95, 1.0);
            assert!(clearance <= 0.08, "obstacle cell at {p:?} is {clearance} m from anything");
        }
    }
    assert!(n > 200);
    // The sofa, chair and plant of the living room are found, and every instance found
    // lies on (within 0.3 m of) a real object of its category.
    for cat in [Category::Sofa, Category::Chair, Category::Plant] {
        assert!(objects.of_category(cat).next().is_some(), "no {cat} found");
    }
    for o in &objects.instances {
        let real = world
            .scene
            .objects
            .iter()
            .filter(|s| s.category == o.category)
            .flat_map(|s| s.boxes.iter())
            .map(|b| b.footprint().distance(o.centroid))
            .fold(f64::INFINITY, f64::min);
        assert!(real < 0.3, "{} instance at {:?} is {real} m from any real {}", o.category, o.centroid, o.category);
    }
    let f = frontiers(&map, 5);
    assert!(!f.is_empty());
    for fr in &f {
        assert!(fr.cells.contains(&fr.midpoint));
    }
    let k = markers_of(&f, &objects.instances, &KeyAreaConfig::default());
    assert!(!k.areas.is_empty());
    let opts = AvpgOptions::default();
    let sc = avpg::Scene {
        now: Snapshot {
            step: 0,
            pose: state.pose,
            map: &map,
            objects: &objects.instances,
            frontiers: &f,
            history: &[start],
        },
        markers: &k.areas,
    };
    let (img, layout) = avpg::render(&sc, avpg::default_view(&sc, &opts), &opts);
    assert_eq!(layout.markers.len(), k.areas.len());
    assert_eq!((img.width, img.height), (1000, 1000));
}
