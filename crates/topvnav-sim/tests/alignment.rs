//! Manhattan alignment on the simulator: the agent, given only poses relative to the
//! episode's start, finds the houses' wall direction and lays its map parallel to it.

mod common;

use topvnav_core::acting::agent::AgentConfig;
use topvnav_core::geometry::wrap_angle;
use topvnav_core::perception::alignment::quarter_turn_residue;
use topvnav_core::Action;
use topvnav_sim::{HouseCache, Split};

/// The built-in houses are built along the world's axes, so in the episode frame (the
/// start facing +x) their walls run at −(start heading) modulo 90°.
#[test]
fn the_agent_finds_the_wall_direction_of_every_val_mini_start() {
    let split = Split::named_or_file("val-mini").unwrap();
    let houses = HouseCache::default();
    let mut late = 0;
    for ep in &split.episodes {
        let (mut env, mut agent) = common::frontier_episode(&houses, ep, AgentConfig::default());
        let mut steps = 0;
        let mut heading = 0.0;
        while agent.alignment().is_none() {
            heading = env.observation().camera.pose.heading;
            let a = agent.act(env.observation());
            assert_eq!(a, Action::TurnLeft, "{}: the agent turns while it looks for a wall", ep.id);
            env.step(a);
            steps += 1;
        }
        late += usize::from(steps > 1);
        let found = agent.alignment().unwrap();
        let truth = quarter_turn_residue(-ep.start.heading);
        let err = quarter_turn_residue(found - truth).to_degrees();
        assert!(err.abs() < 0.5, "{}: walls at {:.2}°, found {:.2}°", ep.id, truth.to_degrees(), found.to_degrees());
        // The map frame's pose is the episode pose turned by the alignment.
        let pose = agent.pose().unwrap();
        assert!(wrap_angle(pose.heading - (heading - found)).abs() < 1e-9, "{}: {pose:?}", ep.id);
    }
    // Almost every start sees a wall in its first frame.
    assert!(late <= 3, "{late} of {} starts needed more than one frame", split.episodes.len());
}

/// Without alignment the same agent maps in the raw episode frame.
#[test]
fn alignment_can_be_switched_off() {
    let split = Split::named_or_file("val-mini").unwrap();
    let ep = split.episodes[1].clone();
    let agent_cfg = AgentConfig { manhattan_alignment: false, ..AgentConfig::default() };
    let (env, mut agent) = common::frontier_episode(&HouseCache::default(), &ep, agent_cfg);
    agent.act(env.observation());
    assert_eq!(agent.alignment(), Some(0.0));
    assert_eq!(agent.pose().unwrap(), env.observation().camera.pose);
}
