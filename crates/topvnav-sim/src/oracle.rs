//! The oracle follower, like habitat-sim's `ShortestPathFollower`: walks the geodesic
//! shortest path to the goal region with the discrete actions and stops there, facing the
//! goal. It uses privileged information (the goal region's distance field) and exists to
//! validate dynamics, geodesics and metrics: on `val-mini` it must reach SR 100%.

use crate::dynamics::{apply, AgentState, BodyConfig};
use crate::env::Env;
use crate::world::World;
use topvnav_core::geometry::wrap_angle;
use topvnav_core::{Action, WorldPoint};

/// The action the oracle takes next in `env`.
///
/// * **Near enough** (the success rule's distance holds): stop once the frame shows the
///   goal; else face its nearest instance and tilt towards it (up for a box above the
///   camera, down for one below); fully tilted and still not in the frame (furniture in the
///   way, or the instance above or below the frame), walk, never leaving the places near
///   enough and keeping the tilt, to the nearest pose whose frame shows it (rendered), and
///   stop only when there is none.
/// * **On the goal region but a few centimetres short** of the view distance: the shortest
///   way on the true dynamics to a place that is near enough (not a step straight at the
///   instance, which a door jamb can stop every time).
/// * **Otherwise**: level the camera, walk down the geodesic ([`greedy_step`]); where no
///   short plan gets closer and nothing 0.2 m closer is found (a goal nearer than 0.2 m on
///   the region's distance), search for a place that is near enough; only when even that
///   fails, turn.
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
    let near = |q: WorldPoint| region.is_near(world, grid, rule, q);
    if near(p) {
        if !rule.require_visible {
            return Action::Stop;
        }
        let visible = env.observation().semantic.as_ref().map_or(0, |s| region.visible_pixels(s));
        if visible >= rule.min_visible_pixels {
            return Action::Stop;
        }
        let Some((oi, q)) = nearest_goal_point(env, p) else { return Action::Stop };
        // Face the instance and tilt towards its middle height; once fully tilted, the
        // search below decides the heading (facing it again would undo the search's turns).
        let (z0, z1) = world.scene.objects[oi].boxes.iter().fold((f64::INFINITY, 0.0_f64), |(lo, hi), b| {
            let (a, z) = b.z_range();
            (lo.min(a), hi.max(z))
        });
        let above = (z0 + z1) / 2.0 > env.config().sensors.camera_height;
        let max_tilt = agent.max_tilt_deg.to_radians() - 1e-9;
        let tilted = if above { state.pitch >= max_tilt } else { state.pitch <= -max_tilt };
        if !tilted {
            if let Some(turn) = turn_towards(q) {
                return turn;
            }
            return if above { Action::LookUp } else { Action::LookDown };
        }
        let stay = |s: &AgentState| near(s.pose.position);
        let shows = |s: &AgentState| {
            let spans = crate::episode::goal_spans(world, region, s.pose.position);
            crate::episode::frame_shows_goal(world, region, rule, &env.config().sensors, s.pose, s.pitch, &spans)
        };
        return search(world, agent, state, &stay, &shows).unwrap_or(Action::Stop);
    }
    if region.distance_near(grid, p) <= rule.tolerance {
        // On a region cell but a few centimetres short of the view distance: the shortest
        // way there on the true dynamics (asked afresh each step, it only gets shorter, so
        // it never sends the body into a door jamb again and again).
        if let Some(a) = escape(world, agent, state, &|s: &AgentState| near(s.pose.position)) {
            return a;
        }
    }
    if state.pitch.abs() > 1e-9 {
        return if state.pitch < 0.0 { Action::LookUp } else { Action::LookDown };
    }
    let distance = |q: WorldPoint| region.distance_near(grid, q);
    // Its own stop is decided above, so the search never ends early on reaching the region.
    greedy_step(world, agent, state, &distance, f64::NEG_INFINITY)
        .or_else(|| escape(world, agent, state, &|s: &AgentState| near(s.pose.position)))
        .unwrap_or(Action::TurnLeft)
}

