//! Mapping and AVPG benchmarks on real simulator frames (the method lives in topvnav-core;
//! the frames come from the simulator).
//!
//! `cargo bench -p topvnav-sim --bench mapping`

use divan::{black_box, Bencher};
use topvnav_core::acting::agent::{Agent, AgentConfig};
use topvnav_core::perception::detection::{Detector, GroundTruthDetector};
use topvnav_core::perception::frontier::frontiers;
use topvnav_core::perception::map::{MapConfig, TopViewMap};
use topvnav_core::perception::Snapshot;
use topvnav_core::prompting::avpg::{self, AvpgOptions};
use topvnav_core::prompting::key_area::{key_areas, markers_of, KeyAreaConfig};
use topvnav_core::reasoning::decision::{DecisionContext, GoalSelector, NearestFrontier};
use topvnav_core::reasoning::topv::{TopVNav, TopVNavConfig};
use topvnav_core::BodyConfig;
use topvnav_core::{Observation, WorldPoint};
use topvnav_sim::{Env, HouseCache, SimConfig, Split};

fn main() {
    divan::main();
}

/// An episode of `val-mini` explored for 150 steps by the frontier agent: its last
/// observation and the agent's state.
fn explored() -> (Observation<'static>, Agent, Env) {
    let split = Split::named_or_file("val-mini").unwrap();
    let ep = split.episodes[3].clone();
    let cfg = SimConfig::default();
    let house = HouseCache::default().get(&ep.scene, std::path::Path::new("."), &cfg.body).unwrap();
    let mut env = Env::new(house, cfg, ep.clone()).unwrap();
    // No step limit, so the step benchmark keeps exploring however often it runs.
    let body = BodyConfig { max_steps: usize::MAX, ..BodyConfig::default() };
    let mut agent = Agent::new(
        AgentConfig::default(),
        body,
        ep.goal,
        Box::new(NearestFrontier),
        Box::new(GroundTruthDetector::default()),
    );
    for _ in 0..150 {
        let a = agent.act(env.observation());
        env.step(a);
    }
    (env.observation().clone(), agent, env)
}

#[divan::bench]
fn map_update_one_frame(b: Bencher) {
    let (obs, agent, _) = explored();
    let mut map = agent.map().unwrap().clone();
    b.bench_local(|| map.integrate(black_box(&obs)));
}

/// The map update from every pixel of the frame (stride 1: 307,200 rays), the equal-work
/// case of VLFM's point-cloud stage (bench/compare/).
#[divan::bench]
fn map_update_full_resolution(b: Bencher) {
    let (obs, agent, _) = explored();
    let mut map = agent.map().unwrap().clone();
    map.config.stride = 1;
    b.bench_local(|| map.integrate(black_box(&obs)));
}

#[divan::bench]
fn ground_truth_detection(b: Bencher) {
    let (obs, _, _) = explored();
    let mut det = GroundTruthDetector::default();
    b.bench_local(|| det.detect(black_box(&obs), &[]).unwrap().len());
}

/// 32 frames of a `val-mini` walk (every 4th of 128 steps of the frontier agent), for the
/// detectors' per-frame cost over varied views.
fn walk_frames() -> Vec<Observation<'static>> {
    let split = Split::named_or_file("val-mini").unwrap();
    let ep = split.episodes[3].clone();
    let cfg = SimConfig::default();
    let house = HouseCache::default().get(&ep.scene, std::path::Path::new("."), &cfg.body).unwrap();
    let mut env = Env::new(house, cfg, ep.clone()).unwrap();
    let mut agent = Agent::new(
        AgentConfig::default(),
        BodyConfig::default(),
        ep.goal,
        Box::new(NearestFrontier),
        Box::new(GroundTruthDetector::default()),
    );
    let mut frames = Vec::new();
    for i in 0..128 {
        if i % 4 == 0 {
            frames.push(env.observation().clone());
        }
        let a = agent.act(env.observation());
        env.step(a);
    }
    frames
}

/// The ground-truth detector over 32 frames (divide by 32 for one frame).
#[divan::bench(counter = divan::counter::ItemsCount::new(32usize))]
fn ground_truth_detection_32_frames(b: Bencher) {
    let frames = walk_frames();
    let mut det = GroundTruthDetector::default();
    b.bench_local(|| frames.iter().map(|f| det.detect(black_box(f), &[]).unwrap().len()).sum::<usize>());
}

/// The simulated detector with its defaults over the same 32 frames.
#[divan::bench(counter = divan::counter::ItemsCount::new(32usize))]
fn simulated_detection_32_frames(b: Bencher) {
    let frames = walk_frames();
    let mut det = topvnav_sim::SimulatedDetector::new(Default::default());
    det.begin_episode("bench");
    b.bench_local(|| frames.iter().map(|f| det.detect(black_box(f), &[]).unwrap().len()).sum::<usize>());
}

