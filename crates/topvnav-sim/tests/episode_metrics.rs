//! Success, SPL and soft SPL of hand-made trajectories, through the environment.

mod common;
use common::*;
use std::sync::Arc;
use topvnav_core::{Action, Category, Pose};
use topvnav_sim::{Env, Episode, House, SceneRef, SimConfig, SuccessRule};

/// A 10 m × 10 m room with a 1 m × 1 m bed centred at (8, 5): its west face is at x = 7.5,
/// so the goal region (within 1.0 m of the bed) begins with cell centres at x = 6.525.
fn setup(rule: SuccessRule) -> Env {
    let scene = closed_room(
        &[(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)],
        vec![block(1, Category::Bed, (8.0, 5.0), [1.0, 1.0, 0.5])],
    );
    let cfg = SimConfig { success: rule, ..SimConfig::default() };
    let house = Arc::new(House::new(scene, &cfg.body));
    let episode = Episode {
        id: "hand".into(),
        scene: SceneRef::Seed(0),
        start: Pose::new(p(2.01, 5.01), 0.0),
        goal: Category::Bed,
        geodesic_distance: 4.5,
    };
    Env::new(house, cfg, episode).unwrap()
}

fn walk(env: &mut Env, actions: &[Action]) {
    for a in actions {
        env.step(*a);
    }
}

#[test]
fn success_with_a_detour_scores_shortest_over_walked() {
    let mut env = setup(SuccessRule::paper());
    // ℓ: from the start cell (centre x = 2.025) straight east to x = 6.525: 4.5 m.
    assert!((env.metrics().geodesic_distance - 4.5).abs() < 1e-4, "{}", env.metrics().geodesic_distance);
    // 19 steps east end at x = 6.76, inside the region, facing the bed.
    walk(&mut env, &[Action::MoveForward; 19]);
    walk(&mut env, &[Action::Stop]);
    let m = env.metrics();
    assert!(m.success);
    assert!((m.path_length - 4.75).abs() < 1e-9);
    assert!((m.spl - 4.5 / 4.75).abs() < 1e-4, "{}", m.spl);
    assert!((m.soft_spl - 4.5 / 4.75).abs() < 1e-4);
    assert_eq!(m.distance_to_goal, 0.0);
    assert_eq!(m.steps, 20);
}

#[test]
fn stopping_short_fails_with_partial_soft_spl() {
    let mut env = setup(SuccessRule::paper());
    walk(&mut env, &[Action::MoveForward; 10]);
    walk(&mut env, &[Action::Stop]);
    let m = env.metrics();
    // At x = 4.51 (cell centre 4.525): 2.0 m to the region.
    assert!(!m.success);
    assert_eq!(m.spl, 0.0);
    assert!((m.distance_to_goal - 2.0).abs() < 1e-4, "{}", m.distance_to_goal);
    // (1 − 2.0/4.5) · 4.5 / max(4.5, 2.5) = 0.5556.
    assert!((m.soft_spl - (1.0 - 2.0 / 4.5)).abs() < 1e-4, "{}", m.soft_spl);
}

#[test]
fn visibility_is_part_of_the_paper_rule_but_not_habitats() {
    // Reach the region, then turn around: the bed is out of view.
    let mut plan = vec![Action::MoveForward; 19];
    plan.extend([Action::TurnLeft; 6]);
    plan.push(Action::Stop);
    let mut paper = setup(SuccessRule::paper());
    walk(&mut paper, &plan);
    assert!(!paper.metrics().success);
    let mut habitat = setup(SuccessRule::habitat());
    walk(&mut habitat, &plan);
    assert!(habitat.metrics().success);
    // The turns did not add path length.
    assert!((habitat.metrics().spl - 4.5 / 4.75).abs() < 1e-4);
}

#[test]
fn the_step_limit_forces_a_stop_that_does_not_succeed() {
    let mut env = setup(SuccessRule::paper());
    walk(&mut env, &[Action::MoveForward; 19]);
    for _ in 0..600 {
        env.step(Action::TurnLeft);
        env.step(Action::TurnRight);
    }
    let m = env.metrics();
    assert_eq!(m.steps, 500);
    assert_eq!(env.end(), Some(topvnav_sim::env::EndReason::StepLimit));
    assert!(!m.success);
    // Soft SPL still credits the progress: it ended inside the region.
    assert!((m.soft_spl - 4.5 / 4.75).abs() < 1e-4);
}
