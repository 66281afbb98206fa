//! The oracle follower, like habitat-sim's `ShortestPathFollower`: walks the geodesic
//! shortest path to the goal region with the discrete actions and stops there, facing the
//! goal. It uses privileged information (the goal region's distance field) and exists to
//! validate dynamics, geodesics and metrics: on `val-mini` it must reach SR 100%.

use crate::dynamics::{apply, AgentState};
use crate::env::Env;
use topvnav_core::geometry::wrap_angle;
use topvnav_core::{Action, WorldPoint};

/// The action the oracle takes next in `env`.
pub fn oracle_action(env: &Env) -> Action {
    let grid = &env.house().grid;
    let region = env.goal_region();
    let rule = &env.config().success;
    let agent = &env.config().body;
    let state = env.state();
    let p = state.pose.position;
    let half_turn = agent.turn_deg.to_radians() / 2.0;
    let turn_towards = |target: WorldPoint| -> Option<Action> {
        let d = target - p;
        let err = wrap_angle(d.y.atan2(d.x) - state.pose.heading);
        if err > half_turn {
            Some(Action::TurnLeft)
        } else if err < -half_turn {
            Some(Action::TurnRight)
        } else {
            None
        }
    };
    let world = &env.house().world;
    if region.is_near(world, grid, rule, p) {
        if !rule.require_visible {
            return Action::Stop;
        }
        let visible = env.observation().semantic.as_ref().map_or(0, |s| region.visible_pixels(s));
        if visible >= rule.min_visible_pixels {
            return Action::Stop;
        }
        // Face the nearest instance, then look down if it is still out of view.
        if let Some(q) = nearest_goal_point(env, p) {
            if let Some(turn) = turn_towards(q) {
                return turn;
            }
        }
        if state.pitch > -agent.max_tilt_deg.to_radians() + 1e-9 {
            return Action::LookDown;
        }
        return Action::Stop;
    }
    if region.distance_near(grid, p) <= rule.tolerance {
        // On a region cell but a few centimetres short of the view distance: step closer.
        if let Some(q) = nearest_goal_point(env, p) {
            return turn_towards(q).unwrap_or(Action::MoveForward);
        }
    }
    if state.pitch.abs() > 1e-9 {
        return if state.pitch < 0.0 { Action::LookUp } else { Action::LookDown };
    }
    // Greedy on the true dynamics: for every number of turns k (left or right), simulate
    // k turns and then one or two forward steps, and score the geodesic distance reached;
    // a small cost per turn prefers going straight. The first action of the best plan wins.
    let here = region.distance_near(grid, p);
    let turns = (180.0 / agent.turn_deg).round() as i32;
    let mut best: Option<(f64, i32)> = None;
    for k in -turns..=turns {
        let mut s = *state;
        let turn = if k > 0 { Action::TurnLeft } else { Action::TurnRight };
        for _ in 0..k.abs() {
            apply(world, agent, &mut s, turn);
        }
        let first = apply(world, agent, &mut s, Action::MoveForward);
        if first.moved < 1e-6 {
            continue;
        }
        let d1 = region.distance_near(grid, s.pose.position);
        apply(world, agent, &mut s, Action::MoveForward);
        let d2 = region.distance_near(grid, s.pose.position);
        let score = d1.min(d2 + 0.05) + TURN_COST * f64::from(k.abs());
        if best.is_none_or(|(b, _)| score < b - 1e-9) {
            best = Some((score, k));
        }
    }
    match best {
        Some((score, 0)) if score < here - 0.01 => Action::MoveForward,
        Some((score, k)) if score < here - 0.01 => {
            if k > 0 {
                Action::TurnLeft
            } else {
                Action::TurnRight
            }
        }
        // No short plan makes progress (a corner or a tight door): search deeper.
        _ => escape(env, here).unwrap_or(Action::TurnLeft),
    }
}

/// Breadth-first search over action sequences (forward, left, right) on the true
/// dynamics for the first action of the shortest sequence that ends 0.2 m closer to the
/// goal; `None` if none is found within the budget.
fn escape(env: &Env, here: f64) -> Option<Action> {
    use std::collections::{HashSet, VecDeque};
    let world = &env.house().world;
    let grid = &env.house().grid;
    let region = env.goal_region();
    let agent = &env.config().body;
    let key = |s: &AgentState| {
        let h = (s.pose.heading / agent.turn_deg.to_radians()).round() as i64;
        ((s.pose.position.x * 100.0).round() as i64, (s.pose.position.y * 100.0).round() as i64, h)
    };
    let mut seen = HashSet::new();
    let mut queue = VecDeque::new();
    seen.insert(key(env.state()));
    for a in [Action::MoveForward, Action::TurnLeft, Action::TurnRight] {
        queue.push_back((*env.state(), a, a));
    }
    let mut budget = 20_000;
    while let Some((mut s, first, a)) = queue.pop_front() {
        budget -= 1;
        if budget == 0 {
            return None;
        }
        apply(world, agent, &mut s, a);
        if !seen.insert(key(&s)) {
            continue;
        }
        if region.distance_near(grid, s.pose.position) < here - 0.2 {
            return Some(first);
        }
        for next in [Action::MoveForward, Action::TurnLeft, Action::TurnRight] {
            queue.push_back((s, first, next));
        }
    }
    None
}

/// Geodesic metres one turn is worth when choosing between plans.
const TURN_COST: f64 = 0.03;

/// The point of the nearest goal instance's footprint nearest to `p`.
fn nearest_goal_point(env: &Env, p: WorldPoint) -> Option<WorldPoint> {
    let world = &env.house().world;
    env.goal_region()
        .objects
        .iter()
        .map(|&oi| world.object_nearest_point(oi, p))
        .min_by(|a, b| a.distance(p).total_cmp(&b.distance(p)))
}