#[divan::bench]
fn frontier_extraction(b: Bencher) {
    let (_, agent, _) = explored();
    let map = agent.map().unwrap();
    b.bench(|| frontiers(black_box(map), 6).len());
}

#[divan::bench]
fn key_area_clustering(b: Bencher) {
    let (_, agent, _) = explored();
    let mut pts: Vec<WorldPoint> = agent.frontiers().iter().map(|f| f.midpoint_world).collect();
    let nf = pts.len();
    pts.extend(agent.objects().iter().map(|o| o.centroid));
    b.bench(|| key_areas(black_box(&pts), nf, &KeyAreaConfig::default()).areas.len());
}

#[divan::bench]
fn avpg_render_1000x1000(b: Bencher) {
    let (_, agent, _) = explored();
    let markers = markers_of(agent.frontiers(), agent.objects(), &KeyAreaConfig::default());
    let scene = agent.avpg_scene(&markers.areas).unwrap();
    let opts = AvpgOptions::default();
    let view = avpg::default_view(&scene, &opts);
    b.bench(|| avpg::render(black_box(&scene), view, &opts).1.text_boxes.len());
}

/// One agent step of the explored agent (150 steps into the episode) without rendering
/// the simulator's frame: mapping, detection, object fusion, frontiers, planning, action.
/// The agent keeps acting on the same frame, so its map stays the explored one.
#[divan::bench]
fn agent_step_without_render(b: Bencher) {
    let (obs, mut agent, _) = explored();
    b.bench_local(|| agent.act(black_box(&obs)));
}

/// One TopV-Nav decision with the built-in reasoner: key areas, the AVPG render, DMS
/// (region, f_scale, re-render), PTD (target and scores), the fused value map and its argmax.
#[divan::bench]
fn topvnav_decision_prior(b: Bencher) {
    let (_, agent, env) = explored();
    let planner = topvnav_core::planning::Planner::default();
    let mut sel = TopVNav::new(TopVNavConfig::default(), Box::new(topvnav_mllm::PriorReasoner::default()));
    let ctx = DecisionContext {
        now: Snapshot {
            step: 150,
            pose: agent.pose().unwrap(),
            map: agent.map().unwrap(),
            objects: agent.objects(),
            frontiers: agent.frontiers(),
            history: agent.history(),
        },
        goal: env.episode().goal,
        planner: &planner,
        current: None,
    };
    b.bench_local(|| sel.select(black_box(&ctx)).map(|d| d.goal.x));
}

/// One step of the TopV-Nav agent (built-in reasoner) 150 steps into an episode, without
/// the simulator's render; decisions happen as they would (on arrival, when stuck, or
/// every 40 steps), so the median is a step between decisions.
#[divan::bench]
fn topvnav_agent_step(b: Bencher) {
    let split = Split::named_or_file("val-mini").unwrap();
    let ep = split.episodes[3].clone();
    let cfg = SimConfig::default();
    let house = HouseCache::default().get(&ep.scene, std::path::Path::new("."), &cfg.body).unwrap();
    let mut env = Env::new(house, cfg, ep.clone()).unwrap();
    let body = BodyConfig { max_steps: usize::MAX, ..BodyConfig::default() };
    let sel = TopVNav::new(TopVNavConfig::default(), Box::new(topvnav_mllm::PriorReasoner::default()));
    let mut agent =
        Agent::new(AgentConfig::default(), body, ep.goal, Box::new(sel), Box::new(GroundTruthDetector::default()));
    for _ in 0..150 {
        let a = agent.act(env.observation());
        env.step(a);
    }
    let obs = env.observation().clone();
    b.bench_local(|| agent.act(black_box(&obs)));
}

#[divan::bench]
fn empty_map_allocation(b: Bencher) {
    b.bench(|| TopViewMap::new(MapConfig::default(), WorldPoint::new(0.0, 0.0)).raw().len());
}

/// Manhattan alignment's wall-direction estimate from one 640 × 480 depth frame (chords
/// along five rows at the horizon, histogram and circular mean).
#[divan::bench]
fn wall_direction_one_frame(b: Bencher) {
    let (obs, _, _) = explored();
    let cfg = topvnav_core::perception::alignment::AlignmentConfig::default();
    b.bench(|| topvnav_core::perception::alignment::wall_direction(black_box(&obs), obs.camera.pose, &cfg));
}

/// The planner's distance field from the centre of a 1000 × 1000 map that is all free floor
/// (the equal-work case of scikit-fmm's `distance` on a 1000² grid, bench/compare/).
#[divan::bench(sample_count = 10)]
fn planner_distance_field_1000x1000(b: Bencher) {
    use topvnav_core::perception::map::cell_flags;
    use topvnav_core::planning::Planner;
    let mut map = TopViewMap::new(MapConfig::default(), WorldPoint::new(0.0, 0.0));
    map.mark_where(|_| cell_flags::EXPLORED | cell_flags::FREE);
    let planner = Planner::default();
    b.bench(|| planner.costs_from(black_box(&map), WorldPoint::new(0.0, 0.0)).is_some());
}
