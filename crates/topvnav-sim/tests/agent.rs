//! The exploring agent end to end on the simulator: it finds goals, and it is deterministic.

mod common;

use topvnav_core::acting::agent::AgentConfig;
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
    for id in ["val-mini/000-1", "val-mini/005-1", "val-mini/001-1"] {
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

/// A decision maker that names a place no path leads to (far outside the house).
struct Unreachable;

impl topvnav_core::reasoning::decision::GoalSelector for Unreachable {
    fn select(
        &mut self,
        _: &topvnav_core::reasoning::decision::DecisionContext,
    ) -> Option<topvnav_core::reasoning::decision::Decision> {
        Some(topvnav_core::reasoning::decision::Decision {
            goal: topvnav_core::WorldPoint::new(400.0, 400.0),
            tolerance: 0.3,
        })
    }

    fn name(&self) -> &'static str {
        "unreachable"
    }
}

/// Decisions that no path reaches count as no decision: the agent tries the squeeze body
/// once, looks around for `search_turns`, and stops, instead of turning on the spot until
/// the step limit (as it once did, 1,400 decisions in 500 steps).
#[test]
fn unreachable_decisions_end_in_a_squeeze_a_search_and_a_stop() {
    let split = Split::named_or_file("val-mini").unwrap();
    let ep = split.episodes[0].clone();
    let (mut env, _) = common::frontier_episode(&HouseCache::default(), &ep, AgentConfig::default());
    let cfg = AgentConfig::default();
    // The episode's own goal: the split never starts where it is in view.
    let mut agent = topvnav_core::acting::agent::Agent::new(
        cfg,
        topvnav_core::BodyConfig::default(),
        ep.goal,
        Box::new(Unreachable),
        Box::new(topvnav_core::perception::detection::GroundTruthDetector::default()),
    );
    let mut actions = Vec::new();
    while env.end().is_none() {
        let a = agent.act(env.observation());
        actions.push(a);
        env.step(a);
    }
    // 12 initial turns, then one turn as the squeeze starts, 12 search turns, and the stop.
    let n = cfg.initial_turns + 1 + cfg.search_turns + 1;
    assert_eq!(actions.len(), n as usize, "{actions:?}");
    assert!(actions[..actions.len() - 1].iter().all(|a| *a == Action::TurnLeft));
    assert_eq!(actions.last(), Some(&Action::Stop));
    assert_eq!(agent.squeezes, 1);
}
