//! The exploring agent end to end on the simulator: it finds goals, and it is deterministic.

mod common;

use topvnav_core::agent::AgentConfig;
use topvnav_core::Action;
use topvnav_sim::{HouseCache, Split};

fn run(id: &str) -> (bool, Vec<Action>, f64) {
    let split = Split::named_or_file("val-mini").unwrap();
    let ep = split.episodes.iter().find(|e| e.id == id).unwrap().clone();
    let (mut env, mut agent) = common::frontier_episode(&HouseCache::default(), &ep, AgentConfig::default());
    let mut actions = Vec::new();
    while env.end().is_none() {
        let a = agent.act(env.observation());
        actions.push(a);
        env.step(a);
    }
    let m = env.metrics();
    (m.success, actions, m.spl)
}

#[test]
fn the_frontier_agent_finds_goals_and_repeats_itself_exactly() {
    for id in ["val-mini/000-0", "val-mini/000-1", "val-mini/000-2"] {
        let (success, actions, spl) = run(id);
        assert!(success, "{id} failed after {} actions", actions.len());
        assert!(spl > 0.0 && actions.len() < 500);
        // Starts with a look around (cut short when the goal shows up during it).
        assert_eq!(actions[0], Action::TurnLeft);
        assert_eq!(actions.last(), Some(&Action::Stop));
    }
    let (a, b) = (run("val-mini/000-1"), run("val-mini/000-1"));
    assert_eq!(a.1, b.1, "same episode, same actions");
}
