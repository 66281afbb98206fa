//! Simulator benchmarks: rendering, geodesics, house building.
//!
//! `cargo bench -p topvnav-sim --bench sim`

use divan::{black_box, Bencher};
use rayon::prelude::*;
use std::sync::Arc;
use topvnav_core::{CameraPose, Category};
use topvnav_sim::procgen::generate_house;
use topvnav_sim::{render, GoalRegion, House, NavGrid, SensorConfig, SimConfig, Split, World};

fn main() {
    divan::main();
}

/// A house from the `val` split and a typical start pose in it.
fn fixture() -> (Arc<House>, CameraPose, Category) {
    let split = Split::generate(&topvnav_sim::episode::BUILTIN_SPLITS[0]);
    let ep = &split.episodes[4];
    let house = Arc::new(House::new(ep.scene.load(std::path::Path::new(".")).unwrap(), &SimConfig::default().body));
    let cam = CameraPose { pose: ep.start, height: 0.88, pitch: 0.0 };
    (house, cam, ep.goal)
}

#[divan::bench]
fn render_level_640x480(b: Bencher) {
    let (house, cam, _) = fixture();
    let sensors = SensorConfig::default();
    b.bench(|| render(&house.world, black_box(&cam), &sensors));
}

/// Depth and semantics only, as an evaluation with a built-in detector renders them.
#[divan::bench]
fn render_level_640x480_no_colour(b: Bencher) {
    let (house, cam, _) = fixture();
    let sensors = SensorConfig { colour: false, ..SensorConfig::default() };
    b.bench(|| render(&house.world, black_box(&cam), &sensors));
}

#[divan::bench]
fn render_tilted_640x480(b: Bencher) {
    let (house, mut cam, _) = fixture();
    cam.pitch = -30f64.to_radians();
    let sensors = SensorConfig::default();
    b.bench(|| render(&house.world, black_box(&cam), &sensors));
}

/// The tilted frame without the colour image (depth and semantics, what mapping and the
/// simulated detector read).
#[divan::bench]
fn render_tilted_640x480_no_colour(b: Bencher) {
    let (house, mut cam, _) = fixture();
    cam.pitch = -30f64.to_radians();
    let sensors = SensorConfig { colour: false, ..SensorConfig::default() };
    b.bench(|| render(&house.world, black_box(&cam), &sensors));
}

/// Sixteen frames from sixteen headings, spread over all cores with rayon.
#[divan::bench]
fn render_16_frames_all_cores(b: Bencher) {
    let (house, cam, _) = fixture();
    let sensors = SensorConfig::default();
    let cams: Vec<CameraPose> = (0..16)
        .map(|k| {
            let mut c = cam;
            c.pose.heading += f64::from(k) * 0.39;
            c
        })
        .collect();
    b.bench(|| cams.par_iter().map(|c| render(&house.world, c, &sensors).depth.data[0]).sum::<f32>());
}

/// The geodesic distance of one episode: A* from the start to the goal region.
#[divan::bench]
fn geodesic_one_episode(b: Bencher) {
    let (house, cam, goal) = fixture();
    let rule = SimConfig::default().success;
    let region = GoalRegion::new(&house.world, &house.grid, goal, &rule, 0.88);
    let start = house.grid.cell_of(cam.pose.position).unwrap();
    b.bench(|| house.grid.geodesic(start, &region.mask, region.heuristic(&house.world, rule.view_distance)).unwrap());
}

/// The goal region with its full distance field (what an environment builds at reset).
#[divan::bench]
fn goal_region_with_field(b: Bencher) {
    let (house, _, goal) = fixture();
    let rule = SimConfig::default().success;
    b.bench(|| GoalRegion::new(&house.world, &house.grid, goal, &rule, 0.88).cells().len());
}

#[divan::bench]
fn navgrid_build(b: Bencher) {
    let world = World::new(generate_house(17));
    b.bench(|| NavGrid::build(&world, 0.18, 0.88, 0.05).nx);
}

#[divan::bench]
fn generate_and_compile_house(b: Bencher) {
    b.bench(|| World::new(generate_house(black_box(17))).prisms.len());
}

/// Generating a whole built-in split (houses, grids, goal regions, episode sampling).
#[divan::bench(args = ["val", "val-mp3d", "train"], sample_count = 3)]
fn generate_split(b: Bencher, name: &str) {
    let spec = topvnav_sim::episode::BUILTIN_SPLITS.iter().find(|s| s.name == name).copied().unwrap();
    b.bench(|| topvnav_sim::Split::generate(&spec).episodes.len());
}