/// The next move of a walker going down `distance` (geodesic metres to its goal) with the
/// body `body` from `state`, level camera assumed: greedy on the true dynamics (for every
/// number of turns k, left or right, simulate k turns and one or two forward steps and
/// score the distance reached; a small cost per turn prefers going straight), and where no
/// short plan makes progress (a corner, a tight door, a goal nearer than a step) the first
/// action of the shortest sequence that ends 0.2 m closer or within `done` metres of the
/// goal. `None` when nothing found gets closer. The oracle's walk and the habitat-lab
/// backend's greedy follower are this.
pub fn greedy_step(
    world: &World,
    body: &BodyConfig,
    state: &AgentState,
    distance: &dyn Fn(WorldPoint) -> f64,
    done: f64,
) -> Option<Action> {
    let here = distance(state.pose.position);
    let turns = (180.0 / body.turn_deg).round() as i32;
    let mut best: Option<(f64, i32)> = None;
    for k in -turns..=turns {
        let mut s = *state;
        let turn = if k > 0 { Action::TurnLeft } else { Action::TurnRight };
        for _ in 0..k.abs() {
            apply(world, body, &mut s, turn);
        }
        let first = apply(world, body, &mut s, Action::MoveForward);
        if first.moved < 1e-6 {
            continue;
        }
        let d1 = distance(s.pose.position);
        apply(world, body, &mut s, Action::MoveForward);
        let d2 = distance(s.pose.position);
        let score = d1.min(d2 + 0.05) + TURN_COST * f64::from(k.abs());
        if best.is_none_or(|(b, _)| score < b - 1e-9) {
            best = Some((score, k));
        }
    }
    match best {
        Some((score, 0)) if score < here - 0.01 => Some(Action::MoveForward),
        Some((score, k)) if score < here - 0.01 => Some(if k > 0 { Action::TurnLeft } else { Action::TurnRight }),
        _ => {
            // A distance is never negative: below 0.2 m with nothing to end at, no search.
            let target = (here - 0.2).max(done);
            (target > 0.0).then(|| escape(world, body, state, &|s: &AgentState| distance(s.pose.position) < target))?
        }
    }
}

/// Breadth-first search over action sequences (forward, left, right) on the true
/// dynamics for the first action of the shortest sequence that ends where `done` holds;
/// `None` if none is found within the budget.
fn escape(world: &World, body: &BodyConfig, state: &AgentState, done: &dyn Fn(&AgentState) -> bool) -> Option<Action> {
    search(world, body, state, &|_| true, done)
}

/// [`escape`] through the states where `stay` holds only.
fn search(
    world: &World,
    body: &BodyConfig,
    state: &AgentState,
    stay: &dyn Fn(&AgentState) -> bool,
    done: &dyn Fn(&AgentState) -> bool,
) -> Option<Action> {
    use std::collections::{HashSet, VecDeque};
    let key = |s: &AgentState| {
        let h = (s.pose.heading / body.turn_deg.to_radians()).round() as i64;
        ((s.pose.position.x * 100.0).round() as i64, (s.pose.position.y * 100.0).round() as i64, h)
    };
    let mut seen = HashSet::new();
    let mut queue = VecDeque::new();
    seen.insert(key(state));
    for a in [Action::MoveForward, Action::TurnLeft, Action::TurnRight] {
        queue.push_back((*state, a, a));
    }
    let mut budget = 20_000;
    while let Some((mut s, first, a)) = queue.pop_front() {
        budget -= 1;
        if budget == 0 {
            return None;
        }
        apply(world, body, &mut s, a);
        if !seen.insert(key(&s)) || !stay(&s) {
            continue;
        }
        if done(&s) {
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

/// The nearest goal instance to `p` and the point of its footprint nearest to `p`.
fn nearest_goal_point(env: &Env, p: WorldPoint) -> Option<(usize, WorldPoint)> {
    let world = &env.house().world;
    env.goal_region()
        .objects
        .iter()
        .map(|&oi| (oi, world.object_nearest_point(oi, p)))
        .min_by(|a, b| a.1.distance(p).total_cmp(&b.1.distance(p)))
}
