//! Hand-made scenes for the tests.
#![allow(dead_code)]

use topvnav_core::{Category, WorldPoint};
use topvnav_sim::scene::{Object, ObjectBox, Room, Wall, SCENE_FORMAT};
use topvnav_sim::{RoomType, Scene};

pub fn p(x: f64, y: f64) -> WorldPoint {
    WorldPoint::new(x, y)
}

/// A closed room whose polygon is `corners`, with a wall along every edge.
pub fn closed_room(corners: &[(f64, f64)], objects: Vec<Object>) -> Scene {
    let polygon: Vec<WorldPoint> = corners.iter().map(|&(x, y)| p(x, y)).collect();
    let walls = (0..polygon.len())
        .map(|i| Wall { from: polygon[i], to: polygon[(i + 1) % polygon.len()], thickness: None })
        .collect();
    Scene {
        format: SCENE_FORMAT.into(),
        name: "test".into(),
        wall_height: 2.6,
        wall_thickness: 0.1,
        rooms: vec![Room { room_type: RoomType::LivingRoom, polygon }],
        walls,
        doors: vec![],
        windows: vec![],
        objects,
        obstacles: vec![],
    }
}

/// A single-box object.
pub fn block(id: u32, category: Category, center: (f64, f64), size: [f64; 3]) -> Object {
    Object { id, category, boxes: vec![ObjectBox { center: p(center.0, center.1), size, yaw: 0.0, elevation: 0.0 }] }
}

/// Episode `ep` of its split in a fresh environment with the default configuration, and
/// the nearest-frontier agent with ground-truth detection and `config`.
pub fn frontier_episode(
    houses: &topvnav_sim::HouseCache,
    ep: &topvnav_sim::Episode,
    config: topvnav_core::acting::agent::AgentConfig,
) -> (topvnav_sim::Env, topvnav_core::acting::agent::Agent) {
    let cfg = topvnav_sim::SimConfig::default();
    let house = houses.get(&ep.scene, std::path::Path::new("."), &cfg.body).unwrap();
    let env = topvnav_sim::Env::new(house, cfg, ep.clone()).unwrap();
    let agent = topvnav_core::acting::agent::Agent::new(
        config,
        cfg.body,
        ep.goal,
        Box::new(topvnav_core::reasoning::decision::NearestFrontier),
        Box::new(topvnav_core::perception::detection::GroundTruthDetector::default()),
    );
    (env, agent)
}
